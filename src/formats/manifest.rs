//! `drill.json`, the manifest of a drill folder (format `rescuemap-drill/1`): the drill's
//! parameters (Δt, R_C, R_L, σ_g, S of the paper's Sections III and IV), its frame, its start
//! time and the list of nodes.
//!
//! The format version is checked before anything else, so that a manifest from a newer
//! rescuemap gets "made by a newer rescuemap", not a complaint about a field this build has
//! never heard of. Unknown keys are warned about (a typo like `window` for `window_s` would
//! otherwise silently fall back to the default).

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::error::{ErrorKind, FormatError};
use super::{rfc3339, text, wgs84};
use crate::drill::{Bounds, DrillConfig, Frame, NodeId, NodeInfo};
use crate::num::Num;

pub const FILE_NAME: &str = "drill.json";
/// The `format` value of the manifests this build writes and the newest it reads.
pub const FORMAT: &str = "rescuemap-drill/1";
const FORMAT_PREFIX: &str = "rescuemap-drill/";
const FORMAT_VERSION: u32 = 1;

const KNOWN_KEYS: [&str; 14] = [
    "format",
    "name",
    "frame",
    "window_s",
    "radio_range_m",
    "lrs",
    "gps_sigma_m",
    "pdr_sigma_m",
    "cell_m",
    "bounds",
    "start",
    "nodes",
    "truth",
    "$comment",
];

#[derive(Deserialize)]
struct ManifestJson {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    window_s: Option<f64>,
    #[serde(default)]
    radio_range_m: Option<f64>,
    #[serde(default)]
    lrs: Option<LrsJson>,
    #[serde(default)]
    gps_sigma_m: Option<f64>,
    #[serde(default)]
    pdr_sigma_m: Option<f64>,
    #[serde(default)]
    cell_m: Option<f64>,
    #[serde(default)]
    bounds: Option<[f64; 4]>,
    #[serde(default)]
    start: Option<String>,
    nodes: Vec<NodeJson>,
    #[serde(default)]
    truth: Option<String>,
}

#[derive(Deserialize, Serialize)]
struct LrsJson {
    #[serde(default)]
    max_range_m: Option<f64>,
    #[serde(default)]
    max_tilt_deg: Option<f64>,
    #[serde(default)]
    reach_m: Option<f64>,
}

#[derive(Deserialize, Serialize)]
struct NodeJson {
    id: String,
    #[serde(default)]
    lrs: bool,
}

/// What the manifest says: the configuration, the nodes and the name of the truth file.
#[derive(Debug)]
pub(crate) struct Manifest {
    pub config: DrillConfig,
    pub nodes: Vec<NodeInfo>,
    pub truth: Option<String>,
    pub warnings: Vec<String>,
}

/// The 1-based line where `"key"` first appears, to point at a bad value.
fn line_of_key(text: &str, key: &str) -> u64 {
    let needle = format!("\"{key}\"");
    text.lines().position(|l| l.contains(&needle)).map_or(1, |i| i as u64 + 1)
}

fn json_error(file: &str, e: &serde_json::Error) -> FormatError {
    let kind = match e.classify() {
        serde_json::error::Category::Eof => ErrorKind::Truncated,
        serde_json::error::Category::Syntax | serde_json::error::Category::Io => ErrorKind::Corrupt,
        serde_json::error::Category::Data => ErrorKind::BadValue,
    };
    // serde_json's message ends in "at line L column C"; the line goes in front instead.
    let msg = e.to_string();
    let msg = msg.split(" at line ").next().unwrap_or(&msg).to_string();
    // serde_json's words for a list longer than its key takes (`"bounds": [0, 0, 60, 40, 5]`),
    // or for text after the document's end.
    let msg = if msg == "trailing characters" {
        "more than expected here: a list with too many values, or text after the end".to_string()
    } else {
        msg
    };
    FormatError::line(file, e.line().max(1) as u64, kind, format!("{msg} (column {})", e.column()))
}

