//! Criterion benches of directional quantities (DESIGN §3.5 timings): one spectrum (80 λ)
//! reconstructed at a random direction pair from a 95 %-compressed level-4 spectral BRDF, at
//! a random direction from a 95 %-compressed level-4 EDF, and the analysis (generic transform)
//! of a level-4 × level-4 × 80 λ BRDF on all cores. Also the phases of an evaluation (the
//! path walks of both directions; one 1D synthesis, and one in each spectral basis of `bench
//! all`'s BRDF and EDF), the decoding of the BRDF's asset, and the re-threshold of the BRDF
//! from its kept threshold index at 8:1, 20:1 and 64:1.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;
use waverad::quantity::asset;
use waverad::quantity::directional::{
    QuantityKind, index_for, ratio_from_index, rethreshold, transform,
};
use waverad::quantity::pipeline::{
    CompressionTarget, build_analytic_brdf, compress_to, default_settings,
};
use waverad::quantity::sources::directional_from_fn;
use waverad::spectrum::WavelengthGrid;
use waverad::wavelet::Mode;
use waverad::wavelet::octa::Domain;
use waverad::wavelet::sphere::PathWeight;
use waverad::wavelet::{Planner, dwt};

fn dirs(n: usize, hemi: bool) -> Vec<DVec3> {
    let mut s: u64 = 7;
    let mut next = move || {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let z = if hemi { next() } else { 2.0 * next() - 1.0 };
            let p = std::f64::consts::TAU * next();
            let r = (1.0 - z * z).sqrt();
            DVec3::new(r * p.cos(), r * p.sin(), z)
        })
        .collect()
}

fn brdf(c: &mut Criterion) {
    let grid = WavelengthGrid::VISIBLE_80;
    let b = build_analytic_brdf(
        "plastic:color=cc:red:ks=0.2:n=100",
        grid,
        4,
        4,
        "haar",
        Mode::Periodization,
    )
    .unwrap();
    let comp = compress_to(
        &b.table,
        &b.transformed,
        &default_settings(3),
        Some(b.plan.clone()),
        CompressionTarget::Ratio(20.0),
    );
    let wi = dirs(4096, true);
    let wo = dirs(4096, true);
    let mut s = comp.scratch();
    let mut out = vec![0.0; 80];
    let mut i = 0;
    c.bench_function(
        "BRDF L4xL4x80, 95% compressed: one spectrum at a random pair",
        |bch| {
            bch.iter(|| {
                i = (i + 1) & 4095;
                comp.eval_with_scratch(&[wi[i], wo[(i * 7) & 4095]], &mut out, &mut s);
                black_box(&out);
            })
        },
    );
    let mut p0 = [PathWeight {
        index: 0,
        weight: 0.0,
    }; 64];
    let mut p1 = p0;
    c.bench_function("BRDF phase: path weights of both directions", |bch| {
        bch.iter(|| {
            i = (i + 1) & 4095;
            let n0 = comp.meshes[0].path_weights(wi[i], &mut p0);
            let n1 = comp.meshes[1].path_weights(wo[(i * 7) & 4095], &mut p1);
            black_box((n0, n1, &p0, &p1));
        })
    });
    let plan = b.plan.clone();
    let mut acc: Vec<f64> = (0..plan.coeff_len())
        .map(|k| 1.0 / (1 + k) as f64)
        .collect();
    let mut scratch = vec![0.0; plan.scratch_len()];
    c.bench_function(
        "BRDF phase: one synthesis (haar periodization L6, 80 λ)",
        |bch| {
            bch.iter(|| {
                acc[0] += 1e-9;
                plan.synthesize_with_scratch(black_box(&acc), &mut out, &mut scratch);
                black_box(&out);
            })
        },
    );
    // The spectral bases `bench all`'s quantities get: the GGX BRDF's (non-periodized) and
    // the demo downlight's (periodized, 6 taps), DESIGN §3.3 "1D synthesis speed".
    let mut g = c.benchmark_group("synthesis");
    for (basis, mode) in [("bior3.1", Mode::Symmetric), ("coif1", Mode::Periodization)] {
        let p = Planner::global().plan(basis, mode, 80, 4).unwrap();
        let x: Vec<f64> = (0..p.coeff_len()).map(|k| 1.0 / (1 + k) as f64).collect();
        let mut y = vec![0.0; p.samples()];
        let mut sc = vec![0.0; p.scratch_len()];
        g.bench_function(format!("{}, 80 λ", p.describe()), |bch| {
            bch.iter(|| {
                p.synthesize_with_scratch(black_box(&x), &mut y, &mut sc);
                black_box(&y);
            })
        });
    }
    g.finish();
    let bytes = asset::encode_directional(&comp, Some(grid), asset::Metadata::default());
    let mut g = c.benchmark_group("asset");
    g.sample_size(20);
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function(
        format!(
            "decode the BRDF's asset ({:.1} MB, checksum + validate + decode)",
            bytes.len() as f64 / 1e6
        ),
        |bch| bch.iter(|| black_box(asset::decode(black_box(&bytes), "bench.wvr").unwrap())),
    );
    g.finish();
    // Re-threshold from a kept index (issue 12: ≤ 50 ms at 8:1 and above).
    let settings = default_settings(3);
    let index = index_for(&b.transformed, &settings, Some(plan.clone()));
    let mut g = c.benchmark_group("rethreshold");
    g.sample_size(20);
    for r in [8.0, 20.0, 64.0] {
        let probe = ratio_from_index(&b.table, &index, &settings, Some(plan.clone()), r);
        g.bench_function(
            format!("re-threshold L4xL4x80 from the index at {r}:1"),
            |bch| {
                bch.iter(|| {
                    black_box(rethreshold(
                        &b.table,
                        &index,
                        &probe.settings,
                        Some(plan.clone()),
                    ))
                })
            },
        );
    }
    g.finish();
    drop(index);
    let mut g = c.benchmark_group("analysis");
    g.sample_size(10);
    g.bench_function("generic transform of a L4xL4x80 BRDF (all cores)", |bch| {
        bch.iter(|| black_box(transform(&b.table)))
    });
    g.finish();
}

