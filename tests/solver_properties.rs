//! Properties of the `dem` solver: the particle stress of diametral loading (eq. 3, at
//! either lever),
//! conservation of momentum, determinism across runs and thread counts, and the
//! neighbour search at 1000:1 size ratios.

use rand::{Rng, SeedableRng};
use rapier_crush::contacts::ContactSource;
use rapier_crush::neighbor::hgrid;
use rapier_crush::stress::{particle_stresses, Lever, PrincipalStress};
use rapier_crush::{
    Damping, DemConfig, DemSolver, Material, Sphere, TimeStep, Vector, Wall, WallShape,
};

fn quartz() -> Material {
    Material::new(28e9, 0.25, 2650.0)
}

#[test]
fn diametral_loading_between_platens_gives_q_of_eq_3() {
    // A 2 mm sphere squeezed quasi-statically between two rigid platens.
    let r = 1e-3;
    let config = DemConfig::default().with_damping(Damping::Local { alpha: 0.7 });
    let mut dem = DemSolver::new(vec![quartz()], config);
    dem.add_particle(Sphere::at_rest(Vector::new(0.0, 0.0, r), r, 0));
    dem.add_wall(Wall::new(WallShape::Plane {
        point: Vector::zeros(),
        normal: Vector::z(),
    }));
    dem.add_wall(
        Wall::new(WallShape::Disk {
            centre: Vector::new(0.0, 0.0, 2.0 * r),
            normal: -Vector::z(),
            radius: 5e-3,
        })
        .with_velocity(Vector::new(0.0, 0.0, -0.01)),
    );
    let mut stresses = Vec::new();
    let mut checked = 0;
    while dem.time() < 2e-3 {
        dem.step();
        if dem.steps() % 200 != 0 {
            continue;
        }
        let (top, bottom) = (dem.walls()[1].force.z, -dem.walls()[0].force.z);
        if top < 10.0 {
            continue;
        }
        // Quasi-static: both platens carry the same force.
        assert!(
            (top / bottom - 1.0).abs() < 0.01,
            "top {top} N, bottom {bottom} N"
        );
        let f = 0.5 * (top + bottom);
        particle_stresses(dem.particles(), &dem, Lever::Surface, &mut stresses);
        let p = PrincipalStress::of(&stresses[0]);
        let d = 2.0 * r;
        let ratio = p.octahedral_shear() / (f / (d * d));
        assert!(
            (ratio / 0.9003 - 1.0).abs() < 0.005,
            "q/(F/d²) = {ratio} at F = {f} N"
        );
        // At mid-overlap the same forces act δ/2 closer to the centre.
        let mut overlaps = Vec::new();
        dem.for_each_contact(&mut |c| overlaps.push(c.overlap));
        let delta = overlaps.iter().sum::<f64>() / overlaps.len() as f64;
        particle_stresses(dem.particles(), &dem, Lever::MidOverlap, &mut stresses);
        let mid = PrincipalStress::of(&stresses[0]).octahedral_shear();
        let expected = p.octahedral_shear() * (1.0 - delta / (2.0 * r));
        assert!((mid / expected - 1.0).abs() < 1e-3, "{mid} vs {expected}");
        // The major principal direction is the loading axis.
        assert!(p.directions[0].z.abs() > 0.999);
        checked += 1;
    }
    assert!(
        checked > 10,
        "the platen must load the sphere ({checked} checks)"
    );
}

