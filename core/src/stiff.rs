//! Stiff and extreme cases (issue 8): a suite of inputs at the edges of what the library
//! represents, each run through the public API and summarised as one typed [`StiffRow`] per
//! case and setting, with the bound the row must meet and why.
//!
//! The command line (`waverad report stiff`) prints and saves the rows; `tests/stiff_cases.rs`
//! asserts them ([`StiffRow::check`]): no NaN or infinity, no negative radiance and
//! `max_error ≤ bound`.
//!
//! **Error conventions.** For a reconstructed signal s' of samples s, `max_error` is the
//! peak-normalised L∞ error `max |s' − s| / max |s|` and `mean_error` the relative L2 error
//! `‖s' − s‖ / ‖s‖` (DESIGN §3.5's e(L2) as a fraction, not a percentage); both are absolute
//! when s is identically zero. A row that covers several instances (bases, modes, directions)
//! reports the worst and the mean over them. Rows whose `metric` says otherwise (a flux, a
//! normalisation, a drift) report the worst and the mean of that quantity's deviation.
//! Every spectral reconstruction is the physically valid one of
//! [`crate::quantity::spectrum::valid_reconstruction`] (clamped at zero for non-negative input),
//! so `negative` counts what a caller would receive.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use rand::{RngExt, SeedableRng};

use crate::io::Limits;
use crate::phase::{MieParticle, MieTable, PhaseFunction, henyey_greenstein};
use crate::quantity::directional::{
    Compressed, Settings, compress_table, max_albedo, reconstruct_all,
};
use crate::quantity::edf::{edf_from_candela, luminous_flux_lm};
use crate::quantity::pipeline::{
    CompressionTarget, build_analytic_brdf, build_phase, compress_to, default_settings,
    table_errors,
};
use crate::quantity::spectrum::{BasisSpec, SpectrumKind, compress_spectrum, valid_reconstruction};
use crate::sampling::{edf_tree, sample_cosine_hemisphere};
use crate::spectrum::cie::illuminant;
use crate::spectrum::{Spectrum, WavelengthGrid};
use crate::wavelet::compress::Target;
use crate::wavelet::dwt::{Mode, Plan, Planner, deepest_level};
use crate::wavelet::nested::ThresholdMode;
use crate::wavelet::octa::{Domain, locate};
use crate::wavelet::sphere::SphereMesh;
use crate::wavelet::{Compressed1d, all_bases, compress};

/// One case of the suite, with what it measured and the bound it must meet.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StiffRow {
    /// The case family (one test per family): `lines`, `range`, `brdf`, `phase`, `grazing`,
    /// `subdivision`, `drift`, `lengths`, `ies`.
    pub family: &'static str,
    /// The case.
    pub case: String,
    /// The setting it ran with (basis, level, target …).
    pub setting: String,
    /// What `max_error` and `mean_error` measure.
    pub metric: String,
    /// The worst error (see the module documentation); must be ≤ `bound`.
    pub max_error: f64,
    /// The mean error (reported, not bounded).
    pub mean_error: f64,
    /// NaN or infinite values met in the outputs.
    pub nan_inf: usize,
    /// Negative radiometric values met in the outputs.
    pub negative: usize,
    /// Wall time of the case, seconds.
    pub secs: f64,
    /// The bound on `max_error`.
    pub bound: f64,
    /// Why the bound holds.
    pub bound_reason: String,
}

impl StiffRow {
    /// Whether the row meets its bound: finite errors, no NaN/Inf, no negative values,
    /// `max_error ≤ bound`.
    ///
    /// # Errors
    /// A message naming the case and what failed.
    pub fn check(&self) -> Result<(), String> {
        let who = format!("{} / {} [{}]", self.family, self.case, self.setting);
        if self.nan_inf > 0 {
            return Err(format!("{who}: {} NaN/Inf values", self.nan_inf));
        }
        if self.negative > 0 {
            return Err(format!("{who}: {} negative values", self.negative));
        }
        if !(self.max_error.is_finite() && self.mean_error.is_finite()) {
            return Err(format!(
                "{who}: non-finite error (max {}, mean {})",
                self.max_error, self.mean_error
            ));
        }
        if self.max_error > self.bound {
            return Err(format!(
                "{who}: max error {:.3e} exceeds the bound {:.3e} ({})",
                self.max_error, self.bound, self.bound_reason
            ));
        }
        Ok(())
    }
}

/// The rows of one family and the cases it skipped (with why).
#[derive(Clone, Debug, Default)]
pub struct Family {
    /// The rows.
    pub rows: Vec<StiffRow>,
    /// `SKIPPED: …` notes of cases whose data is absent.
    pub skipped: Vec<String>,
}

/// Where the suite finds its inputs.
#[derive(Clone, Debug)]
pub struct SuiteOptions {
    /// The third-party data directory (`../shared/data`); cases needing it are skipped when
    /// `None` or absent.
    pub shared_data: Option<PathBuf>,
    /// The directory of the IES fixtures (`tests/data/stiff`).
    pub fixtures: PathBuf,
}

/// Why the suite could not run.
#[derive(Debug, thiserror::Error)]
pub enum StiffError {
    /// A fixture is missing or malformed.
    #[error("{path}: {message}")]
    Fixture {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Runs every family.
///
/// # Errors
/// A missing or malformed IES fixture.
pub fn run_all(opts: &SuiteOptions) -> Result<Family, StiffError> {
    let mut all = Family::default();
    let families = [
        line_spectra(opts.shared_data.as_deref()),
        dynamic_range(),
        mirror_brdfs(),
        phase_peaks(),
        grazing(),
        subdivision(8),
        f32_drift(),
        lengths(),
        ies_degenerate(&opts.fixtures)?,
    ];
    for f in families {
        all.rows.extend(f.rows);
        all.skipped.extend(f.skipped);
    }
    Ok(all)
}

// ---------------------------------------------------------------------------------------------
// Helpers.

/// Counts of non-finite and of negative values.
fn bad(values: &[f64]) -> (usize, usize) {
    let nan = values.iter().filter(|v| !v.is_finite()).count();
    let neg = values.iter().filter(|v| **v < 0.0).count();
    (nan, neg)
}

/// (peak-normalised L∞, relative L2) errors of `approx` against `orig`; absolute when `orig`
/// is zero. Optional weights (solid angles) for the L2 error.
fn signal_errors(orig: &[f64], approx: &[f64], w: Option<&[f64]>) -> (f64, f64) {
    let peak = orig.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (mut num, mut den, mut linf) = (0.0, 0.0, 0.0f64);
    for (i, (a, b)) in orig.iter().zip(approx).enumerate() {
        let wi = w.map_or(1.0, |w| w[i]);
        let d = b - a;
        linf = linf.max(d.abs());
        num += wi * d * d;
        den += wi * a * a;
    }
    if peak > 0.0 {
        (linf / peak, (num / den).sqrt())
    } else {
        (linf, num.sqrt())
    }
}

/// Worst and mean of a set of values (NaN propagates to the worst).
fn worst_mean(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (0.0, 0.0);
    }
    let worst = v
        .iter()
        .fold(0.0f64, |m, x| if x.is_nan() { f64::NAN } else { m.max(*x) });
    (worst, v.iter().sum::<f64>() / v.len() as f64)
}

/// Builder of a row from instance errors.
struct RowAcc {
    linf: Vec<f64>,
    l2: Vec<f64>,
    nan: usize,
    neg: usize,
    t0: Instant,
}

impl RowAcc {
    fn new() -> RowAcc {
        RowAcc {
            linf: Vec::new(),
            l2: Vec::new(),
            nan: 0,
            neg: 0,
            t0: Instant::now(),
        }
    }

