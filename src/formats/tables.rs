//! The three measurement tables of a drill folder: `positions.csv` (position measurements,
//! GPS outdoors and PDR indoors), `beacons.csv` (the WiFi beacons behind the neighbour
//! measurements of Section III-A) and `scans.csv` (the laser range scans of Section III-C).
//!
//! A wrong header refuses the file; a bad row (text in a number, NaN, an unknown node, a
//! node's time going backwards, a cut last line) is skipped and counted, and the file is
//! refused only when more than 10 % of its rows are bad.

use super::assembly::{Assembly, GeoFix, GeoTime};
use super::capacity;
use super::error::{ErrorKind, FormatError, NO_LINE_END, RowCheck};
use super::text;
use super::unpack::InFile;
use crate::drill::{BeaconEvent, NodeId, PositionFix, Scan};
use crate::num::Num;

pub const POSITIONS: &str = "positions.csv";
pub const BEACONS: &str = "beacons.csv";
pub const SCANS: &str = "scans.csv";

pub const POSITIONS_XY: [&str; 5] = ["t", "node", "x", "y", "indoor"];
pub const POSITIONS_LATLON: [&str; 5] = ["t", "node", "lat", "lon", "indoor"];
pub const BEACONS_HEADER: [&str; 4] = ["t", "sender", "seq", "receiver"];
pub const SCANS_HEADER: [&str; 8] =
    ["t", "node", "yaw_deg", "pitch_deg", "roll_deg", "angle_min_deg", "angle_step_deg", "ranges"];
/// `scans.csv` with the scanner's own position (local metres), for logs that carry a pose per
/// scan (CARMEN); an empty pair places the scan at the node's position like the short header.
pub const SCANS_HEADER_POSE: [&str; 10] =
    ["t", "node", "yaw_deg", "pitch_deg", "roll_deg", "angle_min_deg", "angle_step_deg", "ranges", "x", "y"];

/// How a table's last line without a line end is taken.
#[derive(Clone, Copy, PartialEq, Eq)]
enum LastLine {
    /// Read when it reads: cut anywhere, it lacks a column or a value (positions.csv, whose
    /// last column is `indoor`).
    ReadIfWhole,
    /// Skipped, whether or not it reads: cut inside its last field it still reads, as a scan
    /// that lost ranges or a range that lost digits, a reception without its receiver.
    Skip,
}

/// Reads the header of a table and hands every data row (line number, fields) to `row`,
/// which returns `Err` to skip the row, or an error of [`ErrorKind::TooLarge`] to refuse the
/// file (a row past what a drill holds).
fn each_row(
    file: &InFile,
    accepted: &[&[&str]],
    last_line: LastLine,
    mut row: impl FnMut(usize, u64, &[&str]) -> Result<(), FormatError>,
    warnings: &mut Vec<String>,
) -> Result<(), FormatError> {
    let name = file.shown.as_str();
    let wanted = accepted.iter().map(|h| h.join(",")).collect::<Vec<_>>().join("` or `");
    if text::is_blank(&file.bytes) {
        return Err(FormatError::empty(name, format_args!("the header line `{wanted}`")));
    }
    let mut lines = text::lines(&file.bytes).skip_while(|l| matches!(l.text, Ok(t) if text::is_blank_or_comment(t)));
    let Some(first) = lines.next() else {
        return Err(FormatError::file(
            name,
            ErrorKind::Empty,
            format!("only comments: expected the header line `{wanted}`"),
        ));
    };
    let layout = match first.text {
        Ok(t) => {
            let found = text::fields(t);
            accepted.iter().position(|h| text::header_matches(&found, h)).ok_or_else(|| {
                FormatError::line(
                    name,
                    first.number,
                    ErrorKind::Header,
                    format!("wrong header: expected `{wanted}`, found `{}`", text::excerpt(t)),
                )
            })?
        }
        Err(_) => {
            return Err(FormatError::line(
                name,
                first.number,
                ErrorKind::Corrupt,
                format!("not text: expected the header line `{wanted}`"),
            ));
        }
    };
    let columns = accepted.get(layout).map_or(0, |h| h.len());
    let mut check = RowCheck::new(name, "rows");
    for l in lines {
        let t = match l.text {
            Ok(t) if text::is_blank_or_comment(t) => continue,
            Ok(t) => t,
            Err(_) => {
                check.row();
                check.skip(FormatError::line(name, l.number, ErrorKind::Corrupt, "not UTF-8 text"));
                continue;
            }
        };
        check.row();
        // The fields are counted before they are collected: a damaged line may hold millions.
        let found = t.bytes().filter(|&b| b == b',').count() + 1;
        let result = if found != columns {
            let (kind, why) = if !l.terminated && found < columns {
                (ErrorKind::Truncated, "the line is cut short (is the file truncated?)")
            } else {
                (ErrorKind::BadValue, "wrong number of columns")
            };
            Err(FormatError::line(name, l.number, kind, format!("{why}: expected {columns} columns, found {found}")))
        } else if !l.terminated && last_line == LastLine::Skip {
            Err(FormatError::line(name, l.number, ErrorKind::Truncated, NO_LINE_END))
        } else {
            row(layout, l.number, &text::fields(t))
        };
        match result {
            Err(e) if e.kind == ErrorKind::TooLarge => return Err(e),
            Err(e) => check.skip_line(e, l.terminated),
            Ok(()) => {}
        }
    }
    check.finish(warnings)
}

