//! The payload of a version-2 asset ([`super::asset`]): the kept-coefficient tree as two
//! streams, structure and values, before the entropy coder (zstd) sees them. The layout is
//! documented in `docs/FORMAT.md`.
//!
//! **Structure**, depth first from the outermost directional space: a directional node is
//! `count` then, per kept coefficient in increasing index order, the gap to the previous index
//! (`index − previous − 1`, the first gap counting from −1) followed by its inner node; a
//! spectral leaf is `count` then its index gaps; a monochrome leaf adds nothing. Every number
//! is an unsigned LEB128 varint, so small gaps take one byte.
//!
//! **Values**, one per kept innermost scalar in structure order: with a quantisation step Δ,
//! the zigzag-varint integer `round(v / Δ)`; without one, the f32 bits (little-endian).
//!
//! The raw payload is `varint(structure length) · structure · values`.

use rayon::prelude::*;

use crate::wavelet::nested::FlatTree;

/// Appends `v` as an unsigned LEB128 varint.
#[inline]
pub fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// Reads an unsigned LEB128 varint of at most 10 bytes.
///
/// # Errors
/// Truncated or over-long varints.
#[inline(always)]
pub fn get_varint(bytes: &[u8], pos: &mut usize) -> Result<u64, String> {
    // One byte: most gaps, counts and small quantised values (inlined at every call).
    if let Some(&b) = bytes.get(*pos)
        && b < 0x80
    {
        *pos += 1;
        return Ok(u64::from(b));
    }
    get_varint_long(bytes, pos)
}

/// [`get_varint`] past its one-byte case.
#[inline(never)]
fn get_varint_long(bytes: &[u8], pos: &mut usize) -> Result<u64, String> {
    let mut v = 0u64;
    for shift in (0..70).step_by(7) {
        let Some(&b) = bytes.get(*pos) else {
            return Err(format!("varint runs past the end at byte {pos}"));
        };
        *pos += 1;
        if shift == 63 && b > 1 {
            return Err(format!("varint overflows 64 bits at byte {}", *pos - 1));
        }
        v |= u64::from(b & 0x7f) << shift;
        if b & 0x80 == 0 {
            return Ok(v);
        }
    }
    Err(format!("varint longer than 10 bytes at byte {pos}"))
}

fn zigzag(v: i64) -> u64 {
    ((v << 1) ^ (v >> 63)) as u64
}

fn unzigzag(v: u64) -> i64 {
    ((v >> 1) as i64) ^ -((v & 1) as i64)
}

/// Encodes a flat tree (`spectral`: innermost leaves are sparse spectra) with quantisation step
/// `step` (None: raw f32 values) into the raw v2 payload.
#[must_use]
pub fn encode(t: &FlatTree, spectral: bool, step: Option<f64>) -> Vec<u8> {
    let mut structure = Vec::new();
    let mut values = Vec::new();
    encode_node(
        t,
        spectral,
        0,
        0,
        step,
        &mut structure,
        &mut values,
        &mut Vec::new(),
    );
    let mut out = Vec::with_capacity(structure.len() + values.len() + 10);
    put_varint(&mut out, structure.len() as u64);
    out.extend_from_slice(&structure);
    out.extend_from_slice(&values);
    out
}

fn put_value(values: &mut Vec<u8>, v: f32, step: Option<f64>) {
    match step {
        Some(d) => put_varint(values, zigzag((f64::from(v) / d).round() as i64)),
        None => values.extend_from_slice(&v.to_le_bytes()),
    }
}

fn encode_node(
    t: &FlatTree,
    spectral: bool,
    depth: usize,
    set: u32,
    step: Option<f64>,
    structure: &mut Vec<u8>,
    values: &mut Vec<u8>,
    pairs: &mut Vec<(u16, f32)>,
) {
    let space = t.space(depth);
    put_varint(structure, space.kept_in(set) as u64);
    let mut prev: i64 = -1;
    for (i, n) in space.iter(set) {
        put_varint(structure, (i64::from(i) - prev - 1) as u64);
        prev = i64::from(i);
        if depth + 1 < t.depth() {
            encode_node(t, spectral, depth + 1, n, step, structure, values, pairs);
        } else if spectral {
            // Indices are delta-coded: in increasing order.
            t.leaf_sorted(n, pairs);
            put_varint(structure, pairs.len() as u64);
            let mut p: i64 = -1;
            for &(k, _) in pairs.iter() {
                put_varint(structure, (i64::from(k) - p - 1) as u64);
                p = i64::from(k);
            }
            for &(_, v) in pairs.iter() {
                put_value(values, v, step);
            }
        } else {
            put_value(values, t.leaf(n).1[0], step);
        }
    }
}

