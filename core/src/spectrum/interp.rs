//! Interpolation of tabulated spectra: linear, and Sprague (1880) as CIE 167:2005 recommends
//! and colour-science implements (`colour.SpragueInterpolator`).

use super::Tabulated;

/// How values between samples are found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    /// Piecewise linear.
    Linear,
    /// Sprague's fifth-order interpolation of uniformly spaced data (CIE 167:2005), with the
    /// two extra points at each end that CIE 167 prescribes; linear for non-uniform input or
    /// fewer than 6 samples.
    Sprague,
}

/// What is returned outside the tabulated range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Extrapolation {
    /// The nearest end value (colour-science's default, CIE 15:2004 §7.2.2.1 practice).
    Constant,
    /// Zero.
    Zero,
}

/// Boundary coefficients of CIE 167:2005 for the two extra points at each end (/209).
const SPRAGUE_C: [[f64; 6]; 4] = [
    [884.0, -1960.0, 3033.0, -2648.0, 1080.0, -180.0],
    [508.0, -540.0, 488.0, -367.0, 144.0, -24.0],
    [-24.0, 144.0, -367.0, 488.0, -540.0, 508.0],
    [-180.0, 1080.0, -2648.0, 3033.0, -1960.0, 884.0],
];

/// Sprague polynomial weights for a1..a5 over p[i-2..=i+3] (/24).
const SPRAGUE_W: [[f64; 6]; 5] = [
    [2.0, -16.0, 0.0, 16.0, -2.0, 0.0],
    [-1.0, 16.0, -30.0, 16.0, -1.0, 0.0],
    [-9.0, 39.0, -70.0, 66.0, -33.0, 7.0],
    [13.0, -64.0, 126.0, -124.0, 61.0, -12.0],
    [-5.0, 25.0, -50.0, 50.0, -25.0, 5.0],
];

fn linear(w: &[f64], v: &[f64], x: f64) -> f64 {
    // w strictly increasing, x within [w0, w_last].
    let hi = w.partition_point(|&t| t < x).clamp(1, w.len() - 1);
    let lo = hi - 1;
    let t = (x - w[lo]) / (w[hi] - w[lo]);
    v[lo] + (v[hi] - v[lo]) * t
}

fn sprague(start: f64, step: f64, v: &[f64], x: f64) -> f64 {
    let n = v.len();
    let ext = |k: isize| -> f64 {
        // k indexes the original samples; -2, -1, n, n+1 are the CIE 167 extra points.
        match k {
            -2 | -1 => {
                let row = &SPRAGUE_C[(k + 2) as usize];
                row.iter().zip(&v[0..6]).map(|(c, y)| c * y).sum::<f64>() / 209.0
            }
            k if k >= n as isize => {
                let row = &SPRAGUE_C[(k - n as isize + 2) as usize];
                row.iter().zip(&v[n - 6..]).map(|(c, y)| c * y).sum::<f64>() / 209.0
            }
            k => v[k as usize],
        }
    };
    let t = (x - start) / step;
    let i = (t.floor() as isize).clamp(0, n as isize - 2);
    let big_x = t - i as f64;
    let r: [f64; 6] = std::array::from_fn(|j| ext(i - 2 + j as isize));
    let mut y = r[2];
    let mut xp = 1.0;
    for w in SPRAGUE_W {
        xp *= big_x;
        let a: f64 = w.iter().zip(&r).map(|(a, b)| a * b).sum::<f64>() / 24.0;
        y += a * xp;
    }
    y
}

#[cfg(test)]
pub(super) fn evaluate(
    tab: &Tabulated,
    x: f64,
    interp: Interpolation,
    extrap: Extrapolation,
) -> f64 {
    evaluate_on(tab, tab.uniform_grid(), x, interp, extrap)
}

/// The value at `x`; `uniform` is `tab.uniform_grid()`, found once by the caller (finding it
/// scans the whole table, so a resample that asked per sample would be quadratic).
pub(super) fn evaluate_on(
    tab: &Tabulated,
    uniform: Option<super::WavelengthGrid>,
    x: f64,
    interp: Interpolation,
    extrap: Extrapolation,
) -> f64 {
    let w = &tab.wavelengths_nm;
    let v = &tab.values;
    let (first, last) = (w[0], w[w.len() - 1]);
    if x < first || x > last {
        return match extrap {
            Extrapolation::Zero => 0.0,
            Extrapolation::Constant => {
                if x < first {
                    v[0]
                } else {
                    v[v.len() - 1]
                }
            }
        };
    }
    if w.len() == 1 {
        return v[0];
    }
    match (interp, uniform) {
        (Interpolation::Sprague, Some(g)) if g.len >= 6 => {
            // Exact at the nodes (the polynomial interpolates them).
            let t = (x - g.start_nm) / g.step_nm;
            if (t - t.round()).abs() < 1e-12 {
                return v[t.round() as usize];
            }
            sprague(g.start_nm, g.step_nm, v, x)
        }
        _ => linear(w, v, x),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sprague_reproduces_quartics() {
        // Sprague's 5-point derivative estimates make it exact for polynomials up to degree 4.
        let w: Vec<f64> = (0..12).map(|i| 400.0 + 10.0 * i as f64).collect();
        let p = |x: f64| {
            let t = (x - 400.0) / 100.0;
            1.0 + t - 2.0 * t * t + 0.5 * t.powi(3) + 0.3 * t.powi(4)
        };
        let tab = Tabulated {
            wavelengths_nm: w.clone(),
            values: w.iter().map(|&x| p(x)).collect(),
        };
        for k in 0..100 {
            let x = 420.0 + 0.7 * k as f64;
            if x > 490.0 {
                break;
            }
            let got = evaluate(&tab, x, Interpolation::Sprague, Extrapolation::Constant);
            assert!((got - p(x)).abs() < 1e-12, "x={x}: {got} vs {}", p(x));
        }
    }

    #[test]
    fn linear_and_extrapolation() {
        let tab = Tabulated {
            wavelengths_nm: vec![400.0, 410.0, 430.0],
            values: vec![1.0, 2.0, 4.0],
        };
        let e = |x, m| evaluate(&tab, x, Interpolation::Linear, m);
        assert_eq!(e(405.0, Extrapolation::Zero), 1.5);
        assert_eq!(e(420.0, Extrapolation::Zero), 3.0);
        assert_eq!(e(399.0, Extrapolation::Zero), 0.0);
        assert_eq!(e(399.0, Extrapolation::Constant), 1.0);
        assert_eq!(e(431.0, Extrapolation::Constant), 4.0);
        // Non-uniform input: Sprague falls back to linear.
        assert_eq!(
            evaluate(&tab, 420.0, Interpolation::Sprague, Extrapolation::Zero),
            3.0
        );
    }
}
