//! Where the panels go. Landscape (a 1280×800 tablet or a desktop): layers on the left, the
//! inspector and the weights on the right, the timeline under the map. Portrait (800×1280):
//! the map on top, one tab of layers, inspector or weights under it, and the timeline along the
//! bottom edge. The top
//! bar carries opening, saving, the method, progress and messages.

use super::command::{Command, SaveKind};
use super::inspector::{CellInfo, inspector_ui};
use super::intake::describe_hover;
use super::map_view::map_ui;
use super::overlays::OverlayData;
use super::panels::{layers_ui, method_ui, overlays_ui};
use super::plots::{scores_ui, weights_ui};
use super::settings::InfoTab;
use super::timeline::{TimeInfo, timeline_ui};
use super::viewer::ViewerApp;
use egui::{Color32, RichText};

/// Narrower than this, or taller than wide, is laid out as portrait.
const PORTRAIT_BELOW_PX: f32 = 1000.0;

/// A panel's frame without its fill: the window is cleared to the panel colour
/// ([`ViewerApp`]'s `clear_color`), so a panel's pixels are the clear's, which costs next to
/// nothing, instead of a filled rectangle's over it. A browser without a GPU draws in software,
/// where a screenful of filled pixels takes 16–20 ms of CPU a frame (docs/performance.md).
fn panel_frame(style: &egui::Style) -> egui::Frame {
    egui::Frame::side_top_panel(style).fill(Color32::TRANSPARENT)
}

pub fn frame_ui(app: &mut ViewerApp, ui: &mut egui::Ui) {
    let screen = ui.ctx().content_rect();
    let portrait = screen.width() < screen.height() || screen.width() < PORTRAIT_BELOW_PX;
    let mut commands = std::mem::take(&mut app.commands);
    let frame = panel_frame(ui.style());
    egui::Panel::top("top_bar").frame(frame).show(ui, |ui| top_bar_ui(app, ui, portrait, &mut commands));
    egui::Panel::bottom("timeline").frame(frame).show(ui, |ui| {
        ui.add_space(4.0);
        let info = time_info(app);
        timeline_ui(ui, &app.time, &info, &mut commands);
    });
    if portrait {
        egui::Panel::bottom("details").frame(frame).resizable(true).default_size(screen.height() * 0.36).show(
            ui,
            |ui| {
                ui.horizontal(|ui| {
                    for (tab, name) in
                        [(InfoTab::Layers, "Layers"), (InfoTab::Inspector, "Inspector"), (InfoTab::Weights, "Weights")]
                    {
                        if ui.selectable_label(app.settings.tab == tab, name).clicked() {
                            commands.push(Command::SetTab(tab));
                        }
                    }
                });
                ui.separator();
                egui::ScrollArea::vertical().show(ui, |ui| match app.settings.tab {
                    InfoTab::Layers => layers_column_ui(app, ui, &mut commands),
                    InfoTab::Inspector => inspector_column_ui(app, ui, &mut commands),
                    InfoTab::Weights => weights_column_ui(app, ui, &mut commands),
                });
            },
        );
    } else {
        if app.settings.show_layers {
            egui::Panel::left("layers")
                .frame(frame)
                .resizable(true)
                .default_size(290.0)
                .max_size(screen.width() * 0.3)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| layers_column_ui(app, ui, &mut commands));
                });
        }
        if app.settings.show_details {
            egui::Panel::right("details")
                .frame(frame)
                .resizable(true)
                .default_size(380.0)
                .max_size(screen.width() * 0.4)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| {
                        inspector_column_ui(app, ui, &mut commands);
                        ui.separator();
                        weights_column_ui(app, ui, &mut commands);
                    });
                });
        }
    }
    egui::CentralPanel::default().frame(egui::Frame::NONE).show(ui, |ui| map_column_ui(app, ui, &mut commands));
    drop_overlay_ui(app, ui.ctx());
    app.commands = commands;
}

fn time_info(app: &ViewerApp) -> TimeInfo {
    let s = app.session.as_ref();
    let k = app.time.window();
    TimeInfo {
        t_s: s.and_then(|s| s.window(k)).map_or(0.0, |w| w.t1_s),
        duration_s: s.and_then(|s| s.windows.windows.last()).map_or(0.0, |w| w.t1_s),
        start_unix_s: s.and_then(|s| s.drill.config.start_unix_s),
    }
}

