//! Thresholding of 1D wavelet coefficients and best-basis search.
//!
//! Coefficients are ranked by their *contribution* `|c_i| · ‖atom_i‖`: the L2 error that
//! dropping coefficient i alone adds to the reconstruction. For an orthogonal basis with
//! periodization this is `|c_i|` and errors of dropped sets add in quadrature (Parseval); for
//! biorthogonal bases and the expansive modes the synthesis atoms are not orthonormal, their
//! norms are folded in, and the error of a dropped set is bounded by the sum of the
//! contributions (triangle inequality) rather than equal to their quadrature sum.

use std::sync::Arc;

use super::basis::{Basis, all_bases};
use super::dwt::{Mode, Plan, PlanError, Planner};
use super::packet::{PacketCost, best_tree_of, packet_table};

/// What a compression should achieve.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    /// Keep the N coefficients of largest contribution.
    Keep(usize),
    /// Keep every coefficient whose contribution is at least this (absolute, in signal units).
    Threshold(f64),
    /// Keep round(n / ratio) coefficients (at least one), n the number of samples.
    Ratio(f64),
    /// Keep the fewest coefficients whose reconstruction has e(L2) ≤ this percentage.
    ErrorL2Percent(f64),
}

/// Relative errors between original samples `s` and a reconstruction `s'` (DESIGN §3.5).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RelativeErrors {
    /// e(L1) = Σ|s'−s| / Σ|s|, in percent.
    pub e_l1_percent: f64,
    /// e(L2) = sqrt(Σ(s'−s)² / Σs²), in percent.
    pub e_l2_percent: f64,
}

impl RelativeErrors {
    /// Errors of `approx` against `orig` with optional per-sample weights (solid angles for
    /// directional data; `None` for uniform). A zero original with a non-zero difference gives
    /// infinity; both zero give 0.
    ///
    /// # Panics
    /// If the lengths differ.
    #[must_use]
    pub fn between(orig: &[f64], approx: &[f64], weights: Option<&[f64]>) -> RelativeErrors {
        assert_eq!(orig.len(), approx.len(), "lengths differ");
        let mut sums = ErrorSums::default();
        for i in 0..orig.len() {
            sums.add(orig[i], approx[i], weights.map_or(1.0, |w| w[i]));
        }
        sums.finish()
    }
}

/// Running sums of [`RelativeErrors`], for data too large to gather into slices first.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorSums {
    n1: f64,
    d1: f64,
    n2: f64,
    d2: f64,
}

impl ErrorSums {
    /// Adds one sample `orig` reconstructed as `approx`, with weight `w`.
    #[inline]
    pub fn add(&mut self, orig: f64, approx: f64, w: f64) {
        let diff = approx - orig;
        self.n1 += w * diff.abs();
        self.d1 += w * orig.abs();
        self.n2 += w * diff * diff;
        self.d2 += w * orig * orig;
    }

    /// Adds the sums of another set of samples.
    pub fn merge(&mut self, o: &ErrorSums) {
        self.n1 += o.n1;
        self.d1 += o.d1;
        self.n2 += o.n2;
        self.d2 += o.d2;
    }

    /// The errors of the samples added (0 when nothing differs, infinity when only the
    /// reconstruction is non-zero).
    #[must_use]
    pub fn finish(&self) -> RelativeErrors {
        let ratio = |n: f64, d: f64| {
            if n == 0.0 {
                0.0
            } else if d == 0.0 {
                f64::INFINITY
            } else {
                n / d
            }
        };
        RelativeErrors {
            e_l1_percent: 100.0 * ratio(self.n1, self.d1),
            e_l2_percent: 100.0 * ratio(self.n2, self.d2).sqrt(),
        }
    }
}

/// A sparse 1D decomposition: the plan and the kept coefficients.
#[derive(Clone, Debug)]
pub struct Compressed1d {
    /// The transform the coefficients belong to.
    pub plan: Arc<Plan>,
    /// Kept coefficients as (index in wavedec order, value), sorted by index.
    pub kept: Vec<(u32, f64)>,
}

impl Compressed1d {
    /// Number of kept coefficients.
    #[must_use]
    pub fn kept_count(&self) -> usize {
        self.kept.len()
    }

