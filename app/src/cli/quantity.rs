//! `waverad compress`, `waverad eval` and `waverad info` for directional quantities and assets.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use glam::DVec3;
use waverad::quantity::asset::{self, Asset};
use waverad::quantity::job::{self, CompressJob, JobKind, Progress};
use waverad::quantity::pipeline::{BuiltBrdf, BuiltPhase, CompressionTarget, build_phase};
use waverad::quantity::sphere_basis::SphereChoice;
use waverad::spectrum::WavelengthGrid;
use waverad::wavelet::Mode;
use waverad::wavelet::nested::ThresholdMode;

/// What is being compressed.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum KindWord {
    /// A spectral BRDF (analytic specification or measured file).
    Brdf,
    /// A phase function (monochrome, sphere × sphere).
    Phase,
    /// A spectral emission distribution.
    Edf,
    /// A spectrum.
    Spectrum,
}

/// Options of `waverad compress`.
#[derive(clap::Args, Debug)]
pub struct CompressArgs {
    /// A file or an analytic specification: BRDFs `lambert[:albedo=X]`, `plastic[:color=X][:ks=K][:n=N]`,
    /// `ward[:color=X][:rs=R][:ax=A][:ay=B]`, `ggx:copper|gold[:alpha=A]`, `velvet[:color=X][:r=R]`,
    /// `retro[:color=X][:n=N]` (X a number, `cc:PATCH` or `cie:NAME`); phase functions `rayleigh`,
    /// `hg:g=G`, `dhg:g1=A:g2=B:w=W`, `schlick:g=G`, `cornette:g=G`, `hazy`, `murky`,
    /// `mie:radius=1um:n=1.33[:k=0]:lambda=550nm[:medium=1]`, `table:PATH`; spectra as for
    /// `waverad spectrum compress`.
    input: String,
    /// What the input is.
    #[arg(long, value_enum)]
    kind: KindWord,
    /// Subdivision level of the (outgoing / only) directional space.
    #[arg(value_parser = crate::cli::args::usize_in(0, crate::cli::args::MAX_LEVEL), long, default_value_t = 4)]
    level: usize,
    /// Subdivision level of the incoming directions (BRDF, phase; default: --level).
    #[arg(value_parser = crate::cli::args::usize_in(0, crate::cli::args::MAX_LEVEL), long)]
    level_in: Option<usize>,
    /// Wavelength grid, START:END:STEP nm.
    #[arg(long, default_value = "380:775:5", value_parser = crate::cli::args::grid())]
    grid: WavelengthGrid,
    /// Target compression ratio (initial / kept), met within 1 %.
    #[arg(value_parser = crate::cli::args::ratio, long, conflicts_with = "error")]
    ratio: Option<f64>,
    /// Target e(L2) in percent.
    #[arg(value_parser = crate::cli::args::error_percent, long)]
    error: Option<f64>,
    /// Relative threshold of the incoming-direction space.
    #[arg(value_parser = crate::cli::args::threshold, long)]
    eps_in: Option<f64>,
    /// Relative threshold of the outgoing-direction space (the only one for an EDF).
    #[arg(value_parser = crate::cli::args::threshold, long)]
    eps_out: Option<f64>,
    /// Relative threshold of the spectral space.
    #[arg(value_parser = crate::cli::args::threshold, long)]
    eps_spec: Option<f64>,
    /// Adaptive local thresholds ε·d, d the range of each coefficient function.
    #[arg(long, overrides_with = "no_adaptive")]
    adaptive: bool,
    /// Thresholds relative to the whole quantity's range (the default).
    #[arg(long)]
    no_adaptive: bool,
    /// Generic (nested) thresholding (default).
    #[arg(long, overrides_with = "global")]
    generic: bool,
    /// One global threshold on the innermost coefficients, for comparison.
    #[arg(long)]
    global: bool,
    /// Spectral basis: `auto` or a name.
    #[arg(long, default_value = "auto")]
    basis: String,
    /// What the `auto` basis search of a spectrum (--kind spectrum) minimises: e(L2), the XYZ
    /// error, or ΔE2000.
    #[arg(long, value_enum, default_value_t = crate::cli::spectrum::CriterionArg::L2)]
    criterion: crate::cli::spectrum::CriterionArg,
    /// The light a reflectance's colour is judged under (--kind spectrum; a shipped CIE
    /// illuminant).
    #[arg(long, default_value = "D65")]
    illuminant: String,
    /// The SPD assumed for a luminaire (--kind edf): a CIE illuminant (`D65`, `A`, `F11` …),
    /// a blackbody (`3000K`) or a spectrum file.
    #[arg(long, default_value = "D65")]
    spd: String,
    /// Spherical basis of an EDF's directional space (--kind edf): `haar` (triangles),
    /// `linear` or `butterfly` (lifted vertex wavelets one level finer, judged on the same
    /// triangles), `auto` (the most accurate of the three at the target) or `auto-per-us`
    /// (the most accuracy per µs of evaluation).
    #[arg(long, default_value = "haar", value_parser = parse_sphere_basis)]
    sphere_basis: SphereChoice,
    /// Store a monochrome phase function (`hg:g=G`, `hazy`, `murky`, …; --kind phase) in the
    /// μ-only form of isotropic media, the same at every wavelength of --grid, instead of
    /// sphere × sphere (spectral Mie, `fog`, `cloud`, `smie:…`, always takes the μ-only form).
    #[arg(long)]
    mu_only: bool,
    /// Angular level of a μ-only phase function (`fog`, `cloud`, `smie:…`): 2^L cells
    /// uniform in θ.
    #[arg(value_parser = crate::cli::args::usize_in(1, 14), long, default_value_t = waverad::quantity::phase_mu::DEFAULT_ANGLE_LEVEL)]
    angle_level: usize,
    /// Basis of a μ-only phase function's angular space.
    #[arg(long, default_value = "db2")]
    angle_basis: String,
    /// Extension mode of that angular space.
    #[arg(long, value_parser = crate::cli::parse_mode, default_value = "periodization")]
    angle_mode: Mode,
    /// Spectral boundary mode (with a named basis).
    #[arg(long, value_parser = crate::cli::parse_mode, default_value = "periodization")]
    mode: Mode,
    /// Evaluations timed for eval_us (0: no timing, eval_us is reported as NaN).
    #[arg(value_parser = crate::cli::args::usize_in(0, crate::cli::args::MAX_COUNT), long, default_value_t = 1_000_000)]
    timing_evals: usize,
    /// Random direction pairs for the errors against the source itself (BRDFs; 0: none).
    #[arg(value_parser = crate::cli::args::usize_in(0, crate::cli::args::MAX_SOURCE_SAMPLES), long, default_value_t = 100_000)]
    source_samples: usize,
    /// Output asset (.wvr).
    #[arg(short = 'o', long)]
    output: Option<PathBuf>,
    /// Write a JSON metadata sidecar (OUT.json) beside the asset.
    #[arg(long)]
    sidecar: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub use waverad::quantity::job::Report;

fn parse_sphere_basis(s: &str) -> Result<SphereChoice, String> {
    s.parse()
}

/// The target from the command line.
pub fn target(
    ratio: Option<f64>,
    error: Option<f64>,
    any_eps: bool,
) -> anyhow::Result<CompressionTarget> {
    Ok(match (ratio, error) {
        // The parsers refused ratios below 1 and errors outside [0, 100] (`cli::args`).
        (Some(r), _) => CompressionTarget::Ratio(r),
        (_, Some(e)) => CompressionTarget::ErrorL2Percent(e),
        _ if any_eps => CompressionTarget::Thresholds,
        _ => CompressionTarget::Ratio(32.0),
    })
}

/// Builds a BRDF from an input: a measured file (.bsdf, MERL .binary) or an analytic
/// specification.
pub fn build_brdf(
    input: &str,
    grid: WavelengthGrid,
    level_in: usize,
    level_out: usize,
    basis: &str,
    mode: Mode,
) -> anyhow::Result<BuiltBrdf> {
    Ok(waverad::quantity::pipeline::build_brdf(
        input, grid, level_in, level_out, basis, mode,
    )?)
}

/// Builds a phase function from its specification.
pub fn build_phase_fn(input: &str, level: usize) -> anyhow::Result<BuiltPhase> {
    let p = waverad::phase::PhaseFunction::parse(input)?;
    waverad::quantity::pipeline::check_phase_table_size(level)?;
    Ok(build_phase(input.to_string(), move |mu| p.eval(mu), level))
}

/// The job `waverad compress` runs for its arguments (every kind but spectra).
fn job_of(a: &CompressArgs, tgt: CompressionTarget) -> CompressJob {
    let kind = match a.kind {
        KindWord::Brdf => JobKind::Brdf,
        KindWord::Phase => JobKind::Phase,
        KindWord::Edf | KindWord::Spectrum => JobKind::Edf,
    };
    let mut j = CompressJob::new(&a.input, kind);
    j.level = a.level;
    j.level_in = a.level_in;
    j.grid = a.grid;
    j.target = tgt;
    j.eps_in = a.eps_in;
    j.eps_out = a.eps_out;
    j.eps_spec = a.eps_spec;
    j.adaptive = a.adaptive && !a.no_adaptive;
    j.mode = if a.global {
        ThresholdMode::Global
    } else {
        ThresholdMode::Generic
    };
    j.generic_requested = a.generic;
    j.basis = a.basis.clone();
    j.spectral_mode = a.mode;
    j.spd = a.spd.clone();
    j.sphere_basis = a.sphere_basis;
    j.mu_only = a.mu_only;
    j.angle_level = a.angle_level;
    j.angle_basis = a.angle_basis.clone();
    j.angle_mode = a.angle_mode;
    j.timing_evals = a.timing_evals;
    j.source_samples = a.source_samples;
    j.settings_text = std::env::args().collect::<Vec<_>>().join(" ");
    j
}

/// The job's stages as spinners on stderr ([`crate::cli::Stage`]).
#[derive(Default)]
struct Stages(Option<crate::cli::Stage>);

impl Progress for Stages {
    fn stage(&mut self, name: &str) {
        self.done();
        self.0 = Some(crate::cli::Stage::start(name));
    }
    fn done(&mut self) {
        if let Some(s) = self.0.take() {
            s.done();
        }
    }
}

fn save(path: &Path, bytes: &[u8], sidecar: bool) -> anyhow::Result<()> {
    asset::write(path, bytes)?;
    if sidecar {
        let (header, _) = asset::parse_container(bytes, &path.display().to_string())?;
        let side = PathBuf::from(format!("{}.json", path.display()));
        waverad::io::write_atomic(&side, serde_json::to_string_pretty(&header)?.as_bytes())?;
    }
    Ok(())
}

fn print_report(r: &Report) {
    println!(
        "{} ({}, levels {:?}{})",
        r.input,
        r.kind,
        r.levels,
        r.spectral_basis
            .as_ref()
            .map(|b| format!(", spectra {b}"))
            .unwrap_or_default()
    );
    println!(
        "  thresholds  {:?} ({}, {})",
        r.eps,
        if r.adaptive {
            "adaptive"
        } else {
            "non-adaptive"
        },
        match r.mode {
            ThresholdMode::Generic => "generic",
            ThresholdMode::Global => "global",
        }
    );
    println!(
        "  kept        {} of {} coefficients, ratio {:.2}:1, {} bytes",
        r.kept, r.initial, r.ratio, r.bytes
    );
    if let Some(rs) = r.ratio_samples {
        println!(
            "  ratio       {rs:.2}:1 against the table expanded to the grid's wavelengths (an \
             RGB source: the table holds 3 coordinates per leaf pair)"
        );
    }
    if r.sphere_bases.iter().any(|b| b != "haar") || !r.sphere_candidates.is_empty() {
        println!("  directions  {} basis", r.sphere_bases.join(" × "));
        for c in &r.sphere_candidates {
            println!(
                "    tried {:<9} kept {:>7}, ratio {:>7.2}:1, e(L1) {:.4} %, e(L2) {:.4} %{}",
                c.basis,
                c.kept,
                c.ratio,
                c.e_l1_percent,
                c.e_l2_percent,
                if c.eval_us.is_nan() {
                    String::new()
                } else {
                    format!(", {:.2} µs per evaluation", c.eval_us)
                }
            );
        }
    }
    println!("  e(L1)       {:.4} % (against the table)", r.e_l1_percent);
    println!("  e(L2)       {:.4} % (against the table)", r.e_l2_percent);
    if let Some(c) = r.e_l2_coeff_percent {
        println!(
            "  e(L2) coeff {c:.4} % before the clamp and albedo scale ({})",
            if r.e_l2_coeff_exact {
                "exact: orthonormal basis"
            } else {
                "estimate: non-orthonormal spectral basis"
            }
        );
    }
    if let Some(e) = &r.asset_errors {
        println!(
            "  asset       e(L1) {:.4} % e(L2) {:.4} % against the table, as written (quantised)",
            e.e_l1_percent, e.e_l2_percent
        );
    }
    if let Some(s) = &r.against_source {
        println!(
            "  vs source   table e(L1) {:.3} % e(L2) {:.3} %; compressed e(L1) {:.3} % e(L2) {:.3} % ({} random pairs)",
            s.table.e_l1_percent,
            s.table.e_l2_percent,
            s.compressed.e_l1_percent,
            s.compressed.e_l2_percent,
            s.samples
        );
        println!(
            "  vs source   cos θi·cos θo weighted: table e(L1) {:.3} % e(L2) {:.3} %; compressed e(L1) {:.3} % e(L2) {:.3} %",
            s.table_cos.e_l1_percent,
            s.table_cos.e_l2_percent,
            s.compressed_cos.e_l1_percent,
            s.compressed_cos.e_l2_percent
        );
    }
    println!(
        "  times       tabulate {:.3} s, transform {:.3} s, compress {:.3} s, eval {:.3} µs",
        r.tabulate_secs, r.transform_secs, r.analysis_secs, r.eval_us
    );
    if r.validity_scale < 1.0 {
        println!(
            "  validity    scaled by {:.6} to keep the albedo within the input's",
            r.validity_scale
        );
    }
}

pub fn compress(a: CompressArgs) -> anyhow::Result<()> {
    let any_eps = a.eps_in.is_some() || a.eps_out.is_some() || a.eps_spec.is_some();
    let tgt = target(a.ratio, a.error, any_eps)?;
    if a.kind == KindWord::Spectrum {
        let options =
            waverad::quantity::spectrum::SearchOptions::new(a.criterion.into(), &a.illuminant)
                .map_err(anyhow::Error::msg)?;
        return crate::cli::spectrum::compress_to_asset(
            &a.input,
            a.grid,
            crate::cli::spectrum::target_of(None, a.ratio, a.error)?,
            &a.basis,
            &options,
            a.output.as_deref(),
            a.json,
        );
    }
    let (report, bytes) = job::run(&job_of(&a, tgt), &mut Stages::default())?;
    if let Some(out) = &a.output {
        save(out, &bytes, a.sidecar).with_context(|| format!("writing {}", out.display()))?;
    }
    if let CompressionTarget::Ratio(r) = tgt
        && (report.ratio - r).abs() > 0.01 * r
    {
        eprintln!(
            "note: target {r}:1 not met within 1 %: got {:.2}:1 ({} kept); the closest the coefficient counts allow{}",
            report.ratio,
            report.kept,
            if report.ratio > r {
                " (the non-zero coefficients alone already give a higher ratio)"
            } else {
                ""
            }
        );
    }
    if a.json {
        return crate::cli::print_json(&report);
    }
    print_report(&report);
    if let Some(out) = &a.output {
        println!("  written     {} ({} bytes)", out.display(), bytes.len());
    }
    Ok(())
}

/// Options of `waverad eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// A waverad asset (.wvr).
    asset: PathBuf,
    /// Incoming direction (BRDF, phase) or the direction (EDF): THETA,PHI in degrees.
    #[arg(long, value_parser = parse_angles)]
    wi: Option<DVec3>,
    /// Outgoing direction THETA,PHI in degrees (BRDF, phase).
    #[arg(long, value_parser = parse_angles)]
    wo: Option<DVec3>,
    /// Scattering cosine μ = ωi·ωo (μ-only phase functions; 1 = forward).
    #[arg(long, allow_negative_numbers = true, value_parser = parse_cosine)]
    mu: Option<f64>,
    /// Only this wavelength (nm, the nearest grid sample).
    #[arg(value_parser = crate::cli::args::positive, long)]
    lambda: Option<f64>,
}

