//! casx-mdp: generic finite-horizon MDP machinery (grids, interpolation, solver, Q tables, QMDP).
//! It knows nothing about aircraft.
#![deny(unsafe_code)]

pub mod grid;
pub mod model;
