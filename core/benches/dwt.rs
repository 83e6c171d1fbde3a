//! Criterion benches of the 1D transform: decomposition + reconstruction of 80-sample spectra
//! in batches of 10⁵ (the workload `tools/bench_vs_pywt.py` times in PyWavelets), and the
//! reconstruction of one spectrum from N kept coefficients.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use waverad::wavelet::compress::Target;
use waverad::wavelet::{Mode, Planner, compress};

const BATCH: usize = 100_000;
const N: usize = 80;

/// Deterministic smooth-plus-noise spectra (an LCG, so the bench needs no RNG crate).
fn batch() -> Vec<f64> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    (0..BATCH * N)
        .map(|i| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            let noise = (state >> 11) as f64 / (1u64 << 53) as f64;
            let t = (i % N) as f64 / N as f64;
            0.5 + 0.4 * (6.0 * t).sin() + 0.05 * noise
        })
        .collect()
}

fn dec_rec(c: &mut Criterion) {
    let data = batch();
    let planner = Planner::new();
    let mut g = c.benchmark_group("dec+rec 80 samples x 1e5");
    g.sample_size(10);
    g.throughput(Throughput::Elements(BATCH as u64));
    for (name, mode, level) in [
        ("haar", Mode::Periodization, 3),
        ("db4", Mode::Periodization, 3),
        ("db4", Mode::Symmetric, 3),
        ("bior4.4", Mode::Periodization, 3),
        ("cdf9/7", Mode::Periodization, 3),
    ] {
        let plan = planner.plan(name, mode, N, level).unwrap();
        let mut coeffs = vec![0.0; plan.coeff_len()];
        let mut out = vec![0.0; N];
        let mut scratch = vec![0.0; plan.scratch_len()];
        g.bench_function(format!("{name} {mode} L{level}"), |b| {
            b.iter(|| {
                for x in data.chunks_exact(N) {
                    plan.analyze_with_scratch(x, &mut coeffs, &mut scratch);
                    plan.synthesize_with_scratch(&coeffs, &mut out, &mut scratch);
                    black_box(&out);
                }
            })
        });
    }
    g.finish();
}

fn reconstruct_one(c: &mut Criterion) {
    let data = batch();
    let x = &data[..N];
    let planner = Planner::new();
    let mut g = c.benchmark_group("reconstruct one spectrum");
    for keep in [16, 8, 4] {
        let plan = planner.plan("db4", Mode::Periodization, N, 3).unwrap();
        let comp = compress(&plan, x, Target::Keep(keep));
        let mut coeffs = vec![0.0; plan.coeff_len()];
        let mut out = vec![0.0; N];
        let mut scratch = vec![0.0; plan.scratch_len()];
        g.bench_function(format!("db4 periodization L3, {keep} kept"), |b| {
            b.iter(|| {
                comp.reconstruct_with_scratch(&mut coeffs, &mut out, &mut scratch);
                black_box(&out);
            })
        });
    }
    g.finish();
}

/// The auto basis search of one 80-sample reflectance (ColorChecker light skin) with a warm
/// planner, as the GUI and the reports run it: every wavelet × mode × shrinking level, with
/// and without the packet trees, for a count target and an error target.
fn best_basis_search(c: &mut Criterion) {
    use waverad::spectrum::WavelengthGrid;
    use waverad::wavelet::compress::{SearchSpace, best_basis};
    let (_, s) = waverad::spectrum::load::load_spectrum(
        "cc:light skin",
        WavelengthGrid::VISIBLE_80,
        &Default::default(),
    )
    .expect("a shipped patch");
    let planner = Planner::global();
    let mut g = c.benchmark_group("best basis, light skin, warm planner");
    g.sample_size(10);
    for (what, packets) in [("with packets", true), ("wavedec only", false)] {
        let mut space = SearchSpace::all();
        space.packets = packets;
        for (t, target) in [
            ("keep 4", Target::Keep(4)),
            ("e(L2) 1 %", Target::ErrorL2Percent(1.0)),
        ] {
            // Warm: the planner's plans and atom norms are built once.
            let _ = best_basis(planner, &s.values, &space, target);
            g.bench_function(format!("{t}, {what}"), |b| {
                b.iter(|| {
                    best_basis(planner, black_box(&s.values), &space, target).expect("a spectrum")
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, dec_rec, reconstruct_one, best_basis_search);
criterion_main!(benches);
