//! The photon passes on a [`RenderScene`]: photon tracing from the lights, the photon render
//! from the camera, and the compression-ratio report.
//!
//! **Emission.** A light is picked by power ([`RenderScene::pick_light`]). Area lights emit
//! from a point uniform by area, in a cosine-distributed direction on the side of their normal:
//! Φ(λ) = L_e(λ) · A · π / (p_light · N). Luminaires (point lights with a compressed EDF) emit
//! in a direction importance-sampled from their EDF sampling tree ([`crate::sampling::edf_tree`],
//! built by the scene): Φ(λ) = I(ω, λ) / (pdf(ω) · p_light · N).
//!
//! **Tracing.** Photons carry the whole render grid. Specular (dielectric) events keep the
//! photon's power (the Fresnel choice is sampled exactly; the 1/η² radiance factor does not
//! apply to power), a dispersive interface keeps one uniformly chosen wavelength (times the
//! grid length). At non-specular hits the photon is **stored when the surface is a Lambertian
//! with non-zero reflectance** (the only surfaces where the render gathers, see below) and,
//! with [`DirectLighting::NextEvent`], only once it has scattered at least once (the direct
//! part comes from next-event estimation). It continues by BSDF sampling, Φ ← Φ·f·cos/pdf,
//! with Russian roulette from the first bounce on the material's directional albedo
//! (survival min(0.95, max_λ A(λ))). A photon travels at most `max_depth − 1` segments. Every
//! photon has its own random stream, so the batch is the same on any number of cores. In a
//! medium a photon flies as a path does ([`crate::render::medium::MediumModel::fly`]); at a
//! scattering event it is stored in the volume batch (under the same rule: once it has
//! scattered, unless the map holds the direct light), survives with probability
//! min(0.95, max_λ σ_s/σ_t) and goes on by phase sampling. Index-matched interfaces are
//! crossed as no bounce, and refraction into or out of a shape changes the medium, as in the
//! path tracer (DESIGN §5, "photons in media").
//!
//! **Render.** Camera rays (the full grid per path) follow specular events; at a Lambertian
//! hit the radiance is next-event estimation of the direct light (the path tracer's estimator
//! through [`RenderScene::sample_light`], without MIS, which an area light does not need when
//! BSDF-sampled emission is not counted) plus ρ(λ)/π · E(λ) from the photon map; the path ends
//! there. At a glossy (non-Lambertian, non-specular) hit, whose BRDF is not separable in
//! direction and wavelength (so the photons' coefficients could not be summed before
//! synthesis), the path takes next-event estimation and continues by BSDF sampling, as the
//! path tracer does. Emission is counted only when seen from the camera or through specular
//! events. A camera path in a medium ends at its first scattering event with the volume
//! estimate ([`PhotonMap::gather_volume_with_scratch`]) and, with next-event direct lighting,
//! a light sample and a phase sample (MIS); shadow rays take the media's transmittance. So
//! every light path is counted once: this converges to the path tracer's image as
//! photons grow and k/N shrinks (the estimate's blur is the only bias). With
//! [`DirectLighting::PhotonMap`] the Lambertian hits take their direct light from the map
//! too (first-hit photons are then stored): more blur, but the whole Lambertian radiance goes
//! through the compressed spectra, which is the harder test of the compression.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::DVec3;
use rand::RngExt;

use crate::render::geometry::offset_ray;
use crate::render::medium::{Flight, MediumPhase};
use crate::render::path::{PathScratch, medium_next_event, next_event, power_heuristic, stream};
use crate::render::scene::Segment;
use rayon::prelude::*;

use super::{
    DEFAULT_K, GatherQuery, GatherScratch, GatherTiming, MemoryUse, PhotonBatch, PhotonError,
    PhotonMap, SpectralCompression, VolumePhase,
};
use crate::render::film::image_delta_e;
use crate::render::geometry::{Primitive, Ray};
use crate::render::material::{BsdfSampling, Frame, MaterialModel};
use crate::render::scene::{LightModel, RenderScene};
use crate::render::spectral::{SpectralMode, SpectralSampler};
use crate::sampling::sample_cosine_hemisphere;

/// Where the direct light of a Lambertian gather point comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DirectLighting {
    /// Next-event estimation; the map holds only photons that scattered at least once.
    NextEvent,
    /// The photon map (first-hit photons stored too).
    PhotonMap,
}

/// Options of a photon render.
#[derive(Clone, Debug, PartialEq)]
pub struct PhotonOptions {
    /// Photons emitted (the stored count depends on the scene).
    pub photons: usize,
    /// Photons per radiance estimate.
    pub k: usize,
    /// Camera samples per pixel.
    pub spp: u32,
    /// Seed of both the photon and the camera passes.
    pub seed: u64,
    /// Where Lambertian hits get their direct light.
    pub direct: DirectLighting,
    /// How photon spectra are stored (the report overrides `ratio_percent`).
    pub compression: SpectralCompression,
    /// How glossy BRDFs are sampled.
    pub bsdf_sampling: BsdfSampling,
    /// Maximum path depth (None: the scene's).
    pub max_depth: Option<u32>,
}

