//! The dense reference of the evaluation benchmarks: the same tabulated quantity as a compressed
//! one (same meshes, same wavelength grid), stored uncompressed as f32 with one contiguous
//! record per leaf (pair), and found by the same O(L) leaf location. Comparing a compressed
//! evaluation with this lookup, in the same run on the same directions, gives a speed ratio
//! that does not depend on the machine.

use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;

use super::directional::{Compressed, Samples, Tabulated, leaf_samples};
use crate::wavelet::Plan;
use crate::wavelet::nested::Compressible;
use crate::wavelet::sphere::SphereMesh;

/// A dense f32 table of a directional quantity.
#[derive(Clone, Debug)]
pub struct DenseTable {
    /// One mesh per directional space, outer first.
    pub meshes: Vec<Arc<SphereMesh>>,
    /// Values per record (wavelengths, or 1).
    pub values: usize,
    /// Records, `data[(i_outer · n_inner + i_inner) · values ..]`.
    pub data: Vec<f32>,
}

impl DenseTable {
    /// The table's values as f32, on the samples of its spectral `plan` (an RGB table's
    /// coordinates expanded to spectra, [`leaf_samples`]).
    #[must_use]
    pub fn from_table<S: Compressible + Samples>(
        t: &Tabulated<S>,
        plan: Option<&Plan>,
    ) -> DenseTable {
        let values = match plan {
            Some(p) => p.samples(),
            None => t.leaves.first().map_or(1, |v| v.samples().len()),
        };
        let mut data = Vec::with_capacity(t.leaves.len() * values);
        for leaf in &t.leaves {
            data.extend(leaf_samples(leaf.samples(), plan).iter().map(|v| *v as f32));
        }
        DenseTable {
            meshes: t.meshes.clone(),
            values,
            data,
        }
    }

    /// The record of the leaf (pair) containing `dirs` (one direction per space, outer
    /// first), or `None` outside the domain. O(L) per space.
    #[inline]
    #[must_use]
    pub fn record(&self, dirs: &[DVec3]) -> Option<&[f32]> {
        let mut leaf = 0usize;
        for (m, d) in self.meshes.iter().zip(dirs) {
            leaf = leaf * m.len() + m.locate_at(*d, m.level)?;
        }
        Some(&self.data[leaf * self.values..(leaf + 1) * self.values])
    }

    /// The value at `dirs` into `out` ([`DenseTable::values`] values; zero outside).
    #[inline]
    pub fn eval(&self, dirs: &[DVec3], out: &mut [f64]) {
        match self.record(dirs) {
            Some(r) => out.iter_mut().zip(r).for_each(|(o, v)| *o = f64::from(*v)),
            None => out.fill(0.0),
        }
    }

    /// Bytes of the table's values.
    #[must_use]
    pub fn bytes(&self) -> usize {
        self.data.len() * 4
    }
}

/// Seeded random direction (pairs) in the domains of `meshes` (uniform on each domain).
#[must_use]
pub fn random_dirs(meshes: &[Arc<SphereMesh>], count: usize, seed: u64) -> Vec<[DVec3; 2]> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut dir =
        |domain: crate::wavelet::octa::Domain| domain.sample_uniform([rng.random(), rng.random()]);
    (0..count)
        .map(|_| {
            [
                dir(meshes[0].domain),
                dir(meshes.last().expect("a mesh").domain),
            ]
        })
        .collect()
}

/// One timing of compressed against dense evaluation, in the same run on the same directions.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct EvalTiming {
    /// Mean µs per compressed evaluation.
    pub compressed_us: f64,
    /// Mean µs per dense lookup.
    pub dense_us: f64,
    /// compressed / dense.
    pub ratio: f64,
}

/// What is evaluated per direction (pair).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvalWhat<'a> {
    /// The whole spectrum (or the scalar).
    Full,
    /// Chosen wavelength indices only (the renderer's hero wavelengths and their neighbours).
    At(&'a [usize]),
}

/// Times `count` compressed evaluations of `c` and `count` dense lookups of `dense` over the
/// same seeded random directions (2¹⁶ distinct, cycled), best of `repeats` runs each
/// (alternating, so that both see the same machine state).
#[must_use]
pub fn time_against_dense<S: Compressible>(
    c: &Compressed<S>,
    dense: &DenseTable,
    what: EvalWhat<'_>,
    count: usize,
    repeats: usize,
) -> EvalTiming {
    let dirs = random_dirs(&c.meshes, count.clamp(1, 1 << 16), 0x2545_F491_4F6C_DD1D);
    let mut s = c.scratch();
    let mut out = vec![0.0; c.value_len()];
    let mut dense_out = vec![0.0; dense.values];
    let (mut best_c, mut best_d) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        for i in 0..count {
            let d = &dirs[i % dirs.len()];
            match what {
                EvalWhat::Full => c.eval_with_scratch(d, &mut out, &mut s),
                EvalWhat::At(k) => c.eval_at_with_scratch(d, k, &mut out[..k.len()], &mut s),
            }
            std::hint::black_box(&out);
        }
        best_c = best_c.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        for i in 0..count {
            dense.eval(&dirs[i % dirs.len()], &mut dense_out);
            std::hint::black_box(&dense_out);
        }
        best_d = best_d.min(t.elapsed().as_secs_f64());
    }
    let n = count.max(1) as f64;
    EvalTiming {
        compressed_us: best_c * 1e6 / n,
        dense_us: best_d * 1e6 / n,
        ratio: best_c / best_d,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantity::directional::{QuantityKind, transform};
    use crate::quantity::directional::{Settings, compress_table};
    use crate::wavelet::nested::ThresholdMode;
    use crate::wavelet::octa::Domain;
    use crate::wavelet::{Mode, Planner};

    #[test]
    fn dense_lookup_equals_the_lossless_compressed_value() {
        let mesh = SphereMesh::shared(Domain::Hemisphere, 2);
        let n = mesh.len();
        let leaves: Vec<Vec<f64>> = (0..n * n)
            .map(|i| (0..8).map(|k| ((i * 8 + k) % 13) as f64 * 0.25).collect())
            .collect();
        let t = Tabulated {
            kind: QuantityKind::Brdf,
            meshes: vec![mesh.clone(), mesh],
            leaves,
        };
        let dense = DenseTable::from_table(&t, None);
        let plan = Planner::global()
            .plan("haar", Mode::Periodization, 8, 3)
            .unwrap();
        let lossless = Settings {
            eps: vec![0.0; 3],
            adaptive: false,
            mode: ThresholdMode::Generic,
        };
        let c = compress_table(&t, &transform(&t), &lossless, Some(plan));
        let mut s = c.scratch();
        let (mut a, mut b) = (vec![0.0; 8], vec![0.0; 8]);
        for d in random_dirs(&t.meshes, 300, 9) {
            dense.eval(&d, &mut a);
            c.eval_with_scratch(&d, &mut b, &mut s);
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() < 1e-6, "{x} vs {y}");
            }
        }
        assert!(dense.record(&[DVec3::NEG_Z, DVec3::Z]).is_none());
    }
}
