//! Property test: encoding a compressed quantity, decoding it and encoding it again gives the
//! same bytes, and the decoded quantity evaluates like the original (to f32 rounding).

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use waverad::quantity::asset::{Asset, decode, encode_directional};
use waverad::quantity::directional::{
    QuantityKind, Settings, Tabulated, compress_table, transform,
};
use waverad::spectrum::WavelengthGrid;
use waverad::wavelet::nested::ThresholdMode;
use waverad::wavelet::octa::Domain;
use waverad::wavelet::sphere::SphereMesh;
use waverad::wavelet::{Mode, Planner};

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    #[test]
    fn encode_decode_encode_is_bit_exact(
        level in 0usize..3,
        sphere in any::<bool>(),
        seed in any::<u64>(),
        eps in 0.0f64..0.2,
        adaptive in any::<bool>(),
        global in any::<bool>(),
    ) {
        let domain = if sphere { Domain::Sphere } else { Domain::Hemisphere };
        let mesh = SphereMesh::shared(domain, level);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut next = || rng.random::<f64>();
        let leaves: Vec<Vec<f64>> = (0..mesh.len()).map(|_| (0..8).map(|_| next()).collect()).collect();
        let t = Tabulated { kind: QuantityKind::Reflectance, meshes: vec![mesh], leaves };
        let plan = Planner::global().plan("db2", Mode::Periodization, 8, 2).unwrap();
        let settings = Settings { eps: vec![eps, eps], adaptive, mode: if global { ThresholdMode::Global } else { ThresholdMode::Generic } };
        let c = compress_table(&t, &transform(&t), &settings, Some(plan));
        let grid = WavelengthGrid::from_range(400.0, 435.0, 5.0).unwrap();
        let bytes = encode_directional(&c, Some(grid), Default::default());
        let Asset::Spectral(d) = decode(&bytes, "p.wvr").unwrap() else { panic!("spectral asset") };
        let again = encode_directional(&d, Some(grid), Default::default());
        prop_assert_eq!(&again, &bytes);
        let (mut a, mut b) = (vec![0.0; 8], vec![0.0; 8]);
        let (mut sa, mut sb) = (c.scratch(), d.scratch());
        // The written values are quantised to 1 % of the compression's squared error (a tenth
        // of its e(L2) in norm; f32 when lossless): the decoded asset differs from the
        // compression by about that, solid-angle weighted over the leaves.
        let (mut num, mut den) = (0.0, 0.0);
        for (tri, area) in t.meshes[0].leaf_triangles().iter().zip(t.meshes[0].leaf_areas()) {
            c.eval_with_scratch(&[tri.centroid()], &mut a, &mut sa);
            d.eval_with_scratch(&[tri.centroid()], &mut b, &mut sb);
            for (x, y) in a.iter().zip(&b) {
                num += area * (x - y).powi(2);
                den += area * x * x;
            }
        }
        let diff = 100.0 * (num / den.max(1e-300)).sqrt();
        prop_assert!(diff <= 0.3 * c.stats.e_l2_percent + 1e-4, "{} vs e(L2) {}", diff, c.stats.e_l2_percent);
    }
}

/// A vertex-basis EDF (both constructions) writes its space as `sphere / vertices / linear |
/// butterfly` one level finer than its table, reads back to the same bytes and evaluates like
/// the original.
#[test]
fn vertex_basis_edf_round_trips() {
    use waverad::quantity::pipeline::{CompressionTarget, default_settings};
    use waverad::quantity::sphere_basis::SphereChoice;
    use waverad::wavelet::lifting::VertexBasis;
    let grid = WavelengthGrid::from_range(400.0, 700.0, 10.0).unwrap();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/luminaires/waverad_downlight.ies");
    let e = waverad::quantity::edf::build_from_ies(
        &path,
        "3000K",
        3,
        grid,
        "haar",
        Mode::Periodization,
        None,
    )
    .unwrap();
    for b in VertexBasis::ALL {
        let (c, _) = e.compress(
            &default_settings(2),
            CompressionTarget::Ratio(12.0),
            SphereChoice::Vertex(b),
        );
        let bytes = encode_directional(&c, Some(grid), Default::default());
        let (header, a) = waverad::quantity::asset::decode_with_header(&bytes, "v.wvr").unwrap();
        assert_eq!(header.spaces[0].support, "vertices");
        assert_eq!(header.spaces[0].basis, b.name());
        assert_eq!(header.spaces[0].level, 4);
        let Asset::Spectral(d) = a else {
            panic!("spectral asset")
        };
        assert_eq!(d.bases[0].name(), b.name());
        assert_eq!(
            encode_directional(&d, Some(grid), Default::default()),
            bytes
        );
        let (mut x, mut y) = (vec![0.0; grid.len], vec![0.0; grid.len]);
        let (mut sx, mut sy) = (c.scratch(), d.scratch());
        let peak = c.slice(None).iter().fold(0.0f64, |m, v| m.max(*v));
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        for _ in 0..200 {
            let dir = Domain::Sphere.sample_uniform([rng.random(), rng.random()]);
            c.eval_with_scratch(&[dir], &mut x, &mut sx);
            d.eval_with_scratch(&[dir], &mut y, &mut sy);
            // Quantised to the error budget: within a percent of the lamp's peak.
            for (p, q) in x.iter().zip(&y) {
                assert!((p - q).abs() <= 0.01 * peak, "{b:?}: {p} vs {q}");
            }
        }
    }
}
