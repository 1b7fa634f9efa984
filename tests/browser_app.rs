//! The viewer in headless Chromium (wasm-bindgen-test): started on a canvas, fed a drill
//! through a synthetic drop (the path a user's drop takes: eframe's drop handler, the
//! browser's asynchronous file read, the intake channel, the formats readers, sliced ingest),
//! and the fused map it shows compared with the engine run headless on the same drill; a
//! dropped bundle, read in slices, compared with the readers' drill. Also the crash message
//! that replaces a blank canvas.
//!
//! Run with `CHROMEDRIVER=/usr/bin/chromedriver cargo test --release --target
//! wasm32-unknown-unknown --test browser_app`.
#![cfg(all(target_arch = "wasm32", feature = "app"))]
#![allow(clippy::unwrap_used, clippy::expect_used)]

use rescuemap::app::ViewerApp;
use rescuemap::engine::{Engine, EngineConfig, Method};
use wasm_bindgen::JsCast;
use wasm_bindgen_test::{wasm_bindgen_test, wasm_bindgen_test_configure};

mod browser_common;

use browser_common::{canvas, document, drop_files, sleep_ms};

wasm_bindgen_test_configure!(run_in_browser);

/// The files of the example drill folder (3 nodes, one minute, with a truth), as a user who
/// selects them all in the folder drops them.
const EXAMPLE: [(&str, &[u8]); 5] = [
    ("drill.json", include_bytes!("../sample-logs/example-drill/drill.json")),
    ("positions.csv", include_bytes!("../sample-logs/example-drill/positions.csv")),
    ("beacons.csv", include_bytes!("../sample-logs/example-drill/beacons.csv")),
    ("scans.csv", include_bytes!("../sample-logs/example-drill/scans.csv")),
    ("truth.geojson", include_bytes!("../sample-logs/example-drill/truth.geojson")),
];

#[wasm_bindgen_test]
async fn a_dropped_drill_is_fused_as_the_engine_fuses_it() {
    let c = canvas("browser-app-canvas");
    let runner = rescuemap::app::start_on("browser-app-canvas", false).await.unwrap();
    sleep_ms(200).await;
    assert!(runner.app_mut::<ViewerApp>().unwrap().session().is_none());
    // eframe draws into the context the viewer created first, which does not multisample
    // (the browser's default one does).
    let gl = c.get_context("webgl2").unwrap().unwrap().dyn_into::<web_sys::WebGl2RenderingContext>().unwrap();
    let attributes = gl.get_context_attributes().unwrap();
    assert_eq!((attributes.get_antialias(), attributes.get_depth()), (Some(false), Some(false)));

    drop_files(&c, &EXAMPLE);
    // 60 windows fuse in about a second. No deadline of its own: a hang is the test runner's
    // timeout (WASM_BINDGEN_TEST_TIMEOUT), however slow the machine.
    loop {
        sleep_ms(50).await;
        let app = runner.app_mut::<ViewerApp>().unwrap();
        assert_eq!(app.error(), None);
        if app.session().is_some() && !app.busy() {
            break;
        }
    }

    let app = runner.app_mut::<ViewerApp>().unwrap();
    let session = app.session().unwrap();
    let files = EXAMPLE.iter().map(|(n, b)| (n.to_string(), b.to_vec())).collect();
    let drill = rescuemap::formats::load_files(files, &Default::default()).unwrap().drill;
    assert_eq!(session.drill, drill);
    // example-drill/drill.json: three nodes and a truth.
    assert_eq!(session.drill.nodes.len(), 3);
    assert!(session.truth().is_some());
    // The viewer follows the newest window while loading, so it shows the last one.
    let (method, k, shown) = app.shown().unwrap();
    assert_eq!((method, k), (Method::Adaptive, session.total() - 1));
    // Sliced ingest in the browser gives the same map, to the cell, as ingesting in one go.
    let config = EngineConfig::for_drill(&drill, Method::Adaptive).unwrap();
    let (engine, windows) = Engine::run(&drill, config).unwrap();
    assert_eq!(windows.windows.len(), session.total());
    let expected = engine.snapshot(k).unwrap();
    assert_eq!(shown.map.grid, expected.map.grid);
    assert_eq!(shown.map.after, expected.map.after);
    assert_eq!(shown.record.weights, expected.record.weights);
    let share = shown.map.obstacle_share();
    assert!(share > 0.0 && share < 1.0, "obstacle share {share}");
    drop(app);
    runner.destroy();
    c.remove();
}

