//! Surface anti-aliasing with LRS logs (Section IV-D, Fig. 5).
//!
//! The fused map's boundaries are blurred by the position error. Each window, one scan per LRS node
//! (the middle one of its log; with `every_windows` above 1, of the nodes whose turn it is) is
//! placed where its surface normals agree best with the map's: a candidate pose q around the logged
//! one has P(L | W, q) = exp(β·Σ_h (a_h − 1)), the normal-agreement likelihood of the weight filter
//! (Section IV-C), multiplied by the position and heading error densities (Gaussian, σ = the pose's
//! position σ and `heading_sigma_rad`). The search is coarse to fine: a grid of shifts and turns,
//! then a finer grid around the best. A placement whose mean agreement passes `threshold` is
//! applied: its beams vote "free" for the cells they cross up to one cell before their end, and the
//! cells around where a beam ends vote by the side of the surface their centre is on (a cell's
//! class is its centre's): "hit" behind the surface line through the hit and its neighbours, "free"
//! in front. Those votes decide the class of the cells near a boundary when one side has twice the
//! other's ([`super::fusion::apply_surface`]). Beams that meet the surface at a grazing angle (over
//! 60° from its normal), at a depth jump or without a hit on both sides vote only "hit", for the
//! cell where they end: with any pose error a grazing beam runs inside the wall before it ends, and
//! would clear it.

use super::grid::GridSpec;
use super::layers::{AxisLanes, Channel, DeltaBuilder, FieldLattice, UNIT};
use super::likelihood::{Beam, Labeler, LrsParams};
use super::normals::{CHUNK, HitNormal, Lanes, agreement_lanes, on_one_surface};
use super::raster::{CellWalk, cell_coords_with, pow2_reciprocal, well_inside};
use crate::drill::{NodeId, Scan};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceParams {
    /// Run anti-aliasing at all (for methods that have it).
    pub enabled: bool,
    pub hits_per_scan: usize,
    /// The largest shift searched, metres (capped further at 2σ of the pose).
    pub max_shift_m: f64,
    /// Steps of the coarse search. It takes at most 16 steps each side of the logged pose, so a
    /// step below a sixteenth of the largest shift or turn searches a smaller range.
    pub coarse_step_m: f64,
    pub max_turn_rad: f64,
    pub coarse_turn_rad: f64,
    pub heading_sigma_rad: f64,
    /// Mean agreement a placement needs to be applied.
    pub threshold: f64,
    /// β of P(L | W, q), per hit.
    pub beta: f64,
    /// Poses farther than this from the best are its rivals…
    pub ambiguity_m: f64,
    /// …and the best must beat them all by this much log posterior to be applied.
    pub min_margin: f64,
    pub d0_m: f64,
    /// Search a scanning node's scan in every this many windows, the nodes staggered so that
    /// each window searches about the same number (1: every window). Consecutive scans of a
    /// node share most of their surfaces and their pose error; docs/engine.md has what
    /// searching fewer costs and saves.
    pub every_windows: usize,
}

impl Default for SurfaceParams {
    fn default() -> Self {
        SurfaceParams {
            enabled: true,
            hits_per_scan: 40,
            max_shift_m: 3.0,
            coarse_step_m: 1.0,
            max_turn_rad: 6f64.to_radians(),
            coarse_turn_rad: 3f64.to_radians(),
            heading_sigma_rad: 5f64.to_radians(),
            threshold: 0.6,
            beta: 0.5,
            ambiguity_m: 1.5,
            min_margin: 3.0,
            d0_m: 1.0,
            every_windows: 2,
        }
    }
}

/// A scan moved onto the map's surfaces.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    pub node: NodeId,
    /// Index into the drill's scans.
    pub scan: usize,
    pub xy: [f64; 2],
    pub yaw_rad: f64,
    pub shift_m: [f64; 2],
    pub turn_rad: f64,
    pub score: f64,
}

/// The most coarse shifts (per axis) or turns the search takes on each side of the logged pose.
const MAX_STEPS: f64 = 16.0;

/// A scan's hits turned by one angle: their offsets from the scanner and their normals, as
/// [`agreement_sum`] poses them, chunk by chunk. A search visits each turn at many shifts;
/// turning the hits once per turn gives the same bits as turning them at every pose. It also
/// visits each shift along one axis with many along the other, and a hit's place on the field's
/// lattice along x depends on the scanner's x alone: each axis's part is computed once for each
/// coordinate of the scanner the search asks for (`parts`), the same bits as at every pose.
#[derive(Clone, Debug)]
struct Turned {
    turn: f64,
    /// How many hits: the last chunk may hold fewer than [`CHUNK`].
    len: usize,
    /// The hits' offsets, per axis and chunk (past the last hit, NaN: outside the grid).
    rel: [Vec<[f64; CHUNK]>; 2],
    /// The hits' normals, per axis and chunk (past the last hit, 0).
    normal: [Vec<[f32; CHUNK]>; 2],
    /// Per axis, every scanner coordinate asked for so far (its bits), and the hits' parts for
    /// each in turn, chunk by chunk.
    coords: [Vec<u64>; 2],
    parts: [Vec<AxisLanes>; 2],
}

impl Turned {
    fn new(hits: &[HitNormal], turn: f64) -> Turned {
        let (c, s) = (libm::cos(turn), libm::sin(turn));
        let chunks = hits.len().div_ceil(CHUNK);
        let mut t = Turned {
            turn,
            len: hits.len(),
            rel: std::array::from_fn(|_| vec![[f64::NAN; CHUNK]; chunks]),
            normal: std::array::from_fn(|_| vec![[0.0; CHUNK]; chunks]),
            // Room for the coordinates a search asks for of one turn: the coarse pass's seven
            // shifts an axis by default, the fine pass's five and the rival's (more make them grow).
            coords: std::array::from_fn(|_| Vec::with_capacity(8)),
            parts: std::array::from_fn(|_| Vec::with_capacity(8 * chunks)),
        };
        for (j, h) in hits.iter().enumerate() {
            let (k, i) = (j / CHUNK, j % CHUNK);
            t.rel[0][k][i] = c * h.rel[0] - s * h.rel[1];
            t.rel[1][k][i] = s * h.rel[0] + c * h.rel[1];
            t.normal[0][k][i] = (c * h.normal[0] - s * h.normal[1]) as f32;
            t.normal[1][k][i] = (s * h.normal[0] + c * h.normal[1]) as f32;
        }
        t
    }

