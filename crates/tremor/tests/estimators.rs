//! The three tremor estimators (BMFLC, WFLC, KF-BMFLC; default settings, 500 Hz) against
//! closed-form signals: (a) an in-band sinusoid is tracked, (b) out-of-band ones are rejected,
//! (c) a frequency step is followed, (d) a stationary in-band sum is predicted 40 ms ahead,
//! (e) bad settings are errors naming the setting, and bad samples are skipped. Errors are RMS
//! over a stated window relative to the signal's RMS; "one-step" is `predict(t_k + h)` right
//! after `update(t_k, y_k)`. The bounds are the measured values with a margin (in brackets).

use proptest::prelude::*;
use std::f64::consts::TAU;
use tremor::estimator::{
    Bmflc, BmflcSettings, KalmanBmflc, KalmanSettings, TremorEstimator, Wflc, WflcSettings,
};

const RATE: f64 = 500.0;
const H: f64 = 1.0 / RATE;

fn bmflc() -> Bmflc {
    Bmflc::new(BmflcSettings::default()).unwrap()
}
fn kf() -> KalmanBmflc {
    KalmanBmflc::new(KalmanSettings::default()).unwrap()
}
/// The KF-BMFLC with its steady-state gain for samples `H` apart.
fn kf_steady() -> KalmanBmflc {
    KalmanBmflc::new(KalmanSettings::default().steady(1.0 / H)).unwrap()
}
fn wflc() -> Wflc {
    Wflc::new(WflcSettings::default()).unwrap()
}

/// Runs `est` over `y(t_k)`, `t_k = k / RATE`, for `dur` s and returns, per sample, the
/// prediction time `t_k + ahead` and the relative error against `truth` there.
fn run(
    est: &mut dyn TremorEstimator,
    y: impl Fn(f64) -> f64,
    truth: impl Fn(f64) -> f64,
    dur: f64,
    ahead: f64,
) -> Vec<(f64, f64)> {
    (0..(dur * RATE) as usize)
        .map(|k| {
            let t = k as f64 / RATE;
            est.update(t, y(t));
            let tp = t + ahead;
            (tp, est.predict(tp) - truth(tp))
        })
        .collect()
}

/// RMS of the errors with prediction times in `[a, b)`, divided by `rms`.
fn rel(errors: &[(f64, f64)], (a, b): (f64, f64), rms: f64) -> f64 {
    let w: Vec<f64> = errors
        .iter()
        .filter(|e| e.0 >= a && e.0 < b)
        .map(|e| e.1)
        .collect();
    (w.iter().map(|e| e * e).sum::<f64>() / w.len() as f64).sqrt() / rms
}

fn sine(a: f64, f: f64) -> impl Fn(f64) -> f64 {
    move |t| a * (TAU * f * t).sin()
}

/// A = 0.1 sine: RMS 0.1 / sqrt 2.
const RMS: f64 = 0.1 * std::f64::consts::FRAC_1_SQRT_2;