    /// Adds a reconstruction and its errors against `orig`.
    fn signal(&mut self, orig: &[f64], approx: &[f64], w: Option<&[f64]>) {
        let (n, g) = bad(approx);
        self.nan += n;
        self.neg += g;
        let (a, b) = signal_errors(orig, approx, w);
        self.linf.push(a);
        self.l2.push(b);
    }

    /// Adds one scalar deviation (max and mean taken over them).
    fn value(&mut self, dev: f64) {
        self.linf.push(dev);
        self.l2.push(dev);
    }

    /// Adds output values checked for NaN/Inf and negatives only.
    fn outputs(&mut self, v: &[f64]) {
        let (n, g) = bad(v);
        self.nan += n;
        self.neg += g;
    }

    fn finish(
        self,
        family: &'static str,
        case: &str,
        setting: String,
        metric: &str,
        bound: f64,
        reason: String,
    ) -> StiffRow {
        let (max_error, _) = worst_mean(&self.linf);
        let (_, mean_error) = worst_mean(&self.l2);
        StiffRow {
            family,
            case: case.to_string(),
            setting,
            metric: metric.to_string(),
            max_error,
            mean_error,
            nan_inf: self.nan,
            negative: self.neg,
            secs: self.t0.elapsed().as_secs_f64(),
            bound,
            bound_reason: reason,
        }
    }
}

const SIGNAL_METRIC: &str = "L∞/peak (max), e(L2) (mean)";

/// Every basis whose filter bank reconstructs exactly (all but dmey, whose FIR approximation
/// of the Meyer wavelet does not).
fn exact_bases() -> impl Iterator<Item = &'static Arc<crate::wavelet::Basis>> {
    all_bases().iter().filter(|b| b.name != "dmey")
}

/// Perfect reconstruction of `x` by every exact basis × mode at full depth, through the
/// spectral (clamped) reconstruction.
fn perfect_row(family: &'static str, case: &str, x: &[f64]) -> StiffRow {
    let mut acc = RowAcc::new();
    let n = x.len();
    let level = deepest_level(n).max(1);
    for b in exact_bases() {
        for mode in Mode::ALL {
            let plan = Plan::new(b.clone(), mode, n, level).expect("deepest level is valid");
            acc.signal(x, &round_trip(plan, x), None);
        }
    }
    acc.finish(
        family,
        case,
        format!(
            "{n} samples, every basis but dmey × {} modes, level {level}, keep all",
            Mode::ALL.len()
        ),
        SIGNAL_METRIC,
        1e-8,
        "perfect reconstruction: filter banks invert to ~1e-12 (biorthogonal banks to ~1e-10; \
         the extrapolating modes, smooth and antireflect, to ~3e-9 at level 7)"
            .into(),
    )
}

/// Analysis then synthesis of `x` keeping every coefficient, through the spectral (clamped)
/// reconstruction. The plan is not cached: sweeps over many plans keep nothing alive.
fn round_trip(plan: Plan, x: &[f64]) -> Vec<f64> {
    let plan = Arc::new(plan);
    let kept = plan
        .analyze(x)
        .into_iter()
        .enumerate()
        .map(|(i, v)| (i as u32, v))
        .collect();
    valid_reconstruction(&Compressed1d { plan, kept }, x)
}

/// The a-priori L∞ bound of dropping coefficients: Σ_dropped |c_i|·‖atom_i‖∞ (triangle
/// inequality; clamping a non-negative signal's reconstruction at zero cannot increase a
/// pointwise error), over the peak.
fn dropped_linf_bound(plan: &Plan, x: &[f64], kept: &[(u32, f64)]) -> f64 {
    let coeffs = plan.analyze(x);
    let atoms = plan.atoms();
    let n = plan.len();
    let mut is_kept = vec![false; coeffs.len()];
    for (i, _) in kept {
        is_kept[*i as usize] = true;
    }
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let sum: f64 = coeffs
        .iter()
        .enumerate()
        .filter(|(i, _)| !is_kept[*i])
        .map(|(i, c)| {
            let a = atoms[i * n..(i + 1) * n]
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            c.abs() * a
        })
        .sum();
    if peak > 0.0 { sum / peak } else { sum }
}

/// Keep-`k` compression of `s` through [`compress_spectrum`] with a fixed basis, mode and
/// level, against the a-priori L∞ bound.
fn keep_row(
    family: &'static str,
    case: &str,
    s: &Spectrum,
    basis: &str,
    mode: Mode,
    k: usize,
) -> StiffRow {
    let mut acc = RowAcc::new();
    let n = s.values.len();
    let level = deepest_level(n).max(1);
    let plan = Planner::global()
        .plan(basis, mode, n, level)
        .expect("valid plan");
    let r = compress_spectrum(
        Planner::global(),
        s,
        SpectrumKind::Emitter,
        &BasisSpec::Named {
            name: basis.into(),
            mode: Some(mode),
            level: Some(level),
        },
        Target::Keep(k),
    )
    .expect("valid basis");
    acc.signal(&s.values, &r.reconstruction, None);
    acc.outputs(&[r.xyz_error_percent, r.e_l1_percent, r.e_l2_percent]);
    let bound = dropped_linf_bound(&plan, &s.values, &r.coefficients);
    acc.finish(
        family,
        case,
        format!("{basis}/{mode} level {level}, keep {k} of {n}"),
        SIGNAL_METRIC,
        bound * (1.0 + 1e-9) + 1e-15,
        format!(
            "kept {k} of {n}: L∞ ≤ Σ dropped |c|·‖atom‖∞ / peak = {bound:.3e} (triangle inequality; \
             the clamp at 0 only lowers it); e(L2) {:.3}%",
            r.e_l2_percent
        ),
    )
}

/// A 5 nm line spectrum resampled to 1 nm by Sprague interpolation (as every spectrum is
/// loaded onto a grid): non-negative, and exact at the original nodes.
fn resample_row(case: &str, s: &Spectrum) -> StiffRow {
    let mut acc = RowAcc::new();
    let tab = crate::spectrum::Tabulated {
        wavelengths_nm: s.grid.wavelengths(),
        values: s.values.clone(),
    };
    let step = s.grid.step_nm.round().max(1.0) as usize;
    let fine = WavelengthGrid::from_range(s.grid.start_nm, s.grid.end_nm(), 1.0).expect("grid");
    let r = tab.resample(
        fine,
        crate::spectrum::Interpolation::Sprague,
        crate::spectrum::Extrapolation::Constant,
    );
    acc.outputs(&r.values);
    let nodes: Vec<f64> = (0..s.grid.len).map(|k| r.values[k * step]).collect();
    acc.signal(&s.values, &nodes, None);
    acc.finish(
        "lines",
        case,
        format!(
            "{} nm → 1 nm, Sprague (CIE 167), {} samples",
            s.grid.step_nm, fine.len
        ),
        "values at the original nodes: L∞/peak (max), e(L2) (mean)",
        1e-12,
        "the interpolant passes through the nodes; its swings below zero beside the line are \
         clamped (non-negative input)"
            .into(),
    )
}

