//! CARMEN robot logs (`*.clf`, `*.log`, `*.log.gz`) as one laser-scanner node walking indoors:
//! the wall measurements of the paper's Section III-C with PDR-like poses.
//!
//! `FLASER n r1..rn x y theta odom_x odom_y odom_theta ipc_timestamp host logger_timestamp`
//! spreads its beams evenly over 180° from −90° relative to the heading; `ROBOTLASER1` carries
//! its own start angle, field of view and resolution, then the laser and robot poses. Every
//! scan becomes a [`Scan`] at its own pose and an indoor [`PositionFix`] there. `ODOM` lines
//! give the fixes only when the log has no scans with poses: in corrected logs the scan poses
//! are the corrected trajectory and the odometry is not.
//!
//! Times are the ipc timestamps relative to the first one. These are arrival times, and real
//! logs deliver messages up to about a second out of order; a step back of up to
//! [`MAX_STEP_BACK_S`] is kept (the drill is sorted afterwards), a larger one is a bad line.

use super::assembly::Assembly;
use super::capacity;
use super::error::{ErrorKind, FormatError, NO_LINE_END, RowCheck};
use super::text;
use super::unpack::InFile;
use crate::drill::{NodeId, PositionFix, Scan};
use crate::num::Num;

/// The most whitespace-separated values a line may hold: far more than any laser line (1081
/// readings and as many remissions for a UTM-30LX).
const MAX_TOKENS: usize = 100_000;

/// Out-of-order arrival tolerated before a timestamp counts as broken. The Intel log steps
/// back by up to 0.86 s between scans.
pub const MAX_STEP_BACK_S: f64 = 2.0;

/// Message types this reader knows and ignores on purpose.
const IGNORED: [&str; 10] =
    ["PARAM", "NEFF", "SYNC", "TRUEPOS", "RLASER", "RAWLASER1", "RAWLASER2", "RAWLASER3", "RAWLASER4", "ROBOTLASER2"];

/// True when the start of a file looks like a CARMEN log.
pub(crate) fn looks_like_carmen(first_bytes: &[u8]) -> bool {
    match text::first_content_line(first_bytes) {
        Some((_, Ok(l))) => {
            let w = l.split_ascii_whitespace().next().unwrap_or("");
            ["FLASER", "ODOM", "ROBOTLASER1"].contains(&w) || IGNORED.contains(&w)
        }
        _ => false,
    }
}

struct Pose {
    t_raw: f64,
    x: f64,
    y: f64,
    theta: f64,
    /// The ipc timestamp is followed by the host and the logger's timestamp, as CARMEN writes
    /// every line: a line cut short after them lost nothing that is read.
    whole: bool,
}

/// Whether a line holds the host and the logger's timestamp after its ipc timestamp (at
/// `ipc_at`), as a whole CARMEN line does.
fn whole_after(tokens: &[&str], ipc_at: usize) -> bool {
    tokens.len() >= ipc_at + 3
}

/// A last line without a line end that is not whole may have been cut inside what is read.
fn unless_cut(whole: bool, terminated: bool) -> Result<(), (ErrorKind, String)> {
    if whole || terminated { Ok(()) } else { Err((ErrorKind::Truncated, NO_LINE_END.into())) }
}

struct RawScan {
    pose: Pose,
    angle_min_rad: f64,
    angle_step_rad: f64,
    ranges_m: Vec<f32>,
    /// The robot's position, where the person carrying the scanner is.
    robot_xy: [f64; 2],
}

fn num(tokens: &[&str], i: usize, what: &str) -> Result<f64, (ErrorKind, String)> {
    let Some(t) = tokens.get(i) else {
        return Err((ErrorKind::Truncated, format!("the line ends before the {what} (is the file truncated?)")));
    };
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => {
            Err((ErrorKind::NotFinite, format!("{what}: expected a finite number, found \"{}\"", text::excerpt(t))))
        }
        Err(_) => Err((ErrorKind::NotANumber, format!("{what}: expected a number, found \"{}\"", text::excerpt(t)))),
    }
}

