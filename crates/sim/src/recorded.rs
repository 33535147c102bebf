//! Recorded tremor motion turned into a human torque ([`motion_torque`]): a gyroscope
//! recording (angular rate) is band-passed to the tremor band and integrated to an angle, and
//! the torque that makes the plant follow `q(t) = pose + theta(t)` under the `passive`
//! controller is computed by inverse dynamics and sampled at twice the control rate. The
//! built-in recording is [`builtin_recording`].

use multibody::{ModelError, Plant};
use nalgebra::{Vector2, Vector4};
use std::f64::consts::{PI, TAU};
use std::fmt;
use tremor::recording::{RecordedSignal, Recording};
use tremor::Signal;

/// The default tremor band \[Hz\]: 3-7 Hz, where the tremor of the shared recordings' F/E
/// channels lies (their peaks are at 4.3-6.4 Hz; 3-6 Hz would cut the skirt of the peaks near
/// 5.5 Hz). The spectra are in docs/performance.md. A `recorded-motion` scenario's metrics use
/// its own band.
pub const DEFAULT_BAND_HZ: (f64, f64) = (3.0, 7.0);

/// Names accepted by [`builtin_recording`].
pub const BUILTIN_RECORDINGS: [&str; 1] = ["chfig7"];

const CHFIG7: &str = include_str!("../data/chfig7.csv");

/// An embedded copy of a shared tremor recording (`crates/sim/data/`, see its `SOURCE.md`), so
/// built-in scenarios need no file on disk; `None` for an unknown name.
///
/// `chfig7` (also `chfig7.csv`): bilateral postural Parkinsonian tremor, 100 Hz, deg/s, 60 s,
/// channel 0 right hand F+/E, channel 1 left hand F/E+ (the time column is dropped).
pub fn builtin_recording(name: &str) -> Option<Recording> {
    match name {
        "chfig7" | "chfig7.csv" => Recording::parse_csv(CHFIG7, "chfig7.csv", true, 100.0).ok(),
        _ => None,
    }
}

/// Settings of a recorded tremor motion turned into a torque. Axes are `[RUD, FE]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedMotion {
    /// The recording's channel driving each axis (`None`: the axis is held at its pose).
    pub channels: [Option<usize>; 2],
    /// Radians of the model's axis per recorded unit integrated over time (e.g. `-pi/180` for
    /// a deg/s flexion-positive channel, since the model's +FE is extension).
    pub gain: [f64; 2],
    /// The kept band `(lo, hi)` \[Hz\], `0 < lo < hi <` the recording's Nyquist frequency
    /// (default [`DEFAULT_BAND_HZ`]).
    pub band_hz: (f64, f64),
    /// Recording time \[s\] at which the motion starts (time 0 of the torque), `>= 0`.
    pub start_s: f64,
    /// Factor on the motion (the band-passed angle), `>= 0`; the torque grows with it (almost
    /// linearly for small motions: the model is nonlinear).
    pub scale: f64,
}

impl RecordedMotion {
    /// The stand-in of the built-in recording `chfig7` ([`builtin_recording`]): FE from the
    /// left hand's F/E+ channel (1, gain `pi/180`), RUD from the right hand's F+/E channel (0,
    /// gain `-pi/180`), band [`DEFAULT_BAND_HZ`], from the start, unscaled.
    ///
    /// The recordings have no radial/ulnar channel: two real, different tremors of one
    /// patient (the left hand's extension-positive channel matches the model's +FE) stand in
    /// for a measured RUD tremor. The right hand's tremor is about 20 times weaker than the
    /// left's (3.2 against 65 deg/s RMS).
    pub fn chfig7() -> Self {
        Self {
            channels: [Some(0), Some(1)],
            gain: [-PI / 180.0, PI / 180.0],
            band_hz: DEFAULT_BAND_HZ,
            start_s: 0.0,
            scale: 1.0,
        }
    }
}

