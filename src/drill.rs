//! The raw measurements of one drill, in the drill's local metric frame.
//!
//! This is what the importers produce (paper Section III-B: position, neighbour and wall
//! measurements of every mobile node) and what the engine's windowing consumes. Positions are
//! metres in a local east-north frame (x east, y north, angles counter-clockwise from +x, as
//! ROS REP 103); a drill recorded in WGS84 is projected into that frame on import and keeps its
//! origin in [`Frame::Wgs84`].

use serde::{Deserialize, Serialize};

pub mod ranges;
pub use ranges::Ranges;

/// Index of a node in [`Drill::nodes`].
pub type NodeId = u16;

/// An axis-aligned rectangle in the drill frame, in metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    pub min_x: f64,
    pub min_y: f64,
    pub max_x: f64,
    pub max_y: f64,
}

/// `[min_x, min_y, max_x, max_y]`, as drill.json writes bounds, each number as a message
/// shows it (`1e308`, not 309 digits).
impl std::fmt::Display for Bounds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use crate::num::Num;
        write!(f, "[{}, {}, {}, {}]", Num(self.min_x), Num(self.min_y), Num(self.max_x), Num(self.max_y))
    }
}

impl Bounds {
    pub fn width_m(&self) -> f64 {
        self.max_x - self.min_x
    }

    pub fn height_m(&self) -> f64 {
        self.max_y - self.min_y
    }

    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.min_x && x <= self.max_x && y >= self.min_y && y <= self.max_y
    }

    /// The smallest bounds holding every point, or `None` for no points.
    pub fn around(points: impl IntoIterator<Item = [f64; 2]>) -> Option<Bounds> {
        let mut b: Option<Bounds> = None;
        for [x, y] in points {
            if !x.is_finite() || !y.is_finite() {
                continue;
            }
            let nb = b.get_or_insert(Bounds { min_x: x, min_y: y, max_x: x, max_y: y });
            nb.min_x = nb.min_x.min(x);
            nb.min_y = nb.min_y.min(y);
            nb.max_x = nb.max_x.max(x);
            nb.max_y = nb.max_y.max(y);
        }
        b
    }

    pub fn expanded(&self, margin_m: f64) -> Bounds {
        Bounds {
            min_x: self.min_x - margin_m,
            min_y: self.min_y - margin_m,
            max_x: self.max_x + margin_m,
            max_y: self.max_y + margin_m,
        }
    }
}

/// The coordinate frame the drill was recorded in.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum Frame {
    /// Metres, x east, y north.
    #[default]
    Local,
    /// Latitude/longitude projected into a local east-north frame with this origin (degrees).
    Wgs84 { lat_deg: f64, lon_deg: f64 },
}

/// The drill's parameters (the manifest `drill.json` without its file lists).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DrillConfig {
    pub name: String,
    pub frame: Frame,
    /// Δt of Section III-C.
    pub window_s: f64,
    /// R_C of Section III-A.
    pub radio_range_m: f64,
    /// R_L of Section III-C: ranges are cut here.
    pub lrs_max_range_m: f64,
    /// Scans tilted more than this (pitch or roll) are discarded (Fig. 2(b)).
    pub lrs_max_tilt_deg: f64,
    /// The scanner's own reach: a range at or beyond it means "no return".
    pub lrs_reach_m: f64,
    /// σ_g of Section IV-A.
    pub gps_sigma_m: f64,
    /// σ of the PDR error after correction (Section VI-A).
    pub pdr_sigma_m: f64,
    /// S, the cell side.
    pub cell_m: f64,
    /// The mapped area; `None` means "from the data plus a margin".
    pub bounds: Option<Bounds>,
    /// Wall-clock time of t = 0 as seconds since the Unix epoch (UTC), if known.
    pub start_unix_s: Option<f64>,
}

impl Default for DrillConfig {
    fn default() -> Self {
        DrillConfig {
            name: String::new(),
            frame: Frame::Local,
            window_s: 1.0,
            radio_range_m: 50.0,
            lrs_max_range_m: 10.0,
            lrs_max_tilt_deg: 10.0,
            lrs_reach_m: 30.0,
            gps_sigma_m: 3f64.sqrt(),
            pdr_sigma_m: 0.2,
            cell_m: 1.0,
            bounds: None,
            start_unix_s: None,
        }
    }
}

