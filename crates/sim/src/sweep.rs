//! An honest comparison of MPC against PD: a sweep of PD gains and of the angle weights of the
//! MPC and of the active MPC on one scenario, each point reported as its tremor-band error
//! reduction (dB, relative to `passive`) against the AC-RMS wrist torque it spends, per axis;
//! [`front`] gives each family's non-dominated points.

use crate::run::{RunError, Trace};
use crate::runner::{mpc_settings, run_configs, ControllerConfig, ControllerRun};
use crate::scenario::Scenario;

/// PD proportional gains of the sweep (N m/rad).
pub const PD_KP: [f64; 5] = [1.0, 3.0, 10.0, 30.0, 100.0];
/// PD derivative gains of the sweep (N m s/rad).
pub const PD_KD: [f64; 4] = [0.03, 0.1, 0.3, 1.0];
/// Scales of the MPC's and the active MPC's angle weights (stage and terminal) relative to the
/// scenario's (the paper's by default).
pub const MPC_SCALES: [f64; 5] = [0.1, 0.3, 1.0, 3.0, 10.0];
/// The families of the sweep, in the order of the figure.
pub const FAMILIES: [&str; 3] = ["pd", "mpc", "mpc_active"];

/// One point of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// `pd`, `mpc` or `mpc_active`.
    pub family: &'static str,
    /// The parameters, e.g. `kp=10 kd=0.1` or `q x1`.
    pub label: String,
    /// AC-RMS wrist torque after the settling window, per axis (N m).
    pub ac_rms_torque: [f64; 2],
    /// Tremor-band error power relative to passive, per axis (dB; negative is a reduction).
    pub reduction_db: [f64; 2],
}

/// RMS of the wrist torque about its mean, after `settle` seconds.
pub fn ac_rms_torque(trace: &Trace, settle: f64) -> [f64; 2] {
    let start = trace
        .t
        .iter()
        .position(|t| *t >= settle)
        .unwrap_or(trace.t.len());
    let tau = &trace.tau[start..];
    let n = tau.len().max(1) as f64;
    [0, 1].map(|a| {
        let mean = tau.iter().map(|v| v[a]).sum::<f64>() / n;
        (tau.iter().map(|v| (v[a] - mean).powi(2)).sum::<f64>() / n).sqrt()
    })
}

fn db(run: &ControllerRun, passive: [f64; 2]) -> [f64; 2] {
    let band = run.metrics.band_power.unwrap_or([f64::NAN; 2]);
    [0, 1].map(|a| 10.0 * (band[a] / passive[a]).log10())
}

/// Runs the sweep on `scenario` (its tremor and reference; its controller list is ignored).
pub fn sweep(scenario: &Scenario) -> Result<Vec<SweepPoint>, RunError> {
    let mut configs = vec![("passive".to_string(), ControllerConfig::Passive)];
    for kp in PD_KP {
        for kd in PD_KD {
            configs.push((
                format!("kp={kp} kd={kd}"),
                ControllerConfig::Pd {
                    kp: [kp; 2],
                    kd: [kd; 2],
                },
            ));
        }
    }
    for active in [false, true] {
        for scale in MPC_SCALES {
            let mut ms = mpc_settings(scenario);
            for w in [&mut ms.weights.q, &mut ms.weights.p] {
                w[0] *= scale;
                w[1] *= scale;
            }
            let config = if active {
                ControllerConfig::MpcActive(Box::new(ms), scenario.active_settings())
            } else {
                ControllerConfig::Mpc(Box::new(ms))
            };
            configs.push((format!("q x{scale}"), config));
        }
    }
    let runs = run_configs(scenario, &configs)?;
    let passive = runs[0].metrics.band_power.ok_or_else(|| {
        RunError::Settings(
            "the scenario is too short for a tremor-band power (> 1 s after settling needed)"
                .into(),
        )
    })?;
    Ok(runs[1..]
        .iter()
        .zip(&configs[1..])
        .map(|(run, (label, config))| SweepPoint {
            family: match config {
                ControllerConfig::Mpc(_) => "mpc",
                ControllerConfig::MpcActive(..) => "mpc_active",
                _ => "pd",
            },
            label: label.clone(),
            ac_rms_torque: ac_rms_torque(&run.trace, 1.0),
            reduction_db: db(run, passive),
        })
        .collect())
}

/// The non-dominated points of `(effort, reduction dB)` pairs (less of both is better), sorted
/// by effort: the family's effort/suppression front.
pub fn front(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut sorted: Vec<(f64, f64)> = points.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut best = f64::INFINITY;
    sorted
        .into_iter()
        .filter(|p| {
            let keep = p.1 < best;
            best = best.min(p.1);
            keep
        })
        .collect()
}

/// The best reduction (dB, most negative) of `family` on axis `a` among points spending at
/// most `effort` N m AC-RMS on that axis, if any.
pub fn best_within(points: &[SweepPoint], family: &str, a: usize, effort: f64) -> Option<f64> {
    points
        .iter()
        .filter(|p| p.family == family && p.ac_rms_torque[a] <= effort)
        .map(|p| p.reduction_db[a])
        .filter(|d| d.is_finite())
        .min_by(f64::total_cmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn front_keeps_the_non_dominated_points_in_effort_order() {
        let pts = [
            (0.3, -10.0),
            (0.1, -2.0),
            (0.2, -1.0),
            (0.4, -9.0),
            (0.2, -5.0),
        ];
        assert_eq!(front(&pts), vec![(0.1, -2.0), (0.2, -5.0), (0.3, -10.0)]);
        assert!(front(&[]).is_empty());
    }
}
