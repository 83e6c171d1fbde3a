//! waverad's compressed asset format (`.wvr`). This build writes version 2 and reads 1 and 2;
//! `docs/FORMAT.md` is the full specification. Little-endian throughout.
//!
//! **Version 2** keeps the container below and adds header fields: `spaces` (each space's kind
//! and basis: directions over hemisphere or sphere triangles with the spherical Haar basis,
//! or wavelengths with a 1D wavelet basis; later bases and supports — vertices, a 1D angle —
//! are new values of these fields, not a new version), `codec` (`"zstd"`: the payload is a
//! zstd frame of the [`super::codec`] streams; absent: the version-1 payload below) with
//! `raw_payload_bytes`, and `quantisation_step` (values stored as integers times that step,
//! chosen from the error budget by [`super::codec::quantisation_step`]).
//!
//! **Version 1:**
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `WAVERAD\0` |
//! | 2 | format version (u16; this reader takes 1, refuses newer) |
//! | 2 | reserved (0) |
//! | 4 | header length H (u32) |
//! | H | header: UTF-8 JSON ([`Header`]: kind, wavelength grid, spectral basis, mode and level, directional domains and levels, thresholds and flags, validity scale, statistics, metadata with the source's name and CRC-32 and the tool version) |
//! | 8 | payload length P (u64) |
//! | P | the sparse coefficient tree (below) |
//! | 4 | CRC-32 (IEEE) of every preceding byte |
//!
//! Payload, outer space first. A directional node: `count: u32`, then per kept coefficient
//! `index: u32` (strictly increasing, below the space's coefficient count) and its inner node.
//! A spectrum: `count: u16`, then per kept coefficient `index: u16` (strictly increasing,
//! below the 1D transform's coefficient count) and `value: f32`. A monochrome leaf: `value:
//! f32`. So a kept spectral coefficient costs 6 bytes and a kept directional coefficient 8
//! (index and count) on top of its inner node. Values are stored as f32 (relative rounding
//! 6e-8, far below any compression error); reading then writing gives back the same bytes.
//!
//! Reading validates before trusting: the length and checksum of the whole file first, then
//! the header, then every count and index against the layout the header declares, so a
//! corrupt or truncated file is an error, never a panic, and nothing is allocated beyond what
//! the (already length-checked) file can hold.

use std::path::Path;
use std::sync::Arc;

use crate::file::Limits;
use crate::quantity::directional::{Compressed, QuantityKind, Settings, Stats};
use crate::quantity::phase_mu::MuPhase;
use crate::spectrum::WavelengthGrid;
use crate::spectrum::colour::SRGB_BASIS;
use crate::wavelet::Planner;
use crate::wavelet::dwt::{Mode, Plan};
use crate::wavelet::lifting::{SpaceBasis, VertexBasis, VertexSpace};
use crate::wavelet::line::LineSpace;
use crate::wavelet::nested::{Compressible, FlatTree, SparseSpectrum, SparseSphere};
use crate::wavelet::octa::Domain;
use crate::wavelet::sphere::SphereMesh;

/// The magic bytes.
pub const MAGIC: &[u8; 8] = b"WAVERAD\0";
/// The format version this build writes and the newest it reads.
pub const VERSION: u16 = 2;
/// The deepest subdivision level an asset may declare (a level-8 sphere has 524,288
/// triangles; deeper meshes are refused before they are built).
pub const MAX_ASSET_LEVEL: usize = 8;
/// Files larger than this are refused unless the caller raises [`Limits::max_file_bytes`]
/// (the size [`Limits::for_assets`] allows).
pub const DEFAULT_MAX_ASSET_BYTES: u64 = Limits::for_assets().max_file_bytes;

/// The 1D spectral transform of an asset.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SpectralBasis {
    /// Basis name.
    pub basis: String,
    /// Boundary mode.
    pub mode: Mode,
    /// Decomposition level.
    pub level: usize,
}

/// One directional space of an asset.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DirectionalSpace {
    /// Sphere or hemisphere.
    pub domain: Domain,
    /// Subdivision level.
    pub level: usize,
}

/// Where an asset came from.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Metadata {
    /// The source file or analytic specification.
    pub source: String,
    /// CRC-32 of the source file's bytes (or of the specification), hex.
    pub source_crc32: String,
    /// waverad version that wrote the asset.
    pub tool_version: String,
    /// The command line or settings that made it.
    pub settings: String,
}

/// What an asset holds, as its header's `kind` field spells it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AssetKind {
    /// One spectrum.
    Spectrum,
    /// An EDF (sphere).
    Edf,
    /// A reflectance over one direction (hemisphere).
    Reflectance,
    /// A BRDF (hemisphere × hemisphere).
    Brdf,
    /// A phase function (sphere × sphere).
    Phase,
}

impl AssetKind {
    /// The directional quantity, or `None` for a spectrum.
    #[must_use]
    pub fn quantity(self) -> Option<QuantityKind> {
        match self {
            AssetKind::Spectrum => None,
            AssetKind::Edf => Some(QuantityKind::Edf),
            AssetKind::Reflectance => Some(QuantityKind::Reflectance),
            AssetKind::Brdf => Some(QuantityKind::Brdf),
            AssetKind::Phase => Some(QuantityKind::Phase),
        }
    }

    /// The header's word for it.
    #[must_use]
    pub fn word(self) -> &'static str {
        match self {
            AssetKind::Spectrum => "spectrum",
            AssetKind::Edf => "edf",
            AssetKind::Reflectance => "reflectance",
            AssetKind::Brdf => "brdf",
            AssetKind::Phase => "phase",
        }
    }
}

impl From<QuantityKind> for AssetKind {
    fn from(k: QuantityKind) -> AssetKind {
        match k {
            QuantityKind::Edf => AssetKind::Edf,
            QuantityKind::Reflectance => AssetKind::Reflectance,
            QuantityKind::Brdf => AssetKind::Brdf,
            QuantityKind::Phase => AssetKind::Phase,
        }
    }
}

impl std::fmt::Display for AssetKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.word())
    }
}

/// The JSON header.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// What the asset holds.
    pub kind: AssetKind,
    /// The wavelength grid (None for monochrome).
    pub grid: Option<WavelengthGrid>,
    /// The spectral transform (None for monochrome).
    pub spectral: Option<SpectralBasis>,
    /// Directional spaces, outer first (empty for a spectrum).
    pub directional: Vec<DirectionalSpace>,
    /// Validity scale applied at evaluation.
    pub scale: f64,
    /// Compression settings (thresholds per space, adaptive, generic/global).
    pub settings: Option<Settings>,
    /// Statistics at compression time.
    pub stats: Option<Stats>,
    /// Provenance.
    pub metadata: Metadata,
    /// Each space's kind and basis, outer first, innermost (wavelength) last (version 2).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub spaces: Vec<SpaceDesc>,
    /// The payload codec: `"zstd"` (version 2 streams in a zstd frame) or absent (the
    /// version-1 payload).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub codec: Option<String>,
    /// Bytes of the payload once decompressed (with a codec).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw_payload_bytes: Option<u64>,
    /// Values are stored as integers times this step (absent: as f32).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quantisation_step: Option<f64>,
}

/// One space of an asset (version 2): what it is and which basis represents it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpaceDesc {
    /// `hemisphere`, `sphere` (directions) or `wavelength`.
    pub space: String,
    /// What the basis lives on: `triangles` (directions) or `samples` (wavelength).
    pub support: String,
    /// The basis: `haar` (orthonormal spherical Haar) or a 1D wavelet name.
    pub basis: String,
    /// Subdivision level (directions) or decomposition level (wavelength).
    pub level: usize,
    /// Boundary mode of a 1D basis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<Mode>,
}

