//! The headless commands: simulate, pack, fuse, eval and info. Each reads what it needs from
//! the file system, calls the library, and writes or prints the result.

use super::load::read_drill_path;
use crate::drill::Drill;
use crate::engine::{Engine, EngineConfig, Estimate, IndoorWeightSet, Method, Shrinkage, WeightSet};
use crate::formats::{self, Limits};
use crate::num::{Num, seconds};
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Loads a drill (folder, zip, bundle or single log), printing what the readers skipped.
pub fn load(path: &Path) -> Result<Drill> {
    let loaded = read_drill_path(path, &Limits::default())?;
    for w in &loaded.warnings {
        errln!("warning: {w}");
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
    if let Some(why) = formats::capacity::passed(&drill) {
        bail!("{}: the simulated drill has {why} (shorten duration_s or lower the rates)", scenario.display());
    }
    write_folder(&drill, out)?;
    errln!(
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

/// Writes a drill as an interchange folder. A folder that holds anything else is refused: the
/// readers would take a stray log, or an older drill's truth, as part of the drill written.
pub fn write_folder(drill: &Drill, out: &Path) -> Result<()> {
    let files = formats::folder::write(drill);
    if let Ok(entries) = std::fs::read_dir(out) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            // What the readers pass over (maps written beside the drill, notes, hidden files)
            // may stay.
            if !files.iter().any(|(n, _)| *n == name) && !formats::is_junk(&name) {
                bail!(
                    "--out {}: the folder already holds {name}, which would be read as part of the drill; \
                     choose a new or empty folder",
                    out.display()
                );
            }
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    for (name, bytes) in files {
        let path = out.join(&name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
        }
        std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// `rescuemap pack DRILL --out FILE`.
pub fn pack(drill_path: &Path, out: &Path) -> Result<()> {
    // Readers know a bundle by its name: a bundle written as `x.zip` would not open as one.
    if !out.extension().is_some_and(|e| e.eq_ignore_ascii_case("rmap")) {
        bail!(
            "--out {}: a bundle's name ends in .rmap, which is how the viewer and the readers know it",
            out.display()
        );
    }
    let drill = load(drill_path)?;
    let bytes = formats::bundle::write(&drill);
    std::fs::write(out, &bytes).with_context(|| format!("cannot write {}", out.display()))?;
    errln!("{} → {} ({} bytes)", drill_path.display(), out.display(), bytes.len());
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
    /// The adaptive map's shrinkage toward the prior (its prior weights on raw layers and n0),
    /// null for the other methods: with the weights, what rebuilds M from the layers.
    shrinkage: Option<Shrinkage>,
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
    let prefix = map_prefix(prefix)?;
    let drill = load(drill_path)?;
    // A drill.json alone, rows of "no fix" only, scans without a pose, or logs without a
    // position (their warnings above say why): an empty map would look like a site of nothing
    // but obstacles.
    if drill.positions().next().is_none() {
        bail!("nothing to map: {} holds no position, neither a fix nor a scan's own pose", drill_path.display());
    }
    let mut config = EngineConfig::for_drill(&drill, method)?;
    config.seed = seed;
    for (k, v) in params {
        config.set(k, v).map_err(|e| anyhow::anyhow!("--param {k}={v}: {e}"))?;
    }
    let windows = crate::engine::build_windows(&drill, &config.window)?;
    let dt = config.window.window_s;
    let end_s = windows.windows.last().map_or(0.0, |w| w.t1_s);
    let n = match until_s {
        Some(t) if t.is_finite() && t >= 0.0 => {
            if t < 0.5 * dt {
                errln!(
                    "warning: --until {} s is before the end of the first window ({} s): the map is the first window's",
                    Num(t),
                    Num(dt)
                );
            }
            if t > end_s + 0.5 * dt {
                errln!(
                    "warning: --until {} s is after the drill's end ({} s): the map is the end's",
                    Num(t),
                    Num(end_s)
                );
            }
            ((t / dt).round() as usize).clamp(1, windows.windows.len())
        }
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
        std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
    }
    for (ext, bytes) in [
        ("pgm", crate::export::map_pgm(map)),
        ("yaml", crate::export::map_yaml(map, &format!("{stem}.pgm")).into_bytes()),
        ("png", crate::export::map_png(map)),
    ] {
        let path = with_ext(ext);
        std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))?;
    }
    errln!(
        "{} at {} s ({method}): {} × {} cells of {} m, {:.1} % obstacle → {}.{{pgm,yaml,png}}",
        drill.config.name,
        seconds(windows.windows[k].t1_s),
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
            shrinkage: map.shrinkage,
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
        outln!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}

/// The prefix `--map-out` names: `DIR/site` for DIR/site.pgm, .yaml and .png (a `site.pgm`
/// given in full is the same prefix). A folder is refused: `DIR/` would write `DIR.pgm` beside it.
fn map_prefix(prefix: &Path) -> Result<PathBuf> {
    let text = prefix.to_string_lossy();
    if text.ends_with(std::path::MAIN_SEPARATOR) || text.ends_with('/') || prefix.is_dir() {
        bail!(
            "--map-out {}: expected a file name prefix such as {}/site (for site.pgm, site.yaml and site.png), not a folder",
            prefix.display(),
            text.trim_end_matches(['/', std::path::MAIN_SEPARATOR])
        );
    }
    let known = prefix.extension().is_some_and(|e| ["pgm", "yaml", "png"].iter().any(|k| e.eq_ignore_ascii_case(k)));
    let prefix = if known { prefix.with_extension("") } else { prefix.to_path_buf() };
    // The YAML names the image by its file name, which must read back as written.
    match prefix.file_name().map(|n| n.to_str()) {
        Some(Some(n)) if !n.chars().any(char::is_control) => Ok(prefix),
        Some(_) => bail!(
            "--map-out {}: the file name must be text without control characters (the .yaml names the image by it)",
            prefix.display()
        ),
        None => bail!("--map-out {}: expected a file name prefix such as out/site", prefix.display()),
    }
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
    // A method named twice is scored once.
    let mut unique: Vec<Method> = Vec::with_capacity(methods.len());
    for m in methods {
        if !unique.contains(m) {
            unique.push(*m);
        }
    }
    let report = crate::eval::evaluate(&drill, &unique, every_s, seed, params)?;
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    outln!(
        "{}: {} cells, {} paths; all-obstacle map CRR {:.1} %",
        report.drill,
        report.cells,
        report.paths,
        100.0 * report.all_obstacle_crr
    );
    let times: Vec<f64> = report.methods.first().map(|m| m.points.iter().map(|p| p.t_s).collect()).unwrap_or_default();
    out!("{:>10}", "t (s)");
    for m in &report.methods {
        // As wide as a cell below: " 92.5 %  99 %" right-aligned in 21 characters.
        out!(" {:>20}", format!("{} CRR / path", m.method));
    }
    outln!();
    for (i, t) in times.iter().enumerate() {
        out!("{:>10}", seconds(*t).to_string());
        for m in &report.methods {
            match m.points.get(i) {
                Some(p) => out!(" {:>11.1} % {:>4.0} %", 100.0 * p.crr, 100.0 * p.path_recognition),
                None => out!(" {:>20}", "-"),
            }
        }
        outln!();
    }
    for m in &report.methods {
        let w = m.final_weights;
        out!(
            "{:>10}: w_p:o {:.3} w_p:m {:.3} w_c:o {:.3} w_c:m {:.3} α {:.3} (on raw layers)",
            m.method,
            w.w_po,
            w.w_pm,
            w.w_co,
            w.w_cm,
            w.alpha
        );
        if m.method.adaptive() {
            let e = m.final_outdoor.map;
            out!("; normalised {:.2} {:.2} {:.2} {:.2} α {:.3}", e[0], e[1], e[2], e[3], e[4]);
        }
        outln!();
    }
    Ok(())
}

/// `rescuemap info DRILL`.
pub fn info(drill_path: &Path) -> Result<()> {
    let d = load(drill_path)?;
    let lrs = d.nodes.iter().filter(|n| n.lrs).count();
    let b = d.bounds();
    outln!("name       {}", d.config.name);
    outln!("nodes      {} ({} with LRS)", d.nodes.len(), lrs);
    outln!("duration   {:.1} s in windows of {} s", d.duration_s(), d.config.window_s);
    outln!("bounds     x {:.1}..{:.1}, y {:.1}..{:.1} m", b.min_x, b.max_x, b.min_y, b.max_y);
    outln!("fixes      {} ({} without a position)", d.fixes.len(), d.fixes.iter().filter(|f| f.xy.is_none()).count());
    outln!("beacons    {} events", d.beacons.len());
    outln!("scans      {} ({} beams)", d.scans.len(), d.scans.iter().map(|s| s.ranges_m.len()).sum::<usize>());
    outln!(
        "truth      {}",
        d.truth.as_ref().map_or("none".to_string(), |t| format!(
            "{}, {}",
            counted(t.obstacles.len(), "obstacle"),
            counted(t.paths.len(), "path")
        ))
    );
    Ok(())
}

/// "1 path", "2 paths".
pub fn counted(n: usize, what: &str) -> String {
    if n == 1 { format!("1 {what}") } else { format!("{n} {what}s") }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn a_drill_is_written_only_where_nothing_else_would_be_read_with_it() {
        let dir = std::env::temp_dir().join(format!("rescuemap-write-folder-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let drill = Drill::default();
        write_folder(&drill, &dir).unwrap();
        // Written again over itself: the same files.
        write_folder(&drill, &dir).unwrap();
        std::fs::write(dir.join("n01.gpx"), "<gpx/>").unwrap();
        let e = write_folder(&drill, &dir).unwrap_err().to_string();
        assert!(e.contains("already holds n01.gpx"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn map_out_is_a_prefix_not_a_folder() {
        // `out/site` and `out/site.pgm` both write out/site.{pgm,yaml,png}; `out/` and an
        // existing folder would have written out.pgm beside the folder, and are refused.
        assert_eq!(map_prefix(Path::new("out/site")).unwrap(), PathBuf::from("out/site"));
        // A name the .yaml could not give back as it is, or none at all.
        for bad in ["out/t\tb", "out/.."] {
            assert!(map_prefix(Path::new(bad)).unwrap_err().to_string().starts_with("--map-out"), "{bad}");
        }
        assert_eq!(map_prefix(Path::new("out/site.PGM")).unwrap(), PathBuf::from("out/site"));
        assert_eq!(map_prefix(Path::new("out/site.v2")).unwrap(), PathBuf::from("out/site.v2"));
        assert!(map_prefix(Path::new("out/")).unwrap_err().to_string().contains("not a folder"));
        assert!(map_prefix(&std::env::temp_dir()).is_err());
        assert_eq!(
            (counted(1, "path"), counted(2, "path"), counted(0, "seed")),
            ("1 path".into(), "2 paths".into(), "0 seeds".into())
        );
    }
}
