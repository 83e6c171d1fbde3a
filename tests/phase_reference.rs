//! Phase functions against third-party references in ../shared/data/phase:
//! - the exact Mie tables computed with miepython 3.3.0 (`i_unpolarized(m, x, mu, norm='one')`,
//!   721 angles 0..180° every 0.25°) by ../shared/data/tools/make_mie.py: our own Mie series
//!   must agree to 1e-6 relative at every angle of every file, and its asymmetry g and Q_sca
//!   with the values in each file's header;
//! - the Petzold San Diego Harbor phase function as tabulated by Mobley et al. (1993), read as
//!   a `table:` phase function: normalised to 1, sampled consistently.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use waverad::phase::{Complex64, MieSolution, MieTable, PhaseFunction, PhaseTable};

mod common;

fn shared_phase() -> Option<PathBuf> {
    common::shared("phase")
}

/// The cases of make_mie.py: (file stem, relative index as miepython takes it (n − ik),
/// radius µm, wavelength in the medium nm).
fn make_mie_cases() -> Vec<(&'static str, Complex64, f64, f64)> {
    vec![
        (
            "mie_water_droplet_r0.5um_550nm",
            Complex64::new(1.333, 0.0),
            0.5,
            550.0,
        ),
        (
            "mie_water_droplet_r5um_450nm",
            Complex64::new(1.337, 0.0),
            5.0,
            450.0,
        ),
        (
            "mie_water_droplet_r5um_550nm",
            Complex64::new(1.333, 0.0),
            5.0,
            550.0,
        ),
        (
            "mie_water_droplet_r5um_650nm",
            Complex64::new(1.331, 0.0),
            5.0,
            650.0,
        ),
        (
            "mie_soot_r0.1um_550nm",
            Complex64::new(1.75, -0.44),
            0.1,
            550.0,
        ),
        (
            "mie_polystyrene_in_water_r1um_550nm",
            Complex64::new(1.59 / 1.333, 0.0),
            1.0,
            550.0 / 1.333,
        ),
    ]
}

/// `key=value` from the `# miepython …` header line (values end at `,` outside parentheses).
fn header_field<'a>(header: &'a str, key: &str) -> &'a str {
    let pat = format!("{key}=");
    let start = header
        .match_indices(&pat)
        .map(|(i, _)| i)
        .find(|&i| i == 0 || matches!(header.as_bytes()[i - 1], b' ' | b';' | b','))
        .unwrap_or_else(|| panic!("header lacks {key}: {header}"))
        + pat.len();
    let rest = &header[start..];
    let mut depth = 0;
    for (i, c) in rest.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            ',' if depth == 0 => return rest[..i].trim(),
            _ => {}
        }
    }
    rest.trim()
}

/// Python's complex repr, e.g. `(1.75-0.44j)` or `(1.19+0j)`.
fn parse_py_complex(s: &str) -> Complex64 {
    let s = s.trim().trim_start_matches('(').trim_end_matches(')');
    let body = s.strip_suffix('j').expect("imaginary unit");
    // The sign of the imaginary part is the last + or − not following an exponent 'e'.
    let bytes = body.as_bytes();
    let split = (1..bytes.len())
        .rev()
        .find(|&i| (bytes[i] == b'+' || bytes[i] == b'-') && bytes[i - 1] != b'e')
        .expect("imaginary part");
    Complex64::new(
        body[..split].parse().expect("real part"),
        body[split..].parse().expect("imaginary part"),
    )
}

struct MieFile {
    header: String,
    angles_deg: Vec<f64>,
    values: Vec<f64>,
}

fn read_mie_csv(path: &Path) -> MieFile {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines.next().expect("header").to_string();
    assert!(header.starts_with("# miepython 3.3.0 i_unpolarized(norm='one')"));
    assert_eq!(lines.next(), Some("angle_deg,phase_function_per_sr"));
    let (mut angles_deg, mut values) = (Vec::new(), Vec::new());
    for l in lines.filter(|l| !l.trim().is_empty()) {
        let (a, v) = l.split_once(',').expect("two columns");
        angles_deg.push(a.parse().expect("angle"));
        values.push(v.parse().expect("value"));
    }
    MieFile {
        header,
        angles_deg,
        values,
    }
}

