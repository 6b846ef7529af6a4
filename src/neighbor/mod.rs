//! Neighbour search: a hierarchical hash grid builds Verlet pair lists with a skin,
//! rebuilt only when some particle has moved farther than its skin.

pub mod hgrid;
mod verlet;

pub use hgrid::SearchStats;
pub use verlet::PairList;
