//! One compression of a directional quantity from its input to the asset bytes and the report:
//! what `waverad compress` runs and prints, and what the Python package's `compress` returns,
//! so that both give the same numbers for the same inputs (DESIGN §6, "Compression jobs").
//!
//! A [`CompressJob`] names the input (a file or an analytic specification), the kind, the
//! levels, grid, thresholds and target; [`run`] tabulates, transforms, compresses, times,
//! measures the errors (against the table, the asset as written, and for BRDFs the source
//! itself) and encodes the asset. Stages are announced to a [`Progress`].

use std::path::Path;
use std::time::Instant;

use super::asset::{self, Asset, Metadata};
use super::directional::{
    Compressed, Samples, Settings, Tabulated, errors_against_table, index_from_table,
};
use super::pipeline::{
    CompressionTarget, PipelineError, build_phase, compress_to, compress_with_index,
    errors_against_source, time_eval_us,
};
use super::sphere_basis::{Candidate, SphereChoice};
use crate::spectrum::WavelengthGrid;
use crate::wavelet::Mode;
use crate::wavelet::compress::RelativeErrors;
use crate::wavelet::nested::{Compressible, ThresholdMode};

/// What a job compresses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobKind {
    /// A spectral BRDF (analytic specification or measured file).
    Brdf,
    /// A phase function: monochrome sphere × sphere, or (for `fog`, `cloud`, `smie:…`) the
    /// spectral μ-only form.
    Phase,
    /// A luminaire's spectral emission (an IES file).
    Edf,
}

impl JobKind {
    /// The kind's name as the command line spells it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            JobKind::Brdf => "brdf",
            JobKind::Phase => "phase",
            JobKind::Edf => "edf",
        }
    }
}

/// One compression: the input and every setting `waverad compress` takes for it.
#[derive(Clone, Debug)]
pub struct CompressJob {
    /// A file or an analytic specification.
    pub input: String,
    /// What the input is.
    pub kind: JobKind,
    /// Level of the outgoing (or only) directional space.
    pub level: usize,
    /// Level of the incoming directions (BRDF, phase); `None`: `level`.
    pub level_in: Option<usize>,
    /// Wavelength grid.
    pub grid: WavelengthGrid,
    /// Ratio, e(L2) or the thresholds as given.
    pub target: CompressionTarget,
    /// Relative thresholds of the incoming, outgoing and spectral spaces (`None`: 1).
    pub eps_in: Option<f64>,
    /// See [`CompressJob::eps_in`].
    pub eps_out: Option<f64>,
    /// See [`CompressJob::eps_in`].
    pub eps_spec: Option<f64>,
    /// Adaptive local thresholds ε·d.
    pub adaptive: bool,
    /// Generic (nested) or global thresholding.
    pub mode: ThresholdMode,
    /// For a μ-only phase function (whose default is global): generic thresholds were asked
    /// for explicitly.
    pub generic_requested: bool,
    /// Spectral basis: `auto` or a name.
    pub basis: String,
    /// Spectral boundary mode (with a named basis).
    pub spectral_mode: Mode,
    /// The SPD assumed for a luminaire (a CIE illuminant, a blackbody `3000K`, a file).
    pub spd: String,
    /// Spherical basis of an EDF's directional space.
    pub sphere_basis: SphereChoice,
    /// A monochrome phase function (`hg:g=…`, `hazy`, …) goes to the μ-only form, the same
    /// at every wavelength of the grid (spectral Mie always does).
    pub mu_only: bool,
    /// Angular level of a μ-only phase function.
    pub angle_level: usize,
    /// Basis of a μ-only phase function's angular space.
    pub angle_basis: String,
    /// Extension mode of that angular space.
    pub angle_mode: Mode,
    /// Evaluations timed for `eval_us` (0: no timing, `eval_us` is NaN).
    pub timing_evals: usize,
    /// Random direction pairs for the errors against the source itself (BRDFs; 0: none).
    pub source_samples: usize,
    /// How the asset was made (its header's `metadata.settings`).
    pub settings_text: String,
}

