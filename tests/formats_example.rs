//! The example drill in `sample-logs/example-drill/`: it loads, and it is exactly what the
//! generator below writes (so the documented script and the files cannot drift apart).
//!
//! Regenerate it after a deliberate change with
//! `cargo test --no-default-features --test formats_example -- --ignored regenerate`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

mod folders;

use folders::{example, repo};
use rescuemap::drill::{BeaconEvent, Bounds, Drill, DrillConfig, Frame, NodeInfo, Polygon, PositionFix, Scan, Truth};
use rescuemap::formats::{self, Limits, folder};

fn example_dir() -> PathBuf {
    repo("sample-logs/example-drill")
}

/// A 60 m × 40 m site with one building (walls 1 m thick, a 2 m door in the west wall),
/// three responders for one minute:
/// - n01 carries a laser scanner and walks east at 0.5 m/s from (5, 20) through the door
///   into the building (indoor, PDR, from x = 20 m);
/// - n02 walks east along the south edge at 0.6 m/s, outdoors (GPS);
/// - n03, the commander, stands at (10, 35).
///
/// Every node sends a beacon each second; a node hears it when it is within 50 m, or 20 m
/// when either end is indoors (walls attenuate), 2 ms later. Scans: 37 beams every 5° over
/// 180°, at 1 Hz, ranges ray-cast against the walls, 0 = no return beyond the 30 m reach;
/// at 30 s and 31 s the scanner tilts 12° (more than the 10° limit), as when its wearer
/// stumbles.
fn generate() -> Drill {
    let walls = Polygon {
        exterior: vec![
            [20.0, 10.0],
            [40.0, 10.0],
            [40.0, 30.0],
            [20.0, 30.0],
            [20.0, 21.0],
            [21.0, 21.0],
            [21.0, 29.0],
            [39.0, 29.0],
            [39.0, 11.0],
            [21.0, 11.0],
            [21.0, 19.0],
            [20.0, 19.0],
        ],
        holes: vec![],
    };
    let truth = Truth {
        obstacles: vec![walls.clone()],
        paths: vec![vec![[5.0, 20.0], [35.0, 20.0]], vec![[5.0, 5.0], [41.0, 5.0]]],
    };
    let config = DrillConfig {
        name: "Example: three responders, one minute".to_string(),
        frame: Frame::Local,
        bounds: Some(Bounds { min_x: 0.0, min_y: 0.0, max_x: 60.0, max_y: 40.0 }),
        start_unix_s: Some(1_793_696_400.0),
        ..DrillConfig::default()
    };
    let nodes = vec![
        NodeInfo { name: "n01".into(), lrs: true },
        NodeInfo { name: "n02".into(), lrs: false },
        NodeInfo { name: "n03".into(), lrs: false },
    ];
    let pos = |node: u16, t: f64| -> ([f64; 2], bool) {
        match node {
            0 => {
                let x = 5.0 + 0.5 * t;
                ([x, 20.0], x >= 20.0)
            }
            1 => ([5.0 + 0.6 * t, 5.0], false),
            _ => ([10.0, 35.0], false),
        }
    };
    let mut d = Drill { config, nodes, truth: Some(truth), ..Drill::default() };
    for k in 0..=60u16 {
        for node in 0..3u16 {
            let (xy, indoor) = pos(node, f64::from(k));
            d.fixes.push(PositionFix { t_s: f64::from(k), node, xy: Some(xy), indoor });
        }
    }
    for k in 0..60u32 {
        for sender in 0..3u16 {
            let t_ms = i64::from(k) * 1000 + 100 * i64::from(sender + 1);
            d.beacons.push(BeaconEvent { t_ms, sender, seq: k, receiver: None });
            let (a, a_in) = pos(sender, t_ms as f64 / 1000.0);
            for receiver in (0..3u16).filter(|&r| r != sender) {
                let (b, b_in) = pos(receiver, t_ms as f64 / 1000.0);
                let range = if a_in || b_in { 20.0 } else { 50.0 };
                if ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() <= range {
                    d.beacons.push(BeaconEvent { t_ms: t_ms + 2, sender, seq: k, receiver: Some(receiver) });
                }
            }
        }
    }
    let segments: Vec<([f64; 2], [f64; 2])> = (0..walls.exterior.len())
        .map(|i| (walls.exterior[i], walls.exterior[(i + 1) % walls.exterior.len()]))
        .collect();
    for k in 0..60u16 {
        let t = f64::from(k) + 0.5;
        let (o, _) = pos(0, t);
        let ranges = (0..37)
            .map(|j| {
                let a = f64::from(-90 + 5 * j).to_radians();
                let r = ray_cast(o, [a.cos(), a.sin()], &segments);
                // Centimetre resolution, like a real scanner's output.
                if r < 30.0 { ((r * 100.0).round() / 100.0) as f32 } else { 0.0 }
            })
            .collect();
        let tilt = if k == 30 || k == 31 { 12f64.to_radians() as f32 } else { 0.0 };
        d.scans.push(Scan {
            t_s: t,
            node: 0,
            yaw_rad: 0.0,
            pitch_rad: tilt,
            roll_rad: 0.0,
            angle_min_rad: (-90f64).to_radians(),
            angle_step_rad: 5f64.to_radians(),
            ranges_m: ranges,
            xy: None,
        });
    }
    d.sort();
    d
}

