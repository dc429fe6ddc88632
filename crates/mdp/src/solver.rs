//! Backward induction over tau layers (FORMULATION section 2).
//!
//! For each layer `tau_index = 0, 1, ...` (layer 0 is the last step before the horizon):
//! `Q_tau(s, a) = R_tau(s, a) + discount * sum_k w_k * U_{tau-1}(corner_k)` and
//! `U_tau(s) = max_a Q_tau(s, a)`, where the `(corner_k, w_k)` are the successor samples of
//! `(s, a)` interpolated over the state grid. `U_{-1}` comes from a warm start: `U = 0`, then
//! `warm_start_iterations` applications of the layer-0 backup (HorizontalCAS: 99, so layer 0 is
//! the 100th application; VerticalCAS: 10).
//!
//! # Numerics (as the Julia reference solvers)
//! The tau-independent successor structure is built once: per row, every sample's corners with
//! weight `(corner weight * sample probability)` rounded to f32, duplicate corners merged by
//! adding their f32 weights in order of appearance, then sorted by corner index (the order a CSC
//! sparse matrix-vector product accumulates in). The backup accumulates `f64(w) * U` in f64 in
//! that order; `U` is kept in f64 for the whole solve; the table stores Q as f32.
//!
//! When [`Transition::action_changes_only_discrete_axes`](crate::model::Transition::action_changes_only_discrete_axes) is `true`, one row per state (built
//! from action 0) is shared by every action, each action adding its own constant index offset
//! (its discrete successor): the structure is `n_actions` times smaller and so is the memory
//! traffic. The solver checks that promise state by state and fails with
//! [`MdpError::InvalidMdp`] if an action's samples differ in a continuous coordinate. The
//! solver then keeps its copy of `U` with the discrete axis the actions move innermost, so an
//! entry's per-action values are adjacent (the sums, and so the table, are unchanged).
//!
//! With a warm start the layer-0 rewards are computed once, while the structure is built, and
//! reused by every warm-start iteration and layer 0 (rewards such as HorizontalCAS's CPA term
//! cost more than the backup itself).
//!
//! # Determinism
//! States are processed in fixed chunks of [`SolveOptions::chunk_states`]; every state's value
//! depends only on the previous layer, and the arithmetic inside a state is sequential, so the
//! result is bitwise identical at any number of threads.

use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::error::MdpError;
use crate::grid::{Bracket, GridWalker, Interpolants, MAX_CORNERS, RectilinearGrid};
use crate::model::{LayeredMdp, MAX_AXES, SuccessorSample};
use crate::table::{QTable, TableHeader};

/// The most tau layers a solve may have. The study's logics have 21 to 41 (tau up to 40 s at
/// 1 s); 10,000 is 2.8 hours of look-ahead at 1 s. A count is checked against it before the
/// tau values (8 bytes a layer) are made, and the memory estimate then bounds the table.
pub const MAX_TAU_LAYERS: usize = 10_000;

/// The most warm-up iterations a solve may have (HorizontalCAS: 99). Each is a full backup
/// sweep over the grid, so the bound is on time: 10,000 sweeps of the default speed grid are
/// days of computing already.
pub const MAX_WARM_START_ITERATIONS: usize = 10_000;

/// Solver options.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveOptions {
    /// The tau value of each layer (strictly increasing); the number of layers is its length.
    /// Layer `i` uses `Reward::reward(.., tau_index = i)`.
    pub tau_values: Vec<f64>,
    /// Iterations of the layer-0 backup from `U = 0` before layer 0 (HorizontalCAS: 99).
    pub warm_start_iterations: usize,
    /// Discount factor in `(0, 1]`.
    pub discount: f64,
    /// Refuse to solve when the memory estimate exceeds this many bytes.
    pub max_memory_bytes: u64,
    /// States per parallel work item (does not change the result).
    pub chunk_states: usize,
    /// Compute the layer-0 rewards once when they are used more than once (warm start), and the
    /// rewards of the layers from
    /// [`Reward::reward_constant_from_layer`](crate::model::Reward::reward_constant_from_layer) on once; costs 8 bytes
    /// per state and action for each cached layer (in the memory estimate). Does not change the
    /// result. Default `true`.
    pub cache_rewards: bool,
}

impl SolveOptions {
    /// Default chunk size.
    pub const DEFAULT_CHUNK_STATES: usize = 2048;
    /// Default memory limit: 16 GiB.
    pub const DEFAULT_MAX_MEMORY_BYTES: u64 = 16 << 30;

    /// Options for layers at `tau_values`, no warm start, discount 1, the default memory limit
    /// and chunk size.
    pub fn new(tau_values: Vec<f64>) -> Self {
        Self {
            tau_values,
            warm_start_iterations: 0,
            discount: 1.0,
            max_memory_bytes: Self::DEFAULT_MAX_MEMORY_BYTES,
            chunk_states: Self::DEFAULT_CHUNK_STATES,
            cache_rewards: true,
        }
    }

    pub(crate) fn validate(&self) -> Result<(), MdpError> {
        let invalid = |option, reason: String| Err(MdpError::InvalidOption { option, reason });
        if self.tau_values.is_empty() {
            return invalid(
                "tau_values",
                "no layers (expected at least one tau value)".into(),
            );
        }
        if self.tau_values.len() > MAX_TAU_LAYERS {
            return invalid(
                "tau_values",
                format!(
                    "{} layers (expected at most {MAX_TAU_LAYERS})",
                    self.tau_values.len()
                ),
            );
        }
        if self.warm_start_iterations > MAX_WARM_START_ITERATIONS {
            return invalid(
                "warm_start_iterations",
                format!(
                    "{} (expected at most {MAX_WARM_START_ITERATIONS})",
                    self.warm_start_iterations
                ),
            );
        }
        if let Err(e) = crate::grid::Axis::continuous("tau", self.tau_values.clone()) {
            return invalid("tau_values", e.to_string());
        }
        if !(self.discount > 0.0 && self.discount <= 1.0) {
            return invalid(
                "discount",
                format!("{} (expected 0 < discount <= 1)", self.discount),
            );
        }
        if self.chunk_states == 0 || self.chunk_states > 1 << 20 {
            return invalid(
                "chunk_states",
                format!("{} (expected 1 ..= 1048576)", self.chunk_states),
            );
        }
        Ok(())
    }
}

/// Progress of one backup sweep (a warm-start iteration or a layer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerProgress {
    /// Layer index (or warm-start iteration index).
    pub index: usize,
    /// Number of layers (or warm-start iterations).
    pub total: usize,
    /// The layer's tau value (NaN for a warm-start iteration).
    pub tau: f64,
    /// States swept.
    pub states: usize,
    /// Successor-corner multiply-adds performed.
    pub updates: u64,
    /// Wall time of this sweep.
    pub elapsed: Duration,
}

impl LayerProgress {
    /// States swept per second of this sweep's wall time.
    pub fn states_per_second(&self) -> f64 {
        self.states as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

/// The successor structure, once built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StructureInfo {
    /// Stored rows (states, or states x actions when rows are not shared).
    pub rows: usize,
    /// Stored (corner, weight) entries after merging duplicates.
    pub entries: u64,
    /// `true` when one row per state is shared by all actions.
    pub shared_rows: bool,
    /// Bytes held by the structure.
    pub bytes: u64,
    /// Wall time to build it.
    pub elapsed: Duration,
}

/// Observer of a solve (all methods default to doing nothing). Called on the calling thread.
pub trait SolveObserver {
    /// The memory estimate, before anything large is allocated.
    fn memory_estimated(&mut self, _estimate: &MemoryEstimate) {}
    /// Part of the successor structure is built (`states_done` of `total`).
    fn structure_progress(&mut self, _states_done: usize, _total: usize) {}
    /// The successor structure is complete.
    fn structure_built(&mut self, _info: &StructureInfo) {}
    /// One warm-start iteration is done.
    fn warm_start_done(&mut self, _progress: &LayerProgress) {}
    /// One layer is done.
    fn layer_done(&mut self, _progress: &LayerProgress) {}
}

/// An observer that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl SolveObserver for NoObserver {}

/// The memory a solve needs, by part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MemoryEstimate {
    /// Successor structure: (u32 corner + f32 weight) per entry, row starts, action offsets.
    pub structure_bytes: u64,
    /// Two f64 value vectors (previous and next layer).
    pub value_bytes: u64,
    /// The f32 Q table (layers x states x actions).
    pub table_bytes: u64,
    /// Per-thread scratch space.
    pub scratch_bytes: u64,
    /// Layer-0 rewards cached for the warm start (f64 per state and action; 0 without warm
    /// start).
    pub reward_cache_bytes: u64,
    /// Estimated entries per stored row (from probing states spread over the grid).
    pub entries_per_row: f64,
    /// `true` when rows are shared by all actions.
    pub shared_rows: bool,
}

