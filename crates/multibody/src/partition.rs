//! Coordinate partitioning: the reduced model of a closed chain (tawe-model.md §10).
//!
//! The coordinates are split into `NI` independent ones (the first `NI`) and `NC` dependent ones
//! (the rest), one per constraint. With `J = [J_i J_d]`:
//!
//! * dependent positions: Newton on `r(q_i, q_d) = 0` at fixed `q_i`;
//! * velocity map `qd = T qd_i`, `T = [I; -J_d^-1 J_i]`, and `dT/dt qd_i = [0; -J_d^-1 dJ/dt qd]`;
//! * `M_red = T^T M T`, `bias = T^T (M dT/dt qd_i - Q_I - Q_F)`, `B = T^T J_u[:, device]`,
//!   `B_h = T^T J_u[:, human]`, and `M_red qdd_i + bias = B u + B_h h`.
//!
//! This is the exact constrained dynamics (`r'' = 0` along solutions): unlike the authors'
//! published simulator it has no soft-constraint term and no doubled `dJ/dt qd` (§9).

use crate::constraint::{ConstraintEval, Constraints};
use crate::error::ModelError;
use crate::kinematics::Kinematics;
use crate::linalg::SmallLu;
use crate::plant::{ControlAffine, NU, NX};
use crate::scalar::{cst, re, Scalar};
use crate::tree::Tree;
use core::cell::Cell;
use nalgebra::{SMatrix, SVector};

/// Settings of the Newton projection of the dependent coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionSettings {
    /// Convergence threshold on the max-norm of the residual (default 1e-13).
    pub tolerance: f64,
    /// Newton iterations before giving up (default 30).
    pub max_iterations: usize,
}

impl Default for ProjectionSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-13,
            max_iterations: 30,
        }
    }
}

/// The reduced quantities of a closed chain at one state, convention
/// `mass qdd_i + bias = b u + b_h h`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedDynamics<T: Scalar, const NQ: usize, const NI: usize> {
    /// Full coordinates \[rad\].
    pub q: SVector<T, NQ>,
    /// Full velocities `T qd_i` [rad/s].
    pub qd: SVector<T, NQ>,
    /// Velocity map `T` (NQ x NI).
    pub velocity_map: SMatrix<T, NQ, NI>,
    /// `dT/dt qd_i` [rad/s^2]: the full acceleration is `T qdd_i + dT/dt qd_i`.
    pub tdot_qd: SVector<T, NQ>,
    /// Reduced mass matrix `T^T M T` [kg m^2].
    pub mass: SMatrix<T, NI, NI>,
    /// Everything but the inputs: gravity, damping, Coriolis/centripetal and loop terms [N m].
    pub bias: SVector<T, NI>,
    /// Map of the device inputs to the independent coordinates (N m per N m).
    pub b: SMatrix<T, NI, NI>,
    /// Map of the human torques to the independent coordinates (N m per N m).
    pub b_h: SMatrix<T, NI, NI>,
    /// Max-norm of the constraint residual at `q`.
    pub residual: f64,
}

impl<T: Scalar, const NQ: usize> ReducedDynamics<T, NQ, 2> {
    /// The control-affine form `x' = drift + g u + g_h h` of these dynamics, with
    /// `x = [q_i, qd_i]`.
    pub fn control_affine(&self) -> Result<ControlAffine<T>, ModelError> {
        let chol = self.mass.cholesky().ok_or(ModelError::SingularMassMatrix)?;
        let acc = -chol.solve(&self.bias);
        let g = chol.solve(&self.b);
        let g_h = chol.solve(&self.b_h);
        let z = T::zero();
        Ok(ControlAffine {
            drift: SVector::<T, NX>::new(self.qd[0], self.qd[1], acc[0], acc[1]),
            g: SMatrix::<T, NX, NU>::new(z, z, z, z, g[(0, 0)], g[(0, 1)], g[(1, 0)], g[(1, 1)]),
            g_h: SMatrix::<T, NX, NU>::new(
                z,
                z,
                z,
                z,
                g_h[(0, 0)],
                g_h[(0, 1)],
                g_h[(1, 0)],
                g_h[(1, 1)],
            ),
        })
    }
}

impl<T: Scalar, const NQ: usize, const NI: usize> ReducedDynamics<T, NQ, NI> {
    /// Independent accelerations `qdd_i = M_red^-1 (B u + B_h h - bias)` [rad/s^2].
    pub fn acceleration(
        &self,
        u: &SVector<T, NI>,
        h: &SVector<T, NI>,
    ) -> Result<SVector<T, NI>, ModelError> {
        let rhs = self.b * u + self.b_h * h - self.bias;
        let chol = self.mass.cholesky().ok_or(ModelError::SingularMassMatrix)?;
        Ok(chol.solve(&rhs))
    }
}

/// A tree with `NC` holonomic constraints, reduced onto its first `NI` coordinates.
#[derive(Debug)]
pub struct ReducedModel<C, const NQ: usize, const NF: usize, const NI: usize, const NC: usize> {
    tree: Tree<NQ, NF>,
    constraints: C,
    device_inputs: [usize; NI],
    human_inputs: [usize; NI],
    settings: ProjectionSettings,
    home: SVector<f64, NC>,
    /// Last converged dependent coordinates: the Newton warm start.
    guess: Cell<SVector<f64, NC>>,
}

