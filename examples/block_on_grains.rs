//! A minimal rapier app with crushable grains: a steel block dropped at 3 m/s onto a bed
//! of 2 mm quartz grains resting on a rigid floor. The grains use the project's
//! Hertz–Mindlin contacts (`rapier-hertz`); the block, the floor and the walls are
//! ordinary rapier bodies. Every breakage is printed as it happens.
//!
//! ```text
//! cargo run --release --example block_on_grains
//! ```

use rapier3d_f64::prelude::*;
use rapier_crush::rapier::{CrushableGrains, GrainsConfig};
use rapier_crush::{BreakageConfig, Damping, Material, Sphere, StrengthModel, Vector};

fn main() {
    let mut world = PhysicsWorld::new();
    world.gravity = rapier3d_f64::math::Vector::new(0.0, 0.0, -9.81);
    let floor = world.insert_body(RigidBodyBuilder::fixed());
    world.insert_collider(
        ColliderBuilder::halfspace(nalgebra::Unit::new_unchecked(rapier3d_f64::math::Vector::Z)),
        Some(floor),
    );

    // Quartz grains, strengths as in McDowell & de Bono (2013): Weibull m = 3.3,
    // q0 = 37.5 MPa at d0 = 2 mm, volume size law; broken grains split in two.
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let mut grains = CrushableGrains::new(
        vec![quartz],
        GrainsConfig::default()
            .with_damping(Damping::Local { alpha: 0.3 })
            // Fragments push apart over 20 µs instead of at once (the pressure spike).
            .with_release_time(2e-5),
        Some((
            StrengthModel::weibull(3.3, 37.5e6, 2e-3).with_comminution_limit(0.5e-3),
            BreakageConfig {
                interval: 1e-5,
                ..BreakageConfig::default()
            },
        )),
        2013,
    );

    // A 6 × 6 square stack of grains (r = 1 mm), two layers, touching.
    let r = 1e-3;
    for layer in 0..2 {
        for i in 0..6 {
            for j in 0..6 {
                let x = Vector::new(
                    (i as f64 - 2.5) * 2.0 * r,
                    (j as f64 - 2.5) * 2.0 * r,
                    r + layer as f64 * 2.0 * r,
                );
                grains.insert_grain(&mut world, Sphere::at_rest(x, r, 0));
            }
        }
    }

    // The app's own body: a 12 mm steel cube just above the bed, falling at 3 m/s.
    let (block, _) = world.insert(
        RigidBodyBuilder::dynamic()
            .translation(rapier3d_f64::math::Vector::new(
                0.0,
                0.0,
                4.0 * r + 6e-3 + 1e-6,
            ))
            .linvel(rapier3d_f64::math::Vector::new(0.0, 0.0, -3.0))
            .can_sleep(false),
        ColliderBuilder::cuboid(6e-3, 6e-3, 6e-3).density(7800.0),
    );

    println!(
        "{} grains, time step {:.3e} s",
        grains.particles().len(),
        grains.time_step()
    );
    let mut broken = 0;
    while grains.time() < 5e-4 {
        for b in grains.step(&mut world, &(), &()).broken {
            broken += 1;
            let e = &b.event;
            println!(
                "t = {:.2} µs: grain {} (generation {}, d = {:.2} mm) broke at q = {:.1} MPa ≥ strength {:.1} MPa into {} fragments",
                e.time * 1e6,
                e.particle,
                e.generation,
                e.diameter * 1e3,
                e.q / 1e6,
                e.strength / 1e6,
                b.fragments.len()
            );
        }
    }
    let z = world.bodies[block].translation().z;
    println!(
        "after {:.0} µs: {broken} breakages, {} grains, block at z = {:.3} mm",
        grains.time() * 1e6,
        grains.particles().len(),
        z * 1e3
    );
}
