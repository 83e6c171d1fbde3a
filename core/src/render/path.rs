//! The spectral path tracer and the progressive renderer.
//!
//! Unidirectional path tracing with next-event estimation and multiple importance sampling
//! (power heuristic, Veach 1997) between light sampling and BSDF sampling; luminaires are point
//! lights (delta: NEE only). Homogeneous media, around everything or inside shapes, are
//! sampled by free-flight distance (one-sample MIS over the path's wavelengths, DESIGN §5
//! "media") with phase sampling at each scattering event; shadow rays and sampled paths cross
//! index-matched interfaces with the media between them. Russian roulette starts at depth 5 (Mitsuba's default)
//! with survival probability min(0.95, max_λ β(λ)·A(λ)), where A is the material's precomputed
//! spectral directional albedo for the outgoing direction (the expected throughput after the
//! next bounce). Deterministic for a seed: every (pixel, sample) has its own random stream.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

use super::film::Film;
use super::geometry::{Ray, offset_point, offset_ray};
use super::material::{BsdfSampling, Frame, MaterialModel, MaterialScratch};
use super::medium::Flight;
use super::scene::RenderScene;
use super::spectral::{SpectralMode, SpectralSampler, Wavelengths};

/// Path depth at which Russian roulette starts.
pub const RR_DEPTH: u32 = 5;

/// Options of a render.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderOptions {
    /// How paths carry wavelengths.
    pub spectral: SpectralMode,
    /// How glossy BRDFs are sampled.
    pub bsdf_sampling: BsdfSampling,
    /// Seed.
    pub seed: u64,
    /// Maximum depth (None: the scene's).
    pub max_depth: Option<u32>,
    /// Also accumulate spectral radiance per pixel (for the spectral EXR).
    pub keep_spectral: bool,
    /// Next-event estimation and MIS (off: BSDF sampling only; for tests).
    pub nee: bool,
    /// Single scattering from point lights in media by equiangular sampling along each
    /// segment (on, with NEE), instead of light samples from the free-flight events alone.
    #[serde(default = "yes")]
    pub equiangular: bool,
}

fn yes() -> bool {
    true
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            spectral: SpectralMode::Hero,
            bsdf_sampling: BsdfSampling::Wavelet,
            seed: 0,
            max_depth: None,
            keep_spectral: false,
            nee: true,
            equiangular: true,
        }
    }
}

/// What one pass did.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PassInfo {
    /// Samples per pixel in this pass.
    pub spp: u32,
    /// Samples per pixel so far.
    pub total_spp: u32,
    /// Seconds of this pass.
    pub seconds: f64,
    /// Camera paths traced in this pass.
    pub paths: u64,
    /// Whether the pass was cancelled (and not added to the film).
    pub cancelled: bool,
}

/// A progressive renderer: each [`Renderer::pass`] adds samples to the film.
pub struct Renderer {
    scene: Arc<RenderScene>,
    options: RenderOptions,
    sampler: SpectralSampler,
    film: Film,
    passes: u32,
}

/// Per-thread scratch of one path: the path tracer's, and the photon tracer's (which adds its
/// gather scratch around it).
pub(crate) struct PathScratch {
    pub(crate) w: Wavelengths,
    pub(crate) beta: Vec<f64>,
    pub(crate) l: Vec<f64>,
    pub(crate) f: Vec<f64>,
    pub(crate) le: Vec<f64>,
    pub(crate) weight: Vec<f64>,
    pub(crate) albedo: Vec<f64>,
    /// A shadow segment's transmittance per path wavelength.
    pub(crate) tr: Vec<f64>,
    pub(crate) mat: MaterialScratch,
    pub(crate) edf: Vec<Option<crate::quantity::directional::EvalScratch>>,
    pub(crate) full: Vec<f64>,
    /// Spectral radiance banked before a dispersive termination (grid bins; empty unless the
    /// spectral film is kept).
    pub(crate) bank: Vec<f64>,
}

