//! `waverad pack`: writes only what a scene uses.
//!
//! - Materials no shape uses and media no shape encloses (nor the scene sits in) are dropped
//!   from the scene; the media left are renumbered.
//! - A medium's μ-only phase asset keeps its form (1D angular space × spectra) and is cut to
//!   the render grid: reconstructed, resampled and recompressed at its own ratio.
//! - Spectrum files (reflectances, SPDs, indices) are written cut to the render grid.
//! - BRDF assets are reconstructed, cut to the render grid's wavelengths (when their grid is
//!   wider or finer) and recompressed at their own e(L2); the reflection hemispheres are what
//!   an opaque BRDF stores already.
//! - IES luminaires become EDF assets on the render grid, with the directions their placement
//!   cannot emit into (rays from the luminaire that leave the scene without hitting anything)
//!   set to zero before compression, so their coefficients are not stored.
//!
//! It reports what was left out, the bytes before and after, and the scene load time before
//! and after (the load of an IES luminaire tabulates and compresses its EDF; the packed asset
//! is only decoded).

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;

use super::geometry::Ray;
use super::scene::{RenderError, RenderScene, luminaire_frame};
use crate::io::scene::{Light, Material, Shape, SpectrumRef};
use crate::io::{Limits, write_atomic};
use crate::quantity::directional::{Settings, Tabulated, reconstruct_all, transform};
use crate::quantity::pipeline::{CompressionTarget, best_spectral_plan, compress_to};
use crate::spectrum::WavelengthGrid;
use crate::wavelet::nested::ThresholdMode;

/// A μ-only phase function on another grid: its cells reconstructed, each spectrum read at
/// the grid's wavelengths (linear, constant beyond the asset's range), recompressed with the
/// same bases and thresholds at the asset's own ratio.
fn cut_phase_mu(
    c: &crate::quantity::phase_mu::MuPhase,
    grid: WavelengthGrid,
) -> Result<crate::quantity::phase_mu::MuPhase, PackError> {
    use crate::quantity::phase_mu::{self, MuTable};
    let cells = c
        .reconstruct()
        .into_iter()
        .map(|v| {
            let sp = crate::spectrum::Spectrum::new(c.grid, v);
            (0..grid.len).map(|i| sp.at(grid.wavelength(i))).collect()
        })
        .collect();
    let table = MuTable { grid, cells };
    let plan = crate::quantity::pipeline::named_spectral_plan(
        c.plan.basis_name(),
        c.plan.mode(),
        grid.len,
        None,
    )
    .map_err(|e| PackError::Item(e.to_string()))?;
    let q = phase_mu::transform(&table, &c.space);
    let base = crate::quantity::directional::Settings {
        eps: vec![1.0, 1.0],
        adaptive: c.settings.adaptive,
        mode: c.settings.mode,
    };
    Ok(phase_mu::compress_to_ratio(
        &table,
        &q,
        &plan,
        &base,
        c.stats.ratio.max(1.0),
    ))
}

/// Why packing failed.
#[derive(Debug, thiserror::Error)]
pub enum PackError {
    /// The scene.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The scene file.
    #[error(transparent)]
    Scene(#[from] crate::io::scene::SceneError),
    /// Writing.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A referenced item.
    #[error("{0}")]
    Item(String),
}

/// What packing did.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct PackReport {
    /// Lines saying what was left out.
    pub left_out: Vec<String>,
    /// Files written.
    pub written: Vec<String>,
    /// Bytes of the scene file and every file it references, before.
    pub bytes_before: u64,
    /// Bytes written.
    pub bytes_after: u64,
    /// Seconds to load (build) the scene before packing (best of 3).
    pub load_seconds_before: f64,
    /// Seconds to load the packed scene (best of 3).
    pub load_seconds_after: f64,
    /// The packed scene file.
    pub scene: PathBuf,
}

