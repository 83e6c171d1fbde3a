//! The inspector's model, free of any GUI type: loading inputs into quantities, compressing
//! them with the core's functions, and the view data (lobes, error maps, spectra, polar
//! curves) that the panels draw. Everything here runs on worker threads and is tested
//! headless.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, bail};
use glam::DVec3;
use waverad::io::Limits;
use waverad::quantity::asset::{self, Asset};
use waverad::quantity::directional::{
    Compressed, Samples, Settings, Tabulated, Transformed, error_from_index, error_map,
    finish_exact, index_for, ratio_from_index, rethreshold,
};
use waverad::quantity::input::Input;
use waverad::quantity::pipeline::{CompressionTarget, build_brdf, build_phase, time_eval_us};
use waverad::quantity::spectrum::{BasisSpec, SpectrumKind, compress_spectrum};
use waverad::spectrum::cie::photopic_v;
use waverad::spectrum::colour::KM_LM_PER_W;
use waverad::spectrum::load::load_spectrum;
use waverad::spectrum::{Spectrum, WavelengthGrid};
use waverad::wavelet::compress::Target;
use waverad::wavelet::dwt::Plan;
use waverad::wavelet::index::{Indexable, ThresholdIndex};
use waverad::wavelet::nested::{Compressible, SparseSpectrum, ThresholdMode};
use waverad::wavelet::octa::Domain;
use waverad::wavelet::{Mode, Planner};

/// The wavelength grid every quantity is built on (380–775 nm, 5 nm, 80 samples).
pub const GRID: WavelengthGrid = WavelengthGrid::VISIBLE_80;

/// The bundled inputs the window opens with (relative to the repository root).
pub const DEFAULT_INPUTS: [&str; 5] = [
    "brdf:plastic:color=cc:red:ks=0.2:n=100",
    "assets/luminaires/waverad_downlight.ies",
    "phase:hg:g=0.8",
    "cc:red",
    "cie:D65",
];

/// What a quantity is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Kind {
    /// A spectrum (reflectance or emitter).
    Spectrum,
    /// A luminaire's spectral emission distribution (sphere).
    Edf,
    /// A spectral BRDF (hemisphere × hemisphere).
    Brdf,
    /// A monochrome phase function (sphere × sphere).
    Phase,
}

impl Kind {
    /// The kind of a parsed input. An asset's kind is known only once its header is read
    /// ([`load`]); until then it has a spectrum's default parameters.
    #[must_use]
    pub fn of(input: &Input) -> Kind {
        match input {
            Input::Spectrum(_) | Input::Asset(_) => Kind::Spectrum,
            Input::Brdf(_) => Kind::Brdf,
            Input::Phase(_) => Kind::Phase,
            Input::Edf(_) => Kind::Edf,
        }
    }

    /// A short label.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Kind::Spectrum => "spectrum",
            Kind::Edf => "EDF",
            Kind::Brdf => "BRDF",
            Kind::Phase => "phase",
        }
    }

    /// The names of the threshold spaces, outer first.
    #[must_use]
    pub fn spaces(self) -> &'static [&'static str] {
        match self {
            Kind::Spectrum => &["wavelength"],
            Kind::Edf => &["directions", "wavelength"],
            Kind::Brdf => &["incoming", "outgoing", "wavelength"],
            Kind::Phase => &["incoming", "outgoing"],
        }
    }

    /// Whether the quantity has an incoming direction (a gizmo in the sphere view).
    #[must_use]
    pub fn has_incoming(self) -> bool {
        matches!(self, Kind::Brdf | Kind::Phase)
    }
}

/// How the thresholds are chosen.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum TargetMode {
    /// The thresholds as set.
    Thresholds,
    /// A compression ratio sets them.
    Ratio,
    /// An e(L2) in percent sets them.
    Error,
}

