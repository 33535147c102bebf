//! `mpc_active` behind the controller trait: the active MPC of `mpc::active` fed with the
//! scenario's reference over its horizon.

use crate::controllers::{Controller, Measurement, QpStats};
use crate::reference::Reference;
use mpc::{ActiveMpc, ActiveSettings, ControlError, FaultCounts, Guarded, MpcSettings};
use multibody::Plant;
use nalgebra::{Vector2, Vector4};
use std::time::Instant;

/// The active controller (`mpc_active`): torque observer, tremor forecast, voluntary motion let
/// through.
#[derive(Debug)]
pub struct MpcActiveController<P: Plant> {
    active: ActiveMpc<P>,
    refs: Vec<Vector4<f64>>,
    stats: QpStats,
}

impl<P: Plant> MpcActiveController<P> {
    /// The controller for the nominal `model` with the MPC's `settings` and the estimation
    /// settings `active`; `steps` sizes the statistics buffers.
    pub fn new(
        model: P,
        settings: MpcSettings,
        active: ActiveSettings,
        steps: usize,
    ) -> Result<Self, ControlError> {
        Ok(Self {
            refs: vec![Vector4::zeros(); settings.horizon + 1],
            active: ActiveMpc::new(model, settings, active)?,
            stats: QpStats::with_capacity(steps),
        })
    }

    /// The active MPC inside.
    pub fn inner(&self) -> &ActiveMpc<P> {
        &self.active
    }
}

impl<P: Plant> Controller for MpcActiveController<P> {
    fn name(&self) -> &str {
        "mpc_active"
    }

    fn step(
        &mut self,
        t: f64,
        m: &Measurement,
        reference: &dyn Reference,
    ) -> Result<Vector2<f64>, ControlError> {
        let dt = self.active.mpc().settings().dt;
        crate::reference::fill_horizon(&mut self.refs, reference, t, dt);
        let start = Instant::now();
        let g = self.active.guard(&m.x, m.fresh);
        if let Guarded::Measured(x) = g {
            self.active.observe(t, &x);
        }
        let (out, prepared) = match g.state() {
            Some(x) => {
                self.active.prepare(t, &x, &self.refs)?;
                let prepared = Instant::now();
                (self.active.feedback(&x)?, prepared)
            }
            None => (self.active.hold(&self.refs[0]), Instant::now()),
        };
        let done = Instant::now();
        self.stats
            .record(&out, [start, prepared, done], self.active.mpc_stats());
        Ok(out.u)
    }

    fn qp_stats(&self) -> Option<&QpStats> {
        Some(&self.stats)
    }

    fn faults(&self) -> FaultCounts {
        self.active.mpc_stats().faults
    }

    fn set_iteration_cap(&mut self, cap: Option<usize>) -> Result<(), ControlError> {
        self.active.set_iteration_cap(cap)
    }
}
