//! Speed of the tremor estimators at 500 Hz: one `update` plus one `predict_grid` of 20 points
//! (a 40 ms horizon at the sample rate), one channel; the default BMFLC (2-13 Hz at 0.25 Hz:
//! 45 band frequencies, 81 with the guard bands) also for two channels. Target: under 1 us per
//! channel for the BMFLC.
#![allow(missing_docs)] // criterion_group! generates an undocumented function

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::f64::consts::TAU;
use tremor::{
    Bmflc, BmflcSettings, KalmanBmflc, KalmanSettings, TremorEstimator, Wflc, WflcSettings,
};

const RATE: f64 = 500.0;

/// A 4.3 Hz tremor with a 7.1 Hz component and an offset: 10 s of samples, repeated (the
/// signal is not computed inside the timed loop).
fn table() -> Vec<f64> {
    (0..5000)
        .map(|k| {
            let t = k as f64 / RATE;
            0.1 * (TAU * 4.3 * t).sin() + 0.03 * (TAU * 7.1 * t).cos() + 0.2
        })
        .collect()
}

/// Times one update + one 20-point horizon for each estimator in `ests` (channels), after a
/// 2 s warm-up.
fn bench_channels(c: &mut Criterion, name: &str, ests: &mut [Box<dyn TremorEstimator>]) {
    let y = table();
    let mut k = 0usize;
    for _ in 0..1000 {
        for e in ests.iter_mut() {
            e.update(k as f64 / RATE, y[k % y.len()]);
        }
        k += 1;
    }
    let mut out = [0.0; 20];
    c.bench_function(name, |b| {
        b.iter(|| {
            let (t, y) = (k as f64 / RATE, y[k % y.len()]);
            k += 1;
            for e in ests.iter_mut() {
                e.update(black_box(t), black_box(y));
                e.predict_grid(t + 1.0 / RATE, 1.0 / RATE, &mut out);
                black_box(&out);
            }
        })
    });
}

fn estimators(c: &mut Criterion) {
    let bmflc =
        || -> Box<dyn TremorEstimator> { Box::new(Bmflc::new(BmflcSettings::default()).unwrap()) };
    bench_channels(c, "bmflc/1ch update+grid20", &mut [bmflc()]);
    bench_channels(c, "bmflc/2ch update+grid20", &mut [bmflc(), bmflc()]);
    let plain =
        || -> Box<dyn TremorEstimator> { Box::new(Bmflc::new(BmflcSettings::plain()).unwrap()) };
    bench_channels(c, "bmflc-plain/1ch update+grid20", &mut [plain()]);
    let wflc: Box<dyn TremorEstimator> = Box::new(Wflc::new(WflcSettings::default()).unwrap());
    bench_channels(c, "wflc/1ch update+grid20", &mut [wflc]);
    let kf: Box<dyn TremorEstimator> =
        Box::new(KalmanBmflc::new(KalmanSettings::default()).unwrap());
    bench_channels(c, "kf-bmflc/1ch update+grid20", &mut [kf]);
    let kf_plain: Box<dyn TremorEstimator> =
        Box::new(KalmanBmflc::new(KalmanSettings::plain()).unwrap());
    bench_channels(c, "kf-bmflc-plain/1ch update+grid20", &mut [kf_plain]);
}

criterion_group!(benches, estimators);
criterion_main!(benches);
