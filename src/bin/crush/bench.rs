//! `crush bench`: particle-steps per second on the issue's workloads, single-threaded and
//! on all cores, from identical starting states (results do not depend on the thread
//! count, so both runs follow the same trajectory).
//!
//! * `oedo620`: 620 spheres of 2 mm in a 30 mm cylinder, poured under gravity, then
//!   compressed by a servo platen to 10 MPa and held (the peers' `in.oedo620`);
//! * `poly20k`: 20,000 polydisperse spheres (d = 0.25–1.25 mm, size ratio 5) grown by
//!   radius expansion to a dense pack with locked-in stress, stepped with the walls fixed;
//! * `peer20k`: the peers' exact 20,000-sphere packing (`packing20k.txt`), with gravity
//!   and a servo platen, as in `in.bench20k`;
//! * `variants2k`, `variants20k`: 2,000 or 20,000 grains settled in a box under gravity,
//!   then the same state stepped by `dem`, `rapier-hertz` and `rapier-native` (one
//!   thread each: rapier is built without its `parallel` feature);
//! * `checkpoint` (with `--checkpoint DIR`): the next level of an oedometer run resumed
//!   from its checkpoint, breakage passes included, for `--steps` steps — how fast a run
//!   goes at the stage it has reached (late levels: many fragments, wide size ratios);
//! * `grid` (with `--checkpoint DIR`): the hierarchical grid's pair search alone on that
//!   checkpoint's spheres, with the search radii of the run's own list (r + skin),
//!   median of 41 searches per thread count.

use crate::in_threads;
use anyhow::{bail, Context, Result};
use clap::Args;
use rand::{Rng, SeedableRng};
use rapier_crush::neighbor::hgrid;
use rapier_crush::packing::{insert_random, CylinderRegion};
use rapier_crush::scenario::NeighborSpec;
use rapier_crush::{
    equilibrium::unbalanced_force_ratio, Damping, DemConfig, DemSolver, Material, Sphere, TimeStep,
    Vector, Wall, WallShape,
};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// Options of `crush bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Worker threads for the multi-threaded run (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Which cases to run (default: all available).
    #[arg(long, value_delimiter = ',', value_enum)]
    pub cases: Vec<Case>,
    /// The peers' 20k packing (x y z r per line).
    #[arg(long, default_value = "../shared/peers/common/packing20k.txt")]
    pub peer_packing: PathBuf,
    /// Seed of the random insertion of the 620-grain cases (`oedo620`, `spike`): other
    /// seeds give other random samples of the same workload, to set the voids ratios'
    /// scatter beside the peers' samples.
    #[arg(long, default_value_t = 32_452_867)]
    pub pour_seed: u64,
    /// Steps of the timed window in the 20k cases.
    #[arg(long, default_value_t = 10_000)]
    pub steps: u64,
    /// An oedometer run directory whose checkpoint the `checkpoint` case resumes.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// The `checkpoint` case on a run that has reached its `max_stress`: extend it to
    /// this stress (MPa) first, so that its next level can be timed.
    #[arg(long)]
    pub max_stress_mpa: Option<f64>,
    /// The `checkpoint` and `grid` cases with these neighbour settings instead of the
    /// run's own, as a scenario's `neighbor` block, e.g. '{"skin_floor": 0.25,
    /// "skin_cap": 1}': two settings timed on one saved state.
    #[arg(long)]
    pub neighbor: Option<String>,
    /// Write the figures as JSON here as well.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(Serialize)]
struct Figure {
    case: String,
    phase: String,
    threads: usize,
    particles: usize,
    steps: u64,
    wall_s: f64,
    particle_steps_per_s: f64,
    dt: f64,
    contacts: usize,
    candidates: usize,
    list_builds: usize,
}

const QUARTZ: Material = Material {
    shear_modulus: 28e9,
    poisson_ratio: 0.25,
    density: 2650.0,
};
const CYLINDER_RADIUS: f64 = 15e-3;

/// A case `--cases` accepts (see the module docs), named once, in [`Case::name`]: the
/// bench asks for cases by variant, so a misspelt name cannot silently never run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Case {
    /// 620 grains poured, compressed to 10 MPa and held.
    Oedo620,
    /// The pressure spike of one breakage at 5 MPa, and the cost of a pass.
    Spike,
    /// 20,000 polydisperse grains, walls fixed.
    Poly20k,
    /// The peers' 20,000-sphere packing under a servo platen.
    Peer20k,
    /// `dem` and the rapier variants on 2,000 settled grains.
    Variants2k,
    /// `dem` and the rapier variants on 20,000 settled grains.
    Variants20k,
    /// The pair search alone on a checkpoint's spheres.
    Grid,
    /// The next level of a run resumed from its checkpoint.
    Checkpoint,
}

