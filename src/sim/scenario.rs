//! The scenario file: the field, the team and the sensor, radio and map settings of one
//! simulated drill, as JSON (see `docs/scenarios.md`).
//!
//! It describes what Section V-A of the paper sets up in QualNet: a field of buildings and
//! paths (Fig. 8), N nodes of which N_L carry an LRS, the random or emergency mobility (V-B-5),
//! GPS, PDR, LRS and 2.4 GHz beacons, and the map parameters that go into the drill's
//! configuration. Every section but the field, the paths and the team has defaults that follow
//! the paper, so a scenario file states only what differs.

use serde::{Deserialize, Serialize};

use super::SimError;
use crate::drill::Bounds;
use crate::formats::capacity;
use crate::num::Num;

/// A whole simulated drill.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// The field, which is also the drill's mapped area.
    pub bounds: Bounds,
    /// Simulated time from t = 0.
    pub duration_s: f64,
    /// Wall-clock time of t = 0, RFC 3339 (`2013-11-20T10:00:00+09:00`).
    #[serde(default = "default_start")]
    pub start: String,
    #[serde(default)]
    pub buildings: Vec<Building>,
    /// Regions that cannot be entered but are not buildings (fences, walls, ponds).
    #[serde(default)]
    pub obstacles: Vec<ObstacleRegion>,
    pub paths: PathSpec,
    pub team: TeamSpec,
    #[serde(default)]
    pub sensors: SensorSpec,
    #[serde(default)]
    pub radio: RadioSpec,
    #[serde(default)]
    pub map: MapSpec,
}

fn default_start() -> String {
    "2013-11-20T10:00:00+09:00".to_string()
}

/// A building: solid except for its corridors. Where a corridor's edge lies on the outline, or
/// on another corridor's edge, the wall is open there (a door or a junction).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Building {
    pub name: String,
    /// The footprint, one ring of (x, y) in metres, either orientation, not closed.
    pub outline: Vec<[f64; 2]>,
    /// Walkable indoor space, rings strictly inside the outline except at doors.
    #[serde(default)]
    pub corridors: Vec<Vec<[f64; 2]>>,
    /// Radio loss of one crossing of the outer wall.
    #[serde(default = "default_outer_wall_loss_db")]
    pub wall_loss_db: f64,
    /// Radio loss of one crossing of a corridor wall.
    #[serde(default = "default_inner_wall_loss_db")]
    pub inner_wall_loss_db: f64,
}

fn default_outer_wall_loss_db() -> f64 {
    8.0
}

fn default_inner_wall_loss_db() -> f64 {
    4.0
}

/// A region that cannot be entered; its outline is a wall for the scanners and the radio.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleRegion {
    pub name: String,
    pub outline: Vec<[f64; 2]>,
    #[serde(default = "default_region_wall_loss_db")]
    pub wall_loss_db: f64,
}

fn default_region_wall_loss_db() -> f64 {
    3.0
}

/// The path graph: where responders walk (the lines of Fig. 8 and Fig. 15).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    pub vertices: Vec<VertexSpec>,
    /// Chains of vertex ids; each consecutive pair is one straight edge. An edge is indoor when
    /// part of it lies inside a building outline.
    pub edges: Vec<Vec<String>>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VertexSpec {
    pub id: String,
    pub xy: [f64; 2],
}

/// Who may walk indoor edges.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IndoorAccess {
    /// Only LRS nodes, which have PDR (the others would be position-blind indoors).
    #[default]
    Lrs,
    All,
    None,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamSpec {
    /// N.
    pub nodes: usize,
    /// N_L: the first N_L nodes (random mobility) carry an LRS; see [`LrsOn`] for the emergency
    /// mobility.
    pub lrs_nodes: usize,
    #[serde(default)]
    pub indoor_access: IndoorAccess,
    /// Walking speed, drawn per edge (Section V-A: N(1.5, 0.01) m/s).
    #[serde(default = "default_speed_mean_mps")]
    pub speed_mean_mps: f64,
    #[serde(default = "default_speed_std_mps")]
    pub speed_std_mps: f64,
    #[serde(default)]
    pub mobility: Mobility,
}

fn default_speed_mean_mps() -> f64 {
    1.5
}

