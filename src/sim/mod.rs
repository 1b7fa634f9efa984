//! The scenario simulator: a scenario file in, a [`Drill`] with its ground truth out.
//!
//! It stands in for the QualNet simulations of Section V (fields of Fig. 8, random and
//! emergency mobility, GPS with a 5 m error, 2.4 GHz beacons with a 50 m range, N_L of N nodes
//! carrying an LRS) and adds what Section VI needs: corridors walked indoors with PDR, scans
//! with range noise and occasional tilts. Each part lives in its own file: [`scenario`] (the
//! JSON format), `geometry` (walls and ray casting), `site` (the compiled field),
//! `mobility`, `sensors` and `radio`. Everything random draws from sub-streams of one seed
//! (one per node and sensor), so the same scenario and seed give the same drill, and changing
//! one sensor's settings does not change the draws of another.

mod geometry;
mod mobility;
mod radio;
pub mod scenario;
mod sensors;
mod site;

pub use geometry::Crossings;
pub use mobility::{Track, TrackPoint};
pub use radio::LinkBudget;
pub use scenario::{
    Building, GpsSpec, IndoorAccess, LrsOn, LrsSpec, MapSpec, Mobility, ObstacleRegion, PathSpec, PdrSpec, RadioSpec,
    Scenario, SensorSpec, TeamSpec, VertexSpec,
};
pub use site::Site;

use crate::drill::{Drill, DrillConfig, Frame, NodeId, NodeInfo};
use crate::rng::Rng;
use mobility::Role;
use sensors::Kit;

/// Why a scenario cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("scenario does not parse (line {line}, column {column}): {message}")]
    Json { line: usize, column: usize, message: String },
    #[error("scenario field `{field}`: {message}")]
    Field { field: String, message: String },
}

/// A simulated drill with the true walks behind it.
#[derive(Clone, Debug, PartialEq)]
pub struct SimRun {
    pub drill: Drill,
    /// One per node, in node order.
    pub tracks: Vec<Track>,
}

/// Simulates the scenario with this seed.
pub fn simulate(scenario: &Scenario, seed: u64) -> Result<Drill, SimError> {
    simulate_run(scenario, seed).map(|run| run.drill)
}

/// Sub-stream ids, one per part of the simulation.
mod stream {
    pub const MOBILITY: u64 = 1;
    pub const GPS: u64 = 2;
    pub const PDR: u64 = 3;
    pub const LRS: u64 = 4;
    pub const RADIO: u64 = 5;
}

/// Like [`simulate`], and also returns the true walks.
pub fn simulate_run(scenario: &Scenario, seed: u64) -> Result<SimRun, SimError> {
    let site = Site::new(scenario)?;
    let team = &scenario.team;
    let n = team.nodes;
    let (roles, kits) = plan_team(scenario, &site)?;
    let access: Vec<bool> = kits
        .iter()
        .map(|k| match team.indoor_access {
            IndoorAccess::Lrs => k.lrs,
            IndoorAccess::All => true,
            IndoorAccess::None => false,
        })
        .collect();
    check_access(scenario, &site, &roles, &access)?;

    let mut root = Rng::new(seed);
    let mut streams = |id: u64| {
        let mut part = root.fork(id);
        (0..n).map(|i| part.fork(i as u64)).collect::<Vec<Rng>>()
    };
    let mut mobility_rngs = streams(stream::MOBILITY);
    let mut gps_rngs = streams(stream::GPS);
    let mut pdr_rngs = streams(stream::PDR);
    let mut lrs_rngs = streams(stream::LRS);
    let mut radio_rngs = streams(stream::RADIO);

    let duration_s = scenario.duration_s;
    let outdoor_only: Vec<bool> = site.graph.edges.iter().map(|e| !e.indoor).collect();
    let everything = vec![true; site.graph.edges.len()];
    let speed = (team.speed_mean_mps, team.speed_std_mps);
    let tracks: Vec<Track> = (0..n)
        .map(|i| {
            let allowed = if access[i] { &everything } else { &outdoor_only };
            // One second past the end, so that positions at the last instants interpolate.
            mobility::walk(&site.graph, allowed, roles[i], speed, duration_s + 1.0, &mut mobility_rngs[i])
        })
        .collect();

    let fixes =
        sensors::position_fixes(&site, &scenario.sensors, &tracks, &kits, duration_s, &mut gps_rngs, &mut pdr_rngs);
    let mut scans = Vec::new();
    for (i, kit) in kits.iter().enumerate() {
        if kit.lrs {
            scans.extend(sensors::scans(
                &site,
                &scenario.sensors.lrs,
                &tracks[i],
                i as NodeId,
                duration_s,
                &mut lrs_rngs[i],
            ));
        }
    }
    scans.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let beacons = radio::beacons(&site, &scenario.radio, &tracks, duration_s, &mut radio_rngs)?;

    let m = &scenario.map;
    let config = DrillConfig {
        name: scenario.name.clone(),
        frame: Frame::Local,
        window_s: m.window_s,
        radio_range_m: m.radio_range_m,
        lrs_max_range_m: m.lrs_max_range_m,
        lrs_max_tilt_deg: m.lrs_max_tilt_deg,
        lrs_reach_m: scenario.sensors.lrs.reach_m,
        gps_sigma_m: m.gps_sigma_m,
        pdr_sigma_m: m.pdr_sigma_m,
        cell_m: m.cell_m,
        bounds: Some(scenario.bounds),
        start_unix_s: scenario.start_unix_s(),
    };
    let nodes = kits.iter().enumerate().map(|(i, k)| NodeInfo { name: node_name(i), lrs: k.lrs }).collect();
    let drill = Drill { config, nodes, fixes, beacons, scans, truth: Some(site.truth.clone()) };
    Ok(SimRun { drill, tracks })
}

