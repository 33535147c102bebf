//! The MPC's prepare step (linearisation every 5th step + transcription) and feedback step (QP
//! solve + clamp) on both models, holding a pose; medians per call. The active MPC's
//! estimation (observer and estimator update, forecast over the horizon) and feedback steps
//! on TAWE, replaying a closed-loop run under tremor, for each estimator.
#![allow(missing_docs)] // criterion_group! generates an undocumented function

use criterion::{criterion_group, criterion_main, Criterion};
use exo_models::{ForearmModel, TaweModel, TaweParams};
use mpc::{ActiveMpc, ActiveSettings, EstimatorKind, Mpc, MpcSettings};
use multibody::Plant;
use nalgebra::{Vector2, Vector4};
use tremor::{HarmonicSum, TremorPreset};

fn bench_model<P: Plant + Clone>(c: &mut Criterion, plant: P) {
    let name = plant.name().to_string();
    let mut mpc = Mpc::new(plant, MpcSettings::default()).unwrap();
    let n = mpc.settings().horizon;
    let refs = vec![Vector4::new(-0.1, 0.3, 0.0, 0.0); n + 1];
    let h = vec![Vector2::zeros(); n];
    let x = Vector4::new(-0.09, 0.31, 0.05, -0.02);
    c.bench_function(&format!("mpc/{name}/prepare"), |b| {
        b.iter(|| mpc.prepare(&x, &refs, &h).unwrap())
    });
    mpc.prepare(&x, &refs, &h).unwrap();
    c.bench_function(&format!("mpc/{name}/feedback"), |b| {
        b.iter(|| mpc.feedback(&x).unwrap())
    });
}

/// States of a closed loop under tremor (the active MPC itself, Euler-integrated plant).
fn replay<P: Plant + Clone>(plant: &P, steps: usize) -> Vec<Vector4<f64>> {
    let (settings, dt) = (MpcSettings::default(), 0.002);
    let mut ctrl = ActiveMpc::new(plant.clone(), settings, ActiveSettings::default()).unwrap();
    let tremor = HarmonicSum::tremor(TremorPreset::Parkinsonian, 0.1, 2026);
    let refs = vec![Vector4::new(-0.1, 0.3, 0.0, 0.0); settings.horizon + 1];
    let mut x = refs[0];
    let mut xs = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * dt;
        ctrl.observe(t, &x);
        ctrl.prepare(t, &x, &refs).unwrap();
        let u = ctrl.feedback(&x).unwrap().u;
        xs.push(x);
        let h = Vector2::from(tremor.value(t));
        x += plant.dynamics(&x, &u, &h).unwrap() * dt;
    }
    xs
}

fn bench_active<P: Plant + Clone>(c: &mut Criterion, plant: P) {
    let xs = replay(&plant, 1500);
    let settings = MpcSettings::default();
    let refs = vec![Vector4::new(-0.1, 0.3, 0.0, 0.0); settings.horizon + 1];
    for (name, estimator) in [
        ("kalman", EstimatorKind::Kalman),
        ("kalman-shaped", EstimatorKind::KalmanShaped),
        ("bmflc", EstimatorKind::Bmflc),
        ("wflc", EstimatorKind::Wflc),
    ] {
        let active = ActiveSettings {
            estimator,
            ..ActiveSettings::default()
        };
        let mut ctrl = ActiveMpc::new(plant.clone(), settings, active).unwrap();
        // Warm up through the run once, then cycle the states with time going on.
        let mut k = 0usize;
        let mut step = || {
            let (t, x) = (k as f64 * settings.dt, xs[k % xs.len()]);
            k += 1;
            (t, x)
        };
        for _ in 0..xs.len() {
            let (t, x) = step();
            ctrl.observe(t, &x);
            ctrl.prepare(t, &x, &refs).unwrap();
            ctrl.feedback(&x).unwrap();
        }
        c.bench_function(&format!("active/{}/{name}/estimate", plant.name()), |b| {
            b.iter(|| {
                let (t, x) = step();
                ctrl.observe(t, &x);
                ctrl.forecast_tremor(t + settings.dt);
            })
        });
        let (t, x) = step();
        ctrl.prepare(t, &x, &refs).unwrap();
        c.bench_function(&format!("active/{}/{name}/feedback", plant.name()), |b| {
            b.iter(|| ctrl.feedback(&x).unwrap())
        });
    }
}

fn models(c: &mut Criterion) {
    bench_model(c, ForearmModel::new(&TaweParams::simulation()).unwrap());
    bench_model(c, TaweModel::new(&TaweParams::simulation()).unwrap());
    bench_active(c, TaweModel::new(&TaweParams::simulation()).unwrap());
}

criterion_group!(benches, models);
criterion_main!(benches);