/// Reading state over the structure stream.
struct Reader<'a> {
    s: &'a [u8],
    sp: usize,
}

impl Reader<'_> {
    fn count(&mut self, max: usize, what: &str) -> Result<usize, String> {
        let n = get_varint(self.s, &mut self.sp)?;
        if n > max as u64 {
            return Err(format!("{what} declares {n} coefficients (at most {max})"));
        }
        Ok(n as usize)
    }

    fn indices(&mut self, n: usize, len: usize, what: &'static str) -> Result<IndexIter, String> {
        Ok(IndexIter {
            left: n,
            prev: -1,
            len,
            what,
        })
    }

    #[inline]
    fn next_index(&mut self, it: &mut IndexIter) -> Result<u32, String> {
        let gap = get_varint(self.s, &mut self.sp)?;
        let i = it.prev.saturating_add(1).saturating_add(gap as i64);
        if gap > u32::MAX as u64 || i >= it.len as i64 {
            return Err(format!(
                "{} coefficient index {i} out of range (count {})",
                it.what, it.len
            ));
        }
        it.prev = i;
        it.left -= 1;
        Ok(i as u32)
    }
}

struct IndexIter {
    left: usize,
    prev: i64,
    len: usize,
    what: &'static str,
}

/// Decodes a raw v2 payload into a flat tree over directional spaces of `lens` coefficients
/// (outer first), with `spectral_len` spectral coefficients (None: monochrome) and the
/// quantisation step `step`. Every count, gap and value is checked; the tree grows only with
/// what the (bounded) payload holds.
///
/// # Errors
/// A message naming what is wrong.
pub fn decode(
    raw: &[u8],
    lens: &[usize],
    spectral_len: Option<usize>,
    step: Option<f64>,
) -> Result<FlatTree, String> {
    // Every integer times the step must stay finite (so decoded values need no check).
    if step.is_some_and(|d| !(d.is_finite() && d > 0.0 && (d * 2f64.powi(63)).is_finite())) {
        return Err("quantisation step must be a positive number below 1e289".into());
    }
    let mut pos = 0;
    let s_len = get_varint(raw, &mut pos)?;
    if s_len > (raw.len() - pos) as u64 {
        return Err(format!(
            "structure length {s_len} runs past the payload ({} bytes)",
            raw.len()
        ));
    }
    let s_end = pos + s_len as usize;
    let mut r = Reader {
        s: &raw[pos..s_end],
        sp: 0,
    };
    let v = &raw[s_end..];
    // Every value takes at least one byte of the value stream (four as f32): room for that
    // many, bounded by the (already bounded) payload.
    let max_values = if step.is_some() { v.len() } else { v.len() / 4 };
    // The structure (indices only) and the value stream (every value, in structure order)
    // are independent: both are read at once, the value stream in chunks on every core.
    let (tree, values) = rayon::join(
        || -> Result<FlatTree, String> {
            let mut t = FlatTree::with_spaces(lens);
            t.reserve_leaves(max_values.min(r.s.len()));
            t.leaf_indices().reserve(max_values);
            decode_node(&mut r, &mut t, lens, 0, spectral_len, max_values)?;
            if r.sp != r.s.len() {
                return Err(format!("structure has {} unread bytes", r.s.len() - r.sp));
            }
            Ok(t)
        },
        || decode_values(v, step),
    );
    let (mut t, values) = (tree?, values?);
    let n = t.stored_indices();
    if values.len() != n {
        return Err(format!(
            "value stream holds {} values, the structure declares {n}",
            values.len()
        ));
    }
    *t.values_mut() = values;
    Ok(t)
}

