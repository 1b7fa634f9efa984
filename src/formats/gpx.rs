//! A node's outdoor GPS fixes from `gps/<node>.gpx`: the `<trkpt>` of every track and segment
//! of a GPX 1.0 or 1.1 file, with its latitude, longitude and `<time>`. These are the GPS
//! position measurements of the paper's Section III-B, as the NMEA logs of `gps.rs` are.
//!
//! The XML is streamed (`xml-rs`) and only the path gpx → trk → trkseg → trkpt → time is
//! followed, matched by local name so that a `gpx:` prefix reads too. Every other element is
//! passed over with its subtree, so whatever GPX 1.0, 1.1 and their extensions put around the
//! points (links, `<course>`, `<magvar>`, `<extensions>`) cannot make a file unreadable. A point
//! without a time cannot be placed on the drill's timeline: it is skipped and counted in one
//! warning, and a file none of whose points has a time is refused. Errors name the XML line of
//! the point, or of the XML error.

use xml::common::{Position, TextPosition};
use xml::reader::{ErrorKind as XmlErrorKind, EventReader, ParserConfig, XmlEvent};

use super::assembly::{Assembly, GeoFix};
use super::capacity;
use super::error::{ErrorKind, FormatError, RowCheck};
use super::unpack::InFile;
use super::{rfc3339, text, wgs84};
use crate::num::Num;

/// The elements followed from the root down to a point's time, by depth (`<gpx>` is depth 1).
const PATH: [&str; 5] = ["gpx", "trk", "trkseg", "trkpt", "time"];
const POINT_DEPTH: usize = 4;
const TIME_DEPTH: usize = 5;

/// GPX has no use for entities: what a few of them expand to fits in this many characters,
/// and a "billion laughs" DTD stops here instead of filling the memory.
const MAX_ENTITY_CHARS: usize = 4096;

/// One `<trkpt>` as written, before its values are checked.
#[derive(Debug)]
struct RawPoint {
    /// 1-based line of the `<trkpt` tag.
    line: u64,
    lat: Option<String>,
    lon: Option<String>,
    /// The line and the text of the point's first `<time>`.
    time: Option<(u64, String)>,
}

/// A refused document, at the XML reader's place. xml-rs gives bytes it cannot decode no
/// position of their own: then `token_at`, where the reader stands, names the start of the tag
/// or text they are in.
fn xml_error(file: &str, e: &xml::reader::Error, token_at: TextPosition) -> FormatError {
    let pos = e.position();
    let (at, from) = if pos.row == 0 && pos.column == 0 { (token_at, "in the tag or text from") } else { (pos, "at") };
    let (kind, why) = match e.kind() {
        XmlErrorKind::UnexpectedEof => (ErrorKind::Truncated, "unexpected end of the document".to_string()),
        XmlErrorKind::Syntax(m) if m.to_ascii_lowercase().contains("unexpected end") => {
            (ErrorKind::Truncated, m.to_string())
        }
        // The XML reader quotes the offending character, which may be a NUL or another control.
        XmlErrorKind::Syntax(m) => {
            (ErrorKind::Corrupt, m.chars().map(|c| if c.is_control() { '·' } else { c }).collect())
        }
        XmlErrorKind::Utf8(_) => (ErrorKind::Corrupt, "bytes that are not UTF-8".to_string()),
        XmlErrorKind::Io(io) => (ErrorKind::Corrupt, io.to_string()),
    };
    let msg = format!("not a readable GPX 1.0/1.1 file: {why} {from} column {}", at.column + 1);
    FormatError::line(file, at.row + 1, kind, msg)
}

/// GPX nests a track point's fields four elements deep (`gpx/trk/trkseg/trkpt/time`); extensions
/// add a few more. Deeper nesting is refused.
const MAX_DEPTH: usize = 64;

