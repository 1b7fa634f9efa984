//! Benchmarks of the fusion engine (docs/performance.md has the results and their reading).
//!
//! - `standard`: field-b (scenarios/field-b.json), 600 s, N = 15, N_L = 5, one 1081-beam scan
//!   per second, beacons every second. Ingest of all windows per method, and random access
//!   (`Engine::snapshot(k)` for random k).
//! - `heavy`: the same field and team with the scanners at 40 Hz (120 000 scans, 130 million
//!   beams): ingest (adaptive), the cost of each window (which bounds what a time-sliced viewer
//!   spends per frame), random access.
//! - `large`: scenarios/large.json, 1 km × 1 km in 0.5 m cells, 60 nodes of which 20 scan, one
//!   hour: one timed run.
//! - `reference`: the paper-literal reference (`engine::reference`) against the engine on the
//!   same drill: ingest with the weights searched by brute force, and random access.
//! - `scaling`: ingest against drill length, node count, beams per scan and grid size.
//! - `standard-table`: the standard drill's table alone, without criterion (scripts/bench.sh
//!   ratio pairs it with the same drill in headless Chromium).
//!
//! `cargo bench --no-default-features --bench engine` runs all but `memory` (about 25 minutes
//! here); `RESCUEMAP_BENCH=standard,reference cargo bench …` runs some parts, and
//! `RESCUEMAP_BENCH=memory` measures the peak memory of the heavy drill in a process that does
//! nothing else (scripts/bench.sh runs everything). Criterion measures the
//! repeated runs; the tables after its output are timed directly, seven runs each unless
//! stated, and give the median with the minimum and maximum. Timings are wall-clock on a
//! machine that may be shared; nothing here asserts on a time.

use criterion::Criterion;
use rescuemap::drill::Drill;
use rescuemap::engine::reference::{ReferenceEngine, ReferenceOptions, layers_at, search_weights, weight_grid};
use rescuemap::engine::{Engine, EngineConfig, Method, build_windows};
use rescuemap::sim::{Scenario, simulate};
use std::hint::black_box;
use std::time::{Duration, Instant};

