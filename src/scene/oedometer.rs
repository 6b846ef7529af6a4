//! The oedometer scene: a prepared sample loaded by the stress-controlled platen in
//! increments; at each level the sample is cycled until no particle breaks and the
//! stress is held, then (σ, e), the grading and the contact statistics are recorded.

use super::error::SceneError;
#[cfg(any(feature = "vtk", feature = "plot"))]
use super::frames::last_recorded_target;
use super::level::{
    hold_level, stop_asked, LevelCell, LevelControl, LevelOutcome, LevelProgress, PASSES_PER_REPORT,
};
use super::platen::PlatenServo;
use super::preparation::{platen_height, prepare_oedometer};
use super::programme::{load_levels, LevelRun};
use crate::analysis::{
    analyse_compression, contact_statistics, fractal_dimension, percent_passing, standard_sieves,
    voids_ratio, CompressionAnalysis, FractalFit, RankContacts,
};
use crate::breakage::CrushingLayer;
use crate::contacts::ContactSource;
use crate::equilibrium::unbalanced_force_ratio;
use crate::io::Table;
use crate::particles::ParticleStore;
use crate::scenario::{LoadingSpec, OedometerSetup};
use crate::solver::{DemConfig, DemSolver};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

/// Seating stress of the platen after preparation, as a fraction of the first increment.
pub(super) const SEATING_FRACTION: f64 = 0.01;

/// One recorded stress level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    /// Target vertical stress (Pa).
    pub target_stress: f64,
    /// Measured vertical stress on the platen (Pa).
    pub vertical_stress: f64,
    /// Voids ratio from the platen height and the solid volume.
    pub voids_ratio: f64,
    /// Particle count.
    pub particles: usize,
    /// Breakages so far.
    pub breakages: usize,
    /// Simulated time (s).
    pub time: f64,
    /// Steps so far.
    pub steps: u64,
    /// Time step (s).
    pub time_step: f64,
    /// Whether the level settled (stress held, no breakage in the last pass).
    pub converged: bool,
    /// Breakage passes the level took (each `breakage.interval` of simulated time, or
    /// less with `breakage.early_pass`); 0 in the summaries of the first builds, which
    /// did not record it.
    #[serde(default)]
    pub passes: u32,
    /// The deepest particle–wall overlap δ/r seen at any step of the level: a check that
    /// fragments released against a platen stay well short of its surface.
    pub deepest_wall_overlap: f64,
    /// Times during the level the step was lowered below the rule's value to stay under
    /// the contacts' stability limit (fragments' large overlaps are stiff); 0 in the
    /// summaries of the first builds, which did not record it.
    #[serde(default)]
    pub time_step_reductions: u64,
    /// Times during the level a particle's inertia was raised instead, because with
    /// density scaling its contacts alone were past the limit (`dem` only). Raises, not
    /// particles: a fine that stays that stiff is raised again after each breakage pass
    /// (see [`DemSolver::inertia_raises`]).
    #[serde(default)]
    pub inertia_raises: u64,
    /// The most particles found buried in a wall at one check of the level (every 2,000
    /// steps): fines wholly beyond a wall's surface, held there inside a larger
    /// neighbour's wall contact or driven in faster than their contact could turn them,
    /// and in both cases pushed back out by it (see [`DemSolver::buried_in_walls`];
    /// `dem` only, 0 for rapier).
    #[serde(default)]
    pub buried_in_walls: usize,
    /// The ratio d_max/d_min of the largest to the smallest particle at the end of the
    /// level, which the paper watched to halt its run (past 1000); 0 in the summaries
    /// of builds before it was recorded.
    #[serde(default)]
    pub size_ratio: f64,
    /// Wall-clock time since the start of loading (s).
    pub wall_time: f64,
    /// The unbalanced-force ratio when the level was recorded
    /// ([`crate::equilibrium::unbalanced_force_ratio`]): how static the packing was.
    /// `None` in the summaries of builds before it was recorded.
    #[serde(default)]
    pub unbalanced_force_ratio: Option<f64>,
    /// Fractal dimension of the grading (eq. 9), once it can be fitted.
    pub fractal: Option<FractalFit>,
    /// Fraction of particle contacts between same-sized particles (Fig. 21).
    pub same_size_fraction: f64,
    /// The part of those contacts between fragments of one parent
    /// ([`ContactStatistics::sibling_fraction`](crate::analysis::ContactStatistics::sibling_fraction)),
    /// as a fraction of all particle contacts; `None` in the summaries of builds before
    /// it was recorded.
    #[serde(default)]
    pub sibling_fraction: Option<f64>,
    /// Contacts per size rank.
    pub ranks: Vec<RankContacts>,
}

impl Stage {
    /// The number of particles of each size rank or larger, against the rank's diameter
    /// (m), largest first: N(L ≥ d) of the paper's Figs 18–20 at this level.
    pub fn number_at_least(&self) -> Vec<(f64, usize)> {
        self.ranks
            .iter()
            .scan(0, |cumulative, r| {
                *cumulative += r.particles;
                Some((r.diameter, *cumulative))
            })
            .collect()
    }

    /// [`Self::number_at_least`] in percent of all the particles (Fig. 19's ordinate).
    pub fn percent_at_least(&self) -> Vec<(f64, f64)> {
        let counts = self.number_at_least();
        let total = counts.last().map_or(1, |&(_, n)| n.max(1)) as f64;
        counts
            .into_iter()
            .map(|(d, n)| (d, 100.0 * n as f64 / total))
            .collect()
    }
}

