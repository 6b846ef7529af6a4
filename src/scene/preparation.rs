//! Sample preparation for the oedometer: particle sizes from the sample specification,
//! random insertion at a low solid fraction, radius expansion to full size (Itasca 2005),
//! optionally a frictionless compaction under the seating stress down to a chosen voids
//! ratio, and seating of the top platen at a small stress with the loading friction,
//! giving a dense random packing with no locked-in forces.

use super::error::SceneError;
use crate::analysis::voids_ratio;
use crate::contact_law::Damping;
use crate::contacts::{ContactSource as _, Partner};
use crate::math::Vector;
use crate::packing::{insert_random, CylinderRegion};
use crate::particles::Sphere;
use crate::scenario::{OedometerSetup, SampleSpec};
use crate::solver::{DemConfig, DemSolver};
use crate::walls::{Wall, WallShape};
use rand::Rng;
use rand_distr::{Distribution as _, Normal};

/// Solid fraction at insertion, low enough for random sequential addition to succeed.
const INSERTION_SOLID_FRACTION: f64 = 0.25;
/// Relative radius growth per growth step.
const GROWTH_PER_STEP: f64 = 5e-5;
/// Largest mean overlap δ / min(rᵢ, rⱼ) of the grain contacts that radius expansion may
/// leave: the cell cannot hold its spheres without significant overlap beyond it.
/// Expanded into the paper's cell at e = 0.82, 620 grains of 2 mm overlap by 0.59 % on
/// average (1.8 % at most); shortened to e = 0.70 3.0 %, 0.60 5.5 %, 0.50 7.2 %; the
/// graded sample of Fig. 11 4.0 % at 0.60 and 7.0 % at 0.50. Seating lets them out
/// whatever they were, to e = 0.83–0.90 for all of those monodisperse cells, so a
/// tighter cell never gives the denser sample it asks for.
const MAX_EXPANSION_OVERLAP: f64 = 0.05;

/// The particle diameters of a sample (m), deterministic for a given `rng` state.
///
/// A graded sample is log-normal by mass with median d50 and σ_ln = ln(cu)/1.5349
/// (d60/d10 = exp((z₆₀ − z₁₀) σ) with z the normal quantiles), truncated to
/// [d_min, d_max]; by number that is a log-normal with median d50·exp(−3σ²)
/// (Hatch–Choate), which is what is sampled.
pub fn sample_diameters<R: Rng>(spec: &SampleSpec, rng: &mut R) -> Vec<f64> {
    match (spec.diameter, spec.grading) {
        (Some(d), _) => vec![d; spec.count],
        (None, Some(g)) => {
            let sigma = g.cu.ln() / (0.253_347 + 1.281_552);
            let mu = g.d50.ln() - 3.0 * sigma * sigma;
            // Validation guarantees cu > 1 and d50 > 0, hence a finite μ and σ > 0.
            let Ok(normal) = Normal::new(mu, sigma) else {
                return vec![g.d50; spec.count];
            };
            let mut out = Vec::with_capacity(spec.count);
            while out.len() < spec.count {
                let d = normal.sample(rng).exp();
                if (g.d_min..=g.d_max).contains(&d) {
                    out.push(d);
                }
            }
            out
        }
        (None, None) => Vec::new(),
    }
}

/// A prepared oedometer: the solver with cylinder (wall 0), bottom (wall 1) and top
/// platen (wall 2), and the seating stress reached.
pub struct PreparedSample {
    /// The solver, configured for loading.
    pub dem: DemSolver,
    /// Index of the top platen.
    pub platen: usize,
    /// Cross-section of the cell (m²).
    pub area: f64,
}

/// The top platen's height above the bottom (m).
pub fn platen_height(dem: &DemSolver, platen: usize) -> f64 {
    dem.walls()[platen].shape.origin().z
}

