//! The prediction-accuracy measurement (`tremor::estimator::accuracy`): its alignment and
//! reference on synthetic data with a known tremor, and the three estimators on the recorded
//! Parkinsonian tremor in `tests/data` (100 Hz gyroscope, deg/s; see `SOURCE.md` there).

use std::f64::consts::TAU;
use std::path::PathBuf;
use tremor::estimator::accuracy::{
    prediction_accuracies, prediction_accuracy, tremor_reference, AccuracySettings,
};
use tremor::estimator::{
    Bmflc, BmflcSettings, KalmanBmflc, KalmanSettings, TremorEstimator, Wflc, WflcSettings,
};
use tremor::recording::Recording;

const RATE: f64 = 100.0;

/// A tremor (three lines in 4-6 Hz) riding on a 0.2 Hz drift and an offset.
fn tremor(t: f64) -> f64 {
    30.0 * (TAU * 4.2 * t).sin() + 20.0 * (TAU * 5.1 * t + 1.0).sin() + 10.0 * (TAU * 5.8 * t).cos()
}
fn recording(t: f64) -> f64 {
    tremor(t) + 50.0 * (TAU * 0.2 * t).sin() + 15.0
}
fn synthetic(seconds: f64) -> Vec<f64> {
    (0..(seconds * RATE) as usize)
        .map(|k| recording(k as f64 / RATE))
        .collect()
}

/// Knows the tremor: predicts it exactly (after `delay` s of lag).
struct Oracle {
    delay: f64,
}
impl TremorEstimator for Oracle {
    fn update(&mut self, _t: f64, _y: f64) {}
    fn predict(&self, t: f64) -> f64 {
        tremor(t - self.delay)
    }
    fn reset(&mut self) {}
    fn skipped(&self) -> u64 {
        0
    }
}

/// The reference is the tremor (drift and offset removed, no phase shift), and the score is
/// aligned: the exact prediction scores ~1, predicting 0 scores 0, a one-sample lag scores
/// what its error implies, for both horizons.
#[test]
fn reference_and_alignment() {
    let x = synthetic(30.0);
    let r = tremor_reference(&x, RATE, (2.0, 13.0)).unwrap();
    let rms = |v: &[f64]| (v.iter().map(|a| a * a).sum::<f64>() / v.len() as f64).sqrt();
    let err: Vec<f64> = (500..2500)
        .map(|k| r[k] - tremor(k as f64 / RATE))
        .collect();
    let tr: Vec<f64> = (500..2500).map(|k| tremor(k as f64 / RATE)).collect();
    assert!(rms(&err) / rms(&tr) < 0.01, "{}", rms(&err) / rms(&tr));
    for ahead in [0.0, 0.04] {
        let set = AccuracySettings::new(RATE).ahead(ahead);
        let exact = prediction_accuracy(&mut Oracle { delay: 0.0 }, &x, &set).unwrap();
        let [same] = prediction_accuracies(&mut Oracle { delay: 0.0 }, &x, &set, [ahead]).unwrap();
        assert_eq!(exact, same);
        assert!(exact.accuracy > 0.99, "{exact:?}");
        assert_eq!(exact.ahead_samples, if ahead == 0.0 { 1 } else { 4 });
        assert_eq!(exact.scored, x.len() - 500 - 50 - exact.ahead_samples);
        let late = prediction_accuracy(&mut Oracle { delay: 0.01 }, &x, &set).unwrap();
        // A 10 ms lag of a 4-6 Hz tremor: error ~ 2 sin(pi f 0.01) ~ 0.3 of the RMS.
        assert!((0.6..0.8).contains(&late.accuracy), "{late:?}");
    }
    struct Zero;
    impl TremorEstimator for Zero {
        fn update(&mut self, _t: f64, _y: f64) {}
        fn predict(&self, _t: f64) -> f64 {
            0.0
        }
        fn reset(&mut self) {}
        fn skipped(&self) -> u64 {
            0
        }
    }
    let zero = prediction_accuracy(&mut Zero, &x, &AccuracySettings::new(RATE)).unwrap();
    assert_eq!(zero.accuracy, 0.0);
    let bad = AccuracySettings {
        skip_s: 100.0,
        ..AccuracySettings::new(RATE)
    };
    assert_eq!(
        prediction_accuracy(&mut Zero, &x, &bad)
            .unwrap_err()
            .setting(),
        "accuracy.skip_s"
    );
    let bad = AccuracySettings {
        band_hz: (13.0, 2.0),
        ..AccuracySettings::new(RATE)
    };
    assert!(prediction_accuracy(&mut Zero, &x, &bad).is_err());
}

