//! The engine's benchmarks in headless Chromium (docs/performance.md): `standard`, `heavy` and
//! `large` of benches/engine.rs, timed with `performance.now()`, with the size of the wasm
//! linear memory (which only grows, so its size after a stage is the peak of the heap so far).
//!
//! ```text
//! CHROMEDRIVER=/usr/bin/chromedriver XDG_CACHE_HOME=/tmp/x WASM_BINDGEN_TEST_TIMEOUT=7200 \
//!   cargo test --release --target wasm32-unknown-unknown --no-default-features --test browser_perf -- --nocapture
//! ```
//!
//! The runner takes the tests in reverse order of their names: heavy first, so that the memory
//! it reports is its own peak, then standard, then large.
//!
//! It prints and never asserts on a time: these are benchmarks. Ingest gives the page back to
//! the browser every 100 ms or so (as the viewer does between frames; a page that does not
//! answer for 300 s is given up by ChromeDriver), and the times reported are those of the
//! engine's own calls. Natively the file is empty (the native figures come from `cargo bench`).
#![cfg(target_arch = "wasm32")]
#![allow(clippy::unwrap_used, clippy::expect_used)]

use rescuemap::drill::Drill;
use rescuemap::engine::{Engine, EngineConfig, Method, build_windows};
use rescuemap::sim::{Scenario, simulate};
use wasm_bindgen::JsCast;
use wasm_bindgen_test::{console_log, wasm_bindgen_test, wasm_bindgen_test_configure};

mod browser_common;

use browser_common::percentile;

wasm_bindgen_test_configure!(run_in_browser);

/// Lets the browser run its event loop once (a macrotask, so ChromeDriver's requests get in).
async fn yield_to_browser() {
    let promise = js_sys::Promise::new(&mut |resolve, _| {
        if let Some(w) = web_sys::window() {
            let _ = w.set_timeout_with_callback_and_timeout_and_arguments_0(&resolve, 0);
        }
    });
    let _ = wasm_bindgen_futures::JsFuture::from(promise).await;
}

fn now_ms() -> f64 {
    web_sys::window().and_then(|w| w.performance()).map_or(f64::NAN, |p| p.now())
}

/// The size of the wasm linear memory, MB.
fn memory_mb() -> f64 {
    let memory: js_sys::WebAssembly::Memory = wasm_bindgen::memory().unchecked_into();
    let buffer: js_sys::ArrayBuffer = memory.buffer().unchecked_into();
    buffer.byte_length() as f64 / 1e6
}

fn simulated(text: &str, edit: impl FnOnce(&mut Scenario)) -> Drill {
    let mut s = Scenario::from_json(text).unwrap();
    edit(&mut s);
    let t = now_ms();
    let drill = simulate(&s, 1).unwrap();
    console_log!(
        "{}: simulated {} scans in {:.1} s; wasm memory {:.0} MB",
        s.name,
        drill.scans.len(),
        (now_ms() - t) / 1e3,
        memory_mb()
    );
    drill
}

/// Ingests every window in steps of at most `step_scans` scans (`Engine::ingest_part`;
/// `usize::MAX` takes whole windows, 40 is the viewer's `app::session::SCANS_PER_STEP`), timing
/// each step; prints the totals and returns the engine.
async fn ingest(name: &str, drill: &Drill, method: Method, step_scans: usize) -> Engine {
    let config = EngineConfig::for_drill(drill, method).unwrap();
    let t0 = now_ms();
    let windows = build_windows(drill, &config.window).unwrap();
    let windowing = now_ms() - t0;
    let mut engine = Engine::new(config);
    let mut per = Vec::with_capacity(windows.windows.len());
    let mut since_yield = 0.0;
    for w in &windows.windows {
        loop {
            let t = now_ms();
            let done = engine.ingest_part(drill, w, step_scans);
            let dt = now_ms() - t;
            per.push(dt);
            since_yield += dt;
            if since_yield > 100.0 {
                yield_to_browser().await;
                since_yield = 0.0;
            }
            if done {
                break;
            }
        }
    }
    let steps = if step_scans == usize::MAX { "windows".to_string() } else { format!("steps of {step_scans} scans") };
    console_log!(
        "{name} {method}: ingest {:.3} s ({} {steps}; per step p50 {:.2} ms, p95 {:.2} ms, max {:.2} ms); engine {:.1} MB; wasm memory {:.0} MB",
        (windowing + per.iter().sum::<f64>()) / 1e3,
        per.len(),
        percentile(&per, 0.5),
        percentile(&per, 0.95),
        percentile(&per, 1.0),
        engine.memory_bytes() as f64 / 1e6,
        memory_mb()
    );
    engine
}

/// Snapshots at seeded random windows.
async fn random_access(name: &str, engine: &Engine, count: usize) {
    let mut rng = rescuemap::rng::Rng::new(11);
    let mut times = Vec::with_capacity(count);
    for _ in 0..count {
        let k = rng.below(engine.len());
        let t = now_ms();
        std::hint::black_box(engine.snapshot(k));
        times.push(now_ms() - t);
        yield_to_browser().await;
    }
    console_log!(
        "{name}: {count} snapshots at random windows: p50 {:.2} ms, p95 {:.2} ms, max {:.2} ms",
        percentile(&times, 0.5),
        percentile(&times, 0.95),
        percentile(&times, 1.0)
    );
}

const FIELD_B: &str = include_str!("../scenarios/field-b.json");
const LARGE: &str = include_str!("../scenarios/large.json");

#[wasm_bindgen_test]
async fn b_standard() {
    let drill = simulated(FIELD_B, |_| {});
    for method in Method::ALL {
        // Three runs of each, to see the spread.
        let mut engine = ingest("standard", &drill, method, usize::MAX).await;
        for _ in 0..2 {
            engine = ingest("standard", &drill, method, usize::MAX).await;
        }
        if method == Method::Adaptive {
            random_access("standard", &engine, 200).await;
        }
    }
}

#[wasm_bindgen_test]
async fn c_heavy() {
    let drill = simulated(FIELD_B, |s| s.sensors.lrs.rate_hz = 40.0);
    ingest("heavy", &drill, Method::Adaptive, 40).await;
    let engine = ingest("heavy", &drill, Method::Adaptive, usize::MAX).await;
    random_access("heavy", &engine, 100).await;
    console_log!("heavy: wasm memory after simulating and ingesting {:.0} MB", memory_mb());
}

#[wasm_bindgen_test]
async fn a_large() {
    let drill = simulated(LARGE, |_| {});
    let engine = ingest("large", &drill, Method::Adaptive, usize::MAX).await;
    random_access("large", &engine, 5).await;
    console_log!("large: wasm memory after simulating and ingesting {:.0} MB", memory_mb());
}
