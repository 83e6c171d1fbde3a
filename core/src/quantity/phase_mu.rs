//! μ-only spectral phase functions in wavelet form (DESIGN §3.3 "μ-only phase functions"):
//! the cell averages of p(μ, λ) over 2^J bands of scattering angle, transformed by the 1D
//! angular space of [`crate::wavelet::line`] whose coefficients are spectra, compressed by
//! the generic nested thresholds (angular space first, then every kept coefficient's
//! spectrum) and evaluated from the compressed form.
//!
//! The errors (DESIGN §3.5) are those of the directional quantities with the cells as leaves:
//! weights ΔΩᵢ, the reconstruction clamped at zero, over every cell and wavelength (overall)
//! and over every cell at each wavelength (per wavelength). They compare with the sphere ×
//! sphere form's, whose pair weights ΔΩ(ωi)ΔΩ(ωo) give the same relative figures for a
//! function of ωi·ωo up to the tabulation of each.

use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;

use super::directional::{Settings, Stats};
use crate::phase::{MieAtWavelength, phase_matrix};
use crate::spectrum::WavelengthGrid;
use crate::wavelet::compress::{ErrorSums, RelativeErrors};
use crate::wavelet::dwt::Plan;
use crate::wavelet::line::{LineCoeffs, LineSpace};
use crate::wavelet::nested::{
    Compressible, FlatTree, SparseSphere, ThresholdMode, compress_quantity, critical_histogram,
};

/// Gauss–Legendre points per cell in μ for the cell averages.
pub const CELL_POINTS: usize = 2;

/// Cell averages of a spectral phase function over the θ bands of an angular space.
#[derive(Clone, Debug, PartialEq)]
pub struct MuTable {
    /// The wavelengths.
    pub grid: WavelengthGrid,
    /// `cells[i][j]`: the average over cell i at wavelength j, 1/sr.
    pub cells: Vec<Vec<f64>>,
}

impl MuTable {
    /// The cell averages of `p(μ)` (one spectrum per cosine, on `grid`), by
    /// [`CELL_POINTS`]-point Gauss–Legendre in μ over each cell, the cosines evaluated in one
    /// batch.
    #[must_use]
    pub fn from_batch(
        space: &LineSpace,
        grid: WavelengthGrid,
        batch: impl Fn(&[f64]) -> Vec<Vec<f64>>,
    ) -> MuTable {
        const GL2: [(f64, f64); 2] = [
            (-0.577_350_269_189_625_8, 1.0),
            (0.577_350_269_189_625_8, 1.0),
        ];
        let mus: Vec<f64> = (0..space.cells())
            .flat_map(|i| {
                let (hi, lo) = space.cell_mu(i);
                GL2.map(|(t, _)| 0.5 * (hi + lo) + 0.5 * (hi - lo) * t)
            })
            .collect();
        let values = batch(&mus);
        let cells = values
            .chunks_exact(CELL_POINTS)
            .map(|pts| {
                let mut avg = vec![0.0; grid.len];
                for (p, (_, w)) in pts.iter().zip(GL2) {
                    for (a, v) in avg.iter_mut().zip(p) {
                        *a += 0.5 * w * v;
                    }
                }
                avg
            })
            .collect();
        MuTable { grid, cells }
    }

    /// The cell averages of a solved spectral Mie ensemble (one entry per grid wavelength).
    #[must_use]
    pub fn from_mie(
        space: &LineSpace,
        grid: WavelengthGrid,
        solved: &[MieAtWavelength],
    ) -> MuTable {
        Self::from_batch(space, grid, |mus| phase_matrix(solved, mus))
    }

    /// 2π∫p dμ at each wavelength from the cell averages (1 for a normalised phase function,
    /// to the accuracy of the cell quadrature).
    #[must_use]
    pub fn integrals(&self, space: &LineSpace) -> Vec<f64> {
        let mut s = vec![0.0; self.grid.len];
        for (c, w) in self.cells.iter().zip(space.solid_angles()) {
            for (a, v) in s.iter_mut().zip(c) {
                *a += w * v;
            }
        }
        s
    }
}

/// The transformed table: one spectrum per angular coefficient.
#[must_use]
pub fn transform(table: &MuTable, space: &Arc<LineSpace>) -> LineCoeffs<Vec<f64>> {
    LineCoeffs {
        coeffs: space.analyze(&table.cells),
        space: space.clone(),
    }
}

