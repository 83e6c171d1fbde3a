//! Wavelet filter banks: every discrete wavelet of PyWavelets, CDF 9/7, and the biorthogonal
//! filter banks of Villasenor, Belzer and Liao (1995).
//!
//! A [`Basis`] holds the four filters of a two-channel filter bank in PyWavelets' conventions:
//! all four have the same even length, analysis is a convolution with `dec_lo`/`dec_hi` followed
//! by down-sampling, and synthesis an up-sampling followed by a convolution with
//! `rec_lo`/`rec_hi`. Only the two low-pass filters are tabulated; the high-pass filters follow
//! from the alternating-flip rules
//! `dec_hi[k] = (-1)^(k+1) rec_lo[k]` and `rec_hi[k] = (-1)^k dec_lo[k]`,
//! which is how PyWavelets builds them (checked against its exported filters in the tests).

use std::collections::HashMap;
use std::sync::{Arc, OnceLock};

/// The family a basis belongs to, as PyWavelets names it plus waverad's additions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Family {
    /// Haar (identical to db1).
    Haar,
    /// Daubechies' extremal-phase orthogonal wavelets.
    Daubechies,
    /// Symlets: Daubechies' least-asymmetric orthogonal wavelets.
    Symlets,
    /// Coiflets.
    Coiflets,
    /// Cohen–Daubechies–Feauveau biorthogonal spline wavelets (PyWavelets `bior`).
    Biorthogonal,
    /// Reverse biorthogonal (PyWavelets `rbio`: `bior` with analysis and synthesis swapped).
    ReverseBiorthogonal,
    /// Discrete Meyer (FIR approximation).
    DiscreteMeyer,
    /// The CDF 9/7 filter bank of JPEG 2000's irreversible transform.
    Cdf,
    /// Villasenor, Belzer and Liao (1995) biorthogonal filter banks for image coding.
    Villasenor,
}

impl Family {
    /// A short human-readable name.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Family::Haar => "Haar",
            Family::Daubechies => "Daubechies",
            Family::Symlets => "Symlets",
            Family::Coiflets => "Coiflets",
            Family::Biorthogonal => "Biorthogonal",
            Family::ReverseBiorthogonal => "Reverse biorthogonal",
            Family::DiscreteMeyer => "Discrete Meyer",
            Family::Cdf => "Cohen-Daubechies-Feauveau",
            Family::Villasenor => "Villasenor",
        }
    }
}

/// A two-channel filter bank.
#[derive(Clone, Debug)]
pub struct Basis {
    /// The name used on the command line and in assets (`db4`, `bior4.4`, `cdf9/7`, `vill2` …).
    pub name: String,
    /// The family.
    pub family: Family,
    /// True when the bank is orthogonal (`rec_lo` is `dec_lo` reversed).
    pub orthogonal: bool,
    /// Analysis low-pass filter.
    pub dec_lo: Vec<f64>,
    /// Analysis high-pass filter.
    pub dec_hi: Vec<f64>,
    /// Synthesis low-pass filter.
    pub rec_lo: Vec<f64>,
    /// Synthesis high-pass filter.
    pub rec_hi: Vec<f64>,
    /// Where the coefficients come from.
    pub source: &'static str,
}

const PYWT_SOURCE: &str = "PyWavelets 1.9 filter tables (tools/export_pywt_filters.py)";
const CDF97_SOURCE: &str =
    "Daubechies & Sweldens 1998 / ISO 15444-1 (JPEG 2000) Table F.4 9/7 irreversible";
const VILLASENOR_SOURCE: &str = "Villasenor, Belzer & Liao 1995, IEEE TIP 4(8), Table I";

impl Basis {
    /// Builds a bank from its two low-pass filters; the high-pass filters follow by the
    /// alternating-flip rules. Both filters must have the same even length.
    ///
    /// # Panics
    /// If the lengths differ or are odd (a bug in a built-in table).
    #[must_use]
    pub fn from_lowpass(
        name: &str,
        family: Family,
        orthogonal: bool,
        dec_lo: Vec<f64>,
        rec_lo: Vec<f64>,
        source: &'static str,
    ) -> Basis {
        assert_eq!(dec_lo.len(), rec_lo.len(), "{name}: filter lengths differ");
        assert!(dec_lo.len().is_multiple_of(2), "{name}: odd filter length");
        let sign = |k: usize| if k.is_multiple_of(2) { 1.0 } else { -1.0 };
        let dec_hi = rec_lo
            .iter()
            .enumerate()
            .map(|(k, &c)| -sign(k) * c)
            .collect();
        let rec_hi = dec_lo
            .iter()
            .enumerate()
            .map(|(k, &c)| sign(k) * c)
            .collect();
        Basis {
            name: name.to_string(),
            family,
            orthogonal,
            dec_lo,
            dec_hi,
            rec_lo,
            rec_hi,
            source,
        }
    }

