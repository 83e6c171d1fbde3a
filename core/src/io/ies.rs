//! IESNA LM-63 photometric files: LM-63-1986 (no version line), 1991 (`IESNA91`), 1995
//! (`IESNA:LM-63-1995`), 2002 (`IESNA:LM-63-2002`) and 2019 (`IES:LM-63-2019`).
//!
//! # Layout
//! An optional version line; keyword lines (`[TEST] …`, `[MANUFAC] …`, any `[KEY] value`,
//! `[MORE]` continuing the previous one; a 1986 file has free text instead); a `TILT=` line
//! (`NONE`, `INCLUDE`, or a file name); with `TILT=INCLUDE` the tilt block (lamp-to-luminaire
//! geometry, pair count, angles, multipliers); then numbers separated by spaces, commas or line
//! breaks, in any layout: lamp count, lumens per lamp (−1: absolute photometry), candela
//! multiplier, vertical and horizontal angle counts, photometric type (1 = C, 2 = B, 3 = A),
//! units (1 = feet, 2 = metres), luminous opening width, length and height, ballast factor, the
//! ballast-lamp photometric factor (1986–1995; "future use" in 2002, "file generation type" in
//! 2019), input watts, the vertical angles, the horizontal angles, and the candela values plane
//! by plane (all vertical angles of the first horizontal angle, then the next).
//!
//! Only keyword lines may hold non-ASCII text: a line that is not UTF-8 is decoded as Latin-1
//! (Shift-JIS and other code pages come out garbled but every byte is kept in
//! [`Keyword::raw_value`]). Numbers must be ASCII. CR, LF and CRLF line ends are all accepted.
//!
//! # Multipliers
//! [`Ies::table`] holds the candela values as read times the candela multiplier, times the
//! ballast factor, times the ballast-lamp photometric factor for 1986–1995 files (that field
//! means nothing photometric in 2002 and 2019 files and is kept, unapplied, in
//! [`Ies::ballast_lamp_factor`]). Relative photometry (lumens per lamp > 0) is not rescaled: the
//! values are those of the rated lamps. Tilt is not folded into the table, because it depends on
//! how the luminaire is installed: see [`Ies::candela_at_tilt`].
//!
//! # Luminaire frame
//! All types share one frame: `+z` up, so a luminaire at rest aims at nadir `−z`; `+x` is the
//! photometric horizontal (H = 0°, V = 90° for types B and C, H = 0°, V = 0° for type A).
//! - Type C (planes through the vertical axis; V from nadir, H counter-clockwise seen from
//!   above, C0 = +x, C90 = +y): `dir = (sin V cos H, sin V sin H, −cos V)`.
//! - Type B (planes through the horizontal `y` axis, V = the plane's rotation about `y` from
//!   nadir towards `+x`, H within the plane, clockwise seen from above, i.e. towards `−y`;
//!   H = V = 0 is nadir): `dir = (cos H sin V, −sin H, −cos H cos V)`, `dΩ = cos H dH dV`.
//! - Type A (planes through the vertical axis; H = the plane's azimuth, clockwise seen from
//!   above; V = elevation, −90° = nadir): `dir = (cos V cos H, −cos V sin H, sin V)`,
//!   `dΩ = cos V dV dH`.
//!
//! # Symmetry and evaluation
//! [`Ies::expanded`] unfolds the lateral symmetry: type C to horizontal angles 0–360° (the 360°
//! plane included), types A and B to −90–90°. Vertical angles stay as read. [`Ies::candela`]
//! interpolates bilinearly in (V, H) degrees on that grid and is zero outside the tabulated
//! vertical range (and, for types A and B, outside the tabulated hemisphere).
//!
//! # Resource bounds
//! Before anything is allocated for them, the declared counts are checked against
//! [`Limits`]: vertical angles, tilt pairs and the candela table (vertical × horizontal values)
//! each at most `max_samples`, horizontal angles at most `max_columns`; and against the number
//! of tokens actually left in the file.

use std::path::{Path, PathBuf};

use glam::DVec3;

use super::Limits;
use crate::file::read_bytes;

/// Angles closer than this (degrees) are the same angle.
const ANGLE_EPS_DEG: f64 = 1e-6;

/// Longest token text quoted in an error message, in characters.
const MAX_TOKEN_CHARS: usize = 40;

/// Why an IES file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum IesError {
    /// The file could not be opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file has more lines than a web within the limits can need (see [`max_lines`]).
    #[error(
        "{}: {lines} lines, more than the {limit} an IES file within the limits can need (raise max_samples)",
        path.display()
    )]
    TooManyLines {
        /// The file.
        path: PathBuf,
        /// Its line count.
        lines: usize,
        /// The most lines allowed.
        limit: usize,
    },
    /// The file is larger than [`Limits::max_file_bytes`].
    #[error("{}: file is {len} bytes, more than the limit of {limit} bytes", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its length in bytes.
        len: u64,
        /// The limit in bytes.
        limit: u64,
    },
    /// A `TILT=<file>` file is missing or unreadable.
    #[error("{}: cannot read its TILT file {}: {source}", ies.display(), tilt.display())]
    TiltFile {
        /// The IES file naming the tilt file.
        ies: PathBuf,
        /// The tilt file, resolved against the IES file's directory.
        tilt: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// No `TILT=` line.
    #[error(
        "{}: no TILT= line (expected TILT=NONE, TILT=INCLUDE or TILT=<file> after the keyword lines)",
        path.display()
    )]
    MissingTilt {
        /// The file.
        path: PathBuf,
    },
    /// The file ends early.
    #[error("{}:{line}: file ends where {expected} was expected (truncated file?)", path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// 1-based last line of the file.
        line: usize,
        /// What was expected next.
        expected: String,
    },
    /// A token is not a number.
    #[error("{}:{line}: '{token}' is not a number (expected {expected})", path.display())]
    NotANumber {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The offending token (at most 40 characters of it).
        token: String,
        /// What was expected.
        expected: String,
    },
    /// A number is NaN or infinite.
    #[error("{}:{line}: '{token}' is not finite (expected {expected})", path.display())]
    NotFinite {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The offending token.
        token: String,
        /// What was expected.
        expected: String,
    },
    /// A count or code is not a whole number.
    #[error("{}:{line}: '{token}' is not a whole number (expected {expected})", path.display())]
    NotAnInteger {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The offending token.
        token: String,
        /// What was expected.
        expected: String,
    },
    /// A number is outside its allowed range or set.
    #[error("{}:{line}: '{token}' is out of range (expected {expected})", path.display())]
    OutOfRange {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The offending token.
        token: String,
        /// What was expected.
        expected: String,
    },
    /// A declared count exceeds the reader's [`Limits`]; nothing was allocated for it.
    #[error(
        "{}:{line}: declares {token} {what}, more than the limit of {limit} (Limits::{field})",
        path.display()
    )]
    TooMany {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The declared count, as written.
        token: String,
        /// What is counted.
        what: &'static str,
        /// The limit.
        limit: usize,
        /// The [`Limits`] field that sets it.
        field: &'static str,
    },
    /// The declared counts need more numbers than the file holds; nothing was allocated.
    #[error(
        "{}:{line}: the header declares {vertical} vertical and {horizontal} horizontal angles, \
         which need {needed} numbers after it, but only {remaining} remain (wrong counts or truncated file)",
        path.display()
    )]
    CountMismatch {
        /// The file.
        path: PathBuf,
        /// 1-based line of the horizontal angle count.
        line: usize,
        /// Declared vertical angles.
        vertical: usize,
        /// Declared horizontal angles.
        horizontal: usize,
        /// Numbers needed (angles and candela values).
        needed: usize,
        /// Tokens left in the file.
        remaining: usize,
    },
    /// A tilt block declares more pairs than the file holds.
    #[error(
        "{}:{line}: the tilt block declares {pairs} angle/multiplier pairs, which need {needed} numbers, \
         but only {remaining} remain (wrong count or truncated file)",
        path.display()
    )]
    TiltCountMismatch {
        /// The file holding the tilt block.
        path: PathBuf,
        /// 1-based line of the pair count.
        line: usize,
        /// Declared pairs.
        pairs: usize,
        /// Numbers needed.
        needed: usize,
        /// Tokens left.
        remaining: usize,
    },
    /// Angles do not strictly increase.
    #[error(
        "{}:{line}: {what} '{token}' is not greater than the previous angle {previous} \
         (expected strictly increasing angles; is the declared count right?)",
        path.display()
    )]
    NonMonotonic {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The offending angle, as written.
        token: String,
        /// The angle before it, degrees.
        previous: f64,
        /// Which list (`vertical angle`, `horizontal angle`, `tilt angle`).
        what: &'static str,
    },
    /// A candela value is negative.
    #[error("{}:{line}: candela value '{token}' is negative (expected a value ≥ 0)", path.display())]
    NegativeCandela {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The offending token.
        token: String,
    },
    /// The angle ranges do not describe a supported photometric web.
    #[error("{}:{line}: {message}", path.display())]
    UnsupportedAngles {
        /// The file.
        path: PathBuf,
        /// 1-based line of the offending angle.
        line: usize,
        /// What is wrong and what was expected.
        message: String,
    },
}

/// A recoverable oddity found while reading (the file was read anyway).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lint {
    /// 1-based line (of the IES file; a lint about a tilt file names that file in `message`).
    pub line: usize,
    /// What is odd and what was done about it.
    pub message: String,
}

impl std::fmt::Display for Lint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "line {}: {}", self.line, self.message)
    }
}

/// Which edition of LM-63 a file follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum IesVersion {
    /// LM-63-1986: no version line, free-text header.
    Lm63_1986,
    /// LM-63-1991: `IESNA91`.
    Lm63_1991,
    /// LM-63-1995: `IESNA:LM-63-1995`.
    Lm63_1995,
    /// LM-63-2002: `IESNA:LM-63-2002`.
    Lm63_2002,
    /// LM-63-2019: `IES:LM-63-2019`.
    Lm63_2019,
}

impl IesVersion {
    /// Whether the 12th header number is the ballast-lamp photometric factor (1986–1995) and
    /// so multiplies the candela values.
    #[must_use]
    pub fn has_ballast_lamp_factor(self) -> bool {
        matches!(self, Self::Lm63_1986 | Self::Lm63_1991 | Self::Lm63_1995)
    }
}

/// One header line: a `[KEY] value` keyword (with its `[MORE]` continuations) or free text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Keyword {
    /// The name between the brackets as written (`TEST`, `MANUFAC`, `_ABSOLUTELUMENS`, …);
    /// empty for a free-text line (every header line of a 1986 file).
    pub key: String,
    /// The text after `]`, trimmed; `[MORE]` continuations are appended after a `\n`.
    pub value: String,
    /// The bytes `value` was decoded from (UTF-8, else Latin-1), continuations joined by `\n`.
    pub raw_value: Vec<u8>,
    /// 1-based line where the keyword starts.
    pub line: usize,
}

/// How the lamp sits in the luminaire, which decides the lamp tilt angle a luminaire tilt
/// gives (LM-63 "lamp-to-luminaire geometry").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LampGeometry {
    /// 1: lamp vertical (base up or down) when the luminaire aims straight down; any tilt of
    /// the luminaire tilts the lamp by the same angle.
    Vertical,
    /// 2: lamp horizontal, and it stays horizontal when the luminaire tilts (tilt about the
    /// lamp axis).
    HorizontalStays,
    /// 3: lamp horizontal when the luminaire aims straight down, and it tilts with the
    /// luminaire (tilt in a plane containing the lamp axis).
    HorizontalTilts,
}

