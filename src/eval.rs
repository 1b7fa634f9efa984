//! Scoring maps against the ground truth (the paper's Section V-A metrics).
//!
//! - Cell recognition rate (CRR): the share of the cells of the grid covering the bounds whose
//!   class (obstacle or movable) matches the truth at the cell centre (docs/engine.md, "Scoring
//!   a map").
//! - Path recognition rate: the share of truth paths that the map does not obstruct. A path is
//!   obstructed when, walking along it, one meets a run of obstacle cells longer than
//!   `max_blocked_m` (2 m by default): shorter runs are the blur of a corner that a responder
//!   walks around, a longer one is a wall where the street should be.
//! - The trivial map that calls every cell an obstacle, whose CRR is the obstacle share of the
//!   site, so that no figure hides behind a site that is mostly buildings.

use crate::drill::{Drill, Truth, edge_crossing};
use crate::engine::raster::clip_to_box;
use crate::engine::{
    CellClass, Engine, EngineConfig, EngineError, Estimate, GridSpec, IndoorWeightSet, Method, WeightSet,
};
use crate::num::Num;
use serde::Serialize;

/// The true class of every cell (at its centre): [`Truth::is_obstacle`] of the centre.
///
/// Each obstacle is filled a row of cell centres at a time, with the even-odd rule of
/// [`crate::drill::Polygon::contains`]: the edges that straddle the row's y cross it at the x that
/// test computes, and a centre is inside when an odd number of those crossings lie to its right.
/// Only the rows and columns around the outline are looked at. A row costs its obstacle's edges
/// plus its cells, so an outline of thousands of vertices costs about what it has, not vertices
/// × cells (800 million edge tests for a 5 000-vertex outline on 400 × 400 cells).
pub fn truth_classes(grid: &GridSpec, truth: &Truth) -> Vec<CellClass> {
    let mut classes = vec![CellClass::Movable; grid.len()];
    let (mut crossings, mut inside, mut in_hole) = (Vec::new(), Vec::new(), Vec::new());
    for obstacle in &truth.obstacles {
        let (columns, rows) = cells_around(grid, &obstacle.exterior);
        // Cell centres are computed as `GridSpec::world_from_cell` does, so that they are the
        // points the even-odd test would be asked about, bit for bit.
        let xs: Vec<f64> = columns.clone().map(|cx| grid.world_from_cell(cx, 0)[0]).collect();
        if xs.is_empty() {
            continue;
        }
        for cy in rows {
            let y = grid.world_from_cell(0, cy)[1];
            ring_row(&obstacle.exterior, y, &xs, &mut crossings, &mut inside);
            for hole in &obstacle.holes {
                ring_row(hole, y, &xs, &mut crossings, &mut in_hole);
                for (a, h) in inside.iter_mut().zip(&in_hole) {
                    *a &= !h;
                }
            }
            for (cx, _) in columns.clone().zip(&inside).filter(|(_, a)| **a) {
                classes[grid.index(cx, cy)] = CellClass::Obstacle;
            }
        }
    }
    classes
}

/// Whether each point (`xs`, ascending, at height `y`) is inside `ring` by the even-odd rule:
/// the same predicate as the point test, for a row of points at once.
fn ring_row(ring: &[[f64; 2]], y: f64, xs: &[f64], crossings: &mut Vec<f64>, inside: &mut Vec<bool>) {
    crossings.clear();
    inside.clear();
    let n = ring.len();
    if n < 3 {
        inside.resize(xs.len(), false);
        return;
    }
    let mut j = n - 1;
    for i in 0..n {
        // A crossing at NaN is to nobody's right.
        if let Some(c) = edge_crossing(ring[i], ring[j], y).filter(|c| !c.is_nan()) {
            crossings.push(c);
        }
        j = i;
    }
    crossings.sort_unstable_by(f64::total_cmp);
    // `passed`: the crossings at or left of x, which do not count for it.
    let mut passed = 0;
    for &x in xs {
        while passed < crossings.len() && crossings[passed] <= x {
            passed += 1;
        }
        inside.push((crossings.len() - passed) % 2 == 1);
    }
}

