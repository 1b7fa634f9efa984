//! Labelling from position and LRS logs (Section IV-A, steps (1)–(4)).
//!
//! (1) Each beam of a scan labels the cells within d_h of the scanner "movable" and the cells
//! from d_h to R_L "obstacle" (buildings are thick, so what lies behind a surface is likely
//! obstacle too). (2) The segment between P_i^(k−1) and P_i^k is "movable". (3)–(4) Every
//! labelled cell then adds e(Δx, Δy) of Eq. 1 to the layer of its indoor/outdoor flag; that
//! spreading is the convolution in [`super::layers`], so here a label is one count in a channel.
//! A cell is labelled at most once per log (a label is set membership), which a per-cell stamp
//! enforces without clearing anything between logs.
//!
//! A scan's 1081 beams cross the cells near the scanner over and over (about 10 000 cells
//! walked for a few hundred labelled at 1 m cells and R_L = 10 m), so the beams only mark the
//! cells they cross, as the rays of a [`Fan`] that marks the columns neighbouring rays share
//! once, and the scan's marks are collected once, in the box R_L around the scanner that holds
//! its beams, when the scan is done: the same set of cells as labelling each crossing, in raster
//! order instead of the walks' (the delta sorts and sums them anyway).
//!
//! Beams: a range of 0 or less or at or beyond the scanner's reach (no return), or beyond R_L,
//! labels the whole R_L "movable"; a range that is not finite is no measurement and labels
//! nothing.

use super::fan::{Fan, Rays};
use super::grid::GridSpec;
use super::layers::{Channel, DeltaBuilder, KernelBank, Layer, UNIT};
use super::raster::{CellWalk, exit_point, inside, pow2_reciprocal, walk_segment, well_inside};
use super::window::{PositionLog, ScanPose};
use crate::drill::Scan;
use std::collections::HashMap;

/// What a method labels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelRules {
    /// Use LRS beams at all.
    pub lrs: bool,
    /// Paper: obstacle from d_h to R_L. Occupancy grid: only the cell of the hit.
    pub obstacle_to_range: bool,
    pub trajectories: bool,
    pub comm: bool,
    /// Use indoor (PDR) logs.
    pub indoor: bool,
    /// Longer steps between windows are position glitches, not walks.
    pub max_step_m: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LrsParams {
    /// R_L.
    pub max_range_m: f64,
    /// The scanner's own reach: ranges at or beyond it are "no return", as are 0 and less.
    pub reach_m: f64,
}

/// What one beam measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Beam {
    /// A surface at this distance (≤ R_L).
    Hit(f64),
    /// Free space up to R_L.
    Clear,
    /// No measurement.
    Invalid,
}

impl LrsParams {
    pub fn classify(&self, range_m: f32) -> Beam {
        let r = range_m as f64;
        // The common case first, with the comparisons of `surface_m`: a return within reach.
        // (Matching on `surface_m` itself costs its finiteness test and its Option on every
        // beam, 0.05 G instructions on the standard drill.)
        if r > 0.0 && r < self.reach_m {
            // A range is an f32: one logged as R_L itself (10.1 m) reads as the f32 nearest it,
            // which may lie just past R_L as an f64, and is a surface at R_L all the same.
            if r <= self.max_range_m || range_m <= self.max_range_m as f32 {
                // (r is a number here: the smaller of the two without `min`'s test for NaN.)
                Beam::Hit(if r < self.max_range_m { r } else { self.max_range_m })
            } else {
                Beam::Clear
            }
        } else if r.is_finite() {
            // 0 (or less) is how a scanner, and the simulator, log "no return" (docs/formats.md);
            // a return at or beyond the reach is none either.
            Beam::Clear
        } else {
            Beam::Invalid
        }
    }

    /// The distance of the surface a beam returned from, within R_L or beyond it: None for no
    /// return (at or beyond the scanner's reach) and no measurement.
    pub fn surface_m(&self, range_m: f32) -> Option<f64> {
        let r = range_m as f64;
        (r.is_finite() && r > 0.0 && r < self.reach_m).then_some(r)
    }
}

/// Beam directions relative to the scanner, cached per scan geometry.
#[derive(Clone, Debug, Default)]
pub struct BeamTable {
    tables: HashMap<(u64, u64, usize), Vec<[f64; 2]>>,
}

impl BeamTable {
    /// Unit vectors of every beam relative to the scanner (the heading 0).
    pub fn relative(&mut self, scan: &Scan) -> &[[f64; 2]] {
        let key = (scan.angle_min_rad.to_bits(), scan.angle_step_rad.to_bits(), scan.ranges_m.len());
        self.tables.entry(key).or_insert_with(|| {
            (0..scan.ranges_m.len())
                .map(|j| {
                    let a = scan.angle_min_rad + j as f64 * scan.angle_step_rad;
                    [libm::cos(a), libm::sin(a)]
                })
                .collect()
        })
    }

