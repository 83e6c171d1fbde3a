//! waverad's best-basis search for spectra against an exhaustive PyWavelets search
//! (tools/export_pywt_best_basis.py): every discrete wavelet but dmey × every mode × every
//! level until the approximation stops shrinking, keeping the N largest coefficients. For the
//! 24 ColorChecker patches and 20 CIE illuminants, N = 4, 8 and 16, and each criterion
//! (e(L2), XYZ error, ΔE2000), waverad's answer must be at or below the peer's winner, both
//! measured by waverad's own colour functions on the reconstructions (the peer's stored as
//! PyWavelets made them, and clamped at zero as waverad clamps its own). Python is not needed
//! to run.

use waverad::io::Limits;
use waverad::quantity::spectrum::{
    BasisSpec, Criterion, SearchOptions, SpectrumKind, colour_errors, compress_spectrum_with,
};
use waverad::spectrum::WavelengthGrid;
use waverad::spectrum::load::load_spectrum;
use waverad::wavelet::Planner;
use waverad::wavelet::compress::{RelativeErrors, Target};

mod common;
use common::{fixture_json as fixture, floats};

// One test per criterion, so that the test harness runs them side by side.

#[test]
fn the_search_is_at_or_below_an_exhaustive_pywavelets_search_by_l2() {
    at_or_below_the_peer(Criterion::L2);
}

#[test]
fn the_search_is_at_or_below_an_exhaustive_pywavelets_search_by_xyz_error() {
    at_or_below_the_peer(Criterion::Xyz);
}

#[test]
fn the_search_is_at_or_below_an_exhaustive_pywavelets_search_by_de2000() {
    at_or_below_the_peer(Criterion::De2000);
}

/// Every case of the fixture under `wanted`.
fn at_or_below_the_peer(wanted: Criterion) {
    let fx = fixture("pywt_best_basis.json");
    let mut worst_ratio: f64 = 0.0;
    let mut ratios: Vec<(String, f64)> = Vec::new();
    let mut checked = 0;
    for case in fx["cases"].as_array().unwrap() {
        let name = case["spectrum"].as_str().unwrap();
        let keep = case["keep"].as_u64().unwrap() as usize;
        let criterion = match case["criterion"].as_str().unwrap() {
            "l2" => Criterion::L2,
            "xyz" => Criterion::Xyz,
            "de2000" => Criterion::De2000,
            other => panic!("criterion {other}"),
        };
        if criterion != wanted {
            continue;
        }
        let kind = match case["kind"].as_str().unwrap() {
            "reflectance" => SpectrumKind::Reflectance,
            _ => SpectrumKind::Emitter,
        };
        let (_, s) = load_spectrum(name, WavelengthGrid::VISIBLE_80, &Limits::default()).unwrap();
        // The same samples as the peer's.
        let theirs = floats(&fx["spectra"][name]);
        assert_eq!(theirs.len(), s.values.len());
        assert!(
            s.values
                .iter()
                .zip(&theirs)
                .all(|(a, b)| (a - b).abs() <= 1e-12 * b.abs().max(1.0)),
            "{name}: the loaded spectrum is not the peer's"
        );
        let options = SearchOptions::new(criterion, "D65").unwrap();
        let measure = |r: &[f64]| match criterion {
            Criterion::L2 => RelativeErrors::between(&s.values, r, None).e_l2_percent,
            Criterion::Xyz => colour_errors(&s, kind, &options, r).0,
            Criterion::De2000 => colour_errors(&s, kind, &options, r).1,
        };
        let peer_rec = floats(&case["reconstruction"]);
        let peer = measure(&peer_rec);
        let peer_py = case["value"].as_f64().unwrap();
        // waverad's measure of the peer's reconstruction agrees with the peer's own (e(L2)
        // exactly; the colour figures to the integration rule: waverad integrates over the
        // ASTM E308 range, the script sums the 80 samples).
        let agree = if criterion == Criterion::L2 {
            1e-7
        } else {
            0.1
        };
        assert!(
            (peer - peer_py).abs() <= agree * peer_py.abs().max(1e-3),
            "{name} N={keep} {criterion:?}: waverad measures the peer's reconstruction as {peer}, the peer as {peer_py}"
        );
        // What waverad would ship for the peer's answer: clamped at zero, as every waverad
        // reconstruction of a non-negative spectrum is (DESIGN §3.4). Clamping lowers e(L2)
        // but can raise a colour error by a hair.
        let peer_valid: Vec<f64> = peer_rec.iter().map(|v| v.max(0.0)).collect();
        let peer = if s.values.iter().all(|v| *v >= 0.0) {
            measure(&peer_valid)
        } else {
            peer
        };
        let ours = compress_spectrum_with(
            Planner::global(),
            &s,
            kind,
            &BasisSpec::Auto,
            Target::Keep(keep),
            &options,
        )
        .unwrap();
        assert_eq!(ours.kept, keep);
        let value = match criterion {
            Criterion::L2 => ours.e_l2_percent,
            Criterion::Xyz => ours.xyz_error_percent,
            Criterion::De2000 => ours.delta_e2000,
        };
        assert!(
            // The peer's reconstruction is stored to 12 significant digits.
            value <= peer * (1.0 + 1e-6) + 1e-9,
            "{name} N={keep} {criterion:?}: waverad {value} ({} {} L{}) above PyWavelets {peer} ({} {} L{})",
            ours.basis,
            ours.mode,
            ours.level,
            case["basis"],
            case["mode"],
            case["level"]
        );
        let ratio = if peer > 0.0 { value / peer } else { 1.0 };
        worst_ratio = worst_ratio.max(ratio);
        ratios.push((format!("{} N={keep}", criterion.name()), ratio));
        checked += 1;
    }
    assert_eq!(checked, 44 * 3);
    for n in [4, 8, 16] {
        let key = format!("{} N={n}", wanted.name());
        let mut r: Vec<f64> = ratios.iter().filter(|x| x.0 == key).map(|x| x.1).collect();
        r.sort_by(f64::total_cmp);
        eprintln!(
            "{key}: waverad / PyWavelets median {:.3}, worst {:.3} over {} spectra",
            r[r.len() / 2],
            r[r.len() - 1],
            r.len()
        );
    }
    eprintln!("{}: worst ratio {worst_ratio:.4}", wanted.name());
}
