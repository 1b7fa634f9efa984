//! Every scenario shipped in `scenarios/` parses, validates and simulates, and the drill it
//! gives has the shape the scenario asks for.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use rescuemap::sim::{Scenario, Site, simulate_run};

fn shipped() -> Vec<(String, Scenario)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.retain(|p| p.extension().is_some_and(|e| e == "json"));
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            let s = Scenario::from_json(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
            (name, s)
        })
        .collect()
}

#[test]
fn every_shipped_scenario_simulates() {
    let all = shipped();
    // The four files the issue asks for.
    let names: Vec<&str> = all.iter().map(|(n, _)| n.as_str()).collect();
    for want in ["campus-indoor.json", "field-a-emergency.json", "field-a.json", "field-b.json"] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    for (name, mut s) in all {
        // 30 s keeps the test fast; the full 600 s is timed in sim_timing.
        s.duration_s = 30.0;
        let run = simulate_run(&s, 1).unwrap_or_else(|e| panic!("{name}: {e}"));
        let d = &run.drill;
        let n = s.team.nodes;
        let area = s.bounds.width_m() * s.bounds.height_m();
        let lrs = d.nodes.iter().filter(|n| n.lrs).count();
        // 1 Hz fixes from t = 0 to 30 s inclusive: 31 per node.
        assert_eq!(d.fixes.len(), 31 * n, "{name}");
        assert_eq!(lrs, s.team.lrs_nodes, "{name}");
        // One beacon a second per node from a random phase in the first second: 30 or 31.
        let tx = d.beacons.iter().filter(|b| b.receiver.is_none()).count();
        assert!(tx >= 30 * n && tx <= 31 * n, "{name}: {tx} transmissions");
        let scans_per_lrs = d.scans.len() as f64 / lrs.max(1) as f64;
        assert!((29.0..=31.0).contains(&scans_per_lrs), "{name}: {scans_per_lrs} scans per LRS node");
        assert!(d.scans.iter().all(|sc| sc.ranges_m.len() == 1081), "{name}: 1081 beams");
        let truth = d.truth.as_ref().unwrap();
        assert_eq!(truth.obstacles.len(), s.buildings.len() + s.obstacles.len(), "{name}");
        let rx = d.beacons.len() - tx;
        let inside = d.fixes.iter().filter(|f| f.indoor).count();
        println!(
            "{name}: {area:.0} m², {} buildings, {} paths, {} fixes ({inside} indoor), {tx} beacons, {rx} receptions, {} scans",
            s.buildings.len(),
            truth.paths.len(),
            d.fixes.len(),
            d.scans.len()
        );
        assert_eq!(d.config.bounds, Some(s.bounds));
        assert_eq!(d.config.name, s.name);
    }
}

#[test]
fn the_fenced_yard_is_obstacle_area_but_not_indoors() {
    // Field (a) declares a yard (126–137, 59–69) that cannot be entered: its middle is obstacle
    // area for the truth, has GPS (not a building), and its fence is a wall for the scanner:
    // from the street at (131, 75) looking south the fence is 75 − 69 = 6 m away.
    let all = shipped();
    let (_, s) = all.iter().find(|(n, _)| n == "field-a.json").unwrap();
    let site = Site::new(s).unwrap();
    assert!(site.is_solid([131.5, 64.0]));
    assert!(!site.is_indoor([131.5, 64.0]));
    assert!(!site.is_solid([131.5, 72.0]), "open ground between the fence and the street is movable");
    let r = site.cast_ray([131.0, 75.0], -std::f64::consts::FRAC_PI_2, 30.0).unwrap();
    assert!((r - 6.0).abs() < 1e-9, "{r}");
}