/// A compressed μ-only spectral phase function.
#[derive(Clone, Debug)]
pub struct MuPhase {
    /// The wavelengths.
    pub grid: WavelengthGrid,
    /// The angular space.
    pub space: Arc<LineSpace>,
    /// The spectral transform.
    pub plan: Arc<Plan>,
    /// Kept coefficients, flattened (one angular space, then the spectral leaves).
    pub root: FlatTree,
    /// The settings used.
    pub settings: Settings,
    /// Statistics (errors against the table, overall).
    pub stats: Stats,
    /// e(L1), e(L2) against the table at each wavelength.
    pub per_wavelength: Vec<RelativeErrors>,
}

impl MuPhase {
    /// Adds the spectral coefficients of cell `i` into `acc` (length `plan.coeff_len()`).
    fn accumulate_cell(&self, i: usize, acc: &mut [f64]) {
        self.root.accumulate(1.0, &[self.space.row(i)], acc);
    }

    /// Scratch for [`MuPhase::cell_with`] (no allocation per evaluation).
    #[must_use]
    pub fn scratch(&self) -> MuScratch {
        MuScratch {
            acc: vec![0.0; self.plan.coeff_len()],
            dwt: vec![0.0; self.plan.scratch_len()],
        }
    }

    /// The reconstructed spectrum of cell `i`, clamped at zero, into `out` (grid length).
    pub fn cell_into(&self, i: usize, out: &mut [f64]) {
        self.cell_with(i, out, &mut self.scratch());
    }

    /// As [`MuPhase::cell_into`] with caller-held scratch.
    pub fn cell_with(&self, i: usize, out: &mut [f64], s: &mut MuScratch) {
        s.acc.fill(0.0);
        self.accumulate_cell(i, &mut s.acc);
        self.plan.synthesize_with_scratch(&s.acc, out, &mut s.dwt);
        for v in out.iter_mut() {
            *v = v.max(0.0);
        }
    }

    /// The phase spectrum at `mu` into `out`, with caller-held scratch.
    pub fn eval_with(&self, mu: f64, out: &mut [f64], s: &mut MuScratch) {
        self.cell_with(self.space.cell_of(mu), out, s);
    }

    /// The phase spectrum at scattering cosine `mu` (1/sr per wavelength, clamped at zero):
    /// the value of the cell holding μ.
    #[must_use]
    pub fn eval(&self, mu: f64) -> Vec<f64> {
        let mut out = vec![0.0; self.grid.len];
        self.cell_into(self.space.cell_of(mu), &mut out);
        out
    }

    /// Every cell's reconstructed spectrum (clamped), cell-major.
    #[must_use]
    pub fn reconstruct(&self) -> Vec<Vec<f64>> {
        (0..self.space.cells())
            .into_par_iter()
            .map_init(
                || self.scratch(),
                |s, i| {
                    let mut out = vec![0.0; self.grid.len];
                    self.cell_with(i, &mut out, s);
                    out
                },
            )
            .collect()
    }
}

/// Scratch of a μ-only evaluation.
#[derive(Clone, Debug)]
pub struct MuScratch {
    acc: Vec<f64>,
    dwt: Vec<f64>,
}

/// Mean µs per spectrum evaluation at `evals` seeded random cosines (uniform over the
/// sphere, 2¹⁶ distinct ones cycled, DESIGN §3.5 `eval_us`), one thread.
#[must_use]
pub fn time_eval_us(c: &MuPhase, evals: usize) -> f64 {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x5EED);
    let mus: Vec<f64> = (0..1 << 16)
        .map(|_| rng.random::<f64>() * 2.0 - 1.0)
        .collect();
    let mut out = vec![0.0; c.grid.len];
    let mut s = c.scratch();
    let mut sink = 0.0;
    let t0 = Instant::now();
    for k in 0..evals {
        c.eval_with(mus[k & 0xFFFF], &mut out, &mut s);
        sink += out[0];
    }
    std::hint::black_box(sink);
    t0.elapsed().as_secs_f64() * 1e6 / evals.max(1) as f64
}