    /// Unit vectors of every beam in the drill frame for a scan at heading `yaw_rad`.
    pub fn directions(&mut self, scan: &Scan, yaw_rad: f64, out: &mut Vec<[f64; 2]>) {
        let turn = Turn::new(yaw_rad);
        out.clear();
        out.extend(self.relative(scan).iter().map(|&v| turn.apply(v)));
    }
}

/// A heading's rotation, as every user of a scan's beams turns their relative directions.
#[derive(Clone, Copy, Debug)]
pub struct Turn {
    cos: f64,
    sin: f64,
}

impl Turn {
    pub fn new(yaw_rad: f64) -> Turn {
        Turn { cos: libm::cos(yaw_rad), sin: libm::sin(yaw_rad) }
    }

    #[inline]
    pub fn apply(self, [x, y]: [f64; 2]) -> [f64; 2] {
        [self.cos * x - self.sin * y, self.sin * x + self.cos * y]
    }
}

/// Collects the labels of one log at a time into a window's delta.
#[derive(Debug)]
pub struct Labeler {
    pub grid: GridSpec,
    stamp: u32,
    movable_stamp: Vec<u32>,
    obstacle_stamp: Vec<u32>,
    /// For comm obstacle labels: the largest p(d) amount given to a cell in this log.
    obstacle_amount: Vec<u32>,
    movable: Vec<(usize, Channel)>,
    obstacle: Vec<(usize, Channel)>,
    /// The cells the scan being labelled crosses (1), movable and obstacle: its rays' marks,
    /// made when the scan's beams are all in (`Fan::mark`), and the clipped walks', made as
    /// they go; all 0 between scans.
    scan_movable: Vec<u8>,
    scan_obstacle: Vec<u8>,
    beams: BeamTable,
    dirs: Vec<[f64; 2]>,
    fan: Fan,
}

impl Labeler {
    pub fn new(grid: GridSpec) -> Labeler {
        let n = grid.len();
        Labeler {
            grid,
            stamp: 0,
            movable_stamp: vec![0; n],
            obstacle_stamp: vec![0; n],
            obstacle_amount: vec![0; n],
            movable: Vec::new(),
            obstacle: Vec::new(),
            scan_movable: vec![0; n],
            scan_obstacle: vec![0; n],
            beams: BeamTable::default(),
            dirs: Vec::new(),
            fan: Fan::default(),
        }
    }

    /// The beam directions the scan labels take, for the other users of a scan's beams (the
    /// surface votes, the scan normals and the weight filter's beam cells), which take the same
    /// ones.
    pub fn beams(&mut self) -> &mut BeamTable {
        &mut self.beams
    }

