//! Physically valid after compression, at 20:1: the luminous flux of a compressed EDF against
//! its table's and its IES file's, ∫p dω of a compressed phase function, the reciprocity error
//! of a compressed BRDF, and its largest albedo against the source's. Each test prints its
//! figures (`cargo test --test physical_validity -- --nocapture`).

use std::path::PathBuf;

use waverad::quantity::directional::{
    QuantityKind, Tabulated, leaf_samples, max_albedo, reconstruct_all,
};
use waverad::quantity::edf::{build_from_ies, luminous_flux_lm};
use waverad::quantity::pipeline::{
    CompressionTarget, build_brdf, build_phase, compress_to, default_settings,
};
use waverad::spectrum::WavelengthGrid;
use waverad::wavelet::Mode;

mod common;

const RATIO: f64 = 20.0;

fn demo_ies() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/luminaires/waverad_downlight.ies")
}

#[test]
fn compressed_edf_keeps_the_luminous_flux() {
    let grid = WavelengthGrid::VISIBLE_80;
    let e = build_from_ies(
        &demo_ies(),
        "D65",
        4,
        grid,
        "auto",
        Mode::Periodization,
        None,
    )
    .unwrap();
    // Every spherical basis: Haar on the level-4 triangles, and the lifted vertex bases one
    // level finer, averaged onto the same triangles (DESIGN §3.2).
    for choice in waverad::quantity::sphere_basis::ALL_BASES {
        let (c, _) = e.compress(
            &default_settings(2),
            CompressionTarget::Ratio(RATIO),
            choice,
        );
        edf_flux_check(&e, &c, grid);
    }
}

fn edf_flux_check(
    e: &waverad::quantity::edf::BuiltEdf,
    c: &waverad::quantity::directional::Compressed<Vec<f64>>,
    grid: WavelengthGrid,
) {
    assert!((c.stats.ratio - RATIO).abs() <= 0.01 * RATIO);
    let recon = reconstruct_all(c);
    let t = Tabulated {
        kind: QuantityKind::Edf,
        meshes: c.meshes.clone(),
        leaves: recon
            .chunks(grid.len)
            .map(|s| s.iter().map(|v| v * c.scale).collect())
            .collect(),
    };
    let flux = luminous_flux_lm(&t, grid);
    let (ies, _) = waverad::io::ies::read(&demo_ies(), &waverad::io::Limits::default()).unwrap();
    let file = ies.flux_lm();
    let rel = (flux - e.flux_lm).abs() / e.flux_lm;
    println!(
        "EDF L4 ({}) at {:.1}:1: compressed {flux:.3} lm, table {:.3} lm, IES file {file:.3} lm; \
         compressed vs table {:.4} %, vs file {:.4} %",
        c.bases[0].name(),
        c.stats.ratio,
        e.flux_lm,
        100.0 * rel,
        100.0 * (flux - file).abs() / file
    );
    assert!(rel < 0.005, "flux changed by {:.3} %", 100.0 * rel);
    assert!((flux - file).abs() / file < 0.01);
}

