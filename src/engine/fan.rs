//! A scan's beams as a fan of rays from the scanner, for the scan labels of step (1) of
//! Section IV-A: each beam marks the cells it crosses before its surface movable, and the cell
//! of the surface and every cell after it to R_L obstacle (or the surface's cell alone, cut
//! there).
//!
//! One beam is one ray from the scanner to its end, walked a column at a time along its major
//! axis, against which it is no steeper than 45°: in column j it crosses the row it left
//! column j − 1 in and the row it leaves column j in, and in its last column the row it enters
//! and the row of its end. No branch on which axis the ray crosses next, the unpredictable one
//! of the general walk ([`super::raster::CellWalk`]), whose cells these are as a set: where a
//! ray passes within rounding of a cell corner the two may disagree on which of the corner's
//! cells it crosses, and where the end lies exactly on a cell side the cell that holds it is
//! the one the floor gives, which a ray arriving from the lower side only touches there and the
//! walk leaves out. The cells before the surface's cell are movable, the rest obstacle; in the
//! surface's column the cell that holds the surface is obstacle, and of the ray's cells there
//! one on the scanner's side of the surface's row is movable. The surface
//! votes' free runs are rays too, whose last cell is not marked ([`Fan::mark_free`]).
//!
//! A scan's beams are a thousand rays from one point a quarter of a degree apart, and near the
//! scanner they cross the same cells over and over (at 1 m cells and R_L = 10 m, some twenty
//! beams cross each cell 10 m out, and every beam the scanner's own). So neighbouring rays of
//! one octant (the same major axis and direction) are taken together as a bundle, and the
//! columns in which every ray of the bundle gives its cells the same label are marked once for
//! the bundle: the union of the rays' cells in such a column is the run of rows from the
//! lowest to the highest row of the bundle's outer two rays. That is exact, not a cover: each
//! ray's row in column j is `trunc(n_a + (side_j − m_a)·slope)` with the same `side_j − m_a`
//! for every ray of the bundle, which is monotone in the slope; the slopes of a bundle are
//! monotone in its order, so the outer rays hold the lowest and highest rows; and neighbouring
//! rays are kept close enough (|Δslope| ≤ 1/(2(columns + 2))) and every ray flat enough
//! (|slope| < 1 − 10⁻⁶) that neighbouring rows, of two rays or of one ray's two sides of a
//! column, differ by at most one, so that every row between the outer ones is some ray's. The
//! columns where the bundle's rays differ, the surface's column where it lies before the last
//! and the last column where it holds the surfaces, are marked ray by ray.

use super::grid::GridSpec;

/// The cell-index geometry of the rays of one major axis: the scanner's (major, minor)
/// coordinates, its column and row, the strides of a column and a row in the cell index, and
/// the last row of the grid.
#[derive(Clone, Copy, Debug)]
struct Frame {
    ma: f64,
    na: f64,
    c0: i64,
    row0: i64,
    sm: i64,
    sn: i64,
    last_row: i64,
}

/// One beam's ray from the scanner.
#[derive(Clone, Copy, Debug)]
struct Ray {
    /// The major axis: x (true) or y.
    along_x: bool,
    /// ±1: the direction of the walk along the major axis.
    step: i64,
    slope: f64,
    /// The columns before the last one: |c1 − c0|.
    columns: usize,
    /// The row of the end, in the last column.
    end_row: i64,
    /// The index of the column that holds the surface (`NO_SURFACE` for none, above every
    /// column), and its row.
    surface_column: usize,
    surface_row: i64,
}

const NO_SURFACE: usize = usize::MAX;

/// Rays flatter than this against their major axis cross at most two cells a column with room
/// for rounding.
const FLAT: f64 = 1.0 - 1e-6;

/// Where a scan's rays are marked: the allocation of the rays between scans.
#[derive(Clone, Debug, Default)]
pub struct Fan {
    spare: Vec<Ray>,
}

/// The rays of one scan, pushed beam by beam ([`Rays::push`]) and marked at once
/// ([`Fan::mark`]). A value of its own while the beams are pushed, so that the compiler keeps
/// the vector's length and capacity in registers through the beams' loop.
#[derive(Debug)]
pub struct Rays {
    frames: [Frame; 2],
    rays: Vec<Ray>,
}