/// A count field, checked against the tokens actually on the line before anything is
/// allocated for it.
fn count(tokens: &[&str], i: usize, what: &str, needed_after: usize) -> Result<usize, (ErrorKind, String)> {
    let n = num(tokens, i, what)?;
    let left = tokens.len().saturating_sub(i + 1);
    if n < 0.0 || n.fract() != 0.0 {
        return Err((ErrorKind::BadValue, format!("{what}: expected a whole number, found {}", Num(n))));
    }
    if n as usize > left.saturating_sub(needed_after) {
        return Err((
            ErrorKind::Truncated,
            format!("{what} is {} but the line holds fewer values (is it cut short?)", Num(n)),
        ));
    }
    Ok(n as usize)
}

fn ranges(tokens: &[&str], from: usize, n: usize) -> Result<Vec<f32>, (ErrorKind, String)> {
    (from..from + n)
        .map(|i| {
            let t = tokens.get(i).copied().unwrap_or("");
            text::parse_f32(t).map_err(|(k, why)| (k, format!("range {}: {why}", i - from)))
        })
        .collect()
}

fn flaser(tokens: &[&str]) -> Result<RawScan, (ErrorKind, String)> {
    // After the ranges: x y theta odom_x odom_y odom_theta ipc_timestamp.
    let n = count(tokens, 1, "number of readings", 7)?;
    if n == 0 {
        return Err((ErrorKind::BadValue, "a scan with no readings".to_string()));
    }
    let r = 2 + n;
    let pose = Pose {
        x: num(tokens, r, "x")?,
        y: num(tokens, r + 1, "y")?,
        theta: num(tokens, r + 2, "theta")?,
        t_raw: num(tokens, r + 6, "ipc timestamp")?,
        whole: whole_after(tokens, r + 6),
    };
    Ok(RawScan {
        robot_xy: [pose.x, pose.y],
        pose,
        angle_min_rad: (-90f64).to_radians(),
        angle_step_rad: (180.0 / n as f64).to_radians(),
        ranges_m: ranges(tokens, 2, n)?,
    })
}

fn robotlaser1(tokens: &[&str]) -> Result<RawScan, (ErrorKind, String)> {
    // laser_type start_angle fov resolution max_range accuracy remission_mode n ranges…
    let start = num(tokens, 2, "start angle")?;
    let fov = num(tokens, 3, "field of view")?;
    let resolution = num(tokens, 4, "angular resolution")?;
    // After the ranges at least the remission count, 11 pose and motion values and the ipc time.
    let n = count(tokens, 8, "number of readings", 13)?;
    if n == 0 {
        return Err((ErrorKind::BadValue, "a scan with no readings".to_string()));
    }
    let rem_at = 9 + n;
    let n_rem = count(tokens, rem_at, "number of remissions", 12)?;
    let p = rem_at + 1 + n_rem;
    let pose = Pose {
        x: num(tokens, p, "laser x")?,
        y: num(tokens, p + 1, "laser y")?,
        theta: num(tokens, p + 2, "laser theta")?,
        t_raw: num(tokens, p + 11, "ipc timestamp")?,
        whole: whole_after(tokens, p + 11),
    };
    let robot_xy = [num(tokens, p + 3, "robot x")?, num(tokens, p + 4, "robot y")?];
    // Some writers leave the resolution at 0; the field of view then spreads the beams.
    let step = if resolution > 0.0 {
        resolution
    } else if n > 1 {
        fov / (n - 1) as f64
    } else {
        0.0
    };
    Ok(RawScan { pose, angle_min_rad: start, angle_step_rad: step, ranges_m: ranges(tokens, 9, n)?, robot_xy })
}

fn odom(tokens: &[&str]) -> Result<Pose, (ErrorKind, String)> {
    Ok(Pose {
        x: num(tokens, 1, "x")?,
        y: num(tokens, 2, "y")?,
        theta: num(tokens, 3, "theta")?,
        t_raw: num(tokens, 7, "ipc timestamp")?,
        whole: whole_after(tokens, 7),
    })
}

