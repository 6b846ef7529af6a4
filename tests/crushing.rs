//! The crushing layer: single-particle tests against eq. (3) and the input Weibull
//! modulus, conservation over many generations of breakage, fragment placement in a
//! known stress state, the comminution limit, and the hold on fragments not yet
//! released from their siblings.

use rapier_crush::breakage::{BreakageConfig, Criterion, CrushingLayer, Mechanism};
use rapier_crush::contacts::{ContactRecord, ContactSource, Partner};
use rapier_crush::scenario::{Kind, Scenario};
use rapier_crush::scene::run_single_particle;
use rapier_crush::strength::StrengthModel;
use rapier_crush::{
    Damping, DemConfig, DemSolver, Material, ParticleStore, Sphere, Vector, Wall, WallShape,
};

fn quartz() -> Material {
    Material::new(28e9, 0.25, 2650.0)
}

#[test]
fn single_particle_tests_follow_eq_3_and_recover_the_modulus() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/single_particle_silica.json"
    ))
    .unwrap();
    let s = Scenario::from_json(&text).unwrap();
    let Kind::SingleParticle(spec) = &s.kind else {
        panic!("not a single-particle scenario")
    };
    let setup = spec.setup(&s.common).unwrap();
    assert!(setup.count >= 100);
    let summary = run_single_particle(&setup, s.common.dem_config(), s.common.seed).unwrap();
    for t in &summary.tests {
        let ratio = t.octahedral_shear / t.characteristic_stress;
        assert!((ratio / 0.900 - 1.0).abs() < 0.005, "q/(F/d²) = {ratio}");
        // Failure is detected at the first step past the strength.
        assert!(t.octahedral_shear >= t.strength && t.octahedral_shear < 1.01 * t.strength);
    }
    let fit = summary.weibull_fit.unwrap();
    let m = setup.strength.modulus;
    assert!(
        (fit.modulus - m).abs() < 3.0 * fit.modulus_std_error,
        "fitted {fit:?} for m = {m}"
    );
    assert!((fit.q0 / setup.strength.q0 - 1.0).abs() < 0.05, "{fit:?}");
}

/// Contacts given by hand: a sphere at the origin loaded by opposite force pairs.
struct Loads(Vec<(Vector, f64)>, f64);

impl ContactSource for Loads {
    fn for_each_contact(&self, f: &mut dyn FnMut(&ContactRecord)) {
        for &(axis, force) in &self.0 {
            for s in [1.0, -1.0] {
                let n = axis * s;
                f(&ContactRecord {
                    particle: 0,
                    partner: Partner::Wall(0),
                    point: n * self.1,
                    normal: n,
                    overlap: 1e-9,
                    force: -n * force,
                });
            }
        }
    }
}

#[test]
fn fragments_follow_the_principal_directions_of_a_known_stress_state() {
    let r = 1e-3;
    let mut store = ParticleStore::new();
    store.push(Sphere::at_rest(Vector::zeros(), r, 0), &[quartz()]);
    let e1 = Vector::new(1.0, 1.0, 0.0).normalize();
    let e2 = Vector::new(-1.0, 1.0, 1.0).normalize();
    let e3 = e1.cross(&e2);
    // σ₁ along e1 (largest force), σ₂ along e2, σ₃ along e3 (smallest).
    let loads = Loads(vec![(e1, 300.0), (e2, 120.0), (e3, 40.0)], r);
    for mechanism in [
        Mechanism::Split2,
        Mechanism::Trilateral3,
        Mechanism::Quadrilateral4,
    ] {
        let config = BreakageConfig {
            criterion: Criterion::OctahedralShear,
            mechanism,
            interval: 0.0,
            ..BreakageConfig::default()
        };
        let mut layer = CrushingLayer::new(StrengthModel::weibull(3.3, 1.0, 2e-3), config, 1);
        let found = layer.find_breakages(&store, &loads);
        assert_eq!(found.len(), 1);
        let b = &found[0];
        assert!((b.principal.directions[0].dot(&e1).abs() - 1.0).abs() < 1e-12);
        assert!((b.principal.directions[2].dot(&e3).abs() - 1.0).abs() < 1e-12);
        let rf = mechanism.fragment_radius(r);
        for f in &b.fragments {
            assert!(
                f.position.norm() + f.radius <= r * (1.0 + 1e-12),
                "inside the parent"
            );
            assert!((f.radius - rf).abs() < 1e-18);
            // Every fragment lies in the σ₁–σ₃ plane; Split2 exactly on the σ₃ axis.
            assert!(f.position.dot(&e2).abs() < 1e-15);
            if mechanism == Mechanism::Split2 {
                assert!((f.position.normalize().dot(&e3).abs() - 1.0).abs() < 1e-12);
            }
        }
        let m_total: f64 = b.fragments.iter().map(|f| f.mass).sum();
        assert!((m_total / store.mass[0] - 1.0).abs() < 1e-15);
    }
}

