//! Golden datasets: the same seeds give the same dataset files, byte for byte. The
//! hashes below are the files `ctsdg-sim simulate` writes with the tiny preset on the
//! paper domains (roundabout x 3, merge) and on the rule sweep (crossing x 4 rules).
//! They pin everything between the scenario file and the CSVs: network generation, the
//! SUMO adapter behind the `sim::Backend` seam (lanes, routes, lane positions; time
//! from the step count), extraction with complete foe sets
//! (`tests/integration/complete_foes.rs`) and reading vehicles only up to 30 m past the
//! conflict point (`SumoZone::extraction_only`). A change that alters a dataset on
//! purpose must say so in its commit and update them; a refactoring must leave them.
use crate::common;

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
    ("ZS/domain.json", "f36aefd807c26d1f8efb59e17bbedccece4774d31d6d36496ad7a6f94b7323e3"),
    ("ZS/interactions.csv", "764a6d9f8c5cca17cac297784734c416d48c6402c935e4ec613d5568245e66fb"),
    ("ZS/windows.csv", "f705f32930b7f0d28fe1e561c548588f3c3fe1cdca87274c95c309b05c3c6a61"),
    ("rule-allway_stop/domain.json", "08a8efb4103c1ce1dab67c9e08ed9053dd556f5fdea61b23f0a7c1a52a4564c0"),
    ("rule-allway_stop/interactions.csv", "c996a140370843bc22368fcdeb2f19f03a87aac1a1697db7d2269fd04e76f011"),
    ("rule-allway_stop/windows.csv", "3a106d347a63d12e5e0bcdff008eaeae7af649474b6fe80dbe81967665221825"),
    ("rule-priority/domain.json", "909c7362b61d0186b93c39c0435c1724184466968ee7757f0b8a81784f1cb8fe"),
    ("rule-priority/interactions.csv", "528f8ea8e0b6d787373971844afeaabc06fcebaa820d856fe47efb02e2461418"),
    ("rule-priority/windows.csv", "30955c3b44ff0cdfd7b0994c3e9b21aa8fb71bdddc04b514940722367435a80c"),
    ("rule-stop/domain.json", "ec4dcaea9371ae74b31a683fd94d929792ae2d9606bf858db2f4860c614d3909"),
    ("rule-stop/interactions.csv", "cff7c920b0a962ab55223a4cfd1b524c4557a85cd613889f853429818fe0209d"),
    ("rule-stop/windows.csv", "50ae3c4a1a8826ecea45e904cc27cb250cbd4a6b0918f6aed2aac259bde5bd04"),
    ("rule-yield/domain.json", "d7f8d6b9ef02df24e872c284d9de30064176c619ddab475b53e88b5348e06c6e"),
    ("rule-yield/interactions.csv", "2a4672a919028aad8366ff71f2862d6ef9b49dd30cfb43f2ed35cc21865b0645"),
    ("rule-yield/windows.csv", "23279d30847d44f50148533895416b9cee09320fc0f0b0d34f2e49cd401e56d6"),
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
            differ.push(format!("{file} (now {got})"));
        }
    }
    assert!(differ.is_empty(), "datasets differ from the pre-seam code: {differ:?}");
}
