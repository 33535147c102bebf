//! Dimensions and data of an optimal-control QP (the format of `shared/formats/ocp-qp-json.md`):
//!
//! ```text
//! minimise   sum_k ( 1/2 x'Q x + u'S x + 1/2 u'R u + q'x + r'u ) + 1/2 x_N'Q_N x_N + q_N'x_N
//! subject to x_0 = x0,  x_{k+1} = A x_k + B u_k + c_k,
//!            lbu <= u_k <= ubu,  lbx <= x_k <= ubx (k >= 1),  lg <= C x_k + D u_k <= ug,
//! ```
//! with optional soft state bounds: `lbx - s <= x <= ubx + s`, `s >= 0`, penalised by
//! `l1 s + 1/2 l2 s^2` per bound side (an exact penalty when `l1` exceeds the multiplier).

use crate::error::OcpError;
use alloc::vec;
use alloc::vec::Vec;
use nalgebra::{DMatrix, DVector};

/// Problem dimensions: horizon `n`, states `nx`, inputs `nu`, and general constraints per stage.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OcpDims {
    /// Horizon length N (number of input stages), >= 1.
    pub n: usize,
    /// States per stage, >= 1.
    pub nx: usize,
    /// Inputs per stage, >= 1.
    pub nu: usize,
    /// General constraint rows of stages 0..=N (length N + 1).
    pub ng: Vec<usize>,
}

impl OcpDims {
    /// Dimensions without general constraints.
    pub fn new(n: usize, nx: usize, nu: usize) -> Result<Self, OcpError> {
        let d = Self {
            n,
            nx,
            nu,
            ng: vec![0; n + 1],
        };
        d.validate()?;
        Ok(d)
    }

    /// Sets the number of general constraint rows of stage `k`.
    pub fn with_general(mut self, k: usize, ng: usize) -> Result<Self, OcpError> {
        if k > self.n {
            return Err(OcpError::Dimension(alloc::format!(
                "stage {k} > N = {}",
                self.n
            )));
        }
        self.ng[k] = ng;
        Ok(self)
    }

    /// Checks `n, nx, nu >= 1` and `ng.len() == n + 1`.
    pub fn validate(&self) -> Result<(), OcpError> {
        if self.n == 0 || self.nx == 0 || self.nu == 0 {
            return Err(OcpError::Dimension(alloc::format!(
                "N, nx and nu must be >= 1 (got N = {}, nx = {}, nu = {})",
                self.n,
                self.nx,
                self.nu
            )));
        }
        if self.ng.len() != self.n + 1 {
            return Err(OcpError::Dimension(alloc::format!(
                "ng must have N + 1 = {} entries (got {})",
                self.n + 1,
                self.ng.len()
            )));
        }
        Ok(())
    }

    /// Inputs of stage `k` (0 at the terminal stage).
    pub fn nu_at(&self, k: usize) -> usize {
        if k < self.n {
            self.nu
        } else {
            0
        }
    }

    /// The number of general rows of every input stage if it is the same for all and the
    /// terminal stage has as many or none, else 0.
    pub(crate) fn uniform_ng(&self) -> usize {
        let (inputs, last) = self.ng.split_at(self.n);
        match inputs.split_first() {
            Some((&g, rest)) if rest.iter().all(|&r| r == g) && (last[0] == g || last[0] == 0) => g,
            _ => 0,
        }
    }
}

/// Penalty of a soft bound side: `l1 s + 1/2 l2 s^2` for a violation `s >= 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftPenalty {
    /// Linear (L1, exact-penalty) weight, >= 0.
    pub l1: f64,
    /// Quadratic (L2) weight, >= 0.
    pub l2: f64,
}

