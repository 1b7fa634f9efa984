//! The viewer's choices that outlive a visit (eframe persistence: local storage in the
//! browser, a file in the user's data folder natively): layers, overlays, method, playback
//! and which panels are open. Everything has a default so that an older or damaged record
//! loads as far as it can.

use super::layers::{LayerSetting, default_layers, normalise_layers};
use super::overlays::OverlaySettings;
use super::time_control::PlaybackSettings;
use crate::engine::Method;
use serde::{Deserialize, Serialize};

/// The tab of the side panel (landscape) or the bottom panel (portrait).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum InfoTab {
    #[default]
    Layers,
    Inspector,
    Weights,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub layers: Vec<LayerSetting>,
    pub overlays: OverlaySettings,
    pub method: Method,
    pub playback: PlaybackSettings,
    /// Landscape: the layers panel on the left.
    pub show_layers: bool,
    /// Landscape: the inspector and weights panel on the right.
    pub show_details: bool,
    /// Portrait: the tab shown under the map.
    pub tab: InfoTab,
    /// Dropped GPS, CARMEN and table files go into the open drill instead of starting one.
    pub add_to_open: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            layers: default_layers(),
            overlays: OverlaySettings::default(),
            method: Method::Adaptive,
            playback: PlaybackSettings::default(),
            show_layers: true,
            show_details: true,
            tab: InfoTab::Layers,
            add_to_open: false,
        }
    }
}

impl Settings {
    /// The key in eframe's storage.
    pub const KEY: &'static str = "rescuemap-viewer";

    /// Repairs what a stored record may get wrong.
    pub fn normalised(mut self) -> Settings {
        self.layers = normalise_layers(self.layers);
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_record_keeps_the_rest_default() {
        let s: Settings = serde_json::from_str(r#"{"method":"empirical","show_layers":false}"#).unwrap();
        let s = s.normalised();
        assert_eq!(s.method, Method::Empirical);
        assert!(!s.show_layers);
        assert_eq!(s.layers, default_layers());
        let round: Settings = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(round, s);
    }
}