/// A Gaussian line of full width at half maximum `fwhm_nm` at `centre_nm` on `grid`.
fn line(grid: WavelengthGrid, centre_nm: f64, fwhm_nm: f64, height: f64) -> Vec<f64> {
    let sigma = fwhm_nm / (8.0 * 2f64.ln()).sqrt();
    (0..grid.len)
        .map(|i| height * (-0.5 * ((grid.wavelength(i) - centre_nm) / sigma).powi(2)).exp())
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Families.

/// Line spectra: CIE F11 (FL11), the measured low-pressure sodium lamp (shared data, skipped
/// when absent), a synthetic sodium doublet at 589.0/589.6 nm on a 0.1 nm grid, single-sample
/// spikes (middle and both ends) and a 1 nm laser line at 532 nm on a 1 nm grid (401 samples).
#[must_use]
pub fn line_spectra(shared: Option<&Path>) -> Family {
    let mut f = Family::default();
    let f11 = illuminant("F11").expect("F11 is shipped").clone();
    f.rows
        .push(perfect_row("lines", "FL11 (cie:F11)", &f11.values));
    f.rows.push(keep_row(
        "lines",
        "FL11 (cie:F11)",
        &f11,
        "haar",
        Mode::Periodization,
        16,
    ));
    f.rows.push(keep_row(
        "lines",
        "FL11 (cie:F11)",
        &f11,
        "sym8",
        Mode::Symmetric,
        16,
    ));
    match shared.map(|d| d.join("spectra/light_sources/LPS.csv")) {
        Some(p) if p.is_file() => {
            let spec = p.display().to_string();
            match crate::spectrum::load::load_native_spectrum(&spec, &Limits::default()) {
                Ok((_, lps)) => {
                    f.rows
                        .push(perfect_row("lines", "LPS (measured)", &lps.values));
                    f.rows.push(resample_row("LPS (measured)", &lps));
                    f.rows.push(keep_row(
                        "lines",
                        "LPS (measured)",
                        &lps,
                        "haar",
                        Mode::Periodization,
                        8,
                    ));
                }
                Err(e) => f.skipped.push(format!("SKIPPED: LPS: {e}")),
            }
        }
        _ => f.skipped.push(
            "SKIPPED: LPS (measured): ../shared/data/spectra/light_sources/LPS.csv is absent"
                .into(),
        ),
    }
    // Sodium D lines: D2 589.0 nm about twice as strong as D1 589.6 nm.
    let g01 = WavelengthGrid::from_range(560.0, 620.0, 0.1).expect("grid");
    let d2 = line(g01, 588.995, 0.2, 2.0);
    let d1 = line(g01, 589.592, 0.2, 1.0);
    let doublet = Spectrum::new(g01, d2.iter().zip(&d1).map(|(a, b)| a + b).collect());
    f.rows.push(perfect_row(
        "lines",
        "LPS doublet 589.0/589.6 nm (synthetic)",
        &doublet.values,
    ));
    f.rows.push(keep_row(
        "lines",
        "LPS doublet 589.0/589.6 nm (synthetic)",
        &doublet,
        "haar",
        Mode::Periodization,
        32,
    ));
    for (name, at) in [
        ("spike at sample 40", 40),
        ("spike at sample 0", 0),
        ("spike at sample 79", 79),
    ] {
        let mut v = vec![0.0; 80];
        v[at] = 1.0;
        let s = Spectrum::new(WavelengthGrid::VISIBLE_80, v);
        f.rows.push(perfect_row("lines", name, &s.values));
        f.rows.push(resample_row(name, &s));
        f.rows
            .push(keep_row("lines", name, &s, "haar", Mode::Periodization, 8));
        f.rows
            .push(keep_row("lines", name, &s, "db4", Mode::Zero, 8));
    }
    let g1 = WavelengthGrid::from_range(380.0, 780.0, 1.0).expect("grid");
    let laser = Spectrum::new(g1, line(g1, 532.0, 1.0, 1.0));
    f.rows.push(perfect_row(
        "lines",
        "laser 532 nm, 1 nm FWHM",
        &laser.values,
    ));
    f.rows.push(keep_row(
        "lines",
        "laser 532 nm, 1 nm FWHM",
        &laser,
        "haar",
        Mode::Periodization,
        16,
    ));
    f.rows.push(keep_row(
        "lines",
        "laser 532 nm, 1 nm FWHM",
        &laser,
        "coif3",
        Mode::Periodization,
        16,
    ));
    f
}

/// Dynamic range and degenerate spectra: a log ramp from 1e-30 to 1e30, D65 scaled by 1e-30 and
/// 1e30 (scale equivariance of the compression), an all-zero and a constant spectrum.
#[must_use]
pub fn dynamic_range() -> Family {
    let mut f = Family::default();
    let grid = WavelengthGrid::VISIBLE_80;
    let ramp: Vec<f64> = (0..80)
        .map(|i| 10f64.powf(-30.0 + 60.0 * i as f64 / 79.0))
        .collect();
    f.rows
        .push(perfect_row("range", "log ramp 1e-30 … 1e30", &ramp));
    f.rows.push(keep_row(
        "range",
        "log ramp 1e-30 … 1e30",
        &Spectrum::new(grid, ramp.clone()),
        "haar",
        Mode::Periodization,
        8,
    ));

    // Scale equivariance: the same relative errors at 1e-30 and 1e30 as at 1.
    let d65 = illuminant("D65").expect("D65").resample(
        grid,
        crate::spectrum::Interpolation::Sprague,
        crate::spectrum::Extrapolation::Constant,
    );
    let mut acc = RowAcc::new();
    for (basis, mode) in [
        ("haar", Mode::Periodization),
        ("sym8", Mode::Symmetric),
        ("bior4.4", Mode::Zero),
    ] {
        let e = |scale: f64, acc: &mut RowAcc| {
            let s = Spectrum::new(grid, d65.values.iter().map(|v| v * scale).collect());
            let r = compress_spectrum(
                Planner::global(),
                &s,
                SpectrumKind::Emitter,
                &BasisSpec::Named {
                    name: basis.into(),
                    mode: Some(mode),
                    level: Some(4),
                },
                Target::ErrorL2Percent(1.0),
            )
            .expect("valid basis");
            acc.outputs(&r.reconstruction);
            acc.outputs(&[r.e_l2_percent, r.xyz_error_percent]);
            (r.kept, r.e_l2_percent, r.xyz_error_percent)
        };
        let unit = e(1.0, &mut acc);
        for scale in [1e-30, 1e30] {
            let got = e(scale, &mut acc);
            let kept_diff = if got.0 == unit.0 { 0.0 } else { 1.0 };
            acc.value(
                kept_diff + (got.1 - unit.1).abs() / unit.1 + (got.2 - unit.2).abs() / unit.2,
            );
        }
    }
    f.rows.push(acc.finish(
        "range",
        "D65 × 1e-30 and × 1e30",
        "haar/per, sym8/sym, bior4.4/zero level 4, e(L2) ≤ 1%".into(),
        "|Δ e(L2)|/e(L2) + |Δ XYZ err|/XYZ err (+1 if the kept count differs), against scale 1",
        1e-9,
        "the transform is linear and the ranking scale-free: only rounding (~1e-15) differs".into(),
    ));

    // All zero: zero in, zero out, for every target and the basis search.
    let zero = Spectrum::constant(grid, 0.0);
    let mut acc = RowAcc::new();
    for target in [
        Target::Keep(1),
        Target::Ratio(20.0),
        Target::Threshold(0.0),
        Target::ErrorL2Percent(1.0),
    ] {
        for spec in [
            BasisSpec::Named {
                name: "db4".into(),
                mode: None,
                level: None,
            },
            BasisSpec::Auto,
        ] {
            if spec == BasisSpec::Auto && !matches!(target, Target::Keep(_)) {
                continue;
            }
            for kind in [SpectrumKind::Emitter, SpectrumKind::Reflectance] {
                let r = compress_spectrum(Planner::global(), &zero, kind, &spec, target)
                    .expect("valid basis");
                acc.signal(&zero.values, &r.reconstruction, None);
                acc.outputs(&[r.e_l1_percent, r.e_l2_percent, r.xyz_error_percent, r.ratio]);
            }
        }
    }
    f.rows.push(acc.finish(
        "range",
        "all-zero spectrum",
        "keep 1, ratio 20, threshold 0, e(L2) 1%; db4 (modes × levels searched) and auto; emitter and reflectance".into(),
        "max |s'| (absolute: the input is zero)",
        0.0,
        "linearity: zero coefficients synthesise exactly zero".into(),
    ));

    // Constant: one coefficient at full depth in periodization, for every basis.
    let c = vec![0.5; 80];
    let mut acc = RowAcc::new();
    let level = deepest_level(80);
    for b in exact_bases() {
        let plan = Planner::global()
            .plan(&b.name, Mode::Periodization, 80, level)
            .expect("plan");
        let r = compress(&plan, &c, Target::Keep(1));
        acc.signal(&c, &valid_reconstruction(&r, &c), None);
    }
    f.rows.push(
        acc.finish(
            "range",
            "constant 0.5",
            format!("every basis but dmey, periodization level {level}, keep 1 of 80"),
            SIGNAL_METRIC,
            1e-9,
            "periodic extension of a constant is constant: every detail vanishes and the single \
         approximation coefficient carries it all"
                .into(),
        ),
    );
    f
}

/// Mirror-like BRDF peaks: a modified-Phong plastic whose lobe peak is 10^6 times its diffuse
/// part (resolved lobe, n = 200, and a near-mirror lobe, n = 10^6), Ward and GGX at the
/// smallest roughness the parser accepts. Compressed to e(L2) ≤ 5 %, and the albedo guarantee.
#[must_use]
pub fn mirror_brdfs() -> Family {
    let mut f = Family::default();
    let grid = WavelengthGrid::from_range(400.0, 700.0, 30.0).expect("grid");
    // plastic: peak ks(n+2)/(2π), diffuse (1 − ks)ρ/π.
    let cases = [
        (
            "plastic:color=1e-4:ks=0.5:n=200",
            "lobe peak/diffuse = 16.1/1.6e-5 ≈ 1.0e6",
        ),
        (
            "plastic:color=0.5:ks=0.5:n=1000000",
            "lobe peak/diffuse ≈ 1.0e6, lobe ~1e-3 rad wide",
        ),
        (
            "ward:color=0.01:rs=0.5:ax=0.001:ay=0.001",
            "lobe peak/diffuse = 4.0e4/3.2e-3 ≈ 1.3e7",
        ),
        ("ggx:copper:alpha=0.001", "D peak/off-peak = 1/α⁴ = 1e12"),
    ];
    for (spec, ratio) in cases {
        let t0 = Instant::now();
        let b =
            build_analytic_brdf(spec, grid, 2, 3, "haar", Mode::Periodization).expect("valid spec");
        let table: Vec<f64> = b.table.leaves.concat();
        let mut acc = RowAcc::new();
        acc.outputs(&table);
        let c = compress_to(
            &b.table,
            &b.transformed,
            &default_settings(3),
            Some(b.plan.clone()),
            CompressionTarget::ErrorL2Percent(5.0),
        );
        let recon: Vec<f64> = reconstruct_all(&c).iter().map(|v| v * c.scale).collect();
        acc.outputs(&recon);
        let e = table_errors(&b.table, &recon);
        acc.value(e.e_l2_percent / 100.0);
        let mut row = acc.finish(
            "brdf",
            spec,
            format!(
                "levels 2 (in) × 3 (out), {} λ, haar, adaptive generic, target e(L2) ≤ 5% ({ratio})",
                grid.len
            ),
            "e(L2) of the compressed, clamped, albedo-scaled BRDF (fraction)",
            0.05,
            format!(
                "error target 5%: the threshold search keeps the fewest coefficients meeting it \
                 (kept {} of {}, ratio {:.1})",
                c.stats.kept, c.stats.initial, c.stats.ratio
            ),
        );
        row.secs = t0.elapsed().as_secs_f64();
        f.rows.push(row);
        // Albedo: never above the input's.
        let mut acc = RowAcc::new();
        let m = grid.len;
        let a_in = max_albedo(&b.table, |i| b.table.leaves[i].clone());
        let a_out = max_albedo(&b.table, |i| recon[i * m..(i + 1) * m].to_vec());
        acc.outputs(&[a_in, a_out]);
        acc.value((a_out / a_in - 1.0).max(0.0));
        f.rows.push(acc.finish(
            "brdf",
            spec,
            format!("max directional albedo, input {a_in:.4}, compressed {a_out:.4}"),
            "relative excess of the compressed max albedo over the input's",
            1e-12,
            "the compressed BRDF is scaled by a_in/a_out whenever the clamp adds energy (DESIGN §3.4)"
                .into(),
        ));
    }
    f
}

/// Simpson's rule over [a, b] with `n` (even) intervals.
fn simpson(a: f64, b: f64, n: usize, f: impl Fn(f64) -> f64) -> f64 {
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += w * f(a + i as f64 * h);
    }
    s * h / 3.0
}

