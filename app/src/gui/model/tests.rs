//! The model's tests, headless: every kind loads and compresses, targets are met, outcomes
//! carry the core's figures.

use super::load::*;
use super::outcome::*;
use super::*;
use waverad::quantity::asset::{self, Asset};
use waverad::quantity::directional::reconstruct_all;
use waverad::quantity::pipeline::table_errors;

fn small(kind: Kind) -> Params {
    let mut p = Params::default_for(kind);
    p.level = 2;
    p.basis = "haar".into();
    p
}

/// The shipped demo downlight at level 3 (Haar 1D basis) and its parameters at `ratio`.
fn downlight(ratio: f64) -> (Built, Params) {
    let root = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/luminaires/waverad_downlight.ies"
    );
    let mut p = small(Kind::Edf);
    p.level = 3;
    p.ratio = ratio;
    (load(root, &p).unwrap(), p)
}

#[test]
fn statistics_are_the_cores_figures() {
    // The EDF outcome's figures are those of the core's compression, and its error is
    // the weighted error of a full independent reconstruction.
    let (b, p) = downlight(16.0);
    let o = compute(&b, &p, ViewDirs::default(), None).unwrap();
    let Packed::Spectral(c) = &o.packed else {
        panic!("spectral")
    };
    let Source::Spectral(t) = &b.source else {
        panic!("table")
    };
    assert_eq!(o.stats.ratio, c.stats.ratio);
    assert!(
        (o.stats.ratio - 16.0).abs() < 0.05 * 16.0,
        "{}",
        o.stats.ratio
    );
    let recon: Vec<f64> = reconstruct_all(c).iter().map(|v| v * c.scale).collect();
    let e = table_errors(&t.table, &recon);
    assert!((e.e_l2_percent - o.stats.e_l2_percent).abs() < 1e-9);
    assert_eq!(o.stats.kept, c.stats.kept);
    // The lobe is the candela of each triangle: the mean over the triangle of the IES
    // candela, so its solid-angle integral is the table's luminous flux.
    let lobe = o.lobe_original.as_ref().unwrap();
    let flux: f64 = lobe
        .values
        .iter()
        .zip(t.table.meshes[0].leaf_areas())
        .map(|(v, a)| f64::from(*v) * a)
        .sum();
    let want = waverad::quantity::edf::luminous_flux_lm(&t.table, GRID);
    assert!((flux - want).abs() < 1e-4 * want, "{flux} vs {want}");
    // Threshold mode with the eps the search found gives the same compression back.
    let mut q = o.params.clone();
    q.target = TargetMode::Thresholds;
    let o2 = compute(&b, &q, ViewDirs::default(), None).unwrap();
    assert_eq!(o2.stats.kept, o.stats.kept);
}

#[test]
fn spectra_brdfs_and_phase_functions_load_and_compress() {
    for input in [
        "cc:red",
        "cie:D65",
        "brdf:plastic:color=cc:red:ks=0.2:n=50",
        "phase:hg:g=0.5",
    ] {
        let kind = Kind::of(&Input::parse(input).unwrap());
        let mut p = small(kind);
        if kind == Kind::Spectrum {
            p.level = 0;
            p.basis = "auto".into();
        }
        let b = load(input, &p).unwrap();
        let o = compute(&b, &p, ViewDirs::default(), None).unwrap();
        assert!(
            o.stats.kept > 0 && o.stats.kept < o.stats.initial,
            "{input}"
        );
        assert!(o.stats.e_l2_percent.is_finite(), "{input}");
        if kind.has_incoming() {
            let e = o.error.as_ref().unwrap();
            assert_eq!(e.values.len(), e.domain.count(e.level));
            assert!(e.values.iter().all(|v| v.is_finite() && *v >= 0.0));
        }
    }
}

