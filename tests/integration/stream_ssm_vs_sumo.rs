//! The safety measures computed in Rust from the observed tracks (`stream::ssm`) against
//! SUMO's own SSM device and tripinfo on the same runs (`stream --sumo-ssm`).
//!
//! What can honestly agree, and is asserted (measured on 2026-12-15: FT-3 with a blind
//! always-pass reactive vehicle, which makes collisions happen, 600 s; the 90-degree yield crossing of
//! `sweep-rule.toml`, 900 s):
//! - **collisions**: every pair SUMO's device reports as a collision (type 111) among
//!   the zone's vehicles is a footprint overlap here (13 of 13); footprints may find a
//!   few more (17), grazing contacts inside the junction that SUMO's check misses;
//! - **conflict pairs** (a path-A and a path-B vehicle) with min TTC < 3 s: nearly the
//!   same set (Jaccard 0.78 default, 0.88 reactive). SUMO puts the merge point at the
//!   end of the junction's internal lanes, here it is where the paths join (a few
//!   metres earlier), so TTC here is a little lower in the default run (median 0.39 s);
//!   with collisions ahead it is the same (median 0.015 s);
//! - **PET** on the crossing (SUMO computes PET only for crossings): the same within
//!   0.06 s for the pairs both report;
//! - **time loss** of the path-A vehicles: here only over the observed stretch, SUMO over
//!   the whole trip (the ring's other junctions too): means 1.1-1.2 s apart on FT-3,
//!   0.001 s on the crossing; correlation 0.92-0.99.
use crate::common;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

#[derive(Default, Debug)]
struct SumoPair {
    ttc: Option<f64>,
    pet: Option<f64>,
    collision: bool,
}

fn sumo_ssm(path: &Path) -> BTreeMap<(String, String), SumoPair> {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let mut out: BTreeMap<(String, String), SumoPair> = BTreeMap::new();
    for c in doc.descendants().filter(|n| n.has_tag_name("conflict")) {
        let (a, b) = (c.attribute("ego").unwrap().to_string(), c.attribute("foe").unwrap().to_string());
        let k = if a <= b { (a, b) } else { (b, a) };
        let child = |tag: &str| c.children().find(|n| n.has_tag_name(tag)).unwrap();
        let num = |tag: &str| child(tag).attribute("value").and_then(|v| v.parse::<f64>().ok());
        let e = out.entry(k).or_default();
        if let Some(x) = num("minTTC") {
            e.ttc = Some(e.ttc.map_or(x, |m: f64| m.min(x)));
        }
        if let Some(x) = num("PET") {
            e.pet = Some(e.pet.map_or(x, |m: f64| m.min(x)));
        }
        e.collision |= child("minTTC").attribute("type") == Some("111");
    }
    out
}

fn sumo_time_loss(path: &Path) -> HashMap<String, f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    doc.descendants().filter(|n| n.has_tag_name("tripinfo")).map(|n| (n.attribute("id").unwrap().to_string(), n.attribute("timeLoss").unwrap().parse().unwrap())).collect()
}

struct Mine {
    route: HashMap<String, String>,
    /// Unordered pair -> (kind, min TTC, PET, collision).
    pairs: BTreeMap<(String, String), (String, Option<f64>, Option<f64>, bool)>,
    loss: Vec<(String, String, f64)>,
}

fn mine(path: &Path) -> Mine {
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut route = HashMap::new();
    let mut loss = Vec::new();
    for v in j["vehicles"].as_array().unwrap() {
        let (id, p) = (v["id"].as_str().unwrap().to_string(), v["route_path"].as_str().unwrap().to_string());
        loss.push((id.clone(), p.clone(), v["time_loss_s"].as_f64().unwrap()));
        route.insert(id, p);
    }
    let mut pairs = BTreeMap::new();
    for e in j["encounters"].as_array().unwrap() {
        let (a, b) = (e["veh"][0].as_str().unwrap().to_string(), e["veh"][1].as_str().unwrap().to_string());
        let k = if a <= b { (a, b) } else { (b, a) };
        pairs.insert(k, (e["kind"].as_str().unwrap().to_string(), e["min_ttc_s"].as_f64(), e["pet_s"].as_f64(), e["collision"].as_bool().unwrap()));
    }
    Mine { route, pairs, loss }
}

