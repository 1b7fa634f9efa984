//! The compiled field of a scenario: walls in a grid, building footprints, the path graph, the
//! radio model and the ground truth, with the checks that need the geometry.
//!
//! Obstacle area (Section V-A: "buildings and the regions that cannot be entered") is the
//! buildings minus their corridors plus the scenario's other obstacle regions; everything else
//! in the field, open ground between paths included, is movable, since responders can walk
//! there. The truth's paths are the path graph's edges joined into polylines between
//! intersections and dead ends.

use super::SimError;
use super::geometry::{
    Stamps, Wall, WallGrid, Xy, dist, on_ring, point_in_ring, points_along, ring_edges, ring_problem, segments_cross,
    walls_of_rings,
};
use super::mobility::{GraphEdge, PathGraph};
use super::radio::{CornerCache, LinkBudget, RadioModel};
use super::scenario::{Scenario, field};
use super::sensors::Beams;
use crate::drill::{Bounds, Polygon, Truth};
use crate::num::Num;

/// Side of the wall grid's cells: a few walls per cell in a built-up field, and few empty
/// cells for a ray to step through (1 m and 4 m cells were both slower for the DDA).
const GRID_CELL_M: f64 = 2.0;

/// A scenario's field, ready to cast beams and propagate beacons.
#[derive(Debug)]
pub struct Site {
    pub(crate) bounds: Bounds,
    pub(crate) grid: WallGrid,
    /// Building outlines with their bounding boxes.
    footprints: Vec<([f64; 4], Vec<Xy>)>,
    pub(crate) truth: Truth,
    pub(crate) graph: PathGraph,
    pub(crate) radio: RadioModel,
    pub(crate) beams: Beams,
}

