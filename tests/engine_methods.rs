//! The engine on hand-made drills: communication logs move M the way Section IV-B says, the
//! adaptive weights follow the trustworthy source, and anti-aliasing puts a displaced scan
//! back. (The corridor and scrubbing tests are in `engine_core.rs`, which also runs in the
//! browser.)
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{Sources, block_drill};
use rescuemap::drill::{BeaconEvent, Bounds, Drill, DrillConfig, NodeInfo, PositionFix};
use rescuemap::engine::{Engine, EngineConfig, Layer, Method, normals, surface};

fn run(drill: &Drill, method: Method, seed: u64) -> Engine {
    let mut config = EngineConfig::for_drill(drill, method).unwrap();
    config.seed = seed;
    Engine::run(drill, config).unwrap().0
}

/// Two static nodes `d` metres apart on the x axis, beaconing once a second for 10 s.
fn pair_drill(d: f64, heard: bool) -> Drill {
    let mut drill = Drill {
        config: DrillConfig {
            bounds: Some(Bounds { min_x: -10.0, min_y: -10.0, max_x: 60.0, max_y: 10.0 }),
            ..DrillConfig::default()
        },
        nodes: vec![NodeInfo { name: "a".into(), lrs: false }, NodeInfo { name: "b".into(), lrs: false }],
        ..Drill::default()
    };
    for s in 0..10 {
        let t = s as f64;
        drill.fixes.push(PositionFix { t_s: t, node: 0, xy: Some([0.0, 0.0]), indoor: false });
        drill.fixes.push(PositionFix { t_s: t, node: 1, xy: Some([d, 0.0]), indoor: false });
        let t_ms = s * 1000 + 500;
        drill.beacons.push(BeaconEvent { t_ms, sender: 0, seq: s as u32, receiver: None });
        if heard {
            drill.beacons.push(BeaconEvent { t_ms: t_ms + 1, sender: 0, seq: s as u32, receiver: Some(1) });
        }
    }
    drill.sort();
    drill
}

#[test]
fn a_heard_link_lowers_m_and_an_unheard_one_raises_it_by_p_of_d() {
    let at = |e: &Engine, xy: [f64; 2]| {
        let s = e.snapshot(e.len() - 1).unwrap();
        let i = s.map.grid.index_at(xy).unwrap();
        (s.layers.get(Layer::Co)[i], s.layers.get(Layer::Cm)[i], s.map.m_outdoor[i])
    };
    // A heard 30 m link: H_c:m > 0 and H_c:o = 0 at its middle, so M < 0 there; a cell 8 m
    // off the link (beyond the 3σ = 5.2 m kernel) is untouched.
    let heard = run(&pair_drill(30.0, true), Method::Empirical, 1);
    let (co, cm, m) = at(&heard, [15.0, 0.0]);
    assert!(cm > 0.0 && co == 0.0 && m < 0.0, "heard: co {co} cm {cm} m {m}");
    assert_eq!(at(&heard, [15.0, 8.0]).1, 0.0);
    // Unheard links 10 m and 40 m long: p(d) = 0.8 and 0.2. Away from the ends, H_c:o along a
    // straight link is p(d) times nearly the same kernel sum, so the ratio at the middles is
    // that of p(d), kept in 1/256 steps: 205/51 = 4.020, within 0.5 % (the kernel sums at the
    // two middles differ by a little: 4.014 measured).
    let short = run(&pair_drill(10.0, false), Method::Empirical, 1);
    let long = run(&pair_drill(40.0, false), Method::Empirical, 1);
    let (co_short, _, m_short) = at(&short, [5.0, 0.0]);
    let (co_long, _, m_long) = at(&long, [20.0, 0.0]);
    assert!(m_short > 0.0 && m_long > 0.0);
    let ratio = co_short / co_long;
    println!("H_c:o short {co_short:.4} long {co_long:.4} ratio {ratio:.4}");
    let want = 205.0 / 51.0;
    assert!((ratio - want).abs() < 0.005 * want, "ratio {ratio}, p(d) ratio {want}");
}

fn lrs_share(e: &Engine) -> f64 {
    let r = &e.records()[e.len() - 1].outdoor;
    // Normalised weights on the simplex Σw = 4: the LRS (position) share of it.
    (r.map[0] + r.map[1]) / 4.0
}

