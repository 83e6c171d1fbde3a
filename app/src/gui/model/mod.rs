//! The inspector's model, free of any GUI type: loading inputs into quantities, compressing
//! them with the core's functions, and the view data (lobes, error maps, spectra, polar
//! curves) that the panels draw. Everything here runs on worker threads and is tested
//! headless.
//!
//! - [`load`]: an input into a built quantity (the core's `Input::parse` and builders);
//! - [`outcome`]: a compression of it and everything the views draw;
//! - [`polar`]: the polar-plane curves of the lobes;
//! - [`history`]: undo and redo of the parameters.

mod history;
mod load;
mod outcome;
mod polar;
#[cfg(test)]
mod tests;

pub use history::History;
pub use load::{Built, JobEstimate, LARGE_JOB_BYTES, Source, Table, load};
pub use outcome::*;

use waverad::quantity::directional::Settings;
use waverad::quantity::input::Input;
use waverad::quantity::pipeline::CompressionTarget;
use waverad::quantity::spectrum::Criterion;
use waverad::quantity::sphere_basis::SphereChoice;
use waverad::spectrum::WavelengthGrid;
use waverad::wavelet::nested::ThresholdMode;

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
    /// What the `auto` search of a spectrum minimises.
    #[serde(default)]
    pub criterion: Criterion,
    /// The light a reflectance's colour figures (and the xyz and ΔE2000 criteria) use.
    #[serde(default = "default_illuminant")]
    pub illuminant: String,
    /// Subdivision level of the directional spaces (the 1D level for a spectrum; 0 = deepest).
    pub level: usize,
    /// The spherical basis of an EDF's directions: `haar`, `linear`, `butterfly` or `auto`
    /// (the command line's `--sphere-basis`; DESIGN §3.2).
    #[serde(default = "default_sphere")]
    pub sphere: String,
}

/// Spherical Haar: the command line's default spherical basis.
fn default_sphere() -> String {
    "haar".into()
}

/// D65: the illuminant of the colour figures unless a person picks another.
fn default_illuminant() -> String {
    "D65".into()
}

impl Params {
    /// The defaults for a kind, the command line's (`waverad compress`): ratio 16:1,
    /// non-adaptive, generic thresholds, automatic basis, level 4 for directional spaces
    /// (the paper's resolution). [`Params::reasons`] says why for each.
    #[must_use]
    pub fn default_for(kind: Kind) -> Params {
        Params {
            eps: vec![1e-2; kind.spaces().len()],
            adaptive: false,
            global: false,
            target: TargetMode::Ratio,
            ratio: 16.0,
            error_percent: 2.0,
            basis: "auto".into(),
            criterion: Criterion::L2,
            illuminant: default_illuminant(),
            level: match kind {
                Kind::Spectrum => 0,
                Kind::Edf | Kind::Brdf | Kind::Phase => 4,
            },
            sphere: default_sphere(),
        }
    }

    /// The spherical basis asked for ([`Params::sphere`]); Haar for a name it does not know.
    #[must_use]
    pub fn sphere_choice(&self) -> SphereChoice {
        self.sphere.parse().unwrap_or(SphereChoice::Haar)
    }

    /// One line per default saying why it is the default, for the compression panel.
    #[must_use]
    pub fn reasons() -> [(&'static str, &'static str); 5] {
        [
            (
                "ratio 16:1",
                "a target ratio gives comparable sizes across quantities; 16:1 keeps e(L2) of the bundled data within a few percent",
            ),
            (
                "adaptive off",
                "`waverad report brdf` and `report phase` compare both: non-adaptive thresholds gave 2-10x lower e(L2) at the same ratio",
            ),
            (
                "generic",
                "per-space relative thresholds: a space's details are kept or dropped by their own scale, not the whole tree's",
            ),
            (
                "basis auto",
                "the 1D basis with the lowest error at the target (e(L2) unless 'chosen by' says otherwise), searched over every shipped basis, mode, level to where the approximation stops shrinking, and wavelet-packet tree (Spectrum view shows its choice)",
            ),
            (
                "level 4",
                "the paper's resolution: 1024 directions per hemisphere, 2048 per sphere (a 4×4 80-λ BRDF is 84 M values)",
            ),
        ]
    }

    /// Whether changing from `self` to `other` needs the quantity rebuilt (level or basis).
    #[must_use]
    pub fn needs_rebuild(&self, other: &Params) -> bool {
        self.level != other.level || self.basis != other.basis
    }

    pub(crate) fn settings(&self) -> Settings {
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

    pub(crate) fn target(&self) -> CompressionTarget {
        match self.target {
            TargetMode::Thresholds => CompressionTarget::Thresholds,
            TargetMode::Ratio => CompressionTarget::Ratio(self.ratio),
            TargetMode::Error => CompressionTarget::ErrorL2Percent(self.error_percent),
        }
    }
}
