//! Timings of the simulator (ignored by default: run with
//! `cargo test --release --no-default-features --test sim_timing -- --ignored --nocapture`).
//! They print and assert nothing about time.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use rescuemap::rng::Rng;
use rescuemap::sim::{Scenario, Site, simulate};

fn load(name: &str) -> Scenario {
    let p = format!("{}/scenarios/{name}.json", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_json(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
#[ignore = "a timing that prints, not a test: run with --ignored --nocapture"]
fn time_field_b_600_s() {
    for rate_hz in [1.0, 40.0] {
        let mut s = load("field-b");
        s.sensors.lrs.rate_hz = rate_hz;
        let t0 = Instant::now();
        let d = simulate(&s, 1).unwrap();
        let el = t0.elapsed();
        let beams: usize = d.scans.iter().map(|s| s.ranges_m.len()).sum();
        println!(
            "field-b 600 s, scans at {rate_hz} Hz: {:.2} s ({} fixes, {} beacon rows, {} scans, {:.0} MB of ranges)",
            el.as_secs_f64(),
            d.fixes.len(),
            d.beacons.len(),
            d.scans.len(),
            beams as f64 * 4.0 / 1e6
        );
    }
}

#[test]
#[ignore = "a timing that prints, not a test: run with --ignored --nocapture"]
fn time_1000_scans() {
    let s = load("field-b");
    let site = Site::new(&s).unwrap();
    // 1000 scans of 1081 beams from random points on the paths, random headings.
    let mut rng = Rng::new(1);
    let at = |id: &str| s.paths.vertices.iter().find(|v| v.id == id).unwrap().xy;
    let edges: Vec<([f64; 2], [f64; 2])> =
        s.paths.edges.iter().flat_map(|c| c.windows(2).map(|w| (at(&w[0]), at(&w[1]))).collect::<Vec<_>>()).collect();
    let poses: Vec<([f64; 2], f64)> = (0..1000)
        .map(|_| {
            let (a, b) = edges[rng.below(edges.len())];
            let f = rng.uniform();
            ([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])], rng.range(-3.2, 3.2))
        })
        .collect();
    let t0 = Instant::now();
    let mut hits = 0usize;
    for &(xy, yaw) in &poses {
        hits += site.scan_ranges(xy, yaw).iter().filter(|r| **r > 0.0).count();
    }
    let el = t0.elapsed().as_secs_f64();
    println!(
        "1000 scans × 1081 beams, fan sweep: {:.1} ms ({:.0} ns per beam, {:.1} % returns)",
        el * 1e3,
        el * 1e9 / 1_081_000.0,
        hits as f64 / 10_810.0
    );
    // The same beams one by one through the grid (DDA), as `cast_ray` does (with a sin/cos per
    // beam that the scan path avoids).
    let t0 = Instant::now();
    let mut dda_hits = 0usize;
    for &(xy, yaw) in &poses {
        for j in 0..1081 {
            let a = yaw + (-135.0f64 + 0.25 * j as f64).to_radians();
            dda_hits += site.cast_ray(xy, a, 30.0).is_some_and(|r| r < 30.0) as usize;
        }
    }
    let el = t0.elapsed().as_secs_f64();
    println!(
        "1000 scans × 1081 beams, per-beam DDA: {:.1} ms ({:.0} ns per beam, {dda_hits} returns)",
        el * 1e3,
        el * 1e9 / 1_081_000.0
    );
}
