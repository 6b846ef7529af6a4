//! Analysis of what scenes produce: compression lines, grading curves and fractal
//! dimensions, contact statistics by size.

pub mod compression;
pub mod contacts;
pub mod grading;

pub use compression::{analyse_compression, fit_line, voids_ratio, CompressionAnalysis, LineFit};
pub use contacts::{contact_statistics, ContactStatistics, RankContacts};
pub use grading::{
    fractal_dimension, percent_passing, size_ranks, standard_sieves, FractalFit, SizeRank,
};
