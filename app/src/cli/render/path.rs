//! `waverad render --integrator path`: progressive spectral path tracing, pass by pass, with
//! the error against a reference after each pass.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::Context;
use waverad::render::film::{write_exr_spectral, write_exr_xyz, write_png};
use waverad::render::{
    BsdfSampling, RenderOptions, RenderScene, Renderer, SpectralMode, ToneMap, image_delta_e,
};

use super::{RenderArgs, SamplingArg, SpectralArg};

/// One row of the error-against-time curve.
#[derive(serde::Serialize)]
struct PassRow {
    pass: usize,
    spp: u32,
    elapsed_s: f64,
    paths_per_second: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    mean_de2000: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    mean_de76: Option<f64>,
}

#[derive(serde::Serialize)]
struct Stats {
    scene: String,
    integrator: String,
    spectral: String,
    sampling: String,
    width: u32,
    height: u32,
    spp: u32,
    seconds: f64,
    build_seconds: f64,
    paths_per_second: f64,
    passes: Vec<PassRow>,
    #[serde(skip_serializing_if = "Option::is_none")]
    reference: Option<waverad::render::DeltaEStats>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    photon: Vec<serde_json::Value>,
}

pub fn run(a: &RenderArgs, scene: Arc<RenderScene>) -> anyhow::Result<()> {
    let reference = crate::cli::render::read_reference(a, &scene)?;
    let options = RenderOptions {
        spectral: match a.spectral {
            SpectralArg::Hero => SpectralMode::Hero,
            SpectralArg::Full => SpectralMode::Full,
        },
        bsdf_sampling: match a.sampling {
            SamplingArg::Wavelet => BsdfSampling::Wavelet,
            SamplingArg::Cosine => BsdfSampling::Cosine,
        },
        seed: a.seed,
        max_depth: a.max_depth,
        keep_spectral: a.exr_spectral.is_some(),
        nee: true,
        equiangular: true,
    };
    let spp = a.spp.unwrap_or(scene.spp).max(1);
    let mut r = Renderer::new(scene.clone(), options);
    let cancel = AtomicBool::new(false);
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        crate::cli::progress_bar(spp as usize)
    };
    let t0 = Instant::now();
    let mut rows = Vec::new();
    let mut rendered = 0u32;
    loop {
        // With --time, passes go on past the scene's spp.
        let remaining = spp.saturating_sub(rendered);
        if remaining == 0 && a.time.is_none() {
            break;
        }
        if let Some(t) = a.time
            && t0.elapsed().as_secs_f64() >= t
        {
            break;
        }
        let n = if a.time.is_some() {
            a.pass_spp.max(1)
        } else {
            remaining.min(a.pass_spp.max(1))
        };
        let info = r.pass(n, &cancel);
        rendered = rendered.saturating_add(n);
        let elapsed = t0.elapsed().as_secs_f64();
        let de = reference
            .as_ref()
            .map(|rf| image_delta_e(&r.film().mean_xyz(), rf));
        if let Some(d) = &de {
            let say = |line: String| {
                if a.quiet {
                } else if bar.is_hidden() {
                    println!("{line}");
                } else {
                    bar.println(line);
                }
            };
            say(format!(
                "pass {:>3}: {:>5} spp  {:>8.2} s  mean ΔE2000 {:.3}  mean ΔE76 {:.3}",
                rows.len() + 1,
                info.total_spp,
                elapsed,
                d.mean_2000,
                d.mean_76
            ));
        }
        rows.push(PassRow {
            pass: rows.len() + 1,
            spp: info.total_spp,
            elapsed_s: elapsed,
            paths_per_second: info.paths as f64 / info.seconds.max(1e-12),
            mean_de2000: de.as_ref().map(|d| d.mean_2000),
            mean_de76: de.as_ref().map(|d| d.mean_76),
        });
        bar.set_length(u64::from(spp.max(rendered)));
        bar.set_position(u64::from(rendered));
        if a.time.is_none() && rendered >= spp {
            break;
        }
    }
    bar.finish_and_clear();
    let seconds = t0.elapsed().as_secs_f64();
    let film = r.film();
    let (w, h) = (film.width, film.height);
    let paths = f64::from(w) * f64::from(h) * f64::from(film.spp);
    let xyz = film.mean_xyz();
    let tone = ToneMap {
        exposure_ev: a.exposure.unwrap_or(scene.exposure_ev),
        operator: a.tone,
    };
    if let Some(p) = &a.out {
        write_png(p, w, h, &film.srgb8(&tone))?;
    }
    if let Some(p) = &a.exr {
        write_exr_xyz(p, w, h, &xyz)?;
    }
    if let Some(p) = &a.exr_spectral {
        let s = film.mean_spectral().context("spectral film not kept")?;
        write_exr_spectral(p, w, h, film.grid(), &s, &xyz)?;
    }
    let final_de = reference.as_ref().map(|rf| image_delta_e(&xyz, rf));
    if !a.quiet {
        println!(
            "{}: {w}×{h}, {} spp, {} spectral, {} sampling: {:.2} s ({:.3} M paths/s; scene built in {:.2} s)",
            a.scene.display(),
            film.spp,
            match a.spectral {
                SpectralArg::Hero => "hero",
                SpectralArg::Full => "full",
            },
            match a.sampling {
                SamplingArg::Wavelet => "wavelet",
                SamplingArg::Cosine => "cosine",
            },
            seconds,
            paths / seconds / 1e6,
            scene.build_seconds
        );
        if let Some(d) = &final_de {
            println!(
                "against {}: ΔE2000 mean {:.3}, p99 {:.3}, max {:.3}; ΔE76 mean {:.3}, max {:.3}",
                a.reference
                    .as_ref()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default(),
                d.mean_2000,
                d.p99_2000,
                d.max_2000,
                d.mean_76,
                d.max_76
            );
        }
    }
    if let Some(p) = &a.stats_json {
        let stats = Stats {
            scene: a.scene.display().to_string(),
            integrator: "path".into(),
            spectral: format!("{:?}", a.spectral).to_lowercase(),
            sampling: format!("{:?}", a.sampling).to_lowercase(),
            width: w,
            height: h,
            spp: film.spp,
            seconds,
            build_seconds: scene.build_seconds,
            paths_per_second: paths / seconds,
            passes: rows,
            reference: final_de,
            photon: Vec::new(),
        };
        waverad::io::write_atomic(p, serde_json::to_string_pretty(&stats)?.as_bytes())?;
    }
    Ok(())
}