impl Site {
    /// Validates the scenario and builds its field.
    pub fn new(s: &Scenario) -> Result<Site, SimError> {
        s.validate()?;
        let bounds = s.bounds;
        let inside = |p: Xy| bounds.contains(p[0], p[1]);
        let mut walls: Vec<Wall> = Vec::new();
        let mut footprints = Vec::new();
        let mut truth = Truth::default();
        for (i, b) in s.buildings.iter().enumerate() {
            let name = format!("buildings[{i}].outline");
            if let Some(m) = ring_problem(&b.outline) {
                return Err(field(&name, &m));
            }
            if let Some(j) = b.outline.iter().position(|&p| !inside(p)) {
                return Err(field(&format!("{name}[{j}]"), "lies outside the bounds"));
            }
            for (c, ring) in b.corridors.iter().enumerate() {
                let cname = format!("buildings[{i}].corridors[{c}]");
                if let Some(m) = ring_problem(ring) {
                    return Err(field(&cname, &m));
                }
                let on_outline = |p: Xy| on_ring(&b.outline, p, 1e-6);
                if let Some(j) = ring.iter().position(|&p| !point_in_ring(&b.outline, p) && !on_outline(p)) {
                    return Err(field(&format!("{cname}[{j}]"), &format!("lies outside building '{}'", b.name)));
                }
                // An edge leaves the building where it crosses the outline, and, through a notch
                // whose corner it only touches, at some point along it (looked at every 0.25 m).
                for (p, q) in ring_edges(ring) {
                    let crosses = ring_edges(&b.outline).any(|(a, o)| segments_cross(p, q, a, o));
                    let outside = points_along(p, q, 0.25).any(|x| !point_in_ring(&b.outline, x) && !on_outline(x));
                    if crosses || outside {
                        return Err(field(&cname, &format!("leaves building '{}'", b.name)));
                    }
                }
            }
            // Corridors may share a stretch of edge (a junction), not floor: walls would stand
            // inside walkable space.
            for (c, ring) in b.corridors.iter().enumerate() {
                for (d, other) in b.corridors.iter().enumerate().skip(c + 1) {
                    let crossing =
                        ring_edges(ring).any(|(p, q)| ring_edges(other).any(|(a, o)| segments_cross(p, q, a, o)));
                    let inside = |r: &[Xy], s: &[Xy]| s.iter().any(|&x| point_in_ring(r, x) && !on_ring(r, x, 1e-6));
                    // Rings equal or nested without a vertex strictly inside: their centroids.
                    let centre = |r: &[Xy]| {
                        let n = r.len() as f64;
                        [r.iter().map(|x| x[0]).sum::<f64>() / n, r.iter().map(|x| x[1]).sum::<f64>() / n]
                    };
                    let nested = point_in_ring(ring, centre(other)) && point_in_ring(other, centre(ring));
                    if crossing || inside(ring, other) || inside(other, ring) || nested {
                        return Err(field(
                            &format!("buildings[{i}].corridors[{d}]"),
                            &format!(
                                "overlaps corridors[{c}] of building '{}': draw them as one ring, or as rings that share an edge",
                                b.name
                            ),
                        ));
                    }
                }
            }
            let mut rings: Vec<(&[Xy], f64)> = vec![(&b.outline, b.wall_loss_db)];
            rings.extend(b.corridors.iter().map(|c| (c.as_slice(), b.inner_wall_loss_db)));
            walls.extend(walls_of_rings(&rings));
            footprints.push((bbox(&b.outline), b.outline.clone()));
            truth.obstacles.push(Polygon { exterior: b.outline.clone(), holes: b.corridors.clone() });
        }
        for (i, o) in s.obstacles.iter().enumerate() {
            let name = format!("obstacles[{i}].outline");
            if let Some(m) = ring_problem(&o.outline) {
                return Err(field(&name, &m));
            }
            if let Some(j) = o.outline.iter().position(|&p| !inside(p)) {
                return Err(field(&format!("{name}[{j}]"), "lies outside the bounds"));
            }
            walls.extend(walls_of_rings(&[(&o.outline, o.wall_loss_db)]));
            truth.obstacles.push(Polygon { exterior: o.outline.clone(), holes: Vec::new() });
        }
        // Coarser cells on very large fields keep the grid under 2000 × 2000 cells.
        let extent_m = bounds.width_m().max(bounds.height_m());
        let grid = WallGrid::new(walls, GRID_CELL_M.max(extent_m / 2000.0));
        let mut site = Site {
            bounds,
            grid,
            footprints,
            truth,
            graph: PathGraph::new(Vec::new(), Vec::new()),
            radio: RadioModel::new(&s.radio, Vec::new()),
            beams: Beams::new(&s.sensors.lrs, s.beam_count()),
        };
        site.graph = site.build_graph(s)?;
        site.truth.paths = polylines(&site.graph);
        let corners = site.corners();
        site.radio = RadioModel::new(&s.radio, corners);
        Ok(site)
    }

