//! End-to-end tests of `tremor-mpc montecarlo`: four shards merged give every file of the
//! unsharded study byte for byte (figures included); merge and bad studies fail naming the
//! problem.

mod common;

use common::{cli, fail, succeed, temp_path};
use std::path::{Path, PathBuf};

const STUDY: &str = r#"name = "tiny"
scenario = "tawe-tremor"
samples = 6
seed = 9
[set]
duration = 2.0
controllers = ["passive", "mpc"]
[[draw]]
key = "plant.com_scale"
uniform = [0.7, 1.3]
[[draw]]
key = "tremor.amplitude"
uniform = [0.05, 0.15]
[[draw]]
key = "measurement.delay_steps"
integers = [0, 2]
"#;

const FILES: [&str; 6] = [
    "samples.csv",
    "summary.json",
    "study.json",
    "worst.md",
    "reduction.png",
    "reduction.svg",
];

fn study_file(name: &str, text: &str) -> PathBuf {
    let path = temp_path(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn run(spec: &Path, out: &Path, shard: Option<&str>) {
    let mut cmd = cli();
    cmd.arg("montecarlo").arg(spec).arg("--out").arg(out);
    if let Some(s) = shard {
        cmd.args(["--shard", s]);
    }
    succeed(&mut cmd);
}

#[test]
fn four_shards_merged_give_the_files_of_the_whole_study() {
    let spec = study_file("tiny.toml", STUDY);
    let whole = temp_path("mc-whole");
    run(&spec, &whole, None);
    let shards: Vec<PathBuf> = (1..=4)
        .map(|i| {
            let dir = temp_path(&format!("mc-shard-{i}"));
            run(&spec, &dir, Some(&format!("{i}/4")));
            dir
        })
        .collect();
    let merged = temp_path("mc-merged");
    succeed(
        cli()
            .args(["montecarlo", "merge"])
            .args(shards.iter().rev())
            .arg("--out")
            .arg(&merged),
    );
    for f in FILES {
        let (a, b) = (
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(merged.join(f)).unwrap(),
        );
        assert!(
            a == b,
            "{f} differs between the whole study and the merged shards"
        );
    }
    let summary = std::fs::read_to_string(whole.join("summary.json")).unwrap();
    assert!(summary.contains("\"p5\"") && summary.contains("tremor-mpc run tawe-tremor --seed"));
    assert!(!summary.contains("wall"), "no timings in summary.json");

    // Overlapping and missing shards, an existing --out, and a bad study are refused.
    let out = temp_path("mc-bad-merge");
    let e = fail(
        cli()
            .args(["montecarlo", "merge"])
            .args([&shards[0], &shards[1], &shards[1], &shards[2], &shards[3]])
            .arg("--out")
            .arg(&out),
    );
    assert!(e.contains("overlap"), "{e}");
    let e = fail(
        cli()
            .args(["montecarlo", "merge"])
            .args(&shards[..3])
            .arg("--out")
            .arg(&out),
    );
    assert!(e.contains("in no shard"), "{e}");
    let e = fail(cli().arg("montecarlo").arg(&spec).arg("--out").arg(&whole));
    assert!(e.contains("--force"), "{e}");
    let bad = study_file("bad.toml", &STUDY.replace("[0.7, 1.3]", "[0.7, 9.0]"));
    let e = fail(cli().arg("montecarlo").arg(&bad).arg("--out").arg(&out));
    assert!(
        e.contains("plant.com_scale") && e.contains("allowed range"),
        "{e}"
    );
}
