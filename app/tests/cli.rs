//! The `waverad` binary as a user runs it.

use std::process::Command;

fn waverad(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_waverad"))
        .args(args)
        .output()
        .expect("run waverad")
}

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("waverad-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bases_lists_every_basis() {
    let o = waverad(&["bases", "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let names: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["name"].as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 113);
    for n in [
        "haar", "db38", "sym20", "coif17", "bior6.8", "rbio3.1", "dmey", "cdf9/7", "vill6",
    ] {
        assert!(names.contains(&n), "{n}");
    }
}

#[test]
fn dwt_matches_pywavelets_and_inverts() {
    // pywt.wavedec(x, 'db4', mode='symmetric', level=3) of the fixture signal, from the
    // committed fixture.
    let fx: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tests/data/pywt_wavedec.json"
        ))
        .unwrap(),
    )
    .unwrap();
    let case = fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["basis"] == "db4" && c["mode"] == "symmetric" && c["n"] == 80)
        .unwrap();
    let x: Vec<f64> = (0..80)
        .map(|i| {
            let i = i as f64;
            (0.37 * i).sin() + 0.01 * i.powf(1.5) + (0.01 * i * i).cos()
        })
        .collect();
    let dir = tmpdir("dwt");
    let input = dir.join("x.txt");
    std::fs::write(
        &input,
        x.iter().map(|v| format!("{v:e}\n")).collect::<String>(),
    )
    .unwrap();
    let level = case["level"].as_u64().unwrap().to_string();
    let o = waverad(&[
        "dwt",
        "--basis",
        "db4",
        "--mode",
        "symmetric",
        "--level",
        &level,
        input.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got: Vec<f64> = stdout(&o).lines().map(|l| l.parse().unwrap()).collect();
    let want: Vec<f64> = case["coeffs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 1e-10, "{g} vs {w}");
    }
    let coeffs = dir.join("c.txt");
    std::fs::write(&coeffs, stdout(&o)).unwrap();
    let o = waverad(&[
        "dwt",
        "--basis",
        "db4",
        "--mode",
        "symmetric",
        "--level",
        &level,
        "--inverse",
        "--len",
        "80",
        coeffs.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let back: Vec<f64> = stdout(&o).lines().map(|l| l.parse().unwrap()).collect();
    assert_eq!(back.len(), 80);
    for (a, b) in back.iter().zip(&x) {
        assert!((a - b).abs() < 1e-12);
    }
    // A wrong coefficient count is a clear error.
    let o = waverad(&[
        "dwt",
        "--basis",
        "db4",
        "--mode",
        "symmetric",
        "--inverse",
        "--len",
        "81",
        coeffs.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("coefficients given"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn spectrum_info_json_has_unit_keys() {
    let o = waverad(&["spectrum", "info", "cie:D65", "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cct = v["cct_k"].as_f64().unwrap();
    assert!((cct - 6504.0).abs() < 2.0, "{cct}");
    let xy = v["xy"].as_array().unwrap();
    assert!((xy[0].as_f64().unwrap() - 0.31272).abs() < 1e-4);
    let o = waverad(&["spectrum", "info", "cc:foliage", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["kind"], "reflectance");
    assert!(v["lab_d65"].is_array());
}

#[test]
fn spectrum_compress_reports_and_saves() {
    let dir = tmpdir("compress");
    let out = dir.join("d65.json");
    let o = waverad(&[
        "spectrum",
        "compress",
        "cie:D65",
        "--keep",
        "8",
        "--basis",
        "db4",
        "--json",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["kept"], 8);
    assert_eq!(v["basis"], "db4");
    assert_eq!(v["ratio"], 10.0);
    for k in [
        "e_l1_percent",
        "e_l2_percent",
        "xyz_error_percent",
        "analysis_secs",
        "eval_us",
    ] {
        assert!(v[k].as_f64().unwrap() >= 0.0, "{k}");
    }
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(saved["coefficients"].as_array().unwrap().len(), 8);
    let o = waverad(&["spectrum", "compress", "cie:D65", "--error", "1"]);
    assert!(o.status.success());
    assert!(stdout(&o).contains("e(L2)"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_spectrum_file_names_line_and_column() {
    let dir = tmpdir("bad");
    let f = dir.join("bad.csv");
    std::fs::write(&f, "wavelength_nm,value\n400,0.5\n405,oops\n").unwrap();
    let o = waverad(&["spectrum", "info", f.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.csv:3, column 2: 'oops' is not a number"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn report_spectra_writes_tables() {
    let dir = tmpdir("report");
    let o = waverad(&[
        "report",
        "spectra",
        "cie:A",
        "cc:red",
        "--keep",
        "8,4",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(dir.join("spectra.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4);
    assert!(csv.lines().next().unwrap().contains("e_l2_percent"));
    let md = std::fs::read_to_string(dir.join("spectra.md")).unwrap();
    assert!(md.contains("| CIE A | 8 |"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn help_everywhere() {
    for args in [
        &["--help"][..],
        &["dwt", "--help"],
        &["spectrum", "compress", "--help"],
        &["report", "spectra", "--help"],
        &["bench", "dwt", "--help"],
    ] {
        let o = waverad(args);
        assert!(o.status.success(), "{args:?}");
        assert!(stdout(&o).contains("Usage"));
    }
}

#[test]
fn compress_eval_info_round_trip_for_brdf_and_phase() {
    let dir = tmpdir("assets");
    let brdf = dir.join("plastic.wvr");
    let o = waverad(&[
        "compress",
        "plastic:ks=0.2:n=50",
        "--kind",
        "brdf",
        "--level",
        "2",
        "--grid",
        "400:700:20",
        "--ratio",
        "32",
        "--basis",
        "haar",
        "--timing-evals",
        "1000",
        "--json",
        "-o",
        brdf.to_str().unwrap(),
        "--sidecar",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let ratio = v["ratio"].as_f64().unwrap();
    assert!((ratio - 32.0).abs() <= 0.32, "{ratio}");
    assert!(v["e_l2_percent"].as_f64().unwrap() > 0.0);
    assert!(dir.join("plastic.wvr.json").exists());
    let o = waverad(&[
        "eval",
        brdf.to_str().unwrap(),
        "--wi",
        "30,0",
        "--wo",
        "30,180",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = stdout(&o);
    assert!(text.starts_with("wavelength_nm,value\n400,"), "{text}");
    assert_eq!(text.lines().count(), 1 + 16);
    // The mirror direction is brighter than off-specular.
    let val = |wo: &str| -> f64 {
        let o = waverad(&[
            "eval",
            brdf.to_str().unwrap(),
            "--wi",
            "30,0",
            "--wo",
            wo,
            "--lambda",
            "550",
        ]);
        stdout(&o)
            .trim()
            .split(',')
            .nth(1)
            .unwrap()
            .parse()
            .unwrap()
    };
    assert!(val("30,180") > val("60,0"));
    let o = waverad(&["info", brdf.to_str().unwrap(), "--json"]);
    let h: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(h["kind"], "brdf");
    assert_eq!(h["spectral"]["basis"], "haar");
    // A damaged asset is a clear error.
    let mut bytes = std::fs::read(&brdf).unwrap();
    let n = bytes.len();
    bytes[n / 2] ^= 1;
    let bad = dir.join("bad.wvr");
    std::fs::write(&bad, &bytes).unwrap();
    let o = waverad(&[
        "eval",
        bad.to_str().unwrap(),
        "--wi",
        "30,0",
        "--wo",
        "30,180",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("checksum"));
    // A phase function, monochrome.
    let ph = dir.join("hg.wvr");
    let o = waverad(&[
        "compress",
        "hg:g=0.7",
        "--kind",
        "phase",
        "--level",
        "2",
        "--ratio",
        "4",
        "--timing-evals",
        "1000",
        "-o",
        ph.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = waverad(&["eval", ph.to_str().unwrap(), "--wi", "0,0", "--wo", "10,0"]);
    let fwd: f64 = stdout(&o).trim().parse().unwrap();
    let o = waverad(&["eval", ph.to_str().unwrap(), "--wi", "0,0", "--wo", "170,0"]);
    let back: f64 = stdout(&o).trim().parse().unwrap();
    assert!(fwd > 5.0 * back, "{fwd} {back}");
    let o = waverad(&["compress", "hg:g=2", "--kind", "phase", "--level", "1"]);
    assert!(!o.status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_interop_formats() {
    let dir = tmpdir("export");
    let ph = dir.join("hg.wvr");
    assert!(
        waverad(&[
            "compress",
            "hg:g=0.6",
            "--kind",
            "phase",
            "--level",
            "2",
            "--ratio",
            "2",
            "--timing-evals",
            "10",
            "-o",
            ph.to_str().unwrap()
        ])
        .status
        .success()
    );
    let xml = dir.join("hg.xml");
    let o = waverad(&[
        "export",
        ph.to_str().unwrap(),
        "--format",
        "tabphase",
        "--samples",
        "33",
        "-o",
        xml.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&xml).unwrap();
    let values: Vec<f64> = text
        .split("value=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .split(", ")
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(values.len(), 33);
    // Forward (μ = 1, last) scatters more than backward (μ = −1, first) for g > 0.
    assert!(values[32] > 3.0 * values[0]);
    let sp = dir.join("d65.wvr");
    assert!(
        waverad(&[
            "compress",
            "cie:D65",
            "--kind",
            "spectrum",
            "--ratio",
            "4",
            "-o",
            sp.to_str().unwrap()
        ])
        .status
        .success()
    );
    let spd = dir.join("d65.spd");
    assert!(
        waverad(&[
            "export",
            sp.to_str().unwrap(),
            "--format",
            "spd",
            "-o",
            spd.to_str().unwrap()
        ])
        .status
        .success()
    );
    assert_eq!(std::fs::read_to_string(&spd).unwrap().lines().count(), 80);
    let o = waverad(&[
        "export",
        sp.to_str().unwrap(),
        "--format",
        "tabphase",
        "-o",
        spd.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_edf_exports_to_an_lm63_2019_file_with_its_sources_flux() {
    let dir = tmpdir("export-ies");
    let flux = |path: &std::path::Path| -> f64 {
        let o = waverad(&["info", path.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["flux_lm"].as_f64().unwrap()
    };
    let luminaires = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/luminaires");
    for name in ["waverad_downlight.ies", "waverad_spot.ies"] {
        let src = luminaires.join(name);
        let asset = dir.join(format!("{name}.wvr"));
        let o = waverad(&[
            "compress",
            src.to_str().unwrap(),
            "--kind",
            "edf",
            "--level",
            "5",
            "--ratio",
            "20",
            "--timing-evals",
            "0",
            "-o",
            asset.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let out = dir.join(format!("{name}.out.ies"));
        let o = waverad(&[
            "export",
            asset.to_str().unwrap(),
            "--format",
            "ies",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(&out).unwrap();
        assert!(text.starts_with("IES:LM-63-2019"), "{}", &text[..40]);
        // The reader reads it back (info parses it), at the source's angles and flux.
        let (a, b) = (flux(&src), flux(&out));
        assert!((b / a - 1.0).abs() < 0.005, "{name}: {b} lm against {a} lm");
        let info = |p: &std::path::Path| -> serde_json::Value {
            serde_json::from_slice(&waverad(&["info", p.to_str().unwrap(), "--json"]).stdout)
                .unwrap()
        };
        let (si, oi) = (info(&src), info(&out));
        assert_eq!(si["vertical_angles_deg"], oi["vertical_angles_deg"]);
        assert_eq!(si["horizontal_angles_deg"], oi["horizontal_angles_deg"]);
        assert_eq!(oi["version"], "Lm63_2019");
    }
    // A BRDF is not an EDF; an EDF whose source is gone needs --source.
    let gone = dir.join("gone.wvr");
    let moved = dir.join("moved.ies");
    std::fs::copy(luminaires.join("waverad_spot.ies"), &moved).unwrap();
    assert!(
        waverad(&[
            "compress",
            moved.to_str().unwrap(),
            "--kind",
            "edf",
            "--level",
            "3",
            "--timing-evals",
            "0",
            "-o",
            gone.to_str().unwrap()
        ])
        .status
        .success()
    );
    std::fs::remove_file(&moved).unwrap();
    let o = waverad(&[
        "export",
        gone.to_str().unwrap(),
        "--format",
        "ies",
        "-o",
        dir.join("x.ies").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--source") && e.contains("moved.ies"), "{e}");
    let o = waverad(&[
        "export",
        gone.to_str().unwrap(),
        "--format",
        "ies",
        "--source",
        luminaires.join("waverad_spot.ies").to_str().unwrap(),
        "-o",
        dir.join("x.ies").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn report_sphere_bases_prints_the_rows_the_checks_read_and_the_samples() {
    // `{"rows": [{input, terms, basis, e_l2_percent, e_l1_percent, eval_us}]}`: one row per
    // basis tried plus "sh", per input and term count; --samples-dir writes the per-triangle
    // samples (centroid, solid angle, value) of each input.
    let dir = tmpdir("sphere-bases");
    let ies = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/luminaires/waverad_downlight.ies"
    );
    let o = waverad(&[
        "report",
        "sphere-bases",
        ies,
        "hg:g=0.9",
        "--terms",
        "16,64",
        "--level",
        "3",
        "--timing-evals",
        "100",
        "--samples-dir",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2 * 2 * 4);
    for r in rows {
        for key in ["e_l2_percent", "e_l1_percent", "eval_us"] {
            assert!(r[key].as_f64().unwrap().is_finite(), "{key} in {r}");
        }
        assert!(r["input"].is_string() && r["terms"].is_u64());
    }
    let bases: std::collections::BTreeSet<&str> =
        rows.iter().map(|r| r["basis"].as_str().unwrap()).collect();
    assert_eq!(
        bases.into_iter().collect::<Vec<_>>(),
        ["butterfly", "haar", "linear", "sh"]
    );
    let csvs: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(csvs.len(), 2);
    for f in csvs {
        let text = std::fs::read_to_string(f.unwrap().path()).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("x,y,z,solid_angle_sr,value"));
        // One row per level-3 triangle.
        assert_eq!(lines.count(), 8 * 64);
    }
}

#[test]
fn a_spectrum_asset_is_chosen_by_the_criterion_under_the_light_asked_for() {
    let dir = tmpdir("criterion");
    let run = |criterion: &str| -> serde_json::Value {
        let out = dir.join(format!("{criterion}.wvr"));
        let o = waverad(&[
            "compress",
            "cc:light skin",
            "--kind",
            "spectrum",
            "--ratio",
            "20",
            "--criterion",
            criterion,
            "--illuminant",
            "F11",
            "-o",
            out.to_str().unwrap(),
            "--json",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(out.exists());
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let (de, l2) = (run("de2000"), run("l2"));
    assert_eq!(de["criterion"], "de2000");
    assert_eq!(de["illuminant"], "F11");
    assert!(de["delta_e2000"].as_f64().unwrap() <= l2["delta_e2000"].as_f64().unwrap());
    assert!(de["e_l2_percent"].as_f64().unwrap() >= l2["e_l2_percent"].as_f64().unwrap());
    let bad = waverad(&[
        "compress",
        "cc:red",
        "--kind",
        "spectrum",
        "--illuminant",
        "nope",
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown illuminant 'nope'"));
}

/// A photon render writes one XYZ EXR per rate beside `--exr`, compares each rate with
/// `--reference` (the 0 % image of the same seed against itself: ΔE 0 to f32 rounding), and
/// refuses the path tracer's options it cannot honour by name.
#[test]
fn a_photon_render_writes_its_exrs_and_compares_with_a_reference() {
    let d = tmpdir("photon-exr");
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/scenes/cornell_box.json"
    );
    let exr = d.join("p.exr");
    let base = [
        "render",
        scene,
        "--integrator",
        "photon",
        "--photons",
        "3000",
        "--k",
        "20",
        "--spp",
        "1",
        "--width",
        "16",
        "--height",
        "12",
        "--photon-ratio",
        "0,90",
        "--quiet",
    ];
    let mut args: Vec<&str> = base.to_vec();
    let exr_s = exr.to_str().unwrap().to_string();
    let out_s = d.join("p.png").to_str().unwrap().to_string();
    args.extend(["--exr", &exr_s, "--out", &out_s]);
    let o = waverad(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for tag in ["0", "90"] {
        assert!(d.join(format!("p_{tag}.exr")).is_file(), "p_{tag}.exr");
    }
    let reference = d.join("p_0.exr").to_str().unwrap().to_string();
    let stats = d.join("s.json").to_str().unwrap().to_string();
    let mut args: Vec<&str> = base.to_vec();
    args.extend([
        "--reference",
        &reference,
        "--stats-json",
        &stats,
        "--out",
        &out_s,
    ]);
    let o = waverad(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("s.json")).unwrap()).unwrap();
    let against = s["against_reference"].as_array().unwrap();
    assert_eq!(against.len(), 2);
    // The EXR holds f32: the 0 % image against itself is 0 to that rounding.
    assert!(against[0]["reference"]["mean_2000"].as_f64().unwrap() < 1e-3);
    assert!(against[1]["reference"]["mean_2000"].as_f64().unwrap() > 0.0);
    let mut args: Vec<&str> = base.to_vec();
    args.extend(["--time", "1"]);
    let o = waverad(&args);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--time"));
    std::fs::remove_dir_all(&d).ok();
}
