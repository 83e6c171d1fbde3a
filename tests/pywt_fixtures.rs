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
        let lens: Vec<usize> = case["lens"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as usize)
            .collect();
        let want = floats(&case["coeffs"]);
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let i = i as f64;
                (0.37 * i).sin() + 0.01 * i.powf(1.5) + (0.01 * i * i).cos()
            })
            .collect();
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
