//! `summary.json` of a study: per controller the distribution of the tremor-band reduction
//! (median, 5th percentile, minimum per axis; over the samples where the controller's and
//! passive's runs both ran to the end) and of the tremor-band power itself (over the
//! controller's runs that ran to the end), the runs that ended early or failed, the limit
//! violations and QP failures, and the worst samples with the command that replays each. It
//! holds no wall-clock time, so the same rows always give the same bytes.

use super::{Outcome, Row, Study, StudyError};
use serde_json::{json, Map, Value};

/// How many of the worst samples each controller lists.
const WORST: usize = 5;

/// Nearest-rank percentile `p` in [0, 1] of sorted `s` (not empty).
fn at(s: &[f64], p: f64) -> f64 {
    s[((s.len() - 1) as f64 * p).round() as usize]
}

/// Each axis of `values`, sorted ascending.
fn sorted_axes(values: &[[f64; 2]]) -> [Vec<f64>; 2] {
    [0, 1].map(|a| {
        let mut s: Vec<f64> = values.iter().map(|v| v[a]).collect();
        s.sort_by(f64::total_cmp);
        s
    })
}

/// Median, 5th percentile and minimum per axis of `values` (`null` when empty).
fn low_tail(values: &[[f64; 2]]) -> Value {
    if values.is_empty() {
        return Value::Null;
    }
    let [r, f] = sorted_axes(values);
    json!({
        "median": [at(&r, 0.5), at(&f, 0.5)],
        "p5": [at(&r, 0.05), at(&f, 0.05)],
        "min": [r[0], f[0]],
        "samples": values.len(),
    })
}

/// Median, 95th percentile and maximum per axis of `values` (`null` when empty).
fn high_tail(values: &[[f64; 2]]) -> Value {
    if values.is_empty() {
        return Value::Null;
    }
    let [r, f] = sorted_axes(values);
    json!({
        "median": [at(&r, 0.5), at(&f, 0.5)],
        "p95": [at(&r, 0.95), at(&f, 0.95)],
        "max": [r[r.len() - 1], f[f.len() - 1]],
    })
}

/// The worst rows of one controller: failed runs, then runs the plant ended early, then the
/// lowest tremor-band reduction on the worse axis (ties by sample index).
fn worst(study: &Study, rows: &[&Row]) -> Vec<Value> {
    let rank = |r: &Row| match &r.outcome {
        Outcome::Failed(_) => Some((0, f64::NEG_INFINITY)),
        Outcome::Done(m) if m.ended_early.is_some() => Some((1, f64::NEG_INFINITY)),
        Outcome::Done(m) => m.band_reduction.map(|b| (2, b[0].min(b[1]))),
    };
    let mut ranked: Vec<((i32, f64), &Row)> = rows
        .iter()
        .filter_map(|r| rank(r).map(|k| (k, *r)))
        .collect();
    ranked.sort_by(|(a, ra), (b, rb)| {
        a.0.cmp(&b.0)
            .then(a.1.total_cmp(&b.1))
            .then(ra.sample.cmp(&rb.sample))
    });
    ranked
        .iter()
        .take(WORST)
        .map(|(_, r)| {
            let (status, reduction) = match &r.outcome {
                Outcome::Failed(e) => (format!("error: {e}"), Value::Null),
                Outcome::Done(m) => (
                    m.ended_early
                        .map_or("ok".to_string(), |t| format!("ended early at {t} s")),
                    m.band_reduction.map_or(Value::Null, |b| json!(b)),
                ),
            };
            json!({
                "sample": r.sample,
                "seed": r.seed,
                "status": status,
                "tremor_band_power_reduction": reduction,
                "replay": study.replay(r.seed, &r.drawn),
            })
        })
        .collect()
}

/// The summary of `rows` (all of a study's or one shard's).
pub fn summary(study: &Study, rows: &[Row]) -> Result<Value, StudyError> {
    let base = study.scenario_with(&[], study.spec.seed)?;
    let voluntary = base.voluntary.is_some();
    let mut controllers = Map::new();
    for key in study.controllers()? {
        let mine: Vec<&Row> = rows.iter().filter(|r| r.controller == key).collect();
        let done: Vec<_> = mine
            .iter()
            .filter_map(|r| match &r.outcome {
                Outcome::Done(m) => Some(m),
                Outcome::Failed(_) => None,
            })
            .collect();
        let reductions: Vec<[f64; 2]> = done.iter().filter_map(|m| m.band_reduction).collect();
        // Absolute tremor-band powers of the runs that ran to the end, passive's or not.
        let powers: Vec<[f64; 2]> = done
            .iter()
            .filter(|m| m.ended_early.is_none())
            .filter_map(|m| m.band_power)
            .collect();
        let sum =
            |f: &dyn Fn(&super::SampleMetrics) -> usize| done.iter().map(|m| f(m)).sum::<usize>();
        let mut entry = json!({
            "runs": mine.len(),
            "ended_early": done.iter().filter(|m| m.ended_early.is_some()).count(),
            "failed": mine.len() - done.len(),
            "tremor_band_power_reduction": low_tail(&reductions),
            "tremor_band_power_rad2": high_tail(&powers),
            "rms_error_rad": high_tail(&done.iter().map(|m| m.rms_error).collect::<Vec<_>>()),
            "max_abs_torque_nm": high_tail(&done.iter().map(|m| m.max_abs_torque).collect::<Vec<_>>()),
            "torque_limit_violations": sum(&|m| m.torque_limit_violations),
            "state_limit_violations": {
                "runs": done.iter().filter(|m| m.state_limit_violations > 0).count(),
                "samples": sum(&|m| m.state_limit_violations),
            },
            "qp_failures": sum(&|m| m.qp_failures),
            "fallbacks": sum(&|m| m.fallbacks),
        });
        if voluntary {
            let ratios: Vec<[f64; 2]> = done.iter().filter_map(|m| m.voluntary_ratio).collect();
            entry["voluntary_band_amplitude_ratio"] = low_tail(&ratios);
        }
        if key != "passive" {
            entry["worst"] = Value::Array(worst(study, &mine));
        }
        controllers.insert(key, entry);
    }
    let mut samples: Vec<usize> = rows.iter().map(|r| r.sample).collect();
    samples.dedup();
    Ok(json!({
        "study": study.spec.name,
        "scenario": study.spec.scenario,
        "seed": study.spec.seed,
        "samples": samples.len(),
        "controllers": controllers,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tails_take_nearest_ranks_per_axis() {
        let values: Vec<[f64; 2]> = (0..21).map(|i| [i as f64, -(i as f64)]).collect();
        let t = low_tail(&values);
        assert_eq!(t["median"], json!([10.0, -10.0]));
        assert_eq!(t["p5"], json!([1.0, -19.0]));
        assert_eq!(t["min"], json!([0.0, -20.0]));
        let h = high_tail(&values);
        assert_eq!(h["p95"], json!([19.0, -1.0]));
        assert_eq!(h["max"], json!([20.0, 0.0]));
        assert_eq!(low_tail(&[]), Value::Null);
    }
}
