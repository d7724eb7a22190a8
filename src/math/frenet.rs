//! Frenét frames of reference paths.
//!
//! **Sign convention.** A vehicle's `s` is its signed distance along its own reference
//! path, with the origin at the conflict point: `s < 0` before the conflict point
//! (approaching), `s = 0` on it, `s > 0` past it. Its `d` is the signed lateral offset
//! from the path: `d > 0` to the left of the direction of travel, `d < 0` to the right.
use crate::math::{cumulative_lengths, Vec2};

/// A reference path prepared for projection.
#[derive(Debug, Clone)]
pub struct FrenetPath {
    pts: Vec<Vec2>,
    cum: Vec<f64>,
    /// Arc length of the conflict point from the path's start, metres.
    pub origin_m: f64,
}

impl FrenetPath {
    /// `pts`: the path polyline; `origin_m`: arc length of the conflict point.
    pub fn new(pts: Vec<Vec2>, origin_m: f64) -> FrenetPath {
        let cum = cumulative_lengths(&pts);
        FrenetPath { pts, cum, origin_m }
    }

    pub fn length_m(&self) -> f64 {
        *self.cum.last().unwrap_or(&0.0)
    }

    /// (s, d) of point `p`, searching only the part of the path between arc lengths
    /// `from_m` and `to_m` (from the path's start), which resolves which branch of a
    /// curved or self-approaching path a vehicle is on.
    pub fn project_in(&self, p: Vec2, from_m: f64, to_m: f64) -> (f64, f64) {
        let mut best = (f64::MAX, 0.0, 0.0);
        for i in 0..self.pts.len() - 1 {
            if self.cum[i + 1] < from_m || self.cum[i] > to_m {
                continue;
            }
            let (a, b) = (self.pts[i], self.pts[i + 1]);
            let ab = b - a;
            let l2 = ab.norm_squared();
            if l2 == 0.0 {
                continue;
            }
            let t = ((p - a).dot(&ab) / l2).clamp(0.0, 1.0);
            let foot = a + t * ab;
            let dist = (p - foot).norm();
            if dist < best.0 {
                let cross = ab.x * (p - a).y - ab.y * (p - a).x;
                let d = if cross >= 0.0 { dist } else { -dist };
                best = (dist, self.cum[i] + t * l2.sqrt(), d);
            }
        }
        (best.1 - self.origin_m, best.2)
    }

    /// The point at arc length `s_m` from the path's start (clamped to the path).
    pub fn point_at(&self, s_m: f64) -> Vec2 {
        let i = self.cum.partition_point(|&c| c <= s_m).clamp(1, self.pts.len() - 1);
        let (a, b) = (self.pts[i - 1], self.pts[i]);
        let seg = self.cum[i] - self.cum[i - 1];
        if seg <= 0.0 {
            return a;
        }
        a + (b - a) * ((s_m - self.cum[i - 1]) / seg).clamp(0.0, 1.0)
    }

    /// Direction of the path at arc length `s_m` from its start, degrees
    /// counter-clockwise from east.
    pub fn heading_deg_at(&self, s_m: f64) -> f64 {
        let i = self.cum.partition_point(|&c| c <= s_m).clamp(1, self.pts.len() - 1);
        let ab = self.pts[i] - self.pts[i - 1];
        ab.y.atan2(ab.x).to_degrees()
    }

    /// (s, d) of point `p` over the whole path.
    pub fn project(&self, p: Vec2) -> (f64, f64) {
        self.project_in(p, f64::MIN, f64::MAX)
    }
}

/// Where path `a` first comes within `tol_m` of path `b` (a merge), searched along `a`
/// in 0.1 m steps up to arc length `until_a_m`, and on `b` up to `until_b_m`: the
/// point, its arc length on `a` and on `b` (from each path's start).
pub fn first_meeting(a: &[Vec2], b: &[Vec2], until_a_m: f64, until_b_m: f64, tol_m: f64) -> Option<(Vec2, f64, f64)> {
    let (fa, fb) = (FrenetPath::new(a.to_vec(), 0.0), FrenetPath::new(b.to_vec(), 0.0));
    let mut s = 0.0;
    while s < until_a_m {
        let p = fa.point_at(s);
        let (sb, db) = fb.project_in(p, 0.0, until_b_m);
        if db.abs() <= tol_m {
            return Some((p, s, sb));
        }
        s += 0.1;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_road_signs_and_distances() {
        // A road heading east from x = -50 to x = 50, conflict point at x = 0.
        let p = FrenetPath::new(vec![Vec2::new(-50.0, 0.0), Vec2::new(50.0, 0.0)], 50.0);
        let (s, d) = p.project(Vec2::new(-20.0, 1.5));
        assert!((s + 20.0).abs() < 1e-12 && (d - 1.5).abs() < 1e-12, "before the point, left: {s} {d}");
        let (s, d) = p.project(Vec2::new(10.0, -2.0));
        assert!((s - 10.0).abs() < 1e-12 && (d + 2.0).abs() < 1e-12, "past the point, right: {s} {d}");
        assert_eq!(p.project(Vec2::new(0.0, 0.0)), (0.0, 0.0));
    }

    #[test]
    fn arc_arc_length_and_lateral_offset() {
        // Quarter circle of radius 20 around the origin, counter-clockwise from (20, 0) to
        // (0, 20), finely sampled; conflict point at its middle (45 degrees).
        let r = 20.0;
        let pts: Vec<Vec2> = (0..=900).map(|i| {
            let a = (i as f64 / 900.0) * std::f64::consts::FRAC_PI_2;
            Vec2::new(r * a.cos(), r * a.sin())
        }).collect();
        let half = r * std::f64::consts::FRAC_PI_4;
        let p = FrenetPath::new(pts, half);
        // A point at 30 degrees, 1 m inside the circle: inside is to the left of CCW travel.
        let a = 30f64.to_radians();
        let (s, d) = p.project(Vec2::new((r - 1.0) * a.cos(), (r - 1.0) * a.sin()));
        let want_s = r * a - half;
        assert!((s - want_s).abs() < 0.01, "s {s} want {want_s}");
        assert!((d - 1.0).abs() < 1e-3, "d {d}");
        // At 60 degrees, 2 m outside: past the conflict point, to the right.
        let a = 60f64.to_radians();
        let (s, d) = p.project(Vec2::new((r + 2.0) * a.cos(), (r + 2.0) * a.sin()));
        assert!((s - (r * a - half)).abs() < 0.01 && s > 0.0, "s {s}");
        assert!((d + 2.0).abs() < 1e-3, "d {d}");
        // The arc-length point lookup inverts the projection.
        let q = p.point_at(half + 5.0);
        let (s, d) = p.project(q);
        assert!((s - 5.0).abs() < 1e-6 && d.abs() < 1e-6);
    }

    #[test]
    fn restricted_search_picks_the_right_branch() {
        // A U-turn: out along y = 0 and back along y = 4.
        let p = FrenetPath::new(vec![Vec2::new(0.0, 0.0), Vec2::new(50.0, 0.0), Vec2::new(50.0, 4.0), Vec2::new(0.0, 4.0)], 0.0);
        let q = Vec2::new(10.0, 1.9);
        let (s_out, _) = p.project_in(q, 0.0, 50.0);
        let (s_back, _) = p.project_in(q, 54.0, 104.0);
        assert!((s_out - 10.0).abs() < 1e-9);
        assert!((s_back - 94.0).abs() < 1e-9);
    }
}
