//! The paper's QP written to the JSON format, read back and solved by both solvers.

mod common;

use common::paper::paper_qp;
use nalgebra::DVector;
use ocp_qp::clarabel_backend::ClarabelBackend;
use ocp_qp::json;
use ocp_qp::{IpmSettings, OcpError, OcpQpSol, RiccatiIpm, SolveStatus};

fn refs(n: usize, rud: f64, fe: f64) -> Vec<DVector<f64>> {
    (0..=n)
        .map(|_| DVector::from_vec(vec![rud, fe, 0.0, 0.0]))
        .collect()
}

#[test]
fn paper_qp_round_trips_through_json_and_solves() {
    let x0 = DVector::from_vec(vec![-0.2, 0.3, 0.5, -1.0]);
    let qp = paper_qp(20, &x0, &refs(20, 0.1, -0.4));
    let text =
        serde_json::to_string_pretty(&json::to_value(&qp, Some(serde_json::json!({"t": 1.234}))))
            .unwrap();
    let back = json::from_str(&text).unwrap();
    assert!(back == qp, "the QP read back differs from the one written");
    let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings::accurate()).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    let info = ipm.solve(&back, &mut sol).unwrap();
    assert_eq!(info.status, SolveStatus::Solved);
    let (csol, cinfo) = ClarabelBackend {
        tolerance: 1e-10,
        ..Default::default()
    }
    .solve(&back)
    .unwrap();
    assert_eq!(cinfo.status, SolveStatus::Solved);
    let du = sol
        .u
        .iter()
        .zip(&csol.u)
        .map(|(a, b)| (a - b).amax())
        .fold(0.0, f64::max);
    let scale = csol.u.iter().map(|u| u.amax()).fold(1.0, f64::max);
    assert!(du < 1e-6 * scale, "|u - u*| = {du:e} (scale {scale})");
    assert!((info.objective - cinfo.objective).abs() <= 1e-6 * cinfo.objective.abs().max(1.0));
    // Inputs stay inside the torque limits; the state limits hold from k = 1 on.
    for u in &sol.u {
        assert!(
            u[0] >= -9.5 - 1e-7
                && u[0] <= 11.0 + 1e-7
                && u[1] >= -12.0 - 1e-7
                && u[1] <= 7.0 + 1e-7
        );
    }
    let solution = json::solution_value(&sol, &info, "riccati-ipm");
    assert_eq!(solution["status"], "solved");
    assert_eq!(solution["x"].as_array().unwrap().len(), 21);
}

#[test]
fn a_reference_beyond_the_limits_saturates_states_and_torques() {
    let x0 = DVector::from_vec(vec![0.0, 1.0, 0.0, 0.0]);
    let qp = paper_qp(20, &x0, &refs(20, 0.8, -1.6));
    let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings::realtime()).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    let info = ipm.solve(&qp, &mut sol).unwrap();
    assert_eq!(info.status, SolveStatus::Solved, "{info:?}");
    assert!(
        sol.u.iter().any(|u| (u[1] + 12.0).abs() < 1e-4),
        "flexion torque saturates"
    );
}

#[test]
fn malformed_files_name_the_key() {
    let x0 = DVector::zeros(4);
    let qp = paper_qp(3, &x0, &refs(3, 0.0, 0.0));
    let good = json::to_value(&qp, None);
    type Mutation = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(Mutation, &str)> = vec![
        (Box::new(|v| v["format"] = "other".into()), "`format`"),
        (
            Box::new(|v| v["stages"][1]["B"] = serde_json::json!([[1.0, 2.0]])),
            "`stages[1].B`",
        ),
        (
            Box::new(|v| v["stages"][0]["lbu"][1] = "x".into()),
            "`stages[0].lbu[1]`",
        ),
        (Box::new(|v| v["N"] = serde_json::json!(4)), "`stages`"),
        (
            Box::new(|v| v["stages"][2]["lbx"][0] = serde_json::json!(5.0)),
            "stage 2: x[0]",
        ),
        (
            Box::new(|v| {
                v["stages"][0].as_object_mut().unwrap().remove("R");
            }),
            "`stages[0].R`: missing",
        ),
    ];
    for (mutate, needle) in cases {
        let mut v = good.clone();
        mutate(&mut v);
        let e = json::from_str(&v.to_string()).unwrap_err();
        assert!(matches!(e, OcpError::Format(_)));
        assert!(e.to_string().contains(needle), "`{e}` lacks `{needle}`");
    }
    assert!(json::from_str("{not json").is_err());
}