    /// Compression ratio r = samples / kept (DESIGN §3.5: the initial representation is the
    /// n samples).
    #[must_use]
    pub fn ratio(&self) -> f64 {
        self.plan.len() as f64 / self.kept.len().max(1) as f64
    }

    /// Compression rate τ = 100·(1 − 1/r), in percent.
    #[must_use]
    pub fn rate_percent(&self) -> f64 {
        100.0 * (1.0 - 1.0 / self.ratio())
    }

    /// Reconstructs into `out` (n samples) using a dense coefficient buffer `coeffs`
    /// ([`Plan::coeff_len`]) and `scratch` ([`Plan::scratch_len`]); allocates nothing.
    pub fn reconstruct_with_scratch(
        &self,
        coeffs: &mut [f64],
        out: &mut [f64],
        scratch: &mut [f64],
    ) {
        coeffs.fill(0.0);
        for &(i, v) in &self.kept {
            coeffs[i as usize] = v;
        }
        self.plan.synthesize_with_scratch(coeffs, out, scratch);
    }

    /// Reconstructs the n samples.
    #[must_use]
    pub fn reconstruct(&self) -> Vec<f64> {
        let mut c = vec![0.0; self.plan.coeff_len()];
        let mut out = vec![0.0; self.plan.len()];
        let mut s = vec![0.0; self.plan.scratch_len()];
        self.reconstruct_with_scratch(&mut c, &mut out, &mut s);
        out
    }
}

/// Indices of `coeffs` by decreasing contribution (ties by index).
fn ranking(plan: &Plan, coeffs: &[f64]) -> Vec<(f64, u32)> {
    let norms = plan.atom_norms();
    let mut r: Vec<(f64, u32)> = coeffs
        .iter()
        .zip(norms)
        .enumerate()
        .map(|(i, (c, n))| (c.abs() * n, i as u32))
        .collect();
    r.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    r
}

fn keep_first(coeffs: &[f64], ranked: &[(f64, u32)], n: usize) -> Vec<(u32, f64)> {
    let mut kept: Vec<(u32, f64)> = ranked[..n.min(ranked.len())]
        .iter()
        .map(|&(_, i)| (i, coeffs[i as usize]))
        .collect();
    kept.sort_by_key(|k| k.0);
    kept
}

/// Compresses `x` with `plan` to `target`.
///
/// ```
/// use waverad::wavelet::{Mode, Planner, Target, compress};
/// let x: Vec<f64> = (0..80).map(|i| 1.0 + (i as f64 / 12.0).cos()).collect();
/// let plan = Planner::global().plan("sym6", Mode::Periodization, 80, 3).unwrap();
/// let c = compress(&plan, &x, Target::Ratio(10.0));
/// assert_eq!(c.kept_count(), 8);
/// assert_eq!(c.reconstruct().len(), 80);
/// ```
///
/// # Panics
/// If `x.len() != plan.len()`.
#[must_use]
pub fn compress(plan: &Arc<Plan>, x: &[f64], target: Target) -> Compressed1d {
    let coeffs = plan.analyze(x);
    let ranked = ranking(plan, &coeffs);
    compress_ranked(plan, x, &coeffs, &ranked, target)
}

