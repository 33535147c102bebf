//! Checks across keys: settings each within its range that together would make a run's
//! metrics meaningless are errors naming the keys and why; settings that are legitimate but
//! odd are warnings (the CLI prints them on standard error).

use super::{ControllerKind, Scenario, ScenarioError};

/// The shortest prediction horizon `mpc.horizon x dt` \[s\] an MPC may run with: the wrist's
/// fastest time constant, `1 / 46.6` s (the largest eigenvalue magnitude of the linearised
/// forearm + TAWE model at its equilibrium, 46.6 1/s; the forearm model's is 42.4 1/s; see
/// `tremor-mpc model info`). A shorter prediction ends before the plant has responded to the
/// torque it plans, so the MPC's cost sees almost nothing of its input's effect.
pub const MIN_HORIZON_S: f64 = 0.02;

/// The longest scenario `name` (it names the output folder).
pub const MAX_NAME_LEN: usize = 64;

/// RK4 steps `dt / substeps` above this \[s\] (half the wrist's fastest time constant) are
/// warned about: the plant's integration is then inaccurate.
const MAX_RK4_STEP_S: f64 = 0.01;

/// Fewer control samples per period of the tremor band's upper edge than this are warned
/// about: the controllers see a coarse tremor.
const MIN_SAMPLES_PER_TREMOR_PERIOD: f64 = 10.0;

/// `name` is a plain file name: 1 to [`MAX_NAME_LEN`] letters, digits, `-`, `_` or `.`, not
/// starting with `.` (so `results/NAME` never leaves `results/`).
pub(super) fn name(source: &str, name: &str) -> Result<(), ScenarioError> {
    let plain = name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if plain && !name.is_empty() && !name.starts_with('.') && name.len() <= MAX_NAME_LEN {
        Ok(())
    } else {
        Err(ScenarioError(format!(
            "{source}: `name` = {name:?} must be a plain file name (it names the output folder): \
             1 to {MAX_NAME_LEN} letters, digits, `-`, `_` or `.`, not starting with `.`"
        )))
    }
}

fn has_mpc(s: &Scenario) -> bool {
    s.controllers.iter().any(|c| {
        matches!(
            c,
            ControllerKind::Mpc | ControllerKind::MpcActive | ControllerKind::MpcBmflcPaper
        )
    })
}

/// The settling window against the duration, the control rate against the tremor band and
/// the MPC's prediction horizon against the wrist's dynamics.
pub(super) fn timing(s: &Scenario, source: &str) -> Result<(), ScenarioError> {
    if s.duration <= s.settle {
        return Err(ScenarioError(format!(
            "{source}: `duration` = {} s is not longer than the settling window `settle` = {} s: \
             the metrics start after it and would all be zero; make `duration` longer or \
             `settle` shorter",
            s.duration, s.settle
        )));
    }
    let (_, f_hi) = s.tremor_band();
    let nyquist = 0.5 / s.dt;
    if nyquist <= f_hi {
        return Err(ScenarioError(format!(
            "{source}: `dt` = {} s samples at {:.1} Hz, whose Nyquist frequency {nyquist:.1} Hz \
             is not above the tremor band's upper edge {f_hi} Hz: the tremor-band metrics \
             cannot be computed; use `dt` < {}",
            s.dt,
            1.0 / s.dt,
            0.5 / f_hi
        )));
    }
    let horizon_s = s.mpc.horizon as f64 * s.dt;
    if has_mpc(s) && horizon_s < MIN_HORIZON_S * (1.0 - 1e-9) {
        return Err(ScenarioError(format!(
            "{source}: the prediction horizon `mpc.horizon` x `dt` = {} x {} s = {horizon_s} s \
             is shorter than {MIN_HORIZON_S} s, the wrist's fastest time constant: the MPC \
             would not see its torque act on the plant; raise `mpc.horizon` to at least {} \
             or `dt`",
            s.mpc.horizon,
            s.dt,
            (MIN_HORIZON_S / s.dt).ceil()
        )));
    }
    Ok(())
}

