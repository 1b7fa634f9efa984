//! The walks: on the path graph, at the configured speed, indoors only for nodes allowed
//! there, and the emergency roles of Section V-B-5.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use rescuemap::sim::{Scenario, Site, simulate_run};

fn load(name: &str) -> Scenario {
    let p = format!("{}/scenarios/{name}.json", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_json(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn edges(s: &Scenario) -> Vec<([f64; 2], [f64; 2])> {
    let at = |id: &str| s.paths.vertices.iter().find(|v| v.id == id).unwrap().xy;
    s.paths.edges.iter().flat_map(|c| c.windows(2).map(|w| (at(&w[0]), at(&w[1]))).collect::<Vec<_>>()).collect()
}

fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let e = [b[0] - a[0], b[1] - a[1]];
    let t = (((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / (e[0] * e[0] + e[1] * e[1])).clamp(0.0, 1.0);
    ((p[0] - a[0] - t * e[0]).powi(2) + (p[1] - a[1] - t * e[1]).powi(2)).sqrt()
}

#[test]
fn random_walks_stay_on_the_paths_at_the_configured_speed() {
    let s = load("field-b");
    let run = simulate_run(&s, 17).unwrap();
    let es = edges(&s);
    // Every 0.25 s of every walk lies on an edge: 1e-9 m is float round-off.
    let mut worst: f64 = 0.0;
    for track in &run.tracks {
        for k in 0..=2400 {
            let p = track.position_at(k as f64 * 0.25);
            let d = es.iter().map(|&(a, b)| dist_to_segment(p, a, b)).fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
    }
    println!("largest distance from the path graph: {worst:.2e} m");
    assert!(worst < 1e-9);
    // Speeds, one per edge walked: N(1.5, 0.01) m/s. With n legs the sample mean is within
    // 4·0.01/√n of 1.5 and the sample std within 4·0.01/√(2n) of 0.01.
    let speeds: Vec<f64> = run
        .tracks
        .iter()
        .flat_map(|t| {
            t.points.windows(2).map(|w| (w[1].walked_m - w[0].walked_m) / (w[1].t_s - w[0].t_s)).collect::<Vec<_>>()
        })
        .collect();
    let n = speeds.len() as f64;
    let mean = speeds.iter().sum::<f64>() / n;
    let std = (speeds.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    println!("{} legs: speed mean {mean:.4} m/s, std {std:.4} m/s", speeds.len());
    assert!((mean - 1.5).abs() < 4.0 * 0.01 / n.sqrt());
    assert!((std - 0.01).abs() < 4.0 * 0.01 / (2.0 * n).sqrt());
}

#[test]
fn only_lrs_nodes_walk_indoors_by_default() {
    // Campus: 3 LRS nodes of 10. Over 1800 s the LRS nodes, choosing at random at each of the
    // doors, go in; the 7 others never are inside a building at any 0.5 s sample.
    let mut s = load("campus-indoor");
    s.duration_s = 1800.0;
    // Only the walks matter here.
    s.radio.beacon_interval_s = 3600.0;
    s.sensors.lrs.rate_hz = 0.01;
    let site = Site::new(&s).unwrap();
    let run = simulate_run(&s, 2).unwrap();
    for (i, track) in run.tracks.iter().enumerate() {
        let inside = (0..=3600).filter(|k| site.is_indoor(track.position_at(*k as f64 * 0.5))).count();
        println!(
            "{}: lrs {}, {:.1} % of the time indoors",
            run.drill.nodes[i].name,
            run.drill.nodes[i].lrs,
            inside as f64 / 36.01
        );
        if run.drill.nodes[i].lrs {
            assert!(inside > 0, "LRS node {i} never went in");
        } else {
            assert_eq!(inside, 0, "node {i} has no PDR but went in");
        }
    }
}

#[test]
fn emergency_roles() {
    let s = load("field-a-emergency");
    let n_edges = edges(&s).len();
    let run = simulate_run(&s, 8).unwrap();
    let relief = s.paths.vertices.iter().position(|v| v.id == "x5y5").unwrap();
    assert_eq!(s.paths.vertices[relief].xy, [5.0, 5.0], "the lower-left intersection");
    // Everyone starts at the relief place.
    for t in &run.tracks {
        assert_eq!(t.points[0].vertex, Some(relief));
    }
    // The first five (exploration) nodes carry the LRSs (lrs_on = exploration).
    let lrs: Vec<bool> = run.drill.nodes.iter().map(|n| n.lrs).collect();
    assert_eq!(lrs, [[true; 5], [false; 5], [false; 5]].concat());
    let walked = |t: &rescuemap::sim::Track| {
        let mut set = std::collections::BTreeSet::new();
        for w in t.points.windows(2) {
            if let (Some(a), Some(b)) = (w[0].vertex, w[1].vertex)
                && a != b
            {
                set.insert((a.min(b), a.max(b)));
            }
        }
        set
    };
    // The ten exploration nodes together walk every one of the field's edges within 600 s.
    let mut union = std::collections::BTreeSet::new();
    for t in &run.tracks[..10] {
        union.extend(walked(t));
    }
    println!("exploration nodes walked {} of {n_edges} edges in 600 s", union.len());
    assert_eq!(union.len(), n_edges);
    // Conveyance nodes come back to the relief place again and again: a round trip to the
    // farthest intersection of field (a) is under 2 × 260 m, 350 s with the 10 s dwells, so
    // 600 s hold at least one return each.
    for (i, t) in run.tracks[10..].iter().enumerate() {
        let returns =
            t.points.windows(2).filter(|w| w[1].vertex == Some(relief) && w[0].vertex != Some(relief)).count();
        println!("conveyance node {}: {returns} returns", i + 11);
        assert!(returns >= 1);
    }
}

#[test]
fn one_exploration_node_walks_every_edge_then_starts_over() {
    // Alone, an exploration node covers all edges of field (a) (total length in the output)
    // within 3 times their total length, then keeps going.
    let mut s = load("field-a-emergency");
    s.duration_s = 3600.0;
    s.radio.beacon_interval_s = 3600.0;
    s.sensors.lrs.rate_hz = 0.01;
    let total: f64 = edges(&s).iter().map(|(a, b)| ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt()).sum();
    let run = simulate_run(&s, 12).unwrap();
    let t = &run.tracks[0];
    let n_edges = edges(&s).len();
    let mut seen = std::collections::BTreeSet::new();
    let mut covered_at = None;
    for w in t.points.windows(2) {
        if let (Some(a), Some(b)) = (w[0].vertex, w[1].vertex)
            && a != b
        {
            seen.insert((a.min(b), a.max(b)));
            if seen.len() == n_edges && covered_at.is_none() {
                covered_at = Some(w[1].walked_m);
            }
        }
    }
    let covered_at = covered_at.expect("every edge walked within 3600 s");
    println!("edges total {total:.0} m; one node had walked them all after {covered_at:.0} m");
    assert!(covered_at < 3.0 * total);
    assert!(t.points.last().unwrap().t_s > 3600.0);
}
