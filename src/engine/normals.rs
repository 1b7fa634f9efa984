//! Normal vectors of LRS logs and of the obstacle map (Section IV-C, Fig. 7), and the
//! agreement between them that both the weight filter and surface anti-aliasing score.
//!
//! Scan normals come "in a usual way by estimating the surface from adjacent scanned points":
//! the tangent through the two neighbouring hits, turned to face the scanner, skipping
//! neighbours across a depth jump. Map normals are −∇M (pointing out of obstacles), with a
//! magnitude that is larger where M is close to α; we use φ(d) = exp(−d²/2d₀²) of the distance
//! d = (M − α)/|∇M| to the boundary M = α (the decreasing function of |M − α| of the paper,
//! measured in metres so it does not depend on the scale of the weights), times the unit
//! gradient. The agreement of one hit is then φ(d)·cos(angle between the normals) ∈ [−1, 1].

use super::layers::pow2_reciprocal_f32;
use super::likelihood::{Beam, BeamTable, LrsParams, Turn};
use crate::drill::Scan;

/// A scanned surface point with its normal, relative to the scanner position (drill axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitNormal {
    pub rel: [f64; 2],
    pub normal: [f64; 2],
}

/// Whether a hit at range `r` and its neighbours' at `ra` and `rb` lie on one surface: no depth
/// jump over 0.2 m + 5 % of the range between them.
pub fn on_one_surface(r: f64, ra: f64, rb: f64) -> bool {
    let jump = 0.2 + 0.05 * r;
    (ra - r).abs() <= jump && (rb - r).abs() <= jump
}

/// The normals of a scan's hits, at most `max_count` of them spread evenly over the scan:
/// [`NormalCandidates::normals`] of the scan's [`NormalCandidates`].
pub fn scan_normals(scan: &Scan, yaw_rad: f64, lrs: &LrsParams, max_count: usize) -> Vec<HitNormal> {
    NormalCandidates::new(scan, lrs).normals(BeamTable::default().relative(scan), yaw_rad, max_count)
}

/// The beams of a scan that give a normal, found from its ranges once, for callers that take
/// normals of one scan more than once (the weight filter and the placement search of a window
/// both score its middle scans).
///
/// Which beams give a normal depends on the ranges alone (a hit between two hits without a
/// depth jump), except for the test that the two neighbours are distinct points, which holds
/// whenever the beams are far enough apart to resolve (checked from the ranges and the beam
/// step below). Then only the chosen normals and their neighbours need turning to the heading:
/// about 120 beams of a 1081-beam scan instead of all of them. Otherwise every beam is
/// computed, as the definition says; both give the same normals bit for bit.
#[derive(Clone, Debug)]
pub struct NormalCandidates {
    /// The scan's ranges, decoded.
    ranges: Vec<f32>,
    /// (beam, its range, its neighbours' ranges) of the beams with a hit on either side and no
    /// depth jump.
    beams: Vec<(usize, f64, f64, f64)>,
    /// Whether every candidate's neighbours are surely distinct points.
    resolved: bool,
}

impl NormalCandidates {
    pub fn new(scan: &Scan, lrs: &LrsParams) -> NormalCandidates {
        let ranges = scan.ranges_m.to_vec();
        // Beams with a hit on either side and no depth jump, and whether their neighbours are
        // surely distinct: two beam steps apart, |b − a| ≥ 2·min(r_a, r_b)·sin(step), which is
        // at least 1.8·min(r)·step for a step up to 0.75 rad; with min(r)·step ≥ 1e-6 m that is
        // far above the 1e-9 m the definition tests (the points carry rounding of about
        // 1e-15 m).
        let step = scan.angle_step_rad.abs();
        let mut beams = Vec::with_capacity(ranges.len());
        let mut resolved = step.is_finite() && step <= 0.75;
        // Each beam's surface within R_L, classified once as the three beams around a
        // candidate move along the scan.
        let hit = |r: f32| match lrs.classify(r) {
            Beam::Hit(r) => Some(r),
            _ => None,
        };
        let (mut before, mut here) = (None, None);
        for (j, &r) in ranges.iter().enumerate() {
            let next = hit(r);
            if let (Some(ra), Some(r), Some(rb)) = (before, here, next)
                && on_one_surface(r, ra, rb)
            {
                resolved &= ra.min(rb) * step >= 1e-6;
                beams.push((j - 1, r, ra, rb));
            }
            (before, here) = (here, next);
        }
        NormalCandidates { ranges, beams, resolved }
    }