/// Everything an oedometer run produces (`summary.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OedometerSummary {
    /// Voids ratio after preparation, at the seating stress.
    pub initial_voids_ratio: f64,
    /// Seating stress (Pa).
    pub seating_stress: f64,
    /// Yield stress, compression index and log–log slope over the post-yield range.
    pub compression: CompressionAnalysis,
    /// The recorded levels (loading, then unloading).
    pub stages: Vec<Stage>,
    /// |m_end / m_start − 1|.
    pub mass_error: f64,
    /// Initial particle count.
    pub initial_particles: usize,
    /// Wall-clock time of preparation and of loading (s).
    pub wall_time: [f64; 2],
    /// Whether the run reached its last level.
    pub complete: bool,
    /// Whether the run stopped at its last recorded level because d_max/d_min passed
    /// `loading.halt_size_ratio` (that stage's `size_ratio` says by how much).
    #[serde(default)]
    pub halted: bool,
}

/// The grading of one recorded level: its vertical stress (Pa) and the percent by mass
/// passing each sieve of the run.
pub(super) type LevelGrading = (f64, Vec<f64>);

/// The stress targets: increments up to `max`, then back down if `unload`.
pub(super) fn targets(increment: f64, max: f64, unload: bool) -> Vec<f64> {
    let n = (max / increment + 1e-9).floor() as usize;
    let mut t: Vec<f64> = (1..=n).map(|k| k as f64 * increment).collect();
    if unload {
        t.extend((1..n).rev().map(|k| k as f64 * increment));
    }
    t
}

/// The sieve sizes of a sample's gradings (m): the standard series below its largest
/// grain.
pub(super) fn sieves_for(setup: &OedometerSetup) -> Vec<f64> {
    let d_max = setup
        .sample
        .diameter
        .or(setup.sample.grading.map(|g| g.d_max))
        .unwrap_or(2e-3);
    standard_sieves(d_max)
}

/// The checkpoint file in a run directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.cbor";
/// Format version of [`CHECKPOINT_FILE`] as written. Version 4 may hold a level in
/// progress; version 3, read as well, was always written between levels.
const CHECKPOINT_VERSION: u32 = 4;
/// The oldest format version [`OedometerRun::resume`] reads; older ones are refused.
const OLDEST_READABLE_VERSION: u32 = 3;

pub(super) const COMPRESSION_COLUMNS: [&str; 17] = [
    "vertical_stress",
    "voids_ratio",
    "particles",
    "target_stress",
    "breakages",
    "time",
    "steps",
    "time_step",
    "converged",
    "breakage_passes",
    "fractal_dimension",
    "same_size_fraction",
    "deepest_wall_overlap",
    "wall_time",
    "size_ratio",
    "unbalanced_force_ratio",
    "sibling_fraction",
];

/// An oedometer run: the complete state of the solver, the crushing layer (with its
/// random stream) and the servo, the count of a level in progress, and everything
/// recorded so far. It is written to [`CHECKPOINT_FILE`] after every level and every
/// ten breakage passes inside a level, in CBOR (binary, exact for every f64 including
/// infinities), so that [`OedometerRun::resume`] continues an interrupted run bit for
/// bit as if it had never stopped, even inside a long burst of breakage.
#[derive(Serialize, Deserialize)]
pub struct OedometerRun {
    version: u32,
    setup: OedometerSetup,
    seed: u64,
    dem: DemSolver,
    layer: CrushingLayer,
    servo: PlatenServo,
    platen: usize,
    /// Cross-section of the cell (m²).
    area: f64,
    /// Solid volume of the sample (m³).
    solid: f64,
    /// Initial total mass (kg).
    mass0: f64,
    /// Sieve sizes of the gradings (m).
    sieves: Vec<f64>,
    summary: OedometerSummary,
    /// Percent passing at each recorded level, with its vertical stress (Pa).
    gradings: Vec<LevelGrading>,
    /// The level being loaded, if one was left part-way (absent in version 3).
    #[serde(default)]
    level: Option<LevelProgress>,
    /// The flag that asks [`Self::run`] to stop (see [`Self::stop_on`]); not part of
    /// the checkpoint.
    #[serde(skip)]
    stop: Option<Arc<AtomicBool>>,
}

