//! The angular space of a μ-only phase function (DESIGN §3.3 "μ-only phase functions"): a 1D
//! wavelet transform over 2^J cells uniform in the scattering angle θ ∈ [0, π], whose
//! coefficients are themselves coefficient spaces (spectra), so that it nests in the generic
//! transform as the spherical spaces do.
//!
//! An isotropic medium's phase function depends on μ = cos θ only; a sphere × sphere table
//! stores it 4^L·8 times over. Here cell i covers θ ∈ [iπ/N, (i+1)π/N] (N = 2^J) and holds
//! the average of p over that band of directions, p̄ᵢ = (1/ΔΩᵢ)∫ p dΩ, ΔΩᵢ = 2π(cos θᵢ −
//! cos θᵢ₊₁). Cells uniform in θ rather than μ resolve the forward lobe (width ~1/x rad for a
//! sphere of size parameter x) with 2^J cells instead of ~x²·2^J.
//!
//! What is transformed is hᵢ = p̄ᵢ·√ΔΩᵢ, by any 1D plan (basis and extension mode). Then
//! Σᵢ hᵢ² = ∫ p̄² dΩ, so an orthogonal basis in periodization mode is orthonormal in the
//! solid-angle inner product of the sphere: Parseval holds, dropping coefficient k alone costs
//! exactly |cₖ| in L2 over the sphere, and thresholding is L2-optimal, as for the spherical
//! Haar space. h vanishes at both ends (ΔΩ → 0 at θ = 0 and π), so the periodic extension
//! joins it continuously. Other bases and modes are weighted in the thresholds by the norm of
//! each synthesis atom, as the spectral space is. [`LineSpace::unweighted`] transforms p̄
//! itself instead (each atom weighted by its solid-angle norm (Σᵢ ΔΩᵢ φₖ(i)²)^{1/2}, the atoms
//! then not orthogonal in that product), kept for comparison in `waverad report
//! phase-spectral --angle-unweighted`.
//!
//! Evaluation at μ reads the synthesis row of μ's cell (the kept coefficients whose atoms are
//! non-zero there: about F·J of them for a filter of length F), as the spherical spaces read a
//! path.

use std::f64::consts::PI;
use std::sync::{Arc, OnceLock};

use super::dwt::{Mode, Plan, PlanError, Planner};
use super::space::CoeffSpace;
use super::sphere::PathWeight;

/// The largest angular level (2^14 cells, 0.011° wide; building the space is O(4^J) time).
pub const MAX_LINE_LEVEL: usize = 14;

/// Why an angular space cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum LineError {
    /// The level is outside 1..=[`MAX_LINE_LEVEL`].
    #[error("angular level {0} is out of range (expected 1 to 14)")]
    Level(usize),
    /// The 1D plan cannot be made.
    #[error(transparent)]
    Plan(#[from] PlanError),
}

/// The 1D angular space: the cells, the plan over them and every cell's synthesis row.
#[derive(Debug)]
pub struct LineSpace {
    level: usize,
    plan: Arc<Plan>,
    solid_angles: Vec<f64>,
    /// Synthesis row of cell i: `rows[starts[i]..starts[i + 1]]`.
    starts: Vec<u32>,
    rows: Vec<PathWeight>,
    /// The weight of each coefficient in the thresholds: the L2 norm over the sphere of the
    /// function its unit value adds.
    norms: Vec<f64>,
    /// True when hᵢ = p̄ᵢ√ΔΩᵢ is transformed (module documentation).
    weighted: bool,
}

impl LineSpace {
    /// The space of 2^`level` θ cells transformed by `basis` (any 1D basis name) in `mode`,
    /// to the deepest decomposition level the plan allows.
    ///
    /// # Errors
    /// [`LineError::Level`] outside 1..=[`MAX_LINE_LEVEL`]; [`LineError::Plan`] for an
    /// unknown basis.
    pub fn new(level: usize, basis: &str, mode: Mode) -> Result<Arc<LineSpace>, LineError> {
        Self::make(level, basis, mode, true)
    }

    /// As [`LineSpace::new`], transforming the cell averages p̄ᵢ without the √ΔΩᵢ weight
    /// (module documentation).
    ///
    /// # Errors
    /// As [`LineSpace::new`].
    pub fn unweighted(level: usize, basis: &str, mode: Mode) -> Result<Arc<LineSpace>, LineError> {
        Self::make(level, basis, mode, false)
    }

    fn make(
        level: usize,
        basis: &str,
        mode: Mode,
        weighted: bool,
    ) -> Result<Arc<LineSpace>, LineError> {
        if level == 0 || level > MAX_LINE_LEVEL {
            return Err(LineError::Level(level));
        }
        let n = 1usize << level;
        let deepest = super::dwt::deepest_level(n);
        let plan = Planner::global().plan(basis, mode, n, deepest)?;
        Ok(Arc::new(Self::with_plan(level, plan, weighted)))
    }

