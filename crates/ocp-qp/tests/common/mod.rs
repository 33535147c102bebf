//! Random feasible OCP-QPs for the solver tests (deterministic from a seed).
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};
use ocp_qp::{OcpDims, OcpQp, OcpQpSol, OcpSolver, SoftPenalty, SolveStatus};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What to put into a random QP.
#[derive(Debug, Clone, Copy)]
pub struct Spec {
    pub n: usize,
    pub nx: usize,
    pub nu: usize,
    /// Bounds tight enough around a feasible trajectory that many are active.
    pub active: bool,
    /// General constraint rows (up to three per stage; see `random_qp`).
    pub general: bool,
    /// Some state bounds soft (and then possibly violated by the reference).
    pub soft: bool,
}

fn mat(rng: &mut ChaCha8Rng, r: usize, c: usize, scale: f64) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| rng.gen_range(-scale..scale))
}

fn vecr(rng: &mut ChaCha8Rng, n: usize, scale: f64) -> DVector<f64> {
    DVector::from_fn(n, |_, _| rng.gen_range(-scale..scale))
}

/// The property tests' QPs: N 1..40, nx 1..8, nu 1..4, bounds active or not, general rows or
/// not, soft bounds or not, and the seed.
pub fn specs() -> impl proptest::strategy::Strategy<Value = (Spec, u64)> {
    use proptest::prelude::*;
    (
        1usize..40,
        1usize..8,
        1usize..4,
        any::<bool>(),
        any::<bool>(),
        any::<bool>(),
        any::<u64>(),
    )
        .prop_map(|(n, nx, nu, active, general, soft, seed)| {
            (
                Spec {
                    n,
                    nx,
                    nu,
                    active,
                    general,
                    soft,
                },
                seed,
            )
        })
}

/// The largest entry-wise difference of two trajectories.
pub fn max_diff(a: &[DVector<f64>], b: &[DVector<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).amax())
        .fold(0.0, f64::max)
}

/// A strictly convex QP, feasible by construction (a random trajectory satisfies every hard
/// constraint).
pub fn random_qp(spec: Spec, seed: u64) -> OcpQp {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let Spec { n, nx, nu, .. } = spec;
    let mut dims = OcpDims::new(n, nx, nu).unwrap();
    // General rows: 0-3 per stage at random, or two per input stage (the MPC's layout, which
    // the solvers size at compile time), on the states and inputs or on the inputs alone.
    let layout = if spec.general { rng.gen_range(0..3) } else { 3 };
    let inputs_only = layout == 2;
    for k in 0..=n {
        let ng = match layout {
            0 => rng.gen_range(0..=3),
            1 if k == n => 2 * rng.gen_range(0..=1),
            1 | 2 if k < n => 2,
            _ => 0,
        };
        dims = dims.with_general(k, ng).unwrap();
    }
    let mut qp = OcpQp::new(dims.clone()).unwrap();
    qp.x0 = vecr(&mut rng, nx, 1.0);
    // Reference trajectory.
    let mut xs = vec![qp.x0.clone()];
    let mut us = Vec::new();
    for k in 0..n {
        let st = &mut qp.stages[k];
        st.a = DMatrix::identity(nx, nx) + mat(&mut rng, nx, nx, 0.15);
        st.b = mat(&mut rng, nx, nu, 1.0);
        st.c = vecr(&mut rng, nx, 0.1);
        let u = vecr(&mut rng, nu, 1.0);
        let x = &st.a * &xs[k] + &st.b * &u + &st.c;
        us.push(u);
        xs.push(x);
    }
    let width = |rng: &mut ChaCha8Rng| {
        if spec.active {
            rng.gen_range(0.01..0.3)
        } else {
            rng.gen_range(0.5..3.0)
        }
    };
    for k in 0..=n {
        let nuk = dims.nu_at(k);
        let ny = nx + nuk;
        let l = mat(&mut rng, ny, ny, 1.0);
        let h = l.transpose() * &l + DMatrix::identity(ny, ny) * 0.1;
        let st = &mut qp.stages[k];
        st.r_mat = h.view((0, 0), (nuk, nuk)).into_owned();
        st.s_mat = h.view((0, nuk), (nuk, nx)).into_owned();
        st.q_mat = h.view((nuk, nuk), (nx, nx)).into_owned();
        st.q = vecr(&mut rng, nx, 2.0);
        st.r = vecr(&mut rng, nuk, 2.0);
        for j in 0..nuk {
            if rng.gen_bool(0.7) {
                st.lbu[j] = us[k][j] - width(&mut rng);
            }
            if rng.gen_bool(0.7) {
                st.ubu[j] = us[k][j] + width(&mut rng);
            }
        }
        for j in 0..nx {
            let soft = spec.soft && k > 0 && rng.gen_bool(0.4);
            // A soft bound may cut the reference (its violation is paid for).
            let shift = if soft { rng.gen_range(-0.5..0.2) } else { 0.0 };
            if rng.gen_bool(0.6) {
                st.lbx[j] = xs[k][j] - width(&mut rng) - shift;
            }
            if rng.gen_bool(0.6) {
                st.ubx[j] = xs[k][j] + width(&mut rng) + shift;
            }
            if st.lbx[j] > st.ubx[j] {
                std::mem::swap(&mut st.lbx[j], &mut st.ubx[j]);
            }
            if soft {
                st.soft[j] = Some(SoftPenalty {
                    l1: rng.gen_range(0.5..20.0),
                    l2: rng.gen_range(0.0..5.0),
                });
            }
        }
        let ng = dims.ng[k];
        st.cg = if inputs_only {
            DMatrix::zeros(ng, nx)
        } else {
            mat(&mut rng, ng, nx, 1.0)
        };
        st.dg = mat(&mut rng, ng, nuk, 1.0);
        for i in 0..ng {
            let mut v = st.cg.row(i).dot(&xs[k].transpose());
            if nuk > 0 {
                v += st.dg.row(i).dot(&us[k].transpose());
            }
            st.lg[i] = v - width(&mut rng);
            st.ug[i] = v + width(&mut rng);
        }
    }
    qp.validate().unwrap();
    qp
}

