//! Coordinate partitioning on a closed chain with a kinematic loop-closure constraint: a planar
//! four-bar linkage (crank, coupler, rocker; joints about x, motion in the y-z plane).

use approx::assert_relative_eq;
use multibody::{
    Axis, ConstraintEval, Constraints, Joint, Kinematics, ModelError, ProjectionSettings,
    ReducedModel, Scalar, TorqueInput, Tree, TreeBuilder, WORLD,
};
use nalgebra::{Matrix3, SMatrix, SVector, Vector1, Vector2, Vector3};

/// The rocker's tip (frame `tip`) must sit on the ground pivot `ground` (y, z) \[m\].
#[derive(Debug, Clone, Copy)]
struct LoopClosure {
    tip: usize,
    ground: [f64; 2],
}

impl Constraints<3, 5, 2> for LoopClosure {
    fn evaluate<T: Scalar>(
        &self,
        tree: &Tree<3, 5>,
        kin: &Kinematics<T, 5>,
        _q: &SVector<T, 3>,
    ) -> ConstraintEval<T, 3, 2> {
        let p = kin.frame(self.tip).origin;
        let (jv, _) = tree.frame_jacobians(kin, self.tip);
        ConstraintEval {
            residual: Vector2::new(
                p.y - multibody::cst::<T>(self.ground[0]),
                p.z - multibody::cst::<T>(self.ground[1]),
            ),
            jacobian: SMatrix::<T, 2, 3>::from_fn(|r, c| jv[(r + 1, c)]),
        }
    }

    fn velocity_product<T: Scalar>(
        &self,
        _tree: &Tree<3, 5>,
        kin: &Kinematics<T, 5>,
        _q: &SVector<T, 3>,
        _qd: &SVector<T, 3>,
    ) -> SVector<T, 2> {
        let a = kin.frame(self.tip).acc_bias;
        Vector2::new(a.y, a.z)
    }
}

fn four_bar_at(damping: f64, ground: [f64; 2]) -> ReducedModel<LoopClosure, 3, 5, 1, 2> {
    let mut b = TreeBuilder::new();
    let j = |c| Some(Joint::new(Axis::X, c, 0.0));
    let id = Matrix3::identity();
    let crank = b.frame("crank", WORLD, [0.0; 3], id, j(0)).unwrap();
    let coupler = b
        .frame("coupler", crank, [0.0, 0.3, 0.0], id, j(1))
        .unwrap();
    let rocker = b
        .frame("rocker", coupler, [0.0, 0.7, 0.0], id, j(2))
        .unwrap();
    let tip = b.frame("tip", rocker, [0.0, 0.5, 0.0], id, None).unwrap();
    let rod = |m: f64| Matrix3::from_diagonal(&Vector3::new(m * 0.01, m * 0.001, m * 0.01));
    b.body("crank", crank, 0.5, rod(0.5), 9.81).unwrap();
    b.body("coupler", coupler, 1.0, rod(1.0), 9.81).unwrap();
    b.body("rocker", rocker, 0.8, rod(0.8), 9.81).unwrap();
    for c in 0..3 {
        b.damping(c, damping);
    }
    b.torque(TorqueInput {
        name: "motor".into(),
        axis_frame: crank,
        axis: Axis::X,
        on_frame: crank,
        reaction_frame: None,
    })
    .unwrap();
    let tree = b.build().unwrap();
    // A consistent-ish starting guess for the dependent angles (coupler, rocker).
    ReducedModel::new(
        tree,
        LoopClosure { tip, ground },
        [0],
        [0],
        Vector2::new(-0.9, -1.6),
        ProjectionSettings::default(),
    )
    .unwrap()
}

fn four_bar(damping: f64) -> ReducedModel<LoopClosure, 3, 5, 1, 2> {
    four_bar_at(damping, [0.8, 0.1])
}

fn energy(m: &ReducedModel<LoopClosure, 3, 5, 1, 2>, q: f64, qd: f64) -> f64 {
    let rd = m.reduced(&Vector1::new(q), &Vector1::new(qd)).unwrap();
    let kin = m.tree().positions(&rd.q);
    let potential: f64 = m
        .tree()
        .bodies()
        .iter()
        .map(|b| b.mass * b.gravity * kin.frame(b.frame).origin.z)
        .sum();
    0.5 * rd.mass[(0, 0)] * qd * qd + potential
}

