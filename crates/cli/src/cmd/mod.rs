//! One module per subcommand: its arguments (`clap` derive) and its `run` function.

pub mod bench;
pub mod encounters;
pub mod flight;
pub mod logic;
pub mod merge;
pub mod pilot_response;
pub mod policy;
pub mod simulate;
pub mod solve;
pub mod solve_sharded;
pub mod stress;
pub mod study;
pub mod sweep;
pub mod table;
pub mod trace;