fn top_bar_ui(app: &mut ViewerApp, ui: &mut egui::Ui, portrait: bool, commands: &mut Vec<Command>) {
    ui.horizontal_wrapped(|ui| {
        ui.strong("rescuemap");
        if ui.button("Open…").on_hover_text("A drill folder's files, a .zip, a .rmap, GPX/NMEA/CARMEN logs").clicked()
        {
            commands.push(Command::OpenPicker);
        }
        ui.menu_button("Save", |ui| {
            if ui.button("Map as PNG").clicked() {
                commands.push(Command::Save(SaveKind::Png));
            }
            if ui.button("Map as PGM + YAML (ROS map_server)").clicked() {
                commands.push(Command::Save(SaveKind::PgmYaml));
            }
            if ui.button("Drill as .rmap").clicked() {
                commands.push(Command::Save(SaveKind::Bundle));
            }
            #[cfg(not(target_arch = "wasm32"))]
            ui.horizontal(|ui| {
                ui.label("Folder");
                ui.text_edit_singleline(&mut app.save_dir);
            });
        });
        method_ui(ui, app.settings.method, app.session.as_ref(), commands);
        if ui.button("Fit").on_hover_text("Fit the site in the view").clicked() {
            commands.push(Command::FitToSite);
        }
        if !portrait {
            let mut layers = app.settings.show_layers;
            if ui.toggle_value(&mut layers, "Layers panel").changed() {
                commands.push(Command::ShowLayers(layers));
            }
            let mut details = app.settings.show_details;
            if ui.toggle_value(&mut details, "Details panel").changed() {
                commands.push(Command::ShowDetails(details));
            }
        }
        ui.menu_button("More", |ui| {
            if ui.button("Open the sample drill").clicked() {
                commands.push(Command::OpenSample);
            }
            let mut add = app.settings.add_to_open;
            if ui.checkbox(&mut add, "Dropped logs add to the open drill").changed() {
                commands.push(Command::SetAddToOpen(add));
            }
        });
        if let Some(s) = &app.session {
            let lrs = s.drill.nodes.iter().filter(|n| n.lrs).count();
            let f = app.frame;
            ui.label(format!("{} · {} nodes ({lrs} LRS)", s.name, s.drill.nodes.len())).on_hover_text(format!(
                "{:.0} fps; per frame {:.1} ms fusing, {:.1} ms drawing",
                f.fps, f.ingest_ms, f.ui_ms
            ));
            ui.weak(format!("{:.0} fps", f.fps));
        }
    });
    #[cfg(not(target_arch = "wasm32"))]
    if app.path_open {
        ui.horizontal(|ui| {
            ui.label("Path");
            let edit = ui.add(
                egui::TextEdit::singleline(&mut app.path_text)
                    .hint_text("a drill folder, .zip, .rmap or log")
                    .desired_width(360.0),
            );
            let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            if ui.button("Open").clicked() || enter {
                commands.push(Command::OpenPath(app.path_text.clone()));
            }
        });
    }
    progress_ui(app, ui, commands);
    messages_ui(app, ui, commands);
}

fn progress_ui(app: &ViewerApp, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
    let loading = app.loading();
    let (text, fraction) = if app.intake.waiting() {
        (format!("Reading {}…", app.intake.reading()), 0.0)
    } else if let Some(fraction) = app.reading_progress() {
        let names = app.reading.as_ref().map(|(_, n)| n.join(", ")).unwrap_or_default();
        (format!("Reading {names}… {:.0} %", fraction * 100.0), fraction)
    } else if app.reading_files() {
        // Files waiting for their turn, or read in one step: they come before any fusing.
        ("Reading and checking the files…".to_string(), 0.0)
    } else if let Some(s) = app.session.as_ref().filter(|s| s.busy()) {
        let m = s
            .runs()
            .find(|(m, r)| *m == app.settings.method && r.engine.len() < s.total())
            .or_else(|| s.runs().find(|(_, r)| r.engine.len() < s.total()));
        match m {
            Some((m, r)) => {
                let done = r.engine.len();
                let stage =
                    if s.truth().is_some() { "fusing windows and scoring against the truth" } else { "fusing windows" };
                (format!("{m}: {stage}, window {done} / {}", s.total()), done as f32 / s.total().max(1) as f32)
            }
            None => return,
        }
    } else {
        return;
    };
    ui.horizontal(|ui| {
        // 22 px tall with corners of 4 px, not a touch target's 40 px rounded into a pill: the
        // bar is redrawn every frame of a long ingest, and a software renderer pays for its
        // pixels and its arcs' triangles (docs/performance.md).
        let bar = egui::ProgressBar::new(fraction)
            .text(text)
            .desired_width((ui.available_width() - 120.0).max(120.0))
            .desired_height(22.0)
            .corner_radius(4);
        ui.add(bar);
        // A read the browser never finishes would hold every later file behind it.
        if app.intake.waiting()
            && ui.button("Stop").on_hover_text("Stop waiting for these files; later files go ahead").clicked()
        {
            commands.push(Command::StopReading);
        }
        if loading
            && app.can_cancel()
            && ui.button("Cancel").on_hover_text("Stop loading and go back to the previous drill").clicked()
        {
            commands.push(Command::CancelLoad);
        }
    });
}

