//! `mpc_bmflc_paper` behind the controller trait: the paper's BMFLC-MPC variant (section 5,
//! eq. 13-18; [`mpc::MpcBmflcPaper`]) prepared with the reference over the horizon, no tremor
//! prediction, and the step's time as the time base of the BMFLC regressors.

use crate::controllers::{Controller, Measurement, QpStats};
use crate::reference::Reference;
use mpc::{BmflcPaperSettings, ControlError, FaultCounts, MpcBmflcPaper};
use multibody::Plant;
use nalgebra::{Vector2, Vector4};
use std::time::Instant;

/// The paper's BMFLC-MPC variant (`mpc_bmflc_paper`): BMFLC amplitudes as decision variables,
/// a virtual tremor input in the prediction and the limits, the device torque `u_0` applied.
#[derive(Debug)]
pub struct MpcBmflcPaperController<P: Plant> {
    mpc: MpcBmflcPaper<P>,
    refs: Vec<Vector4<f64>>,
    h_pred: Vec<Vector2<f64>>,
    stats: QpStats,
    record_qps: bool,
}

impl<P: Plant> MpcBmflcPaperController<P> {
    /// The controller for `model` with `settings`; `steps` sizes the statistics buffers.
    /// Errors name a bad setting.
    pub fn new(model: P, settings: BmflcPaperSettings, steps: usize) -> Result<Self, ControlError> {
        let n = settings.mpc.horizon;
        Ok(Self {
            mpc: MpcBmflcPaper::new(model, settings)?,
            refs: vec![Vector4::zeros(); n + 1],
            h_pred: vec![Vector2::zeros(); n],
            stats: QpStats::with_capacity(steps),
            record_qps: false,
        })
    }

    /// Keeps a copy of every (augmented) QP, for dumping them to files afterwards; allocates
    /// per step.
    pub fn record_qps(mut self, on: bool) -> Self {
        self.record_qps = on;
        self
    }

    /// The BMFLC-MPC inside (its `phi`, plan, counters).
    pub fn inner(&self) -> &MpcBmflcPaper<P> {
        &self.mpc
    }
}

impl<P: Plant> Controller for MpcBmflcPaperController<P> {
    fn name(&self) -> &str {
        "mpc_bmflc_paper"
    }

    fn step(
        &mut self,
        t: f64,
        m: &Measurement,
        reference: &dyn Reference,
    ) -> Result<Vector2<f64>, ControlError> {
        let dt = self.mpc.settings().mpc.dt;
        crate::reference::fill_horizon(&mut self.refs, reference, t, dt);
        let start = Instant::now();
        let (out, prepared) = match self.mpc.guard(&m.x, m.fresh).state() {
            Some(x) => {
                self.mpc.prepare(t, &x, &self.refs, &self.h_pred)?;
                let prepared = Instant::now();
                (self.mpc.feedback(&x)?, prepared)
            }
            None => (self.mpc.hold(&self.refs[0]), Instant::now()),
        };
        let done = Instant::now();
        self.stats
            .record(&out, [start, prepared, done], self.mpc.stats());
        if self.record_qps {
            self.stats.qps.push((t, self.mpc.qp().clone()));
        }
        Ok(out.u)
    }

    fn qp_stats(&self) -> Option<&QpStats> {
        Some(&self.stats)
    }

    fn faults(&self) -> FaultCounts {
        self.mpc.stats().faults
    }

    fn set_iteration_cap(&mut self, cap: Option<usize>) -> Result<(), ControlError> {
        self.mpc.set_iteration_cap(cap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{simulate, Hold, RunSettings};
    use exo_models::{TaweModel, TaweParams};
    use tremor::{HarmonicSum, TremorPreset};

    #[test]
    fn runs_in_the_closed_loop_and_fills_its_statistics() {
        let plant = TaweModel::new(&TaweParams::simulation()).unwrap();
        let steps = 100;
        let mut c =
            MpcBmflcPaperController::new(plant.clone(), BmflcPaperSettings::default(), steps)
                .unwrap();
        assert_eq!(c.name(), "mpc_bmflc_paper");
        let trace = simulate(
            &plant,
            &mut c,
            &Hold([-0.1, 0.3]),
            &HarmonicSum::tremor(TremorPreset::Parkinsonian, 0.1, 2026),
            &RunSettings {
                duration: steps as f64 * 0.002,
                ..RunSettings::default()
            },
        )
        .unwrap();
        assert_eq!(trace.t.len(), steps);
        let q = c.qp_stats().unwrap();
        assert_eq!(q.solve_times_us.len(), steps);
        assert_eq!(q.prepare_times_us.len(), steps);
        assert_eq!(q.feedback_times_us.len(), steps);
        assert_eq!(q.iterations.len(), steps);
        assert_eq!((q.failures, q.fallbacks), (0, 0));
        assert_eq!(c.inner().stats().steps, steps);
        let err = trace.x.last().unwrap() - Vector4::new(-0.1, 0.3, 0.0, 0.0);
        // Held (the variant is weaker than the plain MPC: see `mpc::MpcBmflcPaper`).
        assert!(err.fixed_rows::<2>(0).amax() < 0.1, "{err:?}");
    }
}
