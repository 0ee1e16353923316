//! The command line end to end, in one test binary: each module runs the built `routelore`
//! binary through [`routelore_command`] (or [`routelore`], which also checks that it
//! succeeded); `learn_synth` drives the library the commands wrap.

#![allow(clippy::unwrap_used)] // a test crate: a panic is a failed test

// The modules that run the binary need the `cli` feature, which builds it.
#[cfg(feature = "cli")]
mod learn;
mod learn_synth;
#[cfg(feature = "cli")]
mod model_compat;
// `route --osrm-url` needs the engine client of the `service` layer.
#[cfg(all(feature = "cli", feature = "service"))]
mod road_times;
#[cfg(feature = "cli")]
mod score;
#[cfg(feature = "cli")]
mod synth;
// The test-data helper every test shares (unit and integration tests alike).
#[cfg(feature = "cli")]
#[path = "../../src/testdata.rs"]
mod testdata;

#[cfg(feature = "cli")]
use std::{ffi::OsStr, process::Command, process::Output};

/// The built `routelore` binary, ready for arguments.
#[cfg(feature = "cli")]
pub fn routelore_command() -> Command {
    Command::new(env!("CARGO_BIN_EXE_routelore"))
}

/// Runs the binary with arguments (strings or paths) and checks that it succeeded.
#[cfg(feature = "cli")]
pub fn routelore(args: &[&OsStr]) -> Output {
    let out = routelore_command().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
