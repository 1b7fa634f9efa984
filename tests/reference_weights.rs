//! The reference's brute-force weight search (in place of the filter of Eq. 5) on the
//! block site where one source is made untrustworthy: the best grid point must lean on the
//! other source, which is where the filter is checked to move (`tests/engine_methods.rs`,
//! over 200 s; it is printed here at the same window for comparison, not checked: 60 windows
//! are too few for the random walk to get there from a uniform start on every seed).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{Sources, block_drill};
use rescuemap::engine::reference::{ReferenceOptions, search_weights, weight_grid};
use rescuemap::engine::{Engine, EngineConfig, Method, build_windows};

#[test]
fn the_grid_optimum_leans_on_the_trustworthy_source() {
    // 60 windows of eight nodes, the simplex Σw = 4 in steps of 0.5 (165 points), α = 0 as the
    // filter holds it. The LRS share (w_p:o + w_p:m)/4 of the best point: above ½ when the
    // communication logs are noise, below ½ when the scans are.
    let grid = weight_grid(0.5, &[0.0]);
    assert_eq!(grid.len(), 165);
    for (seed, noisy_comm, want_lrs) in
        [2, 3, 4].into_iter().flat_map(|seed| [(seed, true, true), (seed, false, false)])
    {
        let sources = Sources { comm_noise: noisy_comm, lrs_noise: !noisy_comm, ..Sources::clean() };
        let drill = block_drill(8, 60.0, sources, seed).drill;
        let config = EngineConfig::for_drill(&drill, Method::Adaptive).unwrap();
        let windows = build_windows(&drill, &config.window).unwrap().windows;
        let k = windows.len() - 1;
        let search = search_weights(&drill, &config, &windows, k, &grid, ReferenceOptions::like_engine());
        let share = (search.best[0] + search.best[1]) / 4.0;
        println!(
            "seed {seed}, noisy {}: best {:?}, LRS share {share:.3}",
            if noisy_comm { "comm" } else { "LRS" },
            search.best
        );
        assert_eq!(share > 0.5, want_lrs, "seed {seed}: LRS share {share}");
        let (engine, _) = Engine::run(&drill, config.clone()).unwrap();
        let est = engine.records()[k].outdoor.map;
        println!("  filter at the same window: {est:?}, LRS share {:.3}", (est[0] + est[1]) / 4.0);
    }
}