/// Checks the `format` field: missing, foreign or newer versions are refused with a message
/// that says which.
fn check_format(file: &str, text: &str, v: &Value) -> Result<(), FormatError> {
    let line = line_of_key(text, "format");
    let Some(format) = v.get("format") else {
        return Err(FormatError::line(
            file,
            1,
            ErrorKind::Header,
            format!("missing \"format\": expected \"format\": \"{FORMAT}\""),
        ));
    };
    let Some(format) = format.as_str() else {
        return Err(FormatError::line(
            file,
            line,
            ErrorKind::Header,
            format!("\"format\" must be the text \"{FORMAT}\""),
        ));
    };
    match format.strip_prefix(FORMAT_PREFIX).map(str::parse::<u32>) {
        Some(Ok(FORMAT_VERSION)) => Ok(()),
        Some(Ok(v)) if v > FORMAT_VERSION => Err(FormatError::line(
            file,
            line,
            ErrorKind::NewerVersion,
            format!("made by a newer rescuemap: drill format {format}, this build reads up to {FORMAT}"),
        )),
        _ => Err(FormatError::line(
            file,
            line,
            ErrorKind::Header,
            format!("\"format\" is \"{}\": expected \"{FORMAT}\"", text::excerpt(format)),
        )),
    }
}

fn parse_frame(file: &str, text: &str, v: Option<&Value>) -> Result<Frame, FormatError> {
    let err = |m: &str| {
        FormatError::line(
            file,
            line_of_key(text, "frame"),
            ErrorKind::BadValue,
            format!("\"frame\": {m}: expected \"local\" or {{\"wgs84\": {{\"lat\": 34.8226, \"lon\": 135.5236}}}}"),
        )
    };
    match v {
        None => Ok(Frame::Local),
        Some(Value::String(s)) if s == "local" => Ok(Frame::Local),
        Some(Value::Object(m)) => {
            let origin = m.get("wgs84").ok_or_else(|| err("no \"wgs84\" key"))?;
            let lat = origin.get("lat").and_then(Value::as_f64).ok_or_else(|| err("no number \"lat\""))?;
            let lon = origin.get("lon").and_then(Value::as_f64).ok_or_else(|| err("no number \"lon\""))?;
            if !wgs84::is_valid(lat, lon) {
                return Err(err(&format!("({}, {}) is not a latitude/longitude", Num(lat), Num(lon))));
            }
            Ok(Frame::Wgs84 { lat_deg: lat, lon_deg: lon })
        }
        Some(_) => Err(err("not understood")),
    }
}

/// Node ids go into CSV fields and file names, so they are kept plain.
pub(crate) fn check_node_id(id: &str) -> Result<(), String> {
    const MAX_CHARS: usize = 64;
    if id.is_empty() {
        return Err("a node has an empty \"id\"".to_string());
    }
    if id.chars().count() > MAX_CHARS || id.chars().any(|c| c.is_whitespace() || c.is_control() || "\",/\\".contains(c))
    {
        return Err(format!(
            "node id \"{}\" must be at most {MAX_CHARS} characters without spaces, commas, quotes or slashes",
            text::excerpt(id)
        ));
    }
    Ok(())
}

/// The largest `drill.json` read.
const MAX_MANIFEST_BYTES: usize = 16 << 20;

