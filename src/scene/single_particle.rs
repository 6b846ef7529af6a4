//! The single-particle crushing test: a sphere squeezed between a fixed bottom platen
//! and a top platen moving at constant speed until its criterion value reaches its
//! strength. Repeated on `count` particles, it gives F, F/d² and q at failure and a
//! Weibull fit, as the paper's Fig. 1 calibration.

use super::error::SceneError;
use crate::breakage::{BreakageConfig, CrushingLayer, Mechanism};
use crate::math::Vector;
use crate::particles::Sphere;
use crate::scenario::SingleParticleSetup;
use crate::solver::{DemConfig, DemSolver};
use crate::strength::{fit_weibull, WeibullFit};
use crate::walls::{Wall, WallShape};
use serde::Serialize;

/// One test at failure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CrushTest {
    /// Diameter (m).
    pub diameter: f64,
    /// Mean of the two platen forces at failure (N).
    pub failure_force: f64,
    /// F/d² (Pa), eq. (1).
    pub characteristic_stress: f64,
    /// q at failure (Pa), from the average stress tensor.
    pub octahedral_shear: f64,
    /// The particle's drawn strength (Pa).
    pub strength: f64,
    /// Platen travel at failure (m).
    pub platen_travel: f64,
}

/// Everything a single-particle run produces (`summary.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SingleParticleSummary {
    /// The tests, in order.
    pub tests: Vec<CrushTest>,
    /// Weibull fit of the q values at failure.
    pub weibull_fit: Option<WeibullFit>,
    /// Mean of q / (F/d²) over the tests (0.9003 for diametral loading, eq. 3).
    pub mean_q_over_characteristic: f64,
    /// Time step used (s).
    pub time_step: f64,
}

/// Runs every test. Each uses a fresh solver and a strength stream seeded by
/// `seed` + test index, so any test can be reproduced alone. The test is without
/// gravity, as the paper's calibration: the gravity of `config` is not used (a scenario
/// file that sets one is refused at validation).
pub fn run_single_particle(
    setup: &SingleParticleSetup,
    config: DemConfig,
    seed: u64,
) -> Result<SingleParticleSummary, SceneError> {
    run_tests(setup.count, seed, |s| crush_one(setup, config, s))
}

/// Runs `count` tests with `one(seed + k)`, which returns a test and its time step, and
/// summarises them.
pub(super) fn run_tests(
    count: usize,
    seed: u64,
    mut one: impl FnMut(u64) -> Result<(CrushTest, f64), SceneError>,
) -> Result<SingleParticleSummary, SceneError> {
    let mut tests = Vec::with_capacity(count);
    let mut dt = 0.0;
    for k in 0..count {
        let (test, step) = one(seed.wrapping_add(k as u64))?;
        dt = step;
        tests.push(test);
    }
    let q: Vec<f64> = tests.iter().map(|t| t.octahedral_shear).collect();
    let mean_ratio = tests
        .iter()
        .map(|t| t.octahedral_shear / t.characteristic_stress)
        .sum::<f64>()
        / tests.len() as f64;
    Ok(SingleParticleSummary {
        weibull_fit: fit_weibull(&q),
        mean_q_over_characteristic: mean_ratio,
        tests,
        time_step: dt,
    })
}

fn crush_one(
    setup: &SingleParticleSetup,
    config: DemConfig,
    seed: u64,
) -> Result<(CrushTest, f64), SceneError> {
    let r = 0.5 * setup.diameter;
    let mut dem = DemSolver::new(
        setup.materials.clone(),
        config.with_gravity(Vector::zeros()),
    );
    dem.add_particle(Sphere::at_rest(Vector::new(0.0, 0.0, r), r, setup.material));
    dem.add_wall(Wall::new(WallShape::Plane {
        point: Vector::zeros(),
        normal: Vector::z(),
    }));
    let top = dem.add_wall(
        Wall::new(WallShape::Plane {
            point: Vector::new(0.0, 0.0, 2.0 * r),
            normal: -Vector::z(),
        })
        .with_velocity(Vector::new(0.0, 0.0, -setup.platen_speed)),
    );
    let breakage = BreakageConfig {
        criterion: setup.criterion,
        mechanism: Mechanism::Split2,
        interval: 0.0,
        ..BreakageConfig::default()
    };
    let mut layer = CrushingLayer::new(setup.strength, breakage, seed);
    dem.prepare();
    layer.register(dem.particles());
    let strength = layer
        .strength_of(dem.particles().id[0])
        .unwrap_or(f64::INFINITY);
    // The particle breaks within this travel if its strength is below a thousand times
    // its mean: beyond, the test is reported as unstable rather than looping forever.
    let max_travel = 0.5 * r;
    loop {
        dem.step();
        let travel = dem.time() * setup.platen_speed;
        let found = layer.find_breakages(dem.particles(), &dem);
        if let Some(b) = found.first() {
            let f = 0.5 * (dem.walls()[top].force.z - dem.walls()[0].force.z);
            let d = setup.diameter;
            let test = CrushTest {
                diameter: d,
                failure_force: f,
                characteristic_stress: f / (d * d),
                octahedral_shear: b.principal.octahedral_shear(),
                strength,
                platen_travel: travel,
            };
            return Ok((test, dem.dt()));
        }
        if travel > max_travel || dem.steps() % 1000 == 0 && dem.check_finite().is_err() {
            return Err(SceneError::Unstable(format!(
                "single-particle test with seed {seed}: no failure after a platen travel of {travel:.3e} m (strength {strength:.3e} Pa)"
            )));
        }
    }
}
