//! Numerical stability on stiff and extreme cases: soft to very stiff materials, 10 m/s
//! impacts, a 1000:1 size ratio in contact, fragments born with each mechanism's
//! overlap, and time steps up to and past the stability limit. In every case the state
//! stays finite, nothing leaves its container, mass is conserved, and without damping
//! the energy drift is printed and bounded; past the limit a fixed step stops the run
//! with a message naming the cause, and a safety-factor step lowers itself and says so.

use rapier_crush::breakage::Mechanism;
use rapier_crush::scenario::ImpactSetup;
use rapier_crush::scene::{run_impact, ImpactSummary};
use rapier_crush::solver::timestep::rayleigh_time;
use rapier_crush::{
    DemConfig, DemSolver, Material, Sphere, TimeStep, Vector, Wall, WallMaterial, WallShape,
};

fn floor() -> Wall {
    Wall::new(WallShape::Plane {
        point: Vector::zeros(),
        normal: Vector::z(),
    })
    .with_material(WallMaterial::Rigid)
}

/// A sphere of radius `r` (m) dropped at `v` (m/s) on a rigid floor, run long enough
/// for the contact to end.
fn drop(m: Material, r: f64, v: f64, time_step: TimeStep) -> Result<ImpactSummary, String> {
    let setup = ImpactSetup {
        materials: vec![m],
        spheres: vec![Sphere {
            velocity: Vector::new(0.0, 0.0, -v),
            ..Sphere::at_rest(Vector::new(0.0, 0.0, r * 1.0001), r, 0)
        }],
        walls: vec![floor()],
        duration: 0.0,
    };
    let hertz = rapier_crush::contact_law::hertz::HertzImpact::new(
        m.sphere_mass(r),
        r,
        rapier_crush::material::EffectiveModuli::with_wall(&m, &WallMaterial::Rigid).young,
        v,
    );
    let setup = ImpactSetup {
        duration: 2.0 * hertz.duration + 2e-4 * r / v,
        ..setup
    };
    run_impact(&setup, DemConfig::default().with_time_step(time_step)).map_err(|e| e.to_string())
}

fn energy_drift(s: &ImpactSummary) -> f64 {
    s.kinetic_energy[1] / s.kinetic_energy[0] - 1.0
}

#[test]
fn soft_to_very_stiff_materials_rebound_elastically() {
    for g in [10e6, 1e9, 100e9, 1000e9] {
        let m = Material::new(g, 0.25, 2650.0);
        let s = drop(m, 1e-3, 1.0, TimeStep::Safety(0.2)).unwrap();
        let drift = energy_drift(&s);
        eprintln!(
            "G = {g:.0e} Pa: dt = {:.3e} s, energy drift {drift:.2e}",
            s.time_step
        );
        assert!(s.contacts[0].ended, "G = {g:e}: the contact must end");
        // At 0.2 T_R the error grows as the impact speed nears the wave speed √(G/ρ)
        // (61 m/s for G = 10 MPa): the Rayleigh time knows nothing of the speed.
        assert!(drift.abs() < 1e-2, "G = {g:e}: energy drift {drift:e}");
        assert!(
            s.particles[0].velocity[2] > 0.99,
            "G = {g:e}: {:?}",
            s.particles[0]
        );
    }
}

#[test]
fn a_ten_metre_per_second_impact_conserves_energy() {
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let s = drop(quartz, 1e-3, 10.0, TimeStep::Safety(0.2)).unwrap();
    let drift = energy_drift(&s);
    eprintln!(
        "10 m/s: energy drift {drift:.2e}, peak overlap δ/r = {:.3e}",
        s.contacts[0].max_overlap / 1e-3
    );
    assert!(drift.abs() < 1e-3, "{drift:e}");
}

