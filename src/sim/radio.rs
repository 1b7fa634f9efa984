//! 2.4 GHz beacon propagation: which receivers decode each beacon (the neighbour measurement
//! of Section III-B).
//!
//! The paper runs QualNet with the Wireless InSite ray tracer and sets the transmit power so
//! that the range is 50 m. Here the link margin (received power minus receiver sensitivity) is
//!
//! ```text
//! m(d) = 10·n·log10(R / d) − Σ wall losses + X,   X ~ N(0, σ²) per beacon and receiver
//! ```
//!
//! with R the line-of-sight range (mean margin 0 at R, so the range is 50 m "on average" as the
//! paper's deterministic setting, and shadowing spreads the edge) and every crossing of an
//! outer wall, corridor wall or fence costing its loss. A blocked link also gets the path
//! around the one building corner that is visible from both ends and makes the shortest
//! detour: its distance loss over the detour plus the knife-edge loss J(ν) of ITU-R P.526
//! (ν = 2·√(Δ/λ), Δ the excess path length), added to the direct path as incoherent power.
//! A beacon is decoded when the margin is positive. Shadowing produces failures in the open
//! inside R; short links through thin buildings and links that just graze a corner produce
//! successes through obstacles. Not modelled: reflections, collisions and carrier sense.

use super::SimError;
use super::geometry::{Crossings, Stamps, WallGrid, Xy, dist};
use super::scenario::RadioSpec;
use super::scenario::field;
use crate::drill::{BeaconEvent, NodeId};
use crate::formats::capacity;
use crate::num::Num;

/// The propagation of one link, without the random shadowing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkBudget {
    pub distance_m: f64,
    /// Walls on the straight line and their total loss.
    pub walls: Crossings,
    /// Length and knife-edge loss of the best path around one corner, if the straight line
    /// is blocked and such a path exists.
    pub detour: Option<(f64, f64)>,
    /// Mean margin over the decoding threshold.
    pub margin_db: f64,
    /// Chance that one beacon is decoded (the margin exceeds the shadowing draw).
    pub p_receive: f64,
}

#[derive(Debug)]
pub(crate) struct RadioModel {
    range_m: f64,
    exponent: f64,
    pub sigma_db: f64,
    wavelength_m: f64,
    diffraction: bool,
    /// Points 5 cm off the convex corners of the solid, on the free side.
    corners: Vec<Xy>,
}

/// Links whose mean margin is below −6σ are decoded with a chance under 1e-9.
const HOPELESS_SIGMAS: f64 = 6.0;

impl RadioModel {
    pub fn new(spec: &RadioSpec, corners: Vec<Xy>) -> RadioModel {
        RadioModel {
            range_m: spec.los_range_m,
            exponent: spec.path_loss_exponent,
            sigma_db: spec.shadowing_sigma_db,
            wavelength_m: 0.299_792_458 / spec.frequency_ghz,
            diffraction: spec.diffraction,
            corners,
        }
    }

    /// Margin of a clear path of this length (distances under 1 m count as 1 m, the near
    /// field of the antennas).
    pub fn los_margin_db(&self, d_m: f64) -> f64 {
        10.0 * self.exponent * libm::log10(self.range_m / d_m.max(1.0))
    }

    fn floor_db(&self) -> f64 {
        -HOPELESS_SIGMAS * self.sigma_db.max(1e-3)
    }

    pub fn link(
        &self,
        grid: &WallGrid,
        a: Xy,
        b: Xy,
        stamps: &mut Stamps,
        seen_from_a: &mut CornerCache,
    ) -> LinkBudget {
        let distance_m = dist(a, b);
        let los = self.los_margin_db(distance_m);
        let mut out =
            LinkBudget { distance_m, walls: Crossings::default(), detour: None, margin_db: los, p_receive: 0.0 };
        if los < self.floor_db() {
            out.p_receive = self.p_receive(los);
            return out;
        }
        out.walls = grid.crossings(a, b, stamps);
        if out.walls.count == 0 {
            out.p_receive = self.p_receive(los);
            return out;
        }
        let direct = los - out.walls.loss_db;
        let mut margin = direct;
        if self.diffraction
            && let Some((len, loss)) = self.detour(grid, a, b, distance_m, seen_from_a)
        {
            out.detour = Some((len, loss));
            let around = self.los_margin_db(len) - loss;
            margin = 10.0 * libm::log10(libm::pow(10.0, direct / 10.0) + libm::pow(10.0, around / 10.0));
        }
        out.margin_db = margin;
        out.p_receive = self.p_receive(margin);
        out
    }

    /// The shortest path a → corner → b with both legs clear, as (length, knife-edge loss).
    fn detour(&self, grid: &WallGrid, a: Xy, b: Xy, d: f64, seen_from_a: &mut CornerCache) -> Option<(f64, f64)> {
        seen_from_a.reset_if_moved(a, self.corners.len());
        // J(ν) ≥ 6 dB for a blocked path, so corners whose detour alone is hopeless are skipped.
        let floor = self.floor_db() + 6.0;
        let mut candidates: Vec<(f64, usize)> = self
            .corners
            .iter()
            .enumerate()
            .map(|(i, &c)| (dist(a, c) + dist(c, b), i))
            .filter(|&(len, _)| self.los_margin_db(len) > floor)
            .collect();
        candidates.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        for (len, i) in candidates {
            let c = self.corners[i];
            if seen_from_a.visible(i, || grid.clear(a, c)) && grid.clear(c, b) {
                let excess_m = (len - d).max(0.0);
                let nu = 2.0 * (excess_m / self.wavelength_m).sqrt();
                return Some((len, knife_edge_loss_db(nu)));
            }
        }
        None
    }

