//! The drill under construction while the files of one drop are read, and the checks that
//! every finished drill passes whatever it was read from.
//!
//! Readers add measurements here in a fixed order (manifest first, so that node ids and the
//! frame are known). Latitude/longitude fixes wait in [`GeoFix`] until every file is read:
//! only then are the drill's start time and the frame origin settled (from the manifest, or
//! from the first fix when the drill does not say), and the fixes projected.

use super::error::{ErrorKind, FormatError};
use super::{Loaded, rfc3339, wgs84};
use crate::drill::{Drill, Frame, NodeId, NodeInfo, PositionFix, Truth};
use crate::num::Num;

/// Who may add nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum NodeMode {
    /// `drill.json` lists the nodes: anything else is an unknown node.
    Declared,
    /// No manifest: GPS and CARMEN files bring their own node, named after the file.
    Open,
    /// Files added to an open drill: a new node is added, with a warning.
    Adding,
}

/// When a latitude/longitude fix was taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum GeoTime {
    /// Seconds since the drill start (positions.csv with lat,lon).
    SinceStart(f64),
    /// Seconds since the Unix epoch (GPX and NMEA carry absolute UTC).
    Utc(f64),
}

/// A fix still in latitude/longitude.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct GeoFix {
    pub file: String,
    pub node: NodeId,
    pub time: GeoTime,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub indoor: bool,
}

impl GeoFix {
    /// An outdoor fix from a GPS receiver's own file (GPX or NMEA), at UTC.
    pub fn gps(file: &str, node: NodeId, unix_s: f64, lat_deg: f64, lon_deg: f64) -> GeoFix {
        GeoFix { file: file.to_string(), node, time: GeoTime::Utc(unix_s), lat_deg, lon_deg, indoor: false }
    }
}

/// Node names to ids (a drill may declare up to 65 536 nodes, so rows do not search a list).
#[derive(Debug)]
pub(crate) struct NodeIndex<'a>(std::collections::HashMap<&'a str, NodeId>);

/// The drill being assembled from one drop of files.
#[derive(Debug)]
pub(crate) struct Assembly {
    pub drill: Drill,
    pub nodes: NodeMode,
    pub geo: Vec<GeoFix>,
    pub warnings: Vec<String>,
    /// The truth file the manifest names, if any.
    pub truth_name: Option<String>,
    /// A truth file was read in this drop.
    pub truth_read: bool,
    pub has_manifest: bool,
}

impl Assembly {
    pub fn new(drill: Drill, nodes: NodeMode) -> Assembly {
        Assembly {
            drill,
            nodes,
            geo: Vec::new(),
            warnings: Vec::new(),
            truth_name: None,
            truth_read: false,
            has_manifest: false,
        }
    }

    /// The position fixes read so far, in the drill and waiting for their origin.
    pub fn fixes_held(&self) -> usize {
        self.drill.fixes.len() + self.geo.len()
    }

    fn known_nodes(&self) -> String {
        const SHOWN: usize = 8;
        let mut names: Vec<&str> = self.drill.nodes.iter().map(|n| n.name.as_str()).take(SHOWN).collect();
        if self.drill.nodes.len() > SHOWN {
            names.push("…");
        }
        if names.is_empty() { "none".to_string() } else { names.join(", ") }
    }