/// Why a recorded motion could not be turned into a torque.
#[derive(Debug, Clone, PartialEq)]
pub enum RecordedError {
    /// An axis names a channel the recording does not have.
    Channel {
        /// Axis (0 RUD, 1 FE).
        axis: usize,
        /// The channel asked for.
        channel: usize,
        /// Number of channels of the recording.
        channels: usize,
    },
    /// The recording ends before `start_s + duration`.
    TooShort {
        /// Recording length `(samples - 1) / rate` \[s\].
        length_s: f64,
        /// `start_s + duration` \[s\].
        needed_s: f64,
    },
    /// A recorded value or a setting is NaN or infinite (what and where).
    NonFinite(String),
    /// The band is empty, reversed or not inside `(0, Nyquist)` (what is wrong).
    Band(String),
    /// Another setting is out of range (which and why).
    Settings(String),
    /// The model cannot be evaluated at the pose or on the motion.
    Model {
        /// Where: `pose` or the time on the motion.
        at: String,
        /// The model's error.
        error: ModelError,
    },
}

impl fmt::Display for RecordedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecordedError::Channel {
                axis,
                channel,
                channels,
            } => write!(
                f,
                "{} axis: channel {channel} out of range (the recording has {channels} channels)",
                AXES[*axis]
            ),
            RecordedError::TooShort { length_s, needed_s } => write!(
                f,
                "the recording is {length_s} s long, {:.6} s too short for start + duration = \
                 {needed_s} s",
                needed_s - length_s
            ),
            RecordedError::NonFinite(s) => write!(f, "non-finite value: {s}"),
            RecordedError::Band(s) => write!(f, "band: {s}"),
            RecordedError::Settings(s) => write!(f, "recorded motion: {s}"),
            RecordedError::Model { at, error } => {
                write!(f, "the model cannot be evaluated at {at}: {error}")
            }
        }
    }
}

impl std::error::Error for RecordedError {}

const AXES: [&str; 2] = ["RUD", "FE"];

/// One sinusoid of the angle: `Re(c e^{i omega t})`, `t` recording time.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Component {
    omega: f64,
    re: f64,
    im: f64,
}

/// The band-limited recorded angle `theta(t)` of each axis \[rad\] (a sum of sinusoids, the
/// kept DFT bins), with its exact derivatives; `t = 0` is the recording time `start_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct BandLimitedMotion {
    axes: [Vec<Component>; 2],
    start_s: f64,
}

impl BandLimitedMotion {
    /// `[theta, theta', theta'']` of each axis at `t` (`[RUD, FE]`; rad, rad/s, rad/s^2).
    pub fn eval(&self, t: f64) -> [[f64; 3]; 2] {
        let tr = self.start_s + t;
        let mut out = [[0.0; 3]; 2];
        for (o, comps) in out.iter_mut().zip(&self.axes) {
            for c in comps {
                let (s, co) = (c.omega * tr).sin_cos();
                let (zr, zi) = (c.re * co - c.im * s, c.re * s + c.im * co);
                o[0] += zr;
                o[1] -= c.omega * zi;
                o[2] -= c.omega * c.omega * zr;
            }
        }
        out
    }

    /// `eval(j h)` for `j = 0..n` by rotating each sinusoid's phasor (re-synchronised with
    /// exact values every 256 steps).
    fn samples(&self, h: f64, n: usize) -> Vec<[[f64; 3]; 2]> {
        let mut out = vec![[[0.0; 3]; 2]; n];
        for (a, comps) in self.axes.iter().enumerate() {
            for c in comps {
                let (rs, rc) = (c.omega * h).sin_cos();
                let (mut zr, mut zi) = (0.0, 0.0);
                for (j, o) in out.iter_mut().enumerate() {
                    if j % 256 == 0 {
                        let (s, co) = (c.omega * (self.start_s + j as f64 * h)).sin_cos();
                        (zr, zi) = (c.re * co - c.im * s, c.re * s + c.im * co);
                    } else {
                        (zr, zi) = (zr * rc - zi * rs, zr * rs + zi * rc);
                    }
                    o[a][0] += zr;
                    o[a][1] -= c.omega * zi;
                    o[a][2] -= c.omega * c.omega * zr;
                }
            }
        }
        out
    }