    /// Starts a new log: earlier labels no longer count as "already labelled".
    pub fn begin_log(&mut self) {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.movable_stamp.iter_mut().for_each(|s| *s = 0);
            self.obstacle_stamp.iter_mut().for_each(|s| *s = 0);
            self.stamp = 1;
        }
        self.movable.clear();
        self.obstacle.clear();
    }

    #[inline]
    pub fn label_movable(&mut self, cell: usize, channel: Channel) {
        if self.movable_stamp[cell] != self.stamp {
            self.movable_stamp[cell] = self.stamp;
            self.movable.push((cell, channel));
        }
    }

    /// An obstacle label of `amount` fixed-point units; a cell labelled twice in one log keeps
    /// the larger amount.
    pub fn label_obstacle(&mut self, cell: usize, channel: Channel, amount: u32) {
        if self.obstacle_stamp[cell] != self.stamp {
            self.obstacle_stamp[cell] = self.stamp;
            self.obstacle_amount[cell] = amount;
            self.obstacle.push((cell, channel));
        } else if amount > self.obstacle_amount[cell] {
            self.obstacle_amount[cell] = amount;
        }
    }

    /// [`Labeler::label_obstacle`] with the largest amount, [`UNIT`]: a cell already labelled
    /// in this log cannot get more.
    #[inline]
    pub fn label_obstacle_full(&mut self, cell: usize, channel: Channel) {
        if self.obstacle_stamp[cell] != self.stamp {
            self.obstacle_stamp[cell] = self.stamp;
            self.obstacle_amount[cell] = UNIT;
            self.obstacle.push((cell, channel));
        }
    }

    /// Moves this log's labels into the delta: movable labels to the movable twin of the
    /// obstacle channel they were given.
    pub fn end_log(&mut self, delta: &mut DeltaBuilder) {
        for &(cell, ch) in &self.movable {
            delta.add(ch, cell, UNIT);
        }
        for &(cell, ch) in &self.obstacle {
            delta.add(ch, cell, self.obstacle_amount[cell]);
        }
        self.movable.clear();
        self.obstacle.clear();
    }

    /// Step (1) for one scan placed at `pose` (with `yaw_rad` possibly corrected).
    pub fn label_scan(
        &mut self,
        scan: &Scan,
        xy: [f64; 2],
        yaw_rad: f64,
        lrs: &LrsParams,
        obstacle_to_range: bool,
        channels: (Channel, Channel),
    ) {
        self.label_beams(scan, scan.ranges_m.iter(), xy, yaw_rad, lrs, obstacle_to_range, channels);
    }

    /// [`Labeler::label_scan`] with the scan's ranges already decoded (`ranges`, as
    /// `scan.ranges_m` holds them): the same labels.
    #[allow(clippy::too_many_arguments)]
    pub fn label_decoded_scan(
        &mut self,
        scan: &Scan,
        ranges: &[f32],
        xy: [f64; 2],
        yaw_rad: f64,
        lrs: &LrsParams,
        obstacle_to_range: bool,
        channels: (Channel, Channel),
    ) {
        self.label_beams(scan, ranges.iter().copied(), xy, yaw_rad, lrs, obstacle_to_range, channels);
    }

    #[allow(clippy::too_many_arguments)]
    fn label_beams(
        &mut self,
        scan: &Scan,
        ranges: impl Iterator<Item = f32>,
        xy: [f64; 2],
        yaw_rad: f64,
        lrs: &LrsParams,
        obstacle_to_range: bool,
        channels: (Channel, Channel),
    ) {
        let grid = self.grid;
        // The beams' ends in cell coordinates: a multiplication by the reciprocal of a cell
        // that is a power of two (then exactly the division), a division otherwise. One loop
        // each, so that the one does not compute the other's arithmetic and select (which the
        // compiler does with a single loop, a division of every end on the way).
        let rules = (lrs, obstacle_to_range, channels);
        match pow2_reciprocal(grid.cell_m) {
            Some(inv) => {
                let coords = move |p: [f64; 2]| [(p[0] - grid.min_x) * inv, (p[1] - grid.min_y) * inv];
                self.label_rays(scan, ranges, xy, yaw_rad, rules, coords)
            }
            None => self.label_rays(scan, ranges, xy, yaw_rad, rules, move |p| grid.cell_from_world(p)),
        }
    }

    /// [`Labeler::label_beams`] with `coords` converting points to cell coordinates.
    fn label_rays(
        &mut self,
        scan: &Scan,
        ranges: impl Iterator<Item = f32>,
        xy: [f64; 2],
        yaw_rad: f64,
        (lrs, obstacle_to_range, channels): (&LrsParams, bool, (Channel, Channel)),
        coords: impl Fn([f64; 2]) -> [f64; 2],
    ) {
        let mut dirs = std::mem::take(&mut self.dirs);
        self.beams.directions(scan, yaw_rad, &mut dirs);
        let grid = self.grid;
        let r_l = lrs.max_range_m;
        // Every beam starts at the scanner.
        let origin = coords(xy);
        let origin_inside = well_inside(&grid, origin);
        // Slices, whose bounds stay in registers past the stores through them.
        let (movable, obstacle) = (self.scan_movable.as_mut_slice(), self.scan_obstacle.as_mut_slice());
        // (From a scanner outside the grid no beam is a ray.)
        let mut rays = self.fan.begin(origin, &grid);
        for (range, d) in ranges.zip(&dirs) {
            // The surface's distance (infinite for none), whether there is one, and whether the
            // beam ends there.
            let (hit, seen, cut) = match lrs.classify(range) {
                Beam::Invalid => continue,
                Beam::Clear => (f64::INFINITY, false, false),
                Beam::Hit(r) => (r, true, !obstacle_to_range),
            };
            let end = if cut { hit } else { r_l };
            let b = coords([xy[0] + d[0] * end, xy[1] + d[1] * end]);
            let surface = || coords([xy[0] + d[0] * hit, xy[1] + d[1] * hit]);
            if origin_inside && well_inside(&grid, b) {
                // Nearly every beam lies inside the grid: a ray of the scan's fan, whose cells
                // are those of the clipped walk (`mark_clipped_beam`) taken as sets a column at
                // a time, up to the rounding at a cell corner. Movable: the cells before the
                // surface (all of them to R_L when there is none). Obstacle: the cell that
                // holds the surface, and by the paper's rule every cell after it to R_L. (The
                // branch below with an end well inside: no exit point, and a surface between
                // the two ends inside too. Taken first, it saves 0.056 G instructions of the
                // standard drill's 4.715 G.)
                let surface = match (seen, cut) {
                    (false, _) => None,
                    (true, true) => Some(b),
                    (true, false) => Some(surface()),
                };
                rays.push(b, surface);
                continue;
            }
            if origin_inside && b[0].is_finite() && b[1].is_finite() {
                // A beam that leaves the grid, or ends within rounding of its edges: the same
                // ray up to where it leaves (the walk's cells, clipped to the grid), with no
                // surface where that lies outside (a surface exactly on an upper edge is
                // outside: the walk made its cell the obstacle or not by rounding).
                let leaves = !inside(&grid, b);
                let p = if leaves { exit_point(&grid, origin, b) } else { b };
                let surface = if !seen || (cut && leaves) {
                    None
                } else if cut {
                    Some(b)
                } else {
                    Some(surface()).filter(|&h| inside(&grid, h))
                };
                rays.push(p, surface);
                continue;
            }
            mark_clipped_beam(&grid, origin, b, (hit, end), movable, obstacle);
        }
        self.fan.mark(rays, movable, obstacle);
        self.dirs = dirs;
        self.collect_scan(origin, r_l, channels);
    }

    /// The marks of the cells a scan's walks cross movable, for [`Labeler::collect_scan`]: all
    /// 0 between scans.
    pub fn movable_marks(&mut self) -> &mut [u8] {
        &mut self.scan_movable
    }

    /// Starts the rays of a scanner at `origin` (cell coordinates, [`well_inside`] the grid)
    /// whose cells but the last one are movable (the surface votes' free runs), for
    /// [`Labeler::mark_free_runs`].
    pub fn free_runs(&mut self, origin: [f64; 2]) -> Rays {
        self.fan.begin(origin, &self.grid)
    }

    /// Marks the cells of the free runs `rays` movable, for [`Labeler::collect_scan`].
    pub fn mark_free_runs(&mut self, rays: Rays) {
        self.fan.mark_free(rays, &mut self.scan_movable, &mut self.scan_obstacle);
    }

    /// Labels the cells a scan's walks marked, and clears the marks, for walks from `origin` (in
    /// cell coordinates) that end within `r_l` of it. Every cell they cross lies in the box of
    /// their ends, so within r_l of the origin and a cell for the rounding of the ends, widened
    /// by a cell for the rounding of the walks' rows (the cells are those of the walks, whose
    /// columns and rows run from one end's to the other's); outside the grid there is nothing
    /// to collect, and from an origin that is not a number no walk marks anything. A scan's
    /// obstacle labels are all a full UNIT, so a cell already labelled in this log keeps what
    /// it has.
    pub fn collect_scan(&mut self, origin: [f64; 2], r_l: f64, (obstacle_ch, movable_ch): (Channel, Channel)) {
        let grid = self.grid;
        // An R_L that is not a number, or negative, bounds nothing: then the whole grid. The
        // box is kept within a few cells of the grid (collecting clips it to the grid), so that
        // an endless R_L from a scanner at a position still gives one.
        let reach = r_l / grid.cell_m + 1.0;
        let reach = if reach >= 1.0 { reach } else { f64::INFINITY };
        let near = |c: f64, cells: usize| c.clamp(-2.0, cells as f64 + 2.0);
        let lo = [near(origin[0] - reach, grid.width), near(origin[1] - reach, grid.height)];
        let hi = [near(origin[0] + reach, grid.width), near(origin[1] + reach, grid.height)];
        let span = |lo: f64, hi: f64, cells: usize| {
            // Ends that are not finite cross no cell (the walk of such a segment is empty).
            if !(lo.is_finite() && hi.is_finite()) {
                return None;
            }
            let first = (lo.floor() - 1.0).max(0.0);
            let last = (hi.floor() + 1.0).min(cells as f64 - 1.0);
            // Also empty for a box wholly outside the grid.
            (first <= last).then_some(first as usize..=last as usize)
        };
        let (Some(columns), Some(rows)) = (span(lo[0], hi[0], grid.width), span(lo[1], hi[1], grid.height)) else {
            return;
        };
        for row in rows {
            for cell in grid.index(*columns.start(), row)..=grid.index(*columns.end(), row) {
                if self.scan_movable[cell] != 0 {
                    self.scan_movable[cell] = 0;
                    self.label_movable(cell, movable_ch);
                }
                if self.scan_obstacle[cell] != 0 {
                    self.scan_obstacle[cell] = 0;
                    self.label_obstacle_full(cell, obstacle_ch);
                }
            }
        }
    }

    /// Step (2): the walked segment is movable.
    pub fn label_path(&mut self, a: [f64; 2], b: [f64; 2], movable_ch: Channel) {
        let grid = self.grid;
        walk_segment(&grid, a, b, |cell, _, _| self.label_movable(cell, movable_ch));
    }
}