/// A 1 µm sphere hitting a 1 mm sphere at rest: the step follows the small one, both
/// stay finite, momentum and energy are conserved.
#[test]
fn a_thousand_to_one_size_ratio_in_contact() {
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let (big, small) = (1e-3, 1e-6);
    let setup = ImpactSetup {
        materials: vec![quartz],
        spheres: vec![
            Sphere::at_rest(Vector::zeros(), big, 0),
            Sphere {
                velocity: Vector::new(0.0, 0.0, -1.0),
                ..Sphere::at_rest(Vector::new(0.0, 0.0, big + small * 1.01), small, 0)
            },
        ],
        walls: vec![],
        duration: 2e-8,
    };
    let s = run_impact(&setup, DemConfig::default()).unwrap();
    let drift = energy_drift(&s);
    eprintln!(
        "1000:1: dt = {:.3e} s, energy drift {drift:.2e}",
        s.time_step
    );
    assert!(s.contacts[0].ended);
    assert!(drift.abs() < 1e-3, "{drift:e}");
    assert!(s.particles[1].velocity[2] > 0.99, "{:?}", s.particles[1]);
}

/// The fragments of a grain of radius `r` (m), placed by `mechanism` for a stress state
/// with distinct principal values (σ₁ along z), as spheres in a solver with no walls.
fn fragments(mechanism: Mechanism, r: f64, time_step: TimeStep) -> DemSolver {
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let sigma = rapier_crush::Matrix::from_diagonal(&Vector::new(1e6, 2e6, 3e6));
    let principal = rapier_crush::PrincipalStress::of(&sigma);
    let f = mechanism.fragment_radius(r);
    let mut dem = DemSolver::new(
        vec![quartz],
        DemConfig::default()
            .with_friction(0.0)
            .with_time_step(time_step),
    );
    for o in mechanism.offsets(r, &principal) {
        dem.add_particle(Sphere::at_rest(o, f, 0));
    }
    dem.prepare();
    dem
}

/// Fragments born with each mechanism's overlap fly apart without damping: the state
/// stays finite, momentum stays zero and the total energy (kinetic plus elastic) stays
/// that of their initial overlaps, to an error that falls as the step is refined. The
/// release is violent — the 2 mm quartz grain's two fragments store 18.8 J — and the
/// Hertz force stiffens with the overlap, so at the default 0.2 T_R the error is a few
/// per cent (printed); the assertion is on convergence and on the fine step.
#[test]
fn fragments_with_each_mechanisms_overlap_conserve_energy_as_the_step_shrinks() {
    for mechanism in [
        Mechanism::Split2,
        Mechanism::Trilateral3,
        Mechanism::Quadrilateral4,
    ] {
        let mut errors = Vec::new();
        for safety in [0.2, 0.05, 0.0125] {
            let mut dem = fragments(mechanism, 1e-3, TimeStep::Safety(safety));
            let stored = dem.contact_energy();
            let (limit, dt) = (dem.stability_limit(), dem.dt());
            while dem.time() < 1e-5 {
                dem.step();
            }
            dem.check_finite().unwrap();
            let p = dem.particles();
            let ke = p.kinetic_energy();
            let rel = (ke + dem.contact_energy()) / stored - 1.0;
            eprintln!(
                "{mechanism:?} at {safety} T_R: {} fragments, stored {stored:.3e} J, energy error {rel:.2e}, dt {dt:.3e} s vs limit {limit:.3e} s",
                p.len()
            );
            assert!(
                dt < limit,
                "the step must be below the limit of the new contacts"
            );
            let momentum_scale = (2.0 * ke * p.total_mass()).sqrt();
            assert!(
                p.momentum().norm() < 1e-12 * momentum_scale,
                "{:?}",
                p.momentum()
            );
            errors.push(rel.abs());
        }
        assert!(
            errors[1] < errors[0] && errors[2] < errors[1],
            "{mechanism:?}: {errors:?}"
        );
        assert!(errors[2] < 1e-3, "{mechanism:?}: {errors:?}");
    }
}