impl PackReport {
    /// A human-readable summary.
    #[must_use]
    pub fn text(&self) -> String {
        let mut s = String::new();
        for l in &self.left_out {
            s.push_str(&format!("left out: {l}\n"));
        }
        for w in &self.written {
            s.push_str(&format!("wrote {w}\n"));
        }
        s.push_str(&format!(
            "bytes: {} → {} ({:+.1} %)\nload time: {:.3} s → {:.3} s (saved {:.3} s)\npacked scene: {}\n",
            self.bytes_before,
            self.bytes_after,
            100.0 * (self.bytes_after as f64 / self.bytes_before.max(1) as f64 - 1.0),
            self.load_seconds_before,
            self.load_seconds_after,
            self.load_seconds_before - self.load_seconds_after,
            self.scene.display()
        ));
        s
    }
}

fn file_len(p: &Path) -> u64 {
    std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)
}

fn best_load(p: &Path) -> Result<f64, RenderError> {
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        let _ = RenderScene::load(p)?;
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok(best)
}

fn is_builtin_spectrum(s: &str) -> bool {
    s.starts_with("cc:")
        || s.starts_with("cie:")
        || crate::spectrum::cie::illuminant(s).is_some()
        || crate::quantity::edf::SpdChoice::parse(s)
            != crate::quantity::edf::SpdChoice::File(s.into())
}