#[test]
fn adaptive_weights_move_toward_the_trustworthy_source() {
    // Three seeds each way; every one must move the LRS share of the weights past the neutral
    // ½ in the right direction (the filter starts uniform on the simplex).
    for seed in [1u64, 2, 3] {
        let good_lrs = block_drill(8, 200.0, Sources { comm_noise: true, ..Sources::clean() }, seed).drill;
        let good_comm = block_drill(8, 200.0, Sources { lrs_noise: true, ..Sources::clean() }, seed).drill;
        let a = lrs_share(&run(&good_lrs, Method::Adaptive, seed));
        let b = lrs_share(&run(&good_comm, Method::Adaptive, seed));
        println!("seed {seed}: LRS share with noisy comm {a:.3}, with noisy LRS {b:.3}");
        assert!(a > 0.5, "seed {seed}: noisy comm, LRS share {a}");
        assert!(b < 0.5, "seed {seed}: noisy LRS, LRS share {b}");
    }
}

#[test]
fn a_displaced_scan_is_placed_back_within_one_cell() {
    // Scans are taken on the loop 5 m from the building. This checks the placement search, so
    // the map it places against is made from LRS logs with GPS error 0.3 m per axis and no
    // beacons, which puts its surfaces on the walls (communication layers bleed obstacle into
    // the free space around a building, and a blurred map would move the target). The drill
    // declares that GPS error, so the kernel is as narrow as the logs allow: with the default
    // of √3 m it rounds the building's corners, whose open surroundings the beams without a
    // return label movable (7 to 13 corner cells movable for these seeds), and scans that see
    // a corner were placed 1.4 to 1.6 m from the truth.
    let sources = Sources { beacons: false, gps_sigma_m: 0.3, ..Sources::clean() };
    for seed in [5, 6, 7] {
        let mut block = block_drill(8, 200.0, sources, seed);
        block.drill.config.gps_sigma_m = sources.gps_sigma_m;
        displaced_scans_come_back(&block, seed);
    }
}

fn displaced_scans_come_back(block: &common::BlockDrill, seed: u64) {
    let engine = run(&block.drill, Method::Adaptive, seed);
    let snap = engine.snapshot(engine.len() - 1).unwrap();
    let field = snap.map.boundary_field();
    let config = engine.config();
    let params = surface::SurfaceParams { threshold: 0.0, min_margin: f64::NEG_INFINITY, ..config.surface };
    let mut bounds = vec![f32::NAN; field.len()];
    let grid = config.grid;
    surface::agreement_bounds_within(&grid, &field, [0, 0, grid.width, grid.height], &params, &mut bounds);
    // Every 7th scan that sees a corner, displaced by (1.4, −1.1) m from its true position: the search must bring
    // each back within one cell (1 m) of the truth.
    let offset = [1.4, -1.1];
    let mut worst: f64 = 0.0;
    let mut tried = 0;
    for (i, scan) in block.drill.scans.iter().enumerate().step_by(7) {
        let normals = normals::scan_normals(scan, scan.yaw_rad, &config.lrs, 40);
        // A scan pins down only the directions its normals span: one flat face leaves a shift
        // along it unobservable. Use scans that see a corner: the smaller eigenvalue of the
        // normals' scatter Σ n nᵀ / N must be at least 0.15 (0 for one face, 0.5 for two equal
        // perpendicular faces).
        if normals.len() < 20 || normal_spread(&normals) < 0.15 {
            continue;
        }
        let truth = block.scan_truth[i];
        let displaced = [truth[0] + offset[0], truth[1] + offset[1]];
        let (shift, _turn, _score) =
            surface::place_scan(&grid, (&field, &bounds), &normals, displaced, 2.0, &params).unwrap();
        let err = ((shift[0] + offset[0]).powi(2) + (shift[1] + offset[1]).powi(2)).sqrt();
        worst = worst.max(err);
        tried += 1;
    }
    println!("seed {seed}: {tried} scans displaced by 1.78 m: worst placement {worst:.2} m from the truth");
    assert!(tried >= 10, "seed {seed}: {tried} scans");
    assert!(worst <= config.grid.cell_m, "seed {seed}: worst placement {worst} m away");
}

fn normal_spread(normals: &[normals::HitNormal]) -> f64 {
    let n = normals.len() as f64;
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for h in normals {
        xx += h.normal[0] * h.normal[0] / n;
        xy += h.normal[0] * h.normal[1] / n;
        yy += h.normal[1] * h.normal[1] / n;
    }
    let (tr, det) = (xx + yy, xx * yy - xy * xy);
    tr / 2.0 - ((tr * tr / 4.0) - det).max(0.0).sqrt()
}

