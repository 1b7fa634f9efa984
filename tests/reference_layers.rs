//! The fast engine against the paper-literal reference (`rescuemap::engine::reference`): the
//! six layers H after any window, and the map of Eq. 3/4 for the same weights (and, for the
//! adaptive methods, the same shrinkage toward the prior, `fusion::Shrinkage`).
//!
//! Tolerances, and why:
//! - **H, same labels** (the reference with the engine's square support and 1/256 p(d)): every
//!   term of H is positive, so the engine's f32 arithmetic errs by at most a relative
//!   (2 + 2(2r+1) + bins)·2⁻²⁴ ≈ 2·10⁻⁶ (r = 6 for σ = √3 m in 1 m cells: two f32 tap
//!   roundings per term and one rounding per addition of the separable sums). The test allows
//!   |H − H_ref| ≤ 1e-5·H_ref + 1e-12, five times that; a label missing or added anywhere
//!   changes H by at least e(r, r)·(1/256) ≈ 2·10⁻⁹ absolute and at least 10⁻³ relative at its
//!   own cell, far outside it.
//! - **The map, same weights**: M = Σ w·H sums terms of both signs, so its absolute error is
//!   bounded by the same relative error times Σ|w·H|; a cell may take another class only where
//!   |M_ref − α| ≤ 1e-4·Σ|w·H| (ten times the H tolerance, for the f32 weights and sums of M).
//!   Outside that band the classes must be equal; inside it (M on the boundary to four
//!   digits) either is right.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{Sources, block_drill, corridor_drill};
use rescuemap::drill::Drill;
use rescuemap::engine::reference::{ReferenceLayers, ReferenceOptions, Support, layers_at};
use rescuemap::engine::{Engine, EngineConfig, Layer, Method, Snapshot, build_windows};

fn run(drill: &Drill, method: Method) -> (Engine, Vec<rescuemap::engine::Window>) {
    let config = EngineConfig::for_drill(drill, method).unwrap();
    let (engine, windows) = Engine::run(drill, config).unwrap();
    (engine, windows.windows)
}

/// The largest |H − H_ref| / (1e-5·H_ref + 1e-12) over all cells and layers (≤ 1 passes).
fn layer_error(snap: &Snapshot, reference: &ReferenceLayers) -> f64 {
    let mut worst: f64 = 0.0;
    for l in Layer::ALL {
        for (&fast, &slow) in snap.layers.get(l).iter().zip(reference.get(l)) {
            let e = (fast as f64 - slow).abs() / (1e-5 * slow + 1e-12);
            worst = worst.max(e);
        }
    }
    worst
}

/// Cells whose class differs outside the tolerance band, cells inside the band, and cells with
/// evidence.
fn map_mismatch(snap: &Snapshot, reference: &ReferenceLayers) -> (usize, usize, usize) {
    let (w, wi) = (snap.record.weights, snap.record.indoor_weights);
    let shrink = snap.map.shrinkage;
    let (classes, m, mi) = reference.fuse(&w, &wi, shrink.as_ref());
    let h = |l: Layer, i: usize| reference.get(l)[i];
    // Σ|w·H| of the layers given, and with a shrinkage the same blend of the weights' and the
    // prior's sums as M is of their M.
    let size = |weights: &[f64], prior: Option<(&[f32], f32)>, layers: &[Layer], i: usize| {
        let sum = |ws: &[f64]| layers.iter().zip(ws).map(|(&l, wl)| wl.abs() * h(l, i)).sum::<f64>();
        match prior {
            None => sum(weights),
            Some((p, n0)) => {
                let p: Vec<f64> = p.iter().map(|&v| f64::from(v)).collect();
                let n = p[0] * h(layers[0], i) + p[1] * h(layers[1], i);
                let lambda = if n > 0.0 { n / (n + f64::from(n0)) } else { 0.0 };
                lambda * sum(weights) + (1.0 - lambda) * sum(&p)
            }
        }
    };
    let (mut wrong, mut band, mut observed) = (0, 0, 0);
    for i in 0..classes.len() {
        let indoor = h(Layer::InPo, i) + h(Layer::InPm, i) > h(Layer::Po, i) + h(Layer::Pm, i);
        let (margin, size) = if indoor {
            let prior = shrink.as_ref().map(|s| (&s.prior_indoor[..], s.n0));
            (mi[i] - wi.alpha, size(&[wi.w_po, wi.w_pm], prior, &[Layer::InPo, Layer::InPm], i))
        } else {
            let prior = shrink.as_ref().map(|s| (&s.prior[..], s.n0));
            let layers = [Layer::Po, Layer::Pm, Layer::Co, Layer::Cm];
            (m[i] - w.alpha, size(&[w.w_po, w.w_pm, w.w_co, w.w_cm], prior, &layers, i))
        };
        // The flag itself compares two sums of layers: near a tie it is as uncertain as M.
        let (inside, outside) = (h(Layer::InPo, i) + h(Layer::InPm, i), h(Layer::Po, i) + h(Layer::Pm, i));
        let flag_tie = inside + outside > 0.0 && (inside - outside).abs() <= 1e-4 * (inside + outside);
        // Cells without evidence have M = 0 in both, exactly.
        observed += (size > 0.0) as usize;
        if size > 0.0 && (margin.abs() <= 1e-4 * size || flag_tie) {
            band += 1;
        } else if snap.map.before[i] != classes[i] {
            wrong += 1;
        }
    }
    (wrong, band, observed)
}