fn estimators() -> Vec<(&'static str, Box<dyn TremorEstimator>)> {
    vec![
        (
            "bmflc",
            Box::new(Bmflc::new(BmflcSettings::default().for_rate(RATE)).unwrap()),
        ),
        (
            "wflc",
            Box::new(Wflc::new(WflcSettings::default().for_rate(RATE)).unwrap()),
        ),
        (
            "kf",
            Box::new(KalmanBmflc::new(KalmanSettings::default().for_rate(RATE)).unwrap()),
        ),
    ]
}

/// On the synthetic recording (a 0.2 Hz drift twice the tremor's RMS included) the KF-BMFLC
/// predicts the tremor best: one step above 0.85 (0.90), 40 ms above 0.7 (0.77); WFLC (one
/// oscillator for three lines, no drift rejection) and LMS-BMFLC score lower.
#[test]
fn synthetic_accuracy() {
    let x = synthetic(30.0);
    let set = AccuracySettings::new(RATE);
    let mut got = Vec::new();
    for (name, mut est) in estimators() {
        let [one, far] = prediction_accuracies(est.as_mut(), &x, &set, [0.0, 0.04]).unwrap();
        got.push((name, one.accuracy, far.accuracy));
    }
    let kf = got[2];
    assert!(kf.1 > 0.85 && kf.2 > 0.7, "{got:?}");
    assert!(got.iter().all(|g| g.1 <= kf.1 && g.2 <= kf.2), "{got:?}");
}

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// The recorded tremor (chfig1: 2 channels, axes undocumented; chfig7: right and left hand
/// F/E): the accuracies measured (one step / 40 ms) with a 0.05 margin, and their order.
#[test]
fn recorded_accuracy() {
    let rec1 = Recording::from_csv(&data("chfig1.csv"), false, RATE).unwrap();
    let rec7 = Recording::from_csv(&data("chfig7.csv"), true, RATE).unwrap();
    let channels = [
        ("chfig1:0", &rec1.channels[0]),
        ("chfig1:1", &rec1.channels[1]),
        ("chfig7:0", &rec7.channels[0]),
        ("chfig7:1", &rec7.channels[1]),
    ];
    // Measured (bmflc, wflc, kf) one step / 40 ms.
    let measured = [
        [(0.172, -0.651), (0.725, 0.631), (0.872, 0.713)],
        [(0.015, -0.955), (0.647, 0.511), (0.812, 0.581)],
        [(0.086, -0.798), (0.408, 0.105), (0.655, 0.293)],
        [(0.121, -0.762), (0.705, 0.590), (0.863, 0.666)],
    ];
    let set = AccuracySettings::new(RATE);
    for ((name, x), want) in channels.iter().zip(measured) {
        let mut far = Vec::new();
        for ((est_name, mut est), (one_min, far_min)) in estimators().into_iter().zip(want) {
            let [one, f] = prediction_accuracies(est.as_mut(), x, &set, [0.0, 0.04]).unwrap();
            let (one, f) = (one.accuracy, f.accuracy);
            assert!(one > one_min - 0.05, "{name} {est_name}: one step {one}");
            assert!(f > far_min - 0.05, "{name} {est_name}: 40 ms {f}");
            far.push(f);
        }
        assert!(far[2] > far[1] && far[1] > far[0], "{name}: {far:?}");
    }
    // The plain LMS-BMFLC's a-posteriori fit scores like the literature's figures (0.88)
    // while its one-step prediction does not (0.25).
    let mut plain = Bmflc::new(BmflcSettings::plain().for_rate(RATE)).unwrap();
    let a = prediction_accuracy(&mut plain, &rec1.channels[0], &set).unwrap();
    assert!(a.posterior > 0.8 && a.accuracy < 0.4, "{a:?}");
}