/// The space descriptions of a directional asset.
fn space_descs(
    meshes: &[Arc<SphereMesh>],
    bases: &[SpaceBasis],
    plan: &Option<Arc<Plan>>,
) -> Vec<SpaceDesc> {
    let mut out: Vec<SpaceDesc> = meshes
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let b = bases.get(k).unwrap_or(&SpaceBasis::Haar);
            SpaceDesc {
                space: match m.domain {
                    Domain::Hemisphere => "hemisphere".into(),
                    Domain::Sphere => "sphere".into(),
                },
                support: if b.vertex().is_some() {
                    "vertices".into()
                } else {
                    "triangles".into()
                },
                basis: b.name().into(),
                level: b.vertex().map_or(m.level, |v| v.mesh.level()),
                mode: None,
            }
        })
        .collect();
    if let Some(p) = plan {
        out.push(if p.is_fixed() {
            SpaceDesc {
                space: "wavelength".into(),
                support: "atoms".into(),
                basis: p.basis_name().into(),
                level: 0,
                mode: None,
            }
        } else {
            SpaceDesc {
                space: "wavelength".into(),
                support: "samples".into(),
                basis: p.basis_name().into(),
                level: p.level(),
                mode: Some(p.mode()),
            }
        });
    }
    out
}

/// Why an asset could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum AssetError {
    /// I/O.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Not an asset, or damaged.
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// Written by a newer waverad.
    #[error(
        "{path}: format version {found} is newer than this waverad reads (up to {VERSION}); upgrade waverad"
    )]
    TooNew {
        /// The file.
        path: String,
        /// The version found.
        found: u16,
    },
}

/// A loaded asset.
#[derive(Clone, Debug)]
pub enum Asset {
    /// A spectral directional quantity.
    Spectral(Compressed<Vec<f64>>),
    /// A monochrome directional quantity.
    Mono(Compressed<f64>),
    /// A compressed spectrum.
    Spectrum(CompressedSpectrum),
    /// A μ-only spectral phase function (1D angular space × spectral space, DESIGN §3.3).
    PhaseMu(MuPhase),
}

/// A compressed spectrum.
#[derive(Clone, Debug)]
pub struct CompressedSpectrum {
    /// Its grid.
    pub grid: WavelengthGrid,
    /// Its transform.
    pub plan: Arc<Plan>,
    /// Kept coefficients.
    pub sparse: SparseSpectrum,
    /// Provenance and statistics.
    pub stats: Option<Stats>,
}

impl CompressedSpectrum {
    /// The reconstructed samples (clamped at zero).
    #[must_use]
    pub fn reconstruct(&self) -> Vec<f64> {
        let mut c = vec![0.0; self.plan.coeff_len()];
        for &(i, v) in &self.sparse.kept {
            c[i as usize] = v;
        }
        self.plan
            .synthesize(&c)
            .into_iter()
            .map(|v| v.max(0.0))
            .collect()
    }
}

/// Little-endian payload encoding of sparse nodes.
pub trait Encode: Sized {
    /// Appends the encoding.
    fn encode(&self, out: &mut Vec<u8>);
    /// Decodes one node; `lens` are the coefficient counts of the spaces from here inwards.
    ///
    /// # Errors
    /// A message naming what is out of range.
    fn decode(r: &mut Cursor<'_>, lens: &[usize]) -> Result<Self, String>;
}

/// A bounds-checked reader over the payload.
pub struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.bytes.len() - self.pos < n {
            return Err(format!(
                "payload ends at byte {} inside a record needing {n} more",
                self.pos
            ));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u16(&mut self) -> Result<u16, String> {
        Ok(u16::from_le_bytes(
            self.take(2)?.try_into().expect("2 bytes"),
        ))
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn f32(&mut self) -> Result<f32, String> {
        let v = f32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes"));
        if !v.is_finite() {
            return Err(format!(
                "non-finite coefficient at payload byte {}",
                self.pos - 4
            ));
        }
        Ok(v)
    }
    fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }
}

impl Encode for f64 {
    fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&(*self as f32).to_le_bytes());
    }
    fn decode(r: &mut Cursor<'_>, _lens: &[usize]) -> Result<Self, String> {
        Ok(r.f32()? as f64)
    }
}

impl Encode for SparseSpectrum {
    fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&(self.kept.len() as u16).to_le_bytes());
        for &(i, v) in &self.kept {
            out.extend_from_slice(&i.to_le_bytes());
            out.extend_from_slice(&(v as f32).to_le_bytes());
        }
    }
    fn decode(r: &mut Cursor<'_>, lens: &[usize]) -> Result<Self, String> {
        let len = lens[0];
        let n = r.u16()? as usize;
        if n > len || n * 6 > r.remaining() {
            return Err(format!(
                "spectrum declares {n} coefficients (at most {len}, and the payload holds {} more bytes)",
                r.remaining()
            ));
        }
        let start = r.pos;
        let block = r.take(6 * n)?;
        let mut kept = Vec::with_capacity(n);
        let mut next_min = 0usize;
        for (k, rec) in block.chunks_exact(6).enumerate() {
            let i = u16::from_le_bytes([rec[0], rec[1]]);
            let v = f32::from_le_bytes([rec[2], rec[3], rec[4], rec[5]]);
            if (i as usize) < next_min || i as usize >= len {
                return Err(format!(
                    "spectral coefficient index {i} out of order or range (count {len})"
                ));
            }
            if !v.is_finite() {
                return Err(format!(
                    "non-finite coefficient at payload byte {}",
                    start + 6 * k + 2
                ));
            }
            next_min = i as usize + 1;
            kept.push((i, v as f64));
        }
        Ok(SparseSpectrum { kept })
    }
}

impl<K: Encode> Encode for SparseSphere<K> {
    fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&(self.items.len() as u32).to_le_bytes());
        for (i, k) in &self.items {
            out.extend_from_slice(&i.to_le_bytes());
            k.encode(out);
        }
    }
    fn decode(r: &mut Cursor<'_>, lens: &[usize]) -> Result<Self, String> {
        let len = lens[0];
        let n = r.u32()? as usize;
        // Every item needs at least 4 index bytes and 2 bytes of inner node.
        if n > len || n.saturating_mul(6) > r.remaining() {
            return Err(format!(
                "directional node declares {n} coefficients (at most {len}, and the payload holds {} more bytes)",
                r.remaining()
            ));
        }
        let mut items = Vec::with_capacity(n);
        let mut last: Option<u32> = None;
        for _ in 0..n {
            let i = r.u32()?;
            if i as usize >= len || last.is_some_and(|l| i <= l) {
                return Err(format!(
                    "directional coefficient index {i} out of order or range (count {len})"
                ));
            }
            last = Some(i);
            items.push((i, K::decode(r, &lens[1..])?));
        }
        Ok(SparseSphere::from_items(len, items))
    }
}

