//! Latitude/longitude on the WGS84 ellipsoid to the drill's local east-north frame.
//!
//! A drill recorded with GPS keeps an origin ([`crate::drill::Frame::Wgs84`]); every fix is
//! taken to Earth-centred, Earth-fixed coordinates and rotated into the tangent plane at that
//! origin (east, north, up), and up is dropped. Over a site of a few kilometres the tangent
//! plane differs from distances along the ellipsoid by well under 0.1 % (the curvature error
//! grows as (d/R)², about 10⁻⁶ at 5 km). Heights are taken as zero: the map is planar and a
//! consumer GPS height is too noisy to help.

/// WGS84 semi-major axis, metres.
const A_M: f64 = 6_378_137.0;
/// WGS84 flattening.
const F: f64 = 1.0 / 298.257_223_563;

/// A tangent-plane frame at one origin, with the origin's trigonometry worked out once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalFrame {
    origin_ecef_m: [f64; 3],
    sin_lat: f64,
    cos_lat: f64,
    sin_lon: f64,
    cos_lon: f64,
}

/// Earth-centred, Earth-fixed coordinates of a point on the ellipsoid surface.
fn ecef_from_geodetic(lat_deg: f64, lon_deg: f64) -> [f64; 3] {
    let e2 = F * (2.0 - F);
    let (sin_lat, cos_lat) = lat_deg.to_radians().sin_cos();
    let (sin_lon, cos_lon) = lon_deg.to_radians().sin_cos();
    // Prime vertical radius of curvature.
    let n = A_M / (1.0 - e2 * sin_lat * sin_lat).sqrt();
    [n * cos_lat * cos_lon, n * cos_lat * sin_lon, n * (1.0 - e2) * sin_lat]
}

impl LocalFrame {
    pub fn new(origin_lat_deg: f64, origin_lon_deg: f64) -> LocalFrame {
        let (sin_lat, cos_lat) = origin_lat_deg.to_radians().sin_cos();
        let (sin_lon, cos_lon) = origin_lon_deg.to_radians().sin_cos();
        LocalFrame {
            origin_ecef_m: ecef_from_geodetic(origin_lat_deg, origin_lon_deg),
            sin_lat,
            cos_lat,
            sin_lon,
            cos_lon,
        }
    }

    /// East and north of the origin, in metres (`[x, y]` of the drill frame).
    pub fn local_from_wgs84(&self, lat_deg: f64, lon_deg: f64) -> [f64; 2] {
        let p = ecef_from_geodetic(lat_deg, lon_deg);
        let [dx, dy, dz] = [p[0] - self.origin_ecef_m[0], p[1] - self.origin_ecef_m[1], p[2] - self.origin_ecef_m[2]];
        let east = -self.sin_lon * dx + self.cos_lon * dy;
        let north = -self.sin_lat * self.cos_lon * dx - self.sin_lat * self.sin_lon * dy + self.cos_lat * dz;
        [east, north]
    }
}

/// True for a latitude/longitude pair that is on the globe.
pub fn is_valid(lat_deg: f64, lon_deg: f64) -> bool {
    lat_deg.is_finite() && lon_deg.is_finite() && lat_deg.abs() <= 90.0 && lon_deg.abs() <= 180.0
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn origin_maps_to_zero_and_axes_point_east_and_north() {
        let f = LocalFrame::new(34.8226, 135.5236);
        let [x, y] = f.local_from_wgs84(34.8226, 135.5236);
        assert!(x.abs() < 1e-9 && y.abs() < 1e-9);
        // 0.001° of latitude is about 111 m north; of longitude about 91.5 m east at 34.8°
        // (111.3 km × cos 34.8°). Checked to 1 m: the exact values come from the geodesic test.
        let [x, y] = f.local_from_wgs84(34.8236, 135.5236);
        assert!(x.abs() < 0.01 && (y - 110.9).abs() < 1.0, "{x} {y}");
        let [x, y] = f.local_from_wgs84(34.8226, 135.5246);
        assert!((x - 91.5).abs() < 1.0 && y.abs() < 0.01, "{x} {y}");
    }
}
