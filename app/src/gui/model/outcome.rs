//! One compression of a built quantity with the core's functions, and the view data the
//! panels draw: lobes, error maps, spectra, coefficients, live statistics.

use super::load::{Built, Source, Table};
use super::{GRID, Kind, Params, TargetMode};
use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use waverad::quantity::asset::{self, Asset};
use waverad::quantity::directional::{Compressed, Samples, error_map};
use waverad::quantity::phase_mu::{self, MuPhase};
use waverad::quantity::pipeline::time_eval_us;
use waverad::quantity::spectrum::{BasisSpec, SearchOptions, SpectrumKind, compress_spectrum_with};
use waverad::spectrum::cie::photopic_v;
use waverad::spectrum::colour::KM_LM_PER_W;
use waverad::spectrum::{Spectrum, WavelengthGrid};
use waverad::wavelet::compress::Target;
use waverad::wavelet::nested::{Compressible, SparseSpectrum};
use waverad::wavelet::octa::Domain;
use waverad::wavelet::{Mode, Planner};

use super::polar::polar_curves;
/// A compressed quantity of any kind.
#[derive(Clone)]
pub enum Packed {
    /// A spectral directional quantity.
    Spectral(Arc<Compressed<Vec<f64>>>),
    /// A monochrome directional quantity.
    Mono(Arc<Compressed<f64>>),
    /// A spectrum.
    Spectrum(Arc<asset::CompressedSpectrum>),
    /// A μ-only phase function (an isotropic medium's: scattering cosine × wavelength).
    PhaseMu(Arc<MuPhase>),
}

/// The live statistics of the compression panel (DESIGN §3.5), every figure from the core.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct LiveStats {
    /// The quantity.
    pub name: String,
    /// Its kind.
    pub kind: String,
    /// Thresholds used (after a target search), outer first.
    pub eps: Vec<f64>,
    /// Kept coefficients.
    pub kept: usize,
    /// Initial coefficients.
    pub initial: usize,
    /// initial / kept.
    pub ratio: f64,
    /// Bytes of the stored sparse form.
    pub bytes: usize,
    /// e(L1), percent.
    pub e_l1_percent: f64,
    /// e(L2), percent.
    pub e_l2_percent: f64,
    /// Relative CIE XYZ error, percent (of the spectrum; at the picked direction for
    /// directional quantities).
    pub xyz_error_percent: Option<f64>,
    /// CIEDE2000 between the spectrum's colour and its reconstruction's (spectra only: a
    /// reflectance under the chosen light, an emitter against its own white).
    pub delta_e2000: Option<f64>,
    /// Seconds of the compression (thresholding, target search, validity pass).
    pub analysis_secs: f64,
    /// Mean microseconds to reconstruct one value set at a random direction (pair).
    pub reconstruction_us: f64,
    /// The spectral basis.
    pub basis: Option<String>,
}

impl LiveStats {
    /// The statistics as CSV (a header line and one row).
    #[must_use]
    pub fn to_csv(&self) -> String {
        let eps: Vec<String> = self.eps.iter().map(|e| format!("{e:e}")).collect();
        format!(
            "name,kind,eps,kept,initial,ratio,bytes,e_l1_percent,e_l2_percent,xyz_error_percent,analysis_secs,reconstruction_us,basis\n\"{}\",{},\"{}\",{},{},{},{},{},{},{},{},{},\"{}\"\n",
            self.name.replace('"', "'"),
            self.kind,
            eps.join(" "),
            self.kept,
            self.initial,
            self.ratio,
            self.bytes,
            self.e_l1_percent,
            self.e_l2_percent,
            self.xyz_error_percent
                .map_or(String::new(), |v| v.to_string()),
            self.analysis_secs,
            self.reconstruction_us,
            self.basis.clone().unwrap_or_default()
        )
    }
}

/// Per-triangle data for the sphere view.
#[derive(Clone, Debug, PartialEq)]
pub struct Lobe {
    /// The domain.
    pub domain: Domain,
    /// The level.
    pub level: usize,
    /// One value per finest triangle (mesh order).
    pub values: Vec<f32>,
}

/// One curve of a plot.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Curve {
    /// Legend name.
    pub name: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
}

