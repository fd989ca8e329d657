//! Warnings for the report: a stable machine-readable code and the
//! sentence a user reads.
//!
//! Programs reading `result.json` match on `warnings[].code` (a snake_case
//! string that never changes meaning once released), people read
//! `warnings[].message`. To add a warning: add a variant to [`WarningCode`]
//! (its snake_case name is the code; document when it fires), then push
//! `Warning::new(WarningCode::YourVariant, format!(...))` where it arises.
//! Never rename or reuse a code; retire one by leaving it unused.

use serde::{Deserialize, Serialize};
use std::fmt;

/// What a warning is about; serialised as its snake_case name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum WarningCode {
    /// An aligned ping table was given with a track, which is not read.
    TrackNotNeeded,
    /// No sound speed given: the modem's own setting, recovered from its
    /// printed ranges, is used.
    SoundSpeedFromModem,
    /// No sound speed given or recoverable: 1500 m/s is used.
    SoundSpeedDefault,
    /// The modem's logged statistics (MPD, SNR, SPD) do not predict the
    /// residuals, so the pings are weighted by range only.
    LoggedStatsNotPredictive,
    /// The clock offset estimate is not observable from the track and was
    /// not applied.
    ClockOffsetUnobservable,
    /// So many input lines were skipped that result.json lists only the
    /// first of each reason (all are in the report's skipped.csv).
    SkippedListCut,
    /// The aligned-table error model (GNSS-A convention) leaves terms out:
    /// the message names them.
    TableErrorModelPartial,
    /// Sub-solutions (halves, thirds) disagree beyond their covariances: the target moved, or the uncertainty is too small.
    TargetMoved,
    /// A target drifting at a constant horizontal velocity fits significantly better than a still one (F test): the message gives the velocity.
    TargetDrifting,
    /// A log and track were analysed with a lever arm of 0,0,0: probably left out.
    LeverArmZero,
    /// The lever arm's down component is negative (transducer above the antenna): probably a sign slip.
    LeverArmDownNegative,
    /// A lever arm with a component's sign flipped fits the ranges significantly better.
    LeverArmFlipFitsBetter,
    /// The residuals follow the heading relative to the bearing to the target: the signature of a horizontal lever-arm error.
    LeverArmHeadingSignature,
    /// A time shift between log and track explains the misfit; the message names it.
    ClockOffset,
    /// The track's headings all lie within ±2π: radians read as degrees.
    HeadingInRadians,
    /// The track's latitude and longitude columns look swapped.
    LatLonSwapped,
    /// Heading and course over ground differ by a constant offset beyond a glider's crab angle.
    CompassOffset,
    /// The headings do not follow the course over ground at all.
    HeadingUnrelatedToCourse,
    /// The vehicle's speed over ground is beyond what a glider does.
    TrackSpeedImplausible,
    /// Exact duplicate rows of a ping table were dropped into their own ledger bucket.
    DuplicateRows,
    /// An `@TAT` line of the log could not be read (its value or its
    /// time-stamp) and no `--tat-ms` was given: the turn-around time used
    /// (0 ms when no other `@TAT` line gives one) may not be the log's.
    TatUnreadable,
    /// A warning of the align stage (track, timing, lever arm, target
    /// selection), until that stage gives each its own code.
    Alignment,
    /// A warning of the solve stage (rejection, covariance, scatter against
    /// the model), until that stage gives each its own code.
    Solve,
}

