//! Drawing one sample: its seed from the study's seed and its index only (so any slice of the
//! study can be computed alone), its values in the spec's order, its scenario, and the `run`
//! command that replays it.

use super::spec::Draw;
use super::{Study, StudyError};
use crate::scenario::Override;
use crate::Scenario;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use toml::Value;

/// One sample's seed: a SplitMix64 mix of the study's seed and the sample's index, kept to 63
/// bits (a TOML integer, so `run --seed` takes it).
pub fn sample_seed(base: u64, index: usize) -> u64 {
    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    mix(base ^ mix(index as u64)) >> 1
}

/// A number rounded to 6 significant digits, so values and replay commands stay readable and
/// the command gives the very value the study used.
fn round6(v: f64) -> f64 {
    format!("{v:.5e}").parse().unwrap_or(v)
}

/// `v` (a number or an array of numbers) times `factor`, rounded.
fn scaled(v: &Value, factor: f64) -> Option<Value> {
    match v {
        Value::Float(x) => Some(Value::Float(round6(x * factor))),
        Value::Integer(x) => Some(Value::Float(round6(*x as f64 * factor))),
        Value::Array(a) => a
            .iter()
            .map(|x| scaled(x, factor))
            .collect::<Option<Vec<_>>>()
            .map(Value::Array),
        _ => None,
    }
}

/// The value of dotted `key` in the resolved scenario `s`; `tremor.band`, when the scenario
/// leaves it to the tremor's kind, is that kind's band.
fn current(s: &Scenario, key: &str) -> Result<Value, StudyError> {
    let table = toml::Table::try_from(s).map_err(|e| StudyError(format!("resolving: {e}")))?;
    let mut at = Some(Value::Table(table));
    for part in key.split('.') {
        at = at.and_then(|v| v.as_table().and_then(|t| t.get(part)).cloned());
    }
    match at {
        Some(v) => Ok(v),
        None if key == "tremor.band" => {
            let (lo, hi) = s.tremor_band();
            Ok(Value::Array(vec![Value::Float(lo), Value::Float(hi)]))
        }
        None => Err(StudyError(format!(
            "`{key}` has no value in the scenario to scale (give it in `[set]`)"
        ))),
    }
}

/// A drawn sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Index in the study, from 0.
    pub index: usize,
    /// Its seed (the scenario's `seed`).
    pub seed: u64,
    /// The drawn values, in the spec's order.
    pub drawn: Vec<(String, Value)>,
}

impl Study {
    /// Draws sample `index` and builds its scenario: the base with the fixed overrides, the
    /// drawn values and the sample's seed (exactly what [`Study::replay`]'s command builds).
    pub fn sample(&self, index: usize) -> Result<(Sample, Scenario), StudyError> {
        let seed = sample_seed(self.spec.seed, index);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut drawn: Vec<(String, Value)> = Vec::with_capacity(self.draws.len());
        for (key, draw) in &self.draws {
            let value = match draw {
                Draw::Uniform { lo, hi, times } => {
                    let v = round6(lo + rng.gen::<f64>() * (hi - lo));
                    match times {
                        None => Value::Float(v),
                        Some(t) => {
                            Value::Array(t.iter().map(|m| Value::Float(round6(v * m))).collect())
                        }
                    }
                }
                Draw::Integers { lo, hi } => Value::Integer(rng.gen_range(*lo..=*hi)),
                Draw::Choice(values) => values[rng.gen_range(0..values.len())].clone(),
                Draw::Scale { lo, hi } => {
                    let factor = lo + rng.gen::<f64>() * (hi - lo);
                    let so_far = self.scenario_with(&drawn, seed)?;
                    let v = current(&so_far, key)?;
                    scaled(&v, factor).ok_or_else(|| {
                        StudyError(format!("`{key}` = {v} is not a number or an array of them"))
                    })?
                }
            };
            drawn.push((key.clone(), value));
        }
        let scenario = self.scenario_with(&drawn, seed)?;
        Ok((Sample { index, seed, drawn }, scenario))
    }

    /// The base scenario with the fixed overrides, `drawn` and `seed`.
    pub(super) fn scenario_with(
        &self,
        drawn: &[(String, Value)],
        seed: u64,
    ) -> Result<Scenario, StudyError> {
        let mut overrides: Vec<Override> = self
            .spec
            .fixed()
            .into_iter()
            .chain(drawn.iter().cloned())
            .map(|(key, value)| Override { key, value })
            .collect();
        overrides.push(Override::seed(seed).map_err(|e| StudyError(e.0))?);
        let mut s = Scenario::from_toml_with(&self.base_text, &self.base_source, &overrides)
            .map_err(|e| StudyError(format!("study `{}`: {}", self.spec.name, e.0)))?;
        s.recording = self.recording.clone();
        Ok(s)
    }

    /// The command that replays a sample with `tremor-mpc run` (POSIX shell quoting).
    pub fn replay(&self, seed: u64, drawn: &[(String, Value)]) -> String {
        let mut cmd = format!(
            "tremor-mpc run {} --seed {seed}",
            quote(&self.spec.scenario)
        );
        for (key, value) in self.spec.fixed().iter().chain(drawn) {
            cmd.push_str(" --set ");
            cmd.push_str(&quote(&format!("{key}={value}")));
        }
        cmd
    }
}

/// `arg` as one shell word: as is if plain, else in single quotes.
fn quote(arg: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "._=,:/+-@%".contains(c);
    if !arg.is_empty() && arg.chars().all(plain) {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', r"'\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_depend_on_the_index_and_fit_a_toml_integer() {
        let seeds: Vec<u64> = (0..1000).map(|i| sample_seed(42, i)).collect();
        let mut unique = seeds.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), seeds.len());
        assert!(seeds.iter().all(|s| i64::try_from(*s).is_ok()));
        assert_ne!(sample_seed(42, 3), sample_seed(43, 3));
    }

    #[test]
    fn values_round_and_scale_and_arguments_quote() {
        assert_eq!(round6(1.234_567_89), 1.23457);
        assert_eq!(round6(0.000_123_456_78), 0.000123457);
        let band = Value::Array(vec![Value::Float(3.0), Value::Float(6.0)]);
        assert_eq!(scaled(&band, 1.1).unwrap().to_string(), "[3.3, 6.6]");
        assert_eq!(scaled(&Value::String("x".into()), 2.0), None);
        assert_eq!(quote("plant.mass_scale=1.2"), "plant.mass_scale=1.2");
        assert_eq!(
            quote("tremor.kind=\"essential\""),
            "'tremor.kind=\"essential\"'"
        );
        assert_eq!(quote("a='b'"), r"'a='\''b'\'''");
    }
}
