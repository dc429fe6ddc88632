//! casx sim crate.
#![forbid(unsafe_code)]
