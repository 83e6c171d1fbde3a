//! The scene as the renderer uses it: geometry in a BVH, materials, lights (area emitters and
//! luminaires with a compressed EDF), homogeneous media and the camera, built from a scene
//! file ([`crate::io::scene`]).
//!
//! Loading is lazy: only materials that a shape uses, media that a shape encloses and the
//! lights are built; assets are decoded when first referenced and shared when referenced twice.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use glam::{DMat3, DVec3};

use super::geometry::{Bvh, Hit, Primitive, Ray, box_triangles, offset_ray, quad_triangles};
use super::material::MaterialModel;
use super::spectral::Wavelengths;
use crate::io::Limits;
use crate::io::scene::{self, Light, LoadedScene, Material, Shape, SpectrumRef};
use crate::phase::PhaseFunction;
use crate::quantity::directional::Compressed;
use crate::sampling::{SamplingTree, edf_tree};
use crate::spectrum::WavelengthGrid;

/// Why a scene cannot be rendered.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The scene file.
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
    /// A referenced item could not be built.
    #[error("{path}: {field}: {message}")]
    Field {
        /// The scene file.
        path: String,
        /// The field (e.g. `materials.copper`, `lights[0]`).
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// A pinhole camera.
#[derive(Clone, Copy, Debug)]
pub struct CameraModel {
    /// Eye.
    pub eye: DVec3,
    /// Right, up and forward unit vectors.
    pub right: DVec3,
    /// Up.
    pub up: DVec3,
    /// Forward.
    pub forward: DVec3,
    /// tan(fov_y / 2).
    pub tan_half: f64,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl CameraModel {
    /// A camera from eye, target, up, vertical field of view and image size.
    #[must_use]
    pub fn new(
        eye: DVec3,
        target: DVec3,
        up: DVec3,
        fov_y_deg: f64,
        width: u32,
        height: u32,
    ) -> CameraModel {
        let forward = (target - eye).normalize();
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        CameraModel {
            eye,
            right,
            up,
            forward,
            tan_half: (0.5 * fov_y_deg.to_radians()).tan(),
            width,
            height,
        }
    }

    /// The primary ray through film position (x, y) in pixels (0, 0 = top-left corner).
    #[must_use]
    pub fn ray(&self, x: f64, y: f64) -> Ray {
        let aspect = f64::from(self.width) / f64::from(self.height);
        let sx = (2.0 * x / f64::from(self.width) - 1.0) * self.tan_half * aspect;
        let sy = (1.0 - 2.0 * y / f64::from(self.height)) * self.tan_half;
        Ray {
            o: self.eye,
            d: (self.forward + self.right * sx + self.up * sy).normalize(),
        }
    }
}

/// Index-matched interfaces a shadow ray crosses before it counts as blocked
/// ([`RenderScene::transmittance`]).
pub const MAX_CROSSINGS: usize = 64;

/// Where [`RenderScene::transmittance_along`] ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    /// Nothing but index-matched interfaces on the way.
    Clear,
    /// The first other surface (or the last interface after [`MAX_CROSSINGS`]).
    Blocked(Hit),
}

/// A light.
#[derive(Debug)]
pub enum LightModel {
    /// A one-sided diffuse emitter on a shape's triangles (emitting on the side of their
    /// normal).
    Area {
        /// The shape.
        shape: usize,
        /// Primitive indices (into the BVH's primitives) and their cumulative areas.
        prims: Vec<usize>,
        /// Cumulative area.
        cdf: Vec<f64>,
        /// Total area, m².
        area: f64,
        /// Radiance on the grid, W·m⁻²·sr⁻¹·nm⁻¹.
        radiance: Vec<f64>,
    },
    /// A point luminaire with a compressed spectral EDF.
    Luminaire {
        /// Position.
        position: DVec3,
        /// Luminaire frame → world.
        to_world: DMat3,
        /// The EDF (radiant intensity on its grid, W·sr⁻¹·nm⁻¹), times the scene's scale.
        edf: Arc<Compressed<Vec<f64>>>,
        /// Its grid.
        grid: WavelengthGrid,
        /// Emission sampling tree (for photons).
        tree: SamplingTree,
        /// Intensity scale.
        scale: f64,
    },
}

pub use super::medium::{MediumModel, MediumPhase};

/// A renderable scene.
#[derive(Debug)]
pub struct RenderScene {
    /// Geometry.
    pub bvh: Bvh,
    /// Materials used by shapes.
    pub materials: Vec<Arc<MaterialModel>>,
    /// Names of those materials.
    pub material_names: Vec<String>,
    /// Material index per shape.
    pub shape_material: Vec<usize>,
    /// Light index per shape (area emitters).
    pub shape_light: Vec<Option<usize>>,
    /// Interior medium per shape.
    pub shape_interior: Vec<Option<usize>>,
    /// Lights.
    pub lights: Vec<LightModel>,
    /// Light selection probabilities (by power).
    pub light_pmf: Vec<f64>,
    /// Media.
    pub media: Vec<MediumModel>,
    /// The medium around everything (the camera's), index into `media`.
    pub ambient_medium: Option<usize>,
    /// The camera.
    pub camera: CameraModel,
    /// The render grid.
    pub grid: WavelengthGrid,
    /// Samples per pixel the scene asks for.
    pub spp: u32,
    /// Maximum path depth (Mitsuba's meaning: 1 = emitters seen directly).
    pub max_depth: u32,
    /// The scene's exposure for display, in stops.
    pub exposure_ev: f64,
    /// Seconds spent building (loading assets, tabulating EDFs).
    pub build_seconds: f64,
}

/// Spectral values at a light sample.
#[derive(Clone, Debug)]
pub struct LightSample {
    /// The point on the light (or its position).
    pub p: DVec3,
    /// Unit direction from the shading point to the light.
    pub wi: DVec3,
    /// Distance.
    pub dist: f64,
    /// Density per solid angle at the shading point including the light choice (∞ marks a
    /// point light: no MIS).
    pub pdf: f64,
    /// Whether the light is a point (delta) light.
    pub delta: bool,
}

/// The EDF of an IES file, compressed for rendering at `level`, e(L2) ≤ 1 %.
///
/// # Errors
/// Unreadable files or SPDs.
pub fn edf_from_ies(
    path: &Path,
    spd: &str,
    level: usize,
    grid: WavelengthGrid,
    basis: crate::quantity::sphere_basis::SphereChoice,
) -> Result<Compressed<Vec<f64>>, String> {
    let b = crate::quantity::edf::build_from_ies(
        path,
        spd,
        level,
        grid,
        "auto",
        crate::wavelet::Mode::Periodization,
        None,
    )
    .map_err(|e| e.to_string())?;
    let settings = crate::quantity::directional::Settings {
        eps: vec![1.0; 2],
        adaptive: false,
        mode: crate::wavelet::nested::ThresholdMode::Generic,
    };
    Ok(b.compress(
        &settings,
        crate::quantity::pipeline::CompressionTarget::ErrorL2Percent(1.0),
        basis,
    )
    .0)
}

/// The luminaire frame → world rotation: the photometric nadir (−z) points down the world's
/// −y, C0 along +x and C90 along −z; then `rotation_deg` about x, y and z, in that order.
#[must_use]
pub fn luminaire_frame(rotation_deg: [f64; 3]) -> DMat3 {
    let base = DMat3::from_cols(DVec3::X, DVec3::NEG_Z, DVec3::Y);
    let r = DMat3::from_rotation_z(rotation_deg[2].to_radians())
        * DMat3::from_rotation_y(rotation_deg[1].to_radians())
        * DMat3::from_rotation_x(rotation_deg[0].to_radians());
    r * base
}

fn luminance_of(values: &[f64], grid: WavelengthGrid) -> f64 {
    crate::sampling::luminance(values, Some(grid))
        .first()
        .copied()
        .unwrap_or(0.0)
}

/// A compressed spectral directional quantity with its wavelength grid.
pub type SpectralAsset = (Arc<Compressed<Vec<f64>>>, WavelengthGrid);

/// What a scene is built from, besides the file: materials supplied in memory by name (the
/// GUI's preview uses this to render a BRDF it is editing).
#[derive(Default)]
pub struct Overrides {
    /// Materials by name, replacing the scene's.
    pub materials: BTreeMap<String, Arc<MaterialModel>>,
    /// Luminaire EDFs by light index, replacing the scene's IES or asset.
    pub edfs: BTreeMap<usize, SpectralAsset>,
}

/// Builds medium `i` of a scene on the render grid (DESIGN §5 "media").
fn load_medium(
    m: &crate::io::scene::Medium,
    i: usize,
    grid: WavelengthGrid,
    loaded: &LoadedScene,
    err: &dyn Fn(String, String) -> RenderError,
) -> Result<MediumModel, RenderError> {
    let phase = if m.phase.ends_with(".wvr") {
        let p = loaded.resolve(&m.phase);
        let (_, a) = crate::quantity::asset::read(&p, &crate::io::Limits::for_assets())
            .map_err(|e| err(format!("media[{i}].phase"), e.to_string()))?;
        match a {
            crate::quantity::asset::Asset::PhaseMu(c) => {
                MediumPhase::Spectral(super::medium::MuSampler::new(&c, grid).map_err(|e| {
                    err(format!("media[{i}].phase"), format!("{}: {e}", p.display()))
                })?)
            }
            _ => {
                return Err(err(
                    format!("media[{i}].phase"),
                    format!(
                        "{}: not a μ-only phase function asset (make one with `waverad compress fog --kind phase`); a sphere × sphere phase asset (an oriented medium) is not rendered",
                        p.display()
                    ),
                ));
            }
        }
    } else {
        MediumPhase::Grey(
            PhaseFunction::parse(&m.phase)
                .map_err(|e| err(format!("media[{i}].phase"), e.to_string()))?,
        )
    };
    let mut sigma_a = vec![m.sigma_a; grid.len];
    let mut sigma_s = vec![m.sigma_s; grid.len];
    if let (Some(spec), Some(n)) = (&m.particles, m.density_per_cm3) {
        let mie = crate::phase::SpectralMie::parse(spec)
            .map_err(|e| err(format!("media[{i}].particles"), e.to_string()))?;
        let solved = mie
            .solve(grid)
            .map_err(|e| err(format!("media[{i}].particles"), e.to_string()))?;
        // N per cm³ × ⟨C⟩ in µm²: N·10⁶ m⁻³ × C·10⁻¹² m² = N·C·10⁻⁶ m⁻¹.
        for (k, s) in solved.iter().enumerate() {
            sigma_s[k] += n * s.c_sca_um2 * 1e-6;
            sigma_a[k] += n * s.c_abs_um2() * 1e-6;
        }
    }
    Ok(MediumModel {
        sigma_a,
        sigma_s,
        phase,
    })
}

impl RenderScene {
    /// Reads and builds a scene file.
    ///
    /// # Errors
    /// See [`RenderError`].
    pub fn load(path: &Path) -> Result<RenderScene, RenderError> {
        let loaded = scene::read(path, &Limits::default())?;
        RenderScene::build(&loaded, &Overrides::default())
    }

    /// Builds a loaded scene.
    ///
    /// # Errors
    /// See [`RenderError`].
    pub fn build(loaded: &LoadedScene, over: &Overrides) -> Result<RenderScene, RenderError> {
        let t0 = std::time::Instant::now();
        let s = &loaded.scene;
        let file = loaded.path.display().to_string();
        let err = |field: String, message: String| RenderError::Field {
            path: file.clone(),
            field,
            message,
        };
        let grid = WavelengthGrid::parse(&s.render.grid)
            .map_err(|e| err("render.grid".into(), e.to_string()))?;
        let limits = Limits::default();
        let spectrum = |field: &str, r: &SpectrumRef| -> Result<Vec<f64>, RenderError> {
            match r {
                SpectrumRef::Constant(c) => Ok(vec![*c; grid.len]),
                SpectrumRef::Spec(spec) => {
                    let resolved = if spec.starts_with("cc:") || spec.starts_with("cie:") {
                        spec.clone()
                    } else {
                        loaded.resolve(spec).display().to_string()
                    };
                    crate::spectrum::load::load_spectrum(&resolved, grid, &limits)
                        .map(|(_, sp)| sp.values)
                        .map_err(|e| err(field.into(), e.to_string()))
                }
            }
        };
        // Materials, only those used, in first-use order.
        let mut materials: Vec<Arc<MaterialModel>> = Vec::new();
        let mut material_names: Vec<String> = Vec::new();
        let mut assets: BTreeMap<String, SpectralAsset> = BTreeMap::new();
        let mut shape_material = Vec::new();
        let mut prims: Vec<Primitive> = Vec::new();
        let mut shape_interior = Vec::new();
        for (si, shape) in s.shapes.iter().enumerate() {
            let (name, interior) = match shape {
                Shape::Sphere { material, .. }
                | Shape::Quad { material, .. }
                | Shape::Box { material, .. }
                | Shape::Obj { material, .. } => (material, shape.interior()),
            };
            let idx = match material_names.iter().position(|n| n == name) {
                Some(i) => i,
                None => {
                    let field = format!("materials.{name}");
                    let m = if let Some(m) = over.materials.get(name) {
                        m.clone()
                    } else {
                        let def = s
                            .materials
                            .get(name)
                            .ok_or_else(|| err(field.clone(), "no such material".into()))?;
                        Arc::new(match def {
                            Material::Lambertian { reflectance } => {
                                MaterialModel::lambertian(spectrum(&field, reflectance)?)
                            }
                            Material::Dielectric { ior } => MaterialModel::Dielectric {
                                ior: spectrum(&field, ior)?,
                            },
                            Material::Analytic { spec } => MaterialModel::analytic(
                                crate::brdf::AnalyticBrdf::parse(spec, grid)
                                    .map_err(|e| err(field.clone(), e.to_string()))?,
                            ),
                            Material::Table { path, level } => {
                                let p = loaded.resolve(path);
                                let b = crate::quantity::pipeline::build_measured_brdf(
                                    &p,
                                    grid,
                                    *level,
                                    *level,
                                    "haar",
                                    crate::wavelet::Mode::Periodization,
                                )
                                .map_err(|e| err(field.clone(), e.to_string()))?;
                                MaterialModel::Function(Arc::new(DenseBrdf::new(
                                    crate::quantity::dense::DenseTable::from_table(
                                        &b.table,
                                        Some(&b.plan),
                                    ),
                                    grid,
                                )))
                            }
                            Material::Asset { path } => {
                                let p = loaded.resolve(path);
                                let key = p.display().to_string();
                                let (c, g) = match assets.get(&key) {
                                    Some(c) => c.clone(),
                                    None => {
                                        let (h, a) = crate::quantity::asset::read(
                                            &p,
                                            &crate::io::Limits::for_assets(),
                                        )
                                        .map_err(|e| err(field.clone(), e.to_string()))?;
                                        let crate::quantity::asset::Asset::Spectral(c) = a else {
                                            return Err(err(
                                                field,
                                                format!("{key}: not a spectral BRDF asset"),
                                            ));
                                        };
                                        if c.meshes.len() != 2 {
                                            return Err(err(
                                                field,
                                                format!(
                                                    "{key}: a BRDF has two directional spaces, this asset has {}",
                                                    c.meshes.len()
                                                ),
                                            ));
                                        }
                                        let c = (Arc::new(c), h.grid.unwrap_or(grid));
                                        assets.insert(key, c.clone());
                                        c
                                    }
                                };
                                MaterialModel::compressed(c, g)
                            }
                        })
                    };
                    materials.push(m);
                    material_names.push(name.clone());
                    materials.len() - 1
                }
            };
            shape_material.push(idx);
            shape_interior.push(interior);
            let tri = |v: [DVec3; 3]| Primitive::Triangle { v, shape: si };
            match shape {
                Shape::Sphere { center, radius, .. } => prims.push(Primitive::Sphere {
                    center: DVec3::from(*center),
                    radius: *radius,
                    shape: si,
                }),
                Shape::Quad {
                    corner,
                    edge_u,
                    edge_v,
                    ..
                } => prims.extend(
                    quad_triangles(
                        DVec3::from(*corner),
                        DVec3::from(*edge_u),
                        DVec3::from(*edge_v),
                    )
                    .map(tri),
                ),
                Shape::Box { min, max, .. } => prims.extend(
                    box_triangles(DVec3::from(*min), DVec3::from(*max))
                        .into_iter()
                        .map(tri),
                ),
                Shape::Obj {
                    path,
                    scale,
                    translate,
                    interior,
                    ..
                } => {
                    let file = loaded.resolve(path);
                    let tris = load_obj(&file, *scale, *translate)?;
                    if interior.is_some() {
                        check_closed_outward(&tris).map_err(|why| {
                            err(
                                format!("shapes[{si}].interior"),
                                format!(
                                    "{}: a mesh holding a medium must be closed and wound outward: {why}",
                                    file.display()
                                ),
                            )
                        })?;
                    }
                    prims.extend(
                        tris.into_iter()
                            .map(|t| tri([t[0].into(), t[1].into(), t[2].into()])),
                    );
                }
            }
        }
        let bvh = Bvh::build(prims);
        // Media enclosed by shapes.
        let mut media = Vec::new();
        let mut media_index: BTreeMap<usize, usize> = BTreeMap::new();
        let ambient_medium = match s.medium {
            Some(i) => {
                media.push(load_medium(&s.media[i], i, grid, loaded, &err)?);
                media_index.insert(i, 0);
                Some(0)
            }
            None => None,
        };
        for interior in shape_interior.iter_mut() {
            if let Some(i) = *interior {
                let next = media.len();
                let k = *media_index.entry(i).or_insert(next);
                if k == next {
                    let m = &s.media[i];
                    media.push(load_medium(m, i, grid, loaded, &err)?);
                }
                *interior = Some(k);
            }
        }
        // Lights.
        let mut lights = Vec::new();
        let mut shape_light = vec![None; s.shapes.len()];
        let mut power = Vec::new();
        for (li, l) in s.lights.iter().enumerate() {
            let field = format!("lights[{li}]");
            match l {
                Light::Area { shape, spd, scale } => {
                    let sp = crate::quantity::edf::SpdChoice::parse(spd)
                        .spectrum(grid)
                        .map_err(|e| err(field.clone(), e.to_string()))?;
                    let radiance: Vec<f64> = sp.values.iter().map(|v| v * scale).collect();
                    let mut ps = Vec::new();
                    let mut cdf = Vec::new();
                    let mut area = 0.0;
                    for (pi, p) in bvh.primitives().iter().enumerate() {
                        if p.shape() == *shape {
                            area += p.area();
                            ps.push(pi);
                            cdf.push(area);
                        }
                    }
                    if area <= 0.0 {
                        return Err(err(field, "the emitting shape has no area".into()));
                    }
                    power.push(std::f64::consts::PI * area * luminance_of(&radiance, grid));
                    shape_light[*shape] = Some(lights.len());
                    lights.push(LightModel::Area {
                        shape: *shape,
                        prims: ps,
                        cdf,
                        area,
                        radiance,
                    });
                }
                Light::Luminaire {
                    ies,
                    asset,
                    spd,
                    edf_basis,
                    position,
                    rotation_deg,
                    scale,
                } => {
                    let (edf, g) = if let Some(e) = over.edfs.get(&li) {
                        e.clone()
                    } else if let Some(a) = asset {
                        let p = loaded.resolve(a);
                        let (h, a) =
                            crate::quantity::asset::read(&p, &crate::io::Limits::for_assets())
                                .map_err(|e| err(field.clone(), e.to_string()))?;
                        let crate::quantity::asset::Asset::Spectral(c) = a else {
                            return Err(err(field, "not a spectral EDF asset".into()));
                        };
                        (Arc::new(c), h.grid.unwrap_or(grid))
                    } else if let Some(f) = ies {
                        let p = loaded.resolve(f);
                        let basis = edf_basis
                            .parse()
                            .map_err(|e: String| err(format!("{field}.edf_basis"), e))?;
                        let c = edf_from_ies(&p, spd, s.render.edf_level.min(7), grid, basis)
                            .map_err(|e| err(field.clone(), e.to_string()))?;
                        (Arc::new(c), grid)
                    } else {
                        return Err(err(field, "a luminaire needs `ies` or `asset`".into()));
                    };
                    if edf.meshes.len() != 1 {
                        return Err(err(field, "an EDF has one directional space".into()));
                    }
                    // The evaluation layout with the scene, not on the render's first lookup.
                    edf.prepare_evaluation();
                    let tree = edf_tree(&edf, g, edf.meshes[0].level, 0.05);
                    power.push(tree.total() * scale);
                    lights.push(LightModel::Luminaire {
                        position: DVec3::from(*position),
                        to_world: luminaire_frame(*rotation_deg),
                        edf,
                        grid: g,
                        tree,
                        scale: *scale,
                    });
                }
            }
        }
        let total: f64 = power.iter().sum();
        let light_pmf = if total > 0.0 {
            power.iter().map(|p| p / total).collect()
        } else {
            vec![1.0 / power.len().max(1) as f64; power.len()]
        };
        let c = &s.camera;
        let camera = CameraModel::new(
            c.position.into(),
            c.look_at.into(),
            c.up.into(),
            c.fov_deg,
            s.render.width,
            s.render.height,
        );
        Ok(RenderScene {
            bvh,
            materials,
            material_names,
            shape_material,
            shape_light,
            shape_interior,
            lights,
            light_pmf,
            media,
            ambient_medium,
            camera,
            grid,
            spp: s.render.spp,
            max_depth: s.render.max_depth,
            exposure_ev: s.render.exposure_ev,
            build_seconds: t0.elapsed().as_secs_f64(),
        })
    }

    /// The closest hit along a ray (t > ε).
    #[must_use]
    pub fn intersect(&self, ray: &Ray, t_max: f64) -> Option<Hit> {
        self.bvh.intersect(ray, 1e-7, t_max)
    }

    /// The medium a ray travelling along `d` is in after it crosses the surface of `hit`: the
    /// shape's interior medium when it goes against the outward normal, the medium around
    /// everything when it goes with it.
    #[must_use]
    pub fn medium_beyond(&self, hit: &Hit, d: DVec3) -> Option<usize> {
        if d.dot(hit.n) < 0.0 {
            self.shape_interior[hit.shape]
        } else {
            self.ambient_medium
        }
    }

    /// A ray travelling along `d` that met `hit` goes on through it when its surface is an
    /// index-matched interface and fewer than [`MAX_CROSSINGS`] were crossed (counted in
    /// `crossings`): the ray on the other side and the medium it is then in. No bounce: the
    /// path tracer and both photon passes cross such a surface as shadow rays do
    /// ([`RenderScene::transmittance`]).
    #[must_use]
    pub fn cross_index_matched(
        &self,
        hit: &Hit,
        d: DVec3,
        crossings: &mut usize,
    ) -> Option<(Ray, Option<usize>)> {
        if *crossings >= MAX_CROSSINGS
            || !self.materials[self.shape_material[hit.shape]].index_matched()
        {
            return None;
        }
        *crossings += 1;
        Some((offset_ray(hit.p, hit.n, d), self.medium_beyond(hit, d)))
    }

    /// The transmittance of the straight segment from `p` to `q`, which starts in medium
    /// `medium`, at the path's live wavelengths into `tr` (DESIGN §5 "media"): the segment
    /// goes through index-matched interfaces ([`MaterialModel::index_matched`]), into a
    /// shape's interior medium where it crosses against the outward normal and into the
    /// medium around everything where it leaves, and each medium's stretch of length ℓ
    /// multiplies e^{−σ_t,j ℓ} into `tr[j]`. False (and `tr` unspecified) when any other
    /// surface blocks it, or after [`MAX_CROSSINGS`] interfaces.
    pub fn transmittance(
        &self,
        p: DVec3,
        q: DVec3,
        medium: Option<usize>,
        w: &Wavelengths,
        tr: &mut [f64],
    ) -> bool {
        let d = q - p;
        let dist = d.length();
        if dist <= 0.0 {
            tr.fill(1.0);
            return true;
        }
        self.transmittance_along(p, d / dist, dist * (1.0 - 1e-6), medium, w, tr) == Segment::Clear
    }

    /// [`RenderScene::transmittance`] along the ray from `o` in unit direction `dir` up to
    /// distance `max` (∞: until it leaves the scene): clear, or the first surface other than
    /// an index-matched interface it meets (`tr` then holds the transmittance up to it), or
    /// the last interface after [`MAX_CROSSINGS`].
    pub fn transmittance_along(
        &self,
        o: DVec3,
        dir: DVec3,
        max: f64,
        medium: Option<usize>,
        w: &Wavelengths,
        tr: &mut [f64],
    ) -> Segment {
        tr.fill(1.0);
        let (mut o, mut left, mut med) = (o, max, medium);
        let mut last = None;
        for _ in 0..MAX_CROSSINGS {
            let hit = self.bvh.intersect(&Ray { o, d: dir }, 1e-7, left);
            if let Some(mi) = med {
                let (md, l) = (&self.media[mi], hit.map_or(left, |h| h.t));
                if l.is_finite() {
                    for (j, t) in tr.iter_mut().enumerate() {
                        *t *= (-md.sigma_t(w, j) * l).exp();
                    }
                } else {
                    tr.fill(0.0);
                }
            }
            let Some(h) = hit else {
                return Segment::Clear;
            };
            if !self.materials[self.shape_material[h.shape]].index_matched() {
                return Segment::Blocked(h);
            }
            med = self.medium_beyond(&h, dir);
            o = h.p;
            left -= h.t;
            last = Some(h);
        }
        last.map_or(Segment::Clear, Segment::Blocked)
    }

    /// Picks a light by power: index and probability.
    #[must_use]
    pub fn pick_light(&self, u: f64) -> Option<(usize, f64)> {
        let mut acc = 0.0;
        for (i, p) in self.light_pmf.iter().enumerate() {
            acc += p;
            if u < acc || i + 1 == self.light_pmf.len() {
                return (*p > 0.0).then_some((i, *p));
            }
        }
        None
    }

    /// A point on area light `li` (uniform by area) seen from `p`; None for luminaires.
    fn sample_area(&self, li: usize, u: [f64; 3]) -> Option<(DVec3, DVec3, f64)> {
        let LightModel::Area {
            prims, cdf, area, ..
        } = &self.lights[li]
        else {
            return None;
        };
        let target = u[0] * area;
        let k = cdf.partition_point(|c| *c < target).min(prims.len() - 1);
        let Primitive::Triangle { v, .. } = self.bvh.primitives()[prims[k]] else {
            // Spherical emitters: uniform on the sphere.
            let Primitive::Sphere { center, radius, .. } = self.bvh.primitives()[prims[k]] else {
                return None;
            };
            let d =
                crate::sampling::sample_uniform(crate::wavelet::octa::Domain::Sphere, [u[1], u[2]]);
            return Some((center + d * radius, d, 1.0 / area));
        };
        let su = u[1].sqrt();
        let (b0, b1) = (1.0 - su, u[2] * su);
        let p = v[0] * b0 + v[1] * b1 + v[2] * (1.0 - b0 - b1);
        let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
        Some((p, n, 1.0 / area))
    }

    /// Samples a light for next-event estimation from `p`; `le` receives the emitted radiance
    /// (area) or intensity / distance² (luminaire) at the sampled wavelengths, unoccluded.
    pub fn sample_light(
        &self,
        p: DVec3,
        u: [f64; 4],
        w: &super::spectral::Wavelengths,
        le: &mut [f64],
        scratch: &mut [Option<crate::quantity::directional::EvalScratch>],
        full: &mut Vec<f64>,
    ) -> Option<LightSample> {
        let (li, pl) = self.pick_light(u[0])?;
        match &self.lights[li] {
            LightModel::Area { radiance, .. } => {
                let (q, n, pa) = self.sample_area(li, [u[1], u[2], u[3]])?;
                let d = q - p;
                let dist = d.length();
                if dist <= 1e-9 {
                    return None;
                }
                let wi = d / dist;
                let cos_l = -n.dot(wi);
                if cos_l <= 0.0 {
                    return None; // the back of a one-sided emitter
                }
                super::spectral::SpectralSampler::lookup(radiance, w, le);
                Some(LightSample {
                    p: q,
                    wi,
                    dist,
                    pdf: pl * pa * dist * dist / cos_l,
                    delta: false,
                })
            }
            LightModel::Luminaire { .. } => {
                let mut ls = self.luminaire_sample(li, p, w, le, scratch, full)?;
                ls.pdf = pl;
                Some(ls)
            }
        }
    }

    /// The position of light `li` when it is a point light (a luminaire).
    #[must_use]
    pub fn point_light_position(&self, li: usize) -> Option<DVec3> {
        match &self.lights[li] {
            LightModel::Luminaire { position, .. } => Some(*position),
            LightModel::Area { .. } => None,
        }
    }

    /// Point light `li` seen from `p`: its intensity over the squared distance at the path's
    /// wavelengths into `le`, with pdf 1 (no light choice). None for an area light or at the
    /// light's position.
    pub fn luminaire_sample(
        &self,
        li: usize,
        p: DVec3,
        w: &super::spectral::Wavelengths,
        le: &mut [f64],
        scratch: &mut [Option<crate::quantity::directional::EvalScratch>],
        full: &mut Vec<f64>,
    ) -> Option<LightSample> {
        let LightModel::Luminaire {
            position,
            to_world,
            edf,
            grid,
            scale,
            ..
        } = &self.lights[li]
        else {
            return None;
        };
        let d = *position - p;
        let dist = d.length();
        if dist <= 1e-9 {
            return None;
        }
        let wi = d / dist;
        // Emission direction (luminaire → point) in the luminaire frame.
        let local = to_world.transpose() * (-wi);
        full.resize(grid.len, 0.0);
        let sc = scratch[li].get_or_insert_with(|| edf.scratch());
        edf.eval_with_scratch(&[local], full, sc);
        let k = scale / (dist * dist);
        for (l, lambda) in le.iter_mut().zip(&w.lambda) {
            *l = k * grid.read(full, *lambda);
        }
        Some(LightSample {
            p: *position,
            wi,
            dist,
            pdf: 1.0,
            delta: true,
        })
    }

    /// Density (per solid angle at `p`, including the light choice) with which
    /// [`RenderScene::sample_light`] would have chosen the point `q` with normal `n` on area
    /// light `li`.
    #[must_use]
    pub fn light_pdf(&self, li: usize, p: DVec3, q: DVec3, n: DVec3) -> f64 {
        let LightModel::Area { area, .. } = &self.lights[li] else {
            return 0.0;
        };
        let d = q - p;
        let dist2 = d.length_squared();
        let cos_l = -n.dot(d / dist2.sqrt());
        if cos_l <= 0.0 {
            return 0.0;
        }
        self.light_pmf[li] / area * dist2 / cos_l
    }

    /// Emitted radiance of area light `li` at the sampled wavelengths, seen along `wo`
    /// (pointing away from the light) at a point with geometric normal `n`.
    pub fn area_radiance(
        &self,
        li: usize,
        n: DVec3,
        wo: DVec3,
        w: &super::spectral::Wavelengths,
        out: &mut [f64],
    ) -> bool {
        match &self.lights[li] {
            LightModel::Area { radiance, .. } if n.dot(wo) > 0.0 => {
                super::spectral::SpectralSampler::lookup(radiance, w, out);
                true
            }
            _ => false,
        }
    }
}

/// A BRDF evaluated from a dense f32 table (the `table` scene material), in the render's
/// argument order (outer space = ωo, as compressed assets are evaluated).
#[derive(Debug)]
struct DenseBrdf {
    table: crate::quantity::dense::DenseTable,
    grid: WavelengthGrid,
    /// Per outer leaf, the spectral albedo Σ_i max(0, f)·projected solid angle of leaf i:
    /// what a compressed BRDF's lobe gives its roulette, so both materials trace the same
    /// paths from the same seed.
    albedo: Vec<f64>,
}

impl DenseBrdf {
    fn new(table: crate::quantity::dense::DenseTable, grid: WavelengthGrid) -> DenseBrdf {
        use rayon::prelude::*;
        let (n_in, v) = (table.meshes[1].len(), table.values);
        let psa = &table.meshes[1].projected;
        let mut albedo = vec![0.0; table.meshes[0].len() * v];
        albedo
            .par_chunks_mut(v)
            .zip(table.data.par_chunks(n_in * v))
            .for_each(|(a, rows)| {
                for (row, p) in rows.chunks_exact(v).zip(psa) {
                    for (x, f) in a.iter_mut().zip(row) {
                        *x += f64::from(f.max(0.0)) * p;
                    }
                }
            });
        DenseBrdf {
            table,
            grid,
            albedo,
        }
    }
}

impl super::material::SpectralBrdf for DenseBrdf {
    fn grid(&self) -> WavelengthGrid {
        self.grid
    }
    fn eval(&self, wo: DVec3, wi: DVec3, out: &mut [f64]) {
        self.table.eval(&[wo, wi], out);
    }
    fn albedo(&self, wo: DVec3) -> Option<&[f64]> {
        let m = &self.table.meshes[0];
        let leaf = m.locate_at(wo, m.level)?;
        let v = self.table.values;
        Some(&self.albedo[leaf * v..(leaf + 1) * v])
    }
}
/// Loads an OBJ mesh referenced by a scene: triangle vertex positions (scaled, translated).
///
/// # Errors
/// Unreadable or malformed files, naming the file.
pub(crate) fn load_obj(
    path: &Path,
    scale: f64,
    translate: [f64; 3],
) -> Result<Vec<[[f64; 3]; 3]>, crate::io::scene::SceneError> {
    let (models, _) = tobj::load_obj(
        path,
        &tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ..Default::default()
        },
    )
    .map_err(|e| crate::io::scene::SceneError::Field {
        path: path.display().to_string(),
        field: "obj".into(),
        message: e.to_string(),
    })?;
    let mut tris = Vec::new();
    for m in models {
        let p = &m.mesh.positions;
        let v = |i: u32| {
            let i = i as usize * 3;
            [
                p[i] as f64 * scale + translate[0],
                p[i + 1] as f64 * scale + translate[1],
                p[i + 2] as f64 * scale + translate[2],
            ]
        };
        for t in m.mesh.indices.chunks_exact(3) {
            if t.iter().any(|&i| (i as usize) * 3 + 2 >= p.len()) {
                return Err(crate::io::scene::SceneError::Field {
                    path: path.display().to_string(),
                    field: "obj".into(),
                    message: "face index out of range".into(),
                });
            }
            tris.push([v(t[0]), v(t[1]), v(t[2])]);
        }
    }
    Ok(tris)
}

