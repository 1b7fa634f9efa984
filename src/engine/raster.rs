//! Cell traversal of line segments and rays (the "cells on this radial line" and "cells on the
//! line segment" of Sections IV-A and IV-B).
//!
//! An exact grid walk (Amanatides and Woo): every cell the segment passes through is visited
//! once, in order, with the distances along the segment at which it enters and leaves the cell.
//! Segments are clipped to the grid first, so a ray that starts outside still labels the cells
//! it crosses inside.

use super::grid::GridSpec;

/// Visits the in-grid cells crossed by the segment a→b, in order from a, calling
/// `f(index, enter_m, exit_m)` with distances from `a` in metres.
pub fn walk_segment(grid: &GridSpec, a: [f64; 2], b: [f64; 2], mut f: impl FnMut(usize, f64, f64)) {
    let [u0, v0] = grid.cell_from_world(a);
    let [u1, v1] = grid.cell_from_world(b);
    let (du, dv) = (u1 - u0, v1 - v0);
    let len_cells = (du * du + dv * dv).sqrt();
    if !len_cells.is_finite() {
        return;
    }
    let (w, h) = (grid.width as f64, grid.height as f64);
    if len_cells == 0.0 {
        if u0 >= 0.0 && v0 >= 0.0 && u0 < w && v0 < h {
            f(grid.index(u0 as usize, v0 as usize), 0.0, 0.0);
        }
        return;
    }
    // Clip the parameter range t ∈ [0, 1] to the grid rectangle (Liang-Barsky).
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-du, u0), (du, w - u0), (-dv, v0), (dv, h - v0)] {
        if p == 0.0 {
            if q < 0.0 {
                return;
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
        return;
    }
    let to_m = len_cells * grid.cell_m;
    // Start just inside the clipped entry so that the first cell is the one being entered.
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
    // A segment crosses at most width + height + 2 cells; the bound guards against rounding.
    for _ in 0..(grid.width + grid.height + 2) {
        let t_exit = t_max_x.min(t_max_y).min(t1);
        f(grid.index(cx as usize, cy as usize), t_enter * to_m, t_exit * to_m);
        if t_exit >= t1 {
            return;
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
            return;
        }
    }
}

/// The in-grid cells crossed by a→b, in order.
pub fn segment_cells(grid: &GridSpec, a: [f64; 2], b: [f64; 2]) -> Vec<usize> {
    let mut out = Vec::new();
    walk_segment(grid, a, b, |i, _, _| out.push(i));
    out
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

    #[test]
    fn a_point_segment_visits_its_cell() {
        let g = grid();
        assert_eq!(cells(&g, [4.2, 7.9], [4.2, 7.9]), vec![(4, 7)]);
    }
}
