//! The library's modules used to import each other (algorithms <-> model
//! through their error types, scenario <-> extract <-> topology, model::store <->
//! model::train, extract <-> netgen). `scripts/import_cycles.py` lists every cycle
//! among top-level modules and among sibling submodules; this keeps the count at zero.
use std::process::Command;

#[test]
fn the_library_has_no_import_cycles() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = Command::new("python3").arg(format!("{root}/scripts/import_cycles.py")).arg(format!("{root}/src")).output().expect("python3 runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "import cycles:\n{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("no import cycles"), "{text}");
}

#[test]
fn the_checker_finds_a_planted_cycle() {
    let dir = std::env::temp_dir().join(format!("ctsdg-cycles-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("a")).unwrap();
    std::fs::write(dir.join("a/mod.rs"), "pub mod x;\npub mod y;\nuse crate::b::{self, Thing};\n").unwrap();
    std::fs::write(dir.join("a/x.rs"), "use super::y::Y;\n").unwrap();
    std::fs::write(dir.join("a/y.rs"), "//! uses crate::b only in a comment\nuse super::x::{X, Z as W};\n").unwrap();
    std::fs::write(dir.join("b.rs"), "fn f() -> crate::a::x::X { todo!() }\n").unwrap();
    std::fs::write(dir.join("c.rs"), "use crate::b::Thing;\n").unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let out = Command::new("python3").arg(format!("{root}/scripts/import_cycles.py")).arg(&dir).output().expect("python3 runs");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    std::fs::remove_dir_all(&dir).ok();
    assert!(!out.status.success(), "{text}");
    assert!(text.contains("cycle among top-level modules: a <-> b"), "{text}");
    assert!(text.contains("cycle among sibling submodules: a::x <-> a::y"), "{text}");
    assert!(!text.lines().any(|l| l.contains("<-> c") || l.trim_start().starts_with("c ->")), "c imports b one way only: {text}");
}