/// Everything the views show for one compression at one view direction.
#[derive(Clone)]
pub struct Outcome {
    /// The compressed quantity.
    pub packed: Packed,
    /// The statistics.
    pub stats: LiveStats,
    /// The parameters with the thresholds the target search found.
    pub params: Params,
    /// The parameters the job was asked for.
    pub params_in: Params,
    /// Original lobe (None for spectra and assets).
    pub lobe_original: Option<Lobe>,
    /// Reconstructed lobe.
    pub lobe_compressed: Option<Lobe>,
    /// Per-triangle relative error.
    pub error: Option<Lobe>,
    /// Label and unit of the lobe values.
    pub lobe_label: (String, String),
    /// Original spectrum at the picked direction (or the spectrum).
    pub spectrum_original: Option<Curve>,
    /// Reconstructed spectrum there.
    pub spectrum_compressed: Option<Curve>,
    /// Spectral wavelet coefficients of the original there: (index, value, level, kept).
    pub coefficients: Vec<(usize, f64, usize, bool)>,
    /// Polar curves (plane name, angle degrees, value), original then compressed; for a
    /// μ-only phase function, log10 p(θ) at a few wavelengths.
    pub polar: Vec<Curve>,
    /// Spectra at fixed scattering angles, each over its mean (μ-only phase functions; empty
    /// otherwise).
    pub spectra: Vec<Curve>,
    /// The direction the spectrum was taken at.
    pub picked: Option<DVec3>,
    /// Seconds the whole job took (compression and view data).
    pub job_secs: f64,
    /// Whether the exact pass is done: e(L1), e(L2) after the clamp, the albedo scale and
    /// the reconstruction time ([`refine`]). A live outcome ([`compute_live`]) shows the
    /// index's e(L2) and marks the rest as refining.
    pub refined: bool,
}

impl Outcome {
    /// An outcome of `packed` with `stats` and no view data yet (no lobes, curves or
    /// coefficients), refined, for the parameters `params`: what the asset cases start from.
    fn plain(packed: Packed, stats: LiveStats, params: &Params) -> Outcome {
        Outcome {
            packed,
            stats,
            params: params.clone(),
            params_in: params.clone(),
            lobe_original: None,
            lobe_compressed: None,
            error: None,
            lobe_label: (String::new(), String::new()),
            spectrum_original: None,
            spectrum_compressed: None,
            coefficients: Vec::new(),
            polar: Vec::new(),
            spectra: Vec::new(),
            picked: None,
            job_secs: 0.0,
            refined: true,
        }
    }
}

/// The view state the outcome depends on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewDirs {
    /// Incoming direction (BRDF, phase), unit.
    pub incoming: DVec3,
    /// Picked direction for the spectral plot (None: a default per kind).
    pub picked: Option<DVec3>,
}

impl Default for ViewDirs {
    fn default() -> Self {
        ViewDirs {
            incoming: DVec3::new(0.5, 0.0, 0.75f64.sqrt()),
            picked: None,
        }
    }
}

/// Luminance weights V(λ)Δλ on the grid (so Σ I_e V Δλ K_m is candela).
pub(super) fn v_weights(grid: WavelengthGrid) -> Vec<f64> {
    let v = photopic_v();
    (0..grid.len)
        .map(|i| v.at(grid.wavelength(i)) * grid.step_nm)
        .collect()
}

/// Number of random evaluations timed for the reconstruction time shown live.
pub const LIVE_TIMING_EVALS: usize = 20_000;

/// Compresses `built` with `params` (or reuses `previous` when only the view changed),
/// computes the view data at `view` and finishes the exact pass: [`compute_live`] then
/// [`refine`], in one call.
///
/// # Errors
/// Bad basis names and similar parameter errors.
pub fn compute(
    built: &Built,
    params: &Params,
    view: ViewDirs,
    previous: Option<&Outcome>,
) -> anyhow::Result<Outcome> {
    let t0 = Instant::now();
    let live = compute_live(built, params, view, previous)?;
    let mut out = refine(built, &live, view).unwrap_or(live);
    out.job_secs = t0.elapsed().as_secs_f64();
    Ok(out)
}