fn accel(m: &ReducedModel<LoopClosure, 3, 5, 1, 2>, x: &Vector2<f64>) -> Vector2<f64> {
    let rd = m.reduced(&Vector1::new(x[0]), &Vector1::new(x[1])).unwrap();
    let qdd = rd
        .acceleration(&Vector1::zeros(), &Vector1::zeros())
        .unwrap();
    Vector2::new(x[1], qdd[0])
}

#[test]
fn undamped_four_bar_keeps_its_loop_closed_and_conserves_energy() {
    let m = four_bar(0.0);
    let mut x = Vector2::new(1.0, 0.0);
    let e0 = energy(&m, x[0], x[1]);
    let dt = 1e-3;
    let (mut worst_e, mut worst_r, mut moved) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..3000 {
        let k1 = accel(&m, &x);
        let k2 = accel(&m, &(x + k1 * (dt / 2.0)));
        let k3 = accel(&m, &(x + k2 * (dt / 2.0)));
        let k4 = accel(&m, &(x + k3 * dt));
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
        worst_e = worst_e.max((energy(&m, x[0], x[1]) - e0).abs());
        let q = m.project(&Vector1::new(x[0])).unwrap();
        worst_r = worst_r.max(m.residual(&q).amax());
        moved = moved.max((x[0] - 1.0).abs());
    }
    println!("four-bar: |dE| <= {worst_e:e} J, |r| <= {worst_r:e} m over 3 s");
    assert!(moved > 0.3, "the linkage must move");
    assert!(worst_r < 1e-12);
    assert!(worst_e < 1e-7, "energy drift {worst_e:e}");
}

#[test]
fn reduced_acceleration_keeps_the_constraint_acceleration_zero() {
    // r'' = J qdd + dJ/dt qd = 0 with qdd = T qdd_i + dT/dt qd_i.
    let m = four_bar(0.1);
    let rd = m.reduced(&Vector1::new(0.7), &Vector1::new(2.0)).unwrap();
    let qdd_i = rd
        .acceleration(&Vector1::new(0.4), &Vector1::zeros())
        .unwrap();
    let qdd = rd.velocity_map * qdd_i + rd.tdot_qd;
    let mut kin = m.tree().kinematics(&rd.q, &rd.qd);
    let e = m.constraints().evaluate(m.tree(), &kin, &rd.q);
    m.tree().velocities(&mut kin, &rd.qd);
    let jdot = m
        .constraints()
        .velocity_product(m.tree(), &kin, &rd.q, &rd.qd);
    assert_relative_eq!(e.jacobian * qdd + jdot, Vector2::zeros(), epsilon = 1e-10);
    assert_relative_eq!(e.jacobian * rd.qd, Vector2::zeros(), epsilon = 1e-12);
}

#[test]
fn unreachable_configurations_are_typed_errors() {
    // With the pivot 1.4 m away, the crank pointing away from it leaves 1.7 m to bridge with a
    // coupler and rocker of 1.2 m together: no closed configuration exists.
    let m = four_bar_at(0.0, [1.4, 0.0]);
    let err = m.project(&Vector1::new(3.0)).unwrap_err();
    assert!(
        matches!(
            err,
            ModelError::ProjectionDiverged { .. } | ModelError::SingularConstraintJacobian
        ),
        "{err:?}"
    );
    assert!(matches!(
        m.project(&Vector1::new(f64::NAN)),
        Err(ModelError::NonFinite { .. })
    ));
    // Wrong partition sizes are rejected at construction.
    let tree = four_bar(0.0).tree().clone();
    let bad = ReducedModel::<LoopClosure, 3, 5, 1, 2>::new(
        tree,
        LoopClosure {
            tip: 4,
            ground: [0.8, 0.1],
        },
        [3],
        [0],
        Vector2::zeros(),
        ProjectionSettings::default(),
    );
    assert!(matches!(bad, Err(ModelError::InvalidModel(_))));
}
