//! The photon map against brute force: the kd-tree's k nearest against an O(N) scan of the
//! stored positions, the dense (0 %) estimate against a naive gather of the full f64 spectra,
//! the sparse estimate against the Parseval bound of what compression and quantisation
//! changed, the kept coefficients against the library's own thresholding, and the bytes per
//! photon against issue 15's budget.

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use waverad::render::photon::{
    GatherQuery, GatherScratch, PhotonBatch, PhotonError, PhotonMap, Selection,
    SpectralCompression, VolumePhase,
};
use waverad::wavelet::{Target, compress};

const N: usize = 81;

/// A smooth positive spectrum: a Gaussian bump on a sloped pedestal.
fn spectrum(rng: &mut Pcg64) -> Vec<f64> {
    let peak = rng.random_range(0.0..N as f64);
    let width = rng.random_range(4.0..40.0);
    let (a, b, c) = (
        rng.random_range(0.0..3.0),
        rng.random_range(0.2..1.0),
        rng.random_range(-0.2..0.2),
    );
    (0..N)
        .map(|i| {
            let x = (i as f64 - peak) / width;
            a * (-0.5 * x * x).exp() + b + c * i as f64 / N as f64
        })
        .collect()
}

/// Photons on two perpendicular unit squares (floor y = 0 lit from above, wall z = 0 lit from
/// +z), so that the normal test matters near their shared edge.
fn batch(seed: u64, count: usize) -> PhotonBatch {
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut b = PhotonBatch::new(N);
    for i in 0..count {
        let (u, v): (f64, f64) = (rng.random(), rng.random());
        let (p, n) = if i % 2 == 0 {
            (DVec3::new(u, 0.0, v), DVec3::Y)
        } else {
            (DVec3::new(u, v, 0.0), DVec3::Z)
        };
        let t = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        // A direction in the lit hemisphere.
        let wi = (n * 1.05 + t.reject_from(n)).normalize();
        b.push(p, wi, &spectrum(&mut rng)).unwrap();
    }
    b
}

/// Slots of the k nearest photons of `map` by a full scan of its stored positions (ties by
/// slot), with squared distances in m².
fn brute_k_nearest(map: &PhotonMap, q: DVec3, k: usize) -> Vec<(usize, f32)> {
    let q = q.as_vec3();
    let mut all: Vec<(usize, f32)> = (0..map.len())
        .map(|s| (s, map.position(s).distance_squared(q)))
        .collect();
    all.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
    all.truncate(k);
    all
}

fn queries(seed: u64, count: usize) -> Vec<GatherQuery> {
    let mut rng = Pcg64::seed_from_u64(seed);
    (0..count)
        .map(|i| {
            let (u, v): (f64, f64) = (rng.random(), rng.random());
            let (position, normal) = if i % 2 == 0 {
                (DVec3::new(u, 0.0, v), DVec3::Y)
            } else {
                (DVec3::new(u, v * 0.1, 0.0), DVec3::Z)
            };
            GatherQuery {
                position,
                normal: Some(normal),
                k: [1, 7, 50, 500][i % 4],
            }
        })
        .collect()
}

#[test]
fn k_nearest_equals_brute_force() {
    let b = batch(1, 20_000);
    let (map, order) =
        PhotonMap::build_with_order(&b, &SpectralCompression::at_ratio(0.0)).unwrap();
    // The stored positions are the batch's to half a step of the 16-bit grid.
    for (s, &i) in order.iter().enumerate() {
        let e = (map.position(s) - b.position(i as usize))
            .abs()
            .max_element();
        assert!(e <= 0.5 * map.position_step() * 1.001 + 1e-7, "{e}");
    }
    for q in queries(2, 200) {
        let mut got = map.k_nearest(q.position, q.k);
        got.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
        let want = brute_k_nearest(&map, q.position, q.k);
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(&want) {
            // Same distances in the same order (the tree computes them in grid units, the
            // scan in metres: f32 rounding apart); the same photons except for ties.
            // f32 differences of metre-sized coordinates: 1e-9 m² absolute at millimetres.
            let tol = 1e-5 * w.1 + 1e-9;
            assert!((g.1 - w.1).abs() <= tol, "{g:?} vs {w:?}");
        }
    }
}

