//! The explicit DEM solver (`dem`, the fast default) and its time-step rules.

mod config;
mod dem;
pub mod timestep;

pub use config::DemConfig;
pub use dem::DemSolver;
pub use timestep::TimeStep;
