//! Cell traversal of line segments and rays (the "cells on this radial line" and "cells on the
//! line segment" of Sections IV-A and IV-B).
//!
//! An exact grid walk (Amanatides and Woo): every cell the segment passes through is visited
//! once, in order, with the distances along the segment at which it enters and leaves the cell.
//! Segments are clipped to the grid first, so a ray that starts outside still labels the cells
//! it crosses inside.

use super::grid::GridSpec;

/// The part of the segment a→b inside the box [lo, hi] (Liang–Barsky), as the fractions
/// (t0, t1) of a→b where it enters and leaves, or `None` when no part of it is inside. A NaN
/// coordinate bounds nothing along its axis. (The grid walks below clip in cell units with
/// their own rules at the edges, and keep their own copy.)
pub fn clip_to_box(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let d = b[k] - a[k];
        if d == 0.0 {
            if a[k] < lo[k] || a[k] > hi[k] {
                return None;
            }
            continue;
        }
        let (u, v) = ((lo[k] - a[k]) / d, (hi[k] - a[k]) / d);
        t0 = t0.max(u.min(v));
        t1 = t1.min(u.max(v));
    }
    (t0 <= t1).then_some((t0, t1))
}

/// Continuous cell coordinates of a world point, [`GridSpec::cell_from_world`] bit for bit:
/// for a power-of-two cell side it multiplies by the (exact) reciprocal instead of dividing.
#[inline]
pub fn cell_coords(grid: &GridSpec, xy: [f64; 2]) -> [f64; 2] {
    cell_coords_with(grid, pow2_reciprocal(grid.cell_m), xy)
}

/// [`cell_coords`] with the grid's [`pow2_reciprocal`] found once, for callers that convert
/// many points (the ends of every beam of a scan).
#[inline]
pub fn cell_coords_with(grid: &GridSpec, inv: Option<f64>, xy: [f64; 2]) -> [f64; 2] {
    match inv {
        Some(inv) => [(xy[0] - grid.min_x) * inv, (xy[1] - grid.min_y) * inv],
        None => grid.cell_from_world(xy),
    }
}

/// 1/s when s is a power of two (then x·(1/s) is exactly x/s), from the bits, without dividing.
#[inline]
pub fn pow2_reciprocal(s: f64) -> Option<f64> {
    let bits = s.to_bits();
    let exp = bits >> 52;
    // Positive, normal, no mantissa bits, and a normal reciprocal.
    (bits & ((1u64 << 52) - 1) == 0 && (1..=2045).contains(&exp)).then(|| f64::from_bits((2046 - exp) << 52))
}

/// Visits the in-grid cells crossed by the segment a→b, in order from a, calling
/// `f(index, enter_m, exit_m)` with distances from `a` in metres.
#[inline]
pub fn walk_segment(grid: &GridSpec, a: [f64; 2], b: [f64; 2], mut f: impl FnMut(usize, f64, f64)) {
    for (cell, enter, exit) in CellWalk::new(grid, cell_coords(grid, a), cell_coords(grid, b)) {
        f(cell, enter, exit);
    }
}

/// The walk of [`walk_segment`] as an iterator of `(index, enter_m, exit_m)`, between two
/// points given in continuous cell coordinates (as [`cell_coords`] gives them), for callers
/// that walk many segments from one point and want the loop body inlined.
#[derive(Clone, Debug)]
pub struct CellWalk {
    width: i64,
    height: i64,
    cx: i64,
    cy: i64,
    step_x: i64,
    step_y: i64,
    t_max_x: f64,
    t_max_y: f64,
    t_delta_x: f64,
    t_delta_y: f64,
    t_enter: f64,
    t1: f64,
    to_m: f64,
    /// Cells still allowed (the bound that guards against rounding); 0 ends the walk.
    left: usize,
}

impl CellWalk {
    /// A walk that visits nothing.
    fn empty() -> CellWalk {
        CellWalk {
            width: 0,
            height: 0,
            cx: 0,
            cy: 0,
            step_x: 1,
            step_y: 1,
            t_max_x: 0.0,
            t_max_y: 0.0,
            t_delta_x: 0.0,
            t_delta_y: 0.0,
            t_enter: 0.0,
            t1: 0.0,
            to_m: 0.0,
            left: 0,
        }
    }