/// Fixed steps at and past the stability limit of a 1 m/s quartz impact: below it the
/// run is accurate, past it the run stops with a message naming the time step and the
/// limit — it never returns a silently wrong result.
#[test]
fn a_fixed_step_past_the_limit_stops_with_a_clear_message() {
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let t_r = rayleigh_time(1e-3, &quartz, 1.0);
    let mut largest_stable = 0.0;
    for factor in [0.1, 0.2, 0.5, 1.0, 2.0, 5.0] {
        match drop(quartz, 1e-3, 1.0, TimeStep::Fixed(factor * t_r)) {
            Ok(s) => {
                let drift = energy_drift(&s);
                eprintln!("dt = {factor} T_R: energy drift {drift:.2e}");
                assert!(
                    drift.abs() < 0.05,
                    "dt = {factor} T_R ran but drifted {drift:e}"
                );
                largest_stable = factor;
            }
            Err(msg) => {
                eprintln!("dt = {factor} T_R: stopped: {msg}");
                assert!(msg.contains("stability limit"), "{msg}");
                assert!(msg.contains("fixed time step"), "{msg}");
            }
        }
    }
    eprintln!("largest fixed step that ran: {largest_stable} T_R");
    assert!(largest_stable >= 0.2, "the default 0.2 T_R must run");
    assert!(largest_stable < 5.0, "5 T_R cannot be stable");
}

/// Fragments' heavy overlaps are stiffer than any ordinary contact: at a safety factor
/// of 1 T_R the step exceeds their stability limit, and the solver lowers it by itself
/// before the first step, counts it, and the release stays bounded.
#[test]
fn a_step_past_the_fragments_limit_is_lowered_and_reported() {
    let rule = fragments(Mechanism::Split2, 1e-3, TimeStep::Safety(1.0));
    let (stored, limit) = (rule.contact_energy(), rule.stability_limit());
    let rayleigh = 5.0 * fragments(Mechanism::Split2, 1e-3, TimeStep::Safety(0.2)).dt();
    let mut dem = rule;
    while dem.time() < 1e-5 {
        dem.step();
        dem.enforce_stability().unwrap();
    }
    dem.check_finite().unwrap();
    let ke = dem.particles().kinetic_energy();
    eprintln!(
        "Split2 at 1 T_R = {rayleigh:.3e} s > limit {limit:.3e} s: {} reductions, dt {:.3e} s; kinetic {ke:.3e} J of {stored:.3e} J stored",
        dem.time_step_reductions(),
        dem.dt()
    );
    assert!(
        rayleigh > limit,
        "test setup: 1 T_R must be past the fragments' limit"
    );
    assert!(dem.time_step_reductions() > 0);
    assert!(dem.dt() <= 0.5 * limit * (1.0 + 1e-12));
    assert!((ke / stored - 1.0).abs() < 0.2, "{ke:e} vs {stored:e}");
}

