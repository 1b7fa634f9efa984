//! The position-error kernel e(Δx, Δy) of Eq. 1 and the convolution that spreads labels with it.
//!
//! Eq. 1 integrates the density f_g of the position error over the cell at offset (Δx, Δy). The
//! paper gives the error as a distance of N(0, σ_g²) in a uniform direction; we read it as the
//! isotropic 2-D Gaussian of σ per axis (docs/engine.md, "Departures from the paper"). An
//! isotropic Gaussian factorises, so the integral over a square cell is exactly
//! `e(Δx, Δy) = g(Δx)·g(Δy)` with `g(d) = Φ((d·S + S/2)/σ) − Φ((d·S − S/2)/σ)`.
//! Departure from the paper: the paper updates the cells within distance 3σ (a disc); we keep
//! the square |Δx|, |Δy| ≤ r = ⌈3σ/S⌉ so the kernel stays separable and a layer is two 1-D
//! passes. The square holds the disc, so no mass the paper keeps is dropped; the corners add
//! cells whose centres lie beyond 3σ (the density there is at most e^(−9/2) of the centre's;
//! integrated over a cell larger than σ, their share is larger: 0.018 of the centre cell's at
//! σ = 0.4 m in 1 m cells).

/// Φ, the standard normal distribution function, through `libm::erf` (bit-identical on every
/// platform, including wasm).
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * (1.0 + libm::erf(x / std::f64::consts::SQRT_2))
}

/// The widest kernel a drill may ask for: r = ⌈3σ/S⌉ at most this many cells. A position error
/// that spreads every label over a square of more than 2001 cells a side says nothing about any
/// one cell, and far beyond it the taps alone would not fit in memory.
pub const MAX_RADIUS_CELLS: f64 = 1000.0;

/// Whether the kernel of error σ at cell side S stays within [`MAX_RADIUS_CELLS`].
pub fn fits(sigma_m: f64, cell_m: f64) -> bool {
    (3.0 * sigma_m / cell_m).ceil() <= MAX_RADIUS_CELLS
}

/// One separable factor g of Eq. 1: `taps[r + d] = g(d)` for d in −r..=r.
#[derive(Clone, Debug, PartialEq)]
pub struct Kernel {
    pub sigma_m: f64,
    pub cell_m: f64,
    pub radius: usize,
    pub taps: Vec<f32>,
}

impl Kernel {
    /// The Eq. 1 kernel for error σ and cell side S. σ = 0 gives the identity (no spreading),
    /// which the log-odds baseline uses.
    pub fn new(sigma_m: f64, cell_m: f64) -> Kernel {
        if sigma_m.is_nan() || sigma_m <= 0.0 || !sigma_m.is_finite() {
            return Kernel { sigma_m: 0.0, cell_m, radius: 0, taps: vec![1.0] };
        }
        let radius = (3.0 * sigma_m / cell_m).ceil() as usize;
        let taps = (-(radius as i64)..=radius as i64)
            .map(|d| {
                let c = d as f64 * cell_m;
                (normal_cdf((c + cell_m / 2.0) / sigma_m) - normal_cdf((c - cell_m / 2.0) / sigma_m)) as f32
            })
            .collect();
        Kernel { sigma_m, cell_m, radius, taps }
    }

    /// e(Δx, Δy) of Eq. 1.
    pub fn e(&self, dx: i64, dy: i64) -> f64 {
        let r = self.radius as i64;
        if dx.abs() > r || dy.abs() > r {
            return 0.0;
        }
        self.taps[(dx + r) as usize] as f64 * self.taps[(dy + r) as usize] as f64
    }

    /// Σ e over the truncated support: the mass one label spreads.
    pub fn mass(&self) -> f64 {
        let s: f64 = self.taps.iter().map(|&t| t as f64).sum();
        s * s
    }

    /// e(0, 0), the largest value of the kernel.
    pub fn peak(&self) -> f64 {
        self.e(0, 0)
    }
}

