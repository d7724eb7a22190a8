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

    /// (s, d) of point `p` over the whole path.
    pub fn project(&self, p: Vec2) -> (f64, f64) {
        self.project_in(p, f64::MIN, f64::MAX)
    }
}
