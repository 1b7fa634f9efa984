//! The typed error of every drill reader, and the bookkeeping that lets a reader skip a bad
//! row and go on.
//!
//! A commander reads these messages in the field, so each one names the file, the place in it
//! (line, byte offset or item) and what was expected there. A reader that can survive a bad
//! row (one corrupt scan among thousands) records it in a [`RowCheck`] instead of failing; the
//! check refuses the whole file only when more than [`MAX_BAD_FRACTION`] of its rows are bad,
//! because then the file is more likely the wrong file than a damaged one.

use std::fmt;

/// Above this fraction of bad rows a file is refused rather than read with gaps.
pub const MAX_BAD_FRACTION: f64 = 0.10;

/// Why a last line without a line end is not taken, even when it reads: cut inside its last
/// field, a line still parses (a range that lost digits, a reception without its receiver).
pub const NO_LINE_END: &str = "no line end, so it may be cut short (is the file truncated?)";

/// How many skipped rows a warning spells out; the rest are only counted.
const FIRST_PLACES: usize = 3;

/// What went wrong, so that callers (and tests) can tell the classes apart without parsing the
/// message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// The file has no content at all.
    Empty,
    /// More bytes than [`super::Limits`] allow, before or after decompression, or more
    /// measurements than a drill holds ([`super::capacity`]).
    TooLarge,
    /// A header line (or a file's opening) is not the one the format requires.
    Header,
    /// A node that the drill does not declare.
    UnknownNode,
    /// A node's time goes backwards.
    TimeBackwards,
    /// NaN or infinity where a finite number belongs.
    NotFinite,
    /// Text where a number belongs.
    NotANumber,
    /// A value outside its range, or a field that is not one of the allowed words.
    BadValue,
    /// The file ends early: a line, an archive or a bundle is cut short.
    Truncated,
    /// Bytes that are not this format at all (random data, not UTF-8, a damaged archive).
    Corrupt,
    /// A GPS file whose points carry no time, so they cannot be placed on the timeline.
    NoTimes,
    /// Written by a newer rescuemap than this one.
    NewerVersion,
    /// No importer recognises the file.
    Unrecognised,
    /// Something the drill needs is not there (`drill.json`, any file at all).
    Missing,
    /// Two files claim the same role, or a file does not fit the drill it is added to.
    Conflict,
}

/// Where in a file an error is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum At {
    /// The file as a whole.
    File,
    /// A 1-based line number.
    Line(u64),
    /// A 0-based byte offset (binary files).
    Byte(u64),
    /// A named part of a structured file ("feature 3", "track point 17", "entry a/b.csv").
    Item(String),
}

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            At::File => Ok(()),
            At::Line(n) => write!(f, " line {n}"),
            At::Byte(n) => write!(f, " byte {n}"),
            At::Item(s) => write!(f, " {s}"),
        }
    }
}

/// A file that cannot be read, with the file, the place and what was expected.
///
/// Displays as `positions.csv line 12: column "x": expected a number, found "abc"`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{file}{at}: {message}")]
pub struct FormatError {
    /// The file's name as it was given (inside an archive: `drill.zip/positions.csv`).
    pub file: String,
    pub at: At,
    pub kind: ErrorKind,
    pub message: String,
}

impl FormatError {
    pub fn new(file: &str, at: At, kind: ErrorKind, message: impl Into<String>) -> FormatError {
        FormatError { file: file.to_string(), at, kind, message: message.into() }
    }

    /// An error about the file as a whole.
    pub fn file(file: &str, kind: ErrorKind, message: impl Into<String>) -> FormatError {
        FormatError::new(file, At::File, kind, message)
    }

    /// An empty file (or one of white space only) where `expected` was expected.
    pub fn empty(file: &str, expected: impl std::fmt::Display) -> FormatError {
        FormatError::file(file, ErrorKind::Empty, format!("the file is empty: expected {expected}"))
    }

    /// An error on one line of a text file.
    pub fn line(file: &str, line: u64, kind: ErrorKind, message: impl Into<String>) -> FormatError {
        FormatError::new(file, At::Line(line), kind, message)
    }
}

/// The skipped rows of one file: counts every row and keeps the first few errors.
#[derive(Debug)]
pub(crate) struct RowCheck {
    file: String,
    what: &'static str,
    rows: u64,
    bad: u64,
    first: Vec<FormatError>,
    /// The file's last line, unterminated and unreadable: the log was cut off mid-line.
    cut: Option<FormatError>,
}

impl RowCheck {
    /// `what` names the rows in messages ("rows", "scans", "track points").
    pub fn new(file: &str, what: &'static str) -> RowCheck {
        RowCheck { file: file.to_string(), what, rows: 0, bad: 0, first: Vec::new(), cut: None }
    }

