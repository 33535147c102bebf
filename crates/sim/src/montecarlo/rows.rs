//! Running samples and their rows: one [`Row`] per sample and controller, written to and read
//! back from `samples.csv` exactly (numbers in their shortest round-trip form), so merged
//! shards give the same bytes as one run.

use super::{Study, StudyError};
use crate::{run_scenario, ScenarioResult};
use rayon::prelude::*;
use std::ops::Range;
use toml::Value;

/// The metrics of one controller on one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleMetrics {
    /// Time \[s\] at which the plant left the model's range, if it did.
    pub ended_early: Option<f64>,
    /// Tremor-band error power removed relative to `passive`, per axis `[RUD, FE]` (fraction;
    /// `None` if this run or passive's ended early, or there is no passive run).
    pub band_reduction: Option<[f64; 2]>,
    /// Tremor-band power of the angle error [rad^2].
    pub band_power: Option<[f64; 2]>,
    /// RMS angle error \[rad\].
    pub rms_error: [f64; 2],
    /// Peak |device torque| \[N m\].
    pub max_abs_torque: [f64; 2],
    /// Voluntary-band amplitude over passive's, per axis (`None` as `band_reduction`).
    pub voluntary_ratio: Option<[f64; 2]>,
    /// Samples with a torque outside the limits.
    pub torque_limit_violations: usize,
    /// Samples with a state outside the limits.
    pub state_limit_violations: usize,
    /// QPs not solved.
    pub qp_failures: usize,
    /// Fallback torques applied.
    pub fallbacks: usize,
}

/// What one controller's run of a sample gave.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The run finished (possibly ended early by the plant) with these metrics.
    Done(SampleMetrics),
    /// The sample's runs failed with this error.
    Failed(String),
}

/// One row of `samples.csv`: a sample and one of its controllers.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Sample index, from 0.
    pub sample: usize,
    /// The sample's seed.
    pub seed: u64,
    /// The drawn values, in the spec's order.
    pub drawn: Vec<(String, Value)>,
    /// The controller's key.
    pub controller: String,
    /// Its outcome.
    pub outcome: Outcome,
}

fn outcomes(result: &ScenarioResult) -> Vec<(String, SampleMetrics)> {
    let ended = |key: &str| {
        result
            .runs
            .iter()
            .find(|r| r.key == key)
            .map(|r| r.trace.ended_early.is_some())
    };
    let comparable = |key: &str| ended("passive") == Some(false) && ended(key) == Some(false);
    result
        .runs
        .iter()
        .map(|r| {
            let m = &r.metrics;
            let ok = comparable(&r.key);
            let metrics = SampleMetrics {
                ended_early: r.trace.ended_early.as_ref().map(|(t, _)| *t),
                band_reduction: result.band_reduction(&r.key).filter(|_| ok),
                band_power: m.band_power,
                rms_error: m.rms_error,
                max_abs_torque: m.max_abs_torque,
                voluntary_ratio: result.voluntary_ratio(&r.key).filter(|_| ok),
                torque_limit_violations: m.torque_limit_violations,
                state_limit_violations: m.state_limit_violations,
                qp_failures: m.qp_failures,
                fallbacks: m.fallbacks,
            };
            (r.key.clone(), metrics)
        })
        .collect()
}

