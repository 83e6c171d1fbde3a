//! The preview: progressive renders of the selected quantity, twice (with the compressed
//! quantity and with the uncompressed one), and the per-pixel ΔE2000 between the two.
//!
//! - A BRDF with its table: the path tracer of `waverad::render` ([`path_preview`]), a sphere
//!   of the material on a floor under a D65 area light (`render::preview::material_sphere`).
//! - An EDF with its table: the path tracer in `render::preview::luminaire_room`, the
//!   luminaire lighting a 4 × 4 × 3 m room; the reference keeps every coefficient (the
//!   table exactly, `Table::lossless`).
//! - A spectrum: swatches, original and compressed, under a chosen CIE illuminant
//!   ([`SWATCH_ILLUMINANTS`]; an emitter as its own colour), exact in one pass.
//! - A phase function with its table: single scattering of a pencil beam in a thin
//!   homogeneous medium, seen from the side so that scattering angles run from 30°
//!   (forward) to 150° (backward) across the image ([`Beam`]), with the compressed phase
//!   function beside the uncompressed table (a μ-only asset: at its grid wavelength nearest
//!   550 nm, alone). Not the path tracer, whose media take the same assets in a scene
//!   (DESIGN §5). Reinhard's curve on the luminance keeps both
//!   sides visible; the ΔE2000 map is taken on the displayed values.
//! - Assets (no table, no reference): spectral direct lighting, the preview this view had
//!   before the renderer existed. A BRDF asset is a sphere seen orthographically along −z,
//!   lit by a distant disc light (D65, 8° angular radius) from the upper left: radiance
//!   `L(λ) = f(ωi, ωo, λ) cos θi E(λ)` from the compressed form. An EDF asset lights the
//!   floor of a room seen from above (8 m × 8 m, the luminaire 2.5 m above its centre, nadir
//!   = −z), Lambertian with albedo 0.5: `L(λ) = ρ/π · I_e(ω, λ) cos θ / d²`.
//!
//! Colour: CIE 1931 XYZ on the grid, XYZ → linear sRGB, a fixed exposure (automatic for the
//! floor from the reference's 99th-percentile luminance), sRGB encoding, clipping. ΔE2000
//! between the two renders uses the D65 white at Y = 1 after exposure.

use std::sync::Arc;
use std::sync::mpsc::Sender;
use std::time::Instant;

use glam::DVec3;
use rand::RngExt;
use waverad::quantity::directional::Compressed;
use waverad::quantity::spectrum::SpectrumKind;
use waverad::spectrum::Spectrum;
use waverad::spectrum::cie::{ObserverKind, illuminant, observer};
use waverad::spectrum::colour::{
    Xyz, delta_e_2000, emission_to_xyz, reflectance_to_xyz, srgb_encode, white_point, xyz_to_lab,
    xyz_to_linear_srgb,
};

use super::jobs::JobCtx;
use super::model::{Built, GRID, Kind, Packed, Source};

/// Preview image side in pixels.
pub const SIDE: usize = 160;

/// One accumulated pass of the preview.
#[derive(Clone)]
pub struct Frame {
    /// Width and height.
    pub size: [usize; 2],
    /// The compressed render, RGBA8, top row first.
    pub rgba: Vec<u8>,
    /// The uncompressed render (None without an original table).
    pub reference: Option<Vec<u8>>,
    /// Per-pixel ΔE2000 of the compressed render against the uncompressed one.
    pub delta_e: Option<Vec<f32>>,
    /// Mean and largest ΔE2000.
    pub delta_e_stats: Option<(f64, f64)>,
    /// Passes accumulated.
    pub passes: u32,
    /// Samples per pixel.
    pub samples: u32,
    /// Seconds since the render started.
    pub secs: f64,
    /// What is shown.
    pub caption: String,
    /// Whether it compares the current setting with the pinned one (A/B) rather than the
    /// compressed quantity with the uncompressed one.
    pub ab: bool,
}

/// A scene function: spectral radiance samples for one pixel sample into `out`.
trait Shade: Sync {
    fn radiance(&self, px: [f64; 2], u: [f64; 2], out: &mut [f64], scratch: &mut Scratch) -> bool;
}

/// Per-thread scratch buffers for evaluations.
struct Scratch {
    spectral: Option<waverad::quantity::directional::EvalScratch>,
}

fn d65_on_grid() -> Vec<f64> {
    let d65 = illuminant("D65").expect("D65 is shipped");
    let w = xyz_weights();
    let raw: Vec<f64> = GRID.wavelengths().iter().map(|&l| d65.at(l)).collect();
    let y: f64 = raw.iter().zip(&w[1]).map(|(a, b)| a * b).sum();
    raw.iter().map(|v| v / y).collect()
}

/// CMF weights on the grid with Σ ȳ = 1 (a flat unit spectrum has Y = 1).
fn xyz_weights() -> [Vec<f64>; 3] {
    let o = observer(ObserverKind::Cie1931TwoDegree);
    let l = GRID.wavelengths();
    let norm: f64 = l.iter().map(|&x| o.y_bar.at(x)).sum();
    [&o.x_bar, &o.y_bar, &o.z_bar].map(|s| l.iter().map(|&x| s.at(x) / norm).collect())
}

