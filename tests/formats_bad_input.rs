//! One test per class of bad input: each checks the error kind and that the message names
//! the file and the line (or byte, or item), and, for rows that can be skipped, that a few
//! bad rows become a warning while many refuse the file.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod folders;

use std::io::Write;

use rescuemap::formats::{self, At, ErrorKind, FormatError, Limits, Loaded, bundle};

const MANIFEST: &str = r#"{ "format": "rescuemap-drill/1", "start": "2026-11-03T09:00:00Z",
  "nodes": [ { "id": "n01", "lrs": true }, { "id": "n02" } ] }"#;

fn f(name: &str, bytes: impl AsRef<[u8]>) -> (String, Vec<u8>) {
    (name.to_string(), bytes.as_ref().to_vec())
}

fn load(files: Vec<(String, Vec<u8>)>) -> Result<Loaded, FormatError> {
    formats::load_files(files, &Limits::default())
}

fn with_manifest(name: &str, text: &str) -> Result<Loaded, FormatError> {
    load(vec![f("drill.json", MANIFEST), f(name, text)])
}

/// 20 good position rows for n01 and n02, t = 0..19 s; line n of the file is row n − 1.
fn positions_rows() -> Vec<String> {
    (0..20).map(|i| format!("{i},n0{},{}.5,2,0", 1 + i % 2, i)).collect()
}

fn positions_with(replace: &[(usize, &str)]) -> String {
    let mut rows = positions_rows();
    for &(line, row) in replace {
        rows[line - 2] = row.to_string();
    }
    format!("t,node,x,y,indoor\n{}\n", rows.join("\n"))
}

fn assert_error(r: Result<Loaded, FormatError>, kind: ErrorKind, starts: &str) -> FormatError {
    let e = r.expect_err("expected an error");
    assert_eq!(e.kind, kind, "{e}");
    assert!(e.to_string().starts_with(starts), "{e}");
    e
}

#[test]
fn wrong_header_is_refused_at_line_1() {
    let e = assert_error(
        with_manifest("positions.csv", "time,node,x,y\n0,n01,1,2\n"),
        ErrorKind::Header,
        "positions.csv line 1: wrong header",
    );
    assert!(e.message.contains("expected `t,node,x,y,indoor` or `t,node,lat,lon,indoor`"), "{e}");
}

#[test]
fn unknown_node_is_skipped_once_and_refused_when_common() {
    // 1 bad row of 20 (5 %) is skipped with a warning naming line 12.
    let l = with_manifest("positions.csv", &positions_with(&[(12, "10,n07,1,2,0")])).unwrap();
    assert_eq!(l.drill.fixes.len(), 19);
    assert!(
        l.warnings.iter().any(|w| w.contains("positions.csv: skipped 1 of 20 rows")
            && w.contains("line 12: column \"node\": unknown node \"n07\"")),
        "{:?}",
        l.warnings
    );
    // A whole file for an undeclared node is refused, naming its first line.
    let e = assert_error(
        with_manifest(
            "scans.csv",
            "t,node,yaw_deg,pitch_deg,roll_deg,angle_min_deg,angle_step_deg,ranges\n0,n09,0,0,0,-90,1,1 2\n",
        ),
        ErrorKind::UnknownNode,
        "scans.csv line 2: column \"node\": unknown node \"n09\"",
    );
    assert!(e.message.contains("the drill's nodes: n01, n02"));
    // A GPS file named after an undeclared node.
    let gpx = include_str!("fuzz-regressions/seeds/n01.gpx");
    assert_error(
        load(vec![f("drill.json", MANIFEST), f("gps/n05.gpx", gpx)]),
        ErrorKind::UnknownNode,
        "gps/n05.gpx: unknown node \"n05\"",
    );
}

#[test]
fn time_going_backwards_names_both_lines() {
    // n01 is at t = 10 s on line 12; line 14 puts n01 back at 3 s. n02 rows interleave, so
    // the check must be per node.
    let l = with_manifest("positions.csv", &positions_with(&[(14, "3,n01,1,2,0")])).unwrap();
    let w = l.warnings.join("\n");
    assert!(w.contains("line 14: time goes backwards for node \"n01\": t = 3 s after t = 10 s on line 12"), "{w}");
    // In beacons.csv it is the receiver's clock that counts.
    let text = "t,sender,seq,receiver\n5,n01,0,\n5.001,n01,0,n02\n4,n01,1,n02\n";
    assert_error(
        with_manifest("beacons.csv", text),
        ErrorKind::TimeBackwards,
        "beacons.csv line 4: time goes backwards for node \"n02\"",
    );
}

