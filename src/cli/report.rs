//! `rescuemap report`: simulates scenarios over several seeds, evaluates every method, and
//! writes `results.md` with mean and spread tables, CRR-over-time charts (SVG) and the final
//! weights (the paper's Table I).

use super::svg::{Series, rate_chart};
use crate::engine::Method;
use crate::eval::{EvalReport, evaluate};
use anyhow::{Context, Result};
use std::fmt::Write;
use std::path::{Path, PathBuf};

const COLOURS: [&str; 4] = ["#d62728", "#1f77b4", "#7f7f7f", "#2ca02c"];

/// What to run.
#[derive(Clone, Debug)]
pub struct ReportSpec {
    pub scenarios: Vec<PathBuf>,
    pub seeds: Vec<u64>,
    pub every_s: f64,
    pub duration_s: Option<f64>,
    pub out_dir: PathBuf,
    pub threads: usize,
}

struct Run {
    scenario: usize,
    seed: u64,
    report: EvalReport,
}

fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len().max(1) as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, v.sqrt())
}

fn run_one(path: &Path, seed: u64, duration_s: Option<f64>, every_s: f64) -> Result<EvalReport> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut sc = crate::sim::Scenario::from_json(&text).with_context(|| format!("in {}", path.display()))?;
    if let Some(d) = duration_s {
        sc.duration_s = d;
    }
    let drill = crate::sim::simulate(&sc, seed)?;
    Ok(evaluate(&drill, &Method::ALL, every_s, seed, &[])?)
}

/// Runs the whole report and writes it.
pub fn report(spec: &ReportSpec) -> Result<()> {
    // The step, as every evaluation will check it, before anything is simulated or created.
    if !(spec.every_s.is_finite() && spec.every_s > 0.0) {
        return Err(crate::eval::EvalError::BadStep(spec.every_s)).context("--every");
    }
    // The folder first: a report that cannot be written is refused before the simulations.
    let charts = spec.out_dir.join("results");
    std::fs::create_dir_all(&charts).with_context(|| format!("--out: cannot create {}", charts.display()))?;
    let jobs: Vec<(usize, u64)> =
        (0..spec.scenarios.len()).flat_map(|s| spec.seeds.iter().map(move |&seed| (s, seed))).collect();
    // No more workers than jobs (a thread each is all they can use).
    let threads = spec.threads.clamp(1, jobs.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| -> Result<()> {
        let workers = (0..threads)
            .map(|_| {
                std::thread::Builder::new().spawn_scoped(scope, || -> Result<()> {
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(&(scenario, seed)) = jobs.get(i) else { return Ok(()) };
                        let t0 = std::time::Instant::now();
                        let report = run_one(&spec.scenarios[scenario], seed, spec.duration_s, spec.every_s)?;
                        errln!(
                            "{} seed {seed}: {:.1} s",
                            spec.scenarios[scenario].display(),
                            t0.elapsed().as_secs_f64()
                        );
                        if let Ok(mut r) = results.lock() {
                            r.push(Run { scenario, seed, report });
                        }
                    }
                })
            })
            .collect::<std::io::Result<Vec<_>>>()
            .with_context(|| format!("--threads {}: cannot start that many threads", spec.threads))?;
        for w in workers {
            w.join().map_err(|_| anyhow::anyhow!("a report worker panicked"))??;
        }
        Ok(())
    })?;
    let mut runs = results.into_inner().map_err(|_| anyhow::anyhow!("report results poisoned"))?;
    runs.sort_by_key(|r| (r.scenario, r.seed));
    write(spec, &runs)
}

