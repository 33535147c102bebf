//! Discretisation against integration; the transcribed QP's cost is the paper's eq. 7; the chain
//! linearise -> discretise -> transcribe -> solve holds a pose on the forearm model.

use approx::assert_relative_eq;
use exo_models::{ForearmModel, TaweParams};
use mpc::{allocate, transcribe_into, Discretization, Limits, StageModel, Weights};
use multibody::{Linearization, Plant};
use nalgebra::{Matrix4, Matrix4x2, Vector2, Vector4};
use ocp_qp::{IpmSettings, OcpQpSol, RiccatiIpm, SolveStatus};

fn forearm() -> ForearmModel {
    ForearmModel::new(&TaweParams::simulation()).unwrap()
}

fn rk4<F: Fn(&Vector4<f64>) -> Vector4<f64>>(f: F, x: &Vector4<f64>, dt: f64) -> Vector4<f64> {
    let k1 = f(x);
    let k2 = f(&(x + k1 * (dt / 2.0)));
    let k3 = f(&(x + k2 * (dt / 2.0)));
    let k4 = f(&(x + k3 * dt));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

#[test]
fn zero_order_hold_is_exact_for_the_linearised_ode_and_euler_is_first_order() {
    let m = forearm();
    let (xr, ur, hr) = (
        Vector4::new(-0.2, 0.4, 0.5, -0.3),
        Vector2::new(0.1, 0.5),
        Vector2::new(0.02, -0.01),
    );
    let lin: Linearization = m.linearize(&xr, &ur, &hr).unwrap();
    let (x, u, h) = (
        Vector4::new(-0.19, 0.41, 0.4, -0.2),
        Vector2::new(0.3, 0.2),
        Vector2::new(0.05, 0.0),
    );
    let dt = 0.002;
    let ode = |z: &Vector4<f64>| lin.f + lin.a * (z - xr) + lin.b * (u - ur) + lin.e * (h - hr);
    let mut exact = x;
    for _ in 0..1000 {
        exact = rk4(ode, &exact, dt / 1000.0);
    }
    let zoh =
        StageModel::new(&lin, &xr, &ur, &hr, dt, Discretization::ZeroOrderHold).step(&x, &u, &h);
    assert_relative_eq!(zoh, exact, epsilon = 1e-12);
    let euler = StageModel::new(&lin, &xr, &ur, &hr, dt, Discretization::Euler);
    assert_relative_eq!(euler.a, Matrix4::identity() + lin.a * dt, epsilon = 0.0);
    assert_relative_eq!(euler.b, lin.b * dt, epsilon = 0.0);
    // Euler's one-step error is O(dt^2): halving the step divides it by ~4.
    let euler_error = |dt: f64| {
        let mut exact = x;
        for _ in 0..1000 {
            exact = rk4(ode, &exact, dt / 1000.0);
        }
        (StageModel::new(&lin, &xr, &ur, &hr, dt, Discretization::Euler).step(&x, &u, &h) - exact)
            .amax()
    };
    let ratio = euler_error(dt) / euler_error(dt / 2.0);
    assert!((3.6..4.4).contains(&ratio), "error ratio {ratio}");
    // Against the nonlinear plant from the linearisation point: second order in dt.
    let nonlinear = rk4(|z| m.dynamics(z, &ur, &hr).unwrap(), &xr, dt);
    let lin_step =
        StageModel::new(&lin, &xr, &ur, &hr, dt, Discretization::ZeroOrderHold).step(&xr, &ur, &hr);
    assert!(
        (nonlinear - lin_step).amax() < 1e-4,
        "{:e}",
        (nonlinear - lin_step).amax()
    );
}

#[test]
fn transcribed_objective_is_the_papers_cost() {
    let n = 8;
    let stage = StageModel {
        a: Matrix4::identity() + Matrix4::from_fn(|i, j| 0.01 * (i as f64 - j as f64)),
        b: Matrix4x2::from_fn(|i, j| 0.002 * (i + 2 * j) as f64),
        e: Matrix4x2::from_fn(|i, j| 0.001 * (i as f64 - j as f64)),
        c: Vector4::new(0.0, 0.0, -0.04, -0.17),
    };
    let stages = vec![stage; n];
    let x0 = Vector4::new(0.1, -0.2, 0.3, 0.0);
    let x_ref: Vec<Vector4<f64>> = (0..=n)
        .map(|k| Vector4::new(0.01 * k as f64, -0.3, 0.0, 0.1))
        .collect();
    let h: Vec<Vector2<f64>> = (0..n)
        .map(|k| Vector2::new(0.05 * (k as f64).sin(), 0.02))
        .collect();
    let (w, lim) = (
        Weights::paper(),
        Limits {
            soft: None,
            ..Limits::paper()
        },
    );
    let mut qp = allocate(n, &lim).unwrap();
    let identity = nalgebra::Matrix2::identity();
    transcribe_into(&mut qp, &x0, &stages, &identity, &x_ref, None, &h, &w, &lim).unwrap();
    qp.validate().unwrap();
    // A trajectory of the dynamics with arbitrary inputs.
    let u: Vec<nalgebra::DVector<f64>> = (0..n)
        .map(|k| nalgebra::DVector::from_vec(vec![0.1 * k as f64, -0.2]))
        .collect();
    let mut xs = vec![x0];
    for k in 0..n {
        let uk = Vector2::new(u[k][0], u[k][1]);
        xs.push(stages[k].step(&xs[k], &uk, &h[k]));
    }
    let paper: f64 = (0..=n)
        .map(|k| {
            let e = xs[k] - x_ref[k];
            let wk = if k == n { w.p } else { w.q };
            (0..4).map(|i| wk[i] * e[i] * e[i]).sum::<f64>()
                + if k < n {
                    w.r[0] * u[k][0].powi(2) + w.r[1] * u[k][1].powi(2)
                } else {
                    0.0
                }
        })
        .sum();
    let constant: f64 = (0..=n)
        .map(|k| {
            let wk = if k == n { w.p } else { w.q };
            (0..4)
                .map(|i| wk[i] * x_ref[k][i] * x_ref[k][i])
                .sum::<f64>()
        })
        .sum();
    let xd: Vec<nalgebra::DVector<f64>> = xs
        .iter()
        .map(|x| nalgebra::DVector::from_column_slice(x.as_slice()))
        .collect();
    assert_relative_eq!(
        qp.objective(&xd, &u) + constant,
        paper,
        max_relative = 1e-12
    );
    // With an input reference the input cost is |u - u_ref|_R^2 (its constant u_ref' R u_ref
    // aside): the objectives differ by sum_k -2 u_ref' R u + u_ref' R u_ref.
    let u_ref: Vec<Vector2<f64>> = (0..n)
        .map(|k| Vector2::new(0.3 - 0.02 * k as f64, 0.7))
        .collect();
    let base = qp.objective(&xd, &u);
    transcribe_into(
        &mut qp,
        &x0,
        &stages,
        &identity,
        &x_ref,
        Some(&u_ref),
        &h,
        &w,
        &lim,
    )
    .unwrap();
    let (mut shifted, mut offset) = (0.0, 0.0);
    for k in 0..n {
        for i in 0..2 {
            shifted += w.r[i] * (u[k][i] - u_ref[k][i]).powi(2) - w.r[i] * u[k][i].powi(2);
            offset += w.r[i] * u_ref[k][i].powi(2);
        }
    }
    assert_relative_eq!(
        qp.objective(&xd, &u) + offset,
        base + shifted,
        max_relative = 1e-12
    );
    // Wrong lengths are an error.
    assert!(transcribe_into(
        &mut qp,
        &x0,
        &stages[..3],
        &nalgebra::Matrix2::identity(),
        &x_ref,
        None,
        &h,
        &w,
        &lim
    )
    .is_err());
    // The wrist rows are B u between the wrist limits.
    assert_eq!(qp.dims.ng[0], 2);
    assert_eq!(qp.stages[3].lg[1], -12.0);
    assert_eq!(qp.stages[3].dg[(0, 0)], 1.0);
}

#[test]
fn linearise_discretise_transcribe_solve_holds_a_pose() {
    // 0.4 s of MPC (re-linearised every step) on the forearm model from rest at the origin,
    // tracking RUD = -0.1, FE = 0.3 rad against gravity.
    let m = forearm();
    let (n, dt) = (20, 0.002);
    let target = Vector4::new(-0.1, 0.3, 0.0, 0.0);
    let mut qp = allocate(n, &Limits::paper()).unwrap();
    let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings::realtime()).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    let (mut x, mut u) = (Vector4::zeros(), Vector2::zeros());
    let zero = Vector2::zeros();
    for _ in 0..200 {
        let lin = m.linearize(&x, &u, &zero).unwrap();
        let stage = StageModel::new(&lin, &x, &u, &zero, dt, Discretization::Euler);
        transcribe_into(
            &mut qp,
            &x,
            &vec![stage; n],
            &m.wrist_terms(&x).unwrap().b,
            &vec![target; n + 1],
            None,
            &vec![zero; n],
            &Weights::paper(),
            &Limits::paper(),
        )
        .unwrap();
        let info = ipm.solve(&qp, &mut sol).unwrap();
        assert_eq!(info.status, SolveStatus::Solved);
        u = Vector2::new(sol.u[0][0], sol.u[0][1]);
        assert!(u[0] >= -9.5 && u[0] <= 11.0 && u[1] >= -12.0 && u[1] <= 7.0);
        x = rk4(|z| m.dynamics(z, &u, &zero).unwrap(), &x, dt);
    }
    let err = (x - target).fixed_rows::<2>(0).amax();
    assert!(err < 0.01, "pose error {err} rad after 0.4 s");
}
