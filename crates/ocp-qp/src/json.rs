//! The `ocp-qp-json/1` file format (`shared/formats/ocp-qp-json.md`): read and write an
//! [`OcpQp`], write a solution. Errors name the key and what is wrong with it.
//!
//! Extension (an extra key, ignored by other readers): `"soft_x": [null | {"l1": .., "l2": ..}]`
//! per stage (and in `terminal`) makes the state bounds of that component soft.
//!
//! Stricter than the format's text: a key the format does not define is an error naming it
//! (a misspelt `"ubx"` would otherwise drop a bound unnoticed), except `meta` at the root,
//! which holds anything. Sizes are capped before anything is allocated: N up to
//! [`MAX_HORIZON`], `nx`, `nu` and each stage's general rows up to [`MAX_STAGE_SIZE`], and the
//! problem's matrices and vectors together up to [`MAX_QP_BYTES`].

use crate::error::OcpError;
use crate::problem::{OcpDims, OcpQp, SoftPenalty};
use crate::solution::{OcpQpSol, SolveInfo};
use nalgebra::{DMatrix, DVector};
use serde_json::{json, Map, Value};

/// The format tag.
pub const FORMAT: &str = "ocp-qp-json/1";

/// The largest horizon `N` the reader accepts.
pub const MAX_HORIZON: usize = 10_000;

/// The largest `nx`, `nu` and number of general rows of one stage the reader accepts.
pub const MAX_STAGE_SIZE: usize = 1_000;

/// The largest problem the reader builds \[bytes\]: 8 per entry of every stage's matrices and
/// vectors.
pub const MAX_QP_BYTES: usize = 1 << 30;

/// The keys of the root object (`meta` holds anything).
const ROOT_KEYS: [&str; 8] = [
    "format", "N", "nx", "nu", "x0", "stages", "terminal", "meta",
];

/// The keys of a stage object.
const STAGE_KEYS: [&str; 17] = [
    "A", "B", "c", "Q", "S", "R", "q", "r", "lbu", "ubu", "lbx", "ubx", "C", "D", "lg", "ug",
    "soft_x",
];

/// The keys of the terminal object.
const TERMINAL_KEYS: [&str; 8] = ["Q", "q", "lbx", "ubx", "C", "lg", "ug", "soft_x"];

/// The keys of a soft-bound penalty.
const SOFT_KEYS: [&str; 2] = ["l1", "l2"];

fn err(key: &str, what: impl core::fmt::Display) -> OcpError {
    OcpError::Format(format!("`{key}`: {what}"))
}

/// Errors on the first key of `obj` (at `path`) that is not one of `keys`.
fn known_keys(obj: &Map<String, Value>, path: &str, keys: &[&str]) -> Result<(), OcpError> {
    match obj.keys().find(|k| !keys.contains(&k.as_str())) {
        None => Ok(()),
        Some(k) => {
            let at = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            Err(err(
                &at,
                format!("unknown key (expected one of {})", keys.join(", ")),
            ))
        }
    }
}

/// Errors unless `v` (the value of `key`) is at most `max`.
fn at_most(key: &str, v: usize, max: usize) -> Result<(), OcpError> {
    if v <= max {
        Ok(())
    } else {
        Err(err(key, format!("{v} is over the reader's cap of {max}")))
    }
}

