//! waverad's filter banks and 1D transform against fixtures exported from PyWavelets
//! (tools/export_pywt_filters.py, tools/export_pywt_wavedec.py). Python is not needed to run.

use waverad::wavelet::{Mode, Planner, all_bases, basis};

mod common;
use common::{fixture_json as fixture, floats};

#[test]
fn every_pywavelets_filter_matches() {
    let fx = fixture("pywt_filters.json");
    let wavelets = fx["wavelets"].as_object().unwrap();
    assert_eq!(
        wavelets.len(),
        106,
        "pywt.wavelist(kind='discrete') has 106 entries"
    );
    for (name, w) in wavelets {
        let b = basis(name).unwrap_or_else(|| panic!("basis {name} missing"));
        for (key, ours) in [
            ("dec_lo", &b.dec_lo),
            ("dec_hi", &b.dec_hi),
            ("rec_lo", &b.rec_lo),
            ("rec_hi", &b.rec_hi),
        ] {
            let theirs = floats(&w[key]);
            assert_eq!(theirs.len(), ours.len(), "{name} {key} length");
            for (a, t) in ours.iter().zip(&theirs) {
                assert!((a - t).abs() <= 1e-14, "{name} {key}: {a} vs {t}");
            }
        }
        assert_eq!(w["orthogonal"].as_bool().unwrap(), b.orthogonal, "{name}");
    }
    // waverad's additions come after PyWavelets' bases.
    assert!(all_bases().len() > 106);
}

/// The fixtures' signal, `sin(0.37 i) + 0.01 i^1.5 + cos(0.01 i²)`.
fn signal(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let i = i as f64;
            (0.37 * i).sin() + 0.01 * i.powf(1.5) + (0.01 * i * i).cos()
        })
        .collect()
}

/// A fixture's band lengths.
fn band_lens(v: &serde_json::Value) -> Vec<usize> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_u64().unwrap() as usize)
        .collect()
}

/// Every value of `got` within `1e-10 · scale` of `want` (same length).
fn assert_close(got: &[f64], want: &[f64], scale: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= 1e-10 * scale,
            "{what} value {i}: {g} vs {w}"
        );
    }
}

#[test]
fn wavedec_matches_pywavelets() {
    let fx = fixture("pywt_wavedec.json");
    let planner = Planner::new();
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for case in fx["cases"].as_array().unwrap() {
        let name = case["basis"].as_str().unwrap();
        let mode = Mode::parse(case["mode"].as_str().unwrap()).unwrap();
        let n = case["n"].as_u64().unwrap() as usize;
        let level = case["level"].as_u64().unwrap() as usize;
        let lens = band_lens(&case["lens"]);
        let want = floats(&case["coeffs"]);
        let x = signal(n);
        let plan = planner.plan(name, mode, n, level).unwrap();
        assert_eq!(
            plan.layout().band_lens,
            lens,
            "{name} {mode} n={n} L={level}"
        );
        let got = plan.analyze(&x);
        let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            let err = (g - w).abs() / scale;
            worst = worst.max(err);
            assert!(
                err <= 1e-10,
                "{name} {mode} n={n} L={level} coefficient {i}: {g} vs {w}"
            );
        }
        // And back: exactly n samples.
        let y = plan.synthesize(&got);
        assert_eq!(y.len(), n);
        checked += 1;
    }
    assert_eq!(checked, 106 * 3 * 8);
    eprintln!("wavedec fixture: {checked} cases, worst relative difference {worst:e}");
}

