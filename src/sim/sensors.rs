//! Position and wall measurements (Section III-B): GPS outdoors, PDR indoors for LRS nodes,
//! "unknown" indoors for the others, and laser range scans.
//!
//! GPS (Section V-A: zero-mean Gaussian error with a standard deviation of 5 m): the error of
//! each axis is a first-order Gauss-Markov process plus white noise whose variances add up to
//! σ² (the configured `sigma_m` is the per-axis standard deviation, so the radial RMS error is
//! σ·√2). With `correlated_fraction` 0 (the default) it is the paper's white noise.
//!
//! PDR (Section VI-A: after matching with the LRS logs the error is zero-mean Gaussian with
//! σ = 0.2 m): a drift that grows linearly with the distance walked since the last reset
//! (entering a building, passing a path vertex, i.e. a corridor turn or junction, where the
//! LRS match pins the trace) plus white noise. The drift rate is calibrated per node so that
//! the error's per-axis standard deviation averaged over its indoor fixes is the configured σ.
//!
//! LRS (Hokuyo UTM-30LX): beams cast against the true walls from the true position, at the
//! walking direction plus body sway; the logged yaw adds the orientation sensor's error.
//! Ordinary scans wobble by about a degree, which changes ranges by less than 0.02 % and is
//! not applied; a tilted scan (Fig. 2(b)) reads the ground where its beam reaches it, at
//! h / (sin(pitch)·cos(beam angle)) along the beam, i.e. h / tan(pitch) horizontally for the
//! forward beam.

use super::Site;
use super::geometry::Stamps;
use super::mobility::Track;
use super::scenario::{LrsSpec, SensorSpec};
use crate::drill::{NodeId, PositionFix, Scan};
use crate::rng::Rng;

/// Gaussian draws that use both values of each Box-Muller pair (the scans need many).
#[derive(Debug, Default)]
struct Normals {
    spare: Option<f64>,
}

impl Normals {
    fn next(&mut self, rng: &mut Rng) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = 1.0 - rng.uniform();
        let u2 = rng.uniform();
        let r = (-2.0 * libm::log(u1)).sqrt();
        let (s, c) = libm::sincos(std::f64::consts::TAU * u2);
        self.spare = Some(r * s);
        r * c
    }
}

/// What one node carries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Kit {
    pub lrs: bool,
}

/// The position fixes of every node at the fix clock, sorted by time then node.
pub(crate) fn position_fixes(
    site: &Site,
    spec: &SensorSpec,
    tracks: &[Track],
    kits: &[Kit],
    duration_s: f64,
    gps_rngs: &mut [Rng],
    pdr_rngs: &mut [Rng],
) -> Vec<PositionFix> {
    let rate = spec.gps.rate_hz;
    let n_fix = (duration_s * rate + 1e-9).floor() as usize + 1;
    let times: Vec<f64> = (0..n_fix).map(|k| k as f64 / rate).collect();
    let per_node: Vec<Vec<PositionFix>> = tracks
        .iter()
        .enumerate()
        .map(|(i, track)| {
            let gps = gps_errors(spec, &times, &mut gps_rngs[i]);
            let pdr = kits[i].lrs.then(|| pdr_errors(site, spec, track, &times, &mut pdr_rngs[i]));
            times
                .iter()
                .enumerate()
                .map(|(k, &t_s)| {
                    let p = track.position_at(t_s);
                    let node = i as NodeId;
                    if !site.is_indoor(p) {
                        let e = gps[k];
                        PositionFix { t_s, node, xy: Some([p[0] + e[0], p[1] + e[1]]), indoor: false }
                    } else {
                        let xy = pdr.as_ref().and_then(|errs| errs[k]).map(|e| [p[0] + e[0], p[1] + e[1]]);
                        PositionFix { t_s, node, xy, indoor: true }
                    }
                })
                .collect()
        })
        .collect();
    let mut out = Vec::with_capacity(n_fix * tracks.len());
    for k in 0..n_fix {
        out.extend(per_node.iter().map(|fixes| fixes[k]));
    }
    out
}

