//! # tremor
//!
//! Tremor and reference signals for wrist-exoskeleton studies: seeded sums of harmonics (the
//! authors' tremor and reference generators, Parkinsonian 3-6 Hz and essential 4-12 Hz
//! presets), band-limited noise, recorded tremor (CSV, feature `std`), and spectral metrics
//! (Welch PSD, band power, reduction; feature `std`), and real-time tremor estimators (BMFLC,
//! WFLC, Kalman-filter BMFLC; [`estimator`]). Signals are two-axis `[RUD, FE]`: torques in N m,
//! angles in rad; the estimators work on one channel.
//!
//! Without the `std` feature the crate is `#![no_std]` + `alloc` (synthesis only).

#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

pub mod estimator;
pub mod harmonics;
pub mod noise;
#[cfg(feature = "std")]
pub mod recording;
pub mod signal;
#[cfg(feature = "std")]
pub mod spectral;

pub use estimator::{
    Bmflc, BmflcSettings, EstimatorError, KalmanBmflc, KalmanSettings, TremorEstimator, Wflc,
    WflcSettings,
};
pub use harmonics::{Harmonic, HarmonicSum, TremorPreset};
pub use noise::band_limited;
pub use signal::{Scaled, Signal, Zero};