#[wasm_bindgen_test]
async fn a_dropped_bundle_is_read_in_slices_to_the_drill_the_readers_give() {
    let c = canvas("browser-bundle-canvas");
    let runner = rescuemap::app::start_on("browser-bundle-canvas", false).await.unwrap();
    sleep_ms(200).await;
    const BUNDLE: &[u8] = include_bytes!("../sample-logs/field-a.rmap");
    // One slice a frame, so that the 2.6 MB bundle takes ten frames or more whatever the
    // machine.
    runner.app_mut::<ViewerApp>().unwrap().limit_steps_per_frame(1);
    drop_files(&c, &[("field-a.rmap", BUNDLE)]);
    // Polled between frames: the share read, until the drill opens.
    let mut seen = Vec::new();
    loop {
        sleep_ms(5).await;
        let app = runner.app_mut::<ViewerApp>().unwrap();
        assert_eq!(app.error(), None);
        if app.session().is_some() {
            break;
        }
        seen.extend(app.reading_progress());
    }
    let app = runner.app_mut::<ViewerApp>().unwrap();
    let expected = rescuemap::formats::load_files(vec![("field-a.rmap".into(), BUNDLE.to_vec())], &Default::default());
    assert_eq!(app.session().unwrap().drill, expected.unwrap().drill);
    // The bundle was read over several frames, with its progress.
    assert!(seen.iter().any(|p| *p > 0.0 && *p < 1.0), "{seen:?}");
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
    drop(app);
    runner.destroy();
    c.remove();
}

#[wasm_bindgen_test]
fn the_sample_drill_reads_as_a_bundle() {
    // What the page opens on must read in the browser build too.
    let (name, drill) = rescuemap::app::sample_drill().unwrap();
    assert_eq!(name, "field-b");
    // field-b's team (docs/scenarios.md): N = 15 of which N_L = 5 scan, ten minutes with a truth.
    assert_eq!(drill.nodes.len(), 15);
    assert_eq!(drill.nodes.iter().filter(|n| n.lrs).count(), 5);
    assert!(drill.truth.is_some());
    assert!(drill.duration_s() >= 600.0, "{}", drill.duration_s());
    // One scan a second from each scanning node, each of 1081 beams.
    assert!(drill.scans.len() >= 5 * 600, "{}", drill.scans.len());
    assert!(drill.scans.iter().all(|s| s.ranges_m.len() == 1081));
}

#[wasm_bindgen_test]
fn a_crash_message_replaces_the_canvas() {
    let doc = document();
    let body = doc.body().unwrap();
    let c = canvas(rescuemap::app::web::CANVAS_ID);
    let crash = doc.create_element("div").unwrap();
    crash.set_id("crash");
    crash.dyn_ref::<web_sys::HtmlElement>().unwrap().style().set_property("display", "none").unwrap();
    let text = doc.create_element("pre").unwrap();
    text.set_id("crash-text");
    crash.append_child(&text).unwrap();
    body.append_child(&crash).unwrap();

    rescuemap::app::web::show_crash("The viewer stopped: test");
    assert_eq!(text.text_content().as_deref(), Some("The viewer stopped: test"));
    assert_eq!(
        crash.dyn_ref::<web_sys::HtmlElement>().unwrap().style().get_property_value("display").unwrap(),
        "block"
    );
    assert_eq!(c.style().get_property_value("display").unwrap(), "none");
    crash.remove();
    c.remove();
}
