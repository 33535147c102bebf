//! The receding-horizon controller on the forearm and TAWE models: holds a pose against
//! gravity and tremor, never exceeds the torque limits, falls back when the QP fails, rejects
//! bad input, and allocates nothing in `feedback`.
#![allow(unsafe_code)] // the counting global allocator

use exo_models::{ForearmModel, TaweModel, TaweParams};
use mpc::{ControlError, Mpc, MpcSettings};
use multibody::Plant;
use nalgebra::{Vector2, Vector4};
use ocp_qp::{ActiveSetSettings, IpmSettings, SolverKind};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;
thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

fn rk4<P: Plant>(
    p: &P,
    x: &Vector4<f64>,
    u: &Vector2<f64>,
    h: &Vector2<f64>,
    dt: f64,
) -> Vector4<f64> {
    let f = |z: &Vector4<f64>| p.dynamics(z, u, h).unwrap();
    let k1 = f(x);
    let k2 = f(&(x + k1 * (dt / 2.0)));
    let k3 = f(&(x + k2 * (dt / 2.0)));
    let k4 = f(&(x + k3 * dt));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

/// Runs `steps` control steps against a 5 Hz tremor torque of `tremor` N m per axis; returns
/// the final state, the largest |torque| seen and the largest angle error after 0.5 s.
fn run<P: Plant>(
    mpc: &mut Mpc<P>,
    plant: &P,
    target: Vector4<f64>,
    tremor: f64,
    steps: usize,
) -> (Vector4<f64>, f64, f64) {
    let n = mpc.settings().horizon;
    let dt = mpc.settings().dt;
    let refs = vec![target; n + 1];
    let h_pred = vec![Vector2::zeros(); n];
    let mut x = Vector4::zeros();
    let (mut umax, mut err): (f64, f64) = (0.0, 0.0);
    for k in 0..steps {
        let t = k as f64 * dt;
        mpc.prepare(&x, &refs, &h_pred).unwrap();
        let out = mpc.feedback(&x).unwrap();
        let lim = mpc.settings().limits;
        for i in 0..2 {
            assert!(
                out.u[i] >= lim.u_min[i] && out.u[i] <= lim.u_max[i],
                "torque outside the limits: {:?}",
                out.u
            );
        }
        umax = umax.max(out.u.amax());
        let h = Vector2::new(
            tremor * (std::f64::consts::TAU * 5.0 * t).sin(),
            tremor * (std::f64::consts::TAU * 4.0 * t).cos(),
        );
        x = rk4(plant, &x, &out.u, &h, dt);
        if t > 0.5 {
            err = err.max((x - target).fixed_rows::<2>(0).amax());
        }
    }
    (x, umax, err)
}

#[test]
fn holds_a_pose_on_both_models_under_tremor() {
    let target = Vector4::new(-0.1, 0.3, 0.0, 0.0);
    let forearm = ForearmModel::new(&TaweParams::simulation()).unwrap();
    let mut mpc = Mpc::new(forearm.clone(), MpcSettings::default()).unwrap();
    let (_, _, err) = run(&mut mpc, &forearm, target, 0.1, 500);
    println!("forearm: max angle error after 0.5 s {err:.4} rad");
    assert!(err < 0.01, "forearm error {err}");
    assert_eq!(mpc.stats().qp_failures, 0);
    assert_eq!(mpc.stats().linearizations, 100, "every 5th of 500 steps");

    let tawe = TaweModel::new(&TaweParams::simulation()).unwrap();
    let mut mpc = Mpc::new(tawe.clone(), MpcSettings::default()).unwrap();
    let (_, _, err) = run(&mut mpc, &tawe, target, 0.1, 500);
    println!("tawe: max angle error after 0.5 s {err:.4} rad");
    // The TAWE motors reach the wrist through B (about 0.5 N m per N m): a looser bound, still
    // well inside the paper's 0.07 rad.
    assert!(err < 0.02, "tawe error {err}");
}

#[test]
fn a_failing_qp_falls_back_and_stays_inside_the_limits() {
    let forearm = ForearmModel::new(&TaweParams::simulation()).unwrap();
    // One IPM iteration cannot converge: every step falls back. The active set capped at one
    // step cannot bring the wrist from this pose inside its limits either.
    let riccati = MpcSettings {
        qp_solver: SolverKind::Riccati,
        ipm: IpmSettings {
            max_iterations: 1,
            ..IpmSettings::realtime()
        },
        ..MpcSettings::default()
    };
    let active_set = MpcSettings {
        active_set: ActiveSetSettings {
            max_iterations: 1,
            ..MpcSettings::default().active_set
        },
        ..MpcSettings::default()
    };
    for settings in [riccati, active_set] {
        let mut mpc = Mpc::new(forearm.clone(), settings).unwrap();
        let (_, umax, _) = run(
            &mut mpc,
            &forearm,
            Vector4::new(0.3, 1.2, 0.0, 0.0),
            2.0,
            50,
        );
        assert!(mpc.stats().fallbacks > 0, "{}", mpc.solver_name());
        assert_eq!(mpc.stats().fallbacks, mpc.stats().qp_failures);
        assert!(umax <= 12.0);
    }
}

#[test]
fn bad_input_is_an_error() {
    let forearm = ForearmModel::new(&TaweParams::simulation()).unwrap();
    let mut mpc = Mpc::new(forearm, MpcSettings::default()).unwrap();
    let n = 20;
    let (refs, h) = (vec![Vector4::zeros(); n + 1], vec![Vector2::zeros(); n]);
    assert!(matches!(
        mpc.prepare(&Vector4::new(f64::NAN, 0.0, 0.0, 0.0), &refs, &h),
        Err(ControlError::NonFinite(_))
    ));
    assert!(matches!(
        mpc.prepare(&Vector4::zeros(), &refs[..3], &h),
        Err(ControlError::Dimension(_))
    ));
    mpc.prepare(&Vector4::zeros(), &refs, &h).unwrap();
    // A non-finite state is a fault, not misuse: the safe hold (tests/faults.rs).
    let out = mpc
        .feedback(&Vector4::new(0.0, f64::INFINITY, 0.0, 0.0))
        .unwrap();
    assert!(out.fallback && out.status.is_none());
    let bad = MpcSettings {
        horizon: 0,
        ..MpcSettings::default()
    };
    assert!(matches!(
        Mpc::new(ForearmModel::new(&TaweParams::simulation()).unwrap(), bad),
        Err(ControlError::Settings(_))
    ));
}

#[test]
fn feedback_allocates_nothing() {
    let forearm = ForearmModel::new(&TaweParams::simulation()).unwrap();
    let mut mpc = Mpc::new(forearm, MpcSettings::default()).unwrap();
    let n = 20;
    let (refs, h) = (
        vec![Vector4::new(0.0, 0.2, 0.0, 0.0); n + 1],
        vec![Vector2::zeros(); n],
    );
    let mut x = Vector4::zeros();
    for k in 0..12 {
        // The fault paths too: a NaN sample, a stale one, the cap, the hold, a NaN state.
        let sample = if k == 4 { Vector4::repeat(f64::NAN) } else { x };
        let before = allocations();
        let state = mpc.guard(&sample, k != 6).state().unwrap_or(x);
        let guarded = allocations() - before;
        mpc.prepare(&state, &refs, &h).unwrap();
        let before = allocations();
        mpc.set_iteration_cap((k == 7).then_some(1)).unwrap();
        let out = match k {
            8 => mpc.hold(&refs[0]),
            9 => mpc.feedback(&Vector4::repeat(f64::NAN)).unwrap(),
            _ => mpc.feedback(&state).unwrap(),
        };
        assert_eq!(allocations() - before + guarded, 0, "step {k} allocated");
        x[1] += 0.001 * out.u[1];
    }
}

#[test]
fn relinearising_along_the_prediction_also_holds_the_pose() {
    let target = Vector4::new(-0.1, 0.3, 0.0, 0.0);
    let tawe = TaweModel::new(&TaweParams::simulation()).unwrap();
    let settings = MpcSettings {
        along_prediction: true,
        ..MpcSettings::default()
    };
    let mut mpc = Mpc::new(tawe.clone(), settings).unwrap();
    let (_, _, err) = run(&mut mpc, &tawe, target, 0.1, 500);
    println!("tawe, along the prediction: max angle error after 0.5 s {err:.4} rad");
    assert!(err < 0.02, "error {err}");
    // 100 re-linearisations, all but the first along the 20-stage prediction.
    assert_eq!(mpc.stats().linearizations, 1 + 99 * 20);
    assert_eq!(mpc.stats().qp_failures, 0);
}
