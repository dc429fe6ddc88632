//! casx metrics crate.
#![forbid(unsafe_code)]
