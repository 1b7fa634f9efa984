//! A node's outdoor GPS fixes from `gps/<node>.nmea` (NMEA 0183 GGA and RMC sentences, read
//! with the `nmea` crate); its GPX tracks are read in `gpx.rs`. These are the GPS position
//! measurements of the paper's Section III-B.
//!
//! NMEA carries absolute UTC, so fixes wait as latitude/longitude in the assembly until the
//! drill's start and origin are settled. GGA gives only the time of day; its date comes from
//! the RMC sentences around it (or from the drill's start when a log has no RMC at all), with
//! a day added when the time of day wraps past midnight. Sentences without a GPS fix (GGA
//! quality 0, RMC status V, dead reckoning, a receiver searching that has no time yet) are
//! skipped and counted in one warning; a last line cut off without its line end is the log
//! ending, not damage.

use chrono::{Datelike, NaiveDate, NaiveTime, Timelike};
use nmea::sentences::rmc::RmcStatusOfFix;

use super::assembly::{Assembly, GeoFix};
use super::capacity;
use super::error::{ErrorKind, FormatError, RowCheck};
use super::unpack::InFile;
use super::{rfc3339, text, wgs84};
use crate::num::Num;

const DAY_S: f64 = 86_400.0;

/// True when the text looks like NMEA 0183: the first content line holds a sentence, `$`, an
/// address of a talker and type (`GPGGA`) or a proprietary one (`PMTK011`, `PSRF150`: loggers
/// start with their own), then `,` or `*` (possibly after a logger's prefix such as Android's
/// `NMEA,`).
pub(crate) fn looks_like_nmea(first_bytes: &[u8]) -> bool {
    match text::first_content_line(first_bytes) {
        Some((_, Ok(l))) => l.find('$').and_then(|i| l.get(i + 1..)).is_some_and(|s| {
            let address = s.bytes().take_while(u8::is_ascii_alphanumeric).count();
            (5..=10).contains(&address) && matches!(s.as_bytes().get(address), Some(b',' | b'*'))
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

/// The NMEA checksum of a sentence's body (the characters between `$` and `*`).
fn checksum(body: &str) -> u8 {
    body.bytes().fold(0u8, |a, b| a ^ b)
}

/// Whether the checksum after `*` matches the bytes between `$` and `*`.
fn checksum_ok(sentence: &str) -> bool {
    let Some((body, sum)) = sentence.strip_prefix('$').and_then(|s| s.split_once('*')) else { return false };
    sum.get(..2).and_then(|h| u8::from_str_radix(h, 16).ok()) == Some(checksum(body))
}

/// True for an intact GGA or RMC sentence that says there is no fix, in a form the `nmea`
/// crate refuses: a GGA whose quality field is empty (receivers write `$GPGGA,120000,,,,,,,,,,,,,*xx`
/// while they search).
fn says_no_fix(sentence: &str) -> bool {
    if !checksum_ok(sentence) {
        return false;
    }
    let body = sentence.split('*').next().unwrap_or("");
    // Only the first fields are asked about (a damaged line may hold millions).
    let fields: Vec<&str> = body.split(',').take(8).collect();
    match (sentence.get(3..6), fields.len()) {
        // Quality 0 or empty is no fix; 6 and above (dead reckoning, typed in, simulated, and
        // codes the parser does not know) is not a measured one.
        (Some("GGA"), n) if n > 6 => {
            let quality = fields[6].trim();
            quality.is_empty() || quality == "0" || quality.parse::<u32>().is_ok_and(|q| q >= 6)
        }
        (Some("RMC"), n) if n > 2 => matches!(fields[2].trim(), "" | "V"),
        _ => false,
    }
}

/// What is wrong with a sentence the `nmea` crate refused, in words.
fn parse_problem(kind: &str, e: &nmea::Error<'_>) -> String {
    match e {
        nmea::Error::ChecksumMismatch { calculated, found } => format!(
            "checksum mismatch: the {kind} sentence says *{found:02X}, its characters give *{calculated:02X} (a damaged line)"
        ),
        nmea::Error::ParsingError(_) => {
            format!("{kind} sentence whose fields cannot be read (a damaged or cut line, or a field out of its format)")
        }
        nmea::Error::ASCII | nmea::Error::Utf8Decoding => format!("{kind} sentence with characters that are not ASCII"),
        nmea::Error::SentenceLength(n) => {
            format!("{kind} sentence of {n} characters, longer than NMEA 0183 allows (82)")
        }
        other => format!("not a valid NMEA 0183 sentence: {other}"),
    }
}

/// Adds the GGA/RMC fixes of an NMEA log as the fixes of the node the file is named after.
pub(crate) fn read_nmea(file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
    let name = file.shown.as_str();
    if text::is_blank(&file.bytes) {
        return Err(FormatError::empty(&file.shown, "NMEA 0183 sentences"));
    }
    let mut check = RowCheck::new(name, "GGA/RMC sentences");
    let mut sentences = Vec::new();
    // Sentences that report no fix: the receiver still searching (before its first fix it may
    // not even know the time: u-blox writes `$GPRMC,,V,,,,,,,,,,N*53`).
    let mut without_fix = 0usize;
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
        let dated = |tod: Option<NaiveTime>, day: Option<i64>, fix: Option<(f64, f64)>| {
            tod.map(|tod| Sentence { line: l.number, time_of_day_s: time_of_day_s(tod), day, fix })
        };
        let (sentence, valid) = match nmea::parse_str(s) {
            Ok(nmea::ParseResult::GGA(g)) => {
                let valid = g.fix_type.is_some_and(|f| f.is_valid());
                (dated(g.fix_time, None, g.latitude.zip(g.longitude).filter(|_| valid)), valid)
            }
            Ok(nmea::ParseResult::RMC(r)) => {
                // Status A, and a mode (NMEA 2.3 and later) that is a measured fix: not E
                // (dead reckoning), N, M (typed in) or S (simulated).
                let valid = r.status_of_fix != RmcStatusOfFix::Invalid
                    && r.faa_mode.is_none_or(|m| nmea::sentences::FixType::from(m).is_valid());
                (dated(r.fix_time, r.fix_date.map(day_number), r.lat.zip(r.lon).filter(|_| valid)), valid)
            }
            Ok(_) => continue,
            Err(_) if says_no_fix(s) => (None, false),
            Err(e) => {
                check.skip_line(bad(parse_problem(kind, &e)), l.terminated);
                continue;
            }
        };
        match sentence {
            Some(s) => {
                capacity::check(name, l.number, sentences.len(), capacity::MAX_FIXES, "GGA and RMC sentences")?;
                sentences.push(s);
            }
            None if !valid => without_fix += 1,
            None => check.skip_line(bad(format!("{kind} sentence with a fix but without a time")), l.terminated),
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
    // A log of searching only has nothing to date.
    let days = if sentences.is_empty() {
        Vec::new()
    } else {
        date_sentences(name, &sentences, asm.drill.config.start_unix_s)?
    };
    let node = asm.file_node(name, file.stem(), false)?;
    let mut geo = Vec::new();
    let held = asm.fixes_held();
    let mut last: Option<(f64, u64)> = None;
    for (s, day) in sentences.iter().zip(days) {
        let unix_s = day as f64 * DAY_S + s.time_of_day_s;
        let Some((lat, lon)) = s.fix else {
            without_fix += 1;
            continue;
        };
        if !wgs84::is_valid(lat, lon) {
            check.skip(FormatError::line(
                name,
                s.line,
                ErrorKind::BadValue,
                format!("latitude {} and longitude {} are not a position on Earth", Num(lat), Num(lon)),
            ));
            continue;
        }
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
        capacity::check(name, s.line, held + geo.len(), capacity::MAX_FIXES, "position fixes")?;
        geo.push(GeoFix::gps(name, node, unix_s, lat, lon));
    }
    let rows = check.rows();
    check.finish(&mut asm.warnings)?;
    if geo.is_empty() {
        // A receiver that searched the whole log (a responder indoors throughout): said, but
        // not refused, so that one logger without a fix does not keep the rest of a drill from
        // opening.
        asm.warnings.push(format!(
            "{name}: none of its {rows} GGA/RMC sentences gives a GPS fix to use ({without_fix} report no fix: a receiver still searching, or dead reckoning); the log adds no position"
        ));
    } else if without_fix > 0 {
        asm.warnings
            .push(format!("{name}: skipped {without_fix} sentences that report no GPS fix (a receiver still searching, or dead reckoning)"));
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

    /// An NMEA line with its checksum.
    fn nmea(body: &str) -> String {
        format!("${body}*{:02X}\n", checksum(body))
    }

    /// RMC fixes at 12:00:00 + i s of 2024-03-15, 1.241 m apart eastwards.
    fn rmc(i: u32) -> String {
        nmea(&format!("GPRMC,1200{i:02}.00,A,4807.038,N,01131.{:03},E,0.0,0.0,150324,,,A", i))
    }

    fn load(text: &str) -> Result<crate::formats::Loaded, FormatError> {
        crate::formats::load_files(vec![("n01.nmea".to_string(), text.as_bytes().to_vec())], &Default::default())
    }

    #[test]
    fn a_receiver_searching_without_a_time_is_no_fix() {
        // A u-blox receiver before its first fix: RMC and GGA without a time, an empty quality
        // field, then 5 fixes. Nine searching sentences of fourteen are not damage: the 5 fixes
        // load, and one warning counts the 9.
        let mut text = String::new();
        for _ in 0..3 {
            text += &nmea("GPRMC,,V,,,,,,,,,,N");
            text += &nmea("GPGGA,,,,,,0,00,99.99,,,,,,");
            text += &nmea("GPGGA,115959,,,,,,,,,,,,,");
        }
        for i in 0..5 {
            text += &rmc(i);
        }
        let l = load(&text).unwrap();
        assert_eq!(l.drill.fixes.len(), 5);
        assert!(
            l.warnings.iter().any(|w| w.contains("skipped 9 sentences that report no GPS fix")),
            "{:?}",
            l.warnings
        );
    }

    #[test]
    fn a_log_of_searching_alone_adds_no_position_and_says_so() {
        // Nine sentences, none with a fix: the log loads (one logger without a fix must not keep
        // a drill from opening) and one warning says it adds no position.
        let text = (0..3)
            .map(|_| {
                nmea("GPRMC,,V,,,,,,,,,,N") + &nmea("GPGGA,,,,,,0,00,99.99,,,,,,") + &nmea("GPGGA,115959,,,,,,,,,,,,,")
            })
            .collect::<String>();
        let l = load(&text).unwrap();
        assert!(l.drill.fixes.is_empty());
        let said = "n01.nmea: none of its 9 GGA/RMC sentences gives a GPS fix to use (9 report no fix";
        assert!(l.warnings.iter().any(|w| w.starts_with(said)), "{:?}", l.warnings);
        // Dead reckoning alone is no GPS fix either.
        let l = load(&nmea("GPRMC,120004.00,A,4807.038,N,01131.004,E,0.0,0.0,150324,,,E")).unwrap();
        assert!(l.warnings.iter().any(|w| w.contains("none of its 1 GGA/RMC sentences")), "{:?}", l.warnings);
    }

    #[test]
    fn dead_reckoning_and_damage_are_not_fixes() {
        // Mode E (dead reckoning) in RMC is not a GPS fix: 4 of the 5 remain. A damaged
        // checksum among 12 sentences is skipped and named as such.
        let mut text: String = (0..4).map(rmc).collect();
        text += &nmea("GPRMC,120004.00,A,4807.038,N,01131.004,E,0.0,0.0,150324,,,E");
        let l = load(&text).unwrap();
        assert_eq!(l.drill.fixes.len(), 4);
        let mut text: String = (0..11).map(rmc).collect();
        text += &rmc(11).replace("*", "*0");
        let l = load(&text).unwrap();
        assert_eq!(l.drill.fixes.len(), 11);
        assert!(l.warnings.iter().any(|w| w.contains("line 12: checksum mismatch")), "{:?}", l.warnings);
    }

    #[test]
    fn gga_qualities_above_5_are_no_fix_and_positions_off_the_earth_are_bad_lines() {
        // GGA of quality 9, which the parser does not know, among 11 RMC fixes: skipped as no
        // fix, as 6 to 8 are, not refused as unreadable.
        let mut text: String = (0..11).map(rmc).collect();
        text += &nmea("GPGGA,120011.00,4807.038,N,01131.011,E,9,08,0.9,545.4,M,46.9,M,,");
        let l = load(&text).unwrap();
        assert_eq!(l.drill.fixes.len(), 11);
        assert!(
            l.warnings.iter().any(|w| w.contains("skipped 1 sentences that report no GPS fix")),
            "{:?}",
            l.warnings
        );
        // A latitude of 99° 99.9999' is a bad line, named, not a sentence without a fix.
        let mut text: String = (0..11).map(rmc).collect();
        text += &nmea("GPRMC,120011.00,A,9999.9999,N,01131.011,E,0.0,0.0,150324,,,A");
        let l = load(&text).unwrap();
        assert_eq!(l.drill.fixes.len(), 11);
        assert!(
            l.warnings.iter().any(|w| w.contains("line 12: latitude 100.") && w.contains("not a position on Earth")),
            "{:?}",
            l.warnings
        );
    }

    #[test]
    fn a_log_cut_off_mid_line_keeps_its_complete_lines() {
        // Four fixes and the first 30 characters of a fifth, without a line end: 1 bad line in
        // 5 would be refused (over 10 %), but a cut last line is the log ending, not damage.
        let mut text: String = (0..4).map(rmc).collect();
        text += &rmc(4)[..30];
        let l = load(&text).unwrap();
        assert_eq!(l.drill.fixes.len(), 4);
        assert!(l.warnings.iter().any(|w| w.contains("line 5") && w.contains("cut off")), "{:?}", l.warnings);
        // The same line cut with its line end is damage: refused.
        let mut text: String = (0..4).map(rmc).collect();
        text += &rmc(4)[..30];
        text += "\n";
        assert!(load(&text).unwrap_err().message.contains("1 of 5 GGA/RMC sentences are bad"));
    }

    #[test]
    fn loggers_that_start_with_their_own_sentences_are_nmea() {
        // MediaTek and SiRF loggers begin with proprietary sentences.
        assert!(looks_like_nmea(b"$PMTK011,MTKGPS*08\n$GPRMC,1*6E\n"));
        assert!(looks_like_nmea(b"$PSRF150,1*3E\n"));
        assert!(!looks_like_nmea(b"$GP,1\n"));
        assert!(!looks_like_nmea(b"price $12,50\n"));
    }
}