    /// Where in `parts[axis]` the hits posed from a scanner at `at` along that axis begin.
    fn part(&mut self, lattice: &FieldLattice, axis: usize, at: f64) -> usize {
        let chunks = self.rel[axis].len();
        let coords = &mut self.coords[axis];
        if let Some(i) = coords.iter().position(|bits| *bits == at.to_bits()) {
            return i * chunks;
        }
        coords.push(at.to_bits());
        // A hit lies at (xy + shift) + r.
        let parts = &mut self.parts[axis];
        parts.extend(self.rel[axis].iter().map(|rel| lattice.axis(axis, &rel.map(|r| at + r))));
        parts.len() - chunks
    }
}

/// One set of hits turned by every angle a search asks for, each turned once.
struct TurnCache<'a> {
    hits: &'a [HitNormal],
    turned: Vec<Turned>,
    /// Whether the search bounds these hits' agreements by the field's bounds before scoring
    /// them (see `search`).
    bounded: bool,
}

/// A set of hits turned and posed: what [`agreement_sum`] scores.
struct Posed<'a> {
    turned: &'a Turned,
    x: &'a [AxisLanes],
    y: &'a [AxisLanes],
}

impl<'a> TurnCache<'a> {
    fn new(hits: &'a [HitNormal], bounded: bool) -> TurnCache<'a> {
        // (Room for the default search's turns: five coarse ones, then three fine ones.)
        TurnCache { hits, turned: Vec::with_capacity(8), bounded }
    }

    /// The hits turned by `turn` about a scanner at `origin` (the pose's, shift included).
    fn pose(&mut self, lattice: &FieldLattice, turn: f64, origin: [f64; 2]) -> Posed<'_> {
        let i = match self.turned.iter().position(|t| t.turn.to_bits() == turn.to_bits()) {
            Some(i) => i,
            None => {
                self.turned.push(Turned::new(self.hits, turn));
                self.turned.len() - 1
            }
        };
        let turned = &mut self.turned[i];
        let (x, y) = (turned.part(lattice, 0, origin[0]), turned.part(lattice, 1, origin[1]));
        let turned = &self.turned[i];
        let chunks = turned.rel[0].len();
        Posed { turned, x: &turned.parts[0][x..x + chunks], y: &turned.parts[1][y..y + chunks] }
    }
}

/// The sum of the agreements of the posed hits with `field` (M − α over the grid), in hit order
/// (hits outside the grid add nothing), counting the hits posed into `scored`. `bound` is
/// [`agreement_bound`] of all the hits (NaN for none); after every [`CHUNK`] hits
/// `give_up(sum so far, hits left, their bound)` may end the sum early: then None. The hits of a
/// chunk are looked up and their agreements evaluated side by side, the same values as one
/// `sample_field` and one `agreement` call per hit.
fn agreement_sum(
    (lattice, field, bounds): (&FieldLattice, &[f32], &[f32]),
    hits: &Posed,
    d0_m: f32,
    mut bound: f64,
    scored: &mut usize,
    mut give_up: impl FnMut(f32, usize, f64) -> bool,
) -> Option<f32> {
    let mut acc = 0.0f32;
    let mut left = hits.turned.len;
    let [nx, ny] = &hits.turned.normal;
    for (k, (x, y)) in hits.x.iter().zip(hits.y).enumerate() {
        let mut lanes = Lanes { nx: nx[k], ny: ny[k], ..Lanes::default() };
        let inside = lattice.sample(field, (x, y), &mut lanes.m, &mut lanes.gx, &mut lanes.gy);
        let agreement = agreement_lanes(&lanes, d0_m);
        for (a, inside) in agreement.into_iter().zip(inside) {
            if inside {
                acc += a;
            }
        }
        let count = left.min(CHUNK);
        left -= count;
        *scored += count;
        if left > 0 {
            if !bound.is_nan() {
                bound -= lattice.corner_sum(bounds, (x, y));
            }
            if give_up(acc, left, bound) {
                return None;
            }
        }
    }
    Some(acc)
}

/// The sum of `bounds` over the posed hits: at least the sum of their agreements, up to the
/// rounding that [`search`]'s slack covers; NaN when `bounds` bounds nothing.
fn agreement_bound(lattice: &FieldLattice, bounds: &[f32], hits: &Posed) -> f64 {
    hits.x.iter().zip(hits.y).map(|(x, y)| lattice.corner_sum(bounds, (x, y))).sum()
}

/// For each cell of `rect` (columns x0..x1, rows y0..y1) whose bilinear square, the cell and
/// its neighbours to +x and +y, lies in it: an upper bound of the agreement (`agreement`, with
/// `params.d0_m`) of any hit whose lookup in `field` interpolates that square, whatever its
/// normal, into `bounds` at the cell's index. The square's M − α lies between its corners'
/// values and each component of ∇M between its two edges' differences, so |M − α| / |∇M| is at
/// least the corners' smallest magnitude (0 if they change sign) over the steepest gradient
/// the edges allow, and the agreement at most e^(−d²/(2·d₀²)) of that d. A square with a corner
/// that is not a number or beyond ±10³⁰, or a d₀ that is not a positive number, bounds nothing:
/// NaN. The other cells of `bounds` are left as they were.
pub fn agreement_bounds_within(
    grid: &GridSpec,
    field: &[f32],
    [x0, y0, x1, y1]: [usize; 4],
    params: &SurfaceParams,
    bounds: &mut [f32],
) {
    let w = grid.width;
    let (x1, y1) = (x1.min(w), y1.min(grid.height));
    if x0 + 1 >= x1 {
        return;
    }
    let (d0, cell) = (params.d0_m as f32, grid.cell_m as f32);
    let sane = d0 > 0.0 && d0.is_finite() && cell > 0.0 && cell.is_finite();
    let consts = SquareConstants { inv_cell: 1.0 / cell, cell, inv_two_d0_sq: 1.0 / (2.0 * d0 * d0), sane };
    for y in y0..y1.saturating_sub(1) {
        // The squares' rows y and y + 1, from column x0 to x1 − 1.
        let (Some(lower), Some(upper), Some(out)) = (
            field.get(y * w + x0..y * w + x1),
            field.get((y + 1) * w + x0..(y + 1) * w + x1),
            bounds.get_mut(y * w + x0..y * w + x1 - 1),
        ) else {
            return;
        };
        for (j, b) in out.iter_mut().enumerate() {
            *b = square_bound([lower[j], lower[j + 1], upper[j], upper[j + 1]], &consts);
        }
    }
}