    /// Node ids by name, for readers that look one up on every row.
    pub fn node_index(&self) -> NodeIndex<'_> {
        NodeIndex(self.drill.nodes.iter().enumerate().map(|(i, n)| (n.name.as_str(), i as NodeId)).collect())
    }

    /// The node a table row names; tables never add nodes, so that a typo cannot make one.
    pub fn row_node(
        &self,
        index: &NodeIndex<'_>,
        file: &str,
        line: u64,
        column: &str,
        name: &str,
    ) -> Result<NodeId, FormatError> {
        index.0.get(name).copied().ok_or_else(|| {
            FormatError::line(
                file,
                line,
                ErrorKind::UnknownNode,
                format!(
                    "column \"{column}\": unknown node \"{}\" (the drill's nodes: {})",
                    super::text::excerpt(name),
                    self.known_nodes()
                ),
            )
        })
    }

    /// The node a whole file belongs to (a GPS track, a CARMEN log), named after the file.
    pub fn file_node(&mut self, file: &str, name: &str, lrs: bool) -> Result<NodeId, FormatError> {
        if let Some(id) = self.drill.node_id(name) {
            if let Some(n) = self.drill.nodes.get_mut(usize::from(id))
                && lrs
                && !n.lrs
            {
                n.lrs = true;
                self.warnings.push(format!(
                    "{file}: node \"{name}\" was declared without a laser scanner but this file has scans: it now counts as a scanner node"
                ));
            }
            return Ok(id);
        }
        if self.nodes == NodeMode::Declared {
            return Err(FormatError::file(
                file,
                ErrorKind::UnknownNode,
                format!(
                    "unknown node \"{}\" (taken from the file name; drill.json declares {}): add it to \"nodes\" or rename the file",
                    super::text::excerpt(name),
                    self.known_nodes()
                ),
            ));
        }
        super::manifest::check_node_id(name).map_err(|why| {
            FormatError::file(
                file,
                ErrorKind::BadValue,
                format!("the file's name gives its node: {why}; rename the file (as n01.gpx, n01.clf…)"),
            )
        })?;
        let id = NodeId::try_from(self.drill.nodes.len())
            .map_err(|_| FormatError::file(file, ErrorKind::BadValue, format!("more than {} nodes", NodeId::MAX)))?;
        if self.nodes == NodeMode::Adding {
            self.warnings.push(format!("{file}: new node \"{name}\" added to the drill"));
        }
        self.drill.nodes.push(NodeInfo { name: name.to_string(), lrs });
        Ok(id)
    }

    pub fn add_truth(&mut self, t: Truth) {
        let truth = self.drill.truth.get_or_insert_with(Truth::default);
        truth.obstacles.extend(t.obstacles);
        truth.paths.extend(t.paths);
        self.truth_read = true;
    }

    /// Settles the start time and the frame origin, projects the latitude/longitude fixes and
    /// checks the result.
    pub fn finish(mut self, file_for_errors: &str) -> Result<Loaded, FormatError> {
        self.resolve_geo();
        if let Some(name) = &self.truth_name
            && !self.truth_read
        {
            self.warnings.push(format!("drill.json names the truth file \"{name}\" but it is not among the files"));
        }
        self.drill.sort();
        validate_drill(file_for_errors, &self.drill)?;
        self.warnings.extend(before_start_warnings(&self.drill));
        if let Some(w) = long_gap_warning(&self.drill) {
            self.warnings.push(w);
        }
        Ok(Loaded { drill: self.drill, warnings: self.warnings })
    }

    fn resolve_geo(&mut self) {
        let geo = std::mem::take(&mut self.geo);
        if geo.is_empty() {
            return;
        }
        let first_utc = geo
            .iter()
            .filter_map(|g| match g.time {
                GeoTime::Utc(t) => Some((t, g)),
                GeoTime::SinceStart(_) => None,
            })
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if self.drill.config.start_unix_s.is_none()
            && let Some((t, g)) = first_utc
        {
            let why = if self.has_manifest { "drill.json has no \"start\"" } else { "no drill.json" };
            self.warnings.push(format!(
                "{}: {why}, so t = 0 is the first GPS fix ({}); other logs may not line up in time",
                g.file,
                rfc3339::format(t)
            ));
            self.drill.config.start_unix_s = Some(t);
        }
        let start = self.drill.config.start_unix_s.unwrap_or(0.0);
        let t_of = |g: &GeoFix| match g.time {
            GeoTime::SinceStart(t) => t,
            GeoTime::Utc(t) => t - start,
        };
        let (lat0, lon0) = match self.drill.config.frame {
            Frame::Wgs84 { lat_deg, lon_deg } => (lat_deg, lon_deg),
            Frame::Local => {
                let Some(g) = geo.iter().min_by(|a, b| t_of(a).total_cmp(&t_of(b))) else {
                    return;
                };
                let why = if self.has_manifest {
                    "drill.json's frame is \"local\" but this file has latitude/longitude"
                } else if self.nodes == NodeMode::Adding {
                    "the open drill's frame is local but this file has latitude/longitude"
                } else {
                    "no drill.json gives a wgs84 origin"
                };
                self.warnings.push(format!(
                    "{}: {why}, so its first fix ({:.6}°, {:.6}°) is the origin of the local frame",
                    g.file, g.lat_deg, g.lon_deg
                ));
                self.drill.config.frame = Frame::Wgs84 { lat_deg: g.lat_deg, lon_deg: g.lon_deg };
                (g.lat_deg, g.lon_deg)
            }
        };
        let frame = wgs84::LocalFrame::new(lat0, lon0);
        for g in &geo {
            self.drill.fixes.push(PositionFix {
                t_s: t_of(g),
                node: g.node,
                xy: Some(frame.local_from_wgs84(g.lat_deg, g.lon_deg)),
                indoor: g.indoor,
            });
        }
    }
}

