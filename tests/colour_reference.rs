//! Colorimetry against published and peer-computed references: colour-science's XYZ, linear
//! sRGB, xy and CCT (../shared/data/reference, and tests/data/colour_fixtures.json from
//! tools/export_colour_fixtures.py) and the 34 CIEDE2000 pairs of Sharma, Wu and Dalal (2005).

use std::path::{Path, PathBuf};

use waverad::io::Limits;
use waverad::spectrum::cie::{ObserverKind, illuminant};
use waverad::spectrum::colour::{
    Lab, delta_e_2000, emission_to_xyz, reflectance_to_xyz, uv_to_cct, white_point, xyz_to_lab,
    xyz_to_linear_srgb, xyz_to_uv1960,
};
use waverad::spectrum::file as spectra;
use waverad::spectrum::{Extrapolation, Interpolation, Spectrum, Tabulated, WavelengthGrid};

mod common;
use common::{floats, root};

/// ../shared/data beside the checkout, or None (reported as a skip) when it is absent.
fn shared_data() -> Option<PathBuf> {
    common::shared("MANIFEST.tsv").map(|m| m.with_file_name(""))
}

fn ohta() -> Vec<(String, Spectrum)> {
    let path = root().join("assets/reflectances/colorchecker_n_ohta.csv");
    spectra::read(&path, &Limits::default())
        .unwrap()
        .into_iter()
        .map(|s| (s.name.clone(), s.data.to_spectrum().unwrap()))
        .collect()
}

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .map(|l| l.split(',').map(|s| s.trim().to_string()).collect())
        .collect()
}

#[test]
fn colorchecker_xyz_and_srgb_match_colour_science() {
    let Some(data) = shared_data() else { return };
    let patches = ohta();
    let rows =
        csv_rows(&data.join("reference/colorchecker_ohta_XYZ_sRGB_under_D65_A_colour-science.csv"));
    assert_eq!(rows.len(), 48);
    let mut worst: f64 = 0.0;
    for r in rows {
        let (name, ill) = (&r[0], &r[1]);
        let refl = &patches.iter().find(|p| &p.0 == name).expect(name).1;
        let xyz = reflectance_to_xyz(
            refl,
            illuminant(ill).unwrap(),
            ObserverKind::Cie1931TwoDegree,
        );
        // The reference leaves sRGB as "nan" under A (no adaptation defined there).
        let want: Vec<f64> = r[2..].iter().map(|v| v.parse().unwrap()).collect();
        for (got, w) in xyz.to_array().iter().zip(&want[0..3]) {
            let rel = (got - w).abs() / w.abs();
            worst = worst.max(rel);
            assert!(rel < 1e-4, "{name} {ill}: {got} vs {w}");
        }
        let xy = xyz.chromaticity();
        assert!(
            (xy[0] - want[3]).abs() < 1e-6 && (xy[1] - want[4]).abs() < 1e-6,
            "{name} {ill} xy"
        );
        let rgb = xyz_to_linear_srgb([xyz.x / 100.0, xyz.y / 100.0, xyz.z / 100.0]);
        for (got, w) in rgb.iter().zip(&want[5..8]).filter(|(_, w)| !w.is_nan()) {
            assert!(
                (got - w).abs() < 1e-4 * w.abs().max(0.01),
                "{name} {ill} sRGB {got} vs {w}"
            );
        }
    }
    eprintln!("ColorChecker XYZ: worst relative difference {worst:e}");
}