/// Compresses a transformed table with `settings` (one threshold per space: angular, then
/// spectral) and computes the errors against the table.
///
/// # Panics
/// If `settings.eps` does not hold two thresholds.
#[must_use]
pub fn compress(
    table: &MuTable,
    q: &LineCoeffs<Vec<f64>>,
    plan: &Arc<Plan>,
    settings: &Settings,
) -> MuPhase {
    let t0 = Instant::now();
    let sparse = compress_quantity(
        q,
        &settings.eps,
        settings.adaptive,
        settings.mode,
        Some(plan.clone()),
    )
    .unwrap_or_else(|| SparseSphere::from_items(q.coeffs.len(), Vec::new()));
    let kept = <LineCoeffs<Vec<f64>> as Compressible>::kept_scalars(&sparse);
    let bytes = <LineCoeffs<Vec<f64>> as Compressible>::stored_bytes(&sparse);
    let root = FlatTree::new::<LineCoeffs<Vec<f64>>>(&sparse);
    let initial = table.cells.len() * table.grid.len;
    let ratio = initial as f64 / kept.max(1) as f64;
    let mut c = MuPhase {
        grid: table.grid,
        space: q.space.clone(),
        plan: plan.clone(),
        root,
        settings: settings.clone(),
        stats: Stats {
            initial,
            kept,
            bytes,
            ratio,
            rate_percent: 100.0 * (1.0 - 1.0 / ratio),
            ..Stats::default()
        },
        per_wavelength: Vec::new(),
    };
    let (overall, per) = errors(table, &c);
    c.stats.e_l1_percent = overall.e_l1_percent;
    c.stats.e_l2_percent = overall.e_l2_percent;
    c.per_wavelength = per;
    c.stats.analysis_secs = t0.elapsed().as_secs_f64();
    c
}

/// Compresses to the kept count nearest `initial / target_ratio` along `base.eps` scaled:
/// the scale is read from the histogram of critical scales (one pass over the transform),
/// then the compression runs once.
#[must_use]
pub fn compress_to_ratio(
    table: &MuTable,
    q: &LineCoeffs<Vec<f64>>,
    plan: &Arc<Plan>,
    base: &Settings,
    target_ratio: f64,
) -> MuPhase {
    let t0 = Instant::now();
    let initial = table.cells.len() * table.grid.len;
    let target = ((initial as f64 / target_ratio).round() as usize).max(1);
    let hist = critical_histogram(q, &base.eps, base.adaptive, base.mode, Some(plan.clone()));
    let scale = if hist.count() <= target {
        0.0
    } else {
        hist.scale_for_count(target).0
    };
    let mut st = base.clone();
    st.eps = base.eps.iter().map(|e| e * scale).collect();
    let mut c = compress(table, q, plan, &st);
    c.stats.analysis_secs = t0.elapsed().as_secs_f64();
    c
}

/// The default base settings: global thresholds (one threshold on every spectral
/// coefficient; the angular space keeps every coefficient with a kept spectral one), scaled by
/// the ratio search. With the weighted angular space in periodization mode and an orthogonal
/// angular basis, the composite basis is orthonormal except for the spectral plan's boundary
/// atoms, so this is the L2-optimal choice of kept coefficients; it measured 3–20× lower
/// e(L2) than the adaptive generic thresholds at 16–256:1 (DESIGN §3.3).
#[must_use]
pub fn default_settings() -> Settings {
    Settings {
        eps: vec![1.0, 1.0],
        adaptive: false,
        mode: ThresholdMode::Global,
    }
}

/// The default angular space: [`DEFAULT_ANGLE_LEVEL`], `db2` in periodization mode, weighted.
///
/// # Errors
/// Never for the built-in basis; the type is [`LineSpace::new`]'s.
pub fn default_space() -> Result<Arc<LineSpace>, crate::wavelet::line::LineError> {
    LineSpace::new(
        DEFAULT_ANGLE_LEVEL,
        "db2",
        crate::wavelet::Mode::Periodization,
    )
}

/// The default angular level: 2^10 cells, 0.18° wide.
pub const DEFAULT_ANGLE_LEVEL: usize = 10;

