//! The `ocp-qp-json/1` reader on arbitrary input: never a panic, and every error names the
//! problem (the key, or the stage and entry); unknown keys are rejected by name; declared
//! sizes beyond the caps are errors before anything is allocated.

mod common;

use common::paper::paper_qp;
use nalgebra::DVector;
use ocp_qp::json::{self, MAX_HORIZON, MAX_STAGE_SIZE};
use ocp_qp::OcpError;
use proptest::prelude::*;
use serde_json::{json, Value};

fn good() -> Value {
    let refs = vec![DVector::from_vec(vec![0.1, -0.2, 0.0, 0.0]); 4];
    json::to_value(
        &paper_qp(3, &DVector::zeros(4), &refs),
        Some(json!({"t": 1.0})),
    )
}

/// An error message names what is wrong: a key in backticks, or a stage of the problem.
fn names_the_problem(e: &OcpError) -> bool {
    let m = e.to_string();
    matches!(e, OcpError::Format(_))
        && (m.contains('`') || m.contains("stage ") || m.contains("x0"))
}

/// Values a mutation puts somewhere: wrong types, non-finite-looking and huge numbers, arrays
/// of the wrong lengths, nested arrays.
fn value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<i64>().prop_map(|v| json!(v)),
        any::<u64>().prop_map(|v| json!(v)),
        any::<f64>().prop_map(|v| json!(v)),
        "[a-z]{0,4}".prop_map(Value::String),
    ];
    leaf.prop_recursive(3, 40, 8, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..8).prop_map(Value::Array),
            prop::collection::btree_map("[a-zA-Z]{1,3}", inner, 0..4)
                .prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

/// A key of the format or not.
fn key() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "A", "B", "c", "Q", "S", "R", "q", "r", "lbu", "ubu", "lbx", "ubx", "C", "D", "lg",
            "ug", "soft_x", "N", "nx", "nu", "x0", "stages", "terminal", "format",
        ])
        .prop_map(str::to_string),
        "[a-z_]{1,6}",
    ]
}

proptest! {
    #[test]
    fn arbitrary_bytes_are_an_error_never_a_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = json::from_str(&text) {
            prop_assert!(!e.to_string().is_empty());
        }
    }

    /// A valid file with one value replaced (at the root, in a stage or in the terminal) or
    /// one key removed reads, or fails naming the problem.
    #[test]
    fn mutated_files_read_or_name_the_problem(
        at in 0usize..6,
        key in key(),
        v in value(),
        remove in any::<bool>(),
    ) {
        let mut file = good();
        let target = match at {
            0 | 1 => file.as_object_mut().unwrap(),
            2 => file["terminal"].as_object_mut().unwrap(),
            k => file["stages"][k - 3].as_object_mut().unwrap(),
        };
        if remove {
            target.remove(&key);
        } else {
            target.insert(key, v);
        }
        if let Err(e) = json::from_str(&file.to_string()) {
            prop_assert!(names_the_problem(&e), "{e}");
        }
    }

    /// Any declared sizes are read or refused without allocating for them first (a file of
    /// one stage claiming a huge N, nx or nu fails at once).
    #[test]
    fn declared_sizes_beyond_the_caps_are_refused(
        n in prop_oneof![1u64..4, Just(u64::MAX), (MAX_HORIZON as u64 + 1)..u64::MAX],
        nx in prop_oneof![1u64..5, (MAX_STAGE_SIZE as u64 + 1)..u64::MAX],
        nu in prop_oneof![1u64..3, (MAX_STAGE_SIZE as u64 + 1)..u64::MAX],
    ) {
        let mut file = good();
        file["N"] = json!(n);
        file["nx"] = json!(nx);
        file["nu"] = json!(nu);
        let result = json::from_str(&file.to_string());
        let huge = n > MAX_HORIZON as u64 || nx > MAX_STAGE_SIZE as u64 || nu > MAX_STAGE_SIZE as u64;
        if huge {
            let e = result.unwrap_err();
            prop_assert!(e.to_string().contains("cap"), "{e}");
        } else if let Err(e) = result {
            prop_assert!(names_the_problem(&e), "{e}");
        }
    }
}

#[test]
fn unknown_keys_are_rejected_by_name_and_meta_is_kept_free() {
    json::from_str(&good().to_string()).unwrap();
    for (path, key) in [
        (None, "extra"),
        (Some("stages"), "ubxx"),
        (Some("terminal"), "lbu"),
    ] {
        let mut v = good();
        let obj = match path {
            None => v.as_object_mut().unwrap(),
            Some("stages") => v["stages"][1].as_object_mut().unwrap(),
            Some(_) => v["terminal"].as_object_mut().unwrap(),
        };
        obj.insert(key.into(), json!([1.0]));
        let e = json::from_str(&v.to_string()).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("unknown key"), "{e}");
    }
    let mut v = good();
    v["stages"][1]["soft_x"] = json!([{"l1": 1.0, "l3": 2.0}, null, null, null]);
    let e = json::from_str(&v.to_string()).unwrap_err().to_string();
    assert!(e.contains("`stages[1].soft_x[0].l3`"), "{e}");
}

#[test]
fn a_problem_too_large_in_total_is_refused_before_it_is_built() {
    // Each size is within its cap, the whole is not: 10^4 stages of 10^3 x 10^3 matrices.
    let stage = json!({"A": [], "B": [], "Q": [], "R": []});
    let v = json!({
        "format": "ocp-qp-json/1", "N": MAX_HORIZON, "nx": MAX_STAGE_SIZE, "nu": MAX_STAGE_SIZE,
        "x0": [], "stages": vec![stage; MAX_HORIZON],
    });
    let e = json::from_str(&v.to_string()).unwrap_err().to_string();
    assert!(e.contains("GB") && e.contains("cap"), "{e}");
}
