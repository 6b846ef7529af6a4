//! The rapier variants against theory and against the project's solver: Hertz impacts
//! (Chung & Ooi tests 1 and 2) through `rapier-hertz` within 1 % of the closed form, how
//! far `rapier-native` departs, and crushing inside a rapier world (mass and momentum
//! conserved, handles and the app's own bodies intact).
#![cfg(feature = "rapier")]

use rapier3d_f64::prelude::*;
use rapier_crush::contact_law::hertz::HertzImpact;
use rapier_crush::material::{effective_mass, effective_radius, EffectiveModuli};
use rapier_crush::rapier::{ContactMode, CrushableGrains, GrainsConfig};
use rapier_crush::solver::timestep::rayleigh_time;
use rapier_crush::{
    BreakageConfig, Damping, DemConfig, DemSolver, Material, Sphere, StrengthModel, Vector, Wall,
    WallMaterial, WallShape,
};

fn glass() -> Material {
    Material::from_young(4.8e10, 0.20, 2800.0)
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// Peak overlap (m), peak normal force (N), contact duration (s) and rebound speed
/// ratio of one impact.
#[derive(Debug)]
struct Impact {
    max_overlap: f64,
    max_force: f64,
    duration: f64,
    restitution: f64,
}

fn world_without_gravity() -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = rapier3d_f64::math::Vector::ZERO;
    world
}

/// Two equal glass spheres (r = 10 mm) meeting head on at relative speed `v` (m/s).
fn sphere_sphere(mode: ContactMode, v: f64) -> Impact {
    let mut world = world_without_gravity();
    let r = 0.01;
    let mut grains = CrushableGrains::new(
        vec![glass()],
        GrainsConfig::default()
            .with_mode(mode)
            .with_friction(0.0)
            .with_safety(0.02),
        None,
        1,
    );
    let gap = 1e-6;
    grains.insert_grain(
        &mut world,
        Sphere {
            velocity: Vector::new(0.5 * v, 0.0, 0.0),
            ..Sphere::at_rest(Vector::new(-r - gap, 0.0, 0.0), r, 0)
        },
    );
    grains.insert_grain(
        &mut world,
        Sphere {
            velocity: Vector::new(-0.5 * v, 0.0, 0.0),
            ..Sphere::at_rest(Vector::new(r + gap, 0.0, 0.0), r, 0)
        },
    );
    run(
        &mut grains,
        &mut world,
        |g| g.particles().velocity[0].x,
        0.5 * v,
    )
}

/// A glass sphere (r = 10 mm) hitting a rigid half-space at `v` (m/s).
fn sphere_wall(mode: ContactMode, v: f64) -> Impact {
    let mut world = world_without_gravity();
    let r = 0.01;
    let ground = world.insert_body(RigidBodyBuilder::fixed());
    world.insert_collider(
        ColliderBuilder::halfspace(nalgebra::Unit::new_unchecked(rapier3d_f64::math::Vector::Z))
            .friction(0.0),
        Some(ground),
    );
    let mut grains = CrushableGrains::new(
        vec![glass()],
        GrainsConfig::default()
            .with_mode(mode)
            .with_friction(0.0)
            .with_safety(0.02),
        None,
        1,
    );
    grains.insert_grain(
        &mut world,
        Sphere {
            velocity: Vector::new(0.0, 0.0, -v),
            ..Sphere::at_rest(Vector::new(0.0, 0.0, r + 1e-6), r, 0)
        },
    );
    run(&mut grains, &mut world, |g| -g.particles().velocity[0].z, v)
}

/// Steps until the contact has ended, recording its peak and duration; `approach` reads
/// the speed of approach, initially `v0`.
fn run(
    grains: &mut CrushableGrains,
    world: &mut PhysicsWorld,
    approach: impl Fn(&CrushableGrains) -> f64,
    v0: f64,
) -> Impact {
    let (mut max_overlap, mut max_force, mut start, mut end) = (0.0_f64, 0.0_f64, None, None);
    for _ in 0..200_000 {
        grains.step(world, &(), &());
        let t = grains.time();
        // rapier-native's contacts act before the surfaces meet (speculative contacts),
        // so a contact is where a force acts.
        let touching = grains.contacts().iter().find(|c| c.force.norm() > 0.0);
        match (touching, start) {
            (Some(c), _) => {
                start.get_or_insert(t);
                max_overlap = max_overlap.max(c.overlap);
                max_force = max_force.max(c.force.norm());
            }
            (None, Some(_)) => {
                end = Some(t);
                break;
            }
            (None, None) => {}
        }
    }
    let (start, end) = (
        start.expect("no contact"),
        end.expect("contact never ended"),
    );
    Impact {
        max_overlap,
        max_force,
        duration: end - start,
        restitution: -approach(grains) / v0,
    }
}

#[test]
fn rapier_hertz_sphere_sphere_impact_matches_hertz_theory() {
    let (g, r, v) = (glass(), 0.01, 0.2);
    let m = g.sphere_mass(r);
    let theory = HertzImpact::new(
        effective_mass(m, m),
        effective_radius(r, r),
        EffectiveModuli::between(&g, &g).young,
        v,
    );
    let got = sphere_sphere(ContactMode::Hertz, v);
    // Chung & Ooi test 1; the tolerance is the issue's 1 %. Contact start and end are
    // resolved to one step (dt = 0.02 T_R, about 1/500 of the duration).
    assert!(
        rel(got.max_overlap, theory.max_overlap) < 0.01,
        "{got:?} vs {theory:?}"
    );
    assert!(
        rel(got.max_force, theory.max_force) < 0.01,
        "{got:?} vs {theory:?}"
    );
    assert!(
        rel(got.duration, theory.duration) < 0.01,
        "{got:?} vs {theory:?}"
    );
    assert!((got.restitution - 1.0).abs() < 0.01, "{got:?}");
}

#[test]
fn rapier_hertz_sphere_wall_impact_matches_hertz_theory() {
    let (g, r, v) = (glass(), 0.01, 0.2);
    let m = g.sphere_mass(r);
    let e = EffectiveModuli::with_wall(&g, &WallMaterial::Rigid).young;
    let theory = HertzImpact::new(m, r, e, v);
    let got = sphere_wall(ContactMode::Hertz, v);
    assert!(
        rel(got.max_overlap, theory.max_overlap) < 0.01,
        "{got:?} vs {theory:?}"
    );
    assert!(
        rel(got.max_force, theory.max_force) < 0.01,
        "{got:?} vs {theory:?}"
    );
    assert!(
        rel(got.duration, theory.duration) < 0.01,
        "{got:?} vs {theory:?}"
    );
    assert!((got.restitution - 1.0).abs() < 0.01, "{got:?}");
}

