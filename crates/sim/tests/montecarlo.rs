//! Monte Carlo studies: same seed, same bytes; four shards merged give exactly the unsharded
//! study; merge refuses shards that overlap, miss samples or come from another study; drawn
//! values stay inside their ranges.

use proptest::prelude::*;
use sim::montecarlo::{
    merge, rows_from_csv, rows_to_csv, run_samples, summary, Manifest, Row, Shard, ShardData,
    Study, StudySpec,
};
use sim::scenario::{TremorSpec, BUILTINS};
use toml::Value;

/// A small, short study: 8 samples of 2 s, three controllers, every kind of draw.
fn small(seed: u64) -> Study {
    let text = format!(
        r#"name = "small"
scenario = "tawe-tremor"
samples = 8
seed = {seed}
[set]
duration = 2.0
controllers = ["passive", "pd", "mpc"]
[[draw]]
key = "plant.mass_scale"
uniform = [0.7, 1.3]
[[draw]]
key = "plant.sp_coupling"
uniform = [0.7, 1.3]
[[draw]]
key = "tremor.kind"
choice = ["parkinsonian", "essential"]
[[draw]]
key = "tremor.band"
scale = [0.8, 1.2]
[[draw]]
key = "measurement.noise_std"
uniform = [0.0, 0.002]
times = [1.0, 1.0, 10.0, 10.0]
[[draw]]
key = "measurement.delay_steps"
integers = [0, 2]
"#
    );
    let spec = StudySpec::from_toml(&text, "small").unwrap();
    Study::new(spec, BUILTINS[0].1, "built-in `tawe-tremor`", None).unwrap()
}

fn shard(study: &Study, index: usize, count: usize) -> ShardData {
    let s = Shard { index, count };
    let rows = run_samples(study, s.range(study.spec.samples), &|| {}).unwrap();
    // Through the files' text, as `montecarlo merge` reads them.
    let csv = rows_to_csv(&study.drawn_keys(), &rows).unwrap();
    let json = Manifest::new(study, s).unwrap().to_json().unwrap();
    let (drawn_keys, rows) = rows_from_csv(&csv, "samples.csv").unwrap();
    ShardData {
        source: format!("shard-{index}"),
        manifest: Manifest::from_json(&json, "study.json").unwrap(),
        drawn_keys,
        rows,
    }
}

fn files(study: &Study, manifest: &Manifest, rows: &[Row]) -> [String; 3] {
    [
        manifest.to_json().unwrap(),
        rows_to_csv(&study.drawn_keys(), rows).unwrap(),
        serde_json::to_string_pretty(&summary(study, rows).unwrap()).unwrap(),
    ]
}

#[test]
fn four_shards_merged_are_the_unsharded_study_byte_for_byte() {
    let study = small(11);
    let whole = run_samples(&study, 0..8, &|| {}).unwrap();
    assert_eq!(whole.len(), 8 * 3);
    let expected = files(
        &study,
        &Manifest::new(&study, Shard::WHOLE).unwrap(),
        &whole,
    );
    // The same seed gives the same bytes (the shards below recompute every sample too).
    let again = run_samples(&study, 2..4, &|| {}).unwrap();
    assert_eq!(again[..], whole[6..12]);

    let mut shards: Vec<ShardData> = (1..=4).map(|i| shard(&study, i, 4)).collect();
    shards.swap(0, 3);
    let (manifest, keys, rows) = merge(shards.clone()).unwrap();
    assert_eq!(keys, study.drawn_keys());
    let merged_study = manifest.study().unwrap();
    assert_eq!(files(&merged_study, &manifest, &rows), expected);

    // Another seed draws other samples.
    let other = small(12).sample(0).unwrap().0;
    assert_ne!(other.drawn, whole[0].drawn);

    // Overlapping, missing and foreign shards are refused, naming the problem.
    let mut overlap = shards.clone();
    overlap.push(shards[1].clone());
    let e = merge(overlap).unwrap_err().0;
    assert!(e.contains("overlap") && e.contains("shard-"), "{e}");
    let e = merge(shards[..3].to_vec()).unwrap_err().0;
    assert!(e.contains("in no shard") && e.contains("missing"), "{e}");
    let mut foreign = shards.clone();
    let spec = foreign[2].manifest.spec.replace("seed = 11", "seed = 12");
    assert_ne!(spec, foreign[2].manifest.spec);
    foreign[2].manifest.spec = spec;
    let e = merge(foreign).unwrap_err().0;
    assert!(e.contains("not a shard") && e.contains("`spec`"), "{e}");
    let mut cut = shards.clone();
    cut[0].rows.truncate(1);
    let e = merge(cut).unwrap_err().0;
    assert!(e.contains("declares samples"), "{e}");
}

fn number(v: &Value) -> f64 {
    v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn drawn_values_stay_inside_their_ranges(index in 0usize..1_000_000, seed in 0u64..1 << 62) {
        let mut study = Study::builtin("tawe-tremor-mismatch").unwrap().unwrap();
        study.spec.seed = seed;
        let (sample, scenario) = study.sample(index).unwrap();
        let get = |k: &str| &sample.drawn.iter().find(|(key, _)| key == k).unwrap().1;
        for k in ["plant.mass_scale", "plant.inertia_scale", "plant.com_scale", "plant.sp_coupling"] {
            let v = number(get(k));
            prop_assert!((0.7..=1.3).contains(&v), "{k} = {v}");
        }
        let d = number(get("plant.damping_scale"));
        prop_assert!((0.5..=2.0).contains(&d));
        let a = number(get("tremor.amplitude"));
        prop_assert!((0.05..=0.15).contains(&a));
        let delay = get("measurement.delay_steps").as_integer().unwrap();
        prop_assert!((0..=2).contains(&delay));
        let noise = scenario.measurement.noise_std;
        prop_assert!((0.0..=0.002).contains(&noise[0]) && noise[0] == noise[1]);
        prop_assert!((noise[2] - 10.0 * noise[0]).abs() <= 1e-9);
        let nominal = match scenario.tremor {
            TremorSpec::Parkinsonian { .. } => (3.0, 6.0),
            TremorSpec::Essential { .. } => (4.0, 12.0),
            ref t => panic!("drew {t:?}"),
        };
        let (lo, hi) = scenario.tremor_band();
        let factor = lo / nominal.0;
        prop_assert!((0.8 - 1e-5..=1.2 + 1e-5).contains(&factor), "{lo} {hi}");
        prop_assert!((hi / nominal.1 - factor).abs() < 1e-5);
        prop_assert_eq!(scenario.seed, sample.seed);
        prop_assert_eq!(scenario.plant.mass_scale, number(get("plant.mass_scale")));
    }
}
