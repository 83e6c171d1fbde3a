//! Wavelet packets: the full tree of one-step transforms, and the Coifman–Wickerhauser
//! best-basis search over it (Coifman & Wickerhauser 1992, "Entropy-based algorithms for
//! best basis selection", IEEE Trans. Inf. Theory 38(2)).
//!
//! A wavedec splits only the low-pass half again; a packet may split either half at every
//! depth, so a signal whose detail is concentrated in one band (a fluorescent lamp's lines,
//! the steep shoulders of a reflectance) gets a basis that follows it. The search needs a cost
//! that adds over the leaves: each node's cost is compared with the best total of its two
//! children, bottom up, which finds the cheapest of all trees of the depth in one pass. The
//! N-term error does not add over leaves, so the tree is chosen with an additive cost and
//! the final basis (among packets and wavedecs) by the N-term error itself
//! ([`super::compress::best_basis`]). The chosen tree is a [`Plan::packet`] code.

use super::basis::Basis;
use super::dwt::{Mode, dwt_step, step_scratch_len};

/// The additive cost a packet tree is searched with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PacketCost {
    /// Shannon entropy of the energies normalised by the signal's, `−Σ p log p`,
    /// `p = c² / ‖x‖²` (low when the energy sits in few coefficients).
    Entropy,
    /// ℓ¹ norm relative to the signal's ℓ² norm, `Σ|c| / ‖x‖` (a convex proxy for sparsity).
    L1,
}

impl PacketCost {
    /// Both costs, for searches.
    pub const ALL: [PacketCost; 2] = [PacketCost::Entropy, PacketCost::L1];

    /// The cost of one node's coefficients, with `energy = ‖x‖²` of the analysed signal.
    #[must_use]
    pub fn of(self, c: &[f64], energy: f64) -> f64 {
        if energy <= 0.0 {
            return 0.0;
        }
        match self {
            PacketCost::Entropy => c
                .iter()
                .map(|v| v * v / energy)
                .filter(|p| *p > 0.0)
                .map(|p| -p * p.ln())
                .sum(),
            PacketCost::L1 => c.iter().map(|v| v.abs()).sum::<f64>() / energy.sqrt(),
        }
    }
}

/// Every node of the packet tree of `x` down to `depth`: `nodes[d][j]` is node j of depth d
/// (2^d of them; node j's children are 2j, low-pass, and 2j + 1, high-pass), each as long as
/// the bands of that depth.
#[must_use]
pub fn packet_table(b: &Basis, mode: Mode, x: &[f64], depth: usize) -> Vec<Vec<Vec<f64>>> {
    let f = b.filter_len();
    let mut scratch = vec![0.0; step_scratch_len(x.len().max(f) + 2, f)];
    let mut nodes = vec![vec![x.to_vec()]];
    for d in 0..depth {
        let len = nodes[d][0].len();
        let k = mode.band_len(len, f);
        let mut next = Vec::with_capacity(2 * nodes[d].len());
        for node in &nodes[d] {
            let (mut a, mut h) = (vec![0.0; k], vec![0.0; k]);
            dwt_step(b, mode, node, &mut a, &mut h, &mut scratch);
            next.push(a);
            next.push(h);
        }
        nodes.push(next);
    }
    nodes
}

/// The cheapest packet tree of `x` under `cost` among all trees of at most `depth` levels
/// (Coifman–Wickerhauser): its [`Plan::packet`](super::dwt::Plan::packet) code, the depth
/// of its deepest leaf, and its cost. A node is split only when its children's best total is
/// strictly cheaper.
#[must_use]
pub fn best_packet_tree(
    b: &Basis,
    mode: Mode,
    x: &[f64],
    depth: usize,
    cost: PacketCost,
) -> (String, usize, f64) {
    best_tree_of(&packet_table(b, mode, x, depth), cost)
}

