//! A paper-literal reference implementation of Sections IV-A to IV-C, kept as the correctness
//! oracle of the fast engine (`tests/reference_*.rs`) and as the baseline its benchmarks are
//! measured against (`benches/engine.rs`).
//!
//! It does what the paper's text says, in the most direct way, and nothing the engine does to
//! be fast:
//! - Labels are sets per log, kept in ordered maps (no per-cell stamps, no sparse deltas).
//! - Steps (3)–(4) of IV-A and (2)/(4) of IV-B literally: every labelled cell adds its own
//!   kernel e(Δx, Δy) of Eq. 1, evaluated in f64 from the Gaussian distribution function, to
//!   every cell of its support in six f64 layers (no label counts, no separable convolution,
//!   no f32 taps, no fixed point unless asked for).
//! - No checkpoints and no caches: the layers after window k are computed from window 0 again
//!   ([`layers_at`]).
//! - The weights of Eq. 3 are searched by brute force ([`search_weights`]): every point of a
//!   grid over the simplex of W scores every window's evidence, instead of the particle filter
//!   of Eq. 5.
//!
//! What it shares with the engine are definitions, not shortcuts: the windows and logs of
//! III-C (`window`), the cells a line crosses (`raster`), scan normals and their agreement
//! (`normals`), the direction of a beam (`likelihood::BeamTable`), p(d) of Eq. 2 (`comm`), the
//! likelihood P(L, C, P | W) (`weights`) and the indoor σ bins. Two choices of the engine can be switched to the paper's own with
//! [`ReferenceOptions::paper`]: the 3σ disc as the kernel's support (the engine keeps the
//! square that holds it) and p(d) in full precision (the engine keeps it in 1/256 steps).

use super::comm::p_of_d;
use super::fusion::{CellClass, IndoorWeightSet, Shrinkage, WeightSet};
use super::grid::GridSpec;
use super::kernel::normal_cdf;
use super::layers::{Channel, INDOOR_BINS, KernelBank, Layer, UNIT};
use super::likelihood::{Beam, BeamTable, LabelRules, channels_for};
use super::normals::scan_normals;
use super::raster::{CellWalk, cell_coords, segment_cells, walk_segment};
use super::weights::{ALPHA, Evidence, HitEvidence, LinkEvidence, WeightFilter, WeightVector};
use super::window::{PositionLog, Window};
use super::{EngineConfig, Method};
use crate::drill::Drill;
use std::collections::BTreeMap;

/// The cells a labelled cell spreads to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Support {
    /// |Δx|, |Δy| ≤ ⌈3σ/S⌉: the engine's (separable) support.
    Square,
    /// Cell centres within 3σ: "we update those cells within distance 3σ_g" (IV-A).
    Disc,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReferenceOptions {
    pub support: Support,
    /// p(d) of Eq. 2 unrounded; otherwise in the engine's 1/256 steps.
    pub exact_p_of_d: bool,
}

impl ReferenceOptions {
    /// The engine's two choices, so that its layers must match to float tolerance.
    pub fn like_engine() -> ReferenceOptions {
        ReferenceOptions { support: Support::Square, exact_p_of_d: false }
    }

    /// The paper's text.
    pub fn paper() -> ReferenceOptions {
        ReferenceOptions { support: Support::Disc, exact_p_of_d: true }
    }
}

/// e(Δx, Δy) of Eq. 1: the mass of N(0, σ²I) over the cell at offset (Δx, Δy) cells, in f64.
/// σ = 0 is no spreading (the log-odds baseline).
pub fn eq1(sigma_m: f64, cell_m: f64, dx: i64, dy: i64) -> f64 {
    if sigma_m.is_nan() || sigma_m <= 0.0 {
        return if dx == 0 && dy == 0 { 1.0 } else { 0.0 };
    }
    // The integral over a square of an isotropic Gaussian is the product of the integrals
    // over its sides.
    let side = |d: i64| {
        let c = d as f64 * cell_m;
        normal_cdf((c + cell_m / 2.0) / sigma_m) - normal_cdf((c - cell_m / 2.0) / sigma_m)
    };
    side(dx) * side(dy)
}

