//! The reduced forearm + TAWE model against the authors' reduced samples and trajectories.

mod common;

use common::{check_rel, rk4, Table};
use exo_models::{TaweModel, TaweParams};
use multibody::Plant;
use nalgebra::{SVector, Vector2, Vector4};

const COORDS: [&str; 9] = ["rud", "fe", "sp", "w1", "w2", "w3", "w4", "w5", "w6"];

fn model() -> TaweModel {
    TaweModel::new(&TaweParams::simulation()).unwrap()
}

/// The TAWE inputs of the forced reference run at time t \[s\] (N m).
fn forced_input(t: f64) -> Vector2<f64> {
    Vector2::new(
        0.3 * (std::f64::consts::TAU * 1.5 * t).sin(),
        0.2 * (std::f64::consts::TAU * 2.0 * t).cos(),
    )
}

#[test]
fn reduced_quantities_match_the_42_reference_samples() {
    // Evaluated at the authors' full configuration of the matching run row (their dependent
    // coordinates drift off the constraints by up to 1.2e-2 rad, which changes B by 7e-3).
    let m = model();
    let samples = Table::load("tawe_reduced_samples.csv");
    let free = Table::load("tawe_free_response.csv");
    let forced = Table::load("tawe_forced_response.csv");
    let mut worst: f64 = 0.0;
    for k in 0..samples.rows {
        let run = if samples.text("source")[k] == "free" {
            &free
        } else {
            &forced
        };
        let step = samples.col("step")[k] as usize;
        let q = SVector::<f64, 9>::from_fn(|i, _| run.col(&format!("q_{}", COORDS[i]))[step]);
        let qd_i = Vector2::new(samples.col("qd_rud")[k], samples.col("qd_fe")[k]);
        assert_eq!(q[0], samples.col("q_rud")[k]);
        let rd = m.reduced_at(&q, &qd_i).unwrap();
        let what = |name: &str| format!("{} step {step} {name}", samples.text("source")[k]);
        let ms = rd.mass.amax();
        for (i, j) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            let n = format!("{}{}", i + 1, j + 1);
            check_rel(
                &what(&format!("M{n}")),
                rd.mass[(i, j)],
                samples.col(&format!("M{n}"))[k],
                ms,
                1e-7,
            );
            check_rel(
                &what(&format!("B{n}")),
                rd.b[(i, j)],
                samples.col(&format!("B{n}"))[k],
                1.0,
                1e-7,
            );
            check_rel(
                &what(&format!("Bh{n}")),
                rd.b_h[(i, j)],
                samples.col(&format!("Bh{n}"))[k],
                1.0,
                1e-7,
            );
            worst = worst.max((rd.mass[(i, j)] - samples.col(&format!("M{n}"))[k]).abs() / ms);
        }
        let bs = rd.bias.amax();
        for i in 0..2 {
            let reference = samples.col(&format!("bias_acc_{}", i + 1))[k];
            check_rel(
                &what(&format!("bias_acc_{}", i + 1)),
                rd.bias[i],
                reference,
                bs,
                1e-7,
            );
            worst = worst.max((rd.bias[i] - reference).abs() / bs);
        }
    }
    println!("tawe reduced samples: worst relative error {worst:e}");
}

/// RK4 at 500 Hz from the projected consistent pose at (RUD, FE) = (0, 0), inputs held over
/// each step; returns the full coordinates and velocities at every sample.
fn simulate(m: &TaweModel, forced: bool, steps: usize) -> Vec<([f64; 9], [f64; 9])> {
    let dt = 1.0 / 500.0;
    let mut x = Vector4::zeros();
    let mut out = Vec::new();
    for k in 0..=steps {
        let (mut q, mut qd) = ([0.0; 9], [0.0; 9]);
        m.full_state(&x, &mut q, &mut qd).unwrap();
        out.push((q, qd));
        let u = if forced {
            forced_input(k as f64 * dt)
        } else {
            Vector2::zeros()
        };
        x = rk4(m, &x, &u, &Vector2::zeros(), dt);
    }
    out
}

fn worst_differences(run: &[([f64; 9], [f64; 9])], reference: &Table) -> ([f64; 9], f64) {
    let mut dq = [0.0f64; 9];
    let mut dqd: f64 = 0.0;
    for (k, (q, qd)) in run.iter().enumerate() {
        for i in 0..9 {
            dq[i] = dq[i].max((q[i] - reference.col(&format!("q_{}", COORDS[i]))[k]).abs());
            dqd = dqd.max((qd[i] - reference.col(&format!("qd_{}", COORDS[i]))[k]).abs());
        }
    }
    (dq, dqd)
}

#[test]
fn free_and_forced_runs_match_the_exact_reduced_references_to_1e_8_rad() {
    let m = model();
    for (forced, file) in [
        (false, "tawe_free_response_reduced_exact_numpy.csv"),
        (true, "tawe_forced_response_reduced_exact_numpy.csv"),
    ] {
        let reference = Table::load(file);
        let run = simulate(&m, forced, reference.rows - 1);
        let (dq, dqd) = worst_differences(&run, &reference);
        let worst = dq.iter().copied().fold(0.0, f64::max);
        println!("{file}: max |dq| = {worst:e} rad, max |dqd| = {dqd:e} rad/s");
        assert!(worst < 1e-8, "{file}: {dq:?}");
        assert!(dqd < 1e-7, "{file}: {dqd:e}");
    }
}

#[test]
fn runs_differ_from_the_authors_only_by_their_doubled_term() {
    // tawe-model.md §9: over the 1-s references the exact model and the authors' (kappa doubled,
    // soft constraint, raw q = 0 start) differ by at most 3.8e-3 rad in RUD, 2.1e-3 rad in FE,
    // 1.3e-2 rad in the w's and 5.5e-2 rad/s in velocities. We allow 10 % above those and
    // require at least a third of the RUD figure (the anomaly must be visible).
    let m = model();
    let mut seen_rud: f64 = 0.0;
    for (forced, file) in [
        (false, "tawe_free_response.csv"),
        (true, "tawe_forced_response.csv"),
    ] {
        let reference = Table::load(file);
        let run = simulate(&m, forced, reference.rows - 1);
        let (dq, dqd) = worst_differences(&run, &reference);
        println!("{file}: max |dq| = {dq:?} rad, max |dqd| = {dqd:e} rad/s");
        assert!(dq[0] <= 1.1 * 3.8e-3, "RUD {:e}", dq[0]);
        assert!(dq[1] <= 1.1 * 2.1e-3, "FE {:e}", dq[1]);
        for (i, d) in dq.iter().enumerate().skip(3) {
            assert!(*d <= 1.1 * 1.3e-2, "w{} {d:e}", i - 2);
        }
        assert!(dqd <= 1.1 * 5.5e-2, "rates {dqd:e}");
        seen_rud = seen_rud.max(dq[0]);
    }
    assert!(
        seen_rud >= 3.8e-3 / 3.0,
        "RUD difference {seen_rud:e} unexpectedly small"
    );
}
