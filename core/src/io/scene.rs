//! Scene files (JSON through serde): camera, shapes (sphere, quad, box, OBJ meshes read with
//! `tobj`, loaded by the renderer), materials (compressed assets, analytic spectral BRDFs, spectral Lambertian, smooth
//! dielectric), lights (area emitters with an SPD, luminaires with an IES file or an EDF
//! asset and a transform), homogeneous media with a phase function, render settings.
//!
//! Paths resolve relative to the scene file. Unknown fields are refused (serde's
//! `deny_unknown_fields`) with the JSON line and column; references (material names, shape
//! indices, files) are checked after parsing, each error naming the field path and the file.
//!
//! ```json
//! { "camera": { "position": [0, 1, 3.5], "look_at": [0, 1, 0], "up": [0, 1, 0], "fov_deg": 40 },
//!   "materials": { "white": { "type": "lambertian", "reflectance": "cc:white 9.5 (.05 D)" } },
//!   "shapes": [ { "type": "quad", "corner": [-1, 0, -1], "edge_u": [2, 0, 0], "edge_v": [0, 0, 2], "material": "white" } ],
//!   "lights": [ { "type": "area", "shape": 0, "spd": "D65", "scale": 10 } ],
//!   "render": { "width": 256, "height": 256, "spp": 64, "grid": "380:780:5", "max_depth": 8 } }
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::Limits;

/// A scene as written in the file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// Named materials.
    #[serde(default)]
    pub materials: BTreeMap<String, Material>,
    /// Shapes.
    #[serde(default)]
    pub shapes: Vec<Shape>,
    /// Lights.
    #[serde(default)]
    pub lights: Vec<Light>,
    /// Homogeneous media.
    #[serde(default)]
    pub media: Vec<Medium>,
    /// The medium around everything (the camera's, and outside every shape's interior):
    /// index into `media`; none for vacuum.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub medium: Option<usize>,
    /// Render settings.
    #[serde(default)]
    pub render: RenderSettings,
}

/// A pinhole camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Eye position (m).
    pub position: [f64; 3],
    /// Point looked at.
    pub look_at: [f64; 3],
    /// Up direction.
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    /// Vertical field of view in degrees.
    #[serde(default = "default_fov")]
    pub fov_deg: f64,
}

fn default_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> f64 {
    40.0
}

/// A material.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum Material {
    /// A compressed BRDF asset (.wvr), relative to the scene file.
    Asset {
        /// Path of the asset.
        path: String,
    },
    /// An analytic spectral BRDF specification (see `AnalyticBrdf::parse`).
    Analytic {
        /// The specification, e.g. `plastic:color=cc:red:ks=0.2:n=100`.
        spec: String,
    },
    /// A spectral Lambertian: a spectrum specification (file, `cc:PATCH`, `cie:NAME`) or a
    /// constant.
    Lambertian {
        /// The reflectance.
        reflectance: SpectrumRef,
    },
    /// A smooth dielectric interface.
    Dielectric {
        /// Index of refraction (constant or a spectrum).
        ior: SpectrumRef,
    },
    /// A measured BRDF file (RGL `.bsdf`, MERL, tabulated CSV; relative to the scene)
    /// tabulated at `level` × `level` and evaluated from that dense f32 table, uncompressed:
    /// the reference a compressed asset of the same file is compared with.
    Table {
        /// Path of the measured file.
        path: String,
        /// Subdivision level of both hemispheres (1 to 5).
        level: usize,
    },
}

/// A spectrum given as a number or a specification string.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SpectrumRef {
    /// A constant.
    Constant(f64),
    /// A file (relative to the scene), `FILE#COLUMN`, `cc:PATCH` or `cie:NAME`.
    Spec(String),
}

