//! The viewer driven through its widgets (egui_kittest, no GPU): loading a drill by a drop,
//! switching every layer on, scrubbing, playing, a bad file that must leave the open drill
//! alone, the touch layout on a landscape and a portrait tablet, and drills with extreme
//! numbers shown in every way the viewer can show them.
#![cfg(all(feature = "app", not(target_arch = "wasm32")))]
#![allow(clippy::unwrap_used)]

mod folders;
mod fuzzing;

use egui::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use proptest::prelude::*;
use rescuemap::app::ViewerApp;
use rescuemap::app::command::Command;
use rescuemap::app::intake::Delivery;
use rescuemap::app::layers::LayerKind;
use rescuemap::app::overlays::OverlaySettings;
use rescuemap::app::plots::shown_weights;
use rescuemap::app::settings::InfoTab;
use rescuemap::app::settings::Settings;
use rescuemap::app::time_control::TimeCommand;
use rescuemap::engine::Method;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A file as a window system hands it to egui.
#[derive(Debug)]
struct TestFile {
    path: PathBuf,
    bytes: Vec<u8>,
}

impl egui::DroppedFile for TestFile {
    fn path(&self) -> &Path {
        &self.path
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        Ok(self.bytes.clone())
    }
}

fn dropped(name: &str, bytes: Vec<u8>) -> egui::DroppedFileHandle {
    Arc::new(TestFile { path: PathBuf::from(name), bytes })
}

/// The files of the formats engineer's example drill (3 nodes, one minute, with a truth).
fn example_drop() -> Vec<egui::DroppedFileHandle> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample-logs/example-drill");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    names.iter().map(|p| dropped(&p.file_name().unwrap().to_string_lossy(), std::fs::read(p).unwrap())).collect()
}

fn harness(size: [f32; 2]) -> Harness<'static, ViewerApp> {
    let app = ViewerApp::with_settings(Settings::default(), None);
    // Frames of 1/60 s, as on a display; scrolling settles within 120 of them.
    Harness::builder()
        .with_size(size)
        .with_step_dt(1.0 / 60.0)
        .with_max_steps(120)
        .build_ui_state(|ui, app: &mut ViewerApp| app.show_ui(ui), app)
}

/// Runs frames until reading and ingesting are over (each frame ingests for at most 8 ms).
fn settle(h: &mut Harness<'_, ViewerApp>) {
    for _ in 0..5000 {
        h.step();
        if !h.state().busy() {
            break;
        }
    }
    assert!(!h.state().busy(), "still busy after 5000 frames");
    h.run_steps(3);
}

fn load_example(h: &mut Harness<'_, ViewerApp>) {
    h.input_mut().dropped_files = example_drop();
    settle(h);
    assert_eq!(h.state().error(), None);
}

#[test]
fn a_dropped_drill_is_fused_and_shown() {
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    let app = h.state();
    let session = app.session().unwrap();
    // example-drill/drill.json declares three nodes, one with an LRS; 60 one-second windows.
    assert_eq!(session.drill.nodes.len(), 3);
    let total = session.total();
    assert!((59..=61).contains(&total), "{total} windows");
    assert_eq!(session.done(Method::Adaptive), total);
    // Loading follows the newest window, so the view ends on the last one.
    let (m, k, snap) = app.shown().unwrap();
    assert_eq!((m, k), (Method::Adaptive, total - 1));
    assert_eq!(snap.map.grid.len(), session.config().grid.len());
    h.get_by_label(&format!("Window {total} / {total}"));
}

#[test]
fn every_layer_switches_on() {
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    for kind in LayerKind::ALL {
        let visible =
            |h: &Harness<'_, ViewerApp>| h.state().settings().layers.iter().any(|l| l.kind == kind && l.visible);
        if visible(&h) {
            continue;
        }
        let node = h.get_by_role_and_label(Role::CheckBox, kind.label());
        node.scroll_to_me();
        h.run();
        h.get_by_role_and_label(Role::CheckBox, kind.label()).click();
        h.run_steps(2);
        assert!(visible(&h), "{} did not switch on", kind.label());
    }
    // All 13 layers are on, each with its opacity slider (the example drill has a truth).
    assert!(h.state().settings().layers.iter().all(|l| l.visible));
    assert_eq!(h.get_all_by_role_and_label(Role::Slider, "opacity").count(), LayerKind::ALL.len());
}

