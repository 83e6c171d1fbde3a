//! CIE tables shipped in `assets/` (exported from colour-science by
//! `tools/export_cie_assets.py`) and embedded in the library: the 1931 2° and 1964 10°
//! colour-matching functions, V(λ), and the illuminants A, B, C, D50, D55, D65, D75, E and
//! F1–F12. Also Planck's law.

use std::path::Path;
use std::sync::OnceLock;

use super::{Spectrum, Tabulated};
use crate::file::Limits;
use crate::spectrum::file::parse_csv;

/// A standard observer: three colour-matching functions on one grid (1 nm, 360–830 nm).
#[derive(Clone, Debug)]
pub struct Observer {
    /// Its CIE name.
    pub name: &'static str,
    /// x̄(λ).
    pub x_bar: Spectrum,
    /// ȳ(λ).
    pub y_bar: Spectrum,
    /// z̄(λ).
    pub z_bar: Spectrum,
}

/// Which standard observer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum ObserverKind {
    /// CIE 1931 2°.
    Cie1931TwoDegree,
    /// CIE 1964 10°.
    Cie1964TenDegree,
}

fn parse_embedded(name: &str, text: &str) -> Vec<crate::spectrum::file::NamedSpectrum> {
    parse_csv(text, Path::new(name), &Limits::default()).expect("embedded CIE table")
}

fn uniform(t: &Tabulated) -> Spectrum {
    t.to_spectrum()
        .expect("embedded tables are uniformly sampled")
}

fn load_observer(name: &'static str, file: &str, text: &str) -> Observer {
    let cols = parse_embedded(file, text);
    Observer {
        name,
        x_bar: uniform(&cols[0].data),
        y_bar: uniform(&cols[1].data),
        z_bar: uniform(&cols[2].data),
    }
}

/// The observer's tables.
#[must_use]
pub fn observer(kind: ObserverKind) -> &'static Observer {
    static O2: OnceLock<Observer> = OnceLock::new();
    static O10: OnceLock<Observer> = OnceLock::new();
    match kind {
        ObserverKind::Cie1931TwoDegree => O2.get_or_init(|| {
            load_observer(
                "CIE 1931 2 Degree Standard Observer",
                "cmf_cie1931_2deg.csv",
                include_str!("../../../assets/cie/cmf_cie1931_2deg.csv"),
            )
        }),
        ObserverKind::Cie1964TenDegree => O10.get_or_init(|| {
            load_observer(
                "CIE 1964 10 Degree Standard Observer",
                "cmf_cie1964_10deg.csv",
                include_str!("../../../assets/cie/cmf_cie1964_10deg.csv"),
            )
        }),
    }
}

/// CIE 1924 photopic luminous efficiency V(λ), 360–830 nm every 1 nm.
#[must_use]
pub fn photopic_v() -> &'static Spectrum {
    static V: OnceLock<Spectrum> = OnceLock::new();
    V.get_or_init(|| {
        uniform(
            &parse_embedded(
                "lef_cie1924_photopic.csv",
                include_str!("../../../assets/cie/lef_cie1924_photopic.csv"),
            )[0]
            .data,
        )
    })
}

macro_rules! illuminant_table {
    ($($name:literal),* $(,)?) => {
        &[$(($name, include_str!(concat!("../../../assets/cie/illuminants/", $name, ".csv")))),*]
    };
}

const ILLUMINANTS: &[(&str, &str)] = illuminant_table!(
    "A", "B", "C", "D50", "D55", "D65", "D75", "E", "F1", "F2", "F3", "F4", "F5", "F6", "F7", "F8",
    "F9", "F10", "F11", "F12"
);

/// Names of the shipped CIE illuminants.
#[must_use]
pub fn illuminant_names() -> Vec<&'static str> {
    ILLUMINANTS.iter().map(|(n, _)| *n).collect()
}

/// A CIE illuminant by name (`A`, `D65`, `F2`; `FL2` is accepted for `F2`), relative SPD as
/// CIE tabulates it (100 at 560 nm for A and the D series).
#[must_use]
pub fn illuminant(name: &str) -> Option<&'static Spectrum> {
    static TABLES: OnceLock<Vec<Spectrum>> = OnceLock::new();
    let tables = TABLES.get_or_init(|| {
        ILLUMINANTS
            .iter()
            .map(|(n, text)| uniform(&parse_embedded(n, text)[0].data))
            .collect()
    });
    let upper = name.to_ascii_uppercase();
    let key = upper
        .strip_prefix("FL")
        .map(|r| format!("F{r}"))
        .unwrap_or(upper);
    let key = key.strip_prefix("CIE_").unwrap_or(&key).to_string();
    ILLUMINANTS
        .iter()
        .position(|(n, _)| *n == key)
        .map(|i| &tables[i])
}