/// Marks the cells of a beam from a scanner outside the grid (or within rounding of its
/// edges), walked and clipped: no ray of a [`Fan`], whose rays start well inside the grid. Out
/// of line, so that its code does not crowd the loop of the fan's beams.
#[inline(never)]
fn mark_clipped_beam(
    grid: &GridSpec,
    origin: [f64; 2],
    b: [f64; 2],
    (hit, end): (f64, f64),
    movable: &mut [u8],
    obstacle: &mut [u8],
) {
    // (A beam whose end is not a number crosses nothing.)
    let walk = CellWalk::new(grid, origin, b);
    // Movable: the cells the beam leaves before its surface, exit ≤ hit. A beam whose
    // walk ends at its surface (cut there, or a surface at R_L) leaves the cell it ends
    // in at its own end, hit up to rounding: that cell is the obstacle, so its exit is
    // compared with the walk's length instead.
    let free_below = if hit.is_finite() && hit >= end { walk.length_m() } else { hit.next_up() };
    for (cell, _enter, exit) in walk {
        if exit < free_below {
            movable[cell] = 1;
        } else {
            obstacle[cell] = 1;
        }
    }
}

/// The (obstacle, movable) channels for a log with this position.
pub fn channels_for(indoor: bool, sigma_m: f64, kernels: &KernelBank) -> (Channel, Channel) {
    if indoor {
        let b = kernels.indoor_bin(sigma_m);
        (Channel::Layer(Layer::InPo, b), Channel::Layer(Layer::InPm, b))
    } else {
        (Channel::Layer(Layer::Po, 0), Channel::Layer(Layer::Pm, 0))
    }
}

