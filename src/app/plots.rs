//! The weights panel: W^k and W̃^k of Eq. 5 and 6 over time (the posterior mean of every
//! weight and α, with ± one posterior standard deviation as a band), a cursor at the shown
//! window, and, when the drill has a truth, the cell and path recognition rates of every
//! method computed so far (Section V-A). A tap on a plot moves the time there.

use super::command::Command;
use super::session::Session;
use super::time_control::TimeCommand;
use crate::engine::{Method, WindowRecord};
use egui::Color32;
use egui_plot::{FilledArea, GridInput, GridMark, HLine, Line, LineStyle, Plot, PlotPoints, VLine};

const OUTDOOR: [(&str, usize); 5] = [("w_p:o", 0), ("w_p:m", 1), ("w_c:o", 2), ("w_c:m", 3), ("α", 4)];
const INDOOR: [(&str, usize); 3] = [("w~_p:o", 0), ("w~_p:m", 1), ("α~", 4)];
const COLOURS: [Color32; 5] = [
    Color32::from_rgb(214, 39, 40),
    Color32::from_rgb(31, 119, 180),
    Color32::from_rgb(255, 127, 14),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(110, 110, 110),
];

/// Steps of a time axis that read well as mm:ss.
const TIME_STEPS_S: [f64; 14] =
    [1.0, 2.0, 5.0, 10.0, 15.0, 30.0, 60.0, 120.0, 300.0, 600.0, 900.0, 1800.0, 3600.0, 7200.0];

/// The smallest time step not below `min_s`.
pub fn time_step(min_s: f64) -> f64 {
    TIME_STEPS_S.into_iter().find(|&s| s >= min_s).unwrap_or_else(|| (min_s / 3600.0).ceil() * 3600.0)
}

/// Grid lines of a time axis: labelled ones at least ~70 px apart (egui_plot labels x marks
/// 60 px or more apart), thin ones between.
fn time_grid(input: GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    let base = input.base_step_size.max(1e-6);
    // base_step_size is the plot-units length of egui_plot's smallest grid spacing (8 px).
    let major = time_step(base * 70.0 / 8.0);
    let minor = time_step(base * 2.0).min(major);
    let mut marks = Vec::new();
    if !(lo.is_finite() && hi.is_finite()) || (hi - lo) / minor > 2000.0 {
        return marks;
    }
    let mut v = (lo / minor).floor() * minor;
    while v <= hi {
        let on_major = ((v / major).round() * major - v).abs() < minor * 1e-6;
        marks.push(GridMark { value: v, step_size: if on_major { major } else { minor } });
        v += minor;
    }
    marks
}

pub fn method_colour(m: Method) -> Color32 {
    match m {
        Method::Adaptive => Color32::from_rgb(214, 39, 40),
        Method::Empirical => Color32::from_rgb(31, 119, 180),
        Method::Previous => Color32::from_rgb(44, 160, 44),
        Method::LogOdds => Color32::from_rgb(148, 103, 189),
    }
}

/// The weights a record shows: (mean, spread) of each of the five entries of the estimate,
/// outdoor or indoor; raw fixed weights (no spread) for the methods that do not estimate.
pub fn shown_weights(method: Method, r: &WindowRecord, indoor: bool) -> [(f64, f64); 5] {
    if method.adaptive() {
        let e = if indoor { &r.indoor } else { &r.outdoor };
        std::array::from_fn(|i| (e.mean[i], e.std[i]))
    } else if indoor {
        let w = &r.indoor_weights;
        [(w.w_po, 0.0), (w.w_pm, 0.0), (0.0, 0.0), (0.0, 0.0), (w.alpha, 0.0)]
    } else {
        let w = &r.weights;
        [(w.w_po, 0.0), (w.w_pm, 0.0), (w.w_co, 0.0), (w.w_cm, 0.0), (w.alpha, 0.0)]
    }
}

/// At most this many points of a curve are drawn in a plot `width_px` wide: one every three
/// pixels, as each six-pixel column's lowest and highest point. A line 1.5 px wide shows
/// little more, and every point is six triangles, which a software renderer pays for: the
/// heavy drill's outdoor weights, 600 windows in a plot 348 px wide, were 11 500 triangles a
/// frame with every point (docs/performance.md).
fn drawn_limit(width_px: f32) -> usize {
    const FEWEST: usize = 64;
    if width_px.is_finite() { ((width_px / 3.0).round() as usize).max(FEWEST) } else { FEWEST }
}