impl CompressJob {
    /// A job with `waverad compress`'s defaults: level 4, the 380–775 nm grid at 5 nm, 32:1,
    /// non-adaptive generic thresholds, the `auto` spectral basis, D65, Haar directions, a
    /// μ-only angular level 10 in db2 periodization, 10⁶ timed evaluations and 10⁵ source
    /// pairs.
    #[must_use]
    pub fn new(input: &str, kind: JobKind) -> CompressJob {
        CompressJob {
            input: input.to_string(),
            kind,
            level: 4,
            level_in: None,
            grid: WavelengthGrid::VISIBLE_80,
            target: CompressionTarget::Ratio(32.0),
            eps_in: None,
            eps_out: None,
            eps_spec: None,
            adaptive: false,
            mode: ThresholdMode::Generic,
            generic_requested: false,
            basis: "auto".into(),
            spectral_mode: Mode::Periodization,
            spd: "D65".into(),
            sphere_basis: SphereChoice::Haar,
            mu_only: false,
            angle_level: super::phase_mu::DEFAULT_ANGLE_LEVEL,
            angle_basis: "db2".into(),
            angle_mode: Mode::Periodization,
            timing_evals: 1_000_000,
            source_samples: 100_000,
            settings_text: String::new(),
        }
    }

    /// The per-space thresholds, outer first, for a quantity of `depth` spaces.
    fn eps(&self, depth: usize) -> Vec<f64> {
        let pick = |v: Option<f64>| v.unwrap_or(1.0);
        match depth {
            3 => vec![pick(self.eps_in), pick(self.eps_out), pick(self.eps_spec)],
            2 if self.kind == JobKind::Phase => vec![pick(self.eps_in), pick(self.eps_out)],
            2 => vec![pick(self.eps_out), pick(self.eps_spec)],
            _ => vec![pick(self.eps_out)],
        }
    }

    fn settings(&self, depth: usize) -> Settings {
        Settings {
            eps: self.eps(depth),
            adaptive: self.adaptive,
            mode: self.mode,
        }
    }
}