impl Fan {
    /// Starts a scan from `origin` (cell coordinates). Rays may be pushed only from an origin
    /// [`super::raster::well_inside`] the grid; the scan labels begin a scan from outside it all
    /// the same, and push none.
    pub fn begin(&mut self, origin: [f64; 2], grid: &GridSpec) -> Rays {
        let (w, h) = (grid.width as i64, grid.height as i64);
        let frame = |ma: f64, na: f64, sm: i64, sn: i64, rows: i64| Frame {
            ma,
            na,
            c0: ma as i64,
            row0: na as i64,
            sm,
            sn,
            last_row: rows - 1,
        };
        let mut rays = std::mem::take(&mut self.spare);
        rays.clear();
        Rays { frames: [frame(origin[0], origin[1], 1, w, h), frame(origin[1], origin[0], w, 1, w)], rays }
    }

    /// Marks the cells of every ray of `rays` (1 in `movable` or `obstacle`, indexed like the
    /// grid). Returns how many of the rays were marked in bundles of more than one.
    pub fn mark(&mut self, rays: Rays, movable: &mut [u8], obstacle: &mut [u8]) -> usize {
        let Rays { frames, rays } = rays;
        let mut bundled = 0;
        let mut i = 0;
        while i < rays.len() {
            let first = rays[i];
            let frame = if first.along_x { frames[0] } else { frames[1] };
            let mut bundle = Bundle::new(first);
            let k = i + 1 + rays[i..].windows(2).take_while(|pair| bundle.join(&pair[0], &pair[1])).count();
            bundle.mark(&frame, &rays[i..k], movable, obstacle);
            bundled += if k - i > 1 { k - i } else { 0 };
            i = k;
        }
        self.spare = rays;
        bundled
    }

    /// [`Fan::mark`] for rays that each end at their surface ([`Rays::push_free`]), marking
    /// their movable cells alone: every cell of each ray's walk but the one it ends in.
    /// `scratch`, all 0 and indexed like the grid, takes the obstacle marks, which lie in the
    /// rays' last columns (their surfaces' column), and is all 0 again after: the two cells of
    /// each ray's last column are cleared.
    pub fn mark_free(&mut self, rays: Rays, movable: &mut [u8], scratch: &mut [u8]) {
        let frames = rays.frames;
        self.mark(rays, movable, scratch);
        for ray in &self.spare {
            let f = if ray.along_x { &frames[0] } else { &frames[1] };
            let base = (f.c0 + ray.columns as i64 * ray.step) * f.sm;
            for r in [row_in(f, ray, ray.columns), ray.end_row] {
                scratch[(base + r * f.sn) as usize] = 0;
            }
        }
    }
}

impl Rays {
    /// Adds the ray from the origin to `end` (cell coordinates, [`super::raster::inside`] the
    /// grid), with its surface at `surface` on it (the end itself for a beam cut at its
    /// surface), or none. An end may lie within rounding of an upper edge, where a beam leaves
    /// the grid ([`super::raster::exit_point`]): every row is kept at or below the grid's last.
    /// That is a guard: an end an ulp inside that edge leaves the rows between no room to round
    /// past it in any case tried (the exit point's test sends 10 000 rays onto the top and the
    /// east edge at cell corners, the tightest case), but a row one past would label a cell of
    /// another row, or index past the grid and panic, and the ends come from users' logs.
    #[inline]
    pub fn push(&mut self, end: [f64; 2], surface: Option<[f64; 2]>) {
        let frames = &self.frames;
        let along_x = (end[0] - frames[0].ma).abs() >= (end[1] - frames[0].na).abs();
        let (f, mb, nb) = if along_x { (frames[0], end[0], end[1]) } else { (frames[1], end[1], end[0]) };
        let c1 = mb as i64;
        let step = if c1 >= f.c0 { 1 } else { -1 };
        let columns = (c1 - f.c0).unsigned_abs() as usize;
        let (surface_column, surface_row) = match surface {
            None => (NO_SURFACE, 0),
            Some(h) => {
                let (mh, nh) = if along_x { (h[0], h[1]) } else { (h[1], h[0]) };
                (((mh as i64) - f.c0).unsigned_abs().min(columns as u64) as usize, nh as i64)
            }
        };
        let slope = (nb - f.na) / (mb - f.ma);
        self.rays.push(Ray { along_x, step, slope, columns, end_row: nb as i64, surface_column, surface_row });
    }

    /// A ray that ends at its surface, for [`Fan::mark_free`].
    #[inline]
    pub fn push_free(&mut self, end: [f64; 2]) {
        self.push(end, Some(end));
    }
}

/// Neighbouring rays marked together: rays of one octant with the same count of columns and
/// the same column of their surface, or none (the module's comment says when that is exact).
struct Bundle {
    first: Ray,
    /// Whether any ray may join: the first is flat enough.
    open: bool,
    /// The largest change of slope from ray to ray: 1/(2(columns + 2)).
    limit: f64,
    /// The signs of the slopes' and the end rows' changes from ray to ray, once they change.
    order: (f64, i64),
}

