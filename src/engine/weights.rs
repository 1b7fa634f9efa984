//! Adaptive weights by recursive Bayesian estimation (Section IV-C, Eq. 5 and 6).
//!
//! Each window the posterior P(W^k | logs through k) takes the transition P(W^k | W^(k−1)), a
//! Gaussian random walk "with mean 0", and is multiplied by the likelihood
//! P(L^k, C^k, P^k | W^k). Two ways of carrying it ([`FilterKind`]):
//! - `Gaussian` (the default): a Gaussian on the simplex. The random walk adds its covariance;
//!   the window's log-likelihood is scored at sigma points a standard deviation from the mean
//!   along the columns of its covariance's Cholesky factor, fitted by a quadratic, and the product
//!   of the two is the new Gaussian. 10 likelihood evaluations a window outdoors and 3 indoors,
//!   against 128 and 64 particles, and nothing random. Its estimate is the mean, its spread the
//!   standard deviation along each weight.
//! - `Particles`: weighted particles that take random-walk steps and are resampled when the
//!   effective sample size falls below half. The estimate is the posterior mean
//!   (`Point::Mean`; the particle of highest kernel-density posterior is `Point::Density`),
//!   with the weighted standard deviation as the spread.
//!
//! On the simulated fields both give the same accuracy within the seeds' spread, also with
//! paper-literal positions where the weights matter most (docs/engine.md, "The Gaussian
//! filter"); the Gaussian one costs a twelfth of the likelihood evaluations.
//!
//! Choices the paper leaves open, and why (docs/engine.md has the measurements):
//! - Scale. M ≥ α is unchanged when all weights and α scale together, so the weights live on
//!   the simplex Σw = 4 (outdoor) or Σw = 2 (indoor) and multiply normalised layers
//!   Ĥ_l = H_l / s_l. s_l is s̄ / e_l, e_l the layer's empirical weight (Section V-B-2,
//!   `Method::Empirical`) and s̄ = Σ e_l·m_l / 4 over the layers' means m_l over observed cells,
//!   so that w = 1 each is the empirical map at every window and the Ĥ_l still average about one (α is
//!   in units of "one mean cell"). The weights applied to raw H are w_l / s_l, which
//!   [`Estimate::raw`] returns.
//! - Prior. The paper's recursion needs P(W^0); the empirical weights are the prior knowledge
//!   it has, so the particles start from a symmetric Dirichlet(κ) on the simplex, centred on
//!   w = 1 each (κ = 20: about ±0.2 a weight; κ = 1 is uniform), plus one particle exactly there;
//!   the Gaussian starts with the Dirichlet's mean and covariance.
//! - Evidence per window. The hits of a scan share its pose error and all of a window's items
//!   score the same map, so they are far from independent; each source's window counts as
//!   `items` = 4 items whatever its size. Summed over hundreds of items, a window's evidence
//!   outweighed any prior and the estimate wandered around the empirical weights, which on the
//!   simulated fields are already a local optimum of the CRR (docs/engine.md).
//! - Predictive likelihood. Window k's logs are scored against the map through window k − 1:
//!   a map always agrees with the logs that built it, which would reward whichever layers a
//!   window's own logs fill.
//! - P(L, P | W) = σ(β_L·(Σ_h (a_h − 1) + Σ_c (v_c − 1))): a_h ∈ [−1, 1] is the agreement of hit
//!   h's scan normal with the map normal ([`super::normals::agreement`]); the sigmoid is centred
//!   on perfect agreement, so over the range met in practice it is an exponential, a von
//!   Mises–Fisher likelihood of the normals, and more hits are more evidence. (A sigmoid of the
//!   mean agreement saturates near 1, where good maps live, and leaves the weights
//!   unidentified.) Departure: v_c ∈ [−1, 1] adds the beams' own verdicts, tanh((M̂ − α)/τ)
//!   a metre behind a hit (obstacle) and its negative halfway along a beam (movable), so that
//!   the open space a scan saw counts, not only its surfaces.
//! - α is held at 0 by default (`alpha_limit = 0`): estimating it, the filter drifted to small
//!   negative α, which turns weakly observed open ground obstacle (docs/engine.md).
//! - P(C, P | W) = σ(β_C·(L_NP − n)), L_NP = L_N − L_P (η_N = η_P = 1): L_N sums over failed
//!   links tanh(max over the link's cells of (M̂ − α)/τ), L_P the same over heard links, so each
//!   link adds at most 1 and a consistent link (an obstacle cell on a failed link, none on a
//!   heard one) approaches it. α enters because the map calls a cell obstacle when M ≥ α, not
//!   M ≥ 0.
//! - The two are multiplied (`Combine::Product`): the paper calls L and C independent, and
//!   independent evidence multiplies. The paper's average (`Combine::Average`) is kept as an
//!   option; with it, whichever source is less surprised dominates every window.
//! - A window with neither hits nor links leaves the posterior as it was.

use super::normals::{CHUNK, Lanes, agreement_lanes, tanhf_chunk};
use crate::rng::Rng;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Weights and α of one filter: [w_po, w_pm, w_co, w_cm, α] outdoors, [w_po, w_pm, 0, 0, α]
/// indoors (normalised units, see the module doc).
pub type WeightVector = [f64; 5];

pub const ALPHA: usize = 4;
/// The sign each weight's layer takes in M (Eq. 3).
pub const SIGNS: [f32; 4] = [1.0, -1.0, 1.0, -1.0];

