mod common;
use common::{random_qp, Spec};
use ocp_qp::{IpmSettings, OcpQpSol, RiccatiIpm};
#[test]
fn dbg() {
    let qp = random_qp(Spec { n: 26, nx: 3, nu: 1, active: false, general: false, soft: false }, 685928880231099380);
    let tight = IpmSettings { tol_stationarity: 1e-11, tol_feasibility: 1e-11, tol_complementarity: 1e-12, ..IpmSettings::accurate() };
    for it in [5usize, 8, 10, 11, 12, 13, 14, 15, 16, 18, 20, 25, 30] {
        let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings { max_iterations: it, ..tight }).unwrap();
        let mut sol = OcpQpSol::new(&qp.dims);
        let info = ipm.solve(&qp, &mut sol).unwrap();
        println!("{it}: {:?} rs {:.3e} re {:.3e} ri {:.3e} mu {:.3e} obj {:.10}", info.status, info.res_stationarity, info.res_dynamics, info.res_inequality, info.mu, info.objective);
    }
}