/// A box of grains squeezed by a platen, with strengths so low that everything breaks
/// at every pass.
fn weak_box(mechanism: Mechanism, comminution_limit: Option<f64>) -> (DemSolver, CrushingLayer) {
    let config = DemConfig::default()
        .with_friction(0.3)
        .with_damping(Damping::Local { alpha: 0.7 });
    let mut dem = DemSolver::new(vec![quartz()], config);
    let r = 1e-3;
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..3 {
                let x = Vector::new(i as f64, j as f64, k as f64) * 2.0 * r + Vector::repeat(r);
                dem.add_particle(Sphere::at_rest(x, r, 0));
            }
        }
    }
    let side = 8.0 * r;
    for (axis, lo) in [(Vector::x(), 0.0), (Vector::y(), 0.0), (Vector::z(), 0.0)] {
        dem.add_wall(Wall::new(WallShape::Plane {
            point: axis * lo,
            normal: axis,
        }));
        if axis != Vector::z() {
            dem.add_wall(Wall::new(WallShape::Plane {
                point: axis * side,
                normal: -axis,
            }));
        }
    }
    dem.add_wall(
        Wall::new(WallShape::Plane {
            point: Vector::z() * 6.0 * r,
            normal: -Vector::z(),
        })
        .with_velocity(Vector::new(0.0, 0.0, -0.05)),
    );
    let mut strength = StrengthModel::weibull(3.3, 1e3, 2e-3);
    strength.comminution_limit = comminution_limit;
    let breakage = BreakageConfig {
        criterion: Criterion::OctahedralShear,
        mechanism,
        interval: 2e-5,
        ..BreakageConfig::default()
    };
    (dem, CrushingLayer::new(strength, breakage, 3))
}

#[test]
fn mass_and_momentum_are_conserved_over_many_generations() {
    let (mut dem, mut layer) = weak_box(Mechanism::Split2, None);
    dem.prepare();
    let m0 = dem.particles().total_mass();
    let mut broken = 0;
    while layer
        .events()
        .iter()
        .map(|e| e.generation)
        .max()
        .unwrap_or(0)
        < 6
        && dem.time() < 0.02
    {
        dem.step();
        let before = dem.particles().momentum();
        let n = layer.step(&mut dem).unwrap_or(0);
        if n > 0 {
            broken += n;
            // A pass replaces particles without changing momentum (no force acts).
            let after = dem.particles().momentum();
            assert!(
                (after - before).norm() <= 1e-12 * before.norm().max(m0 * 1e-3),
                "momentum {before:?} → {after:?}"
            );
        }
    }
    let generations = layer.events().iter().map(|e| e.generation).max().unwrap();
    assert!(
        generations >= 6,
        "only {generations} generations ({broken} breakages)"
    );
    let err = (dem.particles().total_mass() / m0 - 1.0).abs();
    assert!(
        err < 1e-12,
        "relative mass error {err:e} after {broken} breakages"
    );
    // Every fragment is one generation below its parent, and no particle left the box.
    for e in layer.events() {
        for &f in &e.fragments {
            assert_eq!(layer.generation_of(f), Some(e.generation + 1));
        }
    }
    dem.check_finite().unwrap();
    for (x, r) in dem.particles().position.iter().zip(&dem.particles().radius) {
        assert!(
            x.iter().all(|&c| c > -0.5 * r && c < 8e-3 + 0.5 * r),
            "escaped: {x:?}"
        );
    }
}