/// An orthonormal frame with `n` as z.
fn frame(n: DVec3) -> (DVec3, DVec3) {
    let t = n.any_orthonormal_vector();
    (t, n.cross(t))
}

const LIGHT_DIR: DVec3 = DVec3::new(-0.45, 0.55, 0.70);
const LIGHT_COS: f64 = 0.990_268_068_7; // cos 8°

/// A direction in the light's disc from two uniforms (uniform in the cone).
fn light_sample(u: [f64; 2]) -> DVec3 {
    let l = LIGHT_DIR.normalize();
    let (t, b) = frame(l);
    let z = 1.0 - u[0] * (1.0 - LIGHT_COS);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f64::consts::PI * u[1];
    l * z + t * (r * phi.cos()) + b * (r * phi.sin())
}

/// The sphere's normal at a pixel position in [-1, 1]², if the ray hits it.
fn sphere_normal(px: [f64; 2]) -> Option<DVec3> {
    let r2 = px[0] * px[0] + px[1] * px[1];
    (r2 < 0.9 * 0.9).then(|| DVec3::new(px[0] / 0.9, px[1] / 0.9, (1.0 - r2 / 0.81).sqrt()))
}

struct BrdfSphere<F: Fn(DVec3, DVec3, &mut [f64], &mut Scratch) + Sync> {
    brdf: F,
    light: Vec<f64>,
}

impl<F: Fn(DVec3, DVec3, &mut [f64], &mut Scratch) + Sync> Shade for BrdfSphere<F> {
    fn radiance(&self, px: [f64; 2], u: [f64; 2], out: &mut [f64], s: &mut Scratch) -> bool {
        let Some(n) = sphere_normal(px) else {
            return false;
        };
        let l = light_sample(u);
        let (t, b) = frame(n);
        let local = |d: DVec3| DVec3::new(d.dot(t), d.dot(b), d.dot(n));
        let wi = local(l);
        let wo = local(DVec3::Z);
        if wi.z <= 0.0 || wo.z <= 0.0 {
            out.fill(0.0);
            return true;
        }
        (self.brdf)(wi.normalize(), wo.normalize(), out, s);
        for (o, e) in out.iter_mut().zip(&self.light) {
            *o *= wi.z * e;
        }
        true
    }
}

struct Floor<F: Fn(DVec3, &mut [f64], &mut Scratch) + Sync> {
    edf: F,
}

const FLOOR_HALF_M: f64 = 4.0;
const HEIGHT_M: f64 = 2.5;

impl<F: Fn(DVec3, &mut [f64], &mut Scratch) + Sync> Shade for Floor<F> {
    fn radiance(&self, px: [f64; 2], _u: [f64; 2], out: &mut [f64], s: &mut Scratch) -> bool {
        let p = DVec3::new(px[0] * FLOOR_HALF_M, px[1] * FLOOR_HALF_M, -HEIGHT_M);
        let d2 = p.length_squared();
        let w = p / d2.sqrt();
        (self.edf)(w, out, s);
        let cos = HEIGHT_M / d2.sqrt();
        for o in out.iter_mut() {
            *o *= 0.5 / std::f64::consts::PI * cos / d2;
        }
        true
    }
}

/// A phase function in a homogeneous medium lit by a pencil beam, seen from the side by a
/// pinhole camera, in single scattering (see [`BEAM`] for the geometry).
struct Beam<F: Fn(DVec3, DVec3, &mut Scratch) -> f64 + Sync> {
    /// p(ωi, ωo) with ωi the beam's direction of travel and ωo the scattered light's
    /// (p depends on ωi·ωo for an isotropic medium: forward scattering at ωo = ωi).
    phase: F,
    light: Vec<f64>,
}

/// The beam preview's geometry and medium: the beam runs along +x through the origin from
/// x = `x0` with radius `radius` (m) and irradiance 1 (times D65); the camera sits
/// `distance` m away along −y looking +y, with a 120° field of view, so the beam spans
/// scattering angles from 30° (forward, left) to 150° (backward, right).
struct BeamGeometry {
    x0: f64,
    radius: f64,
    distance: f64,
    tan_half_fov: f64,
    sigma_s: f64,
    sigma_a: f64,
}

/// See [`BeamGeometry`].
const BEAM: BeamGeometry = BeamGeometry {
    x0: -3.0,
    radius: 0.12,
    distance: 1.0,
    tan_half_fov: 1.732_050_807_568_877_2,
    sigma_s: 0.2,
    sigma_a: 0.05,
};