/// Strongly peaked phase functions: Henyey–Greenstein with g = ±0.999 and the exact Mie phase
/// function of a 5 µm water droplet at 550 nm (x ≈ 57).
#[must_use]
pub fn phase_peaks() -> Family {
    let mut f = Family::default();
    for g in [0.999f64, -0.999] {
        // Normalisation and mean cosine in v = ln(1 + g² − 2gμ), where the integrand
        // (1 − g²)/(8π|g|)·e^{−v/2} is smooth (an independent quadrature of the API's p(μ)).
        let mut acc = RowAcc::new();
        let (v0, v1) = ((1.0 - g).powi(2).ln(), (1.0 + g).powi(2).ln());
        let (lo, hi) = (v0.min(v1), v0.max(v1));
        let mu_of = |v: f64| (1.0 + g * g - v.exp()) / (2.0 * g);
        let jac = |v: f64| v.exp() / (2.0 * g.abs());
        let norm = simpson(lo, hi, 4000, |v| {
            2.0 * PI * henyey_greenstein(mu_of(v), g) * jac(v)
        });
        let mean = simpson(lo, hi, 4000, |v| {
            2.0 * PI * mu_of(v) * henyey_greenstein(mu_of(v), g) * jac(v)
        });
        acc.outputs(&[norm, henyey_greenstein(1.0, g), henyey_greenstein(-1.0, g)]);
        acc.nan += usize::from(!mean.is_finite());
        acc.value((norm - 1.0).abs());
        acc.value((mean - g).abs());
        f.rows.push(
            acc.finish(
                "phase",
                &format!("HG g = {g}"),
                "2π∫p dμ and 2π∫μ p dμ by Simpson (4000 intervals) in v = ln(1 + g² − 2gμ)".into(),
                "|norm − 1| and |mean cosine − g|",
                1e-10,
                "HG is normalised with mean cosine g exactly; the substituted integrand is smooth"
                    .into(),
            ),
        );
        // Sampling: stratified u over [0, 1), pdf finite and positive, mean μ = g.
        let mut acc = RowAcc::new();
        let p = PhaseFunction::HenyeyGreenstein { g };
        let n = 200_000;
        let (mut sum_mu, mut missing) = (0.0, 0usize);
        let mut pdfs = Vec::with_capacity(n + 2);
        for i in 0..n {
            let u = [(i as f64 + 0.5) / n as f64, 0.37];
            match p.sample(u) {
                Some(s) => {
                    sum_mu += s.mu;
                    pdfs.push(s.pdf);
                }
                None => missing += 1,
            }
        }
        for u0 in [0.0, 1.0 - f64::EPSILON] {
            match p.sample([u0, 0.5]) {
                Some(s) => pdfs.push(s.pdf),
                None => missing += 1,
            }
        }
        acc.outputs(&pdfs);
        acc.nan += missing;
        acc.value((sum_mu / n as f64 - g).abs());
        f.rows.push(
            acc.finish(
                "phase",
                &format!("HG g = {g} sampling"),
                format!("{n} stratified u₀ (midpoints) and the ends 0, 1 − ε"),
                "|mean sampled μ − g|",
                1e-6,
                "midpoint rule of the inverse CDF μ(u): O(1/n²) away from the peak, whose cell \
             contributes ≤ 2/n"
                    .into(),
            ),
        );
        // Tabulated and compressed on sphere × sphere.
        let t0 = Instant::now();
        let built = build_phase(format!("hg {g}"), |mu| henyey_greenstein(mu, g), 2);
        let mut acc = RowAcc::new();
        acc.outputs(&built.table.leaves);
        let c = compress_to(
            &built.table,
            &built.transformed,
            &default_settings(2),
            None,
            CompressionTarget::ErrorL2Percent(5.0),
        );
        let recon = reconstruct_all(&c);
        acc.outputs(&recon);
        acc.value(table_errors(&built.table, &recon).e_l2_percent / 100.0);
        let mut row = acc.finish(
            "phase",
            &format!("HG g = {g} compressed"),
            format!(
                "sphere × sphere level 2, target e(L2) ≤ 5% (kept {} of {})",
                c.stats.kept, c.stats.initial
            ),
            "e(L2) of the compressed, clamped table (fraction)",
            0.05,
            "error target 5%: the threshold search keeps the fewest coefficients meeting it".into(),
        );
        row.secs = t0.elapsed().as_secs_f64();
        f.rows.push(row);
    }

    // Mie: 5 µm water droplet (n = 1.33, k = 0) in air at 550 nm.
    let t0 = Instant::now();
    let particle = MieParticle {
        radius_um: 5.0,
        n: 1.33,
        k: 0.0,
        lambda_nm: 550.0,
        medium: 1.0,
    };
    let table = MieTable::for_particle(particle).expect("valid particle");
    let sol = table.solution();
    let mut acc = RowAcc::new();
    acc.outputs(&[sol.q_ext(), sol.q_sca(), sol.asymmetry()]);
    acc.value((sol.q_ext() - sol.q_sca()).abs() / sol.q_ext());
    let exact = |theta: f64| 2.0 * PI * sol.phase(theta.cos()) * theta.sin();
    let norm_exact = simpson(0.0, PI, 40_000, exact);
    acc.value((norm_exact - 1.0).abs());
    let norm_table = simpson(0.0, PI, 40_000, |t| {
        2.0 * PI * table.eval(t.cos()) * t.sin()
    });
    acc.value((norm_table - 1.0).abs());
    acc.value((table.mean_cosine() - sol.asymmetry()).abs());
    let mut samples = Vec::new();
    for i in 0..2000 {
        let mu = table.sample_mu((i as f64 + 0.5) / 2000.0);
        samples.push(table.eval(mu));
    }
    acc.outputs(&samples);
    let mut row = acc.finish(
        "phase",
        "Mie 5 µm water droplet",
        format!(
            "n = 1.33, λ = 550 nm, x = {:.2}, {} terms, Q_ext = {:.4}, g = {:.4}",
            sol.size_parameter(),
            sol.n_terms(),
            sol.q_ext(),
            sol.asymmetry()
        ),
        "|Q_abs|/Q_ext; |2π∫p dμ − 1| (series and table, Simpson 40,000 in θ); |g_table − g|",
        1e-5,
        "no absorption (k = 0) so Q_ext = Q_sca; p = (|S1|² + |S2|²)/(2πx²Q_sca) is normalised; \
         the table renormalises its log-linear interpolant (nodes every 0.25° or finer)"
            .into(),
    );
    row.secs = t0.elapsed().as_secs_f64();
    f.rows.push(row);
    let t0 = Instant::now();
    let built = build_phase("mie 5um".into(), |mu| table.eval(mu), 2);
    let mut acc = RowAcc::new();
    acc.outputs(&built.table.leaves);
    let c = compress_to(
        &built.table,
        &built.transformed,
        &default_settings(2),
        None,
        CompressionTarget::ErrorL2Percent(5.0),
    );
    let recon = reconstruct_all(&c);
    acc.outputs(&recon);
    acc.value(table_errors(&built.table, &recon).e_l2_percent / 100.0);
    let mut row = acc.finish(
        "phase",
        "Mie 5 µm water droplet compressed",
        format!(
            "sphere × sphere level 2, target e(L2) ≤ 5% (kept {} of {})",
            c.stats.kept, c.stats.initial
        ),
        "e(L2) of the compressed, clamped table (fraction)",
        0.05,
        "error target 5%: the threshold search keeps the fewest coefficients meeting it".into(),
    );
    row.secs = t0.elapsed().as_secs_f64();
    f.rows.push(row);
    f
}