    /// Builds a symmetric biorthogonal bank from the non-zero taps of its two low-pass filters
    /// (each listed from one end to the other, any normalisation), padding both with zeros to a
    /// common even length in PyWavelets' alignment: whole-sample symmetric (odd-length) analysis
    /// filters are centred on index `F/2` and synthesis ones on `F/2 - 1`; half-sample symmetric
    /// (even-length) ones on `(F - 1)/2`. Both are scaled so that their taps sum to √2.
    #[must_use]
    pub fn from_symmetric_taps(
        name: &str,
        family: Family,
        analysis: &[f64],
        synthesis: &[f64],
        source: &'static str,
    ) -> Basis {
        let odd = analysis.len() % 2 == 1;
        assert_eq!(
            odd,
            synthesis.len() % 2 == 1,
            "{name}: mixed symmetry types"
        );
        let longest = analysis.len().max(synthesis.len());
        let f = if odd { longest + 1 } else { longest };
        let place = |taps: &[f64], centre2: usize| {
            // centre2 = twice the centre index, so half-sample centres stay integral.
            let scale = std::f64::consts::SQRT_2 / taps.iter().sum::<f64>();
            let mut out = vec![0.0; f];
            let start = (centre2 + 1 - taps.len()) / 2;
            for (i, &t) in taps.iter().enumerate() {
                out[start + i] = t * scale;
            }
            out
        };
        let (c_dec, c_rec) = if odd { (f, f - 2) } else { (f - 1, f - 1) };
        Basis::from_lowpass(
            name,
            family,
            false,
            place(analysis, c_dec),
            place(synthesis, c_rec),
            source,
        )
    }

    /// The common length of the four filters.
    #[must_use]
    pub fn filter_len(&self) -> usize {
        self.dec_lo.len()
    }

    /// The largest deviation from perfect reconstruction of the tabulated filters:
    /// max over even shifts 2m of |⟨dec, reversed rec shifted by 2m⟩ − δ_m| for the low and
    /// high channels and the cross terms. About 1e-16 for exact tables; PyWavelets' tables
    /// carry up to 1.4e-11 (sym20), and dmey's FIR approximation 2e-3. A round trip cannot be
    /// more exact than this.
    #[must_use]
    pub fn reconstruction_defect(&self) -> f64 {
        let f = self.filter_len() as isize;
        let corr = |a: &[f64], b: &[f64], shift: isize| -> f64 {
            // Σ_k a[k] · b[F − 1 − (k + shift)]  (b reversed, shifted)
            let mut s = 0.0;
            for (k, &ak) in a.iter().enumerate() {
                let j = f - 1 - (k as isize + shift);
                if j >= 0 && j < f {
                    s += ak * b[j as usize];
                }
            }
            s
        };
        let mut worst: f64 = 0.0;
        for m in -(f / 2)..=(f / 2) {
            let want = if m == 0 { 1.0 } else { 0.0 };
            worst = worst
                .max((corr(&self.dec_lo, &self.rec_lo, 2 * m) - want).abs())
                .max((corr(&self.dec_hi, &self.rec_hi, 2 * m) - want).abs())
                .max(corr(&self.dec_lo, &self.rec_hi, 2 * m).abs())
                .max(corr(&self.dec_hi, &self.rec_lo, 2 * m).abs());
        }
        worst
    }

    /// PyWavelets' `dwt_max_level`: the deepest level at which every approximation is still at
    /// least as long as the filter (0 when even one level is not).
    #[must_use]
    pub fn max_level(&self, n: usize) -> usize {
        let f = self.filter_len();
        if f < 2 || n < f - 1 {
            return 0;
        }
        // floor(log2(n / (f - 1))) computed in integers.
        // (f − 1)·2^(k+1) ≤ n, written as a shift of n so that no n overflows it.
        let mut level = 0;
        while level + 1 < usize::BITS as usize && (n >> (level + 1)) >= f - 1 {
            level += 1;
        }
        level
    }
}

