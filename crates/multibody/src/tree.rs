//! The immutable description of a kinematic tree: frames, revolute joints, bodies, damping and
//! torque inputs (Pinocchio's "Model" of the Model/Data split; the scratch is
//! [`Kinematics`](crate::Kinematics)).
//!
//! Conventions of tawe-model.md §1: every frame C has a parent P and
//! `p_P = t + R0 Rj(theta) p_C`, with `t` \[m\] the fixed position of C's origin in P, `R0` a fixed
//! rotation and `Rj` the joint's elementary rotation about C's own x, y or z axis,
//! `theta = q_i + theta0` \[rad\]. Frame 0 is the inertial frame WORLD; gravity points along
//! `-z_world`.

use crate::error::ModelError;
use crate::rotation::Axis;
use nalgebra::{Matrix3, Vector3};

/// Maximum number of frames of a tree (ancestor sets are 32-bit masks).
pub const MAX_FRAMES: usize = 32;

/// Index of the inertial frame.
pub const WORLD: usize = 0;

/// A revolute joint at a frame's origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joint {
    /// Rotation axis, in the frame's own coordinates.
    pub axis: Axis,
    /// Index of the generalized coordinate that drives the joint.
    pub coordinate: usize,
    /// Constant offset theta0 \[rad\] added to the coordinate.
    pub offset: f64,
}

impl Joint {
    /// A joint about `axis` driven by coordinate `coordinate`, with offset `offset` \[rad\].
    pub fn new(axis: Axis, coordinate: usize, offset: f64) -> Self {
        Self {
            axis,
            coordinate,
            offset,
        }
    }
}

/// One frame of the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Name (for reports and drawings).
    pub name: String,
    /// Parent frame index (`WORLD` for the root's children; the root is its own parent).
    pub parent: usize,
    /// Position `t` of the origin in the parent frame \[m\].
    pub translation: Vector3<f64>,
    /// Fixed rotation `R0` relative to the parent.
    pub rotation: Matrix3<f64>,
    /// The joint at this frame's origin, if any.
    pub joint: Option<Joint>,
    /// A position-only marker (a point of interest with no body, input or constraint on it):
    /// [`Tree::velocities`](crate::Tree::velocities) skips it and leaves its velocities zero.
    pub marker: bool,
}

/// A rigid body whose centre of mass is the origin of `frame` and whose inertia is given about
/// the centre of mass in that frame's axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Name.
    pub name: String,
    /// Index of the COM frame.
    pub frame: usize,
    /// Mass \[kg\].
    pub mass: f64,
    /// Inertia tensor about the COM, in the axes of `frame` [kg m^2].
    pub inertia: Matrix3<f64>,
    /// Gravitational acceleration acting on this body along `-z_world` [m/s^2] (0 for none).
    pub gravity: f64,
}

/// A torque input: `tau * axis` (the `axis` of frame `axis_frame`, in world coordinates)
/// acting on the body rigidly attached to `on_frame`, with the reaction on `reaction_frame`
/// (or on the fixed world). Its generalized-force column is
/// `(J_w(on) - J_w(reaction))^T axis_world` (tawe-model.md §7.3).
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueInput {
    /// Name, e.g. `u_RUD`.
    pub name: String,
    /// Frame whose axis gives the torque direction.
    pub axis_frame: usize,
    /// Which axis of `axis_frame`.
    pub axis: Axis,
    /// Frame of the body the torque acts on.
    pub on_frame: usize,
    /// Frame of the body taking the reaction (`None`: the fixed world).
    pub reaction_frame: Option<usize>,
}

/// A kinematic tree with `NQ` generalized coordinates and `NF` frames (WORLD included),
/// immutable after [`TreeBuilder::build`]. `NF` sizes the fixed scratch
/// [`Kinematics`](crate::Kinematics), so that evaluating a model allocates nothing.
#[derive(Debug, Clone)]
pub struct Tree<const NQ: usize, const NF: usize> {
    pub(crate) frames: Vec<Frame>,
    pub(crate) bodies: Vec<Body>,
    pub(crate) inputs: Vec<TorqueInput>,
    pub(crate) damping: [f64; NQ],
    /// Per frame: bit mask of the jointed frames on the path from WORLD to it (itself included).
    pub(crate) ancestors: Vec<u32>,
    /// Per frame: (rotation is the identity, translation is zero), to skip products.
    pub(crate) plain: Vec<(bool, bool)>,
}