#[test]
fn scrubbing_shows_that_window_and_its_weights() {
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    h.get_by_role_and_label(Role::Slider, "Time").set_value_accesskit(20.0);
    h.run_steps(3);
    let app = h.state();
    assert_eq!(app.time().window(), 20);
    let (m, k, _) = app.shown().unwrap();
    assert_eq!((m, k), (Method::Adaptive, 20));
    let total = app.session().unwrap().total();
    h.get_by_label(&format!("Window 21 / {total}"));
    // The weights grid shows the posterior of window 20: w_p:o as mean ± spread.
    let record = app.session().unwrap().run(Method::Adaptive).unwrap().engine.records()[20].clone();
    let w = shown_weights(Method::Adaptive, &record, false);
    let expected =
        if w[0].1 > 0.0 { format!("w_p:o {:.3}±{:.3}", w[0].0, w[0].1) } else { format!("w_p:o {:.3}", w[0].0) };
    h.get_by_label_contains(&expected);
    h.get_by_label(
        "Weights of adaptive at window 21: posterior mean ± spread, normalised (Σw = 4 outdoors, 2 indoors)",
    );
}

#[test]
fn play_advances_time_and_keys_step() {
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    h.get_by_role_and_label(Role::Slider, "Time").set_value_accesskit(5.0);
    h.run_steps(2);
    h.get_by_label("Play").click();
    // 60 frames of 1/60 s at the default 8x over 1 s windows: about 8 windows.
    h.run_steps(60);
    let k = h.state().time().window();
    assert!(h.state().time().playing());
    assert!((10..=16).contains(&k), "window {k}");
    h.get_by_label("Pause").click();
    h.run_steps(2);
    assert!(!h.state().time().playing());
    let k = h.state().time().window();
    h.key_press(egui::Key::ArrowLeft);
    h.run_steps(2);
    assert_eq!(h.state().time().window(), k - 1);
    h.key_press(egui::Key::Home);
    h.run_steps(2);
    assert_eq!(h.state().time().window(), 0);
}

#[test]
fn a_bad_file_is_reported_and_the_drill_stays() {
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    let before = h.state().session().unwrap().drill.clone();
    // A positions table with a node the drill does not declare, on its second line.
    h.input_mut().dropped_files = vec![dropped("positions.csv", b"t,node,x,y,indoor\n0,n99,1,2,0\n".to_vec())];
    settle(&mut h);
    let e = h.state().error().unwrap().to_string();
    assert!(e.contains("positions.csv") && e.contains("line 2"), "{e}");
    assert_eq!(h.state().session().unwrap().drill, before);
    h.get_by_label_contains("Could not open: positions.csv");
    h.get_by_label("Dismiss").click();
    h.run_steps(2);
    assert_eq!(h.state().error(), None);
    // Random bytes named like a bundle: refused, the drill still there.
    h.input_mut().dropped_files = vec![dropped("junk.rmap", vec![0x5a; 300])];
    settle(&mut h);
    assert!(h.state().error().unwrap().contains("junk.rmap"), "{:?}", h.state().error());
    assert_eq!(h.state().session().unwrap().drill, before);
    // A drill whose one fix, 17 days late, would need 1.5 million windows for each of its
    // three nodes: refused before its windows are allocated, the drill still there.
    let mut late = folders::example();
    folders::replace(&mut late, "positions.csv", "\n60,n03,", "\n1500000,n03,");
    h.state_mut().push(Command::OpenFiles(late));
    settle(&mut h);
    let e = h.state().error().unwrap();
    assert!(e.contains("node-windows"), "{e}");
    // It names what ends the drill, the row to look for.
    assert!(e.contains("The drill ends with a position fix of n03 at t = 1500000 s"), "{e}");
    assert_eq!(h.state().session().unwrap().drill, before);
}

