//! Cross-checks of the tree algorithms: Jacobian-form mass matrix and bias forces against
//! recursive Newton-Euler, energy conservation, dual-number derivatives against central
//! differences.

use approx::assert_relative_eq;
use multibody::num_dual::{Derivative, DualSVec64, DualVec};
use multibody::{ypr, Axis, Joint, Tree, TreeBuilder, WORLD};
use nalgebra::{Const, Matrix3, SMatrix, SVector, Vector3, U1};
use proptest::prelude::*;

/// A spatial 4-joint arm with joints about x, y, z, x, fixed rotations, offsets and damping,
/// and bodies with full inertia tensors (one on a fixed child frame).
fn arm() -> Tree<4, 6> {
    let mut b = TreeBuilder::new();
    let j = |axis, c, off| Some(Joint::new(axis, c, off));
    let f1 = b
        .frame(
            "j1",
            WORLD,
            [0.1, 0.0, 0.2],
            ypr([0.1, -0.2, 0.3]),
            j(Axis::X, 0, 0.05),
        )
        .unwrap();
    let f2 = b
        .frame(
            "j2",
            f1,
            [0.0, 0.3, 0.0],
            ypr([0.0, 0.4, 0.0]),
            j(Axis::Y, 1, -0.1),
        )
        .unwrap();
    let f3 = b
        .frame(
            "j3",
            f2,
            [0.05, 0.25, -0.02],
            Matrix3::identity(),
            j(Axis::Z, 2, 0.0),
        )
        .unwrap();
    let f4 = b
        .frame(
            "j4",
            f3,
            [0.0, 0.2, 0.01],
            ypr([0.3, 0.0, -0.2]),
            j(Axis::X, 3, 0.2),
        )
        .unwrap();
    let c3 = b
        .frame("c3", f3, [0.02, 0.1, 0.0], Matrix3::identity(), None)
        .unwrap();
    let inertia = |a: f64, b_: f64, c: f64, d: f64| Matrix3::new(a, d, 0.0, d, b_, -d, 0.0, -d, c);
    b.body("b1", f1, 1.2, inertia(0.01, 0.02, 0.015, 0.001), 9.81)
        .unwrap();
    b.body("b2", f2, 0.8, inertia(0.008, 0.004, 0.009, -0.0005), 9.81)
        .unwrap();
    b.body("b3", c3, 0.5, inertia(0.002, 0.003, 0.001, 0.0002), 9.81)
        .unwrap();
    b.body("b4", f4, 0.3, inertia(0.001, 0.0012, 0.0009, 0.0001), 9.81)
        .unwrap();
    b.damping(0, 0.1).damping(2, 0.05);
    b.build().unwrap()
}

fn vec4(v: &[f64]) -> SVector<f64, 4> {
    SVector::<f64, 4>::from_column_slice(v)
}

proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(20261213), failure_persistence: None, ..Default::default() })]

    #[test]
    fn mass_matrix_and_bias_match_inverse_dynamics(
        q in proptest::collection::vec(-2.0f64..2.0, 4),
        qd in proptest::collection::vec(-3.0f64..3.0, 4),
    ) {
        let tree = arm();
        let (q, qd) = (vec4(&q), vec4(&qd));
        let zero = SVector::<f64, 4>::zeros();
        let kin = tree.kinematics(&q, &qd);
        let terms = tree.dynamics_terms(&kin, &qd);
        // bias = -(Q_I + Q_F) = ID(q, qd, 0)
        let id0 = tree.inverse_dynamics(&q, &qd, &zero);
        assert_relative_eq!(id0, -terms.applied(), epsilon = 1e-12, max_relative = 1e-10);
        // M e_j = ID(q, qd, e_j) - ID(q, qd, 0)
        for j in 0..4 {
            let mut e = zero;
            e[j] = 1.0;
            let col = tree.inverse_dynamics(&q, &qd, &e) - id0;
            assert_relative_eq!(col, terms.mass.column(j).into_owned(), epsilon = 1e-12, max_relative = 1e-10);
        }
        // M symmetric positive definite.
        assert_relative_eq!(terms.mass, terms.mass.transpose(), epsilon = 1e-14);
        prop_assert!(terms.mass.symmetric_eigenvalues().min() > 0.0);
    }

    #[test]
    fn dual_number_derivatives_match_central_differences(
        q in proptest::collection::vec(-2.0f64..2.0, 4),
        qd in proptest::collection::vec(-3.0f64..3.0, 4),
        dir in proptest::collection::vec(-1.0f64..1.0, 4),
    ) {
        let tree = arm();
        let (q, qd, dir) = (vec4(&q), vec4(&qd), vec4(&dir));
        // d/ds of the bias force along q + s dir, by a dual number and by central differences.
        type D = DualSVec64<1>;
        let qs = SVector::<D, 4>::from_fn(|i, _| DualVec::new(q[i], Derivative::some(SMatrix::<f64, 1, 1>::new(dir[i]))));
        let qds = qd.map(D::from);
        let kin = tree.kinematics(&qs, &qds);
        let bias = tree.dynamics_terms(&kin, &qds).applied();
        let exact = bias.map(|v| v.eps.unwrap_generic(Const::<1>, U1)[0]);
        let h = 1e-6;
        let at = |s: f64| {
            let qq = q + dir * s;
            tree.dynamics_terms(&tree.kinematics(&qq, &qd), &qd).applied()
        };
        let fd = (at(h) - at(-h)) / (2.0 * h);
        assert_relative_eq!(exact, fd, epsilon = 1e-7, max_relative = 1e-6);
    }
}