impl MemoryEstimate {
    /// Sum of the parts.
    pub fn total_bytes(&self) -> u64 {
        self.structure_bytes
            .saturating_add(self.reward_cache_bytes)
            .saturating_add(self.value_bytes)
            .saturating_add(self.table_bytes)
            .saturating_add(self.scratch_bytes)
    }

    /// The estimate, its breakdown and the limit `limit_bytes` in one line:
    /// `memory estimate 1.23 GiB (...); limit 4.00 GiB`.
    pub fn against_limit(&self, limit_bytes: u64) -> String {
        format!(
            "memory estimate {:.2} GiB ({}); limit {:.2} GiB",
            crate::memory::gib(self.total_bytes()),
            self.breakdown(),
            crate::memory::gib(limit_bytes)
        )
    }

    /// One-line breakdown for messages.
    pub fn breakdown(&self) -> String {
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        format!(
            "successor structure {:.3} GiB ({:.1} entries per row{}), layer-0 reward cache {:.3} GiB, values {:.3} GiB, table {:.3} GiB, scratch {:.3} GiB",
            gib(self.structure_bytes),
            self.entries_per_row,
            if self.shared_rows {
                ", shared by all actions"
            } else {
                ""
            },
            gib(self.reward_cache_bytes),
            gib(self.value_bytes),
            gib(self.table_bytes),
            gib(self.scratch_bytes)
        )
    }
}

/// Figures of a finished solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveStats {
    /// The structure that was built.
    pub structure: StructureInfo,
    /// The memory estimate made before solving.
    pub estimate: MemoryEstimate,
    /// Wall time of the warm start.
    pub warm_start_elapsed: Duration,
    /// Wall time of the layers.
    pub layers_elapsed: Duration,
    /// Successor-corner multiply-adds over warm start and layers.
    pub updates: u64,
    /// `updates` per second of backup wall time (all threads together).
    pub updates_per_second: f64,
    /// Threads of the rayon pool the solve ran in.
    pub threads: usize,
}

/// A finished solve: the table and how it went.
#[derive(Debug)]
pub struct Solution {
    /// The Q table (logic hash 0 and empty metadata: the caller sets them with
    /// [`QTable::set_logic`]).
    pub table: QTable,
    /// Figures of the solve.
    pub stats: SolveStats,
}

/// Rows of one chunk of consecutive states.
#[derive(Debug)]
pub(crate) struct Chunk {
    pub(crate) first_state: usize,
    pub(crate) states: usize,
    /// Row `r`'s entries are `row_starts[r] .. row_starts[r + 1]`.
    pub(crate) row_starts: Vec<u32>,
    pub(crate) corners: Vec<u32>,
    pub(crate) weights: Vec<f32>,
    /// Shared rows only: per-action offset added to every corner.
    pub(crate) offsets: ActionOffsets,
    /// Layer-0 rewards per (state, action), state-major, when cached (the warm start applies the
    /// layer-0 backup many times; rewards can be costly). Empty when not cached.
    pub(crate) layer0_rewards: Vec<f64>,
    /// Rewards of the layers from `Reward::reward_constant_from_layer()` on (when that is
    /// greater than 0), state-major. Empty when not cached.
    pub(crate) steady_rewards: Vec<f64>,
}

#[derive(Debug)]
pub(crate) enum ActionOffsets {
    /// Rows are per (state, action): no offsets.
    None,
    /// The same offsets for every state of the chunk (one per action).
    PerAction(Vec<i64>),
    /// Offsets per (state, action), state-major.
    PerState(Vec<i64>),
}

impl Chunk {
    /// A chunk with no rows, whose buffers a rows-cache reader fills (and reuses chunk after
    /// chunk).
    pub(crate) fn empty() -> Self {
        Self {
            first_state: 0,
            states: 0,
            row_starts: Vec::new(),
            corners: Vec::new(),
            weights: Vec::new(),
            offsets: ActionOffsets::None,
            layer0_rewards: Vec::new(),
            steady_rewards: Vec::new(),
        }
    }

    /// The stored row of `(local state, action)` and the offset added to its corners.
    pub(crate) fn row_of(&self, local: usize, action: usize, n_actions: usize) -> (usize, i64) {
        match &self.offsets {
            ActionOffsets::None => (local * n_actions + action, 0),
            ActionOffsets::PerAction(o) => (local, o[action]),
            ActionOffsets::PerState(o) => (local, o[local * n_actions + action]),
        }
    }

    pub(crate) fn bytes(&self) -> u64 {
        let offsets = match &self.offsets {
            ActionOffsets::None => 0,
            ActionOffsets::PerAction(v) | ActionOffsets::PerState(v) => v.len() * 8,
        };
        (self.row_starts.len() * 4 + self.corners.len() * 4 + self.weights.len() * 4 + offsets)
            as u64
    }
}

/// Reusable per-worker buffers for building rows.
struct RowBuilder {
    coords: [f64; MAX_AXES],
    samples: Vec<SuccessorSample>,
    other: Vec<SuccessorSample>,
    interp: Interpolants,
    /// Merged (corner, weight) entries of the row being built, in order of first appearance.
    entries: Vec<(u32, f32)>,
    /// Open-addressing index from corner to its slot in `entries` (`u32::MAX` = empty); a power
    /// of two at least twice the row's raw entry count.
    slots: Vec<u32>,
    /// Per sample of the row: its bracket on every axis (the dense merge's first pass).
    brackets: Vec<[Bracket; MAX_AXES]>,
    /// The dense merge's accumulator over the row's bounding box of corners (all zero between
    /// rows).
    dense: Vec<f32>,
}

/// Most cells of a row's box of touched corners merged densely (see
/// [`RowBuilder::merge_row_dense`]); larger rows go through the corner index.
const DENSE_BOX_MAX: usize = 4096;
/// Most distinct indices per axis in a densely merged row.
const DENSE_AXIS_MAX: usize = 8;

/// Insert `index` into the sorted set `set[..*len]` (no-op if present); `false` when full.
fn insert_sorted(set: &mut [usize; DENSE_AXIS_MAX], len: &mut usize, index: usize) -> bool {
    // A linear scan: the sets hold a few indices, and most inserts find theirs at once.
    let mut at = 0;
    while at < *len && set[at] < index {
        at += 1;
    }
    if at < *len && set[at] == index {
        return true;
    }
    if *len == DENSE_AXIS_MAX {
        return false;
    }
    set.copy_within(at..*len, at + 1);
    set[at] = index;
    *len += 1;
    true
}

impl RowBuilder {
    fn new() -> Self {
        Self {
            coords: [0.0; MAX_AXES],
            samples: Vec::with_capacity(32),
            other: Vec::with_capacity(32),
            interp: Interpolants::new(),
            entries: Vec::with_capacity(1024),
            slots: vec![u32::MAX; 1024],
            brackets: Vec::with_capacity(32),
            dense: vec![0.0; DENSE_BOX_MAX],
        }
    }

