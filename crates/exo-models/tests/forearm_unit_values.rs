//! The forearm chain against the authors' unit values (tawe-model.md §14) at the three states
//! of `tawe_unit_values.csv`: frames, the wrist block of M and of the forces, the human input
//! map and the wrist constraint row. The exoskeleton bodies do not move with the wrist
//! coordinates, so the wrist 3x3 block of the full model is the forearm-only model.

mod common;

use common::{check_rel, UnitValues};
use exo_models::wrist;
use exo_models::{ForearmModel, TaweParams};
use nalgebra::Vector3;

const FRAMES: [&str; 10] = [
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

#[test]
fn forearm_chain_matches_the_authors_unit_values() {
    let uv = UnitValues::load();
    let model = ForearmModel::new(&TaweParams::simulation()).unwrap();
    let tree = model.constrained().tree();
    for state in UnitValues::STATES {
        let q = Vector3::from_fn(|i, _| uv.get(state, "x", i, 0));
        let qd = Vector3::from_fn(|i, _| uv.get(state, "x", 9 + i, 0));
        let kin = tree.kinematics(&q, &qd);
        for name in FRAMES {
            let f = kin.frame(tree.frame_index(name).unwrap());
            for i in 0..3 {
                let p = uv.get(state, &format!("p_{name}"), i, 0);
                check_rel(
                    &format!("{state} p_{name}[{i}]"),
                    f.origin[i],
                    p,
                    0.3,
                    1e-12,
                );
                for j in 0..3 {
                    let r = uv.get(state, &format!("R_{name}"), i, j);
                    check_rel(
                        &format!("{state} R_{name}[{i},{j}]"),
                        f.rotation[(i, j)],
                        r,
                        1.0,
                        1e-12,
                    );
                }
            }
        }
        let terms = tree.dynamics_terms(&kin, &qd);
        let m_scale = (0..3)
            .map(|i| uv.get(state, "M", i, i).abs())
            .fold(0.0, f64::max);
        let qf = terms.gravity + terms.damping;
        let f_scale = (0..3)
            .map(|i| uv.get(state, "Q_F", i, 0).abs())
            .fold(0.0, f64::max);
        let qi_scale = (0..3)
            .map(|i| uv.get(state, "Q_I", i, 0).abs())
            .fold(1e-12, f64::max);
        for i in 0..3 {
            for j in 0..3 {
                check_rel(
                    &format!("{state} M[{i},{j}]"),
                    terms.mass[(i, j)],
                    uv.get(state, "M", i, j),
                    m_scale,
                    1e-9,
                );
            }
            check_rel(
                &format!("{state} Q_F[{i}]"),
                qf[i],
                uv.get(state, "Q_F", i, 0),
                f_scale,
                1e-9,
            );
            check_rel(
                &format!("{state} Q_I[{i}]"),
                terms.inertial[i],
                uv.get(state, "Q_I", i, 0),
                qi_scale,
                1e-9,
            );
            for c in 0..2 {
                let col = tree.input_column(&kin, c);
                check_rel(
                    &format!("{state} J_u[{i},{c}]"),
                    col[i],
                    uv.get(state, "Ju", i, c),
                    1.0,
                    1e-12,
                );
            }
        }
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
