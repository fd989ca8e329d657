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
//! [`time`] (below every stage) formats times and holds the GPS − UTC
//! leap-second table; [`config`] is the one typed, validated configuration
//! every stage's options are built from; [`warning`] the report's warnings
//! with their stable codes; [`repeat`] sets repeated surveys of one target
//! against each other; [`simulate`] writes missions with known truth in
//! the real formats (ingest's); [`queue`] shares independent jobs (the
//! checks, the figures) out between threads. The command line (clap, one file per
//! subcommand under `src/cmd/`) belongs to the binary: the library has no
//! CLI dependency.
#![warn(missing_docs)]

pub mod align;
pub mod analysis;
pub mod checks;
pub mod config;
pub mod error;
pub mod geodesy;
pub mod ingest;
pub mod model;
pub mod plot;
pub mod progress;
pub mod queue;
pub mod repeat;
pub mod report;
pub mod simulate;
pub mod solve;
pub mod stats;
pub mod targets;
pub mod time;
pub mod warning;

pub use error::{Error, Result};
pub use warning::{Warning, WarningCode};