#[test]
fn illuminant_chromaticity_and_cct_match_colour_science() {
    let Some(data) = shared_data() else { return };
    let rows = csv_rows(&data.join("reference/cie_illuminants_xy_CCT_colour-science.csv"));
    let mut checked = 0;
    for r in rows {
        let Some(spd) = illuminant(&r[0]) else {
            continue;
        };
        let xyz = emission_to_xyz(spd, ObserverKind::Cie1931TwoDegree);
        let xy = xyz.chromaticity();
        let (x, y): (f64, f64) = (r[1].parse().unwrap(), r[2].parse().unwrap());
        assert!(
            (xy[0] - x).abs() < 2e-6 && (xy[1] - y).abs() < 2e-6,
            "{}: {xy:?} vs {x},{y}",
            r[0]
        );
        let cct: f64 = r[3].parse().unwrap();
        let duv: f64 = r[4].parse().unwrap();
        let got = uv_to_cct(xyz_to_uv1960(xyz)).unwrap();
        // colour-science's Ohno 2013 cascade vs our direct minimisation; reference rounded to 0.1 K.
        assert!(
            (got.cct_k - cct).abs() < 1.0,
            "{}: CCT {} vs {cct}",
            r[0],
            got.cct_k
        );
        assert!(
            (got.duv - duv).abs() < 2e-5,
            "{}: Duv {} vs {duv}",
            r[0],
            got.duv
        );
        checked += 1;
    }
    assert_eq!(checked, 20, "all shipped illuminants are in the reference");
}

#[test]
fn ciede2000_sharma_pairs() {
    let rows = csv_rows(&root().join("tests/data/ciede2000_sharma.csv"));
    assert_eq!(rows.len(), 34);
    for r in rows {
        let v: Vec<f64> = r[1..].iter().map(|s| s.parse().unwrap()).collect();
        let a = Lab {
            l: v[0],
            a: v[1],
            b: v[2],
        };
        let b = Lab {
            l: v[3],
            a: v[4],
            b: v[5],
        };
        let de = delta_e_2000(a, b);
        assert!((de - v[6]).abs() < 5e-5, "pair {}: {de} vs {}", r[0], v[6]);
        // Symmetric in its arguments.
        assert!((delta_e_2000(b, a) - de).abs() < 1e-12);
    }
}

fn fixture() -> serde_json::Value {
    common::fixture_json("colour_fixtures.json")
}

#[test]
fn sprague_matches_colour_science() {
    let fx = fixture();
    for (name, case) in fx["sprague"].as_object().unwrap() {
        let values = floats(&case["values"]);
        let start = case["start_nm"].as_f64().unwrap();
        let step = case["step_nm"].as_f64().unwrap();
        let tab = Tabulated {
            wavelengths_nm: (0..values.len()).map(|i| start + step * i as f64).collect(),
            values,
        };
        let fine = floats(&case["fine_nm"]);
        let want = floats(&case["fine"]);
        let grid = WavelengthGrid::from_range(fine[0], fine[fine.len() - 1], 1.0).unwrap();
        let got = tab.resample(grid, Interpolation::Sprague, Extrapolation::Constant);
        for (g, w) in got.values.iter().zip(&want) {
            assert!(
                (g - w).abs() <= 1e-10 * w.abs().max(1.0),
                "{name}: {g} vs {w}"
            );
        }
    }
}

#[test]
fn lab_and_ten_degree_observer_match_colour_science() {
    let fx = fixture();
    let d65 = illuminant("D65").unwrap();
    let white = white_point(d65, ObserverKind::Cie1931TwoDegree);
    let want_white = floats(&fx["white_d65_2deg"]);
    for (g, w) in white.to_array().iter().zip(&want_white) {
        assert!((g - w).abs() < 1e-4 * w, "white {g} vs {w}");
    }
    for (name, refl) in ohta() {
        let xyz = reflectance_to_xyz(&refl, d65, ObserverKind::Cie1931TwoDegree);
        let lab = xyz_to_lab(xyz, white);
        let want = floats(&fx["lab_d65"][&name]);
        let de = delta_e_2000(
            lab,
            Lab {
                l: want[0],
                a: want[1],
                b: want[2],
            },
        );
        assert!(de < 1e-3, "{name}: Lab {lab:?} vs {want:?}");
        let xyz10 = reflectance_to_xyz(&refl, d65, ObserverKind::Cie1964TenDegree);
        for (g, w) in xyz10
            .to_array()
            .iter()
            .zip(floats(&fx["xyz_10deg_d65"][&name]))
        {
            assert!((g - w).abs() < 1e-4 * w, "{name} 10°: {g} vs {w}");
        }
    }
}