/// The columns and rows of the cells within a cell of a ring's extent (all of them when a
/// vertex is not finite).
fn cells_around(grid: &GridSpec, ring: &[[f64; 2]]) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
    let all = (0..grid.width, 0..grid.height);
    if ring.iter().flatten().any(|v| !v.is_finite()) {
        return all;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for v in ring {
        for k in 0..2 {
            (lo[k], hi[k]) = (lo[k].min(v[k]), hi[k].max(v[k]));
        }
    }
    if lo[0] > hi[0] {
        return (0..0, 0..0);
    }
    // Cells a whole cell beyond the extent each way are outside it, whatever the rounding.
    let span = |lo: f64, hi: f64, min: f64, n: usize| {
        let first = ((lo - min) / grid.cell_m).floor() - 1.0;
        let last = ((hi - min) / grid.cell_m).ceil() + 1.0;
        (first.clamp(0.0, n as f64) as usize)..(last.clamp(0.0, n as f64) as usize)
    };
    (span(lo[0], hi[0], grid.min_x, grid.width), span(lo[1], hi[1], grid.min_y, grid.height))
}

/// CRR of `map` against `truth` (same grid).
pub fn crr(map: &[CellClass], truth: &[CellClass]) -> f64 {
    let n = map.len().min(truth.len());
    if n == 0 {
        return 0.0;
    }
    map.iter().zip(truth).filter(|(a, b)| a == b).count() as f64 / n as f64
}

/// CRR of the map that calls every cell an obstacle.
pub fn all_obstacle_crr(truth: &[CellClass]) -> f64 {
    crr(&vec![CellClass::Obstacle; truth.len()], truth)
}

/// How a path counts as obstructed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathRule {
    pub max_blocked_m: f64,
    /// Sampling step along the path.
    pub step_m: f64,
}

impl Default for PathRule {
    fn default() -> Self {
        PathRule { max_blocked_m: 2.0, step_m: 0.25 }
    }
}

/// Whether the map obstructs one polyline path.
pub fn path_obstructed(grid: &GridSpec, map: &[CellClass], path: &[[f64; 2]], rule: &PathRule) -> bool {
    let mut run = 0.0;
    for seg in path.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        // Samples at most a quarter of a cell apart, and no closer than the rule's step: for cells
        // of 1 m or less the rule decides, and on a grid of larger cells a path still takes four
        // samples a cell, not billions (cells of 10⁹ m and a path of 10¹⁵ m would take 4·10⁹).
        let step = rule.step_m.max(grid.cell_m / 4.0);
        let steps = (len / step).ceil().max(1.0) as usize;
        // Samples off the grid are never blocked: they only end a run. Only the samples near the
        // grid are looked at, so a truth path that runs far beyond the site costs what its part
        // on the site does; the samples skipped lie more than a cell outside, and end any run.
        let near = samples_near_grid(grid, a, b, steps);
        if near.start > 0 {
            run = 0.0;
        }
        for s in near.clone() {
            let f = s as f64 / steps as f64;
            let p = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
            let blocked = grid.index_at(p).is_some_and(|i| map[i] == CellClass::Obstacle);
            if blocked {
                run += len / steps as f64;
                if run > rule.max_blocked_m {
                    return true;
                }
            } else {
                run = 0.0;
            }
        }
        if near.end < steps {
            run = 0.0;
        }
    }
    false
}

/// The samples `s` of `steps` along a→b (at a + (s / steps)·(b − a)) that may lie on the grid: all
/// those within a cell of it, and one more each side.
fn samples_near_grid(grid: &GridSpec, a: [f64; 2], b: [f64; 2], steps: usize) -> std::ops::Range<usize> {
    let (margin, extent) = (grid.cell_m, grid.bounds());
    let lo = [extent.min_x - margin, extent.min_y - margin];
    let hi = [extent.max_x + margin, extent.max_y + margin];
    // (A NaN coordinate bounds nothing: then the whole segment is sampled.)
    let Some((t0, t1)) = clip_to_box(a, b, lo, hi) else { return 0..0 };
    let first = ((t0 * steps as f64).floor() as usize).saturating_sub(1);
    let last = ((t1 * steps as f64).floor() as usize).saturating_add(2).min(steps);
    first..last.max(first)
}

