//! The cell inspector: what the engine knows about one cell at the shown window (its
//! coordinates, the six likelihoods H, M and α outdoors and indoors, and the class before and
//! after anti-aliasing), for the cell under the pointer or the one pinned by a tap.

use crate::engine::{CellClass, Layer, Snapshot};
use egui::RichText;

/// Everything shown about one cell.
#[derive(Clone, Debug, PartialEq)]
pub struct CellInfo {
    pub index: usize,
    pub cx: usize,
    pub cy: usize,
    /// The cell centre in the drill frame (metres).
    pub xy: [f64; 2],
    pub h: [f32; 6],
    pub m_outdoor: f32,
    pub alpha: f64,
    pub m_indoor: f32,
    pub alpha_indoor: f64,
    pub indoor: bool,
    pub before: CellClass,
    pub after: CellClass,
    pub truth: Option<CellClass>,
}

impl CellInfo {
    pub fn at(snap: &Snapshot, index: usize, truth: Option<&[CellClass]>) -> Option<CellInfo> {
        let grid = snap.map.grid;
        if index >= grid.len() {
            return None;
        }
        let (cx, cy) = grid.coords(index);
        let value = |l: Layer| snap.layers.h.get(l.index()).and_then(|v| v.get(index)).copied().unwrap_or(0.0);
        Some(CellInfo {
            index,
            cx,
            cy,
            xy: grid.world_from_cell(cx, cy),
            h: Layer::ALL.map(value),
            m_outdoor: snap.map.m_outdoor.get(index).copied().unwrap_or(0.0),
            alpha: snap.map.weights.alpha,
            m_indoor: snap.map.m_indoor.get(index).copied().unwrap_or(0.0),
            alpha_indoor: snap.map.indoor_weights.alpha,
            indoor: snap.map.indoor.get(index).copied().unwrap_or(false),
            before: snap.map.before.get(index).copied().unwrap_or(CellClass::Obstacle),
            after: snap.map.after.get(index).copied().unwrap_or(CellClass::Obstacle),
            truth: truth.and_then(|t| t.get(index).copied()),
        })
    }
}

fn class_name(c: CellClass) -> &'static str {
    match c {
        CellClass::Obstacle => "obstacle",
        CellClass::Movable => "movable",
    }
}

/// The inspector's panel; returns true when the user asks to unpin.
pub fn inspector_ui(ui: &mut egui::Ui, info: Option<&CellInfo>, pinned: bool) -> bool {
    let mut unpin = false;
    ui.horizontal(|ui| {
        ui.strong("Cell");
        if pinned && ui.button("Unpin").clicked() {
            unpin = true;
        }
    });
    let Some(c) = info else {
        ui.label("Point at the map, or tap a cell to pin it here.");
        return unpin;
    };
    ui.label(format!(
        "cell ({}, {}) at x {:.1} m, y {:.1} m{}",
        c.cx,
        c.cy,
        c.xy[0],
        c.xy[1],
        if pinned { " · pinned" } else { "" }
    ));
    egui::Grid::new("inspector_grid").num_columns(4).striped(true).show(ui, |ui| {
        for pair in Layer::ALL.chunks(2) {
            for &l in pair {
                ui.label(l.symbol());
                ui.monospace(format!("{:.3}", c.h[l.index()]));
            }
            ui.end_row();
        }
        ui.label("M_obs");
        ui.monospace(format!("{:.3}", c.m_outdoor));
        ui.label("α");
        ui.monospace(format!("{:.3}", c.alpha));
        ui.end_row();
        ui.label("M~_obs");
        ui.monospace(format!("{:.3}", c.m_indoor));
        ui.label("α~");
        ui.monospace(format!("{:.3}", c.alpha_indoor));
        ui.end_row();
    });
    let class = if c.before == c.after {
        format!("{} ({})", class_name(c.after), if c.indoor { "indoor" } else { "outdoor" })
    } else {
        format!(
            "{} after anti-aliasing, {} before ({})",
            class_name(c.after),
            class_name(c.before),
            if c.indoor { "indoor" } else { "outdoor" }
        )
    };
    ui.label(RichText::new(format!("Class: {class}")).strong());
    if let Some(t) = c.truth {
        let verdict = if t == c.after { "correct" } else { "wrong" };
        ui.label(format!("Truth: {} — {verdict}", class_name(t)));
    }
    unpin
}