    #[inline]
    pub fn new(grid: &GridSpec, a: [f64; 2], b: [f64; 2]) -> CellWalk {
        let (width, height) = (grid.width as i64, grid.height as i64);
        let mut walk = CellWalk { width, height, ..CellWalk::empty() };
        let [u0, v0] = a;
        let [u1, v1] = b;
        let (du, dv) = (u1 - u0, v1 - v0);
        let len_cells = (du * du + dv * dv).sqrt();
        if !len_cells.is_finite() {
            return walk;
        }
        let (w, h) = (grid.width as f64, grid.height as f64);
        if len_cells == 0.0 {
            if u0 >= 0.0 && v0 >= 0.0 && u0 < w && v0 < h {
                // One cell, entered and left at 0.
                (walk.cx, walk.cy) = (u0 as i64, v0 as i64);
                walk.t_max_x = f64::INFINITY;
                walk.t_max_y = f64::INFINITY;
                walk.left = 1;
            }
            return walk;
        }
        // Clip the parameter range t ∈ [0, 1] to the grid rectangle (Liang-Barsky). When both
        // ends lie inside by a margin that rounding cannot eat (1e-6 cells), clipping leaves
        // [0, 1] exactly, so its four divisions are skipped.
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let clipped = !(well_inside(grid, a) && well_inside(grid, b));
        if clipped {
            for (p, q) in [(-du, u0), (du, w - u0), (-dv, v0), (dv, h - v0)] {
                if p == 0.0 {
                    if q < 0.0 {
                        return walk;
                    }
                } else {
                    let r = q / p;
                    if p < 0.0 {
                        t0 = t0.max(r);
                    } else {
                        t1 = t1.min(r);
                    }
                }
            }
            if t0 >= t1 {
                return walk;
            }
        }
        walk.to_m = len_cells * grid.cell_m;
        // Start just inside the clipped entry so that the first cell is the one being entered.
        let (su, sv) = (u0 + du * t0, v0 + dv * t0);
        // Unclipped, su and sv are positive, where truncation is the floor (and needs no call:
        // x86-64 without SSE4.1 has no rounding instruction).
        let floor = |x: f64| if clipped { x.floor() as i64 } else { x as i64 };
        walk.cx = floor(su).clamp(0, width - 1);
        walk.cy = floor(sv).clamp(0, height - 1);
        walk.step_x = if du > 0.0 { 1 } else { -1 };
        walk.step_y = if dv > 0.0 { 1 } else { -1 };
        let next_boundary = |c: i64, step: i64| if step > 0 { (c + 1) as f64 } else { c as f64 };
        walk.t_max_x = if du != 0.0 { (next_boundary(walk.cx, walk.step_x) - u0) / du } else { f64::INFINITY };
        walk.t_max_y = if dv != 0.0 { (next_boundary(walk.cy, walk.step_y) - v0) / dv } else { f64::INFINITY };
        walk.t_delta_x = if du != 0.0 { 1.0 / du.abs() } else { f64::INFINITY };
        walk.t_delta_y = if dv != 0.0 { 1.0 / dv.abs() } else { f64::INFINITY };
        walk.t_enter = t0;
        walk.t1 = t1;
        // A segment crosses at most width + height + 2 cells; the bound guards against rounding.
        walk.left = grid.width + grid.height + 2;
        walk
    }

    /// The length of a→b in metres, in the walk's own arithmetic: the exit of the cell that
    /// holds b when b lies in the grid (0 for a walk of one point or of nothing).
    pub fn length_m(&self) -> f64 {
        self.to_m
    }
}

impl Iterator for CellWalk {
    type Item = (usize, f64, f64);

    #[inline]
    fn next(&mut self) -> Option<(usize, f64, f64)> {
        if self.left == 0 {
            return None;
        }
        self.left -= 1;
        // The times are finite or +∞ and never NaN, so plain comparisons pick what min would.
        let t = if self.t_max_x < self.t_max_y { self.t_max_x } else { self.t_max_y };
        let t_exit = if t < self.t1 { t } else { self.t1 };
        let item = ((self.cy * self.width + self.cx) as usize, self.t_enter * self.to_m, t_exit * self.to_m);
        if t_exit >= self.t1 {
            self.left = 0;
            return Some(item);
        }
        self.t_enter = t_exit;
        if self.t_max_x < self.t_max_y {
            self.cx += self.step_x;
            self.t_max_x += self.t_delta_x;
        } else {
            self.cy += self.step_y;
            self.t_max_y += self.t_delta_y;
        }
        if self.cx < 0 || self.cy < 0 || self.cx >= self.width || self.cy >= self.height {
            self.left = 0;
        }
        Some(item)
    }
}