/// Appends set `set` of space `depth` of a flat tree and everything inside it, in the payload
/// layout of the module doc (the same bytes as [`Encode`] of the nested form).
fn encode_flat(
    t: &FlatTree,
    spectral: bool,
    depth: usize,
    set: u32,
    out: &mut Vec<u8>,
    pairs: &mut Vec<(u16, f32)>,
) {
    let space = t.space(depth);
    out.extend_from_slice(&(space.kept_in(set) as u32).to_le_bytes());
    for (i, n) in space.iter(set) {
        out.extend_from_slice(&i.to_le_bytes());
        if depth + 1 < t.depth() {
            encode_flat(t, spectral, depth + 1, n, out, pairs);
        } else if spectral {
            // Strictly increasing indices (the module doc).
            t.leaf_sorted(n, pairs);
            out.extend_from_slice(&(pairs.len() as u16).to_le_bytes());
            for (i, v) in pairs.iter() {
                out.extend_from_slice(&i.to_le_bytes());
                out.extend_from_slice(&v.to_le_bytes());
            }
        } else {
            out.extend_from_slice(&t.leaf(n).1[0].to_le_bytes());
        }
    }
}

/// Decodes a directional payload straight into a flat tree: `lens` are the coefficient counts
/// of the directional spaces (outer first), `spectral_len` that of the 1D transform (None for
/// monochrome). Validates every count and index as the nested [`Encode::decode`] does, with
/// the same messages.
fn decode_flat(
    r: &mut Cursor<'_>,
    lens: &[usize],
    spectral_len: Option<usize>,
) -> Result<FlatTree, String> {
    let mut t = FlatTree::with_spaces(lens);
    // Every leaf value takes at least 4 payload bytes: an upper bound, within the file size.
    t.reserve_leaf_values(r.remaining() / if spectral_len.is_some() { 6 } else { 4 });
    decode_flat_node(r, &mut t, lens, 0, spectral_len)?;
    Ok(t)
}

fn decode_flat_node(
    r: &mut Cursor<'_>,
    t: &mut FlatTree,
    lens: &[usize],
    depth: usize,
    spectral_len: Option<usize>,
) -> Result<(), String> {
    let len = lens[depth];
    let n = r.u32()? as usize;
    // Every item needs at least 4 index bytes and 2 bytes of inner node.
    if n > len || n.saturating_mul(6) > r.remaining() {
        return Err(format!(
            "directional node declares {n} coefficients (at most {len}, and the payload holds {} more bytes)",
            r.remaining()
        ));
    }
    let set = t.open_set(depth);
    let mut last: Option<u32> = None;
    for _ in 0..n {
        let i = r.u32()?;
        if i as usize >= len || last.is_some_and(|l| i <= l) {
            return Err(format!(
                "directional coefficient index {i} out of order or range (count {len})"
            ));
        }
        last = Some(i);
        t.mark(depth, set, i);
        if depth + 1 < lens.len() {
            decode_flat_node(r, t, lens, depth + 1, spectral_len)?;
        } else {
            match spectral_len {
                Some(len) => decode_flat_spectrum(r, t, len)?,
                None => {
                    let v = r.f32()?;
                    t.push_leaf([(0, f64::from(v))]);
                }
            }
        }
    }
    t.close_set(depth, set);
    Ok(())
}

/// One sparse spectrum into a flat tree's leaves: the records are checked in one branch-free
/// pass and copied in a second; only a bad record sends it to the exact error message of
/// [`SparseSpectrum::decode`].
fn decode_flat_spectrum(r: &mut Cursor<'_>, t: &mut FlatTree, len: usize) -> Result<(), String> {
    let start = r.pos;
    let n = r.u16()? as usize;
    if n > len || n * 6 > r.remaining() {
        return Err(format!(
            "spectrum declares {n} coefficients (at most {len}, and the payload holds {} more bytes)",
            r.remaining()
        ));
    }
    let block = r.take(6 * n)?;
    let record = |rec: &[u8]| {
        (
            u16::from_le_bytes([rec[0], rec[1]]),
            f32::from_le_bytes([rec[2], rec[3], rec[4], rec[5]]),
        )
    };
    let mut ok = true;
    let mut next_min = 0usize;
    for rec in block.chunks_exact(6) {
        let (i, v) = record(rec);
        ok &= (i as usize >= next_min) & ((i as usize) < len) & v.is_finite();
        next_min = i as usize + 1;
    }
    if !ok {
        // The nested decoder names the first bad record.
        let mut again = Cursor {
            bytes: r.bytes,
            pos: start,
        };
        return SparseSpectrum::decode(&mut again, &[len]).map(|_| ());
    }
    t.push_leaf(block.chunks_exact(6).map(|rec| {
        let (i, v) = record(rec);
        (i, f64::from(v))
    }));
    Ok(())
}

/// CRC-32 of bytes, as lowercase hex.
#[must_use]
pub fn crc32_hex(bytes: &[u8]) -> String {
    format!("{:08x}", crc32fast::hash(bytes))
}

fn assemble(header: &Header, payload: &[u8]) -> Vec<u8> {
    assemble_version(header, payload, VERSION)
}

