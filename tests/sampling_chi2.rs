//! χ² suite of the wavelet sampling hierarchy (DESIGN §4): the density each sampler reports is
//! the one it draws from. Pearson tests on θ/φ histograms (Mitsuba/pbrt style), low-expectation
//! cells merged, family significance 0.01 with a Šidák correction over all configurations.
//! Also: the estimator of the reflected integral is unbiased.

use glam::DVec3;
use waverad::quantity::pipeline::{
    CompressionTarget, build_analytic_brdf, build_brdf, compress_to, default_settings,
};
use waverad::sampling::chi2::{chi2_test, sidak};
use waverad::sampling::{SamplingTree, brdf_tree};
use waverad::spectrum::WavelengthGrid;
use waverad::wavelet::Mode;

mod common;

const TESTS: usize = 32;

fn dir(theta_deg: f64) -> DVec3 {
    let t = theta_deg.to_radians();
    DVec3::new(t.sin(), 0.0, t.cos())
}

fn check(name: &str, tree: &SamplingTree, seed: u64) {
    check_over(name, tree, seed, std::f64::consts::FRAC_PI_2, 10);
}

/// The χ² test of `tree` over θ ∈ [0, θmax] in `theta_bins` bins (20 in φ).
fn check_over(name: &str, tree: &SamplingTree, seed: u64, theta_max: f64, theta_bins: usize) {
    let r = chi2_test(
        |u| tree.sample(u).map(|s| s.dir),
        |d| tree.pdf(d),
        theta_max,
        theta_bins,
        20,
        100_000,
        seed,
    );
    let alpha = sidak(0.01, TESTS);
    assert_eq!(r.failures, 0, "{name}: samples outside the support");
    assert!(
        r.p_value > alpha,
        "{name}: χ² = {:.1} with {} dof, p = {:.2e} < {alpha:.2e}",
        r.statistic,
        r.dof,
        r.p_value
    );
}

#[test]
fn analytic_brdfs_at_several_incidences_and_levels() {
    let grid = WavelengthGrid::parse("400:700:20").unwrap();
    let mut n = 0;
    let specs = [
        "plastic:ks=0.5:n=60",
        "ward:rs=0.4:ax=0.1:ay=0.3",
        "ggx:copper:alpha=0.2",
        "velvet:r=0.3",
        "retro:n=30",
        "lambert",
    ];
    for (k, spec) in specs.iter().enumerate() {
        let b = build_analytic_brdf(spec, grid, 2, 4, "haar", Mode::Periodization).unwrap();
        let c = compress_to(
            &b.table,
            &b.transformed,
            &default_settings(3),
            Some(b.plan.clone()),
            CompressionTarget::Ratio(16.0),
        );
        let cases: &[(f64, usize)] = match k {
            0 => &[(0.0, 4), (45.0, 3), (80.0, 4), (89.0, 2)],
            1 => &[(30.0, 4), (75.0, 1)],
            2 => &[(10.0, 4), (60.0, 0), (85.0, 4)],
            3 => &[(20.0, 4), (70.0, 2)],
            4 => &[(40.0, 4), (88.0, 3)],
            _ => &[(50.0, 4)],
        };
        for &(theta, stop) in cases {
            let tree = brdf_tree(&c, grid, dir(theta), stop, 0.1);
            check(
                &format!("{spec} θi={theta} stop={stop}"),
                &tree,
                1000 + n as u64,
            );
            n += 1;
        }
    }
    assert!(n >= 14);
}

#[test]
fn measured_brdf() {
    let Some(path) = common::shared("brdf/rgl/satin_rosaline_rgb.bsdf") else {
        return;
    };
    let grid = WavelengthGrid::parse("400:700:20").unwrap();
    let b = build_brdf(
        path.to_str().expect("a UTF-8 path"),
        grid,
        2,
        4,
        "haar",
        Mode::Periodization,
    )
    .unwrap();
    let c = compress_to(
        &b.table,
        &b.transformed,
        &default_settings(3),
        Some(b.plan.clone()),
        CompressionTarget::Ratio(16.0),
    );
    for (i, (theta, stop)) in [(15.0, 4), (60.0, 3), (85.0, 4)].iter().enumerate() {
        check(
            &format!("RGL satin θi={theta} stop={stop}"),
            &brdf_tree(&c, grid, dir(*theta), *stop, 0.05),
            77 + i as u64,
        );
    }
}

