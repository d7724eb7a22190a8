//! Transverse Mercator on WGS84, as INTERACTION's maps use it: lanelet2's
//! `UtmProjector` with `Origin(0, 0)`, i.e. UTM zone 31 (central meridian 3 deg E,
//! scale 0.9996), with the origin's own projection subtracted, so lat/lon (0, 0) is
//! local (0, 0) and x east, y north are metres, like the tracks' x/y.
//!
//! Two independent formulations: [`krueger`] (Krüger's series in the third flattening
//! n, to n^4, via the conformal latitude; the one the importer uses) and [`snyder`]
//! (the USGS series in powers of the longitude difference, Snyder 1987, eqs. 8-9 and
//! 8-10). They agree to well under a millimetre within a few degrees of the central
//! meridian (`tests/integration/import_interaction.rs` measures it).

/// WGS84 semi-major axis, metres.
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// UTM's scale on the central meridian.
pub const UTM_K0: f64 = 0.9996;

/// A transverse Mercator projector about a local origin.
#[derive(Debug, Clone, Copy)]
pub struct UtmProjector {
    /// Central meridian, degrees.
    pub lon0_deg: f64,
    origin: (f64, f64),
}

impl UtmProjector {
    /// lanelet2's `UtmProjector(Origin(lat, lon))`: the UTM zone of the origin, with the
    /// origin at local (0, 0).
    pub fn new(origin_lat_deg: f64, origin_lon_deg: f64) -> UtmProjector {
        let zone = ((origin_lon_deg + 180.0) / 6.0).floor() + 1.0;
        let lon0_deg = zone * 6.0 - 183.0;
        let origin = krueger(origin_lat_deg, origin_lon_deg, lon0_deg);
        UtmProjector { lon0_deg, origin }
    }

    /// INTERACTION's projector (origin lat 0, lon 0: zone 31).
    pub fn interaction() -> UtmProjector {
        UtmProjector::new(0.0, 0.0)
    }

    /// Local metric (x east, y north), metres.
    pub fn forward(&self, lat_deg: f64, lon_deg: f64) -> (f64, f64) {
        let (x, y) = krueger(lat_deg, lon_deg, self.lon0_deg);
        (x - self.origin.0, y - self.origin.1)
    }

    /// The inverse of [`UtmProjector::forward`]: (lat, lon) in degrees of local metric
    /// (x east, y north). `forward(inverse(x, y))` is (x, y) to well under a millimetre
    /// within a few hundred kilometres of the origin (tested).
    pub fn inverse(&self, x: f64, y: f64) -> (f64, f64) {
        krueger_inverse(x + self.origin.0, y + self.origin.1, self.lon0_deg)
    }
}

/// Transverse Mercator (scale [`UTM_K0`], no false easting/northing) by Krüger's
/// series: (easting, northing) in metres from the central meridian `lon0_deg` and the
/// equator.
pub fn krueger(lat_deg: f64, lon_deg: f64, lon0_deg: f64) -> (f64, f64) {
    let f = WGS84_F;
    let e = (f * (2.0 - f)).sqrt();
    let n = f / (2.0 - f);
    let (n2, n3, n4) = (n * n, n * n * n, n * n * n * n);
    // Rectifying radius.
    let big_a = WGS84_A_M / (1.0 + n) * (1.0 + n2 / 4.0 + n4 / 64.0);
    let alpha = [
        n / 2.0 - 2.0 * n2 / 3.0 + 5.0 * n3 / 16.0 + 41.0 * n4 / 180.0,
        13.0 * n2 / 48.0 - 3.0 * n3 / 5.0 + 557.0 * n4 / 1440.0,
        61.0 * n3 / 240.0 - 103.0 * n4 / 140.0,
        49561.0 * n4 / 161280.0,
    ];
    let phi = lat_deg.to_radians();
    let lam = (lon_deg - lon0_deg).to_radians();
    // tan of the conformal latitude.
    let t = (phi.sin().atanh() - e * (e * phi.sin()).atanh()).sinh();
    let xi = t.atan2(lam.cos());
    let eta = (lam.sin() / (1.0 + t * t).sqrt()).atanh();
    let (mut x, mut y) = (eta, xi);
    for (j, a) in alpha.iter().enumerate() {
        let k = 2.0 * (j as f64 + 1.0);
        x += a * (k * xi).cos() * (k * eta).sinh();
        y += a * (k * xi).sin() * (k * eta).cosh();
    }
    (UTM_K0 * big_a * x, UTM_K0 * big_a * y)
}

