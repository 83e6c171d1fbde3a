//! waverad: measured radiometric data (spectra, spectral BRDFs, luminaire emission, phase
//! functions) represented in a sparse wavelet space.
//!
//! The crate is headless and has no GUI dependency. Start with [`wavelet`] (filter banks and
//! the 1D transform), [`spectrum`] (grids, sampled spectra, CIE colorimetry) and [`io`]
//! (readers with errors that name file, line and column). The modules depend on each other
//! one way only, in the order `ARCHITECTURE.md` draws (checked by `tests/architecture.rs`).
//!
//! Features: `render` (default) builds [`render`], the spectral path tracer and photon map;
//! `validate` builds the validation suites (`stiff`, `tradeoff`, `sampling::report`) that the
//! `waverad report` commands and the tests print.

pub mod brdf;
pub mod file;
pub mod io;
pub mod memo;
pub mod phase;
pub mod quantity;
#[cfg(feature = "render")]
pub mod render;
pub mod sampling;
pub mod spectrum;
#[cfg(feature = "validate")]
pub mod stiff;
#[cfg(feature = "validate")]
pub mod tradeoff;
pub mod wavelet;