/// What a threshold change shows at once: the directional quantity re-thresholded from its
/// kept index (no exact pass, no timing: see [`Outcome::refined`]), with the lobes, polar
/// curves, spectrum at the picked direction, error map and kept / ratio / bytes / e(L2) at
/// `view`. Reuses `previous`'s compression when only the view changed. Spectra and assets
/// come back refined (their exact figures cost nothing).
///
/// # Errors
/// Bad basis names and similar parameter errors.
pub fn compute_live(
    built: &Built,
    params: &Params,
    view: ViewDirs,
    previous: Option<&Outcome>,
) -> anyhow::Result<Outcome> {
    let t0 = Instant::now();
    let reuse = previous.filter(|p| p.params_in == *params || p.params == *params);
    let refined = reuse.is_some_and(|p| p.refined);
    let mut out = match &built.source {
        Source::Spectrum { kind, spectrum } => spectrum_outcome(built, *kind, spectrum, params)?,
        Source::Spectral(t) => {
            let (c, exact) = match reuse.map(|p| &p.packed) {
                Some(Packed::Spectral(c)) => (c.clone(), refined),
                _ => {
                    let (c, exact) = t.compress_spectral_live(params);
                    (Arc::new(c), exact)
                }
            };
            // A vertex basis's compression comes with its exact pass: nothing to refine.
            directional_outcome(built, Some(t), &c, params, view, reuse, exact)
        }
        Source::Mono(t) => {
            let c = match reuse.map(|p| &p.packed) {
                Some(Packed::Mono(c)) => c.clone(),
                _ => Arc::new(t.compress_live(params)),
            };
            directional_outcome(built, Some(t), &c, params, view, reuse, refined)
        }
        Source::Asset(Asset::Spectral(c)) => directional_outcome::<Vec<f64>>(
            built,
            None,
            &Arc::new(c.clone()),
            params,
            view,
            None,
            true,
        ),
        Source::Asset(Asset::Mono(c)) => {
            directional_outcome::<f64>(built, None, &Arc::new(c.clone()), params, view, None, true)
        }
        Source::Asset(Asset::PhaseMu(c)) => mu_phase_outcome(built, c, params),
        Source::Asset(Asset::Spectrum(s)) => {
            let recon = s.reconstruct();
            let st = s.stats.clone().unwrap_or_default();
            let x = s.grid.wavelengths();
            let stats = LiveStats {
                name: built.name.clone(),
                kind: "spectrum".into(),
                kept: s.sparse.kept.len(),
                initial: s.grid.len,
                ratio: s.grid.len as f64 / s.sparse.kept.len().max(1) as f64,
                bytes: <Vec<f64> as Compressible>::stored_bytes(&s.sparse),
                e_l1_percent: st.e_l1_percent,
                e_l2_percent: st.e_l2_percent,
                basis: Some(s.plan.describe()),
                ..LiveStats::default()
            };
            Outcome {
                spectrum_compressed: Some(Curve {
                    name: "reconstructed".into(),
                    x,
                    y: recon,
                }),
                ..Outcome::plain(Packed::Spectrum(Arc::new(s.clone())), stats, params)
            }
        }
    };
    out.params_in = params.clone();
    out.job_secs = t0.elapsed().as_secs_f64();
    Ok(out)
}

/// Scattering angles the μ-only curves are drawn at: every half degree, 0° (forward) to 180°.
const MU_CURVE_STEPS: usize = 360;

/// The scattering angles (degrees) whose spectra a μ-only phase function shows.
pub const MU_SPECTRUM_ANGLES: [f64; 3] = [0.0, 90.0, 180.0];

/// Evaluations [`phase_mu::time_eval_us`] averages for the statistics.
const MU_TIMING_EVALS: usize = 20_000;

