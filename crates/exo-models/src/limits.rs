//! The paper's state and torque limits, in wrist space and in actuator space.
//!
//! Sign convention (configurable by constructing the structs directly): positive FE is
//! **extension** (it lifts the hand; gravity drives FE negative, i.e. into flexion, for the
//! palm-down forearm of the model) and positive RUD is **radial** deviation (the paper's RUD
//! range [-0.79, 0.44] rad is asymmetric like the anatomical ulnar 45 deg / radial 25 deg range).
//! The model specification leaves the anatomical meaning of the signs open (tawe-model.md §2),
//! so this is an assumption, stated here once.

use multibody::ModelError;
use nalgebra::{Matrix2, Vector2};

/// A closed interval `[min, max]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower end.
    pub min: f64,
    /// Upper end.
    pub max: f64,
}

impl Bounds {
    /// `[min, max]`.
    pub const fn new(min: f64, max: f64) -> Self {
        Self { min, max }
    }

    /// `[-v, v]`.
    pub const fn symmetric(v: f64) -> Self {
        Self { min: -v, max: v }
    }

    /// `true` if `min <= v <= max`.
    pub fn contains(&self, v: f64) -> bool {
        self.min <= v && v <= self.max
    }

    /// `v` moved into the interval (NaN maps to the end nearest zero, or 0 if inside).
    pub fn clamp(&self, v: f64) -> f64 {
        if v.is_nan() {
            0.0f64.clamp(self.min, self.max)
        } else {
            v.clamp(self.min, self.max)
        }
    }

    fn validate(&self, name: &'static str) -> Result<(), ModelError> {
        if self.min.is_finite() && self.max.is_finite() && self.min < self.max {
            Ok(())
        } else {
            Err(ModelError::InvalidParameter {
                name,
                value: if self.min.is_finite() {
                    self.max
                } else {
                    self.min
                },
                allowed: "finite bounds with min < max",
            })
        }
    }
}

/// Torque limits in wrist space [N m]: on the RUD and FE torques the device applies to the hand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristTorqueLimits {
    /// RUD torque: ulnar (negative) to radial (positive).
    pub rud: Bounds,
    /// FE torque: flexion (negative) to extension (positive).
    pub fe: Bounds,
}

impl WristTorqueLimits {
    /// The paper's limits: flexion 12, extension 7, radial 11, ulnar 9.5 N m.
    pub const fn paper() -> Self {
        Self {
            rud: Bounds::new(-9.5, 11.0),
            fe: Bounds::new(-12.0, 7.0),
        }
    }

    /// Checks that both intervals are finite and non-empty.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.rud.validate("wrist torque limit RUD")?;
        self.fe.validate("wrist torque limit FE")
    }

    /// Lower and upper ends as vectors `[RUD, FE]`.
    pub fn vectors(&self) -> (Vector2<f64>, Vector2<f64>) {
        (
            Vector2::new(self.rud.min, self.fe.min),
            Vector2::new(self.rud.max, self.fe.max),
        )
    }

    /// `true` if the wrist torque `tau = [RUD, FE]` is inside the limits.
    pub fn contains(&self, tau: &Vector2<f64>) -> bool {
        self.rud.contains(tau[0]) && self.fe.contains(tau[1])
    }
}

impl Default for WristTorqueLimits {
    fn default() -> Self {
        Self::paper()
    }
}

/// Torque limits in actuator space [N m], on the device inputs (for TAWE: `u21`, `u22`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorLimits {
    /// Bounds on each of the two inputs.
    pub u: [Bounds; 2],
}

impl ActuatorLimits {
    /// Checks that both intervals are finite and non-empty.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.u[0].validate("actuator limit 1")?;
        self.u[1].validate("actuator limit 2")
    }

    /// Clamps `u` into the limits, input by input (the last line of defence before the device).
    pub fn clamp(&self, u: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(self.u[0].clamp(u[0]), self.u[1].clamp(u[1]))
    }
}

/// The paper's state limits: FE in [-1.31, 1.31] rad, RUD in [-0.79, 0.44] rad, both rates in
/// [-3 pi / 2, 3 pi / 2] rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristStateLimits {
    /// RUD angle \[rad\].
    pub rud: Bounds,
    /// FE angle \[rad\].
    pub fe: Bounds,
    /// Angular rate of each axis [rad/s].
    pub rate: Bounds,
}

impl WristStateLimits {
    /// The paper's limits.
    pub const fn paper() -> Self {
        Self {
            rud: Bounds::new(-0.79, 0.44),
            fe: Bounds::new(-1.31, 1.31),
            rate: Bounds::symmetric(1.5 * core::f64::consts::PI),
        }
    }
}

impl Default for WristStateLimits {
    fn default() -> Self {
        Self::paper()
    }
}

/// Wrist torque limits expressed on the device inputs at one state: `lower <= C u <= upper`
/// with `C = B(q)` (the general-constraint rows an MPC adds to its QP).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristTorqueConstraint {
    /// Rows `C = B(q)` (N m per N m).
    pub c: Matrix2<f64>,
    /// Lower ends [N m].
    pub lower: Vector2<f64>,
    /// Upper ends [N m].
    pub upper: Vector2<f64>,
}

impl WristTorqueConstraint {
    /// `true` if `u` satisfies the constraint (to `tol` N m).
    pub fn satisfied(&self, u: &Vector2<f64>, tol: f64) -> bool {
        let tau = self.c * u;
        (0..2).all(|i| tau[i] >= self.lower[i] - tol && tau[i] <= self.upper[i] + tol)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_limits_and_validation() {
        let w = WristTorqueLimits::paper();
        assert!(w.validate().is_ok());
        assert!(w.contains(&Vector2::new(10.9, -11.9)));
        assert!(!w.contains(&Vector2::new(0.0, 7.1)));
        let bad = WristTorqueLimits {
            rud: Bounds::new(1.0, -1.0),
            ..w
        };
        assert!(bad.validate().is_err());
        let a = ActuatorLimits {
            u: [Bounds::symmetric(2.0), Bounds::new(-1.0, 3.0)],
        };
        assert!(a.validate().is_ok());
        assert_eq!(
            a.clamp(&Vector2::new(5.0, f64::NAN)),
            Vector2::new(2.0, 0.0)
        );
        assert!(ActuatorLimits {
            u: [Bounds::new(f64::NAN, 1.0), Bounds::symmetric(1.0)]
        }
        .validate()
        .is_err());
        let s = WristStateLimits::paper();
        assert!(s.fe.contains(1.31) && !s.rud.contains(0.45));
    }
}
