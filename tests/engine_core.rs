//! The engine's core behaviour, natively and in the browser (wasm-bindgen-test in headless
//! Chromium runs this file too): every method maps a scanned corridor, scrubbing back gives the
//! state of an engine that stopped there, and the same logs and seed give the same bits.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{Sources, block_drill, corridor_drill};
use rescuemap::engine::{CellClass, Engine, EngineConfig, FusedMap, Method, Snapshot, build_windows};

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;
#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

/// Prints natively and to the browser console (which the test runner shows).
macro_rules! say {
    ($($t:tt)*) => {{
        #[cfg(target_arch = "wasm32")]
        wasm_bindgen_test::console_log!($($t)*);
        #[cfg(not(target_arch = "wasm32"))]
        println!($($t)*);
    }};
}

fn run(drill: &rescuemap::drill::Drill, method: Method, seed: u64) -> Engine {
    let mut config = EngineConfig::for_drill(drill, method).unwrap();
    config.seed = seed;
    Engine::run(drill, config).unwrap().0
}

/// Share of cells with centres in [x0, x1] × [y0, y1] that have class `class`.
fn share(map: &FusedMap, x: [f64; 2], y: [f64; 2], class: CellClass) -> f64 {
    let g = map.grid;
    let (mut n, mut hit) = (0, 0);
    for i in 0..g.len() {
        let (cx, cy) = g.coords(i);
        let c = g.world_from_cell(cx, cy);
        if c[0] >= x[0] && c[0] <= x[1] && c[1] >= y[0] && c[1] <= y[1] {
            n += 1;
            hit += (map.after[i] == class) as usize;
        }
    }
    hit as f64 / n as f64
}

#[test]
fn every_method_maps_the_scanned_corridor() {
    // GPS error 0.5 m, so even the LRS-free method's trajectory band (±3σ) stays inside the 6 m
    // corridor. Checked, away from the ends of the walk (x ∈ [8, 32]): the corridor's middle
    // 2 m (y ∈ [2, 4]) at least 95 % movable, and the first 2 m into each wall at least 85 %
    // obstacle. Over seeds 11–40 every method had the corridor 100 % movable and both walls at
    // least 95.8 % obstacle but for seed 12, where anti-aliasing cleared five cells of the
    // north wall's first row (a scan placed half a metre into it; adaptive and empirical
    // 89.6 %, the map before anti-aliasing 100 %). The occupancy-grid baseline loses a cell or
    // so of the first wall row on some seeds (97.9 %): its beams at grazing incidence run
    // inside it when the pose is off by a few decimetres and clear it (the Eq. 1 layers
    // outweigh those labels, the log-odds update does not).
    let mut failures = Vec::new();
    for seed in [11, 12, 13] {
        let (drill, _) = corridor_drill(0.5, seed);
        for method in Method::ALL {
            let engine = run(&drill, method, 1);
            let snap = engine.snapshot(engine.len() - 1).unwrap();
            let corridor = share(&snap.map, [8.0, 32.0], [2.0, 4.0], CellClass::Movable);
            let south = share(&snap.map, [8.0, 32.0], [-2.0, -0.5], CellClass::Obstacle);
            let north = share(&snap.map, [8.0, 32.0], [6.5, 8.0], CellClass::Obstacle);
            say!("seed {seed}, {method}: corridor movable {corridor:.3}, south wall {south:.3}, north wall {north:.3}");
            if corridor < 0.95 || south < 0.85 || north < 0.85 {
                failures.push((seed, method));
            }
        }
    }
    assert!(failures.is_empty(), "methods that missed the corridor: {failures:?}");
}

fn same(a: &Snapshot, b: &Snapshot) -> bool {
    a.layers == b.layers && a.map == b.map && a.record == b.record
}

#[test]
fn scrubbing_back_equals_an_engine_that_stopped_there() {
    // 100 windows of the block site; checkpoints every 16 windows, so the windows checked sit
    // on a checkpoint (0, 32), just after one (17), just before one (47) and in between (70).
    let drill = block_drill(6, 100.0, Sources::clean(), 9).drill;
    for method in [Method::Adaptive, Method::Previous] {
        let config = EngineConfig::for_drill(&drill, method).unwrap();
        let windows = build_windows(&drill, &config.window).unwrap();
        let mut full = Engine::new(config.clone());
        for w in &windows.windows {
            full.ingest(&drill, w);
        }
        for k in [0usize, 17, 32, 47, 70] {
            let mut short = Engine::new(config.clone());
            for w in &windows.windows[..=k] {
                short.ingest(&drill, w);
            }
            let a = full.snapshot(k).unwrap();
            let b = short.snapshot(k).unwrap();
            assert!(same(&a, &b), "{method}: window {k} differs after scrubbing back");
        }
        assert!(full.snapshot(windows.windows.len()).is_none());
    }
}

