//! The six likelihood layers of Section III-D, stored the way linearity allows.
//!
//! Every layer is a sum of kernel copies, H_l = Σ_b K_b * I_{l,b}, where I_{l,b} counts the
//! labels a cell received (in fixed point: 256 units per label, so the p(d) factor of Eq. 2 is
//! exact to 1/256 and replays are exact integer sums) and K_b is the Eq. 1 kernel of the
//! position error σ_b of those labels. The engine therefore keeps the label counts
//! ([`Impulses`]), adds one sparse [`WindowDelta`] per window, and convolves only when a view or
//! the weight filter needs H ([`LayerSet`]).

use super::grid::GridSpec;
use super::kernel::{self, Kernel, LANES, convolve_add, horizontal_span};
use super::normals::CHUNK;
use super::raster::pow2_reciprocal;
use crate::num::Num;
use crate::varint;
use serde::{Deserialize, Serialize};

/// Fixed-point units of one label.
pub const UNIT: u32 = 256;

/// The six layers of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Layer {
    /// H_p:o, obstacle likelihood from position and LRS logs (outdoor).
    Po,
    /// H_p:m, movable likelihood from position and LRS logs (outdoor).
    Pm,
    /// H_c:o, obstacle likelihood from position and communication logs.
    Co,
    /// H_c:m, movable likelihood from position and communication logs.
    Cm,
    /// H̃_p:o, the indoor obstacle likelihood.
    InPo,
    /// H̃_p:m, the indoor movable likelihood.
    InPm,
}

impl Layer {
    pub const ALL: [Layer; 6] = [Layer::Po, Layer::Pm, Layer::Co, Layer::Cm, Layer::InPo, Layer::InPm];

    pub fn index(self) -> usize {
        self as usize
    }

    /// The symbol of the paper.
    pub fn symbol(self) -> &'static str {
        match self {
            Layer::Po => "H_p:o",
            Layer::Pm => "H_p:m",
            Layer::Co => "H_c:o",
            Layer::Cm => "H_c:m",
            Layer::InPo => "H~_p:o",
            Layer::InPm => "H~_p:m",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Layer::Po => "obstacle, position + LRS (outdoor)",
            Layer::Pm => "movable, position + LRS (outdoor)",
            Layer::Co => "obstacle, position + communication",
            Layer::Cm => "movable, position + communication",
            Layer::InPo => "obstacle, PDR + LRS (indoor)",
            Layer::InPm => "movable, PDR + LRS (indoor)",
        }
    }
}

/// Indoor labels are spread with one of this many kernel widths (the PDR lines' σ, rounded to
/// the nearest of σ_pdr·{1, 2, 4}).
pub const INDOOR_BINS: usize = 3;

/// A storage channel: one layer at one kernel width, or a surface vote count.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Channel {
    Layer(Layer, usize),
    /// Cells where a placed anti-aliasing scan ended (Section IV-D).
    SurfaceHit,
    /// Cells a placed anti-aliasing scan saw through.
    SurfaceFree,
}

pub const N_CHANNELS: usize = 4 + 2 * INDOOR_BINS + 2;

impl Channel {
    pub fn index(self) -> usize {
        match self {
            Channel::Layer(l @ (Layer::Po | Layer::Pm | Layer::Co | Layer::Cm), _) => l.index(),
            Channel::Layer(Layer::InPo, b) => 4 + b.min(INDOOR_BINS - 1),
            Channel::Layer(Layer::InPm, b) => 4 + INDOOR_BINS + b.min(INDOOR_BINS - 1),
            Channel::SurfaceHit => 4 + 2 * INDOOR_BINS,
            Channel::SurfaceFree => 5 + 2 * INDOOR_BINS,
        }
    }

    pub fn from_index(i: usize) -> Channel {
        match i {
            0..4 => Channel::Layer(Layer::ALL[i], 0),
            4..7 => Channel::Layer(Layer::InPo, i - 4),
            7..10 => Channel::Layer(Layer::InPm, i - 7),
            10 => Channel::SurfaceHit,
            _ => Channel::SurfaceFree,
        }
    }
}

/// Label counts of every channel over the grid. An empty channel has no storage.
#[derive(Clone, Debug, PartialEq)]
pub struct Impulses {
    pub cells: usize,
    pub channels: Vec<Vec<u32>>,
    /// Σ over cells, per channel (u64: an hour of labels overflows nothing).
    pub totals: [u64; N_CHANNELS],
    /// Cells with any outdoor / any indoor layer label.
    pub support_outdoor: usize,
    pub support_indoor: usize,
}

impl Impulses {
    pub fn new(cells: usize) -> Impulses {
        Impulses {
            cells,
            channels: vec![Vec::new(); N_CHANNELS],
            totals: [0; N_CHANNELS],
            support_outdoor: 0,
            support_indoor: 0,
        }
    }

    pub fn channel(&self, c: usize) -> Option<&[u32]> {
        let v = &self.channels[c];
        if v.is_empty() { None } else { Some(v) }
    }

    fn any(&self, channels: std::ops::Range<usize>, cell: usize) -> bool {
        channels.into_iter().any(|c| self.channels[c].get(cell).is_some_and(|&v| v > 0))
    }

    /// Adds a window's labels.
    pub fn apply(&mut self, delta: &WindowDelta) {
        for c in 0..N_CHANNELS {
            let entries = delta.channel(c);
            if entries.is_empty() {
                continue;
            }
            let outdoor = c < 4;
            let indoor = (4..4 + 2 * INDOOR_BINS).contains(&c);
            for (cell, amount) in entries {
                let cell = cell as usize;
                if cell >= self.cells || amount == 0 {
                    continue;
                }
                let new_outdoor = outdoor && !self.any(0..4, cell);
                let new_indoor = indoor && !self.any(4..4 + 2 * INDOOR_BINS, cell);
                let ch = &mut self.channels[c];
                if ch.is_empty() {
                    ch.resize(self.cells, 0);
                }
                ch[cell] = ch[cell].saturating_add(amount);
                self.totals[c] += amount as u64;
                self.support_outdoor += new_outdoor as usize;
                self.support_indoor += new_indoor as usize;
            }
        }
    }

    /// Bytes held, for memory accounting.
    pub fn heap_bytes(&self) -> usize {
        self.channels.iter().map(|c| c.len() * 4).sum()
    }
}

/// The labels one window adds, per channel, sorted by cell with duplicates merged.
///
/// An hour of windows keeps all of these (they are what scrubbing replays), so they are stored
/// packed: per entry a LEB128 varint of the gap to the previous cell, shifted left by one, with
/// the low bit set when the amount is not one full label ([`UNIT`]), and then the amount as a
/// varint. Cells of one log cluster along rays and rows, so an entry takes one to two bytes
/// instead of eight (measured on field-b: 1.4 bytes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WindowDelta {
    /// Byte ranges of each channel in `bytes`.
    offsets: [u32; N_CHANNELS + 1],
    counts: [u32; N_CHANNELS],
    bytes: Vec<u8>,
}

