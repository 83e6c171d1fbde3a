//! What the GUI tests need from the machine: a wgpu adapter for snapshots, found once, and
//! the third-party data beside the checkout (`../shared/data`).
//!
//! On a machine without one (no Vulkan driver, no GL), the interaction tests still run on
//! egui_kittest's renderer-less harness, and each snapshot reports `SKIPPED` with the reason
//! (see `tests/common/skip.rs` for how `.ci/run` counts it). Snapshot tolerances live in
//! `kittest.toml` at the repository root, so that any conformant rasteriser passes.

use std::path::PathBuf;
use std::sync::OnceLock;

use egui_kittest::{Harness, HarnessBuilder};

#[path = "../../../tests/common/skip.rs"]
mod skip;
pub(crate) use skip::skip;

/// `Ok` when egui_kittest's wgpu test renderer can be created here, else why not.
fn adapter() -> &'static Result<(), String> {
    static ADAPTER: OnceLock<Result<(), String>> = OnceLock::new();
    ADAPTER.get_or_init(|| {
        // egui_kittest panics when no adapter is found; the probe keeps that panic here, and
        // keeps its message off the test output.
        let hook = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {}));
        let probe = std::panic::catch_unwind(egui_kittest::wgpu::WgpuTestRenderer::new);
        std::panic::set_hook(hook);
        match probe {
            Ok(_) => Ok(()),
            Err(e) => Err(e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "wgpu found no adapter".into())),
        }
    })
}

/// A harness builder that renders with wgpu where an adapter exists, and without a renderer
/// (interaction only) where none does.
pub(crate) fn builder<S>() -> HarnessBuilder<S> {
    let b = Harness::builder();
    if adapter().is_ok() { b.wgpu() } else { b }
}

/// Compares the harness's image with `app/tests/snapshots/<name>.png`, or reports the
/// snapshot as skipped when no adapter can render it.
pub(crate) fn snapshot<S>(h: &mut Harness<'_, S>, name: &str) {
    match adapter() {
        Ok(()) => h.snapshot(name),
        Err(why) => skip(&format!("snapshot {name}: no wgpu adapter ({why})")),
    }
}

/// `../shared/data/<rel>` beside the checkout, or None after reporting the skip when it is
/// absent. With `CI` set and `../shared/data` present (its MANIFEST.tsv), a missing file is a
/// failure instead: CI has the data (as `tests/common`'s `shared` for the integration tests).
pub(crate) fn shared_data(rel: &str) -> Option<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    let p = root.join(rel);
    if p.is_file() {
        return Some(p);
    }
    let ci = std::env::var_os("CI").is_some_and(|v| !v.is_empty() && v != "false");
    assert!(
        !(ci && root.join("MANIFEST.tsv").is_file()),
        "{} is absent, but CI is set and ../shared/data is present",
        p.display()
    );
    skip(&format!("{} is absent", p.display()));
    None
}
