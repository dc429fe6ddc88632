//! casx-sim: closed-loop Monte Carlo simulation of encounters with collision avoidance logics in
//! the loop (FORMULATION sections 6, 8, 10 and 11).
//!
//! - [`surveillance`] and [`tracker`]: ADS-B-like measurements by NACp and a Kalman tracker per
//!   axis whose posterior draws are the QMDP belief samples;
//! - [`relative`]: the relative state the logics see;
//! - [`logic`]: what the simulator needs from a logic ([`AdvisoryLogic`]), logic sets, and
//!   coordination masks;
//! - [`closed_loop`]: one encounter flown with the logics, the pilot model and the nominal
//!   reference flight; [`separation`]: NMAC and closest approach within each step;
//!   [`altimetry`]: Laplace altimetry error and the exact P(NMAC);
//! - [`stepping`]: one encounter driven a second at a time by a [`Disturbance`] per second
//!   (the interface of adaptive stress testing); [`disturbance`]: those disturbances and their
//!   likelihoods; [`agent`]: the same flight with an external agent answering for one of the
//!   ownship's logics (the Python package's Gymnasium environment); [`replay`]: an encounter
//!   flown with the disturbance sequence its set file carries (a failure found by `casx stress`);
//! - [`runner`]: parallel runs over a set, sharding; [`outcome`]: the per-encounter CSV record
//!   and the summary.
#![forbid(unsafe_code)]

pub mod agent;
pub mod altimetry;
pub mod bench;
pub mod closed_loop;
pub mod disturbance;
pub mod error;
pub mod logic;
pub mod outcome;
pub mod relative;
pub mod replay;
pub mod rng;
pub mod rule;
pub mod runner;
pub mod separation;
pub mod stepping;
pub mod surveillance;
pub mod tables;
pub mod tracker;

pub use agent::{AgentLogic, AgentStep, AgentStepper, Decision};
pub use closed_loop::{
    AlertStats, AltimetryMode, EncounterRun, Equipage, SimConfig, TraceStep, simulate_encounter,
    simulate_encounter_traced,
};
pub use disturbance::{Disturbance, DisturbanceModel, StepDisturbance};
pub use error::SimError;
pub use logic::{
    AdvisoryInfo, AdvisoryLogic, Dimension, LogicSelection, LogicSet, Maneuver, Sense,
};
pub use outcome::{
    CSV_HEADER, CSV_HEADER_WITHOUT_BEHAVIOUR, DimensionBehaviour, EncounterRecord, RecordWriter,
    Summary, SummaryAccumulator, read_records,
};
pub use relative::RelativeState;
pub use replay::{simulate_batch_carried, simulate_carried, simulate_carried_traced};
pub use runner::{NoObserver, RunObserver, Shard, simulate_batch, simulate_stream};
pub use stepping::{EncounterStepper, StepOutcome};
pub use tables::{TableLogic, load_tables};