fn write(spec: &ReportSpec, runs: &[Run]) -> Result<()> {
    let charts = spec.out_dir.join("results");
    let mut md = String::new();
    let seeds: Vec<String> = spec.seeds.iter().map(|s| s.to_string()).collect();
    let _ = writeln!(md, "# Results\n");
    let _ = writeln!(
        md,
        "Every method on the same simulated logs, {} per scenario ({}); mean ± standard deviation over \
         the seeds. CRR is the cell recognition rate after anti-aliasing, path the path recognition rate \
         (docs/engine.md, \"Scoring a map\", defines both); \"all obstacle\" is the CRR of the map that calls \
         every cell an obstacle. Produced by:\n",
        super::commands::counted(spec.seeds.len(), "seed"),
        seeds.join(", ")
    );
    let names: Vec<String> = spec.scenarios.iter().map(|p| p.display().to_string()).collect();
    let _ = writeln!(
        md,
        "```\ncargo build --release\ntarget/release/rescuemap report {} --seeds {} --every {}{} --out {}\n```\n",
        names.join(" "),
        seeds.join(","),
        spec.every_s,
        spec.duration_s.map_or(String::new(), |d| format!(" --duration {d}")),
        spec.out_dir.display()
    );
    let mut charts_written: Vec<String> = Vec::new();
    for (si, path) in spec.scenarios.iter().enumerate() {
        let mine: Vec<&Run> = runs.iter().filter(|r| r.scenario == si).collect();
        let Some(first) = mine.first() else { continue };
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scenario");
        let trivial: Vec<f64> = mine.iter().map(|r| r.report.all_obstacle_crr).collect();
        let (tm, _) = mean_std(&trivial);
        let _ = writeln!(
            md,
            "## {}\n\n{} cells, {} paths; all obstacle: CRR {:.1} %.\n",
            first.report.drill,
            first.report.cells,
            first.report.paths,
            100.0 * tm
        );
        let times: Vec<f64> = first.report.methods[0].points.iter().map(|p| p.t_s).collect();
        let _ = write!(md, "| method |");
        for t in &times {
            let _ = write!(md, " CRR {} s |", crate::num::seconds(*t));
        }
        let _ = writeln!(md, " path, end |");
        let _ = writeln!(md, "|---|{}---|", "---|".repeat(times.len()));
        let mut series = Vec::new();
        for (mi, method) in Method::ALL.iter().enumerate() {
            let _ = write!(md, "| {method} |");
            let mut pts = Vec::new();
            for (ti, t) in times.iter().enumerate() {
                let xs: Vec<f64> =
                    mine.iter().filter_map(|r| r.report.methods[mi].points.get(ti).map(|p| p.crr)).collect();
                let (m, s) = mean_std(&xs);
                pts.push((*t, m, s));
                let _ = write!(md, " {:.1} ± {:.1} |", 100.0 * m, 100.0 * s);
            }
            let paths: Vec<f64> =
                mine.iter().filter_map(|r| r.report.methods[mi].points.last().map(|p| p.path_recognition)).collect();
            let (pm, ps) = mean_std(&paths);
            let _ = writeln!(md, " {:.1} ± {:.1} |", 100.0 * pm, 100.0 * ps);
            series.push(Series { label: method.name().to_string(), colour: COLOURS[mi], points: pts });
        }
        // The paper's claim, checked seed by seed: adaptive minus empirical at each step.
        let _ = write!(md, "| adaptive − empirical |");
        for ti in 0..times.len() {
            let d: Vec<f64> = mine
                .iter()
                .filter_map(|r| {
                    let a = r.report.methods[0].points.get(ti)?.crr;
                    let e = r.report.methods[1].points.get(ti)?.crr;
                    Some(a - e)
                })
                .collect();
            let (m, s) = mean_std(&d);
            let _ = write!(md, " {:+.1} ± {:.1} |", 100.0 * m, 100.0 * s);
        }
        let _ = writeln!(md, " |");
        // Scenarios from different folders may share a file name; each gets a chart of its own.
        let chart = (1..)
            .map(|k| if k == 1 { format!("{stem}-crr.svg") } else { format!("{stem}-{k}-crr.svg") })
            .find(|c| !charts_written.contains(c))
            .unwrap_or_default();
        charts_written.push(chart.clone());
        let chart_path = charts.join(&chart);
        std::fs::write(&chart_path, rate_chart(&format!("{stem}: CRR over time"), "time (s)", &series, 0.5))
            .with_context(|| format!("cannot write {}", chart_path.display()))?;
        let _ = writeln!(md, "\n![CRR over time, {stem}](results/{chart})\n");
        // Final adaptive weights (normalised, Σw = 4) and the raw ones the map used.
        let _ = writeln!(
            md,
            "Final adaptive weights per seed: the outdoor weights normalised (raw in brackets), α as estimated, the indoor weights normalised:\n"
        );
        let _ = writeln!(md, "| seed | w_p:o | w_p:m | w_c:o | w_c:m | α | indoor w̃_p:o | w̃_p:m | α̃ |");
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
        for r in &mine {
            let a = &r.report.methods[0];
            let (e, w, ei) = (a.final_outdoor.map, a.final_weights, a.final_indoor.map);
            let _ = writeln!(
                md,
                "| {} | {:.2} ({:.3}) | {:.2} ({:.3}) | {:.2} ({:.3}) | {:.2} ({:.3}) | {:.3} | {:.2} | {:.2} | {:.3} |",
                r.seed, e[0], w.w_po, e[1], w.w_pm, e[2], w.w_co, e[3], w.w_cm, w.alpha, ei[0], ei[1], ei[4]
            );
        }
        let _ = writeln!(md);
    }
    let path = spec.out_dir.join("results.md");
    std::fs::write(&path, md).with_context(|| format!("cannot write {}", path.display()))?;
    errln!("wrote {}", path.display());
    Ok(())
}
