//! Geometry types shared by network synthesis and extraction: 2-D points in SUMO net
//! coordinates (metres, x east, y north), polylines, and the Frenét frame of a
//! reference path ([`frenet`]), shared by every simulator backend.
pub mod frenet;

pub type Real = f64;
pub type Vec2 = nalgebra::Vector2<Real>;

/// A polyline in net coordinates, metres.
pub type Polyline = Vec<Vec2>;

/// Total length of a polyline, metres.
pub fn polyline_length(p: &[Vec2]) -> Real {
    p.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// Angle in degrees in [0, 180] between two direction vectors.
pub fn angle_between_deg(a: Vec2, b: Vec2) -> Real {
    let c = (a.dot(&b) / (a.norm() * b.norm())).clamp(-1.0, 1.0);
    c.acos().to_degrees()
}

/// Unit vector at heading `deg` (0 = east, counter-clockwise).
pub fn dir_deg(deg: Real) -> Vec2 {
    let r = deg.to_radians();
    Vec2::new(r.cos(), r.sin())
}

/// Intersection of segments p1-p2 and q1-q2: returns (t, u) parameters in [0,1].
pub fn segment_intersection(p1: Vec2, p2: Vec2, q1: Vec2, q2: Vec2) -> Option<(Real, Real)> {
    let r = p2 - p1;
    let s = q2 - q1;
    let denom = r.x * s.y - r.y * s.x;
    if denom.abs() < 1e-12 {
        return None;
    }
    let qp = q1 - p1;
    let t = (qp.x * s.y - qp.y * s.x) / denom;
    let u = (qp.x * r.y - qp.y * r.x) / denom;
    if (-1e-9..=1.0 + 1e-9).contains(&t) && (-1e-9..=1.0 + 1e-9).contains(&u) {
        Some((t, u))
    } else {
        None
    }
}

/// Distance along a polyline to each vertex (cumulative arc length), metres.
pub fn cumulative_lengths(p: &[Vec2]) -> Vec<Real> {
    let mut out = Vec::with_capacity(p.len());
    let mut acc = 0.0;
    out.push(0.0);
    for w in p.windows(2) {
        acc += (w[1] - w[0]).norm();
        out.push(acc);
    }
    out
}

/// First crossing (along `a`) of two polylines: (point, arc length along `a`, arc length
/// along `b`).
pub fn first_crossing(a: &[Vec2], b: &[Vec2]) -> Option<(Vec2, Real, Real)> {
    let ca = cumulative_lengths(a);
    let cb = cumulative_lengths(b);
    let mut best: Option<(Vec2, Real, Real)> = None;
    for i in 0..a.len().saturating_sub(1) {
        for j in 0..b.len().saturating_sub(1) {
            if let Some((t, u)) = segment_intersection(a[i], a[i + 1], b[j], b[j + 1]) {
                let sa = ca[i] + t * (ca[i + 1] - ca[i]);
                let sb = cb[j] + u * (cb[j + 1] - cb[j]);
                if best.as_ref().is_none_or(|bst| sa < bst.1) {
                    let pt = a[i] + t * (a[i + 1] - a[i]);
                    best = Some((pt, sa, sb));
                }
            }
        }
    }
    best
}
