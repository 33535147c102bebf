//! The study file: a base scenario, fixed overrides, the drawn keys with their ranges, the
//! sample count and the base seed. Unknown keys, wrong types and bad ranges are errors naming
//! the key.

use super::StudyError;
use serde::{Deserialize, Serialize};
use toml::{Table, Value};

/// Most samples a study may ask for.
pub const MAX_SAMPLES: usize = 10_000_000;

/// A Monte Carlo study over a scenario's keys.
///
/// ```toml
/// name = "my-study"              # names the output folder
/// scenario = "tawe-tremor"       # a built-in scenario or a scenario file
/// samples = 200
/// seed = 7                       # base seed: sample i's seed depends on it and i only
///
/// [set]                          # fixed overrides of the scenario's keys (dotted paths)
/// duration = 10.0
/// plant.damping_scale = 1.5
///
/// [[draw]]                       # drawn in this order, each sample
/// key = "plant.mass_scale"
/// uniform = [0.7, 1.3]           # a number uniform in [lo, hi] (6 significant digits)
///
/// [[draw]]
/// key = "measurement.noise_std"
/// uniform = [0.0, 0.002]
/// times = [1.0, 1.0, 10.0, 10.0] # an array: the drawn number times each entry
///
/// [[draw]]
/// key = "measurement.delay_steps"
/// integers = [0, 2]              # an integer, both ends included
///
/// [[draw]]
/// key = "tremor.kind"
/// choice = ["parkinsonian", "essential"]   # one of these TOML values, equally likely
///
/// [[draw]]
/// key = "tremor.band"
/// scale = [0.8, 1.2]             # the key's value so far (a number or an array) times a
///                                # factor uniform in [lo, hi]
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// The study's name: a plain file name (letters, digits, `-`, `_`, `.`).
    pub name: String,
    /// The base scenario: a built-in name or a scenario file.
    pub scenario: String,
    /// Number of samples, 1..=[`MAX_SAMPLES`].
    pub samples: usize,
    /// The base seed (at most `i64::MAX`, a TOML integer).
    pub seed: u64,
    /// Fixed overrides of the base scenario's keys, as a (nested) table of dotted paths.
    #[serde(default)]
    pub set: Table,
    /// The drawn keys, in drawing order.
    #[serde(default)]
    pub draw: Vec<DrawSpec>,
}

/// How one key is drawn: exactly one of `uniform`, `integers`, `choice`, `scale`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DrawSpec {
    /// The scenario key, as a dotted path (`plant.mass_scale`).
    pub key: String,
    /// A number uniform in `[lo, hi]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uniform: Option<[f64; 2]>,
    /// With `uniform`: the value is this array times the drawn number.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub times: Option<Vec<f64>>,
    /// An integer in `[lo, hi]`, both included.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integers: Option<[i64; 2]>,
    /// One of these values, equally likely.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub choice: Option<Vec<Value>>,
    /// The key's value so far times a factor uniform in `[lo, hi]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<[f64; 2]>,
}

/// The kind of a draw, once checked.
#[derive(Debug, Clone, PartialEq)]
pub enum Draw {
    /// Uniform in `[lo, hi]`, optionally times an array.
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
        /// The array the number multiplies.
        times: Option<Vec<f64>>,
    },
    /// An integer in `[lo, hi]`.
    Integers {
        /// Lower end.
        lo: i64,
        /// Upper end (included).
        hi: i64,
    },
    /// One of these values.
    Choice(Vec<Value>),
    /// The value so far times a factor in `[lo, hi]`.
    Scale {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
}

fn interval(what: &str, [lo, hi]: [f64; 2]) -> Result<(f64, f64), String> {
    if lo.is_finite() && hi.is_finite() && lo <= hi {
        Ok((lo, hi))
    } else {
        Err(format!(
            "`{what}` = [{lo}, {hi}] must be finite with lo <= hi"
        ))
    }
}

impl DrawSpec {
    /// Checks the entry and gives its kind; `at` names it in errors (`draw[2]`).
    pub fn kind(&self, at: &str) -> Result<Draw, StudyError> {
        let err = |e: String| StudyError(format!("{at} (`{}`): {e}", self.key));
        let plain =
            |p: &str| !p.is_empty() && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !self.key.split('.').all(plain) {
            return Err(err(
                "`key` must be a dotted path of names, e.g. plant.mass_scale".into(),
            ));
        }
        if matches!(self.key.as_str(), "seed" | "name") {
            return Err(err(
                "`seed` and `name` cannot be drawn (each sample's seed comes from the study's)"
                    .into(),
            ));
        }
        let given = [
            self.uniform.is_some(),
            self.integers.is_some(),
            self.choice.is_some(),
            self.scale.is_some(),
        ];
        if given.iter().filter(|g| **g).count() != 1 {
            return Err(err(
                "give exactly one of `uniform`, `integers`, `choice`, `scale`".into(),
            ));
        }
        if self.times.is_some() && self.uniform.is_none() {
            return Err(err("`times` goes with `uniform` only".into()));
        }
        if let Some(u) = self.uniform {
            let (lo, hi) = interval("uniform", u).map_err(err)?;
            if let Some(t) = &self.times {
                if t.is_empty() || t.iter().any(|v| !v.is_finite()) {
                    return Err(err(
                        "`times` must be a non-empty array of finite numbers".into()
                    ));
                }
            }
            return Ok(Draw::Uniform {
                lo,
                hi,
                times: self.times.clone(),
            });
        }
        if let Some([lo, hi]) = self.integers {
            if lo > hi {
                return Err(err(format!("`integers` = [{lo}, {hi}] must have lo <= hi")));
            }
            return Ok(Draw::Integers { lo, hi });
        }
        if let Some(values) = &self.choice {
            if values.is_empty() {
                return Err(err("`choice` must list at least one value".into()));
            }
            return Ok(Draw::Choice(values.clone()));
        }
        let (lo, hi) = interval("scale", self.scale.unwrap_or_default()).map_err(err)?;
        Ok(Draw::Scale { lo, hi })
    }
}

