//! `RiccatiIpm::solve` and `ActiveSetSolver::{prepare, solve}` allocate nothing: counted by a
//! global allocator.
// A global allocator must implement the unsafe `GlobalAlloc` trait; it only forwards to the
// system allocator and counts.
#![allow(unsafe_code)]

mod common;

use common::{random_qp, Spec};
use ocp_qp::{ActiveSetSettings, ActiveSetSolver, IpmSettings, OcpQpSol, RiccatiIpm, SolveStatus};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    /// Allocations made by this thread (the test harness's own threads are not counted).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    ALLOCATIONS.with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn solve_allocates_nothing() {
    for (k, spec) in [
        Spec {
            n: 20,
            nx: 4,
            nu: 2,
            active: true,
            general: true,
            soft: true,
        },
        Spec {
            n: 7,
            nx: 6,
            nu: 3,
            active: false,
            general: true,
            soft: false,
        },
    ]
    .into_iter()
    .enumerate()
    {
        let qp = random_qp(spec, 11 + k as u64);
        let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings::default()).unwrap();
        let mut sol = OcpQpSol::new(&qp.dims);
        let before = allocations();
        let info = ipm.solve(&qp, &mut sol).unwrap();
        let after = allocations();
        // The counter itself works: building a solution allocates.
        let probe = allocations();
        let _ = OcpQpSol::new(&qp.dims);
        assert!(allocations() > probe);
        assert_eq!(info.status, SolveStatus::Solved);
        assert!(
            info.iterations > 3,
            "the test must exercise real iterations"
        );
        assert_eq!(
            after - before,
            0,
            "solve allocated {} times",
            after - before
        );
        // A warm-started re-solve allocates nothing either.
        ipm.set_settings(IpmSettings {
            warm_start: true,
            ..IpmSettings::default()
        })
        .unwrap();
        let before = allocations();
        ipm.solve(&qp, &mut sol).unwrap();
        assert_eq!(allocations() - before, 0);
        // So does a polished solve (the accurate preset).
        ipm.set_settings(IpmSettings::accurate()).unwrap();
        let before = allocations();
        let info = ipm.solve(&qp, &mut sol).unwrap();
        assert_eq!(info.status, SolveStatus::Solved);
        assert_eq!(allocations() - before, 0, "a polished solve allocated");
    }
}

#[test]
fn active_set_prepare_and_solve_allocate_nothing() {
    let spec = Spec {
        n: 20,
        nx: 4,
        nu: 2,
        active: true,
        general: true,
        soft: true,
    };
    let qp = random_qp(spec, 5);
    let mut solver = ActiveSetSolver::new(&qp.dims, ActiveSetSettings::default()).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    let before = allocations();
    solver.prepare(&qp).unwrap();
    let info = solver.solve(&qp, &mut sol).unwrap();
    assert_eq!(allocations() - before, 0, "prepare + cold solve allocated");
    assert_eq!(info.status, SolveStatus::Solved);
    assert!(
        info.iterations > 3,
        "the test must exercise real iterations"
    );
    // Warm-started, shifted, and with new vectors (a changed cost keeps it feasible): still
    // nothing.
    let mut shifted = qp.clone();
    for st in shifted.stages.iter_mut() {
        st.q *= 1.2;
    }
    let before = allocations();
    solver.shift();
    let info = solver.solve_prepared(&shifted, &mut sol).unwrap();
    assert_eq!(allocations() - before, 0, "warm solve allocated");
    assert_eq!(info.status, SolveStatus::Solved);
}
