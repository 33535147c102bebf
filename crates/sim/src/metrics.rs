//! Metrics of a run, after a settling window: tracking error (RMS, max), tremor-band power of
//! the error (Welch PSD), torques (RMS, peak), limit violations, QP statistics.

use crate::controllers::QpStats;
use crate::run::Trace;
use mpc::Limits;
use tremor::spectral::welch;

/// Metric settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricSettings {
    /// Samples before this time \[s\] are ignored (default 1 s).
    pub settle: f64,
    /// The tremor band \[Hz\] (default 3-6, Parkinsonian).
    pub band: (f64, f64),
    /// Welch segment length in samples (default 500 = 1 s at 500 Hz).
    pub segment: usize,
    /// The wearer's voluntary band \[Hz\] (default 0.1-1).
    pub voluntary_band: (f64, f64),
}

impl Default for MetricSettings {
    fn default() -> Self {
        Self {
            settle: 1.0,
            band: (3.0, 6.0),
            segment: 500,
            voluntary_band: (0.1, 1.0),
        }
    }
}

/// Summary statistics of solve times \[us\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Percentiles {
    /// Median.
    pub median: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

/// The metrics of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// RMS angle error `[RUD, FE]` \[rad\].
    pub rms_error: [f64; 2],
    /// Max |angle error| \[rad\].
    pub max_error: [f64; 2],
    /// Tremor-band power of the angle error [rad^2] (`None` if the run is too short).
    pub band_power: Option<[f64; 2]>,
    /// RMS of the angles' content in the voluntary band \[rad\] (one Hann-windowed
    /// periodogram of the whole run after settling, mean removed; `None` if too short).
    pub voluntary_amplitude: Option<[f64; 2]>,
    /// RMS device torque \[N m\].
    pub rms_torque: [f64; 2],
    /// Peak |device torque| \[N m\].
    pub max_abs_torque: [f64; 2],
    /// Samples with a device torque outside the limits (must be 0).
    pub torque_limit_violations: usize,
    /// Samples with an angle or rate outside the state limits, and the worst excess.
    pub state_limit_violations: usize,
    /// Worst state-limit excess (rad or rad/s).
    pub worst_state_violation: f64,
    /// QP solve times, if the controller solved QPs.
    pub solve_time_us: Option<Percentiles>,
    /// Prepare-phase times of a QP controller (wall clock, us).
    pub prepare_time_us: Option<Percentiles>,
    /// Feedback-phase times of a QP controller (wall clock, us).
    pub feedback_time_us: Option<Percentiles>,
    /// QPs not solved.
    pub qp_failures: usize,
    /// Fallback torques applied.
    pub fallbacks: usize,
    /// Median and largest QP iteration count (0 without QPs).
    pub qp_iterations: [usize; 2],
    /// RMS wrist torque `B u` (N m).
    pub rms_wrist_torque: [f64; 2],
    /// Peak |wrist torque| (N m).
    pub max_abs_wrist_torque: [f64; 2],
}

impl Percentiles {
    /// The percentiles of `samples` (nearest rank; `None` when empty).
    pub fn of(samples: &[f64]) -> Option<Percentiles> {
        if samples.is_empty() {
            return None;
        }
        let mut s = samples.to_vec();
        s.sort_by(f64::total_cmp);
        let at = |p: f64| s[((s.len() - 1) as f64 * p).round() as usize];
        Some(Percentiles {
            median: at(0.5),
            p90: at(0.9),
            p99: at(0.99),
            max: s[s.len() - 1],
        })
    }
}

/// Computes the metrics of `trace` (with the QP statistics of its controller, if any).
pub fn metrics(
    trace: &Trace,
    qp: Option<&QpStats>,
    limits: &Limits,
    settings: &MetricSettings,
) -> Metrics {
    let start = trace
        .t
        .iter()
        .position(|t| *t >= settings.settle)
        .unwrap_or(trace.t.len());
    let n = (trace.t.len() - start).max(1) as f64;
    let mut m = Metrics {
        rms_error: [0.0; 2],
        max_error: [0.0; 2],
        band_power: None,
        voluntary_amplitude: None,
        rms_torque: [0.0; 2],
        max_abs_torque: [0.0; 2],
        torque_limit_violations: 0,
        state_limit_violations: 0,
        worst_state_violation: 0.0,
        solve_time_us: qp.and_then(|q| Percentiles::of(&q.solve_times_us)),
        prepare_time_us: qp.and_then(|q| Percentiles::of(&q.prepare_times_us)),
        feedback_time_us: qp.and_then(|q| Percentiles::of(&q.feedback_times_us)),
        qp_failures: qp.map_or(0, |q| q.failures),
        fallbacks: qp.map_or(0, |q| q.fallbacks),
        qp_iterations: qp.map_or([0, 0], |q| {
            let mut it = q.iterations.clone();
            it.sort_unstable();
            if it.is_empty() {
                [0, 0]
            } else {
                [it[it.len() / 2], it[it.len() - 1]]
            }
        }),
        rms_wrist_torque: [0.0; 2],
        max_abs_wrist_torque: [0.0; 2],
    };
    let rate = if trace.t.len() > 1 {
        1.0 / (trace.t[1] - trace.t[0])
    } else {
        1.0
    };
    let mut band = [0.0; 2];
    let mut have_band = true;
    let mut voluntary = [0.0; 2];
    for a in 0..2 {
        let angle: Vec<f64> = (start..trace.t.len()).map(|k| trace.x[k][a]).collect();
        if let Some(psd) = welch(&angle, rate, angle.len()) {
            let (lo, hi) = settings.voluntary_band;
            voluntary[a] = psd.band_power(lo, hi).sqrt();
        }
        let e: Vec<f64> = (start..trace.t.len())
            .map(|k| trace.x_ref[k][a] - trace.x[k][a])
            .collect();
        m.rms_error[a] = (e.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
        m.max_error[a] = e.iter().fold(0.0, |acc, v| acc.max(v.abs()));
        match welch(&e, rate, settings.segment) {
            Some(psd) => band[a] = psd.band_power(settings.band.0, settings.band.1),
            None => have_band = false,
        }
        let u: Vec<f64> = (start..trace.t.len()).map(|k| trace.u[k][a]).collect();
        m.rms_torque[a] = (u.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
        m.max_abs_torque[a] = u.iter().fold(0.0, |acc, v| acc.max(v.abs()));
        let tau: Vec<f64> = (start..trace.t.len()).map(|k| trace.tau[k][a]).collect();
        m.rms_wrist_torque[a] = (tau.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
        m.max_abs_wrist_torque[a] = tau.iter().fold(0.0, |acc, v| acc.max(v.abs()));
    }
    if have_band {
        m.band_power = Some(band);
        m.voluntary_amplitude = Some(voluntary);
    }
    for k in 0..trace.t.len() {
        let u = &trace.u[k];
        if (0..2).any(|i| u[i] < limits.u_min[i] || u[i] > limits.u_max[i]) {
            m.torque_limit_violations += 1;
        }
        let x = &trace.x[k];
        let excess = (0..4)
            .map(|i| (limits.x_min[i] - x[i]).max(x[i] - limits.x_max[i]))
            .fold(0.0, f64::max);
        if excess > 0.0 {
            m.state_limit_violations += 1;
            m.worst_state_violation = m.worst_state_violation.max(excess);
        }
    }
    m
}
