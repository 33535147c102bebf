//! Overriding a scenario's keys (`run --set KEY=VALUE`, `--seed`, `--duration`) and the
//! resolved scenario as TOML (`run --show`, `summary.json`).
//!
//! An override names a key by its dotted path in the file format (`duration`,
//! `tremor.amplitude`, `mpc.q`) and gives a TOML value literal (`3.0`, `[1.0, 2.0]`,
//! `"riccati"`; a bare word is taken as a string). The scenario is resolved (every default
//! filled in), the key set, and the result parsed and validated again, so an override is
//! checked exactly as the file's keys are: an unknown key, a wrong type or a value out of range
//! is an error naming it.

use super::{Scenario, ScenarioError};
use toml::{Table, Value};

/// One `KEY=VALUE` override of a scenario key.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The dotted key path, e.g. `tremor.amplitude`.
    pub key: String,
    /// The value.
    pub value: Value,
}

impl Override {
    /// Parses `KEY=VALUE`: `KEY` a dotted path of names (letters, digits, `_`), `VALUE` a TOML
    /// value literal, or else a string.
    pub fn parse(arg: &str) -> Result<Self, ScenarioError> {
        let Some((key, text)) = arg.split_once('=') else {
            return Err(ScenarioError(format!(
                "--set `{arg}`: expected KEY=VALUE, e.g. tremor.amplitude=0.2"
            )));
        };
        let key = key.trim();
        let plain = |part: &str| {
            !part.is_empty() && part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        };
        if !key.split('.').all(plain) {
            return Err(ScenarioError(format!(
                "--set `{arg}`: `{key}` is not a dotted key path (names of letters, digits and \
                 `_` joined by `.`, e.g. mpc.horizon)"
            )));
        }
        let text = text.trim();
        let value = toml::from_str::<Table>(&format!("v = {text}"))
            .ok()
            .filter(|t| t.len() == 1)
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| Value::String(text.to_string()));
        Ok(Self {
            key: key.to_string(),
            value,
        })
    }
}

impl Override {
    /// `seed = seed` (`run --seed`); a TOML integer, so at most `i64::MAX`.
    pub fn seed(seed: u64) -> Result<Self, ScenarioError> {
        let value = i64::try_from(seed).map_err(|_| {
            ScenarioError(format!(
                "--seed {seed}: at most {} (a TOML integer)",
                i64::MAX
            ))
        })?;
        Ok(Self {
            key: "seed".into(),
            value: Value::Integer(value),
        })
    }

    /// `duration = seconds` (`run --duration`).
    pub fn duration(seconds: f64) -> Self {
        Self {
            key: "duration".into(),
            value: Value::Float(seconds),
        }
    }
}

impl Scenario {
    /// The scenario as TOML with every default filled in (parsing it gives the same scenario;
    /// a recording read by the caller is not part of it, only its `tremor.file`).
    pub fn to_toml(&self) -> Result<String, ScenarioError> {
        toml::to_string(self).map_err(|e| ScenarioError(format!("writing the scenario: {e}")))
    }

    /// Parses TOML text, applies `overrides` in order and validates the result; `source`
    /// names the text in errors.
    pub fn from_toml_with(
        text: &str,
        source: &str,
        overrides: &[Override],
    ) -> Result<Self, ScenarioError> {
        if overrides.is_empty() {
            return Self::from_toml(text, source);
        }
        // Validated only once the overrides are in: they may repair a value out of range.
        let base: Scenario =
            toml::from_str(text).map_err(|e| ScenarioError(format!("{source}: {e}")))?;
        let mut table = Table::try_from(&base)
            .map_err(|e| ScenarioError(format!("{source}: resolving: {e}")))?;
        for o in overrides {
            set(&mut table, o)?;
        }
        let keys: Vec<&str> = overrides.iter().map(|o| o.key.as_str()).collect();
        let resolved = toml::to_string(&table)
            .map_err(|e| ScenarioError(format!("{source}: writing the overrides: {e}")))?;
        Self::from_toml(
            &resolved,
            &format!("{source} with --set {}", keys.join(", ")),
        )
    }
}

/// Sets `o.key` in `table`, creating the sections on its path (an absent optional section is
/// then read with its defaults).
fn set(table: &mut Table, o: &Override) -> Result<(), ScenarioError> {
    let mut parts: Vec<&str> = o.key.split('.').collect();
    let last = parts.pop().unwrap_or_default();
    let mut at = table;
    for (i, part) in parts.iter().enumerate() {
        let entry = at
            .entry(part.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        at = entry.as_table_mut().ok_or_else(|| {
            ScenarioError(format!(
                "--set {}: `{}` is a value, not a section",
                o.key,
                parts[..=i].join(".")
            ))
        })?;
    }
    at.insert(last.to_string(), o.value.clone());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{TremorSpec, BUILTINS};

    fn with(sets: &[&str]) -> Result<Scenario, ScenarioError> {
        let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
        Scenario::from_toml_with(BUILTINS[0].1, "built-in", &o)
    }

    #[test]
    fn every_built_in_round_trips_through_its_resolved_toml() {
        for s in Scenario::builtins() {
            let text = s.to_toml().unwrap();
            assert_eq!(Scenario::from_toml(&text, "resolved").unwrap(), s, "{text}");
        }
    }

    #[test]
    fn overrides_set_keys_and_sections_with_their_defaults() {
        let s = with(&[
            "seed=7",
            "duration=3",
            "tremor.amplitude=0.2",
            "mpc.solver=riccati",
            "mpc.q=[1.0, 2.0, 3.0, 4.0]",
            "voluntary.amplitude=[0.1, 0.0]",
        ])
        .unwrap();
        assert_eq!((s.seed, s.duration), (7, 3.0));
        assert_eq!(
            s.tremor,
            TremorSpec::Parkinsonian {
                amplitude: 0.2,
                band: None
            }
        );
        assert_eq!(s.mpc.solver, crate::scenario::SolverSpec::Riccati);
        assert_eq!(s.mpc.q, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.voluntary.unwrap().harmonics, 4);
        // A later override wins; the base may be repaired by one.
        assert_eq!(with(&["seed=1", "seed=2"]).unwrap().seed, 2);
        let short = BUILTINS[0].1.replace("duration = 5.0", "duration = 1.0");
        assert!(Scenario::from_toml(&short, "f").is_err());
        let o = [Override::parse("duration=2.0").unwrap()];
        assert_eq!(
            Scenario::from_toml_with(&short, "f", &o).unwrap().duration,
            2.0
        );
    }

    #[test]
    fn overrides_are_checked_like_the_file() {
        for (set, names) in [
            ("mpc.horizn=3", "horizn"),
            ("tremor.amplitude=9.0", "tremor.amplitude"),
            ("mpc.horizon=\"x\"", "horizon"),
            ("duration.x=1", "`duration` is a value"),
            ("name=../up", "`name`"),
        ] {
            let e = with(&[set]).unwrap_err().0;
            assert!(e.contains(names), "{set}: {e}");
        }
        assert!(Override::seed(u64::MAX).unwrap_err().0.contains("--seed"));
        for bad in ["noequals", "a..b=1", "a/b=1", "=3"] {
            assert!(
                Override::parse(bad).unwrap_err().0.contains("--set"),
                "{bad}"
            );
        }
        assert_eq!(
            Override::parse("name=my-run").unwrap().value,
            Value::String("my-run".into())
        );
    }
}
