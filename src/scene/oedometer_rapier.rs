//! The oedometer through `rapier-hertz`: the sample is prepared by the project's solver
//! (radius expansion and seating are the same code, so both variants start from the
//! same packing), then handed to a rapier world as [`CrushableGrains`] inside the cell's
//! analytic walls and loaded with the same protocol, records and files as
//! [`OedometerRun`](super::OedometerRun). Its checkpoint, [`RAPIER_CHECKPOINT_FILE`],
//! holds rapier's own snapshot of the world (bodies, colliders, broad and narrow phase,
//! islands) beside the grains and the records, after every level and when a stop is
//! asked for inside one, so that [`OedometerRapierRun::resume`] continues bit for bit.

use super::error::SceneError;
#[cfg(any(feature = "vtk", feature = "plot"))]
use super::frames::last_recorded_target;
use super::level::{stop_asked, LevelOutcome};
use super::oedometer::{
    extend_loading, past_size_ratio, sieves_for, stage_of, CellState, Held, LevelGrading,
    OedometerSummary, Records, SEATING_FRACTION,
};
use super::platen::PlatenServo;
use super::preparation::{platen_height, prepare_oedometer};
use super::programme::{load_levels, LevelRun};
use crate::analysis::{voids_ratio, CompressionAnalysis};
use crate::contacts::Partner;
use crate::io::Table;
use crate::math::Vector;
use crate::rapier::convert::to_rapier;
use crate::rapier::{ContactMode, CrushableGrains, GrainsConfig};
use crate::scenario::{LoadingSpec, OedometerSetup};
use crate::solver::DemConfig;
use rand::SeedableRng;
use rapier3d_f64::pipeline::PhysicsWorld;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

/// Index of the top platen among the cell's walls (cylinder, bottom, top).
const PLATEN: usize = 2;
/// Steps between checks of the step against the contacts' stability limit.
const STABILITY_INTERVAL: u64 = 100;

/// The checkpoint file of a `rapier-hertz` oedometer in its run directory (the `dem`
/// one is [`CHECKPOINT_FILE`](super::CHECKPOINT_FILE)).
pub const RAPIER_CHECKPOINT_FILE: &str = "checkpoint_rapier.cbor";
/// Format version of [`RAPIER_CHECKPOINT_FILE`].
const RAPIER_CHECKPOINT_VERSION: u32 = 1;

/// The grains, their world and the step count.
#[derive(Serialize, Deserialize)]
struct Cell {
    world: PhysicsWorld,
    grains: CrushableGrains,
    steps: u64,
}

/// What a level in progress has counted so far, kept in the run (and its checkpoint)
/// so that a level left part-way goes on with its count.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct RapierLevel {
    passes: u32,
    /// Deepest wall overlap δ/r at any step so far.
    deepest: f64,
    /// Steps the stability check lowered.
    reductions: u64,
}

/// An oedometer loaded through `rapier-hertz`, level by level, with a checkpoint after
/// each level: prepared by [`Self::prepare`] or read back by [`Self::resume`], loaded
/// by [`Self::run`].
#[derive(Serialize, Deserialize)]
pub struct OedometerRapierRun {
    version: u32,
    setup: OedometerSetup,
    seed: u64,
    /// Gravity on the grains (m/s²), which a static packing's contacts balance.
    gravity: Vector,
    cell: Cell,
    servo: PlatenServo,
    /// Cross-section of the cell (m²).
    area: f64,
    /// Solid volume of the sample (m³), which breakage conserves.
    solid: f64,
    /// Initial total mass (kg).
    mass0: f64,
    /// Sieve sizes of the gradings (m).
    sieves: Vec<f64>,
    summary: OedometerSummary,
    /// Percent passing at each recorded level, with its vertical stress (Pa).
    gradings: Vec<LevelGrading>,
    /// The level being loaded, if one was left part-way.
    level: Option<RapierLevel>,
    /// The flag that asks [`Self::run`] to stop (see [`Self::stop_on`]); not part of
    /// the checkpoint.
    #[serde(skip)]
    stop: Option<Arc<AtomicBool>>,
}

impl OedometerRapierRun {
    /// Prepares the sample with `dem` (radius expansion and seating, as
    /// [`OedometerRun::prepare`](super::OedometerRun::prepare) does, to the same packing)
    /// and hands it to a rapier world; no level is loaded yet.
    pub fn prepare(
        setup: &OedometerSetup,
        config: DemConfig,
        wall_friction: f64,
        seed: u64,
        progress: bool,
    ) -> Result<Self, SceneError> {
        let started = Instant::now();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let seating = SEATING_FRACTION * setup.loading.increment;
        let prepared = prepare_oedometer(setup, config, wall_friction, seating, &mut rng)?;
        let (dem, area) = (prepared.dem, prepared.area);
        let solid = dem.particles().solid_volume();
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
        let loading = setup.loading;
        Ok(Self {
            version: RAPIER_CHECKPOINT_VERSION,
            setup: setup.clone(),
            seed,
            gravity: config.gravity,
            servo: PlatenServo::new(loading.max_platen_speed, 0.2 * loading.increment),
            area,
            solid,
            mass0: p.total_mass(),
            sieves: sieves_for(setup),
            summary: OedometerSummary {
                initial_voids_ratio: e0,
                seating_stress: seating,
                compression: CompressionAnalysis::default(),
                stages: Vec::new(),
                mass_error: 0.0,
                initial_particles: p.len(),
                wall_time: [prep_time, 0.0],
                complete: false,
                halted: false,
            },
            gradings: Vec::new(),
            level: None,
            stop: None,
            cell,
        })
    }