/// One member of the team.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct NodeInfo {
    /// The id used in the files (`n01`).
    pub name: String,
    /// Carries a laser range scanner (and so does PDR indoors).
    pub lrs: bool,
}

/// A position measurement: GPS outdoors, PDR indoors, or "unknown" (`xy` is `None`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PositionFix {
    pub t_s: f64,
    pub node: NodeId,
    pub xy: Option<[f64; 2]>,
    pub indoor: bool,
}

/// A beacon transmission (`receiver` is `None`) or its reception by `receiver`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BeaconEvent {
    /// Milliseconds since the drill start (integer so that events sort and compare exactly).
    pub t_ms: i64,
    pub sender: NodeId,
    pub seq: u32,
    pub receiver: Option<NodeId>,
}

impl BeaconEvent {
    pub fn t_s(&self) -> f64 {
        self.t_ms as f64 / 1000.0
    }
}

/// One sweep of a laser range scanner. Beam `j` points at `yaw + angle_min + j * angle_step`
/// in the drill frame; a range of 0, a negative range or one at or beyond the scanner's reach
/// means no return.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scan {
    pub t_s: f64,
    pub node: NodeId,
    pub yaw_rad: f64,
    pub pitch_rad: f32,
    pub roll_rad: f32,
    pub angle_min_rad: f64,
    pub angle_step_rad: f64,
    /// Ranges in metres, packed ([`Ranges`]).
    pub ranges_m: Ranges,
    /// Where the scan was taken, when the log says so itself (CARMEN logs carry the pose in
    /// every line). `None`: the node's position at `t_s`.
    pub xy: Option<[f64; 2]>,
}

/// The ground truth of a simulated or surveyed site (`truth.geojson`).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Truth {
    pub obstacles: Vec<Polygon>,
    /// Paths that responders can walk, for the path recognition rate.
    pub paths: Vec<Vec<[f64; 2]>>,
}

/// A polygon with holes (holes are movable area inside an obstacle).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Polygon {
    pub exterior: Vec<[f64; 2]>,
    pub holes: Vec<Vec<[f64; 2]>>,
}

impl Polygon {
    /// Even-odd point-in-polygon test over the exterior and the holes.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        ring_contains(&self.exterior, x, y) && !self.holes.iter().any(|h| ring_contains(h, x, y))
    }
}

