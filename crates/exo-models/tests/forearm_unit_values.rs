//! The forearm chain against the authors' unit values (tawe-model.md §14) at the three states
//! of `tawe_unit_values.csv`: frames, the wrist block of M and of the forces, the human input
//! map and the wrist constraint row. The exoskeleton bodies do not move with the wrist
//! coordinates, so the wrist 3x3 block of the full model is the forearm-only model.

mod common;

use common::{check_rel, check_tree, UnitValues, FOREARM_FRAMES};
use exo_models::wrist;
use exo_models::{ForearmModel, TaweParams};
use nalgebra::Vector3;

#[test]
fn forearm_chain_matches_the_authors_unit_values() {
    let uv = UnitValues::load();
    let model = ForearmModel::new(&TaweParams::simulation()).unwrap();
    let tree = model.constrained().tree();
    for state in UnitValues::STATES {
        let q = Vector3::from_fn(|i, _| uv.get(state, "x", i, 0));
        let qd = Vector3::from_fn(|i, _| uv.get(state, "x", 9 + i, 0));
        check_tree(&uv, state, tree, &FOREARM_FRAMES, 2);
        // The wrist row of the constraints (row 7, index 6): holonomic form, s = sigma(q),
        // which differs from the authors' integrated s by <= 2e-10 (tawe-model.md §8.3).
        let (r, g) = wrist::gradient([q[0], q[1], q[2]]);
        let jdot = wrist::velocity_product([q[0], q[1], q[2]], [qd[0], qd[1], qd[2]]);
        check_rel(
            &format!("{state} r7"),
            r,
            uv.get(state, "r", 6, 0),
            1.0,
            1e-12,
        );
        for c in 0..3 {
            check_rel(
                &format!("{state} J7[{c}]"),
                g[c],
                uv.get(state, "J", 6, c),
                1.0,
                1e-9,
            );
        }
        let k = uv.get(state, "kappa_exact", 6, 0);
        check_rel(
            &format!("{state} dJ7/dt qd"),
            jdot,
            k,
            k.abs().max(1e-3),
            1e-9,
        );
    }
}