#[test]
fn every_mode_matches_pywavelets_to_the_deepest_shrinking_level() {
    // tools/export_pywt_modes.py: all nine PyWavelets modes, one basis per family, decomposed
    // to the last level that still shrinks the approximation (past dwt_max_level), and a
    // reconstruction from the approximation and coarsest detail only.
    let fx = fixture("pywt_wavedec_modes.json");
    let planner = Planner::new();
    let mut modes_seen = std::collections::BTreeSet::new();
    let mut checked = 0;
    for case in fx["cases"].as_array().unwrap() {
        let name = case["basis"].as_str().unwrap();
        let mode_name = case["mode"].as_str().unwrap();
        let mode = Mode::parse(mode_name).unwrap_or_else(|| panic!("mode {mode_name}"));
        assert_eq!(mode.name(), mode_name);
        modes_seen.insert(mode_name.to_string());
        let n = case["n"].as_u64().unwrap() as usize;
        let level = case["level"].as_u64().unwrap() as usize;
        let b = basis(name).unwrap();
        assert_eq!(
            mode.shrinking_levels(n, b.filter_len()).max(1),
            level,
            "{name} {mode} n={n}: deepest shrinking level"
        );
        let x = signal(n);
        let plan = planner.plan(name, mode, n, level).unwrap();
        let lens = band_lens(&case["lens"]);
        assert_eq!(
            plan.layout().band_lens,
            lens,
            "{name} {mode} n={n} L={level}"
        );
        let got = plan.analyze(&x);
        let want = floats(&case["coeffs"]);
        let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let what = format!("{name} {mode} n={n} L={level}");
        assert_close(&got, &want, scale, &format!("{what} coefficients"));
        let mut coarse = got.clone();
        let keep = lens[0] + lens[1];
        coarse[keep..].iter_mut().for_each(|v| *v = 0.0);
        let rec = plan.synthesize(&coarse);
        let want_rec = floats(&case["coarse_rec"]);
        assert_close(
            &rec,
            &want_rec,
            scale,
            &format!("{what} coarse reconstruction"),
        );
        let back = plan.synthesize(&got);
        assert!(
            x.iter()
                .zip(&back)
                .all(|(a, b)| (a - b).abs() <= 1e-9 * scale)
        );
        checked += 1;
    }
    assert_eq!(
        modes_seen.len(),
        Mode::ALL.len(),
        "every mode of pywt.Modes.modes"
    );
    assert_eq!(checked, 610);
}

#[test]
fn wavelet_packets_match_pywavelets() {
    // pywt.WaveletPacket leaves of pre-order trees, and the reconstruction from the leaves with
    // the second leaf zeroed (tools/export_pywt_modes.py).
    let fx = fixture("pywt_wavedec_modes.json");
    let planner = Planner::new();
    let mut checked = 0;
    for case in fx["packets"].as_array().unwrap() {
        let name = case["basis"].as_str().unwrap();
        let mode = Mode::parse(case["mode"].as_str().unwrap()).unwrap();
        let n = case["n"].as_u64().unwrap() as usize;
        let code = case["code"].as_str().unwrap();
        let paths: Vec<&str> = case["paths"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p.as_str().unwrap())
            .collect();
        let depth = paths.iter().map(|p| p.len()).max().unwrap();
        let plan = planner
            .plan(&format!("wp:{name}:{code}"), mode, n, depth)
            .unwrap();
        assert_eq!(plan.layout().band_lens.len(), paths.len());
        // The all-low-pass leaf is level 0; every other leaf reports its depth.
        for (band, p) in paths.iter().enumerate() {
            let want = if p.chars().all(|c| c == 'a') {
                0
            } else {
                p.len()
            };
            assert_eq!(plan.layout().band_levels[band], want, "{name} {code} {p}");
        }
        let x = signal(n);
        let got = plan.analyze(&x);
        let want = floats(&case["coeffs"]);
        let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let what = format!("{name} {mode} {code} n={n}");
        assert_close(&got, &want, scale, &format!("{what} coefficients"));
        let mut dropped = got.clone();
        let lay = plan.layout();
        dropped[lay.starts[1]..lay.starts[1] + lay.band_lens[1]].fill(0.0);
        let rec = plan.synthesize(&dropped);
        let want_rec = floats(&case["rec_without_second"]);
        assert_close(&rec, &want_rec, scale, &format!("{what} reconstruction"));
        checked += 1;
    }
    assert_eq!(checked, 4 * 5 * 2 * 4);
}