/// e(L1), e(L2) of the compressed form against the table: overall and per wavelength.
#[must_use]
pub fn errors(table: &MuTable, c: &MuPhase) -> (RelativeErrors, Vec<RelativeErrors>) {
    let rec = c.reconstruct();
    let n = table.grid.len;
    let mut per = vec![ErrorSums::default(); n];
    let mut all = ErrorSums::default();
    for ((orig, got), w) in table.cells.iter().zip(&rec).zip(c.space.solid_angles()) {
        for j in 0..n {
            per[j].add(orig[j], got[j], *w);
            all.add(orig[j], got[j], *w);
        }
    }
    (all.finish(), per.iter().map(ErrorSums::finish).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phase::SpectralMie;
    use crate::wavelet::{Mode, Planner};

    fn small() -> (MuTable, Arc<LineSpace>, Arc<Plan>) {
        let grid = WavelengthGrid::from_range(400.0, 700.0, 20.0).unwrap();
        let space = LineSpace::new(8, "db4", Mode::Symmetric).unwrap();
        let fog = SpectralMie {
            sizes: crate::phase::SizeDistribution::LogNormal {
                median_um: 0.6,
                sigma: 0.3,
            },
            ..SpectralMie::fog()
        };
        let solved = fog.solve(grid).unwrap();
        let table = MuTable::from_mie(&space, grid, &solved);
        let plan = Planner::global()
            .plan("db2", Mode::Symmetric, grid.len, 2)
            .unwrap();
        (table, space, plan)
    }

    #[test]
    fn zero_thresholds_are_lossless_and_errors_fall_with_ratio() {
        let (table, space, plan) = small();
        for v in table.integrals(&space) {
            assert!((v - 1.0).abs() < 1e-3, "{v}");
        }
        let q = transform(&table, &space);
        let mut st = default_settings();
        st.eps = vec![0.0, 0.0];
        let c = compress(&table, &q, &plan, &st);
        // Lossless up to the f32 rounding of the stored values.
        assert!(c.stats.e_l2_percent < 1e-4, "{}", c.stats.e_l2_percent);
        // Point evaluation is the cell's value.
        let (hi, lo) = space.cell_mu(17);
        let v = c.eval(0.5 * (hi + lo));
        for (a, b) in v.iter().zip(&table.cells[17]) {
            assert!((a - b).abs() < 1e-6 * b.abs().max(1e-12));
        }
        let mut last = 0.0;
        for r in [4.0, 16.0, 64.0] {
            let c = compress_to_ratio(&table, &q, &plan, &default_settings(), r);
            assert!(
                (c.stats.ratio / r - 1.0).abs() < 0.05,
                "{r}: {}",
                c.stats.ratio
            );
            assert!(c.stats.e_l2_percent >= last, "{r}");
            last = c.stats.e_l2_percent;
            // Overall errors lie within the per-wavelength ones.
            let (lo, hi) = c
                .per_wavelength
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), e| {
                    (a.min(e.e_l2_percent), b.max(e.e_l2_percent))
                });
            assert!(lo <= c.stats.e_l2_percent + 1e-9 && c.stats.e_l2_percent <= hi + 1e-9);
        }
        assert!(last > 0.0);
    }

    #[test]
    fn errors_match_a_naive_recomputation() {
        let (table, space, plan) = small();
        let q = transform(&table, &space);
        let c = compress_to_ratio(&table, &q, &plan, &default_settings(), 20.0);
        // Naive: the kept coefficients again, each spectrum synthesised densely, then the
        // angular synthesis of every wavelength's column by the 1D plan (no rows, no tree).
        let sparse = compress_quantity(
            &q,
            &c.settings.eps,
            c.settings.adaptive,
            c.settings.mode,
            Some(plan.clone()),
        )
        .unwrap();
        let n = table.grid.len;
        let mut coeff_spectra = vec![vec![0.0; n]; space.coeff_len()];
        for (k, sp) in &sparse.items {
            let mut full = vec![0.0; plan.coeff_len()];
            // The values as the tree stores them (f32).
            for (i, v) in &sp.kept {
                full[*i as usize] = f64::from(*v as f32);
            }
            coeff_spectra[*k as usize] = plan.synthesize(&full);
        }
        let mut rec = vec![vec![0.0; n]; space.cells()];
        for j in 0..n {
            let col: Vec<f64> = coeff_spectra.iter().map(|s| s[j]).collect();
            let h = space.plan().synthesize(&col);
            for ((r, v), w) in rec.iter_mut().zip(h).zip(space.solid_angles()) {
                r[j] = (v / w.sqrt()).max(0.0);
            }
        }
        let (mut num, mut den) = (0.0, 0.0);
        for (i, (o, g)) in table.cells.iter().zip(&rec).enumerate() {
            let w = space.solid_angles()[i];
            for (a, b) in o.iter().zip(g) {
                num += w * (a - b) * (a - b);
                den += w * a * a;
            }
        }
        let e = 100.0 * (num / den).sqrt();
        assert!((e - c.stats.e_l2_percent).abs() < 1e-9 * e.max(1.0));
    }
}
