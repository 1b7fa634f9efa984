//! The viewer's frames in headless Chromium while it reads and ingests the heavy drill (field-b
//! with the scanners at 40 Hz: 200 scans a window), as `benches/viewer.rs` measures them
//! natively: the app started on a 1280 × 800 canvas as the page starts it, the drill's bundle
//! dropped on it as a user's file (read a slice a frame, then ingested in time slices), and every
//! frame the browser shows timed by `requestAnimationFrame`. A frame's time here is the whole
//! of it: the app's update, egui's tessellation and WebGL's drawing, in software (headless
//! Chromium has no GPU: SwiftShader), on the machine's two cores with everything else.
//!
//! ```text
//! WASM_BINDGEN_TEST_TIMEOUT=900 cargo test --release --target wasm32-unknown-unknown \
//!   --test browser_viewer -- --nocapture
//! ```
//!
//! `scripts/bench.sh browser` runs it (docs/performance.md). It prints and never asserts on a
//! time: it is a benchmark. Natively the file is empty.
#![cfg(all(target_arch = "wasm32", feature = "app"))]
#![allow(clippy::unwrap_used, clippy::expect_used)]

use rescuemap::app::ViewerApp;
use rescuemap::sim::{Scenario, simulate};
use std::cell::{Cell, RefCell};
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::closure::Closure;
use wasm_bindgen_test::{console_log, wasm_bindgen_test, wasm_bindgen_test_configure};

mod browser_common;

use browser_common::{canvas, drop_files, percentile, sleep_ms};

wasm_bindgen_test_configure!(run_in_browser);

fn window() -> web_sys::Window {
    web_sys::window().unwrap()
}

/// The callback of every frame, kept where it can ask for the next one.
type FrameCallback = Rc<RefCell<Option<Closure<dyn FnMut(f64)>>>>;

/// The start time of every frame the browser shows, from `requestAnimationFrame` (whose
/// callbacks of one frame all get that frame's time), until [`FrameClock::stop`].
struct FrameClock {
    times: Rc<RefCell<Vec<f64>>>,
    running: Rc<Cell<bool>>,
    callback: FrameCallback,
}

impl FrameClock {
    fn start() -> FrameClock {
        let times = Rc::new(RefCell::new(Vec::new()));
        let running = Rc::new(Cell::new(true));
        let callback: FrameCallback = Rc::new(RefCell::new(None));
        let (t, r, again) = (times.clone(), running.clone(), callback.clone());
        *callback.borrow_mut() = Some(Closure::new(move |at: f64| {
            t.borrow_mut().push(at);
            if r.get()
                && let Some(f) = again.borrow().as_ref()
            {
                window().request_animation_frame(f.as_ref().unchecked_ref()).unwrap();
            }
        }));
        window().request_animation_frame(callback.borrow().as_ref().unwrap().as_ref().unchecked_ref()).unwrap();
        FrameClock { times, running, callback }
    }

    /// The frames' start times since the last call.
    fn take(&self) -> Vec<f64> {
        std::mem::take(&mut *self.times.borrow_mut())
    }

    /// Stops asking for frames, and drops the callback once the frame it last asked for has
    /// come (a callback dropped before its frame would be called all the same, and throw).
    async fn stop(self) {
        self.running.set(false);
        sleep_ms(200).await;
        // The callback holds the cell it is kept in: taking it out ends the cycle.
        self.callback.borrow_mut().take();
    }
}

/// Prints the frames between `times` (each frame's start) as a row of the table in
/// docs/performance.md.
fn report(what: &str, times: &[f64]) {
    let gaps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let span = times.last().zip(times.first()).map_or(0.0, |(b, a)| b - a);
    let slow = gaps.iter().filter(|&&g| g > 1000.0 / 30.0).count();
    console_log!(
        "viewer {what}: {} frames in {:.2} s, {:.1} frames per second; frame p50 {:.2} ms, p95 {:.2} ms, max {:.2} ms; {slow} frames over 33.3 ms",
        gaps.len(),
        span / 1e3,
        gaps.len() as f64 / (span / 1e3),
        percentile(&gaps, 0.5),
        percentile(&gaps, 0.95),
        percentile(&gaps, 1.0),
    );
}