/// An elastic oedometer (grains that cannot break) loaded to 100 MPa and beyond: the
/// state stays finite, every grain stays in the cell, mass is exact, and the step stays
/// below the contacts' stability limit as the overlaps grow.
#[test]
fn an_elastic_oedometer_holds_at_100_mpa_and_beyond() {
    use rand::SeedableRng;
    use rapier_crush::scenario::Scenario;
    let text = r#"{
      "kind": "oedometer", "seed": 5,
      "materials": { "quartz": { "shear_modulus": 28.0e9, "poisson_ratio": 0.25, "density": 2650.0 } },
      "friction": { "particle": 0.5, "wall": 0.0 },
      "damping": { "model": "local", "alpha": 0.7 },
      "oedometer": { "diameter": 0.012, "height": 0.008 },
      "sample": { "count": 100, "diameter": 0.002, "initial_voids_ratio": 0.85 },
      "strength": { "distribution": "single", "modulus": 3.3, "q0": 1.0e12, "reference_diameter": 0.002, "size_law": "volume", "comminution_limit": null },
      "breakage": { "criterion": "octahedral_shear", "fragments": 2, "interval": 0.003 },
      "loading": { "increment": 25.0e6, "max_stress": 150.0e6, "max_platen_speed": 0.1, "unload": false }
    }"#;
    let s = Scenario::from_json(text).unwrap();
    let setup = s.oedometer_setup().unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let prepared =
        rapier_crush::scene::prepare_oedometer(&setup, s.common.dem_config(), 0.0, 1e5, &mut rng)
            .unwrap();
    let (mut dem, area) = (prepared.dem, prepared.area);
    let (mass0, solid) = (dem.particles().total_mass(), dem.particles().solid_volume());
    let mut servo = rapier_crush::scene::PlatenServo::new(0.1, 5e6);
    for target in [25e6, 50e6, 100e6, 150e6] {
        let mut held = false;
        for k in 0..400_000u64 {
            let stress = dem.walls()[2].force.z / area;
            servo.update(&mut dem, 2, stress, target);
            dem.step();
            if k % 100 == 0 {
                dem.enforce_stability().unwrap();
            }
            if k % 1000 == 999 && (stress / target - 1.0).abs() < 0.005 && servo.speed.abs() < 1e-3
            {
                held = true;
                break;
            }
        }
        dem.check_finite().unwrap();
        assert_eq!(dem.buried_in_walls(), 0, "no grain inside a wall");
        let e = rapier_crush::analysis::voids_ratio(area, dem.walls()[2].shape.origin().z, solid);
        eprintln!(
            "σ = {:.0} MPa: e = {e:.4}, held {held}, dt {:.3e} s, limit {:.3e} s, deepest wall overlap δ/r {:.3}, {} step reductions",
            target / 1e6,
            dem.dt(),
            dem.stability_limit(),
            dem.deepest_wall_overlap(),
            dem.time_step_reductions()
        );
        assert!(held, "the stress must hold at {target:e} Pa");
        assert!(dem.dt() < dem.stability_limit());
    }
    assert!((dem.particles().total_mass() / mass0 - 1.0).abs() < 1e-14);
}

/// The largest stable fixed step of each rapier variant on the 1 m/s quartz impact,
/// against the Rayleigh time: `rapier-hertz` has `dem`'s limit and stops with the same
/// kind of message past it; `rapier-native`'s constraints have no such limit (its error
/// is printed, not bounded: see `docs/accuracy`).
#[cfg(feature = "rapier")]
#[test]
fn the_rapier_variants_past_the_stability_limit() {
    use rapier_crush::rapier::ContactMode;
    use rapier_crush::scene::run_impact_rapier;
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let (r, v) = (1e-3, 1.0);
    let t_r = rayleigh_time(r, &quartz, 1.0);
    let setup = ImpactSetup {
        materials: vec![quartz],
        spheres: vec![Sphere {
            velocity: Vector::new(0.0, 0.0, -v),
            ..Sphere::at_rest(Vector::new(0.0, 0.0, r * 1.0001), r, 0)
        }],
        walls: vec![floor()],
        duration: 2e-5,
    };
    let mut largest = 0.0;
    for factor in [0.5, 1.0, 2.0, 5.0] {
        let config = DemConfig::default().with_time_step(TimeStep::Fixed(factor * t_r));
        match run_impact_rapier(&setup, config, ContactMode::Hertz) {
            Ok(s) => {
                let drift = energy_drift(&s);
                eprintln!("rapier-hertz at {factor} T_R: energy drift {drift:.2e}");
                assert!(drift.abs() < 0.05, "{factor} T_R ran but drifted {drift:e}");
                largest = factor;
            }
            Err(e) => {
                let msg = e.to_string();
                eprintln!("rapier-hertz at {factor} T_R: stopped: {msg}");
                assert!(msg.contains("stability limit"), "{msg}");
            }
        }
        let native = run_impact_rapier(&setup, config, ContactMode::Native)
            .map(|s| format!("rebound {:.3} m/s", s.particles[0].velocity[2]))
            .unwrap_or_else(|e| e.to_string());
        eprintln!("rapier-native at {factor} T_R: {native}");
    }
    eprintln!("rapier-hertz: largest fixed step that ran {largest} T_R");
    assert!((1.0..5.0).contains(&largest));
}