/// Directions at grazing incidence: θ = 90° − 10^−k degrees (k = 0 … 12), θ = π/2 as computed
/// and z = 0 exactly, at 8 azimuths.
fn grazing_dirs() -> Vec<DVec3> {
    let mut out = Vec::new();
    for j in 0..8 {
        let phi = (j as f64 + 0.3) * PI / 4.0;
        let mut thetas: Vec<f64> = (0..=12)
            .map(|k| (90.0 - 10f64.powi(-k)).to_radians())
            .collect();
        thetas.push(PI / 2.0);
        for t in thetas {
            out.push(DVec3::new(
                t.sin() * phi.cos(),
                t.sin() * phi.sin(),
                t.cos(),
            ));
        }
        out.push(DVec3::new(phi.cos(), phi.sin(), 0.0));
    }
    out
}

/// Grazing incidence: mesh lookup at the horizon against the independent descent, analytic
/// BRDFs and their lossless compressed form evaluated at grazing pairs, conductor Fresnel at
/// cos θ → 0, cosine sampling at the disk edge.
#[must_use]
pub fn grazing() -> Family {
    let mut f = Family::default();
    let dirs = grazing_dirs();
    // Lookup.
    let mut acc = RowAcc::new();
    let mesh = SphereMesh::shared(Domain::Hemisphere, 5);
    let mut wrong = 0usize;
    for d in &dirs {
        for level in 0..=5 {
            let a = mesh.locate_at(*d, level);
            let b = locate(Domain::Hemisphere, *d, level).map(|t| t.index as usize);
            if a.is_none() || a != b {
                wrong += 1;
            }
        }
    }
    acc.value(wrong as f64 / (dirs.len() * 6) as f64);
    f.rows.push(acc.finish(
        "grazing",
        "hemisphere lookup at θ → 90°",
        format!("{} directions × levels 0–5", dirs.len()),
        "fraction of directions not found or found in another triangle than octa::locate",
        0.0,
        "z ≥ 0 is inside the hemisphere and both descents apply the same edge tests".into(),
    ));
    // BRDFs at grazing pairs: analytic values finite and non-negative; the lossless compressed
    // form returns the tabulated leaf of the located pair.
    let grid = WavelengthGrid::from_range(400.0, 700.0, 50.0).expect("grid");
    for spec in [
        "ggx:copper:alpha=0.1",
        "ggx:gold:alpha=0.001",
        "plastic:ks=0.5:n=1000",
        "ward:ax=0.001:ay=0.5",
        "velvet:r=0.05",
        "retro:n=1000",
    ] {
        let mut acc = RowAcc::new();
        let b =
            build_analytic_brdf(spec, grid, 2, 2, "haar", Mode::Periodization).expect("valid spec");
        let model = crate::brdf::AnalyticBrdf::parse(spec, grid).expect("valid spec");
        let lossless = Settings {
            eps: vec![0.0; 3],
            adaptive: false,
            mode: ThresholdMode::Generic,
        };
        let c: Compressed<Vec<f64>> =
            compress_table(&b.table, &b.transformed, &lossless, Some(b.plan.clone()));
        let mut s = c.scratch();
        let mut out = vec![0.0; grid.len];
        let mut val = vec![0.0; grid.len];
        let n_out = b.table.meshes[1].len();
        let (mut leaves, mut evals) = (Vec::new(), Vec::new());
        for wi in &dirs {
            for wo in dirs.iter().step_by(3) {
                model.eval(*wi, *wo, &mut val);
                acc.outputs(&val);
                c.eval_with_scratch(&[*wi, *wo], &mut out, &mut s);
                let (Some(i), Some(o)) = (
                    b.table.meshes[0].locate_at(*wi, 2),
                    b.table.meshes[1].locate_at(*wo, 2),
                ) else {
                    acc.nan += 1;
                    continue;
                };
                leaves.extend(b.table.leaves[i * n_out + o].iter().map(|v| v * c.scale));
                evals.extend_from_slice(&out);
            }
        }
        acc.signal(&leaves, &evals, None);
        f.rows.push(acc.finish(
            "grazing",
            spec,
            "level 2×2, lossless (ε = 0), θi, θo → 90°".into(),
            "compressed eval against the tabulated leaf of the located pair, over all pairs: L∞/peak (max), e(L2) (mean)",
            1e-6,
            "zero thresholds keep every coefficient: the O(L) path evaluation is the leaf value \
             up to the f32 rounding of the stored values"
                .into(),
        ));
    }
    // Fresnel and cosine sampling at the edge.
    let mut acc = RowAcc::new();
    let mut vals = Vec::new();
    for k in 0..=15 {
        let c = 10f64.powi(-k);
        for (n, kk) in [(0.27, 2.78), (1.1, 6.9), (1.5, 0.0)] {
            vals.push(crate::brdf::fresnel_conductor(c, n, kk));
        }
    }
    for (n, kk) in [(0.27, 2.78), (1.1, 6.9), (1.5, 0.0)] {
        acc.value((crate::brdf::fresnel_conductor(0.0, n, kk) - 1.0).abs());
    }
    acc.outputs(&vals);
    acc.outputs(&vals.iter().map(|v| 1.0 - v).collect::<Vec<f64>>());
    let mut zs = Vec::new();
    for a in [0.0, 1e-300, 1e-16, 0.5, 1.0 - f64::EPSILON, 1.0] {
        for b in [0.0, 0.5, 1.0 - f64::EPSILON, 1.0] {
            let d = sample_cosine_hemisphere([a, b]);
            zs.push(d.z);
            acc.value((d.length() - 1.0).abs());
        }
    }
    acc.outputs(&zs);
    f.rows.push(
        acc.finish(
            "grazing",
            "conductor Fresnel and cosine sampling at the horizon",
            "cos θ = 10^-k (k = 0…15) and 0; Cu, Au, dielectric 1.5; disk-edge u".into(),
            "|F(cos θ = 0) − 1| and |‖ω‖ − 1| of cosine samples",
            1e-12,
            "every Fresnel reflectance is 1 at grazing incidence; samples lie on the unit sphere"
                .into(),
        ),
    );
    f
}

