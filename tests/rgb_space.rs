//! RGB measurements keep their own 3-dimensional spectral space (DESIGN §3.3): an RGL file's
//! table holds (r, g, b) per leaf pair, its spectra are the sRGB-basis upsampling of those
//! exactly, its ratio counts against 3 values per pair, and its asset is far smaller than
//! the file it came from. Checked on the RGL files of `../shared/data/brdf/rgl`.

use glam::DVec3;
use waverad::quantity::asset::{Asset, decode, encode_directional};
use waverad::quantity::directional::{errors_against_table, leaf_samples};
use waverad::quantity::pipeline::{
    BuiltBrdf, CompressionTarget, build_brdf, compress_to, default_settings,
};
use waverad::spectrum::WavelengthGrid;
use waverad::spectrum::colour::srgb_basis_spectra;
use waverad::wavelet::Mode;

mod common;

const RGL: [&str; 7] = [
    "cc_ibiza_sunset_rgb",
    "cc_iris_purple_gem_rgb",
    "cg_sunflower_rgb",
    "colodur_napoli_4f_rgb",
    "paper_white_rgb",
    "satin_rosaline_rgb",
    "vch_golden_yellow_rgb",
];

fn build(name: &str, level: usize) -> Option<(BuiltBrdf, u64)> {
    let path = common::shared(&format!("brdf/rgl/{name}.bsdf"))?;
    let bytes = std::fs::metadata(&path).unwrap().len();
    let b = build_brdf(
        path.to_str().expect("a UTF-8 path"),
        WavelengthGrid::VISIBLE_80,
        level,
        level,
        "auto",
        Mode::Periodization,
    )
    .unwrap();
    Some((b, bytes))
}

#[test]
fn an_rgl_table_holds_rgb_whose_spectra_are_the_srgb_upsampling() {
    let Some((b, _)) = build("satin_rosaline_rgb", 2) else {
        return;
    };
    let grid = WavelengthGrid::VISIBLE_80;
    let basis = srgb_basis_spectra(grid);
    assert_eq!(b.plan.basis_name(), "srgb");
    assert_eq!((b.plan.len(), b.plan.samples()), (3, grid.len));
    let mut nonzero = 0;
    for leaf in &b.table.leaves {
        assert_eq!(leaf.len(), 3);
        assert!(leaf.iter().all(|v| *v >= 0.0), "negative fits are clamped");
        nonzero += usize::from(leaf.iter().any(|v| *v > 0.0));
        // Independent reference: r·b₀ + g·b₁ + b·b₂ sample by sample.
        let got = leaf_samples(leaf, Some(&b.plan));
        for (k, g) in got.iter().enumerate() {
            let want: f64 = (0..3).map(|c| leaf[c] * basis[c].values[k]).sum();
            assert!(
                (g - want).abs() <= 1e-12 * want.abs().max(1.0),
                "{g} vs {want}"
            );
        }
    }
    assert!(
        nonzero > b.table.leaves.len() / 2,
        "{nonzero} non-zero leaves"
    );
    // The source's own evaluation gives spectra on the same basis.
    let wi = DVec3::new(0.3, 0.1, 0.95).normalize();
    let wo = DVec3::new(-0.2, 0.4, 0.9).normalize();
    let f = b.source.as_ref().expect("a measured source")(wi, wo);
    assert_eq!(f.len(), grid.len);
}

#[test]
fn the_ratio_counts_three_values_per_pair_and_lossless_is_exact() {
    let Some((b, _)) = build("paper_white_rgb", 2) else {
        return;
    };
    let mut s = default_settings(3);
    s.eps = vec![0.0; 3];
    let c = compress_to(
        &b.table,
        &b.transformed,
        &s,
        Some(b.plan.clone()),
        CompressionTarget::Thresholds,
    );
    assert_eq!(c.stats.initial, b.table.leaves.len() * 3);
    let rs = c
        .stats
        .ratio_samples
        .expect("an RGB source has an 80-λ ratio");
    assert!((rs - c.stats.ratio * 80.0 / 3.0).abs() < 1e-9 * rs);
    assert_eq!(c.value_len(), 80);
    // Lossless in the 3-dimensional space is lossless on the 80 wavelengths (f32 storage).
    assert!(c.stats.e_l2_percent < 1e-4, "{}", c.stats.e_l2_percent);
    // At a target the index's e(L2) before the clamp is exact (orthonormal basis).
    let c = compress_to(
        &b.table,
        &b.transformed,
        &default_settings(3),
        Some(b.plan.clone()),
        CompressionTarget::Ratio(20.0),
    );
    assert!(c.stats.e_l2_coeff_exact);
    let coeff = c.stats.e_l2_coeff_percent.unwrap();
    // The clamp only moves values towards the (non-negative) table: never a larger error
    // than before it, up to the f32 rounding of the stored values.
    assert!(
        c.stats.e_l2_percent <= coeff * 1.001 + 1e-4,
        "{} vs {coeff}",
        c.stats.e_l2_percent
    );
}

#[test]
fn an_rgb_asset_round_trips_and_is_much_smaller_than_its_source() {
    // Level 3 for every file (the size test at the paper's level 4 is in
    // tools/rgl_assets.sh, whose table the closing notes quote).
    for name in RGL {
        let Some((b, source_bytes)) = build(name, 3) else {
            return;
        };
        let c = compress_to(
            &b.table,
            &b.transformed,
            &default_settings(3),
            Some(b.plan.clone()),
            CompressionTarget::ErrorL2Percent(2.0),
        );
        let bytes = encode_directional(&c, Some(WavelengthGrid::VISIBLE_80), Default::default());
        let Asset::Spectral(d) = decode(&bytes, "rgb.wvr").unwrap() else {
            panic!("a spectral asset")
        };
        assert_eq!(d.plan.as_ref().unwrap().basis_name(), "srgb");
        let e = errors_against_table(&b.table, &d);
        assert!(
            e.e_l2_percent <= 2.3,
            "{name}: decoded e(L2) {}",
            e.e_l2_percent
        );
        assert!(
            (bytes.len() as u64) * 2 <= source_bytes,
            "{name}: {} bytes for a {source_bytes}-byte source",
            bytes.len()
        );
    }
}