/// Path recognition rate: the share of truth paths not obstructed (1 when there are none).
pub fn path_recognition(grid: &GridSpec, map: &[CellClass], truth: &Truth, rule: &PathRule) -> f64 {
    if truth.paths.is_empty() {
        return 1.0;
    }
    let ok = truth.paths.iter().filter(|p| !path_obstructed(grid, map, p, rule)).count();
    ok as f64 / truth.paths.len() as f64
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EvalError {
    #[error("the drill has no ground truth (truth.geojson), so there is nothing to score against")]
    NoTruth,
    #[error("the evaluation step must be a positive number of seconds, got {}", Num(*.0))]
    BadStep(f64),
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error("{0}")]
    Param(String),
}

/// The scores of one map at one moment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EvalPoint {
    pub t_s: f64,
    pub window: usize,
    /// CRR after surface anti-aliasing (the map shown).
    pub crr: f64,
    /// CRR before anti-aliasing.
    pub crr_before: f64,
    pub path_recognition: f64,
    /// Cells anti-aliasing turned from wrong to right, and from right to wrong.
    pub surface_fixed: usize,
    pub surface_broke: usize,
}

/// One method's scores over time and its final weights.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodCurve {
    pub method: Method,
    pub points: Vec<EvalPoint>,
    pub final_weights: WeightSet,
    pub final_indoor_weights: IndoorWeightSet,
    /// The filter's last estimates (normalised weights; meaningful for `adaptive`).
    pub final_outdoor: Estimate,
    pub final_indoor: Estimate,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalReport {
    pub drill: String,
    pub seed: u64,
    pub cells: usize,
    pub paths: usize,
    /// CRR of the map that calls every cell an obstacle.
    pub all_obstacle_crr: f64,
    pub methods: Vec<MethodCurve>,
}

/// Cells that went from wrong to right (`fixed`) or right to wrong between two maps.
fn changed(before: &[CellClass], after: &[CellClass], truth: &[CellClass], fixed: bool) -> usize {
    before.iter().zip(after).zip(truth).filter(|((b, a), t)| b != a && if fixed { a == t } else { b == t }).count()
}

/// The windows after which to score: every `every_s` seconds and the last window.
pub fn eval_windows(n_windows: usize, window_s: f64, every_s: f64) -> Vec<usize> {
    let mut out = Vec::new();
    if n_windows == 0 {
        return out;
    }
    if !(every_s.is_finite() && every_s > 0.0 && window_s.is_finite() && window_s > 0.0) {
        return vec![n_windows - 1];
    }
    // The map changes once a window: a step shorter than a window marks every window, as a
    // step of one window does (the marks below, deduplicated), in as many turns as windows.
    let every_s = every_s.max(window_s);
    let mut t = every_s;
    loop {
        let k = ((t / window_s).round() as usize).saturating_sub(1);
        if k.saturating_add(1) >= n_windows {
            break;
        }
        if out.last() != Some(&k) {
            out.push(k);
        }
        t += every_s;
    }
    {
        // A mark one window before the end is the end (the last window holds only the
        // measurements stamped exactly at the drill's final second).
        if out.last().is_some_and(|&k| Some(k) == n_windows.checked_sub(2)) {
            out.pop();
        }
        out.push(n_windows - 1);
    }
    out
}