/// What the views show of a μ-only phase function asset (shown as written: the parameters do
/// not apply): log10 p(θ) at the grid's first, middle and last wavelengths, its spectra at
/// [`MU_SPECTRUM_ANGLES`] (each over its mean across the grid), and the statistics the asset carries, with the evaluation time
/// measured here (the functions `waverad info` and `compress --json` use).
fn mu_phase_outcome(built: &Built, c: &MuPhase, params: &Params) -> Outcome {
    let g = c.grid;
    let theta: Vec<f64> = (0..=MU_CURVE_STEPS)
        .map(|i| 180.0 * i as f64 / MU_CURVE_STEPS as f64)
        .collect();
    let values: Vec<Vec<f64>> = theta
        .iter()
        .map(|t| c.eval(t.to_radians().cos().clamp(-1.0, 1.0)))
        .collect();
    let mut picks = vec![0, g.len / 2, g.len.saturating_sub(1)];
    picks.dedup();
    let polar = picks
        .iter()
        .map(|&j| Curve {
            name: format!("{:.0} nm", g.wavelength(j)),
            x: theta.clone(),
            y: values
                .iter()
                .map(|v| v[j].max(1e-300).log10().max(MU_LOG_FLOOR))
                .collect(),
        })
        .collect();
    let spectra = MU_SPECTRUM_ANGLES
        .iter()
        .map(|&a| {
            // Each over its mean across the grid: the forward peak is orders of magnitude
            // above the side, and the spectral change is what this plot is for.
            let v =
                &values[((a / 180.0 * MU_CURVE_STEPS as f64).round() as usize).min(MU_CURVE_STEPS)];
            let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
            let k = if mean > 0.0 { 1.0 / mean } else { 0.0 };
            Curve {
                name: format!("θ = {a:.0}° (mean {mean:.4} /sr)"),
                x: g.wavelengths(),
                y: v.iter().map(|p| p * k).collect(),
            }
        })
        .collect();
    let st = &c.stats;
    let stats = LiveStats {
        name: built.name.clone(),
        kind: "phase (μ-only)".into(),
        eps: c.settings.eps.clone(),
        kept: st.kept,
        initial: st.initial,
        ratio: st.ratio,
        bytes: st.bytes,
        e_l1_percent: st.e_l1_percent,
        e_l2_percent: st.e_l2_percent,
        analysis_secs: st.analysis_secs,
        reconstruction_us: phase_mu::time_eval_us(c, MU_TIMING_EVALS),
        basis: Some(c.plan.describe()),
        ..LiveStats::default()
    };
    Outcome {
        lobe_label: ("phase function".into(), "log10 p (1/sr)".into()),
        polar,
        spectra,
        ..Outcome::plain(Packed::PhaseMu(Arc::new(c.clone())), stats, params)
    }
}

/// The floor of a μ-only phase function's log10 curves.
const MU_LOG_FLOOR: f64 = -12.0;

/// The exact pass of a live outcome, for the background: the albedo scale, e(L1) and e(L2)
/// after the clamp against the table, the reconstruction time, and the view data at `view`
/// from the finished compression. None when `live` is refined already.
#[must_use]
pub fn refine(built: &Built, live: &Outcome, view: ViewDirs) -> Option<Outcome> {
    if live.refined {
        return None;
    }
    let t0 = Instant::now();
    let p = &live.params_in;
    let mut out = match (&built.source, &live.packed) {
        (Source::Spectral(t), Packed::Spectral(c)) => {
            let mut c = (**c).clone();
            t.refine(&mut c);
            directional_outcome(built, Some(t), &Arc::new(c), p, view, None, true)
        }
        (Source::Mono(t), Packed::Mono(c)) => {
            let mut c = (**c).clone();
            t.refine(&mut c);
            directional_outcome(built, Some(t), &Arc::new(c), p, view, None, true)
        }
        _ => return None,
    };
    out.params_in = p.clone();
    out.job_secs = t0.elapsed().as_secs_f64();
    Some(out)
}