/// rapier-native resolves the impact as a rigid (regularised) contact: this test
/// measures and prints how far it departs from Hertz, and checks only what rapier
/// promises, a bounded rebound without blow-up.
#[test]
fn rapier_native_departs_from_hertz_and_stays_bounded() {
    let (g, r, v) = (glass(), 0.01, 0.2);
    let m = g.sphere_mass(r);
    let e = EffectiveModuli::with_wall(&g, &WallMaterial::Rigid).young;
    let theory = HertzImpact::new(m, r, e, v);
    let got = sphere_wall(ContactMode::Native, v);
    eprintln!(
        "rapier-native sphere–wall at {v} m/s: overlap {:.3e} m (Hertz {:.3e}), force {:.3e} N (Hertz {:.3e}), duration {:.3e} s (Hertz {:.3e}), restitution {:.3}",
        got.max_overlap, theory.max_overlap, got.max_force, theory.max_force, got.duration, theory.duration, got.restitution
    );
    assert!(got.restitution.is_finite() && got.restitution >= -0.01 && got.restitution <= 1.01);
    assert!(
        got.max_overlap < r,
        "overlap {:e} reached the radius",
        got.max_overlap
    );
}

/// How a grain scaled s-fold by density scaling falls, and how hard it presses on the
/// floor it rests on, after `steps`: fall acceleration over the second half of the
/// steps (m/s²), floor force (N), s.
fn weigh_scaled_grains(mode: Option<ContactMode>, alpha: f64, steps: usize) -> (f64, f64, f64) {
    let (quartz, r, g) = (Material::new(28e9, 0.25, 2650.0), 1e-3, 9.81);
    // Three times the grain's own step (0.2 T_R), so s = 9.
    let target = 3.0 * 0.2 * rayleigh_time(r, &quartz, 1.0);
    let resting = Sphere::at_rest(Vector::new(0.0, 0.0, r), r, 0);
    let falling = Sphere::at_rest(Vector::new(10.0 * r, 0.0, 10.0 * r), r, 0);
    let damping = Damping::Local { alpha };
    let Some(mode) = mode else {
        let config = DemConfig::default()
            .with_friction(0.0)
            .with_damping(damping)
            .with_gravity(Vector::new(0.0, 0.0, -g))
            .with_density_scaling(target);
        let mut dem = DemSolver::new(vec![quartz], config);
        dem.add_wall(Wall::new(WallShape::Plane {
            point: Vector::zeros(),
            normal: Vector::z(),
        }));
        dem.add_particle(resting);
        dem.add_particle(falling);
        // The solver sorts its particles in space; the falling grain is the one of id 1.
        let falling_grain = |dem: &DemSolver| {
            let ids = &dem.particles().id;
            ids.iter()
                .position(|&id| id == 1)
                .expect("the falling grain")
        };
        let mut half = (0.0, 0.0);
        for n in 1..=steps {
            dem.step();
            if n == steps / 2 {
                half = (dem.particles().velocity[falling_grain(&dem)].z, dem.time());
            }
        }
        let (p, k) = (dem.particles(), falling_grain(&dem));
        let fall = -(p.velocity[k].z - half.0) / (dem.time() - half.1);
        return (fall, dem.walls()[0].force.z.abs(), p.mass_scale[k]);
    };
    let mut world = PhysicsWorld::new();
    world.gravity = rapier3d_f64::math::Vector::new(0.0, 0.0, -g);
    let floor = world.insert_body(RigidBodyBuilder::fixed());
    world.insert_collider(
        ColliderBuilder::halfspace(nalgebra::Unit::new_unchecked(rapier3d_f64::math::Vector::Z)),
        Some(floor),
    );
    let mut grains = CrushableGrains::new(
        vec![quartz],
        GrainsConfig::default()
            .with_mode(mode)
            .with_friction(0.0)
            .with_damping(damping)
            .with_density_scaling(target),
        None,
        1,
    );
    grains.insert_grain(&mut world, resting);
    grains.insert_grain(&mut world, falling);
    let mut half = (0.0, 0.0);
    for n in 1..=steps {
        grains.step(&mut world, &(), &());
        if n == steps / 2 {
            half = (grains.particles().velocity[1].z, grains.time());
        }
    }
    let p = grains.particles();
    let fall = -(p.velocity[1].z - half.0) / (grains.time() - half.1);
    let press = grains.contacts().iter().map(|c| c.force.z.abs()).sum();
    (fall, press, p.mass_scale[1])
}

/// Density scaling raises a grain's inertia, not its weight, in `dem` and through
/// rapier's Hertz and native contacts alike: a grain scaled s-fold falls at g / s
/// (undamped) and, at rest on a floor under local damping, presses on it with its true
/// weight m g. Rapier weighs a body's mass, so without the grains' gravity scale of
/// 1 / s it would fall at g and press with s m g.
#[test]
fn density_scaling_keeps_the_true_weight_in_every_variant() {
    let g = 9.81;
    // The grains `weigh_scaled_grains` drops: quartz spheres of 1 mm radius.
    let m = Material::new(28e9, 0.25, 2650.0).sphere_mass(1e-3);
    for mode in [None, Some(ContactMode::Hertz), Some(ContactMode::Native)] {
        let (fall, _, s) = weigh_scaled_grains(mode, 0.0, 200);
        assert!(rel(s, 9.0) < 1e-9, "{mode:?}: mass scale {s}");
        assert!(
            rel(fall, g / s) < 1e-9,
            "{mode:?}: the scaled grain falls at {fall} m/s², not g/s = {}",
            g / s
        );
        let (_, press, _) = weigh_scaled_grains(mode, 0.7, 3000);
        eprintln!(
            "{mode:?}: s = {s}, falls at {fall:.6} m/s², presses {press:.6e} N (m g = {:.6e} N)",
            m * g
        );
        assert!(
            rel(press, m * g) < 1e-6,
            "{mode:?}: the resting grain presses {press} N, its weight is {} N",
            m * g
        );
    }
}

/// PFC local damping acts on the whole unbalanced force, weight included, so a grain in
/// free flight falls at (1 − α) g, in `dem` and through rapier's Hertz contacts (rapier
/// adds the weight itself; the layer damps it with the contact force). Damping the
/// contact force alone held a grain resting on a floor anywhere its contact force lay
/// within α of its weight: 6.6 % above it after 3000 steps.
#[test]
fn local_damping_damps_the_weight_in_dem_and_rapier_hertz() {
    let (g, alpha) = (9.81, 0.7);
    for mode in [None, Some(ContactMode::Hertz)] {
        let (fall, _, s) = weigh_scaled_grains(mode, alpha, 200);
        let expected = (1.0 - alpha) * g / s;
        assert!(
            rel(fall, expected) < 1e-9,
            "{mode:?}: a damped grain falls at {fall} m/s², not (1 − α) g / s = {expected}"
        );
    }
}

