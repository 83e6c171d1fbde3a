//! From an input (file or analytic specification) to a compressed quantity: the one path that
//! the command line, the reports and the GUI share.

use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;

use super::directional::{
    Compressed, Samples, Settings, Tabulated, Transformed, compress_table, compress_to_error,
    compress_to_ratio, transform,
};
use super::sources::{Quadrature, brdf_from_analytic, phase_from_fn};
use crate::brdf::AnalyticBrdf;
use crate::spectrum::WavelengthGrid;
use crate::wavelet::compress::{RelativeErrors, Target};
use crate::wavelet::dwt::{Mode, Plan, Planner};
use crate::wavelet::nested::{Compressible, ThresholdMode};
use crate::wavelet::{all_bases, basis};

/// Why an input could not be turned into a quantity.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// A bad analytic specification.
    #[error(transparent)]
    Brdf(#[from] crate::brdf::BrdfSpecError),
    /// A basis or level problem.
    #[error(transparent)]
    Plan(#[from] crate::wavelet::PlanError),
    /// An RGL `.bsdf` file could not be read.
    #[error(transparent)]
    Rgl(#[from] crate::io::rgl::RglError),
    /// A MERL `.binary` file could not be read.
    #[error(transparent)]
    Merl(#[from] crate::io::merl::MerlError),
    /// A tabulated BRDF CSV could not be read.
    #[error(transparent)]
    BrdfCsv(#[from] crate::io::brdf_csv::BrdfCsvError),
    /// A file whose extension names no BRDF format.
    #[error(
        "{}: unknown BRDF file type (expected .bsdf from the RGL database, a MERL .binary or a tabulated .csv)",
        path.display()
    )]
    UnknownBrdfFile {
        /// The file.
        path: std::path::PathBuf,
    },
    /// The table asked for would not fit any machine this runs on.
    #[error(
        "a level {level_in} × {level_out} BRDF table on {grid_len} wavelengths has {values} values \
         ({gib:.1} GiB as f64, about twice that while transforming); at most {MAX_TABLE_VALUES} \
         values are tabulated (lower --level or --level-in, or use a coarser --grid)",
        gib = *values as f64 * 8.0 / f64::from(1u32 << 30)
    )]
    TableTooLarge {
        /// Incoming level.
        level_in: usize,
        /// Outgoing level.
        level_out: usize,
        /// Wavelengths.
        grid_len: usize,
        /// Values the table would hold.
        values: u128,
    },
    /// The phase-function table asked for would not fit any machine this runs on.
    #[error(
        "a level {level} phase-function table has {values} values ({gib:.1} GiB as f64); at most \
         {MAX_TABLE_VALUES} values are tabulated (lower --level)",
        gib = *values as f64 * 8.0 / f64::from(1u32 << 30)
    )]
    PhaseTableTooLarge {
        /// The sphere level of both directions.
        level: usize,
        /// Values the table would hold.
        values: u128,
    },
    /// The table has no leaves.
    #[error("the table is empty")]
    EmptyTable,
}

/// The most values a tabulated directional quantity may hold: 2³¹ (16 GiB of f64). A level
/// 4 × 4 BRDF on 80 wavelengths holds 8.4·10⁷; level 5 × 5 holds 1.3·10⁹.
pub const MAX_TABLE_VALUES: u128 = 1 << 31;

/// Refuses, before anything is allocated, a phase-function table (sphere × sphere, one value
/// per pair) larger than [`MAX_TABLE_VALUES`].
///
/// # Errors
/// [`PipelineError::PhaseTableTooLarge`].
pub fn check_phase_table_size(level: usize) -> Result<(), PipelineError> {
    let sphere = 8u128 << (2 * level.min(60));
    let values = sphere * sphere;
    if values > MAX_TABLE_VALUES {
        return Err(PipelineError::PhaseTableTooLarge { level, values });
    }
    Ok(())
}