    fn with_plan(level: usize, plan: Arc<Plan>, weighted: bool) -> LineSpace {
        let n = 1usize << level;
        let h = PI / n as f64;
        let solid_angles: Vec<f64> = (0..n)
            .map(|i| {
                let (a, b) = (i as f64 * h, (i + 1) as f64 * h);
                // 2π(cos a − cos b) = 4π sin((a+b)/2) sin((b−a)/2), without cancellation.
                4.0 * PI * (0.5 * (a + b)).sin() * (0.5 * (b - a)).sin()
            })
            .collect();
        let m = plan.coeff_len();
        // Atom by atom (O(n) memory: a dense atoms-by-sample matrix would be n·m values), the
        // non-zero samples of each atom go to their cells' rows, in coefficient order.
        let mut per_cell: Vec<Vec<PathWeight>> = vec![Vec::new(); n];
        let mut unit = vec![0.0; m];
        let mut atom = vec![0.0; n];
        let mut scratch = vec![0.0; plan.scratch_len()];
        let mut sq = vec![0.0; m];
        for k in 0..m {
            unit[k] = 1.0;
            plan.synthesize_with_scratch(&unit, &mut atom, &mut scratch);
            unit[k] = 0.0;
            for (i, &w) in atom.iter().enumerate() {
                if w != 0.0 {
                    // p̄ᵢ = hᵢ/√ΔΩᵢ when weighted.
                    let w = if weighted {
                        w / solid_angles[i].sqrt()
                    } else {
                        w
                    };
                    per_cell[i].push(PathWeight {
                        index: k as u32,
                        weight: w,
                    });
                    sq[k] += solid_angles[i] * w * w;
                }
            }
        }
        let mut starts = Vec::with_capacity(n + 1);
        starts.push(0);
        let mut rows = Vec::with_capacity(per_cell.iter().map(Vec::len).sum());
        for r in per_cell {
            rows.extend(r);
            starts.push(rows.len() as u32);
        }
        let norms = if weighted {
            plan.atom_norms().to_vec()
        } else {
            sq.into_iter().map(f64::sqrt).collect()
        };
        LineSpace {
            level,
            plan,
            solid_angles,
            starts,
            rows,
            norms,
            weighted,
        }
    }

    /// The angular level J (2^J cells).
    #[must_use]
    pub fn level(&self) -> usize {
        self.level
    }

    /// Number of cells.
    #[must_use]
    pub fn cells(&self) -> usize {
        self.solid_angles.len()
    }

    /// Number of coefficients (more than the cells in the expansive modes).
    #[must_use]
    pub fn coeff_len(&self) -> usize {
        self.plan.coeff_len()
    }

    /// The 1D plan.
    #[must_use]
    pub fn plan(&self) -> &Arc<Plan> {
        &self.plan
    }

    /// Solid angle ΔΩᵢ of every cell (they sum to 4π).
    #[must_use]
    pub fn solid_angles(&self) -> &[f64] {
        &self.solid_angles
    }

    /// The cell's μ bounds (μ at θᵢ, μ at θᵢ₊₁): decreasing.
    #[must_use]
    pub fn cell_mu(&self, i: usize) -> (f64, f64) {
        let h = PI / self.cells() as f64;
        ((i as f64 * h).cos(), ((i + 1) as f64 * h).cos())
    }

    /// The cell holding scattering cosine `mu` (clamped to [−1, 1]).
    #[must_use]
    pub fn cell_of(&self, mu: f64) -> usize {
        let theta = mu.clamp(-1.0, 1.0).acos();
        let n = self.cells();
        ((theta / PI * n as f64) as usize).min(n - 1)
    }

    /// The synthesis row of cell i: the coefficients whose atoms are non-zero there, with
    /// those values (p̄ᵢ = Σ weight·c_index).
    #[must_use]
    pub fn row(&self, i: usize) -> &[PathWeight] {
        &self.rows[self.starts[i] as usize..self.starts[i + 1] as usize]
    }

    /// True when the space transforms p̄ᵢ√ΔΩᵢ (module documentation).
    #[must_use]
    pub fn is_weighted(&self) -> bool {
        self.weighted
    }

    /// The weight of every coefficient in the thresholds: the L2 norm over the sphere of the
    /// function its unit value adds (module documentation).
    #[must_use]
    pub fn atom_norms(&self) -> &[f64] {
        &self.norms
    }

    /// Transforms cell values that are spectra (or any equal-length vectors): the 1D analysis
    /// of every component.
    ///
    /// # Panics
    /// If `cells.len()` is not the number of cells or the vectors differ in length.
    #[must_use]
    pub fn analyze(&self, cells: &[Vec<f64>]) -> Vec<Vec<f64>> {
        assert_eq!(cells.len(), self.cells(), "one value per cell");
        let k = cells.first().map_or(0, Vec::len);
        let mut out = vec![vec![0.0; k]; self.coeff_len()];
        let mut column = vec![0.0; self.cells()];
        let scale: Vec<f64> = if self.weighted {
            self.solid_angles.iter().map(|w| w.sqrt()).collect()
        } else {
            vec![1.0; self.cells()]
        };
        for j in 0..k {
            for ((c, v), s) in column.iter_mut().zip(cells).zip(&scale) {
                *c = v[j] * s;
            }
            for (o, c) in out.iter_mut().zip(self.plan.analyze(&column)) {
                o[j] = c;
            }
        }
        out
    }