impl<F: Fn(DVec3, DVec3, &mut Scratch) -> f64 + Sync> Shade for Beam<F> {
    fn radiance(&self, px: [f64; 2], u: [f64; 2], out: &mut [f64], s: &mut Scratch) -> bool {
        let g = &BEAM;
        let c = DVec3::new(0.0, -g.distance, 0.0);
        let v = DVec3::new(px[0] * g.tan_half_fov, 1.0, px[1] * g.tan_half_fov).normalize();
        // The camera ray's stretch inside the beam's cylinder y² + z² ≤ r².
        let a = v.y * v.y + v.z * v.z;
        let b = c.y * v.y;
        let disc = b * b - a * (c.y * c.y - g.radius * g.radius);
        out.fill(0.0);
        if disc <= 0.0 {
            return true;
        }
        let (t0, t1) = ((-b - disc.sqrt()) / a, (-b + disc.sqrt()) / a);
        // One point of that stretch per sample (uniform, so the estimate is its length times
        // the integrand): single scattering of the beam towards the camera.
        let t = t0 + u[0] * (t1 - t0);
        let p = c + t * v;
        if p.x < g.x0 {
            return true;
        }
        let sigma_t = g.sigma_s + g.sigma_a;
        let attenuation = (-sigma_t * ((p.x - g.x0) + t)).exp();
        let f = (self.phase)(DVec3::X, -v, s) * g.sigma_s * attenuation * (t1 - t0);
        for (o, e) in out.iter_mut().zip(&self.light) {
            *o = f * e;
        }
        true
    }
}

/// The uncompressed phase table at (ωi, ωo): its leaf, piecewise constant.
fn phase_table(t: &super::model::Table<f64>, wi: DVec3, wo: DVec3) -> f64 {
    let m = &t.table.meshes;
    match (m[0].locate(wi), m[1].locate(wo)) {
        (Some(a), Some(b)) => t.table.leaves[a.index as usize * m[1].len() + b.index as usize],
        _ => 0.0,
    }
}

/// The compressed phase function at (ωi, ωo).
fn phase_eval(c: Arc<Compressed<f64>>) -> impl Fn(DVec3, DVec3, &mut Scratch) -> f64 + Sync {
    move |wi, wo, s| {
        let sc = s.spectral.get_or_insert_with(|| c.scratch());
        let mut out = [0.0];
        c.eval_with_scratch(&[wi, wo], &mut out, sc);
        out[0]
    }
}

/// Accumulates `samples` samples per pixel of a scene into XYZ sums.
fn accumulate(
    scene: &dyn Shade,
    pass: u32,
    acc: &mut [[f64; 3]],
    w: &[Vec<f64>; 3],
    spectral: bool,
) {
    use rayon::prelude::*;
    let m = GRID.len;
    acc.par_chunks_mut(SIDE).enumerate().for_each_init(
        || Scratch { spectral: None },
        |s, (row, line)| {
            let mut buf = vec![0.0; if spectral { m } else { 1 }];
            for (col, a) in line.iter_mut().enumerate() {
                // Seeded, reproducible jitter: one stream per (pass, pixel).
                let mut rng =
                    waverad::render::stream(u64::from(pass), (row * SIDE + col) as u64, 0);
                let (j0, j1, u0, u1): (f64, f64, f64, f64) =
                    (rng.random(), rng.random(), rng.random(), rng.random());
                let px = [
                    2.0 * (col as f64 + j0) / SIDE as f64 - 1.0,
                    1.0 - 2.0 * (row as f64 + j1) / SIDE as f64,
                ];
                if !scene.radiance(px, [u0, u1], &mut buf, s) {
                    a[0] = -1.0; // background marker
                    continue;
                }
                for k in 0..3 {
                    a[k] += buf.iter().zip(&w[k]).map(|(x, y)| x * y).sum::<f64>();
                }
            }
        },
    );
}

/// How a direct preview is exposed.
#[derive(Clone, Copy, PartialEq)]
enum Exposure {
    /// A fixed exposure (π · 0.8), clipped.
    Fixed,
    /// The reference's 99th-percentile luminance at 0.9, clipped.
    Clip99,
    /// The reference's median lit luminance at 0.1, then Reinhard's x / (1 + x) on the
    /// luminance (for the beam, whose forward and backward sides differ a hundredfold).
    Reinhard,
}

/// sRGB8 of the XYZ sums `xyz` over `n` samples at `exposure` (Reinhard-compressed on the
/// luminance when `reinhard`).
fn to_rgba(xyz: &[[f64; 3]], n: f64, exposure: f64, reinhard: bool) -> Vec<u8> {
    let mut out = Vec::with_capacity(xyz.len() * 4);
    for p in xyz {
        if p[0] < 0.0 {
            out.extend_from_slice(&[38, 38, 42, 255]);
            continue;
        }
        let mut e = p.map(|c| c / n * exposure);
        if reinhard {
            let k = 1.0 / (1.0 + e[1].max(0.0));
            e = e.map(|c| c * k);
        }
        let rgb = xyz_to_linear_srgb(e);
        for c in rgb {
            out.push((srgb_encode(c.clamp(0.0, 1.0)) * 255.0).round() as u8);
        }
        out.push(255);
    }
    out
}

/// Whether a kind has a preview.
#[must_use]
pub fn has_preview(kind: Kind) -> bool {
    matches!(kind, Kind::Brdf | Kind::Edf | Kind::Spectrum | Kind::Phase)
}

/// The illuminants a spectrum's swatches can be seen under.
pub const SWATCH_ILLUMINANTS: [&str; 4] = ["D65", "D50", "A", "F2"];

/// An sRGB8 patch `SIDE` × `SIDE` of one colour (linear sRGB, clipped).
fn patch(rgb: [f64; 3]) -> Vec<u8> {
    let px = [
        (srgb_encode(rgb[0].clamp(0.0, 1.0)) * 255.0).round() as u8,
        (srgb_encode(rgb[1].clamp(0.0, 1.0)) * 255.0).round() as u8,
        (srgb_encode(rgb[2].clamp(0.0, 1.0)) * 255.0).round() as u8,
        255,
    ];
    px.repeat(SIDE * SIDE)
}

