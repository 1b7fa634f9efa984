//! Windowing (Sections III-B and III-C): raw measurements → per-window logs P_i^k, C_i^k, L_i^k.
//!
//! The timeline is cut into windows of length Δt. For every window k and node i:
//! - P_i^k is the mean of the node's positions inside the window, or, when it has none, the
//!   position interpolated between the neighbouring fixes if they are at most `max_gap_s`
//!   apart ("we may fill the gap by interpolation"); otherwise "unknown". Indoor PDR positions
//!   are first straightened into lines ([`super::pdr`]) and outdoor GPS fixes smoothed
//!   ([`super::smooth`]).
//! - C_i^k lists every node j whose P_j^k lies within R_C of P_i^k, marked heard if j
//!   received a beacon that i transmitted in window k. Communication is outdoor-only: the
//!   paper skips it indoors, where propagation is too complex.
//! - L_i^k holds the node's scans taken in the window, each placed at the node's position at
//!   the scan's own time (or the pose the log carries); scans tilted beyond the limit
//!   (Fig. 2(b): the scanner sees the floor) are discarded.

use super::pdr::{self, PdrLine, PdrParams, TrackPoint};
use super::smooth::{SmoothParams, smooth_outdoor};
use crate::drill::{Drill, NodeId};
use crate::num::Num;
use std::collections::{BTreeMap, BTreeSet};

/// Drills longer than this many windows are refused rather than allocated.
pub const MAX_WINDOWS: usize = 2_000_000;

/// Every window keeps a position slot per node, so windows × nodes is bounded too (an hour of
/// 1 s windows for 60 nodes is 216 000): a drill of many nodes stretched over weeks by one log
/// with a wrong clock is refused rather than allocated.
pub const MAX_NODE_WINDOWS: usize = 4_000_000;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowParams {
    pub window_s: f64,
    pub radio_range_m: f64,
    pub max_tilt_rad: f64,
    /// The longest gap between two fixes that is filled by interpolation.
    pub max_gap_s: f64,
    pub gps_sigma_m: f64,
    pub pdr: PdrParams,
    pub smooth: SmoothParams,
}

impl WindowParams {
    pub fn for_drill(drill: &Drill) -> WindowParams {
        let c = &drill.config;
        WindowParams {
            window_s: c.window_s,
            radio_range_m: c.radio_range_m,
            max_tilt_rad: c.lrs_max_tilt_deg.to_radians(),
            max_gap_s: 5.0f64.max(2.0 * c.window_s),
            gps_sigma_m: c.gps_sigma_m,
            pdr: PdrParams::new(c.pdr_sigma_m),
            smooth: SmoothParams { half_window_s: 4.0, max_gap_s: 5.0f64.max(2.0 * c.window_s) },
        }
    }
}

/// P_i^k.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionLog {
    pub xy: [f64; 2],
    pub indoor: bool,
    /// The position error σ: σ_g outdoors, the PDR line's σ indoors.
    pub sigma_m: f64,
    pub interpolated: bool,
}

/// One neighbour in C_i^k.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link {
    pub receiver: NodeId,
    pub to: [f64; 2],
    pub heard: bool,
    pub distance_m: f64,
}

/// C_i^k.
#[derive(Clone, Debug, PartialEq)]
pub struct CommLog {
    pub sender: NodeId,
    pub from: [f64; 2],
    pub links: Vec<Link>,
}

/// One scan of L_i^k, placed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScanPose {
    /// Index into [`Drill::scans`].
    pub scan: usize,
    pub xy: [f64; 2],
    pub yaw_rad: f64,
    pub indoor: bool,
    pub sigma_m: f64,
}

/// L_i^k.
#[derive(Clone, Debug, PartialEq)]
pub struct LrsLog {
    pub node: NodeId,
    pub scans: Vec<ScanPose>,
}

/// The logs of one time window.
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    pub k: usize,
    pub t0_s: f64,
    pub t1_s: f64,
    /// P_i^k by node; `None` is "unknown".
    pub positions: Vec<Option<PositionLog>>,
    pub comms: Vec<CommLog>,
    pub lrs: Vec<LrsLog>,
}

/// What windowing dropped, for the user.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WindowStats {
    pub scans_tilted: usize,
    pub scans_without_position: usize,
    pub positions_interpolated: usize,
    pub receptions_out_of_range: usize,
}

