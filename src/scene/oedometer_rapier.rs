//! The oedometer through `rapier-hertz`: the sample is prepared by the project's solver
//! (radius expansion and seating are the same code, so both variants start from the
//! same packing), then handed to a rapier world as [`CrushableGrains`] inside the cell's
//! analytic walls and loaded with the same protocol, records and files as
//! [`run_oedometer`](super::run_oedometer). No checkpoint is written: rapier's own state
//! (broad and narrow phase) is not serialised here, so such a run cannot be resumed.

use super::error::SceneError;
#[cfg(feature = "plot")]
use super::oedometer::plots;
use super::oedometer::{
    past_size_ratio, print_halt, print_progress, sieves_for, stage_of, targets, write_rows,
    CellState, Held, OedometerSummary, COMPRESSION_COLUMNS, SEATING_FRACTION,
};
use super::platen::PlatenServo;
use super::preparation::{platen_height, prepare_oedometer};
use crate::analysis::{percent_passing, voids_ratio, CompressionAnalysis};
use crate::contacts::Partner;
use crate::io::Table;
use crate::rapier::convert::to_rapier;
use crate::rapier::{ContactMode, CrushableGrains, GrainsConfig};
use crate::scenario::OedometerSetup;
use crate::solver::DemConfig;
use rand::SeedableRng;
use rapier3d_f64::pipeline::PhysicsWorld;
use std::path::Path;
use std::time::Instant;

/// Index of the top platen among the cell's walls (cylinder, bottom, top).
const PLATEN: usize = 2;
/// Steps between checks of the step against the contacts' stability limit.
const STABILITY_INTERVAL: u64 = 100;

/// The grains, their world and the step count.
struct Cell {
    world: PhysicsWorld,
    grains: CrushableGrains,
    steps: u64,
}

/// Prepares the sample with `dem` and loads it through `rapier-hertz`, writing
/// `compression.csv`, `psd.csv`, `summary.json` and the plots into `dir` after every
/// level. `progress` prints a line per level.
pub fn run_oedometer_rapier(
    setup: &OedometerSetup,
    config: DemConfig,
    wall_friction: f64,
    seed: u64,
    dir: &Path,
    progress: bool,
) -> Result<OedometerSummary, SceneError> {
    let started = Instant::now();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let seating = SEATING_FRACTION * setup.loading.increment;
    let prepared = prepare_oedometer(setup, config, wall_friction, seating, &mut rng)?;
    let (dem, area) = (prepared.dem, prepared.area);
    let solid = dem.particles().solid_volume();
    let mass0 = dem.particles().total_mass();
    let e0 = voids_ratio(area, platen_height(&dem, prepared.platen), solid);
    let mut cell = Cell {
        world: PhysicsWorld::new(),
        grains: CrushableGrains::new(
            setup.materials.clone(),
            GrainsConfig {
                release_time: setup.release_time,
                ..GrainsConfig::from_dem(&config, ContactMode::Hertz)
            },
            // The same strength stream as the `dem` oedometer.
            Some((setup.strength, setup.breakage)),
            seed ^ 0x9e37_79b9_7f4a_7c15,
        ),
        steps: 0,
    };
    cell.world.gravity = to_rapier(&config.gravity);
    for wall in dem.walls() {
        cell.grains
            .add_wall(*wall)
            .map_err(|e| SceneError::Unstable(e.to_string()))?;
    }
    let p = dem.particles();
    for i in 0..p.len() {
        let sphere = crate::particles::Sphere {
            velocity: p.velocity[i],
            angular_velocity: p.angular_velocity[i],
            ..crate::particles::Sphere::at_rest(p.position[i], p.radius[i], p.material[i])
        };
        cell.grains.insert_grain(&mut cell.world, sphere);
    }
    let prep_time = started.elapsed().as_secs_f64();
    if progress {
        eprintln!(
            "prepared {} particles with dem in {prep_time:.1} s: e0 = {e0:.4}; loading through rapier-hertz",
            p.len()
        );
    }
    let sieves = sieves_for(setup);
    let mut compression = Table::create(&dir.join("compression.csv"), &COMPRESSION_COLUMNS)?;
    let mut psd = Table::create(
        &dir.join("psd.csv"),
        &["vertical_stress", "size", "percent_passing"],
    )?;
    let mut summary = OedometerSummary {
        initial_voids_ratio: e0,
        seating_stress: seating,
        compression: CompressionAnalysis::default(),
        stages: Vec::new(),
        mass_error: 0.0,
        initial_particles: p.len(),
        wall_time: [prep_time, 0.0],
        complete: false,
        halted: false,
    };
    let mut gradings: Vec<(f64, Vec<f64>)> = Vec::new();
    let loading = setup.loading;
    let all = targets(loading.increment, loading.max_stress, loading.unload);
    let mut servo = PlatenServo::new(loading.max_platen_speed, 0.2 * loading.increment);
    let clock = Instant::now();
    for (level, &target) in all.iter().enumerate() {
        let held = hold_level(
            &mut cell,
            &mut servo,
            area,
            target,
            setup,
            loading.stress_tolerance,
        )?;
        let wall = clock.elapsed().as_secs_f64();
        let g = &cell.grains;
        let state = CellState {
            particles: g.particles(),
            contacts: g.contact_source(),
            platen_force: g.walls()[PLATEN].force.z,
            platen_height: g.walls()[PLATEN].shape.origin().z,
            time: g.time(),
            steps: cell.steps,
            time_step: cell.world.integration_parameters.dt,
            breakages: g.layer().map_or(0, |l| l.events().len()),
            gravity: config.gravity,
        };
        let stage = stage_of(&state, (area, solid), target, held, wall);
        let q = g.particles();
        let diameters: Vec<f64> = q.radius.iter().map(|r| 2.0 * r).collect();
        let passing = percent_passing(&diameters, &q.mass, &sieves);
        write_rows(&mut compression, &mut psd, &stage, &sieves, &passing)?;
        #[cfg(any(feature = "vtk", feature = "plot"))]
        if let Some(layer) = g.layer() {
            if setup.output.wants_frame(level, all.len(), target) {
                let view = super::frames::FrameView {
                    particles: q,
                    #[cfg(feature = "vtk")]
                    contacts: g.contact_source(),
                    #[cfg(feature = "vtk")]
                    walls: g.walls(),
                    layer,
                    #[cfg(feature = "plot")]
                    cell: [(area / std::f64::consts::PI).sqrt(), state.platen_height],
                };
                super::frames::write_frames(&view, dir, target, &setup.output)?;
            }
        }
        gradings.push((stage.vertical_stress, passing));
        summary.stages.push(stage);
        if progress {
            print_progress(&summary.stages, all.len() - level - 1);
        }
        summary.mass_error = (q.total_mass() / mass0 - 1.0).abs();
        summary.wall_time[1] = wall;
        summary.complete = level + 1 == all.len();
        summary.halted = held.halted;
        summary.compression = summary.loading_analysis();
        crate::io::write_json(&dir.join("summary.json"), &summary)?;
        #[cfg(feature = "plot")]
        plots::write_all(dir, &summary, &sieves, &gradings)?;
        if held.halted {
            if progress {
                print_halt(summary.stages.last(), loading.halt_size_ratio);
            }
            break;
        }
    }
    Ok(summary)
}

