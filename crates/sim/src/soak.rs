//! The soak test (`tremor-mpc soak`): many short closed-loop runs with randomized, valid
//! settings and random faults, counting what must never happen (a torque outside the limits, a
//! non-finite torque, a controller error) and what may (fallbacks, a plant leaving its model's
//! range).
//!
//! Each run is a [`Case`]: a scenario drawn from the ranges below (all inside the scenario
//! format's documented ranges), written as TOML and read back as any scenario file is, so its
//! checks apply. Deterministic from the seed, but for the wall-clock solve times.

use crate::faults::FaultEvent;
use crate::scenario::Scenario;
use crate::{run_scenario, ScenarioError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;

/// One randomized run: the settings the soak and the property tests vary.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// `tawe` or `forearm`.
    pub tawe: bool,
    /// Controllers (scenario names).
    pub controllers: Vec<&'static str>,
    /// Duration \[s\].
    pub duration: f64,
    /// Seed of the tremor.
    pub seed: u64,
    /// Held pose `[RUD, FE]` \[rad\].
    pub pose: [f64; 2],
    /// `parkinsonian`, `essential`, `noise` or `none`, and its amplitude \[N m\].
    pub tremor: (&'static str, f64),
    /// Hand mass scale of the plant.
    pub mass_scale: f64,
    /// Sensor noise standard deviations (rad, rad/s) and delay (steps).
    pub noise_std: [f64; 4],
    /// Sensor delay in control periods.
    pub delay_steps: usize,
    /// MPC horizon, re-linearisation period and solver (`active-set`, `riccati`).
    pub horizon: usize,
    /// Re-linearise every this many steps.
    pub linearize_every: usize,
    /// The QP solver's name.
    pub solver: &'static str,
    /// Initial state (rad, rad/s); `None`: at rest on the pose.
    pub start: Option<[f64; 4]>,
    /// Injected faults.
    pub events: Vec<FaultEvent>,
}

/// The controllers a soak draws from.
pub const CONTROLLERS: [&str; 5] = ["passive", "pd", "mpc", "mpc_active", "mpc_bmflc_paper"];

impl Case {
    /// A random case from `rng`: each controller drawn with probability 1/2 (the BMFLC
    /// variant 1/10), every value inside the documented ranges, chosen where the
    /// controllers are meant to work (poses well inside the limits, tremor up to 0.3 N m,
    /// hands 0.7-1.5 times the nominal mass, small sensor noise, delays up to 2 steps, starts
    /// up to 0.15 rad and 6 rad/s off the pose, past the rate limits), with 2-8 faults.
    pub fn random(rng: &mut ChaCha8Rng) -> Case {
        let duration = rng.gen_range(1.5..4.0);
        // The paper's BMFLC variant is ten times slower than the others: drawn less often.
        let mut controllers: Vec<&'static str> = CONTROLLERS
            .iter()
            .copied()
            .filter(|c| rng.gen_bool(if *c == "mpc_bmflc_paper" { 0.1 } else { 0.5 }))
            .collect();
        if controllers.is_empty() {
            controllers.push(CONTROLLERS[rng.gen_range(0..CONTROLLERS.len())]);
        }
        let pose = [rng.gen_range(-0.4..0.2), rng.gen_range(-0.5..0.5)];
        let tremor = ["parkinsonian", "essential", "noise", "none"][rng.gen_range(0..4)];
        let start = rng.gen_bool(0.5).then(|| {
            [
                pose[0] + rng.gen_range(-0.15..0.15),
                pose[1] + rng.gen_range(-0.15..0.15),
                rng.gen_range(-6.0..6.0),
                rng.gen_range(-6.0..6.0),
            ]
        });
        let events = (0..rng.gen_range(2..=8))
            .map(|_| random_event(rng, duration))
            .collect();
        Case {
            tawe: rng.gen_bool(0.7),
            controllers,
            duration,
            seed: rng.gen(),
            pose,
            tremor: (tremor, rng.gen_range(0.0..0.3)),
            mass_scale: rng.gen_range(0.7..1.5),
            noise_std: [
                rng.gen_range(0.0..0.002),
                rng.gen_range(0.0..0.002),
                rng.gen_range(0.0..0.02),
                rng.gen_range(0.0..0.02),
            ],
            delay_steps: rng.gen_range(0..=2),
            horizon: rng.gen_range(10..=40),
            linearize_every: rng.gen_range(1..=10),
            solver: if rng.gen_bool(0.7) {
                "active-set"
            } else {
                "riccati"
            },
            start,
            events,
        }
    }

    /// The scenario, as TOML text.
    pub fn toml(&self) -> String {
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let names: Vec<String> = self.controllers.iter().map(|c| format!("{c:?}")).collect();
        let mut s = format!(
            "name = \"soak\"\nmodel = \"{}\"\nduration = {:?}\nseed = {}\ncontrollers = [{}]\n\
             [reference]\nkind = \"hold\"\npose = [{}]\n",
            if self.tawe { "tawe" } else { "forearm" },
            self.duration,
            self.seed,
            names.join(", "),
            list(&self.pose),
        );
        let (kind, amplitude) = self.tremor;
        let _ = writeln!(s, "[tremor]\nkind = \"{kind}\"");
        if kind != "none" {
            let _ = writeln!(s, "amplitude = {amplitude:?}");
        }
        let _ = write!(
            s,
            "[plant]\nmass_scale = {:?}\n[measurement]\nnoise_std = [{}]\ndelay_steps = {}\n\
             [mpc]\nhorizon = {}\nlinearize_every = {}\nsolver = \"{}\"\n[faults]\n",
            self.mass_scale,
            list(&self.noise_std),
            self.delay_steps,
            self.horizon,
            self.linearize_every,
            self.solver,
        );
        if let Some(x0) = self.start {
            let _ = writeln!(s, "start = [{}]", list(&x0));
        }
        for e in &self.events {
            let _ = writeln!(s, "[[faults.events]]\n{}", event_toml(e));
        }
        s
    }

    /// The scenario, checked as a file is.
    pub fn scenario(&self) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml(&self.toml(), "soak case")
    }
}