/// (a) A 0.1 sinusoid at 4.3 Hz (and others).
#[test]
fn in_band_sinusoids_are_tracked() {
    // KF-BMFLC: one-step error below 6 % after 1 s (4.7 %) and 4 % after 4 s (2.3 %), also
    // midway between grid frequencies (4.375 Hz: 4.6 %, 3.1 %).
    for f in [4.3, 4.375, 10.1] {
        let e = run(&mut kf(), sine(0.1, f), sine(0.1, f), 6.0, H);
        assert!(
            rel(&e, (1.0, 2.0), RMS) < 0.06,
            "kf {f} Hz: {}",
            rel(&e, (1.0, 2.0), RMS)
        );
        assert!(
            rel(&e, (4.0, 6.0), RMS) < 0.045,
            "kf {f} Hz: {}",
            rel(&e, (4.0, 6.0), RMS)
        );
    }
    // The steady gain (one random walk for every frequency) follows an off-grid tone less
    // well: below 25 % over 1-2 s and 45 % over 4-6 s (the fit beats between the
    // neighbouring grid frequencies; figures in docs/performance.md).
    for f in [4.3, 4.375, 10.1] {
        let e = run(&mut kf_steady(), sine(0.1, f), sine(0.1, f), 6.0, H);
        let (early, late) = (rel(&e, (1.0, 2.0), RMS), rel(&e, (4.0, 6.0), RMS));
        assert!(
            early < 0.25 && late < 0.45,
            "steady kf {f} Hz: {early}, {late}"
        );
    }
    // WFLC: below 4 % over 0.5-1 s (2.7 %), 0.5 % after 1 s (0.2 %); the frequency to 0.01 Hz.
    let mut w = wflc();
    let e = run(&mut w, sine(0.1, 4.3), sine(0.1, 4.3), 6.0, H);
    assert!(
        rel(&e, (0.5, 1.0), RMS) < 0.04,
        "{}",
        rel(&e, (0.5, 1.0), RMS)
    );
    assert!(rel(&e, (1.0, 6.0), RMS) < 0.005);
    assert!(
        (w.frequency_hz() - 4.3).abs() < 0.01,
        "{}",
        w.frequency_hz()
    );
    // LMS-BMFLC converges slowly: on a grid frequency (4.25 Hz) below 45 % over 1-2 s (37 %)
    // and 20 % over 4-6 s (16 %) ...
    let e = run(&mut bmflc(), sine(0.1, 4.25), sine(0.1, 4.25), 6.0, H);
    assert!(
        rel(&e, (1.0, 2.0), RMS) < 0.45,
        "{}",
        rel(&e, (1.0, 2.0), RMS)
    );
    assert!(
        rel(&e, (4.0, 6.0), RMS) < 0.2,
        "{}",
        rel(&e, (4.0, 6.0), RMS)
    );
    // ... and midway between two (4.375 Hz) it does not track at all (87 %): the two
    // neighbours' responses cancel (see the `bmflc` module docs).
    let e = run(&mut bmflc(), sine(0.1, 4.375), sine(0.1, 4.375), 6.0, H);
    assert!(
        rel(&e, (4.0, 6.0), RMS) > 0.6,
        "{}",
        rel(&e, (4.0, 6.0), RMS)
    );
}

/// (a') Closed form: the plain LMS-BMFLC's steady response to an offset `c` is
/// `-N mu / (1 - N mu) c` (the resonators' sum at 0 Hz); the 0 Hz guard removes it (below 1 %
/// after 30 s: 0.3 %).
#[test]
fn offset_response_matches_the_lti_formula() {
    let s = BmflcSettings::plain();
    let nmu = 45.0 * s.mu;
    let e = run(&mut Bmflc::new(s).unwrap(), |_| 1.0, |_| 0.0, 30.0, H);
    // The mean over the last 5 s (LMS's slow modes still ring a little): within 0.5 %.
    let tail = &e[e.len() - 2500..];
    let mean = tail.iter().map(|x| x.1).sum::<f64>() / tail.len() as f64;
    let want = -nmu / (1.0 - nmu);
    assert!((mean / want - 1.0).abs() < 5e-3, "{mean} vs {want}");
    let e = run(&mut bmflc(), |_| 1.0, |_| 0.0, 30.0, H);
    assert!(e.last().unwrap().1.abs() < 1e-2, "{}", e.last().unwrap().1);
}

