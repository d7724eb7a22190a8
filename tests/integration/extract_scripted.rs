//! Extraction case by case, without SUMO: the scripted backend (`sim::scripted`)
//! replays hand-written tracks through the seam, and each test checks one rule of
//! `extract` (trigger, label and its tie rule, and each filter: interactive, third
//! vehicle, front vehicle, observed over the whole window, resolve) against figures
//! worked out by hand from the tracks.
//!
//! Every track below moves in whole metres per step (v = 10 m/s at 0.1 s steps), so
//! the crossing times are exact: a vehicle entering at step 1 at `s0` is at
//! `s0 + (n - 1) * v * 0.1` at step `n`, time `n * 0.1` s.
use ctsdg_sim::sample::{Label, Sample, WINDOW_STEPS};
use ctsdg_sim::extract::{Counts, ExtractConfig, Extractor};
use ctsdg_sim::math::Vec2;
use ctsdg_sim::sim::scripted::{ScriptTrack, Scripted};
use ctsdg_sim::sim::{Backend, PathId};

/// Runs the tracks to the end of their demand (at most 300 s) with default extraction.
fn run(tracks: Vec<ScriptTrack>) -> (Vec<Sample>, Counts) {
    let mut sim = Scripted::new(0.1, tracks);
    let mut ex = Extractor::new(Vec2::zeros(), ExtractConfig::default(), "S", 100);
    let mut obs = Vec::new();
    for _ in 0..3000 {
        let t = sim.step().unwrap();
        obs.clear();
        sim.observe(&mut obs).unwrap();
        ex.step(t, &obs);
        if !sim.demand_left().unwrap() {
            break;
        }
    }
    ex.into_samples()
}

fn rejected(c: &Counts) -> [u64; 5] {
    [c.rejected_not_interactive, c.rejected_not_observed, c.rejected_late, c.rejected_crossed_between, c.rejected_unresolved]
}

#[test]
fn a_first_is_pass_with_the_window_cut_at_the_trigger() {
    // A: -60 m at 10 m/s crosses at step 61 (6.1 s); B: -80 m crosses at 8.1 s.
    let (s, c) = run(vec![ScriptTrack::constant("a", PathId::A, 1, -60.0, 10.0), ScriptTrack::constant("b", PathId::B, 1, -80.0, 10.0)]);
    assert_eq!(s.len(), 1, "{c:?}");
    let x = &s[0];
    assert_eq!((x.veh_a.as_str(), x.veh_b.as_str(), x.label), ("a", "b", Label::Pass));
    assert_eq!((x.t_cross_a_s, x.t_cross_b_s), (6.1, 8.1));
    // The trigger: A's TTA = 20 m / 10 m/s = 2 s = trigger_tta_s at step 41.
    assert_eq!((x.window_end_s, x.window_end_tta_s), (4.1, 2.0));
    assert_eq!(x.window.len(), WINDOW_STEPS);
    let (first, last) = (&x.window[0], &x.window[WINDOW_STEPS - 1]);
    assert_eq!((first.t_s, first.s_a_m, first.s_b_m), (3.2, -29.0, -49.0));
    assert_eq!((last.t_s, last.s_a_m, last.s_b_m, last.v_a_mps), (4.1, -20.0, -40.0, 10.0));
    assert_eq!((c.candidates, c.found, rejected(&c)), (1, [0, 1], [0; 5]));
}

#[test]
fn b_first_is_yield_and_a_tie_is_yield() {
    let (s, _) = run(vec![ScriptTrack::constant("a", PathId::A, 1, -80.0, 10.0), ScriptTrack::constant("b", PathId::B, 1, -60.0, 10.0)]);
    assert_eq!(s.iter().map(|x| x.label).collect::<Vec<_>>(), vec![Label::Yield]);
    // Both reach the conflict point in the same instant: the label is yield.
    let (s, _) = run(vec![ScriptTrack::constant("a", PathId::A, 1, -60.0, 10.0), ScriptTrack::constant("b", PathId::B, 1, -60.0, 10.0)]);
    assert_eq!(s.len(), 1);
    assert_eq!((s[0].t_cross_a_s, s[0].t_cross_b_s, s[0].label), (6.1, 6.1, Label::Yield));
}

#[test]
fn arrival_gap_above_the_limit_is_not_interactive() {
    // A crosses at 6.1 s, B at 15.1 s: 9 s apart, more than max_arrival_gap_s = 5.
    let (s, c) = run(vec![ScriptTrack::constant("a", PathId::A, 1, -60.0, 10.0), ScriptTrack::constant("b", PathId::B, 1, -150.0, 10.0)]);
    assert!(s.is_empty());
    assert_eq!(rejected(&c), [1, 0, 0, 0, 0]);
    // 4.9 s apart is interactive.
    let (s, _) = run(vec![ScriptTrack::constant("a", PathId::A, 1, -60.0, 10.0), ScriptTrack::constant("b", PathId::B, 1, -109.0, 10.0)]);
    assert_eq!(s.len(), 1);
}

#[test]
fn a_third_vehicle_crossing_between_rejects_the_pair() {
    // c follows a on path A and crosses at 7.6 s, between a (6.1 s) and b (8.1 s): the
    // pair (a, b) is rejected. Once a has crossed, c is path A's front vehicle with a
    // TTA of exactly 1.5 s (not late), so (c, b) is the pair that is kept.
    let (s, c) = run(vec![
        ScriptTrack::constant("a", PathId::A, 1, -60.0, 10.0),
        ScriptTrack::constant("b", PathId::B, 1, -80.0, 10.0),
        ScriptTrack::constant("c", PathId::A, 1, -75.0, 10.0),
    ]);
    assert_eq!(rejected(&c), [0, 0, 0, 1, 0]);
    assert_eq!(s.len(), 1);
    assert_eq!((s[0].veh_a.as_str(), s[0].veh_b.as_str(), s[0].label, s[0].t_cross_a_s), ("c", "b", Label::Pass, 7.6));
}

