//! Stress control of the oedometer's top platen: it accelerates smoothly towards the
//! target, is capped at a maximum speed, and decelerates as the target is approached
//! (the paper's loading protocol).

use crate::math::Vector;
use crate::solver::DemSolver;
use serde::{Deserialize, Serialize};

/// Time over which the platen may go from rest to full speed (s).
const RAMP_TIME: f64 = 1e-4;

/// A proportional, acceleration-limited stress servo for a platen moving along −z.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlatenServo {
    /// Speed cap (m/s).
    pub max_speed: f64,
    /// The stress error (Pa) below which the speed demand falls off linearly.
    pub band: f64,
    /// Current downward speed (m/s).
    pub speed: f64,
}

impl PlatenServo {
    /// A servo at rest.
    pub fn new(max_speed: f64, band: f64) -> Self {
        Self {
            max_speed,
            band,
            speed: 0.0,
        }
    }

    /// Sets the platen velocity for the next step from the current stress (Pa) on it.
    pub fn update(&mut self, dem: &mut DemSolver, platen: usize, stress: f64, target: f64) {
        let speed = self.next_speed(dem.dt(), stress, target);
        dem.walls_mut()[platen].velocity = Vector::new(0.0, 0.0, -speed);
    }

    /// The downward speed (m/s) for the next step of `dt` (s), from the current stress
    /// (Pa) on the platen: for any solver that moves its own platen.
    pub fn next_speed(&mut self, dt: f64, stress: f64, target: f64) -> f64 {
        let demand = self.max_speed * ((target - stress) / self.band).clamp(-1.0, 1.0);
        let dv = self.max_speed * dt.max(0.0) / RAMP_TIME;
        self.speed += (demand - self.speed).clamp(-dv, dv);
        self.speed
    }

    /// Stops the platen.
    pub fn stop(&mut self, dem: &mut DemSolver, platen: usize) {
        self.speed = 0.0;
        dem.walls_mut()[platen].velocity = Vector::zeros();
    }
}