/// Runs each method over the drill and scores its map every `every_s` seconds.
pub fn evaluate(
    drill: &Drill,
    methods: &[Method],
    every_s: f64,
    seed: u64,
    params: &[(String, String)],
) -> Result<EvalReport, EvalError> {
    let truth = drill.truth.as_ref().ok_or(EvalError::NoTruth)?;
    if !(every_s.is_finite() && every_s > 0.0) {
        return Err(EvalError::BadStep(every_s));
    }
    let rule = PathRule::default();
    let mut curves = Vec::new();
    let mut cells = 0;
    let mut trivial = 0.0;
    for &method in methods {
        let mut config = EngineConfig::for_drill(drill, method)?;
        config.seed = seed;
        for (k, v) in params {
            config.set(k, v).map_err(EvalError::Param)?;
        }
        let windows = crate::engine::build_windows(drill, &config.window).map_err(EngineError::from)?;
        let grid = config.grid;
        let t = truth_classes(&grid, truth);
        cells = grid.len();
        trivial = all_obstacle_crr(&t);
        let marks = eval_windows(windows.windows.len(), config.window.window_s, every_s);
        let mut engine = Engine::new(config);
        let mut points = Vec::new();
        let mut next = marks.iter().peekable();
        for w in &windows.windows {
            engine.ingest(drill, w);
            let k = engine.len() - 1;
            if next.peek() == Some(&&k) {
                next.next();
                if let Some(s) = engine.snapshot(k) {
                    points.push(EvalPoint {
                        t_s: w.t1_s,
                        window: k,
                        crr: crr(&s.map.after, &t),
                        crr_before: crr(&s.map.before, &t),
                        path_recognition: path_recognition(&grid, &s.map.after, truth, &rule),
                        surface_fixed: changed(&s.map.before, &s.map.after, &t, true),
                        surface_broke: changed(&s.map.before, &s.map.after, &t, false),
                    });
                }
            }
        }
        let last = engine.records().last().cloned().unwrap_or_default();
        curves.push(MethodCurve {
            method,
            points,
            final_weights: last.weights,
            final_indoor_weights: last.indoor_weights,
            final_outdoor: last.outdoor,
            final_indoor: last.indoor,
        });
    }
    Ok(EvalReport {
        drill: drill.config.name.clone(),
        seed,
        cells,
        paths: truth.paths.len(),
        all_obstacle_crr: trivial,
        methods: curves,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drill::{Bounds, Polygon};

    #[test]
    fn crr_and_paths_on_a_block_across_a_street() {
        let grid = GridSpec::covering(Bounds { min_x: 0.0, min_y: 0.0, max_x: 10.0, max_y: 10.0 }, 1.0).unwrap();
        let block = Polygon { exterior: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 4.0], [0.0, 4.0]], holes: vec![] };
        let truth = Truth { obstacles: vec![block], paths: vec![vec![[0.5, 7.0], [9.5, 7.0]]] };
        let t = truth_classes(&grid, &truth);
        // Rows 0..4 are obstacle: 40 of 100 cells.
        assert_eq!(all_obstacle_crr(&t), 0.4);
        assert_eq!(crr(&t, &t), 1.0);
        let rule = PathRule::default();
        assert_eq!(path_recognition(&grid, &t, &truth, &rule), 1.0);
        // Two obstacle cells across the street (2 m) still let it through; three do not.
        let mut m = t.clone();
        m[grid.index(4, 7)] = CellClass::Obstacle;
        m[grid.index(5, 7)] = CellClass::Obstacle;
        assert_eq!(path_recognition(&grid, &m, &truth, &rule), 1.0);
        m[grid.index(6, 7)] = CellClass::Obstacle;
        assert_eq!(path_recognition(&grid, &m, &truth, &rule), 0.0);
        assert_eq!(crr(&m, &t), 0.97);
    }

    #[test]
    fn the_true_classes_are_the_truth_at_every_cell_centre() {
        // Random concave rings with holes, on and off a 30 × 20 grid of 0.7 m cells: the cells
        // around each outline give the classes that asking every centre gives.
        let grid = GridSpec::covering(Bounds { min_x: -3.0, min_y: 2.0, max_x: 18.0, max_y: 16.0 }, 0.7).unwrap();
        let mut rng = crate::rng::Rng::new(9);
        // Some rings have hundreds of vertices, some cross themselves, and some put vertices
        // on the very rows and columns of cell centres, where a crossing ties with a centre.
        let ring = |rng: &mut crate::rng::Rng, centre: [f64; 2], r: f64| -> Vec<[f64; 2]> {
            let n = if rng.below(4) == 0 { 3 + rng.below(400) } else { 3 + rng.below(9) };
            let (tangled, on_centres) = (rng.below(5) == 0, rng.below(3) == 0);
            (0..n)
                .map(|k| {
                    let a = if tangled { rng.range(0.0, 1.0) } else { k as f64 / n as f64 } * std::f64::consts::TAU;
                    let d = r * rng.range(0.2, 1.0);
                    let v = [centre[0] + d * a.cos(), centre[1] + d * a.sin()];
                    if on_centres {
                        let cell = |v: f64, min: f64| ((v - min) / grid.cell_m).floor().clamp(0.0, 40.0) as usize;
                        let c = grid.world_from_cell(cell(v[0], grid.min_x), cell(v[1], grid.min_y));
                        [if rng.below(2) == 0 { c[0] } else { v[0] }, c[1]]
                    } else if rng.below(300) == 0 {
                        // Not a truth a reader accepts, but the fill must still agree.
                        [[f64::NAN, f64::INFINITY, -f64::INFINITY][rng.below(3)], v[1]]
                    } else {
                        v
                    }
                })
                .collect()
        };
        let mut obstacles_seen = 0;
        for _ in 0..400 {
            let obstacles: Vec<Polygon> = (0..1 + rng.below(4))
                .map(|_| {
                    let centre = [rng.range(-8.0, 24.0), rng.range(-3.0, 21.0)];
                    let r = rng.range(0.3, 9.0);
                    let holes = if rng.below(2) == 0 { vec![ring(&mut rng, centre, r * 0.4)] } else { vec![] };
                    Polygon { exterior: ring(&mut rng, centre, r), holes }
                })
                .collect();
            let truth = Truth { obstacles, paths: vec![] };
            let every: Vec<CellClass> = (0..grid.len())
                .map(|i| {
                    let (cx, cy) = grid.coords(i);
                    let c = grid.world_from_cell(cx, cy);
                    if truth.is_obstacle(c[0], c[1]) { CellClass::Obstacle } else { CellClass::Movable }
                })
                .collect();
            assert_eq!(truth_classes(&grid, &truth), every);
            obstacles_seen += every.iter().filter(|c| **c == CellClass::Obstacle).count();
        }
        assert!(obstacles_seen > 1000, "{obstacles_seen} obstacle cells in all");
    }

    #[test]
    fn only_samples_off_the_grid_are_skipped() {
        // Segments inside, across, beside and far beyond a 10 m × 6 m grid: every sample outside
        // the range looked at lies off the grid, so it could only have ended a run.
        let grid = GridSpec::covering(Bounds { min_x: 2.0, min_y: -3.0, max_x: 12.0, max_y: 3.0 }, 0.5).unwrap();
        let mut rng = crate::rng::Rng::new(5);
        for case in 0..2000 {
            let reach = [20.0, 1e3, 1e9][case % 3];
            let a = if case % 5 == 0 {
                [rng.range(2.0, 12.0), 0.0]
            } else {
                [rng.range(-reach, reach), rng.range(-reach, reach)]
            };
            let b = [rng.range(-reach, reach), rng.range(-reach, reach)];
            let len = libm::hypot(b[0] - a[0], b[1] - a[1]);
            let steps = ((len / 0.25).ceil().max(1.0) as usize).min(1 << 40);
            let near = samples_near_grid(&grid, a, b, steps);
            assert!(near.start <= near.end && near.end <= steps, "{a:?} {b:?}: {near:?} of {steps}");
            // The samples just outside the range, and a spread of the others.
            let outside = [near.start.checked_sub(1), Some(near.end), Some(0), Some(steps - 1), Some(steps / 2)];
            for s in outside.into_iter().flatten().filter(|s| *s < steps && !near.contains(s)) {
                let f = s as f64 / steps as f64;
                let p = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
                assert_eq!(grid.index_at(p), None, "{a:?} {b:?}: sample {s} of {steps} at {p:?} is on the grid");
            }
            if reach > 100.0 {
                // Far segments look at the part near the grid only.
                assert!(near.len() < 100, "{a:?} {b:?}: {} samples looked at", near.len());
            }
        }
    }

    #[test]
    fn a_path_far_beyond_the_site_is_judged_by_its_part_on_it() {
        // The street of the block test, walked from a billion metres west to a billion metres
        // east: the same verdicts as the street itself, found from the samples on the site.
        let grid = GridSpec::covering(Bounds { min_x: 0.0, min_y: 0.0, max_x: 10.0, max_y: 10.0 }, 1.0).unwrap();
        let street = |path: Vec<[f64; 2]>| Truth { obstacles: vec![], paths: vec![path] };
        let (short, long) = (street(vec![[0.5, 7.0], [9.5, 7.0]]), street(vec![[-1e9, 7.0], [1e9, 7.0]]));
        let mut m = vec![CellClass::Movable; grid.len()];
        let rule = PathRule::default();
        assert_eq!(path_recognition(&grid, &m, &long, &rule), 1.0);
        for x in 4..7 {
            m[grid.index(x, 7)] = CellClass::Obstacle;
        }
        assert_eq!(path_recognition(&grid, &m, &short, &rule), 0.0);
        assert_eq!(path_recognition(&grid, &m, &long, &rule), 0.0);
        // A wall at the site's edge does not join a run with the (unblocked) ground beyond it.
        let mut edge = vec![CellClass::Movable; grid.len()];
        edge[grid.index(9, 7)] = CellClass::Obstacle;
        edge[grid.index(0, 7)] = CellClass::Obstacle;
        let back = street(vec![[1e9, 7.0], [9.5, 7.0], [1e9, 7.0], [-1e9, 7.0]]);
        assert_eq!(path_recognition(&grid, &edge, &back, &rule), 1.0);
    }

    #[test]
    fn a_path_through_huge_cells_takes_a_few_samples_a_cell() {
        // The street again on cells of 10⁹ m, walked from 10¹⁵ m west to 10¹⁵ m east: the same
        // verdicts, from four samples a cell (at the rule's 0.25 m it would take 8·10¹⁵).
        let c = 1e9;
        let grid = GridSpec::covering(Bounds { min_x: 0.0, min_y: 0.0, max_x: 10.0 * c, max_y: 10.0 * c }, c).unwrap();
        let long = Truth { obstacles: vec![], paths: vec![vec![[-1e15, 7.5 * c], [1e15, 7.5 * c]]] };
        let mut m = vec![CellClass::Movable; grid.len()];
        let rule = PathRule::default();
        assert_eq!(path_recognition(&grid, &m, &long, &rule), 1.0);
        m[grid.index(4, 7)] = CellClass::Obstacle;
        assert_eq!(path_recognition(&grid, &m, &long, &rule), 0.0);
    }

    #[test]
    fn evaluation_marks_every_step_and_the_end() {
        // 600 windows of 1 s scored every 100 s: after windows 99, 199, ..., 499 and the last.
        assert_eq!(eval_windows(600, 1.0, 100.0), vec![99, 199, 299, 399, 499, 599]);
        assert_eq!(eval_windows(5, 1.0, 100.0), vec![4]);
        // One window, whatever the step (a drill shorter than a window).
        assert_eq!(eval_windows(1, 1e15, 100.0), vec![0]);
        assert_eq!(eval_windows(1, 1.0, f64::MAX), vec![0]);
        assert!(eval_windows(0, 1.0, 10.0).is_empty());
        // Steps shorter than a window mark every window, once, at once.
        assert_eq!(eval_windows(5, 0.3, 1e-20), vec![0, 1, 2, 4]);
        for every in [0.3, 0.2, 0.11, 1e-9] {
            assert_eq!(eval_windows(50, 0.3, every), eval_windows(50, 0.3, 0.3), "{every}");
        }
    }
}