/// Subdivision levels 0 … `max_level`: solid angles sum to 4π, the spherical Haar transform
/// inverts and preserves energy, lookups agree with the independent descent.
#[must_use]
pub fn subdivision(max_level: usize) -> Family {
    let mut f = Family::default();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(8);
    for level in 0..=max_level {
        let mut acc = RowAcc::new();
        let mesh = SphereMesh::new(Domain::Sphere, level);
        let n = mesh.len();
        let areas = mesh.leaf_areas();
        let total: f64 = areas.iter().sum();
        acc.outputs(areas);
        let min_area = areas.iter().fold(f64::INFINITY, |m, a| m.min(*a));
        if min_area.is_nan() || min_area <= 0.0 {
            acc.neg += 1;
        }
        acc.value((total / (4.0 * PI) - 1.0).abs());
        let x: Vec<f64> = (0..n).map(|_| rng.random::<f64>() + 0.1).collect();
        let c = mesh.analyze(&x);
        let energy_in: f64 = x.iter().zip(areas).map(|(v, a)| v * v * a).sum();
        let energy_c: f64 = c.iter().map(|v| v * v).sum();
        acc.value((energy_c / energy_in - 1.0).abs());
        let back = mesh.synthesize(&c);
        acc.signal(&x, &back, Some(areas));
        let mut wrong = 0usize;
        for _ in 0..2000 {
            let d = crate::sampling::sample_uniform(Domain::Sphere, [rng.random(), rng.random()]);
            let a = mesh.locate_at(d, level);
            let b = locate(Domain::Sphere, d, level).map(|t| t.index as usize);
            if a.is_none() || a != b {
                wrong += 1;
            }
        }
        acc.value(wrong as f64);
        f.rows.push(acc.finish(
            "subdivision",
            &format!("sphere level {level}"),
            format!("{n} triangles, seeded values in [0.1, 1.1), 2000 seeded lookups"),
            "|ΣΩ/4π − 1|, |Σc²/Σ a f² − 1|, round-trip L∞/peak, lookups differing from octa::locate",
            1e-11,
            format!(
                "exact spherical excess; {level} orthogonal Householder levels, each ~1e-16 \
                 relative; both descents apply the same edge tests"
            ),
        ));
    }
    f
}