/// A cloud of frictional spheres with random velocities and no walls.
fn cloud(seed: u64, n: usize) -> DemSolver {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let config = DemConfig::default()
        .with_friction(0.5)
        .with_damping(Damping::Viscous { restitution: 0.7 });
    let mut dem = DemSolver::new(vec![quartz()], config);
    let side = (n as f64).cbrt().ceil() as usize;
    for k in 0..n {
        let (i, j, l) = (k % side, (k / side) % side, k / (side * side));
        let x = Vector::new(i as f64, j as f64, l as f64) * 2.05e-3;
        let r = 1e-3 * (0.6 + 0.4 * rng.random::<f64>());
        let v = Vector::new(rng.random(), rng.random(), rng.random()) - Vector::repeat(0.5);
        let w = Vector::new(rng.random(), rng.random(), rng.random()) * 100.0;
        dem.add_particle(Sphere {
            velocity: v,
            angular_velocity: w,
            ..Sphere::at_rest(x, r, 0)
        });
    }
    // Converge the cloud so that it collides.
    let centre = Vector::repeat(0.5 * (side - 1) as f64 * 2.05e-3);
    for i in 0..n {
        let inward = (centre - dem.particles().position[i]) * 1000.0;
        let v = dem.particles().velocity[i] + inward;
        dem.set_velocity(i, v);
    }
    dem
}

#[test]
fn momentum_is_conserved_without_walls() {
    let mut dem = cloud(11, 300);
    let p0 = dem.particles().momentum();
    let scale = dem.particles().total_mass() * 1.0;
    let mut contacts = 0;
    for k in 0..3000 {
        dem.step();
        if k % 100 == 0 {
            rapier_crush::ContactSource::for_each_contact(&dem, &mut |_| contacts += 1);
        }
    }
    assert!(
        contacts > 500,
        "the cloud must be colliding ({contacts} contacts sampled)"
    );
    let drift = (dem.particles().momentum() - p0).norm() / scale;
    assert!(drift < 1e-13, "momentum drift {drift:e}");
}

/// Final positions ordered by particle id.
fn positions_by_id(dem: &DemSolver) -> Vec<Vector> {
    let p = dem.particles();
    let mut v: Vec<(u64, Vector)> =
        p.id.iter()
            .copied()
            .zip(p.position.iter().copied())
            .collect();
    v.sort_by_key(|e| e.0);
    v.into_iter().map(|e| e.1).collect()
}

#[test]
fn same_input_gives_identical_results() {
    let run = || {
        let mut dem = cloud(5, 200);
        for _ in 0..2000 {
            dem.step();
        }
        positions_by_id(&dem)
    };
    assert_eq!(run(), run());
}

#[cfg(feature = "parallel")]
#[test]
fn thread_count_does_not_change_a_single_bit() {
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                // Converge until the blocked, parallel force loop (from 4,096 pairs)
                // has many blocks and crossing pairs, then some more.
                let mut dem = cloud(7, 6000);
                let mut steps = 0;
                while dem.candidate_pairs() < 16_384 && steps < 50_000 {
                    dem.step();
                    steps += 1;
                }
                assert!(dem.candidate_pairs() >= 16_384, "{}", dem.candidate_pairs());
                for _ in 0..300 {
                    dem.step();
                }
                positions_by_id(&dem)
            })
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn spatial_sorting_only_reorders() {
    let run = |sort: bool| {
        let mut dem = cloud(9, 500);
        let config = DemConfig {
            spatial_sort: sort,
            ..*dem.config()
        };
        let mut sorted = DemSolver::new(dem.materials().to_vec(), config);
        let p = dem.particles_mut();
        for i in 0..p.len() {
            sorted.add_particle(Sphere {
                position: p.position[i],
                velocity: p.velocity[i],
                angular_velocity: p.angular_velocity[i],
                radius: p.radius[i],
                material: 0,
            });
        }
        for _ in 0..500 {
            sorted.step();
        }
        positions_by_id(&sorted)
    };
    let (a, b) = (run(true), run(false));
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max);
    // Only the summation order differs: round-off, far below a nanometre.
    assert!(worst < 1e-12, "largest position difference {worst:e} m");
}