#[test]
fn extreme_values_are_quoted_short() {
    // Plain digits would make 1e300 three hundred characters of a message. Such a time is a
    // bad row of its own: the good rows after it are kept, not refused as going back in time.
    let l = with_manifest("positions.csv", &positions_with(&[(18, "1e300,n01,1,2,0")])).unwrap();
    let w = l.warnings.join("\n");
    assert!(w.contains("line 18: column \"t\": 1e300 s is outside any drill"), "{w}");
    assert!(!w.contains("goes backwards"), "{w}");
    let manifest = MANIFEST.replace("\"start\"", "\"radio_range_m\": -1e308, \"start\"");
    let e = assert_error(load(vec![f("drill.json", manifest)]), ErrorKind::BadValue, "drill.json");
    assert!(e.message.ends_with("\"radio_range_m\" is -1e308: expected a number above 0"), "{e}");
    // A name that would recolour a terminal (an escape sequence) or reorder the text after it
    // (a right-to-left override), from drill.json or a bundle: those characters show as `·`.
    let manifest = MANIFEST.replace("\"start\"", "\"name\": \"\\u001b[31mred\\u202e\", \"start\"");
    let l = load(vec![f("drill.json", manifest)]).unwrap();
    assert_eq!(l.drill.config.name, "·[31mred·");
    let mut d = l.drill;
    d.config.name = "\u{1b}]0;title\u{7}".into();
    assert_eq!(load(vec![f("d.rmap", bundle::write(&d))]).unwrap().drill.config.name, "·]0;title·");
    // Bounds of finite numbers whose width is not one: refused by the manifest, by name.
    let manifest = MANIFEST.replace("\"start\"", "\"bounds\": [-1e308, 0, 1e308, 10], \"start\"");
    let e = assert_error(load(vec![f("drill.json", manifest)]), ErrorKind::BadValue, "drill.json");
    assert!(e.message.ends_with("\"bounds\" [-1e308, 0, 1e308, 10] span more metres than a number holds"), "{e}");
}

#[test]
fn nan_and_infinity_are_refused_as_not_finite() {
    let e = assert_error(
        with_manifest("positions.csv", "t,node,x,y,indoor\n0,n01,NaN,2,0\n"),
        ErrorKind::NotFinite,
        "positions.csv line 2: column \"x\": expected a finite number, found \"NaN\"",
    );
    assert_eq!(e.at, At::Line(2));
    let scans = "t,node,yaw_deg,pitch_deg,roll_deg,angle_min_deg,angle_step_deg,ranges\n0,n01,0,0,0,-90,1,1 inf 2\n";
    assert_error(
        with_manifest("scans.csv", scans),
        ErrorKind::NotFinite,
        "scans.csv line 2: column \"ranges\", beam 1: expected a finite number, found \"inf\"",
    );
    // 1e39 does not fit an f32 range: also not finite, not silently infinity.
    let scans = "t,node,yaw_deg,pitch_deg,roll_deg,angle_min_deg,angle_step_deg,ranges\n0,n01,0,0,0,-90,1,1e39\n";
    assert_error(
        with_manifest("scans.csv", scans),
        ErrorKind::NotFinite,
        "scans.csv line 2: column \"ranges\", beam 0",
    );
}

#[test]
fn text_where_a_number_belongs() {
    // The issue's own example message, for a file where the bad row is one too many (1 of 11
    // rows is 9 %, so it needs a second bad row to pass 10 %).
    let mut rows: Vec<String> = (0..11).map(|i| format!("{i},n01,{i},2,0")).collect();
    rows[10] = "10,n01,abc,2,0".to_string();
    rows[3] = "3,n01,3,two,0".to_string();
    let text = format!("t,node,x,y,indoor\n{}\n", rows.join("\n"));
    let e = assert_error(
        with_manifest("positions.csv", &text),
        ErrorKind::NotANumber,
        "positions.csv line 5: column \"y\": expected a number, found \"two\"",
    );
    assert!(e.message.contains("2 of 11 rows are bad"), "{e}");
    let l = with_manifest("positions.csv", &positions_with(&[(12, "10,n01,abc,2,0")])).unwrap();
    assert!(l.warnings[0].contains("line 12: column \"x\": expected a number, found \"abc\""), "{:?}", l.warnings);
    // And in the manifest, with serde_json's line.
    let m = "{\"format\": \"rescuemap-drill/1\",\n\"nodes\": [],\n\"cell_m\": \"one\"}";
    assert_error(
        load(vec![f("drill.json", m)]),
        ErrorKind::BadValue,
        "drill.json line 3: invalid type: string \"one\", expected f64",
    );
}

#[test]
fn a_stray_time_far_from_the_rest_is_warned_about() {
    // 20 fixes at t = 0..19 s and one at t = 1 999 999 s (a clock 23 days off): the drill is
    // read, with a warning that names the gap and the 1 999 979 empty windows between (20 to
    // 1 999 998).
    let mut rows = positions_rows();
    rows.push("1999999,n01,1.5,2,0".to_string());
    let l = with_manifest("positions.csv", &format!("t,node,x,y,indoor\n{}\n", rows.join("\n"))).unwrap();
    let w = l.warnings.iter().find(|w| w.contains("nothing was logged")).expect("a warning about the gap");
    assert!(
        w.contains("from t = 19 s to t = 1999999 s (23.1 days") && w.contains("the 1999979 windows between"),
        "{w}"
    );
    assert!(w.starts_with("drill: "), "{w}");
    // An hour's pause in a drill of three hours is not most of it: no warning.
    let mut rows = positions_rows();
    rows.extend((3620..=10800).step_by(60).map(|t| format!("{t},n01,1.5,2,0")));
    let l = with_manifest("positions.csv", &format!("t,node,x,y,indoor\n{}\n", rows.join("\n"))).unwrap();
    assert!(!l.warnings.iter().any(|w| w.contains("nothing was logged")), "{:?}", l.warnings);
}