impl Scenario {
    /// Legitimate but odd settings, one sentence each naming the keys (empty when none).
    pub fn warnings(&self) -> Vec<String> {
        warnings(self)
    }
}

fn warnings(s: &Scenario) -> Vec<String> {
    let mut out = Vec::new();
    let window = s.duration - s.settle;
    if window < 1.0 {
        out.push(format!(
            "`duration` - `settle` = {window} s is shorter than one 1 s Welch segment: no \
             tremor-band metrics (band power, reduction) are reported"
        ));
    }
    let (_, f_hi) = s.tremor_band();
    let per_period = 1.0 / (s.dt * f_hi);
    if per_period < MIN_SAMPLES_PER_TREMOR_PERIOD {
        out.push(format!(
            "`dt` = {} s gives {per_period:.1} control samples per period of the tremor band's \
             upper edge ({f_hi} Hz), fewer than {MIN_SAMPLES_PER_TREMOR_PERIOD}",
            s.dt
        ));
    }
    let step = s.dt / s.substeps as f64;
    if step > MAX_RK4_STEP_S {
        out.push(format!(
            "the plant's RK4 step `dt` / `substeps` = {step} s is over {MAX_RK4_STEP_S} s \
             (half the wrist's fastest time constant): raise `substeps` for an accurate plant"
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Scenario {
        Scenario::builtin("tawe-tremor").unwrap()
    }

    #[test]
    fn names_that_leave_the_output_folder_are_rejected() {
        for bad in [
            "../../escaped",
            "a/b",
            "",
            ".hidden",
            "a\\b",
            "x y",
            &"n".repeat(65),
        ] {
            let e = name("f.toml", bad).unwrap_err().0;
            assert!(e.contains("`name`") && e.contains("plain file name"), "{e}");
        }
        for good in ["tawe-tremor", "run_2.v1", &"n".repeat(64)] {
            name("f.toml", good).unwrap();
        }
    }

    #[test]
    fn a_duration_within_the_settling_window_is_an_error() {
        let mut s = base();
        s.duration = 1.0;
        let e = s.validate("f.toml").unwrap_err().0;
        assert!(e.contains("`duration`") && e.contains("`settle`"), "{e}");
        s.settle = 0.5;
        s.validate("f.toml").unwrap();
    }

    #[test]
    fn a_horizon_shorter_than_the_wrist_time_constant_is_an_error() {
        let mut s = base();
        s.dt = 1e-4;
        let e = s.validate("f.toml").unwrap_err().0;
        assert!(
            e.contains("`mpc.horizon`") && e.contains("`dt`") && e.contains("200"),
            "{e}"
        );
        s.mpc.horizon = 200;
        s.validate("f.toml").unwrap();
        // Without an MPC the horizon does not matter.
        s.mpc.horizon = 20;
        s.controllers = vec![ControllerKind::Passive, ControllerKind::Pd];
        s.validate("f.toml").unwrap();
        // 10 steps of 2 ms are exactly the bound.
        let mut s = base();
        s.mpc.horizon = 10;
        s.validate("f.toml").unwrap();
        s.mpc.horizon = 9;
        assert!(s.validate("f.toml").is_err());
    }

    #[test]
    fn a_control_rate_below_the_tremor_band_is_an_error_and_a_coarse_one_a_warning() {
        let mut s = base();
        // `[active]`'s default band (to 13 Hz) alone limits `dt`: lower it.
        s.active.band = [1.0, 2.0];
        s.dt = 0.09;
        s.mpc.horizon = 1;
        let e = s.validate("f.toml").unwrap_err().0;
        assert!(e.contains("`dt`") && e.contains("Nyquist"), "{e}");
        s.dt = 0.05;
        s.validate("f.toml").unwrap();
        let w = warnings(&s).join("\n");
        assert!(w.contains("samples per period") && w.contains("RK4"), "{w}");
        assert!(warnings(&base()).is_empty());
    }

    #[test]
    fn a_metric_window_shorter_than_a_welch_segment_is_a_warning() {
        let mut s = base();
        s.duration = 1.5;
        s.validate("f.toml").unwrap();
        assert!(warnings(&s)[0].contains("Welch"));
    }
}