impl Case {
    /// Every case, in the order they run.
    const ALL: [Case; 8] = [
        Case::Oedo620,
        Case::Spike,
        Case::Poly20k,
        Case::Peer20k,
        Case::Variants2k,
        Case::Variants20k,
        Case::Grid,
        Case::Checkpoint,
    ];

    /// The name on the command line and in the figures.
    fn name(self) -> &'static str {
        match self {
            Case::Oedo620 => "oedo620",
            Case::Spike => "spike",
            Case::Poly20k => "poly20k",
            Case::Peer20k => "peer20k",
            Case::Variants2k => "variants2k",
            Case::Variants20k => "variants20k",
            Case::Grid => "grid",
            Case::Checkpoint => "checkpoint",
        }
    }
}

impl clap::ValueEnum for Case {
    fn value_variants<'a>() -> &'a [Self] {
        &Self::ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.name()))
    }
}

/// Refuses a case list that would time nothing it names (clap has refused unknown
/// names): the peers' case without its packing, or a checkpoint case without
/// `--checkpoint`. Without `--cases`, cases whose input is missing are skipped with a
/// message instead.
fn check_cases(args: &BenchArgs) -> Result<()> {
    for &case in &args.cases {
        if case == Case::Peer20k && !args.peer_packing.exists() {
            bail!(
                "--cases peer20k: the packing {} does not exist (set --peer-packing)",
                args.peer_packing.display()
            );
        }
        if matches!(case, Case::Grid | Case::Checkpoint) && args.checkpoint.is_none() {
            bail!(
                "--cases {}: needs --checkpoint DIR, the run directory to time",
                case.name()
            );
        }
    }
    Ok(())
}

