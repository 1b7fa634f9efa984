//! The path graph and the true walks of the nodes.
//!
//! Section V-A: nodes start at random points on the paths, walk at a speed drawn from
//! N(1.5, 0.01) m/s and choose their direction at random at each intersection. Section V-B-5:
//! exploration nodes start at the relief place and walk every path (here: a walk that takes an
//! unwalked edge at each vertex when there is one and otherwise the shortest way to the nearest
//! unwalked edge, starting over once all are walked); conveyance nodes commute along shortest
//! paths between the relief place and intersections drawn at random on every return.
//! Departures from the paper: the speed is drawn once per edge, and a node turns back only at a
//! dead end (the paper does not say whether a U-turn counts as a direction).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::geometry::{Xy, dist};
use crate::rng::Rng;

/// One straight edge of the path graph.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct GraphEdge {
    pub a: usize,
    pub b: usize,
    pub length_m: f64,
    /// Part of it lies inside a building.
    pub indoor: bool,
}

impl GraphEdge {
    pub fn other(&self, v: usize) -> usize {
        if v == self.a { self.b } else { self.a }
    }
}

#[derive(Clone, Debug)]
pub(crate) struct PathGraph {
    pub xy: Vec<Xy>,
    pub edges: Vec<GraphEdge>,
    /// Edge indices at each vertex, in file order.
    pub incident: Vec<Vec<usize>>,
}

impl PathGraph {
    pub fn new(xy: Vec<Xy>, edges: Vec<GraphEdge>) -> PathGraph {
        let mut incident = vec![Vec::new(); xy.len()];
        for (i, e) in edges.iter().enumerate() {
            incident[e.a].push(i);
            incident[e.b].push(i);
        }
        PathGraph { xy, edges, incident }
    }

    /// Shortest distances from `from` over the allowed edges, and the edge each vertex is
    /// reached by.
    fn dijkstra(&self, from: usize, allowed: &[bool]) -> (Vec<f64>, Vec<Option<usize>>) {
        let mut d = vec![f64::INFINITY; self.xy.len()];
        let mut via = vec![None; self.xy.len()];
        let mut heap = BinaryHeap::new();
        d[from] = 0.0;
        // Non-negative floats order like their bit patterns.
        heap.push(Reverse((0f64.to_bits(), from)));
        while let Some(Reverse((bits, v))) = heap.pop() {
            if f64::from_bits(bits) > d[v] {
                continue;
            }
            for &ei in &self.incident[v] {
                if !allowed[ei] {
                    continue;
                }
                let w = self.edges[ei].other(v);
                let nd = d[v] + self.edges[ei].length_m;
                if nd < d[w] {
                    d[w] = nd;
                    via[w] = Some(ei);
                    heap.push(Reverse((nd.to_bits(), w)));
                }
            }
        }
        (d, via)
    }

    /// The edges of a shortest path from `from` to `to`, in walking order.
    fn route(&self, via: &[Option<usize>], from: usize, to: usize) -> Vec<usize> {
        let mut path = Vec::new();
        let mut v = to;
        while v != from {
            let Some(ei) = via[v] else { return Vec::new() };
            path.push(ei);
            v = self.edges[ei].other(v);
        }
        path.reverse();
        path
    }
}

/// A point of a node's true walk; the node moves in a straight line at constant speed between
/// consecutive points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackPoint {
    pub t_s: f64,
    pub xy: [f64; 2],
    /// Index of the path vertex (in the scenario's `paths.vertices`) the node is at, if any.
    pub vertex: Option<usize>,
    /// Distance walked since t = 0.
    pub walked_m: f64,
}

/// The true walk of one node.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    pub points: Vec<TrackPoint>,
    /// Walking direction of each segment, carried over dwells.
    headings_rad: Vec<f64>,
    /// For each point, the index of the last point at a vertex up to it.
    last_vertex: Vec<Option<usize>>,
}