impl WarningCode {
    /// The stable code as written in `result.json`.
    pub fn as_str(self) -> &'static str {
        match self {
            WarningCode::TrackNotNeeded => "track_not_needed",
            WarningCode::SoundSpeedFromModem => "sound_speed_from_modem",
            WarningCode::SoundSpeedDefault => "sound_speed_default",
            WarningCode::LoggedStatsNotPredictive => "logged_stats_not_predictive",
            WarningCode::ClockOffsetUnobservable => "clock_offset_unobservable",
            WarningCode::SkippedListCut => "skipped_list_cut",
            WarningCode::TableErrorModelPartial => "table_error_model_partial",
            WarningCode::TargetMoved => "target_moved",
            WarningCode::TargetDrifting => "target_drifting",
            WarningCode::LeverArmZero => "lever_arm_zero",
            WarningCode::LeverArmDownNegative => "lever_arm_down_negative",
            WarningCode::LeverArmFlipFitsBetter => "lever_arm_flip_fits_better",
            WarningCode::LeverArmHeadingSignature => "lever_arm_heading_signature",
            WarningCode::ClockOffset => "clock_offset",
            WarningCode::HeadingInRadians => "heading_in_radians",
            WarningCode::LatLonSwapped => "lat_lon_swapped",
            WarningCode::CompassOffset => "compass_offset",
            WarningCode::HeadingUnrelatedToCourse => "heading_unrelated_to_course",
            WarningCode::TrackSpeedImplausible => "track_speed_implausible",
            WarningCode::DuplicateRows => "duplicate_rows",
            WarningCode::TatUnreadable => "tat_unreadable",
            WarningCode::Alignment => "alignment",
            WarningCode::Solve => "solve",
        }
    }
}

impl WarningCode {
    /// The code of a field-mistake check's finding (`crate::checks`); a
    /// code this enum does not know yet falls back to the stage's own.
    pub fn from_check(code: &str) -> WarningCode {
        WarningCode::parse(code).unwrap_or(WarningCode::Solve)
    }

    /// The variant whose stable code is `code`.
    pub fn parse(code: &str) -> Option<WarningCode> {
        serde_json::from_value(serde_json::Value::String(code.to_string())).ok()
    }
}

impl fmt::Display for WarningCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One warning: `{"code": "...", "message": "..."}` in `result.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Warning {
    /// The stable code.
    pub code: WarningCode,
    /// What happened and what to do, for a person.
    pub message: String,
}

impl Warning {
    /// A warning with its code and message.
    pub fn new(code: WarningCode, message: impl Into<String>) -> Self {
        Warning {
            code,
            message: message.into(),
        }
    }

    /// Wraps a stage's plain-text warnings under one code.
    /// A message that opens with a known code in brackets (`[duplicate_rows] …`)
    /// keeps that code, without the brackets.
    pub fn all(code: WarningCode, messages: &[String]) -> impl Iterator<Item = Warning> + '_ {
        messages.iter().map(move |m| {
            let tagged = m
                .strip_prefix('[')
                .and_then(|r| r.split_once("] "))
                .and_then(|(c, rest)| WarningCode::parse(c).map(|c| (c, rest)));
            match tagged {
                Some((c, rest)) => Warning::new(c, rest),
                None => Warning::new(code, m.clone()),
            }
        })
    }
}

/// The message alone: what the report and the terminal print.
impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_serialise_as_their_stable_names() {
        for c in [
            WarningCode::TrackNotNeeded,
            WarningCode::SoundSpeedFromModem,
            WarningCode::SoundSpeedDefault,
            WarningCode::LoggedStatsNotPredictive,
            WarningCode::ClockOffsetUnobservable,
            WarningCode::SkippedListCut,
            WarningCode::TableErrorModelPartial,
            WarningCode::TargetMoved,
            WarningCode::TargetDrifting,
            WarningCode::LeverArmZero,
            WarningCode::LeverArmDownNegative,
            WarningCode::LeverArmFlipFitsBetter,
            WarningCode::LeverArmHeadingSignature,
            WarningCode::ClockOffset,
            WarningCode::HeadingInRadians,
            WarningCode::LatLonSwapped,
            WarningCode::CompassOffset,
            WarningCode::HeadingUnrelatedToCourse,
            WarningCode::TrackSpeedImplausible,
            WarningCode::DuplicateRows,
            WarningCode::TatUnreadable,
            WarningCode::Alignment,
            WarningCode::Solve,
        ] {
            let w = Warning::new(c, "m");
            let v = serde_json::to_value(&w).unwrap();
            assert_eq!(v["code"], c.as_str());
            assert_eq!(serde_json::from_value::<Warning>(v).unwrap(), w);
        }
    }
}