#[test]
fn another_method_is_computed_in_the_background() {
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    h.get_by_role_and_label(Role::ComboBox, "Method").click();
    h.run_steps(2);
    h.get_by_label_contains("empirical").click();
    h.step();
    assert_eq!(h.state().settings().method, Method::Empirical);
    settle(&mut h);
    let total = h.state().session().unwrap().total();
    assert_eq!(h.state().session().unwrap().done(Method::Empirical), total);
    assert_eq!(h.state().shown().map(|(m, _, _)| m), Some(Method::Empirical));
}

/// Every button, checkbox, slider and combo box is at least 40 logical pixels tall.
fn check_touch_targets(h: &Harness<'_, ViewerApp>) {
    let roles = [Role::Button, Role::CheckBox, Role::Slider, Role::ComboBox];
    let mut n = 0;
    for role in roles {
        for node in h.query_all_by_role(role) {
            let r = node.rect();
            if r.width() < 1.0 {
                continue; // scrolled out of view
            }
            n += 1;
            assert!(r.height() >= 39.5, "{role:?} {:?} is {} px tall", node.accesskit_node().label(), r.height());
        }
    }
    assert!(n > 20, "only {n} controls found");
}

#[test]
fn landscape_and_portrait_tablets() {
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    check_touch_targets(&h);
    h.get_by_role_and_label(Role::CheckBox, "Obstacle / movable map");
    h.get_by_label_contains("Weights of adaptive");

    let mut h = harness([800.0, 1280.0]);
    load_example(&mut h);
    check_touch_targets(&h);
    // Portrait: one tab at a time under the timeline; a tap on the map pins a cell and opens the inspector.
    h.get_by_role_and_label(Role::CheckBox, "Obstacle / movable map");
    h.get_by_label("Weights").click();
    h.run_steps(2);
    h.get_by_label_contains("Weights of adaptive");
    h.get_by_role_and_label(Role::Slider, "Time");
    h.get_by_label("Map").click();
    h.run_steps(3);
    assert!(h.state().settings().tab == rescuemap::app::settings::InfoTab::Inspector);
    h.get_by_label("Unpin");
    h.get_by_label_contains("Class: ");
}

/// One node walking a 50 m square for `seconds`, one fix a second (no LRS, no beacons).
fn long_walk(seconds: usize) -> rescuemap::drill::Drill {
    use rescuemap::drill::{Drill, DrillConfig, NodeInfo, PositionFix};
    let fixes = (0..seconds)
        .map(|t| {
            let s = (t % 200) as f64;
            let xy = match t % 200 / 50 {
                0 => [s, 0.0],
                1 => [50.0, s - 50.0],
                2 => [150.0 - s, 50.0],
                _ => [0.0, 200.0 - s],
            };
            PositionFix { t_s: t as f64, node: 0, xy: Some(xy), indoor: false }
        })
        .collect();
    Drill {
        config: DrillConfig { name: "long walk".into(), ..DrillConfig::default() },
        nodes: vec![NodeInfo { name: "n01".into(), lrs: false }],
        fixes,
        ..Drill::default()
    }
}

#[test]
fn cancel_goes_back_to_the_previous_drill() {
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    let before = h.state().session().unwrap().drill.clone();
    let bundle = rescuemap::formats::bundle::write(&long_walk(20_000));
    // Ten steps a frame at most, so that the drill is still loading below however fast the
    // machine fuses.
    h.state_mut().limit_steps_per_frame(10);
    h.input_mut().dropped_files = vec![dropped("long.rmap", bundle)];
    for _ in 0..20 {
        h.step();
        if h.state().session().is_some_and(|s| s.name == "long walk") {
            break;
        }
    }
    // 20 000 windows take 2 000 frames: the new drill is showing and still loading.
    assert!(h.state().loading());
    assert_eq!(h.state().session().unwrap().name, "long walk");
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    assert!(!h.state().loading());
    assert_eq!(h.state().session().unwrap().drill, before);
    assert_eq!(h.state().status(), Some("Loading cancelled"));
}

