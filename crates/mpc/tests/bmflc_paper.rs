//! The paper's BMFLC-MPC variant (section 5, eq. 13-18): exact against an independent dense
//! formulation of eq. 14-18, the plain MPC when `S` is huge, torques inside the limits, settings
//! checked by name, and the closed-loop comparison with the plain MPC on TAWE (Fig. 8).

use exo_models::{TaweModel, TaweParams};
use mpc::{
    pd_gravity_input, BmflcPaperSettings, ControlError, Mpc, MpcBmflcPaper, MpcSettings, StageModel,
};
use multibody::Plant;
use nalgebra::{DMatrix, DVector, Vector2, Vector4};
use ocp_qp::clarabel_backend::ClarabelBackend;
use ocp_qp::{
    ActiveSetSettings, ActiveSetSolver, IpmSettings, OcpDims, OcpQp, OcpQpSol, SolveStatus,
    SolverKind,
};
use std::f64::consts::TAU;
use std::time::Instant;
use tremor::{HarmonicSum, TremorPreset};

fn tawe() -> TaweModel {
    TaweModel::new(&TaweParams::simulation()).unwrap()
}

/// Eq. 14-18 written independently of the controller: decision variables
/// `z = [u_0 .. u_{N-1}, phi]` (paper's `Z` with the states eliminated by rollout),
/// `u_tr,k = J_phi(t + k dt)' phi` in absolute time, limits as general rows on `u + u_tr` and
/// `B (u + u_tr)`, soft state bounds on the stacked states. As a one-stage OCP-QP (stage 0's
/// input is `z`, the terminal state the stacked `x_1 .. x_N`) solved by Clarabel. Linearised as
/// the controller's first step: at `x0`, zero torque, zero human torque. Returns `(u_0, phi)`.
fn dense_reference(
    plant: &TaweModel,
    s: &BmflcPaperSettings,
    t: f64,
    x0: &Vector4<f64>,
    x_ref: &Vector4<f64>,
) -> (Vector2<f64>, Vec<f64>) {
    let m = &s.mpc;
    let (n, nf) = (m.horizon, s.n_freq);
    let np = 4 * nf;
    let nz = 2 * n + np;
    let lin = plant
        .linearize(x0, &Vector2::zeros(), &Vector2::zeros())
        .unwrap();
    let st = StageModel::new(
        &lin,
        x0,
        &Vector2::zeros(),
        &Vector2::zeros(),
        m.dt,
        m.discretization,
    );
    let bq = plant.wrist_terms(x0).unwrap().b;
    let freqs = s.frequencies_hz();
    // E_k: z -> u_k + u_tr(t_k, phi).
    let e = |k: usize| {
        let tk = t + k as f64 * m.dt;
        let mut e = DMatrix::<f64>::zeros(2, nz);
        for a in 0..2 {
            e[(a, 2 * k + a)] = 1.0;
            for (i, f) in freqs.iter().enumerate() {
                e[(a, 2 * n + a * 2 * nf + i)] = (TAU * f * tk).sin();
                e[(a, 2 * n + a * 2 * nf + nf + i)] = (TAU * f * tk).cos();
            }
        }
        e
    };
    let a = DMatrix::from_column_slice(4, 4, st.a.as_slice());
    let b = DMatrix::from_column_slice(4, 2, st.b.as_slice());
    let c = DVector::from_column_slice(st.c.as_slice());
    let mut dims = OcpDims::new(1, 4 * n, nz).unwrap();
    dims = dims.with_general(0, 4 * n).unwrap();
    let mut qp = OcpQp::new(dims).unwrap();
    let (mut mk, mut xk) = (
        DMatrix::<f64>::zeros(4, nz),
        DVector::from_column_slice(x0.as_slice()),
    );
    for k in 0..n {
        let ek = e(k);
        mk = &a * &mk + &b * &ek;
        xk = &a * &xk + &c;
        let s0 = &mut qp.stages[0];
        s0.b.view_mut((4 * k, 0), (4, nz)).copy_from(&mk);
        s0.c.rows_mut(4 * k, 4).copy_from(&xk);
        let lim = &m.limits;
        let w = lim.wrist.unwrap();
        let bek = DMatrix::from_column_slice(2, 2, bq.as_slice()) * &ek;
        for r in 0..2 {
            s0.dg.row_mut(2 * k + r).copy_from(&ek.row(r));
            s0.lg[2 * k + r] = lim.u_min[r];
            s0.ug[2 * k + r] = lim.u_max[r];
            s0.dg.row_mut(2 * n + 2 * k + r).copy_from(&bek.row(r));
            s0.lg[2 * n + 2 * k + r] = w.min[r];
            s0.ug[2 * n + 2 * k + r] = w.max[r];
            s0.r_mat[(2 * k + r, 2 * k + r)] = 2.0 * m.weights.r[r];
        }
        let term = &mut qp.stages[1];
        let wq = if k + 1 == n {
            &m.weights.p
        } else {
            &m.weights.q
        };
        for i in 0..4 {
            let j = 4 * k + i;
            term.q_mat[(j, j)] = 2.0 * wq[i];
            term.q[j] = -2.0 * wq[i] * x_ref[i];
            term.lbx[j] = lim.x_min[i];
            term.ubx[j] = lim.x_max[i];
            term.soft[j] = lim.soft;
        }
    }
    for p in 0..np {
        qp.stages[0].r_mat[(2 * n + p, 2 * n + p)] = 2.0 * s.s;
    }
    // Two solvers of this formulation: the active set (exact: the reference to 1e-6) and
    // Clarabel (an interior point, ~1e-6 accurate where many limits are active).
    let mut sol = OcpQpSol::new(&qp.dims);
    let info = ActiveSetSolver::new(&qp.dims, ActiveSetSettings::default())
        .unwrap()
        .solve(&qp, &mut sol)
        .unwrap();
    assert_eq!(info.status, SolveStatus::Solved);
    let (check, info) = ClarabelBackend {
        tolerance: 1e-10,
        max_iterations: 500,
    }
    .solve(&qp)
    .unwrap();
    assert_eq!(info.status, SolveStatus::Solved);
    let z = &sol.u[0];
    assert!(
        (z - &check.u[0]).amax() < 1e-5,
        "active set and Clarabel disagree"
    );
    (Vector2::new(z[0], z[1]), z.as_slice()[2 * n..].to_vec())
}