#[test]
fn hierarchical_grid_stays_efficient_at_1000_to_1() {
    // 40 large spheres (r = 1 mm) in a bed of 10,000 fine ones (r = 1 µm): the single
    // level grid's cells are sized by the large spheres and hold crowds of fine ones.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut x = Vec::new();
    let mut a = Vec::new();
    for _ in 0..40 {
        x.push(Vector::new(rng.random(), rng.random(), rng.random()) * 8e-3);
        a.push(1e-3);
    }
    for _ in 0..10_000 {
        x.push(Vector::new(rng.random(), rng.random(), rng.random()) * 8e-3);
        a.push(1e-6 * (1.0 + rng.random::<f64>()));
    }
    let mut pairs = Vec::new();
    let multi = hgrid::find_pairs(&x, &a, usize::MAX, &mut pairs);
    let multi_pairs = pairs.clone();
    let single = hgrid::find_pairs(&x, &a, 1, &mut pairs);
    assert_eq!(multi_pairs, pairs, "both searches find the same pairs");
    let per_pair = |s: &hgrid::SearchStats| s.tested as f64 / s.found.max(1) as f64;
    eprintln!(
        "found {} pairs; tested per pair found: hierarchical {:.1} ({} levels), single level {:.1}",
        multi.found,
        per_pair(&multi),
        multi.levels,
        per_pair(&single)
    );
    assert!(
        multi.tested * 20 < single.tested,
        "hierarchy tests {} vs single {}",
        multi.tested,
        single.tested
    );
}

/// Every overlapping pair, by brute force over all pairs of current positions.
fn overlapping_pairs(dem: &DemSolver) -> Vec<(usize, usize)> {
    let p = dem.particles();
    let mut v = Vec::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            if (p.position[i] - p.position[j]).norm() < p.radius[i] + p.radius[j] {
                v.push((i, j));
            }
        }
    }
    v
}

fn listed_contacts(dem: &DemSolver) -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    rapier_crush::ContactSource::for_each_contact(dem, &mut |c| {
        if let rapier_crush::Partner::Particle(j) = c.partner {
            v.push((c.particle.min(j), c.particle.max(j)));
        }
    });
    v.sort_unstable();
    v
}

/// Steps a colliding cloud 2,000 times, asserting at every step that the pair list
/// holds exactly the overlapping pairs, and returns the list builds it took.
fn builds_listing_every_contact(mut dem: DemSolver, label: &str) -> usize {
    let mut contacts = 0;
    for step in 0..2000 {
        dem.step();
        let expected = overlapping_pairs(&dem);
        assert_eq!(listed_contacts(&dem), expected, "{label}, step {step}");
        contacts += expected.len();
    }
    assert!(contacts > 20_000, "the cloud must collide ({contacts})");
    let builds = dem.neighbor_stats().1;
    eprintln!("{label}: {contacts} contacts, {builds} builds");
    builds
}

#[test]
fn pair_lists_never_miss_a_contact_of_a_fast_particle() {
    // A converging cloud with one particle in twenty shot through it at 30 m/s, forty
    // times the others' speed: the speed-dependent skins must still catch every
    // contact, at every step, and need fewer rebuilds than skins without the speed term.
    let run = |skin_steps: f64| {
        let mut dem = cloud(13, 400);
        dem.set_config(dem.config().with_skin_steps(skin_steps));
        for i in (0..400).step_by(20) {
            let v = Vector::new(30.0, -20.0, 10.0) * if i % 40 == 0 { 1.0 } else { -1.0 };
            dem.set_velocity(i, v);
        }
        builds_listing_every_contact(dem, &format!("skin_steps {skin_steps}"))
    };
    let (adaptive, fixed) = (run(50.0), run(0.0));
    assert!(
        2 * adaptive < fixed,
        "{adaptive} builds with speed-dependent skins, {fixed} without"
    );
}

/// The converging cloud with one particle in twenty shot through it at 30 m/s, over a
/// rising floor with friction, relisting at most `limit` particles at a time instead
/// of a list build (0: always builds) and with the spatial sort `sorted`.
fn shot_cloud(limit: usize, sorted: bool) -> DemSolver {
    let mut dem = cloud(13, 400);
    let config = dem
        .config()
        .with_relist_limit(limit)
        .with_spatial_sort(sorted);
    dem.set_config(config);
    dem.add_wall(
        Wall::new(WallShape::Plane {
            point: Vector::new(0.0, 0.0, -0.9e-3),
            normal: Vector::z(),
        })
        .with_friction(0.3)
        .with_velocity(Vector::new(0.0, 0.0, 2.0)),
    );
    for i in (0..400).step_by(20) {
        let v = Vector::new(30.0, -20.0, 10.0) * if i % 40 == 0 { 1.0 } else { -1.0 };
        dem.set_velocity(i, v);
    }
    dem
}

