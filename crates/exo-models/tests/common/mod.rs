//! Shared helpers of the reference-data tests: CSV loading and RK4.
#![allow(dead_code)]

use multibody::{Plant, NX};
use nalgebra::{SVector, Vector2};
use std::collections::HashMap;
use std::path::PathBuf;

/// Path of a fixture in `tests/data`.
pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A CSV table with a header, as columns by name.
pub struct Table {
    pub columns: HashMap<String, Vec<f64>>,
    pub text: HashMap<String, Vec<String>>,
    pub rows: usize,
}

impl Table {
    pub fn load(name: &str) -> Table {
        let mut reader = csv::Reader::from_path(data(name)).expect("fixture present");
        let headers: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
        let mut columns: HashMap<String, Vec<f64>> =
            headers.iter().map(|h| (h.clone(), Vec::new())).collect();
        let mut text: HashMap<String, Vec<String>> =
            headers.iter().map(|h| (h.clone(), Vec::new())).collect();
        let mut rows = 0;
        for rec in reader.records() {
            let rec = rec.unwrap();
            for (h, v) in headers.iter().zip(rec.iter()) {
                columns
                    .get_mut(h)
                    .unwrap()
                    .push(v.parse().unwrap_or(f64::NAN));
                text.get_mut(h).unwrap().push(v.to_string());
            }
            rows += 1;
        }
        Table {
            columns,
            text,
            rows,
        }
    }

    pub fn text(&self, name: &str) -> &[String] {
        self.text
            .get(name)
            .unwrap_or_else(|| panic!("column {name}"))
    }

    pub fn col(&self, name: &str) -> &[f64] {
        self.columns
            .get(name)
            .unwrap_or_else(|| panic!("column {name}"))
    }
}

