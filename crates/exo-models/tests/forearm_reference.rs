//! The forearm-only model against the authors' published model and the exact reduced reference.

mod common;

use approx::assert_relative_eq;
use common::{rk4, Table};
use exo_models::{ForearmModel, TaweParams};
use multibody::Plant;
use nalgebra::{Vector2, Vector4};

fn model() -> ForearmModel {
    ForearmModel::new(&TaweParams::simulation()).unwrap()
}

/// Simulates the free fall from rest at q = 0 and returns the states at every 2 ms sample.
fn free_fall(m: &ForearmModel, steps: usize) -> Vec<Vector4<f64>> {
    let mut x = Vector4::zeros();
    let zero = Vector2::zeros();
    let mut out = vec![x];
    for _ in 0..steps {
        x = rk4(m, &x, &zero, &zero, 1.0 / 500.0);
        out.push(x);
    }
    out
}

#[test]
fn acceleration_at_rest_matches_the_authors() {
    // First row of forearm_free_response.csv: the authors' q'' at q = 0, qd = 0 (q = 0 is
    // exactly consistent for this model, and the doubled dJ/dt qd term vanishes at rest).
    let t = Table::load("forearm_free_response.csv");
    let f = model()
        .dynamics(
            &Vector4::<f64>::zeros(),
            &Vector2::zeros(),
            &Vector2::zeros(),
        )
        .unwrap();
    assert_relative_eq!(f[2], t.col("qdd_rud")[0], max_relative = 1e-9);
    assert_relative_eq!(f[3], t.col("qdd_fe")[0], max_relative = 1e-9);
}

#[test]
fn reduced_quantities_at_the_origin_match_the_specification() {
    // tawe-model.md §13 (printed to 4 significant digits).
    let rd = model().reduced(&Vector4::<f64>::zeros()).unwrap();
    let m_ref = [[6.609e-3, 9.09e-5], [9.09e-5, 5.628e-3]];
    for i in 0..2 {
        for j in 0..2 {
            assert_relative_eq!(rd.mass[(i, j)], m_ref[i][j], max_relative = 1e-3);
        }
    }
    assert_relative_eq!(rd.bias[0], 0.14904, max_relative = 1e-4);
    assert_relative_eq!(rd.bias[1], 0.49498, max_relative = 1e-4);
    // B = B_h = T^T J_u[:, RUD/FE] = identity at the origin (sin SP = 0, T = [I; 0]).
    assert_relative_eq!(rd.b, nalgebra::Matrix2::identity(), epsilon = 1e-15);
    assert_relative_eq!(rd.b_h, rd.b, epsilon = 0.0);
}

#[test]
fn free_fall_matches_the_exact_reduced_reference_to_1e_9_rad() {
    let t = Table::load("forearm_free_response_reduced_exact_numpy.csv");
    let m = model();
    let run = free_fall(&m, t.rows - 1);
    let (mut worst_q, mut worst_qd) = (0.0f64, 0.0f64);
    let mut q = [0.0; 3];
    let mut qd = [0.0; 3];
    for (k, x) in run.iter().enumerate() {
        m.full_state(x, &mut q, &mut qd).unwrap();
        for (i, name) in ["rud", "fe", "sp"].iter().enumerate() {
            worst_q = worst_q.max((q[i] - t.col(&format!("q_{name}"))[k]).abs());
            worst_qd = worst_qd.max((qd[i] - t.col(&format!("qd_{name}"))[k]).abs());
        }
    }
    println!(
        "forearm vs exact reference: max |dq| = {worst_q:e} rad, max |dqd| = {worst_qd:e} rad/s"
    );
    assert!(worst_q < 1e-9, "max angle error {worst_q:e} rad");
    assert!(worst_qd < 1e-8, "max rate error {worst_qd:e} rad/s");
}

#[test]
fn free_fall_differs_from_the_authors_run_only_by_their_doubled_term() {
    // The authors' Flow uses 2 dJ/dt qd on the wrist row (tawe-model.md §9): over the 1-s free
    // fall this explains up to 5.7e-3 rad (RUD), 5.2e-4 rad (FE), 5.6e-3 rad (SP). We require
    // the difference to stay within 10 % above those figures, and to be of that size (so that
    // the test fails if our model drifted towards, or away from, theirs).
    let t = Table::load("forearm_free_response.csv");
    let m = model();
    let run = free_fall(&m, t.rows - 1);
    let bounds = [5.7e-3, 5.2e-4, 5.6e-3];
    let mut worst = [0.0f64; 3];
    let (mut q, mut qd) = ([0.0; 3], [0.0; 3]);
    for (k, x) in run.iter().enumerate() {
        m.full_state(x, &mut q, &mut qd).unwrap();
        for (i, name) in ["rud", "fe", "sp"].iter().enumerate() {
            worst[i] = worst[i].max((q[i] - t.col(&format!("q_{name}"))[k]).abs());
        }
    }
    println!("forearm vs authors: max |dq| (RUD, FE, SP) = {worst:?} rad");
    for i in 0..3 {
        assert!(
            worst[i] <= 1.1 * bounds[i],
            "axis {i}: {:e} > {:e}",
            worst[i],
            bounds[i]
        );
        assert!(
            worst[i] >= 0.5 * bounds[i],
            "axis {i}: {:e} unexpectedly small",
            worst[i]
        );
    }
}

#[test]
fn projection_keeps_the_constraint_below_1e_12_along_a_simulation() {
    let m = model();
    let run = free_fall(&m, 500);
    let (mut q, mut qd) = ([0.0; 3], [0.0; 3]);
    for x in &run {
        m.full_state(x, &mut q, &mut qd).unwrap();
        let r = m.constrained().residual(&nalgebra::Vector3::from(q));
        assert!(r.amax() < 1e-12, "residual {:e}", r.amax());
    }
}
