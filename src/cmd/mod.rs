//! (stage under construction)

pub mod model;
