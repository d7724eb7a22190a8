//! Same seed, same dataset files; and two domains run in parallel worker processes give
//! the same files as run one after the other.
use crate::common;

#[test]
fn same_seed_same_files_and_parallel_equals_sequential() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = common::scenario_with(tmp.path(), "paper.toml", common::TINY_PRESET);
    let nets = tmp.path().join("nets");
    let run = |out: &str, jobs: &str| {
        let out = tmp.path().join(out);
        common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--domain", "FT-1,ZS", "--jobs", jobs, "--out", out.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
        common::tree(&out)
    };
    let seq = run("seq", "1");
    let par = run("par", "2");
    let again = run("again", "2");
    assert!(seq.keys().any(|k| k.ends_with("FT-1/windows.csv")) && seq.keys().any(|k| k.ends_with("ZS/interactions.csv")));
    assert_eq!(seq.keys().collect::<Vec<_>>(), par.keys().collect::<Vec<_>>());
    for (k, v) in &seq {
        assert!(v == &par[k], "{k}: parallel differs from sequential");
        assert!(v == &again[k], "{k}: second run differs");
    }
}