/// Errors if the matrices and vectors of a QP of these sizes (`ng` general rows per stage)
/// would take more than [`MAX_QP_BYTES`] (saturating arithmetic: any sizes are safe).
fn storage_fits(n: usize, nx: usize, nu: usize, ng: &[usize]) -> Result<(), OcpError> {
    let m = |a: usize, b: usize| a.saturating_mul(b);
    let stage = m(2, m(nx, nx))
        .saturating_add(m(2, m(nx, nu)))
        .saturating_add(m(nu, nu))
        .saturating_add(m(4, nx))
        .saturating_add(m(3, nu));
    let rows = ng.iter().fold(0usize, |a, g| {
        a.saturating_add(m(*g, nx.saturating_add(nu).saturating_add(2)))
    });
    let bytes = m(8, m(n.saturating_add(1), stage).saturating_add(rows));
    if bytes <= MAX_QP_BYTES {
        Ok(())
    } else {
        Err(err(
            "N/nx/nu",
            format!(
                "N = {n}, nx = {nx}, nu = {nu} would take {:.1} GB, over the reader's cap of \
                 {:.1} GB",
                bytes as f64 / 1e9,
                MAX_QP_BYTES as f64 / 1e9
            ),
        ))
    }
}

/// A present, non-null key.
fn get<'a>(obj: &'a Map<String, Value>, key: &str) -> Option<&'a Value> {
    obj.get(key).filter(|v| !v.is_null())
}

fn usize_of(obj: &Map<String, Value>, key: &str) -> Result<usize, OcpError> {
    obj.get(key)
        .and_then(Value::as_u64)
        .map(|v| v as usize)
        .ok_or_else(|| err(key, "missing or not a non-negative integer"))
}

