//! casx: design and evaluate MDP-based aircraft collision avoidance logics of the ACAS X family.
//!
//! This facade re-exports the library crates so that a downstream project (another ACAS variant,
//! a study script) can depend on one crate. See `ARCHITECTURE.md` for what each crate does.
#![forbid(unsafe_code)]

pub use casx_cluster as cluster;
pub use casx_dynamics as dynamics;
pub use casx_encounters as encounters;
pub use casx_logics as logics;
pub use casx_mdp as mdp;
pub use casx_metrics as metrics;
pub use casx_sim as sim;
pub use casx_stress as stress;
pub use casx_study as study;
pub use casx_sweep as sweep;
