//! Small hand-made drills for the engine's tests: a walled corridor and a single building with
//! a loop path around it, scanned and radioed analytically so each test controls exactly how
//! trustworthy each source is.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use rescuemap::drill::{BeaconEvent, Bounds, Drill, DrillConfig, NodeInfo, Polygon, PositionFix, Scan, Truth};
use rescuemap::rng::Rng;

/// An axis-aligned box obstacle.
#[derive(Clone, Copy, Debug)]
pub struct Rect {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl Rect {
    pub fn contains(&self, p: [f64; 2]) -> bool {
        p[0] >= self.min[0] && p[0] <= self.max[0] && p[1] >= self.min[1] && p[1] <= self.max[1]
    }

    /// Distance along the ray from `o` in direction `d` (unit) to the box, if it is hit.
    pub fn ray(&self, o: [f64; 2], d: [f64; 2]) -> Option<f64> {
        let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
        for a in 0..2 {
            if d[a].abs() < 1e-12 {
                if o[a] < self.min[a] || o[a] > self.max[a] {
                    return None;
                }
            } else {
                let (mut ta, mut tb) = ((self.min[a] - o[a]) / d[a], (self.max[a] - o[a]) / d[a]);
                if ta > tb {
                    std::mem::swap(&mut ta, &mut tb);
                }
                t0 = t0.max(ta);
                t1 = t1.min(tb);
            }
        }
        (t0 <= t1 && t0 > 0.0).then_some(t0)
    }

    /// Does the segment a→b cross the box?
    pub fn blocks(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let d = [b[0] - a[0], b[1] - a[1]];
        let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
        if len == 0.0 {
            return self.contains(a);
        }
        self.contains(a) || self.ray(a, [d[0] / len, d[1] / len]).is_some_and(|t| t <= len)
    }