impl WindowDelta {
    /// The (cell, amount) entries of channel `c`, by cell.
    pub fn channel(&self, c: usize) -> DeltaEntries<'_> {
        let bytes = &self.bytes[self.offsets[c] as usize..self.offsets[c + 1] as usize];
        DeltaEntries { bytes, pos: 0, cell: 0, left: self.counts[c] }
    }

    /// Entries over all channels.
    pub fn len(&self) -> usize {
        self.counts.iter().map(|&c| c as usize).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn heap_bytes(&self) -> usize {
        self.bytes.capacity()
    }
}

/// The entries of one channel of a [`WindowDelta`].
#[derive(Clone, Debug)]
pub struct DeltaEntries<'a> {
    bytes: &'a [u8],
    pos: usize,
    cell: u64,
    left: u32,
}

impl DeltaEntries<'_> {
    pub fn is_empty(&self) -> bool {
        self.left == 0
    }
}

impl Iterator for DeltaEntries<'_> {
    type Item = (u32, u32);

    #[inline]
    fn next(&mut self) -> Option<(u32, u32)> {
        if self.left == 0 {
            return None;
        }
        self.left -= 1;
        // The bytes were written by DeltaBuilder::finish, whole.
        let head = varint::get(self.bytes, &mut self.pos).unwrap_or(0);
        self.cell += head >> 1;
        let amount = if head & 1 == 1 { varint::get(self.bytes, &mut self.pos).unwrap_or(0) as u32 } else { UNIT };
        Some((self.cell as u32, amount))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.left as usize, Some(self.left as usize))
    }
}

/// Collects labels into a [`WindowDelta`].
#[derive(Clone, Debug, Default)]
pub struct DeltaBuilder {
    per_channel: Vec<Vec<(u32, u32)>>,
    /// Scratch of the sort by cell.
    sorted: Vec<(u32, u32)>,
}

impl DeltaBuilder {
    pub fn new() -> DeltaBuilder {
        DeltaBuilder { per_channel: vec![Vec::new(); N_CHANNELS], sorted: Vec::new() }
    }

    pub fn add(&mut self, channel: Channel, cell: usize, amount: u32) {
        if amount > 0 {
            self.per_channel[channel.index()].push((cell as u32, amount));
        }
    }

    pub fn finish(&mut self) -> WindowDelta {
        let mut d = WindowDelta::default();
        for (c, v) in self.per_channel.iter_mut().enumerate() {
            sort_by_cell(v, &mut self.sorted);
            let mut prev = 0u64;
            let mut i = 0;
            while i < v.len() {
                let (cell, mut amount) = v[i];
                i += 1;
                while i < v.len() && v[i].0 == cell {
                    amount = amount.saturating_add(v[i].1);
                    i += 1;
                }
                let gap = cell as u64 - prev;
                prev = cell as u64;
                varint::put((gap << 1) | (amount != UNIT) as u64, &mut d.bytes);
                if amount != UNIT {
                    varint::put(amount as u64, &mut d.bytes);
                }
                d.counts[c] += 1;
            }
            v.clear();
            d.offsets[c + 1] = d.bytes.len() as u32;
        }
        d.bytes.shrink_to_fit();
        d
    }
}

/// Takes the (row, lo, hi) span `next`, which comes after `last` in row order, into `last` when
/// it is in the same row and overlaps or touches it.
#[inline]
fn absorb_span(last: &mut (usize, usize, usize), next: (usize, usize, usize)) -> bool {
    let joins = last.0 == next.0 && next.1 <= last.2 + 1;
    if joins {
        last.2 = last.2.max(next.2);
    }
    joins
}

/// Sorts entries by cell (the order of entries of one cell is left to chance: they are summed).
/// A window's few thousand entries of a channel are sorted a byte of the cell index at a time
/// (least significant first, each pass keeping the order of the one before), which takes a
/// third of the comparisons of a general sort; a handful are sorted by comparison.
fn sort_by_cell(v: &mut [(u32, u32)], scratch: &mut Vec<(u32, u32)>) {
    if v.len() < 64 {
        v.sort_unstable_by_key(|e| e.0);
        return;
    }
    let top = v.iter().map(|e| e.0).max().unwrap_or(0);
    // Every slot of the scratch's first v.len() is written in each pass, so it is only grown,
    // never filled again; the passes go back and forth between the two.
    let n = v.len();
    if scratch.len() < n {
        scratch.resize(n, (0, 0));
    }
    let (mut from, mut to) = (&mut v[..], &mut scratch[..n]);
    let mut shift = 0;
    while shift < 32 && (top >> shift) != 0 {
        let mut counts = [0usize; 257];
        for e in from.iter() {
            counts[((e.0 >> shift) & 0xff) as usize + 1] += 1;
        }
        for b in 0..256 {
            counts[b + 1] += counts[b];
        }
        for &e in from.iter() {
            let slot = &mut counts[((e.0 >> shift) & 0xff) as usize];
            to[*slot] = e;
            *slot += 1;
        }
        std::mem::swap(&mut from, &mut to);
        shift += 8;
    }
    // After an odd number of passes the order is in the scratch.
    if (shift / 8) % 2 == 1 {
        v.copy_from_slice(&scratch[..n]);
    }
}

/// The kernels of the outdoor layers and of each indoor bin.
#[derive(Clone, Debug, PartialEq)]
pub struct KernelBank {
    pub outdoor: Kernel,
    pub indoor: Vec<Kernel>,
    pub indoor_sigmas_m: Vec<f64>,
}

/// A position error whose kernel would reach more than [`kernel::MAX_RADIUS_CELLS`]: the drill
/// key it comes from, its value, and the largest value that fits at the drill's cells.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelTooWide {
    pub key: &'static str,
    pub sigma_m: f64,
    pub cell_m: f64,
    pub max_m: f64,
    /// The widest kernel's σ over the key's (the widest indoor bin's, for PDR).
    widening: f64,
}

impl std::fmt::Display for KernelTooWide {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let KernelTooWide { key, sigma_m, cell_m, max_m, widening } = *self;
        let (sigma_m, cell_m) = (Num(sigma_m), Num(cell_m));
        // A decimal, or three significant digits when that shows more, rounded down so that the
        // value quoted fits (333.3 m, 83.3 m, 0.0333 m).
        let max_m = if (1e-3..1e15).contains(&max_m) {
            let decimals = (2 - max_m.log10().floor() as i32).max(1);
            let scale = 10f64.powi(decimals);
            format!("{:.*}", decimals as usize, (max_m * scale).floor() / scale)
        } else {
            Num(max_m).to_string()
        };
        write!(f, "\"{key}\" is {sigma_m}: at {cell_m} m cells it may be at most {max_m} m, or its kernel")?;
        if widening != 1.0 {
            write!(f, " (the widest indoor bin's, {}σ)", Num(widening))?;
        }
        write!(f, " reaches more than {} cells", kernel::MAX_RADIUS_CELLS)
    }
}

impl std::error::Error for KernelTooWide {}

impl KernelBank {
    /// The position error of each indoor bin: PDR's σ doubling from bin to bin.
    fn indoor_sigma_m(pdr_sigma_m: f64, bin: usize) -> f64 {
        pdr_sigma_m * (1u32 << bin) as f64
    }

