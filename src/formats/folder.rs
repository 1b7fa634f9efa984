//! Writes a drill as a drill folder (interchange format version 1): `drill.json`,
//! `positions.csv`, `beacons.csv`, `scans.csv` and, with a truth, `truth.geojson`.
//!
//! Numbers are written so that reading the folder gives back exactly the same drill: `f64`
//! and `f32` in Rust's shortest round-trip form, beacon times as whole milliseconds, and
//! angles (stored in radians, written in degrees) with the shortest decimal whose conversion
//! back to radians is the stored value. When any scan has its own pose ([`Scan::xy`], set by
//! CARMEN logs), `scans.csv` gets the optional `x,y` columns.

use std::fmt::Write as _;

use super::{manifest, tables, truth};
use crate::drill::{Drill, Scan};

pub const TRUTH_FILE: &str = "truth.geojson";

/// A decimal text for `value` whose parse, through `back`, gives `target` exactly: the
/// shortest fixed-point form that works, else the nearest `f64` neighbours of `value`.
fn exact_text(value: f64, target: impl Fn(f64) -> bool) -> String {
    // Fixed-point with up to 17 decimals: short for the round values people type.
    const MAX_DECIMALS: usize = 17;
    if value.is_finite() && value.abs() < 1e6 {
        for decimals in 0..=MAX_DECIMALS {
            let s = format!("{value:.decimals$}");
            if s.parse::<f64>().is_ok_and(&target) {
                return s;
            }
        }
    }
    // Neighbours of `value` a few steps either way, in case the conversion rounded away.
    const STEPS: u32 = 64;
    let (mut up, mut down) = (value, value);
    for _ in 0..STEPS {
        for c in [up, down] {
            if target(c) {
                return format!("{c}");
            }
        }
        up = up.next_up();
        down = down.next_down();
    }
    format!("{value}")
}

/// Degrees text of an `f64` angle in radians that reads back (via `to_radians`) exactly.
pub(crate) fn degrees_text(rad: f64) -> String {
    exact_text(rad.to_degrees(), |d| d.to_radians() == rad)
}

/// Degrees text of an `f32` angle in radians, read back as `deg.to_radians() as f32`.
pub(crate) fn degrees_text_f32(rad: f32) -> String {
    exact_text(f64::from(rad).to_degrees(), |d| d.to_radians() as f32 == rad)
}

fn positions_csv(d: &Drill) -> Vec<u8> {
    let mut s = tables::POSITIONS_XY.join(",");
    s.push('\n');
    for f in &d.fixes {
        let (x, y) = f.xy.map_or((String::new(), String::new()), |[x, y]| (format!("{x}"), format!("{y}")));
        let _ = writeln!(s, "{},{},{x},{y},{}", f.t_s, d.node_name(f.node), u8::from(f.indoor));
    }
    s.into_bytes()
}

fn beacons_csv(d: &Drill) -> Vec<u8> {
    let mut s = tables::BEACONS_HEADER.join(",");
    s.push('\n');
    for b in &d.beacons {
        let receiver = b.receiver.map_or("", |r| d.node_name(r));
        let t = super::text::ms_to_seconds_text(b.t_ms);
        let _ = writeln!(s, "{t},{},{},{receiver}", d.node_name(b.sender), b.seq);
    }
    s.into_bytes()
}

fn scan_row(d: &Drill, s: &Scan, with_pose: bool, out: &mut String) {
    let _ = write!(
        out,
        "{},{},{},{},{},{},{},",
        s.t_s,
        d.node_name(s.node),
        degrees_text(s.yaw_rad),
        degrees_text_f32(s.pitch_rad),
        degrees_text_f32(s.roll_rad),
        degrees_text(s.angle_min_rad),
        degrees_text(s.angle_step_rad)
    );
    for (j, r) in s.ranges_m.iter().enumerate() {
        if j > 0 {
            out.push(' ');
        }
        let _ = write!(out, "{r}");
    }
    if with_pose {
        match s.xy {
            Some([x, y]) => {
                let _ = write!(out, ",{x},{y}");
            }
            None => out.push_str(",,"),
        }
    }
    out.push('\n');
}

fn scans_csv(d: &Drill) -> Vec<u8> {
    // The pose columns only when a scan has its own pose, so ordinary drills keep the short form.
    let with_pose = d.scans.iter().any(|s| s.xy.is_some());
    let mut s = if with_pose { tables::SCANS_HEADER_POSE.join(",") } else { tables::SCANS_HEADER.join(",") };
    s.push('\n');
    for scan in &d.scans {
        scan_row(d, scan, with_pose, &mut s);
    }
    s.into_bytes()
}

/// The files of a drill folder, in a fixed order, with paths relative to the folder.
pub fn write(d: &Drill) -> Vec<(String, Vec<u8>)> {
    let truth_name = d.truth.as_ref().map(|_| TRUTH_FILE);
    let mut files = vec![
        (manifest::FILE_NAME.to_string(), manifest::write(&d.config, &d.nodes, truth_name)),
        (tables::POSITIONS.to_string(), positions_csv(d)),
        (tables::BEACONS.to_string(), beacons_csv(d)),
        (tables::SCANS.to_string(), scans_csv(d)),
    ];
    if let Some(t) = &d.truth {
        files.push((TRUTH_FILE.to_string(), truth::write(t)));
    }
    files
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn typed_degrees_come_back_as_typed() {
        // A value read from a file as degrees is written back as the same short text.
        for typed in ["0", "37.5", "-90", "1", "0.5", "359.99", "-0.25"] {
            let rad = typed.parse::<f64>().unwrap().to_radians();
            let back = degrees_text(rad);
            assert_eq!(back.parse::<f64>().unwrap().to_radians(), rad);
            assert_eq!(back.parse::<f64>().unwrap(), typed.parse::<f64>().unwrap(), "{typed} -> {back}");
        }
        for typed in ["2.5", "-3", "0.1"] {
            let rad = typed.parse::<f64>().unwrap().to_radians() as f32;
            let back = degrees_text_f32(rad);
            assert_eq!(back.parse::<f64>().unwrap().to_radians() as f32, rad, "{typed} -> {back}");
        }
    }

    #[test]
    fn degrees_of_arbitrary_radians_read_back_exactly_when_possible() {
        // Over 10 000 pseudo-random angles the search finds an exact text for all but the few
        // radian values that no f64 degree maps onto; those are off by at most one ulp.
        let mut x = 0.123_456_789f64;
        let mut exact = 0;
        for _ in 0..10_000 {
            x = (x * 9_301.0 + 0.498_17).fract();
            let rad = (x - 0.5) * 20.0;
            let back = degrees_text(rad).parse::<f64>().unwrap().to_radians();
            assert!((back - rad).abs() <= rad.abs() * f64::EPSILON);
            exact += usize::from(back == rad);
        }
        assert!(exact > 9_000, "{exact}");
    }
}
