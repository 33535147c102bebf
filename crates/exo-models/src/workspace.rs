//! Workspace check: over which (RUD, FE) range the dependent coordinates can be projected, and
//! how close the closed chain comes to a singular configuration there.
//!
//! Each grid point is projected by Newton (warm-started from its neighbour along the scan, as a
//! simulation would), and the conditioning of the dependent-coordinate constraint Jacobian
//! `J_d` is measured by its smallest singular value (an offline analysis: it uses nalgebra's
//! dynamic SVD and allocates).

use crate::limits::Bounds;
use crate::reduced_wrist::ReducedWrist;
use multibody::{Constraints, ModelError};
use nalgebra::{DMatrix, Vector2};

/// One grid point of a workspace scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkspacePoint {
    /// RUD \[rad\].
    pub rud: f64,
    /// FE \[rad\].
    pub fe: f64,
    /// Smallest singular value of `J_d` at the projected pose (`None`: projection failed).
    pub sigma_min: Option<f64>,
    /// Condition number of `J_d` (`None`: projection failed).
    pub condition: Option<f64>,
}

/// The result of a scan.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspaceReport {
    /// All grid points, RUD-major.
    pub points: Vec<WorkspacePoint>,
}

impl WorkspaceReport {
    /// Number of points whose projection succeeded.
    pub fn reachable(&self) -> usize {
        self.points.iter().filter(|p| p.sigma_min.is_some()).count()
    }

    /// The reachable point with the smallest `sigma_min` (closest to singular).
    pub fn worst(&self) -> Option<&WorkspacePoint> {
        self.points
            .iter()
            .filter(|p| p.sigma_min.is_some())
            .min_by(|a, b| {
                a.sigma_min
                    .partial_cmp(&b.sigma_min)
                    .unwrap_or(core::cmp::Ordering::Equal)
            })
    }
}

/// Scans an `n x n` grid of (RUD, FE) over `rud` x `fe` \[rad\].
pub fn scan<C, const NQ: usize, const NF: usize, const NC: usize>(
    model: &ReducedWrist<C, NQ, NF, NC>,
    rud: Bounds,
    fe: Bounds,
    n: usize,
) -> Result<WorkspaceReport, ModelError>
where
    C: Constraints<NQ, NF, NC>,
{
    if !(2..=1000).contains(&n) {
        return Err(ModelError::InvalidParameter {
            name: "grid",
            value: n as f64,
            allowed: "2..=1000 points per axis",
        });
    }
    let at = |b: Bounds, k: usize| b.min + (b.max - b.min) * k as f64 / (n - 1) as f64;
    let mut points = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            // Serpentine order keeps consecutive points neighbours (warm start).
            let jj = if i % 2 == 0 { j } else { n - 1 - j };
            let (r, f) = (at(rud, i), at(fe, jj));
            let mut p = WorkspacePoint {
                rud: r,
                fe: f,
                sigma_min: None,
                condition: None,
            };
            if crate::chain::check_wrist_range(r, f).is_ok() {
                if let Ok(q) = model.constrained().project(&Vector2::new(r, f)) {
                    let j = model.constrained().constraint_eval(&q).jacobian;
                    let jd = DMatrix::from_fn(NC, NC, |a, b| j[(a, 2 + b)]);
                    let sv = jd.singular_values();
                    let (lo, hi) = (sv.min(), sv.max());
                    p.sigma_min = Some(lo);
                    p.condition = Some(if lo > 0.0 { hi / lo } else { f64::INFINITY });
                }
            }
            points.push(p);
        }
    }
    Ok(WorkspaceReport { points })
}