/// Refuses, before anything is allocated, a BRDF table larger than [`MAX_TABLE_VALUES`].
///
/// # Errors
/// [`PipelineError::TableTooLarge`].
pub fn check_brdf_table_size(
    level_in: usize,
    level_out: usize,
    grid_len: usize,
) -> Result<(), PipelineError> {
    let hemisphere = |l: usize| 4u128 << (2 * l.min(60));
    let values = hemisphere(level_in) * hemisphere(level_out) * grid_len as u128;
    if values > MAX_TABLE_VALUES {
        return Err(PipelineError::TableTooLarge {
            level_in,
            level_out,
            grid_len,
            values,
        });
    }
    Ok(())
}

/// How the compression target is given.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CompressionTarget {
    /// The thresholds as given.
    Thresholds,
    /// A compression ratio (initial / kept), met within 1 %.
    Ratio(f64),
    /// An e(L2) in percent.
    ErrorL2Percent(f64),
}

/// Chooses the 1D basis of the spectral space: each candidate (every non-dmey basis, each
/// mode, its deepest level) is tried on up to 64 leaf spectra of largest energy at a 8:1
/// spectral ratio, and the one with the lowest total squared error wins.
///
/// # Errors
/// For an empty table.
pub fn best_spectral_plan(table: &Tabulated<Vec<f64>>) -> Result<Arc<Plan>, PipelineError> {
    let n = table
        .leaves
        .first()
        .map(Vec::len)
        .ok_or(PipelineError::EmptyTable)?;
    let mut by_energy: Vec<(f64, usize)> = table
        .leaves
        .iter()
        .enumerate()
        .map(|(i, s)| (s.iter().map(|v| v * v).sum::<f64>() * table.weight(i), i))
        .collect();
    by_energy.sort_by(|a, b| b.0.total_cmp(&a.0));
    let picks: Vec<&Vec<f64>> = by_energy
        .iter()
        .take(64)
        .map(|&(_, i)| &table.leaves[i])
        .collect();
    let keep = (n / 8).max(1);
    let mut best: Option<(f64, Arc<Plan>)> = None;
    for b in all_bases().iter().filter(|b| b.name != "dmey") {
        for mode in [Mode::Periodization, Mode::Symmetric] {
            let level = b
                .max_level(n)
                .max(1)
                .min(crate::wavelet::dwt::deepest_level(n).max(1));
            let plan = Planner::global().plan(&b.name, mode, n, level)?;
            let err: f64 = picks
                .iter()
                .map(|s| {
                    let c = crate::wavelet::compress(&plan, s, Target::Keep(keep));
                    let r = c.reconstruct();
                    s.iter().zip(&r).map(|(a, b)| (a - b).powi(2)).sum::<f64>()
                })
                .sum();
            if best.as_ref().is_none_or(|(e, _)| err < *e) {
                best = Some((err, plan));
            }
        }
    }
    Ok(best.expect("bases exist").1)
}

/// A named spectral plan (`basis` with its deepest level, `mode` given).
///
/// # Errors
/// Unknown basis.
pub fn named_spectral_plan(
    name: &str,
    mode: Mode,
    n: usize,
    level: Option<usize>,
) -> Result<Arc<Plan>, PipelineError> {
    let b = basis(name).ok_or_else(|| crate::wavelet::PlanError::UnknownBasis(name.into()))?;
    let level = level.unwrap_or_else(|| {
        b.max_level(n)
            .max(1)
            .min(crate::wavelet::dwt::deepest_level(n).max(1))
    });
    Ok(Planner::global().plan(name, mode, n, level)?)
}

/// Runs a compression of an already transformed table to a target.
pub fn compress_to<S: Compressible + Samples + crate::wavelet::index::Indexable>(
    table: &Tabulated<S>,
    transformed: &Transformed<S>,
    settings: &Settings,
    plan: Option<Arc<Plan>>,
    target: CompressionTarget,
) -> Compressed<S> {
    match target {
        CompressionTarget::Thresholds => compress_table(table, transformed, settings, plan),
        CompressionTarget::Ratio(r) => compress_to_ratio(table, transformed, settings, plan, r),
        CompressionTarget::ErrorL2Percent(e) => {
            compress_to_error(table, transformed, settings, plan, e)
        }
    }
}

