//! Colorimetry: spectrum → CIE XYZ, xyY, linear and encoded sRGB, CIELAB, ΔE*ab (1976) and
//! CIEDE2000, correlated colour temperature.
//!
//! Tristimulus integration follows ASTM E308-15 practice as colour-science implements it
//! (`colour.sd_to_XYZ`, default method): the sum runs over 360–780 nm at the spectrum's own
//! interval when that is 1 or 5 nm (the colour-matching functions taken at those wavelengths),
//! otherwise at 1 nm after Sprague interpolation; outside its data a spectrum is extended with
//! its end values (constant extrapolation).

use super::cie::{self, Observer, ObserverKind};
use super::{Extrapolation, Interpolation, Spectrum, WavelengthGrid};

/// CIE XYZ tristimulus values.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Xyz {
    /// X.
    pub x: f64,
    /// Y.
    pub y: f64,
    /// Z.
    pub z: f64,
}

impl Xyz {
    /// Chromaticity (x, y); (0, 0) for black.
    #[must_use]
    pub fn chromaticity(&self) -> [f64; 2] {
        let s = self.x + self.y + self.z;
        if s == 0.0 {
            return [0.0, 0.0];
        }
        [self.x / s, self.y / s]
    }

    /// As an array.
    #[must_use]
    pub fn to_array(&self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }

    /// Relative Euclidean error ‖self − reference‖ / ‖reference‖, in percent.
    #[must_use]
    pub fn relative_error_percent(&self, reference: &Xyz) -> f64 {
        let d = ((self.x - reference.x).powi(2)
            + (self.y - reference.y).powi(2)
            + (self.z - reference.z).powi(2))
        .sqrt();
        let n = (reference.x.powi(2) + reference.y.powi(2) + reference.z.powi(2)).sqrt();
        if d == 0.0 {
            0.0
        } else if n == 0.0 {
            f64::INFINITY
        } else {
            100.0 * d / n
        }
    }
}

/// ASTM E308 practice range.
const PRACTICE_START_NM: f64 = 360.0;
const PRACTICE_END_NM: f64 = 780.0;

fn integration_grid(s: &Spectrum) -> WavelengthGrid {
    let step = s.grid.step_nm;
    let on_nodes = |st: f64| ((s.grid.start_nm / st) - (s.grid.start_nm / st).round()).abs() < 1e-9;
    let step = if ((step - 5.0).abs() < 1e-9 && on_nodes(5.0))
        || ((step - 1.0).abs() < 1e-9 && on_nodes(1.0))
    {
        step.round()
    } else {
        1.0
    };
    WavelengthGrid::from_range(PRACTICE_START_NM, PRACTICE_END_NM, step).expect("practice grid")
}

fn on(s: &Spectrum, g: WavelengthGrid) -> Vec<f64> {
    s.resample(g, Interpolation::Sprague, Extrapolation::Constant)
        .values
}

/// Σ R·S·(x̄,ȳ,z̄)·Δλ and Σ S·ȳ·Δλ over the integration grid.
fn weighted_sums(refl: Option<&Spectrum>, illum: &Spectrum, obs: &Observer) -> (Xyz, f64) {
    let g = integration_grid(refl.unwrap_or(illum));
    let (xb, yb, zb) = (on(&obs.x_bar, g), on(&obs.y_bar, g), on(&obs.z_bar, g));
    let s = on(illum, g);
    let r = refl.map(|r| on(r, g));
    let mut acc = Xyz::default();
    let mut white = 0.0;
    for i in 0..g.len {
        let rs = s[i] * r.as_ref().map_or(1.0, |r| r[i]);
        acc.x += rs * xb[i];
        acc.y += rs * yb[i];
        acc.z += rs * zb[i];
        white += s[i] * yb[i];
    }
    let d = g.step_nm;
    (
        Xyz {
            x: acc.x * d,
            y: acc.y * d,
            z: acc.z * d,
        },
        white * d,
    )
}

/// XYZ of a reflectance (or transmittance) under an illuminant, normalised so that the perfect
/// reflector has Y = 100.
#[must_use]
pub fn reflectance_to_xyz(
    reflectance: &Spectrum,
    illuminant: &Spectrum,
    observer: ObserverKind,
) -> Xyz {
    let (acc, white) = weighted_sums(Some(reflectance), illuminant, cie::observer(observer));
    let k = 100.0 / white;
    Xyz {
        x: k * acc.x,
        y: k * acc.y,
        z: k * acc.z,
    }
}