/// The inverse of [`krueger`]: (lat, lon) in degrees of (easting, northing) in metres
/// from the central meridian `lon0_deg` and the equator. Krüger's inverse series (the
/// beta coefficients, to n^4) gives the conformal latitude and the longitude; the
/// geodetic latitude follows from the conformal one by fixed-point iteration (a
/// contraction with factor e^2); two Newton steps on [`krueger`] itself then remove the
/// truncation difference between the forward and inverse series.
pub fn krueger_inverse(easting_m: f64, northing_m: f64, lon0_deg: f64) -> (f64, f64) {
    let f = WGS84_F;
    let e = (f * (2.0 - f)).sqrt();
    let n = f / (2.0 - f);
    let (n2, n3, n4) = (n * n, n * n * n, n * n * n * n);
    let big_a = WGS84_A_M / (1.0 + n) * (1.0 + n2 / 4.0 + n4 / 64.0);
    let beta = [
        n / 2.0 - 2.0 * n2 / 3.0 + 37.0 * n3 / 96.0 - n4 / 360.0,
        n2 / 48.0 + n3 / 15.0 - 437.0 * n4 / 1440.0,
        17.0 * n3 / 480.0 - 37.0 * n4 / 840.0,
        4397.0 * n4 / 161280.0,
    ];
    let xi = northing_m / (UTM_K0 * big_a);
    let eta = easting_m / (UTM_K0 * big_a);
    let (mut xi1, mut eta1) = (xi, eta);
    for (j, b) in beta.iter().enumerate() {
        let k = 2.0 * (j as f64 + 1.0);
        xi1 -= b * (k * xi).sin() * (k * eta).cosh();
        eta1 -= b * (k * xi).cos() * (k * eta).sinh();
    }
    // Conformal latitude and longitude difference.
    let chi = (xi1.sin() / eta1.cosh()).asin();
    let lam = eta1.sinh().atan2(xi1.cos());
    // atanh(sin chi) = atanh(sin phi) - e atanh(e sin phi), solved for phi.
    let q = chi.sin().atanh();
    let mut phi = chi;
    for _ in 0..30 {
        let next = (q + e * (e * phi.sin()).atanh()).tanh().asin();
        let done = (next - phi).abs() < 1e-15;
        phi = next;
        if done {
            break;
        }
    }
    let (mut lat, mut lon) = (phi.to_degrees(), lon0_deg + lam.to_degrees());
    // Newton on the forward projection (numerical Jacobian, steps of 1e-7 deg ~ 1 cm).
    for _ in 0..2 {
        let (x0, y0) = krueger(lat, lon, lon0_deg);
        let (rx, ry) = (easting_m - x0, northing_m - y0);
        if rx.abs() < 1e-9 && ry.abs() < 1e-9 {
            break;
        }
        let h = 1e-7;
        let (xl, yl) = krueger(lat + h, lon, lon0_deg);
        let (xo, yo) = krueger(lat, lon + h, lon0_deg);
        let (j11, j12, j21, j22) = ((xl - x0) / h, (xo - x0) / h, (yl - y0) / h, (yo - y0) / h);
        let det = j11 * j22 - j12 * j21;
        lat += (j22 * rx - j12 * ry) / det;
        lon += (-j21 * rx + j11 * ry) / det;
    }
    (lat, lon)
}

