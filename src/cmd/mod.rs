//! One file per subcommand, each with its own usage text and a `run`.

pub mod analyse;
pub mod compare;
pub mod inspect;
pub mod model;
pub mod progress;
pub mod simulate;
pub mod targets;
