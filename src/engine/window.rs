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

impl LrsLog {
    /// The log's middle scan: the one the weight filter and the placement search score.
    pub fn middle(&self) -> Option<&ScanPose> {
        self.scans.get(self.scans.len() / 2)
    }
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
         window_s, or is the clock of one log wrong? The drill ends with {last})",
        Num(*.duration_s),
        Num(*.windows),
        Num(*.window_s)
    )]
    TooLong { duration_s: f64, window_s: f64, windows: f64, max: usize, last: String },
    #[error(
        "the drill lasts {:.0} s, {windows} windows of {} s (window_s) for each of its {nodes} nodes; at most {max} \
         node-windows are supported (is the clock of one log wrong, or would a longer window_s do? The drill ends \
         with {last})",
        Num(*.duration_s),
        Num(*.window_s)
    )]
    TooManyNodes { duration_s: f64, window_s: f64, windows: usize, nodes: usize, max: usize, last: String },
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

/// The window of a time: the k with k·Δt ≤ t < (k+1)·Δt, the bounds the windows' fixes are
/// taken within, computed as they are (`t / Δt` alone can round across a bound: 1.7 / 0.1 rounds
/// to 17 while 17 × 0.1 is 1.7000000000000002, past 1.7; 4.3 / 0.1 to 42.99999999999999 while
/// 43 × 0.1 is 4.3). None before 0 and for times that are not finite.
pub fn window_index(t: f64, dt: f64) -> Option<usize> {
    if !(t.is_finite() && t >= 0.0) {
        return None;
    }
    Some(window_floor(t, dt) as usize)
}

/// How many windows a drill of `duration_s` is cut into: up to the one that holds its end, by
/// the bounds of [`window_index`]. A float, so that a count too large for the caps (or not a
/// number) is seen before it becomes a `usize`.
pub fn window_count(duration_s: f64, dt: f64) -> f64 {
    window_floor(duration_s.max(0.0), dt) + 1.0
}

/// [`window_index`] as a float, for t ≥ 0.
fn window_floor(t: f64, dt: f64) -> f64 {
    let mut k = (t / dt).floor();
    if k > 0.0 && k * dt > t {
        k -= 1.0;
    } else if (k + 1.0) * dt <= t {
        k += 1.0;
    }
    k
}