#[test]
fn measurements_before_the_start_are_warned_about_per_node() {
    // n02's log starts two hours before drill.json's start (a receiver with the wrong date, or
    // a wrong "start"): its early fixes are outside every window, and one warning says so,
    // instead of a silence of two hours "fused" before t = 0.
    // A log that begins half a minute early (n01, a receiver switched on early) is not.
    let mut rows = vec!["-7200.5,n02,1.5,2,0".to_string(), "-7100,n02,1.5,2,0".to_string()];
    rows.push("-30,n01,1.5,2,0".to_string());
    rows.extend(positions_rows());
    let l = with_manifest("positions.csv", &format!("t,node,x,y,indoor\n{}\n", rows.join("\n"))).unwrap();
    assert_eq!(
        l.warnings,
        vec![
            "n02: 2 position fixes before the drill's start (from t = -7200.5 s, 2.0 h before it) lie in no window: is the clock or the date of its log wrong, or drill.json's \"start\"?"
                .to_string()
        ]
    );
    assert_eq!(formats::drill_warnings(&l.drill), l.warnings);
    // Fixes, scans and beacons are counted apart (a CARMEN scan is a fix and a scan); one scan
    // is said as one.
    let scans = "t,node,yaw_deg,pitch_deg,roll_deg,angle_min_deg,angle_step_deg,ranges\n-300,n01,90,0,0,-90,90,1 2 3\n";
    let l = with_manifest("scans.csv", scans).unwrap();
    assert!(
        l.warnings[0]
            .starts_with("n01: 1 scan before the drill's start (from t = -300 s, 5.0 min before it) lies in no window"),
        "{:?}",
        l.warnings
    );
}

