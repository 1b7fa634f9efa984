//! Map generation from likelihood values (Section IV-C, Eq. 3 and 4).
//!
//! M_obs = w_p:o·H_p:o − w_p:m·H_p:m + w_c:o·H_c:o − w_c:m·H_c:m (Eq. 3) and
//! M̃_obs = w̃_p:o·H̃_p:o − w̃_p:m·H̃_p:m (Eq. 4); a cell is obstacle when M ≥ α (M̃ ≥ α̃).
//! The indoor and outdoor maps merge into one by each cell's flag: a cell is indoor when the
//! indoor position+LRS evidence there outweighs the outdoor position+LRS evidence (the
//! communication layers do not vote, since failed links cross buildings wholesale). The adaptive
//! method's map blends each cell's M with the prior's where the cell has little evidence
//! ([`Shrinkage`]).

use super::grid::GridSpec;
use super::layers::{Layer, LayerSet, UNIT};
use serde::{Deserialize, Serialize};

/// How far from a boundary of the map before anti-aliasing placed scans may change a cell.
pub const SURFACE_BAND_CELLS: usize = 2;
/// Placed scans that must agree before a cell changes class.
pub const MIN_VOTES: u32 = 2;
/// How many times the other side's votes a verdict needs: with fewer, the placed scans disagree
/// (a surface through the cell, or poses a few centimetres apart) and the fused evidence stands.
pub const MAJORITY: u64 = 2;

/// W^k of Section IV-C, applying to the layers H as stored (likelihood units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct WeightSet {
    pub w_po: f64,
    pub w_pm: f64,
    pub w_co: f64,
    pub w_cm: f64,
    /// α, the outdoor obstacle boundary threshold.
    pub alpha: f64,
}

/// W̃^k: the indoor weights and α̃.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct IndoorWeightSet {
    pub w_po: f64,
    pub w_pm: f64,
    pub alpha: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum CellClass {
    Obstacle = 0,
    Movable = 1,
}

/// Eq. 3, Eq. 4 and the indoor flag at one cell: the one definition behind the grid-wide
/// fields of [`FusedMap::fuse`] and the windowed field of [`FusedMap::boundary_field_within`],
/// so that both give the same bits.
struct CellTerms<'a> {
    layers: [&'a [f32]; 6],
    w: [f32; 4],
    wi: [f32; 2],
    /// α and α̃, which the [`Shrinkage`] compares the prior's M with (the prior's own are 0).
    alpha: [f32; 2],
    shrink: Option<Shrinkage>,
}

/// Each cell's weights drawn toward the prior's centre where its position+LRS evidence is
/// thin (`fusion.shrink_n0`, 1 by default for the adaptive method; docs/engine.md, "Departures
/// from the paper" and "The first 200 seconds"): with n the cell's H_p:o and H_p:m weighted by
/// the prior's weights, M − α = λ·(M_w − α) + (1 − λ)·M_prior (the prior's α is 0),
/// λ = n / (n + n0), and the same indoors with the indoor pair. The filter fits its weights
/// where the LRS sees surfaces; a cell the team has barely seen has told it nothing, and keeps
/// the prior's verdict.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Shrinkage {
    /// The prior's centre on raw layers, outdoors (w_p:o, w_p:m, w_c:o, w_c:m) and indoors.
    pub prior: [f32; 4],
    pub prior_indoor: [f32; 2],
    /// The evidence, in units of the prior's weighted layers, at which a cell is half way.
    pub n0: f32,
}

impl Shrinkage {
    /// λ·m + (1 − λ)·(p + α) for a cell of evidence n: the M whose M − α is λ·(m − α) +
    /// (1 − λ)·p.
    #[inline]
    fn blend(&self, n: f32, m: f32, p: f32, alpha: f32) -> f32 {
        let lambda = if n > 0.0 { n / (n + self.n0) } else { 0.0 };
        let p = if alpha != 0.0 { p + alpha } else { p };
        lambda * m + (1.0 - lambda) * p
    }
}