#[test]
fn a_spectrum_is_searched_by_the_chosen_criterion_and_light() {
    // The inspector's figures are the core's for the same options, and choosing by ΔE2000
    // under F11 gives a ΔE2000 no worse than choosing by e(L2) does.
    let mut p = small(Kind::Spectrum);
    p.level = 0;
    p.basis = "auto".into();
    p.target = TargetMode::Ratio;
    p.ratio = 10.0;
    let b = load("cc:light skin", &p).unwrap();
    let by_l2 = compute(&b, &p, ViewDirs::default(), None).unwrap();
    let mut q = p.clone();
    q.criterion = waverad::quantity::spectrum::Criterion::De2000;
    q.illuminant = "F11".into();
    let by_de = compute(&b, &q, ViewDirs::default(), None).unwrap();
    let Source::Spectrum {
        kind, spectrum: s, ..
    } = &b.source
    else {
        panic!("a spectrum")
    };
    let core = waverad::quantity::spectrum::compress_spectrum_with(
        waverad::wavelet::Planner::global(),
        s,
        *kind,
        &waverad::quantity::spectrum::BasisSpec::Auto,
        waverad::wavelet::compress::Target::Ratio(10.0),
        &waverad::quantity::spectrum::SearchOptions::new(q.criterion, "F11").unwrap(),
    )
    .unwrap();
    assert_eq!(by_de.stats.delta_e2000, Some(core.delta_e2000));
    assert_eq!(by_de.stats.kept, core.kept);
    // by_l2's ΔE is under D65; judge both under F11.
    let mut l2_f11 = p.clone();
    l2_f11.illuminant = "F11".into();
    let l2_under_f11 = compute(&b, &l2_f11, ViewDirs::default(), None).unwrap();
    assert_eq!(l2_under_f11.stats.e_l2_percent, by_l2.stats.e_l2_percent);
    assert!(by_de.stats.delta_e2000.unwrap() <= l2_under_f11.stats.delta_e2000.unwrap());
    assert!(by_de.stats.e_l2_percent >= by_l2.stats.e_l2_percent);
}

/// A measured RGB BRDF (RGL) in its 3-dimensional spectral space: the inspector shows its
/// spectra on the 80 wavelengths and its 3 coefficients (a panic before the spectrum view
/// projected spectra on the basis).
#[test]
fn an_rgl_brdf_loads_and_compresses_in_its_rgb_space() {
    let Some(path) = crate::gui::test_gpu::shared_data("brdf/rgl/satin_rosaline_rgb.bsdf") else {
        return;
    };
    let p = small(Kind::Brdf);
    let b = load(&path.to_string_lossy(), &p).unwrap();
    let o = compute(&b, &p, ViewDirs::default(), None).unwrap();
    assert!(o.stats.kept > 0 && o.stats.kept < o.stats.initial);
    let original = o.spectrum_original.as_ref().expect("the table's spectrum");
    assert_eq!(original.y.len(), 80);
    assert_eq!(o.coefficients.len(), 3);
    assert!(
        o.stats
            .basis
            .as_deref()
            .is_some_and(|b| b.starts_with("srgb"))
    );
}

#[test]
fn a_tighter_threshold_keeps_more_and_errs_less() {
    let p0 = small(Kind::Phase);
    let b = load("phase:hg:g=0.7", &p0).unwrap();
    let mut p = p0.clone();
    p.target = TargetMode::Thresholds;
    p.eps = vec![1e-1, 1e-1];
    let loose = compute(&b, &p, ViewDirs::default(), None).unwrap();
    p.eps = vec![1e-4, 1e-4];
    let tight = compute(&b, &p, ViewDirs::default(), None).unwrap();
    assert!(tight.stats.kept > loose.stats.kept);
    assert!(tight.stats.e_l2_percent < loose.stats.e_l2_percent);
}