/// Builds and prepares the sample. `config` is the loading configuration (friction,
/// damping, time step). Radius expansion runs frictionless (or at the sample's
/// preparation friction) with local damping 0.7 in the closed cell; if the sample asks
/// for a `seated_voids_ratio`, the platen then compacts the frictionless packing at
/// `seating_stress` (Pa) down to it; finally the platen is seated at `seating_stress`
/// with the loading friction.
pub fn prepare_oedometer<R: Rng>(
    setup: &OedometerSetup,
    config: DemConfig,
    wall_friction: f64,
    seating_stress: f64,
    rng: &mut R,
) -> Result<PreparedSample, SceneError> {
    let g = setup.geometry;
    let radius = 0.5 * g.diameter;
    let area = std::f64::consts::PI * radius * radius;
    let diameters = sample_diameters(&setup.sample, rng);
    let solid: f64 = diameters
        .iter()
        .map(|d| std::f64::consts::PI / 6.0 * d.powi(3))
        .sum();
    // Radius expansion fills a cell whose height gives the requested initial voids ratio.
    let height = setup
        .sample
        .initial_voids_ratio
        .map_or(g.height, |e| (solid * (1.0 + e) / area).min(g.height));
    let full_fraction = solid / (area * height);
    let start_scale = (INSERTION_SOLID_FRACTION / full_fraction).cbrt().min(1.0);
    let small: Vec<f64> = diameters.iter().map(|d| 0.5 * d * start_scale).collect();
    let region = CylinderRegion {
        radius,
        z_min: 0.0,
        z_max: height,
    };
    let centres = insert_random(&small, &region, rng)
        .map_err(|e| SceneError::Unstable(format!("sample insertion: {e}")))?;
    let prep_config = DemConfig {
        particle_friction: setup.sample.preparation_friction,
        damping: Damping::Local { alpha: 0.7 },
        gravity: Vector::zeros(),
        ..config
    };
    let mut dem = DemSolver::new(setup.materials.clone(), prep_config);
    for (&x, &r) in centres.iter().zip(&small) {
        dem.add_particle(Sphere::at_rest(x, r, setup.material));
    }
    dem.add_wall(Wall::new(WallShape::Cylinder {
        axis_point: Vector::zeros(),
        axis: Vector::z(),
        radius,
    }));
    dem.add_wall(Wall::new(WallShape::Plane {
        point: Vector::zeros(),
        normal: Vector::z(),
    }));
    let platen = dem.add_wall(Wall::new(WallShape::Disk {
        centre: Vector::new(0.0, 0.0, height),
        normal: -Vector::z(),
        radius,
    }));
    expand_radii(&mut dem, start_scale)?;
    let cell = Cell {
        platen,
        area,
        solid,
    };
    check_expansion_overlap(&dem, &cell, setup.sample.initial_voids_ratio)?;
    if let Some(target) = setup.sample.seated_voids_ratio {
        compact_frictionless(&mut dem, &cell, seating_stress, target)?;
    }
    // Seat with the loading friction: left frictionless, the packing would go on
    // creeping under the platen (to e = 0.807 in the paper's cell, below its 0.82).
    dem.set_config(config);
    for w in dem.walls_mut() {
        w.friction = wall_friction;
    }
    seat_platen(&mut dem, &cell, seating_stress)?;
    settle(&mut dem)?;
    Ok(PreparedSample { dem, platen, area })
}

/// Grows every radius from `start_scale` of its final value to full size, alternating
/// growth and relaxation so that the packing rearranges instead of jamming dynamically.
pub fn expand_radii(dem: &mut DemSolver, start_scale: f64) -> Result<(), SceneError> {
    let mut scale = start_scale;
    while scale < 1.0 {
        for _ in 0..200 {
            let f = (1.0 + GROWTH_PER_STEP).min(1.0 / scale);
            dem.scale_radii(f);
            scale *= f;
            dem.step();
            if scale >= 1.0 {
                break;
            }
        }
        for _ in 0..300 {
            dem.step();
        }
        dem.check_finite().map_err(SceneError::Unstable)?;
    }
    // Remove the round-off of the repeated products: radii exactly as specified.
    let s = 1.0 / scale;
    if (s - 1.0).abs() > 0.0 {
        dem.scale_radii(s);
    }
    Ok(())
}