#[test]
fn a_front_vehicle_of_another_route_blocks_the_trigger() {
    // x drives ahead of a on path A's lanes but turns off 5 m before the conflict
    // point (its route follows no path). While it is a's front vehicle, (a, b) is no
    // candidate; when it leaves (at step 47) a's TTA is 1.4 s, below the tolerance band
    // (2 - 0.5 s): the pair is late.
    let mut x = ScriptTrack::constant("x", PathId::A, 1, -50.0, 10.0);
    x.route_path = None;
    x.exit_s_m = -5.0;
    let (s, c) = run(vec![ScriptTrack::constant("a", PathId::A, 1, -60.0, 10.0), ScriptTrack::constant("b", PathId::B, 1, -80.0, 10.0), x]);
    assert!(s.is_empty());
    assert_eq!((c.candidates, rejected(&c)), (1, [0, 0, 1, 0, 0]));
    assert_eq!(c.vehicles_seen, 3);
}

#[test]
fn a_vehicle_unseen_within_the_window_is_not_observed() {
    // a is not reported at step 38, inside the 10 steps before the trigger (step 41).
    let mut a = ScriptTrack::constant("a", PathId::A, 1, -60.0, 10.0);
    a.hidden_steps = vec![38];
    let (s, c) = run(vec![a.clone(), ScriptTrack::constant("b", PathId::B, 1, -80.0, 10.0)]);
    assert!(s.is_empty());
    assert_eq!(rejected(&c), [0, 1, 0, 0, 0]);
    // Unseen before the window (step 30): the window is whole and the pair is kept.
    a.hidden_steps = vec![30];
    let (s, _) = run(vec![a, ScriptTrack::constant("b", PathId::B, 1, -80.0, 10.0)]);
    assert_eq!(s.len(), 1);
}

#[test]
fn a_pair_whose_vehicle_leaves_before_crossing_is_unresolved() {
    // b (5 m/s from -30 m) reaches TTA 2 s with a at step 41, then leaves the road at
    // s > -5 m (step 52), before either has crossed.
    let mut b = ScriptTrack::constant("b", PathId::B, 1, -30.0, 5.0);
    b.exit_s_m = -5.0;
    let (s, c) = run(vec![ScriptTrack::constant("a", PathId::A, 1, -60.0, 10.0), b]);
    assert!(s.is_empty());
    assert_eq!((c.candidates, rejected(&c)), (1, [0, 0, 0, 0, 1]));
}

#[test]
fn a_stopped_vehicle_uses_the_speed_floor_in_its_tta() {
    // b waits 10 m before the conflict point (speed 0): its TTA is 10 m / 1 m/s floor =
    // 10 s, so the trigger comes from a (2 s at step 41); b drives off at 10 m/s from
    // step 72 and crosses at step 81, after a.
    let mut b = ScriptTrack::constant("b", PathId::B, 1, -10.0, 0.0);
    b.speeds_mps = [vec![0.0; 70], vec![10.0]].concat();
    let (s, _) = run(vec![ScriptTrack::constant("a", PathId::A, 1, -60.0, 10.0), b]);
    assert_eq!(s.len(), 1);
    assert_eq!((s[0].window_end_s, s[0].window_end_tta_s, s[0].label), (4.1, 2.0, Label::Pass));
    assert_eq!((s[0].t_cross_a_s, s[0].t_cross_b_s), (6.1, 8.1));
}

#[test]
fn a_foe_crossing_between_rejects_the_pair() {
    // f's route crosses the conflict area on neither path (turning traffic); it passes
    // the point at 7.1 s, between a (6.1 s) and b (8.1 s). It never pairs.
    let mut f = ScriptTrack::constant("f", PathId::B, 1, -70.0, 10.0);
    f.foe = true;
    let (s, c) = run(vec![ScriptTrack::constant("a", PathId::A, 1, -60.0, 10.0), ScriptTrack::constant("b", PathId::B, 1, -80.0, 10.0), f.clone()]);
    assert!(s.is_empty(), "{s:?}");
    assert_eq!((c.candidates, rejected(&c)), (1, [0, 0, 0, 1, 0]));
    // Passing after b (9.1 s), it does not matter.
    f.s0_m = -90.0;
    let (s, _) = run(vec![ScriptTrack::constant("a", PathId::A, 1, -60.0, 10.0), ScriptTrack::constant("b", PathId::B, 1, -80.0, 10.0), f]);
    assert_eq!(s.len(), 1);
}

#[test]
fn a_vehicle_on_another_lane_is_neither_front_nor_third() {
    // n drives on path B's second lane (d = 3.2 m, outside the conflict area's band)
    // ahead of b and passes s = 0 at 7.1 s: b stays B's front vehicle, and n's passing
    // is no crossing of the conflict point.
    let mut n = ScriptTrack::constant("n", PathId::B, 1, -70.0, 10.0);
    n.d_m = 3.2;
    let (s, c) = run(vec![ScriptTrack::constant("a", PathId::A, 1, -60.0, 10.0), ScriptTrack::constant("b", PathId::B, 1, -80.0, 10.0), n]);
    assert_eq!(s.len(), 1, "{c:?}");
    assert_eq!((s[0].veh_b.as_str(), s[0].label), ("b", Label::Pass));
}