/// The most particles the particle filter takes (the default is 128): each costs its weight
/// vector in memory and a likelihood evaluation per window.
pub const MAX_PARTICLES: usize = 100_000;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilterParams {
    /// How the posterior is carried.
    pub kind: FilterKind,
    /// Particles of [`FilterKind::Particles`], at most [`MAX_PARTICLES`].
    pub particles: usize,
    /// Standard deviation of the random-walk step of each weight.
    pub step_w: f64,
    pub step_alpha: f64,
    /// α is kept in [−alpha_limit, alpha_max] (normalised units).
    pub alpha_limit: f64,
    /// The largest α. 0 keeps cells without evidence (M = 0) obstacle: unexplored space is not
    /// a street to send anyone down.
    pub alpha_max: f64,
    pub beta_lrs: f64,
    pub beta_comm: f64,
    /// τ of the link consistency, normalised units.
    pub tau_comm: f64,
    pub combine: Combine,
    /// When positive, each source's evidence in a window counts as this many items whatever
    /// its size (a tempered likelihood: the items share pose errors and the map, and a source
    /// with many items does not outvote one with few); 0 sums them.
    pub items: f64,
    /// Weight of one beam-cell verdict next to one normal agreement in P(L, P | W); 0 leaves
    /// P(L, P | W) to the normals alone, as in the paper.
    pub beam_weight: f64,
    /// Beams per scan whose cells are scored.
    pub beams_per_scan: usize,
    /// d₀ of the map-normal magnitude φ, metres.
    pub d0_m: f64,
    /// Scan normals scored per scan.
    pub hits_per_scan: usize,
    /// Links scored per window (a seeded sample when there are more).
    pub links_per_window: usize,
    /// Concentration κ of the symmetric Dirichlet prior the particles start from: 1 is uniform
    /// on the simplex, larger κ gathers them around w = 1 each (the empirical weights).
    pub prior_kappa: f64,
    /// What the particle filter reports as W^k (the Gaussian reports its mean, also its mode).
    pub point: Point,
}

/// How [`WeightFilter`] carries the posterior P(W^k | logs through k).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FilterKind {
    /// Weighted particles, resampled when their effective sample size falls below half.
    Particles,
    /// A Gaussian on the simplex, updated from the likelihood at sigma points.
    Gaussian,
}

/// The point estimate of W^k taken from the particles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Point {
    /// The particle of highest kernel-density posterior.
    Density,
    /// The posterior mean (on the simplex, since the simplex is convex).
    Mean,
}

impl Default for FilterParams {
    fn default() -> Self {
        FilterParams {
            kind: FilterKind::Gaussian,
            particles: 128,
            step_w: 0.03,
            step_alpha: 0.01,
            alpha_limit: 0.0,
            alpha_max: 0.0,
            beta_lrs: 0.25,
            beta_comm: 0.25,
            tau_comm: 0.5,
            combine: Combine::Product,
            items: 4.0,
            beam_weight: 1.0,
            beams_per_scan: 24,
            d0_m: 1.5,
            hits_per_scan: 48,
            links_per_window: 48,
            prior_kappa: 20.0,
            point: Point::Mean,
        }
    }
}

/// How P(L, P | W) and P(C, P | W) make P(L, C, P | W).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Combine {
    Product,
    Average,
}

/// One scan hit as the filter sees it: the normalised layers and their gradients there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitEvidence {
    pub values: [f32; 4],
    pub grads: [[f32; 2]; 4],
    pub normal: [f32; 2],
}

/// One link: the normalised layers of the cells it crosses, or of those that can hold the
/// maximum of M̂ ([`LinkEvidence::pruned`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LinkEvidence {
    pub heard: bool,
    /// How many cells.
    len: usize,
    /// The cells [`CHUNK`] at a time, by layer: `lanes[k][l][i]` is layer l of cell
    /// k·CHUNK + i, the last chunk filled up with the first cell (which leaves the largest
    /// of the cells' M̂ as it is).
    lanes: Vec<[[f32; CHUNK]; 4]>,
}

impl LinkEvidence {
    /// Every cell the link crosses.
    pub fn new(heard: bool, cells: &[[f32; 4]]) -> LinkEvidence {
        let lanes = (0..cells.len().div_ceil(CHUNK))
            .map(|k| {
                let mut chunk = [[0.0; CHUNK]; 4];
                for i in 0..CHUNK {
                    let c = cells.get(k * CHUNK + i).unwrap_or(&cells[0]);
                    for (layer, v) in chunk.iter_mut().zip(c) {
                        layer[i] = *v;
                    }
                }
                chunk
            })
            .collect();
        LinkEvidence { heard, len: cells.len(), lanes }
    }

    /// The cells, in the order given.
    #[cfg(test)]
    fn cells(&self) -> Vec<[f32; 4]> {
        (0..self.len).map(|j| std::array::from_fn(|l| self.lanes[j / CHUNK][l][j % CHUNK])).collect()
    }

    /// The largest M̂ + α of the cells under the signed weights `w`, −∞ for none: each cell's
    /// `Σ_l w_l·c_l` summed in layer order (a NaN one passed over, as `f32::max` does).
    /// [`CHUNK`] cells side by side, each lane keeping the largest of its own: the largest of
    /// a set is the same whatever the order it is taken in, up to the sign of a zero, which
    /// `max − α` keeps only where α is 0, and adding that ±0 to the link's term leaves it as
    /// it was.
    fn largest(&self, w: &[f32; 4]) -> f32 {
        let mut best = [f32::NEG_INFINITY; CHUNK];
        for [c0, c1, c2, c3] in &self.lanes {
            // One operation per loop, so that the lanes stay side by side in vector registers;
            // the same sum, from −0, as `(0..4).map(|l| w[l] * c[l]).sum::<f32>()`.
            let mut t = [-0.0f32; CHUNK];
            for (c, wl) in [c0, c1, c2, c3].into_iter().zip(w) {
                for (t, c) in t.iter_mut().zip(c) {
                    *t += wl * c;
                }
            }
            for (b, t) in best.iter_mut().zip(t) {
                *b = b.max(t);
            }
        }
        best.into_iter().fold(f32::NEG_INFINITY, f32::max)
    }

    /// Without the dominated cells: with non-negative weights a cell no larger than another in
    /// every signed term can never hold the maximum of M̂ (f32 rounding is monotone, so not even
    /// in its last bit), and the link's likelihood is the same for every candidate W. Finding
    /// them costs a sort of the cells, which pays when many candidates score the link (the
    /// particles, the reference's brute force) and not for a handful of sigma points.
    pub fn pruned(heard: bool, cells: &[[f32; 4]]) -> LinkEvidence {
        let keep: Vec<[f32; 4]> = undominated(cells).into_iter().map(|i| cells[i]).collect();
        LinkEvidence::new(heard, &keep)
    }
}