/// All windows of a drill, with the per-node tracks they were made from.
#[derive(Clone, Debug, PartialEq)]
pub struct Windows {
    pub params: WindowParams,
    pub windows: Vec<Window>,
    pub tracks: Vec<Vec<TrackPoint>>,
    pub pdr_lines: Vec<Vec<PdrLine>>,
    pub stats: WindowStats,
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WindowError {
    #[error("the window length must be a positive number of seconds, got {}", Num(*.0))]
    BadWindow(f64),
    #[error(
        "the drill lasts {:.0} s, {:.0} windows of {} s (window_s); at most {max} are supported (a longer \
         window_s, or is the clock of one log wrong?)",
        Num(*.duration_s),
        Num(*.windows),
        Num(*.window_s)
    )]
    TooLong { duration_s: f64, window_s: f64, windows: f64, max: usize },
    #[error(
        "the drill lasts {:.0} s, {windows} windows of {} s (window_s) for each of its {nodes} nodes; at most {max} \
         node-windows are supported (is the clock of one log wrong, or would a longer window_s do?)",
        Num(*.duration_s),
        Num(*.window_s)
    )]
    TooManyNodes { duration_s: f64, window_s: f64, windows: usize, nodes: usize, max: usize },
}

/// Builds the per-node tracks: fixes sorted by time, indoor runs straightened into lines.
fn tracks(drill: &Drill, params: &WindowParams) -> (Vec<Vec<TrackPoint>>, Vec<Vec<PdrLine>>) {
    let mut tracks: Vec<Vec<TrackPoint>> = vec![Vec::new(); drill.nodes.len()];
    for f in &drill.fixes {
        if let Some(t) = tracks.get_mut(f.node as usize) {
            let xy = f.xy.filter(|p| p[0].is_finite() && p[1].is_finite());
            t.push(TrackPoint { t_s: f.t_s, xy, indoor: f.indoor, sigma_m: params.gps_sigma_m });
        }
    }
    let mut lines = Vec::with_capacity(tracks.len());
    for t in &mut tracks {
        t.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        smooth_outdoor(t, &params.smooth);
        lines.push(pdr::approximate_track(t, &params.pdr));
    }
    (tracks, lines)
}

/// The node's position at time t: a fix at t, or interpolated between fixes at most
/// `max_gap_s` apart with no "unknown" between them, or the nearest fix within `tol_s`.
pub fn position_at(track: &[TrackPoint], t: f64, max_gap_s: f64, tol_s: f64) -> Option<PositionLog> {
    let i = track.partition_point(|p| p.t_s < t);
    let next = track.get(i);
    let prev = i.checked_sub(1).and_then(|j| track.get(j));
    let log = |p: &TrackPoint, interpolated| {
        p.xy.map(|xy| PositionLog { xy, indoor: p.indoor, sigma_m: p.sigma_m, interpolated })
    };
    if let Some(n) = next
        && n.t_s == t
    {
        return log(n, false);
    }
    match (prev, next) {
        (Some(a), Some(b)) => match (a.xy, b.xy) {
            (Some(pa), Some(pb)) if b.t_s - a.t_s <= max_gap_s => {
                let s = if b.t_s > a.t_s { (t - a.t_s) / (b.t_s - a.t_s) } else { 0.0 };
                let near = if s < 0.5 { a } else { b };
                Some(PositionLog {
                    xy: [pa[0] + s * (pb[0] - pa[0]), pa[1] + s * (pb[1] - pa[1])],
                    indoor: if a.indoor == b.indoor { a.indoor } else { near.indoor },
                    sigma_m: a.sigma_m.max(b.sigma_m),
                    interpolated: true,
                })
            }
            _ => {
                let near = if t - a.t_s <= b.t_s - t { a } else { b };
                if (near.t_s - t).abs() <= tol_s { log(near, true) } else { None }
            }
        },
        (Some(p), None) | (None, Some(p)) if (p.t_s - t).abs() <= tol_s => log(p, true),
        _ => None,
    }
}

fn window_position(track: &[TrackPoint], t0: f64, t1: f64, params: &WindowParams) -> Option<PositionLog> {
    let lo = track.partition_point(|p| p.t_s < t0);
    let hi = track.partition_point(|p| p.t_s < t1);
    let inside = &track[lo..hi];
    let known: Vec<&TrackPoint> = inside.iter().filter(|p| p.xy.is_some()).collect();
    if !known.is_empty() {
        let n = known.len() as f64;
        let (mut x, mut y, mut indoor, mut sigma) = (0.0, 0.0, 0usize, 0f64);
        for p in &known {
            if let Some(xy) = p.xy {
                x += xy[0];
                y += xy[1];
            }
            indoor += p.indoor as usize;
            sigma = sigma.max(p.sigma_m);
        }
        return Some(PositionLog {
            xy: [x / n, y / n],
            indoor: 2 * indoor > known.len(),
            sigma_m: sigma,
            interpolated: false,
        });
    }
    if !inside.is_empty() {
        return None; // the node reported "unknown" in this window
    }
    position_at(track, 0.5 * (t0 + t1), params.max_gap_s, 0.0)
}

