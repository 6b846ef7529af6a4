//! Single-particle crushing tests (the paper's Fig. 1 calibration): 2 mm quartz grains
//! with Weibull strengths (m = 3.3, q0 = 37.5 MPa) are squeezed between two platens
//! until they break; the failure stresses are fitted with a Weibull distribution.
//!
//! Run: `cargo run --release --example crushing_test`

use rapier_crush::breakage::Criterion;
use rapier_crush::scenario::SingleParticleSetup;
use rapier_crush::scene::run_single_particle;
use rapier_crush::strength::StrengthModel;
use rapier_crush::{Damping, DemConfig, Material};

fn main() {
    let setup = SingleParticleSetup {
        materials: vec![Material::new(28e9, 0.25, 2650.0)],
        material: 0,
        diameter: 2e-3,
        count: 200,
        platen_speed: 0.01,
        strength: StrengthModel::weibull(3.3, 37.5e6, 2e-3),
        criterion: Criterion::OctahedralShear,
    };
    let config = DemConfig::default().with_damping(Damping::Local { alpha: 0.7 });
    let summary = run_single_particle(&setup, config, 2013).expect("every particle breaks");
    for t in summary.tests.iter().take(5) {
        println!(
            "F = {:7.2} N   F/d² = {:6.2} MPa   q = {:6.2} MPa   q/(F/d²) = {:.4}",
            t.failure_force,
            t.characteristic_stress / 1e6,
            t.octahedral_shear / 1e6,
            t.octahedral_shear / t.characteristic_stress
        );
    }
    println!("… {} tests in all", summary.tests.len());
    if let Some(fit) = summary.weibull_fit {
        println!(
            "Weibull fit of q at failure: m = {:.2} ± {:.2} (input 3.3), q0 = {:.2} MPa (input 37.5)",
            fit.modulus,
            fit.modulus_std_error,
            fit.q0 / 1e6
        );
    }
}