/// Whether cell j's signed terms `b` dominate cell i's `a`: no smaller in any term, and larger
/// in one (or, for equal terms, the earlier cell).
fn dominates(b: &[f32; 4], j: usize, a: &[f32; 4], i: usize) -> bool {
    j != i && (0..4).all(|l| b[l] >= a[l]) && ((0..4).any(|l| b[l] > a[l]) || j < i)
}

/// The indices, in order, of the cells no other cell dominates in the signed terms.
///
/// Domination is a strict partial order, so every dominated cell is dominated by an undominated
/// one, and taking the cells in an order where a dominating cell comes before the cells it
/// dominates (terms descending, lexicographically, then the index), each needs checking only
/// against the undominated cells found so far: O(n·k) for k undominated cells, not O(n²).
fn undominated(cells: &[[f32; 4]]) -> Vec<usize> {
    // + 0.0 turns −0 into +0, which `>=` treats as equal and `total_cmp` would not.
    let signed: Vec<[f32; 4]> = cells.iter().map(|c| std::array::from_fn(|l| SIGNS[l] * c[l] + 0.0)).collect();
    let mut order: Vec<usize> = (0..cells.len()).collect();
    order.sort_by(|&i, &j| {
        (0..4)
            .map(|l| signed[j][l].total_cmp(&signed[i][l]))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(i.cmp(&j))
    });
    let mut keep: Vec<usize> = Vec::new();
    for i in order {
        if !keep.iter().any(|&j| dominates(&signed[j], j, &signed[i], i)) {
            keep.push(i);
        }
    }
    keep.sort_unstable();
    keep
}

/// Everything window k offers the filter.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Evidence {
    pub hits: Vec<HitEvidence>,
    pub links: Vec<LinkEvidence>,
    /// Cells a beam saw through (`false`) or a metre behind its hit (`true`): the normalised
    /// layers there and whether the beam says obstacle.
    pub beam_cells: Vec<([f32; 4], bool)>,
}

/// The filter's answer for one window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Estimate {
    /// The point estimate the map uses (normalised units; `FilterParams::point`).
    pub map: WeightVector,
    pub mean: WeightVector,
    pub std: WeightVector,
    /// The particles' effective sample size; 0 for the Gaussian filter, which has none.
    pub ess: f64,
    /// False when the window had no evidence and the posterior was carried over.
    pub updated: bool,
}

impl Estimate {
    /// Weights on raw layers (w_l / s_l) and α.
    pub fn raw(&self, scales: &[f64; 4]) -> WeightVector {
        let mut w = self.map;
        for l in 0..4 {
            w[l] /= scales[l].max(1e-12);
        }
        w
    }
}

/// The range of κ the prior accepts: below it Gamma(κ) variates underflow to 0, above it the
/// prior is a point and Marsaglia–Tsang's constants lose their meaning.
pub const PRIOR_KAPPA_RANGE: (f64, f64) = (0.05, 1e6);

/// κ within [`PRIOR_KAPPA_RANGE`], NaN counting as 1 (uniform).
fn prior_kappa(kappa: f64) -> f64 {
    if kappa.is_nan() { 1.0 } else { kappa.clamp(PRIOR_KAPPA_RANGE.0, PRIOR_KAPPA_RANGE.1) }
}

/// A Gamma(κ, 1) variate (Marsaglia and Tsang; κ = 1 is the exponential), κ within
/// [`PRIOR_KAPPA_RANGE`] (NaN counts as 1).
fn gamma(rng: &mut Rng, kappa: f64) -> f64 {
    let kappa = prior_kappa(kappa);
    if kappa == 1.0 {
        return -libm::log(1.0 - rng.uniform());
    }
    if kappa < 1.0 {
        return gamma(rng, kappa + 1.0) * libm::pow(1.0 - rng.uniform(), 1.0 / kappa);
    }
    let d = kappa - 1.0 / 3.0;
    let c = 1.0 / libm::sqrt(9.0 * d);
    loop {
        let x = rng.normal();
        // Cubed by multiplication, the same bits on every platform.
        let t = 1.0 + c * x;
        let v = t * t * t;
        if v <= 0.0 {
            continue;
        }
        let u = 1.0 - rng.uniform();
        if libm::log(u) < 0.5 * x * x + d - d * v + d * libm::log(v) {
            return d * v;
        }
    }
}

/// Scales non-negative weights to sum to `sum` (Σw = 4 outdoors, 2 indoors); weights that sum
/// to nothing or overflow become the empirical guess, 1 each.
fn onto_simplex(w: &mut [f64], sum: f64) {
    let s: f64 = w.iter().sum();
    if s > 1e-12 && s.is_finite() {
        for v in w.iter_mut() {
            *v *= sum / s;
        }
    } else {
        w.fill(1.0);
    }
}

/// ln σ(x), accurate for very negative x (where σ(x) underflows but ln σ(x) ≈ x).
fn log_sigmoid(x: f64) -> f64 {
    if x < -30.0 { x } else { -libm::log1p(libm::exp(-x)) }
}

/// The filter of Eq. 5 (outdoor, four weights) or Eq. 6 (indoor, two weights).
#[derive(Clone, Debug)]
pub struct WeightFilter {
    pub params: FilterParams,
    n_weights: usize,
    weight_sum: f64,
    posterior: Posterior,
    rng: Rng,
    last: Estimate,
}

/// The posterior as a [`FilterKind`] carries it.
#[derive(Clone, Debug)]
enum Posterior {
    Particles { particles: Vec<WeightVector>, log_w: Vec<f64> },
    Gaussian(Gaussian),
}

/// A Gaussian posterior on the weights' simplex (and α's range, when α is estimated): a mean
/// and the covariance of the coordinates z along orthonormal directions in which the weights
/// may move without leaving Σw = const.
#[derive(Clone, Debug)]
struct Gaussian {
    mean: WeightVector,
    /// 5 × d: the free directions, columns orthonormal.
    basis: DMatrix<f64>,
    /// d × d, of z.
    cov: DMatrix<f64>,
    /// d × d, the random-walk step's covariance, added each window.
    step: DMatrix<f64>,
}

