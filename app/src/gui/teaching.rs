//! Teaching mode's computations: the approximation of a signal at each level of its 1D
//! decomposition, the detail each level adds, the scaling and wavelet functions of a basis,
//! and reconstructions with hand-removed coefficients.

use std::sync::Arc;

use waverad::wavelet::compress::RelativeErrors;
use waverad::wavelet::dwt::Plan;
use waverad::wavelet::{Mode, Planner, basis};

/// A planned decomposition of one signal.
pub struct Decomposition {
    /// The plan.
    pub plan: Arc<Plan>,
    /// The signal.
    pub signal: Vec<f64>,
    /// Its coefficients (wavedec order).
    pub coeffs: Vec<f64>,
}

impl Decomposition {
    /// Decomposes `signal` with `basis_name` (periodization) at its deepest level.
    ///
    /// # Errors
    /// Unknown basis, empty signal.
    pub fn new(signal: &[f64], basis_name: &str) -> anyhow::Result<Decomposition> {
        let b = basis(basis_name)
            .ok_or_else(|| anyhow::anyhow!("unknown wavelet basis '{basis_name}'"))?;
        let n = signal.len();
        let level = b
            .max_level(n)
            .max(1)
            .min(waverad::wavelet::dwt::deepest_level(n).max(1));
        let plan = Planner::global().plan(basis_name, Mode::Periodization, n, level)?;
        let coeffs = plan.analyze(signal);
        Ok(Decomposition {
            plan,
            signal: signal.to_vec(),
            coeffs,
        })
    }

    /// The decomposition depth L.
    #[must_use]
    pub fn levels(&self) -> usize {
        self.plan.level()
    }

    /// The level of each coefficient (0 = approximation, 1 = finest detail … L = coarsest).
    #[must_use]
    pub fn level_of(&self, i: usize) -> usize {
        self.plan.layout().level_of(i)
    }

    /// The approximation at step `k` (k = L: the coarse approximation alone; k = 0: every
    /// band, i.e. the signal): the synthesis of the approximation band and the detail bands
    /// coarser than k, minus the `removed` coefficients.
    #[must_use]
    pub fn approximation(&self, k: usize, removed: &[bool]) -> Vec<f64> {
        let c: Vec<f64> = self
            .coeffs
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let l = self.level_of(i);
                let keep = (l == 0 || l > k) && !removed.get(i).copied().unwrap_or(false);
                if keep { v } else { 0.0 }
            })
            .collect();
        self.plan.synthesize(&c)
    }

    /// The detail that level `k` (1..=L) adds: approximation(k − 1) − approximation(k).
    #[must_use]
    pub fn detail(&self, k: usize, removed: &[bool]) -> Vec<f64> {
        let fine = self.approximation(k.saturating_sub(1), removed);
        let coarse = self.approximation(k, removed);
        fine.iter().zip(&coarse).map(|(a, b)| a - b).collect()
    }

    /// e(L1), e(L2) of the reconstruction with `removed` coefficients dropped.
    #[must_use]
    pub fn errors(&self, removed: &[bool]) -> RelativeErrors {
        RelativeErrors::between(&self.signal, &self.approximation(0, removed), None)
    }
}

/// The scaling function φ and the wavelet ψ of a basis, sampled by the cascade: the
/// synthesis of a unit coefficient in the middle of the coarsest approximation band
/// (respectively detail band) of a 5-level decomposition of 256 samples. Returns
/// (x in units of the coarsest scale, φ, ψ).
///
/// # Errors
/// Unknown basis.
pub fn basis_functions(basis_name: &str) -> anyhow::Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let n = 256;
    let level = 5;
    let plan = Planner::global().plan(basis_name, Mode::Periodization, n, level)?;
    let lay = plan.layout();
    let unit = |band: usize| {
        let mut c = vec![0.0; plan.coeff_len()];
        c[lay.starts[band] + lay.band_lens[band] / 2] = 1.0;
        plan.synthesize(&c)
    };
    let phi = unit(0);
    let psi = unit(1);
    let scale = (1 << level) as f64;
    let x = (0..n).map(|i| i as f64 / scale).collect();
    Ok((x, phi, psi))
}