/// The `dem` oedometer's level protocol on a rapier cell: servo to `target`, and at
/// every breakage pass the layer runs test whether nothing broke, the stress is within
/// tolerance and the platen is at rest.
fn hold_level(
    cell: &mut Cell,
    servo: &mut PlatenServo,
    area: f64,
    target: f64,
    setup: &OedometerSetup,
    tolerance: f64,
) -> Result<Held, SceneError> {
    let (mut passes, mut deepest, mut reductions) = (0, 0.0_f64, 0);
    loop {
        let g = &mut cell.grains;
        let stress = g.walls()[PLATEN].force.z / area;
        let speed = servo.next_speed(cell.world.integration_parameters.dt, stress, target);
        g.walls_mut()[PLATEN].velocity.z = -speed;
        let report = g.step(&mut cell.world, &(), &());
        cell.steps += 1;
        let radius = &g.particles().radius;
        for c in g.contacts() {
            if let Partner::Wall(k) = c.partner {
                // After a breakage the records still index the store before it.
                if let (true, Some(r)) = (k < g.walls().len(), radius.get(c.particle)) {
                    deepest = deepest.max(c.overlap / r);
                }
            }
        }
        if cell.steps % STABILITY_INTERVAL == 0 {
            let lowered = g
                .enforce_stability(&mut cell.world)
                .map_err(SceneError::Unstable)?;
            reductions += u64::from(lowered.is_some());
            g.particles()
                .check_finite(g.time())
                .map_err(SceneError::Unstable)?;
        }
        if !report.pass {
            continue;
        }
        let broke = report.broken.len();
        passes += 1;
        let stress = g.walls()[PLATEN].force.z / area;
        let at_rest = servo.speed.abs() < 0.01 * servo.max_speed;
        let settled = broke == 0 && at_rest && (stress / target - 1.0).abs() < tolerance;
        let halted = broke > 0 && past_size_ratio(g.particles(), setup.loading.halt_size_ratio);
        if settled || halted || passes >= setup.loading.max_passes {
            return Ok(Held {
                converged: settled,
                passes,
                deepest_wall_overlap: deepest,
                time_step_reductions: reductions,
                inertia_raises: 0,
                buried_in_walls: 0,
                halted,
            });
        }
    }
}