    /// Reads the checkpoint of an interrupted run from `dir`
    /// ([`RAPIER_CHECKPOINT_FILE`]).
    pub fn resume(dir: &Path) -> Result<Self, SceneError> {
        let path = dir.join(RAPIER_CHECKPOINT_FILE);
        let run: Self = crate::io::read_cbor(&path)?;
        if run.version != RAPIER_CHECKPOINT_VERSION {
            return Err(SceneError::Checkpoint {
                path: path.display().to_string(),
                reason: format!(
                    "format version {} is not the supported {RAPIER_CHECKPOINT_VERSION}",
                    run.version
                ),
            });
        }
        Ok(run)
    }

    /// Writes the run's checkpoint into `dir` now; [`Self::resume`] continues from it.
    pub fn save(&self, dir: &Path) -> Result<(), SceneError> {
        crate::io::write_cbor(&dir.join(RAPIER_CHECKPOINT_FILE), self)
    }

    /// Makes [`Self::run`] watch `flag`: once it is set, the run leaves the level it is
    /// loading at the end of the current step, writes its checkpoint with that level in
    /// progress and returns [`SceneError::Interrupted`]; [`Self::resume`] then continues
    /// bit for bit.
    pub fn stop_on(&mut self, flag: Arc<AtomicBool>) {
        self.stop = Some(flag);
    }

    /// Raises the run's `loading.max_stress` to `max_stress` (Pa), as
    /// [`OedometerRun::extend_to`](super::OedometerRun::extend_to) does.
    pub fn extend_to(&mut self, max_stress: f64) -> Result<(), SceneError> {
        extend_loading(&mut self.setup.loading, &mut self.summary, max_stress)
    }

    /// The breakage passes of the level in progress, if one was left part-way.
    pub fn passes_in_progress(&self) -> Option<u32> {
        self.level.map(|l| l.passes)
    }

    /// The records so far.
    pub fn summary(&self) -> &OedometerSummary {
        &self.summary
    }

    /// The grains, in their state after the last step.
    pub fn grains(&self) -> &CrushableGrains {
        &self.cell.grains
    }

    /// Loads up to `max_levels` further levels (all remaining ones if `None`), writing
    /// `compression.csv`, `psd.csv`, `summary.json`, the plots and frames and the
    /// checkpoint into `dir` after each; the tables are rewritten from the recorded
    /// levels first. `progress` prints a line per level. Returns the summary, or
    /// [`SceneError::Interrupted`] once the flag given to [`Self::stop_on`] is set.
    pub fn run(
        &mut self,
        dir: &Path,
        max_levels: Option<usize>,
        progress: bool,
    ) -> Result<&OedometerSummary, SceneError> {
        load_levels(self, dir, max_levels, progress)?;
        Ok(&self.summary)
    }

    /// Writes the pictures of the last recorded level into `dir` again, from the state
    /// the checkpoint holds, as [`OedometerRun::write_frames`](super::OedometerRun::write_frames)
    /// does: refused inside a level ([`SceneError::NotAtLevel`]) or before the first
    /// ([`SceneError::NoLevelRecorded`]). Returns the level's target stress (Pa).
    #[cfg(any(feature = "vtk", feature = "plot"))]
    pub fn write_frames(&self, dir: &Path) -> Result<f64, SceneError> {
        let target = last_recorded_target(&self.summary, self.passes_in_progress())?;
        self.write_frames_at(dir, target)?;
        Ok(target)
    }

    /// The pictures of the state the run holds, named by the level `target` (Pa); none
    /// for grains without a crushing layer, whose generations and strengths are not
    /// kept.
    #[cfg(any(feature = "vtk", feature = "plot"))]
    fn write_frames_at(&self, dir: &Path, target: f64) -> Result<(), SceneError> {
        let g = &self.cell.grains;
        let Some(layer) = g.layer() else {
            return Ok(());
        };
        let view = super::frames::FrameView {
            particles: g.particles(),
            #[cfg(feature = "vtk")]
            contacts: g.contact_source(),
            #[cfg(feature = "vtk")]
            walls: g.walls(),
            layer,
            #[cfg(feature = "plot")]
            cell: [
                (self.area / std::f64::consts::PI).sqrt(),
                g.walls()[PLATEN].shape.origin().z,
            ],
        };
        super::frames::write_frames(&view, dir, target, &self.setup.output)
    }