/// The swatches of a spectrum, original and compressed: a reflectance under `illuminant`
/// (CIE 1931 2°, white Y = 1, unadapted XYZ → linear sRGB at 0.9 of the white), an emitter
/// as its own colour (Y normalised to the original's). ΔE2000 against the illuminant's white
/// (an emitter's own); exact in one pass.
fn swatches(
    kind: SpectrumKind,
    original: &Spectrum,
    compressed: &Spectrum,
    illuminant_name: &str,
) -> anyhow::Result<Frame> {
    let obs = ObserverKind::Cie1931TwoDegree;
    let (xo, xc, white, caption) = match kind {
        SpectrumKind::Reflectance => {
            let e = illuminant(illuminant_name).ok_or_else(|| {
                anyhow::anyhow!("no CIE illuminant '{illuminant_name}' is shipped")
            })?;
            (
                reflectance_to_xyz(original, e, obs),
                reflectance_to_xyz(compressed, e, obs),
                white_point(e, obs),
                format!("swatches of this reflectance under CIE {illuminant_name} (unadapted)"),
            )
        }
        SpectrumKind::Emitter => {
            let xo = emission_to_xyz(original, obs);
            (
                xo,
                emission_to_xyz(compressed, obs),
                xo,
                "swatches of this emitter's colour (Y of the original = 1)".into(),
            )
        }
    };
    let norm = |x: Xyz| {
        let k = if white.y > 0.0 { 1.0 / white.y } else { 1.0 };
        Xyz {
            x: x.x * k,
            y: x.y * k,
            z: x.z * k,
        }
    };
    let (xo, xc, w1) = (norm(xo), norm(xc), norm(white));
    let de = delta_e_2000(xyz_to_lab(xc, w1), xyz_to_lab(xo, w1));
    let show = |x: Xyz| {
        let rgb = xyz_to_linear_srgb([x.x, x.y, x.z]);
        patch([0.9 * rgb[0], 0.9 * rgb[1], 0.9 * rgb[2]])
    };
    Ok(Frame {
        size: [SIDE, SIDE],
        rgba: show(xc),
        reference: Some(show(xo)),
        delta_e: Some(vec![de as f32; SIDE * SIDE]),
        delta_e_stats: Some((de, de)),
        passes: 1,
        samples: 1,
        secs: 0.0,
        caption,
        ab: false,
    })
}

/// Renders progressive passes of the selected quantity's preview, sending each accumulated
/// frame, until `max_passes` or cancellation. Returns None when cancelled, or an error for
/// a quantity without a preview.
pub fn render(
    built: Arc<Built>,
    packed: Packed,
    against: Option<Packed>,
    max_passes: u32,
    illuminant_name: &str,
    ctx: &JobCtx,
    frames: &Sender<Frame>,
) -> Option<anyhow::Result<()>> {
    use waverad::render::MaterialModel;
    if let Some(a) = against {
        return render_ab(
            &built,
            &packed,
            &a,
            max_passes,
            illuminant_name,
            ctx,
            frames,
        );
    }
    match (&built.source, &packed) {
        // BRDFs with their table: the compressed material beside the table's, cosine
        // sampling for both (the noise is shared, so the ΔE map shows the compression).
        (Source::Spectral(_), Packed::Spectral(c)) if built.kind == Kind::Brdf => {
            return render_pair(
                Shown::Material(MaterialModel::compressed(c.clone(), GRID)),
                Shown::Material(MaterialModel::Function(Arc::new(TableBrdf(built.clone())))),
                "",
                max_passes,
                ctx,
                frames,
            );
        }
        // Luminaires with their table: lit by the compressed EDF and by all its coefficients
        // (the table exactly).
        (Source::Spectral(t), Packed::Spectral(c)) if built.kind == Kind::Edf => {
            return render_pair(
                Shown::Luminaire(c.clone()),
                Shown::Luminaire(t.lossless()),
                "",
                max_passes,
                ctx,
                frames,
            );
        }
        (Source::Spectrum { kind, spectrum }, Packed::Spectrum(cs)) => {
            let recon = Spectrum::new(spectrum.grid, cs.reconstruct());
            let r = swatches(*kind, spectrum, &recon, illuminant_name);
            return Some(r.map(|f| {
                ctx.set_progress(1.0);
                let _ = frames.send(f);
            }));
        }
        _ => {}
    }
    let light = d65_on_grid();
    let beam_caption = "single scattering of a pencil beam in a homogeneous medium (σs 0.2 /m, σa 0.05 /m), seen from the side: forward scattering at 30° on the left to backward at 150° on the right";
    // The two scenes: compressed and reference.
    let (compressed, reference, caption, exposure): (
        Boxed<'_>,
        Option<Boxed<'_>>,
        String,
        Exposure,
    ) = match (&built.source, &packed) {
        (Source::Asset(_), Packed::Spectral(c)) if built.kind == Kind::Brdf => (
            Box::new(BrdfSphere {
                brdf: brdf_eval(c.clone()),
                light: light.clone(),
            }),
            None,
            "a sphere under a D65 disc light (asset only: no reference)".into(),
            Exposure::Fixed,
        ),
        (Source::Asset(_), Packed::Spectral(c)) if built.kind == Kind::Edf => (
            Box::new(Floor {
                edf: edf_eval(c.clone()),
            }),
            None,
            "the floor of a room (asset only: no reference)".into(),
            Exposure::Clip99,
        ),
        // A phase function: beside its table when there is one (a loaded asset has none).
        (source, Packed::Mono(c)) if built.kind == Kind::Phase => {
            let reference: Option<Boxed<'_>> = match source {
                Source::Mono(t) => Some(Box::new(Beam {
                    phase: move |wi, wo, _: &mut Scratch| phase_table(t, wi, wo),
                    light: light.clone(),
                })),
                _ => None,
            };
            let caption = match reference {
                Some(_) => beam_caption.to_string(),
                None => format!("{beam_caption} (asset only: no reference)"),
            };
            (
                Box::new(Beam {
                    phase: phase_eval(c.clone()),
                    light: light.clone(),
                }),
                reference,
                caption,
                Exposure::Reinhard,
            )
        }
        (_, Packed::PhaseMu(c)) => {
            // The beam is grey: the phase function at the grid wavelength nearest 550 nm, one
            // value per cell (what `MuPhase::eval` returns for every μ in the cell), read
            // once here rather than synthesised at every sample.
            let g = c.grid;
            let j = g.nearest(550.0);
            let cells: Vec<f64> = c.reconstruct().iter().map(|v| v[j]).collect();
            let space = c.space.clone();
            (
                Box::new(Beam {
                    phase: move |wi: DVec3, wo: DVec3, _: &mut Scratch| {
                        cells[space.cell_of(wi.dot(wo).clamp(-1.0, 1.0))]
                    },
                    light: light.clone(),
                }),
                None,
                format!(
                    "{beam_caption}; the μ-only phase function at {:.0} nm (asset only: no reference)",
                    g.wavelength(j)
                ),
                Exposure::Reinhard,
            )
        }
        _ => {
            return Some(Err(anyhow::anyhow!(
                "no preview for a {} (the preview shows BRDFs, luminaires, phase functions and spectra)",
                built.kind.label()
            )));
        }
    };
    direct_preview(
        compressed.as_ref(),
        reference.as_deref(),
        &caption,
        exposure,
        max_passes,
        ctx,
        frames,
    )
}