/// A heavy rigid block dropped at 0.5 m/s onto three crushable grains on a rigid floor:
/// the grains break (even the block's weight loads them beyond their 10 kPa strength)
/// down to the 1.2 mm comminution limit, fragments replace them inside
/// the world, mass is conserved exactly, and the app's block keeps its handle and user
/// data.
#[test]
fn grains_crush_under_a_block_inside_a_rapier_world() {
    for mode in [ContactMode::Hertz, ContactMode::Native] {
        let mut world = PhysicsWorld::new();
        world.gravity = rapier3d_f64::math::Vector::new(0.0, 0.0, -9.81);
        let floor = world.insert_body(RigidBodyBuilder::fixed());
        world.insert_collider(
            ColliderBuilder::halfspace(nalgebra::Unit::new_unchecked(
                rapier3d_f64::math::Vector::Z,
            )),
            Some(floor),
        );
        let r = 1e-3;
        let quartz = Material::new(28e9, 0.25, 2650.0);
        let mut grains = CrushableGrains::new(
            vec![quartz],
            GrainsConfig::default().with_mode(mode).with_friction(0.5),
            Some((
                StrengthModel::weibull(3.3, 1e4, 2e-3).with_comminution_limit(1.2e-3),
                BreakageConfig {
                    interval: 2e-5,
                    ..BreakageConfig::default()
                },
            )),
            3,
        );
        for k in 0..3 {
            let a = k as f64 * 2.0 * std::f64::consts::PI / 3.0;
            let x = Vector::new(2.5e-3 * a.cos(), 2.5e-3 * a.sin(), r);
            grains.insert_grain(&mut world, Sphere::at_rest(x, r, 0));
        }
        let (block, _) = world.insert(
            RigidBodyBuilder::dynamic()
                .translation(rapier3d_f64::math::Vector::new(
                    0.0,
                    0.0,
                    2.0 * r + 5e-3 + 1e-6,
                ))
                .linvel(rapier3d_f64::math::Vector::new(0.0, 0.0, -0.5))
                .user_data(42)
                .can_sleep(false),
            ColliderBuilder::cuboid(6e-3, 6e-3, 5e-3).density(20_000.0),
        );
        let mass0 = grains.particles().total_mass();
        let mut broken = Vec::new();
        for _ in 0..4000 {
            let report = grains.step(&mut world, &(), &());
            broken.extend(report.broken);
        }
        assert!(
            !broken.is_empty(),
            "{mode:?}: weak grains under a heavy block must break"
        );
        for b in &broken {
            assert!(
                world.bodies.get(b.parent.0).is_none(),
                "parent body removed"
            );
            assert!(
                world.colliders.get(b.parent.1).is_none(),
                "parent collider removed"
            );
            assert_eq!(b.fragments.len(), 2);
        }
        let p = grains.particles();
        assert!(
            rel(p.total_mass(), mass0) < 1e-12,
            "{mode:?}: mass {} vs {mass0}",
            p.total_mass()
        );
        for i in 0..p.len() {
            let (body, collider) = grains.handles(i);
            assert!(world.bodies.get(body).is_some());
            assert_eq!(grains.grain_of(collider), Some(i));
            assert!(p.position[i].iter().all(|x| x.is_finite()));
        }
        let rb = &world.bodies[block];
        assert_eq!(rb.user_data, 42);
        assert!(rb.translation().z.is_finite());
    }
}

/// Breaking grains in a rapier world conserves the grains' linear momentum exactly at
/// the replacement (fragments take the parent's rigid-body velocity).
#[test]
fn fragments_take_the_parents_momentum_in_a_rapier_world() {
    let mut world = world_without_gravity();
    let r = 1e-3;
    let quartz = Material::new(28e9, 0.25, 2650.0);
    // Two grains driven together fast enough to break: their strength is tiny.
    let mut grains = CrushableGrains::new(
        vec![quartz],
        GrainsConfig::default().with_friction(0.0),
        Some((
            StrengthModel::weibull(3.3, 1e5, 2e-3),
            BreakageConfig {
                interval: 1e-7,
                ..BreakageConfig::default()
            },
        )),
        5,
    );
    grains.insert_grain(
        &mut world,
        Sphere {
            velocity: Vector::new(1.0, 0.2, 0.0),
            ..Sphere::at_rest(Vector::new(-r, 0.0, 0.0), r, 0)
        },
    );
    grains.insert_grain(
        &mut world,
        Sphere {
            velocity: Vector::new(-1.0, 0.0, 0.1),
            ..Sphere::at_rest(Vector::new(r + 1e-6, 0.0, 0.0), r, 0)
        },
    );
    let p0 = grains.particles().momentum();
    let mut broke = false;
    for _ in 0..2000 {
        if !grains.step(&mut world, &(), &()).broken.is_empty() {
            broke = true;
            break;
        }
    }
    assert!(broke);
    // Contact forces between the two are equal and opposite, so the total is conserved
    // through the steps, and the replacement itself adds nothing.
    let p1 = grains.particles().momentum();
    assert!(
        (p1 - p0).norm() < 1e-12 * p0.norm().max(1e-9),
        "{p0:?} → {p1:?}"
    );
}

/// A breakage elsewhere renumbers grains (the broken one's slot takes the last grain),
/// which can list a touching pair the other way round; its tangential spring must carry
/// on unchanged in the grains' own frame. A stressed big grain X (index 0) breaks while
/// two small unbreakable grains A (index 1) and B (index 3, moved to 0 by the breakage)
/// shear past each other far away: the tangential force on A must continue from step to
/// step, neither reset to zero nor reversed.
#[test]
fn a_breakage_that_reorders_a_sheared_pair_keeps_its_tangential_force() {
    let mut world = world_without_gravity();
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let (big, small) = (2e-3, 0.3e-3);
    let mut grains = CrushableGrains::new(
        vec![quartz],
        GrainsConfig::default().with_friction(0.5),
        Some((
            // Every stressed grain above 1 mm breaks; the 0.6 mm ones cannot.
            StrengthModel::weibull(3.3, 10.0, 2e-3).with_comminution_limit(1e-3),
            BreakageConfig {
                interval: 3e-6,
                ..BreakageConfig::default()
            },
        )),
        7,
    );
    // A–B and Y–X meet at once, slowly enough to stay in contact for ~170 and ~120
    // steps (Hertz durations at 1 mm/s and 10 mm/s); the pass falls inside both.
    let gap = 1e-9;
    let x_centre = Vector::new(-10e-3, 0.0, 0.0);
    let a_centre = Vector::new(5e-3, 0.0, 0.0);
    let b_centre = a_centre + Vector::new(0.0, 0.0, 2.0 * small + gap);
    let y_centre = x_centre + Vector::new(big + small + gap, 0.0, 0.0);
    grains.insert_grain(&mut world, Sphere::at_rest(x_centre, big, 0));
    grains.insert_grain(&mut world, Sphere::at_rest(a_centre, small, 0));
    grains.insert_grain(
        &mut world,
        Sphere {
            velocity: Vector::new(-0.01, 0.0, 0.0),
            ..Sphere::at_rest(y_centre, small, 0)
        },
    );
    grains.insert_grain(
        &mut world,
        Sphere {
            velocity: Vector::new(1e-4, 0.0, -1e-3),
            ..Sphere::at_rest(b_centre, small, 0)
        },
    );
    let (id_a, id_b) = (grains.particles().id[1], grains.particles().id[3]);
    // The tangential force on A from B (N), from the contacts of the step just taken.
    let tangential_on_a = |g: &CrushableGrains| -> Option<Vector> {
        let p = g.particles();
        g.contacts().iter().find_map(|c| {
            let rapier_crush::Partner::Particle(j) = c.partner else {
                return None;
            };
            let ids = (p.id[c.particle], p.id[j]);
            let on_a = if ids == (id_a, id_b) {
                c.force
            } else if ids == (id_b, id_a) {
                -c.force
            } else {
                return None;
            };
            Some(on_a - c.normal * on_a.dot(&c.normal))
        })
    };
    // The contacts of a step in which grains broke still index the store as it was
    // before (`CrushableGrains::contacts`), so that step is skipped.
    let mut history = Vec::new();
    let mut broke = false;
    for _ in 0..400 {
        let report = grains.step(&mut world, &(), &());
        if !report.broken.is_empty() {
            broke = true;
            break;
        }
        match tangential_on_a(&grains) {
            Some(f) => history.push(f),
            None => assert!(history.is_empty(), "A and B must stay in contact"),
        }
    }
    assert!(broke, "the stressed big grain must break");
    assert!(
        history.len() >= 20,
        "the spring must build up first ({} steps)",
        history.len()
    );
    assert_eq!(
        grains.particles().id[0],
        id_b,
        "the breakage moved B before A"
    );
    grains.step(&mut world, &(), &());
    let after = tangential_on_a(&grains).expect("A and B stay in contact");
    let (last, prev) = (history[history.len() - 1], history[history.len() - 2]);
    let step_change = (last - prev).norm();
    assert!(last.x > 0.9 * last.norm(), "B drags A along +x: {last:?}");
    // Two steps pass between `last` and `after`.
    assert!(
        (after - last).norm() < 3.0 * step_change,
        "tangential force on A jumped at the renumbering: {last:?} → {after:?} \
         (the step before changed it by {step_change:.3e} N)"
    );
}

