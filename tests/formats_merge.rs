//! GPS files inside a drill folder and files added to an open drill: times aligned by the
//! drill's start, positions projected at the drill's origin.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use rescuemap::drill::Frame;
use rescuemap::formats::{self, Limits};

fn seed(name: &str) -> Vec<u8> {
    std::fs::read(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-regressions/seeds").join(name)).unwrap()
}

fn manifest(frame: &str) -> Vec<u8> {
    format!(
        r#"{{"format":"rescuemap-drill/1","frame":{frame},"start":"2026-11-03T09:00:00Z",
           "nodes":[{{"id":"n01"}},{{"id":"n02"}}]}}"#
    )
    .into_bytes()
}

#[test]
fn gpx_in_a_wgs84_drill_is_aligned_by_start_and_projected_at_the_origin() {
    let files = vec![
        ("d/drill.json".to_string(), manifest(r#"{"wgs84":{"lat":34.8226,"lon":135.5236}}"#)),
        ("d/gps/n01.gpx".to_string(), seed("n01.gpx")),
    ];
    let l = formats::load_files(files, &Limits::default()).unwrap();
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    let t: Vec<f64> = l.drill.fixes.iter().map(|f| f.t_s).collect();
    // The seed's points are at 09:00:00, :01, :02.5, :04 and :05 UTC; start is 09:00:00.
    assert_eq!(t, vec![0.0, 1.0, 2.5, 4.0, 5.0]);
    // The first point is the origin itself: (0, 0) to well under a millimetre.
    let [x, y] = l.drill.fixes[0].xy.unwrap();
    assert!(x.abs() < 1e-6 && y.abs() < 1e-6);
    // The last is 0.00005° north (5.5 m) and 0.00005° east (4.6 m at 34.8°) of it.
    let [x, y] = l.drill.fixes[4].xy.unwrap();
    assert!((x - 4.57).abs() < 0.05 && (y - 5.55).abs() < 0.05, "{x} {y}");
    assert!(l.drill.fixes.iter().all(|f| f.node == 0 && !f.indoor));
}

#[test]
fn gpx_in_a_local_drill_takes_its_first_fix_as_origin_with_a_warning() {
    let files = vec![("drill.json".to_string(), manifest("\"local\"")), ("gps/n01.gpx".to_string(), seed("n01.gpx"))];
    let l = formats::load_files(files, &Limits::default()).unwrap();
    assert_eq!(l.drill.config.frame, Frame::Wgs84 { lat_deg: 34.8226, lon_deg: 135.5236 });
    assert_eq!(l.warnings.len(), 1);
    assert!(l.warnings[0].starts_with("gps/n01.gpx: drill.json's frame is \"local\""), "{:?}", l.warnings);
}

#[test]
fn nmea_added_to_an_open_drill_becomes_a_new_node() {
    let open = formats::load_files(
        vec![("drill.json".to_string(), manifest(r#"{"wgs84":{"lat":34.8226,"lon":135.5236}}"#))],
        &Limits::default(),
    )
    .unwrap()
    .drill;
    let l =
        formats::add_files(&open, vec![("gps/n03.nmea".to_string(), seed("n02.nmea"))], &Limits::default()).unwrap();
    assert_eq!(l.drill.nodes.len(), 3);
    assert_eq!(l.drill.nodes[2].name, "n03");
    // Epochs at 09:00:00, :04 and :06 on 2026-11-03 (the RMC date 031126); the one at :02
    // has no fix (GGA quality 0, RMC status V).
    let t: Vec<f64> = l.drill.fixes.iter().map(|f| f.t_s).collect();
    assert_eq!(t, vec![0.0, 4.0, 6.0]);
    assert!(l.warnings.iter().any(|w| w == "gps/n03.nmea: new node \"n03\" added to the drill"), "{:?}", l.warnings);
    assert!(l.warnings.iter().any(|w| w.contains("skipped 2 sentences that report no GPS fix")), "{:?}", l.warnings);
    assert_eq!(open.nodes.len(), 2);
}