/// One event as the keys of a `[[faults.events]]` table.
fn event_toml(e: &FaultEvent) -> String {
    let (t, steps) = e.window();
    let mut s = format!("kind = \"{}\"\nt = {t:?}\nsteps = {steps}", e.name());
    match *e {
        FaultEvent::Nan { state, .. } | FaultEvent::Infinite { state, .. } => {
            let _ = write!(s, "\nstate = {state}");
        }
        FaultEvent::Spike { size, .. } => {
            let _ = write!(
                s,
                "\nsize = [{:?}, {:?}, {:?}, {:?}]",
                size[0], size[1], size[2], size[3]
            );
        }
        FaultEvent::QpIterationCap { cap, .. } => {
            let _ = write!(s, "\ncap = {cap}");
        }
        FaultEvent::Dropout { .. } | FaultEvent::LinearizationFailure { .. } => {}
    }
    s
}

/// A random fault in a run of `duration` s: any kind, 1-40 steps (a spike up to 1 rad or
/// 10 rad/s on one entry, a cap of 1-3 iterations).
fn random_event(rng: &mut ChaCha8Rng, duration: f64) -> FaultEvent {
    let t = rng.gen_range(0.0..duration * 0.9);
    let steps = rng.gen_range(1..=40);
    let state = rng.gen_range(0..4);
    match rng.gen_range(0..6) {
        0 => FaultEvent::Nan { t, steps, state },
        1 => FaultEvent::Infinite { t, steps, state },
        2 => FaultEvent::Dropout { t, steps },
        3 => {
            let mut size = [0.0; 4];
            let b = if state < 2 { 1.0 } else { 10.0 };
            size[state] = rng.gen_range(-b..b);
            FaultEvent::Spike {
                t,
                steps: steps.min(5),
                size,
            }
        }
        4 => FaultEvent::QpIterationCap {
            t,
            steps,
            cap: rng.gen_range(1..=3),
        },
        _ => FaultEvent::LinearizationFailure { t, steps },
    }
}