/// Output columns accumulated in registers at a time by the passes below.
pub const LANES: usize = 16;

/// Adds `scale · (K ⊗ K) * input` to `out` (both `width × height`, row-major), treating cells
/// outside the grid as empty. `tmp` is scratch that this reuses between calls.
///
/// Every output is the same sum in the same order as the plain two-pass convolution: the
/// horizontal pass adds a row's inputs left to right, the vertical pass adds the horizontal
/// results top to bottom, one channel after another. What this skips are only terms that are
/// exactly zero (rows and columns without labels), and adding +0 to a non-negative sum changes
/// no bit, so the result is bit for bit that of the plain convolution; the speed comes from
/// skipping empty rows and spans and from summing `LANES` neighbouring outputs in registers.
pub fn convolve_add(
    kernel: &Kernel,
    width: usize,
    height: usize,
    input: &[u32],
    scale: f32,
    tmp: &mut Vec<f32>,
    out: &mut [f32],
) {
    let n = width * height;
    debug_assert_eq!(input.len(), n);
    debug_assert_eq!(out.len(), n);
    if n == 0 {
        return;
    }
    let r = kernel.radius;
    let taps = &kernel.taps;
    // Scratch: the horizontal result (n), then one padded row of scaled inputs.
    let padded = width + 2 * r;
    tmp.clear();
    tmp.resize(n + padded, 0.0);
    let (hrows, row_buf) = tmp.split_at_mut(n);
    // Per row, the span of columns the horizontal pass wrote (lo > hi: none).
    let mut spans: Vec<(usize, usize)> = vec![(1, 0); height];
    for y in 0..height {
        let row = &input[y * width..(y + 1) * width];
        let Some(first) = row.iter().position(|&v| v != 0) else { continue };
        let last = row.iter().rposition(|&v| v != 0).unwrap_or(first);
        let (lo, hi) = (first.saturating_sub(r), (last + r).min(width - 1));
        spans[y] = (lo, hi);
        let nonzero = row[first..=last].iter().filter(|&&v| v != 0).count();
        let hrow = &mut hrows[y * width..(y + 1) * width];
        if nonzero * 4 < hi - lo + 1 {
            // Sparse row: scatter each label's taps.
            for (x, &v) in row.iter().enumerate().skip(first).take(last - first + 1) {
                if v == 0 {
                    continue;
                }
                let v = v as f32 * scale;
                let a = x.saturating_sub(r);
                let b = (x + r).min(width - 1);
                for (xx, t) in hrow[a..=b].iter_mut().zip(&taps[a + r - x..]) {
                    *xx += v * t;
                }
            }
        } else {
            // Dense row: gather. Output xx adds inputs x' = xx − r … xx + r left to right, the
            // order the scatter adds them in (tap index 2r … 0).
            row_buf.fill(0.0);
            for (b, &v) in row_buf[r..r + width].iter_mut().zip(row) {
                *b = v as f32 * scale;
            }
            gather_row(&row_buf[..], taps, r, lo, hi, hrow);
        }
    }
    // Vertical pass: output row y adds rows y − r … y + r top to bottom.
    let mut active: Vec<(usize, f32)> = Vec::with_capacity(2 * r + 1);
    for y in 0..height {
        active.clear();
        let (mut lo, mut hi) = (usize::MAX, 0usize);
        for yy in y.saturating_sub(r)..=(y + r).min(height - 1) {
            let (a, b) = spans[yy];
            if a <= b {
                active.push((yy, taps[yy + r - y]));
                lo = lo.min(a);
                hi = hi.max(b);
            }
        }
        if active.is_empty() {
            continue;
        }
        let orow = &mut out[y * width..(y + 1) * width];
        let mut x = lo;
        while x + LANES <= hi + 1 {
            let mut acc: [f32; LANES] = orow[x..x + LANES].try_into().unwrap_or([0.0; LANES]);
            for &(yy, t) in &active {
                let src = &hrows[yy * width + x..yy * width + x + LANES];
                for (a, &s) in acc.iter_mut().zip(src) {
                    *a += s * t;
                }
            }
            orow[x..x + LANES].copy_from_slice(&acc);
            x += LANES;
        }
        for xx in x..=hi {
            let mut acc = orow[xx];
            for &(yy, t) in &active {
                acc += hrows[yy * width + xx] * t;
            }
            orow[xx] = acc;
        }
    }
}