#[test]
fn equals_a_dense_reference_of_eq_14_to_18() {
    let plant = tawe();
    // Holding near the pose, saturating towards a far target, and pushed out of the RUD limit
    // at 3 rad/s (the soft bound is violated: the optimum predicts RUD 0.4415 > 0.44 rad).
    let cases = [
        (
            Vector4::new(-0.1, 0.3, 0.5, -0.4),
            Vector4::new(-0.1, 0.3, 0.0, 0.0),
        ),
        (
            Vector4::new(-0.1, 0.3, 0.0, 0.0),
            Vector4::new(0.35, 1.0, 0.0, 0.0),
        ),
        (
            Vector4::new(0.43, 0.3, 3.0, 0.0),
            Vector4::new(0.4, 0.3, 0.0, 0.0),
        ),
    ];
    // Clarabel, an interior point, is accurate to ~1e-6 where many limits are active.
    let solvers = [
        (SolverKind::ActiveSet, IpmSettings::realtime(), 1e-6),
        (SolverKind::Riccati, IpmSettings::accurate(), 1e-6),
        (SolverKind::Clarabel, IpmSettings::accurate(), 1e-5),
    ];
    let mut at_limit = 0;
    for (x0, target) in cases {
        for (kind, ipm, tol) in solvers {
            for s in [4.0, 0.05] {
                let settings = BmflcPaperSettings {
                    mpc: MpcSettings {
                        qp_solver: kind,
                        ipm,
                        ..MpcSettings::default()
                    },
                    s,
                    ..BmflcPaperSettings::default()
                };
                let t = 0.377;
                let (u_ref, phi_ref) = dense_reference(&plant, &settings, t, &x0, &target);
                let mut c = MpcBmflcPaper::new(plant.clone(), settings).unwrap();
                let n = settings.mpc.horizon;
                c.prepare(t, &x0, &vec![target; n + 1], &vec![Vector2::zeros(); n])
                    .unwrap();
                let out = c.feedback(&x0).unwrap();
                assert!(!out.fallback, "{kind:?}");
                let du = (c.plan()[0] - u_ref).amax();
                let dphi = c
                    .phi()
                    .iter()
                    .zip(&phi_ref)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                println!(
                    "{kind:?} s {s} x0 {:?}: u0 {:?} (ref {:?}), |phi| {:.3e}, diff u0 {du:.1e} phi {dphi:.1e}",
                    x0.as_slice(),
                    c.plan()[0].as_slice(),
                    u_ref.as_slice(),
                    phi_ref.iter().map(|p| p * p).sum::<f64>().sqrt()
                );
                assert!(du < tol && dphi < tol, "{kind:?}: u0 {du:e}, phi {dphi:e}");
                assert_eq!(out.u, settings.mpc.limits.clamp_input(&c.plan()[0]));
                // Eq. 18b: u_0 + u_tr(t_0, phi) (eq. 13, 16 from the absolute-time phi) is inside
                // the box.
                let v0 = c.plan()[0] + c.virtual_input(t);
                let lim = settings.mpc.limits;
                for i in 0..2 {
                    assert!(v0[i] >= lim.u_min[i] - 1e-6 && v0[i] <= lim.u_max[i] + 1e-6);
                    if v0[i] < lim.u_min[i] + 1e-6 || v0[i] > lim.u_max[i] - 1e-6 {
                        at_limit += 1;
                    }
                }
            }
        }
    }
    // The saturating case does saturate (eq. 18b active at stage 0).
    assert!(at_limit > 0);
}