fn parse_pywt_table() -> Vec<Basis> {
    let text = include_str!("pywt_filters.in");
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let mut out = Vec::new();
    let parse = |l: &str| -> Vec<f64> {
        l.split_whitespace()
            .map(|t| t.parse().expect("built-in filter table"))
            .collect()
    };
    while let Some(head) = lines.next() {
        let mut parts = head.split('\t');
        let name = parts.next().expect("name");
        let _family = parts.next();
        let orthogonal = parts.next() == Some("1");
        let dec = parse(lines.next().expect("dec_lo"));
        let rec = parse(lines.next().expect("rec_lo"));
        let family = if name == "haar" {
            Family::Haar
        } else if name.starts_with("db") {
            Family::Daubechies
        } else if name.starts_with("sym") {
            Family::Symlets
        } else if name.starts_with("coif") {
            Family::Coiflets
        } else if name.starts_with("bior") {
            Family::Biorthogonal
        } else if name.starts_with("rbio") {
            Family::ReverseBiorthogonal
        } else {
            Family::DiscreteMeyer
        };
        out.push(Basis::from_lowpass(
            name,
            family,
            orthogonal,
            dec,
            rec,
            PYWT_SOURCE,
        ));
    }
    out
}

/// CDF 9/7 analysis low-pass taps (h0 at the centre, then h1..h4), JPEG 2000 normalisation
/// (DC gain 1); scaled to √2 on construction.
const CDF97_ANALYSIS_HALF: [f64; 5] = [
    0.602_949_018_236_360,
    0.266_864_118_442_875,
    -0.078_223_266_528_990,
    -0.016_864_118_442_875,
    0.026_748_757_410_810,
];
/// CDF 9/7 synthesis low-pass taps g0..g3, JPEG 2000 normalisation (DC gain 1 after the
/// factor 2 of up-sampling is folded in: taps sum to 2).
const CDF97_SYNTHESIS_HALF: [f64; 4] = [
    1.115_087_052_456_994,
    0.591_271_763_114_250,
    -0.057_543_526_228_500,
    -0.091_271_763_114_250,
];

fn mirror(half: &[f64]) -> Vec<f64> {
    half.iter()
        .rev()
        .chain(half.iter().skip(1))
        .copied()
        .collect()
}

/// Villasenor, Belzer & Liao (1995), Table I: the analysis (h) and synthesis (g) low-pass
/// filters of banks #1..#6 (9/7, 13/11, 6/10, 5/3, 2/6, 9/3), each listed in time order, with
/// the 16 digits of G. Davis' "Wavelet Image Compression Construction Kit" (1996, filter.cc,
/// which cites the paper); #2 cross-checked against the EPSILON library's `villa1311`.
struct VillasenorBank {
    name: &'static str,
    h: &'static [f64],
    g: &'static [f64],
}

#[allow(clippy::approx_constant)] // published digits, kept as printed
const VILLASENOR: &[VillasenorBank] = &[
    // #1: 9/7.
    VillasenorBank {
        name: "vill1",
        h: &[
            0.03782845550699535,
            -0.02384946501937986,
            -0.1106244044184226,
            0.3774028556126536,
            0.8526986790094022,
            0.3774028556126537,
            -0.1106244044184226,
            -0.02384946501937986,
            0.03782845550699535,
        ],
        g: &[
            -0.06453888262893856,
            -0.04068941760955867,
            0.4180922732222124,
            0.7884856164056651,
            0.4180922732222124,
            -0.04068941760955867,
            -0.06453888262893856,
        ],
    },
    // #2: 13/11.
    VillasenorBank {
        name: "vill2",
        h: &[
            -0.008472827741318157,
            0.003759210316686883,
            0.04728175282882753,
            -0.0334750810478015,
            -0.06887811419061032,
            0.3832692613243884,
            0.7672451593927493,
            0.3832692613243889,
            -0.06887811419061045,
            -0.03347508104780156,
            0.04728175282882753,
            0.003759210316686883,
            -0.008472827741318157,
        ],
        g: &[
            0.01418215589126359,
            0.006292315666859828,
            -0.1087373652243805,
            -0.0691627101203004,
            0.4481085999263908,
            0.8328475700934288,
            0.4481085999263908,
            -0.0691627101203004,
            -0.1087373652243805,
            0.006292315666859828,
            0.01418215589126359,
        ],
    },
    // #3: 6/10.
    VillasenorBank {
        name: "vill3",
        h: &[
            -0.1290777652578771,
            0.04769893003875977,
            0.7884856164056651,
            0.7884856164056651,
            0.04769893003875977,
            -0.1290777652578771,
        ],
        g: &[
            0.01891422775349768,
            0.006989495243807747,
            -0.06723693471890128,
            0.1333892255971154,
            0.6150507673110278,
            0.6150507673110278,
            0.1333892255971154,
            -0.06723693471890128,
            0.006989495243807747,
            0.01891422775349768,
        ],
    },
    // #4: 5/3.
    VillasenorBank {
        name: "vill4",
        h: &[
            -0.1767766952966369,
            0.3535533905932738,
            1.060660171779821,
            0.3535533905932738,
            -0.1767766952966369,
        ],
        g: &[0.3535533905932738, 0.7071067811865476, 0.3535533905932738],
    },
    // #5: 2/6.
    VillasenorBank {
        name: "vill5",
        h: &[0.7071067811865476, 0.7071067811865476],
        g: &[
            -0.08838834764831845,
            0.08838834764831845,
            0.7071067811865476,
            0.7071067811865476,
            0.08838834764831845,
            -0.08838834764831845,
        ],
    },
    // #6: 9/3.
    VillasenorBank {
        name: "vill6",
        h: &[
            0.03314563036811943,
            -0.06629126073623885,
            -0.1767766952966369,
            0.4198446513295127,
            0.9943689110435828,
            0.4198446513295127,
            -0.1767766952966369,
            -0.06629126073623885,
            0.03314563036811943,
        ],
        g: &[0.3535533905932738, 0.7071067811865476, 0.3535533905932738],
    },
];

