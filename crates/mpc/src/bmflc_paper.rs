//! The paper's BMFLC-MPC variant (section 5, eq. 13-18, Fig. 8): the amplitudes `phi` of a
//! band-limited multi-frequency Fourier linear combiner (BMFLC, eq. 13) are extra decision
//! variables of the MPC, and the "virtual tremor input" they define enters the prediction and
//! the torque limits, while the device still receives only `u_k`:
//!
//! ```text
//! min  |x_N - x_N^des|_P^2 + sum_k ( |x_k - x_k^des|_Q^2 + |u_k|_R^2 ) + phi' S phi      (14)
//! s.t. x_{k+1} = A x_k + B (u_k + u_tr(t_k, phi)) + E h_k + c                             (18a)
//!      U_l <= u_k + u_tr(t_k, phi) <= U_u        (device box, and wrist rows B(q) (..))   (18b)
//!      X_l <= x_k <= X_u                          (soft, as in the plain MPC)
//! u_tr(t_k, phi) = J_phi(t_k)' phi,  t_k = t_0 + k dt                                   (16, 17)
//! ```
//!
//! `phi` (eq. 15) holds, per axis (RUD first, then FE), the `n` sine amplitudes and then the `n`
//! cosine amplitudes of the frequencies `f_1..f_n` \[N m\]: `4 n` values, one `phi` for the whole
//! horizon. The paper gives neither the band, nor `n`, nor `S`; see [`BmflcPaperSettings`].
//!
//! # How it is solved (exactly, by the crate's stage-structured solvers)
//!
//! 1. **Change of variables** `v_k = u_k + u_tr(t_k, phi)`, the torque the prediction sees.
//!    In `v` the dynamics and all limits are exactly the plain MPC's (eq. 7-10 as written by
//!    [`transcribe_into`], reused unchanged); `phi` only appears in the cost, as
//!    `|v_k - J_k' phi|_R^2 + phi' S phi`. The device torque is `u_k = v_k - J_k' phi`.
//! 2. **Phase rotation.** `J_phi(t_0 + k dt)' phi = J_phi(k dt)' psi` with `psi = Rot(t_0) phi`
//!    (per frequency `w`: a rotation of the (sine, cosine) pair by the angle `w t_0`). `Rot` is
//!    orthogonal, so with `S = s I` also `phi' S phi = psi' S psi`: the QP in `psi` has the same
//!    optimum and its matrices do not depend on the time. They then change only when the plant
//!    is re-linearised, and the active-set solver keeps its condensing (as for the plain MPC);
//!    `phi = Rot(t_0)' psi` is recovered after the solve.
//! 3. **Stage structure.** `psi` joins the state, `[x; psi]` (`nx = 4 + 4 n`), with
//!    `psi_{k+1} = psi_k` (`A_aug = diag(A, I)`, `B_aug = [B; 0]`), the stage cost
//!    `|v_k - J_k' psi|_R^2` (a `psi` block `J_k R J_k'` of `Q` and the cross term `-R J_k'`) and
//!    the plain limits on `v`. `psi` must be free at the start of the horizon, but an OCP-QP
//!    fixes `x_0`; so `2 n` *loading stages* precede the horizon: stage `j` holds `x`, and its
//!    two inputs set the entries `2j`, `2j + 1` of `psi` (which starts at 0) at the cost
//!    `s |w_j|^2`. Summed over the loading stages that is exactly `psi' S psi`. The loading
//!    stages have no state cost and no bounds (their `x` is the measured `x_0`).
//!
//! The result is one OCP-QP of horizon `2 n + N` that any [`ocp_qp::SolverKind`] solves to the optimum
//! of eq. 14-18 (the tests compare with a dense, condensed formulation in absolute time solved
//! by the active set and Clarabel). Alternatives considered: one wide stage-0 input carrying
//! `phi` would widen every stage (the format's `nu` is uniform: `2 + 4 n` inputs at each of the
//! `N` stages, a Riccati recursion about 3.5 times dearer than the loading stages'); Clarabel
//! on the sparse form allocates and rebuilds its problem at every solve.
//! `S` is restricted to `s I` (the rotation needs an `S` that commutes with it; the paper only
//! requires `S = S' > 0`).
//!
//! # Cost
//!
//! The `4 n` amplitudes couple every stage, so every stage carries them: `nx = 4 + 4 n` over
//! `2 n + N` stages instead of `nx = 4` over `N`. The re-linearising steps (the active set's
//! condensing) dominate; at `n = 7` they exceed the 2 ms control period, so the variant is a
//! study of the paper's method, not a real-time controller (figures in docs/performance.md).
//!
//! # Behaviour
//!
//! `phi` is chosen by the optimiser, not fitted to measured tremor (the paper notes this as the
//! likely reason for its weak result). In the prediction the virtual input is then a second
//! actuator priced by `S` alone: the MPC plans `u_k + u_tr` and applies only `u_0`, so the torque
//! applied is smaller than the plain MPC's, and the closed loop can only lose; `s -> inf`
//! recovers the plain MPC (test `closed_loop_comparison_with_the_plain_mpc_on_tawe`; figures in
//! docs/performance.md).
//!
//! Linearisation, transcription, the measurement guard, fault responses and counters, fallback
//! and clamp follow [`crate::Mpc`] (one linearisation per `linearize_every` steps at the
//! predicted state and the last applied torque, the last stage model kept when one fails; on a
//! failed QP the previous plan shifted, else the saturated PD + gravity feed-forward; every
//! torque clamped to the device box). `along_prediction` is not supported. The receding-horizon shift
//! of the warm start is not used (it would move the loading stages into each other): the
//! active set keeps its working set in place (its default), the interior point restarts from
//! the previous iterate. `feedback` itself allocates nothing (the solvers as for `Mpc`: the
//! active set and the interior point do not, Clarabel does).