/// Runs a scenario text through one solver variant.
fn impact_summary(text: &str, solver: &str) -> rapier_crush::scene::ImpactSummary {
    use rapier_crush::scenario::{Kind, Scenario};
    let text = text.replacen(
        "\"solver\": \"dem\"",
        &format!("\"solver\": \"{solver}\""),
        1,
    );
    let s = Scenario::from_json(&text).unwrap();
    let Kind::Impact(spec) = &s.kind else {
        panic!("not an impact scenario")
    };
    let setup = spec.setup(&s.common).unwrap();
    let config = s.common.dem_config();
    match solver {
        "dem" => rapier_crush::scene::run_impact(&setup, config).unwrap(),
        "rapier-hertz" => {
            rapier_crush::scene::run_impact_rapier(&setup, config, ContactMode::Hertz).unwrap()
        }
        _ => rapier_crush::scene::run_impact_rapier(&setup, config, ContactMode::Native).unwrap(),
    }
}

/// The shipped head-on impact scenario (glass, 10 m/s each) through all three variants:
/// `dem` and `rapier-hertz` agree with each other and with Hertz theory within 1 %;
/// `rapier-native`'s departure is printed.
#[test]
fn the_impact_scenario_agrees_between_dem_and_rapier_hertz() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/impact_two_spheres.json"
    ))
    .unwrap();
    let g = Material::new(2.0e10, 0.2, 2800.0);
    let (r, v) = (0.01, 20.0);
    let m = g.sphere_mass(r);
    let theory = HertzImpact::new(
        effective_mass(m, m),
        effective_radius(r, r),
        EffectiveModuli::between(&g, &g).young,
        v,
    );
    let dem = impact_summary(&text, "dem");
    let hertz = impact_summary(&text, "rapier-hertz");
    let native = impact_summary(&text, "rapier-native");
    let (a, b) = (&dem.contacts[0], &hertz.contacts[0]);
    for (name, x, y, t) in [
        ("duration", a.duration, b.duration, theory.duration),
        (
            "max overlap",
            a.max_overlap,
            b.max_overlap,
            theory.max_overlap,
        ),
        (
            "max force",
            a.max_normal_force,
            b.max_normal_force,
            theory.max_force,
        ),
    ] {
        eprintln!(
            "{name}: dem {:.2e}, rapier-hertz {:.2e} relative to Hertz theory",
            rel(x, t),
            rel(y, t)
        );
        assert!(rel(x, t) < 0.01, "dem {name} {x:e} vs theory {t:e}");
        assert!(
            rel(y, t) < 0.01,
            "rapier-hertz {name} {y:e} vs theory {t:e}"
        );
        assert!(rel(x, y) < 0.01, "{name}: dem {x:e} vs rapier-hertz {y:e}");
    }
    let rebound = |s: &rapier_crush::scene::ImpactSummary| s.particles[1].velocity[0] / 10.0;
    assert!((rebound(&dem) - 1.0).abs() < 1e-3);
    assert!((rebound(&hertz) - 1.0).abs() < 1e-2);
    let c = native.contacts.first();
    eprintln!(
        "rapier-native: {} contact episodes, first duration {:.3e} s (Hertz {:.3e}), peak force {:.3e} N (Hertz {:.3e}), rebound ratio {:.3}",
        native.contacts.len(),
        c.map_or(f64::NAN, |c| c.duration),
        theory.duration,
        c.map_or(f64::NAN, |c| c.max_normal_force),
        theory.max_force,
        rebound(&native)
    );
}

