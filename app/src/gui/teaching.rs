//! Teaching mode's computations: the approximation of a signal at each level of its 1D
//! decomposition, the detail each level adds, the scaling and wavelet functions of a basis,
//! and reconstructions with hand-removed coefficients.

use std::sync::Arc;

use glam::DVec3;
use rayon::prelude::*;
use waverad::quantity::directional::Settings;
use waverad::wavelet::compress::RelativeErrors;
use waverad::wavelet::index::{IndexEntry, ThresholdIndex};
use waverad::wavelet::sphere::{PathWeight, SphereMesh};

use super::model::{Built, Kind, LobeScalar, Params, Source};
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

/// The generic transform's nesting, read from a quantity's threshold index (which holds the
/// whole analysis, every non-zero coefficient): the outer coefficients, the inner sphere of
/// coefficients that a picked one carries, the wavelet spectrum of a picked inner one; and
/// coefficients removed by hand at any depth, with the lobe at the incoming direction and the
/// e(L2) they cost.
///
/// Levels are the index's: a BRDF has (incoming, outgoing, wavelength), an EDF (directions,
/// wavelength), a monochrome phase function (incoming, outgoing).
pub struct Nesting {
    built: Arc<Built>,
    settings: Settings,
    root: Vec<IndexEntry>,
    /// The picked entry per level, outer first (a prefix of the levels).
    pub picked: Vec<IndexEntry>,
    /// The removals: each the path of entries from the outermost to the removed one.
    removed: Vec<Vec<IndexEntry>>,
    /// ‖quantity‖², once computed.
    norm2: std::sync::OnceLock<f64>,
}

/// The lobe at the incoming direction (one scalar per finest triangle of the lobe's space),
/// without and with the removals.
pub struct NestedLobes {
    /// The table's lobe (every coefficient).
    pub original: Vec<f64>,
    /// With the removed coefficients taken out.
    pub removed: Vec<f64>,
    /// Relative L2 change of the lobe over its sphere (solid-angle weighted), percent.
    pub change_percent: f64,
}

impl Nesting {
    /// The nesting of a directional quantity with `params`' index (None for a spectrum or a
    /// loaded asset, which keep no analysis). Picks the largest entry of every level.
    #[must_use]
    pub fn new(built: Arc<Built>, params: &Params) -> Option<Nesting> {
        if !matches!(built.source, Source::Spectral(_) | Source::Mono(_)) {
            return None;
        }
        let settings = params.settings();
        let mut n = Nesting {
            built,
            settings,
            root: Vec::new(),
            picked: Vec::new(),
            removed: Vec::new(),
            norm2: std::sync::OnceLock::new(),
        };
        n.root = n.index().entries(0, None);
        n.pick_largest_from(0);
        Some(n)
    }

    fn index(&self) -> &ThresholdIndex {
        match &self.built.source {
            Source::Spectral(t) => t.index(&self.settings),
            Source::Mono(t) => t.index(&self.settings),
            _ => unreachable!("checked in new"),
        }
    }

    fn meshes(&self) -> &[Arc<SphereMesh>] {
        match &self.built.source {
            Source::Spectral(t) => &t.table.meshes,
            Source::Mono(t) => &t.table.meshes,
            _ => unreachable!("checked in new"),
        }
    }

    fn plan(&self) -> Option<&Arc<Plan>> {
        match &self.built.source {
            Source::Spectral(t) => t.plan.as_ref(),
            _ => None,
        }
    }

    /// The lobe's space (the innermost directional one).
    #[must_use]
    pub fn lobe_mesh(&self) -> &SphereMesh {
        self.meshes().last().expect("a mesh")
    }

    /// Whether the quantity has an outer directional space (a BRDF, a phase function).
    #[must_use]
    pub fn has_outer(&self) -> bool {
        self.meshes().len() == 2
    }

    /// Number of levels (spaces), outer first.
    #[must_use]
    pub fn depth(&self) -> usize {
        self.index().depth()
    }

