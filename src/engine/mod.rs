//! The fusion engine: Sections III-C to IV-D of the paper as an incremental, scrubbable state.
//!
//! Stages, in the order data flows: [`window`] (III-B/C: per-window logs P, C, L, with
//! [`pdr`]'s indoor line approximation) → [`likelihood`] (IV-A) and [`comm`] (IV-B, Eq. 2)
//! label cells → [`layers`] keep the labels and convolve them with the [`kernel`] of Eq. 1 →
//! [`weights`] estimate W^k (Eq. 5, 6) → [`fusion`] (Eq. 3, 4) → [`surface`] (IV-D).
//!
//! [`Engine`] ingests windows one at a time. Because every layer is linear in the labels, the
//! state after window k is "labels through k", which the engine rebuilds exactly from a
//! checkpoint of label counts every `checkpoint_every` windows plus the per-window sparse
//! deltas; the weights and placements of every window are kept, so [`Engine::snapshot`]
//! returns the six layers, M, the weights and the map at any earlier window, the same as an
//! engine that stopped there. Everything random takes the seed of the config.

pub mod comm;
pub mod fan;
pub mod fusion;
pub mod grid;
pub mod kernel;
pub mod layers;
pub mod likelihood;
pub mod method;
pub mod normals;
pub mod pdr;
pub mod raster;
pub mod reference;
pub mod smooth;
pub mod surface;
pub mod weights;
pub mod window;

pub use fusion::{CellClass, FusedMap, IndoorWeightSet, Shrinkage, WeightSet};
pub use grid::GridSpec;
pub use layers::{Layer, LayerSet};
pub use method::Method;
pub use surface::Placement;
pub use weights::{Estimate, FilterParams};
pub use window::{Window, Windows, build_windows};

