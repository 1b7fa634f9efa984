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

fn weight_plot(
    ui: &mut egui::Ui,
    id: &str,
    session: &Session,
    method: Method,
    k: usize,
    indoor: bool,
    commands: &mut Vec<Command>,
) {
    let Some(run) = session.run(method) else { return };
    let records = run.engine.records();
    let times: Vec<f64> = session.windows.windows.iter().take(records.len()).map(|w| w.t1_s).collect();
    let entries: &[(&str, usize)] = if indoor { &INDOOR } else { &OUTDOOR };
    let series: Vec<[(f64, f64); 5]> = records.iter().map(|r| shown_weights(method, r, indoor)).collect();
    let now = session.window(k).map_or(0.0, |w| w.t1_s);
    let (t0, t1) = drill_span(session);
    let response = Plot::new(id)
        .height(150.0)
        .include_x(t0)
        .include_x(t1)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .x_axis_formatter(|m, _| super::timeline::format_mmss(m.value))
        .x_grid_spacer(time_grid)
        .show(ui, |pui| {
            for (n, &(name, i)) in entries.iter().enumerate() {
                let colour = COLOURS[n.min(COLOURS.len() - 1)];
                if method.adaptive() && times.len() > 1 {
                    let lo: Vec<f64> = series.iter().map(|s| s[i].0 - s[i].1).collect();
                    let hi: Vec<f64> = series.iter().map(|s| s[i].0 + s[i].1).collect();
                    pui.add(FilledArea::new(name, &times, &lo, &hi).fill_color(colour.gamma_multiply(0.25)));
                }
                let points: PlotPoints<'_> = times.iter().zip(&series).map(|(&t, s)| [t, s[i].0]).collect();
                pui.line(Line::new(name, points).color(colour).width(1.5));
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
pub fn weights_ui(ui: &mut egui::Ui, session: &Session, method: Method, k: usize, commands: &mut Vec<Command>) {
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
    weight_plot(ui, "weights_outdoor", session, method, k, false, commands);
    ui.label("Indoor W~^k (Eq. 6)");
    weight_plot(ui, "weights_indoor", session, method, k, true, commands);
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
    let response = Plot::new("scores")
        .height(170.0)
        .include_x(t0)
        .include_x(t1)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .include_y(0.0)
        .include_y(1.0)
        .x_axis_formatter(|m, _| super::timeline::format_mmss(m.value))
        .x_grid_spacer(time_grid)
        .show(ui, |pui| {
            for (m, run) in session.runs() {
                let colour = method_colour(m);
                let crr: PlotPoints<'_> = run.scores.iter().map(|s| [s.t_s, s.crr]).collect();
                let path: PlotPoints<'_> = run.scores.iter().map(|s| [s.t_s, s.path_rate]).collect();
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
mod tests {
    use super::*;

    #[test]
    fn time_steps_are_round() {
        assert_eq!(time_step(0.5), 1.0);
        assert_eq!(time_step(70.0), 120.0);
        assert_eq!(time_step(5000.0), 7200.0);
        assert_eq!(time_step(9000.0), 10800.0);
    }
}