/// Runs the benchmarks and prints a table.
pub fn run(args: &BenchArgs) -> Result<()> {
    check_cases(args)?;
    let all = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let wants = |c: Case| args.cases.is_empty() || args.cases.contains(&c);
    let mut figures: Vec<Figure> = Vec::new();
    print_header();
    let thread_counts: Vec<usize> = if all > 1 { vec![1, all] } else { vec![1] };
    if wants(Case::Oedo620) {
        eprintln!("oedo620: pouring 620 grains (untimed)…");
        let poured = pour_620(args.pour_seed)?;
        for &t in &thread_counts {
            for f in in_threads(Some(t), || compress_620(poured.clone(), t))? {
                print_figure(&f);
                figures.push(f);
            }
        }
    }
    if wants(Case::Spike) {
        eprintln!("spike: pouring and loading 620 grains to 5 MPa (untimed)…");
        let loaded = load_620_to(pour_620(args.pour_seed)?, 5e6)?;
        spike_table(&loaded)?;
        pass_cost(&loaded)?;
    }
    if wants(Case::Poly20k) {
        eprintln!("poly20k: radius expansion of 20,000 grains (untimed)…");
        let pack = expand_poly20k()?;
        for &t in &thread_counts {
            let f = in_threads(Some(t), || {
                hold(
                    pack.clone(),
                    Case::Poly20k.name(),
                    "dense pack, walls fixed",
                    args.steps,
                    t,
                )
            })?;
            print_figure(&f);
            figures.push(f);
        }
    }
    if wants(Case::Peer20k) {
        if args.peer_packing.exists() {
            let pack = peer_20k(&args.peer_packing)?;
            for &t in &thread_counts {
                let f = in_threads(Some(t), || servo_window(pack.clone(), args.steps, t))?;
                print_figure(&f);
                figures.push(f);
            }
        } else {
            eprintln!(
                "peer20k: skipped, {} not found (set --peer-packing)",
                args.peer_packing.display()
            );
        }
    }
    for (case, n, dem_steps, rapier_steps) in [
        (Case::Variants2k, 2_000, 2_000, 500),
        (Case::Variants20k, 20_000, 1_000, 100),
    ] {
        if wants(case) {
            eprintln!("{}: settling {n} grains in a box (untimed)…", case.name());
            for f in in_threads(Some(1), || variants(n, dem_steps, rapier_steps))? {
                print_figure(&f);
                figures.push(f);
            }
        }
    }
    if let Some(dir) = &args.checkpoint {
        let neighbor = args.neighbor.as_deref().map(crate::parse_neighbor);
        let neighbor = neighbor.transpose().context("--neighbor")?;
        if wants(Case::Grid) {
            grid_searches(dir, neighbor.as_ref(), &thread_counts)?;
        }
        if wants(Case::Checkpoint) {
            for &t in &thread_counts {
                let window = || {
                    checkpoint_window(dir, neighbor.as_ref(), args.max_stress_mpa, args.steps, t)
                };
                let f = in_threads(Some(t), window)?;
                print_figure(&f);
                figures.push(f);
            }
        }
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&figures)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn print_header() {
    println!(
        "{:<8} {:<28} {:>7} {:>6} {:>8} {:>9} {:>13} {:>10} {:>8} {:>8} {:>7}",
        "case",
        "phase",
        "threads",
        "N",
        "steps",
        "wall s",
        "pstep/s",
        "dt s",
        "contacts",
        "listed",
        "builds"
    );
}

fn print_figure(f: &Figure) {
    println!(
        "{:<8} {:<28} {:>7} {:>6} {:>8} {:>9.2} {:>13.3e} {:>10.3e} {:>8} {:>8} {:>7}",
        f.case,
        f.phase,
        f.threads,
        f.particles,
        f.steps,
        f.wall_s,
        f.particle_steps_per_s,
        f.dt,
        f.contacts,
        f.candidates,
        f.list_builds
    );
}

fn contacts(dem: &DemSolver) -> usize {
    let mut n = 0;
    rapier_crush::ContactSource::for_each_contact(dem, &mut |c| {
        if matches!(c.partner, rapier_crush::Partner::Particle(_)) {
            n += 1
        }
    });
    n
}

/// Runs `run` on `dem` as one timed window and reports it; the state must stay finite.
fn timed(
    case: &str,
    phase: &str,
    threads: usize,
    dem: &mut DemSolver,
    run: impl FnOnce(&mut DemSolver) -> Result<()>,
) -> Result<Figure> {
    dem.prepare();
    let (s0, b0) = (dem.steps(), dem.neighbor_stats().1);
    let start = Instant::now();
    run(dem)?;
    let wall_s = start.elapsed().as_secs_f64();
    dem.check_finite().map_err(anyhow::Error::msg)?;
    Ok(figure(case, phase, threads, dem, (s0, b0), wall_s))
}

/// The figure of a window of `wall_s` seconds that began at step and list-build counts
/// `(s0, b0)` and left the solver in `dem`.
fn figure(
    case: &str,
    phase: &str,
    threads: usize,
    dem: &DemSolver,
    (s0, b0): (u64, usize),
    wall_s: f64,
) -> Figure {
    let steps = dem.steps() - s0;
    Figure {
        case: case.into(),
        phase: phase.into(),
        threads,
        particles: dem.particles().len(),
        steps,
        wall_s,
        particle_steps_per_s: dem.particles().len() as f64 * steps as f64 / wall_s,
        dt: dem.dt(),
        contacts: contacts(dem),
        candidates: dem.candidate_pairs(),
        list_builds: dem.neighbor_stats().1 - b0,
    }
}

fn oedometer_walls(dem: &mut DemSolver) {
    dem.add_wall(Wall::new(WallShape::Cylinder {
        axis_point: Vector::zeros(),
        axis: Vector::z(),
        radius: CYLINDER_RADIUS,
    }));
    dem.add_wall(Wall::new(WallShape::Plane {
        point: Vector::zeros(),
        normal: Vector::z(),
    }));
}

/// The peers' protocol: random insertion (`seed`), settling under 10 g until KE < 2e-9 J, then
/// 10,000 steps at 1 g. Grains and walls share the quartz constants (walls elastic).
fn pour_620(seed: u64) -> Result<DemSolver> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // The region of `in.oedo620`'s `fix insert/pack ... all_in yes`: whole spheres
    // inside r ≤ 13.9 mm, 1.1 ≤ z ≤ 25.9 mm, so centres within r ≤ 12.9 mm and
    // 2.1 ≤ z ≤ 24.9 mm (`insert_random` bounds whole spheres too).
    let region = CylinderRegion {
        radius: 13.9e-3,
        z_min: 1.1e-3,
        z_max: 25.9e-3,
    };
    let radii = vec![1e-3; 620];
    let x = insert_random(&radii, &region, &mut rng)?;
    let config = DemConfig::default()
        .with_gravity(Vector::new(0.0, 0.0, -98.1))
        .with_friction(0.5)
        .with_damping(Damping::Viscous { restitution: 0.5 })
        .with_time_step(TimeStep::Fixed(2.107e-7));
    let mut dem = DemSolver::new(vec![QUARTZ], config);
    for &p in &x {
        dem.add_particle(Sphere::at_rest(p, 1e-3, 0));
    }
    oedometer_walls(&mut dem);
    for w in dem.walls_mut() {
        w.material = rapier_crush::WallMaterial::Elastic(QUARTZ);
    }
    for _ in 0..60 {
        for _ in 0..10_000 {
            dem.step();
        }
        if dem.particles().kinetic_energy() < 2e-9 {
            break;
        }
    }
    dem.set_config(DemConfig {
        gravity: Vector::new(0.0, 0.0, -9.81),
        ..*dem.config()
    });
    for _ in 0..10_000 {
        dem.step();
    }
    dem.check_finite().map_err(anyhow::Error::msg)?;
    Ok(dem)
}

fn top_of(dem: &DemSolver) -> f64 {
    let p = dem.particles();
    (0..p.len())
        .map(|i| p.position[i].z + p.radius[i])
        .fold(f64::MIN, f64::max)
}

