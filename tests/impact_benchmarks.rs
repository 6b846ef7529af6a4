//! Chung & Ooi (2011) particle-impact benchmarks 1–4 against Hertz theory and the
//! rigid-body closed form, plus energy conservation and the order of convergence.

use rapier_crush::contact_law::hertz::HertzImpact;
use rapier_crush::material::{effective_mass, effective_radius, EffectiveModuli};
use rapier_crush::scenario::ImpactSetup;
use rapier_crush::scene::{run_impact, ImpactSummary};
use rapier_crush::{
    Damping, DemConfig, Material, Sphere, TimeStep, Vector, Wall, WallMaterial, WallShape,
};

fn glass() -> Material {
    Material::from_young(4.8e10, 0.20, 2800.0)
}
fn limestone() -> Material {
    Material::from_young(2.0e10, 0.25, 2500.0)
}
fn al_alloy() -> Material {
    Material::from_young(7.0e10, 0.30, 2699.0)
}
fn mg_alloy() -> Material {
    Material::from_young(4.0e10, 0.35, 1800.0)
}
fn alumina() -> Material {
    Material::from_young(3.8e11, 0.23, 4000.0)
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// Runs two spheres approaching along x at relative speed `v` and returns the summary
/// with the Hertz prediction.
fn binary(
    a: (Material, f64),
    b: (Material, f64),
    v: f64,
    safety: f64,
) -> (ImpactSummary, HertzImpact) {
    let gap = 1e-5;
    let (ma, mb) = (a.0.sphere_mass(a.1), b.0.sphere_mass(b.1));
    // Zero total momentum.
    let (va, vb) = (v * mb / (ma + mb), -v * ma / (ma + mb));
    let setup = ImpactSetup {
        materials: vec![a.0, b.0],
        spheres: vec![
            Sphere {
                velocity: Vector::new(va, 0.0, 0.0),
                ..Sphere::at_rest(Vector::new(-a.1 - gap, 0.0, 0.0), a.1, 0)
            },
            Sphere {
                velocity: Vector::new(vb, 0.0, 0.0),
                ..Sphere::at_rest(Vector::new(b.1 + gap, 0.0, 0.0), b.1, 1)
            },
        ],
        walls: vec![],
        duration: 0.0,
    };
    let e = EffectiveModuli::between(&a.0, &b.0).young;
    let theory = HertzImpact::new(effective_mass(ma, mb), effective_radius(a.1, b.1), e, v);
    let setup = ImpactSetup {
        duration: 2.0 * gap / v + 1.5 * theory.duration,
        ..setup
    };
    let config = DemConfig::default().with_time_step(TimeStep::Safety(safety));
    (run_impact(&setup, config).unwrap(), theory)
}

fn assert_matches_hertz(s: &ImpactSummary, t: &HertzImpact, tol: f64) {
    assert_eq!(s.contacts.len(), 1, "exactly one contact episode");
    let c = &s.contacts[0];
    assert!(c.ended, "the bodies separate");
    let errs = [
        rel(c.max_overlap, t.max_overlap),
        rel(c.max_normal_force, t.max_force),
        rel(c.duration, t.duration),
    ];
    for (name, e) in ["max overlap", "max force", "duration"].iter().zip(errs) {
        assert!(e < tol, "{name}: relative error {e:.2e} ≥ {tol}");
    }
}

#[test]
fn test1_identical_spheres_match_hertz() {
    for m in [glass(), limestone()] {
        let (s, t) = binary((m, 0.010), (m, 0.010), 20.0, 0.02);
        assert_matches_hertz(&s, &t, 0.01);
        let v0 = Vector::from(s.particles[0].velocity).x;
        assert!(
            rel(-v0, 10.0) < 1e-4,
            "no damping: restitution 1, got {}",
            -v0 / 10.0
        );
    }
}

#[test]
fn unequal_spheres_match_hertz_and_conserve_momentum() {
    let (s, t) = binary((glass(), 0.010), (limestone(), 0.004), 5.0, 0.02);
    assert_matches_hertz(&s, &t, 0.01);
    let (ma, mb) = (glass().sphere_mass(0.010), limestone().sphere_mass(0.004));
    let p = Vector::from(s.particles[0].velocity) * ma + Vector::from(s.particles[1].velocity) * mb;
    assert!(p.norm() < 1e-12 * ma * 5.0, "momentum {p:?}");
    let relative =
        Vector::from(s.particles[1].velocity).x - Vector::from(s.particles[0].velocity).x;
    assert!(
        rel(relative, 5.0) < 1e-4,
        "restitution 1, got {}",
        relative / 5.0
    );
}

/// A sphere of `m`, radius `r`, hitting a plane z = 0 with velocity `v`.
fn on_plane(
    m: Material,
    r: f64,
    v: Vector,
    wall: WallMaterial,
    wall_mu: f64,
    damping: Damping,
    safety: f64,
) -> ImpactSummary {
    let gap = 1e-6;
    let e = EffectiveModuli::with_wall(&m, &wall).young;
    let t = HertzImpact::new(m.sphere_mass(r), r, e, -v.z);
    let setup = ImpactSetup {
        materials: vec![m],
        spheres: vec![Sphere {
            velocity: v,
            ..Sphere::at_rest(Vector::new(0.0, 0.0, r + gap), r, 0)
        }],
        walls: vec![Wall::new(WallShape::Plane {
            point: Vector::zeros(),
            normal: Vector::z(),
        })
        .with_material(wall)
        .with_friction(wall_mu)],
        duration: gap / -v.z + 1.5 * t.duration,
    };
    let config = DemConfig::default()
        .with_time_step(TimeStep::Safety(safety))
        .with_damping(damping);
    run_impact(&setup, config).unwrap()
}

#[test]
fn test2_sphere_on_rigid_plane_matches_hertz() {
    for m in [al_alloy(), mg_alloy()] {
        let v = Vector::new(0.0, 0.0, -0.2);
        let s = on_plane(m, 0.10, v, WallMaterial::Rigid, 0.0, Damping::None, 0.02);
        let t = HertzImpact::new(
            m.sphere_mass(0.10),
            0.10,
            EffectiveModuli::with_wall(&m, &WallMaterial::Rigid).young,
            0.2,
        );
        assert_matches_hertz(&s, &t, 0.01);
        assert!(rel(s.particles[0].velocity[2], 0.2) < 1e-4);
    }
}

#[test]
fn sphere_on_elastic_wall_uses_both_materials() {
    let (m, wall) = (al_alloy(), WallMaterial::Elastic(mg_alloy()));
    let v = Vector::new(0.0, 0.0, -0.2);
    let s = on_plane(m, 0.10, v, wall, 0.0, Damping::None, 0.02);
    let t = HertzImpact::new(
        m.sphere_mass(0.10),
        0.10,
        EffectiveModuli::with_wall(&m, &wall).young,
        0.2,
    );
    assert_matches_hertz(&s, &t, 0.01);
}

#[test]
fn test3_viscous_damping_gives_requested_restitution() {
    for e in [0.2, 0.4, 0.6, 0.8, 1.0] {
        for speed in [0.5, 3.9] {
            let damping = if e < 1.0 {
                Damping::Viscous { restitution: e }
            } else {
                Damping::None
            };
            let v = Vector::new(0.0, 0.0, -speed);
            let s = on_plane(
                alumina(),
                2.5e-3,
                v,
                WallMaterial::Elastic(alumina()),
                0.0,
                damping,
                0.02,
            );
            let measured = s.particles[0].velocity[2] / speed;
            assert!(
                rel(measured, e) < 0.005,
                "e = {e}, v = {speed}: measured {measured}"
            );
        }
    }
}

#[test]
fn test4_oblique_sliding_impact_matches_rigid_body_closed_form() {
    let (mu, e, r, speed) = (0.092, 0.98, 2.5e-3, 3.9);
    // Gross sliding throughout the contact when tan θ > (7/2) μ (1 + e) = 0.638 (θ > 32.5°).
    for deg in [40.0_f64, 50.0, 60.0, 70.0, 85.0] {
        let th = deg.to_radians();
        let (vt, vn) = (speed * th.sin(), speed * th.cos());
        let s = on_plane(
            alumina(),
            r,
            Vector::new(vt, 0.0, -vn),
            WallMaterial::Elastic(al_alloy()),
            mu,
            Damping::Viscous { restitution: e },
            0.01,
        );
        let out = &s.particles[0];
        let vt_expected = vt - mu * (1.0 + e) * vn;
        // The ball rolls towards +x, so its spin is about +y.
        let w_expected = 5.0 * mu * (1.0 + e) * vn / (2.0 * r);
        assert!(
            rel(out.velocity[0], vt_expected) < 0.01,
            "{deg}°: v_t {} vs {}",
            out.velocity[0],
            vt_expected
        );
        assert!(
            rel(out.angular_velocity[1], w_expected) < 0.01,
            "{deg}°: ω {} vs {}",
            out.angular_velocity[1],
            w_expected
        );
        assert!(
            rel(out.velocity[2], e * vn) < 0.005,
            "{deg}°: v_n {} vs {}",
            out.velocity[2],
            e * vn
        );
    }
}

#[test]
fn energy_is_conserved_without_damping() {
    use rapier_crush::DemSolver;
    let m = glass();
    let r = 1e-3;
    let mut dem = DemSolver::new(
        vec![m],
        DemConfig::default().with_time_step(TimeStep::Safety(0.1)),
    );
    // A 6 × 6 × 6 lattice of spheres with pseudo-random velocities in a closed box.
    let side = 6;
    let pitch = 2.2 * r;
    let half = 0.5 * side as f64 * pitch + 0.2 * r;
    let mut k = 0u64;
    for ix in 0..side {
        for iy in 0..side {
            for iz in 0..side {
                k = k
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = |s: u32| ((k >> s) & 0xffff) as f64 / 65535.0 - 0.5;
                let x = Vector::new(ix as f64, iy as f64, iz as f64) * pitch
                    - Vector::repeat(half - 1.2 * r);
                dem.add_particle(Sphere {
                    velocity: Vector::new(u(0), u(16), u(32)) * 2.0,
                    ..Sphere::at_rest(x, r, 0)
                });
            }
        }
    }
    for axis in [Vector::x(), Vector::y(), Vector::z()] {
        for s in [1.0, -1.0] {
            dem.add_wall(Wall::new(WallShape::Plane {
                point: -axis * s * half,
                normal: axis * s,
            }));
        }
    }
    dem.prepare();
    let energy = |d: &DemSolver| d.particles().kinetic_energy() + d.contact_energy();
    let e0 = energy(&dem);
    let mut worst = 0.0_f64;
    let mut contacts_seen = 0usize;
    while dem.time() < 2e-3 {
        dem.step();
        worst = worst.max(rel(energy(&dem), e0));
        let mut n = 0;
        rapier_crush::ContactSource::for_each_contact(&dem, &mut |_| n += 1);
        contacts_seen += n;
    }
    assert!(
        contacts_seen > 1000,
        "the test must exercise collisions ({contacts_seen})"
    );
    assert!(worst < 1e-4, "largest relative energy error {worst:.2e}");
}

#[test]
fn convergence_order_is_at_least_two() {
    use rapier_crush::DemSolver;
    // A sphere on a rigid plane, undamped: the error in rebound speed against the exact
    // value (restitution 1) for halving time steps.
    let m = al_alloy();
    let (r, v) = (0.01, 1.0);
    let t = HertzImpact::new(
        m.sphere_mass(r),
        r,
        EffectiveModuli::with_wall(&m, &WallMaterial::Rigid).young,
        v,
    );
    let run = |steps_per_contact: f64| {
        let dt = t.duration / steps_per_contact;
        let mut dem = DemSolver::new(
            vec![m],
            DemConfig::default().with_time_step(TimeStep::Fixed(dt)),
        );
        dem.add_wall(Wall::new(WallShape::Plane {
            point: Vector::zeros(),
            normal: Vector::z(),
        }));
        dem.add_particle(Sphere {
            velocity: Vector::new(0.0, 0.0, -v),
            ..Sphere::at_rest(Vector::new(0.0, 0.0, r + 0.37 * v * dt), r, 0)
        });
        while dem.time() < 1.5 * t.duration {
            dem.step();
        }
        (dem.particles().velocity[0].z - v).abs() / v
    };
    let errors: Vec<f64> = [20.0, 40.0, 80.0, 160.0].iter().map(|&n| run(n)).collect();
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("rebound errors {errors:?}, observed orders {orders:?}");
    let mean = orders.iter().sum::<f64>() / orders.len() as f64;
    assert!(mean > 1.8, "observed order {mean:.2} (errors {errors:?})");
}
