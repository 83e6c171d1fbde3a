//! Helpers the integration tests share: paths of the repository and of `../shared/data`,
//! JSON fixtures, and how a test that lacks its data skips.
//!
//! Each test file includes this with `mod common;`; not every file uses every helper.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

mod skip;
pub use skip::skip;

/// The repository root (the root package's manifest directory).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `../shared/data` beside the checkout (present when its MANIFEST.tsv is).
pub fn shared_data_dir() -> Option<PathBuf> {
    let p = root().join("../shared/data");
    p.join("MANIFEST.tsv").is_file().then_some(p)
}

/// `../shared/data/<rel>`, or `None` after reporting the skip when it is absent.
///
/// With `CI` set and `../shared/data` present, a missing `<rel>` is a failure rather than a
/// skip: CI has the data, so a data test that cannot find its file there is broken.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let p = root().join("../shared/data").join(rel);
    if p.exists() {
        return Some(p);
    }
    skip_data(&format!("../shared/data/{rel} is absent"));
    None
}

/// Reports a skipped data test; fails instead when `CI` is set and the shared data is there.
pub fn skip_data(reason: &str) {
    let ci = std::env::var_os("CI").is_some_and(|v| !v.is_empty() && v != "false");
    if ci && shared_data_dir().is_some() {
        panic!("{reason}, but CI is set and ../shared/data is present: a data test may not skip");
    }
    skip(reason);
}

/// A file under `tests/data/`.
pub fn fixture_path(rel: &str) -> PathBuf {
    root().join("tests/data").join(rel)
}

/// A JSON fixture under `tests/data/`.
pub fn fixture_json(rel: &str) -> serde_json::Value {
    let path = fixture_path(rel);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The numbers of a JSON array.
pub fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("a JSON array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// Every file under `dir` (recursively) with the extension `ext` (no dot, case as given),
/// sorted.
pub fn files_with_ext(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == ext) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}