fn spectrum_outcome(
    built: &Built,
    kind: SpectrumKind,
    s: &Spectrum,
    params: &Params,
) -> anyhow::Result<Outcome> {
    let planner = Planner::global();
    let spec = if params.basis == "auto" {
        BasisSpec::Auto
    } else {
        BasisSpec::Named {
            name: params.basis.clone(),
            mode: Some(Mode::Periodization),
            level: (params.level > 0).then_some(params.level),
        }
    };
    let range = s.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let target = match params.target {
        TargetMode::Thresholds => Target::Threshold(params.eps[0] * range),
        TargetMode::Ratio => Target::Ratio(params.ratio),
        TargetMode::Error => Target::ErrorL2Percent(params.error_percent),
    };
    let options =
        SearchOptions::new(params.criterion, &params.illuminant).map_err(anyhow::Error::msg)?;
    let r = compress_spectrum_with(planner, s, kind, &spec, target, &options)?;
    let plan = planner.plan(&r.basis, r.mode, r.n_samples, r.level)?;
    let sparse = SparseSpectrum {
        kept: r.coefficients.iter().map(|&(i, v)| (i as u16, v)).collect(),
    };
    let bytes = <Vec<f64> as Compressible>::stored_bytes(&sparse);
    // The thresholds the target implies: the smallest kept contribution, relative to the range.
    let norms = plan.atom_norms();
    let smallest = r
        .coefficients
        .iter()
        .map(|&(i, v)| v.abs() * norms[i as usize])
        .fold(f64::INFINITY, f64::min);
    let mut used = params.clone();
    if params.target != TargetMode::Thresholds && range > 0.0 && smallest.is_finite() {
        used.eps = vec![smallest / range];
    }
    let coeffs = plan.analyze(&s.values);
    let kept: std::collections::HashSet<u32> = r.coefficients.iter().map(|c| c.0).collect();
    let layout = plan.layout();
    let coefficients = coeffs
        .iter()
        .enumerate()
        .map(|(i, &v)| (i, v, layout.level_of(i), kept.contains(&(i as u32))))
        .collect();
    let x = s.grid.wavelengths();
    Ok(Outcome {
        stats: LiveStats {
            name: built.name.clone(),
            kind: format!("spectrum ({})", kind_word(kind)),
            eps: used.eps.clone(),
            kept: r.kept,
            initial: r.n_samples,
            ratio: r.ratio,
            bytes,
            e_l1_percent: r.e_l1_percent,
            e_l2_percent: r.e_l2_percent,
            xyz_error_percent: Some(r.xyz_error_percent),
            delta_e2000: Some(r.delta_e2000),
            analysis_secs: r.analysis_secs,
            reconstruction_us: r.eval_us,
            basis: Some(format!("{} {} L{}", r.basis, r.mode, r.level)),
        },
        packed: Packed::Spectrum(Arc::new(asset::CompressedSpectrum {
            grid: s.grid,
            plan,
            sparse,
            stats: None,
        })),
        params: used,
        params_in: params.clone(),
        lobe_original: None,
        lobe_compressed: None,
        error: None,
        lobe_label: (String::new(), String::new()),
        spectrum_original: Some(Curve {
            name: "original".into(),
            x: x.clone(),
            y: s.values.clone(),
        }),
        spectrum_compressed: Some(Curve {
            name: "reconstructed".into(),
            x,
            y: r.reconstruction.clone(),
        }),
        coefficients,
        polar: Vec::new(),
        spectra: Vec::new(),
        picked: None,
        job_secs: 0.0,
        refined: true,
    })
}

fn kind_word(k: SpectrumKind) -> &'static str {
    match k {
        SpectrumKind::Emitter => "emitter",
        SpectrumKind::Reflectance => "reflectance",
    }
}

/// The default direction of the spectral plot: nadir for an EDF (IES frames point down −z),
/// the mirror direction of the incoming one for a BRDF, forward for a phase function.
#[must_use]
pub fn default_pick(kind: Kind, incoming: DVec3) -> DVec3 {
    match kind {
        Kind::Edf => DVec3::new(0.0, 0.0, -1.0),
        Kind::Brdf => DVec3::new(-incoming.x, -incoming.y, incoming.z).normalize(),
        Kind::Phase => -incoming,
        Kind::Spectrum => DVec3::Z,
    }
}

/// The scalar a lobe view shows per value set: candela for an EDF, the V-weighted mean for a
/// BRDF, the value for a monochrome quantity. Linear in the values.
pub struct LobeScalar {
    /// V(λ)Δλ on [`GRID`] (None: monochrome).
    weights: Option<Vec<f64>>,
    kind: Kind,
    vsum: f64,
}

impl LobeScalar {
    /// The scalar of `kind`, spectral on [`GRID`] or monochrome.
    #[must_use]
    pub fn new(kind: Kind, spectral: bool) -> LobeScalar {
        let weights = spectral.then(|| v_weights(GRID));
        let vsum = weights.as_ref().map_or(1.0, |w| w.iter().sum());
        LobeScalar {
            weights,
            kind,
            vsum,
        }
    }