/// Reads `drill.json`.
pub(crate) fn read(file: &str, bytes: &[u8]) -> Result<Manifest, FormatError> {
    let bytes = text::strip_bom(bytes);
    if text::is_blank(bytes) {
        return Err(FormatError::empty(file, format_args!("a JSON object with \"format\": \"{FORMAT}\"")));
    }
    // A manifest of the most nodes a drill may have is about 2 MB; parsed into JSON values a
    // file takes several times its size, so a larger one is refused before it is parsed.
    if bytes.len() > MAX_MANIFEST_BYTES {
        return Err(FormatError::file(
            file,
            ErrorKind::TooLarge,
            format!("{} bytes: a drill.json holds settings and nodes, at most {MAX_MANIFEST_BYTES} bytes", bytes.len()),
        ));
    }
    let text = std::str::from_utf8(bytes).map_err(|e| {
        // Named by line and column, as serde_json's errors are (the column in bytes).
        let before = &bytes[..e.valid_up_to()];
        let line = before.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
        let column = before.len() - before.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1) + 1;
        FormatError::line(file, line, ErrorKind::Corrupt, format!("not UTF-8 text (column {column}): expected JSON"))
    })?;
    let value: Value = serde_json::from_str(text).map_err(|e| json_error(file, &e))?;
    if !value.is_object() {
        return Err(FormatError::line(file, 1, ErrorKind::Header, "expected a JSON object { \"format\": ... }"));
    }
    check_format(file, text, &value)?;
    let m: ManifestJson = serde_json::from_str(text).map_err(|e| json_error(file, &e))?;
    let mut warnings = Vec::new();
    if let Some(obj) = value.as_object() {
        let unknown: Vec<&str> = obj.keys().map(String::as_str).filter(|k| !KNOWN_KEYS.contains(k)).collect();
        if !unknown.is_empty() {
            warnings.push(format!("{file}: ignored unknown keys: {}", unknown.join(", ")));
        }
    }
    let d = DrillConfig::default();
    let lrs = m.lrs.unwrap_or(LrsJson { max_range_m: None, max_tilt_deg: None, reach_m: None });
    let start_unix_s = match &m.start {
        None => None,
        Some(s) => Some(rfc3339::parse(s).map_err(|why| {
            FormatError::line(
                file,
                line_of_key(text, "start"),
                ErrorKind::BadValue,
                format!(
                    "\"start\": \"{}\" is not an RFC 3339 UTC time like 2026-11-03T09:00:00Z: {why}",
                    text::excerpt(s)
                ),
            )
        })?),
    };
    let config = DrillConfig {
        // Shown on terminals and in messages as it is: nothing in it may act on them.
        name: m.name.as_deref().map(super::text::printable).unwrap_or_default(),
        frame: parse_frame(file, text, value.get("frame"))?,
        window_s: m.window_s.unwrap_or(d.window_s),
        radio_range_m: m.radio_range_m.unwrap_or(d.radio_range_m),
        lrs_max_range_m: lrs.max_range_m.unwrap_or(d.lrs_max_range_m),
        lrs_max_tilt_deg: lrs.max_tilt_deg.unwrap_or(d.lrs_max_tilt_deg),
        lrs_reach_m: lrs.reach_m.unwrap_or(d.lrs_reach_m),
        gps_sigma_m: m.gps_sigma_m.unwrap_or(d.gps_sigma_m),
        pdr_sigma_m: m.pdr_sigma_m.unwrap_or(d.pdr_sigma_m),
        cell_m: m.cell_m.unwrap_or(d.cell_m),
        bounds: m.bounds.map(|[min_x, min_y, max_x, max_y]| Bounds { min_x, min_y, max_x, max_y }),
        start_unix_s,
    };
    validate_config(file, &config).map_err(|mut e| {
        if let Some(key) = e.message.split('"').nth(1) {
            e.at = super::error::At::Line(line_of_key(text, key));
        }
        e
    })?;
    if m.nodes.len() > usize::from(NodeId::MAX) + 1 {
        return Err(FormatError::line(file, line_of_key(text, "nodes"), ErrorKind::BadValue, "too many nodes"));
    }
    let mut nodes: Vec<NodeInfo> = Vec::with_capacity(m.nodes.len());
    let mut seen = std::collections::HashSet::with_capacity(m.nodes.len());
    let line = line_of_key(text, "nodes");
    for n in m.nodes {
        check_node_id(&n.id).map_err(|why| FormatError::line(file, line, ErrorKind::BadValue, why))?;
        if !seen.insert(n.id.clone()) {
            return Err(FormatError::line(
                file,
                line,
                ErrorKind::Conflict,
                format!("node \"{}\" is listed twice", n.id),
            ));
        }
        nodes.push(NodeInfo { name: n.id, lrs: n.lrs });
    }
    if let Some(t) = &m.truth
        && (t.is_empty() || t.split(['/', '\\']).any(|c| c == ".."))
    {
        return Err(FormatError::line(
            file,
            line_of_key(text, "truth"),
            ErrorKind::BadValue,
            "\"truth\" must name a file inside the drill folder",
        ));
    }
    Ok(Manifest { config, nodes, truth: m.truth, warnings })
}

