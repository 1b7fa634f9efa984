//! The commander's map viewer: the last stage of the flow (fused map → view), the same egui
//! app in a browser tab (built with Trunk, see `web/index.html`) and in a native window
//! (`rescuemap view [DRILL]`).
//!
//! It opens on an embedded sample drill and fuses it a slice of windows per frame, so that the
//! map builds up while the team moves. Files arrive by drop or "Open…" ([`intake`]), become a
//! [`session::Session`] with one engine per method asked for, and the shown window is a
//! [`crate::engine::Snapshot`] drawn as stacked layers ([`layers`], [`map_view`]) with the
//! window's logs on top ([`overlays`]), a timeline ([`timeline`], [`time_control`]), the cell
//! inspector, and the weights of Eq. 5/6 over time ([`plots`]). Widgets emit [`command`]s that
//! the viewer applies once per frame ([`viewer`]); what outlives a visit is in [`settings`].

pub mod colormap;
pub mod command;
pub mod inspector;
pub mod intake;
pub mod layers;
mod layout;
pub mod map_view;
pub mod overlays;
pub mod panels;
pub mod plots;
pub mod save;
pub mod session;
pub mod settings;
pub mod time_control;
pub mod timeline;
pub mod viewer;
#[cfg(target_arch = "wasm32")]
pub mod web;

pub use viewer::ViewerApp;
#[cfg(target_arch = "wasm32")]
pub use web::{start_on, start_web};

use crate::drill::Drill;

/// The sample drill the viewer opens on (a `.rmap` bundle).
pub const SAMPLE_RMAP: &[u8] = include_bytes!("../../sample-logs/field-b.rmap");

/// The embedded sample drill, read as any dropped bundle would be.
pub fn sample_drill() -> Option<(String, Drill)> {
    let drill = crate::formats::bundle::read("field-b.rmap", SAMPLE_RMAP).ok()?;
    let name = if drill.config.name.is_empty() { "field-b".to_string() } else { drill.config.name.clone() };
    Some((name, drill))
}

/// Opens the viewer in a native window, on `initial` (a drill read by the command line) or on
/// the embedded sample drill.
#[cfg(not(target_arch = "wasm32"))]
pub fn run_native(initial: Option<(String, Drill)>) -> Result<(), String> {
    let initial = initial.or_else(sample_drill);
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("rescuemap")
            .with_inner_size([1280.0, 800.0])
            .with_min_inner_size([480.0, 480.0])
            .with_drag_and_drop(true),
        ..Default::default()
    };
    eframe::run_native("rescuemap", options, Box::new(move |cc| Ok(Box::new(ViewerApp::new(cc, initial)))))
        .map_err(|e| format!("the viewer window could not open: {e}"))
}
