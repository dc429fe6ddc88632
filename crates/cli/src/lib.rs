//! The modules of the `casx` command line as a library: the subcommands, the terminal progress
//! bars, the Slurm submission of sharded solves and the study. The binary (`main.rs`) parses arguments and calls them; the Python package
//! runs the study through [`study::run`].
#![forbid(unsafe_code)]

pub mod cmd;
pub mod progress;
pub mod slurm;
pub mod study;