    /// Checks that every kernel of the bank for these errors stays within
    /// [`kernel::MAX_RADIUS_CELLS`] (the widest indoor bin's included).
    pub fn check(gps_sigma_m: f64, pdr_sigma_m: f64, cell_m: f64) -> Result<(), KernelTooWide> {
        let widest = Self::indoor_sigma_m(1.0, INDOOR_BINS - 1);
        for (key, sigma_m, widening) in [("gps_sigma_m", gps_sigma_m, 1.0), ("pdr_sigma_m", pdr_sigma_m, widest)] {
            if !kernel::fits(sigma_m * widening, cell_m) {
                let max_m = kernel::MAX_RADIUS_CELLS * cell_m / 3.0 / widening;
                return Err(KernelTooWide { key, sigma_m, cell_m, max_m, widening });
            }
        }
        Ok(())
    }

    /// `spread = false` gives identity kernels (labels stay in their cell).
    pub fn new(gps_sigma_m: f64, pdr_sigma_m: f64, cell_m: f64, spread: bool) -> KernelBank {
        let s = |sigma: f64| if spread { sigma } else { 0.0 };
        let indoor_sigmas_m: Vec<f64> = (0..INDOOR_BINS).map(|b| Self::indoor_sigma_m(pdr_sigma_m, b)).collect();
        KernelBank {
            outdoor: Kernel::new(s(gps_sigma_m), cell_m),
            indoor: indoor_sigmas_m.iter().map(|&sg| Kernel::new(s(sg), cell_m)).collect(),
            indoor_sigmas_m,
        }
    }

    /// The indoor bin for a position error σ (nearest on a log scale).
    pub fn indoor_bin(&self, sigma_m: f64) -> usize {
        let mut best = 0;
        let mut best_d = f64::INFINITY;
        for (b, &s) in self.indoor_sigmas_m.iter().enumerate() {
            let d = libm::log(sigma_m.max(1e-9) / s.max(1e-9)).abs();
            if d < best_d {
                best = b;
                best_d = d;
            }
        }
        best
    }

    pub fn kernel(&self, channel: usize) -> &Kernel {
        match Channel::from_index(channel) {
            Channel::Layer(Layer::InPo | Layer::InPm, b) => &self.indoor[b.min(self.indoor.len() - 1)],
            _ => &self.outdoor,
        }
    }
}

/// The six layers H, convolved (values are likelihood: one label spreads a kernel of mass ≈ 1).
#[derive(Clone, Debug, PartialEq)]
pub struct LayerSet {
    pub grid: GridSpec,
    pub h: Vec<Vec<f32>>,
}

impl LayerSet {
    pub fn get(&self, l: Layer) -> &[f32] {
        &self.h[l.index()]
    }

    /// Convolves the label counts into H (Eq. 1 applied to every label at once).
    pub fn from_impulses(grid: GridSpec, imp: &Impulses, kernels: &KernelBank) -> LayerSet {
        let n = grid.len();
        let mut h = vec![vec![0f32; n]; 6];
        let mut tmp = Vec::new();
        let scale = 1.0 / UNIT as f32;
        for c in 0..4 + 2 * INDOOR_BINS {
            let Some(input) = imp.channel(c) else { continue };
            let layer = match Channel::from_index(c) {
                Channel::Layer(l, _) => l,
                _ => continue,
            };
            convolve_add(kernels.kernel(c), grid.width, grid.height, input, scale, &mut tmp, &mut h[layer.index()]);
        }
        LayerSet { grid, h }
    }

    /// Value and gradient (per metre) of each of `layers` at a world point, bilinear between
    /// cell centres; `None` outside the grid.
    pub fn sample_all<const N: usize>(&self, layers: [Layer; N], xy: [f64; 2]) -> [Option<(f32, [f32; 2])>; N] {
        sample_fields(&self.grid, layers.map(|l| &self.h[l.index()][..]), xy)
    }
}

/// The layers H of the labels so far, kept up to date one window at a time.
///
/// A cell of H depends only on the labels within the kernel's reach of it, so after a window
/// only the cells within that reach of its labels change. The cache keeps, per channel, the
/// horizontal pass of the convolution, recomputes it on the row spans a window's labels touch,
/// and recomputes H on the cells within reach of those spans, each with the same terms in the
/// same order as [`LayerSet::from_impulses`]: the layers equal a full convolution of the same
/// labels bit for bit, at a cost proportional to the window's labels instead of the grid.
#[derive(Clone, Debug)]
pub struct LayerCache {
    layers: LayerSet,
    /// Per channel, the horizontal pass (empty until the channel has labels).
    rows: Vec<Vec<f32>>,
    buf: Vec<f32>,
}

impl LayerCache {
    /// The layers of no labels (all zero).
    pub fn new(grid: GridSpec) -> LayerCache {
        let n = grid.len();
        LayerCache {
            layers: LayerSet { grid, h: vec![vec![0f32; n]; 6] },
            rows: vec![Vec::new(); 4 + 2 * INDOOR_BINS],
            buf: Vec::new(),
        }
    }

    pub fn layers(&self) -> &LayerSet {
        &self.layers
    }

    /// Bytes held.
    pub fn heap_bytes(&self) -> usize {
        (self.layers.h.iter().map(Vec::len).sum::<usize>() + self.rows.iter().map(Vec::len).sum::<usize>()) * 4
    }

