//! Runs a [`Scenario`]: builds the plant, the reference, the tremor and each controller, and
//! simulates them one after the other with the same inputs.

use crate::active_controller::MpcActiveController;
use crate::bmflc_paper_controller::MpcBmflcPaperController;
use crate::controllers::{Controller, MpcController, PdGravity};
use crate::faults::{guard_settings, FaultSchedule, FaultyModel};
use crate::metrics::{metrics, Metrics};
use crate::recorded::{builtin_recording, motion_torque, RecordedMotion};
use crate::reference::{Hold, Quasiperiodic, Reference};
use crate::run::{simulate_with_faults, RunError, RunSettings, Trace};
use crate::scenario::{
    ControllerKind, DiscretizationSpec, ModelKind, ParamSet, ReferenceSpec, Scenario, TremorSpec,
};
use crate::sensor::SensorSettings;
use exo_models::{ForearmModel, TaweModel, TaweParams};
use mpc::{ActiveSettings, BmflcPaperSettings, Discretization, MpcSettings};
use multibody::Plant;
use rayon::prelude::*;
use std::time::Instant;
use tremor::recording::Recording;
use tremor::{band_limited, HarmonicSum, Signal, Zero};

/// A controller to run, with its parameters.
#[derive(Debug, Clone, PartialEq)]
pub enum ControllerConfig {
    /// Hold the reference pose against gravity.
    Passive,
    /// PD + gravity feed-forward with these gains (N m/rad, N m s/rad).
    Pd {
        /// Proportional gains.
        kp: [f64; 2],
        /// Derivative gains.
        kd: [f64; 2],
    },
    /// The MPC with these settings.
    Mpc(Box<MpcSettings>),
    /// The active MPC with these MPC and estimation settings.
    MpcActive(Box<MpcSettings>, ActiveSettings),
    /// The paper's BMFLC variant with these settings.
    MpcBmflcPaper(Box<BmflcPaperSettings>),
}

