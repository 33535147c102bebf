//! Scenarios: what to simulate, as TOML files or built-ins. Unknown keys, wrong types and
//! out-of-range values are errors naming the source, the key and the allowed range.
//!
//! ```toml
//! name = "tawe-tremor"
//! model = "tawe"                 # forearm | tawe
//! params = "simulation"          # the plant's parameter set: simulation | controller
//! duration = 5.0                 # s
//! dt = 0.002                     # control period, s
//! substeps = 1                   # RK4 steps per control period
//! seed = 2026
//! controllers = ["passive", "pd", "mpc"]
//!
//! [reference]                    # hold: pose; quasiperiodic: offset + the authors' generator
//! kind = "hold"
//! pose = [-0.1, 0.3]             # RUD, FE (rad)
//!
//! [tremor]                       # none | parkinsonian | essential | noise
//! kind = "parkinsonian"
//! amplitude = 0.1                # N m (harmonic coefficients; noise: RMS)
//!
//! [pd]
//! kp = [10.0, 10.0]              # N m/rad
//! kd = [0.1, 0.1]                # N m s/rad
//!
//! [measurement]                 # optional; ideal by default
//! noise_std = [0.001, 0.001, 0.01, 0.01]   # rad, rad/s
//! quantization = 0.0005          # rad (angles)
//! delay_steps = 1                # control periods
//!
//! [mpc]
//! horizon = 20
//! linearize_every = 5
//! discretization = "euler"       # euler | zoh
//! along_prediction = false       # re-linearise at every stage of the last plan
//! solver = "active-set"          # active-set | riccati | clarabel
//! max_iterations = 1000          # QP iteration cap (bounded-time mode; capped = fallback)
//! gram_in_prepare = false        # active set: every row's Gram column in the prepare phase
//! ```

use serde::Deserialize;

/// A scenario could not be read or is out of range.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError(pub String);

impl core::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ScenarioError {}

/// Which wrist model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// Forearm and hand only.
    Forearm,
    /// Forearm, hand and TAWE exoskeleton.
    Tawe,
}

/// Which parameter set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ParamSet {
    /// `ppValSim`.
    Simulation,
    /// `ppValCtrlNoWKI`.
    Controller,
}

/// Which controllers to compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Hold the reference pose against gravity only.
    Passive,
    /// PD + gravity feed-forward.
    Pd,
    /// The paper's MPC.
    Mpc,
}

impl ControllerKind {
    /// The key of the summary.
    pub fn key(self) -> &'static str {
        match self {
            ControllerKind::Passive => "passive",
            ControllerKind::Pd => "pd",
            ControllerKind::Mpc => "mpc",
        }
    }
}

/// The reference.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// Hold a pose `[RUD, FE]` (rad).
    Hold {
        /// The pose.
        pose: [f64; 2],
    },
    /// `offset` plus the authors' quasi-periodic generator (10 harmonics, 0.2-0.4 Hz).
    Quasiperiodic {
        /// Mean pose `[RUD, FE]` (rad).
        offset: [f64; 2],
    },
}

/// The human (tremor) torque.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum TremorSpec {
    /// No tremor.
    None,
    /// 7 harmonics over 3-6 Hz, coefficients uniform in `+-amplitude` N m.
    Parkinsonian {
        /// Coefficient bound (N m).
        amplitude: f64,
    },
    /// 7 harmonics over 4-12 Hz.
    Essential {
        /// Coefficient bound (N m).
        amplitude: f64,
    },
    /// Band-limited noise over 3-6 Hz with this RMS per axis (N m).
    Noise {
        /// RMS (N m).
        amplitude: f64,
    },
    /// A recorded tremor (CSV of the shared gyroscope format: deg/s, no header) used as a torque
    /// proxy `gain * channel` per axis. The file is read by the caller (see
    /// [`Scenario::recording`]); a relative path is relative to the scenario file.
    Recorded {
        /// The CSV file.
        file: String,
        /// Whether the first column is time (s).
        #[serde(default)]
        has_time: bool,
        /// Sampling rate (Hz).
        rate_hz: f64,
        /// Channel driving RUD (none: zero).
        rud_channel: Option<usize>,
        /// Channel driving FE (none: zero).
        fe_channel: Option<usize>,
        /// N m per recorded unit (deg/s), in [0, 1].
        gain: f64,
    },
}

/// PD gains.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdSpec {
    /// Proportional gains (N m/rad).
    pub kp: [f64; 2],
    /// Derivative gains (N m s/rad).
    pub kd: [f64; 2],
}