    /// Updates the layers to `imp`, the labels after `deltas` were applied to those the cache
    /// was last brought to. Every cell that any of the deltas reaches is computed once from
    /// `imp`: the same bits as applying them one by one, each of which recomputes what it
    /// reaches from `imp`, where consecutive windows reach mostly the same cells.
    pub fn apply(&mut self, imp: &Impulses, deltas: &[WindowDelta], kernels: &KernelBank) {
        let grid = self.layers.grid;
        let (w, h) = (grid.width, grid.height);
        let n = grid.len();
        if n == 0 {
            return;
        }
        let scale = 1.0 / UNIT as f32;
        // (row, lo, hi) spans of the horizontal pass that changed, per layer channel.
        let mut spans: Vec<Vec<(usize, usize, usize)>> = vec![Vec::new(); 4 + 2 * INDOOR_BINS];
        for (c, out) in spans.iter_mut().enumerate() {
            let Some(input) = imp.channel(c) else { continue };
            let r = kernels.kernel(c).radius;
            for delta in deltas {
                // Each delta's cells come in order: their spans merge with the one before.
                let first = out.len();
                for (cell, _) in delta.channel(c) {
                    let cell = cell as usize;
                    if cell >= n {
                        continue;
                    }
                    let (x, y) = (cell % w, cell / w);
                    let span = (y, x.saturating_sub(r), (x + r).min(w - 1));
                    if !out[first..].last_mut().is_some_and(|last| absorb_span(last, span)) {
                        out.push(span);
                    }
                }
            }
            if out.is_empty() {
                continue;
            }
            if deltas.len() > 1 {
                // The deltas' spans by row and first column, those that overlap or touch merged
                // (a row's union of spans, whatever their order was).
                sort_spans(out, h);
                out.dedup_by(|next, last| absorb_span(last, *next));
            }
            let rows = &mut self.rows[c];
            if rows.is_empty() {
                rows.resize(n, 0.0);
            }
            for &(y, lo, hi) in out.iter() {
                horizontal_span(
                    kernels.kernel(c),
                    &input[y * w..(y + 1) * w],
                    scale,
                    lo,
                    hi,
                    &mut self.buf,
                    &mut rows[y * w..(y + 1) * w],
                );
            }
        }
        let mut active = ColumnSet::new(w);
        for layer in Layer::ALL {
            let channels: Vec<usize> = (0..4 + 2 * INDOOR_BINS)
                .filter(|&c| matches!(Channel::from_index(c), Channel::Layer(l, _) if l == layer))
                .collect();
            // The changed row spans of the layer's channels, by row, with each channel's reach.
            let mut changed: Vec<(usize, usize, usize, usize)> = channels
                .iter()
                .flat_map(|&c| {
                    let r = kernels.kernel(c).radius;
                    spans[c].iter().map(move |&(y, lo, hi)| (y, lo, hi, r))
                })
                .collect();
            if changed.is_empty() {
                continue;
            }
            if channels.len() > 1 {
                changed.sort_unstable();
            }
            let r_max = changed.iter().map(|s| s.3).max().unwrap_or(0);
            // The terms of an output, in from_impulses' order: channel by channel (those with
            // labels), rows top to bottom.
            let used: Vec<(&[f32], &Kernel)> = channels
                .iter()
                .filter(|&&c| imp.channel(c).is_some() && !self.rows[c].is_empty())
                .map(|&c| (&self.rows[c][..], kernels.kernel(c)))
                .collect();
            let out = &mut self.layers.h[layer.index()];
            let (first_row, last_row) =
                (changed[0].0.saturating_sub(r_max), (changed[changed.len() - 1].0 + r_max).min(h - 1));
            // A window over `changed` of the spans within r_max rows of y.
            let (mut begin, mut end) = (0usize, 0usize);
            for y in first_row..=last_row {
                while end < changed.len() && changed[end].0 <= y + r_max {
                    end += 1;
                }
                while begin < end && changed[begin].0 + r_max < y {
                    begin += 1;
                }
                // The columns of the spans that reach row y, in runs of neighbouring columns.
                for s in changed[begin..end].iter().filter(|s| s.0.abs_diff(y) <= s.3) {
                    active.insert(s.1, s.2);
                }
                active.drain_runs(|lo, hi| vertical_span(&used, w, h, y, lo, hi, &mut out[y * w..(y + 1) * w]));
            }
        }
    }
}

/// Sorts (row, lo, hi) spans, rows below `h`, by row and lo: a counting sort by row, then each
/// row's few spans by lo. Nearly linear in the spans and the rows, where one sort of them all
/// took a ninth of the prior map's instructions.
fn sort_spans(spans: &mut Vec<(usize, usize, usize)>, h: usize) {
    let row = |s: &(usize, usize, usize)| s.0.min(h.saturating_sub(1));
    let mut start = vec![0usize; h + 1];
    for s in spans.iter() {
        start[row(s) + 1] += 1;
    }
    for y in 0..h {
        start[y + 1] += start[y];
    }
    let mut sorted = spans.clone();
    let mut next = start.clone();
    for s in spans.iter() {
        let slot = &mut next[row(s)];
        sorted[*slot] = *s;
        *slot += 1;
    }
    for y in 0..h {
        sorted[start[y]..start[y + 1]].sort_unstable();
    }
    *spans = sorted;
}

/// A set of a row's columns, a bit each, taken out as runs of neighbouring columns: the union
/// of the spans put in, in the order of their columns, without sorting them.
#[derive(Debug)]
struct ColumnSet {
    words: Vec<u64>,
    /// The words that may hold a column, first..last (empty when first > last).
    first: usize,
    last: usize,
}

impl ColumnSet {
    fn new(columns: usize) -> ColumnSet {
        ColumnSet { words: vec![0; columns.div_ceil(64)], first: usize::MAX, last: 0 }
    }

    /// Adds columns lo..=hi (lo ≤ hi, below the width).
    fn insert(&mut self, lo: usize, hi: usize) {
        let (a, b) = (lo / 64, hi / 64);
        let from = |bit: usize| u64::MAX << (bit % 64);
        let upto = |bit: usize| u64::MAX >> (63 - bit % 64);
        if a == b {
            self.words[a] |= from(lo) & upto(hi);
        } else {
            self.words[a] |= from(lo);
            self.words[a + 1..b].fill(u64::MAX);
            self.words[b] |= upto(hi);
        }
        self.first = self.first.min(a);
        self.last = self.last.max(b);
    }

    /// Calls `f(lo, hi)` for each run of neighbouring columns lo..=hi, lowest first, and
    /// empties the set.
    fn drain_runs(&mut self, mut f: impl FnMut(usize, usize)) {
        let mut start: Option<usize> = None;
        let mut word = self.first;
        while word <= self.last && word < self.words.len() {
            let mut bits = std::mem::take(&mut self.words[word]);
            let base = word * 64;
            let mut at = 0;
            // Runs within the word, each as an end of ones after zeros (or a run that goes on).
            while at < 64 {
                match start {
                    None => {
                        if bits == 0 {
                            break;
                        }
                        let zeros = bits.trailing_zeros() as usize;
                        start = Some(base + at + zeros);
                        bits >>= zeros;
                        at += zeros;
                    }
                    Some(lo) => {
                        let ones = (!bits).trailing_zeros() as usize;
                        at += ones;
                        if at >= 64 {
                            break;
                        }
                        f(lo, base + at - 1);
                        start = None;
                        bits >>= ones;
                    }
                }
            }
            word += 1;
        }
        if let Some(lo) = start {
            f(lo, word * 64 - 1);
        }
        (self.first, self.last) = (usize::MAX, 0);
    }
}

/// Recomputes columns lo..=hi of output row y from the horizontal passes of a layer's channels
/// (and possibly some columns around them: recomputing an unchanged cell gives its bits again,
/// and whole chunks of `LANES` columns keep the sums in registers).
fn vertical_span(used: &[(&[f32], &Kernel)], w: usize, h: usize, y: usize, lo: usize, hi: usize, orow: &mut [f32]) {
    if w < LANES {
        for xx in lo..=hi {
            let mut acc = 0f32;
            for &(rows, k) in used {
                let r = k.radius;
                for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
                    acc += rows[yy * w + xx] * k.taps[yy + r - y];
                }
            }
            orow[xx] = acc;
        }
        return;
    }
    let mut x = lo;
    while x <= hi {
        let x0 = x.min(w - LANES);
        let mut acc = [0f32; LANES];
        for &(rows, k) in used {
            let r = k.radius;
            for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
                let t = k.taps[yy + r - y];
                let src: &[f32; LANES] = rows[yy * w + x0..].first_chunk().unwrap_or(&[0.0; LANES]);
                for (a, &s) in acc.iter_mut().zip(src) {
                    *a += s * t;
                }
            }
        }
        orow[x0..x0 + LANES].copy_from_slice(&acc);
        x = x0 + LANES;
    }
}

