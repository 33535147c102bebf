//! The same [`OcpQp`] transcribed to sparse form and solved by the `clarabel` crate (a general
//! conic interior-point solver): the independent reference for `RiccatiIpm`, and a solver for
//! QPs where the stage structure does not pay.
//!
//! Variables `z = [u_0, x_1, u_1, x_2, ..., u_{N-1}, x_N, slacks]` (x_0 is fixed and moves to
//! the constants); dynamics are equality rows (zero cone), bounds and general constraints are
//! inequality rows (non-negative cone), soft bounds get one slack per bound side.

use crate::error::OcpError;
use crate::problem::OcpQp;
use crate::solution::{OcpQpSol, SolveInfo, SolveStatus};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DVector;

/// Settings of the Clarabel backend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClarabelBackend {
    /// Feasibility and gap tolerance (default 1e-8).
    pub tolerance: f64,
    /// Iteration limit (default 200).
    pub max_iterations: u32,
}

impl Default for ClarabelBackend {
    fn default() -> Self {
        Self {
            tolerance: 1e-8,
            max_iterations: 200,
        }
    }
}

struct Triplets {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
}

impl Triplets {
    fn new() -> Self {
        Self {
            i: Vec::new(),
            j: Vec::new(),
            v: Vec::new(),
        }
    }
    fn push(&mut self, i: usize, j: usize, v: f64) {
        if v != 0.0 {
            self.i.push(i);
            self.j.push(j);
            self.v.push(v);
        }
    }
}

