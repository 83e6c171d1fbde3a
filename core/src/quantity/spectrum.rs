//! A spectrum as a 1D wavelet quantity: compression with the error measures of DESIGN §3.5
//! (e(L1), e(L2), relative XYZ error) and timings, shared by the command line, the reports and
//! the GUI.

use std::time::Instant;

use crate::spectrum::Spectrum;
use crate::spectrum::cie::{ObserverKind, illuminant};
use crate::spectrum::colour::{
    Lab, Xyz, delta_e_2000, emission_to_xyz, reflectance_to_xyz, white_point, xyz_to_lab,
};
use crate::wavelet::compress::{BestBasis, RelativeErrors, SearchSpace, Target, best_basis_by};
use crate::wavelet::{Compressed1d, Mode, PlanError, Planner, basis};

/// Whether a spectrum is an emitter or a reflectance (decides how its colour is computed).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpectrumKind {
    /// A light source: XYZ of the emission (equal-energy normalisation).
    Emitter,
    /// A reflectance or transmittance: XYZ under D65, CIE 1931 2°.
    Reflectance,
}

impl SpectrumKind {
    /// A guess from the values: all within [0, 1.5] → reflectance, else emitter.
    #[must_use]
    pub fn guess(values: &[f64]) -> SpectrumKind {
        if values.iter().all(|v| (0.0..=1.5).contains(v)) {
            SpectrumKind::Reflectance
        } else {
            SpectrumKind::Emitter
        }
    }

    /// XYZ of `s` as this kind of spectrum (a reflectance under D65).
    #[must_use]
    pub fn xyz(self, s: &Spectrum) -> Xyz {
        self.xyz_under(s, illuminant("D65").expect("D65 is shipped"))
    }

    /// XYZ of `s` as this kind of spectrum, a reflectance seen under `light` (CIE 1931 2°).
    #[must_use]
    pub fn xyz_under(self, s: &Spectrum, light: &Spectrum) -> Xyz {
        match self {
            SpectrumKind::Emitter => emission_to_xyz(s, ObserverKind::Cie1931TwoDegree),
            SpectrumKind::Reflectance => {
                reflectance_to_xyz(s, light, ObserverKind::Cie1931TwoDegree)
            }
        }
    }
}

/// What a spectrum compression produced, with every figure the reports print.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SpectrumCompression {
    /// Basis chosen (or given).
    pub basis: String,
    /// Boundary mode.
    pub mode: Mode,
    /// Decomposition level.
    pub level: usize,
    /// Number of samples.
    pub n_samples: usize,
    /// Number of kept coefficients.
    pub kept: usize,
    /// samples / kept.
    pub ratio: f64,
    /// e(L1) in percent.
    pub e_l1_percent: f64,
    /// e(L2) in percent.
    pub e_l2_percent: f64,
    /// Relative Euclidean XYZ error in percent (a reflectance under `illuminant`).
    pub xyz_error_percent: f64,
    /// CIEDE2000 between the colours of the spectrum and its reconstruction (a reflectance
    /// under `illuminant`, an emitter normalised to its own white).
    pub delta_e2000: f64,
    /// What the basis was chosen by.
    pub criterion: Criterion,
    /// The illuminant of a reflectance's colour figures (`None` for an emitter).
    pub illuminant: Option<String>,
    /// Candidates tried by the basis search (1 for a given basis, mode and level).
    pub candidates: usize,
    /// Time of the basis search, analysis and thresholding, seconds.
    pub analysis_secs: f64,
    /// Mean time to reconstruct the spectrum from its kept coefficients, microseconds.
    pub eval_us: f64,
    /// The kept coefficients (index in wavedec order, value).
    pub coefficients: Vec<(u32, f64)>,
    /// The reconstruction on the input grid, physically valid ([`valid_reconstruction`]:
    /// clamped at zero for a non-negative input); the errors are this reconstruction's.
    #[serde(skip)]
    pub reconstruction: Vec<f64>,
}

/// How to choose the basis.
#[derive(Clone, Debug, PartialEq)]
pub enum BasisSpec {
    /// Search every basis × mode × level.
    Auto,
    /// One basis; `mode` and `level` searched when `None`.
    Named {
        /// Basis name.
        name: String,
        /// Fixed mode.
        mode: Option<Mode>,
        /// Fixed level.
        level: Option<usize>,
    },
}

