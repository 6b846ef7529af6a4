//! Analysis of what scenes produce: compression lines, grading curves and fractal
//! dimensions, contact statistics by size, and ensembles of runs compared across
//! protocols.

pub mod compression;
pub mod contacts;
pub mod ensemble;
pub mod grading;

pub use compression::{
    analyse_compression, compression_slopes, fit_line, slopes_over, voids_ratio,
    CompressionAnalysis, Curve, LineFit, RangeSlopes,
};
pub use contacts::{contact_statistics, ContactStatistics, RankContacts};
pub use ensemble::{compare_ensembles, Compared, EnsembleComparison, Verdict};
pub use grading::{
    fractal_dimension, percent_passing, size_classes, size_ranks, standard_sieves, FractalFit,
    SizeClasses, SizeRank,
};