    /// Counts one row that was read, good or bad.
    pub fn row(&mut self) {
        self.rows += 1;
    }

    /// Records that the row just counted is skipped because of `e`.
    pub fn skip(&mut self, e: FormatError) {
        self.bad += 1;
        if self.first.len() < FIRST_PLACES {
            self.first.push(e);
        }
    }

    /// Records that the row just counted, the file's last line and one without a line end, is
    /// skipped because of `e`. A logger that loses power stops mid-line: the complete lines
    /// before it are trusted, so the cut line does not count towards the bad fraction (a log
    /// of 5 lines would otherwise be refused for it), and the warning says it was cut.
    pub fn skip_cut_short(&mut self, e: FormatError) {
        self.rows = self.rows.saturating_sub(1);
        self.cut = Some(e);
    }

    /// [`RowCheck::skip`], or [`RowCheck::skip_cut_short`] for a last line without a line end.
    pub fn skip_line(&mut self, e: FormatError, terminated: bool) {
        if terminated { self.skip(e) } else { self.skip_cut_short(e) }
    }

    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Whether the last line was skipped as cut short ([`RowCheck::skip_cut_short`], which
    /// does not count it among the rows).
    pub fn cut_short(&self) -> bool {
        self.cut.is_some()
    }

    /// The refusal, if more than [`MAX_BAD_FRACTION`] of the rows so far are bad: the first
    /// bad row's error, with the count added.
    pub fn too_many(&self) -> Option<FormatError> {
        if self.bad == 0 || self.bad as f64 <= MAX_BAD_FRACTION * self.rows as f64 {
            return None;
        }
        let mut e = self
            .first
            .first()
            .cloned()
            .unwrap_or_else(|| FormatError::file(&self.file, ErrorKind::Corrupt, "too many bad rows"));
        e.message = format!(
            "{} ({} of {} {} are bad, more than {:.0} %: the file is refused, not read with gaps)",
            e.message,
            self.bad,
            self.rows,
            self.what,
            MAX_BAD_FRACTION * 100.0
        );
        Some(e)
    }

    /// Refuses the file when too many rows were bad; otherwise adds one warning that says how
    /// many were skipped and where the first ones are.
    pub fn finish(self, warnings: &mut Vec<String>) -> Result<(), FormatError> {
        if let Some(e) = self.too_many() {
            return Err(e);
        }
        if let Some(e) = &self.cut {
            warnings.push(format!(
                "{}: the last line ends without a line end (is the log cut off?) and was skipped —{}: {}",
                self.file, e.at, e.message
            ));
        }
        if self.bad == 0 {
            return Ok(());
        }
        let places: Vec<String> = self.first.iter().map(|e| format!("{}: {}", e.at, e.message)).collect();
        let more = if self.bad as usize > places.len() { ", …" } else { "" };
        warnings.push(format!(
            "{}: skipped {} of {} {} —{}{more}",
            self.file,
            self.bad,
            self.rows,
            self.what,
            places.join(";")
        ));
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn display_names_file_line_and_message() {
        let e = FormatError::line(
            "positions.csv",
            12,
            ErrorKind::NotANumber,
            "column \"x\": expected a number, found \"abc\"",
        );
        assert_eq!(e.to_string(), "positions.csv line 12: column \"x\": expected a number, found \"abc\"");
        let e = FormatError::new("drill.rmap", At::Byte(10), ErrorKind::Truncated, "cut short");
        assert_eq!(e.to_string(), "drill.rmap byte 10: cut short");
    }

    #[test]
    fn one_bad_row_in_twenty_is_skipped_three_are_refused() {
        // 1 of 20 is 5 %, under the 10 % limit: a warning. 3 of 20 is 15 %: refused.
        let mut warnings = Vec::new();
        let mut c = RowCheck::new("scans.csv", "rows");
        for i in 0..20 {
            c.row();
            if i == 4 {
                c.skip(FormatError::line("scans.csv", 6, ErrorKind::NotFinite, "NaN"));
            }
        }
        c.finish(&mut warnings).unwrap();
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].contains("skipped 1 of 20 rows"), "{}", warnings[0]);
        assert!(warnings[0].contains("line 6"), "{}", warnings[0]);

        let mut c = RowCheck::new("scans.csv", "rows");
        for i in 0..20 {
            c.row();
            if i % 7 == 0 {
                c.skip(FormatError::line("scans.csv", i + 2, ErrorKind::NotFinite, "NaN"));
            }
        }
        let e = c.finish(&mut warnings).unwrap_err();
        assert_eq!(e.at, At::Line(2));
        assert!(e.message.contains("3 of 20 rows are bad"), "{}", e.message);
    }
}
