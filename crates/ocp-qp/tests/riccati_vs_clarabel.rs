//! RiccatiIpm against Clarabel and against a dense KKT solve.

mod common;

use common::{max_diff, random_qp, specs, warm_resolves_match_cold, Spec};
use nalgebra::{DMatrix, DVector};
use ocp_qp::clarabel_backend::ClarabelBackend;
use ocp_qp::{
    ActiveSetSettings, ActiveSetSolver, Backend, IpmSettings, OcpQp, OcpQpSol, OcpSolver,
    RiccatiIpm, SolveStatus, SolverKind,
};
use proptest::prelude::*;

/// Tight tolerances (and the polish of the accurate preset): an interior point's distance to
/// the optimum scales with the remaining complementarity, and the comparisons are on the
/// solution itself.
fn tight() -> IpmSettings {
    IpmSettings {
        tol_stationarity: 1e-10,
        tol_feasibility: 1e-10,
        tol_complementarity: 1e-11,
        ..IpmSettings::accurate()
    }
}

fn compare(spec: Spec, seed: u64) -> Result<(), TestCaseError> {
    compare_qp(&random_qp(spec, seed), spec, seed)
}

/// [`compare`] on a given QP (`spec` and `seed` name it in the messages).
fn compare_qp(qp: &OcpQp, spec: Spec, seed: u64) -> Result<(), TestCaseError> {
    let mut ipm = RiccatiIpm::new(&qp.dims, tight()).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    let info = ipm.solve(qp, &mut sol).unwrap();
    let (ref_sol, ref_info) = ClarabelBackend {
        tolerance: 1e-12,
        max_iterations: 500,
    }
    .solve(qp)
    .unwrap();
    prop_assert_eq!(
        ref_info.status,
        SolveStatus::Solved,
        "clarabel: {:?}",
        ref_info
    );
    prop_assert_eq!(
        info.status,
        SolveStatus::Solved,
        "riccati: {:?} spec {:?} seed {}",
        info,
        spec,
        seed
    );
    let gap = (info.objective - ref_info.objective).abs() / ref_info.objective.abs().max(1.0);
    let dx = max_diff(&sol.x, &ref_sol.x);
    let du = max_diff(&sol.u, &ref_sol.u);
    prop_assert!(
        gap < 1e-6,
        "objective gap {:e} ({} vs {})",
        gap,
        info.objective,
        ref_info.objective
    );
    if dx >= 1e-6 || du >= 1e-6 {
        // Clarabel at 1e-12 is itself off by a few 1e-6 on about one random QP in 1500 (weakly
        // active rows): the exact active set arbitrates — the interior point must match it,
        // and Clarabel's point must be no better.
        let mut exact = ActiveSetSolver::new(&qp.dims, ActiveSetSettings::default()).unwrap();
        let mut ex = OcpQpSol::new(&qp.dims);
        let ex_info = exact.solve(qp, &mut ex).unwrap();
        prop_assert_eq!(ex_info.status, SolveStatus::Solved);
        let d = max_diff(&sol.x, &ex.x).max(max_diff(&sol.u, &ex.u));
        prop_assert!(
            d < 1e-8
                && ex_info.objective
                    <= ref_info.objective + 1e-9 * ref_info.objective.abs().max(1.0),
            "|x - x*| = {:e}, |u - u*| = {:e} from Clarabel, {:e} from the exact solution",
            dx,
            du,
            d
        );
    }
    let recomputed = qp.objective(&sol.x, &sol.u);
    prop_assert!((recomputed - info.objective).abs() < 1e-8 * recomputed.abs().max(1.0));
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(42), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_qps_match_clarabel((spec, seed) in specs()) {
        compare(spec, seed)?;
    }

    /// The warm start (the previous solve's primal and multipliers, as is) after vector
    /// changes: the same answers as cold solves, to the interior point's accuracy.
    #[test]
    fn warm_starts_after_vector_changes_match_cold_solves((spec, seed) in specs()) {
        let settings = IpmSettings {
            warm_start: true,
            ..tight()
        };
        let make = |d: &_| RiccatiIpm::new(d, settings).unwrap();
        warm_resolves_match_cold(spec, seed, make, 1e-6, 1e-9)?;
    }
}

/// General rows with one finite side (the random QPs' are two-sided, which the rows handle in
/// pairs): every other row's lower bound dropped, and the upper of the rest.
#[test]
fn one_sided_general_rows_match_clarabel() {
    for seed in 0..8 {
        let spec = Spec {
            n: 12,
            nx: 3,
            nu: 2,
            active: seed % 2 == 0,
            general: true,
            soft: seed >= 4,
        };
        let mut qp = random_qp(spec, 9200 + seed);
        let mut dropped = 0;
        for st in qp.stages.iter_mut() {
            for i in 0..st.lg.len() {
                if (i + dropped) % 2 == 0 {
                    st.lg[i] = f64::NEG_INFINITY;
                } else {
                    st.ug[i] = f64::INFINITY;
                }
            }
            dropped += st.lg.len();
        }
        assert!(dropped > 0, "seed {seed}: no general rows");
        compare_qp(&qp, spec, 9200 + seed).unwrap();
    }
}

