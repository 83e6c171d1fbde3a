//! The polar-plane curves of a lobe: original and compressed values along the plot plane.

use super::load::Table;
use super::outcome::{Curve, v_weights};
use super::{GRID, Kind};

use glam::DVec3;
use waverad::quantity::directional::{Compressed, Samples};
use waverad::spectrum::colour::KM_LM_PER_W;
use waverad::wavelet::nested::Compressible;

/// Polar curves: the C0–C180 and C90–C270 planes of an EDF (angle from nadir, negative on
/// the C180/C270 side, as photometric tools draw them), the incidence plane of a BRDF or a
/// phase function (signed angle from the normal / the forward direction), each for the
/// original table (when present) and the reconstruction `recon` (the compressed form's slice
/// at `incoming`, [`Compressed::slice`]), 1° steps.
pub(super) fn polar_curves<S: Compressible + Samples>(
    kind: Kind,
    table: Option<&Table<S>>,
    c: &Compressed<S>,
    recon: &[f64],
    incoming: DVec3,
) -> Vec<Curve> {
    let m = c.value_len();
    let vw = c.plan.as_ref().map(|_| v_weights(GRID));
    let vsum: f64 = vw.as_ref().map_or(1.0, |w| w.iter().sum());
    let scalar = |vals: &[f64]| -> f64 {
        match (&vw, kind) {
            (Some(w), Kind::Edf) => {
                KM_LM_PER_W * vals.iter().zip(w).map(|(a, b)| a * b).sum::<f64>()
            }
            (Some(w), _) => vals.iter().zip(w).map(|(a, b)| a * b).sum::<f64>() / vsum,
            (None, _) => vals[0],
        }
    };
    let inc_az = incoming.y.atan2(incoming.x);
    type Plane = (String, Box<dyn Fn(f64) -> DVec3>);
    let planes: Vec<Plane> = match kind {
        Kind::Edf => vec![
            (
                "C0–C180".into(),
                Box::new(|a: f64| DVec3::new(a.sin(), 0.0, -a.cos())),
            ),
            (
                "C90–C270".into(),
                Box::new(|a: f64| DVec3::new(0.0, a.sin(), -a.cos())),
            ),
        ],
        Kind::Brdf => vec![(
            "incidence plane".into(),
            Box::new(move |a: f64| {
                // Positive angles on the mirror side.
                let (s, co) = a.sin_cos();
                DVec3::new(-s * inc_az.cos(), -s * inc_az.sin(), co)
            }),
        )],
        _ => {
            let fwd = -incoming;
            let side = fwd.any_orthonormal_vector();
            vec![(
                "scattering plane".into(),
                Box::new(move |a: f64| fwd * a.cos() + side * a.sin()),
            )]
        }
    };
    let range: Vec<f64> = match kind {
        Kind::Brdf => (-89..=89).map(f64::from).collect(),
        _ => (-180..=180).map(f64::from).collect(),
    };
    let two = c.meshes.len() == 2;
    let lobe_mesh = c.meshes.last().expect("a mesh");
    let mut out = Vec::new();
    for (name, dir) in &planes {
        if let Some(t) = table {
            let n_inner = t.table.meshes.last().expect("mesh").len();
            let offset = if two {
                t.table.meshes[0]
                    .locate(incoming)
                    .map_or(0, |id| id.index as usize)
                    * n_inner
            } else {
                0
            };
            let inner = t.table.meshes.last().expect("mesh");
            let y = range
                .iter()
                .map(|a| {
                    inner
                        .locate(dir(a.to_radians()))
                        .map_or(0.0, |id| scalar(&t.leaf(offset + id.index as usize)))
                })
                .collect();
            out.push(Curve {
                name: format!("{name} original"),
                x: range.clone(),
                y,
            });
        }
        // The compressed form is piecewise constant on the finest triangles, so its value at
        // a direction is the slice's leaf there (what `Compressed::eval` gives, without the
        // evaluation layout that the live path does not build).
        let y = range
            .iter()
            .map(|a| {
                lobe_mesh.locate(dir(a.to_radians())).map_or(0.0, |id| {
                    let l = id.index as usize;
                    scalar(&recon[l * m..(l + 1) * m])
                })
            })
            .collect();
        out.push(Curve {
            name: format!("{name} compressed"),
            x: range.clone(),
            y,
        });
    }
    out
}