/// Adds a platen (a disk the size of the cylinder) `gap` above the highest grain.
fn add_platen(dem: &mut DemSolver, gap: f64) -> usize {
    let z = top_of(dem) + gap;
    let wall = Wall::new(WallShape::Disk {
        centre: Vector::new(0.0, 0.0, z),
        normal: -Vector::z(),
        radius: CYLINDER_RADIUS,
    })
    .with_material(dem.walls()[0].material);
    dem.add_wall(wall)
}

/// The peers' servo: v = v_max k_p (F_target − F)/F_target, |v| ≤ v_max = 0.1 m/s, k_p = 1.
fn servo(dem: &mut DemSolver, platen: usize, target_force: f64) {
    servo_at(dem, platen, target_force, 0.1);
}

fn servo_at(dem: &mut DemSolver, platen: usize, target_force: f64, v_max: f64) {
    let f = dem.walls()[platen].force.z;
    let v = v_max * ((target_force - f) / target_force).clamp(-1.0, 1.0);
    dem.walls_mut()[platen].velocity = Vector::new(0.0, 0.0, -v);
}

fn platen_z(dem: &DemSolver, platen: usize) -> f64 {
    match dem.walls()[platen].shape {
        WallShape::Disk { centre, .. } => centre.z,
        _ => unreachable!("the platen is a disk"),
    }
}

/// Compresses a poured sample with the servo to `stress` (Pa) and freezes the platen.
fn load_620_to(mut dem: DemSolver, stress: f64) -> Result<DemSolver> {
    let platen = add_platen(&mut dem, 50e-6);
    let area = std::f64::consts::PI * CYLINDER_RADIUS * CYLINDER_RADIUS;
    for target in [0.1e6, stress] {
        for _ in 0..150 {
            let z0 = platen_z(&dem, platen);
            for _ in 0..2000 {
                servo(&mut dem, platen, target * area);
                dem.step();
            }
            let sigma = dem.walls()[platen].force.z / area;
            if (sigma / target - 1.0).abs() < 0.005 && (platen_z(&dem, platen) - z0).abs() < 2e-8 {
                break;
            }
        }
    }
    dem.walls_mut()[platen].velocity = Vector::zeros();
    Ok(dem)
}

/// The pressure spike of the paper's overlapping fragments: the ten most stressed grains
/// of a sample at 5 MPa are broken at once, then the sample runs for the paper's 0.003 s
/// with the platen held. Reports the peak platen stress, kinetic energy and the largest
/// overlap between non-sibling particles, for each mechanism and fragment release time.
fn spike_table(loaded: &DemSolver) -> Result<()> {
    use rapier_crush::breakage::{BreakageConfig, Criterion, Crushable, CrushingLayer, Mechanism};
    use rapier_crush::strength::StrengthModel;
    let platen = loaded.walls().len() - 1;
    let area = std::f64::consts::PI * CYLINDER_RADIUS * CYLINDER_RADIUS;
    let sigma0 = loaded.walls()[platen].force.z / area;
    println!("\npressure spike: 10 grains broken at once at σ = {:.2} MPa, then 3 ms with the platen held", sigma0 / 1e6);
    println!(
        "{:<10} {:>10} {:>6} {:>12} {:>12} {:>14} {:>14} {:>10}",
        "fragments",
        "release s",
        "cap",
        "peak σ/σ0",
        "final σ/σ0",
        "peak KE (J)",
        "max δ/r (nb)",
        "wall s"
    );
    // `None` is the control: the same 3 ms with nothing broken.
    for mechanism in [
        None,
        Some(Mechanism::Split2),
        Some(Mechanism::Trilateral3),
        Some(Mechanism::Quadrilateral4),
    ] {
        // (release time, energy cap)
        let releases: &[(f64, bool)] = if mechanism.is_some() {
            &[
                (0.0, false),
                (2e-5, false),
                (1e-4, false),
                (5e-4, false),
                (0.0, true),
                (5e-4, true),
            ]
        } else {
            &[(0.0, false)]
        };
        for &(release, cap) in releases {
            let mut dem = loaded.clone();
            dem.set_config(
                dem.config()
                    .with_fragment_release_time(release)
                    .with_energy_capped_release(cap),
            );
            dem.prepare();
            if let Some(mechanism) = mechanism {
                let config = BreakageConfig {
                    criterion: Criterion::OctahedralShear,
                    mechanism,
                    interval: 1.0,
                    ..BreakageConfig::default()
                };
                let mut layer =
                    CrushingLayer::new(StrengthModel::weibull(3.3, 37.5e6, 2e-3), config, 1);
                let q = layer.criterion_values(dem.particles(), &dem);
                let mut order: Vec<usize> = (0..q.len()).collect();
                order.sort_by(|&a, &b| q[b].total_cmp(&q[a]));
                let found = layer.force_breakages(dem.particles(), &dem, &order[..10]);
                dem.apply_breakages(&found);
            }
            let start = Instant::now();
            let t_end = dem.time() + 0.003;
            let (mut peak_sigma, mut peak_ke, mut peak_overlap) = (0.0_f64, 0.0_f64, 0.0_f64);
            while dem.time() < t_end {
                dem.step();
                if dem.steps() % 20 != 0 {
                    continue;
                }
                peak_sigma = peak_sigma.max(dem.walls()[platen].force.z / area);
                peak_ke = peak_ke.max(dem.particles().kinetic_energy());
                let p = dem.particles();
                rapier_crush::ContactSource::for_each_contact(&dem, &mut |c| {
                    if let rapier_crush::Partner::Particle(j) = c.partner {
                        let i = c.particle;
                        if !p.are_siblings(i, j) {
                            peak_overlap =
                                peak_overlap.max(c.overlap / p.radius[i].min(p.radius[j]));
                        }
                    }
                });
            }
            dem.check_finite().map_err(anyhow::Error::msg)?;
            println!(
                "{:<10} {:>10.1e} {:>6} {:>12.3} {:>12.3} {:>14.3e} {:>14.4} {:>10.2}",
                mechanism.map_or("none".to_string(), |m| m.count().to_string()),
                release,
                if cap { "yes" } else { "no" },
                peak_sigma / sigma0,
                dem.walls()[platen].force.z / area / sigma0,
                peak_ke,
                peak_overlap,
                start.elapsed().as_secs_f64()
            );
        }
    }
    Ok(())
}

