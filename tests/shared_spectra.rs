//! Every spectrum CSV in ../shared/data/spectra (real third-party data) parses, and each of its
//! columns compresses and reconstructs within the stated round-trip accuracy.

use std::path::PathBuf;

use waverad::io::Limits;
use waverad::spectrum::file as spectra;
use waverad::spectrum::{Extrapolation, Interpolation, WavelengthGrid};
use waverad::wavelet::{Mode, Planner};

mod common;

fn shared_spectra() -> Option<PathBuf> {
    common::shared("spectra")
}

#[test]
fn every_shared_spectrum_parses_and_round_trips() {
    let Some(dir) = shared_spectra() else { return };
    let files = common::files_with_ext(&dir, "csv");
    assert!(
        files.len() > 100,
        "expected the shared spectra set, found {}",
        files.len()
    );
    let planner = Planner::new();
    let grid = WavelengthGrid::parse("360:830:5").unwrap();
    let mut columns = 0;
    for f in &files {
        let cols = spectra::read(f, &Limits::default()).unwrap_or_else(|e| panic!("{e}"));
        for c in cols {
            let s = c
                .data
                .resample(grid, Interpolation::Sprague, Extrapolation::Constant);
            assert!(
                s.values.iter().all(|v| v.is_finite()),
                "{} {}",
                f.display(),
                c.name
            );
            let plan = planner.plan("db4", Mode::Symmetric, grid.len, 3).unwrap();
            let back = plan.synthesize(&plan.analyze(&s.values));
            let num: f64 = back
                .iter()
                .zip(&s.values)
                .map(|(a, b)| (a - b).powi(2))
                .sum();
            let den: f64 = s
                .values
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .max(f64::MIN_POSITIVE);
            assert!((num / den).sqrt() < 1e-12, "{} {}", f.display(), c.name);
            columns += 1;
        }
    }
    eprintln!("{} files, {columns} spectra", files.len());
}