/// The data of one stage. At the terminal stage (`k = N`) the input-sized entries are empty and
/// `a`, `b`, `c` are unused (empty).
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    /// Dynamics `A` (nx x nx).
    pub a: DMatrix<f64>,
    /// Dynamics `B` (nx x nu).
    pub b: DMatrix<f64>,
    /// Dynamics offset `c` (nx).
    pub c: DVector<f64>,
    /// State Hessian `Q` (nx x nx, symmetric).
    pub q_mat: DMatrix<f64>,
    /// Cross term `S` (nu x nx): the cost has `u' S x`.
    pub s_mat: DMatrix<f64>,
    /// Input Hessian `R` (nu x nu, symmetric).
    pub r_mat: DMatrix<f64>,
    /// State gradient `q` (nx).
    pub q: DVector<f64>,
    /// Input gradient `r` (nu).
    pub r: DVector<f64>,
    /// Input lower bounds (`-inf`: none).
    pub lbu: DVector<f64>,
    /// Input upper bounds (`+inf`: none).
    pub ubu: DVector<f64>,
    /// State lower bounds (ignored at stage 0, where `x_0` is fixed).
    pub lbx: DVector<f64>,
    /// State upper bounds (ignored at stage 0).
    pub ubx: DVector<f64>,
    /// General constraint state rows `C` (ng x nx).
    pub cg: DMatrix<f64>,
    /// General constraint input rows `D` (ng x nu).
    pub dg: DMatrix<f64>,
    /// General constraint lower ends (ng).
    pub lg: DVector<f64>,
    /// General constraint upper ends (ng).
    pub ug: DVector<f64>,
    /// Per state: the penalty that makes its bounds soft (`None`: hard bounds).
    pub soft: Vec<Option<SoftPenalty>>,
}

impl Stage {
    fn zeros(nx: usize, nu: usize, ng: usize, terminal: bool) -> Self {
        let (ad, cd) = if terminal { (0, 0) } else { (nx, nx) };
        Self {
            a: DMatrix::zeros(ad, ad),
            b: DMatrix::zeros(cd, nu),
            c: DVector::zeros(cd),
            q_mat: DMatrix::zeros(nx, nx),
            s_mat: DMatrix::zeros(nu, nx),
            r_mat: DMatrix::zeros(nu, nu),
            q: DVector::zeros(nx),
            r: DVector::zeros(nu),
            lbu: DVector::from_element(nu, f64::NEG_INFINITY),
            ubu: DVector::from_element(nu, f64::INFINITY),
            lbx: DVector::from_element(nx, f64::NEG_INFINITY),
            ubx: DVector::from_element(nx, f64::INFINITY),
            cg: DMatrix::zeros(ng, nx),
            dg: DMatrix::zeros(ng, nu),
            lg: DVector::from_element(ng, f64::NEG_INFINITY),
            ug: DVector::from_element(ng, f64::INFINITY),
            soft: vec![None; nx],
        }
    }
}

/// An optimal-control QP: dimensions, initial state and `N + 1` stages (the last is terminal).
#[derive(Debug, Clone, PartialEq)]
pub struct OcpQp {
    /// Dimensions.
    pub dims: OcpDims,
    /// Initial state `x_0` (fixed).
    pub x0: DVector<f64>,
    /// Stages `0..=N`.
    pub stages: Vec<Stage>,
}

fn check_shape(
    what: &str,
    k: usize,
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
) -> Result<(), OcpError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(OcpError::Dimension(alloc::format!(
            "stage {k}: {what} is {}x{}, expected {rows}x{cols}",
            m.nrows(),
            m.ncols()
        )));
    }
    if m.iter().any(|v| !v.is_finite()) {
        return Err(OcpError::Data(alloc::format!(
            "stage {k}: {what} has a non-finite entry"
        )));
    }
    Ok(())
}

fn check_len(what: &str, k: usize, v: &DVector<f64>, len: usize) -> Result<(), OcpError> {
    if v.len() != len {
        return Err(OcpError::Dimension(alloc::format!(
            "stage {k}: {what} has {} entries, expected {len}",
            v.len()
        )));
    }
    Ok(())
}

fn check_bounds(
    what: &str,
    k: usize,
    lo: &DVector<f64>,
    hi: &DVector<f64>,
    len: usize,
) -> Result<(), OcpError> {
    check_len(what, k, lo, len)?;
    check_len(what, k, hi, len)?;
    for i in 0..len {
        let (l, h) = (lo[i], hi[i]);
        if l.is_nan() || h.is_nan() || l == f64::INFINITY || h == f64::NEG_INFINITY || l > h {
            return Err(OcpError::Data(alloc::format!(
                "stage {k}: {what}[{i}] bounds [{l}, {h}] must satisfy lower <= upper (no NaN)"
            )));
        }
    }
    Ok(())
}