#[test]
fn a_read_that_never_ends_can_be_stopped_and_later_files_open() {
    // The browser reads dropped and picked files asynchronously; one whose read never ends
    // would hold every later file behind it. Stop gives up on it, the files picked after it
    // open, and the drill on screen stays until they do.
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    let reads = h.state().reads();
    let stuck = reads.begin("1 file (95.0 MB)".into());
    let later = reads.begin("1 file".into());
    let bundle = rescuemap::formats::bundle::write(&long_walk(30));
    later.deliver(Delivery::Files(vec![("short.rmap".into(), bundle)]));
    h.run_steps(3);
    assert!(h.state().busy());
    assert_eq!(h.state().session().unwrap().name, "Example: three responders, one minute");
    assert!(h.query_by_label("Cancel").is_none());
    h.get_by_label("Stop").click();
    settle(&mut h);
    assert_eq!(h.state().session().unwrap().name, "long walk");
    assert_eq!(h.state().error(), Some("Stopped reading 1 file (95.0 MB): nothing of it was opened"));
    // Its files, should they come after all, are not opened.
    stuck.deliver(Delivery::Files(vec![("late.rmap".into(), Vec::new())]));
    h.run_steps(3);
    assert!(!h.state().busy());
    assert_eq!(h.state().session().unwrap().name, "long walk");
}

#[test]
fn the_first_drill_offers_no_cancel() {
    // The first drill (the sample, as the page opens) has nothing before it to go back to:
    // no Cancel while it loads, and a CancelLoad keeps it.
    let mut h = harness([1280.0, 800.0]);
    h.state_mut().limit_steps_per_frame(10);
    let bundle = rescuemap::formats::bundle::write(&long_walk(20_000));
    h.input_mut().dropped_files = vec![dropped("long.rmap", bundle)];
    h.run_steps(4);
    assert!(h.state().loading());
    assert!(!h.state().can_cancel());
    assert!(h.query_by_label("Cancel").is_none());
    h.state_mut().push(Command::CancelLoad);
    h.run_steps(2);
    assert_eq!(h.state().session().unwrap().name, "long walk");
}

#[test]
fn file_sets_in_one_frame_are_all_read_and_old_messages_go() {
    // Two file sets in one frame (a drop and a pick arriving together): the bad one is reported
    // and the good one opens; neither is lost.
    let mut h = harness([1280.0, 800.0]);
    let bad = vec![("positions.csv".to_string(), b"t,node,x,y,indoor\n0,n99,1,2,0\n".to_vec())];
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample-logs/example-drill");
    let good: Vec<(String, Vec<u8>)> = ["drill.json", "positions.csv", "beacons.csv", "scans.csv", "truth.geojson"]
        .iter()
        .map(|n| (n.to_string(), std::fs::read(dir.join(n)).unwrap()))
        .collect();
    let junk = vec![("junk.rmap".to_string(), b"not a bundle".to_vec())];
    h.state_mut().push(Command::OpenFiles(bad));
    h.state_mut().push(Command::OpenFiles(junk));
    h.state_mut().push(Command::OpenFiles(good));
    settle(&mut h);
    // Both bad sets are reported, the first one too.
    let e = h.state().error().unwrap_or_default().to_string();
    assert!(e.contains("positions.csv") && e.contains("junk.rmap"), "{e:?}");
    assert_eq!(e.lines().count(), 2, "{e:?}");
    assert_eq!(h.state().session().unwrap().drill.nodes.len(), 3);
    // New files clear that message: it was about the files before.
    h.input_mut().dropped_files = example_drop();
    settle(&mut h);
    assert_eq!(h.state().error(), None);
}

#[test]
fn saves_are_the_map_server_pair_png_and_bundle() {
    use rescuemap::app::command::SaveKind;
    use rescuemap::app::save::files_for;
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    h.get_by_role_and_label(Role::Slider, "Time").set_value_accesskit(9.0);
    h.run_steps(2);
    let app = h.state();
    let files = files_for(app, SaveKind::PgmYaml).unwrap();
    let names: Vec<&str> = files.iter().map(|f| f.0.as_str()).collect();
    let stem = rescuemap::app::save::file_stem(&app.session().unwrap().name);
    assert_eq!(names, [format!("{stem}-adaptive-w10.pgm"), format!("{stem}-adaptive-w10.yaml")]);
    let (_, _, snap) = app.shown().unwrap();
    assert_eq!(files[0].1, rescuemap::export::map_pgm(&snap.map));
    let yaml = String::from_utf8(files[1].1.clone()).unwrap();
    assert!(yaml.starts_with(&format!("image: {stem}-adaptive-w10.pgm\n")), "{yaml}");
    let png = files_for(app, SaveKind::Png).unwrap();
    assert_eq!(&png[0].1[..8], b"\x89PNG\r\n\x1a\n");
    let rmap = files_for(app, SaveKind::Bundle).unwrap();
    let back = rescuemap::formats::bundle::read(&rmap[0].0, &rmap[0].1).unwrap();
    assert_eq!(back, app.session().unwrap().drill);
}