impl Default for PhotonOptions {
    fn default() -> PhotonOptions {
        PhotonOptions {
            photons: 100_000,
            k: DEFAULT_K,
            spp: 4,
            seed: 0,
            direct: DirectLighting::NextEvent,
            compression: SpectralCompression::default(),
            bsdf_sampling: BsdfSampling::Wavelet,
            max_depth: None,
        }
    }
}

/// Values of a spectrum on `from` read on the render grid `to` (linear interpolation,
/// clamped at the ends).
fn regrid(
    values: &[f64],
    from: crate::spectrum::WavelengthGrid,
    to: crate::spectrum::WavelengthGrid,
    out: &mut [f64],
) {
    if from == to {
        out.copy_from_slice(values);
        return;
    }
    let n = from.len;
    for (i, o) in out.iter_mut().enumerate() {
        let x = ((to.wavelength(i) - from.start_nm) / from.step_nm).clamp(0.0, (n - 1) as f64);
        let j = (x.floor() as usize).min(n.saturating_sub(2));
        let t = x - j as f64;
        *o = if n == 1 {
            values[0]
        } else {
            values[j] * (1.0 - t) + values[j + 1] * t
        };
    }
}

/// A photon leaving a light: origin, unit direction and the normal of the emitting surface
/// (for the ray offset); its power is left in the path scratch.
struct Emission {
    origin: DVec3,
    dir: DVec3,
    normal: Option<DVec3>,
}

/// Scratch of one photon or camera path: the path tracer's, and the gather's.
struct PhotonScratch {
    p: PathScratch,
    e: Vec<f64>,
    gather: GatherScratch,
}

impl PhotonScratch {
    fn new(scene: &RenderScene, sampler: &SpectralSampler) -> PhotonScratch {
        let m = scene.grid.len;
        let mut w = sampler.empty();
        sampler.sample(0.0, &mut w);
        PhotonScratch {
            p: PathScratch::new(scene, w, m, 0),
            e: vec![0.0; m],
            gather: GatherScratch::new(),
        }
    }
}

/// Samples an emitted photon; its power goes into `s.p.beta`. None when the light emits
/// nothing in the sampled direction.
fn sample_emission(
    scene: &RenderScene,
    rng: &mut rand_pcg::Pcg64Mcg,
    photons: usize,
    s: &mut PhotonScratch,
) -> Option<Emission> {
    let (li, pl) = scene.pick_light(rng.random())?;
    let m = scene.grid.len;
    let norm = 1.0 / (pl * photons as f64);
    match &scene.lights[li] {
        LightModel::Area {
            prims,
            cdf,
            area,
            radiance,
            ..
        } => {
            let target = rng.random::<f64>() * area;
            let k = cdf.partition_point(|c| *c < target).min(prims.len() - 1);
            let (p, n) = match scene.bvh.primitives()[prims[k]] {
                Primitive::Triangle { v, .. } => {
                    let su = rng.random::<f64>().sqrt();
                    let (b0, b1) = (1.0 - su, rng.random::<f64>() * su);
                    let p = v[0] * b0 + v[1] * b1 + v[2] * (1.0 - b0 - b1);
                    (p, (v[1] - v[0]).cross(v[2] - v[0]).normalize())
                }
                Primitive::Sphere { center, radius, .. } => {
                    let d = crate::sampling::sample_uniform(
                        crate::wavelet::octa::Domain::Sphere,
                        [rng.random(), rng.random()],
                    );
                    (center + d * radius, d)
                }
            };
            let local = sample_cosine_hemisphere([rng.random(), rng.random()]);
            if local.z <= 0.0 {
                return None;
            }
            let dir = Frame::new(n).to_world(local).normalize();
            // L·cos / (pdf_A · pdf_ω) = L · A · π.
            let k = area * std::f64::consts::PI * norm;
            for (b, r) in s.p.beta[..m].iter_mut().zip(radiance) {
                *b = r.max(0.0) * k;
            }
            Some(Emission {
                origin: p,
                dir,
                normal: Some(n),
            })
        }
        LightModel::Luminaire {
            position,
            to_world,
            edf,
            grid,
            tree,
            scale,
        } => {
            let ds = tree.sample([rng.random(), rng.random(), rng.random()])?;
            s.p.full.resize(grid.len, 0.0);
            let sc = s.p.edf[li].get_or_insert_with(|| edf.scratch());
            edf.eval_with_scratch(&[ds.dir], &mut s.p.full, sc);
            regrid(&s.p.full, *grid, scene.grid, &mut s.p.le[..m]);
            let k = scale / ds.pdf * norm;
            for (b, i) in s.p.beta[..m].iter_mut().zip(&s.p.le[..m]) {
                *b = i.max(0.0) * k;
            }
            Some(Emission {
                origin: *position,
                dir: (*to_world * ds.dir).normalize(),
                normal: None,
            })
        }
    }
}

/// The reflectance of a Lambertian with some non-zero value (where photons are stored and
/// gathered).
fn gather_reflectance(mat: &MaterialModel) -> Option<&[f64]> {
    match mat {
        MaterialModel::Lambertian { reflectance } if reflectance.iter().any(|r| *r > 0.0) => {
            Some(reflectance)
        }
        _ => None,
    }
}