/// The physically valid reconstruction of `c`, compressed from samples `x` (DESIGN §3.4): when
/// every input sample is non-negative (a radiometric spectrum) the reconstruction is clamped
/// at zero, which never increases a pointwise error; signed inputs are returned as
/// reconstructed.
///
/// ```
/// use waverad::quantity::spectrum::valid_reconstruction;
/// use waverad::wavelet::{Mode, Planner, Target, compress};
/// let mut x = vec![0.0; 16];
/// x[5] = 1.0;
/// let plan = Planner::global().plan("db4", Mode::Zero, 16, 2).unwrap();
/// let c = compress(&plan, &x, Target::Keep(3));
/// assert!(c.reconstruct().iter().any(|v| *v < 0.0));
/// assert!(valid_reconstruction(&c, &x).iter().all(|v| *v >= 0.0));
/// ```
///
/// # Panics
/// If `x.len() != c.plan.len()`.
#[must_use]
pub fn valid_reconstruction(c: &Compressed1d, x: &[f64]) -> Vec<f64> {
    assert_eq!(x.len(), c.plan.len(), "input length");
    valid_samples(x, c.reconstruct())
}

/// Mean reconstruction time of `c` in microseconds, over at least `min_reps` runs and 20 ms.
#[must_use]
pub fn time_reconstruction_us(c: &Compressed1d, min_reps: usize) -> f64 {
    let plan = &c.plan;
    let mut coeffs = vec![0.0; plan.coeff_len()];
    let mut out = vec![0.0; plan.len()];
    let mut scratch = vec![0.0; plan.scratch_len()];
    let start = Instant::now();
    let mut reps = 0usize;
    while reps < min_reps || start.elapsed().as_secs_f64() < 0.02 {
        c.reconstruct_with_scratch(&mut coeffs, &mut out, &mut scratch);
        std::hint::black_box(&out);
        reps += 1;
    }
    start.elapsed().as_secs_f64() * 1e6 / reps as f64
}

/// Compresses `s` to `target` with the basis choice `spec`.
///
/// # Errors
/// An unknown basis name, or a level too deep for the length.
pub fn compress_spectrum(
    planner: &Planner,
    s: &Spectrum,
    kind: SpectrumKind,
    spec: &BasisSpec,
    target: Target,
) -> Result<SpectrumCompression, PlanError> {
    compress_spectrum_with(planner, s, kind, spec, target, &SearchOptions::default())
}

/// [`compress_spectrum`] choosing the basis by `options`' criterion and judging colour under
/// its illuminant.
///
/// # Errors
/// An unknown basis name, or a level too deep for the length.
pub fn compress_spectrum_with(
    planner: &Planner,
    s: &Spectrum,
    kind: SpectrumKind,
    spec: &BasisSpec,
    target: Target,
    options: &SearchOptions,
) -> Result<SpectrumCompression, PlanError> {
    let t0 = Instant::now();
    let x = &s.values;
    let space = match spec {
        BasisSpec::Auto => SearchSpace::all(),
        BasisSpec::Named { name, mode, level } => {
            let b = basis(name).ok_or_else(|| PlanError::UnknownBasis(name.clone()))?;
            let mut space = SearchSpace::single(b);
            if let Some(m) = mode {
                space.modes = vec![*m];
            }
            space.level = *level;
            space
        }
    };
    let judge = ColourJudge::new(s, kind, options);
    let score = |r: &[f64]| judge.score(&valid_samples(x, r.to_vec()));
    let best: BestBasis = best_basis_by(planner, x, &space, target, &score)?;
    let analysis_secs = t0.elapsed().as_secs_f64();
    let recon = valid_reconstruction(&best.compressed, x);
    let errors = RelativeErrors::between(x, &recon, None);
    let colour = judge.errors(&recon);
    Ok(SpectrumCompression {
        basis: best.choice.basis.clone(),
        mode: best.choice.mode,
        level: best.choice.level,
        n_samples: x.len(),
        kept: best.compressed.kept_count(),
        ratio: best.compressed.ratio(),
        e_l1_percent: errors.e_l1_percent,
        e_l2_percent: errors.e_l2_percent,
        xyz_error_percent: colour.0,
        delta_e2000: colour.1,
        criterion: options.criterion,
        illuminant: (kind == SpectrumKind::Reflectance).then(|| options.illuminant.to_string()),
        candidates: best.candidates,
        analysis_secs,
        eval_us: time_reconstruction_us(&best.compressed, 1000),
        coefficients: best.compressed.kept.clone(),
        reconstruction: recon,
    })
}

