//! Arbitrary measurement sequences (proptest), non-finite and huge values and stale samples
//! included, into each MPC (`Mpc`, `ActiveMpc`, `MpcBmflcPaper`) in a closed loop on the TAWE
//! model: no panic, no error, every torque finite and inside the limits.

use exo_models::{TaweModel, TaweParams};
use mpc::{ActiveMpc, ActiveSettings, BmflcPaperSettings, Mpc, MpcBmflcPaper, MpcSettings};
use multibody::Plant;
use nalgebra::{Vector2, Vector4};
use proptest::prelude::*;

/// A sample entry: `(false, d)` the true value plus a small error `d`, `(true, v)` the value
/// `v` in its place: arbitrary, NaN, infinite, huge or merely wrong.
fn entry() -> impl Strategy<Value = (bool, f64)> {
    let replaced = |v: f64| (true, v);
    prop_oneof![
        6 => (-0.005..0.005f64).prop_map(|d| (false, d)),
        1 => Just(replaced(f64::NAN)),
        1 => Just(replaced(f64::INFINITY)),
        1 => Just(replaced(f64::NEG_INFINITY)),
        1 => prop_oneof![Just(1e300), Just(-1e300), Just(f64::MAX), Just(f64::MIN_POSITIVE)]
            .prop_map(replaced),
        1 => any::<f64>().prop_map(replaced),
        2 => (-3.0..3.0f64).prop_map(replaced),
    ]
}

/// A sequence of samples: per step the four entries and whether the sample is fresh.
fn samples() -> impl Strategy<Value = Vec<([(bool, f64); 4], bool)>> {
    prop::collection::vec(
        (prop::array::uniform4(entry()), prop::bool::weighted(0.85)),
        1..80,
    )
}

fn rk4<P: Plant>(p: &P, x: &Vector4<f64>, u: &Vector2<f64>, dt: f64) -> Option<Vector4<f64>> {
    let h = Vector2::zeros();
    let f = |z: &Vector4<f64>| p.dynamics(z, u, &h).ok();
    let k1 = f(x)?;
    let k2 = f(&(x + k1 * (dt / 2.0)))?;
    let k3 = f(&(x + k2 * (dt / 2.0)))?;
    let k4 = f(&(x + k3 * dt))?;
    Some(x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0))
}

/// One controller behind one step function: (t, sample, fresh) -> torque.
type Step<'a> = Box<dyn FnMut(f64, &Vector4<f64>, bool) -> Vector2<f64> + 'a>;

fn controller(kind: usize, plant: &TaweModel) -> Step<'static> {
    let settings = MpcSettings::default();
    let n = settings.horizon;
    let refs = vec![Vector4::new(-0.1, 0.3, 0.0, 0.0); n + 1];
    let h = vec![Vector2::zeros(); n];
    match kind {
        0 => {
            let mut c = Mpc::new(plant.clone(), settings).unwrap();
            Box::new(move |_, x, fresh| match c.guard(x, fresh).state() {
                Some(x) => {
                    c.prepare(&x, &refs, &h).unwrap();
                    c.feedback(&x).unwrap().u
                }
                None => c.hold(&refs[0]).u,
            })
        }
        1 => {
            let mut c = ActiveMpc::new(plant.clone(), settings, ActiveSettings::default()).unwrap();
            Box::new(move |t, x, fresh| {
                let g = c.guard(x, fresh);
                if let mpc::Guarded::Measured(x) = g {
                    c.observe(t, &x);
                }
                match g.state() {
                    Some(x) => {
                        c.prepare(t, &x, &refs).unwrap();
                        c.feedback(&x).unwrap().u
                    }
                    None => c.hold(&refs[0]).u,
                }
            })
        }
        _ => {
            let mut c = MpcBmflcPaper::new(plant.clone(), BmflcPaperSettings::default()).unwrap();
            Box::new(move |t, x, fresh| match c.guard(x, fresh).state() {
                Some(x) => {
                    c.prepare(t, &x, &refs, &h).unwrap();
                    c.feedback(&x).unwrap().u
                }
                None => c.hold(&refs[0]).u,
            })
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 48,
        rng_seed: proptest::test_runner::RngSeed::Fixed(2026),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn arbitrary_samples_never_give_a_torque_outside_the_limits(
        kind in 0..3usize,
        seq in samples(),
    ) {
        let plant = TaweModel::new(&TaweParams::simulation()).unwrap();
        let limits = MpcSettings::default().limits;
        let mut step = controller(kind, &plant);
        let mut x = Vector4::new(-0.1, 0.3, 0.0, 0.0);
        for (k, (entries, fresh)) in seq.iter().enumerate() {
            let sample = Vector4::from_fn(|i, _| match entries[i] {
                (true, v) => v,
                (false, d) => x[i] + d,
            });
            let u = step(k as f64 * 0.002, &sample, *fresh);
            for i in 0..2 {
                prop_assert!(
                    u[i].is_finite() && u[i] >= limits.u_min[i] && u[i] <= limits.u_max[i],
                    "controller {kind}, step {k}: {u:?}"
                );
            }
            // The true plant moves on (a state it cannot integrate ends the sequence).
            match rk4(&plant, &x, &u, 0.002) {
                Some(next) => x = next,
                None => break,
            }
        }
    }
}
