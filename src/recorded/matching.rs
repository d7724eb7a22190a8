//! Map matching: each track's frames assigned to lanelets (or to none) by the most
//! likely state sequence of a hidden Markov model (Viterbi), which rides out position
//! noise and brief departures from the lanelets instead of flickering frame by frame.
//!
//! - **Position** of a frame: the vehicle's front bumper (centre + half its length
//!   along `psi_rad`), the point SUMO places on a lane and the replay measures `s` of
//!   ([`super::replay`]), so a vehicle changes lanelet where its `s` enters the next
//!   lanelet's range, as it changes lane in SUMO (matching the centre moved that
//!   moment half a length later: a vehicle that entered path B's first lane 1.1 s
//!   before its pair's trigger missed a full window on import).
//! - **Candidates** of a frame: lanelets whose centerline is within half their width
//!   plus [`MatchConfig::margin_m`] of that position and, for one-way lanelets,
//!   whose direction is within [`MatchConfig::max_heading_deg`] of the vehicle's yaw
//!   (`psi_rad`); plus
//!   the state *off* (no lanelet).
//! - **Emission cost**: `(dist / sigma_m)^2 / 2 + (heading difference / sigma_heading_deg)^2 / 2`;
//!   *off* costs [`MatchConfig::off_cost`].
//! - **Transition cost**: staying, or moving to a successor, is free; moving to any
//!   other lanelet (a lane change) costs [`MatchConfig::switch_cost`]; leaving or
//!   rejoining the map costs [`MatchConfig::off_switch_cost`].
//!
//! **Spatial index.** [`Matcher::new`] puts every centerline segment, its bounding box
//! grown by the lanelet's candidate radius (half width + margin), in an R*-tree
//! (`rstar`); a frame's candidates are then looked for only among the lanelets whose
//! grown boxes contain the vehicle, a superset of those within their radius, so the
//! result is the same as checking every lanelet ([`Matcher::without_index`], kept for
//! the comparison test and the bench) at a fraction of the cost on real-size maps.
use super::lanelet::LaneletMap;
use super::tracks::Track;
use crate::math::frenet::FrenetPath;
use crate::math::{angle_between_deg, Vec2};
use rstar::primitives::{GeomWithData, Rectangle};
use rstar::RTree;
use std::collections::{BTreeMap, BTreeSet};

/// A centerline segment's grown bounding box, with its lanelet id.
type SegmentBox = GeomWithData<Rectangle<[f64; 2]>, i64>;

/// Matching settings (documented defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct MatchConfig {
    /// Lateral noise scale, metres (default 1.0).
    pub sigma_m: f64,
    /// Heading noise scale, degrees (default 30).
    pub sigma_heading_deg: f64,
    /// A lanelet is a candidate up to this far outside its half width, metres (default 2.0).
    pub margin_m: f64,
    /// One-way lanelets are candidates only within this heading difference, degrees (default 75).
    pub max_heading_deg: f64,
    /// Cost of a frame on no lanelet (default 8: a point 4 sigma off the centerline).
    pub off_cost: f64,
    /// Cost of moving to a lanelet that is not a successor (default 10).
    pub switch_cost: f64,
    /// Cost of leaving or rejoining the lanelets (default 6).
    pub off_switch_cost: f64,
}

impl Default for MatchConfig {
    fn default() -> Self {
        MatchConfig { sigma_m: 1.0, sigma_heading_deg: 30.0, margin_m: 2.0, max_heading_deg: 75.0, off_cost: 8.0, switch_cost: 10.0, off_switch_cost: 6.0 }
    }
}

/// The matched track: a lanelet (or none) per frame, and the lanelet sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct Matched {
    pub track: String,
    pub per_frame: Vec<Option<i64>>,
    /// Consecutive distinct lanelets driven (off-map frames skipped).
    pub sequence: Vec<i64>,
    /// Frames on no lanelet.
    pub off_frames: usize,
}

/// Centerlines prepared for projection, by lanelet id.
pub struct Matcher<'m> {
    map: &'m LaneletMap,
    paths: BTreeMap<i64, FrenetPath>,
    cfg: MatchConfig,
    index: Option<RTree<SegmentBox>>,
}

