//! `waverad render` and `waverad pack`.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::Context;
use waverad::render::film::{
    heatmap_rgba, read_exr_xyz, write_exr_spectral, write_exr_xyz, write_png,
};
use waverad::render::{
    BsdfSampling, RenderOptions, RenderScene, Renderer, SpectralMode, ToneMap, ToneOperator,
    image_delta_e,
};

/// The integrator.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorArg {
    /// Spectral path tracing with NEE and MIS.
    Path,
    /// Spectral photon mapping with compressed photon spectra.
    Photon,
}

/// How paths carry wavelengths.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpectralArg {
    /// Hero wavelength with 3 stratified companions (pbrt-v4).
    Hero,
    /// Every grid wavelength.
    Full,
}

/// How glossy BRDFs are sampled.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SamplingArg {
    /// Through the wavelet hierarchy.
    Wavelet,
    /// Cosine-weighted.
    Cosine,
}

/// Options of `waverad render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// The scene file (JSON).
    pub scene: PathBuf,
    /// The integrator.
    #[arg(long, value_enum, default_value_t = IntegratorArg::Path)]
    pub integrator: IntegratorArg,
    /// Samples per pixel (default: the scene's).
    #[arg(value_parser = clap::value_parser!(u32).range(1..=i64::from(crate::cli::args::MAX_SPP)), long)]
    pub spp: Option<u32>,
    /// Stop after this many seconds instead (at a pass boundary).
    #[arg(value_parser = crate::cli::args::positive, long)]
    pub time: Option<f64>,
    /// Samples per pixel per pass (progressive passes).
    #[arg(value_parser = clap::value_parser!(u32).range(1..=1024), long, default_value_t = 4)]
    pub pass_spp: u32,
    /// How paths carry wavelengths.
    #[arg(long, value_enum, default_value_t = SpectralArg::Hero)]
    pub spectral: SpectralArg,
    /// How glossy BRDFs are sampled.
    #[arg(long, value_enum, default_value_t = SamplingArg::Wavelet)]
    pub sampling: SamplingArg,
    /// Image width (default: the scene's).
    #[arg(value_parser = clap::value_parser!(u32).range(1..=i64::from(crate::cli::args::MAX_IMAGE_SIDE)), long)]
    pub width: Option<u32>,
    /// Image height (default: the scene's).
    #[arg(value_parser = clap::value_parser!(u32).range(1..=i64::from(crate::cli::args::MAX_IMAGE_SIDE)), long)]
    pub height: Option<u32>,
    /// Maximum path depth (Mitsuba's meaning; default: the scene's).
    #[arg(value_parser = clap::value_parser!(u32).range(1..=i64::from(crate::cli::args::MAX_DEPTH)), long)]
    pub max_depth: Option<u32>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Tone-mapped sRGB PNG.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// OpenEXR of CIE XYZ.
    #[arg(long)]
    pub exr: Option<PathBuf>,
    /// Multi-channel spectral OpenEXR (Fichet et al. 2021 layout).
    #[arg(long)]
    pub exr_spectral: Option<PathBuf>,
    /// A reference XYZ OpenEXR: each pass prints its ΔE2000 against it.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Exposure in stops for the PNG (default: the scene's `render.exposure_ev`).
    #[arg(value_parser = crate::cli::args::finite, long, allow_hyphen_values = true)]
    pub exposure: Option<f64>,
    /// Tone-mapping operator: clamp, reinhard or aces.
    #[arg(long, default_value = "aces", value_parser = parse_tone)]
    pub tone: ToneOperator,
    /// Write statistics (passes, throughput, ΔE, photon table) as JSON.
    #[arg(long)]
    pub stats_json: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Photons to emit (photon integrator).
    #[arg(value_parser = crate::cli::args::usize_in(0, crate::cli::args::MAX_PHOTONS), long, default_value_t = 100_000)]
    pub photons: usize,
    /// Photon spectrum compression rates in percent, each rendered and compared with 0.
    #[arg(value_parser = crate::cli::args::rate_percent, long, value_delimiter = ',', default_value = "0")]
    pub photon_ratio: Vec<f64>,
    /// Photons gathered per estimate.
    #[arg(value_parser = crate::cli::args::usize_in(1, crate::cli::args::MAX_K), long, default_value_t = 500)]
    pub k: usize,
    /// Directory for the photon ΔE heatmaps (default: beside --out, or the current one).
    #[arg(long)]
    pub heatmap_dir: Option<PathBuf>,
}