/// More than eight states or inputs: the column kernels (`riccati::combine`, eight rows at a
/// time) take several chunks per column, a path the property tests' sizes (up to eight)
/// do not reach.
#[test]
fn more_than_eight_states_or_inputs_match_clarabel() {
    let sizes = [(6, 11, 3), (4, 3, 9), (3, 17, 10)];
    for (i, &(n, nx, nu)) in sizes.iter().enumerate() {
        for seed in 0..4 {
            let spec = Spec {
                n,
                nx,
                nu,
                active: seed % 2 == 0,
                general: seed % 3 == 0,
                soft: seed >= 2,
            };
            compare(spec, 9100 + 10 * i as u64 + seed).unwrap();
        }
    }
}

/// QPs of the random generator on which the interior point, solved to complementarity 1e-11,
/// stops 2e-6 to 2e-5 away from the optimum (weakly active rows: found by a 3000-QP sweep,
/// seed 7): polished, it matches the exact active-set solution to round-off. The second needs
/// the polish to change the role of a row the iterate misjudged. On the last (3000-QP sweep,
/// seed 11) the active rows are nearly dependent and the polish's method of multipliers
/// converges slowly: with 6 rounds (`POLISH_ROUNDS`) the polish was dropped and the solution
/// stayed 2.6e-8 from the exact one.
#[test]
fn polish_makes_degenerate_qps_exact() {
    let cases = [
        (
            Spec {
                n: 26,
                nx: 1,
                nu: 1,
                active: true,
                general: true,
                soft: false,
            },
            6808710675003322395,
        ),
        (
            Spec {
                n: 38,
                nx: 1,
                nu: 2,
                active: true,
                general: true,
                soft: false,
            },
            1408039476067895707,
        ),
        (
            Spec {
                n: 39,
                nx: 4,
                nu: 2,
                active: false,
                general: false,
                soft: true,
            },
            6078481964917569599,
        ),
        (
            Spec {
                n: 23,
                nx: 1,
                nu: 3,
                active: true,
                general: true,
                soft: false,
            },
            13077808099874369167,
        ),
        (
            Spec {
                n: 18,
                nx: 6,
                nu: 1,
                active: true,
                general: false,
                soft: true,
            },
            3954595851556577513,
        ),
    ];
    for (spec, seed) in cases {
        let qp = random_qp(spec, seed);
        let mut exact = ActiveSetSolver::new(&qp.dims, ActiveSetSettings::default()).unwrap();
        let mut reference = OcpQpSol::new(&qp.dims);
        assert_eq!(
            exact.solve(&qp, &mut reference).unwrap().status,
            SolveStatus::Solved
        );
        let settings = tight();
        assert!(settings.polish);
        let mut ipm = RiccatiIpm::new(&qp.dims, settings).unwrap();
        let mut sol = OcpQpSol::new(&qp.dims);
        let info = ipm.solve(&qp, &mut sol).unwrap();
        assert_eq!(
            info.status,
            SolveStatus::Solved,
            "{spec:?} {seed}: {info:?}"
        );
        let d = max_diff(&sol.x, &reference.x).max(max_diff(&sol.u, &reference.u));
        assert!(
            d < 1e-9,
            "{spec:?} {seed}: polished solution {d:e} from the exact one"
        );
        assert!(info.res_inequality <= 1e-10 && info.mu <= 1e-11, "{info:?}");
        let recomputed = qp.objective(&sol.x, &sol.u);
        assert!((recomputed - info.objective).abs() < 1e-9 * recomputed.abs().max(1.0));
    }
}