    /// [`RowBuilder::merge_row`] through a dense accumulator, when the row's corners are few
    /// per axis: on each axis the distinct grid indices the row's samples touch (at most
    /// [`DENSE_AXIS_MAX`], sorted) span a small box (at most [`DENSE_BOX_MAX`] cells). Every
    /// sample's corners are added into their cells in sample order, so each merged weight is the
    /// same f32 sum, in the same order, as through the corner index; walking the box in order
    /// (first axis fastest, as the grid) yields the corners sorted by index, with no sort. The
    /// weights are the products of [`RectilinearGrid::interpolants`], factor by factor in axis
    /// order. Returns `Ok(None)` (nothing written) when the box is too large.
    fn merge_row_dense(
        &mut self,
        grid: &RectilinearGrid,
        state: usize,
        action: usize,
        corners: &mut Vec<u32>,
        weights: &mut Vec<f32>,
    ) -> Result<Option<usize>, MdpError> {
        let dims = grid.dims();
        let mut total_weight = 0.0;
        // Per axis: the distinct indices touched, sorted ascending.
        let mut touched = [[0usize; DENSE_AXIS_MAX]; MAX_AXES];
        let mut n_touched = [0usize; MAX_AXES];
        let mut fits = true;
        self.brackets.clear();
        for (k, sample) in self.samples.iter().enumerate() {
            if !check_sample(grid, state, action, k, sample, &mut total_weight)? {
                continue;
            }
            if !fits {
                continue;
            }
            let mut b = [Bracket::Single(0); MAX_AXES];
            for d in 0..dims {
                b[d] = grid.axis(d).bracket(sample.point[d]);
                let (first, count) = match b[d] {
                    Bracket::Single(i) => (i, 1),
                    Bracket::Pair { lo, .. } => (lo, 2),
                    // Finite coordinates never give NaN brackets (checked above).
                    Bracket::Nan => return Ok(None),
                };
                for index in first..first + count {
                    fits &= insert_sorted(&mut touched[d], &mut n_touched[d], index);
                }
            }
            self.brackets.push(b);
        }
        check_total_weight(state, action, total_weight)?;
        if !fits {
            return Ok(None);
        }
        if self.brackets.is_empty() {
            return Ok(Some(0));
        }
        // The box's strides (first axis fastest, as the grid's).
        let mut box_strides = [0usize; MAX_AXES];
        let mut volume = 1usize;
        for d in 0..dims {
            box_strides[d] = volume;
            volume *= n_touched[d];
        }
        if volume > DENSE_BOX_MAX {
            return Ok(None);
        }
        let position = |d: usize, index: usize| {
            touched[d][..n_touched[d]]
                .iter()
                .position(|&t| t == index)
                .expect("every touched index was recorded")
                * box_strides[d]
        };
        let mut local = [0usize; MAX_CORNERS];
        let mut corner_weights = [0.0f64; MAX_CORNERS];
        let dense = &mut self.dense[..volume];
        let nonzero = self.samples.iter().filter(|s| s.weight != 0.0);
        for (b, sample) in self.brackets.iter().zip(nonzero) {
            local[0] = 0;
            corner_weights[0] = 1.0;
            let mut l = 1;
            for d in 0..dims {
                match b[d] {
                    Bracket::Single(i) => {
                        let offset = position(d, i);
                        for x in &mut local[..l] {
                            *x += offset;
                        }
                    }
                    Bracket::Pair { lo: i, low } => {
                        let lo_offset = position(d, i);
                        // The next touched index is i + 1 (both were recorded).
                        let hi_offset = lo_offset + box_strides[d];
                        let high = 1.0 - low;
                        for j in 0..l {
                            local[j + l] = local[j] + hi_offset;
                            local[j] += lo_offset;
                            corner_weights[j + l] = corner_weights[j] * high;
                            corner_weights[j] *= low;
                        }
                        l *= 2;
                    }
                    Bracket::Nan => unreachable!("rejected in the first pass"),
                }
            }
            for (&x, &w) in local[..l].iter().zip(&corner_weights[..l]) {
                dense[x] += (w * sample.weight) as f32;
            }
        }
        // Walk the box in order; cells are reset as they are read.
        let strides = grid.strides();
        let before = corners.len();
        let mut at = [0usize; MAX_AXES];
        // Linear index of the box cell `at` with its first-axis part left out.
        let mut rest: usize = (1..dims).map(|d| touched[d][0] * strides[d]).sum();
        let first_axis = &touched[0][..n_touched[0]];
        for run in dense.chunks_exact_mut(n_touched[0]) {
            for (w, &i0) in run.iter_mut().zip(first_axis) {
                if *w != 0.0 {
                    corners.push((rest + i0 * strides[0]) as u32);
                    weights.push(*w);
                    *w = 0.0;
                }
            }
            for d in 1..dims {
                rest -= touched[d][at[d]] * strides[d];
                at[d] += 1;
                if at[d] < n_touched[d] {
                    rest += touched[d][at[d]] * strides[d];
                    break;
                }
                at[d] = 0;
                rest += touched[d][0] * strides[d];
            }
        }
        Ok(Some(corners.len() - before))
    }

    /// Interpolate `self.samples` into merged, index-sorted `(corner, weight)` entries appended to
    /// `corners` / `weights`. Returns the number of entries.
    fn merge_row(
        &mut self,
        grid: &RectilinearGrid,
        state: usize,
        action: usize,
        corners: &mut Vec<u32>,
        weights: &mut Vec<f32>,
    ) -> Result<usize, MdpError> {
        if let Some(n) = self.merge_row_dense(grid, state, action, corners, weights)? {
            return Ok(n);
        }
        self.merge_row_indexed(grid, state, action, corners, weights)
    }

    /// [`RowBuilder::merge_row`] through the corner index (any row).
    fn merge_row_indexed(
        &mut self,
        grid: &RectilinearGrid,
        state: usize,
        action: usize,
        corners: &mut Vec<u32>,
        weights: &mut Vec<f32>,
    ) -> Result<usize, MdpError> {
        self.entries.clear();
        let mut total_weight = 0.0;
        // Raw (unmerged) entries so far: bounds the merged count, so sizes the index.
        let mut raw = 0usize;
        for (k, sample) in self.samples.iter().enumerate() {
            if !check_sample(grid, state, action, k, sample, &mut total_weight)? {
                continue;
            }
            grid.interpolants(&sample.point, &mut self.interp);
            let needed = 2 * (raw + self.interp.len());
            if needed > self.slots.len() {
                grow_slots(&mut self.slots, &self.entries, needed.next_power_of_two());
            }
            let mask = self.slots.len() - 1;
            for (index, w) in self.interp.iter() {
                raw += 1;
                let corner = index as u32;
                let w = (w * sample.weight) as f32;
                // Duplicate corners add their f32 weights in order of appearance, as before
                // the sort (the Julia solvers' `sparse()` semantics).
                let mut h = (corner.wrapping_mul(0x9E37_79B9) >> 7) as usize & mask;
                loop {
                    let slot = self.slots[h];
                    if slot == u32::MAX {
                        self.slots[h] = self.entries.len() as u32;
                        self.entries.push((corner, w));
                        break;
                    }
                    if self.entries[slot as usize].0 == corner {
                        self.entries[slot as usize].1 += w;
                        break;
                    }
                    h = (h + 1) & mask;
                }
            }
        }
        check_total_weight(state, action, total_weight)?;
        // Clear the index (only the slots this row used), then sort the merged entries by
        // corner: corners are unique now, so the unstable sort is deterministic.
        let mask = self.slots.len() - 1;
        for &(corner, _) in &self.entries {
            let mut h = (corner.wrapping_mul(0x9E37_79B9) >> 7) as usize & mask;
            while self.slots[h] != u32::MAX {
                self.slots[h] = u32::MAX;
                h = (h + 1) & mask;
            }
        }
        self.entries.sort_unstable_by_key(|&(corner, _)| corner);
        let before = corners.len();
        for &(corner, w) in &self.entries {
            if w != 0.0 {
                corners.push(corner);
                weights.push(w);
            }
        }
        Ok(corners.len() - before)
    }
}