/// Runs the plain MPC and the variant on the same closed loop (driven by the plain MPC's
/// torque); returns the largest torque difference and the largest |phi| entry.
fn lockstep(s: f64, steps: usize) -> (f64, f64) {
    let plant = tawe();
    let base = MpcSettings::default();
    let mut plain = Mpc::new(plant.clone(), base).unwrap();
    let mut paper = MpcBmflcPaper::new(
        plant.clone(),
        BmflcPaperSettings {
            mpc: base,
            s,
            ..BmflcPaperSettings::default()
        },
    )
    .unwrap();
    let n = base.horizon;
    let target = Vector4::new(-0.1, 0.3, 0.0, 0.0);
    let (refs, h) = (vec![target; n + 1], vec![Vector2::zeros(); n]);
    let tremor = HarmonicSum::tremor(TremorPreset::Parkinsonian, 0.5, 2026);
    let mut x = Vector4::new(0.0, 0.0, 0.0, 0.0);
    let (mut du, mut phi): (f64, f64) = (0.0, 0.0);
    for k in 0..steps {
        let t = k as f64 * base.dt;
        plain.prepare(&x, &refs, &h).unwrap();
        paper.prepare(t, &x, &refs, &h).unwrap();
        let u = plain.feedback(&x).unwrap().u;
        let v = paper.feedback(&x).unwrap().u;
        du = du.max((u - v).amax());
        phi = paper.phi().iter().fold(phi, |m, p| m.max(p.abs()));
        x = rk4(&plant, &x, &u, &tremor, t, base.dt).unwrap();
    }
    (du, phi)
}

#[test]
fn with_a_huge_s_it_is_the_plain_mpc() {
    // 60 steps from rest at [0, 0] towards the pose: saturated torques, 12 re-linearisations.
    let (du, phi) = lockstep(1e10, 60);
    println!("s = 1e10: max |u - u_plain| {du:.1e} N m, max |phi| {phi:.1e} N m");
    assert!(du < 1e-6 && phi < 1e-6, "du {du:e}, phi {phi:e}");
    // A moderate s does change the torque.
    let (du, phi) = lockstep(4.0, 60);
    println!("s = 4: max |u - u_plain| {du:.1e} N m, max |phi| {phi:.1e} N m");
    assert!(du > 1e-3 && phi > 1e-3);
}