/// Value-stream bytes per parallel task of [`decode_values`].
const VALUE_CHUNK: usize = 1 << 18;

/// Reads every value of the value stream `v` (quantised with `step`, or f32).
///
/// The stream is cut into chunks at value boundaries (a varint ends at a byte below 0x80, so
/// a chunk ends just after one), each chunk's values are counted, the output is allocated
/// once at the exact total, and the chunks are decoded into their own parts of it on all
/// cores. A varint cut by the stream's end is an error of the last chunk.
fn decode_values(v: &[u8], step: Option<f64>) -> Result<Vec<f32>, String> {
    decode_values_in_chunks(v, step, VALUE_CHUNK)
}

/// [`decode_values`] with chunks of at least `chunk` bytes.
fn decode_values_in_chunks(v: &[u8], step: Option<f64>, chunk: usize) -> Result<Vec<f32>, String> {
    let width = if step.is_some() { 1 } else { 4 };
    if step.is_none() && !v.len().is_multiple_of(4) {
        return Err(format!(
            "value stream of {} bytes is not a whole number of f32 values",
            v.len()
        ));
    }
    // Chunk ends: at least `chunk` bytes apart, each just after a value's last byte.
    let mut ends = Vec::with_capacity(v.len() / chunk.max(1) + 1);
    let mut at = 0;
    while at < v.len() {
        let mut end = (at + chunk).min(v.len());
        end -= end % width;
        if step.is_some() {
            while end < v.len() && v[end - 1] >= 0x80 {
                end += 1;
            }
        }
        ends.push(end.max(at + width).min(v.len()));
        at = *ends.last().expect("pushed");
    }
    let starts: Vec<usize> = std::iter::once(0).chain(ends.iter().copied()).collect();
    let counts: Vec<usize> = starts
        .iter()
        .zip(&ends)
        .map(|(&a, &b)| match step {
            // Every value ends at one byte below 0x80 (a cut final varint is caught below).
            Some(_) => {
                v[a..b].iter().filter(|&&x| x < 0x80).count() + usize::from(v[b - 1] >= 0x80)
            }
            None => (b - a) / 4,
        })
        .collect();
    // At most one value per byte: bounded by the (bounded) payload.
    let mut out = vec![0.0; counts.iter().sum()];
    let mut parts = Vec::with_capacity(counts.len());
    let mut rest = out.as_mut_slice();
    for (i, &n) in counts.iter().enumerate() {
        let (part, tail) = rest.split_at_mut(n);
        parts.push((starts[i], ends[i], part));
        rest = tail;
    }
    parts
        .into_par_iter()
        .try_for_each(|(a, b, part)| -> Result<(), String> {
            match step {
                // Finite: |integer| < 2⁶³ and the step is checked small enough (`decode`).
                Some(d) => {
                    let mut pos = a;
                    for o in part.iter_mut() {
                        // The tree stores f32: a quantised value beyond its range is an error.
                        *o = (unzigzag(get_varint(v, &mut pos)?) as f64 * d) as f32;
                        if !o.is_finite() {
                            return Err(format!(
                                "quantised value at byte {} of the value stream is beyond \
                                 the f32 range",
                                pos
                            ));
                        }
                    }
                    debug_assert!(pos == b);
                }
                None => {
                    for (i, (o, x)) in part.iter_mut().zip(v[a..b].chunks_exact(4)).enumerate() {
                        *o = f32::from_le_bytes([x[0], x[1], x[2], x[3]]);
                        if !o.is_finite() {
                            return Err(format!(
                                "non-finite value {} in the value stream",
                                a / 4 + i
                            ));
                        }
                    }
                }
            }
            Ok(())
        })?;
    Ok(out)
}