    /// The name of level `lvl`'s space.
    #[must_use]
    pub fn space_name(&self, lvl: usize) -> &'static str {
        self.built.kind.spaces()[lvl]
    }

    /// Whether level `lvl` holds spectral coefficients.
    #[must_use]
    pub fn is_spectral(&self, lvl: usize) -> bool {
        lvl >= self.meshes().len()
    }

    /// The entries of level `lvl` under the picked entry of level `lvl − 1` (sorted by
    /// decreasing relative magnitude), empty when nothing is picked there.
    #[must_use]
    pub fn entries(&self, lvl: usize) -> Vec<IndexEntry> {
        match lvl {
            0 => self.root.clone(),
            l => self
                .picked
                .get(l - 1)
                .map(|p| self.index().entries(l, Some(p.at)))
                .unwrap_or_default(),
        }
    }

    /// Picks entry `e` of level `lvl` (one of [`Nesting::entries`]`(lvl)`), and the largest
    /// entry of every level below it.
    pub fn pick(&mut self, lvl: usize, e: IndexEntry) {
        self.picked.truncate(lvl);
        self.picked.push(e);
        self.pick_largest_from(lvl + 1);
    }

    /// Picks the largest outer coefficient whose support contains `incoming` (so that
    /// removing it changes the lobe shown there), when there is an outer space.
    pub fn pick_on_path(&mut self, incoming: DVec3) {
        if let Some(e) = self
            .root
            .iter()
            .copied()
            .find(|e| self.on_path(e.index, incoming))
        {
            self.pick(0, e);
        }
    }

    fn pick_largest_from(&mut self, lvl: usize) {
        self.picked.truncate(lvl);
        for l in lvl..self.depth() {
            match self.entries(l).first() {
                Some(&e) => self.picked.push(e),
                None => break,
            }
        }
    }

    /// The path of entries to entry `e` of level `lvl` (the picked entries above it).
    fn path_to(&self, lvl: usize, e: IndexEntry) -> Vec<IndexEntry> {
        let mut p = self.picked[..lvl.min(self.picked.len())].to_vec();
        p.push(e);
        p
    }

    /// Removes entry `e` of level `lvl` by hand (everything below it goes too), or puts it
    /// back.
    pub fn toggle(&mut self, lvl: usize, e: IndexEntry) {
        let path = self.path_to(lvl, e);
        match self.removed.iter().position(|r| *r == path) {
            Some(i) => {
                self.removed.remove(i);
            }
            None => self.removed.push(path),
        }
    }

    /// Whether entry `e` of level `lvl` was removed by hand.
    #[must_use]
    pub fn is_removed(&self, lvl: usize, e: IndexEntry) -> bool {
        let path = self.path_to(lvl, e);
        self.removed.contains(&path)
    }

    /// Whether the entries of level `lvl` are gone with a removed entry above them (one of
    /// the picked entries of the levels before).
    #[must_use]
    pub fn removed_above(&self, lvl: usize) -> bool {
        let above = &self.picked[..lvl.min(self.picked.len())];
        self.removed
            .iter()
            .any(|r| r.len() <= above.len() && above.starts_with(r))
    }

    /// Puts every removed coefficient back.
    pub fn restore_all(&mut self) {
        self.removed.clear();
    }

    /// Number of entries removed by hand.
    #[must_use]
    pub fn removed_count(&self) -> usize {
        self.removed.len()
    }

    /// The removals that no other removal contains (the others cost nothing more).
    fn maximal_removals(&self) -> impl Iterator<Item = &Vec<IndexEntry>> {
        self.removed.iter().filter(|r| {
            !self
                .removed
                .iter()
                .any(|o| o.len() < r.len() && r.starts_with(o))
        })
    }

    /// e(L2) of the whole quantity with the removed coefficients taken out, percent, before
    /// the clamp at zero: ‖removed part‖ / ‖quantity‖ in the solid-angle weighted norm. Exact
    /// for every basis: the spherical transforms are orthonormal, and each directional
    /// coefficient's removed spectrum is synthesised to measure it (a biorthogonal or
    /// expansive 1D basis is not orthonormal, so its coefficients' energies would only
    /// estimate it).
    #[must_use]
    pub fn e_l2_percent(&self) -> f64 {
        let total = self.norm_squared();
        if total <= 0.0 || self.removed.is_empty() {
            return 0.0;
        }
        let removed: f64 = match self.plan() {
            Some(plan) => {
                let n_dir = self.meshes().len();
                let width = plan.coeff_len();
                // Ordered, so that the sum (and the figure shown) is the same on every run.
                let mut rows: std::collections::BTreeMap<Vec<u32>, Vec<f64>> =
                    std::collections::BTreeMap::new();
                for r in self.maximal_removals() {
                    self.scalars_of(r, &mut |idx, v| {
                        rows.entry(idx[..n_dir].to_vec())
                            .or_insert_with(|| vec![0.0; width])[idx[n_dir] as usize] += v;
                    });
                }
                rows.values()
                    .map(|c| plan.synthesize(c).iter().map(|x| x * x).sum::<f64>())
                    .sum()
            }
            None => self
                .maximal_removals()
                .map(|r| r.last().expect("a path").energy)
                .sum(),
        };
        100.0 * (removed / total).min(1.0).sqrt()
    }

    /// ‖quantity‖²: Σ over the table's tuples of their solid angles' product times the
    /// squared samples (computed once).
    fn norm_squared(&self) -> f64 {
        *self.norm2.get_or_init(|| {
            let meshes = self.meshes();
            let n_in = meshes.last().expect("a mesh").len();
            let weight = |i: usize| -> f64 {
                match meshes.len() {
                    1 => meshes[0].leaf_areas()[i],
                    _ => meshes[0].leaf_areas()[i / n_in] * meshes[1].leaf_areas()[i % n_in],
                }
            };
            match &self.built.source {
                Source::Spectral(t) => (0..t.table.leaves.len())
                    .into_par_iter()
                    .map(|i| weight(i) * t.leaf(i).iter().map(|x| x * x).sum::<f64>())
                    .sum(),
                Source::Mono(t) => t
                    .table
                    .leaves
                    .iter()
                    .enumerate()
                    .map(|(i, v)| weight(i) * v * v)
                    .sum(),
                _ => unreachable!("checked in new"),
            }
        })
    }

    /// What coefficient `index` of level `lvl` is: its octahedral level and role, or its
    /// wavelet band.
    #[must_use]
    pub fn describe(&self, lvl: usize, index: u32) -> String {
        let i = index as usize;
        match self.meshes().get(lvl) {
            Some(mesh) => {
                let l = mesh.coefficient_level(i);
                let b = mesh.domain.base_count();
                if l == 0 {
                    format!("#{i}: scaling coefficient of base triangle {i} (its mean)")
                } else {
                    let parent = (i - b) / 3 - mesh.parents_before(l - 1);
                    format!(
                        "#{i}: wavelet {} of level-{} triangle {parent} (detail of level {l})",
                        (i - b) % 3 + 1,
                        l - 1
                    )
                }
            }
            None => match self.plan() {
                Some(p) if p.is_fixed() => format!("#{i}: coordinate {i} of {}", p.describe()),
                Some(p) => match p.layout().level_of(i) {
                    0 => format!("#{i}: approximation band of {}", p.describe()),
                    l => format!("#{i}: detail band {l} (1 = finest) of {}", p.describe()),
                },
                None => format!("#{i}"),
            },
        }
    }

    /// Whether the support of outer coefficient `index` (level 0 of a two-space quantity)
    /// contains `incoming`: only then does removing it change the lobe shown there.
    #[must_use]
    pub fn on_path(&self, index: u32, incoming: DVec3) -> bool {
        self.outer_weight(index, incoming).is_some_and(|w| w != 0.0)
    }

    /// The weight of outer coefficient `index` in the value at `incoming` (1 for a
    /// one-space quantity); None outside the domain.
    fn outer_weight(&self, index: u32, incoming: DVec3) -> Option<f64> {
        let meshes = self.meshes();
        if meshes.len() == 1 {
            return Some(1.0);
        }
        let mut buf = [PathWeight {
            index: 0,
            weight: 0.0,
        }; 64];
        let n = meshes[0].path_weights(incoming, &mut buf)?;
        Some(
            buf[..n]
                .iter()
                .find(|p| p.index == index)
                .map_or(0.0, |p| p.weight),
        )
    }

    /// Calls `f` with the index of every level (outer first) and the value of every
    /// innermost scalar below entry `e` of level `lvl`; `idx` holds the indices of the levels
    /// above it.
    fn scalars_under(
        &self,
        lvl: usize,
        e: IndexEntry,
        idx: &mut Vec<u32>,
        f: &mut impl FnMut(&[u32], f64),
    ) {
        idx.push(e.index);
        match e.value {
            Some(v) => f(idx, v),
            None => {
                for c in self.index().entries(lvl + 1, Some(e.at)) {
                    self.scalars_under(lvl + 1, c, idx, f);
                }
            }
        }
        idx.pop();
    }

    /// [`Nesting::scalars_under`] the last entry of removal path `r`.
    fn scalars_of(&self, r: &[IndexEntry], f: &mut impl FnMut(&[u32], f64)) {
        let mut idx: Vec<u32> = r[..r.len() - 1].iter().map(|e| e.index).collect();
        self.scalars_under(r.len() - 1, *r.last().expect("a path"), &mut idx, f);
    }

    /// Adds `w` times every scalar below removal path `r` into `acc`: one row of spectral
    /// coefficients (or one value when monochrome) per lobe-space coefficient.
    fn accumulate(&self, r: &[IndexEntry], w: f64, acc: &mut [f64]) {
        let lobe_level = self.meshes().len() - 1;
        let spectral = self.plan().is_some();
        let width = self.plan().map_or(1, |p| p.coeff_len());
        self.scalars_of(r, &mut |idx, v| {
            let k = idx[lobe_level] as usize;
            let s = if spectral {
                idx[lobe_level + 1] as usize
            } else {
                0
            };
            acc[k * width + s] += w * v;
        });
    }

    /// The scalar per lobe-space leaf of the coefficients in `acc`.
    fn synthesize(&self, acc: &[f64]) -> Vec<f64> {
        let mesh = self.meshes().last().expect("a mesh");
        let scalar = LobeScalar::new(self.built.kind, self.plan().is_some());
        match self.plan() {
            Some(plan) => {
                let width = plan.coeff_len();
                let rows: Vec<Vec<f64>> = acc
                    .chunks_exact(width)
                    .map(|c| {
                        if c.iter().all(|v| *v == 0.0) {
                            vec![0.0; plan.samples()]
                        } else {
                            plan.synthesize(c)
                        }
                    })
                    .collect();
                mesh.synthesize(&rows)
                    .iter()
                    .map(|v| scalar.of(v))
                    .collect()
            }
            None => mesh.synthesize(acc),
        }
    }

    fn acc_len(&self) -> usize {
        self.meshes().last().expect("a mesh").len() * self.plan().map_or(1, |p| p.coeff_len())
    }

    /// The lobe at `incoming` (ignored for a one-space quantity) without and with the
    /// removals; None outside the outer domain.
    #[must_use]
    pub fn lobes(&self, incoming: DVec3) -> Option<NestedLobes> {
        let meshes = self.meshes();
        let n_in = meshes.last().expect("a mesh").len();
        let offset = match meshes.len() {
            1 => 0,
            _ => meshes[0].locate(incoming)?.index as usize * n_in,
        };
        let scalar = LobeScalar::new(self.built.kind, self.plan().is_some());
        let original: Vec<f64> = (offset..offset + n_in)
            .map(|i| match &self.built.source {
                Source::Spectral(t) => scalar.of(&t.leaf(i)),
                Source::Mono(t) => t.table.leaves[i],
                _ => unreachable!("checked in new"),
            })
            .collect();
        let mut acc = vec![0.0; self.acc_len()];
        for r in self.maximal_removals() {
            let w = self.outer_weight(r[0].index, incoming)?;
            if w != 0.0 {
                self.accumulate(r, w, &mut acc);
            }
        }
        let delta = self.synthesize(&acc);
        let removed: Vec<f64> = original.iter().zip(&delta).map(|(a, d)| a - d).collect();
        let areas = meshes.last().expect("a mesh").leaf_areas();
        let norm = |v: &[f64]| -> f64 { v.iter().zip(areas).map(|(x, a)| a * x * x).sum() };
        let den = norm(&original);
        let change_percent = if den > 0.0 {
            100.0 * (norm(&delta) / den).sqrt()
        } else {
            0.0
        };
        Some(NestedLobes {
            original,
            removed,
            change_percent,
        })
    }

    /// The function over the lobe's space that picked outer coefficient carries (its inner
    /// sphere of coefficients, synthesised; the scalar per leaf), for a two-space quantity.
    #[must_use]
    pub fn inner_function(&self) -> Option<Vec<f64>> {
        if self.meshes().len() < 2 {
            return None;
        }
        let e = *self.picked.first()?;
        let mut acc = vec![0.0; self.acc_len()];
        self.accumulate(&[e], 1.0, &mut acc);
        Some(self.synthesize(&acc))
    }

    /// The spectrum that the picked lobe-space coefficient carries, on the plan's samples:
    /// the synthesis of its wavelet spectrum, and of what is left of it after the removals
    /// (spectral quantities only).
    #[must_use]
    pub fn picked_spectrum(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        let plan = self.plan()?;
        let lvl = self.meshes().len();
        self.picked.get(lvl - 1)?;
        let above = self.removed_above(lvl);
        let mut all = vec![0.0; plan.coeff_len()];
        let mut left = all.clone();
        for e in self.entries(lvl) {
            let v = e.value.unwrap_or(0.0);
            all[e.index as usize] = v;
            if !above && !self.is_removed(lvl, e) {
                left[e.index as usize] = v;
            }
        }
        Some((plan.synthesize(&all), plan.synthesize(&left)))
    }
}

