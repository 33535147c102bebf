//! Fault responses of the MPCs (`Mpc`, `ActiveMpc`, `MpcBmflcPaper`), one test per fault kind:
//! a NaN or infinite sample, a stale one (dropout), a spike, a start outside the state
//! limits, the QP at its iteration cap or infeasible, a linearisation failing. Each checks the
//! documented response, its counter, and that the torque stays finite and inside the limits.

use exo_models::{ForearmModel, TaweModel, TaweParams};
use mpc::{
    ActiveMpc, ActiveSettings, BmflcPaperSettings, ControlError, Guarded, Limits, Mpc,
    MpcBmflcPaper, MpcSettings,
};
use multibody::{ControlAffine, Linearization, ModelError, Plant, Scalar, WristTerms, NU, NX};
use nalgebra::{SVector, Vector2, Vector4};
use ocp_qp::{IpmSettings, SolveStatus, SolverKind};
use std::cell::Cell;
use std::rc::Rc;

const TARGET: Vector4<f64> = Vector4::new(-0.1, 0.3, 0.0, 0.0);

fn rk4<P: Plant>(p: &P, x: &Vector4<f64>, u: &Vector2<f64>, dt: f64) -> Vector4<f64> {
    let h = Vector2::zeros();
    let f = |z: &Vector4<f64>| p.dynamics(z, u, &h).unwrap();
    let k1 = f(x);
    let k2 = f(&(x + k1 * (dt / 2.0)));
    let k3 = f(&(x + k2 * (dt / 2.0)));
    let k4 = f(&(x + k3 * dt));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

fn assert_inside(u: &Vector2<f64>, limits: &Limits) {
    for i in 0..2 {
        assert!(
            u[i].is_finite() && u[i] >= limits.u_min[i] && u[i] <= limits.u_max[i],
            "torque {u:?} outside the limits"
        );
    }
}

/// One guarded step of `mpc` on the sample `x` (`fresh = false`: none).
fn step<P: Plant>(
    mpc: &mut Mpc<P>,
    x: &Vector4<f64>,
    fresh: bool,
) -> (Guarded, mpc::ControlOutput) {
    let n = mpc.settings().horizon;
    let (refs, h) = (vec![TARGET; n + 1], vec![Vector2::zeros(); n]);
    let g = mpc.guard(x, fresh);
    let out = match g.state() {
        Some(x) => {
            mpc.prepare(&x, &refs, &h).unwrap();
            mpc.feedback(&x).unwrap()
        }
        None => mpc.hold(&refs[0]),
    };
    assert_inside(&out.u, &mpc.settings().limits);
    (g, out)
}

/// Runs the closed loop on `plant` from `x0` for `steps` steps; `corrupt(k, x)` gives the
/// sample and its freshness. Returns the true states.
fn closed_loop<P: Plant>(
    mpc: &mut Mpc<P>,
    plant: &P,
    x0: Vector4<f64>,
    steps: usize,
    mut corrupt: impl FnMut(usize, &Vector4<f64>) -> (Vector4<f64>, bool),
) -> Vec<Vector4<f64>> {
    let dt = mpc.settings().dt;
    let mut x = x0;
    let mut xs = vec![x];
    for k in 0..steps {
        let (m, fresh) = corrupt(k, &x);
        let (_, out) = step(mpc, &m, fresh);
        x = rk4(plant, &x, &out.u, dt);
        xs.push(x);
    }
    xs
}

fn tawe() -> TaweModel {
    TaweModel::new(&TaweParams::simulation()).unwrap()
}

#[test]
fn a_nan_into_feedback_gives_the_safe_hold_not_an_error() {
    let plant = tawe();
    let mut mpc = Mpc::new(plant, MpcSettings::default()).unwrap();
    let n = mpc.settings().horizon;
    let (refs, h) = (vec![TARGET; n + 1], vec![Vector2::zeros(); n]);
    mpc.prepare(&TARGET, &refs, &h).unwrap();
    mpc.feedback(&TARGET).unwrap();
    let out = mpc
        .feedback(&Vector4::new(f64::NAN, 0.3, 0.0, f64::INFINITY))
        .unwrap();
    assert_inside(&out.u, &mpc.settings().limits);
    assert_eq!((out.status, out.fallback), (None, true));
    let f = mpc.stats().faults;
    assert_eq!((f.non_finite, f.hold_steps), (1, 1));
    // The hold is the passive gravity hold: close to the solved torque at rest on the pose.
    let solved = mpc.feedback(&TARGET).unwrap().u;
    assert!((out.u - solved).amax() < 0.5, "{:?} vs {solved:?}", out.u);
}

#[test]
fn nan_and_infinite_samples_run_on_the_prediction_and_the_loop_holds() {
    let plant = tawe();
    let mut mpc = Mpc::new(plant.clone(), MpcSettings::default()).unwrap();
    let xs = closed_loop(&mut mpc, &plant, TARGET, 300, |k, x| {
        let mut m = *x;
        match k {
            100..=104 => m[1] = f64::NAN,
            150..=152 => m[3] = f64::INFINITY,
            _ => {}
        }
        (m, true)
    });
    let f = mpc.stats().faults;
    assert_eq!((f.non_finite, f.predicted_steps, f.hold_steps), (8, 8, 0));
    let worst = xs.iter().map(|x| (x - TARGET).fixed_rows::<2>(0).amax());
    assert!(
        worst.fold(0.0, f64::max) < 0.01,
        "the pose is held through the faults"
    );
}

#[test]
fn a_dropout_is_bridged_by_the_prediction_then_held_and_recovered() {
    let plant = tawe();
    let mut mpc = Mpc::new(plant.clone(), MpcSettings::default()).unwrap();
    let mut last = TARGET;
    let mut outputs = Vec::new();
    let dt = mpc.settings().dt;
    let mut x = TARGET + Vector4::new(0.0, 0.02, 0.0, 0.0);
    for k in 0..400 {
        // A 40-step dropout: the sensor repeats its last sample.
        let fresh = !(100..140).contains(&k);
        if fresh {
            last = x;
        }
        let (g, out) = step(&mut mpc, &last, fresh);
        if (100..110).contains(&k) {
            // The prediction follows the true state.
            let p = g.state().expect("predicted");
            assert!(
                (p - x).fixed_rows::<2>(0).amax() < 2e-3,
                "step {k}: {p:?} vs {x:?}"
            );
        }
        outputs.push((g, out));
        x = rk4(&plant, &x, &out.u, dt);
    }
    let f = mpc.stats().faults;
    assert_eq!((f.stale, f.predicted_steps, f.hold_steps), (40, 10, 30));
    assert_eq!(outputs[115].0, Guarded::Hold);
    assert!(outputs[115].1.fallback && outputs[115].1.status.is_none());
    assert!(matches!(outputs[140].0, Guarded::Measured(_)));
    assert!(
        (x - TARGET).fixed_rows::<2>(0).amax() < 0.01,
        "recovered: {x:?}"
    );
}

#[test]
fn a_spike_is_rejected_and_a_lasting_jump_resynchronises() {
    let plant = tawe();
    let mut mpc = Mpc::new(plant.clone(), MpcSettings::default()).unwrap();
    let spike = Vector4::new(0.0, 0.5, 0.0, 0.0);
    let xs = closed_loop(&mut mpc, &plant, TARGET, 200, |k, x| {
        (if (50..52).contains(&k) { x + spike } else { *x }, true)
    });
    assert_eq!(mpc.stats().faults.spikes, 2);
    let worst = xs.iter().map(|x| (x - TARGET).fixed_rows::<2>(0).amax());
    assert!(
        worst.fold(0.0, f64::max) < 0.01,
        "a rejected spike moves nothing"
    );
    // A sensor offset that stays: rejected for the prediction window, then accepted.
    let mut mpc = Mpc::new(plant.clone(), MpcSettings::default()).unwrap();
    let mut seen = Vec::new();
    closed_loop(&mut mpc, &plant, TARGET, 40, |k, x| {
        let m = if k >= 10 { x + spike } else { *x };
        seen.push(m);
        (m, true)
    });
    assert_eq!(mpc.stats().faults.spikes, 10);
    assert_eq!(mpc.stats().faults.hold_steps, 0);
}

#[test]
fn a_start_outside_the_limits_is_counted_and_brought_back() {
    let plant = tawe();
    let mut mpc = Mpc::new(plant.clone(), MpcSettings::default()).unwrap();
    let x0 = Vector4::new(0.5, 0.3, 0.0, 0.0);
    let xs = closed_loop(&mut mpc, &plant, x0, 500, |_, x| (*x, true));
    let excursions = mpc.stats().faults.outside_limits;
    assert!((1..=3).contains(&excursions), "{excursions}");
    let lim = mpc.settings().limits;
    let last_outside = xs
        .iter()
        .rposition(|x| (0..NX).any(|i| x[i] < lim.x_min[i] || x[i] > lim.x_max[i]))
        .unwrap();
    println!("{excursions} excursions, the last step outside the limits {last_outside}");
    assert!(last_outside < 150, "{last_outside}");
    assert!((xs[500] - TARGET).fixed_rows::<2>(0).amax() < 0.01);
}

#[test]
fn hard_state_bounds_violated_make_the_qp_fail_and_the_pd_fallback_recovers() {
    let plant = tawe();
    let settings = MpcSettings {
        limits: Limits {
            soft: None,
            ..Limits::paper()
        },
        ..MpcSettings::default()
    };
    let mut mpc = Mpc::new(plant.clone(), settings).unwrap();
    let x0 = Vector4::new(0.6, 0.3, 2.0, 0.0);
    let xs = closed_loop(&mut mpc, &plant, x0, 500, |_, x| (*x, true));
    let s = mpc.stats();
    println!("{s:?}");
    assert!(s.faults.qp_failed > 0, "an infeasible QP is a failure");
    assert_eq!(
        s.qp_failures,
        s.faults.qp_failed + s.faults.qp_iteration_limit
    );
    assert!((xs[500] - TARGET).fixed_rows::<2>(0).amax() < 0.02);
}

#[test]
fn a_capped_qp_is_counted_as_such_and_the_cap_can_be_lifted() {
    let plant = tawe();
    let settings = MpcSettings {
        qp_solver: SolverKind::Riccati,
        ipm: IpmSettings {
            warm_start: true,
            ..IpmSettings::realtime()
        },
        ..MpcSettings::default()
    };
    let mut mpc = Mpc::new(plant.clone(), settings).unwrap();
    let mut statuses = Vec::new();
    let dt = mpc.settings().dt;
    // A start past the rate limit: the transient needs more than one iteration per QP.
    let mut x = Vector4::new(-0.1, 0.3, -5.0, 0.0);
    mpc.set_iteration_cap(Some(1)).unwrap();
    for k in 0..300 {
        if k == 50 {
            mpc.set_iteration_cap(None).unwrap();
        }
        let (_, out) = step(&mut mpc, &x, true);
        statuses.push(out.status);
        x = rk4(&plant, &x, &out.u, dt);
    }
    let f = mpc.stats().faults;
    let capped = statuses[..50]
        .iter()
        .filter(|s| **s == Some(SolveStatus::MaxIterations))
        .count();
    println!("{capped} of 50 capped QPs stopped at the cap");
    assert!(capped > 0 && f.qp_iteration_limit == capped, "{f:?}");
    assert_eq!(f.qp_failed, 0);
    assert!(statuses[50..]
        .iter()
        .all(|s| *s == Some(SolveStatus::Solved)));
    assert!((x - TARGET).fixed_rows::<2>(0).amax() < 0.01);
    assert!(mpc.set_iteration_cap(Some(0)).is_err());
}

/// A model whose linearisation fails while its switch is set.
#[derive(Debug, Clone)]
struct Failing<P> {
    inner: P,
    fail: Rc<Cell<bool>>,
}

impl<P: Plant> Plant for Failing<P> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn full_dof(&self) -> usize {
        self.inner.full_dof()
    }
    fn control_affine<T: Scalar>(
        &self,
        x: &SVector<T, NX>,
    ) -> Result<ControlAffine<T>, ModelError> {
        self.inner.control_affine(x)
    }
    fn wrist_terms(&self, x: &SVector<f64, NX>) -> Result<WristTerms, ModelError> {
        self.inner.wrist_terms(x)
    }
    fn full_state(
        &self,
        x: &SVector<f64, NX>,
        q: &mut [f64],
        qd: &mut [f64],
    ) -> Result<(), ModelError> {
        self.inner.full_state(x, q, qd)
    }
    fn linearize(
        &self,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        h: &SVector<f64, NU>,
    ) -> Result<Linearization, ModelError> {
        if self.fail.get() {
            return Err(ModelError::NotConverged {
                what: "test linearisation",
                iterations: 0,
            });
        }
        self.inner.linearize(x, u, h)
    }
}