/// Stores a photon (`single`: the grid wavelength a dispersive event left, in slot 0).
fn store(
    out: &mut PhotonBatch,
    p: DVec3,
    wi: DVec3,
    single: Option<usize>,
    m: usize,
    s: &mut PhotonScratch,
) -> Result<(), PhotonError> {
    match single {
        None => out.push(p, wi, &s.p.beta[..m]),
        Some(k) => {
            s.p.f[..m].fill(0.0);
            s.p.f[k] = s.p.beta[0];
            out.push(p, wi, &s.p.f[..m])
        }
    }
}

/// Traces one photon from index `index`, storing its hits into `out`.
fn trace_one(
    scene: &RenderScene,
    options: &PhotonOptions,
    index: u64,
    s: &mut PhotonScratch,
    out: &mut Photons,
) -> Result<(), PhotonError> {
    let m = scene.grid.len;
    let mut rng = stream(options.seed, 1, index);
    let Some(em) = sample_emission(scene, &mut rng, options.photons, s) else {
        return Ok(());
    };
    let mut ray = match em.normal {
        Some(n) => offset_ray(em.origin, n, em.dir),
        None => Ray {
            o: em.origin,
            d: em.dir,
        },
    };
    let max_depth = options.max_depth.unwrap_or(scene.max_depth);
    // A dispersive event leaves one grid wavelength, moved to slot 0: remember which.
    let mut single: Option<usize> = None;
    let mut scattered = false;
    // Lights are in the medium around everything.
    let mut medium = scene.ambient_medium;
    let mut crossings = 0;
    let mut segment = 1;
    while segment < max_depth {
        let hit = scene.intersect(&ray, f64::INFINITY);
        if let Some(mi) = medium {
            let med = &scene.media[mi];
            let t_hit = hit.map_or(f64::INFINITY, |h| h.t);
            let u = [rng.random(), rng.random()];
            if let Flight::Scatter(t) = med.fly(&s.p.w, t_hit, u, &mut s.p.beta[..m]) {
                // A scattering event: `fly` weighted the power by σ_s·T over the flight's
                // density, which is what the volume estimate divides by the volume.
                let p = ray.at(t);
                if scattered || options.direct == DirectLighting::PhotonMap {
                    store(&mut out.volume, p, -ray.d, single, m, s)?;
                }
                scattered = true;
                // Russian roulette on the largest single-scattering albedo.
                let q = (0..m)
                    .map(|j| {
                        let st = med.sigma_t(&s.p.w, j);
                        if st > 0.0 {
                            med.sigma_s_at(&s.p.w, j) / st
                        } else {
                            0.0
                        }
                    })
                    .fold(0.0, f64::max)
                    .min(0.95);
                if rng.random::<f64>() >= q {
                    break;
                }
                for b in &mut s.p.beta[..m] {
                    *b /= q;
                }
                let u = [rng.random(), rng.random(), rng.random()];
                let Some(ps) = med.scatter(&s.p.w, u, &mut s.p.beta[..m]) else {
                    break;
                };
                ray = Ray {
                    o: p,
                    d: ps.direction(ray.d).normalize(),
                };
                segment += 1;
                continue;
            }
        }
        let Some(hit) = hit else {
            break;
        };
        if let Some((r, m)) = scene.cross_index_matched(&hit, ray.d, &mut crossings) {
            (ray, medium) = (r, m);
            continue;
        }
        let mat = &scene.materials[scene.shape_material[hit.shape]];
        let wo_world = -ray.d;
        let n = if mat.transmits() || hit.n.dot(wo_world) >= 0.0 {
            hit.n
        } else {
            -hit.n
        };
        let frame = Frame::new(n);
        let wo = frame.to_local(wo_world);
        segment += 1;
        if mat.is_specular() {
            if mat.dispersive() && single.is_none() {
                let k = rng.random_range(0..m);
                s.p.w.lambda.swap(0, k);
                s.p.w.index.swap(0, k);
                s.p.w.frac.swap(0, k);
                s.p.beta.swap(0, k);
                s.p.beta[0] *= m as f64;
                s.p.beta[1..m].fill(0.0);
                s.p.w.single = true;
                single = Some(k);
            }
            let Some(bs) = mat.sample(
                wo,
                [rng.random(), rng.random(), rng.random()],
                options.bsdf_sampling,
                &s.p.w,
                &mut s.p.weight,
            ) else {
                break;
            };
            let d = frame.to_world(bs.wi);
            if bs.wi.z * wo.z < 0.0 {
                medium = scene.medium_beyond(&hit, d);
            }
            ray = offset_ray(hit.p, hit.n, d);
            scattered = true;
            continue;
        }
        // Store.
        if gather_reflectance(mat).is_some()
            && (scattered || options.direct == DirectLighting::PhotonMap)
        {
            store(&mut out.surface, hit.p, wo_world, single, m, s)?;
        }
        scattered = true;
        // Russian roulette on the directional albedo.
        mat.albedo(wo, &s.p.w, &mut s.p.albedo);
        let q = s.p.albedo[..m]
            .iter()
            .copied()
            .fold(0.0, f64::max)
            .min(0.95);
        if rng.random::<f64>() >= q {
            break;
        }
        // Reciprocal BSDFs: f(ωo → ωi) for light arriving along ωo and leaving along ωi.
        let Some(bs) = mat.scatter(
            wo,
            [rng.random(), rng.random(), rng.random()],
            options.bsdf_sampling,
            &s.p.w,
            q,
            &mut s.p.beta,
            &mut s.p.f,
            &mut s.p.weight,
            &mut s.p.mat,
        ) else {
            break;
        };
        ray = offset_ray(hit.p, hit.n, frame.to_world(bs.wi));
    }
    if let Some(k) = single {
        // Restore the grid order of the shared wavelength set.
        s.p.w.lambda.swap(0, k);
        s.p.w.index.swap(0, k);
        s.p.w.frac.swap(0, k);
        s.p.w.single = false;
    }
    Ok(())
}