/// What a basis search minimises (DESIGN §3.5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Criterion {
    /// e(L2) of the samples.
    #[default]
    L2,
    /// The relative Euclidean XYZ error.
    Xyz,
    /// CIEDE2000 between the colours: a reflectance's under the illuminant, an emitter's
    /// normalised to its own white (Y = 100).
    De2000,
}

impl Criterion {
    /// Every criterion.
    pub const ALL: [Criterion; 3] = [Criterion::L2, Criterion::Xyz, Criterion::De2000];

    /// The name on the command line and in JSON.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Criterion::L2 => "l2",
            Criterion::Xyz => "xyz",
            Criterion::De2000 => "de2000",
        }
    }
}

/// How a spectrum's basis is chosen and its colour judged.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchOptions {
    /// What the search minimises.
    pub criterion: Criterion,
    /// The illuminant a reflectance is seen under (a shipped CIE name).
    pub illuminant: &'static str,
    light: &'static Spectrum,
}

impl Default for SearchOptions {
    fn default() -> SearchOptions {
        SearchOptions::new(Criterion::L2, "D65").expect("D65 is shipped")
    }
}

impl SearchOptions {
    /// Options for `criterion` under the shipped CIE illuminant `illuminant` (`D65`, `A`,
    /// `F11`, …; see [`crate::spectrum::cie::illuminant_names`]).
    ///
    /// # Errors
    /// The names of the shipped illuminants, when `illuminant` is none of them.
    pub fn new(criterion: Criterion, illuminant: &str) -> Result<SearchOptions, String> {
        let names = crate::spectrum::cie::illuminant_names();
        let name = names
            .iter()
            .find(|n| n.eq_ignore_ascii_case(illuminant))
            .copied();
        match (name, name.and_then(crate::spectrum::cie::illuminant)) {
            (Some(n), Some(light)) => Ok(SearchOptions {
                criterion,
                illuminant: n,
                light,
            }),
            _ => Err(format!(
                "unknown illuminant '{illuminant}': expected one of {}",
                names.join(", ")
            )),
        }
    }
}

/// The colour figures of reconstructions of one spectrum: the reference XYZ and CIELAB are
/// computed once.
struct ColourJudge<'a> {
    original: &'a Spectrum,
    kind: SpectrumKind,
    criterion: Criterion,
    light: &'static Spectrum,
    xyz: Xyz,
    /// The white CIELAB is taken against, and the scale that puts the XYZ on it.
    white: Xyz,
    scale: f64,
    lab: Lab,
}

impl<'a> ColourJudge<'a> {
    fn new(original: &'a Spectrum, kind: SpectrumKind, options: &SearchOptions) -> Self {
        let xyz = kind.xyz_under(original, options.light);
        let (white, scale) = match kind {
            SpectrumKind::Reflectance => (
                white_point(options.light, ObserverKind::Cie1931TwoDegree),
                1.0,
            ),
            SpectrumKind::Emitter => {
                // The emitter's own white, Y = 100: the original is L* = 100, a* = b* = 0.
                let k = if xyz.y > 0.0 { 100.0 / xyz.y } else { 1.0 };
                (
                    Xyz {
                        x: k * xyz.x,
                        y: k * xyz.y,
                        z: k * xyz.z,
                    },
                    k,
                )
            }
        };
        let scaled = |v: Xyz| Xyz {
            x: scale * v.x,
            y: scale * v.y,
            z: scale * v.z,
        };
        ColourJudge {
            original,
            kind,
            criterion: options.criterion,
            light: options.light,
            xyz,
            white,
            scale,
            lab: xyz_to_lab(scaled(xyz), white),
        }
    }

    /// (XYZ error in percent, ΔE2000) of reconstruction samples `r`.
    fn errors(&self, r: &[f64]) -> (f64, f64) {
        let rec = self
            .kind
            .xyz_under(&Spectrum::new(self.original.grid, r.to_vec()), self.light);
        let s = self.scale;
        let lab = xyz_to_lab(
            Xyz {
                x: s * rec.x,
                y: s * rec.y,
                z: s * rec.z,
            },
            self.white,
        );
        (
            rec.relative_error_percent(&self.xyz),
            delta_e_2000(lab, self.lab),
        )
    }

