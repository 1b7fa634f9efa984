//! Seeds: the same seed gives the same drill bit for bit, another seed another drill, and the
//! sensors draw from separate streams.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use rescuemap::sim::{Scenario, simulate};

fn load(name: &str) -> Scenario {
    let p = format!("{}/scenarios/{name}.json", env!("CARGO_MANIFEST_DIR"));
    let mut s = Scenario::from_json(&std::fs::read_to_string(p).unwrap()).unwrap();
    s.duration_s = 60.0;
    s
}

#[test]
fn same_seed_same_drill_other_seed_other_drill() {
    for name in ["campus-indoor", "field-a-emergency"] {
        let s = load(name);
        let a = simulate(&s, 42).unwrap();
        let b = simulate(&s, 42).unwrap();
        assert!(a == b, "{name}: two runs with seed 42 differ");
        let c = simulate(&s, 43).unwrap();
        // Every position fix is drawn anew: with 5 m GPS noise no fix repeats.
        let same_fixes = a.fixes.iter().zip(&c.fixes).filter(|(x, y)| x.xy == y.xy && x.xy.is_some()).count();
        println!("{name}: seeds 42 and 43 share {same_fixes} of {} fixes", a.fixes.len());
        assert_eq!(same_fixes, 0);
        assert_ne!(a.scans, c.scans);
        assert_ne!(a.beacons, c.beacons);
        assert_eq!(a.truth, c.truth, "the truth is the scenario's, not the seed's");
    }
}

#[test]
fn changing_one_sensor_leaves_the_others_draws_alone() {
    // Raising the LRS range noise changes the scans only: the walks, fixes and beacons come
    // from their own streams and stay identical.
    let s = load("field-b");
    let a = simulate(&s, 7).unwrap();
    let mut s2 = s.clone();
    s2.sensors.lrs.range_sigma_m = 0.05;
    s2.sensors.lrs.tilt_probability = 0.1;
    let b = simulate(&s2, 7).unwrap();
    assert_eq!(a.fixes, b.fixes);
    assert_eq!(a.beacons, b.beacons);
    assert_ne!(a.scans, b.scans);
    // And a different GPS error leaves scans and beacons alone.
    let mut s3 = s.clone();
    s3.sensors.gps.sigma_m = 3.0;
    let c = simulate(&s3, 7).unwrap();
    assert_eq!(a.scans, c.scans);
    assert_eq!(a.beacons, c.beacons);
    assert_ne!(a.fixes, c.fixes);
}