/// The photons of one tracing pass: those stored on Lambertian surfaces, and those stored at
/// scattering events in media.
#[derive(Clone, Debug)]
pub struct Photons {
    /// Surface photons.
    pub surface: PhotonBatch,
    /// Volume photons (empty in a scene without media).
    pub volume: PhotonBatch,
}

impl Photons {
    fn on_grid(grid: crate::spectrum::WavelengthGrid) -> Photons {
        Photons {
            surface: PhotonBatch::on_grid(grid),
            volume: PhotonBatch::on_grid(grid),
        }
    }

    fn append(&mut self, other: &Photons) -> Result<(), PhotonError> {
        self.surface.append(&other.surface)?;
        self.volume.append(&other.volume)
    }
}

/// The surface map and, when any photon was stored in a medium, the volume map, built with
/// the same spectral compression.
#[derive(Clone, Debug)]
pub struct PhotonMaps {
    /// The map the Lambertian surfaces gather from.
    pub surface: PhotonMap,
    /// The map medium points gather from.
    pub volume: Option<PhotonMap>,
}

impl PhotonMaps {
    /// Builds both maps.
    ///
    /// # Errors
    /// See [`PhotonMap::build`].
    pub fn build(
        photons: &Photons,
        compression: &SpectralCompression,
    ) -> Result<PhotonMaps, PhotonError> {
        Ok(PhotonMaps {
            surface: PhotonMap::build(&photons.surface, compression)?,
            volume: if photons.volume.is_empty() {
                None
            } else {
                Some(PhotonMap::build(&photons.volume, compression)?)
            },
        })
    }

    /// Photons stored in both maps.
    #[must_use]
    pub fn len(&self) -> usize {
        self.surface.len() + self.volume.as_ref().map_or(0, PhotonMap::len)
    }

    /// True when neither map holds a photon.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The memory of both maps, part by part.
    #[must_use]
    pub fn memory(&self) -> MemoryUse {
        let mut m = self.surface.memory();
        if let Some(v) = &self.volume {
            let u = v.memory();
            m.tree_bytes += u.tree_bytes;
            m.record_bytes += u.record_bytes;
            m.spectra_bytes += u.spectra_bytes;
        }
        m
    }
}

/// Photons traced per parallel task.
const PHOTON_CHUNK: usize = 4096;

/// Traces `options.photons` photons from the scene's lights on all cores and returns the
/// stored photons in emission order (deterministic for a seed, whatever the thread count).
///
/// # Errors
/// [`PhotonError::NonFinite`] if a light or material produced a non-finite power.
pub fn trace_photons(scene: &RenderScene, options: &PhotonOptions) -> Result<Photons, PhotonError> {
    let sampler = SpectralSampler::new(scene.grid, SpectralMode::Full);
    let chunks: Vec<Result<Photons, PhotonError>> = (0..options.photons.div_ceil(PHOTON_CHUNK))
        .into_par_iter()
        .map_init(
            || PhotonScratch::new(scene, &sampler),
            |s, c| {
                let mut out = Photons::on_grid(scene.grid);
                let end = ((c + 1) * PHOTON_CHUNK).min(options.photons);
                for i in c * PHOTON_CHUNK..end {
                    trace_one(scene, options, i as u64, s, &mut out)?;
                }
                Ok(out)
            },
        )
        .collect();
    let mut photons = Photons::on_grid(scene.grid);
    for c in chunks {
        photons.append(&c?)?;
    }
    Ok(photons)
}

/// A photon render.
#[derive(Clone, Debug)]
pub struct PhotonImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Mean CIE XYZ per pixel (Y = 1 for a flat unit radiance), row-major from the top.
    pub xyz: Vec<[f64; 3]>,
    /// Time in gathers, summed over threads.
    pub gather: GatherTiming,
    /// Wall-clock seconds of the camera pass.
    pub seconds: f64,
    /// Whether the pass was cancelled (the image is then incomplete).
    pub cancelled: bool,
}