/// The last time seen for each node, to refuse rows whose time goes backwards.
struct Clock {
    last: Vec<Option<(f64, u64)>>,
}

impl Clock {
    fn new(nodes: usize) -> Clock {
        Clock { last: vec![None; nodes] }
    }

    fn check(&mut self, file: &str, line: u64, node_name: &str, node: NodeId, t: f64) -> Result<(), FormatError> {
        let slot = self.last.get_mut(usize::from(node));
        if let Some(Some((prev, prev_line))) = slot.as_deref()
            && t < *prev
        {
            return Err(FormatError::line(
                file,
                line,
                ErrorKind::TimeBackwards,
                format!(
                    "time goes backwards for node \"{node_name}\": t = {} s after t = {} s on line {prev_line}",
                    Num(t),
                    Num(*prev)
                ),
            ));
        }
        if let Some(s) = slot {
            *s = Some((t, line));
        }
        Ok(())
    }
}

fn indoor_flag(file: &str, line: u64, found: &str) -> Result<bool, FormatError> {
    match found {
        "0" => Ok(false),
        "1" => Ok(true),
        _ => Err(FormatError::line(
            file,
            line,
            ErrorKind::BadValue,
            format!("column \"indoor\": expected 0 or 1, found \"{}\"", text::excerpt(found)),
        )),
    }
}