fn number(v: &Value, path: &str) -> Result<f64, OcpError> {
    let x = v.as_f64().ok_or_else(|| err(path, "expected a number"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(err(path, "not finite"))
    }
}

fn vector(v: &Value, path: &str, len: usize) -> Result<DVector<f64>, OcpError> {
    let a = v.as_array().ok_or_else(|| err(path, "expected an array"))?;
    if a.len() != len {
        return Err(err(
            path,
            format!("expected {len} entries, got {}", a.len()),
        ));
    }
    let mut out = DVector::zeros(len);
    for (i, x) in a.iter().enumerate() {
        out[i] = number(x, &format!("{path}[{i}]"))?;
    }
    Ok(out)
}

/// A bound vector: `null` entries are "no bound" (`fill`).
fn bounds(v: &Value, path: &str, len: usize, fill: f64) -> Result<DVector<f64>, OcpError> {
    let a = v.as_array().ok_or_else(|| err(path, "expected an array"))?;
    if a.len() != len {
        return Err(err(
            path,
            format!("expected {len} entries, got {}", a.len()),
        ));
    }
    let mut out = DVector::from_element(len, fill);
    for (i, x) in a.iter().enumerate() {
        if !x.is_null() {
            out[i] = number(x, &format!("{path}[{i}]"))?;
        }
    }
    Ok(out)
}

fn matrix(v: &Value, path: &str, rows: usize, cols: usize) -> Result<DMatrix<f64>, OcpError> {
    let a = v
        .as_array()
        .ok_or_else(|| err(path, "expected an array of rows"))?;
    if a.len() != rows {
        return Err(err(path, format!("expected {rows} rows, got {}", a.len())));
    }
    let mut out = DMatrix::zeros(rows, cols);
    for (i, row) in a.iter().enumerate() {
        let r = vector(row, &format!("{path}[{i}]"), cols)?;
        out.set_row(i, &r.transpose());
    }
    Ok(out)
}

fn opt_matrix(
    obj: &Map<String, Value>,
    key: &str,
    path: &str,
    rows: usize,
    cols: usize,
) -> Result<Option<DMatrix<f64>>, OcpError> {
    get(obj, key)
        .map(|v| matrix(v, &format!("{path}.{key}"), rows, cols))
        .transpose()
}

fn opt_vector(
    obj: &Map<String, Value>,
    key: &str,
    path: &str,
    len: usize,
) -> Result<Option<DVector<f64>>, OcpError> {
    get(obj, key)
        .map(|v| vector(v, &format!("{path}.{key}"), len))
        .transpose()
}

fn opt_bounds(
    obj: &Map<String, Value>,
    key: &str,
    path: &str,
    len: usize,
    fill: f64,
) -> Result<Option<DVector<f64>>, OcpError> {
    get(obj, key)
        .map(|v| bounds(v, &format!("{path}.{key}"), len, fill))
        .transpose()
}

/// Number of general rows of a stage object, from `lg`/`ug` (which must agree).
fn general_rows(obj: &Map<String, Value>, path: &str) -> Result<usize, OcpError> {
    let len = |k: &str| obj.get(k).and_then(Value::as_array).map(Vec::len);
    match (len("lg"), len("ug")) {
        (Some(a), Some(b)) if a != b => Err(err(
            &format!("{path}.lg"),
            format!("has {a} rows but ug has {b}"),
        )),
        (Some(a), _) | (None, Some(a)) => Ok(a),
        (None, None) => {
            if obj.contains_key("C") || obj.contains_key("D") {
                Err(err(
                    &format!("{path}.C"),
                    "general constraints need lg and/or ug",
                ))
            } else {
                Ok(0)
            }
        }
    }
}

fn soft(
    obj: &Map<String, Value>,
    path: &str,
    nx: usize,
) -> Result<Vec<Option<SoftPenalty>>, OcpError> {
    let mut out = vec![None; nx];
    let Some(v) = obj.get("soft_x") else {
        return Ok(out);
    };
    let p = format!("{path}.soft_x");
    let a = v.as_array().ok_or_else(|| err(&p, "expected an array"))?;
    if a.len() != nx {
        return Err(err(&p, format!("expected {nx} entries, got {}", a.len())));
    }
    for (i, e) in a.iter().enumerate() {
        if e.is_null() {
            continue;
        }
        let o = e
            .as_object()
            .ok_or_else(|| err(&format!("{p}[{i}]"), "expected null or {\"l1\", \"l2\"}"))?;
        known_keys(o, &format!("{p}[{i}]"), &SOFT_KEYS)?;
        let w = |k: &str| {
            o.get(k)
                .map(|x| number(x, &format!("{p}[{i}].{k}")))
                .transpose()
                .map(|x| x.unwrap_or(0.0))
        };
        out[i] = Some(SoftPenalty {
            l1: w("l1")?,
            l2: w("l2")?,
        });
    }
    Ok(out)
}

/// Reads a QP from JSON text.
pub fn from_str(text: &str) -> Result<OcpQp, OcpError> {
    let root: Value =
        serde_json::from_str(text).map_err(|e| OcpError::Format(format!("not JSON: {e}")))?;
    let obj = root
        .as_object()
        .ok_or_else(|| err("(root)", "expected an object"))?;
    known_keys(obj, "", &ROOT_KEYS)?;
    match obj.get("format").and_then(Value::as_str) {
        Some(FORMAT) => {}
        Some(other) => {
            return Err(err(
                "format",
                format!("`{other}` is not supported (expected `{FORMAT}`)"),
            ))
        }
        None => return Err(err("format", format!("missing (expected `{FORMAT}`)"))),
    }
    let n = usize_of(obj, "N")?;
    let nx = usize_of(obj, "nx")?;
    let nu = usize_of(obj, "nu")?;
    at_most("N", n, MAX_HORIZON)?;
    at_most("nx", nx, MAX_STAGE_SIZE)?;
    at_most("nu", nu, MAX_STAGE_SIZE)?;
    let stages = obj
        .get("stages")
        .and_then(Value::as_array)
        .ok_or_else(|| err("stages", "missing or not an array"))?;
    if stages.len() != n {
        return Err(err(
            "stages",
            format!("expected N = {n} entries, got {}", stages.len()),
        ));
    }
    let empty = Map::new();
    let terminal = match obj.get("terminal") {
        None | Some(Value::Null) => &empty,
        Some(v) => v
            .as_object()
            .ok_or_else(|| err("terminal", "expected an object"))?,
    };
    known_keys(terminal, "terminal", &TERMINAL_KEYS)?;
    let mut dims = OcpDims::new(n, nx, nu).map_err(|e| err("N/nx/nu", e))?;
    let mut stage_objs = Vec::with_capacity(n + 1);
    for (k, s) in stages.iter().enumerate() {
        let path = format!("stages[{k}]");
        let o = s
            .as_object()
            .ok_or_else(|| err(&path, "expected an object"))?;
        known_keys(o, &path, &STAGE_KEYS)?;
        dims.ng[k] = general_rows(o, &path)?;
        at_most(&format!("{path}.lg"), dims.ng[k], MAX_STAGE_SIZE)?;
        stage_objs.push((path, o));
    }
    dims.ng[n] = general_rows(terminal, "terminal")?;
    at_most("terminal.lg", dims.ng[n], MAX_STAGE_SIZE)?;
    storage_fits(n, nx, nu, &dims.ng)?;
    stage_objs.push(("terminal".to_string(), terminal));
    let mut qp = OcpQp::new(dims.clone())?;
    qp.x0 = vector(obj.get("x0").ok_or_else(|| err("x0", "missing"))?, "x0", nx)?;
    for (k, (path, o)) in stage_objs.into_iter().enumerate() {
        let st = &mut qp.stages[k];
        let nuk = dims.nu_at(k);
        let ng = dims.ng[k];
        let required = |key: &str, rows: usize, cols: usize| -> Result<DMatrix<f64>, OcpError> {
            let v = o
                .get(key)
                .ok_or_else(|| err(&format!("{path}.{key}"), "missing"))?;
            matrix(v, &format!("{path}.{key}"), rows, cols)
        };
        if k < n {
            st.a = required("A", nx, nx)?;
            st.b = required("B", nx, nu)?;
            st.r_mat = required("R", nu, nu)?;
            if let Some(c) = opt_vector(o, "c", &path, nx)? {
                st.c = c;
            }
            if let Some(s) = opt_matrix(o, "S", &path, nu, nx)? {
                st.s_mat = s;
            }
            if let Some(r) = opt_vector(o, "r", &path, nu)? {
                st.r = r;
            }
            if let Some(b) = opt_bounds(o, "lbu", &path, nuk, f64::NEG_INFINITY)? {
                st.lbu = b;
            }
            if let Some(b) = opt_bounds(o, "ubu", &path, nuk, f64::INFINITY)? {
                st.ubu = b;
            }
            if let Some(d) = opt_matrix(o, "D", &path, ng, nu)? {
                st.dg = d;
            }
        }
        st.q_mat = match o.get("Q") {
            Some(v) => matrix(v, &format!("{path}.Q"), nx, nx)?,
            None if k == n => DMatrix::zeros(nx, nx),
            None => return Err(err(&format!("{path}.Q"), "missing")),
        };
        if let Some(q) = opt_vector(o, "q", &path, nx)? {
            st.q = q;
        }
        if k > 0 {
            if let Some(b) = opt_bounds(o, "lbx", &path, nx, f64::NEG_INFINITY)? {
                st.lbx = b;
            }
            if let Some(b) = opt_bounds(o, "ubx", &path, nx, f64::INFINITY)? {
                st.ubx = b;
            }
        }
        if let Some(c) = opt_matrix(o, "C", &path, ng, nx)? {
            st.cg = c;
        }
        if let Some(b) = opt_bounds(o, "lg", &path, ng, f64::NEG_INFINITY)? {
            st.lg = b;
        }
        if let Some(b) = opt_bounds(o, "ug", &path, ng, f64::INFINITY)? {
            st.ug = b;
        }
        st.soft = soft(o, &path, nx)?;
    }
    qp.validate().map_err(|e| OcpError::Format(e.to_string()))?;
    Ok(qp)
}

fn rows(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|i| Value::Array((0..m.ncols()).map(|j| json!(m[(i, j)])).collect()))
            .collect(),
    )
}