impl Default for PdSpec {
    fn default() -> Self {
        Self {
            kp: [10.0; 2],
            kd: [0.1; 2],
        }
    }
}

/// MPC options.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcSpec {
    /// Horizon (1..=200).
    pub horizon: usize,
    /// Re-linearise every this many steps (>= 1).
    pub linearize_every: usize,
    /// `euler` or `zoh`.
    pub discretization: DiscretizationSpec,
    /// Re-linearise along the predicted trajectory (default false).
    pub along_prediction: bool,
    /// The QP solver (default `active-set`).
    pub solver: SolverSpec,
    /// The QP solver's iteration cap, 1..=100000 (default: the solver's own). A capped solve
    /// is a failed one: the MPC applies its documented fallback and counts it.
    pub max_iterations: Option<usize>,
    /// The active set computes every row's Gram column in the MPC's prepare phase instead of
    /// when a row is first met (default false; see `ocp_qp::ActiveSetSettings::gram_in_prepare`):
    /// a costlier prepare for a feedback step that never runs a Riccati solve for a row.
    pub gram_in_prepare: bool,
}

impl Default for MpcSpec {
    fn default() -> Self {
        Self {
            horizon: 20,
            linearize_every: 5,
            discretization: DiscretizationSpec::Euler,
            along_prediction: false,
            solver: SolverSpec::ActiveSet,
            max_iterations: None,
            gram_in_prepare: false,
        }
    }
}

/// QP solver names of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolverSpec {
    /// The dual active-set solver.
    ActiveSet,
    /// The Riccati interior-point solver.
    Riccati,
    /// Clarabel (for validation: allocates every step).
    Clarabel,
}

impl SolverSpec {
    /// The solver it names.
    pub fn kind(&self) -> ocp_qp::SolverKind {
        match self {
            SolverSpec::ActiveSet => ocp_qp::SolverKind::ActiveSet,
            SolverSpec::Riccati => ocp_qp::SolverKind::Riccati,
            SolverSpec::Clarabel => ocp_qp::SolverKind::Clarabel,
        }
    }
}

/// The measurement model of a scenario (ideal by default).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeasurementSpec {
    /// Noise standard deviation per state `[RUD, FE, dRUD, dFE]` (rad, rad/s), each in [0, 1].
    pub noise_std: [f64; 4],
    /// Angle quantisation step (rad), in [0, 0.1].
    pub quantization: f64,
    /// Delay in control periods, 0..=50.
    pub delay_steps: usize,
}

/// Discretisation names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DiscretizationSpec {
    /// Forward Euler (the paper's eq. 4).
    Euler,
    /// Exact zero-order hold.
    Zoh,
}

fn default_dt() -> f64 {
    0.002
}
fn default_substeps() -> usize {
    1
}
fn default_params() -> ParamSet {
    ParamSet::Simulation
}

/// A scenario.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name.
    pub name: String,
    /// Model.
    pub model: ModelKind,
    /// The plant's parameter set (default `simulation`).
    #[serde(default = "default_params")]
    pub params: ParamSet,
    /// Duration (s), in (0, 600].
    pub duration: f64,
    /// Control period (s), in [1e-4, 0.1] (default 0.002).
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// RK4 sub-steps per control period, 1..=100 (default 1).
    #[serde(default = "default_substeps")]
    pub substeps: usize,
    /// Seed of the tremor and reference generators.
    pub seed: u64,
    /// Controllers to run, in order.
    pub controllers: Vec<ControllerKind>,
    /// The reference.
    pub reference: ReferenceSpec,
    /// The tremor.
    pub tremor: TremorSpec,
    /// PD gains (default 10, 0.1).
    #[serde(default)]
    pub pd: PdSpec,
    /// MPC options.
    #[serde(default)]
    pub mpc: MpcSpec,
    /// The measurement model (default ideal).
    #[serde(default)]
    pub measurement: MeasurementSpec,
    /// The recording of a `recorded` tremor, read by the caller (the CLI) after parsing.
    #[serde(skip)]
    pub recording: Option<tremor::recording::Recording>,
    /// Keep every MPC QP for dumping (set by `run --dump-qp`, not a file key).
    #[serde(skip)]
    pub record_qps: bool,
}

fn range(source: &str, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(ScenarioError(format!(
            "{source}: `{key}` = {v} is outside the allowed range [{lo}, {hi}]"
        )))
    }
}