use crate::drill::Drill;
use crate::num::Num;
use crate::rng::Rng;
use layers::{Channel, DeltaBuilder, Impulses, KernelBank, LayerCache, UNIT, WindowDelta};
use likelihood::{LabelRules, Labeler, LrsParams};
use surface::SurfaceParams;
use weights::{Evidence, HitEvidence, LinkEvidence, WeightFilter};
use window::{PositionLog, WindowParams};

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EngineError {
    #[error(transparent)]
    Grid(#[from] grid::GridError),
    /// A site too large for the grid that is the positions' extent (no bounds were given).
    #[error("{grid} (the site is the positions' extent, as drill.json gives no \"bounds\": {ends})")]
    PositionsTooFar { grid: grid::GridError, ends: String },
    #[error(transparent)]
    Window(#[from] window::WindowError),
    #[error("{} must be a positive number, got {}", .0, Num(*.1))]
    BadParameter(&'static str, f64),
    #[error(transparent)]
    KernelTooWide(#[from] layers::KernelTooWide),
}

/// Bytes of label-count checkpoints a drill may keep (see [`EngineConfig::for_drill`]).
pub const CHECKPOINT_BUDGET: usize = 48 << 20;

/// Everything the engine needs to know, with the paper's defaults taken from the drill.
#[derive(Clone, Debug, PartialEq)]
pub struct EngineConfig {
    pub method: Method,
    pub grid: GridSpec,
    pub window: WindowParams,
    pub lrs: LrsParams,
    pub gps_sigma_m: f64,
    pub pdr_sigma_m: f64,
    pub radio_range_m: f64,
    pub max_step_m: f64,
    pub filter: FilterParams,
    pub indoor_filter: FilterParams,
    pub surface: SurfaceParams,
    pub checkpoint_every: usize,
    /// Windows between refreshes of the map the weight filter and anti-aliasing score against.
    pub prior_every: usize,
    /// Measure the filter's weights relative to the `empirical` method's (w = 1 each is the
    /// empirical map, so the prior is centred on it; see [`Engine`]'s scales). When false, each
    /// layer is divided by its mean alone, and w = 1 each is a different map.
    pub relative_weights: bool,
    /// n0 of [`fusion::Shrinkage`] for the adaptive method's map: each cell's weights drawn
    /// toward the prior's centre where its position+LRS evidence is below about n0 (in units of
    /// the prior's normalised layers, which average about one over observed cells). 1 by
    /// default; 0 is Eq. 3 and 4 as the paper has them.
    pub shrink_n0: f64,
    pub seed: u64,
}

impl EngineConfig {
    /// Sets one tuning parameter by name (`filter.beta_lrs=0.5`, `surface.threshold=0.7`,
    /// `smooth.half_window_s=0`, …), for experiments that must be reproducible from the
    /// command line.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        let num = || value.parse::<f64>().map_err(|_| format!("{key}: expected a number, got {value:?}"));
        let positive = || match num()? {
            v if v.is_finite() && v > 0.0 => Ok(v),
            _ => Err(format!("{key}: expected a positive number, got {value:?}")),
        };
        // Counts and switches are refused unless they are one: `surface.enabled=yes` would
        // otherwise switch anti-aliasing off without a word.
        let count = || match num()? {
            v if (0.0..=1e9).contains(&v) && v.fract() == 0.0 => Ok(v as usize),
            _ => Err(format!("{key}: expected a whole number of at least 0, got {value:?}")),
        };
        let flag = || match value {
            "true" | "1" => Ok(true),
            "false" | "0" => Ok(false),
            _ => Err(format!("{key}: expected true or false, got {value:?}")),
        };
        let f = &mut self.filter;
        let s = &mut self.surface;
        match key {
            "filter.kind" => {
                f.kind = match value {
                    "gaussian" => weights::FilterKind::Gaussian,
                    "particles" => weights::FilterKind::Particles,
                    _ => return Err(format!("{key}: expected gaussian or particles, got {value:?}")),
                }
            }
            "filter.particles" => match count()? {
                n if n <= weights::MAX_PARTICLES => f.particles = n,
                _ => return Err(format!("{key}: at most {} particles, got {value:?}", weights::MAX_PARTICLES)),
            },
            "filter.step_w" => f.step_w = num()?,
            "filter.step_alpha" => f.step_alpha = num()?,
            "filter.alpha_limit" => {
                f.alpha_limit = num()?;
                if !(f.alpha_limit.is_finite() && f.alpha_limit >= 0.0) {
                    return Err(format!("{key}: expected a finite number of at least 0, got {value:?}"));
                }
            }
            "filter.alpha_max" => {
                f.alpha_max = num()?;
                if !f.alpha_max.is_finite() {
                    return Err(format!("{key}: expected a finite number, got {value:?}"));
                }
            }
            "filter.beta_lrs" => f.beta_lrs = num()?,
            "filter.beta_comm" => f.beta_comm = num()?,
            "filter.tau_comm" => f.tau_comm = num()?,
            "filter.items" => f.items = num()?,
            "filter.beam_weight" => f.beam_weight = num()?,
            "filter.beams_per_scan" => f.beams_per_scan = count()?,
            "filter.d0_m" => f.d0_m = num()?,
            "filter.hits_per_scan" => f.hits_per_scan = count()?,
            "filter.links_per_window" => f.links_per_window = count()?,
            "filter.prior_kappa" => {
                let (lo, hi) = weights::PRIOR_KAPPA_RANGE;
                f.prior_kappa = num()?;
                if !(lo..=hi).contains(&f.prior_kappa) {
                    return Err(format!("{key}: expected a number from {lo} to {hi}, got {value:?}"));
                }
            }
            "filter.point" => {
                f.point = match value {
                    "density" => weights::Point::Density,
                    "mean" => weights::Point::Mean,
                    _ => return Err(format!("{key}: expected density or mean, got {value:?}")),
                }
            }
            "filter.relative" => self.relative_weights = flag()?,
            "filter.combine" => {
                f.combine = match value {
                    "product" => weights::Combine::Product,
                    "average" => weights::Combine::Average,
                    _ => return Err(format!("{key}: expected product or average, got {value:?}")),
                }
            }
            "surface.threshold" => s.threshold = num()?,
            "surface.beta" => s.beta = num()?,
            "surface.min_margin" => s.min_margin = num()?,
            "surface.max_shift_m" => s.max_shift_m = num()?,
            "surface.coarse_step_m" => s.coarse_step_m = positive()?,
            "surface.max_turn_rad" => s.max_turn_rad = num()?,
            "surface.coarse_turn_rad" => s.coarse_turn_rad = positive()?,
            "surface.hits_per_scan" => s.hits_per_scan = count()?,
            "surface.every_windows" => match value.parse::<usize>() {
                Ok(n) if n >= 1 => s.every_windows = n,
                _ => return Err(format!("{key}: expected a whole number of at least 1, got {value:?}")),
            },
            "surface.enabled" => s.enabled = flag()?,
            "smooth.half_window_s" => self.window.smooth.half_window_s = num()?,
            "window.max_gap_s" => self.window.max_gap_s = num()?,
            "max_step_m" => self.max_step_m = num()?,
            "prior_every" => self.prior_every = count()?,
            "fusion.shrink_n0" => match num()? {
                v if v.is_finite() && v >= 0.0 => self.shrink_n0 = v,
                _ => return Err(format!("{key}: expected a finite number of at least 0, got {value:?}")),
            },
            _ => return Err(format!("unknown parameter {key:?}")),
        }
        self.indoor_filter = FilterParams { particles: self.indoor_filter.particles, ..self.filter };
        Ok(())
    }

    pub fn for_drill(drill: &Drill, method: Method) -> Result<EngineConfig, EngineError> {
        let c = &drill.config;
        for (name, v) in [
            ("window_s", c.window_s),
            ("radio_range_m", c.radio_range_m),
            ("lrs max_range_m", c.lrs_max_range_m),
            ("gps_sigma_m", c.gps_sigma_m),
            ("pdr_sigma_m", c.pdr_sigma_m),
            ("cell_m", c.cell_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(EngineError::BadParameter(name, v));
            }
        }
        KernelBank::check(c.gps_sigma_m, c.pdr_sigma_m, c.cell_m)?;
        let grid = GridSpec::covering(drill.bounds(), c.cell_m).map_err(|grid| match drill.extent_ends() {
            Some(ends) if c.bounds.is_none() && matches!(grid, grid::GridError::TooLarge { .. }) => {
                EngineError::PositionsTooFar { grid, ends }
            }
            _ => EngineError::Grid(grid),
        })?;
        let windows = window::window_count(drill.duration_s(), c.window_s);
        let checkpoint_every = checkpoint_spacing(windows, grid.len());
        let window = WindowParams::for_drill(drill);
        let indoor_filter = FilterParams { particles: 64, ..FilterParams::default() };
        Ok(EngineConfig {
            method,
            grid,
            window,
            lrs: LrsParams { max_range_m: c.lrs_max_range_m, reach_m: c.lrs_reach_m },
            gps_sigma_m: c.gps_sigma_m,
            pdr_sigma_m: c.pdr_sigma_m,
            radio_range_m: c.radio_range_m,
            max_step_m: (5.0 * c.window_s).max(25.0),
            filter: FilterParams::default(),
            indoor_filter,
            surface: SurfaceParams::default(),
            checkpoint_every,
            prior_every: 4,
            relative_weights: true,
            shrink_n0: 1.0,
            seed: 1,
        })
    }
}

/// Windows between checkpoints of the label counts. A checkpoint costs a u32 per cell for each
/// channel the drill uses (at most N_CHANNELS; the first, before any label, costs nothing):
/// spaced so that they stay within CHECKPOINT_BUDGET for the whole drill. Replaying a few dozen
/// sparse deltas is cheap next to the convolution a snapshot needs anyway; on a large grid,
/// random access replays more of them rather than holding more copies of the grid.
fn checkpoint_spacing(windows: f64, cells: usize) -> usize {
    let per_checkpoint = (cells * layers::N_CHANNELS * 4) as f64;
    (windows * per_checkpoint / CHECKPOINT_BUDGET as f64).ceil().clamp(16.0, 1e12) as usize
}

/// What the engine decided in one window.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct WindowRecord {
    pub outdoor: Estimate,
    pub indoor: Estimate,
    /// The weights of the map at this window, on raw layers.
    pub weights: WeightSet,
    pub indoor_weights: IndoorWeightSet,
    /// s_l: what normalised weights divide (the mean of each outdoor layer over observed cells,
    /// relative to the empirical weights when `relative_weights`).
    pub scales: [f64; 4],
    pub indoor_scales: [f64; 2],
    pub placements: Vec<Placement>,
    /// Sparse label entries the window added.
    pub label_entries: usize,
}

/// The state after window k.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub window: usize,
    pub layers: LayerSet,
    pub map: FusedMap,
    pub record: WindowRecord,
}

/// The incremental engine of one method.
#[derive(Debug)]
pub struct Engine {
    config: EngineConfig,
    rules: LabelRules,
    kernels: KernelBank,
    labeler: Labeler,
    delta: DeltaBuilder,
    head: Impulses,
    checkpoints: Vec<Impulses>,
    deltas: Vec<WindowDelta>,
    records: Vec<WindowRecord>,
    outdoor: WeightFilter,
    indoor: WeightFilter,
    previous: Vec<Option<PositionLog>>,
    rng: Rng,
    /// The map the filter and anti-aliasing score against, refreshed every `prior_every`
    /// windows.
    prior: Option<Prior>,
    /// The boundary field placement reads, filled around each window's scans only, and the
    /// bounds of the agreements in it (`surface::agreement_bounds_within`), filled with it.
    field: Option<(Vec<f32>, Vec<f32>)>,
    /// A window whose ingest has begun and not finished ([`Engine::ingest_part`]).
    pending: Option<PendingWindow>,
}

/// The layers and scales the weight filter and anti-aliasing score a window against. The
/// layers are brought up to date with the deltas since the last refresh, at a cost
/// proportional to those labels rather than to the grid.
#[derive(Clone, Debug)]
struct Prior {
    layers: LayerCache,
    /// The first `windows` of the engine's deltas are in `layers`.
    windows: usize,
    scales: [f64; 4],
    indoor_scales: [f64; 2],
}

/// What the first part of a window's ingest decided, kept until its labels are done.
#[derive(Clone, Debug)]
struct PendingWindow {
    k: usize,
    out_est: Estimate,
    in_est: Estimate,
    placements: Vec<Placement>,
    /// The normal candidates of each LRS log's middle scan (as `window.lrs`), whose decoded
    /// ranges that scan's labels read instead of decoding them again.
    candidates: Vec<Option<normals::NormalCandidates>>,
    /// The next node whose logs are to be labelled.
    next_node: usize,
}

impl Engine {
    pub fn new(config: EngineConfig) -> Engine {
        let kernels =
            KernelBank::new(config.gps_sigma_m, config.pdr_sigma_m, config.grid.cell_m, config.method.spreads());
        let mut rng = Rng::new(config.seed);
        let outdoor = WeightFilter::new(config.filter, 4, rng.next_u64());
        let indoor = WeightFilter::new(config.indoor_filter, 2, rng.next_u64());
        Engine {
            rules: config.method.rules(config.max_step_m),
            kernels,
            labeler: Labeler::new(config.grid),
            delta: DeltaBuilder::new(),
            head: Impulses::new(config.grid.len()),
            checkpoints: Vec::new(),
            deltas: Vec::new(),
            records: Vec::new(),
            outdoor,
            indoor,
            previous: Vec::new(),
            rng,
            prior: None,
            field: None,
            pending: None,
            config,
        }
    }

    pub fn config(&self) -> &EngineConfig {
        &self.config
    }

    pub fn method(&self) -> Method {
        self.config.method
    }

    /// Windows ingested so far.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    pub fn records(&self) -> &[WindowRecord] {
        &self.records
    }

    pub fn kernels(&self) -> &KernelBank {
        &self.kernels
    }

    /// Bytes held by label counts, checkpoints and deltas.
    pub fn memory_bytes(&self) -> usize {
        self.head.heap_bytes()
            + self.checkpoints.iter().map(Impulses::heap_bytes).sum::<usize>()
            + self.deltas.iter().map(WindowDelta::heap_bytes).sum::<usize>()
            + self.labeler.grid.len() * 12
            + self.prior.as_ref().map_or(0, |p| p.layers.heap_bytes())
            + self.field.as_ref().map_or(0, |(f, b)| (f.len() + b.len()) * 4)
    }

    /// The scales s_l the filter's normalised weights divide (raw w_l = normalised w_l / s_l).
    /// Each is the mean m_l of its layer over observed cells; with `relative_weights` it is
    /// s̄ / e_l instead, e_l the layer's empirical weight (`Method::Empirical`) and s̄ = Σ e_l·m_l
    /// / 4, so that w = 1 each is the empirical map and the normalised layers still average
    /// about one.
    fn scales(&self, imp: &Impulses) -> ([f64; 4], [f64; 2]) {
        let mean = |total: f64, support: usize| {
            if total > 0.0 && support > 0 { total / UNIT as f64 / support as f64 } else { 1.0 }
        };
        let out_mass = self.kernels.outdoor.mass();
        let mut outdoor: [f64; 4] = std::array::from_fn(|l| mean(out_mass * imp.totals[l] as f64, imp.support_outdoor));
        let mut indoor: [f64; 2] = std::array::from_fn(|i| {
            let layer = if i == 0 { Layer::InPo } else { Layer::InPm };
            let total: f64 = (0..layers::INDOOR_BINS)
                .map(|b| {
                    let c = Channel::Layer(layer, b).index();
                    self.kernels.kernel(c).mass() * imp.totals[c] as f64
                })
                .sum();
            mean(total, imp.support_indoor)
        });
        if self.config.relative_weights {
            let (e, ei) = Method::Empirical.fixed_weights(imp);
            let e = [e.w_po, e.w_pm, e.w_co, e.w_cm];
            let bar = (0..4).map(|l| e[l] * outdoor[l]).sum::<f64>() / 4.0;
            outdoor = std::array::from_fn(|l| bar / e[l]);
            let ei = [ei.w_po, ei.w_pm];
            let bar = (ei[0] * indoor[0] + ei[1] * indoor[1]) / 2.0;
            indoor = std::array::from_fn(|i| bar / ei[i]);
        }
        (outdoor, indoor)
    }

    /// The [`fusion::Shrinkage`] of the adaptive method's map on layers of these scales: toward
    /// w = 1 each, the prior's centre (the empirical map with `relative_weights`). None for the
    /// other methods, and for an n0 that is 0 in f32.
    fn shrinkage(&self, scales: &[f64; 4], indoor_scales: &[f64; 2]) -> Option<fusion::Shrinkage> {
        let raw = |s: f64| (1.0 / s.max(1e-12)) as f32;
        let n0 = self.config.shrink_n0 as f32;
        (self.config.method.adaptive() && n0 > 0.0).then(|| fusion::Shrinkage {
            prior: scales.map(raw),
            prior_indoor: indoor_scales.map(raw),
            n0,
        })
    }

    /// Ingests the next window (`window.k` must equal [`Engine::len`]; windows come in order).
    pub fn ingest(&mut self, drill: &Drill, window: &Window) {
        while !self.ingest_part(drill, window, usize::MAX) {}
    }

    /// Ingests part of the next window: the weights and placements first, then the labels of
    /// nodes until about `scan_budget` scans have been labelled (at least one node), and, once
    /// every node is labelled, the rest. Returns true when the window is complete. Call it
    /// with the same window until it returns true; the result is that of [`Engine::ingest`],
    /// bit for bit. A viewer uses it to keep its frames short while a 40 Hz drill comes in.
    ///
    /// # Panics
    /// When `window` is not the next window, or another window is half-ingested: both are
    /// mistakes of the caller that would silently mix two windows' logs.
    pub fn ingest_part(&mut self, drill: &Drill, window: &Window, scan_budget: usize) -> bool {
        let mut pending = match self.pending.take() {
            Some(p) => p,
            None => {
                assert_eq!(window.k, self.records.len(), "Engine::ingest: windows must come in order");
                self.begin_window(drill, window)
            }
        };
        assert_eq!(pending.k, window.k, "Engine::ingest_part: window {} is half-ingested", pending.k);
        let rules = self.rules;
        let lrs = self.config.lrs;
        let mut scans = 0usize;
        while let Some(current) = window.positions.get(pending.next_node) {
            if scans > 0 && scans >= scan_budget {
                self.pending = Some(pending);
                return false;
            }
            let node = pending.next_node;
            let log = window.lrs.iter().position(|l| l.node as usize == node);
            let poses = log.map_or(&[][..], |i| &window.lrs[i].scans[..]);
            // The middle scan's ranges, if the weight filter decoded them for its candidates.
            let decoded = log.and_then(|i| {
                let candidates = pending.candidates.get(i)?.as_ref()?;
                Some((window.lrs[i].middle()?.scan, candidates.ranges()))
            });
            let previous = self.previous.get(node).and_then(|p| p.as_ref());
            likelihood::label_node_window(
                &mut self.labeler,
                &drill.scans,
                decoded,
                poses,
                previous,
                current.as_ref(),
                &rules,
                &lrs,
                &self.kernels,
                &mut self.delta,
            );
            scans += poses.len().max(1);
            pending.next_node += 1;
        }
        self.finish_window(drill, window, pending);
        true
    }

    /// The part of a window before its labels: the prior map, the weights W^k and the
    /// placements of anti-aliasing.
    fn begin_window(&mut self, drill: &Drill, window: &Window) -> PendingWindow {
        let k = self.records.len();
        if self.previous.len() < drill.nodes.len() {
            self.previous.resize(drill.nodes.len(), None);
        }
        let method = self.config.method;
        let aa = method.anti_aliasing() && self.config.surface.enabled;
        let needs_map = method.adaptive() || aa;
        // The map through window k − 1, or a few windows older: convolving every window costs
        // more than the rest of an ingest, and a map a few seconds old scores new logs as well
        // (it is still built only from earlier logs). The schedule depends on k alone, so an
        // engine that stops at k has the same prior as one that goes on.
        if needs_map && (self.prior.is_none() || k.is_multiple_of(self.config.prior_every.max(1))) {
            let (scales, indoor_scales) = self.scales(&self.head);
            let (mut layers, windows) = match self.prior.take() {
                Some(p) => (p.layers, p.windows),
                None => (LayerCache::new(self.config.grid), 0),
            };
            // The deltas since, with the labels as they are now: what that leaves is the full
            // convolution of `head`, bit for bit (LayerCache::apply).
            layers.apply(&self.head, &self.deltas[windows..], &self.kernels);
            self.prior = Some(Prior { layers, windows: self.deltas.len(), scales, indoor_scales });
        }
        let prior_state = if needs_map { self.prior.take() } else { None };
        let prior = prior_state.as_ref().map(|p| p.layers.layers());
        let (prior_scales, prior_indoor_scales) = match &prior_state {
            Some(p) => (p.scales, p.indoor_scales),
            None => self.scales(&self.head),
        };

        // The beams that give normals in each log's middle scan, which the weight filter scores
        // and the placement search again (for every second log of a window).
        let candidates: Vec<Option<normals::NormalCandidates>> = if method.adaptive() && prior.is_some() {
            window
                .lrs
                .iter()
                .map(|log| {
                    let pose = log.middle()?;
                    Some(normals::NormalCandidates::new(drill.scans.get(pose.scan)?, &self.config.lrs))
                })
                .collect()
        } else {
            Vec::new()
        };

        // Weights W^k: estimated from this window's logs against the map through k − 1.
        let (mut out_est, mut in_est) = (self.outdoor.last(), self.indoor.last());
        if method.adaptive()
            && let Some(prior) = prior
        {
            let (ev_out, ev_in) = self.evidence(drill, window, &candidates, prior, &prior_scales, &prior_indoor_scales);
            out_est = self.outdoor.update(&ev_out);
            in_est = self.indoor.update(&ev_in);
        }

        // Surface anti-aliasing against the prior map with this window's weights.
        let mut placements = Vec::new();
        if aa && let Some(prior) = prior {
            let (w, wi) = if method.adaptive() {
                raw_weights(&out_est, &in_est, &prior_scales, &prior_indoor_scales)
            } else {
                method.fixed_weights(&self.head)
            };
            let shrinkage = self.shrinkage(&prior_scales, &prior_indoor_scales);
            placements = self.place_scans(drill, window, &candidates, prior, (&w, &wi, shrinkage.as_ref()));
        }
        self.prior = prior_state;
        PendingWindow { k, out_est, in_est, placements, candidates, next_node: 0 }
    }

    /// The part of a window after its nodes' labels: communication and anti-aliasing labels,
    /// the delta, and the window's record.
    fn finish_window(&mut self, drill: &Drill, window: &Window, pending: PendingWindow) {
        let PendingWindow { k, out_est, in_est, placements, .. } = pending;
        let method = self.config.method;
        if self.rules.comm {
            for log in &window.comms {
                comm::label_comm_log(&mut self.labeler, log, self.config.radio_range_m, &mut self.delta);
            }
        }
        let lrs = self.config.lrs;
        for p in &placements {
            let Some(scan) = drill.scans.get(p.scan) else { continue };
            surface::vote_scan(&mut self.labeler, scan, p.xy, p.yaw_rad, &lrs, &mut self.delta);
        }
        let delta = self.delta.finish();
        if k.is_multiple_of(self.config.checkpoint_every.max(1)) {
            self.checkpoints.push(self.head.clone());
        }
        self.head.apply(&delta);
        let (scales, indoor_scales) = self.scales(&self.head);
        let (weights, indoor_weights) = if method.adaptive() {
            raw_weights(&out_est, &in_est, &scales, &indoor_scales)
        } else {
            method.fixed_weights(&self.head)
        };
        self.records.push(WindowRecord {
            outdoor: out_est,
            indoor: in_est,
            weights,
            indoor_weights,
            scales,
            indoor_scales,
            placements,
            label_entries: delta.len(),
        });
        self.deltas.push(delta);
        for (prev, cur) in self.previous.iter_mut().zip(&window.positions) {
            *prev = *cur;
        }
    }

    /// The evidence window k offers the outdoor and the indoor filter; `candidates` are the
    /// normals' beams of each LRS log's middle scan, by log.
    fn evidence(
        &mut self,
        drill: &Drill,
        window: &Window,
        candidates: &[Option<normals::NormalCandidates>],
        prior: &LayerSet,
        scales: &[f64; 4],
        indoor_scales: &[f64; 2],
    ) -> (Evidence, Evidence) {
        let (mut out, mut ind) = (Evidence::default(), Evidence::default());
        let per_scan = self.config.filter.hits_per_scan;
        for (log, candidates) in window.lrs.iter().zip(candidates) {
            let Some(pose) = log.middle() else { continue };
            let (Some(scan), Some(candidates)) = (drill.scans.get(pose.scan), candidates) else { continue };
            let rel = self.labeler.beams().relative(scan);
            for h in candidates.normals(rel, pose.yaw_rad, per_scan) {
                let p = [pose.xy[0] + h.rel[0], pose.xy[1] + h.rel[1]];
                let normal = [h.normal[0] as f32, h.normal[1] as f32];
                // The layers' values at the hit, the point's place on the grid found once.
                let (samples, sc, target) = if pose.indoor {
                    let [a, b] = prior.sample_all([Layer::InPo, Layer::InPm], p);
                    ([a, b, None, None], &indoor_scales[..], &mut ind)
                } else {
                    (prior.sample_all([Layer::Po, Layer::Pm, Layer::Co, Layer::Cm], p), &scales[..], &mut out)
                };
                let mut e = HitEvidence { values: [0.0; 4], grads: [[0.0; 2]; 4], normal };
                let mut inside = true;
                for (i, (&sample, &s)) in samples.iter().zip(sc).enumerate() {
                    match sample {
                        Some((v, g)) => {
                            let s = s as f32;
                            e.values[i] = v / s;
                            e.grads[i] = [g[0] / s, g[1] / s];
                        }
                        None => inside = false,
                    }
                }
                if inside {
                    target.hits.push(e);
                }
            }
            Engine::beam_evidence(
                &self.config,
                rel,
                candidates.ranges(),
                pose,
                prior,
                scales,
                indoor_scales,
                &mut out,
                &mut ind,
            );
        }
        let mut links: Vec<(&window::Link, [f64; 2])> =
            window.comms.iter().flat_map(|c| c.links.iter().map(move |l| (l, c.from))).collect();
        let cap = self.config.filter.links_per_window;
        if links.len() > cap {
            // A seeded partial shuffle picks the sample.
            for i in 0..cap {
                let j = i + self.rng.below(links.len() - i);
                links.swap(i, j);
            }
            links.truncate(cap);
        }
        let grid = self.config.grid;
        // Pruning a link's dominated cells changes no likelihood and pays only when many
        // candidates score it.
        let prune = self.config.filter.kind == weights::FilterKind::Particles;
        let mut cells: Vec<[f32; 4]> = Vec::new();
        for (link, from) in links {
            cells.clear();
            cells.extend(
                raster::segment_walk(&grid, from, link.to)
                    .map(|c| std::array::from_fn(|l| prior.h[l][c] / scales[l] as f32)),
            );
            if !cells.is_empty() {
                out.links.push(if prune {
                    LinkEvidence::pruned(link.heard, &cells)
                } else {
                    LinkEvidence::new(link.heard, &cells)
                });
            }
        }
        (out, ind)
    }

    /// Cells a few beams of a scan passed through (movable) or ended just before (obstacle);
    /// `ranges` are the scan's, decoded, and `rel` its beam directions relative to the scanner
    /// (`BeamTable::relative`).
    #[allow(clippy::too_many_arguments)]
    fn beam_evidence(
        config: &EngineConfig,
        rel: &[[f64; 2]],
        ranges: &[f32],
        pose: &window::ScanPose,
        prior: &LayerSet,
        scales: &[f64; 4],
        indoor_scales: &[f64; 2],
        out: &mut Evidence,
        ind: &mut Evidence,
    ) {
        let n = ranges.len();
        let per_scan = config.filter.beams_per_scan;
        if n == 0 || per_scan == 0 || config.filter.beam_weight == 0.0 {
            return;
        }
        let r_l = config.lrs.max_range_m;
        let grid = config.grid;
        let (layers_used, sc, target): (&[Layer], &[f64], &mut Evidence) = if pose.indoor {
            (&[Layer::InPo, Layer::InPm], indoor_scales, ind)
        } else {
            (&[Layer::Po, Layer::Pm, Layer::Co, Layer::Cm], scales, out)
        };
        let stride = n.div_ceil(per_scan).max(1);
        let turn = likelihood::Turn::new(pose.yaw_rad);
        for (j, &range) in ranges.iter().enumerate().skip(stride / 2).step_by(stride) {
            let samples: &[(f64, bool)] = match config.lrs.classify(range) {
                likelihood::Beam::Invalid => continue,
                likelihood::Beam::Clear => &[(0.5 * r_l, false), (0.9 * r_l, false)],
                likelihood::Beam::Hit(r) if r > 2.0 => &[(0.5 * r, false), (r + 1.0, true)],
                likelihood::Beam::Hit(r) => &[(r + 1.0, true)],
            };
            let Some(&dir) = rel.get(j) else { continue };
            let u = turn.apply(dir);
            for &(d, obstacle) in samples {
                let q = [pose.xy[0] + u[0] * d, pose.xy[1] + u[1] * d];
                if let Some(cell) = grid.index_at(q) {
                    let mut v = [0.0f32; 4];
                    for (i, &l) in layers_used.iter().enumerate() {
                        v[i] = prior.h[l.index()][cell] / sc[i] as f32;
                    }
                    target.beam_cells.push((v, obstacle));
                }
            }
        }
    }

    /// Places one scan per scanning node of the window (of the nodes whose turn it is, see
    /// `SurfaceParams::every_windows`) on the map of `prior` with weights `w`, `wi` (Section IV-D);
    /// `candidates` are the normals' beams of the LRS logs' middle scans where the weight filter
    /// found them already (by log, or none).
    fn place_scans(
        &mut self,
        drill: &Drill,
        window: &Window,
        candidates: &[Option<normals::NormalCandidates>],
        prior: &LayerSet,
        weights: (&WeightSet, &IndoorWeightSet, Option<&fusion::Shrinkage>),
    ) -> Vec<Placement> {
        let mut out = Vec::new();
        let params = self.config.surface;
        let grid = self.config.grid;
        let mut scans = Vec::new();
        let every = params.every_windows.max(1);
        for (i, log) in window.lrs.iter().enumerate() {
            if !(window.k + log.node as usize).is_multiple_of(every) {
                continue;
            }
            let Some(pose) = log.middle() else { continue };
            if pose.indoor && !self.rules.indoor {
                continue;
            }
            let Some(scan) = drill.scans.get(pose.scan) else { continue };
            // The labels' table of the scan's beam directions, not one built for this scan.
            let rel = self.labeler.beams().relative(scan);
            let normals = match candidates.get(i) {
                Some(Some(c)) => c.normals(rel, pose.yaw_rad, params.hits_per_scan),
                _ => normals::NormalCandidates::new(scan, &self.config.lrs).normals(
                    rel,
                    pose.yaw_rad,
                    params.hits_per_scan,
                ),
            };
            scans.push((log.node, pose, normals));
        }
        if scans.is_empty() {
            return out;
        }
        // The map's boundary field where the search can read it: around each scan's hits, as
        // far as the search moves them, plus the bilinear neighbours.
        let (field, bounds) = self.field.get_or_insert_with(|| (vec![0.0; grid.len()], vec![f32::NAN; grid.len()]));
        for (_, pose, normals) in &scans {
            let [x0, y0, x1, y1] = surface::search_box_m(normals, pose.xy, pose.sigma_m, grid.cell_m, &params);
            let margin = 2.0 * grid.cell_m;
            let [u0, v0] = grid.cell_from_world([x0 - margin, y0 - margin]);
            let [u1, v1] = grid.cell_from_world([x1 + margin, y1 + margin]);
            // ±∞ clamp to the grid's edges; NaN (a pose without a position) to nothing.
            let clamp = |u: f64, n: usize| if u.is_nan() { 0 } else { u.clamp(0.0, n as f64) as usize };
            let rect = [
                clamp(u0.floor(), grid.width),
                clamp(v0.floor(), grid.height),
                clamp(u1.ceil() + 1.0, grid.width),
                clamp(v1.ceil() + 1.0, grid.height),
            ];
            FusedMap::boundary_field_within(prior, weights, rect, field);
            surface::agreement_bounds_within(&grid, field, rect, &params, bounds);
        }
        for (node, pose, normals) in scans {
            if let Some((shift, turn, score)) =
                surface::place_scan(&grid, (field, bounds), &normals, pose.xy, pose.sigma_m, &params)
            {
                out.push(Placement {
                    node,
                    scan: pose.scan,
                    xy: [pose.xy[0] + shift[0], pose.xy[1] + shift[1]],
                    yaw_rad: pose.yaw_rad + turn,
                    shift_m: shift,
                    turn_rad: turn,
                    score,
                });
            }
        }
        out
    }

    /// Label counts after window k, rebuilt from the nearest checkpoint.
    pub fn impulses_at(&self, k: usize) -> Option<Impulses> {
        if k >= self.records.len() {
            return None;
        }
        let every = self.config.checkpoint_every.max(1);
        let c = k / every;
        let mut imp = self.checkpoints.get(c)?.clone();
        for d in &self.deltas[c * every..=k] {
            imp.apply(d);
        }
        Some(imp)
    }

    /// The layers, map and weights after window k.
    pub fn snapshot(&self, k: usize) -> Option<Snapshot> {
        let imp = if k + 1 == self.records.len() { self.head.clone() } else { self.impulses_at(k)? };
        let record = self.records.get(k)?.clone();
        let layers = LayerSet::from_impulses(self.config.grid, &imp, &self.kernels);
        let hit = imp.channel(Channel::SurfaceHit.index());
        let free = imp.channel(Channel::SurfaceFree.index());
        let surface = match (hit, free) {
            (None, None) => None,
            (h, f) => Some((h.unwrap_or(&[]), f.unwrap_or(&[]))),
        };
        let shrinkage = self.shrinkage(&record.scales, &record.indoor_scales);
        let map = FusedMap::fuse(&layers, &record.weights, &record.indoor_weights, shrinkage.as_ref(), surface);
        Some(Snapshot { window: k, layers, map, record })
    }

    /// Ingests every window of a drill (the headless path).
    pub fn run(drill: &Drill, config: EngineConfig) -> Result<(Engine, Windows), EngineError> {
        let windows = build_windows(drill, &config.window)?;
        let mut engine = Engine::new(config);
        for w in &windows.windows {
            engine.ingest(drill, w);
        }
        Ok((engine, windows))
    }
}

