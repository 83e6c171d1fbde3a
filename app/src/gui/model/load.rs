//! Loading an input into a built quantity: a file or specification through the core's
//! `Input::parse` and builders, or a `.wvr` asset.

use super::{GRID, Kind, Params};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, bail};
use waverad::io::Limits;
use waverad::quantity::asset::{self, Asset};
use waverad::quantity::directional::{
    Compressed, QuantityKind, Samples, Settings, Tabulated, Transformed, error_from_index,
    finish_exact_with, index_for, index_from_table, leaf_samples, max_table_albedo,
    ratio_from_index, rethreshold,
};
use waverad::quantity::input::Input;

use waverad::quantity::edf::BuiltEdf;
use waverad::quantity::pipeline::{CompressionTarget, build_phase, tabulate_brdf};
use waverad::quantity::spectrum::SpectrumKind;
use waverad::quantity::sphere_basis::SphereChoice;
use waverad::spectrum::Spectrum;
use waverad::spectrum::load::load_spectrum;
use waverad::wavelet::Mode;
use waverad::wavelet::dwt::Plan;
use waverad::wavelet::index::{Indexable, ThresholdIndex};
use waverad::wavelet::nested::{Compressible, ThresholdMode};

/// What a table's threshold indices are built from.
pub enum IndexFrom<S: Compressible> {
    /// The whole generic transform, kept beside the table (small quantities: an EDF, a
    /// monochrome phase function).
    Transform(Transformed<S>),
    /// The table itself, one outer coefficient at a time
    /// ([`waverad::quantity::directional::index_from_table`]): a level-4×4 80-λ BRDF's
    /// transform would be another 0.68 GB beside its table.
    Table(IndexBuilder<S>),
}

/// Builds a threshold index straight from a table.
pub type IndexBuilder<S> = fn(&Tabulated<S>, &Settings, Option<Arc<Plan>>) -> ThresholdIndex;

/// A tabulated directional quantity and what its threshold indices come from.
pub struct Table<S: Compressible> {
    /// The table.
    pub table: Tabulated<S>,
    /// The transform, or the builder that reads the table.
    pub index_from: IndexFrom<S>,
    /// The spectral plan (None for monochrome).
    pub plan: Option<Arc<Plan>>,
    /// The threshold indices, built on first use: non-adaptive (also the global mode's) and
    /// adaptive. Every later threshold change re-thresholds from them.
    pub indices: [std::sync::OnceLock<ThresholdIndex>; 2],
    /// A BRDF table's largest albedo, computed on the first exact pass.
    pub albedo: std::sync::OnceLock<f64>,
    /// Every coefficient kept ([`Table::lossless`]), built on first use.
    pub lossless: std::sync::OnceLock<Arc<Compressed<S>>>,
    /// An EDF's luminaire, for the vertex bases (their coefficients come from the candela
    /// function's hat averages, not from the triangle table); None for other quantities.
    pub edf: Option<Arc<BuiltEdf>>,
}

impl<S: Compressible + Samples> Table<S> {
    /// The samples of leaf (tuple) `i`: its values, or an RGB table's coordinates expanded to
    /// its spectrum ([`leaf_samples`]).
    pub fn leaf(&self, i: usize) -> std::borrow::Cow<'_, [f64]> {
        leaf_samples(self.table.leaves[i].samples(), self.plan.as_deref())
    }
}

impl<S: Compressible + Samples + Indexable> Table<S> {
    /// The index for `settings`' adaptivity and mode.
    pub fn index(&self, settings: &Settings) -> &ThresholdIndex {
        let adaptive = settings.adaptive && settings.mode == ThresholdMode::Generic;
        self.indices[usize::from(adaptive)].get_or_init(|| match &self.index_from {
            IndexFrom::Transform(t) => index_for(t, settings, self.plan.clone()),
            IndexFrom::Table(build) => build(&self.table, settings, self.plan.clone()),
        })
    }

    /// The compression for `params` re-thresholded from the kept index, without the exact
    /// pass: its e(L2) is the index's coefficient-domain figure, its e(L1) is not known yet
    /// and its albedo scale is 1 ([`Table::refine`] finishes it).
    pub fn compress_live(&self, params: &Params) -> Compressed<S> {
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
        c.stats.e_l1_percent = f64::NAN;
        c.stats.e_l2_percent = c.stats.e_l2_coeff_percent.unwrap_or(f64::NAN);
        c
    }

