//! Integration tests: the real server on a random port, a fresh database per test (SQLite
//! in a temp dir; PostgreSQL too when ROUTELORE_TEST_POSTGRES_URL is set), real HTTP.

// The tests run `routelore serve`: the binary (`cli`) with its server (`service`).
#![cfg(all(feature = "cli", feature = "service"))]
#![allow(clippy::unwrap_used, clippy::expect_used)] // test code: a panic is a failed test
mod connections;
mod demo;
mod errors;
mod health;
mod helpers;
mod history;
mod history_osrm;
mod history_read;
mod learn_cycle;
mod leases;
mod models;
mod osrm;
mod osrm_faults;
mod osrm_geometry;
mod page;
mod progress;
mod propagation;
mod replicas;
mod route;
mod score;
mod spec;
mod spec_shape;
mod tasks;
// The test-data helper every test shares (unit and integration tests alike).
#[path = "../../src/testdata.rs"]
mod testdata;
mod train;
mod training_path;
mod windows;