#[test]
fn torques_stay_inside_the_limits_also_when_falling_back() {
    let plant = tawe();
    // The active set, and an interior point capped at one iteration: every QP fails and the
    // fallback (previous plan shifted, then PD + gravity) is applied.
    let capped = IpmSettings {
        max_iterations: 1,
        ..IpmSettings::realtime()
    };
    for (kind, ipm) in [
        (SolverKind::ActiveSet, IpmSettings::realtime()),
        (SolverKind::Riccati, capped),
    ] {
        let settings = BmflcPaperSettings {
            mpc: MpcSettings {
                qp_solver: kind,
                ipm,
                ..MpcSettings::default()
            },
            s: 0.4,
            ..BmflcPaperSettings::default()
        };
        let lim = settings.mpc.limits;
        let mut c = MpcBmflcPaper::new(plant.clone(), settings).unwrap();
        let n = settings.mpc.horizon;
        let h = vec![Vector2::zeros(); n];
        let tremor = HarmonicSum::tremor(TremorPreset::Parkinsonian, 0.5, 7);
        let mut x = Vector4::new(-0.1, 0.3, 0.0, 0.0);
        let steps = 200;
        let (mut outside, mut saturated) = (0, 0);
        for k in 0..steps {
            let t = k as f64 * settings.mpc.dt;
            // Far targets switched every 0.1 s: saturating (the fallback's PD holds the pose).
            let target = if ipm.max_iterations == 1 {
                Vector4::new(-0.1, 0.3, 0.0, 0.0)
            } else if (k / 50) % 2 == 0 {
                Vector4::new(0.2, 0.8, 0.0, 0.0)
            } else {
                Vector4::new(-0.4, -0.5, 0.0, 0.0)
            };
            c.prepare(t, &x, &vec![target; n + 1], &h).unwrap();
            let out = c.feedback(&x).unwrap();
            for i in 0..2 {
                assert!(
                    out.u[i] >= lim.u_min[i] && out.u[i] <= lim.u_max[i],
                    "{kind:?} step {k}: {:?}",
                    out.u
                );
            }
            if !out.fallback {
                // Eq. 18b: the limits bound u_0 + u_tr(t_0, phi), not the device torque u_0.
                let v0 = c.plan()[0] + c.virtual_input(t);
                for i in 0..2 {
                    assert!(v0[i] >= lim.u_min[i] - 1e-6 && v0[i] <= lim.u_max[i] + 1e-6);
                    if v0[i] < lim.u_min[i] + 1e-6 || v0[i] > lim.u_max[i] - 1e-6 {
                        saturated += 1;
                    }
                }
            }
            let p = c.plan()[0];
            if (0..2).any(|i| p[i] < lim.u_min[i] - 1e-9 || p[i] > lim.u_max[i] + 1e-9) {
                outside += 1;
            }
            x = rk4(&plant, &x, &out.u, &tremor, t, settings.mpc.dt).unwrap();
        }
        let st = *c.stats();
        println!(
            "{kind:?} ({} iterations max): {saturated} times u_0 + u_tr at a limit, {outside} of {steps} \
             planned u_0 outside the box (eq. 18b bounds u + u_tr; clamped), {} failures, {} \
             fallbacks",
            ipm.max_iterations, st.qp_failures, st.fallbacks
        );
        assert_eq!(st.steps, steps);
        assert_eq!(st.fallbacks, st.qp_failures);
        if ipm.max_iterations == 1 && kind == SolverKind::Riccati {
            assert_eq!(st.fallbacks, steps);
        } else {
            assert_eq!(st.fallbacks, 0);
            assert!(saturated > 0, "the test should saturate");
        }
    }
}