/// `positions.csv`: `t,node,x,y,indoor` in metres, or `t,node,lat,lon,indoor` in degrees.
pub(crate) fn read_positions(file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
    let name = file.shown.clone();
    let mut clock = Clock::new(asm.drill.nodes.len());
    let index = asm.node_index();
    let mut fixes = Vec::new();
    let mut geo = Vec::new();
    let mut warnings = Vec::new();
    let held = asm.fixes_held();
    let accepted: [&[&str]; 2] = [&POSITIONS_XY, &POSITIONS_LATLON];
    each_row(
        file,
        &accepted,
        LastLine::ReadIfWhole,
        |layout, line, f| {
            let [t, node, a, b, indoor] = f else { return Ok(()) };
            let t_s = text::parse_time_s(&name, line, "t", t)?;
            let id = asm.row_node(&index, &name, line, "node", node)?;
            let indoor = indoor_flag(&name, line, indoor)?;
            let (ca, cb) = if layout == 0 { ("x", "y") } else { ("lat", "lon") };
            let xy = match (a.is_empty(), b.is_empty()) {
                (true, true) => None,
                (false, false) => Some([text::parse_f64(&name, line, ca, a)?, text::parse_f64(&name, line, cb, b)?]),
                _ => {
                    return Err(FormatError::line(
                        &name,
                        line,
                        ErrorKind::BadValue,
                        format!("columns \"{ca}\" and \"{cb}\": give both, or leave both empty for \"no fix\""),
                    ));
                }
            };
            if layout == 1
                && let Some([lat, lon]) = xy
                && !super::wgs84::is_valid(lat, lon)
            {
                return Err(FormatError::line(
                    &name,
                    line,
                    ErrorKind::BadValue,
                    format!("({}, {}) is not a latitude/longitude", Num(lat), Num(lon)),
                ));
            }
            clock.check(&name, line, node, id, t_s)?;
            capacity::check(&name, line, held + fixes.len() + geo.len(), capacity::MAX_FIXES, "position fixes")?;
            match (layout, xy) {
                (1, Some([lat_deg, lon_deg])) => geo.push(GeoFix {
                    file: name.clone(),
                    node: id,
                    time: GeoTime::SinceStart(t_s),
                    lat_deg,
                    lon_deg,
                    indoor,
                }),
                _ => fixes.push(PositionFix { t_s, node: id, xy, indoor }),
            }
            Ok(())
        },
        &mut warnings,
    )?;
    asm.drill.fixes.extend(fixes);
    asm.geo.extend(geo);
    asm.warnings.extend(warnings);
    Ok(())
}

/// `beacons.csv`: `t,sender,seq,receiver`; an empty receiver is the transmission itself.
pub(crate) fn read_beacons(file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
    let name = file.shown.clone();
    let mut clock = Clock::new(asm.drill.nodes.len());
    let index = asm.node_index();
    let mut events = Vec::new();
    let mut warnings = Vec::new();
    let held = asm.drill.beacons.len();
    each_row(
        file,
        &[&BEACONS_HEADER],
        LastLine::Skip,
        |_, line, f| {
            let [t, sender, seq, receiver] = f else { return Ok(()) };
            let t_ms = text::seconds_to_ms(&name, line, "t", t)?;
            let sender_id = asm.row_node(&index, &name, line, "sender", sender)?;
            let seq = text::parse_u32(&name, line, "seq", seq)?;
            let receiver_id =
                if receiver.is_empty() { None } else { Some(asm.row_node(&index, &name, line, "receiver", receiver)?) };
            if receiver_id == Some(sender_id) {
                return Err(FormatError::line(
                    &name,
                    line,
                    ErrorKind::BadValue,
                    "a node cannot receive its own beacon",
                ));
            }
            // A node's own clock: the receiver's for a reception, the sender's for a transmission.
            let (clock_name, clock_id) = match receiver_id {
                Some(r) => (*receiver, r),
                None => (*sender, sender_id),
            };
            clock.check(&name, line, clock_name, clock_id, t_ms as f64 / 1000.0)?;
            capacity::check(&name, line, held + events.len(), capacity::MAX_BEACON_EVENTS, "beacon events")?;
            events.push(BeaconEvent { t_ms, sender: sender_id, seq, receiver: receiver_id });
            Ok(())
        },
        &mut warnings,
    )?;
    asm.drill.beacons.extend(events);
    asm.warnings.extend(warnings);
    Ok(())
}

/// The ranges field: space-separated metres, kept as they are (the engine decides what is a
/// return).
fn parse_ranges(file: &str, line: u64, found: &str) -> Result<Vec<f32>, FormatError> {
    let ranges = found
        .split_ascii_whitespace()
        .enumerate()
        .map(|(j, r)| {
            text::parse_f32(r).map_err(|(kind, why)| {
                FormatError::line(file, line, kind, format!("column \"ranges\", beam {j}: {why}"))
            })
        })
        .collect::<Result<Vec<f32>, _>>()?;
    if ranges.is_empty() {
        return Err(FormatError::line(
            file,
            line,
            ErrorKind::BadValue,
            "column \"ranges\": expected at least one range",
        ));
    }
    Ok(ranges)
}