/// The runs of consecutive points that are drawn as one column when there are more than
/// `limit`: `(start, end)` index ranges, in order, covering every point.
fn columns(n: usize, limit: usize) -> impl Iterator<Item = (usize, usize)> {
    let runs = if n > limit { (limit / 2).max(1) } else { n };
    // In u64: c · n passes 2³² on wasm32 beyond 7 million points (the engine holds at most
    // 2 million windows today).
    let at = move |c: usize| (c as u64 * n as u64 / runs as u64) as usize;
    (0..runs).map(move |c| (at(c), at(c + 1))).filter(|(a, b)| a < b)
}

/// The lowest of `low` and the highest of `high`, NaN left out; None when either holds nothing
/// else (a column with nothing to draw).
fn extremes(low: impl Iterator<Item = f64>, high: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let lowest = low.fold(f64::INFINITY, f64::min);
    let highest = high.fold(f64::NEG_INFINITY, f64::max);
    (lowest <= highest).then_some((lowest, highest))
}

/// A curve as drawn: every point, or, when there are more than `limit`, its first point and
/// then each column's lowest and highest point, both at the column's last time. The envelope
/// the eye sees is the same, and a frame's cost stops growing with the drill's length (30 000
/// windows took 20 ms a frame natively with every point drawn). egui_plot draws a solid line's
/// points less than a pixel apart as one point of a band from the lowest to the highest, so a
/// column is one point of the line (six triangles, feathered), where its lowest and highest at
/// their own times were two.
fn drawn_curve(points: &[[f64; 2]], limit: usize) -> Vec<[f64; 2]> {
    if points.len() <= limit {
        return points.to_vec();
    }
    let mut out = Vec::with_capacity(limit + 1);
    out.extend(points.first().copied());
    for (a, b) in columns(points.len(), limit) {
        let run = &points[a..b];
        let t = run[run.len() - 1][0];
        let ys = || run.iter().map(|p| p[1]);
        let Some((lowest, highest)) = extremes(ys(), ys()) else { continue };
        out.push([t, lowest]);
        if highest != lowest {
            out.push([t, highest]);
        }
    }
    out
}

/// A band as drawn: every point, or, when there are more than `limit`, its first point and
/// then each column's lowest `lo` and highest `hi` at the column's last time, as the curves
/// ([`drawn_curve`]): two triangles a column. A column whose `lo` or `hi` are all NaN is left
/// out, as a curve's is.
fn drawn_band(times: &[f64], lo: &[f64], hi: &[f64], limit: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = times.len().min(lo.len()).min(hi.len());
    if n <= limit {
        return (times[..n].to_vec(), lo[..n].to_vec(), hi[..n].to_vec());
    }
    let (mut t, mut l, mut h) = (vec![times[0]], vec![lo[0]], vec![hi[0]]);
    for (a, b) in columns(n, limit) {
        // (A band's lo is at most its hi where both are numbers.)
        let Some((lowest, highest)) = extremes(lo[a..b].iter().copied(), hi[a..b].iter().copied()) else {
            continue;
        };
        t.push(times[b - 1]);
        l.push(lowest);
        h.push(highest);
    }
    (t, l, h)
}

/// The drill's time from the start of its first window to the end of its last. The time plots
/// span all of it, so that their axis stays put while windows are ingested, and so that a drill
/// of one window still has a time axis: the auto bounds around a single point at 10²⁰ s have
/// no width.
fn drill_span(session: &Session) -> (f64, f64) {
    let w = &session.windows.windows;
    (w.first().map_or(0.0, |w| w.t0_s), w.last().map_or(1.0, |w| w.t1_s))
}

/// The window whose end time is at or after `t_s`.
fn window_at(session: &Session, t_s: f64) -> usize {
    let w = &session.windows.windows;
    w.partition_point(|w| w.t1_s < t_s).min(w.len().saturating_sub(1))
}