fn scenario(name: &str) -> Scenario {
    let path = format!("{}/scenarios/{name}.json", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    Scenario::from_json(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn drill(name: &str, edit: impl FnOnce(&mut Scenario)) -> Drill {
    let mut s = scenario(name);
    edit(&mut s);
    simulate(&s, 1).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn standard_drill() -> Drill {
    drill("field-b", |_| {})
}

fn heavy_drill() -> Drill {
    drill("field-b", |s| s.sensors.lrs.rate_hz = 40.0)
}

fn config(drill: &Drill, method: Method) -> EngineConfig {
    EngineConfig::for_drill(drill, method).unwrap_or_else(|e| panic!("{e}"))
}

fn run(drill: &Drill, method: Method) -> Engine {
    Engine::run(drill, config(drill, method)).unwrap_or_else(|e| panic!("{e}")).0
}

/// Median, minimum and maximum.
fn spread(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[0], v[v.len() - 1])
}

fn percentile(v: &[f64], p: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn seconds<T>(f: impl FnOnce() -> T) -> (f64, T) {
    let t = Instant::now();
    let out = f();
    (t.elapsed().as_secs_f64(), out)
}

/// Peak resident memory of this process so far (Linux), in MB.
fn peak_rss_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn ms(s: f64) -> String {
    format!("{:.2}", s * 1e3)
}

/// Scans a viewer step labels at most (`app::session::SCANS_PER_STEP`).
const SCANS_PER_STEP: usize = 40;

/// Ingest in steps of at most `step_scans` scans (`Engine::ingest_part`; `usize::MAX` takes
/// one window a step); the seconds of each step.
fn in_steps(drill: &Drill, method: Method, step_scans: usize) -> (Engine, Vec<f64>) {
    let config = config(drill, method);
    let windows = build_windows(drill, &config.window).unwrap_or_else(|e| panic!("{e}"));
    let mut engine = Engine::new(config);
    let mut times = Vec::new();
    for w in &windows.windows {
        loop {
            let t = Instant::now();
            let done = engine.ingest_part(drill, w, step_scans);
            times.push(t.elapsed().as_secs_f64());
            if done {
                break;
            }
        }
    }
    (engine, times)
}

/// Ingest one window at a time; the seconds of each.
fn per_window(drill: &Drill, method: Method) -> (Engine, Vec<f64>) {
    in_steps(drill, method, usize::MAX)
}

/// Seconds of `count` snapshots at seeded random windows.
fn snapshots(engine: &Engine, count: usize, seed: u64) -> Vec<f64> {
    let mut rng = rescuemap::rng::Rng::new(seed);
    (0..count)
        .map(|_| {
            let k = rng.below(engine.len());
            let t = Instant::now();
            black_box(engine.snapshot(k));
            t.elapsed().as_secs_f64()
        })
        .collect()
}

fn table_row(cells: &[String]) {
    println!("| {} |", cells.join(" | "));
}

fn standard(c: &mut Criterion) {
    let drill = standard_drill();
    let mut g = c.benchmark_group("standard");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(20));
    for method in Method::ALL {
        g.bench_function(format!("ingest/{method}"), |b| b.iter(|| black_box(run(&drill, method))));
    }
    let engine = run(&drill, Method::Adaptive);
    let mut rng = rescuemap::rng::Rng::new(7);
    g.bench_function("snapshot/adaptive", |b| b.iter(|| black_box(engine.snapshot(rng.below(engine.len())))));
    g.finish();

    standard_table(&drill);
    random_access("standard", &engine);
}

/// The standard drill's table: seven timed runs of each method, and one run's per-window times.
fn standard_table(drill: &Drill) {
    println!("\n### standard: field-b, 600 s, N = 15, N_L = 5, 1 scan/s ({} scans)\n", drill.scans.len());
    table_row(
        &["method", "ingest s (median)", "min", "max", "per window ms p50", "p95", "max", "engine MB"]
            .map(String::from),
    );
    table_row(&["---"; 8].map(String::from));
    for method in Method::ALL {
        let runs: Vec<f64> = (0..7).map(|_| seconds(|| black_box(run(drill, method))).0).collect();
        let (med, lo, hi) = spread(runs);
        let (engine, w) = per_window(drill, method);
        table_row(&[
            method.to_string(),
            format!("{med:.3}"),
            format!("{lo:.3}"),
            format!("{hi:.3}"),
            ms(percentile(&w, 0.5)),
            ms(percentile(&w, 0.95)),
            ms(percentile(&w, 1.0)),
            format!("{:.1}", engine.memory_bytes() as f64 / 1e6),
        ]);
    }
}

fn random_access(name: &str, engine: &Engine) {
    let s = snapshots(engine, 200, 11);
    println!(
        "\n{name}, random access, 200 snapshots at random windows: p50 {} ms, p95 {} ms, max {} ms\n",
        ms(percentile(&s, 0.5)),
        ms(percentile(&s, 0.95)),
        ms(percentile(&s, 1.0))
    );
}

fn heavy(c: &mut Criterion) {
    let before = peak_rss_mb();
    let (sim_s, drill) = seconds(heavy_drill);
    let beams: usize = drill.scans.iter().map(|s| s.ranges_m.len()).sum();
    let ranges_mb = drill.scans.iter().map(|s| s.ranges_m.packed_bytes()).sum::<usize>() as f64 / 1e6;
    let after_sim = peak_rss_mb();
    let mut g = c.benchmark_group("heavy");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(60));
    g.bench_function("ingest/adaptive", |b| b.iter(|| black_box(run(&drill, Method::Adaptive))));
    g.finish();
    println!(
        "\n### heavy: field-b at 40 scans/s ({} scans, {beams} beams, {ranges_mb:.0} MB of ranges; simulated in {sim_s:.1} s)\n",
        drill.scans.len()
    );
    table_row(&["method", "ingest s", "per window ms p50", "p95", "max", "engine MB"].map(String::from));
    table_row(&["---"; 6].map(String::from));
    let mut adaptive = None;
    for method in Method::ALL {
        let (t, (engine, w)) = seconds(|| per_window(&drill, method));
        table_row(&[
            method.to_string(),
            format!("{t:.2}"),
            ms(percentile(&w, 0.5)),
            ms(percentile(&w, 0.95)),
            ms(percentile(&w, 1.0)),
            format!("{:.1}", engine.memory_bytes() as f64 / 1e6),
        ]);
        if method == Method::Adaptive {
            adaptive = Some(engine);
        }
    }
    if let Some(engine) = adaptive {
        random_access("heavy", &engine);
    }
    let (_, steps) = in_steps(&drill, Method::Adaptive, SCANS_PER_STEP);
    println!(
        "heavy, adaptive in the viewer's steps of {SCANS_PER_STEP} scans: {} steps, p50 {} ms, p95 {} ms, max {} ms\n",
        steps.len(),
        ms(percentile(&steps, 0.5)),
        ms(percentile(&steps, 0.95)),
        ms(percentile(&steps, 1.0))
    );
    println!(
        "heavy, peak resident memory of the bench process: {before:.0} MB before simulating, {after_sim:.0} MB after, {:.0} MB after ingesting (see scripts/bench.sh for a process of its own)\n",
        peak_rss_mb()
    );
}

fn large() {
    let (sim_s, drill) = seconds(|| drill("large", |_| {}));
    let config = config(&drill, Method::Adaptive);
    println!(
        "\n### large: {} × {} cells of {} m, {} nodes ({} scanning), {} scans, simulated in {sim_s:.0} s\n",
        config.grid.width,
        config.grid.height,
        config.grid.cell_m,
        drill.nodes.len(),
        drill.nodes.iter().filter(|n| n.lrs).count(),
        drill.scans.len()
    );
    table_row(
        &["method", "ingest s", "per window ms p50", "p95", "max", "snapshot ms p50", "p95", "engine MB"]
            .map(String::from),
    );
    table_row(&["---"; 8].map(String::from));
    for method in [Method::Adaptive, Method::Previous] {
        let (t, (engine, w)) = seconds(|| per_window(&drill, method));
        let s = snapshots(&engine, 10, 3);
        table_row(&[
            method.to_string(),
            format!("{t:.1}"),
            ms(percentile(&w, 0.5)),
            ms(percentile(&w, 0.95)),
            ms(percentile(&w, 1.0)),
            ms(percentile(&s, 0.5)),
            ms(percentile(&s, 0.95)),
            format!("{:.0}", engine.memory_bytes() as f64 / 1e6),
        ]);
    }
    println!("\nlarge, peak resident memory of the bench process so far: {:.0} MB\n", peak_rss_mb());
}

fn reference(c: &mut Criterion) {
    // Small enough for the reference to finish in seconds: field-b, 120 s. Anti-aliasing is
    // off in the engine here, as the reference has none (it maps Eq. 3/4 only).
    let drill = drill("field-b", |s| s.duration_s = 120.0);
    let plain = |method: Method| {
        let mut c = config(&drill, method);
        c.set("surface.enabled", "false").unwrap_or_else(|e| panic!("{e}"));
        c
    };
    let (adaptive, empirical) = (plain(Method::Adaptive), plain(Method::Empirical));
    let windows = build_windows(&drill, &adaptive.window).unwrap_or_else(|e| panic!("{e}")).windows;
    let grid = weight_grid(0.5, &[0.0]);
    let options = ReferenceOptions::like_engine();
    let engine_run =
        |c: &EngineConfig| black_box(Engine::run(&drill, c.clone()).unwrap_or_else(|e| panic!("{e}")).0.len());
    let reference_weights =
        || black_box(search_weights(&drill, &adaptive, &windows, windows.len() - 1, &grid, options).best);
    let reference_layers = || {
        let mut r = ReferenceEngine::new(empirical.clone(), options);
        for w in &windows {
            r.ingest(&drill, w);
        }
        black_box(r.len())
    };
    let mut g = c.benchmark_group("reference");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(20));
    g.bench_function("engine/adaptive-without-anti-aliasing", |b| b.iter(|| engine_run(&adaptive)));
    g.bench_function("reference/layers+brute-force-weights", |b| b.iter(reference_weights));
    g.finish();

    let time = |f: &dyn Fn()| spread((0..5).map(|_| seconds(f).0).collect());
    let labels = (
        time(&|| {
            engine_run(&empirical);
        }),
        time(&|| {
            reference_layers();
        }),
    );
    let weights = (
        time(&|| {
            engine_run(&adaptive);
        }),
        time(&|| {
            reference_weights();
        }),
    );
    let engine = Engine::run(&drill, adaptive.clone()).unwrap_or_else(|e| panic!("{e}")).0;
    let ks: Vec<usize> = (0..5).map(|i| (windows.len() - 1) * (i + 1) / 5).collect();
    let snap = spread(ks.iter().map(|&k| seconds(|| black_box(engine.snapshot(k))).0).collect());
    let replay = spread(
        ks.iter().map(|&k| seconds(|| black_box(layers_at(&drill, &adaptive, &windows, k, options))).0).collect(),
    );
    println!("\n### reference: field-b, 120 s ({} windows), weights on a {}-point grid\n", windows.len(), grid.len());
    table_row(&["what", "engine s (median, min–max)", "reference s", "reference ÷ engine"].map(String::from));
    table_row(&["---"; 4].map(String::from));
    let row = |what: &str, a: (f64, f64, f64), b: (f64, f64, f64)| {
        table_row(&[
            what.to_string(),
            format!("{:.4} ({:.4}–{:.4})", a.0, a.1, a.2),
            format!("{:.4} ({:.4}–{:.4})", b.0, b.1, b.2),
            format!("{:.1}", b.0 / a.0),
        ])
    };
    row("ingest, labels (empirical: label counts; reference: kernels spread into f64 layers)", labels.0, labels.1);
    row("ingest, weights (adaptive: Gaussian filter; reference: brute force)", weights.0, weights.1);
    row("the state at a window (snapshot; reference: replay from window 0)", snap, replay);
    let per_window_mb = 6.0 * adaptive.grid.len() as f64 * 8.0 / 1e6;
    println!(
        "\nto hold every window: the engine {:.1} MB; the reference's layers {per_window_mb:.2} MB a window, {:.0} MB for these {} (or replays, as above)\n",
        engine.memory_bytes() as f64 / 1e6,
        per_window_mb * windows.len() as f64,
        windows.len()
    );
}

fn scaling() {
    println!("\n### scaling: adaptive ingest against the data (field-b unless stated; median of 3 runs)\n");
    table_row(
        &["variable", "value", "windows", "scans", "beams", "grid cells", "ingest s", "µs per window", "ns per beam"]
            .map(String::from),
    );
    table_row(&["---"; 9].map(String::from));
    let measure = |variable: &str, value: String, drill: Drill| {
        let config = config(&drill, Method::Adaptive);
        let windows = build_windows(&drill, &config.window).map(|w| w.windows.len()).unwrap_or(0);
        let beams: usize = drill.scans.iter().map(|s| s.ranges_m.len()).sum();
        let (t, _, _) = spread((0..3).map(|_| seconds(|| black_box(run(&drill, Method::Adaptive))).0).collect());
        table_row(&[
            variable.to_string(),
            value,
            windows.to_string(),
            drill.scans.len().to_string(),
            beams.to_string(),
            config.grid.len().to_string(),
            format!("{t:.3}"),
            format!("{:.0}", t / windows.max(1) as f64 * 1e6),
            format!("{:.0}", t / beams.max(1) as f64 * 1e9),
        ]);
    };
    for d in [150.0, 300.0, 600.0, 1200.0] {
        measure("duration s", format!("{d}"), drill("field-b", |s| s.duration_s = d));
    }
    for (n, l) in [(5, 2), (15, 5), (30, 10), (60, 20)] {
        measure("nodes (LRS)", format!("{n} ({l})"), drill("field-b", |s| (s.team.nodes, s.team.lrs_nodes) = (n, l)));
    }
    for step in [1.0, 0.5, 0.25] {
        measure("beam step °", format!("{step}"), drill("field-b", |s| s.sensors.lrs.step_deg = step));
    }
    // The same logs on a larger site: bounds padded so that the grid has 1, 4 and 16 times the
    // cells; the data, and so the labels, stay the same.
    for f in [1.0f64, 2.0, 4.0] {
        let mut d = standard_drill();
        let b = d.bounds();
        let (w, h) = (b.width_m(), b.height_m());
        d.config.bounds = Some(rescuemap::drill::Bounds {
            min_x: b.min_x,
            min_y: b.min_y,
            max_x: b.min_x + w * f,
            max_y: b.min_y + h * f,
        });
        measure("grid area ×", format!("{}", f * f), d);
    }
    println!();
}

/// The peak memory of simulating and ingesting the heavy drill, meant to run in a process of
/// its own (`RESCUEMAP_BENCH=memory`, as scripts/bench.sh does).
fn memory() {
    let start = peak_rss_mb();
    let drill = heavy_drill();
    let ranges_mb = drill.scans.iter().map(|s| s.ranges_m.packed_bytes()).sum::<usize>() as f64 / 1e6;
    let simulated = peak_rss_mb();
    let engine = run(&drill, Method::Adaptive);
    let ingested = peak_rss_mb();
    let snap = engine.snapshot(engine.len() / 2);
    println!(
        "\n### memory: heavy, adaptive (peak resident set of this process)\n\n| stage | peak MB |\n| --- | --- |\n| start | {start:.0} |\n| simulated ({ranges_mb:.0} MB of ranges) | {simulated:.0} |\n| ingested (engine holds {:.1} MB) | {ingested:.0} |\n| one snapshot | {:.0} |\n",
        engine.memory_bytes() as f64 / 1e6,
        peak_rss_mb()
    );
    black_box(snap);
}

fn main() {
    let parts = std::env::var("RESCUEMAP_BENCH").unwrap_or_else(|_| "standard,heavy,large,reference,scaling".into());
    let wants = |p: &str| parts.split(',').any(|x| x.trim() == p);
    let mut c = Criterion::default().configure_from_args();
    if wants("standard") {
        standard(&mut c);
    }
    if wants("standard-table") {
        standard_table(&standard_drill());
    }
    if wants("reference") {
        reference(&mut c);
    }
    if wants("heavy") {
        heavy(&mut c);
    }
    if wants("scaling") {
        scaling();
    }
    if wants("large") {
        large();
    }
    if wants("memory") {
        memory();
    }
    c.final_summary();
}