/// Check sample `k` of the row of `(state, action)` (a finite, non-negative weight and, when it
/// has weight, finite coordinates) and add its weight to `total_weight`. `false` when its weight
/// is zero: as in the Julia solver, such a sample contributes nothing.
fn check_sample(
    grid: &RectilinearGrid,
    state: usize,
    action: usize,
    k: usize,
    sample: &SuccessorSample,
    total_weight: &mut f64,
) -> Result<bool, MdpError> {
    if !(sample.weight >= 0.0 && sample.weight.is_finite()) {
        return Err(MdpError::InvalidMdp {
            reason: format!(
                "state {state}, action {action}: sample {k} has weight {}",
                sample.weight
            ),
        });
    }
    *total_weight += sample.weight;
    if sample.weight == 0.0 {
        return Ok(false);
    }
    if let Some(d) = sample.point[..grid.dims()]
        .iter()
        .position(|c| !c.is_finite())
    {
        return Err(MdpError::InvalidMdp {
            reason: format!(
                "state {state}, action {action}: sample {k} has coordinate `{}` = {}",
                grid.axis(d).name(),
                sample.point[d]
            ),
        });
    }
    Ok(true)
}

/// A row's sample weights may sum to less than 1 (the rest is absorbed), never to more.
fn check_total_weight(state: usize, action: usize, total_weight: f64) -> Result<(), MdpError> {
    if total_weight > 1.0 + 1e-6 {
        return Err(MdpError::InvalidMdp {
            reason: format!(
                "state {state}, action {action}: sample weights sum to {total_weight} (> 1)"
            ),
        });
    }
    Ok(())
}

/// Replace the corner index `slots` by one of `len` slots, re-indexing `entries` (the merged
/// entries of the row so far).
fn grow_slots(slots: &mut Vec<u32>, entries: &[(u32, f32)], len: usize) {
    *slots = vec![u32::MAX; len];
    let mask = len - 1;
    for (i, &(corner, _)) in entries.iter().enumerate() {
        let mut h = (corner.wrapping_mul(0x9E37_79B9) >> 7) as usize & mask;
        while slots[h] != u32::MAX {
            h = (h + 1) & mask;
        }
        slots[h] = i as u32;
    }
}

/// Linear-index contribution of the discrete axes of a sample.
fn discrete_offset(grid: &RectilinearGrid, point: &[f64]) -> i64 {
    let mut offset = 0i64;
    for (d, axis) in grid.axes().iter().enumerate() {
        if axis.is_discrete()
            && let Bracket::Single(i) = axis.bracket(point[d])
        {
            offset += (i * grid.strides()[d]) as i64;
        }
    }
    offset
}

/// For shared rows: the index offset of `action`'s successors relative to action 0's, after
/// checking that they differ from action 0's only in discrete coordinates.
fn shared_action_offset(
    grid: &RectilinearGrid,
    state: usize,
    action: usize,
    base: &[SuccessorSample],
    other: &[SuccessorSample],
) -> Result<i64, MdpError> {
    let mismatch = |reason: String| MdpError::InvalidMdp {
        reason: format!(
            "action_changes_only_discrete_axes() is true, but at state {state} action {action} {reason}"
        ),
    };
    if base.len() != other.len() {
        return Err(mismatch(format!(
            "has {} samples and action 0 has {}",
            other.len(),
            base.len()
        )));
    }
    let mut offset = None;
    for (k, (b, o)) in base.iter().zip(other).enumerate() {
        if b.weight.to_bits() != o.weight.to_bits() {
            return Err(mismatch(format!(
                "sample {k} has weight {} and action 0's has {}",
                o.weight, b.weight
            )));
        }
        for (d, axis) in grid.axes().iter().enumerate() {
            if axis.is_discrete() && !o.point[d].is_finite() {
                return Err(mismatch(format!(
                    "sample {k} has `{}` = {}",
                    axis.name(),
                    o.point[d]
                )));
            }
            if !axis.is_discrete() && b.point[d].to_bits() != o.point[d].to_bits() {
                return Err(mismatch(format!(
                    "sample {k} has `{}` = {} and action 0's has {}",
                    axis.name(),
                    o.point[d],
                    b.point[d]
                )));
            }
        }
        if b.weight == 0.0 {
            continue;
        }
        let delta = discrete_offset(grid, &o.point) - discrete_offset(grid, &b.point);
        match offset {
            None => offset = Some(delta),
            Some(prev) if prev != delta => {
                return Err(mismatch(format!(
                    "sample {k} moves the discrete axes differently from sample 0 (the offset must be one per action)"
                )));
            }
            Some(_) => {}
        }
    }
    Ok(offset.unwrap_or(0))
}

/// Which rewards the solver computes once and keeps (see [`SolveOptions::cache_rewards`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct RewardCache {
    /// Layer-0 rewards are cached (used by every warm-start iteration and layer 0).
    pub(crate) layer0: bool,
    /// Rewards are constant from layer 0 on, so the layer-0 cache serves every layer.
    layer0_serves_all: bool,
    /// Rewards of this layer (> 0) are cached and serve it and every later layer.
    pub(crate) steady_from: Option<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum RewardSource {
    Layer0,
    Steady,
    Compute,
}

impl RewardCache {
    pub(crate) fn plan<M: LayeredMdp>(mdp: &M, options: &SolveOptions) -> Self {
        let n_tau = options.tau_values.len();
        let constant_from = mdp
            .reward_constant_from_layer()
            .filter(|_| options.cache_rewards);
        let layer0_serves_all = constant_from == Some(0) && n_tau > 1;
        // A layer's rewards are worth caching when they are used more than once.
        let layer0 =
            options.cache_rewards && (options.warm_start_iterations > 0 || layer0_serves_all);
        let steady_from = constant_from.filter(|&k| k > 0 && k + 1 < n_tau);
        Self {
            layer0,
            layer0_serves_all,
            steady_from,
        }
    }

    pub(crate) fn source(self, tau_index: usize) -> RewardSource {
        if self.layer0 && (tau_index == 0 || self.layer0_serves_all) {
            RewardSource::Layer0
        } else if self.steady_from.is_some_and(|k| tau_index >= k) {
            RewardSource::Steady
        } else {
            RewardSource::Compute
        }
    }

    fn bytes(self, n_states: usize, n_actions: usize) -> u64 {
        let per_layer = 8 * n_states as u64 * n_actions as u64;
        (u64::from(self.layer0) + u64::from(self.steady_from.is_some())) * per_layer
    }
}