impl Bundle {
    fn new(first: Ray) -> Bundle {
        Bundle { first, open: first.slope.abs() < FLAT, limit: 0.5 / (first.columns + 2) as f64, order: (0.0, 0) }
    }

    /// Whether `next`, the ray after `last`, joins the bundle (and takes it in if so).
    #[inline]
    fn join(&mut self, last: &Ray, next: &Ray) -> bool {
        let first = &self.first;
        let change = next.slope - last.slope;
        let end_change = next.end_row - last.end_row;
        let joins = self.open
            && next.columns == first.columns
            && next.surface_column == first.surface_column
            && next.along_x == first.along_x
            && next.step == first.step
            && next.slope.abs() < FLAT
            && change * self.order.0 >= 0.0
            && change.abs() <= self.limit
            && end_change * self.order.1 >= 0
            && end_change.abs() <= 1;
        if joins {
            if change != 0.0 {
                self.order.0 = change.signum();
            }
            if end_change != 0 {
                self.order.1 = end_change.signum();
            }
        }
        joins
    }

    fn mark(&self, frame: &Frame, rays: &[Ray], movable: &mut [u8], obstacle: &mut [u8]) {
        let (first, last) = (&rays[0], &rays[rays.len() - 1]);
        if rays.len() == 1 {
            walk(frame, first, movable, obstacle);
            return;
        }
        // Every ray is movable before its surface's column and obstacle after it, and crosses
        // its own cells in that column.
        let (surface, columns) = (first.surface_column, first.columns);
        union(frame, first, last, 0, surface.min(columns), movable);
        let last_column = match surface {
            NO_SURFACE => Some(&mut *movable),
            s if s < columns => {
                union(frame, first, last, surface + 1, columns, obstacle);
                for ray in rays {
                    column(frame, ray, s, movable, obstacle);
                }
                Some(&mut *obstacle)
            }
            _ => None,
        };
        // The last column, with the rows the rays enter it in and the rows of their ends: each
        // set runs without a gap from its first ray's row to its last one's (the end rows by
        // `join`), and the two meet when the first ray's two rows do.
        let entered = (row_in(frame, first, columns), row_in(frame, last, columns));
        let ends = (first.end_row, last.end_row);
        match last_column {
            Some(marks) if (entered.0 - ends.0).abs() <= 1 => {
                let low = entered.0.min(entered.1).min(ends.0).min(ends.1);
                let high = entered.0.max(entered.1).max(ends.0).max(ends.1);
                let base = (frame.c0 + columns as i64 * first.step) * frame.sm;
                for r in low..=high {
                    marks[(base + r * frame.sn) as usize] = 1;
                }
            }
            _ => {
                for ray in rays {
                    column(frame, ray, columns, movable, obstacle);
                }
            }
        }
    }
}

/// The row a ray leaves column j in (j below its column count).
#[inline(always)]
fn row(frame: &Frame, ray: &Ray, j: usize) -> i64 {
    // A column c is left at its side c + 1 going up, at c going down (whole numbers, which an
    // f64 counts exactly).
    let side = (frame.c0 + j as i64 * ray.step + i64::from(ray.step > 0)) as f64;
    ((frame.na + (side - frame.ma) * ray.slope) as i64).min(frame.last_row)
}

/// The row a ray enters column j in.
#[inline(always)]
fn row_in(frame: &Frame, ray: &Ray, j: usize) -> i64 {
    if j == 0 { frame.row0 } else { row(frame, ray, j - 1) }
}

