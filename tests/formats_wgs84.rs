//! The WGS84 → local east-north projection against distances computed independently: the
//! Vincenty inverse formula on the WGS84 ellipsoid (written out here, sharing nothing with
//! the projection) and a published geodesic.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use rescuemap::formats::wgs84::LocalFrame;

/// Vincenty (1975) inverse: the geodesic distance in metres between two points on WGS84.
fn vincenty_m(lat1: f64, lon1: f64, lat2: f64, lon2: f64) -> f64 {
    let a = 6_378_137.0;
    let f = 1.0 / 298.257_223_563;
    let b = a * (1.0 - f);
    let l = (lon2 - lon1).to_radians();
    let u1 = ((1.0 - f) * lat1.to_radians().tan()).atan();
    let u2 = ((1.0 - f) * lat2.to_radians().tan()).atan();
    let (su1, cu1, su2, cu2) = (u1.sin(), u1.cos(), u2.sin(), u2.cos());
    let mut lambda = l;
    for _ in 0..200 {
        let (sl, cl) = lambda.sin_cos();
        let sin_sigma = ((cu2 * sl).powi(2) + (cu1 * su2 - su1 * cu2 * cl).powi(2)).sqrt();
        if sin_sigma == 0.0 {
            return 0.0;
        }
        let cos_sigma = su1 * su2 + cu1 * cu2 * cl;
        let sigma = sin_sigma.atan2(cos_sigma);
        let sin_alpha = cu1 * cu2 * sl / sin_sigma;
        let cos2_alpha = 1.0 - sin_alpha * sin_alpha;
        let cos_2sm = if cos2_alpha == 0.0 { 0.0 } else { cos_sigma - 2.0 * su1 * su2 / cos2_alpha };
        let c = f / 16.0 * cos2_alpha * (4.0 + f * (4.0 - 3.0 * cos2_alpha));
        let prev = lambda;
        lambda = l
            + (1.0 - c)
                * f
                * sin_alpha
                * (sigma + c * sin_sigma * (cos_2sm + c * cos_sigma * (-1.0 + 2.0 * cos_2sm * cos_2sm)));
        if (lambda - prev).abs() < 1e-13 {
            let u_sq = cos2_alpha * (a * a - b * b) / (b * b);
            let big_a = 1.0 + u_sq / 16_384.0 * (4096.0 + u_sq * (-768.0 + u_sq * (320.0 - 175.0 * u_sq)));
            let big_b = u_sq / 1024.0 * (256.0 + u_sq * (-128.0 + u_sq * (74.0 - 47.0 * u_sq)));
            let d_sigma = big_b
                * sin_sigma
                * (cos_2sm
                    + big_b / 4.0
                        * (cos_sigma * (-1.0 + 2.0 * cos_2sm * cos_2sm)
                            - big_b / 6.0
                                * cos_2sm
                                * (-3.0 + 4.0 * sin_sigma * sin_sigma)
                                * (-3.0 + 4.0 * cos_2sm * cos_2sm)));
            return b * big_a * (sigma - d_sigma);
        }
    }
    panic!("Vincenty did not converge");
}

fn planar_m(p: [f64; 2], q: [f64; 2]) -> f64 {
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
}

/// Projects points around an origin and compares every pairwise distance with Vincenty.
/// Returns the worst relative error.
fn worst_relative_error(origin: (f64, f64), points: &[(f64, f64)]) -> f64 {
    let frame = LocalFrame::new(origin.0, origin.1);
    let all: Vec<(f64, f64)> = std::iter::once(origin).chain(points.iter().copied()).collect();
    let mut worst = 0.0f64;
    for (i, &(la1, lo1)) in all.iter().enumerate() {
        for &(la2, lo2) in &all[i + 1..] {
            let geodesic = vincenty_m(la1, lo1, la2, lo2);
            let planar = planar_m(frame.local_from_wgs84(la1, lo1), frame.local_from_wgs84(la2, lo2));
            let rel = (planar - geodesic).abs() / geodesic;
            println!(
                "({la1:.5}, {lo1:.5}) – ({la2:.5}, {lo2:.5}): geodesic {geodesic:.3} m, planar {planar:.3} m, relative error {rel:.2e}"
            );
            worst = worst.max(rel);
        }
    }
    worst
}

#[test]
fn site_scale_distances_match_the_geodesic_within_0_1_percent() {
    // The manifest example's origin (Osaka) and points 200 to 900 m away in all directions;
    // then a mid-latitude and a southern-hemisphere site. 0.1 % is the bound; the
    // tangent plane is expected to do far better (about (d/R)² ≈ 10⁻⁸ at 1 km).
    let sites = [
        ((34.8226, 135.5236), vec![(34.8253, 135.5236), (34.8226, 135.5280), (34.8190, 135.5200), (34.8290, 135.5310)]),
        ((47.988110, 7.838702), vec![(47.9893, 7.8398), (47.9859, 7.8359), (47.9880, 7.8420)]),
        ((-27.210867, 153.052328), vec![(-27.2140, 153.0540), (-27.2050, 153.0490)]),
    ];
    for (origin, points) in sites {
        let worst = worst_relative_error(origin, &points);
        println!("worst relative error around {origin:?}: {worst:.2e}");
        assert!(worst < 1e-3, "{worst}");
        // Far tighter in practice; a regression to a spherical or equirectangular shortcut
        // would show up here first (a sphere of radius 6371 km is off by about 0.2 % at 35°).
        assert!(worst < 1e-5, "{worst}");
    }
}

#[test]
fn published_geodesic_flinders_peak_to_buninyong() {
    // The classic test line of Vincenty (1975) and Geoscience Australia: Flinders Peak
    // (37°57′03.72030″S, 144°25′29.52440″E) to Buninyong (37°39′10.15610″S,
    // 143°55′35.38390″E), 54 972.271 m on GRS80 (within a millimetre of WGS84 here). At 55 km
    // the tangent plane is still within 0.1 %; the curvature error there is about 10⁻⁴.
    let dms = |d: f64, m: f64, s: f64| d + m / 60.0 + s / 3600.0;
    let flinders = (-dms(37.0, 57.0, 3.72030), dms(144.0, 25.0, 29.52440));
    let buninyong = (-dms(37.0, 39.0, 10.15610), dms(143.0, 55.0, 35.38390));
    let published_m = 54_972.271;
    assert!((vincenty_m(flinders.0, flinders.1, buninyong.0, buninyong.1) - published_m).abs() < 0.01);
    let frame = LocalFrame::new(flinders.0, flinders.1);
    let planar = planar_m([0.0, 0.0], frame.local_from_wgs84(buninyong.0, buninyong.1));
    let rel = (planar - published_m).abs() / published_m;
    println!("Flinders Peak – Buninyong: planar {planar:.3} m, published {published_m} m, relative error {rel:.2e}");
    assert!(rel < 1e-3);
}