/// The offsets and values one labelled cell spreads.
#[derive(Clone, Debug, PartialEq)]
struct Spread {
    sigma_m: f64,
    cells: Vec<(i64, i64, f64)>,
    mass: f64,
}

impl Spread {
    fn new(sigma_m: f64, cell_m: f64, support: Support) -> Spread {
        let r = if sigma_m > 0.0 { (3.0 * sigma_m / cell_m).ceil() as i64 } else { 0 };
        let mut cells = Vec::new();
        for dy in -r..=r {
            for dx in -r..=r {
                let inside = match support {
                    Support::Square => true,
                    Support::Disc => ((dx * dx + dy * dy) as f64).sqrt() * cell_m <= 3.0 * sigma_m || r == 0,
                };
                if inside {
                    cells.push((dx, dy, eq1(sigma_m, cell_m, dx, dy)));
                }
            }
        }
        let mass = cells.iter().map(|c| c.2).sum();
        Spread { sigma_m, cells, mass }
    }
}

/// The six layers H of Section III-D in f64.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceLayers {
    pub grid: GridSpec,
    pub h: Vec<Vec<f64>>,
}

impl ReferenceLayers {
    pub fn get(&self, l: Layer) -> &[f64] {
        &self.h[l.index()]
    }

    /// Eq. 3 and Eq. 4 and the engine's indoor/outdoor merge, in f64: the class of every cell
    /// before anti-aliasing, with M and M̃; with `shrink`, each cell's M and M̃ blended with the
    /// prior's as [`Shrinkage`] defines it.
    pub fn fuse(
        &self,
        w: &WeightSet,
        wi: &IndoorWeightSet,
        shrink: Option<&Shrinkage>,
    ) -> (Vec<CellClass>, Vec<f64>, Vec<f64>) {
        let n = self.grid.len();
        let (po, pm, co, cm) = (self.get(Layer::Po), self.get(Layer::Pm), self.get(Layer::Co), self.get(Layer::Cm));
        let (ipo, ipm) = (self.get(Layer::InPo), self.get(Layer::InPm));
        let eq3 = |[a, b, c, d]: [f64; 4], i: usize| a * po[i] - b * pm[i] + c * co[i] - d * cm[i];
        let eq4 = |[a, b]: [f64; 2], i: usize| a * ipo[i] - b * ipm[i];
        let (ws, wis) = ([w.w_po, w.w_pm, w.w_co, w.w_cm], [wi.w_po, wi.w_pm]);
        // M − α = λ·(M_w − α) + (1 − λ)·M_prior, λ = n / (n + n0) and 0 without evidence.
        let blend = |n: f64, n0: f64, m: f64, p: f64, alpha: f64| {
            let lambda = if n > 0.0 { n / (n + n0) } else { 0.0 };
            lambda * m + (1.0 - lambda) * (p + alpha)
        };
        let (m, mi): (Vec<f64>, Vec<f64>) = match shrink {
            None => ((0..n).map(|i| eq3(ws, i)).collect(), (0..n).map(|i| eq4(wis, i)).collect()),
            Some(s) => {
                let (p, pi, n0) = (s.prior.map(f64::from), s.prior_indoor.map(f64::from), f64::from(s.n0));
                (
                    (0..n).map(|i| blend(p[0] * po[i] + p[1] * pm[i], n0, eq3(ws, i), eq3(p, i), w.alpha)).collect(),
                    (0..n)
                        .map(|i| blend(pi[0] * ipo[i] + pi[1] * ipm[i], n0, eq4(wis, i), eq4(pi, i), wi.alpha))
                        .collect(),
                )
            }
        };
        let classes = (0..n)
            .map(|i| {
                let obstacle = if ipo[i] + ipm[i] > po[i] + pm[i] { mi[i] >= wi.alpha } else { m[i] >= w.alpha };
                if obstacle { CellClass::Obstacle } else { CellClass::Movable }
            })
            .collect();
        (classes, m, mi)
    }

