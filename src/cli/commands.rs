//! The headless commands: simulate, pack, fuse, eval and info. Each reads what it needs from
//! the file system, calls the library, and writes or prints the result.

use super::load::read_drill_path;
use crate::drill::Drill;
use crate::engine::{Engine, EngineConfig, Estimate, IndoorWeightSet, Method, WeightSet};
use crate::formats::{self, Limits};
use crate::num::Num;
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Loads a drill (folder, zip, bundle or single log), printing what the readers skipped.
pub fn load(path: &Path) -> Result<Drill> {
    let loaded = read_drill_path(path, &Limits::default())?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    Ok(loaded.drill)
}

/// `rescuemap simulate SCENARIO --out DIR --seed N`.
pub fn simulate(scenario: &Path, out: &Path, seed: u64, duration_s: Option<f64>, scan_hz: Option<f64>) -> Result<()> {
    let text = std::fs::read_to_string(scenario).with_context(|| format!("cannot read {}", scenario.display()))?;
    let mut sc = crate::sim::Scenario::from_json(&text).with_context(|| format!("in {}", scenario.display()))?;
    if let Some(d) = duration_s {
        sc.duration_s = d;
    }
    if let Some(hz) = scan_hz {
        sc.sensors.lrs.rate_hz = hz;
    }
    let drill = crate::sim::simulate(&sc, seed).with_context(|| format!("simulating {}", scenario.display()))?;
    write_folder(&drill, out)?;
    eprintln!(
        "{}: {} nodes, {} fixes, {} beacon events, {} scans, {:.0} s → {}",
        drill.config.name,
        drill.nodes.len(),
        drill.fixes.len(),
        drill.beacons.len(),
        drill.scans.len(),
        drill.duration_s(),
        out.display()
    );
    Ok(())
}

/// Writes a drill as an interchange folder.
pub fn write_folder(drill: &Drill, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    for (name, bytes) in formats::folder::write(drill) {
        let path = out.join(&name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)?;
        }
        std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// `rescuemap pack DRILL --out FILE`.
pub fn pack(drill_path: &Path, out: &Path) -> Result<()> {
    let drill = load(drill_path)?;
    let bytes = formats::bundle::write(&drill);
    std::fs::write(out, &bytes).with_context(|| format!("cannot write {}", out.display()))?;
    eprintln!("{} → {} ({} bytes)", drill_path.display(), out.display(), bytes.len());
    Ok(())
}

#[derive(Serialize)]
struct WindowWeights {
    window: usize,
    t_s: f64,
    weights: WeightSet,
    indoor_weights: IndoorWeightSet,
    outdoor: Estimate,
    indoor: Estimate,
    placements: usize,
}

#[derive(Serialize)]
struct FuseReport {
    drill: String,
    method: Method,
    until_s: f64,
    window: usize,
    width: usize,
    height: usize,
    cell_m: f64,
    origin: [f64; 2],
    obstacle_share: f64,
    final_weights: WeightSet,
    final_indoor_weights: IndoorWeightSet,
    windows: Vec<WindowWeights>,
}

/// `rescuemap fuse DRILL [--method M] [--until T] --map-out PREFIX [--json]`.
pub fn fuse(
    drill_path: &Path,
    method: Method,
    until_s: Option<f64>,
    prefix: &Path,
    json: bool,
    seed: u64,
    params: &[(String, String)],
) -> Result<()> {
    let drill = load(drill_path)?;
    let mut config = EngineConfig::for_drill(&drill, method)?;
    config.seed = seed;
    for (k, v) in params {
        config.set(k, v).map_err(|e| anyhow::anyhow!("--param {k}={v}: {e}"))?;
    }
    let windows = crate::engine::build_windows(&drill, &config.window)?;
    let dt = config.window.window_s;
    let n = match until_s {
        Some(t) if t.is_finite() && t >= 0.0 => ((t / dt).round() as usize).clamp(1, windows.windows.len()),
        Some(t) => bail!("--until must be a time in seconds from the drill start, got {}", Num(t)),
        None => windows.windows.len(),
    };
    let mut engine = Engine::new(config);
    for w in &windows.windows[..n] {
        engine.ingest(&drill, w);
    }
    let k = n - 1;
    let snap = engine.snapshot(k).context("the drill has no windows")?;
    let map = &snap.map;
    let stem = prefix.file_name().and_then(|s| s.to_str()).context("--map-out needs a file name prefix")?;
    let with_ext = |ext: &str| -> PathBuf { prefix.with_file_name(format!("{stem}.{ext}")) };
    if let Some(parent) = prefix.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)?;
    }
    std::fs::write(with_ext("pgm"), crate::export::map_pgm(map))?;
    std::fs::write(with_ext("yaml"), crate::export::map_yaml(map, &format!("{stem}.pgm")))?;
    std::fs::write(with_ext("png"), crate::export::map_png(map))?;
    eprintln!(
        "{} at {:.0} s ({method}): {} × {} cells of {} m, {:.1} % obstacle → {}.{{pgm,yaml,png}}",
        drill.config.name,
        Num(windows.windows[k].t1_s),
        map.grid.width,
        map.grid.height,
        Num(map.grid.cell_m),
        100.0 * map.obstacle_share(),
        prefix.display()
    );
    if json {
        let report = FuseReport {
            drill: drill.config.name.clone(),
            method,
            until_s: windows.windows[k].t1_s,
            window: k,
            width: map.grid.width,
            height: map.grid.height,
            cell_m: map.grid.cell_m,
            origin: [map.grid.min_x, map.grid.min_y],
            obstacle_share: map.obstacle_share(),
            final_weights: snap.record.weights,
            final_indoor_weights: snap.record.indoor_weights,
            windows: engine
                .records()
                .iter()
                .enumerate()
                .map(|(i, r)| WindowWeights {
                    window: i,
                    t_s: windows.windows[i].t1_s,
                    weights: r.weights,
                    indoor_weights: r.indoor_weights,
                    outdoor: r.outdoor,
                    indoor: r.indoor,
                    placements: r.placements.len(),
                })
                .collect(),
        };
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}

