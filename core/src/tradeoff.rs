//! Error against run time: sweeps of compression settings and their Pareto fronts (issue 8,
//! `waverad report time`; the GUI's trade-off curve).
//!
//! A *sweep* compresses one quantity at a list of target ratios for several settings (spectral
//! bases and levels for spectra; adaptive or not, generic or global thresholds for the
//! directional quantities) and records, per compression, one [`TradeoffPoint`]: the ratio
//! reached, the relative errors of DESIGN §3.5 (e(L1), e(L2), and the relative XYZ error for
//! spectral quantities) and the two times of DESIGN §3.5 (analysis of the whole quantity, and
//! the mean reconstruction time of one spectrum, or value, at a random direction (pair)).
//!
//! The figures are exactly those of the core: a point's `e_l1_percent`, `e_l2_percent`,
//! `kept`, `ratio` and `bytes` are the [`Stats`] of [`compress_to`] for the same settings, and
//! `eval_us` is [`time_eval_us`]. Peers measured elsewhere (PyWavelets, a spherical-harmonics
//! projection) are read into the same type with another `method`, so one plot and one
//! [`pareto_front`] serve both.
//!
//! How the GUI uses it: build the quantity once (e.g. [`crate::quantity::pipeline::build_brdf`]),
//! run [`sweep_directional`] on a worker thread (its callback reports progress and can stop
//! the sweep), draw `time_us`/`error` of the points with [`pareto_front`] highlighted, and
//! mark the current thresholds with [`directional_point`] of the compression on screen.
//!
//! [`Stats`]: crate::quantity::directional::Stats
//! [`compress_to`]: crate::quantity::pipeline::compress_to
//! [`time_eval_us`]: crate::quantity::pipeline::time_eval_us

use std::ops::ControlFlow;
use std::sync::Arc;

use crate::quantity::directional::{
    Compressed, Samples, Settings, Tabulated, Transformed, leaf_samples, reconstruct_all,
};
use crate::quantity::pipeline::{CompressionTarget, compress_to, time_eval_us};
use crate::quantity::spectrum::{BasisSpec, SpectrumKind, compress_spectrum};
use crate::spectrum::{Spectrum, WavelengthGrid};
use crate::wavelet::compress::Target;
use crate::wavelet::dwt::Plan;
use crate::wavelet::nested::{Compressible, ThresholdMode};
use crate::wavelet::{PlanError, Planner};

/// The kind of quantity a point measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QuantityClass {
    /// A spectrum (1D wavelet transform over wavelength).
    Spectrum,
    /// A spectral emission distribution (sphere × wavelength).
    Edf,
    /// A spectral BRDF (hemisphere × hemisphere × wavelength).
    Brdf,
    /// A monochrome phase function (sphere × sphere).
    Phase,
    /// A monochrome function of one direction (the spherical-harmonics comparison).
    Directional,
}

impl QuantityClass {
    /// A lower-case name (`spectrum`, `edf`, `brdf`, `phase`, `directional`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            QuantityClass::Spectrum => "spectrum",
            QuantityClass::Edf => "edf",
            QuantityClass::Brdf => "brdf",
            QuantityClass::Phase => "phase",
            QuantityClass::Directional => "directional",
        }
    }
}

/// One compression measured: settings, errors and times.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TradeoffPoint {
    /// The kind of quantity.
    pub quantity: QuantityClass,
    /// The input's name (a file, an analytic specification, `cie:D65` …).
    pub input: String,
    /// Who computed it: `waverad`, or a peer (`pywavelets`, `sh-pyshtools`).
    pub method: String,
    /// The setting, as a label: a basis (`db4 periodization L3`, `auto`), or a thresholding
    /// variant (`generic adaptive`, `generic`, `global`), with the levels for directional data.
    pub setting: String,
    /// The ratio asked for (initial / kept).
    pub target_ratio: f64,
    /// The ratio reached.
    pub ratio: f64,
    /// Kept coefficients (innermost scalars).
    pub kept: usize,
    /// Bytes of the stored sparse form, where known.
    pub bytes: Option<usize>,
    /// e(L1) in percent (solid-angle weighted for directional quantities).
    pub e_l1_percent: f64,
    /// e(L2) in percent (solid-angle weighted for directional quantities).
    pub e_l2_percent: f64,
    /// Relative Euclidean XYZ error in percent (spectral quantities; see [`xyz_error_percent`]).
    pub xyz_error_percent: Option<f64>,
    /// Seconds of analysis: basis search and thresholding for spectra; threshold search and
    /// compression (not the transform) for directional quantities.
    pub analysis_secs: f64,
    /// Mean microseconds to reconstruct one spectrum (or value) at a random direction (pair).
    pub eval_us: f64,
}

