//! What happened in the shown window, drawn over the map: the nodes' positions (LRS nodes as
//! squares, the others as discs; indoor positions as rings), their recent trails, the LRS
//! scans of the window (Section III-C's L logs), the beacon links of its C logs (heard and not
//! heard in two colours) and the scans that surface anti-aliasing placed (IV-D).

use super::map_view::ScreenFromWorld;
use crate::drill::{NodeInfo, Scan};
use crate::engine::likelihood::{Beam, LrsParams};
use crate::engine::raster::clip_to_box;
use crate::engine::{Placement, Window};
use egui::{Color32, Painter, Pos2, Rect, Shape, Stroke, vec2};
use serde::{Deserialize, Serialize};

pub const LRS_NODE: Color32 = Color32::from_rgb(240, 120, 0);
pub const PLAIN_NODE: Color32 = Color32::from_rgb(20, 110, 220);
pub const HEARD: Color32 = Color32::from_rgb(0, 150, 70);
pub const NOT_HEARD: Color32 = Color32::from_rgb(215, 40, 60);
pub const SCAN_HIT: Color32 = Color32::from_rgb(255, 150, 0);
pub const PLACED: Color32 = Color32::from_rgb(200, 0, 200);

/// At most this many beams of a scan are drawn (a 1081-beam sweep is drawn every other beam).
const MAX_BEAMS_DRAWN: usize = 540;

/// Which overlays are on; persisted with the layers.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OverlaySettings {
    pub nodes: bool,
    pub labels: bool,
    pub trails: bool,
    /// How many windows of trail to draw behind each node.
    pub trail_windows: usize,
    pub scans: bool,
    pub links: bool,
    pub placements: bool,
}

impl Default for OverlaySettings {
    fn default() -> Self {
        OverlaySettings {
            nodes: true,
            labels: true,
            trails: true,
            trail_windows: 30,
            scans: true,
            links: false,
            placements: false,
        }
    }
}

/// What the overlays of window k need.
#[derive(Clone, Copy, Debug)]
pub struct OverlayData<'a> {
    pub nodes: &'a [NodeInfo],
    pub scans: &'a [Scan],
    pub windows: &'a [Window],
    pub k: usize,
    pub placements: &'a [Placement],
    pub lrs: LrsParams,
    /// Steps longer than this between windows are glitches, not walks: the trail breaks.
    pub max_step_m: f64,
}

/// A trail's points are at least this far apart on screen, but for its last: a 2 px line
/// shows little of a shorter step, and every point is six triangles (feathered), which a
/// software renderer pays for (docs/performance.md).
const TRAIL_STEP_PX: f32 = 3.0;

/// A not-heard link is dashed: 6 px on, 4 px off.
const DASH_PX: f32 = 6.0;
const GAP_PX: f32 = 4.0;

/// The part of the segment a–b inside `rect` ([`clip_to_box`]), or `None` when no part of it
/// is, or when an end is not a finite screen point.
fn clip_segment(a: Pos2, b: Pos2, rect: Rect) -> Option<[Pos2; 2]> {
    if !(a.is_finite() && b.is_finite()) {
        return None;
    }
    let xy = |p: Pos2| [f64::from(p.x), f64::from(p.y)];
    let (pa, pb) = (xy(a), xy(b));
    let (t0, t1) = clip_to_box(pa, pb, xy(rect.min), xy(rect.max))?;
    let at = |t: f64| Pos2::new((pa[0] + t * (pb[0] - pa[0])) as f32, (pa[1] + t * (pb[1] - pa[1])) as f32);
    Some([at(t0), at(t1)])
}

/// The dashes of the link a–b that fall in `clip`. Each dash is a shape, so the link is cut to
/// the screen first: a node placed thousands of kilometres away (a GPS glitch, a wrong origin)
/// would otherwise mean billions of dashes. The pattern stays where it is along a–b while the
/// map is panned.
fn link_dashes(a: Pos2, b: Pos2, clip: Rect, stroke: Stroke) -> Vec<Shape> {
    let period = DASH_PX + GAP_PX;
    let Some([start, end]) = clip_segment(a, b, clip.expand(period)) else { return Vec::new() };
    let length = (b - a).length();
    // Back to where a period begins, measured from a.
    let back = (start - a).length() % period;
    let start = if length > 0.0 { start - (b - a) * (back / length) } else { start };
    Shape::dashed_line(&[start, end], stroke, DASH_PX, GAP_PX)
}

