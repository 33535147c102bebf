//! End-to-end tests of `tremor-mpc model ...`.

mod common;

use common::{cli, fail, json_output, succeed, temp_path};

#[test]
fn eval_prints_the_documented_json() {
    let v = json_output([
        "model",
        "eval",
        "--model",
        "forearm",
        "--state",
        "-0.1,0.2,0,0.5",
        "--input",
        "0.5,-1",
        "--human",
        "-0.1,0.1",
    ]);
    for key in [
        "model",
        "q",
        "qd",
        "M",
        "bias",
        "B",
        "B_h",
        "qdd",
        "constraint_residual",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["model"], "forearm");
    assert_eq!(v["q"].as_array().unwrap().len(), 3);
    assert_eq!(v["q"][0].as_f64().unwrap(), -0.1);
    assert_eq!(v["M"].as_array().unwrap().len(), 2);
    // Check M qdd + bias = B u + B_h h from the printed numbers.
    let m = |k: &str, i: usize, j: usize| v[k][i][j].as_f64().unwrap();
    let (u, h) = ([0.5, -1.0], [-0.1, 0.1]);
    for i in 0..2 {
        let lhs = m("M", i, 0) * v["qdd"][0].as_f64().unwrap()
            + m("M", i, 1) * v["qdd"][1].as_f64().unwrap()
            + v["bias"][i].as_f64().unwrap();
        let rhs = m("B", i, 0) * u[0]
            + m("B", i, 1) * u[1]
            + m("B_h", i, 0) * h[0]
            + m("B_h", i, 1) * h[1];
        assert!((lhs - rhs).abs() < 1e-12, "row {i}: {lhs} vs {rhs}");
    }
    assert!(v["constraint_residual"].as_f64().unwrap() < 1e-12);
}

#[test]
fn bad_numbers_give_a_clear_error_and_nonzero_exit() {
    for (state, needle) in [
        ("0,0,0", "expects 4"),
        ("0,abc,0,0", "`abc`"),
        ("NaN,0,0,0", "finite"),
        ("3.1,0,0,0", "outside the model's range"),
    ] {
        let err = fail(cli().args(["model", "eval", "--state", state]));
        assert!(
            err.contains(needle),
            "state {state}: stderr `{err}` lacks `{needle}`"
        );
    }
}

#[test]
fn info_reports_the_equilibrium() {
    let out = succeed(cli().args(["model", "info", "--model", "forearm"]));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("RUD = -0.7547, FE = -1.2616, SP = -0.2481"),
        "{text}"
    );
    assert!(fail(cli().args(["model", "info", "--params", "controller"])).contains("hand.mass"));
}

#[test]
fn tawe_eval_draw_and_workspace() {
    let v = json_output([
        "model",
        "eval",
        "--model",
        "tawe",
        "--state",
        "-0.2,0.3,0.1,-0.4",
        "--input",
        "0.3,-0.2",
    ]);
    assert_eq!(v["model"], "tawe");
    assert_eq!(v["q"].as_array().unwrap().len(), 9);
    assert_eq!(v["B"].as_array().unwrap().len(), 2);
    assert!(v["constraint_residual"].as_f64().unwrap() < 1e-12);

    let svg = temp_path("pose.svg");
    succeed(
        cli()
            .args([
                "model", "draw", "--model", "tawe", "--state", "-0.3,0.5", "--out",
            ])
            .arg(&svg),
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("link joint") && text.contains("hand"));
    std::fs::remove_file(&svg).ok();

    let out = succeed(cli().args(["model", "workspace", "--model", "tawe", "--grid", "5"]));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("projection succeeds at 25 of 25 points"),
        "{text}"
    );

    let err = fail(cli().args(["model", "draw", "--model", "tawe", "--state", "2.0,0"]));
    assert!(err.contains("outside the model's range"), "{err}");
}