    /// The scan's ranges, as `Scan::ranges_m` holds them packed.
    pub fn ranges(&self) -> &[f32] {
        &self.ranges
    }

    /// The normals of the scan these were found in, turned to heading `yaw_rad`: at most
    /// `max_count` of them spread evenly over the scan. `rel` are the scan's beam directions
    /// relative to the scanner ([`BeamTable::relative`]), turned as the scan labels turn them.
    pub fn normals(&self, rel: &[[f64; 2]], yaw_rad: f64, max_count: usize) -> Vec<HitNormal> {
        let turn = Turn::new(yaw_rad);
        let point = |j: usize, r: f64| {
            let d = turn.apply(*rel.get(j)?);
            Some([r * d[0], r * d[1]])
        };
        let normal = |&(j, r, ra, rb): &(usize, f64, f64, f64)| -> Option<HitNormal> {
            let (p, a, b) = (point(j, r)?, point(j - 1, ra)?, point(j + 1, rb)?);
            let t = [b[0] - a[0], b[1] - a[1]];
            let len = (t[0] * t[0] + t[1] * t[1]).sqrt();
            if len < 1e-9 {
                return None;
            }
            let mut nrm = [-t[1] / len, t[0] / len];
            // Face the scanner, which sits at the origin of `rel`.
            if nrm[0] * p[0] + nrm[1] * p[1] > 0.0 {
                nrm = [-nrm[0], -nrm[1]];
            }
            Some(HitNormal { rel: p, normal: nrm })
        };
        let pick = |count: usize| -> Vec<usize> {
            if count > max_count && max_count > 0 {
                let stride = count as f64 / max_count as f64;
                (0..max_count).map(|i| (i as f64 * stride) as usize).collect()
            } else {
                (0..count).collect()
            }
        };
        if self.resolved {
            pick(self.beams.len()).into_iter().filter_map(|i| normal(&self.beams[i])).collect()
        } else {
            let all: Vec<HitNormal> = self.beams.iter().filter_map(normal).collect();
            pick(all.len()).into_iter().map(|i| all[i]).collect()
        }
    }
}

/// The agreement of a scan normal `n` with the map at a point where M − α = `m` and ∇M = `g`.
pub fn agreement(m: f32, g: [f32; 2], n: [f32; 2], d0_m: f32) -> f32 {
    let gn = (g[0] * g[0] + g[1] * g[1]).sqrt();
    if gn < 1e-6 {
        return 0.0;
    }
    let d = m / gn;
    let phi = expf(-d * d / (2.0 * d0_m * d0_m));
    phi * -(g[0] * n[0] + g[1] * n[1]) / gn
}

/// e^x in f32, bit for bit equal to `libm::expf` (FreeBSD's `e_expf.c`, which libm ports) but
/// inlined: the agreement of a hit is the engine's most frequent transcendental (every candidate
/// pose of every placement and every particle of the weight filter evaluates it), and libm's
/// out-of-line version with its exception-raising side effects cost about 13 ns a call. Outside
/// |x| ∈ (2⁻¹⁴, 87.3), where libm takes its special paths (tiny x, underflow, overflow, NaN),
/// this calls libm itself.
#[inline]
pub fn expf(x: f32) -> f32 {
    const HALF: [f32; 2] = [0.5, -0.5];
    let ln2_hi = f32::from_bits(0x3f31_7200);
    let ln2_lo = f32::from_bits(0x35bf_be8e);
    let inv_ln2 = f32::from_bits(0x3fb8_aa3b);
    let p1 = f32::from_bits(0x3e2a_aa8f); // 0xaaaa8f.0p-26
    let p2 = -f32::from_bits(0x3b35_5215); // -0xb55215.0p-32
    let bits = x.to_bits();
    let hx = bits & 0x7fff_ffff;
    if !(0x3900_0001..0x42ae_ac50).contains(&hx) {
        return libm::expf(x);
    }
    let sign = (bits >> 31) as usize;
    // Argument reduction x = k·ln 2 + r, |r| ≤ ln 2 / 2, exactly as libm does it.
    let (k, hi, lo, r) = if hx > 0x3eb1_7218 {
        let k = if hx > 0x3f85_1592 { (inv_ln2 * x + HALF[sign]) as i32 } else { 1 - 2 * sign as i32 };
        let kf = k as f32;
        let hi = x - kf * ln2_hi;
        let lo = kf * ln2_lo;
        (k, hi, lo, hi - lo)
    } else {
        (0, x, 0.0, x)
    };
    let rr = r * r;
    let c = r - rr * (p1 + rr * p2);
    let y = 1. + (r * c / (2. - c) - lo + hi);
    // |k| ≤ 126 here, so scalbnf(y, k) is one multiplication by 2^k.
    if k == 0 { y } else { y * f32::from_bits(((0x7f + k) as u32) << 23) }
}

