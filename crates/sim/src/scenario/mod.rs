//! Scenarios: what to simulate, as TOML files or built-ins. Unknown keys, wrong types and
//! out-of-range values are errors naming the source, the key and the allowed range.
//!
//! ```toml
//! name = "tawe-tremor"           # names the output folder: letters, digits, - _ . (<= 64)
//! model = "tawe"                 # forearm | tawe
//! params = "simulation"          # the plant's parameter set: simulation | controller
//! duration = 5.0                 # s
//! dt = 0.002                     # control period, s
//! substeps = 1                   # RK4 steps per control period
//! settle = 1.0                   # s; the metrics start after it (< duration)
//! seed = 2026
//! controllers = ["passive", "pd", "mpc"]   # also mpc_active, mpc_bmflc_paper
//!
//! [reference]                    # hold: pose; quasiperiodic: offset + the authors' generator;
//! kind = "hold"                  #   free: pose, no known reference (the wearer moves)
//! pose = [-0.1, 0.3]             # RUD, FE (rad)
//!
//! [tremor]                       # none | parkinsonian | essential | noise | recorded |
//! kind = "parkinsonian"          #   recorded-motion (see TremorSpec)
//! amplitude = 0.1                # N m (harmonic coefficients; noise: RMS)
//! band = [3.0, 6.0]              # Hz, optional (default: the kind's, 3-6 or essential 4-12)
//!
//! [voluntary]                    # optional: the wearer's own slow torque, added to the tremor
//! amplitude = [0.05, 0.02]       # N m per axis (harmonic coefficients)
//! band = [0.2, 0.5]              # Hz
//! harmonics = 4
//!
//! [plant]                        # optional: the plant departs from the controllers' model
//! mass_scale = 1.0               # hand mass and inertia scale
//! inertia_scale = 1.0            # hand inertia about its centre of mass
//! com_scale = 1.0                # distance of the hand's centre of mass from the wrist joint
//! damping_scale = 1.0            # wrist damping (RUD, FE, SP)
//! sp_coupling = 1.0              # the wrist SP constraint's coupling (SP ~ -c RUD FE / 4)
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
//! q = [200.0, 1000.0, 0.1, 0.1]  # weights (paper's convention), also mpc_active's
//! p = [200.0, 1000.0, 0.1, 0.1]
//! r = [0.4, 0.4]
//! x_min = [-0.79, -1.31, -4.71, -4.71]  # state limits (rad, rad/s), soft in the QP
//! x_max = [0.44, 1.31, 4.71, 4.71]
//! u_min = [-9.5, -12.0]          # torque limits (N m) of every controller
//! u_max = [11.0, 7.0]
//!
//! [active]                       # mpc_active (all optional; see mpc::ActiveSettings)
//! estimator = "kalman"           # kalman (steady gain) | kalman-shaped | bmflc | wflc
//! band = [2.5, 13.0]             # Hz
//! spacing = 0.5                  # Hz
//! mu = 0.004                     # adaptation gain per sample (BMFLC)
//! voluntary_hz = 1.0             # Hz, voluntary low-pass
//! hold = 1.0                     # 0 follow the wearer .. 1 hold the reference (free: 0)
//! max_torque = 5.0               # N m, forecast bound
//! ```

use serde::{Deserialize, Serialize};

mod builtins;
mod checks;
mod load;
mod overrides;
mod plant;
mod specs;

pub use builtins::BUILTINS;
pub use checks::{MAX_NAME_LEN, MIN_HORIZON_S};
pub use overrides::Override;
pub use specs::{ActiveSpec, DiscretizationSpec, EstimatorSpec, MpcSpec, PdSpec, SolverSpec};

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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// Forearm and hand only.
    Forearm,
    /// Forearm, hand and TAWE exoskeleton.
    Tawe,
}

/// Which parameter set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ParamSet {
    /// `ppValSim`.
    Simulation,
    /// `ppValCtrlNoWKI`.
    Controller,
}

