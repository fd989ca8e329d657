//! [`OptF64`]: an optional `f64` in the 8 bytes of an `f64`.
//!
//! A [`super::Fix`] has four optional values (height, heading, pitch,
//! roll). As `Option<f64>` each takes 16 bytes, so a fix took 96; with
//! these it takes 64. The streamed read of a month of 1 Hz fixes keeps about
//! a million of them (those bracketing the pings, and the clock probe's
//! ±2 s), 107 MB as `Option<f64>`, which was the largest single share of
//! the run's peak memory (issue 15, BENCHMARKS.md). The receive statistics
//! of every ping ([`super::RxStats`]) use it too.

use serde::{Serialize, Serializer};

/// An optional `f64` stored as the value itself, NaN standing for none.
///
/// Lossless wherever a value is never NaN, which holds for a fix's fields:
/// the track parsers count a NaN or infinite field as a malformed row. A
/// NaN given to [`OptF64::from`] is none.
///
/// ```
/// use rangefit::ingest::OptF64;
/// let h = OptF64::from(Some(12.5));
/// assert_eq!(h.get(), Some(12.5));
/// assert_eq!(OptF64::NONE.get(), None);
/// assert_eq!(OptF64::from(Some(f64::NAN)), OptF64::NONE);
/// assert_eq!(std::mem::size_of::<OptF64>(), 8);
/// ```
#[derive(Clone, Copy)]
pub struct OptF64(f64);

impl OptF64 {
    /// No value.
    pub const NONE: OptF64 = OptF64(f64::NAN);

    /// The value, if there is one.
    #[inline]
    pub fn get(self) -> Option<f64> {
        (!self.0.is_nan()).then_some(self.0)
    }

    /// Whether there is no value (for `serde(skip_serializing_if)`).
    #[inline]
    pub fn is_none(&self) -> bool {
        self.0.is_nan()
    }

    /// Whether there is a value.
    #[inline]
    pub fn is_some(&self) -> bool {
        !self.0.is_nan()
    }

    /// This value, or `other`'s when there is none (`Option::or`).
    #[inline]
    pub fn or(self, other: OptF64) -> OptF64 {
        if self.is_some() {
            self
        } else {
            other
        }
    }
}

impl From<Option<f64>> for OptF64 {
    #[inline]
    fn from(v: Option<f64>) -> Self {
        v.map_or(OptF64::NONE, OptF64)
    }
}

impl From<OptF64> for Option<f64> {
    #[inline]
    fn from(v: OptF64) -> Self {
        v.get()
    }
}

impl Default for OptF64 {
    fn default() -> Self {
        OptF64::NONE
    }
}

/// Equal as the `Option<f64>` they stand for: two nones are equal.
impl PartialEq for OptF64 {
    fn eq(&self, other: &Self) -> bool {
        self.get() == other.get()
    }
}

impl std::fmt::Debug for OptF64 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.get().fmt(f)
    }
}

/// Serialised as the `Option<f64>` it stands for (none is `null`).
impl Serialize for OptF64 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.get().serialize(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_every_finite_value_and_none() {
        for v in [
            0.0,
            -0.0,
            1.5,
            -273.15,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            1e-310,
        ] {
            let o = OptF64::from(Some(v));
            assert_eq!(o.get().map(f64::to_bits), Some(v.to_bits()));
            assert!(o.is_some() && !o.is_none());
        }
        assert_eq!(OptF64::from(None).get(), None);
        assert!(OptF64::default().is_none());
        // Infinities are values, not none.
        assert_eq!(OptF64::from(Some(f64::INFINITY)).get(), Some(f64::INFINITY));
    }

    #[test]
    fn serialises_and_compares_as_an_option() {
        let a = serde_json::to_string(&OptF64::from(Some(2.25))).unwrap();
        let b = serde_json::to_string(&Some(2.25f64)).unwrap();
        assert_eq!(a, b);
        assert_eq!(serde_json::to_string(&OptF64::NONE).unwrap(), "null");
        assert_eq!(OptF64::NONE, OptF64::from(None));
        assert_ne!(OptF64::NONE, OptF64::from(Some(0.0)));
        assert_eq!(format!("{:?}", OptF64::from(Some(1.0))), "Some(1.0)");
    }
}