/// Candela multipliers against lamp tilt angle.
#[derive(Clone, Debug, PartialEq)]
pub struct TiltTable {
    /// Lamp-to-luminaire geometry.
    pub geometry: LampGeometry,
    /// Lamp tilt angles in degrees, strictly increasing.
    pub angles_deg: Vec<f64>,
    /// The multiplier at each angle (≥ 0).
    pub multipliers: Vec<f64>,
}

impl TiltTable {
    /// The multiplier at lamp tilt angle `tilt_deg`: linear between tabulated angles, the end
    /// value beyond them (NaN gives the first value).
    #[must_use]
    pub fn multiplier_at(&self, tilt_deg: f64) -> f64 {
        let a = &self.angles_deg;
        let m = &self.multipliers;
        if a.is_empty() || m.len() != a.len() {
            return 1.0;
        }
        if tilt_deg.is_nan() || tilt_deg <= a[0] {
            return m[0];
        }
        if tilt_deg >= a[a.len() - 1] {
            return m[m.len() - 1];
        }
        let k = a.partition_point(|&x| x <= tilt_deg).clamp(1, a.len() - 1);
        let (a0, a1) = (a[k - 1], a[k]);
        let t = if a1 > a0 {
            (tilt_deg - a0) / (a1 - a0)
        } else {
            0.0
        };
        m[k - 1] + t * (m[k] - m[k - 1])
    }
}

/// The `TILT=` setting.
#[derive(Clone, Debug, PartialEq)]
pub enum Tilt {
    /// `TILT=NONE`: output does not depend on tilt.
    None,
    /// `TILT=INCLUDE`: the table follows the `TILT=` line.
    Include(TiltTable),
    /// `TILT=<file>`: the table is in another file.
    File {
        /// The file as resolved against the IES file's directory.
        path: PathBuf,
        /// Its table.
        table: TiltTable,
    },
}

impl Tilt {
    /// The tilt table, if any.
    #[must_use]
    pub fn table(&self) -> Option<&TiltTable> {
        match self {
            Tilt::None => None,
            Tilt::Include(t) | Tilt::File { table: t, .. } => Some(t),
        }
    }
}

/// Photometric coordinate system.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PhotometricType {
    /// Type A (code 3): planes share the vertical axis, V is elevation (automotive).
    A,
    /// Type B (code 2): planes share a horizontal axis (floodlights).
    B,
    /// Type C (code 1): planes share the vertical axis, V from nadir (architectural).
    C,
}

/// Units of the luminous opening.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Units {
    /// Code 1.
    Feet,
    /// Code 2.
    Metres,
}

impl Units {
    /// Metres per unit.
    #[must_use]
    pub fn metres(self) -> f64 {
        match self {
            Units::Feet => 0.3048,
            Units::Metres => 1.0,
        }
    }
}

/// Luminous opening dimensions in the file's [`Units`] (LM-63 encodes shapes with signs:
/// negative width means round, and so on; the values are kept as written).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LuminousOpening {
    /// Width (along the luminaire's 90°–270° axis).
    pub width: f64,
    /// Length (along the 0°–180° axis).
    pub length: f64,
    /// Height.
    pub height: f64,
}

/// Lateral symmetry, from the horizontal angle range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Symmetry {
    /// Type C, one horizontal angle: the same in every plane.
    Axial,
    /// Type C, 0–90°: symmetric about the C0–C180 and C90–C270 planes.
    Quadrant,
    /// Type C, 0–180°: symmetric about the C0–C180 plane.
    Bilateral,
    /// Type C, 90–270°: symmetric about the C90–C270 plane.
    Bilateral90To270,
    /// No lateral symmetry: type C 0–360° (or more than 180°, the 360° plane supplied from
    /// 0°), types A and B −90–90°.
    Full,
    /// Types A and B, 0–90°: symmetric about H = 0.
    Lateral,
}

/// Candela values on a (horizontal × vertical) angle grid.
#[derive(Clone, Debug, PartialEq)]
pub struct CandelaTable {
    /// Horizontal angles in degrees, strictly increasing.
    pub horizontal_deg: Vec<f64>,
    /// Vertical angles in degrees, strictly increasing.
    pub vertical_deg: Vec<f64>,
    /// Candela, horizontal-major: `candela_cd[h * vertical_deg.len() + v]`.
    pub candela_cd: Vec<f64>,
}

impl CandelaTable {
    /// The value at horizontal index `h` and vertical index `v`.
    ///
    /// # Panics
    /// If either index is out of range.
    #[must_use]
    pub fn at(&self, h: usize, v: usize) -> f64 {
        assert!(h < self.horizontal_deg.len() && v < self.vertical_deg.len());
        self.candela_cd[h * self.vertical_deg.len() + v]
    }

    /// The values of horizontal plane `h`, in vertical order.
    ///
    /// # Panics
    /// If `h` is out of range.
    #[must_use]
    pub fn plane(&self, h: usize) -> &[f64] {
        let nv = self.vertical_deg.len();
        &self.candela_cd[h * nv..(h + 1) * nv]
    }

    /// Bilinear interpolation at (`h_deg`, `v_deg`); zero outside the grid.
    fn bilinear(&self, h_deg: f64, v_deg: f64) -> f64 {
        self.corners(h_deg, v_deg).map_or(0.0, |c| {
            c.iter()
                .map(|&(h, v, w)| w * self.candela_cd[h * self.vertical_deg.len() + v])
                .sum()
        })
    }

    /// The four (plane, vertical index, weight) corners of the bilinear interpolation at
    /// (`h_deg`, `v_deg`), or `None` outside the grid.
    fn corners(&self, h_deg: f64, v_deg: f64) -> Option<[(usize, usize, f64); 4]> {
        let (ih, th) = bracket(&self.horizontal_deg, h_deg)?;
        let (iv, tv) = bracket(&self.vertical_deg, v_deg)?;
        let ih1 = (ih + 1).min(self.horizontal_deg.len() - 1);
        let iv1 = (iv + 1).min(self.vertical_deg.len() - 1);
        Some([
            (ih, iv, (1.0 - th) * (1.0 - tv)),
            (ih, iv1, (1.0 - th) * tv),
            (ih1, iv, th * (1.0 - tv)),
            (ih1, iv1, th * tv),
        ])
    }
}

/// Index `i` and fraction `t` with `x ≈ grid[i] + t (grid[i+1] − grid[i])`, or `None` when `x`
/// is outside the grid (by more than [`ANGLE_EPS_DEG`]).
fn bracket(grid: &[f64], x: f64) -> Option<(usize, f64)> {
    let n = grid.len();
    if n == 0 || !(x >= grid[0] - ANGLE_EPS_DEG && x <= grid[n - 1] + ANGLE_EPS_DEG) {
        return None;
    }
    if n == 1 {
        return Some((0, 0.0));
    }
    let i = grid.partition_point(|&g| g <= x).clamp(1, n - 1) - 1;
    let w = grid[i + 1] - grid[i];
    let t = if w > 0.0 {
        ((x - grid[i]) / w).clamp(0.0, 1.0)
    } else {
        0.0
    };
    Some((i, t))
}

/// A photometric direction as angles, in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhotometricAngles {
    /// Horizontal angle H: type C in [0, 360), type A in (−180, 180], type B in [−90, 90].
    pub horizontal_deg: f64,
    /// Vertical angle V: type C in [0, 180], type A in [−90, 90], type B in (−180, 180].
    pub vertical_deg: f64,
}

/// A parsed LM-63 file.
#[derive(Clone, Debug, PartialEq)]
pub struct Ies {
    /// The edition.
    pub version: IesVersion,
    /// The version line as written (trimmed); `None` for a 1986 file.
    pub version_line: Option<String>,
    /// Keyword and free-text lines, in file order.
    pub keywords: Vec<Keyword>,
    /// The tilt setting.
    pub tilt: Tilt,
    /// Number of lamps.
    pub lamp_count: u32,
    /// Rated lumens per lamp; −1 marks absolute photometry.
    pub lumens_per_lamp: f64,
    /// Candela multiplier (applied in [`Ies::table`]).
    pub candela_multiplier: f64,
    /// Photometric type.
    pub photometric_type: PhotometricType,
    /// Units of [`Ies::luminous_opening`].
    pub units: Units,
    /// Luminous opening.
    pub luminous_opening: LuminousOpening,
    /// Ballast factor (applied in [`Ies::table`]).
    pub ballast_factor: f64,
    /// The 12th header number: the ballast-lamp photometric factor in 1986–1995 files
    /// (applied in [`Ies::table`]), "future use" in 2002 and "file generation type" in 2019
    /// (not applied).
    pub ballast_lamp_factor: f64,
    /// Input watts.
    pub input_watts: f64,
    /// Lateral symmetry.
    pub symmetry: Symmetry,
    /// The angle grids as read and the candela values as read times the multipliers (see the
    /// module documentation).
    pub table: CandelaTable,
    /// [`Ies::table`] unfolded by symmetry: type C over horizontal angles 0–360°, types A and B
    /// over −90–90°; vertical angles as read.
    pub expanded: CandelaTable,
}

impl Ies {
    /// The product of the multipliers applied to the values as read.
    #[must_use]
    pub fn applied_multiplier(&self) -> f64 {
        applied_multiplier(
            self.version,
            self.candela_multiplier,
            self.ballast_factor,
            self.ballast_lamp_factor,
        )
    }

    /// The first value of keyword `key` (compared without regard to ASCII case).
    #[must_use]
    pub fn keyword(&self, key: &str) -> Option<&str> {
        self.keywords
            .iter()
            .find(|k| !k.key.is_empty() && k.key.eq_ignore_ascii_case(key))
            .map(|k| k.value.as_str())
    }

    /// Declared luminous flux, lamps × lumens per lamp, in lm; `None` for absolute photometry
    /// (lumens per lamp ≤ 0, normally −1).
    #[must_use]
    pub fn declared_lumens(&self) -> Option<f64> {
        (self.lumens_per_lamp > 0.0).then(|| f64::from(self.lamp_count) * self.lumens_per_lamp)
    }

    /// The tilt multiplier at lamp tilt angle `lamp_tilt_deg` (1 for `TILT=NONE`). The lamp
    /// tilt angle follows from the luminaire's installed tilt and [`TiltTable::geometry`]; it is
    /// 0° for a luminaire at rest (aimed as photometered).
    #[must_use]
    pub fn tilt_factor(&self, lamp_tilt_deg: f64) -> f64 {
        self.tilt
            .table()
            .map_or(1.0, |t| t.multiplier_at(lamp_tilt_deg))
    }

    /// The luminaire-frame direction of photometric angles (degrees); see the module
    /// documentation for each type's frame. Unit length.
    #[must_use]
    pub fn direction(&self, angles: PhotometricAngles) -> DVec3 {
        let h = angles.horizontal_deg.to_radians();
        let v = angles.vertical_deg.to_radians();
        match self.photometric_type {
            PhotometricType::C => DVec3::new(v.sin() * h.cos(), v.sin() * h.sin(), -v.cos()),
            PhotometricType::B => DVec3::new(h.cos() * v.sin(), -h.sin(), -h.cos() * v.cos()),
            PhotometricType::A => DVec3::new(v.cos() * h.cos(), -v.cos() * h.sin(), v.sin()),
        }
    }