/// Points this far inside the grid's edges (in cells) need no clipping: [`CellWalk::new`] skips
/// it for them.
const MARGIN_CELLS: f64 = 1e-6;

/// Whether a point in cell coordinates lies inside the grid by `MARGIN_CELLS`.
#[inline]
pub fn well_inside(grid: &GridSpec, uv: [f64; 2]) -> bool {
    let [u, v] = uv;
    u >= MARGIN_CELLS
        && v >= MARGIN_CELLS
        && u <= grid.width as f64 - MARGIN_CELLS
        && v <= grid.height as f64 - MARGIN_CELLS
}

/// Whether a point in cell coordinates lies in the grid (in one of its cells, the cell's lower
/// sides included).
#[inline]
pub fn inside(grid: &GridSpec, uv: [f64; 2]) -> bool {
    let [u, v] = uv;
    u >= 0.0 && v >= 0.0 && u < grid.width as f64 && v < grid.height as f64
}

/// Where the segment a→b, from a point [`inside`] the grid, leaves it (Liang–Barsky), in cell
/// coordinates, kept in the grid: b itself when it lies inside, and otherwise the point on the
/// edge it crosses, below the upper edges by an ulp, so that it lies in the last cell the
/// segment crosses (up to the rounding at a cell corner that the scan labels' rays,
/// [`super::fan::Fan`], have too).
/// An end exactly on an upper edge is outside the grid, whose cells hold their lower sides
/// only. For the scan labels' rays ([`super::fan::Fan`]), which take the cells up to there.
#[inline]
pub fn exit_point(grid: &GridSpec, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let dims = [grid.width as f64, grid.height as f64];
    let mut t1 = 1.0f64;
    for k in 0..2 {
        let d = b[k] - a[k];
        if d > 0.0 {
            t1 = t1.min((dims[k] - a[k]) / d);
        } else if d < 0.0 {
            t1 = t1.min(-a[k] / d);
        }
    }
    let keep = |k: usize| if t1 == 1.0 { b[k] } else { a[k] + (b[k] - a[k]) * t1 }.clamp(0.0, dims[k].next_down());
    [keep(0), keep(1)]
}

/// The in-grid cells crossed by a→b, in order.
pub fn segment_cells(grid: &GridSpec, a: [f64; 2], b: [f64; 2]) -> Vec<usize> {
    let (ua, ub) = (cell_coords(grid, a), cell_coords(grid, b));
    // The walk enters a new cell at each column or row side it crosses: room for those and its
    // first cell, once (within the walk's own bound, and none for ends that are not numbers).
    let sides = |k: usize| (ub[k].floor() - ua[k].floor()).abs();
    let cells = (sides(0) + sides(1) + 1.0).min((grid.width + grid.height + 2) as f64);
    let mut out = Vec::with_capacity(cells as usize);
    out.extend(segment_walk(grid, a, b));
    out
}