#[test]
fn comminution_limit_holds() {
    let limit = 1.0e-3;
    let (mut dem, mut layer) = weak_box(Mechanism::Quadrilateral4, Some(limit));
    while dem.time() < 3e-3 {
        dem.step();
        layer.step(&mut dem);
    }
    assert!(!layer.events().is_empty());
    for e in layer.events() {
        assert!(
            e.diameter > limit,
            "a particle of {} m ≤ the limit broke",
            e.diameter
        );
    }
    let p = dem.particles();
    for (i, r) in p.radius.iter().enumerate() {
        if 2.0 * r <= limit {
            assert_eq!(layer.strength_of(p.id[i]), Some(f64::INFINITY));
        }
    }
    // Quadrilateral fragments of 2 mm grains are 1.26 mm, then 0.79 mm: the second
    // generation exists and is unbreakable.
    assert!(p.radius.iter().any(|r| 2.0 * r <= limit));
}

#[test]
fn breakage_log_records_the_event() {
    let (mut dem, mut layer) = weak_box(Mechanism::Trilateral3, None);
    while layer.events().is_empty() && dem.time() < 0.01 {
        dem.step();
        layer.step(&mut dem);
    }
    let e = &layer.events()[0];
    assert_eq!(e.fragments.len(), 3);
    assert!(e.q >= e.strength);
    assert!(
        e.principal_stresses[0] >= e.principal_stresses[1]
            && e.principal_stresses[1] >= e.principal_stresses[2]
    );
    assert_eq!(e.generation, 0);
    assert!((e.diameter - 2e-3).abs() < 1e-15);
}

#[test]
fn energy_capped_release_bounds_the_energy_of_new_fragments() {
    // Break every grain of the same loaded box once, with and without the cap, and
    // compare the elastic energy in the contacts just after the pass.
    let released = |cap: bool| {
        let (mut dem, _) = weak_box(Mechanism::Split2, None);
        let config = dem.config().with_energy_capped_release(cap);
        dem.set_config(config);
        while dem.walls()[5].force.z < 50.0 && dem.time() < 0.01 {
            dem.step();
        }
        let before = dem.contact_energy();
        let strength = StrengthModel::weibull(3.3, 1.0, 2e-3);
        let breakage = BreakageConfig {
            criterion: Criterion::OctahedralShear,
            mechanism: Mechanism::Split2,
            interval: 1.0,
            ..BreakageConfig::default()
        };
        let mut layer = CrushingLayer::new(strength, breakage, 1);
        let found = layer.find_breakages(dem.particles(), &dem);
        assert!(!found.is_empty());
        let stored: f64 = found.iter().map(|b| b.stored_energy).sum();
        rapier_crush::breakage::Crushable::apply_breakages(&mut dem, &found);
        dem.prepare();
        (before, stored, dem.contact_energy())
    };
    let (before, stored, capped) = released(true);
    let (_, _, full) = released(false);
    assert!(
        stored > 0.0 && stored <= before * (1.0 + 1e-9),
        "stored {stored} of {before} J"
    );
    // With the cap the fragments hold at most what their parents held (plus their
    // contacts with neighbours, which were part of it); without it, far more.
    assert!(
        capped <= 1.5 * before,
        "capped release stores {capped} J, contacts held {before} J"
    );
    assert!(
        full > 100.0 * before,
        "the paper's release stores {full} J against {before} J"
    );
}

/// The largest overlap of each particle with a sibling (a fragment of the same parent),
/// as a fraction of its radius, by brute force over all pairs.
fn sibling_overlaps(p: &ParticleStore) -> Vec<f64> {
    (0..p.len())
        .map(|i| {
            (0..p.len())
                .filter(|&j| i != j && p.are_siblings(i, j))
                .map(|j| p.radius[i] + p.radius[j] - (p.position[i] - p.position[j]).norm())
                .fold(0.0_f64, f64::max)
                / p.radius[i]
        })
        .collect()
}