/// `n01`, `n02`, … (three digits from the hundredth node on).
pub fn node_name(i: usize) -> String {
    format!("n{:02}", i + 1)
}

/// Each node's walk and kit. Random mobility: the first N_L nodes carry an LRS. Emergency:
/// the exploration nodes come first, then the conveyance nodes, and the scanners go to the
/// group named by `lrs_on` first.
fn plan_team(s: &Scenario, site: &Site) -> Result<(Vec<Role>, Vec<Kit>), SimError> {
    let t = &s.team;
    let n = t.nodes;
    match &t.mobility {
        Mobility::Random {} => Ok((vec![Role::Random; n], (0..n).map(|i| Kit { lrs: i < t.lrs_nodes }).collect())),
        Mobility::Emergency { relief, exploration, lrs_on, dwell_s, .. } => {
            let relief_v = s.paths.vertices.iter().position(|v| &v.id == relief).ok_or_else(|| {
                scenario::field("team.mobility.relief", &format!("no path vertex has the id '{relief}'"))
            })?;
            if site.graph.incident[relief_v].is_empty() {
                return Err(scenario::field("team.mobility.relief", "the relief place has no edge"));
            }
            let roles = (0..n)
                .map(|i| {
                    if i < *exploration {
                        Role::Explore { relief: relief_v }
                    } else {
                        Role::Convey { relief: relief_v, dwell_s: *dwell_s }
                    }
                })
                .collect();
            let order: Vec<usize> = match lrs_on {
                LrsOn::Exploration => (0..n).collect(),
                LrsOn::Conveyance => (*exploration..n).chain(0..*exploration).collect(),
            };
            let mut kits = vec![Kit { lrs: false }; n];
            for &i in order.iter().take(t.lrs_nodes) {
                kits[i].lrs = true;
            }
            Ok((roles, kits))
        }
    }
}

/// Nodes without indoor access need outdoor edges that hold together, and the relief place
/// must be on them.
fn check_access(s: &Scenario, site: &Site, roles: &[Role], access: &[bool]) -> Result<(), SimError> {
    if access.iter().all(|a| *a) {
        return Ok(());
    }
    let outdoor: Vec<bool> = site.graph.edges.iter().map(|e| !e.indoor).collect();
    let why = "nodes without indoor access (see team.indoor_access)";
    if !outdoor.iter().any(|o| *o) {
        return Err(scenario::field("paths.edges", &format!("every edge is indoor, leaving no path for {why}")));
    }
    let parts = site::components(&site.graph, &outdoor);
    if parts > 1 {
        return Err(scenario::field(
            "paths.edges",
            &format!("the outdoor edges fall into {parts} separate parts, which would trap {why}"),
        ));
    }
    for (role, a) in roles.iter().zip(access) {
        if let (Role::Explore { relief } | Role::Convey { relief, .. }, false) = (role, a)
            && !site.graph.incident[*relief].iter().any(|&e| outdoor[e])
        {
            let id = &s.paths.vertices[*relief].id;
            return Err(scenario::field("team.mobility.relief", &format!("'{id}' has no outdoor edge for {why}")));
        }
    }
    Ok(())
}