/// One controller's run.
#[derive(Debug, Clone)]
pub struct ControllerRun {
    /// `passive`, `pd`, `mpc`, or a sweep label.
    pub key: String,
    /// The recorded signals.
    pub trace: Trace,
    /// Its metrics.
    pub metrics: Metrics,
    /// Simulated time over wall-clock time.
    pub realtime_factor: f64,
    /// QP solve times \[us\], one per step (empty for controllers without QPs).
    pub solve_times_us: Vec<f64>,
    /// The QPs solved, with their times, if the scenario asked to record them.
    pub qps: Vec<(f64, ocp_qp::OcpQp)>,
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

impl ScenarioResult {
    /// Amplitude of the motion in the voluntary band with `key`'s controller over the same with
    /// `passive`, per axis (`None` without a passive run, or where passive's is 0).
    pub fn voluntary_ratio(&self, key: &str) -> Option<[f64; 2]> {
        let amplitude = |k: &str| {
            self.runs
                .iter()
                .find(|r| r.key == k)
                .and_then(|r| r.metrics.voluntary_amplitude)
        };
        let (passive, this) = (amplitude("passive")?, amplitude(key)?);
        (passive.iter().all(|p| *p > 0.0)).then(|| [this[0] / passive[0], this[1] / passive[1]])
    }
}

fn params(p: ParamSet) -> TaweParams {
    match p {
        ParamSet::Simulation => TaweParams::simulation(),
        ParamSet::Controller => TaweParams::controller(),
    }
}

/// Runs every controller of `scenario` (in parallel, with the same inputs).
pub fn run_scenario(scenario: &Scenario) -> Result<ScenarioResult, RunError> {
    run_scenario_with_progress(scenario, &|_| {})
}

/// [`run_scenario`], calling `done` with each controller's key when it finishes.
pub fn run_scenario_with_progress(
    scenario: &Scenario,
    done: &(dyn Fn(&str) + Sync),
) -> Result<ScenarioResult, RunError> {
    let configs: Vec<(String, ControllerConfig)> = scenario
        .controllers
        .iter()
        .map(|kind| {
            let config = match kind {
                ControllerKind::Passive => ControllerConfig::Passive,
                ControllerKind::Pd => ControllerConfig::Pd {
                    kp: scenario.pd.kp,
                    kd: scenario.pd.kd,
                },
                ControllerKind::Mpc => ControllerConfig::Mpc(Box::new(mpc_settings(scenario))),
                ControllerKind::MpcActive => ControllerConfig::MpcActive(
                    Box::new(mpc_settings(scenario)),
                    scenario.active_settings(),
                ),
                ControllerKind::MpcBmflcPaper => {
                    ControllerConfig::MpcBmflcPaper(Box::new(BmflcPaperSettings {
                        mpc: mpc_settings(scenario),
                        ..BmflcPaperSettings::default()
                    }))
                }
            };
            (kind.key().to_string(), config)
        })
        .collect();
    Ok(ScenarioResult {
        name: scenario.name.clone(),
        runs: run_configs_with_progress(scenario, &configs, done)?,
    })
}

/// The MPC settings a scenario asks for.
pub fn mpc_settings(s: &Scenario) -> MpcSettings {
    let base = MpcSettings::default();
    let cap = |own: usize| s.mpc.max_iterations.unwrap_or(own);
    MpcSettings {
        ipm: ocp_qp::IpmSettings {
            max_iterations: cap(base.ipm.max_iterations),
            ..base.ipm
        },
        active_set: ocp_qp::ActiveSetSettings {
            max_iterations: cap(base.active_set.max_iterations),
            gram_in_prepare: s.mpc.gram_in_prepare,
            ..base.active_set
        },
        horizon: s.mpc.horizon,
        dt: s.dt,
        linearize_every: s.mpc.linearize_every,
        discretization: match s.mpc.discretization {
            DiscretizationSpec::Euler => Discretization::Euler,
            DiscretizationSpec::Zoh => Discretization::ZeroOrderHold,
        },
        weights: s.mpc.weights(),
        limits: s.mpc.limits(),
        along_prediction: s.mpc.along_prediction,
        qp_solver: s.mpc.solver.kind(),
        guard: guard_settings(s),
        ..base
    }
}

/// Runs the controllers `configs` (label, configuration) on the scenario's model, in parallel.
pub fn run_configs(
    s: &Scenario,
    configs: &[(String, ControllerConfig)],
) -> Result<Vec<ControllerRun>, RunError> {
    run_configs_with_progress(s, configs, &|_| {})
}

/// [`run_configs`], calling `done` with each run's label when it finishes (from any thread).
pub fn run_configs_with_progress(
    s: &Scenario,
    configs: &[(String, ControllerConfig)],
    done: &(dyn Fn(&str) + Sync),
) -> Result<Vec<ControllerRun>, RunError> {
    s.validate("scenario")
        .map_err(|e| RunError::Settings(e.0))?;
    let model = params(s.params);
    // The plant may depart from the controllers' (nominal) model.
    let plant = s.plant.apply(&model);
    // Each task builds its own plant: the models keep a Newton warm start in a `Cell`.
    configs
        .par_iter()
        .map(|(key, c)| {
            let run = match s.model {
                ModelKind::Forearm => run_config(
                    s,
                    &ForearmModel::new(&plant).map_err(RunError::Plant)?,
                    &ForearmModel::new(&model).map_err(RunError::Plant)?,
                    key,
                    c,
                ),
                ModelKind::Tawe => run_config(
                    s,
                    &TaweModel::new(&plant).map_err(RunError::Plant)?,
                    &TaweModel::new(&model).map_err(RunError::Plant)?,
                    key,
                    c,
                ),
            };
            done(key);
            run
        })
        .collect()
}

/// The scenario's reference.
fn reference(s: &Scenario) -> Box<dyn Reference> {
    match &s.reference {
        ReferenceSpec::Hold { pose } | ReferenceSpec::Free { pose } => Box::new(Hold(*pose)),
        ReferenceSpec::Quasiperiodic { offset } => Box::new(Quasiperiodic {
            offset: *offset,
            signal: HarmonicSum::reference(s.seed),
        }),
    }
}

/// The sum of the tremor and the voluntary torque.
struct Sum(Box<dyn Signal>, HarmonicSum);

impl Signal for Sum {
    fn value(&self, t: f64) -> [f64; 2] {
        let (a, b) = (self.0.value(t), self.1.value(t));
        [a[0] + b[0], a[1] + b[1]]
    }
}

/// The scenario's human torque on `plant`: its tremor plus its voluntary torque, if any.
fn human<P: Plant>(s: &Scenario, plant: &P) -> Result<Box<dyn Signal>, RunError> {
    let tremor = tremor_torque(s, plant)?;
    Ok(match &s.voluntary {
        None => tremor,
        Some(v) => Box::new(Sum(
            tremor,
            HarmonicSum::random(
                v.band[0],
                v.band[1],
                v.harmonics,
                v.amplitude,
                s.seed.wrapping_add(1),
            ),
        )),
    })
}

/// The recording a scenario's tremor names: an embedded one (`builtin:NAME`) or the one the
/// caller loaded.
fn recording<'a>(s: &'a Scenario, file: &str) -> Result<std::borrow::Cow<'a, Recording>, RunError> {
    if let Some(name) = file.strip_prefix("builtin:") {
        return builtin_recording(name)
            .map(std::borrow::Cow::Owned)
            .ok_or_else(|| {
                RunError::Settings(format!("`tremor.file`: no built-in recording `{name}`"))
            });
    }
    s.recording
        .as_ref()
        .map(std::borrow::Cow::Borrowed)
        .ok_or_else(|| RunError::Settings(format!("the recording `{file}` was not loaded")))
}