    /// The photometric angles of luminaire-frame direction `dir` (any length); `None` when
    /// `dir` is zero or not finite.
    #[must_use]
    pub fn angles(&self, dir: DVec3) -> Option<PhotometricAngles> {
        let len = dir.length();
        if !(len.is_finite() && len > 0.0) {
            return None;
        }
        let d = dir / len;
        let (h, v) = match self.photometric_type {
            PhotometricType::C => {
                let v = (-d.z).clamp(-1.0, 1.0).acos();
                let mut h = (d.y + 0.0).atan2(d.x + 0.0).to_degrees();
                if h < 0.0 {
                    h += 360.0;
                }
                if h >= 360.0 {
                    h -= 360.0;
                }
                (h, v.to_degrees())
            }
            // `0.0 - x` rather than `-x`, `x + 0.0` rather than `x`: no negative zeros, so
            // atan2 at a pole gives 0, on the tabulated side.
            PhotometricType::B => (
                (0.0 - d.y).clamp(-1.0, 1.0).asin().to_degrees(),
                d.x.atan2(0.0 - d.z).to_degrees(),
            ),
            PhotometricType::A => (
                (0.0 - d.y).atan2(d.x + 0.0).to_degrees(),
                d.z.clamp(-1.0, 1.0).asin().to_degrees(),
            ),
        };
        Some(PhotometricAngles {
            horizontal_deg: h,
            vertical_deg: v,
        })
    }

    /// Luminous intensity in cd towards luminaire-frame direction `dir` (any length) for the
    /// luminaire at rest: [`Ies::candela_at_tilt`] at lamp tilt 0°.
    #[must_use]
    pub fn candela(&self, dir: DVec3) -> f64 {
        self.candela_at_tilt(dir, 0.0)
    }

    /// Luminous intensity in cd towards `dir` with the lamp tilted by `lamp_tilt_deg`: the
    /// bilinear interpolation of [`Ies::expanded`] in (V, H) times
    /// [`Ies::tilt_factor`]`(lamp_tilt_deg)`. Zero outside the tabulated range and for a zero
    /// or non-finite `dir`. Allocates nothing.
    #[must_use]
    pub fn candela_at_tilt(&self, dir: DVec3, lamp_tilt_deg: f64) -> f64 {
        let Some(a) = self.angles(dir) else {
            return 0.0;
        };
        self.expanded.bilinear(a.horizontal_deg, a.vertical_deg) * self.tilt_factor(lamp_tilt_deg)
    }

    /// Total luminous flux in lm by the trapezoid rule used for `flux_trapz_lm` in the shared
    /// data's SUMMARY.tsv (data/tools/ies_summary.py), on [`Ies::table`] (so with the candela
    /// multiplier and ballast factors; the ballast-lamp factor is 1 in every file of that set)
    /// times the tilt factor at rest:
    /// - type C: per plane `∫ I d(−cos V)` by trapezoids; one plane → `2π` times it; else
    ///   trapezoids over H in radians times `360° / (H_last − H_first)`;
    /// - types A and B: per plane `∫ I cos V dV`, trapezoids over H, times
    ///   `180° / (H_last − H_first)` when that span is under 180°.
    ///
    /// For type B that rule weights by `cos V` where this module's type B frame has
    /// `dΩ = cos H dH dV`; [`Ies::flux_frame_lm`] integrates in the frame of [`Ies::candela`].
    #[must_use]
    pub fn flux_lm(&self) -> f64 {
        let t = &self.table;
        let nv = t.vertical_deg.len();
        let nh = t.horizontal_deg.len();
        let per_plane: Vec<f64> = (0..nh)
            .map(|h| {
                let row = t.plane(h);
                match self.photometric_type {
                    PhotometricType::C => {
                        trapezoid(row, nv, |i| -t.vertical_deg[i].to_radians().cos())
                    }
                    PhotometricType::A | PhotometricType::B => {
                        let w: Vec<f64> = (0..nv)
                            .map(|i| row[i] * t.vertical_deg[i].to_radians().cos())
                            .collect();
                        trapezoid(&w, nv, |i| t.vertical_deg[i].to_radians())
                    }
                }
            })
            .collect();
        let span = t.horizontal_deg[nh - 1] - t.horizontal_deg[0];
        let over_h = trapezoid(&per_plane, nh, |i| t.horizontal_deg[i].to_radians());
        let flux = match self.photometric_type {
            PhotometricType::C if nh == 1 => std::f64::consts::TAU * per_plane[0],
            PhotometricType::C => over_h * (360.0 / span),
            _ if span < 180.0 => over_h * (180.0 / span),
            _ => over_h,
        };
        flux * self.tilt_factor(0.0)
    }

    /// Total luminous flux in lm of [`Ies::candela`] (at rest): trapezoids on
    /// [`Ies::expanded`] with this module's solid-angle element (type C `d(−cos V) dH`, type A
    /// `cos V dV dH`, type B `cos H dH dV`). Equals [`Ies::flux_lm`] for types A and C with the
    /// standard angle ranges.
    #[must_use]
    pub fn flux_frame_lm(&self) -> f64 {
        let t = &self.expanded;
        let nv = t.vertical_deg.len();
        let nh = t.horizontal_deg.len();
        let rad_v = |i: usize| t.vertical_deg[i].to_radians();
        let rad_h = |i: usize| t.horizontal_deg[i].to_radians();
        let flux = match self.photometric_type {
            PhotometricType::C | PhotometricType::A => {
                let per_plane: Vec<f64> = (0..nh)
                    .map(|h| {
                        let row = t.plane(h);
                        if self.photometric_type == PhotometricType::C {
                            trapezoid(row, nv, |i| -rad_v(i).cos())
                        } else {
                            let w: Vec<f64> = (0..nv).map(|i| row[i] * rad_v(i).cos()).collect();
                            trapezoid(&w, nv, rad_v)
                        }
                    })
                    .collect();
                trapezoid(&per_plane, nh, rad_h)
            }
            PhotometricType::B => {
                let per_v: Vec<f64> = (0..nv)
                    .map(|v| {
                        let w: Vec<f64> = (0..nh).map(|h| t.at(h, v) * rad_h(h).cos()).collect();
                        trapezoid(&w, nh, rad_h)
                    })
                    .collect();
                trapezoid(&per_v, nv, rad_v)
            }
        };
        flux * self.tilt_factor(0.0)
    }

    /// How each plane of [`Ies::expanded`] is made from the planes of [`Ies::table`]: its
    /// `(table plane, weight)` terms, a copy or, for a 90°–270° file without a 180° plane,
    /// the interpolation between two. Found by unfolding an indicator of each table plane, so
    /// it is the unfolding [`read`] applied, whatever the symmetry.
    #[must_use]
    pub fn plane_sources(&self) -> Vec<Vec<(usize, f64)>> {
        let t = &self.table;
        let nh = t.horizontal_deg.len();
        let ne = self.expanded.horizontal_deg.len();
        let mut out = vec![Vec::new(); ne];
        let (v_lines, h_lines) = ([0usize], vec![0usize; nh]);
        let ctx = GridContext {
            path: Path::new(""),
            v_lines: &v_lines,
            h_lines: &h_lines,
        };
        for i in 0..nh {
            let probe = CandelaTable {
                horizontal_deg: t.horizontal_deg.clone(),
                vertical_deg: t.vertical_deg[..1].to_vec(),
                candela_cd: (0..nh).map(|j| if i == j { 1.0 } else { 0.0 }).collect(),
            };
            let mut lints = Vec::new();
            let unfolded = match self.photometric_type {
                PhotometricType::C => expand_c(&probe, &ctx, &mut lints),
                PhotometricType::A | PhotometricType::B => {
                    expand_ab(&probe, self.photometric_type, &ctx, &mut lints)
                }
            };
            // The angles unfolded when the file was read, so they unfold the same way here.
            let Ok((_, e)) = unfolded else { continue };
            for (p, &w) in e.candela_cd.iter().enumerate().take(ne) {
                if w != 0.0 {
                    out[p].push((i, w));
                }
            }
        }
        out
    }

    /// The weights of [`Ies::candela`] at rest, without the tilt factor, over the values of
    /// [`Ies::table`]: `candela(dir) = tilt_factor(0) · Σ w · table.candela_cd[k]` over the
    /// `(k, w)` written to `out` (cleared first; an index may appear more than once). `planes`
    /// is [`Ies::plane_sources`]. Nothing is written outside the tabulated range.
    pub fn table_weights(
        &self,
        planes: &[Vec<(usize, f64)>],
        dir: DVec3,
        out: &mut Vec<(usize, f64)>,
    ) {
        out.clear();
        let Some(a) = self.angles(dir) else {
            return;
        };
        let Some(corners) = self.expanded.corners(a.horizontal_deg, a.vertical_deg) else {
            return;
        };
        let nv = self.table.vertical_deg.len();
        for (p, v, w) in corners {
            if w == 0.0 {
                continue;
            }
            for &(i, m) in &planes[p] {
                out.push((i * nv + v, w * m));
            }
        }
    }
}

/// `∫ y dx` by trapezoids over the first `n` samples, `x(i)` the abscissae.
fn trapezoid(y: &[f64], n: usize, x: impl Fn(usize) -> f64) -> f64 {
    (1..n)
        .map(|i| 0.5 * (y[i] + y[i - 1]) * (x(i) - x(i - 1)))
        .sum()
}

fn applied_multiplier(version: IesVersion, candela: f64, ballast: f64, ballast_lamp: f64) -> f64 {
    let blf = if version.has_ballast_lamp_factor() {
        ballast_lamp
    } else {
        1.0
    };
    candela * ballast * blf
}

/// What an LM-63-2019 file written by [`write_lm63_2019`] holds.
#[derive(Clone, Debug, PartialEq)]
pub struct IesOut {
    /// `[KEY] value` header lines, in order (values without line breaks).
    pub keywords: Vec<(String, String)>,
    /// Photometric type.
    pub photometric_type: PhotometricType,
    /// Units of the luminous opening.
    pub units: Units,
    /// Luminous opening.
    pub luminous_opening: LuminousOpening,
    /// Input watts.
    pub input_watts: f64,
    /// Absolute candela values (one lamp, lumens −1, multipliers 1, `TILT=NONE`).
    pub table: CandelaTable,
}

impl IesOut {
    /// A file with `source`'s photometric type, units, luminous opening and input watts, and
    /// `table` and `keywords` in place of its own: what an export at the source's angles
    /// writes.
    #[must_use]
    pub fn like(source: &Ies, table: CandelaTable, keywords: Vec<(String, String)>) -> IesOut {
        IesOut {
            keywords,
            photometric_type: source.photometric_type,
            units: source.units,
            luminous_opening: source.luminous_opening,
            input_watts: source.input_watts,
            table,
        }
    }
}

/// Values per line in the angle and candela lists (LM-63 lines stay under 132 characters).
const PER_LINE: usize = 8;