impl Gaussian {
    /// The prior: centred on w = 1 each, with the spread of the particle filter's Dirichlet(κ)
    /// (whose covariance on the simplex Σw = n is n / (nκ + 1) along every direction of it),
    /// and α uniform over the same range as the particles' start.
    fn new(params: &FilterParams, n_weights: usize) -> Gaussian {
        let kappa = prior_kappa(params.prior_kappa);
        let n = n_weights as f64;
        let (alpha_lo, alpha_hi) = alpha_start(params);
        let (lo, hi) = alpha_range(params);
        let alpha_free = hi > lo;
        // Helmert directions: (1, …, 1, −k, 0, …) / √(k(k + 1)), k = 1..n−1, then α's axis.
        let mut columns: Vec<[f64; 5]> = (1..n_weights)
            .map(|k| {
                let norm = ((k * (k + 1)) as f64).sqrt();
                std::array::from_fn(|i| match i {
                    i if i < k => 1.0 / norm,
                    i if i == k => -(k as f64) / norm,
                    _ => 0.0,
                })
            })
            .collect();
        let mut prior = vec![n / (n * kappa + 1.0); columns.len()];
        let mut step = vec![params.step_w * params.step_w; columns.len()];
        if alpha_free {
            columns.push(std::array::from_fn(|i| if i == ALPHA { 1.0 } else { 0.0 }));
            prior.push(
                ((alpha_hi - alpha_lo) * (alpha_hi - alpha_lo) / 12.0).max(params.step_alpha * params.step_alpha),
            );
            step.push(params.step_alpha * params.step_alpha);
        }
        let d = columns.len();
        let mut mean = [0.0; 5];
        mean[..n_weights].fill(1.0);
        mean[ALPHA] = if alpha_free { 0.5 * (alpha_lo + alpha_hi) } else { 0.0 };
        Gaussian {
            mean,
            basis: DMatrix::from_fn(5, d, |i, j| columns[j][i]),
            cov: DMatrix::from_diagonal(&DVector::from_vec(prior)),
            step: DMatrix::from_diagonal(&DVector::from_vec(step)),
        }
    }

    /// The weights at z = `dz` from the mean, made feasible: no negative weight, on the simplex,
    /// α in its range.
    fn at(&self, dz: &DVector<f64>, n_weights: usize, weight_sum: f64, params: &FilterParams) -> WeightVector {
        let dx = &self.basis * dz;
        let mut x: WeightVector = std::array::from_fn(|i| self.mean[i] + dx[i]);
        feasible(&mut x, n_weights, weight_sum, params);
        x
    }

    /// Eq. 5/6 with a Gaussian posterior: the random-walk step widens it; the window's
    /// log-likelihood, fitted by a quadratic through sigma points one standard deviation from
    /// the mean along each column of the predicted covariance's Cholesky factor (and one point
    /// per pair of columns for the cross terms), multiplies it; the product is Gaussian again
    /// (a concave fit; a convex part of the fit is dropped, which leaves that direction to the
    /// prior). The likelihood is scored at 1 + 2d + d(d − 1)/2 points: 10 for the outdoor
    /// filter's d = 3 free directions, 3 for the indoor one's d = 1.
    fn update(
        &mut self,
        ll: impl Fn(&WeightVector) -> Option<f64>,
        n_weights: usize,
        weight_sum: f64,
        params: &FilterParams,
    ) {
        self.cov += &self.step;
        let d = self.cov.nrows();
        if d == 0 {
            return;
        }
        let l = self
            .cov
            .clone()
            .cholesky()
            .map(|c| c.l())
            .unwrap_or_else(|| DMatrix::from_diagonal(&self.cov.map_diagonal(|v| v.max(0.0).sqrt())));
        let h = SIGMA_SPACING;
        let score = |u: &DVector<f64>| ll(&self.at(&(&l * u), n_weights, weight_sum, params));
        let Some(l0) = score(&DVector::zeros(d)) else {
            return;
        };
        let axis = |i: usize, s: f64| DVector::from_fn(d, |j, _| if j == i { s * h } else { 0.0 });
        let plus: Vec<f64> = (0..d).map(|i| score(&axis(i, 1.0)).unwrap_or(l0)).collect();
        let minus: Vec<f64> = (0..d).map(|i| score(&axis(i, -1.0)).unwrap_or(l0)).collect();
        let g = DVector::from_fn(d, |i, _| (plus[i] - minus[i]) / (2.0 * h));
        let mut hess =
            DMatrix::from_fn(d, d, |i, j| if i == j { (plus[i] + minus[i] - 2.0 * l0) / (h * h) } else { 0.0 });
        for i in 0..d {
            for j in i + 1..d {
                let both = score(&(axis(i, 1.0) + axis(j, 1.0))).unwrap_or(l0);
                let c = (both - plus[i] - plus[j] + l0) / (h * h);
                hess[(i, j)] = c;
                hess[(j, i)] = c;
            }
        }
        // In u (z = mean + L·u) the prior is N(0, I): the posterior precision is I − H.
        let identity = DMatrix::<f64>::identity(d, d);
        let precision = match (&identity - &hess).cholesky() {
            Some(c) => c,
            None => {
                // Not positive definite: keep only the concave curvature along each direction.
                let diag = DMatrix::from_fn(d, d, |i, j| if i == j { 1.0 + (-hess[(i, i)]).max(0.0) } else { 0.0 });
                match diag.cholesky() {
                    Some(c) => c,
                    None => return,
                }
            }
        };
        let u = precision.solve(&g);
        let cov = &l * precision.inverse() * l.transpose();
        // A likelihood that is not finite somewhere (which no evidence should give) leaves the
        // predicted posterior as it is.
        if u.iter().chain(cov.iter()).all(|v| v.is_finite()) {
            self.mean = self.at(&(&l * &u), n_weights, weight_sum, params);
            self.cov = (&cov + cov.transpose()) * 0.5;
        }
    }
}

/// The range α is kept in, [−alpha_limit, alpha_max], made a range whatever the parameters hold
/// (`EngineConfig::set` refuses a negative or non-finite limit): a limit that is not a finite
/// non-negative number counts as 0, and an upper end below the lower one (or not finite) as the
/// lower.
fn alpha_range(params: &FilterParams) -> (f64, f64) {
    let lo = if params.alpha_limit >= 0.0 && params.alpha_limit.is_finite() { -params.alpha_limit } else { 0.0 };
    let hi = if params.alpha_max >= lo && params.alpha_max.is_finite() { params.alpha_max } else { lo };
    (lo, hi)
}