fn assemble_version(header: &Header, payload: &[u8], version: u16) -> Vec<u8> {
    let h = serde_json::to_vec(header).expect("header serialises");
    let mut out = Vec::with_capacity(24 + h.len() + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&(h.len() as u32).to_le_bytes());
    out.extend_from_slice(&h);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

fn spectral_basis(plan: &Option<Arc<Plan>>) -> Option<SpectralBasis> {
    plan.as_ref().map(|p| SpectralBasis {
        basis: p.basis_name().into(),
        mode: p.mode(),
        level: p.level(),
    })
}

/// Encodes a directional quantity.
#[must_use]
pub fn encode_directional<S>(
    c: &Compressed<S>,
    grid: Option<WavelengthGrid>,
    metadata: Metadata,
) -> Vec<u8>
where
    S: Compressible,
    S::Sparse: Encode,
{
    let header = directional_header(c, grid, metadata, true);
    encode_v2(&c.root, c.plan.is_some(), header)
}

/// The header of a directional asset; `v2` adds the space descriptions and the codec (the
/// payload fields are filled in by the writer).
fn directional_header<S: Compressible>(
    c: &Compressed<S>,
    grid: Option<WavelengthGrid>,
    metadata: Metadata,
    v2: bool,
) -> Header {
    Header {
        kind: c.kind.into(),
        grid,
        spectral: spectral_basis(&c.plan),
        directional: c
            .meshes
            .iter()
            .map(|m| DirectionalSpace {
                domain: m.domain,
                level: m.level,
            })
            .collect(),
        scale: c.scale,
        settings: Some(c.settings.clone()),
        stats: Some(c.stats.clone()),
        metadata,
        spaces: if v2 {
            space_descs(&c.meshes, &c.bases, &c.plan)
        } else {
            Vec::new()
        },
        codec: v2.then(|| "zstd".into()),
        raw_payload_bytes: None,
        quantisation_step: None,
    }
}

/// zstd level of the payload (a good ratio at well over 100 MB/s of encoding).
const ZSTD_LEVEL: i32 = 9;

/// The version-2 container of a flat tree: quantised to the error budget recorded in the
/// statistics (or at the step the statistics already carry, so that reading and writing
/// again gives the same bytes), streams in a zstd frame.
fn encode_v2(root: &FlatTree, spectral: bool, mut header: Header) -> Vec<u8> {
    let step = header.stats.as_ref().and_then(|st| {
        st.quantisation_step
            .or_else(|| super::codec::quantisation_step(root, st.e_l2_percent))
    });
    if let Some(st) = header.stats.as_mut() {
        st.quantisation_step = step;
    }
    let raw = super::codec::encode(root, spectral, step);
    let packed = zstd::bulk::compress(&raw, ZSTD_LEVEL).expect("zstd compresses in memory");
    header.raw_payload_bytes = Some(raw.len() as u64);
    header.quantisation_step = step;
    assemble(&header, &packed)
}

/// Encodes a directional quantity in the version-1 layout (uncompressed f32 payload; what
/// version-1 readers take). Kept for compatibility and its tests.
#[must_use]
pub fn encode_directional_v1<S>(
    c: &Compressed<S>,
    grid: Option<WavelengthGrid>,
    metadata: Metadata,
) -> Vec<u8>
where
    S: Compressible,
    S::Sparse: Encode,
{
    let header = directional_header(c, grid, metadata, false);
    let mut payload = Vec::with_capacity(c.stats.bytes + 64);
    encode_flat(
        &c.root,
        c.plan.is_some(),
        0,
        0,
        &mut payload,
        &mut Vec::new(),
    );
    assemble_version(&header, &payload, 1)
}

/// Encodes a compressed spectrum.
#[must_use]
pub fn encode_spectrum(s: &CompressedSpectrum, metadata: Metadata) -> Vec<u8> {
    let header = Header {
        kind: AssetKind::Spectrum,
        grid: Some(s.grid),
        spectral: spectral_basis(&Some(s.plan.clone())),
        directional: Vec::new(),
        scale: 1.0,
        settings: None,
        stats: s.stats.clone(),
        metadata,
        spaces: space_descs(&[], &[], &Some(s.plan.clone())),
        codec: None,
        raw_payload_bytes: None,
        quantisation_step: None,
    };
    let mut payload = Vec::new();
    s.sparse.encode(&mut payload);
    assemble(&header, &payload)
}

/// The space description of a μ-only phase function's angular space: `space: angle`,
/// `support: weighted-cells` (hᵢ = p̄ᵢ√ΔΩᵢ transformed) or `cells` (p̄ᵢ), the 1D basis and
/// mode, and the angular level J (2^J cells; the plan decomposes to its deepest level).
fn angle_desc(space: &LineSpace) -> SpaceDesc {
    SpaceDesc {
        space: "angle".into(),
        support: if space.is_weighted() {
            "weighted-cells".into()
        } else {
            "cells".into()
        },
        basis: space.plan().basis_name().into(),
        level: space.level(),
        mode: Some(space.plan().mode()),
    }
}

/// Encodes a μ-only phase function (kind `phase`, no `directional` spaces, `spaces` an
/// `angle` space then the wavelength space; version-2 payload).
#[must_use]
pub fn encode_phase_mu(c: &MuPhase, metadata: Metadata) -> Vec<u8> {
    let plan = Some(c.plan.clone());
    let mut spaces = vec![angle_desc(&c.space)];
    spaces.extend(space_descs(&[], &[], &plan));
    let header = Header {
        kind: AssetKind::Phase,
        grid: Some(c.grid),
        spectral: spectral_basis(&plan),
        directional: Vec::new(),
        scale: 1.0,
        settings: Some(c.settings.clone()),
        stats: Some(c.stats.clone()),
        metadata,
        spaces,
        codec: Some("zstd".into()),
        raw_payload_bytes: None,
        quantisation_step: None,
    };
    encode_v2(&c.root, true, header)
}

/// Splits and validates the container; returns the header and the payload.
///
/// # Errors
/// Wrong magic, newer version, lengths that do not match the file, checksum mismatch, a
/// header that is not valid JSON of the expected fields.
pub fn parse_container<'a>(bytes: &'a [u8], path: &str) -> Result<(Header, &'a [u8]), AssetError> {
    let bad = |m: String| AssetError::Invalid {
        path: path.into(),
        message: m,
    };
    if bytes.len() < 28 {
        return Err(bad(format!(
            "{} bytes is too short for a waverad asset (at least 28)",
            bytes.len()
        )));
    }
    if &bytes[..8] != MAGIC {
        return Err(bad(
            "not a waverad asset (magic bytes are not WAVERAD\\0)".into()
        ));
    }
    let version = u16::from_le_bytes([bytes[8], bytes[9]]);
    if version > VERSION {
        return Err(AssetError::TooNew {
            path: path.into(),
            found: version,
        });
    }
    if version == 0 {
        return Err(bad("format version 0 is not valid".into()));
    }
    let body = &bytes[..bytes.len() - 4];
    let stored = u32::from_le_bytes(bytes[bytes.len() - 4..].try_into().expect("4 bytes"));
    let h_len = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes")) as usize;
    if 16 + h_len + 8 > body.len() {
        return Err(bad(format!(
            "header length {h_len} runs past the end of the file ({} bytes)",
            bytes.len()
        )));
    }
    let p_len = u64::from_le_bytes(bytes[16 + h_len..24 + h_len].try_into().expect("8 bytes"));
    let p_start = 24 + h_len;
    if p_len != (body.len() - p_start) as u64 {
        return Err(bad(format!(
            "payload length {p_len} does not match the file: {} bytes remain before the checksum (truncated or padded file)",
            body.len() - p_start
        )));
    }
    let crc = crc32fast::hash(body);
    if crc != stored {
        return Err(bad(format!(
            "checksum mismatch (stored {stored:08x}, computed {crc:08x}): the file is damaged"
        )));
    }
    let header: Header =
        serde_json::from_slice(&bytes[16..16 + h_len]).map_err(|e| bad(format!("header: {e}")))?;
    Ok((header, &body[p_start..]))
}

fn plan_of(header: &Header, path: &str) -> Result<Option<Arc<Plan>>, AssetError> {
    let bad = |m: String| AssetError::Invalid {
        path: path.into(),
        message: m,
    };
    match (&header.grid, &header.spectral) {
        (Some(g), Some(s)) => {
            if g.len == 0
                || g.len > 1 << 16
                || g.step_nm.is_nan()
                || g.step_nm <= 0.0
                || !g.start_nm.is_finite()
            {
                return Err(bad(format!("header field 'grid': invalid grid {g:?}")));
            }
            let plan = if s.basis == SRGB_BASIS {
                // An RGB measurement's own spectral space (no levels, no boundary).
                crate::spectrum::colour::srgb_plan(*g).ok_or_else(|| {
                    bad(format!(
                        "header field 'spectral': the '{SRGB_BASIS}' basis needs a visible \
                         grid of 3 or more samples, not {g:?}"
                    ))
                })?
            } else {
                Planner::global()
                    .plan(&s.basis, s.mode, g.len, s.level)
                    .map_err(|e| bad(format!("header field 'spectral': {e}")))?
            };
            // Spectral coefficient indices are stored as 16-bit numbers.
            if plan.coeff_len() > 1 << 16 {
                return Err(bad(format!(
                    "header field 'spectral': {} coefficients, more than the 65536 a spectral \
                     index can address",
                    plan.coeff_len()
                )));
            }
            Ok(Some(plan))
        }
        (None, None) => Ok(None),
        _ => Err(bad(
            "header fields 'grid' and 'spectral' must both be present or both absent".into(),
        )),
    }
}

/// Decodes an asset from bytes (`path` names it in errors).
///
/// # Errors
/// See [`AssetError`].
pub fn decode(bytes: &[u8], path: &str) -> Result<Asset, AssetError> {
    decode_with_header(bytes, path).map(|(_, a)| a)
}

/// Decodes an asset and returns its header too (the container is checked once).
///
/// # Errors
/// See [`AssetError`].
pub fn decode_with_header(bytes: &[u8], path: &str) -> Result<(Header, Asset), AssetError> {
    let (header, payload) = parse_container(bytes, path)?;
    let asset = decode_payload(&header, payload, path)?;
    Ok((header, asset))
}

