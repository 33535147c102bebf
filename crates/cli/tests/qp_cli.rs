//! End-to-end tests of `tremor-mpc qp solve|bench`.

mod common;

use common::{cli, fail, json_output, succeed, temp_path};
use nalgebra::{DMatrix, DVector};
use ocp_qp::{json, OcpDims, OcpQp};
use std::path::PathBuf;

/// A double integrator driven to the origin with |u| <= 1 (the bound is active at the start).
fn small_qp() -> OcpQp {
    let mut qp = OcpQp::new(OcpDims::new(10, 2, 1).unwrap()).unwrap();
    qp.x0 = DVector::from_vec(vec![1.0, 0.0]);
    for (k, st) in qp.stages.iter_mut().enumerate() {
        st.q_mat = DMatrix::identity(2, 2) * 10.0;
        if k < 10 {
            st.a = DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]);
            st.b = DMatrix::from_row_slice(2, 1, &[0.0, 0.1]);
            st.r_mat = DMatrix::identity(1, 1) * 0.1;
            st.lbu[0] = -1.0;
            st.ubu[0] = 1.0;
        }
    }
    qp
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = temp_path(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn solve_prints_the_solution_format_and_solvers_agree() {
    let file = write("small.json", &json::to_value(&small_qp(), None).to_string());
    let mut u0 = Vec::new();
    for solver in ["active-set", "riccati", "clarabel"] {
        let v = json_output([
            "qp".as_ref(),
            "solve".as_ref(),
            file.as_os_str(),
            "--solver".as_ref(),
            std::ffi::OsStr::new(solver),
        ]);
        assert_eq!(v["status"], "solved");
        assert_eq!(v["x"].as_array().unwrap().len(), 11);
        assert_eq!(v["u"].as_array().unwrap().len(), 10);
        for key in ["iterations", "objective", "solve_time_us", "solver"] {
            assert!(v.get(key).is_some(), "{key}");
        }
        u0.push(v["u"][0][0].as_f64().unwrap());
    }
    assert!(
        u0.iter().all(|u| (u - u0[0]).abs() < 1e-5) && (u0[0] + 1.0).abs() < 1e-5,
        "{u0:?}"
    );
}

#[test]
fn polished_interior_point_solution_matches_the_exact_one() {
    let file = write(
        "polish.json",
        &json::to_value(&small_qp(), None).to_string(),
    );
    let run = |extra: &[&str]| {
        let mut args = vec!["qp".as_ref(), "solve".as_ref(), file.as_os_str()];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        let v = json_output(args);
        assert_eq!(v["status"], "solved");
        let u: Vec<f64> = v["u"]
            .as_array()
            .unwrap()
            .iter()
            .map(|uk| uk[0].as_f64().unwrap())
            .collect();
        u
    };
    let exact = run(&["--solver", "active-set"]);
    let polished = run(&["--solver", "riccati", "--polish"]);
    let plain = run(&["--solver", "riccati"]);
    let dist = |a: &[f64]| {
        a.iter()
            .zip(&exact)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
    };
    assert!(dist(&polished) < 1e-10, "polished {:e}", dist(&polished));
    // Without the polish the interior point stops at its tolerance (here 1e-8).
    assert!(dist(&plain) < 1e-5, "plain {:e}", dist(&plain));
}

#[test]
fn bench_prints_percentiles_and_bad_files_are_reported() {
    let file = write("bench.json", &json::to_value(&small_qp(), None).to_string());
    let out = succeed(
        cli()
            .args(["qp", "bench"])
            .arg(&file)
            .args(["--repeat", "5"]),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("median_us")
            && text.contains("active-set")
            && text.contains("riccati-ipm")
            && text.contains("clarabel"),
        "{text}"
    );
    let mut v = json::to_value(&small_qp(), None);
    v["stages"][2]["A"] = serde_json::json!([[1.0]]);
    let bad = write("bad.json", &v.to_string());
    let err = fail(cli().args(["qp", "solve"]).arg(&bad));
    assert!(
        err.contains("stages[2].A") && err.contains("bad.json"),
        "{err}"
    );
}