#[test]
fn truncated_files_are_named_as_truncated() {
    // A CSV cut in its last line: that row is skipped (1 of 20) and the warning says why.
    let text = positions_with(&[]);
    let cut = &text[..text.len() - 6];
    let l = with_manifest("positions.csv", cut).unwrap();
    assert!(l.warnings[0].contains("line 21: the line is cut short (is the file truncated?)"), "{:?}", l.warnings);
    // Cut in the last of 4 rows: 1 bad row in 4 is over the 10 % that refuses a file, but a
    // last line without a line end is the log ending (power lost while writing), not damage:
    // the 3 complete rows load. The same row with its line end is damage, and refused.
    let short = "t,node,x,y,indoor\n0,n01,1.5,2,0\n1,n02,1.5,2,0\n2,n01,2.5,2,0\n3,n0";
    let l = with_manifest("positions.csv", short).unwrap();
    assert_eq!(l.drill.fixes.len(), 3);
    assert!(l.warnings.iter().any(|w| w.contains("cut off") && w.contains("line 5")), "{:?}", l.warnings);
    let e = with_manifest("positions.csv", &format!("{short}\n")).unwrap_err();
    assert!(e.message.contains("1 of 4 rows are bad"), "{e}");
    // The same for a CARMEN log of 6 scans and the first 20 characters of a seventh.
    let log: String = (0..6).map(|i| format!("FLASER 3 1.0 2.0 3.0 {i} 0 0 {i} 0 0 {i}.5 host {i}.5\n")).collect();
    let l = load(vec![f("walk.log", format!("{log}FLASER 3 1.0 2.0 3.0 6"))]).unwrap();
    assert_eq!(l.drill.scans.len(), 6);
    assert!(l.warnings.iter().any(|w| w.contains("cut off") && w.contains("line 7: FLASER")), "{:?}", l.warnings);
    // Cut inside the last field, a line still reads: a scan that lost its last ranges (or a
    // range its last digits), a reception that lost its receiver. A last line without its line
    // end is skipped all the same.
    let scans = "t,node,yaw_deg,pitch_deg,roll_deg,angle_min_deg,angle_step_deg,ranges\n\
                 0,n01,90,0,0,-90,90,1 2 3\n1,n01,90,0,0,-90,90,4 5 6";
    let l = with_manifest("scans.csv", &scans[..scans.len() - 2]).unwrap();
    assert_eq!(l.drill.scans.len(), 1);
    assert!(l.warnings.iter().any(|w| w.contains("cut off") && w.contains("line 3: no line end")), "{:?}", l.warnings);
    let beacons = "t,sender,seq,receiver\n5,n01,0,\n5.001,n01,0,n02\n6,n01,1,\n6.001,n01,1,n0";
    // Cut to `6.001,n01,1,`: four fields, which would read as a transmission.
    let l = with_manifest("beacons.csv", &beacons[..beacons.len() - 2]).unwrap();
    assert_eq!(l.drill.beacons.len(), 3, "the cut reception is not read as a transmission");
    assert!(l.warnings.iter().any(|w| w.contains("cut off") && w.contains("line 5")), "{:?}", l.warnings);
    // A positions.csv row cut anywhere lacks a column or its `indoor`: its whole last line
    // without a line end (a file saved without one) is read.
    let whole = "t,node,x,y,indoor\n0,n01,1.5,2,0\n1,n02,1.5,2,0";
    assert_eq!(with_manifest("positions.csv", whole).unwrap().drill.fixes.len(), 2);
    // A CARMEN line cut inside its ipc timestamp still reads, with the wrong time: skipped.
    // With its host and logger timestamp after it, it is whole and read.
    let l = load(vec![f("walk.log", format!("{log}FLASER 3 1.0 2.0 3.0 6 0 0 6 0 0 6."))]).unwrap();
    assert_eq!(l.drill.scans.len(), 6);
    assert!(
        l.warnings.iter().any(|w| w.contains("cut off") && w.contains("line 7: FLASER: no line end")),
        "{:?}",
        l.warnings
    );
    let l = load(vec![f("walk.log", format!("{log}FLASER 3 1.0 2.0 3.0 6 0 0 6 0 0 6.5 host 6.5"))]).unwrap();
    assert_eq!(l.drill.scans.len(), 7);
    // A log of one scan line, cut: still a laser log, with the warning (not "no FLASER lines").
    let l = load(vec![f("one.log", "FLASER 3 1.0 2.0 3.0 0 0 0 0 0 0 0.")]).unwrap();
    assert!(l.drill.scans.is_empty());
    assert!(l.warnings.iter().any(|w| w.contains("cut off") && w.contains("line 1")), "{:?}", l.warnings);
    // A zip missing its end: refused.
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    w.start_file("d/drill.json", zip::write::SimpleFileOptions::default()).unwrap();
    w.write_all(MANIFEST.as_bytes()).unwrap();
    let z = w.finish().unwrap().into_inner();
    assert_error(
        load(vec![f("d.zip", &z[..z.len() - 30])]),
        ErrorKind::Truncated,
        "d.zip: the zip archive is truncated or damaged",
    );
    // An entry compressed with a method other than deflate (here marked bzip2, method 12, in
    // its local header and the directory): refused by name, not as a damaged archive.
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let stored = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    w.start_file("d/drill.json", stored).unwrap();
    w.write_all(MANIFEST.as_bytes()).unwrap();
    let mut z = w.finish().unwrap().into_inner();
    for (signature, at) in [(b"PK\x03\x04", 8), (b"PK\x01\x02", 10)] {
        let i = z.windows(4).position(|s| s == signature).unwrap();
        z[i + at..i + at + 2].copy_from_slice(&12u16.to_le_bytes());
    }
    let e = assert_error(
        load(vec![f("d.zip", &z)]),
        ErrorKind::Unrecognised,
        "d.zip entry \"d/drill.json\": compressed with",
    );
    assert!(e.to_string().contains("which this viewer does not read"), "{e}");
    // Entries named `../drill.json` (a zip made from inside the folder's subfolder) are the
    // drill's files: names only, nothing is written there.
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    w.start_file("../drill.json", zip::write::SimpleFileOptions::default()).unwrap();
    w.write_all(MANIFEST.as_bytes()).unwrap();
    let l = load(vec![f("up.zip", w.finish().unwrap().into_inner())]).unwrap();
    assert_eq!(l.drill.nodes.len(), 2);
    // A bundle cut short: the byte offset where the data ends.
    let b = bundle::write(&load(vec![f("drill.json", MANIFEST)]).unwrap().drill);
    let e = assert_error(load(vec![f("d.rmap", &b[..b.len() - 4])]), ErrorKind::Truncated, "d.rmap byte ");
    assert!(matches!(e.at, At::Byte(n) if n as usize <= b.len() - 4), "{e}");
    // A gzip cut short keeps what decompressed, with a warning; the cut line is skipped.
    let log: String = (0..50).map(|i| format!("ODOM {i} 0 0 0 0 0 {i}.5 host {i}.5\n")).collect();
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(log.as_bytes()).unwrap();
    let gz = gz.finish().unwrap();
    let l = load(vec![f("walk.log.gz", &gz[..gz.len() * 3 / 4])]).unwrap();
    assert!(
        l.warnings.iter().any(|w| w.starts_with("walk.log.gz: the compressed file is truncated or damaged")),
        "{:?}",
        l.warnings
    );
    assert!(!l.drill.fixes.is_empty() && l.drill.fixes.len() < 50);
}

