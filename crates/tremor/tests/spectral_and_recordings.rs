//! Welch PSD against known signals; band-limited noise stays in its band; the recorded
//! Parkinsonian tremor peaks in the tremor band; malformed recordings are errors.

use approx::assert_relative_eq;
use std::path::PathBuf;
use tremor::recording::{Recording, RecordingError};
use tremor::spectral::{reduction, welch};
use tremor::{band_limited, HarmonicSum, Signal, TremorPreset};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn sample<S: Signal>(s: &S, axis: usize, rate: f64, n: usize) -> Vec<f64> {
    (0..n).map(|k| s.value(k as f64 / rate)[axis]).collect()
}

#[test]
fn sine_power_and_peak() {
    // A 5 Hz sine of amplitude 0.3 sampled at 500 Hz: variance 0.045, peak at 5 Hz.
    let rate = 500.0;
    let x: Vec<f64> = (0..20_000)
        .map(|k| 0.3 * (std::f64::consts::TAU * 5.0 * k as f64 / rate).sin())
        .collect();
    let psd = welch(&x, rate, 1000).unwrap();
    assert_relative_eq!(psd.peak(), 5.0, epsilon = 0.5);
    assert_relative_eq!(psd.band_power(0.0, 250.0), 0.045, max_relative = 0.02);
    assert_relative_eq!(psd.band_power(3.0, 7.0), 0.045, max_relative = 0.02);
    assert!(psd.band_power(10.0, 250.0) < 1e-4);
    assert!(welch(&x[..100], rate, 1000).is_none());
    let (frac, db) = reduction(1.0, 0.1);
    assert_relative_eq!(frac, 0.9);
    assert_relative_eq!(db, -10.0);
}

#[test]
fn tremor_and_noise_live_in_their_bands() {
    let rate = 500.0;
    for s in [
        HarmonicSum::tremor(TremorPreset::Parkinsonian, 0.1, 1),
        band_limited(3.0, 6.0, [0.1, 0.1], 64, 2),
    ] {
        for axis in 0..2 {
            let x = sample(&s, axis, rate, 30_000);
            let psd = welch(&x, rate, 2000).unwrap();
            let total = psd.band_power(0.0, rate / 2.0);
            let band = psd.band_power(2.5, 6.5);
            assert!(
                band / total > 0.95,
                "axis {axis}: {band} of {total} in band"
            );
            // Welch's Hann-weighted average of a strongly beating sum of 7 lines is within ~20 %
            // of its variance (the line spacing, 0.5 Hz, beats within each 4-s segment).
            let rms = s.rms()[axis];
            assert_relative_eq!(total, rms * rms, max_relative = 0.25);
        }
    }
}

#[test]
fn recorded_parkinsonian_tremor_peaks_in_the_tremor_band() {
    // chfig7: bilateral postural tremor, time column + 2 channels, 100 Hz, deg/s.
    let rec = Recording::from_csv(&data("chfig7.csv"), true, 100.0).unwrap();
    assert_eq!(rec.channels.len(), 2);
    assert!(rec.duration() > 50.0);
    for c in 0..2 {
        let psd = welch(&rec.channels[c], rec.rate_hz, 512).unwrap();
        let peak = psd.peak();
        assert!((3.0..=8.0).contains(&peak), "channel {c}: peak {peak} Hz");
    }
    let rec1 = Recording::from_csv(&data("chfig1.csv"), false, 100.0).unwrap();
    let sig = rec1
        .signal([Some(0), None], [std::f64::consts::PI / 180.0, 0.0])
        .unwrap();
    let v = sig.value(0.005);
    assert_relative_eq!(
        v[0],
        0.5 * (30.51758 + 6.103516) * std::f64::consts::PI / 180.0,
        max_relative = 1e-12
    );
    assert_eq!(v[1], 0.0);
    assert!(rec1.signal([Some(5), None], [1.0, 1.0]).is_err());
}

#[test]
fn malformed_recordings_are_errors() {
    let dir = std::env::temp_dir().join(format!("tremor-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "1.0,2.0\n3.0,x\n").unwrap();
    let e = Recording::from_csv(&bad, false, 100.0).unwrap_err();
    assert!(
        matches!(e, RecordingError::Parse(_)) && e.to_string().contains("line 2"),
        "{e}"
    );
    std::fs::write(&bad, "1.0,2.0\n3.0\n").unwrap();
    assert!(Recording::from_csv(&bad, false, 100.0).is_err());
    assert!(matches!(
        Recording::from_csv(&dir.join("missing.csv"), false, 100.0),
        Err(RecordingError::Io(_))
    ));
    assert!(matches!(
        Recording::from_csv(&bad, false, 0.0),
        Err(RecordingError::Invalid(_))
    ));
    std::fs::remove_dir_all(&dir).ok();
}
