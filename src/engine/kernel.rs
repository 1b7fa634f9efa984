//! The position-error kernel e(Δx, Δy) of Eq. 1 and the convolution that spreads labels with it.
//!
//! Eq. 1 integrates the density f_g of an isotropic 2-D Gaussian position error N(0, σ²) over
//! the cell at offset (Δx, Δy). An isotropic Gaussian factorises, so the integral over a square
//! cell is exactly `e(Δx, Δy) = g(Δx)·g(Δy)` with `g(d) = Φ((d·S + S/2)/σ) − Φ((d·S − S/2)/σ)`.
//! Departure from the paper: the paper updates the cells within distance 3σ (a disc); we keep
//! the square |Δx|, |Δy| ≤ r = ⌈3σ/S⌉ so the kernel stays separable and a layer is two 1-D
//! passes. The square holds the disc, so no mass the paper keeps is dropped; the corners add
//! cells whose weight is at most e^(−9/2) of the centre's.

/// Φ, the standard normal distribution function, through `libm::erf` (bit-identical on every
/// platform, including wasm).
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * (1.0 + libm::erf(x / std::f64::consts::SQRT_2))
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

/// Adds `scale · (K ⊗ K) * input` to `out` (both `width × height`, row-major), treating cells
/// outside the grid as empty. `tmp` is scratch of the same length.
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
    tmp.clear();
    tmp.resize(n, 0.0);
    let r = kernel.radius as isize;
    let taps = &kernel.taps;
    // Horizontal pass: scatter each non-zero cell, which skips the empty parts of a site cheaply.
    for y in 0..height {
        let row = &input[y * width..(y + 1) * width];
        let trow = &mut tmp[y * width..(y + 1) * width];
        for (x, &v) in row.iter().enumerate() {
            if v == 0 {
                continue;
            }
            let v = v as f32 * scale;
            let lo = (x as isize - r).max(0) as usize;
            let hi = ((x as isize + r) as usize).min(width - 1);
            for (xx, t) in trow[lo..=hi].iter_mut().zip(&taps[(lo as isize - x as isize + r) as usize..]) {
                *xx += v * t;
            }
        }
    }
    // Vertical pass: whole rows at a time, so the inner loop runs over contiguous memory.
    for y in 0..height {
        let lo = (y as isize - r).max(0) as usize;
        let hi = ((y as isize + r) as usize).min(height - 1);
        let orow = &mut out[y * width..(y + 1) * width];
        for yy in lo..=hi {
            let t = taps[(yy as isize - y as isize + r) as usize];
            let trow = &tmp[yy * width..(yy + 1) * width];
            for (o, &s) in orow.iter_mut().zip(trow) {
                *o += s * t;
            }
        }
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

    #[test]
    fn zero_sigma_is_the_identity() {
        let k = Kernel::new(0.0, 1.0);
        assert_eq!(k.taps, vec![1.0]);
        assert_eq!(k.mass(), 1.0);
    }
}