/// The track points of a GPX document in file order, or the first XML error.
fn read_points(file: &str, bytes: &[u8]) -> Result<Vec<RawPoint>, FormatError> {
    let config = ParserConfig::new()
        .cdata_to_characters(true)
        .whitespace_to_characters(true)
        .max_entity_expansion_length(MAX_ENTITY_CHARS)
        .max_entity_expansion_depth(2);
    let mut reader = EventReader::new_with_config(bytes, config);
    let mut points = Vec::new();
    let mut point: Option<RawPoint> = None;
    // Open elements, and how many of them (from the root) are on `PATH`.
    let (mut depth, mut followed) = (0usize, 0usize);
    let mut in_time = false;
    loop {
        let event = match reader.next() {
            Ok(ev) => ev,
            Err(e) => return Err(xml_error(file, &e, reader.position())),
        };
        let line = reader.position().row + 1;
        match event {
            XmlEvent::StartElement { name, attributes, .. } => {
                depth += 1;
                // The XML reader's work per element grows with the depth: a file of nothing but
                // nested tags would take minutes.
                if depth > MAX_DEPTH {
                    return Err(FormatError::line(
                        file,
                        line,
                        ErrorKind::Corrupt,
                        format!("not a GPX track: elements nested more than {MAX_DEPTH} deep"),
                    ));
                }
                if depth == 1 && name.local_name != "gpx" {
                    return Err(FormatError::line(
                        file,
                        line,
                        ErrorKind::Corrupt,
                        format!("not a GPX document: the root element is <{}>, expected <gpx>", name.local_name),
                    ));
                }
                if depth != followed + 1 || PATH.get(followed) != Some(&name.local_name.as_str()) {
                    continue;
                }
                followed = depth;
                if depth == POINT_DEPTH {
                    capacity::check(file, line, points.len(), capacity::MAX_FIXES, "track points")?;
                    let attr = |n: &str| attributes.iter().find(|a| a.name.local_name == n).map(|a| a.value.clone());
                    point = Some(RawPoint { line, lat: attr("lat"), lon: attr("lon"), time: None });
                } else if depth == TIME_DEPTH
                    && let Some(p) = point.as_mut()
                    && p.time.is_none()
                {
                    p.time = Some((line, String::new()));
                    in_time = true;
                }
            }
            XmlEvent::EndElement { .. } => {
                if depth == followed {
                    if depth == TIME_DEPTH {
                        in_time = false;
                    } else if depth == POINT_DEPTH {
                        points.extend(point.take());
                    }
                    followed = followed.saturating_sub(1);
                }
                depth = depth.saturating_sub(1);
                // The end of <gpx>: nothing after it belongs to the track.
                if depth == 0 {
                    break;
                }
            }
            XmlEvent::Characters(t) if in_time && depth == TIME_DEPTH => {
                if let Some((_, s)) = point.as_mut().and_then(|p| p.time.as_mut()) {
                    s.push_str(&t);
                }
            }
            XmlEvent::EndDocument => break,
            _ => {}
        }
    }
    Ok(points)
}

/// A `lat` or `lon` attribute in degrees (range checked by the caller).
fn degrees(file: &str, line: u64, attr: &str, found: Option<&str>) -> Result<f64, FormatError> {
    let found = found.unwrap_or("");
    found.trim().parse::<f64>().map_err(|_| {
        let why =
            if found.is_empty() { "found nothing".to_string() } else { format!("found \"{}\"", text::excerpt(found)) };
        FormatError::line(file, line, ErrorKind::NotANumber, format!("<trkpt> {attr}: expected degrees, {why}"))
    })
}

/// Seconds since the Unix epoch of a `<time>`. xsd:dateTime collapses the whitespace around
/// it and may leave out the zone; such a time is taken as UTC, which is what GPS receivers log.
fn parse_time(found: &str) -> Result<f64, String> {
    let t = found.trim_matches([' ', '\t', '\n', '\r']);
    let zoned = t.get(19..).is_some_and(|rest| rest.contains(['Z', 'z', '+', '-']));
    if zoned { rfc3339::parse(t) } else { rfc3339::parse(&format!("{t}Z")) }
}

