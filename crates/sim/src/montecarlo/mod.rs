//! Monte Carlo robustness studies: a base scenario run many times with some of its keys drawn
//! at random (the patient's plant, the tremor, the sensor), each sample with a seed that
//! depends only on the study's seed and the sample's index, so a study can be cut into shards
//! run anywhere and merged into exactly the files of the whole run.
//!
//! * [`StudySpec`] — the study file (TOML) and [`BUILTIN_STUDIES`];
//! * [`Study`] — a checked spec with its base scenario; [`Study::sample`] draws one sample,
//!   [`Study::replay`] gives its `tremor-mpc run` command;
//! * [`run_samples`] — samples in parallel (rayon), one [`Row`] per sample and controller;
//! * [`rows_to_csv`] / [`rows_from_csv`] — `samples.csv`; [`summary`] — `summary.json`;
//! * [`Manifest`], [`Shard`] and [`merge`] — slices of a study and their union.
//!
//! The controllers always keep the nominal model: the drawn `plant.*` keys change the
//! simulated plant only ([`crate::scenario::PlantSpec`]).

mod builtins;
mod draw;
mod merge;
mod rows;
mod spec;
mod summary;

pub use builtins::BUILTIN_STUDIES;
pub use draw::{sample_seed, Sample};
pub use merge::{merge, Manifest, Shard, ShardData, MANIFEST_FORMAT};
pub use rows::{rows_from_csv, rows_to_csv, run_samples, Outcome, Row, SampleMetrics};
pub use spec::{Draw, DrawSpec, StudySpec, MAX_SAMPLES};
pub use summary::summary;

use crate::scenario::BUILTINS;
use crate::Scenario;
use tremor::recording::Recording;

/// A study could not be read, is out of range, or its shards do not fit together.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyError(pub String);

impl core::fmt::Display for StudyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for StudyError {}

/// A checked study: its spec, the base scenario's text and every drawn key's range known to
/// give valid scenarios.
#[derive(Debug, Clone)]
pub struct Study {
    /// The spec.
    pub spec: StudySpec,
    /// The base scenario's TOML text (a built-in's, or the file's).
    pub base_text: String,
    /// Names the base in errors (`built-in `tawe-tremor``, or the file's path).
    pub base_source: String,
    /// The base's recorded tremor, if it has one (read once by the caller).
    pub recording: Option<Recording>,
    /// The drawn keys with their checked kinds, in order.
    draws: Vec<(String, Draw)>,
}

impl Study {
    /// Checks `spec` against its base scenario: the fixed overrides and every end of every
    /// drawn range (each choice, both ends of an interval) must give a valid scenario.
    pub fn new(
        spec: StudySpec,
        base_text: &str,
        base_source: &str,
        recording: Option<Recording>,
    ) -> Result<Self, StudyError> {
        spec.check(&format!("study `{}`", spec.name))?;
        let draws = spec
            .draw
            .iter()
            .enumerate()
            .map(|(i, d)| Ok((d.key.clone(), d.kind(&format!("draw[{i}]"))?)))
            .collect::<Result<Vec<_>, StudyError>>()?;
        let mut study = Study {
            spec,
            base_text: base_text.to_string(),
            base_source: base_source.to_string(),
            recording,
            draws: Vec::new(),
        };
        let seed = study.spec.seed;
        for (key, draw) in &draws {
            let ends: Vec<toml::Value> = match draw {
                Draw::Uniform { lo, hi, times } => [lo, hi]
                    .iter()
                    .map(|v| match times {
                        None => toml::Value::Float(**v),
                        Some(t) => toml::Value::Array(
                            t.iter().map(|m| toml::Value::Float(**v * m)).collect(),
                        ),
                    })
                    .collect(),
                Draw::Integers { lo, hi } => {
                    vec![toml::Value::Integer(*lo), toml::Value::Integer(*hi)]
                }
                Draw::Choice(values) => values.clone(),
                // Scaled values are checked as drawn: they depend on the draws before.
                Draw::Scale { .. } => Vec::new(),
            };
            for end in ends {
                study
                    .scenario_with(&[(key.clone(), end.clone())], seed)
                    .map_err(|e| StudyError(format!("draw `{key}` = {end}: {e}")))?;
            }
        }
        study.draws = draws;
        // Sample 0 checks the scaled keys and the draws together.
        study.sample(0)?;
        Ok(study)
    }