/// f32 against f64 accumulation: photon spectra summed as wavelet coefficients (the photon
/// map's gather) and as samples, for 500, 10⁴ and 10⁶ photons, against a rigorous bound.
#[must_use]
pub fn f32_drift() -> Family {
    let mut f = Family::default();
    let grid = WavelengthGrid::VISIBLE_80;
    let n = grid.len;
    let plan = Planner::global()
        .plan("haar", Mode::Periodization, n, deepest_level(n))
        .expect("plan");
    let atoms = plan.atoms();
    let atom_inf: Vec<f64> = (0..plan.coeff_len())
        .map(|i| {
            atoms[i * n..(i + 1) * n]
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()))
        })
        .collect();
    // A pool of photon spectra: CIE illuminants tinted by seeded smooth factors, compressed
    // to 16 coefficients each.
    let mut rng = rand_pcg::Pcg64::seed_from_u64(32);
    let names = ["A", "D65", "F2", "F7", "F11", "E", "D50", "F4"];
    let pool: Vec<Vec<(u32, f64)>> = (0..64)
        .map(|i| {
            let base = illuminant(names[i % names.len()])
                .expect("shipped")
                .resample(
                    grid,
                    crate::spectrum::Interpolation::Sprague,
                    crate::spectrum::Extrapolation::Constant,
                );
            let (a, b): (f64, f64) = (rng.random(), rng.random());
            let x: Vec<f64> = (0..n)
                .map(|k| base.values[k] * (1.0 + a * (k as f64 * 0.1 + 6.0 * b).sin()).max(0.05))
                .collect();
            compress(&plan, &x, Target::Keep(16)).kept
        })
        .collect();
    let u32_ = f64::from(f32::EPSILON) / 2.0;
    for photons in [500usize, 10_000, 1_000_000] {
        let t0 = Instant::now();
        let mut acc = RowAcc::new();
        let mut c64 = vec![0.0f64; plan.coeff_len()];
        let mut c32 = vec![0.0f32; plan.coeff_len()];
        let mut abs_sum = vec![0.0f64; plan.coeff_len()];
        for _ in 0..photons {
            let p = &pool[rng.random_range(0..pool.len())];
            let power = 10f64.powf(rng.random_range(-2.0..2.0));
            for &(i, v) in p {
                let x = v * power;
                c64[i as usize] += x;
                c32[i as usize] += x as f32;
                abs_sum[i as usize] += x.abs();
            }
        }
        let r64 = plan.synthesize(&c64);
        let c32_64: Vec<f64> = c32.iter().map(|v| f64::from(*v)).collect();
        let r32 = plan.synthesize(&c32_64);
        acc.signal(&r64, &r32, None);
        // Each f32 coefficient sum carries at most γ_N·Σ|x| (N roundings of inputs and partial
        // sums, Higham 2002 §4.2); through the synthesis each adds |Δc_i|·‖atom_i‖∞.
        let nn = photons as f64;
        let gamma = nn * u32_ / (1.0 - nn * u32_);
        let peak = r64.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let bound: f64 = abs_sum
            .iter()
            .zip(&atom_inf)
            .map(|(s, a)| gamma * s * a)
            .sum::<f64>()
            / peak;
        let mut row = acc.finish(
            "drift",
            &format!("{photons} photon spectra, coefficient sums"),
            "haar/per level 7, 16 of 80 kept per photon, powers 10^U(−2, 2), f32 vs f64 sums"
                .into(),
            "f32-summed reconstruction against the f64 one: L∞/peak (max), e(L2) (mean)",
            bound,
            format!(
                "recursive f32 summation: |Δc| ≤ γ_N Σ|c| with γ_N = Nu/(1 − Nu), u = 2^-24 \
                 (Higham, Accuracy and Stability, §4.2), through ‖atom‖∞: {bound:.3e}"
            ),
        );
        row.secs = t0.elapsed().as_secs_f64();
        f.rows.push(row);
    }
    // Samples: the same photons reconstructed once each, summed as f32 and f64 samples.
    for photons in [500usize, 100_000] {
        let t0 = Instant::now();
        let mut acc = RowAcc::new();
        let recon: Vec<Vec<f64>> = pool
            .iter()
            .map(|kept| {
                let mut c = vec![0.0; plan.coeff_len()];
                for &(i, v) in kept {
                    c[i as usize] = v;
                }
                plan.synthesize(&c)
                    .into_iter()
                    .map(|v| v.max(0.0))
                    .collect()
            })
            .collect();
        let mut s64 = vec![0.0f64; n];
        let mut s32 = vec![0.0f32; n];
        for _ in 0..photons {
            let r = &recon[rng.random_range(0..recon.len())];
            let power = 10f64.powf(rng.random_range(-2.0..2.0));
            for k in 0..n {
                s64[k] += r[k] * power;
                s32[k] += (r[k] * power) as f32;
            }
        }
        let s32_64: Vec<f64> = s32.iter().map(|v| f64::from(*v)).collect();
        acc.signal(&s64, &s32_64, None);
        let nn = photons as f64;
        let gamma = nn * u32_ / (1.0 - nn * u32_);
        let mut row = acc.finish(
            "drift",
            &format!("{photons} photon spectra, sample sums"),
            "clamped reconstructions summed per wavelength, f32 vs f64".into(),
            "f32 sums against f64: L∞/peak (max), e(L2) (mean)",
            gamma,
            format!(
                "non-negative terms: relative error ≤ γ_N = Nu/(1 − Nu) = {gamma:.3e} per \
                 wavelength (Higham §4.2), the peak wavelength's relative error bounds L∞/peak"
            ),
        );
        row.secs = t0.elapsed().as_secs_f64();
        f.rows.push(row);
    }
    f
}

/// Signal lengths 1, 2, 3 and primes up to 401: every exact basis × mode × level round-trips;
/// the spectrum compression with a basis search on grids of 1, 2 and 3 samples.
#[must_use]
pub fn lengths() -> Family {
    let mut f = Family::default();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    for n in [1usize, 2, 3, 5, 7, 11, 13, 31, 79, 97, 401] {
        let mut acc = RowAcc::new();
        let x: Vec<f64> = (0..n).map(|_| rng.random::<f64>() + 0.01).collect();
        let top = deepest_level(n).max(1);
        let mut plans = 0;
        for b in exact_bases() {
            for mode in Mode::ALL {
                for level in 1..=top {
                    let plan =
                        Plan::new(b.clone(), mode, n, level).expect("level within the deepest");
                    acc.signal(&x, &round_trip(plan, &x), None);
                    plans += 1;
                }
            }
        }
        f.rows.push(
            acc.finish(
                "lengths",
                &format!("length {n}"),
                format!(
                    "{plans} plans: every basis but dmey × {} modes × levels 1–{top}, keep all",
                    Mode::ALL.len()
                ),
                SIGNAL_METRIC,
                1e-8,
                "perfect reconstruction at any length (odd lengths padded in periodization; the \
             extrapolating modes, smooth and antireflect, amplify rounding to ~4e-9)"
                    .into(),
            ),
        );
    }
    let mut acc = RowAcc::new();
    for len in [1usize, 2, 3] {
        let grid = WavelengthGrid {
            start_nm: 550.0,
            step_nm: 5.0,
            len,
        };
        let s = Spectrum::new(grid, (0..len).map(|i| 1.0 + i as f64).collect());
        for target in [Target::Keep(1), Target::ErrorL2Percent(1.0)] {
            let r = compress_spectrum(
                Planner::global(),
                &s,
                SpectrumKind::Emitter,
                &BasisSpec::Auto,
                target,
            )
            .expect("a non-empty spectrum");
            acc.outputs(&[r.e_l1_percent, r.e_l2_percent, r.xyz_error_percent, r.ratio]);
            if matches!(target, Target::ErrorL2Percent(_)) {
                acc.signal(&s.values, &r.reconstruction, None);
            } else {
                acc.outputs(&r.reconstruction);
            }
        }
    }
    f.rows.push(acc.finish(
        "lengths",
        "spectrum compression on 1, 2, 3 samples",
        "auto basis search, keep 1 and e(L2) ≤ 1%".into(),
        "e(L2) ≤ 1% rows: L∞/peak (max), e(L2) (mean)",
        3f64.sqrt() * 0.01,
        "the e(L2) ≤ 1% target is met, and L∞/peak ≤ √n·e(L2) ≤ √3·1% for n ≤ 3".into(),
    ));
    f
}