/// A real GPS walk (GPX: one node, positions only, no truth) and a real laser log (CARMEN:
/// one LRS node with its own poses) open on their own, read from ../shared/data/real.
#[test]
fn real_logs_open_on_their_own() {
    let real = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/real");
    for name in ["walk-freiburg.gpx", "intel-corrected.log.gz"] {
        let path = real.join(name);
        let bytes =
            std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e} (the real logs live there)", path.display()));
        let mut h = harness([1280.0, 800.0]);
        h.input_mut().dropped_files = vec![dropped(name, bytes)];
        settle(&mut h);
        assert_eq!(h.state().error(), None, "{name}");
        let app = h.state();
        let session = app.session().unwrap();
        assert_eq!(session.drill.nodes.len(), 1, "{name}");
        assert!(session.truth().is_none());
        assert_eq!(session.done(Method::Adaptive), session.total());
        assert!(app.shown().is_some(), "{name}: no map shown");
    }
}

/// Shows the open drill in every way the viewer can: every layer and overlay on, every method
/// (every window of the first, the first, a middle and the last of the others), the inspector
/// pinned on cells across the grid, each tab in portrait.
fn show_everything(h: &mut Harness<'_, ViewerApp>) {
    // Each command, then its frames tessellated as eframe does before handing them to the GPU.
    let run = |h: &mut Harness<'_, ViewerApp>, c: Command| {
        h.state_mut().push(c);
        h.run_steps(2);
        let out = h.output();
        let _ = h.ctx.tessellate(out.shapes.clone(), out.pixels_per_point);
    };
    for kind in LayerKind::ALL {
        run(h, Command::SetVisible(kind, true));
    }
    let all = OverlaySettings {
        nodes: true,
        labels: true,
        trails: true,
        trail_windows: 1000,
        scans: true,
        links: true,
        placements: true,
    };
    run(h, Command::SetOverlays(all));
    let Some(session) = h.state().session() else { return };
    let (total, cells) = (session.total(), session.config().grid.len());
    for method in Method::ALL {
        run(h, Command::SelectMethod(method));
        settle(h);
        // Every window of the first method (up to 200 of them, spread over the drill, with the
        // first and the last: a changed time may make a drill of millions), three of the others.
        let most = 200;
        let windows: Vec<usize> = if method != Method::ALL[0] {
            vec![0, total / 2, total.saturating_sub(1)]
        } else if total <= most {
            (0..total).collect()
        } else {
            (0..most).map(|i| i * (total - 1) / (most - 1)).collect()
        };
        for k in windows {
            run(h, Command::Time(TimeCommand::Seek(k)));
            for cell in [0, cells / 3, cells.saturating_sub(1)] {
                run(h, Command::Pin(Some(cell)));
            }
        }
    }
    run(h, Command::Time(TimeCommand::Play));
    h.set_size(egui::vec2(800.0, 1280.0));
    for tab in [InfoTab::Layers, InfoTab::Inspector, InfoTab::Weights] {
        run(h, Command::SetTab(tab));
    }
    run(h, Command::FitToSite);
}

