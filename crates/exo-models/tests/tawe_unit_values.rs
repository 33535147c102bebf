//! The forearm + TAWE tree against the authors' unit values at the three states of
//! `tawe_unit_values.csv` (tawe-model.md §14): all 26 frames, M (9x9), Q_I, Q_F, J_u (the four
//! torque inputs), the constraint Jacobian J (7x9), dJ/dt qd and r. 1e-9 relative.

mod common;

use common::{block_scale, check_block, check_tree, UnitValues, EXO_FRAMES, FOREARM_FRAMES};
use exo_models::{TaweModel, TaweParams};
use multibody::{Constraints, Plant};
use nalgebra::SVector;

#[test]
fn tawe_tree_matches_the_authors_unit_values() {
    let uv = UnitValues::load();
    let model = TaweModel::new(&TaweParams::simulation()).unwrap();
    assert_eq!(model.full_dof(), 9);
    let tree = model.tree();
    let cons = model.constrained().constraints();
    for state in UnitValues::STATES {
        let q = SVector::<f64, 9>::from_fn(|i, _| uv.get(state, "x", i, 0));
        let qd = SVector::<f64, 9>::from_fn(|i, _| uv.get(state, "x", 9 + i, 0));
        let frames: Vec<&str> = FOREARM_FRAMES.iter().chain(&EXO_FRAMES).copied().collect();
        let kin = check_tree(&uv, state, tree, &frames, 4);
        let e = cons.evaluate(tree, &kin, &q);
        let jdot = cons.velocity_product(tree, &kin, &q, &qd);
        check_block(&uv, state, "J", "J", (7, 9), None, 1e-9, |r, c| {
            e.jacobian[(r, c)]
        });
        check_block(
            &uv,
            state,
            "kappa_exact",
            "dJ/dt qd",
            (7, 1),
            None,
            1e-9,
            |r, _| jdot[r],
        );
        let rs = block_scale(&uv, state, "r", 7, 1).max(1e-6);
        check_block(&uv, state, "r", "r", (7, 1), Some(rs), 1e-9, |r, _| {
            e.residual[r]
        });
    }
}
