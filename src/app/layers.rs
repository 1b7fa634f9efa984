//! What the map view can show of one [`Snapshot`]: the six likelihood layers of Section III-D,
//! the weighted sums M_obs and M̃_obs (Eq. 3, 4), the obstacle/movable map, the map before and
//! after surface anti-aliasing (IV-D), and, when the drill has a truth, the truth and where the
//! map differs from it. Each becomes one image (a pixel per cell, the top row the largest y)
//! with a legend; the engine did the arithmetic, this only picks colours.

use super::colormap::{self, diverging, sequential};
use crate::engine::{CellClass, Layer, Snapshot};
use egui::{Color32, ColorImage};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum LayerKind {
    Likelihood(Layer),
    MObs,
    MObsIndoor,
    Map,
    Before,
    After,
    Truth,
    Difference,
}

impl LayerKind {
    /// Bottom to top, the default stacking order.
    pub const ALL: [LayerKind; 13] = [
        LayerKind::Map,
        LayerKind::Before,
        LayerKind::After,
        LayerKind::MObs,
        LayerKind::MObsIndoor,
        LayerKind::Likelihood(Layer::Po),
        LayerKind::Likelihood(Layer::Pm),
        LayerKind::Likelihood(Layer::Co),
        LayerKind::Likelihood(Layer::Cm),
        LayerKind::Likelihood(Layer::InPo),
        LayerKind::Likelihood(Layer::InPm),
        LayerKind::Truth,
        LayerKind::Difference,
    ];

    /// The name in the layers panel (the paper's symbol for the likelihoods).
    pub fn label(self) -> &'static str {
        match self {
            LayerKind::Likelihood(l) => l.symbol(),
            LayerKind::MObs => "M_obs",
            LayerKind::MObsIndoor => "M~_obs",
            LayerKind::Map => "Obstacle / movable map",
            LayerKind::Before => "Before anti-aliasing",
            LayerKind::After => "After anti-aliasing",
            LayerKind::Truth => "Truth",
            LayerKind::Difference => "Difference to truth",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            LayerKind::Likelihood(l) => l.description(),
            LayerKind::MObs => "outdoor weighted sum (Eq. 3), centred on α",
            LayerKind::MObsIndoor => "indoor weighted sum (Eq. 4), centred on α~",
            LayerKind::Map => "the fused map after anti-aliasing, indoor cells tinted",
            LayerKind::Before => "M ≥ α per cell, before the placed scans vote",
            LayerKind::After => "after anti-aliasing; cells the placed scans turned are coloured",
            LayerKind::Truth => "the site's ground truth",
            LayerKind::Difference => "the map against the truth",
        }
    }

    pub fn needs_truth(self) -> bool {
        matches!(self, LayerKind::Truth | LayerKind::Difference)
    }
}

/// How one layer is shown; the list order is the stacking order (first at the bottom).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayerSetting {
    pub kind: LayerKind,
    pub visible: bool,
    pub opacity: f32,
}

/// Every layer once, the map visible, in the default order.
pub fn default_layers() -> Vec<LayerSetting> {
    LayerKind::ALL
        .iter()
        .map(|&kind| LayerSetting {
            kind,
            visible: kind == LayerKind::Map,
            opacity: if kind == LayerKind::Map { 1.0 } else { 0.8 },
        })
        .collect()
}

/// Brings a persisted list up to date: drops unknown and repeated kinds, appends new ones.
pub fn normalise_layers(mut layers: Vec<LayerSetting>) -> Vec<LayerSetting> {
    let mut seen = Vec::new();
    layers.retain(|l| {
        let fresh = !seen.contains(&l.kind);
        seen.push(l.kind);
        fresh
    });
    for l in &mut layers {
        l.opacity = if l.opacity.is_finite() { l.opacity.clamp(0.0, 1.0) } else { 1.0 };
    }
    for d in default_layers() {
        if !layers.iter().any(|l| l.kind == d.kind) {
            layers.push(d);
        }
    }
    layers
}

