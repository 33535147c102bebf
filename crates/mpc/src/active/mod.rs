//! Active tremor suppression (`mpc_active`): estimate the wearer's torque, forecast its tremor
//! part over the horizon, hand the forecast to the MPC and let the voluntary part through.
//!
//! One control step at time `t` with the measured state `x`:
//!
//! 1. [`TorqueObserver`]: the human torque of the last period from the torque balance of the
//!    MPC's stage model (the commanded torque is known, so this works while the tremor is being
//!    cancelled and the motion no longer shows it).
//! 2. Per axis, that torque is split (`split`) into a tremor part, fitted by a tremor estimator
//!    (`tremor::estimator`, the Kalman-filter BMFLC by default), and a slow, voluntary part `h_low`
//!    (a low-pass of the torque minus the fit, corner `voluntary_hz`). The estimator forecasts
//!    the tremor at the middle of each stage of the horizon, `h_trem(t + (k + 1/2) dt)`.
//! 3. The MPC (the paper's transcription, weights and limits) gets the predicted human torque
//!    `h_low + h_trem_k` and the input reference `u_ref_k = u_hold - G h_trem_k`: the passive
//!    posture hold (`B^-1 bias(q_ref, 0)`, what the `passive` controller applies) plus the
//!    device torque that cancels the forecast tremor (`G = B_v^-1 E_v` from the stage model's
//!    rate rows). The input cost `|u - u_ref|_R^2` thus charges only departures from that
//!    feed-forward: on `|u|` itself, as in the paper, the paper's `R = 0.4` would leave a
//!    perfectly forecast tremor largely uncancelled (the tremor costs less than the torque that
//!    removes it); on the departure, the paper's weights can stay.
//! 4. Its state reference is the given reference where `hold = 1` (the default: the MPC holds
//!    or tracks it and cancels the forecast tremor), and, where `hold = 0` (a wearer whose
//!    intended motion is not known), the voluntary motion: the measured state rolled out over
//!    the horizon by the stage model under the gravity hold and `h_low`, what the plant would
//!    do without the tremor; in between, a blend. With `hold = 0` the QP's optimum is the
//!    feed-forward itself wherever the limits allow: at low frequencies the controller applies
//!    what `passive` applies and the wearer's motion passes, in the tremor band it cancels the
//!    forecast. (Feeding back the residual tremor of the motion as well, separated from the
//!    voluntary motion by a second estimator on the angles, was tried: with the MPC's gains the
//!    loop through the adapting estimator went unstable within 0.2 s.)
//!
//! Every torque goes through the MPC's limits and clamp. Forecasts are clamped to `max_torque`
//! so a diverging fit cannot feed the QP absurd data. All memory is allocated at construction.

mod filter;
mod observer;
mod split;

pub use filter::Biquad;
pub use observer::TorqueObserver;
mod settings;

pub use settings::{ActiveSettings, EstimatorKind};

use crate::controller::{ControlError, ControlOutput, Mpc, MpcSettings, MpcStats};
use crate::guard::Guarded;
use multibody::Plant;
use nalgebra::{Matrix2, Vector2, Vector4};
use tremor::estimator::{Bmflc, BmflcSettings, KalmanBmflc, KalmanSettings, Wflc, WflcSettings};

use split::{Estimator, Split};

/// Counters of the estimation side (the MPC's are in [`ActiveMpc::mpc_stats`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ActiveStats {
    /// Steps with a human-torque estimate.
    pub estimates: usize,
    /// Steps without one (the first step, a non-finite measurement, a singular model).
    pub missing_estimates: usize,
    /// Forecast values clamped to `max_torque`.
    pub clamped_forecasts: usize,
}

/// The active controller; see the module docs. All memory is allocated in [`ActiveMpc::new`].
pub struct ActiveMpc<P: Plant> {
    mpc: Mpc<P>,
    active: ActiveSettings,
    observer: TorqueObserver,
    /// The human torque's tremor and voluntary parts, per axis.
    torque: [Split; 2],
    x_ref: Vec<Vector4<f64>>,
    u_ref: Vec<Vector2<f64>>,
    h_pred: Vec<Vector2<f64>>,
    grid: [Vec<f64>; 2],
    /// The scenario's reference pose the gravity hold is for, and that hold's wrist torque.
    hold_pose: Option<([f64; 2], Vector2<f64>)>,
    last_estimate: Option<Vector2<f64>>,
    /// The step's state was measured (not the guard's prediction): the observer may use it.
    measured: bool,
    stats: ActiveStats,
}

impl<P: Plant> core::fmt::Debug for ActiveMpc<P> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ActiveMpc")
            .field("active", &self.active)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// An estimator of `kind` over the settings' band for samples `dt` apart (the estimators' own