impl OedometerRun {
    /// Prepares the sample (radius expansion and seating, see [`prepare_oedometer`])
    /// and sets up the crushing layer; no level is loaded yet.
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
        let config = config
            .with_fragment_release_time(setup.release_time)
            .with_energy_capped_release(setup.energy_cap);
        let prepared = prepare_oedometer(setup, config, wall_friction, seating, &mut rng)?;
        let (dem, platen, area) = (prepared.dem, prepared.platen, prepared.area);
        let prep_time = started.elapsed().as_secs_f64();
        let solid = dem.particles().solid_volume();
        let initial_particles = dem.particles().len();
        let e0 = voids_ratio(area, platen_height(&dem, platen), solid);
        if progress {
            eprintln!(
                "prepared {initial_particles} particles in {prep_time:.1} s: e0 = {e0:.4} at {:.3} MPa",
                seating / 1e6
            );
        }
        let mut layer =
            CrushingLayer::new(setup.strength, setup.breakage, seed ^ 0x9e37_79b9_7f4a_7c15);
        layer.register(dem.particles());
        layer.restart_clock(dem.time());
        Ok(Self {
            version: CHECKPOINT_VERSION,
            setup: setup.clone(),
            seed,
            mass0: dem.particles().total_mass(),
            servo: PlatenServo::new(
                setup.loading.max_platen_speed,
                0.2 * setup.loading.increment,
            ),
            dem,
            layer,
            platen,
            area,
            solid,
            sieves: sieves_for(setup),
            summary: OedometerSummary {
                initial_voids_ratio: e0,
                seating_stress: seating,
                compression: CompressionAnalysis::default(),
                stages: Vec::new(),
                mass_error: 0.0,
                initial_particles,
                wall_time: [prep_time, 0.0],
                complete: false,
                halted: false,
            },
            gradings: Vec::new(),
            level: None,
            stop: None,
        })
    }

    /// Reads the checkpoint of an interrupted run from `dir`.
    pub fn resume(dir: &Path) -> Result<Self, SceneError> {
        let path = dir.join(CHECKPOINT_FILE);
        let run: Self = crate::io::read_cbor(&path)?;
        if !(OLDEST_READABLE_VERSION..=CHECKPOINT_VERSION).contains(&run.version) {
            return Err(SceneError::Checkpoint {
                path: path.display().to_string(),
                reason: format!(
                    "format version {} is not one of the supported {OLDEST_READABLE_VERSION}–{CHECKPOINT_VERSION}",
                    run.version
                ),
            });
        }
        Ok(Self {
            version: CHECKPOINT_VERSION,
            ..run
        })
    }

    /// Writes the run's checkpoint into `dir` now, with the level in progress if one
    /// was left part-way (by [`Self::advance`]); [`Self::resume`] continues from it.
    pub fn save(&self, dir: &Path) -> Result<(), SceneError> {
        crate::io::write_cbor(&dir.join(CHECKPOINT_FILE), self)
    }

    /// Makes [`Self::run`] watch `flag`: once it is set, by a signal handler or another
    /// thread, the run leaves the level it is loading at the end of the current step,
    /// writes its checkpoint with that level in progress (so that nothing computed is
    /// lost) and returns [`SceneError::Interrupted`]. [`Self::resume`] then continues
    /// bit for bit as if the run had never stopped.
    pub fn stop_on(&mut self, flag: Arc<AtomicBool>) {
        self.stop = Some(flag);
    }

    /// The breakage passes of the level in progress, if one was left part-way.
    pub fn passes_in_progress(&self) -> Option<u32> {
        self.level.as_ref().map(|l| l.passes)
    }

    /// Raises the run's maximum stress to `max_stress` (Pa), so that resuming a run
    /// that has reached its end loads it further: the levels above the old maximum
    /// follow, in the scenario's increments, as if the run had been set up with the
    /// new maximum; the run's own maximum again changes nothing. A run that unloads
    /// cannot be extended (its recorded levels already go back down), nor can the
    /// maximum be lowered.
    pub fn extend_to(&mut self, max_stress: f64) -> Result<(), SceneError> {
        extend_loading(&mut self.setup.loading, &mut self.summary, max_stress)
    }

    /// Replaces the solver settings (time step, damping, density scaling, friction)
    /// for the levels still to load, keeping the packing and everything recorded, so
    /// that one prepared packing can be loaded under several protocols. The scenario's
    /// fragment-release settings are kept.
    pub fn set_config(&mut self, config: DemConfig) {
        self.dem.set_config(
            config
                .with_fragment_release_time(self.setup.release_time)
                .with_energy_capped_release(self.setup.energy_cap),
        );
    }

    /// The scenario being run.
    pub fn setup(&self) -> &OedometerSetup {
        &self.setup
    }

    /// The seed of the run.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// What has been recorded so far.
    pub fn summary(&self) -> &OedometerSummary {
        &self.summary
    }

    /// The solver, in its state after the last recorded level.
    pub fn solver(&self) -> &DemSolver {
        &self.dem
    }

    /// The crushing layer: strengths, generations and the breakage log so far.
    pub fn layer(&self) -> &CrushingLayer {
        &self.layer
    }

    /// Writes the pictures of the last recorded level into `dir` again, from the state
    /// the run holds: the ParaView frames and the section and side view, as the
    /// features allow (the contact network as `output.vtk_contacts` says). For a run
    /// whose checkpoint is all that is left of a level, or to draw its pictures with
    /// this build. Returns the level's target stress (Pa). A run stopped inside a level
    /// holds no recorded level's state and is refused ([`SceneError::NotAtLevel`]), as
    /// is a prepared run that has loaded nothing yet ([`SceneError::NoLevelRecorded`]).
    #[cfg(any(feature = "vtk", feature = "plot"))]
    pub fn write_frames(&self, dir: &Path) -> Result<f64, SceneError> {
        let target = last_recorded_target(&self.summary, self.passes_in_progress())?;
        self.write_frames_at(dir, target)?;
        Ok(target)
    }

    /// The pictures of the state the run holds, named by the level `target` (Pa).
    #[cfg(any(feature = "vtk", feature = "plot"))]
    fn write_frames_at(&self, dir: &Path, target: f64) -> Result<(), SceneError> {
        let view = super::frames::FrameView {
            particles: self.dem.particles(),
            #[cfg(feature = "vtk")]
            contacts: &self.dem,
            #[cfg(feature = "vtk")]
            walls: self.dem.walls(),
            layer: &self.layer,
            #[cfg(feature = "plot")]
            cell: [
                (self.area / std::f64::consts::PI).sqrt(),
                platen_height(&self.dem, self.platen),
            ],
        };
        super::frames::write_frames(&view, dir, target, &self.setup.output)
    }

    /// Loads up to `max_levels` further levels (all remaining ones if `None`), writing
    /// the run directory's files and the checkpoint after each. `compression.csv` and
    /// `psd.csv` are rewritten from the recorded levels first, so that rows of a level
    /// that was interrupted before its checkpoint never survive. A run that has halted
    /// on `loading.halt_size_ratio` loads nothing more. Returns the summary, or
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

    /// Loads the next level for at most `steps` steps (fewer if it settles), recording
    /// nothing and writing no file: the run is left part-way through the level, which a
    /// later call, [`Self::run`] or [`Self::save`] and [`Self::resume`] take up where it
    /// stopped. For measuring how fast a run goes at the stage its checkpoint holds
    /// (`crush bench --checkpoint`). Returns the number of steps taken and of breakage
    /// passes. A level that ends here is not recorded, so a further call holds the same
    /// target again.
    pub fn advance(&mut self, steps: u64) -> Result<(u64, u32), SceneError> {
        let loading = self.setup.loading;
        let all = targets(loading.increment, loading.max_stress, loading.unload);
        let Some(&target) = all.get(self.summary.stages.len()) else {
            return Ok((0, 0));
        };
        let (first_step, first_pass) = (self.dem.steps(), self.passes_in_progress().unwrap_or(0));
        let passes = match self.hold(target, steps, None, false)? {
            LevelOutcome::Ended(held) => held.passes,
            LevelOutcome::Paused => self.passes_in_progress().unwrap_or(0),
        };
        Ok((self.dem.steps() - first_step, passes - first_pass))
    }

    /// Holds the level `target` (Pa) under the scenario's loading settings, for at most
    /// `budget` steps, pausing every `pause` passes, and continuing the level in
    /// progress if there is one. A level that ends leaves none in progress.
    fn hold(
        &mut self,
        target: f64,
        budget: u64,
        pause: Option<u32>,
        progress: bool,
    ) -> Result<LevelOutcome, SceneError> {
        let loading = self.setup.loading;
        let mut level = self
            .level
            .take()
            .unwrap_or_else(|| LevelProgress::start(&self.dem));
        let outcome = hold_level(
            LevelCell {
                dem: &mut self.dem,
                layer: &mut self.layer,
                servo: &mut self.servo,
                platen: self.platen,
                area: self.area,
            },
            target,
            LevelControl {
                tolerance: loading.stress_tolerance,
                max_passes: loading.max_passes,
                halt_size_ratio: loading.halt_size_ratio,
                budget,
                pause_every: pause,
                progress,
                stop: self.stop.as_deref(),
            },
            &mut level,
        )?;
        if matches!(outcome, LevelOutcome::Paused) {
            self.level = Some(level);
        }
        Ok(outcome)
    }
}