/// `CHUNK` hits side by side for [`agreement_lanes`]: M − α and ∇M at each, and its normal.
/// Unused lanes hold a hit whose agreement is cheap to compute and ignored.
#[derive(Clone, Copy, Debug)]
pub struct Lanes {
    pub m: [f32; CHUNK],
    pub gx: [f32; CHUNK],
    pub gy: [f32; CHUNK],
    pub nx: [f32; CHUNK],
    pub ny: [f32; CHUNK],
}

impl Default for Lanes {
    fn default() -> Self {
        Lanes { m: [1.0; CHUNK], gx: [1.0; CHUNK], gy: [0.0; CHUNK], nx: [0.0; CHUNK], ny: [0.0; CHUNK] }
    }
}

/// [`agreement`] of `CHUNK` hits: the same operations lane by lane, so that the square roots,
/// divisions and exponentials run in vector registers. Bit for bit the scalar function of
/// each lane.
#[inline]
pub fn agreement_lanes(l: &Lanes, d0_m: f32) -> [f32; CHUNK] {
    let two_d0_sq = 2.0 * d0_m * d0_m;
    // One operation per loop: so the compiler keeps each in vector registers.
    let gn: [f32; CHUNK] = std::array::from_fn(|i| (l.gx[i] * l.gx[i] + l.gy[i] * l.gy[i]).sqrt());
    let d2: [f32; CHUNK] = std::array::from_fn(|i| {
        let d = l.m[i] / gn[i];
        -d * d
    });
    // Dividing by a power of two is multiplying by its reciprocal, the same bits (both round the
    // same exact quotient once) at a fraction of a division's time; 2·d₀² is one for the
    // default d₀ of 1 m.
    let mut x = match pow2_reciprocal_f32(two_d0_sq) {
        Some(r) => d2.map(|v| v * r),
        None => d2.map(|v| v / two_d0_sq),
    };
    for (x, &gn) in x.iter_mut().zip(&gn) {
        // A flat lane's agreement is 0 whatever its exponential: give it one off libm's
        // special paths, which would send the whole chunk there.
        *x = if gn < 1e-6 { -1.0 } else { *x };
    }
    expf_chunk(&mut x);
    let dot: [f32; CHUNK] = std::array::from_fn(|i| l.gx[i] * l.nx[i] + l.gy[i] * l.ny[i]);
    let mut out = [0f32; CHUNK];
    for i in 0..CHUNK {
        let v = x[i] * -dot[i] / gn[i];
        out[i] = if gn[i] < 1e-6 { 0.0 } else { v };
    }
    out
}

/// Elements the batched functions treat together.
pub const CHUNK: usize = 8;

