//! Estimating a constant clock offset between the modem (or its logger) and
//! GPS time, which docs/FORMATS.md §1 asks the tool to be able to do.
//!
//! A clock error δ places every ping's transducer where the glider was δ
//! seconds earlier or later. The offset is estimated jointly with the target
//! position by Gauss-Newton on the same weighted residuals the solver
//! minimises: the residuals' sensitivity to δ is taken by central
//! differences of re-aligned pings over ±[`STEP_S`], long enough that the
//! glider's motion, not the fix-to-fix GPS noise, sets it.
//!
//! The sigma of δ comes from the joint normal matrix (position and δ), so
//! when the track cannot tell a time shift from a move of the target it is
//! large: a glider at constant speed on a circle looks the same shifted in
//! time, and the shift is absorbed by turning the target about the circle's
//! centre. Such an estimate is reported and not applied.

use serde::Serialize;

/// Half-width of the central difference in time, s.
pub const STEP_S: f64 = 5.0;

/// Largest offset the estimator will apply, s: beyond it the log's date or
/// time base is more likely wrong than its clock.
pub const MAX_OFFSET_S: f64 = 60.0;

/// Largest sigma at which an estimate is applied, s.
pub const MAX_SIGMA_S: f64 = 1.0;

/// Largest correlation of the offset with a position coordinate at which an
/// estimate is applied: above it the offset is mostly a move of the target
/// in disguise, and GPS noise, not the glider's motion, decides its value.
pub const MAX_CORRELATION: f64 = 0.95;

/// The estimated clock offset.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ClockEstimate {
    /// Seconds to add to the log's times on top of the given offset, s.
    pub offset_s: f64,
    /// One-sigma of the estimate, s (from the joint normal matrix, scaled by
    /// the variance factor).
    pub sigma_s: f64,
    /// Largest correlation of the offset with a position coordinate.
    pub max_correlation: f64,
    /// Whether the estimate was applied (observable and within bounds).
    pub applied: bool,
    /// Gauss-Newton iterations.
    pub iterations: usize,
}

impl ClockEstimate {
    /// Whether the estimate is good enough to apply.
    pub fn observable(&self) -> bool {
        self.sigma_s.is_finite()
            && self.sigma_s <= MAX_SIGMA_S
            && self.max_correlation <= MAX_CORRELATION
            && self.offset_s.abs() <= MAX_OFFSET_S
    }
}
