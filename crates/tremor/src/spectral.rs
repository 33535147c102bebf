//! Spectral metrics: Welch power spectral density, band power and its reduction.

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// A one-sided power spectral density.
#[derive(Debug, Clone, PartialEq)]
pub struct Psd {
    /// Frequencies \[Hz\].
    pub freqs: Vec<f64>,
    /// Power per hertz (signal units squared per Hz).
    pub power: Vec<f64>,
}

/// Welch's estimate: Hann-windowed segments of `segment` samples with 50 % overlap, averaged
/// periodograms, one-sided, scaled so that integrating the PSD gives the signal's variance.
/// Returns `None` when the signal is shorter than one segment or `segment < 8`.
pub fn welch(signal: &[f64], rate_hz: f64, segment: usize) -> Option<Psd> {
    if segment < 8 || signal.len() < segment || rate_hz.is_nan() || rate_hz <= 0.0 {
        return None;
    }
    let window: Vec<f64> = (0..segment)
        .map(|i| 0.5 - 0.5 * (core::f64::consts::TAU * i as f64 / segment as f64).cos())
        .collect();
    let u: f64 = window.iter().map(|w| w * w).sum::<f64>();
    let fft = FftPlanner::new().plan_fft_forward(segment);
    let step = segment / 2;
    let bins = segment / 2 + 1;
    let mut power = vec![0.0; bins];
    let mut buf = vec![Complex::new(0.0, 0.0); segment];
    let mut count = 0usize;
    let mut start = 0;
    while start + segment <= signal.len() {
        let seg = &signal[start..start + segment];
        let mean = seg.iter().sum::<f64>() / segment as f64;
        for (b, (x, w)) in buf.iter_mut().zip(seg.iter().zip(&window)) {
            *b = Complex::new((x - mean) * w, 0.0);
        }
        fft.process(&mut buf);
        for (k, p) in power.iter_mut().enumerate() {
            let one_sided = if k == 0 || (segment.is_multiple_of(2) && k == segment / 2) {
                1.0
            } else {
                2.0
            };
            *p += one_sided * buf[k].norm_sqr() / (rate_hz * u);
        }
        count += 1;
        start += step;
    }
    for p in power.iter_mut() {
        *p /= count as f64;
    }
    let freqs = (0..bins)
        .map(|k| k as f64 * rate_hz / segment as f64)
        .collect();
    Some(Psd { freqs, power })
}

impl Psd {
    /// Power in `[lo, hi]` Hz (rectangle rule over the bins inside the band).
    pub fn band_power(&self, lo: f64, hi: f64) -> f64 {
        let df = if self.freqs.len() > 1 {
            self.freqs[1] - self.freqs[0]
        } else {
            0.0
        };
        self.freqs
            .iter()
            .zip(&self.power)
            .filter(|(f, _)| **f >= lo && **f <= hi)
            .map(|(_, p)| p * df)
            .sum()
    }

    /// Frequency of the largest PSD value \[Hz\] (DC excluded).
    pub fn peak(&self) -> f64 {
        self.freqs
            .iter()
            .zip(&self.power)
            .skip(1)
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(0.0, |(f, _)| *f)
    }
}

/// Fractional power reduction `1 - after / before` and the same in dB (`10 log10(after /
/// before)`, negative when reduced).
pub fn reduction(before: f64, after: f64) -> (f64, f64) {
    if before > 0.0 {
        (1.0 - after / before, 10.0 * (after / before).log10())
    } else {
        (0.0, 0.0)
    }
}
