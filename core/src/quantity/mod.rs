//! The radiometric quantities in wavelet form: spectra, and directional quantities (EDFs,
//! reflectances, BRDFs, phase functions) built on the generic transform.

pub mod asset;
pub mod codec;
pub mod dense;
pub mod directional;
pub mod edf;
pub mod harmonics;
pub mod input;
pub mod job;
pub mod phase_mu;
pub mod pipeline;
pub mod sources;
pub mod spectrum;
pub mod sphere_basis;

pub use spectrum::{SpectrumCompression, SpectrumKind, compress_spectrum};