impl OcpQp {
    /// A QP of the given dimensions with zero data, no bounds and `x0 = 0`.
    pub fn new(dims: OcpDims) -> Result<Self, OcpError> {
        dims.validate()?;
        let stages = (0..=dims.n)
            .map(|k| Stage::zeros(dims.nx, dims.nu_at(k), dims.ng[k], k == dims.n))
            .collect();
        Ok(Self {
            x0: DVector::zeros(dims.nx),
            stages,
            dims,
        })
    }

    /// Checks every shape, that data are finite, bounds ordered, Hessians symmetric and soft
    /// penalties non-negative.
    pub fn validate(&self) -> Result<(), OcpError> {
        let d = &self.dims;
        d.validate()?;
        if self.stages.len() != d.n + 1 {
            return Err(OcpError::Dimension(alloc::format!(
                "{} stages, expected N + 1 = {}",
                self.stages.len(),
                d.n + 1
            )));
        }
        check_len("x0", 0, &self.x0, d.nx)?;
        if self.x0.iter().any(|v| !v.is_finite()) {
            return Err(OcpError::Data("x0 has a non-finite entry".into()));
        }
        for (k, st) in self.stages.iter().enumerate() {
            let (nx, nu, ng) = (d.nx, d.nu_at(k), d.ng[k]);
            if k < d.n {
                check_shape("A", k, &st.a, nx, nx)?;
                check_shape("B", k, &st.b, nx, nu)?;
                check_len("c", k, &st.c, nx)?;
            }
            check_shape("Q", k, &st.q_mat, nx, nx)?;
            check_shape("S", k, &st.s_mat, nu, nx)?;
            check_shape("R", k, &st.r_mat, nu, nu)?;
            check_shape("C", k, &st.cg, ng, nx)?;
            check_shape("D", k, &st.dg, ng, nu)?;
            check_len("q", k, &st.q, nx)?;
            check_len("r", k, &st.r, nu)?;
            for v in [&st.c, &st.q, &st.r] {
                if v.iter().any(|x| !x.is_finite()) {
                    return Err(OcpError::Data(alloc::format!(
                        "stage {k}: a vector (c, q or r) has a non-finite entry"
                    )));
                }
            }
            check_bounds("u", k, &st.lbu, &st.ubu, nu)?;
            check_bounds("x", k, &st.lbx, &st.ubx, nx)?;
            check_bounds("g", k, &st.lg, &st.ug, ng)?;
            for (what, m) in [("Q", &st.q_mat), ("R", &st.r_mat)] {
                let scale = m.amax().max(1.0);
                if (m - m.transpose()).amax() > 1e-12 * scale {
                    return Err(OcpError::Data(alloc::format!(
                        "stage {k}: {what} is not symmetric"
                    )));
                }
            }
            if st.soft.len() != nx {
                return Err(OcpError::Dimension(alloc::format!(
                    "stage {k}: soft has {} entries, expected {nx}",
                    st.soft.len()
                )));
            }
            for (i, p) in st.soft.iter().enumerate() {
                if let Some(p) = p {
                    if !(p.l1.is_finite()
                        && p.l2.is_finite()
                        && p.l1 >= 0.0
                        && p.l2 >= 0.0
                        && p.l1 + p.l2 > 0.0)
                    {
                        return Err(OcpError::Data(alloc::format!(
                            "stage {k}: soft penalty of x[{i}] must be finite, >= 0 and not both zero"
                        )));
                    }
                }
            }
        }
        Ok(())
    }