/// The ranges the engine needs. Messages quote the manifest key so that the caller can find
/// its line.
pub(crate) fn validate_config(file: &str, c: &DrillConfig) -> Result<(), FormatError> {
    let positive = [
        ("window_s", c.window_s),
        ("radio_range_m", c.radio_range_m),
        ("max_range_m", c.lrs_max_range_m),
        ("reach_m", c.lrs_reach_m),
        ("gps_sigma_m", c.gps_sigma_m),
        // The kernel of indoor labels: σ 0 is no kernel at all, which the engine refuses.
        ("pdr_sigma_m", c.pdr_sigma_m),
        ("cell_m", c.cell_m),
    ];
    for (key, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(FormatError::file(
                file,
                ErrorKind::BadValue,
                format!("\"{key}\" is {}: expected a number above 0", Num(v)),
            ));
        }
    }
    // Past the reach every range is "no return", so an R_L beyond it would call ground movable
    // that no beam could have seen.
    if c.lrs_max_range_m > c.lrs_reach_m {
        return Err(FormatError::file(
            file,
            ErrorKind::BadValue,
            format!(
                "\"max_range_m\" is {} m, beyond \"reach_m\" ({} m): R_L must lie within the scanner's reach",
                Num(c.lrs_max_range_m),
                Num(c.lrs_reach_m)
            ),
        ));
    }
    if !(c.lrs_max_tilt_deg.is_finite() && (0.0..=90.0).contains(&c.lrs_max_tilt_deg)) {
        return Err(FormatError::file(
            file,
            ErrorKind::BadValue,
            format!("\"max_tilt_deg\" is {}: expected 0 to 90 degrees", Num(c.lrs_max_tilt_deg)),
        ));
    }
    if let Some(b) = c.bounds {
        let finite = [b.min_x, b.min_y, b.max_x, b.max_y].iter().all(|v| v.is_finite());
        if !finite || b.min_x >= b.max_x || b.min_y >= b.max_y {
            return Err(FormatError::file(
                file,
                ErrorKind::BadValue,
                "\"bounds\" must be [min_x, min_y, max_x, max_y] with min < max",
            ));
        }
        if !((b.max_x - b.min_x).is_finite() && (b.max_y - b.min_y).is_finite()) {
            return Err(FormatError::file(
                file,
                ErrorKind::BadValue,
                format!("\"bounds\" {b} span more metres than a number holds"),
            ));
        }
    }
    if let Frame::Wgs84 { lat_deg, lon_deg } = c.frame
        && !wgs84::is_valid(lat_deg, lon_deg)
    {
        return Err(FormatError::file(
            file,
            ErrorKind::BadValue,
            "\"frame\": the wgs84 origin is not a latitude/longitude",
        ));
    }
    if c.start_unix_s.is_some_and(|s| !s.is_finite()) {
        return Err(FormatError::file(file, ErrorKind::BadValue, "\"start\" is not a time"));
    }
    Ok(())
}

#[derive(Serialize)]
struct ManifestOut<'a> {
    format: &'static str,
    name: &'a str,
    frame: Value,
    window_s: f64,
    radio_range_m: f64,
    lrs: LrsJson,
    gps_sigma_m: f64,
    pdr_sigma_m: f64,
    cell_m: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    bounds: Option<[f64; 4]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    start: Option<String>,
    nodes: Vec<NodeJson>,
    #[serde(skip_serializing_if = "Option::is_none")]
    truth: Option<&'a str>,
}

