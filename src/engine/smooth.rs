//! Outdoor position estimation from GPS fixes (Section III-C: P_i^k is "the estimated
//! coordinate").
//!
//! Raw GPS fixes of a walking responder scatter by metres around a path that bends only at
//! corners. Each outdoor fix is replaced by the value at its time of a straight-line fit of the
//! node's outdoor fixes within ±`half_window_s` (a local linear, Savitzky–Golay-like smoother,
//! with triangular weights so that the fit follows turns). With white noise of σ per axis and
//! fixes at 1 Hz, a ±4 s fit leaves about σ/2.6 at the centre of a straight walk. A run is cut at
//! gaps longer than `max_gap_s` and at indoor fixes, so no fit spans a building. This is a
//! departure from the paper, which labels with the raw fixes; it applies to every method alike,
//! and `half_window_s = 0` turns it off. Because the fit looks ahead, a live feed would show a
//! window `half_window_s` late.

use super::pdr::TrackPoint;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmoothParams {
    pub half_window_s: f64,
    pub max_gap_s: f64,
}

/// Smooths the outdoor runs of a track (sorted by time) in place.
pub fn smooth_outdoor(track: &mut [TrackPoint], params: &SmoothParams) {
    if params.half_window_s <= 0.0 {
        return;
    }
    let mut i = 0;
    while i < track.len() {
        if track[i].indoor || track[i].xy.is_none() {
            i += 1;
            continue;
        }
        let start = i;
        i += 1;
        while i < track.len()
            && !track[i].indoor
            && track[i].xy.is_some()
            && track[i].t_s - track[i - 1].t_s <= params.max_gap_s
        {
            i += 1;
        }
        smooth_run(&mut track[start..i], params.half_window_s);
    }
}

/// The most fixes one fit takes: ±4 s of a 30 Hz receiver.
const MAX_FIT_FIXES: usize = 256;

