//! Model summaries: static equilibrium and linearised modes of any [`Plant`].

use multibody::{Linearization, ModelError, Plant, NU, NX};
use nalgebra::{Complex, SVector, Vector2};

/// A static equilibrium under constant torques and its linearisation.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// Independent coordinates `[RUD, FE]` \[rad\].
    pub q: Vector2<f64>,
    /// Linearisation at the equilibrium.
    pub linearization: Linearization,
    /// Eigenvalues of the linearised ODE `A` [1/s].
    pub eigenvalues: Vec<Complex<f64>>,
}

/// Eigenvalues of `A` of a linearisation [1/s], sorted by real part.
pub fn eigenvalues(lin: &Linearization) -> Vec<Complex<f64>> {
    let mut ev: Vec<Complex<f64>> = lin.a.complex_eigenvalues().iter().copied().collect();
    ev.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    ev
}

/// The rest pose under constant device torque `u` and human torque `h` [N m], by Newton on
/// `qdd(q, 0) = 0` from `start` (independent coordinates \[rad\]).
pub fn equilibrium<P: Plant>(
    plant: &P,
    start: Vector2<f64>,
    u: &SVector<f64, NU>,
    h: &SVector<f64, NU>,
) -> Result<Equilibrium, ModelError> {
    let mut q = start;
    for _ in 0..50 {
        let x = SVector::<f64, NX>::new(q[0], q[1], 0.0, 0.0);
        let lin = plant.linearize(&x, u, h)?;
        let qdd = Vector2::new(lin.f[2], lin.f[3]);
        if qdd.amax() < 1e-11 {
            let eigenvalues = eigenvalues(&lin);
            return Ok(Equilibrium {
                q,
                linearization: lin,
                eigenvalues,
            });
        }
        let jac = lin.a.fixed_view::<2, 2>(2, 0).into_owned();
        let step = jac.lu().solve(&qdd).ok_or(ModelError::SingularMassMatrix)?;
        // Damped step: at most 0.3 rad per iteration keeps Newton inside the workspace.
        let scale = (0.3 / step.amax()).min(1.0);
        q -= step * scale;
    }
    Err(ModelError::NotConverged {
        what: "equilibrium search",
        iterations: 50,
    })
}