/// [`best_packet_tree`] on a [`packet_table`] already computed (one table serves both costs).
#[must_use]
pub fn best_tree_of(nodes: &[Vec<Vec<f64>>], cost: PacketCost) -> (String, usize, f64) {
    let depth = nodes.len() - 1;
    let energy: f64 = nodes[0][0].iter().map(|v| v * v).sum();
    // Bottom up: the best cost below each node, and whether the node is split.
    let mut split: Vec<Vec<bool>> = nodes.iter().map(|d| vec![false; d.len()]).collect();
    let mut best: Vec<f64> = nodes[depth].iter().map(|c| cost.of(c, energy)).collect();
    for d in (0..depth).rev() {
        best = nodes[d]
            .iter()
            .enumerate()
            .map(|(j, c)| {
                let own = cost.of(c, energy);
                let children = best[2 * j] + best[2 * j + 1];
                if children < own {
                    split[d][j] = true;
                    children
                } else {
                    own
                }
            })
            .collect();
    }
    // The code, pre-order, and the deepest leaf.
    let mut code = String::new();
    let mut deepest = 0;
    let mut stack = vec![(0usize, 0usize)];
    while let Some((d, j)) = stack.pop() {
        if split[d][j] {
            code.push('1');
            stack.push((d + 1, 2 * j + 1));
            stack.push((d + 1, 2 * j));
        } else {
            code.push('0');
            deepest = deepest.max(d);
        }
    }
    (code, deepest, best[0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::basis::basis;
    use crate::wavelet::dwt::Plan;

    /// Every complete tree of at most `depth` levels, as pre-order codes.
    fn all_trees(depth: usize) -> Vec<String> {
        let mut v = vec!["0".to_string()];
        if depth > 0 {
            let sub = all_trees(depth - 1);
            for a in &sub {
                for d in &sub {
                    v.push(format!("1{a}{d}"));
                }
            }
        }
        v
    }

    /// The cost of tree `code` summed over its leaves, walking the table directly.
    fn tree_cost(nodes: &[Vec<Vec<f64>>], code: &str, cost: PacketCost, energy: f64) -> f64 {
        fn walk(
            nodes: &[Vec<Vec<f64>>],
            code: &[u8],
            at: &mut usize,
            d: usize,
            j: usize,
            cost: PacketCost,
            energy: f64,
        ) -> f64 {
            let split = code[*at] == b'1';
            *at += 1;
            if split {
                walk(nodes, code, at, d + 1, 2 * j, cost, energy)
                    + walk(nodes, code, at, d + 1, 2 * j + 1, cost, energy)
            } else {
                cost.of(&nodes[d][j], energy)
            }
        }
        walk(nodes, code.as_bytes(), &mut 0, 0, 0, cost, energy)
    }

    #[test]
    fn the_search_finds_the_cheapest_of_every_tree() {
        // 677 trees of depth ≤ 4, exhaustively: CW's answer costs their minimum.
        let x: Vec<f64> = (0..40)
            .map(|i| {
                let t = i as f64;
                (0.9 * t).sin() * (-(t - 25.0).powi(2) / 40.0).exp() + 0.02 * t
            })
            .collect();
        let trees = all_trees(4);
        assert_eq!(trees.len(), 677);
        let energy: f64 = x.iter().map(|v| v * v).sum();
        for (name, mode) in [("db2", Mode::Periodization), ("sym4", Mode::Symmetric)] {
            let b = basis(name).unwrap();
            let nodes = packet_table(&b, mode, &x, 4);
            for cost in PacketCost::ALL {
                let (code, deepest, c) = best_packet_tree(&b, mode, &x, 4, cost);
                let min = trees
                    .iter()
                    .map(|t| tree_cost(&nodes, t, cost, energy))
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    (c - min).abs() <= 1e-12 * min.abs().max(1.0),
                    "{name} {cost:?}"
                );
                assert!((tree_cost(&nodes, &code, cost, energy) - c).abs() < 1e-12);
                // The code is a valid plan that reconstructs x and whose leaves are the
                // table's nodes.
                let plan = Plan::packet(b.clone(), mode, 40, deepest, &code).unwrap();
                let coeffs = plan.analyze(&x);
                let back = plan.synthesize(&coeffs);
                assert!(x.iter().zip(&back).all(|(a, z)| (a - z).abs() < 1e-10));
                assert!(
                    (tree_cost(&nodes, &code, cost, energy) - cost.of(&coeffs, energy)).abs()
                        < 1e-12
                );
            }
        }
    }

    #[test]
    fn a_wavedec_shaped_packet_is_the_wavedec() {
        let b = basis("bior2.2").unwrap();
        let x: Vec<f64> = (0..37).map(|i| (i as f64 * 0.21).cos() + 0.1).collect();
        let dec = Plan::new(b.clone(), Mode::Symmetric, 37, 3).unwrap();
        let wp = Plan::packet(b, Mode::Symmetric, 37, 3, "1110000").unwrap();
        assert_eq!(dec.layout().band_lens, wp.layout().band_lens);
        assert_eq!(wp.layout().band_levels, vec![0, 3, 2, 1]);
        let (c, w) = (dec.analyze(&x), wp.analyze(&x));
        assert!(c.iter().zip(&w).all(|(a, z)| (a - z).abs() < 1e-14));
        assert!(wp.basis_name().starts_with("wp:bior2.2:"));
    }

    #[test]
    fn malformed_packet_codes_are_refused() {
        let b = basis("haar").unwrap();
        for code in ["", "1", "10", "1002", "1000", "11000"] {
            assert!(
                Plan::packet(b.clone(), Mode::Periodization, 16, 1, code).is_err(),
                "{code}"
            );
        }
        // Depth must match the level given.
        assert!(Plan::packet(b.clone(), Mode::Periodization, 16, 2, "100").is_err());
        assert!(Plan::packet(b, Mode::Periodization, 16, 1, "100").is_ok());
    }
}