/// Refuses a packing that radius expansion could only make by pressing its spheres
/// into each other (mean overlap above [`MAX_EXPANSION_OVERLAP`]): the cell asked for,
/// by `initial_voids_ratio` or by the count in the full cell, is too small for them.
fn check_expansion_overlap(
    dem: &DemSolver,
    cell: &Cell,
    initial_voids_ratio: Option<f64>,
) -> Result<(), SceneError> {
    let (mean, max) = grain_overlaps(dem);
    if mean <= MAX_EXPANSION_OVERLAP {
        return Ok(());
    }
    let e = cell.voids_ratio(dem);
    let (field, asked) = match initial_voids_ratio {
        Some(asked) => ("sample.initial_voids_ratio", format!("e = {asked}")),
        None => ("sample.count", format!("the full cell, e = {e:.4},")),
    };
    Err(SceneError::Preparation {
        field,
        reason: format!(
            "radius expansion into {asked} pressed the grains into each other by {:.1} % of \
             their radius on average ({:.0} % at most; more than {:.0} % is too much for a \
             packing without significant overlap): the cell is too small for them",
            100.0 * mean,
            100.0 * max,
            100.0 * MAX_EXPANSION_OVERLAP
        ),
        voids_ratio: e,
    })
}

/// Mean and largest overlap δ / min(rᵢ, rⱼ) of the grain–grain contacts (0 without
/// any).
fn grain_overlaps(dem: &DemSolver) -> (f64, f64) {
    let p = dem.particles();
    let (mut n, mut sum, mut max) = (0_usize, 0.0_f64, 0.0_f64);
    dem.for_each_contact(&mut |c| {
        if let Partner::Particle(j) = c.partner {
            let ratio = c.overlap / p.radius[c.particle].min(p.radius[j]);
            n += 1;
            sum += ratio;
            max = max.max(ratio);
        }
    });
    (sum / n.max(1) as f64, max)
}

/// Platen speed limit while seating (m/s).
const SEATING_SPEED: f64 = 0.05;
/// Steps between the seating loops' checks of the platen.
const SEATING_BLOCK: usize = 500;
/// Blocks after which seating gives up.
const SEATING_BLOCKS: usize = 2000;
/// Relative error of the platen force (N) accepted as seated.
const SEATING_TOLERANCE: f64 = 0.02;
/// How far below `sample.seated_voids_ratio` a packing may first carry the seating
/// stress and still count as compacted to it.
const SEATED_VOIDS_TOLERANCE: f64 = 1e-3;

/// The cell a sample is seated in, as the seating loops measure it.
struct Cell {
    /// Index of the top platen.
    platen: usize,
    /// Cross-section (m²).
    area: f64,
    /// Solid volume of the sample (m³).
    solid: f64,
}

impl Cell {
    /// The voids ratio from the platen gap and the solid volume.
    fn voids_ratio(&self, dem: &DemSolver) -> f64 {
        voids_ratio(self.area, platen_height(dem, self.platen), self.solid)
    }
}

/// Lowers the top platen until it carries `stress` (Pa) at rest.
fn seat_platen(dem: &mut DemSolver, cell: &Cell, stress: f64) -> Result<(), SceneError> {
    let (platen, target) = (cell.platen, stress * cell.area);
    for _ in 0..SEATING_BLOCKS {
        let h0 = platen_height(dem, platen);
        for _ in 0..SEATING_BLOCK {
            servo_step(dem, platen, target);
        }
        if seated(dem, platen, target, h0) {
            dem.walls_mut()[platen].velocity = Vector::zeros();
            return Ok(());
        }
    }
    Err(SceneError::Unstable(format!(
        "the platen did not seat at {stress:.3e} Pa during preparation"
    )))
}