/// Undamped planar double pendulum (links 1 m and 0.5 m along the body y axis, joints about x).
fn double_pendulum() -> Tree<2, 5> {
    let mut b = TreeBuilder::new();
    let j = |c| Some(Joint::new(Axis::X, c, 0.0));
    let l1 = b
        .frame("l1", WORLD, [0.0; 3], Matrix3::identity(), j(0))
        .unwrap();
    let c1 = b
        .frame("c1", l1, [0.0, 0.5, 0.0], Matrix3::identity(), None)
        .unwrap();
    let l2 = b
        .frame("l2", l1, [0.0, 1.0, 0.0], Matrix3::identity(), j(1))
        .unwrap();
    let c2 = b
        .frame("c2", l2, [0.0, 0.25, 0.0], Matrix3::identity(), None)
        .unwrap();
    let rod = |m: f64, l: f64| {
        Matrix3::from_diagonal(&Vector3::new(m * l * l / 12.0, 1e-6, m * l * l / 12.0))
    };
    b.body("rod1", c1, 1.0, rod(1.0, 1.0), 9.81).unwrap();
    b.body("rod2", c2, 0.5, rod(0.5, 0.5), 9.81).unwrap();
    b.build().unwrap()
}

fn energy(tree: &Tree<2, 5>, x: &SVector<f64, 4>) -> f64 {
    let q = x.fixed_rows::<2>(0).into_owned();
    let qd = x.fixed_rows::<2>(2).into_owned();
    let kin = tree.kinematics(&q, &qd);
    let m = tree.dynamics_terms(&kin, &qd).mass;
    let potential: f64 = tree
        .bodies()
        .iter()
        .map(|b| b.mass * b.gravity * kin.frame(b.frame).origin.z)
        .sum();
    0.5 * (qd.transpose() * m * qd)[0] + potential
}

fn rhs(tree: &Tree<2, 5>, x: &SVector<f64, 4>) -> SVector<f64, 4> {
    let q = x.fixed_rows::<2>(0).into_owned();
    let qd = x.fixed_rows::<2>(2).into_owned();
    let t = tree.dynamics_terms(&tree.kinematics(&q, &qd), &qd);
    let qdd = t.mass.cholesky().unwrap().solve(&t.applied());
    SVector::<f64, 4>::new(qd[0], qd[1], qdd[0], qdd[1])
}

#[test]
fn undamped_double_pendulum_conserves_energy_under_rk4() {
    // Released from a large angle; 10 s with RK4 at 1 kHz. Bound: |dE| < 1e-7 of the energy
    // scale (the swing converts ~10 J between kinetic and potential energy).
    let tree = double_pendulum();
    let mut x = SVector::<f64, 4>::new(1.2, -0.6, 0.0, 0.0);
    let e0 = energy(&tree, &x);
    let dt = 1e-3;
    let mut worst = 0.0f64;
    let mut max_kinetic = 0.0f64;
    for _ in 0..10_000 {
        let k1 = rhs(&tree, &x);
        let k2 = rhs(&tree, &(x + k1 * (dt / 2.0)));
        let k3 = rhs(&tree, &(x + k2 * (dt / 2.0)));
        let k4 = rhs(&tree, &(x + k3 * dt));
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
        worst = worst.max((energy(&tree, &x) - e0).abs());
        max_kinetic = max_kinetic.max(x[2].abs());
    }
    println!("double pendulum: max |E - E0| = {worst:e} J over 10 s");
    assert!(max_kinetic > 1.0, "the pendulum must actually swing");
    assert!(worst < 1e-6, "energy drift {worst:e} J");
}

proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 32, rng_seed: proptest::test_runner::RngSeed::Fixed(20261213), failure_persistence: None, ..Default::default() })]

    #[test]
    fn projected_dynamics_equals_projecting_the_full_terms(
        q in proptest::collection::vec(-2.0f64..2.0, 4),
        qd in proptest::collection::vec(-3.0f64..3.0, 4),
        t in proptest::collection::vec(-1.0f64..1.0, 8),
        tdot in proptest::collection::vec(-2.0f64..2.0, 4),
    ) {
        let tree = arm();
        let (q, qd, tdot) = (vec4(&q), vec4(&qd), vec4(&tdot));
        let t_map = SMatrix::<f64, 4, 2>::from_column_slice(&t);
        let kin = tree.kinematics(&q, &qd);
        let terms = tree.dynamics_terms(&kin, &qd);
        let (m_red, bias) = tree.projected_dynamics(&kin, &t_map, &tdot, &qd);
        assert_relative_eq!(m_red, t_map.transpose() * terms.mass * t_map, epsilon = 1e-12, max_relative = 1e-10);
        let expected = t_map.transpose() * (terms.mass * tdot - terms.applied());
        assert_relative_eq!(bias, expected, epsilon = 1e-12, max_relative = 1e-10);
    }
}