/// An LM-63-2019 file with absolute photometry: version line, keywords (the four the
/// edition requires are added when absent), `TILT=NONE`, one lamp of −1 lm, candela
/// multiplier, ballast factor and file-generation type 1, then the angles and the candela
/// values plane by plane. [`parse`] reads it back to the same table (angles exactly; candela
/// values are rounded to 10⁻⁴ cd).
#[must_use]
pub fn write_lm63_2019(f: &IesOut) -> String {
    use std::fmt::Write;
    let mut s = String::from("IES:LM-63-2019\r\n");
    let mut keys: Vec<(String, String)> = f.keywords.clone();
    for k in ["TEST", "TESTLAB", "ISSUEDATE", "MANUFAC"] {
        if !keys.iter().any(|(key, _)| key.eq_ignore_ascii_case(k)) {
            keys.push((k.to_string(), "unknown".to_string()));
        }
    }
    for (k, v) in &keys {
        let v: String = v
            .chars()
            .map(|c| if c.is_control() { ' ' } else { c })
            .collect();
        // Lines stay under 132 characters: a long value goes on in [MORE] lines, split at
        // spaces where it has them.
        let mut key = format!("[{k}]");
        let mut rest = v.trim();
        loop {
            let room = 120 - key.len().min(60);
            let cut = if rest.chars().count() <= room {
                rest.len()
            } else {
                let hard = rest.char_indices().nth(room).map_or(rest.len(), |(i, _)| i);
                rest[..hard].rfind(' ').filter(|&i| i > 0).unwrap_or(hard)
            };
            let _ = write!(s, "{key} {}\r\n", rest[..cut].trim_end());
            rest = rest[cut..].trim_start();
            if rest.is_empty() {
                break;
            }
            key = "[MORE]".into();
        }
    }
    s.push_str("TILT=NONE\r\n");
    let t = &f.table;
    let code = match f.photometric_type {
        PhotometricType::C => 1,
        PhotometricType::B => 2,
        PhotometricType::A => 3,
    };
    let units = match f.units {
        Units::Feet => 1,
        Units::Metres => 2,
    };
    let o = f.luminous_opening;
    let _ = write!(
        s,
        "1 -1 1 {} {} {code} {units} {} {} {}\r\n1 1 {}\r\n",
        t.vertical_deg.len(),
        t.horizontal_deg.len(),
        o.width,
        o.length,
        o.height,
        f.input_watts
    );
    let list = |s: &mut String, v: &[f64]| {
        for chunk in v.chunks(PER_LINE) {
            let line: Vec<String> = chunk.iter().map(|x| format!("{x}")).collect();
            let _ = write!(s, "{}\r\n", line.join(" "));
        }
    };
    list(&mut s, &t.vertical_deg);
    list(&mut s, &t.horizontal_deg);
    for h in 0..t.horizontal_deg.len() {
        let plane: Vec<f64> = t.plane(h).iter().map(|v| (v * 1e4).round() / 1e4).collect();
        list(&mut s, &plane);
    }
    s
}

/// Reads an IES file: [`parse`] of its bytes (refusing a file over
/// [`Limits::max_file_bytes`] before reading it).
///
/// # Errors
/// [`IesError::Io`] when the file cannot be read; otherwise as [`parse`].
pub fn read(path: &Path, limits: &Limits) -> Result<(Ies, Vec<Lint>), IesError> {
    let bytes = read_bytes(path, limits).map_err(|source| IesError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&bytes, path, limits)
}

/// Splits into lines at LF, CRLF or a lone CR; `(1-based line, bytes without the end)`.
/// The most lines an IES (or tilt) file within `limits` can need: every candela value, angle
/// and tilt pair on its own line, and room for keywords. Counted before the lines are
/// indexed (24 bytes each), so a file of empty lines cannot take 24 times its size.
#[must_use]
pub fn max_lines(limits: &Limits) -> usize {
    limits
        .max_samples
        .saturating_mul(4)
        .saturating_add(limits.max_columns)
        .saturating_add(10_000)
}

/// The lines of `bytes`, or [`IesError::TooManyLines`].
fn lines_of<'a>(
    bytes: &'a [u8],
    path: &Path,
    limits: &Limits,
) -> Result<Vec<(usize, &'a [u8])>, IesError> {
    let breaks = bytes
        .iter()
        .filter(|b| **b == b'\n' || **b == b'\r')
        .count();
    let limit = max_lines(limits);
    if breaks > limit {
        return Err(IesError::TooManyLines {
            path: path.to_path_buf(),
            lines: breaks,
            limit,
        });
    }
    Ok(split_lines(bytes))
}

fn split_lines(bytes: &[u8]) -> Vec<(usize, &[u8])> {
    let mut lines = Vec::new();
    let mut start = 0;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'\n' => {
                lines.push((lines.len() + 1, &bytes[start..i]));
                start = i + 1;
            }
            b'\r' => {
                lines.push((lines.len() + 1, &bytes[start..i]));
                if bytes.get(i + 1) == Some(&b'\n') {
                    i += 1;
                }
                start = i + 1;
            }
            _ => {}
        }
        i += 1;
    }
    if start < bytes.len() {
        lines.push((lines.len() + 1, &bytes[start..]));
    }
    lines
}

/// UTF-8 if valid, else Latin-1 (each byte one char); `true` when it was not UTF-8.
fn decode(bytes: &[u8]) -> (String, bool) {
    match std::str::from_utf8(bytes) {
        Ok(s) => (s.to_owned(), false),
        Err(_) => (bytes.iter().map(|&b| char::from(b)).collect(), true),
    }
}

/// A token as quoted in messages: lossy, at most [`MAX_TOKEN_CHARS`] characters.
fn quote(tok: &[u8]) -> String {
    let s = String::from_utf8_lossy(tok);
    let mut out: String = s.chars().take(MAX_TOKEN_CHARS).collect();
    if s.chars().count() > MAX_TOKEN_CHARS {
        out.push('…');
    }
    out
}

/// A number token with its text and line.
#[derive(Clone, Copy)]
struct Num<'a> {
    value: f64,
    text: &'a [u8],
    line: usize,
}

/// Whitespace/comma separated tokens with their lines.
struct Cursor<'a> {
    path: &'a Path,
    toks: Vec<(&'a [u8], usize)>,
    pos: usize,
    end_line: usize,
}

impl<'a> Cursor<'a> {
    fn new(path: &'a Path, lines: &[(usize, &'a [u8])]) -> Self {
        let mut toks = Vec::new();
        for &(line, text) in lines {
            toks.extend(
                text.split(|&b| b.is_ascii_whitespace() || b == b',')
                    .filter(|t| !t.is_empty())
                    .map(|t| (t, line)),
            );
        }
        let end_line = lines.last().map_or(1, |l| l.0);
        Cursor {
            path,
            toks,
            pos: 0,
            end_line,
        }
    }

    fn remaining(&self) -> usize {
        self.toks.len() - self.pos
    }

    fn number(&mut self, expected: impl Fn() -> String) -> Result<Num<'a>, IesError> {
        let Some(&(text, line)) = self.toks.get(self.pos) else {
            return Err(IesError::Truncated {
                path: self.path.to_path_buf(),
                line: self.end_line,
                expected: expected(),
            });
        };
        self.pos += 1;
        let parsed = std::str::from_utf8(text)
            .ok()
            .and_then(|s| s.parse::<f64>().ok());
        match parsed {
            None => Err(IesError::NotANumber {
                path: self.path.to_path_buf(),
                line,
                token: quote(text),
                expected: expected(),
            }),
            Some(v) if !v.is_finite() => Err(IesError::NotFinite {
                path: self.path.to_path_buf(),
                line,
                token: quote(text),
                expected: expected(),
            }),
            Some(value) => Ok(Num { value, text, line }),
        }
    }

    /// A whole number in `[min, max]`; above `limit` (when given) gives [`IesError::TooMany`].
    fn integer(
        &mut self,
        expected: &str,
        min: f64,
        limit: Option<(usize, &'static str, &'static str)>,
    ) -> Result<(u64, Num<'a>), IesError> {
        let n = self.number(|| expected.to_owned())?;
        if n.value.fract() != 0.0 {
            return Err(self.err_int(n, expected));
        }
        if let Some((limit, what, field)) = limit
            && n.value > limit as f64
        {
            return Err(IesError::TooMany {
                path: self.path.to_path_buf(),
                line: n.line,
                token: quote(n.text),
                what,
                limit,
                field,
            });
        }
        if n.value < min || n.value > u32::MAX as f64 {
            return Err(self.out_of_range(n, expected));
        }
        Ok((n.value as u64, n))
    }

    fn err_int(&self, n: Num<'_>, expected: &str) -> IesError {
        IesError::NotAnInteger {
            path: self.path.to_path_buf(),
            line: n.line,
            token: quote(n.text),
            expected: expected.to_owned(),
        }
    }

    fn out_of_range(&self, n: Num<'_>, expected: &str) -> IesError {
        IesError::OutOfRange {
            path: self.path.to_path_buf(),
            line: n.line,
            token: quote(n.text),
            expected: expected.to_owned(),
        }
    }

    /// `n` angles, strictly increasing.
    fn angles(
        &mut self,
        n: usize,
        what: &'static str,
        lines: &mut Vec<usize>,
    ) -> Result<Vec<f64>, IesError> {
        let mut out = Vec::with_capacity(n);
        lines.clear();
        for i in 0..n {
            let a = self.number(|| format!("{what} {} of {n} (degrees)", i + 1))?;
            if let Some(&prev) = out.last()
                && a.value <= prev
            {
                return Err(IesError::NonMonotonic {
                    path: self.path.to_path_buf(),
                    line: a.line,
                    token: quote(a.text),
                    previous: prev,
                    what,
                });
            }
            out.push(a.value);
            lines.push(a.line);
        }
        Ok(out)
    }

    /// The tokens left, as a lint (or nothing).
    fn trailing_lint(&self, what: &str, file_note: &str) -> Option<Lint> {
        let (first, line) = *self.toks.get(self.pos)?;
        Some(Lint {
            line,
            message: format!(
                "{file_note}{} extra token(s) after the {what}, from '{}', ignored",
                self.remaining(),
                quote(first)
            ),
        })
    }
}

/// Parses a tilt block: geometry, pair count, angles, multipliers.
fn tilt_table(cur: &mut Cursor<'_>, limits: &Limits) -> Result<TiltTable, IesError> {
    let expected_geom = "lamp-to-luminaire geometry 1, 2 or 3";
    let (g, gnum) = cur.integer(expected_geom, 1.0, None)?;
    let geometry = match g {
        1 => LampGeometry::Vertical,
        2 => LampGeometry::HorizontalStays,
        3 => LampGeometry::HorizontalTilts,
        _ => return Err(cur.out_of_range(gnum, expected_geom)),
    };
    let (n, nnum) = cur.integer(
        "a number of tilt angle/multiplier pairs ≥ 1",
        1.0,
        Some((limits.max_samples, "tilt pairs", "max_samples")),
    )?;
    let n = n as usize;
    let needed = n.saturating_mul(2);
    if needed > cur.remaining() {
        return Err(IesError::TiltCountMismatch {
            path: cur.path.to_path_buf(),
            line: nnum.line,
            pairs: n,
            needed,
            remaining: cur.remaining(),
        });
    }
    let mut lines = Vec::new();
    let angles_deg = cur.angles(n, "tilt angle", &mut lines)?;
    let mut multipliers = Vec::with_capacity(n);
    for i in 0..n {
        let m = cur.number(|| format!("tilt multiplier {} of {n}", i + 1))?;
        if m.value < 0.0 {
            return Err(cur.out_of_range(m, "a tilt multiplier ≥ 0"));
        }
        multipliers.push(m.value);
    }
    Ok(TiltTable {
        geometry,
        angles_deg,
        multipliers,
    })
}