/// The compression parameters a person tunes (one set per quantity, with undo and redo).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Params {
    /// Relative thresholds, one per space, outer first.
    pub eps: Vec<f64>,
    /// Adaptive local thresholds.
    pub adaptive: bool,
    /// Global instead of generic thresholding.
    pub global: bool,
    /// Which target sets the thresholds.
    pub target: TargetMode,
    /// Target ratio (initial / kept).
    pub ratio: f64,
    /// Target e(L2), percent.
    pub error_percent: f64,
    /// Spectral basis: `auto` or a basis name.
    pub basis: String,
    /// Subdivision level of the directional spaces (the 1D level for a spectrum; 0 = deepest).
    pub level: usize,
}

impl Params {
    /// The defaults for a kind: ratio 16:1, adaptive, generic, automatic basis.
    #[must_use]
    pub fn default_for(kind: Kind) -> Params {
        Params {
            eps: vec![1e-2; kind.spaces().len()],
            adaptive: true,
            global: false,
            target: TargetMode::Ratio,
            ratio: 16.0,
            error_percent: 2.0,
            basis: "auto".into(),
            level: match kind {
                Kind::Spectrum => 0,
                Kind::Edf => 4,
                Kind::Brdf | Kind::Phase => 3,
            },
        }
    }

    /// Whether changing from `self` to `other` needs the quantity rebuilt (level or basis).
    #[must_use]
    pub fn needs_rebuild(&self, other: &Params) -> bool {
        self.level != other.level || self.basis != other.basis
    }

    fn settings(&self) -> Settings {
        Settings {
            eps: self.eps.clone(),
            adaptive: self.adaptive,
            mode: if self.global {
                ThresholdMode::Global
            } else {
                ThresholdMode::Generic
            },
        }
    }

    fn target(&self) -> CompressionTarget {
        match self.target {
            TargetMode::Thresholds => CompressionTarget::Thresholds,
            TargetMode::Ratio => CompressionTarget::Ratio(self.ratio),
            TargetMode::Error => CompressionTarget::ErrorL2Percent(self.error_percent),
        }
    }
}

/// A tabulated directional quantity with its transform.
pub struct Table<S: Compressible> {
    /// The table.
    pub table: Tabulated<S>,
    /// Its transform.
    pub transformed: Transformed<S>,
    /// The spectral plan (None for monochrome).
    pub plan: Option<Arc<Plan>>,
    /// The threshold indices, built on first use: non-adaptive (also the global mode's) and
    /// adaptive. Every later threshold change re-thresholds from them.
    pub indices: [std::sync::OnceLock<ThresholdIndex>; 2],
}

impl<S: Compressible + Samples + Indexable> Table<S> {
    /// The index for `settings`' adaptivity and mode.
    pub fn index(&self, settings: &Settings) -> &ThresholdIndex {
        let adaptive = settings.adaptive && settings.mode == ThresholdMode::Generic;
        self.indices[usize::from(adaptive)]
            .get_or_init(|| index_for(&self.transformed, settings, self.plan.clone()))
    }

    /// The compression for `params` from the kept index, with the exact pass (albedo scale,
    /// e(L1), e(L2)) done once on the result.
    pub fn compress(&self, params: &Params) -> Compressed<S> {
        let settings = params.settings();
        let index = self.index(&settings);
        let plan = self.plan.clone();
        let mut c = match params.target() {
            CompressionTarget::Thresholds => rethreshold(&self.table, index, &settings, plan),
            CompressionTarget::Ratio(r) => ratio_from_index(&self.table, index, &settings, plan, r),
            CompressionTarget::ErrorL2Percent(e) => {
                error_from_index(&self.table, index, &settings, plan, e)
            }
        };
        finish_exact(&self.table, &mut c);
        c
    }
}

/// The data a quantity was built from.
pub enum Source {
    /// A spectrum on [`GRID`].
    Spectrum {
        /// Emitter or reflectance.
        kind: SpectrumKind,
        /// Its samples.
        spectrum: Spectrum,
    },
    /// A spectral directional quantity (EDF, BRDF).
    Spectral(Table<Vec<f64>>),
    /// A monochrome directional quantity (phase function).
    Mono(Table<f64>),
    /// A loaded compressed asset: no original to compare with.
    Asset(Asset),
}