/// Why a job failed. The message names the input, field or file and what was expected.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// Tabulating the input failed.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    /// A bad phase-function specification.
    #[error(transparent)]
    Phase(#[from] crate::phase::PhaseSpecError),
    /// The Mie series could not be solved.
    #[error(transparent)]
    Mie(#[from] crate::phase::MieError),
    /// A bad angular space.
    #[error(transparent)]
    Line(#[from] crate::wavelet::line::LineError),
    /// A basis or level problem.
    #[error(transparent)]
    Plan(#[from] crate::wavelet::PlanError),
    /// A luminaire could not be read.
    #[error(transparent)]
    Edf(#[from] super::edf::EdfError),
    /// The written asset did not read back.
    #[error(transparent)]
    Asset(#[from] asset::AssetError),
    /// A setting out of range.
    #[error("{0}")]
    Invalid(String),
}

/// Stages of a long job, for a progress display.
pub trait Progress {
    /// A stage begins (the previous one, if any, has ended).
    fn stage(&mut self, name: &str);
    /// The last stage has ended.
    fn done(&mut self) {}
}

/// No progress display.
impl Progress for () {
    fn stage(&mut self, _: &str) {}
}

/// What a compression reports: the JSON of `waverad compress --json`.
#[derive(serde::Serialize, Debug, Clone)]
pub struct Report {
    /// The input as given (an EDF's with its flux and SPD).
    pub input: String,
    /// `brdf`, `phase`, `phase (μ-only)` or `edf`.
    pub kind: String,
    /// Level of each directional space, outer first (the angular level of a μ-only form).
    pub levels: Vec<usize>,
    /// The spectral plan.
    pub spectral_basis: Option<String>,
    /// Adaptive thresholds.
    pub adaptive: bool,
    /// Generic or global thresholds.
    pub mode: ThresholdMode,
    /// The relative thresholds used, outer first.
    pub eps: Vec<f64>,
    /// Initial / kept scalars.
    pub ratio: f64,
    /// For an RGB source (ratio counted in its own 3-dimensional spectral space): the ratio
    /// against the same table expanded to the grid's wavelengths.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio_samples: Option<f64>,
    /// Kept scalars.
    pub kept: usize,
    /// Scalars of the table.
    pub initial: usize,
    /// Bytes of the kept coefficients before entropy coding.
    pub bytes: usize,
    /// e(L1) in percent against the table.
    pub e_l1_percent: f64,
    /// e(L2) in percent against the table.
    pub e_l2_percent: f64,
    /// Seconds to tabulate (NaN where not separate).
    pub tabulate_secs: f64,
    /// Seconds to transform (NaN where not separate).
    pub transform_secs: f64,
    /// Seconds to compress.
    pub analysis_secs: f64,
    /// µs per evaluation (NaN without timing).
    pub eval_us: f64,
    /// The validity scale (keeps a BRDF's albedo within the input's).
    pub validity_scale: f64,
    /// e(L2) before the clamp at zero and the albedo scale, from the coefficients (the search's
    /// figure), and whether it is exact (orthonormal composite basis) or an estimate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub e_l2_coeff_percent: Option<f64>,
    /// See [`Report::e_l2_coeff_percent`].
    pub e_l2_coeff_exact: bool,
    /// Bytes of the asset as encoded.
    pub bytes_written: usize,
    /// Bytes of the input file (0 for an analytic specification).
    pub source_bytes: u64,
    /// e(L1), e(L2) against the table of the asset as written (decoded: quantised values,
    /// f32), for directional quantities.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub asset_errors: Option<RelativeErrors>,
    /// e(L1), e(L2) of the table and of the compressed form against the source's own
    /// evaluation at random direction pairs (BRDFs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub against_source: Option<super::pipeline::SourceErrors>,
    /// The spherical basis of each directional space, outer first (`haar`, `linear`,
    /// `butterfly`).
    pub sphere_bases: Vec<String>,
    /// Every spherical basis a search tried, with its figures (empty without a search).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sphere_candidates: Vec<Candidate>,
}

/// Provenance for an asset made from `input` (a file, whose bytes are checksummed, or an
/// analytic specification, whose text is) with `settings` (how it was made).
#[must_use]
pub fn metadata_for(input: &str, settings: &str) -> Metadata {
    use asset::crc32_hex;
    let crc = std::fs::read(input).map_or_else(|_| crc32_hex(input.as_bytes()), |b| crc32_hex(&b));
    Metadata {
        source: input.to_string(),
        source_crc32: crc,
        tool_version: env!("CARGO_PKG_VERSION").into(),
        settings: settings.to_string(),
    }
}

/// The report of a compression (no source bytes, asset errors or source errors yet).
#[must_use]
pub fn report_of<S: Compressible>(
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
///
/// # Errors
/// If the bytes do not decode as a directional asset of the table's value type.
pub fn written_errors<S>(table: &Tabulated<S>, bytes: &[u8]) -> Result<RelativeErrors, JobError>
where
    S: Compressible + Samples + 'static,
{
    use std::any::Any;
    let any: Box<dyn Any> = match asset::decode(bytes, "(encoded)")? {
        Asset::Spectral(d) => Box::new(d),
        Asset::Mono(d) => Box::new(d),
        Asset::Spectrum(_) | Asset::PhaseMu(_) => {
            return Err(JobError::Invalid(
                "the written asset has no directional table".into(),
            ));
        }
    };
    let d = any.downcast::<Compressed<S>>().map_err(|_| {
        JobError::Invalid("the written asset's value type is not the table's".into())
    })?;
    Ok(errors_against_table(table, &d))
}

/// True for the spectral Mie specifications (`fog`, `cloud`, `smie:…`), which compress to
/// the μ-only form.
#[must_use]
pub fn is_spectral_mie(input: &str) -> bool {
    let t = input.trim();
    t == "fog" || t == "cloud" || t.starts_with("smie:")
}

/// Deepest level a tabulated directional quantity may have.
pub const MAX_JOB_LEVEL: usize = 7;

/// Runs a job: the report (with `bytes_written` and `source_bytes`) and the asset's bytes.
///
/// # Errors
/// A bad input or setting, named in the message.
pub fn run(job: &CompressJob, progress: &mut dyn Progress) -> Result<(Report, Vec<u8>), JobError> {
    let level_in = job.level_in.unwrap_or(job.level);
    for l in [job.level, level_in] {
        if l > MAX_JOB_LEVEL {
            return Err(JobError::Invalid(format!(
                "level {l} is too deep for a tabulated directional quantity here (at most {MAX_JOB_LEVEL})"
            )));
        }
    }
    if job.mu_only && job.kind != JobKind::Phase {
        return Err(JobError::Invalid(
            "--mu-only is the μ-only form of a phase function: it needs --kind phase".into(),
        ));
    }
    let meta = metadata_for(&job.input, &job.settings_text);
    let (mut report, bytes) = match job.kind {
        JobKind::Brdf => brdf(job, level_in, meta, progress)?,
        JobKind::Phase if job.mu_only || is_spectral_mie(&job.input) => {
            phase_mu(job, meta, progress)?
        }
        JobKind::Phase => phase(job, meta, progress)?,
        JobKind::Edf => edf(job, meta, progress)?,
    };
    progress.done();
    report.bytes_written = bytes.len();
    report.source_bytes = std::fs::metadata(&job.input).map_or(0, |m| m.len());
    Ok((report, bytes))
}

fn brdf(
    job: &CompressJob,
    level_in: usize,
    meta: Metadata,
    progress: &mut dyn Progress,
) -> Result<(Report, Vec<u8>), JobError> {
    progress.stage(&format!(
        "tabulating {} at levels {level_in}×{} ({} wavelengths)",
        job.input, job.level, job.grid.len
    ));
    let b = super::pipeline::tabulate_brdf(
        &job.input,
        job.grid,
        level_in,
        job.level,
        &job.basis,
        job.spectral_mode,
    )?;
    brdf_table(job, &b, meta, progress)
}

/// A job's compression of a BRDF already tabulated (from its input, or handed over as an
/// array by the Python package): index, target, timing, errors, asset. `job.input` names it;
/// its levels and grid are the table's.
///
/// # Errors
/// If the written asset does not read back.
pub fn brdf_table(
    job: &CompressJob,
    b: &super::pipeline::BrdfTable,
    meta: Metadata,
    progress: &mut dyn Progress,
) -> Result<(Report, Vec<u8>), JobError> {
    let s = job.settings(3);
    // The index is built from the table one outer coefficient at a time: the whole transform
    // never exists beside the table (the peak memory is the table and the index). Its time,
    // transform included, counts in analysis_secs.
    progress.stage(&format!(
        "transforming and indexing ({})",
        b.plan.describe()
    ));
    let t_index = Instant::now();
    let index = index_from_table(&b.table, &s, Some(b.plan.clone()));
    let index_secs = t_index.elapsed().as_secs_f64();
    progress.stage("meeting the target and the exact pass");
    let mut c = compress_with_index(&b.table, &index, &s, Some(b.plan.clone()), job.target);
    drop(index);
    c.stats.analysis_secs += index_secs;
    progress.stage("timing and errors against the source");
    let mut r = report_of(
        &job.input,
        "brdf",
        &c,
        b.tabulate_secs,
        0.0,
        job.timing_evals,
    );
    if let (Some(src), true) = (&b.source, job.source_samples > 0) {
        r.against_source = Some(errors_against_source(
            &b.table,
            &c,
            src,
            job.source_samples,
            0x5EED,
        ));
    }
    progress.stage("encoding and checking the asset");
    let bytes = asset::encode_directional(&c, Some(job.grid), meta);
    r.asset_errors = Some(written_errors(&b.table, &bytes)?);
    Ok((r, bytes))
}

fn phase(
    job: &CompressJob,
    meta: Metadata,
    progress: &mut dyn Progress,
) -> Result<(Report, Vec<u8>), JobError> {
    progress.stage(&format!("tabulating {} at level {}", job.input, job.level));
    let p = crate::phase::PhaseFunction::parse(&job.input)?;
    super::pipeline::check_phase_table_size(job.level)?;
    let b = build_phase(job.input.clone(), move |mu| p.eval(mu), job.level);
    phase_table(job, &b, meta, progress)
}

/// A job's compression of a phase function already tabulated sphere × sphere (from its
/// specification, or from (μ, p) samples handed over by the Python package): target, timing,
/// errors, asset.
///
/// # Errors
/// If the written asset does not read back.
pub fn phase_table(
    job: &CompressJob,
    b: &super::pipeline::BuiltPhase,
    meta: Metadata,
    progress: &mut dyn Progress,
) -> Result<(Report, Vec<u8>), JobError> {
    progress.stage("compressing");
    let c = compress_to(&b.table, &b.transformed, &job.settings(2), None, job.target);
    let mut r = report_of(
        &job.input,
        "phase",
        &c,
        b.tabulate_secs,
        b.transform_secs,
        job.timing_evals,
    );
    let bytes = asset::encode_directional(&c, None, meta);
    r.asset_errors = Some(written_errors(&b.table, &bytes)?);
    Ok((r, bytes))
}

fn edf(
    job: &CompressJob,
    meta: Metadata,
    progress: &mut dyn Progress,
) -> Result<(Report, Vec<u8>), JobError> {
    let path = Path::new(&job.input);
    progress.stage(&format!(
        "reading {} and tabulating its EDF",
        path.display()
    ));
    let e = super::edf::build_from_ies(
        path,
        &job.spd,
        job.level,
        job.grid,
        &job.basis,
        job.spectral_mode,
        None,
    )?;
    progress.stage("compressing");
    let (c, candidates) = e.compress(&job.settings(2), job.target, job.sphere_basis);
    let input = format!(
        "{} ({:.2} lm, {:.4} W radiant on the grid, SPD {})",
        path.display(),
        e.flux_lm,
        e.radiant_power_w,
        e.spd.label()
    );
    finish_edf(job, &input, &c, candidates, &e.table, meta)
}

/// Compresses an EDF already tabulated on the finest triangles of the sphere (spectral
/// radiant intensity on `job.grid`, W·sr⁻¹·nm⁻¹): the Python package's arrays. The spherical
/// basis is Haar: the vertex bases need the source's point values, which a table lacks.
///
/// # Errors
/// A spectral basis that cannot be planned on the grid; an asset that does not decode.
pub fn edf_table(
    job: &CompressJob,
    table: &Tabulated<Vec<f64>>,
    meta: Metadata,
    progress: &mut dyn Progress,
) -> Result<(Report, Vec<u8>), JobError> {
    progress.stage("transforming and compressing");
    let plan = super::pipeline::spectral_plan(table, &job.basis, job.spectral_mode, None)?;
    let transformed = super::directional::transform(table);
    let c = compress_to(
        table,
        &transformed,
        &job.settings(2),
        Some(plan),
        job.target,
    );
    let input = format!(
        "{} ({:.2} lm, {:.4} W radiant on the grid)",
        job.input,
        super::edf::luminous_flux_lm(table, job.grid),
        super::edf::radiant_power_w(table, job.grid)
    );
    finish_edf(job, &input, &c, Vec::new(), table, meta)
}

/// An EDF job's report and asset bytes.
fn finish_edf(
    job: &CompressJob,
    input: &str,
    c: &Compressed<Vec<f64>>,
    candidates: Vec<Candidate>,
    table: &Tabulated<Vec<f64>>,
    meta: Metadata,
) -> Result<(Report, Vec<u8>), JobError> {
    let mut r = report_of(input, "edf", c, f64::NAN, f64::NAN, job.timing_evals);
    if candidates.len() > 1 {
        r.sphere_candidates = candidates;
    }
    let bytes = asset::encode_directional(c, Some(job.grid), meta);
    r.asset_errors = Some(written_errors(table, &bytes)?);
    Ok((r, bytes))
}

/// The phase function of an isotropic medium in the μ-only form (DESIGN §3.3): 2^`angle_level`
/// θ cells × the grid. A spectral Mie specification is solved at every wavelength; a
/// monochrome one (`--mu-only`) takes the same value at every wavelength, which is what
/// Mitsuba's `tabphase` can be compared with.
fn phase_mu(
    job: &CompressJob,
    meta: Metadata,
    progress: &mut dyn Progress,
) -> Result<(Report, Vec<u8>), JobError> {
    use super::phase_mu::{self, MuTable};
    let space =
        crate::wavelet::line::LineSpace::new(job.angle_level, &job.angle_basis, job.angle_mode)?;
    let (basis, spectral_mode) = if job.basis == "auto" {
        ("db2", Mode::Symmetric)
    } else {
        (job.basis.as_str(), job.spectral_mode)
    };
    let plan = super::pipeline::named_spectral_plan(basis, spectral_mode, job.grid.len, None)?;
    let t0 = Instant::now();
    let table = if is_spectral_mie(&job.input) {
        let mie = crate::phase::SpectralMie::parse(&job.input)?;
        mie.validate().map_err(JobError::Invalid)?;
        progress.stage(&format!(
            "solving {} at {} wavelengths and averaging over {} θ cells",
            mie.describe(),
            job.grid.len,
            space.cells()
        ));
        let solved = mie.solve(job.grid)?;
        MuTable::from_mie(&space, job.grid, &solved)
    } else {
        let p = crate::phase::PhaseFunction::parse(&job.input)?;
        progress.stage(&format!(
            "averaging {} over {} θ cells, the same at {} wavelengths",
            job.input,
            space.cells(),
            job.grid.len
        ));
        MuTable::from_batch(&space, job.grid, |mus| {
            mus.iter()
                .map(|&mu| vec![p.eval(mu); job.grid.len])
                .collect()
        })
    };
    let tabulate_secs = t0.elapsed().as_secs_f64();
    progress.stage("transforming and compressing");
    let t1 = Instant::now();
    let q = phase_mu::transform(&table, &space);
    let transform_secs = t1.elapsed().as_secs_f64();
    let mut s = phase_mu::default_settings();
    if job.generic_requested || job.adaptive {
        s.mode = ThresholdMode::Generic;
        s.adaptive = job.adaptive;
    }
    let c = match job.target {
        CompressionTarget::Ratio(r) => phase_mu::compress_to_ratio(&table, &q, &plan, &s, r),
        CompressionTarget::ErrorL2Percent(_) => {
            return Err(JobError::Invalid(
                "an e(L2) target is not supported for the μ-only form yet; give a ratio or thresholds"
                    .into(),
            ));
        }
        CompressionTarget::Thresholds => {
            s.eps = vec![job.eps_out.unwrap_or(0.0), job.eps_spec.unwrap_or(1.0)];
            phase_mu::compress(&table, &q, &plan, &s)
        }
    };
    let bytes = asset::encode_phase_mu(&c, meta);
    let Asset::PhaseMu(d) = asset::decode(&bytes, "(written)")? else {
        return Err(JobError::Invalid(
            "the written asset did not decode as a μ-only phase function".into(),
        ));
    };
    let (written, _) = phase_mu::errors(&table, &d);
    let report = Report {
        input: job.input.clone(),
        kind: "phase (μ-only)".into(),
        levels: vec![job.angle_level],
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
        eval_us: if job.timing_evals > 0 {
            phase_mu::time_eval_us(&c, job.timing_evals)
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
            job.angle_basis,
            job.angle_mode.name(),
            space.cells()
        )],
        sphere_candidates: Vec::new(),
    };
    Ok((report, bytes))
}

/// A spectrum compressed to an asset: the report of `waverad compress --kind spectrum --json`
/// and the asset's bytes. `s` is the spectrum on its grid, `name` where it came from.
///
/// # Errors
/// A basis or level that does not exist for the grid.
pub fn spectrum_asset(
    name: &str,
    s: &crate::spectrum::Spectrum,
    target: crate::wavelet::compress::Target,
    spec: &super::spectrum::BasisSpec,
    options: &super::spectrum::SearchOptions,
    settings_text: &str,
) -> Result<(super::SpectrumCompression, Vec<u8>), JobError> {
    use super::spectrum::{SpectrumKind, compress_spectrum_with};
    let planner = crate::wavelet::Planner::global();
    let kind = SpectrumKind::guess(&s.values);
    let r = compress_spectrum_with(planner, s, kind, spec, target, options)?;
    let plan = planner.plan(&r.basis, r.mode, r.n_samples, r.level)?;
    let cs = asset::CompressedSpectrum {
        grid: s.grid,
        plan,
        sparse: crate::wavelet::nested::SparseSpectrum {
            kept: r.coefficients.iter().map(|&(i, v)| (i as u16, v)).collect(),
        },
        stats: None,
    };
    let bytes = asset::encode_spectrum(&cs, metadata_for(name, settings_text));
    Ok((r, bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quick(input: &str, kind: JobKind) -> CompressJob {
        let mut j = CompressJob::new(input, kind);
        j.level = 2;
        j.grid = WavelengthGrid::parse("400:700:20").expect("grid");
        j.target = CompressionTarget::Ratio(8.0);
        j.timing_evals = 0;
        j.source_samples = 0;
        j
    }

    #[test]
    fn a_job_reports_what_its_asset_holds() {
        let (r, bytes) = run(&quick("ggx:gold:alpha=0.3", JobKind::Brdf), &mut ()).unwrap();
        assert_eq!(r.kind, "brdf");
        assert_eq!(r.levels, [2, 2]);
        assert_eq!(r.bytes_written, bytes.len());
        assert!(r.eval_us.is_nan());
        let Asset::Spectral(c) = asset::decode(&bytes, "x").unwrap() else {
            panic!("a spectral BRDF")
        };
        assert_eq!(c.stats.kept, r.kept);
        // The target was met, and the asset's errors are the report's to quantisation.
        assert!((r.ratio - 8.0).abs() < 0.08 * 8.0, "{}", r.ratio);
        let w = r.asset_errors.unwrap();
        assert!((w.e_l2_percent - r.e_l2_percent).abs() < 0.1 * r.e_l2_percent + 1e-3);
    }

    #[test]
    fn a_monochrome_phase_goes_to_the_mu_only_form_on_request() {
        let mut j = quick("hg:g=0.5", JobKind::Phase);
        j.mu_only = true;
        j.angle_level = 8;
        j.basis = "haar".into();
        let (r, bytes) = run(&j, &mut ()).unwrap();
        assert_eq!(r.kind, "phase (μ-only)");
        let Asset::PhaseMu(c) = asset::decode(&bytes, "x").unwrap() else {
            panic!("a μ-only phase function")
        };
        // The same at every wavelength, and Henyey–Greenstein's: a cell's average against the
        // closed form at a cosine inside it (the cells are 0.7° wide, so within 2 %).
        let hg = |mu: f64| 0.75 / (4.0 * std::f64::consts::PI * (1.25 - mu).powf(1.5));
        for mu in [-0.9, -0.3, 0.2, 0.7, 0.95] {
            let v = c.eval(mu);
            let (lo, hi) = v
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
            assert!(hi - lo <= 1e-4 * hi, "μ = {mu}: {lo}..{hi}");
            assert!(
                (v[0] / hg(mu) - 1.0).abs() < 0.02,
                "μ = {mu}: {} vs {}",
                v[0],
                hg(mu)
            );
        }
        // Only a phase function has the μ-only form.
        let mut e = quick("ggx:gold:alpha=0.3", JobKind::Brdf);
        e.mu_only = true;
        let err = run(&e, &mut ()).unwrap_err().to_string();
        assert!(err.contains("--kind phase"), "{err}");
    }

    #[test]
    fn an_edf_job_reports_the_spherical_bases_it_tried() {
        use crate::quantity::sphere_basis::SphereCriterion;
        let ies = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../assets/luminaires/waverad_downlight.ies"
        );
        let mut j = quick(ies, JobKind::Edf);
        j.level = 3;
        j.grid = WavelengthGrid::parse("400:700:10").unwrap();
        j.target = CompressionTarget::Ratio(20.0);
        j.sphere_basis = SphereChoice::Auto(SphereCriterion::Accuracy);
        let (r, bytes) = run(&j, &mut ()).unwrap();
        let tried: Vec<&str> = r
            .sphere_candidates
            .iter()
            .map(|c| c.basis.as_str())
            .collect();
        assert_eq!(tried, ["haar", "linear", "butterfly"]);
        let best = r
            .sphere_candidates
            .iter()
            .min_by(|a, b| a.e_l2_percent.total_cmp(&b.e_l2_percent))
            .unwrap();
        assert_eq!(r.sphere_bases, std::slice::from_ref(&best.basis));
        assert_eq!(r.e_l2_percent, best.e_l2_percent);
        // The written asset carries the basis, and its errors are the report's to quantisation.
        let text = String::from_utf8_lossy(&bytes);
        assert!(
            text.contains(&format!("\"basis\":\"{}\"", best.basis)),
            "{}",
            best.basis
        );
        let written = r.asset_errors.as_ref().unwrap();
        assert!((written.e_l2_percent - r.e_l2_percent).abs() < 0.1 * r.e_l2_percent + 1e-3);
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!(json["sphere_candidates"].as_array().unwrap().len(), 3);
        // One basis asked for: no candidates listed.
        j.sphere_basis = SphereChoice::Haar;
        let (one, _) = run(&j, &mut ()).unwrap();
        assert!(one.sphere_candidates.is_empty() && one.sphere_bases == ["haar"]);
        assert!(one.input.contains("lm") && one.source_bytes > 0);
        // A named spectral basis is the one used.
        j.basis = "db4".into();
        let (named, _) = run(&j, &mut ()).unwrap();
        let basis = named.spectral_basis.unwrap_or_default();
        assert!(basis.starts_with("db4"), "{basis}");
    }

    #[test]
    fn bad_settings_are_errors_that_say_what_is_wrong() {
        let mut j = quick("hg:g=0.5", JobKind::Phase);
        j.level = 9;
        let e = run(&j, &mut ()).unwrap_err().to_string();
        assert!(e.contains("level 9") && e.contains("at most 7"), "{e}");
        let e = run(&quick("hg:g=2", JobKind::Phase), &mut ())
            .unwrap_err()
            .to_string();
        assert!(e.contains('g'), "{e}");
        let mut j = quick("fog", JobKind::Phase);
        j.target = CompressionTarget::ErrorL2Percent(1.0);
        let e = run(&j, &mut ()).unwrap_err().to_string();
        assert!(e.contains("μ-only"), "{e}");
    }
}