/// The range the prior spreads α over: the middle half of its limit, below `alpha_max`; inside
/// [`alpha_range`] whatever the parameters hold (a NaN limit gives [0, 0]).
fn alpha_start(params: &FilterParams) -> (f64, f64) {
    let (lo, hi) = alpha_range(params);
    (0.5 * lo, hi.min(-0.5 * lo))
}

/// Makes a weight vector feasible: negative weights 0, the rest scaled onto Σw = `weight_sum`,
/// α within [−alpha_limit, alpha_max].
fn feasible(x: &mut WeightVector, n_weights: usize, weight_sum: f64, params: &FilterParams) {
    for v in x.iter_mut().take(n_weights) {
        *v = v.max(0.0);
    }
    onto_simplex(&mut x[..n_weights], weight_sum);
    let (lo, hi) = alpha_range(params);
    x[ALPHA] = x[ALPHA].clamp(lo, hi);
}

/// Spacing of the sigma points, in standard deviations of the predicted posterior.
const SIGMA_SPACING: f64 = 1.0;

impl WeightFilter {
    /// `n_weights` is 4 outdoors and 2 indoors.
    pub fn new(params: FilterParams, n_weights: usize, seed: u64) -> WeightFilter {
        let mut rng = Rng::new(seed);
        let weight_sum = n_weights as f64;
        let posterior = match params.kind {
            FilterKind::Gaussian => Posterior::Gaussian(Gaussian::new(&params, n_weights)),
            FilterKind::Particles => {
                let n = params.particles.max(1);
                let mut particles = Vec::with_capacity(n);
                for i in 0..n {
                    let mut x = [0.0; 5];
                    if i == 0 {
                        // One particle starts at the empirical guess w = 1, α = 0.
                        x[..n_weights].fill(1.0);
                    } else {
                        // Symmetric Dirichlet(κ) on the simplex: normalised Gamma(κ) variates
                        // (κ = 1, exponentials, is uniform).
                        for v in x.iter_mut().take(n_weights) {
                            *v = gamma(&mut rng, params.prior_kappa);
                        }
                        onto_simplex(&mut x[..n_weights], weight_sum);
                        let (lo, hi) = alpha_start(&params);
                        x[ALPHA] = rng.range(lo, hi);
                    }
                    particles.push(x);
                }
                Posterior::Particles { particles, log_w: vec![0.0; n] }
            }
        };
        let mut f = WeightFilter { params, n_weights, weight_sum, posterior, rng, last: Estimate::default() };
        f.last = f.estimate(false);
        f
    }

    pub fn n_weights(&self) -> usize {
        self.n_weights
    }

    pub fn last(&self) -> Estimate {
        self.last
    }

    /// Log-likelihood of the window's evidence under one weight vector.
    pub fn log_likelihood(&self, x: &WeightVector, ev: &Evidence) -> Option<f64> {
        log_likelihood(&self.params, self.n_weights, x, ev)
    }

    /// One step of Eq. 5/6 with window k's evidence; returns the new estimate.
    pub fn update(&mut self, ev: &Evidence) -> Estimate {
        if ev.hits.is_empty() && ev.beam_cells.is_empty() && (ev.links.is_empty() || self.n_weights < 4) {
            self.last = Estimate { updated: false, ..self.last };
            return self.last;
        }
        let (params, nw, sum) = (self.params, self.n_weights, self.weight_sum);
        let ll = |x: &WeightVector| log_likelihood(&params, nw, x, ev);
        match &mut self.posterior {
            Posterior::Particles { particles, log_w } => {
                // Transition: a Gaussian random walk, projected back onto the simplex and α's
                // range.
                let (lo, hi) = alpha_range(&params);
                for x in particles.iter_mut() {
                    for v in x.iter_mut().take(nw) {
                        *v = (*v + self.rng.gaussian(0.0, params.step_w)).abs();
                    }
                    onto_simplex(&mut x[..nw], sum);
                    x[ALPHA] = (x[ALPHA] + self.rng.gaussian(0.0, params.step_alpha)).clamp(lo, hi);
                }
                for (x, lw) in particles.iter().zip(log_w.iter_mut()) {
                    if let Some(l) = ll(x) {
                        *lw += l;
                    }
                }
                let max = log_w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                for v in log_w.iter_mut() {
                    *v -= max;
                }
            }
            Posterior::Gaussian(g) => g.update(ll, nw, sum, &params),
        }
        let est = self.estimate(true);
        if let Posterior::Particles { particles, log_w } = &mut self.posterior
            && est.ess < 0.5 * particles.len() as f64
        {
            resample(particles, log_w, &mut self.rng);
        }
        self.last = est;
        est
    }

    fn estimate(&self, updated: bool) -> Estimate {
        match &self.posterior {
            Posterior::Particles { particles, log_w } => self.particle_estimate(particles, log_w, updated),
            Posterior::Gaussian(g) => {
                let full = &g.basis * &g.cov * g.basis.transpose();
                let std = std::array::from_fn(|i| full[(i, i)].max(0.0).sqrt());
                Estimate { map: g.mean, mean: g.mean, std, ess: 0.0, updated }
            }
        }
    }