/// XYZ of the perfect reflector under an illuminant (Y = 100): the white point.
#[must_use]
pub fn white_point(illuminant: &Spectrum, observer: ObserverKind) -> Xyz {
    let (acc, white) = weighted_sums(None, illuminant, cie::observer(observer));
    let k = 100.0 / white;
    Xyz {
        x: k * acc.x,
        y: k * acc.y,
        z: k * acc.z,
    }
}

/// XYZ of an emission spectrum in relative units, normalised so that an equal-energy spectrum
/// of the same magnitude has Y = 100 (colour-science's convention for illuminants); use
/// [`emission_to_xyz_absolute`] for photometric units.
#[must_use]
pub fn emission_to_xyz(spd: &Spectrum, observer: ObserverKind) -> Xyz {
    let obs = cie::observer(observer);
    let g = integration_grid(spd);
    let e = Spectrum::constant(g, 1.0);
    let (acc, _) = weighted_sums(Some(spd), &e, obs);
    let (_, white) = weighted_sums(None, &e, obs);
    let k = 100.0 / white;
    Xyz {
        x: k * acc.x,
        y: k * acc.y,
        z: k * acc.z,
    }
}

/// Maximum luminous efficacy of radiation Km = 683 lm/W (CIE; 683.002 at 555 nm).
pub const KM_LM_PER_W: f64 = 683.0;

/// Absolute XYZ of an emission spectrum: X = Km Σ S x̄ Δλ, etc., so Y is in photometric units
/// of the radiometric input (W·nm⁻¹ → lm, W·sr⁻¹·m⁻²·nm⁻¹ → cd/m²).
#[must_use]
pub fn emission_to_xyz_absolute(spd: &Spectrum, observer: ObserverKind) -> Xyz {
    let obs = cie::observer(observer);
    let g = integration_grid(spd);
    let e = Spectrum::constant(g, 1.0);
    let (acc, _) = weighted_sums(Some(spd), &e, obs);
    Xyz {
        x: KM_LM_PER_W * acc.x,
        y: KM_LM_PER_W * acc.y,
        z: KM_LM_PER_W * acc.z,
    }
}

/// sRGB primaries and D65 white (IEC 61966-2-1), as chromaticities.
const SRGB_PRIMARIES: [[f64; 2]; 3] = [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]];
/// The D65 white of sRGB.
pub const D65_XY: [f64; 2] = [0.3127, 0.3290];

fn inverse3(m: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let c = |a: usize, b: usize, c: usize, d: usize| m[a][b] * m[c][d] - m[a][d] * m[c][b];
    [
        [
            c(1, 1, 2, 2) / det,
            -c(0, 1, 2, 2) / det,
            c(0, 1, 1, 2) / det,
        ],
        [
            -c(1, 0, 2, 2) / det,
            c(0, 0, 2, 2) / det,
            -c(0, 0, 1, 2) / det,
        ],
        [
            c(1, 0, 2, 1) / det,
            -c(0, 0, 2, 1) / det,
            c(0, 0, 1, 1) / det,
        ],
    ]
}

fn mul3(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// The normalised primary matrix RGB → XYZ of sRGB (SMPTE RP 177 construction from the
/// primaries and white chromaticities).
#[must_use]
pub fn srgb_to_xyz_matrix() -> [[f64; 3]; 3] {
    let xyz = |c: [f64; 2]| [c[0] / c[1], 1.0, (1.0 - c[0] - c[1]) / c[1]];
    let p: Vec<[f64; 3]> = SRGB_PRIMARIES.iter().map(|&c| xyz(c)).collect();
    let m = [
        [p[0][0], p[1][0], p[2][0]],
        [p[0][1], p[1][1], p[2][1]],
        [p[0][2], p[1][2], p[2][2]],
    ];
    let s = mul3(&inverse3(m), xyz(D65_XY));
    [
        [m[0][0] * s[0], m[0][1] * s[1], m[0][2] * s[2]],
        [m[1][0] * s[0], m[1][1] * s[1], m[1][2] * s[2]],
        [m[2][0] * s[0], m[2][1] * s[1], m[2][2] * s[2]],
    ]
}

/// The XYZ → linear sRGB matrix as IEC 61966-2-1 publishes it (4 decimals; colour-science
/// uses the same).
pub const XYZ_TO_SRGB: [[f64; 3]; 3] = [
    [3.2406, -1.5372, -0.4986],
    [-0.9689, 1.8758, 0.0415],
    [0.0557, -0.2040, 1.0570],
];

/// The linear sRGB → XYZ matrix as IEC 61966-2-1 publishes it.
pub const SRGB_TO_XYZ: [[f64; 3]; 3] = [
    [0.4124, 0.3576, 0.1805],
    [0.2126, 0.7152, 0.0722],
    [0.0193, 0.1192, 0.9505],
];

/// Linear sRGB of XYZ given on a scale where white has Y = 1 (no chromatic adaptation), with
/// the published IEC matrix.
#[must_use]
pub fn xyz_to_linear_srgb(xyz: [f64; 3]) -> [f64; 3] {
    mul3(&XYZ_TO_SRGB, xyz)
}

/// XYZ (white Y = 1) of linear sRGB.
#[must_use]
pub fn linear_srgb_to_xyz(rgb: [f64; 3]) -> [f64; 3] {
    mul3(&SRGB_TO_XYZ, rgb)
}

/// The sRGB transfer function (IEC 61966-2-1) of one linear component in [0, 1].
#[must_use]
pub fn srgb_encode(c: f64) -> f64 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// CIELAB (1976) coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lab {
    /// L*.
    pub l: f64,
    /// a*.
    pub a: f64,
    /// b*.
    pub b: f64,
}

