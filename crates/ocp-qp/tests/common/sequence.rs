//! Closed-loop sequences of the paper's QP (for the benchmark and the sequence tests): the
//! linear wrist model of `paper.rs` driven by the MPC (RiccatiIpm, 1e-6) and a seeded
//! Parkinsonian tremor torque (7 harmonics in 3-6 Hz).
#![allow(dead_code)]

use super::paper::{paper_qp_soft, wrist_model, DT};
use nalgebra::DVector;
use ocp_qp::{IpmSettings, OcpQp, OcpQpSol, RiccatiIpm};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Which sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A slow reference inside the limits: constraints rarely active.
    Tracking,
    /// A reference beyond the state limits and a strong disturbance: many active constraints.
    Saturating,
}

/// `steps` consecutive QPs of horizon `n`.
pub fn closed_loop(kind: Kind, n: usize, steps: usize, seed: u64) -> Vec<OcpQp> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (a, b, c) = wrist_model();
    let freqs: Vec<f64> = (0..7).map(|i| 3.0 + 0.5 * i as f64).collect();
    let amp = if kind == Kind::Saturating { 2.0 } else { 0.1 };
    let coef: Vec<[f64; 4]> = freqs
        .iter()
        .map(|_| [0; 4].map(|_| rng.gen_range(-amp..amp)))
        .collect();
    let tremor = |t: f64| {
        let mut d = [0.0; 2];
        for (f, cf) in freqs.iter().zip(&coef) {
            let w = std::f64::consts::TAU * f * t;
            d[0] += cf[0] * w.sin() + cf[1] * w.cos();
            d[1] += cf[2] * w.sin() + cf[3] * w.cos();
        }
        DVector::from_vec(d.to_vec())
    };
    let reference = |t: f64| -> DVector<f64> {
        match kind {
            Kind::Tracking => DVector::from_vec(vec![
                0.2 * (0.9 * t).sin(),
                0.5 * (0.6 * t).sin(),
                0.18 * (0.9 * t).cos(),
                0.3 * (0.6 * t).cos(),
            ]),
            Kind::Saturating => DVector::from_vec(vec![
                -1.0 + 0.5 * (2.0 * t).sin(),
                1.6 * (3.0 * t).sin().signum(),
                0.0,
                0.0,
            ]),
        }
    };
    // Gravity is held by a feed-forward in the real controller; here the MPC carries it.
    let mut x = reference(0.0);
    let mut qps = Vec::with_capacity(steps);
    let dims = paper_qp_soft(n, &x, &vec![x.clone(); n + 1]).dims;
    let mut ipm = RiccatiIpm::new(&dims, IpmSettings::realtime()).unwrap();
    let mut sol = OcpQpSol::new(&dims);
    for k in 0..steps {
        let t = k as f64 * DT;
        let refs: Vec<DVector<f64>> = (0..=n).map(|j| reference(t + j as f64 * DT)).collect();
        let qp = paper_qp_soft(n, &x, &refs);
        let _ = ipm.solve(&qp, &mut sol).unwrap();
        let u = sol.u[0].clone();
        x = &a * &x + &b * (&u + tremor(t)) + &c;
        qps.push(qp);
    }
    qps
}
