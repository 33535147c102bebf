//! Recorded tremor: CSV files of sampled channels (the format of the shared gyroscope
//! recordings: no header, one channel per column, optionally a first time column \[s\]).

use crate::signal::Signal;
use std::fmt;
use std::path::Path;

/// A recording could not be read.
#[derive(Debug, Clone, PartialEq)]
pub enum RecordingError {
    /// The file could not be opened or read.
    Io(String),
    /// A line or value is malformed (file, line, what).
    Parse(String),
    /// An argument is out of range.
    Invalid(String),
}

impl fmt::Display for RecordingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecordingError::Io(s) | RecordingError::Parse(s) | RecordingError::Invalid(s) => {
                f.write_str(s)
            }
        }
    }
}

impl std::error::Error for RecordingError {}

/// Uniformly sampled channels.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Sampling rate \[Hz\].
    pub rate_hz: f64,
    /// Channels, each a column of the file (time column excluded).
    pub channels: Vec<Vec<f64>>,
}

impl Recording {
    /// Reads a CSV recording; `has_time` drops the first column; `rate_hz` is the sampling rate.
    pub fn from_csv(path: &Path, has_time: bool, rate_hz: f64) -> Result<Self, RecordingError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| RecordingError::Io(format!("{}: {e}", path.display())))?;
        Self::parse_csv(&text, &path.display().to_string(), has_time, rate_hz)
    }

    /// Parses CSV text of a recording (`name` labels errors); see [`Recording::from_csv`].
    pub fn parse_csv(
        text: &str,
        name: &str,
        has_time: bool,
        rate_hz: f64,
    ) -> Result<Self, RecordingError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(RecordingError::Invalid(format!(
                "sampling rate {rate_hz} Hz must be > 0"
            )));
        }
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let mut channels: Vec<Vec<f64>> = Vec::new();
        for (line, rec) in reader.records().enumerate() {
            let rec =
                rec.map_err(|e| RecordingError::Parse(format!("{name}: line {}: {e}", line + 1)))?;
            let values: Vec<&str> = rec.iter().skip(usize::from(has_time)).collect();
            if channels.is_empty() {
                channels = vec![Vec::new(); values.len()];
            }
            if values.len() != channels.len() || values.is_empty() {
                return Err(RecordingError::Parse(format!(
                    "{name}: line {}: {} channels, expected {}",
                    line + 1,
                    values.len(),
                    channels.len()
                )));
            }
            for (c, v) in values.iter().enumerate() {
                let x: f64 = v.parse().map_err(|_| {
                    RecordingError::Parse(format!(
                        "{name}: line {}: `{v}` is not a number",
                        line + 1
                    ))
                })?;
                if !x.is_finite() {
                    return Err(RecordingError::Parse(format!(
                        "{name}: line {}: non-finite value",
                        line + 1
                    )));
                }
                channels[c].push(x);
            }
        }
        if channels.is_empty() || channels[0].len() < 2 {
            return Err(RecordingError::Parse(format!(
                "{name}: fewer than two samples"
            )));
        }
        Ok(Self { rate_hz, channels })
    }

    /// Duration \[s\].
    pub fn duration(&self) -> f64 {
        (self.channels[0].len() - 1) as f64 / self.rate_hz
    }

    /// Channel `c` at time `t` \[s\] by linear interpolation, held at the ends.
    pub fn sample(&self, c: usize, t: f64) -> f64 {
        let x = &self.channels[c];
        let pos = (t * self.rate_hz).clamp(0.0, (x.len() - 1) as f64);
        let i = (pos.floor() as usize).min(x.len() - 2);
        let f = pos - i as f64;
        x[i] * (1.0 - f) + x[i + 1] * f
    }

    /// Two channels as a two-axis [`Signal`] (`None` for an axis: zero), with a gain per axis
    /// (e.g. deg/s to rad/s, or a scaling to torque).
    pub fn signal(
        &self,
        axes: [Option<usize>; 2],
        gain: [f64; 2],
    ) -> Result<RecordedSignal, RecordingError> {
        for c in axes.iter().flatten() {
            if *c >= self.channels.len() {
                return Err(RecordingError::Invalid(format!(
                    "channel {c} out of range ({} channels)",
                    self.channels.len()
                )));
            }
        }
        Ok(RecordedSignal {
            recording: self.clone(),
            axes,
            gain,
        })
    }
}

/// Two channels of a [`Recording`] seen as a [`Signal`] (owns a copy of the recording).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedSignal {
    recording: Recording,
    axes: [Option<usize>; 2],
    gain: [f64; 2],
}

impl Signal for RecordedSignal {
    fn value(&self, t: f64) -> [f64; 2] {
        let mut v = [0.0; 2];
        for a in 0..2 {
            if let Some(c) = self.axes[a] {
                v[a] = self.gain[a] * self.recording.sample(c, t);
            }
        }
        v
    }
}
