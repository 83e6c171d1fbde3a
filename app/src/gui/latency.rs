//! `waverad gui --measure-latency`: what a threshold change costs as a user has it, for the
//! four kinds the inspector shows at level 4 (the bundled luminaire's EDF, the default
//! analytic BRDF, a measured RGL BRDF when `../shared/data` is there, a monochrome phase
//! function), with the same jobs the window runs: the live compression and view data on
//! the job thread ([`compute_live`]), the exact pass in the background ([`refine`], one
//! [`Slot`] that a newer change cancels) and the progressive preview rendering beside them.
//!
//! Per quantity: a drag (20 thresholds from ×0.5 to ×3 of those a 64:1 target finds, each
//! change made as soon as the previous one is shown, while the refinements and the preview
//! run) gives the line `threshold change -> lobe + statistics: median, p95, max`; then five
//! settled changes give how long after a change the exact figures land. First, the resident
//! set with the default data (`DEFAULT_INPUTS`) open and compressed.

use std::sync::Arc;
use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

use super::jobs::{Priority, Slot};
use super::model::{
    DEFAULT_INPUTS, Kind, Outcome, Params, TargetMode, ViewDirs, compute, compute_live, load,
    refine,
};
use super::preview;

/// The target ratio whose thresholds the drag scales.
const BASE_RATIO: f64 = 64.0;

/// Median, nearest-rank 95th percentile and maximum of `v` (seconds), in milliseconds.
fn summary(v: &mut [f64]) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n.is_multiple_of(2) {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    } else {
        v[n / 2]
    };
    let p95 = v[((0.95 * n as f64).ceil() as usize).clamp(1, n) - 1];
    (median * 1e3, p95 * 1e3, v[n - 1] * 1e3)
}