    fn build_graph(&self, s: &Scenario) -> Result<PathGraph, SimError> {
        let mut xy = Vec::new();
        let mut ids = std::collections::BTreeMap::new();
        for (i, v) in s.paths.vertices.iter().enumerate() {
            let name = format!("paths.vertices[{i}]");
            if !v.xy[0].is_finite() || !v.xy[1].is_finite() {
                return Err(field(&name, "coordinates must be finite"));
            }
            if !self.bounds.contains(v.xy[0], v.xy[1]) {
                return Err(field(&name, &format!("'{}' lies outside the bounds", v.id)));
            }
            if self.is_solid(v.xy) {
                return Err(field(&name, &format!("'{}' lies inside an obstacle", v.id)));
            }
            if ids.insert(v.id.clone(), i).is_some() {
                return Err(field(&name, &format!("the id '{}' is used twice", v.id)));
            }
            xy.push(v.xy);
        }
        let mut edges: Vec<GraphEdge> = Vec::new();
        let mut seen = std::collections::BTreeSet::new();
        for (c, chain) in s.paths.edges.iter().enumerate() {
            if chain.len() < 2 {
                return Err(field(&format!("paths.edges[{c}]"), "a chain needs at least two vertex ids"));
            }
            let mut prev: Option<usize> = None;
            for (k, id) in chain.iter().enumerate() {
                let name = format!("paths.edges[{c}][{k}]");
                let &v = ids.get(id).ok_or_else(|| field(&name, &format!("no vertex has the id '{id}'")))?;
                if let Some(u) = prev {
                    let length_m = dist(xy[u], xy[v]);
                    if length_m < 0.01 {
                        return Err(field(&name, &format!("the edge '{}'–'{id}' has no length", chain[k - 1])));
                    }
                    if !seen.insert((u.min(v), u.max(v))) {
                        return Err(field(&name, &format!("the edge '{}'–'{id}' is listed twice", chain[k - 1])));
                    }
                    if !self.grid.clear(xy[u], xy[v]) {
                        return Err(field(&name, &format!("the edge '{}'–'{id}' runs through a wall", chain[k - 1])));
                    }
                    let indoor = points_along(xy[u], xy[v], 0.25).any(|p| self.is_indoor(p));
                    edges.push(GraphEdge { a: u, b: v, length_m, indoor });
                }
                prev = Some(v);
            }
        }
        let g = PathGraph::new(xy, edges);
        if let Some(v) = g.incident.iter().position(|inc| inc.is_empty()) {
            return Err(field(&format!("paths.vertices[{v}]"), &format!("'{}' has no edge", s.paths.vertices[v].id)));
        }
        let all = vec![true; g.edges.len()];
        let parts = components(&g, &all);
        if parts > 1 {
            return Err(field("paths.edges", &format!("the path graph falls into {parts} separate parts")));
        }
        // Every edge walked is a point of a node's track: walking the shortest edge at a fast
        // pace (six standard deviations above the mean) for the whole drill must stay within
        // the walk's bound of legs, or a node would stop on the way.
        let shortest = g.edges.iter().map(|e| e.length_m).fold(f64::INFINITY, f64::min);
        let t = &s.team;
        let legs = s.duration_s * (t.speed_mean_mps + 6.0 * t.speed_std_mps) / shortest;
        if legs * t.nodes as f64 > super::mobility::MAX_TRACK_POINTS as f64 {
            return Err(field(
                "paths.edges",
                &format!(
                    "edges as short as {} m walked by {} nodes for {} s make up to {legs:.0} legs each, more than \
                     the walks hold ({} in all): lengthen the shortest edges or shorten duration_s",
                    Num(shortest),
                    t.nodes,
                    Num(s.duration_s),
                    super::mobility::MAX_TRACK_POINTS
                ),
            ));
        }
        Ok(g)
    }

    /// Points just off every convex corner of the solid (building and region corners, door
    /// jambs, corridor corners), on the free side, where a diffracted path bends.
    fn corners(&self) -> Vec<Xy> {
        let mut ends: Vec<Xy> = self.grid.walls.iter().flat_map(|w| [w.a, w.b]).collect();
        ends.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        ends.dedup_by(|a, b| dist(*a, *b) < 1e-9);
        const DIRS: usize = 16;
        let mut out = Vec::new();
        for v in ends {
            let mut free = [0.0f64; 2];
            let mut n_free = 0;
            for k in 0..DIRS {
                // Half a step off the axes, so that no probe lies on an axis-aligned wall.
                let a = (k as f64 + 0.5) * std::f64::consts::TAU / DIRS as f64;
                let (s, c) = libm::sincos(a);
                if !self.is_solid([v[0] + 0.05 * c, v[1] + 0.05 * s]) {
                    free[0] += c;
                    free[1] += s;
                    n_free += 1;
                }
            }
            // A corner juts into free space when more than half the directions around it are
            // free; a straight wall has half, a re-entrant corner fewer.
            let len = (free[0] * free[0] + free[1] * free[1]).sqrt();
            if n_free > DIRS / 2 && n_free < DIRS && len > 1e-9 {
                out.push([v[0] + 0.05 * free[0] / len, v[1] + 0.05 * free[1] / len]);
            }
        }
        out
    }

