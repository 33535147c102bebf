//! Finding a scenario by name or path: a built-in, or a TOML file whose recorded tremor (if
//! any) is read relative to the file.

use super::{Override, Scenario, ScenarioError, TremorSpec, BUILTINS};
use std::path::Path;
use tremor::recording::Recording;

impl Scenario {
    /// A built-in scenario by name, else the TOML file at `arg` (a recorded tremor's `file` is
    /// read relative to it; `builtin:` recordings are embedded).
    pub fn load(arg: &str) -> Result<Self, ScenarioError> {
        Self::load_with(arg, &[])
    }

    /// [`load`](Self::load) with `overrides` applied before validation (see [`Override`]).
    pub fn load_with(arg: &str, overrides: &[Override]) -> Result<Self, ScenarioError> {
        if let Some((name, text)) = BUILTINS.iter().find(|(name, _)| *name == arg) {
            return Scenario::from_toml_with(text, &format!("built-in `{name}`"), overrides);
        }
        let path = Path::new(arg);
        if !path.is_file() {
            let names: Vec<String> = Scenario::builtins().into_iter().map(|s| s.name).collect();
            return Err(ScenarioError(format!(
                "`{arg}` is neither a built-in scenario ({}) nor a file",
                names.join(", ")
            )));
        }
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError(format!("reading {source}: {e}")))?;
        let mut scenario = Scenario::from_toml_with(&text, &source, overrides)?;
        let recorded = match &scenario.tremor {
            TremorSpec::Recorded {
                file,
                has_time,
                rate_hz,
                ..
            }
            | TremorSpec::RecordedMotion {
                file,
                has_time,
                rate_hz,
                ..
            } if !file.starts_with("builtin:") => Some((file, *has_time, *rate_hz)),
            _ => None,
        };
        if let Some((file, has_time, rate_hz)) = recorded {
            let csv = path.parent().unwrap_or(Path::new(".")).join(file);
            let data = std::fs::read_to_string(&csv).map_err(|e| {
                ScenarioError(format!(
                    "{source}: `tremor.file`: reading {}: {e}",
                    csv.display()
                ))
            })?;
            let name = csv.display().to_string();
            let rec = Recording::parse_csv(&data, &name, has_time, rate_hz)
                .map_err(|e| ScenarioError(format!("{source}: `tremor.file`: {e}")))?;
            scenario.recording = Some(rec);
        }
        Ok(scenario)
    }
}
