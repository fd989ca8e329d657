//! rangefit: range-only localisation of a seafloor target from a Wave
//! Glider's acoustic ranges, with the range-error model of Masmitja et al.,
//! "Range-Only Underwater Target Localization: Error Characterization".
//!
//! The modules follow the data's path, each handing a plain type to the next:
//!
//! | stage | module | hands on |
//! |---|---|---|
//! | read files | [`ingest`] | [`ingest::ModemLog`], [`ingest::Track`] |
//! | place the transducer | [`align`] | [`align::PingTable`] |
//! | coordinates | [`geodesy`] | [`geodesy::LocalFrame`] |
//! | find the target | [`solve`] | [`solve::Solution`] |
//! | residual statistics | [`stats`] | [`stats::Descriptive`], normality tests |
//! | predicted sigma | [`model`] | [`model::Budget`] |
//! | figures | [`plot`] | PNG and SVG files |
//! | the report folder | [`report`] | `result.json`, `residuals.csv`, `report.md` |
//!
//! [`simulate`] writes missions with known truth in the real formats, and
//! [`cmd`] holds one file per subcommand.
#![warn(missing_docs)]

pub mod align;
pub mod analysis;
pub mod checks;
pub mod cmd;
pub mod error;
pub mod geodesy;
pub mod ingest;
pub mod model;
pub mod plot;
pub mod report;
pub mod simulate;
pub mod solve;
pub mod stats;

pub use error::{Error, Result};
