//! Recorded tremor motion as a human torque: the torque reproduces the band-passed recorded
//! motion on the TAWE model under the passive controller; the band-passed motion lives in its
//! band; bad settings are errors that name the problem.

use exo_models::{TaweModel, TaweParams};
use multibody::Plant;
use nalgebra::{Vector2, Vector4};
use sim::{
    band_limited_motion, builtin_recording, motion_torque, RecordedError, RecordedMotion,
    TorqueTrack, DEFAULT_BAND_HZ,
};
use tremor::recording::Recording;
use tremor::spectral::welch;
use tremor::Signal;

const POSE: [f64; 2] = [-0.1, 0.3];
const DT: f64 = 0.002;

fn plant() -> TaweModel {
    TaweModel::new(&TaweParams::simulation()).unwrap()
}

fn rk4<P: Plant>(
    plant: &P,
    x: &Vector4<f64>,
    u: &Vector2<f64>,
    h: &TorqueTrack,
    t: f64,
) -> Vector4<f64> {
    let f = |z: &Vector4<f64>, t: f64| plant.dynamics(z, u, &Vector2::from(h.value(t))).unwrap();
    let k1 = f(x, t);
    let k2 = f(&(x + k1 * (DT / 2.0)), t + DT / 2.0);
    let k3 = f(&(x + k2 * (DT / 2.0)), t + DT / 2.0);
    let k4 = f(&(x + k3 * DT), t + DT);
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (DT / 6.0)
}

/// Simulates the passive closed loop (u = B(q)^-1 bias(pose, 0) held over each step) under
/// the track's human torque from its initial state; returns the states at k DT.
fn simulate_passive(plant: &TaweModel, track: &TorqueTrack, duration: f64) -> Vec<Vector4<f64>> {
    let x_ref = Vector4::new(POSE[0], POSE[1], 0.0, 0.0);
    let steps = (duration / DT).round() as usize;
    let mut x = track.initial_state();
    let mut out = vec![x];
    for k in 0..steps {
        let u = mpc::pd_gravity_input(plant, &x, &x_ref, [0.0; 2], [0.0; 2]).unwrap();
        x = rk4(plant, &x, &u, track, k as f64 * DT);
        out.push(x);
    }
    out
}

fn fraction_in(x: &[f64], rate: f64, segment: usize, lo: f64, hi: f64) -> f64 {
    let psd = welch(x, rate, segment).unwrap();
    psd.band_power(lo, hi) / psd.band_power(0.0, rate / 2.0)
}

fn chfig7() -> Recording {
    builtin_recording("chfig7").unwrap()
}

/// The passive closed loop under the torque follows the band-passed recorded motion: over the
/// first 3 s within 1e-4 rad on both axes (observed 3e-5 RUD, 6e-5 FE; the FE motion's RMS is
/// 0.02 rad), from 1 s of recording time on. The residual comes from the zero-order hold of the
/// device torque (`B(q)` changes within a step) and the integration; the passive hold's slowly
/// unstable gravity mode at this pose amplifies it by about e per 1.5 s (1e-3 rad after ~9 s,
/// 0.3 rad after 20 s), so a longer run needs feedback to stay on the motion. Without the torque the wrist does not move, which the bound
/// excludes; with an axis without a channel that axis stays at its pose.
#[test]
fn torque_reproduces_the_recorded_motion_under_the_passive_hold() {
    let plant = plant();
    let rec = chfig7();
    for (channels, name) in [([Some(0), Some(1)], "both"), ([None, Some(1)], "FE only")] {
        let m = RecordedMotion {
            channels,
            start_s: 1.0,
            ..RecordedMotion::chfig7()
        };
        let duration = 3.0;
        let track = motion_torque(&plant, POSE, &rec, &m, duration, DT).unwrap();
        let xs = simulate_passive(&plant, &track, duration);
        let (mut worst, mut rms_fe) = ([0.0f64; 2], 0.0);
        for (k, x) in xs.iter().enumerate() {
            let want = track.state(k as f64 * DT);
            for a in 0..2 {
                worst[a] = worst[a].max((x[a] - want[a]).abs());
            }
            rms_fe += (want[1] - POSE[1]).powi(2);
        }
        let rms_fe = (rms_fe / xs.len() as f64).sqrt();
        assert!(rms_fe > 0.01, "{name}: FE motion RMS {rms_fe} rad");
        assert!(
            worst[0] < 1e-4 && worst[1] < 1e-4,
            "{name}: worst deviation {worst:?} rad (motion RMS {rms_fe})"
        );
        if channels[0].is_none() {
            assert_eq!(track.motion().bins()[0], 0);
            // Holding RUD still while FE moves costs RUD torque (coupling).
            assert!(track.rms()[0] > 1e-4, "{:?}", track.rms());
        }
        // The recorded motion itself: the FE rate is the recorded left-hand F/E+ rate in
        // rad/s (deg/s times pi/180) up to what lies outside 3-7 Hz (~4 % of its power over 50
        // s, ~9 % over these 10 s): a least-squares gain near 1 (a wrong sign gives -1, wrong
        // units 57 or 1/57).
        let (mut cross, mut own, mut res, mut den) = (0.0, 0.0, 0.0, 0.0);
        for n in 0..1000 {
            let recorded = rec.channels[1][100 + n].to_radians();
            let rate = track.motion().eval(n as f64 / 100.0)[1][1];
            cross += recorded * rate;
            own += rate * rate;
            res += (recorded - rate).powi(2);
            den += recorded * recorded;
        }
        let (gain, residual) = (cross / own, (res / den).sqrt());
        assert!(
            (0.9..1.1).contains(&gain) && residual < 0.35,
            "{name}: gain {gain}, residual {residual}"
        );
    }
}

