#![no_main]
//! Fuzz the asset decoder (and evaluate what it accepts).
use libfuzzer_sys::fuzz_target;
use waverad::quantity::asset::{Asset, decode};

fuzz_target!(|data: &[u8]| {
    if let Ok(a) = decode(data, "fuzz.wvr") {
        let dirs = [glam::DVec3::new(0.3, 0.1, 0.948).normalize(), glam::DVec3::new(-0.4, 0.2, -0.894).normalize()];
        match a {
            Asset::Spectral(c) => {
                let mut out = vec![0.0; c.value_len()];
                let mut s = c.scratch();
                c.eval_with_scratch(&dirs[..c.meshes.len()], &mut out, &mut s);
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