/// An oblique frictional impact on a plane (Chung & Ooi test 4 kind: 45°, μ = 0.3):
/// the rebound velocity and spin of `rapier-hertz` agree with `dem` within 1 %.
#[test]
fn an_oblique_frictional_impact_agrees_between_dem_and_rapier_hertz() {
    let text = r#"{
      "kind": "impact", "solver": "dem",
      "materials": { "al": { "shear_modulus": 2.692e10, "poisson_ratio": 0.3, "density": 2699.0 } },
      "friction": { "particle": 0.0, "wall": 0.3 },
      "damping": { "model": "none" },
      "time_step": { "safety": 0.02 },
      "duration": 1.0e-3,
      "particles": [ { "material": "al", "radius": 0.1, "position": [0.0, 0.0, 0.10001], "velocity": [3.9, 0.0, -3.9] } ],
      "walls": [ { "type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "rigid" } ]
    }"#;
    let dem = impact_summary(text, "dem");
    let hertz = impact_summary(text, "rapier-hertz");
    let (a, b) = (&dem.particles[0], &hertz.particles[0]);
    assert!(dem.contacts[0].ended && hertz.contacts[0].ended);
    for k in [0, 2] {
        assert!(
            rel(a.velocity[k], b.velocity[k]) < 0.01,
            "v[{k}]: {a:?} vs {b:?}"
        );
    }
    assert!(
        a.angular_velocity[1].abs() > 1.0,
        "friction must spin the sphere: {a:?}"
    );
    eprintln!(
        "oblique: v_x {:.2e}, v_z {:.2e}, ω_y {:.2e} relative difference rapier-hertz vs dem",
        rel(a.velocity[0], b.velocity[0]),
        rel(a.velocity[2], b.velocity[2]),
        rel(a.angular_velocity[1], b.angular_velocity[1])
    );
    assert!(
        rel(a.angular_velocity[1], b.angular_velocity[1]) < 0.01,
        "ω: {a:?} vs {b:?}"
    );
}

/// An oedometer cell driven by a stress servo, whichever solver holds the grains.
trait Cell {
    fn step(&mut self);
    fn dt(&self) -> f64;
    /// Force of the grains on the top platen, along +z (N).
    fn platen_force(&self) -> f64;
    fn set_platen_velocity(&mut self, vz: f64);
    fn platen_height(&self) -> f64;
}

impl Cell for rapier_crush::DemSolver {
    fn step(&mut self) {
        rapier_crush::DemSolver::step(self);
    }
    fn dt(&self) -> f64 {
        rapier_crush::DemSolver::dt(self)
    }
    fn platen_force(&self) -> f64 {
        self.walls()[2].force.z
    }
    fn set_platen_velocity(&mut self, vz: f64) {
        self.walls_mut()[2].velocity = Vector::new(0.0, 0.0, vz);
    }
    fn platen_height(&self) -> f64 {
        self.walls()[2].shape.origin().z
    }
}

struct RapierCell {
    world: PhysicsWorld,
    grains: CrushableGrains,
}

impl Cell for RapierCell {
    fn step(&mut self) {
        self.grains.step(&mut self.world, &(), &());
    }
    fn dt(&self) -> f64 {
        self.world.integration_parameters.dt
    }
    fn platen_force(&self) -> f64 {
        self.grains.walls()[2].force.z
    }
    fn set_platen_velocity(&mut self, vz: f64) {
        self.grains.walls_mut()[2].velocity = Vector::new(0.0, 0.0, vz);
    }
    fn platen_height(&self) -> f64 {
        self.grains.walls()[2].shape.origin().z
    }
}

/// Loads `cell` to each target stress (Pa) with the oedometer's servo law (speed
/// demand ∝ stress error, capped at 0.1 m/s, acceleration-limited) until the stress
/// holds within 0.5 % with the platen at rest; returns the voids ratio at each.
fn load(cell: &mut dyn Cell, area: f64, solid: f64, targets: &[f64]) -> Vec<f64> {
    let mut servo = rapier_crush::scene::PlatenServo::new(0.1, 0.05e6);
    targets
        .iter()
        .map(|&target| {
            for k in 0..2_000_000u64 {
                let stress = cell.platen_force() / area;
                let speed = servo.next_speed(cell.dt(), stress, target);
                cell.set_platen_velocity(-speed);
                cell.step();
                if k % 1000 == 999
                    && (stress / target - 1.0).abs() < 0.005
                    && servo.speed.abs() < 0.01 * servo.max_speed
                {
                    break;
                }
            }
            rapier_crush::analysis::voids_ratio(area, cell.platen_height(), solid)
        })
        .collect()
}

/// An elastic oedometer (no breakage) loaded to 1 MPa from the same prepared packing by
/// `dem` and by `rapier-hertz` (the cylinder and platens as analytic walls): at every
/// level, rapier-hertz's voids ratio lies within 1e-3 (the issue's tolerance) of the
/// range of three `dem` runs that differ only in round-off.
///
/// A packing of frictional spheres is chaotic: a slip somewhere in the sample at one
/// level can shift e by 1e-3 and more, and which grain slips depends on round-off. The
/// three `dem` runs differ only in summation order (as prepared; re-sorted along the
/// Morton curve before loading; never sorted): for this packing they agree to 2e-4 up
/// to 0.75 MPa and spread over 1.6e-3 at 1 MPa. That range must stay small, so a
/// systematic error (a wrong wall stiffness, a missing contact) still fails the test.
#[test]
fn an_elastic_oedometer_agrees_between_dem_and_rapier_hertz() {
    use rand::SeedableRng;
    use rapier_crush::scenario::Scenario;
    let text = r#"{
      "kind": "oedometer", "seed": 3,
      "materials": { "quartz": { "shear_modulus": 28.0e9, "poisson_ratio": 0.25, "density": 2650.0 } },
      "friction": { "particle": 0.5, "wall": 0.0 },
      "damping": { "model": "local", "alpha": 0.7 },
      "oedometer": { "diameter": 0.012, "height": 0.008 },
      "sample": { "count": 100, "diameter": 0.002, "initial_voids_ratio": 0.85 },
      "strength": { "distribution": "single", "modulus": 3.3, "q0": 1.0e12, "reference_diameter": 0.002, "size_law": "volume", "comminution_limit": null },
      "breakage": { "criterion": "octahedral_shear", "fragments": 2, "interval": 0.003 },
      "loading": { "increment": 0.25e6, "max_stress": 1.0e6, "max_platen_speed": 0.1, "unload": false }
    }"#;
    let s = Scenario::from_json(text).unwrap();
    let setup = s.oedometer_setup().unwrap();
    let config = s.common.dem_config();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let prepared =
        rapier_crush::scene::prepare_oedometer(&setup, config, 0.0, 2.5e3, &mut rng).unwrap();
    let (mut dem, area) = (prepared.dem, prepared.area);
    let solid = dem.particles().solid_volume();

    let mut world = PhysicsWorld::new();
    world.gravity = rapier3d_f64::math::Vector::ZERO;
    let mut grains = CrushableGrains::new(
        setup.materials.clone(),
        GrainsConfig::default()
            .with_friction(config.particle_friction)
            .with_damping(config.damping),
        None,
        0,
    );
    for w in dem.walls() {
        grains.add_wall(*w).unwrap();
    }
    let p = dem.particles();
    for i in 0..p.len() {
        grains.insert_grain(
            &mut world,
            Sphere {
                velocity: p.velocity[i],
                angular_velocity: p.angular_velocity[i],
                ..Sphere::at_rest(p.position[i], p.radius[i], p.material[i])
            },
        );
    }
    let mut rapier = RapierCell { world, grains };

    let targets = [0.25e6, 0.5e6, 0.75e6, 1.0e6];
    let twin = |sort: bool| {
        let mut d = dem.clone();
        d.set_config(rapier_crush::DemConfig {
            spatial_sort: sort,
            ..*d.config()
        });
        d
    };
    let (mut resorted, mut unsorted) = (twin(true), twin(false));
    let e_dem = load(&mut dem, area, solid, &targets);
    let e_twins = [
        load(&mut resorted, area, solid, &targets),
        load(&mut unsorted, area, solid, &targets),
    ];
    let e_rapier = load(&mut rapier, area, solid, &targets);
    for (k, t) in targets.iter().enumerate() {
        let runs = [e_dem[k], e_twins[0][k], e_twins[1][k]];
        let lo = runs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = runs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let b = e_rapier[k];
        eprintln!(
            "σ = {:.2} MPa: e(dem) = {lo:.5}…{hi:.5}, e(rapier-hertz) = {b:.5}",
            t / 1e6
        );
        assert!(
            hi - lo < 3e-3,
            "dem is not reproducible to {:e} at {t:e} Pa",
            hi - lo
        );
        assert!(
            b > lo - 1e-3 && b < hi + 1e-3,
            "at {t:e} Pa: rapier-hertz {b} outside dem's {lo}…{hi} ± 1e-3"
        );
    }
    assert!(e_dem[3] < e_dem[0], "e must fall under load: {e_dem:?}");
}