/// Labels one node's position+LRS log of one window (steps (1) and (2)). `decoded` is one of
/// its scans (an index into `scans`) with its ranges decoded already, if the caller has them.
#[allow(clippy::too_many_arguments)]
pub fn label_node_window(
    labeler: &mut Labeler,
    scans: &[Scan],
    decoded: Option<(usize, &[f32])>,
    poses: &[ScanPose],
    previous: Option<&PositionLog>,
    current: Option<&PositionLog>,
    rules: &LabelRules,
    lrs: &LrsParams,
    kernels: &KernelBank,
    delta: &mut DeltaBuilder,
) {
    labeler.begin_log();
    // Labels take the flag of P_i^k; a scan from a window whose position is unknown keeps the
    // flag of its own pose.
    let flag = |indoor: bool, sigma: f64| match current {
        Some(p) => channels_for(p.indoor, p.sigma_m, kernels),
        None => channels_for(indoor, sigma, kernels),
    };
    if rules.lrs {
        for pose in poses {
            if pose.indoor && !rules.indoor {
                continue;
            }
            let Some(scan) = scans.get(pose.scan) else { continue };
            let ch = flag(pose.indoor, pose.sigma_m);
            match decoded {
                Some((i, ranges)) if i == pose.scan && ranges.len() == scan.ranges_m.len() => {
                    labeler.label_decoded_scan(scan, ranges, pose.xy, pose.yaw_rad, lrs, rules.obstacle_to_range, ch)
                }
                _ => labeler.label_scan(scan, pose.xy, pose.yaw_rad, lrs, rules.obstacle_to_range, ch),
            }
        }
    }
    if rules.trajectories
        && let (Some(a), Some(b)) = (previous, current)
        && (rules.indoor || !b.indoor)
    {
        let len = ((a.xy[0] - b.xy[0]).powi(2) + (a.xy[1] - b.xy[1]).powi(2)).sqrt();
        if len <= rules.max_step_m {
            labeler.label_path(a.xy, b.xy, channels_for(b.indoor, b.sigma_m, kernels).1);
        }
    }
    labeler.end_log(delta);
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::drill::Ranges;
    use crate::engine::raster::cell_coords;
    use crate::rng::Rng;

    /// The grid of the one-beam tests: 60 m × 40 m of 1 m cells around the origin.
    pub(crate) const BEAM_GRID: GridSpec = GridSpec { min_x: -30.0, min_y: -20.0, cell_m: 1.0, width: 60, height: 40 };

    /// A scanner position well inside [`BEAM_GRID`], so that beams up to 10 m stay in it.
    pub(crate) fn beam_origin(rng: &mut Rng) -> [f64; 2] {
        [rng.range(-15.0, 15.0), rng.range(-8.0, 8.0)]
    }

    /// A scanner up to 5 m west of [`BEAM_GRID`], facing into it (within 70° of east), so that
    /// its beams are clipped to the grid and labelled by the walk.
    fn west_of_grid(rng: &mut Rng) -> ([f64; 2], f64) {
        ([rng.range(-35.0, -30.01), rng.range(-15.0, 15.0)], rng.range(-1.2, 1.2))
    }

    /// A scan of one beam along the heading, of `range_m`.
    pub(crate) fn one_beam_scan(yaw_rad: f64, range_m: f32) -> Scan {
        Scan {
            t_s: 0.0,
            node: 0,
            yaw_rad,
            pitch_rad: 0.0,
            roll_rad: 0.0,
            angle_min_rad: 0.0,
            angle_step_rad: 0.0,
            ranges_m: Ranges::from(vec![range_m]),
            xy: None,
        }
    }

    const LRS: LrsParams = LrsParams { max_range_m: 10.0, reach_m: 30.0 };
    const CHANNELS: (Channel, Channel) = (Channel::Layer(Layer::Po, 0), Channel::Layer(Layer::Pm, 0));

    /// The movable and the obstacle cells one beam labels, and its walk's (cell, enter, exit).
    type Labels = (Vec<usize>, Vec<usize>, Vec<(usize, f64, f64)>);

    /// The labels of one beam from `xy` at heading `yaw_rad`, and the walk the labeller takes.
    fn one_beam(grid: GridSpec, xy: [f64; 2], yaw_rad: f64, range_m: f32, to_range: bool) -> Labels {
        let scan = one_beam_scan(yaw_rad, range_m);
        let mut labeler = Labeler::new(grid);
        labeler.begin_log();
        labeler.label_scan(&scan, xy, yaw_rad, &LRS, to_range, CHANNELS);
        // The beam of angle 0 turned by the heading: the labeller's direction, bit for bit.
        let d = [libm::cos(yaw_rad), libm::sin(yaw_rad)];
        let r = scan.ranges_m.iter().next().map_or(f64::NAN, f64::from);
        let end = if to_range { LRS.max_range_m } else { r };
        let b = [xy[0] + d[0] * end, xy[1] + d[1] * end];
        let walked = CellWalk::new(&grid, cell_coords(&grid, xy), cell_coords(&grid, b)).collect();
        // Labels are sets: in cell order.
        let cells = |labels: &[(usize, Channel)]| {
            let mut cells: Vec<usize> = labels.iter().map(|&(c, _)| c).collect();
            cells.sort_unstable();
            cells
        };
        (cells(&labeler.movable), cells(&labeler.obstacle), walked)
    }

    #[test]
    fn a_beam_cut_at_its_surface_makes_the_cell_it_ends_in_the_obstacle() {
        // The occupancy-grid rule: the cells before the hit are free and the hit's cell is
        // occupied. Beams inside the grid at any angle (labelled by columns); one in three from
        // a scanner outside it (labelled by the clipped walk, whose last exit comes out at or
        // below the range about half the time); one in three from anywhere on the grid, so that
        // some leave it, and half of those end within rounding of its east edge.
        let grid = BEAM_GRID;
        let mut rng = Rng::new(17);
        let mut exits_at_or_below = 0;
        for i in 0..30_000 {
            let outside = i % 3 == 1;
            let range = rng.range(0.05, 9.9) as f32;
            let (xy, yaw) = match i % 6 {
                1 | 4 => west_of_grid(&mut rng),
                2 => ([rng.range(-29.9, 29.9), rng.range(-19.9, 19.9)], rng.range(-3.2, 3.2)),
                5 => {
                    let yaw = rng.range(-1.2, 1.2);
                    let east = grid.min_x + grid.width as f64 * grid.cell_m - 4e-7;
                    ([east - libm::cos(yaw) * f64::from(range), rng.range(-9.0, 9.0)], yaw)
                }
                _ => (beam_origin(&mut rng), rng.range(-3.2, 3.2)),
            };
            let (movable, obstacle, walked) = one_beam(grid, xy, yaw, range, false);
            let r = f64::from(range);
            let hit_cell = grid.index_at([xy[0] + libm::cos(yaw) * r, xy[1] + libm::sin(yaw) * r]);
            let mut cells: Vec<usize> = walked.iter().map(|&(c, _, _)| c).collect();
            let Some(&(last, _, last_exit)) = walked.last().filter(|_| hit_cell.is_some()) else {
                // The surface lies outside the grid: what the beam crosses of it is free.
                cells.sort_unstable();
                assert!(obstacle.is_empty(), "no obstacle without the hit's cell ({xy:?}, {yaw}, {range})");
                assert_eq!(movable, cells, "movable: all it crosses ({xy:?}, {yaw}, {range})");
                continue;
            };
            exits_at_or_below += usize::from(outside && last_exit <= r);
            cells.pop();
            cells.sort_unstable();
            assert_eq!(Some(last), hit_cell, "the walk ends in the hit's cell ({xy:?}, {yaw}, {range})");
            assert_eq!(obstacle, vec![last], "obstacle: the hit's cell alone ({xy:?}, {yaw}, {range})");
            assert_eq!(movable, cells, "movable: the cells before it ({xy:?}, {yaw}, {range})");
        }
        // The case the walk's rule is for came up.
        assert!(exits_at_or_below > 1000, "the hit's cell left at or below the range {exits_at_or_below} times");
    }

    #[test]
    fn a_beam_walked_to_the_range_is_obstacle_from_its_surface_on() {
        // The paper's rule: movable up to the hit, obstacle from the hit's cell to R_L; a beam
        // with no return within R_L is movable all the way. A surface at R_L itself ends the
        // walk, whose last exit is R_L only up to rounding: its cell is the obstacle all the
        // same. One scanner in six anywhere on the grid, so that some beams leave it, and one in
        // six outside it, so that the clipped walk labels them.
        let grid = BEAM_GRID;
        let mut rng = Rng::new(18);
        let (mut at_range, mut at_range_clipped) = (0, 0);
        for i in 0..30_000 {
            let (xy, yaw) = match i % 6 {
                2 => ([rng.range(-29.9, 29.9), rng.range(-19.9, 19.9)], rng.range(-3.2, 3.2)),
                5 => west_of_grid(&mut rng),
                _ => (beam_origin(&mut rng), rng.range(-3.2, 3.2)),
            };
            let range = match i % 5 {
                0 => 12.0,
                1 => LRS.max_range_m as f32,
                _ => rng.range(0.05, 9.9) as f32,
            };
            let (movable, obstacle, walked) = one_beam(grid, xy, yaw, range, true);
            let walked: Vec<usize> = walked.iter().map(|&(c, _, _)| c).collect();
            let mut labelled = [movable, obstacle.clone()].concat();
            labelled.sort_unstable();
            let mut walked_set = walked.clone();
            walked_set.sort_unstable();
            assert_eq!(
                labelled, walked_set,
                "every walked cell movable or obstacle, none both ({xy:?}, {yaw}, {range})"
            );
            if range > 10.0 {
                assert!(obstacle.is_empty(), "no return: nothing is an obstacle ({xy:?}, {yaw})");
                continue;
            }
            let r = f64::from(range);
            let hit_cell = grid.index_at([xy[0] + libm::cos(yaw) * r, xy[1] + libm::sin(yaw) * r]);
            // Along the walk, the movable cells come first and the obstacle ones from the hit on
            // (a hit outside the grid is before it, or beyond it, or to the side).
            let first_obstacle = walked.iter().position(|c| obstacle.binary_search(c).is_ok());
            if hit_cell.is_some() {
                assert_eq!(
                    first_obstacle.map(|k| walked[k]),
                    hit_cell,
                    "the hit's cell is the first obstacle ({xy:?}, {yaw}, {range})"
                );
            }
            if let Some(k) = first_obstacle {
                let to_range = &walked[k..];
                assert!(
                    to_range.iter().all(|c| obstacle.binary_search(c).is_ok()),
                    "obstacle from the hit to R_L ({xy:?}, {yaw}, {range})"
                );
                let surface_at_range = to_range.len() == 1 && f64::from(range) == LRS.max_range_m;
                at_range += usize::from(surface_at_range);
                at_range_clipped += usize::from(surface_at_range && i % 6 == 5);
            }
        }
        // Surfaces at R_L whose cell the walk ends in came up, also from outside the grid.
        assert!(
            at_range > 1000 && at_range_clipped > 200,
            "{at_range} surfaces at R_L, {at_range_clipped} of them clipped"
        );
    }

    #[test]
    fn a_scanner_far_outside_a_small_grid_leaves_no_mark_behind() {
        // R_L longer than the grid is wide and high, from scanners farther than that outside
        // it on each side, beams into the grid: its cells are labelled and every mark is
        // collected.
        let grid = GridSpec { min_x: 0.0, min_y: 0.0, cell_m: 1.0, width: 10, height: 10 };
        let lrs = LrsParams { max_range_m: 30.0, reach_m: 40.0 };
        let half_turn = std::f64::consts::PI;
        for (xy, yaw) in [
            ([-25.0, 5.5], 0.0),
            ([35.0, 4.5], half_turn),
            ([5.5, -25.0], 0.5 * half_turn),
            ([4.5, 35.0], -0.5 * half_turn),
        ] {
            for (range, to_range) in [(0.0, true), (0.0, false), (31.0, true), (28.0, false)] {
                let mut labeler = Labeler::new(grid);
                labeler.begin_log();
                labeler.label_scan(&one_beam_scan(0.0, range), xy, yaw, &lrs, to_range, CHANNELS);
                assert!(
                    labeler.scan_movable.iter().chain(&labeler.scan_obstacle).all(|&m| m == 0),
                    "marks left after the scan ({xy:?}, {yaw}, {range})"
                );
                assert!(!labeler.movable.is_empty(), "the beam's cells in the grid ({xy:?}, {yaw}, {range})");
            }
        }
    }

    #[test]
    fn a_scan_labels_the_union_of_its_beams_and_leaves_no_mark_behind() {
        // Scans of 181 beams, collected once at the scan's end, against each beam labelled as a
        // scan of its own: the same cells. Scanners anywhere on the grid (beams that leave it),
        // well inside it, and outside its west edge; surfaces, no returns (0, beyond the
        // reach), no measurements (NaN), under both rules.
        let grid = BEAM_GRID;
        let mut rng = Rng::new(24);
        for i in 0..600 {
            let (xy, yaw) = match i % 3 {
                0 => ([rng.range(-29.9, 29.9), rng.range(-19.9, 19.9)], rng.range(-3.2, 3.2)),
                1 => (beam_origin(&mut rng), rng.range(-3.2, 3.2)),
                _ => west_of_grid(&mut rng),
            };
            let (angle_min, step) = (rng.range(-2.4, -0.5), rng.range(0.001, 0.03));
            let ranges: Vec<f32> = (0..181)
                .map(|_| match rng.below(8) {
                    0 => 0.0,
                    1 => 40.0,
                    2 => f32::NAN,
                    _ => rng.range(0.05, 12.0) as f32,
                })
                .collect();
            let to_range = i % 2 == 0;
            let scan = Scan { angle_min_rad: angle_min, angle_step_rad: step, ..one_beam_scan(0.0, 0.0) };
            let scan = Scan { ranges_m: Ranges::from(ranges.clone()), ..scan };
            let mut whole = Labeler::new(grid);
            whole.begin_log();
            whole.label_scan(&scan, xy, yaw, &LRS, to_range, CHANNELS);
            assert!(
                whole.scan_movable.iter().chain(&whole.scan_obstacle).all(|&m| m == 0),
                "marks left after the scan ({xy:?}, {yaw})"
            );
            // The same scan from its ranges decoded already: the same labels in the same order.
            let mut decoded = Labeler::new(grid);
            decoded.begin_log();
            decoded.label_decoded_scan(&scan, &ranges, xy, yaw, &LRS, to_range, CHANNELS);
            assert_eq!((&decoded.movable, &decoded.obstacle), (&whole.movable, &whole.obstacle));
            let (mut movable, mut obstacle) = (Vec::new(), Vec::new());
            let mut single = Labeler::new(grid);
            for (j, &r) in ranges.iter().enumerate() {
                // The beam's own angle, as the scan's table computes it.
                let beam = Scan { angle_min_rad: angle_min + j as f64 * step, ..one_beam_scan(0.0, r) };
                single.begin_log();
                single.label_scan(&beam, xy, yaw, &LRS, to_range, CHANNELS);
                movable.extend(single.movable.iter().map(|&(c, _)| c));
                obstacle.extend(single.obstacle.iter().map(|&(c, _)| c));
            }
            let set = |labels: &mut Vec<usize>| {
                labels.sort_unstable();
                labels.dedup();
                std::mem::take(labels)
            };
            let cells = |labels: &[(usize, Channel)]| set(&mut labels.iter().map(|&(c, _)| c).collect());
            assert_eq!(cells(&whole.movable), set(&mut movable), "movable ({xy:?}, {yaw}, to R_L: {to_range})");
            assert_eq!(cells(&whole.obstacle), set(&mut obstacle), "obstacle ({xy:?}, {yaw}, to R_L: {to_range})");
        }
        // A scanner at no position labels nothing.
        let mut labeler = Labeler::new(grid);
        labeler.begin_log();
        let scan = Scan { angle_min_rad: -2.0, angle_step_rad: 0.01, ..one_beam_scan(0.0, 0.0) };
        let scan = Scan { ranges_m: Ranges::from(vec![3.0; 400]), ..scan };
        for xy in [[f64::NAN, 0.0], [f64::NAN, f64::NAN], [f64::INFINITY, 1.0]] {
            labeler.label_scan(&scan, xy, 0.3, &LRS, true, CHANNELS);
        }
        assert!(labeler.movable.is_empty() && labeler.obstacle.is_empty());
    }

    #[test]
    fn a_range_logged_as_r_l_is_a_surface_at_r_l() {
        // 10.1 as an f32 is 10.100000381… m, past R_L = 10.1 as an f64.
        for r_l in [10.0, 10.1, 7.3, 29.999] {
            let lrs = LrsParams { max_range_m: r_l, reach_m: 30.0 };
            assert_eq!(lrs.classify(r_l as f32), Beam::Hit(r_l), "R_L {r_l}");
            assert_eq!(lrs.classify((r_l as f32).next_up()), Beam::Clear, "R_L {r_l}");
            let below = (r_l as f32).next_down();
            assert_eq!(lrs.classify(below), Beam::Hit(f64::from(below).min(r_l)), "R_L {r_l}");
        }
        // No return: 0 or less, or at or beyond the reach; no measurement: not a number.
        assert_eq!(LRS.classify(0.0), Beam::Clear);
        assert_eq!(LRS.classify(-1.0), Beam::Clear);
        assert_eq!(LRS.classify(30.0), Beam::Clear);
        assert_eq!(LRS.classify(f32::INFINITY), Beam::Invalid);
        assert_eq!(LRS.classify(f32::NEG_INFINITY), Beam::Invalid);
        assert_eq!(LRS.classify(f32::NAN), Beam::Invalid);
    }
}