/// [`expf`] of `CHUNK` elements, in a form the compiler can vectorise: the same operations with
/// the branches of the argument reduction turned into selects, and libm itself for the rare
/// elements outside the fast range. Bit for bit `libm::expf` of each element.
#[inline]
fn expf_chunk(chunk: &mut [f32; CHUNK]) {
    let ln2_hi = f32::from_bits(0x3f31_7200);
    let ln2_lo = f32::from_bits(0x35bf_be8e);
    let inv_ln2 = f32::from_bits(0x3fb8_aa3b);
    let p1 = f32::from_bits(0x3e2a_aa8f);
    let p2 = -f32::from_bits(0x3b35_5215);
    let x = *chunk;
    let mut special = false;
    let mut y = [0f32; CHUNK];
    for i in 0..CHUNK {
        let bits = x[i].to_bits();
        let hx = bits & 0x7fff_ffff;
        let sign = bits >> 31;
        special |= !(0x3900_0001..0x42ae_ac50).contains(&hx);
        let half = f32::from_bits(0x3f00_0000 | (sign << 31));
        let k_big = (inv_ln2 * x[i] + half) as i32;
        let k_mid = 1 - 2 * sign as i32;
        let k = if hx > 0x3f85_1592 {
            k_big
        } else if hx > 0x3eb1_7218 {
            k_mid
        } else {
            0
        };
        let kf = k as f32;
        let hi = x[i] - kf * ln2_hi;
        let lo = kf * ln2_lo;
        let r = hi - lo;
        let rr = r * r;
        let c = r - rr * (p1 + rr * p2);
        let v = 1. + (r * c / (2. - c) - lo + hi);
        y[i] = v * f32::from_bits(((0x7f + k.clamp(-126, 127)) as u32) << 23);
    }
    if special {
        for i in 0..CHUNK {
            let hx = x[i].to_bits() & 0x7fff_ffff;
            if !(0x3900_0001..0x42ae_ac50).contains(&hx) {
                y[i] = libm::expf(x[i]);
            }
        }
    }
    *chunk = y;
}