/// Packs `scene_path` into `out_dir` (created): a scene file of the same name and the assets
/// it uses.
///
/// # Errors
/// See [`PackError`].
pub fn pack(scene_path: &Path, out_dir: &Path) -> Result<PackReport, PackError> {
    let limits = Limits::default();
    let loaded = crate::io::scene::read(scene_path, &limits)?;
    let built = RenderScene::build(&loaded, &Default::default())?;
    let grid = built.grid;
    let io = |p: &Path, source| PackError::Io {
        path: p.display().to_string(),
        source,
    };
    std::fs::create_dir_all(out_dir).map_err(|e| io(out_dir, e))?;
    let mut report = PackReport {
        bytes_before: file_len(scene_path),
        ..PackReport::default()
    };
    let mut scene = loaded.scene.clone();
    // Used materials and media.
    let used: std::collections::BTreeSet<String> = scene
        .shapes
        .iter()
        .map(|s| match s {
            Shape::Sphere { material, .. }
            | Shape::Quad { material, .. }
            | Shape::Box { material, .. }
            | Shape::Obj { material, .. } => material.clone(),
        })
        .collect();
    let unused: Vec<String> = scene
        .materials
        .keys()
        .filter(|k| !used.contains(*k))
        .cloned()
        .collect();
    for k in &unused {
        scene.materials.remove(k);
        report
            .left_out
            .push(format!("material '{k}' (no shape uses it)"));
    }
    let counter = std::cell::Cell::new(0usize);
    let write = |name: &str, bytes: &[u8], report: &mut PackReport| -> Result<String, PackError> {
        let p = out_dir.join(name);
        write_atomic(&p, bytes).map_err(|e| io(&p, e))?;
        report.bytes_after += bytes.len() as u64;
        report
            .written
            .push(format!("{} ({} bytes)", p.display(), bytes.len()));
        Ok(name.to_string())
    };
    // Spectrum files cut to the grid.
    let cut_spectrum = |spec: &str, report: &mut PackReport| -> Result<String, PackError> {
        let path = loaded.resolve(spec.split('#').next().unwrap_or(spec));
        report.bytes_before += file_len(&path);
        let resolved = loaded.resolve(spec).display().to_string();
        let (_, s) = crate::spectrum::load::load_spectrum(&resolved, grid, &limits)
            .map_err(|e| PackError::Item(e.to_string()))?;
        let mut csv = String::from("wavelength_nm,value\n");
        for (i, v) in s.values.iter().enumerate() {
            csv.push_str(&format!("{},{v}\n", grid.wavelength(i)));
        }
        counter.set(counter.get() + 1);
        let stem = Path::new(spec)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| format!("spectrum{}", counter.get()));
        write(
            &format!("{stem}_{}.csv", counter.get()),
            csv.as_bytes(),
            report,
        )
    };
    for (name, m) in scene.materials.iter_mut() {
        match m {
            Material::Lambertian {
                reflectance: SpectrumRef::Spec(s),
            }
            | Material::Dielectric {
                ior: SpectrumRef::Spec(s),
            } if !is_builtin_spectrum(s) => {
                *s = cut_spectrum(s, &mut report)?;
            }
            Material::Asset { path } => {
                let p = loaded.resolve(path);
                report.bytes_before += file_len(&p);
                let (h, a) = crate::quantity::asset::read(&p, &crate::io::Limits::for_assets())
                    .map_err(|e| PackError::Item(e.to_string()))?;
                let crate::quantity::asset::Asset::Spectral(c) = a else {
                    return Err(PackError::Item(format!(
                        "{}: not a spectral BRDF",
                        p.display()
                    )));
                };
                let g = h.grid.unwrap_or(grid);
                let bytes = if g == grid {
                    std::fs::read(&p).map_err(|e| io(&p, e))?
                } else {
                    // Reconstruct, resample every leaf spectrum onto the render grid,
                    // recompress at the asset's own error.
                    let vals = reconstruct_all(&c);
                    let leaves: Vec<Vec<f64>> = vals
                        .chunks_exact(g.len)
                        .map(|v| {
                            (0..grid.len)
                                .map(|i| {
                                    crate::spectrum::Spectrum::new(g, v.to_vec())
                                        .at(grid.wavelength(i))
                                })
                                .collect()
                        })
                        .collect();
                    let t = Tabulated {
                        kind: c.kind,
                        meshes: c.meshes.clone(),
                        leaves,
                    };
                    report.left_out.push(format!(
                        "material '{name}': wavelengths outside {}–{} nm and between its grid samples ({} → {} samples)",
                        grid.start_nm,
                        grid.end_nm(),
                        g.len,
                        grid.len
                    ));
                    let plan =
                        best_spectral_plan(&t).map_err(|e| PackError::Item(e.to_string()))?;
                    let tr = transform(&t);
                    let cc = compress_to(
                        &t,
                        &tr,
                        &c.settings,
                        Some(plan),
                        CompressionTarget::ErrorL2Percent(c.stats.e_l2_percent.max(0.1)),
                    );
                    crate::quantity::asset::encode_directional(&cc, Some(grid), h.metadata.clone())
                };
                counter.set(counter.get() + 1);
                *path = write(
                    &format!("{name}_{}.wvr", counter.get()),
                    &bytes,
                    &mut report,
                )?;
            }
            _ => {}
        }
    }
    // Media: those a shape encloses or the scene sits in, renumbered in first-use order; a
    // μ-only phase asset cut to the render grid.
    let mut keep: Vec<usize> = Vec::new();
    let mut renumber = |k: usize| -> usize {
        keep.iter().position(|&x| x == k).unwrap_or_else(|| {
            keep.push(k);
            keep.len() - 1
        })
    };
    if let Some(k) = scene.medium {
        scene.medium = Some(renumber(k));
    }
    for sh in &mut scene.shapes {
        if let Some(k) = sh.interior_mut() {
            *k = renumber(*k);
        }
    }
    let old_media = std::mem::take(&mut scene.media);
    for (k, _) in old_media.iter().enumerate() {
        if !keep.contains(&k) {
            report.left_out.push(format!(
                "media[{k}] (no shape encloses it and the scene is not in it)"
            ));
        }
    }
    for &k in &keep {
        let mut m = old_media[k].clone();
        if m.phase.ends_with(".wvr") {
            let p = loaded.resolve(&m.phase);
            report.bytes_before += file_len(&p);
            let (h, a) = crate::quantity::asset::read(&p, &crate::io::Limits::for_assets())
                .map_err(|e| PackError::Item(e.to_string()))?;
            let crate::quantity::asset::Asset::PhaseMu(c) = a else {
                return Err(PackError::Item(format!(
                    "{}: not a μ-only phase function",
                    p.display()
                )));
            };
            let bytes = if c.grid == grid {
                std::fs::read(&p).map_err(|e| io(&p, e))?
            } else {
                report.left_out.push(format!(
                    "media[{k}].phase: wavelengths outside {}–{} nm and between its grid samples ({} → {} samples)",
                    grid.start_nm,
                    grid.end_nm(),
                    c.grid.len,
                    grid.len
                ));
                crate::quantity::asset::encode_phase_mu(
                    &cut_phase_mu(&c, grid)?,
                    h.metadata.clone(),
                )
            };
            counter.set(counter.get() + 1);
            m.phase = write(&format!("phase_{}.wvr", counter.get()), &bytes, &mut report)?;
        }
        scene.media.push(m);
    }
    // Lights.
    let edf_level = scene.render.edf_level.min(7);
    for (li, l) in scene.lights.iter_mut().enumerate() {
        match l {
            Light::Area { spd, .. } if !is_builtin_spectrum(spd) => {
                *spd = cut_spectrum(spd, &mut report)?;
            }
            Light::Luminaire {
                ies: Some(ies),
                asset,
                spd,
                edf_basis,
                position,
                rotation_deg,
                ..
            } => {
                let p = loaded.resolve(ies);
                report.bytes_before += file_len(&p);
                let origin = DVec3::from(*position);
                let needed = needed_edf_level(&built, origin);
                let level = edf_level.min(needed);
                report.left_out.push(format!(
                    "lights[{li}]: EDF levels finer than {level} (the scene asks for {edf_level}; from the luminaire, a pixel's footprint needs level {needed})"
                ));
                let b = crate::quantity::edf::build_from_ies(
                    &p,
                    spd,
                    level,
                    grid,
                    "auto",
                    crate::wavelet::Mode::Periodization,
                    None,
                )
                .map_err(|e| PackError::Item(e.to_string()))?;
                let choice: crate::quantity::sphere_basis::SphereChoice =
                    edf_basis.parse().map_err(PackError::Item)?;
                let vertex_values = matches!(
                    choice,
                    crate::quantity::sphere_basis::SphereChoice::Vertex(_)
                )
                .then(|| b.vertex_values());
                let mut table = b.table;
                // Directions that leave the scene: 4×4 stratified rays per leaf triangle.
                let frame = luminaire_frame(*rotation_deg);
                let tris = table.meshes[0].leaf_triangles();
                let mut dropped = 0usize;
                let mut dropped_power = 0.0;
                let total_power: f64 = table
                    .leaves
                    .iter()
                    .zip(table.meshes[0].leaf_areas())
                    .map(|(v, a)| v.iter().sum::<f64>() * a)
                    .sum();
                for (i, t) in tris.iter().enumerate() {
                    let reach = crate::quantity::directional::stratified_points(t, 4)
                        .iter()
                        .any(|d| {
                            let ray = Ray {
                                o: origin,
                                d: (frame * *d).normalize(),
                            };
                            built.intersect(&ray, f64::INFINITY).is_some()
                        });
                    if !reach {
                        dropped += 1;
                        dropped_power +=
                            table.leaves[i].iter().sum::<f64>() * table.meshes[0].leaf_areas()[i];
                        table.leaves[i].iter_mut().for_each(|v| *v = 0.0);
                    }
                }
                report.left_out.push(format!(
                    "lights[{li}]: {dropped} of {} EDF directions leave the scene ({:.2} % of its power)",
                    tris.len(),
                    100.0 * dropped_power / total_power.max(1e-300)
                ));
                let settings = Settings {
                    eps: vec![1.0; 2],
                    adaptive: false,
                    mode: ThresholdMode::Generic,
                };
                let target = CompressionTarget::ErrorL2Percent(1.0);
                let c = match (choice, vertex_values) {
                    (crate::quantity::sphere_basis::SphereChoice::Vertex(v), Some(mut values)) => {
                        // A vertex keeps its value where any table triangle it shares in
                        // reaches the scene (DESIGN §3.2, the table pairing).
                        let space = crate::wavelet::lifting::VertexSpace::shared(level + 1, v);
                        let mut keep = vec![false; space.len()];
                        for (t, leaf) in table.leaves.iter().enumerate() {
                            if leaf.iter().any(|x| *x != 0.0) {
                                for k in space.triangle_support(t) {
                                    keep[k as usize] = true;
                                }
                            }
                        }
                        for (x, k) in values.iter_mut().zip(&keep) {
                            if !k {
                                x.iter_mut().for_each(|v| *v = 0.0);
                            }
                        }
                        let q = crate::quantity::sphere_basis::transform_vertices(values, &space);
                        crate::quantity::sphere_basis::compress_vertex_to(
                            &table,
                            &q,
                            &settings,
                            Some(b.plan),
                            target,
                        )
                    }
                    _ => compress_to(&table, &transform(&table), &settings, Some(b.plan), target),
                };
                let meta = crate::quantity::asset::Metadata {
                    source: p.display().to_string(),
                    ..Default::default()
                };
                let bytes = crate::quantity::asset::encode_directional(&c, Some(grid), meta);
                counter.set(counter.get() + 1);
                let name = write(
                    &format!("luminaire{li}_{}.wvr", counter.get()),
                    &bytes,
                    &mut report,
                )?;
                *asset = Some(name);
                report.left_out.push(format!(
                    "lights[{li}]: the IES file (replaced by its EDF on {} nm, SPD {spd})",
                    grid_label(grid)
                ));
                *l = match l.clone() {
                    Light::Luminaire {
                        asset,
                        spd,
                        position,
                        rotation_deg,
                        scale,
                        ..
                    } => Light::Luminaire {
                        ies: None,
                        asset,
                        spd,
                        edf_basis: "haar".into(),
                        position,
                        rotation_deg,
                        scale,
                    },
                    other => other,
                };
            }
            _ => {}
        }
    }
    // OBJ meshes are copied as they are.
    for s in scene.shapes.iter_mut() {
        if let Shape::Obj { path, .. } = s {
            let p = loaded.resolve(path);
            let bytes = std::fs::read(&p).map_err(|e| io(&p, e))?;
            report.bytes_before += bytes.len() as u64;
            counter.set(counter.get() + 1);
            let stem = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            *path = write(
                &format!("{stem}_{}.obj", counter.get()),
                &bytes,
                &mut report,
            )?;
        }
    }
    let name = scene_path
        .file_name()
        .map_or_else(|| "scene.json".into(), |n| n.to_string_lossy().into_owned());
    let json = serde_json::to_string_pretty(&scene).map_err(|e| PackError::Item(e.to_string()))?;
    write(&name, json.as_bytes(), &mut report)?;
    report.scene = out_dir.join(&name);
    report.load_seconds_before = best_load(scene_path)?;
    report.load_seconds_after = best_load(&report.scene)?;
    Ok(report)
}