#[test]
fn bad_settings_are_errors_naming_the_setting() {
    let d = BmflcPaperSettings::default();
    let bad = [
        (BmflcPaperSettings { n_freq: 0, ..d }, "n_freq"),
        (BmflcPaperSettings { n_freq: 33, ..d }, "n_freq"),
        (BmflcPaperSettings { f_min: 0.0, ..d }, "f_min"),
        (
            BmflcPaperSettings {
                f_min: f64::NAN,
                ..d
            },
            "f_min",
        ),
        (BmflcPaperSettings { f_max: 2.0, ..d }, "f_max"),
        (BmflcPaperSettings { f_max: 3.0, ..d }, "f_max"),
        (BmflcPaperSettings { f_max: 300.0, ..d }, "f_max"),
        (BmflcPaperSettings { s: 0.0, ..d }, "s (the BMFLC weight"),
        (
            BmflcPaperSettings {
                s: f64::INFINITY,
                ..d
            },
            "s (the BMFLC weight",
        ),
        (
            BmflcPaperSettings {
                mpc: MpcSettings {
                    along_prediction: true,
                    ..d.mpc
                },
                ..d
            },
            "along_prediction",
        ),
        (
            BmflcPaperSettings {
                mpc: MpcSettings {
                    horizon: 0,
                    ..d.mpc
                },
                ..d
            },
            "horizon",
        ),
    ];
    for (s, name) in bad {
        match MpcBmflcPaper::new(tawe(), s) {
            Err(ControlError::Settings(msg)) => {
                assert!(msg.contains(name), "'{msg}' does not name {name}")
            }
            other => panic!("{name}: expected a settings error, got {other:?}"),
        }
    }
    // One frequency is fine; its frequency is f_min.
    let one = BmflcPaperSettings {
        n_freq: 1,
        f_max: 3.0,
        ..d
    };
    assert!(MpcBmflcPaper::new(tawe(), one).is_ok());
    assert_eq!(one.frequencies_hz(), vec![3.0]);
    assert_eq!(d.frequencies_hz(), vec![3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0]);
    let mut c = MpcBmflcPaper::new(tawe(), d).unwrap();
    let n = d.mpc.horizon;
    let (r, h) = (vec![Vector4::zeros(); n + 1], vec![Vector2::zeros(); n]);
    assert!(matches!(
        c.prepare(f64::NAN, &Vector4::zeros(), &r, &h),
        Err(ControlError::NonFinite("time"))
    ));
    assert!(matches!(
        c.prepare(0.0, &Vector4::zeros(), &r[..n], &h),
        Err(ControlError::Dimension(_))
    ));
    // A non-finite state is a counted fault answered by the safe hold, not an error.
    let out = c.feedback(&Vector4::new(f64::NAN, 0.0, 0.0, 0.0)).unwrap();
    assert!(out.u.iter().all(|v| v.is_finite()) && out.fallback);
    assert_eq!(c.stats().faults.non_finite, 1);
}

fn rk4<P: Plant>(
    p: &P,
    x: &Vector4<f64>,
    u: &Vector2<f64>,
    human: &HarmonicSum,
    t: f64,
    dt: f64,
) -> Result<Vector4<f64>, multibody::ModelError> {
    let f = |z: &Vector4<f64>, t: f64| p.dynamics(z, u, &Vector2::from(human.value(t)));
    let k1 = f(x, t)?;
    let k2 = f(&(x + k1 * (dt / 2.0)), t + dt / 2.0)?;
    let k3 = f(&(x + k2 * (dt / 2.0)), t + dt / 2.0)?;
    let k4 = f(&(x + k3 * dt), t + dt)?;
    Ok(x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0))
}

