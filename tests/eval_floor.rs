//! The accuracy floor that CI holds the engine to: `adaptive` on a short drill of field-a.
//!
//! Measured when the floor was set (this test, simulator and engine seeded alike): CRR at 200 s
//! of 0.940, 0.911 and 0.943 for seeds 11, 12 and 13 (mean 0.931), against 0.444 for the map
//! that calls everything an obstacle and about 0.80 for the log-odds grid; with the Gaussian
//! weight filter, 0.942, 0.933 and 0.944; placing a node's scan every second window, 0.942,
//! 0.932 and 0.943. The particle filter's own seed moved a figure by about
//! 0.02 (an earlier version of it gave 0.909 / 0.934 for seed 11 with engine seeds 11 / 1); the
//! Gaussian filter draws nothing. The floor, a mean of at least 0.90 and no seed below 0.87,
//! leaves room for such changes and catches a regression of a few points.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use rescuemap::engine::Method;
use rescuemap::eval::evaluate;

#[test]
fn adaptive_on_a_short_field_a_drill_stays_above_the_floor() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/field-a.json")).unwrap();
    let mut scenario = rescuemap::sim::Scenario::from_json(&text).unwrap();
    scenario.duration_s = 200.0;
    let mut crrs = Vec::new();
    for seed in [11u64, 12, 13] {
        let drill = rescuemap::sim::simulate(&scenario, seed).unwrap();
        let report = evaluate(&drill, &[Method::Adaptive, Method::LogOdds], 100.0, seed, &[]).unwrap();
        let adaptive = report.methods[0].points.last().unwrap().crr;
        let logodds = report.methods[1].points.last().unwrap().crr;
        println!(
            "seed {seed}: adaptive {adaptive:.3}, logodds {logodds:.3}, all obstacle {:.3}",
            report.all_obstacle_crr
        );
        assert!(adaptive >= 0.87, "seed {seed}: adaptive CRR {adaptive:.3} below 0.87");
        assert!(adaptive > logodds && adaptive > report.all_obstacle_crr + 0.3);
        crrs.push(adaptive);
    }
    let mean = crrs.iter().sum::<f64>() / crrs.len() as f64;
    assert!(mean >= 0.90, "mean adaptive CRR {mean:.3} below the floor of 0.90");
}