    fn score(&self, r: &[f64]) -> f64 {
        match self.criterion {
            Criterion::L2 => RelativeErrors::between(&self.original.values, r, None).e_l2_percent,
            Criterion::Xyz => self.errors(r).0,
            Criterion::De2000 => self.errors(r).1,
        }
    }
}

/// The colour errors of reconstruction samples `r` of `original` as `kind`, under `options`'
/// illuminant: (relative XYZ error in percent, ΔE2000), as [`compress_spectrum_with`] reports
/// them (a reflectance against the illuminant's white, an emitter against its own white at
/// Y = 100).
#[must_use]
pub fn colour_errors(
    original: &Spectrum,
    kind: SpectrumKind,
    options: &SearchOptions,
    r: &[f64],
) -> (f64, f64) {
    ColourJudge::new(original, kind, options).errors(r)
}

/// `r` clamped at zero when every sample of `x` is non-negative ([`valid_reconstruction`]).
fn valid_samples(x: &[f64], mut r: Vec<f64>) -> Vec<f64> {
    if x.iter().all(|v| *v >= 0.0) {
        r.iter_mut().for_each(|v| *v = v.max(0.0));
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::Limits;
    use crate::spectrum::WavelengthGrid;

    #[test]
    fn line_spectrum_reconstruction_is_never_negative() {
        // A single-sample spike rings with db4 in zero-padding mode: the raw synthesis goes
        // negative, the reported reconstruction does not, and its errors are its own (and no
        // larger than the raw ones: clamping towards a non-negative input only helps).
        let mut v = vec![0.0; 80];
        v[40] = 1.0;
        let s = Spectrum::new(WavelengthGrid::VISIBLE_80, v);
        let spec = BasisSpec::Named {
            name: "db4".into(),
            mode: Some(Mode::Zero),
            level: Some(3),
        };
        let r = compress_spectrum(
            &Planner::new(),
            &s,
            SpectrumKind::Emitter,
            &spec,
            Target::Keep(6),
        )
        .unwrap();
        let plan = Planner::global().plan("db4", Mode::Zero, 80, 3).unwrap();
        let raw = crate::wavelet::compress(&plan, &s.values, Target::Keep(6)).reconstruct();
        assert!(raw.iter().any(|x| *x < -1e-6));
        assert!(r.reconstruction.iter().all(|x| *x >= 0.0));
        let e = RelativeErrors::between(&s.values, &r.reconstruction, None);
        assert_eq!(e.e_l2_percent, r.e_l2_percent);
        let e_raw = RelativeErrors::between(&s.values, &raw, None);
        assert!(e.e_l2_percent < e_raw.e_l2_percent);
        // A signed input is left as reconstructed.
        let signed: Vec<f64> = s.values.iter().map(|x| x - 0.5).collect();
        let c = crate::wavelet::compress(&plan, &signed, Target::Keep(6));
        assert_eq!(valid_reconstruction(&c, &signed), c.reconstruct());
    }

    #[test]
    fn d65_compresses_with_consistent_figures() {
        let planner = Planner::new();
        let (name, s) = crate::spectrum::load::load_spectrum(
            "cie:D65",
            WavelengthGrid::VISIBLE_80,
            &Limits::default(),
        )
        .unwrap();
        assert_eq!(name, "CIE D65");
        let r = compress_spectrum(
            &planner,
            &s,
            SpectrumKind::Emitter,
            &BasisSpec::Auto,
            Target::Keep(16),
        )
        .unwrap();
        assert_eq!(r.kept, 16);
        assert!((r.ratio - 5.0).abs() < 1e-12);
        let e = RelativeErrors::between(&s.values, &r.reconstruction, None);
        assert_eq!(e.e_l2_percent, r.e_l2_percent);
        // Haar alone can never beat the search, which includes it.
        let haar = compress_spectrum(
            &planner,
            &s,
            SpectrumKind::Emitter,
            &BasisSpec::Named {
                name: "haar".into(),
                mode: None,
                level: None,
            },
            Target::Keep(16),
        )
        .unwrap();
        assert!(r.e_l2_percent <= haar.e_l2_percent);
    }
}
