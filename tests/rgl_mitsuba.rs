//! `RglBsdf` against Mitsuba 3's `measured` plugin on the RGL files of `../shared/data`.
//!
//! Reference values: tests/data/rgl_mitsuba.json, written by tools/export_rgl_mitsuba.py
//! (Mitsuba 3.9.1, `scalar_rgb`): per file, 1024 seeded direction pairs in the upper hemisphere
//! (uniform, near-grazing and near-mirror) with Mitsuba's `eval` (which includes `cos θ_o`) and
//! `pdf`. Mitsuba computes in float32, waverad in float64 from the same float32 inputs.
//!
//! Tolerance: `|ours − mitsuba| ≤ 1e-3 · |mitsuba| + ABS_FLOOR`, with an absolute floor for
//! values near zero, where float32 cancellation in Mitsuba dominates the relative error.

use waverad::io::Limits;
use waverad::io::rgl::{DVec3, RglBsdf};

const REL_TOL: f64 = 1e-3;
/// Absolute floor in 1/sr (values of `f_r cos θ_o` are of order 0.01 to 10).
const ABS_FLOOR: f64 = 1e-6;

mod common;

/// Numbers of a flat float32 array (written as shortest float32 decimals).
fn f32_array(v: &serde_json::Value, key: &str) -> Vec<f64> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("`{key}` is not an array"))
        .iter()
        .map(|x| f64::from(x.as_f64().expect("a number") as f32))
        .collect()
}

fn dirs(flat: &[f64]) -> Vec<DVec3> {
    flat.chunks_exact(3)
        .map(|c| DVec3::new(c[0], c[1], c[2]))
        .collect()
}

/// Largest `|a − b| / |b|` over the pairs where `|b|` is above the floor, and whether every
/// pair is within tolerance.
struct Agreement {
    max_rel: f64,
    /// Largest `|a − b|` where `|b|` is at or below the relative-error threshold.
    max_abs_small: f64,
    worst: String,
    failures: Vec<String>,
}

impl Agreement {
    fn new() -> Self {
        Agreement {
            max_rel: 0.0,
            max_abs_small: 0.0,
            worst: String::new(),
            failures: Vec::new(),
        }
    }

    fn check(&mut self, ours: f64, theirs: f64, what: impl Fn() -> String) {
        let err = (ours - theirs).abs();
        if theirs.abs() > 1e3 * ABS_FLOOR {
            let rel = err / theirs.abs();
            if rel > self.max_rel {
                self.max_rel = rel;
                self.worst = what();
            }
        } else {
            self.max_abs_small = self.max_abs_small.max(err);
        }
        if err.is_nan() || err > REL_TOL * theirs.abs() + ABS_FLOOR {
            self.failures
                .push(format!("{}: ours {ours:e}, Mitsuba {theirs:e}", what()));
        }
    }
}

#[test]
fn rgl_matches_mitsuba() {
    let Some(dir) = common::shared("brdf/rgl") else {
        return;
    };
    let text = std::fs::read_to_string(common::fixture_path("rgl_mitsuba.json"))
        .expect("tests/data/rgl_mitsuba.json");
    let json: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    assert_eq!(json["eval_includes_cosine"], serde_json::Value::Bool(true));
    let files = json["files"].as_array().expect("`files`");
    assert!(files.len() >= 7, "{} files", files.len());

    let mut failures = Vec::new();
    for entry in files {
        let name = entry["file"].as_str().expect("`file`");
        let bsdf =
            RglBsdf::read(dir.join(name), &Limits::default()).unwrap_or_else(|e| panic!("{e}"));
        assert!(bsdf.is_isotropic(), "{name}");
        assert_eq!(bsdf.wavelengths_nm(), None, "{name}");
        let wi = dirs(&f32_array(entry, "wi"));
        let wo = dirs(&f32_array(entry, "wo"));
        let eval = f32_array(entry, "eval");
        let pdf = f32_array(entry, "pdf");
        assert!(wi.len() >= 1000 && wi.len() == wo.len(), "{name}");
        assert_eq!(eval.len(), 3 * wi.len());
        assert_eq!(pdf.len(), wi.len());

        let mut with_cos = Agreement::new();
        let mut no_cos = Agreement::new();
        let mut density = Agreement::new();
        for (p, (&a, &b)) in wi.iter().zip(&wo).enumerate() {
            let ours = bsdf.eval_rgb_cos(a, b);
            let f = bsdf.eval_rgb(a, b);
            let what = |c: usize| move || format!("{name} pair {p} channel {c}");
            for c in 0..3 {
                let theirs = eval[3 * p + c];
                with_cos.check(ours[c], theirs, what(c));
                no_cos.check(f[c] * b.z, theirs, what(c));
            }
            density.check(bsdf.pdf(a, b), pdf[p], || format!("{name} pair {p} pdf"));
        }
        println!(
            "{name}: max relative error eval {:.2e} ({}), eval_rgb·cos {:.2e}, pdf {:.2e} ({}); \
             max absolute error of eval where |Mitsuba| ≤ {:.0e}: {:.1e}",
            with_cos.max_rel,
            with_cos.worst,
            no_cos.max_rel,
            density.max_rel,
            density.worst,
            1e3 * ABS_FLOOR,
            with_cos.max_abs_small
        );
        failures.extend(with_cos.failures);
        failures.extend(no_cos.failures);
        failures.extend(density.failures);
    }
    assert!(
        failures.is_empty(),
        "{} disagreements, first: {:#?}",
        failures.len(),
        &failures[..failures.len().min(10)]
    );
}