impl<const NQ: usize, const NF: usize> Tree<NQ, NF> {
    /// The frames, in topological order (a parent precedes its children).
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// The bodies.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// The torque inputs, in the order of the columns of the input matrix.
    pub fn inputs(&self) -> &[TorqueInput] {
        &self.inputs
    }

    /// Viscous damping per coordinate [N m s/rad].
    pub fn damping(&self) -> &[f64; NQ] {
        &self.damping
    }

    /// Index of the frame called `name`.
    pub fn frame_index(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// Total mass of all bodies \[kg\].
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }
}

/// Builds a [`Tree`], validating it as it grows.
#[derive(Debug, Clone)]
pub struct TreeBuilder {
    frames: Vec<Frame>,
    bodies: Vec<Body>,
    inputs: Vec<TorqueInput>,
    damping: Vec<(usize, f64)>,
}

impl Default for TreeBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl TreeBuilder {
    /// A tree holding only the inertial frame `WORLD` (index 0).
    pub fn new() -> Self {
        Self {
            frames: vec![Frame {
                name: "WORLD".into(),
                parent: WORLD,
                translation: Vector3::zeros(),
                rotation: Matrix3::identity(),
                joint: None,
                marker: false,
            }],
            bodies: Vec::new(),
            inputs: Vec::new(),
            damping: Vec::new(),
        }
    }

    fn check_frame(&self, index: usize, what: &str) -> Result<(), ModelError> {
        if index < self.frames.len() {
            Ok(())
        } else {
            Err(ModelError::InvalidModel(format!(
                "{what} refers to frame {index}, but only {} frames exist",
                self.frames.len()
            )))
        }
    }

    /// Like `check_frame`, and the frame must not be a marker (markers have no velocities).
    fn check_dynamic(&self, index: usize, what: &str) -> Result<(), ModelError> {
        self.check_frame(index, what)?;
        if self.frames[index].marker {
            return Err(ModelError::InvalidModel(format!(
                "{what} refers to marker frame `{}`, which carries positions only",
                self.frames[index].name
            )));
        }
        Ok(())
    }

    /// Adds a frame and returns its index.
    pub fn frame(
        &mut self,
        name: &str,
        parent: usize,
        translation: [f64; 3],
        rotation: Matrix3<f64>,
        joint: Option<Joint>,
    ) -> Result<usize, ModelError> {
        self.check_dynamic(parent, &format!("frame `{name}`"))?;
        if self.frames.len() >= MAX_FRAMES {
            return Err(ModelError::InvalidModel(format!(
                "more than {MAX_FRAMES} frames (adding `{name}`)"
            )));
        }
        let finite = translation
            .iter()
            .chain(rotation.iter())
            .all(|v| v.is_finite())
            && joint.is_none_or(|j| j.offset.is_finite());
        let orthonormal = (rotation.transpose() * rotation - Matrix3::identity()).amax() < 1e-9
            && rotation.determinant() > 0.0;
        if !finite || !orthonormal {
            return Err(ModelError::InvalidModel(format!(
                "frame `{name}`: the transform must be finite and the rotation proper orthonormal"
            )));
        }
        self.frames.push(Frame {
            name: name.into(),
            parent,
            translation: Vector3::from(translation),
            rotation,
            joint,
            marker: false,
        });
        Ok(self.frames.len() - 1)
    }

    /// Adds a position-only marker frame (see [`Frame::marker`]) and returns its index.
    pub fn marker(
        &mut self,
        name: &str,
        parent: usize,
        translation: [f64; 3],
    ) -> Result<usize, ModelError> {
        self.check_dynamic(parent, &format!("marker `{name}`"))?;
        let k = self.frame(name, parent, translation, Matrix3::identity(), None)?;
        self.frames[k].marker = true;
        Ok(k)
    }

    /// Adds a body at the origin of `frame` (its COM frame).
    pub fn body(
        &mut self,
        name: &str,
        frame: usize,
        mass: f64,
        inertia: Matrix3<f64>,
        gravity: f64,
    ) -> Result<(), ModelError> {
        self.check_dynamic(frame, &format!("body `{name}`"))?;
        let finite =
            mass.is_finite() && gravity.is_finite() && inertia.iter().all(|v| v.is_finite());
        let symmetric = (inertia - inertia.transpose()).amax() <= 1e-15 * inertia.amax().max(1.0);
        let psd = inertia.symmetric_eigenvalues().min() >= -1e-12 * inertia.amax().max(1e-30);
        if !finite || mass < 0.0 || !symmetric || !psd {
            return Err(ModelError::InvalidModel(format!(
                "body `{name}`: mass must be >= 0 and the inertia tensor finite, symmetric and \
                 positive semi-definite"
            )));
        }
        self.bodies.push(Body {
            name: name.into(),
            frame,
            mass,
            inertia,
            gravity,
        });
        Ok(())
    }