fn stream(scenario: &Path, domain: &str, dur: &str, out: &Path, nets: &Path) {
    common::run_bin(&["stream", scenario.to_str().unwrap(), "--domain", domain, "--constant", "pass", "--react", "--react-policy", "blind", "--sumo-ssm", "--duration", dur, "--out", out.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
}

fn pearson(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let cov: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let (vx, vy): (f64, f64) = (x.iter().map(|a| (a - mx).powi(2)).sum(), y.iter().map(|b| (b - my).powi(2)).sum());
    cov / (vx * vy).sqrt()
}

/// Path-A time loss here against SUMO's tripinfo: (mean here, mean SUMO, correlation).
fn time_loss_agreement(m: &Mine, tl: &HashMap<String, f64>) -> (f64, f64, f64) {
    let (x, y): (Vec<f64>, Vec<f64>) = m.loss.iter().filter(|(_, p, _)| p == "A").map(|(id, _, l)| (*l, *tl.get(id).unwrap_or_else(|| panic!("{id} not in tripinfo (write-unfinished)")))).unzip();
    assert!(x.len() >= 15, "{} path-A vehicles", x.len());
    (x.iter().sum::<f64>() / x.len() as f64, y.iter().sum::<f64>() / y.len() as f64, pearson(&x, &y))
}

#[test]
fn roundabout_collisions_ttc_and_time_loss_agree_with_sumos_ssm_device_and_tripinfo() {
    let tmp = tempfile::tempdir().unwrap();
    let (nets, out) = (tmp.path().join("nets"), tmp.path().join("ft3"));
    stream(&common::scenario("paper.toml"), "FT-3", "600", &out, &nets);
    for mode in ["default", "react-0"] {
        let m = mine(&out.join(format!("safety-{mode}.json")));
        let s = sumo_ssm(&out.join(format!("ssm-{mode}.xml")));
        let zone = |k: &(String, String)| m.route.contains_key(&k.0) && m.route.contains_key(&k.1);
        // Collisions: SUMO's are all found.
        let sc: BTreeSet<_> = s.iter().filter(|(k, v)| v.collision && zone(k)).map(|(k, _)| k.clone()).collect();
        let mc: BTreeSet<_> = m.pairs.iter().filter(|(_, v)| v.3).map(|(k, _)| k.clone()).collect();
        if mode == "react-0" {
            assert!(sc.len() >= 5, "the blind always-pass run should collide: {sc:?}");
        }
        assert!(sc.is_subset(&mc), "{mode}: SUMO collisions not found here: {:?}", sc.difference(&mc).collect::<Vec<_>>());
        assert!(mc.len() <= sc.len() + (sc.len() / 2).max(5), "{mode}: {} footprint collisions against SUMO's {}", mc.len(), sc.len());
        // Conflict pairs (path A x path B) with min TTC < 3 s.
        let ab = |k: &(String, String)| {
            let r = [m.route.get(&k.0).map(String::as_str), m.route.get(&k.1).map(String::as_str)];
            r == [Some("A"), Some("B")] || r == [Some("B"), Some("A")]
        };
        let s3: BTreeSet<_> = s.iter().filter(|(k, v)| ab(k) && v.ttc.is_some_and(|x| x < 3.0)).map(|(k, _)| k.clone()).collect();
        let m3: BTreeSet<_> = m.pairs.iter().filter(|(k, v)| ab(k) && v.1.is_some_and(|x| x < 3.0)).map(|(k, _)| k.clone()).collect();
        let jaccard = s3.intersection(&m3).count() as f64 / s3.union(&m3).count().max(1) as f64;
        assert!(s3.len() >= 5, "{mode}: only {} SUMO conflicts: the run is too quiet to compare", s3.len());
        assert!(jaccard >= 0.7, "{mode}: TTC < 3 s pairs: Jaccard {jaccard:.2}; SUMO only {:?}, here only {:?}", s3.difference(&m3).collect::<Vec<_>>(), m3.difference(&s3).collect::<Vec<_>>());
        let mut d: Vec<f64> = s3.intersection(&m3).map(|k| m.pairs[k].1.unwrap() - s[k].ttc.unwrap()).collect();
        d.sort_by(f64::total_cmp);
        let med = d[d.len() / 2].abs();
        assert!(med <= 0.5 && d.last().unwrap() <= &0.5, "{mode}: min TTC here minus SUMO's: {d:?}");
        // Time loss of path-A vehicles, unfinished trips included on both sides.
        let (here, sumo, r) = time_loss_agreement(&m, &sumo_time_loss(&out.join(format!("tripinfo-{mode}.xml"))));
        assert!((here - sumo).abs() <= 2.0 && r >= 0.8, "{mode}: mean time loss {here:.2} s here, {sumo:.2} s SUMO; r = {r:.3}");
    }
}

#[test]
fn crossing_pet_and_time_loss_agree_with_sumos_ssm_device_and_tripinfo() {
    let tmp = tempfile::tempdir().unwrap();
    let (nets, out) = (tmp.path().join("nets"), tmp.path().join("cross"));
    stream(&common::scenario("sweep-rule.toml"), "rule-yield", "900", &out, &nets);
    let mut n_pet = 0;
    for mode in ["default", "react-0"] {
        let m = mine(&out.join(format!("safety-{mode}.json")));
        let s = sumo_ssm(&out.join(format!("ssm-{mode}.xml")));
        let with_pet: Vec<_> = s.iter().filter(|(k, v)| v.pet.is_some() && m.route.contains_key(&k.0) && m.route.contains_key(&k.1)).collect();
        let close = with_pet.iter().filter(|(k, v)| m.pairs.get(*k).and_then(|x| x.2).is_some_and(|p| (p - v.pet.unwrap()).abs() <= 0.1)).count();
        assert!(close as f64 >= 0.75 * with_pet.len() as f64, "{mode}: {close} of {} SUMO PETs matched within 0.1 s: {with_pet:?}", with_pet.len());
        n_pet += with_pet.len();
        let (here, sumo, r) = time_loss_agreement(&m, &sumo_time_loss(&out.join(format!("tripinfo-{mode}.xml"))));
        assert!((here - sumo).abs() <= 0.5 && r >= 0.95, "{mode}: mean time loss {here:.2} s here, {sumo:.2} s SUMO; r = {r:.3}");
    }
    assert!(n_pet >= 5, "only {n_pet} SUMO PETs to compare");
}
