//! rangefit's integration tests, in one test binary (issue 11 item 7): one
//! module per subject, in the order of the data path, and the helpers they
//! share in `common`. One binary links the library once instead of 28 times.
//!
//! Run one subject with a filter: `cargo test --release --test it solve::`.
//! A new test goes into the module of its subject; a new subject gets a file
//! here and a `mod` line below. Tests of the `proj` feature sit behind
//! `#[cfg(feature = "proj")]` (run by .ci/proj.sh).

mod common;

// ingest
mod bad_inputs;
mod formats_atm88x;
mod formats_garpos;
mod formats_profiles;
mod formats_tracks;
mod ingest_formats;
mod ingest_robust;
// align
mod align;
mod align_parallel;
mod clock_offset;
mod stream;
// field-mistake checks
mod checks_false_alarms;
mod checks_inputs;
mod checks_missions;
mod checks_support;
mod drift;
// geodesy
mod attitude;
mod attitude_align;
mod geodesy;
#[cfg(feature = "proj")]
mod geodesy_proj;
#[cfg(feature = "proj")]
mod track_crs;
// solve, stats, model
mod honest_stats;
mod model;
mod monte_carlo;
mod solve;
mod solve_fit_only;
mod solve_warm;
mod sound_speed_prior;
mod stats;
// plot
mod plot;
mod plot_bins;
mod raytrace;
mod raytrace_solve;
// report
mod geojson;
// simulate
mod simulate;
mod simulate_plan;
// the whole pipeline and the command line
mod cmd_analyse;
mod cmd_compare;
mod cmd_config;
mod cmd_inspect;
mod cmd_model;
mod cmd_progress;
mod cmd_simulate;
mod multi_target;
mod properties;
mod readme;
mod repeat;
mod repeat_cli;
mod safety;
// the source itself
mod module_graph;