/// `drill.json` for a configuration and its nodes, every value written out (no defaults
/// left implicit, so that a later change of a default does not change an old drill).
pub(crate) fn write(config: &DrillConfig, nodes: &[NodeInfo], truth_file: Option<&str>) -> Vec<u8> {
    let frame = match config.frame {
        Frame::Local => Value::String("local".to_string()),
        Frame::Wgs84 { lat_deg, lon_deg } => serde_json::json!({ "wgs84": { "lat": lat_deg, "lon": lon_deg } }),
    };
    let out = ManifestOut {
        format: FORMAT,
        name: &config.name,
        frame,
        window_s: config.window_s,
        radio_range_m: config.radio_range_m,
        lrs: LrsJson {
            max_range_m: Some(config.lrs_max_range_m),
            max_tilt_deg: Some(config.lrs_max_tilt_deg),
            reach_m: Some(config.lrs_reach_m),
        },
        gps_sigma_m: config.gps_sigma_m,
        pdr_sigma_m: config.pdr_sigma_m,
        cell_m: config.cell_m,
        bounds: config.bounds.map(|b| [b.min_x, b.min_y, b.max_x, b.max_y]),
        start: config.start_unix_s.map(rfc3339::format),
        nodes: nodes.iter().map(|n| NodeJson { id: n.name.clone(), lrs: n.lrs }).collect(),
        truth: truth_file,
    };
    // Non-finite numbers become JSON null, which the reader then refuses: a clear error at
    // load time rather than a panic at write time.
    let mut bytes = serde_json::to_vec_pretty(&out).unwrap_or_default();
    bytes.push(b'\n');
    bytes
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"{ "format": "rescuemap-drill/1", "name": "Field B, morning drill", "frame": "local", "window_s": 1.0, "radio_range_m": 50.0,
  "lrs": { "max_range_m": 10.0, "max_tilt_deg": 10.0 }, "gps_sigma_m": 1.732, "pdr_sigma_m": 0.2, "cell_m": 1.0,
  "bounds": [0.0, 0.0, 140.0, 170.0], "start": "2026-11-03T09:00:00Z",
  "nodes": [ { "id": "n01", "lrs": true }, { "id": "n02", "lrs": false } ], "truth": "truth.geojson" }"#;

    #[test]
    fn reads_the_issue_example() {
        let m = read("drill.json", EXAMPLE.as_bytes()).unwrap();
        assert_eq!(m.config.name, "Field B, morning drill");
        assert_eq!(m.config.gps_sigma_m, 1.732);
        // reach_m is absent: the default 30 m.
        assert_eq!(m.config.lrs_reach_m, 30.0);
        assert_eq!(m.config.start_unix_s, Some(1_793_696_400.0));
        assert_eq!(m.nodes.len(), 2);
        assert!(m.nodes[0].lrs && !m.nodes[1].lrs);
        assert_eq!(m.truth.as_deref(), Some("truth.geojson"));
        assert!(m.warnings.is_empty());
    }

    #[test]
    fn minimal_manifest_takes_the_defaults() {
        let m = read("drill.json", br#"{"format":"rescuemap-drill/1","nodes":[]}"#).unwrap();
        assert_eq!(m.config, DrillConfig::default());
    }

    #[test]
    fn written_manifest_reads_back_identically() {
        let m = read("drill.json", EXAMPLE.as_bytes()).unwrap();
        let mut c = m.config.clone();
        c.frame = Frame::Wgs84 { lat_deg: 34.8226, lon_deg: 135.5236 };
        c.gps_sigma_m = 3f64.sqrt();
        c.start_unix_s = Some(1_793_696_400.125);
        let bytes = write(&c, &m.nodes, Some("truth.geojson"));
        let back = read("drill.json", &bytes).unwrap();
        assert_eq!(back.config, c);
        assert_eq!(back.nodes, m.nodes);
    }

    #[test]
    fn newer_version_and_bad_values_name_the_line() {
        let e = read("drill.json", b"{\n \"format\": \"rescuemap-drill/2\",\n \"nodes\": []\n}").unwrap_err();
        assert_eq!(e.kind, ErrorKind::NewerVersion);
        assert_eq!(
            e.to_string(),
            "drill.json line 2: made by a newer rescuemap: drill format rescuemap-drill/2, this build reads up to rescuemap-drill/1"
        );
        let e = read("drill.json", b"{\"format\": \"rescuemap-drill/1\",\n \"window_s\": -1,\n \"nodes\": []}")
            .unwrap_err();
        assert_eq!((e.kind, e.at.clone()), (ErrorKind::BadValue, super::super::error::At::Line(2)), "{e}");
        let e = read("drill.json", b"{\"format\": \"rescuemap-drill/1\",\n \"window_s\": \"abc\",\n \"nodes\": []}")
            .unwrap_err();
        assert_eq!(e.kind, ErrorKind::BadValue);
        assert!(e.to_string().starts_with("drill.json line 2: invalid type: string \"abc\""), "{e}");
        // A byte that is not UTF-8 (Latin-1 "é" in a name), by its line and column.
        let e = read("drill.json", b"{\"format\": \"rescuemap-drill/1\",\n \"name\": \"Caf\xe9\",\n \"nodes\": []}")
            .unwrap_err();
        assert_eq!(e.to_string(), "drill.json line 2: not UTF-8 text (column 14): expected JSON");
        // Five numbers where bounds take four: said as such, not as serde's "trailing characters".
        let e = read(
            "drill.json",
            b"{\"format\": \"rescuemap-drill/1\",\n \"bounds\": [0, 0, 60, 40, 5],\n \"nodes\": []}",
        )
        .unwrap_err();
        assert!(
            e.to_string().starts_with("drill.json line 2: more than expected here: a list with too many values"),
            "{e}"
        );
        // R_L beyond the scanner's reach; R_L at the reach is fine.
        let lrs = |r_l: f64| {
            format!(
                "{{\"format\": \"rescuemap-drill/1\",\n \"nodes\": [],\n \"lrs\": {{\"max_range_m\": {r_l}, \"reach_m\": 30}}}}"
            )
        };
        let e = read("drill.json", lrs(40.0).as_bytes()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "drill.json line 3: \"max_range_m\" is 40 m, beyond \"reach_m\" (30 m): R_L must lie within the scanner's reach"
        );
        assert_eq!(read("drill.json", lrs(30.0).as_bytes()).unwrap().config.lrs_max_range_m, 30.0);
    }
}
