//! The forearm model as a `Plant`: exact linearisation, equilibrium, bad input.

use approx::assert_relative_eq;
use exo_models::{equilibrium, ForearmModel, TaweParams};
use multibody::{ModelError, Plant};
use nalgebra::{Vector2, Vector4};
use proptest::prelude::*;

fn model() -> ForearmModel {
    ForearmModel::new(&TaweParams::simulation()).unwrap()
}

proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 24, rng_seed: proptest::test_runner::RngSeed::Fixed(20261213), failure_persistence: None, ..Default::default() })]

    #[test]
    fn linearization_matches_central_differences(
        x in proptest::array::uniform4(-0.8f64..0.8),
        u in proptest::array::uniform2(-2.0f64..2.0),
        h in proptest::array::uniform2(-0.5f64..0.5),
    ) {
        let m = model();
        let (x, u, h) = (Vector4::from(x), Vector2::from(u), Vector2::from(h));
        let lin = m.linearize(&x, &u, &h).unwrap();
        let f0 = m.dynamics(&x, &u, &h).unwrap();
        assert_relative_eq!(lin.f, f0, epsilon = 1e-9);
        let eps = 1e-6;
        for c in 0..4 {
            let mut d = Vector4::zeros();
            d[c] = eps;
            let fd = (m.dynamics(&(x + d), &u, &h).unwrap() - m.dynamics(&(x - d), &u, &h).unwrap()) / (2.0 * eps);
            assert_relative_eq!(lin.a.column(c).into_owned(), fd, epsilon = 1e-6, max_relative = 1e-6);
        }
        for c in 0..2 {
            let mut d = Vector2::zeros();
            d[c] = eps;
            let fu = (m.dynamics(&x, &(u + d), &h).unwrap() - m.dynamics(&x, &(u - d), &h).unwrap()) / (2.0 * eps);
            let fh = (m.dynamics(&x, &u, &(h + d)).unwrap() - m.dynamics(&x, &u, &(h - d)).unwrap()) / (2.0 * eps);
            assert_relative_eq!(lin.b.column(c).into_owned(), fu, epsilon = 1e-6, max_relative = 1e-6);
            assert_relative_eq!(lin.e.column(c).into_owned(), fh, epsilon = 1e-6, max_relative = 1e-6);
        }
        // The wrist top rows are the kinematic identity q' = qd.
        prop_assert_eq!(lin.a[(0, 2)], 1.0);
        prop_assert_eq!(lin.a[(1, 3)], 1.0);
    }
}

#[test]
fn equilibrium_and_modes_match_the_specification() {
    // tawe-model.md §13: RUD = -0.7547, FE = -1.2616, SP = -0.2481 rad; damped modes
    // -42.4, -1.61 and -7.96 +- 4.67i 1/s.
    let m = model();
    let eq = equilibrium(&m, Vector2::zeros(), &Vector2::zeros(), &Vector2::zeros()).unwrap();
    assert_relative_eq!(eq.q[0], -0.7547, epsilon = 1e-4);
    assert_relative_eq!(eq.q[1], -1.2616, epsilon = 1e-4);
    let (mut q, mut qd) = ([0.0; 3], [0.0; 3]);
    m.full_state(&Vector4::new(eq.q[0], eq.q[1], 0.0, 0.0), &mut q, &mut qd)
        .unwrap();
    assert_relative_eq!(q[2], -0.2481, epsilon = 1e-4);
    let ev = &eq.eigenvalues;
    assert_relative_eq!(ev[0].re, -42.4, epsilon = 0.05);
    assert_relative_eq!(ev[1].re, -7.96, epsilon = 0.01);
    assert_relative_eq!(ev[1].im.abs(), 4.67, epsilon = 0.01);
    assert_relative_eq!(ev[3].re, -1.61, epsilon = 0.01);
}

#[test]
fn non_finite_input_is_an_error_not_a_panic() {
    let m = model();
    let z = Vector2::zeros();
    let bad = Vector4::new(f64::NAN, 0.0, 0.0, 0.0);
    assert_eq!(
        m.dynamics(&bad, &z, &z),
        Err(ModelError::NonFinite { what: "state" })
    );
    let inf = Vector2::new(f64::INFINITY, 0.0);
    assert!(matches!(
        m.dynamics(&Vector4::zeros(), &inf, &z),
        Err(ModelError::NonFinite { .. })
    ));
    assert!(matches!(
        m.linearize(&bad, &z, &z),
        Err(ModelError::NonFinite { .. })
    ));
}

#[test]
fn a_massless_hand_is_rejected_for_the_forearm_only_model() {
    let err = ForearmModel::new(&TaweParams::controller()).unwrap_err();
    assert!(matches!(
        err,
        ModelError::InvalidParameter {
            name: "hand.mass",
            ..
        }
    ));
    let mut p = TaweParams::simulation();
    p.b_h = f64::NAN;
    assert!(matches!(
        ForearmModel::new(&p),
        Err(ModelError::InvalidParameter { name: "b_h", .. })
    ));
}
