//! The forearm + TAWE workspace, torque maps and limits.

use exo_models::workspace::scan;
use exo_models::{Bounds, TaweModel, TaweParams, WristModel, WristStateLimits, WristTorqueLimits};
use multibody::{ModelError, Plant};
use nalgebra::{Vector2, Vector4};

#[test]
fn projection_succeeds_over_the_paper_limits_away_from_singularities() {
    let m = TaweModel::new(&TaweParams::simulation()).unwrap();
    let lim = WristStateLimits::paper();
    let report = scan(&m, lim.rud, lim.fe, 15).unwrap();
    assert_eq!(
        report.reachable(),
        report.points.len(),
        "unreachable points inside the paper's limits"
    );
    let worst = report.worst().unwrap();
    println!(
        "tawe workspace (paper limits): min sigma(J_d) = {:?} at RUD {:.2}, FE {:.2}",
        worst.sigma_min, worst.rud, worst.fe
    );
    assert!(worst.sigma_min.unwrap() > 1e-3);
}

#[test]
fn consistent_pose_at_the_origin_is_the_projected_one() {
    // tawe-model.md §8.4: q = 0 violates the loop closure by ~1e-5; the consistent pose has
    // SP = 0 and w = (2.4479e-5, -4.6811e-5, -2.5665e-5, 4.3808e-5, -3.8878e-5, 3.2130e-6).
    let m = TaweModel::new(&TaweParams::simulation()).unwrap();
    let (mut q, mut qd) = ([0.0; 9], [0.0; 9]);
    m.full_state(&Vector4::zeros(), &mut q, &mut qd).unwrap();
    let w = [
        2.4479e-5, -4.6811e-5, -2.5665e-5, 4.3808e-5, -3.8878e-5, 3.2130e-6,
    ];
    assert!(q[2].abs() < 1e-12);
    for k in 0..6 {
        assert!(
            (q[3 + k] - w[k]).abs() < 1e-9,
            "w{}: {} vs {}",
            k + 1,
            q[3 + k],
            w[k]
        );
    }
    let r = m
        .constrained()
        .residual(&nalgebra::SVector::<f64, 9>::from(q));
    assert!(r.amax() < 1e-13);
}

#[test]
fn torque_maps_match_the_specification_and_invert() {
    // tawe-model.md §13: B_tawe(0) = [[0.47879, 0.31018], [-0.22641, 0.66985]].
    let m = TaweModel::new(&TaweParams::simulation()).unwrap();
    let x = Vector4::zeros();
    let ev = m
        .evaluate(&x, &Vector2::zeros(), &Vector2::zeros())
        .unwrap();
    let b = [[0.47879, 0.31018], [-0.22641, 0.66985]];
    for i in 0..2 {
        for j in 0..2 {
            assert!((ev.b[(i, j)] - b[i][j]).abs() < 1e-5);
        }
    }
    assert!(
        (ev.mass[(0, 0)] - 7.1640e-3).abs() < 1e-7 && (ev.mass[(1, 1)] - 6.3992e-3).abs() < 1e-7
    );
    let tau = Vector2::new(1.5, -2.0);
    let u = m.input_for_wrist_torque(&x, &tau).unwrap();
    assert!((m.wrist_torque(&x, &u).unwrap() - tau).amax() < 1e-12);
    let c = m
        .wrist_torque_constraint(&x, &WristTorqueLimits::paper())
        .unwrap();
    assert!(c.satisfied(&u, 1e-12));
    assert!(!c.satisfied(&(u * 10.0), 0.0));
    assert!(matches!(
        m.input_for_wrist_torque(&x, &Vector2::new(f64::NAN, 0.0)),
        Err(ModelError::NonFinite { .. })
    ));
}

#[test]
fn the_controller_parameter_set_builds_a_tawe_model() {
    // tawe-model.md §13: with ppValCtrlNoWKI M_red(0) = [[5.548e-4, 2.26e-5], [2.26e-5, 7.712e-4]]
    // and the gravity bias (0.02230, 0.07468) N m.
    let m = TaweModel::new(&TaweParams::controller()).unwrap();
    let ev = m
        .evaluate(&Vector4::zeros(), &Vector2::zeros(), &Vector2::zeros())
        .unwrap();
    assert!((ev.mass[(0, 0)] - 5.548e-4).abs() < 1e-7 && (ev.mass[(1, 1)] - 7.712e-4).abs() < 1e-7);
    assert!((ev.bias[0] - 0.02230).abs() < 1e-5 && (ev.bias[1] - 0.07468).abs() < 1e-5);
    let bad = scan(&m, Bounds::new(0.0, 1.0), Bounds::new(0.0, 1.0), 1);
    assert!(bad.is_err());
}

#[test]
fn equilibrium_and_modes_match_the_specification() {
    // tawe-model.md §13: linearised at the origin (not an equilibrium) the eigenvalues are
    // -0.78, -0.14, -17.5, -25.7 1/s; the zero-input equilibrium is RUD = -0.6764,
    // FE = -1.3360 rad with eigenvalues -46.6, -17.1, -5.43, -1.44 1/s.
    let m = TaweModel::new(&TaweParams::simulation()).unwrap();
    let z = Vector2::zeros();
    let ev0 = exo_models::info_eigenvalues(&m.linearize(&Vector4::zeros(), &z, &z).unwrap());
    for (got, want) in ev0.iter().zip([-25.7, -17.5, -0.78, -0.14]) {
        assert!(
            (got.re - want).abs() < 0.05 && got.im.abs() < 1e-9,
            "{got} vs {want}"
        );
    }
    let eq = exo_models::equilibrium(&m, Vector2::zeros(), &z, &z).unwrap();
    assert!(
        (eq.q[0] + 0.6764).abs() < 1e-4 && (eq.q[1] + 1.3360).abs() < 1e-4,
        "{:?}",
        eq.q
    );
    for (got, want) in eq.eigenvalues.iter().zip([-46.6, -17.1, -5.43, -1.44]) {
        assert!(
            (got.re - want).abs() < 0.05 && got.im.abs() < 1e-9,
            "{got} vs {want}"
        );
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 12, rng_seed: proptest::test_runner::RngSeed::Fixed(20261213), failure_persistence: None, ..Default::default() })]

    #[test]
    fn tawe_linearization_matches_central_differences(
        x in proptest::array::uniform4(-0.6f64..0.4),
        u in proptest::array::uniform2(-1.0f64..1.0),
    ) {
        let m = TaweModel::new(&TaweParams::simulation()).unwrap();
        let (x, u, h) = (Vector4::from(x), Vector2::from(u), Vector2::new(0.1, -0.05));
        let lin = m.linearize(&x, &u, &h).unwrap();
        // Central differences, step 1e-5: truncation ~1e-10, and the Newton projection's
        // round-off (residual 1e-13) stays below 1e-7 of the slopes.
        let eps = 1e-5;
        for c in 0..4 {
            let mut d = Vector4::zeros();
            d[c] = eps;
            let fd = (m.dynamics(&(x + d), &u, &h).unwrap() - m.dynamics(&(x - d), &u, &h).unwrap()) / (2.0 * eps);
            let err = (lin.a.column(c) - fd).amax() / fd.amax().max(1.0);
            proptest::prop_assert!(err < 1e-5, "column {} error {:e}", c, err);
        }
        let (mut q, mut qd) = ([0.0; 9], [0.0; 9]);
        m.full_state(&x, &mut q, &mut qd).unwrap();
        let r = m.constrained().residual(&nalgebra::SVector::<f64, 9>::from(q));
        proptest::prop_assert!(r.amax() < 1e-12);
    }
}
