//! The LM-63 reader against third-party references: every file in ../shared/data/ies parses and
//! its flux matches SUMMARY.tsv's `flux_trapz_lm` (computed by data/tools/ies_summary.py) and
//! the Photometric Toolbox figures of REFERENCE_rab_flux_photometric_toolbox.md; plus the
//! hand-written fixtures in tests/data/ies (types A and B, tilt, 1986, every symmetry,
//! malformed files with their expected errors).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use waverad::io::Limits;
use waverad::io::ies::{
    self, IesError, IesVersion, LampGeometry, PhotometricAngles, PhotometricType, Symmetry, Tilt,
};

use glam::DVec3;

mod common;

fn shared_ies() -> Option<PathBuf> {
    common::shared("ies")
}

fn fixture(name: &str) -> PathBuf {
    common::fixture_path("ies").join(name)
}

fn read(path: &Path) -> (ies::Ies, Vec<ies::Lint>) {
    ies::read(path, &Limits::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn read_err(name: &str) -> String {
    match ies::read(&fixture(name), &Limits::default()) {
        Ok(_) => panic!("{name} parsed, expected an error"),
        Err(e) => e.to_string(),
    }
}

/// Rows of a TSV file as maps from column name to value.
fn tsv(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split('\t')
        .map(str::to_owned)
        .collect();
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            head.iter()
                .cloned()
                .zip(l.split('\t').map(str::to_owned))
                .collect()
        })
        .collect()
}

#[test]
fn every_shared_file_parses_and_matches_summary_flux() {
    let Some(dir) = shared_ies() else { return };
    let rows = tsv(&dir.join("SUMMARY.tsv"));
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ies"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 43, "expected the 43 shared IES files");
    assert_eq!(rows.len(), files.len());
    let (mut max_rel, mut sum_rel) = (0.0f64, 0.0);
    for row in &rows {
        let path = dir.join(&row["file"]);
        let (ies, lints) = read(&path);
        let name = &row["file"];
        // Header facts agree with the summary.
        assert_eq!(
            ies.table.vertical_deg.len().to_string(),
            row["nv"],
            "{name}"
        );
        assert_eq!(
            ies.table.horizontal_deg.len().to_string(),
            row["nh"],
            "{name}"
        );
        assert_eq!(ies.lamp_count.to_string(), row["lamps"], "{name}");
        let want_type = match row["ptype"].as_str() {
            "A" => PhotometricType::A,
            "B" => PhotometricType::B,
            _ => PhotometricType::C,
        };
        assert_eq!(ies.photometric_type, want_type, "{name}");
        if row["ver"].starts_with("LM-63-1986") {
            assert_eq!(ies.version, IesVersion::Lm63_1986, "{name}");
        } else {
            assert_eq!(
                ies.version_line.as_deref(),
                Some(row["ver"].as_str()),
                "{name}"
            );
        }
        let want_sym = match row["sym"].as_str() {
            "axial" => Some(Symmetry::Axial),
            "quadrant 0-90" => Some(Symmetry::Quadrant),
            "bilateral 0-180" => Some(Symmetry::Bilateral),
            "bilateral 90-270" => Some(Symmetry::Bilateral90To270),
            "full 0-360" => Some(Symmetry::Full),
            "h -90..90" => Some(Symmetry::Full),
            "h 0..90" => Some(Symmetry::Lateral),
            _ => None,
        };
        assert_eq!(Some(ies.symmetry), want_sym, "{name}");
        // The trailer the summary saw is reported as a lint.
        if !row["trailer"].trim().is_empty() {
            assert!(
                lints.iter().any(|l| l.message.contains("extra token")),
                "{name}: {lints:?}"
            );
        }
        let want: f64 = row["flux_trapz_lm"].parse().unwrap();
        let got = ies.flux_lm();
        let rel = (got / want - 1.0).abs();
        println!(
            "{name:50} flux {got:10.2} lm  summary {want:10.2}  rel {rel:.2e}  declared {:?}",
            ies.declared_lumens()
        );
        assert!(rel < 5e-3, "{name}: flux {got} vs summary {want}");
        max_rel = max_rel.max(rel);
        sum_rel += rel;
        // Evaluation never produces nonsense.
        for i in 0..64 {
            let z = -1.0 + (i as f64 + 0.5) / 32.0;
            let p = i as f64 * 2.399963;
            let r = (1.0 - z * z).sqrt();
            let c = ies.candela(DVec3::new(r * p.cos(), r * p.sin(), z));
            assert!(c.is_finite() && c >= 0.0, "{name}");
        }
        for l in &lints {
            println!("    lint {l}");
        }
    }
    println!(
        "flux vs SUMMARY.tsv over {} files: max rel {max_rel:.2e}, mean rel {:.2e}",
        rows.len(),
        sum_rel / rows.len() as f64
    );
}

