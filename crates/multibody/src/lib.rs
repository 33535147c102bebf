//! # multibody
//!
//! A small rigid-body dynamics engine for wrist and exoskeleton models: kinematic trees of fixed
//! transforms and revolute joints, bodies with mass and inertia, gravity, viscous joint damping,
//! torque inputs, holonomic constraints and coordinate partitioning into a reduced model
//! `M_red(q) qdd_i + bias(q, qd_i) = B(q) u + B_h(q) h`.
//!
//! Written by hand because the models need what general crates do not combine: closed chains
//! reduced by coordinate partitioning, the authors' frame conventions, and algorithms generic
//! over the scalar so that [`num_dual`] gives exact Jacobians. Follows the Model/Data split:
//! [`Tree`] is immutable, [`Kinematics`] is fixed-size scratch, and evaluating a model
//! allocates nothing.
//!
//! | symbol (tawe-model.md) | identifier |
//! |---|---|
//! | `M`, `Q_I`, `Q_F` | [`DynamicsTerms`] `mass`, `inertial`, `gravity + damping` |
//! | `J_u` columns | [`Tree::input_column`] |
//! | `r`, `J`, `dJ/dt qd` | [`ConstraintEval`] |
//! | `T`, `dT/dt qd_i`, `M_red`, `bias`, `B`, `B_h` | [`ReducedDynamics`] |
//!
//! `num-dual` needs `std`, so this crate is `std`-only (a deviation from DESIGN.md's `no_std`
//! wish, recorded in ARCHITECTURE.md).

mod constraint;
mod dynamics;
mod error;
mod kinematics;
mod linalg;
mod partition;
mod plant;
pub mod quaternion;
mod rnea;
mod rotation;
mod scalar;
mod tree;

pub use constraint::{ConstraintEval, Constraints};
pub use dynamics::DynamicsTerms;
pub use error::ModelError;
pub use kinematics::{FrameState, Kinematics};
pub use linalg::SmallLu;
pub use partition::{ProjectionSettings, ReducedDynamics, ReducedModel};
pub use plant::{check_finite, ControlAffine, Linearization, Plant, WristTerms, NU, NX};
pub use rotation::{elementary, skew, ypr, Axis};
pub use scalar::{cst, is_finite, re, Scalar};
pub use tree::{Body, Frame, Joint, TorqueInput, Tree, TreeBuilder, MAX_FRAMES, WORLD};

pub use num_dual;