/// Whether the triangles `tris` bound a volume with outward normals, as a shape's interior
/// medium needs ([`RenderScene::medium_beyond`] takes the side a ray crosses to from the
/// winding's normal): every directed edge (vertices compared by position) appears exactly
/// once, and its reverse once too (the mesh is closed, each edge between two faces that
/// wind it in opposite directions), and the signed volume Σ v₀ · (v₁ × v₂) / 6 is positive
/// (counter-clockwise seen from outside). The error says which of these fails, naming the
/// first edge at fault.
fn check_closed_outward(tris: &[[[f64; 3]; 3]]) -> Result<(), String> {
    use std::collections::HashMap;
    let bits = |v: [f64; 3]| v.map(f64::to_bits);
    let mut edges: HashMap<([u64; 3], [u64; 3]), u32> = HashMap::with_capacity(3 * tris.len());
    for t in tris {
        for k in 0..3 {
            *edges.entry((bits(t[k]), bits(t[(k + 1) % 3]))).or_insert(0) += 1;
        }
    }
    let show = |v: [u64; 3]| format!("{:?}", v.map(f64::from_bits));
    for t in tris {
        for k in 0..3 {
            let (a, b) = (bits(t[k]), bits(t[(k + 1) % 3]));
            let forward = edges[&(a, b)];
            if forward > 1 {
                return Err(format!(
                    "the edge {} → {} is wound the same way by {forward} faces (flipped faces, or more than two faces on one edge)",
                    show(a),
                    show(b)
                ));
            }
            if !edges.contains_key(&(b, a)) {
                return Err(format!(
                    "the edge {} → {} belongs to one face only (a hole, or a neighbour wound the same way)",
                    show(a),
                    show(b)
                ));
            }
        }
    }
    let volume: f64 = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(DVec3::from);
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    if volume > 0.0 {
        Ok(())
    } else {
        Err(format!(
            "its faces are wound inward (signed volume {volume:.4e} m³): reverse their vertex order"
        ))
    }
}