/// `scans.csv`: one laser sweep per row, taken where the node is at `t`.
pub(crate) fn read_scans(file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
    let name = file.shown.clone();
    let mut clock = Clock::new(asm.drill.nodes.len());
    let index = asm.node_index();
    let mut scans = Vec::new();
    let mut warnings = Vec::new();
    let mut without_scanner: Vec<NodeId> = Vec::new();
    let held = asm.drill.scans.len();
    each_row(
        file,
        &[&SCANS_HEADER, &SCANS_HEADER_POSE],
        LastLine::Skip,
        |_, line, f| {
            let (t, node, yaw, pitch, roll, amin, astep, ranges, pose) = match f {
                [t, node, yaw, pitch, roll, amin, astep, ranges] => {
                    (t, node, yaw, pitch, roll, amin, astep, ranges, None)
                }
                [t, node, yaw, pitch, roll, amin, astep, ranges, x, y] => {
                    (t, node, yaw, pitch, roll, amin, astep, ranges, Some((x, y)))
                }
                _ => return Ok(()),
            };
            let xy = match pose {
                None => None,
                Some((x, y)) if x.is_empty() && y.is_empty() => None,
                Some((x, y)) if !x.is_empty() && !y.is_empty() => {
                    Some([text::parse_f64(&name, line, "x", x)?, text::parse_f64(&name, line, "y", y)?])
                }
                Some(_) => {
                    return Err(FormatError::line(
                        &name,
                        line,
                        ErrorKind::BadValue,
                        "columns \"x\" and \"y\": give both, or leave both empty to place the scan at the node",
                    ));
                }
            };
            capacity::check(&name, line, held + scans.len(), capacity::MAX_SCANS, "scans")?;
            let t_s = text::parse_time_s(&name, line, "t", t)?;
            let id = asm.row_node(&index, &name, line, "node", node)?;
            let deg = |col: &str, v: &str| text::parse_f64(&name, line, col, v);
            // A tilt in degrees: one turn either way at most (10⁴¹° is no tilt, and would not
            // even fit the engine's f32). Headings may be unwrapped, and are not bounded.
            let tilt = |col: &str, v: &str| match deg(col, v)? {
                d if d.abs() <= 360.0 => Ok(d),
                d => Err(FormatError::line(
                    &name,
                    line,
                    ErrorKind::BadValue,
                    format!("column \"{col}\": {} degrees is more than a full turn (at most ±360)", Num(d)),
                )),
            };
            let scan = Scan {
                t_s,
                node: id,
                yaw_rad: deg("yaw_deg", yaw)?.to_radians(),
                pitch_rad: tilt("pitch_deg", pitch)?.to_radians() as f32,
                roll_rad: tilt("roll_deg", roll)?.to_radians() as f32,
                angle_min_rad: deg("angle_min_deg", amin)?.to_radians(),
                angle_step_rad: deg("angle_step_deg", astep)?.to_radians(),
                ranges_m: parse_ranges(&name, line, ranges)?.into(),
                xy,
            };
            clock.check(&name, line, node, id, t_s)?;
            if asm.drill.nodes.get(usize::from(id)).is_some_and(|n| !n.lrs) && !without_scanner.contains(&id) {
                without_scanner.push(id);
            }
            scans.push(scan);
            Ok(())
        },
        &mut warnings,
    )?;
    for id in without_scanner {
        if let Some(n) = asm.drill.nodes.get_mut(usize::from(id)) {
            warnings.push(format!(
                "{name}: node \"{}\" has scans but is declared with \"lrs\": false; it now counts as a scanner node",
                n.name
            ));
            n.lrs = true;
        }
    }
    asm.drill.scans.extend(scans);
    asm.warnings.extend(warnings);
    Ok(())
}
