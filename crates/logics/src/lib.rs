//! casx-logics: the speed, horizontal and vertical collision avoidance logics of the study as
//! layered MDPs on `casx-mdp`, their TOML configurations and built-in presets, and the online
//! queries the simulator makes.
//!
//! - [`config`]: the configuration schemas ([`LogicConfig`]), validation, canonical form and hash.
//! - [`presets`]: built-in configurations (`hcas-v6`, `vcas-dasc`, `speed`, ...).
//! - [`speed`], [`horizontal`], [`vertical`]: the MDPs ([`SpeedMdp`], [`HorizontalMdp`],
//!   [`VerticalMdp`]); [`LogicMdp`] is any of them.
//! - [`sharded`]: the memory-bounded sharded solve of a logic (workers, assembly, plan).
//! - [`online`]: load a solved table as a logic and query advisories over a belief.
//! - [`policy`]: one state at a time, as `casx policy` and the Python package query a table.
//! - [`states_csv`]: `casx policy`'s states CSV, read into checked queries and answered.
#![forbid(unsafe_code)]

pub mod bench;
pub mod config;
pub mod cuts;
pub mod error;
pub mod horizontal;
pub mod online;
pub mod policy;
pub mod presets;
pub mod sharded;
pub mod speed;
pub mod states_csv;
pub mod vertical;
mod xu;

pub use config::{LogicConfig, LogicKind, OnlineConfig, Response, Sense};
pub use error::{LogicsError, Result};
pub use horizontal::HorizontalMdp;
pub use online::{Advisory, AdvisoryCommand, BeliefBounds, Dimension, OnlineLogic, RelativeState};
pub use policy::{PolicyQuery, policy_columns};
pub use speed::SpeedMdp;
pub use states_csv::{InvalidRow, StatesFile};
pub use vertical::VerticalMdp;
pub use xu::straight_line_cpa;

use casx_mdp::grid::RectilinearGrid;
use casx_mdp::model::{ActionSpace, Reward, StateSpace, SuccessorSample, Transition};

/// The MDP of any logic kind (dispatches to the concrete MDP).
#[derive(Debug, Clone)]
pub enum LogicMdp {
    /// A speed logic.
    Speed(SpeedMdp),
    /// A horizontal logic.
    Horizontal(HorizontalMdp),
    /// A vertical logic.
    Vertical(VerticalMdp),
}

impl LogicMdp {
    /// Build the MDP of a configuration.
    pub fn new(config: &LogicConfig) -> Result<Self> {
        Ok(match config {
            LogicConfig::Speed(c) => LogicMdp::Speed(SpeedMdp::new(c.clone())?),
            LogicConfig::Horizontal(c) => LogicMdp::Horizontal(HorizontalMdp::new(c.clone())?),
            LogicConfig::Vertical(c) => LogicMdp::Vertical(VerticalMdp::new(c.clone())?),
        })
    }
}

impl StateSpace for LogicMdp {
    fn state_grid(&self) -> &RectilinearGrid {
        match self {
            LogicMdp::Speed(m) => m.state_grid(),
            LogicMdp::Horizontal(m) => m.state_grid(),
            LogicMdp::Vertical(m) => m.state_grid(),
        }
    }
}

impl ActionSpace for LogicMdp {
    fn action_names(&self) -> &[String] {
        match self {
            LogicMdp::Speed(m) => m.action_names(),
            LogicMdp::Horizontal(m) => m.action_names(),
            LogicMdp::Vertical(m) => m.action_names(),
        }
    }
}

impl Transition for LogicMdp {
    fn successors(&self, state: &[f64], action: usize, out: &mut Vec<SuccessorSample>) {
        match self {
            LogicMdp::Speed(m) => m.successors(state, action, out),
            LogicMdp::Horizontal(m) => m.successors(state, action, out),
            LogicMdp::Vertical(m) => m.successors(state, action, out),
        }
    }

    fn action_changes_only_discrete_axes(&self) -> bool {
        match self {
            LogicMdp::Speed(m) => m.action_changes_only_discrete_axes(),
            LogicMdp::Horizontal(m) => m.action_changes_only_discrete_axes(),
            LogicMdp::Vertical(m) => m.action_changes_only_discrete_axes(),
        }
    }
}