fn smooth_run(run: &mut [TrackPoint], h: f64) {
    let raw: Vec<(f64, [f64; 2])> = run.iter().filter_map(|p| p.xy.map(|xy| (p.t_s, xy))).collect();
    if raw.len() < 3 {
        return;
    }
    let (mut lo, mut hi) = (0usize, 0usize);
    for (p, &(t, _)) in run.iter_mut().zip(&raw) {
        while raw[lo].0 < t - h {
            lo += 1;
        }
        while hi < raw.len() && raw[hi].0 <= t + h {
            hi += 1;
        }
        // Weighted least squares of x(τ) = a + b·τ, τ = t_j − t, weights 1 − |τ|/(h + 1 s). A
        // window of more than MAX_FIT_FIXES fixes (a receiver at tens of hertz, or a clock
        // stuck on one time) is fitted to every n-th of them, so that the work stays linear in
        // the fixes.
        let stride = (hi - lo).div_ceil(MAX_FIT_FIXES).max(1);
        let (mut sw, mut st, mut stt) = (0.0, 0.0, 0.0);
        let (mut sx, mut sy, mut stx, mut sty) = (0.0, 0.0, 0.0, 0.0);
        for &(tj, xy) in raw[lo..hi].iter().step_by(stride) {
            let tau = tj - t;
            let w = 1.0 - tau.abs() / (h + 1.0);
            sw += w;
            st += w * tau;
            stt += w * tau * tau;
            sx += w * xy[0];
            sy += w * xy[1];
            stx += w * tau * xy[0];
            sty += w * tau * xy[1];
        }
        let det = sw * stt - st * st;
        if det.abs() < 1e-12 || sw <= 0.0 {
            continue;
        }
        // The intercept a = (stt·Σwx − st·Σwτx) / det is the fit at τ = 0.
        p.xy = Some([(stt * sx - st * stx) / det, (stt * sy - st * sty) / det]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn smoothing_a_straight_noisy_walk_cuts_the_error_and_keeps_the_line() {
        // 120 s east at 1.5 m/s with 5 m white noise per axis (the paper's GPS): a ±4 s fit
        // should leave well under half the error (about σ/2.6 in theory; we ask for < 0.5σ).
        let mut rng = Rng::new(11);
        let truth: Vec<[f64; 2]> = (0..120).map(|t| [1.5 * t as f64, 10.0]).collect();
        let mut track: Vec<TrackPoint> = truth
            .iter()
            .enumerate()
            .map(|(t, p)| TrackPoint {
                t_s: t as f64,
                xy: Some([p[0] + rng.gaussian(0.0, 5.0), p[1] + rng.gaussian(0.0, 5.0)]),
                indoor: false,
                sigma_m: 1.0,
            })
            .collect();
        let rms = |tr: &[TrackPoint]| {
            let s: f64 = tr
                .iter()
                .zip(&truth)
                .map(|(p, t)| {
                    let xy = p.xy.unwrap();
                    (xy[0] - t[0]).powi(2) + (xy[1] - t[1]).powi(2)
                })
                .sum();
            (s / (2.0 * tr.len() as f64)).sqrt()
        };
        let before = rms(&track);
        smooth_outdoor(&mut track, &SmoothParams { half_window_s: 4.0, max_gap_s: 5.0 });
        let after = rms(&track);
        assert!(before > 4.0 && after < 0.5 * 5.0, "rms per axis before {before:.2} after {after:.2}");
    }

    #[test]
    fn indoor_points_and_gaps_bound_the_runs() {
        let mut track: Vec<TrackPoint> = (0..10)
            .map(|t| TrackPoint { t_s: t as f64, xy: Some([0.0, (t % 2) as f64]), indoor: t == 5, sigma_m: 1.0 })
            .collect();
        let indoor_before = track[5];
        smooth_outdoor(&mut track, &SmoothParams { half_window_s: 4.0, max_gap_s: 5.0 });
        assert_eq!(track[5], indoor_before);
        // Points 0..5 were fitted among themselves: the zig-zag is flattened towards 0.5.
        assert!(track[2].xy.unwrap()[1] > 0.2 && track[2].xy.unwrap()[1] < 0.8);
    }

    #[test]
    fn dense_fixes_are_fitted_to_a_bounded_share_and_a_stuck_clock_is_left_alone() {
        // 100 Hz for 60 s (801 fixes in each ±4 s window): still a straight line, within the
        // noise a fit of 256 of them leaves.
        let mut rng = Rng::new(12);
        let mut track: Vec<TrackPoint> = (0..6000)
            .map(|i| {
                let t = i as f64 * 0.01;
                TrackPoint {
                    t_s: t,
                    xy: Some([1.5 * t + rng.gaussian(0.0, 5.0), 10.0 + rng.gaussian(0.0, 5.0)]),
                    indoor: false,
                    sigma_m: 1.0,
                }
            })
            .collect();
        smooth_outdoor(&mut track, &SmoothParams { half_window_s: 4.0, max_gap_s: 5.0 });
        let worst = track[400..5600]
            .iter()
            .map(|p| {
                let xy = p.xy.unwrap();
                (xy[0] - 1.5 * p.t_s).abs().max((xy[1] - 10.0).abs())
            })
            .fold(0.0, f64::max);
        assert!(worst < 2.5, "worst error after smoothing {worst:.2} m");
        // 200 000 fixes at one time (a receiver whose clock stopped): no line to fit, the fixes
        // stay as they are (every fix against every other would be 4·10¹⁰ steps).
        let stuck: Vec<TrackPoint> = (0..200_000)
            .map(|i| TrackPoint { t_s: 7.0, xy: Some([i as f64, 0.0]), indoor: false, sigma_m: 1.0 })
            .collect();
        let mut smoothed = stuck.clone();
        smooth_outdoor(&mut smoothed, &SmoothParams { half_window_s: 4.0, max_gap_s: 5.0 });
        assert_eq!(smoothed, stuck);
    }
}