fn close_rel(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

#[test]
fn mie_series_matches_miepython_tables() {
    let Some(dir) = shared_phase() else { return };
    for (stem, m, radius_um, wavelength_nm) in make_mie_cases() {
        let path = dir.join(format!("{stem}.csv"));
        let f = read_mie_csv(&path);
        assert_eq!(f.angles_deg.len(), 721, "{stem}");

        // The header agrees with make_mie.py's case (m exactly, the rest to its 6 digits).
        let m_hdr = parse_py_complex(header_field(&f.header, "m"));
        assert_eq!((m_hdr.re, m_hdr.im), (m.re, m.im), "{stem}: m");
        let x = 2.0 * PI * radius_um * 1000.0 / wavelength_nm;
        let hdr = |k: &str| -> f64 { header_field(&f.header, k).parse().expect(k) };
        assert!(close_rel(hdr("radius_um"), radius_um, 1e-12), "{stem}");
        assert!(
            close_rel(hdr("wavelength_nm"), wavelength_nm, 5e-6),
            "{stem}"
        );
        assert!(close_rel(hdr("size_parameter x"), x, 5e-6), "{stem}");

        let sol = MieSolution::new(m, x).expect("a solvable sphere");
        let mut max_rel = 0.0f64;
        let mut worst = 0.0;
        for (&a, &v) in f.angles_deg.iter().zip(&f.values) {
            let mu = a.to_radians().cos();
            let rel = (sol.phase(mu) - v).abs() / v;
            if rel > max_rel {
                max_rel = rel;
                worst = a;
            }
        }
        let g_hdr = hdr("g");
        let q_hdr = hdr("qsca");
        println!(
            "{stem}: x = {x:.6}, N = {}, max relative error {max_rel:.2e} (at {worst}°); \
             g = {:.7} (file {g_hdr}), Q_sca = {:.7} (file {q_hdr})",
            sol.n_terms(),
            sol.asymmetry(),
            sol.q_sca()
        );
        assert!(
            max_rel <= 1e-6,
            "{stem}: max relative error {max_rel:e} at {worst}°"
        );
        // The header prints g and Q_sca to 6 significant digits.
        assert!(close_rel(sol.asymmetry(), g_hdr, 1e-5), "{stem}: g");
        assert!(close_rel(sol.q_sca(), q_hdr, 1e-5), "{stem}: Q_sca");

        // The fast table: exact values over its interpolant's integral at every 0.25° node.
        let table = MieTable::new(sol.clone());
        let z = table.interpolant_integral();
        let mut table_rel = 0.0f64;
        for (&a, &v) in f.angles_deg.iter().zip(&f.values) {
            let mu = a.to_radians().cos();
            table_rel = table_rel.max((table.eval(mu) * z - v).abs() / v);
        }
        println!(
            "{stem}: table of {} segments, 1 - integral of interpolant = {:.1e}, \
             node error {table_rel:.1e}, mean cosine {:.7}",
            table.segments(),
            1.0 - z,
            table.mean_cosine()
        );
        assert!(table_rel <= 1e-6, "{stem}: table node error {table_rel:e}");
        assert!((z - 1.0).abs() < 1e-4, "{stem}: {z}");
        assert!((table.mean_cosine() - sol.asymmetry()).abs() < 1e-4);
    }
}

/// The spectral ensemble (one radius, the file's index as a constant material, solved at the
/// file's wavelength among the grid's, the batch path with shared angular functions) against
/// the same miepython tables: 1e-6 relative at every angle of every single-sphere file. The
/// polystyrene case is in water: its vacuum wavelength is 550 nm with medium = 1.333.
#[test]
fn spectral_mie_matches_miepython_tables_at_their_wavelengths() {
    use waverad::phase::{ParticleMaterial, SizeDistribution, SpectralMie, phase_matrix};
    let Some(dir) = shared_phase() else { return };
    for (stem, m, radius_um, wavelength_nm) in make_mie_cases() {
        let f = read_mie_csv(&dir.join(format!("{stem}.csv")));
        let medium = if stem.contains("in_water") {
            1.333
        } else {
            1.0
        };
        let spec = SpectralMie {
            // The file's m is relative (n − ik, miepython's sign); the material is absolute.
            material: ParticleMaterial::Constant {
                n: m.re * medium,
                k: m.im.abs() * medium,
            },
            sizes: SizeDistribution::Single { radius_um },
            medium,
        };
        let vacuum_nm = wavelength_nm * medium;
        // Solved as one wavelength of a grid that starts below it (the grid's shortest
        // wavelength sets the quadrature, irrelevant for one radius).
        let solved = vec![spec.solve_at(vacuum_nm, 380.0).expect("solvable")];
        let mus: Vec<f64> = f.angles_deg.iter().map(|a| a.to_radians().cos()).collect();
        let batch = phase_matrix(&solved, &mus);
        let mut max_rel = 0.0f64;
        for ((row, &v), &mu) in batch.iter().zip(&f.values).zip(&mus) {
            max_rel = max_rel.max((row[0] - v).abs() / v);
            max_rel = max_rel.max((solved[0].phase(mu) - v).abs() / v);
        }
        println!("{stem}: spectral ensemble, max relative error {max_rel:.2e}");
        assert!(max_rel <= 1e-6, "{stem}: {max_rel:e}");
    }
}

/// 8-point Gauss–Legendre on [−1, 1] (Abramowitz & Stegun, table 25.4).
const GL8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_2, 0.101_228_536_290_376_3),
];

