//! The single-particle crushing test through the rapier variants: the same test and
//! summary as [`run_single_particle`](super::run_single_particle), with the grain in a
//! rapier world. In `rapier-hertz` the platens are analytic walls; in `rapier-native`
//! they are half-space colliders on a fixed and a velocity-driven kinematic body.

use super::error::SceneError;
use super::single_particle::{run_tests, CrushTest, SingleParticleSummary};
use crate::breakage::{BreakageConfig, Mechanism};
use crate::contacts::Partner;
use crate::math::Vector;
use crate::particles::Sphere;
use crate::rapier::{ContactMode, CrushableGrains, GrainsConfig};
use crate::scenario::SingleParticleSetup;
use crate::solver::DemConfig;
use crate::walls::{Wall, WallShape};
use rapier3d_f64::dynamics::RigidBodyBuilder;
use rapier3d_f64::geometry::ColliderBuilder;
use rapier3d_f64::pipeline::PhysicsWorld;

/// Runs every test through a rapier variant; test k uses the strength stream seeded by
/// `seed` + k, as with `dem`, so the two see the same strengths. Without gravity, as
/// [`run_single_particle`](super::run_single_particle).
pub fn run_single_particle_rapier(
    setup: &SingleParticleSetup,
    config: DemConfig,
    seed: u64,
    mode: ContactMode,
) -> Result<SingleParticleSummary, SceneError> {
    run_tests(setup.count, seed, |s| crush_one(setup, config, s, mode))
}

fn z(v: f64) -> rapier3d_f64::math::Vector {
    rapier3d_f64::math::Vector::new(0.0, 0.0, v)
}

fn crush_one(
    setup: &SingleParticleSetup,
    config: DemConfig,
    seed: u64,
    mode: ContactMode,
) -> Result<(CrushTest, f64), SceneError> {
    let r = 0.5 * setup.diameter;
    let mut world = PhysicsWorld::new();
    world.gravity = z(0.0);
    let breakage = BreakageConfig {
        criterion: setup.criterion,
        mechanism: Mechanism::Split2,
        interval: 0.0,
        ..BreakageConfig::default()
    };
    let mut grains = CrushableGrains::new(
        setup.materials.clone(),
        GrainsConfig::from_dem(&config, mode),
        Some((setup.strength, breakage)),
        seed,
    );
    let speed = setup.platen_speed;
    let platens = [(0.0, 1.0, 0.0), (2.0 * r, -1.0, -speed)];
    let mut colliders = Vec::new();
    match mode {
        ContactMode::Hertz => {
            for (h, n, v) in platens {
                let plate = Wall::new(WallShape::Plane {
                    point: Vector::new(0.0, 0.0, h),
                    normal: Vector::new(0.0, 0.0, n),
                })
                .with_velocity(Vector::new(0.0, 0.0, v));
                grains
                    .add_wall(plate)
                    .map_err(|e| SceneError::Unstable(e.to_string()))?;
            }
        }
        ContactMode::Native => {
            for (h, n, v) in platens {
                let body = if v == 0.0 {
                    RigidBodyBuilder::fixed()
                } else {
                    RigidBodyBuilder::kinematic_velocity_based().linvel(z(v))
                };
                let body = world.insert_body(body.translation(z(h)));
                let shape = ColliderBuilder::halfspace(nalgebra::Unit::new_unchecked(z(n)));
                colliders.push(world.insert_collider(shape, Some(body)));
            }
        }
    }
    let (_, grain) = grains.insert_grain(
        &mut world,
        Sphere::at_rest(Vector::new(0.0, 0.0, r), r, setup.material),
    );
    let strength = grains
        .layer()
        .and_then(|l| l.strength_of(grains.particles().id[0]))
        .unwrap_or(f64::INFINITY);
    let max_travel = 0.5 * r;
    // Which platen (0 bottom, 1 top) a contact partner is.
    let platen_of = |g: &CrushableGrains, k: usize| -> Option<usize> {
        if colliders.is_empty() {
            return (k < 2).then_some(k);
        }
        let c = g.other_collider(k)?;
        colliders.iter().position(|&h| h == c)
    };
    loop {
        let report = grains.step(&mut world, &(), &());
        let travel = grains.time() * speed;
        if let Some(b) = report.broken.first() {
            // The mean of the two platen forces on the grain at the positions the pass
            // tested (bottom pushes up, top pushes down).
            let mut f = 0.0;
            for c in grains.contacts() {
                if let Partner::Wall(k) = c.partner {
                    match platen_of(&grains, k) {
                        Some(0) => f += 0.5 * c.force.z,
                        Some(_) => f -= 0.5 * c.force.z,
                        None => {}
                    }
                }
            }
            let d = setup.diameter;
            let test = CrushTest {
                diameter: d,
                failure_force: f,
                characteristic_stress: f / (d * d),
                octahedral_shear: b.event.q,
                strength,
                platen_travel: travel,
            };
            return Ok((test, world.integration_parameters.dt));
        }
        let finite = grains.particles().check_finite(grains.time()).is_ok();
        if travel > max_travel || !finite || grains.grain_of(grain).is_none() {
            return Err(SceneError::Unstable(format!(
                "single-particle test with seed {seed}: no failure after a platen travel of {travel:.3e} m (strength {strength:.3e} Pa)"
            )));
        }
    }
}