/// Cuts a drill into windows.
pub fn build_windows(drill: &Drill, params: &WindowParams) -> Result<Windows, WindowError> {
    let dt = params.window_s;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(WindowError::BadWindow(dt));
    }
    let duration = drill.duration_s().max(0.0);
    let n = (duration / dt).floor() + 1.0;
    if n.is_nan() || n > MAX_WINDOWS as f64 {
        return Err(WindowError::TooLong { duration_s: duration, window_s: dt, windows: n, max: MAX_WINDOWS });
    }
    let n = n as usize;
    if n.saturating_mul(drill.nodes.len()) > MAX_NODE_WINDOWS {
        return Err(WindowError::TooManyNodes {
            duration_s: duration,
            window_s: dt,
            windows: n,
            nodes: drill.nodes.len(),
            max: MAX_NODE_WINDOWS,
        });
    }
    let window_of = |t: f64| -> Option<usize> {
        if t.is_finite() && t >= 0.0 { Some(((t / dt) as usize).min(n - 1)) } else { None }
    };
    let (tracks, pdr_lines) = tracks(drill, params);
    let mut stats = WindowStats::default();
    let mut windows: Vec<Window> = (0..n)
        .map(|k| {
            let (t0, t1) = (k as f64 * dt, (k + 1) as f64 * dt);
            let positions: Vec<Option<PositionLog>> =
                tracks.iter().map(|t| window_position(t, t0, t1, params)).collect();
            stats.positions_interpolated += positions.iter().flatten().filter(|p| p.interpolated).count();
            Window { k, t0_s: t0, t1_s: t1, positions, comms: Vec::new(), lrs: Vec::new() }
        })
        .collect();

    // Beacons: a reception belongs to the window of the transmission it decodes.
    let mut tx_window: BTreeMap<(NodeId, u32), usize> = BTreeMap::new();
    let mut senders: Vec<BTreeSet<NodeId>> = vec![BTreeSet::new(); n];
    let mut heard: Vec<BTreeSet<(NodeId, NodeId)>> = vec![BTreeSet::new(); n];
    for b in drill.beacons.iter().filter(|b| b.receiver.is_none()) {
        if let Some(k) = window_of(b.t_s()) {
            tx_window.entry((b.sender, b.seq)).or_insert(k);
            senders[k].insert(b.sender);
        }
    }
    for b in &drill.beacons {
        if let Some(r) = b.receiver {
            let k = tx_window.get(&(b.sender, b.seq)).copied().or_else(|| window_of(b.t_s()));
            if let Some(k) = k {
                senders[k].insert(b.sender);
                heard[k].insert((b.sender, r));
            }
        }
    }
    for (k, w) in windows.iter_mut().enumerate() {
        for &i in &senders[k] {
            let Some(Some(pi)) = w.positions.get(i as usize) else { continue };
            if pi.indoor {
                continue;
            }
            let mut links = Vec::new();
            for (j, pj) in w.positions.iter().enumerate() {
                let Some(pj) = pj else { continue };
                if j == i as usize || pj.indoor {
                    continue;
                }
                let d = ((pi.xy[0] - pj.xy[0]).powi(2) + (pi.xy[1] - pj.xy[1]).powi(2)).sqrt();
                let was_heard = heard[k].contains(&(i, j as NodeId));
                if d <= params.radio_range_m {
                    links.push(Link { receiver: j as NodeId, to: pj.xy, heard: was_heard, distance_m: d });
                } else if was_heard {
                    stats.receptions_out_of_range += 1;
                }
            }
            if !links.is_empty() {
                w.comms.push(CommLog { sender: i, from: pi.xy, links });
            }
        }
    }

    // Scans.
    let mut per_window: Vec<BTreeMap<NodeId, Vec<ScanPose>>> = vec![BTreeMap::new(); n];
    for (index, s) in drill.scans.iter().enumerate() {
        let Some(k) = window_of(s.t_s) else { continue };
        if (s.pitch_rad as f64).abs() > params.max_tilt_rad || (s.roll_rad as f64).abs() > params.max_tilt_rad {
            stats.scans_tilted += 1;
            continue;
        }
        let Some(track) = tracks.get(s.node as usize) else { continue };
        let at = position_at(track, s.t_s, params.max_gap_s, dt);
        let pose = match (s.xy, at) {
            (Some(xy), at) => Some((xy, at.is_none_or(|p| p.indoor), at.map_or(params.pdr.sigma_m, |p| p.sigma_m))),
            (None, Some(p)) => Some((p.xy, p.indoor, p.sigma_m)),
            (None, None) => None,
        };
        match pose {
            Some((xy, indoor, sigma_m)) if xy[0].is_finite() && xy[1].is_finite() && s.yaw_rad.is_finite() => {
                per_window[k].entry(s.node).or_default().push(ScanPose {
                    scan: index,
                    xy,
                    yaw_rad: s.yaw_rad,
                    indoor,
                    sigma_m,
                });
            }
            _ => stats.scans_without_position += 1,
        }
    }
    for (w, scans) in windows.iter_mut().zip(per_window) {
        w.lrs = scans.into_iter().map(|(node, scans)| LrsLog { node, scans }).collect();
    }
    Ok(Windows { params: *params, windows, tracks, pdr_lines, stats })
}
