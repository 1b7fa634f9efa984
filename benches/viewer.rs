//! The viewer's own work per frame while it ingests the heavy drill (field-b with the scanners
//! at 40 Hz: 200 scans a window), driven by egui_kittest without a GPU: each frame's wall time
//! covers the app's update (ingest slices, snapshot, textures, layout) and egui's tessellation,
//! plus kittest's accessibility tree, which a browser frame does not build; not the GPU.
//!
//! It also counts what a frame gives the GPU to draw (egui's tessellation of it): triangles,
//! and the pixels they cover, in screenfuls. A GPU does not notice either at these sizes; a
//! browser that draws WebGL in software (SwiftShader, headless Chromium) pays for both, about
//! 20 ms of CPU a screenful and 1–2 µs a triangle on this machine (docs/performance.md).
//!
//! `cargo bench --bench viewer` (docs/performance.md). Prints, never asserts.

use egui_kittest::Harness;
use rescuemap::app::ViewerApp;
use rescuemap::app::command::Command;
use rescuemap::app::settings::Settings;
use rescuemap::sim::{Scenario, simulate};
use std::time::Instant;

fn percentile(v: &[f64], p: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(((v.len().saturating_sub(1)) as f64 * p).round() as usize).copied().unwrap_or(f64::NAN)
}

/// The triangles of this frame's meshes, and the pixels they cover in screenfuls (each
/// triangle's area, before clipping).
fn drawn(h: &Harness<'_, ViewerApp>, screen_px: f64) -> (f64, f64) {
    let out = h.output();
    let (mut triangles, mut area) = (0usize, 0f64);
    for p in h.ctx.tessellate(out.shapes.clone(), out.pixels_per_point) {
        if let egui::epaint::Primitive::Mesh(m) = &p.primitive {
            triangles += m.indices.len() / 3;
            for t in m.indices.chunks_exact(3) {
                let [a, b, c] = [t[0], t[1], t[2]].map(|i| m.vertices[i as usize].pos);
                area += f64::from(((b - a).x * (c - a).y - (c - a).x * (b - a).y).abs()) / 2.0;
            }
        }
    }
    (triangles as f64, area / screen_px)
}

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/field-b.json");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut scenario = Scenario::from_json(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    scenario.sensors.lrs.rate_hz = 40.0;
    let drill = simulate(&scenario, 1).unwrap_or_else(|e| panic!("{e}"));
    let scans = drill.scans.len();
    // The drill arrives as a user's file would: its bundle, read a slice a frame.
    let bundle = rescuemap::formats::bundle::write(&drill);
    let bytes = bundle.len();
    let app = ViewerApp::with_settings(Settings::default(), None);
    let mut h = Harness::builder()
        .with_size([1280.0, 800.0])
        .with_step_dt(1.0 / 60.0)
        .build_ui_state(|ui, app: &mut ViewerApp| app.show_ui(ui), app);
    h.state_mut().push(Command::OpenFiles(vec![("heavy.rmap".to_string(), bundle)]));
    let start = Instant::now();
    let mut reading = Vec::new();
    while h.state().session().is_none() && h.state().error().is_none() && reading.len() < 1_000_000 {
        let t = Instant::now();
        h.step();
        reading.push(t.elapsed().as_secs_f64() * 1e3);
    }
    assert!(h.state().error().is_none(), "{:?}", h.state().error());
    let read_s = start.elapsed().as_secs_f64();
    println!(
        "\n### viewer: the heavy drill's bundle ({bytes} bytes) read while drawing\n\n\
         {} frames in {read_s:.2} s until the drill opened (the last one opens it: windows, truth).\n\n\
         | per frame | p50 ms | p95 ms | max ms |\n| --- | --- | --- | --- |\n\
         | whole frame | {:.2} | {:.2} | {:.2} |\n",
        reading.len(),
        percentile(&reading, 0.5),
        percentile(&reading, 0.95),
        percentile(&reading, 1.0),
    );
    // egui_kittest draws the viewer inside a frame filled with the panel colour, which the
    // viewer (whose panels are the clear colour's) does not have in a window or a page: made
    // transparent, it is not counted with what the viewer draws.
    h.ctx.all_styles_mut(|s| s.visuals.panel_fill = egui::Color32::TRANSPARENT);
    let start = Instant::now();
    let mut frames = Vec::new();
    let (mut ingest, mut ui, mut triangles, mut covered) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    while h.state().busy() && frames.len() < 1_000_000 {
        let t = Instant::now();
        h.step();
        frames.push(t.elapsed().as_secs_f64() * 1e3);
        let stats = h.state().frame_stats();
        ingest.push(stats.ingest_ms as f64);
        ui.push(stats.ui_ms as f64);
        if frames.len() % 25 == 0 {
            let (t, a) = drawn(&h, 1280.0 * 800.0);
            triangles.push(t);
            covered.push(a);
        }
    }
    let total = start.elapsed().as_secs_f64();
    println!(
        "\n### viewer: heavy ({scans} scans) ingested while drawing 1280 × 800 frames (egui_kittest, no GPU)\n\n\
         {} frames in {total:.1} s until every requested method was fused.\n\n\
         | per frame | p50 ms | p95 ms | max ms |\n| --- | --- | --- | --- |\n\
         | whole frame (app + tessellation + accessibility tree) | {:.2} | {:.2} | {:.2} |\n\
         | of it ingesting (smoothed) | {:.2} | {:.2} | {:.2} |\n\
         | of it the rest of the app (smoothed) | {:.2} | {:.2} | {:.2} |\n\n\
         What a frame gives the GPU (every 25th frame, {} of them): p50 {:.0}, max {:.0} triangles; \
         they cover p50 {:.2}, max {:.2} screenfuls of pixels.\n",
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
        triangles.len(),
        percentile(&triangles, 0.5),
        percentile(&triangles, 1.0),
        percentile(&covered, 0.5),
        percentile(&covered, 1.0),
    );
}