#[test]
fn relisting_the_particles_that_used_their_skins_misses_no_contact() {
    let relisted = builds_listing_every_contact(shot_cloud(8, true), "relist 8");
    let built = builds_listing_every_contact(shot_cloud(0, true), "relist 0");
    assert!(
        relisted < built,
        "{relisted} builds when relisting, {built} without"
    );
}

#[test]
fn relisting_changes_no_force_by_a_bit() {
    // Kept in their order, the particles see the same touching pairs, in the same order,
    // with the same histories, whether their lists are built again or relisted: apart
    // candidates add nothing, so the two runs must agree to the last bit, walls and
    // friction included.
    let run = |limit: usize| {
        let mut dem = shot_cloud(limit, false);
        let mut floor_steps = 0;
        for _ in 0..2000 {
            dem.step();
            floor_steps += usize::from(dem.walls()[0].force != Vector::zeros());
        }
        (dem, floor_steps)
    };
    let ((built, floor_steps), (relisted, _)) = (run(0), run(8));
    assert!(
        relisted.relists() > 100,
        "{} relistings",
        relisted.relists()
    );
    assert!(
        floor_steps > 100,
        "the floor must be hit ({floor_steps} steps)"
    );
    let (b, r) = (built.particles(), relisted.particles());
    assert_eq!(b.position, r.position);
    assert_eq!(b.velocity, r.velocity);
    assert_eq!(b.angular_velocity, r.angular_velocity);
}

#[test]
fn a_saved_solver_that_relists_goes_on_as_the_one_that_was_not_saved() {
    // The references, skins and skin rule a relisting leaves are part of the saved
    // state: a solver saved and loaded mid-run relists as the one that goes on.
    let mut dem = shot_cloud(8, true);
    for _ in 0..1000 {
        dem.step();
    }
    let mut saved = Vec::new();
    ciborium::into_writer(&dem, &mut saved).expect("saving");
    let mut loaded: DemSolver = ciborium::from_reader(saved.as_slice()).expect("loading");
    for _ in 0..1000 {
        dem.step();
        loaded.step();
    }
    assert!(dem.relists() > 50, "{} relistings", dem.relists());
    assert_eq!(dem.relists(), loaded.relists());
    assert_eq!(dem.neighbor_stats(), loaded.neighbor_stats());
    let (a, b) = (dem.particles(), loaded.particles());
    assert_eq!(a.position, b.position);
    assert_eq!(a.velocity, b.velocity);
}

/// The step the unaltered cloud's grains would set: the fine-sprinkled clouds keep it,
/// so that their fines (with the grains' mass) stay stable and both runs of a test
/// take the same steps.
fn grain_time_step(seed: u64, n: usize) -> TimeStep {
    let mut grains = cloud(seed, n);
    grains.prepare();
    TimeStep::Fixed(grains.dt())
}

#[test]
fn pair_lists_with_a_skin_floor_never_miss_a_contact_of_the_fines() {
    // One particle in ten is a 20 µm fine among 1.2–2 mm grains, a size ratio of 60–100
    // as in late crushing levels. The floor widens the fines' skins to a quarter of the
    // mean radius and caps the grains' at the mean: every contact is still listed at
    // every step, with fewer rebuilds than skins tied to the smallest particle.
    // The fines keep the grains' mass, so the grains' step stays stable for them.
    let dt = grain_time_step(17, 400);
    let run = |floor: f64| {
        let mut dem = cloud(17, 400);
        dem.set_config(dem.config().with_skin_floor(floor).with_time_step(dt));
        for i in (0..400).step_by(10) {
            dem.particles_mut().radius[i] = 2e-5;
        }
        builds_listing_every_contact(dem, &format!("skin floor {floor}"))
    };
    let (floored, tied) = (run(0.25), run(0.0));
    assert!(
        floored < tied,
        "{floored} builds with the floor, {tied} without"
    );
}