pub(crate) fn build_chunk<M: LayeredMdp>(
    mdp: &M,
    first_state: usize,
    states: usize,
    shared: bool,
    n_actions: usize,
    cache: RewardCache,
) -> Result<Chunk, MdpError> {
    let grid = mdp.state_grid();
    let mut b = RowBuilder::new();
    let rows = if shared { states } else { states * n_actions };
    let mut row_starts = Vec::with_capacity(rows + 1);
    row_starts.push(0u32);
    let mut corners = Vec::new();
    let mut weights = Vec::new();
    let mut offsets = Vec::with_capacity(if shared { states * n_actions } else { 0 });
    let cached = |yes: bool| if yes { states * n_actions } else { 0 };
    let mut layer0_rewards = Vec::with_capacity(cached(cache.layer0));
    let mut steady_rewards = Vec::with_capacity(cached(cache.steady_from.is_some()));
    let mut walker = GridWalker::new(grid, first_state);
    for state in first_state..first_state + states {
        b.coords[..grid.dims()].copy_from_slice(walker.coords());
        walker.advance();
        if cache.layer0 {
            for action in 0..n_actions {
                layer0_rewards.push(mdp.reward(&b.coords[..grid.dims()], action, 0));
            }
        }
        if let Some(k) = cache.steady_from {
            for action in 0..n_actions {
                steady_rewards.push(mdp.reward(&b.coords[..grid.dims()], action, k));
            }
        }
        let row_actions = if shared { 1 } else { n_actions };
        for action in 0..row_actions {
            b.samples.clear();
            mdp.successors(&b.coords[..grid.dims()], action, &mut b.samples);
            b.merge_row(grid, state, action, &mut corners, &mut weights)?;
            let end = u32::try_from(corners.len()).map_err(|_| MdpError::InvalidOption {
                option: "chunk_states",
                reason: "a chunk holds more than 2^32 successor entries; use smaller chunks".into(),
            })?;
            row_starts.push(end);
        }
        if shared {
            offsets.push(0);
            for action in 1..n_actions {
                b.other.clear();
                mdp.successors(&b.coords[..grid.dims()], action, &mut b.other);
                offsets.push(shared_action_offset(
                    grid, state, action, &b.samples, &b.other,
                )?);
            }
        }
    }
    corners.shrink_to_fit();
    weights.shrink_to_fit();
    let offsets = if !shared {
        ActionOffsets::None
    } else if offsets
        .chunks_exact(n_actions)
        .all(|o| o == &offsets[..n_actions])
    {
        ActionOffsets::PerAction(offsets[..n_actions].to_vec())
    } else {
        ActionOffsets::PerState(offsets)
    };
    Ok(Chunk {
        first_state,
        states,
        row_starts,
        corners,
        weights,
        offsets,
        layer0_rewards,
        steady_rewards,
    })
}

pub(crate) fn check_mdp<M: LayeredMdp>(mdp: &M) -> Result<(), MdpError> {
    let grid = mdp.state_grid();
    if mdp.action_names().is_empty() {
        return Err(MdpError::InvalidMdp {
            reason: "no actions".into(),
        });
    }
    if grid.len() > u32::MAX as usize {
        return Err(MdpError::InvalidMdp {
            reason: format!(
                "{} states per layer; the solver stores corners as u32 (at most {})",
                grid.len(),
                u32::MAX
            ),
        });
    }
    if grid.dims() + 1 > MAX_AXES {
        return Err(MdpError::InvalidMdp {
            reason: format!(
                "{} state axes; a Q table allows at most {} (tau is one more)",
                grid.dims(),
                MAX_AXES - 1
            ),
        });
    }
    Ok(())
}

/// Estimate the memory a solve of `mdp` with `options` needs, by building the rows of up to 256
/// states spread evenly over the grid and extrapolating their mean size.
pub fn estimate_memory<M: LayeredMdp>(
    mdp: &M,
    options: &SolveOptions,
) -> Result<MemoryEstimate, MdpError> {
    options.validate()?;
    check_mdp(mdp)?;
    let grid = mdp.state_grid();
    let n_states = grid.len();
    let n_actions = mdp.action_names().len();
    let shared = mdp.action_changes_only_discrete_axes();
    let probes = n_states.min(256);
    let mut b = RowBuilder::new();
    let mut corners = Vec::new();
    let mut weights = Vec::new();
    let mut probed_rows = 0usize;
    for p in 0..probes {
        // Evenly spread, including the first and last state.
        let state = if probes == 1 {
            0
        } else {
            p * (n_states - 1) / (probes - 1)
        };
        grid.point(state, &mut b.coords);
        for action in 0..if shared { 1 } else { n_actions } {
            b.samples.clear();
            mdp.successors(&b.coords[..grid.dims()], action, &mut b.samples);
            b.merge_row(grid, state, action, &mut corners, &mut weights)?;
            probed_rows += 1;
        }
    }
    let entries_per_row = corners.len() as f64 / probed_rows as f64;
    // Saturating: sizes from a user's configuration must not wrap to a small estimate.
    let (states, actions) = (n_states as u64, n_actions as u64);
    let rows = if shared {
        states
    } else {
        states.saturating_mul(actions)
    };
    let chunks = n_states.div_ceil(options.chunk_states) as u64;
    let offsets = if shared {
        states.saturating_mul(actions).saturating_mul(8)
    } else {
        0
    };
    // 10% margin on the extrapolated entries: the probes are few.
    let structure_bytes = ((rows as f64 * entries_per_row * 1.1 * 8.0) as u64)
        .saturating_add(rows.saturating_add(chunks).saturating_mul(4))
        .saturating_add(offsets);
    let threads = rayon::current_num_threads() as u64;
    Ok(MemoryEstimate {
        structure_bytes,
        value_bytes: states.saturating_mul(16),
        table_bytes: (options.tau_values.len() as u64)
            .saturating_mul(states)
            .saturating_mul(actions)
            .saturating_mul(4),
        scratch_bytes: threads * (64 << 10),
        reward_cache_bytes: RewardCache::plan(mdp, options).bytes(n_states, n_actions),
        entries_per_row,
        shared_rows: shared,
    })
}

/// Back up the states of one chunk: `u_out[local] = max_a Q` and, when given, the chunk's Q rows
/// into `q_out` (states x actions). The arithmetic of one (state, action) is a sequential sum over
/// its row in entry order and depends only on `u_prev`, so the in-memory and the sharded solve
/// share this function and agree bitwise.
///
/// The sums of several actions of a state are accumulated side by side ([`row_sums_shared`],
/// [`row_sums`]): each sum keeps its own order, so the result is the one-action-at-a-time
/// result bitwise, but the independent additions overlap instead of waiting on each other (a
/// single sum is a chain of dependent f64 additions, bound by their latency).
#[allow(clippy::too_many_arguments)]
pub(crate) fn backup_chunk<M: LayeredMdp>(
    mdp: &M,
    reward_source: RewardSource,
    chunk: &Chunk,
    n_actions: usize,
    tau_index: usize,
    discount: f64,
    u_prev: &[f64],
    u_out: &mut [f64],
    mut q_out: Option<&mut [f32]>,
) {
    let grid = mdp.state_grid();
    // Coordinates only for rewards that are computed here (not cached).
    let mut walker = GridWalker::new(grid, chunk.first_state);
    let mut computed = vec![0.0f64; n_actions];
    let mut sums = vec![0.0f64; n_actions];
    let mut offsets = vec![0i64; n_actions];
    let mut rows = vec![(0usize, 0usize); n_actions];
    for local in 0..chunk.states {
        match &chunk.offsets {
            ActionOffsets::None => {
                for (action, row) in rows.iter_mut().enumerate() {
                    let r = local * n_actions + action;
                    *row = (
                        chunk.row_starts[r] as usize,
                        chunk.row_starts[r + 1] as usize,
                    );
                }
                row_sums(&chunk.corners, &chunk.weights, &rows, u_prev, &mut sums);
            }
            ActionOffsets::PerAction(o) | ActionOffsets::PerState(o) => {
                let o = if matches!(chunk.offsets, ActionOffsets::PerAction(_)) {
                    &o[..n_actions]
                } else {
                    &o[local * n_actions..(local + 1) * n_actions]
                };
                offsets.copy_from_slice(o);
                let range = chunk.row_starts[local] as usize..chunk.row_starts[local + 1] as usize;
                row_sums_shared(
                    &chunk.corners[range.clone()],
                    &chunk.weights[range],
                    &offsets,
                    u_prev,
                    &mut sums,
                );
            }
        }
        let rewards: &[f64] = match reward_source {
            RewardSource::Layer0 => &chunk.layer0_rewards[local * n_actions..][..n_actions],
            RewardSource::Steady => &chunk.steady_rewards[local * n_actions..][..n_actions],
            RewardSource::Compute => {
                for (action, r) in computed.iter_mut().enumerate() {
                    *r = mdp.reward(walker.coords(), action, tau_index);
                }
                walker.advance();
                &computed
            }
        };
        // max over actions, written without data-dependent branches (which action wins is
        // unpredictable); NaN propagates as Julia's `maximum`: the first NaN Q is the value,
        // so a broken reward is visible.
        let mut best = f64::NEG_INFINITY;
        let mut first_nan = None;
        let q_row = q_out
            .as_deref_mut()
            .map(|q| &mut q[local * n_actions..(local + 1) * n_actions]);
        match q_row {
            Some(q_row) => {
                for ((&sum, &reward), q_cell) in sums.iter().zip(rewards).zip(q_row) {
                    let q = reward + discount * sum;
                    if q.is_nan() && first_nan.is_none() {
                        first_nan = Some(q);
                    }
                    best = if q > best { q } else { best };
                    *q_cell = q as f32;
                }
            }
            None => {
                for (&sum, &reward) in sums.iter().zip(rewards) {
                    let q = reward + discount * sum;
                    if q.is_nan() && first_nan.is_none() {
                        first_nan = Some(q);
                    }
                    best = if q > best { q } else { best };
                }
            }
        }
        u_out[local] = first_nan.unwrap_or(best);
    }
}