fn builtin() -> Vec<Basis> {
    let mut all = parse_pywt_table();
    all.push(Basis::from_symmetric_taps(
        "cdf9/7",
        Family::Cdf,
        &mirror(&CDF97_ANALYSIS_HALF),
        &mirror(&CDF97_SYNTHESIS_HALF),
        CDF97_SOURCE,
    ));
    for bank in VILLASENOR {
        all.push(Basis::from_symmetric_taps(
            bank.name,
            Family::Villasenor,
            bank.h,
            bank.g,
            VILLASENOR_SOURCE,
        ));
    }
    all
}

struct Registry {
    list: Vec<Arc<Basis>>,
    by_name: HashMap<String, usize>,
}

fn registry() -> &'static Registry {
    static REG: OnceLock<Registry> = OnceLock::new();
    REG.get_or_init(|| {
        let list: Vec<Arc<Basis>> = builtin().into_iter().map(Arc::new).collect();
        let by_name = list
            .iter()
            .enumerate()
            .map(|(i, b)| (b.name.clone(), i))
            .collect();
        Registry { list, by_name }
    })
}

/// Every built-in basis, PyWavelets' in its `wavelist(kind='discrete')` order, then waverad's.
#[must_use]
pub fn all_bases() -> &'static [Arc<Basis>] {
    &registry().list
}