fn version_of(line: &str) -> Option<(IesVersion, bool)> {
    let u = line.to_ascii_uppercase();
    if !(u.starts_with("IESNA") || u.starts_with("IES:")) {
        return None;
    }
    let exact = match u.as_str() {
        "IESNA91" | "IESNA:LM-63-1991" => Some(IesVersion::Lm63_1991),
        "IESNA:LM-63-1995" => Some(IesVersion::Lm63_1995),
        "IESNA:LM-63-2002" => Some(IesVersion::Lm63_2002),
        "IES:LM-63-2019" => Some(IesVersion::Lm63_2019),
        _ => None,
    };
    if let Some(v) = exact {
        return Some((v, true));
    }
    let guess = if u.contains("2019") {
        IesVersion::Lm63_2019
    } else if u.contains("2002") || u.ends_with("02") {
        IesVersion::Lm63_2002
    } else if u.contains("1995") || u.ends_with("95") {
        IesVersion::Lm63_1995
    } else if u.contains("1991") || u.ends_with("91") {
        IesVersion::Lm63_1991
    } else {
        IesVersion::Lm63_2002
    };
    Some((guess, false))
}

/// Whether a (trimmed) header line is the `TILT=` line; returns the value after `=`.
fn tilt_value(line: &[u8]) -> Option<&[u8]> {
    let t = line.trim_ascii();
    if t.len() < 4 || !t[..4].eq_ignore_ascii_case(b"TILT") {
        return None;
    }
    let rest = t[4..].trim_ascii_start();
    rest.strip_prefix(b"=").map(<[u8]>::trim_ascii)
}

/// Parses LM-63 `bytes`; `path` names the file in errors and anchors a `TILT=<file>`
/// (resolved against `path`'s directory and read from disk).
///
/// # Errors
/// An [`IesError`] naming the file, line and token for anything that is not a readable
/// photometric web: missing `TILT=`, text or NaN/infinity where a number belongs, wrong or
/// over-limit counts, angles that do not increase, negative candela, unsupported angle
/// ranges, a truncated file, an unreadable tilt file. Never panics.
///
/// # Example
/// ```
/// use std::path::Path;
/// use waverad::io::{Limits, ies};
/// let text = "IESNA:LM-63-2002\n[TEST] t\n[MANUFAC] m\nTILT=NONE\n\
///             1 -1 1 3 1 1 2 0 0 0\n1 1 10\n0 45 90\n0\n100 80 10\n";
/// let (lum, lints) = ies::parse(text.as_bytes(), Path::new("demo.ies"), &Limits::default())?;
/// assert!(lints.is_empty());
/// assert_eq!(lum.symmetry, ies::Symmetry::Axial);
/// assert_eq!(lum.candela(glam::DVec3::NEG_Z), 100.0); // nadir
/// assert_eq!(lum.candela(glam::DVec3::Z), 0.0); // above the tabulated 0°–90°
/// # Ok::<(), ies::IesError>(())
/// ```
pub fn parse(bytes: &[u8], path: &Path, limits: &Limits) -> Result<(Ies, Vec<Lint>), IesError> {
    if bytes.len() as u64 > limits.max_file_bytes {
        return Err(IesError::TooLarge {
            path: path.to_path_buf(),
            len: bytes.len() as u64,
            limit: limits.max_file_bytes,
        });
    }
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let lines = lines_of(bytes, path, limits)?;
    let mut lints = Vec::new();

    // Version line.
    let first = lines.iter().position(|l| !l.1.trim_ascii().is_empty());
    let mut version = IesVersion::Lm63_1986;
    let mut version_line = None;
    let mut header_start = 0;
    if let Some(i) = first {
        let (line_no, text) = lines[i];
        let (s, _) = decode(text.trim_ascii());
        if let Some((v, exact)) = version_of(&s) {
            if !exact {
                lints.push(Lint {
                    line: line_no,
                    message: format!("non-standard version line '{s}', read as {v:?}"),
                });
            }
            version = v;
            version_line = Some(s);
            header_start = i + 1;
        }
    }

    // Keyword lines up to TILT=.
    let mut keywords: Vec<Keyword> = Vec::new();
    let mut tilt_at = None;
    let mut non_utf8 = Vec::new();
    for (idx, &(line_no, text)) in lines.iter().enumerate().skip(header_start) {
        if let Some(v) = tilt_value(text) {
            tilt_at = Some((idx, line_no, v));
            break;
        }
        let t = text.trim_ascii();
        if t.is_empty() {
            continue;
        }
        let (key, raw) = match t.strip_prefix(b"[").and_then(|r| {
            r.iter()
                .position(|&b| b == b']')
                .map(|e| (&r[..e], r[e + 1..].trim_ascii()))
        }) {
            Some((k, rest)) => (decode(k.trim_ascii()).0, rest),
            None => {
                if version != IesVersion::Lm63_1986 {
                    lints.push(Lint {
                        line: line_no,
                        message: "header line without a [KEYWORD]; kept as free text".into(),
                    });
                }
                (String::new(), t)
            }
        };
        let (value, latin1) = decode(raw);
        if latin1 {
            non_utf8.push(line_no);
        }
        if key.eq_ignore_ascii_case("MORE")
            && let Some(prev) = keywords.last_mut()
        {
            prev.value.push('\n');
            prev.value.push_str(&value);
            prev.raw_value.push(b'\n');
            prev.raw_value.extend_from_slice(raw);
            continue;
        }
        if key.eq_ignore_ascii_case("MORE") {
            lints.push(Lint {
                line: line_no,
                message: "[MORE] with no keyword before it; kept as a MORE keyword".into(),
            });
        }
        keywords.push(Keyword {
            key,
            value,
            raw_value: raw.to_vec(),
            line: line_no,
        });
    }
    if let Some(&l) = non_utf8.first() {
        lints.push(Lint {
            line: l,
            message: format!(
                "{} header line(s) are not UTF-8, decoded as Latin-1 (raw bytes kept in Keyword::raw_value)",
                non_utf8.len()
            ),
        });
    }
    let Some((tilt_idx, tilt_line, tilt_raw)) = tilt_at else {
        return Err(IesError::MissingTilt {
            path: path.to_path_buf(),
        });
    };
    if version != IesVersion::Lm63_1986 {
        for req in ["TEST", "MANUFAC"] {
            if !keywords.iter().any(|k| k.key.eq_ignore_ascii_case(req)) {
                lints.push(Lint {
                    line: tilt_line,
                    message: format!("required keyword [{req}] is missing"),
                });
            }
        }
    }

    // Tilt.
    let mut cur = Cursor::new(path, &lines[tilt_idx + 1..]);
    if cur.toks.is_empty() {
        cur.end_line = tilt_line;
    }
    let tilt = if tilt_raw.eq_ignore_ascii_case(b"NONE") {
        Tilt::None
    } else if tilt_raw.eq_ignore_ascii_case(b"INCLUDE") {
        Tilt::Include(tilt_table(&mut cur, limits)?)
    } else if tilt_raw.is_empty() {
        return Err(IesError::OutOfRange {
            path: path.to_path_buf(),
            line: tilt_line,
            token: "TILT=".into(),
            expected: "TILT=NONE, TILT=INCLUDE or TILT=<file>".into(),
        });
    } else {
        let (name, _) = decode(tilt_raw);
        let dir = path.parent().unwrap_or(Path::new(""));
        let tilt_path = dir.join(&name);
        let tbytes = read_bytes(&tilt_path, limits).map_err(|source| IesError::TiltFile {
            ies: path.to_path_buf(),
            tilt: tilt_path.clone(),
            source,
        })?;
        let tlines = lines_of(&tbytes, &tilt_path, limits)?;
        let mut tcur = Cursor::new(&tilt_path, &tlines);
        let table = tilt_table(&mut tcur, limits)?;
        if let Some(mut l) = tcur.trailing_lint(
            "tilt table",
            &format!("TILT file {}: ", tilt_path.display()),
        ) {
            l.line = tilt_line;
            lints.push(l);
        }
        Tilt::File {
            path: tilt_path,
            table,
        }
    };

    // The 13 header numbers.
    let (lamps, _) = cur.integer("a number of lamps ≥ 1", 1.0, None)?;
    let lumens = cur.number(|| "lumens per lamp (−1 for absolute photometry)".into())?;
    if lumens.value != -1.0 && lumens.value <= 0.0 {
        lints.push(Lint {
            line: lumens.line,
            message: format!(
                "lumens per lamp {} is neither −1 (absolute) nor positive; read as absolute",
                lumens.value
            ),
        });
    }
    let mult = cur.number(|| "candela multiplier".into())?;
    if mult.value < 0.0 {
        return Err(cur.out_of_range(mult, "a candela multiplier ≥ 0"));
    }
    let (nv, _) = cur.integer(
        "a number of vertical angles ≥ 1",
        1.0,
        Some((limits.max_samples, "vertical angles", "max_samples")),
    )?;
    let (nh, nh_n) = cur.integer(
        "a number of horizontal angles ≥ 1",
        1.0,
        Some((limits.max_columns, "horizontal angles", "max_columns")),
    )?;
    let (nv, nh) = (nv as usize, nh as usize);
    let expected_type = "photometric type 1 (C), 2 (B) or 3 (A)";
    let (ptype, ptype_n) = cur.integer(expected_type, 1.0, None)?;
    let photometric_type = match ptype {
        1 => PhotometricType::C,
        2 => PhotometricType::B,
        3 => PhotometricType::A,
        _ => return Err(cur.out_of_range(ptype_n, expected_type)),
    };
    let expected_units = "units type 1 (feet) or 2 (metres)";
    let (units, units_n) = cur.integer(expected_units, 1.0, None)?;
    let units = match units {
        1 => Units::Feet,
        2 => Units::Metres,
        _ => return Err(cur.out_of_range(units_n, expected_units)),
    };
    let width = cur.number(|| "luminous opening width".into())?.value;
    let length = cur.number(|| "luminous opening length".into())?.value;
    let height = cur.number(|| "luminous opening height".into())?.value;
    let bf = cur.number(|| "ballast factor".into())?;
    if bf.value < 0.0 {
        return Err(cur.out_of_range(bf, "a ballast factor ≥ 0"));
    }
    let blf = cur.number(|| "ballast-lamp photometric factor (future use)".into())?;
    if version.has_ballast_lamp_factor() && blf.value < 0.0 {
        return Err(cur.out_of_range(blf, "a ballast-lamp photometric factor ≥ 0"));
    }
    let watts = cur.number(|| "input watts".into())?.value;

    // Counts against limits and the tokens left, before allocating.
    let table_len = nv.checked_mul(nh).filter(|&n| n <= limits.max_samples);
    let Some(table_len) = table_len else {
        return Err(IesError::TooMany {
            path: path.to_path_buf(),
            line: nh_n.line,
            token: format!("{nv} × {nh}"),
            what: "candela values",
            limit: limits.max_samples,
            field: "max_samples",
        });
    };
    let needed = nv.saturating_add(nh).saturating_add(table_len);
    if needed > cur.remaining() {
        return Err(IesError::CountMismatch {
            path: path.to_path_buf(),
            line: nh_n.line,
            vertical: nv,
            horizontal: nh,
            needed,
            remaining: cur.remaining(),
        });
    }

    // Angles and candela values.
    let mut v_lines = Vec::new();
    let mut h_lines = Vec::new();
    let vertical_deg = cur.angles(nv, "vertical angle", &mut v_lines)?;
    let horizontal_deg = cur.angles(nh, "horizontal angle", &mut h_lines)?;
    let factor = applied_multiplier(version, mult.value, bf.value, blf.value);
    let mut candela_cd = Vec::with_capacity(table_len);
    for h in 0..nh {
        for v in 0..nv {
            let c = cur.number(|| {
                format!(
                    "candela value at H = {}°, V = {}°",
                    horizontal_deg[h], vertical_deg[v]
                )
            })?;
            if c.value < 0.0 {
                return Err(IesError::NegativeCandela {
                    path: path.to_path_buf(),
                    line: c.line,
                    token: quote(c.text),
                });
            }
            let cd = c.value * factor;
            if !cd.is_finite() {
                return Err(IesError::NotFinite {
                    path: path.to_path_buf(),
                    line: c.line,
                    token: quote(c.text),
                    expected: format!(
                        "a candela value whose product with the multiplier and ballast factors \
                         ({factor:e}) is finite"
                    ),
                });
            }
            candela_cd.push(cd);
        }
    }
    lints.extend(cur.trailing_lint("candela table", ""));
    if mult.value == 0.0 || bf.value == 0.0 {
        lints.push(Lint {
            line: mult.line,
            message: "a candela multiplier or ballast factor of 0 makes every value 0".into(),
        });
    }

    let table = CandelaTable {
        horizontal_deg,
        vertical_deg,
        candela_cd,
    };
    let ctx = GridContext {
        path,
        v_lines: &v_lines,
        h_lines: &h_lines,
    };
    let (symmetry, expanded) = match photometric_type {
        PhotometricType::C => expand_c(&table, &ctx, &mut lints)?,
        PhotometricType::A | PhotometricType::B => {
            expand_ab(&table, photometric_type, &ctx, &mut lints)?
        }
    };
    let ies = Ies {
        version,
        version_line,
        keywords,
        tilt,
        lamp_count: lamps as u32,
        lumens_per_lamp: lumens.value,
        candela_multiplier: mult.value,
        photometric_type,
        units,
        luminous_opening: LuminousOpening {
            width,
            length,
            height,
        },
        ballast_factor: bf.value,
        ballast_lamp_factor: blf.value,
        input_watts: watts,
        symmetry,
        table,
        expanded,
    };
    Ok((ies, lints))
}