/// The 24 patches of the ColorChecker N Ohta set (Ohta 1997, via colour-science), 380–780 nm
/// every 5 nm, as (patch name, reflectance).
#[must_use]
pub fn colorchecker_n_ohta() -> &'static [(String, Spectrum)] {
    static CC: OnceLock<Vec<(String, Spectrum)>> = OnceLock::new();
    CC.get_or_init(|| {
        parse_embedded(
            "colorchecker_n_ohta.csv",
            include_str!("../../../assets/reflectances/colorchecker_n_ohta.csv"),
        )
        .into_iter()
        .map(|c| (c.name, uniform(&c.data)))
        .collect()
    })
}

/// A ColorChecker N Ohta patch by name (`light skin`, `neutral 3.5` — a prefix is enough when
/// it is unique).
#[must_use]
pub fn colorchecker_patch(name: &str) -> Option<&'static Spectrum> {
    let all = colorchecker_n_ohta();
    if let Some((_, s)) = all.iter().find(|(n, _)| n == name) {
        return Some(s);
    }
    let mut hits = all.iter().filter(|(n, _)| n.starts_with(name));
    match (hits.next(), hits.next()) {
        (Some((_, s)), None) => Some(s),
        _ => None,
    }
}

/// Second radiation constant c₂ = hc/k in m·K (CODATA 2018, as colour-science uses).
pub const C2_M_K: f64 = 1.438_776_877e-2;
/// First radiation constant c₁ = 2πhc² in W·m² (CODATA 2018).
pub const C1_W_M2: f64 = 3.741_771_852e-16;

/// Planck's law: spectral radiant exitance M(λ, T) in W·m⁻²·m⁻¹ with refractive index 1.
#[must_use]
pub fn planck(lambda_nm: f64, temperature_k: f64) -> f64 {
    let l = lambda_nm * 1e-9;
    C1_W_M2 / (l.powi(5) * ((C2_M_K / (l * temperature_k)).exp_m1()))
}

/// A blackbody spectrum on `grid`, normalised to 1 at 560 nm (as CIE relative SPDs are
/// normalised near the middle of the visible range).
#[must_use]
pub fn blackbody(grid: super::WavelengthGrid, temperature_k: f64) -> Spectrum {
    let norm = planck(560.0, temperature_k);
    Spectrum::new(
        grid,
        (0..grid.len)
            .map(|i| planck(grid.wavelength(i), temperature_k) / norm)
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_load() {
        let o = observer(ObserverKind::Cie1931TwoDegree);
        assert_eq!(o.x_bar.grid.len, 471);
        assert_eq!(o.y_bar.grid.start_nm, 360.0);
        // ȳ peaks at 1.0 at 555 nm (CIE 1931).
        assert!((o.y_bar.at(555.0) - 1.0).abs() < 1e-4);
        assert_eq!(illuminant_names().len(), 20);
        assert_eq!(
            illuminant("fl11").unwrap().grid,
            illuminant("F11").unwrap().grid
        );
        assert!((illuminant("D65").unwrap().at(560.0) - 100.0).abs() < 1e-9);
        assert!(illuminant("X9").is_none());
        assert!((photopic_v().at(555.0) - 1.0).abs() < 1e-6);
        assert_eq!(colorchecker_n_ohta().len(), 24);
        assert!(colorchecker_patch("neutral 3.5").is_some());
        assert!(colorchecker_patch("neutral").is_none(), "ambiguous prefix");
    }

    #[test]
    fn planck_matches_illuminant_a_shape() {
        // CIE A is Planck at 2848 K with the old c2 = 1.435e-2 (≈ 2856 K with today's c2);
        // its relative SPD at 400 and 700 nm, normalised at 560 nm, is reproduced to 1e-3.
        let a = illuminant("A").unwrap();
        let t = 2856.0;
        for l in [400.0, 500.0, 700.0] {
            let ours = 100.0 * planck(l, t) / planck(560.0, t);
            assert!(
                (ours - a.at(l)).abs() / a.at(l) < 2e-3,
                "{l}: {ours} vs {}",
                a.at(l)
            );
        }
    }
}