/// defaults otherwise, scaled to the rate).
fn estimator(s: &ActiveSettings, dt: f64) -> Result<Estimator, ControlError> {
    let err = |e: tremor::estimator::EstimatorError| {
        ControlError::Settings(format!("active estimator: {e}"))
    };
    let [f_min_hz, f_max_hz] = s.band_hz;
    Ok(match s.estimator {
        EstimatorKind::Bmflc => Box::new(
            Bmflc::new(BmflcSettings {
                f_min_hz,
                f_max_hz,
                spacing_hz: s.spacing_hz,
                mu: s.mu,
                ..BmflcSettings::default()
            })
            .map_err(err)?,
        ),
        EstimatorKind::Kalman | EstimatorKind::KalmanShaped => {
            let mut k = KalmanSettings {
                f_min_hz,
                f_max_hz,
                spacing_hz: s.spacing_hz,
                ..KalmanSettings::default()
            };
            if s.hold == 0.0 {
                // Following the wearer nothing feeds back what the fit gets wrong: a smaller
                // random walk keeps the fit's slow modulation out of the cancelling torque, and
                // faster guards in the voluntary band take the voluntary torque the band would
                // otherwise absorb and cancel (docs/performance.md).
                k.q = 2e-4;
                k.slow_q_scale = 10.0;
                k.slow_max_hz = s.voluntary_hz.min(0.5 * f_min_hz);
            }
            let k = if s.estimator == EstimatorKind::Kalman {
                k.steady(1.0 / dt)
            } else {
                k.for_rate(1.0 / dt)
            };
            Box::new(KalmanBmflc::new(k).map_err(err)?)
        }
        EstimatorKind::Wflc => Box::new(
            Wflc::new(
                WflcSettings {
                    f_min_hz,
                    f_max_hz,
                    ..WflcSettings::default()
                }
                .for_rate(1.0 / dt),
            )
            .map_err(err)?,
        ),
    })
}

impl<P: Plant> ActiveMpc<P> {
    /// The controller for `plant` (the controller's nominal model) with the MPC's `settings`
    /// (weights, limits, horizon, solver) and the estimation settings `active`.
    pub fn new(
        plant: P,
        settings: MpcSettings,
        active: ActiveSettings,
    ) -> Result<Self, ControlError> {
        active.validate(settings.dt)?;
        let mpc = Mpc::new(plant, settings)?;
        let (n, dt) = (settings.horizon, settings.dt);
        let split = || -> Result<Split, ControlError> {
            Ok(Split::new(
                estimator(&active, dt)?,
                Biquad::lowpass(active.voluntary_hz, dt),
            ))
        };
        Ok(Self {
            mpc,
            active,
            observer: TorqueObserver::new(),
            torque: [split()?, split()?],
            x_ref: vec![Vector4::zeros(); n + 1],
            u_ref: vec![Vector2::zeros(); n],
            h_pred: vec![Vector2::zeros(); n],
            grid: [vec![0.0; n], vec![0.0; n]],
            hold_pose: None,
            last_estimate: None,
            measured: true,
            stats: ActiveStats::default(),
        })
    }

    /// The MPC inside (settings, QP, plant).
    pub fn mpc(&self) -> &Mpc<P> {
        &self.mpc
    }

    /// The MPC's counters.
    pub fn mpc_stats(&self) -> &MpcStats {
        self.mpc.stats()
    }

    /// The estimation counters.
    pub fn stats(&self) -> &ActiveStats {
        &self.stats
    }

    /// The estimation settings.
    pub fn active_settings(&self) -> &ActiveSettings {
        &self.active
    }

    /// The latest human-torque estimate (RUD, FE in N m), if the last step had one.
    pub fn last_estimate(&self) -> Option<Vector2<f64>> {
        self.last_estimate
    }

    /// The human torque predicted over the horizon at the last prepare (N m per stage).
    pub fn forecast(&self) -> &[Vector2<f64>] {
        &self.h_pred
    }

    /// Feeds the state `x` measured at time `t` \[s\] to the estimators: the observer's torque
    /// of the last period (stamped at its middle, `t - dt/2`) and the measured angles.
    pub fn observe(&mut self, t: f64, x: &Vector4<f64>) {
        let dt = self.mpc.settings().dt;
        let estimate = self.observer.estimate(x, self.mpc.stage());
        self.last_estimate = estimate;
        match estimate {
            Some(h) => {
                self.stats.estimates += 1;
                let tm = t - 0.5 * dt;
                for a in 0..2 {
                    self.torque[a].update(tm, h[a]);
                }
            }
            None => self.stats.missing_estimates += 1,
        }
    }

    /// The wrist torque of the gravity hold at the reference pose `pose`, `bias(pose, 0)`,
    /// computed again only when the pose changes.
    fn hold_torque(&mut self, pose: [f64; 2]) -> Result<Vector2<f64>, ControlError> {
        match self.hold_pose {
            Some((p, tau)) if p == pose => Ok(tau),
            _ => {
                let rest = Vector4::new(pose[0], pose[1], 0.0, 0.0);
                let tau = self
                    .mpc
                    .plant()
                    .wrist_terms(&rest)
                    .map_err(ControlError::Model)?
                    .bias;
                self.hold_pose = Some((pose, tau));
                Ok(tau)
            }
        }
    }

