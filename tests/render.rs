//! The spectral path tracer: a white furnace with every kind of diffuse material, agreement with
//! Mitsuba 3 on the shipped Cornell box, and wavelet against cosine BRDF sampling.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use waverad::io::scene::LoadedScene;
use waverad::render::scene::Overrides;
use waverad::render::{
    BsdfSampling, MaterialModel, RenderOptions, RenderScene, Renderer, SpectralMode, image_delta_e,
};
use waverad::spectrum::WavelengthGrid;

mod common;
use common::root;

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

/// waverad's render (seed 1, `spp`) of `assets/scenes/SCENE` at the size of the Mitsuba
/// reference `tests/data/mitsuba/REFERENCE`, with that reference: (image, reference, w, h).
fn against_reference(
    scene: &str,
    reference: &str,
    spp: u32,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>, usize, usize) {
    let reference = root().join("tests/data/mitsuba").join(reference);
    let (w, h, rf) = waverad::render::film::read_exr_xyz(&reference).unwrap();
    let mut loaded = waverad::io::scene::read(
        &root().join("assets/scenes").join(scene),
        &Default::default(),
    )
    .unwrap();
    loaded.scene.render.width = w;
    loaded.scene.render.height = h;
    let built = RenderScene::build(&loaded, &Overrides::default()).unwrap();
    let opts = RenderOptions {
        seed: 1,
        ..RenderOptions::default()
    };
    (render(built, opts, spp), rf, w as usize, h as usize)
}

/// Against Mitsuba 3 `scalar_spectral` on the shipped Cornell box at 64² (reference made by
/// tools/mitsuba/reference.py, 24 576 spp; its own noise is about ΔE2000 0.13).
#[test]
fn cornell_box_matches_mitsuba() {
    let (img, rf, _, _) = against_reference("cornell_box.json", "cornell_64.exr", 3072);
    let d = image_delta_e(&img, &rf);
    let ratio = mean_y(&img) / mean_y(&rf);
    println!(
        "Cornell box 64², 3072 spp vs Mitsuba: ΔE2000 mean {:.3} p99 {:.3} max {:.3}; ΔE76 mean {:.3}; Y ratio {ratio:.4}",
        d.mean_2000, d.p99_2000, d.max_2000, d.mean_76
    );
    assert!((ratio - 1.0).abs() < 0.01, "mean luminance ratio {ratio}");
    assert!(d.mean_2000 <= 1.0, "mean ΔE2000 {}", d.mean_2000);
}

/// Wavelet and cosine sampling of a glossy compressed BRDF converge to the same image, and
/// the wavelet hierarchy has the lower per-pixel variance at equal spp (estimated from two
/// independent seeds: Var ≈ ½ E[(a − b)²]).
#[test]
fn wavelet_and_cosine_sampling_agree_and_wavelet_has_less_variance() {
    let grid = WavelengthGrid::parse("380:780:10").unwrap();
    let built = waverad::quantity::pipeline::build_analytic_brdf(
        "ggx:copper:alpha=0.12",
        grid,
        4,
        4,
        "haar",
        waverad::wavelet::Mode::Periodization,
    )
    .unwrap();
    let c = Arc::new(waverad::quantity::pipeline::compress_to(
        &built.table,
        &built.transformed,
        &waverad::quantity::pipeline::default_settings(3),
        Some(built.plan.clone()),
        waverad::quantity::pipeline::CompressionTarget::Ratio(20.0),
    ));
    let make = || {
        waverad::render::preview::material_sphere(
            MaterialModel::compressed(c.clone(), grid),
            grid,
            24,
            18,
        )
        .unwrap()
    };
    let run = |sampling, seed, spp| {
        render(
            make(),
            RenderOptions {
                bsdf_sampling: sampling,
                seed,
                ..RenderOptions::default()
            },
            spp,
        )
    };
    let var = |a: &[[f64; 3]], b: &[[f64; 3]]| {
        a.iter()
            .zip(b)
            .map(|(p, q)| 0.5 * (p[1] - q[1]).powi(2))
            .sum::<f64>()
            / a.len() as f64
    };
    let (w1, w2) = (
        run(BsdfSampling::Wavelet, 1, 64),
        run(BsdfSampling::Wavelet, 2, 64),
    );
    let (c1, c2) = (
        run(BsdfSampling::Cosine, 3, 64),
        run(BsdfSampling::Cosine, 4, 64),
    );
    let (vw, vc) = (var(&w1, &w2), var(&c1, &c2));
    println!(
        "glossy sphere, 64 spp: per-pixel variance of Y wavelet {vw:.3e}, cosine {vc:.3e}, reduction {:.2}×",
        vc / vw
    );
    assert!(vw < vc, "wavelet variance {vw} not below cosine {vc}");
    // Converged images agree (both unbiased estimators of the same integral).
    let wl = run(BsdfSampling::Wavelet, 5, 512);
    let cl = run(BsdfSampling::Cosine, 6, 512);
    let (yw, yc) = (mean_y(&wl), mean_y(&cl));
    println!("glossy sphere, 512 spp: mean Y wavelet {yw:.5}, cosine {yc:.5}");
    assert!((yw / yc - 1.0).abs() < 0.02, "mean Y {yw} vs {yc}");
}