/// The finest EDF level a render of `scene` can resolve for a luminaire at `origin`: seen
/// from the luminaire, a camera pixel's footprint on the surface it sees subtends an angle δ
/// (pixel angle × camera distance / luminaire distance); a leaf of level L subtends about
/// sqrt(4π / (8·4^L)). The level is the coarsest whose leaves are no wider than the 10th
/// percentile of δ over every 4th pixel (capped at 7, the deepest level tabulated).
#[must_use]
pub fn needed_edf_level(scene: &RenderScene, origin: DVec3) -> usize {
    let cam = &scene.camera;
    let pixel_angle = 2.0 * cam.tan_half / f64::from(cam.height);
    let mut deltas = Vec::new();
    for y in (0..cam.height).step_by(4) {
        for x in (0..cam.width).step_by(4) {
            let ray = cam.ray(f64::from(x) + 0.5, f64::from(y) + 0.5);
            if let Some(h) = scene.intersect(&ray, f64::INFINITY) {
                let from_light = (h.p - origin).length();
                if from_light > 1e-9 {
                    deltas.push(pixel_angle * h.t / from_light);
                }
            }
        }
    }
    if deltas.is_empty() {
        return 0;
    }
    deltas.sort_by(f64::total_cmp);
    let d = deltas[deltas.len() / 10].max(1e-12);
    let level = ((4.0 * std::f64::consts::PI / (8.0 * d * d)).ln() / 4f64.ln()).ceil();
    level.clamp(0.0, 7.0) as usize
}

fn grid_label(g: WavelengthGrid) -> String {
    format!("{}–{}:{}", g.start_nm, g.end_nm(), g.step_nm)
}