use crate::controller::{
    cap_iterations, check_prepare, linearize_at, ControlError, ControlOutput, MpcSettings, MpcStats,
};
use crate::discretize::StageModel;
use crate::guard::{safe_hold, Guarded, MeasurementGuard};
use crate::pd::pd_gravity_input;
use crate::transcribe::{allocate, transcribe_into};
use multibody::{Plant, NU, NX};
use nalgebra::{Matrix2, Vector2, Vector4};
use ocp_qp::{Backend, OcpDims, OcpQp, OcpQpSol, OcpSolver, SolveStatus};

/// The most BMFLC frequencies per axis accepted ([`BmflcPaperSettings::n_freq`]).
pub const MAX_BMFLC_FREQUENCIES: usize = 32;

/// Settings of [`MpcBmflcPaper`]: the plain MPC's and the BMFLC's (documented defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BmflcPaperSettings {
    /// Horizon, period, linearisation, weights `Q, P, R`, limits, the QP solver (default the
    /// active set) and the fallback, as for [`crate::Mpc`] (default [`MpcSettings::default`]).
    /// `along_prediction` must be false.
    pub mpc: MpcSettings,
    /// Lowest BMFLC frequency `f_1` \[Hz\] (default 3).
    pub f_min: f64,
    /// Highest BMFLC frequency `f_n` \[Hz\] (default 6).
    pub f_max: f64,
    /// Frequencies per axis `n_BMFLC`, equally spaced from `f_min` to `f_max` (default 7: the
    /// Parkinsonian band 3-6 Hz the paper cites (Rocon et al. 2007) at 0.5 Hz resolution,
    /// within the 0.1-0.5 Hz spacings of BMFLC designs; a finer grid adds state dimension for
    /// nothing, since over a 40 ms horizon neighbouring regressors are nearly collinear).
    pub n_freq: usize,
    /// The weight `S = s I` of eq. 14 \[1/(N m)^2\], in the paper's convention (no 1/2; default
    /// 4). The paper gives none. With `s = N r / 2` (`N = 20`, `r = 0.4`) a virtual torque of
    /// amplitude `a` on one frequency costs `s a^2`, about what the same device torque costs
    /// over the horizon (`N r a^2 / 2`): `phi` is neither free (`s -> 0` lets the virtual input
    /// replace the device torque in the prediction) nor ignored (`s -> inf` is the plain MPC).
    pub s: f64,
}

impl Default for BmflcPaperSettings {
    fn default() -> Self {
        Self {
            mpc: MpcSettings::default(),
            f_min: 3.0,
            f_max: 6.0,
            n_freq: 7,
            s: 4.0,
        }
    }
}

