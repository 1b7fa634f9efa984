//! A node's outdoor GPS fixes from `gps/<node>.nmea` (NMEA 0183 GGA and RMC sentences, read
//! with the `nmea` crate); its GPX tracks are read in `gpx.rs`. These are the GPS position
//! measurements of the paper's Section III-B.
//!
//! NMEA carries absolute UTC, so fixes wait as latitude/longitude in the assembly until the
//! drill's start and origin are settled. GGA gives only the time of day; its date comes from
//! the RMC sentences around it (or from the drill's start when a log has no RMC at all), with
//! a day added when the time of day wraps past midnight. Sentences without a valid fix (GGA
//! quality 0, RMC status V) are the receiver still searching: skipped, and said so once.

use chrono::{Datelike, NaiveDate, NaiveTime, Timelike};

use super::assembly::{Assembly, GeoFix, GeoTime};
use super::error::{ErrorKind, FormatError, RowCheck};
use super::unpack::InFile;
use super::{rfc3339, text, wgs84};

const DAY_S: f64 = 86_400.0;

fn empty_error(file: &InFile, what: &str) -> FormatError {
    FormatError::file(&file.shown, ErrorKind::Empty, format!("the file is empty: expected {what}"))
}

/// True when the text looks like NMEA 0183: the first content line holds a `$xxGGA`-style
/// sentence (possibly after a logger's prefix such as Android's `NMEA,`).
pub(crate) fn looks_like_nmea(first_bytes: &[u8]) -> bool {
    match text::first_content_line(first_bytes) {
        Some((_, Ok(l))) => l.find('$').and_then(|i| l.get(i..)).is_some_and(|s| {
            let b = s.as_bytes();
            b.len() > 6
                && b.get(1..6).is_some_and(|id| id.iter().all(u8::is_ascii_alphanumeric))
                && b.get(6) == Some(&b',')
        }),
        _ => false,
    }
}

/// One GGA or RMC sentence, reduced to what dating and placing a fix needs.
struct Sentence {
    line: u64,
    time_of_day_s: f64,
    /// Days since 1970-01-01 (RMC only).
    day: Option<i64>,
    /// Latitude/longitude if the sentence reports a valid fix.
    fix: Option<(f64, f64)>,
}

fn time_of_day_s(t: NaiveTime) -> f64 {
    f64::from(t.num_seconds_from_midnight()) + f64::from(t.nanosecond()) * 1e-9
}

fn day_number(d: NaiveDate) -> i64 {
    rfc3339::days_from_civil(i64::from(d.year()), d.month(), d.day())
}

/// The sentence part of a log line: from `$` to the checksum, dropping a logger's prefix and
/// suffix (Android writes `NMEA,$GPGGA,…*63,1699400577561`).
fn sentence_text(line: &str) -> Option<&str> {
    let start = line.find('$')?;
    let s = line.get(start..)?;
    match s.find('*') {
        Some(star) => s.get(..star + 3).or(Some(s)),
        None => Some(s.trim_end()),
    }
}

/// Adds the GGA/RMC fixes of an NMEA log as the fixes of the node the file is named after.
pub(crate) fn read_nmea(file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
    let name = file.shown.as_str();
    if file.bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(empty_error(file, "NMEA 0183 sentences"));
    }
    let mut check = RowCheck::new(name, "GGA/RMC sentences");
    let mut sentences = Vec::new();
    for l in text::lines(&file.bytes) {
        let Ok(t) = l.text else {
            continue;
        };
        let Some(s) = sentence_text(t) else { continue };
        let kind = s.get(3..6).unwrap_or("");
        if kind != "GGA" && kind != "RMC" {
            continue;
        }
        check.row();
        let bad = |why: String| FormatError::line(name, l.number, ErrorKind::Corrupt, why);
        match nmea::parse_str(s) {
            Ok(nmea::ParseResult::GGA(g)) => match g.fix_time {
                Some(tod) => sentences.push(Sentence {
                    line: l.number,
                    time_of_day_s: time_of_day_s(tod),
                    day: None,
                    fix: g.fix_type.filter(|f| f.is_valid()).and(g.latitude.zip(g.longitude)),
                }),
                None => check.skip(bad("GGA sentence without a time".to_string())),
            },
            Ok(nmea::ParseResult::RMC(r)) => match r.fix_time {
                Some(tod) => sentences.push(Sentence {
                    line: l.number,
                    time_of_day_s: time_of_day_s(tod),
                    day: r.fix_date.map(day_number),
                    fix: (r.status_of_fix != nmea::sentences::rmc::RmcStatusOfFix::Invalid)
                        .then_some(r.lat.zip(r.lon))
                        .flatten(),
                }),
                None => check.skip(bad("RMC sentence without a time".to_string())),
            },
            Ok(_) => {}
            Err(e) => check.skip(bad(format!("not a valid NMEA 0183 sentence: {e}"))),
        }
    }
    if check.rows() == 0 {
        return Err(FormatError::file(
            name,
            ErrorKind::Missing,
            "no GGA or RMC sentences: expected NMEA 0183 position fixes",
        ));
    }
    // Mostly damaged sentences say more about the file than a missing date would.
    if let Some(e) = check.too_many() {
        return Err(e);
    }
    let days = date_sentences(name, &sentences, asm.drill.config.start_unix_s)?;
    let node = asm.file_node(name, file.stem(), false)?;
    let mut geo = Vec::new();
    let mut last: Option<(f64, u64)> = None;
    let mut without_fix = 0usize;
    for (s, day) in sentences.iter().zip(days) {
        let unix_s = day as f64 * DAY_S + s.time_of_day_s;
        let Some((lat, lon)) = s.fix.filter(|&(lat, lon)| wgs84::is_valid(lat, lon)) else {
            without_fix += 1;
            continue;
        };
        match last {
            // GGA and RMC of the same epoch: one fix.
            Some((prev, _)) if unix_s == prev => continue,
            Some((prev, prev_line)) if unix_s < prev => {
                check.skip(FormatError::line(
                    name,
                    s.line,
                    ErrorKind::TimeBackwards,
                    format!(
                        "time goes backwards: {} after {} on line {prev_line}",
                        rfc3339::format(unix_s),
                        rfc3339::format(prev)
                    ),
                ));
                continue;
            }
            _ => {}
        }
        last = Some((unix_s, s.line));
        geo.push(GeoFix {
            file: name.to_string(),
            node,
            time: GeoTime::Utc(unix_s),
            lat_deg: lat,
            lon_deg: lon,
            indoor: false,
        });
    }
    check.finish(&mut asm.warnings)?;
    if without_fix > 0 {
        asm.warnings
            .push(format!("{name}: skipped {without_fix} sentences without a valid fix (the receiver had none yet)"));
    }
    asm.geo.extend(geo);
    Ok(())
}