/// One closed-loop run of the `tawe-tremor` setting: pose [-0.1, 0.3] held from rest on it,
/// Parkinsonian tremor 0.1 N m (seed 2026), 500 Hz, RK4. Returns the 3-6 Hz band power of the
/// angle error after 1 s [rad^2] per axis and the mean and largest time per step (prepare +
/// feedback) \[us\], or the time at which the wrist left the model's range.
fn run(
    duration: f64,
    mut control: impl FnMut(f64, &Vector4<f64>) -> Vector2<f64>,
) -> Result<([f64; 2], f64, f64), f64> {
    let plant = tawe();
    let dt = 0.002;
    let tremor = HarmonicSum::tremor(TremorPreset::Parkinsonian, 0.1, 2026);
    let pose = Vector4::new(-0.1, 0.3, 0.0, 0.0);
    let mut x = pose;
    let steps = (duration / dt).round() as usize;
    let mut err = [Vec::new(), Vec::new()];
    let (mut total, mut worst) = (0.0, 0.0f64);
    for k in 0..steps {
        let t = k as f64 * dt;
        let start = Instant::now();
        let u = control(t, &x);
        let us = start.elapsed().as_secs_f64() * 1e6;
        total += us;
        worst = worst.max(us);
        if t >= 1.0 {
            for a in 0..2 {
                err[a].push(pose[a] - x[a]);
            }
        }
        x = rk4(&plant, &x, &u, &tremor, t, dt).map_err(|_| t)?;
    }
    let band = [0, 1].map(|a| {
        tremor::spectral::welch(&err[a], 1.0 / dt, 500)
            .unwrap()
            .band_power(3.0, 6.0)
    });
    Ok((band, total / steps as f64, worst))
}

#[test]
fn closed_loop_comparison_with_the_plain_mpc_on_tawe() {
    let plant = tawe();
    let duration = 3.0;
    let pose = Vector4::new(-0.1, 0.3, 0.0, 0.0);
    let base = MpcSettings::default();
    let lim = base.limits;
    let n = base.horizon;
    let (refs, h) = (vec![pose; n + 1], vec![Vector2::zeros(); n]);
    let (passive, _, _) = run(duration, |_, x| {
        lim.clamp_input(&pd_gravity_input(&plant, x, &pose, [0.0; 2], [0.0; 2]).unwrap())
    })
    .unwrap();
    let mut mpc = Mpc::new(plant.clone(), base).unwrap();
    let (plain, t_plain, w_plain) = run(duration, |_, x| {
        mpc.prepare(x, &refs, &h).unwrap();
        mpc.feedback(x).unwrap().u
    })
    .unwrap();
    let red = |b: [f64; 2]| [0, 1].map(|a| 100.0 * (1.0 - b[a] / passive[a]));
    println!(
        "passive: band power (3-6 Hz, after 1 s) RUD {:.3e} FE {:.3e} rad^2",
        passive[0], passive[1]
    );
    let rp = red(plain);
    println!(
        "plain MPC:           reduction RUD {:6.2} % FE {:6.2} %, {t_plain:5.0} us/step mean ({w_plain:.0} max)",
        rp[0], rp[1]
    );
    assert_eq!(mpc.stats().qp_failures, 0);
    assert!(rp.iter().all(|r| *r > 50.0), "plain MPC {rp:?}");
    for s in [4.0, 0.04, 0.4, 40.0, 400.0] {
        let settings = BmflcPaperSettings {
            mpc: base,
            s,
            ..BmflcPaperSettings::default()
        };
        let mut c = MpcBmflcPaper::new(plant.clone(), settings).unwrap();
        let result = run(duration, |t, x| {
            c.prepare(t, x, &refs, &h).unwrap();
            c.feedback(x).unwrap().u
        });
        match result {
            Ok((paper, t_paper, w_paper)) => {
                let rb = red(paper);
                println!(
                    "BMFLC-MPC s = {s:6}: reduction RUD {:6.2} % FE {:6.2} %, {t_paper:5.0} us/step mean ({w_paper:.0} max), {} QP failures",
                    rb[0], rb[1], c.stats().qp_failures
                );
                assert_eq!(c.stats().qp_failures, 0);
                // The paper's finding (Fig. 8): no improvement worth the name over the plain
                // MPC (here: none at all; phi is a phantom actuator of the prediction).
                assert!(
                    rb.iter().zip(&rp).all(|(b, p)| b - p < 1.0),
                    "{rb:?} vs {rp:?}"
                );
            }
            Err(t) => {
                println!("BMFLC-MPC s = {s:6}: the wrist left the model's range at {t:.3} s");
                assert!(s < 0.1, "only a nearly free phi destabilises");
            }
        }
    }
}
