//! The choice of spherical basis for a directional space (DESIGN §3.2): spherical Haar on the
//! triangles, or a lifted vertex basis ([`crate::wavelet::lifting`]) one level finer, judged
//! against the same triangle table.
//!
//! A vertex space takes the function's hat-weighted averages at the level-(L + 1) vertices
//! (from the source, as [`crate::wavelet::lifting::VertexMesh::hat_averages`] gives them), so
//! its kept coefficients are compared at equal counts with Haar's on the level-L table: the
//! statistics (initial size, ratio, e(L1), e(L2)) are all against the table, and the
//! reconstruction is averaged onto its triangles ([`VertexSpace`]).
//!
//! **Targets.** The lifted bases are not orthonormal, so no error is exact in coefficient
//! space. A ratio target takes the threshold scale whose kept count is nearest (the critical-
//! scale histogram, as for Haar). An e(L2) target bisects on the kept count, each step with the
//! exact pass against the table (at most 24 steps; an EDF's exact pass is a few milliseconds).
//!
//! **The search.** [`best_sphere_basis`] compresses with each candidate at the same target and
//! keeps the best: at a ratio (or thresholds), the lowest e(L2); at an e(L2) target, the
//! highest ratio among those that meet it (all missing it: the lowest e(L2)). With
//! [`SphereCriterion::AccuracyPerUs`] each score is divided by the measured µs per evaluation
//! ([`crate::quantity::pipeline::time_eval_us`], 4,000 seeded directions), so a choice
//! depends on the machine's timing and is reported with it.
//!
//! **Validity.** Reconstructed values are clamped at zero as for Haar (the clamp is part of
//! the representation), and sampling trees are built from the reconstructed triangle
//! averages ([`crate::sampling::edf_tree`]), so importance sampling keeps an exact pdf.

use std::sync::Arc;
use std::time::Instant;

use super::directional::{Compressed, Samples, Settings, Tabulated, finish, unfinished};
use super::pipeline::{CompressionTarget, time_eval_us};
use crate::wavelet::dwt::Plan;
use crate::wavelet::lifting::{SpaceBasis, VertexBasis, VertexCoeffs, VertexSpace};
use crate::wavelet::nested::{
    Compressible, FlatTree, SparseSphere, compress_quantity, critical_histogram, effective_eps,
};

pub use crate::wavelet::lifting::{SphereChoice, SphereCriterion};

/// One basis tried by [`best_sphere_basis`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Candidate {
    /// `haar`, `linear` or `butterfly`.
    pub basis: String,
    /// Kept innermost coefficients.
    pub kept: usize,
    /// initial / kept.
    pub ratio: f64,
    /// e(L1), percent, against the table.
    pub e_l1_percent: f64,
    /// e(L2), percent, against the table.
    pub e_l2_percent: f64,
    /// µs per evaluation (measured for the per-µs criterion; NaN otherwise).
    pub eval_us: f64,
}

/// The vertex transform of one-direction vertex values in `space`.
#[must_use]
pub fn transform_vertices<S: Compressible>(
    values: Vec<S>,
    space: &Arc<VertexSpace>,
) -> VertexCoeffs<S> {
    VertexCoeffs {
        coeffs: space.mesh.analyze_values(space.basis, values),
        space: space.clone(),
    }
}

/// Compresses a vertex transform with `settings`' thresholds times `scale`, and makes the
/// exact pass against `table` (the level-L triangle table of the same function).
///
/// # Panics
/// If the table is not the one-space level-L table the vertex space pairs with.
#[must_use]
pub fn compress_vertex_table<S: Compressible + Samples>(
    table: &Tabulated<S>,
    q: &VertexCoeffs<S>,
    settings: &Settings,
    plan: Option<Arc<Plan>>,
    scale: f64,
) -> Compressed<S> {
    assert!(
        table.meshes.len() == 1 && table.meshes[0].level == q.space.table_level(),
        "a one-space table at the vertex space's table level"
    );
    let t0 = Instant::now();
    let mut st = settings.clone();
    st.eps = settings.eps.iter().map(|e| e * scale).collect();
    let r = compress_quantity(q, &st.eps, st.adaptive, st.mode, plan.clone())
        .unwrap_or_else(|| SparseSphere::from_items(q.coeffs.len(), Vec::new()));
    let root = FlatTree::new::<VertexCoeffs<S>>(&r);
    let kept = <VertexCoeffs<S> as Compressible>::kept_scalars(&r);
    let bytes = <VertexCoeffs<S> as Compressible>::stored_bytes(&r);
    let mut c = unfinished(table, root, kept, bytes, &st, plan);
    c.bases = vec![SpaceBasis::Vertex(q.space.clone())];
    finish(table, &mut c, None);
    c.stats.analysis_secs = t0.elapsed().as_secs_f64();
    c
}

