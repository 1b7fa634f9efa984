//! Laser range scans against a known wall: a scanner walking 3 m from a long straight wall.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f64::consts::{FRAC_PI_2, PI};

use rescuemap::sim::{Scenario, Site, simulate};
use serde_json::json;

/// A 200 m × 20 m building whose south wall is y = 0, and a path 3 m south of it along
/// y = −3 from x = 60 to x = 140, so the wall extends at least 60 m past the scanner on both
/// sides and nothing else is within the 30 m reach.
fn wall_scenario(extra_lrs: serde_json::Value) -> Scenario {
    let mut lrs = json!({"yaw_sway_deg": 0.0, "yaw_error_deg": 0.0, "tilt_sigma_deg": 0.0, "tilt_probability": 0.0});
    for (k, v) in extra_lrs.as_object().unwrap() {
        lrs[k] = v.clone();
    }
    let s = json!({
        "name": "wall",
        "bounds": {"min_x": 0, "min_y": -40, "max_x": 200, "max_y": 20},
        "duration_s": 120,
        "buildings": [{"name": "W", "outline": [[0, 0], [200, 0], [200, 20], [0, 20]]}],
        "paths": {"vertices": [{"id": "a", "xy": [60, -3]}, {"id": "b", "xy": [140, -3]}], "edges": [["a", "b"]]},
        "team": {"nodes": 1, "lrs_nodes": 1},
        "sensors": {"lrs": lrs}
    });
    Scenario::from_json(&s.to_string()).unwrap()
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

#[test]
fn noise_free_scan_reads_the_wall_at_three_over_cos_theta() {
    let site = Site::new(&wall_scenario(json!({}))).unwrap();
    // Facing east at (100, −3): beam j points at −135° + j·0.25°, so j = 900 points north at
    // the wall (3 m) and beam 900 − 4·θ points θ degrees east of north and reads 3 / cos θ.
    let r = site.scan_ranges([100.0, -3.0], 0.0);
    assert_eq!(r.len(), 1081);
    for theta_deg in [0.0f64, 15.0, 30.0, 45.0, 60.0, 70.0] {
        let j = 900 - (theta_deg * 4.0) as usize;
        let want = 3.0 / theta_deg.to_radians().cos();
        println!("θ = {theta_deg:>4}°: beam {j} reads {:.6} m, 3/cos θ = {want:.6} m", r[j]);
        // f32 storage: 1e-5 m is a few ulps at 10 m.
        assert!((r[j] as f64 - want).abs() < 1e-5, "θ {theta_deg}: {} vs {want}", r[j]);
    }
    // Along the wall (east, beam 540) and away from it (south, beam 180) nothing is within
    // the 30 m reach: no return.
    assert_eq!(r[540], 0.0);
    assert_eq!(r[180], 0.0);
    assert!((site.cast_ray([100.0, -3.0], FRAC_PI_2, 10.0).unwrap() - 3.0).abs() < 1e-12);
}

#[test]
fn simulated_scans_read_the_wall_within_the_range_noise() {
    // σ = 0.01 m range noise: every reading must be within 5σ = 0.05 m of 3/cos θ (a 5σ
    // excursion has a chance of 6e-7 per beam; this test reads about 120 scans × 4 beams).
    let sigma = 0.01;
    let s = wall_scenario(json!({"range_sigma_m": sigma}));
    let d = simulate(&s, 11).unwrap();
    assert!(d.scans.len() >= 119, "{} scans in 120 s at 1 Hz", d.scans.len());
    let mut worst: f64 = 0.0;
    let mut residuals = Vec::new();
    for scan in &d.scans {
        for theta_deg in [0.0f64, 20.0, 40.0, 60.0] {
            // The beam pointing θ east of due north, in the scanner's frame.
            let abs = FRAC_PI_2 - theta_deg.to_radians();
            let rel = wrap(abs - scan.yaw_rad);
            let jf = ((rel - scan.angle_min_rad) / scan.angle_step_rad).round();
            if !(0.0..=1080.0).contains(&jf) {
                // Behind the scanner (walking west, 60° east of north is 150° off the heading).
                continue;
            }
            let j = jf as usize;
            let want = 3.0 / theta_deg.to_radians().cos();
            let got = scan.ranges_m.to_vec()[j] as f64;
            let err = got - want;
            worst = worst.max(err.abs());
            residuals.push(err);
            assert!(err.abs() < 5.0 * sigma, "t {} θ {theta_deg}: {got} vs {want}", scan.t_s);
        }
    }
    let n = residuals.len() as f64;
    let mean = residuals.iter().sum::<f64>() / n;
    let std = (residuals.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
    println!("{} readings: mean error {mean:.5} m, std {std:.5} m (σ {sigma}), worst {worst:.4} m", residuals.len());
    // The sample std of ~480 draws is within 15 % of σ with probability > 0.999.
    assert!((std - sigma).abs() < 0.15 * sigma, "std {std}");
}

#[test]
fn tilted_scans_read_the_ground_ahead() {
    // Every scan pitched 20° down from a scanner 1.3 m up: the forward beam meets the ground at
    // h / sin 20° = 1.3 / 0.342 = 3.801 m along the beam (3.572 m ahead, h / tan 20°), before
    // any wall.
    let s = wall_scenario(json!({
        "tilt_probability": 1.0, "tilt_min_deg": 20.0, "tilt_max_deg": 20.0, "range_sigma_m": 0.0, "height_m": 1.3
    }));
    assert_eq!(s.sensors.lrs.height_m, 1.3);
    let d = simulate(&s, 3).unwrap();
    let want = s.sensors.lrs.height_m / 20f64.to_radians().sin();
    assert!(d.scans.len() > 10, "{} scans", d.scans.len());
    for scan in &d.scans {
        assert!((scan.pitch_rad as f64 - 20f64.to_radians()).abs() < 1e-6);
        let forward = scan.ranges_m.to_vec()[540] as f64;
        // Ranges are reported in whole millimetres: within half of one.
        assert!((forward - want).abs() <= 5e-4 + 1e-6, "forward beam {forward} vs {want}");
    }
    println!("forward beam of a 20° tilted scan: {want:.4} m ({} scans)", d.scans.len());
}