    /// Number of sinusoids (kept DFT bins) of each axis.
    pub fn bins(&self) -> [usize; 2] {
        [self.axes[0].len(), self.axes[1].len()]
    }
}

fn finite(v: f64, what: &str) -> Result<(), RecordedError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(RecordedError::NonFinite(format!("{what} = {v}")))
    }
}

/// The band-passed, integrated recorded angle of [`RecordedMotion`] over `duration` seconds
/// from `start_s` (the first two steps of [`motion_torque`]). Errors: a channel out of range, a
/// recording shorter than `start_s + duration` (never held at its last sample), a non-finite
/// sample or setting, a band outside `(0, Nyquist)` or without a DFT bin, a negative `start_s`
/// or `scale`, a non-positive `duration`.
pub fn band_limited_motion(
    rec: &Recording,
    m: &RecordedMotion,
    duration: f64,
) -> Result<BandLimitedMotion, RecordedError> {
    finite(duration, "duration")?;
    finite(m.start_s, "start_s")?;
    finite(m.scale, "scale")?;
    finite(m.band_hz.0, "band low edge")?;
    finite(m.band_hz.1, "band high edge")?;
    for a in 0..2 {
        finite(m.gain[a], &format!("{} gain", AXES[a]))?;
    }
    finite(rec.rate_hz, "recording rate")?;
    if duration <= 0.0 {
        return Err(RecordedError::Settings(format!(
            "duration {duration} s must be > 0"
        )));
    }
    if m.start_s < 0.0 {
        return Err(RecordedError::Settings(format!(
            "start_s {} s must be >= 0",
            m.start_s
        )));
    }
    if m.scale < 0.0 {
        return Err(RecordedError::Settings(format!(
            "scale {} must be >= 0",
            m.scale
        )));
    }
    if rec.rate_hz <= 0.0 {
        return Err(RecordedError::Settings(format!(
            "recording rate {} Hz must be > 0",
            rec.rate_hz
        )));
    }
    let n = rec.channels.first().map_or(0, Vec::len);
    if n < 2 || rec.channels.iter().any(|c| c.len() != n) {
        return Err(RecordedError::Settings(
            "the recording needs at least two samples and channels of equal length".into(),
        ));
    }
    for (axis, c) in m.channels.iter().enumerate() {
        if let Some(c) = *c {
            if c >= rec.channels.len() {
                return Err(RecordedError::Channel {
                    axis,
                    channel: c,
                    channels: rec.channels.len(),
                });
            }
            if let Some(i) = rec.channels[c].iter().position(|v| !v.is_finite()) {
                return Err(RecordedError::NonFinite(format!(
                    "channel {c} sample {i} (t = {} s) is {}",
                    i as f64 / rec.rate_hz,
                    rec.channels[c][i]
                )));
            }
        }
    }
    let length_s = (n - 1) as f64 / rec.rate_hz;
    let needed_s = m.start_s + duration;
    if needed_s > length_s * (1.0 + 1e-12) {
        return Err(RecordedError::TooShort { length_s, needed_s });
    }
    let (lo, hi) = m.band_hz;
    let nyquist = rec.rate_hz / 2.0;
    if !(lo > 0.0 && lo < hi && hi < nyquist) {
        return Err(RecordedError::Band(format!(
            "({lo}, {hi}) Hz must satisfy 0 < low < high < Nyquist = {nyquist} Hz"
        )));
    }
    // Bins k with lo <= k rate / n <= hi (0 < k < n / 2 by the test above).
    let df = rec.rate_hz / n as f64;
    let k_lo = ((lo / df) - 1e-9).ceil().max(1.0) as usize;
    let k_hi = ((hi / df) + 1e-9).floor() as usize;
    if k_hi < k_lo {
        return Err(RecordedError::Band(format!(
            "({lo}, {hi}) Hz holds no frequency bin of the recording (resolution {df} Hz)"
        )));
    }
    let twiddle: Vec<(f64, f64)> = (0..n)
        .map(|i| (TAU * i as f64 / n as f64).sin_cos())
        .collect();
    let mut axes: [Vec<Component>; 2] = [Vec::new(), Vec::new()];
    for (a, comps) in axes.iter_mut().enumerate() {
        let Some(c) = m.channels[a] else { continue };
        let x = &rec.channels[c];
        let (x0, slope) = (x[0], (x[n - 1] - x[0]) / (n - 1) as f64);
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, v)| v - x0 - slope * i as f64)
            .collect();
        let g = m.gain[a] * m.scale;
        for k in k_lo..=k_hi {
            // X_k = sum y_i e^{-i 2 pi k i / n}; the rate's sinusoid is Re(A e^{i w t}), A = 2 X_k / n.
            let (mut xr, mut xi) = (0.0, 0.0);
            let mut idx = 0usize;
            for v in &y {
                let (s, co) = twiddle[idx];
                xr += v * co;
                xi -= v * s;
                idx += k;
                if idx >= n {
                    idx -= n;
                }
            }
            let omega = TAU * k as f64 * df;
            let (ar, ai) = (2.0 * xr / n as f64, 2.0 * xi / n as f64);
            // The angle: g A / (i w) = g (ai - i ar) / w.
            comps.push(Component {
                omega,
                re: g * ai / omega,
                im: -g * ar / omega,
            });
        }
    }
    Ok(BandLimitedMotion {
        axes,
        start_s: m.start_s,
    })
}