impl Scenario {
    /// Parses and validates TOML text; `source` names it in errors (a file path or `built-in`).
    pub fn from_toml(text: &str, source: &str) -> Result<Self, ScenarioError> {
        let s: Scenario =
            toml::from_str(text).map_err(|e| ScenarioError(format!("{source}: {e}")))?;
        s.validate(source)?;
        Ok(s)
    }

    /// Checks ranges.
    pub fn validate(&self, source: &str) -> Result<(), ScenarioError> {
        range(source, "duration", self.duration, 1e-3, 600.0)?;
        range(source, "dt", self.dt, 1e-4, 0.1)?;
        range(source, "substeps", self.substeps as f64, 1.0, 100.0)?;
        if self.controllers.is_empty() {
            return Err(ScenarioError(format!(
                "{source}: `controllers` must name at least one of passive, pd, mpc"
            )));
        }
        let pose = match &self.reference {
            ReferenceSpec::Hold { pose } => pose,
            ReferenceSpec::Quasiperiodic { offset } => offset,
        };
        range(source, "reference RUD", pose[0], -0.79, 0.44)?;
        range(source, "reference FE", pose[1], -1.31, 1.31)?;
        match self.tremor {
            TremorSpec::None => {}
            TremorSpec::Parkinsonian { amplitude }
            | TremorSpec::Essential { amplitude }
            | TremorSpec::Noise { amplitude } => {
                range(source, "tremor.amplitude", amplitude, 0.0, 5.0)?
            }
            TremorSpec::Recorded { rate_hz, gain, .. } => {
                range(source, "tremor.rate_hz", rate_hz, 1.0, 1e5)?;
                range(source, "tremor.gain", gain, 0.0, 1.0)?;
            }
        }
        for a in 0..2 {
            range(source, "pd.kp", self.pd.kp[a], 0.0, 1e4)?;
            range(source, "pd.kd", self.pd.kd[a], 0.0, 1e3)?;
        }
        range(source, "mpc.horizon", self.mpc.horizon as f64, 1.0, 200.0)?;
        for v in self.measurement.noise_std {
            range(source, "measurement.noise_std", v, 0.0, 1.0)?;
        }
        range(
            source,
            "measurement.quantization",
            self.measurement.quantization,
            0.0,
            0.1,
        )?;
        range(
            source,
            "measurement.delay_steps",
            self.measurement.delay_steps as f64,
            0.0,
            50.0,
        )?;
        if let Some(it) = self.mpc.max_iterations {
            range(source, "mpc.max_iterations", it as f64, 1.0, 1e5)?;
        }
        range(
            source,
            "mpc.linearize_every",
            self.mpc.linearize_every as f64,
            1.0,
            1000.0,
        )?;
        Ok(())
    }

    /// The tremor band \[Hz\] of the metrics: 4-12 for essential tremor, 3-6 otherwise.
    pub fn tremor_band(&self) -> (f64, f64) {
        match self.tremor {
            TremorSpec::Essential { .. } => (4.0, 12.0),
            _ => (3.0, 6.0),
        }
    }

    /// The built-in scenarios (the paper's settings).
    pub fn builtins() -> Vec<Scenario> {
        BUILTINS
            .iter()
            .map(|(name, text)| {
                Scenario::from_toml(text, &format!("built-in `{name}`"))
                    .expect("built-ins are valid")
            })
            .collect()
    }

    /// The built-in called `name`.
    pub fn builtin(name: &str) -> Option<Scenario> {
        Self::builtins().into_iter().find(|s| s.name == name)
    }
}

/// The built-in scenarios as TOML (also the examples of the format).
pub const BUILTINS: [(&str, &str); 3] = [
    (
        "tawe-tremor",
        r#"name = "tawe-tremor"
model = "tawe"
duration = 5.0
seed = 2026
controllers = ["passive", "pd", "mpc"]
[reference]
kind = "hold"
pose = [-0.1, 0.3]
[tremor]
kind = "parkinsonian"
amplitude = 0.1
"#,
    ),
    (
        "tawe-tracking",
        r#"name = "tawe-tracking"
model = "tawe"
duration = 10.0
seed = 2026
controllers = ["pd", "mpc"]
[reference]
kind = "quasiperiodic"
offset = [-0.1, 0.2]
[tremor]
kind = "none"
"#,
    ),
    (
        "forearm-tracking",
        r#"name = "forearm-tracking"
model = "forearm"
duration = 10.0
seed = 2026
controllers = ["pd", "mpc"]
[reference]
kind = "quasiperiodic"
offset = [-0.1, 0.2]
[tremor]
kind = "none"
"#,
    ),
];