#[test]
fn ingesting_in_parts_equals_ingesting_whole_windows() {
    // Budgets of one scan (a step per node), two scans, and more than a window holds.
    let drill = block_drill(6, 40.0, Sources::clean(), 5).drill;
    for method in [Method::Adaptive, Method::Empirical] {
        let config = EngineConfig::for_drill(&drill, method).unwrap();
        let windows = build_windows(&drill, &config.window).unwrap();
        let whole = Engine::run(&drill, config.clone()).unwrap().0;
        for budget in [1usize, 2, 1000] {
            let mut parts = Engine::new(config.clone());
            let mut steps = 0;
            for w in &windows.windows {
                loop {
                    steps += 1;
                    let done = parts.ingest_part(&drill, w, budget);
                    // A window half-ingested is not yet a window of the engine.
                    assert_eq!(parts.len(), w.k + done as usize);
                    if done {
                        break;
                    }
                }
            }
            let last = whole.len() - 1;
            assert_eq!(parts.records(), whole.records(), "{method}, budget {budget}");
            assert!(same(&parts.snapshot(last).unwrap(), &whole.snapshot(last).unwrap()));
            say!("{method}, budget {budget}: {steps} steps for {} windows", windows.windows.len());
            if budget == 1 {
                assert!(steps >= 6 * windows.windows.len(), "one step per node");
            }
        }
    }
}

#[test]
fn the_same_logs_and_seed_give_the_same_bits() {
    let drill = block_drill(6, 60.0, Sources::clean(), 4).drill;
    let a = run(&drill, Method::Adaptive, 7);
    let b = run(&drill, Method::Adaptive, 7);
    let c = run(&drill, Method::Adaptive, 8);
    let last = a.len() - 1;
    assert!(same(&a.snapshot(last).unwrap(), &b.snapshot(last).unwrap()));
    assert_eq!(a.records(), b.records());
    // The Gaussian filter draws nothing, so the seed does not move its estimate; the particle
    // filter's seed draws other particles, and its estimates differ.
    assert_eq!(a.records()[last].outdoor.map, c.records()[last].outdoor.map);
    let particles = |seed| {
        let mut config = EngineConfig::for_drill(&drill, Method::Adaptive).unwrap();
        config.set("filter.kind", "particles").unwrap();
        config.seed = seed;
        Engine::run(&drill, config).unwrap().0
    };
    let (p7, p8) = (particles(7), particles(8));
    assert_ne!(p7.records()[last].outdoor.map, p8.records()[last].outdoor.map);
    let h = fingerprint(&a.snapshot(last).unwrap());
    say!("map fingerprint {h:016x}");
    // The same value natively and in the browser (this file runs in both): all transcendental
    // functions go through libm and all randomness through the seeded Rng, so the bits agree
    // across platforms. It changes whenever the engine's results do; then the native run prints
    // the new value to put here, and the browser run checks it.
    assert_eq!(h, FINGERPRINT, "map fingerprint {h:016x}, expected {FINGERPRINT:016x}");
    // Without the shrinkage toward the prior (n0 = 0) the map is Eq. 3 and 4 as the paper has
    // them, the bits the engine gave before the shrinkage existed.
    let mut config = EngineConfig::for_drill(&drill, Method::Adaptive).unwrap();
    config.set("fusion.shrink_n0", "0").unwrap();
    let plain = Engine::run(&drill, config).unwrap().0;
    let h = fingerprint(&plain.snapshot(last).unwrap());
    assert_eq!(h, FINGERPRINT_EQ3, "map fingerprint {h:016x} with n0 = 0, expected {FINGERPRINT_EQ3:016x}");
}

/// [`fingerprint`] of the adaptive map and weights of the block drill above.
const FINGERPRINT: u64 = 0x4cc6_e1d2_5b9e_a6f7;
/// The same with `fusion.shrink_n0=0`.
const FINGERPRINT_EQ3: u64 = 0x91c5_d01d_7203_7ec0;

#[test]
fn the_shrinkage_touches_the_adaptive_map_only() {
    // `empirical` and `logodds` build their maps from fixed weights: n0 changes nothing there.
    let drill = block_drill(6, 30.0, Sources::clean(), 4).drill;
    for method in [Method::Empirical, Method::LogOdds] {
        let with = |n0: &str| {
            let mut config = EngineConfig::for_drill(&drill, method).unwrap();
            config.set("fusion.shrink_n0", n0).unwrap();
            let engine = Engine::run(&drill, config).unwrap().0;
            engine.snapshot(engine.len() - 1).unwrap()
        };
        let (a, b) = (with("0"), with("5"));
        assert!(same(&a, &b), "{method}: the map moved with n0");
        assert_eq!(a.map.shrinkage, None);
    }
}

/// FNV-1a over the map classes and the weights' bits.
fn fingerprint(s: &Snapshot) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |b: u8| {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    };
    for c in &s.map.after {
        eat(*c as u8);
    }
    for v in [
        s.record.weights.w_po,
        s.record.weights.w_pm,
        s.record.weights.w_co,
        s.record.weights.w_cm,
        s.record.weights.alpha,
    ] {
        for b in v.to_bits().to_le_bytes() {
            eat(b);
        }
    }
    h
}