/// `waverad pack` of the IES room renders within mean ΔE2000 0.5 of the original.
#[test]
fn packed_scene_renders_like_the_original() {
    let dir = std::env::temp_dir().join(format!("waverad-pack-{}", std::process::id()));
    let src = root().join("assets/scenes/ies_room.json");
    let report = waverad::render::pack::pack(&src, &dir).unwrap();
    println!("{}", report.text());
    assert!(
        report
            .left_out
            .iter()
            .any(|l| l.contains("EDF directions leave the scene"))
    );
    let load = |p: &Path| {
        let mut l = waverad::io::scene::read(p, &Default::default()).unwrap();
        l.scene.render.width = 48;
        l.scene.render.height = 36;
        RenderScene::build(&l, &Overrides::default()).unwrap()
    };
    let opts = RenderOptions {
        seed: 11,
        ..RenderOptions::default()
    };
    let a = render(load(&src), opts.clone(), 256);
    let b = render(load(&report.scene), opts, 256);
    // Exposure as the scene shows it (13.5 stops): ΔE on the displayed scale.
    let k = 13.5f64.exp2();
    let s = |img: Vec<[f64; 3]>| {
        img.into_iter()
            .map(|p| p.map(|v| v * k))
            .collect::<Vec<_>>()
    };
    let d = image_delta_e(&s(b), &s(a));
    println!(
        "packed vs original: mean ΔE2000 {:.3}, max {:.3}",
        d.mean_2000, d.max_2000
    );
    assert!(d.mean_2000 <= 0.5, "mean ΔE2000 {}", d.mean_2000);
    std::fs::remove_dir_all(&dir).ok();
}

/// The EDF level a render needs grows with the image resolution (a pixel's footprint seen from
/// the luminaire shrinks), and a 320×240 view of the IES room needs the shipped level 5.
#[test]
fn needed_edf_level_follows_the_pixel_footprint() {
    let src = root().join("assets/scenes/ies_room.json");
    let level_at = |w: u32, h: u32| {
        let mut l = waverad::io::scene::read(&src, &Default::default()).unwrap();
        l.scene.render.width = w;
        l.scene.render.height = h;
        let s = RenderScene::build(&l, &Overrides::default()).unwrap();
        let p = match &l.scene.lights[0] {
            waverad::io::scene::Light::Luminaire { position, .. } => (*position).into(),
            _ => unreachable!("the room has a luminaire"),
        };
        waverad::render::pack::needed_edf_level(&s, p)
    };
    let (coarse, fine) = (level_at(16, 12), level_at(320, 240));
    println!("needed EDF level: 16×12 → {coarse}, 320×240 → {fine}");
    assert!(coarse < fine, "{coarse} vs {fine}");
    assert!(fine >= 5);
}

/// Free-flight sampling in a homogeneous medium: an absorbing medium (σa = 2 m⁻¹, σs = 0)
/// inside an index-matched dielectric sphere of radius 0.5 in front of an emitter of
/// radiance 1: the central pixel sees exp(−σa·2r) = e⁻², and an empty sphere (σa = 0) lets
/// everything through.
#[test]
fn absorbing_medium_attenuates_by_beer_lambert() {
    let scene = |sigma_a: f64| {
        parse(&format!(
            r#"{{"camera":{{"position":[0,0,5],"look_at":[0,0,0],"fov_deg":0.2}},
            "materials":{{"glass":{{"type":"dielectric","ior":1.0}},"e":{{"type":"lambertian","reflectance":0.0}}}},
            "shapes":[{{"type":"sphere","center":[0,0,0],"radius":0.5,"material":"glass","interior":0}},
                      {{"type":"quad","corner":[-5,-5,-2],"edge_u":[10,0,0],"edge_v":[0,10,0],"material":"e"}}],
            "lights":[{{"type":"area","shape":1,"spd":"E","scale":0.01}}],
            "media":[{{"sigma_a":{sigma_a},"sigma_s":0.0,"phase":"hg:g=0.0"}}],
            "render":{{"width":2,"height":2,"spp":1,"grid":"380:780:5","max_depth":16}}}}"#
        ))
    };
    let y = |sigma_a: f64| {
        let s = RenderScene::build(&scene(sigma_a), &Overrides::default()).unwrap();
        mean_y(&render(s, RenderOptions::default(), 20_000))
    };
    let (clear, absorbing) = (y(0.0), y(2.0));
    let want = (-2.0f64).exp();
    println!("medium: clear {clear:.5}, absorbing {absorbing:.5} (want {want:.5})");
    assert!((clear - 1.0).abs() < 2e-3, "clear sphere: {clear}");
    assert!(
        (absorbing - want).abs() < 0.01 * want + 3e-3,
        "absorbing: {absorbing} vs {want}"
    );
}

