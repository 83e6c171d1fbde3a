//! The film: per-pixel sums of CIE XYZ (and, optionally, of spectral radiance on the render
//! grid), tone mapping to sRGB, PNG and OpenEXR output, and image colour differences.

use std::path::Path;

use crate::spectrum::WavelengthGrid;
use crate::spectrum::colour::{
    Lab, Xyz, delta_e_76, delta_e_2000, srgb_encode, xyz_to_lab, xyz_to_linear_srgb,
};

/// Why an image could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The encoder or decoder failed.
    #[error("{path}: {message}")]
    Codec {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// Accumulated samples of an image.
#[derive(Clone, Debug)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Per-pixel XYZ sums.
    xyz: Vec<[f64; 3]>,
    /// Per-pixel spectral sums on the grid (when kept).
    spectral: Option<Vec<f64>>,
    /// The grid of the spectral sums.
    grid: WavelengthGrid,
    /// Samples per pixel so far.
    pub spp: u32,
}

impl Film {
    /// An empty film; `keep_spectral` also accumulates radiance on the grid (for the spectral
    /// EXR).
    #[must_use]
    pub fn new(width: u32, height: u32, grid: WavelengthGrid, keep_spectral: bool) -> Film {
        let n = width as usize * height as usize;
        Film {
            width,
            height,
            xyz: vec![[0.0; 3]; n],
            spectral: keep_spectral.then(|| vec![0.0; n * grid.len]),
            grid,
            spp: 0,
        }
    }

    /// The render grid.
    #[must_use]
    pub fn grid(&self) -> WavelengthGrid {
        self.grid
    }

    /// Adds a pass of `spp` samples per pixel given as per-pixel sums over those samples
    /// (XYZ, and spectral sums when kept).
    pub fn add_pass(&mut self, xyz: &[[f64; 3]], spectral: Option<&[f64]>, spp: u32) {
        for (a, b) in self.xyz.iter_mut().zip(xyz) {
            a[0] += b[0];
            a[1] += b[1];
            a[2] += b[2];
        }
        if let (Some(acc), Some(s)) = (self.spectral.as_mut(), spectral) {
            for (a, b) in acc.iter_mut().zip(s) {
                *a += b;
            }
        }
        self.spp += spp;
    }

    /// Mean XYZ per pixel (row-major, top row first); zeros before the first pass.
    #[must_use]
    pub fn mean_xyz(&self) -> Vec<[f64; 3]> {
        let k = if self.spp == 0 {
            0.0
        } else {
            1.0 / f64::from(self.spp)
        };
        self.xyz
            .iter()
            .map(|p| [p[0] * k, p[1] * k, p[2] * k])
            .collect()
    }

    /// Mean spectral radiance per pixel on the grid (pixel-major), when kept.
    #[must_use]
    pub fn mean_spectral(&self) -> Option<Vec<f64>> {
        let k = if self.spp == 0 {
            0.0
        } else {
            1.0 / f64::from(self.spp)
        };
        self.spectral
            .as_ref()
            .map(|s| s.iter().map(|v| v * k).collect())
    }

    /// Tone-mapped sRGB, RGBA8, row-major, top row first.
    #[must_use]
    pub fn srgb8(&self, tone: &ToneMap) -> Vec<u8> {
        srgb8(&self.mean_xyz(), tone)
    }
}

/// A tone-mapping operator, applied to luminance-preserving linear sRGB per channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ToneOperator {
    /// Clip at 1 (no compression).
    Clamp,
    /// Reinhard 2002, x / (1 + x).
    Reinhard,
    /// The ACES filmic curve as fitted by Narkowicz 2015:
    /// (x(2.51x + 0.03)) / (x(2.43x + 0.59) + 0.14).
    Aces,
}

impl ToneOperator {
    /// Parses `clamp`, `reinhard`, `aces`.
    #[must_use]
    pub fn parse(s: &str) -> Option<ToneOperator> {
        match s.to_ascii_lowercase().as_str() {
            "clamp" | "none" | "linear" => Some(ToneOperator::Clamp),
            "reinhard" => Some(ToneOperator::Reinhard),
            "aces" | "filmic" => Some(ToneOperator::Aces),
            _ => None,
        }
    }

    fn apply(self, x: f64) -> f64 {
        let x = x.max(0.0);
        match self {
            ToneOperator::Clamp => x.min(1.0),
            ToneOperator::Reinhard => x / (1.0 + x),
            ToneOperator::Aces => {
                ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
            }
        }
    }
}