/// Seats the platen at `stress` (Pa) with frictionless grains, which slide into the
/// voids, until the cell's voids ratio falls to `target`. A packing that comes to rest
/// above `target` has jammed, and one that first carries the stress already below
/// `target` cannot be loosened by compaction: both are errors naming
/// `sample.seated_voids_ratio` and the voids ratio found.
fn compact_frictionless(
    dem: &mut DemSolver,
    cell: &Cell,
    stress: f64,
    target: f64,
) -> Result<(), SceneError> {
    let frictionless = DemConfig {
        particle_friction: 0.0,
        ..*dem.config()
    };
    dem.set_config(frictionless);
    let (platen, force) = (cell.platen, stress * cell.area);
    // The voids ratio at which the packing first carries the seating stress: expanded
    // into too short a cell, it lies below `target` while its locked-in forces still
    // hold the platen up, and it relaxes before it can be compacted.
    let mut first_carried = None;
    for _ in 0..SEATING_BLOCKS {
        let h0 = platen_height(dem, platen);
        for _ in 0..SEATING_BLOCK {
            if carries(dem, platen, force) {
                let e = cell.voids_ratio(dem);
                let first = *first_carried.get_or_insert(e);
                if e <= target {
                    dem.walls_mut()[platen].velocity = Vector::zeros();
                    if first < target - SEATED_VOIDS_TOLERANCE {
                        return Err(unreachable_seat(
                            first,
                            format!(
                                "the frictionless packing first carried {stress:.3e} Pa at e = {first:.4}, already below the {target} asked for; compaction only makes it denser"
                            ),
                        ));
                    }
                    // Held there until the grains come to rest, so that the frictional
                    // seating that follows starts from a static packing.
                    return settle(dem);
                }
            }
            servo_step(dem, platen, force);
        }
        if seated(dem, platen, force, h0) {
            let jammed = cell.voids_ratio(dem);
            return Err(unreachable_seat(
                jammed,
                format!(
                    "the frictionless packing jammed at e = {jammed:.4} under {stress:.3e} Pa, above the {target} asked for"
                ),
            ));
        }
    }
    let creeping = cell.voids_ratio(dem);
    Err(unreachable_seat(
        creeping,
        format!(
            "the packing was still creeping at e = {creeping:.4} after {} steps, above the {target} asked for",
            SEATING_BLOCKS * SEATING_BLOCK
        ),
    ))
}

/// The error for a `sample.seated_voids_ratio` that compaction cannot reach: the
/// packing came to `voids_ratio` instead, as `reason` tells.
fn unreachable_seat(voids_ratio: f64, reason: String) -> SceneError {
    SceneError::Preparation {
        field: "sample.seated_voids_ratio",
        reason,
        voids_ratio,
    }
}

/// One step with the platen's speed set in proportion to how far its force (N) is from
/// `target` (N), capped at [`SEATING_SPEED`].
fn servo_step(dem: &mut DemSolver, platen: usize, target: f64) {
    let f = dem.walls()[platen].force.z;
    let v = SEATING_SPEED * ((target - f) / target).clamp(-1.0, 1.0);
    dem.walls_mut()[platen].velocity = Vector::new(0.0, 0.0, -v);
    dem.step();
}

/// Whether the platen carries `target` (N) within [`SEATING_TOLERANCE`].
fn carries(dem: &DemSolver, platen: usize, target: f64) -> bool {
    (dem.walls()[platen].force.z / target - 1.0).abs() < SEATING_TOLERANCE
}

/// Whether the platen carries `target` (N) and has not moved since it was at height
/// `h0` (m).
fn seated(dem: &DemSolver, platen: usize, target: f64, h0: f64) -> bool {
    carries(dem, platen, target) && (platen_height(dem, platen) - h0).abs() < 1e-9
}

/// Runs until the kinetic energy is negligible.
fn settle(dem: &mut DemSolver) -> Result<(), SceneError> {
    for _ in 0..200 {
        for _ in 0..500 {
            dem.step();
        }
        let p = dem.particles();
        let mean_speed2 = 2.0 * p.kinetic_energy() / p.total_mass();
        if mean_speed2 < 1e-8 {
            break;
        }
    }
    dem.check_finite().map_err(SceneError::Unstable)
}