/// What the colours of a layer mean.
#[derive(Clone, Debug, PartialEq)]
pub enum Legend {
    /// Likelihood from 0 (transparent) to `max`.
    Sequential { max: f32 },
    /// M from `min` to `max`, neutral at the threshold `alpha`, ±`scale` the ends of the scale.
    Diverging { min: f32, alpha: f32, max: f32, scale: f32 },
    /// One colour per class.
    Classes(Vec<(Color32, &'static str)>),
}

fn max_finite(values: &[f32]) -> f32 {
    values.iter().copied().filter(|v| v.is_finite()).fold(0.0, f32::max)
}

fn range(values: &[f32]) -> (f32, f32) {
    let mut it = values.iter().copied().filter(|v| v.is_finite());
    let first = it.next().unwrap_or(0.0);
    it.fold((first, first), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// The image of `kind` at this snapshot, rows from the top; `None` when it needs a truth that
/// the drill does not have.
pub fn layer_image(kind: LayerKind, snap: &Snapshot, truth: Option<&[CellClass]>) -> Option<(ColorImage, Legend)> {
    let grid = snap.map.grid;
    let (w, h) = (grid.width, grid.height);
    let n = w * h;
    let colour_of: Box<dyn Fn(usize) -> Color32 + '_>;
    let legend;
    match kind {
        LayerKind::Likelihood(l) => {
            let values = snap.layers.get(l);
            let max = max_finite(values);
            let inv = if max > 0.0 { 1.0 / max } else { 0.0 };
            colour_of = Box::new(move |i| match values.get(i) {
                Some(&v) if v > 0.0 && v.is_finite() => sequential(v * inv),
                _ => Color32::TRANSPARENT,
            });
            legend = Legend::Sequential { max };
        }
        LayerKind::MObs | LayerKind::MObsIndoor => {
            let indoor = kind == LayerKind::MObsIndoor;
            let (values, alpha) = if indoor {
                (&snap.map.m_indoor, snap.map.indoor_weights.alpha as f32)
            } else {
                (&snap.map.m_outdoor, snap.map.weights.alpha as f32)
            };
            let (min, max) = range(values);
            let scale = (max - alpha).abs().max((min - alpha).abs());
            let inv = if scale > 0.0 { 1.0 / scale } else { 0.0 };
            let (ipo, ipm) = (snap.layers.get(Layer::InPo), snap.layers.get(Layer::InPm));
            colour_of = Box::new(move |i| {
                let seen = !indoor || ipo.get(i).copied().unwrap_or(0.0) + ipm.get(i).copied().unwrap_or(0.0) > 0.0;
                match values.get(i) {
                    Some(&v) if seen => diverging((v - alpha) * inv),
                    _ => Color32::TRANSPARENT,
                }
            });
            legend = Legend::Diverging { min, alpha, max, scale };
        }
        LayerKind::Map => {
            let (classes, indoor) = (&snap.map.after, &snap.map.indoor);
            colour_of = Box::new(move |i| match (classes.get(i), indoor.get(i)) {
                (Some(CellClass::Movable), Some(true)) => colormap::MOVABLE_INDOOR,
                (Some(CellClass::Movable), _) => colormap::MOVABLE,
                _ => colormap::OBSTACLE,
            });
            legend = Legend::Classes(vec![
                (colormap::OBSTACLE, "obstacle"),
                (colormap::MOVABLE, "movable (outdoor)"),
                (colormap::MOVABLE_INDOOR, "movable (indoor)"),
            ]);
        }
        LayerKind::Before => {
            let classes = &snap.map.before;
            colour_of = Box::new(move |i| match classes.get(i) {
                Some(CellClass::Movable) => colormap::MOVABLE,
                _ => colormap::OBSTACLE,
            });
            legend = Legend::Classes(vec![(colormap::OBSTACLE, "obstacle"), (colormap::MOVABLE, "movable")]);
        }
        LayerKind::After => {
            let (before, after) = (&snap.map.before, &snap.map.after);
            colour_of = Box::new(move |i| match (before.get(i), after.get(i)) {
                (Some(CellClass::Movable), Some(CellClass::Obstacle)) => colormap::TURNED_OBSTACLE,
                (Some(CellClass::Obstacle), Some(CellClass::Movable)) => colormap::TURNED_MOVABLE,
                (_, Some(CellClass::Movable)) => colormap::MOVABLE,
                _ => colormap::OBSTACLE,
            });
            legend = Legend::Classes(vec![
                (colormap::OBSTACLE, "obstacle"),
                (colormap::MOVABLE, "movable"),
                (colormap::TURNED_OBSTACLE, "turned obstacle by placed scans"),
                (colormap::TURNED_MOVABLE, "turned movable by placed scans"),
            ]);
        }
        LayerKind::Truth => {
            let truth = truth?;
            colour_of = Box::new(move |i| match truth.get(i) {
                Some(CellClass::Movable) => colormap::TRUTH_MOVABLE,
                _ => colormap::TRUTH_OBSTACLE,
            });
            legend =
                Legend::Classes(vec![(colormap::TRUTH_OBSTACLE, "obstacle"), (colormap::TRUTH_MOVABLE, "movable")]);
        }
        LayerKind::Difference => {
            let truth = truth?;
            let after = &snap.map.after;
            colour_of = Box::new(move |i| match (after.get(i), truth.get(i)) {
                (Some(a), Some(t)) if a == t => colormap::CORRECT,
                (Some(CellClass::Obstacle), Some(CellClass::Movable)) => colormap::FALSE_OBSTACLE,
                (Some(CellClass::Movable), Some(CellClass::Obstacle)) => colormap::FALSE_MOVABLE,
                _ => Color32::TRANSPARENT,
            });
            legend = Legend::Classes(vec![
                (colormap::CORRECT, "correct"),
                (colormap::FALSE_OBSTACLE, "false obstacle"),
                (colormap::FALSE_MOVABLE, "false movable"),
            ]);
        }
    }
    let mut pixels = Vec::with_capacity(n);
    for row in (0..h).rev() {
        for col in 0..w {
            pixels.push(colour_of(row * w + col));
        }
    }
    Some((ColorImage::new([w, h], pixels), legend))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn persisted_layers_are_repaired() {
        let mut saved = default_layers();
        saved.swap(0, 3);
        saved.push(saved[0]);
        saved[1].opacity = f32::NAN;
        saved.remove(5);
        let fixed = normalise_layers(saved.clone());
        // 13 kinds once each, the saved order kept, the missing one appended.
        assert_eq!(fixed.len(), LayerKind::ALL.len());
        assert_eq!(fixed[0].kind, saved[0].kind);
        assert_eq!(fixed[1].opacity, 1.0);
        assert_eq!(fixed.last().map(|l| l.kind), Some(default_layers()[5].kind));
    }
}
