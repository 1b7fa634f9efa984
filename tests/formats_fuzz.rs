//! No input may panic a reader: property tests over random bytes and over mutated valid
//! files (the example drill, a bundle, a zip, and the seeds in `tests/fuzz-regressions/seeds`),
//! plus the hand-made nasty inputs in `tests/fuzz-regressions/nasty/<case>/`, each a drop
//! with a known outcome.
//!
//! Failing cases that proptest finds are saved to `tests/fuzz-regressions/proptest-regressions.txt`
//! and replayed first on every run; keep that file in the repository. More cases:
//! `PROPTEST_CASES=5000 cargo test --no-default-features --test formats_fuzz`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Write;

mod folders;
mod fuzzing;

use folders::{example, files_in, repo};
use proptest::prelude::*;
use rescuemap::formats::{self, ErrorKind, FormatError, Limits, Loaded, bundle};

fn seeds() -> Vec<(String, Vec<u8>)> {
    files_in(&repo("tests/fuzz-regressions/seeds"))
}

/// What every outcome must satisfy: an error names a file and says something; a drill
/// passes the invariants the engine relies on.
fn check(r: &Result<Loaded, FormatError>) {
    match r {
        Err(e) => {
            assert!(!e.file.is_empty() && !e.message.is_empty(), "{e:?}");
            let _ = e.to_string();
        }
        Ok(l) => {
            let d = &l.drill;
            let n = d.nodes.len();
            assert!(d.fixes.iter().all(|f| usize::from(f.node) < n && f.t_s.is_finite()));
            assert!(d.scans.iter().all(|s| usize::from(s.node) < n && s.ranges_m.iter().all(|r| r.is_finite())));
            assert!(d.fixes.windows(2).all(|w| w[0].t_s <= w[1].t_s));
        }
    }
}

const NAMES: [&str; 12] = [
    "drill.json",
    "positions.csv",
    "beacons.csv",
    "scans.csv",
    "truth.geojson",
    "gps/n01.gpx",
    "gps/n02.nmea",
    "robot.clf",
    "robot.log.gz",
    "drill.zip",
    "drill.rmap",
    "other.dat",
];

#[derive(Clone, Debug)]
enum Mutation {
    Flip(usize, u8),
    Delete(usize, usize),
    Insert(usize, Vec<u8>),
    Truncate(usize),
    DuplicateLine(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Flip(i, b)),
        (any::<usize>(), 0usize..64).prop_map(|(i, n)| Mutation::Delete(i, n)),
        (any::<usize>(), prop::collection::vec(any::<u8>(), 1..16)).prop_map(|(i, v)| Mutation::Insert(i, v)),
        any::<usize>().prop_map(Mutation::Truncate),
        any::<usize>().prop_map(Mutation::DuplicateLine),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let len = bytes.len().max(1);
    match m {
        Mutation::Flip(i, b) => {
            if let Some(x) = bytes.get_mut(i % len) {
                *x ^= b | 1;
            }
        }
        Mutation::Delete(i, n) => {
            let at = (i % len).min(bytes.len());
            let end = (at + n).min(bytes.len());
            bytes.drain(at..end);
        }
        Mutation::Insert(i, v) => {
            let at = (i % len).min(bytes.len());
            bytes.splice(at..at, v.iter().copied());
        }
        Mutation::Truncate(i) => bytes.truncate(i % len),
        Mutation::DuplicateLine(i) => {
            let starts: Vec<usize> = std::iter::once(0)
                .chain(bytes.iter().enumerate().filter(|(_, b)| **b == b'\n').map(|(k, _)| k + 1))
                .collect();
            let s = starts[i % starts.len()].min(bytes.len());
            let e = bytes[s..].iter().position(|b| *b == b'\n').map_or(bytes.len(), |p| s + p + 1);
            let line = bytes[s..e].to_vec();
            bytes.splice(s..s, line);
        }
    }
}

fn zip_of(files: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in files {
        w.start_file(format!("drill/{name}"), opts).unwrap();
        w.write_all(bytes).unwrap();
    }
    w.finish().unwrap().into_inner()
}