/// A loaded quantity.
pub struct Built {
    /// Display name.
    pub name: String,
    /// The input (file path or specification) it was loaded from.
    pub input: String,
    /// What it is.
    pub kind: Kind,
    /// Its data.
    pub source: Source,
    /// Seconds to tabulate and transform it.
    pub build_secs: f64,
}

impl Built {
    /// Number of initial coefficients (leaf tuples × values).
    #[must_use]
    pub fn size(&self) -> usize {
        match &self.source {
            Source::Spectrum { spectrum, .. } => spectrum.values.len(),
            Source::Spectral(t) => {
                t.table.leaves.len() * t.table.leaves.first().map_or(0, Vec::len)
            }
            Source::Mono(t) => t.table.leaves.len(),
            Source::Asset(Asset::Spectral(c)) => c.stats.initial,
            Source::Asset(Asset::Mono(c)) => c.stats.initial,
            Source::Asset(Asset::Spectrum(s)) => s.grid.len,
        }
    }

    /// The directional levels, outer first.
    #[must_use]
    pub fn levels(&self) -> Vec<usize> {
        match &self.source {
            Source::Spectrum { .. } | Source::Asset(Asset::Spectrum(_)) => vec![],
            Source::Spectral(t) => t.table.meshes.iter().map(|m| m.level).collect(),
            Source::Mono(t) => t.table.meshes.iter().map(|m| m.level).collect(),
            Source::Asset(Asset::Spectral(c)) => c.meshes.iter().map(|m| m.level).collect(),
            Source::Asset(Asset::Mono(c)) => c.meshes.iter().map(|m| m.level).collect(),
        }
    }
}

/// What an input string names.
/// Loads an input with the parameters' level and basis: a file (`.ies` luminaire, `.wvr`
/// asset, `.bsdf`/`.binary` measured BRDF, `.csv`/`.spd` spectrum) or a specification
/// (`brdf:SPEC`, `phase:SPEC`, `cc:PATCH`, `cie:NAME`). `cancel` is checked between steps.
///
/// # Errors
/// A message naming the input and what is wrong with it.
pub fn load(input: &str, params: &Params) -> anyhow::Result<Built> {
    let t0 = Instant::now();
    let parsed = Input::parse(input)?;
    if let Input::Asset(path) = &parsed {
        let (header, a) = asset::read(path, &waverad::io::Limits::for_assets())?;
        let kind = match header.kind {
            asset::AssetKind::Spectrum => Kind::Spectrum,
            asset::AssetKind::Edf => Kind::Edf,
            asset::AssetKind::Brdf => Kind::Brdf,
            asset::AssetKind::Phase => Kind::Phase,
            other => bail!("{input}: a {other} asset is not shown by the inspector"),
        };
        return Ok(Built {
            name: file_name(input),
            input: input.into(),
            kind,
            source: Source::Asset(a),
            build_secs: t0.elapsed().as_secs_f64(),
        });
    }
    let kind = Kind::of(&parsed);
    let spec = parsed.spec();
    let spec = spec.as_str();
    for (space, l) in [("level", params.level)] {
        if kind != Kind::Spectrum && !(1..=6).contains(&l) {
            bail!("{input}: {space} {l} is outside 1..6 for a directional quantity here");
        }
    }
    let basis_mode = Mode::Periodization;
    let (name, source) = match kind {
        Kind::Spectrum => {
            let (name, s) = load_spectrum(spec, GRID, &Limits::default())
                .with_context(|| format!("{input}: not a readable spectrum"))?;
            let kind = SpectrumKind::guess(&s.values);
            (name, Source::Spectrum { kind, spectrum: s })
        }
        Kind::Brdf => {
            let b = build_brdf(
                spec,
                GRID,
                params.level,
                params.level,
                &params.basis,
                basis_mode,
            )
            .with_context(|| format!("{input}: not a BRDF"))?;
            (
                b.name,
                Source::Spectral(Table {
                    table: b.table,
                    transformed: b.transformed,
                    plan: Some(b.plan),
                    indices: Default::default(),
                }),
            )
        }
        Kind::Phase => {
            let p = waverad::phase::PhaseFunction::parse(spec)
                .with_context(|| format!("{input}: not a phase function"))?;
            let b = build_phase(spec.to_string(), move |mu| p.eval(mu), params.level);
            (
                b.name,
                Source::Mono(Table {
                    table: b.table,
                    transformed: b.transformed,
                    plan: None,
                    indices: Default::default(),
                }),
            )
        }
        Kind::Edf => {
            let e = waverad::quantity::edf::build_from_ies(
                Path::new(spec),
                "D65",
                params.level,
                GRID,
                &params.basis,
                basis_mode,
                None,
            )?; // The reader's errors name the file and line.
            (
                e.name,
                Source::Spectral(Table {
                    table: e.table,
                    transformed: e.transformed,
                    plan: Some(e.plan),
                    indices: Default::default(),
                }),
            )
        }
    };
    Ok(Built {
        name,
        input: input.into(),
        kind,
        source,
        build_secs: t0.elapsed().as_secs_f64(),
    })
}

