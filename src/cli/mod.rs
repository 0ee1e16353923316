//! The command-line layer over the core: argument parsing, files, progress bars.

pub mod serve;