#[test]
fn an_odometry_log_counts_every_odom_line() {
    // 20 ODOM lines, 3 of them back in time: the refusal counts them among all 20.
    let log: String = (0..20)
        .map(|i| {
            let t = if [7, 8, 9].contains(&i) { 0.5 } else { i as f64 + 1.5 };
            format!("ODOM {i} 0 0 0 0 0 {t} host {t}\n")
        })
        .collect();
    let e =
        assert_error(load(vec![f("walk.log", &log)]), ErrorKind::TimeBackwards, "walk.log line 8: time goes backwards");
    assert!(e.to_string().contains("(3 of 20 ODOM lines are bad"), "{e}");
    // A line cut before its count says so once ("the number", not "the the number").
    let e = assert_error(load(vec![f("scan.log", "FLASER\n")]), ErrorKind::Truncated, "scan.log line 1: FLASER:");
    assert!(e.to_string().contains("the line ends before the number of readings"), "{e}");
}

#[test]
fn empty_files_say_what_was_expected() {
    for (name, expect) in [
        ("drill.json", "drill.json: the file is empty: expected a JSON object"),
        ("positions.csv", "positions.csv: the file is empty: expected the header line `t,node,x,y,indoor`"),
        ("walk.gpx", "walk.gpx: the file is empty: expected a GPX document"),
        ("walk.nmea", "walk.nmea: the file is empty: expected NMEA 0183 sentences"),
        ("robot.clf", "robot.clf: the file is empty: expected CARMEN log lines"),
        ("d.rmap", "d.rmap: the file is empty: expected a rescuemap bundle"),
        ("d.zip", "d.zip: the zip file is empty"),
    ] {
        let files =
            if name == "positions.csv" { vec![f("drill.json", MANIFEST), f(name, "")] } else { vec![f(name, "")] };
        assert_error(load(files), ErrorKind::Empty, expect);
    }
}

/// 4 KiB of a fixed pseudo-random sequence (no seed file needed).
fn random_bytes() -> Vec<u8> {
    let mut x = 0x2545_f491_4f6c_dd1du64;
    (0..4096)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 32) as u8
        })
        .collect()
}

#[test]
fn random_bytes_are_refused_without_a_panic() {
    let r = random_bytes();
    assert_error(load(vec![f("drill.json", &r)]), ErrorKind::Corrupt, "drill.json line ");
    let e = load(vec![f("drill.json", MANIFEST), f("positions.csv", &r)]).unwrap_err();
    assert!(
        matches!(e.kind, ErrorKind::Header | ErrorKind::Corrupt) && e.to_string().starts_with("positions.csv line 1:"),
        "{e}"
    );
    assert_error(load(vec![f("d.rmap", &r)]), ErrorKind::Corrupt, "d.rmap byte 0: not a rescuemap bundle");
    assert_error(load(vec![f("d.zip", &r)]), ErrorKind::Corrupt, "d.zip: not a zip archive");
    assert_error(load(vec![f("data.bin", &r)]), ErrorKind::Unrecognised, "data.bin: not a drill file");
    assert_error(load(vec![f("walk.gpx", &r)]), ErrorKind::Corrupt, "walk.gpx");
    // An NMEA or CARMEN file of random bytes has no usable line at all.
    assert!(load(vec![f("walk.nmea", &r)]).is_err());
    assert!(load(vec![f("robot.clf", &r)]).is_err());
}

#[test]
fn oversized_input_and_zip_bombs_stop_at_the_limit() {
    let small = Limits { max_total_bytes: 1_000_000 };
    // Over the limit before anything is decoded: 1 000 001 bytes.
    let e = formats::load_files(vec![f("big.rmap", vec![0u8; 1_000_001])], &small).unwrap_err();
    assert_eq!(e.kind, ErrorKind::TooLarge);
    assert!(
        e.to_string()
            .starts_with("big.rmap: the files dropped together are 1.0 MB: more than this viewer can hold (1.0 MB)"),
        "{e}"
    );
    // 20 MB of zeros deflate to about 20 KB; unpacked they exceed the 1 MB limit.
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    w.start_file(
        "d/positions.csv",
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated),
    )
    .unwrap();
    w.write_all(&vec![b'0'; 20_000_000]).unwrap();
    let z = w.finish().unwrap().into_inner();
    assert!(z.len() < 100_000);
    let e = formats::load_files(vec![f("bomb.zip", &z)], &small).unwrap_err();
    assert_eq!(e.kind, ErrorKind::TooLarge);
    assert!(e.file.starts_with("bomb.zip/"), "{e}");
    // The same through gzip, whose header declares no size at all.
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(&vec![b' '; 20_000_000]).unwrap();
    let e = formats::load_files(vec![f("bomb.log.gz", gz.finish().unwrap())], &small).unwrap_err();
    assert_eq!(e.kind, ErrorKind::TooLarge);
    assert!(e.to_string().starts_with("bomb.log.gz: decompressed, it is more than this viewer can hold"), "{e}");
}

#[test]
fn gpx_without_times_cannot_be_placed() {
    let gpx = r#"<?xml version="1.0"?><gpx version="1.1" creator="t" xmlns="http://www.topografix.com/GPX/1/1"><trk><trkseg>
<trkpt lat="47.98" lon="7.83"></trkpt><trkpt lat="47.99" lon="7.84"></trkpt></trkseg></trk></gpx>"#;
    let e = assert_error(
        load(vec![f("gps/n01.gpx", gpx)]),
        ErrorKind::NoTimes,
        "gps/n01.gpx: none of its 2 track points has a <time>",
    );
    assert_eq!(e.at, At::File);
    // NMEA with GGA only and no start to date it.
    let nmea = "$GPGGA,095304.802,2712.6520,S,15303.1397,E,1,00,17.0,3.0,M,42.2,M,,*7E\n";
    assert_error(
        load(vec![f("n02.nmea", nmea)]),
        ErrorKind::NoTimes,
        "n02.nmea: GGA sentences give only the time of day",
    );
}