/// The explanation of the nesting of a quantity of `kind`.
#[must_use]
pub fn nesting_explanation(kind: Kind) -> &'static str {
    match kind {
        Kind::Brdf => {
            "The BRDF f(ωi, ωo, λ) is transformed one space at a time. Over the incoming \
             direction ωi it is a sum of spherical wavelets ψj(ωi), like a Fourier series whose \
             coefficients are not numbers but whole functions of (ωo, λ). Each of those is \
             again a sum of wavelets ψk(ωo) over the outgoing direction, whose coefficients are \
             spectra; and each spectrum is a sum of 1D wavelets over λ. So \
             f = Σj ψj(ωi) Σk ψk(ωo) Σs c_jks φs(λ): pick a coefficient in each column to \
             go one level in, and remove any of them to see what it carried."
        }
        Kind::Edf => {
            "The emission I(ω, λ) is a sum of spherical wavelets ψk(ω) whose coefficients are \
             spectra, each a sum of 1D wavelets over λ: I = Σk ψk(ω) Σs c_ks φs(λ). Pick a \
             directional coefficient to see its wavelet spectrum, and remove any coefficient \
             to see what it carried."
        }
        _ => {
            "The phase function p(ωi, ωo) is a sum of spherical wavelets ψj(ωi) over the \
             incoming direction whose coefficients are functions of ωo, each a sum of wavelets \
             ψk(ωo): p = Σj ψj(ωi) Σk c_jk ψk(ωo). Pick an outer coefficient to see its inner \
             sphere of coefficients, and remove any of them to see what it carried."
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use waverad::quantity::directional::leaf_samples;
    use waverad::wavelet::sphere::SphereCoeffs;

    /// The lobe at `incoming` of a full reconstruction of the transform `tr` (brute force:
    /// every coefficient synthesised), and its e(L2) against the table's leaves.
    fn reconstruct_lobe(
        b: &Built,
        tr: &SphereCoeffs<SphereCoeffs<Vec<f64>>>,
        incoming: DVec3,
    ) -> (Vec<f64>, f64) {
        let Source::Spectral(t) = &b.source else {
            panic!("spectral")
        };
        let (outer, inner) = (&t.table.meshes[0], &t.table.meshes[1]);
        let scalar = LobeScalar::new(b.kind, true);
        let rows = outer.synthesize(&tr.coeffs);
        let at = outer.locate(incoming).unwrap().index as usize;
        let (mut num, mut den) = (0.0, 0.0);
        let mut lobe = Vec::new();
        // An RGB table's leaves are coordinates: compared as the spectra they stand for.
        let plan = t.plan.as_deref();
        for (i, row) in rows.iter().enumerate() {
            for (o, v) in inner.synthesize(&row.coeffs).iter().enumerate() {
                let v = &*leaf_samples(v, plan);
                let l = &*leaf_samples(&t.table.leaves[i * inner.len() + o], plan);
                let a = outer.leaf_areas()[i] * inner.leaf_areas()[o];
                num += a * v.iter().zip(l).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
                den += a * l.iter().map(|y| y * y).sum::<f64>();
                if i == at {
                    lobe.push(scalar.of(v));
                }
            }
        }
        (lobe, 100.0 * (num / den).sqrt())
    }

    /// Every value of `got` within 1e-5 of `want`'s largest (the index stores f32 values).
    #[track_caller]
    fn assert_lobes_agree(got: &[f64], want: &[f64]) {
        assert_eq!(got.len(), want.len());
        let top = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() <= 1e-5 * top, "{g} vs {w}");
        }
    }

    #[test]
    fn removals_at_every_depth_change_the_lobe_as_a_full_reconstruction_does() {
        use crate::gui::model::load;
        use waverad::quantity::directional::transform2;
        let mut p = Params::default_for(Kind::Brdf);
        p.level = 2;
        p.basis = "haar".into();
        let b = Arc::new(load(crate::gui::model::DEFAULT_INPUTS[0], &p).unwrap());
        let mut n = Nesting::new(b.clone(), &p).unwrap();
        assert_eq!(n.depth(), 3);
        let incoming = DVec3::new(0.3, 0.2, 0.9).normalize();
        // Nothing removed: the lobe is the table's.
        let l = n.lobes(incoming).unwrap();
        assert_eq!(l.original, l.removed);
        assert_eq!(n.e_l2_percent(), 0.0);
        // Two wavelets on the incoming direction's path, and one that is not.
        let root = n.entries(0);
        let on: Vec<IndexEntry> = root
            .iter()
            .copied()
            .filter(|e| e.index >= 4 && n.on_path(e.index, incoming))
            .collect();
        let off = root
            .iter()
            .copied()
            .find(|e| !n.on_path(e.index, incoming))
            .unwrap();
        let (a, c) = (on[0], on[1]);
        // Remove outer A whole, one inner coefficient of C, one spectral coefficient of
        // another inner coefficient of C, and the off-path outer coefficient.
        n.toggle(0, a);
        n.toggle(0, off);
        n.pick(0, c);
        let inner = n.entries(1);
        let (k1, k2) = (inner[0], inner[1]);
        n.toggle(1, k1);
        n.pick(1, k2);
        let spectral = n.entries(2);
        let s = spectral[1];
        n.toggle(2, s);
        assert!(n.is_removed(2, s) && !n.removed_above(2));
        assert_eq!(n.removed_count(), 4);
        // The brute force: the same coefficients zeroed in the full transform.
        let Source::Spectral(t) = &b.source else {
            panic!()
        };
        let plan = t.plan.clone().unwrap();
        let mut tr = transform2(&t.table);
        for v in &mut tr.coeffs[a.index as usize].coeffs {
            v.iter_mut().for_each(|x| *x = 0.0);
        }
        for v in &mut tr.coeffs[off.index as usize].coeffs {
            v.iter_mut().for_each(|x| *x = 0.0);
        }
        let cc = &mut tr.coeffs[c.index as usize].coeffs;
        cc[k1.index as usize].iter_mut().for_each(|x| *x = 0.0);
        let mut sc = plan.analyze(&cc[k2.index as usize]);
        sc[s.index as usize] = 0.0;
        cc[k2.index as usize] = plan.synthesize(&sc);
        let (want, e) = reconstruct_lobe(&b, &tr, incoming);
        let got = n.lobes(incoming).unwrap();
        assert_lobes_agree(&got.removed, &want);
        assert!(got.change_percent > 0.0);
        assert!(
            (n.e_l2_percent() - e).abs() <= 1e-5 * e,
            "{} vs {e}",
            n.e_l2_percent()
        );
        // The off-path coefficient costs error but leaves this lobe as it was.
        n.restore_all();
        n.toggle(0, off);
        let l = n.lobes(incoming).unwrap();
        assert_eq!(l.original, l.removed);
        assert!(n.e_l2_percent() > 0.0);
        // Removing an entry that contains another counts its energy once.
        n.restore_all();
        n.pick(0, c);
        n.toggle(0, c);
        let once = n.e_l2_percent();
        n.toggle(1, n.entries(1)[0]);
        assert!(n.removed_above(1));
        assert_eq!(n.e_l2_percent(), once);
        // The inner function of C synthesises its inner sphere of coefficients, and the
        // picked spectrum is the inner coefficient's samples.
        let f = n.inner_function().unwrap();
        assert_eq!(f.len(), t.table.meshes[1].len());
        let k = n.picked[1];
        let (spec, left) = n.picked_spectrum().unwrap();
        assert!(
            left.iter().all(|v| *v == 0.0),
            "C is removed: nothing of its spectra is left"
        );
        let want = &transform2(&t.table).coeffs[c.index as usize].coeffs[k.index as usize];
        for (g, w) in spec.iter().zip(want) {
            assert!((g - w).abs() <= 1e-5 * w.abs().max(1e-3), "{g} vs {w}");
        }
        assert!(n.describe(0, c.index).contains("wavelet"));
        assert!(n.describe(2, 0).contains("approximation"));
    }

    #[test]
    fn an_rgb_brdf_nests_its_three_coordinates() {
        use crate::gui::model::load;
        use waverad::quantity::directional::transform2;
        let Some(path) = crate::gui::test_gpu::shared_data("brdf/rgl/satin_rosaline_rgb.bsdf")
        else {
            return;
        };
        let mut p = Params::default_for(Kind::Brdf);
        p.level = 2;
        let b = Arc::new(load(&path.to_string_lossy(), &p).unwrap());
        let mut n = Nesting::new(b.clone(), &p).unwrap();
        assert_eq!(n.depth(), 3);
        let incoming = DVec3::new(0.3, 0.2, 0.9).normalize();
        n.pick_on_path(incoming);
        let a = n.picked[0];
        assert!(n.entries(2).len() <= 3, "three coordinates");
        assert!(n.describe(2, 0).contains("coordinate 0"));
        n.toggle(0, a);
        let Source::Spectral(t) = &b.source else {
            panic!()
        };
        let mut tr = transform2(&t.table);
        for v in &mut tr.coeffs[a.index as usize].coeffs {
            v.iter_mut().for_each(|x| *x = 0.0);
        }
        let (want, e) = reconstruct_lobe(&b, &tr, incoming);
        let got = n.lobes(incoming).unwrap();
        assert_lobes_agree(&got.removed, &want);
        assert!(
            (n.e_l2_percent() - e).abs() <= 1e-4 * e,
            "{} vs {e}",
            n.e_l2_percent()
        );
    }

    #[test]
    fn a_phase_function_nests_two_spheres_of_scalars() {
        use crate::gui::model::load;
        use waverad::quantity::directional::transform2;
        let mut p = Params::default_for(Kind::Phase);
        p.level = 2;
        let b = Arc::new(load("phase:hg:g=0.6", &p).unwrap());
        let mut n = Nesting::new(b.clone(), &p).unwrap();
        assert_eq!(n.depth(), 2);
        assert!(n.has_outer() && !n.is_spectral(1));
        let incoming = DVec3::new(0.2, -0.4, 0.8).normalize();
        n.pick_on_path(incoming);
        let a = n.picked[0];
        assert!(n.on_path(a.index, incoming));
        let inner = n.entries(1);
        assert!(inner.iter().all(|e| e.value.is_some()), "scalars");
        let k = inner[2];
        n.toggle(1, k);
        assert!(n.picked_spectrum().is_none());
        // Brute force: that scalar zeroed in the full transform, everything synthesised.
        let Source::Mono(t) = &b.source else { panic!() };
        let mut tr = transform2(&t.table);
        tr.coeffs[a.index as usize].coeffs[k.index as usize] = 0.0;
        let (outer, inner_mesh) = (&t.table.meshes[0], &t.table.meshes[1]);
        let rows = outer.synthesize(&tr.coeffs);
        let at = outer.locate(incoming).unwrap().index as usize;
        let want = inner_mesh.synthesize(&rows[at].coeffs);
        let got = n.lobes(incoming).unwrap();
        assert_lobes_agree(&got.removed, &want);
        // Monochrome Haar is orthonormal: the error is the scalar's own magnitude.
        let (mut num, mut den) = (0.0, 0.0);
        for (i, row) in rows.iter().enumerate() {
            for (o, v) in inner_mesh.synthesize(&row.coeffs).iter().enumerate() {
                let l = t.table.leaves[i * inner_mesh.len() + o];
                let w = outer.leaf_areas()[i] * inner_mesh.leaf_areas()[o];
                num += w * (v - l).powi(2);
                den += w * l * l;
            }
        }
        let e = 100.0 * (num / den).sqrt();
        assert!(
            (n.e_l2_percent() - e).abs() <= 1e-4 * e,
            "{} vs {e}",
            n.e_l2_percent()
        );
    }

    #[test]
    fn an_edf_nests_directions_and_wavelengths() {
        use crate::gui::model::load;
        use waverad::quantity::directional::transform1;
        let mut p = Params::default_for(Kind::Edf);
        p.level = 3;
        p.basis = "haar".into();
        let root = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../assets/luminaires/waverad_downlight.ies"
        );
        let b = Arc::new(load(root, &p).unwrap());
        let mut n = Nesting::new(b.clone(), &p).unwrap();
        assert_eq!(n.depth(), 2);
        let d = n.entries(0)[3];
        n.toggle(0, d);
        n.pick(0, n.entries(0)[0]);
        let s = n.entries(1)[0];
        n.toggle(1, s);
        let Source::Spectral(t) = &b.source else {
            panic!()
        };
        let plan = t.plan.clone().unwrap();
        let mut tr = transform1(&t.table);
        tr.coeffs[d.index as usize]
            .iter_mut()
            .for_each(|x| *x = 0.0);
        let k = n.picked[0].index as usize;
        let mut sc = plan.analyze(&tr.coeffs[k]);
        sc[s.index as usize] = 0.0;
        tr.coeffs[k] = plan.synthesize(&sc);
        let mesh = &t.table.meshes[0];
        let scalar = LobeScalar::new(Kind::Edf, true);
        let want: Vec<f64> = mesh
            .synthesize(&tr.coeffs)
            .iter()
            .map(|v| scalar.of(v))
            .collect();
        let got = n.lobes(DVec3::Z).unwrap();
        assert_lobes_agree(&got.removed, &want);
        assert!(n.inner_function().is_none());
    }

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