/// Marks one ray's cells in its column j (at most its column count).
#[inline(always)]
fn column(frame: &Frame, ray: &Ray, j: usize, movable: &mut [u8], obstacle: &mut [u8]) {
    let entered = row_in(frame, ray, j);
    let left = if j == ray.columns { ray.end_row } else { row(frame, ray, j) };
    let base = (frame.c0 + j as i64 * ray.step) * frame.sm;
    let (a, b) = ((base + entered * frame.sn) as usize, (base + left * frame.sn) as usize);
    if j < ray.surface_column {
        movable[a] = 1;
        movable[b] = 1;
    } else if j > ray.surface_column {
        obstacle[a] = 1;
        obstacle[b] = 1;
    } else {
        // The surface's column. The cell that holds the surface is obstacle, and of the ray's
        // cells here one on the scanner's side of the surface's row is movable, one in it or
        // past it obstacle (the rows run from the scanner's to the end's).
        let surface = ray.surface_row;
        // The rule below where the ray holds the surface's row, in fewer steps: the entered
        // cell is movable unless it holds the surface, the cell left always obstacle.
        if entered == surface || left == surface {
            obstacle[b] = 1;
            if entered == surface || a == b {
                obstacle[a] = 1;
            } else {
                movable[a] = 1;
            }
        } else {
            // A surface exactly on a cell corner, which the ray's rows rounded to pass on its
            // other side: the surface's cell is the obstacle all the same.
            let surface = surface.clamp(0, frame.last_row);
            obstacle[(base + surface * frame.sn) as usize] = 1;
            let up = ray.end_row > frame.row0;
            for (cell, r) in [(a, entered), (b, left)] {
                if (up && r < surface) || (!up && r > surface) {
                    movable[cell] = 1;
                } else {
                    obstacle[cell] = 1;
                }
            }
        }
    }
}

/// Marks every cell of one ray.
fn walk(frame: &Frame, ray: &Ray, movable: &mut [u8], obstacle: &mut [u8]) {
    for j in 0..=ray.columns {
        column(frame, ray, j, movable, obstacle);
    }
}

