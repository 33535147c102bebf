//! Runs a [`Scenario`]: builds the plant, the reference, the tremor and each controller, and
//! simulates them one after the other with the same inputs.

use crate::controllers::{Controller, MpcController, Passive, PdGravity};
use crate::metrics::{metrics, MetricSettings, Metrics};
use crate::reference::{Hold, Quasiperiodic, Reference};
use crate::run::{simulate, RunError, RunSettings, Trace};
use crate::scenario::{
    ControllerKind, DiscretizationSpec, ModelKind, ParamSet, ReferenceSpec, Scenario, TremorSpec,
};
use exo_models::{ForearmModel, TaweModel, TaweParams};
use mpc::{Discretization, Limits, MpcSettings};
use multibody::Plant;
use std::time::Instant;
use tremor::{band_limited, HarmonicSum, Signal, TremorPreset, Zero};

/// One controller's run.
#[derive(Debug, Clone)]
pub struct ControllerRun {
    /// `passive`, `pd` or `mpc`.
    pub key: &'static str,
    /// The recorded signals.
    pub trace: Trace,
    /// Its metrics.
    pub metrics: Metrics,
    /// Simulated time over wall-clock time.
    pub realtime_factor: f64,
    /// QP solve times [us], one per step (empty for controllers without QPs).
    pub solve_times_us: Vec<f64>,
}

/// A scenario's runs.
#[derive(Debug, Clone)]
pub struct ScenarioResult {
    /// The scenario's name.
    pub name: String,
    /// One run per controller, in the scenario's order.
    pub runs: Vec<ControllerRun>,
}

impl ScenarioResult {
    /// Tremor-band error power of `key`'s run relative to the passive run, as the fraction
    /// removed per axis (`None` without a passive run or band powers).
    pub fn band_reduction(&self, key: &str) -> Option<[f64; 2]> {
        let passive = self
            .runs
            .iter()
            .find(|r| r.key == "passive")?
            .metrics
            .band_power?;
        let this = self
            .runs
            .iter()
            .find(|r| r.key == key)?
            .metrics
            .band_power?;
        Some([0, 1].map(|a| {
            if passive[a] > 0.0 {
                1.0 - this[a] / passive[a]
            } else {
                0.0
            }
        }))
    }
}

fn params(p: ParamSet) -> TaweParams {
    match p {
        ParamSet::Simulation => TaweParams::simulation(),
        ParamSet::Controller => TaweParams::controller(),
    }
}

/// Runs every controller of `scenario`.
pub fn run_scenario(scenario: &Scenario) -> Result<ScenarioResult, RunError> {
    scenario
        .validate("scenario")
        .map_err(|e| RunError::Settings(e.0))?;
    let p = params(scenario.params);
    match scenario.model {
        ModelKind::Forearm => run_with(scenario, ForearmModel::new(&p).map_err(RunError::Plant)?),
        ModelKind::Tawe => run_with(scenario, TaweModel::new(&p).map_err(RunError::Plant)?),
    }
}

fn run_with<P: Plant + Clone>(s: &Scenario, plant: P) -> Result<ScenarioResult, RunError> {
    let reference: Box<dyn Reference> = match &s.reference {
        ReferenceSpec::Hold { pose } => Box::new(Hold(*pose)),
        ReferenceSpec::Quasiperiodic { offset } => Box::new(Quasiperiodic {
            offset: *offset,
            signal: HarmonicSum::reference(s.seed),
        }),
    };
    let tremor: Box<dyn Signal> = match s.tremor {
        TremorSpec::None => Box::new(Zero),
        TremorSpec::Parkinsonian { amplitude } => Box::new(HarmonicSum::tremor(
            TremorPreset::Parkinsonian,
            amplitude,
            s.seed,
        )),
        TremorSpec::Essential { amplitude } => Box::new(HarmonicSum::tremor(
            TremorPreset::Essential,
            amplitude,
            s.seed,
        )),
        TremorSpec::Noise { amplitude } => {
            Box::new(band_limited(3.0, 6.0, [amplitude; 2], 64, s.seed))
        }
    };
    let band = s.tremor_band();
    let settings = RunSettings {
        duration: s.duration,
        dt: s.dt,
        substeps: s.substeps,
        x0: None,
    };
    let steps = (s.duration / s.dt).round() as usize;
    let limits = Limits::paper();
    let mut runs = Vec::new();
    for kind in &s.controllers {
        let mut controller: Box<dyn Controller> = match kind {
            ControllerKind::Passive => Box::new(Passive::new(plant.clone(), limits)),
            ControllerKind::Pd => {
                let mut pd = PdGravity::new(plant.clone(), limits);
                pd.kp = s.pd.kp;
                pd.kd = s.pd.kd;
                Box::new(pd)
            }
            ControllerKind::Mpc => {
                let ms = MpcSettings {
                    horizon: s.mpc.horizon,
                    dt: s.dt,
                    linearize_every: s.mpc.linearize_every,
                    discretization: match s.mpc.discretization {
                        DiscretizationSpec::Euler => Discretization::Euler,
                        DiscretizationSpec::Zoh => Discretization::ZeroOrderHold,
                    },
                    limits,
                    ..MpcSettings::default()
                };
                Box::new(MpcController::new(plant.clone(), ms, steps).map_err(RunError::Control)?)
            }
        };
        let start = Instant::now();
        let trace = simulate(
            &plant,
            controller.as_mut(),
            reference.as_ref(),
            tremor.as_ref(),
            &settings,
        )?;
        let wall = start.elapsed().as_secs_f64();
        let metrics = metrics(
            &trace,
            controller.qp_stats(),
            &limits,
            &MetricSettings {
                band,
                ..MetricSettings::default()
            },
        );
        let solve_times_us = controller
            .qp_stats()
            .map_or_else(Vec::new, |q| q.solve_times_us.clone());
        runs.push(ControllerRun {
            key: kind.key(),
            trace,
            metrics,
            realtime_factor: s.duration / wall.max(1e-9),
            solve_times_us,
        });
    }
    Ok(ScenarioResult {
        name: s.name.clone(),
        runs,
    })
}