/// The in-scattered part of a camera path's radiance at `p` in medium `mi` from the volume
/// map, the path travelling along `view`: `β · S / σ_s` per wavelength (S the map's estimate
/// of σ_s ∫ p L dω; β, weighted by the flight, already holds σ_s).
fn volume_gather(
    scene: &RenderScene,
    map: &PhotonMap,
    mi: usize,
    p: DVec3,
    view: DVec3,
    k: usize,
    s: &mut PhotonScratch,
) {
    let m = scene.grid.len;
    let med = &scene.media[mi];
    let w = &s.p.w;
    let found = match &med.phase {
        MediumPhase::Grey(ph) => map.gather_volume_with_scratch(
            p,
            view,
            k,
            VolumePhase::Grey(&|mu| ph.eval(mu)),
            &mut s.gather,
            &mut s.e[..m],
        ),
        MediumPhase::Spectral(_) => map.gather_volume_with_scratch(
            p,
            view,
            k,
            VolumePhase::Spectral(&|mu, out| {
                med.phase_values(w, mu, out);
            }),
            &mut s.gather,
            &mut s.e[..m],
        ),
    };
    if found.is_some() {
        for j in 0..m {
            let ss = med.sigma_s_at(&s.p.w, j);
            if ss > 0.0 {
                s.p.l[j] += s.p.beta[j] * s.e[j] / ss;
            }
        }
    }
}

/// The phase-sampled half of the direct light at a camera path's medium point `p` (the light
/// sample of [`medium_next_event`] is the other, the two weighted by the power heuristic as in
/// the path tracer): one direction sampled from the phase function with `u`, and the emission
/// of the area light it reaches through the media and index-matched interfaces on the way.
/// Light sampling alone has unbounded variance at points close to a light (its density by
/// solid angle vanishes there), which at the spp of a render reads as a dark halo.
fn phase_emission(
    scene: &RenderScene,
    mi: usize,
    p: DVec3,
    d_in: DVec3,
    u: [f64; 3],
    s: &mut PhotonScratch,
) {
    let m = scene.grid.len;
    let s = &mut s.p;
    s.weight[..m].copy_from_slice(&s.beta[..m]);
    let Some(ps) = scene.media[mi].scatter(&s.w, u, &mut s.weight[..m]) else {
        return;
    };
    let d = ps.direction(d_in).normalize();
    let Segment::Blocked(hit) =
        scene.transmittance_along(p, d, f64::INFINITY, Some(mi), &s.w, &mut s.tr[..m])
    else {
        return;
    };
    let Some(li) = scene.shape_light[hit.shape] else {
        return;
    };
    if !scene.area_radiance(li, hit.n, -d, &s.w, &mut s.le) {
        return;
    }
    let mis = power_heuristic(ps.pdf, scene.light_pdf(li, p, hit.p, hit.n));
    for j in 0..m {
        s.l[j] += s.weight[j] * s.tr[j] * s.le[j] * mis;
    }
}

