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

use super::likelihood::{Beam, LrsParams};
use crate::drill::Scan;

/// A scanned surface point with its normal, relative to the scanner position (drill axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitNormal {
    pub rel: [f64; 2],
    pub normal: [f64; 2],
}

/// The normals of a scan's hits, at most `max_count` of them spread evenly over the scan.
pub fn scan_normals(scan: &Scan, yaw_rad: f64, lrs: &LrsParams, max_count: usize) -> Vec<HitNormal> {
    let n = scan.ranges_m.len();
    let hits: Vec<Option<(f64, [f64; 2])>> = (0..n)
        .map(|j| match lrs.classify(scan.ranges_m[j]) {
            Beam::Hit(r) => {
                let a = yaw_rad + scan.angle_min_rad + j as f64 * scan.angle_step_rad;
                Some((r, [r * libm::cos(a), r * libm::sin(a)]))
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
        // Face the scanner, which sits at the origin of `rel`.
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

/// The agreement of a scan normal `n` with the map at a point where M − α = `m` and ∇M = `g`.
pub fn agreement(m: f32, g: [f32; 2], n: [f32; 2], d0_m: f32) -> f32 {
    let gn = (g[0] * g[0] + g[1] * g[1]).sqrt();
    if gn < 1e-6 {
        return 0.0;
    }
    let d = m / gn;
    let phi = libm::expf(-d * d / (2.0 * d0_m * d0_m));
    phi * -(g[0] * n[0] + g[1] * n[1]) / gn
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
            ranges_m: ranges,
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