impl<C: Clone, const NQ: usize, const NF: usize, const NI: usize, const NC: usize> Clone
    for ReducedModel<C, NQ, NF, NI, NC>
{
    fn clone(&self) -> Self {
        Self {
            tree: self.tree.clone(),
            constraints: self.constraints.clone(),
            device_inputs: self.device_inputs,
            human_inputs: self.human_inputs,
            settings: self.settings,
            home: self.home,
            guess: Cell::new(self.guess.get()),
        }
    }
}

impl<C, const NQ: usize, const NF: usize, const NI: usize, const NC: usize>
    ReducedModel<C, NQ, NF, NI, NC>
where
    C: Constraints<NQ, NF, NC>,
{
    /// Builds the reduced model. `device_inputs` and `human_inputs` index the tree's torque
    /// inputs (columns of `J_u`); `home` is the dependent configuration Newton starts from when
    /// the warm start fails.
    pub fn new(
        tree: Tree<NQ, NF>,
        constraints: C,
        device_inputs: [usize; NI],
        human_inputs: [usize; NI],
        home: SVector<f64, NC>,
        settings: ProjectionSettings,
    ) -> Result<Self, ModelError> {
        if NI + NC != NQ {
            return Err(ModelError::InvalidModel(format!(
                "{NI} independent + {NC} dependent coordinates != {NQ} coordinates"
            )));
        }
        let n_inputs = tree.inputs().len();
        if let Some(i) = device_inputs
            .iter()
            .chain(&human_inputs)
            .find(|&&i| i >= n_inputs)
        {
            return Err(ModelError::InvalidModel(format!(
                "input index {i} out of range (the tree has {n_inputs} torque inputs)"
            )));
        }
        if !(settings.tolerance > 0.0 && settings.max_iterations > 0) {
            return Err(ModelError::InvalidModel(
                "projection tolerance must be > 0 and max_iterations >= 1".into(),
            ));
        }
        Ok(Self {
            tree,
            constraints,
            device_inputs,
            human_inputs,
            settings,
            home,
            guess: Cell::new(home),
        })
    }

    /// The underlying tree.
    pub fn tree(&self) -> &Tree<NQ, NF> {
        &self.tree
    }

    /// The constraints.
    pub fn constraints(&self) -> &C {
        &self.constraints
    }

    fn assemble<T: Scalar>(q_i: &SVector<T, NI>, q_d: &SVector<T, NC>) -> SVector<T, NQ> {
        SVector::from_fn(|k, _| if k < NI { q_i[k] } else { q_d[k - NI] })
    }

    /// Constraint residual and Jacobian at full coordinates `q`.
    pub fn constraint_eval<T: Scalar>(&self, q: &SVector<T, NQ>) -> ConstraintEval<T, NQ, NC> {
        let kin = if C::NEEDS_KINEMATICS {
            self.tree.positions(q)
        } else {
            Kinematics::at_rest()
        };
        self.constraints.evaluate(&self.tree, &kin, q)
    }

    /// Constraint residual `r(q)` at full coordinates `q`.
    pub fn residual(&self, q: &SVector<f64, NQ>) -> SVector<f64, NC> {
        self.constraint_eval(q).residual
    }

    /// Newton on the dependent coordinates; returns them with the dependent block
    /// `-J_d^-1 J_i` of the velocity map at the solution.
    fn newton(
        &self,
        q_i: &SVector<f64, NI>,
        start: SVector<f64, NC>,
    ) -> Result<(SVector<f64, NC>, SMatrix<f64, NC, NI>), ModelError> {
        let mut q_d = start;
        let mut res = f64::INFINITY;
        for _ in 0..self.settings.max_iterations {
            let e = self.constraint_eval(&Self::assemble(q_i, &q_d));
            res = e.residual.amax();
            if !res.is_finite() {
                break;
            }
            let j_d: SMatrix<f64, NC, NC> = e.jacobian.fixed_view::<NC, NC>(0, NI).into_owned();
            let lu = SmallLu::new(&j_d).ok_or(ModelError::SingularConstraintJacobian)?;
            if res <= self.settings.tolerance {
                let j_i: SMatrix<f64, NC, NI> = e.jacobian.fixed_view::<NC, NI>(0, 0).into_owned();
                return Ok((q_d, lu.solve(&(-j_i))));
            }
            q_d -= lu.solve(&e.residual);
        }
        Err(ModelError::ProjectionDiverged {
            iterations: self.settings.max_iterations,
            residual: res,
        })
    }

    fn project_with_map(
        &self,
        q_i: &SVector<f64, NI>,
    ) -> Result<(SVector<f64, NQ>, SMatrix<f64, NC, NI>), ModelError> {
        if q_i.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "independent coordinates",
            });
        }
        let (q_d, map) = match self.newton(q_i, self.guess.get()) {
            Ok(found) => found,
            Err(_) => self.newton(q_i, self.home)?,
        };
        self.guess.set(q_d);
        Ok((Self::assemble(q_i, &q_d), map))
    }

    /// Full coordinates consistent with the constraints at independent coordinates `q_i`
    /// \[rad\], by Newton from the last solution (then from `home` if that fails).
    pub fn project(&self, q_i: &SVector<f64, NI>) -> Result<SVector<f64, NQ>, ModelError> {
        Ok(self.project_with_map(q_i)?.0)
    }

    /// Projects like [`ReducedModel::project`] for any scalar. Newton runs on the values; the
    /// derivative parts then follow from the implicit-function theorem: for first-order dual
    /// numbers `dq_d = -J_d^-1 J_i dq_i` (exact, with `f64` products only); for higher orders,
    /// Newton steps in `T` (each doubles the number of exact derivative orders).
    pub fn project_generic<T: Scalar>(
        &self,
        q_i: &SVector<T, NI>,
    ) -> Result<SVector<T, NQ>, ModelError> {
        let (q_re, map) = self.project_with_map(&q_i.map(re))?;
        if T::NDERIV == 0 {
            return Ok(q_re.map(cst));
        }
        let dq_i = q_i.map(|v| v - cst::<T>(re(v)));
        let mut q_d = SVector::<T, NC>::from_fn(|k, _| {
            (0..NI).fold(cst::<T>(q_re[NI + k]), |acc, j| acc + dq_i[j] * map[(k, j)])
        });
        let mut exact_orders = 1;
        while exact_orders < T::NDERIV {
            let e = self.constraint_eval(&Self::assemble(q_i, &q_d));
            let j_d: SMatrix<T, NC, NC> = e.jacobian.fixed_view::<NC, NC>(0, NI).into_owned();
            q_d -= SmallLu::new(&j_d)
                .ok_or(ModelError::SingularConstraintJacobian)?
                .solve(&e.residual);
            exact_orders = 2 * exact_orders + 1;
        }
        Ok(Self::assemble(q_i, &q_d))
    }

    /// Reduced quantities at full coordinates `q` (used as given, consistent or not) and
    /// independent velocities `qd_i` [rad/s].
    pub fn reduced_at<T: Scalar>(
        &self,
        q: &SVector<T, NQ>,
        qd_i: &SVector<T, NI>,
    ) -> Result<ReducedDynamics<T, NQ, NI>, ModelError> {
        if q.iter().chain(qd_i.iter()).any(|v| !re(*v).is_finite()) {
            return Err(ModelError::NonFinite { what: "state" });
        }
        let mut kin = Kinematics::at_rest();
        self.tree.update_positions(&mut kin, q);
        let e = self.constraints.evaluate(&self.tree, &kin, q);
        let j_d: SMatrix<T, NC, NC> = e.jacobian.fixed_view::<NC, NC>(0, NI).into_owned();
        let j_i: SMatrix<T, NC, NI> = e.jacobian.fixed_view::<NC, NI>(0, 0).into_owned();
        let lu = SmallLu::new(&j_d).ok_or(ModelError::SingularConstraintJacobian)?;
        let dep = lu.solve(&(-j_i));
        let t_map = SMatrix::<T, NQ, NI>::from_fn(|r, c| {
            if r < NI {
                if r == c {
                    T::one()
                } else {
                    T::zero()
                }
            } else {
                dep[(r - NI, c)]
            }
        });
        let qd = t_map * qd_i;
        self.tree.velocities(&mut kin, &qd);
        let jdot_qd = self.constraints.velocity_product(&self.tree, &kin, q, &qd);
        let loop_acc = lu.solve(&(-jdot_qd));
        let tdot_qd =
            SVector::<T, NQ>::from_fn(|r, _| if r < NI { T::zero() } else { loop_acc[r - NI] });
        let (mass, bias) = self.tree.projected_dynamics(&kin, &t_map, &tdot_qd, &qd);
        let tt = t_map.transpose();
        let columns = |idx: &[usize; NI]| {
            let mut ju = SMatrix::<T, NQ, NI>::zeros();
            for (c, &input) in idx.iter().enumerate() {
                ju.set_column(c, &self.tree.input_column(&kin, input));
            }
            ju
        };
        let b = tt * columns(&self.device_inputs);
        let b_h = if self.human_inputs == self.device_inputs {
            b
        } else {
            tt * columns(&self.human_inputs)
        };
        Ok(ReducedDynamics {
            q: *q,
            qd,
            velocity_map: t_map,
            tdot_qd,
            mass,
            bias,
            b,
            b_h,
            residual: e.residual.map(re).amax(),
        })
    }

    /// Reduced quantities at the projected configuration of `(q_i, qd_i)`.
    pub fn reduced<T: Scalar>(
        &self,
        q_i: &SVector<T, NI>,
        qd_i: &SVector<T, NI>,
    ) -> Result<ReducedDynamics<T, NQ, NI>, ModelError> {
        let q = self.project_generic(q_i)?;
        self.reduced_at(&q, qd_i)
    }
}
