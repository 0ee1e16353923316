//! The challenge's data formats in and out, and synthetic data sets.
//!
//! - [`input`]: files or in-memory bodies, gzip by magic bytes, `NaN` -> `null`;
//! - [`challenge`]: typed records of `route_data`, `actual_sequences`, `package_data`,
//!   `invalid_sequence_scores`, and the `proposed_sequences` writer;
//! - [`travel`]: the streaming `travel_times.json` reader;
//! - [`dataset`]: the join into [`crate::domain::HistoricalRoute`]s / instances, with issues;
//! - [`stored`]: one stored route's challenge slices read back into a historical route.
//! - [`tsplib`]: TSPLIB instances and tours, and LKH-3's TSPTW files (the CLI's `tsp`
//!   commands and the solver's tests read them).

pub mod challenge;
pub mod dataset;
pub mod error;
pub mod input;
pub mod stored;
pub mod travel;
pub mod tsplib;

pub use challenge::{
    read_actual_sequences, read_actual_sequences_file, read_invalid_scores,
    read_invalid_scores_file, read_package_data, read_package_data_file, read_proposed_sequences,
    read_proposed_sequences_file, read_route_data, read_route_data_file, write_proposed_sequences,
    write_proposed_sequences_file, PackageData, RouteData, SequenceFile, Sequences,
};
pub use dataset::{
    load_dataset, load_instances, load_instances_from_files, DataFile, DataIssue, Dataset,
    Instances, LoadOptions, Problem,
};
pub use error::DataError;
pub use travel::{
    for_each_travel_times, travel_times_from_value, RouteTravelTimes, TravelTimesReader,
};
pub mod synth;