fn default_speed_std_mps() -> f64 {
    0.01
}

/// The mobility model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum Mobility {
    /// Random start on the paths, random choice at each intersection (Section V-A). (A struct
    /// variant without fields, so that a field given with it is refused like any unknown one.)
    Random {},
    /// Exploration and conveyance nodes around a relief place (Section V-B-5).
    Emergency {
        /// Vertex id of the relief place.
        relief: String,
        /// Nodes that walk every path, then again (n01 onwards).
        exploration: usize,
        /// Nodes that commute between the relief place and random intersections (after the
        /// exploration nodes).
        conveyance: usize,
        #[serde(default)]
        lrs_on: LrsOn,
        /// Time spent at each end of a conveyance trip.
        #[serde(default)]
        dwell_s: f64,
    },
}

impl Default for Mobility {
    fn default() -> Self {
        Mobility::Random {}
    }
}

/// Which emergency nodes get the N_L scanners first (Fig. 14 compares both).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LrsOn {
    #[default]
    Exploration,
    Conveyance,
}

#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorSpec {
    pub gps: GpsSpec,
    pub pdr: PdrSpec,
    pub lrs: LrsSpec,
}

/// GPS outdoors: per-axis error, a first-order Gauss-Markov part plus white noise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GpsSpec {
    /// Position fixes per second (PDR fixes use the same clock).
    pub rate_hz: f64,
    /// Stationary standard deviation of the error along each axis (the paper's 5 m).
    pub sigma_m: f64,
    /// Share of the variance in the slowly varying part (0: white noise as in the paper).
    pub correlated_fraction: f64,
    /// Correlation time of the slowly varying part.
    pub correlation_s: f64,
}

impl Default for GpsSpec {
    fn default() -> Self {
        GpsSpec { rate_hz: 1.0, sigma_m: 5.0, correlated_fraction: 0.0, correlation_s: 30.0 }
    }
}

/// PDR indoors (LRS nodes only), after correction by matching with the LRS logs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PdrSpec {
    /// Time-averaged standard deviation of the error along each axis (Section VI-A: 0.2 m).
    pub sigma_m: f64,
    /// Share of the variance in the drift that grows from each reset (building entry, vertex).
    pub drift_fraction: f64,
}

impl Default for PdrSpec {
    fn default() -> Self {
        PdrSpec { sigma_m: 0.2, drift_fraction: 0.5 }
    }
}

/// The laser range scanner (defaults: Hokuyo UTM-30LX at chest height).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LrsSpec {
    pub rate_hz: f64,
    pub fov_deg: f64,
    pub step_deg: f64,
    pub reach_m: f64,
    pub range_sigma_m: f64,
    pub height_m: f64,
    /// Body sway: the scanner's true yaw around the walking direction.
    pub yaw_sway_deg: f64,
    /// Error of the logged yaw (the orientation sensor).
    pub yaw_error_deg: f64,
    /// Wobble of pitch and roll in ordinary scans.
    pub tilt_sigma_deg: f64,
    /// Chance that a scan is pitched down far enough to hit the ground (Fig. 2(b)).
    pub tilt_probability: f64,
    pub tilt_min_deg: f64,
    pub tilt_max_deg: f64,
}

impl Default for LrsSpec {
    fn default() -> Self {
        LrsSpec {
            rate_hz: 1.0,
            fov_deg: 270.0,
            step_deg: 0.25,
            reach_m: 30.0,
            range_sigma_m: 0.01,
            height_m: 1.2,
            yaw_sway_deg: 2.0,
            yaw_error_deg: 1.0,
            tilt_sigma_deg: 1.0,
            tilt_probability: 0.02,
            tilt_min_deg: 15.0,
            tilt_max_deg: 30.0,
        }
    }
}

/// The beacon radio and its propagation model (see `docs/scenarios.md`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RadioSpec {
    pub beacon_interval_s: f64,
    pub frequency_ghz: f64,
    /// Line-of-sight distance at which the mean margin is zero (the paper's 50 m).
    pub los_range_m: f64,
    pub path_loss_exponent: f64,
    /// Log-normal shadowing, drawn per beacon and receiver.
    pub shadowing_sigma_db: f64,
    /// Add the knife-edge path around one building corner to blocked links.
    pub diffraction: bool,
}