fn parse_cosine(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if (-1.0..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("'{s}' is not a cosine in [-1, 1]")),
    }
}

/// Parses THETA,PHI in degrees into a unit direction.
pub fn parse_angles_arg(s: &str) -> Result<DVec3, String> {
    parse_angles(s)
}

fn parse_angles(s: &str) -> Result<DVec3, String> {
    let (t, p) = s
        .split_once(',')
        .ok_or_else(|| format!("'{s}' is not THETA,PHI in degrees"))?;
    let t: f64 = t
        .trim()
        .parse()
        .map_err(|_| format!("'{t}' is not a number"))?;
    let p: f64 = p
        .trim()
        .parse()
        .map_err(|_| format!("'{p}' is not a number"))?;
    if !(0.0..=180.0).contains(&t) || !p.is_finite() {
        return Err(format!("theta {t} must be within 0..180 degrees"));
    }
    let (t, p) = (t.to_radians(), p.to_radians());
    Ok(DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos()))
}

pub fn eval(a: EvalArgs) -> anyhow::Result<()> {
    let (header, asset) = asset::read(&a.asset, &waverad::io::Limits::for_assets())?;
    let dirs: Vec<DVec3> = match header.directional.len() {
        0 => vec![],
        1 => vec![a.wi.context("this asset has one directional space: give --wi THETA,PHI")?],
        _ => vec![
            a.wi.context("this asset is a function of two directions: give --wi THETA,PHI")?,
            a.wo.context("this asset is a function of two directions: give --wo THETA,PHI")?,
        ],
    };
    let (values, grid) = match &asset {
        Asset::Spectrum(s) => (s.reconstruct(), Some(s.grid)),
        Asset::Spectral(c) => {
            let mut out = vec![0.0; c.value_len()];
            let mut sc = c.scratch();
            c.eval_with_scratch(&dirs, &mut out, &mut sc);
            (out, header.grid)
        }
        Asset::Mono(c) => {
            let mut out = vec![0.0; 1];
            let mut sc = c.scratch();
            c.eval_with_scratch(&dirs, &mut out, &mut sc);
            (out, None)
        }
        Asset::PhaseMu(c) => {
            let mu = match (a.mu, a.wi, a.wo) {
                (Some(mu), _, _) => mu,
                (None, Some(wi), Some(wo)) => wi.dot(wo),
                _ => bail!(
                    "this asset is a phase function of the scattering cosine: give --mu M (or --wi and --wo)"
                ),
            };
            (c.eval(mu), Some(c.grid))
        }
    };
    match (grid, a.lambda) {
        (Some(g), Some(l)) => {
            let (lo, hi) = (g.start_nm, g.wavelength(g.len - 1));
            anyhow::ensure!(
                l >= lo - 0.5 * g.step_nm && l <= hi + 0.5 * g.step_nm,
                "--lambda {l}: outside the asset's grid {lo}…{hi} nm (step {} nm)",
                g.step_nm
            );
            let i = g.nearest(l);
            println!("{},{}", g.wavelength(i), values[i]);
        }
        (Some(g), None) => {
            println!("wavelength_nm,value");
            for (i, v) in values.iter().enumerate() {
                println!("{},{v}", g.wavelength(i));
            }
        }
        (None, _) => println!("{}", values[0]),
    }
    Ok(())
}