    fn particle_estimate(&self, particles: &[WeightVector], log_w: &[f64], updated: bool) -> Estimate {
        let w = normalised_weights(log_w);
        let mut mean = [0.0; 5];
        for (x, &wi) in particles.iter().zip(&w) {
            for d in 0..5 {
                mean[d] += wi * x[d];
            }
        }
        let mut std = [0.0; 5];
        for (x, &wi) in particles.iter().zip(&w) {
            for d in 0..5 {
                std[d] += wi * (x[d] - mean[d]).powi(2);
            }
        }
        for v in &mut std {
            *v = v.sqrt();
        }
        let ess = 1.0 / w.iter().map(|v| v * v).sum::<f64>();
        if self.params.point == Point::Mean {
            return Estimate { map: mean, mean, std, ess, updated };
        }
        // Highest posterior density among the particles: a kernel density estimate with
        // Silverman's bandwidth per dimension (never below the random-walk step), so that the
        // estimate follows the bulk of the posterior rather than its heaviest single particle.
        let silverman = 1.06 * libm::pow(particles.len() as f64, -0.2);
        let steps =
            [self.params.step_w, self.params.step_w, self.params.step_w, self.params.step_w, self.params.step_alpha];
        let h: [f64; 5] = std::array::from_fn(|d| (silverman * std[d]).max(steps[d]));
        let mut best = (f64::NEG_INFINITY, 0usize);
        for (i, xi) in particles.iter().enumerate() {
            let mut dens = 0.0;
            for (xj, &wj) in particles.iter().zip(&w) {
                let mut q = 0.0;
                for d in 0..5 {
                    if d < self.n_weights || d == ALPHA {
                        q += ((xi[d] - xj[d]) / h[d]).powi(2);
                    }
                }
                dens += wj * libm::exp(-0.5 * q);
            }
            if dens > best.0 {
                best = (dens, i);
            }
        }
        Estimate { map: particles[best.1], mean, std, ess, updated }
    }
}

/// Log-likelihood of the window's evidence under one weight vector.
fn log_likelihood(params: &FilterParams, nw: usize, x: &WeightVector, ev: &Evidence) -> Option<f64> {
    let w: [f32; 4] = std::array::from_fn(|l| if l < nw { SIGNS[l] * x[l] as f32 } else { 0.0 });
    let alpha = x[ALPHA] as f32;
    let mut parts: Vec<f64> = Vec::with_capacity(2);
    if !ev.hits.is_empty() || !ev.beam_cells.is_empty() {
        let d0 = params.d0_m as f32;
        // M − α and ∇M of the hits for this candidate, a chunk at a time, and their agreements
        // side by side (the same values as one `agreement` call per hit, summed in hit order).
        let mut acc = 0.0f64;
        for chunk in ev.hits.chunks(CHUNK) {
            let mut lanes = Lanes::default();
            for (i, h) in chunk.iter().enumerate() {
                let mut mh = -alpha;
                let mut gh = [0.0f32; 2];
                // Weights beyond `nw` are zero, so all four terms can be summed.
                for ((wl, v), gl) in w.iter().zip(&h.values).zip(&h.grads) {
                    mh += wl * v;
                    gh[0] += wl * gl[0];
                    gh[1] += wl * gl[1];
                }
                (lanes.m[i], [lanes.gx[i], lanes.gy[i]], [lanes.nx[i], lanes.ny[i]]) = (mh, gh, h.normal);
            }
            for a in &agreement_lanes(&lanes, d0)[..chunk.len()] {
                acc += (a - 1.0) as f64;
            }
        }
        // The beams' own verdicts: a consistent map is movable where a beam passed and
        // obstacle just behind where it ended.
        let tau = params.tau_comm as f32;
        for chunk in ev.beam_cells.chunks(CHUNK) {
            // (Unused lanes hold a value off tanhf's special paths.)
            let mut t = [0.5f32; CHUNK];
            for (t, (c, _)) in t.iter_mut().zip(chunk) {
                let m: f32 = (0..4).map(|l| w[l] * c[l]).sum::<f32>() - alpha;
                *t = m / tau;
            }
            tanhf_chunk(&mut t);
            for (&t, (_, obstacle)) in t.iter().zip(chunk) {
                let t = t as f64;
                acc += params.beam_weight * if *obstacle { t - 1.0 } else { -t - 1.0 };
            }
        }
        let n = (ev.hits.len() + ev.beam_cells.len()).max(1) as f64;
        let scale = if params.items > 0.0 { params.items / n } else { 1.0 };
        parts.push(log_sigmoid(params.beta_lrs * acc * scale));
    }
    if !ev.links.is_empty() && nw == 4 {
        let tau = params.tau_comm as f32;
        let mut l_np = 0.0f64;
        let mut n = 0usize;
        // The links' tanh arguments a chunk at a time, their terms added in link order.
        let (mut lanes, mut heard) = ([0.5f32; CHUNK], [false; CHUNK]);
        let mut add = |lanes: &mut [f32; CHUNK], heard: &[bool; CHUNK], k: usize| {
            tanhf_chunk(lanes);
            for (&t, &heard) in lanes[..k].iter().zip(heard) {
                let t = t as f64;
                l_np += if heard { -t } else { t };
            }
            *lanes = [0.5; CHUNK];
        };
        for link in &ev.links {
            let max = link.largest(&w);
            if !max.is_finite() {
                continue;
            }
            let k = n % CHUNK;
            (lanes[k], heard[k]) = ((max - alpha) / tau, link.heard);
            n += 1;
            if k + 1 == CHUNK {
                add(&mut lanes, &heard, CHUNK);
            }
        }
        if !n.is_multiple_of(CHUNK) {
            add(&mut lanes, &heard, n % CHUNK);
        }
        if n > 0 {
            let scale = if params.items > 0.0 { params.items / n as f64 } else { 1.0 };
            parts.push(log_sigmoid(params.beta_comm * (l_np - n as f64) * scale));
        }
    }
    match (parts.len(), params.combine) {
        (0, _) => None,
        (_, Combine::Product) => Some(parts.iter().sum()),
        (_, Combine::Average) => {
            let m = parts.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            Some(m + libm::log(parts.iter().map(|p| libm::exp(p - m)).sum::<f64>() / parts.len() as f64))
        }
    }
}

fn normalised_weights(log_w: &[f64]) -> Vec<f64> {
    let w: Vec<f64> = log_w.iter().map(|&l| libm::exp(l)).collect();
    let s: f64 = w.iter().sum();
    w.into_iter().map(|v| v / s).collect()
}

