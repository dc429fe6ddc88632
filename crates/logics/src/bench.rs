//! `casx bench`'s throughput figures: the mdp crate's interpolation and backup figures
//! (`casx_mdp::bench`) and the sharded solve's streaming backup against the in-memory backup on
//! the same chunks of the `speed` preset, as one flat record (its fields are the JSON keys) and
//! its text.

use crate::error::{LogicsError, Result};
use serde::Serialize;

/// One `casx bench` run's figures (nanoseconds per lookup, updates per second per core).
#[derive(Debug, Clone, Serialize)]
pub struct Throughput {
    /// Median ns per 3-D lookup (on `clock`).
    pub interp_3d_ns: f64,
    /// Median ns per 5-D lookup.
    pub interp_5d_ns: f64,
    /// Median ns per 6-D lookup.
    pub interp_6d_ns: f64,
    /// Median ns per 6-D lookup in batches.
    pub interp_6d_batch_ns: f64,
    /// Median ns per 6-D lookup with the table on huge pages.
    pub interp_6d_huge_pages_ns: f64,
    /// Median ns per 6-D lookup on a 5^6 grid that fits in cache.
    pub interp_6d_in_cache_ns: f64,
    /// The memory floor of a 15^6 lookup (its random cache lines).
    pub memory_floor_6d_ns: f64,
    /// The same floor on huge pages.
    pub memory_floor_6d_huge_pages_ns: f64,
    /// Median ns per random cache line.
    pub random_line_ns: f64,
    /// Random cache lines per 6-D lookup.
    pub interp_6d_lines_per_lookup: f64,
    /// Median wall ns per 3-D lookup.
    pub interp_3d_wall_ns: f64,
    /// Median wall ns per 5-D lookup.
    pub interp_5d_wall_ns: f64,
    /// Median wall ns per 6-D lookup.
    pub interp_6d_wall_ns: f64,
    /// Median wall ns per 6-D lookup in batches (text only).
    #[serde(skip)]
    pub interp_6d_batch_wall_ns: f64,
    /// Cut points per axis of the lookup grids.
    pub interp_points_per_axis: usize,
    /// Lookups per repeat.
    pub interp_lookups: usize,
    /// Repeats (the medians are over them).
    pub interp_repeats: usize,
    /// In-memory backup: successor-corner updates per second per core.
    pub backup_updates_per_s_per_core: f64,
    /// In-memory backup: ns per state and layer.
    pub backup_ns_per_state: f64,
    /// The backup grid's states.
    pub backup_states: usize,
    /// Its actions.
    pub backup_actions: usize,
    /// Its successors per state and action.
    pub backup_successors: usize,
    /// Corners per successor row after merging.
    pub backup_entries_per_row: f64,
    /// Seconds to build the successor structure.
    pub backup_structure_seconds: f64,
    /// The preset the streaming figures are measured on (`speed`, `speed-quick` when quick).
    pub streaming_logic: &'static str,
    /// States of the sampled chunks.
    pub streaming_sample_states: usize,
    /// Streaming backup (rows built per chunk and step): updates per second per core.
    pub streaming_updates_per_s_per_core: f64,
    /// The in-memory backup of the same rows.
    pub streaming_in_memory_updates_per_s_per_core: f64,
    /// Streaming over in-memory.
    pub streaming_to_in_memory_ratio: f64,
    /// The streaming figures' clock.
    pub streaming_clock: &'static str,
    /// Seconds per state to build its rows.
    pub streaming_build_s_per_state: f64,
    /// Seconds per state of the streaming backup.
    pub streaming_backup_s_per_state: f64,
    /// Seconds per state of the in-memory backup.
    pub in_memory_backup_s_per_state: f64,
    /// Rows read back from a rows cache: updates per second per core.
    pub streaming_cached_updates_per_s_per_core: f64,
    /// Cached over in-memory.
    pub streaming_cached_to_in_memory_ratio: f64,
    /// Seconds per state of the cached backup.
    pub streaming_cached_backup_s_per_state: f64,
    /// Seconds per state to write the rows cache.
    pub streaming_cache_build_s_per_state: f64,
    /// The cached backup averaged with the first step's build over a whole solve.
    pub streaming_cached_amortised_updates_per_s_per_core: f64,
    /// That over in-memory.
    pub streaming_cached_amortised_to_in_memory_ratio: f64,
    /// Rows-cache bytes per state.
    pub streaming_rows_cache_bytes_per_state: f64,
    /// `thread_cpu` when per-thread CPU time is available, else `wall`.
    pub clock: &'static str,
    /// A fast run: fewer lookups and repeats, a smaller backup grid and preset.
    pub quick: bool,
}

