//! Labelling from position and communication logs (Section IV-B), with p(d) of Eq. 2.
//!
//! A beacon heard from i at j means no obstacle on the segment between them: its cells are
//! labelled movable into H_c:m. A beacon not heard by a neighbour within R_C means an obstacle
//! somewhere on the segment: its cells are labelled obstacle into H_c:o with the reduced
//! weight p(d) = 1 − d/R_C, because diffraction, reflection and interference make distant
//! pairs less telling. Departure from the paper's text: its step (4) adds the obstacle value to
//! H_c:m, which contradicts the rest of the section; we add it to H_c:o.

use super::layers::{Channel, DeltaBuilder, Layer, UNIT};
use super::likelihood::Labeler;
use super::window::CommLog;

/// Eq. 2: the weight of an obstacle label between nodes d apart.
pub fn p_of_d(distance_m: f64, radio_range_m: f64) -> f64 {
    if radio_range_m > 0.0 { (1.0 - distance_m / radio_range_m).clamp(0.0, 1.0) } else { 0.0 }
}

/// Labels one communication log C_i^k (one log: each cell at most once per layer, an
/// obstacle cell keeping the largest p(d) of the failed links through it).
pub fn label_comm_log(labeler: &mut Labeler, log: &CommLog, radio_range_m: f64, delta: &mut DeltaBuilder) {
    labeler.begin_log();
    let grid = labeler.grid;
    for link in &log.links {
        if link.heard {
            super::raster::walk_segment(&grid, log.from, link.to, |cell, _, _| {
                labeler.label_movable(cell, Channel::Layer(Layer::Cm, 0));
            });
        } else {
            let amount = (p_of_d(link.distance_m, radio_range_m) * UNIT as f64).round() as u32;
            if amount == 0 {
                continue;
            }
            super::raster::walk_segment(&grid, log.from, link.to, |cell, _, _| {
                labeler.label_obstacle(cell, Channel::Layer(Layer::Co, 0), amount);
            });
        }
    }
    labeler.end_log(delta);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p_of_d_falls_linearly_to_zero_at_the_radio_range() {
        assert_eq!(p_of_d(0.0, 50.0), 1.0);
        assert_eq!(p_of_d(25.0, 50.0), 0.5);
        assert_eq!(p_of_d(50.0, 50.0), 0.0);
        assert_eq!(p_of_d(80.0, 50.0), 0.0);
    }
}