/// A /proc/self/status field in MiB (Linux), or None.
fn status_mib(field: &str) -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(field))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// Runs the measurement (module docs) and prints it.
///
/// # Errors
/// An input that does not load.
pub fn measure() -> anyhow::Result<()> {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let rgl = format!("{root}/../shared/data/brdf/rgl/cc_ibiza_sunset_rgb.bsdf");
    // The resident set with the default data open, as the window holds it.
    let mut held = Vec::new();
    for input in DEFAULT_INPUTS {
        let path = if input.starts_with("assets/") {
            format!("{root}/{input}")
        } else {
            input.to_string()
        };
        let kind = super::app::guess_kind(&path);
        let p = Params::default_for(kind);
        let b = load(&path, &p)?;
        let o = compute(&b, &p, ViewDirs::default(), None)?;
        held.push((b, o));
    }
    match (status_mib("VmRSS:"), status_mib("VmHWM:")) {
        (Some(rss), Some(hwm)) => println!(
            "default data open ({} quantities at their default levels): resident set {:.0} MiB (peak {:.0} MiB while loading them)",
            held.len(),
            rss,
            hwm
        ),
        _ => println!("(no /proc/self/status: the resident set is not measured here)"),
    }
    drop(held);
    let mut cases = vec![
        (
            "EDF level 4 (assets/luminaires/waverad_downlight.ies, D65, 80 wavelengths)"
                .to_string(),
            format!("{root}/assets/luminaires/waverad_downlight.ies"),
            Kind::Edf,
        ),
        (
            "BRDF levels 4×4 (plastic:color=cc:red:ks=0.2:n=100, 80 wavelengths)".to_string(),
            "brdf:plastic:color=cc:red:ks=0.2:n=100".to_string(),
            Kind::Brdf,
        ),
    ];
    if std::path::Path::new(&rgl).is_file() {
        cases.push((
            "BRDF levels 4×4 (cc_ibiza_sunset_rgb.bsdf, RGL, RGB: 3 coordinates per pair)"
                .to_string(),
            rgl.clone(),
            Kind::Brdf,
        ));
    } else {
        println!("(skipped the RGL BRDF: {rgl} is absent)");
    }
    cases.push((
        "phase function levels 4×4 (hg:g=0.8, monochrome, sphere × sphere)".to_string(),
        "phase:hg:g=0.8".to_string(),
        Kind::Phase,
    ));
    for (label, input, kind) in cases {
        let mut p = Params::default_for(kind);
        p.level = 4;
        let t0 = Instant::now();
        let b = Arc::new(load(&input, &p)?);
        println!("{label}");
        println!(
            "  build (tabulate, basis search): {:.2} s",
            t0.elapsed().as_secs_f64()
        );
        let view = ViewDirs::default();
        // The drag's thresholds centre on a lossy setting for every kind (at the default
        // 16:1 the default plastic BRDF is lossless: about one coefficient in 36 of its table is
        // non-zero).
        p.ratio = BASE_RATIO;
        let t1 = Instant::now();
        let first = compute(&b, &p, view, None)?;
        println!(
            "  first compression at {BASE_RATIO}:1 (threshold index, exact pass, timing): {:.2} s, ratio {:.1}:1, e(L2) {:.3} %",
            t1.elapsed().as_secs_f64(),
            first.stats.ratio,
            first.stats.e_l2_percent
        );
        // The preview renders all along (a kind without one says so).
        let mut preview_slot: Slot<()> = Slot::background("preview", Priority::Preview, None);
        let (tx, rx) = channel();
        let previewed = preview::has_preview(b.kind);
        if previewed {
            let (pb, pp) = (b.clone(), first.packed.clone());
            preview_slot
                .request(move |ctx| preview::render(pb, pp, None, 100_000, "D65", ctx, &tx));
        } else {
            println!("  (no preview runs for this kind)");
        }
        let mut refine_slot: Slot<Outcome> = Slot::background("refine", Priority::Refine, None);
        let request_refine = |slot: &mut Slot<Outcome>, live: Outcome| {
            let b = b.clone();
            slot.request(move |ctx| {
                let r = refine(&b, &live, view)?;
                if ctx.cancelled() { None } else { Some(Ok(r)) }
            });
        };
        p.target = TargetMode::Thresholds;
        let base = first.params.eps.clone();
        let mut times = Vec::new();
        for i in 0..20 {
            let f = 0.5 * 6f64.powf(f64::from(i) / 19.0);
            p.eps = base.iter().map(|e| e * f).collect();
            let t = Instant::now();
            let o = compute_live(&b, &p, view, None)?;
            times.push(t.elapsed().as_secs_f64());
            let _ = refine_slot.poll();
            let _ = rx.try_iter().count();
            println!(
                "  change {:2}: eps ×{f:.2}: {:6.1} ms, ratio {:7.1}:1, e(L2) ≈ {:.3} %",
                i + 1,
                t.elapsed().as_secs_f64() * 1e3,
                o.stats.ratio,
                o.stats.e_l2_percent
            );
            request_refine(&mut refine_slot, o);
        }
        let (med, p95, max) = summary(&mut times);
        println!(
            "  threshold change -> lobe + statistics: median {med:.1} ms, p95 {p95:.1} ms, max {max:.1} ms"
        );
        // Settled changes: how long until the exact figures land.
        let mut lands = Vec::new();
        let mut exact = String::new();
        for i in 0..5 {
            let f = 0.7 + 0.4 * f64::from(i);
            p.eps = base.iter().map(|e| e * f).collect();
            let t = Instant::now();
            let o = compute_live(&b, &p, view, None)?;
            request_refine(&mut refine_slot, o);
            let done = loop {
                if let Some(r) = refine_slot.poll() {
                    break Some(r?);
                }
                if !refine_slot.busy() {
                    break None;
                }
                let _ = rx.try_iter().count();
                std::thread::sleep(Duration::from_millis(2));
            };
            if let Some(r) = done {
                lands.push(t.elapsed().as_secs_f64());
                exact = format!(
                    "e(L1) {:.3} %, e(L2) {:.3} %, reconstruction {:.2} µs",
                    r.stats.e_l1_percent, r.stats.e_l2_percent, r.stats.reconstruction_us
                );
            }
        }
        if lands.is_empty() {
            println!("  exact pass: nothing to refine (exact at once)");
        } else {
            let (med, _, max) = summary(&mut lands);
            println!(
                "  change -> exact e(L1), XYZ error and error map (background): median {med:.0} ms, max {max:.0} ms ({exact})"
            );
        }
        preview_slot.cancel();
        while preview_slot.busy() {
            let _ = preview_slot.poll();
            let _ = rx.try_iter().count();
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    Ok(())
}
