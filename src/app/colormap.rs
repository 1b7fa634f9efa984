//! Colours of the map layers: a sequential scale for likelihoods (H ≥ 0), a diverging scale
//! centred on the obstacle boundary threshold α for M_obs (Eq. 3/4: red where M ≥ α means
//! obstacle, blue where M < α means movable), and the fixed colours of cell classes.

use egui::Color32;

/// Control points of the sequential scale (dark blue → teal → yellow), readable on white.
const SEQUENTIAL: [[u8; 3]; 5] = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];

/// Movable end, the centre (α) and the obstacle end of the diverging scale.
const DIVERGING: [[u8; 3]; 3] = [[33, 102, 172], [247, 247, 247], [178, 24, 43]];

pub const OBSTACLE: Color32 = Color32::from_rgb(45, 45, 48);
pub const MOVABLE: Color32 = Color32::from_rgb(246, 246, 242);
pub const MOVABLE_INDOOR: Color32 = Color32::from_rgb(206, 226, 250);
pub const TURNED_OBSTACLE: Color32 = Color32::from_rgb(232, 120, 20);
pub const TURNED_MOVABLE: Color32 = Color32::from_rgb(40, 190, 200);
pub const TRUTH_OBSTACLE: Color32 = Color32::from_rgb(110, 70, 40);
pub const TRUTH_MOVABLE: Color32 = Color32::from_rgb(250, 244, 230);
pub const CORRECT: Color32 = Color32::from_rgba_premultiplied(0, 60, 0, 60);
pub const FALSE_OBSTACLE: Color32 = Color32::from_rgb(220, 30, 30);
pub const FALSE_MOVABLE: Color32 = Color32::from_rgb(30, 90, 230);

fn lerp(a: [u8; 3], b: [u8; 3], t: f32) -> Color32 {
    let c = |i: usize| (a[i] as f32 + (b[i] as f32 - a[i] as f32) * t).round().clamp(0.0, 255.0) as u8;
    Color32::from_rgb(c(0), c(1), c(2))
}

fn ramp(points: &[[u8; 3]], t: f32) -> Color32 {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let n = points.len().saturating_sub(1).max(1);
    let x = t * n as f32;
    let i = (x.floor() as usize).min(n - 1);
    match (points.get(i), points.get(i + 1)) {
        (Some(&a), Some(&b)) => lerp(a, b, x - i as f32),
        (Some(&a), None) => lerp(a, a, 0.0),
        _ => Color32::BLACK,
    }
}

/// A likelihood in [0, 1] of its layer's maximum.
pub fn sequential(t: f32) -> Color32 {
    ramp(&SEQUENTIAL, t)
}

/// A signed distance from α in [−1, 1] of the largest |M − α|. The square root stretches the
/// values near the boundary, where the classification is decided.
pub fn diverging(t: f32) -> Color32 {
    let t = if t.is_finite() { t.clamp(-1.0, 1.0) } else { 0.0 };
    let s = t.signum() * t.abs().sqrt();
    ramp(&DIVERGING, 0.5 + 0.5 * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_hit_their_control_points() {
        assert_eq!(sequential(0.0), Color32::from_rgb(68, 1, 84));
        assert_eq!(sequential(1.0), Color32::from_rgb(253, 231, 37));
        assert_eq!(sequential(f32::NAN), sequential(0.0));
        // α itself is the neutral centre; either side is blue or red.
        assert_eq!(diverging(0.0), Color32::from_rgb(247, 247, 247));
        assert_eq!(diverging(-1.0), Color32::from_rgb(33, 102, 172));
        assert_eq!(diverging(1.0), Color32::from_rgb(178, 24, 43));
        let near = diverging(0.04);
        assert!(near.r() > near.b(), "{near:?}");
    }
}