fn check(name: &str, drill: &Drill, methods: &[Method], at: &[f64]) {
    for &method in methods {
        let (engine, windows) = run(drill, method);
        let n = engine.len();
        for &f in at {
            let k = ((n - 1) as f64 * f).round() as usize;
            let snap = engine.snapshot(k).unwrap();
            let reference = layers_at(drill, engine.config(), &windows, k, ReferenceOptions::like_engine());
            let err = layer_error(&snap, &reference);
            let (wrong, band, observed) = map_mismatch(&snap, &reference);
            println!(
                "{name} {method} window {k}: H error {err:.3} of tolerance, map {wrong} cells wrong, {band} of {observed} with evidence on the boundary"
            );
            assert!(err <= 1.0, "{name} {method} window {k}: H off by {err} tolerances");
            assert_eq!(wrong, 0, "{name} {method} window {k}: {wrong} cells of another class");
            // The band excuses the cells it holds from the comparison; measured, it holds at
            // most one cell of these drills (1 of 359). More than one cell, and more than one in
            // a hundred of those with evidence, would mean M sits on α across whole regions,
            // where the comparison says nothing.
            assert!(
                band <= (observed / 100).max(1),
                "{name} {method} window {k}: {band} of {observed} cells on the boundary"
            );
        }
    }
}

#[test]
fn the_corridor_layers_and_map_match_the_reference() {
    let (drill, _) = corridor_drill(0.5, 11);
    check("corridor", &drill, &Method::ALL, &[0.3, 1.0]);
}

#[test]
fn the_block_site_layers_and_map_match_the_reference_at_any_window() {
    // 40 windows of six nodes with beacons: trajectories, scans and both comm layers. Windows
    // on, just after and between checkpoints (every 16 windows), so scrubbing is checked too.
    let drill = block_drill(6, 40.0, Sources::clean(), 9).drill;
    check("block", &drill, &[Method::Adaptive, Method::Previous, Method::LogOdds], &[0.0, 0.42, 0.6, 0.8, 1.0]);
}

#[test]
fn indoor_layers_match_the_reference() {
    // The corridor walked indoors with PDR: every label goes to the three σ bins of H̃.
    let (mut drill, _) = corridor_drill(0.2, 3);
    for f in &mut drill.fixes {
        f.indoor = true;
    }
    check("indoor corridor", &drill, &[Method::Adaptive], &[1.0]);
}

#[test]
fn the_paper_literal_disc_and_p_of_d_change_few_cells() {
    // The reference with the paper's 3σ disc and unrounded p(d) against the engine's square and
    // 1/256 steps, for the engine's own weights at the end of the block drill: a measurement of
    // the two departures. The disc drops corner terms of at most e^(−9/2) of a kernel's peak,
    // which decide the sign of M only in the fringe of the evidence, where M is a sum of such
    // tails; p(d) moves by at most 1/512. Where the evidence is not a fringe (Σ|w·H| ≥ 0.1,
    // a tenth of what one label puts on its own cell) at most 1 % of the cells may differ.
    let drill = block_drill(6, 40.0, Sources::clean(), 9).drill;
    let config = EngineConfig::for_drill(&drill, Method::Adaptive).unwrap();
    let windows = build_windows(&drill, &config.window).unwrap().windows;
    let (engine, _) = run(&drill, Method::Adaptive);
    let k = engine.len() - 1;
    let snap = engine.snapshot(k).unwrap();
    for (name, options) in [
        ("disc", ReferenceOptions { support: Support::Disc, ..ReferenceOptions::like_engine() }),
        ("p(d)", ReferenceOptions { exact_p_of_d: true, ..ReferenceOptions::like_engine() }),
        ("both", ReferenceOptions::paper()),
    ] {
        let paper = layers_at(&drill, &config, &windows, k, options);
        let w = snap.record.weights;
        let (classes, _, _) = paper.fuse(&w, &snap.record.indoor_weights, snap.map.shrinkage.as_ref());
        let size = |i: usize| {
            let l = [Layer::Po, Layer::Pm, Layer::Co, Layer::Cm];
            [w.w_po, w.w_pm, w.w_co, w.w_cm].iter().zip(l).map(|(wl, l)| wl.abs() * paper.get(l)[i]).sum::<f64>()
        };
        let (mut fringe, mut core, mut core_cells) = (0, 0, 0);
        for (i, (class, fast)) in classes.iter().zip(&snap.map.before).enumerate() {
            let solid = size(i) >= 0.1;
            core_cells += solid as usize;
            if class != fast {
                if solid { core += 1 } else { fringe += 1 }
            }
        }
        assert!(core_cells > 0, "{name}: no cell with evidence");
        let share = core as f64 / core_cells as f64;
        println!(
            "{name}: {core} of {core_cells} cells with evidence differ ({share:.4}), and {fringe} in the fringe (of {} cells)",
            classes.len()
        );
        assert!(share <= 0.01, "{name}: {share}");
    }
}
