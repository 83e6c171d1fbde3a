//! Small scenes for the inspector's preview: a material on a sphere, a luminaire lighting a
//! room. They are ordinary [`crate::io::scene::Scene`]s built in memory, with the material or
//! EDF being edited supplied through [`Overrides`].

use std::path::PathBuf;
use std::sync::Arc;

use super::material::MaterialModel;
use super::scene::{Overrides, RenderError, RenderScene};
use crate::io::scene::{
    Camera, Light, LoadedScene, Material, RenderSettings, Scene, Shape, SpectrumRef,
};
use crate::quantity::directional::Compressed;
use crate::spectrum::WavelengthGrid;

fn quad(corner: [f64; 3], u: [f64; 3], v: [f64; 3], material: &str) -> Shape {
    Shape::Quad {
        corner,
        edge_u: u,
        edge_v: v,
        material: material.into(),
    }
}

fn settings(grid: WavelengthGrid, width: u32, height: u32) -> RenderSettings {
    RenderSettings {
        width,
        height,
        spp: 16,
        grid: format!("{}:{}:{}", grid.start_nm, grid.end_nm(), grid.step_nm),
        max_depth: 6,
        exposure_ev: 0.0,
        edf_level: 5,
    }
}

fn lambertian(v: f64) -> Material {
    Material::Lambertian {
        reflectance: SpectrumRef::Constant(v),
    }
}

/// A unit sphere of `material` on a grey floor under a D65 area light, seen from the front
/// and slightly above.
///
/// # Errors
/// Never for valid grids; see [`RenderError`].
pub fn material_sphere(
    material: MaterialModel,
    grid: WavelengthGrid,
    width: u32,
    height: u32,
) -> Result<RenderScene, RenderError> {
    let mut materials = std::collections::BTreeMap::new();
    materials.insert("floor".to_string(), lambertian(0.4));
    materials.insert("emitter".to_string(), lambertian(0.0));
    materials.insert("preview".to_string(), lambertian(0.5));
    let scene = Scene {
        camera: Camera {
            position: [0.0, 1.6, 4.2],
            look_at: [0.0, 0.9, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_deg: 35.0,
        },
        materials,
        shapes: vec![
            quad(
                [-6.0, 0.0, 6.0],
                [12.0, 0.0, 0.0],
                [0.0, 0.0, -12.0],
                "floor",
            ),
            Shape::Sphere {
                center: [0.0, 1.0, 0.0],
                radius: 1.0,
                material: "preview".into(),
                interior: None,
            },
            // A 1.5 m square light 4 m up, emitting downwards.
            quad(
                [-0.75, 4.0, -0.75],
                [1.5, 0.0, 0.0],
                [0.0, 0.0, 1.5],
                "emitter",
            ),
        ],
        lights: vec![Light::Area {
            shape: 2,
            spd: "D65".into(),
            scale: 0.08,
        }],
        media: Vec::new(),
        medium: None,
        render: settings(grid, width, height),
    };
    let loaded = LoadedScene {
        scene,
        path: PathBuf::from("<preview>"),
    };
    let mut over = Overrides::default();
    over.materials.insert("preview".into(), Arc::new(material));
    RenderScene::build(&loaded, &over)
}

/// A luminaire with EDF `edf` (on `grid_edf`) hung 2.8 m up in the middle of a 4 × 4 × 3 m
/// room with grey walls, seen from a corner.
///
/// # Errors
/// See [`RenderError`].
pub fn luminaire_room(
    edf: Arc<Compressed<Vec<f64>>>,
    grid_edf: WavelengthGrid,
    grid: WavelengthGrid,
    width: u32,
    height: u32,
) -> Result<RenderScene, RenderError> {
    let mut materials = std::collections::BTreeMap::new();
    materials.insert("wall".to_string(), lambertian(0.6));
    materials.insert("floor".to_string(), lambertian(0.3));
    let scene = Scene {
        camera: Camera {
            position: [2.0, 1.6, 3.9],
            look_at: [2.0, 1.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_deg: 65.0,
        },
        materials,
        shapes: vec![
            quad([0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [0.0, 0.0, 4.0], "floor"),
            quad([0.0, 3.0, 0.0], [0.0, 0.0, 4.0], [4.0, 0.0, 0.0], "wall"),
            quad([0.0, 0.0, 0.0], [0.0, 3.0, 0.0], [4.0, 0.0, 0.0], "wall"),
            quad([0.0, 0.0, 0.0], [0.0, 0.0, 4.0], [0.0, 3.0, 0.0], "wall"),
            quad([4.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 4.0], "wall"),
        ],
        lights: vec![Light::Luminaire {
            ies: None,
            asset: Some("<in memory>".into()),
            spd: "D65".into(),
            edf_basis: "haar".into(),
            position: [2.0, 2.8, 2.0],
            rotation_deg: [0.0, 0.0, 0.0],
            scale: 1.0,
        }],
        media: Vec::new(),
        medium: None,
        render: settings(grid, width, height),
    };
    let loaded = LoadedScene {
        scene,
        path: PathBuf::from("<preview>"),
    };
    let mut over = Overrides::default();
    over.edfs.insert(0, (edf, grid_edf));
    RenderScene::build(&loaded, &over)
}