/// The time a point is plotted against.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeAxis {
    /// [`TradeoffPoint::analysis_secs`], in seconds.
    AnalysisSecs,
    /// [`TradeoffPoint::eval_us`], in microseconds.
    EvalUs,
}

/// The error a point is plotted against.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorAxis {
    /// e(L1), percent.
    L1,
    /// e(L2), percent.
    L2,
    /// Relative XYZ error, percent (NaN where not measured).
    Xyz,
}

impl TimeAxis {
    /// An axis label with its unit.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            TimeAxis::AnalysisSecs => "analysis time (s)",
            TimeAxis::EvalUs => "reconstruction of one spectrum (µs)",
        }
    }
}

impl ErrorAxis {
    /// An axis label with its unit.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            ErrorAxis::L1 => "e(L1) (%)",
            ErrorAxis::L2 => "e(L2) (%)",
            ErrorAxis::Xyz => "XYZ error (%)",
        }
    }
}

impl TradeoffPoint {
    /// The time on `axis` (seconds or microseconds, see [`TimeAxis`]).
    #[must_use]
    pub fn time(&self, axis: TimeAxis) -> f64 {
        match axis {
            TimeAxis::AnalysisSecs => self.analysis_secs,
            TimeAxis::EvalUs => self.eval_us,
        }
    }

    /// The error on `axis`, percent (NaN for an XYZ error not measured).
    #[must_use]
    pub fn error(&self, axis: ErrorAxis) -> f64 {
        match axis {
            ErrorAxis::L1 => self.e_l1_percent,
            ErrorAxis::L2 => self.e_l2_percent,
            ErrorAxis::Xyz => self.xyz_error_percent.unwrap_or(f64::NAN),
        }
    }

    /// `[time, error]` on the given axes, as [`pareto_front`] takes them.
    #[must_use]
    pub fn coords(&self, time: TimeAxis, error: ErrorAxis) -> [f64; 2] {
        [self.time(time), self.error(error)]
    }
}

/// Indices (ascending) of the points of `coords` (`[cost_a, cost_b]`, both minimised) that
/// no other point dominates. `p` dominates `q` when `p ≤ q` in both coordinates and `p < q`
/// in one; so equal points are all kept. Points with a NaN coordinate are never on the front
/// and dominate nothing. O(n log n): sort by (a, b), then one sweep keeping the running
/// minimum of b.
///
/// ```
/// use waverad::tradeoff::pareto_front;
/// let pts = [[1.0, 5.0], [2.0, 2.0], [3.0, 3.0], [4.0, 1.0], [2.0, 2.0]];
/// assert_eq!(pareto_front(&pts), vec![0, 1, 3, 4]);
/// ```
#[must_use]
pub fn pareto_front(coords: &[[f64; 2]]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..coords.len())
        .filter(|&i| !coords[i][0].is_nan() && !coords[i][1].is_nan())
        .collect();
    order.sort_by(|&i, &j| {
        coords[i][0]
            .total_cmp(&coords[j][0])
            .then(coords[i][1].total_cmp(&coords[j][1]))
    });
    let mut front = Vec::new();
    let mut last: Option<[f64; 2]> = None;
    for i in order {
        let p = coords[i];
        let keep = match last {
            None => true,
            // Everything before has a ≤ p.a: p survives only with a strictly smaller b, or as
            // a copy of the last point kept (which nothing dominates either).
            Some(l) => p[1] < l[1] || (p[0] == l[0] && p[1] == l[1]),
        };
        if keep {
            front.push(i);
            last = Some(p);
        }
    }
    front.sort_unstable();
    front
}

