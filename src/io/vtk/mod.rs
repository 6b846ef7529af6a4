//! ParaView output: the particles, their contact network and the walls of one instant,
//! each as a legacy-VTK polydata file (binary or ASCII, [`crate::io::VtkEncoding`]),
//! and per kind a file-series index that
//! ParaView opens as one time series over the loading.

mod contacts;
mod particles;
mod polydata;
mod series;
mod walls;

pub use contacts::ContactNetwork;
pub use particles::ParticleFrame;
pub use series::{frame_path, write_series};
pub use walls::WallFrame;