/// (b) Out-of-band sinusoids (0.1 amplitude): the estimate's RMS over 6-12 s relative to the
/// input's.
#[test]
fn out_of_band_sinusoids_are_rejected() {
    let zero = |_: f64| 0.0;
    let leak = |est: &mut dyn TremorEstimator, f: f64| {
        rel(&run(est, sine(0.1, f), zero, 12.0, H), (6.0, 12.0), RMS)
    };
    // KF-BMFLC: 0.3 Hz drift below 4 % (2.1 %), 1 Hz voluntary motion below 3 % (1.0 %),
    // 20 Hz below 1 % (0.3 %).
    for (f, bound) in [(0.3, 0.04), (1.0, 0.03), (20.0, 0.01)] {
        let l = leak(&mut kf(), f);
        assert!(l < bound, "kf {f} Hz: {l}");
    }
    // The steady gain: 1 Hz and 20 Hz below 1 %; an off-grid 0.3 Hz drift leaks where the
    // shaped filter's guards take it (in `mpc_active` the split's low-pass removes the slow
    // part before the fit).
    for (f, bound) in [(1.0, 0.01), (20.0, 0.01)] {
        let l = leak(&mut kf_steady(), f);
        assert!(l < bound, "steady kf {f} Hz: {l}");
    }
    // BMFLC with its guard bands: 0.3 Hz below 10 % (6.4 %), 20 Hz below 20 % (14 %); the
    // plain BMFLC passes them (22 %, 70 %).
    assert!(leak(&mut bmflc(), 0.3) < 0.1);
    assert!(leak(&mut bmflc(), 20.0) < 0.2);
    let mut plain = Bmflc::new(BmflcSettings::plain()).unwrap();
    assert!(leak(&mut plain, 20.0) > 0.5);
    // WFLC (one oscillator, clamped to 2-13 Hz): 20 Hz below 30 % (20 %); an offset is removed
    // exactly with the bias weight.
    let l = leak(&mut wflc(), 20.0);
    assert!(l < 0.3, "{l}");
    let mut wb = Wflc::new(WflcSettings {
        mu_b: 0.005,
        ..Default::default()
    })
    .unwrap();
    let e = run(&mut wb, |_| 0.5, zero, 8.0, H);
    assert!(e.last().unwrap().1.abs() < 1e-6 && (wb.bias() - 0.5).abs() < 1e-6);
}

/// (c) A phase-continuous frequency step 4 -> 5.5 Hz at t = 5 s (0.1 amplitude).
#[test]
fn a_frequency_step_is_followed() {
    let y = |t: f64| {
        let phase = if t < 5.0 {
            4.0 * t
        } else {
            20.0 + 5.5 * (t - 5.0)
        };
        0.1 * (TAU * phase).sin()
    };
    // WFLC: below 10 % from 1 s after the step (5 %), the frequency within 0.02 Hz of 5.5.
    let mut w = wflc();
    let e = run(&mut w, y, y, 10.0, H);
    assert!(
        rel(&e, (6.0, 7.0), RMS) < 0.1,
        "{}",
        rel(&e, (6.0, 7.0), RMS)
    );
    assert!((w.frequency_hz() - 5.5).abs() < 0.02);
    // KF-BMFLC: below 12 % 1-2 s after (8.4 %), 5 % 3-5 s after (2.7 %).
    let e = run(&mut kf(), y, y, 10.0, H);
    assert!(
        rel(&e, (6.0, 7.0), RMS) < 0.12,
        "{}",
        rel(&e, (6.0, 7.0), RMS)
    );
    assert!(
        rel(&e, (8.0, 10.0), RMS) < 0.05,
        "{}",
        rel(&e, (8.0, 10.0), RMS)
    );
    // The steady gain: below 30 % 1-2 s after, 25 % 3-5 s after.
    let e = run(&mut kf_steady(), y, y, 10.0, H);
    let (early, late) = (rel(&e, (6.0, 7.0), RMS), rel(&e, (8.0, 10.0), RMS));
    assert!(early < 0.3 && late < 0.25, "steady kf: {early}, {late}");
    // LMS-BMFLC: below 45 % 3-5 s after (37 %), from 70 % right after the step.
    let e = run(&mut bmflc(), y, y, 10.0, H);
    assert!(
        rel(&e, (8.0, 10.0), RMS) < 0.45,
        "{}",
        rel(&e, (8.0, 10.0), RMS)
    );
    assert!(rel(&e, (5.0, 5.5), RMS) > rel(&e, (8.0, 10.0), RMS));
}

