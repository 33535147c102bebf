//! `max_iterations` bounds a whole solve: the warm start's retries (recentred, then cold)
//! share the budget, so a bounded-time caller never sees more iterations than it allowed.

mod common;

use common::sequence::{closed_loop, Kind};
use ocp_qp::{IpmSettings, OcpQpSol, RiccatiIpm, SolveStatus};

#[test]
fn warm_started_solves_never_exceed_the_iteration_cap() {
    let qps = closed_loop(Kind::Saturating, 20, 200, 2026);
    for cap in [1, 3, 8] {
        let settings = IpmSettings {
            warm_start: true,
            max_iterations: cap,
            ..IpmSettings::realtime()
        };
        let mut ipm = RiccatiIpm::new(&qps[0].dims, settings).unwrap();
        let mut sol = OcpQpSol::new(&qps[0].dims);
        let mut capped = 0;
        for (k, qp) in qps.iter().enumerate() {
            let info = ipm.solve(qp, &mut sol).unwrap();
            assert!(
                info.iterations <= cap,
                "QP {k}: {} > {cap}",
                info.iterations
            );
            capped += usize::from(info.status == SolveStatus::MaxIterations);
        }
        // The cap binds (the test would pass trivially otherwise).
        assert!(capped > 0, "cap {cap}: no solve reached it");
    }
}