/// Runs the samples `range` of `study` in parallel, calling `done` as each finishes (from any
/// thread); rows in sample order, each sample's in the scenario's controller order. A sample
/// whose run fails gives a [`Outcome::Failed`] row per controller; a sample that cannot be
/// drawn is an error.
pub fn run_samples(
    study: &Study,
    range: Range<usize>,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<Row>, StudyError> {
    let controllers = study.controllers()?;
    let per_sample: Vec<Vec<Row>> = range
        .into_par_iter()
        .map(|index| {
            let (sample, scenario) = study.sample(index)?;
            let results: Vec<(String, Outcome)> = match run_scenario(&scenario) {
                Ok(result) => outcomes(&result)
                    .into_iter()
                    .map(|(k, m)| (k, Outcome::Done(m)))
                    .collect(),
                Err(e) => controllers
                    .iter()
                    .map(|k| (k.clone(), Outcome::Failed(e.to_string())))
                    .collect(),
            };
            done();
            Ok(results
                .into_iter()
                .map(|(controller, outcome)| Row {
                    sample: sample.index,
                    seed: sample.seed,
                    drawn: sample.drawn.clone(),
                    controller,
                    outcome,
                })
                .collect())
        })
        .collect::<Result<_, StudyError>>()?;
    Ok(per_sample.into_iter().flatten().collect())
}

/// The metric columns of `samples.csv`, after the drawn keys and `controller`.
const METRICS: [&str; 17] = [
    "status",
    "ended_early_s",
    "band_reduction_rud",
    "band_reduction_fe",
    "band_power_rud",
    "band_power_fe",
    "rms_error_rud",
    "rms_error_fe",
    "max_abs_torque_1",
    "max_abs_torque_2",
    "voluntary_ratio_rud",
    "voluntary_ratio_fe",
    "torque_limit_violations",
    "state_limit_violations",
    "qp_failures",
    "fallbacks",
    "error",
];

fn num(v: f64) -> String {
    format!("{v}")
}

fn pair(v: Option<[f64; 2]>) -> [String; 2] {
    v.map_or([String::new(), String::new()], |p| [num(p[0]), num(p[1])])
}

/// `samples.csv`: a header (`sample`, `seed`, the drawn keys, `controller`, the metrics) and
/// one line per row; drawn values as TOML literals.
pub fn rows_to_csv(drawn_keys: &[String], rows: &[Row]) -> Result<String, StudyError> {
    let err = |e: csv::Error| StudyError(format!("writing samples.csv: {e}"));
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = vec!["sample".into(), "seed".into()];
    header.extend(drawn_keys.iter().cloned());
    header.push("controller".into());
    header.extend(METRICS.iter().map(|s| s.to_string()));
    w.write_record(&header).map_err(err)?;
    for r in rows {
        let mut rec: Vec<String> = vec![r.sample.to_string(), r.seed.to_string()];
        rec.extend(r.drawn.iter().map(|(_, v)| v.to_string()));
        rec.push(r.controller.clone());
        match &r.outcome {
            Outcome::Done(m) => {
                let status = if m.ended_early.is_some() {
                    "ended_early"
                } else {
                    "ok"
                };
                rec.push(status.into());
                rec.push(m.ended_early.map_or(String::new(), num));
                rec.extend(pair(m.band_reduction));
                rec.extend(pair(m.band_power));
                rec.extend(pair(Some(m.rms_error)));
                rec.extend(pair(Some(m.max_abs_torque)));
                rec.extend(pair(m.voluntary_ratio));
                for c in [
                    m.torque_limit_violations,
                    m.state_limit_violations,
                    m.qp_failures,
                    m.fallbacks,
                ] {
                    rec.push(c.to_string());
                }
                rec.push(String::new());
            }
            Outcome::Failed(e) => {
                rec.push("error".into());
                rec.extend(std::iter::repeat_n(String::new(), 15));
                rec.push(e.clone());
            }
        }
        w.write_record(&rec).map_err(err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| StudyError(format!("writing samples.csv: {e}")))?;
    String::from_utf8(bytes).map_err(|e| StudyError(format!("writing samples.csv: {e}")))
}

/// Reads `samples.csv` text back: the drawn keys and the rows; `source` names it in errors.
pub fn rows_from_csv(text: &str, source: &str) -> Result<(Vec<String>, Vec<Row>), StudyError> {
    let mut reader = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| StudyError(format!("{source}: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    let metrics = &METRICS;
    let n = header.len();
    let fits = n >= 3 + metrics.len()
        && header[..2] == ["sample", "seed"]
        && header[n - metrics.len() - 1] == "controller"
        && header[n - metrics.len()..]
            .iter()
            .zip(metrics)
            .all(|(a, b)| a == b);
    if !fits {
        return Err(StudyError(format!(
            "{source}: not a samples.csv of `tremor-mpc montecarlo` (header `{}`)",
            header.join(",")
        )));
    }
    let drawn_keys: Vec<String> = header[2..n - metrics.len() - 1].to_vec();
    let mut rows = Vec::new();
    for (line, rec) in reader.records().enumerate() {
        let at = format!("{source}, row {}", line + 2);
        let rec = rec.map_err(|e| StudyError(format!("{at}: {e}")))?;
        let f: Vec<&str> = rec.iter().collect();
        rows.push(parse_row(&f, &drawn_keys, &at)?);
    }
    Ok((drawn_keys, rows))
}

fn parse_row(f: &[&str], keys: &[String], at: &str) -> Result<Row, StudyError> {
    let bad = |col: &str, v: &str| StudyError(format!("{at}: `{col}` = {v:?} is not valid"));
    let int = |col: &str, v: &str| v.parse::<u64>().map_err(|_| bad(col, v));
    let float = |col: &str, v: &str| v.parse::<f64>().map_err(|_| bad(col, v));
    let opt_pair = |c: &str, a: &str, b: &str| -> Result<Option<[f64; 2]>, StudyError> {
        if a.is_empty() && b.is_empty() {
            Ok(None)
        } else {
            Ok(Some([float(c, a)?, float(c, b)?]))
        }
    };
    let d = keys.len();
    let mut drawn = Vec::with_capacity(d);
    for (k, v) in keys.iter().zip(&f[2..2 + d]) {
        let value = toml::from_str::<toml::Table>(&format!("v = {v}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .ok_or_else(|| bad(k, v))?;
        drawn.push((k.clone(), value));
    }
    let m = &f[3 + d..];
    let outcome = match m[0] {
        "error" => Outcome::Failed(m[16].to_string()),
        "ok" | "ended_early" => Outcome::Done(SampleMetrics {
            ended_early: if m[1].is_empty() {
                None
            } else {
                Some(float("ended_early_s", m[1])?)
            },
            band_reduction: opt_pair("band_reduction", m[2], m[3])?,
            band_power: opt_pair("band_power", m[4], m[5])?,
            rms_error: [float("rms_error", m[6])?, float("rms_error", m[7])?],
            max_abs_torque: [
                float("max_abs_torque", m[8])?,
                float("max_abs_torque", m[9])?,
            ],
            voluntary_ratio: opt_pair("voluntary_ratio", m[10], m[11])?,
            torque_limit_violations: int("torque_limit_violations", m[12])? as usize,
            state_limit_violations: int("state_limit_violations", m[13])? as usize,
            qp_failures: int("qp_failures", m[14])? as usize,
            fallbacks: int("fallbacks", m[15])? as usize,
        }),
        other => return Err(bad("status", other)),
    };
    Ok(Row {
        sample: int("sample", f[0])? as usize,
        seed: int("seed", f[1])?,
        drawn,
        controller: f[2 + d].to_string(),
        outcome,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(sample: usize, outcome: Outcome) -> Row {
        Row {
            sample,
            seed: 12345,
            drawn: vec![
                ("plant.mass_scale".into(), Value::Float(1.23457)),
                ("tremor.kind".into(), Value::String("essential".into())),
                (
                    "measurement.noise_std".into(),
                    Value::Array(vec![Value::Float(0.001), Value::Float(0.01)]),
                ),
            ],
            controller: "mpc".into(),
            outcome,
        }
    }

    #[test]
    fn rows_round_trip_through_the_csv_exactly() {
        let m = SampleMetrics {
            ended_early: None,
            band_reduction: Some([0.1 + 0.2, -1e-300]),
            band_power: Some([1.0 / 3.0, 7e-12]),
            rms_error: [0.0, f64::MIN_POSITIVE],
            max_abs_torque: [1.5, 2.0],
            voluntary_ratio: None,
            torque_limit_violations: 0,
            state_limit_violations: 3,
            qp_failures: 1,
            fallbacks: 2,
        };
        let rows = vec![
            row(0, Outcome::Done(m.clone())),
            row(
                1,
                Outcome::Done(SampleMetrics {
                    ended_early: Some(4.25),
                    ..m
                }),
            ),
            row(
                2,
                Outcome::Failed("controller: bad, \"quoted\"\nline".into()),
            ),
        ];
        let keys: Vec<String> = rows[0].drawn.iter().map(|(k, _)| k.clone()).collect();
        let text = rows_to_csv(&keys, &rows).unwrap();
        let (k2, back) = rows_from_csv(&text, "s.csv").unwrap();
        assert_eq!((k2, &back), (keys.clone(), &rows));
        assert_eq!(rows_to_csv(&keys, &back).unwrap(), text);
    }

    #[test]
    fn foreign_or_damaged_files_are_errors_naming_the_place() {
        let e = rows_from_csv("a,b\n1,2\n", "x.csv").unwrap_err().0;
        assert!(
            e.contains("x.csv") && e.contains("not a samples.csv"),
            "{e}"
        );
        let keys = vec!["plant.mass_scale".to_string()];
        let mut r = row(0, Outcome::Failed("e".into()));
        r.drawn.truncate(1);
        let text = rows_to_csv(&keys, &[r]).unwrap().replace("\n0,", "\nzero,");
        let e = rows_from_csv(&text, "y.csv").unwrap_err().0;
        assert!(e.contains("y.csv, row 2") && e.contains("`sample`"), "{e}");
    }
}