pub mod paper;
pub mod sequence;

/// A receding-horizon-like sequence on the QP of `spec, seed`: the vectors (`q`, `r` by up to
/// 0.3, `x0` by up to 0.05) move four times, the matrices stay. `warm` (built once by `make`)
/// re-solves each from its previous solve; each must be `Solved` exactly when a fresh solver
/// from `make` is (a perturbed QP may be infeasible: never a wrong `Solved`; on the hardest
/// infeasible QPs the two may end with different failure statuses), and then equal it to
/// `tol` in `x` and `u` — or, with `objective_tol > 0` (interior points on degenerate QPs,
/// whose optimum is not unique to the solvers' accuracy), have objectives within
/// `objective_tol` relative.
pub fn warm_resolves_match_cold<S: OcpSolver>(
    spec: Spec,
    seed: u64,
    make: impl Fn(&OcpDims) -> S,
    tol: f64,
    objective_tol: f64,
) -> Result<(), proptest::test_runner::TestCaseError> {
    use proptest::{prop_assert, prop_assert_eq};
    let mut qp = random_qp(spec, seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut warm = make(&qp.dims);
    let mut wsol = OcpQpSol::new(&qp.dims);
    if warm.solve(&qp, &mut wsol).unwrap().status != SolveStatus::Solved {
        return Ok(());
    }
    for step in 0..4 {
        for st in qp.stages.iter_mut() {
            st.q.iter_mut().for_each(|v| *v += rng.gen_range(-0.3..0.3));
            st.r.iter_mut().for_each(|v| *v += rng.gen_range(-0.3..0.3));
        }
        qp.x0
            .iter_mut()
            .for_each(|v| *v += rng.gen_range(-0.05..0.05));
        let wi = warm.solve(&qp, &mut wsol).unwrap();
        let mut csol = OcpQpSol::new(&qp.dims);
        let ci = make(&qp.dims).solve(&qp, &mut csol).unwrap();
        prop_assert_eq!(
            wi.status == SolveStatus::Solved,
            ci.status == SolveStatus::Solved,
            "step {}: warm {:?}, cold {:?}",
            step,
            wi.status,
            ci.status
        );
        if ci.status == SolveStatus::Solved {
            let d = max_diff(&wsol.u, &csol.u).max(max_diff(&wsol.x, &csol.x));
            let gap = (wi.objective - ci.objective).abs() / ci.objective.abs().max(1.0);
            prop_assert!(
                d < tol || gap < objective_tol,
                "step {}: warm and cold differ by {:e} (objective gap {:e})",
                step,
                d,
                gap
            );
        }
    }
    Ok(())
}

/// Two copies of one solver (`pair` builds them for the dimensions: one running the AVX copy
/// of the kernels, one the baseline copy) solve the same QPs in order — 150 QPs of the
/// paper's saturating sequence, then each random `nx`-state QP of `seeds` (12 stages, 2
/// inputs, active bounds, general rows, soft bounds) followed by the same QP from another
/// initial state (`x0 * 0.8`) — shifting between solves when `shift`; every solve must agree
/// bit for bit: status, iterations, solution and objective.
pub fn assert_copies_agree(
    pair: impl Fn(&OcpDims) -> (Box<dyn OcpSolver>, Box<dyn OcpSolver>),
    shift: bool,
    nx: usize,
    seeds: std::ops::Range<u64>,
) {
    let spec = Spec {
        n: 12,
        nx,
        nu: 2,
        active: true,
        general: true,
        soft: true,
    };
    let compare = |qps: &[OcpQp], what: &str| {
        let dims = &qps[0].dims;
        let (mut fast, mut base) = pair(dims);
        let (mut sf, mut sb) = (OcpQpSol::new(dims), OcpQpSol::new(dims));
        for (k, qp) in qps.iter().enumerate() {
            if shift {
                fast.shift(&mut sf);
                base.shift(&mut sb);
            }
            let (i, j) = (
                fast.solve(qp, &mut sf).unwrap(),
                base.solve(qp, &mut sb).unwrap(),
            );
            assert_eq!(
                (i.status, i.iterations),
                (j.status, j.iterations),
                "{what} {k}"
            );
            assert!(sf == sb, "{what} {k}: solutions differ");
            assert!(i.objective.to_bits() == j.objective.to_bits(), "{what} {k}");
        }
    };
    let seq = sequence::closed_loop(sequence::Kind::Saturating, 20, 150, 2026);
    compare(&seq, "saturating QP");
    // Each random QP has its own general rows per stage: a pair each, solving it and then
    // (warm) the same QP from another initial state.
    for seed in seeds {
        let qp = random_qp(spec, seed);
        let mut moved = qp.clone();
        moved.x0 *= 0.8;
        compare(&[qp, moved], "random QP");
    }
}
