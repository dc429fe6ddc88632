//! The modules of the `casx` command line as a library: the subcommands, the terminal progress
//! bars and the cluster workers' command lines (`casx_study` is the study itself, `casx_cluster`
//! its and the sharded solve's cluster execution).
#![forbid(unsafe_code)]

pub mod cmd;
pub mod output;
pub mod progress;
pub mod worker;