/// What a soak found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SoakReport {
    /// Control steps run, all runs and controllers together.
    pub steps: usize,
    /// Runs (one per case and controller).
    pub runs: usize,
    /// Fault events injected.
    pub faults_injected: usize,
    /// Faults the controllers counted (all kinds).
    pub faults_seen: usize,
    /// Fallback torques applied.
    pub fallbacks: usize,
    /// Steps with a torque outside the limits (must be 0).
    pub torque_limit_violations: usize,
    /// Steps with a non-finite torque (must be 0).
    pub non_finite_outputs: usize,
    /// Runs a controller error stopped (must be 0), with the first one's case and message.
    pub errors: usize,
    /// The first error: the case's TOML and the message.
    pub first_error: Option<(String, String)>,
    /// Runs whose plant left its model's range (the run ends there; allowed).
    pub ended_early: usize,
    /// Steps outside the state limits.
    pub state_limit_violations: usize,
    /// Slowest QP solve \[us\].
    pub worst_solve_time_us: f64,
}

impl SoakReport {
    /// No torque outside the limits, none non-finite, no controller error.
    pub fn passed(&self) -> bool {
        self.torque_limit_violations == 0 && self.non_finite_outputs == 0 && self.errors == 0
    }

    /// The last line of `soak --json`.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "steps": self.steps,
            "faults_injected": self.faults_injected,
            "fallbacks": self.fallbacks,
            "torque_limit_violations": self.torque_limit_violations,
            "non_finite_outputs": self.non_finite_outputs,
            "worst_solve_time_us": self.worst_solve_time_us,
        })
    }
}

/// Runs random cases from `seed` until at least `steps` control steps have run; `progress`
/// gets the steps so far after each case.
pub fn soak(steps: usize, seed: u64, progress: &dyn Fn(usize)) -> SoakReport {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut r = SoakReport::default();
    while r.steps < steps {
        let case = Case::random(&mut rng);
        let scenario = match case.scenario() {
            Ok(s) => s,
            Err(e) => {
                // A drawn case the format rejects is a bug of the generator: reported.
                record_error(&mut r, &case, e.to_string(), case.controllers.len());
                continue;
            }
        };
        match run_scenario(&scenario) {
            Ok(result) => {
                for run in &result.runs {
                    let tr = &run.trace;
                    let m = &run.metrics;
                    r.runs += 1;
                    r.steps += tr.t.len();
                    r.faults_injected += tr.injected.len();
                    r.faults_seen += tr.faults.total();
                    // The MPCs count their holds as fallbacks; PD and passive only hold.
                    r.fallbacks += if run.solve_times_us.is_empty() {
                        tr.faults.hold_steps
                    } else {
                        m.fallbacks
                    };
                    r.torque_limit_violations += m.torque_limit_violations;
                    r.non_finite_outputs +=
                        tr.u.iter()
                            .filter(|u| u.iter().any(|v| !v.is_finite()))
                            .count();
                    r.ended_early += usize::from(tr.ended_early.is_some());
                    r.state_limit_violations += m.state_limit_violations;
                    let worst = run.solve_times_us.iter().copied().fold(0.0, f64::max);
                    r.worst_solve_time_us = r.worst_solve_time_us.max(worst);
                }
            }
            Err(e) => record_error(&mut r, &case, e.to_string(), case.controllers.len()),
        }
        progress(r.steps);
    }
    r
}

fn record_error(r: &mut SoakReport, case: &Case, message: String, runs: usize) {
    r.errors += runs.max(1);
    r.first_error.get_or_insert((case.toml(), message));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_cases_are_valid_scenarios_and_differ() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let cases: Vec<Case> = (0..200).map(|_| Case::random(&mut rng)).collect();
        for c in &cases {
            let s = c.scenario().unwrap_or_else(|e| panic!("{e}\n{}", c.toml()));
            assert_eq!(s.faults.events.len(), c.events.len());
            assert_eq!(s.faults.events, c.events, "events round-trip");
        }
        assert_ne!(cases[0], cases[1]);
        let again = Case::random(&mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!(again, cases[0], "same seed, same case");
    }

    #[test]
    fn a_short_soak_passes_and_counts_its_faults() {
        // One case: the first one drawn runs whatever its length.
        let r = soak(1, 7, &|_| {});
        assert!(r.passed(), "{r:?}");
        assert!(
            r.runs > 0 && r.faults_injected > 0 && r.faults_seen > 0,
            "{r:?}"
        );
        assert_eq!(r.json().as_object().unwrap().len(), 6);
    }
}