/// One camera sample of pixel (x, y): its XYZ.
fn camera_sample(
    scene: &RenderScene,
    maps: &PhotonMaps,
    options: &PhotonOptions,
    x: usize,
    y: usize,
    rng: &mut rand_pcg::Pcg64Mcg,
    s: &mut PhotonScratch,
) -> [f64; 3] {
    let m = scene.grid.len;
    s.p.beta[..m].fill(1.0);
    s.p.l[..m].fill(0.0);
    let mut ray = scene.camera.ray(
        x as f64 + rng.random::<f64>(),
        y as f64 + rng.random::<f64>(),
    );
    let max_depth = options.max_depth.unwrap_or(scene.max_depth);
    // Emission counts when seen from the camera or through specular events only.
    let mut count_emission = true;
    let mut depth = 1u32;
    let mut medium = scene.ambient_medium;
    let mut crossings = 0;
    while depth <= max_depth {
        let hit = scene.intersect(&ray, f64::INFINITY);
        if let Some(mi) = medium {
            let t_hit = hit.map_or(f64::INFINITY, |h| h.t);
            let u = [rng.random(), rng.random()];
            if let Flight::Scatter(t) = scene.media[mi].fly(&s.p.w, t_hit, u, &mut s.p.beta[..m]) {
                // A medium point: the direct light by a light sample (unless the map holds
                // it), the rest from the volume map; the path ends here.
                if depth == max_depth {
                    break;
                }
                let p = ray.at(t);
                if options.direct == DirectLighting::NextEvent {
                    let u = [rng.random(), rng.random(), rng.random(), rng.random()];
                    medium_next_event(scene, mi, p, ray.d, u, false, true, &mut s.p);
                    let u = [rng.random(), rng.random(), rng.random()];
                    phase_emission(scene, mi, p, ray.d, u, s);
                }
                if let Some(vm) = &maps.volume {
                    volume_gather(scene, vm, mi, p, ray.d, options.k, s);
                }
                break;
            }
        }
        let Some(hit) = hit else {
            break;
        };
        let wo_world = -ray.d;
        if count_emission
            && let Some(li) = scene.shape_light[hit.shape]
            && scene.area_radiance(li, hit.n, wo_world, &s.p.w, &mut s.p.le)
        {
            for j in 0..m {
                s.p.l[j] += s.p.beta[j] * s.p.le[j];
            }
        }
        if let Some((r, m)) = scene.cross_index_matched(&hit, ray.d, &mut crossings) {
            (ray, medium) = (r, m);
            continue;
        }
        let mat = &scene.materials[scene.shape_material[hit.shape]];
        if depth == max_depth {
            break;
        }
        let n = if mat.transmits() || hit.n.dot(wo_world) >= 0.0 {
            hit.n
        } else {
            -hit.n
        };
        let frame = Frame::new(n);
        let wo = frame.to_local(wo_world);
        if mat.is_specular() {
            // Dispersion is not followed on the camera side: the hero wavelength's index
            // applies to all (the scenes measured here have no dielectric).
            let Some(bs) = mat.sample(
                wo,
                [rng.random(), rng.random(), rng.random()],
                options.bsdf_sampling,
                &s.p.w,
                &mut s.p.weight,
            ) else {
                break;
            };
            for j in 0..m {
                s.p.beta[j] *= s.p.weight[j];
            }
            let d = frame.to_world(bs.wi);
            if bs.wi.z * wo.z < 0.0 {
                medium = scene.medium_beyond(&hit, d);
            }
            ray = offset_ray(hit.p, hit.n, d);
            depth += 1;
            continue;
        }
        let reflectance = gather_reflectance(mat);
        // Next-event estimation (except for map-lit Lambertian hits).
        if reflectance.is_none() || options.direct == DirectLighting::NextEvent {
            let u = [rng.random(), rng.random(), rng.random(), rng.random()];
            next_event(
                scene, hit.p, hit.n, &frame, wo, mat, u, None, medium, &mut s.p,
            );
        }
        if let Some(rho) = reflectance {
            // The photon map: L = ρ/π · E.
            let q = GatherQuery {
                position: hit.p,
                normal: Some(n),
                k: options.k,
            };
            if maps
                .surface
                .gather_with_scratch(&q, &mut s.gather, &mut s.e[..m])
                .is_some()
            {
                for j in 0..m {
                    s.p.l[j] += s.p.beta[j] * rho[j] * std::f64::consts::FRAC_1_PI * s.e[j];
                }
            }
            break;
        }
        // A glossy hit: continue by BSDF sampling.
        let Some(bs) = mat.scatter(
            wo,
            [rng.random(), rng.random(), rng.random()],
            options.bsdf_sampling,
            &s.p.w,
            1.0,
            &mut s.p.beta,
            &mut s.p.f,
            &mut s.p.weight,
            &mut s.p.mat,
        ) else {
            break;
        };
        ray = offset_ray(hit.p, hit.n, frame.to_world(bs.wi));
        count_emission = false;
        depth += 1;
    }
    SpectralSampler::to_xyz(&s.p.l[..m], &s.p.w)
}

/// Renders the scene with `map` (the camera pass only): `options.spp` samples per pixel on
/// all cores, deterministic for a seed (the same camera paths for any map, so two maps'
/// images differ only by their estimates). A set `cancel` flag stops early.
#[must_use]
pub fn render_with_map(
    scene: &RenderScene,
    maps: &PhotonMaps,
    options: &PhotonOptions,
    cancel: &AtomicBool,
) -> PhotonImage {
    let t0 = Instant::now();
    let sampler = SpectralSampler::new(scene.grid, SpectralMode::Full);
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let spp = options.spp.max(1);
    let rows: Vec<(Vec<[f64; 3]>, GatherTiming)> = (0..h)
        .into_par_iter()
        .map_init(
            || PhotonScratch::new(scene, &sampler),
            |s, y| {
                s.gather.timing = GatherTiming::default();
                s.gather.start_unit();
                let mut row = vec![[0.0; 3]; w];
                if cancel.load(Ordering::Relaxed) {
                    return (row, s.gather.timing);
                }
                for (x, px) in row.iter_mut().enumerate() {
                    let pixel = (y * w + x) as u64;
                    for k in 0..u64::from(spp) {
                        let mut rng = stream(options.seed, 2 + pixel, k);
                        let c = camera_sample(scene, maps, options, x, y, &mut rng, s);
                        for i in 0..3 {
                            px[i] += c[i] / f64::from(spp);
                        }
                    }
                }
                (row, s.gather.timing)
            },
        )
        .collect();
    let mut gather = GatherTiming::default();
    let mut xyz = Vec::with_capacity(w * h);
    for (row, t) in rows {
        xyz.extend(row);
        gather.add(&t);
    }
    PhotonImage {
        width: w as u32,
        height: h as u32,
        xyz,
        gather,
        seconds: t0.elapsed().as_secs_f64(),
        cancelled: cancel.load(Ordering::Relaxed),
    }
}

/// Traces photons, builds the map with `options.compression` and renders (the whole photon
/// render). Returns the image and the map.
///
/// # Errors
/// See [`trace_photons`] and [`PhotonMap::build`].
pub fn render_photons(
    scene: &RenderScene,
    options: &PhotonOptions,
    cancel: &AtomicBool,
) -> Result<(PhotonImage, PhotonMaps), PhotonError> {
    let photons = trace_photons(scene, options)?;
    let maps = PhotonMaps::build(&photons, &options.compression)?;
    let image = render_with_map(scene, &maps, options, cancel);
    Ok((image, maps))
}

