//! The timeline under the map: a scrubber over the time windows (the map follows while
//! dragging), play/pause, speed, single steps, jumps to the ends, loop, and the time of the
//! shown window from the drill start (mm:ss) and as UTC wall-clock when the drill knows its
//! start. Widgets only emit [`TimeCommand`]s.

use super::command::Command;
use super::time_control::{SPEEDS, TimeCommand, TimeControl};
use crate::formats::rfc3339::civil_from_days;

/// `mm:ss` from the drill start (minutes keep counting past an hour: 75:03).
pub fn format_mmss(t_s: f64) -> String {
    if !t_s.is_finite() {
        return "--:--".to_string();
    }
    let s = t_s.max(0.0).floor() as u64;
    format!("{:02}:{:02}", s / 60, s % 60)
}

/// `2026-11-03 09:01:23 UTC`.
pub fn format_utc(unix_s: f64) -> String {
    if !unix_s.is_finite() || unix_s.abs() > 1e13 {
        return "—".to_string();
    }
    let secs = unix_s.floor() as i64;
    let (days, sod) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let (y, mo, d) = civil_from_days(days);
    format!("{y:04}-{mo:02}-{d:02} {:02}:{:02}:{:02} UTC", sod / 3600, sod / 60 % 60, sod % 60)
}

fn speed_label(s: f64) -> String {
    if s < 1.0 { format!("{s}x") } else { format!("{s:.0}x") }
}

/// The time of the shown window and of the end, as the timeline writes them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeInfo {
    /// End of the shown window, seconds from the start.
    pub t_s: f64,
    pub duration_s: f64,
    pub start_unix_s: Option<f64>,
}

pub fn timeline_ui(ui: &mut egui::Ui, time: &TimeControl, info: &TimeInfo, commands: &mut Vec<Command>) {
    let total = time.total();
    let last = time.available().saturating_sub(1);
    let mut cmd = |c: TimeCommand| commands.push(Command::Time(c));
    ui.horizontal_wrapped(|ui| {
        if ui.button("|< Start").on_hover_text("First window (Home)").clicked() {
            cmd(TimeCommand::Start);
        }
        if ui.button("< Back").on_hover_text("One window back (←)").clicked() {
            cmd(TimeCommand::Step(-1));
        }
        let play = if time.playing() { "Pause" } else { "Play" };
        if ui.button(play).on_hover_text("Play or pause (space)").clicked() {
            cmd(TimeCommand::TogglePlay);
        }
        if ui.button("Next >").on_hover_text("One window forward (→)").clicked() {
            cmd(TimeCommand::Step(1));
        }
        if ui.button("End >|").on_hover_text("Newest window (End)").clicked() {
            cmd(TimeCommand::End);
        }
        let mut looping = time.looping();
        if ui.toggle_value(&mut looping, "Loop").changed() {
            cmd(TimeCommand::SetLoop(looping));
        }
        egui::ComboBox::new("speed", "Speed").selected_text(speed_label(time.speed())).width(70.0).show_ui(ui, |ui| {
            for s in SPEEDS {
                if ui.selectable_label(time.speed() == s, speed_label(s)).clicked() {
                    cmd(TimeCommand::SetSpeed(s));
                }
            }
        });
        ui.separator();
        ui.monospace(format!("{} / {}", format_mmss(info.t_s), format_mmss(info.duration_s)));
        if let Some(start) = info.start_unix_s {
            ui.monospace(format_utc(start + info.t_s));
        }
        ui.label(format!("Window {} / {}", if total == 0 { 0 } else { time.window() + 1 }, total));
    });
    // The scrubber spans the whole drill; windows not ingested yet cannot be reached.
    let mut k = time.window() as f64;
    let max = total.saturating_sub(1).max(1) as f64;
    let rail_width = (ui.available_width() - 60.0).max(100.0);
    ui.spacing_mut().slider_width = rail_width;
    let slider = egui::Slider::new(&mut k, 0.0..=max).step_by(1.0).show_value(false).trailing_fill(true).text("Time");
    let response = ui.add_enabled(total > 0, slider).on_hover_text("Drag to scrub through the windows");
    if response.changed() {
        cmd(TimeCommand::Seek((k.max(0.0) as usize).min(last)));
    }
    if time.available() < total {
        // Between the last window fused and the first not yet, on the rail: the response's
        // rectangle also holds the "Time" label, and a handle's centre stays a radius (a 2.5th
        // of the height, as egui draws it) inside either end.
        let r = response.rect;
        let inset = r.height() / 2.5;
        let (from, to) = (r.left() + inset, r.left() + rail_width - inset);
        let boundary = (time.available() as f64 - 0.5).clamp(0.0, max) / max;
        let x = from + (to - from) * boundary as f32;
        ui.painter().line_segment(
            [egui::pos2(x, r.top()), egui::pos2(x, r.bottom())],
            egui::Stroke::new(2.0, egui::Color32::from_rgb(230, 120, 0)),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_read_as_a_clock() {
        assert_eq!(format_mmss(0.0), "00:00");
        assert_eq!(format_mmss(201.9), "03:21");
        assert_eq!(format_mmss(4503.0), "75:03");
        assert_eq!(format_mmss(f64::NAN), "--:--");
        // 2026-11-03T09:00:00Z is 1_793_696_400 s after the epoch.
        assert_eq!(format_utc(1_793_696_400.0 + 83.5), "2026-11-03 09:01:23 UTC");
        assert_eq!(format_utc(f64::INFINITY), "—");
        assert_eq!(speed_label(0.5), "0.5x");
        assert_eq!(speed_label(64.0), "64x");
    }
}
