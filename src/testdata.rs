//! Where tests find the workplace's shared data (`data/lmrrc`, `data/tsplib`, `data/tsptw`):
//! the `shared/` folder beside this checkout, as CI has it. One function for every test that
//! reads it: the library's unit tests (`crate::testdata`), the binary's (`main.rs` includes
//! this file) and the integration tests (each test binary includes it by `#[path]`).

use std::path::{Path, PathBuf};

/// The path of `rel` inside the `shared/` folder beside the checkout. It is found from
/// `CARGO_MANIFEST_DIR`, so the working directory does not matter.
///
/// Panics when the path is missing, naming it and saying how to get it. The tests that read
/// the shared data fail rather than skip: CI must run them.
pub(crate) fn shared(rel: &str) -> PathBuf {
    let checkout = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root = checkout
        .parent()
        .map_or_else(|| checkout.join(".."), Path::to_path_buf)
        .join("shared");
    let path = root.join(rel);
    assert!(
        path.exists(),
        "test data {} is missing: the tests read the workplace's shared data from {}, \
         the `shared/` folder beside this checkout ({}). Put the checkout beside the \
         workplace's `shared/` folder (e.g. /work/routelore and /work/shared), as CI has it, \
         or copy that folder there.",
        path.display(),
        root.display(),
        checkout.display(),
    );
    path
}