#[cfg(test)]
mod dense_brdf_tests {
    use super::*;
    use crate::quantity::dense::DenseTable;
    use crate::quantity::pipeline::{
        CompressionTarget, build_analytic_brdf, compress_to, default_settings,
    };
    use crate::render::spectral::{SpectralMode, SpectralSampler};

    /// The table material's roulette albedo is the lossless compressed material's (its lobe's
    /// albedo, another code path): both trace the same paths from one seed.
    #[test]
    fn the_table_material_has_the_compressed_materials_albedo() {
        let grid = WavelengthGrid::parse("400:700:20").unwrap();
        let b = build_analytic_brdf(
            "ggx:copper:alpha=0.3",
            grid,
            2,
            2,
            "haar",
            crate::wavelet::Mode::Periodization,
        )
        .unwrap();
        let mut lossless = default_settings(3);
        lossless.eps = vec![0.0; 3];
        let c = compress_to(
            &b.table,
            &b.transformed,
            &lossless,
            Some(b.plan.clone()),
            CompressionTarget::Thresholds,
        );
        let compressed = MaterialModel::compressed(Arc::new(c), grid);
        let table = MaterialModel::Function(Arc::new(DenseBrdf::new(
            DenseTable::from_table(&b.table, Some(&b.plan)),
            grid,
        )));
        let sampler = SpectralSampler::new(grid, SpectralMode::Hero);
        let mut w = sampler.empty();
        sampler.sample(0.3, &mut w);
        let (mut x, mut y) = (vec![0.0; 8], vec![0.0; 8]);
        for k in 0..50 {
            let a = k as f64 * 0.123;
            let wo = DVec3::new(a.cos() * 0.6, a.sin() * 0.6, 0.5).normalize();
            compressed.albedo(wo, &w, &mut x);
            table.albedo(wo, &w, &mut y);
            for j in 0..w.lambda.len() {
                assert!(
                    (x[j] - y[j]).abs() <= 1e-5 * x[j].abs().max(1e-6),
                    "{} vs {}",
                    x[j],
                    y[j]
                );
                assert!(x[j] > 0.0);
            }
        }
    }
}

#[cfg(test)]
mod obj_tests {
    #[test]
    fn obj_meshes_load_scaled_and_bad_ones_error() {
        let dir = std::env::temp_dir().join(format!("waverad-obj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("quad.obj");
        std::fs::write(&p, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
        let tris = super::load_obj(&p, 2.0, [0.0, 0.0, 1.0]).unwrap();
        assert_eq!(tris.len(), 2);
        assert_eq!(tris[0][1], [2.0, 0.0, 1.0]);
        let bad = dir.join("bad.obj");
        std::fs::write(&bad, "v 0 0 0\nf 1 2 3\n").unwrap();
        let e = super::load_obj(&bad, 1.0, [0.0; 3])
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.obj"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
