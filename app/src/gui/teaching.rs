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

#[cfg(test)]
mod tests {
    use super::*;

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