#[test]
fn newer_format_versions_are_named() {
    let m = "{\n  \"format\": \"rescuemap-drill/2\",\n  \"nodes\": []\n}";
    assert_error(
        load(vec![f("mydrill/drill.json", m)]),
        ErrorKind::NewerVersion,
        "mydrill/drill.json line 2: made by a newer rescuemap: drill format rescuemap-drill/2, this build reads up to rescuemap-drill/1",
    );
    let mut b = bundle::write(&load(vec![f("drill.json", MANIFEST)]).unwrap().drill);
    b[8] = 9;
    assert_error(
        load(vec![f("d.rmap", &b)]),
        ErrorKind::NewerVersion,
        "d.rmap byte 8: made by a newer rescuemap: bundle format 9, this build reads up to 2",
    );
    assert_error(
        load(vec![f("drill.json", "{\"format\": \"something-else/1\", \"nodes\": []}")]),
        ErrorKind::Header,
        "drill.json line 1: \"format\" is \"something-else/1\"",
    );
}

#[test]
fn unrecognised_irrelevant_and_conflicting_files() {
    let l = load(vec![f("drill.json", MANIFEST), f("README.md", "# notes"), f(".DS_Store", [0u8; 8])]).unwrap();
    assert_eq!(
        l.warnings,
        vec!["ignored .DS_Store: not drill data".to_string(), "ignored README.md: not drill data".to_string()]
    );
    // Names that end like drill files are passed over all the same: a Mac's AppleDouble
    // companion in a zip, a hidden file, a README of the export.
    let apple_double = [0u8, 5, 22, 7, 0, 2, 0, 0, b'M', b'a', b'c', b' ', b'O', b'S', b' ', b'X'];
    let l = load(vec![
        f("drill.json", MANIFEST),
        f("__MACOSX/gps/._n01.gpx", apple_double),
        f(".hidden.gpx", "<gpx>"),
        f("README.log", "exported from the scanner"),
    ])
    .unwrap();
    assert_eq!(l.warnings.len(), 3, "{:?}", l.warnings);
    assert!(
        l.warnings.iter().all(|w| w.starts_with("ignored ") && w.ends_with(": not drill data")),
        "{:?}",
        l.warnings
    );
    assert_error(
        load(vec![f("drill.json", MANIFEST), f("photo.heic", "x")]),
        ErrorKind::Unrecognised,
        "photo.heic: not a drill file",
    );
    assert_error(
        load(vec![f("a/drill.json", MANIFEST), f("b/drill.json", MANIFEST)]),
        ErrorKind::Conflict,
        "b/drill.json: a/drill.json and b/drill.json are both the manifest",
    );
    // A file given twice, once compressed: refused rather than read twice (the truth's
    // obstacles were doubled).
    let truth = r#"{"type":"FeatureCollection","features":[]}"#;
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(truth.as_bytes()).unwrap();
    assert_error(
        load(vec![
            f("d/drill.json", MANIFEST),
            f("d/truth.geojson", truth),
            f("d/truth.geojson.gz", gz.finish().unwrap()),
        ]),
        ErrorKind::Conflict,
        "d/truth.geojson.gz: d/truth.geojson and d/truth.geojson.gz are the same file, one of them compressed",
    );
    // Files of the same name that are not one file compressed (one beside a zip holding the
    // other) are read as before.
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    w.start_file("truth.geojson", zip::write::SimpleFileOptions::default()).unwrap();
    w.write_all(truth.as_bytes()).unwrap();
    let zipped = w.finish().unwrap().into_inner();
    assert!(load(vec![f("drill.json", MANIFEST), f("truth.geojson", truth), f("t.zip", zipped)]).is_ok());
    let open = load(vec![f("drill.json", MANIFEST)]).unwrap().drill;
    assert_error(
        formats::add_files(&open, vec![f("drill.json", MANIFEST)], &Limits::default()),
        ErrorKind::Conflict,
        "drill.json: this file starts a new drill",
    );
}