/// The white furnace filled with a scattering fog: a non-absorbing medium leaves a uniform,
/// isotropic radiance field unchanged, whatever its phase function and however σ_s varies
/// with wavelength. Here σ_s is the spectral Mie extinction of water-like spheres (k = 0, so
/// σ_a = 0) at an optical depth of about 2 across the box, plus a grey part, and the phase
/// function is a compressed μ-only asset of the same spheres: the free flights, the phase
/// sampling through the asset's cells, their MIS weights over the path's wavelengths and the
/// medium's next-event estimation must together give Y = 2 (to the asset's own ∫p̃ dΩ ≠ 1,
/// which is within 1e-3 here).
#[test]
fn furnace_filled_with_spectral_fog_stays_white() {
    use waverad::phase::SpectralMie;
    use waverad::quantity::phase_mu::{self, MuTable};
    let particles = "smie:n=1.33:radius=0.5um";
    let mie = SpectralMie::parse(particles).unwrap();
    let grid = WavelengthGrid::parse("380:780:20").unwrap();
    let space =
        waverad::wavelet::line::LineSpace::new(8, "db2", waverad::wavelet::Mode::Periodization)
            .unwrap();
    let table = MuTable::from_mie(&space, grid, &mie.solve(grid).unwrap());
    let plan = waverad::quantity::pipeline::named_spectral_plan(
        "db2",
        waverad::wavelet::Mode::Symmetric,
        grid.len,
        None,
    )
    .unwrap();
    let q = phase_mu::transform(&table, &space);
    let c = phase_mu::compress_to_ratio(&table, &q, &plan, &phase_mu::default_settings(), 8.0);
    let dir = std::env::temp_dir().join(format!("waverad-fog-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let asset = dir.join("fog.wvr");
    let bytes = waverad::quantity::asset::encode_phase_mu(&c, Default::default());
    waverad::quantity::asset::write(&asset, &bytes).unwrap();
    // ⟨C_sca⟩ ≈ 2 µm² here: 10⁶ per cm³ give σ_s ≈ 2 m⁻¹.
    let json = furnace(r#"{"type":"lambertian","reflectance":0.5}"#).replacen(
        r#""render":"#,
        &format!(
            r#""media":[{{"sigma_s":0.3,"particles":"{particles}","density_per_cm3":1e6,"phase":{:?}}}],"medium":0,"render":"#,
            asset.display().to_string()
        ),
        1,
    );
    let scene = RenderScene::build(&parse(&json), &Overrides::default()).unwrap();
    let m = &scene.media[0];
    let waverad::render::scene::MediumPhase::Spectral(sampler) = &m.phase else {
        panic!("the μ-only asset is a spectral phase function")
    };
    for i in 0..scene.grid.len {
        assert!(
            (sampler.integral(i) - 1.0).abs() < 3e-3,
            "{}",
            sampler.integral(i)
        );
    }
    assert!(m.sigma_a.iter().all(|a| *a < 1e-9), "{:?}", m.sigma_a);
    let (lo, hi) = m
        .sigma_s
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), s| (a.min(*s), b.max(*s)));
    assert!(lo > 1.0 && hi > 1.05 * lo, "σ_s from {lo} to {hi}");
    for spectral in [SpectralMode::Hero, SpectralMode::Full] {
        let s = RenderScene::build(&parse(&json), &Overrides::default()).unwrap();
        let img = render(
            s,
            RenderOptions {
                spectral,
                seed: 3,
                ..RenderOptions::default()
            },
            64,
        );
        let y = mean_y(&img);
        println!("fog furnace {spectral:?}: mean Y {y:.5} (expected 2)");
        assert!((y - 2.0).abs() < 0.02 * 2.0, "{spectral:?}: mean Y {y}");
        let (sx, sy, sz) = img
            .iter()
            .fold((0.0, 0.0, 0.0), |a, p| (a.0 + p[0], a.1 + p[1], a.2 + p[2]));
        let x = sx / (sx + sy + sz);
        assert!((x - 1.0 / 3.0).abs() < 3e-3, "{spectral:?}: x {x}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Packing the fog scene keeps its medium (the scene sits in it) with the μ-only phase asset
/// cut from its 10 nm grid to the render grid (5 nm): still μ-only, at the asset's ratio,
/// normalised, and the phase values at the grid wavelengths the two share agree.
#[test]
fn packed_fog_scene_keeps_the_mu_only_phase_on_the_render_grid() {
    use waverad::quantity::asset::{Asset, read};
    let dir = std::env::temp_dir().join(format!("waverad-pack-fog-{}", std::process::id()));
    let src = root().join("assets/scenes/ies_room_fog.json");
    let report = waverad::render::pack::pack(&src, &dir).unwrap();
    println!("{}", report.text());
    assert!(
        report.left_out.iter().any(|l| l.contains("media[0].phase")),
        "{:?}",
        report.left_out
    );
    let packed = waverad::io::scene::read(&report.scene, &Default::default()).unwrap();
    assert_eq!(packed.scene.medium, Some(0));
    let phase = packed.resolve(&packed.scene.media[0].phase);
    let (h, a) = read(&phase, &waverad::io::Limits::for_assets()).unwrap();
    let Asset::PhaseMu(cut) = a else {
        panic!("the packed phase function is μ-only")
    };
    assert_eq!(h.grid.unwrap().step_nm, 5.0);
    let (_, orig) = read(
        &root().join("assets/scenes/fog_phase.wvr"),
        &waverad::io::Limits::for_assets(),
    )
    .unwrap();
    let Asset::PhaseMu(orig) = orig else {
        panic!("μ-only")
    };
    assert!((cut.stats.ratio / orig.stats.ratio - 1.0).abs() < 0.05);
    // At 550 nm (in both grids): the scattered fraction into bands of scattering angle agrees
    // to the two compressions' errors (a single cell of a few µsr, such as the exact
    // backward one, weighs nothing in e(L2) and may be dropped by either).
    let (j_cut, j_orig) = (34, 17);
    let bands = |c: &waverad::quantity::phase_mu::MuPhase, j: usize| {
        let mut b = [0.0f64; 6];
        for (i, w) in c.space.solid_angles().iter().enumerate() {
            let (hi, lo) = c.space.cell_mu(i);
            let theta = (0.5 * (hi + lo)).acos().to_degrees();
            let k = [1.0, 5.0, 20.0, 60.0, 120.0, 181.0]
                .iter()
                .position(|&e| theta < e)
                .unwrap();
            let mut out = vec![0.0; c.grid.len];
            c.cell_into(i, &mut out);
            b[k] += out[j] * w;
        }
        b
    };
    let (a, b) = (bands(&cut, j_cut), bands(&orig, j_orig));
    for k in 0..6 {
        assert!(
            (a[k] - b[k]).abs() <= 0.02 * b[k] + 1e-4,
            "band {k}: {} vs {}",
            a[k],
            b[k]
        );
    }
    let scene = RenderScene::build(&packed, &Overrides::default()).unwrap();
    assert!(matches!(
        scene.media[0].phase,
        waverad::render::scene::MediumPhase::Spectral(_)
    ));
    std::fs::remove_dir_all(&dir).ok();
}

/// Single scattering from a point luminaire in fog by two unbiased estimators: equiangular
/// samples along every segment, and light samples from the free-flight events alone. Their
/// image means agree within their standard errors (each pixel's variance from two
/// independent renders), and equiangular sampling is the less noisy.
#[test]
fn equiangular_and_free_flight_light_sampling_agree_in_fog() {
    let src = root().join("assets/scenes/ies_room_fog.json");
    let mut l = waverad::io::scene::read(&src, &Default::default()).unwrap();
    l.scene.render.width = 48;
    l.scene.render.height = 36;
    let scene = Arc::new(RenderScene::build(&l, &Overrides::default()).unwrap());
    let run = |equiangular: bool, seed: u64| {
        let mut r = Renderer::new(
            scene.clone(),
            RenderOptions {
                seed,
                max_depth: Some(3),
                equiangular,
                ..RenderOptions::default()
            },
        );
        r.pass(64, &AtomicBool::new(false));
        r.film().mean_xyz()
    };
    // (mean Y of both renders, standard error of that mean, mean per-pixel noise variance).
    let stats = |equiangular: bool| {
        let (a, b) = (run(equiangular, 21), run(equiangular, 22));
        let n = a.len() as f64;
        let mean = (mean_y(&a) + mean_y(&b)) / 2.0;
        // Var of one render's pixel ≈ (a − b)²/2; of the two renders' mean, half that.
        let noise: f64 = a
            .iter()
            .zip(&b)
            .map(|(p, q)| (p[1] - q[1]).powi(2) / 2.0)
            .sum::<f64>()
            / n;
        (mean, (noise / 2.0 / n).sqrt(), noise)
    };
    let (ya, sa, na) = stats(true);
    let (yb, sb, nb) = stats(false);
    println!(
        "fog: equiangular mean Y {ya:.5e} ± {sa:.1e} (pixel noise variance {na:.3e}), \
         free flight {yb:.5e} ± {sb:.1e} ({nb:.3e})"
    );
    assert!(
        (ya - yb).abs() < 4.0 * (sa * sa + sb * sb).sqrt(),
        "{ya} ± {sa} vs {yb} ± {sb}"
    );
    assert!(na < nb, "equiangular noise {na} vs free flight {nb}");
}

/// In the fog-filled Cornell box, light sampling (NEE from surfaces and from medium events,
/// MIS against BSDF and phase sampling) and pure path tracing (emitters found by BSDF and
/// phase sampling alone) are two unbiased estimators of one image: their means over each
/// quarter of the image agree within four standard errors (estimated from two seeds each;
/// an estimate from two samples is itself loose, so at least 2 % is allowed).
#[test]
fn fog_light_sampling_and_pure_path_tracing_agree() {
    let src = root().join("assets/scenes/cornell_box_fog.json");
    let mut l = waverad::io::scene::read(&src, &Default::default()).unwrap();
    l.scene.render.width = 32;
    l.scene.render.height = 32;
    assert_light_sampling_agrees_with_pure_path_tracing(&l, 512, "fog");
}

/// Renders the 32 × 32 scene `l` with light sampling at `spp` and by pure path tracing at 4 ×
/// `spp`, two seeds each, and checks their means over each quarter of the image: within four
/// standard errors of each other (from the two seeds; an estimate from two samples is itself
/// loose, so at least 2 % is allowed).
fn assert_light_sampling_agrees_with_pure_path_tracing(l: &LoadedScene, spp: u32, what: &str) {
    let scene = Arc::new(RenderScene::build(l, &Overrides::default()).unwrap());
    let run = |nee: bool, seed: u64| {
        let mut r = Renderer::new(
            scene.clone(),
            RenderOptions {
                seed,
                nee,
                ..RenderOptions::default()
            },
        );
        r.pass(if nee { spp } else { 4 * spp }, &AtomicBool::new(false));
        r.film().mean_xyz()
    };
    let quarters = |img: &[[f64; 3]]| {
        let mut q = [0.0f64; 4];
        for (i, p) in img.iter().enumerate() {
            let (x, y) = (i % 32, i / 32);
            q[(y / 16) * 2 + x / 16] += p[1] / 256.0;
        }
        q
    };
    let (a1, a2) = (quarters(&run(true, 1)), quarters(&run(true, 2)));
    let (b1, b2) = (quarters(&run(false, 1)), quarters(&run(false, 2)));
    for k in 0..4 {
        let (ma, mb) = ((a1[k] + a2[k]) / 2.0, (b1[k] + b2[k]) / 2.0);
        // The mean of two renders differing by d has standard error ≈ |d|/2.
        let se = (((a1[k] - a2[k]) / 2.0).powi(2) + ((b1[k] - b2[k]) / 2.0).powi(2)).sqrt();
        println!(
            "{what}, quarter {k}: NEE {ma:.5} pure {mb:.5} (se {se:.1e}, ratio {:.4})",
            ma / mb
        );
        assert!(
            (ma - mb).abs() < (4.0 * se).max(0.02 * mb),
            "{what}, quarter {k}: {ma} vs {mb}"
        );
    }
}

/// The fog-filled Cornell box against Mitsuba 3 (`volpath`, `scalar_spectral`, the same
/// homogeneous medium around everything: tools/mitsuba/scene.py translates it; reference by
/// tools/mitsuba/reference.py, see tests/data/mitsuba/README.md). Mitsuba's camera rays start
/// at its near clip plane (1 cm by default), which left out about 1 % of attenuation at σ_t =
/// 1 m⁻¹ (the reference was 0.8 % brighter for it); with the plane at 1 µm, waverad at 16,384
/// spp is 0.25 % darker on the mean and within 0.70 % in every 16 × 16 region, about the two
/// renders' noise (two 8192-spp waverad renders differ by 0.84 % in a region). At the 1024 spp
/// a test affords, whose mean is itself 0.4–0.7 % off the converged one, the image mean within
/// 1 % and every region within 4 %: offsets of that size, not one of 0.8 %.
#[test]
fn cornell_fog_matches_mitsuba() {
    assert_medium_matches_mitsuba("cornell_box_fog.json", "cornell_fog_64.exr", "fog");
}

/// The same box in a medium whose phase function is a compressed μ-only asset
/// (`assets/scenes/hazy_phase.wvr`: Nishita's hazy Mie, the same at every wavelength, made by
/// tools/fog_scene.sh) against Mitsuba 3 with that asset as a `tabphase` (tools/mitsuba/scene.py
/// reads it through the waverad Python package; reference by tools/mitsuba/reference.py, see
/// tests/data/mitsuba/README.md). The same tolerances as the Henyey–Greenstein fog above.
#[test]
fn cornell_tabphase_matches_mitsuba() {
    assert_medium_matches_mitsuba(
        "cornell_box_tabphase.json",
        "cornell_tabphase_64.exr",
        "tabphase",
    );
}

/// The same box in a haze whose coefficients vary with wavelength: small absorbing spheres
/// (`smie:n=1.5:k=0.01:median=0.1um:sigma=0.3`, 2·10⁷ per cm³, σ_t from 1.37 m⁻¹ at 380 nm to
/// 0.24 m⁻¹ at 780 nm, albedo 0.90–0.95) with a Henyey–Greenstein g = 0.3 phase function,
/// against Mitsuba 3 with σ_t and the albedo as spectra (tools/mitsuba/scene.py translates
/// `particles` from the core's Mie cross sections, `report phase-spectral --json`).
#[test]
fn cornell_spectral_haze_matches_mitsuba() {
    assert_medium_matches_mitsuba("cornell_box_haze.json", "cornell_haze_64.exr", "haze");
}

/// A medium scene at 1024 spp against its converged Mitsuba reference: the image mean within
/// 1 %, every 16 × 16 region's XYZ within 4 % (the noise of 1024 spp).
fn assert_medium_matches_mitsuba(scene: &str, reference: &str, what: &str) {
    let (img, rf, w, h) = against_reference(scene, reference, 1024);
    let d = image_delta_e(&img, &rf);
    let mut worst = 0.0f64;
    for ry in (0..h).step_by(16) {
        for rx in (0..w).step_by(16) {
            let (mut a, mut b) = ([0.0f64; 3], [0.0f64; 3]);
            for y in ry..(ry + 16).min(h) {
                for x in rx..(rx + 16).min(w) {
                    for c in 0..3 {
                        a[c] += img[y * w + x][c];
                        b[c] += rf[y * w + x][c];
                    }
                }
            }
            for c in 0..3 {
                worst = worst.max((a[c] / b[c] - 1.0).abs());
            }
        }
    }
    let ratio = mean_y(&img) / mean_y(&rf);
    println!(
        "{what} Cornell box 64², 1024 spp vs Mitsuba: ΔE2000 mean {:.3} p99 {:.3}; worst region XYZ {:.2} %; Y ratio {ratio:.4}",
        d.mean_2000,
        d.p99_2000,
        100.0 * worst
    );
    assert!((ratio - 1.0).abs() < 0.01, "mean luminance ratio {ratio}");
    assert!(worst < 0.04, "worst region {worst}");
}

/// A box lit from above through an index-matched sphere of haze (σ_a = 1, σ_s = 1 m⁻¹, HG g
/// = 0.3, radius 0.4 m) hanging between the light and the floor.
fn hazy_sphere_scene(width: u32) -> LoadedScene {
    hazy_scene(
        width,
        r#"{"type":"sphere","center":[0,1,0],"radius":0.4,"material":"glass","interior":0}"#,
    )
}

/// The same with `shape` (an index-matched shape holding medium 0) in place of the sphere.
fn hazy_scene(width: u32, shape: &str) -> LoadedScene {
    parse(&format!(
        r#"{{"camera":{{"position":[0,1.2,3.2],"look_at":[0,0.4,0],"fov_deg":45}},
        "materials":{{"floor":{{"type":"lambertian","reflectance":0.8}},
                      "glass":{{"type":"dielectric","ior":1.0}},
                      "light":{{"type":"lambertian","reflectance":0.0}}}},
        "shapes":[{{"type":"quad","corner":[-2,0,-2],"edge_u":[0,0,4],"edge_v":[4,0,0],"material":"floor"}},
                  {shape},
                  {{"type":"quad","corner":[-0.5,2,-0.5],"edge_u":[1,0,0],"edge_v":[0,0,1],"material":"light"}}],
        "lights":[{{"type":"area","shape":2,"spd":"E","scale":1.0}}],
        "media":[{{"sigma_a":1.0,"sigma_s":1.0,"phase":"hg:g=0.3"}}],
        "render":{{"width":{width},"height":{width},"spp":1,"grid":"380:780:5","max_depth":8}}}}"#
    ))
}

/// A shadow segment through an index-matched sphere of haze: e^{−σ_t·2r} of transmittance
/// along a diameter (σ_t = 2 m⁻¹, 2r = 0.8 m), through its interior alone; e^{−σ_t r}
/// from its centre; and a segment that meets the (Lambertian) floor is blocked.
#[test]
fn shadow_segments_cross_index_matched_interfaces_with_their_media() {
    assert_segments(
        &hazy_sphere_scene(4),
        &[
            // Down the vertical diameter; from the centre out to the light.
            axial()[0],
            axial()[1],
            // Past the sphere, clear of it: nothing on the way.
            ([1.0, 1.9, 0.0], [1.0, 0.1, 0.0], None, Some(1.0)),
            // Through the floor: blocked.
            ([0.0, 1.0, 0.0], [0.0, -1.0, 0.0], Some(0), None),
        ],
    );
}

/// The same through an index-matched box of haze spanning the sphere's extent (x, z ∈
/// [−0.4, 0.4], y ∈ [0.6, 1.4]): e^{−σ_t ℓ} down its vertical axis, from its centre, and
/// across it through two side faces (ℓ = 0.4 of a segment 2.01 m long), clear beside it.
#[test]
fn shadow_segments_cross_an_index_matched_box_with_its_medium() {
    let l = hazy_scene(
        4,
        r#"{"type":"box","min":[-0.4,0.6,-0.4],"max":[0.4,1.4,0.4],"material":"glass","interior":0}"#,
    );
    let across = 0.4 * (4.0f64 + 0.04).sqrt();
    assert_segments(
        &l,
        &[
            axial()[0],
            axial()[1],
            (
                [-1.0, 1.0, 0.1],
                [1.0, 1.2, 0.1],
                None,
                Some((-2.0 * across).exp()),
            ),
            ([1.0, 1.9, 0.0], [1.0, 0.1, 0.0], None, Some(1.0)),
            ([0.0, 1.0, 0.0], [0.0, -1.0, 0.0], Some(0), None),
        ],
    );
}

/// The same through an index-matched octahedron of haze, a mesh (tests/data/meshes/
/// octahedron.obj scaled to circumradius 0.4 about (0, 1, 0)): e^{−σ_t ℓ} down its vertical
/// axis (ℓ = 0.8), from its centre up to the light (0.4), from its centre out through a face
/// along (1, 1, 1)/√3 (0.4/√3), across it at y = 1, z = 0.1 (|x| + 0.1 ≤ 0.4: ℓ = 0.6), and
/// clear beside it.
#[test]
fn shadow_segments_cross_an_index_matched_mesh_with_its_medium() {
    let l = hazy_scene(4, &octahedron_shape("meshes/octahedron.obj"));
    let diagonal = 1.0 / 3f64.sqrt();
    assert_segments(
        &l,
        &[
            axial()[0],
            axial()[1],
            (
                [0.0, 1.0, 0.0],
                [diagonal, 1.0 + diagonal, diagonal],
                Some(0),
                Some((-2.0 * 0.4 / 3f64.sqrt()).exp()),
            ),
            (
                [-1.0, 1.0, 0.1],
                [1.0, 1.0, 0.1],
                None,
                Some((-2.0f64 * 0.6).exp()),
            ),
            ([1.0, 1.9, 0.0], [1.0, 0.1, 0.0], None, Some(1.0)),
        ],
    );
}

/// The octahedron mesh shape of the tests above, holding medium 0, its path relative to
/// tests/data (or absolute).
fn octahedron_shape(path: &str) -> String {
    format!(
        r#"{{"type":"obj","path":"{path}","scale":0.4,"translate":[0,1,0],"material":"glass","interior":0}}"#
    )
}

/// A mesh can hold a medium only when it is closed and wound outward: the same octahedron
/// with a face missing, with every face reversed and with one face reversed is refused, the
/// field and the fault named; without a medium the open one loads.
#[test]
fn a_mesh_holding_a_medium_must_be_closed_and_wound_outward() {
    let text = std::fs::read_to_string(root().join("tests/data/meshes/octahedron.obj")).unwrap();
    let faces: Vec<&str> = text.lines().filter(|l| l.starts_with("f ")).collect();
    let others: Vec<&str> = text.lines().filter(|l| !l.starts_with("f ")).collect();
    let reverse = |f: &str| {
        let mut v: Vec<&str> = f.split_whitespace().skip(1).collect();
        v.reverse();
        format!("f {}", v.join(" "))
    };
    let variants: [(&str, Vec<String>, &str); 3] = [
        (
            "open",
            faces[..7].iter().map(|f| f.to_string()).collect(),
            "one face only",
        ),
        (
            "inward",
            faces.iter().map(|f| reverse(f)).collect(),
            "wound inward",
        ),
        (
            "one_flipped",
            faces
                .iter()
                .enumerate()
                .map(|(i, f)| if i == 3 { reverse(f) } else { f.to_string() })
                .collect(),
            "wound the same way by 2 faces",
        ),
    ];
    let dir = std::env::temp_dir().join(format!("waverad-mesh-media-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, faces, fault) in variants {
        let file = dir.join(format!("{name}.obj"));
        std::fs::write(
            &file,
            format!("{}\n{}\n", others.join("\n"), faces.join("\n")),
        )
        .unwrap();
        let path = file.display().to_string();
        let l = hazy_scene(4, &octahedron_shape(&path));
        let e = RenderScene::build(&l, &Overrides::default())
            .err()
            .unwrap_or_else(|| panic!("the {name} mesh was accepted"))
            .to_string();
        assert!(
            e.contains("shapes[1].interior") && e.contains(&path) && e.contains(fault),
            "{name}: {e}"
        );
        if name == "open" {
            let plain = octahedron_shape(&path).replace(r#","interior":0"#, "");
            RenderScene::build(&hazy_scene(4, &plain), &Overrides::default()).unwrap();
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The two segments every medium-holding shape here is tested with (each spans x, z ∈
/// [−0.4, 0.4], y ∈ [0.6, 1.4] about its vertical axis, σ_t = 2 m⁻¹): straight down that axis
/// from under the light to above the floor (ℓ = 0.8), and from the centre, inside the
/// medium, up to the light (ℓ = 0.4).
fn axial() -> [SegmentCase; 2] {
    [
        (
            [0.0, 1.9, 0.0],
            [0.0, 0.1, 0.0],
            None,
            Some((-2.0f64 * 0.8).exp()),
        ),
        (
            [0.0, 1.0, 0.0],
            [0.0, 2.0, 0.0],
            Some(0),
            Some((-2.0f64 * 0.4).exp()),
        ),
    ]
}

/// Each (a, b, medium, want): the transmittance of the shadow segment from a to b that starts
/// in `medium` is `want` at every path wavelength, to 1e-6, or the segment is blocked (None).
type SegmentCase = ([f64; 3], [f64; 3], Option<usize>, Option<f64>);

fn assert_segments(l: &LoadedScene, cases: &[SegmentCase]) {
    use waverad::render::spectral::SpectralSampler;
    let scene = RenderScene::build(l, &Overrides::default()).unwrap();
    let sampler = SpectralSampler::new(scene.grid, SpectralMode::Hero);
    let mut w = sampler.empty();
    sampler.sample(0.3, &mut w);
    for &(a, b, medium, want) in cases {
        let mut tr = vec![0.0; w.lambda.len()];
        let (pa, pb) = (glam::DVec3::from_array(a), glam::DVec3::from_array(b));
        let clear = scene.transmittance(pa, pb, medium, &w, &mut tr);
        match want {
            None => assert!(!clear, "{a:?} → {b:?} should be blocked"),
            Some(want) => assert!(
                clear && tr.iter().all(|t| (t - want).abs() <= 1e-6 * want),
                "{a:?} → {b:?}: {tr:?} (clear: {clear}) vs {want}"
            ),
        }
    }
}

/// The same scene rendered with light sampling (whose shadow rays now cross the sphere's
/// index-matched surface and its haze, and whose BSDF and phase samples cross it as no
/// bounce, keeping the MIS weights of the vertex before) and by pure path tracing (lights
/// found by BSDF and phase sampling alone): two unbiased estimators of one image, so their
/// means over each quarter agree within four standard errors from two seeds each (at least
/// 2 % allowed, as for the fog box).
#[test]
fn light_sampling_through_an_index_matched_medium_agrees_with_pure_path_tracing() {
    assert_light_sampling_agrees_with_pure_path_tracing(
        &hazy_sphere_scene(32),
        512,
        "index-matched haze",
    );
}

/// The Cornell box with a sphere of haze above the short box (σ_a = 0.5, σ_s = 6 m⁻¹, HG
/// g = 0.5) inside an index-matched surface (a dielectric of index 1), against Mitsuba 3 with
/// the sphere a `null` BSDF holding the medium (tools/mitsuba/scene.py): both renderers cross
/// that surface with paths and shadow rays alike, so the light reaching the haze, the shadow
/// it casts and the glow it scatters are compared. The same tolerances as the fog box.
#[test]
fn cornell_haze_sphere_matches_mitsuba() {
    assert_medium_matches_mitsuba(
        "cornell_box_haze_sphere.json",
        "cornell_haze_sphere_64.exr",
        "haze sphere",
    );
}