/// Decodes the structure of a directional node (indices only; the values follow in
/// [`decode_values`]), with at most `max_scalars` innermost scalars in all (the value stream
/// bounds them).
fn decode_node(
    r: &mut Reader<'_>,
    t: &mut FlatTree,
    lens: &[usize],
    depth: usize,
    spectral_len: Option<usize>,
    max_scalars: usize,
) -> Result<(), String> {
    let len = lens[depth];
    let n = r.count(len, "directional node")?;
    let set = t.open_set(depth);
    let mut it = r.indices(n, len, "directional")?;
    while it.left > 0 {
        let i = r.next_index(&mut it)?;
        t.mark(depth, set, i);
        if depth + 1 < lens.len() {
            decode_node(r, t, lens, depth + 1, spectral_len, max_scalars)?;
        } else {
            match spectral_len {
                Some(slen) => {
                    let k = r.count(slen, "spectrum")?;
                    let mut si = r.indices(k, slen, "spectral")?;
                    // Straight into the tree's index array; the values come later.
                    let index = t.leaf_indices();
                    while si.left > 0 {
                        index.push(r.next_index(&mut si)? as u16);
                    }
                    t.end_leaf_indices();
                }
                None => {
                    t.leaf_indices().push(0);
                    t.end_leaf_indices();
                }
            }
            if t.stored_indices() > max_scalars {
                return Err(format!(
                    "structure declares more than the {max_scalars} values the value stream can hold"
                ));
            }
        }
    }
    t.close_set(depth, set);
    Ok(())
}

