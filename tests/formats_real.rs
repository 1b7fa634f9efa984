//! The real third-party logs in `../shared/data/real` (see SOURCES.md there), read in place:
//! two CARMEN laser logs, a GPX walk and two NMEA logs.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Read;
use std::path::PathBuf;

use rescuemap::drill::{Drill, Frame};
use rescuemap::formats::{self, Limits, Loaded};

fn real(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/real").join(name)
}

fn load(name: &str) -> Loaded {
    let bytes =
        std::fs::read(real(name)).unwrap_or_else(|e| panic!("{name}: {e} (the real logs live in ../shared/data/real)"));
    formats::load_files(vec![(name.to_string(), bytes)], &Limits::default()).unwrap()
}

/// FLASER lines and their beam counts, counted straight from the decompressed text.
fn count_flaser(name: &str) -> (usize, Vec<usize>) {
    let mut text = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(real(name)).unwrap()).read_to_string(&mut text).unwrap();
    let beams: Vec<usize> = text
        .lines()
        .filter(|l| l.starts_with("FLASER "))
        .map(|l| l.split_whitespace().nth(1).unwrap().parse().unwrap())
        .collect();
    (beams.len(), beams)
}

/// `scans` and `beams` are the FLASER counts of SOURCES.md, counted again from the text here;
/// `minutes` is the log length SOURCES.md gives.
fn check_carmen(name: &str, scans: usize, beams: usize, minutes: f64) {
    let (counted, counted_beams) = count_flaser(name);
    assert_eq!(counted, scans, "{name}: FLASER lines counted in the text");
    assert!(counted_beams.iter().all(|&b| b == beams));
    let l = load(name);
    let d = &l.drill;
    println!(
        "{name}: {} scans, {} fixes, {:.1} s, warnings {:?}",
        d.scans.len(),
        d.fixes.len(),
        d.duration_s(),
        l.warnings
    );
    assert_eq!(d.nodes.len(), 1);
    assert!(d.nodes[0].lrs);
    assert_eq!(d.scans.len(), scans);
    assert!(d.scans.iter().all(|s| s.ranges_m.len() == beams && s.xy.is_some()));
    // 180 beams over 180°: 1° apart from −90°.
    let s = &d.scans[0];
    assert_eq!(s.angle_min_rad, (-90f64).to_radians());
    assert_eq!(s.angle_step_rad, 1f64.to_radians());
    // One indoor fix at every scan pose.
    assert_eq!(d.fixes.len(), scans);
    assert!(d.fixes.iter().all(|f| f.indoor));
    assert_eq!(d.config.frame, Frame::Local);
    // SOURCES.md gives the log lengths in whole minutes.
    assert!((d.duration_s() / 60.0 - minutes).abs() < 1.0, "{} min", d.duration_s() / 60.0);
}

#[test]
fn intel_log_has_910_scans_of_180_beams() {
    check_carmen("intel-corrected.log.gz", 910, 180, 44.0);
}

#[test]
fn aces_log_has_440_scans_of_180_beams() {
    check_carmen("aces-corrected.log.gz", 440, 180, 22.0);
}

/// Step lengths and speeds between consecutive fixes of the only node.
fn steps(d: &Drill) -> Vec<(f64, f64)> {
    d.fixes
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0].xy.unwrap(), w[1].xy.unwrap());
            let dist = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            (dist, dist / (w[1].t_s - w[0].t_s))
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn extent(d: &Drill) -> (f64, f64) {
    let b = rescuemap::drill::Bounds::around(d.fixes.iter().filter_map(|f| f.xy)).unwrap();
    (b.width_m(), b.height_m())
}

fn summary(name: &str, l: &Loaded) -> (f64, f64, f64) {
    let s = steps(&l.drill);
    let path_m: f64 = s.iter().map(|x| x.0).sum();
    let med = median(s.iter().map(|x| x.1).collect());
    let mean = path_m / (l.drill.fixes.last().unwrap().t_s - l.drill.fixes[0].t_s);
    let (w, h) = extent(&l.drill);
    println!(
        "{name}: {} fixes, path {path_m:.1} m, median speed {med:.2} m/s, mean {mean:.2} m/s, extent {w:.1} x {h:.1} m, warnings {:?}",
        l.drill.fixes.len(),
        l.warnings
    );
    (path_m, med, mean)
}