/// A shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum Shape {
    /// A sphere.
    Sphere {
        /// Centre.
        center: [f64; 3],
        /// Radius (> 0).
        radius: f64,
        /// Material name.
        material: String,
        /// Medium inside (index into `media`).
        #[serde(default)]
        interior: Option<usize>,
    },
    /// A parallelogram `corner + s·edge_u + t·edge_v`, s, t ∈ [0, 1].
    Quad {
        /// A corner.
        corner: [f64; 3],
        /// First edge.
        edge_u: [f64; 3],
        /// Second edge.
        edge_v: [f64; 3],
        /// Material name.
        material: String,
    },
    /// An axis-aligned box.
    Box {
        /// Minimum corner.
        min: [f64; 3],
        /// Maximum corner.
        max: [f64; 3],
        /// Material name.
        material: String,
        /// Medium inside (index into `media`).
        #[serde(default)]
        interior: Option<usize>,
    },
    /// A triangle mesh from a Wavefront OBJ file.
    Obj {
        /// Path of the file.
        path: String,
        /// Material name.
        material: String,
        /// Uniform scale.
        #[serde(default = "one")]
        scale: f64,
        /// Translation.
        #[serde(default)]
        translate: [f64; 3],
        /// Medium inside (index into `media`): the mesh must then be closed, every edge
        /// shared by two faces that wind it in opposite directions, and wound
        /// counter-clockwise seen from outside (its normals, by the right-hand rule, point
        /// out).
        #[serde(default)]
        interior: Option<usize>,
    },
}

impl Shape {
    /// The medium inside (closed shapes only: spheres, boxes and closed meshes).
    #[must_use]
    pub fn interior(&self) -> Option<usize> {
        match self {
            Shape::Sphere { interior, .. }
            | Shape::Box { interior, .. }
            | Shape::Obj { interior, .. } => *interior,
            Shape::Quad { .. } => None,
        }
    }

    /// The medium inside, to renumber.
    pub fn interior_mut(&mut self) -> Option<&mut usize> {
        match self {
            Shape::Sphere { interior, .. }
            | Shape::Box { interior, .. }
            | Shape::Obj { interior, .. } => interior.as_mut(),
            Shape::Quad { .. } => None,
        }
    }
}

fn one() -> f64 {
    1.0
}

/// A light.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum Light {
    /// A diffuse area emitter on a shape.
    Area {
        /// Index into `shapes`.
        shape: usize,
        /// Spectral distribution (`D65`, `3000K`, a file …).
        spd: String,
        /// Radiance scale.
        #[serde(default = "one")]
        scale: f64,
    },
    /// A luminaire: an IES file (with an SPD) or an EDF asset, placed by a transform.
    Luminaire {
        /// An IES file, relative to the scene.
        #[serde(default)]
        ies: Option<String>,
        /// An EDF asset (.wvr), relative to the scene.
        #[serde(default)]
        asset: Option<String>,
        /// SPD for an IES file.
        #[serde(default = "d65")]
        spd: String,
        /// Spherical basis of the EDF tabulated from `ies`: `haar`, `linear`, `butterfly`,
        /// `auto` or `auto-per-us` (DESIGN §3.2; an asset carries its own; `waverad pack`
        /// keeps a named basis and packs an automatic choice as Haar).
        #[serde(default = "haar")]
        edf_basis: String,
        /// Position (m).
        position: [f64; 3],
        /// Rotation (degrees about x, y, z, applied in that order).
        #[serde(default)]
        rotation_deg: [f64; 3],
        /// Intensity scale.
        #[serde(default = "one")]
        scale: f64,
    },
}

fn d65() -> String {
    "D65".into()
}

fn haar() -> String {
    "haar".into()
}

