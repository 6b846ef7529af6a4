//! Holding one stress level of the `dem` oedometer: the platen is driven to the target
//! and the sample cycled, with breakage passes, until a pass finds nothing to break
//! while the stress is held and the platen is at rest.
//!
//! A level can be left part-way and taken up again: everything the loop counts lives
//! in [`LevelProgress`], which the run's checkpoint carries, so that a run interrupted
//! inside a long burst of breakage resumes inside it, bit for bit.

use super::error::SceneError;
use super::oedometer::{past_size_ratio, size_ratio, Held};
use super::platen::PlatenServo;
use crate::breakage::CrushingLayer;
use crate::solver::DemSolver;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};

/// Steps between checks of finiteness and containment.
const CHECK_INTERVAL: u64 = 2000;

/// Passes between the progress lines of a level that keeps breaking grains, and between
/// the checkpoints [`super::OedometerRun::run`] writes inside such a level.
pub(super) const PASSES_PER_REPORT: u32 = 10;

/// When a level counts as held, and how it reports.
#[derive(Clone, Copy, Debug)]
pub(super) struct LevelControl<'a> {
    /// Relative stress error within which the level is reached.
    pub(super) tolerance: f64,
    /// Breakage passes after which the level is recorded anyway, as not settled.
    pub(super) max_passes: u32,
    /// d_max/d_min past which the level is left and the run halted.
    pub(super) halt_size_ratio: Option<f64>,
    /// Steps after which the loop is left part-way, the level still in progress.
    pub(super) budget: u64,
    /// Leave the loop part-way after every this many passes of the level (so that the
    /// caller can write a checkpoint); never if `None`.
    pub(super) pause_every: Option<u32>,
    /// Print a line every [`PASSES_PER_REPORT`] passes of a long level.
    pub(super) progress: bool,
    /// Leave the loop part-way, as when the budget is spent, once this is set (by a
    /// signal handler or another thread).
    pub(super) stop: Option<&'a AtomicBool>,
}

impl LevelControl<'_> {
    /// Whether the step budget `budget` is spent after `steps` steps, or a stop has
    /// been asked for.
    fn must_leave(&self, steps: u64) -> bool {
        steps >= self.budget || stop_asked(self.stop)
    }
}

/// Whether a stop flag is given and set.
pub(super) fn stop_asked(stop: Option<&AtomicBool>) -> bool {
    stop.is_some_and(|s| s.load(Ordering::Relaxed))
}

/// What a level in progress has counted so far. Its one home is the run (and so its
/// checkpoint), so that leaving the loop part-way and entering it again, in the same
/// process or after a resume, continues the count.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct LevelProgress {
    /// Breakage passes so far.
    pub(super) passes: u32,
    /// Breakages and held tests since the last progress line.
    broke_since_report: usize,
    held_since_report: usize,
    /// Deepest wall overlap δ/r at any step so far.
    deepest_wall_overlap: f64,
    /// Most particles buried in a wall at one containment check so far.
    buried_in_walls: usize,
    /// The solver's step-reduction and inertia-raise counters when the level began.
    time_step_reductions_before: u64,
    inertia_raises_before: u64,
}

impl LevelProgress {
    /// A level about to begin on `dem`.
    pub(super) fn start(dem: &DemSolver) -> Self {
        Self {
            passes: 0,
            broke_since_report: 0,
            held_since_report: 0,
            deepest_wall_overlap: 0.0,
            buried_in_walls: 0,
            time_step_reductions_before: dem.time_step_reductions(),
            inertia_raises_before: dem.inertia_raises(),
        }
    }

    /// How the level was held, once it has ended.
    fn held(&self, dem: &DemSolver, converged: bool, halted: bool) -> Held {
        Held {
            converged,
            passes: self.passes,
            deepest_wall_overlap: self.deepest_wall_overlap,
            time_step_reductions: dem.time_step_reductions() - self.time_step_reductions_before,
            inertia_raises: dem.inertia_raises() - self.inertia_raises_before,
            buried_in_walls: self.buried_in_walls,
            halted,
        }
    }
}

