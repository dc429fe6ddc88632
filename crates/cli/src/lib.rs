//! The modules of the `casx` command line as a library: the subcommands, the terminal progress
//! bars and the Slurm submission of sharded solves and of the study (`casx_study` is the study
//! itself).
#![forbid(unsafe_code)]

pub mod cmd;
pub mod output;
pub mod progress;
pub mod slurm;
pub mod study_slurm;