/// Measures the figures (a few seconds when `quick`, about a minute otherwise).
pub fn throughput(quick: bool) -> Result<Throughput> {
    let report = casx_mdp::bench::run(quick).map_err(|e| LogicsError::Mdp {
        context: "benchmarking".into(),
        message: e.to_string(),
    })?;
    let clock = if casx_mdp::bench::uses_thread_cpu_time() {
        "thread_cpu"
    } else {
        "wall"
    };
    let b = &report.backup;
    // The sharded solve's streaming backup (rows built per chunk and step) against the in-memory
    // backup (rows built once), side by side on the same chunks of the `speed` preset.
    let streaming_logic = if quick { "speed-quick" } else { "speed" };
    let config = crate::presets::load(streaming_logic)?;
    let (sample, _) = crate::sharded::plan(&config, if quick { 4 } else { 16 }, 1)?;
    let in_memory_rate = sample.updates_per_state / sample.backup_seconds_per_state;
    let streaming_rate = sample.updates_per_state / sample.streaming_seconds_per_state();
    // The same chunks read back from a rows cache file (a later step of a worker with
    // `--rows-cache`), and that averaged with the first step's build over a whole solve.
    let cached_rate = sample.updates_per_state / sample.cached_backup_seconds_per_state;
    let amortised_rate = sample.updates_per_state / sample.amortised_cached_seconds_per_state;
    Ok(Throughput {
        interp_3d_ns: report.interp_3d.median_ns,
        interp_5d_ns: report.interp_5d.median_ns,
        interp_6d_ns: report.interp_6d.median_ns,
        interp_6d_batch_ns: report.interp_6d_batch.median_ns,
        interp_6d_huge_pages_ns: report.interp_6d_huge_pages.median_ns,
        interp_6d_in_cache_ns: report.interp_6d_in_cache.median_ns,
        memory_floor_6d_ns: report.memory_floor_6d.floor_ns,
        memory_floor_6d_huge_pages_ns: report.memory_floor_6d_huge_pages.floor_ns,
        random_line_ns: report.memory_floor_6d.median_ns_per_line,
        interp_6d_lines_per_lookup: report.memory_floor_6d.lines_per_lookup,
        interp_3d_wall_ns: report.interp_3d.median_wall_ns,
        interp_5d_wall_ns: report.interp_5d.median_wall_ns,
        interp_6d_wall_ns: report.interp_6d.median_wall_ns,
        interp_6d_batch_wall_ns: report.interp_6d_batch.median_wall_ns,
        interp_points_per_axis: report.interp_6d.points_per_axis,
        interp_lookups: report.interp_6d.lookups,
        interp_repeats: report.interp_6d.repeats,
        backup_updates_per_s_per_core: b.median_updates_per_s,
        backup_ns_per_state: b.median_ns_per_state,
        backup_states: b.states,
        backup_actions: b.actions,
        backup_successors: b.successors,
        backup_entries_per_row: b.entries_per_row,
        backup_structure_seconds: b.structure_seconds,
        streaming_logic,
        streaming_sample_states: sample.states,
        streaming_updates_per_s_per_core: streaming_rate,
        streaming_in_memory_updates_per_s_per_core: in_memory_rate,
        streaming_to_in_memory_ratio: streaming_rate / in_memory_rate,
        streaming_clock: clock,
        streaming_build_s_per_state: sample.build_seconds_per_state,
        streaming_backup_s_per_state: sample.streaming_backup_seconds_per_state,
        in_memory_backup_s_per_state: sample.backup_seconds_per_state,
        streaming_cached_updates_per_s_per_core: cached_rate,
        streaming_cached_to_in_memory_ratio: cached_rate / in_memory_rate,
        streaming_cached_backup_s_per_state: sample.cached_backup_seconds_per_state,
        streaming_cache_build_s_per_state: sample.cache_build_seconds_per_state,
        streaming_cached_amortised_updates_per_s_per_core: amortised_rate,
        streaming_cached_amortised_to_in_memory_ratio: amortised_rate / in_memory_rate,
        streaming_rows_cache_bytes_per_state: sample.rows_cache_bytes_per_state,
        clock,
        quick,
    })
}

