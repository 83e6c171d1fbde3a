//! Tests of the sphere view: geometry against direct computations, the colour maps against
//! matplotlib's published table entries, plane cuts against a brute-force triangle search,
//! the camera's projection against its ray, and the widget in egui_kittest with wgpu
//! (snapshots under app/tests/snapshots/sphere_*.png; a drag of the incoming gizmo).

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use waverad::wavelet::octa::Domain;
use waverad::wavelet::sphere::triangles;

use super::camera::OrbitCamera;
use super::colour::ColourScale;
use super::mesh;
use super::*;
use crate::gui::test_gpu;

fn rng() -> rand_pcg::Pcg64 {
    rand_pcg::Pcg64::seed_from_u64(0x5f3e_1a7c)
}

fn random_data(domain: Domain, level: usize, seed: u64) -> SphereData {
    let mut r = rand_pcg::Pcg64::seed_from_u64(seed);
    SphereData {
        domain,
        level,
        values: (0..domain.count(level))
            .map(|_| r.random_range(0.0f32..2.0))
            .collect(),
        label: "random".into(),
        unit: "".into(),
    }
}

#[test]
fn colour_maps_match_matplotlib_table_entries() {
    // Entries 0, 128 and 255 of matplotlib's _viridis_data / _magma_data, as 8-bit sRGB
    // (#440154, #21918c, #fde725; #000004, #b73779, #fcfdbf).
    let cases = [
        (ColourMap::Viridis, 0.0, [68, 1, 84]),
        (ColourMap::Viridis, 128.0 / 255.0, [33, 145, 140]),
        (ColourMap::Viridis, 1.0, [253, 231, 37]),
        (ColourMap::Magma, 0.0, [0, 0, 4]),
        (ColourMap::Magma, 128.0 / 255.0, [183, 55, 121]),
        (ColourMap::Magma, 1.0, [252, 253, 191]),
    ];
    for (map, t, want) in cases {
        let got = map.rgb(t);
        for c in 0..3 {
            assert!(
                (got[c] as i32 - want[c]).abs() <= 2,
                "{} at {t}: {got:?} vs {want:?}",
                map.name()
            );
        }
    }
    assert_eq!(
        ColourMap::Viridis.rgb(f64::NAN),
        ColourMap::Viridis.rgb(0.0)
    );
    assert_eq!(ColourMap::Magma.rgb(7.0), ColourMap::Magma.rgb(1.0));
}

#[test]
fn colour_scales_map_their_ends_and_ticks_in_order() {
    let vals = [0.5f32, 2.0, 40.0, f32::NAN, 3.0];
    let lin = ColourScale::covering(vals.iter(), false);
    assert_eq!((lin.lo, lin.hi), (0.0, 40.0));
    assert_eq!(lin.t(20.0), 0.5);
    let ticks = lin.ticks();
    assert_eq!(
        ticks.iter().map(|t| t.0).collect::<Vec<_>>(),
        vec![0.0, 10.0, 20.0, 30.0, 40.0]
    );
    let log = ColourScale::covering(vals.iter(), true);
    assert!((log.lo - 0.5).abs() < 1e-12 && (log.hi - 40.0).abs() < 1e-12);
    // log10(5/0.5) / log10(40/0.5)
    let want = 1.0 / 80f64.log10();
    assert!((log.t(5.0) - want).abs() < 1e-12);
    assert_eq!(
        log.ticks().iter().map(|t| t.0).collect::<Vec<_>>(),
        vec![1.0, 10.0]
    );
    assert_eq!(log.t(0.0), 0.0);
    // A scale over a 10-decade range is cut to 4 decades below the maximum.
    let wide = ColourScale::covering([1e-10f32, 1.0].iter(), true);
    assert!((wide.lo - 1e-4).abs() < 1e-12);
}