/// What [`square_bound`] takes from the grid and the parameters.
struct SquareConstants {
    inv_cell: f32,
    cell: f32,
    inv_two_d0_sq: f32,
    /// A positive, finite d₀ and cell side.
    sane: bool,
}

/// [`agreement_bounds_within`] of one square, its corners v00, v10, v01, v11, in f32: every
/// rounding is a few parts in 10⁷, well within the margins. Smaller and larger are taken by
/// comparison rather than `min` and `max`, whose handling of NaN costs instructions in
/// WebAssembly; a NaN corner fails the magnitude test, which decides alone.
#[inline(always)]
fn square_bound([v00, v10, v01, v11]: [f32; 4], c: &SquareConstants) -> f32 {
    let smaller = |a: f32, b: f32| if a < b { a } else { b };
    let larger = |a: f32, b: f32| if a > b { a } else { b };
    let (lo, hi) = (smaller(smaller(v00, v10), smaller(v01, v11)), larger(larger(v00, v10), larger(v01, v11)));
    let least = if lo > 0.0 {
        lo
    } else if hi < 0.0 {
        -hi
    } else {
        0.0
    };
    let gx = larger((v10 - v00).abs(), (v11 - v01).abs()) * c.inv_cell;
    let gy = larger((v01 - v00).abs(), (v11 - v10).abs()) * c.inv_cell;
    let steepest = (gx * gx + gy * gy).sqrt();
    // d shrunk for the f32 rounding of M − α and ∇M (a few parts in 10⁷ of the corners' values,
    // which are at most `least` plus twice `steepest` cells), and e^s ≥ 1 + s + s²/2 + s³/6 for
    // s ≥ 0 instead of an exponential. (A gradient too steep for f32's squares makes d 0: a
    // bound of 1, loose but true.)
    let d = larger(least / steepest * (1.0 - 1e-3) - 1e-3 * c.cell, 0.0);
    let s = d * d * c.inv_two_d0_sq;
    let bound = (1.0 + 1e-4) / (1.0 + s * (1.0 + s / 2.0 * (1.0 + s / 3.0)));
    let finite = lo.abs() <= 1e30 && hi.abs() <= 1e30 && !(v00 + v10 + v01 + v11).is_nan();
    if !(c.sane && finite) {
        f32::NAN
    } else if steepest == 0.0 {
        // Equal corners: ∇M is exactly 0 across the square, and so is the agreement.
        0.0
    } else {
        bound
    }
}

/// The search's σ of the pose error, its largest coarse shift per axis and its coarse step.
fn search_steps(sigma_m: f64, cell_m: f64, params: &SurfaceParams) -> (f64, f64, f64) {
    let sigma = sigma_m.max(cell_m * 0.25);
    let max_shift = params.max_shift_m.min(2.0 * sigma).max(cell_m * 0.5);
    (sigma, max_shift, params.coarse_step_m.min(max_shift))
}

/// How far from the pose [`place_scan`] may move a scan's origin, metres: coarse shifts up to
/// the largest per axis, fine shifts up to half a coarse step beyond, in both axes. A caller
/// that computes the field only near the scans adds the scan's reach and the bilinear cells.
pub fn search_reach_m(sigma_m: f64, cell_m: f64, params: &SurfaceParams) -> f64 {
    let (_, max_shift, coarse_step) = search_steps(sigma_m, cell_m, params);
    std::f64::consts::SQRT_2 * (max_shift + 0.5 * coarse_step.abs())
}

/// The box (min x, min y, max x, max y, metres) that holds every point [`place_scan`] looks up
/// for these hits of a scan logged at `xy`: a hit at r from the scanner moves by the origin's
/// shift ([`search_reach_m`]) and, turned with the scan, by at most r times the largest turn
/// (the coarse turns' and a fine step beyond; at most 2r, the chord of any turn). Empty
/// (min above max) for no hits. A caller that computes the field only there adds the bilinear
/// cells.
pub fn search_box_m(
    normals: &[HitNormal],
    xy: [f64; 2],
    sigma_m: f64,
    cell_m: f64,
    params: &SurfaceParams,
) -> [f64; 4] {
    let reach = search_reach_m(sigma_m, cell_m, params);
    let (max_turn, coarse_turn) = (params.max_turn_rad.abs(), params.coarse_turn_rad.abs());
    let turn = max_turn.min(MAX_STEPS * coarse_turn) + coarse_turn / 3.0;
    // (NaN takes the chord's bound.)
    let chord = if turn < 2.0 { turn } else { 2.0 };
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for h in normals {
        let r = reach + libm::hypot(h.rel[0], h.rel[1]) * chord;
        let p = [xy[0] + h.rel[0], xy[1] + h.rel[1]];
        b = [b[0].min(p[0] - r), b[1].min(p[1] - r), b[2].max(p[0] + r), b[3].max(p[1] + r)];
    }
    b
}

/// (shift, turn, mean agreement) of a placed scan.
pub type PlacedPose = ([f64; 2], f64, f64);

/// Searches the best pose of a scan; returns it if the agreement passes the threshold and no
/// pose well away from it comes close.
pub fn place_scan(
    grid: &GridSpec,
    (field, bounds): (&[f32], &[f32]),
    normals: &[HitNormal],
    xy: [f64; 2],
    sigma_m: f64,
    params: &SurfaceParams,
) -> Option<PlacedPose> {
    search(grid, (field, bounds), normals, xy, sigma_m, params, true).0
}