impl LevelRun for OedometerRun {
    fn loading(&self) -> LoadingSpec {
        self.setup.loading
    }

    fn records(&self) -> (&OedometerSummary, &[LevelGrading], &[f64]) {
        (&self.summary, &self.gradings, &self.sieves)
    }

    fn set_wall_time(&mut self, seconds: f64) {
        self.summary.wall_time[1] = seconds;
    }

    fn hold_target(&mut self, target: f64, progress: bool) -> Result<LevelOutcome, SceneError> {
        self.hold(target, u64::MAX, Some(PASSES_PER_REPORT), progress)
    }

    fn record(
        &mut self,
        dir: &Path,
        tables: (&mut Table, &mut Table),
        (level, all): (usize, &[f64]),
        held: Held,
        wall: f64,
    ) -> Result<(), SceneError> {
        let target = all[level];
        let dem = &self.dem;
        let cell = CellState {
            particles: dem.particles(),
            contacts: dem,
            platen_force: dem.walls()[self.platen].force.z,
            platen_height: platen_height(dem, self.platen),
            time: dem.time(),
            steps: dem.steps(),
            time_step: dem.dt(),
            breakages: self.layer.events().len(),
            gravity: dem.config().gravity,
        };
        let stage = stage_of(&cell, (self.area, self.solid), target, held, wall);
        let mut records = Records {
            summary: &mut self.summary,
            gradings: &mut self.gradings,
            sieves: &self.sieves,
            mass0: self.mass0,
        };
        let ending = (level + 1 == all.len(), held.halted);
        records.push(dir, tables, stage, self.dem.particles(), ending)?;
        #[cfg(any(feature = "vtk", feature = "plot"))]
        if self.setup.output.wants_frame(level, all.len(), target) {
            self.write_frames_at(dir, target)?;
        }
        Ok(())
    }

    fn save(&self, dir: &Path) -> Result<(), SceneError> {
        OedometerRun::save(self, dir)
    }

    fn stop_requested(&self) -> bool {
        stop_asked(self.stop.as_deref())
    }

    fn interrupted(&self, dir: &Path) -> SceneError {
        SceneError::Interrupted {
            checkpoint: dir.join(CHECKPOINT_FILE).display().to_string(),
            levels: self.summary.stages.len(),
            passes: self.passes_in_progress().unwrap_or(0),
        }
    }
}

/// What a run has recorded, borrowed to record one more level: the same for both
/// oedometer variants.
pub(super) struct Records<'a> {
    pub(super) summary: &'a mut OedometerSummary,
    /// Percent passing at each recorded level, with its vertical stress (Pa).
    pub(super) gradings: &'a mut Vec<LevelGrading>,
    /// Sieve sizes of the gradings (m).
    pub(super) sieves: &'a [f64],
    /// The sample's initial mass (kg), against which the mass error is measured.
    pub(super) mass0: f64,
}

impl Records<'_> {
    /// Records `stage`, the level just held, of the particles `p`: its rows in the two
    /// tables, its grading, and the summary (with its mass error, wall time, analysis
    /// and `ending`: whether the run is complete and whether it halted) and the plots
    /// rewritten.
    pub(super) fn push(
        &mut self,
        dir: &Path,
        (compression, psd): (&mut Table, &mut Table),
        stage: Stage,
        p: &ParticleStore,
        (complete, halted): (bool, bool),
    ) -> Result<(), SceneError> {
        let diameters: Vec<f64> = p.radius.iter().map(|r| 2.0 * r).collect();
        let passing = percent_passing(&diameters, &p.mass, self.sieves);
        write_rows(compression, psd, &stage, self.sieves, &passing)?;
        let summary = &mut *self.summary;
        summary.wall_time[1] = stage.wall_time;
        self.gradings.push((stage.vertical_stress, passing));
        summary.stages.push(stage);
        summary.mass_error = (p.total_mass() / self.mass0 - 1.0).abs();
        summary.complete = complete;
        summary.halted = halted;
        summary.compression = summary.loading_analysis();
        crate::io::write_json(&dir.join("summary.json"), summary)?;
        #[cfg(feature = "plot")]
        plots::write_all(dir, summary, self.sieves, self.gradings)?;
        Ok(())
    }
}