fn ring_contains(ring: &[[f64; 2]], x: f64, y: f64) -> bool {
    let mut inside = false;
    let n = ring.len();
    if n < 3 {
        return false;
    }
    let mut j = n - 1;
    for i in 0..n {
        if edge_crossing(ring[i], ring[j], y).is_some_and(|c| x < c) {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Where the ring edge from `a` to `b` crosses the line at height `y`, if it straddles it (one end
/// above `y`, the other at or below): the even-odd test's crossing, shared by everything that
/// must agree with [`Polygon::contains`] bit for bit.
pub(crate) fn edge_crossing(a: [f64; 2], b: [f64; 2], y: f64) -> Option<f64> {
    let ([xi, yi], [xj, yj]) = (a, b);
    ((yi > y) != (yj > y)).then(|| (xj - xi) * (y - yi) / (yj - yi) + xi)
}

impl Truth {
    pub fn is_obstacle(&self, x: f64, y: f64) -> bool {
        self.obstacles.iter().any(|p| p.contains(x, y))
    }
}

/// Everything recorded in one drill. Measurements are sorted by time (fixes and scans by
/// `t_s`, beacons by `t_ms`); [`Drill::sort`] restores that after edits.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Drill {
    pub config: DrillConfig,
    pub nodes: Vec<NodeInfo>,
    pub fixes: Vec<PositionFix>,
    pub beacons: Vec<BeaconEvent>,
    pub scans: Vec<Scan>,
    pub truth: Option<Truth>,
}

impl Drill {
    /// Sorts every measurement list by time (stable, so equal times keep file order).
    pub fn sort(&mut self) {
        self.fixes.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        self.beacons.sort_by_key(|b| b.t_ms);
        self.scans.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    }

    /// The node with this file id.
    pub fn node_id(&self, name: &str) -> Option<NodeId> {
        self.nodes.iter().position(|n| n.name == name).map(|i| i as NodeId)
    }

    /// The name of node `id`, or `?` for an id the drill does not list.
    pub fn node_name(&self, id: NodeId) -> &str {
        self.nodes.get(usize::from(id)).map_or("?", |n| n.name.as_str())
    }

    /// What ends the drill: its latest measurement, said for a person ("a position fix of n01
    /// at t = 1e9 s"), so that a drill too long to fuse names the row to look at.
    pub fn last_measurement(&self) -> Option<String> {
        let f = self.fixes.last().map(|f| (f.t_s, "a position fix", f.node));
        let b = self.beacons.last().map(|b| (b.t_s(), "a beacon", b.sender));
        let s = self.scans.last().map(|s| (s.t_s, "a scan", s.node));
        let (t, what, node) = [f, b, s].into_iter().flatten().max_by(|x, y| x.0.total_cmp(&y.0))?;
        Some(format!("{what} of {} at t = {} s", self.node_name(node), crate::num::Num(t)))
    }

    /// The two positions farthest apart along the longer axis of the positions' extent, said
    /// for a person ("x from 0 m, a position fix of n01 at t = 0 s, to 6355508 m, a position fix
    /// of n05 at t = 12 s"): what to look at when that extent is too large a site.
    pub fn extent_ends(&self) -> Option<String> {
        let fixes = self.fixes.iter().filter_map(|f| f.xy.map(|p| (p, "a position fix", f.node, f.t_s)));
        let scans = self.scans.iter().filter_map(|s| s.xy.map(|p| (p, "a scan", s.node, s.t_s)));
        let all: Vec<_> = fixes.chain(scans).filter(|(p, ..)| p[0].is_finite() && p[1].is_finite()).collect();
        let ends = |axis: usize| {
            let lo = all.iter().min_by(|a, b| a.0[axis].total_cmp(&b.0[axis]))?;
            let hi = all.iter().max_by(|a, b| a.0[axis].total_cmp(&b.0[axis]))?;
            Some((hi.0[axis] - lo.0[axis], lo, hi))
        };
        let (x, y) = (ends(0)?, ends(1)?);
        let (axis, (_, lo, hi)) = if x.0 >= y.0 { (0, x) } else { (1, y) };
        let say = |e: &([f64; 2], &str, NodeId, f64)| {
            format!(
                "{} m, {} of {} at t = {} s",
                crate::num::Num(e.0[axis]),
                e.1,
                self.node_name(e.2),
                crate::num::Num(e.3)
            )
        };
        Some(format!("{} from {}, to {}", ["x", "y"][axis], say(lo), say(hi)))
    }

    /// Time of the last measurement, in seconds since the drill start.
    pub fn duration_s(&self) -> f64 {
        let f = self.fixes.last().map_or(0.0, |f| f.t_s);
        let b = self.beacons.last().map_or(0.0, |b| b.t_s());
        let s = self.scans.last().map_or(0.0, |s| s.t_s);
        f.max(b).max(s)
    }

    /// Every position the drill holds: its fixes' and its scans' own poses (a "no fix" row and
    /// a scan placed by its node's fixes hold none).
    pub fn positions(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        self.fixes.iter().filter_map(|f| f.xy).chain(self.scans.iter().filter_map(|s| s.xy))
    }

    /// The configured bounds, or the extent of the positions plus a margin of R_L + 3σ_g. The
    /// truth does not move them (the map is of what the team logged, and the score of the
    /// cells in it); only a drill without a position takes the truth's extent.
    pub fn bounds(&self) -> Bounds {
        if let Some(b) = self.config.bounds {
            return b;
        }
        let margin = self.config.lrs_max_range_m + 3.0 * self.config.gps_sigma_m;
        let pts = self.positions();
        let truth_pts = self.truth.iter().flat_map(|t| {
            t.obstacles.iter().flat_map(|p| p.exterior.iter().copied()).chain(t.paths.iter().flatten().copied())
        });
        Bounds::around(pts)
            .or_else(|| Bounds::around(truth_pts))
            .unwrap_or(Bounds { min_x: 0.0, min_y: 0.0, max_x: 1.0, max_y: 1.0 })
            .expanded(margin)
    }
}
