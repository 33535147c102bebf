//! Misuse is an error; non-convergence is a status and never reported as solved.

mod common;

use common::{random_qp, Spec};
use ocp_qp::{IpmSettings, OcpDims, OcpError, OcpQp, OcpQpSol, RiccatiIpm, SolveStatus};

#[test]
fn bad_dimensions_and_settings_are_errors() {
    assert!(matches!(OcpDims::new(0, 2, 1), Err(OcpError::Dimension(_))));
    assert!(matches!(
        OcpDims::new(3, 2, 1).unwrap().with_general(4, 1),
        Err(OcpError::Dimension(_))
    ));
    let dims = OcpDims::new(3, 2, 1).unwrap();
    for bad in [
        IpmSettings {
            tol_stationarity: 0.0,
            ..IpmSettings::default()
        },
        IpmSettings {
            max_iterations: 0,
            ..IpmSettings::default()
        },
        IpmSettings {
            step_fraction: 1.0,
            ..IpmSettings::default()
        },
        IpmSettings {
            tol_complementarity: f64::NAN,
            ..IpmSettings::default()
        },
    ] {
        assert!(matches!(
            RiccatiIpm::new(&dims, bad),
            Err(OcpError::Settings(_))
        ));
    }
    let qp = random_qp(
        Spec {
            n: 4,
            nx: 2,
            nu: 1,
            active: false,
            general: false,
            soft: false,
        },
        1,
    );
    let mut ipm = RiccatiIpm::new(&dims, IpmSettings::default()).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    assert_eq!(
        ipm.solve(&qp, &mut sol).unwrap_err(),
        OcpError::DimsMismatch
    );
    let mut bad = OcpQp::new(dims.clone()).unwrap();
    bad.stages[1].lbx[0] = 2.0;
    bad.stages[1].ubx[0] = 1.0;
    assert!(matches!(bad.validate(), Err(OcpError::Data(_))));
    bad.stages[1].lbx[0] = f64::NAN;
    assert!(bad.validate().is_err());
}

#[test]
fn an_iteration_cap_is_a_status_not_a_solution() {
    let qp = random_qp(
        Spec {
            n: 15,
            nx: 4,
            nu: 2,
            active: true,
            general: true,
            soft: true,
        },
        5,
    );
    let mut ipm = RiccatiIpm::new(
        &qp.dims,
        IpmSettings {
            max_iterations: 2,
            ..IpmSettings::default()
        },
    )
    .unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    let info = ipm.solve(&qp, &mut sol).unwrap();
    assert_eq!(info.status, SolveStatus::MaxIterations);
    assert_eq!(info.iterations, 2);
    assert!(info.res_stationarity.is_finite());
}

#[test]
fn non_finite_data_ends_in_a_status() {
    let mut qp = random_qp(
        Spec {
            n: 5,
            nx: 2,
            nu: 1,
            active: false,
            general: false,
            soft: false,
        },
        9,
    );
    qp.stages[2].q[0] = f64::NAN;
    let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings::default()).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    let info = ipm.solve(&qp, &mut sol).unwrap();
    assert_eq!(info.status, SolveStatus::NumericalError);
}

#[test]
fn warm_start_from_the_previous_solution_needs_fewer_iterations() {
    let qp = random_qp(
        Spec {
            n: 20,
            nx: 4,
            nu: 2,
            active: true,
            general: false,
            soft: false,
        },
        21,
    );
    let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings::default()).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    let cold = ipm.solve(&qp, &mut sol).unwrap();
    assert_eq!(cold.status, SolveStatus::Solved);
    ipm.set_settings(IpmSettings {
        warm_start: true,
        ..IpmSettings::default()
    })
    .unwrap();
    let warm = ipm.solve(&qp, &mut sol).unwrap();
    assert_eq!(warm.status, SolveStatus::Solved);
    println!(
        "cold {} iterations, warm {}",
        cold.iterations, warm.iterations
    );
    assert!(
        warm.iterations * 2 <= cold.iterations,
        "cold {} warm {}",
        cold.iterations,
        warm.iterations
    );
}

