//! Two glass spheres collide head-on (Chung & Ooi 2011, test 1). The simulated peak
//! overlap, peak force and contact duration are printed beside Hertz theory.
//!
//! Run: `cargo run --release --example hertz_impact`

use rapier_crush::contact_law::hertz::HertzImpact;
use rapier_crush::material::{effective_mass, effective_radius, EffectiveModuli};
use rapier_crush::scenario::ImpactSetup;
use rapier_crush::scene::run_impact;
use rapier_crush::{DemConfig, Material, Sphere, TimeStep, Vector};

fn main() {
    let glass = Material::from_young(4.8e10, 0.2, 2800.0);
    let (r, v) = (0.01, 10.0); // m, m/s each
    let ball = |x: f64, vx: f64| Sphere {
        velocity: Vector::new(vx, 0.0, 0.0),
        ..Sphere::at_rest(Vector::new(x, 0.0, 0.0), r, 0)
    };
    let setup = ImpactSetup {
        materials: vec![glass],
        spheres: vec![ball(-r - 1e-5, v), ball(r + 1e-5, -v)],
        walls: vec![],
        duration: 1e-4,
    };
    let config = DemConfig::default().with_time_step(TimeStep::Safety(0.02));
    let summary = run_impact(&setup, config).expect("a stable run");

    let m = glass.sphere_mass(r);
    let e = EffectiveModuli::between(&glass, &glass).young;
    let theory = HertzImpact::new(effective_mass(m, m), effective_radius(r, r), e, 2.0 * v);
    let c = &summary.contacts[0];
    println!("{} steps of {:.3e} s", summary.steps, summary.time_step);
    println!(
        "{:<18} {:>14} {:>14} {:>9}",
        "", "simulated", "Hertz", "error"
    );
    for (name, sim, th) in [
        ("max overlap (m)", c.max_overlap, theory.max_overlap),
        ("max force (N)", c.max_normal_force, theory.max_force),
        ("duration (s)", c.duration, theory.duration),
    ] {
        println!(
            "{name:<18} {sim:>14.6e} {th:>14.6e} {:>8.3}%",
            100.0 * (sim / th - 1.0)
        );
    }
    println!(
        "rebound speed {:.6} m/s (restitution 1 without damping)",
        -summary.particles[0].velocity[0]
    );
}