/// A boxed scene function.
type Boxed<'a> = Box<dyn Shade + 'a>;

/// A progressive preview by the scene functions of this module (direct lighting, single
/// scattering): `compressed` beside `reference`, one jittered sample per pixel per pass with
/// the same streams, and the ΔE2000 map between them after every pass; the exposure is set
/// after the first pass as `exposure` says.
fn direct_preview(
    compressed: &dyn Shade,
    reference: Option<&dyn Shade>,
    caption: &str,
    exposure_mode: Exposure,
    max_passes: u32,
    ctx: &JobCtx,
    frames: &Sender<Frame>,
) -> Option<anyhow::Result<()>> {
    let t0 = Instant::now();
    let w = xyz_weights();
    let white = white_point(
        illuminant("D65").expect("shipped"),
        ObserverKind::Cie1931TwoDegree,
    );
    let white = Xyz {
        x: white.x / 100.0,
        y: white.y / 100.0,
        z: white.z / 100.0,
    };
    let n = SIDE * SIDE;
    let mut acc_c = vec![[0.0; 3]; n];
    let mut acc_r = vec![[0.0; 3]; n];
    let mut exposure = std::f64::consts::PI * 0.8;
    for pass in 0..max_passes {
        if ctx.cancelled() {
            return None;
        }
        accumulate(compressed, pass, &mut acc_c, &w, true);
        if let Some(r) = reference {
            accumulate(r, pass, &mut acc_r, &w, true);
        }
        if ctx.cancelled() {
            return None;
        }
        let k = f64::from(pass + 1);
        if pass == 0 && exposure_mode != Exposure::Fixed {
            // Exposure from the reference's (or the render's) luminance.
            let src = if reference.is_some() { &acc_r } else { &acc_c };
            let mut ys: Vec<f64> = src.iter().filter(|p| p[0] >= 0.0).map(|p| p[1]).collect();
            ys.sort_by(f64::total_cmp);
            let y99 = ys.get(ys.len() * 99 / 100).copied().unwrap_or(1.0);
            exposure = if exposure_mode == Exposure::Reinhard {
                let lit: Vec<f64> = ys.iter().copied().filter(|y| *y > 0.0).collect();
                lit.get(lit.len() / 2).map_or(1.0, |m| 0.1 / m)
            } else if y99 > 0.0 {
                0.9 / y99
            } else {
                1.0
            };
        }
        let reinhard = exposure_mode == Exposure::Reinhard;
        let rgba = to_rgba(&acc_c, k, exposure, reinhard);
        let (reference_rgba, delta_e, stats) = if reference.is_some() {
            let de: Vec<f32> = acc_c
                .iter()
                .zip(&acc_r)
                .map(|(a, b)| {
                    if a[0] < 0.0 || b[0] < 0.0 {
                        return 0.0;
                    }
                    // In the displayed values: after the exposure (and the Reinhard
                    // curve, which keeps them at or below the white).
                    let lab = |p: &[f64; 3]| {
                        let mut s = exposure / k;
                        if reinhard {
                            s /= 1.0 + (p[1] * s).max(0.0);
                        }
                        xyz_to_lab(
                            Xyz {
                                x: p[0] * s,
                                y: p[1] * s,
                                z: p[2] * s,
                            },
                            white,
                        )
                    };
                    delta_e_2000(lab(a), lab(b)) as f32
                })
                .collect();
            let mean = de.iter().map(|v| f64::from(*v)).sum::<f64>() / de.len() as f64;
            let max = de.iter().fold(0.0f64, |m, v| m.max(f64::from(*v)));
            (
                Some(to_rgba(&acc_r, k, exposure, reinhard)),
                Some(de),
                Some((mean, max)),
            )
        } else {
            (None, None, None)
        };
        ctx.set_progress((pass + 1) as f32 / max_passes as f32);
        let f = Frame {
            size: [SIDE, SIDE],
            rgba,
            reference: reference_rgba,
            delta_e,
            delta_e_stats: stats,
            passes: pass + 1,
            samples: pass + 1,
            secs: t0.elapsed().as_secs_f64(),
            caption: caption.into(),
            ab: caption.ends_with(AB_TAG),
        };
        if frames.send(f).is_err() {
            return None;
        }
    }
    Some(Ok(()))
}

