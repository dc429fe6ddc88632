//! casx encounters crate.
#![forbid(unsafe_code)]
