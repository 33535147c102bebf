//! The plant's departures from the nominal model (`[plant]`): checked like the other keys and
//! applied to the plant's parameter set only (the controllers keep the nominal one).

use super::{range, PlantSpec, ScenarioError};
use exo_models::TaweParams;
use nalgebra::Vector3;

impl PlantSpec {
    /// Checks every scale against its range (see the fields); `source` names the scenario.
    pub fn validate(&self, source: &str) -> Result<(), ScenarioError> {
        range(source, "plant.mass_scale", self.mass_scale, 0.1, 5.0)?;
        range(source, "plant.inertia_scale", self.inertia_scale, 0.1, 5.0)?;
        range(source, "plant.com_scale", self.com_scale, 0.1, 3.0)?;
        range(source, "plant.damping_scale", self.damping_scale, 0.0, 10.0)?;
        range(source, "plant.sp_coupling", self.sp_coupling, 0.1, 3.0)
    }

    /// The plant's parameters: `nominal` with the hand's mass, inertia and centre of mass, the
    /// wrist damping and the SP coupling scaled. The centre of mass moves along the line from
    /// the wrist joint (the origin of ArmDevFlexFrame, where the wrist axes meet) through it;
    /// the frame the exoskeleton attaches to stays where it is.
    pub fn apply(&self, nominal: &TaweParams) -> TaweParams {
        let mut p = *nominal;
        p.hand.mass *= self.mass_scale;
        for v in &mut p.hand.inertia_per_mass {
            *v *= self.inertia_scale;
        }
        // The COM is given in ArmIMU2AdjustFrame, which sits at `l12` in ArmDevFlexFrame,
        // rotated by `rho_imu2`.
        let rotation = multibody::ypr(p.rho_imu2);
        let l12 = Vector3::from(p.l12);
        let from_joint = l12 + rotation * Vector3::from(p.hand.com);
        let com = rotation.transpose() * (from_joint * self.com_scale - l12);
        p.hand.com = [com[0], com[1], com[2]];
        p.b_h *= self.damping_scale;
        p.sp_coupling *= self.sp_coupling;
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_the_nominal_plant_and_scales_act_on_their_parameter_only() {
        let nominal = TaweParams::simulation();
        let p = PlantSpec::default().apply(&nominal);
        assert_eq!(p.hand.mass, nominal.hand.mass);
        assert_eq!(p.hand.inertia_per_mass, nominal.hand.inertia_per_mass);
        assert_eq!((p.b_h, p.sp_coupling), (nominal.b_h, nominal.sp_coupling));
        for a in 0..3 {
            assert!((p.hand.com[a] - nominal.hand.com[a]).abs() < 1e-15);
        }
        let spec = PlantSpec {
            mass_scale: 1.2,
            inertia_scale: 0.8,
            com_scale: 1.3,
            damping_scale: 2.0,
            sp_coupling: 0.7,
        };
        let p = spec.apply(&nominal);
        assert!((p.hand.mass - 1.2 * nominal.hand.mass).abs() < 1e-15);
        assert!((p.hand.inertia()[(0, 0)] - 0.96 * nominal.hand.inertia()[(0, 0)]).abs() < 1e-12);
        assert!((p.b_h - 0.2).abs() < 1e-15 && (p.sp_coupling - 0.7).abs() < 1e-15);
        assert_eq!((p.b_e, p.links), (nominal.b_e, nominal.links));
        // The COM's distance from the wrist joint grows by com_scale, its direction stays.
        let r = multibody::ypr(nominal.rho_imu2);
        let at = |q: &TaweParams| Vector3::from(q.l12) + r * Vector3::from(q.hand.com);
        let (before, after) = (at(&nominal), at(&p));
        assert!((after - before * 1.3).norm() < 1e-15, "{before} {after}");
    }

    #[test]
    fn out_of_range_scales_are_errors_naming_the_key() {
        for (spec, key) in [
            (
                PlantSpec {
                    inertia_scale: 0.0,
                    ..PlantSpec::default()
                },
                "plant.inertia_scale",
            ),
            (
                PlantSpec {
                    com_scale: 3.5,
                    ..PlantSpec::default()
                },
                "plant.com_scale",
            ),
            (
                PlantSpec {
                    damping_scale: -1.0,
                    ..PlantSpec::default()
                },
                "plant.damping_scale",
            ),
            (
                PlantSpec {
                    sp_coupling: f64::NAN,
                    ..PlantSpec::default()
                },
                "plant.sp_coupling",
            ),
            (
                PlantSpec {
                    mass_scale: 6.0,
                    ..PlantSpec::default()
                },
                "plant.mass_scale",
            ),
        ] {
            let e = spec.validate("f").unwrap_err().0;
            assert!(e.contains(key) && e.contains("allowed range"), "{e}");
        }
        assert!(PlantSpec::default().validate("f").is_ok());
    }
}