    /// The ground truth: obstacles and paths.
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// Inside a building's outline (corridors included): no GPS there.
    pub fn is_indoor(&self, p: [f64; 2]) -> bool {
        self.footprints.iter().any(|(bb, ring)| {
            p[0] >= bb[0] && p[0] <= bb[2] && p[1] >= bb[1] && p[1] <= bb[3] && point_in_ring(ring, p)
        })
    }

    /// In obstacle area (a building outside its corridors, or another obstacle region).
    pub fn is_solid(&self, p: [f64; 2]) -> bool {
        self.truth.is_obstacle(p[0], p[1])
    }

    /// Distance from `xy` to the first wall in direction `yaw_rad`, if nearer than `max_m`.
    pub fn cast_ray(&self, xy: [f64; 2], yaw_rad: f64, max_m: f64) -> Option<f64> {
        let (s, c) = libm::sincos(yaw_rad);
        self.grid.cast(xy, [c, s], max_m)
    }

    /// A noise-free level scan from `xy` facing `yaw_rad`, with the scenario's beam pattern
    /// and reach (0 = no return).
    pub fn scan_ranges(&self, xy: [f64; 2], yaw_rad: f64) -> Vec<f32> {
        self.sense(xy, yaw_rad, None, &mut super::sensors::ScanScratch::default(), |r| r)
    }

    /// The beacon link from `a` to `b`: walls, detour, mean margin and decoding chance.
    pub fn link(&self, a: [f64; 2], b: [f64; 2]) -> LinkBudget {
        self.radio.link(&self.grid, a, b, &mut Stamps::default(), &mut CornerCache::default())
    }

    /// The points a diffracted beacon path may bend around.
    pub fn diffraction_corners(&self) -> &[[f64; 2]] {
        self.radio.corners()
    }
}

fn bbox(ring: &[Xy]) -> [f64; 4] {
    ring.iter().fold([f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY], |b, p| {
        [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])]
    })
}

/// Number of connected parts of the graph made of the allowed edges (vertices without an
/// allowed edge do not count).
pub(crate) fn components(g: &PathGraph, allowed: &[bool]) -> usize {
    let mut part = vec![usize::MAX; g.xy.len()];
    let mut parts = 0;
    for start in 0..g.xy.len() {
        if part[start] != usize::MAX || !g.incident[start].iter().any(|&e| allowed[e]) {
            continue;
        }
        let mut stack = vec![start];
        part[start] = parts;
        while let Some(v) = stack.pop() {
            for &e in &g.incident[v] {
                let w = g.edges[e].other(v);
                if allowed[e] && part[w] == usize::MAX {
                    part[w] = parts;
                    stack.push(w);
                }
            }
        }
        parts += 1;
    }
    parts
}

/// The edges joined into polylines that run between vertices of degree other than 2 (loops
/// with no such vertex become one closed polyline).
fn polylines(g: &PathGraph) -> Vec<Vec<[f64; 2]>> {
    let mut used = vec![false; g.edges.len()];
    let mut out = Vec::new();
    let trace = |start: usize, first: usize, used: &mut Vec<bool>| {
        let mut line = vec![g.xy[start]];
        let (mut v, mut e) = (start, first);
        loop {
            used[e] = true;
            v = g.edges[e].other(v);
            line.push(g.xy[v]);
            if g.incident[v].len() != 2 {
                break;
            }
            match g.incident[v].iter().copied().find(|&n| !used[n]) {
                Some(n) => e = n,
                None => break,
            }
        }
        line
    };
    for v in 0..g.xy.len() {
        if g.incident[v].len() == 2 {
            continue;
        }
        for &e in &g.incident[v] {
            if !used[e] {
                out.push(trace(v, e, &mut used));
            }
        }
    }
    for e in 0..g.edges.len() {
        if !used[e] {
            out.push(trace(g.edges[e].a, e, &mut used));
        }
    }
    out
}
