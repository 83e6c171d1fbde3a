//! `waverad compress`, `waverad eval` and `waverad info` for directional quantities and assets.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use glam::DVec3;
use waverad::quantity::asset::{self, Asset};
use waverad::quantity::directional::{
    Compressed, Settings, errors_against_table, index_from_table,
};
use waverad::quantity::pipeline::{
    BuiltBrdf, BuiltPhase, CompressionTarget, build_phase, compress_to, compress_with_index,
    errors_against_source, time_eval_us,
};
use waverad::quantity::sphere_basis::SphereChoice;
use waverad::spectrum::WavelengthGrid;
use waverad::wavelet::Mode;
use waverad::wavelet::nested::{Compressible, ThresholdMode};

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

/// What `compress` reports.
#[derive(serde::Serialize, Debug, Clone)]
pub struct Report {
    pub input: String,
    pub kind: String,
    pub levels: Vec<usize>,
    pub spectral_basis: Option<String>,
    pub adaptive: bool,
    pub mode: ThresholdMode,
    pub eps: Vec<f64>,
    pub ratio: f64,
    /// For an RGB source (ratio counted in its own 3-dimensional spectral space): the ratio
    /// against the same table expanded to the grid's wavelengths.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio_samples: Option<f64>,
    pub kept: usize,
    pub initial: usize,
    pub bytes: usize,
    pub e_l1_percent: f64,
    pub e_l2_percent: f64,
    pub tabulate_secs: f64,
    pub transform_secs: f64,
    pub analysis_secs: f64,
    pub eval_us: f64,
    pub validity_scale: f64,
    /// e(L2) before the clamp at zero and the albedo scale, from the coefficients (the search's
    /// figure), and whether it is exact (orthonormal composite basis) or an estimate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub e_l2_coeff_percent: Option<f64>,
    pub e_l2_coeff_exact: bool,
    /// Bytes of the asset as encoded (written with -o), and of the input file (0 for an
    /// analytic specification).
    pub bytes_written: usize,
    pub source_bytes: u64,
    /// e(L1), e(L2) against the table of the asset as written (decoded: quantised values,
    /// f32), for directional quantities.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub asset_errors: Option<waverad::wavelet::compress::RelativeErrors>,
    /// e(L1), e(L2) of the table and of the compressed form against the source's own
    /// evaluation at random direction pairs (BRDFs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub against_source: Option<waverad::quantity::pipeline::SourceErrors>,
    /// The spherical basis of each directional space, outer first (`haar`, `linear`,
    /// `butterfly`).
    pub sphere_bases: Vec<String>,
    /// Every spherical basis a search tried, with its figures (empty without a search).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sphere_candidates: Vec<waverad::quantity::sphere_basis::Candidate>,
}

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

