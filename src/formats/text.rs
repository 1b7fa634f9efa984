//! Line-oriented text shared by the CSV, NMEA and CARMEN readers: numbered lines straight from
//! the bytes (so one line that is not UTF-8 costs one line, not the file), the simple CSV of
//! the drill tables, and number parsing whose errors name the column and what was found.

use super::error::{ErrorKind, FormatError};

/// One line of a text file.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Line<'a> {
    /// 1-based.
    pub number: u64,
    /// The line without its line ending; `Err` if it is not UTF-8.
    pub text: Result<&'a str, std::str::Utf8Error>,
    /// False for a last line that has no line ending, which is where a cut file ends.
    pub terminated: bool,
}

/// `bytes` without a leading UTF-8 byte order mark (Windows editors write one).
pub(crate) fn strip_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes)
}

/// True for a file with nothing in it but white space (and perhaps a byte order mark, which is
/// what an editor saves for an "empty" file).
pub(crate) fn is_blank(bytes: &[u8]) -> bool {
    strip_bom(bytes).iter().all(u8::is_ascii_whitespace)
}

/// The lines of `bytes`, split at `\n` with a trailing `\r` removed and a UTF-8 byte order
/// mark at the start dropped.
pub(crate) fn lines(bytes: &[u8]) -> impl Iterator<Item = Line<'_>> {
    let bytes = strip_bom(bytes);
    let mut rest = Some(bytes);
    let mut number = 0u64;
    std::iter::from_fn(move || {
        let r = rest?;
        if r.is_empty() {
            rest = None;
            return None;
        }
        number += 1;
        let (line, terminated) = match r.iter().position(|&b| b == b'\n') {
            Some(i) => {
                rest = r.get(i + 1..);
                (r.get(..i).unwrap_or_default(), true)
            }
            None => {
                rest = None;
                // A CRLF file that lost only its last `\n` still ended its last line.
                (r, r.ends_with(b"\r"))
            }
        };
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        Some(Line { number, text: std::str::from_utf8(line), terminated })
    })
}

/// The first line that is not blank and not a `#` comment, with its number.
pub(crate) fn first_content_line(bytes: &[u8]) -> Option<(u64, Result<&str, std::str::Utf8Error>)> {
    lines(bytes)
        .find(|l| !matches!(l.text, Ok(t) if t.trim().is_empty() || t.trim_start().starts_with('#')))
        .map(|l| (l.number, l.text))
}

/// True for lines a table reader passes over: blank ones and `#` comments.
pub(crate) fn is_blank_or_comment(text: &str) -> bool {
    let t = text.trim();
    t.is_empty() || t.starts_with('#')
}

/// The fields of one CSV line: split at commas, trimmed, surrounding double quotes removed
/// (spreadsheets add them). The drill tables never need commas or quotes inside a field.
pub(crate) fn fields(line: &str) -> Vec<&str> {
    line.split(',')
        .map(|f| {
            let f = f.trim();
            f.strip_prefix('"').and_then(|g| g.strip_suffix('"')).unwrap_or(f)
        })
        .collect()
}

/// Checks a CSV header against the expected column names (case-insensitive).
pub(crate) fn header_matches(found: &[&str], expected: &[&str]) -> bool {
    found.len() == expected.len() && found.iter().zip(expected).all(|(a, b)| a.eq_ignore_ascii_case(b))
}

/// A short, printable excerpt of untrusted text for a message.
pub(crate) fn excerpt(s: &str) -> String {
    const MAX_CHARS: usize = 40;
    let clean = printable(s);
    if clean.chars().count() > MAX_CHARS {
        format!("{}…", clean.chars().take(MAX_CHARS).collect::<String>())
    } else {
        clean
    }
}

/// Characters that would act on a terminal or a text's layout instead of showing: control
/// characters (an escape sequence that recolours or clears a terminal) and the bidirectional
/// overrides and isolates (which reorder what follows them).
fn acts(c: char) -> bool {
    c.is_control() || matches!(c, '\u{200E}' | '\u{200F}' | '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
}

/// `s` with each character that [`acts`] shown as `·`: text from a file that a message or a
/// terminal shows as it is (a drill's name).
pub(crate) fn printable(s: &str) -> String {
    s.chars().map(|c| if acts(c) { '·' } else { c }).collect()
}

/// Why a field is not a usable number, as the tail of a message.
fn number_problem(found: &str, value: Option<f64>) -> (ErrorKind, String) {
    match value {
        Some(_) => (ErrorKind::NotFinite, format!("expected a finite number, found \"{}\"", excerpt(found))),
        None if found.is_empty() => (ErrorKind::NotANumber, "expected a number, found nothing".to_string()),
        None => (ErrorKind::NotANumber, format!("expected a number, found \"{}\"", excerpt(found))),
    }
}

/// A finite `f64` from a field, or an error naming the column.
pub(crate) fn parse_f64(file: &str, line: u64, column: &str, found: &str) -> Result<f64, FormatError> {
    match found.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        r => {
            let (kind, why) = number_problem(found, r.ok());
            Err(FormatError::line(file, line, kind, format!("column \"{column}\": {why}")))
        }
    }
}