/// Reads a CARMEN log as the node named after the file.
pub(crate) fn read(file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
    let name = file.shown.as_str();
    if text::is_blank(&file.bytes) {
        return Err(FormatError::empty(name, "CARMEN log lines (FLASER, ROBOTLASER1, ODOM)"));
    }
    let mut check = RowCheck::new(name, "scans");
    let mut scans: Vec<(u64, RawScan)> = Vec::new();
    let mut odoms: Vec<(u64, Pose)> = Vec::new();
    let mut bad_odom: Vec<(FormatError, bool)> = Vec::new();
    let mut ignored: std::collections::BTreeMap<String, usize> = Default::default();
    let mut t0: Option<f64> = None;
    // Every scan and every pose becomes a position fix.
    let (fixes_held, scans_held) = (asm.fixes_held(), asm.drill.scans.len());
    for l in text::lines(&file.bytes) {
        let t = match l.text {
            Ok(t) if text::is_blank_or_comment(t) => continue,
            Ok(t) => t,
            Err(_) => {
                check.row();
                check.skip(FormatError::line(name, l.number, ErrorKind::Corrupt, "not text"));
                continue;
            }
        };
        // A laser line holds a few thousand values (readings, remissions, the pose); a damaged
        // one may hold millions, which are not collected.
        let tokens: Vec<&str> = t.split_ascii_whitespace().take(MAX_TOKENS + 1).collect();
        let too_long = tokens.len() > MAX_TOKENS;
        let kind = tokens.first().copied().unwrap_or("");
        let err = |(k, why): (ErrorKind, String)| FormatError::line(name, l.number, k, format!("{kind}: {why}"));
        match kind {
            "FLASER" | "ROBOTLASER1" => {
                check.row();
                let parsed = if too_long {
                    Err((ErrorKind::BadValue, format!("more than {MAX_TOKENS} values")))
                } else if kind == "FLASER" {
                    flaser(&tokens)
                } else {
                    robotlaser1(&tokens)
                };
                // Cut inside its ipc timestamp, a last line still reads, with the wrong time.
                let parsed = parsed.and_then(|s| unless_cut(s.pose.whole, l.terminated).map(|()| s));
                match parsed {
                    Ok(s) => {
                        capacity::check(name, l.number, scans_held + scans.len(), capacity::MAX_SCANS, "scans")?;
                        capacity::check(
                            name,
                            l.number,
                            fixes_held + scans.len(),
                            capacity::MAX_FIXES,
                            "position fixes",
                        )?;
                        t0.get_or_insert(s.pose.t_raw);
                        scans.push((l.number, s));
                    }
                    Err(e) => check.skip_line(err(e), l.terminated),
                }
            }
            "ODOM" if !too_long => {
                let parsed = odom(&tokens).and_then(|p| unless_cut(p.whole, l.terminated).map(|()| p));
                match parsed {
                    Ok(p) => {
                        capacity::check(
                            name,
                            l.number,
                            fixes_held + odoms.len(),
                            capacity::MAX_FIXES,
                            "position fixes",
                        )?;
                        t0.get_or_insert(p.t_raw);
                        odoms.push((l.number, p));
                    }
                    Err(e) => bad_odom.push((err(e), l.terminated)),
                }
            }
            _ => {
                let key = if too_long {
                    format!("over-long {}", text::excerpt(kind))
                } else if IGNORED.contains(&kind) {
                    kind.to_string()
                } else {
                    format!("unknown {}", text::excerpt(kind))
                };
                *ignored.entry(key).or_default() += 1;
            }
        }
    }
    let t0 = t0.unwrap_or(0.0);
    let node = asm.file_node(name, file.stem(), true)?;
    // (A log whose one scan line was cut short is a laser log all the same.)
    if check.rows() == 0 && !check.cut_short() {
        // A log of odometry only: the node still walks, it just sees nothing.
        let mut odo_check = RowCheck::new(name, "ODOM lines");
        for (e, terminated) in bad_odom {
            odo_check.row();
            odo_check.skip_line(e, terminated);
        }
        // Every ODOM line read counts, those out of order among them too.
        for _ in &odoms {
            odo_check.row();
        }
        let kept = keep_in_order(name, odoms, |p| p.t_raw, t0, &mut odo_check);
        odo_check.finish(&mut asm.warnings)?;
        if kept.is_empty() {
            return Err(FormatError::file(
                name,
                ErrorKind::Missing,
                "no FLASER, ROBOTLASER1 or ODOM lines: expected a CARMEN log",
            ));
        }
        for p in kept {
            asm.drill.fixes.push(PositionFix { t_s: p.t_raw - t0, node, xy: Some([p.x, p.y]), indoor: true });
        }
    } else {
        let kept = keep_in_order(name, scans, |s| s.pose.t_raw, t0, &mut check);
        check.finish(&mut asm.warnings)?;
        push_scans(asm, node, t0, kept);
    }
    if !ignored.is_empty() {
        let list: Vec<String> = ignored.iter().map(|(k, n)| format!("{n} {k}")).collect();
        asm.warnings.push(format!("{name}: ignored lines that carry no scan or pose: {}", list.join(", ")));
    }
    Ok(())
}

