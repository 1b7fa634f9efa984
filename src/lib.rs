//! rescuemap turns the sensor logs of a first-responder team (GPS, PDR, WiFi beacons and
//! laser range scanners) into an indoor/outdoor map of the site, following Inokuchi et al.,
//! "Autonomous Recognition of Emergency Site by Wearable Sensors".
//!
//! The flow goes one way: raw files → [`formats`] (import) → [`drill::Drill`] (raw
//! measurements) → [`engine`] (per-window logs, likelihood layers, fused map, adaptive
//! weights, surface anti-aliasing) → the viewer in `app`. [`sim`] makes drills with a known
//! truth and [`eval`] scores maps against it.

pub mod drill;
pub mod engine;
pub mod eval;
pub mod export;
pub mod formats;
pub mod num;
pub mod rng;
pub mod sim;
pub mod varint;

#[cfg(feature = "app")]
pub mod app;

/// The command line's file access and commands (native only).
#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