/// What the crushing layer costs when nothing breaks: 20,000 steps of the loaded sample
/// without a layer, then with a layer whose pass falls due every 0.003 s (the paper's
/// interval), and the time of one pass on its own and of one early-pass probe (the
/// unbalanced-force ratio). Without a layer no stress is ever computed.
fn pass_cost(loaded: &DemSolver) -> Result<()> {
    use rapier_crush::breakage::{BreakageConfig, CrushingLayer};
    use rapier_crush::strength::StrengthModel;
    let steps = 20_000;
    let mut plain = loaded.clone();
    plain.prepare();
    let start = Instant::now();
    for _ in 0..steps {
        plain.step();
    }
    let t_plain = start.elapsed().as_secs_f64();
    let mut dem = loaded.clone();
    dem.prepare();
    // Strong grains: every pass tests all particles and breaks none.
    let strength = StrengthModel::weibull(3.3, 1e12, 2e-3);
    let mut layer = CrushingLayer::new(strength, BreakageConfig::default(), 1);
    layer.restart_clock(dem.time());
    let start = Instant::now();
    let mut passes = 0;
    for _ in 0..steps {
        dem.step();
        if layer.is_due(dem.time()) {
            passes += 1;
        }
        layer.step(&mut dem);
    }
    let t_layer = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let repeats = 200;
    for _ in 0..repeats {
        let found = layer.find_breakages(dem.particles(), &dem);
        assert!(found.is_empty());
    }
    let t_pass = start.elapsed().as_secs_f64() / repeats as f64;
    let start = Instant::now();
    let mut ratio = 0.0;
    for _ in 0..repeats {
        ratio += unbalanced_force_ratio(dem.particles(), &dem, Vector::zeros());
    }
    let t_probe = start.elapsed().as_secs_f64() / repeats as f64;
    let t_step = t_plain / steps as f64;
    println!(
        "\nbreakage-pass cost, {} grains: {steps} steps {t_plain:.3} s without a layer, {t_layer:.3} s with one ({passes} passes at 0.003 s); one pass {:.1} µs = {:.2} steps; one early-pass probe {:.1} µs = {:.2} steps (unbalanced-force ratio {:.1e})",
        dem.particles().len(),
        t_pass * 1e6,
        t_pass / t_step,
        t_probe * 1e6,
        t_probe / t_step,
        ratio / repeats as f64
    );
    Ok(())
}