/// Recomputes columns lo..=hi of one row of the horizontal pass from that row's labels (what
/// [`convolve_add`] leaves in its scratch, bit for bit). `buf` is scratch.
pub fn horizontal_span(
    kernel: &Kernel,
    row: &[u32],
    scale: f32,
    lo: usize,
    hi: usize,
    buf: &mut Vec<f32>,
    out: &mut [f32],
) {
    let r = kernel.radius;
    let width = row.len();
    if lo > hi || hi >= width {
        return;
    }
    // Whole chunks of LANES columns where the row is wide enough (recomputing a column that did
    // not change gives its bits again).
    let span = (hi - lo + 1).div_ceil(LANES) * LANES;
    let (lo, hi) = if span <= width {
        let lo = lo.min(width - span);
        (lo, lo + span - 1)
    } else {
        (0, width - 1)
    };
    // buf[i] = scaled input column lo − r + i, zero outside the row.
    let first = lo as isize - r as isize;
    buf.clear();
    buf.resize(hi - lo + 1 + 2 * r, 0.0);
    for (i, b) in buf.iter_mut().enumerate() {
        let x = first + i as isize;
        if x >= 0 && (x as usize) < width {
            let v = row[x as usize];
            if v != 0 {
                *b = v as f32 * scale;
            }
        }
    }
    gather_row(buf, &kernel.taps, r, 0, hi - lo, &mut out[lo..=hi]);
}