/// Systematic resampling.
fn resample(particles: &mut Vec<WeightVector>, log_w: &mut [f64], rng: &mut Rng) {
    let w = normalised_weights(log_w);
    let n = particles.len();
    let step = 1.0 / n as f64;
    let mut u = rng.uniform() * step;
    let mut c = w[0];
    let mut i = 0;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        while u > c && i + 1 < n {
            i += 1;
            c += w[i];
        }
        out.push(particles[i]);
        u += step;
    }
    *particles = out;
    log_w.iter_mut().for_each(|v| *v = 0.0);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_links_largest_cell_is_the_plain_maximum() {
        // Links of 0 to 20 cells (chunks full, partial and none), with zeros of both signs,
        // infinities and NaN among the layers, under weights of both signs and zeros.
        let mut rng = crate::rng::Rng::new(8);
        let specials = [0.0, -0.0, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, 1.0];
        for case in 0..3000 {
            let value = |rng: &mut crate::rng::Rng| {
                if rng.chance(0.1) { specials[rng.below(specials.len())] } else { rng.range(-3.0, 3.0) as f32 }
            };
            let cells: Vec<[f32; 4]> = (0..case % 21).map(|_| std::array::from_fn(|_| value(&mut rng))).collect();
            let w: [f32; 4] = std::array::from_fn(|_| if rng.chance(0.2) { 0.0 } else { rng.range(-2.0, 2.0) as f32 });
            let plain =
                cells.iter().map(|c| (0..4).map(|l| w[l] * c[l]).sum::<f32>()).fold(f32::NEG_INFINITY, f32::max);
            let got = LinkEvidence::new(case % 2 == 0, &cells).largest(&w);
            // Equal, or both not a number; a zero's sign may differ (see `largest`).
            assert!(got == plain || (got.is_nan() && plain.is_nan()), "case {case}: {got} against {plain}");
        }
    }

    #[test]
    fn dominated_link_cells_are_pruned() {
        // Signed terms: po +, pm −, co +, cm −. The second cell is worse in every term.
        let e = LinkEvidence::pruned(false, &[[1.0, 0.0, 1.0, 0.0], [0.5, 0.5, 0.5, 0.5], [0.0, 0.0, 2.0, 0.0]]);
        assert_eq!(e.cells(), vec![[1.0, 0.0, 1.0, 0.0], [0.0, 0.0, 2.0, 0.0]]);
        let dup = LinkEvidence::pruned(true, &[[1.0; 4], [1.0; 4]]);
        assert_eq!(dup.cells(), vec![[1.0; 4]]);
    }

    #[test]
    fn pruned_links_give_the_bits_of_whole_ones() {
        // Random links, many cells dominated, scored at random weights on the simplex (and α):
        // the same log-likelihood to the bit with every cell or the undominated ones only.
        let mut rng = Rng::new(9);
        let params = FilterParams::default();
        let (mut kept, mut all) = (0, 0);
        for case in 0..300 {
            let links: Vec<(bool, Vec<[f32; 4]>)> = (0..1 + case % 7)
                .map(|i| {
                    let n = 1 + (rng.uniform() * 30.0) as usize;
                    (i % 2 == 0, (0..n).map(|_| std::array::from_fn(|_| rng.range(0.0, 3.0) as f32)).collect())
                })
                .collect();
            let whole = Evidence {
                links: links.iter().map(|(h, c)| LinkEvidence::new(*h, c)).collect(),
                ..Evidence::default()
            };
            let pruned = Evidence {
                links: links.iter().map(|(h, c)| LinkEvidence::pruned(*h, c)).collect(),
                ..Evidence::default()
            };
            kept += pruned.links.iter().map(|l| l.len).sum::<usize>();
            all += whole.links.iter().map(|l| l.len).sum::<usize>();
            for _ in 0..10 {
                let raw: [f64; 4] = std::array::from_fn(|_| rng.uniform());
                let total: f64 = raw.iter().sum();
                let mut x: WeightVector = std::array::from_fn(|l| if l < 4 { 4.0 * raw[l] / total } else { 0.0 });
                x[ALPHA] = rng.range(-0.5, 0.0);
                let (a, b) = (log_likelihood(&params, 4, &x, &whole), log_likelihood(&params, 4, &x, &pruned));
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "case {case}, {x:?}");
            }
        }
        // The pruning does remove cells (about 44 % of these).
        assert!(kept * 4 < all * 3, "{kept} of {all} cells kept");
    }

    #[test]
    fn the_undominated_cells_are_those_of_the_pairwise_definition() {
        // Random cells with many ties (values from a few levels, signed zeros among them),
        // against the definition checked pair by pair.
        let mut rng = Rng::new(5);
        let levels = [-0.0f32, 0.0, 0.25, 0.5, 1.0, 2.0, 1e-7];
        for case in 0..2000 {
            let n = 1 + case % 40;
            let cells: Vec<[f32; 4]> = (0..n)
                .map(|_| std::array::from_fn(|_| levels[(rng.uniform() * levels.len() as f64) as usize % levels.len()]))
                .collect();
            let signed: Vec<[f32; 4]> = cells.iter().map(|c| std::array::from_fn(|l| SIGNS[l] * c[l])).collect();
            let pairwise: Vec<usize> =
                (0..n).filter(|&i| !(0..n).any(|j| dominates(&signed[j], j, &signed[i], i))).collect();
            assert_eq!(undominated(&cells), pairwise, "case {case}: {cells:?}");
        }
    }

    #[test]
    fn any_prior_concentration_gives_particles_on_the_simplex() {
        // Extreme κ (which `EngineConfig::set` refuses, but a struct literal can hold) are
        // clamped: no hang, no NaN, every particle on Σw = 4.
        for kappa in [0.0, 1e-9, 0.05, 1.0, 20.0, 1e6, 1e308, f64::INFINITY, f64::NAN, -3.0] {
            for kind in [FilterKind::Particles, FilterKind::Gaussian] {
                let f = WeightFilter::new(FilterParams { prior_kappa: kappa, kind, ..FilterParams::default() }, 4, 3);
                if let Posterior::Particles { particles, .. } = &f.posterior {
                    for x in particles {
                        let s: f64 = x[..4].iter().sum();
                        assert!(x.iter().all(|v| v.is_finite()) && (s - 4.0).abs() < 1e-9, "κ {kappa}: {x:?}");
                    }
                }
                let est = f.last();
                assert!(est.map.iter().chain(&est.std).all(|v| v.is_finite()), "κ {kappa}, {kind:?}");
            }
        }
        // Gamma(κ) has mean κ: a large sample at κ = 20 and κ = 0.5 (the boosted branch).
        let mut rng = Rng::new(9);
        for kappa in [20.0, 0.5] {
            let n = 20_000;
            let mean = (0..n).map(|_| gamma(&mut rng, kappa)).sum::<f64>() / n as f64;
            assert!((mean - kappa).abs() < 0.05 * kappa, "κ {kappa}: mean {mean}");
        }
    }

    #[test]
    fn without_evidence_the_posterior_is_carried_over() {
        let mut f = WeightFilter::new(FilterParams::default(), 4, 1);
        let before = f.last();
        let after = f.update(&Evidence::default());
        assert!(!after.updated);
        assert_eq!(before.map, after.map);
    }

    #[test]
    fn the_gaussian_prior_has_the_spread_of_the_dirichlet() {
        // Dirichlet(20) on Σw = 4: Var(w_l) = 4 · ¾ / 81, a standard deviation of 0.192.
        let f = WeightFilter::new(FilterParams { kind: FilterKind::Gaussian, ..FilterParams::default() }, 4, 1);
        let est = f.last();
        assert_eq!(est.map, [1.0, 1.0, 1.0, 1.0, 0.0]);
        for l in 0..4 {
            assert!((est.std[l] - (3.0f64 / 81.0).sqrt()).abs() < 1e-12, "{:?}", est.std);
        }
        assert_eq!(est.std[ALPHA], 0.0);
    }

    #[test]
    fn a_gaussian_likelihood_gives_the_exact_gaussian_posterior() {
        // For a log-likelihood that is quadratic in the weights, the sigma-point fit is exact and
        // the update must be the product of two Gaussians: in the free coordinates z, with prior
        // N(m, P) (after the step) and likelihood N(c, R), the posterior precision is
        // P⁻¹ + R⁻¹ and its mean (P⁻¹ + R⁻¹)⁻¹ (P⁻¹ m + R⁻¹ c).
        let params = FilterParams { kind: FilterKind::Gaussian, ..FilterParams::default() };
        let mut g = Gaussian::new(&params, 4);
        let b = g.basis.clone();
        // A likelihood centred off the prior, correlated, in z.
        let c = DVector::from_vec(vec![0.15, -0.1, 0.05]);
        let r_inv = DMatrix::from_row_slice(3, 3, &[30.0, 8.0, -4.0, 8.0, 20.0, 2.0, -4.0, 2.0, 45.0]);
        let mean0 = DVector::from_vec(vec![1.0, 1.0, 1.0, 1.0, 0.0]);
        let ll = |x: &WeightVector| {
            let z = b.transpose() * (DVector::from_column_slice(x) - &mean0);
            let d = z - &c;
            Some(-0.5 * (d.transpose() * &r_inv * &d)[(0, 0)])
        };
        let p = &g.cov + &g.step;
        let p_inv = p.clone().try_inverse().unwrap();
        let post_cov = (&p_inv + &r_inv).try_inverse().unwrap();
        let post_z = &post_cov * (&r_inv * &c);
        g.update(ll, 4, 4.0, &params);
        let z = b.transpose() * (DVector::from_column_slice(&g.mean) - &mean0);
        assert!((z - post_z).amax() < 1e-9);
        assert!((&g.cov - post_cov).amax() < 1e-9);
        // The mean stays on the simplex.
        assert!((g.mean[..4].iter().sum::<f64>() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn a_convex_likelihood_leaves_that_direction_to_the_prior() {
        // A saddle: concave along z₀, convex along z₁. The convex curvature is dropped, so the
        // update neither narrows nor blows up the posterior along z₁.
        let params = FilterParams { kind: FilterKind::Gaussian, ..FilterParams::default() };
        let mut g = Gaussian::new(&params, 4);
        let b = g.basis.clone();
        let mean0 = DVector::from_vec(vec![1.0, 1.0, 1.0, 1.0, 0.0]);
        let ll = |x: &WeightVector| {
            let z = b.transpose() * (DVector::from_column_slice(x) - &mean0);
            Some(-20.0 * z[0] * z[0] + 20.0 * z[1] * z[1])
        };
        let before = &g.cov + &g.step;
        g.update(ll, 4, 4.0, &params);
        assert!(g.cov[(0, 0)] < 0.5 * before[(0, 0)]);
        assert!((g.cov[(1, 1)] - before[(1, 1)]).abs() < 1e-12 && (g.cov[(2, 2)] - before[(2, 2)]).abs() < 1e-12);
        assert!(g.mean.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn a_likelihood_that_is_not_finite_leaves_the_prediction() {
        let params = FilterParams { kind: FilterKind::Gaussian, ..FilterParams::default() };
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut g = Gaussian::new(&params, 4);
            let before = (g.mean, &g.cov + &g.step);
            g.update(|x: &WeightVector| Some(if x[0] > 1.0 { bad } else { -x[1] }), 4, 4.0, &params);
            assert_eq!(g.mean, before.0, "{bad}");
            assert_eq!(g.cov, before.1, "{bad}");
        }
    }

    #[test]
    fn any_alpha_range_in_the_parameters_runs_without_a_panic() {
        // `EngineConfig::set` refuses these, but a struct literal can hold them: α is kept in a
        // range whatever they are, for both kinds of filter.
        let hit = HitEvidence { values: [1.0, 0.5, 0.2, 0.1], grads: [[0.3, 0.1]; 4], normal: [-1.0, 0.0] };
        let ev = Evidence { hits: vec![hit; 12], ..Evidence::default() };
        for (limit, max) in [(f64::NAN, 0.0), (-3.0, 0.0), (0.0, -1.0), (0.5, f64::NAN), (f64::INFINITY, 0.0)] {
            for kind in [FilterKind::Particles, FilterKind::Gaussian] {
                let params = FilterParams { alpha_limit: limit, alpha_max: max, kind, ..FilterParams::default() };
                let mut f = WeightFilter::new(params, 4, 2);
                let (lo, hi) = alpha_range(&params);
                assert!(lo <= hi, "{limit} {max}");
                for _ in 0..3 {
                    // Within rounding: the particles' estimate is a weighted mean of α in range.
                    let alpha = f.update(&ev).map[ALPHA];
                    let inside = alpha >= lo - 1e-12 && alpha <= hi + 1e-12;
                    assert!(inside, "{kind:?} {limit} {max}: α {alpha} outside [{lo}, {hi}]");
                }
            }
        }
    }
}
