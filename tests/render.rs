//! The spectral path tracer: a white furnace with every kind of diffuse material, agreement with
//! Mitsuba 3 on the shipped Cornell box, and wavelet against cosine BRDF sampling.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use waverad::io::scene::LoadedScene;
use waverad::render::scene::Overrides;
use waverad::render::{
    BsdfSampling, MaterialModel, RenderOptions, RenderScene, Renderer, SpectralMode, image_delta_e,
};
use waverad::spectrum::WavelengthGrid;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn parse(json: &str) -> LoadedScene {
    waverad::io::scene::parse(json, &root().join("tests/data/inline.json")).unwrap()
}

/// A closed unit cube whose six inward-facing walls all emit radiance 1 (equal-energy
/// spectrum) and reflect with albedo 0.5: the radiance everywhere inside is 1 / (1 − 0.5) = 2,
/// so every pixel has Y = 2.
fn furnace(material: &str) -> String {
    let walls = [
        ([0, 0, 0], [0, 0, 1], [1, 0, 0]),
        ([0, 1, 0], [1, 0, 0], [0, 0, 1]),
        ([0, 0, 0], [0, 1, 0], [0, 0, 1]),
        ([1, 0, 0], [0, 0, 1], [0, 1, 0]),
        ([0, 0, 0], [1, 0, 0], [0, 1, 0]),
        ([0, 0, 1], [0, 1, 0], [1, 0, 0]),
    ];
    let shapes: Vec<String> = walls
        .iter()
        .map(|(c, u, v)| {
            format!(
                r#"{{"type":"quad","corner":{c:?},"edge_u":{u:?},"edge_v":{v:?},"material":"m"}}"#
            )
        })
        .collect();
    let lights: Vec<String> = (0..6)
        .map(|i| format!(r#"{{"type":"area","shape":{i},"spd":"E","scale":0.01}}"#))
        .collect();
    format!(
        r#"{{"camera":{{"position":[0.5,0.5,0.5],"look_at":[0.5,0.5,0.0],"fov_deg":70}},
        "materials":{{"m":{material}}},"shapes":[{}],"lights":[{}],
        "render":{{"width":16,"height":16,"spp":64,"grid":"380:780:5","max_depth":64}}}}"#,
        shapes.join(","),
        lights.join(",")
    )
}

fn render(scene: RenderScene, options: RenderOptions, spp: u32) -> Vec<[f64; 3]> {
    let mut r = Renderer::new(Arc::new(scene), options);
    let cancel = AtomicBool::new(false);
    r.pass(spp, &cancel);
    r.film().mean_xyz()
}

fn mean_y(img: &[[f64; 3]]) -> f64 {
    img.iter().map(|p| p[1]).sum::<f64>() / img.len() as f64
}

#[test]
fn white_furnace_for_every_diffuse_material_and_mode() {
    let grid = WavelengthGrid::parse("380:780:5").unwrap();
    let lambert = parse(&furnace(r#"{"type":"lambertian","reflectance":0.5}"#));
    let analytic = parse(&furnace(
        r#"{"type":"analytic","spec":"lambert:albedo=0.5"}"#,
    ));
    // A compressed Lambertian (kept 1 in 4 coefficients): the albedo is preserved by the
    // validity pass to within its compression error.
    let built = waverad::quantity::pipeline::build_analytic_brdf(
        "lambert:albedo=0.5",
        grid,
        2,
        3,
        "haar",
        waverad::wavelet::Mode::Periodization,
    )
    .unwrap();
    let c = waverad::quantity::pipeline::compress_to(
        &built.table,
        &built.transformed,
        &waverad::quantity::pipeline::default_settings(3),
        Some(built.plan.clone()),
        waverad::quantity::pipeline::CompressionTarget::Ratio(4.0),
    );
    let mut over = Overrides::default();
    over.materials.insert(
        "m".into(),
        Arc::new(MaterialModel::compressed(Arc::new(c), grid)),
    );
    let cases: Vec<(&str, RenderScene, SpectralMode, BsdfSampling, f64)> = vec![
        (
            "lambertian hero",
            RenderScene::build(&lambert, &Overrides::default()).unwrap(),
            SpectralMode::Hero,
            BsdfSampling::Wavelet,
            0.01,
        ),
        (
            "lambertian full",
            RenderScene::build(&lambert, &Overrides::default()).unwrap(),
            SpectralMode::Full,
            BsdfSampling::Wavelet,
            0.01,
        ),
        (
            "analytic lambert, wavelet sampling",
            RenderScene::build(&analytic, &Overrides::default()).unwrap(),
            SpectralMode::Hero,
            BsdfSampling::Wavelet,
            0.01,
        ),
        (
            "analytic lambert, cosine sampling",
            RenderScene::build(&analytic, &Overrides::default()).unwrap(),
            SpectralMode::Hero,
            BsdfSampling::Cosine,
            0.01,
        ),
        (
            "compressed lambert, wavelet sampling",
            RenderScene::build(&lambert, &over).unwrap(),
            SpectralMode::Hero,
            BsdfSampling::Wavelet,
            0.03,
        ),
    ];
    for (name, scene, spectral, sampling, tol) in cases {
        let img = render(
            scene,
            RenderOptions {
                spectral,
                bsdf_sampling: sampling,
                seed: 7,
                ..RenderOptions::default()
            },
            64,
        );
        let y = mean_y(&img);
        println!("furnace {name}: mean Y {y:.5} (expected 2)");
        assert!(
            (y - 2.0).abs() < tol * 2.0,
            "{name}: mean Y {y}, expected 2"
        );
        // Chromaticity of equal energy: x = y = 1/3.
        let (sx, sy, sz) = img
            .iter()
            .fold((0.0, 0.0, 0.0), |a, p| (a.0 + p[0], a.1 + p[1], a.2 + p[2]));
        let x = sx / (sx + sy + sz);
        assert!((x - 1.0 / 3.0).abs() < 3e-3, "{name}: x {x}");
    }
}

/// Against Mitsuba 3 `scalar_spectral` on the shipped Cornell box at 64² (reference made by
/// tools/mitsuba/reference.py, 24 576 spp; its own noise is about ΔE2000 0.13).
#[test]
fn cornell_box_matches_mitsuba() {
    let reference = root().join("tests/data/mitsuba/cornell_64.exr");
    let (w, h, rf) = waverad::render::film::read_exr_xyz(&reference).unwrap();
    let mut loaded = waverad::io::scene::read(
        &root().join("assets/scenes/cornell_box.json"),
        &Default::default(),
    )
    .unwrap();
    loaded.scene.render.width = w;
    loaded.scene.render.height = h;
    let scene = RenderScene::build(&loaded, &Overrides::default()).unwrap();
    let img = render(
        scene,
        RenderOptions {
            seed: 1,
            ..RenderOptions::default()
        },
        3072,
    );
    let d = image_delta_e(&img, &rf);
    let ratio = mean_y(&img) / mean_y(&rf);
    println!(
        "Cornell box 64², 3072 spp vs Mitsuba: ΔE2000 mean {:.3} p99 {:.3} max {:.3}; ΔE76 mean {:.3}; Y ratio {ratio:.4}",
        d.mean_2000, d.p99_2000, d.max_2000, d.mean_76
    );
    assert!((ratio - 1.0).abs() < 0.01, "mean luminance ratio {ratio}");
    assert!(d.mean_2000 <= 1.0, "mean ΔE2000 {}", d.mean_2000);
}