/// `sums[a] = sum_k f64(weights[k]) * u_prev[corners[k] + offsets[a]]` for one shared row, each
/// sum in entry order, up to [`SIDE_BY_SIDE`] actions at a time.
fn row_sums_shared(
    corners: &[u32],
    weights: &[f32],
    offsets: &[i64],
    u_prev: &[f64],
    sums: &mut [f64],
) {
    let mut done = 0;
    while done < offsets.len() {
        let o = &offsets[done..];
        let s = &mut sums[done..];
        done += match o.len() {
            1 => shared_group::<1>(corners, weights, o, u_prev, s),
            2 => shared_group::<2>(corners, weights, o, u_prev, s),
            3 => shared_group::<3>(corners, weights, o, u_prev, s),
            4 => shared_group::<4>(corners, weights, o, u_prev, s),
            5 => shared_group::<5>(corners, weights, o, u_prev, s),
            _ => shared_group::<SIDE_BY_SIDE>(corners, weights, o, u_prev, s),
        };
    }
}

/// Most sums accumulated side by side (enough independent additions to cover the latency of
/// one; more would spill registers).
const SIDE_BY_SIDE: usize = 6;

#[inline(always)]
fn shared_group<const G: usize>(
    corners: &[u32],
    weights: &[f32],
    offsets: &[i64],
    u_prev: &[f64],
    sums: &mut [f64],
) -> usize {
    let off: [i64; G] = std::array::from_fn(|j| offsets[j]);
    let mut acc = [0.0f64; G];
    for (&c, &w) in corners.iter().zip(weights) {
        let (c, w) = (i64::from(c), f64::from(w));
        for j in 0..G {
            acc[j] += w * u_prev[(c + off[j]) as usize];
        }
    }
    sums[..G].copy_from_slice(&acc);
    G
}

/// `sums[a] = sum_k f64(weights[k]) * u_prev[corners[k]]` over row `rows[a]` (entry ranges), each
/// sum in entry order; the rows are walked side by side over their common length, up to
/// [`SIDE_BY_SIDE`] at a time, then each one's tail alone.
fn row_sums(
    corners: &[u32],
    weights: &[f32],
    rows: &[(usize, usize)],
    u_prev: &[f64],
    sums: &mut [f64],
) {
    let mut done = 0;
    while done < rows.len() {
        let r = &rows[done..];
        let s = &mut sums[done..];
        done += match r.len() {
            1 => row_group::<1>(corners, weights, r, u_prev, s),
            2 => row_group::<2>(corners, weights, r, u_prev, s),
            3 => row_group::<3>(corners, weights, r, u_prev, s),
            4 => row_group::<4>(corners, weights, r, u_prev, s),
            5 => row_group::<5>(corners, weights, r, u_prev, s),
            _ => row_group::<SIDE_BY_SIDE>(corners, weights, r, u_prev, s),
        };
    }
}

#[inline(always)]
fn row_group<const G: usize>(
    corners: &[u32],
    weights: &[f32],
    rows: &[(usize, usize)],
    u_prev: &[f64],
    sums: &mut [f64],
) -> usize {
    let rows: [(usize, usize); G] = std::array::from_fn(|j| rows[j]);
    let common = rows.iter().map(|&(a, b)| b - a).min().unwrap_or(0);
    let c: [&[u32]; G] = std::array::from_fn(|j| &corners[rows[j].0..rows[j].1]);
    let w: [&[f32]; G] = std::array::from_fn(|j| &weights[rows[j].0..rows[j].1]);
    let mut acc = [0.0f64; G];
    for k in 0..common {
        for j in 0..G {
            acc[j] += f64::from(w[j][k]) * u_prev[c[j][k] as usize];
        }
    }
    for j in 0..G {
        for k in common..c[j].len() {
            acc[j] += f64::from(w[j][k]) * u_prev[c[j][k] as usize];
        }
    }
    sums[..G].copy_from_slice(&acc);
    G
}

/// The in-memory solve's private order of the values when rows are shared: the one discrete
/// axis the actions move (the previous advisory, typically the slowest axis) made innermost, so
/// a shared row's per-action gathers `U[corner + offset_a]` fall on adjacent values (one cache
/// line) instead of one block per action. Only the solver's copy of `U` is reordered; the
/// chunks, the sums (same values, same order: bitwise the same), `U`'s grid-order output and the
/// table are not. The sharded solve keeps grid order (it maps the previous step's file).
#[derive(Debug, Clone, Copy, PartialEq)]
struct InnermostAxis {
    /// The moved axis's grid stride and length.
    stride: usize,
    size: usize,
}

impl InnermostAxis {
    /// The axis that every shared row's action offsets move, when it is one axis and not
    /// already innermost; `None` keeps grid order.
    fn for_chunks(grid: &RectilinearGrid, chunks: &[Chunk], n_actions: usize) -> Option<Self> {
        let strides = grid.strides();
        let digit = |index: usize, d: usize| (index / strides[d]) % grid.axis(d).len();
        let mut moved: Option<usize> = None;
        for chunk in chunks {
            for local in 0..chunk.states {
                let (row, _) = chunk.row_of(local, 0, n_actions);
                if chunk.row_starts[row] == chunk.row_starts[row + 1] {
                    continue;
                }
                let c0 = chunk.corners[chunk.row_starts[row] as usize];
                for action in 0..n_actions {
                    let (_, offset) = chunk.row_of(local, action, n_actions);
                    if offset == 0 {
                        continue;
                    }
                    let moved_to = (i64::from(c0) + offset) as usize;
                    for d in 0..grid.dims() {
                        if digit(c0 as usize, d) != digit(moved_to, d) {
                            match moved {
                                None => moved = Some(d),
                                Some(m) if m != d => return None,
                                Some(_) => {}
                            }
                        }
                    }
                }
            }
        }
        let d = moved?;
        if strides[d] == 1 {
            return None;
        }
        // The promise of shared rows is one linear offset per action, which says nothing of how
        // it splits into axis indices: a corner whose moved-axis index differed from the row's
        // first corner's could carry into the next axis where the first did not. So every
        // corner of a row must share that index (then the offset moves them all alike).
        let size = grid.axis(d).len();
        let uniform = chunks.par_iter().all(|chunk| {
            (0..chunk.states).all(|local| {
                let (row, _) = chunk.row_of(local, 0, n_actions);
                let row = &chunk.corners
                    [chunk.row_starts[row] as usize..chunk.row_starts[row + 1] as usize];
                let index = |c: u32| (c as usize / strides[d]) % size;
                row.first()
                    .is_none_or(|&c0| row.iter().all(|&c| index(c) == index(c0)))
            })
        });
        uniform.then_some(Self {
            stride: strides[d],
            size,
        })
    }