/// Servo stages 0.1, 1, 5 and 10 MPa (2000-step chunks until |σ/σ_t − 1| < 0.5 % and the
/// platen moved < 20 nm in the chunk), then 20,000 steps with the platen frozen.
fn compress_620(mut dem: DemSolver, threads: usize) -> Result<Vec<Figure>> {
    let platen = add_platen(&mut dem, 50e-6);
    dem.prepare();
    let area = std::f64::consts::PI * CYLINDER_RADIUS * CYLINDER_RADIUS;
    let case = Case::Oedo620.name();
    let compress = timed(case, "servo 0.1→10 MPa", threads, &mut dem, |dem| {
        for target in [0.1e6, 1e6, 5e6, 10e6] {
            let mut converged = false;
            for _ in 0..150 {
                let z0 = platen_z(dem, platen);
                for _ in 0..2000 {
                    servo(dem, platen, target * area);
                    dem.step();
                }
                let sigma = dem.walls()[platen].force.z / area;
                if (sigma / target - 1.0).abs() < 0.005 && (platen_z(dem, platen) - z0).abs() < 2e-8
                {
                    converged = true;
                    break;
                }
            }
            if !converged {
                bail!("oedo620: the servo did not settle at {target:.1e} Pa");
            }
            let h = platen_z(dem, platen);
            let e = area * h / dem.particles().solid_volume() - 1.0;
            eprintln!(
                "  [{threads} thread(s)] σ = {:.3} MPa, e = {e:.4}",
                dem.walls()[platen].force.z / area / 1e6
            );
        }
        Ok(())
    })?;
    dem.walls_mut()[platen].velocity = Vector::zeros();
    let held = timed(case, "hold at 10 MPa", threads, &mut dem, |dem| {
        for _ in 0..20_000 {
            dem.step();
        }
        Ok(())
    })?;
    Ok(vec![compress, held])
}

/// 20,000 grains with diameters uniform in 0.25–1.25 mm, inserted at a solid fraction of
/// 0.3 in a closed 30 mm cylinder sized for 0.62, and grown frictionless to full size by
/// radius expansion: a dense pack with its locked-in stress, which is reported. The
/// timed run then has friction 0.5 and viscous damping, like the peers' workloads.
fn expand_poly20k() -> Result<DemSolver> {
    let n = 20_000;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20_000);
    let radii: Vec<f64> = (0..n)
        .map(|_| 0.5 * (0.25e-3 + 1.0e-3 * rng.random::<f64>()))
        .collect();
    let solid: f64 = radii
        .iter()
        .map(|&r| rapier_crush::particles::sphere_volume(r))
        .sum();
    let area = std::f64::consts::PI * CYLINDER_RADIUS * CYLINDER_RADIUS;
    let height = solid / 0.62 / area;
    let start_scale = (0.3_f64 / 0.62).cbrt();
    let region = CylinderRegion {
        radius: CYLINDER_RADIUS,
        z_min: 0.0,
        z_max: height,
    };
    let small: Vec<f64> = radii.iter().map(|r| r * start_scale).collect();
    let x = insert_random(&small, &region, &mut rng)?;
    let mut dem = DemSolver::new(
        vec![QUARTZ],
        DemConfig::default().with_damping(Damping::Local { alpha: 0.7 }),
    );
    for (&p, &r) in x.iter().zip(&small) {
        dem.add_particle(Sphere::at_rest(p, r, 0));
    }
    oedometer_walls(&mut dem);
    let top = dem.add_wall(Wall::new(WallShape::Plane {
        point: Vector::new(0.0, 0.0, height),
        normal: -Vector::z(),
    }));
    rapier_crush::scene::expand_radii(&mut dem, start_scale)?;
    dem.set_config(
        DemConfig::default()
            .with_friction(0.5)
            .with_damping(Damping::Viscous { restitution: 0.5 }),
    );
    for _ in 0..20_000 {
        dem.step();
    }
    eprintln!(
        "  solid fraction {:.3}, top-wall stress {:.3} MPa, {} contacts, kinetic energy {:.2e} J",
        solid / (area * height),
        dem.walls()[top].force.z / area / 1e6,
        contacts(&dem),
        dem.particles().kinetic_energy()
    );
    Ok(dem)
}

fn hold(mut dem: DemSolver, case: &str, phase: &str, steps: u64, threads: usize) -> Result<Figure> {
    timed(case, phase, threads, &mut dem, |dem| {
        for _ in 0..steps {
            dem.step();
        }
        Ok(())
    })
}

/// The peers' `in.bench20k`: the shared packing, gravity, a servo platen 1 µm above the
/// highest grain with target 10 MPa, `steps` timed steps at dt = 7.901e-8 s.
fn peer_20k(path: &std::path::Path) -> Result<DemSolver> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let config = DemConfig::default()
        .with_gravity(Vector::new(0.0, 0.0, -9.81))
        .with_friction(0.5)
        .with_damping(Damping::Viscous { restitution: 0.5 })
        .with_time_step(TimeStep::Fixed(7.901e-8));
    let mut dem = DemSolver::new(vec![QUARTZ], config);
    for (k, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty())
    {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}:{}: expected four numbers", path.display(), k + 1))?;
        if v.len() != 4 {
            bail!("{}:{}: expected x y z r", path.display(), k + 1);
        }
        dem.add_particle(Sphere::at_rest(Vector::new(v[0], v[1], v[2]), v[3], 0));
    }
    oedometer_walls(&mut dem);
    for w in dem.walls_mut() {
        w.material = rapier_crush::WallMaterial::Elastic(QUARTZ);
    }
    add_platen(&mut dem, 1e-6);
    Ok(dem)
}