impl PathScratch {
    /// Scratch for paths of `scene` carrying the wavelengths `w` (`m` of them), with a bank of
    /// `bank_len` grid bins.
    pub(crate) fn new(scene: &RenderScene, w: Wavelengths, m: usize, bank_len: usize) -> Self {
        PathScratch {
            w,
            beta: vec![0.0; m],
            l: vec![0.0; m],
            f: vec![0.0; m],
            le: vec![0.0; m],
            weight: vec![0.0; m],
            albedo: vec![0.0; m],
            tr: vec![0.0; m],
            mat: MaterialScratch::default(),
            edf: vec![None; scene.lights.len()],
            full: Vec::new(),
            bank: vec![0.0; bank_len],
        }
    }
}

/// Next-event estimation at surface point `p` (geometric normal `n`, shading frame `frame`,
/// outgoing `wo` in it) of material `mat`: one light sample from `u`, and `s.l += β·f·Le·cos
/// θ·w·T / pdf` when it is not blocked, T the transmittance of the shadow segment, which
/// starts in `medium` and goes through index-matched interfaces and the media between them
/// ([`RenderScene::transmittance`]). `w` is the power
/// heuristic against BSDF sampling with `mis` (the path tracer, which also hits lights by
/// BSDF sampling), or 1 with `None` (the photon camera pass, which counts emission only
/// through specular chains).
#[allow(clippy::too_many_arguments)]
pub(crate) fn next_event(
    scene: &RenderScene,
    p: DVec3,
    n: DVec3,
    frame: &Frame,
    wo: DVec3,
    mat: &MaterialModel,
    u: [f64; 4],
    mis: Option<BsdfSampling>,
    medium: Option<usize>,
    s: &mut PathScratch,
) {
    let m = s.w.lambda.len();
    let Some(ls) = scene.sample_light(p, u, &s.w, &mut s.le, &mut s.edf, &mut s.full) else {
        return;
    };
    let wi = frame.to_local(ls.wi);
    if wi.z <= 0.0 || !s.le[..m].iter().any(|v| *v > 0.0) {
        return;
    }
    mat.eval(wo, wi, &s.w, &mut s.f, &mut s.mat);
    if !s.f[..m].iter().any(|v| *v > 0.0) {
        return;
    }
    let from = offset_point(p, n, ls.wi);
    if !scene.transmittance(from, ls.p, medium, &s.w, &mut s.tr[..m]) {
        return;
    }
    let weight = match mis {
        Some(sampling) if !ls.delta => power_heuristic(ls.pdf, mat.pdf(wo, wi, sampling)),
        _ => 1.0,
    };
    let k = wi.z * weight / ls.pdf;
    for j in 0..m {
        s.l[j] += s.beta[j] * s.f[j] * s.le[j] * k * s.tr[j];
    }
}

/// Next-event estimation from a scattering event at `p` in medium `mi`, the path travelling
/// along `d_in` (DESIGN §5 "media"): one light sample, the phase function at the cosine
/// between `d_in` and the light direction, the transmittance of the shadow segment through
/// the media and index-matched interfaces on it, and, with `mis`, the power heuristic against
/// phase sampling (area lights; the path tracer, whose phase-sampled paths also reach them;
/// the photon camera pass ends its paths at medium points and takes weight 1).
#[allow(clippy::too_many_arguments)]
pub(crate) fn medium_next_event(
    scene: &RenderScene,
    mi: usize,
    p: DVec3,
    d_in: DVec3,
    u: [f64; 4],
    skip_point_lights: bool,
    mis: bool,
    s: &mut PathScratch,
) {
    let m = s.w.lambda.len();
    let Some(ls) = scene.sample_light(p, u, &s.w, &mut s.le, &mut s.edf, &mut s.full) else {
        return;
    };
    if !s.le[..m].iter().any(|v| *v > 0.0) || (ls.delta && skip_point_lights) {
        // Point lights are sampled along the segment by `equiangular`.
        return;
    }
    if !scene.transmittance(p, ls.p, Some(mi), &s.w, &mut s.tr[..m]) {
        return;
    }
    let pdf_phase = scene.media[mi].phase_values(&s.w, d_in.dot(ls.wi), &mut s.f[..m]);
    let weight = if ls.delta || !mis {
        1.0
    } else {
        power_heuristic(ls.pdf, pdf_phase)
    };
    let k = weight / ls.pdf;
    for j in 0..m {
        s.l[j] += s.beta[j] * s.f[j] * s.le[j] * k * s.tr[j];
    }
}