#[test]
fn patches_sit_at_their_radius_inside_their_triangle() {
    for domain in [Domain::Sphere, Domain::Hemisphere] {
        let level = 2;
        let d = random_data(domain, level, 3);
        let tris = triangles(domain, level);
        let colours = vec![[1.0; 4]; tris.len()];
        let v = mesh::surface(domain, level, &d.values, &colours, false);
        let n = mesh::tessellation(level);
        let per = n * n * 3;
        assert_eq!(v.len(), tris.len() * per);
        for (i, t) in tris.iter().enumerate() {
            for x in &v[i * per..(i + 1) * per] {
                let p = DVec3::from_array(x.pos.map(f64::from));
                assert!((p.length() - d.values[i] as f64).abs() < 1e-5);
                assert!(
                    t.contains(p.normalize(), 1e-6),
                    "vertex outside its triangle"
                );
            }
        }
    }
}

#[test]
fn walls_close_exactly_the_steps() {
    // Equal radii: no walls on the sphere; on the hemisphere only the rim (4·2^L edges).
    let level = 2;
    let n = mesh::tessellation(level);
    for (domain, rim_edges) in [(Domain::Sphere, 0), (Domain::Hemisphere, 4 << level)] {
        let count = domain.count(level);
        let v = mesh::surface(
            domain,
            level,
            &vec![1.0; count],
            &vec![[1.0; 4]; count],
            true,
        );
        assert_eq!(v.len(), count * n * n * 3 + rim_edges * n * 3);
    }
    // All radii different: every inner edge (3F/2 on the sphere) gets a wall of n quads.
    let d = random_data(Domain::Sphere, level, 5);
    let count = d.values.len();
    let v = mesh::surface(
        Domain::Sphere,
        level,
        &d.values,
        &vec![[1.0; 4]; count],
        true,
    );
    assert_eq!(v.len(), count * n * n * 3 + count * 3 / 2 * n * 6);
}

#[test]
fn smooth_lobes_pass_through_their_corner_means() {
    let level = 2;
    let d = random_data(Domain::Hemisphere, level, 11);
    let tris = triangles(Domain::Hemisphere, level);
    let corners = mesh::corner_radii(Domain::Hemisphere, level, &d.values);
    // Independent reference: at each corner, the solid-angle weighted mean over every
    // triangle that has that vertex (found by distance).
    for (t, c) in tris.iter().zip(&corners) {
        for (k, v) in t.v.iter().enumerate() {
            let (mut s, mut w) = (0.0, 0.0);
            for (u, &r) in tris.iter().zip(&d.values) {
                if u.v.iter().any(|x| x.distance(*v) < 1e-9) {
                    s += u.solid_angle() * r as f64;
                    w += u.solid_angle();
                }
            }
            assert!((c[k] as f64 - s / w).abs() < 1e-5);
        }
    }
    // The drawn surface's vertices lie at the radius the picking uses.
    let v = mesh::smooth_surface(
        Domain::Hemisphere,
        level,
        &corners,
        &vec![[1.0; 4]; tris.len()],
    );
    for x in v.iter().step_by(7) {
        let p = DVec3::from_array(x.pos.map(f64::from));
        let r = mesh::smooth_radius(Domain::Hemisphere, level, &corners, p).expect("inside");
        assert!(
            (p.length() - r).abs() < 2e-3 * r.max(1.0),
            "{} vs {r}",
            p.length()
        );
    }
}

#[test]
fn wireframe_draws_every_edge_once() {
    for level in 0..3 {
        let f = Domain::Sphere.count(level);
        let v = mesh::wireframe(Domain::Sphere, level, 4, [1.0; 4], |_, _| 1.0);
        assert_eq!(v.len(), f * 3 / 2 * 4 * 2);
        let f = Domain::Hemisphere.count(level);
        let rim = 4 << level;
        let v = mesh::wireframe(Domain::Hemisphere, level, 4, [1.0; 4], |_, _| 1.0);
        assert_eq!(v.len(), (f * 3 + rim) / 2 * 4 * 2);
    }
}