/// Diametral compression of a quartz grain between two analytic platens through
/// `rapier-hertz`: the octahedral shear stress of its average stress tensor, with the
/// forces on the undeformed surface, is 0.9 F/d² (eq. 3 of the paper) within 0.5 %, at
/// every load level sampled.
#[test]
fn rapier_hertz_diametral_loading_gives_q_of_0_9_f_over_d2() {
    use rapier_crush::stress::{octahedral_shear, particle_stresses, Lever};
    use rapier_crush::{Wall, WallShape};
    let mut world = world_without_gravity();
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let r = 1e-3;
    let mut grains = CrushableGrains::new(
        vec![quartz],
        GrainsConfig::default()
            .with_friction(0.0)
            .with_damping(rapier_crush::Damping::Local { alpha: 0.7 }),
        None,
        0,
    );
    for (z, n, v) in [(0.0, 1.0, 0.01), (2.0 * r, -1.0, -0.01)] {
        let plate = Wall::new(WallShape::Plane {
            point: Vector::new(0.0, 0.0, z),
            normal: Vector::new(0.0, 0.0, n),
        })
        .with_velocity(Vector::new(0.0, 0.0, v));
        grains.add_wall(plate).unwrap();
    }
    grains.insert_grain(&mut world, Sphere::at_rest(Vector::new(0.0, 0.0, r), r, 0));
    let mut stresses = Vec::new();
    let mut sampled = 0;
    for step in 1..=20_000 {
        grains.step(&mut world, &(), &());
        if step % 2000 != 0 {
            continue;
        }
        let f = grains.walls()[0].force.norm();
        let contacts = grains.contact_source();
        particle_stresses(grains.particles(), contacts, Lever::Surface, &mut stresses);
        let ratio = octahedral_shear(&stresses[0]) / (f / (4.0 * r * r));
        eprintln!("F = {f:.3e} N: q/(F/d²) = {ratio:.5}");
        assert!((ratio / 0.9 - 1.0).abs() < 0.005, "q/(F/d²) = {ratio}");
        sampled += 1;
    }
    assert_eq!(sampled, 10);
}

/// The shipped single-particle scenario (10 of its tests) through `dem` and the rapier
/// variants: `rapier-hertz` gives q = 0.9 F/d² within 0.5 % and the same failure forces
/// as `dem` within 1 % (the same strengths are drawn); `rapier-native`'s departure is
/// printed.
#[test]
fn single_particle_tests_agree_between_dem_and_rapier_hertz() {
    use rapier_crush::scenario::{Kind, Scenario};
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/single_particle_silica.json"
    ))
    .unwrap()
    .replacen("\"count\": 100", "\"count\": 10", 1);
    let s = Scenario::from_json(&text).unwrap();
    let Kind::SingleParticle(spec) = &s.kind else {
        panic!("not a single-particle scenario")
    };
    let setup = spec.setup(&s.common).unwrap();
    let (config, seed) = (s.common.dem_config(), s.common.seed);
    let dem = rapier_crush::scene::run_single_particle(&setup, config, seed).unwrap();
    let hertz =
        rapier_crush::scene::run_single_particle_rapier(&setup, config, seed, ContactMode::Hertz)
            .unwrap();
    for (a, b) in dem.tests.iter().zip(&hertz.tests) {
        let ratio = b.octahedral_shear / b.characteristic_stress;
        assert!(
            (ratio / 0.9 - 1.0).abs() < 0.005,
            "rapier-hertz q/(F/d²) = {ratio}"
        );
        assert_eq!(a.strength, b.strength, "the same strength stream");
        assert!(
            rel(a.failure_force, b.failure_force) < 0.01,
            "{a:?} vs {b:?}"
        );
    }
    eprintln!(
        "single particle: mean q/(F/d²) dem {:.5}, rapier-hertz {:.5}",
        dem.mean_q_over_characteristic, hertz.mean_q_over_characteristic
    );
    match rapier_crush::scene::run_single_particle_rapier(&setup, config, seed, ContactMode::Native)
    {
        Ok(native) => eprintln!(
            "rapier-native: mean q/(F/d²) {:.5}, first failure force {:.3e} N (dem {:.3e} N)",
            native.mean_q_over_characteristic,
            native.tests[0].failure_force,
            dem.tests[0].failure_force
        ),
        Err(e) => eprintln!("rapier-native: {e}"),
    }
}

/// 100 unbreakable 2 mm grains loaded to 1 MPa through `rapier-hertz`.
const ELASTIC_RAPIER_OEDOMETER: &str = r#"{
      "kind": "oedometer", "seed": 3, "solver": "rapier-hertz",
      "materials": { "quartz": { "shear_modulus": 28.0e9, "poisson_ratio": 0.25, "density": 2650.0 } },
      "friction": { "particle": 0.5, "wall": 0.0 },
      "damping": { "model": "local", "alpha": 0.7 },
      "oedometer": { "diameter": 0.012, "height": 0.008 },
      "sample": { "count": 100, "diameter": 0.002, "initial_voids_ratio": 0.85 },
      "strength": { "distribution": "single", "modulus": 3.3, "q0": 1.0e12, "reference_diameter": 0.002, "size_law": "volume", "comminution_limit": null },
      "breakage": { "criterion": "octahedral_shear", "fragments": 2, "interval": 0.001 },
      "loading": { "increment": 0.5e6, "max_stress": 1.0e6, "max_platen_speed": 0.1, "unload": false }
}"#;