    /// Every non-zero coefficient kept (the table exactly, to rounding): the preview's
    /// uncompressed reference for a quantity the renderer takes in compressed form. Built
    /// once per table (every preview restart uses it).
    pub fn lossless(&self) -> Arc<Compressed<S>> {
        self.lossless
            .get_or_init(|| {
                let spaces = self.table.meshes.len() + usize::from(self.plan.is_some());
                let settings = Settings {
                    eps: vec![0.0; spaces],
                    adaptive: false,
                    mode: ThresholdMode::Generic,
                };
                Arc::new(rethreshold(
                    &self.table,
                    self.index(&settings),
                    &settings,
                    self.plan.clone(),
                ))
            })
            .clone()
    }

    /// The exact pass of a live compression (albedo scale, e(L1), e(L2) after the clamp).
    pub fn refine(&self, c: &mut Compressed<S>) {
        let albedo = (self.table.kind == QuantityKind::Brdf).then(|| {
            *self
                .albedo
                .get_or_init(|| max_table_albedo(&self.table, self.plan.as_deref()))
        });
        finish_exact_with(&self.table, c, albedo);
    }
}

impl Table<Vec<f64>> {
    /// [`Table::compress_live`], or for an EDF in a vertex basis (or the automatic choice
    /// among Haar, linear and butterfly) the compression in that basis
    /// ([`BuiltEdf::compress`]: no threshold index there, so its exact pass is done too).
    /// The flag says whether the exact pass is done (nothing left for [`Table::refine`]).
    pub fn compress_spectral_live(&self, params: &Params) -> (Compressed<Vec<f64>>, bool) {
        match (&self.edf, params.sphere_choice()) {
            (Some(edf), choice) if choice != SphereChoice::Haar => (
                edf.compress(&params.settings(), params.target(), choice).0,
                true,
            ),
            _ => (self.compress_live(params), false),
        }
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
            Source::Asset(Asset::PhaseMu(c)) => c.stats.initial,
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
            Source::Asset(Asset::PhaseMu(c)) => vec![c.space.level()],
        }
    }
}

/// What rebuilding a quantity at another level will take, estimated from its current build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JobEstimate {
    /// Table values (leaf tuples × values per tuple).
    pub values: u64,
    /// Bytes of the table (and of the transform kept beside it, where one is).
    pub bytes: u64,
    /// Seconds to tabulate, scaled from the current build.
    pub secs: f64,
}

impl Built {
    /// The estimate for rebuilding at directional `level` (None for a spectrum or an
    /// asset): the table grows 4× per level and space; a leaf holds its values (f64) and a
    /// vector header (24 bytes); the time scales with the values.
    #[must_use]
    pub fn estimate(&self, level: usize) -> Option<JobEstimate> {
        let (leaves, per_leaf, spaces, current, keeps_transform) = match &self.source {
            Source::Spectral(t) => (
                t.table.leaves.len() as f64,
                t.table.leaves.first().map_or(0, Vec::len) as f64,
                t.table.meshes.len() as i32,
                t.table.meshes[0].level as i32,
                matches!(t.index_from, IndexFrom::Transform(_)),
            ),
            Source::Mono(t) => (
                t.table.leaves.len() as f64,
                1.0,
                t.table.meshes.len() as i32,
                t.table.meshes[0].level as i32,
                matches!(t.index_from, IndexFrom::Transform(_)),
            ),
            _ => return None,
        };
        let factor = 4f64.powi(spaces * (level as i32 - current));
        let (leaves, values) = (leaves * factor, leaves * factor * per_leaf);
        let leaf_bytes = if per_leaf > 1.0 { 24.0 } else { 0.0 };
        let bytes = (values * 8.0 + leaves * leaf_bytes) * if keeps_transform { 2.0 } else { 1.0 };
        Some(JobEstimate {
            values: values as u64,
            bytes: bytes as u64,
            secs: self.build_secs * factor,
        })
    }
}

/// Rebuilds above this many bytes ask first.
pub const LARGE_JOB_BYTES: u64 = 2 << 30;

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
            let b = tabulate_brdf(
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
                    index_from: IndexFrom::Table(index_from_table),
                    plan: Some(b.plan),
                    indices: Default::default(),
                    albedo: Default::default(),
                    lossless: Default::default(),
                    edf: None,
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
                    index_from: IndexFrom::Transform(b.transformed),
                    plan: None,
                    indices: Default::default(),
                    albedo: Default::default(),
                    lossless: Default::default(),
                    edf: None,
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
                e.name.clone(),
                Source::Spectral(Table {
                    table: e.table.clone(),
                    index_from: IndexFrom::Transform(e.transformed.clone()),
                    plan: Some(e.plan.clone()),
                    indices: Default::default(),
                    albedo: Default::default(),
                    lossless: Default::default(),
                    edf: Some(Arc::new(e)),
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