/// (d) `predict(t + 40 ms)` of stationary in-band sums, over 6-12 s (10-20 s for LMS).
#[test]
fn stationary_sums_are_predicted_40_ms_ahead() {
    let ahead = 0.04;
    // The Parkinsonian preset (7 lines over 3-6 Hz, on the 0.25 Hz grid).
    let preset = tremor::HarmonicSum::tremor(tremor::TremorPreset::Parkinsonian, 0.1, 3);
    let rms = preset.rms()[1];
    let p = |t: f64| preset.value(t)[1];
    // KF-BMFLC: below 3 % (0.8 %); LMS-BMFLC: below 15 % (9 %).
    let e = run(&mut kf(), p, p, 12.0, ahead);
    assert!(
        rel(&e, (6.0, 12.0), rms) < 0.03,
        "{}",
        rel(&e, (6.0, 12.0), rms)
    );
    let e = run(&mut bmflc(), p, p, 20.0, ahead);
    assert!(
        rel(&e, (10.0, 20.0), rms) < 0.15,
        "{}",
        rel(&e, (10.0, 20.0), rms)
    );
    // Off the grid (3.6, 4.7, 6.1 Hz): KF-BMFLC below 25 % (17 %).
    let off = |t: f64| {
        0.06 * (TAU * 3.6 * t).sin()
            + 0.04 * (TAU * 4.7 * t + 1.0).sin()
            + 0.03 * (TAU * 6.1 * t + 2.0).cos()
    };
    let rms_off = ((0.06f64.powi(2) + 0.04f64.powi(2) + 0.03f64.powi(2)) / 2.0).sqrt();
    let e = run(&mut kf(), off, off, 12.0, ahead);
    assert!(
        rel(&e, (6.0, 12.0), rms_off) < 0.25,
        "{}",
        rel(&e, (6.0, 12.0), rms_off)
    );
    // A fundamental with its 2nd harmonic (4.5 + 9 Hz): WFLC with M = 2 below 0.1 % (0.0 %).
    let harm = |t: f64| 0.1 * (TAU * 4.5 * t).sin() + 0.04 * (TAU * 9.0 * t + 0.3).cos();
    let rms_h = ((0.1f64.powi(2) + 0.04f64.powi(2)) / 2.0).sqrt();
    let mut w2 = Wflc::new(WflcSettings {
        harmonics: 2,
        ..Default::default()
    })
    .unwrap();
    let e = run(&mut w2, harm, harm, 12.0, ahead);
    assert!(
        rel(&e, (6.0, 12.0), rms_h) < 1e-3,
        "{}",
        rel(&e, (6.0, 12.0), rms_h)
    );
}

/// `predict_grid` equals `predict` point by point (1e-9), for horizons at the sample step and
/// at another step, starting now, one step ahead, or in between.
#[test]
fn grid_predictions_equal_pointwise_ones() {
    let mut ests: Vec<Box<dyn TremorEstimator>> = vec![
        Box::new(bmflc()),
        Box::new(kf()),
        Box::new(
            Wflc::new(WflcSettings {
                harmonics: 3,
                ..Default::default()
            })
            .unwrap(),
        ),
    ];
    for est in ests.iter_mut() {
        let y = |t: f64| 0.1 * (TAU * 4.3 * t).sin() + 0.05 * (TAU * 7.9 * t).cos() + 0.2;
        run(est.as_mut(), y, y, 3.0, H);
        let last = (3.0 * RATE - 1.0) / RATE;
        for (t0, dt) in [
            (last, H),
            (last + H, H),
            (last + 0.0137, 0.01),
            (last + H, 0.0),
        ] {
            let mut out = [0.0; 21];
            est.predict_grid(t0, dt, &mut out);
            for (k, o) in out.iter().enumerate() {
                let p = est.predict(t0 + k as f64 * dt);
                assert!((o - p).abs() < 1e-9, "k {k}: {o} vs {p}");
            }
        }
        let mut out = [1.0; 3];
        est.predict_grid(f64::NAN, H, &mut out);
        assert_eq!(out, [0.0; 3]);
    }
}

