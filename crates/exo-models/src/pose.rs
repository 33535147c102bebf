//! The world positions of a model's frames at a state, for drawings and reports.

use crate::reduced_wrist::ReducedWrist;
use multibody::{Constraints, ModelError, NX};
use nalgebra::{SVector, Vector3};

/// One frame of a pose.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseFrame {
    /// Frame name (the authors' names, tawe-model.md §4).
    pub name: String,
    /// Index of the parent frame.
    pub parent: usize,
    /// World position of the origin \[m\].
    pub position: Vector3<f64>,
    /// Name of the body whose centre of mass this frame is, if any.
    pub body: Option<String>,
    /// `true` for position-only marker frames.
    pub marker: bool,
}

impl<C, const NQ: usize, const NF: usize, const NC: usize> ReducedWrist<C, NQ, NF, NC>
where
    C: Constraints<NQ, NF, NC>,
{
    /// Frames of the model at the projected configuration of state `x` (WORLD first).
    pub fn pose(&self, x: &SVector<f64, NX>) -> Result<Vec<PoseFrame>, ModelError> {
        let q = self.reduced(x)?.q;
        let kin = self.tree().positions(&q);
        Ok(self
            .tree()
            .frames()
            .iter()
            .enumerate()
            .map(|(k, f)| PoseFrame {
                name: f.name.clone(),
                parent: f.parent,
                position: kin.frame(k).origin,
                body: self
                    .tree()
                    .bodies()
                    .iter()
                    .find(|b| b.frame == k)
                    .map(|b| b.name.clone()),
                marker: f.marker,
            })
            .collect())
    }
}