fn seek_on_tap(
    session: &Session,
    response: &egui_plot::PlotResponse<Option<egui_plot::PlotPoint>>,
    commands: &mut Vec<Command>,
) {
    if response.response.clicked()
        && let Some(p) = response.inner
    {
        commands.push(Command::Time(TimeCommand::Seek(window_at(session, p.x))));
    }
}

/// One weight's curve and band as drawn (band empty for methods without a spread).
#[derive(Clone, Debug, Default)]
struct DrawnWeight {
    band: (Vec<f64>, Vec<f64>, Vec<f64>),
    curve: Vec<[f64; 2]>,
}

/// What the weight plot drew last, and from what: (drill generation, method, indoor,
/// windows, points a curve at most). A frame while nothing is ingested draws the same again
/// instead of rebuilding the series of every window, so scrubbing a long drill costs what a
/// short one does.
type DrawnWeights = ((u64, Method, bool, usize, usize), std::sync::Arc<Vec<DrawnWeight>>);

/// The curves and bands of one weight plot, from every window's record.
fn drawn_weights(
    session: &Session,
    method: Method,
    records: &[WindowRecord],
    indoor: bool,
    limit: usize,
) -> Vec<DrawnWeight> {
    let times: Vec<f64> = session.windows.windows.iter().take(records.len()).map(|w| w.t1_s).collect();
    let entries: &[(&str, usize)] = if indoor { &INDOOR } else { &OUTDOOR };
    let series: Vec<[(f64, f64); 5]> = records.iter().map(|r| shown_weights(method, r, indoor)).collect();
    entries
        .iter()
        .map(|&(_, i)| {
            let band = if method.adaptive() && times.len() > 1 {
                let lo: Vec<f64> = series.iter().map(|s| s[i].0 - s[i].1).collect();
                let hi: Vec<f64> = series.iter().map(|s| s[i].0 + s[i].1).collect();
                drawn_band(&times, &lo, &hi, limit)
            } else {
                Default::default()
            };
            let points: Vec<[f64; 2]> = times.iter().zip(&series).map(|(&t, s)| [t, s[i].0]).collect();
            DrawnWeight { band, curve: drawn_curve(&points, limit) }
        })
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn weight_plot(
    ui: &mut egui::Ui,
    id: &str,
    session: &Session,
    generation: u64,
    method: Method,
    k: usize,
    indoor: bool,
    commands: &mut Vec<Command>,
) {
    let Some(run) = session.run(method) else { return };
    let records = run.engine.records();
    let entries: &[(&str, usize)] = if indoor { &INDOOR } else { &OUTDOOR };
    let limit = drawn_limit(ui.available_width());
    let key = (generation, method, indoor, records.len(), limit);
    let cache_id = egui::Id::unique(("drawn weights", id));
    let cached = ui.ctx().data(|d| d.get_temp::<DrawnWeights>(cache_id)).filter(|(k, _)| *k == key).map(|(_, d)| d);
    let drawn = match cached {
        Some(d) => d,
        None => {
            let d = std::sync::Arc::new(drawn_weights(session, method, records, indoor, limit));
            ui.ctx().data_mut(|m| m.insert_temp::<DrawnWeights>(cache_id, (key, d.clone())));
            d
        }
    };
    let now = session.window(k).map_or(0.0, |w| w.t1_s);
    let (t0, t1) = drill_span(session);
    // No background of its own: the plot is drawn on the panel's colour, whose pixels cost
    // nothing (the clear's), where a filled background is 5 % of a screen more a frame for a
    // software renderer (docs/performance.md).
    let response = Plot::new(id)
        .show_background(false)
        .height(150.0)
        .include_x(t0)
        .include_x(t1)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        // Taps only: a finger's swipe across the plot scrolls the panel it is in.
        .sense(egui::Sense::click())
        .x_axis_formatter(|m, _| super::timeline::format_mmss(m.value))
        .x_grid_spacer(time_grid)
        .show(ui, |pui| {
            for (n, (&(name, _), w)) in entries.iter().zip(drawn.iter()).enumerate() {
                let colour = COLOURS[n.min(COLOURS.len() - 1)];
                let (t, lo, hi) = &w.band;
                if !t.is_empty() {
                    pui.add(FilledArea::new(name, t, lo, hi).fill_color(colour.gamma_multiply(0.25)));
                }
                pui.line(Line::new(name, PlotPoints::from(w.curve.clone())).color(colour).width(1.5));
            }
            pui.add(VLine::new("shown window", now).color(Color32::from_gray(60)).width(1.0));
            pui.response().clicked().then(|| pui.pointer_coordinate()).flatten()
        });
    seek_on_tap(session, &response, commands);
    let keys: Vec<(String, Color32, bool)> = entries
        .iter()
        .enumerate()
        .map(|(n, &(name, _))| (name.to_string(), COLOURS[n.min(COLOURS.len() - 1)], false))
        .collect();
    key_ui(ui, &keys);
}

/// The plot's key as plain labels (the plot's own legend has toggles too small for a finger).
fn key_ui(ui: &mut egui::Ui, keys: &[(String, Color32, bool)]) {
    ui.horizontal_wrapped(|ui| {
        for (name, colour, dashed) in keys {
            let (r, _) = ui.allocate_exact_size(egui::vec2(22.0, 12.0), egui::Sense::hover());
            let y = r.center().y;
            let stroke = egui::Stroke::new(2.5, *colour);
            let ends = [egui::pos2(r.left(), y), egui::pos2(r.right(), y)];
            if *dashed {
                ui.painter().extend(egui::Shape::dashed_line(&ends, stroke, 4.0, 3.0));
            } else {
                ui.painter().line_segment(ends, stroke);
            }
            ui.label(name);
        }
    });
}

/// The weights of `method` at window `k` as numbers, then their plots.
///
/// `generation` names the drill on screen (it changes whenever another is opened), so that
/// what was drawn for one drill is never shown for the next.
pub fn weights_ui(
    ui: &mut egui::Ui,
    session: &Session,
    generation: u64,
    method: Method,
    k: usize,
    commands: &mut Vec<Command>,
) {
    let Some(record) = session.run(method).and_then(|r| r.engine.records().get(k)) else {
        ui.label(format!("{method}: window {} not computed yet", k + 1));
        return;
    };
    let how = if method.adaptive() {
        "posterior mean ± spread, normalised (Σw = 4 outdoors, 2 indoors)"
    } else {
        "fixed weights on raw layers"
    };
    ui.label(format!("Weights of {method} at window {}: {how}", k + 1));
    for (indoor, entries) in [(false, &OUTDOOR[..]), (true, &INDOOR[..])] {
        let w = shown_weights(method, record, indoor);
        ui.horizontal_wrapped(|ui| {
            ui.label(if indoor { "indoor:" } else { "outdoor:" });
            for &(name, i) in entries {
                if w[i].1 > 0.0 {
                    ui.monospace(format!("{name} {:.3}±{:.3}", w[i].0, w[i].1));
                } else {
                    ui.monospace(format!("{name} {:.3}", w[i].0));
                }
            }
        });
    }
    ui.label("Outdoor W^k (Eq. 5)");
    weight_plot(ui, "weights_outdoor", session, generation, method, k, false, commands);
    ui.label("Indoor W~^k (Eq. 6)");
    weight_plot(ui, "weights_indoor", session, generation, method, k, true, commands);
}

/// CRR (solid) and path recognition (dashed) of every method scored so far.
pub fn scores_ui(ui: &mut egui::Ui, session: &Session, k: usize, commands: &mut Vec<Command>) {
    if session.truth().is_none() {
        return;
    }
    ui.label("Cell recognition (solid) and path recognition (dashed) against the truth");
    let now = session.window(k).map_or(0.0, |w| w.t1_s);
    let baseline = session.baseline_crr();
    let (t0, t1) = drill_span(session);
    let limit = drawn_limit(ui.available_width());
    // No background of its own, as the weight plots.
    let response = Plot::new("scores")
        .show_background(false)
        .height(170.0)
        .include_x(t0)
        .include_x(t1)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        // Taps only: a finger's swipe across the plot scrolls the panel it is in.
        .sense(egui::Sense::click())
        .include_y(0.0)
        .include_y(1.0)
        .x_axis_formatter(|m, _| super::timeline::format_mmss(m.value))
        .x_grid_spacer(time_grid)
        .show(ui, |pui| {
            for (m, run) in session.runs() {
                let colour = method_colour(m);
                let crr: Vec<[f64; 2]> = run.scores.iter().map(|s| [s.t_s, s.crr]).collect();
                let path: Vec<[f64; 2]> = run.scores.iter().map(|s| [s.t_s, s.path_rate]).collect();
                let (crr, path) =
                    (PlotPoints::from(drawn_curve(&crr, limit)), PlotPoints::from(drawn_curve(&path, limit)));
                pui.line(Line::new(format!("{m} CRR"), crr).color(colour).width(2.0));
                pui.line(
                    Line::new(format!("{m} paths"), path).color(colour).width(1.5).style(LineStyle::dashed_loose()),
                );
            }
            if let Some(b) = baseline {
                pui.add(
                    HLine::new("all-obstacle CRR", b).color(Color32::from_gray(140)).style(LineStyle::dotted_dense()),
                );
            }
            pui.add(VLine::new("shown window", now).color(Color32::from_gray(60)).width(1.0));
            pui.response().clicked().then(|| pui.pointer_coordinate()).flatten()
        });
    seek_on_tap(session, &response, commands);
    let mut keys: Vec<(String, Color32, bool)> = Vec::new();
    for (m, _) in session.runs() {
        keys.push((format!("{m} CRR"), method_colour(m), false));
        keys.push((format!("{m} paths"), method_colour(m), true));
    }
    if baseline.is_some() {
        keys.push(("all-obstacle CRR".to_string(), Color32::from_gray(140), true));
    }
    key_ui(ui, &keys);
    for (m, run) in session.runs() {
        if let Some(s) = run.scores.iter().rev().find(|s| s.window <= k) {
            let at = super::timeline::format_mmss(s.t_s);
            ui.label(format!("{m}: CRR {:.1} %, paths {:.0} % at {at}", 100.0 * s.crr, 100.0 * s.path_rate));
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::drill::{Drill, NodeInfo, PositionFix};

    /// Draws the weights panel of `session` once, and returns what the outdoor plot keeps.
    fn draw(ctx: &egui::Context, session: &Session, generation: u64) -> DrawnWeights {
        let mut out = ctx.run_ui(egui::RawInput::default(), |ui| {
            weights_ui(ui, session, generation, Method::Adaptive, 0, &mut Vec::new());
        });
        // No renderer here to take the font atlas.
        out.textures_delta.clear();
        ctx.data(|d| d.get_temp::<DrawnWeights>(egui::Id::unique(("drawn weights", "weights_outdoor")))).unwrap()
    }

    #[test]
    fn what_a_weight_plot_keeps_follows_the_drill_and_its_windows() {
        // One node walking for 20 s. After 5 windows the plot keeps 5 points a curve; the same
        // frame again keeps the very same drawing (not rebuilt); 5 windows more, 10 points;
        // another drill (a new generation) with as many windows is drawn anew.
        let fixes = (0..20).map(|t| PositionFix { t_s: t as f64, node: 0, xy: Some([t as f64, 5.0]), indoor: false });
        let drill = Drill {
            nodes: vec![NodeInfo { name: "n01".into(), lrs: false }],
            fixes: fixes.collect(),
            ..Drill::default()
        };
        let mut s = Session::new("walk".into(), drill, vec![], Method::Adaptive).unwrap();
        let step = |s: &mut Session, n: usize| {
            for _ in 0..n {
                let _ = s.step(Method::Adaptive);
            }
        };
        let ctx = egui::Context::default();
        step(&mut s, 5);
        let first = draw(&ctx, &s, 1);
        let of = |key: (u64, Method, bool, usize, usize)| (key.0, key.1, key.2, key.3);
        assert_eq!(of(first.0), (1, Method::Adaptive, false, 5));
        assert_eq!(first.1[0].curve.len(), 5);
        assert!(std::sync::Arc::ptr_eq(&first.1, &draw(&ctx, &s, 1).1));
        step(&mut s, 5);
        assert_eq!(draw(&ctx, &s, 1).1[0].curve.len(), 10);
        let again = draw(&ctx, &s, 2);
        assert_eq!(of(again.0), (2, Method::Adaptive, false, 10));
        assert!(!std::sync::Arc::ptr_eq(&first.1, &again.1));
    }

    #[test]
    fn long_curves_are_drawn_by_their_envelope() {
        // A plot 3600 px wide draws 1200 points a curve; a narrow one or none still 64.
        const MAX_DRAWN: usize = 1200;
        assert_eq!(drawn_limit(3600.0), MAX_DRAWN);
        assert_eq!((drawn_limit(348.0), drawn_limit(12.0), drawn_limit(f32::NAN)), (116, 64, 64));
        let limit = MAX_DRAWN;
        // Short curves are drawn as they are.
        let short: Vec<[f64; 2]> = (0..MAX_DRAWN).map(|k| [k as f64, (k % 7) as f64]).collect();
        assert_eq!(drawn_curve(&short, limit), short);
        // 30 001 windows: at most MAX_DRAWN points and the first, in time order, every
        // column's lowest and highest kept at its last time, so the extremes of the whole
        // curve are there.
        let n = 30_001;
        let y = |k: usize| ((k * 7919) % 1000) as f64 / 1000.0 + if k == 12_345 { 5.0 } else { 0.0 };
        let long: Vec<[f64; 2]> = (0..n).map(|k| [k as f64 * 0.5, y(k)]).collect();
        let drawn = drawn_curve(&long, limit);
        assert!(drawn.len() <= MAX_DRAWN + 1 && drawn.len() > MAX_DRAWN / 2, "{}", drawn.len());
        assert_eq!(drawn[0], long[0]);
        assert!(drawn.windows(2).all(|w| w[0][0] <= w[1][0]));
        assert!(drawn.iter().all(|p| long.iter().any(|q| q[0] == p[0]) && long.iter().any(|q| q[1] == p[1])));
        assert!(drawn.iter().any(|p| p[1] == long[12_345][1]));
        let lowest = long.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        assert!(drawn.iter().any(|p| p[1] == lowest));
        let mut covered = 0;
        for (a, b) in columns(n, limit) {
            assert_eq!(a, covered);
            covered = b;
            let run = &long[a..b];
            let t = run[run.len() - 1][0];
            let max = run.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
            let min = run.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
            assert!(drawn.contains(&[t, max]) && drawn.contains(&[t, min]), "column {a}..{b}");
        }
        assert_eq!(covered, n);
        assert_eq!(drawn[drawn.len() - 1][0], long[n - 1][0]);
        // A column of NaN draws nothing; the others are drawn.
        let mut gap = long.clone();
        for p in &mut gap[..100] {
            p[1] = f64::NAN;
        }
        assert!(drawn_curve(&gap, limit).iter().skip(1).all(|p| p[1].is_finite()));
        // The band: each column's lowest lo and highest hi at its last time.
        let times: Vec<f64> = long.iter().map(|p| p[0]).collect();
        let lo: Vec<f64> = long.iter().map(|p| p[1] - 0.1).collect();
        let hi: Vec<f64> = long.iter().map(|p| p[1] + 0.1).collect();
        let (t, l, h) = drawn_band(&times, &lo, &hi, limit);
        let columns_drawn = MAX_DRAWN / 2 + 1;
        assert_eq!((t.len(), l.len(), h.len()), (columns_drawn, columns_drawn, columns_drawn));
        assert_eq!((t[0], t[columns_drawn - 1]), (times[0], times[n - 1]));
        assert!(t.windows(2).all(|w| w[0] < w[1]));
        assert!(h.contains(&hi[12_345]));
        assert!(l.contains(&lo.iter().copied().fold(f64::INFINITY, f64::min)));
        // A column all NaN is left out, and the columns around it are drawn.
        let (mut lo_gap, mut hi_gap) = (lo.clone(), hi.clone());
        for k in 100..200 {
            (lo_gap[k], hi_gap[k]) = (f64::NAN, f64::NAN);
        }
        let (t, l, h) = drawn_band(&times, &lo_gap, &hi_gap, limit);
        assert!(t.len() < columns_drawn && t.len() == l.len() && t.len() == h.len(), "{}", t.len());
        assert!(l.iter().chain(&h).all(|v| v.is_finite()));
        assert_eq!(t[t.len() - 1], times[n - 1]);
    }

    #[test]
    fn time_steps_are_round() {
        assert_eq!(time_step(0.5), 1.0);
        assert_eq!(time_step(70.0), 120.0);
        assert_eq!(time_step(5000.0), 7200.0);
        assert_eq!(time_step(9000.0), 10800.0);
    }
}