/// Single scattering from every point light along the segment `o + t·d`, t ∈ [0, t_max), in
/// medium `med`, by equiangular sampling (Kulla & Fajardo 2012, "Importance sampling
/// techniques for path tracing in participating media"): t = Δ + D tan θ, θ uniform between
/// the angles that the segment's ends subtend at the light (Δ the light's projection on the
/// ray, D its distance from the ray), density D / ((θ_b − θ_a)(D² + (t − Δ)²)). Each path
/// wavelength k gains β_k e^{−σ_t,k t} σ_s,k p_k(μ) T_k I_k/r² / pdf(t) (r the distance from
/// the point to the light, T its shadow segment's transmittance, e^{−σ_t,k r} in one medium).
/// The throughputs are those at the segment's origin; `u` gives one uniform per point light.
fn equiangular(
    scene: &RenderScene,
    mi: usize,
    o: DVec3,
    d: DVec3,
    t_max: f64,
    rng: &mut rand_pcg::Pcg64Mcg,
    s: &mut PathScratch,
) {
    let m = s.w.lambda.len();
    let med = &scene.media[mi];
    for li in 0..scene.lights.len() {
        let Some(c) = scene.point_light_position(li) else {
            continue;
        };
        let delta = (c - o).dot(d);
        let dd = (c - o - d * delta).length();
        if dd <= 1e-9 {
            continue;
        }
        let ta = (-delta / dd).atan();
        let tb = if t_max.is_finite() {
            ((t_max - delta) / dd).atan()
        } else {
            0.5 * std::f64::consts::PI
        };
        if tb <= ta {
            continue;
        }
        let th = ta + rng.random::<f64>() * (tb - ta);
        let t = (delta + dd * th.tan()).clamp(0.0, t_max);
        let pdf = dd / ((tb - ta) * (dd * dd + (t - delta) * (t - delta)));
        let x = o + d * t;
        let Some(ls) = scene.luminaire_sample(li, x, &s.w, &mut s.le, &mut s.edf, &mut s.full)
        else {
            continue;
        };
        if !s.le[..m].iter().any(|v| *v > 0.0)
            || !scene.transmittance(x, ls.p, Some(mi), &s.w, &mut s.tr[..m])
        {
            continue;
        }
        med.phase_values(&s.w, d.dot(ls.wi), &mut s.f[..m]);
        for j in 0..m {
            let st = med.sigma_t(&s.w, j);
            let ss = med.sigma_s_at(&s.w, j);
            let tr = (-st * t).exp() * s.tr[j];
            s.l[j] += s.beta[j] * ss * s.f[j] * s.le[j] * tr / pdf;
        }
    }
}

pub(crate) fn power_heuristic(a: f64, b: f64) -> f64 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 == 0.0 { 0.0 } else { a2 / (a2 + b2) }
}

/// A random stream for item `index` of pass `pass` under `seed` (the path tracer's
/// (pixel, sample), the photon tracer's (pass, photon), the inspector's preview jitter):
/// the three indices are mixed into one PCG seed, so streams are independent and
/// reproducible whatever the thread that draws them.
#[must_use]
pub fn stream(seed: u64, pixel: u64, sample: u64) -> rand_pcg::Pcg64Mcg {
    // SplitMix64-style mixing of the three indices into one seed.
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(pixel.wrapping_mul(0xBF58_476D_1CE4_E5B9))
        .wrapping_add(sample.wrapping_mul(0x94D0_49BB_1331_11EB));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    rand_pcg::Pcg64Mcg::seed_from_u64(z ^ (z >> 31))
}