/// The explanation shown at step `k` of `levels`.
#[must_use]
pub fn explanation(k: usize, levels: usize) -> String {
    if k == levels {
        format!(
            "Step 1 of {}: the coarsest approximation. Only the {} scaling coefficients are used: \
             each is the projection of the signal on a scaling function φ of the widest scale, \
             so this is the signal seen through a very blurry lens.",
            levels + 1,
            "approximation-band"
        )
    } else if k == 0 {
        format!(
            "Step {} of {}: every band is back, and the reconstruction is the signal itself \
             (the transform is exactly invertible). Compression removes the coefficients whose \
             contribution |c|·‖ψ‖ is small: try removing some in the coefficient plot.",
            levels + 1,
            levels + 1
        )
    } else {
        format!(
            "Step {} of {}: the detail coefficients of level {} are added (level 1 is the finest). \
             Each is the projection on a wavelet ψ at that scale; the orange curve is the detail \
             they add, which is where the signal changes faster than the previous approximation \
             could follow.",
            levels + 1 - k,
            levels + 1,
            k + 1
        )
    }
}

/// The octahedral multiresolution of a lobe (one value per finest triangle, mesh order, whose
/// triangle `i` at a level has children `4i..4i+4` at the next): per level `k = 0..=L` the
/// approximation, the area-weighted mean over each level-`k` triangle (the projection on
/// piecewise constants, the space the sphere's Haar-type scaling functions span, orthogonal
/// in the solid-angle inner product), and the energy of the detail level `k` adds.
pub struct SphereLevels {
    /// `approx[k]`: one value per level-`k` triangle.
    pub approx: Vec<Vec<f64>>,
    /// `energy[0]`: Σ area·approx₀²; `energy[k]`: Σ area·(approx_k − approx_{k−1})² over the
    /// level-`k` triangles. They sum to Σ area·value² (Parseval).
    pub energy: Vec<f64>,
}

impl SphereLevels {
    /// The levels of `values` with the finest triangles' solid angles `areas`.
    ///
    /// # Panics
    /// If the lengths differ or are not a base count times a power of 4.
    #[must_use]
    pub fn new(values: &[f64], areas: &[f64], base: usize) -> SphereLevels {
        assert_eq!(values.len(), areas.len());
        let mut level = 0;
        while base << (2 * level) < values.len() {
            level += 1;
        }
        assert_eq!(base << (2 * level), values.len(), "a full octahedral level");
        let mut approx = vec![values.to_vec()];
        let mut area = vec![areas.to_vec()];
        for _ in 0..level {
            let (v, a) = (
                approx.last().expect("a level"),
                area.last().expect("a level"),
            );
            let parent_a: Vec<f64> = a.chunks_exact(4).map(|c| c.iter().sum()).collect();
            let parent_v: Vec<f64> = v
                .chunks_exact(4)
                .zip(a.chunks_exact(4))
                .zip(&parent_a)
                .map(|((vs, as_), pa)| vs.iter().zip(as_).map(|(x, w)| x * w).sum::<f64>() / pa)
                .collect();
            approx.push(parent_v);
            area.push(parent_a);
        }
        approx.reverse();
        area.reverse();
        let mut energy = vec![approx[0].iter().zip(&area[0]).map(|(v, a)| a * v * v).sum()];
        for k in 1..=level {
            energy.push(
                approx[k]
                    .iter()
                    .zip(&area[k])
                    .enumerate()
                    .map(|(i, (v, a))| a * (v - approx[k - 1][i / 4]).powi(2))
                    .sum(),
            );
        }
        SphereLevels { approx, energy }
    }

    /// The deepest level.
    #[must_use]
    pub fn levels(&self) -> usize {
        self.approx.len() - 1
    }

    /// The detail level `k ≥ 1` adds, per level-`k` triangle (`approx_k − approx_{k−1}`).
    #[must_use]
    pub fn detail(&self, k: usize) -> Vec<f64> {
        self.approx[k]
            .iter()
            .enumerate()
            .map(|(i, v)| v - self.approx[k - 1][i / 4])
            .collect()
    }
}