/// Where the angles were read, for messages.
struct GridContext<'a> {
    path: &'a Path,
    v_lines: &'a [usize],
    h_lines: &'a [usize],
}

fn near(a: f64, b: f64) -> bool {
    (a - b).abs() < ANGLE_EPS_DEG
}

/// `table` with a plane at `h_deg` (inside its range, not already there) interpolated linearly
/// between its neighbours.
fn insert_plane(table: &CandelaTable, h_deg: f64) -> CandelaTable {
    let h = &table.horizontal_deg;
    let k = h.partition_point(|&a| a < h_deg).clamp(1, h.len() - 1);
    let t = (h_deg - h[k - 1]) / (h[k] - h[k - 1]);
    let mut out = table.clone();
    let plane: Vec<f64> = table
        .plane(k - 1)
        .iter()
        .zip(table.plane(k))
        .map(|(a, b)| a + t * (b - a))
        .collect();
    let nv = table.vertical_deg.len();
    out.horizontal_deg.insert(k, h_deg);
    out.candela_cd.splice(k * nv..k * nv, plane);
    out
}

/// Builds a table whose planes are `(angle, source plane)` pairs, sorted, duplicates dropped.
fn unfold(table: &CandelaTable, mut planes: Vec<(f64, usize)>) -> CandelaTable {
    planes.sort_by(|a, b| a.0.total_cmp(&b.0));
    planes.dedup_by(|b, a| near(a.0, b.0));
    let mut candela_cd = Vec::with_capacity(planes.len() * table.vertical_deg.len());
    for &(_, src) in &planes {
        candela_cd.extend_from_slice(table.plane(src));
    }
    CandelaTable {
        horizontal_deg: planes.iter().map(|p| p.0).collect(),
        vertical_deg: table.vertical_deg.clone(),
        candela_cd,
    }
}

fn expand_c(
    table: &CandelaTable,
    ctx: &GridContext<'_>,
    lints: &mut Vec<Lint>,
) -> Result<(Symmetry, CandelaTable), IesError> {
    let v = &table.vertical_deg;
    let h = &table.horizontal_deg;
    let (v0, v1) = (v[0], v[v.len() - 1]);
    if v1 > 180.0 + ANGLE_EPS_DEG {
        lints.push(Lint {
            line: ctx.v_lines[v.len() - 1],
            message: format!(
                "vertical angles run past 180° (to {v1}°); those beyond 180° are never reached"
            ),
        });
    }
    if v0 < -ANGLE_EPS_DEG {
        lints.push(Lint {
            line: ctx.v_lines[0],
            message: format!(
                "vertical angles start below 0° (at {v0}°); those below 0° are never reached"
            ),
        });
    }
    if !(near(v0, 0.0) || near(v0, 90.0)) || !(near(v1, 90.0) || near(v1, 180.0)) {
        lints.push(Lint {
            line: ctx.v_lines[0],
            message: format!(
                "type C vertical angles span {v0}°–{v1}° (LM-63-2002: from 0° or 90° to 90° or 180°); zero outside"
            ),
        });
    }
    let (h0, h1) = (h[0], h[h.len() - 1]);
    let idx: Vec<usize> = (0..h.len()).collect();
    let pairs = |f: &dyn Fn(f64) -> Vec<f64>| -> Vec<(f64, usize)> {
        idx.iter()
            .flat_map(|&i| f(h[i]).into_iter().map(move |a| (a, i)))
            .collect()
    };
    let unsupported = |line: usize, message: String| IesError::UnsupportedAngles {
        path: ctx.path.to_path_buf(),
        line,
        message,
    };
    if h.len() == 1 {
        if !near(h0, 0.0) {
            lints.push(Lint {
                line: ctx.h_lines[0],
                message: format!("the single horizontal angle is {h0}°, not 0°; read as axial"),
            });
        }
        return Ok((Symmetry::Axial, unfold(table, vec![(0.0, 0), (360.0, 0)])));
    }
    if near(h0, 90.0) {
        if !near(h1, 270.0) {
            return Err(unsupported(
                ctx.h_lines[h.len() - 1],
                format!(
                    "type C horizontal angles start at 90° but end at {h1}° (expected 270° for 90°–270° symmetry)"
                ),
            ));
        }
        // Mirroring about the 90°–270° plane maps 180° to 0° and 360°: without a 180° plane,
        // one is interpolated (as bilinear evaluation would) so the unfolded web is closed.
        let with_180 = (!h.iter().any(|&a| near(a, 180.0))).then(|| insert_plane(table, 180.0));
        let src = with_180.as_ref().unwrap_or(table);
        let planes: Vec<(f64, usize)> = src
            .horizontal_deg
            .iter()
            .enumerate()
            .flat_map(|(i, &a)| {
                let left = (a <= 180.0 + ANGLE_EPS_DEG).then_some((180.0 - a, i));
                let right = (a >= 180.0 - ANGLE_EPS_DEG).then_some((540.0 - a, i));
                std::iter::once((a, i)).chain(left).chain(right)
            })
            .collect();
        return Ok((Symmetry::Bilateral90To270, unfold(src, planes)));
    }
    if !near(h0, 0.0) {
        return Err(unsupported(
            ctx.h_lines[0],
            format!("type C horizontal angles start at {h0}° (expected 0°, or 90° for 90°–270°)"),
        ));
    }
    if near(h1, 90.0) {
        let planes = pairs(&|a| vec![a, 180.0 - a, 180.0 + a, 360.0 - a]);
        Ok((Symmetry::Quadrant, unfold(table, planes)))
    } else if near(h1, 180.0) {
        let planes = pairs(&|a| vec![a, 360.0 - a]);
        Ok((Symmetry::Bilateral, unfold(table, planes)))
    } else if near(h1, 360.0) {
        Ok((Symmetry::Full, unfold(table, pairs(&|a| vec![a]))))
    } else if h1 > 180.0 && h1 < 360.0 {
        lints.push(Lint {
            line: ctx.h_lines[h.len() - 1],
            message: format!(
                "horizontal angles end at {h1}°, without the 360° plane; the 0° plane is used for 360°"
            ),
        });
        let mut planes = pairs(&|a| vec![a]);
        planes.push((360.0, 0));
        Ok((Symmetry::Full, unfold(table, planes)))
    } else {
        Err(unsupported(
            ctx.h_lines[h.len() - 1],
            format!(
                "type C horizontal angles end at {h1}° (expected 0°, 90°, 180° or 360°, or 90°–270°)"
            ),
        ))
    }
}