    /// Bilinear value and gradient of a layer at a world point, as the engine samples its f32
    /// layers (cell centres, central differences), in f64.
    pub fn sample(&self, l: Layer, xy: [f64; 2]) -> Option<(f64, [f64; 2])> {
        let g = &self.grid;
        let [u, v] = g.cell_from_world(xy);
        let (fu, fv) = (u - 0.5, v - 0.5);
        if !(fu >= 0.0 && fv >= 0.0) {
            return None;
        }
        let (x0, y0) = (fu as usize, fv as usize);
        if x0 + 1 >= g.width || y0 + 1 >= g.height {
            return None;
        }
        let (tx, ty) = (fu - x0 as f64, fv - y0 as f64);
        let f = self.get(l);
        let at = |x: usize, y: usize| f[y * g.width + x];
        let (v00, v10, v01, v11) = (at(x0, y0), at(x0 + 1, y0), at(x0, y0 + 1), at(x0 + 1, y0 + 1));
        let value = v00 * (1.0 - tx) * (1.0 - ty) + v10 * tx * (1.0 - ty) + v01 * (1.0 - tx) * ty + v11 * tx * ty;
        let gx = ((v10 - v00) * (1.0 - ty) + (v11 - v01) * ty) / g.cell_m;
        let gy = ((v01 - v00) * (1.0 - tx) + (v11 - v10) * tx) / g.cell_m;
        Some((value, [gx, gy]))
    }
}

/// One log's labels: cell → channel (movable), cell → (channel, amount) (obstacle).
#[derive(Default)]
struct LogLabels {
    movable: BTreeMap<usize, Channel>,
    obstacle: BTreeMap<usize, (Channel, f64)>,
}

impl LogLabels {
    /// A cell is labelled once per log; the first label decides its channel.
    fn movable(&mut self, cell: usize, ch: Channel) {
        self.movable.entry(cell).or_insert(ch);
    }

    /// …and an obstacle cell keeps the largest amount it is given.
    fn obstacle(&mut self, cell: usize, ch: Channel, amount: f64) {
        let e = self.obstacle.entry(cell).or_insert((ch, amount));
        e.1 = e.1.max(amount);
    }
}

/// Sections IV-A and IV-B applied window by window to f64 layers.
#[derive(Debug)]
pub struct ReferenceEngine {
    pub config: EngineConfig,
    pub options: ReferenceOptions,
    rules: LabelRules,
    kernels: KernelBank,
    /// Per storage channel (layer and σ bin), what one label spreads.
    spreads: Vec<Spread>,
    layers: ReferenceLayers,
    /// Label amounts per storage channel, and cells with any outdoor / indoor label (what the
    /// engine's normalising scales divide by).
    totals: Vec<f64>,
    outdoor_cells: Vec<bool>,
    indoor_cells: Vec<bool>,
    previous: Vec<Option<PositionLog>>,
    windows: usize,
}

impl ReferenceEngine {
    pub fn new(config: EngineConfig, options: ReferenceOptions) -> ReferenceEngine {
        let cell = config.grid.cell_m;
        let spread = config.method.spreads();
        let kernels = KernelBank::new(config.gps_sigma_m, config.pdr_sigma_m, cell, spread);
        let sigma = |s: f64| if spread { s } else { 0.0 };
        let spreads = (0..4 + 2 * INDOOR_BINS)
            .map(|c| match Channel::from_index(c) {
                Channel::Layer(Layer::InPo | Layer::InPm, b) => {
                    Spread::new(sigma(kernels.indoor_sigmas_m[b]), cell, options.support)
                }
                _ => Spread::new(sigma(config.gps_sigma_m), cell, options.support),
            })
            .collect();
        let n = config.grid.len();
        ReferenceEngine {
            rules: config.method.rules(config.max_step_m),
            kernels,
            spreads,
            layers: ReferenceLayers { grid: config.grid, h: vec![vec![0.0; n]; 6] },
            totals: vec![0.0; 4 + 2 * INDOOR_BINS],
            outdoor_cells: vec![false; n],
            indoor_cells: vec![false; n],
            previous: Vec::new(),
            windows: 0,
            options,
            config,
        }
    }

    pub fn layers(&self) -> &ReferenceLayers {
        &self.layers
    }

    /// Windows ingested.
    pub fn len(&self) -> usize {
        self.windows
    }

    pub fn is_empty(&self) -> bool {
        self.windows == 0
    }