/// [`place_scan`], giving up on hopeless poses early only when `prunes`; also returns the best
/// pose's log posterior and its rival's, and the number of hits scored.
fn search(
    grid: &GridSpec,
    (field, bounds): (&[f32], &[f32]),
    normals: &[HitNormal],
    xy: [f64; 2],
    sigma_m: f64,
    params: &SurfaceParams,
    prunes: bool,
) -> (Option<PlacedPose>, [f64; 2], usize) {
    if normals.len() < 8 {
        return (None, [f64::NAN; 2], 0);
    }
    let (sigma, max_shift, coarse_step) = search_steps(sigma_m, grid.cell_m, params);
    let d0 = params.d0_m as f32;
    // The coarse pass scores every second normal (half the work); the fine pass and the
    // verdict use them all.
    let sparse: Vec<HitNormal> = normals.iter().step_by(2).copied().collect();
    // The coarse poses lie up to several metres apart, and most of them are hopeless at once;
    // the fine ones lie within a coarse step of the best and score alike, so that bounding them
    // first would cost more than it saves.
    let (mut coarse_hits, mut fine_hits) = (TurnCache::new(&sparse, true), TurnCache::new(normals, false));
    let mut scored = 0;
    // Log posterior of a pose, β·n·(a − 1) plus the log error densities, and its mean agreement
    // a; or, when the pose cannot reach `floor`, Err(an upper bound of its log posterior). Every
    // hit's agreement is at most 1, and at most `bounds` at the cell it is looked up in
    // (`agreement_bounds_within`), so the hits not yet scored can add at most the smaller of
    // their count and their bounds' sum: once that bound falls below the floor, the rest is not
    // computed, and a pose whose bounds alone fall below it is not scored at all. The slack
    // covers the f32 rounding of the sum (under 2·10⁻⁴ for 40 hits, growing as n²), so the bound
    // is never below the exact score and a pose given up on could not have reached the floor.
    // Without a positive β the bound does not hold, and nothing is given up. Where the bounds
    // bound nothing (NaN: a field that is not a number somewhere near the hits), the count
    // alone decides, after the first chunk as ever, so that the same poses end the same way.
    let prunes = prunes && params.beta > 0.0;
    let lattice = FieldLattice::new(grid, field);
    let mut score_with = |hits: &mut TurnCache, turn: f64, shift: [f64; 2], floor: f64| -> Result<(f64, f64), f64> {
        let bounded = prunes && hits.bounded;
        // A hit lies at (xy + shift) + r.
        let hits = hits.pose(&lattice, turn, [xy[0] + shift[0], xy[1] + shift[1]]);
        let n = hits.turned.len as f64;
        let log_prior = -(shift[0] * shift[0] + shift[1] * shift[1]) / (2.0 * sigma * sigma)
            - (turn * turn) / (2.0 * params.heading_sigma_rad * params.heading_sigma_rad);
        let score = |a: f64| params.beta * n * (a - 1.0) + log_prior;
        // Each of the n f32 additions rounds by at most half an ulp of a sum no larger than n.
        let slack = 1e-3 + n * n * 1.2e-7;
        let all = if bounded { agreement_bound(&lattice, bounds, &hits) } else { f64::NAN };
        let upfront = score((all + slack) / n);
        if bounded && upfront < floor {
            return Err(upfront);
        }
        let mut bound = f64::NAN;
        let acc = agreement_sum((&lattice, field, bounds), &hits, d0, all, &mut scored, |acc, left, rest| {
            // (`min` takes the count where the bounds are NaN.)
            let most = acc as f64 + (left as f64 * (1.0 + 1e-4)).min(rest) + slack;
            bound = score(most / n);
            prunes && bound < floor
        });
        match acc {
            Some(acc) => {
                let a = acc as f64 / n;
                Ok((score(a), a))
            }
            None => Err(bound),
        }
    };
    let exact = |s: Result<(f64, f64), f64>| s.unwrap_or((f64::NAN, f64::NAN));
    // Steps each side of 0, at most MAX_STEPS (a zero or tiny step would otherwise ask for
    // millions; NaN gives none).
    let steps = |max: f64, step: f64| -> Vec<f64> {
        let n = (max / step).floor().clamp(0.0, MAX_STEPS) as i64;
        (-n..=n).map(|i| i as f64 * step).collect()
    };
    // Each coarse pose with its log posterior, or the bound below the best so far that ended it.
    let mut coarse: Vec<([f64; 2], f64, Result<f64, f64>)> = Vec::new();
    let mut centre = ([0.0, 0.0], 0.0, exact(score_with(&mut coarse_hits, 0.0, [0.0, 0.0], f64::NEG_INFINITY)));
    let unmoved = centre;
    // The same pose, bit for bit, scores the same: the first pose's score is not computed again.
    let same = |a: ([f64; 2], f64), b: ([f64; 2], f64)| {
        a.0[0].to_bits() == b.0[0].to_bits() && a.0[1].to_bits() == b.0[1].to_bits() && a.1.to_bits() == b.1.to_bits()
    };
    let (shifts, turns) = (steps(max_shift, coarse_step), steps(params.max_turn_rad, params.coarse_turn_rad));
    coarse.reserve_exact(shifts.len() * shifts.len() * turns.len());
    for &dx in &shifts {
        for &dy in &shifts {
            for &dt in &turns {
                let s = if same(([dx, dy], dt), (unmoved.0, unmoved.1)) {
                    Ok(unmoved.2)
                } else {
                    score_with(&mut coarse_hits, dt, [dx, dy], centre.2.0)
                };
                coarse.push(([dx, dy], dt, s.map(|s| s.0)));
                if let Ok(s) = s
                    && s.0 > centre.2.0
                {
                    centre = ([dx, dy], dt, s);
                }
            }
        }
    }
    let (fine, fine_turn) = (coarse_step / 4.0, params.coarse_turn_rad / 3.0);
    let mut best = (centre.0, centre.1, exact(score_with(&mut fine_hits, centre.1, centre.0, f64::NEG_INFINITY)));
    for i in -2..=2 {
        for j in -2..=2 {
            for t in -1..=1 {
                let shift = [centre.0[0] + i as f64 * fine, centre.0[1] + j as f64 * fine];
                let turn = centre.1 + t as f64 * fine_turn;
                // The centre itself is the best so far already.
                if same((shift, turn), (centre.0, centre.1)) {
                    continue;
                }
                if let Ok(s) = score_with(&mut fine_hits, turn, shift, best.2.0)
                    && s.0 > best.2.0
                {
                    best = (shift, turn, s);
                }
            }
        }
    }
    let (shift, turn, (log_post, agreement)) = best;
    // A pose is only trusted when it is clearly better than every pose well away from it: a
    // straight wall, or two similar walls, fit many poses equally and say nothing about which.
    // The strongest coarse pose well away from the best (the last of equals in the coarse
    // order), re-scored with every normal. Poses whose coarse pass was given up on are scored
    // now if their bound could reach the strongest so far, and given up on again once they
    // cannot: a pose given up on is below the floor, so it could not be the strongest.
    let far = |s: &[f64; 2]| farther(*s, shift, params.ambiguity_m);
    let mut strongest: Option<(usize, f64)> = None;
    let stronger = |i: usize, v: f64, than: Option<(usize, f64)>| {
        than.is_none_or(|(j, u)| v.total_cmp(&u).then(i.cmp(&j)) == std::cmp::Ordering::Greater)
    };
    for (i, (s, _, v)) in coarse.iter().enumerate() {
        if let Ok(v) = *v
            && far(s)
            && stronger(i, v, strongest)
        {
            strongest = Some((i, v));
        }
    }
    for (i, &(s, t, v)) in coarse.iter().enumerate() {
        let Err(bound) = v else { continue };
        // (A NaN score, from degenerate parameters, gives no floor: every pose is scored, and
        // the total order decides.)
        let floor = strongest.map_or(f64::NEG_INFINITY, |(_, u)| if u.is_nan() { f64::NEG_INFINITY } else { u });
        if far(&s)
            && bound >= floor
            && let Ok((v, _)) = score_with(&mut coarse_hits, t, s, floor)
            && stronger(i, v, strongest)
        {
            strongest = Some((i, v));
        }
    }
    let rival = strongest.map_or(f64::NEG_INFINITY, |(i, _)| {
        let (s, t, _) = coarse[i];
        exact(score_with(&mut fine_hits, t, s, f64::NEG_INFINITY)).0
    });
    let margin = log_post - rival;
    let placed = (agreement >= params.threshold && margin >= params.min_margin).then_some((shift, turn, agreement));
    (placed, [log_post, rival], scored)
}

