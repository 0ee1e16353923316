//! The challenge's data formats in and out, and synthetic data sets.
pub mod synth;