/// Marks the cells of the columns `from..to` that the rays from `first` to `last` cross (all
/// below every ray's column count).
#[inline]
fn union(frame: &Frame, first: &Ray, last: &Ray, from: usize, to: usize, marks: &mut [u8]) {
    let stride = first.step * frame.sm;
    let mut base = (frame.c0 + from as i64 * first.step) * frame.sm;
    let (a, b) = (row_in(frame, first, from), row_in(frame, last, from));
    let (mut low, mut high) = (a.min(b), a.max(b));
    for j in from..to {
        let (a, b) = (row(frame, first, j), row(frame, last, j));
        let (lo, hi) = (a.min(b), a.max(b));
        for r in low.min(lo)..=high.max(hi) {
            marks[(base + r * frame.sn) as usize] = 1;
        }
        (low, high) = (lo, hi);
        base += stride;
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::engine::raster::{exit_point, inside, well_inside};
    use crate::rng::Rng;

    /// The movable and obstacle marks (indexed like `grid`) of the one ray of a fan from
    /// `origin` to `end` with its surface at `surface`, or none.
    pub(crate) fn one_ray_marks(
        grid: &GridSpec,
        origin: [f64; 2],
        end: [f64; 2],
        surface: Option<[f64; 2]>,
    ) -> (Vec<u8>, Vec<u8>) {
        let mut fan = Fan::default();
        let mut rays = fan.begin(origin, grid);
        rays.push(end, surface);
        let (mut movable, mut obstacle) = (vec![0u8; grid.len()], vec![0u8; grid.len()]);
        fan.mark(rays, &mut movable, &mut obstacle);
        (movable, obstacle)
    }

    /// Every ray marked on its own, for comparison with the bundles.
    fn one_by_one(rays: &Rays, movable: &mut [u8], obstacle: &mut [u8]) {
        let frames = rays.frames;
        for ray in &rays.rays {
            let frame = if ray.along_x { frames[0] } else { frames[1] };
            walk(&frame, ray, movable, obstacle);
        }
    }

    #[test]
    fn a_surface_on_a_cell_corner_is_the_obstacle_of_its_cell() {
        // Rays from lattice points along lattice directions, with their surfaces on the
        // lattice points they pass, the corners of four cells, up to rounding: the ray's rows
        // there may round to either side of the corner, and the cell that holds the surface is
        // the obstacle whichever they take, with no cell both movable and obstacle.
        let grid = GridSpec { min_x: 0.0, min_y: 0.0, cell_m: 1.0, width: 40, height: 40 };
        let (mut cases, mut passed_beside) = (0, 0);
        for (ox, oy) in (1..39).flat_map(|x| (1..39).map(move |y| (x, y))) {
            for (dx, dy) in [(-4, 1), (4, -1), (3, 2), (-2, -3), (5, -3), (-1, 5), (7, 4), (1, 1)] {
                for k in 1..=2 {
                    let origin = [f64::from(ox), f64::from(oy)];
                    let length = f64::from(dx * dx + dy * dy).sqrt();
                    // Surfaces within R_L = 10 m.
                    if f64::from(k) * length > 10.0 {
                        continue;
                    }
                    // Both points along the beam's unit direction, as the labels compute them:
                    // the surface on the corner up to rounding.
                    let d = [f64::from(dx) / length, f64::from(dy) / length];
                    let at = |t: f64| [origin[0] + d[0] * t, origin[1] + d[1] * t];
                    let (end, surface) = (at(10.0), at(f64::from(k) * length));
                    if !well_inside(&grid, end) {
                        continue;
                    }
                    let cell = grid.index(surface[0] as usize, surface[1] as usize);
                    let marks = |surface: Option<[f64; 2]>| one_ray_marks(&grid, origin, end, surface);
                    let (movable, obstacle) = marks(Some(surface));
                    let case = format!("from {origin:?} along ({dx}, {dy}), surface at {surface:?}");
                    assert_eq!(obstacle[cell], 1, "{case}: the surface's cell is the obstacle");
                    assert!(movable.iter().zip(&obstacle).all(|(&m, &o)| m + o < 2), "{case}: a cell both");
                    // Whether the ray's own cells, with no surface, hold the surface's cell.
                    passed_beside += usize::from(marks(None).0[cell] == 0);
                    cases += 1;
                }
            }
        }
        // The rows rounded past the corner on its other side in some of the cases.
        println!("{passed_beside} of {cases} rays passed beside their surface's cell");
        assert!(passed_beside > 0, "{passed_beside} of {cases}");
    }

    #[test]
    fn bundles_mark_the_cells_of_their_rays_one_by_one() {
        // Fans of 1081 rays over 270° (and finer and coarser ones, down to gaps of cells between
        // rays) from scanners anywhere on a grid of 1 m cells, ends at R_L 10 m or 30 m or at
        // surfaces, surfaces at random distances, in runs along walls and with no return, rays
        // cut where they leave the grid: the bundles mark exactly the cells the rays do one by
        // one, movable and obstacle.
        let grid = GridSpec { min_x: 0.0, min_y: 0.0, cell_m: 1.0, width: 90, height: 80 };
        let mut rng = Rng::new(5);
        let (mut rays, mut bundled, mut leaving) = (0, 0, 0);
        for case in 0..400 {
            let origin = [rng.range(0.5, 89.5), rng.range(0.5, 79.5)];
            let r_l = if case % 2 == 0 { 10.0 } else { 30.0 };
            let beams = [1081, 361, 2161, 61][case % 4];
            let (start, span) = (rng.range(-3.2, 3.2), rng.range(1.0, 4.7));
            let cut = case % 5 == 3;
            let mut fan = Fan::default();
            let mut pushed = fan.begin(origin, &grid);
            let mut wall = rng.range(0.5, r_l);
            for j in 0..beams {
                let a = start + span * j as f64 / (beams - 1) as f64;
                let d = [libm::cos(a), libm::sin(a)];
                // Walls: a surface distance that drifts, jumps now and then, or is missing.
                if rng.below(40) == 0 {
                    wall = rng.range(0.5, r_l);
                }
                wall = (wall + rng.range(-0.05, 0.05)).clamp(0.3, r_l);
                let at = |t: f64| [origin[0] + d[0] * t, origin[1] + d[1] * t];
                let (end, surface) = match rng.below(6) {
                    0 => (at(r_l), None),
                    _ if cut => (at(wall), Some(at(wall))),
                    _ => (at(r_l), Some(at(wall))),
                };
                // A ray that leaves the grid ends where it does, with no surface outside it.
                if inside(&grid, end) {
                    pushed.push(end, surface);
                } else {
                    leaving += 1;
                    pushed.push(exit_point(&grid, origin, end), surface.filter(|&h| !cut && inside(&grid, h)));
                }
            }
            let (mut movable, mut obstacle) = (vec![0u8; grid.len()], vec![0u8; grid.len()]);
            one_by_one(&pushed, &mut movable, &mut obstacle);
            let (mut bundle_movable, mut bundle_obstacle) = (vec![0u8; grid.len()], vec![0u8; grid.len()]);
            rays += pushed.rays.len();
            bundled += fan.mark(pushed, &mut bundle_movable, &mut bundle_obstacle);
            assert!(movable == bundle_movable, "movable cells differ (case {case})");
            assert!(obstacle == bundle_obstacle, "obstacle cells differ (case {case})");
            assert!(movable.contains(&1), "the rays cross cells (case {case})");
        }
        // Most rays came in bundles (the test is of them), some on their own, and some left
        // the grid.
        println!("{bundled} of {rays} rays in bundles, {leaving} leaving the grid");
        assert!(bundled > rays / 2 && bundled < rays, "{bundled} of {rays} rays in bundles");
        assert!(leaving > rays / 20, "{leaving} of {rays} rays leaving the grid");
    }
}