fn messages_ui(app: &ViewerApp, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
    if let Some(e) = &app.error {
        egui::Frame::new().fill(Color32::from_rgb(253, 226, 226)).inner_margin(6.0).corner_radius(4.0).show(ui, |ui| {
            ui.horizontal_wrapped(|ui| {
                ui.label(RichText::new(format!("Could not open: {e}")).color(Color32::from_rgb(140, 0, 0)));
                if ui.button("Dismiss").clicked() {
                    commands.push(Command::DismissError);
                }
            });
        });
    }
    if !app.warnings.is_empty() {
        ui.horizontal_wrapped(|ui| {
            ui.collapsing(format!("{} warnings while reading", app.warnings.len()), |ui| {
                for w in app.warnings.iter().take(50) {
                    ui.label(w);
                }
            });
            if ui.button("Dismiss warnings").clicked() {
                commands.push(Command::DismissWarnings);
            }
        });
    }
    if let Some(s) = &app.status {
        ui.label(RichText::new(s).italics());
    }
}

fn layers_column_ui(app: &ViewerApp, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
    let has_truth = app.session.as_ref().is_some_and(|s| s.truth().is_some());
    layers_ui(ui, &app.settings.layers, &app.textures, has_truth, commands);
    ui.separator();
    overlays_ui(ui, &app.settings.overlays, commands);
}

fn inspector_column_ui(app: &ViewerApp, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
    let cell = app.pinned.or(app.hovered);
    let info = match (app.shown(), cell) {
        (Some((_, _, snap)), Some(i)) => CellInfo::at(snap, i, app.session.as_ref().and_then(|s| s.truth())),
        _ => None,
    };
    if inspector_ui(ui, info.as_ref(), app.pinned.is_some()) {
        commands.push(Command::Pin(None));
    }
}

fn weights_column_ui(app: &ViewerApp, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
    let Some(s) = &app.session else { return };
    let (method, k) = app.shown().map_or((app.settings.method, app.time.window()), |(m, k, _)| (m, k));
    weights_ui(ui, s, app.generation, method, k, commands);
    ui.separator();
    scores_ui(ui, s, k, commands);
}

fn map_column_ui(app: &mut ViewerApp, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
    let selected = app.settings.method;
    if let (Some(s), Some((m, k, _))) = (&app.session, app.shown())
        && m != selected
    {
        let note = format!(
            "{selected}: {} / {} windows computed; showing {m} at window {} meanwhile",
            s.done(selected),
            s.total(),
            k + 1
        );
        ui.label(RichText::new(note).color(Color32::from_rgb(150, 80, 0)));
    }
    let shown = app.snapshot.as_ref().map(|((_, _, k), s)| (*k, s));
    let grid = shown.map(|(_, s)| s.map.grid);
    let overlay = match (&app.session, shown) {
        (Some(s), Some((k, snap))) => Some(OverlayData {
            nodes: &s.drill.nodes,
            scans: &s.drill.scans,
            windows: &s.windows.windows,
            k,
            placements: &snap.record.placements,
            lrs: s.config().lrs,
            max_step_m: s.config().max_step_m,
        }),
        _ => None,
    };
    let r = map_ui(
        ui,
        &mut app.view,
        &app.textures,
        &app.settings.layers,
        grid.as_ref(),
        overlay.as_ref(),
        &app.settings.overlays,
        app.pinned,
    );
    app.hovered = r.hovered_cell;
    if let Some(c) = r.tapped_cell {
        commands.push(Command::Pin(Some(c)));
        // What was tapped is shown: the Inspector tab in portrait, the details panel in
        // landscape even if it was hidden.
        if app.settings.tab != InfoTab::Inspector {
            commands.push(Command::SetTab(InfoTab::Inspector));
        }
        if !app.settings.show_details {
            commands.push(Command::ShowDetails(true));
        }
    } else if r.tapped_outside {
        commands.push(Command::Pin(None));
    }
}

fn drop_overlay_ui(app: &ViewerApp, ctx: &egui::Context) {
    let hovered = ctx.input(|i| i.raw.hovered_files.clone());
    if hovered.is_empty() {
        return;
    }
    let text = describe_hover(&hovered, app.session.is_some(), app.settings.add_to_open);
    let painter = ctx.layer_painter(egui::LayerId::new(egui::Order::Foreground, egui::Id::unique("drop_overlay")));
    let rect = ctx.content_rect();
    painter.rect_filled(rect, 0.0, Color32::from_black_alpha(170));
    painter.text(rect.center(), egui::Align2::CENTER_CENTER, text, egui::FontId::proportional(26.0), Color32::WHITE);
}