fn decode_payload(header: &Header, payload: &[u8], path: &str) -> Result<Asset, AssetError> {
    let bad = |m: String| AssetError::Invalid {
        path: path.into(),
        message: m,
    };
    let plan = plan_of(header, path)?;
    let mut cur = Cursor {
        bytes: payload,
        pos: 0,
    };
    if header.kind == AssetKind::Spectrum {
        let plan =
            plan.ok_or_else(|| bad("a spectrum asset needs 'grid' and 'spectral'".into()))?;
        let sparse = SparseSpectrum::decode(&mut cur, &[plan.coeff_len()])
            .map_err(|m| bad(format!("payload: {m}")))?;
        if cur.remaining() != 0 {
            return Err(bad(format!("payload has {} unread bytes", cur.remaining())));
        }
        return Ok(Asset::Spectrum(CompressedSpectrum {
            grid: header.grid.expect("checked"),
            plan,
            sparse,
            stats: header.stats.clone(),
        }));
    }
    if header.kind == AssetKind::Phase
        && header.directional.is_empty()
        && header.spaces.first().is_some_and(|d| d.space == "angle")
    {
        return decode_phase_mu(header, payload, plan, path);
    }
    let kind = header
        .kind
        .quantity()
        .expect("a spectrum asset returned above");
    let want_spaces = if matches!(kind, QuantityKind::Brdf | QuantityKind::Phase) {
        2
    } else {
        1
    };
    if header.directional.len() != want_spaces {
        return Err(bad(format!(
            "header field 'directional': {} spaces, a {} has {want_spaces}",
            header.directional.len(),
            header.kind
        )));
    }
    for d in &header.directional {
        if d.level > MAX_ASSET_LEVEL {
            return Err(bad(format!(
                "header field 'directional': level {} is deeper than {MAX_ASSET_LEVEL}, the deepest this reader builds a mesh for",
                d.level
            )));
        }
    }
    if !(header.scale.is_finite() && header.scale > 0.0) {
        return Err(bad(format!(
            "header field 'scale': {} is not a positive number",
            header.scale
        )));
    }
    let meshes: Vec<Arc<SphereMesh>> = header
        .directional
        .iter()
        .map(|d| SphereMesh::shared(d.domain, d.level))
        .collect();
    // One threshold per space (directional spaces, then the spectral one): a re-threshold of
    // the decoded quantity (`waverad pack`) uses them. Absent settings read as zero thresholds.
    let depth = meshes.len() + usize::from(plan.is_some());
    let settings = header.settings.clone().unwrap_or(Settings {
        eps: vec![0.0; depth],
        adaptive: false,
        mode: crate::wavelet::nested::ThresholdMode::Generic,
    });
    if settings.eps.len() != depth {
        return Err(bad(format!(
            "header field 'settings.eps': {} thresholds for {depth} spaces (expected one per space)",
            settings.eps.len()
        )));
    }
    if let Some(e) = settings.eps.iter().find(|e| !(e.is_finite() && **e >= 0.0)) {
        return Err(bad(format!(
            "header field 'settings.eps': threshold {e} is not a finite number ≥ 0"
        )));
    }
    let mut stats = header.stats.clone().unwrap_or_default();
    let bases = space_bases(header, &meshes).map_err(bad)?;
    let lens: Vec<usize> = meshes
        .iter()
        .zip(&bases)
        .map(|(m, b)| b.vertex().map_or(m.len(), |v| v.len()))
        .collect();
    check_spaces(header, &meshes, &bases, &plan).map_err(bad)?;
    let spectral_len = plan.as_ref().map(|p| p.coeff_len());
    let root = decode_tree(header, payload, &mut cur, &lens, spectral_len, path)?;
    stats.quantisation_step = header.quantisation_step;
    Ok(match plan {
        Some(plan) => Asset::Spectral(Compressed {
            kind,
            bases: bases.clone(),
            meshes,
            plan: Some(plan),
            root,
            scale: header.scale,
            settings,
            stats,
            blocks: std::sync::OnceLock::new(),
            rows: std::sync::OnceLock::new(),
            value: std::marker::PhantomData,
        }),
        None => Asset::Mono(Compressed {
            kind,
            bases,
            meshes,
            plan: None,
            root,
            scale: header.scale,
            settings,
            stats,
            blocks: std::sync::OnceLock::new(),
            rows: std::sync::OnceLock::new(),
            value: std::marker::PhantomData,
        }),
    })
}

/// The flat tree of a payload over directional spaces of `lens` coefficients (and a spectral
/// space of `spectral_len`): the version-1 layout, or the version-2 streams in a zstd frame.
fn decode_tree(
    header: &Header,
    payload: &[u8],
    cur: &mut Cursor<'_>,
    lens: &[usize],
    spectral_len: Option<usize>,
    path: &str,
) -> Result<FlatTree, AssetError> {
    let bad = |m: String| AssetError::Invalid {
        path: path.into(),
        message: m,
    };
    Ok(match header.codec.as_deref() {
        None => {
            let root =
                decode_flat(cur, lens, spectral_len).map_err(|m| bad(format!("payload: {m}")))?;
            if cur.remaining() != 0 {
                return Err(bad(format!("payload has {} unread bytes", cur.remaining())));
            }
            root
        }
        Some("zstd") => {
            let raw_len = header.raw_payload_bytes.ok_or_else(|| {
                bad("header field 'raw_payload_bytes' is required with codec zstd".into())
            })?;
            // A bound before allocating: the tree streams never compress 1000:1.
            let cap = DEFAULT_MAX_ASSET_BYTES.min((payload.len() as u64 * 1000).max(1 << 20));
            if raw_len > cap {
                return Err(bad(format!(
                    "header field 'raw_payload_bytes': {raw_len} is more than {cap} for a {} byte payload",
                    payload.len()
                )));
            }
            let raw = zstd::bulk::decompress(payload, raw_len as usize)
                .map_err(|e| bad(format!("payload: zstd: {e}")))?;
            if raw.len() as u64 != raw_len {
                return Err(bad(format!(
                    "payload: {} bytes decompressed, the header declares {raw_len}",
                    raw.len()
                )));
            }
            super::codec::decode(&raw, lens, spectral_len, header.quantisation_step)
                .map_err(|m| bad(format!("payload: {m}")))?
        }
        Some(other) => {
            return Err(bad(format!(
                "header field 'codec': unknown codec '{other}' (zstd, or absent)"
            )));
        }
    })
}