/// One classical RK4 step of `plant` with inputs held over the step (as the authors do).
pub fn rk4<P: Plant>(
    plant: &P,
    x: &SVector<f64, NX>,
    u: &Vector2<f64>,
    h: &Vector2<f64>,
    dt: f64,
) -> SVector<f64, NX> {
    let f = |x: &SVector<f64, NX>| plant.dynamics(x, u, h).expect("dynamics");
    let k1 = f(x);
    let k2 = f(&(x + k1 * (dt / 2.0)));
    let k3 = f(&(x + k2 * (dt / 2.0)));
    let k4 = f(&(x + k3 * dt));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

/// The long-format `tawe_unit_values.csv`: value of (state, quantity, i, j).
pub struct UnitValues {
    values: HashMap<(String, String, usize, usize), f64>,
}

impl UnitValues {
    pub fn load() -> UnitValues {
        let mut reader =
            csv::Reader::from_path(data("tawe_unit_values.csv")).expect("fixture present");
        let mut values = HashMap::new();
        for rec in reader.records() {
            let rec = rec.unwrap();
            let key = (
                rec[0].to_string(),
                rec[1].to_string(),
                rec[2].parse().unwrap(),
                rec[3].parse().unwrap(),
            );
            values.insert(key, rec[4].parse().unwrap());
        }
        UnitValues { values }
    }

    pub fn get(&self, state: &str, quantity: &str, i: usize, j: usize) -> f64 {
        *self
            .values
            .get(&(state.to_string(), quantity.to_string(), i, j))
            .unwrap_or_else(|| panic!("{state} {quantity} {i} {j}"))
    }

    pub const STATES: [&'static str; 3] = ["q0_rest", "free_step250", "forced_step100"];
}

/// Asserts `|a - b| <= rel * scale` and reports the worst relative error seen so far.
pub fn check_rel(what: &str, a: f64, b: f64, scale: f64, rel: f64) {
    let err = (a - b).abs() / scale.max(1e-300);
    assert!(
        err <= rel,
        "{what}: ours {a:e}, reference {b:e}, relative error {err:e} > {rel:e}"
    );
}

/// Largest |value| of a block of a unit-values quantity (at least 1e-12).
pub fn block_scale(uv: &UnitValues, state: &str, qty: &str, rows: usize, cols: usize) -> f64 {
    let mut s: f64 = 1e-12;
    for i in 0..rows {
        for j in 0..cols {
            s = s.max(uv.get(state, qty, i, j).abs());
        }
    }
    s
}

/// Checks every entry `(i, j)` of the `rows x cols` block of quantity `qty` at `state` against
/// `ours(i, j)` (`check_rel` at tolerance `rel`), relative to `scale`, or to the block's largest
/// |value| when `scale` is `None`. `label` names the entries in messages.
#[allow(clippy::too_many_arguments)]
pub fn check_block(
    uv: &UnitValues,
    state: &str,
    qty: &str,
    label: &str,
    (rows, cols): (usize, usize),
    scale: Option<f64>,
    rel: f64,
    ours: impl Fn(usize, usize) -> f64,
) {
    let scale = scale.unwrap_or_else(|| block_scale(uv, state, qty, rows, cols));
    for i in 0..rows {
        for j in 0..cols {
            check_rel(
                &format!("{state} {label}[{i},{j}]"),
                ours(i, j),
                uv.get(state, qty, i, j),
                scale,
                rel,
            );
        }
    }
}

/// Checks a tree at the unit-value state `state` against the authors' values: positions and
/// rotations of `frames` (1e-12), the leading NQ x NQ block of M and the first NQ entries of
/// Q_I and Q_F (1e-9 relative to the block's largest entry) and the first `inputs` columns of
/// J_u (1e-12). Returns the kinematics at the state.
pub fn check_tree<const NQ: usize, const NF: usize>(
    uv: &UnitValues,
    state: &str,
    tree: &multibody::Tree<NQ, NF>,
    frames: &[&str],
    inputs: usize,
) -> multibody::Kinematics<f64, NF> {
    let q = SVector::<f64, NQ>::from_fn(|i, _| uv.get(state, "x", i, 0));
    let qd = SVector::<f64, NQ>::from_fn(|i, _| uv.get(state, "x", 9 + i, 0));
    let kin = tree.kinematics(&q, &qd);
    for name in frames {
        let f = kin.frame(
            tree.frame_index(name)
                .unwrap_or_else(|| panic!("frame {name}")),
        );
        let (p, r) = (format!("p_{name}"), format!("R_{name}"));
        check_block(uv, state, &p, &p, (3, 1), Some(0.3), 1e-12, |i, _| {
            f.origin[i]
        });
        check_block(uv, state, &r, &r, (3, 3), Some(1.0), 1e-12, |i, j| {
            f.rotation[(i, j)]
        });
    }
    let terms = tree.dynamics_terms(&kin, &qd);
    let qf = terms.gravity + terms.damping;
    check_block(uv, state, "M", "M", (NQ, NQ), None, 1e-9, |i, j| {
        terms.mass[(i, j)]
    });
    check_block(uv, state, "Q_F", "Q_F", (NQ, 1), None, 1e-9, |i, _| qf[i]);
    check_block(uv, state, "Q_I", "Q_I", (NQ, 1), None, 1e-9, |i, _| {
        terms.inertial[i]
    });
    check_block(
        uv,
        state,
        "Ju",
        "J_u",
        (NQ, inputs),
        Some(1.0),
        1e-12,
        |i, c| tree.input_column(&kin, c)[i],
    );
    kin
}

/// The authors' frames of the forearm/hand chain (tawe-model.md §4.1).
pub const FOREARM_FRAMES: [&str; 10] = [
    "ArmIMU1Frame",
    "ArmBaseDevFrame",
    "ArmDevFlexFrame",
    "ArmIMU2Frame",
    "ArmIMU2AdjustFrame",
    "ArmHandCOM",
    "Handmpt1Frame",
    "Handmpt2Frame",
    "Handmpt3Frame",
    "Handmpt4Frame",
];

/// WORLD and the authors' frames of the TAWE chain (tawe-model.md §4.2).
pub const EXO_FRAMES: [&str; 16] = [
    "WORLD",
    "ExoIMU1Frame",
    "ExoMedFrame",
    "ExoPanFrame",
    "ExoLink12Frame",
    "ExoLink23Frame",
    "ExoLink34Frame",
    "ExoLink45Frame",
    "ExoAttachFrame",
    "ExoIMU2Frame",
    "ExoPanCOM",
    "ExoLink1COM",
    "ExoLink2COM",
    "ExoLink3COM",
    "ExoLink4COM",
    "ExoLinkJointCOM",
];