/// `libm::tanhf` of `CHUNK` elements, bit for bit. Natively in a form the compiler vectorises:
/// the same operations as libm's (FreeBSD's `s_tanhf.c` and `s_expm1f.c`), with the branches of
/// both turned into selects, and libm itself for the rare elements of 2⁻¹²⁶ ≤ |x| < 2⁻²⁴
/// (where expm1f takes its path for tiny arguments). The weight filter evaluates it for every
/// beam verdict and link of a window at every sigma point, where libm's out-of-line calls and
/// unpredictable branches took 4.5 % of the standard drill's time.
#[inline]
pub fn tanhf_chunk(chunk: &mut [f32; CHUNK]) {
    const LN2_HI: f32 = f32::from_bits(0x3f31_7180);
    const LN2_LO: f32 = f32::from_bits(0x3717_f7d1);
    const INV_LN2: f32 = f32::from_bits(0x3fb8_aa3b);
    const Q1: f32 = -3.333_321_2e-2;
    const Q2: f32 = 1.580_717e-3;
    const N: usize = CHUNK;
    // In WebAssembly the compiler leaves most of these steps scalar, every branch's work done
    // for every lane, which is slower there than libm's own branches (2 million values in
    // headless Chromium: 68–92 ms against 48–72 ms; natively 19 ms against 27 ms): the browser
    // calls libm lane by lane.
    if cfg!(target_arch = "wasm32") {
        for v in chunk.iter_mut() {
            *v = libm::tanhf(*v);
        }
        return;
    }
    let x = *chunk;
    // One step per loop, with selects for branches, and no closures to inline first: so that
    // the lanes stay side by side in vector registers.
    let (mut w, mut ax, mut y) = ([0u32; N], [0f32; N], [0f32; N]);
    let mut special = false;
    for i in 0..N {
        w[i] = x[i].to_bits() & 0x7fff_ffff;
        special |= (0x0080_0000..0x3380_0000).contains(&w[i]);
        ax[i] = f32::from_bits(w[i]);
    }
    // tanh: |x| > ln 3 / 2 takes 1 − 2/(t + 2) and |x| > ln(5/3) / 2 takes t/(t + 2), both of
    // t = expm1(2|x|); smaller |x| take −t/(t + 2) of t = expm1(−2|x|).
    for i in 0..N {
        y[i] = if w[i] > 0x3e82_c578 { 2. * ax[i] } else { -2. * ax[i] };
    }
    // expm1(y): y = k·ln 2 + r.
    let mut k = [0i32; N];
    for i in 0..N {
        let hy = y[i].to_bits() & 0x7fff_ffff;
        let negative = y[i] < 0.0;
        let k_big = (INV_LN2 * y[i] + if negative { -0.5 } else { 0.5 }) as i32;
        let k_one = if negative { -1 } else { 1 };
        let k_small = if hy > 0x3eb1_7218 { k_one } else { 0 };
        k[i] = if hy >= 0x3f85_1592 { k_big } else { k_small };
    }
    let (mut r, mut c, mut hfx, mut hxs) = ([0f32; N], [0f32; N], [0f32; N], [0f32; N]);
    for i in 0..N {
        let kf = k[i] as f32;
        let (hi, lo) = (y[i] - kf * LN2_HI, kf * LN2_LO);
        r[i] = hi - lo;
        c[i] = (hi - r[i]) - lo;
        hfx[i] = 0.5 * r[i];
        hxs[i] = r[i] * hfx[i];
    }
    let (mut e0, mut e) = ([0f32; N], [0f32; N]);
    for i in 0..N {
        let r1 = 1. + hxs[i] * (Q1 + hxs[i] * Q2);
        let t = 3. - r1 * hfx[i];
        e0[i] = hxs[i] * ((r1 - t) / (6. - r[i] * t));
        e[i] = r[i] * (e0[i] - c[i]) - c[i] - hxs[i];
    }
    let mut t = [0f32; N];
    for i in 0..N {
        // 2^k and 2^−k for k ≥ 2 (at most 29 for |x| ≤ 10; other lanes are not taken).
        let kc = k[i].clamp(0, 56);
        let twopk = f32::from_bits(((0x7f + kc) << 23) as u32);
        let uf = f32::from_bits(((0x7f - kc) << 23) as u32);
        let (r, e) = (r[i], e[i]);
        let zero = r - (r * e0[i] - hxs[i]);
        let minus_one = 0.5 * (r - e) - 0.5;
        let one = if r < -0.25 { -2. * (e - (r + 0.5)) } else { 1. + 2. * (r - e) };
        let small = (r - e + (1. - uf)) * twopk;
        let big = (r - (e + uf) + 1.) * twopk;
        let more = if k[i] < 23 { small } else { big };
        let plus = if k[i] == 1 { one } else { more };
        let nonzero = if k[i] == -1 { minus_one } else { plus };
        t[i] = if k[i] == 0 { zero } else { nonzero };
    }
    let mut out = [0f32; N];
    for i in 0..N {
        let q = t[i] + 2.;
        let (two_over, t_over, beyond) = (2. / q, t[i] / q, 1. + 0. / ax[i]);
        // Beyond 10 (and for NaN) 1 + 0/|x|, below 2⁻¹²⁶ x itself, as libm gives them.
        let middle = if w[i] > 0x3e82_c578 { t_over } else { -t_over };
        let inner = if w[i] > 0x3f0c_9f54 { 1. - two_over } else { middle };
        let tiny = if w[i] < 0x0080_0000 { ax[i] } else { inner };
        let tt = if w[i] > 0x4120_0000 { beyond } else { tiny };
        out[i] = if x[i].to_bits() >> 31 != 0 { -tt } else { tt };
    }
    if special {
        for i in 0..N {
            if (0x0080_0000..0x3380_0000).contains(&w[i]) {
                out[i] = libm::tanhf(x[i]);
            }
        }
    }
    *chunk = out;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_wall_ahead_gives_normals_facing_the_scanner() {
        // A wall at x = 4 seen by a scanner at the origin facing +x, beams every degree ±45°.
        let n = 91;
        let ranges: Vec<f32> = (0..n).map(|j| (4.0 / ((j as f64 - 45.0).to_radians()).cos()) as f32).collect();
        let scan = Scan {
            t_s: 0.0,
            node: 0,
            yaw_rad: 0.0,
            pitch_rad: 0.0,
            roll_rad: 0.0,
            angle_min_rad: -45f64.to_radians(),
            angle_step_rad: 1f64.to_radians(),
            ranges_m: ranges.into(),
            xy: None,
        };
        let lrs = LrsParams { max_range_m: 10.0, reach_m: 30.0 };
        let normals = scan_normals(&scan, 0.0, &lrs, 1000);
        assert_eq!(normals.len(), n - 2);
        for h in &normals {
            assert!((h.normal[0] + 1.0).abs() < 1e-6 && h.normal[1].abs() < 1e-5, "{h:?}"); // ranges are f32
            assert!((h.rel[0] - 4.0).abs() < 1e-5);
        }
        assert_eq!(scan_normals(&scan, 0.0, &lrs, 10).len(), 10);
    }

    /// The normals as first written (every beam's point computed, its direction relative to
    /// the scanner turned to the heading as the scan labels turn it): what the lazy version
    /// must reproduce bit for bit.
    fn plain_normals(scan: &Scan, yaw_rad: f64, lrs: &LrsParams, max_count: usize) -> Vec<HitNormal> {
        let ranges = scan.ranges_m.to_vec();
        let n = ranges.len();
        let (c, s) = (libm::cos(yaw_rad), libm::sin(yaw_rad));
        let hits: Vec<Option<(f64, [f64; 2])>> = (0..n)
            .map(|j| match lrs.classify(ranges[j]) {
                Beam::Hit(r) => {
                    let a = scan.angle_min_rad + j as f64 * scan.angle_step_rad;
                    let (x, y) = (libm::cos(a), libm::sin(a));
                    Some((r, [r * (c * x - s * y), r * (s * x + c * y)]))
                }
                _ => None,
            })
            .collect();
        let mut out = Vec::new();
        for j in 1..n.saturating_sub(1) {
            let (Some((r, p)), Some((ra, a)), Some((rb, b))) = (hits[j], hits[j - 1], hits[j + 1]) else { continue };
            let jump = 0.2 + 0.05 * r;
            if (ra - r).abs() > jump || (rb - r).abs() > jump {
                continue;
            }
            let t = [b[0] - a[0], b[1] - a[1]];
            let len = (t[0] * t[0] + t[1] * t[1]).sqrt();
            if len < 1e-9 {
                continue;
            }
            let mut nrm = [-t[1] / len, t[0] / len];
            if nrm[0] * p[0] + nrm[1] * p[1] > 0.0 {
                nrm = [-nrm[0], -nrm[1]];
            }
            out.push(HitNormal { rel: p, normal: nrm });
        }
        if out.len() > max_count && max_count > 0 {
            let stride = out.len() as f64 / max_count as f64;
            out = (0..max_count).map(|i| out[(i as f64 * stride) as usize]).collect();
        }
        out
    }

    #[test]
    fn lazy_normals_are_bit_for_bit_the_plain_ones() {
        // Walls with gaps, no-returns, ranges beyond R_L and depth jumps; a zero beam step and
        // vanishing ranges, where the neighbours coincide and every beam must be computed.
        let lrs = LrsParams { max_range_m: 10.0, reach_m: 30.0 };
        let mut rng = crate::rng::Rng::new(8);
        for case in 0..200 {
            let n = [1081, 271, 3, 2, 0][case % 5];
            let ranges: Vec<f32> = (0..n)
                .map(|j| match rng.below(10) {
                    0 => 0.0,
                    1 => rng.range(10.0, 40.0) as f32,
                    2 if case % 7 == 0 => 1e-12,
                    _ => (4.0 + (j / 50) as f64 + 0.01 * rng.gaussian(0.0, 1.0)) as f32,
                })
                .collect();
            let step = if case % 11 == 0 { 0.0 } else { 270f64.to_radians() / n.max(2) as f64 };
            let scan = Scan {
                t_s: 0.0,
                node: 0,
                yaw_rad: 0.0,
                pitch_rad: 0.0,
                roll_rad: 0.0,
                angle_min_rad: -135f64.to_radians(),
                angle_step_rad: step,
                ranges_m: ranges.into(),
                xy: None,
            };
            let yaw = rng.range(-3.2, 3.2);
            for max_count in [40, 48, 5000, 0] {
                assert_eq!(
                    scan_normals(&scan, yaw, &lrs, max_count),
                    plain_normals(&scan, yaw, &lrs, max_count),
                    "case {case}"
                );
            }
        }
    }

    #[test]
    fn expf_is_libm_bit_for_bit() {
        // Every 331st f32 bit pattern of both signs up to |x| = 104 (past libm's underflow
        // threshold) and the boundaries of its argument-reduction branches.
        let mut checked = 0;
        for bits in (0u32..0x42d0_0000).step_by(331).chain([
            0x3900_0000,
            0x3900_0001,
            0x3eb1_7218,
            0x3eb1_7219,
            0x3f85_1592,
            0x3f85_1593,
            0x42ae_ac4f,
            0x42ae_ac50,
        ]) {
            for x in [f32::from_bits(bits), -f32::from_bits(bits)] {
                assert_eq!(expf(x).to_bits(), libm::expf(x).to_bits(), "x = {x:e}");
                checked += 1;
            }
        }
        assert!(checked > 6_000_000);
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 88.8, -200.0, 0.0, -0.0] {
            assert_eq!(expf(x).to_bits(), libm::expf(x).to_bits());
        }
    }

    #[test]
    fn batched_tanhf_is_libm_bit_for_bit() {
        // Every 97th f32 bit pattern of both signs up to |x| = 16 (past libm's |x| > 10 branch),
        // the boundaries of its branches and of expm1f's argument reduction, and the values
        // beyond.
        let mut values: Vec<f32> = (0u32..0x4180_0000).step_by(97).map(f32::from_bits).collect();
        values.extend((0x4180_0000u32..0x7f80_0000).step_by(100_003).map(f32::from_bits));
        let halved = |b: u32| (f32::from_bits(b) / 2.0).to_bits();
        // tanhf's own branches (and the fast range's ends), and expm1f's of 2|x|.
        for b in [
            0x0080_0000u32,
            0x3380_0000,
            0x3e82_c578,
            0x3f0c_9f54,
            0x4120_0000,
            halved(0x3eb1_7218),
            halved(0x3f85_1592),
        ] {
            values.extend((b - 3..=b + 3).map(f32::from_bits));
        }
        values.extend([f32::NAN, f32::INFINITY, 0.0, f32::MIN_POSITIVE, 1e-40, f32::MAX, f32::from_bits(0x7fc0_1234)]);
        let values: Vec<f32> = values.iter().flat_map(|&x| [x, -x]).collect();
        assert!(values.len() > 4_000_000);
        for chunk in values.chunks(CHUNK) {
            let mut lanes = [0.5f32; CHUNK];
            lanes[..chunk.len()].copy_from_slice(chunk);
            let mut out = lanes;
            tanhf_chunk(&mut out);
            for (x, t) in lanes.iter().zip(&out) {
                assert_eq!(t.to_bits(), libm::tanhf(*x).to_bits(), "x = {x:e}");
            }
        }
    }

    #[test]
    fn batched_agreements_equal_the_scalar_ones() {
        let mut rng = crate::rng::Rng::new(2);
        // Lengths that fill whole chunks and leave a part of one, flat gradients among them.
        for k in [1000, 13, 5] {
            let m: Vec<f32> = (0..k).map(|_| rng.range(-40.0, 40.0) as f32).collect();
            let g: Vec<[f32; 2]> =
                (0..k)
                    .map(|i| {
                        if i % 17 == 0 {
                            [0.0, 1e-7]
                        } else {
                            [rng.range(-3.0, 3.0) as f32, rng.range(-3.0, 3.0) as f32]
                        }
                    })
                    .collect();
            let n: Vec<[f32; 2]> = (0..k).map(|_| [rng.range(-1.0, 1.0) as f32, rng.range(-1.0, 1.0) as f32]).collect();
            // A chunk at a time, the last one partly filled, as the callers do; with d₀ whose
            // 2·d₀² is a power of two (1 m, 0.5 m) and not.
            for d0 in [1.5f32, 1.0, 0.5, 0.7] {
                let mut out = Vec::new();
                for base in (0..k).step_by(CHUNK) {
                    let len = (k - base).min(CHUNK);
                    let mut lanes = Lanes::default();
                    for i in 0..len {
                        lanes.m[i] = m[base + i];
                        [lanes.gx[i], lanes.gy[i]] = g[base + i];
                        [lanes.nx[i], lanes.ny[i]] = n[base + i];
                    }
                    out.extend_from_slice(&agreement_lanes(&lanes, d0)[..len]);
                }
                assert_eq!(out.len(), k);
                for i in 0..k {
                    assert_eq!(out[i].to_bits(), agreement(m[i], g[i], n[i], d0).to_bits(), "hit {i} of {k}, d0 {d0}");
                }
            }
        }
    }

    #[test]
    fn agreement_is_one_on_the_boundary_with_matching_normals() {
        // M rises into the obstacle along +x, so −∇M points to −x, like the normal.
        assert!((agreement(0.0, [2.0, 0.0], [-1.0, 0.0], 1.0) - 1.0).abs() < 1e-6);
        assert!((agreement(0.0, [2.0, 0.0], [1.0, 0.0], 1.0) + 1.0).abs() < 1e-6);
        // One metre from the boundary (M − α = 2 with |∇M| = 2) with d0 = 1: e^(−1/2).
        assert!((agreement(2.0, [2.0, 0.0], [-1.0, 0.0], 1.0) - (-0.5f32).exp()).abs() < 1e-6);
        assert_eq!(agreement(1.0, [0.0, 0.0], [1.0, 0.0], 1.0), 0.0);
    }
}