    /// Position of grid index `index` in this order.
    fn position(self, index: usize) -> usize {
        let block = self.stride * self.size;
        let (hi, rest) = (index / block, index % block);
        hi * block + (rest % self.stride) * self.size + rest / self.stride
    }

    /// Rewrite a chunk's corners and offsets into this order (entry order unchanged).
    fn reorder_chunk(self, chunk: &mut Chunk, n_actions: usize) {
        let mut offsets = Vec::with_capacity(chunk.states * n_actions);
        for local in 0..chunk.states {
            let (row, _) = chunk.row_of(local, 0, n_actions);
            let range = chunk.row_starts[row] as usize..chunk.row_starts[row + 1] as usize;
            let c0 = chunk
                .corners
                .get(range.start)
                .copied()
                .filter(|_| !range.is_empty());
            for action in 0..n_actions {
                let (_, offset) = chunk.row_of(local, action, n_actions);
                offsets.push(match c0 {
                    // Every corner of a row has the same discrete coordinates, so one corner
                    // gives the row's offset in this order.
                    Some(c0) => {
                        let c0 = c0 as usize;
                        self.position((c0 as i64 + offset) as usize) as i64
                            - self.position(c0) as i64
                    }
                    None => 0,
                });
            }
        }
        for corner in &mut chunk.corners {
            *corner = self.position(*corner as usize) as u32;
        }
        chunk.offsets = if offsets
            .chunks_exact(n_actions)
            .all(|o| o == &offsets[..n_actions])
        {
            ActionOffsets::PerAction(offsets[..n_actions].to_vec())
        } else {
            ActionOffsets::PerState(offsets)
        };
    }

    /// `out[position(i)] = grid_order[i]` for every `i`.
    fn reorder_values(self, grid_order: &[f64], out: &mut [f64]) {
        let block = self.stride * self.size;
        for (src, dst) in grid_order
            .chunks_exact(block)
            .zip(out.chunks_exact_mut(block))
        {
            for (k, run) in src.chunks_exact(self.stride).enumerate() {
                for (lo, &value) in run.iter().enumerate() {
                    dst[lo * self.size + k] = value;
                }
            }
        }
    }
}

/// One backup sweep of every chunk: `u_next = max_a Q`, and `Q` into `q_layer` when given.
#[allow(clippy::too_many_arguments)]
fn sweep<M: LayeredMdp>(
    mdp: &M,
    cache: RewardCache,
    chunks: &[Chunk],
    chunk_states: usize,
    tau_index: usize,
    discount: f64,
    u_prev: &[f64],
    u_next: &mut [f64],
    q_layer: Option<&mut [f32]>,
) {
    let n_actions = mdp.action_names().len();
    let reward_source = cache.source(tau_index);
    let work = |chunk: &Chunk, u_out: &mut [f64], q_out: Option<&mut [f32]>| {
        backup_chunk(
            mdp,
            reward_source,
            chunk,
            n_actions,
            tau_index,
            discount,
            u_prev,
            u_out,
            q_out,
        );
    };
    match q_layer {
        Some(q_layer) => chunks
            .par_iter()
            .zip(u_next.par_chunks_mut(chunk_states))
            .zip(q_layer.par_chunks_mut(chunk_states * n_actions))
            .for_each(|((chunk, u_out), q_out)| work(chunk, u_out, Some(q_out))),
        None => chunks
            .par_iter()
            .zip(u_next.par_chunks_mut(chunk_states))
            .for_each(|(chunk, u_out)| work(chunk, u_out, None)),
    }
}