fn hit_points(scan: &Scan, xy: [f64; 2], yaw_rad: f64, lrs: &LrsParams, tf: &ScreenFromWorld) -> Vec<Pos2> {
    let stride = scan.ranges_m.len().div_ceil(MAX_BEAMS_DRAWN).max(1);
    scan.ranges_m
        .iter()
        .enumerate()
        .step_by(stride)
        .filter_map(|(j, r)| match lrs.classify(r) {
            Beam::Hit(d) => {
                let a = yaw_rad + scan.angle_min_rad + j as f64 * scan.angle_step_rad;
                Some(tf.pos([xy[0] + d * a.cos(), xy[1] + d * a.sin()]))
            }
            Beam::Clear | Beam::Invalid => None,
        })
        .filter(|p| tf.rect.expand(4.0).contains(*p))
        .collect()
}

/// Square dots of `size` px, as one mesh of two triangles a dot; a dot within half a dot of
/// the last one drawn is left out, as it would be drawn over it. A filled rectangle shape
/// would be feathered, ten triangles a dot, and a window's scans are thousands of hits
/// (neighbouring beams a fraction of a pixel apart on a whole-site view), which a GPU does not
/// notice and a software renderer does (docs/performance.md).
fn dots(painter: &Painter, points: &[Pos2], colour: Color32, size: f32) {
    let mut mesh = egui::Mesh::default();
    let mut last: Option<Pos2> = None;
    for &p in points {
        if last.is_some_and(|l| (p - l).abs().max_elem() < size / 2.0) {
            continue;
        }
        mesh.add_colored_rect(Rect::from_center_size(p, vec2(size, size)), colour);
        last = Some(p);
    }
    painter.add(Shape::mesh(mesh));
}

fn node_colour(node: Option<&NodeInfo>) -> Color32 {
    if node.is_some_and(|n| n.lrs) { LRS_NODE } else { PLAIN_NODE }
}