fn file_name(input: &str) -> String {
    Path::new(input)
        .file_name()
        .map_or_else(|| input.to_string(), |n| n.to_string_lossy().into_owned())
}

/// A compressed quantity of any kind.
#[derive(Clone)]
pub enum Packed {
    /// A spectral directional quantity.
    Spectral(Arc<Compressed<Vec<f64>>>),
    /// A monochrome directional quantity.
    Mono(Arc<Compressed<f64>>),
    /// A spectrum.
    Spectrum(Arc<asset::CompressedSpectrum>),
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
    /// Polar curves (plane name, angle degrees, value), original then compressed.
    pub polar: Vec<Curve>,
    /// The direction the spectrum was taken at.
    pub picked: Option<DVec3>,
    /// Seconds the whole job took (compression and view data).
    pub job_secs: f64,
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
fn v_weights(grid: WavelengthGrid) -> Vec<f64> {
    let v = photopic_v();
    (0..grid.len)
        .map(|i| v.at(grid.wavelength(i)) * grid.step_nm)
        .collect()
}

/// Number of random evaluations timed for the reconstruction time shown live.
pub const LIVE_TIMING_EVALS: usize = 20_000;

/// Compresses `built` with `params` (or reuses `previous` when only the view changed) and
/// computes the view data at `view`.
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
    let reuse = previous.filter(|p| p.params_in == *params || p.params == *params);
    let mut out = match &built.source {
        Source::Spectrum { kind, spectrum } => spectrum_outcome(built, *kind, spectrum, params)?,
        Source::Spectral(t) => {
            let c = match reuse.map(|p| &p.packed) {
                Some(Packed::Spectral(c)) => c.clone(),
                _ => Arc::new(t.compress(params)),
            };
            directional_outcome(built, Some(t), &c, params, view, reuse)
        }
        Source::Mono(t) => {
            let c = match reuse.map(|p| &p.packed) {
                Some(Packed::Mono(c)) => c.clone(),
                _ => Arc::new(t.compress(params)),
            };
            directional_outcome(built, Some(t), &c, params, view, reuse)
        }
        Source::Asset(Asset::Spectral(c)) => {
            directional_outcome::<Vec<f64>>(built, None, &Arc::new(c.clone()), params, view, None)
        }
        Source::Asset(Asset::Mono(c)) => {
            directional_outcome::<f64>(built, None, &Arc::new(c.clone()), params, view, None)
        }
        Source::Asset(Asset::Spectrum(s)) => {
            let recon = s.reconstruct();
            let st = s.stats.clone().unwrap_or_default();
            let x = s.grid.wavelengths();
            Outcome {
                packed: Packed::Spectrum(Arc::new(s.clone())),
                stats: LiveStats {
                    name: built.name.clone(),
                    kind: "spectrum".into(),
                    kept: s.sparse.kept.len(),
                    initial: s.grid.len,
                    ratio: s.grid.len as f64 / s.sparse.kept.len().max(1) as f64,
                    bytes: <Vec<f64> as Compressible>::stored_bytes(&s.sparse),
                    e_l1_percent: st.e_l1_percent,
                    e_l2_percent: st.e_l2_percent,
                    basis: Some(format!(
                        "{} {} L{}",
                        s.plan.basis().name,
                        s.plan.mode(),
                        s.plan.level()
                    )),
                    ..LiveStats::default()
                },
                params: params.clone(),
                params_in: params.clone(),
                lobe_original: None,
                lobe_compressed: None,
                error: None,
                lobe_label: (String::new(), String::new()),
                spectrum_original: None,
                spectrum_compressed: Some(Curve {
                    name: "reconstructed".into(),
                    x,
                    y: recon,
                }),
                coefficients: Vec::new(),
                polar: Vec::new(),
                picked: None,
                job_secs: 0.0,
            }
        }
    };
    out.params_in = params.clone();
    out.job_secs = t0.elapsed().as_secs_f64();
    Ok(out)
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
    let r = compress_spectrum(planner, s, kind, &spec, target)?;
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
        picked: None,
        job_secs: 0.0,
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

fn directional_outcome<S: Compressible + Samples>(
    built: &Built,
    table: Option<&Table<S>>,
    c: &Arc<Compressed<S>>,
    params: &Params,
    view: ViewDirs,
    reuse: Option<&Outcome>,
) -> Outcome
where
    Packed: From<Arc<Compressed<S>>>,
{
    let two = c.meshes.len() == 2;
    let outer = two.then_some(view.incoming);
    let inner_mesh = c.meshes.last().expect("a mesh").clone();
    let m = c.value_len();
    let grid = c.plan.as_ref().map(|_| GRID);
    // Scalar per value set: candela for an EDF, the V-weighted mean for a BRDF, the value
    // for a monochrome quantity.
    let vw = grid.map(v_weights);
    let vsum: f64 = vw.as_ref().map_or(1.0, |w| w.iter().sum());
    let scalar = |vals: &[f64]| -> f64 {
        match (&vw, built.kind) {
            (Some(w), Kind::Edf) => {
                KM_LM_PER_W * vals.iter().zip(w).map(|(a, b)| a * b).sum::<f64>()
            }
            (Some(w), _) => vals.iter().zip(w).map(|(a, b)| a * b).sum::<f64>() / vsum,
            (None, _) => vals[0],
        }
    };
    let (label, unit) = match built.kind {
        Kind::Edf => ("luminous intensity", "cd"),
        Kind::Brdf => ("BRDF (luminance-weighted)", "1/sr"),
        _ => ("phase function", "1/sr"),
    };
    let lobe_of = |vals: &[f64]| Lobe {
        domain: inner_mesh.domain,
        level: inner_mesh.level,
        values: vals.chunks_exact(m).map(|v| scalar(v) as f32).collect(),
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
            let flat: Vec<f64> = t.table.leaves[offset..offset + n_inner]
                .iter()
                .flat_map(|v| v.samples().to_vec())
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
    let dirs: Vec<DVec3> = if two {
        vec![view.incoming, picked]
    } else {
        vec![picked]
    };
    let mut sc = c.scratch();
    let mut at = vec![0.0; m];
    c.eval_with_scratch(&dirs, &mut at, &mut sc);
    let leaf = inner_mesh.locate(picked).map(|id| id.index as usize);
    let orig_at: Option<Vec<f64>> = match (table, orig_leaf, leaf) {
        (Some(t), Some(off), Some(l)) => Some(t.table.leaves[off + l].samples().to_vec()),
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
                    let co = plan.analyze(o);
                    let recon_c = plan.analyze(&at);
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
    let polar = polar_curves(built.kind, table, c, view.incoming);
    let reconstruction_us = match reuse {
        Some(p) => p.stats.reconstruction_us,
        None => time_eval_us(c, LIVE_TIMING_EVALS),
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
            analysis_secs: c.stats.analysis_secs,
            reconstruction_us,
            basis: c
                .plan
                .as_ref()
                .map(|p| format!("{} {} L{}", p.basis().name, p.mode(), p.level())),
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
        picked: Some(picked),
        job_secs: 0.0,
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

/// Polar curves: the C0–C180 and C90–C270 planes of an EDF (angle from nadir, negative on
/// the C180/C270 side, as photometric tools draw them), the incidence plane of a BRDF or a
/// phase function (signed angle from the normal / the forward direction), each for the
/// original table (when present) and the reconstruction, 1° steps.
fn polar_curves<S: Compressible + Samples>(
    kind: Kind,
    table: Option<&Table<S>>,
    c: &Compressed<S>,
    incoming: DVec3,
) -> Vec<Curve> {
    let m = c.value_len();
    let vw = c.plan.as_ref().map(|_| v_weights(GRID));
    let vsum: f64 = vw.as_ref().map_or(1.0, |w| w.iter().sum());
    let scalar = |vals: &[f64]| -> f64 {
        match (&vw, kind) {
            (Some(w), Kind::Edf) => {
                KM_LM_PER_W * vals.iter().zip(w).map(|(a, b)| a * b).sum::<f64>()
            }
            (Some(w), _) => vals.iter().zip(w).map(|(a, b)| a * b).sum::<f64>() / vsum,
            (None, _) => vals[0],
        }
    };
    let inc_az = incoming.y.atan2(incoming.x);
    type Plane = (String, Box<dyn Fn(f64) -> DVec3>);
    let planes: Vec<Plane> = match kind {
        Kind::Edf => vec![
            (
                "C0–C180".into(),
                Box::new(|a: f64| DVec3::new(a.sin(), 0.0, -a.cos())),
            ),
            (
                "C90–C270".into(),
                Box::new(|a: f64| DVec3::new(0.0, a.sin(), -a.cos())),
            ),
        ],
        Kind::Brdf => vec![(
            "incidence plane".into(),
            Box::new(move |a: f64| {
                // Positive angles on the mirror side.
                let (s, co) = a.sin_cos();
                DVec3::new(-s * inc_az.cos(), -s * inc_az.sin(), co)
            }),
        )],
        _ => {
            let fwd = -incoming;
            let side = fwd.any_orthonormal_vector();
            vec![(
                "scattering plane".into(),
                Box::new(move |a: f64| fwd * a.cos() + side * a.sin()),
            )]
        }
    };
    let range: Vec<f64> = match kind {
        Kind::Brdf => (-89..=89).map(f64::from).collect(),
        _ => (-180..=180).map(f64::from).collect(),
    };
    let two = c.meshes.len() == 2;
    let mut sc = c.scratch();
    let mut buf = vec![0.0; m];
    let mut out = Vec::new();
    for (name, dir) in &planes {
        if let Some(t) = table {
            let n_inner = t.table.meshes.last().expect("mesh").len();
            let offset = if two {
                t.table.meshes[0]
                    .locate(incoming)
                    .map_or(0, |id| id.index as usize)
                    * n_inner
            } else {
                0
            };
            let inner = t.table.meshes.last().expect("mesh");
            let y = range
                .iter()
                .map(|a| {
                    inner.locate(dir(a.to_radians())).map_or(0.0, |id| {
                        scalar(t.table.leaves[offset + id.index as usize].samples())
                    })
                })
                .collect();
            out.push(Curve {
                name: format!("{name} original"),
                x: range.clone(),
                y,
            });
        }
        let y = range
            .iter()
            .map(|a| {
                let d = dir(a.to_radians());
                let dirs = if two { vec![incoming, d] } else { vec![d] };
                c.eval_with_scratch(&dirs, &mut buf, &mut sc);
                scalar(&buf)
            })
            .collect();
        out.push(Curve {
            name: format!("{name} compressed"),
            x: range.clone(),
            y,
        });
    }
    out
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
    }
}

/// Undo and redo of parameter changes.
#[derive(Clone, Debug, Default)]
pub struct History {
    undo: Vec<Params>,
    redo: Vec<Params>,
}

impl History {
    /// Records `before` as the state to return to; clears the redo stack.
    pub fn record(&mut self, before: Params) {
        if self.undo.last() != Some(&before) {
            self.undo.push(before);
        }
        self.redo.clear();
    }

    /// The state before `current`, if any (`current` goes onto the redo stack).
    pub fn undo(&mut self, current: Params) -> Option<Params> {
        let p = self.undo.pop()?;
        self.redo.push(current);
        Some(p)
    }

    /// The state undone last, if any (`current` goes onto the undo stack).
    pub fn redo(&mut self, current: Params) -> Option<Params> {
        let p = self.redo.pop()?;
        self.undo.push(current);
        Some(p)
    }

    /// Whether there is something to undo.
    #[must_use]
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// Whether there is something to redo.
    #[must_use]
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use waverad::quantity::directional::reconstruct_all;
    use waverad::quantity::pipeline::table_errors;

    fn small(kind: Kind) -> Params {
        let mut p = Params::default_for(kind);
        p.level = 2;
        p.basis = "haar".into();
        p
    }

    #[test]
    fn statistics_are_the_cores_figures() {
        // The EDF outcome's figures are those of the core's compression, and its error is
        // the weighted error of a full independent reconstruction.
        let root = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../assets/luminaires/waverad_downlight.ies"
        );
        let mut p = small(Kind::Edf);
        p.level = 3;
        let b = load(root, &p).unwrap();
        let o = compute(&b, &p, ViewDirs::default(), None).unwrap();
        let Packed::Spectral(c) = &o.packed else {
            panic!("spectral")
        };
        let Source::Spectral(t) = &b.source else {
            panic!("table")
        };
        assert_eq!(o.stats.ratio, c.stats.ratio);
        assert!(
            (o.stats.ratio - 16.0).abs() < 0.05 * 16.0,
            "{}",
            o.stats.ratio
        );
        let recon: Vec<f64> = reconstruct_all(c).iter().map(|v| v * c.scale).collect();
        let e = table_errors(&t.table, &recon);
        assert!((e.e_l2_percent - o.stats.e_l2_percent).abs() < 1e-9);
        assert_eq!(o.stats.kept, c.stats.kept);
        // The lobe is the candela of each triangle: the mean over the triangle of the IES
        // candela, so its solid-angle integral is the table's luminous flux.
        let lobe = o.lobe_original.as_ref().unwrap();
        let flux: f64 = lobe
            .values
            .iter()
            .zip(t.table.meshes[0].leaf_areas())
            .map(|(v, a)| f64::from(*v) * a)
            .sum();
        let want = waverad::quantity::edf::luminous_flux_lm(&t.table, GRID);
        assert!((flux - want).abs() < 1e-4 * want, "{flux} vs {want}");
        // Threshold mode with the eps the search found gives the same compression back.
        let mut q = o.params.clone();
        q.target = TargetMode::Thresholds;
        let o2 = compute(&b, &q, ViewDirs::default(), None).unwrap();
        assert_eq!(o2.stats.kept, o.stats.kept);
    }

    #[test]
    fn spectra_brdfs_and_phase_functions_load_and_compress() {
        for input in [
            "cc:red",
            "cie:D65",
            "brdf:plastic:color=cc:red:ks=0.2:n=50",
            "phase:hg:g=0.5",
        ] {
            let kind = Kind::of(&Input::parse(input).unwrap());
            let mut p = small(kind);
            if kind == Kind::Spectrum {
                p.level = 0;
                p.basis = "auto".into();
            }
            let b = load(input, &p).unwrap();
            let o = compute(&b, &p, ViewDirs::default(), None).unwrap();
            assert!(
                o.stats.kept > 0 && o.stats.kept < o.stats.initial,
                "{input}"
            );
            assert!(o.stats.e_l2_percent.is_finite(), "{input}");
            if kind.has_incoming() {
                let e = o.error.as_ref().unwrap();
                assert_eq!(e.values.len(), e.domain.count(e.level));
                assert!(e.values.iter().all(|v| v.is_finite() && *v >= 0.0));
            }
        }
    }

    #[test]
    fn a_tighter_threshold_keeps_more_and_errs_less() {
        let p0 = small(Kind::Phase);
        let b = load("phase:hg:g=0.7", &p0).unwrap();
        let mut p = p0.clone();
        p.target = TargetMode::Thresholds;
        p.eps = vec![1e-1, 1e-1];
        let loose = compute(&b, &p, ViewDirs::default(), None).unwrap();
        p.eps = vec![1e-4, 1e-4];
        let tight = compute(&b, &p, ViewDirs::default(), None).unwrap();
        assert!(tight.stats.kept > loose.stats.kept);
        assert!(tight.stats.e_l2_percent < loose.stats.e_l2_percent);
    }

    #[test]
    fn bad_inputs_name_what_is_wrong() {
        let dir = std::env::temp_dir().join(format!("waverad-gui-model-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bad = dir.join("broken.ies");
        std::fs::write(&bad, "IESNA:LM-63-2002\nnot a luminaire\n").unwrap();
        let e = load(bad.to_str().unwrap(), &small(Kind::Edf))
            .err()
            .unwrap();
        assert!(format!("{e:#}").contains("broken.ies"), "{e:#}");
        let e = load("brdf:plastic:ks=banana", &small(Kind::Brdf))
            .err()
            .unwrap();
        assert!(format!("{e:#}").contains("ks"), "{e:#}");
        let e = load("cc:nonsense-patch", &small(Kind::Spectrum))
            .err()
            .unwrap();
        assert!(format!("{e:#}").contains("nonsense-patch"), "{e:#}");
    }

    #[test]
    fn exported_assets_read_back_with_the_same_figures() {
        let p = small(Kind::Brdf);
        let b = load("brdf:ggx:copper:alpha=0.3", &p).unwrap();
        let o = compute(&b, &p, ViewDirs::default(), None).unwrap();
        let bytes = asset_bytes(&b, &o.packed);
        let (h, a) = asset::decode_with_header(&bytes, "mem").unwrap();
        assert_eq!(h.stats.as_ref().unwrap().kept, o.stats.kept);
        let Asset::Spectral(c2) = a else {
            panic!("spectral")
        };
        let Packed::Spectral(c) = &o.packed else {
            panic!("spectral")
        };
        // The asset's values are quantised to 1 % of the error budget's squared error (a
        // tenth of e(L2) in norm): over random direction pairs the two differ by about that.
        let (mut a1, mut a2) = (vec![0.0; 80], vec![0.0; 80]);
        let (mut num, mut den) = (0.0, 0.0);
        for d in waverad::quantity::dense::random_dirs(&c.meshes, 400, 3) {
            c.eval_with_scratch(&d, &mut a1, &mut c.scratch());
            c2.eval_with_scratch(&d, &mut a2, &mut c2.scratch());
            for (x, y) in a1.iter().zip(&a2) {
                num += (x - y).powi(2);
                den += x * x;
            }
        }
        let diff = 100.0 * (num / den).sqrt();
        let e = o.stats.e_l2_percent;
        assert!(
            diff <= 0.3 * e + 1e-4,
            "asset differs by {diff} %, e(L2) {e} %"
        );
    }

    #[test]
    fn history_undoes_and_redoes_in_order() {
        let mut h = History::default();
        let mut p = Params::default_for(Kind::Edf);
        let a = p.clone();
        p.eps[0] = 0.5;
        h.record(a.clone());
        let b = p.clone();
        p.eps[1] = 0.25;
        h.record(b.clone());
        let c = p.clone();
        assert_eq!(h.undo(c.clone()), Some(b.clone()));
        assert_eq!(h.undo(b.clone()), Some(a.clone()));
        assert_eq!(h.undo(a.clone()), None);
        assert_eq!(h.redo(a.clone()), Some(b.clone()));
        assert_eq!(h.redo(b.clone()), Some(c.clone()));
        assert!(!h.can_redo());
    }
}
