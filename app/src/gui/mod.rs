//! The waverad inspector and editor (egui/eframe desktop app): loads spectra, BRDFs, IES
//! luminaires, phase functions and waverad assets, tunes the per-space thresholds live, and
//! shows the reconstructed lobes, spectra, error heatmaps and a progressive preview.
//!
//! Layout: [`model`] (loading, compression and view data, GUI-free), [`jobs`] (background
//! jobs), [`preview`] (the interim renderer), [`teaching`], [`export`], [`app`] (the eframe
//! app: panels send [`app::Command`]s, applied in one place), [`sphere`] (the 3D widget).

pub mod app;
pub mod export;
pub mod jobs;
mod latency;
pub mod model;
pub mod preview;
pub mod sphere;
pub mod teaching;
#[cfg(test)]
mod test_gpu;
#[cfg(test)]
mod tests;
pub mod views;

use std::path::PathBuf;

/// Options of `waverad gui`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// Files to open (spectra, BRDFs, IES files, phase functions, waverad assets); also
    /// specifications: `brdf:SPEC`, `phase:SPEC`, `cc:PATCH`, `cie:NAME`.
    pub files: Vec<PathBuf>,
    /// Measure the latency of a threshold change (level-4 EDF, analytic and RGL BRDFs, phase
    /// function, with the preview and the background exact pass running) and the resident
    /// set with the default data open, and exit without opening a window.
    #[arg(long)]
    pub measure_latency: bool,
}

/// Opens the window (or runs the latency measurement).
///
/// # Errors
/// When no window can be created (no display, no GPU adapter and no fallback).
pub fn run(a: Args) -> anyhow::Result<()> {
    if a.measure_latency {
        return latency::measure();
    }
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1280.0, 800.0])
            .with_min_inner_size([800.0, 500.0])
            .with_title("waverad inspector")
            .with_drag_and_drop(true),
        ..Default::default()
    };
    let files = a.files;
    eframe::run_native(
        "waverad inspector",
        options,
        Box::new(move |cc| Ok(Box::new(app::Inspector::new(cc, &files)))),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the window: {e}"))
}