/// A finite `f32` (laser ranges): a value beyond the `f32` range is an error, not infinity.
pub(crate) fn parse_f32(found: &str) -> Result<f32, (ErrorKind, String)> {
    match found.parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        r => Err(number_problem(found, r.ok().map(f64::from))),
    }
}

/// A non-negative integer field.
pub(crate) fn parse_u32(file: &str, line: u64, column: &str, found: &str) -> Result<u32, FormatError> {
    found.parse::<u32>().map_err(|_| {
        let kind = if found.parse::<f64>().is_ok() { ErrorKind::BadValue } else { ErrorKind::NotANumber };
        FormatError::line(
            file,
            line,
            kind,
            format!(
                "column \"{column}\": expected a whole number from 0 to {}, found \"{}\"",
                u32::MAX,
                excerpt(found)
            ),
        )
    })
}

/// Whether `t_s` seconds (from a drill's start, or a log's first time) could be a drill's: within
/// ±2^53 ms, about 285 000 years, what a beacon event's integer milliseconds hold.
pub(crate) fn within_any_drill(t_s: f64) -> bool {
    const MAX_MS: f64 = 9_007_199_254_740_992.0;
    (t_s * 1000.0).round().abs() <= MAX_MS
}

/// A time in seconds since the drill start, as the tables give it: beyond ±2^53 ms (about
/// 285 000 years, what a beacon event's integer milliseconds hold) it is a damaged value, not
/// a drill, and a bad row. (Kept, one such time would make every good row after it go back in
/// time.)
pub(crate) fn parse_time_s(file: &str, line: u64, column: &str, found: &str) -> Result<f64, FormatError> {
    let t_s = parse_f64(file, line, column, found)?;
    if !within_any_drill(t_s) {
        return Err(FormatError::line(
            file,
            line,
            ErrorKind::BadValue,
            format!("column \"{column}\": {} s is outside any drill", excerpt(found)),
        ));
    }
    Ok(t_s)
}

/// Seconds since the drill start as integer milliseconds (the unit of beacon events).
pub(crate) fn seconds_to_ms(file: &str, line: u64, column: &str, found: &str) -> Result<i64, FormatError> {
    Ok((parse_time_s(file, line, column, found)? * 1000.0).round() as i64)
}

/// `t_ms` written back as seconds with exactly three decimals, so that it reads back exactly.
pub(crate) fn ms_to_seconds_text(t_ms: i64) -> String {
    let sign = if t_ms < 0 { "-" } else { "" };
    let a = t_ms.unsigned_abs();
    format!("{sign}{}.{:03}", a / 1000, a % 1000)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_numbered_and_know_their_ending() {
        let v: Vec<Line> = lines(b"\xEF\xBB\xBFa,b\r\n\nc\xFF\nlast").collect();
        assert_eq!(v.len(), 4);
        assert_eq!(v[0].text, Ok("a,b"));
        assert_eq!(v[1].text, Ok(""));
        assert!(v[2].text.is_err());
        assert_eq!((v[3].number, v[3].terminated), (4, false));
        assert_eq!(lines(b"").count(), 0);
        // A CRLF file that lost only its last `\n` ended its last line.
        let v: Vec<Line> = lines(b"a\r\nb\r").collect();
        assert_eq!((v[1].text, v[1].terminated), (Ok("b"), true));
    }

    #[test]
    fn fields_trim_and_unquote() {
        assert_eq!(fields(" 1.5, \"n01\" ,,x"), vec!["1.5", "n01", "", "x"]);
    }

    #[test]
    fn numbers_reject_text_and_non_finite() {
        assert_eq!(parse_f64("f", 1, "x", "2.5").unwrap(), 2.5);
        let e = parse_f64("f", 3, "x", "abc").unwrap_err();
        assert_eq!(e.to_string(), "f line 3: column \"x\": expected a number, found \"abc\"");
        assert_eq!(parse_f64("f", 3, "x", "NaN").unwrap_err().kind, ErrorKind::NotFinite);
        assert_eq!(parse_f64("f", 3, "x", "1e999").unwrap_err().kind, ErrorKind::NotFinite);
        assert_eq!(parse_f32("1e39").unwrap_err().0, ErrorKind::NotFinite);
    }

    #[test]
    fn milliseconds_round_trip_through_text() {
        for ms in [0i64, 1, 999, 1000, 12_345, -1, -1500, 86_400_000] {
            let s = ms_to_seconds_text(ms);
            assert_eq!(seconds_to_ms("f", 1, "t", &s).unwrap(), ms, "{s}");
        }
        assert_eq!(seconds_to_ms("f", 1, "t", "0.0004").unwrap(), 0);
        assert_eq!(seconds_to_ms("f", 1, "t", "1.2346").unwrap(), 1235);
    }
}