impl ClarabelBackend {
    /// Solves `qp`; returns the solution and statistics (Clarabel's own solve time).
    pub fn solve(&self, qp: &OcpQp) -> Result<(OcpQpSol, SolveInfo), OcpError> {
        qp.validate()?;
        let d = &qp.dims;
        let (n, nx, nu) = (d.n, d.nx, d.nu);
        let block = nx + nu;
        let u_at = |k: usize| k * block;
        let x_at = |k: usize| (k - 1) * block + nu; // k >= 1
        let mut n_slack = 0;
        for st in qp.stages.iter().skip(1) {
            for (i, p) in st.soft.iter().enumerate() {
                if p.is_some() {
                    n_slack +=
                        usize::from(st.lbx[i].is_finite()) + usize::from(st.ubx[i].is_finite());
                }
            }
        }
        let nz = n * block + n_slack;
        let mut p = Triplets::new();
        let mut q = vec![0.0; nz];
        let mut offset = 0.0;
        let x0 = &qp.x0;
        for (k, st) in qp.stages.iter().enumerate() {
            if k == 0 {
                offset += 0.5 * x0.dot(&(&st.q_mat * x0)) + st.q.dot(x0);
                let sx = &st.s_mat * x0;
                for a in 0..nu {
                    q[u_at(0) + a] += sx[a] + st.r[a];
                }
            } else {
                let xo = x_at(k);
                for a in 0..nx {
                    q[xo + a] += st.q[a];
                    for b in a..nx {
                        p.push(xo + a, xo + b, st.q_mat[(a, b)]);
                    }
                }
                if k < n {
                    for a in 0..nu {
                        q[u_at(k) + a] += st.r[a];
                        for b in 0..nx {
                            // x_k precedes u_k: the upper triangle holds S^T.
                            p.push(xo + b, u_at(k) + a, st.s_mat[(a, b)]);
                        }
                    }
                }
            }
            if k < n {
                let uo = u_at(k);
                for a in 0..nu {
                    for b in a..nu {
                        p.push(uo + a, uo + b, st.r_mat[(a, b)]);
                    }
                }
            }
        }
        // Constraint rows.
        let mut a_eq = Triplets::new();
        let mut b_eq = Vec::new();
        for k in 0..n {
            let st = &qp.stages[k];
            for r in 0..nx {
                let row = b_eq.len();
                a_eq.push(row, x_at(k + 1) + r, 1.0);
                for c in 0..nu {
                    a_eq.push(row, u_at(k) + c, -st.b[(r, c)]);
                }
                let mut rhs = st.c[r];
                if k == 0 {
                    rhs += (0..nx).map(|c| st.a[(r, c)] * x0[c]).sum::<f64>();
                } else {
                    for c in 0..nx {
                        a_eq.push(row, x_at(k) + c, -st.a[(r, c)]);
                    }
                }
                b_eq.push(rhs);
            }
        }
        let m_eq = b_eq.len();
        let mut a_in = Triplets::new();
        let mut b_in = Vec::new();
        let mut slack = n * block;
        for (k, st) in qp.stages.iter().enumerate() {
            if k < n {
                for a in 0..nu {
                    for (sign, bound) in [(1.0, st.ubu[a]), (-1.0, -st.lbu[a])] {
                        if bound.is_finite() {
                            a_in.push(b_in.len(), u_at(k) + a, sign);
                            b_in.push(bound);
                        }
                    }
                }
            }
            if k > 0 {
                for a in 0..nx {
                    for (sign, bound) in [(1.0, st.ubx[a]), (-1.0, -st.lbx[a])] {
                        if !bound.is_finite() {
                            continue;
                        }
                        let row = b_in.len();
                        a_in.push(row, x_at(k) + a, sign);
                        b_in.push(bound);
                        if let Some(pen) = st.soft[a] {
                            a_in.push(row, slack, -1.0);
                            a_in.push(b_in.len(), slack, -1.0);
                            b_in.push(0.0);
                            q[slack] += pen.l1;
                            p.push(slack, slack, pen.l2);
                            slack += 1;
                        }
                    }
                }
            }
            for g in 0..d.ng[k] {
                for (sign, bound) in [(1.0, st.ug[g]), (-1.0, -st.lg[g])] {
                    if !bound.is_finite() {
                        continue;
                    }
                    let row = b_in.len();
                    let mut rhs = bound;
                    for c in 0..nx {
                        if k == 0 {
                            rhs -= sign * st.cg[(g, c)] * x0[c];
                        } else {
                            a_in.push(row, x_at(k) + c, sign * st.cg[(g, c)]);
                        }
                    }
                    if k < n {
                        for c in 0..nu {
                            a_in.push(row, u_at(k) + c, sign * st.dg[(g, c)]);
                        }
                    }
                    b_in.push(rhs);
                }
            }
        }
        let m_in = b_in.len();
        let mut ai = a_eq.i;
        let mut aj = a_eq.j;
        let mut av = a_eq.v;
        ai.extend(a_in.i.iter().map(|r| r + m_eq));
        aj.extend(a_in.j);
        av.extend(a_in.v);
        let mut b = b_eq;
        b.extend(b_in);
        let pm = CscMatrix::new_from_triplets(nz, nz, p.i, p.j, p.v);
        let am = CscMatrix::new_from_triplets(m_eq + m_in, nz, ai, aj, av);
        let cones = [
            SupportedConeT::ZeroConeT(m_eq),
            SupportedConeT::NonnegativeConeT(m_in),
        ];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(self.max_iterations)
            .tol_feas(self.tolerance)
            .tol_gap_abs(self.tolerance)
            .tol_gap_rel(self.tolerance)
            .presolve_enable(false)
            .build()
            .map_err(|e| OcpError::Settings(format!("clarabel: {e:?}")))?;
        let mut solver = DefaultSolver::new(&pm, &q, &am, &b, &cones, settings)
            .map_err(|e| OcpError::Data(format!("clarabel rejected the problem: {e:?}")))?;
        solver.solve();
        let s = &solver.solution;
        let status = match s.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => SolveStatus::Solved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                SolveStatus::PrimalInfeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                SolveStatus::DualInfeasible
            }
            SolverStatus::MaxIterations | SolverStatus::MaxTime => SolveStatus::MaxIterations,
            _ => SolveStatus::NumericalError,
        };
        let mut sol = OcpQpSol::new(d);
        sol.x[0].copy_from(x0);
        for k in 0..n {
            sol.u[k] = DVector::from_column_slice(&s.x[u_at(k)..u_at(k) + nu]);
            sol.x[k + 1] = DVector::from_column_slice(&s.x[x_at(k + 1)..x_at(k + 1) + nx]);
            // Clarabel's rows are x+ - A x - B u = c; our pi multiplies A x + B u + c - x+.
            sol.pi[k] = DVector::from_iterator(nx, s.z[k * nx..(k + 1) * nx].iter().map(|z| -z));
        }
        let info = SolveInfo {
            status,
            iterations: s.iterations as usize,
            res_stationarity: s.r_dual,
            res_dynamics: s.r_prim,
            res_inequality: s.r_prim,
            mu: f64::NAN,
            objective: s.obj_val + offset,
            solve_time_us: s.solve_time * 1e6,
        };
        Ok((sol, info))
    }
}
