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
    /// Measure the latency of a threshold change (level-4 EDF and BRDF) and exit, without
    /// opening a window.
    #[arg(long)]
    pub measure_latency: bool,
}

/// Opens the window (or runs the latency measurement).
///
/// # Errors
/// When no window can be created (no display, no GPU adapter and no fallback).
pub fn run(a: Args) -> anyhow::Result<()> {
    if a.measure_latency {
        return measure_latency();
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

/// Times what a threshold change costs (compression, statistics, lobe, error map, polar
/// curves and the spectrum at the picked direction: one background job) over 20 thresholds,
/// for the four kinds the inspector shows at level 4: the bundled luminaire's EDF, the
/// default analytic BRDF, a measured RGL BRDF (when `../shared/data` is there) and a
/// monochrome phase function.
fn measure_latency() -> anyhow::Result<()> {
    use model::{Kind, Params, TargetMode, ViewDirs, compute, load};
    let rgl = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/brdf/rgl/cc_ibiza_sunset_rgb.bsdf"
    );
    let mut cases = vec![
        (
            "EDF level 4 (assets/luminaires/waverad_downlight.ies, D65, 80 wavelengths)"
                .to_string(),
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../assets/luminaires/waverad_downlight.ies"
            )
            .to_string(),
            Kind::Edf,
        ),
        (
            "BRDF levels 4×4 (plastic:color=cc:red:ks=0.2:n=100, 80 wavelengths)".to_string(),
            "brdf:plastic:color=cc:red:ks=0.2:n=100".to_string(),
            Kind::Brdf,
        ),
    ];
    if std::path::Path::new(rgl).is_file() {
        cases.push((
            "BRDF levels 4×4 (cc_ibiza_sunset_rgb.bsdf, RGL, RGB: 3 coordinates per pair)"
                .to_string(),
            rgl.to_string(),
            Kind::Brdf,
        ));
    } else {
        println!("(skipped the RGL BRDF: {rgl} is absent)");
    }
    cases.push((
        "phase function level 4 × 4 (hg:g=0.8, monochrome, sphere × sphere)".to_string(),
        "phase:hg:g=0.8".to_string(),
        Kind::Phase,
    ));
    for (label, input, kind) in cases {
        let mut p = Params::default_for(kind);
        p.level = 4;
        let t0 = std::time::Instant::now();
        let b = load(&input, &p)?;
        println!("{label}");
        println!(
            "  build (tabulate, transform, basis search): {:.2} s",
            t0.elapsed().as_secs_f64()
        );
        let first = compute(&b, &p, ViewDirs::default(), None)?;
        p.target = TargetMode::Thresholds;
        let base = first.params.eps.clone();
        let mut times = Vec::new();
        // 20 thresholds from ×0.5 to ×3 of the first compression's, geometrically.
        for i in 0..20 {
            let f = 0.5 * 6f64.powf(i as f64 / 19.0);
            p.eps = base.iter().map(|e| e * f).collect();
            let t = std::time::Instant::now();
            let o = compute(&b, &p, ViewDirs::default(), None)?;
            let secs = t.elapsed().as_secs_f64();
            times.push(secs);
            println!(
                "  change {}: eps ×{f:.2}: {:.1} ms (compression {:.1} ms, reconstruction timing {} evals), ratio {:.1}:1, e(L2) {:.3} %",
                i + 1,
                secs * 1e3,
                o.stats.analysis_secs * 1e3,
                model::LIVE_TIMING_EVALS,
                o.stats.ratio,
                o.stats.e_l2_percent
            );
        }
        times.sort_by(f64::total_cmp);
        // Nearest rank: the 19th of 20.
        let p95 = times[((0.95 * times.len() as f64).ceil() as usize).clamp(1, times.len()) - 1];
        println!(
            "  threshold change -> lobe + statistics: median {:.1} ms, p95 {:.1} ms, max {:.1} ms",
            0.5 * (times[times.len() / 2 - 1] + times[times.len() / 2]) * 1e3,
            p95 * 1e3,
            times[times.len() - 1] * 1e3
        );
    }
    Ok(())
}