/// A 0.1 mm quartz sphere squeezed between two rigid platens closing at 0.05 m/s each,
/// to an overlap of 30 % of its radius on each side, with a step of one Rayleigh time:
/// its contacts stiffen (k ∝ √δ) past the step's limit within a few hundred steps.
/// Only `step` is called, as an embedding app would. Returns the solver and the largest
/// off-centre drift of the sphere (m), which an unstable step makes grow without bound.
fn squeeze(density_scaling: Option<f64>) -> (DemSolver, f64) {
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let r = 1e-4;
    let mut config = DemConfig::default()
        .with_friction(0.0)
        .with_time_step(TimeStep::Safety(1.0));
    if let Some(target) = density_scaling {
        config = config.with_density_scaling(target);
    }
    let mut dem = DemSolver::new(vec![quartz], config);
    dem.add_wall(floor());
    let mut lid = Wall::new(WallShape::Plane {
        point: Vector::new(0.0, 0.0, 2.0 * r),
        normal: -Vector::z(),
    });
    lid.velocity = Vector::new(0.0, 0.0, -0.05);
    dem.add_wall(lid);
    dem.walls_mut()[0].velocity = Vector::new(0.0, 0.0, 0.05);
    dem.add_particle(Sphere::at_rest(Vector::new(0.0, 0.0, r), r, 0));
    let mut drift = 0.0_f64;
    while dem.walls()[1].shape.origin().z - dem.walls()[0].shape.origin().z > 1.4 * r {
        dem.step();
        assert!(
            dem.dt() <= dem.stability_limit(),
            "step {}: dt {:.3e} s past the limit {:.3e} s",
            dem.steps(),
            dem.dt(),
            dem.stability_limit()
        );
        dem.check_finite().unwrap();
        drift = drift.max((dem.particles().position[0].z - r).abs());
    }
    (dem, drift)
}

/// A contact that stiffens between two steps is caught at the next one: without density
/// scaling the step is lowered, with it the sphere's inertia is raised and the step
/// stays at the target. Either way the sphere stays centred between the platens.
#[test]
fn a_contact_stiffening_past_the_limit_is_caught_at_the_next_step() {
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let t_r = rayleigh_time(1e-4, &quartz, 1.0);
    let (lowered, drift) = squeeze(None);
    eprintln!(
        "no scaling: dt {:.3e} s from T_R {t_r:.3e} s, {} reductions, drift {drift:.2e} m",
        lowered.dt(),
        lowered.time_step_reductions()
    );
    assert!(
        lowered.time_step_reductions() > 0,
        "test setup: the limit must be crossed"
    );
    assert_eq!(lowered.inertia_raises(), 0);
    assert!(drift < 1e-9, "{drift:e}");

    let (scaled, drift) = squeeze(Some(2.0 * t_r));
    eprintln!(
        "scaling to 2 T_R: dt {:.3e} s, {} inertia raises, mass scale {:.3}, drift {drift:.2e} m",
        scaled.dt(),
        scaled.inertia_raises(),
        scaled.particles().mass_scale[0]
    );
    assert_eq!(scaled.time_step_reductions(), 0);
    assert!(scaled.inertia_raises() > 0);
    assert!((scaled.dt() / (2.0 * t_r) - 1.0).abs() < 1e-12);
    assert!(scaled.particles().mass_scale[0] > 4.0);
    assert!(drift < 1e-9, "{drift:e}");
}