/// Gather points of a scene for timing: where the ray through the centre of every
/// `pixel_step`-th pixel (row-major) first meets a Lambertian surface after specular events
/// (sampled with a fixed seed), with its facing normal and `options.k`.
#[must_use]
pub fn gather_points(
    scene: &RenderScene,
    options: &PhotonOptions,
    pixel_step: usize,
) -> Vec<GatherQuery> {
    let sampler = SpectralSampler::new(scene.grid, SpectralMode::Full);
    let mut s = PhotonScratch::new(scene, &sampler);
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let max_depth = options.max_depth.unwrap_or(scene.max_depth);
    let mut rng = stream(options.seed, 0, 0);
    let mut out = Vec::new();
    for pixel in (0..w * h).step_by(pixel_step.max(1)) {
        let (x, y) = (pixel % w, pixel / w);
        let mut ray = scene.camera.ray(x as f64 + 0.5, y as f64 + 0.5);
        for _ in 0..max_depth {
            let Some(hit) = scene.intersect(&ray, f64::INFINITY) else {
                break;
            };
            let mat = &scene.materials[scene.shape_material[hit.shape]];
            let n = if mat.transmits() || hit.n.dot(-ray.d) >= 0.0 {
                hit.n
            } else {
                -hit.n
            };
            if !mat.is_specular() {
                if gather_reflectance(mat).is_some() {
                    out.push(GatherQuery {
                        position: hit.p,
                        normal: Some(n),
                        k: options.k,
                    });
                }
                break;
            }
            let frame = Frame::new(n);
            let Some(bs) = mat.sample(
                frame.to_local(-ray.d),
                [rng.random(), rng.random(), rng.random()],
                options.bsdf_sampling,
                &s.p.w,
                &mut s.p.weight,
            ) else {
                break;
            };
            ray = offset_ray(hit.p, hit.n, frame.to_world(bs.wi));
        }
    }
    out
}

/// Times `map` answering `queries` on the calling thread, `repeats` times (at least once),
/// keeping the fastest run of each phase (k-nearest search, summation and synthesis).
#[must_use]
pub fn time_gathers(map: &PhotonMap, queries: &[GatherQuery], repeats: usize) -> GatherTiming {
    let mut scratch = GatherScratch::new();
    let mut out = vec![0.0; map.n_samples()];
    let mut best: Option<GatherTiming> = None;
    for _ in 0..repeats.max(1) {
        scratch.timing = GatherTiming::default();
        for q in queries {
            let _ = map.gather_with_scratch(q, &mut scratch, &mut out);
        }
        let t = scratch.timing;
        best = Some(match best {
            None => t,
            Some(b) => GatherTiming {
                queries: t.queries,
                knn_secs: b.knn_secs.min(t.knn_secs),
                accumulate_secs: b.accumulate_secs.min(t.accumulate_secs),
            },
        });
    }
    best.unwrap_or_default()
}

/// One row of the compression report: a map at one rate against the uncompressed (0 %) one.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PhotonRow {
    /// Compression rate τ, percent.
    pub ratio_percent: f64,
    /// Values kept per photon spectrum over grid samples.
    pub kept_fraction: f64,
    /// Values kept per photon spectrum.
    pub kept_per_photon: usize,
    /// Photons stored.
    pub photons_stored: usize,
    /// Bytes of the map (tree + records + spectra).
    pub memory_bytes: usize,
    /// The same, by part.
    pub memory: MemoryUse,
    /// Bytes of issue 15's dense reference for the same photons and grid: f32 positions,
    /// 4-byte directions and f32 samples ([`MemoryUse::dense_reference`]).
    pub reference_bytes: usize,
    /// `reference_bytes / memory_bytes`: how many times less memory than the reference.
    pub memory_ratio: f64,
    /// Seconds of the timing pass: `gathers` estimates at the gather points of every fourth
    /// pixel ([`gather_points`]) on one thread, fastest of nine turns ([`time_gathers`]);
    /// k-nearest search + summation + synthesis.
    pub gather_seconds: f64,
    /// The k-nearest part of `gather_seconds` (the same work at every rate).
    pub knn_seconds: f64,
    /// The summation and synthesis part of `gather_seconds`.
    pub accumulate_seconds: f64,
    /// Estimates in the timing pass.
    pub gathers: u64,
    /// Seconds in the gathers of the render itself, summed over threads.
    pub render_gather_seconds: f64,
    /// Wall-clock seconds of the camera pass.
    pub render_seconds: f64,
    /// Seconds to build the map (tree and compression).
    pub build_seconds: f64,
    /// Mean ΔE*ab (1976) against the 0 % render.
    pub mean_de76: f64,
    /// Max ΔE*ab.
    pub max_de76: f64,
    /// Mean CIEDE2000.
    pub mean_de2000: f64,
    /// Max CIEDE2000.
    pub max_de2000: f64,
    /// CIEDE2000 per pixel (row-major from the top), for the heatmap.
    #[serde(skip)]
    pub per_pixel_de2000: Vec<f64>,
    /// The render at this rate.
    #[serde(skip)]
    pub xyz: Vec<[f64; 3]>,
}