#[test]
fn plane_cuts_match_a_brute_force_search() {
    for (domain, plane) in [
        (Domain::Sphere, PolarPlane::C0C180),
        (Domain::Sphere, PolarPlane::C90C270),
        (Domain::Hemisphere, PolarPlane::Incidence { phi_rad: 0.7 }),
    ] {
        let d = random_data(domain, 3, 9);
        let tris = triangles(domain, 3);
        let c = plane_curve(&d, plane, "x");
        assert_eq!(c.angles_deg.len(), c.values.len());
        let want = if domain == Domain::Sphere { 361 } else { 181 };
        assert_eq!(c.angles_deg.len(), want);
        for (a, v) in c.angles_deg.iter().zip(&c.values) {
            let dir = plane.direction(*a);
            let ok: Vec<f64> = tris
                .iter()
                .enumerate()
                .filter(|(_, t)| t.contains(dir, 1e-9))
                .map(|(i, _)| d.values[i] as f64)
                .collect();
            assert!(ok.contains(v), "{plane:?} at {a}°: {v} not in {ok:?}");
        }
    }
    // Photometric planes: 0° is the nadir, +90° is C0 (+x) or C90 (+y).
    assert!(
        PolarPlane::C0C180
            .direction(0.0)
            .abs_diff_eq(-DVec3::Z, 1e-12)
    );
    assert!(
        PolarPlane::C0C180
            .direction(90.0)
            .abs_diff_eq(DVec3::X, 1e-12)
    );
    assert!(
        PolarPlane::C90C270
            .direction(-90.0)
            .abs_diff_eq(-DVec3::Y, 1e-12)
    );
}

#[test]
fn camera_rays_pass_through_projected_points() {
    let mut r = rng();
    let rect = egui::Rect::from_min_size(egui::pos2(10.0, 20.0), egui::vec2(400.0, 300.0));
    for _ in 0..50 {
        let cam = OrbitCamera {
            yaw: r.random_range(-3.0..3.0),
            pitch: r.random_range(-1.4..1.4),
            distance: r.random_range(2.0..8.0),
            ..OrbitCamera::default()
        };
        let p = DVec3::new(
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        );
        let s = cam.project(p, rect).expect("in front of the eye");
        let ray = cam.ray(s, rect);
        let t = (p - ray.origin).dot(ray.dir);
        assert!(
            ray.at(t).distance(p) < 1e-3,
            "ray misses the point by {}",
            ray.at(t).distance(p)
        );
    }
}

#[test]
fn picking_a_round_lobe_finds_the_direction_facing_the_eye() {
    let cam = OrbitCamera::default();
    let rect = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(300.0, 300.0));
    let ray = cam.ray(rect.center(), rect);
    let d = mesh::pick_star(&ray, 1.0, |_| Some(0.5)).expect("hits");
    let want = cam.eye().as_dvec3().normalize();
    assert!(d.abs_diff_eq(want, 1e-4), "{d} vs {want}");
    // Outside the domain everywhere: no hit.
    assert!(mesh::pick_star(&ray, 1.0, |_| None).is_none());
}

/// A downlight-like lobe from the bundled IES file at level 4 (candela at triangle
/// centroids), a "compressed" copy averaged over level-2 parents, and their relative error.
fn luminaire_data() -> (SphereData, SphereData, SphereData) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/luminaires/waverad_downlight.ies");
    let (ies, _) =
        waverad::io::ies::read(&path, &waverad::io::Limits::default()).expect("bundled IES");
    let level = 4;
    let values: Vec<f32> = triangles(Domain::Sphere, level)
        .iter()
        .map(|t| ies.candela(t.centroid()) as f32)
        .collect();
    let coarse: Vec<f32> = values
        .chunks(16)
        .flat_map(|c| {
            let m = c.iter().sum::<f32>() / 16.0;
            std::iter::repeat_n(m, 16)
        })
        .collect();
    let max = values.iter().fold(0.0f32, |a, &b| a.max(b));
    let err: Vec<f32> = values
        .iter()
        .zip(&coarse)
        .map(|(a, b)| (a - b).abs() / max)
        .collect();
    let mk = |values, label: &str, unit: &str| SphereData {
        domain: Domain::Sphere,
        level,
        values,
        label: label.into(),
        unit: unit.into(),
    };
    (
        mk(values, "luminous intensity", "cd"),
        mk(coarse, "luminous intensity", "cd"),
        mk(err, "relative error", ""),
    )
}