/// Distance along a ray to the nearest wall segment (∞ if none).
fn ray_cast(o: [f64; 2], dir: [f64; 2], segments: &[([f64; 2], [f64; 2])]) -> f64 {
    let mut best = f64::INFINITY;
    for (p, q) in segments {
        let e = [q[0] - p[0], q[1] - p[1]];
        let den = dir[0] * e[1] - dir[1] * e[0];
        if den.abs() < 1e-12 {
            continue;
        }
        let w = [p[0] - o[0], p[1] - o[1]];
        let t = (w[0] * e[1] - w[1] * e[0]) / den;
        let u = (w[0] * dir[1] - w[1] * dir[0]) / den;
        if t > 1e-9 && (0.0..=1.0).contains(&u) {
            best = best.min(t);
        }
    }
    best
}

#[test]
fn example_drill_loads_with_the_expected_counts() {
    let l = formats::load_files(example(), &Limits::default()).unwrap();
    let d = &l.drill;
    println!(
        "example: {} fixes, {} beacon events, {} scans, warnings {:?}",
        d.fixes.len(),
        d.beacons.len(),
        d.scans.len(),
        l.warnings
    );
    assert!(l.warnings.is_empty());
    assert_eq!(d.nodes.len(), 3);
    // 61 seconds (0..=60) × 3 nodes.
    assert_eq!(d.fixes.len(), 183);
    // One scan per second for a minute.
    assert_eq!(d.scans.len(), 60);
    assert!(d.scans.iter().all(|s| s.ranges_m.len() == 37));
    // 180 transmissions (60 s × 3 nodes) plus the receptions.
    let tx = d.beacons.iter().filter(|b| b.receiver.is_none()).count();
    assert_eq!(tx, 180);
    assert!(d.beacons.len() > tx);
    assert_eq!(d.truth.as_ref().unwrap().obstacles.len(), 1);
    // n01 is inside the building (x ≥ 20 m) from t = 30 s.
    assert!(d.fixes.iter().filter(|f| f.node == 0).all(|f| f.indoor == (f.t_s >= 30.0)));
}

#[test]
fn example_drill_is_what_the_generator_writes() {
    let mut expected = folder::write(&generate());
    expected.sort();
    let found = example();
    assert_eq!(found.len(), expected.len());
    for ((fe, be), (ff, bf)) in expected.iter().zip(&found) {
        assert_eq!(fe, ff);
        assert!(be == bf, "{fe} differs from the generator's output: regenerate the example (see the module doc)");
    }
}

#[test]
#[ignore = "writes sample-logs/example-drill; run by hand after changing the generator"]
fn regenerate() {
    let dir = example_dir();
    std::fs::create_dir_all(&dir).unwrap();
    for (name, bytes) in folder::write(&generate()) {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
}