/// Traces one photon batch and, for each rate in `ratios` (percent, 0 ≤ τ < 100), builds the
/// map, renders with the same camera paths and compares with the 0 % render: ΔE of the
/// images times the scene's exposure (2^`exposure_ev`, as the PNG shows them), in CIELAB with
/// the D65 white at Y = 1 ([`image_delta_e`]). The 0 % map is built even when `ratios` lacks
/// 0. Gathering is timed apart from the render (see [`PhotonRow::gather_seconds`]).
///
/// # Errors
/// See [`trace_photons`] and [`PhotonMap::build`].
pub fn ratio_report(
    scene: &RenderScene,
    options: &PhotonOptions,
    ratios: &[f64],
) -> Result<Vec<PhotonRow>, PhotonError> {
    let cancel = AtomicBool::new(false);
    let photons = trace_photons(scene, options)?;
    let run = |ratio: f64| -> Result<(PhotonMaps, PhotonImage, f64), PhotonError> {
        let t0 = Instant::now();
        let compression = SpectralCompression {
            ratio_percent: ratio,
            ..options.compression.clone()
        };
        let maps = PhotonMaps::build(&photons, &compression)?;
        let build = t0.elapsed().as_secs_f64();
        let image = render_with_map(scene, &maps, options, &cancel);
        Ok((maps, image, build))
    };
    // Validate every rate before rendering.
    for &r in ratios {
        if !(0.0..100.0).contains(&r) {
            return Err(PhotonError::BadRatio(r));
        }
    }
    let reference = run(0.0)?;
    let mut others = Vec::with_capacity(ratios.len());
    for &r in ratios {
        others.push(if r == 0.0 { None } else { Some(run(r)?) });
    }
    let entries: Vec<&(PhotonMaps, PhotonImage, f64)> = others
        .iter()
        .map(|o| o.as_ref().unwrap_or(&reference))
        .collect();
    // Timing: every fourth pixel's gather point, the maps taking turns (so that a change in
    // the machine's load hits them alike), fastest of nine turns per phase.
    let queries = gather_points(scene, options, 4);
    let mut timings = vec![GatherTiming::default(); entries.len()];
    for turn in 0..9 {
        for (t, e) in timings.iter_mut().zip(&entries) {
            let run = time_gathers(&e.0.surface, &queries, 1);
            if turn == 0 {
                *t = run;
            } else {
                t.knn_secs = t.knn_secs.min(run.knn_secs);
                t.accumulate_secs = t.accumulate_secs.min(run.accumulate_secs);
            }
        }
    }
    // ΔE on the images as shown: times the scene's exposure.
    let exposure = 2f64.powf(scene.exposure_ev);
    let exposed = |xyz: &[[f64; 3]]| -> Vec<[f64; 3]> {
        xyz.iter().map(|p| p.map(|c| c * exposure)).collect()
    };
    let reference_exposed = exposed(&reference.1.xyz);
    let mut rows = Vec::with_capacity(ratios.len());
    for ((&r, (map, image, build)), timing) in ratios.iter().zip(entries).zip(timings) {
        let de = image_delta_e(&exposed(&image.xyz), &reference_exposed);
        let memory = map.memory();
        let reference = MemoryUse::dense_reference(map.len(), map.surface.n_samples());
        rows.push(PhotonRow {
            ratio_percent: r,
            kept_fraction: map.surface.kept_fraction(),
            kept_per_photon: map.surface.kept_per_photon(),
            photons_stored: map.len(),
            memory_bytes: memory.total(),
            memory,
            reference_bytes: reference,
            memory_ratio: reference as f64 / memory.total().max(1) as f64,
            gather_seconds: timing.total_secs(),
            knn_seconds: timing.knn_secs,
            accumulate_seconds: timing.accumulate_secs,
            gathers: timing.queries,
            render_gather_seconds: image.gather.total_secs(),
            render_seconds: image.seconds,
            build_seconds: *build,
            mean_de76: de.mean_76,
            max_de76: de.max_76,
            mean_de2000: de.mean_2000,
            max_de2000: de.max_2000,
            per_pixel_de2000: de.per_pixel_2000,
            xyz: image.xyz.clone(),
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn photon_tracing_is_the_same_on_any_number_of_threads() {
        let scene = RenderScene::load(
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../assets/scenes/cornell_box_fog.json"
            )
            .as_ref(),
        )
        .unwrap();
        let options = PhotonOptions {
            photons: 3 * PHOTON_CHUNK + 17,
            ..PhotonOptions::default()
        };
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| trace_photons(&scene, &options).unwrap())
        };
        let (one, many) = (on(1), on(3));
        for (one, many) in [(&one.surface, &many.surface), (&one.volume, &many.volume)] {
            assert!(one.len() > 1000, "{} photons stored", one.len());
            assert_eq!(one.len(), many.len());
            for i in 0..one.len() {
                assert_eq!(one.position(i), many.position(i));
                assert_eq!(one.wi(i), many.wi(i));
                assert_eq!(one.power(i), many.power(i));
            }
        }
    }
}