/// Exposure and operator.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ToneMap {
    /// Exposure in stops: linear values are multiplied by 2^ev.
    pub exposure_ev: f64,
    /// The operator.
    pub operator: ToneOperator,
}

impl Default for ToneMap {
    fn default() -> Self {
        ToneMap {
            exposure_ev: 0.0,
            operator: ToneOperator::Clamp,
        }
    }
}

impl ToneMap {
    /// XYZ → display sRGB in [0, 1] (exposure, IEC 61966-2-1 matrix, operator per channel,
    /// sRGB transfer).
    #[must_use]
    pub fn to_srgb(&self, xyz: [f64; 3]) -> [f64; 3] {
        let k = self.exposure_ev.exp2();
        let rgb = xyz_to_linear_srgb([xyz[0] * k, xyz[1] * k, xyz[2] * k]);
        rgb.map(|c| srgb_encode(self.operator.apply(c)).clamp(0.0, 1.0))
    }
}

/// XYZ pixels → tone-mapped sRGB RGBA8.
#[must_use]
pub fn srgb8(xyz: &[[f64; 3]], tone: &ToneMap) -> Vec<u8> {
    let mut out = Vec::with_capacity(xyz.len() * 4);
    for p in xyz {
        let c = tone.to_srgb(*p);
        out.extend(c.map(|v| (v * 255.0 + 0.5) as u8));
        out.push(255);
    }
    out
}