/// The indices of [`pareto_front`] of `points` on the given axes.
#[must_use]
pub fn pareto_points(points: &[TradeoffPoint], time: TimeAxis, error: ErrorAxis) -> Vec<usize> {
    let c: Vec<[f64; 2]> = points.iter().map(|p| p.coords(time, error)).collect();
    pareto_front(&c)
}

/// A thresholding variant of a directional sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Variant {
    /// Adaptive local thresholds ε·d.
    pub adaptive: bool,
    /// Generic (nested) or global thresholding.
    pub mode: ThresholdMode,
}

impl Variant {
    /// `generic adaptive`, `generic` or `global`.
    #[must_use]
    pub fn label(&self) -> String {
        match (self.mode, self.adaptive) {
            (ThresholdMode::Generic, true) => "generic adaptive".into(),
            (ThresholdMode::Generic, false) => "generic".into(),
            (ThresholdMode::Global, _) => "global".into(),
        }
    }

    /// The three variants the reports compare: generic adaptive, generic non-adaptive and
    /// global (which has no local thresholds).
    #[must_use]
    pub fn standard() -> Vec<Variant> {
        vec![
            Variant {
                adaptive: true,
                mode: ThresholdMode::Generic,
            },
            Variant {
                adaptive: false,
                mode: ThresholdMode::Generic,
            },
            Variant {
                adaptive: false,
                mode: ThresholdMode::Global,
            },
        ]
    }

    /// The settings of this variant for a quantity of `depth` spaces (all relative thresholds
    /// 1, scaled by the ratio search).
    #[must_use]
    pub fn settings(&self, depth: usize) -> Settings {
        Settings {
            eps: vec![1.0; depth],
            adaptive: self.adaptive,
            mode: self.mode,
        }
    }
}

/// What a directional sweep runs.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DirectionalSweep {
    /// Target ratios (initial / kept), each met within 1 % where the counts allow.
    pub ratios: Vec<f64>,
    /// Thresholding variants.
    pub variants: Vec<Variant>,
    /// Evaluations timed per point (DESIGN §3.5 asks for at least 10⁶; 0 skips timing and
    /// gives NaN).
    pub timing_evals: usize,
}

/// The colorimetric reading of the spectra of a quantity, for [`xyz_error_percent`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct XyzSpec {
    /// The wavelength grid of the values.
    pub grid: WavelengthGrid,
    /// Emitter (EDF) or reflectance (BRDF values read as reflectances under D65).
    pub kind: SpectrumKind,
}

/// The XYZ of every unit impulse on `spec.grid` (XYZ is linear in the spectrum): `xyz(s) =
/// Σᵢ sᵢ·w[i]`.
#[must_use]
pub fn xyz_weights(spec: XyzSpec) -> Vec<[f64; 3]> {
    let n = spec.grid.len;
    (0..n)
        .map(|i| {
            let mut v = vec![0.0; n];
            v[i] = 1.0;
            spec.kind.xyz(&Spectrum::new(spec.grid, v)).to_array()
        })
        .collect()
}

/// Relative XYZ error of a directional spectral quantity, in percent: the solid-angle weighted
/// `sqrt(Σ_T w_T ‖XYZ(f̃_T) − XYZ(f_T)‖² / Σ_T w_T ‖XYZ(f_T)‖²)` over the leaf tuples T, with
/// `recon` the reconstruction (leaf-major, `grid.len` values per leaf, validity scale
/// applied). For one leaf it is [`crate::spectrum::colour::Xyz::relative_error_percent`].
///
/// # Panics
/// If `recon` does not hold `grid.len` values per leaf.
#[must_use]
pub fn xyz_error_percent(table: &Tabulated<Vec<f64>>, recon: &[f64], spec: XyzSpec) -> f64 {
    let w = xyz_weights(spec);
    let m = spec.grid.len;
    assert_eq!(recon.len(), table.leaves.len() * m, "reconstruction length");
    let (mut num, mut den) = (0.0, 0.0);
    for (i, leaf) in table.leaves.iter().enumerate() {
        let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
        for k in 0..m {
            for c in 0..3 {
                a[c] += leaf[k] * w[k][c];
                b[c] += recon[i * m + k] * w[k][c];
            }
        }
        let wt = table.weight(i);
        num += wt * (0..3).map(|c| (b[c] - a[c]).powi(2)).sum::<f64>();
        den += wt * a.iter().map(|x| x * x).sum::<f64>();
    }
    if num == 0.0 {
        0.0
    } else if den == 0.0 {
        f64::INFINITY
    } else {
        100.0 * (num / den).sqrt()
    }
}