    pub fn corners(&self) -> &[Xy] {
        &self.corners
    }

    pub fn p_receive(&self, margin_db: f64) -> f64 {
        if self.sigma_db <= 0.0 {
            return if margin_db > 0.0 { 1.0 } else { 0.0 };
        }
        0.5 * libm::erfc(-margin_db / (self.sigma_db * std::f64::consts::SQRT_2))
    }
}

/// The beacon log: every node transmits every `beacon_interval_s` from a random phase; each
/// other node decodes a beacon when the link margin plus a shadowing draw is positive. Rows
/// are sorted by time, a transmission before its receptions. A log that would pass what a
/// drill holds ([`capacity::MAX_BEACON_EVENTS`]) is refused as soon as it does.
pub(crate) fn beacons(
    site: &super::Site,
    spec: &RadioSpec,
    tracks: &[super::Track],
    duration_s: f64,
    rngs: &mut [crate::rng::Rng],
) -> Result<Vec<BeaconEvent>, SimError> {
    let mut slots: Vec<(i64, usize, u32)> = Vec::new();
    for (i, rng) in rngs.iter_mut().enumerate() {
        let phase_s = rng.uniform() * spec.beacon_interval_s;
        let mut seq = 0u32;
        loop {
            let t_s = phase_s + seq as f64 * spec.beacon_interval_s;
            if t_s > duration_s || seq == u32::MAX {
                break;
            }
            slots.push(((t_s * 1000.0).round() as i64, i, seq));
            seq += 1;
        }
    }
    slots.sort_unstable();
    let model = &site.radio;
    let mut stamps = Stamps::default();
    let mut cache = CornerCache::default();
    let mut out = Vec::with_capacity((slots.len() * 4).min(capacity::MAX_BEACON_EVENTS + 1));
    let mut here = vec![[0.0; 2]; tracks.len()];
    for (t_ms, i, seq) in slots {
        let t_s = t_ms as f64 / 1000.0;
        for (p, track) in here.iter_mut().zip(tracks) {
            *p = track.position_at(t_s);
        }
        out.push(BeaconEvent { t_ms, sender: i as NodeId, seq, receiver: None });
        for j in 0..tracks.len() {
            if j == i {
                continue;
            }
            // One draw per receiver whatever the geometry, so the stream does not depend on it.
            let shadow_db = model.sigma_db * rngs[i].normal();
            let link = model.link(&site.grid, here[i], here[j], &mut stamps, &mut cache);
            if link.margin_db + shadow_db > 0.0 {
                out.push(BeaconEvent { t_ms, sender: i as NodeId, seq, receiver: Some(j as NodeId) });
            }
        }
        if out.len() > capacity::MAX_BEACON_EVENTS {
            return Err(field(
                "team.nodes",
                &format!(
                    "{} nodes hear each other more than the {} beacon events a drill holds by t = {} s: \
                     fewer nodes, a shorter duration_s or a longer radio.beacon_interval_s",
                    tracks.len(),
                    capacity::MAX_BEACON_EVENTS,
                    Num(t_s)
                ),
            ));
        }
    }
    Ok(out)
}

/// ITU-R P.526 approximation of the single knife-edge loss, in dB.
pub(crate) fn knife_edge_loss_db(nu: f64) -> f64 {
    if nu <= -0.78 {
        return 0.0;
    }
    let v = nu - 0.1;
    6.9 + 20.0 * libm::log10((v * v + 1.0).sqrt() + v)
}

/// Which corners the transmitter sees, worked out once per transmitter position.
#[derive(Debug, Default)]
pub(crate) struct CornerCache {
    at: Option<Xy>,
    /// 0 unknown, 1 visible, 2 hidden.
    state: Vec<u8>,
}

impl CornerCache {
    fn reset_if_moved(&mut self, a: Xy, n: usize) {
        if self.at != Some(a) || self.state.len() != n {
            self.at = Some(a);
            self.state.clear();
            self.state.resize(n, 0);
        }
    }

    fn visible(&mut self, i: usize, test: impl FnOnce() -> bool) -> bool {
        if self.state[i] == 0 {
            self.state[i] = if test() { 1 } else { 2 };
        }
        self.state[i] == 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knife_edge_reference_values() {
        // The exact Fresnel knife-edge loss is 6.02 dB at grazing incidence (ν = 0), 13.9 dB
        // at ν = 1 and 19.0 dB at ν = 2 (Lee, Mobile Communications Engineering); the P.526
        // approximation is within 0.1 dB of these.
        assert!((knife_edge_loss_db(0.0) - 6.02).abs() < 0.1);
        assert!((knife_edge_loss_db(1.0) - 13.9).abs() < 0.1);
        assert!((knife_edge_loss_db(2.0) - 19.0).abs() < 0.1);
        assert_eq!(knife_edge_loss_db(-1.0), 0.0);
    }

    #[test]
    fn the_line_of_sight_range_is_where_half_the_beacons_arrive() {
        let m = RadioModel::new(&RadioSpec::default(), Vec::new());
        // By construction the mean margin is 0 dB at R = 50 m (p = 0.5) and each halving of
        // the distance adds 10·n·log10(2) = 8.1 dB for n = 2.7.
        assert!(m.los_margin_db(50.0).abs() < 1e-12);
        assert!((m.p_receive(m.los_margin_db(50.0)) - 0.5).abs() < 1e-12);
        assert!((m.los_margin_db(25.0) - 27.0 * 2f64.log10()).abs() < 1e-9);
    }
}