/// The uncompressed table of a BRDF as a renderer material (piecewise constant over its
/// leaves).
struct TableBrdf(Arc<Built>);

impl std::fmt::Debug for TableBrdf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "TableBrdf({})", self.0.name)
    }
}

impl waverad::render::material::SpectralBrdf for TableBrdf {
    fn grid(&self) -> waverad::spectrum::WavelengthGrid {
        GRID
    }

    fn eval(&self, wo: DVec3, wi: DVec3, out: &mut [f64]) {
        let Source::Spectral(t) = &self.0.source else {
            out.fill(0.0);
            return;
        };
        let table = &t.table;
        let n_out = table.meshes[1].len();
        // The renderer looks compressed BRDFs up as [ωo, ωi] (reciprocity): the same here.
        match (table.meshes[0].locate(wo), table.meshes[1].locate(wi)) {
            (Some(a), Some(b)) => {
                out.copy_from_slice(&t.leaf(a.index as usize * n_out + b.index as usize));
            }
            _ => out.fill(0.0),
        }
    }
}

/// The end of an A/B preview's caption.
const AB_TAG: &str = " — B (current) against A (pinned)";

/// The A/B preview: the current compression `b` rendered beside the pinned one `a` (the
/// same scenes as the plain preview, both compressed), the ΔE2000 map between them.
fn render_ab(
    built: &Built,
    b: &Packed,
    a: &Packed,
    max_passes: u32,
    illuminant_name: &str,
    ctx: &JobCtx,
    frames: &Sender<Frame>,
) -> Option<anyhow::Result<()>> {
    use waverad::render::MaterialModel;
    let tag = AB_TAG;
    match (built.kind, b, a) {
        (Kind::Brdf, Packed::Spectral(cb), Packed::Spectral(ca)) => render_pair(
            Shown::Material(MaterialModel::compressed(cb.clone(), GRID)),
            Shown::Material(MaterialModel::compressed(ca.clone(), GRID)),
            tag,
            max_passes,
            ctx,
            frames,
        ),
        (Kind::Edf, Packed::Spectral(cb), Packed::Spectral(ca)) => render_pair(
            Shown::Luminaire(cb.clone()),
            Shown::Luminaire(ca.clone()),
            tag,
            max_passes,
            ctx,
            frames,
        ),
        (Kind::Phase, Packed::Mono(cb), Packed::Mono(ca)) => {
            let light = d65_on_grid();
            let (sb, sa) = (
                Beam {
                    phase: phase_eval(cb.clone()),
                    light: light.clone(),
                },
                Beam {
                    phase: phase_eval(ca.clone()),
                    light,
                },
            );
            direct_preview(
                &sb,
                Some(&sa),
                &format!("single scattering of a pencil beam in a homogeneous medium{tag}"),
                Exposure::Reinhard,
                max_passes,
                ctx,
                frames,
            )
        }
        (Kind::Spectrum, Packed::Spectrum(sb), Packed::Spectrum(sa)) => {
            let kind = match &built.source {
                Source::Spectrum { kind, .. } => *kind,
                _ => SpectrumKind::Reflectance,
            };
            let (rb, ra) = (
                Spectrum::new(sb.grid, sb.reconstruct()),
                Spectrum::new(sa.grid, sa.reconstruct()),
            );
            Some(swatches(kind, &ra, &rb, illuminant_name).map(|mut f| {
                f.caption.push_str(tag);
                f.ab = true;
                ctx.set_progress(1.0);
                let _ = frames.send(f);
            }))
        }
        _ => Some(Err(anyhow::anyhow!(
            "no A/B preview for a {}",
            built.kind.label()
        ))),
    }
}

