//! What the property tests share: their configuration, and running a loaded drill through
//! everything that comes after the readers.
#![allow(dead_code)]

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
            for method in Method::ALL {
                if let Ok(config) = EngineConfig::for_drill(drill, method)
                    && let Ok((engine, _)) = Engine::run(drill, config)
                    && !engine.is_empty()
                {
                    let _ = engine.snapshot(engine.len() - 1);
                }
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}
