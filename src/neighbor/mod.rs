//! Neighbour search: a hierarchical hash grid builds Verlet pair lists with a skin,
//! rebuilt only when some particle has moved farther than its skin; particle–wall
//! candidate lists are rebuilt with them.

pub mod hgrid;
mod verlet;
mod wall_list;

pub use hgrid::SearchStats;
pub use verlet::PairList;
pub use wall_list::WallList;