/// [`compress`] with the coefficients `coeffs` of `x` already ranked (`ranked`, best first;
/// `Threshold` compares its value with the rank's key).
fn compress_ranked(
    plan: &Arc<Plan>,
    x: &[f64],
    coeffs: &[f64],
    ranked: &[(f64, u32)],
    target: Target,
) -> Compressed1d {
    let n = x.len();
    let make = |count: usize| Compressed1d {
        plan: plan.clone(),
        kept: keep_first(coeffs, ranked, count),
    };
    match target {
        Target::Keep(k) => make(k.max(1)),
        Target::Ratio(r) => make(((n as f64 / r).round() as usize).max(1)),
        Target::Threshold(t) => make(ranked.iter().take_while(|e| e.0 >= t).count()),
        Target::ErrorL2Percent(e) => {
            // Smallest count meeting the target: binary search on the reconstruction error
            // (monotone for orthonormal transforms; verified at the end otherwise).
            let err = |count: usize| {
                let c = make(count);
                RelativeErrors::between(x, &c.reconstruct(), None).e_l2_percent
            };
            let (mut lo, mut hi) = (0usize, ranked.len());
            while lo < hi {
                let mid = (lo + hi) / 2;
                if err(mid) <= e {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            let mut count = lo;
            while count < ranked.len() && err(count) > e {
                count += 1;
            }
            make(count)
        }
    }
}

/// The basis, mode and level a search picked.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BasisChoice {
    /// Basis name: a wavelet's (`db4`), or a wavelet packet's `wp:BASIS:CODE`
    /// ([`Plan::packet`]); [`Planner::plan`] reads both.
    pub basis: String,
    /// Boundary mode.
    pub mode: Mode,
    /// Decomposition level (a packet's deepest leaf).
    pub level: usize,
}

/// Candidates for a best-basis search.
#[derive(Clone, Debug)]
pub struct SearchSpace {
    /// Bases to try.
    pub bases: Vec<Arc<Basis>>,
    /// Modes to try.
    pub modes: Vec<Mode>,
    /// Levels to try: 1 to each basis and mode's [`Mode::shrinking_levels`], capped here.
    pub max_level: usize,
    /// Only this level (any level the plan accepts), in place of the range above.
    pub level: Option<usize>,
    /// Also try, per basis and mode, the Coifman–Wickerhauser packet tree of each
    /// [`PacketCost`] ([`super::packet`]).
    pub packets: bool,
}

impl SearchSpace {
    /// Every built-in basis (dmey excluded: its FIR approximation does not reconstruct
    /// exactly), every mode, every level that shrinks the approximation, and wavelet packets.
    #[must_use]
    pub fn all() -> SearchSpace {
        SearchSpace {
            bases: all_bases()
                .iter()
                .filter(|b| b.name != "dmey")
                .cloned()
                .collect(),
            modes: Mode::ALL.to_vec(),
            max_level: usize::MAX,
            level: None,
            packets: true,
        }
    }

    /// One basis, every mode and level, no packets.
    #[must_use]
    pub fn single(b: Arc<Basis>) -> SearchSpace {
        SearchSpace {
            bases: vec![b],
            modes: Mode::ALL.to_vec(),
            max_level: usize::MAX,
            level: None,
            packets: false,
        }
    }
}

/// The result of a best-basis search.
#[derive(Clone, Debug)]
pub struct BestBasis {
    /// What was chosen.
    pub choice: BasisChoice,
    /// The compressed spectrum.
    pub compressed: Compressed1d,
    /// Its errors against the input (of the raw reconstruction).
    pub errors: RelativeErrors,
    /// The criterion's value for it (e(L2) in percent for [`best_basis`]).
    pub score: f64,
    /// How many candidates were tried (transform × coefficient ranking).
    pub candidates: usize,
}

/// Indices of `coeffs` by decreasing magnitude |c| (ties by index): PyWavelets' N-term
/// selection, which ignores the atoms' norms.
fn magnitude_ranking(coeffs: &[f64]) -> Vec<(f64, u32)> {
    let mut r: Vec<(f64, u32)> = coeffs
        .iter()
        .enumerate()
        .map(|(i, c)| (c.abs(), i as u32))
        .collect();
    r.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    r
}

/// The transforms a search over `space` tries on `x`: every basis × mode × level up to where
/// the approximation stops shrinking, and the packet trees.
fn candidate_plans(
    planner: &Planner,
    x: &[f64],
    space: &SearchSpace,
    target: Target,
) -> Result<Vec<Arc<Plan>>, PlanError> {
    // A threshold is on contributions, which need every atom's norm: a fresh packet plan
    // would compute them for each signal, so packets join searches for the other targets,
    // which rank them by magnitude.
    let packets = space.packets && !matches!(target, Target::Threshold(_));
    use rayon::prelude::*;
    let n = x.len();
    let pairs: Vec<(&Arc<Basis>, Mode)> = space
        .bases
        .iter()
        .flat_map(|b| space.modes.iter().map(move |&m| (b, m)))
        .collect();
    let per_pair = pairs
        .par_iter()
        .map(|&(b, mode)| -> Result<Vec<Arc<Plan>>, PlanError> {
            let mut plans = Vec::new();
            let top = mode
                .shrinking_levels(n, b.filter_len())
                .max(1)
                .min(space.max_level);
            if let Some(level) = space.level {
                plans.push(planner.plan(&b.name, mode, n, level)?);
                return Ok(plans);
            }
            for level in 1..=top {
                plans.push(planner.plan(&b.name, mode, n, level)?);
            }
            if packets && top >= 2 {
                let table = packet_table(b, mode, x, top);
                let mut codes: Vec<(String, usize)> = Vec::new();
                for cost in PacketCost::ALL {
                    let (code, deepest, _) = best_tree_of(&table, cost);
                    // A wavedec-shaped tree (`1…10…0`) is already a candidate above.
                    let wavedec = code.len() == 2 * deepest + 1
                        && code.bytes().take(deepest).all(|c| c == b'1');
                    if deepest >= 1 && !wavedec && !codes.iter().any(|c| c.0 == code) {
                        codes.push((code, deepest));
                    }
                }
                for (code, deepest) in codes {
                    // Built here, not cached: the trees follow the signal.
                    plans.push(Arc::new(Plan::packet(b.clone(), mode, n, deepest, &code)?));
                }
            }
            Ok(plans)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(per_pair.into_iter().flatten().collect())
}

/// Tries every transform of `space` on `x` (every basis × mode × level up to where the
/// approximation stops shrinking, and the best packet trees) and keeps the best for `target`
/// by e(L2): the lowest e(L2) for `Keep`/`Ratio`, the fewest coefficients (then lowest
/// e(L2)) for `ErrorL2Percent`/`Threshold`. [`best_basis_by`] takes another criterion.
///
/// # Errors
/// [`PlanError::Empty`] for an empty signal.
pub fn best_basis(
    planner: &Planner,
    x: &[f64],
    space: &SearchSpace,
    target: Target,
) -> Result<BestBasis, PlanError> {
    let l2 = |r: &[f64]| RelativeErrors::between(x, r, None).e_l2_percent;
    best_basis_by(planner, x, space, target, &l2)
}

/// [`best_basis`] with the error `score` of a reconstruction (the raw synthesis of the kept
/// coefficients, n samples; lower is better) in place of e(L2). For `Keep` and `Ratio` each
/// transform is tried with two N-term selections, by contribution `|c|·‖atom‖` and by
/// magnitude `|c|` (PyWavelets' habit; they differ for the non-orthonormal transforms), and
/// the better kept. The candidates are evaluated in parallel; the choice does not depend on
/// their order (ties go to the earlier candidate).
///
/// # Errors
/// [`PlanError::Empty`] for an empty signal.
pub fn best_basis_by(
    planner: &Planner,
    x: &[f64],
    space: &SearchSpace,
    target: Target,
    score: &(dyn Fn(&[f64]) -> f64 + Sync),
) -> Result<BestBasis, PlanError> {
    use rayon::prelude::*;
    let n = x.len();
    if n == 0 {
        return Err(PlanError::Empty);
    }
    let plans = candidate_plans(planner, x, space, target)?;
    let by_count = matches!(target, Target::ErrorL2Percent(_) | Target::Threshold(_));
    let key = |b: &BestBasis| {
        let k = b.compressed.kept_count() as f64;
        if by_count { (k, b.score) } else { (b.score, k) }
    };
    let evaluate = |plan: &Arc<Plan>| -> (BestBasis, usize) {
        let coeffs = plan.analyze(x);
        let by_size = magnitude_ranking(&coeffs);
        let mut options = Vec::with_capacity(2);
        // A packet plan is made for this signal alone: ranking it by magnitude spares the
        // norms of all its atoms (equal to the contributions for orthonormal packets).
        if !plan.is_packet() {
            options.push(compress_ranked(
                plan,
                x,
                &coeffs,
                &ranking(plan, &coeffs),
                target,
            ));
        }
        if plan.is_packet() || matches!(target, Target::Keep(_) | Target::Ratio(_)) {
            let c = compress_ranked(plan, x, &coeffs, &by_size, target);
            if options.first().is_none_or(|o| o.kept != c.kept) {
                options.push(c);
            }
        }
        let tried = options.len();
        let best = options
            .into_iter()
            .map(|c| {
                let r = c.reconstruct();
                BestBasis {
                    choice: BasisChoice {
                        basis: plan.basis_name().to_string(),
                        mode: plan.mode(),
                        level: plan.level(),
                    },
                    errors: RelativeErrors::between(x, &r, None),
                    score: score(&r),
                    compressed: c,
                    candidates: 0,
                }
            })
            .reduce(|a, b| if better(key(&b), key(&a)) { b } else { a })
            .expect("one option");
        (best, tried)
    };
    let (best, tried) = plans
        .par_iter()
        .map(evaluate)
        .collect::<Vec<_>>()
        .into_iter()
        .reduce(|(a, ta), (b, tb)| {
            let keep = if better(key(&b), key(&a)) { b } else { a };
            (keep, ta + tb)
        })
        .expect("at least one candidate");
    Ok(BestBasis {
        candidates: tried,
        ..best
    })
}

/// Lexicographic "strictly better" on (primary, secondary), NaN never better.
fn better(a: (f64, f64), z: (f64, f64)) -> bool {
    a.0 < z.0 || (a.0 == z.0 && a.1 < z.1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::basis::basis;
    use rand::{RngExt, SeedableRng};

    fn smooth(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 / n as f64;
                0.2 + 0.6 * (-((t - 0.6) / 0.15).powi(2)).exp() + 0.1 * t
            })
            .collect()
    }

    #[test]
    fn errors_definition() {
        let e = RelativeErrors::between(&[1.0, 2.0, 2.0], &[1.0, 2.0, 3.0], None);
        assert!((e.e_l1_percent - 20.0).abs() < 1e-12);
        assert!((e.e_l2_percent - 100.0 / 3.0).abs() < 1e-12);
        let z = RelativeErrors::between(&[0.0; 3], &[0.0; 3], None);
        assert_eq!(z.e_l2_percent, 0.0);
        assert!(
            RelativeErrors::between(&[0.0], &[1.0], None)
                .e_l1_percent
                .is_infinite()
        );
    }

    #[test]
    fn keep_n_is_optimal_for_orthonormal() {
        // For an orthonormal transform, keeping the N largest is the best N-term
        // approximation: no other N-subset (tested against random subsets) does better, and
        // the error equals the quadrature sum of dropped coefficients.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(21);
        let x = smooth(64);
        let plan = Planner::global()
            .plan("db4", Mode::Periodization, 64, 3)
            .unwrap();
        let c = compress(&plan, &x, Target::Keep(8));
        let e = RelativeErrors::between(&x, &c.reconstruct(), None).e_l2_percent;
        let coeffs = plan.analyze(&x);
        let kept: Vec<u32> = c.kept.iter().map(|k| k.0).collect();
        let dropped: f64 = coeffs
            .iter()
            .enumerate()
            .filter(|(i, _)| !kept.contains(&(*i as u32)))
            .map(|(_, v)| v * v)
            .sum();
        let norm: f64 = x.iter().map(|v| v * v).sum();
        assert!((e - 100.0 * (dropped / norm).sqrt()).abs() < 1e-9);
        for _ in 0..200 {
            let mut idx: Vec<usize> = (0..coeffs.len()).collect();
            for i in 0..8 {
                let j = rng.random_range(i..idx.len());
                idx.swap(i, j);
            }
            let mut d = vec![0.0; coeffs.len()];
            for &i in &idx[..8] {
                d[i] = coeffs[i];
            }
            let y = plan.synthesize(&d);
            assert!(RelativeErrors::between(&x, &y, None).e_l2_percent >= e - 1e-12);
        }
    }

    #[test]
    fn set_error_bounded_by_contributions() {
        // Biorthogonal, expansive mode: the error of a dropped set never exceeds the sum of
        // the dropped contributions.
        let x = smooth(80);
        for name in ["bior4.4", "rbio3.1", "vill2", "db6"] {
            for mode in Mode::ALL {
                let plan = Planner::global().plan(name, mode, 80, 3).unwrap();
                let coeffs = plan.analyze(&x);
                let c = compress(&plan, &x, Target::Keep(10));
                let y = c.reconstruct();
                let err: f64 = x
                    .iter()
                    .zip(&y)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let kept: Vec<u32> = c.kept.iter().map(|k| k.0).collect();
                let bound: f64 = coeffs
                    .iter()
                    .zip(plan.atom_norms())
                    .enumerate()
                    .filter(|(i, _)| !kept.contains(&(*i as u32)))
                    .map(|(_, (c, n))| c.abs() * n)
                    .sum();
                assert!(err <= bound * (1.0 + 1e-12) + 1e-15, "{name} {mode}");
            }
        }
    }

    #[test]
    fn targets() {
        let x = smooth(80);
        let plan = Planner::global()
            .plan("sym4", Mode::Symmetric, 80, 3)
            .unwrap();
        assert_eq!(compress(&plan, &x, Target::Ratio(20.0)).kept_count(), 4);
        assert_eq!(compress(&plan, &x, Target::Keep(0)).kept_count(), 1);
        let e = compress(&plan, &x, Target::ErrorL2Percent(0.5));
        let got = RelativeErrors::between(&x, &e.reconstruct(), None).e_l2_percent;
        assert!(got <= 0.5);
        let fewer = Compressed1d {
            plan: plan.clone(),
            kept: keep_first(
                &plan.analyze(&x),
                &ranking(&plan, &plan.analyze(&x)),
                e.kept_count() - 1,
            ),
        };
        assert!(RelativeErrors::between(&x, &fewer.reconstruct(), None).e_l2_percent > 0.5);
        let t = compress(&plan, &x, Target::Threshold(0.0));
        assert_eq!(t.kept_count(), plan.coeff_len());
    }

    #[test]
    fn best_basis_beats_or_equals_every_single_basis() {
        let x = smooth(80);
        let planner = Planner::new();
        let space = SearchSpace {
            bases: ["haar", "db4", "sym6", "bior4.4"]
                .iter()
                .map(|n| basis(n).unwrap())
                .collect(),
            modes: Mode::ALL.to_vec(),
            max_level: 4,
            level: None,
            packets: true,
        };
        let best = best_basis(&planner, &x, &space, Target::Keep(6)).unwrap();
        for b in &space.bases {
            let mut one = SearchSpace::single(b.clone());
            one.max_level = 4;
            let single = best_basis(&planner, &x, &one, Target::Keep(6)).unwrap();
            assert!(best.errors.e_l2_percent <= single.errors.e_l2_percent + 1e-12);
        }
        assert_eq!(best.compressed.kept_count(), 6);
    }

    #[test]
    fn the_search_goes_past_dwt_max_level_and_tries_both_selections() {
        // The search's answer is the brute-force minimum over every level that still shrinks
        // the approximation (past PyWavelets' dwt_max_level, which is 3 for sym4 at n = 80)
        // and over both N-term selections, written out here without the search.
        let x = smooth(80);
        let planner = Planner::new();
        let b = basis("sym4").unwrap();
        assert_eq!(b.max_level(80), 3);
        let mut one = SearchSpace::single(b.clone());
        one.modes = vec![Mode::Symmetric, Mode::Zero];
        let best = best_basis(&planner, &x, &one, Target::Keep(3)).unwrap();
        let mut brute = f64::INFINITY;
        let mut levels = 0;
        for &mode in &one.modes {
            let top = mode.shrinking_levels(80, b.filter_len());
            levels = levels.max(top);
            for level in 1..=top {
                let plan = planner.plan("sym4", mode, 80, level).unwrap();
                let coeffs = plan.analyze(&x);
                let by_contribution = ranking(&plan, &coeffs);
                for ranked in [by_contribution, magnitude_ranking(&coeffs)] {
                    let mut d = vec![0.0; coeffs.len()];
                    for &(_, i) in &ranked[..3] {
                        d[i as usize] = coeffs[i as usize];
                    }
                    let e = RelativeErrors::between(&x, &plan.synthesize(&d), None).e_l2_percent;
                    brute = brute.min(e);
                }
            }
        }
        assert!(levels > 3, "levels past dwt_max_level are tried");
        assert!((best.errors.e_l2_percent - brute).abs() < 1e-12);
        assert_eq!(best.score, best.errors.e_l2_percent);
    }
}
