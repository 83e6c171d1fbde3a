//! `waverad render` (its options and scene loading; the path tracer's run in `path`, the
//! photon map's in `photon`) and `waverad pack` (`pack`).

pub mod pack;
pub mod path;
pub mod photon;

use std::path::PathBuf;
use std::sync::Arc;

use waverad::render::film::{heatmap_rgba, write_png};
use waverad::render::{RenderScene, ToneOperator};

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
    /// Wavelength grid START:END:STEP nm (default: the scene's `render.grid`). Photon
    /// spectra are stored on it.
    #[arg(long)]
    pub grid: Option<String>,
    /// Maximum path depth (Mitsuba's meaning; default: the scene's).
    #[arg(value_parser = clap::value_parser!(u32).range(1..=i64::from(crate::cli::args::MAX_DEPTH)), long)]
    pub max_depth: Option<u32>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Tone-mapped sRGB PNG.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// OpenEXR of CIE XYZ (a photon render writes one per rate, NAME_RATE.exr beside it).
    #[arg(long)]
    pub exr: Option<PathBuf>,
    /// Multi-channel spectral OpenEXR (Fichet et al. 2021 layout).
    #[arg(long)]
    pub exr_spectral: Option<PathBuf>,
    /// A reference XYZ OpenEXR: each pass (a photon render: each rate) prints its ΔE2000
    /// against it.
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
    /// Wavelet basis of the compressed photon spectra (see `waverad bases`), or `auto`: the
    /// basis and level whose reconstructions of a sample of the photons have the lowest XYZ
    /// error.
    #[arg(long, default_value = "sym4")]
    pub photon_basis: String,
    /// Decomposition levels of the photon spectra (clamped to the deepest the grid allows;
    /// `auto` chooses its own).
    #[arg(value_parser = clap::value_parser!(u32).range(1..=16), long, default_value_t = 4)]
    pub photon_level: u32,
    /// Which coefficients each photon keeps: `unbiased` samples them so that every stored
    /// spectrum equals the photon's on average (a gather then averages what each drops),
    /// `largest` keeps those of largest contribution.
    #[arg(long, default_value = "unbiased", value_parser = ["unbiased", "largest"])]
    pub photon_select: String,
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

/// Loads a scene, applying the size and grid overrides.
pub fn load_scene(
    path: &std::path::Path,
    width: Option<u32>,
    height: Option<u32>,
    grid: Option<&str>,
) -> anyhow::Result<RenderScene> {
    let mut loaded = waverad::io::scene::read(path, &waverad::io::Limits::default())?;
    if let Some(g) = grid {
        waverad::spectrum::WavelengthGrid::parse(g)
            .map_err(|e| anyhow::anyhow!("--grid {g}: {e}"))?;
        loaded.scene.render.grid = g.to_string();
    }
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

/// The `--reference` image (CIE XYZ EXR), checked to be the render's size; None without one.
pub fn read_reference(
    a: &RenderArgs,
    scene: &RenderScene,
) -> anyhow::Result<Option<Vec<[f64; 3]>>> {
    let Some(p) = &a.reference else {
        return Ok(None);
    };
    let (w, h, px) = waverad::render::film::read_exr_xyz(p)?;
    anyhow::ensure!(
        (w, h) == (scene.camera.width, scene.camera.height),
        "{}: the reference is {w}×{h}, the render {}×{}",
        p.display(),
        scene.camera.width,
        scene.camera.height
    );
    Ok(Some(px))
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

/// Runs `waverad render`: checks the outputs, loads the scene, then the chosen integrator.
pub fn render(a: RenderArgs) -> anyhow::Result<()> {
    check_outputs(&a)?;
    let scene = Arc::new(load_scene(&a.scene, a.width, a.height, a.grid.as_deref())?);
    match a.integrator {
        IntegratorArg::Photon => photon::run(&a, scene),
        IntegratorArg::Path => path::run(&a, scene),
    }
}