/// Runs a compression to a target from a kept threshold index (built by
/// [`crate::quantity::directional::index_for`] with `settings`' adaptivity and mode): the
/// search runs on the index, the exact pass once on the result. The transformed table is not
/// needed, so a caller may drop it once the index exists.
pub fn compress_with_index<S: Compressible + Samples>(
    table: &Tabulated<S>,
    index: &crate::wavelet::index::ThresholdIndex,
    settings: &Settings,
    plan: Option<Arc<Plan>>,
    target: CompressionTarget,
) -> Compressed<S> {
    use super::directional::{error_target_exact, finish_exact, ratio_from_index, rethreshold};
    let t0 = Instant::now();
    let mut c = match target {
        CompressionTarget::Thresholds => rethreshold(table, index, settings, plan),
        CompressionTarget::Ratio(r) => ratio_from_index(table, index, settings, plan, r),
        CompressionTarget::ErrorL2Percent(e) => error_target_exact(table, index, settings, plan, e),
    };
    if !matches!(target, CompressionTarget::ErrorL2Percent(_)) {
        finish_exact(table, &mut c);
    }
    c.stats.analysis_secs = t0.elapsed().as_secs_f64();
    c
}

/// Mean microseconds per evaluation of one value set (a spectrum, or a scalar) at seeded
/// random direction (pairs) in the domain, over `count` evaluations.
#[must_use]
pub fn time_eval_us<S: Compressible>(c: &Compressed<S>, count: usize) -> f64 {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x2545_F491_4F6C_DD1D);
    let mut dir =
        |domain: crate::wavelet::octa::Domain| domain.sample_uniform([rng.random(), rng.random()]);
    let dirs: Vec<[DVec3; 2]> = (0..count.min(1 << 16))
        .map(|_| {
            [
                dir(c.meshes[0].domain),
                dir(c.meshes.last().expect("mesh").domain),
            ]
        })
        .collect();
    let mut s = c.scratch();
    let mut out = vec![0.0; c.value_len()];
    let t = Instant::now();
    for i in 0..count {
        c.eval_with_scratch(&dirs[i % dirs.len()], &mut out, &mut s);
        std::hint::black_box(&out);
    }
    t.elapsed().as_secs_f64() * 1e6 / count.max(1) as f64
}

/// A built spectral BRDF with its transform and the time the transform took.
pub struct BuiltBrdf {
    /// The source name.
    pub name: String,
    /// The table.
    pub table: Tabulated<Vec<f64>>,
    /// Its transform.
    pub transformed: Transformed<Vec<f64>>,
    /// The spectral plan.
    pub plan: Arc<Plan>,
    /// Seconds to tabulate.
    pub tabulate_secs: f64,
    /// Seconds of the generic transform.
    pub transform_secs: f64,
    /// The source's own evaluation f(ωi, ωo) on the grid (the measured file's or the
    /// analytic model's), for errors against the source rather than the table.
    pub source: Option<BrdfSource>,
}

/// A BRDF source evaluated pointwise: f(ωi, ωo) as a spectrum on the table's grid.
pub type BrdfSource = Arc<dyn Fn(DVec3, DVec3) -> Vec<f64> + Send + Sync>;

/// Errors of the table and of the compressed form against the source itself, at seeded
/// uniformly random direction pairs (Monte Carlo estimates of the solid-angle weighted
/// e(L1) and e(L2)): what tabulation loses, and what tabulation plus compression lose.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SourceErrors {
    /// Direction pairs drawn.
    pub samples: usize,
    /// The level-L table (dense lookup of the leaf pair) against the source.
    pub table: RelativeErrors,
    /// The compressed form against the source.
    pub compressed: RelativeErrors,
    /// The table against the source with each pair weighted by cos θi · cos θo (the
    /// projected solid angles a render integrates f over): the plain figures are dominated by
    /// grazing pairs, where a BRDF grows like 1 / cos and a leaf average differs most from a
    /// point value.
    pub table_cos: RelativeErrors,
    /// The compressed form against the source, cosine weighted likewise.
    pub compressed_cos: RelativeErrors,
}