    /// A built-in study by name, with its built-in base scenario.
    pub fn builtin(name: &str) -> Option<Result<Study, StudyError>> {
        let (_, text) = BUILTIN_STUDIES.iter().find(|(n, _)| *n == name)?;
        Some(
            StudySpec::from_toml(text, &format!("built-in study `{name}`")).and_then(|spec| {
                let (base, base_text) = BUILTINS
                    .iter()
                    .find(|(n, _)| *n == spec.scenario)
                    .ok_or_else(|| {
                        StudyError(format!("no built-in scenario `{}`", spec.scenario))
                    })?;
                Study::new(spec, base_text, &format!("built-in `{base}`"), None)
            }),
        )
    }

    /// The controllers each sample runs (the base's, after the fixed overrides).
    pub fn controllers(&self) -> Result<Vec<String>, StudyError> {
        let s: Scenario = self.scenario_with(&[], self.spec.seed)?;
        Ok(s.controllers.iter().map(|c| c.key().to_string()).collect())
    }

    /// The drawn keys, in order.
    pub fn drawn_keys(&self) -> Vec<String> {
        self.draws.iter().map(|(k, _)| k.clone()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(extra: &str) -> Result<Study, StudyError> {
        let text =
            format!("name = \"t\"\nscenario = \"tawe-tremor\"\nsamples = 8\nseed = 5\n{extra}");
        let spec = StudySpec::from_toml(&text, "t.toml")?;
        Study::new(spec, BUILTINS[0].1, "built-in `tawe-tremor`", None)
    }

    #[test]
    fn ranges_the_scenario_rejects_are_errors_naming_the_key_and_its_range() {
        for (extra, needle) in [
            (
                "[[draw]]\nkey = \"plant.mass_scale\"\nuniform = [0.5, 9.0]\n",
                "plant.mass_scale",
            ),
            (
                "[[draw]]\nkey = \"plant.inertai_scale\"\nuniform = [0.5, 1.0]\n",
                "inertai_scale",
            ),
            (
                "[[draw]]\nkey = \"measurement.delay_steps\"\nintegers = [0, 99]\n",
                "delay_steps",
            ),
            (
                "[[draw]]\nkey = \"tremor.kind\"\nchoice = [\"parkinsonian\", \"wobbly\"]\n",
                "wobbly",
            ),
            (
                "[[draw]]\nkey = \"tremor.band\"\nscale = [0.1, 0.2]\n",
                "tremor.band",
            ),
            ("[set]\nduration = 0.5\n", "duration"),
        ] {
            let e = study(extra).unwrap_err().0;
            assert!(e.contains(needle), "{extra}: {e}");
        }
        let e = study("[[draw]]\nkey = \"plant.mass_scale\"\nuniform = [0.5, 9.0]\n")
            .unwrap_err()
            .0;
        assert!(e.contains("allowed range"), "{e}");
    }

    #[test]
    fn every_builtin_study_is_valid_and_replays_through_overrides() {
        for (name, _) in BUILTIN_STUDIES {
            let s = Study::builtin(name).unwrap().unwrap();
            assert_eq!(s.spec.name, name);
            let (sample, scenario) = s.sample(3).unwrap();
            let cmd = s.replay(sample.seed, &sample.drawn);
            assert!(cmd.starts_with(&format!(
                "tremor-mpc run {} --seed {}",
                s.spec.scenario, sample.seed
            )));
            for (key, _) in &sample.drawn {
                assert!(cmd.contains(&format!("{key}=")), "{cmd}");
            }
            assert_eq!(scenario.seed, sample.seed);
        }
        assert!(Study::builtin("nope").is_none());
    }
}
