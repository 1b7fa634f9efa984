//! What widgets ask the viewer to do. Widgets only push commands; the viewer applies them once
//! at the end of the frame, in order, so that every change of state has one place to happen.

use super::layers::LayerKind;
use super::overlays::OverlaySettings;
use super::settings::InfoTab;
use super::time_control::TimeCommand;
use crate::engine::Method;

/// What a save produces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SaveKind {
    /// The map as a PNG.
    Png,
    /// The map as ROS map_server PGM + YAML.
    PgmYaml,
    /// The drill as a `.rmap` bundle.
    Bundle,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Time(TimeCommand),
    SelectMethod(Method),
    SetVisible(LayerKind, bool),
    SetOpacity(LayerKind, f32),
    /// Move a layer up (+1, drawn later) or down (−1) the stack.
    MoveLayer(LayerKind, i32),
    SetOverlays(OverlaySettings),
    /// Pin the inspector on a cell, or unpin.
    Pin(Option<usize>),
    FitToSite,
    ShowLayers(bool),
    ShowDetails(bool),
    SetTab(InfoTab),
    SetAddToOpen(bool),
    /// Open the file picker (the browser's, or the typed path natively).
    OpenPicker,
    /// Read the drill at a typed path (native).
    OpenPath(String),
    /// Start loading these in-memory files.
    OpenFiles(Vec<(String, Vec<u8>)>),
    /// Reopen the embedded sample drill.
    OpenSample,
    /// Stop loading the new drill and go back to the previous one.
    CancelLoad,
    /// Give up on the files being read (a browser read that does not end).
    StopReading,
    DismissError,
    DismissWarnings,
    Save(SaveKind),
}