    /// The scalar of one value set (a spectrum on [`GRID`], or a single value).
    #[must_use]
    pub fn of(&self, vals: &[f64]) -> f64 {
        match (&self.weights, self.kind) {
            (Some(w), Kind::Edf) => {
                KM_LM_PER_W * vals.iter().zip(w).map(|(a, b)| a * b).sum::<f64>()
            }
            (Some(w), _) => vals.iter().zip(w).map(|(a, b)| a * b).sum::<f64>() / self.vsum,
            (None, _) => vals[0],
        }
    }

    /// The label and unit of the lobe values.
    #[must_use]
    pub fn label(&self) -> (&'static str, &'static str) {
        match self.kind {
            Kind::Edf => ("luminous intensity", "cd"),
            Kind::Brdf => ("BRDF (luminance-weighted)", "1/sr"),
            _ => ("phase function", "1/sr"),
        }
    }
}

fn directional_outcome<S: Compressible + Samples>(
    built: &Built,
    table: Option<&Table<S>>,
    c: &Arc<Compressed<S>>,
    params: &Params,
    view: ViewDirs,
    reuse: Option<&Outcome>,
    refined: bool,
) -> Outcome
where
    Packed: From<Arc<Compressed<S>>>,
{
    let two = c.meshes.len() == 2;
    let outer = two.then_some(view.incoming);
    let inner_mesh = c.meshes.last().expect("a mesh").clone();
    let m = c.value_len();
    let grid = c.plan.as_ref().map(|_| GRID);
    let scalar = LobeScalar::new(built.kind, grid.is_some());
    let (label, unit) = scalar.label();
    let lobe_of = |vals: &[f64]| Lobe {
        domain: inner_mesh.domain,
        level: inner_mesh.level,
        values: vals.chunks_exact(m).map(|v| scalar.of(v) as f32).collect(),
    };
    // Same compression and incoming direction: the view data did not change.
    let recon = c.slice(outer);
    let lobe_compressed = Some(lobe_of(&recon));
    let n_inner = inner_mesh.len();
    let (lobe_original, error, orig_leaf) = match table {
        Some(t) => {
            let offset = match outer {
                Some(w) => {
                    t.table.meshes[0]
                        .locate(w)
                        .map_or(0, |id| id.index as usize)
                        * n_inner
                }
                None => 0,
            };
            let flat: Vec<f64> = (offset..offset + n_inner)
                .flat_map(|i| t.leaf(i).into_owned())
                .collect();
            let err = error_map(&t.table, c, outer);
            (
                Some(lobe_of(&flat)),
                Some(Lobe {
                    domain: inner_mesh.domain,
                    level: inner_mesh.level,
                    values: err
                        .iter()
                        .map(|e| if e.is_finite() { *e as f32 } else { 1.0 })
                        .collect(),
                }),
                Some(offset),
            )
        }
        None => (None, None, None),
    };
    // The spectrum at the picked direction.
    let picked = view
        .picked
        .unwrap_or_else(|| default_pick(built.kind, view.incoming));
    let picked = if inner_mesh.domain.contains(picked) {
        picked
    } else {
        DVec3::new(picked.x, picked.y, picked.z.abs())
    };
    // The reconstruction there is the slice's leaf value (the representation is piecewise
    // constant on the finest triangles: `Compressed::eval` gives the same), which needs no
    // evaluation layout built on the live path.
    let leaf = inner_mesh.locate(picked).map(|id| id.index as usize);
    let at: Vec<f64> = match leaf {
        Some(l) => recon[l * m..(l + 1) * m].to_vec(),
        None => vec![0.0; m],
    };
    let orig_at: Option<Vec<f64>> = match (table, orig_leaf, leaf) {
        (Some(t), Some(off), Some(l)) => Some(t.leaf(off + l).into_owned()),
        _ => None,
    };
    let (spectrum_original, spectrum_compressed, coefficients, xyz) = match (&c.plan, grid) {
        (Some(plan), Some(g)) => {
            let x = g.wavelengths();
            let sk = if built.kind == Kind::Edf {
                SpectrumKind::Emitter
            } else {
                SpectrumKind::Reflectance
            };
            let xyz = orig_at.as_ref().map(|o| {
                sk.xyz(&Spectrum::new(g, at.clone()))
                    .relative_error_percent(&sk.xyz(&Spectrum::new(g, o.clone())))
            });
            let coefficients = orig_at
                .as_ref()
                .map(|o| {
                    // From the spectra (an RGB quantity's are projected on its basis).
                    let co = plan.analyze_samples(o);
                    let recon_c = plan.analyze_samples(&at);
                    let layout = plan.layout();
                    co.iter()
                        .enumerate()
                        .map(|(i, &v)| {
                            (
                                i,
                                v,
                                layout.level_of(i),
                                recon_c[i].abs() > 1e-12 * (1.0 + v.abs()),
                            )
                        })
                        .collect()
                })
                .unwrap_or_default();
            (
                orig_at.map(|y| Curve {
                    name: "original".into(),
                    x: x.clone(),
                    y,
                }),
                Some(Curve {
                    name: "reconstructed".into(),
                    x,
                    y: at.clone(),
                }),
                coefficients,
                xyz,
            )
        }
        _ => (None, None, Vec::new(), None),
    };
    let polar = polar_curves(built.kind, table, c, &recon, view.incoming);
    let reconstruction_us = match reuse {
        Some(p) => p.stats.reconstruction_us,
        None if refined => time_eval_us(c, LIVE_TIMING_EVALS),
        None => f64::NAN,
    };
    let mut used = params.clone();
    used.eps = c.settings.eps.clone();
    Outcome {
        stats: LiveStats {
            name: built.name.clone(),
            kind: built.kind.label().into(),
            eps: c.settings.eps.clone(),
            kept: c.stats.kept,
            initial: c.stats.initial,
            ratio: c.stats.ratio,
            bytes: c.stats.bytes,
            e_l1_percent: c.stats.e_l1_percent,
            e_l2_percent: c.stats.e_l2_percent,
            xyz_error_percent: xyz,
            delta_e2000: None,
            analysis_secs: c.stats.analysis_secs,
            reconstruction_us,
            basis: c.plan.as_ref().map(|p| {
                // The spherical basis too, where it is not Haar.
                let sphere: Vec<&str> = c
                    .bases
                    .iter()
                    .map(|b| b.name())
                    .filter(|n| *n != "haar")
                    .collect();
                if sphere.is_empty() {
                    p.describe()
                } else {
                    format!("{}; sphere {}", p.describe(), sphere.join(", "))
                }
            }),
        },
        packed: Packed::from(c.clone()),
        params: used,
        params_in: params.clone(),
        lobe_original,
        lobe_compressed,
        error,
        lobe_label: (label.into(), unit.into()),
        spectrum_original,
        spectrum_compressed,
        coefficients,
        polar,
        spectra: Vec::new(),
        picked: Some(picked),
        job_secs: 0.0,
        refined,
    }
}