fn parse_tone(s: &str) -> Result<ToneOperator, String> {
    ToneOperator::parse(s)
        .ok_or_else(|| format!("unknown tone operator '{s}' (clamp, reinhard, aces)"))
}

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

/// Loads a scene, applying the size override.
pub fn load_scene(
    path: &std::path::Path,
    width: Option<u32>,
    height: Option<u32>,
) -> anyhow::Result<RenderScene> {
    let mut loaded = waverad::io::scene::read(path, &waverad::io::Limits::default())?;
    if let Some(w) = width {
        loaded.scene.render.width = w;
    }
    if let Some(h) = height {
        loaded.scene.render.height = h;
    }
    Ok(RenderScene::build(&loaded, &Default::default())?)
}

/// Refuses, before anything is rendered, an output that could not be written afterwards: a
/// path that is a directory, or one whose directory does not exist.
fn check_outputs(a: &RenderArgs) -> anyhow::Result<()> {
    let files = [
        ("--out", &a.out),
        ("--exr", &a.exr),
        ("--exr-spectral", &a.exr_spectral),
        ("--stats-json", &a.stats_json),
    ];
    for (flag, p) in files {
        let Some(p) = p else { continue };
        anyhow::ensure!(
            !p.is_dir(),
            "{flag} {}: is a directory (expected a file to write)",
            p.display()
        );
        let dir = p
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(std::path::Path::new("."));
        anyhow::ensure!(
            dir.is_dir(),
            "{flag} {}: the directory {} does not exist",
            p.display(),
            dir.display()
        );
    }
    if let Some(d) = &a.heatmap_dir {
        anyhow::ensure!(
            d.is_dir(),
            "--heatmap-dir {}: not an existing directory",
            d.display()
        );
    }
    Ok(())
}

pub fn render(a: RenderArgs) -> anyhow::Result<()> {
    check_outputs(&a)?;
    let scene = Arc::new(load_scene(&a.scene, a.width, a.height)?);
    if a.integrator == IntegratorArg::Photon {
        return super::render_photon::run(&a, scene);
    }
    let reference = match &a.reference {
        Some(p) => {
            let (w, h, px) = read_exr_xyz(p)?;
            anyhow::ensure!(
                (w, h) == (scene.camera.width, scene.camera.height),
                "{}: the reference is {w}×{h}, the render {}×{}",
                p.display(),
                scene.camera.width,
                scene.camera.height
            );
            Some(px)
        }
        None => None,
    };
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
    };
    let spp = a.spp.unwrap_or(scene.spp).max(1);
    let mut r = Renderer::new(scene.clone(), options);
    let cancel = AtomicBool::new(false);
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        super::progress_bar(spp as usize)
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

/// Writes a ΔE heatmap PNG (0 to `max` ΔE2000).
pub fn write_heatmap(
    path: &std::path::Path,
    w: u32,
    h: u32,
    de: &[f64],
    max: f64,
) -> anyhow::Result<()> {
    write_png(path, w, h, &heatmap_rgba(de, max))?;
    Ok(())
}

/// Options of `waverad pack`.
#[derive(clap::Args, Debug)]
pub struct PackArgs {
    /// The scene file (JSON).
    pub scene: PathBuf,
    /// Output directory.
    #[arg(short, long)]
    pub out: PathBuf,
}

pub fn pack(a: PackArgs) -> anyhow::Result<()> {
    let report = waverad::render::pack::pack(&a.scene, &a.out)?;
    print!("{}", report.text());
    Ok(())
}
