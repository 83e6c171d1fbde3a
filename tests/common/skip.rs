//! How a test says it could not run: one `SKIPPED: <reason>` line on stderr, and, when the
//! environment names a file in `WAVERAD_SKIPPED`, a line `<crate>\t<test>\tSKIPPED: <reason>`
//! appended there, so that `.ci/run` can count skipped tests apart from passed ones (libtest
//! captures the output of a passing test, so the file is the only place the count can come
//! from).
//!
//! Included by `tests/common/mod.rs` and by the app's GUI tests (`#[path]`), so both crates
//! report skips the same way.

use std::io::Write;

/// Reports that the calling test skipped (all of it, or the part named in `reason`), and why.
pub fn skip(reason: &str) {
    eprintln!("SKIPPED: {reason}");
    if let Some(path) = std::env::var_os("WAVERAD_SKIPPED") {
        // libtest names each test's thread after the test; the log keys on it, so a test that
        // skips several parts counts once.
        let test = std::thread::current().name().unwrap_or("?").to_owned();
        let line = format!("{}\t{test}\tSKIPPED: {reason}", env!("CARGO_CRATE_NAME"));
        // A log that cannot be written loses a count, never the test run: the line is on
        // stderr too.
        if let Ok(mut f) = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
        {
            let _ = writeln!(f, "{line}");
        }
    }
}
