//! The inspector driven as a user would (egui_kittest, with the wgpu renderer on whatever
//! adapter is present: lavapipe here): open data, move a threshold, switch views, load a bad
//! file, export and re-import an asset; snapshot images of the main views under
//! `app/tests/snapshots/` (`UPDATE_SNAPSHOTS=1` to rewrite them after looking at them).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

use super::app::{Command, Inspector, Tab};
use super::export::What;
use super::test_gpu;

fn asset(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(rel)
}

fn harness(files: Vec<PathBuf>) -> Harness<'static, Inspector> {
    let mut h = test_gpu::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_eframe(move |cc| {
            let mut app = Inspector::new(cc, &files);
            app.snapshot_mode = true;
            app.settings.preview_passes = 2;
            app
        });
    settle(&mut h);
    h
}

/// Steps frames until every job (and the preview) is done, at most 120 s.
fn settle(h: &mut Harness<'static, Inspector>) {
    let t0 = Instant::now();
    loop {
        h.step();
        let busy = h.state().busy() || h.state().preview_busy();
        if !busy {
            // One more frame so the last results are drawn.
            h.step();
            h.step();
            if !(h.state().busy() || h.state().preview_busy()) {
                break;
            }
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "jobs did not finish"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn kept(h: &Harness<'static, Inspector>) -> usize {
    let it = &h.state().items[h.state().selected];
    it.outcome.as_ref().expect("an outcome").stats.kept
}

/// A file dropped onto the window.
#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &std::path::Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

fn tmp(name: &str) -> PathBuf {
    // A fixed directory: the bad file's path shows in a snapshot.
    let d = std::env::temp_dir().join("waverad-gui-test");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn the_default_data_opens_with_a_lobe_a_spectrum_and_a_preview() {
    let mut h = harness(Vec::new());
    let s = h.state();
    assert_eq!(s.items.len(), 5, "the bundled defaults");
    for it in &s.items {
        assert!(it.error.is_none(), "{}: {:?}", it.input, it.error);
        assert!(it.outcome.is_some(), "{}", it.input);
    }
    // The first screen is the BRDF's sphere view, with its statistics.
    assert_eq!(s.selected, 0);
    h.get_by_label("kept");
    h.get_by_label("e(L2)");
    test_gpu::snapshot(&mut h, "gui_sphere");
    // The views of the default data.
    for (tab, name) in [
        (Tab::Spectrum, "gui_spectrum"),
        (Tab::Preview, "gui_preview"),
        (Tab::Error, "gui_error"),
        (Tab::Teaching, "gui_teaching"),
    ] {
        h.get_by_role_and_label(Role::Button, tab_label(tab))
            .click();
        settle(&mut h);
        assert_eq!(h.state().settings.tab, tab);
        test_gpu::snapshot(&mut h, name);
    }
    // The luminaire, as a user selects it in the asset list.
    h.get_by_role_and_label(Role::Button, "Sphere").click();
    h.get_by_label_contains("waverad_downlight.ies").click();
    settle(&mut h);
    assert_eq!(h.state().selected, 1);
    test_gpu::snapshot(&mut h, "gui_luminaire");
}

fn tab_label(t: Tab) -> &'static str {
    match t {
        Tab::Sphere => "Sphere",
        Tab::Spectrum => "Spectrum",
        Tab::Error => "Error",
        Tab::Preview => "Preview",
        Tab::Teaching => "Teaching",
    }
}

#[test]
fn moving_a_threshold_slider_changes_the_statistics_and_undo_restores_them() {
    let mut h = harness(vec![asset("assets/luminaires/waverad_downlight.ies")]);
    let before = kept(&h);
    let label_before = format!("{} of", before);
    h.get_by_label_contains(&label_before);
    // Drag the directions threshold towards larger values: fewer coefficients kept.
    let slider = h.get_by_role_and_label(Role::Slider, "directions");
    let r = slider.rect();
    let start = egui::pos2(r.left() + 0.55 * r.width(), r.center().y);
    h.drag_at(start);
    h.step();
    h.hover_at(egui::pos2(r.right() - 4.0, r.center().y));
    h.step();
    h.drop_at(egui::pos2(r.right() - 4.0, r.center().y));
    settle(&mut h);
    let after = kept(&h);
    assert_ne!(after, before, "the statistics follow the slider");
    h.get_by_label_contains(&format!("{after} of"));
    assert_eq!(
        h.state().items[0].params.target,
        super::model::TargetMode::Thresholds
    );
    // Undo (Ctrl+Z) goes back to the ratio target and its compression.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    settle(&mut h);
    assert_eq!(kept(&h), before);
    h.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::Z,
    );
    settle(&mut h);
    assert_eq!(kept(&h), after);
}

#[test]
fn a_bad_file_shows_what_is_wrong_and_keeps_the_state() {
    let mut h = harness(vec![asset("assets/luminaires/waverad_downlight.ies")]);
    let before = kept(&h);
    let bad = tmp("broken.ies");
    std::fs::write(
        &bad,
        "IESNA:LM-63-2002\n[TEST] x\nTILT=NONE\n1 1000 1 banana\n",
    )
    .unwrap();
    // Dropped onto the window, as a user would.
    h.input_mut()
        .dropped_files
        .push(std::sync::Arc::new(Dropped(bad.clone())));
    settle(&mut h);
    let s = h.state();
    let it = s
        .items
        .iter()
        .find(|i| i.input.ends_with("broken.ies"))
        .unwrap();
    let e = it.error.clone().expect("an error");
    assert!(e.contains("broken.ies"), "{e}");
    assert!(
        s.messages
            .iter()
            .any(|(m, err)| *err && m.contains("broken.ies"))
    );
    h.get_by_label_contains("error:");
    // The luminaire is still there with its compression.
    assert!(h.state().items[0].error.is_none());
    h.get_by_label_contains("waverad_downlight.ies").click();
    settle(&mut h);
    assert_eq!(kept(&h), before);
    test_gpu::snapshot(&mut h, "gui_bad_file");
}

#[test]
fn an_exported_asset_reimports_with_the_same_statistics() {
    let mut h = harness(vec![PathBuf::from("phase:hg:g=0.6")]);
    let before = h.state().items[0].outcome.as_ref().unwrap().stats.clone();
    let out = tmp("phase.wvr");
    let stats = tmp("phase.json");
    let csv = tmp("phase.csv");
    let svg = tmp("phase.svg");
    for (w, p) in [
        (What::Asset, &out),
        (What::Stats, &stats),
        (What::Stats, &csv),
        (What::Plot, &svg),
    ] {
        h.state_mut().send(Command::Export(w, p.clone()));
        h.step();
        let m = h.state().messages.last().cloned().unwrap();
        assert!(!m.1, "{}", m.0);
    }
    let json = super::export::stats_from_json(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(json["kept"].as_u64().unwrap() as usize, before.kept);
    assert!(
        std::fs::read_to_string(&csv)
            .unwrap()
            .starts_with("name,kind,eps,kept")
    );
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<polyline"));
    // Re-import: a new entry with the same figures.
    h.state_mut()
        .send(Command::Open(out.to_string_lossy().into_owned()));
    settle(&mut h);
    let s = h.state();
    assert_eq!(s.items.len(), 2);
    let it = &s.items[1];
    assert!(it.error.is_none(), "{:?}", it.error);
    let o = it.outcome.as_ref().unwrap();
    assert_eq!(o.stats.kept, before.kept);
    assert!((o.stats.e_l2_percent - before.e_l2_percent).abs() < 1e-9);
}

#[test]
fn maximise_hides_the_side_panels_and_f11_restores_them() {
    let mut h = harness(vec![asset("assets/luminaires/waverad_downlight.ies")]);
    assert!(h.query_by_label("Compression").is_some());
    h.get_by_role_and_label(Role::Button, "Maximise").click();
    h.step();
    h.step();
    assert!(h.state().settings.maximised);
    assert!(h.query_by_label("Compression").is_none(), "panel hidden");
    assert!(h.query_by_label("Quantities").is_none(), "list hidden");
    // The lobes are still there, wider.
    h.get_by_label_contains("original");
    h.key_press(egui::Key::F11);
    h.step();
    h.step();
    assert!(!h.state().settings.maximised);
    h.get_by_label("Compression");
}

#[test]
fn clicking_the_error_against_run_time_plot_enlarges_it() {
    let mut h = harness(vec![asset("assets/luminaires/waverad_downlight.ies")]);
    // The plot draws timings, which snapshots leave out: shown here.
    h.state_mut().snapshot_mode = false;
    h.step();
    let label = h
        .get_by_label_contains("Error against run time (click to enlarge)")
        .rect();
    // The plot lies just below its label.
    let at = egui::pos2(label.center().x, label.bottom() + 60.0);
    h.drag_at(at);
    h.step();
    h.drop_at(at);
    h.step();
    h.step();
    assert!(h.state().compression_open_tradeoff());
    h.get_by_label_contains("settings tried; the line is the Pareto front");
}

#[test]
fn previews_render_a_luminaire_room_spectrum_swatches_and_a_beam_in_a_medium() {
    let mut h = harness(vec![
        asset("assets/luminaires/waverad_downlight.ies"),
        PathBuf::from("cc:red"),
        PathBuf::from("phase:hg:g=0.8"),
    ]);
    h.get_by_label_contains("waverad_downlight.ies").click();
    h.get_by_role_and_label(Role::Button, "Preview").click();
    settle(&mut h);
    let f = h.state().preview_frame.clone().expect("a frame");
    assert!(
        f.caption.contains("lighting a 4 × 4 × 3 m room"),
        "{}",
        f.caption
    );
    assert!(f.reference.is_some() && f.delta_e_stats.is_some());
    test_gpu::snapshot(&mut h, "gui_preview_luminaire");
    // A reflectance: swatches under D65, then under A as the user picks it.
    h.get_by_label_contains("ColorChecker red").click();
    settle(&mut h);
    let f = h.state().preview_frame.clone().expect("a frame");
    assert!(f.caption.contains("under CIE D65"), "{}", f.caption);
    let de65 = f.delta_e_stats.unwrap().0;
    h.get_by_role_and_label(Role::Button, "A").click();
    settle(&mut h);
    let f = h.state().preview_frame.clone().expect("a frame");
    assert!(f.caption.contains("under CIE A"), "{}", f.caption);
    assert_eq!(h.state().settings.preview_illuminant, "A");
    assert!(
        f.delta_e_stats.unwrap().0 != de65,
        "the illuminant changes the colours"
    );
    test_gpu::snapshot(&mut h, "gui_preview_swatches");
    // A phase function: a pencil beam in a medium, compressed beside the table, with the
    // forward side brighter than the backward one (HG g = 0.8).
    h.get_by_label_contains("hg:g=0.8").click();
    settle(&mut h);
    let f = h.state().preview_frame.clone().expect("a frame");
    assert!(f.caption.contains("pencil beam"), "{}", f.caption);
    assert!(f.reference.is_some() && f.delta_e_stats.is_some());
    let row = f.size[1] / 2;
    let lum = |x: usize| -> u32 {
        let i = 4 * (row * f.size[0] + x);
        f.reference.as_ref().unwrap()[i..i + 3]
            .iter()
            .map(|v| u32::from(*v))
            .sum()
    };
    let (left, right) = (lum(f.size[0] / 8), lum(f.size[0] * 7 / 8));
    assert!(left > right, "forward {left} vs backward {right}");
    test_gpu::snapshot(&mut h, "gui_preview_phase");
}

#[test]
fn a_pinned_setting_compares_side_by_side_with_the_current_one() {
    let mut h = harness(vec![asset("assets/luminaires/waverad_downlight.ies")]);
    h.get_by_role_and_label(Role::Button, "Pin as A").click();
    settle(&mut h);
    let a_kept = h.state().items[0]
        .pinned
        .as_ref()
        .expect("pinned")
        .stats
        .kept;
    // A new setting B: a higher target ratio, as the ratio field would set it.
    let mut p = h.state().items[0].params.clone();
    p.ratio = 64.0;
    h.state_mut().send(Command::SetParams {
        params: p,
        record: true,
    });
    settle(&mut h);
    let s = h.state();
    let (a, b) = (
        s.items[0].pinned.as_ref().unwrap(),
        s.items[0].outcome.as_ref().unwrap(),
    );
    assert_eq!(a.stats.kept, a_kept, "A stays as pinned");
    assert!(b.stats.kept < a_kept, "{} vs {a_kept}", b.stats.kept);
    assert!(a.refined && b.refined);
    // Both columns of statistics, both lobes.
    // (The grid's header and the polar plot's legend.)
    assert!(h.query_all_by_label("A (pinned)").count() >= 1);
    assert!(h.query_all_by_label("B (current)").count() >= 1);
    h.get_by_label_contains(&format!("{a_kept} of"));
    h.get_by_label_contains(&format!("{} of", b.stats.kept));
    test_gpu::snapshot(&mut h, "gui_ab_sphere");
    // The preview renders B against A, with the ΔE2000 between them.
    h.get_by_role_and_label(Role::Button, "Preview").click();
    settle(&mut h);
    let f = h.state().preview_frame.clone().expect("a frame");
    assert!(f.ab, "{}", f.caption);
    assert!(f.delta_e_stats.unwrap().0 > 0.0, "A and B differ");
    h.get_by_role_and_label(Role::Button, "Unpin A").click();
    settle(&mut h);
    assert!(h.state().items[0].pinned.is_none());
    assert!(!h.state().preview_frame.clone().expect("a frame").ab);
}

#[test]
fn a_large_rebuild_asks_first_and_jobs_can_be_cancelled() {
    let mut h = harness(vec![PathBuf::from("phase:hg:g=0.5")]);
    let b = h.state().items[0].built.clone().unwrap();
    let mut p = h.state().items[0].params.clone();
    p.level = 6;
    let e = b.estimate(6).unwrap();
    assert!(e.bytes > super::model::LARGE_JOB_BYTES, "{e:?}");
    h.state_mut().send(Command::AskLarge(p, e));
    h.step();
    h.step();
    h.get_by_label_contains("Level 6 holds");
    let level = h.state().items[0].params.level;
    h.get_by_role_and_label(Role::Button, &format!("Keep level {level}"))
        .click();
    h.step();
    h.step();
    assert!(h.query_by_label_contains("Level 6 holds").is_none());
    assert_eq!(h.state().items[0].params.level, level, "nothing rebuilt");
    // A load cancelled from the status bar: the entry says so, and nothing runs.
    h.state_mut().send(Command::Open(
        "brdf:plastic:color=cc:red:ks=0.2:n=20".into(),
    ));
    h.step();
    h.get_by_role_and_label(Role::Button, "Cancel").click();
    settle(&mut h);
    let it = h.state().items.last().unwrap();
    assert_eq!(it.error.as_deref(), Some("cancelled before it loaded"));
    assert!(!h.state().busy());
}

#[test]
fn teaching_steps_through_the_octahedral_levels_of_a_lobe() {
    let mut h = harness(vec![asset("assets/luminaires/waverad_downlight.ies")]);
    h.get_by_role_and_label(Role::Button, "Teaching").click();
    settle(&mut h);
    h.get_by_label("Sphere (octahedral levels)").click();
    h.step();
    h.step();
    h.get_by_label_contains("Level 0: the octahedron's faces");
    h.get_by_label_contains("level 4:");
    // The level slider of the teaching view (the compression panel has one too): to the end.
    let slider = h
        .get_all_by_role_and_label(Role::Slider, "level")
        .map(|n| n.rect())
        .find(|r| r.left() < 900.0)
        .expect("the teaching level slider");
    h.drag_at(egui::pos2(slider.left() + 4.0, slider.center().y));
    h.step();
    h.hover_at(egui::pos2(slider.right() - 2.0, slider.center().y));
    h.step();
    h.drop_at(egui::pos2(slider.right() - 2.0, slider.center().y));
    h.step();
    h.step();
    h.get_by_label_contains("Level 4 of 4: the finest triangles");
    h.get_by_label("detail added").click();
    h.step();
    h.step();
    test_gpu::snapshot(&mut h, "gui_teaching_sphere");
}

/// The button of the nesting view's column `col` (0 = outermost) whose label contains `prefix`: the columns' buttons share labels, so they are told apart by position.
#[track_caller]
fn column_button<'a>(
    h: &'a Harness<'static, Inspector>,
    prefix: &'a str,
    col: usize,
) -> egui_kittest::Node<'a> {
    let by = egui_kittest::kittest::By::new()
        .role(Role::Button)
        .label_contains(prefix);
    let mut b: Vec<_> = h.get_all(by).filter(|n| n.rect().left() < 1000.0).collect();
    b.sort_by(|x, y| x.rect().left().total_cmp(&y.rect().left()));
    b.into_iter().nth(col).expect("a button in that column")
}

#[test]
fn teaching_nests_outer_inner_and_spectral_coefficients_and_removes_them_by_hand() {
    let mut h = harness(vec![PathBuf::from(
        "brdf:plastic:color=cc:red:ks=0.2:n=100",
    )]);
    h.get_by_role_and_label(Role::Button, "Teaching").click();
    settle(&mut h);
    h.get_by_label("Nesting (generic transform)").click();
    h.step();
    h.step();
    // One column per space, outer first, each with the picked coefficient.
    h.get_by_label_contains("incoming: 1024 coefficients");
    h.get_by_label_contains("outgoing: ");
    h.get_by_label_contains("wavelength: ");
    h.get_by_label_contains("0 removed by hand");
    let fig = |h: &Harness<'static, Inspector>| h.state().teaching_tab.nesting_figures().unwrap();
    assert_eq!(fig(&h), (0.0, 0.0));
    // Remove the largest outer coefficient: the BRDF's error and the lobe change.
    column_button(&h, "remove #", 0).click();
    h.step();
    h.step();
    h.get_by_label_contains("1 removed by hand");
    let (e1, c1) = fig(&h);
    assert!(e1 > 0.0 && c1 > 0.0, "{e1} {c1}");
    column_button(&h, "restore #", 0);
    // Its inner coefficients are gone with it.
    assert_eq!(
        h.get_all_by_label_contains("(gone with a removed coefficient to the left)")
            .count(),
        2
    );
    column_button(&h, "restore #", 0).click();
    h.step();
    h.step();
    // One level in: the next smaller outgoing coefficient, removed whole.
    column_button(&h, ">", 1).click();
    h.step();
    h.step();
    column_button(&h, "remove #", 1).click();
    h.step();
    h.step();
    h.get_by_label_contains("1 removed by hand");
    let (e2, _) = fig(&h);
    assert!(e2 > 0.0 && e2 < e1, "{e2} vs {e1}");
    // And one spectral coefficient of the same outer coefficient's largest inner one.
    column_button(&h, "<", 1).click();
    h.step();
    h.step();
    column_button(&h, "remove #", 2).click();
    h.step();
    h.step();
    h.get_by_label_contains("2 removed by hand");
    let (e3, _) = fig(&h);
    assert!(e3 > e2, "{e3} vs {e2}");
    h.get_by_label("spectrum").click();
    h.step();
    h.step();
    h.get_by_label("with the removals");
    h.get_by_label("coefficients").click();
    h.step();
    h.get_by_label("the picked outer coefficient's inner function")
        .click();
    h.step();
    h.get_by_label("the lobe: as tabulated | with the removals")
        .click();
    h.step();
    h.step();
    test_gpu::snapshot(&mut h, "gui_teaching_nesting");
    h.get_by_label("restore all").click();
    h.step();
    h.step();
    assert_eq!(fig(&h).0, 0.0);
}

#[test]
fn a_mu_only_phase_asset_shows_its_curves_and_a_beam() {
    let mut h = harness(vec![asset("assets/scenes/fog_phase.wvr")]);
    let it = &h.state().items[0];
    assert!(it.error.is_none(), "{:?}", it.error);
    h.get_by_label_contains("depends on the scattering angle alone");
    h.get_by_label(tab_label(Tab::Spectrum)).click();
    settle(&mut h);
    h.get_by_label_contains("A μ-only phase function: log10 p(θ)");
    h.get_by_label_contains("spectra at fixed scattering angles");
    h.get_by_label(tab_label(Tab::Preview)).click();
    settle(&mut h);
    h.get_by_label_contains("the μ-only phase function at 550 nm");
    assert!(h.state().preview_frame.is_some(), "a beam preview");
}
