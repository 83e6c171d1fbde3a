//! `waverad report sphere-bases`: spherical bases at equal kept terms. For each directional
//! function it compares the triangle Haar basis, the lifted vertex bases (linear, butterfly;
//! `waverad::wavelet::lifting`) and a spherical-harmonics fit. All of them are judged against
//! the same level-L triangle averages (DESIGN §3.5 errors, solid-angle weighted).
//!
//! - **Haar** is orthonormal on the level-L triangles: the N largest coefficients are the best
//!   N terms.
//! - **The vertex bases** take the function's hat-weighted averages at the vertices of level
//!   L + 1 (`VertexMesh::hat_averages`; a vertex basis may use a finer level than the
//!   triangle table). They keep the N coefficients of largest contribution |c|·‖ψ‖,
//!   interpolate linearly, and average back onto the level-L triangles.
//! - **SH** is the L2 projection of the piecewise-constant table onto the real harmonics of
//!   order ≤ l, the largest with (l + 1)² ≤ N. The harmonics are orthonormal on the sphere, so
//!   this is the least-squares fit. Each triangle integral is a 3 × 3 stratified quadrature.
//!
//! `eval_us` is the mean time of one point evaluation from the kept coefficients at seeded
//! random directions:
//! - Haar: the O(L) path of `SphereMesh::path_weights`;
//! - vertex bases: `VertexMesh::eval_at`;
//! - SH: all (l + 1)² harmonics at the point.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use waverad::io::Limits;
use waverad::quantity::directional::stratified_points;
use waverad::quantity::harmonics::ShBasis;
use waverad::quantity::input::Input;
use waverad::quantity::sources::directional_from_fn;
use waverad::quantity::sphere_basis::SphereCriterion;
use waverad::spectrum::colour::linear_srgb_to_xyz;
use waverad::wavelet::compress::RelativeErrors;
use waverad::wavelet::lifting::{VertexBasis, VertexMesh};
use waverad::wavelet::octa::Domain;
use waverad::wavelet::sphere::{PathWeight, SphereMesh};

use super::time::{slug, tilted};

/// Options of `waverad report sphere-bases`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// IES files (or folders of them: every .ies inside), BRDFs (an analytic specification or
    /// a measured file: the luminance lobe at θi = 45°, zero below the horizon) and phase
    /// functions (about the direction θ = 30°).
    #[arg(required = true)]
    inputs: Vec<String>,
    /// Kept terms, comma separated.
    #[arg(value_parser = crate::cli::args::usize_in(1, 1 << 20), long, default_value = "64,256,1024", value_delimiter = ',')]
    terms: Vec<usize>,
    /// Level of the triangle table (8·4^L triangles); the vertex bases use L + 1.
    #[arg(value_parser = crate::cli::args::usize_in(1, 7), long, default_value_t = 5)]
    level: usize,
    /// Write, per input, the per-triangle samples the fits used (centroid x, y, z, solid
    /// angle, value) as DIR/<input>.csv.
    #[arg(long)]
    samples_dir: Option<PathBuf>,
    /// Point evaluations timed per basis and term count.
    #[arg(value_parser = crate::cli::args::usize_in(1, 1 << 24), long, default_value_t = 4000)]
    timing_evals: usize,
    /// Print `{"rows": [...]}` as JSON instead of the tables.
    #[arg(long)]
    json: bool,
}

/// One row: one basis at one term count for one input.
#[derive(serde::Serialize, Clone, Debug)]
pub struct Row {
    pub input: String,
    pub terms: usize,
    pub basis: String,
    /// Coefficients actually kept (SH: (l + 1)², at most `terms`).
    pub kept: usize,
    pub e_l2_percent: f64,
    pub e_l1_percent: f64,
    pub eval_us: f64,
}

/// A named directional function on the sphere.
struct SphereFn {
    name: String,
    f: Box<dyn Fn(DVec3) -> f64 + Sync>,
}