/// The target stresses of `loading` (Pa), and the range of them, from the first not
/// yet in `summary`, that a call loading at most `max_levels` more (all if `None`)
/// goes through: none for a run that has halted.
pub(super) fn levels_to_load(
    loading: &LoadingSpec,
    summary: &OedometerSummary,
    max_levels: Option<usize>,
) -> (Vec<f64>, usize, usize) {
    let all = targets(loading.increment, loading.max_stress, loading.unload);
    let first = summary.stages.len();
    let last = if summary.halted {
        first
    } else {
        max_levels.map_or(all.len(), |n| (first + n).min(all.len()))
    };
    (all, first, last)
}

/// Raises `loading.max_stress` to `max_stress` (Pa) for a run recorded in `summary`,
/// which is then complete only if it has loaded every level of the new programme.
/// Refused for a non-finite or lower maximum, and for a run that unloads.
pub(super) fn extend_loading(
    loading: &mut LoadingSpec,
    summary: &mut OedometerSummary,
    max_stress: f64,
) -> Result<(), SceneError> {
    let refuse = |reason: String| SceneError::Extend {
        max_stress_pa: max_stress,
        reason,
    };
    if !max_stress.is_finite() {
        return Err(refuse("it must be a finite stress".into()));
    }
    if loading.unload {
        return Err(refuse(
            "the run unloads after its maximum, so its levels cannot be continued upwards".into(),
        ));
    }
    if max_stress < loading.max_stress {
        return Err(refuse(format!(
            "it must not be below the run's max_stress of {} Pa",
            loading.max_stress
        )));
    }
    loading.max_stress = max_stress;
    let all = targets(loading.increment, loading.max_stress, loading.unload);
    summary.complete = summary.stages.len() >= all.len();
    Ok(())
}

/// Recreates `compression.csv` and `psd.csv` in `dir` with the rows of the levels
/// recorded so far (`stages`, with their gradings over `sieves`), so that rows of a
/// level interrupted before its checkpoint never survive a resume.
pub(super) fn rewrite_tables(
    dir: &Path,
    stages: &[Stage],
    gradings: &[LevelGrading],
    sieves: &[f64],
) -> Result<(Table, Table), SceneError> {
    let mut compression = Table::create(&dir.join("compression.csv"), &COMPRESSION_COLUMNS)?;
    let mut psd = Table::create(
        &dir.join("psd.csv"),
        &["vertical_stress", "size", "percent_passing"],
    )?;
    for (stage, (_, passing)) in stages.iter().zip(gradings) {
        write_rows(&mut compression, &mut psd, stage, sieves, passing)?;
    }
    Ok((compression, psd))
}

/// Prepares and runs an oedometer scenario to its last level, writing `compression.csv`,
/// `psd.csv`, `summary.json`, the plots, ParaView frames and a checkpoint into `dir`
/// after every level. `progress` prints a line per level to standard error.
pub fn run_oedometer(
    setup: &OedometerSetup,
    config: DemConfig,
    wall_friction: f64,
    seed: u64,
    dir: &Path,
    progress: bool,
) -> Result<OedometerSummary, SceneError> {
    let mut run = OedometerRun::prepare(setup, config, wall_friction, seed, progress)?;
    run.run(dir, None, progress).cloned()
}

/// One level's row of `compression.csv` and its rows of `psd.csv`.
pub(super) fn write_rows(
    compression: &mut Table,
    psd: &mut Table,
    stage: &Stage,
    sieves: &[f64],
    passing: &[f64],
) -> Result<(), SceneError> {
    compression.row(&[
        stage.vertical_stress,
        stage.voids_ratio,
        stage.particles as f64,
        stage.target_stress,
        stage.breakages as f64,
        stage.time,
        stage.steps as f64,
        stage.time_step,
        if stage.converged { 1.0 } else { 0.0 },
        f64::from(stage.passes),
        stage.fractal.as_ref().map_or(f64::NAN, |f| f.dimension),
        stage.same_size_fraction,
        stage.deepest_wall_overlap,
        stage.wall_time,
        stage.size_ratio,
        stage.unbalanced_force_ratio.unwrap_or(f64::NAN),
        stage.sibling_fraction.unwrap_or(f64::NAN),
    ])?;
    for (size, pass) in sieves.iter().zip(passing) {
        psd.row(&[stage.vertical_stress, *size, *pass])?;
    }
    Ok(())
}

/// Recorded levels whose wall times the estimate of the time left averages.
const LEVELS_IN_ESTIMATE: usize = 10;

/// The estimated wall time (s) to load `levels_left` more levels after the levels whose
/// cumulative loading wall times (s) are `wall_times`: the mean wall time of the last
/// [`LEVELS_IN_ESTIMATE`] levels (all, if fewer) times the levels left. Recent levels
/// rather than all, because a level's cost grows with the particle count and with the
/// bursts of breakage that come later; and recorded levels rather than this process's,
/// so that a resumed run's estimate goes on from the uninterrupted one's. It still runs
/// low while breakage speeds up, as no record says how large the next burst will be:
/// on seed 1 of the scaled file, run to 30 MPa, it shows 188 s at 15 MPa and 501 s at
/// 25 MPa, with 1,912 s and 909 s to go (the mean of all levels so far: 129 s, 226 s).
pub(super) fn time_left(wall_times: &[f64], levels_left: usize) -> f64 {
    let Some(&last) = wall_times.last() else {
        return 0.0;
    };
    let n = wall_times.len().min(LEVELS_IN_ESTIMATE);
    // The loading clock reads 0 before the first level.
    let start = wall_times
        .len()
        .checked_sub(n + 1)
        .map_or(0.0, |k| wall_times[k]);
    (last - start) / n as f64 * levels_left as f64
}