impl BmflcPaperSettings {
    /// Checks ranges (the base settings as [`MpcSettings::validate`]); the error names the
    /// setting.
    pub fn validate(&self) -> Result<(), ControlError> {
        self.mpc.validate()?;
        let bad = |what: &str| Err(ControlError::Settings(what.to_string()));
        if self.mpc.along_prediction {
            return bad("along_prediction is not supported by the BMFLC variant (must be false)");
        }
        if self.n_freq == 0 || self.n_freq > MAX_BMFLC_FREQUENCIES {
            return bad("n_freq (BMFLC frequencies per axis) must be in 1..=32");
        }
        if !(self.f_min.is_finite() && self.f_min > 0.0) {
            return bad("f_min must be finite and > 0 Hz");
        }
        if !(self.f_max.is_finite() && self.f_max >= self.f_min) {
            return bad("f_max must be finite and >= f_min");
        }
        if self.n_freq > 1 && self.f_max == self.f_min {
            return bad("f_max must be > f_min when n_freq > 1");
        }
        if self.f_max >= 0.5 / self.mpc.dt {
            return bad("f_max must be below the Nyquist frequency 1 / (2 dt)");
        }
        if !(self.s.is_finite() && self.s > 0.0) {
            return bad("s (the BMFLC weight S = s I) must be finite and > 0");
        }
        Ok(())
    }

    /// The BMFLC frequencies `f_1..f_n` \[Hz\] (`f_min` alone when `n_freq = 1`).
    pub fn frequencies_hz(&self) -> Vec<f64> {
        let n = self.n_freq;
        (0..n)
            .map(|i| {
                if n == 1 {
                    self.f_min
                } else {
                    self.f_min + (self.f_max - self.f_min) * i as f64 / (n - 1) as f64
                }
            })
            .collect()
    }
}

/// The BMFLC-MPC of the paper's section 5 for a plant `P` (see the module docs).
#[derive(Debug)]
pub struct MpcBmflcPaper<P: Plant> {
    plant: P,
    settings: BmflcPaperSettings,
    /// Angular frequencies `2 pi f_i` \[rad/s\].
    omega: Vec<f64>,
    /// `[sin(w_i k dt); cos(w_i k dt)]` per stage `k` (N x 2n, row-major): `J_phi(k dt)`.
    reg: Vec<f64>,
    /// The plain MPC problem (eq. 7-10) as [`transcribe_into`] writes it.
    base: OcpQp,
    /// The augmented problem (loading stages, then the horizon with the state `[x; psi]`).
    qp: OcpQp,
    solver: Backend,
    sol: OcpQpSol,
    stages: Vec<StageModel>,
    wrist_map: Matrix2<f64>,
    step: usize,
    u_last: Vector2<f64>,
    x_ref0: Vector4<f64>,
    /// Absolute time of stage 0 of the prepared QP \[s\].
    t0: f64,
    /// Device torques `u_k` of the last solved plan (unclamped) and the steps since.
    plan: Vec<Vector2<f64>>,
    plan_age: usize,
    have_plan: bool,
    /// `phi` of the last solved QP (eq. 15, absolute time) \[N m\].
    phi: Vec<f64>,
    /// A linearisation has succeeded; the last one failed (retry at the next prepare).
    have_model: bool,
    relinearize: bool,
    /// The predicted human torque of the first stage at the last prepare.
    h_last: Vector2<f64>,
    guard: MeasurementGuard,
    stats: MpcStats,
}

