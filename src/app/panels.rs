//! The layers panel (each layer with its switch, opacity, stacking order, colour legend and
//! value range; the overlays), and the method selector. Widgets emit [`Command`]s.

use super::command::Command;
use super::layers::{LayerSetting, Legend};
use super::map_view::MapTextures;
use super::overlays::{self, OverlaySettings};
use super::session::Session;
use crate::engine::Method;
use egui::{Color32, Rect, Sense, Stroke, vec2};

fn swatch(ui: &mut egui::Ui, colour: Color32) {
    let (r, _) = ui.allocate_exact_size(vec2(18.0, 14.0), Sense::hover());
    ui.painter().rect_filled(r, 2.0, colour);
    ui.painter().rect_stroke(r, 2.0, Stroke::new(1.0, Color32::from_gray(120)), egui::StrokeKind::Inside);
}

fn gradient(ui: &mut egui::Ui, colour: impl Fn(f32) -> Color32) {
    let width = (ui.available_width() - 8.0).clamp(60.0, 220.0);
    let (r, _) = ui.allocate_exact_size(vec2(width, 12.0), Sense::hover());
    let steps = 48;
    for i in 0..steps {
        let t0 = i as f32 / steps as f32;
        let x0 = r.left() + r.width() * t0;
        let x1 = r.left() + r.width() * (i + 1) as f32 / steps as f32;
        let cell = Rect::from_min_max(egui::pos2(x0, r.top()), egui::pos2(x1 + 0.5, r.bottom()));
        ui.painter().rect_filled(cell, 0.0, colour(t0 + 0.5 / steps as f32));
    }
}

pub fn legend_ui(ui: &mut egui::Ui, legend: &Legend) {
    match legend {
        Legend::Sequential { max } => {
            gradient(ui, super::colormap::sequential);
            ui.label(format!("0 (transparent) … {max:.3}"));
        }
        Legend::Diverging { min, alpha, max, scale } => {
            gradient(ui, |t| super::colormap::diverging(2.0 * t - 1.0));
            ui.label(format!("α−{scale:.2} · α = {alpha:.3} · α+{scale:.2}"));
            ui.label(format!("range {min:.3} … {max:.3}; red ≥ α is obstacle"));
        }
        Legend::Classes(entries) => {
            for (c, name) in entries {
                ui.horizontal(|ui| {
                    swatch(ui, *c);
                    ui.label(*name);
                });
            }
        }
    }
}

/// One row per layer, in stacking order from the top.
pub fn layers_ui(
    ui: &mut egui::Ui,
    layers: &[LayerSetting],
    textures: &MapTextures,
    has_truth: bool,
    commands: &mut Vec<Command>,
) {
    ui.heading("Layers");
    ui.label("Drawn bottom to top; the list shows the top first.");
    let n = layers.len();
    for (pos, l) in layers.iter().enumerate().rev() {
        let available = has_truth || !l.kind.needs_truth();
        ui.push_id(l.kind, |ui| {
            ui.horizontal(|ui| {
                let mut on = l.visible;
                let response = ui.add_enabled(available, egui::Checkbox::new(&mut on, l.kind.label()));
                if response.changed() {
                    commands.push(Command::SetVisible(l.kind, on));
                }
                response.on_hover_text(l.kind.description());
                if ui.add_enabled(pos + 1 < n, egui::Button::new("Up")).on_hover_text("Draw above the next").clicked() {
                    commands.push(Command::MoveLayer(l.kind, 1));
                }
                if ui.add_enabled(pos > 0, egui::Button::new("Down")).on_hover_text("Draw below the previous").clicked()
                {
                    commands.push(Command::MoveLayer(l.kind, -1));
                }
            });
            if !available {
                ui.weak("  needs a drill with a truth");
            }
            if l.visible && available {
                ui.indent("detail", |ui| {
                    let mut opacity = l.opacity;
                    let slider = egui::Slider::new(&mut opacity, 0.0..=1.0).text("opacity").fixed_decimals(2);
                    if ui.add(slider).changed() {
                        commands.push(Command::SetOpacity(l.kind, opacity));
                    }
                    if let Some(legend) = textures.legend(l.kind) {
                        legend_ui(ui, legend);
                    }
                });
            }
        });
    }
}

pub fn overlays_ui(ui: &mut egui::Ui, current: &OverlaySettings, commands: &mut Vec<Command>) {
    ui.heading("Overlays");
    let mut s = *current;
    let row = |ui: &mut egui::Ui, on: &mut bool, text: &str, colour: Option<Color32>| {
        ui.horizontal(|ui| {
            ui.checkbox(on, text);
            if let Some(c) = colour {
                swatch(ui, c);
            }
        });
    };
    row(ui, &mut s.nodes, "Nodes (squares carry an LRS)", Some(overlays::LRS_NODE));
    row(ui, &mut s.labels, "Node names", None);
    row(ui, &mut s.trails, "Trails", Some(overlays::PLAIN_NODE));
    if s.trails {
        ui.add(egui::Slider::new(&mut s.trail_windows, 1..=300).text("trail windows"));
    }
    row(ui, &mut s.scans, "LRS scans of the window", Some(overlays::SCAN_HIT));
    ui.horizontal(|ui| {
        ui.checkbox(&mut s.links, "Beacon links: heard");
        swatch(ui, overlays::HEARD);
        ui.label("not heard");
        swatch(ui, overlays::NOT_HEARD);
    });
    row(ui, &mut s.placements, "Placed anti-aliasing scans", Some(overlays::PLACED));
    if s != *current {
        commands.push(Command::SetOverlays(s));
    }
}

/// The method selector with each method's progress.
pub fn method_ui(ui: &mut egui::Ui, selected: Method, session: Option<&Session>, commands: &mut Vec<Command>) {
    let total = session.map_or(0, |s| s.total());
    egui::ComboBox::new("method", "Method").selected_text(selected.name()).show_ui(ui, |ui| {
        for m in Method::ALL {
            let done = session.map_or(0, |s| s.done(m));
            let state = if session.and_then(|s| s.run(m)).is_none() {
                String::new()
            } else if done >= total {
                " (done)".to_string()
            } else {
                format!(" {done}/{total}")
            };
            if ui.selectable_label(m == selected, format!("{m}{state}")).on_hover_text(m.description()).clicked() {
                commands.push(Command::SelectMethod(m));
            }
        }
    });
}
