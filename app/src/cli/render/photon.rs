//! `waverad render --integrator photon`: photon mapping with compressed photon spectra, one
//! render per compression rate, each compared with the uncompressed (0 %) map.

use std::sync::Arc;

use waverad::render::film::{image_delta_e, write_exr_xyz};
use waverad::render::photon::{PhotonOptions, Selection, SpectralCompression, ratio_report};
use waverad::render::{BsdfSampling, RenderScene, ToneMap};

use crate::cli::render::{RenderArgs, SamplingArg, write_heatmap};

/// `1.23×`, or `—` where the 0 % map was not among the rates printed.
fn times(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}×")
    } else {
        "—".into()
    }
}

pub fn run(a: &RenderArgs, scene: Arc<RenderScene>) -> anyhow::Result<()> {
    for (flag, given) in [
        ("--time", a.time.is_some()),
        ("--exr-spectral", a.exr_spectral.is_some()),
    ] {
        anyhow::ensure!(
            !given,
            "{flag}: not available with --integrator photon (it renders --spp samples per pixel once per --photon-ratio, in CIE XYZ)"
        );
    }
    let reference = crate::cli::render::read_reference(a, &scene)?;
    let options = PhotonOptions {
        photons: a.photons,
        k: a.k,
        spp: a.spp.unwrap_or(4).max(1),
        seed: a.seed,
        bsdf_sampling: match a.sampling {
            SamplingArg::Wavelet => BsdfSampling::Wavelet,
            SamplingArg::Cosine => BsdfSampling::Cosine,
        },
        max_depth: a.max_depth,
        compression: SpectralCompression {
            basis: a.photon_basis.clone(),
            level: a.photon_level as usize,
            selection: if a.photon_select == "largest" {
                Selection::Largest
            } else {
                Selection::Unbiased
            },
            ..SpectralCompression::default()
        },
        ..PhotonOptions::default()
    };
    let t0 = std::time::Instant::now();
    let rows = ratio_report(&scene, &options, &a.photon_ratio)?;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let dir = a
        .heatmap_dir
        .clone()
        .or_else(|| {
            a.out
                .as_ref()
                .and_then(|p| p.parent().map(|p| p.to_path_buf()))
        })
        .unwrap_or_else(|| ".".into());
    let stem = a
        .out
        .as_ref()
        .and_then(|p| p.file_stem())
        .map_or_else(|| "photon".into(), |s| s.to_string_lossy().into_owned());
    let dense = rows.iter().find(|r| r.ratio_percent == 0.0);
    println!(
        "{}: {w}×{h}, {} photons emitted, k = {}, {} spp ({:.1} s)",
        a.scene.display(),
        a.photons,
        a.k,
        options.spp,
        t0.elapsed().as_secs_f64()
    );
    println!(
        "| rate % | kept/photon | memory (bytes) | bytes/photon | vs reference | vs 0 % | gather s | vs 0 % | mean ΔE76 | max ΔE76 | mean ΔE2000 | max ΔE2000 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let tone = ToneMap {
        exposure_ev: a.exposure.unwrap_or(scene.exposure_ev),
        operator: a.tone,
    };
    let mut against = Vec::new();
    for r in &rows {
        let (mem_x, gather_x) = dense.map_or((f64::NAN, f64::NAN), |d| {
            (
                d.memory_bytes as f64 / r.memory_bytes.max(1) as f64,
                d.gather_seconds / r.gather_seconds.max(1e-12),
            )
        });
        println!(
            "| {:.0} | {} | {} | {:.1} | {:.2}× less | {} less | {:.4} | {} faster | {:.3} | {:.3} | {:.3} | {:.3} |",
            r.ratio_percent,
            r.kept_per_photon,
            r.memory_bytes,
            r.memory_bytes as f64 / r.photons_stored.max(1) as f64,
            r.memory_ratio,
            times(mem_x),
            r.gather_seconds,
            times(gather_x),
            r.mean_de76,
            r.max_de76,
            r.mean_de2000,
            r.max_de2000
        );
        let tag = format!("{:.0}", r.ratio_percent);
        if let Some(rf) = &reference {
            let d = image_delta_e(&r.xyz, rf);
            println!(
                "  against {}: mean ΔE2000 {:.3}, p99 {:.3}, max {:.3}",
                a.reference
                    .as_ref()
                    .map_or(String::new(), |p| p.display().to_string()),
                d.mean_2000,
                d.p99_2000,
                d.max_2000
            );
            against.push(serde_json::json!({"ratio_percent": r.ratio_percent, "reference": d}));
        }
        if let Some(p) = &a.exr {
            // One EXR per rate beside the path given: NAME_RATE.exr.
            let exr_stem = p
                .file_stem()
                .map_or_else(|| "photon".into(), |s| s.to_string_lossy());
            let exr = p.with_file_name(format!("{exr_stem}_{tag}.exr"));
            write_exr_xyz(&exr, w, h, &r.xyz)?;
            println!("  wrote {}", exr.display());
        }
        let png = dir.join(format!("{stem}_{tag}.png"));
        waverad::render::film::write_png(&png, w, h, &waverad::render::film::srgb8(&r.xyz, &tone))?;
        if r.ratio_percent > 0.0 {
            let heat = dir.join(format!("{stem}_{tag}_de2000.png"));
            write_heatmap(&heat, w, h, &r.per_pixel_de2000, 5.0)?;
            println!(
                "  wrote {} and {} (ΔE2000 0–5, magma)",
                png.display(),
                heat.display()
            );
        } else {
            println!("  wrote {}", png.display());
        }
    }
    if let Some(p) = &a.stats_json {
        let v = serde_json::json!({
            "scene": a.scene.display().to_string(),
            "integrator": "photon",
            "photons": a.photons,
            "k": a.k,
            "width": w,
            "height": h,
            "spp": options.spp,
            "photon": rows,
            "against_reference": against,
        });
        waverad::io::write_atomic(p, serde_json::to_string_pretty(&v)?.as_bytes())?;
    }
    Ok(())
}