/// The day (since 1970-01-01) of every sentence: RMC says it, GGA borrows it from the nearest
/// RMC before it (or the first one after it), corrected across midnight.
fn date_sentences(file: &str, sentences: &[Sentence], start_unix_s: Option<f64>) -> Result<Vec<i64>, FormatError> {
    let half_day = DAY_S / 2.0;
    let first_dated = sentences.iter().find_map(|s| s.day.map(|d| (d, s.time_of_day_s)));
    let mut reference = match (first_dated, start_unix_s) {
        (Some(r), _) => r,
        (None, Some(start)) => ((start / DAY_S).floor() as i64, start.rem_euclid(DAY_S)),
        (None, None) => {
            return Err(FormatError::file(
                file,
                ErrorKind::NoTimes,
                "GGA sentences give only the time of day and no RMC sentence gives the date: add RMC sentences, or a \"start\" to drill.json",
            ));
        }
    };
    let mut days = Vec::with_capacity(sentences.len());
    for s in sentences {
        if let Some(d) = s.day {
            reference = (d, s.time_of_day_s);
            days.push(d);
            continue;
        }
        let (d, tod) = reference;
        let day = if s.time_of_day_s + half_day < tod {
            d + 1
        } else if s.time_of_day_s > tod + half_day {
            d - 1
        } else {
            d
        };
        // Carry the date forward so that a long GGA-only stretch follows midnight.
        reference = (day, s.time_of_day_s);
        days.push(day);
    }
    Ok(days)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn s(tod: f64, day: Option<i64>) -> Sentence {
        Sentence { line: 1, time_of_day_s: tod, day, fix: None }
    }

    #[test]
    fn gga_dates_follow_rmc_and_midnight() {
        // GGA at 23:59:59 before an RMC of day 100 at 00:00:01 belongs to day 99; a GGA at
        // 00:00:02 after an RMC at 23:59:58 of day 100 belongs to day 101.
        let v = [s(86_399.0, None), s(1.0, Some(100)), s(2.0, None)];
        assert_eq!(date_sentences("f", &v, None).unwrap(), vec![99, 100, 100]);
        let v = [s(86_398.0, Some(100)), s(2.0, None), s(3.0, None)];
        assert_eq!(date_sentences("f", &v, None).unwrap(), vec![100, 101, 101]);
        // No RMC: the drill start (day 20 760, 09:00) dates a GGA at 09:00:05.
        let v = [s(32_405.0, None)];
        assert_eq!(date_sentences("f", &v, Some(1_793_696_400.0)).unwrap(), vec![20_760]);
        assert_eq!(date_sentences("f", &v, None).unwrap_err().kind, ErrorKind::NoTimes);
    }

    #[test]
    fn sentence_is_cut_out_of_logger_lines() {
        assert_eq!(sentence_text("NMEA,$GPGGA,1,2*63,1699400577561"), Some("$GPGGA,1,2*63"));
        assert_eq!(sentence_text("$GPRMC,1*6E"), Some("$GPRMC,1*6E"));
        assert!(looks_like_nmea(b"# header\n$GPGSV,3,3,12*7F\n"));
        assert!(looks_like_nmea(b"NMEA,$GPGGA,234257.00,3725*63,1699400577561\n"));
        assert!(!looks_like_nmea(b"FLASER 180 1.0\n"));
    }
}