#[wasm_bindgen_test]
async fn heavy_is_read_and_ingested_while_drawing() {
    let mut scenario = Scenario::from_json(include_str!("../scenarios/field-b.json")).unwrap();
    scenario.sensors.lrs.rate_hz = 40.0;
    let drill = simulate(&scenario, 1).unwrap();
    let scans = drill.scans.len();
    let bundle = rescuemap::formats::bundle::write(&drill);
    let bytes = bundle.len();
    drop(drill);

    let canvas = canvas("viewer-perf-canvas");
    let runner = rescuemap::app::start_on("viewer-perf-canvas", false).await.unwrap();
    // Idle frames first: what the page gives with nothing to do.
    let clock = FrameClock::start();
    sleep_ms(1000).await;
    let idle = clock.take();

    drop_files(&canvas, &[("heavy.rmap", &bundle)]);
    drop(bundle);
    let opened = |app: &ViewerApp| app.session().is_some() || app.error().is_some();
    // No deadline of its own: a hang is the test runner's timeout (WASM_BINDGEN_TEST_TIMEOUT).
    while !opened(&runner.app_mut::<ViewerApp>().unwrap()) {
        sleep_ms(20).await;
    }
    let reading = clock.take();
    let drawn_before = runner.app_mut::<ViewerApp>().unwrap().frame_stats().frames;
    let mut stats = Vec::new();
    loop {
        let busy = {
            let app = runner.app_mut::<ViewerApp>().unwrap();
            assert_eq!(app.error(), None);
            stats.push(app.frame_stats());
            app.busy()
        };
        if !busy {
            break;
        }
        sleep_ms(50).await;
    }
    let ingesting = clock.take();
    let drawn = runner.app_mut::<ViewerApp>().unwrap().frame_stats().frames - drawn_before;
    clock.stop().await;

    let size = (canvas.width(), canvas.height(), window().device_pixel_ratio());
    console_log!("viewer: canvas {} × {} pixels (device pixel ratio {})", size.0, size.1, size.2);
    report("idle", &idle);
    report(&format!("reading the heavy drill's bundle ({bytes} bytes)"), &reading);
    report(&format!("ingesting heavy ({scans} scans)"), &ingesting);
    // The browser's frames are the viewer's only while it asks for every one: a viewer that
    // skipped frames would leave the browser's frame rate high and its own low.
    console_log!("viewer ingesting heavy: the viewer drew {drawn} frames of the browser's {}", ingesting.len());
    // For what runs beside the page (scripts/bench.sh viewer reads the browser's CPU time).
    let origin = window().performance().map_or(f64::NAN, |p| p.time_origin());
    let (first, last) = (ingesting.first().copied().unwrap_or(f64::NAN), ingesting.last().copied().unwrap_or(f64::NAN));
    console_log!(
        "viewer ingesting heavy: from {:.3} to {:.3} s (Unix time)",
        (origin + first) / 1e3,
        (origin + last) / 1e3
    );
    let ingest_ms: Vec<f64> = stats.iter().map(|s| s.ingest_ms as f64).collect();
    let ui_ms: Vec<f64> = stats.iter().map(|s| s.ui_ms as f64).collect();
    console_log!(
        "viewer ingesting heavy, the app's own part (smoothed, sampled every 50 ms): ingesting p50 {:.2} ms, p95 {:.2} ms; the rest of the app p50 {:.2} ms, p95 {:.2} ms",
        percentile(&ingest_ms, 0.5),
        percentile(&ingest_ms, 0.95),
        percentile(&ui_ms, 0.5),
        percentile(&ui_ms, 0.95),
    );
    runner.destroy();
    canvas.remove();
}