    /// s_l: the mean of each outdoor layer over cells with an outdoor label, and of each
    /// indoor layer over cells with an indoor label (1 while a layer is empty).
    pub fn scales(&self) -> ([f64; 4], [f64; 2]) {
        let count = |v: &[bool]| v.iter().filter(|&&b| b).count();
        let (out_n, in_n) = (count(&self.outdoor_cells), count(&self.indoor_cells));
        let mean = |mass: f64, n: usize| if mass > 0.0 && n > 0 { mass / n as f64 } else { 1.0 };
        let mass = |c: usize| self.totals[c] * self.spreads[c].mass;
        let outdoor = std::array::from_fn(|l| mean(mass(l), out_n));
        let bins = |l: Layer| (0..INDOOR_BINS).map(|b| mass(Channel::Layer(l, b).index())).sum::<f64>();
        (outdoor, [mean(bins(Layer::InPo), in_n), mean(bins(Layer::InPm), in_n)])
    }

    /// Steps (3)–(4): a label spreads e(Δx, Δy) of its own kernel to every cell of its support.
    fn spread(&mut self, cell: usize, ch: Channel, amount: f64) {
        let c = ch.index();
        let Channel::Layer(layer, _) = ch else { return };
        let g = self.layers.grid;
        let (x, y) = g.coords(cell);
        let out = &mut self.layers.h[layer.index()];
        for &(dx, dy, e) in &self.spreads[c].cells {
            let (xx, yy) = (x as i64 + dx, y as i64 + dy);
            if xx >= 0 && yy >= 0 && (xx as usize) < g.width && (yy as usize) < g.height {
                out[yy as usize * g.width + xx as usize] += amount * e;
            }
        }
        self.totals[c] += amount;
        if c < 4 {
            self.outdoor_cells[cell] = true;
        } else {
            self.indoor_cells[cell] = true;
        }
    }

    fn apply(&mut self, labels: LogLabels) {
        for (cell, ch) in labels.movable {
            self.spread(cell, ch, 1.0);
        }
        for (cell, (ch, amount)) in labels.obstacle {
            self.spread(cell, ch, amount);
        }
    }

    /// Labels window k and spreads its labels (the windows must come in order).
    pub fn ingest(&mut self, drill: &Drill, window: &Window) {
        let grid = self.config.grid;
        let (rules, lrs) = (self.rules, self.config.lrs);
        if self.previous.len() < window.positions.len() {
            self.previous.resize(window.positions.len(), None);
        }
        // Beam directions as the engine computes them (its unit vectors turned by the heading):
        // the same direction computed another way differs in the last bit, and a beam through a
        // cell corner may then cross the other neighbour.
        let (mut beams, mut dirs) = (BeamTable::default(), Vec::new());
        for (node, current) in window.positions.iter().enumerate() {
            let mut log = LogLabels::default();
            // IV-A (1): each beam of each scan; labels take the flag of P_i^k (or of the scan's
            // own pose when the position is unknown).
            let poses = window.lrs.iter().filter(|l| l.node as usize == node).flat_map(|l| l.scans.iter());
            for pose in poses.filter(|_| rules.lrs) {
                if pose.indoor && !rules.indoor {
                    continue;
                }
                let Some(scan) = drill.scans.get(pose.scan) else { continue };
                let (obstacle_ch, movable_ch) = match current {
                    Some(p) => channels_for(p.indoor, p.sigma_m, &self.kernels),
                    None => channels_for(pose.indoor, pose.sigma_m, &self.kernels),
                };
                beams.directions(scan, pose.yaw_rad, &mut dirs);
                for (range, d) in scan.ranges_m.iter().zip(&dirs) {
                    let d_h = match lrs.classify(range) {
                        Beam::Invalid => continue,
                        Beam::Clear => f64::INFINITY,
                        Beam::Hit(r) => r,
                    };
                    let cut = d_h.is_finite() && !rules.obstacle_to_range;
                    let end = if cut { d_h } else { lrs.max_range_m };
                    let b = [pose.xy[0] + d[0] * end, pose.xy[1] + d[1] * end];
                    let walk = CellWalk::new(&grid, cell_coords(&grid, pose.xy), cell_coords(&grid, b));
                    // A beam whose walk ends at its surface (cut there, or a surface at R_L)
                    // ends in the obstacle cell: the one it leaves at the walk's end.
                    let ends_at_surface = d_h.is_finite() && d_h >= end;
                    let length_m = walk.length_m();
                    for (cell, _, exit) in walk {
                        let movable = if ends_at_surface { exit < length_m } else { exit <= d_h };
                        if movable {
                            log.movable(cell, movable_ch);
                        } else {
                            log.obstacle(cell, obstacle_ch, 1.0);
                        }
                    }
                }
            }
            // IV-A (2): the walk from P_i^(k−1) to P_i^k.
            if rules.trajectories
                && let (Some(a), Some(b)) = (self.previous.get(node).copied().flatten(), current)
                && (rules.indoor || !b.indoor)
                && ((a.xy[0] - b.xy[0]).powi(2) + (a.xy[1] - b.xy[1]).powi(2)).sqrt() <= rules.max_step_m
            {
                let ch = channels_for(b.indoor, b.sigma_m, &self.kernels).1;
                walk_segment(&grid, a.xy, b.xy, |cell, _, _| log.movable(cell, ch));
            }
            self.apply(log);
        }
        // IV-B: heard links movable, failed ones obstacle with p(d).
        if rules.comm {
            for c in &window.comms {
                let mut log = LogLabels::default();
                for link in &c.links {
                    if link.heard {
                        walk_segment(&grid, c.from, link.to, |cell, _, _| {
                            log.movable(cell, Channel::Layer(Layer::Cm, 0))
                        });
                    } else {
                        let p = p_of_d(link.distance_m, self.config.radio_range_m);
                        let p = if self.options.exact_p_of_d { p } else { (p * UNIT as f64).round() / UNIT as f64 };
                        if p > 0.0 {
                            walk_segment(&grid, c.from, link.to, |cell, _, _| {
                                log.obstacle(cell, Channel::Layer(Layer::Co, 0), p)
                            });
                        }
                    }
                }
                self.apply(log);
            }
        }
        for (prev, cur) in self.previous.iter_mut().zip(&window.positions) {
            *prev = *cur;
        }
        self.windows += 1;
    }

