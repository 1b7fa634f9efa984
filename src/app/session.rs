//! One open drill in the viewer: its measurements, its time windows, and one [`Engine`] per
//! mapping method that has been asked for, each ingested a window at a time so that the caller
//! decides how much work fits in a frame. When the drill has a ground truth, the cell
//! recognition and path recognition rates (Section V-A, [`crate::eval`]) are scored along the
//! way. No UI here: the viewer calls [`Session::step`] until its frame budget is spent.

use crate::drill::Drill;
use crate::engine::{CellClass, Engine, EngineConfig, Method, Snapshot, Window, Windows, build_windows};
use crate::eval::{PathRule, all_obstacle_crr, crr, path_recognition, truth_classes};
use std::collections::BTreeMap;

/// Curves of the rates get about this many points, whatever the drill's length.
const SCORE_POINTS: usize = 150;

/// The rates of one method after one window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Score {
    pub window: usize,
    pub t_s: f64,
    pub crr: f64,
    pub path_rate: f64,
}

/// The engine of one method and its scores so far.
#[derive(Debug)]
pub struct MethodRun {
    pub engine: Engine,
    pub scores: Vec<Score>,
}

/// Scans labelled in one step at most (whole nodes; at least one): a window of a 40 Hz drill
/// (five scanners, 200 scans, about 15 ms natively) then takes several steps of a few
/// milliseconds, so that one frame's slice of work stays within its budget.
pub const SCANS_PER_STEP: usize = 40;

/// What one call of [`Session::step`] did, for the progress bar.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Work {
    /// Ingested window `k` of the method.
    Ingested(Method, usize),
    /// Ingested part of window `k` of the method (a window of many scans takes several steps).
    Part(Method, usize),
    /// Nothing left to do.
    Idle,
}

#[derive(Debug)]
pub struct Session {
    pub name: String,
    pub drill: Drill,
    pub windows: Windows,
    pub warnings: Vec<String>,
    base: EngineConfig,
    truth: Option<Vec<CellClass>>,
    baseline_crr: Option<f64>,
    runs: BTreeMap<Method, MethodRun>,
    score_every: usize,
}

impl Session {
    /// Prepares a drill for the viewer: the engine configuration and the windows (cheap), and
    /// an empty engine for `method`.
    pub fn new(name: String, drill: Drill, warnings: Vec<String>, method: Method) -> Result<Session, String> {
        let base = EngineConfig::for_drill(&drill, method).map_err(|e| format!("{name}: {e}"))?;
        let windows = build_windows(&drill, &base.window).map_err(|e| format!("{name}: {e}"))?;
        let truth = drill.truth.as_ref().map(|t| truth_classes(&base.grid, t));
        let baseline_crr = truth.as_deref().map(all_obstacle_crr);
        let score_every = windows.windows.len().div_ceil(SCORE_POINTS).max(1);
        let mut s =
            Session { name, drill, windows, warnings, base, truth, baseline_crr, runs: BTreeMap::new(), score_every };
        s.request(method);
        Ok(s)
    }

    /// Windows in the drill.
    pub fn total(&self) -> usize {
        self.windows.windows.len()
    }

    pub fn window(&self, k: usize) -> Option<&Window> {
        self.windows.windows.get(k)
    }

    pub fn config(&self) -> &EngineConfig {
        &self.base
    }

    /// Starts an engine for `method` if there is none yet.
    pub fn request(&mut self, method: Method) {
        let base = &self.base;
        self.runs.entry(method).or_insert_with(|| MethodRun {
            engine: Engine::new(EngineConfig { method, ..base.clone() }),
            scores: Vec::new(),
        });
    }

    pub fn run(&self, method: Method) -> Option<&MethodRun> {
        self.runs.get(&method)
    }

    pub fn runs(&self) -> impl Iterator<Item = (Method, &MethodRun)> {
        self.runs.iter().map(|(m, r)| (*m, r))
    }

    /// Windows ingested by `method` (0 when it was never asked for).
    pub fn done(&self, method: Method) -> usize {
        self.runs.get(&method).map_or(0, |r| r.engine.len())
    }

    pub fn complete(&self, method: Method) -> bool {
        self.runs.get(&method).is_some_and(|r| r.engine.len() >= self.total())
    }

    /// Whether any requested engine still has windows to ingest.
    pub fn busy(&self) -> bool {
        self.runs.values().any(|r| r.engine.len() < self.total())
    }

    /// The most windows any engine has ingested.
    pub fn available(&self) -> usize {
        self.runs.values().map(|r| r.engine.len()).max().unwrap_or(0)
    }

    pub fn truth(&self) -> Option<&[CellClass]> {
        self.truth.as_deref()
    }

    /// CRR of the map that calls every cell an obstacle (the floor a method must beat).
    pub fn baseline_crr(&self) -> Option<f64> {
        self.baseline_crr
    }