fn servo_window(mut dem: DemSolver, steps: u64, threads: usize) -> Result<Figure> {
    let platen = dem.walls().len() - 1;
    let area = std::f64::consts::PI * CYLINDER_RADIUS * CYLINDER_RADIUS;
    timed(
        Case::Peer20k.name(),
        "gravity bed + servo platen",
        threads,
        &mut dem,
        |dem| {
            for _ in 0..steps {
                servo(dem, platen, 10e6 * area);
                dem.step();
            }
            Ok(())
        },
    )
}

/// `checkpoint`: the run in `dir` resumed, with `neighbor`'s settings if given, and
/// loaded on for `steps` steps (from the same saved state for every thread count).
fn checkpoint_window(
    dir: &std::path::Path,
    neighbor: Option<&NeighborSpec>,
    max_stress_mpa: Option<f64>,
    steps: u64,
    threads: usize,
) -> Result<Figure> {
    let mut run = rapier_crush::scene::OedometerRun::resume(dir)
        .with_context(|| format!("resuming {}", dir.display()))?;
    if let Some(mpa) = max_stress_mpa {
        run.extend_to(mpa * 1e6).context("--max-stress-mpa")?;
    }
    if let Some(spec) = neighbor {
        run.set_config(spec.apply(*run.solver().config()));
    }
    let start_counts = (run.solver().steps(), run.solver().neighbor_stats().1);
    let start_relists = run.solver().relists();
    let start = Instant::now();
    let (_, passes) = run.advance(steps)?;
    let wall_s = start.elapsed().as_secs_f64();
    let phase = format!("next level of {}", dir.display());
    let f = figure("ckpt", &phase, threads, run.solver(), start_counts, wall_s);
    eprintln!(
        "  checkpoint: {} steps, {passes} breakage passes, a list build every {:.1} steps, \
         {} relistings of a few particles",
        f.steps,
        f.steps as f64 / f.list_builds.max(1) as f64,
        run.solver().relists() - start_relists
    );
    Ok(f)
}

/// Pair searches timed per `grid` measurement; the median is reported.
const GRID_SEARCHES: usize = 41;

/// `grid`: the hierarchical grid's pair search alone (a list build's largest part) on
/// the spheres of a checkpoint, with the search radii r + skin its solver lists with
/// (or would with `neighbor`'s settings), timed `GRID_SEARCHES` times per thread count.
/// Prints the skins' range, the median and the fastest search.
fn grid_searches(
    dir: &std::path::Path,
    neighbor: Option<&NeighborSpec>,
    thread_counts: &[usize],
) -> Result<()> {
    let run = rapier_crush::scene::OedometerRun::resume(dir)
        .with_context(|| format!("resuming {}", dir.display()))?;
    // A checkpoint taken after a breakage pass holds its fragments unlisted, and other
    // settings need a list of their own: a prepared copy lists them as the run would.
    let mut solver = run.solver().clone();
    if let Some(spec) = neighbor {
        solver.set_config(spec.apply(*solver.config()));
    }
    solver.prepare();
    let p = solver.particles();
    if p.is_empty() {
        bail!("{} holds no particles", dir.display());
    }
    let skins = solver
        .skins()
        .context("the prepared solver's pair list is out of date")?;
    let search: Vec<f64> = p.radius.iter().zip(skins).map(|(r, s)| r + s).collect();
    let mut ratio: Vec<f64> = p.radius.iter().zip(skins).map(|(r, s)| s / r).collect();
    ratio.sort_by(f64::total_cmp);
    eprintln!(
        "  grid: skin / r from {:.3} to {:.3}, median {:.3}",
        ratio[0],
        ratio[ratio.len() - 1],
        ratio[ratio.len() / 2]
    );
    for &t in thread_counts {
        let mut pairs = Vec::new();
        let mut ms: Vec<f64> = in_threads(Some(t), || {
            Ok((0..GRID_SEARCHES)
                .map(|_| {
                    let start = Instant::now();
                    hgrid::find_pairs(&p.position, &search, usize::MAX, &mut pairs);
                    1e3 * start.elapsed().as_secs_f64()
                })
                .collect())
        })?;
        ms.sort_by(f64::total_cmp);
        eprintln!(
            "  grid: {} spheres, {} pairs, {t} thread(s): median {:.2} ms, fastest {:.2} ms",
            p.len(),
            pairs.len(),
            ms[GRID_SEARCHES / 2],
            ms[0]
        );
    }
    Ok(())
}