/// Solve `mdp` by backward induction (see the module docs), reporting to `observer`.
///
/// Runs in the current rayon pool (wrap the call in `ThreadPool::install` to choose the number
/// of threads; the result does not depend on it). Fails before allocating anything large if
/// [`estimate_memory`] exceeds [`SolveOptions::max_memory_bytes`].
pub fn solve<M: LayeredMdp, O: SolveObserver>(
    mdp: &M,
    options: &SolveOptions,
    observer: &mut O,
) -> Result<Solution, MdpError> {
    let estimate = estimate_memory(mdp, options)?;
    observer.memory_estimated(&estimate);
    if estimate.total_bytes() > options.max_memory_bytes {
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        return Err(MdpError::MemoryLimit {
            estimate_bytes: estimate.total_bytes(),
            estimate_gib: gib(estimate.total_bytes()),
            limit_bytes: options.max_memory_bytes,
            limit_gib: gib(options.max_memory_bytes),
            breakdown: estimate.breakdown(),
        });
    }
    let grid = mdp.state_grid();
    let n_states = grid.len();
    let n_actions = mdp.action_names().len();
    let shared = mdp.action_changes_only_discrete_axes();
    let chunk_states = options.chunk_states;
    let n_chunks = n_states.div_ceil(chunk_states);
    let cache = RewardCache::plan(mdp, options);

    // Build the structure in batches so the observer hears about progress from this thread.
    let started = Instant::now();
    let batch = 64usize;
    let mut chunks: Vec<Chunk> = Vec::with_capacity(n_chunks);
    for batch_start in (0..n_chunks).step_by(batch) {
        let batch_end = (batch_start + batch).min(n_chunks);
        let built: Vec<Chunk> = (batch_start..batch_end)
            .into_par_iter()
            .map(|c| {
                let first = c * chunk_states;
                build_chunk(
                    mdp,
                    first,
                    chunk_states.min(n_states - first),
                    shared,
                    n_actions,
                    cache,
                )
            })
            .collect::<Result<_, _>>()?;
        chunks.extend(built);
        observer.structure_progress((batch_end * chunk_states).min(n_states), n_states);
    }
    let entries: u64 = chunks.iter().map(|c| c.corners.len() as u64).sum();
    let structure = StructureInfo {
        rows: if shared {
            n_states
        } else {
            n_states * n_actions
        },
        entries,
        shared_rows: shared,
        bytes: chunks.iter().map(Chunk::bytes).sum(),
        elapsed: started.elapsed(),
    };
    observer.structure_built(&structure);
    // Every action reads every entry of its row (shared rows are read once per action).
    let updates_per_sweep = if shared {
        entries * n_actions as u64
    } else {
        entries
    };

    let order = if shared {
        InnermostAxis::for_chunks(grid, &chunks, n_actions)
    } else {
        None
    };
    if let Some(order) = order {
        chunks
            .par_iter_mut()
            .for_each(|chunk| order.reorder_chunk(chunk, n_actions));
    }
    // `u_prev` is the previous sweep's values in the chunks' order, `u_next` this sweep's in
    // grid order.
    let mut u_prev = vec![0.0f64; n_states];
    let mut u_next = vec![0.0f64; n_states];
    let next_sweep = |u_prev: &mut Vec<f64>, u_next: &mut Vec<f64>| match order {
        Some(order) => order.reorder_values(u_next, u_prev),
        None => std::mem::swap(u_prev, u_next),
    };
    let started = Instant::now();
    for iteration in 0..options.warm_start_iterations {
        let t = Instant::now();
        sweep(
            mdp,
            cache,
            &chunks,
            chunk_states,
            0,
            options.discount,
            &u_prev,
            &mut u_next,
            None,
        );
        next_sweep(&mut u_prev, &mut u_next);
        observer.warm_start_done(&LayerProgress {
            index: iteration,
            total: options.warm_start_iterations,
            tau: f64::NAN,
            states: n_states,
            updates: updates_per_sweep,
            elapsed: t.elapsed(),
        });
    }
    let warm_start_elapsed = started.elapsed();

    let n_tau = options.tau_values.len();
    let per_layer = n_states * n_actions;
    let mut values = vec![0.0f32; n_tau * per_layer];
    let started = Instant::now();
    for (tau_index, q_layer) in values.chunks_mut(per_layer).enumerate() {
        let t = Instant::now();
        sweep(
            mdp,
            cache,
            &chunks,
            chunk_states,
            tau_index,
            options.discount,
            &u_prev,
            &mut u_next,
            Some(q_layer),
        );
        next_sweep(&mut u_prev, &mut u_next);
        observer.layer_done(&LayerProgress {
            index: tau_index,
            total: n_tau,
            tau: options.tau_values[tau_index],
            states: n_states,
            updates: updates_per_sweep,
            elapsed: t.elapsed(),
        });
    }
    let layers_elapsed = started.elapsed();
    let sweeps = (options.warm_start_iterations + n_tau) as u64;
    let updates = updates_per_sweep * sweeps;
    let backup_seconds = (warm_start_elapsed + layers_elapsed).as_secs_f64();
    let header = TableHeader {
        state_grid: grid.clone(),
        action_names: mdp.action_names().to_vec(),
        tau_values: options.tau_values.clone(),
        logic_hash: 0,
        metadata: String::new(),
    };
    let table = QTable::new(header, values)?;
    Ok(Solution {
        table,
        stats: SolveStats {
            structure,
            estimate,
            warm_start_elapsed,
            layers_elapsed,
            updates,
            updates_per_second: if backup_seconds > 0.0 {
                updates as f64 / backup_seconds
            } else {
                0.0
            },
            threads: rayon::current_num_threads(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Axis;

    /// The solver's value order is a permutation that puts the moved axis innermost, the values
    /// land where the rewritten corners and offsets read them, and it is chosen only when the
    /// actions move one axis that is not already innermost.
    #[test]
    fn the_value_order_puts_the_moved_axis_innermost() {
        let grid = RectilinearGrid::new(vec![
            Axis::continuous("x", vec![0.0, 1.0, 2.0]).unwrap(),
            Axis::continuous("y", vec![0.0, 1.0]).unwrap(),
            Axis::discrete("prev", 4).unwrap(),
            Axis::continuous("z", vec![0.0, 1.0, 5.0]).unwrap(),
        ])
        .unwrap();
        let order = InnermostAxis { stride: 6, size: 4 };
        let n = grid.len();
        let mut seen = vec![false; n];
        for i in 0..n {
            let p = order.position(i);
            assert!(!seen[p], "position {p} taken twice");
            seen[p] = true;
        }
        // Grid index x + 3 y + 6 prev + 24 z moves to 24 z + 4 (x + 3 y) + prev: `prev`
        // innermost within each z block.
        assert_eq!(order.position(1 + 3 + 6 * 2 + 24), 24 + (1 + 3) * 4 + 2);
        let grid_order: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let mut reordered = vec![f64::NAN; n];
        order.reorder_values(&grid_order, &mut reordered);
        for i in 0..n {
            assert_eq!(reordered[order.position(i)], i as f64);
        }

        // A chunk of two shared rows whose actions move `prev` (offsets 0, 6, 12, 18 from a row
        // at prev 0): chosen, and rewritten so each action reads the same value as before.
        let chunk = |offsets: Vec<i64>| Chunk {
            first_state: 0,
            states: 2,
            row_starts: vec![0, 2, 3],
            corners: vec![1, 4, 27],
            weights: vec![0.5, 0.5, 1.0],
            offsets: ActionOffsets::PerAction(offsets),
            layer0_rewards: Vec::new(),
            steady_rewards: Vec::new(),
        };
        let moved_prev = chunk(vec![0, 6, 12, 18]);
        assert_eq!(
            InnermostAxis::for_chunks(&grid, std::slice::from_ref(&moved_prev), 4),
            Some(order)
        );
        let mut rewritten = chunk(vec![0, 6, 12, 18]);
        order.reorder_chunk(&mut rewritten, 4);
        for local in 0..2 {
            for action in 0..4 {
                let (row, before) = moved_prev.row_of(local, action, 4);
                let (_, after) = rewritten.row_of(local, action, 4);
                for k in moved_prev.row_starts[row]..moved_prev.row_starts[row + 1] {
                    let k = k as usize;
                    let read_before = (i64::from(moved_prev.corners[k]) + before) as usize;
                    let read_after = (i64::from(rewritten.corners[k]) + after) as usize;
                    assert_eq!(reordered[read_after], grid_order[read_before]);
                }
            }
        }
        // Actions that move a continuous axis too (offset 1 moves x), or nothing: grid order.
        assert_eq!(
            InnermostAxis::for_chunks(&grid, &[chunk(vec![0, 7, 12, 18])], 4),
            None
        );
        assert_eq!(
            InnermostAxis::for_chunks(&grid, &[chunk(vec![0; 4])], 4),
            None
        );
        // A row whose corners sit at different `prev` indices (here 0 and 1): one linear offset
        // could carry into `z` for one and not the other, so grid order is kept.
        let mut mixed = chunk(vec![0, 6, 12, 18]);
        mixed.corners[1] = 4 + 6;
        assert_eq!(InnermostAxis::for_chunks(&grid, &[mixed], 4), None);
    }

    /// The dense merge gives the corner index's rows bit for bit: same corners, same order,
    /// same f32 weights, on rows that wrap around an angle axis, sit on cut points, have
    /// zero-probability samples, or are too spread out for the box (then it declines).
    #[test]
    fn dense_merge_equals_the_corner_index_bitwise() {
        let pi = std::f64::consts::PI;
        let grid = RectilinearGrid::new(vec![
            Axis::continuous("r", vec![0.0, 250.0, 500.0, 510.0, 1000.0, 4000.0]).unwrap(),
            Axis::linspace("theta", -pi, pi, 13).unwrap(),
            Axis::continuous("v", vec![200.0]).unwrap(),
            Axis::linspace("psi", -pi, pi, 9).unwrap(),
            Axis::discrete("prev", 3).unwrap(),
        ])
        .unwrap();
        let mut seed = 0x1234_5678_9abc_def0u64;
        let mut uniform = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut b = RowBuilder::new();
        let (mut dense_rows, mut declined) = (0, 0);
        for row in 0..3000 {
            b.samples.clear();
            let n = 1 + row % 9;
            let spread = [0.02, 0.3, 3.0][row % 3];
            let centre = [uniform() * 4200.0 - 100.0, (uniform() * 2.0 - 1.0) * pi];
            for k in 0..n {
                let mut point = [0.0; MAX_AXES];
                point[0] = centre[0] + (uniform() - 0.5) * 1000.0 * spread;
                // Angles wrap: near +-pi the samples touch both ends of the axis.
                let t = centre[1] + (uniform() - 0.5) * spread;
                point[1] = if t > pi {
                    t - 2.0 * pi
                } else if t < -pi {
                    t + 2.0 * pi
                } else {
                    t
                };
                point[2] = 200.0;
                // Some samples exactly on cut points (single corners on that axis).
                point[3] = if k % 3 == 0 {
                    pi / 4.0
                } else {
                    (uniform() * 2.0 - 1.0) * pi
                };
                point[4] = (row % 3) as f64;
                let weight = if k == 1 && row % 5 == 0 {
                    0.0
                } else {
                    1.0 / n as f64
                };
                b.samples.push(SuccessorSample { weight, point });
            }
            let (mut c1, mut w1, mut c2, mut w2) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            b.merge_row_indexed(&grid, row, 0, &mut c1, &mut w1)
                .unwrap();
            match b.merge_row_dense(&grid, row, 0, &mut c2, &mut w2).unwrap() {
                Some(len) => {
                    dense_rows += 1;
                    assert_eq!(len, c2.len());
                    assert_eq!(c1, c2, "row {row}");
                    let bits = |w: &[f32]| w.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&w1), bits(&w2), "row {row}");
                }
                None => {
                    declined += 1;
                    assert!(
                        c2.is_empty() && w2.is_empty(),
                        "declined rows write nothing"
                    );
                }
            }
            // The box is left all zero for the next row.
            assert!(b.dense.iter().all(|&x| x == 0.0), "row {row}");
        }
        assert!(
            dense_rows > 1000 && declined > 0,
            "{dense_rows} dense, {declined} declined"
        );
    }
}
