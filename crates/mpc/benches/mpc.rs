//! The MPC's prepare step (linearisation every 5th step + transcription) and feedback step (QP
//! solve + clamp) on both models, holding a pose; medians per call.
#![allow(missing_docs)] // criterion_group! generates an undocumented function

use criterion::{criterion_group, criterion_main, Criterion};
use exo_models::{ForearmModel, TaweModel, TaweParams};
use mpc::{Mpc, MpcSettings};
use multibody::Plant;
use nalgebra::{Vector2, Vector4};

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

fn models(c: &mut Criterion) {
    bench_model(c, ForearmModel::new(&TaweParams::simulation()).unwrap());
    bench_model(c, TaweModel::new(&TaweParams::simulation()).unwrap());
}

criterion_group!(benches, models);
criterion_main!(benches);