/// The same projection by the USGS series (Snyder, "Map Projections: A Working Manual",
/// 1987, eqs. 3-21, 8-9, 8-10): a second, independent formulation for tests.
pub fn snyder(lat_deg: f64, lon_deg: f64, lon0_deg: f64) -> (f64, f64) {
    let e2 = WGS84_F * (2.0 - WGS84_F);
    let ep2 = e2 / (1.0 - e2);
    let (e4, e6) = (e2 * e2, e2 * e2 * e2);
    let phi = lat_deg.to_radians();
    let nu = WGS84_A_M / (1.0 - e2 * phi.sin().powi(2)).sqrt();
    let t = phi.tan().powi(2);
    let c = ep2 * phi.cos().powi(2);
    let a = (lon_deg - lon0_deg).to_radians() * phi.cos();
    let m = WGS84_A_M
        * ((1.0 - e2 / 4.0 - 3.0 * e4 / 64.0 - 5.0 * e6 / 256.0) * phi
            - (3.0 * e2 / 8.0 + 3.0 * e4 / 32.0 + 45.0 * e6 / 1024.0) * (2.0 * phi).sin()
            + (15.0 * e4 / 256.0 + 45.0 * e6 / 1024.0) * (4.0 * phi).sin()
            - (35.0 * e6 / 3072.0) * (6.0 * phi).sin());
    let x = UTM_K0 * nu * (a + (1.0 - t + c) * a.powi(3) / 6.0 + (5.0 - 18.0 * t + t * t + 72.0 * c - 58.0 * ep2) * a.powi(5) / 120.0);
    let y = UTM_K0
        * (m + nu * phi.tan() * (a * a / 2.0 + (5.0 - t + 9.0 * c + 4.0 * c * c) * a.powi(4) / 24.0 + (61.0 - 58.0 * t + t * t + 600.0 * c - 330.0 * ep2) * a.powi(6) / 720.0));
    (x, y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn central_meridian_is_the_scaled_meridian_arc() {
        // On the central meridian, easting is 0 and northing k0 times the meridian arc;
        // at the equator both are 0.
        assert_eq!(krueger(0.0, 3.0, 3.0), (0.0, 0.0));
        let (x, y) = krueger(45.0, 3.0, 3.0);
        assert!(x.abs() < 1e-9);
        // Meridian arc from the equator to 45 deg on WGS84: 4 984 944.378 m.
        assert!((y - UTM_K0 * 4_984_944.378).abs() < 2e-3, "{y}");
        let (_, ys) = snyder(45.0, 3.0, 3.0);
        assert!((y - ys).abs() < 1e-3, "{y} {ys}");
    }

    #[test]
    fn inverse_undoes_forward_over_the_range_maps_use() {
        // INTERACTION's maps lie within a few km of their local origin, but the check
        // covers +-500 km east and north (and the origin itself), on a grid.
        let p = UtmProjector::interaction();
        let mut worst: f64 = 0.0;
        for i in -10..=10 {
            for j in -10..=10 {
                let (x, y) = (i as f64 * 50_000.0 + 0.123, j as f64 * 50_000.0 - 0.456);
                let (lat, lon) = p.inverse(x, y);
                let (x2, y2) = p.forward(lat, lon);
                worst = worst.max((x2 - x).abs()).max((y2 - y).abs());
            }
        }
        assert!(worst < 1e-3, "forward(inverse(x)) differs by {worst} m");
        // Small local coordinates (metres from the origin), as the export writes them.
        for (x, y) in [(0.0, 0.0), (1.6, -1.6), (-150.0, 52.8), (1015.598, 962.247)] {
            let (lat, lon) = p.inverse(x, y);
            let (x2, y2) = p.forward(lat, lon);
            assert!((x2 - x).abs() < 1e-6 && (y2 - y).abs() < 1e-6, "({x}, {y}) -> ({lat}, {lon}) -> ({x2}, {y2})");
        }
        // The series inverse alone already agrees with Snyder's forward series.
        let (lat, lon) = krueger_inverse(300_000.0, 5_000_000.0, 3.0);
        let (xs, ys) = snyder(lat, lon, 3.0);
        assert!((xs - 300_000.0).abs() < 1e-2 && (ys - 5_000_000.0).abs() < 1e-2, "{xs} {ys}");
    }
}