/// A duration (s) as a person reads it: seconds below two minutes, minutes below two
/// hours, hours above.
pub(super) fn readable_duration(seconds: f64) -> String {
    match seconds {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} min", s / 60.0),
        s => format!("{:.1} h", s / 3600.0),
    }
}

/// The progress line of the last of the recorded `stages`: σ, e, particle count, the
/// loading time so far and the estimated time left for `levels_left` more levels
/// ([`time_left`]).
pub(super) fn print_progress(stages: &[Stage], levels_left: usize) {
    let Some(stage) = stages.last() else {
        return;
    };
    let wall_times: Vec<f64> = stages.iter().map(|s| s.wall_time).collect();
    let left = time_left(&wall_times, levels_left);
    eprintln!(
        "σ = {:7.3} MPa  e = {:.4}  N = {:6}  breakages = {:6}  dt = {:.2e} s  wall δ/r ≤ {:.2}{}  {} passes, {}  elapsed {:.0} s, ~{} left",
        stage.vertical_stress / 1e6,
        stage.voids_ratio,
        stage.particles,
        stage.breakages,
        stage.time_step,
        stage.deepest_wall_overlap,
        match stage.buried_in_walls {
            0 => String::new(),
            n => format!(" ({n} buried)"),
        },
        stage.passes,
        if stage.converged { "settled" } else { "NOT settled" },
        stage.wall_time,
        readable_duration(left)
    );
}

impl OedometerSummary {
    /// The compression analysis of the loading branch of the recorded stages
    /// ([`analyse_compression`]), as this build makes it: the same as
    /// [`Self::compression`] for a run of this build, and what a summary written by an
    /// older one would hold now.
    pub fn loading_analysis(&self) -> CompressionAnalysis {
        let loading = self.loading_stages();
        let grains = self.initial_particles.max(1) as f64;
        let s: Vec<f64> = loading.iter().map(|st| st.target_stress).collect();
        let e: Vec<f64> = loading.iter().map(|st| st.voids_ratio).collect();
        let broken: Vec<f64> = loading
            .iter()
            .map(|st| st.breakages as f64 / grains)
            .collect();
        analyse_compression(
            [self.seating_stress, self.initial_voids_ratio],
            &s,
            &e,
            &broken,
        )
    }

    /// (target stress in Pa, e) of every level of the loading branch, the curve
    /// [`crate::analysis::slopes_over`] and [`crate::analysis::compare_ensembles`] read.
    pub fn loading_curve(&self) -> Vec<(f64, f64)> {
        self.loading_stages()
            .iter()
            .map(|st| (st.target_stress, st.voids_ratio))
            .collect()
    }

    /// The loading branch: the recorded stages up to the first whose target stress does
    /// not rise above the one before (where unloading begins).
    pub fn loading_stages(&self) -> &[Stage] {
        let n = self
            .stages
            .windows(2)
            .position(|w| w[1].target_stress <= w[0].target_stress)
            .map_or(self.stages.len(), |k| k + 1);
        &self.stages[..n]
    }
}

/// How a level was held.
#[derive(Clone, Copy, Debug)]
pub(super) struct Held {
    /// Settled within `loading.max_passes` passes.
    pub(super) converged: bool,
    /// Breakage passes the level took.
    pub(super) passes: u32,
    /// Deepest wall overlap δ/r at any step.
    pub(super) deepest_wall_overlap: f64,
    /// Times the step was lowered to stay below the contacts' stability limit.
    pub(super) time_step_reductions: u64,
    /// Times a particle's inertia was raised for the same reason (`dem` only).
    pub(super) inertia_raises: u64,
    /// Most particles buried in a wall at one containment check (`dem` only).
    pub(super) buried_in_walls: usize,
    /// Left at a pass where d_max/d_min passed `loading.halt_size_ratio`.
    pub(super) halted: bool,
}

/// Whether d_max/d_min has passed `limit` (never without one). Asked only after a pass
/// that broke grains, so that it is the breakage that carries a run past its limit.
pub(super) fn past_size_ratio(particles: &ParticleStore, limit: Option<f64>) -> bool {
    limit.is_some_and(|limit| size_ratio(&particles.radius) > limit)
}

/// The line that says why a run stopped on `loading.halt_size_ratio`.
pub(super) fn print_halt(stage: Option<&Stage>, limit: Option<f64>) {
    if let (Some(stage), Some(limit)) = (stage, limit) {
        eprintln!(
            "halted in the {:.3} MPa level: d_max/d_min = {:.0} passed loading.halt_size_ratio = {limit} (the paper's stop); the levels so far are recorded",
            stage.target_stress / 1e6,
            stage.size_ratio
        );
    }
}

/// The ratio of the largest to the smallest particle size: the paper halted its run
/// when this passed 1000 and the time step with it became unsustainable (its
/// discussion of Fig. 5); in a level that keeps breaking, a fast-growing ratio marks a
/// cascade of fragments in one place.
pub(super) fn size_ratio(radius: &[f64]) -> f64 {
    let (lo, hi) = radius
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), &r| {
            (lo.min(r), hi.max(r))
        });
    hi / lo
}

