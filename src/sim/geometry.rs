//! Plane geometry of the field: rings, wall segments, and a uniform grid over the walls for
//! fast ray casting (the LRS beams of Section III-B) and for counting the walls a radio link
//! crosses.
//!
//! Walls are the building outlines, the corridor rings and the outlines of the other obstacle
//! regions, minus the stretches where a corridor runs along the outline or along another
//! corridor (doors and corridor junctions). A single ray or a radio link walks the grid cells
//! along the line in order (Amanatides and Woo's DDA) and tests only the walls registered in
//! those cells; a level scan of many beams from one point is cast wall by wall instead
//! ([`WallGrid::fan`]), which gives the same ranges an order of magnitude faster.

use crate::drill::Polygon;

pub type Xy = [f64; 2];

pub(crate) fn sub(a: Xy, b: Xy) -> Xy {
    [a[0] - b[0], a[1] - b[1]]
}

pub(crate) fn cross(a: Xy, b: Xy) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

pub(crate) fn dist(a: Xy, b: Xy) -> f64 {
    let d = sub(a, b);
    (d[0] * d[0] + d[1] * d[1]).sqrt()
}

/// Twice the signed area (positive counter-clockwise).
pub(crate) fn signed_area2(ring: &[Xy]) -> f64 {
    let n = ring.len();
    (0..n).map(|i| cross(ring[i], ring[(i + 1) % n])).sum()
}

/// Even-odd test; points exactly on the boundary may go either way.
pub(crate) fn point_in_ring(ring: &[Xy], p: Xy) -> bool {
    Polygon { exterior: ring.to_vec(), holes: Vec::new() }.contains(p[0], p[1])
}