impl Default for RadioSpec {
    fn default() -> Self {
        RadioSpec {
            beacon_interval_s: 1.0,
            frequency_ghz: 2.4,
            los_range_m: 50.0,
            path_loss_exponent: 2.7,
            shadowing_sigma_db: 3.0,
            diffraction: true,
        }
    }
}

/// Map parameters written into the drill's configuration (Section V-A).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapSpec {
    pub window_s: f64,
    pub radio_range_m: f64,
    pub lrs_max_range_m: f64,
    pub lrs_max_tilt_deg: f64,
    /// σ_g of the likelihood kernel, not the GPS error.
    pub gps_sigma_m: f64,
    pub pdr_sigma_m: f64,
    pub cell_m: f64,
}

impl Default for MapSpec {
    fn default() -> Self {
        MapSpec {
            window_s: 1.0,
            radio_range_m: 50.0,
            lrs_max_range_m: 10.0,
            lrs_max_tilt_deg: 10.0,
            gps_sigma_m: 3f64.sqrt(),
            pdr_sigma_m: 0.2,
            cell_m: 1.0,
        }
    }
}

impl Scenario {
    /// Parses and validates a scenario file.
    pub fn from_json(text: &str) -> Result<Scenario, SimError> {
        let scenario: Scenario = serde_json::from_str(text).map_err(|e| {
            let full = e.to_string();
            // serde_json appends the position, which the error carries on its own.
            let message = match full.rfind(" at line ") {
                Some(i) => full[..i].to_string(),
                None => full,
            };
            SimError::Json { line: e.line(), column: e.column(), message }
        })?;
        scenario.validate()?;
        Ok(scenario)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks every number and count that does not need the geometry; [`super::Site::new`]
    /// checks the rest.
    pub fn validate(&self) -> Result<(), SimError> {
        let b = &self.bounds;
        for (v, f) in [(b.min_x, "min_x"), (b.min_y, "min_y"), (b.max_x, "max_x"), (b.max_y, "max_y")] {
            finite(v, &format!("bounds.{f}"))?;
        }
        ensure(b.max_x > b.min_x && b.max_y > b.min_y, "bounds", "max must exceed min on both axes")?;
        ensure(
            b.width_m() <= 20_000.0 && b.height_m() <= 20_000.0,
            "bounds",
            "the field may be at most 20 km on a side",
        )?;
        in_range(self.duration_s, 1e-3, 7.0 * 86_400.0, "duration_s")?;
        crate::formats::rfc3339::parse(&self.start)
            .map_err(|e| field("start", &format!("expected an RFC 3339 time such as 2026-11-03T09:00:00Z: {e}")))?;
        for (i, bld) in self.buildings.iter().enumerate() {
            in_range(bld.wall_loss_db, 0.0, 200.0, &format!("buildings[{i}].wall_loss_db"))?;
            in_range(bld.inner_wall_loss_db, 0.0, 200.0, &format!("buildings[{i}].inner_wall_loss_db"))?;
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            in_range(o.wall_loss_db, 0.0, 200.0, &format!("obstacles[{i}].wall_loss_db"))?;
        }
        ensure(!self.paths.vertices.is_empty(), "paths.vertices", "the path graph has no vertex")?;
        ensure(!self.paths.edges.is_empty(), "paths.edges", "the path graph has no edge")?;
        self.validate_team()?;
        let r = &self.radio;
        in_range(r.beacon_interval_s, 0.01, 3600.0, "radio.beacon_interval_s")?;
        in_range(r.frequency_ghz, 0.01, 100.0, "radio.frequency_ghz")?;
        in_range(r.los_range_m, 0.1, 100_000.0, "radio.los_range_m")?;
        in_range(r.path_loss_exponent, 1.0, 8.0, "radio.path_loss_exponent")?;
        in_range(r.shadowing_sigma_db, 0.0, 30.0, "radio.shadowing_sigma_db")?;
        self.validate_sensors()?;
        let m = &self.map;
        in_range(m.window_s, 1e-3, 3600.0, "map.window_s")?;
        in_range(m.radio_range_m, 1e-3, 100_000.0, "map.radio_range_m")?;
        in_range(m.lrs_max_range_m, 1e-3, 1000.0, "map.lrs_max_range_m")?;
        if m.lrs_max_range_m > self.sensors.lrs.reach_m {
            let why = format!(
                "R_L {} m is beyond the scanner's reach, sensors.lrs.reach_m {} m",
                m.lrs_max_range_m, self.sensors.lrs.reach_m
            );
            return Err(field("map.lrs_max_range_m", &why));
        }
        in_range(m.lrs_max_tilt_deg, 0.0, 90.0, "map.lrs_max_tilt_deg")?;
        in_range(m.gps_sigma_m, 1e-3, 1000.0, "map.gps_sigma_m")?;
        in_range(m.pdr_sigma_m, 1e-3, 1000.0, "map.pdr_sigma_m")?;
        in_range(m.cell_m, 0.01, 100.0, "map.cell_m")?;
        Ok(())
    }

    fn validate_team(&self) -> Result<(), SimError> {
        let t = &self.team;
        ensure(t.nodes >= 1, "team.nodes", "the team needs at least one node")?;
        ensure(t.nodes <= 999, "team.nodes", "at most 999 nodes")?;
        if t.lrs_nodes > t.nodes {
            return Err(field("team.lrs_nodes", &format!("{} LRS nodes but only {} nodes", t.lrs_nodes, t.nodes)));
        }
        in_range(t.speed_mean_mps, 0.05, 20.0, "team.speed_mean_mps")?;
        in_range(t.speed_std_mps, 0.0, t.speed_mean_mps, "team.speed_std_mps")?;
        if let Mobility::Emergency { exploration, conveyance, dwell_s, .. } = &t.mobility {
            if exploration.checked_add(*conveyance) != Some(t.nodes) {
                return Err(field(
                    "team.mobility",
                    &format!(
                        "{exploration} exploration + {conveyance} conveyance nodes, but team.nodes is {}",
                        t.nodes
                    ),
                ));
            }
            in_range(*dwell_s, 0.0, 86_400.0, "team.mobility.dwell_s")?;
        }
        Ok(())
    }

    fn validate_sensors(&self) -> Result<(), SimError> {
        let g = &self.sensors.gps;
        in_range(g.rate_hz, 1e-3, 100.0, "sensors.gps.rate_hz")?;
        in_range(g.sigma_m, 0.0, 1000.0, "sensors.gps.sigma_m")?;
        in_range(g.correlated_fraction, 0.0, 1.0, "sensors.gps.correlated_fraction")?;
        in_range(g.correlation_s, 1e-3, 1e6, "sensors.gps.correlation_s")?;
        let p = &self.sensors.pdr;
        in_range(p.sigma_m, 0.0, 1000.0, "sensors.pdr.sigma_m")?;
        in_range(p.drift_fraction, 0.0, 1.0, "sensors.pdr.drift_fraction")?;
        let l = &self.sensors.lrs;
        in_range(l.rate_hz, 1e-3, 200.0, "sensors.lrs.rate_hz")?;
        in_range(l.fov_deg, 1e-3, 360.0, "sensors.lrs.fov_deg")?;
        in_range(l.step_deg, 0.01, 90.0, "sensors.lrs.step_deg")?;
        in_range(l.reach_m, 0.01, 1000.0, "sensors.lrs.reach_m")?;
        in_range(l.range_sigma_m, 0.0, 10.0, "sensors.lrs.range_sigma_m")?;
        in_range(l.height_m, 0.01, 10.0, "sensors.lrs.height_m")?;
        in_range(l.yaw_sway_deg, 0.0, 90.0, "sensors.lrs.yaw_sway_deg")?;
        in_range(l.yaw_error_deg, 0.0, 90.0, "sensors.lrs.yaw_error_deg")?;
        in_range(l.tilt_sigma_deg, 0.0, 45.0, "sensors.lrs.tilt_sigma_deg")?;
        in_range(l.tilt_probability, 0.0, 1.0, "sensors.lrs.tilt_probability")?;
        in_range(l.tilt_min_deg, 0.01, 89.0, "sensors.lrs.tilt_min_deg")?;
        in_range(l.tilt_max_deg, l.tilt_min_deg, 89.0, "sensors.lrs.tilt_max_deg")?;
        // What the readers hold (formats::capacity), so that a drill is refused before it is
        // simulated rather than after: a fix per node and GPS tick, a transmission per node and
        // beacon interval, a scan per scanner and LRS tick. Receptions depend on the walks and
        // are counted as they are decided.
        let n = self.team.nodes as f64;
        let fixes = self.duration_s * g.rate_hz * n;
        if fixes > capacity::MAX_FIXES as f64 {
            return Err(field(
                "sensors.gps.rate_hz",
                &format!("{fixes:.0} position fixes, more than the {} a drill holds", capacity::MAX_FIXES),
            ));
        }
        let sent = self.duration_s / self.radio.beacon_interval_s * n;
        if sent > capacity::MAX_BEACON_EVENTS as f64 {
            return Err(field(
                "radio.beacon_interval_s",
                &format!(
                    "{sent:.0} beacon transmissions, more than the {} events a drill holds",
                    capacity::MAX_BEACON_EVENTS
                ),
            ));
        }
        // Each transmission is decided for every other node: minutes of work at this cap.
        let links = sent * (n - 1.0);
        if links > 2e9 {
            return Err(field(
                "radio.beacon_interval_s",
                &format!("{links:.0} beacon receptions to decide (limit 2 billion)"),
            ));
        }
        // The drill holds every beam in memory: refuse what would not fit rather than abort.
        let scans = self.duration_s * l.rate_hz * self.team.lrs_nodes as f64;
        if scans > capacity::MAX_SCANS as f64 {
            return Err(field(
                "sensors.lrs.rate_hz",
                &format!("{scans:.0} scans, more than the {} a drill holds", capacity::MAX_SCANS),
            ));
        }
        let bytes = scans * (self.beam_count() as f64 * 4.0 + 100.0);
        if bytes > 6e9 {
            return Err(field(
                "sensors.lrs.rate_hz",
                &format!("{scans:.0} scans would need {:.1} GB (limit 6 GB)", bytes / 1e9),
            ));
        }
        Ok(())
    }

    /// Beams per scan: the field of view divided into steps, both ends included when the step
    /// divides it (270° in 0.25° steps: 1081 beams), and never a beam beyond its end.
    pub fn beam_count(&self) -> usize {
        let l = &self.sensors.lrs;
        let n = (l.fov_deg / l.step_deg * (1.0 + 1e-12)).floor();
        if n.is_finite() && n >= 0.0 { n as usize + 1 } else { 1 }
    }

    /// `start` as seconds since the Unix epoch.
    pub fn start_unix_s(&self) -> Option<f64> {
        crate::formats::rfc3339::parse(&self.start).ok()
    }
}

pub(crate) fn field(name: &str, message: &str) -> SimError {
    SimError::Field { field: name.to_string(), message: message.to_string() }
}

pub(crate) fn ensure(ok: bool, name: &str, message: &str) -> Result<(), SimError> {
    if ok { Ok(()) } else { Err(field(name, message)) }
}

pub(crate) fn finite(v: f64, name: &str) -> Result<(), SimError> {
    ensure(v.is_finite(), name, &format!("expected a finite number, got {}", Num(v)))
}

pub(crate) fn in_range(v: f64, lo: f64, hi: f64, name: &str) -> Result<(), SimError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(field(name, &format!("expected a number in [{}, {}], got {}", Num(lo), Num(hi), Num(v))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_start_is_a_real_instant() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/field-a.json")).unwrap();
        let with_start = |start: &str| {
            let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
            v["start"] = serde_json::Value::String(start.to_string());
            Scenario::from_json(&v.to_string())
        };
        // Osaka is UTC+9: 2000-01-01T00:00:00Z, 946 684 800 s after the epoch.
        assert_eq!(with_start("2000-01-01T09:00:00+09:00").unwrap().start_unix_s(), Some(946_684_800.0));
        for bad in ["2013-02-30T10:00:00Z", "2013-11-20T10:00:00+99:00", "2000-13-01T00:00:00Z", "yesterday"] {
            let e = with_start(bad).unwrap_err().to_string();
            assert!(e.starts_with("scenario field `start`: expected an RFC 3339 time"), "{bad}: {e}");
        }
    }
}