#[test]
fn ies_luminaire_emission() {
    use waverad::io::Limits;
    use waverad::quantity::directional::transform;
    use waverad::quantity::edf::{SpdChoice, edf_from_candela};
    use waverad::sampling::edf_tree;
    let Some(dir) = common::shared("ies") else {
        return;
    };
    let grid = WavelengthGrid::parse("400:700:20").unwrap();
    let spd = SpdChoice::parse("D65").spectrum(grid).unwrap();
    let files = [
        ("erco_33519000_37x73_2002.ies", 4),
        ("rab_prt70_roadway_quad.ies", 3),
        ("lithonia_esg_hqm_1991.ies", 2),
        ("bega_84658k4_h90-270_1995.ies", 4),
        ("aec_italo1_181x73.ies", 0),
    ];
    for (i, (f, stop)) in files.iter().enumerate() {
        let (ies, _) = waverad::io::ies::read(&dir.join(f), &Limits::default()).unwrap();
        let t = edf_from_candela(|d| ies.candela(d), &spd, 4, 2).unwrap();
        let plan = waverad::quantity::pipeline::named_spectral_plan(
            "haar",
            Mode::Periodization,
            grid.len,
            None,
        )
        .unwrap();
        let q = transform(&t);
        let c = compress_to(
            &t,
            &q,
            &default_settings(2),
            Some(plan),
            CompressionTarget::Ratio(16.0),
        );
        let tree = edf_tree(&c, grid, *stop, 0.05);
        check_over(
            &format!("{f} stop {stop}"),
            &tree,
            500 + i as u64,
            std::f64::consts::PI,
            20,
        );
    }
}

#[test]
fn vertex_basis_luminaire_emission() {
    // The demo downlight's EDF in the lifted bases: the tree is built from the reconstructed
    // triangle averages, so its pdf is exact whatever the basis (DESIGN §4).
    use waverad::quantity::sphere_basis::SphereChoice;
    use waverad::sampling::edf_tree;
    use waverad::wavelet::lifting::VertexBasis;
    let grid = WavelengthGrid::parse("400:700:20").unwrap();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/luminaires/waverad_downlight.ies");
    let e = waverad::quantity::edf::build_from_ies(
        &path,
        "D65",
        4,
        grid,
        "haar",
        Mode::Periodization,
        None,
    )
    .unwrap();
    for (i, b) in VertexBasis::ALL.into_iter().enumerate() {
        let (c, _) = e.compress(
            &default_settings(2),
            CompressionTarget::Ratio(16.0),
            SphereChoice::Vertex(b),
        );
        assert_eq!(c.bases[0].name(), b.name());
        let tree = edf_tree(&c, grid, 4, 0.05);
        check_over(
            &format!("{b:?}"),
            &tree,
            900 + i as u64,
            std::f64::consts::PI,
            20,
        );
    }
}

#[test]
fn estimator_is_unbiased() {
    // E[f(ω)·cos θ / pdf(ω)] over tree samples equals Σ_T f_T·Ω⊥_T of the represented
    // (piecewise-constant, clamped) BRDF, for every stopping level.
    use rand::{RngExt, SeedableRng};
    let grid = WavelengthGrid::parse("400:700:20").unwrap();
    let b = build_analytic_brdf(
        "plastic:ks=0.6:n=40",
        grid,
        2,
        4,
        "haar",
        Mode::Periodization,
    )
    .unwrap();
    let c = compress_to(
        &b.table,
        &b.transformed,
        &default_settings(3),
        Some(b.plan.clone()),
        CompressionTarget::Ratio(8.0),
    );
    let wi = dir(35.0);
    let lum = waverad::sampling::luminance(&c.slice(Some(wi)), Some(grid));
    let mesh = c.meshes[1].clone();
    let exact: f64 = lum.iter().zip(&mesh.projected).map(|(l, p)| l * p).sum();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
    for stop in 0..=4 {
        let tree = brdf_tree(&c, grid, wi, stop, 0.1);
        let n = 200_000;
        let (mut sum, mut sum2) = (0.0, 0.0);
        for _ in 0..n {
            let s = tree
                .sample([rng.random(), rng.random(), rng.random()])
                .unwrap();
            let leaf = mesh.locate(s.dir).unwrap().index as usize;
            let f = lum[leaf] * s.dir.z / s.pdf;
            sum += f;
            sum2 += f * f;
        }
        let mean = sum / n as f64;
        let sd = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
        assert!(
            (mean - exact).abs() < 4.0 * sd + 1e-12,
            "stop {stop}: {mean} vs {exact} (σ {sd})"
        );
    }
}