/// `2π ∫ f(cos θ) sin θ dθ` over [θ0, θ1] by 64 GL8 panels.
fn cone(f: &dyn Fn(f64) -> f64, theta0: f64, theta1: f64) -> f64 {
    let n = 64;
    let h = (theta1 - theta0) / f64::from(n);
    let mut s = 0.0;
    for i in 0..n {
        let c = theta0 + h * (f64::from(i) + 0.5);
        for &(x, w) in &GL8 {
            for t in [c - 0.5 * h * x, c + 0.5 * h * x] {
                s += w * 0.5 * h * f(t.cos()) * t.sin();
            }
        }
    }
    2.0 * PI * s
}

#[test]
fn petzold_table_is_normalised_and_samples_consistently() {
    let Some(dir) = shared_phase() else { return };
    let path = dir.join("mobley1993_table2_petzold_phase_function.csv");
    let t =
        PhaseTable::read(&path, &waverad::io::Limits::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(t.angles_deg().len(), 55);
    // Integrate piecewise between the tabulated angles (the interpolant's kinks).
    let mut edges = vec![0.0];
    edges.extend(t.angles_deg().iter().map(|a| a.to_radians()));
    if *edges.last().unwrap_or(&0.0) < PI {
        edges.push(PI);
    }
    let f = |mu: f64| t.eval(mu);
    let total: f64 = edges.windows(2).map(|w| cone(&f, w[0], w[1])).sum();
    let mean: f64 = edges
        .windows(2)
        .map(|w| cone(&|mu| mu * f(mu), w[0], w[1]))
        .sum();
    println!(
        "Petzold: raw 4π integral {:.5}, normalised integral {total:.12}, mean cosine {:.6}",
        t.raw_integral(),
        t.mean_cosine()
    );
    assert!((total - 1.0).abs() < 1e-9, "{total}");
    assert!((mean - t.mean_cosine()).abs() < 1e-9);
    // Mobley's table is itself normalised over 4π sr: the interpolant's raw integral is close.
    assert!(
        (t.raw_integral() - 1.0).abs() < 0.05,
        "{}",
        t.raw_integral()
    );

    // Through the `table:` specification; CDF inversion checked against the quadrature CDF.
    let p = PhaseFunction::parse(&format!("table:{}", path.display())).expect("table spec");
    for k in 0..=20 {
        let u = f64::from(k) / 20.0;
        let s = p.sample([u.min(1.0 - 1e-12), 0.5]).expect("sample");
        assert!((s.pdf - p.eval(s.mu)).abs() <= 1e-12 * s.pdf);
        let th = s.mu.clamp(-1.0, 1.0).acos();
        let mut cdf = 0.0;
        for w in edges.windows(2) {
            if w[1] <= th {
                cdf += cone(&f, w[0], w[1]);
            } else {
                cdf += cone(&f, w[0], th.max(w[0]));
                break;
            }
        }
        assert!((cdf - u).abs() < 1e-9, "u={u}: CDF {cdf}");
    }
}