    /// The cell values of coefficient functions of any coefficient space (the synthesis rows
    /// applied).
    #[must_use]
    pub fn synthesize<C: CoeffSpace>(&self, coeffs: &[C]) -> Vec<C> {
        let Some(first) = coeffs.first() else {
            return Vec::new();
        };
        (0..self.cells())
            .map(|i| {
                let mut v = first.zero_like();
                for pw in self.row(i) {
                    v.axpy(pw.weight, &coeffs[pw.index as usize]);
                }
                v
            })
            .collect()
    }
}

/// A function of θ with values in `C`, transformed: one coefficient function per atom.
#[derive(Clone, Debug)]
pub struct LineCoeffs<C> {
    /// Coefficients in the plan's order.
    pub coeffs: Vec<C>,
    /// The space.
    pub space: Arc<LineSpace>,
}

impl<C: CoeffSpace> CoeffSpace for LineCoeffs<C> {
    fn zero_like(&self) -> Self {
        LineCoeffs {
            coeffs: self.coeffs.iter().map(C::zero_like).collect(),
            space: self.space.clone(),
        }
    }
    fn axpy(&mut self, a: f64, x: &Self) {
        for (s, v) in self.coeffs.iter_mut().zip(&x.coeffs) {
            s.axpy(a, v);
        }
    }
    fn scale(&mut self, a: f64) {
        for s in &mut self.coeffs {
            s.scale(a);
        }
    }
    fn dot(&self, o: &Self) -> f64 {
        self.coeffs
            .iter()
            .zip(&o.coeffs)
            .map(|(a, b)| a.dot(b))
            .sum()
    }
    fn range(&self) -> f64 {
        let (lo, hi) = self.extrema();
        hi - lo
    }
    fn extrema(&self) -> (f64, f64) {
        self.space
            .synthesize(&self.coeffs)
            .iter()
            .map(C::extrema)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (a, b)| {
                (lo.min(a), hi.max(b))
            })
    }
    fn placeholder() -> Self {
        static EMPTY: OnceLock<Arc<LineSpace>> = OnceLock::new();
        LineCoeffs {
            coeffs: Vec::new(),
            space: EMPTY
                .get_or_init(|| {
                    LineSpace::new(1, "haar", Mode::Periodization).expect("the Haar plan")
                })
                .clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solid_angles_sum_to_the_sphere_and_cells_invert() {
        let s = LineSpace::new(6, "haar", Mode::Periodization).unwrap();
        let total: f64 = s.solid_angles().iter().sum();
        assert!((total - 4.0 * PI).abs() < 1e-12);
        for i in [0, 1, 31, 63] {
            let (hi, lo) = s.cell_mu(i);
            assert_eq!(s.cell_of(0.5 * (hi + lo)), i);
            let w = 2.0 * PI * (hi - lo);
            assert!((w - s.solid_angles()[i]).abs() < 1e-12);
        }
        assert_eq!(s.cell_of(1.0), 0);
        assert_eq!(s.cell_of(-1.0), 63);
    }

    #[test]
    fn rows_rebuild_the_cells_and_norms_are_solid_angle_norms() {
        for (basis, mode) in [
            ("haar", Mode::Periodization),
            ("db4", Mode::Symmetric),
            ("bior2.2", Mode::Symmetric),
        ] {
            for weighted in [true, false] {
                let s = if weighted {
                    LineSpace::new(7, basis, mode).unwrap()
                } else {
                    LineSpace::unweighted(7, basis, mode).unwrap()
                };
                let cells: Vec<Vec<f64>> = (0..s.cells())
                    .map(|i| vec![(i as f64 * 0.1).sin() + 2.0, (i % 5) as f64])
                    .collect();
                let c = s.analyze(&cells);
                let back = s.synthesize(&c);
                for (a, b) in cells.iter().zip(&back) {
                    for (x, y) in a.iter().zip(b) {
                        assert!((x - y).abs() < 1e-10, "{basis}: {x} {y}");
                    }
                }
                // The sphere norm of the cell function a unit coefficient k adds, by direct
                // synthesis (the weighted space divides by √ΔΩ).
                for k in [0, 3, s.coeff_len() / 2, s.coeff_len() - 1] {
                    let mut unit = vec![0.0; s.coeff_len()];
                    unit[k] = 1.0;
                    let atom = s.plan().synthesize(&unit);
                    let want: f64 = atom
                        .iter()
                        .zip(s.solid_angles())
                        .map(|(a, w)| if weighted { a * a } else { w * a * a })
                        .sum::<f64>()
                        .sqrt();
                    let got = s.atom_norms()[k];
                    assert!(
                        (got - want).abs() < 1e-9 * want.max(1e-300),
                        "{basis} {k}: {got} {want}"
                    );
                }
            }
        }
    }
}