/// The oedometer scene itself through `rapier-hertz` (what `crush run` does with
/// `"solver": "rapier-hertz"`): from the same prepared packing and protocol, an elastic
/// run to 1 MPa records the same voids ratios as `dem` within 1e-3 and writes the same
/// files, ParaView frames included.
#[test]
fn the_oedometer_scene_runs_through_rapier_hertz() {
    use rapier_crush::scenario::Scenario;
    let text = ELASTIC_RAPIER_OEDOMETER;
    let native = text.replacen("rapier-hertz", "rapier-native", 1);
    let err = Scenario::from_json(&native).expect_err("rapier-native has no oedometer cell");
    assert_eq!(err.field(), "solver", "{err}");
    let s = Scenario::from_json(text).unwrap();
    let setup = s.oedometer_setup().unwrap();
    let c = &s.common;
    let base = std::env::temp_dir().join(format!("crush-oedo-rapier-{}", std::process::id()));
    let (a, b) = (base.join("dem"), base.join("rapier"));
    std::fs::create_dir_all(&a).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    let dem = rapier_crush::scene::run_oedometer(
        &setup,
        c.dem_config(),
        c.friction.wall,
        c.seed,
        &a,
        false,
    )
    .unwrap();
    let rapier = rapier_crush::scene::run_oedometer_rapier(
        &setup,
        c.dem_config(),
        c.friction.wall,
        c.seed,
        &b,
        false,
    )
    .unwrap();
    assert_eq!(
        dem.initial_voids_ratio, rapier.initial_voids_ratio,
        "the same packing"
    );
    assert!(rapier.complete && rapier.mass_error < 1e-12);
    for (x, y) in dem.stages.iter().zip(&rapier.stages) {
        eprintln!(
            "σ = {:.2} MPa: e(dem) {:.5}, e(rapier-hertz) {:.5}",
            x.target_stress / 1e6,
            x.voids_ratio,
            y.voids_ratio
        );
        assert!(
            (x.voids_ratio - y.voids_ratio).abs() < 1e-3,
            "{x:?} vs {y:?}"
        );
    }
    let mut files = vec!["compression.csv", "psd.csv", "summary.json"];
    if cfg!(feature = "vtk") {
        files.extend([
            "particles.vtk.series",
            "walls.vtk.series",
            "contacts.vtk.series",
        ]);
        files.extend(["particles_0001.00MPa.vtk", "contacts_0000.50MPa.vtk"]);
    }
    for f in files {
        assert!(a.join(f).exists() && b.join(f).exists(), "{f}");
    }
    std::fs::remove_dir_all(&base).ok();
}