/// The point of one compression `c` of `table` (for the GUI's marker, and the sweeps).
/// `xyz` gives the colorimetric reading for spectral quantities (only used when `S` is a
/// spectrum, `Vec<f64>`); `timing_evals` as in [`DirectionalSweep`].
#[must_use]
pub fn directional_point<S: Compressible + Samples>(
    quantity: QuantityClass,
    input: &str,
    table: &Tabulated<S>,
    c: &Compressed<S>,
    target_ratio: f64,
    xyz: Option<XyzSpec>,
    timing_evals: usize,
) -> TradeoffPoint {
    let xyz_error = xyz.and_then(|spec| {
        let m = c.value_len();
        (m == spec.grid.len && m > 1).then(|| {
            // On the grid's samples (an RGB table's coordinates expanded, DESIGN §3.3).
            let spectral = Tabulated {
                kind: table.kind,
                meshes: table.meshes.clone(),
                leaves: table
                    .leaves
                    .iter()
                    .map(|l| leaf_samples(l.samples(), c.plan.as_deref()).into_owned())
                    .collect(),
            };
            let recon: Vec<f64> = reconstruct_all(c).iter().map(|v| v * c.scale).collect();
            xyz_error_percent(&spectral, &recon, spec)
        })
    });
    let variant = Variant {
        adaptive: c.settings.adaptive,
        mode: c.settings.mode,
    };
    let levels: Vec<String> = c.meshes.iter().map(|m| m.level.to_string()).collect();
    let basis = c
        .plan
        .as_ref()
        .map(|p| format!(", {}", p.describe()))
        .unwrap_or_default();
    TradeoffPoint {
        quantity,
        input: input.to_string(),
        method: "waverad".into(),
        setting: format!("{}, level {}{basis}", variant.label(), levels.join("×")),
        target_ratio,
        ratio: c.stats.ratio,
        kept: c.stats.kept,
        bytes: Some(c.stats.bytes),
        e_l1_percent: c.stats.e_l1_percent,
        e_l2_percent: c.stats.e_l2_percent,
        xyz_error_percent: xyz_error,
        analysis_secs: c.stats.analysis_secs,
        eval_us: if timing_evals > 0 {
            time_eval_us(c, timing_evals)
        } else {
            f64::NAN
        },
    }
}

/// Compresses a transformed directional quantity at every ratio of `sweep` for every variant
/// (variant-major) with [`compress_to`], and returns one point per compression (see
/// [`directional_point`]). `on_point` sees each point as it is made; returning
/// `ControlFlow::Break` stops the sweep (the points so far are returned).
///
/// # Panics
/// If `plan` does not match the table's spectra (as [`compress_to`]).
pub fn sweep_directional<S: Compressible + Samples + crate::wavelet::index::Indexable>(
    quantity: QuantityClass,
    input: &str,
    table: &Tabulated<S>,
    transformed: &Transformed<S>,
    plan: Option<Arc<Plan>>,
    xyz: Option<XyzSpec>,
    sweep: &DirectionalSweep,
    mut on_point: impl FnMut(&TradeoffPoint) -> ControlFlow<()>,
) -> Vec<TradeoffPoint> {
    let depth = table.meshes.len() + usize::from(plan.is_some());
    let mut points = Vec::new();
    for v in &sweep.variants {
        let settings = v.settings(depth);
        for &r in &sweep.ratios {
            let c = compress_to(
                table,
                transformed,
                &settings,
                plan.clone(),
                CompressionTarget::Ratio(r),
            );
            let p = directional_point(quantity, input, table, &c, r, xyz, sweep.timing_evals);
            let flow = on_point(&p);
            points.push(p);
            if flow.is_break() {
                return points;
            }
        }
    }
    points
}