impl Track {
    fn new(points: Vec<TrackPoint>) -> Track {
        let mut headings_rad = Vec::with_capacity(points.len());
        let mut last = None;
        for w in points.windows(2) {
            let d = [w[1].xy[0] - w[0].xy[0], w[1].xy[1] - w[0].xy[1]];
            if d[0] != 0.0 || d[1] != 0.0 {
                last = Some(libm::atan2(d[1], d[0]));
            }
            headings_rad.push(last.unwrap_or(f64::NAN));
        }
        // A walk that starts with a dwell faces where it goes next.
        let first = headings_rad.iter().copied().find(|h| !h.is_nan()).unwrap_or(0.0);
        for h in &mut headings_rad {
            if h.is_nan() {
                *h = first;
            }
        }
        let mut last_vertex = Vec::with_capacity(points.len());
        let mut lv = None;
        for (i, p) in points.iter().enumerate() {
            if p.vertex.is_some() {
                lv = Some(i);
            }
            last_vertex.push(lv);
        }
        Track { points, headings_rad, last_vertex }
    }

    /// Index of the segment that holds `t_s` (clamped to the walk).
    fn segment(&self, t_s: f64) -> usize {
        let n = self.points.len();
        if n < 2 {
            return 0;
        }
        let i = self.points.partition_point(|p| p.t_s <= t_s);
        i.saturating_sub(1).min(n - 2)
    }

    pub fn position_at(&self, t_s: f64) -> [f64; 2] {
        self.sample(t_s).0
    }

    /// Walking direction, counter-clockwise from east.
    pub fn heading_at(&self, t_s: f64) -> f64 {
        self.headings_rad.get(self.segment(t_s)).copied().unwrap_or(0.0)
    }

    /// Position and distance walked at `t_s`.
    pub fn sample(&self, t_s: f64) -> ([f64; 2], f64) {
        let Some(first) = self.points.first() else {
            return ([0.0; 2], 0.0);
        };
        if self.points.len() < 2 || t_s <= first.t_s {
            return (first.xy, first.walked_m);
        }
        let i = self.segment(t_s);
        let (p, q) = (&self.points[i], &self.points[i + 1]);
        let span = q.t_s - p.t_s;
        let f = if span > 0.0 { ((t_s - p.t_s) / span).clamp(0.0, 1.0) } else { 1.0 };
        let xy = [p.xy[0] + f * (q.xy[0] - p.xy[0]), p.xy[1] + f * (q.xy[1] - p.xy[1])];
        (xy, p.walked_m + f * (q.walked_m - p.walked_m))
    }

    /// The last time at or before `t_s` the node stood on a vertex: (point index, walked_m).
    pub(crate) fn last_vertex_before(&self, t_s: f64) -> Option<(usize, f64)> {
        let n = self.points.partition_point(|p| p.t_s <= t_s);
        let i = self.last_vertex.get(n.checked_sub(1)?).copied().flatten()?;
        Some((i, self.points[i].walked_m))
    }
}

/// How one node walks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Role {
    Random,
    Explore { relief: usize },
    Convey { relief: usize, dwell_s: f64 },
}

/// Builds the walk of one node up to `until_s`.
pub(crate) fn walk(
    g: &PathGraph,
    allowed: &[bool],
    role: Role,
    speed: (f64, f64),
    until_s: f64,
    rng: &mut Rng,
) -> Track {
    let mut w = Walker { g, allowed, speed, rng, points: Vec::new(), t_s: 0.0, walked_m: 0.0, at: 0 };
    match role {
        Role::Random => w.random(until_s),
        Role::Explore { relief } => w.explore(relief, until_s),
        Role::Convey { relief, dwell_s } => w.convey(relief, dwell_s, until_s),
    }
    Track::new(w.points)
}

struct Walker<'a> {
    g: &'a PathGraph,
    allowed: &'a [bool],
    speed: (f64, f64),
    rng: &'a mut Rng,
    points: Vec<TrackPoint>,
    t_s: f64,
    walked_m: f64,
    at: usize,
}

/// Bounds the number of legs so that no input can make a walk loop forever.
const MAX_LEGS: usize = 10_000_000;