#[test]
fn shifting_moves_the_plan_one_stage_on() {
    let qp = random_qp(
        Spec {
            n: 6,
            nx: 2,
            nu: 1,
            active: false,
            general: false,
            soft: false,
        },
        4,
    );
    let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings::default()).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    ipm.solve(&qp, &mut sol).unwrap();
    let before = sol.clone();
    sol.shift();
    ipm.shift();
    for k in 0..5 {
        assert_eq!(sol.u[k], before.u[k + 1]);
        assert_eq!(sol.x[k], before.x[k + 1]);
    }
    assert_eq!(sol.u[5], before.u[5]);
    assert_eq!(sol.x[6], before.x[6]);
    // A warm start from the shifted plan still solves.
    ipm.set_settings(IpmSettings {
        warm_start: true,
        ..IpmSettings::default()
    })
    .unwrap();
    assert_eq!(
        ipm.solve(&qp, &mut sol).unwrap().status,
        SolveStatus::Solved
    );
}

#[test]
fn active_set_misuse_is_an_error_and_a_non_convex_qp_a_status() {
    use ocp_qp::{ActiveSetSettings, ActiveSetSolver};
    let dims = OcpDims::new(3, 2, 1).unwrap();
    for bad in [
        ActiveSetSettings {
            tol_primal: 0.0,
            ..ActiveSetSettings::default()
        },
        ActiveSetSettings {
            tol_primal: f64::NAN,
            ..ActiveSetSettings::default()
        },
        ActiveSetSettings {
            max_iterations: 0,
            ..ActiveSetSettings::default()
        },
    ] {
        assert!(matches!(
            ActiveSetSolver::new(&dims, bad),
            Err(OcpError::Settings(_))
        ));
    }
    let spec = Spec {
        n: 4,
        nx: 2,
        nu: 1,
        active: false,
        general: false,
        soft: false,
    };
    let qp = random_qp(spec, 1);
    let mut solver = ActiveSetSolver::new(&dims, ActiveSetSettings::default()).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    assert_eq!(
        solver.solve(&qp, &mut sol).unwrap_err(),
        OcpError::DimsMismatch
    );
    assert_eq!(solver.prepare(&qp).unwrap_err(), OcpError::DimsMismatch);
    // A QP of the right dimensions with a wrongly shaped matrix or vector (the fields are
    // public) is an error for both solvers, not an out-of-bounds panic.
    let good = qp.clone();
    let mut ipm = RiccatiIpm::new(&good.dims, IpmSettings::default()).unwrap();
    let mut aset = ActiveSetSolver::new(&good.dims, ActiveSetSettings::default()).unwrap();
    let mut gsol = OcpQpSol::new(&good.dims);
    for breakage in 0..2 {
        let mut bad = good.clone();
        if breakage == 0 {
            bad.stages[2].a = nalgebra::DMatrix::zeros(1, 1);
        } else {
            bad.stages[3].lbx = nalgebra::DVector::zeros(1);
        }
        assert_eq!(
            ipm.solve(&bad, &mut gsol).unwrap_err(),
            OcpError::DimsMismatch
        );
        assert_eq!(aset.prepare(&bad).unwrap_err(), OcpError::DimsMismatch);
        assert_eq!(
            aset.solve(&bad, &mut gsol).unwrap_err(),
            OcpError::DimsMismatch
        );
    }
    // A negative input Hessian: the condensed Hessian is not positive definite. Reported as a
    // numerical error, never as solved; a convex QP afterwards solves again.
    let mut solver = ActiveSetSolver::new(&qp.dims, ActiveSetSettings::default()).unwrap();
    let mut concave = qp.clone();
    for st in concave.stages.iter_mut().take(4) {
        st.r_mat[(0, 0)] = -50.0;
        st.s_mat.fill(0.0);
    }
    let info = solver.solve(&concave, &mut sol).unwrap();
    assert_eq!(info.status, SolveStatus::NumericalError);
    let info = solver.solve(&qp, &mut sol).unwrap();
    assert_eq!(info.status, SolveStatus::Solved);
    // NaN data: not solved.
    let mut nan = qp.clone();
    nan.x0[0] = f64::NAN;
    let info = solver.solve(&nan, &mut sol).unwrap();
    assert_ne!(info.status, SolveStatus::Solved);
}