/// The converging cloud with the skin floor, a skin cap of `cap` × r applied to the
/// fines with more than `crowd` fines about them (0: to all), and the grains' step.
fn capped_cloud(seed: u64, n: usize, cap: f64, crowd: usize) -> DemSolver {
    let dt = grain_time_step(seed, n);
    let mut dem = cloud(seed, n);
    dem.set_config(
        dem.config()
            .with_skin_floor(0.25)
            .with_skin_cap(cap)
            .with_skin_cap_crowd(crowd)
            .with_time_step(dt),
    );
    dem
}

#[test]
fn a_skin_cap_keeps_a_crowd_of_fines_to_its_real_neighbours() {
    // 216 fines of 5 µm radius on a 12 µm lattice in the void at a cell centre of the
    // converging cloud: the debris of a cascade in one contact. The floor gives each
    // fine a skin of about 13 µm, so a fine lists every other fine within 36 µm; capped
    // at its own radius, only those within 20 µm. Every contact must still be listed at
    // every step, and the crowd must list several times fewer pairs, whether the cap
    // applies to every fine or only to those with more than 32 fines about them (the
    // neighbourhood of a fine, 3 cubes of 2 × 13 µm a side, holds up to 216 of this
    // crowd).
    let run = |cap: f64, crowd: usize| {
        let mut dem = capped_cloud(19, 600, cap, crowd);
        let centre = Vector::repeat(2.5 * 2.05e-3);
        for k in 0..216 {
            let (i, j, l) = (k % 6, (k / 6) % 6, k / 36);
            let offset = Vector::new(i as f64, j as f64, l as f64) - Vector::repeat(2.5);
            let fine = 2 * k + 1;
            dem.particles_mut().radius[fine] = 5e-6;
            dem.particles_mut().position[fine] = centre + offset * 12e-6;
            dem.set_velocity(fine, Vector::zeros());
        }
        dem.step();
        let pairs = dem.neighbor_stats().0.found;
        builds_listing_every_contact(dem, &format!("skin cap {cap} above {crowd} fines"));
        pairs
    };
    let uncapped = run(0.0, 0);
    for (capped, crowd) in [(run(1.0, 0), 0), (run(1.0, 32), 32)] {
        assert!(
            3 * capped < uncapped,
            "{capped} listed pairs with the cap above {crowd} fines, {uncapped} without"
        );
    }
}

#[test]
fn a_skin_cap_on_crowds_leaves_scattered_fines_alone() {
    // One particle in ten is a 5 µm fine, each in its own place among the grains: the
    // floor's skin (about 18 µm) spares them a rebuild every few steps. A cap on every
    // fine thins their skins to 5 µm and rebuilds more often; a cap on crowds of more
    // than 32 fines finds none and must leave the run as it is without a cap, to the
    // last bit.
    let run = |cap: f64, crowd: usize| {
        let mut dem = capped_cloud(23, 400, cap, crowd);
        for i in (0..400).step_by(10) {
            dem.particles_mut().radius[i] = 5e-6;
        }
        dem
    };
    let (mut plain, mut crowds) = (run(0.0, 0), run(1.0, 32));
    for _ in 0..2000 {
        plain.step();
        crowds.step();
    }
    assert_eq!(plain.neighbor_stats().1, crowds.neighbor_stats().1);
    assert_eq!(plain.particles().position, crowds.particles().position);
    assert_eq!(plain.particles().velocity, crowds.particles().velocity);
    let all = builds_listing_every_contact(run(1.0, 0), "cap on all");
    let crowd = builds_listing_every_contact(run(1.0, 32), "cap on crowds");
    assert!(
        crowd < all,
        "{crowd} builds with the cap on crowds, {all} with the cap on every particle"
    );
}