fn gz(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

proptest! {
    // Enough to find the shallow bugs on every run without slowing the suite; raise with
    // PROPTEST_CASES for a longer hunt.
    #![proptest_config(fuzzing::config(64, "tests/fuzz-regressions/proptest-regressions.txt"))]

    #[test]
    fn random_bytes_never_panic(name in prop::sample::select(NAMES.to_vec()), bytes in prop::collection::vec(any::<u8>(), 0..2048)) {
        let mut files = vec![(name.to_string(), bytes)];
        if name.ends_with(".csv") || name.ends_with(".geojson") {
            files.extend(example().into_iter().filter(|(n, _)| n == "drill.json"));
        }
        check(&formats::load_files(files, &Limits::default()));
    }

    #[test]
    fn mutated_example_files_never_panic(which in 0usize..5, muts in prop::collection::vec(mutation(), 1..8)) {
        let mut files = example();
        let i = which % files.len();
        for m in &muts {
            apply(&mut files[i].1, m);
        }
        check(&formats::load_files(files, &Limits::default()));
    }

    #[test]
    fn mutated_seeds_never_panic(which in 0usize..3, muts in prop::collection::vec(mutation(), 1..8), alone in any::<bool>()) {
        let s = seeds();
        let (name, mut bytes) = s[which % s.len()].clone();
        for m in &muts {
            apply(&mut bytes, m);
        }
        let r = if alone {
            formats::load_files(vec![(name, bytes)], &Limits::default())
        } else {
            let open = formats::load_files(example(), &Limits::default()).unwrap().drill;
            let before = open.clone();
            let r = formats::add_files(&open, vec![(name, bytes)], &Limits::default());
            prop_assert_eq!(open, before);
            r
        };
        check(&r);
    }

    #[test]
    fn mutated_bundles_never_panic(muts in prop::collection::vec(mutation(), 1..6)) {
        let mut b = bundle::write(&formats::load_files(example(), &Limits::default()).unwrap().drill);
        for m in &muts {
            apply(&mut b, m);
        }
        let r = bundle::read("drill.rmap", &b).map(|drill| Loaded { drill, warnings: vec![] });
        check(&r);
    }

    #[test]
    fn mutated_archives_never_panic(muts in prop::collection::vec(mutation(), 1..6), use_gz in any::<bool>()) {
        let files = if use_gz {
            let clf = seeds().into_iter().find(|(n, _)| n.ends_with(".clf")).unwrap().1;
            vec![("robot.log.gz".to_string(), gz(&clf))]
        } else {
            vec![("drill.zip".to_string(), zip_of(&example()))]
        };
        let mut files = files;
        for m in &muts {
            apply(&mut files[0].1, m);
        }
        check(&formats::load_files(files, &Limits::default()));
    }
}

#[test]
fn seeds_load_cleanly() {
    // The seeds are valid files: 5 GPX points; 3 NMEA epochs with a fix (one of the 4 is
    // invalid); 6 CARMEN scans of 8 beams.
    for (name, bytes) in seeds() {
        let l = formats::load_files(vec![(name.clone(), bytes)], &Limits::default()).unwrap();
        let d = &l.drill;
        match name.rsplit('.').next().unwrap() {
            "gpx" => assert_eq!(d.fixes.len(), 5),
            "nmea" => assert_eq!(d.fixes.len(), 3),
            "clf" => assert_eq!((d.scans.len(), d.scans[0].ranges_m.len()), (6, 8)),
            other => panic!("unexpected seed {other}"),
        }
    }
}

#[test]
fn nmea_checksums_are_made_right_again() {
    // The seed's checksums are right: unchanged. A changed sentence gets the checksum of its
    // new text (the receiver's rule: XOR of the bytes between `$` and `*`).
    let (_, nmea) = seeds().into_iter().find(|(n, _)| n.ends_with(".nmea")).unwrap();
    assert_eq!(fuzzing::nmea_checksums(&nmea), nmea);
    let changed = fuzzing::nmea_checksums(b"$GPGGA,090000.00,3449.3560,N,13531.4160,E,1,08,1.0,10.0,M,35.0,M,,*00\r\n");
    assert_eq!(changed, b"$GPGGA,090000.00,3449.3560,N,13531.4160,E,1,08,1.0,10.0,M,35.0,M,,*57\r\n");
}

#[test]
fn nasty_inputs_have_known_outcomes() {
    use ErrorKind::*;
    // Each case folder is one drop; `None` means it loads.
    let expected: &[(&str, Option<ErrorKind>)] = &[
        ("bom-crlf", None),
        ("deep-json", Some(Corrupt)),
        ("deep-json-truth", Some(BadValue)),
        ("flaser-huge-counts", Some(Truncated)),
        ("gpx-entity-expansion", None),
        ("gz-named-but-text", Some(Corrupt)),
        ("manifest-huge-number", Some(Corrupt)),
        ("nmea-bad-checksums", Some(Corrupt)),
        ("nul-bytes", Some(UnknownNode)),
        ("positions-only-commas", Some(NotANumber)),
        ("scan-without-ranges", Some(BadValue)),
        ("start-not-utc", Some(BadValue)),
        ("time-at-the-end-of-time", Some(BadValue)),
        ("truth-odd-geometry", None),
        ("zip-named-but-gzip", Some(Corrupt)),
    ];
    let dir = repo("tests/fuzz-regressions/nasty");
    let mut found: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    found.sort();
    assert_eq!(
        found,
        expected.iter().map(|(c, _)| c.to_string()).collect::<Vec<_>>(),
        "every case folder has an expectation"
    );
    let mut wrong = Vec::new();
    for (case, kind) in expected {
        let r = formats::load_files(files_in(&dir.join(case)), &Limits::default());
        check(&r);
        match &r {
            Ok(l) => println!("{case}: loads, warnings {:?}", l.warnings),
            Err(e) => println!("{case}: {e}"),
        }
        let got = r.as_ref().err().map(|e| e.kind);
        if got != *kind {
            wrong.push(format!("{case}: expected {kind:?}, got {got:?}"));
        }
    }
    assert!(wrong.is_empty(), "{wrong:#?}");
}

#[test]
fn a_manifest_with_70000_nodes_is_refused() {
    // Node ids are u16: 65 536 at most.
    let nodes: Vec<String> = (0..70_000).map(|i| format!("{{\"id\":\"n{i}\"}}")).collect();
    let m = format!("{{\"format\":\"rescuemap-drill/1\",\"nodes\":[{}]}}", nodes.join(","));
    let e = formats::load_files(vec![("drill.json".into(), m.into_bytes())], &Limits::default()).unwrap_err();
    assert_eq!(e.kind, ErrorKind::BadValue, "{e}");
}