/// A raise lasts until the particle set next changes: then every inertia is recomputed
/// from the density-scaling rule, and a sphere still pressed that deep is raised again
/// before the next step. So `inertia_raises` counts raises, not particles: a fine that
/// stays stiff through a level counts once for each breakage pass, which is how four
/// fragments' 30 MPa run came to 7,241 (`docs/results.md`). The re-raise also keeps
/// the step: it is not lowered, and the stability limit stays above it.
#[test]
fn a_change_of_the_particle_set_raises_a_stiff_sphere_again() {
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let t_r = rayleigh_time(1e-4, &quartz, 1.0);
    let (mut dem, _) = squeeze(Some(2.0 * t_r));
    let (raises, raised) = (dem.inertia_raises(), dem.particles().mass_scale[0]);
    assert!(raised > 4.0, "test setup: the sphere must have been raised");
    // Only marks the particle set changed, as a breakage pass does.
    dem.particles_mut();
    dem.prepare();
    let again = dem.particles().mass_scale[0];
    eprintln!(
        "mass scale {raised:.3} before the change, {again:.3} after; raises {raises} -> {}",
        dem.inertia_raises()
    );
    assert_eq!(dem.inertia_raises(), raises + 1);
    assert!(again > 4.0, "the rule's own scale is 4; {again}");
    assert_eq!(dem.time_step_reductions(), 0);
    assert!(dem.dt() <= dem.stability_limit());
}

/// Raising a particle's inertia never adds momentum or energy. A 1 mm grain at 1 m/s
/// hits a resting 1 µm fine, with the step at the grain's Rayleigh time and density
/// scaling to it, so the fine's contact stiffens past the limit mid-collision and its
/// inertia is raised. Without damping, the total momentum (inertial masses) is conserved
/// to round-off through the raise, and once the two have separated the kinetic energy
/// exceeds the initial one by no more than velocity Verlet's error for a contact this
/// short: the raise puts ω dt at 1, so the collision lasts 4 steps, which leaves
/// 1.2e-4 (17 steps at a tenth of the step: 1.8e-6). Keeping the fine's velocity at
/// the raise instead changed the momentum by 3e-2 and left 7.2e-2 more energy.
#[test]
fn an_inertia_raise_adds_neither_momentum_nor_energy() {
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let (r, fine) = (1e-3, 1e-6);
    let t_r = rayleigh_time(r, &quartz, 1.0);
    let config = DemConfig::default()
        .with_friction(0.0)
        .with_time_step(TimeStep::Safety(1.0))
        .with_density_scaling(t_r);
    let mut dem = DemSolver::new(vec![quartz], config);
    let mut grain = Sphere::at_rest(Vector::new(-r - 1e-7, 0.0, 0.0), r, 0);
    grain.velocity = Vector::new(1.0, 0.0, 0.0);
    dem.add_particle(grain);
    dem.add_particle(Sphere::at_rest(Vector::new(fine, 0.0, 0.0), fine, 0));
    dem.prepare();
    let p0 = dem.particles().momentum().x;
    let e0 = dem.particles().kinetic_energy() + dem.contact_energy();
    let (mut worst_p, mut worst_e) = (0.0_f64, f64::NEG_INFINITY);
    while dem.particles().position[1].x - dem.particles().position[0].x < r + 10.0 * fine {
        dem.step();
        dem.check_finite().unwrap();
        let p = dem.particles();
        worst_p = worst_p.max((p.momentum().x / p0 - 1.0).abs());
        worst_e = worst_e.max((p.kinetic_energy() + dem.contact_energy()) / e0 - 1.0);
        assert!(dem.steps() < 100_000, "the fine never separated");
    }
    assert_eq!(dem.contact_energy(), 0.0);
    let excess = dem.particles().kinetic_energy() / e0 - 1.0;
    eprintln!(
        "{} inertia raises to a fine mass scale of {:.3e}; momentum error {worst_p:.2e}, energy after {excess:.2e} (at worst {worst_e:.2e} during the contact), fine at {:.3} m/s",
        dem.inertia_raises(),
        dem.particles().mass_scale[1],
        dem.particles().velocity[1].x
    );
    assert!(
        dem.inertia_raises() > 0,
        "test setup: the limit must be crossed"
    );
    assert!(worst_p < 1e-12, "momentum changed by {worst_p:e}");
    assert!(excess < 1e-3, "energy rose by {excess:e}");
}