#[test]
fn a_failed_linearisation_keeps_the_last_stage_model() {
    let plant = tawe();
    let fail = Rc::new(Cell::new(true));
    let model = Failing {
        inner: plant.clone(),
        fail: fail.clone(),
    };
    let mut mpc = Mpc::new(model, MpcSettings::default()).unwrap();
    let dt = mpc.settings().dt;
    let mut x = TARGET;
    let mut fallbacks = Vec::new();
    for k in 0..300 {
        // No model for the first 3 steps, then again over steps 100..150.
        fail.set(k < 3 || (100..150).contains(&k));
        let (_, out) = step(&mut mpc, &x, true);
        fallbacks.push(out.fallback);
        x = rk4(&plant, &x, &out.u, dt);
    }
    let s = mpc.stats();
    // Retried every step while failing: 3 at the start, 50 later.
    assert_eq!(s.faults.linearization_failed, 53, "{s:?}");
    assert!(
        fallbacks[..3].iter().all(|f| *f),
        "no model yet: the fallback"
    );
    assert!(
        fallbacks[3..].iter().all(|f| !f),
        "the kept stage model still solves"
    );
    assert_eq!(s.qp_failures, 0);
    assert!((x - TARGET).fixed_rows::<2>(0).amax() < 0.01);
}

