//! The beacon radio: line of sight against blocked links at the same distance, and, over a
//! whole drill, both failures in the open and successes through buildings at the rates the
//! propagation model predicts.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use rescuemap::rng::Rng;
use rescuemap::sim::{Scenario, Site, simulate_run};
use serde_json::json;

/// A 20 m × 10 m building and a 3 m thick one, in open ground.
fn test_site() -> Site {
    let s = json!({
        "name": "radio",
        "bounds": {"min_x": 0, "min_y": -40, "max_x": 160, "max_y": 40},
        "duration_s": 10,
        "buildings": [
            {"name": "big", "outline": [[40, -5], [60, -5], [60, 5], [40, 5]]},
            {"name": "thin", "outline": [[100, -20], [103, -20], [103, 20], [100, 20]]}
        ],
        "paths": {"vertices": [{"id": "a", "xy": [10, 30]}, {"id": "b", "xy": [150, 30]}], "edges": [["a", "b"]]},
        "team": {"nodes": 2, "lrs_nodes": 0}
    });
    Site::new(&Scenario::from_json(&s.to_string()).unwrap()).unwrap()
}

/// Share of `n` beacons decoded, drawing the shadowing as the simulator does.
fn empirical(p_margin_db: f64, sigma_db: f64, n: usize, rng: &mut Rng) -> f64 {
    (0..n).filter(|_| p_margin_db + sigma_db * rng.normal() > 0.0).count() as f64 / n as f64
}

#[test]
fn line_of_sight_and_blocked_links_at_the_same_distance() {
    let site = test_site();
    let sigma = 3.0;
    let mut rng = Rng::new(1);
    let n = 20_000;
    // Mean margin 27·log10(50/d) dB in the open (n = 2.7, range 50 m), minus 8 dB per outer
    // wall; p = Φ(margin / 3 dB). Four standard errors of a share of 20 000 are ≤ 0.014.
    let cases = [
        ("open, 30 m", [35.0, 20.0], [65.0, 20.0], 0u32, 27.0 * (50.0f64 / 30.0).log10()),
        ("through the 20 m building, 30 m", [35.0, 0.0], [65.0, 0.0], 2, 27.0 * (50.0f64 / 30.0).log10() - 16.0),
        ("open, 13 m", [95.0, 30.0], [108.0, 30.0], 0, 27.0 * (50.0f64 / 13.0).log10()),
        ("through the 3 m building, 13 m", [95.0, 0.0], [108.0, 0.0], 2, 27.0 * (50.0f64 / 13.0).log10() - 16.0),
        ("open, 45 m", [20.0, 30.0], [65.0, 30.0], 0, 27.0 * (50.0f64 / 45.0).log10()),
    ];
    let mut rates = Vec::new();
    for (label, a, b, walls, want_margin) in cases {
        let link = site.link(a, b);
        let rate = empirical(link.margin_db, sigma, n, &mut rng);
        println!(
            "{label:<34} walls {} margin {:+6.2} dB  p {:.4}  decoded {:.4} of {n}",
            link.walls.count, link.margin_db, link.p_receive, rate
        );
        assert_eq!(link.walls.count, walls, "{label}");
        assert!(link.detour.is_none(), "{label}: no single corner sees both ends");
        assert!((link.margin_db - want_margin).abs() < 1e-9, "{label}");
        let se = (link.p_receive * (1.0 - link.p_receive) / n as f64).sqrt();
        assert!((rate - link.p_receive).abs() <= 4.0 * se + 1e-4, "{label}: {rate} vs {}", link.p_receive);
        rates.push(rate);
    }
    // At 30 m the building turns a 97.7 % link into a 0.04 % one; the thin building at 13 m
    // still lets about half of the beacons through (an "unexpected success"), and at 45 m in
    // the open about a third of the beacons are lost (a "failure in the open").
    assert!(rates[0] > 0.97 && rates[1] < 0.002);
    assert!(rates[3] > 0.4 && rates[3] < 0.55);
    assert!(rates[4] > 0.6 && rates[4] < 0.7);
}

