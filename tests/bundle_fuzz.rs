//! A bundle is decoded straight into the drill's types, so it can hold what the folder readers
//! never let through: a scan without beams or with thousands, beacon times at the ends of
//! `i64`, sequence numbers out of order, scans from a node without a scanner, truth rings of
//! fewer than three points, hundreds of silent nodes (and a node hearing its own beacon, which
//! the bundle reader refuses as beacons.csv does). Property tests write such drills as bundles;
//! every one that loads must be set up, ingested by every method and scored without a panic, or
//! refused with a message.
//!
//! A longer hunt: `PROPTEST_CASES=2000 cargo test --release --no-default-features --test bundle_fuzz`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod folders;
mod fuzzing;

use folders::example;
use proptest::prelude::*;
use rescuemap::drill::{Drill, NodeInfo, Ranges};
use rescuemap::formats::{self, Limits, bundle};

fn example_drill() -> Drill {
    formats::load_files(example(), &Limits::default()).unwrap().drill
}

const F64: [f64; 12] = [0.0, -0.0, 1e308, -1e308, 1e-320, 1e9, -1e9, 1e15, -1.0, 0.5, 360.0, 4294967296.0];
const I64: [i64; 6] = [i64::MAX, i64::MIN, 0, -1, i64::MAX / 1000, i64::MIN / 1000];

/// One change to the example drill; the numbers pick the item (modulo their count) and the
/// value (from [`F64`] or [`I64`]).
#[derive(Clone, Debug)]
enum Change {
    NoBeams(usize),
    Beams(usize, usize),
    OwnBeacon(usize),
    BeaconTime(usize, usize),
    Seq(usize, u32),
    FixTime(usize, usize),
    FixXy(usize, usize, usize),
    ScanTime(usize, usize),
    ScanAngles(usize, usize, usize),
    ScanXy(usize, usize),
    Range(usize, usize, usize),
    ScannerOff(usize),
    TruthPoints(usize, usize),
    SilentNodes(usize),
}

fn change() -> impl Strategy<Value = Change> {
    let i = any::<usize>;
    prop_oneof![
        i().prop_map(Change::NoBeams),
        (i(), 0usize..5000).prop_map(|(a, n)| Change::Beams(a, n)),
        i().prop_map(Change::OwnBeacon),
        (i(), i()).prop_map(|(a, b)| Change::BeaconTime(a, b)),
        (i(), any::<u32>()).prop_map(|(a, s)| Change::Seq(a, s)),
        (i(), i()).prop_map(|(a, b)| Change::FixTime(a, b)),
        (i(), i(), i()).prop_map(|(a, b, c)| Change::FixXy(a, b, c)),
        (i(), i()).prop_map(|(a, b)| Change::ScanTime(a, b)),
        (i(), i(), i()).prop_map(|(a, b, c)| Change::ScanAngles(a, b, c)),
        (i(), i()).prop_map(|(a, b)| Change::ScanXy(a, b)),
        (i(), i(), i()).prop_map(|(a, b, c)| Change::Range(a, b, c)),
        i().prop_map(Change::ScannerOff),
        (i(), i()).prop_map(|(a, b)| Change::TruthPoints(a, b)),
        (0usize..300).prop_map(Change::SilentNodes),
    ]
}

fn pick<T>(v: &mut [T], i: usize) -> Option<&mut T> {
    let n = v.len();
    if n == 0 { None } else { v.get_mut(i % n) }
}

fn apply(d: &mut Drill, c: &Change) {
    let f = |i: usize| F64[i % F64.len()];
    match *c {
        Change::NoBeams(a) => {
            if let Some(s) = pick(&mut d.scans, a) {
                s.ranges_m = Ranges::new(&[]);
            }
        }
        Change::Beams(a, n) => {
            if let Some(s) = pick(&mut d.scans, a) {
                let mut r = s.ranges_m.to_vec();
                r.resize(n, 5.0);
                s.ranges_m = Ranges::new(&r);
            }
        }
        Change::OwnBeacon(a) => {
            if let Some(b) = pick(&mut d.beacons, a) {
                b.receiver = Some(b.sender);
            }
        }
        Change::BeaconTime(a, v) => {
            if let Some(b) = pick(&mut d.beacons, a) {
                b.t_ms = I64[v % I64.len()];
            }
        }
        Change::Seq(a, s) => {
            if let Some(b) = pick(&mut d.beacons, a) {
                b.seq = s;
            }
        }
        Change::FixTime(a, v) => {
            if let Some(x) = pick(&mut d.fixes, a) {
                x.t_s = f(v);
            }
        }
        Change::FixXy(a, v, w) => {
            if let Some(x) = pick(&mut d.fixes, a) {
                x.xy = Some([f(v), f(w)]);
            }
        }
        Change::ScanTime(a, v) => {
            if let Some(s) = pick(&mut d.scans, a) {
                s.t_s = f(v);
            }
        }
        Change::ScanAngles(a, v, w) => {
            if let Some(s) = pick(&mut d.scans, a) {
                match w % 4 {
                    0 => s.angle_min_rad = f(v),
                    1 => s.angle_step_rad = f(v),
                    2 => s.yaw_rad = f(v),
                    _ => s.pitch_rad = f(v) as f32,
                }
            }
        }
        Change::ScanXy(a, v) => {
            if let Some(s) = pick(&mut d.scans, a) {
                s.xy = Some([f(v), f(v / 7)]);
            }
        }
        Change::Range(a, b, v) => {
            if let Some(s) = pick(&mut d.scans, a) {
                let mut r = s.ranges_m.to_vec();
                if let Some(x) = pick(&mut r, b) {
                    *x = f(v) as f32;
                }
                if r.iter().all(|x| x.is_finite()) {
                    s.ranges_m = Ranges::new(&r);
                }
            }
        }
        Change::ScannerOff(a) => {
            if let Some(n) = pick(&mut d.nodes, a) {
                n.lrs = false;
            }
        }
        Change::TruthPoints(a, n) => {
            if let Some(t) = d.truth.as_mut() {
                if let Some(p) = pick(&mut t.obstacles, a) {
                    p.exterior.truncate(n % 4);
                } else if let Some(p) = pick(&mut t.paths, a) {
                    p.truncate(n % 3);
                }
            }
        }
        Change::SilentNodes(n) => {
            let first = d.nodes.len();
            d.nodes.extend((first..first + n).map(|i| NodeInfo { name: format!("s{i}"), lrs: i % 2 == 0 }));
        }
    }
}

proptest! {
    #![proptest_config(fuzzing::config(24, "tests/fuzz-regressions/proptest-regressions-bundle.txt"))]

    #[test]
    fn drills_only_a_bundle_can_hold_never_panic(changes in prop::collection::vec(change(), 1..5)) {
        let mut drill = example_drill();
        for c in &changes {
            apply(&mut drill, c);
        }
        let bytes = bundle::write(&drill);
        match formats::load_files(vec![("x.rmap".to_string(), bytes)], &Limits::default()) {
            Ok(loaded) => fuzzing::run_everything(&loaded.drill),
            // A refusal names the bundle and says why.
            Err(e) => {
                prop_assert_eq!(e.file.as_str(), "x.rmap");
                prop_assert!(!e.message.is_empty());
            }
        }
    }
}
