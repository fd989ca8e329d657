//! Residual statistics: descriptive summaries, five normality tests and
//! the inference a report needs (confidence interval of σ, variance tests,
//! QQ plot positions and band, a plain-language verdict).
//!
//! Pure Rust on statrs' special functions; every number is validated against
//! scipy/numpy/statsmodels or R nortest's published formulas by
//! `tests/it/stats.rs` (reference values from `tests/ref_stats.py`).

pub mod assess;
mod assess_text;
pub mod descriptive;
pub(crate) mod dist;
pub mod inference;
pub mod normality;
pub mod serial;
pub mod weights;

pub use assess::{assess, AssessInput, Assessment};
pub use descriptive::{median, median_in_place, upper_median_in_place, Descriptive};
pub use inference::{
    band_ranks, brown_forsythe, compare_sigma, f_test_variances, qq_band, qq_band_at, qq_points,
    sigma_confidence_interval, verdict, Verdict,
};
pub use normality::{normality, Normality, StatsError, TestResult};
