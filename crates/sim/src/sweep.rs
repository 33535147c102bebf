//! An honest comparison of MPC against PD (issue 5, item 7): a sweep of PD gains and of the
//! MPC's angle weights on one scenario, each point reported as its tremor-band error reduction
//! (dB, relative to `passive`) against the AC-RMS wrist torque it spends, per axis.

use crate::run::{RunError, Trace};
use crate::runner::{mpc_settings, run_configs, ControllerConfig, ControllerRun};
use crate::scenario::Scenario;

/// PD proportional gains of the sweep (N m/rad).
pub const PD_KP: [f64; 5] = [1.0, 3.0, 10.0, 30.0, 100.0];
/// PD derivative gains of the sweep (N m s/rad).
pub const PD_KD: [f64; 4] = [0.03, 0.1, 0.3, 1.0];
/// Scales of the MPC's angle weights (stage and terminal) relative to the paper's.
pub const MPC_SCALES: [f64; 5] = [0.1, 0.3, 1.0, 3.0, 10.0];

/// One point of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// `pd` or `mpc`.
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
    for scale in MPC_SCALES {
        let mut ms = mpc_settings(scenario);
        for w in [&mut ms.weights.q, &mut ms.weights.p] {
            w[0] *= scale;
            w[1] *= scale;
        }
        configs.push((format!("q x{scale}"), ControllerConfig::Mpc(Box::new(ms))));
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
            family: if matches!(config, ControllerConfig::Mpc(_)) {
                "mpc"
            } else {
                "pd"
            },
            label: label.clone(),
            ac_rms_torque: ac_rms_torque(&run.trace, 1.0),
            reduction_db: db(run, passive),
        })
        .collect())
}