/// Which controllers to compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Hold the reference pose against gravity only.
    Passive,
    /// PD + gravity feed-forward.
    Pd,
    /// The paper's MPC.
    Mpc,
    /// The active controller: tremor forecast and cancellation, voluntary motion let through.
    #[serde(rename = "mpc_active")]
    MpcActive,
    /// The paper's BMFLC variant (eq. 13-18): amplitudes as decision variables.
    #[serde(rename = "mpc_bmflc_paper")]
    MpcBmflcPaper,
}

impl ControllerKind {
    /// The key of the summary.
    pub fn key(self) -> &'static str {
        match self {
            ControllerKind::Passive => "passive",
            ControllerKind::Pd => "pd",
            ControllerKind::Mpc => "mpc",
            ControllerKind::MpcActive => "mpc_active",
            ControllerKind::MpcBmflcPaper => "mpc_bmflc_paper",
        }
    }
}

/// The reference.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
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
    /// No known reference: the wearer moves as they wish from `pose`. Controllers that need a
    /// reference (`passive`'s gravity hold, `pd`, `mpc`) hold `pose`; `mpc_active` follows
    /// the wearer (its `active.hold` defaults to 0 here, 1 otherwise).
    Free {
        /// The starting pose `[RUD, FE]` (rad).
        pose: [f64; 2],
    },
}

/// The human (tremor) torque.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum TremorSpec {
    /// No tremor.
    None,
    /// 7 harmonics over 3-6 Hz (or `band`), coefficients uniform in `+-amplitude` N m.
    Parkinsonian {
        /// Coefficient bound (N m).
        amplitude: f64,
        /// The band \[Hz\] instead of 3-6 (also the metrics' tremor band), within [0.5, 30].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        band: Option<[f64; 2]>,
    },
    /// 7 harmonics over 4-12 Hz (or `band`).
    Essential {
        /// Coefficient bound (N m).
        amplitude: f64,
        /// The band \[Hz\] instead of 4-12, within [0.5, 30].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        band: Option<[f64; 2]>,
    },
    /// Band-limited noise over 3-6 Hz (or `band`) with this RMS per axis (N m).
    Noise {
        /// RMS (N m).
        amplitude: f64,
        /// The band \[Hz\] instead of 3-6, within [0.5, 30].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        band: Option<[f64; 2]>,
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
    /// A recorded tremor motion (gyroscope rates, integrated and band-passed to `band`) turned
    /// into the human torque that reproduces it on the wrist model under `passive` (see
    /// `sim::motion_torque`). `file = "builtin:chfig7"` names the copy embedded in the crate.
    #[serde(rename = "recorded-motion")]
    RecordedMotion {
        /// The CSV file, or `builtin:NAME`.
        file: String,
        /// Whether the first column is time (s).
        #[serde(default)]
        has_time: bool,
        /// Sampling rate (Hz), in [1, 1e5].
        rate_hz: f64,
        /// Channel driving RUD (none: zero).
        rud_channel: Option<usize>,
        /// Channel driving FE (none: zero).
        fe_channel: Option<usize>,
        /// rad per recorded unit integrated, per axis (`-pi/180` for a deg/s channel with
        /// flexion positive: the model's +FE is extension), each in [-1, 1].
        gain: [f64; 2],
        /// The tremor band kept \[Hz\] (default 3-7, where the shared recordings' tremor lies).
        #[serde(default = "default_recorded_band")]
        band: [f64; 2],
        /// Where in the recording the run starts (s, default 0).
        #[serde(default)]
        start: f64,
    },
}

fn default_recorded_band() -> [f64; 2] {
    let (lo, hi) = crate::recorded::DEFAULT_BAND_HZ;
    [lo, hi]
}

/// The wearer's voluntary torque, added to the tremor: a seeded sum of harmonics in a slow
/// band (the authors' generator, [`tremor::HarmonicSum::random`], seeded with `seed + 1`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct VoluntarySpec {
    /// Coefficient bound per axis `[RUD, FE]` (N m), each in [0, 5].
    pub amplitude: [f64; 2],
    /// Band \[Hz\], within [0.01, 2] (default 0.2-0.5).
    #[serde(default = "default_voluntary_band")]
    pub band: [f64; 2],
    /// Number of harmonics, 1..=50 (default 4).
    #[serde(default = "default_voluntary_harmonics")]
    pub harmonics: usize,
}