/// [`SourceErrors`] of `table` and `c` against `source` over `samples` seeded direction pairs
/// (uniform on each hemisphere), in parallel.
#[must_use]
pub fn errors_against_source(
    table: &Tabulated<Vec<f64>>,
    c: &Compressed<Vec<f64>>,
    source: &BrdfSource,
    samples: usize,
    seed: u64,
) -> SourceErrors {
    use crate::wavelet::compress::ErrorSums;
    use rayon::prelude::*;
    let dense = super::dense::DenseTable::from_table(table, c.plan.as_deref());
    let dirs = super::dense::random_dirs(&table.meshes, samples, seed);
    let m = c.value_len();
    let sums = dirs
        .par_chunks(1024)
        .map(|chunk| {
            let mut sc = c.scratch();
            let (mut a, mut b) = (vec![0.0; m], vec![0.0; m]);
            let mut s: [ErrorSums; 4] = Default::default();
            for d in chunk {
                let f = source(d[0], d[1]);
                dense.eval(d, &mut a);
                c.eval_with_scratch(d, &mut b, &mut sc);
                let cos = d[0].z.abs() * d[1].z.abs();
                for i in 0..m {
                    s[0].add(f[i], a[i], 1.0);
                    s[1].add(f[i], b[i], 1.0);
                    s[2].add(f[i], a[i], cos);
                    s[3].add(f[i], b[i], cos);
                }
            }
            s
        })
        // Summed in chunk order, so that the same call gives the same figures every run.
        .collect::<Vec<_>>()
        .into_iter()
        .fold(<[ErrorSums; 4]>::default(), |mut acc, s| {
            for (a, b) in acc.iter_mut().zip(&s) {
                a.merge(b);
            }
            acc
        });
    SourceErrors {
        samples,
        table: sums[0].finish(),
        compressed: sums[1].finish(),
        table_cos: sums[2].finish(),
        compressed_cos: sums[3].finish(),
    }
}

/// Builds an analytic spectral BRDF (see [`AnalyticBrdf::parse`]) at the given levels, with
/// the spectral basis `basis` (`auto` or a name) in `mode`: [`tabulate_analytic_brdf`], then
/// the generic transform.
///
/// # Errors
/// Bad specifications or bases.
pub fn build_analytic_brdf(
    spec: &str,
    grid: WavelengthGrid,
    level_in: usize,
    level_out: usize,
    basis_name: &str,
    mode: Mode,
) -> Result<BuiltBrdf, PipelineError> {
    Ok(tabulate_analytic_brdf(spec, grid, level_in, level_out, basis_name, mode)?.transform())
}

/// Tabulates an analytic spectral BRDF and picks its spectral plan, without the transform.
///
/// # Errors
/// Bad specifications or bases.
pub fn tabulate_analytic_brdf(
    spec: &str,
    grid: WavelengthGrid,
    level_in: usize,
    level_out: usize,
    basis_name: &str,
    mode: Mode,
) -> Result<BrdfTable, PipelineError> {
    let model = AnalyticBrdf::parse(spec, grid)?;
    check_brdf_table_size(level_in, level_out, grid.len)?;
    let t0 = Instant::now();
    let table = brdf_from_analytic(&model, level_in, level_out, Quadrature::default());
    let plan = spectral_plan(&table, basis_name, mode, None)?;
    Ok(BrdfTable {
        name: model.name(),
        table,
        plan,
        tabulate_secs: t0.elapsed().as_secs_f64(),
        source: Some(Arc::new(move |wi, wo| {
            let mut out = vec![0.0; grid.len];
            model.eval(wi, wo, &mut out);
            out
        })),
    })
}