/// GPS error at each fix time, drawn whether or not the node is outdoors so that the process
/// runs on through indoor stretches.
fn gps_errors(spec: &SensorSpec, times: &[f64], rng: &mut Rng) -> Vec<[f64; 2]> {
    let g = &spec.gps;
    let sigma_c = g.sigma_m * g.correlated_fraction.sqrt();
    let sigma_w = g.sigma_m * (1.0 - g.correlated_fraction).sqrt();
    let mut normals = Normals::default();
    let mut state = [sigma_c * normals.next(rng), sigma_c * normals.next(rng)];
    let mut last_t = times.first().copied().unwrap_or(0.0);
    times
        .iter()
        .map(|&t| {
            let a = libm::exp(-(t - last_t) / g.correlation_s);
            let kick = sigma_c * (1.0 - a * a).sqrt();
            last_t = t;
            for s in &mut state {
                *s = a * *s + kick * normals.next(rng);
            }
            [state[0] + sigma_w * normals.next(rng), state[1] + sigma_w * normals.next(rng)]
        })
        .collect()
}

/// PDR error at each fix time the node is indoors (`None` outdoors).
fn pdr_errors(site: &Site, spec: &SensorSpec, track: &Track, times: &[f64], rng: &mut Rng) -> Vec<Option<[f64; 2]>> {
    struct Raw {
        k: usize,
        since_m: f64,
        drift: [f64; 2],
        white: [f64; 2],
        heading_rad: f64,
    }
    let mut normals = Normals::default();
    let mut raw = Vec::new();
    let mut entry: Option<(usize, f64)> = None;
    let mut key = None;
    let mut drift = [0.0; 2];
    let mut reset_m = 0.0;
    for (k, &t) in times.iter().enumerate() {
        let (p, walked_m) = track.sample(t);
        if !site.is_indoor(p) {
            entry = None;
            continue;
        }
        let (entry_k, entry_m) = *entry.get_or_insert((k, walked_m));
        let vertex = track.last_vertex_before(t);
        let this_key = (entry_k, vertex.map(|v| v.0));
        if key != Some(this_key) {
            key = Some(this_key);
            drift = [normals.next(rng), normals.next(rng)];
            reset_m = entry_m.max(vertex.map_or(f64::NEG_INFINITY, |v| v.1));
        }
        let white = [normals.next(rng), normals.next(rng)];
        raw.push(Raw { k, since_m: (walked_m - reset_m).max(0.0), drift, white, heading_rad: track.heading_at(t) });
    }
    let sigma = spec.pdr.sigma_m;
    let mean_s2 =
        if raw.is_empty() { 0.0 } else { raw.iter().map(|r| r.since_m * r.since_m).sum::<f64>() / raw.len() as f64 };
    // κ² · mean(s²) is the drift's share of the variance; with no distance to drift over, the
    // white part takes all of it.
    let (kappa, sigma_w) = if mean_s2 > 1e-12 {
        let f = spec.pdr.drift_fraction;
        (sigma * (f / mean_s2).sqrt(), sigma * (1.0 - f).sqrt())
    } else {
        (0.0, sigma)
    };
    let mut out = vec![None; times.len()];
    for r in raw {
        let (s, c) = libm::sincos(r.heading_rad);
        // Along-track (step length) and cross-track (heading) parts of the drift.
        let (along, across) = (kappa * r.since_m * r.drift[0], kappa * r.since_m * r.drift[1]);
        out[r.k] = Some([along * c - across * s + sigma_w * r.white[0], along * s + across * c + sigma_w * r.white[1]]);
    }
    out
}