fn edf(c: &mut Criterion) {
    let grid = WavelengthGrid::VISIBLE_80;
    let t = directional_from_fn(QuantityKind::Edf, Domain::Sphere, 4, 3, |d| {
        let lobe = d.z.max(0.0).powi(6) + 0.05;
        (0..80).map(|k| lobe * (0.5 + k as f64 / 160.0)).collect()
    });
    let plan = Planner::global()
        .plan(
            "haar",
            Mode::Periodization,
            grid.len,
            dwt::deepest_level(80),
        )
        .unwrap();
    let q = transform(&t);
    let comp = compress_to(
        &t,
        &q,
        &default_settings(2),
        Some(plan),
        CompressionTarget::Ratio(20.0),
    );
    let d = dirs(4096, false);
    let mut s = comp.scratch();
    let mut out = vec![0.0; 80];
    let mut i = 0;
    c.bench_function(
        "EDF L4x80, 95% compressed: one spectrum at a random direction",
        |bch| {
            bch.iter(|| {
                i = (i + 1) & 4095;
                comp.eval_with_scratch(&[d[i]], &mut out, &mut s);
                black_box(&out);
            })
        },
    );
}

fn sampling(c: &mut Criterion) {
    use waverad::sampling::{Fallback, SamplingTree};
    use waverad::wavelet::sphere::SphereMesh;
    let mesh = SphereMesh::shared(Domain::Hemisphere, 4);
    let w: Vec<f64> = mesh
        .leaf_triangles()
        .iter()
        .zip(&mesh.projected)
        .map(|(t, p)| {
            (t.centroid()
                .dot(DVec3::new(0.4, 0.0, 0.9165))
                .max(0.0)
                .powi(40)
                + 0.02)
                * p
        })
        .collect();
    let tree = SamplingTree::new(mesh, &w, 4, 0.05, Fallback::Cosine);
    let mut s: u64 = 1;
    let mut u = move || {
        s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let us: Vec<[f64; 3]> = (0..4096).map(|_| [u(), u(), u()]).collect();
    let mut i = 0;
    c.bench_function(
        "wavelet tree sample + pdf, level 4 hemisphere (one thread)",
        |b| {
            b.iter(|| {
                i = (i + 1) & 4095;
                black_box(tree.sample(us[i]))
            })
        },
    );
}

criterion_group!(benches, brdf, edf, sampling);
criterion_main!(benches);