    /// The `dem` oedometer's level protocol on the rapier cell: servo to `target`, and
    /// at every breakage pass the layer runs test whether nothing broke, the stress is
    /// within tolerance and the platen is at rest. Returns how the level was held, or
    /// [`LevelOutcome::Paused`] if a stop was asked for first, the level left in
    /// progress.
    fn hold_level(&mut self, target: f64) -> Result<LevelOutcome, SceneError> {
        let loading = self.setup.loading;
        let (cell, servo, area) = (&mut self.cell, &mut self.servo, self.area);
        let level = self.level.get_or_insert_with(RapierLevel::default);
        loop {
            if stop_asked(self.stop.as_deref()) {
                return Ok(LevelOutcome::Paused);
            }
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
                        level.deepest = level.deepest.max(c.overlap / r);
                    }
                }
            }
            if cell.steps % STABILITY_INTERVAL == 0 {
                let lowered = g
                    .enforce_stability(&mut cell.world)
                    .map_err(SceneError::Unstable)?;
                level.reductions += u64::from(lowered.is_some());
                g.particles()
                    .check_finite(g.time())
                    .map_err(SceneError::Unstable)?;
            }
            if !report.pass {
                continue;
            }
            let broke = report.broken.len();
            level.passes += 1;
            let stress = g.walls()[PLATEN].force.z / area;
            let at_rest = servo.speed.abs() < 0.01 * servo.max_speed;
            let settled =
                broke == 0 && at_rest && (stress / target - 1.0).abs() < loading.stress_tolerance;
            let halted = broke > 0 && past_size_ratio(g.particles(), loading.halt_size_ratio);
            if settled || halted || level.passes >= loading.max_passes {
                let held = Held {
                    converged: settled,
                    passes: level.passes,
                    deepest_wall_overlap: level.deepest,
                    time_step_reductions: level.reductions,
                    inertia_raises: 0,
                    buried_in_walls: 0,
                    halted,
                };
                self.level = None;
                return Ok(LevelOutcome::Ended(held));
            }
        }
    }
}

impl LevelRun for OedometerRapierRun {
    fn loading(&self) -> LoadingSpec {
        self.setup.loading
    }

    fn records(&self) -> (&OedometerSummary, &[LevelGrading], &[f64]) {
        (&self.summary, &self.gradings, &self.sieves)
    }

    fn set_wall_time(&mut self, seconds: f64) {
        self.summary.wall_time[1] = seconds;
    }

    /// The level's loop pauses only when a stop is asked for: a `rapier-hertz` run
    /// writes its checkpoint inside a level then and never on a schedule.
    fn hold_target(&mut self, target: f64, _progress: bool) -> Result<LevelOutcome, SceneError> {
        self.hold_level(target)
    }

    fn record(
        &mut self,
        dir: &Path,
        tables: (&mut Table, &mut Table),
        (level, all): (usize, &[f64]),
        held: Held,
        wall: f64,
    ) -> Result<(), SceneError> {
        let (target, levels) = (all[level], all.len());
        let g = &self.cell.grains;
        let state = CellState {
            particles: g.particles(),
            contacts: g.contact_source(),
            platen_force: g.walls()[PLATEN].force.z,
            platen_height: g.walls()[PLATEN].shape.origin().z,
            time: g.time(),
            steps: self.cell.steps,
            time_step: self.cell.world.integration_parameters.dt,
            breakages: g.layer().map_or(0, |l| l.events().len()),
            gravity: self.gravity,
        };
        let stage = stage_of(&state, (self.area, self.solid), target, held, wall);
        let mut records = Records {
            summary: &mut self.summary,
            gradings: &mut self.gradings,
            sieves: &self.sieves,
            mass0: self.mass0,
        };
        let ending = (level + 1 == levels, held.halted);
        records.push(dir, tables, stage, g.particles(), ending)?;
        #[cfg(any(feature = "vtk", feature = "plot"))]
        if self.setup.output.wants_frame(level, levels, target) {
            self.write_frames_at(dir, target)?;
        }
        Ok(())
    }

    fn save(&self, dir: &Path) -> Result<(), SceneError> {
        OedometerRapierRun::save(self, dir)
    }

    fn stop_requested(&self) -> bool {
        stop_asked(self.stop.as_deref())
    }

    fn interrupted(&self, dir: &Path) -> SceneError {
        SceneError::Interrupted {
            checkpoint: dir.join(RAPIER_CHECKPOINT_FILE).display().to_string(),
            levels: self.summary.stages.len(),
            passes: self.passes_in_progress().unwrap_or(0),
        }
    }
}

/// Prepares the sample with `dem` and loads it through `rapier-hertz` to its last level
/// ([`OedometerRapierRun`]), writing `compression.csv`, `psd.csv`, `summary.json`, the
/// plots, frames and the checkpoint into `dir` after every level. `progress` prints a
/// line per level.
pub fn run_oedometer_rapier(
    setup: &OedometerSetup,
    config: DemConfig,
    wall_friction: f64,
    seed: u64,
    dir: &Path,
    progress: bool,
) -> Result<OedometerSummary, SceneError> {
    let mut run = OedometerRapierRun::prepare(setup, config, wall_friction, seed, progress)?;
    run.run(dir, None, progress).cloned()
}