impl Renderer {
    /// A renderer with an empty film.
    #[must_use]
    pub fn new(scene: Arc<RenderScene>, options: RenderOptions) -> Renderer {
        let sampler = SpectralSampler::new(scene.grid, options.spectral);
        let film = Film::new(
            scene.camera.width,
            scene.camera.height,
            scene.grid,
            options.keep_spectral,
        );
        Renderer {
            scene,
            options,
            sampler,
            film,
            passes: 0,
        }
    }

    /// The film.
    #[must_use]
    pub fn film(&self) -> &Film {
        &self.film
    }

    /// The scene.
    #[must_use]
    pub fn scene(&self) -> &Arc<RenderScene> {
        &self.scene
    }

    /// The options.
    #[must_use]
    pub fn options(&self) -> &RenderOptions {
        &self.options
    }

    fn scratch(&self) -> PathScratch {
        let bank = if self.options.keep_spectral {
            self.scene.grid.len
        } else {
            0
        };
        PathScratch::new(
            &self.scene,
            self.sampler.empty(),
            self.sampler.count(),
            bank,
        )
    }

    /// Adds `spp` samples per pixel on all cores. A set `cancel` flag stops the pass early and
    /// leaves the film as it was.
    pub fn pass(&mut self, spp: u32, cancel: &AtomicBool) -> PassInfo {
        let t0 = Instant::now();
        let (w, h) = (
            self.scene.camera.width as usize,
            self.scene.camera.height as usize,
        );
        let n = self.scene.grid.len;
        let keep = self.options.keep_spectral;
        let first_sample = u64::from(self.film.spp);
        let rows: Vec<(Vec<[f64; 3]>, Vec<f64>)> = (0..h)
            .into_par_iter()
            .map_init(
                || self.scratch(),
                |s, y| {
                    let mut xyz = vec![[0.0; 3]; w];
                    let mut spec = if keep { vec![0.0; w * n] } else { Vec::new() };
                    if cancel.load(Ordering::Relaxed) {
                        return (xyz, spec);
                    }
                    for x in 0..w {
                        let pixel = (y * w + x) as u64;
                        for k in 0..u64::from(spp) {
                            let mut rng = stream(self.options.seed, pixel, first_sample + k);
                            let c = self.sample_pixel(x, y, &mut rng, s);
                            let p = &mut xyz[x];
                            p[0] += c[0];
                            p[1] += c[1];
                            p[2] += c[2];
                            if keep {
                                let out = &mut spec[x * n..(x + 1) * n];
                                self.splat_spectral(s, out);
                                for (o, b) in out.iter_mut().zip(s.bank.iter_mut()) {
                                    *o += *b;
                                    *b = 0.0;
                                }
                            }
                        }
                    }
                    (xyz, spec)
                },
            )
            .collect();
        let cancelled = cancel.load(Ordering::Relaxed);
        if !cancelled {
            let xyz: Vec<[f64; 3]> = rows.iter().flat_map(|r| r.0.iter().copied()).collect();
            let spec: Option<Vec<f64>> =
                keep.then(|| rows.iter().flat_map(|r| r.1.iter().copied()).collect());
            self.film.add_pass(&xyz, spec.as_deref(), spp);
            self.passes += 1;
        }
        PassInfo {
            spp,
            total_spp: self.film.spp,
            seconds: t0.elapsed().as_secs_f64(),
            paths: if cancelled {
                0
            } else {
                (w * h) as u64 * u64::from(spp)
            },
            cancelled,
        }
    }