/// People walk at 0.5 to 2.5 m/s (a slow search pace to a brisk walk); a projection or time
/// alignment error of any size (degrees taken as metres, seconds as milliseconds, a wrong
/// day) lands far outside that band.
const WALKING_M_PER_S: std::ops::RangeInclusive<f64> = 0.5..=2.5;

#[test]
fn freiburg_gpx_walk_has_walking_speed() {
    let l = load("walk-freiburg.gpx");
    // 100 <trkpt> elements, all with a <time> (SOURCES.md; `grep -c '<trkpt'`).
    assert_eq!(l.drill.fixes.len(), 100);
    // No manifest: the first fix is the origin, with a warning that says so.
    assert!(matches!(l.drill.config.frame, Frame::Wgs84 { .. }));
    assert!(l.warnings.iter().any(|w| w.contains("is the origin of the local frame")));
    let (_, med, mean) = summary("walk-freiburg.gpx", &l);
    assert!(WALKING_M_PER_S.contains(&med), "{med}");
    // SOURCES.md measured about 1.36 m/s for this walk; ±0.35 m/s leaves room for how the
    // average is taken (pauses, GPS jitter between points 6 to 20 s apart).
    assert!((1.0..=1.7).contains(&mean), "{mean}");
}

#[test]
fn stanford_nmea_walk_has_walking_speed() {
    let l = load("walk-stanford-pixel.nmea");
    // 48 epochs, each with one GGA and one RMC (SOURCES.md): one fix per epoch.
    assert_eq!(l.drill.fixes.len(), 48);
    let (path, med, _) = summary("walk-stanford-pixel.nmea", &l);
    assert!(WALKING_M_PER_S.contains(&med), "{med}");
    // SOURCES.md gives the walk as 614 m; within 5 % (the sum of straight steps 12 s apart).
    assert!((path - 614.0).abs() < 0.05 * 614.0, "{path}");
}

#[test]
fn haicom_nmea_is_mostly_stationary() {
    let l = load("walk-haicom.nmea");
    // A fix for each second whose GGA reports a fix (quality 1 and up); the GGA with quality 0
    // and the RMC with status V of the cold start are skipped. Counted from the text here.
    let text = std::fs::read_to_string(real("walk-haicom.nmea")).unwrap();
    let mut seconds: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("$GPGGA,"))
        .filter(|l| l.split(',').nth(6).and_then(|q| q.parse::<u8>().ok()).is_some_and(|q| q >= 1))
        .filter_map(|l| l.split(',').nth(1))
        .collect();
    seconds.dedup();
    assert!(seconds.len() > 50, "{}", seconds.len());
    assert_eq!(l.drill.fixes.len(), seconds.len());
    let (_, med, _) = summary("walk-haicom.nmea", &l);
    // Standing, then walking: the median pace is at most a brisk walk.
    assert!(med < 2.5, "{med}");
    // From 33 s on (095337, HDOP 2.3 and better; before that HDOP 7-21 with 4-5 satellites)
    // the receiver has settled: the walk of "5 m west, 10 m south and back" plus a few metres
    // of GPS error fits in a box of 5 to 25 m a side, and ends near where it started.
    let settled: Vec<[f64; 2]> = l.drill.fixes.iter().filter(|f| f.t_s >= 33.0).map(|f| f.xy.unwrap()).collect();
    let b = rescuemap::drill::Bounds::around(settled.iter().copied()).unwrap();
    let (first, last) = (settled[0], *settled.last().unwrap());
    let back_m = ((last[0] - first[0]).powi(2) + (last[1] - first[1]).powi(2)).sqrt();
    println!(
        "haicom settled: {} fixes, box {:.1} x {:.1} m, ends {back_m:.1} m from its start",
        settled.len(),
        b.width_m(),
        b.height_m()
    );
    assert!((5.0..=25.0).contains(&b.width_m()) && (5.0..=25.0).contains(&b.height_m()));
    assert!(back_m < 10.0);
}
