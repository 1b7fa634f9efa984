//! No drill the readers accept may panic or stall what comes after them. Property tests put
//! extreme numbers into the example drill's files (the manifest's parameters, positions, scan
//! angles and ranges, beacon times, truth coordinates); every drill that loads is set up for the
//! engine, ingested by every method and scored, as `rescuemap eval` and the viewer do. A drill
//! the engine cannot hold must be refused with an error instead.
//!
//! Found this way: a `pdr_sigma_m` of 2³² (the kernel's taps alone were 103 GB) and a truth path
//! out to x = −10⁹ (billions of samples along it), and cells of 10⁹ m with a truth path out to
//! x = 10¹⁵ (billions of samples on the grid, sampled every 0.25 m). A longer hunt:
//! `PROPTEST_CASES=500 cargo test --release --no-default-features --test drill_fuzz`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod folders;
mod fuzzing;

use folders::example;
use fuzzing::{change_numbers, number_changes, numbers};
use proptest::prelude::*;
use rescuemap::engine::{EngineConfig, Method};
use rescuemap::eval::evaluate;
use rescuemap::formats::{self, Limits};

/// Loads the files and, when they load, runs the drill through everything after the readers.
fn run_everything(files: Vec<(String, Vec<u8>)>) {
    if let Ok(loaded) = formats::load_files(files, &Limits::default()) {
        fuzzing::run_everything(&loaded.drill);
    }
}

proptest! {
    #![proptest_config(fuzzing::config(24, "tests/fuzz-regressions/proptest-regressions-drill.txt"))]

    #[test]
    fn extreme_numbers_in_a_drill_never_panic_the_engine_or_the_evaluation(changes in number_changes()) {
        let mut files = example();
        change_numbers(&mut files, &changes);
        run_everything(files);
    }
}

#[test]
fn the_numbers_of_a_file_are_found_and_names_are_left_alone() {
    let text = b"t,node,x,y\n0.5,n01,-3e2,7\n";
    let found: Vec<&[u8]> = numbers(text).into_iter().map(|r| &text[r]).collect();
    assert_eq!(found, [&b"0.5"[..], b"-3e2", b"7"]);
}

#[test]
fn the_drills_that_were_trouble_are_refused_or_scored() {
    let with = |file: &str, from: &str, to: &str| {
        let mut files = example();
        folders::replace(&mut files, file, from, to);
        files
    };
    // A position error whose kernel would not fit in memory: refused, naming the key.
    let drill = formats::load_files(
        with("drill.json", "\"pdr_sigma_m\": 0.2", "\"pdr_sigma_m\": 4294967296"),
        &Limits::default(),
    )
    .unwrap()
    .drill;
    let e = EngineConfig::for_drill(&drill, Method::Adaptive).unwrap_err();
    assert!(e.to_string().starts_with("\"pdr_sigma_m\" is 4294967296"), "{e}");
    // And one of 10³⁰⁰ m is quoted as that, not as 301 digits.
    let drill = formats::load_files(
        with("drill.json", "\"gps_sigma_m\": 1.7320508075688772", "\"gps_sigma_m\": 1e300"),
        &Limits::default(),
    )
    .unwrap()
    .drill;
    let e = EngineConfig::for_drill(&drill, Method::Adaptive).unwrap_err().to_string();
    assert!(e.starts_with("\"gps_sigma_m\" is 1e300: at 1 m cells it may be at most 333.3 m"), "{e}");
    // A truth path out to x = −10⁹: scored like the part of it on the site (the same path
    // ending two metres beyond the site's edge at x = 0).
    let score = |end: &str| {
        let drill = formats::load_files(with("truth.geojson", "[41.0,5.0]", end), &Limits::default()).unwrap().drill;
        let report = evaluate(&drill, &Method::ALL, 10.0, 1, &[]).unwrap();
        report
            .methods
            .iter()
            .map(|m| m.points.iter().map(|p| (p.crr, p.path_recognition)).collect())
            .collect::<Vec<Vec<_>>>()
    };
    let (far, near) = (score("[-1e9,5.0]"), score("[-2.0,5.0]"));
    assert!(far.iter().all(|points| points.len() > 1));
    assert_eq!(far, near);
}