/// A glossy BRDF-like lobe on the hemisphere around the mirror direction of `wi`.
fn brdf_data(wi: DVec3) -> SphereData {
    let level = 4;
    let mirror = DVec3::new(-wi.x, -wi.y, wi.z);
    SphereData {
        domain: Domain::Hemisphere,
        level,
        values: triangles(Domain::Hemisphere, level)
            .iter()
            .map(|t| (0.1 + 2.0 * (20.0 * (t.centroid().dot(mirror) - 1.0)).exp()) as f32)
            .collect(),
        label: "BRDF".into(),
        unit: "1/sr".into(),
    }
}

struct TestApp {
    view: SphereView,
    incoming_changes: Vec<DVec3>,
    picks: Vec<DVec3>,
}

impl eframe::App for TestApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        egui::CentralPanel::default().show(ui, |ui| {
            let r = self.view.ui(ui);
            self.incoming_changes.extend(r.incoming_changed);
            self.picks.extend(r.picked);
        });
    }
}

fn harness(
    size: egui::Vec2,
    setup: impl FnOnce(&mut SphereView) + 'static,
) -> egui_kittest::Harness<'static, TestApp> {
    test_gpu::builder().with_size(size).build_eframe(move |cc| {
        let mut view = SphereView::new(cc.wgpu_render_state.as_ref());
        setup(&mut view);
        TestApp {
            view,
            incoming_changes: Vec::new(),
            picks: Vec::new(),
        }
    })
}

#[test]
fn snapshot_luminaire_lobes_side_by_side_with_polar_plot() {
    let mut h = harness(egui::vec2(1100.0, 560.0), |v| {
        let (o, c, e) = luminaire_data();
        v.set_data(o, Some(c));
        v.set_error(Some(e));
    });
    h.run();
    test_gpu::snapshot(&mut h, "sphere_lobe_side_by_side");
}

#[test]
fn snapshot_error_sphere_with_wireframe() {
    let mut h = harness(egui::vec2(760.0, 620.0), |v| {
        let (o, c, e) = luminaire_data();
        v.set_data(o, Some(c));
        v.set_error(Some(e));
        let opt = v.options_mut();
        opt.shape = Shape::Sphere;
        opt.colouring = Colouring::RelativeError;
        opt.compare = Compare::Compressed;
        opt.map = ColourMap::Magma;
        opt.log_scale = true;
        opt.wireframe = true;
        opt.wire_level = 2;
        opt.polar = false;
    });
    h.run();
    test_gpu::snapshot(&mut h, "sphere_error_wireframe");
}

#[test]
fn dragging_the_gizmo_reports_a_new_incoming_direction() {
    let wi = DVec3::new(0.5, 0.0, 0.8).normalize();
    let mut h = harness(egui::vec2(900.0, 560.0), move |v| {
        v.set_data(brdf_data(wi), None);
        v.set_incoming(Some(wi));
        let opt = v.options_mut();
        opt.plane = PlaneChoice::Incoming;
        opt.smooth = true;
        opt.wireframe = true;
        opt.wire_level = 1;
    });
    h.run();
    test_gpu::snapshot(&mut h, "sphere_brdf_gizmo");
    let rect = h.state().view.last_rects[0];
    let handle = h.state().view.gizmo_screen(rect).expect("gizmo on screen");
    h.hover_at(handle);
    h.run();
    h.drag_at(handle);
    h.run();
    for k in 1..=6 {
        h.hover_at(handle + egui::vec2(-12.0 * k as f32, 6.0 * k as f32));
        h.run();
    }
    h.drop_at(handle + egui::vec2(-72.0, 36.0));
    h.run();
    let changes = &h.state().incoming_changes;
    assert!(!changes.is_empty(), "no incoming change reported");
    let last = *changes.last().expect("non-empty");
    assert!((last.length() - 1.0).abs() < 1e-9 && last.z >= 0.0);
    assert!(
        last.angle_between(wi) > 0.05,
        "the direction did not move: {last}"
    );
    // The view now shows the new direction, and a click elsewhere picks a surface point.
    assert_eq!(h.state().view.incoming, Some(last));
    assert!(h.state().picks.is_empty());
    let centre = rect.center();
    h.hover_at(centre);
    h.run();
    h.drag_at(centre);
    h.run();
    h.drop_at(centre);
    h.run();
    let picks = &h.state().picks;
    assert_eq!(picks.len(), 1, "one click, one pick");
    assert!(Domain::Hemisphere.contains(picks[0]));
}
