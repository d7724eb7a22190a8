//! Shared pieces of the property tests (`tests/integration/fuzz_*.rs`): a fixed-seed proptest
//! configuration (so every run tries the same inputs, and a failure is saved under
//! `tests/proptest-regressions/`), and mutations of text and JSON files that start from
//! a valid file, so that most inputs get past the first check.
#![allow(dead_code)]
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngSeed};

/// `cases` inputs from a fixed seed; a failing input is saved (and tried first on every
/// later run) in `tests/proptest-regressions/<name>.txt`.
pub fn config(cases: u32, name: &'static str) -> Config {
    let path: &'static str = Box::leak(format!("tests/proptest-regressions/{name}.txt").into_boxed_str());
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x17_17_17),
        max_shrink_iters: 200,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(path))),
        ..Config::default()
    }
}

/// One edit of a text file.
#[derive(Debug, Clone)]
pub enum TextEdit {
    /// Cut the text at this fraction of its length.
    Truncate(f64),
    /// Replace the byte at this fraction by this one.
    Byte(f64, u8),
    /// Delete the line at this fraction of the lines.
    DeleteLine(f64),
    /// Repeat the line at this fraction of the lines.
    DuplicateLine(f64),
}

pub fn text_edit() -> impl Strategy<Value = TextEdit> {
    prop_oneof![
        (0.0..1.0f64).prop_map(TextEdit::Truncate),
        (0.0..1.0f64, any::<u8>()).prop_map(|(f, b)| TextEdit::Byte(f, b)),
        (0.0..1.0f64).prop_map(TextEdit::DeleteLine),
        (0.0..1.0f64).prop_map(TextEdit::DuplicateLine),
    ]
}

fn at(f: f64, n: usize) -> usize {
    ((f * n as f64) as usize).min(n.saturating_sub(1))
}

/// Applies `e` to `bytes`.
pub fn apply_text(bytes: &[u8], e: &TextEdit) -> Vec<u8> {
    let mut b = bytes.to_vec();
    match *e {
        TextEdit::Truncate(f) => b.truncate(at(f, b.len())),
        TextEdit::Byte(f, x) => {
            if !b.is_empty() {
                let i = at(f, b.len());
                b[i] = x;
            }
        }
        TextEdit::DeleteLine(f) | TextEdit::DuplicateLine(f) => {
            let mut lines: Vec<&[u8]> = bytes.split(|&c| c == b'\n').collect();
            let i = at(f, lines.len());
            if matches!(e, TextEdit::DeleteLine(_)) {
                lines.remove(i);
            } else {
                lines.insert(i, lines[i]);
            }
            b = lines.join(&b'\n');
        }
    }
    b
}

/// A JSON value to put in place of another: wrong types, edge numbers, empty containers.
pub fn json_leaf() -> impl Strategy<Value = serde_json::Value> {
    use serde_json::json;
    prop_oneof![
        Just(json!(null)),
        any::<bool>().prop_map(|b| json!(b)),
        (-3i64..40).prop_map(|i| json!(i)),
        prop_oneof![Just(-1e300), Just(1e300), Just(-0.5), Just(0.0), Just(1e-300), Just(3.5)].prop_map(|f: f64| json!(f)),
        "[a-zA-Z0-9_ -]{0,8}".prop_map(|s| json!(s)),
        Just(json!([])),
        Just(json!({})),
        Just(json!([1, 2])),
    ]
}

/// One edit of a JSON document: the `pick`-th node (in document order, modulo their
/// count) replaced by `leaf`, or removed from its object or array.
#[derive(Debug, Clone)]
pub struct JsonEdit {
    pub pick: usize,
    pub remove: bool,
    pub leaf: serde_json::Value,
}

pub fn json_edit() -> impl Strategy<Value = JsonEdit> {
    (any::<usize>(), prop::bool::weighted(0.25), json_leaf()).prop_map(|(pick, remove, leaf)| JsonEdit { pick, remove, leaf })
}

fn count(v: &serde_json::Value) -> usize {
    1 + match v {
        serde_json::Value::Array(a) => a.iter().map(count).sum(),
        serde_json::Value::Object(o) => o.values().map(count).sum(),
        _ => 0,
    }
}

/// Applies `e` to `v` (the root itself is only ever replaced, never removed).
pub fn apply_json(v: &serde_json::Value, e: &JsonEdit) -> serde_json::Value {
    fn walk(v: &mut serde_json::Value, k: &mut usize, e: &JsonEdit) -> bool {
        // Returns true when `v` is to be removed by its parent.
        if *k == 0 {
            if e.remove {
                return true;
            }
            *v = e.leaf.clone();
            *k = usize::MAX;
            return false;
        }
        *k -= 1;
        match v {
            serde_json::Value::Array(a) => {
                let mut i = 0;
                while i < a.len() && *k != usize::MAX {
                    if walk(&mut a[i], k, e) {
                        a.remove(i);
                        *k = usize::MAX;
                    } else {
                        i += 1;
                    }
                }
            }
            serde_json::Value::Object(o) => {
                let keys: Vec<String> = o.keys().cloned().collect();
                for key in keys {
                    if *k == usize::MAX {
                        break;
                    }
                    if walk(o.get_mut(&key).unwrap(), k, e) {
                        o.remove(&key);
                        *k = usize::MAX;
                    }
                }
            }
            _ => {}
        }
        false
    }
    let mut out = v.clone();
    let mut k = e.pick % count(v);
    if k == 0 {
        return e.leaf.clone();
    }
    walk(&mut out, &mut k, e);
    out
}
