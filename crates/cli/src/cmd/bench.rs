//! `casx bench`: measure interpolation and solver throughput (`casx_mdp::bench`).

use clap::Args;

/// Arguments of `casx bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Print one JSON object (keys `interp_3d_ns`, `interp_5d_ns`, `interp_6d_ns`,
    /// `backup_updates_per_s_per_core`, `streaming_updates_per_s_per_core`,
    /// `streaming_cached_to_in_memory_ratio`, ...) instead of text.
    #[arg(long)]
    pub json: bool,
    /// A fast run (a few seconds): fewer lookups and repeats, a smaller backup grid.
    #[arg(long)]
    pub quick: bool,
    /// Instead of benchmarking: write the successor structure and rewards of `--logic` as `.npy`
    /// CSR arrays per action into DIR (for `scripts/bench_numpy_solve.py`).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["json", "quick"])]
    pub export_mdp: Option<std::path::PathBuf>,
    /// The logic `--export-mdp` exports.
    #[arg(
        long,
        value_name = "NAME|FILE.toml",
        default_value = "hcas-v6",
        requires = "export_mdp"
    )]
    pub logic: String,
}

/// Run `casx bench`.
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    if let Some(dir) = &args.export_mdp {
        let config = casx_logics::presets::load(&args.logic)?;
        let started = std::time::Instant::now();
        let summary = casx_logics::sharded::export_structure(&config, dir)?;
        crate::outln!(
            "exported {}: {} states x {} actions, {} successor entries per action, {} reward layers, {:.2} GB in {:.1} s -> {}",
            config.name(),
            summary.n_states,
            summary.n_actions,
            summary.entries.first().copied().unwrap_or(0),
            summary.reward_layers,
            summary.bytes as f64 * 1e-9,
            started.elapsed().as_secs_f64(),
            dir.display()
        )?;
        return Ok(());
    }
    let report = casx_mdp::bench::run(args.quick)?;
    let clock = if casx_mdp::bench::uses_thread_cpu_time() {
        "thread_cpu"
    } else {
        "wall"
    };
    let b = &report.backup;
    // The sharded solve's streaming backup (rows built per chunk and step) against the in-memory
    // backup (rows built once), side by side on the same chunks of the `speed` preset.
    let streaming_logic = if args.quick { "speed-quick" } else { "speed" };
    let config = casx_logics::presets::load(streaming_logic)?;
    let (sample, _) = casx_logics::sharded::plan(&config, if args.quick { 4 } else { 16 }, 1)?;
    let in_memory_rate = sample.updates_per_state / sample.backup_seconds_per_state;
    let streaming_rate = sample.updates_per_state / sample.streaming_seconds_per_state();
    // The same chunks read back from a rows cache file (a later step of a worker with
    // `--rows-cache`), and that averaged with the first step's build over a whole solve.
    let cached_rate = sample.updates_per_state / sample.cached_backup_seconds_per_state;
    let amortised_rate = sample.updates_per_state / sample.amortised_cached_seconds_per_state;
    if args.json {
        let out = serde_json::json!({
            "interp_3d_ns": report.interp_3d.median_ns,
            "interp_5d_ns": report.interp_5d.median_ns,
            "interp_6d_ns": report.interp_6d.median_ns,
            "interp_6d_batch_ns": report.interp_6d_batch.median_ns,
            "interp_6d_huge_pages_ns": report.interp_6d_huge_pages.median_ns,
            "interp_6d_in_cache_ns": report.interp_6d_in_cache.median_ns,
            "memory_floor_6d_ns": report.memory_floor_6d.floor_ns,
            "memory_floor_6d_huge_pages_ns": report.memory_floor_6d_huge_pages.floor_ns,
            "random_line_ns": report.memory_floor_6d.median_ns_per_line,
            "interp_6d_lines_per_lookup": report.memory_floor_6d.lines_per_lookup,
            "interp_3d_wall_ns": report.interp_3d.median_wall_ns,
            "interp_5d_wall_ns": report.interp_5d.median_wall_ns,
            "interp_6d_wall_ns": report.interp_6d.median_wall_ns,
            "interp_points_per_axis": report.interp_6d.points_per_axis,
            "interp_lookups": report.interp_6d.lookups,
            "interp_repeats": report.interp_6d.repeats,
            "backup_updates_per_s_per_core": b.median_updates_per_s,
            "backup_ns_per_state": b.median_ns_per_state,
            "backup_states": b.states,
            "backup_actions": b.actions,
            "backup_successors": b.successors,
            "backup_entries_per_row": b.entries_per_row,
            "backup_structure_seconds": b.structure_seconds,
            "streaming_logic": streaming_logic,
            "streaming_sample_states": sample.states,
            "streaming_updates_per_s_per_core": streaming_rate,
            "streaming_in_memory_updates_per_s_per_core": in_memory_rate,
            "streaming_to_in_memory_ratio": streaming_rate / in_memory_rate,
            "streaming_clock": clock,
            "streaming_build_s_per_state": sample.build_seconds_per_state,
            "streaming_backup_s_per_state": sample.streaming_backup_seconds_per_state,
            "in_memory_backup_s_per_state": sample.backup_seconds_per_state,
            "streaming_cached_updates_per_s_per_core": cached_rate,
            "streaming_cached_to_in_memory_ratio": cached_rate / in_memory_rate,
            "streaming_cached_backup_s_per_state": sample.cached_backup_seconds_per_state,
            "streaming_cache_build_s_per_state": sample.cache_build_seconds_per_state,
            "streaming_cached_amortised_updates_per_s_per_core": amortised_rate,
            "streaming_cached_amortised_to_in_memory_ratio": amortised_rate / in_memory_rate,
            "streaming_rows_cache_bytes_per_state": sample.rows_cache_bytes_per_state,
            "clock": clock,
            "quick": args.quick,
        });
        crate::outln!("{}", serde_json::to_string_pretty(&out)?)?;
        return Ok(());
    }
    crate::outln!(
        "multilinear interpolation, 15 cut points per axis, f32 values, random points, 1 thread"
    )?;
    crate::outln!("(median ns per lookup, {clock} clock; wall clock in parentheses)")?;
    for f in [&report.interp_3d, &report.interp_5d, &report.interp_6d] {
        crate::outln!(
            "  {}-D {:>9.1} ns  ({:.1} ns wall)",
            f.dims,
            f.median_ns,
            f.median_wall_ns
        )?;
    }
    crate::outln!(
        "  6-D batch {:>5.1} ns  ({:.1} ns wall)",
        report.interp_6d_batch.median_ns,
        report.interp_6d_batch.median_wall_ns
    )?;
    let floor = &report.memory_floor_6d;
    crate::outln!(
        "  6-D on a 5^6 grid that fits in cache {:.1} ns; memory floor of a 15^6 lookup {:.1} ns \
         ({:.2} random cache lines x {:.1} ns; {:.1} ns on huge pages)",
        report.interp_6d_in_cache.median_ns,
        floor.floor_ns,
        floor.lines_per_lookup,
        floor.median_ns_per_line,
        report.memory_floor_6d_huge_pages.floor_ns
    )?;
    crate::outln!(
        "backup: 5-D grid of {} states, {} actions, {} successors, {:.1} corners per row after merging",
        b.states,
        b.actions,
        b.successors,
        b.entries_per_row
    )?;
    crate::outln!(
        "  {:.3e} successor-corner updates per second per core ({:.1} ns per state and layer)",
        b.median_updates_per_s,
        b.median_ns_per_state
    )?;
    crate::outln!(
        "streaming backup ({streaming_logic}, {} states, 1 thread, {clock} clock): {:.3e} updates/s per core, in-memory backup of the same rows {:.3e} ({:.1}%)",
        sample.states,
        streaming_rate,
        in_memory_rate,
        100.0 * streaming_rate / in_memory_rate
    )?;
    crate::outln!(
        "  with a rows cache: {:.3e} updates/s per core reading the rows back ({:.1}% of in-memory), {:.3e} over a whole solve with the first step's build ({:.1}%); {:.0} bytes of cache per state",
        cached_rate,
        100.0 * cached_rate / in_memory_rate,
        amortised_rate,
        100.0 * amortised_rate / in_memory_rate,
        sample.rows_cache_bytes_per_state
    )?;
    Ok(())
}