pub fn draw_overlays(painter: &Painter, tf: &ScreenFromWorld, data: &OverlayData<'_>, settings: &OverlaySettings) {
    let Some(window) = data.windows.get(data.k) else { return };
    if settings.links {
        let clip = painter.clip_rect();
        for log in &window.comms {
            let a = tf.pos(log.from);
            for link in &log.links {
                let b = tf.pos(link.to);
                if link.heard {
                    if let Some(ends) = clip_segment(a, b, clip) {
                        painter.line_segment(ends, Stroke::new(1.5, HEARD.gamma_multiply(0.8)));
                    }
                } else {
                    painter.extend(link_dashes(a, b, clip, Stroke::new(1.5, NOT_HEARD.gamma_multiply(0.8))));
                }
            }
        }
    }
    if settings.trails && settings.trail_windows > 0 {
        let first = data.k.saturating_sub(settings.trail_windows);
        for node in 0..window.positions.len() {
            let colour = node_colour(data.nodes.get(node)).gamma_multiply(0.6);
            let mut run: Vec<Pos2> = Vec::new();
            let mut last: Option<[f64; 2]> = None;
            let shown = data.windows.get(first..=data.k).unwrap_or_default();
            for (i, w) in shown.iter().enumerate() {
                match w.positions.get(node).copied().flatten() {
                    Some(p) if last.is_none_or(|l| (p.xy[0] - l[0]).hypot(p.xy[1] - l[1]) <= data.max_step_m) => {
                        let at = tf.pos(p.xy);
                        // The shown window's point always: the trail ends at the marker.
                        if i + 1 == shown.len() || run.last().is_none_or(|l| l.distance(at) >= TRAIL_STEP_PX) {
                            run.push(at);
                        }
                        last = Some(p.xy);
                    }
                    other => {
                        if run.len() > 1 {
                            painter.add(Shape::line(std::mem::take(&mut run), Stroke::new(2.0, colour)));
                        }
                        run.clear();
                        last = other.map(|p| p.xy);
                        if let Some(p) = other {
                            run.push(tf.pos(p.xy));
                        }
                    }
                }
            }
            if run.len() > 1 {
                painter.add(Shape::line(run, Stroke::new(2.0, colour)));
            }
        }
    }
    if settings.scans {
        for log in &window.lrs {
            let Some(pose) = log.scans.get(log.scans.len() / 2) else { continue };
            let Some(scan) = data.scans.get(pose.scan) else { continue };
            dots(painter, &hit_points(scan, pose.xy, pose.yaw_rad, &data.lrs, tf), SCAN_HIT, 3.0);
        }
    }
    if settings.placements {
        for p in data.placements {
            let Some(scan) = data.scans.get(p.scan) else { continue };
            dots(painter, &hit_points(scan, p.xy, p.yaw_rad, &data.lrs, tf), PLACED, 3.0);
            let at = tf.pos(p.xy);
            painter.circle_stroke(at, 5.0, Stroke::new(1.5, PLACED));
        }
    }
    if settings.nodes {
        for (node, pos) in window.positions.iter().enumerate() {
            let Some(pos) = pos else { continue };
            let info = data.nodes.get(node);
            let colour = node_colour(info);
            let at = tf.pos(pos.xy);
            if !tf.rect.expand(20.0).contains(at) {
                continue;
            }
            let fill = if pos.indoor { Color32::WHITE } else { colour };
            // A marker is its outline's colour with its fill over it, filled shapes only: ten
            // triangles a square and two a disc, where a stroked outline is a hundred or more.
            // Two only for a disc egui takes from its pre-drawn ones (radius up to 8 px, used
            // for a disc of up to 8 / 2^¼ = 6.7 px): a disc of 8 px was about a hundred. A
            // scanner's square and a disc are both 13 px across with a 2.5 px edge.
            if info.is_some_and(|n| n.lrs) {
                painter.rect_filled(Rect::from_center_size(at, vec2(13.5, 13.5)), 0.0, colour);
                painter.rect_filled(Rect::from_center_size(at, vec2(8.5, 8.5)), 0.0, fill);
            } else {
                painter.circle_filled(at, 6.5, colour);
                painter.circle_filled(at, 4.0, fill);
            }
            if settings.labels
                && let Some(n) = info
            {
                painter.text(
                    at + vec2(8.0, -8.0),
                    egui::Align2::LEFT_BOTTOM,
                    &n.name,
                    egui::FontId::proportional(12.0),
                    Color32::from_gray(20),
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCREEN: Rect = Rect { min: Pos2::new(0.0, 0.0), max: Pos2::new(1280.0, 800.0) };

    #[test]
    fn a_segment_is_cut_at_the_edges_it_crosses() {
        let inside = [Pos2::new(10.0, 10.0), Pos2::new(500.0, 300.0)];
        assert_eq!(clip_segment(inside[0], inside[1], SCREEN), Some(inside));
        let [s, e] = clip_segment(Pos2::new(-100.0, 400.0), Pos2::new(1380.0, 400.0), SCREEN).unwrap();
        assert!((s.x - 0.0).abs() < 1e-3 && (e.x - 1280.0).abs() < 1e-3 && s.y == 400.0 && e.y == 400.0);
        let [s, e] = clip_segment(Pos2::new(640.0, 400.0), Pos2::new(640.0, -4e9), SCREEN).unwrap();
        assert!(s == Pos2::new(640.0, 400.0) && (e.y - 0.0).abs() < 1.0 && e.x == 640.0, "{e:?}");
        // Beside the screen, or past one of its corners.
        assert_eq!(clip_segment(Pos2::new(-10.0, 0.0), Pos2::new(-10.0, 800.0), SCREEN), None);
        assert_eq!(clip_segment(Pos2::new(1200.0, -100.0), Pos2::new(1400.0, 100.0), SCREEN), None);
        assert_eq!(clip_segment(Pos2::new(10.0, 10.0), Pos2::new(f32::INFINITY, 10.0), SCREEN), None);
        assert_eq!(clip_segment(Pos2::new(f32::NAN, 10.0), Pos2::new(10.0, 10.0), SCREEN), None);
    }

    #[test]
    fn a_link_to_a_node_far_off_the_site_is_dashed_only_on_screen() {
        let stroke = Stroke::new(1.5, NOT_HEARD);
        // 10⁹ px long (a node 2.5·10⁵ km away at 4 px/m): about one dash per 10 px of screen.
        let far = link_dashes(Pos2::new(640.0, 400.0), Pos2::new(1e9, 400.0), SCREEN, stroke);
        assert!((60..=70).contains(&far.len()), "{} dashes", far.len());
        // A link across the screen: the dashes that are drawn are the same wherever it ends.
        let (a, b) = (Pos2::new(100.0, 300.0), Pos2::new(1000.0, 300.0));
        let whole = link_dashes(a, b, Rect::EVERYTHING, stroke);
        let cut = link_dashes(a, b, Rect::from_min_max(Pos2::new(503.0, 0.0), Pos2::new(1280.0, 800.0)), stroke);
        assert_eq!(whole.len(), 90);
        let ends = |s: &Shape| match s {
            Shape::LineSegment { points, .. } => points[0].x,
            other => panic!("{other:?}"),
        };
        let starts: Vec<f32> = whole.iter().map(ends).filter(|&x| x >= 490.0).collect();
        let cut_starts: Vec<f32> = cut.iter().map(ends).collect();
        assert_eq!(cut_starts.len(), starts.len());
        for (x, y) in starts.iter().zip(&cut_starts) {
            assert!((x - y).abs() < 1e-3, "{x} against {y}");
        }
    }
}