/// `rescuemap eval DRILL [--json] [--every S] [--methods a,b]`.
pub fn eval(
    drill_path: &Path,
    methods: &[Method],
    every_s: f64,
    json: bool,
    seed: u64,
    params: &[(String, String)],
) -> Result<()> {
    let drill = load(drill_path)?;
    let report = crate::eval::evaluate(&drill, methods, every_s, seed, params)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "{}: {} cells, {} paths; all-obstacle map CRR {:.1} %",
        report.drill,
        report.cells,
        report.paths,
        100.0 * report.all_obstacle_crr
    );
    let times: Vec<f64> = report.methods.first().map(|m| m.points.iter().map(|p| p.t_s).collect()).unwrap_or_default();
    print!("{:>10}", "t (s)");
    for m in &report.methods {
        print!(" {:>18}", format!("{} CRR / path", m.method));
    }
    println!();
    for (i, t) in times.iter().enumerate() {
        print!("{:>10}", format!("{:.0}", Num(*t)));
        for m in &report.methods {
            match m.points.get(i) {
                Some(p) => print!(" {:>11.1} % {:>4.0} %", 100.0 * p.crr, 100.0 * p.path_recognition),
                None => print!(" {:>18}", "-"),
            }
        }
        println!();
    }
    for m in &report.methods {
        let w = m.final_weights;
        print!(
            "{:>10}: w_p:o {:.3} w_p:m {:.3} w_c:o {:.3} w_c:m {:.3} α {:.3} (on raw layers)",
            m.method, w.w_po, w.w_pm, w.w_co, w.w_cm, w.alpha
        );
        if m.method.adaptive() {
            let e = m.final_outdoor.map;
            print!("; normalised {:.2} {:.2} {:.2} {:.2} α {:.3}", e[0], e[1], e[2], e[3], e[4]);
        }
        println!();
    }
    Ok(())
}

/// `rescuemap info DRILL`.
pub fn info(drill_path: &Path) -> Result<()> {
    let d = load(drill_path)?;
    let lrs = d.nodes.iter().filter(|n| n.lrs).count();
    let b = d.bounds();
    println!("name       {}", d.config.name);
    println!("nodes      {} ({} with LRS)", d.nodes.len(), lrs);
    println!("duration   {:.1} s in windows of {} s", d.duration_s(), d.config.window_s);
    println!("bounds     x {:.1}..{:.1}, y {:.1}..{:.1} m", b.min_x, b.max_x, b.min_y, b.max_y);
    println!("fixes      {} ({} without a position)", d.fixes.len(), d.fixes.iter().filter(|f| f.xy.is_none()).count());
    println!("beacons    {} events", d.beacons.len());
    println!("scans      {} ({} beams)", d.scans.len(), d.scans.iter().map(|s| s.ranges_m.len()).sum::<usize>());
    println!(
        "truth      {}",
        d.truth.as_ref().map_or("none".to_string(), |t| format!(
            "{} obstacles, {} paths",
            t.obstacles.len(),
            t.paths.len()
        ))
    );
    Ok(())
}