/// Values that used to get past the readers and refuse the whole drill later, without naming
/// the file or the line, or that made the reader hold gigabytes for a few kilobytes of input.
#[test]
fn damage_is_caught_on_its_line_before_it_costs_memory() {
    // A tilt of 10⁴¹° (f32 infinity): the row is skipped, with its line.
    let scan = |t: usize, pitch: &str| format!("{t},n01,0,{pitch},0,-90,90,1 2 3");
    let rows: Vec<String> = (0..20).map(|t| scan(t, if t == 7 { "1e41" } else { "0" })).collect();
    let table = format!("t,node,yaw_deg,pitch_deg,roll_deg,angle_min_deg,angle_step_deg,ranges\n{}\n", rows.join("\n"));
    let l = with_manifest("scans.csv", &table).unwrap();
    assert_eq!(l.drill.scans.len(), 19);
    assert!(l.warnings.iter().any(|w| w.contains("line 9: column \"pitch_deg\": 1e41 degrees")), "{:?}", l.warnings);

    // A row of a million commas is counted, not split into a million fields.
    let commas = format!("t,node,x,y,indoor\n{}\n", ",".repeat(1_000_000));
    let e = assert_error(with_manifest("positions.csv", &commas), ErrorKind::BadValue, "positions.csv line 2:");
    assert!(e.message.contains("found 1000001"), "{e}");

    // CARMEN: a line of 200 000 values is refused by its line; timestamps ±1.7·10³⁰⁸ apart,
    // whose difference is infinite, too.
    let flaser = |t: &str| format!("FLASER 3 1.0 2.0 3.0 0 0 0 0 0 0 {t} host {t}\n");
    let wide = format!("FLASER 3 1.0 2.0 3.0 0 0 0 0 0 0 1.5 host 1.5{}\n", " 0".repeat(200_000));
    let e = assert_error(
        load(vec![f("n01.log", format!("{}{wide}", flaser("1")))]),
        ErrorKind::BadValue,
        "n01.log line 2:",
    );
    assert!(e.message.contains("more than 100000 values"), "{e}");
    let e = assert_error(
        load(vec![f("n01.log", format!("{}{}", flaser("-1.7e308"), flaser("1.7e308")))]),
        ErrorKind::BadValue,
        "n01.log line 2:",
    );
    assert!(e.message.contains("too far from the log's first"), "{e}");
    // A finite timestamp beyond any drill among 20 good lines is one bad line: the good lines
    // after it are kept, not refused as going back in time.
    let lines: String = (0..21).map(|i| if i == 5 { flaser("1e300") } else { flaser(&format!("{}", 1 + i)) }).collect();
    let l = load(vec![f("n01.log", lines)]).unwrap();
    assert_eq!(l.drill.scans.len(), 20);
    let w = l.warnings.join("\n");
    assert!(
        w.contains("line 6: ipc timestamp 1e300 is too far from the log's first") && !w.contains("backwards"),
        "{w}"
    );

    // A log's node comes from its file name: a name that is no node id is refused by the file.
    let e = assert_error(load(vec![f("my robot.log", flaser("1"))]), ErrorKind::BadValue, "my robot.log:");
    assert!(e.message.contains("the file's name gives its node") && e.message.contains("rename the file"), "{e}");

    // GPX nested deeper than any track: refused at the element that passes the limit.
    let deep = format!("<gpx>\n{}", "<a>\n".repeat(10_000));
    assert_error(load(vec![f("n01.gpx", deep)]), ErrorKind::Corrupt, "n01.gpx line 65:");

    // A table that an editor saved "empty" holds a byte order mark: empty, not "only comments".
    assert_error(with_manifest("scans.csv", "\u{feff}"), ErrorKind::Empty, "scans.csv: the file is empty");

    // A drill.json of 17 MB is refused before it is parsed into JSON values.
    let big = format!("{{\"format\": \"rescuemap-drill/1\", \"pad\": \"{}\"}}", "0".repeat(17 << 20));
    assert_error(load(vec![f("drill.json", big)]), ErrorKind::TooLarge, "drill.json:");
}

/// An encrypted entry is refused by its own name (the archive reader refuses it before it can be
/// asked whether it is encrypted, and its message named only the entry's number).
#[test]
fn an_encrypted_zip_entry_is_named() {
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let stored = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    w.start_file("d/drill.json", stored).unwrap();
    w.write_all(MANIFEST.as_bytes()).unwrap();
    w.start_file("d/n01.gpx", stored).unwrap();
    w.write_all(b"<gpx></gpx>").unwrap();
    let mut z = w.finish().unwrap().into_inner();
    // Bit 0 of the general purpose flags says "encrypted": set it in the second entry's local
    // header and in its central directory record.
    let find_all = |z: &[u8], sig: &[u8]| -> Vec<usize> { (0..z.len() - 3).filter(|&i| &z[i..i + 4] == sig).collect() };
    let local = find_all(&z, b"PK\x03\x04")[1];
    let central = find_all(&z, b"PK\x01\x02")[1];
    z[local + 6] |= 1;
    z[central + 8] |= 1;
    let e = assert_error(load(vec![f("d.zip", &z)]), ErrorKind::Corrupt, "d.zip entry \"d/n01.gpx\":");
    assert!(e.message.contains("encrypted"), "{e}");
}