impl From<Arc<Compressed<Vec<f64>>>> for Packed {
    fn from(c: Arc<Compressed<Vec<f64>>>) -> Packed {
        Packed::Spectral(c)
    }
}
impl From<Arc<Compressed<f64>>> for Packed {
    fn from(c: Arc<Compressed<f64>>) -> Packed {
        Packed::Mono(c)
    }
}

/// The compressed asset's bytes (waverad's `.wvr` format).
#[must_use]
pub fn asset_bytes(built: &Built, packed: &Packed) -> Vec<u8> {
    let meta = asset::Metadata {
        source: built.input.clone(),
        source_crc32: std::fs::read(&built.input).map_or_else(
            |_| asset::crc32_hex(built.input.as_bytes()),
            |b| asset::crc32_hex(&b),
        ),
        tool_version: env!("CARGO_PKG_VERSION").into(),
        settings: "waverad gui".into(),
    };
    match packed {
        Packed::Spectral(c) => asset::encode_directional(c.as_ref(), Some(GRID), meta),
        Packed::Mono(c) => asset::encode_directional(c.as_ref(), None, meta),
        Packed::Spectrum(s) => asset::encode_spectrum(s, meta),
        Packed::PhaseMu(c) => asset::encode_phase_mu(c, meta),
    }
}