/// The unconstrained QP's KKT system, assembled densely and solved by LU.
#[test]
fn unconstrained_case_matches_a_dense_kkt_solve() {
    let spec = Spec {
        n: 6,
        nx: 3,
        nu: 2,
        active: false,
        general: false,
        soft: false,
    };
    let mut qp = random_qp(spec, 7);
    for st in qp.stages.iter_mut() {
        st.lbu.fill(f64::NEG_INFINITY);
        st.ubu.fill(f64::INFINITY);
        st.lbx.fill(f64::NEG_INFINITY);
        st.ubx.fill(f64::INFINITY);
    }
    let (n, nx, nu) = (6, 3, 2);
    let nz = n * (nu + nx);
    let neq = n * nx;
    let mut k = DMatrix::<f64>::zeros(nz + neq, nz + neq);
    let mut rhs = DVector::<f64>::zeros(nz + neq);
    let u_at = |k: usize| k * (nu + nx);
    let x_at = |k: usize| (k - 1) * (nu + nx) + nu;
    for (s, st) in qp.stages.iter().enumerate() {
        if s < n {
            let uo = u_at(s);
            k.view_mut((uo, uo), (nu, nu)).copy_from(&st.r_mat);
            for a in 0..nu {
                rhs[uo + a] -= st.r[a];
            }
            if s == 0 {
                let sx = &st.s_mat * &qp.x0;
                for a in 0..nu {
                    rhs[uo + a] -= sx[a];
                }
            } else {
                let xo = x_at(s);
                k.view_mut((uo, xo), (nu, nx)).copy_from(&st.s_mat);
                k.view_mut((xo, uo), (nx, nu))
                    .copy_from(&st.s_mat.transpose());
            }
        }
        if s > 0 {
            let xo = x_at(s);
            k.view_mut((xo, xo), (nx, nx)).copy_from(&st.q_mat);
            for a in 0..nx {
                rhs[xo + a] -= st.q[a];
            }
        }
    }
    for s in 0..n {
        let st = &qp.stages[s];
        let row = nz + s * nx;
        // x_{s+1} - A x_s - B u_s = c_s (+ A x0 at s = 0)
        for a in 0..nx {
            k[(row + a, x_at(s + 1) + a)] = 1.0;
            k[(x_at(s + 1) + a, row + a)] = 1.0;
        }
        let mb = -&st.b;
        k.view_mut((row, u_at(s)), (nx, nu)).copy_from(&mb);
        k.view_mut((u_at(s), row), (nu, nx))
            .copy_from(&mb.transpose());
        let mut c = st.c.clone();
        if s == 0 {
            c += &st.a * &qp.x0;
        } else {
            let ma = -&st.a;
            k.view_mut((row, x_at(s)), (nx, nx)).copy_from(&ma);
            k.view_mut((x_at(s), row), (nx, nx))
                .copy_from(&ma.transpose());
        }
        rhs.rows_mut(row, nx).copy_from(&c);
    }
    let z = k.lu().solve(&rhs).unwrap();
    let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings::default()).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    let info = ipm.solve(&qp, &mut sol).unwrap();
    assert_eq!(info.status, SolveStatus::Solved);
    assert!(
        info.iterations <= 2,
        "an unconstrained QP takes one Newton step ({} iterations)",
        info.iterations
    );
    for s in 0..n {
        assert!((sol.u[s].clone() - z.rows(u_at(s), nu)).amax() < 1e-9);
        assert!((sol.x[s + 1].clone() - z.rows(x_at(s + 1), nx)).amax() < 1e-9);
        // Multipliers: the dense system's are -pi.
        assert!((sol.pi[s].clone() + z.rows(nz + s * nx, nx)).amax() < 1e-8);
    }
}

#[test]
fn infeasible_qp_is_reported_by_every_solver() {
    // u_0 in [1, 2] but the dynamics force x_1 = u_0 while x_1 <= 0.
    let spec = Spec {
        n: 3,
        nx: 2,
        nu: 1,
        active: false,
        general: false,
        soft: false,
    };
    let mut qp = random_qp(spec, 3);
    for st in qp.stages.iter_mut() {
        st.lbx.fill(f64::NEG_INFINITY);
        st.ubx.fill(f64::INFINITY);
        st.lbu.fill(f64::NEG_INFINITY);
        st.ubu.fill(f64::INFINITY);
    }
    qp.x0.fill(0.0);
    qp.stages[0].a.fill(0.0);
    qp.stages[0].c.fill(0.0);
    qp.stages[0].b.fill(0.0);
    qp.stages[0].b[(0, 0)] = 1.0;
    qp.stages[0].lbu[0] = 1.0;
    qp.stages[0].ubu[0] = 2.0;
    qp.stages[1].ubx[0] = 0.0;
    let (_, cl) = ClarabelBackend::default().solve(&qp).unwrap();
    assert_eq!(cl.status, SolveStatus::PrimalInfeasible);
    for kind in [SolverKind::Riccati, SolverKind::ActiveSet] {
        let mut solver = Backend::new(
            kind,
            &qp.dims,
            IpmSettings::default(),
            ActiveSetSettings::default(),
        )
        .unwrap();
        let mut sol = OcpQpSol::new(&qp.dims);
        let info = solver.solve(&qp, &mut sol).unwrap();
        assert_eq!(
            info.status,
            SolveStatus::PrimalInfeasible,
            "{kind:?}: {info:?}"
        );
    }
}