    /// The evidence window `window` offers the outdoor weights against the layers so far
    /// (so through the previous window, when called before [`ReferenceEngine::ingest`]):
    /// the normals of the middle scan of each outdoor LRS log and every link, unsampled.
    pub fn evidence(&self, drill: &Drill, window: &Window) -> Evidence {
        let mut ev = Evidence::default();
        let (scales, _) = self.scales();
        let layers = [Layer::Po, Layer::Pm, Layer::Co, Layer::Cm];
        for log in &window.lrs {
            let Some(pose) = log.scans.get(log.scans.len() / 2) else { continue };
            let Some(scan) = drill.scans.get(pose.scan) else { continue };
            if pose.indoor {
                continue;
            }
            for h in scan_normals(scan, pose.yaw_rad, &self.config.lrs, self.config.filter.hits_per_scan) {
                let p = [pose.xy[0] + h.rel[0], pose.xy[1] + h.rel[1]];
                let mut e = HitEvidence {
                    values: [0.0; 4],
                    grads: [[0.0; 2]; 4],
                    normal: [h.normal[0] as f32, h.normal[1] as f32],
                };
                let mut inside = true;
                for (i, &l) in layers.iter().enumerate() {
                    match self.layers.sample(l, p) {
                        Some((v, g)) => {
                            e.values[i] = (v / scales[i]) as f32;
                            e.grads[i] = [(g[0] / scales[i]) as f32, (g[1] / scales[i]) as f32];
                        }
                        None => inside = false,
                    }
                }
                if inside {
                    ev.hits.push(e);
                }
            }
        }
        for c in &window.comms {
            for link in &c.links {
                let cells: Vec<[f32; 4]> = segment_cells(&self.config.grid, c.from, link.to)
                    .into_iter()
                    .map(|cell| std::array::from_fn(|l| (self.layers.h[l][cell] / scales[l]) as f32))
                    .collect();
                if !cells.is_empty() {
                    ev.links.push(LinkEvidence::pruned(link.heard, &cells));
                }
            }
        }
        ev
    }
}