/// The scenario's tremor torque on `plant` (a recorded motion becomes the torque that
/// reproduces it there).
fn tremor_torque<P: Plant>(s: &Scenario, plant: &P) -> Result<Box<dyn Signal>, RunError> {
    Ok(match s.tremor {
        TremorSpec::None => Box::new(Zero),
        // The kind's band (`HarmonicSum::tremor`'s preset) unless `tremor.band` replaces it.
        TremorSpec::Parkinsonian { amplitude, .. } | TremorSpec::Essential { amplitude, .. } => {
            let (lo, hi) = s.tremor_band();
            Box::new(HarmonicSum::random(lo, hi, 7, [amplitude; 2], s.seed))
        }
        TremorSpec::Noise { amplitude, .. } => {
            let (lo, hi) = s.tremor_band();
            Box::new(band_limited(lo, hi, [amplitude; 2], 64, s.seed))
        }
        TremorSpec::Recorded {
            ref file,
            rud_channel,
            fe_channel,
            gain,
            ..
        } => {
            let rec = recording(s, file)?;
            // Never held at its last sample: a recording must cover the whole run.
            if rec.duration() < s.duration {
                return Err(RunError::Settings(format!(
                    "`tremor.file`: the recording `{file}` is {} s long, shorter than \
                     `duration` = {} s; shorten `duration` or use a longer recording",
                    rec.duration(),
                    s.duration
                )));
            }
            Box::new(
                rec.signal([rud_channel, fe_channel], [gain; 2])
                    .map_err(|e| RunError::Settings(e.to_string()))?,
            )
        }
        TremorSpec::RecordedMotion {
            ref file,
            rud_channel,
            fe_channel,
            gain,
            band,
            start,
            ..
        } => {
            let rec = recording(s, file)?;
            let motion = RecordedMotion {
                channels: [rud_channel, fe_channel],
                gain,
                band_hz: (band[0], band[1]),
                start_s: start,
                scale: 1.0,
            };
            let pose = s.reference_pose();
            Box::new(
                motion_torque(plant, pose, &rec, &motion, s.duration, s.dt)
                    .map_err(|e| RunError::Settings(format!("`tremor`: {e}")))?,
            )
        }
    })
}

/// Runs one controller (built on the nominal `model`) on `plant`.
fn run_config<P: Plant + Clone>(
    s: &Scenario,
    plant: &P,
    model: &P,
    key: &str,
    config: &ControllerConfig,
) -> Result<ControllerRun, RunError> {
    let settings = RunSettings {
        duration: s.duration,
        dt: s.dt,
        substeps: s.substeps,
        x0: s.faults.start.map(nalgebra::Vector4::from),
        sensor: SensorSettings {
            noise_std: s.measurement.noise_std,
            quantization: s.measurement.quantization,
            delay_steps: s.measurement.delay_steps,
        },
        seed: s.seed,
    };
    let steps = (s.duration / s.dt).round() as usize;
    let limits = s.mpc.limits();
    let mut faults = FaultSchedule::new(&s.faults, s.dt);
    let model = &FaultyModel::new(model.clone(), faults.linearization_switch());
    let guard = guard_settings(s);
    let mut controller: Box<dyn Controller> = match config {
        ControllerConfig::Passive => {
            Box::new(PdGravity::passive(model.clone(), limits).with_guard(guard))
        }
        ControllerConfig::Pd { kp, kd } => {
            let mut pd = PdGravity::new(model.clone(), limits).with_guard(guard);
            pd.kp = *kp;
            pd.kd = *kd;
            Box::new(pd)
        }
        ControllerConfig::Mpc(ms) => Box::new(
            MpcController::new(model.clone(), **ms, steps)
                .map_err(RunError::Control)?
                .record_qps(s.record_qps),
        ),
        ControllerConfig::MpcActive(ms, active) => Box::new(
            MpcActiveController::new(model.clone(), **ms, *active, steps)
                .map_err(RunError::Control)?,
        ),
        ControllerConfig::MpcBmflcPaper(ps) => Box::new(
            MpcBmflcPaperController::new(model.clone(), **ps, steps)
                .map_err(RunError::Control)?
                .record_qps(s.record_qps),
        ),
    };
    let (reference, human) = (reference(s), human(s, plant)?);
    let start = Instant::now();
    let trace = simulate_with_faults(
        plant,
        controller.as_mut(),
        reference.as_ref(),
        human.as_ref(),
        &settings,
        &mut faults,
    )?;
    let wall = start.elapsed().as_secs_f64();
    let metrics = metrics(&trace, controller.qp_stats(), &limits, &s.metric_settings());
    let solve_times_us = controller
        .qp_stats()
        .map_or_else(Vec::new, |q| q.solve_times_us.clone());
    let qps = controller
        .qp_stats()
        .map_or_else(Vec::new, |q| q.qps.clone());
    Ok(ControllerRun {
        key: key.to_string(),
        trace,
        metrics,
        realtime_factor: s.duration / wall.max(1e-9),
        solve_times_us,
        qps,
    })
}
