//! `crush bench`: particle-steps per second on the workloads.

use anyhow::Result;
use clap::Args;

/// Options of `crush bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Runs the benchmarks.
pub fn run(_args: &BenchArgs) -> Result<()> {
    Ok(())
}
