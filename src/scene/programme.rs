//! The oedometer's loading programme, level after level: hold each target stress until
//! the level ends (issue #4's "keep cycling until no further breakage occurs and the
//! sample is in equilibrium"), record it, write the checkpoint, and stop when asked. It
//! is one loop for both solver variants, which supply the holding and the recording
//! through [`LevelRun`], so that `dem` and `rapier-hertz` runs write, checkpoint and
//! stop alike.

use super::error::SceneError;
use super::level::LevelOutcome;
use super::oedometer::{
    levels_to_load, print_halt, print_progress, rewrite_tables, Held, LevelGrading,
    OedometerSummary,
};
use crate::io::Table;
use crate::scenario::LoadingSpec;
use std::path::Path;
use std::time::Instant;

/// What the loading programme needs of an oedometer run, whichever solver holds its cell.
pub(super) trait LevelRun {
    /// The loading settings of the run (its levels are their targets).
    fn loading(&self) -> LoadingSpec;
    /// What the run has recorded: the summary, the percent passing at each recorded
    /// level with its vertical stress (Pa), and the sieve sizes of those gradings (m).
    fn records(&self) -> (&OedometerSummary, &[LevelGrading], &[f64]);
    /// Sets the loading wall time of the summary (s), before a checkpoint inside a level.
    fn set_wall_time(&mut self, seconds: f64);
    /// Holds the level `target` (Pa), continuing the level in progress if there is one,
    /// until it ends, or leaves it part-way for a checkpoint ([`LevelOutcome::Paused`],
    /// after a pause or when a stop has been asked for).
    fn hold_target(&mut self, target: f64, progress: bool) -> Result<LevelOutcome, SceneError>;
    /// Records the level `at.0` of the programme `at.1` (targets, Pa), just `held`: its
    /// rows in `tables`, the summary, the plots and the frames it asks for, with the
    /// loading wall time `wall` (s).
    fn record(
        &mut self,
        dir: &Path,
        tables: (&mut Table, &mut Table),
        at: (usize, &[f64]),
        held: Held,
        wall: f64,
    ) -> Result<(), SceneError>;
    /// Writes the checkpoint into `dir`.
    fn save(&self, dir: &Path) -> Result<(), SceneError>;
    /// Whether a stop has been asked for.
    fn stop_requested(&self) -> bool;
    /// The error of a run stopped on request, its checkpoint written into `dir`.
    fn interrupted(&self, dir: &Path) -> SceneError;
}

/// Loads up to `max_levels` further levels of `run` (all remaining ones if `None`),
/// writing its tables, summary, plots, frames and checkpoint into `dir` after each. The
/// tables are rewritten from the recorded levels first, so that rows of a level that was
/// interrupted before its checkpoint never survive; a run that has halted on
/// `loading.halt_size_ratio` loads nothing more. `progress` prints a line per level.
/// Returns [`SceneError::Interrupted`] once a stop has been asked for, the checkpoint
/// holding the level in progress.
pub(super) fn load_levels<R: LevelRun>(
    run: &mut R,
    dir: &Path,
    max_levels: Option<usize>,
    progress: bool,
) -> Result<(), SceneError> {
    let (summary, gradings, sieves) = run.records();
    let (mut compression, mut psd) = rewrite_tables(dir, &summary.stages, gradings, sieves)?;
    let loading = run.loading();
    let (all, first, last) = levels_to_load(&loading, summary, max_levels);
    let clock = Instant::now();
    let wall_before = summary.wall_time[1];
    let wall_now = || wall_before + clock.elapsed().as_secs_f64();
    for (level, &target) in all.iter().enumerate().take(last).skip(first) {
        let held = loop {
            match run.hold_target(target, progress)? {
                LevelOutcome::Ended(held) => break held,
                LevelOutcome::Paused => {
                    run.set_wall_time(wall_now());
                    run.save(dir)?;
                    if run.stop_requested() {
                        return Err(run.interrupted(dir));
                    }
                }
            }
        };
        run.record(
            dir,
            (&mut compression, &mut psd),
            (level, &all),
            held,
            wall_now(),
        )?;
        let stages = &run.records().0.stages;
        if progress {
            print_progress(stages, all.len() - level - 1);
        }
        run.save(dir)?;
        if held.halted {
            if progress {
                print_halt(run.records().0.stages.last(), loading.halt_size_ratio);
            }
            break;
        }
    }
    Ok(())
}
