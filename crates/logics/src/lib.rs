//! casx logics crate.
#![forbid(unsafe_code)]