fn functions(inputs: &[String]) -> anyhow::Result<Vec<SphereFn>> {
    let mut paths: Vec<String> = Vec::new();
    for i in inputs {
        let p = Path::new(i);
        if p.is_dir() {
            let mut ies: Vec<String> = std::fs::read_dir(p)
                .with_context(|| format!("reading {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|q| q.extension().is_some_and(|x| x.eq_ignore_ascii_case("ies")))
                .map(|q| q.display().to_string())
                .collect();
            ies.sort();
            anyhow::ensure!(
                !ies.is_empty(),
                "{}: no .ies files in the folder",
                p.display()
            );
            paths.extend(ies);
        } else {
            paths.push(i.clone());
        }
    }
    let grid = waverad::spectrum::WavelengthGrid::VISIBLE_80;
    let wi = tilted(45.0);
    let mut out = Vec::new();
    for s in paths {
        let input = Input::parse(&s)?;
        let file_name = |p: &Path| {
            p.file_name()
                .map_or_else(|| s.clone(), |n| n.to_string_lossy().into_owned())
        };
        let f: SphereFn = match input {
            Input::Edf(path) => {
                let (ies, _) = waverad::io::ies::read(&path, &Limits::default())?;
                SphereFn {
                    name: format!("{} candela", file_name(&path)),
                    f: Box::new(move |d| ies.candela(d)),
                }
            }
            Input::Phase(spec) => {
                let p = waverad::phase::PhaseFunction::parse(&spec)?;
                let axis = tilted(30.0);
                SphereFn {
                    name: format!("{spec} about θ=30°"),
                    f: Box::new(move |d| p.eval(d.dot(axis).clamp(-1.0, 1.0))),
                }
            }
            Input::Brdf(spec) if Path::new(&spec).is_file() => {
                let path = PathBuf::from(&spec);
                let rgl = waverad::io::rgl::RglBsdf::read(&path, &Limits::default())
                    .with_context(|| format!("reading {spec}"))?;
                SphereFn {
                    name: format!("{} luminance θi=45°", file_name(&path)),
                    f: Box::new(move |d| {
                        if d.z <= 0.0 {
                            0.0
                        } else {
                            linear_srgb_to_xyz(rgl.eval_rgb(wi, d))[1]
                        }
                    }),
                }
            }
            Input::Brdf(spec) => {
                let model = waverad::brdf::AnalyticBrdf::parse(&spec, grid)?;
                SphereFn {
                    name: format!("{spec} luminance θi=45°"),
                    f: Box::new(move |d| {
                        if d.z <= 0.0 {
                            return 0.0;
                        }
                        let mut v = vec![0.0; grid.len];
                        model.eval(wi, d, &mut v);
                        waverad::sampling::luminance(&v, Some(grid))[0]
                    }),
                }
            }
            Input::Spectrum(_) | Input::Asset(_) => anyhow::bail!(
                "{s}: a spectrum or an asset is not a directional function (give an IES file, a BRDF or a phase function)"
            ),
        };
        out.push(f);
    }
    Ok(out)
}

/// The N-term reconstruction of `coeffs` ranked by `|c|·norm` (every norm 1 when `None`):
/// the kept coefficients, the rest zero.
fn keep_n(coeffs: &[f64], norms: Option<&[f64]>, n: usize) -> Vec<f64> {
    let mut order: Vec<usize> = (0..coeffs.len()).collect();
    let key = |i: usize| coeffs[i].abs() * norms.map_or(1.0, |w| w[i]);
    order.sort_by(|&a, &b| key(b).total_cmp(&key(a)).then(a.cmp(&b)));
    let mut kept = vec![0.0; coeffs.len()];
    for &i in order.iter().take(n) {
        kept[i] = coeffs[i];
    }
    kept
}

/// Mean microseconds of `eval` over `dirs`.
fn time_us(dirs: &[DVec3], mut eval: impl FnMut(DVec3) -> f64) -> f64 {
    let t0 = Instant::now();
    let mut acc = 0.0;
    for &d in dirs {
        acc += eval(d);
    }
    std::hint::black_box(acc);
    t0.elapsed().as_secs_f64() * 1e6 / dirs.len().max(1) as f64
}

/// The rows for every input, basis and term count.
///
/// # Errors
/// An input that does not read, or a samples file that cannot be written.
pub fn rows(a: &Args) -> anyhow::Result<Vec<Row>> {
    let fns = functions(&a.inputs)?;
    let bar = crate::cli::progress_bar(fns.len() + 2);
    let level = a.level;
    let mesh = SphereMesh::shared(Domain::Sphere, level);
    let areas = mesh.leaf_areas().to_vec();
    bar.set_message(format!("vertex bases at level {}", level + 1));
    let vm = VertexMesh::new(level + 1);
    let norms: Vec<Vec<f64>> = VertexBasis::ALL.iter().map(|&b| vm.atom_norms(b)).collect();
    bar.inc(1);
    // SH: ∫_T Y_k for every triangle, up to the largest order asked for.
    let lmax_of = |n: usize| ((n as f64).sqrt().floor() as usize).max(1) - 1;
    let top = a.terms.iter().map(|&n| lmax_of(n)).max().unwrap_or(0);
    bar.set_message(format!("harmonics to order {top}"));
    let sh = ShBasis::new(top);
    let k = sh.len();
    let tris = mesh.leaf_triangles();
    let y_int: Vec<f64> = tris
        .par_iter()
        .zip(&areas)
        .flat_map_iter(|(t, area)| {
            let pts = stratified_points(t, 3);
            let mut row = vec![0.0; k];
            let mut y = vec![0.0; k];
            for p in &pts {
                sh.eval(*p, &mut y);
                for (r, v) in row.iter_mut().zip(&y) {
                    *r += v * area / pts.len() as f64;
                }
            }
            row
        })
        .collect();
    bar.inc(1);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(2026);
    let dirs: Vec<DVec3> = (0..a.timing_evals)
        .map(|_| Domain::Sphere.sample_uniform([rng.random(), rng.random()]))
        .collect();
    let mut out = Vec::new();
    for sf in &fns {
        bar.set_message(sf.name.clone());
        let table = directional_from_fn(
            waverad::quantity::directional::QuantityKind::Edf,
            Domain::Sphere,
            level,
            3,
            |d| vec![(sf.f)(d)],
        );
        let leaves: Vec<f64> = table.leaves.iter().map(|v| v[0]).collect();
        if let Some(dir) = &a.samples_dir {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let mut csv = String::from("x,y,z,solid_angle_sr,value\n");
            for ((t, w), v) in tris.iter().zip(&areas).zip(&leaves) {
                let c = t.centroid();
                csv.push_str(&format!("{},{},{},{w},{v}\n", c.x, c.y, c.z));
            }
            let path = dir.join(format!("{}.csv", slug(&sf.name)));
            waverad::io::write_atomic(&path, csv.as_bytes())
                .with_context(|| format!("writing {}", path.display()))?;
        }
        let errors = |approx: &[f64]| RelativeErrors::between(&leaves, approx, Some(&areas));
        // Haar.
        let haar = mesh.analyze(&leaves);
        // Vertex bases: hat-weighted averages at the level-(L + 1) vertices (point samples
        // would miss a peak narrower than a triangle, and take the horizon's step at face
        // value).
        let samples = vm.hat_averages(&sf.f, 3);
        let vertex_coeffs: Vec<Vec<f64>> = VertexBasis::ALL
            .iter()
            .map(|&b| vm.analyze(b, &samples))
            .collect();
        // SH projection: c_k = Σ_T f_T ∫_T Y_k.
        let mut c_sh = vec![0.0; k];
        for (f, row) in leaves.iter().zip(y_int.chunks_exact(k)) {
            for (c, y) in c_sh.iter_mut().zip(row) {
                *c += f * y;
            }
        }
        for &n in &a.terms {
            let push =
                |out: &mut Vec<Row>, basis: &str, kept: usize, e: RelativeErrors, us: f64| {
                    out.push(Row {
                        input: sf.name.clone(),
                        terms: n,
                        basis: basis.into(),
                        kept,
                        e_l2_percent: e.e_l2_percent,
                        e_l1_percent: e.e_l1_percent,
                        eval_us: us,
                    });
                };
            let kept = keep_n(&haar, None, n);
            let approx = mesh.synthesize(&kept);
            let mut pw = vec![
                PathWeight {
                    index: 0,
                    weight: 0.0
                };
                3 * level + 1
            ];
            let us = time_us(&dirs, |d| {
                let m = mesh.path_weights(d, &mut pw).unwrap_or(0);
                pw[..m]
                    .iter()
                    .map(|w| w.weight * kept[w.index as usize])
                    .sum()
            });
            push(&mut out, "haar", n.min(haar.len()), errors(&approx), us);
            for (bi, &b) in VertexBasis::ALL.iter().enumerate() {
                let kept = keep_n(&vertex_coeffs[bi], Some(&norms[bi]), n);
                let fine = vm.triangle_averages(&vm.synthesize(b, &kept));
                let fine_areas = vm.triangle_areas();
                let approx: Vec<f64> = fine
                    .chunks_exact(4)
                    .zip(fine_areas.chunks_exact(4))
                    .map(|(v, w)| {
                        v.iter().zip(w).map(|(a, b)| a * b).sum::<f64>() / w.iter().sum::<f64>()
                    })
                    .collect();
                let mut scratch = vm.scratch();
                let us = time_us(&dirs, |d| vm.eval_at(b, &kept, d, &mut scratch));
                push(&mut out, b.name(), n.min(vm.len()), errors(&approx), us);
            }
            let l = lmax_of(n);
            let kk = (l + 1) * (l + 1);
            let approx: Vec<f64> = y_int
                .chunks_exact(k)
                .zip(&areas)
                .map(|(row, area)| {
                    row[..kk].iter().zip(&c_sh).map(|(y, c)| y * c).sum::<f64>() / area
                })
                .collect();
            let basis_l = ShBasis::new(l);
            let mut y = vec![0.0; kk];
            let us = time_us(&dirs, |d| {
                basis_l.eval(d, &mut y);
                y.iter().zip(&c_sh).map(|(a, b)| a * b).sum()
            });
            push(&mut out, "sh", kk, errors(&approx), us);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(out)
}

/// The waverad basis (not `sh`) that `choice` prefers among one input's rows at one term
/// count; ties go to the earlier row.
#[must_use]
pub fn choose(rows: &[Row], choice: SphereCriterion) -> Option<&Row> {
    let score = |r: &Row| choice.score(r.e_l2_percent, r.eval_us);
    rows.iter()
        .filter(|r| r.basis != "sh")
        .fold(None, |best: Option<&Row>, r| match best {
            Some(b) if score(b) <= score(r) => Some(b),
            _ => Some(r),
        })
}

/// `waverad report sphere-bases`.
///
/// # Errors
/// See [`rows`].
pub fn run(a: Args) -> anyhow::Result<()> {
    let rows = rows(&a)?;
    if a.json {
        return crate::cli::print_json(&serde_json::json!({ "rows": rows }));
    }
    let bases = ["haar", "linear", "butterfly", "sh"];
    println!(
        "e(L2) % at equal kept terms against the level-{} triangle averages (µs per point evaluation)\n",
        a.level
    );
    println!(
        "| input | terms | haar | linear | butterfly | sh | most accurate (its e(L2) / sh) | best per µs (e(L2) × µs) |"
    );
    println!("|---|---:|---:|---:|---:|---:|---|---|");
    for chunk in rows.chunks(bases.len()) {
        let cell = |b: &str| {
            chunk.iter().find(|r| r.basis == b).map_or("—".into(), |r| {
                format!("{:.3} ({:.2})", r.e_l2_percent, r.eval_us)
            })
        };
        let sh = chunk
            .iter()
            .find(|r| r.basis == "sh")
            .map_or(f64::NAN, |r| r.e_l2_percent);
        let accurate = choose(chunk, SphereCriterion::Accuracy);
        let per_us = choose(chunk, SphereCriterion::AccuracyPerUs);
        println!(
            "| {} | {} | {} | {} | {} | {} | {} {:.2} | {} |",
            chunk[0].input,
            chunk[0].terms,
            cell("haar"),
            cell("linear"),
            cell("butterfly"),
            cell("sh"),
            accurate.map_or("—", |r| r.basis.as_str()),
            accurate.map_or(f64::NAN, |r| r.e_l2_percent / sh),
            per_us.map_or("—", |r| r.basis.as_str()),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(inputs: &[&str], terms: &[usize], level: usize) -> Args {
        Args {
            inputs: inputs.iter().map(|s| s.to_string()).collect(),
            terms: terms.to_vec(),
            level,
            samples_dir: None,
            timing_evals: 50,
            json: true,
        }
    }

    #[test]
    fn every_basis_is_exact_where_it_must_be() {
        // A constant (isotropic HG) is exact in every basis from its coarsest terms: Haar's
        // 8 scaling coefficients, the 6 coarse vertex coefficients, SH order 0. Rayleigh's
        // 1 + μ² lies in the harmonics of order ≤ 2 (9 terms): SH fits the table's averages
        // to the quadrature's precision. Haar with every coefficient is the table itself.
        let rows = rows(&args(&["hg:g=0", "rayleigh"], &[8, 9, 4, 128], 2)).unwrap();
        assert_eq!(rows.len(), 2 * 4 * 4);
        let get = |input: &str, terms: usize, basis: &str| {
            rows.iter()
                .find(|r| r.input.starts_with(input) && r.terms == terms && r.basis == basis)
                .unwrap_or_else(|| panic!("{input} {terms} {basis}"))
                .clone()
        };
        for b in ["haar", "linear", "butterfly", "sh"] {
            let r = get("hg:g=0 ", 8, b);
            assert!(r.e_l2_percent < 1e-9, "{b}: {}", r.e_l2_percent);
            assert!(r.eval_us.is_finite() && r.eval_us > 0.0);
        }
        assert_eq!(get("hg:g=0 ", 8, "sh").kept, 4);
        let sh9 = get("rayleigh", 9, "sh");
        let sh4 = get("rayleigh", 4, "sh");
        assert_eq!((sh9.kept, sh4.kept), (9, 4));
        assert!(
            sh9.e_l2_percent < 0.05 * sh4.e_l2_percent,
            "{} vs {}",
            sh9.e_l2_percent,
            sh4.e_l2_percent
        );
        assert!(get("rayleigh", 128, "haar").e_l2_percent < 1e-9);
        // More terms never hurt a basis whose terms are ranked by their exact contribution.
        assert!(
            get("rayleigh", 128, "linear").e_l2_percent
                <= get("rayleigh", 9, "linear").e_l2_percent
        );
    }

    #[test]
    fn the_choice_weighs_accuracy_or_accuracy_per_microsecond() {
        let row = |basis: &str, e: f64, us: f64| Row {
            input: "x".into(),
            terms: 64,
            basis: basis.into(),
            kept: 64,
            e_l2_percent: e,
            e_l1_percent: e,
            eval_us: us,
        };
        let rows = [
            row("haar", 2.0, 0.25),
            row("linear", 1.0, 2.0),
            row("butterfly", 0.9, 8.0),
            row("sh", 0.1, 0.2),
        ];
        // SH is the peer, never the choice.
        assert_eq!(
            choose(&rows, SphereCriterion::Accuracy).unwrap().basis,
            "butterfly"
        );
        // 2.0·0.25 = 0.5 < 1.0·2.0 < 0.9·8.0.
        assert_eq!(
            choose(&rows, SphereCriterion::AccuracyPerUs).unwrap().basis,
            "haar"
        );
        assert!(choose(&rows[3..], SphereCriterion::Accuracy).is_none());
    }

    #[test]
    fn spectra_are_refused_by_name() {
        let e = rows(&args(&["cie:D65"], &[8], 1))
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("cie:D65") && e.contains("not a directional function"),
            "{e}"
        );
    }
}