/// One setting of a spectrum sweep: a basis choice with a label.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectrumSetting {
    /// The label (`auto`, `haar periodization L3` …).
    pub label: String,
    /// How the basis is chosen.
    pub basis: BasisSpec,
}

impl SpectrumSetting {
    /// The best-basis search over every basis × mode × level.
    #[must_use]
    pub fn auto() -> SpectrumSetting {
        SpectrumSetting {
            label: "auto".into(),
            basis: BasisSpec::Auto,
        }
    }

    /// One basis in periodization mode at `level` (the setting PyWavelets is compared at).
    #[must_use]
    pub fn periodized(name: &str, level: usize) -> SpectrumSetting {
        SpectrumSetting {
            label: format!("{name} periodization L{level}"),
            basis: BasisSpec::Named {
                name: name.into(),
                mode: Some(crate::wavelet::Mode::Periodization),
                level: Some(level),
            },
        }
    }
}

/// Compresses one spectrum at every ratio (keeping round(n / r) coefficients, at least one)
/// for every setting (setting-major) with [`compress_spectrum`]; one point per compression
/// with the figures of [`crate::quantity::SpectrumCompression`] (its `eval_us` is the mean
/// reconstruction time over at least 1000 runs and 20 ms).
///
/// # Errors
/// An unknown basis, or a level too deep for the spectrum's length.
pub fn sweep_spectrum(
    planner: &Planner,
    input: &str,
    s: &Spectrum,
    kind: SpectrumKind,
    ratios: &[f64],
    settings: &[SpectrumSetting],
) -> Result<Vec<TradeoffPoint>, PlanError> {
    let mut points = Vec::new();
    for st in settings {
        for &r in ratios {
            let c = compress_spectrum(planner, s, kind, &st.basis, Target::Ratio(r))?;
            let setting = match st.basis {
                BasisSpec::Auto => format!("auto ({} {} L{})", c.basis, c.mode, c.level),
                BasisSpec::Named { .. } => st.label.clone(),
            };
            points.push(TradeoffPoint {
                quantity: QuantityClass::Spectrum,
                input: input.to_string(),
                method: "waverad".into(),
                setting,
                target_ratio: r,
                ratio: c.ratio,
                kept: c.kept,
                bytes: None,
                e_l1_percent: c.e_l1_percent,
                e_l2_percent: c.e_l2_percent,
                xyz_error_percent: Some(c.xyz_error_percent),
                analysis_secs: c.analysis_secs,
                eval_us: c.eval_us,
            });
        }
    }
    Ok(points)
}

/// One sampling strategy as an error-against-time point: the relative standard deviation of
/// one estimate and the time to draw and evaluate its samples.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SamplingPoint {
    /// The study (`brdf`, `emission`).
    pub study: String,
    /// The strategy (`uniform`, `cosine`, `wavelet L2` …).
    pub strategy: String,
    /// Samples per estimate.
    pub samples: usize,
    /// Relative standard deviation of one estimate, 100·σ/|mean|, percent.
    pub rel_std_percent: f64,
    /// Seconds per estimate (draw and evaluate).
    pub secs_per_estimate: f64,
    /// Samples drawn per second (drawing only, one thread).
    pub samples_per_sec: f64,
}

/// Converts the rows of [`crate::sampling::report::variance_study`] (estimates of `samples`
/// samples each) into points.
#[must_use]
pub fn sampling_points(
    study: &str,
    rows: &[crate::sampling::report::StrategyRow],
    samples: usize,
) -> Vec<SamplingPoint> {
    rows.iter()
        .map(|r| SamplingPoint {
            study: study.into(),
            strategy: r.strategy.clone(),
            samples,
            rel_std_percent: if r.mean != 0.0 {
                100.0 * r.variance.max(0.0).sqrt() / r.mean.abs()
            } else {
                f64::NAN
            },
            secs_per_estimate: r.secs_per_run,
            samples_per_sec: r.samples_per_sec,
        })
        .collect()
}