    pub fn polygon(&self) -> Polygon {
        Polygon {
            exterior: vec![
                [self.min[0], self.min[1]],
                [self.max[0], self.min[1]],
                [self.max[0], self.max[1]],
                [self.min[0], self.max[1]],
            ],
            holes: vec![],
        }
    }
}

#[allow(clippy::too_many_arguments)]
pub fn lrs_scan(
    t: f64,
    node: u16,
    xy: [f64; 2],
    yaw: f64,
    walls: &[Rect],
    beams: usize,
    rng: &mut Rng,
    noise: bool,
) -> Scan {
    let fov = 270f64.to_radians();
    let step = fov / (beams - 1) as f64;
    let angle_min = -fov / 2.0;
    let ranges = (0..beams)
        .map(|j| {
            if noise {
                // A scanner that reports nonsense: uniform ranges, no relation to the walls.
                return rng.range(0.5, 12.0) as f32;
            }
            let a = yaw + angle_min + j as f64 * step;
            let d = [a.cos(), a.sin()];
            let r = walls.iter().filter_map(|w| w.ray(xy, d)).fold(f64::INFINITY, f64::min);
            if r.is_finite() && r < 30.0 { r as f32 } else { 0.0 }
        })
        .collect();
    Scan {
        t_s: t,
        node,
        yaw_rad: yaw,
        pitch_rad: 0.0,
        roll_rad: 0.0,
        angle_min_rad: angle_min,
        angle_step_rad: step,
        ranges_m: ranges,
        xy: None,
    }
}

/// A straight corridor: walls are the boxes y ∈ [−4, 0] and y ∈ [6, 10] for x ∈ [0, 40]; one
/// LRS node walks along y = 3 from x = 2 to x = 38 at 1.5 m/s, with GPS error `gps_sigma_m`.
pub fn corridor_drill(gps_sigma_m: f64, seed: u64) -> (Drill, Vec<Rect>) {
    let walls = vec![Rect { min: [0.0, -4.0], max: [40.0, 0.0] }, Rect { min: [0.0, 6.0], max: [40.0, 10.0] }];
    let mut rng = Rng::new(seed);
    let mut d = Drill {
        config: DrillConfig {
            name: "corridor".into(),
            bounds: Some(Bounds { min_x: 0.0, min_y: -4.0, max_x: 40.0, max_y: 10.0 }),
            gps_sigma_m: gps_sigma_m.max(0.3),
            ..DrillConfig::default()
        },
        nodes: vec![NodeInfo { name: "n01".into(), lrs: true }],
        truth: Some(Truth {
            obstacles: walls.iter().map(Rect::polygon).collect(),
            paths: vec![vec![[2.0, 3.0], [38.0, 3.0]]],
        }),
        ..Drill::default()
    };
    let mut t = 0.0;
    loop {
        let x = 2.0 + 1.5 * t;
        if x > 38.0 {
            break;
        }
        let truth = [x, 3.0];
        let fix = [truth[0] + rng.gaussian(0.0, gps_sigma_m), truth[1] + rng.gaussian(0.0, gps_sigma_m)];
        d.fixes.push(PositionFix { t_s: t, node: 0, xy: Some(fix), indoor: false });
        d.scans.push(lrs_scan(t + 0.5, 0, [x + 0.75, 3.0], 0.0, &walls, 271, &mut rng, false));
        t += 1.0;
    }
    d.sort();
    (d, walls)
}

/// How trustworthy each source is in [`block_drill`].
#[derive(Clone, Copy, Debug)]
pub struct Sources {
    pub lrs_noise: bool,
    pub comm_noise: bool,
    /// Record beacons at all.
    pub beacons: bool,
    /// GPS error per axis.
    pub gps_sigma_m: f64,
}

impl Sources {
    /// Both sources truthful, GPS error 1.5 m per axis.
    pub fn clean() -> Sources {
        Sources { lrs_noise: false, comm_noise: false, beacons: true, gps_sigma_m: 1.5 }
    }
}

/// A 60 m × 60 m site with one 20 m × 20 m building in the middle; `n` nodes walk a square loop
/// 5 m outside the building (half of them with LRS), beaconing every second. With `comm_noise`
/// a beacon is heard with probability ½ whatever is between the nodes; otherwise it is heard
/// exactly when the line of sight is clear (within 50 m). With `lrs_noise` the scans report
/// uniform random ranges.
pub fn block_drill(n: usize, duration_s: f64, sources: Sources, seed: u64) -> BlockDrill {
    let building = Rect { min: [20.0, 20.0], max: [40.0, 40.0] };
    let mut rng = Rng::new(seed);
    let nodes: Vec<NodeInfo> = (0..n).map(|i| NodeInfo { name: format!("n{:02}", i + 1), lrs: i % 2 == 0 }).collect();
    let loop_pts = [[15.0, 15.0], [45.0, 15.0], [45.0, 45.0], [15.0, 45.0]];
    let perimeter = 120.0;
    let pos_at = |s: f64| -> ([f64; 2], f64) {
        let s = s.rem_euclid(perimeter);
        let side = (s / 30.0) as usize % 4;
        let f = (s - side as f64 * 30.0) / 30.0;
        let (a, b) = (loop_pts[side], loop_pts[(side + 1) % 4]);
        ([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])], (b[1] - a[1]).atan2(b[0] - a[0]))
    };
    let mut d = Drill {
        config: DrillConfig {
            name: "block".into(),
            bounds: Some(Bounds { min_x: 0.0, min_y: 0.0, max_x: 60.0, max_y: 60.0 }),
            ..DrillConfig::default()
        },
        nodes,
        truth: Some(Truth { obstacles: vec![building.polygon()], paths: vec![loop_pts.to_vec()] }),
        ..Drill::default()
    };
    let starts: Vec<f64> = (0..n).map(|_| rng.range(0.0, perimeter)).collect();
    let dirs: Vec<f64> = (0..n).map(|i| if i % 3 == 0 { -1.0 } else { 1.0 }).collect();
    let mut seq = 0u32;
    let mut scan_truth = Vec::new();
    let mut t = 0.0;
    while t < duration_s {
        let truth: Vec<([f64; 2], f64)> = (0..n).map(|i| pos_at(starts[i] + dirs[i] * 1.5 * t)).collect();
        for i in 0..n {
            let (p, heading) = truth[i];
            let fix = [p[0] + rng.gaussian(0.0, sources.gps_sigma_m), p[1] + rng.gaussian(0.0, sources.gps_sigma_m)];
            d.fixes.push(PositionFix { t_s: t, node: i as u16, xy: Some(fix), indoor: false });
            if d.nodes[i].lrs {
                let yaw = if dirs[i] < 0.0 { heading + std::f64::consts::PI } else { heading };
                d.scans.push(lrs_scan(t + 0.2, i as u16, p, yaw, &[building], 271, &mut rng, sources.lrs_noise));
                scan_truth.push(p);
            }
        }
        for i in (0..n).filter(|_| sources.beacons) {
            seq += 1;
            let tm = (t * 1000.0) as i64 + 300;
            d.beacons.push(BeaconEvent { t_ms: tm, sender: i as u16, seq, receiver: None });
            for j in 0..n {
                if i == j {
                    continue;
                }
                let (a, b) = (truth[i].0, truth[j].0);
                let dist = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
                let heard = if sources.comm_noise { rng.chance(0.5) } else { dist <= 50.0 && !building.blocks(a, b) };
                if heard {
                    d.beacons.push(BeaconEvent { t_ms: tm + 2, sender: i as u16, seq, receiver: Some(j as u16) });
                }
            }
        }
        t += 1.0;
    }
    // Scans were made in time order, so sorting (stable) keeps `scan_truth` aligned.
    d.sort();
    BlockDrill { drill: d, building, scan_truth }
}

/// [`block_drill`]'s result: the drill, its building and the true position of every scan.
pub struct BlockDrill {
    pub drill: Drill,
    pub building: Rect,
    pub scan_truth: Vec<[f64; 2]>,
}

/// Share of grid cells whose class matches the truth.
pub fn crr(map: &rescuemap::engine::FusedMap, truth: &Truth) -> f64 {
    let g = map.grid;
    let mut ok = 0;
    for i in 0..g.len() {
        let (cx, cy) = g.coords(i);
        let c = g.world_from_cell(cx, cy);
        let obstacle = truth.is_obstacle(c[0], c[1]);
        ok += (obstacle == (map.after[i] == rescuemap::engine::CellClass::Obstacle)) as usize;
    }
    ok as f64 / g.len() as f64
}
