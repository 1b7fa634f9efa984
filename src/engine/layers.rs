//! The six likelihood layers of Section III-D, stored the way linearity allows.
//!
//! Every layer is a sum of kernel copies, H_l = Σ_b K_b * I_{l,b}, where I_{l,b} counts the
//! labels a cell received (in fixed point: 256 units per label, so the p(d) factor of Eq. 2 is
//! exact to 1/256 and replays are exact integer sums) and K_b is the Eq. 1 kernel of the
//! position error σ_b of those labels. The engine therefore keeps the label counts
//! ([`Impulses`]), adds one sparse [`WindowDelta`] per window, and convolves only when a view or
//! the weight filter needs H ([`LayerSet`]).

use super::grid::GridSpec;
use super::kernel::{Kernel, convolve_add};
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
            for &(cell, amount) in entries {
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
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WindowDelta {
    offsets: [u32; N_CHANNELS + 1],
    entries: Vec<(u32, u32)>,
}

impl WindowDelta {
    pub fn channel(&self, c: usize) -> &[(u32, u32)] {
        &self.entries[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    pub fn heap_bytes(&self) -> usize {
        self.entries.capacity() * 8
    }
}

/// Collects labels into a [`WindowDelta`].
#[derive(Clone, Debug, Default)]
pub struct DeltaBuilder {
    per_channel: Vec<Vec<(u32, u32)>>,
}

impl DeltaBuilder {
    pub fn new() -> DeltaBuilder {
        DeltaBuilder { per_channel: vec![Vec::new(); N_CHANNELS] }
    }

    pub fn add(&mut self, channel: Channel, cell: usize, amount: u32) {
        if amount > 0 {
            self.per_channel[channel.index()].push((cell as u32, amount));
        }
    }

    pub fn finish(&mut self) -> WindowDelta {
        let mut d = WindowDelta::default();
        for (c, v) in self.per_channel.iter_mut().enumerate() {
            v.sort_unstable_by_key(|e| e.0);
            let start = d.entries.len();
            for &(cell, amount) in v.iter() {
                let len = d.entries.len();
                match d.entries.last_mut() {
                    Some(last) if len > start && last.0 == cell => last.1 = last.1.saturating_add(amount),
                    _ => d.entries.push((cell, amount)),
                }
            }
            v.clear();
            d.offsets[c + 1] = d.entries.len() as u32;
        }
        d.entries.shrink_to_fit();
        d
    }
}

/// The kernels of the outdoor layers and of each indoor bin.
#[derive(Clone, Debug, PartialEq)]
pub struct KernelBank {
    pub outdoor: Kernel,
    pub indoor: Vec<Kernel>,
    pub indoor_sigmas_m: Vec<f64>,
}

impl KernelBank {
    /// `spread = false` gives identity kernels (labels stay in their cell).
    pub fn new(gps_sigma_m: f64, pdr_sigma_m: f64, cell_m: f64, spread: bool) -> KernelBank {
        let s = |sigma: f64| if spread { sigma } else { 0.0 };
        let indoor_sigmas_m: Vec<f64> = (0..INDOOR_BINS).map(|b| pdr_sigma_m * (1u32 << b) as f64).collect();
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
            let d = (sigma_m.max(1e-9) / s.max(1e-9)).ln().abs();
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

    /// Value and gradient (per metre) of layer `l` at a world point, bilinear between cell
    /// centres; `None` outside the grid.
    pub fn sample(&self, l: Layer, xy: [f64; 2]) -> Option<(f32, [f32; 2])> {
        sample_field(&self.grid, &self.h[l.index()], xy)
    }
}

/// Bilinear value and central-difference gradient of a cell field at a world point.
pub fn sample_field(grid: &GridSpec, field: &[f32], xy: [f64; 2]) -> Option<(f32, [f32; 2])> {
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
    let v00 = at(x0, y0);
    let v10 = at(x0 + 1, y0);
    let v01 = at(x0, y0 + 1);
    let v11 = at(x0 + 1, y0 + 1);
    let value = v00 * (1.0 - tx) * (1.0 - ty) + v10 * tx * (1.0 - ty) + v01 * (1.0 - tx) * ty + v11 * tx * ty;
    let s = grid.cell_m as f32;
    let gx = ((v10 - v00) * (1.0 - ty) + (v11 - v01) * ty) / s;
    let gy = ((v01 - v00) * (1.0 - tx) + (v11 - v10) * tx) / s;
    Some((value, [gx, gy]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deltas_merge_duplicates_and_impulses_track_totals_and_support() {
        let mut b = DeltaBuilder::new();
        b.add(Channel::Layer(Layer::Po, 0), 5, UNIT);
        b.add(Channel::Layer(Layer::Po, 0), 2, UNIT);
        b.add(Channel::Layer(Layer::Po, 0), 5, 10);
        b.add(Channel::Layer(Layer::InPm, 1), 5, UNIT);
        let d = b.finish();
        assert_eq!(d.channel(0), &[(2, UNIT), (5, UNIT + 10)]);
        assert_eq!(d.channel(Channel::Layer(Layer::InPm, 1).index()), &[(5, UNIT)]);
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
}
