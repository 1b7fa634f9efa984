//! Straight-line approximation of indoor PDR tracks (Section IV-A, indoor case).
//!
//! Indoors, responders walk corridors, so the paper approximates a PDR trace by straight lines
//! "unless a sudden change of orientation is detected", restarting a new line after each turn,
//! and gives every line its own directional error. Here a line grows point by point while every
//! point of it stays within `max_dev_m` of its total-least-squares fit; the first point that
//! breaks this starts the next line at the corner. Points are then moved onto their line, and
//! the line's error is `σ_line = sqrt(σ_pdr² + rms²)`, where rms is the points' perpendicular
//! scatter about the line: a line that fits its trace badly (a drifting heading) spreads its
//! labels wider.

use nalgebra::{Matrix2, SymmetricEigen, Vector2};

/// A position on a node's track after PDR processing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackPoint {
    pub t_s: f64,
    pub xy: Option<[f64; 2]>,
    pub indoor: bool,
    /// The standard deviation of this position's error (σ_g outdoors, σ_line indoors).
    pub sigma_m: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdrParams {
    pub sigma_m: f64,
    /// A point farther than this from the line fitted so far ends the line.
    pub max_dev_m: f64,
    /// Longest line in points, so that one corridor does not cost quadratic time.
    pub max_points: usize,
}

impl PdrParams {
    pub fn new(sigma_m: f64) -> PdrParams {
        PdrParams { sigma_m, max_dev_m: (3.0 * sigma_m).max(0.5), max_points: 240 }
    }
}

/// A fitted line of an indoor run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdrLine {
    pub first: usize,
    pub last: usize,
    pub centre: [f64; 2],
    pub direction: [f64; 2],
    pub rms_m: f64,
    pub sigma_m: f64,
}

struct Fit {
    centre: Vector2<f64>,
    direction: Vector2<f64>,
}

fn fit(points: &[[f64; 2]]) -> Fit {
    let n = points.len() as f64;
    let c = points.iter().fold(Vector2::zeros(), |a, p| a + Vector2::new(p[0], p[1])) / n;
    let mut cov = Matrix2::zeros();
    for p in points {
        let d = Vector2::new(p[0], p[1]) - c;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let i = if eig.eigenvalues[0] >= eig.eigenvalues[1] { 0 } else { 1 };
    let dir = eig.eigenvectors.column(i).into_owned();
    let norm = dir.norm();
    let direction = if norm > 0.0 { dir / norm } else { Vector2::new(1.0, 0.0) };
    Fit { centre: c, direction }
}

fn deviation(f: &Fit, p: [f64; 2]) -> f64 {
    let d = Vector2::new(p[0], p[1]) - f.centre;
    (d.x * f.direction.y - d.y * f.direction.x).abs()
}

/// Splits one run of indoor positions into lines (inclusive index ranges; consecutive lines
/// share their corner point).
pub fn split_lines(points: &[[f64; 2]], params: &PdrParams) -> Vec<(usize, usize)> {
    let mut lines = Vec::new();
    if points.is_empty() {
        return lines;
    }
    let mut start = 0;
    for j in 1..points.len() {
        let seg = &points[start..=j];
        let too_long = seg.len() > params.max_points;
        let breaks = seg.len() >= 3 && {
            let f = fit(seg);
            seg.iter().any(|&p| deviation(&f, p) > params.max_dev_m)
        };
        if breaks || too_long {
            // The line ends at the previous point, which also starts the next line.
            lines.push((start, j - 1));
            start = j - 1;
        }
    }
    lines.push((start, points.len() - 1));
    lines
}

/// Applies the straight-line approximation to every indoor run of known positions in a node's
/// track (sorted by time): moves the points onto their lines and sets their `sigma_m`.
pub fn approximate_track(track: &mut [TrackPoint], params: &PdrParams) -> Vec<PdrLine> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < track.len() {
        if !(track[i].indoor && track[i].xy.is_some()) {
            i += 1;
            continue;
        }
        let run_start = i;
        while i < track.len() && track[i].indoor && track[i].xy.is_some() {
            i += 1;
        }
        let idx: Vec<usize> = (run_start..i).collect();
        let pts: Vec<[f64; 2]> = idx.iter().filter_map(|&k| track[k].xy).collect();
        for (a, b) in split_lines(&pts, params) {
            let seg = &pts[a..=b];
            if seg.len() < 3 {
                for &k in &idx[a..=b] {
                    track[k].sigma_m = params.sigma_m;
                }
                continue;
            }
            let f = fit(seg);
            let rms = (seg.iter().map(|&p| deviation(&f, p).powi(2)).sum::<f64>() / seg.len() as f64).sqrt();
            let sigma = (params.sigma_m * params.sigma_m + rms * rms).sqrt();
            for (&k, &p) in idx[a..=b].iter().zip(seg) {
                let d = Vector2::new(p[0], p[1]) - f.centre;
                let on = f.centre + f.direction * d.dot(&f.direction);
                track[k].xy = Some([on.x, on.y]);
                track[k].sigma_m = sigma;
            }
            out.push(PdrLine {
                first: idx[a],
                last: idx[b],
                centre: [f.centre.x, f.centre.y],
                direction: [f.direction.x, f.direction.y],
                rms_m: rms,
                sigma_m: sigma,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn an_l_shaped_walk_splits_at_the_corner_and_is_straightened() {
        // 20 m east then 15 m north at 1 m steps with 0.2 m noise.
        let mut rng = Rng::new(3);
        let mut truth = Vec::new();
        for i in 0..=20 {
            truth.push([i as f64, 0.0]);
        }
        for j in 1..=15 {
            truth.push([20.0, j as f64]);
        }
        let mut track: Vec<TrackPoint> = truth
            .iter()
            .enumerate()
            .map(|(i, p)| TrackPoint {
                t_s: i as f64,
                xy: Some([p[0] + rng.gaussian(0.0, 0.2), p[1] + rng.gaussian(0.0, 0.2)]),
                indoor: true,
                sigma_m: 0.0,
            })
            .collect();
        let before: f64 = track.iter().zip(&truth).map(|(p, t)| dist(p.xy.unwrap(), *t)).sum();
        let lines = approximate_track(&mut track, &PdrParams::new(0.2));
        // Two lines, with the corner (index 20) within two points of the true one.
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert!((lines[0].last as i64 - 20).abs() <= 2);
        // Moving points onto the fitted lines removes most of the lateral noise: the mean error
        // drops (for Gaussian noise the lateral half is gone, so expect at least 20 % less).
        let after: f64 = track.iter().zip(&truth).map(|(p, t)| dist(p.xy.unwrap(), *t)).sum();
        assert!(after < 0.8 * before, "after {after} before {before}");
        assert!(lines.iter().all(|l| l.sigma_m >= 0.2 && l.sigma_m < 0.4));
    }

    fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
    }

    #[test]
    fn outdoor_and_unknown_points_are_left_alone() {
        let mut track = vec![
            TrackPoint { t_s: 0.0, xy: Some([0.0, 0.3]), indoor: false, sigma_m: 1.7 },
            TrackPoint { t_s: 1.0, xy: None, indoor: true, sigma_m: 1.7 },
        ];
        let copy = track.clone();
        assert!(approximate_track(&mut track, &PdrParams::new(0.2)).is_empty());
        assert_eq!(track, copy);
    }
}