/// [`segment_cells`] one by one.
pub fn segment_walk(grid: &GridSpec, a: [f64; 2], b: [f64; 2]) -> impl Iterator<Item = usize> + use<> {
    CellWalk::new(grid, cell_coords(grid, a), cell_coords(grid, b)).map(|(cell, _, _)| cell)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drill::Bounds;

    fn grid() -> GridSpec {
        GridSpec::covering(Bounds { min_x: 0.0, min_y: 0.0, max_x: 10.0, max_y: 10.0 }, 1.0).unwrap()
    }

    fn cells(g: &GridSpec, a: [f64; 2], b: [f64; 2]) -> Vec<(usize, usize)> {
        segment_cells(g, a, b).into_iter().map(|i| g.coords(i)).collect()
    }

    #[test]
    fn horizontal_vertical_and_diagonal_segments_visit_exact_cells() {
        let g = grid();
        assert_eq!(cells(&g, [0.5, 0.5], [3.5, 0.5]), vec![(0, 0), (1, 0), (2, 0), (3, 0)]);
        assert_eq!(cells(&g, [2.5, 3.5], [2.5, 1.2]), vec![(2, 3), (2, 2), (2, 1)]);
        // A shallow line from (0.5,0.5) to (4.5,2.5): slope 1/2, crosses y = 1 at x = 1.5 and
        // y = 2 at x = 3.5.
        assert_eq!(cells(&g, [0.5, 0.5], [4.5, 2.5]), vec![(0, 0), (1, 0), (1, 1), (2, 1), (3, 1), (3, 2), (4, 2)]);
    }

    #[test]
    fn segments_are_clipped_to_the_grid_and_distances_are_metres() {
        let g = grid();
        // From outside the west edge into cell (1, 5).
        assert_eq!(cells(&g, [-3.0, 5.5], [1.5, 5.5]), vec![(0, 5), (1, 5)]);
        assert!(cells(&g, [-3.0, -3.0], [-1.0, 20.0]).is_empty());
        let mut spans = Vec::new();
        walk_segment(&g, [0.5, 0.5], [2.5, 0.5], |_, a, b| spans.push((a, b)));
        assert_eq!(spans, vec![(0.0, 0.5), (0.5, 1.5), (1.5, 2.0)]);
    }

    /// The walk as first written (a closure per cell, clipping and dividing every time): what
    /// the iterator must reproduce bit for bit.
    fn plain_walk(grid: &GridSpec, a: [f64; 2], b: [f64; 2]) -> Vec<(usize, u64, u64)> {
        let mut out = Vec::new();
        let [u0, v0] = grid.cell_from_world(a);
        let [u1, v1] = grid.cell_from_world(b);
        let (du, dv) = (u1 - u0, v1 - v0);
        let len_cells = (du * du + dv * dv).sqrt();
        if !len_cells.is_finite() {
            return out;
        }
        let (w, h) = (grid.width as f64, grid.height as f64);
        if len_cells == 0.0 {
            if u0 >= 0.0 && v0 >= 0.0 && u0 < w && v0 < h {
                out.push((grid.index(u0 as usize, v0 as usize), 0, 0));
            }
            return out;
        }
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [(-du, u0), (du, w - u0), (-dv, v0), (dv, h - v0)] {
            if p == 0.0 {
                if q < 0.0 {
                    return out;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        if t0 >= t1 {
            return out;
        }
        let to_m = len_cells * grid.cell_m;
        let (su, sv) = (u0 + du * t0, v0 + dv * t0);
        let mut cx = (su.floor() as i64).clamp(0, grid.width as i64 - 1);
        let mut cy = (sv.floor() as i64).clamp(0, grid.height as i64 - 1);
        let step_x: i64 = if du > 0.0 { 1 } else { -1 };
        let step_y: i64 = if dv > 0.0 { 1 } else { -1 };
        let next_boundary = |c: i64, step: i64| if step > 0 { (c + 1) as f64 } else { c as f64 };
        let mut t_max_x = if du != 0.0 { (next_boundary(cx, step_x) - u0) / du } else { f64::INFINITY };
        let mut t_max_y = if dv != 0.0 { (next_boundary(cy, step_y) - v0) / dv } else { f64::INFINITY };
        let t_delta_x = if du != 0.0 { 1.0 / du.abs() } else { f64::INFINITY };
        let t_delta_y = if dv != 0.0 { 1.0 / dv.abs() } else { f64::INFINITY };
        let mut t_enter = t0;
        for _ in 0..(grid.width + grid.height + 2) {
            let t_exit = t_max_x.min(t_max_y).min(t1);
            out.push((grid.index(cx as usize, cy as usize), (t_enter * to_m).to_bits(), (t_exit * to_m).to_bits()));
            if t_exit >= t1 {
                return out;
            }
            t_enter = t_exit;
            if t_max_x < t_max_y {
                cx += step_x;
                t_max_x += t_delta_x;
            } else {
                cy += step_y;
                t_max_y += t_delta_y;
            }
            if cx < 0 || cy < 0 || cx >= grid.width as i64 || cy >= grid.height as i64 {
                return out;
            }
        }
        out
    }

    #[test]
    fn the_walk_is_bit_for_bit_the_plain_one() {
        // Rays from inside, segments leaving and crossing the grid, points on cell edges, and
        // cell sides that are and are not powers of two.
        let mut rng = crate::rng::Rng::new(5);
        for cell_m in [1.0, 0.5, 0.3, 2.0] {
            let g = GridSpec { min_x: -3.7, min_y: 2.1, cell_m, width: 37, height: 23 };
            let (w, h) = (37.0 * cell_m, 23.0 * cell_m);
            for i in 0..20_000 {
                let mut p = || [g.min_x + rng.range(-0.2 * w, 1.2 * w), g.min_y + rng.range(-0.2 * h, 1.2 * h)];
                let (mut a, mut b) = (p(), p());
                match i % 5 {
                    1 => a = [g.min_x + (a[0] - g.min_x).round(), a[1]],
                    2 => b = a,
                    3 => b = [a[0] + 10.0 * (i as f64).cos(), a[1] + 10.0 * (i as f64).sin()],
                    _ => {}
                }
                let fast: Vec<(usize, u64, u64)> = CellWalk::new(&g, cell_coords(&g, a), cell_coords(&g, b))
                    .map(|(c, e, x)| (c, e.to_bits(), x.to_bits()))
                    .collect();
                assert_eq!(fast, plain_walk(&g, a, b), "{a:?} → {b:?} at {cell_m} m");
            }
        }
    }

    #[test]
    fn the_cells_crossed_are_the_walks_as_a_set() {
        // Long and short segments inside the grid at any angle, a point, and cell sides that
        // are and are not powers of two; with and without the cell that holds the far end.
        let mut rng = crate::rng::Rng::new(6);
        for cell_m in [1.0, 0.5, 0.3] {
            let g = GridSpec { min_x: -3.7, min_y: 2.1, cell_m, width: 37, height: 23 };
            let (w, h) = (37.0 * cell_m, 23.0 * cell_m);
            for i in 0..20_000 {
                let mut p = || [g.min_x + rng.range(0.001 * w, 0.999 * w), g.min_y + rng.range(0.001 * h, 0.999 * h)];
                let a = p();
                let b = match i % 4 {
                    1 => [a[0] + rng.range(-1.5, 1.5) * cell_m, a[1] + rng.range(-1.5, 1.5) * cell_m],
                    2 => a,
                    _ => p(),
                };
                let (ua, ub) = (cell_coords(&g, a), cell_coords(&g, b));
                if !well_inside(&g, ub) {
                    continue;
                }
                let walked: Vec<usize> = CellWalk::new(&g, ua, ub).map(|(c, _, _)| c).collect();
                let end = g.index(ub[0] as usize, ub[1] as usize);
                assert_eq!(walked.last(), Some(&end), "the walk ends in the cell that holds b");
                for to_end in [true, false] {
                    let got = ray_cells(&g, ua, ub, to_end);
                    let mut want: Vec<usize> = walked.iter().copied().filter(|&c| to_end || c != end).collect();
                    want.sort_unstable();
                    assert_eq!(got, want, "{a:?} → {b:?} at {cell_m} m, to the end: {to_end}");
                }
            }
        }
    }

    #[test]
    fn the_cells_up_to_the_edge_are_the_clipped_walks() {
        // Segments from inside the grid to anywhere beyond it (or onto its edges), at cell
        // sides that are and are not powers of two: the cells up to where they leave are those
        // the walk visits, and the point where they leave lies in the last of them.
        let mut rng = crate::rng::Rng::new(7);
        for cell_m in [1.0, 0.5, 0.3] {
            let g = GridSpec { min_x: -3.7, min_y: 2.1, cell_m, width: 37, height: 23 };
            let (w, h) = (37.0 * cell_m, 23.0 * cell_m);
            for i in 0..20_000 {
                let a = [g.min_x + rng.range(0.001 * w, 0.999 * w), g.min_y + rng.range(0.001 * h, 0.999 * h)];
                let mut b = [g.min_x + rng.range(-0.5 * w, 1.5 * w), g.min_y + rng.range(-0.5 * h, 1.5 * h)];
                let k = rng.below(2);
                match i % 4 {
                    // Onto the lower or the upper edge of one axis.
                    1 => b[k] = if rng.below(2) == 0 { [g.min_x, g.min_y][k] } else { [g.min_x + w, g.min_y + h][k] },
                    // Along a row or a column.
                    2 => b[k] = a[k],
                    _ => {}
                }
                let (ua, ub) = (cell_coords(&g, a), cell_coords(&g, b));
                let walked: Vec<usize> = CellWalk::new(&g, ua, ub).map(|(c, _, _)| c).collect();
                let p = exit_point(&g, ua, ub);
                assert!(inside(&g, p), "{a:?} → {b:?} leaves at {p:?}, outside the grid");
                assert_eq!(walked.last(), Some(&g.index(p[0] as usize, p[1] as usize)), "{a:?} → {b:?} at {cell_m} m");
                assert_crossed_are_walked(&g, ua, p, &walked, &format!("{a:?} → {b:?} at {cell_m} m"));
            }
        }
        // Ends exactly on each of the four edges, on a grid whose cell coordinates are metres.
        let g = GridSpec { min_x: 0.0, min_y: 0.0, cell_m: 1.0, width: 37, height: 23 };
        for i in 0..30_000 {
            let mut a = [rng.range(0.01, 36.99), rng.range(0.01, 22.99)];
            let b = match i % 6 {
                0 => [0.0, rng.range(0.0, 23.0)],
                1 => [37.0, rng.range(0.0, 23.0)],
                2 => [rng.range(0.0, 37.0), 0.0],
                3 => [rng.range(0.0, 37.0), 23.0],
                // Onto the top edge at a column side, along x, and onto the east edge at a row
                // side, along y: the last row or column computed before the end is the edge
                // itself, up to rounding, which must not take it out of the grid.
                4 => {
                    a = [rng.range(0.01, 5.0), rng.range(15.0, 22.99)];
                    [(30 + rng.below(7)) as f64, 23.0]
                }
                _ => {
                    a = [rng.range(29.0, 36.99), rng.range(0.01, 3.0)];
                    [37.0, (15 + rng.below(8)) as f64]
                }
            };
            let walked: Vec<usize> = CellWalk::new(&g, a, b).map(|(c, _, _)| c).collect();
            let p = exit_point(&g, a, b);
            assert!(inside(&g, p), "{a:?} → {b:?} leaves at {p:?}, outside the grid");
            let p_cell = g.index(p[0] as usize, p[1] as usize);
            if i % 6 >= 4 {
                // Those ends are cell corners: the cells also take the one that holds the end,
                // which the segment only touches there (as with any end on a cell side), and
                // none outside the grid.
                let got = ray_cells(&g, a, p, true);
                let mut want = [walked.as_slice(), &[p_cell]].concat();
                want.sort_unstable();
                want.dedup();
                assert_eq!(got, want, "{a:?} → {b:?}");
                continue;
            }
            assert_eq!(walked.last(), Some(&p_cell), "{a:?} → {b:?}");
            assert_crossed_are_walked(&g, a, p, &walked, &format!("{a:?} → {b:?}"));
        }
    }

    /// The cells of the scan labels' ray from `a` to `p` ([`super::super::fan::Fan`]), with the
    /// cell that holds p or without it (there the ray's surface), in index order.
    fn ray_cells(g: &GridSpec, a: [f64; 2], p: [f64; 2], to_end: bool) -> Vec<usize> {
        let (movable, _) = super::super::fan::tests::one_ray_marks(g, a, p, (!to_end).then_some(p));
        (0..g.len()).filter(|&c| movable[c] == 1).collect()
    }

    /// The cells up to the edge from `a` to `p`, with and without the cell that holds p, are
    /// the walk's as a set (which ends in that cell).
    fn assert_crossed_are_walked(g: &GridSpec, a: [f64; 2], p: [f64; 2], walked: &[usize], case: &str) {
        for to_end in [true, false] {
            let got = ray_cells(g, a, p, to_end);
            let mut want = walked.to_vec();
            if !to_end {
                want.pop();
            }
            want.sort_unstable();
            assert_eq!(got, want, "{case}, to the end: {to_end}");
        }
    }

    #[test]
    fn a_point_segment_visits_its_cell() {
        let g = grid();
        assert_eq!(cells(&g, [4.2, 7.9], [4.2, 7.9]), vec![(4, 7)]);
    }
}