/// XYZ → CIELAB relative to a white (same scale as `xyz`).
#[must_use]
pub fn xyz_to_lab(xyz: Xyz, white: Xyz) -> Lab {
    let f = |t: f64| {
        let e = 216.0 / 24389.0;
        let k = 24389.0 / 27.0;
        if t > e {
            t.cbrt()
        } else {
            (k * t + 16.0) / 116.0
        }
    };
    let (fx, fy, fz) = (f(xyz.x / white.x), f(xyz.y / white.y), f(xyz.z / white.z));
    Lab {
        l: 116.0 * fy - 16.0,
        a: 500.0 * (fx - fy),
        b: 200.0 * (fy - fz),
    }
}

/// ΔE*ab (CIE 1976): Euclidean distance in CIELAB.
#[must_use]
pub fn delta_e_76(a: Lab, b: Lab) -> f64 {
    ((a.l - b.l).powi(2) + (a.a - b.a).powi(2) + (a.b - b.b).powi(2)).sqrt()
}

/// CIEDE2000 colour difference (kL = kC = kH = 1), following the implementation notes of
/// Sharma, Wu and Dalal (2005), including their conventions for hue angles at zero chroma and
/// the mean hue across the ±180° boundary.
///
/// ```
/// use waverad::spectrum::colour::{Lab, delta_e_2000};
/// // Pair 1 of Sharma, Wu & Dalal (2005), Table 1.
/// let de = delta_e_2000(Lab { l: 50.0, a: 2.6772, b: -79.7751 }, Lab { l: 50.0, a: 0.0, b: -82.7485 });
/// assert!((de - 2.0425).abs() < 1e-4);
/// ```
#[must_use]
pub fn delta_e_2000(lab1: Lab, lab2: Lab) -> f64 {
    use std::f64::consts::PI;
    let deg = |r: f64| r * 180.0 / PI;
    let rad = |d: f64| d * PI / 180.0;
    let c1 = lab1.a.hypot(lab1.b);
    let c2 = lab2.a.hypot(lab2.b);
    let c_bar = 0.5 * (c1 + c2);
    let c7 = c_bar.powi(7);
    let g = 0.5 * (1.0 - (c7 / (c7 + 25f64.powi(7))).sqrt());
    let a1p = (1.0 + g) * lab1.a;
    let a2p = (1.0 + g) * lab2.a;
    let c1p = a1p.hypot(lab1.b);
    let c2p = a2p.hypot(lab2.b);
    let hue = |b: f64, a: f64| {
        if b == 0.0 && a == 0.0 {
            0.0
        } else {
            let h = deg(b.atan2(a));
            if h < 0.0 { h + 360.0 } else { h }
        }
    };
    let h1p = hue(lab1.b, a1p);
    let h2p = hue(lab2.b, a2p);
    let dl = lab2.l - lab1.l;
    let dc = c2p - c1p;
    let dh_angle = if c1p * c2p == 0.0 {
        0.0
    } else {
        let d = h2p - h1p;
        if d > 180.0 {
            d - 360.0
        } else if d < -180.0 {
            d + 360.0
        } else {
            d
        }
    };
    let dh = 2.0 * (c1p * c2p).sqrt() * rad(dh_angle / 2.0).sin();
    let l_bar = 0.5 * (lab1.l + lab2.l);
    let cp_bar = 0.5 * (c1p + c2p);
    let hp_bar = if c1p * c2p == 0.0 {
        h1p + h2p
    } else if (h1p - h2p).abs() <= 180.0 {
        0.5 * (h1p + h2p)
    } else if h1p + h2p < 360.0 {
        0.5 * (h1p + h2p + 360.0)
    } else {
        0.5 * (h1p + h2p - 360.0)
    };
    let t = 1.0 - 0.17 * rad(hp_bar - 30.0).cos()
        + 0.24 * rad(2.0 * hp_bar).cos()
        + 0.32 * rad(3.0 * hp_bar + 6.0).cos()
        - 0.20 * rad(4.0 * hp_bar - 63.0).cos();
    let d_theta = 30.0 * (-((hp_bar - 275.0) / 25.0).powi(2)).exp();
    let cp7 = cp_bar.powi(7);
    let rc = 2.0 * (cp7 / (cp7 + 25f64.powi(7))).sqrt();
    let l50 = (l_bar - 50.0).powi(2);
    let sl = 1.0 + 0.015 * l50 / (20.0 + l50).sqrt();
    let sc = 1.0 + 0.045 * cp_bar;
    let sh = 1.0 + 0.015 * cp_bar * t;
    let rt = -(2.0 * rad(d_theta)).sin() * rc;
    let (tl, tc, th) = (dl / sl, dc / sc, dh / sh);
    (tl * tl + tc * tc + th * th + rt * tc * th).sqrt()
}