fn default_voluntary_band() -> [f64; 2] {
    [0.2, 0.5]
}
fn default_voluntary_harmonics() -> usize {
    4
}

/// The plant's departures from the controllers' model (the controllers keep the nominal one);
/// every key a dimensionless scale of a nominal value, default 1 (applied by
/// [`PlantSpec::apply`]).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSpec {
    /// Scale of the hand's mass (and with it its inertia), in [0.1, 5].
    pub mass_scale: f64,
    /// Scale of the hand's inertia about its centre of mass (on top of `mass_scale`), in
    /// [0.1, 5].
    pub inertia_scale: f64,
    /// Scale of the distance of the hand's centre of mass from the wrist joint (the wrist axes'
    /// intersection), in [0.1, 3].
    pub com_scale: f64,
    /// Scale of the wrist's viscous damping (RUD, FE, SP), in [0, 10].
    pub damping_scale: f64,
    /// Scale of the wrist SP constraint's coupling (`SP ~ -sp_coupling RUD FE / 4`), in
    /// [0.1, 3].
    pub sp_coupling: f64,
}

impl Default for PlantSpec {
    fn default() -> Self {
        Self {
            mass_scale: 1.0,
            inertia_scale: 1.0,
            com_scale: 1.0,
            damping_scale: 1.0,
            sp_coupling: 1.0,
        }
    }
}

/// The measurement model of a scenario (ideal by default).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeasurementSpec {
    /// Noise standard deviation per state `[RUD, FE, dRUD, dFE]` (rad, rad/s), each in [0, 1].
    pub noise_std: [f64; 4],
    /// Angle quantisation step (rad), in [0, 0.1].
    pub quantization: f64,
    /// Delay in control periods, 0..=50.
    pub delay_steps: usize,
}

fn default_dt() -> f64 {
    0.002
}
fn default_substeps() -> usize {
    1
}
fn default_settle() -> f64 {
    crate::MetricSettings::default().settle
}
fn default_params() -> ParamSet {
    ParamSet::Simulation
}

/// A scenario.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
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
    /// Settling window (s): the metrics ignore the samples before it; in [0, 600] and shorter
    /// than `duration` (default 1).
    #[serde(default = "default_settle")]
    pub settle: f64,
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
    /// `mpc_active`'s own settings (every key optional).
    #[serde(default)]
    pub active: ActiveSpec,
    /// The wearer's voluntary torque (default none).
    #[serde(default)]
    pub voluntary: Option<VoluntarySpec>,
    /// The plant's departures from the controllers' model (default none).
    #[serde(default)]
    pub plant: PlantSpec,
    /// The measurement model (default ideal).
    #[serde(default)]
    pub measurement: MeasurementSpec,
    /// Injected faults (default none; see [`crate::faults`]).
    #[serde(default)]
    pub faults: crate::faults::FaultSpec,
    /// The recording of a `recorded` tremor, read by the caller (the CLI) after parsing.
    #[serde(skip)]
    pub recording: Option<tremor::recording::Recording>,
    /// Keep every MPC QP for dumping (set by `run --dump-qp`, not a file key).
    #[serde(skip)]
    pub record_qps: bool,
}