fn finite2(p: [f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

/// A stretch of the drill without a single measurement that lasts this long, and more than
/// half the drill, is worth a warning.
const LONG_GAP_S: f64 = 3600.0;

/// The warning for the longest stretch without any fix, beacon or scan, when it is long (over
/// an hour and over half the drill). Its windows are all made, fused and kept like any others
/// (a stray fix three weeks off makes two million of them, 1.5 GB natively), and such a gap
/// is more often one log's wrong clock or date than a real pause.
pub(crate) fn long_gap_warning(d: &Drill) -> Option<String> {
    let mut t: Vec<f64> = (d.fixes.iter().map(|f| f.t_s))
        .chain(d.beacons.iter().map(|b| b.t_s()))
        .chain(d.scans.iter().map(|s| s.t_s))
        // Before the start there are no windows (those are said by `before_start_warnings`).
        .filter(|t| t.is_finite() && *t >= 0.0)
        .collect();
    t.sort_by(f64::total_cmp);
    let span = t.last()? - t.first()?;
    let (a, b) = t.windows(2).map(|w| (w[0], w[1])).max_by(|x, y| (x.1 - x.0).total_cmp(&(y.1 - y.0)))?;
    let gap = b - a;
    if gap < LONG_GAP_S || gap < 0.5 * span {
        return None;
    }
    let long = span_text(gap);
    // Window k holds [k·w, (k + 1)·w): those after a's and before b's hold nothing.
    let w = d.config.window_s;
    let windows = ((b / w).floor() - (a / w).floor() - 1.0).max(0.0);
    let name = if d.config.name.is_empty() { "drill" } else { d.config.name.as_str() };
    Some(format!(
        "{name}: nothing was logged from t = {} s to t = {} s ({long}, most of the drill), yet each of the {} windows between is fused and kept: is the clock or the date of one log wrong?",
        Num(a),
        Num(b),
        Num(windows)
    ))
}

/// A span of time of a minute or more in minutes, hours or days ("5.0 min", "2.0 h", "23.1
/// days"; "1.2e303 days" for a clock that is nowhere near right).
fn span_text(s: f64) -> String {
    if s >= 86_400.0 {
        format!("{:.1} days", Num(s / 86_400.0))
    } else if s >= 3600.0 {
        format!("{:.1} h", Num(s / 3600.0))
    } else {
        format!("{:.1} min", Num(s / 60.0))
    }
}

/// How far before the drill's start a node's log must begin to be warned about: a receiver
/// switched on a little early, or a CARMEN log's clock stepping back a second, is not a wrong
/// clock.
const EARLY_S: f64 = 60.0;

/// One warning for each node whose log begins more than [`EARLY_S`] before the drill's start:
/// what lies before t = 0 is in no window (fixes there only steer the track into window 0),
/// and such times are more often a log's wrong clock or date, or a wrong "start", than data
/// meant to be left out. Fixes, scans and the beacons a node sent are counted apart (a
/// CARMEN scan is both a fix and a scan).
pub(crate) fn before_start_warnings(d: &Drill) -> Vec<String> {
    // Per node: fixes, scans and beacons before t = 0, and the earliest time.
    let mut early = vec![([0usize; 3], 0f64); d.nodes.len()];
    let mut note = |node: NodeId, kind: usize, t: f64| {
        if t < 0.0
            && let Some((counts, first)) = early.get_mut(usize::from(node))
        {
            counts[kind] += 1;
            *first = first.min(t);
        }
    };
    d.fixes.iter().for_each(|f| note(f.node, 0, f.t_s));
    d.scans.iter().for_each(|s| note(s.node, 1, s.t_s));
    d.beacons.iter().for_each(|b| note(b.sender, 2, b.t_s()));
    let counted = |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    early
        .iter()
        .zip(&d.nodes)
        .filter(|((_, first), _)| *first < -EARLY_S)
        .map(|(&(counts, first), node)| {
            let names = [("position fix", "position fixes"), ("scan", "scans"), ("beacon", "beacons")];
            let parts: Vec<String> =
                counts.iter().zip(names).filter(|(n, _)| **n > 0).map(|(&n, (one, many))| counted(n, one, many)).collect();
            let what = match parts.as_slice() {
                [.., last] if parts.len() > 1 => format!("{} and {last}", parts[..parts.len() - 1].join(", ")),
                _ => parts.concat(),
            };
            let verb = if counts.iter().sum::<usize>() == 1 { "lies" } else { "lie" };
            format!(
                "{}: {what} before the drill's start (from t = {} s, {} before it) {verb} in no window: is the clock or the date of its log wrong, or drill.json's \"start\"?",
                node.name,
                Num(first),
                span_text(-first)
            )
        })
        .collect()
}

/// The invariants the engine relies on: node ids in range, finite times, positions and
/// angles, a usable configuration. Readers of text formats guarantee these row by row; this
/// catches a damaged or hand-edited bundle before it reaches the engine.
pub(crate) fn validate_drill(file: &str, d: &Drill) -> Result<(), FormatError> {
    let bad = |what: String| Err(FormatError::file(file, ErrorKind::Corrupt, what));
    super::manifest::validate_config(file, &d.config)?;
    let n = d.nodes.len();
    if n > usize::from(NodeId::MAX) + 1 {
        return bad(format!("{n} nodes, more than {}", usize::from(NodeId::MAX) + 1));
    }
    let mut seen = std::collections::HashSet::with_capacity(n);
    for node in &d.nodes {
        super::manifest::check_node_id(&node.name).or_else(&bad)?;
        if !seen.insert(node.name.as_str()) {
            return bad(format!("node \"{}\" is listed twice", node.name));
        }
    }
    let node_ok = |id: NodeId| usize::from(id) < n;
    for (i, f) in d.fixes.iter().enumerate() {
        if !node_ok(f.node) || !f.t_s.is_finite() || f.xy.is_some_and(|p| !finite2(p)) {
            return bad(format!("position fix {i} has an unknown node or a non-finite value"));
        }
    }
    for (i, b) in d.beacons.iter().enumerate() {
        if !node_ok(b.sender) || b.receiver.is_some_and(|r| !node_ok(r)) {
            return bad(format!("beacon event {i} names an unknown node"));
        }
        // As beacons.csv refuses it: a link needs two nodes.
        if b.receiver == Some(b.sender) {
            return bad(format!("beacon event {i}: a node cannot receive its own beacon"));
        }
    }
    for (i, s) in d.scans.iter().enumerate() {
        let finite = s.t_s.is_finite()
            && s.yaw_rad.is_finite()
            && s.pitch_rad.is_finite()
            && s.roll_rad.is_finite()
            && s.angle_min_rad.is_finite()
            && s.angle_step_rad.is_finite()
            && s.ranges_m.all_finite()
            && s.xy.is_none_or(finite2);
        if !node_ok(s.node) || !finite {
            return bad(format!("scan {i} has an unknown node or a non-finite value"));
        }
    }
    if let Some(t) = &d.truth {
        let rings = t.obstacles.iter().flat_map(|p| std::iter::once(&p.exterior).chain(&p.holes));
        if !rings.chain(&t.paths).flatten().all(|&p| finite2(p)) {
            return bad("the truth has a non-finite coordinate".to_string());
        }
    }
    Ok(())
}
