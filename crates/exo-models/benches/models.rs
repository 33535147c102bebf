//! Speed of the wrist models: reduced dynamics (projection + M_red + bias + B + qdd) and a
//! full exact linearisation, median per call.
#![allow(missing_docs)] // criterion_group! generates an undocumented function

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use exo_models::{ForearmModel, TaweModel, TaweParams};
use multibody::Plant;
use nalgebra::{Vector2, Vector4};

fn bench_plant<P: Plant>(c: &mut Criterion, m: &P) {
    let name = m.name().to_string();
    let x = Vector4::new(-0.3, 0.4, 0.8, -1.2);
    let u = Vector2::new(0.2, -0.1);
    let h = Vector2::new(0.05, 0.03);
    // Neighbouring states, as a simulation visits them (the projection warm-starts).
    let mut k = 0u32;
    c.bench_function(&format!("{name}/dynamics"), |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let dx = Vector4::new(1e-4, -1e-4, 0.0, 0.0) * f64::from(k % 16);
            m.dynamics(black_box(&(x + dx)), black_box(&u), black_box(&h))
                .unwrap()
        })
    });
    c.bench_function(&format!("{name}/linearize"), |b| {
        b.iter(|| {
            m.linearize(black_box(&x), black_box(&u), black_box(&h))
                .unwrap()
        })
    });
}

fn models(c: &mut Criterion) {
    bench_plant(c, &ForearmModel::new(&TaweParams::simulation()).unwrap());
    bench_plant(c, &TaweModel::new(&TaweParams::simulation()).unwrap());
}

criterion_group!(benches, models);
criterion_main!(benches);