/// A homogeneous medium. Its coefficients are `sigma_a` and `sigma_s` (grey), plus, with
/// `particles`, those of spheres at `density_per_cm3`: σ = N⟨C⟩ per wavelength from the
/// spectral Mie solution of the particles (`fog`, `cloud`, `smie:…`; DESIGN §1.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Medium {
    /// Absorption coefficient (m⁻¹), added to the particles'.
    #[serde(default)]
    pub sigma_a: f64,
    /// Scattering coefficient (m⁻¹), added to the particles'.
    #[serde(default)]
    pub sigma_s: f64,
    /// Spheres suspended in the medium: a spectral Mie specification.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particles: Option<String>,
    /// Their number density, per cm³ (required with `particles`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_per_cm3: Option<f64>,
    /// Phase function: a μ-only spectral asset path (.wvr) or an analytic specification
    /// (`hg:g=0.8` …).
    pub phase: String,
}

/// Render settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSettings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Wavelength grid START:END:STEP nm.
    pub grid: String,
    /// Maximum path depth.
    pub max_depth: u32,
    /// Exposure of the tone-mapped image, in stops (photometric scenes lit by luminaires need
    /// about +13: radiance in W·m⁻²·sr⁻¹·nm⁻¹ is small).
    pub exposure_ev: f64,
    /// Subdivision level of the EDFs tabulated from IES files.
    pub edf_level: usize,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 256,
            height: 256,
            spp: 64,
            grid: "380:780:5".into(),
            max_depth: 8,
            exposure_ev: 0.0,
            edf_level: 5,
        }
    }
}

/// Why a scene is wrong.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// I/O.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Not valid scene JSON (unknown field, wrong type, syntax), with its line and column.
    #[error("{path}:{line}:{column}: {message}")]
    Syntax {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What serde says.
        message: String,
    },
    /// A bad reference or value.
    #[error("{path}: field '{field}': {message}")]
    Field {
        /// The file.
        path: String,
        /// The field path, e.g. `shapes[2].material`.
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// A scene with its file's directory, for resolving paths.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedScene {
    /// The scene.
    pub scene: Scene,
    /// The scene file.
    pub path: PathBuf,
}

impl LoadedScene {
    /// A path from the scene, resolved relative to the scene file's directory.
    #[must_use]
    pub fn resolve(&self, p: &str) -> PathBuf {
        let pp = Path::new(p);
        if pp.is_absolute() {
            pp.to_path_buf()
        } else {
            self.path.parent().unwrap_or(Path::new(".")).join(pp)
        }
    }
}

fn is_spectrum_file(s: &str) -> bool {
    !(s.starts_with("cc:")
        || s.starts_with("cie:")
        || crate::spectrum::cie::illuminant(s).is_some()
        || s.ends_with('K') && s[..s.len() - 1].parse::<f64>().is_ok())
}