/// The most track points all the walks of a scenario may need (about 50 bytes each), checked
/// when the site is built, well below [`MAX_LEGS`] for any one node.
pub(crate) const MAX_TRACK_POINTS: usize = 20_000_000;

impl Walker<'_> {
    fn start_at(&mut self, v: usize) {
        self.at = v;
        self.points.push(TrackPoint { t_s: 0.0, xy: self.g.xy[v], vertex: Some(v), walked_m: 0.0 });
    }

    fn draw_speed(&mut self) -> f64 {
        let (mean, std) = self.speed;
        self.rng.gaussian(mean, std).max(0.1 * mean)
    }

    fn go(&mut self, ei: usize) {
        let e = &self.g.edges[ei];
        let to = e.other(self.at);
        let length_m = e.length_m;
        let v = self.draw_speed();
        self.t_s += length_m / v;
        self.walked_m += length_m;
        self.at = to;
        self.points.push(TrackPoint { t_s: self.t_s, xy: self.g.xy[to], vertex: Some(to), walked_m: self.walked_m });
    }

    fn dwell(&mut self, dwell_s: f64) {
        if dwell_s > 0.0 {
            self.t_s += dwell_s;
            let xy = self.g.xy[self.at];
            self.points.push(TrackPoint { t_s: self.t_s, xy, vertex: Some(self.at), walked_m: self.walked_m });
        }
    }

    fn random(&mut self, until_s: f64) {
        let total: f64 = self.g.edges.iter().zip(self.allowed).filter(|(_, a)| **a).map(|(e, _)| e.length_m).sum();
        // A length-weighted edge and a uniform point on it: uniform over the paths.
        let mut pick = self.rng.uniform() * total;
        let mut start = None;
        for (i, e) in self.g.edges.iter().enumerate() {
            if !self.allowed[i] {
                continue;
            }
            start = Some(i);
            if pick < e.length_m {
                break;
            }
            pick -= e.length_m;
        }
        let Some(ei) = start else { return };
        let e = &self.g.edges[ei];
        let f = self.rng.uniform();
        let (pa, pb) = (self.g.xy[e.a], self.g.xy[e.b]);
        let p = [pa[0] + f * (pb[0] - pa[0]), pa[1] + f * (pb[1] - pa[1])];
        let towards_b = self.rng.chance(0.5);
        let to = if towards_b { e.b } else { e.a };
        self.points.push(TrackPoint { t_s: 0.0, xy: p, vertex: None, walked_m: 0.0 });
        let d = dist(p, self.g.xy[to]);
        let v = self.draw_speed();
        self.t_s = d / v;
        self.walked_m = d;
        self.at = to;
        self.points.push(TrackPoint { t_s: self.t_s, xy: self.g.xy[to], vertex: Some(to), walked_m: d });
        let mut came_by = ei;
        let mut options = Vec::new();
        for _ in 0..MAX_LEGS {
            if self.t_s >= until_s {
                break;
            }
            options.clear();
            options.extend(self.g.incident[self.at].iter().copied().filter(|&i| self.allowed[i] && i != came_by));
            let next = if options.is_empty() { came_by } else { options[self.rng.below(options.len())] };
            self.go(next);
            came_by = next;
        }
    }

    fn explore(&mut self, relief: usize, until_s: f64) {
        self.start_at(relief);
        let n_allowed = self.allowed.iter().filter(|a| **a).count();
        let mut walked = vec![false; self.g.edges.len()];
        let mut left = n_allowed;
        let mut options = Vec::new();
        for _ in 0..MAX_LEGS {
            if self.t_s >= until_s || n_allowed == 0 {
                break;
            }
            if left == 0 {
                walked.iter_mut().for_each(|w| *w = false);
                left = n_allowed;
            }
            options.clear();
            options.extend(self.g.incident[self.at].iter().copied().filter(|&i| self.allowed[i] && !walked[i]));
            let legs = if options.is_empty() {
                let (d, via) = self.g.dijkstra(self.at, self.allowed);
                let has_new = |v: usize| self.g.incident[v].iter().any(|&i| self.allowed[i] && !walked[i]);
                let target =
                    (0..d.len()).filter(|&v| d[v].is_finite() && has_new(v)).min_by(|&a, &b| d[a].total_cmp(&d[b]));
                let Some(target) = target else { break };
                self.g.route(&via, self.at, target)
            } else {
                vec![options[self.rng.below(options.len())]]
            };
            if legs.is_empty() {
                break;
            }
            for ei in legs {
                if !walked[ei] {
                    walked[ei] = true;
                    left -= 1;
                }
                self.go(ei);
            }
        }
    }

    fn convey(&mut self, relief: usize, dwell_s: f64, until_s: f64) {
        self.start_at(relief);
        let (d, via) = self.g.dijkstra(relief, self.allowed);
        let degree = |v: usize| self.g.incident[v].iter().filter(|&&i| self.allowed[i]).count();
        let reachable: Vec<usize> = (0..d.len()).filter(|&v| v != relief && d[v].is_finite()).collect();
        let crossings: Vec<usize> = reachable.iter().copied().filter(|&v| degree(v) != 2).collect();
        let targets = if crossings.is_empty() { reachable } else { crossings };
        if targets.is_empty() {
            return;
        }
        for _ in 0..MAX_LEGS {
            if self.t_s >= until_s {
                break;
            }
            let target = targets[self.rng.below(targets.len())];
            let out = self.g.route(&via, relief, target);
            for &ei in &out {
                self.go(ei);
            }
            self.dwell(dwell_s);
            for &ei in out.iter().rev() {
                self.go(ei);
            }
            self.dwell(dwell_s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3 × 3 grid of 10 m blocks.
    fn grid_graph() -> PathGraph {
        let xy: Vec<Xy> = (0..16).map(|i| [(i % 4) as f64 * 10.0, (i / 4) as f64 * 10.0]).collect();
        let mut edges = Vec::new();
        for i in 0..16 {
            if i % 4 < 3 {
                edges.push(GraphEdge { a: i, b: i + 1, length_m: 10.0, indoor: false });
            }
            if i / 4 < 3 {
                edges.push(GraphEdge { a: i, b: i + 4, length_m: 10.0, indoor: false });
            }
        }
        PathGraph::new(xy, edges)
    }

    #[test]
    fn exploration_walks_every_edge_in_little_more_than_their_total_length() {
        // 24 edges of 10 m: a walk covering all of them needs at least 240 m; the grid has
        // 8 odd vertices, so a shortest covering walk repeats about 40 m. Allow 2× the minimum
        // (480 m, 320 s at 1.5 m/s) for the greedy walk.
        let g = grid_graph();
        let allowed = vec![true; g.edges.len()];
        let mut rng = Rng::new(3);
        let track = walk(&g, &allowed, Role::Explore { relief: 0 }, (1.5, 0.01), 320.0, &mut rng);
        let mut seen = vec![false; g.edges.len()];
        for w in track.points.windows(2) {
            if let (Some(a), Some(b)) = (w[0].vertex, w[1].vertex)
                && let Some(ei) = g.edges.iter().position(|e| (e.a, e.b) == (a, b) || (e.b, e.a) == (a, b))
            {
                seen[ei] = true;
            }
        }
        let covered = seen.iter().filter(|s| **s).count();
        assert_eq!(covered, 24, "walked {covered} of 24 edges in 320 s");
    }

    #[test]
    fn conveyance_returns_to_the_relief_place() {
        let g = grid_graph();
        let allowed = vec![true; g.edges.len()];
        let mut rng = Rng::new(5);
        let track = walk(&g, &allowed, Role::Convey { relief: 0, dwell_s: 5.0 }, (1.5, 0.01), 600.0, &mut rng);
        let returns = track.points.iter().filter(|p| p.vertex == Some(0)).count();
        // 600 s at 1.5 m/s is 900 m; a round trip to a random intersection of this grid is at
        // most 120 m, so there are at least 7 returns (each with a dwell point as well).
        assert!(returns >= 7, "{returns} visits to the relief place");
    }
}