/// (e) Bad settings are errors naming the setting and its range.
#[test]
fn bad_settings_name_the_setting() {
    let e = Bmflc::new(BmflcSettings {
        spacing_hz: 0.0,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(e.to_string(), "bmflc.spacing_hz = 0 must be in (0, 5]");
    let e = Bmflc::new(BmflcSettings {
        mu: 0.02,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(e.setting(), "bmflc.mu");
    assert!(
        e.to_string().contains("(0, 1/N)") && e.to_string().contains("N = 81"),
        "{e}"
    );
    let e = KalmanBmflc::new(KalmanSettings {
        r: -1.0,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(e.to_string(), "kalman.r = -1 must be in (0, 1000000000000]");
    let e = KalmanBmflc::new(KalmanSettings {
        spacing_hz: 0.1,
        ..Default::default()
    });
    assert!(e.unwrap_err().to_string().contains("at most 128"));
    let e = Wflc::new(WflcSettings {
        f_init_hz: 20.0,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(e.to_string(), "wflc.f_init_hz = 20 must be in [2, 13]");
    let e = Wflc::new(WflcSettings {
        f_min_hz: f64::NAN,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(e.setting(), "wflc.f_min_hz");
}

/// (e) Bad samples (NaN, infinite, absurd, or not later than the last) are skipped and
/// counted: the fit equals the fit of the clean sequence, to rounding.
#[test]
fn bad_samples_are_skipped() {
    let y = |t: f64| 0.1 * (TAU * 4.3 * t).sin() + 0.02;
    let pairs: [(Box<dyn TremorEstimator>, Box<dyn TremorEstimator>); 3] = [
        (Box::new(bmflc()), Box::new(bmflc())),
        (Box::new(kf()), Box::new(kf())),
        (Box::new(wflc()), Box::new(wflc())),
    ];
    for (mut dirty, mut clean) in pairs {
        for k in 0..1500 {
            let t = k as f64 * H;
            match k % 97 {
                5 => dirty.update(t, f64::NAN),
                6 => dirty.update(t, f64::INFINITY),
                7 => dirty.update(t, 1e200),
                8 => dirty.update(f64::NAN, y(t)),
                9 => {
                    dirty.update(t, y(t));
                    clean.update(t, y(t));
                    dirty.update(t - 0.5, y(t)); // earlier than the last sample
                    dirty.update(t, y(t)); // the same time again
                }
                _ => {
                    dirty.update(t, y(t));
                    clean.update(t, y(t));
                }
            }
        }
        assert_eq!(dirty.skipped(), 16 * 6);
        assert_eq!(clean.skipped(), 0);
        let t = 1499.0 * H + 0.04;
        let (d, c) = (dirty.predict(t), clean.predict(t));
        assert!((d - c).abs() < 1e-9 && d.is_finite(), "{d} vs {c}");
        dirty.reset();
        assert_eq!((dirty.skipped(), dirty.predict(1.0)), (0, 0.0));
    }
}

/// `reset` returns an estimator to its new state (bit for bit).
#[test]
fn reset_forgets_everything() {
    let y = |t: f64| 0.1 * (TAU * 5.1 * t).sin();
    let mut used = kf();
    run(&mut used, y, y, 1.0, H);
    used.reset();
    let (a, b) = (
        run(&mut used, y, y, 1.0, 0.04),
        run(&mut kf(), y, y, 1.0, 0.04),
    );
    assert_eq!(a, b);
}

fn sample_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -10.0..10.0f64,
        1 => -1e100..1e100f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(1e300),
    ]
}

fn time_step() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => Just(H),
        2 => 1e-9..0.1f64,
        1 => Just(0.0),
        1 => Just(-H),
        1 => Just(f64::NAN),
        1 => Just(1e12),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// Arbitrary sequences of finite and non-finite samples and time steps never make the
    /// outputs non-finite.
    #[test]
    fn outputs_stay_finite(steps in prop::collection::vec((time_step(), sample_value()), 1..200)) {
        let mut ests: Vec<Box<dyn TremorEstimator>> = vec![
            Box::new(bmflc()),
            Box::new(Bmflc::new(BmflcSettings::plain()).unwrap()),
            Box::new(kf()),
            Box::new(kf_steady()),
            Box::new(wflc()),
            Box::new(Wflc::new(WflcSettings { harmonics: 3, mu_b: 0.01, ..Default::default() }).unwrap()),
        ];
        let mut t = 0.0;
        let mut out = [0.0; 20];
        for (dt, y) in steps {
            let tk = t + dt;
            if tk.is_finite() && tk.abs() < 1e8 {
                t = tk;
            }
            for est in ests.iter_mut() {
                est.update(tk, y);
                prop_assert!(est.predict(t + 0.04).is_finite());
                est.predict_grid(t + H, H, &mut out);
                prop_assert!(out.iter().all(|v| v.is_finite()));
            }
        }
    }
}