impl<'a> CellTerms<'a> {
    fn new(layers: &'a LayerSet, w: &WeightSet, wi: &IndoorWeightSet, shrink: Option<&Shrinkage>) -> CellTerms<'a> {
        CellTerms {
            layers: Layer::ALL.map(|l| layers.get(l)),
            w: [w.w_po as f32, w.w_pm as f32, w.w_co as f32, w.w_cm as f32],
            wi: [wi.w_po as f32, wi.w_pm as f32],
            alpha: [w.alpha as f32, wi.alpha as f32],
            shrink: shrink.copied(),
        }
    }

    /// Cell i's six layers, in `Layer::index` order.
    #[inline(always)]
    fn cell(&self, i: usize) -> [f32; 6] {
        self.layers.map(|h| h[i])
    }

    /// M_obs (Eq. 3) of a cell's layers `h`, with the [`Shrinkage`] if any.
    #[inline(always)]
    fn m(&self, h: &[f32; 6]) -> f32 {
        let at = |l: Layer| h[l.index()];
        let eq3 =
            |[a, b, c, d]: [f32; 4]| a * at(Layer::Po) - b * at(Layer::Pm) + c * at(Layer::Co) - d * at(Layer::Cm);
        match &self.shrink {
            None => eq3(self.w),
            Some(s) => {
                let [a, b, _, _] = s.prior;
                let n = a * at(Layer::Po) + b * at(Layer::Pm);
                s.blend(n, eq3(self.w), eq3(s.prior), self.alpha[0])
            }
        }
    }

    /// M̃_obs (Eq. 4) of a cell's layers `h`, with the [`Shrinkage`] if any.
    #[inline(always)]
    fn m_indoor(&self, h: &[f32; 6]) -> f32 {
        let at = |l: Layer| h[l.index()];
        let eq4 = |[a, b]: [f32; 2]| a * at(Layer::InPo) - b * at(Layer::InPm);
        match &self.shrink {
            None => eq4(self.wi),
            Some(s) => {
                let [a, b] = s.prior_indoor;
                let n = a * at(Layer::InPo) + b * at(Layer::InPm);
                s.blend(n, eq4(self.wi), eq4(s.prior_indoor), self.alpha[1])
            }
        }
    }

    /// The indoor position+LRS evidence of a cell's layers `h` outweighs the outdoor one.
    #[inline(always)]
    fn indoor(&self, h: &[f32; 6]) -> bool {
        let at = |l: Layer| h[l.index()];
        at(Layer::InPo) + at(Layer::InPm) > at(Layer::Po) + at(Layer::Pm)
    }
}

/// The fused map of one moment: both M fields, the merged classification before and after
/// surface anti-aliasing (Section IV-D), and the weights that made it.
#[derive(Clone, Debug, PartialEq)]
pub struct FusedMap {
    pub grid: GridSpec,
    pub m_outdoor: Vec<f32>,
    pub m_indoor: Vec<f32>,
    pub indoor: Vec<bool>,
    pub before: Vec<CellClass>,
    pub after: Vec<CellClass>,
    pub weights: WeightSet,
    pub indoor_weights: IndoorWeightSet,
    pub shrinkage: Option<Shrinkage>,
}

impl FusedMap {
    /// Fuses the layers, each cell's weights drawn toward the prior by `shrinkage` if given;
    /// `surface` is the (hit, free) vote counts of placed anti-aliasing scans, which decide a
    /// cell's class after anti-aliasing wherever they exist.
    pub fn fuse(
        layers: &LayerSet,
        weights: &WeightSet,
        indoor_weights: &IndoorWeightSet,
        shrinkage: Option<&Shrinkage>,
        surface: Option<(&[u32], &[u32])>,
    ) -> FusedMap {
        let terms = CellTerms::new(layers, weights, indoor_weights, shrinkage);
        let n = layers.grid.len();
        // Each cell's six layers gathered once for its three terms.
        let (mut m_outdoor, mut m_indoor, mut indoor) =
            (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        for i in 0..n {
            let h = terms.cell(i);
            m_outdoor.push(terms.m(&h));
            m_indoor.push(terms.m_indoor(&h));
            indoor.push(terms.indoor(&h));
        }
        let (a_out, a_in) = (weights.alpha as f32, indoor_weights.alpha as f32);
        let before: Vec<CellClass> = (0..n)
            .map(|i| {
                let obstacle = if indoor[i] { m_indoor[i] >= a_in } else { m_outdoor[i] >= a_out };
                if obstacle { CellClass::Obstacle } else { CellClass::Movable }
            })
            .collect();
        let after = match surface {
            Some((hit, free)) => apply_surface(&layers.grid, &before, hit, free, SURFACE_BAND_CELLS),
            None => before.clone(),
        };
        FusedMap {
            grid: layers.grid,
            m_outdoor,
            m_indoor,
            indoor,
            before,
            after,
            weights: *weights,
            indoor_weights: *indoor_weights,
            shrinkage: shrinkage.copied(),
        }
    }

    /// M − α (outdoor cells) and M̃ − α̃ (indoor cells): the field whose zero level is the
    /// obstacle boundary before anti-aliasing.
    pub fn boundary_field(&self) -> Vec<f32> {
        let (a, ai) = (self.weights.alpha as f32, self.indoor_weights.alpha as f32);
        (0..self.m_outdoor.len())
            .map(|i| if self.indoor[i] { self.m_indoor[i] - ai } else { self.m_outdoor[i] - a })
            .collect()
    }

    /// [`FusedMap::boundary_field`] of the layers and weights, computed only on the cells
    /// `x0..x1 × y0..y1` and written into those cells of `field` (one value per grid cell):
    /// the same values, for a caller that reads only around a few scans of a large site.
    pub fn boundary_field_within(
        layers: &LayerSet,
        (w, wi, shrinkage): (&WeightSet, &IndoorWeightSet, Option<&Shrinkage>),
        [x0, y0, x1, y1]: [usize; 4],
        field: &mut [f32],
    ) {
        let terms = CellTerms::new(layers, w, wi, shrinkage);
        let (alpha, alpha_in) = (w.alpha as f32, wi.alpha as f32);
        let width = layers.grid.width;
        for y in y0..y1.min(layers.grid.height) {
            let row = y * width;
            let end = row + x1.min(width);
            let start = (row + x0).min(end);
            // The row's part of each layer, so that the cells' loop reads without index checks.
            let rows = terms.layers.map(|h| &h[start..end]);
            for (j, v) in field[start..end].iter_mut().enumerate() {
                let h = rows.map(|r| r[j]);
                // As boundary_field of the map fuse makes.
                *v = if terms.indoor(&h) { terms.m_indoor(&h) - alpha_in } else { terms.m(&h) - alpha };
            }
        }
    }

    /// The map shown by default: after anti-aliasing.
    pub fn classes(&self) -> &[CellClass] {
        &self.after
    }

    pub fn obstacle_share(&self) -> f64 {
        let n = self.after.len().max(1);
        self.after.iter().filter(|&&c| c == CellClass::Obstacle).count() as f64 / n as f64
    }
}

/// Within `band` cells of a class boundary of the map before anti-aliasing, a cell seen by
/// placed scans takes their verdict when it is clear: obstacle if at least [`MAJORITY`] times as
/// many votes say "hit" as say "free", movable the other way round, otherwise the class before.
/// Farther from a boundary the fused evidence stands: blur is a boundary's problem, and a scan
/// placed wrongly must not carve a building or wall a street.
pub fn apply_surface(grid: &GridSpec, before: &[CellClass], hit: &[u32], free: &[u32], band: usize) -> Vec<CellClass> {
    let near = boundary_band(grid, before, band);
    before
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            let h = hit.get(i).copied().unwrap_or(0);
            let f = free.get(i).copied().unwrap_or(0);
            let min = MIN_VOTES * UNIT;
            let (hits, frees) = (u64::from(h), u64::from(f));
            if !near[i] || h.max(f) < min {
                c
            } else if hits >= MAJORITY * frees {
                CellClass::Obstacle
            } else if frees >= MAJORITY * hits {
                CellClass::Movable
            } else {
                c
            }
        })
        .collect()
}