#[test]
fn dense_estimate_equals_a_naive_gather() {
    let b = batch(3, 20_000);
    let (map, order) =
        PhotonMap::build_with_order(&b, &SpectralCompression::at_ratio(0.0)).unwrap();
    assert_eq!(map.kept_per_photon(), N);
    let mut scratch = GatherScratch::new();
    let mut est = vec![0.0; N];
    for q in queries(4, 200) {
        let stats = map.gather_with_scratch(&q, &mut scratch, &mut est).unwrap();
        // Naive: the k nearest by scan, those in front of the normal, f64 spectra summed,
        // divided by the disk area of the k-th distance.
        let near = brute_k_nearest(&map, q.position, q.k);
        let r2 = near.iter().fold(0.0f32, |m, x| m.max(x.1)) as f64;
        let n = q.normal.unwrap();
        let mut want = vec![0.0; N];
        let mut used = 0;
        for &(s, _) in &near {
            // The normal test on the stored (2-byte) direction.
            let i = order[s] as usize;
            if map.wi(s).as_dvec3().dot(n) > 0.0 {
                used += 1;
                for (w, p) in want.iter_mut().zip(b.power(i)) {
                    *w += p;
                }
            }
        }
        assert_eq!(stats.used, used);
        // The radius in metres of the scan against the tree's in grid units.
        assert!((stats.radius_sq - r2).abs() <= 1e-5 * r2 + 1e-9);
        for (e, w) in est.iter().zip(&want) {
            // f32 samples, over the map's disk.
            let w = w / (std::f64::consts::PI * stats.radius_sq);
            assert!((e - w).abs() <= 1e-5 * w.abs().max(1e-9), "{e} vs {w}");
        }
    }
    assert_eq!(scratch.timing.queries, 200);
}

#[test]
fn compression_keeps_exactly_the_requested_fraction() {
    let b = batch(5, 3000);
    for ratio in [0.0, 50.0, 90.0, 95.0, 99.0] {
        // Keeping the largest (the unbiased default samples them; its own test is in
        // render/photon.rs).
        let c = SpectralCompression {
            selection: Selection::Largest,
            ..SpectralCompression::at_ratio(ratio)
        };
        let (map, order) = PhotonMap::build_with_order(&b, &c).unwrap();
        let kept = ((N as f64) * (1.0 - ratio / 100.0)).round().max(1.0) as usize;
        assert_eq!(map.kept_per_photon(), kept, "{ratio}%");
        assert!((map.kept_fraction() - kept as f64 / N as f64).abs() < 1e-15);
        let Some(plan) = map.plan() else {
            assert_eq!(ratio, 0.0);
            assert_eq!(map.memory().spectra_bytes, b.len() * N * 4);
            continue;
        };
        // The same coefficients as the library's own thresholding of the same spectrum, to
        // the codec's rounding.
        let codec = map.codec().unwrap();
        let (rel, floor) = (codec.max_relative_error(), codec.floor());
        for s in (0..b.len()).step_by(97) {
            let i = order[s] as usize;
            let reference = compress(plan, b.power(i), Target::Keep(kept));
            let got = map.coefficients(s);
            assert_eq!(got.len(), reference.kept.len());
            for (&(j, v), &(gj, gv)) in reference.kept.iter().zip(&got) {
                assert_eq!(gj, j as usize, "{ratio}% photon {i}");
                let gv = f64::from(gv);
                assert!(
                    (gv - v).abs() <= rel * v.abs() + floor,
                    "{ratio}% photon {i}: {gv} vs {v}"
                );
            }
        }
        // One 16-bit code per kept coefficient (86 coefficients for 81 samples: 7 index
        // bits), and a 2-byte direction.
        assert_eq!(map.memory().spectra_bytes, b.len() * kept * 2);
        assert_eq!(map.memory().record_bytes, b.len() * 2);
    }
}