/// A fine caught in a grain's wall contact can lie wholly inside the wall: a 1 mm-radius
/// grain pressed 10 µm into the floor (the overlap a 60 N wall contact at 30 MPa gives)
/// with a 0.5 µm fragment 2 µm below the floor's surface, under the grain. It is
/// counted as buried whichever way it moves, and so is one as deep that touches nothing
/// inside; one whose centre only is past the surface is not.
#[test]
fn a_fine_wholly_inside_a_wall_is_counted_as_buried() {
    let (r, fine) = (1e-3, 0.5e-6);
    let mut dem = DemSolver::new(vec![quartz()], DemConfig::default());
    dem.add_wall(Wall::new(WallShape::Plane {
        point: Vector::zeros(),
        normal: Vector::z(),
    }));
    dem.add_particle(Sphere::at_rest(Vector::new(0.0, 0.0, r - 10e-6), r, 0));
    dem.add_particle(Sphere::at_rest(Vector::new(0.0, 0.0, -2e-6), fine, 0));
    assert_eq!(dem.buried_in_walls(), 1);
    dem.set_velocity(1, Vector::new(0.0, 0.0, -0.5));
    assert_eq!(dem.buried_in_walls(), 1, "moving further in");
    let lone = dem.add_particle(Sphere::at_rest(Vector::new(5e-3, 0.0, -2e-6), fine, 0));
    assert_eq!(dem.buried_in_walls(), 2, "alone in the wall");
    dem.add_particle(Sphere::at_rest(Vector::new(-5e-3, 0.0, -0.4e-6), fine, 0));
    assert_eq!(
        dem.buried_in_walls(),
        2,
        "a centre past the surface is a contact"
    );
    dem.set_velocity(lone, Vector::new(0.0, 0.0, -3.7));
    assert_eq!(dem.buried_in_walls(), 2);
}

/// A fine left alone deep inside the solid floor is pushed back out by its wall contact
/// within a few steps: the buried state is a transient, not a lost particle.
#[test]
fn a_lone_fine_deep_in_the_floor_is_pushed_back_into_the_cell() {
    let fine = 0.5e-6;
    let mut dem = DemSolver::new(vec![quartz()], DemConfig::default());
    dem.add_wall(Wall::new(WallShape::Plane {
        point: Vector::zeros(),
        normal: Vector::z(),
    }));
    dem.add_particle(Sphere::at_rest(Vector::new(0.0, 0.0, -2e-6), fine, 0));
    let mut steps = 0;
    while dem.buried_in_walls() > 0 {
        dem.step();
        steps += 1;
        assert!(steps < 100, "still wholly in the floor after {steps} steps");
    }
    assert!(
        dem.particles().velocity[0].z > 0.0,
        "moving back into the cell"
    );
}

/// The fine that stopped session 46's surface-law run at 19 MPa, wholly in the floor
/// and moving further in: r = 0.62 µm at 3.7 m/s. The floor turns it and it comes back
/// into the cell, having gone as deep as energy allows: with no damping,
/// ½ m v² + U(δ₀) = U(δ_max), U = (2/5) F δ for Hertz, read from the floor's force at
/// the start. With the inertia of `fig16_surface_scaled.json`'s density scaling and a
/// step 100 times shorter than its own the bounce is resolved and the bound is met to
/// 0.1 %. With the density-scaled step of
/// `fig16_surface_scaled.json` (4.2e-7 s, 1.6 µm a step) the fine's wall contact sits
/// at the guard's edge, ω dt ≈ 1, and leapfrog turns it in 3 steps: it goes 8 % past
/// the bound and leaves with 15 % more energy than it had (measured), a coarse bounce
/// but a bounded one, which is all the record of a buried fine needs.
#[test]
fn a_fine_driven_into_the_floor_is_turned_back_as_deep_as_energy_allows() {
    let scaled = DemConfig::default().with_density_scaling(4.2e-7);
    let resolved = drive_fine_into_floor(scaled.with_time_step(TimeStep::Fixed(4.2e-9)));
    let scaled = drive_fine_into_floor(scaled.with_time_step(TimeStep::Safety(0.2)));
    eprintln!("resolved {resolved:?}\nscaled {scaled:?}");
    assert_eq!(resolved.mass, scaled.mass, "the same scaled inertia");
    assert!(resolved.steps > 100, "{resolved:?}");
    assert!(
        (resolved.deepest / resolved.bound - 1.0).abs() < 1e-3,
        "{resolved:?}"
    );
    assert!(
        (resolved.energy_ratio - 1.0).abs() < 1e-4,
        "an undamped resolved bounce keeps its energy: {resolved:?}"
    );
    assert!(scaled.steps < 10, "{scaled:?}");
    assert!(scaled.deepest < 1.2 * scaled.bound, "{scaled:?}");
}