proptest! {
    // Each case loads a drill and shows it some 300 times: a few cases on every run; raise with
    // PROPTEST_CASES for a longer hunt.
    #![proptest_config(fuzzing::config(6, "tests/fuzz-regressions/proptest-regressions-viewer.txt"))]

    /// Drills with extreme numbers, dropped on the viewer: each one is shown every way, or
    /// refused with a message that leaves nothing open.
    #[test]
    fn extreme_numbers_in_a_drill_never_panic_the_viewer(changes in fuzzing::number_changes()) {
        let mut files = folders::example();
        fuzzing::change_numbers(&mut files, &changes);
        let mut h = harness([1280.0, 800.0]);
        h.state_mut().push(Command::OpenFiles(files));
        settle(&mut h);
        prop_assert!(h.state().session().is_some() != h.state().error().is_some());
        show_everything(&mut h);
    }

    /// The GPS and laser logs of `tests/fuzz-regressions/seeds` with extreme numbers (each
    /// NMEA sentence with its checksum made right again): dropped on their own, or added to the
    /// open example drill, which stays open when they are refused.
    #[test]
    fn extreme_numbers_in_a_log_never_panic_the_viewer(
        which in any::<usize>(),
        add in any::<bool>(),
        changes in fuzzing::number_changes(),
    ) {
        let seeds = folders::files_in(&folders::repo("tests/fuzz-regressions/seeds"));
        let mut log = vec![seeds[which % seeds.len()].clone()];
        fuzzing::change_numbers(&mut log, &changes);
        if log[0].0.ends_with(".nmea") {
            log[0].1 = fuzzing::nmea_checksums(&log[0].1);
        }
        let mut h = harness([1280.0, 800.0]);
        let before = if add {
            load_example(&mut h);
            h.state_mut().push(Command::SetAddToOpen(true));
            h.step();
            h.state().session().map(|s| s.drill.clone())
        } else {
            None
        };
        h.state_mut().push(Command::OpenFiles(log));
        settle(&mut h);
        match (h.state().error(), &before) {
            // Refused while adding: the open drill is still there, unchanged.
            (Some(_), Some(before)) => prop_assert_eq!(&h.state().session().unwrap().drill, before),
            // Refused on its own: nothing is open.
            (Some(_), None) => prop_assert!(h.state().session().is_none()),
            // Added: the open drill with the log's measurements (for one of its nodes, or a
            // node of the log's own after them). A GPS log may give a local drill its WGS84
            // frame, so the manifest is not compared.
            (None, Some(before)) => {
                let after = &h.state().session().unwrap().drill;
                prop_assert!(after.nodes.starts_with(&before.nodes));
                prop_assert!(after.fixes.len() + after.scans.len() > before.fixes.len() + before.scans.len());
            }
            (None, None) => prop_assert!(h.state().session().is_some()),
        }
        show_everything(&mut h);
    }
}

/// A drill of one window of 10²⁰ s: the weights and the scores have a time axis (egui_plot's
/// bounds around the one point had no width, which it asserts against).
#[test]
fn a_drill_of_one_endless_window_is_plotted() {
    let mut files = folders::example();
    folders::replace(&mut files, "drill.json", "\"window_s\": 1.0", "\"window_s\": 1e20");
    let mut h = harness([1280.0, 800.0]);
    h.state_mut().push(Command::OpenFiles(files));
    settle(&mut h);
    assert_eq!(h.state().session().unwrap().total(), 1);
    h.set_size(egui::vec2(800.0, 1280.0));
    h.state_mut().push(Command::SetTab(InfoTab::Weights));
    h.run_steps(3);
    h.get_by_label_contains("Outdoor W");
    h.get_by_label_contains("Cell recognition (solid)");
}

/// A GPS glitch puts n02 2·10⁵ km east for one second, inside the drill's (huge) radio range,
/// and n01's beacon goes unheard there: the not-heard link is dashed only where it is on the
/// screen (before, its dashes filled the memory).
#[test]
fn a_link_to_a_node_far_off_the_site_is_drawn() {
    let mut files = folders::example();
    folders::replace(&mut files, "drill.json", "\"radio_range_m\": 50.0", "\"radio_range_m\": 1e300");
    folders::replace(&mut files, "positions.csv", "\n5,n02,8,", "\n5,n02,1e9,");
    folders::replace(&mut files, "beacons.csv", "5.102,n01,5,n02\n", "");
    let mut h = harness([1280.0, 800.0]);
    h.state_mut().push(Command::OpenFiles(files));
    settle(&mut h);
    let window = h.state().session().unwrap().window(5).unwrap();
    let from_n01 = window.comms.iter().find(|c| c.sender == 0).unwrap();
    assert!(from_n01.links.iter().any(|l| l.receiver == 1 && !l.heard && l.distance_m > 1e8), "{from_n01:?}");
    h.state_mut().push(Command::SetOverlays(OverlaySettings { links: true, ..OverlaySettings::default() }));
    h.state_mut().push(Command::Time(TimeCommand::Seek(5)));
    h.run_steps(2);
    assert_eq!(h.state().time().window(), 5);
    let shapes = h.output().shapes.len();
    assert!(shapes < 5000, "{shapes} shapes");
}