#[test]
fn sparse_estimate_error_is_within_the_dropped_energy() {
    // Triangle inequality and Parseval (orthonormal on the padded signal, then truncation):
    // ‖E_sparse − E_full‖₂ ≤ Σ_p ‖dropped_p‖₂ / (π r²), before the clamp at zero (which only
    // moves the estimate towards the non-negative full one).
    let b = batch(6, 20_000);
    let dense = PhotonMap::build(&b, &SpectralCompression::at_ratio(0.0)).unwrap();
    let mut scratch = GatherScratch::new();
    let (mut e_dense, mut e_sparse) = (vec![0.0; N], vec![0.0; N]);
    for ratio in [90.0, 95.0] {
        let (sparse, order) =
            PhotonMap::build_with_order(&b, &SpectralCompression::at_ratio(ratio)).unwrap();
        let plan = sparse.plan().unwrap().clone();
        let mut worst_share = 0.0f64;
        for q in queries(7, 60) {
            let sd = dense
                .gather_with_scratch(&q, &mut scratch, &mut e_dense)
                .unwrap();
            let ss = sparse
                .gather_with_scratch(&q, &mut scratch, &mut e_sparse)
                .unwrap();
            assert_eq!(sd, ss);
            let n = q.normal.unwrap();
            let mut dropped = 0.0;
            for (s, _) in sparse.k_nearest(q.position, q.k) {
                if sparse.wi(s).as_dvec3().dot(n) <= 0.0 {
                    continue;
                }
                // What the map changed in this photon's coefficients: the dropped ones and
                // the rounding of the kept ones.
                let mut diff = plan.analyze(b.power(order[s] as usize));
                for (j, v) in sparse.coefficients(s) {
                    diff[j] -= f64::from(v);
                }
                dropped += diff.iter().map(|c| c * c).sum::<f64>().sqrt();
            }
            let bound = dropped / (std::f64::consts::PI * sd.radius_sq);
            let err = e_dense
                .iter()
                .zip(&e_sparse)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt();
            let norm = e_dense.iter().map(|a| a * a).sum::<f64>().sqrt();
            assert!(
                err <= bound * (1.0 + 1e-6) + 1e-6 * norm,
                "{ratio}%: {err} > {bound}"
            );
            worst_share = worst_share.max(err / norm);
        }
        println!("{ratio}%: worst relative L2 error of an estimate {worst_share:.2e}");
    }
}

/// Issue 15's budget on a 10 nm grid (41 samples): at 90 % a photon takes about 16 bytes
/// (6 of position, 2 of direction, 4 coefficient codes of 2, the tree's split axes), at least
/// 8× (and the stretch, 10×) less than the dense reference of f32 positions, 4-byte
/// directions and 41 f32 samples.
#[test]
fn the_map_at_90_percent_fits_the_budget() {
    let mut rng = Pcg64::seed_from_u64(9);
    let mut b = PhotonBatch::new(41);
    for _ in 0..100_000 {
        let p = DVec3::new(rng.random(), rng.random(), 0.0) * 5.5;
        let s: Vec<f64> = (0..41)
            .map(|k| 1.0 + 0.5 * (k as f64 * 0.2).sin())
            .collect();
        b.push(p, DVec3::Z, &s).unwrap();
    }
    let map = PhotonMap::build(&b, &SpectralCompression::at_ratio(90.0)).unwrap();
    assert_eq!(map.kept_per_photon(), 4);
    let m = map.memory();
    let per_photon = m.total() as f64 / b.len() as f64;
    let reference = waverad::render::photon::MemoryUse::dense_reference(b.len(), 41);
    assert_eq!(reference, b.len() * 180);
    let ratio = reference as f64 / m.total() as f64;
    println!("{per_photon:.2} bytes per photon, {ratio:.2}× less than the dense reference");
    assert!(
        (16.0..16.5).contains(&per_photon),
        "{per_photon} bytes per photon"
    );
    assert!(ratio >= 10.0, "{ratio}");
    // The dense map over the same tree stores f32 samples.
    let dense = PhotonMap::build(&b, &SpectralCompression::at_ratio(0.0)).unwrap();
    assert_eq!(dense.memory().spectra_bytes, b.len() * 41 * 4);
}

#[test]
fn bad_input_is_refused_with_a_clear_error() {
    let b = batch(8, 10);
    for r in [-1.0, 100.0, f64::NAN] {
        let err = PhotonMap::build(&b, &SpectralCompression::at_ratio(r)).unwrap_err();
        assert!(matches!(err, PhotonError::BadRatio(_)), "{err}");
    }
    let c = SpectralCompression {
        basis: "nope".into(),
        ..SpectralCompression::default()
    };
    assert!(
        PhotonMap::build(&b, &c)
            .unwrap_err()
            .to_string()
            .contains("nope")
    );
    let mut b = PhotonBatch::new(N);
    let err = b.push(DVec3::ZERO, DVec3::Z, &[1.0; 3]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "photon spectrum has 3 samples, the map's grid has 81"
    );
    let mut bad = vec![1.0; N];
    bad[4] = f64::INFINITY;
    let err = b.push(DVec3::ZERO, DVec3::Z, &bad).unwrap_err();
    assert_eq!(err.to_string(), "photon 0: non-finite power");
    // Finite in f64 but past f32's range: refused, not an infinity in the tree.
    let err = b
        .push(DVec3::new(1e39, 0.0, 0.0), DVec3::Z, &[1.0; N])
        .unwrap_err();
    assert_eq!(err.to_string(), "photon 0: non-finite position");
    // An empty map estimates nothing.
    let map = PhotonMap::build(&b, &SpectralCompression::default()).unwrap();
    let q = GatherQuery {
        position: DVec3::ZERO,
        normal: None,
        k: 5,
    };
    let mut out = vec![1.0; N];
    assert!(
        map.gather_with_scratch(&q, &mut GatherScratch::new(), &mut out)
            .is_none()
    );
    assert!(out.iter().all(|&v| v == 0.0));
}

