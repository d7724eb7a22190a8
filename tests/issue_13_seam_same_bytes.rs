//! The simulator seam (issue 13) moved SUMO's lanes, routes and lane positions out of
//! extraction into the SUMO adapter (`sim::sumo`), and time now comes from the step
//! count instead of `getTime`. The issue asks that this lose nothing: the same seeds
//! give the same datasets, byte for byte. The hashes below are the files written by
//! `ctsdg-sim simulate` with the pre-seam code (commit 92a3d50) on the paper domains
//! (roundabout x 3, merge) and the rule sweep (crossing x 4 rules), with the tiny preset.
//! A change that alters a dataset on purpose must say so and update them.
mod common;

const GOLDEN: &[(&str, &str)] = &[
    ("FT-1/domain.json", "edc39de033289f95d47fcd1cb5118822a8dd3dadc996e140da38ee5b4e5bf172"),
    ("FT-1/interactions.csv", "46f9d77bc488447cae64aff28b7c59d959bd3b4c08c3759f61170b8f0dbd0d16"),
    ("FT-1/windows.csv", "c1930e1863aba37d6fa3bf36fa2ee7f672315fb14cf3518e6b99520f8cc34fc1"),
    ("FT-2/domain.json", "5825fa3b95668293a0aa8d5a380f7e5c41679a352181d16e94bf44313dd7950a"),
    ("FT-2/interactions.csv", "2a1e110d8f5d5c9e3fc9f226f5d0629bc1070c8a23a2c940f81a636b8d874493"),
    ("FT-2/windows.csv", "a9699e15e0da443b6b68bd349181561008bdd404344702408cbb0c6b3e5913eb"),
    ("FT-3/domain.json", "5e137822623eedfef7737e4c850736fdf93282e7e0a85f467c10df7b11588f8e"),
    ("FT-3/interactions.csv", "1c96ed713d3110070dbe36fd50988ff94c5715de09e61d06c3740dfcbc2fdca8"),
    ("FT-3/windows.csv", "d6631c4c10b4354bb5c5e53163e13a800634920398d36b49f1657a98539d5a26"),
    ("ZS/domain.json", "6e9e6bde103fe4903150641cdcbe2a5ff04bfe2b38189844f242d147d7f89c48"),
    ("ZS/interactions.csv", "764a6d9f8c5cca17cac297784734c416d48c6402c935e4ec613d5568245e66fb"),
    ("ZS/windows.csv", "f705f32930b7f0d28fe1e561c548588f3c3fe1cdca87274c95c309b05c3c6a61"),
    ("rule-allway_stop/domain.json", "3d0bd7ee024c91791b2cebd19cbe90bb8011baab3d6302a5eced9fadeb24ecba"),
    ("rule-allway_stop/interactions.csv", "68b3f3ab155b5eb8a0a8c12649540c9f249e546c7cd0db949d5a54b8ca65b5a9"),
    ("rule-allway_stop/windows.csv", "3e0b21b13795589077cadb5a6b9bfc1951d5a2d6ad5b954c1cff5ba16f764215"),
    ("rule-priority/domain.json", "fa88f807ee52cf73a6fff23c4abc0cf12936c27d758d8df8ddf37539e5718acc"),
    ("rule-priority/interactions.csv", "7abe32e14be9c0c715c15e50494334773a64e85d4430c253f9b37763d8e310b6"),
    ("rule-priority/windows.csv", "1b4fa30bab67c6f8dd1491cdc0726205be27a4800662206a2a8bad129bcec65b"),
    ("rule-stop/domain.json", "50cc18c433b4aec289d917296fd96e96c597e867347c45418991a382484d7264"),
    ("rule-stop/interactions.csv", "fa73cb2a366239aff627d6572ea7cc9fc5379c0b3fc6d88b4e0e2d1ebe2f7ec1"),
    ("rule-stop/windows.csv", "4d065b218d71eb47fb1f2a1d63341c84a0aa3d5284725f35acefa02bfa6ff406"),
    ("rule-yield/domain.json", "711168454d098096a54f9ac00038292b08ae23aaeb109885e1fc5f4a9d16d9cf"),
    ("rule-yield/interactions.csv", "e07166f5c9af4730adef16efa1c255faf3f5b6ffa22e71fb92c70ad146f5ca0c"),
    ("rule-yield/windows.csv", "1ad3941658656ea2211261c1cd16e2edc9046dcf5307f4da7d0c146efbe760a8"),
];

fn sha256(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn datasets_are_byte_identical_to_the_pre_seam_code() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("data");
    let nets = tmp.path().join("nets");
    for suite in ["paper.toml", "sweep-rule.toml"] {
        let scen = common::scenario_with(tmp.path(), suite, common::TINY_PRESET);
        common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--jobs", "2", "--out", out.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    }
    let mut differ = Vec::new();
    for (file, want) in GOLDEN {
        let got = sha256(&std::fs::read(out.join(file)).unwrap_or_else(|e| panic!("{file}: {e}")));
        if got != *want {
            differ.push(*file);
        }
    }
    assert!(differ.is_empty(), "datasets differ from the pre-seam code: {differ:?}");
}