/// Keeps messages whose timestamp steps back by at most [`MAX_STEP_BACK_S`] and lies a finite
/// time from the log's first one, `t0`; others are skipped as broken.
fn keep_in_order<T>(
    name: &str,
    items: Vec<(u64, T)>,
    t_of: impl Fn(&T) -> f64,
    t0: f64,
    check: &mut RowCheck,
) -> Vec<T> {
    let mut latest: Option<f64> = None;
    let mut kept = Vec::with_capacity(items.len());
    for (line, item) in items {
        let t = t_of(&item);
        // (Also a bad row when finite but beyond any drill, as a table's time is: kept, one such
        // time would make every good line after it go back in time.)
        if !super::text::within_any_drill(t - t0) {
            check.skip(FormatError::line(
                name,
                line,
                ErrorKind::BadValue,
                format!("ipc timestamp {} is too far from the log's first, {}", Num(t), Num(t0)),
            ));
            continue;
        }
        if let Some(l) = latest
            && t < l - MAX_STEP_BACK_S
        {
            check.skip(FormatError::line(
                name,
                line,
                ErrorKind::TimeBackwards,
                format!("time goes backwards: ipc timestamp {} after {}", Num(t), Num(l)),
            ));
            continue;
        }
        latest = Some(latest.map_or(t, |l| l.max(t)));
        kept.push(item);
    }
    kept
}

fn push_scans(asm: &mut Assembly, node: NodeId, t0: f64, scans: Vec<RawScan>) {
    for s in scans {
        let t_s = s.pose.t_raw - t0;
        asm.drill.fixes.push(PositionFix { t_s, node, xy: Some(s.robot_xy), indoor: true });
        asm.drill.scans.push(Scan {
            t_s,
            node,
            yaw_rad: s.pose.theta,
            pitch_rad: 0.0,
            roll_rad: 0.0,
            angle_min_rad: s.angle_min_rad,
            angle_step_rad: s.angle_step_rad,
            ranges_m: s.ranges_m.into(),
            xy: Some([s.pose.x, s.pose.y]),
        });
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn flaser_fields() {
        let line = "FLASER 4 1.0 2.0 3.0 4.0 0.5 -0.5 1.57 0.5 -0.5 1.57 12.25 host 12.25";
        let tokens: Vec<&str> = line.split_ascii_whitespace().collect();
        let s = flaser(&tokens).unwrap();
        assert_eq!(s.ranges_m, vec![1.0, 2.0, 3.0, 4.0]);
        assert_eq!((s.pose.x, s.pose.y, s.pose.theta, s.pose.t_raw), (0.5, -0.5, 1.57, 12.25));
        // 4 beams over 180°: 45° apart from −90°.
        assert_eq!(s.angle_step_rad, 45f64.to_radians());
        // A count larger than the line is refused before anything is allocated for it.
        let tokens: Vec<&str> = "FLASER 99999999999 1.0".split_ascii_whitespace().collect();
        assert_eq!(flaser(&tokens).err().unwrap().0, ErrorKind::Truncated);
    }

    #[test]
    fn robotlaser1_fields() {
        // type start fov res max acc mode n r r r nrem rem lx ly lth rx ry rth tv rv fsd ssd turn ipc host logger
        let line = "ROBOTLASER1 0 -1.5 3.0 1.5 81.9 0.01 0 3 1.0 2.0 3.0 1 7.0 1.1 2.2 0.3 1.0 2.0 0.3 0 0 0.5 0.5 0 99.5 host 99.5";
        let tokens: Vec<&str> = line.split_ascii_whitespace().collect();
        let s = robotlaser1(&tokens).unwrap();
        assert_eq!(s.ranges_m, vec![1.0, 2.0, 3.0]);
        assert_eq!((s.pose.x, s.pose.y, s.pose.theta, s.pose.t_raw), (1.1, 2.2, 0.3, 99.5));
        assert_eq!(s.robot_xy, [1.0, 2.0]);
        assert_eq!((s.angle_min_rad, s.angle_step_rad), (-1.5, 1.5));
    }
}