impl<'m> Matcher<'m> {
    /// The matcher with its spatial index.
    pub fn new(map: &'m LaneletMap, cfg: MatchConfig) -> Matcher<'m> {
        let mut m = Matcher::without_index(map, cfg);
        let mut boxes = Vec::new();
        for (&id, l) in &map.lanelets {
            // Grown a little more than the radius, so rounding never drops a candidate.
            let r = l.width_m / 2.0 + m.cfg.margin_m + 1e-6;
            for w in l.centerline.windows(2) {
                let (lo, hi) = (w[0].inf(&w[1]), w[0].sup(&w[1]));
                boxes.push(SegmentBox::new(Rectangle::from_corners([lo.x - r, lo.y - r], [hi.x + r, hi.y + r]), id));
            }
        }
        m.index = Some(RTree::bulk_load(boxes));
        m
    }

    /// The matcher without a spatial index: every lanelet is checked for every frame
    /// (same results as [`Matcher::new`], slower; for comparison).
    pub fn without_index(map: &'m LaneletMap, cfg: MatchConfig) -> Matcher<'m> {
        let paths = map.lanelets.iter().map(|(&id, l)| (id, FrenetPath::new(l.centerline.clone(), 0.0))).collect();
        Matcher { map, paths, cfg, index: None }
    }

    /// (lanelet, emission cost) of every candidate of one position and heading, in
    /// order of lanelet id.
    fn candidates(&self, pos: Vec2, heading: Vec2) -> Vec<(i64, f64)> {
        let mut out = Vec::new();
        let near: Vec<(i64, &FrenetPath)> = match &self.index {
            Some(tree) => {
                let ids: BTreeSet<i64> = tree.locate_all_at_point([pos.x, pos.y]).map(|b| b.data).collect();
                ids.into_iter().map(|id| (id, &self.paths[&id])).collect()
            }
            None => self.paths.iter().map(|(&id, fp)| (id, fp)).collect(),
        };
        for (id, fp) in near {
            let l = &self.map.lanelets[&id];
            // |d| is the distance to the nearest point of the centerline (ends included).
            let (s, d) = fp.project(pos);
            let dist = d.abs();
            if dist > l.width_m / 2.0 + self.cfg.margin_m {
                continue;
            }
            let dir = crate::math::dir_deg(fp.heading_deg_at(s.clamp(0.0, fp.length_m())));
            let mut dh = angle_between_deg(dir, heading);
            if !l.one_way {
                dh = dh.min(180.0 - dh);
            }
            if dh > self.cfg.max_heading_deg {
                continue;
            }
            let cost = 0.5 * (dist / self.cfg.sigma_m).powi(2) + 0.5 * (dh / self.cfg.sigma_heading_deg).powi(2);
            out.push((id, cost));
        }
        out
    }

    fn transition(&self, from: Option<i64>, to: Option<i64>) -> f64 {
        match (from, to) {
            (None, None) => 0.0,
            (None, Some(_)) | (Some(_), None) => self.cfg.off_switch_cost,
            (Some(a), Some(b)) if a == b || self.map.successors.get(&a).is_some_and(|s| s.contains(&b)) => 0.0,
            _ => self.cfg.switch_cost,
        }
    }

    /// Matches one track (Viterbi over each frame's candidates and *off*).
    pub fn match_track(&self, tr: &Track) -> Matched {
        let mut states: Vec<Vec<(Option<i64>, f64)>> = Vec::with_capacity(tr.frames.len());
        for f in &tr.frames {
            // The recorded yaw, not the velocity columns: the fixture's westbound car
            // has vx = +10 (a speed, not a velocity), and yaw is defined when stopped.
            let heading = Vec2::new(f.psi_rad.cos(), f.psi_rad.sin());
            // The front bumper, as SUMO places a vehicle on a lane and as the replay
            // reports positions: the matched lanelet is the one `s` is measured on.
            let front = f.pos + heading * (tr.length_m / 2.0);
            let mut st: Vec<(Option<i64>, f64)> = self.candidates(front, heading).into_iter().map(|(id, c)| (Some(id), c)).collect();
            st.push((None, self.cfg.off_cost));
            states.push(st);
        }
        // cost[k][i], back[k][i]
        let mut cost: Vec<Vec<f64>> = Vec::with_capacity(states.len());
        let mut back: Vec<Vec<usize>> = Vec::with_capacity(states.len());
        for (k, st) in states.iter().enumerate() {
            if k == 0 {
                cost.push(st.iter().map(|s| s.1).collect());
                back.push(vec![0; st.len()]);
                continue;
            }
            let prev = &states[k - 1];
            let (mut ck, mut bk) = (Vec::with_capacity(st.len()), Vec::with_capacity(st.len()));
            for s in st {
                let (bi, bc) = prev
                    .iter()
                    .enumerate()
                    .map(|(i, p)| (i, cost[k - 1][i] + self.transition(p.0, s.0)))
                    .min_by(|x, y| x.1.total_cmp(&y.1))
                    .unwrap();
                ck.push(bc + s.1);
                bk.push(bi);
            }
            cost.push(ck);
            back.push(bk);
        }
        let mut per_frame = vec![None; states.len()];
        if let Some(last) = cost.last() {
            let mut i = last.iter().enumerate().min_by(|x, y| x.1.total_cmp(y.1)).unwrap().0;
            for k in (0..states.len()).rev() {
                per_frame[k] = states[k][i].0;
                i = back[k][i];
            }
        }
        let mut sequence: Vec<i64> = Vec::new();
        for l in per_frame.iter().flatten() {
            if sequence.last() != Some(l) {
                sequence.push(*l);
            }
        }
        let off_frames = per_frame.iter().filter(|l| l.is_none()).count();
        Matched { track: tr.id.clone(), per_frame, sequence, off_frames }
    }
}