/// One form of the quantity in a path-traced preview scene.
enum Shown {
    /// A BRDF as the material of `render::preview::material_sphere`.
    Material(waverad::render::MaterialModel),
    /// A luminaire's EDF in `render::preview::luminaire_room`.
    Luminaire(Arc<Compressed<Vec<f64>>>),
}

/// Path-traces `first` beside `second` in the scene their kind is shown in
/// ([`path_preview`]); `suffix` ends the caption.
fn render_pair(
    first: Shown,
    second: Shown,
    suffix: &str,
    max_passes: u32,
    ctx: &JobCtx,
    frames: &Sender<Frame>,
) -> Option<anyhow::Result<()>> {
    use waverad::render::preview::{luminaire_room, material_sphere};
    use waverad::render::{BsdfSampling, RenderOptions};
    let side = SIDE as u32;
    let (options, what) = match &first {
        // Cosine sampling for both materials: the noise is shared.
        Shown::Material(_) => (
            RenderOptions {
                bsdf_sampling: BsdfSampling::Cosine,
                ..RenderOptions::default()
            },
            "a sphere on a floor under a D65 area light",
        ),
        Shown::Luminaire(_) => (
            RenderOptions::default(),
            "the luminaire lighting a 4 × 4 × 3 m room",
        ),
    };
    let scene = |s: Shown| match s {
        Shown::Material(m) => material_sphere(m, GRID, side, side),
        Shown::Luminaire(c) => luminaire_room(c, GRID, GRID, side, side),
    };
    match scene(first).and_then(|a| scene(second).map(|b| (a, b))) {
        Ok((a, b)) => path_preview(
            a,
            b,
            options,
            &format!("path traced (waverad::render): {what}{suffix}"),
            max_passes,
            ctx,
            frames,
        ),
        Err(e) => Some(Err(e.into())),
    }
}

/// A progressive path-traced preview (`waverad::render`): scene `a` with the compressed
/// quantity and `b` with the uncompressed one, one sample per pixel per pass with the same
/// seed, exposure from the reference's 99th-percentile luminance, and the ΔE2000 map between
/// them after every pass.
fn path_preview(
    a: waverad::render::RenderScene,
    b: waverad::render::RenderScene,
    options: waverad::render::RenderOptions,
    caption: &str,
    max_passes: u32,
    ctx: &JobCtx,
    frames: &Sender<Frame>,
) -> Option<anyhow::Result<()>> {
    use waverad::render::{Renderer, ToneMap, ToneOperator, image_delta_e};
    let t0 = Instant::now();
    let mut ra = Renderer::new(Arc::new(a), options.clone());
    let mut rb = Renderer::new(Arc::new(b), options);
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let mut tone = ToneMap {
        exposure_ev: 0.0,
        operator: ToneOperator::Clamp,
    };
    for pass in 0..max_passes {
        if ctx.cancelled() {
            return None;
        }
        ra.pass(1, &cancel);
        if ctx.cancelled() {
            return None;
        }
        rb.pass(1, &cancel);
        let (xa, xb) = (ra.film().mean_xyz(), rb.film().mean_xyz());
        if pass == 0 {
            let mut ys: Vec<f64> = xb.iter().map(|p| p[1]).collect();
            ys.sort_by(f64::total_cmp);
            let y99 = ys.get(ys.len() * 99 / 100).copied().unwrap_or(1.0);
            tone.exposure_ev = if y99 > 0.0 { (0.9 / y99).log2() } else { 0.0 };
        }
        let k = tone.exposure_ev.exp2();
        let scale = |x: &[[f64; 3]]| x.iter().map(|p| p.map(|v| v * k)).collect::<Vec<_>>();
        let d = image_delta_e(&scale(&xa), &scale(&xb));
        ctx.set_progress((pass + 1) as f32 / max_passes as f32);
        let f = Frame {
            size: [SIDE, SIDE],
            rgba: waverad::render::film::srgb8(&xa, &tone),
            reference: Some(waverad::render::film::srgb8(&xb, &tone)),
            delta_e: Some(d.per_pixel_2000.iter().map(|v| *v as f32).collect()),
            delta_e_stats: Some((d.mean_2000, d.max_2000)),
            passes: pass + 1,
            samples: pass + 1,
            secs: t0.elapsed().as_secs_f64(),
            caption: caption.into(),
            ab: caption.ends_with(AB_TAG),
        };
        if frames.send(f).is_err() {
            return None;
        }
    }
    Some(Ok(()))
}

fn brdf_eval(
    c: Arc<Compressed<Vec<f64>>>,
) -> impl Fn(DVec3, DVec3, &mut [f64], &mut Scratch) + Sync {
    move |wi, wo, out, s| {
        let sc = s.spectral.get_or_insert_with(|| c.scratch());
        c.eval_with_scratch(&[wi, wo], out, sc);
    }
}