/// Torque magnitudes on the TAWE model at the main scenario's pose (the synthetic Parkinsonian
/// torque has an RMS of ~0.2 N m): FE ~0.29 N m over 50 s of chfig7, RUD (the weak right hand)
/// ~0.02 N m; the torque is >99 % in 2.5-7.5 Hz (the model's nonlinearity adds a little out of
/// the band).
#[test]
fn torque_magnitudes_and_spectrum() {
    let plant = plant();
    let rec = chfig7();
    let track = motion_torque(&plant, POSE, &rec, &RecordedMotion::chfig7(), 50.0, DT).unwrap();
    let rms = track.rms();
    assert!((0.2..0.4).contains(&rms[1]), "FE torque RMS {rms:?} N m");
    assert!((0.01..0.04).contains(&rms[0]), "RUD torque RMS {rms:?} N m");
    let s = track.samples();
    assert!((s.rate_hz - 2.0 / DT).abs() < 1e-9);
    assert_eq!(s.channels[0].len(), 50_001);
    for a in 0..2 {
        let f = fraction_in(&s.channels[a], s.rate_hz, 10_000, 2.5, 7.5);
        assert!(
            f > 0.99,
            "axis {a}: {f} of the torque's power in 2.5-7.5 Hz"
        );
    }
    // The signal interpolates its samples linearly and holds after the last.
    let (v0, v1) = (s.channels[1][10], s.channels[1][11]);
    let mid = track.value(10.5 * DT / 2.0)[1];
    assert!((mid - 0.5 * (v0 + v1)).abs() < 1e-12);
    assert_eq!(
        track.value(60.0),
        [s.channels[0][50_000], s.channels[1][50_000]]
    );
}

/// The band-passed angle has no content outside the band (Welch PSD, 0.1-Hz bins with a Hann
/// window: only its leakage, < 1e-4 of the power, lies outside 2.5-7.5 Hz), while the plain
/// integral of the recorded rate has most of its power outside (drift).
#[test]
fn band_passed_motion_lives_in_its_band() {
    let rec = chfig7();
    for band in [DEFAULT_BAND_HZ, (3.0, 6.0)] {
        let m = RecordedMotion {
            band_hz: band,
            ..RecordedMotion::chfig7()
        };
        let motion = band_limited_motion(&rec, &m, 50.0).unwrap();
        for a in 0..2 {
            let theta: Vec<f64> = (0..5000)
                .map(|k| motion.eval(k as f64 / 100.0)[a][0])
                .collect();
            let f = fraction_in(&theta, 100.0, 1000, band.0 - 0.5, band.1 + 0.5);
            assert!(1.0 - f < 1e-4, "band {band:?} axis {a}: {f} in band");
            let mut angle = 0.0;
            let raw: Vec<f64> = rec.channels[m.channels[a].unwrap()][..5000]
                .iter()
                .map(|v| {
                    angle += v * m.gain[a] / rec.rate_hz;
                    angle
                })
                .collect();
            let f_raw = fraction_in(&raw, 100.0, 1000, band.0 - 0.5, band.1 + 0.5);
            assert!(
                f_raw < 0.5,
                "band {band:?} axis {a}: raw integral {f_raw} in band"
            );
        }
    }
    // The motion scales with `scale`.
    let m = RecordedMotion::chfig7();
    let one = band_limited_motion(&rec, &m, 10.0).unwrap().eval(2.345);
    let two = band_limited_motion(&rec, &RecordedMotion { scale: 2.0, ..m }, 10.0)
        .unwrap()
        .eval(2.345);
    for a in 0..2 {
        for d in 0..3 {
            assert!((two[a][d] - 2.0 * one[a][d]).abs() <= 1e-12 * one[a][d].abs().max(1.0));
        }
    }
}

