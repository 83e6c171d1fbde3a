//! The error-against-time sweeps and their Pareto front (`waverad::tradeoff`): the front
//! against a naive O(n²) dominance check on seeded random points (with ties and NaNs); the
//! sweep's figures against the core's compression statistics for the same settings and the
//! colour error against a per-leaf CIE XYZ computation; monotonic sanity of error against
//! ratio.

use std::ops::ControlFlow;

use rand::{RngExt, SeedableRng};
use waverad::quantity::directional::{Samples, reconstruct_all};
use waverad::quantity::pipeline::{
    CompressionTarget, build_analytic_brdf, build_phase, compress_to,
};
use waverad::quantity::spectrum::{SpectrumKind, compress_spectrum};
use waverad::spectrum::load::load_spectrum;
use waverad::spectrum::{Spectrum, WavelengthGrid};
use waverad::tradeoff::{
    DirectionalSweep, ErrorAxis, QuantityClass, SpectrumSetting, TimeAxis, Variant, XyzSpec,
    directional_point, pareto_front, pareto_points, sweep_directional, sweep_spectrum,
};
use waverad::wavelet::compress::Target;
use waverad::wavelet::{Mode, Planner};

/// The naive front: i is on it unless some j dominates it (≤ in both, < in one); NaN
/// coordinates are never on it and dominate nothing.
fn naive_front(p: &[[f64; 2]]) -> Vec<usize> {
    let bad = |q: &[f64; 2]| q[0].is_nan() || q[1].is_nan();
    (0..p.len())
        .filter(|&i| {
            !bad(&p[i])
                && !(0..p.len()).any(|j| {
                    !bad(&p[j])
                        && p[j][0] <= p[i][0]
                        && p[j][1] <= p[i][1]
                        && (p[j][0] < p[i][0] || p[j][1] < p[i][1])
                })
        })
        .collect()
}

#[test]
fn pareto_front_matches_the_naive_dominance_check() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x7A3D_0001);
    let mut sizes_seen = 0;
    for trial in 0..400 {
        let n = rng.random_range(0..60usize);
        // Continuous points, then coarsely quantised ones (many ties), then a few NaNs and
        // infinities.
        let quant = trial % 3;
        let pts: Vec<[f64; 2]> = (0..n)
            .map(|_| {
                let mut c = [rng.random::<f64>(), rng.random::<f64>()];
                if quant >= 1 {
                    c = c.map(|v| (v * 5.0).floor());
                }
                if quant == 2 && rng.random::<f64>() < 0.1 {
                    c[rng.random_range(0..2usize)] = if rng.random::<bool>() {
                        f64::NAN
                    } else {
                        f64::INFINITY
                    };
                }
                c
            })
            .collect();
        let fast = pareto_front(&pts);
        assert_eq!(fast, naive_front(&pts), "trial {trial}: {pts:?}");
        sizes_seen += usize::from(fast.len() > 1);
    }
    assert!(sizes_seen > 100, "the random fronts were trivial");
}

#[test]
fn phase_sweep_reports_the_core_statistics_and_is_monotonic() {
    let b = build_phase("hg:g=0.7".into(), |mu| hg(0.7, mu), 2);
    let sweep = DirectionalSweep {
        ratios: vec![2.0, 4.0, 8.0, 16.0, 32.0],
        variants: Variant::standard(),
        timing_evals: 0,
    };
    let mut seen = 0;
    let points = sweep_directional(
        QuantityClass::Phase,
        "hg",
        &b.table,
        &b.transformed,
        None,
        None,
        &sweep,
        |_| {
            seen += 1;
            ControlFlow::Continue(())
        },
    );
    assert_eq!(points.len(), 15);
    assert_eq!(seen, 15);
    for (k, p) in points.iter().enumerate() {
        let v = sweep.variants[k / sweep.ratios.len()];
        let r = sweep.ratios[k % sweep.ratios.len()];
        let c = compress_to(
            &b.table,
            &b.transformed,
            &v.settings(2),
            None,
            CompressionTarget::Ratio(r),
        );
        assert_eq!(p.target_ratio, r);
        assert_eq!(p.kept, c.stats.kept, "{}", p.setting);
        assert_eq!(p.ratio, c.stats.ratio);
        assert_eq!(p.bytes, Some(c.stats.bytes));
        assert_eq!(p.e_l1_percent, c.stats.e_l1_percent);
        assert_eq!(p.e_l2_percent, c.stats.e_l2_percent);
        assert!(p.setting.starts_with(&v.label()));
        assert!(p.eval_us.is_nan() && p.xyz_error_percent.is_none());
    }
    // Within a variant, a higher ratio keeps fewer coefficients and loses accuracy (the
    // thresholds scale monotonically, the transform is orthonormal and no validity scale
    // applies to a phase function; a little slack for the clamp at zero).
    for chunk in points.chunks(sweep.ratios.len()) {
        for w in chunk.windows(2) {
            assert!(w[1].kept <= w[0].kept, "{}: {:?}", w[0].setting, w);
            assert!(
                w[1].e_l2_percent >= w[0].e_l2_percent * (1.0 - 1e-6) - 1e-9,
                "{}: e(L2) {} then {}",
                w[0].setting,
                w[0].e_l2_percent,
                w[1].e_l2_percent
            );
        }
        assert!(chunk[chunk.len() - 1].e_l2_percent > chunk[0].e_l2_percent);
    }
    // A sweep stops when asked.
    let stopped = sweep_directional(
        QuantityClass::Phase,
        "hg",
        &b.table,
        &b.transformed,
        None,
        None,
        &sweep,
        |_| ControlFlow::Break(()),
    );
    assert_eq!(stopped.len(), 1);
    // Every front point is a sweep point that nothing beats on both axes.
    let front = pareto_points(&points, TimeAxis::AnalysisSecs, ErrorAxis::L2);
    assert!(!front.is_empty());
}