fn edf_eval(c: Arc<Compressed<Vec<f64>>>) -> impl Fn(DVec3, &mut [f64], &mut Scratch) + Sync {
    move |d, out, s| {
        let sc = s.spectral.get_or_insert_with(|| c.scratch());
        c.eval_with_scratch(&[d], out, sc);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gui::model::{Params, ViewDirs, compute, load};

    #[test]
    fn lossless_preview_matches_its_reference_and_lossy_does_not() {
        let mut p = Params::default_for(Kind::Brdf);
        p.level = 2;
        p.basis = "haar".into();
        let b = Arc::new(load("brdf:plastic:color=cc:red:ks=0.3:n=40", &p).unwrap());
        let run = |params: &Params| {
            let o = compute(&b, params, ViewDirs::default(), None).unwrap();
            let (tx, rx) = std::sync::mpsc::channel();
            let mut slot = super::super::jobs::Slot::<()>::new("t", None);
            let (b2, pk) = (b.clone(), o.packed.clone());
            slot.request(move |ctx| render(b2, pk, None, 2, "D65", ctx, &tx));
            slot.wait().unwrap().unwrap();
            rx.try_iter().last().unwrap()
        };
        let mut lossless = p.clone();
        lossless.target = super::super::model::TargetMode::Thresholds;
        lossless.eps = vec![0.0; 3];
        let f = run(&lossless);
        assert_eq!(f.passes, 2);
        // The compressed form evaluates from f32 values: lossless to f32 rounding.
        assert!(f.delta_e_stats.unwrap().1 < 1e-3, "{:?}", f.delta_e_stats);
        let reference = f.reference.clone().unwrap();
        assert!(
            f.rgba
                .iter()
                .zip(&reference)
                .all(|(a, b)| a.abs_diff(*b) <= 1)
        );
        // The sphere is lit: some pixels are bright, the background is the marker colour.
        assert!(f.rgba.chunks(4).any(|p| p[0] > 100));
        let mut lossy = p.clone();
        lossy.ratio = 400.0;
        let g = run(&lossy);
        assert!(g.delta_e_stats.unwrap().0 > 0.01, "{:?}", g.delta_e_stats);
    }

    #[test]
    fn the_beam_integrates_single_scattering_in_closed_form() {
        // Through the middle pixel the camera ray crosses the beam at x = 0 along +y, where
        // the scattering angle is 90° throughout: L = σs p(0) e^{-σt·3}
        // (e^{-σt(d - r)} - e^{-σt(d + r)}) / σt for an isotropic phase.
        let g = &BEAM;
        let iso = 1.0 / (4.0 * std::f64::consts::PI);
        let beam = Beam {
            phase: move |_: DVec3, _: DVec3, _: &mut Scratch| iso,
            light: vec![1.0],
        };
        let mut s = Scratch { spectral: None };
        let n = 20_000;
        let mut out = [0.0];
        let mut sum = 0.0;
        for i in 0..n {
            let u = (f64::from(i) + 0.5) / f64::from(n);
            assert!(beam.radiance([0.0, 0.0], [u, 0.5], &mut out, &mut s));
            sum += out[0];
        }
        let st = g.sigma_s + g.sigma_a;
        let want = g.sigma_s
            * iso
            * (-st * (-g.x0)).exp()
            * ((-st * (g.distance - g.radius)).exp() - (-st * (g.distance + g.radius)).exp())
            / st;
        let got = sum / f64::from(n);
        assert!((got - want).abs() < 1e-6 * want, "{got} vs {want}");
        // Off the beam, nothing.
        beam.radiance([0.0, 0.9], [0.5, 0.5], &mut out, &mut s);
        assert_eq!(out[0], 0.0);
    }

    #[test]
    fn a_lossless_phase_function_previews_as_its_table() {
        let mut p = Params::default_for(Kind::Phase);
        p.level = 2;
        p.target = super::super::model::TargetMode::Thresholds;
        p.eps = vec![0.0; 2];
        let b = Arc::new(load("phase:hg:g=0.7", &p).unwrap());
        let o = compute(&b, &p, ViewDirs::default(), None).unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let mut slot = super::super::jobs::Slot::<()>::new("t", None);
        let (b2, pk) = (b.clone(), o.packed.clone());
        slot.request(move |ctx| render(b2, pk, None, 2, "D65", ctx, &tx));
        slot.wait().unwrap().unwrap();
        let f = rx.try_iter().last().unwrap();
        assert!(f.caption.contains("pencil beam"));
        assert!(f.delta_e_stats.unwrap().1 < 1e-3, "{:?}", f.delta_e_stats);
        assert!(f.rgba.chunks(4).any(|p| p[0] > 100));
    }

    #[test]
    fn the_d65_light_and_cmf_weights_are_normalised() {
        let w = xyz_weights();
        assert!((w[1].iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let l = d65_on_grid();
        let y: f64 = l.iter().zip(&w[1]).map(|(a, b)| a * b).sum();
        assert!((y - 1.0).abs() < 1e-12);
        // D65 under these weights has the D65 chromaticity (0.3127, 0.3290) to 1e-3
        // (the 5 nm, 380–775 nm grid truncates the tables).
        let x: f64 = l.iter().zip(&w[0]).map(|(a, b)| a * b).sum();
        let z: f64 = l.iter().zip(&w[2]).map(|(a, b)| a * b).sum();
        let s = x + y + z;
        assert!(
            (x / s - 0.3127).abs() < 2e-3 && (y / s - 0.3290).abs() < 2e-3,
            "{} {}",
            x / s,
            y / s
        );
    }
}
