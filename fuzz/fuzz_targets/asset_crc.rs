#![no_main]
//! Fuzz the asset decoder behind its checksum: the last four bytes are replaced by the
//! CRC-32 of the rest, so mutations reach the header and payload validation.
use libfuzzer_sys::fuzz_target;
use waverad::quantity::asset::{Asset, decode};

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let mut bytes = data.to_vec();
    let n = bytes.len() - 4;
    let crc = waverad::quantity::asset::crc32_hex(&bytes[..n]);
    let crc = u32::from_str_radix(&crc, 16).unwrap_or(0);
    bytes[n..].copy_from_slice(&crc.to_le_bytes());
    if let Ok(a) = decode(&bytes, "fuzz.wvr") {
        let dirs = [glam::DVec3::new(0.3, 0.1, 0.948).normalize(), glam::DVec3::new(-0.4, 0.2, -0.894).normalize()];
        match a {
            Asset::Spectral(c) => {
                let mut out = vec![0.0; c.value_len()];
                let mut s = c.scratch();
                c.eval_with_scratch(&dirs[..c.meshes.len()], &mut out, &mut s);
                let _ = c.slice(Some(dirs[0]));
            }
            Asset::Mono(c) => {
                let mut out = vec![0.0; 1];
                let mut s = c.scratch();
                c.eval_with_scratch(&dirs[..c.meshes.len()], &mut out, &mut s);
            }
            Asset::Spectrum(s) => {
                let _ = s.reconstruct();
            }
        }
    }
});