#[test]
fn bad_settings_are_errors_naming_the_problem() {
    let plant = plant();
    let rec = chfig7();
    let base = RecordedMotion::chfig7();
    let run = |rec: &Recording, m: &RecordedMotion, pose: [f64; 2], duration: f64, dt: f64| {
        let e = motion_torque(&plant, pose, rec, m, duration, dt).unwrap_err();
        (e.clone(), e.to_string())
    };

    // A channel out of range.
    let m = RecordedMotion {
        channels: [Some(0), Some(2)],
        ..base
    };
    let (e, s) = run(&rec, &m, POSE, 5.0, DT);
    assert!(
        matches!(
            e,
            RecordedError::Channel {
                axis: 1,
                channel: 2,
                channels: 2
            }
        ),
        "{e:?}"
    );
    assert!(
        s.contains("FE") && s.contains("channel 2 out of range"),
        "{s}"
    );

    // Too short, by how much (59.99 s recorded; never held at the last sample).
    let m = RecordedMotion {
        start_s: 30.0,
        ..base
    };
    assert!(motion_torque(&plant, POSE, &rec, &m, 29.99, DT).is_ok());
    let (e, s) = run(&rec, &m, POSE, 30.0, DT);
    assert!(matches!(e, RecordedError::TooShort { .. }), "{e:?}");
    assert!(
        s.contains("59.99 s long") && s.contains("0.010000 s too short"),
        "{s}"
    );
    let (_, s) = run(&rec, &base, POSE, 65.0, DT);
    assert!(s.contains("5.010000 s too short"), "{s}");

    // Non-finite recorded values and settings.
    let mut bad = rec.clone();
    bad.channels[1][123] = f64::NAN;
    let (e, s) = run(&bad, &base, POSE, 5.0, DT);
    assert!(matches!(e, RecordedError::NonFinite(_)), "{e:?}");
    assert!(s.contains("channel 1 sample 123"), "{s}");
    // An unused channel may hold anything.
    let fe_only = RecordedMotion {
        channels: [None, Some(0)],
        ..base
    };
    assert!(motion_torque(&plant, POSE, &bad, &fe_only, 5.0, DT).is_ok());
    let (_, s) = run(
        &rec,
        &RecordedMotion {
            scale: f64::INFINITY,
            ..base
        },
        POSE,
        5.0,
        DT,
    );
    assert!(s.contains("scale"), "{s}");
    let (_, s) = run(&rec, &base, [0.0, f64::NAN], 5.0, DT);
    assert!(s.contains("FE pose"), "{s}");

    // Bands outside (0, Nyquist), reversed, without a bin, or above the control rate's Nyquist.
    for (band, what) in [
        ((0.0, 6.0), "Nyquist = 50 Hz"),
        ((3.0, 50.0), "Nyquist = 50 Hz"),
        ((6.0, 3.0), "0 < low < high"),
        ((3.001, 3.01), "no frequency bin"),
    ] {
        let m = RecordedMotion {
            band_hz: band,
            ..base
        };
        let (e, s) = run(&rec, &m, POSE, 5.0, DT);
        assert!(matches!(e, RecordedError::Band(_)), "{band:?}: {e:?}");
        assert!(s.contains(what), "{band:?}: {s}");
    }
    let (e, s) = run(&rec, &base, POSE, 5.0, 0.1);
    assert!(
        matches!(e, RecordedError::Band(_)) && s.contains("1 / (2 dt) = 5 Hz"),
        "{s}"
    );

    // A pose, or a motion, where the model cannot be evaluated.
    let (e, s) = run(&rec, &base, [0.0, 3.0], 5.0, DT);
    assert!(matches!(e, RecordedError::Model { .. }), "{e:?}");
    assert!(s.contains("the pose (0, 3) rad"), "{s}");
    let (e, s) = run(
        &rec,
        &RecordedMotion {
            scale: 200.0,
            ..base
        },
        POSE,
        5.0,
        DT,
    );
    assert!(matches!(e, RecordedError::Model { .. }), "{e:?}");
    assert!(s.contains("of the motion"), "{s}");

    // Other settings.
    let (e, _) = run(
        &rec,
        &RecordedMotion {
            start_s: -1.0,
            ..base
        },
        POSE,
        5.0,
        DT,
    );
    assert!(matches!(e, RecordedError::Settings(_)), "{e:?}");
    let (e, _) = run(&rec, &base, POSE, 0.0, DT);
    assert!(matches!(e, RecordedError::Settings(_)), "{e:?}");
}
