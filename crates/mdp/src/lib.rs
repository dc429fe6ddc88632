//! casx-mdp: generic finite-horizon MDP machinery (grids, interpolation, solver, Q tables, QMDP).
//! It knows nothing about aircraft.
//!
//! - [`grid`]: rectilinear grids, multilinear interpolation (GridInterpolations.jl semantics).
//! - [`model`]: the layered-MDP traits a logic implements.
//! - [`solver`]: backward induction over tau layers into a [`table::QTable`].
//! - [`sharded`]: the memory-bounded solve, one step and one shard per worker, over a work
//!   directory (bitwise the same table as [`solver`]), optionally with an on-disk rows cache
//!   (`rows_cache`) that spares its later steps the row build.
//! - [`table`]: the Q-table file format (memory-mapped), `.npy` export.
//! - [`policy`]: QMDP over a table, with action masks.
//! - [`export`]: the successor structure and rewards as `.npy` CSR arrays (outside comparisons).
//! - [`memory`]: the memory available and this process's peak, from `/proc`.
//! - [`mod@bench`]: the throughput measurements behind `casx bench`.
//!
//! `unsafe` is denied crate-wide; the one exception is the memory map in `table::mapped`, which
//! documents why it is sound.
#![deny(unsafe_code)]

pub mod atomic;
pub mod bench;
pub mod error;
pub mod export;
pub mod grid;
pub mod memory;
pub mod model;
pub mod policy;
pub(crate) mod rows_cache;

pub use error::MdpError;
pub use grid::{Axis, Interpolants, RectilinearGrid};
pub mod sharded;
pub mod solver;
pub mod table;

pub use policy::{ActionMask, QmdpPolicy, best_action};
pub use solver::{Solution, SolveObserver, SolveOptions, estimate_memory, solve};
pub use table::QTable;
