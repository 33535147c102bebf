//! Model summaries: static equilibrium and linearised modes of any [`Plant`], and the summary
//! of a wrist model ([`ModelInfo`], what `tremor-mpc model info` prints).

use crate::evaluation::{Evaluation, WristModel};
use crate::limits::{WristStateLimits, WristTorqueLimits};
use crate::params::TaweParams;
use crate::reduced_wrist::ReducedWrist;
use multibody::{Constraints, Linearization, ModelError, Plant, NU, NX};
use nalgebra::{Complex, SVector, Vector2, Vector4};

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

/// A summary of a wrist model: parameters, the reduced quantities and modes at the origin and
/// at the zero-input equilibrium, the paper's limits and the input that holds the origin.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelInfo {
    /// Short model name, e.g. `forearm`.
    pub name: String,
    /// Names of the full coordinates, in order.
    pub coordinates: &'static [&'static str],
    /// Names of the two device inputs.
    pub inputs: [&'static str; 2],
    /// Number of holonomic constraints.
    pub constraints: usize,
    /// The parameters the model was built from.
    pub params: TaweParams,
    /// Total body mass in the model \[kg\].
    pub total_mass: f64,
    /// The model at the origin (RUD, FE) = (0, 0), at rest, with no input.
    pub origin: Evaluation,
    /// Eigenvalues of the linearisation at the origin [1/s], sorted by real part.
    pub origin_eigenvalues: Vec<Complex<f64>>,
    /// The static equilibrium with zero input (found by Newton from the origin) and the model
    /// there, or why the search failed.
    pub equilibrium: Result<(Equilibrium, Evaluation), ModelError>,
    /// The paper's state limits.
    pub state_limits: WristStateLimits,
    /// The paper's wrist-torque limits.
    pub torque_limits: WristTorqueLimits,
    /// The device input \[N m\] that holds the origin against gravity.
    pub hold_input: Vector2<f64>,
}

impl<C, const NQ: usize, const NF: usize, const NC: usize> ReducedWrist<C, NQ, NF, NC>
where
    C: Constraints<NQ, NF, NC>,
{
    /// The model's summary ([`ModelInfo`]).
    pub fn info(&self) -> Result<ModelInfo, ModelError> {
        let zero = Vector2::zeros();
        let origin = WristModel::evaluate(self, &Vector4::zeros(), &zero, &zero)?;
        let origin_eigenvalues = eigenvalues(&self.linearize(&Vector4::zeros(), &zero, &zero)?);
        let equilibrium = equilibrium(self, Vector2::zeros(), &zero, &zero).and_then(|eq| {
            let x = Vector4::new(eq.q[0], eq.q[1], 0.0, 0.0);
            let at = WristModel::evaluate(self, &x, &zero, &zero)?;
            Ok((eq, at))
        });
        let hold_input = self.input_for_wrist_torque(&Vector4::zeros(), &origin.bias)?;
        Ok(ModelInfo {
            name: Plant::name(self).to_string(),
            coordinates: self.coordinate_names(),
            inputs: self.input_names(),
            constraints: NC,
            params: *self.params(),
            total_mass: self.tree().total_mass(),
            origin,
            origin_eigenvalues,
            equilibrium,
            state_limits: WristStateLimits::paper(),
            torque_limits: WristTorqueLimits::paper(),
            hold_input,
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::{ForearmModel, TaweModel, TaweParams, WristModel};
    use nalgebra::{Vector2, Vector4};

    #[test]
    fn the_hold_input_balances_gravity_and_the_equilibrium_is_at_rest() {
        let model = TaweModel::new(&TaweParams::simulation()).unwrap();
        let info = model.info().unwrap();
        assert_eq!((info.name.as_str(), info.constraints), ("tawe", 7));
        let zero = Vector2::zeros();
        let held = model
            .evaluate(&Vector4::zeros(), &info.hold_input, &zero)
            .unwrap();
        assert!(held.qdd.amax() < 1e-9, "{}", held.qdd);
        let (eq, at) = info.equilibrium.unwrap();
        assert!(at.qdd.amax() < 1e-8 && eq.q.amax() > 0.1);
        assert!(eq.eigenvalues.iter().all(|e| e.re < 0.0));
        assert_eq!(at.q[0], eq.q[0]);
    }

    #[test]
    fn a_failed_equilibrium_search_is_part_of_the_summary() {
        let model = TaweModel::new(&TaweParams::controller()).unwrap();
        let info = model.info().unwrap();
        assert!(info.equilibrium.is_err());
        let forearm = ForearmModel::new(&TaweParams::simulation()).unwrap();
        assert!(forearm.info().unwrap().equilibrium.is_ok());
    }
}