/// One pass with `layer` checked against brute force: the particles it breaks are
/// exactly the loaded ones whose sibling overlap is at most `fraction` of their radius,
/// and it holds the other loaded ones. Returns (broken, held).
fn pass_against_brute_force(
    dem: &DemSolver,
    layer: &mut CrushingLayer,
    fraction: f64,
) -> (usize, usize) {
    let p = dem.particles();
    let overlaps = sibling_overlaps(p);
    let q = layer.criterion_values(p, dem);
    let mut free: Vec<u64> = (0..p.len())
        .filter(|&i| overlaps[i] <= fraction && q[i] > 0.0)
        .map(|i| p.id[i])
        .collect();
    let still = (0..p.len())
        .filter(|&i| overlaps[i] > fraction && q[i] > 0.0)
        .count();
    let mut broken: Vec<u64> = layer.find_breakages(p, dem).iter().map(|b| b.id).collect();
    broken.sort_unstable();
    free.sort_unstable();
    assert_eq!(broken, free, "the fragments tested are the released ones");
    assert_eq!(layer.held_in_last_pass(), still);
    (broken.len(), still)
}

/// Breaks every particle of `dem` that `layer` finds failing and records it.
fn break_all(dem: &mut DemSolver, layer: &mut CrushingLayer) -> usize {
    let found = layer.find_breakages(dem.particles(), dem);
    let ids = rapier_crush::breakage::Crushable::apply_breakages(dem, &found);
    layer.record(dem.time(), &found, &ids);
    dem.prepare();
    found.len()
}

/// Strengths far below any stress, and the paper's test or the hold on fragments that
/// overlap a sibling by more than a quarter of their radius.
fn layer_breaking_everything(release_overlap: Option<f64>) -> CrushingLayer {
    let config = BreakageConfig {
        interval: 1.0,
        release_overlap,
        ..BreakageConfig::default()
    };
    CrushingLayer::new(StrengthModel::weibull(3.3, 1.0, 2e-3), config, 1)
}

#[test]
fn fragments_jammed_inside_their_parents_wait_to_be_released() {
    // The loaded box, every grain broken at once.
    let (mut dem, _) = weak_box(Mechanism::Split2, None);
    while dem.walls()[5].force.z < 50.0 && dem.time() < 0.01 {
        dem.step();
    }
    let mut layer = layer_breaking_everything(Some(0.25));
    assert_eq!(break_all(&mut dem, &mut layer), 48);
    // Just placed, each fragment overlaps its sibling by 1.48 of its radius: the hold
    // keeps all 96 from the test, which under the paper's rule breaks all 96.
    assert!(sibling_overlaps(dem.particles()).iter().all(|&s| s > 1.4));
    assert_eq!(pass_against_brute_force(&dem, &mut layer, 0.25), (0, 96));
    let mut paper = layer_breaking_everything(None);
    assert_eq!(paper.find_breakages(dem.particles(), &dem).len(), 96);
    assert_eq!(paper.held_in_last_pass(), 0);
    // Boxed in by their neighbours and the walls, they stay jammed and held.
    for _ in 0..4000 {
        dem.step();
    }
    assert_eq!(pass_against_brute_force(&dem, &mut layer, 0.25), (0, 96));
}

/// Two fragments of radius `r` side by side along x, overlapping by `overlap`, each
/// pressed by a pair of opposite vertical loads of 100 N, and pushing each other apart
/// with 100 N: contacts given by hand.
struct Pair {
    r: f64,
    overlap: f64,
}

impl ContactSource for Pair {
    fn for_each_contact(&self, f: &mut dyn FnMut(&ContactRecord)) {
        let half = self.r - 0.5 * self.overlap;
        let centres = [Vector::new(-half, 0.0, 0.0), Vector::new(half, 0.0, 0.0)];
        for (i, c) in centres.iter().enumerate() {
            for s in [1.0, -1.0] {
                let n = Vector::z() * s;
                f(&ContactRecord {
                    particle: i,
                    partner: Partner::Wall(0),
                    point: c + n * self.r,
                    normal: n,
                    overlap: 1e-9,
                    force: -n * 100.0,
                });
            }
        }
        if self.overlap > 0.0 {
            f(&ContactRecord {
                particle: 0,
                partner: Partner::Particle(1),
                point: Vector::zeros(),
                normal: Vector::x(),
                overlap: self.overlap,
                force: -Vector::x() * 100.0,
            });
        }
    }
}