/// The volume estimate against a brute-force sum over the same k nearest photons
/// (`Σ p(wi·view) Φ / (4/3 π r³)` over the stored positions, directions and f64 spectra), dense
/// and at 90 %, with a grey Henyey–Greenstein weight and with the same weight given per sample
/// (the spectral path must agree with the grey one), and against the density it estimates:
/// photons of power Φ₀ spread uniformly over a unit cube give N Φ₀ p̄ per unit volume.
#[test]
fn volume_estimate_matches_brute_force_and_the_photon_density() {
    let mut rng = Pcg64::seed_from_u64(41);
    let count = 60_000;
    let mut b = PhotonBatch::new(N);
    let flat: Vec<f64> = (0..N).map(|i| 1.0 + 0.5 * (i as f64 / N as f64)).collect();
    for _ in 0..count {
        let p = DVec3::new(rng.random(), rng.random(), rng.random());
        // Uniform directions.
        let z: f64 = rng.random_range(-1.0..1.0);
        let phi = rng.random_range(0.0..std::f64::consts::TAU);
        let r = (1.0 - z * z).sqrt();
        let wi = DVec3::new(r * phi.cos(), r * phi.sin(), z);
        b.push(p, wi, &flat).unwrap();
    }
    let g = 0.6;
    let hg = |mu: f64| {
        (1.0 - g * g) / (4.0 * std::f64::consts::PI * (1.0 + g * g - 2.0 * g * mu).powf(1.5))
    };
    let view = DVec3::new(0.3, -0.4, 0.5).normalize();
    let centre = DVec3::splat(0.5);
    let k = 400;
    for ratio in [0.0, 90.0] {
        let map = PhotonMap::build(&b, &SpectralCompression::at_ratio(ratio)).unwrap();
        let mut scratch = GatherScratch::new();
        let (mut grey, mut spectral) = (vec![0.0; N], vec![0.0; N]);
        let st = map
            .gather_volume_with_scratch(
                centre,
                view,
                k,
                VolumePhase::Grey(&hg),
                &mut scratch,
                &mut grey,
            )
            .unwrap();
        let per_sample = |mu: f64, out: &mut [f64]| out.fill(hg(mu));
        map.gather_volume_with_scratch(
            centre,
            view,
            k,
            VolumePhase::Spectral(&per_sample),
            &mut scratch,
            &mut spectral,
        )
        .unwrap();
        // Brute force over the same photons, from what the map stores.
        let mut want = vec![0.0; N];
        let mut spec = vec![0.0; N];
        for (s, _) in map.k_nearest(centre, k) {
            map.spectrum_into(s, &mut spec);
            let w = hg(f64::from(map.wi(s).dot(view.as_vec3())));
            for (o, v) in want.iter_mut().zip(&spec) {
                *o += w * v;
            }
        }
        let volume = 4.0 / 3.0 * std::f64::consts::PI * st.radius_sq.powf(1.5);
        assert_eq!(st.used, k);
        for i in 0..N {
            let w = (want[i] / volume).max(0.0);
            assert!(
                (grey[i] - w).abs() <= 1e-4 * w,
                "{ratio} %, sample {i}: {} vs {w}",
                grey[i]
            );
            assert!(
                (spectral[i] - grey[i]).abs() <= 1e-4 * w,
                "{ratio} %, sample {i}: spectral {} vs grey {}",
                spectral[i],
                grey[i]
            );
        }
        // The density: N Φ₀ times the mean of p over uniform directions, 1/(4π); k = 400 has
        // a relative standard deviation of about 1/√400 = 5 %.
        for i in [0, N / 2, N - 1] {
            let density = count as f64 * flat[i] / (4.0 * std::f64::consts::PI);
            assert!(
                (grey[i] / density - 1.0).abs() < 0.2,
                "{ratio} %, sample {i}: {} vs {density}",
                grey[i]
            );
        }
    }
}