/// One progressive pass of a render, as `waverad render --stats-json` writes them under
/// `"passes"`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderPass {
    /// Seconds since the render started.
    pub elapsed_s: f64,
    /// Samples per pixel accumulated.
    pub spp: f64,
    /// Mean CIEDE2000 against the reference image.
    pub mean_de2000: f64,
}

/// One photon-map compression ratio, as `waverad render --integrator photon --stats-json`
/// writes them under `"photon"`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhotonRow {
    /// Compression rate of the stored photon spectra, percent (0 = uncompressed).
    pub ratio_percent: f64,
    /// Memory of the photon map, bytes.
    pub memory_bytes: f64,
    /// Seconds of gathering.
    pub gather_seconds: f64,
    /// Mean CIEDE2000 against the reference.
    pub mean_de2000: f64,
    /// Largest CIEDE2000 against the reference.
    pub max_de2000: f64,
    /// Photons stored in the map.
    #[serde(default)]
    pub photons_stored: usize,
    /// Bytes of issue 15's dense reference for the same photons (f32 positions, 4-byte
    /// directions, f32 samples).
    #[serde(default)]
    pub reference_bytes: f64,
    /// `reference_bytes / memory_bytes`.
    #[serde(default)]
    pub memory_ratio: f64,
    /// The k-nearest part of `gather_seconds`.
    #[serde(default)]
    pub knn_seconds: f64,
    /// The map's bytes by part.
    #[serde(default)]
    pub memory: PhotonMemory,
}

/// A photon map's bytes by part, as the stats file records them.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhotonMemory {
    /// Quantised positions and the tree's split axes.
    pub tree_bytes: f64,
    /// Incoming directions.
    pub record_bytes: f64,
    /// Spectra.
    pub spectra_bytes: f64,
}

/// The render statistics file (`--stats-json`); absent parts are empty.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderStats {
    /// Progressive passes.
    #[serde(default)]
    pub passes: Vec<RenderPass>,
    /// Paths traced per second.
    #[serde(default)]
    pub paths_per_second: Option<f64>,
    /// Photon-map rows.
    #[serde(default)]
    pub photon: Vec<PhotonRow>,
}

/// The render time to reach a mean ΔE2000 of `target`: the elapsed time of the first pass at
/// or below it, linearly interpolated in time between that pass and the one before. `None`
/// if no pass reaches it.
#[must_use]
pub fn time_to_de(passes: &[RenderPass], target: f64) -> Option<f64> {
    let i = passes.iter().position(|p| p.mean_de2000 <= target)?;
    if i == 0 {
        return Some(passes[0].elapsed_s);
    }
    let (a, b) = (&passes[i - 1], &passes[i]);
    let f = (a.mean_de2000 - target) / (a.mean_de2000 - b.mean_de2000);
    Some(a.elapsed_s + f * (b.elapsed_s - a.elapsed_s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_to_de_interpolates_between_passes() {
        let p = |t, de| RenderPass {
            elapsed_s: t,
            spp: t,
            mean_de2000: de,
        };
        let passes = [p(1.0, 4.0), p(2.0, 2.0), p(4.0, 0.5)];
        assert_eq!(time_to_de(&passes, 5.0), Some(1.0));
        assert_eq!(time_to_de(&passes, 2.0), Some(2.0));
        // From 2 s at ΔE 2 to 4 s at ΔE 0.5: ΔE 1 is two thirds of the way.
        assert!((time_to_de(&passes, 1.0).unwrap() - (2.0 + 2.0 * 2.0 / 3.0)).abs() < 1e-12);
        assert_eq!(time_to_de(&passes, 0.1), None);
    }

    #[test]
    fn render_stats_parse_with_parts_missing() {
        let s: RenderStats =
            serde_json::from_str(r#"{"passes":[{"elapsed_s":1.5,"spp":4,"mean_de2000":3.2}]}"#)
                .unwrap();
        assert_eq!(s.passes.len(), 1);
        assert!(s.photon.is_empty() && s.paths_per_second.is_none());
    }
}