/// Compresses a vertex transform to `target` (module doc).
#[must_use]
pub fn compress_vertex_to<S: Compressible + Samples>(
    table: &Tabulated<S>,
    q: &VertexCoeffs<S>,
    settings: &Settings,
    plan: Option<Arc<Plan>>,
    target: CompressionTarget,
) -> Compressed<S> {
    let t0 = Instant::now();
    let at = |scale: f64| compress_vertex_table(table, q, settings, plan.clone(), scale);
    let hist = || {
        critical_histogram(
            q,
            &effective_eps(&settings.eps, settings.mode),
            settings.adaptive,
            settings.mode,
            plan.clone(),
        )
    };
    let values = table.leaves.first().map_or(1, |v| v.samples().len());
    let initial = table.leaves.len() * values;
    let mut c = match target {
        CompressionTarget::Thresholds => at(1.0),
        CompressionTarget::Ratio(r) => {
            let want = ((initial as f64 / r).round() as usize).max(1);
            let h = hist();
            if h.count() <= want {
                at(0.0)
            } else {
                at(h.scale_for_count(want).0)
            }
        }
        CompressionTarget::ErrorL2Percent(e) => {
            let h = hist();
            // Bisect on the kept count: the largest scale (fewest coefficients) within e.
            let mut best = at(0.0);
            if best.stats.e_l2_percent <= e {
                let (mut lo, mut hi) = (1usize, h.count().max(1));
                for _ in 0..24 {
                    if lo >= hi {
                        break;
                    }
                    let mid = lo + (hi - lo) / 2;
                    let c = at(h.scale_for_count(mid).0);
                    if c.stats.e_l2_percent <= e {
                        hi = mid;
                        if c.stats.kept <= best.stats.kept {
                            best = c;
                        }
                    } else {
                        lo = mid + 1;
                    }
                }
            }
            best
        }
    };
    c.stats.analysis_secs = t0.elapsed().as_secs_f64();
    c
}

/// Compresses with each candidate compression maker and keeps the best by `criterion`
/// (module doc): returns it with every candidate's figures. `make` is called once per basis
/// of `bases`.
///
/// # Panics
/// If `bases` is empty.
pub fn best_sphere_basis<S: Compressible>(
    bases: &[SphereChoice],
    target: CompressionTarget,
    criterion: SphereCriterion,
    mut make: impl FnMut(SphereChoice) -> Compressed<S>,
) -> (Compressed<S>, Vec<Candidate>) {
    assert!(!bases.is_empty(), "at least one basis");
    let mut rows = Vec::new();
    let mut best: Option<(f64, Compressed<S>)> = None;
    for &b in bases {
        let c = make(b);
        let eval_us = match criterion {
            SphereCriterion::Accuracy => f64::NAN,
            SphereCriterion::AccuracyPerUs => time_eval_us(&c, 4000),
        };
        let us = if eval_us.is_nan() { 1.0 } else { eval_us };
        let score = match target {
            CompressionTarget::ErrorL2Percent(e) if c.stats.e_l2_percent <= e => {
                // Meeting the target: fewer coefficients (a higher ratio) wins; scores below
                // zero rank every basis that meets it ahead of those that miss.
                -c.stats.ratio / us
            }
            _ => criterion.score(c.stats.e_l2_percent, us),
        };
        rows.push(Candidate {
            basis: c.bases[0].name().into(),
            kept: c.stats.kept,
            ratio: c.stats.ratio,
            e_l1_percent: c.stats.e_l1_percent,
            e_l2_percent: c.stats.e_l2_percent,
            eval_us,
        });
        if best.as_ref().is_none_or(|(s, _)| score < *s) {
            best = Some((score, c));
        }
    }
    (best.expect("one basis").1, rows)
}