/// A tabulated BRDF with its spectral plan, before the generic transform: what the threshold
/// index can be built from directly ([`crate::quantity::directional::index_from_table`]),
/// never holding the whole transform beside the table.
pub struct BrdfTable {
    /// The source name.
    pub name: String,
    /// The table.
    pub table: Tabulated<Vec<f64>>,
    /// The spectral plan.
    pub plan: Arc<Plan>,
    /// Seconds to tabulate (and pick the plan).
    pub tabulate_secs: f64,
    /// The source's own evaluation (see [`BuiltBrdf::source`]).
    pub source: Option<BrdfSource>,
}

impl BrdfTable {
    /// The table with its generic transform.
    #[must_use]
    pub fn transform(self) -> BuiltBrdf {
        let t1 = Instant::now();
        let transformed = transform(&self.table);
        BuiltBrdf {
            name: self.name,
            table: self.table,
            transformed,
            plan: self.plan,
            tabulate_secs: self.tabulate_secs,
            transform_secs: t1.elapsed().as_secs_f64(),
            source: self.source,
        }
    }
}

/// The spectral plan of a table's leaves: `"auto"` searches ([`best_spectral_plan`]), any
/// other name plans that basis in `mode` at `level` (`None`: the deepest).
///
/// # Errors
/// An empty table, an unknown basis, a level too deep for the leaves.
pub fn spectral_plan(
    table: &Tabulated<Vec<f64>>,
    basis: &str,
    mode: Mode,
    level: Option<usize>,
) -> Result<Arc<Plan>, PipelineError> {
    if basis == "auto" {
        best_spectral_plan(table)
    } else {
        let n = table.leaves.first().map_or(0, Vec::len);
        named_spectral_plan(basis, mode, n, level)
    }
}

/// Transforms a tabulated BRDF and picks its spectral plan.
///
/// # Errors
/// Bad bases.
pub fn finish_brdf(
    name: String,
    table: Tabulated<Vec<f64>>,
    tabulate_secs: f64,
    basis_name: &str,
    mode: Mode,
) -> Result<BuiltBrdf, PipelineError> {
    let plan = spectral_plan(&table, basis_name, mode, None)?;
    Ok(BrdfTable {
        name,
        table,
        plan,
        tabulate_secs,
        source: None,
    }
    .transform())
}

/// Builds a measured BRDF from a file: the RGL material database `.bsdf` format or the MERL
/// `.binary` format (RGB) or a tabulated CSV ([`crate::io::brdf_csv`], spectral).
///
/// An RGB measurement keeps its own 3-dimensional spectral space: the table holds the
/// measured (r, g, b) (negative fitted values clamped at zero) and the spectral plan is the
/// sRGB-to-spectrum basis ([`crate::spectrum::colour::srgb_plan`]), whose spectra
/// `r·b₀ + g·b₁ + b·b₂` on `grid` are what every evaluation returns; `basis_name` and `mode`
/// then do not apply. A spectral table gets the plan `basis_name` names.
///
/// # Errors
/// Unreadable files, unknown extensions.
pub fn build_measured_brdf(
    path: &std::path::Path,
    grid: WavelengthGrid,
    level_in: usize,
    level_out: usize,
    basis_name: &str,
    mode: Mode,
) -> Result<BuiltBrdf, PipelineError> {
    Ok(tabulate_measured_brdf(path, grid, level_in, level_out, basis_name, mode)?.transform())
}