/// IES files with one plane (type C axial; a single vertical angle too) and all-zero values:
/// parsed, turned into a D65 EDF at level 4, compressed 16:1 and sampled for photon emission.
///
/// # Errors
/// A missing or malformed fixture.
pub fn ies_degenerate(fixtures: &Path) -> Result<Family, StiffError> {
    let mut f = Family::default();
    let grid = WavelengthGrid::VISIBLE_80;
    let d65 = illuminant("D65").expect("D65").resample(
        grid,
        crate::spectrum::Interpolation::Sprague,
        crate::spectrum::Extrapolation::Constant,
    );
    // (file, exact flux in lm, why)
    let cases = [
        (
            "one_plane_cosine_2002.ies",
            1000.0 * PI,
            "I(V) = 1000 cos V below the horizon: Φ = π·1000 lm",
        ),
        (
            "one_plane_one_angle_2002.ies",
            0.0,
            "a single vertical angle: the intensity is zero almost everywhere",
        ),
        ("all_zero_2002.ies", 0.0, "all candela values are zero"),
    ];
    for (file, exact, why) in cases {
        let t0 = Instant::now();
        let path = fixtures.join(file);
        let (ies, _lints) =
            crate::io::ies::read(&path, &Limits::default()).map_err(|e| StiffError::Fixture {
                path: path.clone(),
                message: e.to_string(),
            })?;
        let mut acc = RowAcc::new();
        let table =
            edf_from_candela(|d| ies.candela(d), &d65, 4, 4).map_err(|e| StiffError::Fixture {
                path: path.clone(),
                message: e.to_string(),
            })?;
        let leaves = table.leaves.concat();
        acc.outputs(&leaves);
        let flux = luminous_flux_lm(&table, grid);
        let flux_ies = ies.flux_lm();
        acc.outputs(&[flux, flux_ies]);
        let rel = |v: f64| {
            if exact > 0.0 {
                (v / exact - 1.0).abs()
            } else {
                v.abs()
            }
        };
        acc.value(rel(flux));
        acc.value(rel(flux_ies));
        let bound = if exact > 0.0 { 2e-3 } else { 0.0 };
        let mut row = acc.finish(
            "ies",
            file,
            format!(
                "D65 EDF level 4 (4×4 points a triangle): {flux:.3} lm; IES trapezoids {flux_ies:.3} lm; exact {exact:.3} lm"
            ),
            if exact > 0.0 {
                "relative flux error of the EDF and of the IES trapezoid rule"
            } else {
                "absolute flux of the EDF and of the IES trapezoid rule (lm)"
            },
            bound,
            if exact > 0.0 {
                format!("{why}; midpoint quadrature O(h²) on 2048 triangles and trapezoids on 5° steps: ≤ 0.2%")
            } else {
                format!("{why}: the flux is exactly 0")
            },
        );
        row.secs = t0.elapsed().as_secs_f64();
        f.rows.push(row);
        // Compression to an error target.
        let t0 = Instant::now();
        let mut acc = RowAcc::new();
        let transformed = crate::quantity::directional::transform(&table);
        let plan = Planner::global()
            .plan("haar", Mode::Periodization, grid.len, 4)
            .expect("plan");
        let c = compress_to(
            &table,
            &transformed,
            &default_settings(2),
            Some(plan),
            CompressionTarget::ErrorL2Percent(2.0),
        );
        let recon = reconstruct_all(&c);
        acc.outputs(&recon);
        acc.outputs(&[c.stats.e_l1_percent, c.stats.e_l2_percent, c.stats.ratio]);
        let e = table_errors(&table, &recon);
        acc.value(if exact > 0.0 {
            e.e_l2_percent / 100.0
        } else {
            recon.iter().fold(0.0f64, |m, v| m.max(v.abs()))
        });
        let mut row = acc.finish(
            "ies",
            file,
            format!(
                "EDF compressed to e(L2) ≤ 2% (kept {} of {})",
                c.stats.kept, c.stats.initial
            ),
            if exact > 0.0 {
                "e(L2) of the compressed, clamped EDF (fraction)"
            } else {
                "max |reconstruction| (absolute: the EDF is zero)"
            },
            if exact > 0.0 { 0.02 } else { 0.0 },
            if exact > 0.0 {
                "error target 2%: the threshold search keeps the fewest coefficients meeting it"
                    .into()
            } else {
                "zero in, zero out (linearity)".into()
            },
        );
        row.secs = t0.elapsed().as_secs_f64();
        f.rows.push(row);
        // Photon emission from the compressed EDF's sampling tree.
        let t0 = Instant::now();
        let mut acc = RowAcc::new();
        let tree = edf_tree(&c, grid, 4, 0.05);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(63);
        let mut pdfs = Vec::new();
        let mut missing = 0usize;
        for _ in 0..4000 {
            match tree.sample([rng.random(), rng.random(), rng.random()]) {
                Some(s) => {
                    pdfs.push(s.pdf);
                    acc.value((tree.pdf(s.dir) / s.pdf - 1.0).abs());
                }
                None => missing += 1,
            }
        }
        acc.outputs(&pdfs);
        acc.nan += missing;
        let mut row = acc.finish(
            "ies",
            file,
            "4000 seeded photons from the EDF tree (level 4, 5% uniform defensive)".into(),
            "|pdf(ω) / sampled pdf − 1|",
            1e-12,
            if exact > 0.0 {
                "the density the sampler reports is the one pdf() evaluates (points on edges have measure zero)".into()
            } else {
                "an all-zero tree samples its uniform fallback, with the fallback's exact pdf".into()
            },
        );
        row.secs = t0.elapsed().as_secs_f64();
        f.rows.push(row);
    }
    Ok(f)
}

/// The rows as CSV (header and one line per row).
#[must_use]
pub fn to_csv(rows: &[StiffRow]) -> String {
    let q = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
    let mut s = String::from(
        "family,case,setting,metric,max_error,mean_error,nan_inf,negative,secs,bound,bound_reason,passes\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{:e},{:e},{},{},{:.6},{:e},{},{}\n",
            r.family,
            q(&r.case),
            q(&r.setting),
            q(&r.metric),
            r.max_error,
            r.mean_error,
            r.nan_inf,
            r.negative,
            r.secs,
            r.bound,
            q(&r.bound_reason),
            r.check().is_ok()
        ));
    }
    s
}

/// The rows as a Markdown table, then each bound's reason.
#[must_use]
pub fn to_markdown(rows: &[StiffRow], skipped: &[String]) -> String {
    let mut s = String::from(
        "| # | family | case | setting | max error | mean error | NaN/Inf | negative | seconds | bound | ok |\n\
         |---:|---|---|---|---:|---:|---:|---:|---:|---:|:-:|\n",
    );
    for (i, r) in rows.iter().enumerate() {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.3e} | {:.3e} | {} | {} | {:.3} | {:.3e} | {} |\n",
            i + 1,
            r.family,
            r.case,
            r.setting,
            r.max_error,
            r.mean_error,
            r.nan_inf,
            r.negative,
            r.secs,
            r.bound,
            if r.check().is_ok() { "yes" } else { "**NO**" }
        ));
    }
    s.push_str("\nWhat each row measures and why its bound holds:\n\n");
    for (i, r) in rows.iter().enumerate() {
        s.push_str(&format!(
            "{}. {}: {}. Bound: {}.\n",
            i + 1,
            r.case,
            r.metric,
            r.bound_reason
        ));
    }
    for k in skipped {
        s.push_str(&format!("\n{k}\n"));
    }
    s
}