/// [`pow2_reciprocal`] in f32.
#[inline]
pub(crate) fn pow2_reciprocal_f32(s: f32) -> Option<f32> {
    let bits = s.to_bits();
    let exp = bits >> 23;
    (bits & ((1u32 << 23) - 1) == 0 && (1..=253).contains(&exp)).then(|| f32::from_bits((254 - exp) << 23))
}

/// Bilinear value and central-difference gradient of a cell field at a world point.
///
/// This is the inner loop of surface placement and of the weight filter's evidence. For cells
/// of a power-of-two side (1 m, 0.5 m, …) it multiplies by 1/S instead of dividing by S, which
/// gives the same bits (the reciprocal is exact, and both round the same exact quotient once).
#[inline]
pub fn sample_field(grid: &GridSpec, field: &[f32], xy: [f64; 2]) -> Option<(f32, [f32; 2])> {
    let [sample] = sample_fields(grid, [field], xy);
    sample
}

/// [`sample_field`] of several fields of the grid at one point, bit for bit, the point's place
/// on the lattice found once for all of them.
pub fn sample_fields<const N: usize>(
    grid: &GridSpec,
    fields: [&[f32]; N],
    xy: [f64; 2],
) -> [Option<(f32, [f32; 2])>; N] {
    let inv = pow2_reciprocal(grid.cell_m);
    let (fu, fv) = corner_coords(grid, inv, xy);
    let (w, h) = (grid.width, grid.height);
    // Signed conversions: the same values as unsigned ones for these in-range coordinates, and
    // single instructions on x86-64 where the unsigned ones are not.
    if !(fu >= 0.0 && fv >= 0.0 && fu < w.saturating_sub(1) as f64 && fv < h.saturating_sub(1) as f64) {
        return [None; N];
    }
    let (x0, y0) = (fu as i64, fv as i64);
    let (tx, ty) = ((fu - x0 as f64) as f32, (fv - y0 as f64) as f32);
    let (x0, y0) = (x0 as usize, y0 as usize);
    let i = y0 * w + x0;
    let scale = GradientScale::new(grid.cell_m, inv);
    // A loop rather than `map` with `?`, whose closure the compiler left out of line.
    let mut out = [None; N];
    for (out, field) in out.iter_mut().zip(fields) {
        let corners = |at: usize| field.get(at..at + 2).and_then(|c| c.first_chunk::<2>());
        if let (Some(&[v00, v10]), Some(&[v01, v11])) = (corners(i), corners(i + w)) {
            let (value, gx, gy) = bilinear([v00, v10, v01, v11], tx, ty, scale);
            *out = Some((value, [gx, gy]));
        }
    }
    out
}

/// A world point in the coordinates of the cell-centre lattice that [`sample_field`]
/// interpolates on: the cell coordinates less half a cell. `inv` is the exact reciprocal of the
/// cell side when it has one.
#[inline(always)]
fn corner_coords(grid: &GridSpec, inv: Option<f64>, [x, y]: [f64; 2]) -> (f64, f64) {
    (corner_coord(grid.min_x, grid.cell_m, inv, x), corner_coord(grid.min_y, grid.cell_m, inv, y))
}

/// One axis of [`corner_coords`]: a coordinate `c` along an axis whose cells start at `min`.
#[inline(always)]
fn corner_coord(min: f64, cell_m: f64, inv: Option<f64>, c: f64) -> f64 {
    let cells = match inv {
        Some(inv) => (c - min) * inv,
        None => (c - min) / cell_m,
    };
    cells - 0.5
}

/// How a difference of cell values becomes a slope: divided by the cell side, or multiplied by
/// its reciprocal where that is exact (the same bits).
#[derive(Clone, Copy)]
enum GradientScale {
    Divide(f32),
    Multiply(f32),
}

impl GradientScale {
    #[inline(always)]
    fn new(cell_m: f64, inv: Option<f64>) -> GradientScale {
        let s = cell_m as f32;
        match pow2_reciprocal_f32(s) {
            Some(r) if inv.is_some() => GradientScale::Multiply(r),
            _ => GradientScale::Divide(s),
        }
    }
}

/// The bilinear value of four cell values `[v00, v10, v01, v11]` at (tx, ty) between them, and
/// the gradient of that interpolation: the arithmetic of [`sample_field`] and
/// [`sample_field_lanes`].
#[inline(always)]
fn bilinear(corners: [f32; 4], tx: f32, ty: f32, scale: GradientScale) -> (f32, f32, f32) {
    let (value, dx, dy) = bilinear_differences(corners, tx, ty);
    match scale {
        GradientScale::Multiply(r) => (value, dx * r, dy * r),
        GradientScale::Divide(s) => (value, dx / s, dy / s),
    }
}

/// [`bilinear`] before the gradient's scale: the value and the differences across a cell.
#[inline(always)]
fn bilinear_differences([v00, v10, v01, v11]: [f32; 4], tx: f32, ty: f32) -> (f32, f32, f32) {
    let value = v00 * (1.0 - tx) * (1.0 - ty) + v10 * tx * (1.0 - ty) + v01 * (1.0 - tx) * ty + v11 * tx * ty;
    let (dx, dy) = ((v10 - v00) * (1.0 - ty) + (v11 - v01) * ty, (v01 - v00) * (1.0 - tx) + (v11 - v10) * tx);
    (value, dx, dy)
}

/// ⌊u⌋ as an integer and as a float, for 0 ≤ u < 2⁵¹, without a conversion instruction: adding
/// 2⁵² rounds u to an integer in the low bits of the sum, one less when that rounded up. (Rust's
/// `as` conversions saturate, which costs a comparison and two selects each.) For other u the
/// values mean nothing; callers use them only for points inside the grid.
#[inline(always)]
fn floor_of_nonnegative(u: f64) -> (u64, f64) {
    const SHIFT: f64 = 4_503_599_627_370_496.0; // 2⁵²
    let sum = u + SHIFT;
    let nearest = sum - SHIFT;
    let up = nearest > u;
    (sum.to_bits().wrapping_sub(SHIFT.to_bits()).wrapping_sub(up as u64), nearest - up as u64 as f64)
}

/// [`sample_field`] of `CHUNK` points at once (`xs`, `ys`): M − α into `m` and ∇M into `gx`,
/// `gy` for the points inside, and which those are; the lanes of the others are left as they
/// were. The same operations lane by lane, bit for bit the scalar function of each point.
pub fn sample_field_lanes(
    grid: &GridSpec,
    field: &[f32],
    (xs, ys): (&[f64; CHUNK], &[f64; CHUNK]),
    m: &mut [f32; CHUNK],
    gx: &mut [f32; CHUNK],
    gy: &mut [f32; CHUNK],
) -> [bool; CHUNK] {
    let lattice = FieldLattice::new(grid, field);
    lattice.sample(field, (&lattice.axis(0, xs), &lattice.axis(1, ys)), m, gx, gy)
}

/// The lattice of cell centres that [`sample_field`] interpolates on, for [`CHUNK`] points at a
/// time, with each point's coordinate along each axis taken apart from the lookup: a point's x
/// part depends on its x alone, so a caller that looks up many points sharing their x (the
/// placement search, which moves a scan along each axis in turn) computes that part once for
/// all of them. [`sample_field_lanes`] is its two parts and one lookup.
#[derive(Clone, Copy, Debug)]
pub struct FieldLattice {
    grid: GridSpec,
    inv: Option<f64>,
    /// The largest lattice coordinate a point may have along each axis, exclusive.
    last: [f64; 2],
    /// The index stride of each axis.
    stride: [usize; 2],
    /// Whether the field holds the whole grid of at least two cells each way; otherwise every
    /// point is looked up by [`sample_field`] itself.
    lanes: bool,
}