    /// Adds the last sample's spectral radiance to per-grid bins (hat-kernel splat in hero
    /// mode, so that a bin estimates the radiance at its wavelength).
    fn splat_spectral(&self, s: &PathScratch, out: &mut [f64]) {
        let g = self.scene.grid;
        match self.options.spectral {
            SpectralMode::Full => {
                for (o, v) in out.iter_mut().zip(&s.l) {
                    *o += v;
                }
            }
            SpectralMode::Hero => {
                let range = g.end_nm() - g.start_nm;
                let m = if s.w.single {
                    1.0
                } else {
                    s.w.lambda.len() as f64
                };
                let k = range / (m * g.step_nm);
                for j in 0..s.w.lambda.len() {
                    if s.w.single && j > 0 {
                        break;
                    }
                    let (i, t) = (s.w.index[j], s.w.frac[j]);
                    // Edge bins cover half a step.
                    let edge = |b: usize| if b == 0 || b + 1 == g.len { 2.0 } else { 1.0 };
                    out[i] += s.l[j] * (1.0 - t) * k * edge(i);
                    if i + 1 < g.len {
                        out[i + 1] += s.l[j] * t * k * edge(i + 1);
                    }
                }
            }
        }
    }

    /// One camera path through pixel (x, y): its XYZ; its spectral radiance is left in
    /// `s.l`.
    fn sample_pixel(
        &self,
        x: usize,
        y: usize,
        rng: &mut rand_pcg::Pcg64Mcg,
        s: &mut PathScratch,
    ) -> [f64; 3] {
        let scene = &*self.scene;
        self.sampler.sample(rng.random(), &mut s.w);
        let m = s.w.lambda.len();
        s.beta[..m].fill(1.0);
        s.l[..m].fill(0.0);
        let mut ray = scene.camera.ray(
            x as f64 + rng.random::<f64>(),
            y as f64 + rng.random::<f64>(),
        );
        let max_depth = self.options.max_depth.unwrap_or(scene.max_depth);
        let mut medium: Option<usize> = scene.ambient_medium;
        // The previous vertex: its BSDF density and position, or None when no light sample
        // was taken there (camera, specular, medium): emission found then counts fully.
        let mut prev: Option<(f64, DVec3)> = None;
        let mut depth = 1u32;
        let mut banked = [0.0; 3];
        // Index-matched interfaces crossed (they are no bounce; past MAX_CROSSINGS they are
        // sampled as the dielectrics they are).
        let mut crossings = 0;
        while depth <= max_depth {
            let hit = scene.intersect(&ray, f64::INFINITY);
            if let Some(mi) = medium {
                let med = &scene.media[mi];
                let t_hit = hit.map_or(f64::INFINITY, |h| h.t);
                let equi = self.options.nee && self.options.equiangular;
                if equi && depth < max_depth {
                    equiangular(scene, mi, ray.o, ray.d, t_hit, rng, s);
                }
                let u = [rng.random(), rng.random()];
                if let Flight::Scatter(t_s) = med.fly(&s.w, t_hit, u, &mut s.beta[..m]) {
                    // A scattering event; `fly` weighted the throughputs.
                    if depth == max_depth {
                        break;
                    }
                    let p = ray.at(t_s);
                    if self.options.nee {
                        let u = [rng.random(), rng.random(), rng.random(), rng.random()];
                        medium_next_event(scene, mi, p, ray.d, u, equi, true, s);
                    }
                    let u = [rng.random(), rng.random(), rng.random()];
                    let Some(ps) = med.scatter(&s.w, u, &mut s.beta[..m]) else {
                        break;
                    };
                    ray = Ray {
                        o: p,
                        d: ps.direction(ray.d).normalize(),
                    };
                    // Emission found next is weighted against the light sample just taken.
                    prev = self.options.nee.then_some((ps.pdf, p));
                    depth += 1;
                    continue;
                }
            }
            let Some(hit) = hit else { break };
            let wo_world = -ray.d;
            // Emission.
            if let Some(li) = scene.shape_light[hit.shape]
                && scene.area_radiance(li, hit.n, wo_world, &s.w, &mut s.le)
            {
                let mis = match prev {
                    None => 1.0,
                    Some((pdf_bsdf, p)) if self.options.nee => {
                        power_heuristic(pdf_bsdf, scene.light_pdf(li, p, hit.p, hit.n))
                    }
                    Some(_) => 1.0,
                };
                for j in 0..m {
                    s.l[j] += s.beta[j] * s.le[j] * mis;
                }
            }
            // An index-matched interface neither bends nor reflects: the path goes on
            // through it, into or out of the shape's medium, as the same bounce (no depth,
            // no roulette, the last vertex's MIS state kept), as shadow rays do
            // (`RenderScene::transmittance`), so light sampling and BSDF or phase sampling
            // reach the same lights behind it.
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
            // Russian roulette on the expected throughput after this bounce.
            if depth >= RR_DEPTH {
                mat.albedo(wo, &s.w, &mut s.albedo);
                let q = (0..m)
                    .map(|j| s.beta[j] * s.albedo[j])
                    .fold(0.0, f64::max)
                    .min(0.95);
                if rng.random::<f64>() >= q {
                    break;
                }
                for b in &mut s.beta[..m] {
                    *b /= q;
                }
            }
            if mat.is_specular() {
                if mat.dispersive() && !s.w.single {
                    // Bank what the path has gathered on every wavelength, then go on with
                    // one: the hero (slot 0), or in full mode a uniformly chosen grid
                    // wavelength moved to slot 0; it carries m times its weight, which is
                    // unbiased because its wavelength is uniformly distributed.
                    let b = SpectralSampler::to_xyz(&s.l[..m], &s.w);
                    for c in 0..3 {
                        banked[c] += b[c];
                    }
                    if self.options.keep_spectral {
                        let mut bank = std::mem::take(&mut s.bank);
                        self.splat_spectral(s, &mut bank);
                        s.bank = bank;
                    }
                    s.l[..m].fill(0.0);
                    if self.options.spectral == SpectralMode::Full {
                        let k = (rng.random::<f64>() * m as f64) as usize % m;
                        s.w.lambda.swap(0, k);
                        s.w.index.swap(0, k);
                        s.w.frac.swap(0, k);
                        s.w.xyz_weight.swap(0, k);
                        s.beta.swap(0, k);
                    }
                    SpectralSampler::terminate_secondary(&mut s.w);
                    for b in &mut s.beta[1..m] {
                        *b = 0.0;
                    }
                }
                let Some(bs) = mat.sample(
                    wo,
                    [rng.random(), rng.random(), rng.random()],
                    self.options.bsdf_sampling,
                    &s.w,
                    &mut s.weight,
                ) else {
                    break;
                };
                for j in 0..m {
                    s.beta[j] *= s.weight[j];
                }
                let d = frame.to_world(bs.wi);
                // Crossing the interface (ωi on the other side from ωo).
                if bs.wi.z * wo.z < 0.0 {
                    medium = scene.medium_beyond(&hit, d);
                }
                ray = offset_ray(hit.p, hit.n, d);
                prev = None;
                depth += 1;
                continue;
            }
            // Next-event estimation.
            if self.options.nee {
                let u = [rng.random(), rng.random(), rng.random(), rng.random()];
                let mis = Some(self.options.bsdf_sampling);
                next_event(scene, hit.p, hit.n, &frame, wo, mat, u, mis, medium, s);
            }
            // BSDF sampling.
            let Some(bs) = mat.scatter(
                wo,
                [rng.random(), rng.random(), rng.random()],
                self.options.bsdf_sampling,
                &s.w,
                1.0,
                &mut s.beta,
                &mut s.f,
                &mut s.weight,
                &mut s.mat,
            ) else {
                break;
            };
            let d = frame.to_world(bs.wi);
            ray = offset_ray(hit.p, hit.n, d);
            prev = Some((bs.pdf, hit.p));
            depth += 1;
        }
        let c = SpectralSampler::to_xyz(&s.l[..m], &s.w);
        [c[0] + banked[0], c[1] + banked[1], c[2] + banked[2]]
    }
}
