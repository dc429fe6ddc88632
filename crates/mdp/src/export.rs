//! Export of an MDP's successor structure and rewards as NumPy `.npy` files, so that the solver
//! can be compared with an outside implementation of the same backward induction
//! (`scripts/bench_numpy_solve.py`).
//!
//! # Files (in one directory)
//! ```text
//! mdp.txt                  key = value: n_states, n_actions, n_tau, warm_start_iterations,
//!                          discount, reward_layers, entries (per action, space-separated)
//! indptr-A.npy             action A's CSR row pointers (i64, n_states + 1)
//! indices-A.npy            action A's successor corners (u32), sorted within each row
//! data-A.npy               action A's weights (f32), in the solver's accumulation order
//! rewards.npy              f64, shape (reward_layers, n_states, n_actions)
//! ```
//! Row `s` of action `A` is the solver's row of `(s, A)` exactly (shared rows are expanded with
//! the action's offset), so `Q_t = R_min(t, reward_layers - 1) + discount * (W_A @ U_{t-1})`,
//! summed in entry order in f64, reproduces the solver's table bitwise. Layer `t` of the solve
//! uses reward layer `min(t, reward_layers - 1)`: the layers up to the one from which the MDP
//! declares its rewards constant, or every layer when it declares nothing.

use std::fmt::Write as _;
use std::path::Path;

use rayon::prelude::*;

use crate::error::MdpError;
use crate::grid::GridWalker;
use crate::model::LayeredMdp;
use crate::solver::{Chunk, RewardCache, SolveOptions, build_chunk, check_mdp};
use crate::table::npy::write_array;

/// What [`export_structure`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportSummary {
    /// States per layer.
    pub n_states: usize,
    /// Actions.
    pub n_actions: usize,
    /// Successor entries per action.
    pub entries: Vec<u64>,
    /// Reward layers written.
    pub reward_layers: usize,
    /// Bytes written.
    pub bytes: u64,
}

/// Write the successor structure of `mdp` as per-action CSR arrays and its rewards into `dir`
/// (created if missing; see the module docs). Builds the structure as [`crate::solve`] does, in
/// the current rayon pool.
pub fn export_structure<M: LayeredMdp>(
    mdp: &M,
    options: &SolveOptions,
    dir: &Path,
) -> Result<ExportSummary, MdpError> {
    options.validate()?;
    check_mdp(mdp)?;
    std::fs::create_dir_all(dir).map_err(|error| MdpError::Io {
        path: dir.to_path_buf(),
        error,
    })?;
    let grid = mdp.state_grid();
    let n_states = grid.len();
    let n_actions = mdp.action_names().len();
    let n_tau = options.tau_values.len();
    let shared = mdp.action_changes_only_discrete_axes();
    let cs = options.chunk_states;
    let no_cache = RewardCache::plan(
        mdp,
        &SolveOptions {
            cache_rewards: false,
            ..options.clone()
        },
    );
    let chunks: Vec<Chunk> = (0..n_states.div_ceil(cs))
        .into_par_iter()
        .map(|c| {
            let first = c * cs;
            build_chunk(
                mdp,
                first,
                cs.min(n_states - first),
                shared,
                n_actions,
                no_cache,
            )
        })
        .collect::<Result<_, _>>()?;
    let mut bytes = 0u64;
    let mut entries = Vec::with_capacity(n_actions);
    for action in 0..n_actions {
        let mut indptr = Vec::with_capacity(n_states + 1);
        indptr.push(0i64);
        let mut indices = Vec::new();
        let mut data = Vec::new();
        for chunk in &chunks {
            for local in 0..chunk.states {
                let (row, offset) = chunk.row_of(local, action, n_actions);
                let range = chunk.row_starts[row] as usize..chunk.row_starts[row + 1] as usize;
                for (&c, &w) in chunk.corners[range.clone()]
                    .iter()
                    .zip(&chunk.weights[range])
                {
                    // In range by construction: the solver indexes the values with it.
                    indices.push((i64::from(c) + offset) as u32);
                    data.push(w);
                }
                indptr.push(indices.len() as i64);
            }
        }
        write_array(
            &dir.join(format!("indptr-{action}.npy")),
            &[indptr.len()],
            &indptr,
        )?;
        write_array(
            &dir.join(format!("indices-{action}.npy")),
            &[indices.len()],
            &indices,
        )?;
        write_array(
            &dir.join(format!("data-{action}.npy")),
            &[data.len()],
            &data,
        )?;
        bytes += 8 * indptr.len() as u64 + 8 * indices.len() as u64;
        entries.push(indices.len() as u64);
    }
    let reward_layers = match mdp.reward_constant_from_layer() {
        Some(k) => (k + 1).min(n_tau),
        None => n_tau,
    };
    let mut rewards = vec![0.0f64; reward_layers * n_states * n_actions];
    // Layer-major, each layer state-major (as the solver's reward cache).
    for layer in 0..reward_layers {
        let block = &mut rewards[layer * n_states * n_actions..(layer + 1) * n_states * n_actions];
        block
            .par_chunks_mut(cs * n_actions)
            .enumerate()
            .for_each(|(c, out)| {
                let mut walker = GridWalker::new(grid, c * cs);
                for state_out in out.chunks_mut(n_actions) {
                    for (action, r) in state_out.iter_mut().enumerate() {
                        *r = mdp.reward(walker.coords(), action, layer);
                    }
                    walker.advance();
                }
            });
    }
    write_array(
        &dir.join("rewards.npy"),
        &[reward_layers, n_states, n_actions],
        &rewards,
    )?;
    bytes += 8 * rewards.len() as u64;
    let mut text = String::new();
    let _ = writeln!(text, "n_states = {n_states}");
    let _ = writeln!(text, "n_actions = {n_actions}");
    let _ = writeln!(text, "n_tau = {n_tau}");
    let _ = writeln!(
        text,
        "warm_start_iterations = {}",
        options.warm_start_iterations
    );
    // `{:?}` of an f64 round-trips exactly through Python's float().
    let _ = writeln!(text, "discount = {:?}", options.discount);
    let _ = writeln!(text, "reward_layers = {reward_layers}");
    let e: Vec<String> = entries.iter().map(u64::to_string).collect();
    let _ = writeln!(text, "entries = {}", e.join(" "));
    let path = dir.join("mdp.txt");
    std::fs::write(&path, text).map_err(|error| MdpError::Io { path, error })?;
    Ok(ExportSummary {
        n_states,
        n_actions,
        entries,
        reward_layers,
        bytes,
    })
}