/// What a stage records of a cell, whichever solver holds it.
pub(super) struct CellState<'a> {
    pub(super) particles: &'a ParticleStore,
    pub(super) contacts: &'a dyn ContactSource,
    /// Force of the particles on the top platen along +z (N).
    pub(super) platen_force: f64,
    /// Height of the top platen (m).
    pub(super) platen_height: f64,
    pub(super) time: f64,
    pub(super) steps: u64,
    pub(super) time_step: f64,
    pub(super) breakages: usize,
    /// Gravity on the particles (m/s²), which a static packing's contacts balance.
    pub(super) gravity: crate::math::Vector,
}

/// The record of a level from the state of its cell.
pub(super) fn stage_of(
    cell: &CellState,
    (area, solid): (f64, f64),
    target: f64,
    held: Held,
    wall_time: f64,
) -> Stage {
    let p = cell.particles;
    let diameters: Vec<f64> = p.radius.iter().map(|r| 2.0 * r).collect();
    let stats = contact_statistics(p, cell.contacts);
    Stage {
        target_stress: target,
        vertical_stress: cell.platen_force / area,
        voids_ratio: voids_ratio(area, cell.platen_height, solid),
        particles: p.len(),
        breakages: cell.breakages,
        time: cell.time,
        steps: cell.steps,
        time_step: cell.time_step,
        converged: held.converged,
        passes: held.passes,
        deepest_wall_overlap: held.deepest_wall_overlap,
        time_step_reductions: held.time_step_reductions,
        inertia_raises: held.inertia_raises,
        buried_in_walls: held.buried_in_walls,
        size_ratio: size_ratio(&p.radius),
        wall_time,
        unbalanced_force_ratio: Some(unbalanced_force_ratio(p, cell.contacts, cell.gravity)),
        fractal: fractal_dimension(&diameters),
        same_size_fraction: stats.same_size_fraction,
        sibling_fraction: Some(stats.sibling_fraction),
        ranks: stats.ranks,
    }
}

#[cfg(feature = "plot")]
pub(super) mod plots {
    //! The figures of a run: the paper's Figs 5, 6, 18, 19, 20, 21, 22 and 23 for this
    //! run, and its contacts per size rank (Section 4's "about two with equal or
    //! larger").

    use super::{OedometerSummary, SceneError};
    use crate::io::{Plot, Series};
    use std::path::Path;

    /// At most this many stages are drawn on the grading and fractal plots.
    const CURVES: usize = 7;

    fn pick<T>(items: &[T]) -> Vec<&T> {
        let step = items.len().div_ceil(CURVES).max(1);
        let mut out: Vec<&T> = items.iter().step_by(step).collect();
        if let Some(last) = items.last() {
            if !std::ptr::eq(*out.last().unwrap_or(&last), last) {
                out.push(last);
            }
        }
        out
    }

    fn plot(title: &str, x: &str, y: &str, logs: (bool, bool), series: Vec<Series>) -> Plot {
        Plot {
            title: title.into(),
            x_label: x.into(),
            y_label: y.into(),
            x_log: logs.0,
            y_log: logs.1,
            series,
        }
    }

    /// N(L ≥ d) at the stage `st` against d (mm), in percent of all particles or as a
    /// number.
    fn at_least(st: &super::Stage, percent: bool) -> Series {
        let points: Vec<(f64, f64)> = if percent {
            st.percent_at_least()
        } else {
            let counts = st.number_at_least().into_iter();
            counts.map(|(d, n)| (d, n as f64)).collect()
        };
        Series {
            label: format!("{:.0} MPa", st.vertical_stress / 1e6),
            points: points.into_iter().map(|(d, y)| (d * 1e3, y)).collect(),
        }
    }

    /// Contacts per particle of each size rank at the stage `st`, all of them and those
    /// with particles of equal or larger size, beside the paper's ≈ 2 for the latter
    /// (Section 4, at 30 MPa).
    fn write_rank_contacts(dir: &Path, st: &super::Stage) -> Result<(), SceneError> {
        let per_rank = |f: fn(&crate::analysis::RankContacts) -> f64| -> Vec<(f64, f64)> {
            st.ranks.iter().map(|r| (r.diameter * 1e3, f(r))).collect()
        };
        let paper = [st.ranks.first(), st.ranks.last()]
            .into_iter()
            .flatten()
            .map(|r| (r.diameter * 1e3, 2.0))
            .collect();
        plot(
            &format!(
                "Contacts per particle by size at {:.0} MPa",
                st.vertical_stress / 1e6
            ),
            "particle size d (mm)",
            "contacts per particle",
            (true, false),
            vec![
                Series {
                    label: "all".into(),
                    points: per_rank(|r| r.mean_contacts),
                },
                Series {
                    label: "with equal or larger".into(),
                    points: per_rank(|r| r.mean_equal_or_larger),
                },
                Series {
                    label: "paper: ≈ 2 with equal or larger".into(),
                    points: paper,
                },
            ],
        )
        .write(&dir.join("contacts_by_size.svg"))
    }