/// `waverad export --format ies` on every shared file (and the bundled two): the EDF asset
/// `waverad compress F --kind edf` makes with its defaults (level 4, 32:1, 80 λ), written at the
/// source's angles as LM-63-2019 and parsed back, has the source's LM-63 trapezoid flux within
/// 0.5 %. On a coarse grid a beam's node value is well above its cell's mean, so this needs
/// the export to invert the reading (`edf::candela_at_source_angles`); the cell means alone
/// missed by up to 1.4 %.
#[test]
fn every_shared_file_exports_back_with_its_flux() {
    use waverad::quantity::asset::{Asset, decode};
    use waverad::quantity::edf::candela_at_source_angles;
    use waverad::quantity::job::{CompressJob, JobKind, run};
    use waverad::spectrum::WavelengthGrid;
    let bundled = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/luminaires");
    let mut files: Vec<PathBuf> = [Some(bundled), shared_ies()]
        .into_iter()
        .flatten()
        .flat_map(|d| std::fs::read_dir(d).unwrap().map(|e| e.unwrap().path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ies"))
        .collect();
    // Without ../shared/data, `shared_ies` has said so: the bundled files alone are checked.
    files.sort();
    let mut worst = (0.0f64, String::new());
    for path in &files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let mut job = CompressJob::new(&path.to_string_lossy(), JobKind::Edf);
        job.timing_evals = 0;
        let (_, bytes) = run(&job, &mut ()).unwrap_or_else(|err| panic!("{name}: {err}"));
        let Ok(Asset::Spectral(c)) = decode(&bytes, &name) else {
            panic!("{name}: not a spectral EDF asset");
        };
        let (source, _) = read(path);
        let table = candela_at_source_angles(&c, WavelengthGrid::VISIBLE_80, &source);
        let text = ies::write_lm63_2019(&ies::IesOut::like(
            &source,
            table,
            vec![("TEST".into(), format!("export of {name}"))],
        ));
        let (back, _) = ies::parse(text.as_bytes(), Path::new(&name), &Limits::default())
            .unwrap_or_else(|err| panic!("{name}: the export does not read back: {err}"));
        let rel = back.flux_lm() / source.flux_lm() - 1.0;
        assert!(
            rel.abs() < 5e-3,
            "{name}: exported flux off by {:.3} %",
            100.0 * rel
        );
        if rel.abs() > worst.0.abs() {
            worst = (rel, name);
        }
    }
    eprintln!(
        "{} files; the largest flux difference {:+.3} % ({})",
        files.len(),
        100.0 * worst.0,
        worst.1
    );
}

#[test]
fn photometric_toolbox_figures() {
    let Some(dir) = shared_ies() else { return };
    // N.ies of the reference table is ies/N.IES of echowuzangye/CU-calculations-based-on-IES-file,
    // whose local name MANIFEST.tsv gives.
    let manifest = std::fs::read_to_string(dir.join("../MANIFEST.tsv")).unwrap();
    let local = |n: &str| -> PathBuf {
        let key = format!("CU-calculations-based-on-IES-file ies/{n}.IES ");
        let line = manifest
            .lines()
            .find(|l| l.contains(&key))
            .unwrap_or_else(|| panic!("{n}.IES is not in MANIFEST.tsv"));
        dir.join("..").join(line.split('\t').next().unwrap())
    };
    let md =
        std::fs::read_to_string(dir.join("REFERENCE_rab_flux_photometric_toolbox.md")).unwrap();
    let mut rows = md.lines().filter(|l| l.starts_with('|'));
    let head: Vec<&str> = rows.next().unwrap().split('|').map(str::trim).collect();
    let col = head
        .iter()
        .position(|h| *h == "Photometric Toolbox lumen")
        .unwrap();
    let mut checked = 0;
    let mut max_rel = 0.0f64;
    for r in rows {
        let cells: Vec<&str> = r.split('|').map(str::trim).collect();
        let Some(n) = cells[1].strip_suffix(".ies") else {
            continue;
        };
        let want: f64 = cells[col].parse().unwrap();
        let (ies, _) = read(&local(n));
        let got = ies.flux_lm();
        let rel = (got / want - 1.0).abs();
        println!("{n}.ies flux {got:.2} lm, Photometric Toolbox {want}, rel {rel:.1e}");
        // The toolbox quotes 0.01 lm; allow 1e-5 relative.
        assert!(rel < 1e-5, "{n}.ies: {got} vs {want}");
        max_rel = max_rel.max(rel);
        checked += 1;
    }
    assert_eq!(checked, 8);
    println!("vs Photometric Toolbox: max rel {max_rel:.1e}");
}

#[test]
fn type_b_frame_flux_matches_the_declared_absolute_lumens() {
    let Some(dir) = shared_ies() else { return };
    // rab_pipxl70_flood.ies declares [_ABSOLUTELUMENS]10601. The summary's rule (cos V
    // weighting) gives 11348 lm; the type B solid angle (cos H weighting) gives 10730 lm.
    let (ies, _) = read(&dir.join("rab_pipxl70_flood.ies"));
    let declared: f64 = ies.keyword("_ABSOLUTELUMENS").unwrap().parse().unwrap();
    let frame = ies.flux_frame_lm();
    let summary_rule = ies.flux_lm();
    println!("pipxl70: declared {declared}, frame {frame:.1}, summary rule {summary_rule:.1}");
    assert!((frame / declared - 1.0).abs() < 0.02);
    assert!((summary_rule / declared - 1.0).abs() > 0.05);
}

#[test]
fn shared_oddities_are_read() {
    let Some(dir) = shared_ies() else { return };
    // Shift-JIS keyword lines: kept byte for byte, decoded as Latin-1, with a lint.
    let (ies, lints) = read(&dir.join("mitsubishi_eld3525w_1995_sjis_onevalperline.ies"));
    assert!(lints.iter().any(|l| l.message.contains("Latin-1")));
    let lamp = ies.keywords.iter().find(|k| k.key == "LAMP").unwrap();
    assert!(lamp.raw_value.iter().any(|&b| b > 127));
    // The inline tilt table of the eulumdat-rs synthetic file.
    let (ies, _) = read(&dir.join("synthetic_tilt_include_eulumdat.ies"));
    let Tilt::Include(t) = &ies.tilt else {
        panic!("expected TILT=INCLUDE")
    };
    assert_eq!(t.geometry, LampGeometry::Vertical);
    assert_eq!(t.angles_deg, vec![0.0, 45.0, 90.0, 180.0]);
    assert_eq!(t.multipliers, vec![1.0, 0.9, 0.8, 1.0]);
    assert!((ies.tilt_factor(22.5) - 0.95).abs() < 1e-12);
    // [MORE] continuations join their keyword.
    let (ies, _) = read(&dir.join("rab_pipxl70_flood.ies"));
    let lum = ies.keyword("LUMINAIRE").unwrap();
    assert_eq!(lum.lines().count(), 4);
    assert!(lum.ends_with("BOARDS."));
    // The same bytes with CR or LF line ends, or commas for spaces, read the same.
    let path = dir.join("rab_boa2_quad.ies");
    let bytes = std::fs::read(&path).unwrap();
    let (base, _) = ies::parse(&bytes, &path, &Limits::default()).unwrap();
    let lf: Vec<u8> = bytes.iter().copied().filter(|&b| b != b'\r').collect();
    let cr: Vec<u8> = lf
        .iter()
        .map(|&b| if b == b'\n' { b'\r' } else { b })
        .collect();
    for variant in [lf, cr] {
        let (other, _) = ies::parse(&variant, &path, &Limits::default()).unwrap();
        assert_eq!(other, base);
    }
}

/// f(H, V) of tests/data/ies/make_fixtures.py.
fn generator(sym: Symmetry) -> impl Fn(f64, f64) -> f64 {
    move |h: f64, v: f64| {
        let hr = h.to_radians();
        let g = match sym {
            Symmetry::Axial => 0.0,
            Symmetry::Quadrant => (2.0 * hr).cos(),
            Symmetry::Bilateral => hr.cos(),
            Symmetry::Bilateral90To270 => hr.sin(),
            _ => hr.sin() + 0.5 * hr.cos(),
        };
        300.0 + v + 100.0 * v.to_radians().sin() * g
    }
}

#[test]
fn fixtures_cover_every_symmetry() {
    let cases = [
        ("sym_axial_1995.ies", Symmetry::Axial, IesVersion::Lm63_1995),
        (
            "sym_quadrant_2002.ies",
            Symmetry::Quadrant,
            IesVersion::Lm63_2002,
        ),
        (
            "sym_bilateral_2002.ies",
            Symmetry::Bilateral,
            IesVersion::Lm63_2002,
        ),
        (
            "sym_90_270_2002.ies",
            Symmetry::Bilateral90To270,
            IesVersion::Lm63_2002,
        ),
        ("sym_full_2019.ies", Symmetry::Full, IesVersion::Lm63_2019),
        (
            "sym_full_no360_1991.ies",
            Symmetry::Full,
            IesVersion::Lm63_1991,
        ),
    ];
    let (full, _) = read(&fixture("sym_full_2019.ies"));
    for (name, sym, version) in cases {
        let (ies, lints) = read(&fixture(name));
        assert_eq!(ies.symmetry, sym, "{name}");
        assert_eq!(ies.version, version, "{name}");
        let missing_360 = lints
            .iter()
            .any(|l| l.message.contains("without the 360° plane"));
        assert_eq!(missing_360, name.contains("no360"), "{name}: {lints:?}");
        // The expanded web is the generator on 0–360° in 22.5° steps.
        let f = generator(sym);
        let e = &ies.expanded;
        assert_eq!(
            e.horizontal_deg.len(),
            if sym == Symmetry::Axial { 2 } else { 17 }
        );
        assert_eq!(*e.horizontal_deg.last().unwrap(), 360.0);
        for (i, &h) in e.horizontal_deg.iter().enumerate() {
            for (j, &v) in e.vertical_deg.iter().enumerate() {
                assert!((e.at(i, j) - f(h, v)).abs() < 1e-5, "{name} H {h} V {v}");
            }
        }
        // At every node the candela is the table value; mirrored directions agree.
        for (i, &h) in ies.table.horizontal_deg.iter().enumerate() {
            for (j, &v) in ies.table.vertical_deg.iter().enumerate() {
                let a = PhotometricAngles {
                    horizontal_deg: h,
                    vertical_deg: v,
                };
                let d = ies.direction(a);
                let c = ies.candela(d);
                assert!((c - ies.table.at(i, j)).abs() < 1e-6, "{name} H {h} V {v}");
                let mirrors = match sym {
                    Symmetry::Quadrant => vec![180.0 - h, 180.0 + h, 360.0 - h],
                    Symmetry::Bilateral => vec![360.0 - h],
                    Symmetry::Bilateral90To270 => vec![180.0 - h, 540.0 - h],
                    Symmetry::Axial => vec![37.0, 181.0, 300.0],
                    _ => vec![],
                };
                for m in mirrors {
                    let dm = ies.direction(PhotometricAngles {
                        horizontal_deg: m,
                        vertical_deg: v,
                    });
                    assert!(
                        (ies.candela(dm) - c).abs() < 1e-6,
                        "{name} H {h}->{m} V {v}"
                    );
                }
            }
        }
        // The full file and the missing-360° file describe the same web.
        if sym == Symmetry::Full {
            for k in 0..200 {
                let z = -1.0 + (k as f64 + 0.5) / 100.0;
                let p = k as f64 * 2.399963;
                let r = (1.0 - z * z).sqrt();
                let d = DVec3::new(r * p.cos(), r * p.sin(), z);
                assert!((ies.candela(d) - full.candela(d)).abs() < 1e-6, "{name}");
            }
        }
    }
}

#[test]
fn type_a_and_b_fixtures() {
    let (a, _) = read(&fixture("type_a_lateral_2002.ies"));
    assert_eq!(a.photometric_type, PhotometricType::A);
    assert_eq!(a.symmetry, Symmetry::Lateral);
    assert_eq!(
        a.expanded.horizontal_deg,
        vec![-90.0, -60.0, -30.0, 0.0, 30.0, 60.0, 90.0]
    );
    let fa = |h: f64, v: f64| 100.0 + 50.0 * h.to_radians().cos() * (1.0 + v.to_radians().sin());
    // Type A: H = V = 0 is +x (photometric horizontal), V = −90 nadir, H = 90 towards −y.
    assert!((a.candela(DVec3::X) - fa(0.0, 0.0)).abs() < 1e-6);
    assert!((a.candela(-DVec3::Z) - fa(0.0, -90.0)).abs() < 1e-6);
    let d = DVec3::new(0.5, -0.5, 0.5f64.sqrt());
    let want = fa(45.0, 45.0);
    assert!((a.candela(d) - want).abs() < 0.02 * want);
    assert!((a.candela(DVec3::new(0.5, 0.5, 0.5f64.sqrt())) - a.candela(d)).abs() < 1e-9);
    assert_eq!(a.candela(-DVec3::X), 0.0);
    assert!((a.flux_lm() - a.flux_frame_lm()).abs() < 1e-9 * a.flux_lm());

    let (b, _) = read(&fixture("type_b_full_2002.ies"));
    assert_eq!(b.photometric_type, PhotometricType::B);
    assert_eq!(b.symmetry, Symmetry::Full);
    let fb = |h: f64, v: f64| 10.0 + 200.0 * h.to_radians().cos() * (v.to_radians() / 2.0).cos();
    // Type B: H = V = 0 is nadir, V = 90 at H = 0 is +x, H = 90 towards −y.
    assert!((b.candela(-DVec3::Z) - fb(0.0, 0.0)).abs() < 1e-6);
    assert!((b.candela(DVec3::X) - fb(0.0, 90.0)).abs() < 1e-6);
    assert!((b.candela(-DVec3::X) - fb(0.0, -90.0)).abs() < 1e-6);
    assert!((b.candela(-DVec3::Y) - fb(90.0, 0.0)).abs() < 1e-6);
    for (i, &h) in b.table.horizontal_deg.iter().enumerate() {
        for (j, &v) in b.table.vertical_deg.iter().enumerate() {
            let d = b.direction(PhotometricAngles {
                horizontal_deg: h,
                vertical_deg: v,
            });
            assert!(
                (b.candela(d) - b.table.at(i, j)).abs() < 1e-6,
                "H {h} V {v}"
            );
        }
    }
    assert_eq!(b.candela(DVec3::Z), 0.0);
}

#[test]
fn tilt_fixtures() {
    // TILT=INCLUDE: at rest the factor at 0° (0.95) applies; tilted 45° it is 0.96.
    let (ies, _) = read(&fixture("tilt_include_1995.ies"));
    let Tilt::Include(t) = &ies.tilt else {
        panic!("expected TILT=INCLUDE")
    };
    assert_eq!(t.angles_deg.len(), 7);
    // Multipliers: candela 0.02 × ballast 1.0 × ballast-lamp 1.0.
    assert!((ies.table.at(0, 0) - 200.0).abs() < 1e-9);
    assert!((ies.candela(-DVec3::Z) - 200.0 * 0.95).abs() < 1e-9);
    assert!((ies.candela_at_tilt(-DVec3::Z, 45.0) - 200.0 * 0.96).abs() < 1e-9);
    assert!((ies.candela_at_tilt(-DVec3::Z, 52.5) - 200.0 * 0.93).abs() < 1e-9);
    assert_eq!(ies.declared_lumens(), Some(20000.0));

    // TILT=<file>, resolved beside the IES file.
    let (ies, _) = read(&fixture("tilt_file_2002.ies"));
    let Tilt::File { path, table } = &ies.tilt else {
        panic!("expected TILT=<file>")
    };
    assert!(path.ends_with("tests/data/ies/lamp_tilt.tlt"));
    assert_eq!(table.geometry, LampGeometry::HorizontalTilts);
    assert!((ies.candela(-DVec3::Z) - 2000.0 * 0.9).abs() < 1e-9);
    assert!((ies.tilt_factor(75.0) - 0.6).abs() < 1e-12);

    // A missing tilt file: the error names both files.
    let e = read_err("bad_missing_tilt_file.ies");
    assert!(
        e.contains("bad_missing_tilt_file.ies: cannot read its TILT file"),
        "{e}"
    );
    assert!(e.contains("tests/data/ies/absent.tlt"), "{e}");
}

#[test]
fn fixture_flux_matches_the_summary_tool() {
    // data/tools/ies_summary.py `flux()` on these fixtures (it ignores tilt, so the at-rest tilt
    // factor is applied here).
    let cases = [
        ("tilt_include_1995.ies", 616.604376947578 * 0.95),
        ("tilt_file_2002.ies", 6996.979643221745 * 0.9),
        ("type_a_lateral_2002.ies", 804.8225507328525),
        ("type_b_full_2002.ies", 785.5963604825181),
        ("v1986_free_text.ies", 1039.2175728734649),
        ("sym_quadrant_2002.ies", 4900.884539600077),
        ("one_value_per_line_crlf_1995.ies", 2684.0317129804116),
    ];
    for (name, want) in cases {
        let (ies, _) = read(&fixture(name));
        let got = ies.flux_lm();
        assert!((got / want - 1.0).abs() < 1e-12, "{name}: {got} vs {want}");
    }
}

#[test]
fn version_1986_and_one_value_per_line() {
    let (ies, lints) = read(&fixture("v1986_free_text.ies"));
    assert_eq!(ies.version, IesVersion::Lm63_1986);
    assert_eq!(ies.version_line, None);
    assert_eq!(ies.keywords.len(), 3);
    assert!(ies.keywords.iter().all(|k| k.key.is_empty()));
    assert_eq!(ies.keywords[0].value, "WAVERAD TEST LUMINAIRE CO.");
    assert!(lints.is_empty(), "{lints:?}");
    assert_eq!(ies.symmetry, Symmetry::Axial);
    assert_eq!(ies.units, ies::Units::Feet);

    let (ies, lints) = read(&fixture("one_value_per_line_crlf_1995.ies"));
    assert!(lints.is_empty(), "{lints:?}");
    assert_eq!(ies.symmetry, Symmetry::Quadrant);
    assert_eq!(ies.table.vertical_deg, vec![0.0, 30.0, 60.0, 90.0]);
    assert_eq!(ies.table.horizontal_deg, vec![0.0, 45.0, 90.0]);
    // Candela multiplier 1.2 applied.
    assert!((ies.table.at(0, 0) - 360.0).abs() < 1e-9);
    assert_eq!(ies.declared_lumens(), Some(1200.0));
}

#[test]
fn lints_for_recoverable_oddities() {
    let (ies, lints) = read(&fixture("lint_oddities_2002.ies"));
    let has = |line: usize, s: &str| {
        lints
            .iter()
            .any(|l| l.line == line && l.message.contains(s))
    };
    assert!(has(2, "[MORE] with no keyword before it"), "{lints:?}");
    assert!(has(8, "past 180°"), "{lints:?}");
    assert!(
        has(11, "3 extra token(s) after the candela table, from '7'"),
        "{lints:?}"
    );
    assert_eq!(ies.table.candela_cd, vec![100.0, 80.0, 60.0, 40.0]);
    // Zenith (V = 180) is tabulated; nothing past it is reachable.
    assert!((ies.candela(DVec3::Z) - 60.0).abs() < 1e-9);
}

#[test]
fn malformed_fixtures_give_precise_errors() {
    let cases = [
        (
            "bad_counts.ies",
            "bad_counts.ies:5: the header declares 9 vertical and 2 horizontal angles, which need 29 numbers after it, but only 17 remain (wrong counts or truncated file)",
        ),
        (
            "bad_non_monotonic.ies",
            "bad_non_monotonic.ies:7: vertical angle '45' is not greater than the previous angle 67.5",
        ),
        (
            "bad_negative_candela.ies",
            "bad_negative_candela.ies:9: candela value '-80' is negative (expected a value ≥ 0)",
        ),
        (
            "bad_nan.ies",
            "bad_nan.ies:9: 'NaN' is not finite (expected candela value at H = 0°, V = 45°)",
        ),
        (
            "bad_huge_count.ies",
            "bad_huge_count.ies:5: declares 1000000000 vertical angles, more than the limit of 1000000 (Limits::max_samples)",
        ),
        (
            "bad_truncated.ies",
            "bad_truncated.ies:6: file ends where ballast-lamp photometric factor (future use) was expected (truncated file?)",
        ),
        (
            "bad_text_in_number.ies",
            "bad_text_in_number.ies:9: '8O' is not a number (expected candela value at H = 0°, V = 45°)",
        ),
    ];
    for (name, want) in cases {
        let e = read_err(name);
        assert!(e.contains(want), "{e}\n  does not contain\n{want}");
    }
    // The error values carry the same facts.
    match ies::read(&fixture("bad_huge_count.ies"), &Limits::default()) {
        Err(IesError::TooMany { line, limit, .. }) => assert_eq!((line, limit), (5, 1_000_000)),
        other => panic!("{other:?}"),
    }
}