/// Cuts a drill into windows.
pub fn build_windows(drill: &Drill, params: &WindowParams) -> Result<Windows, WindowError> {
    let dt = params.window_s;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(WindowError::BadWindow(dt));
    }
    let duration = drill.duration_s().max(0.0);
    let n = window_count(duration, dt);
    if n.is_nan() || n > MAX_WINDOWS as f64 {
        return Err(WindowError::TooLong {
            duration_s: duration,
            window_s: dt,
            windows: n,
            max: MAX_WINDOWS,
            last: drill.last_measurement().unwrap_or_default(),
        });
    }
    let n = n as usize;
    if n.saturating_mul(drill.nodes.len()) > MAX_NODE_WINDOWS {
        return Err(WindowError::TooManyNodes {
            duration_s: duration,
            window_s: dt,
            windows: n,
            nodes: drill.nodes.len(),
            max: MAX_NODE_WINDOWS,
            last: drill.last_measurement().unwrap_or_default(),
        });
    }
    let window_of = |t: f64| window_index(t, dt).map(|k| k.min(n - 1));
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

    // Beacons: a reception belongs to the window of the transmission it decodes. A sender whose
    // sequence numbers start again (a device restarted) sends a number more than once: the
    // reception decodes the last of them sent by its own window (or, received before any, the
    // first).
    let mut tx_windows: BTreeMap<(NodeId, u32), Vec<usize>> = BTreeMap::new();
    let mut senders: Vec<BTreeSet<NodeId>> = vec![BTreeSet::new(); n];
    let mut heard: Vec<BTreeSet<(NodeId, NodeId)>> = vec![BTreeSet::new(); n];
    for b in drill.beacons.iter().filter(|b| b.receiver.is_none()) {
        if let Some(k) = window_of(b.t_s()) {
            tx_windows.entry((b.sender, b.seq)).or_default().push(k);
            senders[k].insert(b.sender);
        }
    }
    for sent in tx_windows.values_mut() {
        sent.sort_unstable();
    }
    let decoded = |sender: NodeId, seq: u32, received: Option<usize>| -> Option<usize> {
        let sent = tx_windows.get(&(sender, seq))?;
        let before = received.map_or(0, |kr| sent.partition_point(|&k| k <= kr));
        sent.get(before.saturating_sub(1)).copied()
    };
    for b in &drill.beacons {
        if let Some(r) = b.receiver {
            let own = window_of(b.t_s());
            let k = decoded(b.sender, b.seq, own).or(own);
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

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::drill::{BeaconEvent, DrillConfig, NodeInfo, PositionFix};

    #[test]
    fn a_time_is_in_the_window_whose_bounds_hold_it() {
        // The bounds as the windows' fixes are taken: k·Δt ≤ t < (k+1)·Δt. Times on and next to
        // every bound, and on a millisecond grid, for steps that are not binary fractions.
        for dt in [0.1, 0.2, 0.3, 0.7, 1.0 / 3.0, 1.0, 2.5, 10.0] {
            let mut times: Vec<f64> = (0..20_000).map(|i| i as f64 * 0.001).collect();
            for m in 0..2_000 {
                let bound = m as f64 * dt;
                times.extend([bound, bound.next_up(), bound.next_down(), (m as f64 / 10.0) * (10.0 * dt)]);
            }
            for t in times.into_iter().filter(|t| *t >= 0.0) {
                let k = window_index(t, dt).unwrap();
                assert!(k as f64 * dt <= t && t < (k + 1) as f64 * dt, "t = {t}, Δt = {dt}: window {k}");
            }
        }
        assert_eq!(window_index(1.7, 0.1), Some(16));
        assert_eq!(window_index(4.3, 0.1), Some(43));
        assert_eq!(window_index(-0.001, 1.0), None);
        assert_eq!(window_index(f64::NAN, 1.0), None);
        assert_eq!(window_index(f64::INFINITY, 1.0), None);
    }

    /// Two nodes 20 m apart, standing still with a fix every second for 400 s.
    fn two_nodes(beacons: Vec<BeaconEvent>) -> Drill {
        let fixes = (0..=400)
            .flat_map(|t| {
                (0..2u16).map(move |node| PositionFix {
                    t_s: t as f64,
                    node,
                    xy: Some([20.0 * node as f64, 0.0]),
                    indoor: false,
                })
            })
            .collect();
        let nodes = ["n01", "n02"].map(|name| NodeInfo { name: name.into(), lrs: false }).into();
        let mut drill = Drill { config: DrillConfig::default(), nodes, fixes, beacons, scans: Vec::new(), truth: None };
        drill.sort();
        drill
    }

    #[test]
    fn the_last_window_holds_the_drill_s_end() {
        // 4.3 / 0.1 rounds to 42.99999999999999, but 4.3 is in window 43, [4.3, 4.4); 1.7 / 0.1
        // rounds to 17, but 1.7 is in window 16 and no window 17 is needed.
        for (end_s, windows) in [(4.3, 44), (1.7, 17), (2.0, 21)] {
            let mut drill = two_nodes(Vec::new());
            drill.fixes.retain(|f| f.t_s < end_s);
            drill.fixes.push(PositionFix { t_s: end_s, node: 0, xy: Some([0.0, 0.0]), indoor: false });
            drill.config.window_s = 0.1;
            drill.sort();
            let params = WindowParams::for_drill(&drill);
            let w = build_windows(&drill, &params).unwrap();
            assert_eq!(w.windows.len(), windows, "end {end_s} s");
            let last = w.windows.last().unwrap();
            assert!(last.t0_s <= end_s && end_s < last.t1_s, "end {end_s} s in [{}, {})", last.t0_s, last.t1_s);
            assert!(last.positions[0].is_some(), "end {end_s} s: the fix at the end is in the last window");
        }
    }

    #[test]
    fn a_drill_too_long_to_fuse_names_what_ends_it() {
        // One fix of n02 at t = 10⁹ s, a clock 31 years off: refused before any window is made.
        let mut drill = two_nodes(Vec::new());
        drill.fixes.push(PositionFix { t_s: 1e9, node: 1, xy: Some([0.0, 0.0]), indoor: false });
        let e = build_windows(&drill, &WindowParams::for_drill(&drill)).unwrap_err();
        assert!(matches!(e, WindowError::TooLong { .. }), "{e}");
        assert!(e.to_string().ends_with("The drill ends with a position fix of n02 at t = 1000000000 s)"), "{e}");
    }

    #[test]
    fn a_reused_sequence_number_is_received_in_the_window_that_sent_it_last() {
        // n01 sends seq 5 at 10 s and, restarted, again at 300 s; n02 hears the second only.
        let tx = |t_ms, seq| BeaconEvent { t_ms, sender: 0, seq, receiver: None };
        let rx = |t_ms, seq| BeaconEvent { t_ms, sender: 0, seq, receiver: Some(1) };
        let drill = two_nodes(vec![tx(10_000, 5), tx(300_000, 5), rx(300_010, 5)]);
        let params = WindowParams::for_drill(&drill);
        let w = build_windows(&drill, &params).unwrap();
        let dt = params.window_s;
        let (k10, k300) = (window_index(10.0, dt).unwrap(), window_index(300.0, dt).unwrap());
        let heard = |k: usize| w.windows[k].comms.iter().flat_map(|c| &c.links).map(|l| l.heard).collect::<Vec<_>>();
        assert_eq!(heard(k10), [false], "the first seq 5 was not heard");
        assert_eq!(heard(k300), [true], "the second seq 5 was heard");
    }
}