/// CIE 1960 UCS (u, v) of XYZ.
#[must_use]
pub fn xyz_to_uv1960(xyz: Xyz) -> [f64; 2] {
    let d = xyz.x + 15.0 * xyz.y + 3.0 * xyz.z;
    if d == 0.0 {
        return [0.0, 0.0];
    }
    [4.0 * xyz.x / d, 6.0 * xyz.y / d]
}

/// Correlated colour temperature and Duv of an emitter.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Cct {
    /// CCT in kelvin.
    pub cct_k: f64,
    /// Signed distance from the Planckian locus in CIE 1960 uv (positive above it).
    pub duv: f64,
}

fn planckian_uv(t: f64, obs: &Observer) -> [f64; 2] {
    // Integrated on the observer's own 1 nm grid, as Ohno (2013) tabulates the locus.
    let g = obs.x_bar.grid;
    let (mut x, mut y, mut z) = (0.0, 0.0, 0.0);
    for i in 0..g.len {
        let p = cie::planck(g.wavelength(i), t);
        x += p * obs.x_bar.values[i];
        y += p * obs.y_bar.values[i];
        z += p * obs.z_bar.values[i];
    }
    xyz_to_uv1960(Xyz { x, y, z })
}

/// CCT and Duv from CIE 1960 uv: the temperature on the Planckian locus (CIE 1931 2°) nearest
/// to (u, v), found by golden-section search on 1/T over 1,000–100,000 K to 10⁻⁶ relative
/// (the quantity Ohno's 2013 cascade approximates). `None` outside that range or farther than
/// 0.05 from the locus (no meaningful CCT).
#[must_use]
pub fn uv_to_cct(uv: [f64; 2]) -> Option<Cct> {
    let obs = cie::observer(ObserverKind::Cie1931TwoDegree);
    let dist = |mired: f64| {
        let p = planckian_uv(1e6 / mired, obs);
        (uv[0] - p[0]).hypot(uv[1] - p[1])
    };
    // Coarse scan in mired to bracket the global minimum, then golden section.
    let (lo_m, hi_m) = (10.0, 1000.0);
    let steps = 200;
    let mut best = (f64::INFINITY, lo_m);
    for i in 0..=steps {
        let m = lo_m + (hi_m - lo_m) * i as f64 / steps as f64;
        let d = dist(m);
        if d < best.0 {
            best = (d, m);
        }
    }
    let h = (hi_m - lo_m) / steps as f64;
    let (mut a, mut b) = ((best.1 - h).max(lo_m), (best.1 + h).min(hi_m));
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - phi * (b - a);
    let mut d = a + phi * (b - a);
    let (mut fc, mut fd) = (dist(c), dist(d));
    while (b - a) > 1e-7 * b {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - phi * (b - a);
            fc = dist(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + phi * (b - a);
            fd = dist(d);
        }
    }
    let m = 0.5 * (a + b);
    if m <= lo_m + 1e-6 || m >= hi_m - 1e-6 {
        return None;
    }
    let t = 1e6 / m;
    let p = planckian_uv(t, obs);
    let d = (uv[0] - p[0]).hypot(uv[1] - p[1]);
    if d > 0.05 {
        return None;
    }
    Some(Cct {
        cct_k: t,
        duv: if uv[1] >= p[1] { d } else { -d },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_matrix_white() {
        let m = srgb_to_xyz_matrix();
        // White (1,1,1) maps to D65 with Y = 1; the IEC rounded matrix is reproduced to 1e-4.
        let w = mul3(&m, [1.0, 1.0, 1.0]);
        assert!((w[1] - 1.0).abs() < 1e-12);
        assert!((m[0][0] - 0.4124).abs() < 1e-4 && (m[1][1] - 0.7152).abs() < 1e-4);
        // The published matrices are the derived ones rounded to 4 decimals (the inverse was
        // derived from the rounded forward matrix, so it differs by up to 2e-4).
        let inv = inverse3(m);
        for i in 0..3 {
            for j in 0..3 {
                assert!((inv[i][j] - XYZ_TO_SRGB[i][j]).abs() < 5e-4);
                assert!((m[i][j] - SRGB_TO_XYZ[i][j]).abs() < 1e-4);
            }
        }
        let back = xyz_to_linear_srgb(w);
        for c in back {
            assert!((c - 1.0).abs() < 1e-3);
        }
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn lab_of_white_and_grey() {
        let w = Xyz {
            x: 95.047,
            y: 100.0,
            z: 108.883,
        };
        let lab = xyz_to_lab(w, w);
        assert!(lab.l == 100.0 && lab.a.abs() < 1e-12 && lab.b.abs() < 1e-12);
        let g = Xyz {
            x: 95.047 * 0.18,
            y: 18.0,
            z: 108.883 * 0.18,
        };
        assert!((xyz_to_lab(g, w).l - 49.496).abs() < 1e-3);
    }

    #[test]
    fn cct_of_blackbodies() {
        let obs = cie::observer(ObserverKind::Cie1931TwoDegree);
        for t in [2000.0, 2856.0, 4000.0, 6504.0, 10000.0] {
            let c = uv_to_cct(planckian_uv(t, obs)).unwrap();
            assert!(
                (c.cct_k - t).abs() < 1e-3 * t.powi(2) / 1e6,
                "{t}: {}",
                c.cct_k
            );
            assert!(c.duv.abs() < 1e-7, "{t}: duv {}", c.duv);
        }
        assert!(uv_to_cct([0.1, 0.1]).is_none());
    }
}

/// Three spectra on `grid` whose sum is (very nearly) the constant 1 and whose CIE 1931 XYZ
/// under D65 equal those of the linear sRGB primaries, so that `r·b₀ + g·b₁ + b·b₂` is a
/// spectral reflectance with the colour of linear sRGB (r, g, b) under D65. Each is the
/// closest spectrum (least squares over the grid) to the flat 1/3 meeting its three XYZ
/// constraints: bᶜ = ⅓ + Aᵀ(AAᵀ)⁻¹(tᶜ − A·⅓), A the rows S(λ)·(x̄, ȳ, z̄)(λ)/Σ S ȳ on the
/// grid and tᶜ the primary's XYZ (white Y = 1). Used to give RGB measurements (RGL, MERL)
/// a spectral form; the upsampling is linear, so it applies to BRDF values of any scale.
#[must_use]
pub fn srgb_basis_spectra(grid: WavelengthGrid) -> [Spectrum; 3] {
    let obs = cie::observer(ObserverKind::Cie1931TwoDegree);
    let d65 = cie::illuminant("D65").expect("D65 is shipped");
    let s = d65
        .resample(grid, Interpolation::Sprague, Extrapolation::Constant)
        .values;
    let cmf = [&obs.x_bar, &obs.y_bar, &obs.z_bar].map(|c| {
        c.resample(grid, Interpolation::Sprague, Extrapolation::Zero)
            .values
    });
    let norm: f64 = (0..grid.len).map(|i| s[i] * cmf[1][i]).sum();
    let a: Vec<Vec<f64>> = (0..3)
        .map(|j| (0..grid.len).map(|i| s[i] * cmf[j][i] / norm).collect())
        .collect();
    let mut aat = [[0.0; 3]; 3];
    for j in 0..3 {
        for k in 0..3 {
            aat[j][k] = a[j].iter().zip(&a[k]).map(|(x, y)| x * y).sum();
        }
    }
    let inv = inverse3(aat);
    std::array::from_fn(|c| {
        let t = [SRGB_TO_XYZ[0][c], SRGB_TO_XYZ[1][c], SRGB_TO_XYZ[2][c]];
        let ap: [f64; 3] = std::array::from_fn(|j| a[j].iter().sum::<f64>() / 3.0);
        let r: [f64; 3] = std::array::from_fn(|j| t[j] - ap[j]);
        let y = mul3(&inv, r);
        Spectrum::new(
            grid,
            (0..grid.len)
                .map(|i| 1.0 / 3.0 + (0..3).map(|j| a[j][i] * y[j]).sum::<f64>())
                .collect(),
        )
    })
}

/// The name of the sRGB-to-spectrum basis as a spectral plan ([`srgb_plan`]) and in assets.
pub const SRGB_BASIS: &str = "srgb";

/// The spectral plan of an RGB measurement on `grid`: coordinates (r, g, b) in the atoms of
/// [`srgb_basis_spectra`], so a measured RGB BRDF keeps its own 3-dimensional spectral space
/// and its spectra are `r·b₀ + g·b₁ + b·b₂` exactly as before (see
/// [`crate::wavelet::Plan::fixed`]). One plan per grid, shared. `None` where the three
/// spectra are not independent on the grid (fewer than three samples, or a grid outside the
/// colour-matching functions).
#[must_use]
pub fn srgb_plan(grid: WavelengthGrid) -> Option<std::sync::Arc<crate::wavelet::Plan>> {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    type Key = (u64, u64, usize);
    static PLANS: OnceLock<Mutex<HashMap<Key, Arc<crate::wavelet::Plan>>>> = OnceLock::new();
    let key = (grid.start_nm.to_bits(), grid.step_nm.to_bits(), grid.len);
    let plans = PLANS.get_or_init(Mutex::default);
    if let Some(p) = plans.lock().expect("plan cache").get(&key) {
        return Some(p.clone());
    }
    let atoms = srgb_basis_spectra(grid).map(|s| s.values);
    let plan = Arc::new(crate::wavelet::Plan::fixed(SRGB_BASIS, &atoms).ok()?);
    plans.lock().expect("plan cache").insert(key, plan.clone());
    Some(plan)
}

#[cfg(test)]
mod basis_tests {
    use super::*;

    #[test]
    fn srgb_plan_reconstructs_the_basis_combination() {
        let grid = WavelengthGrid::VISIBLE_80;
        let b = srgb_basis_spectra(grid);
        let plan = srgb_plan(grid).unwrap();
        assert_eq!((plan.len(), plan.samples()), (3, grid.len));
        let rgb = [0.8, 0.15, 0.05];
        let got = plan.synthesize(&plan.analyze(&rgb));
        for (i, g) in got.iter().enumerate() {
            let want: f64 = (0..3).map(|c| rgb[c] * b[c].values[i]).sum();
            assert!((g - want).abs() < 1e-12, "{i}: {g} vs {want}");
        }
        assert!(std::sync::Arc::ptr_eq(&plan, &srgb_plan(grid).unwrap()));
    }

    #[test]
    fn srgb_basis_round_trips_colour() {
        let grid = WavelengthGrid::VISIBLE_80;
        let b = srgb_basis_spectra(grid);
        let d65 = cie::illuminant("D65").unwrap();
        for rgb in [[1.0, 0.0, 0.0], [0.2, 0.5, 0.1], [1.0, 1.0, 1.0]] {
            let s = Spectrum::new(
                grid,
                (0..grid.len)
                    .map(|i| (0..3).map(|c| rgb[c] * b[c].values[i]).sum())
                    .collect(),
            );
            let xyz = reflectance_to_xyz(&s, d65, ObserverKind::Cie1931TwoDegree);
            let back = xyz_to_linear_srgb([xyz.x / 100.0, xyz.y / 100.0, xyz.z / 100.0]);
            for c in 0..3 {
                assert!((back[c] - rgb[c]).abs() < 2e-3, "{rgb:?} -> {back:?}");
            }
        }
        let white: Vec<f64> = (0..grid.len)
            .map(|i| b[0].values[i] + b[1].values[i] + b[2].values[i])
            .collect();
        assert!(white.iter().all(|v| (v - 1.0).abs() < 0.05), "{white:?}");
    }
}