/// One axis of [`CHUNK`] points on a [`FieldLattice`] (see [`FieldLattice::axis`]).
#[derive(Clone, Copy, Debug)]
pub struct AxisLanes {
    /// The points' coordinates in metres.
    coord: [f64; CHUNK],
    /// The lower corner's part of the cell index: its column, or its row times the width; 0 for
    /// a point off the lattice along this axis.
    at: [usize; CHUNK],
    /// How far past that corner the point lies, in cells.
    t: [f32; CHUNK],
    inside: [bool; CHUNK],
}

impl FieldLattice {
    pub fn new(grid: &GridSpec, field: &[f32]) -> FieldLattice {
        let (w, h) = (grid.width, grid.height);
        FieldLattice {
            grid: *grid,
            inv: pow2_reciprocal(grid.cell_m),
            last: [w.saturating_sub(1) as f64, h.saturating_sub(1) as f64],
            stride: [1, w],
            lanes: w >= 2 && h >= 2 && field.len() >= grid.len(),
        }
    }

    /// Axis 0 (x) or 1 (y) of the points whose coordinates along it are `coords`.
    #[inline(always)]
    pub fn axis(&self, axis: usize, coords: &[f64; CHUNK]) -> AxisLanes {
        let min = if axis == 0 { self.grid.min_x } else { self.grid.min_y };
        // One step per loop, the lookups apart: so the compiler keeps the arithmetic in vector
        // registers.
        let u = coords.map(|c| corner_coord(min, self.grid.cell_m, self.inv, c));
        let mut out = AxisLanes { coord: *coords, at: [0; CHUNK], t: [0.0; CHUNK], inside: [false; CHUNK] };
        for (inside, &u) in out.inside.iter_mut().zip(&u) {
            // `&`, not `&&`: side by side rather than a branch after each.
            *inside = (u >= 0.0) & (u < self.last[axis]);
        }
        for (i, &u) in u.iter().enumerate() {
            let (c0, f0) = floor_of_nonnegative(u);
            out.t[i] = (u - f0) as f32;
            // Inside, the corner is at most the second-to-last cell, so both corners along this
            // axis are in the field.
            out.at[i] = if out.inside[i] { c0 as usize * self.stride[axis] } else { 0 };
        }
        out
    }

    /// The sum, in f64, of `bounds` (a value per cell, indexed as the field is) at the lower
    /// corner of each point of these two axes that is inside: of the cell whose four corners
    /// [`FieldLattice::sample`] interpolates. NaN when the lattice looks points up one by one
    /// instead, or `bounds` does not cover the grid: then it bounds nothing.
    #[inline(always)]
    pub fn corner_sum(&self, bounds: &[f32], (x, y): (&AxisLanes, &AxisLanes)) -> f64 {
        if !self.lanes || bounds.len() < self.grid.len() {
            return f64::NAN;
        }
        let mut sum = 0.0;
        for i in 0..CHUNK {
            // A lane outside has corner 0 (see `sample`), a cell of the grid like any other.
            let b = bounds[x.at[i] + y.at[i]];
            sum += if x.inside[i] & y.inside[i] { b as f64 } else { 0.0 };
        }
        sum
    }