/// The human torque that reproduces a recorded motion on a plant under the `passive`
/// controller (see [`motion_torque`]), as a two-axis [`Signal`] \[N m\].
///
/// Time 0 of the track is the recording time `start_s`; samples every `dt / 2` up to
/// `duration` (the last at most `dt / 2` past it), linear interpolation between them, held
/// after the last. The initial state the motion starts from is [`TorqueTrack::initial_state`].
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueTrack {
    signal: RecordedSignal,
    samples: Recording,
    motion: BandLimitedMotion,
    pose: [f64; 2],
}

impl Signal for TorqueTrack {
    fn value(&self, t: f64) -> [f64; 2] {
        self.signal.value(t)
    }
}

impl TorqueTrack {
    /// The torque samples: channels `[RUD, FE]` \[N m\] at `2 / dt` Hz from time 0.
    pub fn samples(&self) -> &Recording {
        &self.samples
    }

    /// The band-limited recorded angle the torque reproduces (relative to the pose).
    pub fn motion(&self) -> &BandLimitedMotion {
        &self.motion
    }

    /// The pose the motion is about `[RUD, FE]` \[rad\].
    pub fn pose(&self) -> [f64; 2] {
        self.pose
    }

    /// The reproduced motion's state `[pose + theta(t), theta'(t)]` [rad, rad/s].
    pub fn state(&self, t: f64) -> Vector4<f64> {
        let e = self.motion.eval(t);
        Vector4::new(
            self.pose[0] + e[0][0],
            self.pose[1] + e[1][0],
            e[0][1],
            e[1][1],
        )
    }

    /// The state to start a simulation from: [`TorqueTrack::state`] at 0.
    pub fn initial_state(&self) -> Vector4<f64> {
        self.state(0.0)
    }

    /// RMS of the torque samples per axis \[N m\].
    pub fn rms(&self) -> [f64; 2] {
        let mut r = [0.0; 2];
        for (a, v) in r.iter_mut().enumerate() {
            let c = &self.samples.channels[a];
            *v = (c.iter().map(|x| x * x).sum::<f64>() / c.len() as f64).sqrt();
        }
        r
    }
}