#[test]
fn compressed_phase_function_integrates_to_one() {
    let p = waverad::phase::PhaseFunction::parse("hg:g=0.8").unwrap();
    let b = build_phase("hg:g=0.8".into(), move |mu| p.eval(mu), 4);
    let c = compress_to(
        &b.table,
        &b.transformed,
        &default_settings(2),
        None,
        CompressionTarget::Ratio(RATIO),
    );
    assert!((c.stats.ratio - RATIO).abs() <= 0.01 * RATIO);
    let recon = reconstruct_all(&c);
    let n = c.meshes[1].len();
    let areas = c.meshes[1].leaf_areas();
    let integral = |row: &[f64]| -> f64 { row.iter().zip(areas).map(|(v, a)| v * a).sum() };
    let (mut worst, mut mean, mut worst_table) = (0.0f64, 0.0, 0.0f64);
    for (i, row) in recon.chunks(n).enumerate() {
        let table_row = &b.table.leaves[i * n..(i + 1) * n];
        let d = (c.scale * integral(row) - 1.0).abs();
        // Cauchy–Schwarz: |∫(p̃ − p) dω| ≤ √(4π) ‖p̃ − p‖ over the row, with ∫p dω ≈ 1.
        let l2: f64 = row
            .iter()
            .zip(table_row)
            .zip(areas)
            .map(|((r, t), a)| a * (c.scale * r - t).powi(2))
            .sum::<f64>()
            .sqrt();
        let t_int = integral(table_row);
        assert!(
            (c.scale * integral(row) - t_int).abs()
                <= (4.0 * std::f64::consts::PI).sqrt() * l2 + 1e-12,
            "row {i}"
        );
        worst = worst.max(d);
        mean += d / c.meshes[0].len() as f64;
        worst_table = worst_table.max((t_int - 1.0).abs());
    }
    println!(
        "HG g=0.8 L4 at {:.1}:1 (e(L2) {:.2} %): |∫p dω − 1| max {worst:.2e}, mean {mean:.2e} (table max {worst_table:.2e})",
        c.stats.ratio, c.stats.e_l2_percent
    );
    assert!(worst_table < 1e-3);
    // The measured figures at 20:1 (max 2.9 %, the mean far lower): a regression guard.
    assert!(worst < 0.05, "∫p dω off by {worst}");
    assert!(mean < 0.01, "∫p dω off by {mean} on average");
}

#[test]
fn compressed_brdf_stays_reciprocal_and_within_the_albedo() {
    let grid = WavelengthGrid::parse("380:775:5").unwrap();
    let mut specs = vec![
        "ggx:gold:alpha=0.2".to_string(),
        "plastic:color=cc:red:ks=0.3:n=60".to_string(),
    ];
    // A measured RGB material, in its own 3-dimensional spectral space (DESIGN §3.3).
    if let Some(p) = common::shared("brdf/rgl/satin_rosaline_rgb.bsdf") {
        specs.push(p.to_str().expect("a UTF-8 path").to_string());
    }
    for spec in &specs {
        let b = build_brdf(spec, grid, 3, 3, "auto", Mode::Periodization).unwrap();
        let c = compress_to(
            &b.table,
            &b.transformed,
            &default_settings(3),
            Some(b.plan.clone()),
            CompressionTarget::Ratio(RATIO),
        );
        let m = c.value_len();
        let n = c.meshes[0].len();
        let recon: Vec<f64> = reconstruct_all(&c).iter().map(|v| v * c.scale).collect();
        let spectrum = |i: usize| leaf_samples(&b.table.leaves[i], Some(&b.plan)).into_owned();
        let table: Vec<f64> = (0..b.table.leaves.len()).flat_map(spectrum).collect();
        let areas = c.meshes[0].leaf_areas();
        // Relative, solid-angle weighted asymmetry ‖f(i, o) − f(o, i)‖ / ‖f‖.
        let asym = |v: &[f64]| -> f64 {
            let (mut num, mut den) = (0.0, 0.0);
            for i in 0..n {
                for o in 0..n {
                    let w = areas[i] * areas[o];
                    for k in 0..m {
                        let a = v[(i * n + o) * m + k];
                        let t = v[(o * n + i) * m + k];
                        num += w * (a - t).powi(2);
                        den += w * a * a;
                    }
                }
            }
            100.0 * (num / den).sqrt()
        };
        let (r_c, r_t) = (asym(&recon), asym(&table));
        let a_in = max_albedo(&b.table, spectrum);
        let a_out = max_albedo(&b.table, |i| recon[i * m..(i + 1) * m].to_vec());
        let spec = std::path::Path::new(spec)
            .file_name()
            .map_or(spec.clone(), |n| n.to_string_lossy().into_owned());
        println!(
            "{spec} L3x3 at {:.1}:1: reciprocity error {r_c:.3} % (table {r_t:.3} %, e(L2) {:.3} %); \
             largest albedo {a_out:.5} vs source table {a_in:.5}",
            c.stats.ratio, c.stats.e_l2_percent
        );
        // f̃ − f̃ᵀ = (f̃ − f) − (f̃ − f)ᵀ + (f − fᵀ): at most twice the error plus the table's.
        assert!(r_c <= 2.0 * c.stats.e_l2_percent + r_t + 1e-9);
        assert!(a_out <= a_in * (1.0 + 1e-12), "{a_out} > {a_in}");
    }
}
