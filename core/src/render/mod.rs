//! Spectral rendering with the compressed data itself (DESIGN §5).
//!
//! - [`scene`]: a scene file built for rendering ([`RenderScene`]): BVH geometry, materials
//!   (wavelet-compressed BRDFs evaluated from their compressed form, analytic spectral BRDFs,
//!   spectral Lambertians, smooth dielectrics), lights (area emitters; IES luminaires as point
//!   lights with a compressed spectral EDF), homogeneous media ([`medium`]: spectral σ_s, σ_a
//!   and analytic or compressed μ-only spectral phase functions).
//! - [`path`]: the progressive spectral path tracer ([`Renderer`]): hero wavelengths or the
//!   full grid ([`SpectralMode`]), BRDF sampling through the wavelet hierarchy or cosine
//!   ([`BsdfSampling`]), next-event estimation with MIS, Russian roulette on the spectral
//!   albedo; all cores, deterministic for a seed.
//! - [`film`]: XYZ accumulation, tone mapping, PNG and OpenEXR (XYZ and spectral layouts),
//!   ΔE between images.
//! - [`preview`]: small scenes for the inspector's preview (a material on a sphere, a
//!   luminaire lighting a room).
//! - [`photon`]: spectral photon mapping with wavelet-compressed photon spectra.
//! - `pack` (see `waverad pack`): writes only what a scene uses.
//!
//! ```no_run
//! use std::sync::{Arc, atomic::AtomicBool};
//! use waverad::render::{RenderOptions, RenderScene, Renderer, ToneMap};
//!
//! let scene = Arc::new(RenderScene::load("assets/scenes/cornell_box.json".as_ref()).unwrap());
//! let mut r = Renderer::new(scene, RenderOptions::default());
//! let cancel = AtomicBool::new(false);
//! for _ in 0..4 {
//!     let info = r.pass(4, &cancel); // progressive: show r.film() after each pass
//!     println!("{} spp in {:.2} s", info.total_spp, info.seconds);
//! }
//! let rgba = r.film().srgb8(&ToneMap::default());
//! # let _ = rgba;
//! ```

pub mod film;
pub mod geometry;
pub mod material;
pub mod medium;
pub mod pack;
pub mod path;
pub mod photon;
pub mod preview;
pub mod scene;
pub mod spectral;

pub use film::{DeltaEStats, Film, ToneMap, ToneOperator, image_delta_e};
pub use material::{BsdfSampling, MaterialModel};
pub use path::{PassInfo, RenderOptions, Renderer, stream};
pub use scene::{RenderError, RenderScene};
pub use spectral::SpectralMode;