/// The human torque `h(t)` that makes `plant`, held by the `passive` controller at `pose`
/// (device torque `u = B(q)^-1 bias(pose, 0)`), follow `q(t) = pose + theta(t)`, `theta` the
/// band-passed recorded angle of [`band_limited_motion`], over `duration` seconds, sampled
/// every `dt / 2`.
///
/// # Method
///
/// 1. Each used channel (a rate, recorded units per second) is made periodic over the whole
///    recording by removing the straight line through its first and last samples (the jump of
///    the periodic extension would otherwise leak into every frequency bin and ring at the
///    ends), then transformed by a direct DFT over the bins inside `band_hz` only (inclusive;
///    resolution `rate / N`, 1/60 Hz for a 60-s recording). Every other bin is dropped: a
///    zero-phase, brick-wall band-pass of the whole recording.
/// 2. The kept bins are a sum of sinusoids of the rate; divided by `i omega` they give the
///    angle, so `theta`, `theta'`, `theta''` are evaluated analytically (the band-limited
///    interpolation of the samples), times `gain * scale`.
/// 3. The `passive` controller applies the device torque `u = B(q)^-1 bias(pose, 0)`, so the
///    closed loop is `M(q) q'' + bias(q, q') = bias(pose, 0) + B_h h`, and the human torque
///    that reproduces `q(t)` is `h(t) = B_h^-1 [M(q) q'' + bias(q, q') - bias(pose, 0)]`, on
///    both axes (an axis without a channel is held at its pose, which the coupling makes cost
///    torque too).
/// 4. `h` is sampled every `dt / 2` from `start_s` (so the RK4 plant, which evaluates the
///    human torque at `t`, `t + dt/2`, `t + dt`, meets samples) and read by linear
///    interpolation in between.
///
/// Errors as [`band_limited_motion`], and: a non-finite pose, `dt` not in `(0, duration]` or
/// too coarse for the band (`band_hz.1 >= 1 / (2 dt)`), a pose or a point of the motion where
/// the model cannot be evaluated, a singular `B_h`.
pub fn motion_torque<P: Plant>(
    plant: &P,
    pose: [f64; 2],
    rec: &Recording,
    m: &RecordedMotion,
    duration: f64,
    dt: f64,
) -> Result<TorqueTrack, RecordedError> {
    finite(pose[0], "RUD pose")?;
    finite(pose[1], "FE pose")?;
    finite(dt, "dt")?;
    let motion = band_limited_motion(rec, m, duration)?;
    if !(dt > 0.0 && dt <= duration) {
        return Err(RecordedError::Settings(format!(
            "dt {dt} s must be in (0, duration = {duration} s]"
        )));
    }
    if m.band_hz.1 * 2.0 * dt >= 1.0 {
        return Err(RecordedError::Band(format!(
            "high edge {} Hz is not below the control rate's Nyquist frequency 1 / (2 dt) = {} Hz",
            m.band_hz.1,
            0.5 / dt
        )));
    }
    let rest = Vector4::new(pose[0], pose[1], 0.0, 0.0);
    let hold = plant
        .wrist_terms(&rest)
        .map_err(|error| RecordedError::Model {
            at: format!("the pose ({}, {}) rad", pose[0], pose[1]),
            error,
        })?
        .bias;
    let h = dt / 2.0;
    let steps = ((duration / h) - 1e-9).ceil() as usize;
    let states = motion.samples(h, steps + 1);
    let mut out = [Vec::with_capacity(steps + 1), Vec::with_capacity(steps + 1)];
    for (j, e) in states.iter().enumerate() {
        let t = j as f64 * h;
        let x = Vector4::new(pose[0] + e[0][0], pose[1] + e[1][0], e[0][1], e[1][1]);
        let at = |error| RecordedError::Model {
            at: format!("t = {t} s of the motion (q = ({}, {}) rad)", x[0], x[1]),
            error,
        };
        let w = plant.wrist_terms(&x).map_err(at)?;
        let rhs = w.mass * Vector2::new(e[0][2], e[1][2]) + w.bias - hold;
        let tau = w
            .b_h
            .lu()
            .solve(&rhs)
            .ok_or_else(|| at(ModelError::SingularInputMap))?;
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(RecordedError::NonFinite(format!("torque at t = {t} s")));
        }
        out[0].push(tau[0]);
        out[1].push(tau[1]);
    }
    let samples = Recording {
        rate_hz: 1.0 / h,
        channels: out.to_vec(),
    };
    let signal = samples
        .signal([Some(0), Some(1)], [1.0, 1.0])
        .map_err(|e| RecordedError::Settings(e.to_string()))?;
    Ok(TorqueTrack {
        signal,
        samples,
        motion,
        pose,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine_recording(f: f64, amp: f64, n: usize) -> Recording {
        let x: Vec<f64> = (0..n)
            .map(|i| amp * (TAU * f * i as f64 / 100.0).cos())
            .collect();
        Recording {
            rate_hz: 100.0,
            channels: vec![x.clone(), x.iter().map(|v| 3.0 * v).collect()],
        }
    }

    #[test]
    fn a_bin_sinusoid_integrates_exactly() {
        // 5 Hz on a 10-s recording (1000 samples) is bin 50: a rate A cos(w t) is the angle (A / w) sin(w t).
        let (f, amp) = (5.0, 2.0);
        let rec = sine_recording(f, amp, 1000);
        let m = RecordedMotion {
            channels: [None, Some(0)],
            gain: [1.0, 0.5],
            band_hz: (3.0, 7.0),
            start_s: 1.0,
            scale: 2.0,
        };
        let motion = band_limited_motion(&rec, &m, 5.0).unwrap();
        assert_eq!(motion.bins()[0], 0);
        let w = TAU * f;
        // 5 Hz is periodic over the recording; the detrend's small ramp (the first and last
        // samples differ by 5 %) leaks a little into the bins.
        for t in [0.0, 0.013, 1.7, 4.99] {
            let e = motion.eval(t);
            let tr = t + 1.0;
            let want = amp / w * (w * tr).sin();
            assert!((e[1][0] - want).abs() < 0.02 * amp / w, "t {t}");
            assert!((e[1][1] - amp * (w * tr).cos()).abs() < 0.02 * amp, "t {t}");
            assert!((e[1][2] + w * amp * (w * tr).sin()).abs() < 0.02 * amp * w);
            assert_eq!(e[0], [0.0; 3]);
        }
        // Out of band: nothing kept.
        let m2 = RecordedMotion {
            band_hz: (6.0, 7.0),
            ..m
        };
        let e = band_limited_motion(&rec, &m2, 5.0).unwrap().eval(0.3);
        assert!(e[1][1].abs() < 0.02 * amp, "{e:?}");
    }

    #[test]
    fn phasor_samples_match_direct_evaluation() {
        let rec = builtin_recording("chfig7").unwrap();
        let m = RecordedMotion {
            start_s: 3.3,
            ..RecordedMotion::chfig7()
        };
        let motion = band_limited_motion(&rec, &m, 20.0).unwrap();
        let h = 0.001;
        let s = motion.samples(h, 20_001);
        for j in [0, 1, 255, 256, 257, 9_999, 20_000] {
            let e = motion.eval(j as f64 * h);
            for a in 0..2 {
                for d in 0..3 {
                    let scale = e[a][d].abs().max(1e-3);
                    assert!(
                        (s[j][a][d] - e[a][d]).abs() < 1e-9 * scale.max(1.0),
                        "{j} {a} {d}"
                    );
                }
            }
        }
    }

    #[test]
    fn builtin_recording_is_chfig7() {
        let rec = builtin_recording("chfig7").unwrap();
        assert_eq!(rec.channels.len(), 2);
        assert_eq!(rec.channels[0].len(), 6000);
        assert_eq!(rec.channels[0][0], -2.288818);
        assert_eq!(rec.channels[1][5999], 51.42212);
        assert!(builtin_recording("chfig9").is_none());
    }
}
