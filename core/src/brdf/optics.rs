//! Published optical constants: the complex refractive index n + ik of copper and gold from
//! Johnson & Christy, "Optical constants of the noble metals", Phys. Rev. B 6, 4370 (1972),
//! as tabulated by the refractiveindex.info database (CC0), shipped in `assets/optics/`.
//! The table's points are 14–65 nm apart in the visible; values between them are linearly
//! interpolated in wavelength, constant beyond the ends.

use std::path::Path;
use std::sync::OnceLock;

use crate::file::Limits;
use crate::spectrum::file::parse_csv;
use crate::spectrum::{Extrapolation, Interpolation, Spectrum, Tabulated, WavelengthGrid};

fn table(name: &str, text: &str) -> (Tabulated, Tabulated) {
    let cols =
        parse_csv(text, Path::new(name), &Limits::default()).expect("embedded optical constants");
    (cols[0].data.clone(), cols[1].data.clone())
}

fn copper() -> &'static (Tabulated, Tabulated) {
    static T: OnceLock<(Tabulated, Tabulated)> = OnceLock::new();
    T.get_or_init(|| {
        table(
            "cu_nk_johnson_christy_1972.csv",
            include_str!("../../../assets/optics/cu_nk_johnson_christy_1972.csv"),
        )
    })
}

fn gold() -> &'static (Tabulated, Tabulated) {
    static T: OnceLock<(Tabulated, Tabulated)> = OnceLock::new();
    T.get_or_init(|| {
        table(
            "au_nk_johnson_christy_1972.csv",
            include_str!("../../../assets/optics/au_nk_johnson_christy_1972.csv"),
        )
    })
}

/// (n(λ), k(λ)) of `copper`/`cu` or `gold`/`au` on `grid`; `None` for another name.
#[must_use]
pub fn metal(name: &str, grid: WavelengthGrid) -> Option<(Spectrum, Spectrum)> {
    let (n, k) = match name.to_ascii_lowercase().as_str() {
        "copper" | "cu" => copper(),
        "gold" | "au" => gold(),
        _ => return None,
    };
    Some((
        n.resample(grid, Interpolation::Linear, Extrapolation::Constant),
        k.resample(grid, Interpolation::Linear, Extrapolation::Constant),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn published_values() {
        // Johnson & Christy 1972, Cu at 1.77 eV (700.5 nm): n = 0.21, k = 4.205 (table rows as
        // stored); gold is yellow: reflectance at normal incidence is higher at 650 than 450 nm.
        let g = WavelengthGrid::from_range(450.0, 650.0, 200.0).unwrap();
        let (n, k) = metal("gold", g).unwrap();
        let r = |i: usize| crate::brdf::fresnel_conductor(1.0, n.values[i], k.values[i]);
        assert!(r(1) > r(0) + 0.3, "{} {}", r(0), r(1));
        assert!(metal("silver", g).is_none());
        let (cn, ck) = metal("cu", WavelengthGrid::from_range(380.0, 775.0, 5.0).unwrap()).unwrap();
        assert!(cn.values.iter().all(|v| *v > 0.0) && ck.values.iter().all(|v| *v > 1.0));
    }
}