/// Writes RGBA8 pixels as a PNG (atomically).
///
/// # Errors
/// Encoding or I/O failures.
pub fn write_png(path: &Path, width: u32, height: u32, rgba: &[u8]) -> Result<(), ImageError> {
    let mut bytes = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut bytes),
        rgba,
        width,
        height,
        image::ExtendedColorType::Rgba8,
    )
    .map_err(|e| ImageError::Codec {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    crate::io::write_atomic(path, &bytes).map_err(|source| ImageError::Io {
        path: path.display().to_string(),
        source,
    })
}

fn write_exr_channels(
    path: &Path,
    width: u32,
    height: u32,
    channels: Vec<(String, Vec<f32>)>,
) -> Result<(), ImageError> {
    use exr::prelude::*;
    let list: SmallVec<[AnyChannel<FlatSamples>; 4]> = channels
        .into_iter()
        .map(|(name, v)| AnyChannel::new(name.as_str(), FlatSamples::F32(v)))
        .collect();
    let layer = Layer::new(
        (width as usize, height as usize),
        LayerAttributes::named("waverad"),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    let image = Image::from_layer(layer);
    let mut cursor = std::io::Cursor::new(Vec::new());
    image
        .write()
        .to_buffered(&mut cursor)
        .map_err(|e| ImageError::Codec {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
    crate::io::write_atomic(path, &cursor.into_inner()).map_err(|source| ImageError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Writes XYZ pixels as an OpenEXR file with f32 channels `X`, `Y`, `Z` (atomically).
///
/// # Errors
/// Encoding or I/O failures.
pub fn write_exr_xyz(
    path: &Path,
    width: u32,
    height: u32,
    xyz: &[[f64; 3]],
) -> Result<(), ImageError> {
    let ch = |c: usize| xyz.iter().map(|p| p[c] as f32).collect::<Vec<f32>>();
    write_exr_channels(
        path,
        width,
        height,
        vec![
            ("X".into(), ch(0)),
            ("Y".into(), ch(1)),
            ("Z".into(), ch(2)),
        ],
    )
}

/// The channel name of one wavelength in the spectral OpenEXR layout of Fichet, Pacanowski and
/// Wilkie (2021, "An OpenEXR layout for spectral images"): emissive Stokes component 0,
/// `S0.<wavelength>nm` with a comma as the decimal separator, e.g. `S0.550,000000nm`.
#[must_use]
pub fn spectral_channel_name(lambda_nm: f64) -> String {
    format!("S0.{}nm", format!("{lambda_nm:.6}").replace('.', ","))
}

/// Writes the spectral image (pixel-major values on `grid`) as a multi-channel OpenEXR in the
/// Fichet et al. 2021 layout, plus `X`, `Y`, `Z` for viewers that only show colour.
///
/// # Errors
/// Encoding or I/O failures.
pub fn write_exr_spectral(
    path: &Path,
    width: u32,
    height: u32,
    grid: WavelengthGrid,
    spectral: &[f64],
    xyz: &[[f64; 3]],
) -> Result<(), ImageError> {
    let n = grid.len;
    let mut channels: Vec<(String, Vec<f32>)> = (0..n)
        .map(|k| {
            (
                spectral_channel_name(grid.wavelength(k)),
                spectral.chunks_exact(n).map(|s| s[k] as f32).collect(),
            )
        })
        .collect();
    for (c, name) in ["X", "Y", "Z"].iter().enumerate() {
        channels.push(((*name).into(), xyz.iter().map(|p| p[c] as f32).collect()));
    }
    write_exr_channels(path, width, height, channels)
}

/// The widest or tallest OpenEXR image read (a render's largest size).
pub const MAX_EXR_SIDE: usize = 16_384;

/// Reads an OpenEXR file's `X`, `Y`, `Z` channels (first layer): width, height, pixels.
///
/// # Errors
/// Unreadable files, missing channels, a declared size over [`MAX_EXR_SIDE`].
pub fn read_exr_xyz(path: &Path) -> Result<(u32, u32, Vec<[f64; 3]>), ImageError> {
    let err = |message: String| ImageError::Codec {
        path: path.display().to_string(),
        message,
    };
    // The header first: the decoder allocates the data window it declares, so a tiny file
    // must not declare a huge one.
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(|e| err(e.to_string()))?;
    for h in meta.headers.iter() {
        let (w, hh) = (h.layer_size.width(), h.layer_size.height());
        if w > MAX_EXR_SIDE || hh > MAX_EXR_SIDE {
            return Err(err(format!(
                "the image is {w}×{hh}, larger than {MAX_EXR_SIDE}×{MAX_EXR_SIDE}"
            )));
        }
    }
    let image =
        exr::prelude::read_first_flat_layer_from_file(path).map_err(|e| err(e.to_string()))?;
    let layer = &image.layer_data;
    let size = layer.size;
    let find = |name: &str| {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .map(|c| {
                c.sample_data
                    .values_as_f32()
                    .map(f64::from)
                    .collect::<Vec<f64>>()
            })
            .ok_or_else(|| err(format!("no channel '{name}' (expected X, Y, Z)")))
    };
    let (x, y, z) = (find("X")?, find("Y")?, find("Z")?);
    let px = (0..size.area()).map(|i| [x[i], y[i], z[i]]).collect();
    Ok((size.width() as u32, size.height() as u32, px))
}

/// Colour differences between two images of the same size.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DeltaEStats {
    /// Mean ΔE*ab (1976).
    pub mean_76: f64,
    /// Max ΔE*ab.
    pub max_76: f64,
    /// Mean CIEDE2000.
    pub mean_2000: f64,
    /// Max CIEDE2000.
    pub max_2000: f64,
    /// 99th percentile of CIEDE2000.
    pub p99_2000: f64,
    /// CIEDE2000 per pixel.
    #[serde(skip)]
    pub per_pixel_2000: Vec<f64>,
}

/// CIELAB of an XYZ pixel with the D65 white point at Yn = 1.
#[must_use]
pub fn lab_d65(xyz: [f64; 3]) -> Lab {
    // D65 white of the CIE 1931 observer (x, y) = (0.31270, 0.32900), Y = 1.
    let white = Xyz {
        x: 0.3127 / 0.329,
        y: 1.0,
        z: (1.0 - 0.3127 - 0.329) / 0.329,
    };
    xyz_to_lab(
        Xyz {
            x: xyz[0].max(0.0),
            y: xyz[1].max(0.0),
            z: xyz[2].max(0.0),
        },
        white,
    )
}

/// ΔE statistics between `a` and the reference `b` (CIELAB, D65 white at Yn = 1).
///
/// # Panics
/// If the images differ in size.
#[must_use]
pub fn image_delta_e(a: &[[f64; 3]], b: &[[f64; 3]]) -> DeltaEStats {
    assert_eq!(a.len(), b.len(), "images of different sizes");
    let mut s = DeltaEStats::default();
    if a.is_empty() {
        return s;
    }
    let mut per = Vec::with_capacity(a.len());
    for (p, q) in a.iter().zip(b) {
        let (la, lb) = (lab_d65(*p), lab_d65(*q));
        let e76 = delta_e_76(la, lb);
        let e00 = delta_e_2000(la, lb);
        s.mean_76 += e76;
        s.max_76 = s.max_76.max(e76);
        s.mean_2000 += e00;
        s.max_2000 = s.max_2000.max(e00);
        per.push(e00);
    }
    s.mean_76 /= a.len() as f64;
    s.mean_2000 /= a.len() as f64;
    let mut sorted = per.clone();
    sorted.sort_by(f64::total_cmp);
    s.p99_2000 = sorted[((sorted.len() - 1) as f64 * 0.99).round() as usize];
    s.per_pixel_2000 = per;
    s
}

/// A heatmap of per-pixel values in [0, `max`] as RGBA8 (the magma-like ramp of
/// [`heat_colour`]).
#[must_use]
pub fn heatmap_rgba(values: &[f64], max: f64) -> Vec<u8> {
    let mut out = Vec::with_capacity(values.len() * 4);
    for v in values {
        let c = heat_colour((v / max.max(1e-300)).clamp(0.0, 1.0));
        out.extend(c);
        out.push(255);
    }
    out
}

/// A black–purple–orange–yellow ramp for t ∈ [0, 1], interpolating eight stops sampled from
/// matplotlib's "magma" colour map (van der Walt and Smith, CC0).
#[must_use]
pub fn heat_colour(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 8] = [
        [0.001, 0.000, 0.014],
        [0.114, 0.065, 0.277],
        [0.317, 0.071, 0.485],
        [0.513, 0.148, 0.508],
        [0.716, 0.215, 0.475],
        [0.904, 0.320, 0.388],
        [0.993, 0.556, 0.406],
        [0.987, 0.991, 0.750],
    ];
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let mut c = [0u8; 3];
    for k in 0..3 {
        c[k] = ((STOPS[i][k] * (1.0 - f) + STOPS[i + 1][k] * f) * 255.0 + 0.5) as u8;
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_round_trip_and_channel_names() {
        let dir = std::env::temp_dir().join(format!("waverad-film-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let px: Vec<[f64; 3]> = (0..12)
            .map(|i| [i as f64 * 0.5, 1.0 / (1.0 + i as f64), 3.25])
            .collect();
        let p = dir.join("a.exr");
        write_exr_xyz(&p, 4, 3, &px).unwrap();
        let (w, h, back) = read_exr_xyz(&p).unwrap();
        assert_eq!((w, h), (4, 3));
        for (a, b) in px.iter().zip(&back) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() <= 1e-7 * a[c].abs().max(1.0));
            }
        }
        assert_eq!(spectral_channel_name(550.0), "S0.550,000000nm");
        assert_eq!(spectral_channel_name(382.5), "S0.382,500000nm");
        let grid = WavelengthGrid::parse("400:700:100").unwrap();
        let spec: Vec<f64> = (0..12 * 4).map(|i| i as f64).collect();
        let ps = dir.join("s.exr");
        write_exr_spectral(&ps, 4, 3, grid, &spec, &px).unwrap();
        let img = exr::prelude::read_first_flat_layer_from_file(&ps).unwrap();
        let names: Vec<String> = img
            .layer_data
            .channel_data
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        assert!(names.contains(&"S0.600,000000nm".to_string()), "{names:?}");
        let c = img
            .layer_data
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == "S0.500,000000nm")
            .unwrap();
        let v: Vec<f32> = c.sample_data.values_as_f32().collect();
        assert_eq!(v[2], 9.0); // pixel 2, wavelength index 1
        assert!(read_exr_xyz(&dir.join("missing.exr")).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn tone_map_and_delta_e() {
        // D65 white at Y = 1 maps to sRGB white; half exposure darkens it.
        let white = [0.3127 / 0.329, 1.0, (1.0 - 0.3127 - 0.329) / 0.329];
        let t = ToneMap::default();
        let c = t.to_srgb(white);
        for v in c {
            assert!((v - 1.0).abs() < 2e-3, "{c:?}");
        }
        let dark = ToneMap {
            exposure_ev: -1.0,
            operator: ToneOperator::Clamp,
        }
        .to_srgb(white);
        assert!((dark[1] - srgb_encode(0.5)).abs() < 2e-3);
        // ΔE of identical images is zero; of white vs 18% grey it is the L* difference.
        let s = image_delta_e(&[white], &[white]);
        assert_eq!(s.mean_2000, 0.0);
        let grey = white.map(|v| v * 0.18);
        let s = image_delta_e(&[white], &[grey]);
        let l_grey = 116.0 * 0.18f64.cbrt() - 16.0;
        assert!((s.mean_76 - (100.0 - l_grey)).abs() < 1e-6, "{s:?}");
        assert_eq!(heat_colour(0.0), [0, 0, 4]);
    }
}