/// Decodes a μ-only phase function (see [`encode_phase_mu`]), checking every field of its
/// header against what this reader evaluates.
fn decode_phase_mu(
    header: &Header,
    payload: &[u8],
    plan: Option<Arc<Plan>>,
    path: &str,
) -> Result<Asset, AssetError> {
    let bad = |m: String| AssetError::Invalid {
        path: path.into(),
        message: m,
    };
    let plan = plan.ok_or_else(|| {
        bad("a μ-only phase function needs 'grid' and 'spectral' (it is spectral)".into())
    })?;
    if header.spaces.len() != 2 {
        return Err(bad(format!(
            "header field 'spaces': {} spaces, a μ-only phase function has 2 (angle, wavelength)",
            header.spaces.len()
        )));
    }
    let d = &header.spaces[0];
    let weighted = match d.support.as_str() {
        "weighted-cells" => true,
        "cells" => false,
        other => {
            return Err(bad(format!(
                "header field 'spaces'[0]: angle support '{other}' (weighted-cells or cells)"
            )));
        }
    };
    let mode = d
        .mode
        .ok_or_else(|| bad("header field 'spaces'[0]: an angle space needs its 'mode'".into()))?;
    let space = if weighted {
        LineSpace::new(d.level, &d.basis, mode)
    } else {
        LineSpace::unweighted(d.level, &d.basis, mode)
    }
    .map_err(|e| bad(format!("header field 'spaces'[0]: {e}")))?;
    let want = space_descs(&[], &[], &Some(plan.clone()));
    if header.spaces[1] != want[0] {
        let g = &header.spaces[1];
        return Err(bad(format!(
            "header field 'spaces'[1]: {} {} basis '{}' level {} does not match the 'spectral' field",
            g.space, g.support, g.basis, g.level
        )));
    }
    let settings = header.settings.clone().unwrap_or(Settings {
        eps: vec![0.0; 2],
        adaptive: false,
        mode: crate::wavelet::nested::ThresholdMode::Global,
    });
    if settings.eps.len() != 2 || settings.eps.iter().any(|e| !(e.is_finite() && *e >= 0.0)) {
        return Err(bad(format!(
            "header field 'settings.eps': {:?} (expected two finite thresholds ≥ 0: angle, wavelength)",
            settings.eps
        )));
    }
    let mut cur = Cursor {
        bytes: payload,
        pos: 0,
    };
    let root = decode_tree(
        header,
        payload,
        &mut cur,
        &[space.coeff_len()],
        Some(plan.coeff_len()),
        path,
    )?;
    let mut stats = header.stats.clone().unwrap_or_default();
    stats.quantisation_step = header.quantisation_step;
    Ok(Asset::PhaseMu(MuPhase {
        grid: header.grid.expect("a plan implies a grid"),
        space,
        plan,
        root,
        settings,
        stats,
        per_wavelength: Vec::new(),
    }))
}

/// Checks a version-2 header's space descriptions against its directional and spectral
/// fields: only the bases this reader evaluates are accepted (a message names the others).
fn check_spaces(
    header: &Header,
    meshes: &[Arc<SphereMesh>],
    bases: &[SpaceBasis],
    plan: &Option<Arc<Plan>>,
) -> Result<(), String> {
    if header.spaces.is_empty() {
        return Ok(());
    }
    let want = space_descs(meshes, bases, plan);
    if header.spaces.len() != want.len() {
        return Err(format!(
            "header field 'spaces': {} spaces, the directional and spectral fields declare {}",
            header.spaces.len(),
            want.len()
        ));
    }
    for (k, (got, w)) in header.spaces.iter().zip(&want).enumerate() {
        if got != w {
            return Err(format!(
                "header field 'spaces'[{k}]: {} {} basis '{}' level {} is not what this reader evaluates here ({} {} '{}' level {})",
                got.space, got.support, got.basis, got.level, w.space, w.support, w.basis, w.level
            ));
        }
    }
    Ok(())
}

/// The basis of each directional space a version-2 header declares: a `vertices` space
/// with basis `linear` or `butterfly` on the sphere one level finer than its triangle table
/// is a vertex space; everything else is Haar, for [`check_spaces`] to judge.
fn space_bases(header: &Header, meshes: &[Arc<SphereMesh>]) -> Result<Vec<SpaceBasis>, String> {
    meshes
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let Some(d) = header.spaces.get(k).filter(|d| d.support == "vertices") else {
                return Ok(SpaceBasis::Haar);
            };
            let basis = match d.basis.as_str() {
                "linear" => VertexBasis::Linear,
                "butterfly" => VertexBasis::Butterfly,
                other => {
                    return Err(format!(
                        "header field 'spaces'[{k}]: vertex basis '{other}' (linear or butterfly)"
                    ));
                }
            };
            if m.domain != Domain::Sphere || d.level != m.level + 1 || d.level > MAX_VERTEX_LEVEL {
                return Err(format!(
                    "header field 'spaces'[{k}]: a {} vertex space at level {} over a {:?} table at level {} (vertex spaces are on the sphere, one level finer than the table, at most level {MAX_VERTEX_LEVEL})",
                    d.basis, d.level, m.domain, m.level
                ));
            }
            Ok(SpaceBasis::Vertex(VertexSpace::shared(d.level, basis)))
        })
        .collect()
}

/// The finest vertex level an asset may declare (4·4⁸ + 2 ≈ 262 k vertices).
const MAX_VERTEX_LEVEL: usize = 8;

/// Reads an asset file, refusing files larger than `max_bytes` before reading them.
///
/// # Errors
/// See [`AssetError`].
pub fn read(path: &Path, limits: &Limits) -> Result<(Header, Asset), AssetError> {
    let p = path.display().to_string();
    let bytes = read_file(path, &p, limits)?;
    decode_with_header(&bytes, &p)
}

/// An asset file's bytes, unchecked, within `limits` (for a reader that keeps them beside the
/// decoded asset, as the Python package does; [`decode_with_header`] checks them).
///
/// # Errors
/// See [`AssetError`].
pub fn read_bytes(path: &Path, limits: &Limits) -> Result<Vec<u8>, AssetError> {
    read_file(path, &path.display().to_string(), limits)
}

/// The file's bytes within `limits` (a size over the limit is [`AssetError::Invalid`], as a
/// malformed file is; a FIFO or device is refused before it is opened).
fn read_file(path: &Path, p: &str, limits: &Limits) -> Result<Vec<u8>, AssetError> {
    crate::file::read_bytes(path, limits).map_err(|source| {
        if source.kind() == std::io::ErrorKind::InvalidData {
            AssetError::Invalid {
                path: p.to_owned(),
                message: source.to_string(),
            }
        } else {
            AssetError::Io {
                path: p.to_owned(),
                source,
            }
        }
    })
}

/// Reads and checks an asset's container and returns its header, without decoding the
/// payload (what `waverad info` needs).
///
/// # Errors
/// See [`AssetError`].
pub fn read_header(path: &Path, limits: &Limits) -> Result<Header, AssetError> {
    let p = path.display().to_string();
    let bytes = read_file(path, &p, limits)?;
    Ok(parse_container(&bytes, &p)?.0)
}