fn eps_vec(a: &CompressArgs, depth: usize) -> Vec<f64> {
    let pick = |v: Option<f64>| v.unwrap_or(1.0);
    match depth {
        3 => vec![pick(a.eps_in), pick(a.eps_out), pick(a.eps_spec)],
        2 if a.kind == KindWord::Phase => vec![pick(a.eps_in), pick(a.eps_out)],
        2 => vec![pick(a.eps_out), pick(a.eps_spec)],
        _ => vec![pick(a.eps_out)],
    }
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

/// The report of a compression (no source bytes, asset errors or source errors yet).
pub(crate) fn report_of<S: Compressible>(
    input: &str,
    kind: &str,
    c: &Compressed<S>,
    tab: f64,
    tr: f64,
    evals: usize,
) -> Report {
    Report {
        input: input.to_string(),
        kind: kind.to_string(),
        levels: c.meshes.iter().map(|m| m.level).collect(),
        spectral_basis: c.plan.as_ref().map(|p| p.describe()),
        adaptive: c.settings.adaptive,
        mode: c.settings.mode,
        eps: c.settings.eps.clone(),
        ratio: c.stats.ratio,
        ratio_samples: c.stats.ratio_samples,
        kept: c.stats.kept,
        initial: c.stats.initial,
        bytes: c.stats.bytes,
        e_l1_percent: c.stats.e_l1_percent,
        e_l2_percent: c.stats.e_l2_percent,
        tabulate_secs: tab,
        transform_secs: tr,
        analysis_secs: c.stats.analysis_secs,
        eval_us: if evals > 0 {
            time_eval_us(c, evals)
        } else {
            f64::NAN
        },
        validity_scale: c.scale,
        e_l2_coeff_percent: c.stats.e_l2_coeff_percent,
        e_l2_coeff_exact: c.stats.e_l2_coeff_exact,
        bytes_written: 0,
        source_bytes: 0,
        against_source: None,
        asset_errors: None,
        sphere_bases: c.bases.iter().map(|b| b.name().to_string()).collect(),
        sphere_candidates: Vec::new(),
    }
}

/// e(L1), e(L2) against `table` of the asset `bytes` as written (decoded: quantised values).
pub fn written_errors<S>(
    table: &waverad::quantity::directional::Tabulated<S>,
    bytes: &[u8],
) -> anyhow::Result<waverad::wavelet::compress::RelativeErrors>
where
    S: Compressible + waverad::quantity::directional::Samples + 'static,
{
    use std::any::Any;
    let any: Box<dyn Any> = match asset::decode(bytes, "(encoded)")? {
        Asset::Spectral(d) => Box::new(d),
        Asset::Mono(d) => Box::new(d),
        Asset::Spectrum(_) => bail!("a spectrum asset has no directional table"),
        Asset::PhaseMu(_) => bail!("a μ-only phase function has no directional table"),
    };
    let d = any
        .downcast::<Compressed<S>>()
        .map_err(|_| anyhow::anyhow!("the written asset's value type is not the table's"))?;
    Ok(errors_against_table(table, &d))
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
    let adaptive = a.adaptive && !a.no_adaptive;
    let mode = if a.global {
        ThresholdMode::Global
    } else {
        ThresholdMode::Generic
    };
    let level_in = a.level_in.unwrap_or(a.level);
    for l in [a.level, level_in] {
        if l > 7 {
            bail!("level {l} is too deep for a tabulated directional quantity here (at most 7)");
        }
    }
    let (report, bytes) = match a.kind {
        KindWord::Brdf => {
            use crate::cli::Stage;
            let stage = Stage::start(&format!(
                "tabulating {} at levels {level_in}×{} ({} wavelengths)",
                a.input, a.level, a.grid.len
            ));
            let b = waverad::quantity::pipeline::tabulate_brdf(
                &a.input, a.grid, level_in, a.level, &a.basis, a.mode,
            )?;
            stage.done();
            let s = Settings {
                eps: eps_vec(&a, 3),
                adaptive,
                mode,
            };
            // The index is built from the table one outer coefficient at a time: the whole
            // transform never exists beside the table (the peak memory is the table and the
            // index). Its time, transform included, counts in analysis_secs.
            let stage = Stage::start(&format!(
                "transforming and indexing ({})",
                b.plan.describe()
            ));
            let t_index = std::time::Instant::now();
            let index = index_from_table(&b.table, &s, Some(b.plan.clone()));
            let index_secs = t_index.elapsed().as_secs_f64();
            stage.done();
            let stage = Stage::start("meeting the target and the exact pass");
            let mut c = compress_with_index(&b.table, &index, &s, Some(b.plan.clone()), tgt);
            drop(index);
            c.stats.analysis_secs += index_secs;
            stage.done();
            let stage = Stage::start("timing and errors against the source");
            let mut r = report_of(&a.input, "brdf", &c, b.tabulate_secs, 0.0, a.timing_evals);
            if let (Some(src), true) = (&b.source, a.source_samples > 0) {
                r.against_source = Some(errors_against_source(
                    &b.table,
                    &c,
                    src,
                    a.source_samples,
                    0x5EED,
                ));
            }
            stage.done();
            let stage = Stage::start("encoding and checking the asset");
            let bytes =
                asset::encode_directional(&c, Some(a.grid), crate::cli::asset_metadata(&a.input));
            r.asset_errors = Some(written_errors(&b.table, &bytes)?);
            stage.done();
            (r, bytes)
        }
        KindWord::Phase if is_spectral_mie(&a.input) => compress_phase_mu(&a, tgt)?,
        KindWord::Phase => {
            let b = build_phase_fn(&a.input, a.level)?;
            let s = Settings {
                eps: eps_vec(&a, 2),
                adaptive,
                mode,
            };
            let c = compress_to(&b.table, &b.transformed, &s, None, tgt);
            let mut r = report_of(
                &a.input,
                "phase",
                &c,
                b.tabulate_secs,
                b.transform_secs,
                a.timing_evals,
            );
            let bytes = asset::encode_directional(&c, None, crate::cli::asset_metadata(&a.input));
            r.asset_errors = Some(written_errors(&b.table, &bytes)?);
            (r, bytes)
        }
        KindWord::Edf => {
            let s = Settings {
                eps: eps_vec(&a, 2),
                adaptive,
                mode,
            };
            crate::cli::luminaire::compress_edf(
                Path::new(&a.input),
                &a.spd,
                a.level,
                a.grid,
                &s,
                tgt,
                a.sphere_basis,
                a.timing_evals,
            )?
        }
        KindWord::Spectrum => {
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
    };
    if let Some(out) = &a.output {
        save(out, &bytes, a.sidecar).with_context(|| format!("writing {}", out.display()))?;
    }
    let mut report = report;
    report.bytes_written = bytes.len();
    report.source_bytes = std::fs::metadata(&a.input).map_or(0, |m| m.len());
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

/// True for the spectral Mie specifications (`fog`, `cloud`, `smie:…`), which compress to
/// the μ-only form.
fn is_spectral_mie(input: &str) -> bool {
    let t = input.trim();
    t == "fog" || t == "cloud" || t.starts_with("smie:")
}

/// `waverad compress fog|cloud|smie:… --kind phase`: the spectral Mie phase function of an
/// isotropic medium in the μ-only form (DESIGN §3.3): 2^`--angle-level` θ cells × the grid.
fn compress_phase_mu(
    a: &CompressArgs,
    tgt: CompressionTarget,
) -> anyhow::Result<(Report, Vec<u8>)> {
    use crate::cli::Stage;
    use waverad::quantity::phase_mu::{self, MuTable};
    let mie = waverad::phase::SpectralMie::parse(&a.input)?;
    mie.validate().map_err(anyhow::Error::msg)?;
    let space =
        waverad::wavelet::line::LineSpace::new(a.angle_level, &a.angle_basis, a.angle_mode)?;
    let basis = if a.basis == "auto" {
        "db2"
    } else {
        a.basis.as_str()
    };
    let spectral_mode = if a.basis == "auto" {
        Mode::Symmetric
    } else {
        a.mode
    };
    let plan =
        waverad::quantity::pipeline::named_spectral_plan(basis, spectral_mode, a.grid.len, None)?;
    let stage = Stage::start(&format!(
        "solving {} at {} wavelengths and averaging over {} θ cells",
        mie.describe(),
        a.grid.len,
        space.cells()
    ));
    let t0 = std::time::Instant::now();
    let solved = mie.solve(a.grid)?;
    let table = MuTable::from_mie(&space, a.grid, &solved);
    let tabulate_secs = t0.elapsed().as_secs_f64();
    stage.done();
    let t1 = std::time::Instant::now();
    let q = phase_mu::transform(&table, &space);
    let transform_secs = t1.elapsed().as_secs_f64();
    let mut s = phase_mu::default_settings();
    if a.generic || a.adaptive {
        s.mode = ThresholdMode::Generic;
        s.adaptive = a.adaptive && !a.no_adaptive;
    }
    let c = match tgt {
        CompressionTarget::Ratio(r) => phase_mu::compress_to_ratio(&table, &q, &plan, &s, r),
        CompressionTarget::ErrorL2Percent(_) => {
            bail!("--error is not supported for the μ-only form yet; give --ratio or --eps-spec")
        }
        CompressionTarget::Thresholds => {
            s.eps = vec![a.eps_out.unwrap_or(0.0), a.eps_spec.unwrap_or(1.0)];
            phase_mu::compress(&table, &q, &plan, &s)
        }
    };
    let bytes = asset::encode_phase_mu(&c, crate::cli::asset_metadata(&a.input));
    let Asset::PhaseMu(d) = asset::decode(&bytes, "(written)")? else {
        bail!("the written asset did not decode as a μ-only phase function");
    };
    let (written, _) = phase_mu::errors(&table, &d);
    let report = Report {
        input: a.input.clone(),
        kind: "phase (μ-only)".into(),
        levels: vec![a.angle_level],
        spectral_basis: Some(plan.describe()),
        adaptive: c.settings.adaptive,
        mode: c.settings.mode,
        eps: c.settings.eps.clone(),
        ratio: c.stats.ratio,
        ratio_samples: None,
        kept: c.stats.kept,
        initial: c.stats.initial,
        bytes: c.stats.bytes,
        e_l1_percent: c.stats.e_l1_percent,
        e_l2_percent: c.stats.e_l2_percent,
        tabulate_secs,
        transform_secs,
        analysis_secs: c.stats.analysis_secs,
        eval_us: if a.timing_evals > 0 {
            phase_mu::time_eval_us(&c, a.timing_evals)
        } else {
            f64::NAN
        },
        validity_scale: 1.0,
        e_l2_coeff_percent: None,
        e_l2_coeff_exact: false,
        bytes_written: 0,
        source_bytes: 0,
        asset_errors: Some(written),
        against_source: None,
        sphere_bases: vec![format!(
            "angle {} {} ({} cells)",
            a.angle_basis,
            a.angle_mode.name(),
            space.cells()
        )],
        sphere_candidates: Vec::new(),
    };
    Ok((report, bytes))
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
            let i = (((l - g.start_nm) / g.step_nm).round().max(0.0) as usize).min(g.len - 1);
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