fn raw_weights(
    out: &Estimate,
    ind: &Estimate,
    scales: &[f64; 4],
    indoor_scales: &[f64; 2],
) -> (WeightSet, IndoorWeightSet) {
    let w = out.raw(scales);
    let wi = ind.raw(&[indoor_scales[0], indoor_scales[1], 1.0, 1.0]);
    (
        WeightSet { w_po: w[0], w_pm: w[1], w_co: w[2], w_cm: w[3], alpha: w[weights::ALPHA] },
        IndoorWeightSet { w_po: wi[0], w_pm: wi[1], alpha: wi[weights::ALPHA] },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoints_stay_within_their_budget() {
        // Windows × cells from the sample drills to 0.1 s windows over 2000 s on 4 million cells
        // (which a cap on the spacing let grow to 770 MB of checkpoints).
        for (windows, cells) in
            [(601.0, 23_800), (3601.0, 4_000_000), (20_001.0, 4_000_000), (2e6, 16_777_216), (1.0, 1)]
        {
            let every = checkpoint_spacing(windows, cells);
            let held = ((windows as usize - 1) / every) * cells * layers::N_CHANNELS * 4;
            assert!(every >= 16 && held <= CHECKPOINT_BUDGET, "{windows} windows of {cells} cells: {held} bytes");
        }
        assert_eq!(checkpoint_spacing(601.0, 23_800), 16);
    }

    #[test]
    fn a_site_too_large_from_its_positions_names_the_fixes_that_make_it() {
        // Two nodes near the origin; one fix of n02, 6 355 km east (a longitude off by 57°):
        // without "bounds" the site is the positions' extent, far past the cells a grid holds.
        use crate::drill::{NodeId, NodeInfo, PositionFix};
        let fix = |t_s: f64, node: NodeId, x: f64| PositionFix { t_s, node, xy: Some([x, 1.0]), indoor: false };
        let mut drill = Drill {
            nodes: ["n01", "n02"].map(|name| NodeInfo { name: name.into(), lrs: false }).into(),
            fixes: vec![fix(0.0, 0, 0.0), fix(1.0, 1, 5.0), fix(2.0, 1, 6_355_508.0), fix(3.0, 0, 2.0)],
            ..Drill::default()
        };
        let e = EngineConfig::for_drill(&drill, Method::Adaptive).unwrap_err();
        assert!(matches!(e, EngineError::PositionsTooFar { .. }), "{e}");
        assert!(
            e.to_string().ends_with(
                "(the site is the positions' extent, as drill.json gives no \"bounds\": x from 0 m, a position fix of n01 at t = 0 s, to 6355508 m, a position fix of n02 at t = 2 s)"
            ),
            "{e}"
        );
        // Bounds that are too large themselves are said as such.
        drill.config.bounds = Some(crate::drill::Bounds { min_x: 0.0, min_y: 0.0, max_x: 1e5, max_y: 1e5 });
        assert!(matches!(EngineConfig::for_drill(&drill, Method::Adaptive), Err(EngineError::Grid(_))));
    }
}