    pub(in crate::scene) fn write_all(
        dir: &Path,
        s: &OedometerSummary,
        sieves: &[f64],
        gradings: &[super::LevelGrading],
    ) -> Result<(), SceneError> {
        let line = |f: &dyn Fn(&super::Stage) -> Option<(f64, f64)>| -> Vec<(f64, f64)> {
            s.stages.iter().filter_map(f).collect()
        };
        let ncl = line(&|st| Some((st.vertical_stress / 1e6, st.voids_ratio)));
        plot(
            "Compression line",
            "vertical stress σ (MPa)",
            "voids ratio e",
            (true, false),
            vec![Series {
                label: "e".into(),
                points: ncl.clone(),
            }],
        )
        .write(&dir.join("compression_e_log_sigma.svg"))?;
        plot(
            "Compression line, double logarithmic",
            "vertical stress σ (MPa)",
            "voids ratio e",
            (true, true),
            vec![Series {
                label: "e".into(),
                points: ncl,
            }],
        )
        .write(&dir.join("compression_log_e_log_sigma.svg"))?;
        // Sieves finer than the finest particle of the last grading add only zeros.
        let finest = gradings.last().map_or(0, |(_, pass)| {
            pass.iter().rposition(|&p| p > 0.0).map_or(0, |k| k + 1)
        });
        let curves = pick(gradings)
            .into_iter()
            .map(|(sigma, pass)| Series {
                label: format!("{:.0} MPa", sigma / 1e6),
                points: sieves
                    .iter()
                    .zip(pass)
                    .take(finest.max(2) + 1)
                    .map(|(d, p)| (d * 1e3, *p))
                    .collect(),
            })
            .collect();
        plot(
            "Grading curves",
            "particle size (mm)",
            "percent passing by mass",
            (true, false),
            curves,
        )
        .write(&dir.join("grading.svg"))?;
        let stages = pick(&s.stages);
        let percent: Vec<Series> = stages.iter().map(|st| at_least(st, true)).collect();
        plot(
            "N(L ≥ d), percent by number",
            "particle size d (mm)",
            "percent by number ≥ d",
            (true, true),
            percent.clone(),
        )
        .write(&dir.join("fractal.svg"))?;
        plot(
            "Percent by number at least d (Fig. 18)",
            "particle size d (mm)",
            "percent by number ≥ d",
            (true, false),
            percent,
        )
        .write(&dir.join("number_percent.svg"))?;
        plot(
            "Number of particles at least d (Fig. 20)",
            "particle size d (mm)",
            "particles ≥ d",
            (true, true),
            stages.iter().map(|st| at_least(st, false)).collect(),
        )
        .write(&dir.join("number_absolute.svg"))?;
        if let Some(last) = s.stages.last() {
            write_rank_contacts(dir, last)?;
        }
        let d = line(&|st| {
            st.fractal
                .as_ref()
                .map(|f| (st.vertical_stress / 1e6, f.dimension))
        });
        plot(
            "Fractal dimension",
            "vertical stress σ (MPa)",
            "D",
            (false, false),
            vec![Series {
                label: "D".into(),
                points: d,
            }],
        )
        .write(&dir.join("fractal_dimension.svg"))?;
        let same = line(&|st| Some((st.vertical_stress / 1e6, 100.0 * st.same_size_fraction)));
        let siblings = line(&|st| {
            st.sibling_fraction
                .map(|f| (st.vertical_stress / 1e6, 100.0 * f))
        });
        plot(
            "Contacts between same-sized particles",
            "vertical stress σ (MPa)",
            "percent of contacts",
            (false, false),
            vec![
                Series {
                    label: "same size".into(),
                    points: same,
                },
                Series {
                    label: "of them, between siblings".into(),
                    points: siblings,
                },
            ],
        )
        .write(&dir.join("same_size_contacts.svg"))
    }
}

#[cfg(test)]
mod tests {
    use super::{readable_duration, time_left, Stage, LEVELS_IN_ESTIMATE};
    use crate::analysis::RankContacts;

    /// N(L ≥ d) adds each rank's particles to those of the larger ranks before it, and in
    /// percent ends at 100.
    #[test]
    fn the_count_at_least_a_size_accumulates_from_the_largest_rank() {
        let rank = |diameter: f64, particles: usize| RankContacts {
            diameter,
            particles,
            mean_contacts: 0.0,
            mean_equal_or_larger: 0.0,
        };
        let stage = Stage {
            ranks: vec![rank(2e-3, 300), rank(1.59e-3, 40), rank(1.26e-3, 120)],
            ..serde_json::from_value(serde_json::json!({
                "target_stress": 1e6, "vertical_stress": 1e6, "voids_ratio": 0.8,
                "particles": 460, "breakages": 0, "time": 0.0, "steps": 0,
                "time_step": 1e-7, "converged": true, "deepest_wall_overlap": 0.0,
                "wall_time": 0.0, "fractal": null, "same_size_fraction": 1.0,
                "ranks": []
            }))
            .unwrap()
        };
        assert_eq!(
            stage.number_at_least(),
            [(2e-3, 300), (1.59e-3, 340), (1.26e-3, 460)]
        );
        let percent = stage.percent_at_least();
        assert_eq!(percent.last(), Some(&(1.26e-3, 100.0)));
        assert!((percent[0].1 - 65.217_391_304_347_83).abs() < 1e-12);
    }

    #[test]
    fn the_time_left_follows_the_recent_levels() {
        assert_eq!(time_left(&[], 5), 0.0);
        // Three levels of 10, 20 and 30 s: 20 s a level.
        assert_eq!(time_left(&[10.0, 30.0, 60.0], 2), 40.0);
        // Twenty levels, the first ten of 1 s, the last ten of 100 s: only the last
        // ten count.
        let walls: Vec<f64> = (1..=20)
            .scan(0.0, |t, k| {
                *t += if k <= 10 { 1.0 } else { 100.0 };
                Some(*t)
            })
            .collect();
        assert_eq!(LEVELS_IN_ESTIMATE, 10);
        assert_eq!(time_left(&walls, 3), 300.0);
        assert_eq!(time_left(&walls, 0), 0.0);
    }

    #[test]
    fn durations_read_in_seconds_minutes_or_hours() {
        assert_eq!(readable_duration(59.4), "59 s");
        assert_eq!(readable_duration(1800.0), "30 min");
        assert_eq!(readable_duration(30_600.0), "8.5 h");
    }
}