/// The explanation of level `k` of `levels` on the sphere.
#[must_use]
pub fn sphere_explanation(k: usize, levels: usize) -> String {
    if k == 0 {
        "Level 0: the octahedron's faces. Each value is the mean of the lobe over one face \
         (weighted by solid angle): the coarsest approximation, like the constant term of a \
         Fourier series, but one per face instead of one for the whole sphere."
            .into()
    } else if k == levels {
        format!(
            "Level {k} of {levels}: the finest triangles, the lobe itself. Every level split each \
             triangle into four and added a detail: the difference between the children's means \
             and their parent's. Compression drops the details that are small, where the lobe is \
             smooth, and keeps them where it changes: a Fourier series cannot, because each of \
             its terms spans the whole sphere."
        )
    } else {
        format!(
            "Level {k} of {levels}: each triangle of level {} is split into four. The detail added \
             here is how much each child's mean differs from its parent's; it averages to zero \
             over the parent, like a wavelet ψ, and is local: it only changes the lobe inside \
             that parent.",
            k - 1
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_levels_are_area_means_and_their_energies_sum_to_the_lobes() {
        use waverad::wavelet::octa::Domain;
        use waverad::wavelet::sphere::SphereMesh;
        let mesh = SphereMesh::new(Domain::Sphere, 3);
        let areas = mesh.leaf_areas().to_vec();
        // A seeded lobe with structure at every scale.
        let mut x = 0x9e37_79b9_u64;
        let values: Vec<f64> = (0..areas.len())
            .map(|i| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                1.0 + (i as f64 * 0.37).sin() + (x % 1000) as f64 / 1000.0
            })
            .collect();
        let l = SphereLevels::new(&values, &areas, 8);
        assert_eq!(l.levels(), 3);
        assert_eq!(l.approx[3], values);
        // Level 0 by brute force: each octant's solid-angle weighted mean of its 64 leaves.
        for (f, want) in l.approx[0].iter().enumerate() {
            let (mut s, mut a) = (0.0, 0.0);
            for j in f * 64..(f + 1) * 64 {
                s += values[j] * areas[j];
                a += areas[j];
            }
            assert!((s / a - want).abs() < 1e-12, "{f}");
        }
        // Parseval: the level energies sum to the lobe's.
        let total: f64 = values.iter().zip(&areas).map(|(v, a)| a * v * v).sum();
        let sum: f64 = l.energy.iter().sum();
        assert!((sum - total).abs() < 1e-9 * total, "{sum} vs {total}");
        // A detail averages to zero over its parent.
        let d = l.detail(2);
        let a2: Vec<f64> = areas.chunks_exact(4).map(|c| c.iter().sum()).collect();
        for p in 0..d.len() / 4 {
            let m: f64 = (0..4).map(|c| d[4 * p + c] * a2[4 * p + c]).sum();
            assert!(m.abs() < 1e-12, "{m}");
        }
    }

    fn signal() -> Vec<f64> {
        (0..80)
            .map(|i| 1.0 + (i as f64 / 9.0).sin() + if i > 50 { 0.5 } else { 0.0 })
            .collect()
    }

    #[test]
    fn steps_go_from_the_coarse_approximation_to_the_signal() {
        for b in ["haar", "db4", "sym6", "bior2.2"] {
            let d = Decomposition::new(&signal(), b).unwrap();
            let none = vec![false; d.coeffs.len()];
            let full = d.approximation(0, &none);
            for (a, s) in full.iter().zip(&d.signal) {
                assert!((a - s).abs() < 1e-10, "{b}");
            }
            // The details telescope: coarsest + Σ details = signal.
            let mut sum = d.approximation(d.levels(), &none);
            for k in 1..=d.levels() {
                for (s, x) in sum.iter_mut().zip(d.detail(k, &none)) {
                    *s += x;
                }
            }
            for (a, s) in sum.iter().zip(&d.signal) {
                assert!((a - s).abs() < 1e-10, "{b}");
            }
            // For Haar the coarsest approximation is piecewise constant means (the mean is kept).
            if b == "haar" {
                let c = d.approximation(d.levels(), &none);
                let mc: f64 = c.iter().sum::<f64>();
                let ms: f64 = d.signal.iter().sum::<f64>();
                assert!((mc - ms).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn removing_a_coefficient_adds_its_energy_to_the_error_for_an_orthonormal_basis() {
        let d = Decomposition::new(&signal(), "db4").unwrap();
        let mut removed = vec![false; d.coeffs.len()];
        let i = d.coeffs.len() - 7;
        removed[i] = true;
        let e = d.errors(&removed).e_l2_percent / 100.0;
        let norm: f64 = d.signal.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((e * norm - d.coeffs[i].abs()).abs() < 1e-9);
    }

    #[test]
    fn the_haar_scaling_function_is_a_box_and_its_wavelet_integrates_to_zero() {
        let (_, phi, psi) = basis_functions("haar").unwrap();
        let nz: Vec<f64> = phi.iter().copied().filter(|v| v.abs() > 1e-12).collect();
        assert_eq!(nz.len(), 32);
        assert!(nz.iter().all(|v| (v - nz[0]).abs() < 1e-12));
        assert!(psi.iter().sum::<f64>().abs() < 1e-12);
        let (_, _, psi4) = basis_functions("db4").unwrap();
        assert!(psi4.iter().sum::<f64>().abs() < 1e-9);
    }
}
