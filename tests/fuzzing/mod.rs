//! What the property tests share: their configuration, the numbers they change and the values
//! they put there, and running a loaded drill through everything that comes after the readers.
#![allow(dead_code)]

use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};
use rescuemap::drill::Drill;
use rescuemap::engine::{Engine, EngineConfig, Method};
use rescuemap::eval::{EvalError, evaluate};

/// `cases` cases unless `PROPTEST_CASES` asks for more or fewer; failing cases are saved to
/// `regressions` (a path from the repository's root) and replayed first on every run.
pub fn config(cases: u32, regressions: &'static str) -> Config {
    Config {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(cases),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(regressions))),
        ..Config::default()
    }
}

/// Sets the drill up, ingests it with every method and scores the end (or, without truth,
/// takes the last window's map), as `rescuemap eval` and the viewer do. A drill the engine
/// cannot hold must be refused with a message.
pub fn run_everything(drill: &Drill) {
    match evaluate(drill, &Method::ALL, f64::MAX, 1, &[]) {
        Ok(report) => {
            for curve in &report.methods {
                assert!(!curve.points.is_empty(), "{:?} scored nothing", curve.method);
            }
        }
        Err(EvalError::NoTruth) => {
            // Refusals come with a message, as with a truth.
            for method in Method::ALL {
                let run = EngineConfig::for_drill(drill, method).and_then(|config| Engine::run(drill, config));
                match run {
                    Ok((engine, _)) if !engine.is_empty() => {
                        let _ = engine.snapshot(engine.len() - 1);
                    }
                    Ok(_) => {}
                    Err(e) => assert!(!e.to_string().is_empty(), "{method:?} refused the drill without a message"),
                }
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

/// Where the numbers of a file are: runs of digits, signs, points and exponents that hold a
/// digit and do not continue a name (the `01` of `n01`).
pub fn numbers(bytes: &[u8]) -> Vec<std::ops::Range<usize>> {
    let part = |b: u8| b.is_ascii_digit() || b"+-.eE".contains(&b);
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if part(bytes[i]) && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric()) {
            let start = i;
            while i < bytes.len() && part(bytes[i]) {
                i += 1;
            }
            if bytes[start..i].iter().any(u8::is_ascii_digit) && (i == bytes.len() || !bytes[i].is_ascii_alphabetic()) {
                out.push(start..i);
            }
        } else {
            i += 1;
        }
    }
    out
}

/// Values that have been, or could be, trouble: zeros, the ends of the number types, huge and
/// tiny magnitudes, whole turns.
pub const VALUES: [&str; 24] = [
    "0",
    "-0",
    "1e308",
    "-1e308",
    "1e-320",
    "1e9",
    "-1e9",
    "1e15",
    "4294967296",
    "3.5e38",
    "-3.5e38",
    "0.000001",
    "-1",
    "360",
    "1e5",
    "99999999999999999999",
    "1e-9",
    "65536",
    "2147483648",
    "0.5",
    "-0.5",
    "1000",
    "7",
    "1e300",
];

/// Changes to a drop's files: which file, which of its numbers, which of [`VALUES`] (each
/// modulo the count).
pub fn number_changes() -> impl Strategy<Value = Vec<(usize, usize, usize)>> {
    prop::collection::vec((any::<usize>(), any::<usize>(), 0usize..VALUES.len()), 1..5)
}

/// Puts the values into the files' numbers.
pub fn change_numbers(files: &mut [(String, Vec<u8>)], changes: &[(usize, usize, usize)]) {
    for &(file, at, value) in changes {
        let count = files.len();
        let bytes = &mut files[file % count].1;
        let spots = numbers(bytes);
        if let Some(spot) = spots.get(at % spots.len().max(1)).cloned() {
            bytes.splice(spot, VALUES[value].bytes());
        }
    }
}

/// An NMEA log with each sentence's checksum made right again, so that changed sentences are
/// read instead of skipped.
pub fn nmea_checksums(bytes: &[u8]) -> Vec<u8> {
    let text = String::from_utf8_lossy(bytes);
    let mut out = String::with_capacity(text.len());
    for line in text.split_inclusive('\n') {
        match (line.strip_prefix('$'), line.rfind('*')) {
            (Some(_), Some(star)) if line.len() >= star + 3 && line.is_char_boundary(star + 3) => {
                let sum = line.as_bytes()[1..star].iter().fold(0u8, |a, b| a ^ b);
                out.push_str(&line[..=star]);
                out.push_str(&format!("{sum:02X}"));
                out.push_str(&line[star + 3..]);
            }
            _ => out.push_str(line),
        }
    }
    out.into_bytes()
}