/// The layers after window k, computed from window 0 again (no checkpoints).
pub fn layers_at(
    drill: &Drill,
    config: &EngineConfig,
    windows: &[Window],
    k: usize,
    options: ReferenceOptions,
) -> ReferenceLayers {
    let mut r = ReferenceEngine::new(config.clone(), options);
    for w in windows.iter().take(k + 1) {
        r.ingest(drill, w);
    }
    r.layers
}

/// The best outdoor weights of a grid search.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightSearch {
    /// The grid point of highest total log likelihood (normalised units, Σw = 4).
    pub best: WeightVector,
    pub log_likelihood: f64,
    /// Every grid point with its total, in grid order.
    pub scores: Vec<(WeightVector, f64)>,
}

/// The points of the simplex Σw = 4 on a grid of `step` (w ≥ 0), each with every α of `alphas`.
pub fn weight_grid(step: f64, alphas: &[f64]) -> Vec<WeightVector> {
    let n = (4.0 / step).round() as usize;
    let mut out = Vec::new();
    for a in 0..=n {
        for b in 0..=n - a {
            for c in 0..=n - a - b {
                let d = n - a - b - c;
                for &alpha in alphas {
                    let mut x = [a as f64 * step, b as f64 * step, c as f64 * step, d as f64 * step, 0.0];
                    x[ALPHA] = alpha;
                    out.push(x);
                }
            }
        }
    }
    out
}

/// Brute force in place of Eq. 5: the total over windows 0..=k of log P(L^k, C^k, P^k | W)
/// (each window scored against the layers through the window before, as the engine does),
/// for every W of `grid`, with the engine's likelihood. With a random-walk step of zero the
/// posterior of Eq. 5 is this total; the filter tracks its maximum.
pub fn search_weights(
    drill: &Drill,
    config: &EngineConfig,
    windows: &[Window],
    k: usize,
    grid: &[WeightVector],
    options: ReferenceOptions,
) -> WeightSearch {
    let filter = WeightFilter::new(config.filter, 4, config.seed);
    let mut r = ReferenceEngine::new(EngineConfig { method: Method::Adaptive, ..config.clone() }, options);
    let mut totals = vec![0.0; grid.len()];
    for w in windows.iter().take(k + 1) {
        let ev = r.evidence(drill, w);
        for (t, x) in totals.iter_mut().zip(grid) {
            if let Some(ll) = filter.log_likelihood(x, &ev) {
                *t += ll;
            }
        }
        r.ingest(drill, w);
    }
    let scores: Vec<(WeightVector, f64)> = grid.iter().copied().zip(totals).collect();
    let (best, log_likelihood) = scores
        .iter()
        .copied()
        .fold(([1.0, 1.0, 1.0, 1.0, 0.0], f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
    WeightSearch { best, log_likelihood, scores }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq1_is_the_engine_kernel_in_f64_and_the_disc_drops_only_corners() {
        let sigma = 3f64.sqrt();
        let k = super::super::kernel::Kernel::new(sigma, 1.0);
        for d in -6i64..=6 {
            for e in -6i64..=6 {
                // f32 taps: about 7 significant digits.
                assert!((eq1(sigma, 1.0, d, e) - k.e(d, e)).abs() < 1e-8 * k.peak().max(1.0));
            }
        }
        let (square, disc) = (Spread::new(sigma, 1.0, Support::Square), Spread::new(sigma, 1.0, Support::Disc));
        assert_eq!(square.cells.len(), 169);
        assert!(disc.cells.len() < 169 && disc.mass < square.mass);
        // What the disc leaves out is at most e^(−9/2) of the centre per cell.
        let peak = eq1(sigma, 1.0, 0, 0);
        let dropped: Vec<f64> =
            square.cells.iter().filter(|c| !disc.cells.iter().any(|d| (d.0, d.1) == (c.0, c.1))).map(|c| c.2).collect();
        assert!(dropped.iter().all(|&v| v <= (-4.5f64).exp() * peak));
    }

    #[test]
    fn the_weight_grid_covers_the_simplex() {
        let g = weight_grid(1.0, &[0.0]);
        // Compositions of 4 into 4 parts: C(7, 3) = 35.
        assert_eq!(g.len(), 35);
        assert!(g.iter().all(|x| (x[..4].iter().sum::<f64>() - 4.0).abs() < 1e-12));
    }
}
