//! `summary.json`: a scenario result's metrics per controller, as JSON (the CLI writes it, the
//! Python package returns it as a dict).

use crate::{Percentiles, Scenario, ScenarioResult};
use serde_json::{json, Map, Value};

fn pair(v: [f64; 2]) -> Value {
    json!([v[0], v[1]])
}

/// The `summary.json` of `scenario`'s result: besides the metrics per controller, what
/// reproduces the run (the software's version, the seed, the resolved scenario) and the
/// settling window the metrics start after.
pub fn summary(scenario: &Scenario, result: &ScenarioResult) -> Value {
    let mut controllers = Map::new();
    for run in &result.runs {
        let m = &run.metrics;
        let times = |p: Option<Percentiles>| {
            p.map_or(
                Value::Null,
                |p| json!({"median": p.median, "p99": p.p99, "max": p.max}),
            )
        };
        controllers.insert(
            run.key.clone(),
            json!({
                "rms_error_rad": pair(m.rms_error),
                "max_error_rad": pair(m.max_error),
                "tremor_band_power_rad2": m.band_power.map_or(Value::Null, pair),
                "tremor_band_power_reduction": result.band_reduction(&run.key).map_or(Value::Null, pair),
                "tremor_band_power_reduction_db": result.band_reduction(&run.key).map_or(Value::Null, |r| pair(r.map(|f| 10.0 * (1.0 - f).log10()))),
                "voluntary_band_amplitude_rad": m.voluntary_amplitude.map_or(Value::Null, pair),
                "voluntary_band_amplitude_ratio": result.voluntary_ratio(&run.key).map_or(Value::Null, pair),
                "rms_wrist_torque_nm": pair(m.rms_wrist_torque),
                "max_abs_wrist_torque_nm": pair(m.max_abs_wrist_torque),
                "fallbacks": m.fallbacks,
                "qp_iterations": {"median": m.qp_iterations[0], "max": m.qp_iterations[1]},
                "rms_torque_nm": pair(m.rms_torque),
                "max_abs_torque_nm": pair(m.max_abs_torque),
                "torque_limit_violations": m.torque_limit_violations,
                "state_limit_violations": m.state_limit_violations,
                "worst_state_violation": m.worst_state_violation,
                "qp_failures": m.qp_failures,
                "faults": crate::faults::summary_json(&run.trace),
                "solve_time_us": times(m.solve_time_us),
                "prepare_time_us": times(m.prepare_time_us),
                "feedback_time_us": times(m.feedback_time_us),
                "realtime_factor": run.realtime_factor,
                "ended_early": run.trace.ended_early.as_ref().map_or(Value::Null, |(t, why)| json!({"t": t, "reason": why})),
            }),
        );
    }
    json!({
        "scenario": result.name,
        "version": env!("CARGO_PKG_VERSION"),
        "seed": scenario.seed,
        "settle_s": scenario.settle,
        "resolved_scenario": serde_json::to_value(scenario).unwrap_or(Value::Null),
        "controllers": controllers,
    })
}