/// The same fine at the same coarse step with the local damping of the scenario files
/// (α = 0.7): the leapfrog's gain at the guard's edge is outweighed, and the bounce
/// gives back less energy than the fine brought, so the coarse step cannot pump energy
/// into fines that bounce off walls in those runs.
#[test]
fn at_the_guards_edge_the_files_local_damping_outweighs_the_leapfrog_gain() {
    let config = DemConfig::default()
        .with_density_scaling(4.2e-7)
        .with_time_step(TimeStep::Safety(0.2));
    let undamped = drive_fine_into_floor(config);
    let damped = drive_fine_into_floor(config.with_damping(Damping::Local { alpha: 0.7 }));
    eprintln!("undamped {undamped:?}\ndamped {damped:?}");
    assert!(undamped.energy_ratio > 1.0, "{undamped:?}");
    assert!(damped.energy_ratio < 1.0, "{damped:?}");
}

/// How a lone fine driven into the floor came back out.
#[derive(Debug)]
struct Bounce {
    /// Steps until it was no longer wholly inside.
    steps: u64,
    /// Its deepest overlap with the floor (m).
    deepest: f64,
    /// The deepest overlap energy allows (m).
    bound: f64,
    /// Its inertial mass at the start (kg).
    mass: f64,
    /// Its kinetic and contact energy when it came out, over what it had at the start.
    energy_ratio: f64,
}

fn drive_fine_into_floor(config: DemConfig) -> Bounce {
    let (fine, depth, speed) = (0.62e-6, 0.5e-6, 3.7);
    let mut dem = DemSolver::new(vec![quartz()], config);
    dem.add_wall(Wall::new(WallShape::Plane {
        point: Vector::zeros(),
        normal: Vector::z(),
    }));
    dem.add_particle(Sphere::at_rest(
        Vector::new(0.0, 0.0, -fine - depth),
        fine,
        0,
    ));
    dem.set_velocity(0, Vector::new(0.0, 0.0, -speed));
    dem.prepare();
    let overlap = |dem: &DemSolver| fine - dem.particles().position[0].z;
    // Kinetic energy at the inertia it has (a raise trades speed for inertia) and the
    // Hertz energy of its wall contact.
    let energy = |dem: &DemSolver| dem.particles().kinetic_energy() + dem.contact_energy();
    let (delta0, stored, brought) = (overlap(&dem), dem.contact_energy(), energy(&dem));
    let mass = dem.particles().inertial_mass(0);
    // U ∝ δ^{5/2}: the depth at which the contact holds all the energy brought.
    let bound = delta0 * (brought / stored).powf(0.4);
    let mut deepest = delta0;
    while dem.buried_in_walls() > 0 {
        dem.step();
        dem.check_finite().unwrap();
        deepest = deepest.max(overlap(&dem));
        assert!(dem.steps() < 100_000, "still wholly in the floor");
    }
    assert!(
        dem.particles().velocity[0].z > 0.0,
        "moving back into the cell"
    );
    Bounce {
        steps: dem.steps(),
        deepest,
        bound,
        mass,
        energy_ratio: energy(&dem) / brought,
    }
}