    /// Adds a torque input (a column of the input matrix) and returns its index.
    pub fn torque(&mut self, input: TorqueInput) -> Result<usize, ModelError> {
        let what = format!("torque `{}`", input.name);
        self.check_dynamic(input.axis_frame, &what)?;
        self.check_dynamic(input.on_frame, &what)?;
        if let Some(r) = input.reaction_frame {
            self.check_dynamic(r, &what)?;
        }
        self.inputs.push(input);
        Ok(self.inputs.len() - 1)
    }

    /// Sets the viscous damping of coordinate `coordinate` [N m s/rad].
    pub fn damping(&mut self, coordinate: usize, b: f64) -> &mut Self {
        self.damping.push((coordinate, b));
        self
    }

    /// Checks that the tree has `NF` frames and that every coordinate `0..NQ` drives exactly
    /// one joint, and returns the tree.
    pub fn build<const NQ: usize, const NF: usize>(self) -> Result<Tree<NQ, NF>, ModelError> {
        if self.frames.len() != NF {
            return Err(ModelError::InvalidModel(format!(
                "the tree has {} frames but was built as Tree<_, {NF}>",
                self.frames.len()
            )));
        }
        let mut driven = [0usize; NQ];
        for f in &self.frames {
            if let Some(j) = f.joint {
                if j.coordinate >= NQ {
                    return Err(ModelError::InvalidModel(format!(
                        "frame `{}`: coordinate {} out of range 0..{NQ}",
                        f.name, j.coordinate
                    )));
                }
                driven[j.coordinate] += 1;
            }
        }
        if let Some(i) = driven.iter().position(|&n| n != 1) {
            return Err(ModelError::InvalidModel(format!(
                "coordinate {i} drives {} joints (exactly one expected)",
                driven[i]
            )));
        }
        let mut damping = [0.0; NQ];
        for (i, b) in self.damping {
            if i >= NQ || !b.is_finite() || b < 0.0 {
                return Err(ModelError::InvalidModel(format!(
                    "damping of coordinate {i} = {b}: coordinate must be < {NQ}, b finite and >= 0"
                )));
            }
            damping[i] = b;
        }
        let mut ancestors = vec![0u32; self.frames.len()];
        for (k, f) in self.frames.iter().enumerate().skip(1) {
            let own = if f.joint.is_some() { 1u32 << k } else { 0 };
            ancestors[k] = ancestors[f.parent] | own;
        }
        let plain = self
            .frames
            .iter()
            .map(|f| {
                (
                    f.rotation == Matrix3::identity(),
                    f.translation == Vector3::zeros(),
                )
            })
            .collect();
        Ok(Tree {
            plain,
            frames: self.frames,
            bodies: self.bodies,
            inputs: self.inputs,
            damping,
            ancestors,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint(c: usize) -> Option<Joint> {
        Some(Joint::new(Axis::Z, c, 0.0))
    }

    #[test]
    fn builder_rejects_inconsistent_trees() {
        let mut b = TreeBuilder::new();
        assert!(b
            .frame("bad", 5, [0.0; 3], Matrix3::identity(), None)
            .is_err());
        let skewed = Matrix3::new(1.0, 0.1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(b.frame("skewed", WORLD, [0.0; 3], skewed, None).is_err());
        let f = b
            .frame("a", WORLD, [0.0; 3], Matrix3::identity(), joint(0))
            .unwrap();
        let m = b.marker("tip", f, [0.1, 0.0, 0.0]).unwrap();
        assert!(b.marker("tip2", m, [0.1, 0.0, 0.0]).is_err());
        assert!(b
            .body("on_marker", m, 1.0, Matrix3::identity(), 9.81)
            .is_err());
        assert!(b
            .body("negative", f, -1.0, Matrix3::identity(), 9.81)
            .is_err());
        let not_psd = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
        assert!(b.body("not_psd", f, 1.0, not_psd, 9.81).is_err());
        // Wrong frame count, and a coordinate without a joint.
        assert!(b.clone().build::<1, 2>().is_err());
        assert!(b.clone().build::<2, 3>().is_err());
        assert!(b.build::<1, 3>().is_ok());
    }
}