/// `loading.halt_size_ratio` stops the rapier-hertz oedometer as it stops `dem`'s: at
/// the first pass whose breakage carries d_max/d_min past the limit, with that level
/// recorded as not settled.
#[test]
fn the_rapier_hertz_oedometer_halts_on_its_size_ratio() {
    use rapier_crush::scenario::Scenario;
    let text = ELASTIC_RAPIER_OEDOMETER
        .replacen("\"seed\": 3", "\"seed\": 4", 1)
        .replacen("\"single\"", "\"weibull\"", 1)
        .replacen("1.0e12", "6.0e6", 1)
        .replacen("0.001 }", "0.0005 }", 1)
        .replacen(
            "\"max_stress\": 1.0e6, \"max_platen_speed\": 0.1, \"unload\": false",
            "\"max_stress\": 4.0e6, \"max_platen_speed\": 0.1, \"unload\": false, \"halt_size_ratio\": 1.1",
            1,
        );
    for changed in [
        "\"seed\": 4",
        "\"weibull\"",
        "6.0e6",
        "0.0005 }",
        "halt_size_ratio",
    ] {
        assert!(text.contains(changed), "test setup: {changed}");
    }
    let s = Scenario::from_json(&text).unwrap();
    let setup = s.oedometer_setup().unwrap();
    let c = &s.common;
    let dir = std::env::temp_dir().join(format!("crush-halt-rapier-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let summary = rapier_crush::scene::run_oedometer_rapier(
        &setup,
        c.dem_config(),
        c.friction.wall,
        c.seed,
        &dir,
        false,
    )
    .unwrap();
    assert!(summary.halted && !summary.complete);
    let (last, before) = summary.stages.split_last().unwrap();
    assert!(before
        .iter()
        .all(|st| st.size_ratio == 1.0 && st.breakages == 0));
    assert!(!last.converged && last.breakages > 0);
    assert!(
        (last.size_ratio - 2f64.powf(1.0 / 3.0)).abs() < 1e-9,
        "{}",
        last.size_ratio
    );
    assert!(summary.stages.len() < 8, "it stopped before its last level");
    std::fs::remove_dir_all(&dir).ok();
}

/// The rapier-hertz oedometer's summary without its wall times, which are all that
/// differs between two runs of the same scenario and seed.
fn physics_of(
    mut s: rapier_crush::scene::OedometerSummary,
) -> rapier_crush::scene::OedometerSummary {
    s.wall_time = [0.0; 2];
    for st in &mut s.stages {
        st.wall_time = 0.0;
    }
    s
}

/// A crushing rapier-hertz oedometer checkpoints rapier's world with its grains: run one
/// level, dropped, read back from the checkpoint alone, stopped by its flag at the first
/// step of the next level (the checkpoint then holds that level in progress), read back
/// again and run to the end, it records what the uninterrupted run records, bit for bit,
/// and writes the same grading table. Inside the level it has no recorded level's
/// pictures to draw.
#[test]
fn a_rapier_hertz_oedometer_resumes_from_its_checkpoint_bit_for_bit() {
    use rapier_crush::scenario::Scenario;
    use rapier_crush::scene::{OedometerRapierRun, SceneError, RAPIER_CHECKPOINT_FILE};
    use std::sync::atomic::{AtomicBool, Ordering};
    let text = ELASTIC_RAPIER_OEDOMETER
        .replacen("\"single\"", "\"weibull\"", 1)
        .replacen("1.0e12", "4.0e6", 1)
        .replacen("0.001 }", "0.0005 }", 1);
    for changed in ["\"weibull\"", "4.0e6", "0.0005 }"] {
        assert!(text.contains(changed), "test setup: {changed}");
    }
    let s = Scenario::from_json(&text).unwrap();
    let setup = s.oedometer_setup().unwrap();
    let c = &s.common;
    let prepare = || {
        OedometerRapierRun::prepare(&setup, c.dem_config(), c.friction.wall, c.seed, false).unwrap()
    };
    let base = std::env::temp_dir().join(format!("crush-resume-rapier-{}", std::process::id()));
    let (whole, split) = (base.join("whole"), base.join("split"));
    std::fs::create_dir_all(&whole).unwrap();
    std::fs::create_dir_all(&split).unwrap();
    let reference = prepare().run(&whole, None, false).unwrap().clone();
    assert!(reference.complete && reference.stages.len() == 2);
    let [first, second] = [0, 1].map(|k| reference.stages[k].breakages);
    assert!(
        0 < first && first < second,
        "grains break on both sides of the checkpoint ({first}, {second})"
    );

    prepare().run(&split, Some(1), false).unwrap();
    assert!(split.join(RAPIER_CHECKPOINT_FILE).exists());
    let mut resumed = OedometerRapierRun::resume(&split).unwrap();
    assert_eq!(resumed.summary().stages.len(), 1);
    let stop = std::sync::Arc::new(AtomicBool::new(true));
    resumed.stop_on(stop.clone());
    let err = resumed.run(&split, None, false).unwrap_err();
    assert!(
        matches!(
            err,
            SceneError::Interrupted {
                levels: 1,
                passes: 0,
                ..
            }
        ),
        "{err}"
    );
    drop(resumed);
    let mut resumed = OedometerRapierRun::resume(&split).unwrap();
    assert_eq!(resumed.passes_in_progress(), Some(0));
    #[cfg(any(feature = "vtk", feature = "plot"))]
    {
        let err = resumed.write_frames(&split).unwrap_err();
        assert!(
            matches!(
                err,
                SceneError::NotAtLevel {
                    levels: 1,
                    passes: 0
                }
            ),
            "{err}"
        );
    }
    stop.store(false, Ordering::Relaxed);
    let continued = resumed.run(&split, None, false).unwrap().clone();
    assert_eq!(physics_of(continued), physics_of(reference));
    let psd = |dir: &std::path::Path| std::fs::read_to_string(dir.join("psd.csv")).unwrap();
    assert_eq!(psd(&split), psd(&whole));
    std::fs::remove_dir_all(&base).ok();
}

/// `crush run` of a rapier-hertz oedometer writes its checkpoint after every level, and
/// `crush resume DIR --max-stress-mpa` carries it on to the new maximum; `--neighbor`,
/// which is `dem`'s, refuses it by name; `crush frames` draws the last level's pictures
/// again from the checkpoint, byte for byte the ones the run wrote.
#[test]
fn crush_resume_continues_a_rapier_hertz_oedometer() {
    use std::process::Command;
    let dir = std::env::temp_dir().join(format!("crush-cli-rapier-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("elastic.json");
    std::fs::write(&file, ELASTIC_RAPIER_OEDOMETER).unwrap();
    let run_dir = dir.join("run");
    let crush = |args: &[&std::ffi::OsStr]| {
        Command::new(env!("CARGO_BIN_EXE_crush"))
            .args(args)
            .output()
            .unwrap()
    };
    let rows = || {
        let csv = std::fs::read_to_string(run_dir.join("compression.csv")).unwrap();
        csv.lines().count() - 1
    };
    let out = crush(&[
        "run".as_ref(),
        file.as_os_str(),
        "--out".as_ref(),
        run_dir.as_os_str(),
        "--max-stress-mpa".as_ref(),
        "0.5".as_ref(),
        "--threads".as_ref(),
        "1".as_ref(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(run_dir
        .join(rapier_crush::scene::RAPIER_CHECKPOINT_FILE)
        .exists());
    assert_eq!(rows(), 1);
    let resume = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> = vec!["resume".as_ref(), run_dir.as_os_str()];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        crush(&args)
    };
    let out = resume(&["--neighbor", "{}"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--neighbor") && err.contains("rapier-hertz"),
        "{err}"
    );

    let out = resume(&["--max-stress-mpa", "1", "--threads", "1"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("resuming the rapier-hertz run"), "{err}");
    assert_eq!(rows(), 2);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["complete"], true);

    if cfg!(any(feature = "vtk", feature = "plot")) {
        let last_level: Vec<_> = std::fs::read_dir(&run_dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.to_string_lossy().contains("_0001.00MPa."))
            .collect();
        assert!(!last_level.is_empty());
        let written: Vec<Vec<u8>> = last_level
            .iter()
            .map(|p| std::fs::read(p).unwrap())
            .collect();
        last_level
            .iter()
            .for_each(|p| std::fs::remove_file(p).unwrap());
        let out = crush(&["frames".as_ref(), run_dir.as_os_str()]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        for (path, bytes) in last_level.iter().zip(&written) {
            assert_eq!(&std::fs::read(path).unwrap(), bytes, "{}", path.display());
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A 1 mm quartz sphere reaching a rigid floor at 20 km/s, a speed no Hertz contact
/// can hold to a small overlap (the closed form gives δ_max = 5.0 r; the check, counting
/// a closing speed of up to 40 km/s, 8.7 r). Fired at it, the
/// run is refused before its first step, naming the particle, by both `dem` and
/// `rapier-hertz`. Dropped from rest under a gravity of 10⁹ m/s², which the setup check
/// does not foresee, it gets there all the same, and the run ending while it is on its
/// way in stops with an error naming the particle and the wall instead of a summary of
/// a contact deeper than the sphere. Stopped before it lands, both return a summary.
#[test]
fn an_impact_too_fast_for_the_contact_law_is_an_error_in_both_variants() {
    use rapier_crush::scenario::ImpactSetup;
    let quartz = Material::new(28e9, 0.25, 2650.0);
    let (r, v, g) = (1e-3, 2e4, 1e9);
    // Dropped from h, it lands at √(2 g h) = v after √(2 h / g).
    let h = v * v / (2.0 * g);
    let fall = (2.0 * h / g).sqrt();
    let setup = |z: f64, speed: f64, duration: f64| ImpactSetup {
        materials: vec![quartz],
        spheres: vec![Sphere {
            velocity: Vector::new(0.0, 0.0, -speed),
            ..Sphere::at_rest(Vector::new(0.0, 0.0, z), r, 0)
        }],
        walls: vec![Wall::new(WallShape::Plane {
            point: Vector::zeros(),
            normal: Vector::z(),
        })
        .with_material(WallMaterial::Rigid)],
        duration,
    };
    // A step of 0.002 T_R (2.1 ns) moves the sphere 0.04 r at v: the contact is
    // resolved, so what ends beyond the floor has been pushed there, not stepped over.
    let still = DemConfig::default()
        .with_friction(0.0)
        .with_time_step(rapier_crush::TimeStep::Safety(0.002));
    let falling = still.with_gravity(Vector::new(0.0, 0.0, -g));
    let fired = setup(1.0001 * r, v, 3.2 * r / v);
    // The centre about 2 r below the floor at the end, if nothing held it.
    let dropped = setup(h + r, 0.0, fall + 3.2 * r / v);
    let landing = setup(h + r, 0.0, 0.5 * fall);
    type Run = fn(&ImpactSetup, DemConfig) -> Result<rapier_crush::scene::ImpactSummary, String>;
    let runs: [(&str, Run); 2] = [
        ("dem", |s, c| {
            rapier_crush::scene::run_impact(s, c).map_err(|e| e.to_string())
        }),
        ("rapier-hertz", |s, c| {
            rapier_crush::scene::run_impact_rapier(s, c, ContactMode::Hertz)
                .map_err(|e| e.to_string())
        }),
    ];
    for (name, run) in runs {
        let refused = run(&fired, still).expect_err(name);
        eprintln!("{name}, fired: {refused}");
        assert!(
            refused.contains("particles[0]") && refused.contains("press the sphere in"),
            "{name}: {refused}"
        );
        let beyond = run(&dropped, falling).expect_err(name);
        eprintln!("{name}, dropped: {beyond}");
        assert!(
            beyond.contains("particle 0") && beyond.contains("wall 0") && beyond.contains("beyond"),
            "{name}: {beyond}"
        );
        if let Err(e) = run(&landing, falling) {
            panic!("{name}: {e}");
        }
    }
}