/// Writes bytes atomically (see [`crate::io::write_atomic`]).
///
/// # Errors
/// I/O errors, naming the file.
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), AssetError> {
    crate::io::write_atomic(path, bytes).map_err(|source| AssetError::Io {
        path: path.display().to_string(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantity::directional::{Tabulated, compress_table, transform};
    use crate::wavelet::nested::ThresholdMode;

    #[test]
    fn a_wavelet_packet_spectrum_round_trips_by_its_name() {
        // The packet tree travels in the basis name (wp:BASIS:CODE): the asset reads back
        // to the same plan and the same reconstruction, for an expansive mode too.
        let grid = WavelengthGrid::VISIBLE_80;
        let x: Vec<f64> = (0..80).map(|i| 1.0 + (i as f64 * 0.2).sin()).collect();
        for (name, mode, level) in [
            ("wp:db3:1100100", Mode::Antireflect, 2),
            ("wp:sym4:11100100100", Mode::Periodization, 3),
        ] {
            let plan = Planner::global().plan(name, mode, 80, level).unwrap();
            let c = crate::wavelet::compress(&plan, &x, crate::wavelet::Target::Keep(9));
            let s = CompressedSpectrum {
                grid,
                plan: plan.clone(),
                sparse: SparseSpectrum {
                    kept: c.kept.iter().map(|&(i, v)| (i as u16, v)).collect(),
                },
                stats: None,
            };
            let meta = Metadata {
                source: "test".into(),
                ..Metadata::default()
            };
            let Asset::Spectrum(back) = decode(&encode_spectrum(&s, meta), "x.wvr").unwrap() else {
                panic!("a spectrum")
            };
            assert_eq!(back.plan.basis_name(), name);
            assert_eq!(back.plan.mode(), mode);
            assert!(back.plan.is_packet());
            let (a, b) = (s.reconstruct(), back.reconstruct());
            assert!(
                a.iter()
                    .zip(&b)
                    .all(|(u, v)| (u - v).abs() <= 1e-6 * u.abs().max(1.0))
            );
        }
    }

    fn sample_asset() -> (Compressed<Vec<f64>>, Vec<u8>) {
        let mesh = SphereMesh::shared(Domain::Sphere, 2);
        let leaves: Vec<Vec<f64>> = mesh
            .leaf_triangles()
            .iter()
            .map(|t| {
                let d = t.centroid();
                (0..8).map(|k| 1.0 + d.z * k as f64 * 0.1).collect()
            })
            .collect();
        let t = Tabulated {
            kind: QuantityKind::Edf,
            meshes: vec![mesh],
            leaves,
        };
        let plan = Planner::global()
            .plan("db2", Mode::Periodization, 8, 2)
            .unwrap();
        let s = Settings {
            eps: vec![1e-3, 1e-3],
            adaptive: true,
            mode: ThresholdMode::Generic,
        };
        let c = compress_table(&t, &transform(&t), &s, Some(plan));
        let grid = WavelengthGrid::from_range(400.0, 435.0, 5.0).unwrap();
        let bytes = encode_directional(
            &c,
            Some(grid),
            Metadata {
                source: "test".into(),
                ..Metadata::default()
            },
        );
        (c, bytes)
    }

    #[test]
    fn vertex_spaces_are_read_only_where_they_pair_with_the_table() {
        // A vertex-basis EDF of the sample table (level 2, vertex level 3).
        let (c, _) = sample_asset();
        let space = crate::wavelet::lifting::VertexSpace::shared(3, VertexBasis::Butterfly);
        let mut v = c.clone();
        v.bases = vec![SpaceBasis::Vertex(space.clone())];
        v.root = FlatTree::with_spaces(&[space.len()]);
        let set = v.root.open_set(0);
        v.root.mark(0, set, 0);
        v.root.push_leaf([(0u16, 1.0)]);
        v.root.close_set(0, set);
        let grid = WavelengthGrid::from_range(400.0, 435.0, 5.0).unwrap();
        let bytes = encode_directional(&v, Some(grid), Metadata::default());
        let (header, payload) = parse_container(&bytes, "v.wvr").unwrap();
        let Asset::Spectral(back) = decode(&bytes, "v.wvr").unwrap() else {
            panic!("spectral")
        };
        assert_eq!(back.bases[0].name(), "butterfly");
        let refused = |edit: &dyn Fn(&mut Header)| {
            let mut h = header.clone();
            edit(&mut h);
            match decode(&assemble(&h, payload), "v.wvr") {
                Err(e) => e.to_string(),
                Ok(_) => panic!("refused"),
            }
        };
        let e = refused(&|h| h.spaces[0].level = 4);
        assert!(
            e.contains("'spaces'[0]") && e.contains("one level finer"),
            "{e}"
        );
        let e = refused(&|h| h.spaces[0].basis = "spline".into());
        assert!(
            e.contains("'spaces'[0]") && e.contains("linear or butterfly"),
            "{e}"
        );
        let e = refused(&|h| h.directional[0].domain = Domain::Hemisphere);
        assert!(e.contains("'spaces'[0]") && e.contains("Hemisphere"), "{e}");
    }

    #[test]
    fn a_mu_only_phase_function_round_trips_and_bad_headers_are_named() {
        use crate::quantity::phase_mu::{self, MuTable};
        let grid = WavelengthGrid::from_range(400.0, 700.0, 50.0).unwrap();
        let space = LineSpace::new(6, "db2", Mode::Periodization).unwrap();
        // A smooth spectral lobe (HG with g varying over the grid).
        let table = MuTable::from_batch(&space, grid, |mus| {
            mus.iter()
                .map(|&mu| {
                    (0..grid.len)
                        .map(|j| crate::phase::henyey_greenstein(mu, 0.5 + 0.05 * j as f64))
                        .collect()
                })
                .collect()
        });
        let plan = Planner::global()
            .plan("db2", Mode::Symmetric, grid.len, 1)
            .unwrap();
        let q = phase_mu::transform(&table, &space);
        let c = phase_mu::compress_to_ratio(&table, &q, &plan, &phase_mu::default_settings(), 8.0);
        let bytes = encode_phase_mu(&c, Metadata::default());
        let Asset::PhaseMu(back) = decode(&bytes, "p.wvr").unwrap() else {
            panic!("a μ-only phase function")
        };
        assert_eq!(back.space.cells(), 64);
        assert_eq!(back.stats.kept, c.stats.kept);
        let (e, _) = phase_mu::errors(&table, &back);
        // Quantised to the error budget: within a few percent of the unquantised figure.
        assert!(
            (e.e_l2_percent - c.stats.e_l2_percent).abs() < 0.05 * c.stats.e_l2_percent + 1e-6,
            "{} vs {}",
            e.e_l2_percent,
            c.stats.e_l2_percent
        );
        let (header, payload) = parse_container(&bytes, "p.wvr").unwrap();
        assert_eq!(header.spaces[0].space, "angle");
        let refused = |edit: &dyn Fn(&mut Header)| match decode(
            &assemble(
                &{
                    let mut h = header.clone();
                    edit(&mut h);
                    h
                },
                payload,
            ),
            "p.wvr",
        ) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("refused"),
        };
        let e = refused(&|h| h.spaces[0].support = "vertices".into());
        assert!(
            e.contains("'spaces'[0]") && e.contains("weighted-cells"),
            "{e}"
        );
        let e = refused(&|h| h.spaces[0].level = 40);
        assert!(
            e.contains("'spaces'[0]") && e.contains("out of range"),
            "{e}"
        );
        let e = refused(&|h| h.spaces[0].basis = "nope".into());
        assert!(e.contains("'spaces'[0]") && e.contains("nope"), "{e}");
        let e = refused(&|h| h.spaces[0].mode = None);
        assert!(e.contains("'mode'"), "{e}");
        let e = refused(&|h| h.spaces.truncate(1));
        assert!(e.contains("'spaces'") && e.contains("has 2"), "{e}");
        let e = refused(&|h| h.settings.as_mut().unwrap().eps.push(0.0));
        assert!(e.contains("'settings.eps'"), "{e}");
        // A coarser angular level than the payload was written for: indices past its
        // coefficients.
        let e = refused(&|h| h.spaces[0].level = 3);
        assert!(e.contains("payload"), "{e}");
    }

    /// The flat writer and reader give the bytes and the tree of the nested form's
    /// [`Encode`] (format v1 unchanged), for one spectral space and two monochrome ones.
    #[test]
    fn flat_payload_is_the_nested_payload() {
        use crate::quantity::directional::Transformed;
        use crate::wavelet::nested::compress_quantity;
        use crate::wavelet::sphere::SphereCoeffs;
        let (c, _) = sample_asset();
        let grid = WavelengthGrid::from_range(400.0, 435.0, 5.0).unwrap();
        let bytes = encode_directional_v1(&c, Some(grid), Metadata::default());
        let (_, payload) = parse_container(&bytes, "a.wvr").unwrap();
        let mesh = SphereMesh::shared(Domain::Sphere, 2);
        let leaves: Vec<Vec<f64>> = mesh
            .leaf_triangles()
            .iter()
            .map(|t| {
                let d = t.centroid();
                (0..8).map(|k| 1.0 + d.z * k as f64 * 0.1).collect()
            })
            .collect();
        let t = Tabulated {
            kind: QuantityKind::Edf,
            meshes: vec![mesh],
            leaves,
        };
        let Transformed::One(q) = transform(&t) else {
            panic!("one space")
        };
        let nested = compress_quantity(
            &q,
            &c.settings.eps,
            c.settings.adaptive,
            c.settings.mode,
            c.plan.clone(),
        )
        .unwrap();
        let mut want = Vec::new();
        nested.encode(&mut want);
        assert_eq!(payload, &want[..]);
        let lens = [c.meshes[0].len(), c.plan.as_ref().unwrap().coeff_len()];
        let back = SparseSphere::<SparseSpectrum>::decode(
            &mut Cursor {
                bytes: payload,
                pos: 0,
            },
            &lens,
        )
        .unwrap();
        let Asset::Spectral(d) = decode(&bytes, "a.wvr").unwrap() else {
            panic!("spectral")
        };
        assert!(FlatTree::new::<SphereCoeffs<Vec<f64>>>(&back) == d.root);

        // Two monochrome spaces.
        let (a, b) = (
            SphereMesh::shared(Domain::Hemisphere, 1),
            SphereMesh::shared(Domain::Hemisphere, 2),
        );
        let leaves: Vec<f64> = (0..a.len() * b.len())
            .map(|i| 1.0 + (i as f64 * 0.7).sin())
            .collect();
        let t = Tabulated {
            kind: QuantityKind::Brdf,
            meshes: vec![a.clone(), b.clone()],
            leaves,
        };
        let s = Settings {
            eps: vec![0.05, 0.05],
            adaptive: true,
            mode: ThresholdMode::Generic,
        };
        let tr = transform(&t);
        let c = compress_table(&t, &tr, &s, None);
        let bytes = encode_directional_v1(&c, None, Metadata::default());
        let (_, payload) = parse_container(&bytes, "m.wvr").unwrap();
        let Transformed::Two(q) = tr else {
            panic!("two spaces")
        };
        let nested = compress_quantity(&q, &s.eps, s.adaptive, s.mode, None).unwrap();
        let mut want = Vec::new();
        nested.encode(&mut want);
        assert_eq!(payload, &want[..]);
        let Asset::Mono(d) = decode(&bytes, "m.wvr").unwrap() else {
            panic!("mono")
        };
        let back = SparseSphere::<SparseSphere<f64>>::decode(
            &mut Cursor {
                bytes: payload,
                pos: 0,
            },
            &[a.len(), b.len()],
        )
        .unwrap();
        assert!(d.root == FlatTree::new::<SphereCoeffs<SphereCoeffs<f64>>>(&back));
    }

    /// Version 1 files still read (to the same tree as the version-2 writer's, up to the
    /// quantisation), version 2 is smaller, and its quantisation adds about 1 % of the
    /// compression's own squared error.
    #[test]
    fn version_one_reads_and_version_two_is_smaller_within_budget() {
        let (lossless, _) = sample_asset();
        let mesh = lossless.meshes[0].clone();
        let leaves: Vec<Vec<f64>> = mesh
            .leaf_triangles()
            .iter()
            .map(|t| {
                let d = t.centroid();
                (0..8)
                    .map(|k| 1.0 + d.z.max(0.0).powi(6) * k as f64 * 0.3 + 0.1 * d.x)
                    .collect()
            })
            .collect();
        let t = Tabulated {
            kind: QuantityKind::Edf,
            meshes: vec![mesh],
            leaves,
        };
        let s = Settings {
            eps: vec![0.01, 0.01],
            adaptive: false,
            mode: ThresholdMode::Generic,
        };
        let c = compress_table(&t, &transform(&t), &s, lossless.plan.clone());
        assert!(c.stats.e_l2_percent > 0.1, "{}", c.stats.e_l2_percent);
        let grid = WavelengthGrid::from_range(400.0, 435.0, 5.0).unwrap();
        let v1 = encode_directional_v1(&c, Some(grid), Metadata::default());
        let v2 = encode_directional(&c, Some(grid), Metadata::default());
        assert_eq!(u16::from_le_bytes([v1[8], v1[9]]), 1);
        assert_eq!(u16::from_le_bytes([v2[8], v2[9]]), 2);
        let (Asset::Spectral(a), Asset::Spectral(b)) =
            (decode(&v1, "1.wvr").unwrap(), decode(&v2, "2.wvr").unwrap())
        else {
            panic!("spectral")
        };
        assert!(a.root == c.root || a.root.kept_scalars() == c.root.kept_scalars());
        assert_eq!(b.root.kept_scalars(), c.root.kept_scalars());
        assert!(v2.len() < v1.len(), "{} vs {}", v2.len(), v1.len());
        let step = b.stats.quantisation_step.expect("lossy: quantised");
        // The quantisation error in coefficient space (orthonormal db2 periodization): at
        // most half a step per value, and about 10 % of the compression error in norm.
        let (mut d2, mut f2) = (0.0, 0.0);
        for n in 0..c.root.leaves() as u32 {
            for (&x, &y) in c.root.leaf(n).1.iter().zip(b.root.leaf(n).1) {
                let (x, y) = (f64::from(x), f64::from(y));
                // Half a step, and the f32 rounding of the decoded value.
                assert!(
                    (x - y).abs() <= 0.5 * step * (1.0 + 1e-9) + y.abs() * f64::from(f32::EPSILON),
                    "{x} vs {y}, step {step}"
                );
                d2 += (x - y).powi(2);
                f2 += x * x;
            }
        }
        let added = 100.0 * (d2 / f2).sqrt();
        assert!(
            added < 0.25 * c.stats.e_l2_percent,
            "{added} vs {}",
            c.stats.e_l2_percent
        );
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let (_, bytes) = sample_asset();
        let asset = decode(&bytes, "a.wvr").unwrap();
        let Asset::Spectral(c) = asset else {
            panic!("spectral")
        };
        let (header, _) = parse_container(&bytes, "a.wvr").unwrap();
        let again = encode_directional(&c, header.grid, header.metadata.clone());
        let first = again.iter().zip(&bytes).position(|(a, b)| a != b);
        assert!(
            again == bytes,
            "lengths {} vs {}, first difference at {first:?}: {}",
            again.len(),
            bytes.len(),
            String::from_utf8_lossy(&again[..again.len().min(600)])
        );
    }

    #[test]
    fn damage_is_detected() {
        let (_, bytes) = sample_asset();
        // Every truncation is an error, never a panic.
        for cut in 0..bytes.len() {
            assert!(decode(&bytes[..cut], "t.wvr").is_err(), "cut {cut}");
        }
        // Every single flipped byte is caught (by the checksum at least).
        for i in (0..bytes.len()).step_by(3) {
            let mut b = bytes.clone();
            b[i] ^= 0x5a;
            assert!(decode(&b, "t.wvr").is_err(), "flip {i}");
        }
        let mut newer = bytes.clone();
        newer[8] = 9;
        assert!(matches!(
            decode(&newer, "n.wvr"),
            Err(AssetError::TooNew { found: 9, .. })
        ));
        let e = decode(b"not an asset at all, just some text....", "x.txt")
            .unwrap_err()
            .to_string();
        assert!(e.contains("magic"), "{e}");
    }
}