mod scenes {
    use super::*;
    use waverad::render::RenderScene;
    use waverad::render::photon::{
        DirectLighting, PhotonMaps, PhotonOptions, ratio_report, render_with_map, trace_photons,
    };
    use waverad::render::scene::LightModel;

    /// A 4 m × 4 m grey floor under a 0.1 m × 0.1 m D65 emitter facing down from 1 m.
    fn floor_scene() -> RenderScene {
        let json = r#"{
          "camera": { "position": [0, 3, 3], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_deg": 40 },
          "materials": {
            "floor": { "type": "lambertian", "reflectance": 0.5 },
            "light": { "type": "lambertian", "reflectance": 0.0 }
          },
          "shapes": [
            { "type": "quad", "corner": [-2, 0, -2], "edge_u": [0, 0, 4], "edge_v": [4, 0, 0], "material": "floor" },
            { "type": "quad", "corner": [-0.05, 1, -0.05], "edge_u": [0.1, 0, 0], "edge_v": [0, 0, 0.1], "material": "light" }
          ],
          "lights": [ { "type": "area", "shape": 1, "spd": "D65", "scale": 1.0 } ],
          "render": { "width": 24, "height": 16, "spp": 1, "grid": "380:780:5", "max_depth": 3 }
        }"#;
        let dir = std::env::temp_dir().join(format!("waverad-photon-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("floor.json");
        std::fs::write(&path, json).unwrap();
        let scene = RenderScene::load(&path).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        scene
    }

    #[test]
    fn photon_irradiance_matches_the_small_source_formula() {
        // E(λ) at a floor point = L(λ) · A · cos θ_light · cos θ_floor / d² for a source
        // small against d (the 0.1 m square at 1 m: < 0.5 % off). Direct photons only
        // (PhotonMap direct lighting, max depth 3 = one photon segment stored).
        let scene = floor_scene();
        let LightModel::Area { radiance, area, .. } = &scene.lights[0] else {
            panic!("area light expected");
        };
        assert!((area - 0.01).abs() < 1e-12);
        let options = PhotonOptions {
            photons: 400_000,
            direct: DirectLighting::PhotonMap,
            ..PhotonOptions::default()
        };
        let batch = trace_photons(&scene, &options).unwrap().surface;
        let dense = PhotonMap::build(&batch, &SpectralCompression::at_ratio(0.0)).unwrap();
        let sparse = PhotonMap::build(&batch, &SpectralCompression::at_ratio(90.0)).unwrap();
        let mut scratch = GatherScratch::new();
        let (mut e, mut e90) = (vec![0.0; N], vec![0.0; N]);
        for x in [0.0, 0.3, 0.6] {
            let p = DVec3::new(x, 0.0, 0.1);
            let q = GatherQuery {
                position: p,
                normal: Some(DVec3::Y),
                k: 500,
            };
            dense.gather_with_scratch(&q, &mut scratch, &mut e).unwrap();
            sparse
                .gather_with_scratch(&q, &mut scratch, &mut e90)
                .unwrap();
            let d = DVec3::new(0.0, 1.0, 0.0) - p;
            let cos = d.y / d.length();
            let g = area * cos * cos / d.length_squared();
            let want: f64 = radiance.iter().map(|l| l * g).sum();
            let got: f64 = e.iter().sum();
            let got90: f64 = e90.iter().sum();
            // k = 500: a relative standard deviation of 1/√500 ≈ 4.5 %.
            assert!((got / want - 1.0).abs() < 0.15, "x = {x}: {got} vs {want}");
            assert!(
                (got90 / got - 1.0).abs() < 0.01,
                "x = {x}: 90 % {got90} vs {got}"
            );
        }
    }

    #[test]
    fn ratio_report_compares_each_rate_with_the_uncompressed_render() {
        let mut scene = RenderScene::load("assets/scenes/cornell_box.json".as_ref()).unwrap();
        scene.camera.width = 24;
        scene.camera.height = 24;
        let options = PhotonOptions {
            photons: 20_000,
            k: 50,
            spp: 1,
            ..PhotonOptions::default()
        };
        let rows = ratio_report(&scene, &options, &[0.0, 90.0, 95.0]).unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[0].mean_de2000, 0.0);
        assert_eq!(rows[0].max_de76, 0.0);
        assert_eq!(rows[0].kept_per_photon, N);
        assert_eq!((rows[1].kept_per_photon, rows[2].kept_per_photon), (8, 4));
        assert!(rows[0].memory_bytes > rows[1].memory_bytes);
        assert!(rows[1].memory_bytes > rows[2].memory_bytes);
        for r in &rows {
            assert_eq!(r.per_pixel_de2000.len(), 24 * 24);
            assert!(r.mean_de2000 <= r.max_de2000 && r.max_de2000.is_finite());
            assert_eq!(r.photons_stored, rows[0].photons_stored);
            assert!(r.gathers > 0 && r.gather_seconds > 0.0);
        }
        // The 0 % render lights the box (the light itself is seen directly, the walls by
        // next-event estimation and the map).
        let y: f64 = rows[0].xyz.iter().map(|p| p[1]).sum::<f64>() / rows[0].xyz.len() as f64;
        assert!(y > 0.01, "mean Y {y}");
        assert!(ratio_report(&scene, &options, &[100.0]).is_err());
        // The same camera paths with the same map give the same image.
        let photons = trace_photons(&scene, &options).unwrap();
        assert!(photons.volume.is_empty(), "no medium, no volume photons");
        let maps = PhotonMaps::build(&photons, &SpectralCompression::at_ratio(0.0)).unwrap();
        let cancel = std::sync::atomic::AtomicBool::new(false);
        let image = render_with_map(&scene, &maps, &options, &cancel);
        assert_eq!(image.xyz, rows[0].xyz);
    }

    /// Photon mapping in a medium against Mitsuba 3: the fog-filled Cornell box (σ_s = 0.9,
    /// σ_a = 0.1 m⁻¹, HG g = 0.5) and its `volpath` reference (tests/data/mitsuba). Photons
    /// are stored at scattering events in the fog as well as on the walls; camera paths end at
    /// their first medium point with a light sample, a phase sample (MIS) and the volume
    /// estimate. At 800,000 photons, k = 200 and 512 spp the image mean is 0.8 % below
    /// Mitsuba's and every 16 × 16 region within 1.8 % (mean ΔE2000 0.76; DESIGN §5). Here, at
    /// what a test affords, the blur of the estimate and the noise are larger: the mean within
    /// 4 % and every region within 10 %. Ignoring the fog, or the volume photons (a large
    /// part of the light in it), misses both by far.
    #[test]
    fn fog_box_photon_render_matches_mitsuba() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let (w, h, rf) = waverad::render::film::read_exr_xyz(
            &root.join("tests/data/mitsuba/cornell_fog_64.exr"),
        )
        .unwrap();
        let mut loaded = waverad::io::scene::read(
            &root.join("assets/scenes/cornell_box_fog.json"),
            &Default::default(),
        )
        .unwrap();
        loaded.scene.render.width = w;
        loaded.scene.render.height = h;
        let scene = RenderScene::build(&loaded, &Default::default()).unwrap();
        let options = PhotonOptions {
            photons: 300_000,
            k: 100,
            spp: 48,
            seed: 1,
            ..PhotonOptions::default()
        };
        let photons = trace_photons(&scene, &options).unwrap();
        assert!(photons.volume.len() > photons.surface.len());
        let maps = PhotonMaps::build(&photons, &SpectralCompression::at_ratio(90.0)).unwrap();
        let image = render_with_map(
            &scene,
            &maps,
            &options,
            &std::sync::atomic::AtomicBool::new(false),
        );
        let (w, h) = (w as usize, h as usize);
        let mean = |im: &[[f64; 3]]| im.iter().map(|p| p[1]).sum::<f64>() / im.len() as f64;
        let ratio = mean(&image.xyz) / mean(&rf);
        let mut worst = 0.0f64;
        for ry in (0..h).step_by(16) {
            for rx in (0..w).step_by(16) {
                let (mut a, mut b) = (0.0, 0.0);
                for y in ry..ry + 16 {
                    for x in rx..rx + 16 {
                        a += image.xyz[y * w + x][1];
                        b += rf[y * w + x][1];
                    }
                }
                worst = worst.max((a / b - 1.0).abs());
            }
        }
        println!(
            "fog box, photons at 90 %: {} surface and {} volume photons, Y ratio {ratio:.4}, worst region {:.2} %",
            photons.surface.len(),
            photons.volume.len(),
            100.0 * worst
        );
        assert!((ratio - 1.0).abs() < 0.04, "mean luminance ratio {ratio}");
        assert!(worst < 0.10, "worst region {worst}");
    }
}