#[test]
fn a_link_that_grazes_a_corner_gets_through_by_diffraction() {
    let site = test_site();
    // From (50, 5.3) to (70, 4.6) the line dips under the big building's top wall (y = 5)
    // for its last 1.4 m and leaves through the east wall: two outer walls, 16 dB. The path
    // over the corner at (60, 5) is under a millimetre longer: ν ≈ 0.16 and J(ν) ≈ 7.4 dB, so
    // the 20 m link keeps most of its 10.7 dB line-of-sight margin (p ≈ 0.9 against 0.04
    // through the walls alone).
    let link = site.link([50.0, 5.3], [70.0, 4.6]);
    let (len, loss) = link.detour.expect("the corner sees both ends");
    println!(
        "grazing link: walls {}, detour {len:.4} m with {loss:.2} dB, margin {:+.2} dB, p {:.3}",
        link.walls.count, link.margin_db, link.p_receive
    );
    assert_eq!(link.walls.count, 2);
    assert!(loss > 6.0 && loss < 12.0, "knife-edge loss {loss}");
    let direct = 27.0 * (50.0f64 / link.distance_m).log10() - 16.0;
    assert!(link.margin_db > direct + 3.0, "the detour adds power");
    assert!(link.p_receive > 0.5);
    let mut rng = Rng::new(2);
    let rate = empirical(link.margin_db, 3.0, 20_000, &mut rng);
    println!(
        "decoded {rate:.3} of 20 000 beacons (through two walls alone: p {:.3})",
        0.5 * libm::erfc(-direct / (3.0 * std::f64::consts::SQRT_2))
    );
}

#[test]
fn a_drill_has_failures_in_the_open_and_successes_through_buildings() {
    // Field (b), 600 s, 15 nodes: every (beacon, other node) pair within R_C = 50 m is either
    // line of sight or blocked by at least one wall. The decoded share of each class must
    // match the model's mean chance for the pairs of that class within 4 standard errors, and
    // neither class is all-or-nothing.
    let p = format!("{}/scenarios/field-b.json", env!("CARGO_MANIFEST_DIR"));
    let mut s = Scenario::from_json(&std::fs::read_to_string(p).unwrap()).unwrap();
    s.sensors.lrs.rate_hz = 0.01;
    let site = Site::new(&s).unwrap();
    let run = simulate_run(&s, 3).unwrap();
    let d = &run.drill;
    let n = d.nodes.len();
    // (pairs, decoded, sum of p, sum of p(1 − p)) for open / blocked, in 10 m bands.
    let mut bands = vec![[[0.0f64; 4]; 2]; 8];
    let mut i = 0;
    while i < d.beacons.len() {
        let tx = d.beacons[i];
        let mut got = vec![false; n];
        let mut j = i + 1;
        while j < d.beacons.len()
            && d.beacons[j].receiver.is_some()
            && d.beacons[j].seq == tx.seq
            && d.beacons[j].sender == tx.sender
        {
            got[d.beacons[j].receiver.unwrap() as usize] = true;
            j += 1;
        }
        let a = run.tracks[tx.sender as usize].position_at(tx.t_s());
        for (r, track) in run.tracks.iter().enumerate() {
            if r == tx.sender as usize {
                continue;
            }
            let b = track.position_at(tx.t_s());
            let link = site.link(a, b);
            let band = (link.distance_m / 10.0) as usize;
            if band < bands.len() {
                let c = &mut bands[band][(link.walls.count > 0) as usize];
                c[0] += 1.0;
                c[1] += got[r] as u8 as f64;
                c[2] += link.p_receive;
                c[3] += link.p_receive * (1.0 - link.p_receive);
            }
        }
        i = j;
    }
    println!("distance   open: pairs decoded (model)   blocked: pairs decoded (model)");
    for (k, b) in bands.iter().enumerate() {
        let share = |c: &[f64; 4]| if c[0] > 0.0 { (c[1] / c[0], c[2] / c[0]) } else { (f64::NAN, f64::NAN) };
        let (o, om) = share(&b[0]);
        let (x, xm) = share(&b[1]);
        println!(
            "{:>3}-{:<3} m  {:>7} {:>6.3} ({:.3})       {:>7} {:>6.3} ({:.3})",
            k * 10,
            k * 10 + 10,
            b[0][0],
            o,
            om,
            b[1][0],
            x,
            xm
        );
    }
    let within = |class: usize| {
        let mut c = [0.0; 4];
        for b in &bands[..5] {
            for k in 0..4 {
                c[k] += b[class][k];
            }
        }
        c
    };
    let (open, blocked) = (within(0), within(1));
    let fail_open = 1.0 - open[1] / open[0];
    let pass_blocked = blocked[1] / blocked[0];
    println!(
        "within 50 m: {:.0} open pairs, {:.1} % lost; {:.0} blocked pairs, {:.1} % decoded",
        open[0],
        100.0 * fail_open,
        blocked[0],
        100.0 * pass_blocked
    );
    for (name, c) in [("open", open), ("blocked", blocked)] {
        let tol = 4.0 * c[3].sqrt();
        assert!((c[1] - c[2]).abs() < tol, "{name}: decoded {} vs expected {:.0} ± {tol:.0}", c[1], c[2]);
    }
    assert!(fail_open > 0.05, "failures in the open: {fail_open}");
    assert!(pass_blocked > 0.01, "successes through obstacles: {pass_blocked}");
    assert!(pass_blocked < 0.5 * (1.0 - fail_open), "buildings must still block most beacons");
}