impl Reward for LogicMdp {
    fn reward_constant_from_layer(&self) -> Option<usize> {
        match self {
            LogicMdp::Speed(m) => m.reward_constant_from_layer(),
            LogicMdp::Horizontal(m) => m.reward_constant_from_layer(),
            LogicMdp::Vertical(m) => m.reward_constant_from_layer(),
        }
    }

    fn reward(&self, state: &[f64], action: usize, tau_index: usize) -> f64 {
        match self {
            LogicMdp::Speed(m) => m.reward(state, action, tau_index),
            LogicMdp::Horizontal(m) => m.reward(state, action, tau_index),
            LogicMdp::Vertical(m) => m.reward(state, action, tau_index),
        }
    }
}

/// The state grid of a configuration, without building its MDP (the reward caches of the
/// speed and horizontal MDPs take time proportional to the grid: a tenth of a second for a
/// 3 GB table, which [`OnlineLogic::from_table`] does not need).
pub fn state_grid(config: &LogicConfig) -> Result<RectilinearGrid> {
    let v = config::Validator {
        source_name: config.name().to_string(),
    };
    match config {
        LogicConfig::Speed(c) => horizontal::horizontal_grid(c.grid.resolve(&v)?, c.actions.len()),
        LogicConfig::Horizontal(c) => {
            horizontal::horizontal_grid(c.grid.resolve(&v)?, c.previous_advisory_values())
        }
        LogicConfig::Vertical(c) => vertical::vertical_grid(c, &v),
    }
}

/// The solver options a configuration asks for (tau values, warm start, discount), with the
/// given memory limit.
pub fn solve_options(
    config: &LogicConfig,
    max_memory_bytes: u64,
) -> casx_mdp::solver::SolveOptions {
    let solve = config.solve();
    let mut options = casx_mdp::solver::SolveOptions::new(solve.tau_values());
    options.warm_start_iterations = solve.warm_start_iterations;
    options.discount = solve.discount;
    options.max_memory_bytes = max_memory_bytes;
    options
}

/// Build the MDP of `config`, solve it, and stamp the table with the configuration's hash and
/// metadata (so the table knows its logic and dimension).
pub fn solve<O: casx_mdp::solver::SolveObserver>(
    config: &LogicConfig,
    max_memory_bytes: u64,
    observer: &mut O,
) -> Result<casx_mdp::solver::Solution> {
    let mdp = LogicMdp::new(config)?;
    let options = solve_options(config, max_memory_bytes);
    let mut solution =
        casx_mdp::solver::solve(&mdp, &options, observer).map_err(|e| LogicsError::Mdp {
            context: format!("solving logic `{}`", config.name()),
            message: e.to_string(),
        })?;
    solution
        .table
        .set_logic(config.config_hash(), config.table_metadata());
    Ok(solution)
}

/// `casx solve`'s report of the in-memory solve `solution` of `config` written to `out`: its
/// sizes, wall time `wall_s` (as the caller measured it), speed, threads and this process's
/// peak memory.
pub fn solved_text(
    config: &LogicConfig,
    solution: &casx_mdp::solver::Solution,
    wall_s: f64,
    out: &std::path::Path,
) -> String {
    let solve = config.solve();
    format!(
        "solved {}: {} states x {} actions x {} layers (+{} warm-up), {:.2} s wall, {:.3e} successor-corner updates/s, {} threads, peak memory {} -> {}",
        config.name(),
        solution.table.n_states(),
        solution.table.n_actions(),
        solve.tau_layers,
        solve.warm_start_iterations,
        wall_s,
        solution.stats.updates_per_second,
        solution.stats.threads,
        casx_mdp::memory::peak_resident_text(),
        out.display()
    )
}

/// The memory estimate of solving `config` (without solving).
pub fn estimate_memory(config: &LogicConfig) -> Result<casx_mdp::solver::MemoryEstimate> {
    let mdp = LogicMdp::new(config)?;
    let options = solve_options(config, u64::MAX);
    casx_mdp::solver::estimate_memory(&mdp, &options).map_err(|e| LogicsError::Mdp {
        context: format!("estimating the memory of logic `{}`", config.name()),
        message: e.to_string(),
    })
}