/// Where [`hold_level`] left the level.
#[derive(Clone, Copy, Debug)]
pub(super) enum LevelOutcome {
    /// The level has ended (settled, halted or out of passes).
    Ended(Held),
    /// The loop was left part-way (step budget, pause or stop); the level goes on from its
    /// [`LevelProgress`].
    Paused,
}

/// The platen, solver and layer of one level.
pub(super) struct LevelCell<'a> {
    pub(super) dem: &'a mut DemSolver,
    pub(super) layer: &'a mut CrushingLayer,
    pub(super) servo: &'a mut PlatenServo,
    pub(super) platen: usize,
    /// Cross-section of the cell (m²).
    pub(super) area: f64,
}

/// Drives the platen to `target` (Pa) and cycles until a breakage pass finds nothing to
/// break while the stress is within tolerance and the platen is at rest, continuing
/// the count in `level`. Leaves the loop part-way when the step budget is spent, a
/// pause is due or a stop is asked for; each exit is at the end of a step, where the
/// next call picks up.
pub(super) fn hold_level(
    cell: LevelCell<'_>,
    target: f64,
    control: LevelControl<'_>,
    level: &mut LevelProgress,
) -> Result<LevelOutcome, SceneError> {
    let LevelCell {
        dem,
        layer,
        servo,
        platen,
        area,
    } = cell;
    let first_step = dem.steps();
    loop {
        let stress = dem.walls()[platen].force.z / area;
        servo.update(dem, platen, stress, target);
        dem.step();
        level.deepest_wall_overlap = level.deepest_wall_overlap.max(dem.deepest_wall_overlap());
        dem.enforce_stability().map_err(SceneError::Unstable)?;
        if dem.steps() % CHECK_INTERVAL == 0 {
            dem.check_finite().map_err(SceneError::Unstable)?;
            level.buried_in_walls = level.buried_in_walls.max(dem.buried_in_walls());
        }
        // The budget (or a stop) is checked after a due pass has run, never instead of
        // it, so that a level loaded in several calls follows the uninterrupted one.
        let out_of_budget = control.must_leave(dem.steps() - first_step);
        // No pass ran: none was due, or an early pass waits for the packing to rest.
        let Some(broke) = layer.step(dem) else {
            if out_of_budget {
                return Ok(LevelOutcome::Paused);
            }
            continue;
        };
        level.passes += 1;
        let stress = dem.walls()[platen].force.z / area;
        level.broke_since_report += broke;
        level.held_since_report += layer.held_in_last_pass();
        if control.progress && level.passes % PASSES_PER_REPORT == 0 {
            report(dem, layer, level, target, stress);
        }
        let at_rest = servo.speed.abs() < 0.01 * servo.max_speed;
        let settled = broke == 0 && at_rest && (stress / target - 1.0).abs() < control.tolerance;
        let halted = broke > 0 && past_size_ratio(dem.particles(), control.halt_size_ratio);
        if settled || halted || level.passes >= control.max_passes {
            return Ok(LevelOutcome::Ended(level.held(dem, settled, halted)));
        }
        let pause = control.pause_every.is_some_and(|n| level.passes % n == 0);
        if out_of_budget || pause {
            return Ok(LevelOutcome::Paused);
        }
    }
}

/// The progress line of a level that keeps breaking grains; resets its counts.
fn report(
    dem: &DemSolver,
    layer: &CrushingLayer,
    level: &mut LevelProgress,
    target: f64,
    stress: f64,
) {
    // Fragments held back by `release_overlap` are shown only where the rule is on.
    let held = match layer.config().release_overlap {
        Some(_) => format!(
            " ({} tests held for unreleased fragments)",
            level.held_since_report
        ),
        None => String::new(),
    };
    eprintln!(
        "    {:.3} MPa level: pass {}, {} broke in the last {PASSES_PER_REPORT}{held}, {} particles, d_max/d_min = {:.0}, σ = {:.3} MPa",
        target / 1e6,
        level.passes,
        level.broke_since_report,
        dem.particles().len(),
        size_ratio(&dem.particles().radius),
        stress / 1e6
    );
    level.broke_since_report = 0;
    level.held_since_report = 0;
}