#[test]
fn a_fragment_is_tested_again_once_its_sibling_overlap_falls_below_the_fraction() {
    let r = 0.5e-3;
    let store_of = |families: [u64; 2]| {
        let mut store = ParticleStore::new();
        for x in [-r, r] {
            store.push(Sphere::at_rest(Vector::new(x, 0.0, 0.0), r, 0), &[quartz()]);
        }
        store.family.copy_from_slice(&families);
        store
    };
    let siblings = store_of([7, 7]);
    let strangers = store_of([7, 8]);
    // (overlap / r, broken, held) for siblings; strangers are never held.
    for (ratio, broken, held) in [(1.48, 0, 2), (0.3, 0, 2), (0.2, 2, 0), (0.0, 2, 0)] {
        let pair = Pair {
            r,
            overlap: ratio * r,
        };
        let mut layer = layer_breaking_everything(Some(0.25));
        let found = layer.find_breakages(&siblings, &pair);
        assert_eq!(
            (found.len(), layer.held_in_last_pass()),
            (broken, held),
            "δ/r = {ratio}"
        );
        let mut layer = layer_breaking_everything(Some(0.25));
        assert_eq!(
            layer.find_breakages(&strangers, &pair).len(),
            2,
            "δ/r = {ratio}"
        );
        assert_eq!(layer.held_in_last_pass(), 0);
    }
}

/// A sphere of radius `r` at the origin squeezed along z by two walls, each pressing
/// it by `overlap` with `force`.
struct Pressed {
    r: f64,
    overlap: f64,
    force: f64,
}

impl ContactSource for Pressed {
    fn for_each_contact(&self, f: &mut dyn FnMut(&ContactRecord)) {
        for (wall, n) in [(0, Vector::z()), (1, -Vector::z())] {
            f(&ContactRecord {
                particle: 0,
                partner: Partner::Wall(wall),
                point: n * (self.r - 0.5 * self.overlap),
                normal: n,
                overlap: self.overlap,
                force: -n * self.force,
            });
        }
    }
}

#[test]
fn the_layer_stresses_a_deeply_pressed_fine_by_its_lever() {
    use rapier_crush::strength::Distribution;
    use rapier_crush::Lever;
    let r = 1e-5;
    let mut store = ParticleStore::new();
    store.push(Sphere::at_rest(Vector::zeros(), r, 0), &[quartz()]);
    let strength_model =
        StrengthModel::weibull(3.3, 37.5e6, 2e-3).with_distribution(Distribution::Single);
    // (overlap / r, lever, broken): the surface lever sees q = 0.9 F/d² = 2 × strength at
    // any overlap; at mid-overlap q shrinks by 1 − δ/(2r), to 0.5 × strength at δ = 1.5 r,
    // and is nil once the fine is pressed in past its diameter (the lever is clipped at
    // its centre; unclipped, δ = 5 r would read 3 × strength).
    for (ratio, lever, broken) in [
        (0.1, Lever::Surface, 1),
        (1.5, Lever::Surface, 1),
        (5.0, Lever::Surface, 1),
        (0.1, Lever::MidOverlap, 1),
        (1.5, Lever::MidOverlap, 0),
        (5.0, Lever::MidOverlap, 0),
    ] {
        let config = BreakageConfig {
            interval: 0.0,
            lever,
            ..BreakageConfig::default()
        };
        let mut layer = CrushingLayer::new(strength_model, config, 1);
        layer.register(&store);
        let strength = layer.strength_of(store.id[0]).unwrap();
        let d = 2.0 * r;
        // Eq. (3) exactly: q = (2√2/π) F/d² ≈ 0.9 F/d² under diametral loading.
        let q_per_force = 2.0 * std::f64::consts::SQRT_2 / std::f64::consts::PI / (d * d);
        let pressed = Pressed {
            r,
            overlap: ratio * r,
            force: 2.0 * strength / q_per_force,
        };
        let found = layer.find_breakages(&store, &pressed);
        assert_eq!(found.len(), broken, "δ/r = {ratio}, {lever:?}");
        let q = layer.criterion_values(&store, &pressed)[0];
        let expected = match lever {
            Lever::Surface => 2.0 * strength,
            Lever::MidOverlap => 2.0 * strength * (1.0 - 0.5 * ratio).max(0.0),
        };
        assert!(
            (q - expected).abs() < 1e-9 * strength,
            "δ/r = {ratio}, {lever:?}: {q} vs {expected}"
        );
    }
}