/// The quantisation step that keeps the added squared error at 1 % of the compression's own
/// (so the error grows by at most 0.5 %): uniform rounding of `kept` orthonormal-basis
/// coefficients with step Δ adds about `kept · Δ²/12` squared error, which is set to
/// `(0.1 · e · ‖f‖)²`, e the relative e(L2) and ‖f‖² ≈ the kept energy / (1 − e²). None (store
/// f32) when nothing is lost (e = 0), nothing is kept, or the step would be finer than f32
/// resolves the largest value.
#[must_use]
pub fn quantisation_step(t: &FlatTree, e_l2_percent: f64) -> Option<f64> {
    let kept = t.kept_scalars();
    let e = e_l2_percent / 100.0;
    if kept == 0 || !(e > 0.0 && e < 1.0) {
        return None;
    }
    let (mut energy, mut top) = (0.0f64, 0.0f64);
    for n in 0..t.leaves() as u32 {
        for &v in t.leaf(n).1 {
            let v = f64::from(v);
            energy += v * v;
            top = top.max(v.abs());
        }
    }
    let norm = (energy / (1.0 - e * e)).sqrt();
    let step = 0.1 * e * norm * (12.0 / kept as f64).sqrt();
    // A step finer than f32 resolves the largest value would cost more than f32 itself.
    (step.is_finite() && step > top * f64::from(f32::EPSILON)).then_some(step)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::{RngExt, SeedableRng};

    proptest! {
        #[test]
        fn varints_round_trip(v in any::<u64>()) {
            let mut b = Vec::new();
            put_varint(&mut b, v);
            let mut p = 0;
            prop_assert_eq!(get_varint(&b, &mut p).unwrap(), v);
            prop_assert_eq!(p, b.len());
        }

        #[test]
        fn zigzag_round_trips(v in any::<i64>()) {
            prop_assert_eq!(unzigzag(zigzag(v)), v);
        }
    }

    fn tree() -> FlatTree {
        let mut t = FlatTree::with_spaces(&[10, 20]);
        let s = t.open_set(0);
        for i in [0u32, 3, 9] {
            t.mark(0, s, i);
            let inner = t.open_set(1);
            for j in [i, i + 5, 19] {
                t.mark(1, inner, j);
                t.push_leaf([(0, 0.5 + f64::from(j)), (7, -1.25), (15, 1e-3)]);
            }
            t.close_set(1, inner);
        }
        t.close_set(0, s);
        t
    }

    #[test]
    fn raw_and_quantised_round_trips() {
        let t = tree();
        let raw = encode(&t, true, None);
        let back = decode(&raw, &[10, 20], Some(16), None).unwrap();
        assert_eq!(back, {
            // f32 rounding of the values.
            let mut r = FlatTree::with_spaces(&[10, 20]);
            let s = r.open_set(0);
            for i in [0u32, 3, 9] {
                r.mark(0, s, i);
                let inner = r.open_set(1);
                for j in [i, i + 5, 19] {
                    r.mark(1, inner, j);
                    r.push_leaf(
                        [(0, 0.5 + f64::from(j)), (7, -1.25), (15, 1e-3)]
                            .map(|(k, v)| (k, f64::from(v as f32))),
                    );
                }
                r.close_set(1, inner);
            }
            r.close_set(0, s);
            r
        });
        let q = encode(&t, true, Some(1e-4));
        let back = decode(&q, &[10, 20], Some(16), Some(1e-4)).unwrap();
        for n in 0..t.leaves() as u32 {
            let (ia, va) = t.leaf(n);
            let (ib, vb) = back.leaf(n);
            assert_eq!(ia, ib);
            for (a, b) in va.iter().zip(vb) {
                assert!((a - b).abs() <= 0.5e-4 + 1e-15);
            }
        }
        assert!(q.len() < raw.len());
    }

    #[test]
    fn damage_is_an_error() {
        let t = tree();
        let raw = encode(&t, true, Some(1e-3));
        // Every truncation and every single-byte change is an error or a valid tree, never a
        // panic.
        for cut in 0..raw.len() {
            assert!(decode(&raw[..cut], &[10, 20], Some(16), Some(1e-3)).is_err());
        }
        for i in 0..raw.len() {
            for b in [0u8, 0x7f, 0x80, 0xff] {
                let mut d = raw.clone();
                d[i] = b;
                let _ = decode(&d, &[10, 20], Some(16), Some(1e-3));
            }
        }
        assert!(decode(&raw, &[10, 20], Some(16), Some(f64::NAN)).is_err());
        assert!(decode(&raw, &[2, 20], Some(16), Some(1e-3)).is_err());
    }

    /// The value stream read one value after another: the reference for the chunked reader.
    fn values_one_by_one(v: &[u8], step: Option<f64>) -> Result<Vec<f32>, String> {
        let mut out = Vec::new();
        let mut pos = 0;
        while pos < v.len() {
            let x = match step {
                Some(d) => (unzigzag(get_varint(v, &mut pos)?) as f64 * d) as f32,
                None => {
                    let b = v.get(pos..pos + 4).ok_or("cut f32")?;
                    pos += 4;
                    f32::from_le_bytes([b[0], b[1], b[2], b[3]])
                }
            };
            if !x.is_finite() {
                return Err("non-finite".into());
            }
            out.push(x);
        }
        Ok(out)
    }

    #[test]
    fn chunked_values_equal_the_values_read_one_by_one() {
        // Values of 1 to 4 varint bytes, so chunk ends fall inside varints and are moved;
        // chunks of 1 byte up to one chunk for the whole stream; then every truncation and
        // byte change is an error exactly when the one-by-one reading is.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(23);
        let values: Vec<f32> = (0..400)
            .map(|i| (rng.random_range(-1.0..1.0) * 10f64.powi(i % 4 * 2 - 3)) as f32)
            .collect();
        for step in [Some(1e-3), None] {
            let mut v = Vec::new();
            for &x in &values {
                put_value(&mut v, x, step);
            }
            let want = values_one_by_one(&v, step).unwrap();
            assert_eq!(want.len(), values.len());
            for chunk in [1, 2, 3, 5, 7, 64, usize::MAX / 2] {
                let got = decode_values_in_chunks(&v, step, chunk).unwrap();
                assert_eq!(got, want, "chunk {chunk}");
            }
            let mut damaged = vec![v[..v.len() - 1].to_vec(), v[..v.len() / 2 + 1].to_vec()];
            for i in (0..v.len()).step_by(13) {
                for b in [0x80u8, 0xff, 0x00] {
                    let mut d = v.clone();
                    d[i] = b;
                    damaged.push(d);
                }
            }
            for d in &damaged {
                let want = values_one_by_one(d, step);
                for chunk in [1, 3, 7] {
                    let got = decode_values_in_chunks(d, step, chunk);
                    match (&got, &want) {
                        (Ok(a), Ok(b)) => assert_eq!(a, b),
                        (Err(_), Err(_)) => {}
                        _ => panic!("chunk {chunk}: {got:?} against {want:?}"),
                    }
                }
            }
        }
    }
}