    /// Whether every matrix and vector has the shape of `dims` (no data checked): the cheap
    /// test a solver runs before reading the stages by index.
    pub(crate) fn shapes_match(&self) -> bool {
        let d = &self.dims;
        self.stages.len() == d.n + 1
            && self.x0.len() == d.nx
            && self.stages.iter().enumerate().all(|(k, st)| {
                let (nx, nu, ng) = (d.nx, d.nu_at(k), d.ng[k]);
                let dynamics = k == d.n
                    || (st.a.shape() == (nx, nx) && st.b.shape() == (nx, nu) && st.c.len() == nx);
                dynamics
                    && st.q_mat.shape() == (nx, nx)
                    && st.s_mat.shape() == (nu, nx)
                    && st.r_mat.shape() == (nu, nu)
                    && st.cg.shape() == (ng, nx)
                    && st.dg.shape() == (ng, nu)
                    && [st.q.len(), st.lbx.len(), st.ubx.len(), st.soft.len()] == [nx; 4]
                    && [st.r.len(), st.lbu.len(), st.ubu.len()] == [nu; 3]
                    && [st.lg.len(), st.ug.len()] == [ng; 2]
            })
    }

    /// Overwrites this QP's data with `other`'s in place, without allocating (dimensions must
    /// be equal): how a caller that owns one QP updates it from another.
    pub fn copy_from(&mut self, other: &OcpQp) -> Result<(), OcpError> {
        if self.dims != other.dims || self.stages.len() != other.stages.len() {
            return Err(OcpError::DimsMismatch);
        }
        self.x0.copy_from(&other.x0);
        for (d, s) in self.stages.iter_mut().zip(&other.stages) {
            for (dm, sm) in [
                (&mut d.a, &s.a),
                (&mut d.b, &s.b),
                (&mut d.q_mat, &s.q_mat),
                (&mut d.s_mat, &s.s_mat),
                (&mut d.r_mat, &s.r_mat),
                (&mut d.cg, &s.cg),
                (&mut d.dg, &s.dg),
            ] {
                if dm.shape() != sm.shape() {
                    return Err(OcpError::DimsMismatch);
                }
                dm.copy_from(sm);
            }
            for (dv, sv) in [
                (&mut d.c, &s.c),
                (&mut d.q, &s.q),
                (&mut d.r, &s.r),
                (&mut d.lbu, &s.lbu),
                (&mut d.ubu, &s.ubu),
                (&mut d.lbx, &s.lbx),
                (&mut d.ubx, &s.ubx),
                (&mut d.lg, &s.lg),
                (&mut d.ug, &s.ug),
            ] {
                if dv.len() != sv.len() {
                    return Err(OcpError::DimsMismatch);
                }
                dv.copy_from(sv);
            }
            if d.soft.len() != s.soft.len() {
                return Err(OcpError::DimsMismatch);
            }
            d.soft.copy_from_slice(&s.soft);
        }
        Ok(())
    }

    /// The objective at a trajectory (`x`: N + 1 states, `u`: N inputs), including the soft
    /// penalties of any bound violation. Allocates nothing.
    pub fn objective(&self, x: &[DVector<f64>], u: &[DVector<f64>]) -> f64 {
        // 1/2 v'M w + m'v with M, m of matching shapes, without temporaries.
        fn quad(m: &DMatrix<f64>, v: &DVector<f64>, w: &DVector<f64>) -> f64 {
            let mut s = 0.0;
            for j in 0..m.ncols() {
                let col: f64 = (0..m.nrows()).map(|i| v[i] * m[(i, j)]).sum();
                s += col * w[j];
            }
            s
        }
        let mut j = 0.0;
        for (k, st) in self.stages.iter().enumerate() {
            let xk = &x[k];
            j += 0.5 * quad(&st.q_mat, xk, xk) + st.q.dot(xk);
            if k < self.dims.n {
                let uk = &u[k];
                j += quad(&st.s_mat, uk, xk) + 0.5 * quad(&st.r_mat, uk, uk) + st.r.dot(uk);
            }
            if k > 0 {
                for (i, p) in st.soft.iter().enumerate() {
                    if let Some(p) = p {
                        for viol in [st.lbx[i] - xk[i], xk[i] - st.ubx[i]] {
                            if viol > 0.0 {
                                j += p.l1 * viol + 0.5 * p.l2 * viol * viol;
                            }
                        }
                    }
                }
            }
        }
        j
    }
}