/// Every basis an automatic search tries.
pub const ALL_BASES: [SphereChoice; 3] = [
    SphereChoice::Haar,
    SphereChoice::Vertex(VertexBasis::Linear),
    SphereChoice::Vertex(VertexBasis::Butterfly),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantity::edf::{BuiltEdf, build_from_ies};
    use crate::spectrum::WavelengthGrid;
    use crate::wavelet::Mode;
    use crate::wavelet::nested::ThresholdMode;

    fn downlight(level: usize) -> BuiltEdf {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../assets/luminaires/waverad_downlight.ies");
        build_from_ies(
            &path,
            "D65",
            level,
            WavelengthGrid::VISIBLE_80,
            "haar",
            Mode::Periodization,
            None,
        )
        .unwrap()
    }

    fn settings() -> Settings {
        Settings {
            eps: vec![1.0, 1.0],
            adaptive: false,
            mode: ThresholdMode::Generic,
        }
    }

    #[test]
    fn a_vertex_edf_evaluates_what_its_slice_averages_and_meets_its_targets() {
        let e = downlight(3);
        for b in VertexBasis::ALL {
            let choice = SphereChoice::Vertex(b);
            // Lossless: only the hat averaging differs from the table (a smooth lamp).
            let space = VertexSpace::shared(4, b);
            let q = transform_vertices(e.vertex_values(), &space);
            let zero = compress_vertex_table(&e.table, &q, &settings(), Some(e.plan.clone()), 0.0);
            assert!(
                zero.stats.e_l2_percent < 5.0,
                "{b:?}: {}",
                zero.stats.e_l2_percent
            );
            assert_eq!(zero.bases[0].name(), b.name());
            // Point evaluations average to the slice: the mean of the evaluated EDF over a
            // triangle's points is its slice value (to the planar interpolation: 1 %).
            let slice = zero.slice(None);
            let m = zero.value_len();
            let tris = e.table.meshes[0].leaf_triangles();
            let mut sc = zero.scratch();
            let mut out = vec![0.0; m];
            let peak = slice.iter().fold(0.0f64, |a, v| a.max(*v));
            for (i, t) in tris.iter().enumerate().step_by(37) {
                let pts = crate::wavelet::octa::stratified_points(t, 12);
                let mut mean = vec![0.0; m];
                for d in &pts {
                    zero.eval_with_scratch(&[*d], &mut out, &mut sc);
                    for (a, v) in mean.iter_mut().zip(&out) {
                        *a += v / pts.len() as f64;
                    }
                }
                let want = &slice[i * m..(i + 1) * m];
                for (a, w) in mean.iter().zip(want) {
                    assert!((a - w).abs() < 0.01 * peak, "{b:?} tri {i}: {a} vs {w}");
                }
            }
            // The ratio target is met within 1 %, the error target kept.
            let (r, _) = e.compress(&settings(), CompressionTarget::Ratio(20.0), choice);
            assert!(
                (r.stats.ratio - 20.0).abs() < 0.2,
                "{b:?}: {}",
                r.stats.ratio
            );
            let (t, _) = e.compress(&settings(), CompressionTarget::ErrorL2Percent(3.0), choice);
            assert!(
                t.stats.e_l2_percent <= 3.0 && t.stats.ratio > 2.0,
                "{b:?}: {:?}",
                t.stats
            );
        }
    }

    #[test]
    fn the_automatic_choice_is_the_best_candidate() {
        let e = downlight(3);
        for target in [
            CompressionTarget::Ratio(30.0),
            CompressionTarget::ErrorL2Percent(2.0),
        ] {
            let (c, rows) = e.compress(
                &settings(),
                target,
                SphereChoice::Auto(SphereCriterion::Accuracy),
            );
            assert_eq!(rows.len(), 3);
            let want = match target {
                CompressionTarget::ErrorL2Percent(x) => rows
                    .iter()
                    .filter(|r| r.e_l2_percent <= x)
                    .max_by(|a, b| a.ratio.total_cmp(&b.ratio))
                    .unwrap(),
                _ => rows
                    .iter()
                    .min_by(|a, b| a.e_l2_percent.total_cmp(&b.e_l2_percent))
                    .unwrap(),
            };
            assert_eq!(c.bases[0].name(), want.basis, "{target:?}: {rows:?}");
            // The smooth downlight: a vertex basis wins at an equal ratio.
            if let CompressionTarget::Ratio(_) = target {
                assert_ne!(want.basis, "haar", "{rows:?}");
            }
        }
        assert_eq!(
            "auto-per-us".parse(),
            Ok(SphereChoice::Auto(SphereCriterion::AccuracyPerUs))
        );
        assert!(
            "spline"
                .parse::<SphereChoice>()
                .unwrap_err()
                .contains("butterfly")
        );
    }
}