impl std::fmt::Display for Throughput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let clock = self.clock;
        writeln!(
            f,
            "multilinear interpolation, 15 cut points per axis, f32 values, random points, 1 thread"
        )?;
        writeln!(
            f,
            "(median ns per lookup, {clock} clock; wall clock in parentheses)"
        )?;
        for (dims, ns, wall) in [
            (3, self.interp_3d_ns, self.interp_3d_wall_ns),
            (5, self.interp_5d_ns, self.interp_5d_wall_ns),
            (6, self.interp_6d_ns, self.interp_6d_wall_ns),
        ] {
            writeln!(f, "  {dims}-D {ns:>9.1} ns  ({wall:.1} ns wall)")?;
        }
        writeln!(
            f,
            "  6-D batch {:>5.1} ns  ({:.1} ns wall)",
            self.interp_6d_batch_ns, self.interp_6d_batch_wall_ns
        )?;
        writeln!(
            f,
            "  6-D on a 5^6 grid that fits in cache {:.1} ns; memory floor of a 15^6 lookup {:.1} ns \
             ({:.2} random cache lines x {:.1} ns; {:.1} ns on huge pages)",
            self.interp_6d_in_cache_ns,
            self.memory_floor_6d_ns,
            self.interp_6d_lines_per_lookup,
            self.random_line_ns,
            self.memory_floor_6d_huge_pages_ns
        )?;
        writeln!(
            f,
            "backup: 5-D grid of {} states, {} actions, {} successors, {:.1} corners per row after merging",
            self.backup_states,
            self.backup_actions,
            self.backup_successors,
            self.backup_entries_per_row
        )?;
        writeln!(
            f,
            "  {:.3e} successor-corner updates per second per core ({:.1} ns per state and layer)",
            self.backup_updates_per_s_per_core, self.backup_ns_per_state
        )?;
        writeln!(
            f,
            "streaming backup ({}, {} states, 1 thread, {clock} clock): {:.3e} updates/s per core, in-memory backup of the same rows {:.3e} ({:.1}%)",
            self.streaming_logic,
            self.streaming_sample_states,
            self.streaming_updates_per_s_per_core,
            self.streaming_in_memory_updates_per_s_per_core,
            100.0 * self.streaming_to_in_memory_ratio
        )?;
        write!(
            f,
            "  with a rows cache: {:.3e} updates/s per core reading the rows back ({:.1}% of in-memory), {:.3e} over a whole solve with the first step's build ({:.1}%); {:.0} bytes of cache per state",
            self.streaming_cached_updates_per_s_per_core,
            100.0 * self.streaming_cached_to_in_memory_ratio,
            self.streaming_cached_amortised_updates_per_s_per_core,
            100.0 * self.streaming_cached_amortised_to_in_memory_ratio,
            self.streaming_rows_cache_bytes_per_state
        )
    }
}