/// The scans of one LRS node over the drill.
pub(crate) fn scans(
    site: &Site,
    spec: &LrsSpec,
    track: &Track,
    node: NodeId,
    duration_s: f64,
    rng: &mut Rng,
) -> Vec<Scan> {
    let period_s = 1.0 / spec.rate_hz;
    // Scanners are not synchronised: each starts at a random phase of its period.
    let phase_s = rng.uniform() * period_s;
    let n = ((duration_s - phase_s) / period_s + 1e-9).floor().max(-1.0) as i64 + 1;
    let mut normals = Normals::default();
    let mut scratch = ScanScratch::default();
    let mut out = Vec::with_capacity(n.max(0) as usize);
    for j in 0..n {
        let t_s = phase_s + j as f64 * period_s;
        let xy = track.position_at(t_s);
        let true_yaw = track.heading_at(t_s) + spec.yaw_sway_deg.to_radians() * normals.next(rng);
        let yaw_rad = true_yaw + spec.yaw_error_deg.to_radians() * normals.next(rng);
        let tilted = rng.chance(spec.tilt_probability);
        let wobble = spec.tilt_sigma_deg.to_radians();
        let pitch = if tilted {
            rng.range(spec.tilt_min_deg, spec.tilt_max_deg).to_radians()
        } else {
            wobble * normals.next(rng)
        };
        let roll = wobble * normals.next(rng);
        // Whole millimetres, as the UTM-30LX reports its ranges.
        let ranges_m = site.sense(xy, true_yaw, tilted.then_some(pitch), &mut scratch, |r| {
            (1000.0 * (r + spec.range_sigma_m * normals.next(rng))).round() / 1000.0
        });
        out.push(Scan {
            t_s,
            node,
            yaw_rad,
            pitch_rad: pitch as f32,
            roll_rad: roll as f32,
            angle_min_rad: site.beams.angle_min_rad,
            angle_step_rad: site.beams.angle_step_rad,
            ranges_m: ranges_m.into(),
            xy: None,
        });
    }
    out
}

/// The beam pattern of the scanners.
#[derive(Clone, Debug)]
pub(crate) struct Beams {
    pub angle_min_rad: f64,
    pub angle_step_rad: f64,
    /// (cos, sin) of each beam's angle from the scanner's heading.
    pub dirs: Vec<[f64; 2]>,
    pub reach_m: f64,
    pub height_m: f64,
}

impl Beams {
    pub fn new(spec: &LrsSpec, count: usize) -> Beams {
        let angle_min_rad = -spec.fov_deg.to_radians() / 2.0;
        let angle_step_rad = spec.step_deg.to_radians();
        let dirs = (0..count)
            .map(|j| {
                let (s, c) = libm::sincos(angle_min_rad + j as f64 * angle_step_rad);
                [c, s]
            })
            .collect();
        Beams { angle_min_rad, angle_step_rad, dirs, reach_m: spec.reach_m, height_m: spec.height_m }
    }
}

/// Buffers reused from scan to scan.
#[derive(Debug, Default)]
pub(crate) struct ScanScratch {
    dirs: Vec<[f64; 2]>,
    best: Vec<f64>,
    stamps: Stamps,
}