/// Cells within `r` cells (Chebyshev) of a cell of the other class.
pub fn boundary_band(grid: &GridSpec, classes: &[CellClass], r: usize) -> Vec<bool> {
    let (w, h) = (grid.width, grid.height);
    // Rows, then columns: a cell is near a boundary when its (2r+1)² box holds both classes,
    // i.e. when the box's minimum and maximum differ (separable min/max filters).
    let v: Vec<u8> = classes.iter().map(|&c| c as u8).collect();
    let filter = |src: &[u8], horizontal: bool, take_max: bool| -> Vec<u8> {
        let mut out = vec![0u8; src.len()];
        for y in 0..h {
            for x in 0..w {
                let (c, len) = if horizontal { (x, w) } else { (y, h) };
                let (lo, hi) = (c.saturating_sub(r), (c + r).min(len - 1));
                let mut acc = if take_max { 0 } else { 1 };
                for k in lo..=hi {
                    let i = if horizontal { y * w + k } else { k * w + x };
                    acc = if take_max { acc.max(src[i]) } else { acc.min(src[i]) };
                }
                out[y * w + x] = acc;
            }
        }
        out
    };
    let max = filter(&filter(&v, true, true), false, true);
    let min = filter(&filter(&v, true, false), false, false);
    max.iter().zip(&min).map(|(a, b)| a != b).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_boundary_field_within_a_rectangle_is_the_full_fields_there() {
        let grid = GridSpec { min_x: 0.0, min_y: 0.0, cell_m: 0.5, width: 13, height: 7 };
        let mut rng = crate::rng::Rng::new(4);
        let h = (0..6).map(|_| (0..grid.len()).map(|_| rng.range(0.0, 3.0) as f32).collect()).collect();
        let layers = LayerSet { grid, h };
        let w = WeightSet { w_po: 1.3, w_pm: 0.7, w_co: 0.2, w_cm: 1.1, alpha: -0.1 };
        let wi = IndoorWeightSet { w_po: 0.9, w_pm: 1.2, alpha: 0.05 };
        let shrink = Shrinkage { prior: [1.0, 0.9, 0.4, 1.0], prior_indoor: [1.0, 1.1], n0: 1.5 };
        for shrinkage in [None, Some(&shrink)] {
            let full = FusedMap::fuse(&layers, &w, &wi, shrinkage, None).boundary_field();
            let mut part = vec![f32::NAN; grid.len()];
            FusedMap::boundary_field_within(&layers, (&w, &wi, shrinkage), [2, 1, 9, 30], &mut part);
            for (i, (a, b)) in full.iter().zip(&part).enumerate() {
                let (x, y) = (i % 13, i / 13);
                if (2..9).contains(&x) && (1..7).contains(&y) {
                    assert_eq!(a.to_bits(), b.to_bits(), "cell {x}, {y}");
                } else {
                    assert!(b.is_nan(), "cell {x}, {y} outside the rectangle was written");
                }
            }
        }
    }

    #[test]
    fn shrinkage_gives_a_thinly_seen_cell_the_priors_verdict_and_a_well_seen_one_the_weights() {
        // One row of cells: obstacle evidence against movable evidence at a 2 : 3 ratio,
        // scaled from a trace to a hundred times the half-way point, no communication.
        let grid = GridSpec { min_x: 0.0, min_y: 0.0, cell_m: 1.0, width: 5, height: 1 };
        let amounts = [0.0f32, 0.01, 0.05, 1.0, 100.0];
        let mut h = vec![vec![0.0f32; 5]; 6];
        for (i, &a) in amounts.iter().enumerate() {
            h[Layer::Po.index()][i] = 2.0 * a;
            h[Layer::Pm.index()][i] = 3.0 * a;
        }
        let layers = LayerSet { grid, h };
        // The prior calls the cells movable (2 − 3·1 < 0), the weights obstacle (3·2 − 3 > 0).
        let w = WeightSet { w_po: 3.0, w_pm: 1.0, w_co: 0.0, w_cm: 0.0, alpha: 0.0 };
        let wi = IndoorWeightSet { w_po: 1.0, w_pm: 1.0, alpha: 0.0 };
        let shrink = Shrinkage { prior: [1.0, 1.0, 1.0, 1.0], prior_indoor: [1.0, 1.0], n0: 1.0 };
        let plain = FusedMap::fuse(&layers, &w, &wi, None, None);
        let shrunk = FusedMap::fuse(&layers, &w, &wi, Some(&shrink), None);
        use CellClass::{Movable, Obstacle};
        // Without evidence M is 0 either way, which is an obstacle (M ≥ α); the blend a·(4λ − 1)
        // turns movable below λ = 1/4, a < 1/15.
        assert_eq!(plain.before, [Obstacle, Obstacle, Obstacle, Obstacle, Obstacle]);
        assert_eq!(shrunk.before, [Obstacle, Movable, Movable, Obstacle, Obstacle]);
        // λ·(2·3·a − 3a) + (1 − λ)·(2a − 3a) with n = 5a: the blend itself, not only its sign.
        for (i, &a) in amounts.iter().enumerate() {
            let lambda = if a > 0.0 { 5.0 * a / (5.0 * a + 1.0) } else { 0.0 };
            let expected = lambda * 3.0 * a - (1.0 - lambda) * a;
            assert!((shrunk.m_outdoor[i] - expected).abs() <= 1e-5 * (1.0 + expected.abs()), "cell {i}");
        }
    }
}