pub(crate) fn range(
    source: &str,
    key: &str,
    v: f64,
    lo: f64,
    hi: f64,
) -> Result<(), ScenarioError> {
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
        checks::name(source, &self.name)?;
        range(source, "duration", self.duration, 1e-3, 600.0)?;
        range(source, "settle", self.settle, 0.0, 600.0)?;
        range(source, "dt", self.dt, 1e-4, 0.1)?;
        range(source, "substeps", self.substeps as f64, 1.0, 100.0)?;
        if self.controllers.is_empty() {
            return Err(ScenarioError(format!(
                "{source}: `controllers` must name at least one of passive, pd, mpc, mpc_active, mpc_bmflc_paper"
            )));
        }
        for (i, c) in self.controllers.iter().enumerate() {
            if self.controllers[..i].contains(c) {
                return Err(ScenarioError(format!(
                    "{source}: `controllers` names `{}` twice",
                    c.key()
                )));
            }
        }
        let pose = self.reference_pose();
        range(source, "reference RUD", pose[0], -0.79, 0.44)?;
        range(source, "reference FE", pose[1], -1.31, 1.31)?;
        match self.tremor {
            TremorSpec::None => {}
            TremorSpec::Parkinsonian { amplitude, band }
            | TremorSpec::Essential { amplitude, band }
            | TremorSpec::Noise { amplitude, band } => {
                range(source, "tremor.amplitude", amplitude, 0.0, 5.0)?;
                if let Some([lo, hi]) = band {
                    range(source, "tremor.band[0]", lo, 0.5, 30.0)?;
                    range(source, "tremor.band[1]", hi, lo, 30.0)?;
                }
            }
            TremorSpec::Recorded { rate_hz, gain, .. } => {
                range(source, "tremor.rate_hz", rate_hz, 1.0, 1e5)?;
                range(source, "tremor.gain", gain, 0.0, 1.0)?;
            }
            TremorSpec::RecordedMotion {
                rate_hz,
                gain,
                band,
                start,
                ..
            } => {
                range(source, "tremor.rate_hz", rate_hz, 1.0, 1e5)?;
                for g in gain {
                    range(source, "tremor.gain", g, -1.0, 1.0)?;
                }
                range(source, "tremor.band[0]", band[0], 0.1, 0.45 * rate_hz)?;
                range(source, "tremor.band[1]", band[1], band[0], 0.45 * rate_hz)?;
                range(source, "tremor.start", start, 0.0, 1e5)?;
            }
        }
        if let Some(v) = &self.voluntary {
            for a in v.amplitude {
                range(source, "voluntary.amplitude", a, 0.0, 5.0)?;
            }
            range(source, "voluntary.band[0]", v.band[0], 0.01, 2.0)?;
            range(source, "voluntary.band[1]", v.band[1], v.band[0], 2.0)?;
            range(source, "voluntary.harmonics", v.harmonics as f64, 1.0, 50.0)?;
        }
        self.plant.validate(source)?;
        self.mpc.validate(source)?;
        self.active.validate(source, self.dt)?;
        for a in 0..2 {
            range(source, "pd.kp", self.pd.kp[a], 0.0, 1e4)?;
            range(source, "pd.kd", self.pd.kd[a], 0.0, 1e3)?;
        }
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
        self.faults.validate(source)?;
        checks::timing(self, source)
    }

    /// The reference's pose `[RUD, FE]` (rad): the held pose, or the quasi-periodic offset.
    pub fn reference_pose(&self) -> [f64; 2] {
        match &self.reference {
            ReferenceSpec::Hold { pose } | ReferenceSpec::Free { pose } => *pose,
            ReferenceSpec::Quasiperiodic { offset } => *offset,
        }
    }

    /// `mpc_active`'s settings: `[active]` with `hold` 0 for a free reference and 1 otherwise
    /// unless set.
    pub fn active_settings(&self) -> mpc::ActiveSettings {
        let free = matches!(self.reference, ReferenceSpec::Free { .. });
        mpc::ActiveSettings {
            hold: self.active.hold.unwrap_or(if free { 0.0 } else { 1.0 }),
            ..self.active.settings()
        }
    }

    /// The tremor band \[Hz\] of the metrics: 4-12 for essential tremor, a recorded motion's
    /// own band, 3-6 otherwise.
    pub fn tremor_band(&self) -> (f64, f64) {
        match self.tremor {
            TremorSpec::Parkinsonian {
                band: Some([lo, hi]),
                ..
            }
            | TremorSpec::Essential {
                band: Some([lo, hi]),
                ..
            }
            | TremorSpec::Noise {
                band: Some([lo, hi]),
                ..
            } => (lo, hi),
            TremorSpec::Essential { .. } => (4.0, 12.0),
            TremorSpec::RecordedMotion { band, .. } => (band[0], band[1]),
            _ => (3.0, 6.0),
        }
    }

    /// The metrics' settings: this scenario's settling window and tremor band, Welch
    /// segments of 1 s at its control rate.
    pub fn metric_settings(&self) -> crate::MetricSettings {
        crate::MetricSettings {
            settle: self.settle,
            band: self.tremor_band(),
            segment: (1.0 / self.dt).round() as usize,
            ..crate::MetricSettings::default()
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