impl<P: Plant> MpcBmflcPaper<P> {
    /// Builds the controller; all memory is allocated here. Errors name a bad setting.
    pub fn new(plant: P, settings: BmflcPaperSettings) -> Result<Self, ControlError> {
        settings.validate()?;
        let m = &settings.mpc;
        let (n, nf) = (m.horizon, settings.n_freq);
        let (nl, nxa) = (2 * nf, NX + 4 * nf);
        let base = allocate(n, &m.limits).map_err(ControlError::Qp)?;
        let mut dims = OcpDims::new(nl + n, nxa, NU).map_err(ControlError::Qp)?;
        for k in 0..=n {
            dims = dims
                .with_general(nl + k, base.dims.ng[k])
                .map_err(ControlError::Qp)?;
        }
        let mut qp = OcpQp::new(dims).map_err(ControlError::Qp)?;
        let omega: Vec<f64> = settings
            .frequencies_hz()
            .iter()
            .map(|f| core::f64::consts::TAU * f)
            .collect();
        let mut reg = vec![0.0; n * nl];
        for k in 0..n {
            regressor(&omega, k as f64 * m.dt, &mut reg[k * nl..(k + 1) * nl]);
        }
        // The time-invariant blocks, written once: loading stages (x held, two psi entries set
        // per stage at the cost s |w|^2: R = 2 s I in the QP's 1/2 convention) ...
        for (j, st) in qp.stages.iter_mut().take(nl).enumerate() {
            st.a.fill_with_identity();
            st.b[(NX + 2 * j, 0)] = 1.0;
            st.b[(NX + 2 * j + 1, 1)] = 1.0;
            st.r_mat.fill_diagonal(2.0 * settings.s);
        }
        // ... and the horizon's psi blocks: psi_{k+1} = psi_k; 1/2 |v - J' psi|^2_{R_qp} gives
        // the cross term u' S x with S = -R_qp J' and the state block J R_qp J'.
        for (k, st) in qp.stages.iter_mut().skip(nl).take(n).enumerate() {
            for i in NX..nxa {
                st.a[(i, i)] = 1.0;
            }
            let j = &reg[k * nl..(k + 1) * nl];
            for a in 0..NU {
                let r = 2.0 * m.weights.r[a];
                let off = NX + a * nl;
                for p in 0..nl {
                    st.s_mat[(a, off + p)] = -r * j[p];
                    for q in 0..nl {
                        st.q_mat[(off + p, off + q)] = r * j[p] * j[q];
                    }
                }
            }
        }
        let solver =
            Backend::new(m.qp_solver, &qp.dims, m.ipm, m.active_set).map_err(ControlError::Qp)?;
        let sol = OcpQpSol::new(&qp.dims);
        let zero = StageModel {
            a: nalgebra::Matrix4::identity(),
            b: nalgebra::Matrix4x2::zeros(),
            e: nalgebra::Matrix4x2::zeros(),
            c: Vector4::zeros(),
        };
        Ok(Self {
            plant,
            omega,
            reg,
            base,
            qp,
            solver,
            sol,
            stages: vec![zero; n],
            wrist_map: Matrix2::identity(),
            step: 0,
            u_last: Vector2::zeros(),
            x_ref0: Vector4::zeros(),
            t0: 0.0,
            plan: vec![Vector2::zeros(); n],
            plan_age: 0,
            have_plan: false,
            phi: vec![0.0; 4 * nf],
            have_model: false,
            relinearize: false,
            h_last: Vector2::zeros(),
            guard: MeasurementGuard::new(m.guard, &m.limits),
            stats: MpcStats::default(),
            settings,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &BmflcPaperSettings {
        &self.settings
    }

    /// The counters (steps, QP failures, fallbacks, linearisations).
    pub fn stats(&self) -> &MpcStats {
        &self.stats
    }

    /// The augmented QP of the current step (`2 n` loading stages, then the horizon; state
    /// `[x; psi]`, input `v = u + u_tr`; see the module docs).
    pub fn qp(&self) -> &OcpQp {
        &self.qp
    }

    /// The plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The QP solver's name.
    pub fn solver_name(&self) -> &'static str {
        self.solver.name()
    }

    /// The BMFLC amplitudes `phi` of the last solved QP (eq. 15: RUD sines, RUD cosines, FE
    /// sines, FE cosines, in absolute time) \[N m\]; zeros before the first solved QP.
    pub fn phi(&self) -> &[f64] {
        &self.phi
    }

    /// The device torques `u_0..u_{N-1}` of the last solved plan \[N m\], before the clamp
    /// (eq. 18b bounds `u_k + u_tr`, not `u_k`).
    pub fn plan(&self) -> &[Vector2<f64>] {
        &self.plan
    }

    /// The BMFLC model (eq. 13, 16) with the last `phi` at the absolute time `t` \[s\]:
    /// `u_tr(t, phi) = J_phi(t)' phi` \[N m\].
    pub fn virtual_input(&self, t: f64) -> Vector2<f64> {
        let nf = self.omega.len();
        let mut u = Vector2::zeros();
        for a in 0..NU {
            let p = &self.phi[a * 2 * nf..(a + 1) * 2 * nf];
            for (i, w) in self.omega.iter().enumerate() {
                u[a] += p[i] * (w * t).sin() + p[nf + i] * (w * t).cos();
            }
        }
        u
    }

    /// Prepares the step whose stage 0 starts at the absolute time `t` \[s\] (the time base of
    /// `J_phi(t_k)`, `t_k = t + k dt`) at the predicted state `x_pred`, with references
    /// `x_ref[0..=N]` and predicted human torques `h_pred[0..N]` \[N m\]: re-linearises when due
    /// and writes the QP.
    pub fn prepare(
        &mut self,
        t: f64,
        x_pred: &Vector4<f64>,
        x_ref: &[Vector4<f64>],
        h_pred: &[Vector2<f64>],
    ) -> Result<(), ControlError> {
        let m = self.settings.mpc;
        let n = m.horizon;
        check_prepare(n, x_pred, x_ref, h_pred)?;
        if !t.is_finite() {
            return Err(ControlError::NonFinite("time"));
        }
        self.x_ref0 = x_ref[0];
        self.t0 = t;
        self.h_last = h_pred[0];
        if self.relinearize
            || self.step.is_multiple_of(m.linearize_every)
            || self.stats.linearizations == 0
        {
            let lin = self
                .plant
                .wrist_terms(x_pred)
                .map_err(ControlError::Model)
                .and_then(|w| {
                    let (u, h) = (&self.u_last, &h_pred[0]);
                    Ok((
                        w.b,
                        linearize_at(&self.plant, x_pred, u, h, m.dt, m.discretization)?,
                    ))
                });
            match lin {
                Ok((b, stage)) => {
                    self.stages.fill(stage);
                    self.wrist_map = b;
                    self.stats.linearizations += 1;
                    (self.have_model, self.relinearize) = (true, false);
                }
                Err(_) => {
                    self.stats.faults.linearization_failed += 1;
                    self.relinearize = true;
                }
            }
        }
        if !self.have_model {
            // Nothing to transcribe with: `feedback` applies the fallback.
            return Ok(());
        }
        transcribe_into(
            &mut self.base,
            x_pred,
            &self.stages,
            &self.wrist_map,
            x_ref,
            None,
            h_pred,
            &m.weights,
            &m.limits,
        )
        .map_err(ControlError::Qp)?;
        self.write_augmented();
        self.solver.prepare(&self.qp).map_err(ControlError::Qp)
    }

    /// Copies the plain problem's stage data into the `x` blocks of the augmented horizon (in
    /// `v = u + u_tr` the plain dynamics and limits are eq. 18's).
    fn write_augmented(&mut self) {
        let nl = 2 * self.settings.n_freq;
        let n = self.base.dims.n;
        for i in 0..NX {
            self.qp.x0[i] = self.base.x0[i];
        }
        for (k, src) in self.base.stages.iter().enumerate() {
            let dst = &mut self.qp.stages[nl + k];
            for i in 0..NX {
                for j in 0..NX {
                    dst.q_mat[(i, j)] = src.q_mat[(i, j)];
                }
                dst.q[i] = src.q[i];
                dst.lbx[i] = src.lbx[i];
                dst.ubx[i] = src.ubx[i];
                dst.soft[i] = src.soft[i];
            }
            if k == n {
                continue;
            }
            for i in 0..NX {
                for j in 0..NX {
                    dst.a[(i, j)] = src.a[(i, j)];
                }
                for j in 0..NU {
                    dst.b[(i, j)] = src.b[(i, j)];
                }
                dst.c[i] = src.c[i];
            }
            dst.r_mat.copy_from(&src.r_mat);
            dst.r.copy_from(&src.r);
            dst.lbu.copy_from(&src.lbu);
            dst.ubu.copy_from(&src.ubu);
            for g in 0..src.lg.len() {
                for j in 0..NX {
                    dst.cg[(g, j)] = src.cg[(g, j)];
                }
                for j in 0..NU {
                    dst.dg[(g, j)] = src.dg[(g, j)];
                }
                dst.lg[g] = src.lg[g];
                dst.ug[g] = src.ug[g];
            }
        }
    }

    /// The first call of a control step: judges the sample `x` as [`crate::Mpc::guard`] does.
    pub fn guard(&mut self, x: &Vector4<f64>, fresh: bool) -> Guarded {
        let (stage, u, h) = (self.stages[0], self.u_last, self.h_last);
        let model = self.have_model;
        self.guard.check(&mut self.stats.faults, x, fresh, |t| {
            model.then(|| stage.step(t, &u, &h))
        })
    }

    /// The safe hold towards `x_ref`, as [`crate::Mpc::hold`].
    pub fn hold(&mut self, x_ref: &Vector4<f64>) -> ControlOutput {
        let limits = &self.settings.mpc.limits;
        let trusted = self.guard.trusted();
        let u = safe_hold(&self.plant, trusted.as_ref(), x_ref, &self.u_last, limits);
        self.fallback_output(u)
    }

    /// Counts a step whose torque `u` (inside the limits) is not the QP's.
    fn fallback_output(&mut self, u: Vector2<f64>) -> ControlOutput {
        self.step += 1;
        self.stats.steps += 1;
        self.stats.fallbacks += 1;
        self.plan_age += 1;
        self.u_last = u;
        ControlOutput {
            u,
            status: None,
            fallback: true,
            iterations: 0,
            solve_time_us: 0.0,
        }
    }

    /// Caps the QP iterations, as [`crate::Mpc::set_iteration_cap`].
    pub fn set_iteration_cap(&mut self, cap: Option<usize>) -> Result<(), ControlError> {
        cap_iterations(&mut self.solver, &self.settings.mpc, cap)
    }

    /// The saturated PD + gravity feed-forward towards the current reference at `x`, the last
    /// torque if the model cannot be evaluated (not clamped).
    fn pd_fallback(&self, x: &Vector4<f64>) -> Vector2<f64> {
        let [kp, kd] = self.settings.mpc.fallback_pd;
        pd_gravity_input(&self.plant, x, &self.x_ref0, [kp; 2], [kd; 2]).unwrap_or(self.u_last)
    }

    /// Solves for the state `x` (measured, or the guard's prediction) and returns the device
    /// torque `u_0` to apply (always finite and inside the device box; the fallbacks as
    /// [`crate::Mpc::feedback`]'s).
    pub fn feedback(&mut self, x: &Vector4<f64>) -> Result<ControlOutput, ControlError> {
        let limits = self.settings.mpc.limits;
        if x.iter().any(|v| !v.is_finite()) {
            self.stats.faults.non_finite += 1;
            self.stats.faults.hold_steps += 1;
            let x_ref = self.x_ref0;
            return Ok(self.hold(&x_ref));
        }
        if !self.have_model {
            let u = limits.clamp_input(&self.pd_fallback(x));
            return Ok(self.fallback_output(u));
        }
        for i in 0..NX {
            self.qp.x0[i] = x[i];
        }
        self.step += 1;
        self.stats.steps += 1;
        let info = self.solver.solve_prepared(&self.qp, &mut self.sol).ok();
        let status = info.map(|i| i.status);
        let nl = 2 * self.settings.n_freq;
        let solved = status == Some(SolveStatus::Solved)
            && self.sol.u[nl].iter().all(|v| v.is_finite())
            && self.sol.x[nl].iter().all(|v| v.is_finite());
        let (u, fallback) = if solved {
            self.read_plan();
            self.have_plan = true;
            self.plan_age = 0;
            (limits.clamp_input(&self.plan[0]), false)
        } else {
            self.stats.qp_failures += 1;
            self.stats.fallbacks += 1;
            self.stats.faults.qp_not_solved(status);
            self.plan_age += 1;
            let shifted = if self.have_plan && self.plan_age < self.settings.mpc.horizon {
                self.plan[self.plan_age]
            } else {
                self.pd_fallback(x)
            };
            (limits.clamp_input(&shifted), true)
        };
        self.u_last = u;
        Ok(ControlOutput {
            u,
            status,
            fallback,
            iterations: info.map_or(0, |i| i.iterations),
            solve_time_us: info.map_or(0.0, |i| i.solve_time_us),
        })
    }

    /// The device plan `u_k = v_k - J_phi(k dt)' psi` and `phi = Rot(t_0)' psi` from `sol`.
    fn read_plan(&mut self) {
        let nf = self.settings.n_freq;
        let nl = 2 * nf;
        let psi = &self.sol.x[nl].as_slice()[NX..];
        for (k, p) in self.plan.iter_mut().enumerate() {
            let j = &self.reg[k * nl..(k + 1) * nl];
            let v = &self.sol.u[nl + k];
            for a in 0..NU {
                let tr: f64 = (0..nl).map(|i| psi[a * nl + i] * j[i]).sum();
                p[a] = v[a] - tr;
            }
        }
        // psi_s = p_s cos(w t0) - p_c sin(w t0), psi_c = p_s sin(w t0) + p_c cos(w t0).
        for a in 0..NU {
            for (i, w) in self.omega.iter().enumerate() {
                let (s, c) = (w * self.t0).sin_cos();
                let (ps, pc) = (psi[a * nl + i], psi[a * nl + nf + i]);
                self.phi[a * nl + i] = ps * c + pc * s;
                self.phi[a * nl + nf + i] = -ps * s + pc * c;
            }
        }
    }
}

/// `J_phi(t)` of one axis (eq. 17): `[sin(w_1 t) .. sin(w_n t), cos(w_1 t) .. cos(w_n t)]`.
fn regressor(omega: &[f64], t: f64, out: &mut [f64]) {
    let n = omega.len();
    for (i, w) in omega.iter().enumerate() {
        let (s, c) = (w * t).sin_cos();
        out[i] = s;
        out[n + i] = c;
    }
}
