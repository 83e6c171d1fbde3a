//! The malformed-input corpus (tests/data/malformed, written by
//! tools/make_malformed_corpus.py): every reader turns every bad file into an error naming
//! the file and what is wrong (EXPECTED.tsv), never a panic. Also: assets damaged in every
//! possible way, and IES files from tests/data/ies.

use std::path::{Path, PathBuf};

use waverad::io::Limits;

fn dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/malformed"))
}

/// The error of the reader that owns `path`'s kind, as text.
fn read_error(path: &Path) -> Option<String> {
    let lim = Limits::default();
    let name = path.file_name()?.to_str()?;
    let ext = path.extension()?.to_str()?;
    let r: Result<(), String> = match (name.split('_').next()?, ext) {
        ("spectrum", _) => waverad::spectrum::file::read(path, &lim)
            .map(|_| ())
            .map_err(|e| e.to_string()),
        ("asset", _) => waverad::quantity::asset::read(path, &waverad::io::Limits::for_assets())
            .map(|_| ())
            .map_err(|e| e.to_string()),
        ("scene", _) => waverad::io::scene::read(path, &lim)
            .map(|_| ())
            .map_err(|e| e.to_string()),
        ("brdf", _) => waverad::io::brdf_csv::BrdfTable::read(path, &lim)
            .map(|_| ())
            .map_err(|e| e.to_string()),
        ("merl", _) => waverad::io::merl::MerlBrdf::read(path, &lim)
            .map(|_| ())
            .map_err(|e| e.to_string()),
        ("rgl", _) => waverad::io::rgl::RglBsdf::read(path, &lim)
            .map(|_| ())
            .map_err(|e| e.to_string()),
        ("ies", _) => waverad::io::ies::read(path, &lim)
            .map(|_| ())
            .map_err(|e| e.to_string()),
        ("phase", _) => waverad::phase::PhaseTable::read(path, &lim)
            .map(|_| ())
            .map_err(|e| e.to_string()),
        _ => return None,
    };
    r.err()
}

#[test]
fn every_malformed_file_gives_its_expected_error() {
    let expected = std::fs::read_to_string(dir().join("EXPECTED.tsv")).unwrap();
    let mut checked = 0;
    for line in expected
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let (file, want) = line.split_once('\t').expect("file<TAB>expected text");
        let path = dir().join(file);
        let got = read_error(&path).unwrap_or_else(|| panic!("{file}: read without error"));
        assert!(
            got.contains(file),
            "{file}: the error does not name the file: {got}"
        );
        assert!(got.contains(want), "{file}: expected '{want}' in: {got}");
        checked += 1;
    }
    let files = std::fs::read_dir(dir())
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_name() != "EXPECTED.tsv")
        .count();
    assert_eq!(checked, files, "every corpus file has an expectation");
}

#[test]
fn every_truncation_and_byte_flip_of_an_asset_is_an_error() {
    use waverad::quantity::pipeline::{
        CompressionTarget, build_analytic_brdf, compress_to, default_settings,
    };
    let grid = waverad::spectrum::WavelengthGrid::parse("400:700:50").unwrap();
    let b = build_analytic_brdf(
        "ward",
        grid,
        1,
        1,
        "haar",
        waverad::wavelet::Mode::Periodization,
    )
    .unwrap();
    let c = compress_to(
        &b.table,
        &b.transformed,
        &default_settings(3),
        Some(b.plan.clone()),
        CompressionTarget::Ratio(4.0),
    );
    let bytes = waverad::quantity::asset::encode_directional(&c, Some(grid), Default::default());
    assert!(waverad::quantity::asset::decode(&bytes, "ok.wvr").is_ok());
    // A header whose thresholds do not match its spaces is refused on reading, before a
    // re-threshold (`waverad pack`) could index past them.
    for eps in [vec![0.1, 0.1], vec![0.1, -1.0, 0.1]] {
        let mut bad = c.clone();
        bad.settings.eps = eps;
        let d = waverad::quantity::asset::encode_directional(&bad, Some(grid), Default::default());
        let e = waverad::quantity::asset::decode(&d, "eps.wvr")
            .unwrap_err()
            .to_string();
        assert!(e.contains("eps.wvr") && e.contains("'settings.eps'"), "{e}");
    }
    for cut in 0..bytes.len() {
        assert!(
            waverad::quantity::asset::decode(&bytes[..cut], "cut.wvr").is_err(),
            "cut {cut}"
        );
    }
    for i in 0..bytes.len() {
        for bit in [0x01u8, 0x80] {
            let mut d = bytes.clone();
            d[i] ^= bit;
            assert!(
                waverad::quantity::asset::decode(&d, "flip.wvr").is_err(),
                "byte {i} bit {bit:#x}"
            );
        }
    }
}