    /// M − α into `m` and ∇M into `gx`, `gy` for the points of these two axes that are inside,
    /// and which those are; the lanes of the others are left as they were. Bit for bit
    /// [`sample_field`] of each point.
    pub fn sample(
        &self,
        field: &[f32],
        (x, y): (&AxisLanes, &AxisLanes),
        m: &mut [f32; CHUNK],
        gx: &mut [f32; CHUNK],
        gy: &mut [f32; CHUNK],
    ) -> [bool; CHUNK] {
        if !self.lanes {
            let mut inside = [false; CHUNK];
            for i in 0..CHUNK {
                if let Some((v, g)) = sample_field(&self.grid, field, [x.coord[i], y.coord[i]]) {
                    (m[i], gx[i], gy[i], inside[i]) = (v, g[0], g[1], true);
                }
            }
            return inside;
        }
        let w = self.grid.width;
        let (mut inside, mut at) = ([false; CHUNK], [0usize; CHUNK]);
        for i in 0..CHUNK {
            inside[i] = x.inside[i] & y.inside[i];
            // A point inside along both axes has its lower corner at most at the second-to-last
            // column and row; one outside along an axis has 0 there instead, column 0 or row 0,
            // which has the same room (the field holds at least two rows and two columns).
            at[i] = x.at[i] + y.at[i];
        }
        let mut corners = [[0f32; CHUNK]; 4];
        for i in 0..CHUNK {
            // The four corners in one slice: one bounds check, not four.
            let q = &field[at[i]..at[i] + w + 2];
            [corners[0][i], corners[1][i], corners[2][i], corners[3][i]] = [q[0], q[1], q[w], q[w + 1]];
        }
        let [v00, v10, v01, v11] = corners;
        // Every lane is interpolated (a lane outside holds cell 0's corners) and kept where
        // inside: no branch per lane, and the gradient's scale chosen once for all of them.
        let (mut value, mut dx, mut dy) = ([0f32; CHUNK], [0f32; CHUNK], [0f32; CHUNK]);
        for i in 0..CHUNK {
            (value[i], dx[i], dy[i]) = bilinear_differences([v00[i], v10[i], v01[i], v11[i]], x.t[i], y.t[i]);
        }
        match GradientScale::new(self.grid.cell_m, self.inv) {
            GradientScale::Multiply(r) => {
                for i in 0..CHUNK {
                    (dx[i], dy[i]) = (dx[i] * r, dy[i] * r);
                }
            }
            GradientScale::Divide(s) => {
                for i in 0..CHUNK {
                    (dx[i], dy[i]) = (dx[i] / s, dy[i] / s);
                }
            }
        }
        for i in 0..CHUNK {
            (m[i], gx[i], gy[i]) = if inside[i] { (value[i], dx[i], dy[i]) } else { (m[i], gx[i], gy[i]) };
        }
        inside
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_column_set_gives_the_union_of_its_spans_as_runs() {
        // Rows narrower than a word, of one word exactly, and of several; spans within a word,
        // across words and to either edge, touching and overlapping, and none.
        let mut rng = crate::rng::Rng::new(11);
        for case in 0..3000 {
            let w = [1, 63, 64, 65, 128, 130, 300][case % 7];
            let mut set = ColumnSet::new(w);
            // The set is reused, as rows reuse it.
            for _ in 0..3 {
                let mut want = vec![false; w];
                for _ in 0..rng.below(12) {
                    let (a, b) = (rng.below(w), if rng.chance(0.5) { rng.below(w) } else { w - 1 });
                    let (lo, hi) = (a.min(b), a.max(b));
                    set.insert(lo, hi);
                    want[lo..=hi].fill(true);
                }
                let mut runs = Vec::new();
                set.drain_runs(|lo, hi| runs.push((lo, hi)));
                let mut expected = Vec::new();
                let mut x = 0;
                while x < w {
                    if want[x] {
                        let lo = x;
                        while x + 1 < w && want[x + 1] {
                            x += 1;
                        }
                        expected.push((lo, x));
                    }
                    x += 1;
                }
                assert_eq!(runs, expected, "case {case}, width {w}");
            }
        }
    }

    #[test]
    fn kernels_wider_than_the_engine_builds_are_refused_by_name() {
        // At 1 m cells 3σ may reach 1000 cells: σ up to 333.3 m outdoors, and indoors, where the
        // widest bin's kernel is 4σ, PDR's σ up to 83.3 m.
        assert_eq!(KernelBank::check(333.0, 83.0, 1.0), Ok(()));
        assert_eq!(KernelBank::check(1.7, 0.2, 0.5), Ok(()));
        let e = KernelBank::check(4294967296.0, 0.2, 1.0).unwrap_err();
        assert_eq!((e.key, e.sigma_m), ("gps_sigma_m", 4294967296.0));
        assert!((e.max_m - 1000.0 / 3.0).abs() < 1e-9, "{e}");
        let e = KernelBank::check(1.7, 84.0, 1.0).unwrap_err();
        assert_eq!(e.key, "pdr_sigma_m");
        assert!((e.max_m - 1000.0 / 12.0).abs() < 1e-9, "{e}");
        assert_eq!(
            e.to_string(),
            "\"pdr_sigma_m\" is 84: at 1 m cells it may be at most 83.3 m, or its kernel (the widest \
             indoor bin's, 4σ) reaches more than 1000 cells"
        );
        // Smaller cells, a smaller bound; and the widest kernel that passes is built.
        assert!(KernelBank::check(40.0, 0.2, 0.1).is_err());
        let bank = KernelBank::new(333.0, 83.0, 1.0, true);
        assert!(bank.outdoor.radius <= 1000 && bank.indoor.iter().all(|k| k.radius <= 1000));
    }

    #[test]
    fn deltas_merge_duplicates_and_impulses_track_totals_and_support() {
        let mut b = DeltaBuilder::new();
        b.add(Channel::Layer(Layer::Po, 0), 5, UNIT);
        b.add(Channel::Layer(Layer::Po, 0), 2, UNIT);
        b.add(Channel::Layer(Layer::Po, 0), 5, 10);
        b.add(Channel::Layer(Layer::InPm, 1), 5, UNIT);
        let d = b.finish();
        assert_eq!(d.channel(0).collect::<Vec<_>>(), [(2, UNIT), (5, UNIT + 10)]);
        assert_eq!(d.channel(Channel::Layer(Layer::InPm, 1).index()).collect::<Vec<_>>(), [(5, UNIT)]);
        assert_eq!(d.len(), 3);
        let mut imp = Impulses::new(10);
        imp.apply(&d);
        imp.apply(&d);
        assert_eq!(imp.totals[0], 2 * (2 * UNIT as u64 + 10));
        assert_eq!((imp.support_outdoor, imp.support_indoor), (2, 1));
        for i in 0..N_CHANNELS {
            assert_eq!(Channel::from_index(i).index(), i);
        }
    }

    #[test]
    fn spans_sort_by_row_then_column_as_a_full_sort_does() {
        let mut rng = crate::rng::Rng::new(12);
        for case in 0..500 {
            let h = 1 + case % 40;
            let mut spans: Vec<(usize, usize, usize)> =
                (0..rng.below(300)).map(|_| (rng.below(h), rng.below(50), rng.below(50))).collect();
            let mut want = spans.clone();
            want.sort_unstable();
            sort_spans(&mut spans, h);
            assert_eq!(spans, want, "case {case}");
        }
    }

    #[test]
    fn the_cache_equals_a_full_convolution_bit_for_bit_after_every_refresh() {
        // Grids narrower than a register chunk, exactly one, and wide; 1 m and 0.5 m cells (the
        // indoor kernels then span one to five cells); clusters of labels in every channel,
        // at the edges too, with p(d)-like amounts.
        let mut rng = crate::rng::Rng::new(11);
        for (width, height, cell_m) in [(53, 41, 1.0), (7, 30, 1.0), (16, 9, 0.5), (90, 12, 0.5)] {
            let grid = GridSpec { min_x: 0.0, min_y: 0.0, cell_m, width, height };
            let kernels = KernelBank::new(3f64.sqrt(), 0.3, cell_m, true);
            let mut imp = Impulses::new(grid.len());
            let mut cache = LayerCache::new(grid);
            // The windows since the last refresh: one to four at a time.
            let mut pending = Vec::new();
            for window in 0..60 {
                let mut b = DeltaBuilder::new();
                let (cx, cy) = (rng.below(width), rng.below(height));
                for _ in 0..rng.below(60) {
                    let x = (cx + rng.below(9)).saturating_sub(4).min(width - 1);
                    let y = (cy + rng.below(9)).saturating_sub(4).min(height - 1);
                    let c = Channel::from_index(rng.below(4 + 2 * INDOOR_BINS));
                    b.add(c, y * width + x, 1 + rng.below(2 * UNIT as usize) as u32);
                }
                let d = b.finish();
                imp.apply(&d);
                pending.push(d);
                if pending.len() < 4 && rng.below(2) == 0 {
                    continue;
                }
                cache.apply(&imp, &pending, &kernels);
                pending.clear();
                let full = LayerSet::from_impulses(grid, &imp, &kernels);
                for l in 0..6 {
                    let same = full.h[l].iter().zip(&cache.layers().h[l]).all(|(a, b)| a.to_bits() == b.to_bits());
                    assert!(same, "{width} × {height} at {cell_m} m, window {window}, layer {l}");
                }
            }
        }
    }

    /// Bilinear sampling as first written (dividing by S, unsigned indices).
    fn plain_sample(grid: &GridSpec, field: &[f32], xy: [f64; 2]) -> Option<(f32, [f32; 2])> {
        let [u, v] = grid.cell_from_world(xy);
        let (fu, fv) = (u - 0.5, v - 0.5);
        if !(fu >= 0.0 && fv >= 0.0) {
            return None;
        }
        let (x0, y0) = (fu as usize, fv as usize);
        let (w, h) = (grid.width, grid.height);
        if x0 + 1 >= w || y0 + 1 >= h {
            return None;
        }
        let (tx, ty) = ((fu - x0 as f64) as f32, (fv - y0 as f64) as f32);
        let at = |x: usize, y: usize| field[y * w + x];
        let (v00, v10, v01, v11) = (at(x0, y0), at(x0 + 1, y0), at(x0, y0 + 1), at(x0 + 1, y0 + 1));
        let value = v00 * (1.0 - tx) * (1.0 - ty) + v10 * tx * (1.0 - ty) + v01 * (1.0 - tx) * ty + v11 * tx * ty;
        let s = grid.cell_m as f32;
        let gx = ((v10 - v00) * (1.0 - ty) + (v11 - v01) * ty) / s;
        let gy = ((v01 - v00) * (1.0 - tx) + (v11 - v10) * tx) / s;
        Some((value, [gx, gy]))
    }

    #[test]
    fn sampling_is_bit_for_bit_the_plain_bilinear_one() {
        let mut rng = crate::rng::Rng::new(4);
        for cell_m in [1.0, 0.5, 0.25, 0.3] {
            let grid = GridSpec { min_x: -12.3, min_y: 4.56, cell_m, width: 31, height: 17 };
            let field: Vec<f32> = (0..grid.len()).map(|_| rng.range(-5.0, 5.0) as f32).collect();
            let b = grid.bounds();
            for _ in 0..20_000 {
                let xy = [rng.range(b.min_x - 1.0, b.max_x + 1.0), rng.range(b.min_y - 1.0, b.max_y + 1.0)];
                let bits = |s: Option<(f32, [f32; 2])>| s.map(|(v, g)| (v.to_bits(), g[0].to_bits(), g[1].to_bits()));
                assert_eq!(
                    bits(sample_field(&grid, &field, xy)),
                    bits(plain_sample(&grid, &field, xy)),
                    "{xy:?} at {cell_m} m"
                );
            }
        }
    }

    #[test]
    fn power_of_two_reciprocals_are_exact() {
        for e in -20..=20 {
            let s = 2f64.powi(e);
            assert_eq!(pow2_reciprocal(s), Some(1.0 / s));
            assert_eq!(pow2_reciprocal_f32(s as f32), Some(1.0 / s as f32));
        }
        for s in [0.3, 1.5, 0.0, -1.0, f64::INFINITY, f64::NAN, f64::MIN_POSITIVE / 4.0] {
            assert_eq!(pow2_reciprocal(s), None);
            assert_eq!(pow2_reciprocal_f32(s as f32), None);
        }
    }

    #[test]
    fn packed_deltas_give_back_every_entry() {
        // Large and small gaps, amounts of one label, of p(d) and of many merged labels, the
        // first and the last cell of a 16M-cell grid.
        let mut rng = crate::rng::Rng::new(6);
        let mut b = DeltaBuilder::new();
        let mut want: Vec<Vec<(u32, u32)>> = vec![Vec::new(); N_CHANNELS];
        for (c, want) in want.iter_mut().enumerate() {
            let mut cells: Vec<u32> = (0..rng.below(300)).map(|_| rng.below(1 << 24) as u32).collect();
            cells.extend([0, (1 << 24) - 1, 7, 8, 9]);
            cells.sort_unstable();
            cells.dedup();
            for cell in cells {
                let amount = match rng.below(3) {
                    0 => UNIT,
                    1 => 1 + rng.below(UNIT as usize) as u32,
                    _ => UNIT * (2 + rng.below(40) as u32),
                };
                b.add(Channel::from_index(c), cell as usize, amount);
                want.push((cell, amount));
            }
        }
        let d = b.finish();
        for (c, w) in want.iter().enumerate() {
            assert_eq!(&d.channel(c).collect::<Vec<_>>(), w, "channel {c}");
        }
        assert_eq!(d.len(), want.iter().map(Vec::len).sum::<usize>());
    }

    #[test]
    fn entries_in_any_order_come_out_by_cell_with_each_cells_amounts_summed() {
        let mut rng = crate::rng::Rng::new(8);
        for (count, cells) in
            [(0, 10), (5, 10), (63, 1 << 8), (64, 1 << 8), (1000, 300), (5000, 1 << 16), (5000, 1 << 30)]
        {
            let mut b = DeltaBuilder::new();
            let mut want = std::collections::BTreeMap::<u32, u32>::new();
            for _ in 0..count {
                let (cell, amount) = (rng.below(cells) as u32, 1 + rng.below(2 * UNIT as usize) as u32);
                b.add(Channel::Layer(Layer::Pm, 0), cell as usize, amount);
                *want.entry(cell).or_default() += amount;
            }
            let got: Vec<(u32, u32)> = b.finish().channel(Channel::Layer(Layer::Pm, 0).index()).collect();
            assert_eq!(got, want.into_iter().collect::<Vec<_>>(), "{count} entries over {cells} cells");
        }
    }

    #[test]
    fn sampling_a_linear_field_gives_its_value_and_slope() {
        let grid = GridSpec { min_x: 0.0, min_y: 0.0, cell_m: 2.0, width: 8, height: 8 };
        // f = 3·x_world + 1·y_world at cell centres.
        let field: Vec<f32> = (0..64)
            .map(|i| {
                let c = grid.world_from_cell(i % 8, i / 8);
                (3.0 * c[0] + c[1]) as f32
            })
            .collect();
        let (v, g) = sample_field(&grid, &field, [5.3, 7.1]).unwrap();
        assert!((v - (3.0 * 5.3 + 7.1)).abs() < 1e-4);
        assert!((g[0] - 3.0).abs() < 1e-5 && (g[1] - 1.0).abs() < 1e-5);
        assert!(sample_field(&grid, &field, [0.5, 5.0]).is_none());
    }

    #[test]
    fn sampling_points_side_by_side_gives_the_bits_of_one_at_a_time() {
        // Cells of a power-of-two side and not, points inside, on the edges, outside, NaN, and
        // a field shorter than its grid.
        let mut rng = crate::rng::Rng::new(5);
        for (cell_m, short) in [(1.0, false), (0.5, false), (0.7, false), (1.0, true)] {
            let grid = GridSpec { min_x: -3.25, min_y: 10.5, cell_m, width: 23, height: 17 };
            let len = if short { grid.len() - 5 } else { grid.len() };
            let field: Vec<f32> = (0..len).map(|_| rng.range(-4.0, 4.0) as f32).collect();
            let (w, h) = (grid.width as f64 * cell_m, grid.height as f64 * cell_m);
            for round in 0..400 {
                let mut pts = [[0f64; 2]; CHUNK];
                for p in &mut pts {
                    *p = [grid.min_x + rng.range(-0.1, 1.1) * w, grid.min_y + rng.range(-0.1, 1.1) * h];
                }
                if round % 7 == 0 {
                    pts[1] = [f64::NAN, grid.min_y + 1.0];
                    pts[2] = [grid.min_x + 0.5 * cell_m, grid.min_y + (grid.height as f64 - 1.5) * cell_m];
                }
                let (xs, ys) = (pts.map(|p| p[0]), pts.map(|p| p[1]));
                let (mut m, mut gx, mut gy) = ([9.0f32; CHUNK], [9.0f32; CHUNK], [9.0f32; CHUNK]);
                let inside = sample_field_lanes(&grid, &field, (&xs, &ys), &mut m, &mut gx, &mut gy);
                for i in 0..CHUNK {
                    let lane = inside[i].then(|| [m[i], gx[i], gy[i]].map(f32::to_bits));
                    let one = sample_field(&grid, &field, pts[i]).map(|(v, g)| [v, g[0], g[1]].map(f32::to_bits));
                    assert_eq!(lane, one, "cell {cell_m}, point {:?}", pts[i]);
                    if !inside[i] {
                        assert_eq!([m[i], gx[i], gy[i]], [9.0; 3], "an outside lane is left as it was");
                    }
                }
            }
        }
    }
}