/// Whether `s` lies farther than `a` from `from`: `libm::hypot(…) > a`, bit for bit, with the
/// square of the distance deciding where it is clearly off `a`'s (the squares and their sum
/// round by a few parts in 10¹⁶, hypot by less than one ulp).
fn farther([sx, sy]: [f64; 2], [fx, fy]: [f64; 2], a: f64) -> bool {
    let (dx, dy) = (sx - fx, sy - fy);
    let (d2, a2) = (dx * dx + dy * dy, a * a);
    if a > 0.0 && a2.is_normal() && d2.is_finite() {
        if d2 > a2 * (1.0 + 1e-9) {
            return true;
        }
        if d2 < a2 * (1.0 - 1e-9) {
            return false;
        }
    }
    libm::hypot(dx, dy) > a
}

/// Votes of one placed scan. A beam that ends on a surface it meets squarely (its neighbours hit
/// the same surface, within 60° of its normal) votes "free" through the cells it leaves a cell
/// before its end, and the cells within a cell of its end vote by their centre's side of the
/// surface line: "hit" behind, "free" in front. Other beams that end on a surface (grazing, at
/// a depth jump, or without a hit on both sides) vote only "hit", for the cell they end in. A
/// beam without a surface within R_L votes "free" through the cells it leaves before R_L, or
/// before a cell short of its surface when that lies just beyond R_L.
pub fn vote_scan(
    labeler: &mut Labeler,
    scan: &Scan,
    xy: [f64; 2],
    yaw_rad: f64,
    lrs: &LrsParams,
    delta: &mut DeltaBuilder,
) {
    let grid = labeler.grid;
    let ranges = scan.ranges_m.to_vec();
    // Each beam's direction, once, as the scan labels take them: a hit's point and its
    // neighbours' use the same ones.
    let mut dirs = Vec::with_capacity(ranges.len());
    labeler.beams().directions(scan, yaw_rad, &mut dirs);
    let point = |j: usize, r: f64| [xy[0] + r * dirs[j][0], xy[1] + r * dirs[j][1]];
    // "Free" through the cells a beam along `dir` leaves within `len` of the scanner: every cell
    // of the walk to there but the one it ends in, which the walk leaves at its own length (len
    // up to rounding, so that comparing with len would keep that cell about half the time).
    let inv = pow2_reciprocal(grid.cell_m);
    let origin = cell_coords_with(&grid, inv, xy);
    let origin_inside = well_inside(&grid, origin);
    let mut rays = origin_inside.then(|| labeler.free_runs(origin));
    let mut free_run = |labeler: &mut Labeler, dir: [f64; 2], len: f64| {
        if len > 0.0 {
            let b = cell_coords_with(&grid, inv, [xy[0] + dir[0] * len, xy[1] + dir[1] * len]);
            if let Some(rays) = rays.as_mut().filter(|_| well_inside(&grid, b)) {
                // Nearly every run lies inside the grid: a ray of the scan labels' fan, whose
                // cells are taken as sets a column at a time. (They are the general walk's but
                // where a run ends exactly on a cell side: there the cell before the side
                // counts as left, which the general walk leaves out, as for the labels.)
                rays.push_free(b);
                return;
            }
            // Marked, and labelled once each at the end, as the scan labels do.
            let marks = labeler.movable_marks();
            let walk = CellWalk::new(&grid, origin, b);
            let end = walk.length_m();
            for (cell, _, exit) in walk {
                if exit < end {
                    marks[cell] = 1;
                }
            }
        }
    };
    labeler.begin_log();
    for (j, (&range, &dir)) in ranges.iter().zip(&dirs).enumerate() {
        match lrs.classify(range) {
            Beam::Invalid => {}
            Beam::Clear => {
                // Free along R_L, through the cells the beam leaves before its end; a surface
                // measured beyond R_L but within a cell of it ends the run a cell before it, as
                // for a hit.
                let len = match lrs.surface_m(range) {
                    Some(r) => lrs.max_range_m.min(r - grid.cell_m),
                    None => lrs.max_range_m,
                };
                free_run(labeler, dir, len);
            }
            Beam::Hit(r) => {
                let p = point(j, r);
                // The surface there, from the neighbouring hits: its tangent, and whether the
                // beam meets it at a grazing angle (|cos| between the beam and the surface
                // normal is |sin| between the beam and the tangent).
                // A neighbour's return counts even beyond R_L: it is on a surface all the same.
                let surface = |i: usize| lrs.surface_m(ranges[i]).map(|r| (i, r));
                let tangent = match (
                    j.checked_sub(1).and_then(surface),
                    (j + 1 < ranges.len()).then(|| surface(j + 1)).flatten(),
                ) {
                    // Across a depth jump the neighbours lie on another surface.
                    (Some((ia, ra)), Some((ib, rb))) if on_one_surface(r, ra, rb) => {
                        let (pa, pb) = (point(ia, ra), point(ib, rb));
                        let t = [pb[0] - pa[0], pb[1] - pa[1]];
                        let tl = (t[0] * t[0] + t[1] * t[1]).sqrt();
                        (tl >= 1e-9 && (dir[0] * t[1] - dir[1] * t[0]).abs() / tl >= 0.5).then_some(t)
                    }
                    _ => None,
                };
                let Some(t) = tangent else {
                    if let Some(cell) = grid.index_at(p) {
                        labeler.label_obstacle(cell, Channel::SurfaceHit, UNIT);
                    }
                    continue;
                };
                // A cell's class is that of its centre: the cells around the hit vote "hit" when
                // their centre lies behind the surface line and "free" when it lies in front.
                let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
                let scanner_side = cross(t, [xy[0] - p[0], xy[1] - p[1]]);
                let [u, v] = grid.cell_from_world(p);
                // Cells of a hit far outside the grid would overflow the neighbour arithmetic.
                if !(u > -2.0 && v > -2.0 && u < grid.width as f64 + 2.0 && v < grid.height as f64 + 2.0) {
                    continue;
                }
                let (cu, cv) = (u.floor() as i64, v.floor() as i64);
                for dv in -1..=1 {
                    for du in -1..=1 {
                        let (x, y) = (cu + du, cv + dv);
                        if x < 0 || y < 0 || x >= grid.width as i64 || y >= grid.height as i64 {
                            continue;
                        }
                        let c = grid.world_from_cell(x as usize, y as usize);
                        let rel = [c[0] - p[0], c[1] - p[1]];
                        if rel[0] * rel[0] + rel[1] * rel[1] > grid.cell_m * grid.cell_m {
                            continue;
                        }
                        let cell = grid.index(x as usize, y as usize);
                        if cross(t, rel) * scanner_side < 0.0 {
                            labeler.label_obstacle(cell, Channel::SurfaceHit, UNIT);
                        } else {
                            labeler.label_movable(cell, Channel::SurfaceFree);
                        }
                    }
                }
                free_run(labeler, dir, r - grid.cell_m);
            }
        }
    }
    if let Some(rays) = rays {
        labeler.mark_free_runs(rays);
    }
    // Every free run ends within R_L of the scanner.
    labeler.collect_scan(origin, lrs.max_range_m, (Channel::SurfaceHit, Channel::SurfaceFree));
    labeler.end_log(delta);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::layers::sample_field;
    use crate::engine::raster::cell_coords;
    use crate::rng::Rng;

    /// M − α of an L-shaped building on a 60 m × 60 m grid of 1 m cells: a smooth step of the
    /// signed distance to its outline, positive inside.
    fn l_building() -> (GridSpec, Vec<f32>) {
        let grid = GridSpec { min_x: 0.0, min_y: 0.0, cell_m: 1.0, width: 60, height: 60 };
        let rect_distance = |p: [f64; 2], lo: [f64; 2], hi: [f64; 2]| {
            let d = [(lo[0] - p[0]).max(p[0] - hi[0]), (lo[1] - p[1]).max(p[1] - hi[1])];
            let outside = d[0].max(0.0).hypot(d[1].max(0.0));
            if outside > 0.0 { -outside } else { -d[0].max(d[1]) }
        };
        let field = (0..grid.height)
            .flat_map(|y| (0..grid.width).map(move |x| [x as f64 + 0.5, y as f64 + 0.5]))
            .map(|p| {
                let d = rect_distance(p, [20.0, 20.0], [40.0, 30.0]).max(rect_distance(p, [20.0, 20.0], [30.0, 45.0]));
                (2.0 * (d / 2.0).tanh()) as f32
            })
            .collect();
        (grid, field)
    }

    /// Hits on the two faces of the building's corner seen from `scanner`, with position and
    /// normal noise, the whole scan turned by `turn`.
    fn corner_scan(rng: &mut Rng, scanner: [f64; 2], turn: f64) -> Vec<HitNormal> {
        let (c, s) = (turn.cos(), turn.sin());
        let rotate = |v: [f64; 2]| [c * v[0] - s * v[1], s * v[0] + c * v[1]];
        (0..40)
            .map(|i| {
                let (p, n) = if i % 2 == 0 {
                    ([20.0 + rng.gaussian(0.0, 0.05), 20.5 + i as f64 * 0.45], [-1.0, 0.0])
                } else {
                    ([20.5 + i as f64 * 0.45, 20.0 + rng.gaussian(0.0, 0.05)], [0.0, -1.0])
                };
                let a = rng.gaussian(0.0, 0.1);
                let n = [n[0] * a.cos() - n[1] * a.sin(), n[0] * a.sin() + n[1] * a.cos()];
                HitNormal { rel: rotate([p[0] - scanner[0], p[1] - scanner[1]]), normal: rotate(n) }
            })
            .collect()
    }

    /// A [`corner_scan`] from near (12, 12), slightly turned, and the pose it was logged at,
    /// 1.5 m off (σ) along each axis.
    fn logged_corner_scan(rng: &mut Rng) -> (Vec<HitNormal>, [f64; 2]) {
        let scanner = [rng.range(8.0, 16.0), rng.range(8.0, 16.0)];
        let turn = rng.gaussian(0.0, 0.05);
        let normals = corner_scan(rng, scanner, turn);
        (normals, [scanner[0] + rng.gaussian(0.0, 1.5), scanner[1] + rng.gaussian(0.0, 1.5)])
    }

    #[test]
    fn cells_at_a_surface_vote_by_the_side_their_centre_is_on() {
        // A wall along y = 10.3 + 0.2·x (not on cell edges), seen from below: the ranges of a
        // 180° scan from (10, 4) to that line. Every cell around the hits whose centre lies
        // above the line is voted "hit", every one below "free", and no cell both.
        let grid = GridSpec { min_x: 0.0, min_y: 0.0, cell_m: 1.0, width: 20, height: 20 };
        let (origin, wall) = ([10.0, 4.0], |x: f64| 10.3 + 0.2 * x);
        let (angle_min, step, beams) = (20f64.to_radians(), 0.5f64.to_radians(), 281);
        let ranges: Vec<f32> = (0..beams)
            .map(|j| {
                let a: f64 = angle_min + j as f64 * step;
                // origin + r·(cos a, sin a) on the line: 4 + r·sin a = 10.3 + 0.2·(10 + r·cos a).
                ((wall(origin[0]) - origin[1]) / (a.sin() - 0.2 * a.cos())) as f32
            })
            .collect();
        let scan = Scan {
            t_s: 0.0,
            node: 0,
            yaw_rad: 0.0,
            pitch_rad: 0.0,
            roll_rad: 0.0,
            angle_min_rad: angle_min,
            angle_step_rad: step,
            ranges_m: ranges.into(),
            xy: None,
        };
        // R_L beyond the wall (every beam a hit), and R_L short of parts of it, the wall 8.1 m
        // away at its nearest (beams that end beyond R_L vote free only up to a cell before their
        // surface).
        for r_l in [30.0, 8.5, 9.0, 9.5, 10.0, 11.0] {
            let lrs = LrsParams { max_range_m: r_l, reach_m: 30.0 };
            let mut labeler = Labeler::new(grid);
            let mut delta = DeltaBuilder::new();
            vote_scan(&mut labeler, &scan, origin, 0.0, &lrs, &mut delta);
            let mut imp = crate::engine::layers::Impulses::new(grid.len());
            imp.apply(&delta.finish());
            let hit = imp.channel(Channel::SurfaceHit.index());
            let free = imp.channel(Channel::SurfaceFree.index()).expect("free votes");
            let (mut above, mut below) = (0, 0);
            for (i, &f) in free.iter().enumerate() {
                let h = hit.map_or(0, |hit| hit[i]);
                let (x, y) = grid.coords(i);
                let c = grid.world_from_cell(x, y);
                if c[1] > wall(c[0]) {
                    assert_eq!(f, 0, "R_L {r_l}: cell {x}, {y} behind the wall voted free");
                    above += (h > 0) as usize;
                } else {
                    assert_eq!(h, 0, "R_L {r_l}: cell {x}, {y} in front of the wall voted hit");
                    below += (f > 0 && (c[1] - wall(c[0])).abs() < 1.5) as usize;
                }
            }
            // The cells along the wall on both sides got votes.
            if r_l > 20.0 {
                assert!(above >= 15 && below >= 15, "{above} cells voted hit, {below} free along the wall");
            } else {
                let voted = free.iter().filter(|&&f| f > 0).count();
                assert!(voted >= 40, "R_L {r_l}: {voted} cells voted free");
            }
        }
    }

    /// [`agreement_bounds_within`] over the whole grid.
    fn bounds_of(grid: &GridSpec, field: &[f32], params: &SurfaceParams) -> Vec<f32> {
        let mut bounds = vec![f32::NAN; grid.len()];
        agreement_bounds_within(grid, field, [0, 0, grid.width, grid.height], params, &mut bounds);
        bounds
    }

    #[test]
    fn no_agreement_within_a_square_exceeds_its_bound() {
        // Fields of smooth steps, of noise, of plateaus with flat squares, and of values that
        // differ by a few ulps; points anywhere in the squares, their corners and edges
        // included; normals of every direction; d₀ of 0.3 to 3 m on cells of 0.5 and 1 m.
        let mut rng = Rng::new(5);
        let mut worst: f64 = 0.0;
        for case in 0..60 {
            let cell_m = [1.0, 0.5][(case / 4) % 2];
            let grid = GridSpec { min_x: -3.0, min_y: 2.0, cell_m, width: 24, height: 17 };
            let field: Vec<f32> = (0..grid.len())
                .map(|i| {
                    let (x, y) = grid.coords(i);
                    match case % 4 {
                        0 => (2.0 * ((x as f64 * 0.7 - y as f64 * 0.4 - 3.0) / 2.0).tanh()) as f32,
                        1 => rng.range(-5.0, 5.0) as f32,
                        2 => [-2.0, 0.0, 1.5][(x / 5 + y / 4) % 3],
                        _ => 1.0 + (rng.below(4) as f32) * f32::EPSILON,
                    }
                })
                .collect();
            let params = SurfaceParams { d0_m: rng.range(0.3, 3.0), ..SurfaceParams::default() };
            let bounds = bounds_of(&grid, &field, &params);
            for _ in 0..3000 {
                let (cx, cy) = (rng.below(grid.width - 1), rng.below(grid.height - 1));
                let t = |rng: &mut Rng| [0.0, 1.0, 0.5, rng.range(0.0, 1.0)][rng.below(4)];
                let (tx, ty) = (t(&mut rng), t(&mut rng));
                // The point at (cx + tx, cy + ty) on the lattice of cell centres.
                let xy = [grid.min_x + (cx as f64 + 0.5 + tx) * cell_m, grid.min_y + (cy as f64 + 0.5 + ty) * cell_m];
                let Some((m, g)) = sample_field(&grid, &field, xy) else { continue };
                // The square the lookup interpolated is the one whose lower corner holds the
                // point (a point on an upper edge may belong to the next one).
                let u = [(xy[0] - grid.min_x) / cell_m - 0.5, (xy[1] - grid.min_y) / cell_m - 0.5];
                let at = u[0].floor() as usize + u[1].floor() as usize * grid.width;
                let angle = rng.range(0.0, std::f64::consts::TAU);
                let n = [angle.cos() as f32, angle.sin() as f32];
                let a = crate::engine::normals::agreement(m, g, n, params.d0_m as f32);
                let bound = bounds[at];
                assert!(bound.is_finite() && a <= bound, "case {case}: agreement {a} above the bound {bound}");
                worst = worst.max(a as f64 / bound.max(1e-30) as f64);
            }
        }
        // The bounds are not all loose.
        assert!(worst > 0.9, "the largest agreement reached {worst} of its bound");
        // A square with a corner that is not a number bounds nothing.
        let grid = GridSpec { min_x: 0.0, min_y: 0.0, cell_m: 1.0, width: 4, height: 4 };
        let mut field = vec![1.0f32; 16];
        field[5] = f32::NAN;
        let bounds = bounds_of(&grid, &field, &SurfaceParams::default());
        for (i, b) in bounds.iter().enumerate() {
            let (x, y) = grid.coords(i);
            let touches = (x == 0 || x == 1) && (y == 0 || y == 1);
            assert_eq!(b.is_nan(), touches || x == 3 || y == 3, "cell {x}, {y}: {b}");
        }
    }

    #[test]
    fn the_search_reads_the_field_only_within_its_box() {
        // The field outside the box of each search (and its bilinear cells) not a number: the
        // same verdicts and log posteriors as with the whole field.
        let (grid, field) = l_building();
        let mut rng = Rng::new(12);
        for case in 0..60 {
            let (normals, logged) = logged_corner_scan(&mut rng);
            let params = SurfaceParams {
                max_turn_rad: [6f64, 12.0, 1.0][case % 3].to_radians(),
                coarse_step_m: [1.0, 0.7, 1.3][case % 3],
                ..SurfaceParams::default()
            };
            let sigma = rng.range(0.5, 2.5);
            let [x0, y0, x1, y1] = search_box_m(&normals, logged, sigma, grid.cell_m, &params);
            let near = |x: f64, y: f64| x >= x0 - 2.0 && x <= x1 + 2.0 && y >= y0 - 2.0 && y <= y1 + 2.0;
            let (mut part, mut outside) = (field.clone(), 0);
            for (i, v) in part.iter_mut().enumerate() {
                let (x, y) = grid.coords(i);
                if !near(x as f64 + 0.5, y as f64 + 0.5) {
                    *v = f32::NAN;
                    outside += 1;
                }
            }
            assert!(outside > 0, "case {case}: the box holds the whole grid");
            let full =
                search(&grid, (&field, &bounds_of(&grid, &field, &params)), &normals, logged, sigma, &params, true);
            let within =
                search(&grid, (&part, &bounds_of(&grid, &part, &params)), &normals, logged, sigma, &params, true);
            assert_eq!(within.0, full.0, "case {case}");
            assert_eq!(within.1.map(f64::to_bits), full.1.map(f64::to_bits), "case {case}");
        }
    }

    #[test]
    fn farther_is_hypot_bit_for_bit() {
        let mut rng = Rng::new(4);
        let a_values = [1.5, 1.0, 0.3, 2.0f64.sqrt(), 0.0, -1.0, f64::NAN, f64::INFINITY, 1e-300, 1e300];
        for _ in 0..200_000 {
            let a = a_values[rng.below(a_values.len())];
            // Distances at, near and far from a, on a lattice of quarter metres and off it.
            let (s, f) = match rng.below(3) {
                0 => {
                    ([rng.below(13) as f64 - 6.0, rng.below(13) as f64 - 6.0], [0.25 * (rng.below(9) as f64 - 4.0); 2])
                }
                1 => {
                    let t = rng.range(0.0, std::f64::consts::TAU);
                    let d = a * (1.0 + rng.range(-1e-15, 1e-15));
                    ([d * t.cos(), d * t.sin()], [0.0, 0.0])
                }
                _ => {
                    let y = if rng.chance(0.1) { f64::NAN } else { rng.range(-1.0, 1.0) };
                    ([rng.range(-5.0, 5.0), rng.range(-5.0, 5.0)], [rng.range(-1.0, 1.0), y])
                }
            };
            assert_eq!(farther(s, f, a), libm::hypot(s[0] - f[0], s[1] - f[1]) > a, "{s:?} {f:?} {a}");
        }
    }

    #[test]
    fn giving_up_on_hopeless_poses_changes_no_placement() {
        let (grid, field) = l_building();
        let mut rng = Rng::new(11);
        let (mut scored_pruned, mut scored_full, mut scored_unbounded, mut placed) = (0, 0, 0, 0);
        for case in 0..200 {
            let (normals, logged) = logged_corner_scan(&mut rng);
            let params = SurfaceParams {
                beta: [0.5, 2.0, 0.1][case % 3],
                threshold: if case % 2 == 0 { 0.0 } else { 0.6 },
                min_margin: if case % 4 == 0 { f64::NEG_INFINITY } else { 3.0 },
                ..SurfaceParams::default()
            };
            let sigma = rng.range(0.5, 2.5);
            let (bounds, none) = (bounds_of(&grid, &field, &params), vec![f32::NAN; grid.len()]);
            let (pruned, scores, a) = search(&grid, (&field, &bounds), &normals, logged, sigma, &params, true);
            let (full, full_scores, b) = search(&grid, (&field, &bounds), &normals, logged, sigma, &params, false);
            let (unbounded, unbounded_scores, c) =
                search(&grid, (&field, &none), &normals, logged, sigma, &params, true);
            assert_eq!(pruned, full, "case {case}");
            assert_eq!(unbounded, full, "case {case}");
            // The same log posteriors of the best pose and its rival, bit for bit.
            assert_eq!(scores.map(f64::to_bits), full_scores.map(f64::to_bits), "case {case}");
            assert_eq!(unbounded_scores.map(f64::to_bits), full_scores.map(f64::to_bits), "case {case}");
            placed += pruned.is_some() as usize;
            scored_pruned += a;
            scored_full += b;
            scored_unbounded += c;
        }
        println!(
            "{placed} of 200 placed; hits scored: {scored_pruned} with the bounds, {scored_unbounded} with the \
             count alone, {scored_full} without giving up"
        );
        // Both verdicts occur, and each shortcut does save work.
        assert!((20..180).contains(&placed), "{placed} of 200 placed");
        assert!(scored_unbounded * 10 < scored_full * 9, "{scored_unbounded} of {scored_full} hits scored");
        assert!(scored_pruned * 10 < scored_unbounded * 9, "{scored_pruned} of {scored_unbounded} hits scored");
    }

    #[test]
    fn a_free_run_stops_short_of_the_cell_it_ends_in() {
        use crate::engine::likelihood::tests::{BEAM_GRID, beam_origin, one_beam_scan};
        // Beams without a return vote free through the cells they leave before R_L and not for
        // the cell R_L falls in, however the walk's length rounds against R_L.
        let grid = BEAM_GRID;
        let mut rng = Rng::new(23);
        for _ in 0..5000 {
            let xy = beam_origin(&mut rng);
            let (yaw, r_l) = (rng.range(-3.2, 3.2), rng.range(0.5, 9.5));
            let lrs = LrsParams { max_range_m: r_l, reach_m: 30.0 };
            // Beyond the scanner's reach: no return.
            let scan = one_beam_scan(yaw, 40.0);
            let (mut labeler, mut delta) = (Labeler::new(grid), DeltaBuilder::new());
            vote_scan(&mut labeler, &scan, xy, yaw, &lrs, &mut delta);
            let mut imp = crate::engine::layers::Impulses::new(grid.len());
            imp.apply(&delta.finish());
            let free = imp
                .channel(Channel::SurfaceFree.index())
                .map_or(Vec::new(), |f| (0..grid.len()).filter(|&i| f[i] > 0).collect::<Vec<usize>>());
            let end = [xy[0] + libm::cos(yaw) * r_l, xy[1] + libm::sin(yaw) * r_l];
            let mut walked: Vec<usize> =
                CellWalk::new(&grid, cell_coords(&grid, xy), cell_coords(&grid, end)).map(|(c, _, _)| c).collect();
            assert_eq!(walked.pop(), grid.index_at(end), "the walk ends in R_L's cell ({xy:?}, {yaw}, {r_l})");
            walked.sort_unstable();
            assert_eq!(free, walked, "free: the cells before R_L's ({xy:?}, {yaw}, {r_l})");
        }
    }
}