    /// Forecasts the tremor torque at the middle of each stage of the horizon starting at `t`
    /// \[s\] (`prepare` calls it; public for benchmarks).
    pub fn forecast_tremor(&mut self, t: f64) {
        let dt = self.mpc.settings().dt;
        for a in 0..2 {
            self.torque[a]
                .tremor()
                .predict_grid(t + 0.5 * dt, dt, &mut self.grid[a]);
        }
    }

    /// Prepares the step at time `t` \[s\] from the predicted state `x_pred` and the scenario's
    /// reference `x_ref[0..=N]` (used by the gravity hold and, weighted by `hold`, by the
    /// tracking): forecasts, forms the references and writes the QP.
    pub fn prepare(
        &mut self,
        t: f64,
        x_pred: &Vector4<f64>,
        x_ref: &[Vector4<f64>],
    ) -> Result<(), ControlError> {
        let n = self.mpc.settings().horizon;
        if x_ref.len() != n + 1 {
            return Err(ControlError::Dimension(format!(
                "prepare needs {} references (got {})",
                n + 1,
                x_ref.len()
            )));
        }
        if x_pred.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::NonFinite("predicted state"));
        }
        if self.mpc.stats().linearizations == 0 {
            // The first step: linearise once so the feed-forward below uses this plant's maps.
            self.h_pred.fill(Vector2::zeros());
            self.mpc.prepare(x_pred, x_ref, &self.h_pred)?;
        }
        let bound = self.active.max_torque;
        let mut clamped = 0;
        let mut clamp = |v: f64| {
            if v.abs() > bound {
                clamped += 1;
            }
            v.clamp(-bound, bound)
        };
        self.forecast_tremor(t);
        let stage = self.mpc.stage();
        let rows =
            |m: &nalgebra::Matrix4x2<f64>| Matrix2::new(m[(2, 0)], m[(2, 1)], m[(3, 0)], m[(3, 1)]);
        // Device torque per N m of human torque that cancels it; none if the map is singular.
        let cancel = rows(&stage.b)
            .try_inverse()
            .map_or(Matrix2::zeros(), |b| b * rows(&stage.e));
        let hold_wrist = self.hold_torque([x_ref[0][0], x_ref[0][1]])?;
        let u_hold = self
            .mpc
            .wrist_map()
            .lu()
            .solve(&hold_wrist)
            .unwrap_or_else(Vector2::zeros);
        let low = Vector2::from_fn(|a, _| clamp(self.torque[a].slow()));
        for k in 0..n {
            let tremor = Vector2::new(clamp(self.grid[0][k]), clamp(self.grid[1][k]));
            self.h_pred[k] = low + tremor;
            self.u_ref[k] = u_hold - cancel * tremor;
        }
        self.stats.clamped_forecasts += clamped;
        // The voluntary motion: the state rolled out over the horizon under the gravity hold
        // and the voluntary torque (what the plant would do without tremor), pulled towards
        // the given reference by `hold`.
        let mut xv = *x_pred;
        let stage = *self.mpc.stage();
        let w = self.active.hold;
        for (k, r) in self.x_ref.iter_mut().enumerate() {
            *r = xv + (x_ref[k] - xv) * w;
            xv = stage.a * xv + stage.b * u_hold + stage.e * low + stage.c;
        }
        self.mpc
            .prepare_tracking(x_pred, &self.x_ref, Some(&self.u_ref), &self.h_pred)
    }

    /// The first call of a control step: the MPC's guard ([`Mpc::guard`]). Feed only a
    /// [`Guarded::Measured`] state to [`ActiveMpc::observe`]; after a step without one the
    /// observer starts again (its torque balance needs two measured states).
    pub fn guard(&mut self, x: &Vector4<f64>, fresh: bool) -> Guarded {
        let g = self.mpc.guard(x, fresh);
        self.measured = matches!(g, Guarded::Measured(_));
        if !self.measured {
            self.observer.reset();
        }
        g
    }

    /// The safe hold towards `x_ref` ([`Mpc::hold`]).
    pub fn hold(&mut self, x_ref: &Vector4<f64>) -> ControlOutput {
        self.mpc.hold(x_ref)
    }

    /// Caps the QP iterations ([`Mpc::set_iteration_cap`]).
    pub fn set_iteration_cap(&mut self, cap: Option<usize>) -> Result<(), ControlError> {
        self.mpc.set_iteration_cap(cap)
    }

    /// Solves for the state `x` and returns the torque to apply (inside the limits; the MPC's
    /// fallback rules apply), remembering it for the observer if `x` was measured.
    pub fn feedback(&mut self, x: &Vector4<f64>) -> Result<ControlOutput, ControlError> {
        let out = self.mpc.feedback(x)?;
        if self.measured {
            self.observer.applied(x, &out.u);
        }
        Ok(out)
    }
}