fn expand_ab(
    table: &CandelaTable,
    ptype: PhotometricType,
    ctx: &GridContext<'_>,
    lints: &mut Vec<Lint>,
) -> Result<(Symmetry, CandelaTable), IesError> {
    let v = &table.vertical_deg;
    let h = &table.horizontal_deg;
    let (v0, v1) = (v[0], v[v.len() - 1]);
    let (h0, h1) = (h[0], h[h.len() - 1]);
    let name = if ptype == PhotometricType::A {
        "A"
    } else {
        "B"
    };
    if !(near(v0, -90.0) || near(v0, 0.0)) || !near(v1, 90.0) {
        lints.push(Lint {
            line: ctx.v_lines[0],
            message: format!(
                "type {name} vertical angles span {v0}°–{v1}° (LM-63-2002: from −90° or 0° to 90°); zero outside"
            ),
        });
    }
    if h.len() < 2 {
        return Err(IesError::UnsupportedAngles {
            path: ctx.path.to_path_buf(),
            line: ctx.h_lines[0],
            message: format!(
                "type {name} photometry needs at least two horizontal angles (0°–90° or −90°–90°)"
            ),
        });
    }
    if h0 > ANGLE_EPS_DEG {
        return Err(IesError::UnsupportedAngles {
            path: ctx.path.to_path_buf(),
            line: ctx.h_lines[0],
            message: format!(
                "type {name} horizontal angles start at {h0}° (expected −90°, or 0° for lateral symmetry)"
            ),
        });
    }
    let lateral = near(h0, 0.0);
    let ok_range = if lateral {
        near(h1, 90.0)
    } else {
        near(h0, -90.0) && near(h1, 90.0)
    };
    if !ok_range {
        lints.push(Lint {
            line: ctx.h_lines[h.len() - 1],
            message: format!(
                "type {name} horizontal angles span {h0}°–{h1}° (LM-63-2002: −90° or 0° to 90°); zero outside"
            ),
        });
    }
    let planes: Vec<(f64, usize)> = h
        .iter()
        .enumerate()
        .flat_map(|(i, &a)| {
            let mirror = lateral.then_some((-a, i));
            std::iter::once((a, i)).chain(mirror)
        })
        .collect();
    let symmetry = if lateral {
        Symmetry::Lateral
    } else {
        Symmetry::Full
    };
    Ok((symmetry, unfold(table, planes)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_of_empty_lines_is_refused_before_its_lines_are_indexed() {
        let lim = Limits {
            max_samples: 100,
            max_columns: 10,
            ..Limits::default()
        };
        let bytes = vec![b'\n'; max_lines(&lim) + 1];
        let e = parse(&bytes, Path::new("blank.ies"), &lim).unwrap_err();
        assert!(
            matches!(e, IesError::TooManyLines { lines, .. } if lines == max_lines(&lim) + 1),
            "{e}"
        );
        assert!(e.to_string().starts_with("blank.ies: "), "{e}");
    }
    use rand::{RngExt, SeedableRng};

    #[test]
    fn a_written_lm63_2019_file_reads_back_to_its_table() {
        let src = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../assets/luminaires/waverad_spot.ies"
        );
        let (ies, _) = read(Path::new(src), &Limits::default()).unwrap();
        let out = IesOut::like(
            &ies,
            ies.table.clone(),
            vec![
                ("TEST".into(), "round trip".into()),
                ("OTHER".into(), "line one\nline two".into()),
                ("LUMINAIRE".into(), "a long description ".repeat(20)),
            ],
        );
        let text = write_lm63_2019(&out);
        assert!(text.lines().all(|l| l.len() < 132));
        let (back, lint) = parse_str(&text).unwrap();
        assert_eq!(back.version, IesVersion::Lm63_2019);
        assert!(lint.is_empty(), "{lint:?}");
        assert_eq!(back.table.horizontal_deg, ies.table.horizontal_deg);
        assert_eq!(back.table.vertical_deg, ies.table.vertical_deg);
        for (a, b) in back.table.candela_cd.iter().zip(&ies.table.candela_cd) {
            assert!((a - b).abs() <= 5e-5 + 1e-12 * b.abs(), "{a} vs {b}");
        }
        assert_eq!(back.keyword("OTHER"), Some("line one line two"));
        // The long value comes back whole, its [MORE] lines joined by line breaks.
        let long = back.keyword("LUMINAIRE").unwrap().replace('\n', " ");
        assert_eq!(long, "a long description ".repeat(20).trim());
        assert!(back.keyword("ISSUEDATE").is_some() && back.keyword("TESTLAB").is_some());
        assert!((back.flux_lm() - ies.flux_lm()).abs() < 1e-6 * ies.flux_lm());
        assert_eq!(back.declared_lumens(), None, "absolute photometry");
    }

    fn parse_str(text: &str) -> Result<(Ies, Vec<Lint>), IesError> {
        parse(text.as_bytes(), Path::new("mem.ies"), &Limits::default())
    }

    /// A type C file from a function of (H, V) in degrees.
    fn type_c(h: &[f64], v: &[f64], f: impl Fn(f64, f64) -> f64) -> String {
        let mut s = format!(
            "IESNA:LM-63-2002\n[TEST] unit\n[MANUFAC] waverad\nTILT=NONE\n1 -1 1 {} {} 1 2 0 0 0\n1 1 10\n",
            v.len(),
            h.len()
        );
        let join = |xs: &[f64]| {
            xs.iter()
                .map(|x| format!("{x}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        s += &join(v);
        s += "\n";
        s += &join(h);
        s += "\n";
        for &hh in h {
            let row: Vec<f64> = v.iter().map(|&vv| f(hh, vv)).collect();
            s += &join(&row);
            s += "\n";
        }
        s
    }

    fn steps(a: f64, b: f64, d: f64) -> Vec<f64> {
        let n = ((b - a) / d).round() as usize;
        (0..=n).map(|i| a + d * i as f64).collect()
    }

    fn random_dir(rng: &mut impl rand::Rng) -> DVec3 {
        let z: f64 = rng.random_range(-1.0..1.0);
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    #[test]
    fn interpolation_reproduces_nodes_and_is_bilinear_between() {
        // Bilinear in (H, V) and independent of H at nadir (V = 0), as a real web must be.
        let v = [0.0, 10.0, 25.0, 60.0, 90.0];
        let h = [0.0, 30.0, 45.0, 90.0, 180.0, 270.0, 360.0];
        let f = |hh: f64, vv: f64| 100.0 + vv + 0.01 * hh * vv;
        let (ies, lints) = parse_str(&type_c(&h, &v, f)).unwrap();
        assert!(lints.is_empty(), "{lints:?}");
        assert_eq!(ies.symmetry, Symmetry::Full);
        for &hh in &h[..h.len() - 1] {
            for &vv in &v {
                let d = ies.direction(PhotometricAngles {
                    horizontal_deg: hh,
                    vertical_deg: vv,
                });
                let got = ies.candela(d);
                assert!((got - f(hh, vv)).abs() < 1e-6, "H {hh} V {vv}: {got}");
            }
        }
        // f is bilinear in (H, V), so interpolation is exact everywhere below the horizon,
        // and zero above it.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        for _ in 0..500 {
            let d = random_dir(&mut rng);
            let a = ies.angles(d).unwrap();
            let want = if a.vertical_deg <= 90.0 {
                f(a.horizontal_deg, a.vertical_deg)
            } else {
                0.0
            };
            assert!((ies.candela(d) - want).abs() < 1e-6 * want.max(1.0));
        }
    }

    #[test]
    fn symmetric_files_agree_with_their_full_expansion() {
        let v = steps(0.0, 180.0, 15.0);
        // Each generator has the symmetry its file declares.
        type Gen = fn(f64, f64) -> f64;
        let cases: [(Vec<f64>, Symmetry, Gen); 5] = [
            (vec![0.0], Symmetry::Axial, |_, v| 300.0 + v),
            (steps(0.0, 90.0, 15.0), Symmetry::Quadrant, |h, v| {
                300.0 + v + 100.0 * (2.0 * h.to_radians()).cos()
            }),
            (steps(0.0, 180.0, 15.0), Symmetry::Bilateral, |h, v| {
                300.0 + v + 100.0 * h.to_radians().cos()
            }),
            (
                steps(90.0, 270.0, 15.0),
                Symmetry::Bilateral90To270,
                |h, v| 300.0 + v + 100.0 * h.to_radians().sin(),
            ),
            (steps(0.0, 360.0, 15.0), Symmetry::Full, |h, v| {
                300.0 + v + 100.0 * h.to_radians().sin() + 50.0 * h.to_radians().cos()
            }),
        ];
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        for (h, sym, f) in cases {
            let (ies, _) = parse_str(&type_c(&h, &v, f)).unwrap();
            assert_eq!(ies.symmetry, sym);
            let e = &ies.expanded;
            assert!(near(e.horizontal_deg[0], 0.0));
            assert!(near(*e.horizontal_deg.last().unwrap(), 360.0));
            // Every expanded node equals the generator (which has the symmetry).
            for (i, &hh) in e.horizontal_deg.iter().enumerate() {
                for (j, &vv) in e.vertical_deg.iter().enumerate() {
                    assert!(
                        (e.at(i, j) - f(hh, vv)).abs() < 1e-9,
                        "{sym:?} H {hh} V {vv}"
                    );
                }
            }
            // Mirror images of random directions agree as the symmetry says.
            for _ in 0..300 {
                let d = random_dir(&mut rng);
                let c = ies.candela(d);
                let mirrors: Vec<DVec3> = match sym {
                    Symmetry::Axial => {
                        let r = d.truncate().length();
                        let p: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                        vec![DVec3::new(r * p.cos(), r * p.sin(), d.z)]
                    }
                    Symmetry::Quadrant => vec![
                        DVec3::new(-d.x, d.y, d.z),
                        DVec3::new(d.x, -d.y, d.z),
                        DVec3::new(-d.x, -d.y, d.z),
                    ],
                    Symmetry::Bilateral => vec![DVec3::new(d.x, -d.y, d.z)],
                    Symmetry::Bilateral90To270 => vec![DVec3::new(-d.x, d.y, d.z)],
                    _ => vec![],
                };
                for m in mirrors {
                    assert!((ies.candela(m) - c).abs() < 1e-9 * c.max(1.0), "{sym:?}");
                }
            }
            // The reference flux rule and the expanded-grid integral agree.
            assert!((ies.flux_lm() - ies.flux_frame_lm()).abs() < 1e-9 * ies.flux_lm());
        }
    }

    /// `table_weights` is `candela` as a linear map of the table, for every symmetry (the
    /// interpolated 180° plane of a 90°–270° file included) and for types A and B: seeded
    /// random values, random directions.
    #[test]
    fn table_weights_reproduce_candela_for_every_symmetry() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let cases: [(Vec<f64>, Vec<f64>, u32); 8] = [
            (vec![0.0], steps(0.0, 180.0, 10.0), 1),
            (steps(0.0, 90.0, 22.5), steps(0.0, 90.0, 10.0), 1),
            (steps(0.0, 180.0, 30.0), steps(0.0, 180.0, 5.0), 1),
            (vec![90.0, 150.0, 210.0, 270.0], steps(0.0, 180.0, 15.0), 1),
            (steps(0.0, 360.0, 45.0), steps(0.0, 180.0, 15.0), 1),
            (steps(0.0, 90.0, 15.0), steps(-90.0, 90.0, 15.0), 3),
            (steps(-90.0, 90.0, 30.0), steps(-90.0, 90.0, 10.0), 2),
            (steps(0.0, 90.0, 30.0), steps(-90.0, 90.0, 10.0), 2),
        ];
        for (h, v, ty) in cases {
            let values: Vec<f64> = (0..h.len() * v.len())
                .map(|_| rng.random_range(0.0..1000.0))
                .collect();
            let at = |hh: f64, vv: f64| {
                let i = h.iter().position(|&x| x == hh).unwrap();
                values[i * v.len() + v.iter().position(|&x| x == vv).unwrap()]
            };
            let text = type_c(&h, &v, at).replacen(" 1 2 0 0 0\n", &format!(" {ty} 2 0 0 0\n"), 1);
            let (ies, _) = parse_str(&text).unwrap();
            assert_eq!(ies.table.candela_cd, values);
            let planes = ies.plane_sources();
            let mut w = Vec::new();
            for _ in 0..2000 {
                let d = random_dir(&mut rng);
                ies.table_weights(&planes, d, &mut w);
                let linear: f64 = w.iter().map(|&(i, x)| x * values[i]).sum();
                let c = ies.candela(d);
                assert!(
                    (linear - c).abs() < 1e-9 * c.max(1.0),
                    "type {ty} {h:?}: {linear} vs {c}"
                );
            }
        }
    }

    #[test]
    fn bilateral_90_270_without_a_180_plane_is_closed() {
        let h = [90.0, 150.0, 210.0, 270.0];
        let v = steps(0.0, 90.0, 30.0);
        let f = |hh: f64, vv: f64| 100.0 + vv + hh;
        let (ies, _) = parse_str(&type_c(&h, &v, f)).unwrap();
        assert_eq!(ies.symmetry, Symmetry::Bilateral90To270);
        let e = &ies.expanded;
        assert_eq!(e.horizontal_deg.first(), Some(&0.0));
        assert_eq!(e.horizontal_deg.last(), Some(&360.0));
        // C0 mirrors C180, halfway between the 150° and 210° planes.
        let c0 = ies.candela(DVec3::new(1.0, 0.0, -1.0));
        assert!((c0 - f(180.0, 45.0)).abs() < 1e-9, "{c0}");
        assert!((ies.candela(DVec3::new(-1.0, 0.0, -1.0)) - c0).abs() < 1e-9);
    }

    #[test]
    fn axial_flux_is_exact_for_a_constant() {
        let (ies, _) = parse_str(&type_c(&[0.0], &steps(0.0, 180.0, 5.0), |_, _| 1000.0)).unwrap();
        let want = 4.0 * std::f64::consts::PI * 1000.0;
        assert!((ies.flux_lm() - want).abs() < 1e-9 * want);
        assert!((ies.candela(DVec3::new(0.3, -0.2, 0.9)) - 1000.0).abs() < 1e-9);
    }

    #[test]
    fn zero_outside_the_vertical_range() {
        let (ies, _) = parse_str(&type_c(&[0.0], &steps(0.0, 90.0, 10.0), |_, _| 50.0)).unwrap();
        assert_eq!(ies.candela(DVec3::Z), 0.0);
        assert_eq!(ies.candela(DVec3::new(1.0, 0.0, 0.01)), 0.0);
        assert_eq!(ies.candela(-DVec3::Z), 50.0);
        assert_eq!(ies.candela(DVec3::X), 50.0);
        assert_eq!(ies.candela(DVec3::ZERO), 0.0);
        assert_eq!(ies.candela(DVec3::splat(f64::NAN)), 0.0);
    }

    #[test]
    fn frames_round_trip_for_every_type() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        for (code, ty) in [
            (1, PhotometricType::C),
            (2, PhotometricType::B),
            (3, PhotometricType::A),
        ] {
            let text = format!(
                "IESNA:LM-63-2002\n[TEST] t\n[MANUFAC] m\nTILT=NONE\n1 -1 1 3 3 {code} 2 0 0 0 1 1 1\n\
                 {}\n-90 0 90\n1 2 3 4 5 6 7 8 9\n",
                if code == 1 { "0 90 180" } else { "-90 0 90" }
            );
            let text = if code == 1 {
                text.replace("-90 0 90\n1 2", "0 90 180\n1 2")
            } else {
                text
            };
            let (ies, _) = parse_str(&text).unwrap();
            assert_eq!(ies.photometric_type, ty);
            for _ in 0..200 {
                let d = random_dir(&mut rng);
                let a = ies.angles(d).unwrap();
                let back = ies.direction(a);
                assert!((back - d).length() < 1e-9, "{ty:?} {d} -> {a:?} -> {back}");
            }
        }
    }

    #[test]
    fn type_a_and_b_frames_follow_the_documented_axes() {
        let b = "IESNA:LM-63-2002\n[TEST] t\n[MANUFAC] m\nTILT=NONE\n1 -1 1 3 2 2 2 0 0 0 1 1 1\n\
                 -90 0 90\n0 90\n10 20 30 40 50 60\n";
        let (ies, _) = parse_str(b).unwrap();
        assert_eq!(ies.symmetry, Symmetry::Lateral);
        // H = V = 0 is nadir; V = 90 at H = 0 is +x; H = 90 is −y (and +y by symmetry).
        assert!((ies.candela(-DVec3::Z) - 20.0).abs() < 1e-9);
        assert!((ies.candela(DVec3::X) - 30.0).abs() < 1e-9);
        assert!((ies.candela(-DVec3::X) - 10.0).abs() < 1e-9);
        assert!((ies.candela(-DVec3::Y) - 50.0).abs() < 1e-9);
        assert!((ies.candela(DVec3::Y) - 50.0).abs() < 1e-9);
        assert_eq!(ies.candela(DVec3::Z), 0.0);
        let a = b.replace("1 3 2 2 2 0", "1 3 2 3 2 0");
        let (ies, _) = parse_str(&a).unwrap();
        assert_eq!(ies.photometric_type, PhotometricType::A);
        // Type A: V = −90 is nadir, H = V = 0 is +x, H = 90 (clockwise from above) is −y.
        assert!((ies.candela(-DVec3::Z) - 10.0).abs() < 1e-9);
        assert!((ies.candela(DVec3::X) - 20.0).abs() < 1e-9);
        assert!((ies.candela(DVec3::Z) - 30.0).abs() < 1e-9);
        assert!((ies.candela(-DVec3::Y) - 50.0).abs() < 1e-9);
        assert!((ies.candela(DVec3::Y) - 50.0).abs() < 1e-9);
        assert_eq!(ies.candela(-DVec3::X), 0.0);
    }

    #[test]
    fn frame_flux_matches_a_sphere_quadrature_of_candela() {
        // Smooth data on fine grids: the trapezoid flux and a direct quadrature of candela()
        // over the sphere agree closely, for each type's frame.
        let mut files = vec![type_c(
            &steps(0.0, 360.0, 5.0),
            &steps(0.0, 180.0, 2.5),
            |h, v| {
                200.0 + 150.0 * (v.to_radians() / 2.0).cos() * (1.0 + 0.3 * h.to_radians().sin())
            },
        )];
        for code in [2, 3] {
            let g = steps(-90.0, 90.0, 2.5);
            let mut s = format!(
                "IESNA:LM-63-2002\n[TEST] t\n[MANUFAC] m\nTILT=NONE\n1 -1 1 {n} {n} {code} 2 0 0 0 1 1 1\n",
                n = g.len()
            );
            let line = |xs: &[f64]| {
                xs.iter()
                    .map(|x| format!("{x}"))
                    .collect::<Vec<_>>()
                    .join(" ")
                    + "\n"
            };
            s += &line(&g);
            s += &line(&g);
            for &h in &g {
                let row: Vec<f64> = g
                    .iter()
                    .map(|&v| {
                        100.0 + 80.0 * h.to_radians().cos() * (0.5 + 0.5 * v.to_radians().sin())
                    })
                    .collect();
                s += &line(&row);
            }
            files.push(s);
        }
        for text in files {
            let (ies, _) = parse_str(&text).unwrap();
            let (nz, nphi) = (600, 1200);
            let mut sum = 0.0;
            for i in 0..nz {
                let z = -1.0 + (i as f64 + 0.5) * 2.0 / nz as f64;
                let r = (1.0 - z * z).sqrt();
                for j in 0..nphi {
                    let p = (j as f64 + 0.5) * std::f64::consts::TAU / nphi as f64;
                    sum += ies.candela(DVec3::new(r * p.cos(), r * p.sin(), z));
                }
            }
            let quad = sum * 4.0 * std::f64::consts::PI / (nz * nphi) as f64;
            let rel = (quad / ies.flux_frame_lm() - 1.0).abs();
            assert!(
                rel < 2e-3,
                "{:?}: {quad} vs {}",
                ies.photometric_type,
                ies.flux_frame_lm()
            );
        }
    }

    #[test]
    fn tilt_multiplier_interpolates_and_clamps() {
        let t = TiltTable {
            geometry: LampGeometry::Vertical,
            angles_deg: vec![0.0, 30.0, 90.0],
            multipliers: vec![0.8, 1.0, 0.4],
        };
        assert_eq!(t.multiplier_at(-5.0), 0.8);
        assert!((t.multiplier_at(15.0) - 0.9).abs() < 1e-12);
        assert!((t.multiplier_at(60.0) - 0.7).abs() < 1e-12);
        assert_eq!(t.multiplier_at(120.0), 0.4);
        assert_eq!(t.multiplier_at(f64::NAN), 0.8);
    }

    #[test]
    fn header_variants_and_keywords() {
        let text = "  IESNA:LM-63-1995\r\n[TEST] a\r\n[MANUFAC] b, c\r\n[MORE] d\r\nstray\r\n\
                    TILT = NONE\r\n1,1000,2,2,1,1,2,0,0,0,0.5,0.5,10\r\n0 90\r\n0\r\n10 20\r\n";
        let (ies, lints) = parse_str(text).unwrap();
        assert_eq!(ies.version, IesVersion::Lm63_1995);
        assert_eq!(ies.keyword("manufac"), Some("b, c\nd"));
        assert_eq!(ies.keywords.len(), 3);
        assert_eq!(ies.keywords[2].key, "");
        assert!(
            lints
                .iter()
                .any(|l| l.line == 5 && l.message.contains("free text"))
        );
        // 2 × 0.5 × 0.5 (1995: the ballast-lamp factor applies).
        assert_eq!(ies.table.candela_cd, vec![5.0, 10.0]);
        assert_eq!(ies.declared_lumens(), Some(1000.0));
        let v2002 = text.replace("LM-63-1995", "LM-63-2002");
        let (ies, _) = parse_str(&v2002).unwrap();
        assert_eq!(ies.table.candela_cd, vec![10.0, 20.0]);
    }

    #[test]
    fn latin1_keyword_lines_are_kept() {
        let mut bytes = b"IESNA:LM-63-2002\n[TEST] caf\xe9\n[MANUFAC] \x93\xfa\x96\x7b\n".to_vec();
        bytes.extend_from_slice(b"TILT=NONE\n1 -1 1 2 1 1 2 0 0 0 1 1 1\n0 90\n0\n1 1\n");
        let (ies, lints) = parse(&bytes, Path::new("x.ies"), &Limits::default()).unwrap();
        assert_eq!(ies.keyword("TEST"), Some("café"));
        assert_eq!(ies.keywords[1].raw_value, b"\x93\xfa\x96\x7b");
        assert!(lints.iter().any(|l| l.message.contains("Latin-1")));
    }

    #[test]
    fn errors_name_file_line_and_token() {
        let good = type_c(&[0.0, 90.0], &[0.0, 45.0, 90.0], |_, _| 10.0);
        let cases = [
            (good.replace("TILT=NONE", "NOTILT"), "no TILT= line"),
            (
                good.replace("\n0 45 90\n", "\n0 45 x90\n"),
                "mem.ies:7: 'x90' is not a number (expected vertical angle 3 of 3",
            ),
            (
                good.replace("\n0 45 90\n", "\n0 45 NaN\n"),
                "mem.ies:7: 'NaN' is not finite",
            ),
            (
                good.replace("\n0 45 90\n", "\n0 50 45\n"),
                "mem.ies:7: vertical angle '45' is not greater than the previous angle 50",
            ),
            (
                good.replacen("10 10 10", "10 -1 10", 1),
                "mem.ies:9: candela value '-1' is negative",
            ),
            (
                good.replace("1 -1 1 3 2 1 2", "1 -1 1 1e9 2 1 2"),
                "declares 1e9 vertical angles, more than the limit of 1000000",
            ),
            (
                good.replace("1 -1 1 3 2 1 2", "1 -1 1 30 2 1 2"),
                "declares 30 vertical and 2 horizontal angles, which need 92 numbers after it, but only 11 remain",
            ),
            (
                good.replace("1 -1 1 3 2 1 2", "1 -1 1 3 2 4 2"),
                "'4' is out of range (expected photometric type",
            ),
            (
                good.replace("1 -1 1 3 2 1 2", "1 -1 1 3.5 2 1 2"),
                "'3.5' is not a whole number",
            ),
            (
                good.replace("\n0 90\n", "\n0 120\n"),
                "mem.ies:8: type C horizontal angles end at 120°",
            ),
            (
                good[..good.find("1 1 10").unwrap()].to_owned(),
                "file ends where ballast factor was expected",
            ),
        ];
        for (text, want) in cases {
            let e = parse_str(&text).unwrap_err().to_string();
            assert!(e.contains(want), "{e}\n  does not contain\n{want}");
        }
    }

    #[test]
    fn no_input_panics() {
        // Seeded mutations of a valid file: truncations, byte flips, inserted tokens.
        let base = type_c(&steps(0.0, 90.0, 30.0), &steps(0.0, 180.0, 45.0), |h, v| {
            10.0 + h + v
        });
        let base = base.replace("TILT=NONE", "TILT=INCLUDE\n1 3\n0 45 90\n1 0.9 0.8");
        let mut rng = rand_pcg::Pcg64::seed_from_u64(99);
        let junk: [&[u8]; 8] = [b" ", b"\n", b"-", b"1e999", b"nan", b"\xff", b",", b"0"];
        for _ in 0..3000 {
            let mut b = base.as_bytes().to_vec();
            for _ in 0..rng.random_range(1..4) {
                let at = rng.random_range(0..=b.len());
                match rng.random_range(0..3) {
                    0 => b.truncate(at),
                    1 if at < b.len() => b[at] = rng.random_range(0..=255u8),
                    _ => {
                        let j = junk[rng.random_range(0..junk.len())];
                        b.splice(at..at, j.iter().copied());
                    }
                }
            }
            if let Ok((ies, _)) = parse(&b, Path::new("fuzz.ies"), &Limits::default()) {
                let d = random_dir(&mut rng);
                let c = ies.candela(d);
                assert!(c.is_finite() && c >= 0.0);
                let _ = ies.flux_lm();
                let _ = ies.flux_frame_lm();
            }
        }
    }
}