impl StudySpec {
    /// Parses and checks TOML text (the scenario keys are checked by [`super::Study::new`]);
    /// `source` names it in errors.
    pub fn from_toml(text: &str, source: &str) -> Result<Self, StudyError> {
        let spec: StudySpec =
            toml::from_str(text).map_err(|e| StudyError(format!("{source}: {e}")))?;
        spec.check(source)?;
        Ok(spec)
    }

    /// Checks the study's own keys and every draw entry.
    pub fn check(&self, source: &str) -> Result<(), StudyError> {
        let plain = self
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
        if !plain || self.name.is_empty() || self.name.starts_with('.') || self.name.len() > 64 {
            return Err(StudyError(format!(
                "{source}: `name` = {:?} must be a plain file name: 1 to 64 letters, digits, \
                 `-`, `_` or `.`, not starting with `.`",
                self.name
            )));
        }
        if !(1..=MAX_SAMPLES).contains(&self.samples) {
            return Err(StudyError(format!(
                "{source}: `samples` = {} is outside the allowed range [1, {MAX_SAMPLES}]",
                self.samples
            )));
        }
        if i64::try_from(self.seed).is_err() {
            return Err(StudyError(format!(
                "{source}: `seed` = {} is above {} (a TOML integer)",
                self.seed,
                i64::MAX
            )));
        }
        for (i, d) in self.draw.iter().enumerate() {
            d.kind(&format!("{source}: draw[{i}]"))?;
            if self.draw[..i].iter().any(|e| e.key == d.key) {
                return Err(StudyError(format!(
                    "{source}: draw[{i}]: `{}` is drawn twice",
                    d.key
                )));
            }
        }
        Ok(())
    }

    /// The fixed overrides as `(dotted key, value)`, in key order.
    pub fn fixed(&self) -> Vec<(String, Value)> {
        fn walk(prefix: &str, table: &Table, out: &mut Vec<(String, Value)>) {
            for (k, v) in table {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match v {
                    Value::Table(t) => walk(&key, t, out),
                    v => out.push((key, v.clone())),
                }
            }
        }
        let mut out = Vec::new();
        walk("", &self.set, &mut out);
        out
    }

    /// The spec as TOML (every key given; parsing it gives the same spec).
    pub fn to_toml(&self) -> Result<String, StudyError> {
        toml::to_string(self).map_err(|e| StudyError(format!("writing the study: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = "name = \"s\"\nscenario = \"tawe-tremor\"\nsamples = 4\nseed = 1\n";

    fn with(extra: &str) -> Result<StudySpec, StudyError> {
        StudySpec::from_toml(&format!("{BASE}{extra}"), "f.toml")
    }

    #[test]
    fn bad_entries_are_errors_naming_the_key() {
        for (extra, needle) in [
            ("[[draw]]\nkey = \"plant.mass_scale\"\n", "exactly one of"),
            (
                "[[draw]]\nkey = \"plant.mass_scale\"\nuniform = [1.3, 0.7]\n",
                "`plant.mass_scale`",
            ),
            ("[[draw]]\nkey = \"a\"\nintegers = [2, 0]\n", "`integers`"),
            ("[[draw]]\nkey = \"a\"\nchoice = []\n", "`choice`"),
            ("[[draw]]\nkey = \"a\"\nscale = [1.0, 2.0]\ntimes = [1.0]\n", "`times`"),
            ("[[draw]]\nkey = \"a..b\"\nuniform = [0.0, 1.0]\n", "dotted path"),
            ("[[draw]]\nkey = \"seed\"\nintegers = [0, 9]\n", "cannot be drawn"),
            (
                "[[draw]]\nkey = \"a\"\nuniform = [0.0, 1.0]\n[[draw]]\nkey = \"a\"\nuniform = [0.0, 1.0]\n",
                "drawn twice",
            ),
            ("[[draw]]\nkey = \"a\"\nuniform = [0.0, 1.0]\nunknown = 1\n", "unknown"),
        ] {
            let e = with(extra).unwrap_err().0;
            assert!(e.contains(needle) && e.contains("f.toml"), "{extra}: {e}");
        }
        let e = StudySpec::from_toml(&BASE.replace("samples = 4", "samples = 0"), "f")
            .unwrap_err()
            .0;
        assert!(e.contains("`samples`"), "{e}");
        let e = StudySpec::from_toml(&BASE.replace("\"s\"", "\"../s\""), "f")
            .unwrap_err()
            .0;
        assert!(e.contains("`name`"), "{e}");
    }

    #[test]
    fn fixed_overrides_flatten_to_dotted_keys_and_the_spec_round_trips() {
        let spec = with("[set]\nduration = 3.0\nplant.com_scale = 1.1\n[[draw]]\nkey = \"tremor.kind\"\nchoice = [\"essential\"]\n")
            .unwrap();
        assert_eq!(
            spec.fixed(),
            vec![
                ("duration".to_string(), Value::Float(3.0)),
                ("plant.com_scale".to_string(), Value::Float(1.1)),
            ]
        );
        let again = StudySpec::from_toml(&spec.to_toml().unwrap(), "resolved").unwrap();
        assert_eq!(again, spec);
    }
}