/// The latitude, longitude and UTC time of a point that has a `<time>`.
fn point_values(file: &str, p: &RawPoint, time_line: u64, time: &str) -> Result<(f64, f64, f64), FormatError> {
    let lat = degrees(file, p.line, "lat", p.lat.as_deref())?;
    let lon = degrees(file, p.line, "lon", p.lon.as_deref())?;
    if !wgs84::is_valid(lat, lon) {
        return Err(FormatError::line(
            file,
            p.line,
            ErrorKind::BadValue,
            format!("({}, {}) is not a latitude/longitude", Num(lat), Num(lon)),
        ));
    }
    let unix_s = parse_time(time).map_err(|why| {
        FormatError::line(
            file,
            time_line,
            ErrorKind::BadValue,
            format!(
                "<time> \"{}\" is not a date and time like 2026-11-03T09:00:00Z: {why}",
                text::excerpt(time.trim())
            ),
        )
    })?;
    Ok((lat, lon, unix_s))
}

/// Adds the track points of a GPX file as the fixes of the node the file is named after.
pub(crate) fn read(file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
    let name = file.shown.as_str();
    if text::is_blank(&file.bytes) {
        return Err(FormatError::empty(name, "a GPX document"));
    }
    let points = read_points(name, &file.bytes)?;
    if points.is_empty() {
        return Err(FormatError::file(name, ErrorKind::Missing, "no track points (<trkpt>): expected a GPX track"));
    }
    if points.iter().all(|p| p.time.is_none()) {
        return Err(FormatError::file(
            name,
            ErrorKind::NoTimes,
            format!(
                "none of its {} track points has a <time>: a GPS track needs UTC times to be placed on the drill's timeline",
                points.len()
            ),
        ));
    }
    let node = asm.file_node(name, file.stem(), false)?;
    let mut check = RowCheck::new(name, "track points");
    let mut without_time = 0usize;
    let mut last: Option<f64> = None;
    let mut geo = Vec::new();
    let held = asm.fixes_held();
    for p in &points {
        let Some((time_line, time)) = &p.time else {
            without_time += 1;
            continue;
        };
        check.row();
        let (lat, lon, unix_s) = match point_values(name, p, *time_line, time) {
            Ok(v) => v,
            Err(e) => {
                check.skip(e);
                continue;
            }
        };
        if let Some(prev) = last
            && unix_s < prev
        {
            check.skip(FormatError::line(
                name,
                p.line,
                ErrorKind::TimeBackwards,
                format!("time goes backwards: {} after {}", rfc3339::format(unix_s), rfc3339::format(prev)),
            ));
            continue;
        }
        last = Some(unix_s);
        capacity::check(name, p.line, held + geo.len(), capacity::MAX_FIXES, "position fixes")?;
        geo.push(GeoFix::gps(name, node, unix_s, lat, lon));
    }
    check.finish(&mut asm.warnings)?;
    if without_time > 0 {
        asm.warnings.push(format!(
            "{name}: skipped {without_time} of {} track points without a <time> (they cannot be placed on the timeline)",
            points.len()
        ));
    }
    asm.geo.extend(geo);
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::drill::Drill;
    use crate::formats::assembly::GeoTime;
    use crate::formats::assembly::NodeMode;
    use crate::formats::error::At;

    const HEAD_11: &str = r#"<?xml version="1.0"?>
<gpx version="1.1" creator="t" xmlns="http://www.topografix.com/GPX/1/1"><trk><trkseg>
"#;
    const TAIL: &str = "</trkseg></trk></gpx>\n";
    /// 2024-03-15T12:00:00Z, counted with `date -u -d 2024-03-15T12:00:00Z +%s`.
    const NOON_S: f64 = 1_710_504_000.0;

    fn read_bytes(bytes: Vec<u8>) -> Result<Assembly, FormatError> {
        let file = InFile { path: "gps/n01.gpx".into(), shown: "gps/n01.gpx".into(), bytes };
        let mut asm = Assembly::new(Drill::default(), NodeMode::Open);
        read(&file, &mut asm).map(|()| asm)
    }

    fn read_doc(doc: &str) -> Result<Assembly, FormatError> {
        read_bytes(doc.as_bytes().to_vec())
    }

    /// The UTC seconds of the fixes read, after `NOON_S`.
    fn times(asm: &Assembly) -> Vec<f64> {
        asm.geo
            .iter()
            .map(|g| match g.time {
                GeoTime::Utc(t) => t - NOON_S,
                GeoTime::SinceStart(t) => panic!("GPX times are UTC, got {t} since start"),
            })
            .collect()
    }

    #[test]
    fn gpx_1_0_links_and_course_are_passed_over() {
        // GPX 1.0 allows <url>/<urlname> in a track and <course>, <url>, <urlname> in a point;
        // both points (0 s and 5 s) must load.
        let doc = r#"<?xml version="1.0"?>
<gpx version="1.0" creator="t" xmlns="http://www.topografix.com/GPX/1/0">
<trk><name>walk</name><url>http://example.org/walk</url><urlname>walk</urlname><trkseg>
<trkpt lat="47.98" lon="7.83"><ele>320</ele><time>2024-03-15T12:00:00Z</time><course>93.5</course>
  <url>http://example.org/p</url><urlname>p</urlname></trkpt>
<trkpt lat="47.99" lon="7.84"><time>2024-03-15T12:00:05Z</time><speed>1.2</speed></trkpt>
</trkseg></trk></gpx>"#;
        let asm = read_doc(doc).unwrap();
        assert_eq!(times(&asm), vec![0.0, 5.0]);
        assert_eq!((asm.geo[1].lat_deg, asm.geo[1].lon_deg), (47.99, 7.84));
        assert!(asm.warnings.is_empty(), "{:?}", asm.warnings);
    }

    #[test]
    fn magvar_loads_in_gpx_1_0_and_1_1() {
        // <magvar> is a point's magnetic variation in both versions: one fix each.
        for (version, ns) in [("1.0", "1/0"), ("1.1", "1/1")] {
            let doc = format!(
                r#"<gpx version="{version}" creator="t" xmlns="http://www.topografix.com/GPX/{ns}"><trk><trkseg>
<trkpt lat="47.98" lon="7.83"><ele>320</ele><time>2024-03-15T12:00:00Z</time><magvar>2.5</magvar></trkpt>
</trkseg></trk></gpx>"#
            );
            assert_eq!(times(&read_doc(&doc).unwrap()), vec![0.0], "GPX {version}");
        }
    }

    #[test]
    fn segment_extensions_are_passed_over() {
        // GPX 1.1 lets a <trkseg> end in <extensions>, here with a point-like element inside
        // that is not a track point: 2 fixes, not 3.
        let doc = format!(
            "{HEAD_11}<trkpt lat=\"47.98\" lon=\"7.83\"><time>2024-03-15T12:00:00Z</time></trkpt>
<trkpt lat=\"47.99\" lon=\"7.84\"><time>2024-03-15T12:00:01Z</time></trkpt>
<extensions><x:trkpt xmlns:x=\"urn:x\" lat=\"1\" lon=\"2\"><time>2024-03-15T12:00:02Z</time></x:trkpt></extensions>
{TAIL}"
        );
        assert_eq!(times(&read_doc(&doc).unwrap()), vec![0.0, 1.0]);
    }

    #[test]
    fn whitespace_around_the_time_is_collapsed() {
        // xsd:dateTime collapses whitespace: the point is at noon exactly (0 s after NOON_S).
        let doc = format!(
            "{HEAD_11}<trkpt lat=\"47.98\" lon=\"7.83\">\n  <time>\n    2024-03-15T12:00:00Z\n  </time>\n</trkpt>\n{TAIL}"
        );
        assert_eq!(times(&read_doc(&doc).unwrap()), vec![0.0]);
    }

    #[test]
    fn times_with_offsets_fractions_and_no_zone() {
        // 14:00:00+02:00 is noon UTC; .250 is a quarter second; no zone is taken as UTC.
        assert_eq!(parse_time("2024-03-15T14:00:00+02:00"), Ok(NOON_S));
        assert_eq!(parse_time("2024-03-15T12:00:00.250Z"), Ok(NOON_S + 0.25));
        assert_eq!(parse_time("2024-03-15T12:00:00"), Ok(NOON_S));
        assert_eq!(parse_time("2024-03-15T12:00:00.5"), Ok(NOON_S + 0.5));
        assert!(parse_time("2024-03-15").is_err());
        assert!(parse_time("2024-03-15T12:00:00+2").is_err());
        assert!(parse_time("noon").is_err());
    }

    #[test]
    fn points_without_a_time_are_skipped_with_one_warning() {
        // 2 of 5 points have no time: 40 %, far over the 10 % of bad rows, yet they are not
        // bad rows. The 3 timed points load and one warning counts the 2 others.
        let p = |lat: &str, time: &str| format!("<trkpt lat=\"{lat}\" lon=\"7.83\">{time}</trkpt>\n");
        let t = |s: u32| format!("<time>2024-03-15T12:00:0{s}Z</time>");
        let doc = format!(
            "{HEAD_11}{}{}{}{}{}{TAIL}",
            p("47.1", &t(0)),
            p("47.2", ""),
            p("47.3", &t(2)),
            p("47.4", "<ele>3</ele>"),
            p("47.5", &t(4))
        );
        let asm = read_doc(&doc).unwrap();
        assert_eq!(times(&asm), vec![0.0, 2.0, 4.0]);
        assert_eq!(asm.warnings.len(), 1, "{:?}", asm.warnings);
        assert!(asm.warnings[0].starts_with("gps/n01.gpx: skipped 2 of 5 track points without a <time>"));
        // None with a time: refused, as before.
        let doc = format!("{HEAD_11}{}{}{TAIL}", p("47.1", ""), p("47.2", ""));
        assert_eq!(read_doc(&doc).unwrap_err().kind, ErrorKind::NoTimes);
    }

    /// A two-point document whose second point, on line 4, is `point`.
    fn with_second_point(point: &[u8]) -> Vec<u8> {
        let mut doc = format!("{HEAD_11}<trkpt lat=\"47.98\" lon=\"7.83\"><time>2024-03-15T12:00:00Z</time></trkpt>\n")
            .into_bytes();
        doc.extend_from_slice(point);
        doc.extend_from_slice(format!("\n{TAIL}").as_bytes());
        doc
    }

    #[test]
    fn errors_name_the_line_of_the_point() {
        // Each damage is in the second point, on line 4 (the XML declaration is line 1).
        let point = |lat: &[u8], name: &[u8], time: &[u8]| {
            [&b"<trkpt lat=\""[..], lat, b"\" lon=\"7.84\"><name>", name, b"</name><time>", time, b"</time></trkpt>"]
                .concat()
        };
        let t5 = b"2024-03-15T12:00:05Z";
        for (what, bytes, kind) in [
            ("NUL", point(b"47.99", b"a\0b", t5), ErrorKind::Corrupt),
            ("NUL after <", point(b"47.99", b"a<\0", t5), ErrorKind::Corrupt),
            ("0xFF", point(b"47.99", b"a\xFFb", t5), ErrorKind::Corrupt),
            ("broken attribute", point(b"47.99 lon=\"7.84", b"a", t5), ErrorKind::Corrupt),
            ("lat 95", point(b"95.0", b"a", t5), ErrorKind::BadValue),
            ("lat text", point(b"north", b"a", t5), ErrorKind::NotANumber),
            ("hour 25", point(b"47.99", b"a", b"2024-03-15T25:00:05Z"), ErrorKind::BadValue),
        ] {
            let e = read_bytes(with_second_point(&bytes)).unwrap_err();
            assert_eq!((e.kind, &e.at), (kind, &At::Line(4)), "{what}: {e}");
            // The message is shown in a banner: no raw control characters in it.
            assert!(!e.message.chars().any(char::is_control), "{what}: {e:?}");
        }
    }

    #[test]
    fn deep_nesting_is_refused_where_it_passes_the_limit() {
        // 100 000 nested elements, 300 KB: refused at the 65th, on its line, without reading on.
        let deep = format!("<?xml version=\"1.0\"?>\n<gpx>\n{}", "<a>\n".repeat(100_000));
        let e = read_bytes(deep.into_bytes()).unwrap_err();
        assert_eq!((e.kind, &e.at), (ErrorKind::Corrupt, &At::Line(2 + MAX_DEPTH as u64)), "{e}");
        // Extensions nested a few levels inside a point are read as before.
        let ext = "<extensions><a><b><c><d>1</d></c></b></a></extensions>";
        let doc = format!(
            "<gpx><trk><trkseg><trkpt lat=\"47.9\" lon=\"7.8\"><time>2024-03-15T12:00:00Z</time>{ext}</trkpt></trkseg></trk></gpx>"
        );
        assert_eq!(times(&read_bytes(doc.into_bytes()).unwrap()), vec![0.0]);
    }

    #[test]
    fn prefixes_encodings_and_several_tracks_load() {
        // A `gpx:` prefix, two tracks (the first with two segments), an empty and a missing
        // <ele>: 4 points at 0, 1, 2 and 3 s, in UTF-8 with a BOM and CRLF, and in UTF-16LE.
        let p = |s: u32, ele: &str| {
            format!("<gpx:trkpt lat=\"47.9\" lon=\"7.8\">{ele}<gpx:time>2024-03-15T12:00:0{s}Z</gpx:time></gpx:trkpt>")
        };
        let doc = format!(
            "<?xml version=\"1.0\"?>\r\n<gpx:gpx xmlns:gpx=\"http://www.topografix.com/GPX/1/1\" version=\"1.1\" creator=\"t\">\r\n\
             <gpx:trk><gpx:trkseg>{}</gpx:trkseg><gpx:trkseg>{}</gpx:trkseg></gpx:trk>\r\n\
             <gpx:trk><gpx:trkseg>{}{}</gpx:trkseg></gpx:trk></gpx:gpx>\r\n",
            p(0, "<gpx:ele></gpx:ele>"),
            p(1, "<gpx:ele/>"),
            p(2, ""),
            p(3, "<gpx:ele>320.5</gpx:ele>")
        );
        let utf8 = [b"\xEF\xBB\xBF".as_slice(), doc.as_bytes()].concat();
        let utf16: Vec<u8> = [0xFF, 0xFE].into_iter().chain(doc.encode_utf16().flat_map(u16::to_le_bytes)).collect();
        for bytes in [utf8, utf16] {
            assert_eq!(times(&read_bytes(bytes).unwrap()), vec![0.0, 1.0, 2.0, 3.0]);
        }
    }

    #[test]
    fn damaged_documents_are_refused_at_their_line() {
        let point = "<trkpt lat=\"47.98\" lon=\"7.83\"><time>2024-03-15T12:00:00Z</time></trkpt>\n";
        // Cut after the point on line 3: the document ends inside <trkseg>.
        let e = read_doc(&format!("{HEAD_11}{point}")).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Truncated, "{e}");
        // A bare `&` in a name on line 3, outside any point.
        let doc = format!("{HEAD_11}<name>A & B</name>{point}{TAIL}");
        assert_eq!(read_doc(&doc).unwrap_err().at, At::Line(3));
        // Not GPX at all: the root element on line 2 is <kml>.
        let e = read_doc("<?xml version=\"1.0\"?>\n<kml><trk/></kml>").unwrap_err();
        assert_eq!((e.kind, e.at), (ErrorKind::Corrupt, At::Line(2)));
        // Waypoints only: no track point.
        let doc = "<gpx version=\"1.1\"><wpt lat=\"1\" lon=\"2\"><time>2024-03-15T12:00:00Z</time></wpt></gpx>";
        assert_eq!(read_doc(doc).unwrap_err().kind, ErrorKind::Missing);
        // Nine levels of tenfold entities would be 10⁹ characters: refused at the expansion
        // limit, on the line (3) where they are used, instead of filling the memory.
        let entities: String =
            (2..=9).map(|i| format!("<!ENTITY l{i} \"{}\">", format!("&l{};", i - 1).repeat(10))).collect();
        let doc = format!(
            "<?xml version=\"1.0\"?>\n<!DOCTYPE gpx [<!ENTITY l1 \"lol\">{entities}]>\n<gpx><trk><name>&l9;</name></trk></gpx>"
        );
        let e = read_doc(&doc).unwrap_err();
        assert_eq!((e.kind, &e.at), (ErrorKind::Corrupt, &At::Line(3)), "{e}");
    }
}
