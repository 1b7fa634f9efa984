//! RFC 3339 timestamps (`2026-11-03T09:00:00Z`) to and from seconds since the Unix epoch, for
//! the manifest's `start`, and the civil-calendar arithmetic the GPS readers share.
//!
//! Strict on purpose: a typo in a drill's start shifts every GPS fix against the rest of the
//! team, so anything that is not exactly `YYYY-MM-DDTHH:MM:SS[.frac](Z|±HH:MM)` is refused.

/// Days from 1970-01-01 to the given proleptic Gregorian date (H. Hinnant's algorithm).
pub fn days_from_civil(year: i64, month: u32, day: u32) -> i64 {
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let m = i64::from(month);
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + i64::from(day) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The date of a day number from [`days_from_civil`].
pub fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

fn is_leap(year: i64) -> bool {
    (year % 4 == 0 && year % 100 != 0) || year % 400 == 0
}

fn days_in_month(year: i64, month: u32) -> u32 {
    match month {
        2 if is_leap(year) => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

/// Reads exactly `n` ASCII digits at `pos`.
fn digits(s: &[u8], pos: usize, n: usize) -> Option<u32> {
    let part = s.get(pos..pos + n)?;
    part.iter().try_fold(0u32, |acc, &c| c.is_ascii_digit().then(|| acc * 10 + u32::from(c - b'0')))
}

fn expect_byte(s: &[u8], pos: usize, allowed: &[u8]) -> Result<(), String> {
    match s.get(pos) {
        Some(c) if allowed.contains(c) => Ok(()),
        _ => Err(format!("expected '{}' at character {}", char::from(allowed[0]), pos + 1)),
    }
}

/// Seconds since the Unix epoch of an RFC 3339 date-time. The error says what was expected.
pub fn parse(text: &str) -> Result<f64, String> {
    let s = text.as_bytes();
    let num = |pos: usize, n: usize, what: &str| {
        digits(s, pos, n).ok_or_else(|| format!("expected {n} digits of the {what} at character {}", pos + 1))
    };
    let year = num(0, 4, "year")?;
    expect_byte(s, 4, b"-")?;
    let month = num(5, 2, "month")?;
    expect_byte(s, 7, b"-")?;
    let day = num(8, 2, "day")?;
    expect_byte(s, 10, b"Tt ")?;
    let hour = num(11, 2, "hour")?;
    expect_byte(s, 13, b":")?;
    let minute = num(14, 2, "minute")?;
    expect_byte(s, 16, b":")?;
    let second = num(17, 2, "second")?;
    let year = i64::from(year);
    if !(1..=12).contains(&month) || day < 1 || day > days_in_month(year, month) {
        return Err(format!("{year:04}-{month:02}-{day:02} is not a date"));
    }
    // 60 is a leap second, which RFC 3339 allows.
    if hour > 23 || minute > 59 || second > 60 {
        return Err(format!("{hour:02}:{minute:02}:{second:02} is not a time of day"));
    }
    let mut pos = 19;
    let mut fraction = 0.0;
    if s.get(pos) == Some(&b'.') {
        let start = pos + 1;
        let n = s.get(start..).map_or(0, |r| r.iter().take_while(|c| c.is_ascii_digit()).count());
        if n == 0 {
            return Err(format!("expected digits after the '.' at character {}", pos + 1));
        }
        let frac_text = text.get(pos..start + n).unwrap_or("");
        fraction = format!("0{frac_text}").parse::<f64>().map_err(|e| e.to_string())?;
        pos = start + n;
    }
    let offset_s: i64 = match s.get(pos) {
        Some(b'Z' | b'z') => {
            pos += 1;
            0
        }
        Some(&sign @ (b'+' | b'-')) => {
            let oh = num(pos + 1, 2, "offset hours")?;
            expect_byte(s, pos + 3, b":")?;
            let om = num(pos + 4, 2, "offset minutes")?;
            if oh > 23 || om > 59 {
                return Err(format!("{oh:02}:{om:02} is not a UTC offset"));
            }
            pos += 6;
            let o = i64::from(oh * 3600 + om * 60);
            if sign == b'-' { -o } else { o }
        }
        _ => return Err(format!("expected 'Z' or a UTC offset like +09:00 at character {}", pos + 1)),
    };
    if pos != s.len() {
        return Err(format!("unexpected text after the time at character {}", pos + 1));
    }
    let whole = days_from_civil(year, month, day) * 86_400 + i64::from(hour * 3600 + minute * 60 + second) - offset_s;
    Ok(whole as f64 + fraction)
}

/// The RFC 3339 text (UTC, `Z`) of a time, with as many fractional digits as it takes for
/// [`parse`] to give back exactly `unix_s`.
pub fn format(unix_s: f64) -> String {
    let whole = unix_s.floor();
    // Exact: `whole` and `unix_s` are within 1 of each other.
    let frac = unix_s - whole;
    let secs = whole as i64;
    let (days, sod) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let (y, mo, d) = civil_from_days(days);
    // The fewest fractional digits that read back to `unix_s` (".187", not the binary
    // expansion ".18700003623962402").
    const MAX_DIGITS: usize = 17;
    let mut frac_text = String::new();
    if frac > 0.0 {
        let exact = format!("{frac}");
        frac_text = exact.strip_prefix('0').unwrap_or(&exact).to_string();
        for digits in 1..MAX_DIGITS {
            let f = format!("{frac:.digits$}");
            if f.starts_with("0.") && f.parse::<f64>().is_ok_and(|v| whole + v == unix_s) {
                frac_text = f.strip_prefix('0').unwrap_or(&f).to_string();
                break;
            }
        }
    }
    format!("{y:04}-{mo:02}-{d:02}T{:02}:{:02}:{:02}{frac_text}Z", sod / 3600, sod / 60 % 60, sod % 60)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn known_instants() {
        // 2026-11-03T09:00:00Z: 20 760 days after the epoch (counted with `date -d`), plus 9 h.
        assert_eq!(parse("2026-11-03T09:00:00Z").unwrap(), 1_793_696_400.0);
        assert_eq!(parse("1970-01-01T00:00:00Z").unwrap(), 0.0);
        // The same instant written with a +09:00 offset (Japan).
        assert_eq!(parse("2026-11-03T18:00:00+09:00").unwrap(), 1_793_696_400.0);
        assert_eq!(parse("2008-08-16T16:01:30.187Z").unwrap(), 1_218_902_490.187);
        assert_eq!(parse("2024-02-29T00:00:00Z").unwrap(), 1_709_164_800.0);
    }

    #[test]
    fn refuses_what_is_not_rfc3339() {
        for bad in [
            "",
            "2026-11-03",
            "2026-11-03T09:00:00",
            "2026-13-03T09:00:00Z",
            "2025-02-29T09:00:00Z",
            "2026-11-03T24:00:00Z",
            "2026-11-03T09:00:00.Z",
            "2026-11-03T09:00:00Zjunk",
            "26-11-03T09:00:00Z",
            "2026-11-03T09:00:00+9:00",
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn format_reads_back_exactly() {
        for t in [0.0, 1_793_696_400.0, 1_218_902_490.187, -86_399.5, 1.0e-6, 1_699_400_577.561] {
            let s = format(t);
            assert_eq!(parse(&s).unwrap(), t, "{s}");
        }
        assert_eq!(format(1_793_696_400.0), "2026-11-03T09:00:00Z");
        assert_eq!(format(1_218_902_490.0 + 0.187), "2008-08-16T16:01:30.187Z");
    }

    #[test]
    fn calendar_round_trips() {
        for days in [-719_468, -1, 0, 1, 11_016, 20_760, 2_932_896] {
            let (y, m, d) = civil_from_days(days);
            assert_eq!(days_from_civil(y, m, d), days);
        }
    }
}