/// [`build_measured_brdf`] without the transform.
///
/// # Errors
/// Unreadable files, unknown extensions.
pub fn tabulate_measured_brdf(
    path: &std::path::Path,
    grid: WavelengthGrid,
    level_in: usize,
    level_out: usize,
    basis_name: &str,
    mode: Mode,
) -> Result<BrdfTable, PipelineError> {
    use crate::io::Limits;
    type RgbFn = Arc<dyn Fn(DVec3, DVec3) -> [f64; 3] + Send + Sync>;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or_default()
        .to_ascii_lowercase();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let t0 = Instant::now();
    let rgb: RgbFn = match ext.as_str() {
        "bsdf" | "binary" | "merl" => {
            check_brdf_table_size(level_in, level_out, 3)?;
            if ext == "bsdf" {
                let b = crate::io::rgl::RglBsdf::read(path, &Limits::default())?;
                Arc::new(move |wi, wo| b.eval_rgb(wi, wo))
            } else {
                let b = crate::io::merl::MerlBrdf::read(path, &Limits::default())?;
                Arc::new(move |wi, wo| b.eval_rgb(wi, wo))
            }
        }
        "csv" => {
            check_brdf_table_size(level_in, level_out, grid.len)?;
            let t = crate::io::brdf_csv::BrdfTable::read(path, &Limits::default())?;
            let source: BrdfSource = Arc::new(move |wi, wo| t.eval_on(wi, wo, grid));
            let f = source.clone();
            let table = super::sources::brdf_from_fn(
                move |wi, wo| f(wi, wo),
                level_in,
                level_out,
                Quadrature::default(),
            );
            let plan = spectral_plan(&table, basis_name, mode, None)?;
            return Ok(BrdfTable {
                name,
                table,
                plan,
                tabulate_secs: t0.elapsed().as_secs_f64(),
                source: Some(source),
            });
        }
        _ => {
            return Err(PipelineError::UnknownBrdfFile {
                path: path.to_path_buf(),
            });
        }
    };
    let plan = crate::spectrum::colour::srgb_plan(grid).ok_or_else(|| {
        crate::wavelet::PlanError::DependentAtoms(crate::spectrum::colour::SRGB_BASIS.into())
    })?;
    let clamp = |c: [f64; 3]| c.map(|v| if v.is_finite() { v.max(0.0) } else { 0.0 });
    let f = rgb.clone();
    let table = super::sources::brdf_from_fn(
        move |wi, wo| clamp(f(wi, wo)).to_vec(),
        level_in,
        level_out,
        Quadrature::default(),
    );
    let p = plan.clone();
    let source: BrdfSource = Arc::new(move |wi, wo| {
        let mut out = vec![0.0; p.samples()];
        p.samples_of(&clamp(rgb(wi, wo)), &mut out);
        out
    });
    Ok(BrdfTable {
        name,
        table,
        plan,
        tabulate_secs: t0.elapsed().as_secs_f64(),
        source: Some(source),
    })
}

/// Builds a BRDF from a file path (measured) or an analytic specification.
///
/// # Errors
/// See [`build_measured_brdf`] and [`build_analytic_brdf`].
pub fn build_brdf(
    input: &str,
    grid: WavelengthGrid,
    level_in: usize,
    level_out: usize,
    basis_name: &str,
    mode: Mode,
) -> Result<BuiltBrdf, PipelineError> {
    Ok(tabulate_brdf(input, grid, level_in, level_out, basis_name, mode)?.transform())
}

/// [`build_brdf`] without the transform.
///
/// # Errors
/// See [`build_measured_brdf`] and [`build_analytic_brdf`].
pub fn tabulate_brdf(
    input: &str,
    grid: WavelengthGrid,
    level_in: usize,
    level_out: usize,
    basis_name: &str,
    mode: Mode,
) -> Result<BrdfTable, PipelineError> {
    // A measured file by its extension, else an analytic specification (the same rule as
    // `Input::parse`).
    if super::input::is_brdf_file(input) {
        let p = std::path::Path::new(input);
        tabulate_measured_brdf(p, grid, level_in, level_out, basis_name, mode)
    } else {
        tabulate_analytic_brdf(input, grid, level_in, level_out, basis_name, mode)
    }
}

/// A built monochrome phase function.
pub struct BuiltPhase {
    /// The source name.
    pub name: String,
    /// The table.
    pub table: Tabulated<f64>,
    /// Its transform.
    pub transformed: Transformed<f64>,
    /// Seconds to tabulate.
    pub tabulate_secs: f64,
    /// Seconds of the generic transform.
    pub transform_secs: f64,
}