/// Distance from `p` to the segment a–b.
pub(crate) fn dist_to_segment(p: Xy, a: Xy, b: Xy) -> f64 {
    let e = sub(b, a);
    let len2 = e[0] * e[0] + e[1] * e[1];
    let t = if len2 > 0.0 { ((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / len2 } else { 0.0 };
    let t = t.clamp(0.0, 1.0);
    dist(p, [a[0] + t * e[0], a[1] + t * e[1]])
}

/// Whether `p` lies on an edge of `ring`, within `tolerance` metres.
pub(crate) fn on_ring(ring: &[Xy], p: Xy, tolerance: f64) -> bool {
    ring_edges(ring).any(|(a, b)| dist_to_segment(p, a, b) < tolerance)
}

/// Points from `a` to `b` at most `spacing` apart, both ends included.
pub(crate) fn points_along(a: Xy, b: Xy, spacing: f64) -> impl Iterator<Item = Xy> {
    let steps = (dist(a, b) / spacing).ceil().max(1.0) as usize;
    (0..=steps).map(move |j| {
        let f = j as f64 / steps as f64;
        [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
    })
}

/// Whether the closed segments p–q and a–b share a point.
pub(crate) fn segments_touch(p: Xy, q: Xy, a: Xy, b: Xy) -> bool {
    if segments_cross(p, q, a, b) {
        return true;
    }
    let on = |a: Xy, b: Xy, p: Xy| dist_to_segment(p, a, b) < 1e-9;
    on(p, q, a) || on(p, q, b) || on(a, b, p) || on(a, b, q)
}

/// Whether the segments p–q and a–b cross at a point inside both (not where one ends, and not
/// along a shared stretch).
pub(crate) fn segments_cross(p: Xy, q: Xy, a: Xy, b: Xy) -> bool {
    let d1 = cross(sub(q, p), sub(a, p));
    let d2 = cross(sub(q, p), sub(b, p));
    let d3 = cross(sub(b, a), sub(p, a));
    let d4 = cross(sub(b, a), sub(q, a));
    ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
}

/// Why a ring is unusable as a polygon boundary, if it is.
pub(crate) fn ring_problem(ring: &[Xy]) -> Option<String> {
    if ring.len() < 3 {
        return Some(format!("a ring needs at least 3 vertices, got {}", ring.len()));
    }
    if let Some(i) = ring.iter().position(|p| !p[0].is_finite() || !p[1].is_finite()) {
        return Some(format!("vertex {i} is not finite"));
    }
    if signed_area2(ring).abs() < 1e-6 {
        return Some("the ring has no area".to_string());
    }
    let n = ring.len();
    for i in 0..n {
        if dist(ring[i], ring[(i + 1) % n]) < 1e-9 {
            return Some(format!("vertices {i} and {} coincide", (i + 1) % n));
        }
        for j in i + 1..n {
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            if !adjacent && segments_touch(ring[i], ring[(i + 1) % n], ring[j], ring[(j + 1) % n]) {
                return Some(format!("edges {i} and {j} cross or touch (the ring must be simple)"));
            }
        }
    }
    None
}

/// One straight piece of wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Wall {
    pub a: Xy,
    pub b: Xy,
    /// Radio loss of one crossing.
    pub loss_db: f64,
}

/// The walls of a group of rings that open onto each other where their edges overlap (a
/// building's outline and corridors): each edge minus the stretches that lie on an edge of
/// another ring of the group.
pub(crate) fn walls_of_rings(rings: &[(&[Xy], f64)]) -> Vec<Wall> {
    let mut walls = Vec::new();
    for (ri, (ring, loss_db)) in rings.iter().enumerate() {
        for (a, b) in ring_edges(ring) {
            let e = sub(b, a);
            let len = dist(a, b);
            let mut cut: Vec<(f64, f64)> = Vec::new();
            for (rj, (other, _)) in rings.iter().enumerate() {
                if rj == ri {
                    continue;
                }
                for (p, q) in ring_edges(other) {
                    // Collinear: both ends of the other edge lie on this edge's line.
                    let off_p = cross(e, sub(p, a)).abs() / len;
                    let off_q = cross(e, sub(q, a)).abs() / len;
                    if off_p > 1e-6 || off_q > 1e-6 {
                        continue;
                    }
                    let tp = ((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / (len * len);
                    let tq = ((q[0] - a[0]) * e[0] + (q[1] - a[1]) * e[1]) / (len * len);
                    let (lo, hi) = (tp.min(tq).max(0.0), tp.max(tq).min(1.0));
                    if (hi - lo) * len > 1e-9 {
                        cut.push((lo, hi));
                    }
                }
            }
            cut.sort_by(|x, y| x.0.total_cmp(&y.0));
            let mut t = 0.0;
            let at = |t: f64| [a[0] + t * e[0], a[1] + t * e[1]];
            for (lo, hi) in cut {
                if lo > t {
                    walls.push(Wall { a: at(t), b: at(lo), loss_db: *loss_db });
                }
                t = t.max(hi);
            }
            if (1.0 - t) * len > 1e-9 {
                walls.push(Wall { a: at(t), b, loss_db: *loss_db });
            }
        }
    }
    walls
}

pub(crate) fn ring_edges(ring: &[Xy]) -> impl Iterator<Item = (Xy, Xy)> + '_ {
    let n = ring.len();
    (0..n).map(move |i| (ring[i], ring[(i + 1) % n]))
}

/// Marks walls already counted by one crossing query, without clearing between queries.
#[derive(Debug, Default)]
pub(crate) struct Stamps {
    marks: Vec<u32>,
    now: u32,
}

impl Stamps {
    fn next(&mut self, walls: usize) {
        if self.marks.len() != walls || self.now == u32::MAX {
            self.marks = vec![0; walls];
            self.now = 0;
        }
        self.now += 1;
    }

    fn first_visit(&mut self, wall: u32) -> bool {
        let m = &mut self.marks[wall as usize];
        let first = *m != self.now;
        *m = self.now;
        first
    }
}

/// The walls crossed by a straight line.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Crossings {
    pub count: u32,
    pub loss_db: f64,
}

/// Walls registered in the cells of a uniform grid.
#[derive(Debug)]
pub(crate) struct WallGrid {
    pub walls: Vec<Wall>,
    origin: Xy,
    cell_m: f64,
    nx: usize,
    ny: usize,
    /// Cell `c` holds `items[starts[c]..starts[c + 1]]`.
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl WallGrid {
    pub fn new(walls: Vec<Wall>, cell_m: f64) -> WallGrid {
        let pts = walls.iter().flat_map(|w| [w.a, w.b]);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in pts {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if walls.is_empty() {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        let origin = [lo[0] - cell_m, lo[1] - cell_m];
        let nx = (((hi[0] - origin[0]) / cell_m).ceil() as usize + 1).max(1);
        let ny = (((hi[1] - origin[1]) / cell_m).ceil() as usize + 1).max(1);
        let mut per_cell: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for (wi, w) in walls.iter().enumerate() {
            let cx = |x: f64| (((x - origin[0]) / cell_m).floor().max(0.0) as usize).min(nx - 1);
            let cy = |y: f64| (((y - origin[1]) / cell_m).floor().max(0.0) as usize).min(ny - 1);
            let (x0, x1) = (cx(w.a[0].min(w.b[0])), cx(w.a[0].max(w.b[0])));
            let (y0, y1) = (cy(w.a[1].min(w.b[1])), cy(w.a[1].max(w.b[1])));
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    let box_lo = [origin[0] + ix as f64 * cell_m, origin[1] + iy as f64 * cell_m];
                    let box_hi = [box_lo[0] + cell_m, box_lo[1] + cell_m];
                    if segment_meets_box(w.a, w.b, box_lo, box_hi, 1e-7) {
                        per_cell[iy * nx + ix].push(wi as u32);
                    }
                }
            }
        }
        let mut starts = Vec::with_capacity(nx * ny + 1);
        let mut items = Vec::new();
        for c in per_cell {
            starts.push(items.len() as u32);
            items.extend(c);
        }
        starts.push(items.len() as u32);
        WallGrid { walls, origin, cell_m, nx, ny, starts, items }
    }

    /// Distance along the unit direction `dir` from `origin` to the first wall, if one is
    /// nearer than `max_m`.
    pub fn cast(&self, origin: Xy, dir: Xy, max_m: f64) -> Option<f64> {
        let mut best = f64::INFINITY;
        self.traverse(origin, dir, max_m, |cell, t_exit| {
            for &wi in cell {
                let w = &self.walls[wi as usize];
                if let Some((t, _)) = hit(origin, dir, w.a, w.b)
                    && t > 1e-9
                    && t < best
                {
                    best = t;
                }
            }
            // Any wall nearer than this cell's exit lies in a cell already visited.
            best <= t_exit
        });
        (best <= max_m).then_some(best)
    }

    /// For beams `j` pointing at `theta0 + j·step` (unit directions `dirs`), the distance to the
    /// first wall nearer than `max_m`, or infinity. The same hits as [`WallGrid::cast`] beam by
    /// beam, found wall by wall: each wall within reach is tested only against the beams
    /// inside the angle it subtends, so a scan costs (walls near it × beams they cover) instead
    /// of (beams × cells each crosses).
    #[allow(clippy::too_many_arguments)]
    pub fn fan(
        &self,
        o: Xy,
        dirs: &[Xy],
        theta0: f64,
        step: f64,
        max_m: f64,
        stamps: &mut Stamps,
        best: &mut Vec<f64>,
    ) {
        use std::f64::consts::{PI, TAU};
        // Wider than any round-off of the angles, far narrower than a beam step.
        const EPS: f64 = 1e-9;
        best.clear();
        best.resize(dirs.len(), f64::INFINITY);
        let n = dirs.len();
        if n == 0 {
            return;
        }
        stamps.next(self.walls.len());
        let cell = |v: f64, k: usize, nk: usize| {
            (((v - self.origin[k]) / self.cell_m).floor().clamp(0.0, nk as f64 - 1.0)) as usize
        };
        let (x0, x1) = (cell(o[0] - max_m, 0, self.nx), cell(o[0] + max_m, 0, self.nx));
        let (y0, y1) = (cell(o[1] - max_m, 1, self.ny), cell(o[1] + max_m, 1, self.ny));
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                let c = iy * self.nx + ix;
                for &wi in &self.items[self.starts[c] as usize..self.starts[c + 1] as usize] {
                    if !stamps.first_visit(wi) {
                        continue;
                    }
                    let w = &self.walls[wi as usize];
                    let near = dist_to_segment(o, w.a, w.b);
                    // A wall through the scanner only meets beams at t = 0, which do not count.
                    if near > max_m || near < 1e-12 {
                        continue;
                    }
                    let (va, vb) = (sub(w.a, o), sub(w.b, o));
                    let (aa, ab) = (libm::atan2(va[1], va[0]), libm::atan2(vb[1], vb[0]));
                    // The wall subtends the shorter arc between its ends (it misses the scanner).
                    let mut span = (ab - aa).rem_euclid(TAU);
                    let mut start = aa;
                    if span > PI {
                        start = ab;
                        span = TAU - span;
                    }
                    let rho = (start - theta0).rem_euclid(TAU);
                    for shift in [-TAU, 0.0, TAU] {
                        let (lo, hi) = (rho + shift - EPS, rho + shift + span + EPS);
                        if hi < 0.0 {
                            continue;
                        }
                        let j0 = (lo / step).ceil().max(0.0) as usize;
                        let j1 = ((hi / step).floor() as usize).min(n - 1);
                        for j in j0..=j1 {
                            if let Some((t, _)) = hit(o, dirs[j], w.a, w.b)
                                && t > 1e-9
                                && t < best[j]
                            {
                                best[j] = t;
                            }
                        }
                    }
                }
            }
        }
        for b in best.iter_mut() {
            if *b > max_m {
                *b = f64::INFINITY;
            }
        }
    }

    /// The walls crossed by the segment a–b, each counted once.
    pub fn crossings(&self, a: Xy, b: Xy, stamps: &mut Stamps) -> Crossings {
        stamps.next(self.walls.len());
        let d = sub(b, a);
        let mut out = Crossings::default();
        self.traverse(a, d, 1.0, |cell, _| {
            for &wi in cell {
                let w = &self.walls[wi as usize];
                if let Some((t, u)) = hit(a, d, w.a, w.b)
                    && t > 0.0
                    && t <= 1.0
                    && u < 1.0
                    && stamps.first_visit(wi)
                {
                    out.count += 1;
                    out.loss_db += w.loss_db;
                }
            }
            false
        });
        out
    }

    /// Whether no wall crosses the segment a–b.
    pub fn clear(&self, a: Xy, b: Xy) -> bool {
        let d = sub(b, a);
        let mut blocked = false;
        self.traverse(a, d, 1.0, |cell, _| {
            blocked = cell.iter().any(|&wi| {
                let w = &self.walls[wi as usize];
                matches!(hit(a, d, w.a, w.b), Some((t, _)) if t > 0.0 && t <= 1.0)
            });
            blocked
        });
        !blocked
    }

    /// Calls `visit(walls of the cell, t at which the line leaves it)` for the cells along
    /// `origin + t·dir`, t in [0, t_end], in order, until it returns true.
    fn traverse(&self, o: Xy, d: Xy, t_end: f64, mut visit: impl FnMut(&[u32], f64) -> bool) {
        let n = [self.nx, self.ny];
        let (mut t0, mut t1) = (0.0f64, t_end);
        for k in 0..2 {
            let lo = self.origin[k];
            let hi = lo + n[k] as f64 * self.cell_m;
            if d[k] == 0.0 {
                if o[k] < lo || o[k] > hi {
                    return;
                }
            } else {
                let (ta, tb) = ((lo - o[k]) / d[k], (hi - o[k]) / d[k]);
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
            }
        }
        if t0.is_nan() || t1.is_nan() || t0 > t1 {
            return;
        }
        let mut idx = [0i64; 2];
        let mut step = [0i64; 2];
        let mut t_max = [f64::INFINITY; 2];
        let mut t_delta = [f64::INFINITY; 2];
        for k in 0..2 {
            let p = o[k] + d[k] * t0;
            let i = ((p - self.origin[k]) / self.cell_m).floor() as i64;
            idx[k] = i.clamp(0, n[k] as i64 - 1);
            if d[k] > 0.0 {
                step[k] = 1;
                t_max[k] = (self.origin[k] + (idx[k] + 1) as f64 * self.cell_m - o[k]) / d[k];
                t_delta[k] = self.cell_m / d[k];
            } else if d[k] < 0.0 {
                step[k] = -1;
                t_max[k] = (self.origin[k] + idx[k] as f64 * self.cell_m - o[k]) / d[k];
                t_delta[k] = -self.cell_m / d[k];
            }
        }
        loop {
            let c = idx[1] as usize * self.nx + idx[0] as usize;
            let cell = &self.items[self.starts[c] as usize..self.starts[c + 1] as usize];
            let t_exit = t_max[0].min(t_max[1]);
            if visit(cell, t_exit) || t_exit >= t1 {
                return;
            }
            let k = if t_max[0] < t_max[1] { 0 } else { 1 };
            idx[k] += step[k];
            if idx[k] < 0 || idx[k] >= n[k] as i64 {
                return;
            }
            t_max[k] += t_delta[k];
        }
    }
}

/// Where `o + t·d` meets the segment a–b: (t, u) with the hit at `a + u·(b − a)`, u in [0, 1].
#[inline]
fn hit(o: Xy, d: Xy, a: Xy, b: Xy) -> Option<(f64, f64)> {
    let e = sub(b, a);
    let denom = cross(d, e);
    if denom == 0.0 {
        return None;
    }
    let w = sub(a, o);
    let t = cross(w, e) / denom;
    let u = cross(w, d) / denom;
    (0.0..=1.0).contains(&u).then_some((t, u))
}

/// Liang-Barsky clip of the segment a–b against a box grown by `eps`.
fn segment_meets_box(a: Xy, b: Xy, lo: Xy, hi: Xy, eps: f64) -> bool {
    let d = sub(b, a);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let (l, h) = (lo[k] - eps, hi[k] + eps);
        if d[k] == 0.0 {
            if a[k] < l || a[k] > h {
                return false;
            }
        } else {
            let (ta, tb) = ((l - a[k]) / d[k], (h - a[k]) / d[k]);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    t0 <= t1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x0: f64, y0: f64, side: f64) -> Vec<Xy> {
        vec![[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side]]
    }

    #[test]
    fn cast_matches_the_analytic_distance_in_every_direction() {
        // A 20 m square room seen from (7, 4): every beam's range is the distance to the
        // first side along it, computed in closed form; 1e-9 m is float round-off.
        let room = square(0.0, 0.0, 20.0);
        let grid = WallGrid::new(walls_of_rings(&[(&room, 1.0)]), 2.0);
        let o = [7.0, 4.0];
        for j in 0..360 {
            let a = (j as f64 + 0.5).to_radians();
            let d = [libm::cos(a), libm::sin(a)];
            let tx = if d[0] > 0.0 { (20.0 - o[0]) / d[0] } else { -o[0] / d[0] };
            let ty = if d[1] > 0.0 { (20.0 - o[1]) / d[1] } else { -o[1] / d[1] };
            let want = tx.min(ty);
            let got = grid.cast(o, d, 100.0).unwrap_or(f64::NAN);
            assert!((got - want).abs() < 1e-9, "beam {j}: {got} vs {want}");
        }
        assert_eq!(grid.cast(o, [1.0, 0.0], 5.0), None, "the east wall is 13 m away");
    }

    #[test]
    fn doors_open_where_a_corridor_meets_the_outline() {
        // A 10 m building with a 2 m corridor running through it from west to east: the two
        // stretches of the outline the corridor covers are doors, so the outline loses 2 × 2 m
        // and a line along the corridor crosses nothing, while one across it crosses 4 walls.
        let outline = square(0.0, 0.0, 10.0);
        let corridor = vec![[0.0, 4.0], [10.0, 4.0], [10.0, 6.0], [0.0, 6.0]];
        let walls = walls_of_rings(&[(&outline, 8.0), (&corridor, 4.0)]);
        let outer: f64 = walls.iter().filter(|w| w.loss_db == 8.0).map(|w| dist(w.a, w.b)).sum();
        assert!((outer - 36.0).abs() < 1e-9, "outline length {outer}");
        let grid = WallGrid::new(walls, 1.0);
        let mut stamps = Stamps::default();
        assert_eq!(grid.crossings([-5.0, 5.0], [15.0, 5.0], &mut stamps).count, 0);
        let across = grid.crossings([5.0, -5.0], [5.0, 15.0], &mut stamps);
        assert_eq!(across.count, 4);
        assert!((across.loss_db - 24.0).abs() < 1e-9);
        assert!(grid.clear([-5.0, 5.0], [15.0, 5.0]));
        assert!(!grid.clear([5.0, -5.0], [5.0, 15.0]));
    }

    #[test]
    fn a_diagonal_line_through_many_cells_counts_each_wall_once() {
        // Five parallel 50 m walls, 3 m apart, registered in many 1 m cells each: a line that
        // crosses all of them counts 5, however many cells each wall occupies.
        let walls: Vec<Wall> = (0..5)
            .map(|i| Wall { a: [i as f64 * 3.0, -25.0], b: [i as f64 * 3.0 + 10.0, 25.0], loss_db: 1.0 })
            .collect();
        let grid = WallGrid::new(walls, 1.0);
        let mut stamps = Stamps::default();
        assert_eq!(grid.crossings([-10.0, 1.0], [40.0, -1.0], &mut stamps).count, 5);
    }

    #[test]
    fn ring_checks() {
        assert!(ring_problem(&square(0.0, 0.0, 1.0)).is_none());
        let bow = vec![[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 1.0]];
        assert!(ring_problem(&bow).is_some_and(|m| m.contains("cross")));
        assert!(ring_problem(&[[0.0, 0.0], [1.0, 0.0]]).is_some());
    }
}