/// Parses scene JSON text (`path` names the file in errors and anchors relative paths) and
/// checks every reference.
///
/// # Errors
/// See [`SceneError`].
pub fn parse(text: &str, path: &Path) -> Result<LoadedScene, SceneError> {
    let p = path.display().to_string();
    let scene: Scene = serde_json::from_str(text).map_err(|e| SceneError::Syntax {
        path: p.clone(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })?;
    let loaded = LoadedScene {
        scene,
        path: path.to_path_buf(),
    };
    validate(&loaded)?;
    Ok(loaded)
}

/// Reads and validates a scene file.
///
/// # Errors
/// See [`SceneError`].
pub fn read(path: &Path, limits: &Limits) -> Result<LoadedScene, SceneError> {
    let text = super::read_text(path, limits).map_err(|source| SceneError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse(&text, path)
}

fn validate(l: &LoadedScene) -> Result<(), SceneError> {
    let p = l.path.display().to_string();
    let err = |field: String, message: String| SceneError::Field {
        path: p.clone(),
        field,
        message,
    };
    let s = &l.scene;
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !finite(&s.camera.position) || !finite(&s.camera.look_at) || !finite(&s.camera.up) {
        return Err(err("camera".into(), "coordinates must be finite".into()));
    }
    if !(s.camera.fov_deg > 0.0 && s.camera.fov_deg < 180.0) {
        return Err(err(
            "camera.fov_deg".into(),
            format!("{} is not within (0, 180)", s.camera.fov_deg),
        ));
    }
    let file_exists = |field: String, f: &str| -> Result<(), SceneError> {
        let r = l.resolve(f);
        if r.exists() {
            Ok(())
        } else {
            Err(err(field, format!("file {} does not exist", r.display())))
        }
    };
    for (name, m) in &s.materials {
        let field = format!("materials.{name}");
        match m {
            Material::Asset { path } => file_exists(format!("{field}.path"), path)?,
            Material::Table { path, level } => {
                file_exists(format!("{field}.path"), path)?;
                if !(1..=5).contains(level) {
                    return Err(err(
                        format!("{field}.level"),
                        format!("{level} is outside 1 to 5"),
                    ));
                }
            }
            Material::Analytic { spec } => {
                let grid = crate::spectrum::WavelengthGrid::parse(&s.render.grid)
                    .map_err(|e| err("render.grid".into(), e.to_string()))?;
                crate::brdf::AnalyticBrdf::parse(spec, grid)
                    .map_err(|e| err(format!("{field}.spec"), e.to_string()))?;
            }
            Material::Lambertian {
                reflectance: SpectrumRef::Spec(f),
            }
            | Material::Dielectric {
                ior: SpectrumRef::Spec(f),
            } => {
                if is_spectrum_file(f) {
                    file_exists(field.clone(), f.split('#').next().unwrap_or(f))?;
                }
            }
            Material::Lambertian {
                reflectance: SpectrumRef::Constant(v),
            } => {
                if !(0.0..=1.0).contains(v) {
                    return Err(err(
                        format!("{field}.reflectance"),
                        format!("{v} is outside [0, 1]"),
                    ));
                }
            }
            Material::Dielectric {
                ior: SpectrumRef::Constant(v),
            } => {
                if !(v.is_finite() && *v > 0.0) {
                    return Err(err(
                        format!("{field}.ior"),
                        format!("{v} is not a positive index"),
                    ));
                }
            }
        }
    }
    let material = |field: String, m: &str| -> Result<(), SceneError> {
        if s.materials.contains_key(m) {
            Ok(())
        } else {
            Err(err(
                field,
                format!(
                    "no material named '{m}' (defined: {})",
                    s.materials.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            ))
        }
    };
    for (i, sh) in s.shapes.iter().enumerate() {
        let field = format!("shapes[{i}]");
        if let Some(k) = sh.interior()
            && k >= s.media.len()
        {
            return Err(err(
                format!("{field}.interior"),
                format!("medium {k} does not exist ({} media)", s.media.len()),
            ));
        }
        match sh {
            Shape::Sphere {
                radius,
                material: m,
                center,
                ..
            } => {
                if !(radius.is_finite() && *radius > 0.0 && finite(center)) {
                    return Err(err(
                        format!("{field}.radius"),
                        format!("{radius} is not a positive finite radius"),
                    ));
                }
                material(format!("{field}.material"), m)?;
            }
            Shape::Quad {
                material: m,
                edge_u,
                edge_v,
                corner,
            } => {
                let cross = [
                    edge_u[1] * edge_v[2] - edge_u[2] * edge_v[1],
                    edge_u[2] * edge_v[0] - edge_u[0] * edge_v[2],
                    edge_u[0] * edge_v[1] - edge_u[1] * edge_v[0],
                ];
                if !finite(corner) || cross.iter().all(|c| *c == 0.0) {
                    return Err(err(
                        field,
                        "degenerate quad (parallel or zero edges)".into(),
                    ));
                }
                material(format!("{field}.material"), m)?;
            }
            Shape::Box {
                min,
                max,
                material: m,
                ..
            } => {
                if (0..3).any(|k| min[k].partial_cmp(&max[k]) != Some(std::cmp::Ordering::Less)) {
                    return Err(err(field, "min must be below max on every axis".into()));
                }
                material(format!("{field}.material"), m)?;
            }
            Shape::Obj {
                path, material: m, ..
            } => {
                file_exists(format!("{field}.path"), path)?;
                material(format!("{field}.material"), m)?;
            }
        }
    }
    for (i, li) in s.lights.iter().enumerate() {
        let field = format!("lights[{i}]");
        match li {
            Light::Area { shape, .. } => {
                if *shape >= s.shapes.len() {
                    return Err(err(
                        format!("{field}.shape"),
                        format!("shape {shape} does not exist ({} shapes)", s.shapes.len()),
                    ));
                }
            }
            Light::Luminaire {
                ies,
                asset,
                edf_basis,
                ..
            } => {
                match (ies, asset) {
                    (Some(f), None) => file_exists(format!("{field}.ies"), f)?,
                    (None, Some(f)) => file_exists(format!("{field}.asset"), f)?,
                    _ => return Err(err(field, "give exactly one of 'ies' and 'asset'".into())),
                }
                edf_basis
                    .parse::<crate::wavelet::lifting::SphereChoice>()
                    .map_err(|e| err(format!("{field}.edf_basis"), e))?;
            }
        }
    }
    if let Some(k) = s.medium
        && k >= s.media.len()
    {
        return Err(err(
            "medium".into(),
            format!("medium {k} does not exist ({} media)", s.media.len()),
        ));
    }
    for (i, m) in s.media.iter().enumerate() {
        if !(m.sigma_a >= 0.0 && m.sigma_s >= 0.0 && m.sigma_a.is_finite() && m.sigma_s.is_finite())
        {
            return Err(err(
                format!("media[{i}]"),
                "coefficients must be finite and non-negative".into(),
            ));
        }
        match (&m.particles, m.density_per_cm3) {
            (Some(p), Some(n)) => {
                let spec = crate::phase::SpectralMie::parse(p)
                    .map_err(|e| err(format!("media[{i}].particles"), e.to_string()))?;
                spec.validate()
                    .map_err(|e| err(format!("media[{i}].particles"), e))?;
                if !(n.is_finite() && n > 0.0 && n <= 1e12) {
                    return Err(err(
                        format!("media[{i}].density_per_cm3"),
                        format!("{n} is not a density in (0, 1e12] per cm³"),
                    ));
                }
            }
            (Some(_), None) => {
                return Err(err(
                    format!("media[{i}].density_per_cm3"),
                    "required with `particles` (particles per cm³)".into(),
                ));
            }
            (None, Some(_)) => {
                return Err(err(
                    format!("media[{i}].particles"),
                    "`density_per_cm3` is given without `particles`".into(),
                ));
            }
            (None, None) => {}
        }
        if m.phase.ends_with(".wvr") {
            file_exists(format!("media[{i}].phase"), &m.phase)?;
        } else {
            crate::phase::PhaseFunction::parse(&m.phase)
                .map_err(|e| err(format!("media[{i}].phase"), e.to_string()))?;
        }
    }
    let r = &s.render;
    if r.width == 0 || r.height == 0 || r.width > 16384 || r.height > 16384 {
        return Err(err(
            "render".into(),
            format!("resolution {}×{} is outside 1..16384", r.width, r.height),
        ));
    }
    if r.spp == 0 || r.spp > 1 << 20 {
        return Err(err(
            "render.spp".into(),
            format!("{} samples per pixel is outside 1..=1048576", r.spp),
        ));
    }
    if r.max_depth == 0 || r.max_depth > 1024 {
        return Err(err(
            "render.max_depth".into(),
            format!("{} bounces is outside 1..=1024", r.max_depth),
        ));
    }
    if !r.exposure_ev.is_finite() {
        return Err(err(
            "render.exposure_ev".into(),
            format!("{} is not a finite number of stops", r.exposure_ev),
        ));
    }
    let view = [0, 1, 2].map(|k| s.camera.look_at[k] - s.camera.position[k]);
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    if norm(view) <= 0.0 {
        return Err(err(
            "camera.look_at".into(),
            "equals camera.position: the camera looks nowhere".into(),
        ));
    }
    if norm(cross(view, s.camera.up)) <= 1e-9 * norm(view) * norm(s.camera.up) {
        return Err(err(
            "camera.up".into(),
            "is zero or parallel to the view direction (expected a vector across it)".into(),
        ));
    }
    let grid = crate::spectrum::WavelengthGrid::parse(&r.grid)
        .map_err(|e| err("render.grid".into(), e.to_string()))?;
    if grid.len > 4096 {
        return Err(err(
            "render.grid".into(),
            format!("{} wavelengths is more than 4096 for a render", grid.len),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(json: &str) -> Result<LoadedScene, SceneError> {
        parse(json, Path::new("/nonexistent/dir/s.json"))
    }

    const OK: &str = r#"{ "camera": { "position": [0,1,3], "look_at": [0,1,0] },
        "materials": { "w": { "type": "lambertian", "reflectance": 0.7 },
                       "p": { "type": "analytic", "spec": "plastic:ks=0.2:n=50" } },
        "shapes": [ { "type": "sphere", "center": [0,1,0], "radius": 1, "material": "p" },
                    { "type": "quad", "corner": [-1,0,-1], "edge_u": [2,0,0], "edge_v": [0,0,2], "material": "w" } ],
        "lights": [ { "type": "area", "shape": 1, "spd": "D65", "scale": 5 } ],
        "media": [ { "sigma_a": 0.1, "sigma_s": 0.5, "phase": "hg:g=0.7" } ] }"#;

    #[test]
    fn valid_scene_parses_with_defaults() {
        let s = scene(OK).unwrap();
        assert_eq!(s.scene.render, RenderSettings::default());
        assert_eq!(s.scene.camera.fov_deg, 40.0);
        assert_eq!(s.resolve("a.wvr"), PathBuf::from("/nonexistent/dir/a.wvr"));
    }

    #[test]
    fn errors_name_field_and_file() {
        let e = scene(&OK.replace("\"radius\": 1", "\"radius\": 1, \"colour\": 2"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("/nonexistent/dir/s.json:") && e.contains("unknown field `colour`"),
            "{e}"
        );
        let e = scene(&OK.replace("\"material\": \"p\"", "\"material\": \"gold\""))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("field 'shapes[0].material'") && e.contains("no material named 'gold'"),
            "{e}"
        );
        let e = scene(&OK.replace("\"shape\": 1", "\"shape\": 7"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("field 'lights[0].shape'"), "{e}");
        let e = scene(&OK.replace("\"plastic:ks=0.2:n=50\"", "\"plastic:ks=7\""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("materials.p.spec") && e.contains("'ks'"), "{e}");
        let e = scene(&OK.replace("\"hg:g=0.7\"", "\"hg:g=3\""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("media[0].phase"), "{e}");
        let e = scene(&OK.replace(
            "{ \"type\": \"lambertian\", \"reflectance\": 0.7 }",
            "{ \"type\": \"asset\", \"path\": \"missing.wvr\" }",
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("materials.w.path") && e.contains("/nonexistent/dir/missing.wvr"),
            "{e}"
        );
        let e = scene("{ \"camera\": ").unwrap_err().to_string();
        assert!(e.contains(":1:"), "{e}");
    }
}

#[cfg(test)]
mod shipped {
    #[test]
    fn shipped_scenes_validate_and_their_luminaire_reads() {
        let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/scenes"));
        for f in ["cornell_box.json", "ies_room.json"] {
            let s = super::read(&dir.join(f), &super::Limits::default())
                .unwrap_or_else(|e| panic!("{e}"));
            assert!(!s.scene.shapes.is_empty());
        }
        let ies = dir.join("../luminaires/waverad_downlight.ies");
        let (l, lint) = crate::io::ies::read(&ies, &super::Limits::default()).unwrap();
        assert!(lint.is_empty(), "{lint:?}");
        assert!((l.flux_lm() - 1000.0).abs() < 1.0, "{}", l.flux_lm());
    }
}