/// Options of `waverad info` for assets.
#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// A waverad asset (.wvr) or an IES file.
    file: PathBuf,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn info(a: InfoArgs) -> anyhow::Result<()> {
    if a.file
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("ies"))
    {
        return crate::cli::luminaire::info(&a.file, a.json);
    }
    let header = asset::read_header(&a.file, &waverad::io::Limits::for_assets())?;
    if a.json {
        return crate::cli::print_json(&header);
    }
    let size = std::fs::metadata(&a.file)?.len();
    println!(
        "{} (waverad asset v{}, {size} bytes)",
        a.file.display(),
        asset::VERSION
    );
    println!("  kind        {}", header.kind);
    if let Some(g) = header.grid {
        println!("  grid        {g} ({} samples)", g.len);
    }
    if let Some(s) = &header.spectral {
        println!("  spectral    {} {} level {}", s.basis, s.mode, s.level);
    }
    for (i, d) in header.directional.iter().enumerate() {
        println!("  space {i}     {:?} level {}", d.domain, d.level);
    }
    if let Some(st) = &header.settings {
        println!(
            "  thresholds  {:?} adaptive={} mode={:?}",
            st.eps, st.adaptive, st.mode
        );
    }
    if let Some(st) = &header.stats {
        println!(
            "  kept        {} of {} (ratio {:.2}:1), e(L1) {:.4} %, e(L2) {:.4} %",
            st.kept, st.initial, st.ratio, st.e_l1_percent, st.e_l2_percent
        );
    }
    println!(
        "  source      {} (crc32 {})",
        header.metadata.source, header.metadata.source_crc32
    );
    println!("  written by  waverad {}", header.metadata.tool_version);
    Ok(())
}