/// Looks a basis up by name (`haar`, `db4`, `sym8`, `coif3`, `bior4.4`, `rbio2.2`, `dmey`,
/// `cdf9/7`, `vill1`..`vill6`; `cdf97` is accepted for `cdf9/7`).
#[must_use]
pub fn basis(name: &str) -> Option<Arc<Basis>> {
    let reg = registry();
    let key = if name == "cdf97" { "cdf9/7" } else { name };
    reg.by_name.get(key).map(|&i| reg.list[i].clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn conv_at(a: &[f64], b: &[f64], shift: isize) -> f64 {
        // Σ_k a[k] b[k + shift]
        let mut s = 0.0;
        for (k, &ak) in a.iter().enumerate() {
            let j = k as isize + shift;
            if j >= 0 && (j as usize) < b.len() {
                s += ak * b[j as usize];
            }
        }
        s
    }

    /// Perfect reconstruction of a two-channel bank in PyWavelets' convention, written as the
    /// biorthogonality of the analysis filters with the reversed synthesis filters at even
    /// shifts: ⟨dec_lo, rev(rec_lo) shifted by 2m⟩ = δ_m (and the same for the high pass),
    /// and zero cross terms.
    fn check_biorthogonal(b: &Basis, tol: f64) {
        let rev = |v: &[f64]| v.iter().rev().copied().collect::<Vec<_>>();
        let (rl, rh) = (rev(&b.rec_lo), rev(&b.rec_hi));
        let f = b.filter_len() as isize;
        for m in -(f / 2)..=(f / 2) {
            let want = if m == 0 { 1.0 } else { 0.0 };
            let ll = conv_at(&b.dec_lo, &rl, 2 * m);
            let hh = conv_at(&b.dec_hi, &rh, 2 * m);
            let lh = conv_at(&b.dec_lo, &rh, 2 * m);
            let hl = conv_at(&b.dec_hi, &rl, 2 * m);
            assert!((ll - want).abs() < tol, "{} lo m={m}: {ll}", b.name);
            assert!((hh - want).abs() < tol, "{} hi m={m}: {hh}", b.name);
            assert!(lh.abs() < tol && hl.abs() < tol, "{} cross m={m}", b.name);
        }
    }

    #[test]
    fn every_bank_is_perfect_reconstruction() {
        for b in all_bases() {
            // The dmey FIR approximation and the 12-digit published tables are not exact.
            let tol = match b.family {
                Family::DiscreteMeyer => 3e-3,
                Family::Villasenor => 1e-12,
                Family::Cdf => 1e-10,
                _ => 1e-9,
            };
            check_biorthogonal(b, tol);
        }
    }

    #[test]
    fn orthogonal_banks_are_orthonormal() {
        for b in all_bases().iter().filter(|b| b.orthogonal) {
            let tol = if b.family == Family::DiscreteMeyer {
                3e-3
            } else {
                1e-9
            };
            let f = b.filter_len() as isize;
            for m in -(f / 2)..=(f / 2) {
                let want = if m == 0 { 1.0 } else { 0.0 };
                let got = conv_at(&b.dec_lo, &b.dec_lo, 2 * m);
                assert!((got - want).abs() < tol, "{} m={m}: {got}", b.name);
            }
            let rev: Vec<f64> = b.dec_lo.iter().rev().copied().collect();
            assert_eq!(rev, b.rec_lo, "{}", b.name);
        }
    }

    #[test]
    fn daubechies_vanishing_moments() {
        // dbN's high-pass filter annihilates polynomials of degree < N: Σ k^p g[k] = 0.
        for n in 1..=20usize {
            let b = basis(&format!("db{n}")).unwrap();
            for p in 0..n.min(8) {
                let s: f64 = b
                    .dec_hi
                    .iter()
                    .enumerate()
                    .map(|(k, &g)| (k as f64).powi(p as i32) * g)
                    .sum();
                let scale: f64 = (b.filter_len() as f64).powi(p as i32);
                assert!(s.abs() / scale < 1e-9, "db{n} moment {p}: {s}");
            }
        }
    }

    #[test]
    fn haar_and_db2_closed_forms() {
        let h = basis("haar").unwrap();
        let r = std::f64::consts::FRAC_1_SQRT_2;
        assert_eq!(h.dec_lo.len(), 2);
        assert!((h.dec_lo[0] - r).abs() < 1e-16 && (h.dec_lo[1] - r).abs() < 1e-16);
        // db2: (1 + √3, 3 + √3, 3 − √3, 1 − √3) / (4√2), reconstruction order.
        let s3 = 3f64.sqrt();
        let d = 4.0 * std::f64::consts::SQRT_2;
        let want = [
            (1.0 + s3) / d,
            (3.0 + s3) / d,
            (3.0 - s3) / d,
            (1.0 - s3) / d,
        ];
        let b = basis("db2").unwrap();
        for (got, want) in b.rec_lo.iter().zip(want) {
            assert!((got - want).abs() < 1e-15);
        }
    }

    #[test]
    fn cdf97_matches_bior44() {
        // The published 9/7 taps and PyWavelets' bior4.4 are the same bank (to the 12-15
        // digits the published table carries).
        let a = basis("cdf9/7").unwrap();
        let b = basis("bior4.4").unwrap();
        assert_eq!(a.filter_len(), b.filter_len());
        for (x, y) in a.dec_lo.iter().zip(&b.dec_lo) {
            assert!((x - y).abs() < 1e-11, "{x} vs {y}");
        }
        for (x, y) in a.rec_lo.iter().zip(&b.rec_lo) {
            assert!((x - y).abs() < 1e-11, "{x} vs {y}");
        }
    }

    #[test]
    fn max_level_matches_pywt() {
        // pywt.dwt_max_level(80, 8) == 3, (80, 2) == 6, (5, 8) == 0, (95, 20) == 2.
        assert_eq!(basis("db4").unwrap().max_level(80), 3);
        assert_eq!(basis("haar").unwrap().max_level(80), 6);
        assert_eq!(basis("db4").unwrap().max_level(5), 0);
        assert_eq!(basis("db10").unwrap().max_level(95), 2);
    }
}
