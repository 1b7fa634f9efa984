//! The viewer's own work per frame while it ingests the heavy drill (field-b with the scanners
//! at 40 Hz: 200 scans a window), driven by egui_kittest without a GPU: each frame's wall time
//! covers the app's update (ingest slices, snapshot, textures, layout) and egui's tessellation,
//! plus kittest's accessibility tree, which a browser frame does not build; not the GPU.
//!
//! `cargo bench --bench viewer` (docs/performance.md). Prints, never asserts.

use egui_kittest::Harness;
use rescuemap::app::ViewerApp;
use rescuemap::app::settings::Settings;
use rescuemap::sim::{Scenario, simulate};
use std::time::Instant;

fn percentile(v: &[f64], p: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(((v.len().saturating_sub(1)) as f64 * p).round() as usize).copied().unwrap_or(f64::NAN)
}

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/field-b.json");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut scenario = Scenario::from_json(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    scenario.sensors.lrs.rate_hz = 40.0;
    let drill = simulate(&scenario, 1).unwrap_or_else(|e| panic!("{e}"));
    let scans = drill.scans.len();
    let app = ViewerApp::with_settings(Settings::default(), Some(("heavy".into(), drill)));
    let mut h = Harness::builder()
        .with_size([1280.0, 800.0])
        .with_step_dt(1.0 / 60.0)
        .build_ui_state(|ui, app: &mut ViewerApp| app.show_ui(ui), app);
    let start = Instant::now();
    let mut frames = Vec::new();
    let (mut ingest, mut ui) = (Vec::new(), Vec::new());
    while h.state().busy() && frames.len() < 1_000_000 {
        let t = Instant::now();
        h.step();
        frames.push(t.elapsed().as_secs_f64() * 1e3);
        let stats = h.state().frame_stats();
        ingest.push(stats.ingest_ms as f64);
        ui.push(stats.ui_ms as f64);
    }
    let total = start.elapsed().as_secs_f64();
    println!(
        "\n### viewer: heavy ({scans} scans) ingested while drawing 1280 × 800 frames (egui_kittest, no GPU)\n\n\
         {} frames in {total:.1} s until every requested method was fused.\n\n\
         | per frame | p50 ms | p95 ms | max ms |\n| --- | --- | --- | --- |\n\
         | whole frame (app + tessellation + accessibility tree) | {:.2} | {:.2} | {:.2} |\n\
         | of it ingesting (smoothed) | {:.2} | {:.2} | {:.2} |\n\
         | of it the rest of the app (smoothed) | {:.2} | {:.2} | {:.2} |\n",
        frames.len(),
        percentile(&frames, 0.5),
        percentile(&frames, 0.95),
        percentile(&frames, 1.0),
        percentile(&ingest, 0.5),
        percentile(&ingest, 0.95),
        percentile(&ingest, 1.0),
        percentile(&ui, 0.5),
        percentile(&ui, 0.95),
        percentile(&ui, 1.0),
    );
}
