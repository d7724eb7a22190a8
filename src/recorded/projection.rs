//! Transverse Mercator on WGS84, as INTERACTION's maps use it: lanelet2's
//! `UtmProjector` with `Origin(0, 0)`, i.e. UTM zone 31 (central meridian 3 deg E,
//! scale 0.9996), with the origin's own projection subtracted, so lat/lon (0, 0) is
//! local (0, 0) and x east, y north are metres, like the tracks' x/y.
//!
//! Two independent formulations: [`krueger`] (Krüger's series in the third flattening
//! n, to n^4, via the conformal latitude; the one the importer uses) and [`snyder`]
//! (the USGS series in powers of the longitude difference, Snyder 1987, eqs. 8-9 and
//! 8-10). They agree to well under a millimetre within a few degrees of the central
//! meridian (`tests/import_interaction.rs` measures it).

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
}
