#![no_main]
//! Fuzz the spectrum CSV and .spd readers.
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use waverad::io::Limits;
use waverad::spectrum::file as spectra;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let lim = Limits { max_samples: 100_000, ..Limits::default() };
    if let Ok(cols) = spectra::parse_csv(&text, Path::new("fuzz.csv"), &lim) {
        for c in cols {
            let _ = c.to_uniform(waverad::spectrum::WavelengthGrid::VISIBLE_80);
        }
    }
    if let Ok(s) = spectra::parse_spd(&text, Path::new("fuzz.spd"), &lim) {
        let _ = s.to_uniform(waverad::spectrum::WavelengthGrid::VISIBLE_80);
    }
});