#[test]
fn the_active_and_bmflc_controllers_guard_their_samples_too() {
    let plant = ForearmModel::new(&TaweParams::simulation()).unwrap();
    let settings = MpcSettings::default();
    let n = settings.horizon;
    let refs = vec![TARGET; n + 1];
    let mut active = ActiveMpc::new(plant.clone(), settings, ActiveSettings::default()).unwrap();
    let mut bmflc = MpcBmflcPaper::new(plant.clone(), BmflcPaperSettings::default()).unwrap();
    let (mut xa, mut xb) = (TARGET, TARGET);
    let dt = settings.dt;
    for k in 0..200 {
        let corrupt = |x: &Vector4<f64>| match k {
            50..=52 => Vector4::new(f64::NAN, 0.0, 0.0, 0.0),
            80 => x + Vector4::new(0.0, 0.0, 1e300, 0.0),
            _ => *x,
        };
        let fresh = !(120..130).contains(&k);
        let t = k as f64 * dt;
        let g = active.guard(&corrupt(&xa), fresh);
        if let Guarded::Measured(x) = g {
            active.observe(t, &x);
        }
        let ua = match g.state() {
            Some(x) => {
                active.prepare(t, &x, &refs).unwrap();
                active.feedback(&x).unwrap().u
            }
            None => active.hold(&refs[0]).u,
        };
        let ub = match bmflc.guard(&corrupt(&xb), fresh).state() {
            Some(x) => {
                bmflc
                    .prepare(t, &x, &refs, &vec![Vector2::zeros(); n])
                    .unwrap();
                bmflc.feedback(&x).unwrap().u
            }
            None => bmflc.hold(&refs[0]).u,
        };
        assert_inside(&ua, &settings.limits);
        assert_inside(&ub, &settings.limits);
        xa = rk4(&plant, &xa, &ua, dt);
        xb = rk4(&plant, &xb, &ub, dt);
    }
    for f in [active.mpc_stats().faults, bmflc.stats().faults] {
        assert_eq!((f.non_finite, f.spikes, f.stale), (3, 1, 10), "{f:?}");
        assert_eq!(f.predicted_steps, 14);
    }
    assert!((xa - TARGET).fixed_rows::<2>(0).amax() < 0.01, "{xa:?}");
    assert!((xb - TARGET).fixed_rows::<2>(0).amax() < 0.1, "{xb:?}");
    let out = bmflc.feedback(&Vector4::repeat(f64::NAN)).unwrap();
    assert_inside(&out.u, &settings.limits);
    assert!(matches!(
        bmflc.set_iteration_cap(Some(0)),
        Err(ControlError::Settings(_))
    ));
}