#[test]
fn bad_inputs_name_what_is_wrong() {
    let dir = std::env::temp_dir().join(format!("waverad-gui-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("broken.ies");
    std::fs::write(&bad, "IESNA:LM-63-2002\nnot a luminaire\n").unwrap();
    let e = load(bad.to_str().unwrap(), &small(Kind::Edf))
        .err()
        .unwrap();
    assert!(format!("{e:#}").contains("broken.ies"), "{e:#}");
    let e = load("brdf:plastic:ks=banana", &small(Kind::Brdf))
        .err()
        .unwrap();
    assert!(format!("{e:#}").contains("ks"), "{e:#}");
    let e = load("cc:nonsense-patch", &small(Kind::Spectrum))
        .err()
        .unwrap();
    assert!(format!("{e:#}").contains("nonsense-patch"), "{e:#}");
}

#[test]
fn exported_assets_read_back_with_the_same_figures() {
    let p = small(Kind::Brdf);
    let b = load("brdf:ggx:copper:alpha=0.3", &p).unwrap();
    let o = compute(&b, &p, ViewDirs::default(), None).unwrap();
    let bytes = asset_bytes(&b, &o.packed);
    let (h, a) = asset::decode_with_header(&bytes, "mem").unwrap();
    assert_eq!(h.stats.as_ref().unwrap().kept, o.stats.kept);
    let Asset::Spectral(c2) = a else {
        panic!("spectral")
    };
    let Packed::Spectral(c) = &o.packed else {
        panic!("spectral")
    };
    // The asset's values are quantised to 1 % of the error budget's squared error (a
    // tenth of e(L2) in norm): over random direction pairs the two differ by about that.
    let (mut a1, mut a2) = (vec![0.0; 80], vec![0.0; 80]);
    let (mut num, mut den) = (0.0, 0.0);
    for d in waverad::quantity::dense::random_dirs(&c.meshes, 400, 3) {
        c.eval_with_scratch(&d, &mut a1, &mut c.scratch());
        c2.eval_with_scratch(&d, &mut a2, &mut c2.scratch());
        for (x, y) in a1.iter().zip(&a2) {
            num += (x - y).powi(2);
            den += x * x;
        }
    }
    let diff = 100.0 * (num / den).sqrt();
    let e = o.stats.e_l2_percent;
    assert!(
        diff <= 0.3 * e + 1e-4,
        "asset differs by {diff} %, e(L2) {e} %"
    );
}

#[test]
fn history_undoes_and_redoes_in_order() {
    let mut h = History::default();
    let mut p = Params::default_for(Kind::Edf);
    let a = p.clone();
    p.eps[0] = 0.5;
    h.record(a.clone());
    let b = p.clone();
    p.eps[1] = 0.25;
    h.record(b.clone());
    let c = p.clone();
    assert_eq!(h.undo(c.clone()), Some(b.clone()));
    assert_eq!(h.undo(b.clone()), Some(a.clone()));
    assert_eq!(h.undo(a.clone()), None);
    assert_eq!(h.redo(a.clone()), Some(b.clone()));
    assert_eq!(h.redo(b.clone()), Some(c.clone()));
    assert!(!h.can_redo());
}

#[test]
fn a_live_outcome_refines_to_the_full_computation() {
    // A live BRDF outcome carries the index's e(L2) and no e(L1) or timing; its refinement
    // is the one-call computation, figure for figure, and the table's exact error.
    let mut p = small(Kind::Brdf);
    p.ratio = 24.0;
    let b = load("brdf:plastic:color=cc:red:ks=0.2:n=20", &p).unwrap();
    let view = ViewDirs::default();
    let live = compute_live(&b, &p, view, None).unwrap();
    assert!(!live.refined);
    assert!(live.stats.e_l1_percent.is_nan());
    assert!(live.stats.reconstruction_us.is_nan());
    assert!(live.stats.e_l2_percent.is_finite());
    let refined = refine(&b, &live, view).expect("a live outcome refines");
    assert!(refined.refined);
    assert!(refine(&b, &refined, view).is_none(), "refined once");
    let full = compute(&b, &p, view, None).unwrap();
    assert_eq!(refined.stats.kept, full.stats.kept);
    assert_eq!(refined.stats.e_l1_percent, full.stats.e_l1_percent);
    assert_eq!(refined.stats.e_l2_percent, full.stats.e_l2_percent);
    assert_eq!(
        refined.stats.xyz_error_percent,
        full.stats.xyz_error_percent
    );
    assert_eq!(refined.lobe_compressed, full.lobe_compressed);
    let (Packed::Spectral(c), Source::Spectral(t)) = (&refined.packed, &b.source) else {
        panic!("spectral")
    };
    let recon: Vec<f64> = reconstruct_all(c).iter().map(|v| v * c.scale).collect();
    let e = table_errors(&t.table, &recon);
    assert!((e.e_l2_percent - refined.stats.e_l2_percent).abs() < 1e-9);
    assert!((e.e_l1_percent - refined.stats.e_l1_percent).abs() < 1e-9);
    // The live figure is the coefficient-domain one, before the clamp and albedo scale: near
    // the exact figure for this smooth BRDF, not equal to it.
    assert!(
        (live.stats.e_l2_percent - refined.stats.e_l2_percent).abs()
            < 0.25 * refined.stats.e_l2_percent + 0.05,
        "{} vs {}",
        live.stats.e_l2_percent,
        refined.stats.e_l2_percent
    );
    // The spectrum at the picked direction is the compressed form's evaluation there (to the
    // f32 rounding of the evaluation layout's values).
    let Some(picked) = live.picked else {
        panic!("a picked direction")
    };
    let mut at = vec![0.0; GRID.len];
    c.eval_with_scratch(&[view.incoming, picked], &mut at, &mut c.scratch());
    let shown = &refined.spectrum_compressed.as_ref().unwrap().y;
    for (a, b) in at.iter().zip(shown) {
        assert!((a - b).abs() <= 1e-6 * (1.0 + a.abs()), "{a} vs {b}");
    }
}

#[test]
fn the_lossless_reference_is_the_table() {
    let root = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/luminaires/waverad_downlight.ies"
    );
    let b = load(root, &small(Kind::Edf)).unwrap();
    let Source::Spectral(t) = &b.source else {
        panic!("table")
    };
    let c = t.lossless();
    let recon = reconstruct_all(&*c);
    let e = table_errors(&t.table, &recon);
    // Every coefficient kept, stored as f32: the table to f32 rounding (a threshold of 0
    // that dropped anything would show here as a visible error).
    assert!(e.e_l2_percent < 1e-4, "{}", e.e_l2_percent);
}

#[test]
fn a_level_5_brdf_is_estimated_at_its_size() {
    // From a level-2×2 build: 4096 × 4096 leaves of 80 values at level 5×5.
    let b = load("brdf:plastic:color=cc:red:ks=0.2:n=20", &small(Kind::Brdf)).unwrap();
    let e = b.estimate(5).expect("a directional quantity");
    let leaves = 4096u64 * 4096;
    assert_eq!(e.values, leaves * 80);
    assert_eq!(e.bytes, leaves * 80 * 8 + leaves * 24);
    assert!(e.bytes > LARGE_JOB_BYTES);
    assert!(b.estimate(2).unwrap().bytes < LARGE_JOB_BYTES);
    assert!(e.secs >= b.build_secs);
}

#[test]
fn a_vertex_basis_edf_asset_opens_in_the_inspector() {
    // Written by `compress --kind edf --sphere-basis butterfly`: the inspector's outcome of
    // the asset keeps its kept count and shows its reconstruction (the triangle averages).
    use waverad::quantity::sphere_basis::SphereChoice;
    use waverad::wavelet::lifting::VertexBasis;
    let ies = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/luminaires/waverad_downlight.ies");
    let grid = waverad::spectrum::WavelengthGrid::VISIBLE_80;
    let e = waverad::quantity::edf::build_from_ies(
        &ies,
        "D65",
        3,
        grid,
        "haar",
        waverad::wavelet::Mode::Periodization,
        None,
    )
    .unwrap();
    let (c, _) = e.compress(
        &waverad::quantity::pipeline::default_settings(2),
        waverad::quantity::pipeline::CompressionTarget::Ratio(20.0),
        SphereChoice::Vertex(VertexBasis::Butterfly),
    );
    let path = std::env::temp_dir().join(format!("waverad-vertex-{}.wvr", std::process::id()));
    asset::write(
        &path,
        &asset::encode_directional(&c, Some(grid), Default::default()),
    )
    .unwrap();
    let p = Params::default_for(Kind::Edf);
    let b = load(path.to_str().unwrap(), &p).unwrap();
    let o = compute(&b, &p, ViewDirs::default(), None).unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!(o.stats.kept, c.stats.kept);
    let Packed::Spectral(shown) = &o.packed else {
        panic!("spectral")
    };
    assert_eq!(shown.bases[0].name(), "butterfly");
    let (a, z) = (shown.slice(None), c.slice(None));
    let peak = z.iter().fold(0.0f64, |m, v| m.max(*v));
    assert!(a.iter().zip(&z).all(|(x, y)| (x - y).abs() <= 0.01 * peak));
}

#[test]
fn the_sphere_basis_of_an_edf_is_the_one_asked_for() {
    // The compression panel's sphere basis: each choice gives the core's compression in that
    // basis (BuiltEdf::compress, as `compress --sphere-basis`), at the ratio target, and
    // `auto` the most accurate of the three.
    let (b, mut p) = downlight(20.0);
    let mut errors = Vec::new();
    for name in ["haar", "linear", "butterfly"] {
        p.sphere = name.into();
        let o = compute(&b, &p, ViewDirs::default(), None).unwrap();
        let Packed::Spectral(c) = &o.packed else {
            panic!("spectral")
        };
        assert_eq!(c.bases[0].name(), name);
        // The live outcome of a vertex basis is already exact (no second exact pass).
        let live = compute_live(&b, &p, ViewDirs::default(), None).unwrap();
        assert_eq!(live.refined, name != "haar", "{name}");
        assert!(
            (o.stats.ratio - 20.0).abs() < 0.05 * 20.0,
            "{name}: {}",
            o.stats.ratio
        );
        assert_eq!(o.stats.e_l2_percent, c.stats.e_l2_percent);
        let shown = o.stats.basis.clone().unwrap_or_default();
        assert_eq!(
            shown.contains(&format!("sphere {name}")),
            name != "haar",
            "{shown}"
        );
        errors.push((c.stats.e_l2_percent, name));
    }
    p.sphere = "auto".into();
    let o = compute(&b, &p, ViewDirs::default(), None).unwrap();
    let Packed::Spectral(c) = &o.packed else {
        panic!("spectral")
    };
    let best = errors.iter().min_by(|a, b| a.0.total_cmp(&b.0)).unwrap();
    assert_eq!(c.bases[0].name(), best.1, "{errors:?}");
    // A BRDF ignores it (Haar on both hemispheres).
    let mut q = small(Kind::Brdf);
    q.sphere = "butterfly".into();
    let b = load("ggx:gold:alpha=0.3", &q).unwrap();
    let o = compute(&b, &q, ViewDirs::default(), None).unwrap();
    let Packed::Spectral(c) = &o.packed else {
        panic!("spectral")
    };
    assert!(c.bases.iter().all(|s| s.name() == "haar"));
}

#[test]
fn a_mu_only_phase_asset_opens_with_its_curves_and_figures() {
    // The shipped hazy-Mie μ-only asset (tools/fog_scene.sh): its curves are the asset's own
    // evaluation, its figures the ones it carries, and it exports to the same asset.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/scenes/hazy_phase.wvr"
    );
    let (_, direct) = asset::read(
        std::path::Path::new(path),
        &waverad::io::Limits::for_assets(),
    )
    .unwrap();
    let Asset::PhaseMu(c) = direct else {
        panic!("μ-only")
    };
    let p = Params::default_for(Kind::Phase);
    let b = load(path, &p).unwrap();
    assert_eq!(b.kind, Kind::Phase);
    let o = compute(&b, &p, ViewDirs::default(), None).unwrap();
    assert!(matches!(o.packed, Packed::PhaseMu(_)));
    assert_eq!(o.stats.kind, "phase (μ-only)");
    assert_eq!(o.stats.kept, c.stats.kept);
    assert!((o.stats.e_l2_percent - c.stats.e_l2_percent).abs() < 1e-12);
    assert!(o.stats.reconstruction_us > 0.0);
    // Three wavelengths, θ from 0° to 180°; the forward and backward values are log10 of
    // the asset's evaluation at μ = 1 and −1.
    let g = c.grid;
    assert_eq!(o.polar.len(), 3);
    let (fwd, back) = (c.eval(1.0), c.eval(-1.0));
    for (curve, j) in o.polar.iter().zip([0, g.len / 2, g.len - 1]) {
        assert_eq!(curve.x.first(), Some(&0.0));
        assert_eq!(curve.x.last(), Some(&180.0));
        assert!(
            (curve.y[0] - fwd[j].log10()).abs() < 1e-12,
            "{}",
            curve.name
        );
        assert!((curve.y.last().unwrap() - back[j].log10()).abs() < 1e-12);
    }
    // Nishita's hazy Mie, 1 + 9((1 + μ)/2)^8, is 9.7 times higher forward than at 90°.
    assert!(o.polar[0].y[0] > o.polar[0].y[180] + 0.5);
    // The spectra at 0°, 90° and 180°, each over its mean: they average to 1.
    assert_eq!(o.spectra.len(), MU_SPECTRUM_ANGLES.len());
    for s in &o.spectra {
        assert_eq!(s.x.len(), g.len);
        let mean = s.y.iter().sum::<f64>() / s.y.len() as f64;
        assert!((mean - 1.0).abs() < 1e-9, "{}: mean {mean}", s.name);
    }
    let bytes = asset_bytes(&b, &o.packed);
    let Asset::PhaseMu(back) = asset::decode(&bytes, "mem").unwrap() else {
        panic!("μ-only")
    };
    assert_eq!(back.stats.kept, c.stats.kept);
    let (a, z) = (back.eval(0.3), c.eval(0.3));
    assert!(
        a.iter()
            .zip(&z)
            .all(|(x, y)| (x - y).abs() <= 1e-3 * y.abs().max(1e-9))
    );
}
