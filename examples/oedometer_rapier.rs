//! A crushing oedometer run through `rapier-hertz`: a sample of 2 mm quartz grains is
//! prepared by the project's solver (radius expansion, platen seating), handed to a
//! rapier world as crushable grains inside analytic walls (the cylinder and the two
//! platens), and loaded in 1 MPa steps by a stress servo; at each level it prints σ, e
//! and the particle count once the stress holds and no grain is breaking.
//!
//! ```text
//! cargo run --release --example oedometer_rapier
//! ```

use rand::SeedableRng;
use rapier3d_f64::prelude::*;
use rapier_crush::analysis::voids_ratio;
use rapier_crush::rapier::{CrushableGrains, GrainsConfig};
use rapier_crush::scenario::Scenario;
use rapier_crush::scene::{prepare_oedometer, PlatenServo};
use rapier_crush::{BreakageConfig, Sphere};

/// A smaller and weaker cousin of `scenarios/silica_sand.json`, so that grains break
/// within a few levels: 120 grains in a 15 mm cell, q0 = 15 MPa.
const SCENARIO: &str = r#"{
  "kind": "oedometer", "seed": 1,
  "materials": { "quartz": { "shear_modulus": 28.0e9, "poisson_ratio": 0.25, "density": 2650.0 } },
  "friction": { "particle": 0.5, "wall": 0.0 },
  "damping": { "model": "local", "alpha": 0.7 },
  "oedometer": { "diameter": 0.015, "height": 0.008 },
  "sample": { "count": 120, "diameter": 0.002, "initial_voids_ratio": 0.85 },
  "strength": { "distribution": "weibull", "modulus": 3.3, "q0": 15.0e6, "reference_diameter": 0.002, "size_law": "volume", "comminution_limit": null },
  "breakage": { "criterion": "octahedral_shear", "fragments": 2, "interval": 0.0005 },
  "loading": { "increment": 1.0e6, "max_stress": 4.0e6, "max_platen_speed": 0.1, "unload": false }
}"#;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scenario = Scenario::from_json(SCENARIO)?;
    let setup = scenario.oedometer_setup()?;
    let config = scenario.common.dem_config();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(scenario.common.seed);
    let prepared = prepare_oedometer(&setup, config, 0.0, 1e4, &mut rng)?;
    let (dem, area) = (prepared.dem, prepared.area);
    let solid = dem.particles().solid_volume();

    // The grains go into a rapier world; the cell's walls stay exact analytic walls.
    let mut world = PhysicsWorld::new();
    world.gravity = rapier3d_f64::math::Vector::ZERO;
    let mut grains = CrushableGrains::new(
        setup.materials.clone(),
        GrainsConfig::default()
            .with_friction(config.particle_friction)
            .with_damping(config.damping),
        Some((setup.strength, BreakageConfig { ..setup.breakage })),
        scenario.common.seed,
    );
    for wall in dem.walls() {
        grains.add_wall(*wall)?;
    }
    let p = dem.particles();
    for i in 0..p.len() {
        let sphere = Sphere::at_rest(p.position[i], p.radius[i], p.material[i]);
        grains.insert_grain(&mut world, sphere);
    }
    let platen = 2;
    println!(
        "prepared {} grains, e0 = {:.4}",
        p.len(),
        voids_ratio(area, dem.walls()[platen].shape.origin().z, solid)
    );

    // The oedometer's own servo law: speed ∝ stress error, capped, acceleration-limited.
    let mut servo = PlatenServo::new(0.1, 0.2e6);
    let mut broken = 0;
    for level in 1..=4 {
        let target = level as f64 * 1e6;
        let mut quiet = 0.0;
        loop {
            let stress = grains.walls()[platen].force.z / area;
            let speed = servo.next_speed(world.integration_parameters.dt, stress, target);
            grains.walls_mut()[platen].velocity.z = -speed;
            let report = grains.step(&mut world, &(), &());
            broken += report.broken.len();
            quiet = if report.broken.is_empty() {
                quiet + world.integration_parameters.dt
            } else {
                0.0
            };
            let held = (stress / target - 1.0).abs() < 0.005 && speed.abs() < 0.001;
            // Settled: the stress holds and a whole breakage interval passed without a break.
            if held && quiet > setup.breakage.interval {
                break;
            }
        }
        let h = grains.walls()[platen].shape.origin().z;
        println!(
            "σ = {:.1} MPa  e = {:.4}  grains = {}  breakages = {broken}  t = {:.4} s",
            target / 1e6,
            voids_ratio(area, h, solid),
            grains.particles().len(),
            grains.time()
        );
    }
    Ok(())
}