/// Tabulates and transforms a phase function p(μ) on sphere × sphere at `level`.
#[must_use]
pub fn build_phase<F: Fn(f64) -> f64 + Sync>(name: String, p: F, level: usize) -> BuiltPhase {
    let t0 = Instant::now();
    let table = phase_from_fn(p, level, Quadrature::default());
    let tabulate_secs = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let transformed = transform(&table);
    BuiltPhase {
        name,
        table,
        transformed,
        tabulate_secs,
        transform_secs: t1.elapsed().as_secs_f64(),
    }
}

/// Default settings for a quantity of `depth` spaces: all relative thresholds 1 (then scaled
/// by the target search), adaptive, generic.
#[must_use]
pub fn default_settings(depth: usize) -> Settings {
    Settings {
        eps: vec![1.0; depth],
        adaptive: true,
        mode: ThresholdMode::Generic,
    }
}

/// Solid-angle weighted errors of a reconstruction against its table (used by tests).
#[must_use]
pub fn table_errors<S: Compressible + Samples>(
    table: &Tabulated<S>,
    recon: &[f64],
) -> RelativeErrors {
    let m = table.leaves.first().map_or(1, |v| v.samples().len());
    let orig: Vec<f64> = table
        .leaves
        .iter()
        .flat_map(|v| v.samples().to_vec())
        .collect();
    let w: Vec<f64> = (0..orig.len()).map(|i| table.weight(i / m)).collect();
    RelativeErrors::between(&orig, recon, Some(&w))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantity::directional::reconstruct_all;

    #[test]
    fn plastic_brdf_end_to_end() {
        let grid = WavelengthGrid::parse("400:700:10").unwrap();
        let b = build_analytic_brdf(
            "plastic:color=cc:red:ks=0.2:n=80",
            grid,
            2,
            3,
            "auto",
            Mode::Periodization,
        )
        .unwrap();
        let settings = default_settings(3);
        let c = compress_to(
            &b.table,
            &b.transformed,
            &settings,
            Some(b.plan.clone()),
            CompressionTarget::Ratio(16.0),
        );
        assert!((c.stats.ratio - 16.0).abs() <= 0.16, "{}", c.stats.ratio);
        // The reported errors are those of the reconstruction, with the validity scale.
        let recon: Vec<f64> = reconstruct_all(&c).iter().map(|v| v * c.scale).collect();
        let e = table_errors(&b.table, &recon);
        assert!((e.e_l2_percent - c.stats.e_l2_percent).abs() < 1e-9);
        assert!(c.stats.e_l2_percent < 20.0, "{}", c.stats.e_l2_percent);
        // Albedo never above the input's maximum.
        assert!(c.scale <= 1.0);
        assert!(time_eval_us(&c, 1000) > 0.0);
    }

    #[test]
    fn compressed_albedo_never_exceeds_the_input() {
        use crate::quantity::directional::max_albedo;
        let grid = WavelengthGrid::parse("400:700:20").unwrap();
        for spec in [
            "ggx:gold:alpha=0.05",
            "plastic:ks=0.9:n=400",
            "retro:color=1:n=40",
        ] {
            let b = build_analytic_brdf(spec, grid, 2, 2, "haar", Mode::Periodization).unwrap();
            let a_in = max_albedo(&b.table, |i| b.table.leaves[i].clone());
            for ratio in [16.0, 128.0] {
                for adaptive in [false, true] {
                    let mut s = default_settings(3);
                    s.adaptive = adaptive;
                    let c = compress_to(
                        &b.table,
                        &b.transformed,
                        &s,
                        Some(b.plan.clone()),
                        CompressionTarget::Ratio(ratio),
                    );
                    let recon = reconstruct_all(&c);
                    let m = grid.len;
                    let a_out = max_albedo(&b.table, |i| {
                        recon[i * m..(i + 1) * m]
                            .iter()
                            .map(|v| v * c.scale)
                            .collect()
                    });
                    assert!(
                        a_out <= a_in * (1.0 + 1e-12),
                        "{spec} r={ratio}: {a_out} > {a_in}"
                    );
                    assert!(recon.iter().all(|v| *v >= 0.0));
                }
            }
        }
    }
}