impl Site {
    /// One sweep from `xy` with the scanner's true heading `yaw_rad`; `pitch_rad` (forward
    /// down) for a scan tilted enough to see the ground. `noise` perturbs each return; ranges
    /// without a return are 0.
    pub(crate) fn sense(
        &self,
        xy: [f64; 2],
        yaw_rad: f64,
        pitch_rad: Option<f64>,
        scratch: &mut ScanScratch,
        mut noise: impl FnMut(f64) -> f64,
    ) -> Vec<f32> {
        let b = &self.beams;
        let (sy, cy) = libm::sincos(yaw_rad);
        let finish = |range: f64, noise: &mut dyn FnMut(f64) -> f64| {
            let r = noise(range);
            if r > 0.0 && r < b.reach_m { r as f32 } else { 0.0 }
        };
        let Some(pitch) = pitch_rad else {
            // Level: the whole fan at once, wall by wall.
            scratch.dirs.clear();
            scratch.dirs.extend(b.dirs.iter().map(|&[c, s]| [c * cy - s * sy, s * cy + c * sy]));
            let theta0 = yaw_rad + b.angle_min_rad;
            let ScanScratch { dirs, best, stamps } = scratch;
            self.grid.fan(xy, dirs, theta0, b.angle_step_rad, b.reach_m, stamps, best);
            return best.iter().map(|&t| if t.is_finite() { finish(t, &mut noise) } else { 0.0 }).collect();
        };
        // Tilted: every beam has its own horizontal direction and ground distance, so each is
        // cast on its own through the grid.
        let (sin_pitch, cos_pitch) = libm::sincos(pitch);
        b.dirs
            .iter()
            .map(|&[c, s]| {
                // The beam (cos a, sin a, 0) pitched forward-down: its vertical part is
                // −sin(p)·cos a and its horizontal part (cos p·cos a, sin a).
                let down = sin_pitch * c;
                let cos_elev = (1.0 - down * down).sqrt();
                let (hc, hs) = (cos_pitch * c / cos_elev, s / cos_elev);
                let dir = [hc * cy - hs * sy, hs * cy + hc * sy];
                let ground_m = if down > 1e-9 { b.height_m / down } else { f64::INFINITY };
                let max_m = b.reach_m.min(ground_m);
                match self.grid.cast(xy, dir, max_m * cos_elev) {
                    Some(h) => finish(h / cos_elev, &mut noise),
                    None if ground_m <= b.reach_m => finish(ground_m, &mut noise),
                    None => 0.0,
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Scenario;

    fn open_site() -> Site {
        let json = r#"{"name": "open", "bounds": {"min_x": -50, "min_y": -50, "max_x": 50, "max_y": 50},
            "duration_s": 1, "paths": {"vertices": [{"id": "a", "xy": [0, 0]}, {"id": "b", "xy": [10, 0]}],
            "edges": [["a", "b"]]}, "team": {"nodes": 1, "lrs_nodes": 1}}"#;
        match Scenario::from_json(json).and_then(|s| Site::new(&s)) {
            Ok(site) => site,
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn a_tilted_scan_meets_the_ground_along_a_line_ahead() {
        // The scan plane pitched 25° down cuts the ground in a straight line perpendicular to
        // the heading, h / tan 25° = 2.573 m ahead of a scanner 1.2 m up; every return, put
        // back on the ground, must lie on it (1e-5 m: the ranges are f32).
        let site = open_site();
        let pitch = 25f64.to_radians();
        let yaw = 0.7;
        let ranges = site.sense([0.0, 0.0], yaw, Some(pitch), &mut ScanScratch::default(), |r| r);
        let ahead_m = 1.2 / libm::tan(pitch);
        let mut returns = 0;
        for (j, &r) in ranges.iter().enumerate() {
            if r == 0.0 {
                continue;
            }
            returns += 1;
            let r = r as f64;
            let [c, _] = site.beams.dirs[j];
            // The beam in the world, then its drop and its run along the heading.
            let (x, z) = (c * libm::cos(pitch) * r, -c * libm::sin(pitch) * r);
            assert!((z + 1.2).abs() < 1e-5, "beam {j} ends {z} m below the scanner");
            assert!((x - ahead_m).abs() < 1e-5, "beam {j} lands {x} m ahead");
        }
        // A beam at angle a reaches the ground within the 30 m reach when
        // cos a > 1.2 / (30 · sin 25°), i.e. |a| < 84.6°: 677 of the 1081 beams (±2 for where
        // the edge falls between beams). The others, and those pointing back, which go up,
        // see nothing in an open field.
        assert!((675..=679).contains(&returns), "{returns} returns");
    }

    #[test]
    fn the_fan_sweep_gives_the_same_ranges_as_casting_each_beam() {
        // 500 level scans from random points on the paths of field (b) (many buildings) and of
        // the campus (corridors, doors, junctions), random headings: the wall-by-wall sweep
        // and the per-beam DDA (a "tilted" scan of 0°) must agree on every beam, bit for bit,
        // since both take the minimum of the same intersection arithmetic.
        for text in [include_str!("../../scenarios/field-b.json"), include_str!("../../scenarios/campus-indoor.json")] {
            let site = match Scenario::from_json(text).and_then(|s| Site::new(&s)) {
                Ok(site) => site,
                Err(e) => panic!("{e}"),
            };
            let g = &site.graph;
            let mut rng = Rng::new(4);
            let mut scratch = ScanScratch::default();
            let mut returns = 0;
            for _ in 0..500 {
                let e = &g.edges[rng.below(g.edges.len())];
                let f = rng.uniform();
                let (a, b) = (g.xy[e.a], g.xy[e.b]);
                let xy = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
                let yaw = rng.range(-4.0, 4.0);
                let sweep = site.sense(xy, yaw, None, &mut scratch, |r| r);
                let dda = site.sense(xy, yaw, Some(0.0), &mut scratch, |r| r);
                assert_eq!(sweep, dda, "at {xy:?} facing {yaw}");
                returns += sweep.iter().filter(|r| **r > 0.0).count();
            }
            assert!(returns > 100_000, "{returns} returns: the scans must see walls");
        }
    }
}