/// `variants2k` / `variants20k`: `n` quartz grains (r = 0.5 mm) settled under gravity in
/// a box of five planes, then the same state stepped by `dem`, `rapier-hertz` and
/// `rapier-native` (the box as half-space colliders). Rapier's windows are shorter.
fn variants(n: usize, dem_steps: u64, rapier_steps: u64) -> Result<Vec<Figure>> {
    let r = 0.5e-3;
    let side = (n as f64).cbrt().ceil() as usize;
    // Slightly closer than touching: every lattice neighbour starts in contact.
    let spacing = 1.999 * r;
    let width = side as f64 * spacing;
    let config = DemConfig::default()
        .with_gravity(Vector::new(0.0, 0.0, -9.81))
        .with_friction(0.5)
        .with_damping(Damping::Local { alpha: 0.7 });
    let mut dem = DemSolver::new(vec![QUARTZ], config);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20);
    for k in 0..n {
        let (i, j, l) = (k % side, (k / side) % side, k / (side * side));
        let jitter = Vector::new(rng.random(), rng.random(), 0.0) * (0.02 * r);
        let x = Vector::new(i as f64 + 0.5, j as f64 + 0.5, l as f64 + 0.5) * spacing + jitter;
        dem.add_particle(Sphere::at_rest(x, r, 0));
    }
    let planes = box_planes(width);
    for &(point, normal) in &planes {
        dem.add_wall(Wall::new(WallShape::Plane { point, normal }));
    }
    // Let the lattice relax its initial overlaps (untimed).
    for _ in 0..3000 {
        dem.step();
    }
    eprintln!("  settled: {} contacts", contacts(&dem));
    let case = format!("var{}k", n / 1000);
    let mut out = vec![hold(dem.clone(), &case, "dem, gravity box", dem_steps, 1)?];
    eprintln!("  dem window done");
    for (mode, phase) in [
        (
            rapier_crush::rapier::ContactMode::Hertz,
            "rapier-hertz, gravity box",
        ),
        (
            rapier_crush::rapier::ContactMode::Native,
            "rapier-native, gravity box",
        ),
    ] {
        out.push(rapier_window(
            &dem,
            &planes,
            mode,
            &case,
            phase,
            rapier_steps,
        )?);
    }
    Ok(out)
}

/// The floor and four sides of an open box `width` wide, as (point, inward normal).
fn box_planes(width: f64) -> [(Vector, Vector); 5] {
    [
        (Vector::zeros(), Vector::z()),
        (Vector::zeros(), Vector::x()),
        (Vector::new(width, 0.0, 0.0), -Vector::x()),
        (Vector::zeros(), Vector::y()),
        (Vector::new(0.0, width, 0.0), -Vector::y()),
    ]
}

/// Steps the state of `dem` through a rapier variant and times the window.
fn rapier_window(
    dem: &DemSolver,
    planes: &[(Vector, Vector)],
    mode: rapier_crush::rapier::ContactMode,
    case: &str,
    phase: &str,
    steps: u64,
) -> Result<Figure> {
    use rapier3d_f64::prelude::*;
    let v = |x: &rapier_crush::Vector| rapier3d_f64::math::Vector::new(x.x, x.y, x.z);
    let mut world = PhysicsWorld::new();
    world.gravity = v(&dem.config().gravity);
    for (point, normal) in planes {
        let body = world.insert_body(RigidBodyBuilder::fixed().translation(v(point)));
        world.insert_collider(
            ColliderBuilder::halfspace(nalgebra::Unit::new_unchecked(v(normal))).friction(0.0),
            Some(body),
        );
    }
    let mut grains = rapier_crush::rapier::CrushableGrains::new(
        dem.materials().to_vec(),
        rapier_crush::rapier::GrainsConfig::default()
            .with_mode(mode)
            .with_friction(dem.config().particle_friction)
            .with_damping(dem.config().damping),
        None,
        0,
    );
    let p = dem.particles();
    for i in 0..p.len() {
        grains.insert_grain(
            &mut world,
            Sphere {
                velocity: p.velocity[i],
                ..Sphere::at_rest(p.position[i], p.radius[i], p.material[i])
            },
        );
    }
    // The first step builds rapier's broad and narrow phases from scratch.
    eprintln!("  {phase}: {} grains inserted", grains.particles().len());
    grains.step(&mut world, &(), &());
    let start = Instant::now();
    for _ in 0..steps {
        grains.step(&mut world, &(), &());
    }
    let wall_s = start.elapsed().as_secs_f64();
    let q = grains.particles();
    q.check_finite(grains.time())
        .map_err(|e| anyhow::anyhow!("{phase}: {e}"))?;
    let touching = grains
        .contacts()
        .iter()
        .filter(|c| matches!(c.partner, rapier_crush::Partner::Particle(_)))
        .count();
    Ok(Figure {
        case: case.into(),
        phase: phase.into(),
        threads: 1,
        particles: q.len(),
        steps,
        wall_s,
        particle_steps_per_s: q.len() as f64 * steps as f64 / wall_s,
        dt: world.integration_parameters.dt,
        contacts: touching,
        candidates: world.narrow_phase.contact_pairs().count(),
        list_builds: 0,
    })
}
