//! Position fixes: GPS error statistics outdoors, PDR error statistics indoors, and the
//! "unknown" state of nodes without PDR indoors.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use rescuemap::sim::{IndoorAccess, Scenario, simulate_run};

fn load(name: &str) -> Scenario {
    let p = format!("{}/scenarios/{name}.json", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_json(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// Per-axis errors (fix − truth) of the fixes with a position, indoor or outdoor.
fn errors(s: &Scenario, seed: u64, indoor: bool) -> Vec<[f64; 2]> {
    let run = simulate_run(s, seed).unwrap();
    run.drill
        .fixes
        .iter()
        .filter(|f| f.indoor == indoor)
        .filter_map(|f| {
            let xy = f.xy?;
            let t = run.tracks[f.node as usize].position_at(f.t_s);
            Some([xy[0] - t[0], xy[1] - t[1]])
        })
        .collect()
}

fn moments(e: &[[f64; 2]], axis: usize) -> (f64, f64) {
    let n = e.len() as f64;
    let mean = e.iter().map(|v| v[axis]).sum::<f64>() / n;
    let var = e.iter().map(|v| (v[axis] - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

#[test]
fn white_gps_error_has_the_configured_per_axis_std() {
    // Field (b) is all outdoors: 15 nodes × 601 fixes = 9015 independent draws per axis.
    let s = load("field-b");
    let sigma = s.sensors.gps.sigma_m;
    let e = errors(&s, 21, false);
    let n = e.len() as f64;
    assert_eq!(e.len(), 15 * 601);
    // Standard errors: σ/√n for the mean, σ/√(2n) for the std; 4 of them is a chance of
    // 6e-5 of a false failure per check.
    let (se_mean, se_std) = (sigma / n.sqrt(), sigma / (2.0 * n).sqrt());
    for axis in 0..2 {
        let (mean, std) = moments(&e, axis);
        println!(
            "axis {axis}: mean {mean:+.3} m (±{:.3}), std {std:.3} m (σ {sigma}, ±{:.3})",
            4.0 * se_mean,
            4.0 * se_std
        );
        assert!(mean.abs() < 4.0 * se_mean, "axis {axis} mean {mean}");
        assert!((std - sigma).abs() < 4.0 * se_std, "axis {axis} std {std}");
    }
    // Radial: E[r²] = 2σ², so the RMS radial error is σ√2 = 7.07 m for σ = 5 m; the sample
    // mean of r² has a standard error of 2σ²/√n (r² is exponential with mean 2σ²).
    let ms = e.iter().map(|v| v[0] * v[0] + v[1] * v[1]).sum::<f64>() / n;
    let rms = ms.sqrt();
    println!("radial RMS {rms:.3} m (σ√2 = {:.3} m)", sigma * 2f64.sqrt());
    assert!((ms - 2.0 * sigma * sigma).abs() < 4.0 * 2.0 * sigma * sigma / n.sqrt(), "mean r² {ms}");
}

#[test]
fn gauss_markov_gps_error_keeps_the_std_and_is_correlated() {
    // 80 % of the variance in a Gauss-Markov part with τ = 30 s: lag-1 (1 s) correlation
    // 0.8·e^(−1/30) = 0.774. Correlated draws are worth fewer samples: n_eff ≈ n·(1 − ρ)/(1 + ρ)
    // with ρ = e^(−1/30) for the correlated part, so the tolerances below use that n_eff.
    let mut s = load("field-b");
    s.sensors.gps.correlated_fraction = 0.8;
    s.sensors.gps.correlation_s = 30.0;
    s.team.nodes = 40;
    s.team.lrs_nodes = 0;
    s.duration_s = 3600.0;
    // Only the fixes matter here: one beacon an hour keeps the radio out of the way.
    s.radio.beacon_interval_s = 3600.0;
    let sigma = s.sensors.gps.sigma_m;
    let run = simulate_run(&s, 5).unwrap();
    let mut per_node: Vec<Vec<[f64; 2]>> = vec![Vec::new(); 40];
    for f in &run.drill.fixes {
        let t = run.tracks[f.node as usize].position_at(f.t_s);
        let xy = f.xy.unwrap();
        per_node[f.node as usize].push([xy[0] - t[0], xy[1] - t[1]]);
    }
    let all: Vec<[f64; 2]> = per_node.iter().flatten().copied().collect();
    let n = all.len() as f64;
    let rho = (-1.0f64 / 30.0).exp();
    let n_eff = n * (1.0 - rho) / (1.0 + rho);
    for axis in 0..2 {
        let (mean, std) = moments(&all, axis);
        let (tol_mean, tol_std) = (4.0 * sigma / n_eff.sqrt(), 4.0 * sigma / (2.0 * n_eff).sqrt());
        println!(
            "axis {axis}: mean {mean:+.3} (±{tol_mean:.3}), std {std:.3} (σ {sigma}, ±{tol_std:.3}), n {n}, n_eff {n_eff:.0}"
        );
        assert!(mean.abs() < tol_mean, "mean {mean}");
        assert!((std - sigma).abs() < tol_std, "std {std}");
    }
    let (mut num, mut den) = (0.0, 0.0);
    for e in &per_node {
        for w in e.windows(2) {
            num += w[0][0] * w[1][0];
            den += w[0][0] * w[0][0];
        }
    }
    let lag1 = num / den;
    let want = 0.8 * rho;
    println!("lag-1 correlation {lag1:.3} (0.8·e^(−1/30) = {want:.3})");
    assert!((lag1 - want).abs() < 0.03, "lag-1 {lag1}");
}

#[test]
fn pdr_error_indoors_has_about_the_configured_std() {
    // Every node of the campus carries an LRS and so walks the corridors with PDR; 3600 s
    // give some 300 reset stretches. The drift is calibrated so that its time-averaged
    // variance plus the white part's is σ² per axis; with a few hundred independent drift
    // draws the std is known to about ±10 %, so 20 % is the bound.
    let mut s = load("campus-indoor");
    s.team.lrs_nodes = s.team.nodes;
    s.duration_s = 3600.0;
    s.radio.beacon_interval_s = 3600.0;
    s.sensors.lrs.rate_hz = 0.01;
    let sigma = s.sensors.pdr.sigma_m;
    let e = errors(&s, 9, true);
    assert!(e.len() > 2000, "{} indoor fixes", e.len());
    for axis in 0..2 {
        let (mean, std) = moments(&e, axis);
        println!("PDR axis {axis}: {} fixes, mean {mean:+.4} m, std {std:.4} m (σ {sigma})", e.len());
        assert!(mean.abs() < 0.2 * sigma, "mean {mean}");
        assert!((std - sigma).abs() < 0.2 * sigma, "std {std}");
    }
    let rms = (e.iter().map(|v| v[0] * v[0] + v[1] * v[1]).sum::<f64>() / e.len() as f64).sqrt();
    println!("PDR radial RMS {rms:.4} m (σ√2 = {:.4})", sigma * 2f64.sqrt());
}

#[test]
fn nodes_without_pdr_are_position_blind_indoors() {
    // With indoor access for all, the 7 nodes without an LRS also walk the corridors: their
    // fixes there are "unknown" (no xy) with the indoor flag, as Section III-B says; the LRS
    // nodes' indoor fixes all have a position; outdoor fixes always do.
    let mut s = load("campus-indoor");
    s.team.indoor_access = IndoorAccess::All;
    s.duration_s = 1200.0;
    let run = simulate_run(&s, 4).unwrap();
    let d = &run.drill;
    let blind = d.fixes.iter().filter(|f| f.indoor && !d.nodes[f.node as usize].lrs).collect::<Vec<_>>();
    let pdr = d.fixes.iter().filter(|f| f.indoor && d.nodes[f.node as usize].lrs).collect::<Vec<_>>();
    println!("{} blind indoor fixes, {} PDR fixes", blind.len(), pdr.len());
    assert!(!blind.is_empty() && blind.iter().all(|f| f.xy.is_none()));
    assert!(!pdr.is_empty() && pdr.iter().all(|f| f.xy.is_some()));
    assert!(d.fixes.iter().filter(|f| !f.indoor).all(|f| f.xy.is_some()));
}
