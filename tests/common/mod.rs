//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The workplace's shared data folder (`../shared/data` beside the checkout, or
/// `$MOCAP_SEG_SHARED_DATA`), or `None` with a clear message when it is absent.
pub fn shared_data(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("MOCAP_SEG_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("SKIPPED {test}: shared data folder {} not found (set MOCAP_SEG_SHARED_DATA)", dir.display());
        None
    }
}

/// A bundled asset of this crate.
pub fn asset(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets").join(name)
}