#[test]
fn an_indoor_walk_fills_the_indoor_layers_and_is_mapped_indoors() {
    // The corridor walked indoors with PDR (error 0.2 m): every label goes to H~, the cells it
    // touches are flagged indoor, and the corridor and walls come out as in the outdoor case.
    let (mut drill, _) = common::corridor_drill(0.2, 3);
    for f in &mut drill.fixes {
        f.indoor = true;
    }
    drill.config.pdr_sigma_m = 0.2;
    let (engine, windows) = Engine::run(&drill, EngineConfig::for_drill(&drill, Method::Adaptive).unwrap()).unwrap();
    // The straight walk is one PDR line, and its σ stays near σ_pdr (within 2x).
    assert_eq!(windows.pdr_lines[0].len(), 1, "{:?}", windows.pdr_lines[0]);
    assert!(windows.pdr_lines[0][0].sigma_m < 0.4);
    let snap = engine.snapshot(engine.len() - 1).unwrap();
    let sum = |l: Layer| snap.layers.get(l).iter().map(|&v| v as f64).sum::<f64>();
    assert_eq!(sum(Layer::Po) + sum(Layer::Pm), 0.0);
    assert!(sum(Layer::InPo) > 0.0 && sum(Layer::InPm) > 0.0);
    let g = snap.map.grid;
    let mid = g.index_at([20.0, 3.0]).unwrap();
    let wall = g.index_at([20.0, -1.5]).unwrap();
    assert!(snap.map.indoor[mid] && snap.map.indoor[wall]);
    assert_eq!(snap.map.after[mid], rescuemap::engine::CellClass::Movable);
    assert_eq!(snap.map.after[wall], rescuemap::engine::CellClass::Obstacle);
    println!("indoor weights {:?}", snap.record.indoor_weights);
}

#[test]
fn search_steps_that_would_stall_the_placement_are_refused_or_bounded() {
    let block = block_drill(4, 20.0, Sources::clean(), 2);
    let mut config = EngineConfig::for_drill(&block.drill, Method::Adaptive).unwrap();
    for (key, bad) in
        [("surface.coarse_step_m", "0"), ("surface.coarse_turn_rad", "-1"), ("surface.coarse_step_m", "NaN")]
    {
        let err = config.set(key, bad).unwrap_err();
        assert!(err.contains(key) && err.contains("positive"), "{key}={bad}: {err}");
    }
    config.set("surface.coarse_step_m", "0.5").unwrap();
    config.set("surface.hits_per_scan", "24").unwrap();
    assert_eq!((config.surface.coarse_step_m, config.surface.hits_per_scan), (0.5, 24));
    // A struct literal can still hold a step of almost nothing: the search takes at most 16 steps
    // each side, so a drill runs through instead of asking for billions of poses.
    config.surface.coarse_step_m = 1e-12;
    config.surface.coarse_turn_rad = 1e-12;
    config.surface.max_turn_rad = 1e9;
    let (engine, windows) = Engine::run(&block.drill, config).unwrap();
    assert_eq!(engine.len(), windows.windows.len());
}

#[test]
fn switches_and_counts_are_refused_unless_they_are_one() {
    // `surface.enabled=yes` once switched anti-aliasing off without a word, and a count of
    // -5 became 0: each is refused by its key now, and what is meant is kept.
    let block = block_drill(4, 20.0, Sources::clean(), 2);
    let mut config = EngineConfig::for_drill(&block.drill, Method::Adaptive).unwrap();
    for (key, bad) in [
        ("surface.enabled", "yes"),
        ("surface.enabled", "True"),
        ("filter.relative", "on"),
        ("surface.hits_per_scan", "-5"),
        ("filter.particles", "2.5"),
        ("fusion.shrink_n0", "-1"),
        ("fusion.shrink_n0", "inf"),
        ("fusion.shrink_n0", "NaN"),
    ] {
        let err = config.set(key, bad).unwrap_err();
        assert!(err.contains(key) && err.contains(&format!("{bad:?}")), "{key}={bad}: {err}");
    }
    assert!(config.surface.enabled && config.relative_weights);
    config.set("surface.enabled", "false").unwrap();
    config.set("filter.particles", "64").unwrap();
    config.set("fusion.shrink_n0", "0").unwrap();
    assert!(!config.surface.enabled);
    assert_eq!(config.filter.particles, 64);
    assert_eq!(config.shrink_n0, 0.0);
}