fn vals(v: &DVector<f64>) -> Value {
    Value::Array(v.iter().map(|x| json!(x)).collect())
}

fn bound_vals(v: &DVector<f64>) -> Value {
    Value::Array(
        v.iter()
            .map(|x| if x.is_finite() { json!(x) } else { Value::Null })
            .collect(),
    )
}

fn soft_vals(s: &[Option<SoftPenalty>]) -> Option<Value> {
    s.iter().any(Option::is_some).then(|| {
        Value::Array(
            s.iter()
                .map(|p| p.map_or(Value::Null, |p| json!({"l1": p.l1, "l2": p.l2})))
                .collect(),
        )
    })
}

/// Writes a QP as JSON (`meta`, if given, is stored under the key `meta`).
pub fn to_value(qp: &OcpQp, meta: Option<Value>) -> Value {
    let d = &qp.dims;
    let mut stages = Vec::with_capacity(d.n);
    for k in 0..d.n {
        let st = &qp.stages[k];
        let mut o = Map::new();
        o.insert("A".into(), rows(&st.a));
        o.insert("B".into(), rows(&st.b));
        o.insert("c".into(), vals(&st.c));
        o.insert("Q".into(), rows(&st.q_mat));
        o.insert("S".into(), rows(&st.s_mat));
        o.insert("R".into(), rows(&st.r_mat));
        o.insert("q".into(), vals(&st.q));
        o.insert("r".into(), vals(&st.r));
        o.insert("lbu".into(), bound_vals(&st.lbu));
        o.insert("ubu".into(), bound_vals(&st.ubu));
        if k > 0 {
            o.insert("lbx".into(), bound_vals(&st.lbx));
            o.insert("ubx".into(), bound_vals(&st.ubx));
        }
        if d.ng[k] > 0 {
            o.insert("C".into(), rows(&st.cg));
            o.insert("D".into(), rows(&st.dg));
            o.insert("lg".into(), bound_vals(&st.lg));
            o.insert("ug".into(), bound_vals(&st.ug));
        }
        if let Some(s) = soft_vals(&st.soft) {
            o.insert("soft_x".into(), s);
        }
        stages.push(Value::Object(o));
    }
    let t = &qp.stages[d.n];
    let mut term = Map::new();
    term.insert("Q".into(), rows(&t.q_mat));
    term.insert("q".into(), vals(&t.q));
    term.insert("lbx".into(), bound_vals(&t.lbx));
    term.insert("ubx".into(), bound_vals(&t.ubx));
    if d.ng[d.n] > 0 {
        term.insert("C".into(), rows(&t.cg));
        term.insert("lg".into(), bound_vals(&t.lg));
        term.insert("ug".into(), bound_vals(&t.ug));
    }
    if let Some(s) = soft_vals(&t.soft) {
        term.insert("soft_x".into(), s);
    }
    let mut root = Map::new();
    root.insert("format".into(), json!(FORMAT));
    root.insert("N".into(), json!(d.n));
    root.insert("nx".into(), json!(d.nx));
    root.insert("nu".into(), json!(d.nu));
    root.insert("x0".into(), vals(&qp.x0));
    root.insert("stages".into(), Value::Array(stages));
    root.insert("terminal".into(), Value::Object(term));
    if let Some(m) = meta {
        root.insert("meta".into(), m);
    }
    Value::Object(root)
}

/// The solution JSON of the format (`status`, `iterations`, `objective`, `x`, `u`,
/// `solve_time_us`, `solver`).
pub fn solution_value(sol: &OcpQpSol, info: &SolveInfo, solver: &str) -> Value {
    json!({
        "status": info.status.as_str(),
        "iterations": info.iterations,
        "objective": info.objective,
        "x": sol.x.iter().map(vals).collect::<Vec<_>>(),
        "u": sol.u.iter().map(vals).collect::<Vec<_>>(),
        "solve_time_us": info.solve_time_us,
        "solver": solver,
    })
}
