//! Rigid walls: geometry, material, friction and prescribed motion, and the force the
//! particles exert on each wall.

mod shape;

pub use shape::{WallShape, WallTouch};

use crate::material::WallMaterial;
use crate::math::Vector;
use serde::{Deserialize, Serialize};

/// A rigid wall moving at a prescribed translational velocity.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// Geometry (moves with `velocity`).
    pub shape: WallShape,
    /// Rigid, or elastic with its own material.
    pub material: WallMaterial,
    /// Coulomb friction coefficient between the wall and the particles.
    pub friction: f64,
    /// Prescribed translational velocity (m/s).
    pub velocity: Vector,
    /// Total force the particles exerted on the wall during the last step (N).
    pub force: Vector,
}

impl Wall {
    /// A fixed, rigid, frictionless wall.
    pub fn new(shape: WallShape) -> Self {
        Self {
            shape,
            material: WallMaterial::Rigid,
            friction: 0.0,
            velocity: Vector::zeros(),
            force: Vector::zeros(),
        }
    }

    /// Sets the material (builder).
    pub fn with_material(mut self, material: WallMaterial) -> Self {
        self.material = material;
        self
    }

    /// Sets the friction coefficient (builder).
    pub fn with_friction(mut self, friction: f64) -> Self {
        self.friction = friction;
        self
    }

    /// Sets the prescribed velocity (builder), in m/s.
    pub fn with_velocity(mut self, velocity: Vector) -> Self {
        self.velocity = velocity;
        self
    }
}