/// A drill holds at most so many fixes, beacon events and scans (`formats::capacity`), counted
/// over the open drill and every file added to it: the file whose row would pass the count is
/// refused at that row's line, and the open drill is kept.
#[test]
fn the_row_past_what_a_drill_holds_refuses_its_file_at_its_line() {
    use rescuemap::drill::{BeaconEvent, PositionFix, Scan};
    use rescuemap::formats::capacity::{MAX_BEACON_EVENTS, MAX_FIXES, MAX_SCANS};
    let base = load(vec![f("drill.json", MANIFEST)]).unwrap().drill;
    let nmea = |body: String| format!("${body}*{:02X}\n", body.bytes().fold(0, |a, b| a ^ b));
    let rmc = |s: usize| nmea(format!("GPRMC,09000{s}.00,A,3449.3560,N,13531.4160,E,0.0,0.0,031126,,,A"));
    let gpx = r#"<?xml version="1.0"?>
<gpx version="1.1" creator="t"><trk><trkseg>
<trkpt lat="34.82" lon="135.52"><time>2026-11-03T09:00:00Z</time></trkpt>
<trkpt lat="34.83" lon="135.53"><time>2026-11-03T09:00:01Z</time></trkpt>
</trkseg></trk></gpx>"#;
    let flaser: String = (0..2).map(|i| format!("FLASER 3 1.0 2.0 3.0 {i} 0 0 {i} 0 0 {i}.5 host {i}.5\n")).collect();
    let scan_row = |t: usize| format!("{t},n01,0,0,0,-90,90,1 2 3");
    let scans = format!(
        "t,node,yaw_deg,pitch_deg,roll_deg,angle_min_deg,angle_step_deg,ranges\n{}\n{}\n",
        scan_row(0),
        scan_row(1)
    );
    let fix = PositionFix { t_s: 0.0, node: 0, xy: Some([1.0, 2.0]), indoor: false };
    let mut full_of_fixes = base.clone();
    full_of_fixes.fixes = vec![fix; MAX_FIXES - 1];
    let refused = |open: &rescuemap::drill::Drill, name: &str, text: &str, line: u64, what: &str| {
        let r = formats::add_files(open, vec![f(name, text)], &Limits::default());
        let e = assert_error(r, ErrorKind::TooLarge, &format!("{name} line {line}: {what}"));
        assert!(e.message.ends_with("more than a drill in this viewer holds"), "{e}");
    };
    // The open drill's fixes and the table's first row make the count; the second row passes it.
    let fixes = format!("more than {MAX_FIXES} position fixes");
    refused(&full_of_fixes, "positions.csv", "t,node,x,y,indoor\n0,n01,1,2,0\n1,n01,1,2,0\n", 3, &fixes);
    refused(&full_of_fixes, "n01.gpx", gpx, 4, &fixes);
    refused(&full_of_fixes, "n01.nmea", &(rmc(0) + &rmc(1)), 2, &fixes);
    refused(&full_of_fixes, "walk.log", &flaser, 2, &fixes);
    // One fewer fix in the drill: the same files are read.
    full_of_fixes.fixes.pop();
    for (name, text) in [("positions.csv", "t,node,x,y,indoor\n0,n01,1,2,0\n1,n01,1,2,0\n"), ("n01.gpx", gpx)] {
        let l = formats::add_files(&full_of_fixes, vec![f(name, text)], &Limits::default()).unwrap();
        assert_eq!(l.drill.fixes.len(), MAX_FIXES, "{name}");
    }
    drop(full_of_fixes);

    let mut full_of_beacons = base.clone();
    full_of_beacons.beacons = vec![BeaconEvent { t_ms: 0, sender: 0, seq: 0, receiver: None }; MAX_BEACON_EVENTS - 1];
    let beacons = "t,sender,seq,receiver\n0,n01,0,\n0,n02,0,\n";
    refused(&full_of_beacons, "beacons.csv", beacons, 3, &format!("more than {MAX_BEACON_EVENTS} beacon events"));
    drop(full_of_beacons);

    let mut full_of_scans = base.clone();
    let scan = Scan {
        t_s: 0.0,
        node: 0,
        yaw_rad: 0.0,
        pitch_rad: 0.0,
        roll_rad: 0.0,
        angle_min_rad: 0.0,
        angle_step_rad: 0.01,
        ranges_m: vec![1.0].into(),
        xy: None,
    };
    full_of_scans.scans = vec![scan; MAX_SCANS - 1];
    refused(&full_of_scans, "scans.csv", &scans, 3, &format!("more than {MAX_SCANS} scans"));
    refused(&full_of_scans, "walk.log", &flaser, 2, &format!("more than {MAX_SCANS} scans"));
}

#[test]
fn a_bundle_is_held_to_what_the_tables_refuse() {
    // A bundle edited by hand (or written by another program) with a node hearing its own
    // beacon, which beacons.csv refuses at its line: refused as damaged, naming the event.
    let mut drill = load(folders::example()).unwrap().drill;
    let i = drill.beacons.iter().position(|b| b.receiver.is_some()).unwrap();
    drill.beacons[i].receiver = Some(drill.beacons[i].sender);
    let e = assert_error(load(vec![f("d.rmap", bundle::write(&drill))]), ErrorKind::Corrupt, "d.rmap");
    assert!(e.to_string().ends_with(&format!("beacon event {i}: a node cannot receive its own beacon")), "{e}");
}