    /// Does one unit of work: the next window (or part of it) of `first`, else of another
    /// requested method.
    pub fn step(&mut self, first: Method) -> Work {
        let total = self.total();
        let method = if self.runs.get(&first).is_some_and(|r| r.engine.len() < total) {
            Some(first)
        } else {
            self.runs.iter().find(|(_, r)| r.engine.len() < total).map(|(m, _)| *m)
        };
        let Some(method) = method else { return Work::Idle };
        let Some(run) = self.runs.get_mut(&method) else { return Work::Idle };
        let k = run.engine.len();
        let Some(window) = self.windows.windows.get(k) else { return Work::Idle };
        if !run.engine.ingest_part(&self.drill, window, SCANS_PER_STEP) {
            return Work::Part(method, k);
        }
        if let Some(truth) = &self.truth
            && ((k + 1).is_multiple_of(self.score_every) || k + 1 == total)
            && let Some(snap) = run.engine.snapshot(k)
        {
            let classes = snap.map.classes();
            let path_rate = self
                .drill
                .truth
                .as_ref()
                .map_or(1.0, |t| path_recognition(&self.base.grid, classes, t, &PathRule::default()));
            run.scores.push(Score { window: k, t_s: window.t1_s, crr: crr(classes, truth), path_rate });
        }
        Work::Ingested(method, k)
    }

    /// The state of `method` after window `k`, if it has been ingested.
    pub fn snapshot(&self, method: Method, k: usize) -> Option<Snapshot> {
        self.runs.get(&method)?.engine.snapshot(k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drill::{DrillConfig, NodeInfo, PositionFix};

    /// One node walking east for 20 s, one fix a second, no truth.
    fn walk() -> Drill {
        let fixes =
            (0..20).map(|t| PositionFix { t_s: t as f64, node: 0, xy: Some([t as f64, 5.0]), indoor: false }).collect();
        Drill {
            config: DrillConfig::default(),
            nodes: vec![NodeInfo { name: "n01".into(), lrs: false }],
            fixes,
            ..Drill::default()
        }
    }

    #[test]
    fn steps_the_first_method_then_the_others() {
        let mut s = Session::new("walk".into(), walk(), vec![], Method::Adaptive).unwrap();
        let total = s.total();
        assert!(total >= 19, "{total} windows");
        assert_eq!(s.step(Method::Adaptive), Work::Ingested(Method::Adaptive, 0));
        s.request(Method::Empirical);
        // Asking for the empirical method first moves it ahead of the adaptive one.
        assert_eq!(s.step(Method::Empirical), Work::Ingested(Method::Empirical, 0));
        while s.step(Method::Adaptive) != Work::Idle {}
        assert!(s.complete(Method::Adaptive) && s.complete(Method::Empirical));
        assert!(!s.busy());
        assert_eq!(s.available(), total);
        let snap = s.snapshot(Method::Empirical, total - 1).unwrap();
        assert_eq!(snap.window, total - 1);
        assert!(s.snapshot(Method::LogOdds, 0).is_none());
        // No truth, no scores.
        assert!(s.run(Method::Adaptive).unwrap().scores.is_empty());
    }

    #[test]
    fn a_window_of_many_scans_takes_several_steps() {
        // Two scanning nodes walking east with 45 scans a second each: a window holds 90 scans,
        // more than one step's SCANS_PER_STEP, so its nodes are labelled in separate steps.
        let mut d = walk();
        d.nodes = vec![NodeInfo { name: "n01".into(), lrs: true }, NodeInfo { name: "n02".into(), lrs: true }];
        let second: Vec<PositionFix> = d.fixes.iter().map(|f| PositionFix { node: 1, ..*f }).collect();
        d.fixes.extend(second);
        d.fixes.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        for i in 0..20 * 45 {
            for node in 0..2 {
                d.scans.push(crate::drill::Scan {
                    t_s: i as f64 / 45.0,
                    node,
                    yaw_rad: 0.0,
                    pitch_rad: 0.0,
                    roll_rad: 0.0,
                    angle_min_rad: -1.0,
                    angle_step_rad: 0.1,
                    ranges_m: vec![3.0; 21].into(),
                    xy: None,
                });
            }
        }
        let mut s = Session::new("scans".into(), d, vec![], Method::Empirical).unwrap();
        assert_eq!(s.step(Method::Empirical), Work::Part(Method::Empirical, 0));
        assert_eq!(s.step(Method::Empirical), Work::Ingested(Method::Empirical, 0));
        while s.step(Method::Empirical) != Work::Idle {}
        assert!(s.complete(Method::Empirical));
    }

    #[test]
    fn a_drill_without_data_finishes_at_once() {
        let d = Drill { nodes: vec![NodeInfo { name: "n01".into(), lrs: true }], ..Drill::default() };
        // Without bounds or data the site is a square metre and its margin (Drill::bounds), so it
        // opens: the one window at t = 0.
        let mut s = Session::new("empty".into(), d, vec![], Method::Adaptive).unwrap();
        assert_eq!(s.total(), 1);
        let mut steps = 0;
        while s.step(Method::Adaptive) != Work::Idle {
            steps += 1;
        }
        assert_eq!(steps, s.total());
        assert!(!s.busy());
    }
}