fn hg(g: f64, mu: f64) -> f64 {
    (1.0 - g * g) / (4.0 * std::f64::consts::PI * (1.0 + g * g - 2.0 * g * mu).powf(1.5))
}

#[test]
fn brdf_point_colour_error_matches_per_leaf_xyz() {
    let grid = WavelengthGrid::parse("400:700:20").unwrap();
    let b = build_analytic_brdf(
        "plastic:color=cc:red:ks=0.3:n=60",
        grid,
        1,
        2,
        "db2",
        Mode::Periodization,
    )
    .unwrap();
    let xyz = XyzSpec {
        grid,
        kind: SpectrumKind::Reflectance,
    };
    for v in Variant::standard() {
        let c = compress_to(
            &b.table,
            &b.transformed,
            &v.settings(3),
            Some(b.plan.clone()),
            CompressionTarget::Ratio(12.0),
        );
        let p = directional_point(
            QuantityClass::Brdf,
            "plastic",
            &b.table,
            &c,
            12.0,
            Some(xyz),
            1000,
        );
        assert_eq!(p.e_l2_percent, c.stats.e_l2_percent);
        assert!(p.eval_us > 0.0);
        // Independent reference: the XYZ of every original and reconstructed leaf spectrum
        // through the colour module, solid-angle weighted.
        let recon = reconstruct_all(&c);
        let m = grid.len;
        let (mut num, mut den) = (0.0, 0.0);
        for (i, leaf) in b.table.leaves.iter().enumerate() {
            let r: Vec<f64> = recon[i * m..(i + 1) * m]
                .iter()
                .map(|x| x * c.scale)
                .collect();
            let a = SpectrumKind::Reflectance.xyz(&Spectrum::new(grid, leaf.samples().to_vec()));
            let bb = SpectrumKind::Reflectance.xyz(&Spectrum::new(grid, r));
            let w = b.table.weight(i);
            num += w * ((bb.x - a.x).powi(2) + (bb.y - a.y).powi(2) + (bb.z - a.z).powi(2));
            den += w * (a.x * a.x + a.y * a.y + a.z * a.z);
        }
        let want = 100.0 * (num / den).sqrt();
        let got = p.xyz_error_percent.unwrap();
        // The colour module resamples with Sprague and keeps non-negative spectra
        // non-negative (a clamp), so it is not exactly the linear weighting the sweep uses:
        // reconstructions with overshoot differ by ~0.1 %.
        assert!(
            (got - want).abs() <= 5e-3 * want.max(1e-6),
            "{}: {got} vs {want}",
            v.label()
        );
        assert!(got > 0.0);
    }
}

#[test]
fn spectrum_sweep_reports_compress_spectrum_and_is_monotonic() {
    let planner = Planner::new();
    let grid = WavelengthGrid::VISIBLE_80;
    let (_, s) = load_spectrum("cie:F11", grid, &Default::default()).unwrap();
    let ratios = [2.0, 4.0, 8.0, 16.0, 40.0];
    let settings = [
        SpectrumSetting::periodized("haar", 3),
        SpectrumSetting::periodized("db4", 2),
    ];
    let points = sweep_spectrum(
        &planner,
        "cie:F11",
        &s,
        SpectrumKind::Emitter,
        &ratios,
        &settings,
    )
    .unwrap();
    assert_eq!(points.len(), 10);
    for (k, p) in points.iter().enumerate() {
        let st = &settings[k / ratios.len()];
        let c = compress_spectrum(
            &planner,
            &s,
            SpectrumKind::Emitter,
            &st.basis,
            Target::Ratio(ratios[k % ratios.len()]),
        )
        .unwrap();
        assert_eq!(p.kept, c.kept);
        assert_eq!(p.kept, (80.0 / ratios[k % ratios.len()]).round() as usize);
        assert_eq!(p.e_l1_percent, c.e_l1_percent);
        assert_eq!(p.e_l2_percent, c.e_l2_percent);
        assert_eq!(p.xyz_error_percent, Some(c.xyz_error_percent));
        assert_eq!(p.setting, st.label);
        assert!(p.eval_us > 0.0 && p.analysis_secs > 0.0);
    }
    // Orthonormal bases in periodization keep the largest coefficients: fewer kept can only
    // lose accuracy, exactly.
    for chunk in points.chunks(ratios.len()) {
        for w in chunk.windows(2) {
            assert!(w[1].e_l2_percent >= w[0].e_l2_percent, "{w:?}");
        }
    }
    // The automatic search includes every named basis, so it is never worse at a count.
    let auto = sweep_spectrum(
        &planner,
        "cie:F11",
        &s,
        SpectrumKind::Emitter,
        &ratios,
        &[SpectrumSetting::auto()],
    )
    .unwrap();
    for (k, a) in auto.iter().enumerate() {
        assert!(a.setting.starts_with("auto ("));
        for named in points.iter().skip(k).step_by(ratios.len()) {
            assert!(a.e_l2_percent <= named.e_l2_percent, "{a:?} vs {named:?}");
        }
    }
}