#[test]
fn a_dropped_bundle_is_read_across_frames_with_its_progress() {
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    let bytes = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("sample-logs/field-a.rmap")).unwrap();
    let expected = rescuemap::formats::load_files(vec![("field-a.rmap".into(), bytes.clone())], &Default::default());
    // One slice of a quarter MiB a frame: the 2.6 MB bundle takes about ten.
    h.state_mut().limit_steps_per_frame(1);
    h.input_mut().dropped_files = vec![dropped("field-a.rmap", bytes)];
    let mut shown = Vec::new();
    for _ in 0..100 {
        h.step();
        if h.state().session().is_some_and(|s| s.name == "field-a") {
            break;
        }
        if let Some(node) = h.query_by_label_contains("Reading field-a.rmap…") {
            shown.push(node.accesskit_node().label().unwrap_or_default().to_string());
        }
    }
    // The percentages shown, frame after frame, only grow.
    assert!(shown.len() >= 5, "{shown:?}");
    let percent =
        |s: &String| s.split('…').nth(1).and_then(|p| p.trim().trim_end_matches('%').trim().parse::<f32>().ok());
    let values: Vec<f32> = shown.iter().filter_map(percent).collect();
    assert_eq!(values.len(), shown.len(), "{shown:?}");
    assert!(values.windows(2).all(|w| w[0] <= w[1]), "{values:?}");
    // The drill is the one the readers give at once, and the one watched before stays until then.
    assert_eq!(h.state().session().unwrap().drill, expected.unwrap().drill);
}

#[test]
fn added_files_keep_the_window_the_view_and_the_warnings() {
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    h.state_mut().push(Command::Time(TimeCommand::Seek(20)));
    h.state_mut().push(Command::Pin(Some(5)));
    h.run_steps(2);
    let grid = h.state().session().map(|s| s.config().grid);
    let view = h.state().view().clone();
    let log: String = (0..6).map(|i| format!("FLASER 3 1.0 2.0 3.0 {i} 0 0 {i} 0 0 {i}.5 host {i}.5\n")).collect();
    // The viewer's setting that adds logs to the open drill rather than opening them alone.
    h.state_mut().push(Command::SetAddToOpen(true));
    h.state_mut().push(Command::OpenFiles(vec![("walk.log".to_string(), log.into_bytes())]));
    settle(&mut h);
    let app = h.state();
    assert_eq!(app.session().unwrap().drill.nodes.len(), 4);
    assert_eq!(app.session().map(|s| s.config().grid), grid);
    assert_eq!((app.time().window(), app.time().following()), (20, false));
    assert_eq!((app.view(), app.pinned()), (&view, Some(5)));
    assert!(app.warnings().iter().any(|w| w.contains("new node \"walk\"")), "{:?}", app.warnings());
}

#[test]
fn cancel_brings_back_the_drill_with_the_method_chosen_meanwhile() {
    let mut h = harness([1280.0, 800.0]);
    load_example(&mut h);
    h.state_mut().limit_steps_per_frame(10);
    h.input_mut().dropped_files = vec![dropped("long.rmap", rescuemap::formats::bundle::write(&long_walk(20_000)))];
    for _ in 0..20 {
        h.step();
        if h.state().session().is_some_and(|s| s.name == "long walk") {
            break;
        }
    }
    h.state_mut().push(Command::SelectMethod(Method::Empirical));
    h.run_steps(2);
    h.get_by_label("Cancel").click();
    settle(&mut h);
    let s = h.state().session().unwrap();
    assert_eq!(s.drill.nodes.len(), 3);
    assert_eq!(s.done(Method::Empirical), s.total());
    assert_eq!(h.state().shown().map(|(m, _, _)| m), Some(Method::Empirical));
}
