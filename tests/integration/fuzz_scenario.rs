//! Property tests of the scenario parser and validator: each input is one of
//! the committed scenario files with a few edits (a value replaced by a wrong type, an
//! out-of-range, NaN, infinite or huge number, or removed; a line deleted, repeated or
//! cut; a byte changed). Every input gives either a suite whose every domain builds its
//! plain network and routes (pure Rust, no netconvert), or one error naming the file,
//! never a panic.
use crate::fuzz_support;
use fuzz_support::*;
use proptest::prelude::*;
use std::path::{Path, PathBuf};

const FILES: &[&str] = &["paper.toml", "bench-sim.toml", "sweep-angle.toml", "sweep-rule.toml", "sweep-speed.toml"];

fn file(i: usize) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(FILES[i])
}

/// The file as a JSON tree (TOML has no null; its dates do not occur here).
fn as_json(i: usize) -> serde_json::Value {
    let t: toml::Table = std::fs::read_to_string(file(i)).unwrap().parse().unwrap();
    serde_json::to_value(t).unwrap()
}

/// A number literal TOML reads but JSON cannot hold.
fn toml_number() -> impl Strategy<Value = &'static str> {
    prop_oneof![Just("nan"), Just("inf"), Just("-inf"), Just("1e308"), Just("-1e308"), Just("0"), Just("-1")]
}

/// Replaces the `k`-th number after `= `, `[` or `, ` (modulo their count) by `lit`.
fn replace_number(text: &str, k: usize, lit: &str) -> String {
    let b = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = (b[i].is_ascii_digit() || b[i] == b'-') && i >= 1 && matches!(b[i - 1], b' ' | b'[' | b'=');
        if starts {
            let j = (i + 1..b.len()).find(|&j| !(b[j].is_ascii_alphanumeric() || matches!(b[j], b'.' | b'+' | b'-' | b'_'))).unwrap_or(b.len());
            spans.push((i, j));
            i = j;
        } else {
            i += 1;
        }
    }
    if spans.is_empty() {
        return text.to_string();
    }
    let (s, e) = spans[k % spans.len()];
    format!("{}{lit}{}", &text[..s], &text[e..])
}

fn check(text: &str, path: &Path) -> Result<(), TestCaseError> {
    match ctsdg_sim::scenario::parse(text, path) {
        Ok(suite) => {
            prop_assert!(!suite.domains.is_empty());
            for d in &suite.domains {
                prop_assert!(d.intersect_angle_deg.is_finite() && d.path_length_m.is_finite() && d.speed_limit_mps.is_finite(), "{}", d.name);
                let plain = d.topology.build(&d.topology_params());
                let routes = ctsdg_sim::netgen::xml_routes(d, &plain);
                prop_assert!(routes.contains("<routes"), "{}", d.name);
            }
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.contains(&path.display().to_string()), "the error names no file: {}", msg);
            prop_assert_eq!(msg.lines().count(), 1, "one line: {}", msg);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(400, "fuzz_scenario"))]

    #[test]
    fn edited_scenarios_parse_to_a_buildable_suite_or_one_error(
        i in 0..FILES.len(),
        edits in prop::collection::vec(json_edit(), 0..3),
        number in prop::option::of((any::<usize>(), toml_number())),
        text in prop::option::of(text_edit()),
    ) {
        let mut v = as_json(i);
        for e in &edits {
            v = apply_json(&v, e);
        }
        // A JSON null has no TOML form: such an edit removes the value instead.
        let Ok(table) = serde_json::from_value::<toml::Value>(strip_nulls(v)) else { return Ok(()) };
        let Ok(mut src) = toml::to_string(&table) else { return Ok(()) };
        if let Some((k, lit)) = number {
            src = replace_number(&src, k, lit);
        }
        if let Some(t) = &text {
            src = String::from_utf8_lossy(&apply_text(src.as_bytes(), t)).into_owned();
        }
        check(&src, &file(i))?;
    }
}

fn strip_nulls(v: serde_json::Value) -> serde_json::Value {
    match v {
        serde_json::Value::Object(o) => serde_json::Value::Object(o.into_iter().filter(|(_, x)| !x.is_null()).map(|(k, x)| (k, strip_nulls(x))).collect()),
        serde_json::Value::Array(a) => serde_json::Value::Array(a.into_iter().filter(|x| !x.is_null()).map(strip_nulls).collect()),
        x => x,
    }
}

#[test]
fn every_committed_scenario_parses_and_builds() {
    for i in 0..FILES.len() {
        let text = toml::to_string(&std::fs::read_to_string(file(i)).unwrap().parse::<toml::Table>().unwrap()).unwrap();
        check(&text, &file(i)).unwrap();
        assert!(ctsdg_sim::scenario::parse(&text, &file(i)).is_ok(), "{}", FILES[i]);
    }
    assert_eq!(replace_number("a = 12\nb = [1, 2.5]\n", 2, "nan"), "a = 12\nb = [1, nan]\n");
}

/// The first input this test found: a NaN roundabout leg panicked in
/// `RoundaboutSpec::sorted_legs` (`position(..).unwrap()`: NaN equals nothing).
#[test]
fn a_nan_roundabout_leg_is_an_error_naming_the_field() {
    let text = std::fs::read_to_string(file(0)).unwrap();
    assert!(text.contains("legs_deg = [0, 90, 180, 270]"), "the paper file changed; update this test");
    let bad = text.replacen("legs_deg = [0, 90, 180, 270]", "legs_deg = [nan, 90, 180, 270]", 1);
    let e = ctsdg_sim::scenario::parse(&bad, &file(0)).unwrap_err().to_string();
    assert!(e.contains("topology.legs_deg: must be finite angles in degrees, got NaN"), "{e}");
}