/// The gather form of one row of the horizontal pass over columns lo..=hi; `padded` holds the
/// scaled inputs with r zeros on either side.
fn gather_row(padded: &[f32], taps: &[f32], r: usize, lo: usize, hi: usize, out: &mut [f32]) {
    let k = 2 * r + 1;
    let mut x = lo;
    while x + LANES <= hi + 1 {
        let mut acc = [0f32; LANES];
        // Output x + i reads padded[x + i + d] (input column x + i − r + d) with tap 2r − d.
        for d in 0..k {
            let t = taps[k - 1 - d];
            let src = &padded[x + d..x + d + LANES];
            for (a, &s) in acc.iter_mut().zip(src) {
                *a += s * t;
            }
        }
        out[x..x + LANES].copy_from_slice(&acc);
        x += LANES;
    }
    for xx in x..=hi {
        let mut acc = 0f32;
        for d in 0..k {
            acc += padded[xx + d] * taps[k - 1 - d];
        }
        out[xx] = acc;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_sums_to_the_gaussian_mass_of_its_square() {
        let sigma = 3f64.sqrt();
        let k = Kernel::new(sigma, 1.0);
        // r = ceil(3·1.732) = 6 cells; the square [−6.5, 6.5]² holds this mass of N(0, σ²).
        assert_eq!(k.radius, 6);
        let one_d = normal_cdf(6.5 / sigma) - normal_cdf(-6.5 / sigma);
        assert!((k.mass() - one_d * one_d).abs() < 1e-6, "mass {} vs {}", k.mass(), one_d * one_d);
        // And that is at least the mass of the paper's 3σ disc, 1 − e^(−4.5) = 0.98889.
        assert!(k.mass() > 1.0 - (-4.5f64).exp());
    }

    #[test]
    fn kernel_is_symmetric_and_matches_a_numeric_integral() {
        let sigma = 1.3;
        let s = 0.5;
        let k = Kernel::new(sigma, s);
        for dx in -3i64..=3 {
            for dy in -3i64..=3 {
                assert_eq!(k.e(dx, dy), k.e(-dx, dy));
                assert_eq!(k.e(dx, dy), k.e(dy, dx));
                // Midpoint rule with 200 × 200 samples of the 2-D density over the cell.
                let n = 200;
                let h = s / n as f64;
                let mut acc = 0.0;
                for i in 0..n {
                    for j in 0..n {
                        let u = dx as f64 * s - s / 2.0 + (i as f64 + 0.5) * h;
                        let v = dy as f64 * s - s / 2.0 + (j as f64 + 0.5) * h;
                        acc += (-(u * u + v * v) / (2.0 * sigma * sigma)).exp();
                    }
                }
                let numeric = acc * h * h / (2.0 * std::f64::consts::PI * sigma * sigma);
                // f32 taps carry about 7 significant digits.
                assert!((k.e(dx, dy) - numeric).abs() < 1e-6, "({dx},{dy}): {} vs {numeric}", k.e(dx, dy));
            }
        }
    }

    #[test]
    fn convolution_of_an_impulse_is_the_kernel() {
        let k = Kernel::new(1.0, 1.0);
        let (w, h) = (9, 7);
        let mut input = vec![0u32; w * h];
        input[3 * w + 4] = 2;
        let mut out = vec![0f32; w * h];
        let mut tmp = Vec::new();
        convolve_add(&k, w, h, &input, 0.5, &mut tmp, &mut out);
        for y in 0..h {
            for x in 0..w {
                let e = k.e(x as i64 - 4, y as i64 - 3) as f32;
                assert!((out[y * w + x] - e).abs() < 1e-6);
            }
        }
    }

    /// The plain two-pass convolution, term by term: what `convolve_add` must equal bit for bit.
    fn plain(kernel: &Kernel, w: usize, h: usize, input: &[u32], scale: f32, out: &mut [f32]) {
        let r = kernel.radius as isize;
        let mut tmp = vec![0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let v = input[y * w + x];
                if v == 0 {
                    continue;
                }
                let v = v as f32 * scale;
                for xx in (x as isize - r).max(0)..=(x as isize + r).min(w as isize - 1) {
                    tmp[y * w + xx as usize] += v * kernel.taps[(xx - x as isize + r) as usize];
                }
            }
        }
        for y in 0..h {
            for yy in (y as isize - r).max(0)..=(y as isize + r).min(h as isize - 1) {
                let t = kernel.taps[(yy - y as isize + r) as usize];
                for x in 0..w {
                    out[y * w + x] += tmp[yy as usize * w + x] * t;
                }
            }
        }
    }

    #[test]
    fn convolution_is_bit_for_bit_the_plain_two_pass_sum() {
        // Sparse and dense rows, empty rows, labels at the edges, a grid narrower than the
        // kernel, and two channels added into one output.
        let mut rng = crate::rng::Rng::new(3);
        for (w, h, sigma, density) in [(40, 30, 1.732, 0.05), (37, 23, 1.732, 0.7), (5, 9, 2.0, 0.5), (64, 3, 0.8, 1.0)]
        {
            let k = Kernel::new(sigma, 1.0);
            let mut tmp = Vec::new();
            let (mut fast, mut slow) = (vec![0f32; w * h], vec![0f32; w * h]);
            for _ in 0..2 {
                let input: Vec<u32> = (0..w * h)
                    .map(|i| if i / w % 4 == 1 || !rng.chance(density) { 0 } else { 1 + rng.below(5000) as u32 })
                    .collect();
                convolve_add(&k, w, h, &input, 1.0 / 256.0, &mut tmp, &mut fast);
                plain(&k, w, h, &input, 1.0 / 256.0, &mut slow);
            }
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&fast), bits(&slow), "{w} × {h}, σ {sigma}, density {density}");
        }
    }

    #[test]
    fn zero_sigma_is_the_identity() {
        let k = Kernel::new(0.0, 1.0);
        assert_eq!(k.taps, vec![1.0]);
        assert_eq!(k.mass(), 1.0);
    }
}
