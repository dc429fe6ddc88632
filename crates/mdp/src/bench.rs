//! Throughput measurements behind `casx bench` (the criterion benches in `benches/` measure the
//! same workloads). Nothing here prints: every function returns its figures.
//!
//! - Interpolation: a `k`-D grid of 15 evenly spaced cut points per axis holding f32 values,
//!   random points strictly inside the grid (so every lookup has `2^k` corners), one thread;
//!   nanoseconds per lookup, median over repeats. The 6-D lookup is also timed on a 5^6 grid
//!   that stays in cache (the arithmetic alone).
//! - Memory floor: independent loads of random 64-byte cache lines of the 15^6 values (one
//!   thread), and the number of distinct lines one 6-D lookup reads. Their product is the least
//!   time a lookup can take on the machine whatever the order of its loads: a random 6-D lookup
//!   on a table far beyond cache is bound by how many cache misses one core sustains per second.
//! - Backup: one layer of a synthetic 5-D MDP (`r`-like, `theta`-like and `psi`-like axes moved
//!   off the grid by each sample, two speed-like axes that stay on their cut points, as in
//!   HorizontalCAS), 3 actions, 9 weighted successor samples per (state, action), rows per
//!   action; successor-corner multiply-adds per second on one thread, median over sweeps.

use std::hint::black_box;
use std::time::Instant;

use crate::error::MdpError;
use crate::grid::{Axis, RectilinearGrid};
use crate::model::{ActionSpace, MAX_AXES, Reward, StateSpace, SuccessorSample, Transition};
use crate::solver::{LayerProgress, SolveObserver, SolveOptions, solve};

/// Figures of one interpolation benchmark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterpFigure {
    /// Number of axes.
    pub dims: usize,
    /// Cut points per axis.
    pub points_per_axis: usize,
    /// Median nanoseconds per lookup, on-CPU time of the thread where the OS reports it (Linux),
    /// so that a busy machine does not inflate the figure; wall time otherwise.
    pub median_ns: f64,
    /// Fastest repeat, nanoseconds per lookup (same clock as `median_ns`).
    pub min_ns: f64,
    /// Median nanoseconds per lookup in wall time.
    pub median_wall_ns: f64,
    /// Lookups per repeat.
    pub lookups: usize,
    /// Repeats.
    pub repeats: usize,
}

/// The memory floor under a lookup on a table far beyond cache (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MemoryFloorFigure {
    /// Size of the values read, in bytes.
    pub bytes: usize,
    /// `true` when the values were in a mapping advised to use transparent huge pages (Linux).
    pub huge_pages: bool,
    /// Median nanoseconds per independent load of a random 64-byte cache line (same clock as
    /// [`InterpFigure::median_ns`]).
    pub median_ns_per_line: f64,
    /// Mean number of distinct 64-byte cache lines one lookup reads (its corners), over the
    /// benchmark's points.
    pub lines_per_lookup: f64,
    /// `lines_per_lookup * median_ns_per_line`: what the lookup's loads cost at the core's
    /// random-line throughput. Reordering, grouping or prefetching the loads does not go much
    /// below it; only reading fewer lines does.
    pub floor_ns: f64,
    /// Loads per repeat.
    pub loads: usize,
    /// Repeats.
    pub repeats: usize,
}

/// Figures of the backup benchmark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BackupFigure {
    /// States of the 5-D grid.
    pub states: usize,
    /// Actions.
    pub actions: usize,
    /// Successor samples per (state, action).
    pub successors: usize,
    /// Mean stored (corner, weight) entries per row after merging duplicates.
    pub entries_per_row: f64,
    /// Median successor-corner updates per second on one thread.
    pub median_updates_per_s: f64,
    /// Median nanoseconds per state and layer (all actions).
    pub median_ns_per_state: f64,
    /// Seconds to build the successor structure (one thread).
    pub structure_seconds: f64,
    /// Sweeps measured.
    pub sweeps: usize,
}

/// Every figure `casx bench` reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchReport {
    /// 3-D interpolation.
    pub interp_3d: InterpFigure,
    /// 5-D interpolation.
    pub interp_5d: InterpFigure,
    /// 6-D interpolation (target: at most 150 ns) through [`RectilinearGrid::interpolate`], one
    /// call per point: the fastest public API on random points (the batch API is the same loop).
    pub interp_6d: InterpFigure,
    /// 6-D interpolation through the batch API.
    pub interp_6d_batch: InterpFigure,
    /// 6-D interpolation with the values on transparent huge pages.
    pub interp_6d_huge_pages: InterpFigure,
    /// 6-D interpolation on a 5^6 grid (61 KB, stays in cache): the lookup's arithmetic alone.
    pub interp_6d_in_cache: InterpFigure,
    /// Memory floor under the 6-D lookup, values in a `Vec` (4 KiB pages).
    pub memory_floor_6d: MemoryFloorFigure,
    /// Memory floor under the 6-D lookup, values on transparent huge pages.
    pub memory_floor_6d_huge_pages: MemoryFloorFigure,
    /// Backup throughput.
    pub backup: BackupFigure,
}

/// SplitMix64: a tiny deterministic generator for benchmark inputs (no `rand` dependency).
#[derive(Debug, Clone)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// On-CPU time of the calling thread in nanoseconds (Linux `/proc/thread-self/schedstat`), so
/// that figures measured on a busy machine count only the time the benchmark actually ran.
/// `None` where unavailable; callers then fall back to wall time.
fn thread_cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// A stopwatch that prefers the thread's on-CPU time and also records wall time.
pub(crate) struct Stopwatch {
    wall: Instant,
    cpu: Option<u64>,
}

impl Stopwatch {
    pub(crate) fn start() -> Self {
        Self {
            cpu: thread_cpu_ns(),
            wall: Instant::now(),
        }
    }

    /// `(seconds on CPU if known else wall seconds, wall seconds)`.
    pub(crate) fn stop(&self) -> (f64, f64) {
        let wall = self.wall.elapsed().as_secs_f64();
        let cpu = match (self.cpu, thread_cpu_ns()) {
            (Some(a), Some(b)) if b > a => Some((b - a) as f64 * 1e-9),
            _ => None,
        };
        (cpu.unwrap_or(wall), wall)
    }
}

/// `true` when figures are on-CPU time (see [`InterpFigure::median_ns`]).
pub fn uses_thread_cpu_time() -> bool {
    thread_cpu_ns().is_some()
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

fn single_thread_pool() -> Result<rayon::ThreadPool, MdpError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| MdpError::InvalidOption {
            option: "threads",
            reason: format!("cannot build a 1-thread pool: {e}"),
        })
}

/// The interpolation workload: a `dims`-D grid of `points_per_axis` cut points `0, 1, ...` per
/// axis (the first axis scaled to ft-like values, the others not, so both magnitudes occur), f32
/// values, and `lookups` random points strictly inside it.
pub fn interp_workload(
    dims: usize,
    points_per_axis: usize,
    lookups: usize,
    seed: u64,
) -> Result<(RectilinearGrid, Vec<f32>, Vec<f64>), MdpError> {
    let axes = (0..dims)
        .map(|d| {
            let scale = if d == 0 { 1000.0 } else { 1.0 };
            Axis::continuous(
                format!("x{d}"),
                (0..points_per_axis)
                    .map(|i| i as f64 * scale)
                    .collect::<Vec<_>>(),
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let grid = RectilinearGrid::new(axes)?;
    let mut rng = SplitMix64(seed);
    let values = (0..grid.len()).map(|_| rng.next_f64() as f32).collect();
    let mut points = Vec::with_capacity(lookups * dims);
    for _ in 0..lookups {
        for d in 0..dims {
            let hi = grid
                .axis(d)
                .cuts()
                .expect("continuous")
                .last()
                .copied()
                .unwrap_or(0.0);
            // Strictly inside: never exactly on a cut point in practice.
            points.push(hi * (0.001 + 0.998 * rng.next_f64()));
        }
    }
    Ok((grid, values, points))
}

/// How the interpolation benchmark calls the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InterpMode {
    /// One [`RectilinearGrid::interpolate`] call per point, values in a `Vec` (4 KiB pages).
    Single,
    /// One [`RectilinearGrid::interpolate_batch`] call for all points.
    Batch,
    /// As `Single`, with the values in an anonymous mapping advised to use transparent huge
    /// pages (Linux; elsewhere the same as `Single`): shows how much of a large table's lookup
    /// cost is TLB misses.
    SingleHugePages,
}

/// Median nanoseconds per single-threaded lookup on the [`interp_workload`] grid.
pub fn interp_ns(
    dims: usize,
    points_per_axis: usize,
    lookups: usize,
    repeats: usize,
    mode: InterpMode,
) -> Result<InterpFigure, MdpError> {
    let (grid, vec_values, points) =
        interp_workload(dims, points_per_axis, lookups, 0x5EED ^ dims as u64)?;
    let mut huge = None;
    if mode == InterpMode::SingleHugePages {
        huge = huge_page_copy(&vec_values);
    }
    let values: &[f32] = match &huge {
        Some((map, start)) => bytemuck::cast_slice(&map[*start..*start + 4 * vec_values.len()]),
        None => &vec_values,
    };
    let batch = mode == InterpMode::Batch;
    let mut out = vec![0.0; if batch { lookups } else { 0 }];
    // Warm-up pass: fault the pages in.
    let mut sink = 0.0;
    for p in points.chunks_exact(dims) {
        sink += grid.interpolate(values, p);
    }
    black_box(sink);
    let mut per_lookup = Vec::with_capacity(repeats);
    let mut per_lookup_wall = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        let t = Stopwatch::start();
        if batch {
            grid.interpolate_batch(black_box(values), &points, &mut out);
            black_box(&out);
        } else {
            let mut sum = 0.0;
            for p in points.chunks_exact(dims) {
                sum += grid.interpolate(black_box(values), p);
            }
            black_box(sum);
        }
        let (cpu, wall) = t.stop();
        per_lookup.push(cpu * 1e9 / lookups as f64);
        per_lookup_wall.push(wall * 1e9 / lookups as f64);
    }
    let min_ns = per_lookup.iter().copied().fold(f64::INFINITY, f64::min);
    Ok(InterpFigure {
        dims,
        points_per_axis,
        median_ns: median(&mut per_lookup),
        min_ns,
        median_wall_ns: median(&mut per_lookup_wall),
        lookups,
        repeats: repeats.max(1),
    })
}

/// Bytes per cache line assumed by the memory floor (x86-64 and most ARM cores).
const CACHE_LINE_BYTES: usize = 64;

/// The memory floor under a `dims`-D lookup on the [`interp_workload`] grid (see the module docs):
/// `loads` independent random cache-line loads per repeat, and the distinct lines of the
/// workload's first `min(lookups, 10_000)` lookups.
pub fn memory_floor(
    dims: usize,
    points_per_axis: usize,
    lookups: usize,
    loads: usize,
    repeats: usize,
    huge_pages: bool,
) -> Result<MemoryFloorFigure, MdpError> {
    let (grid, vec_values, points) =
        interp_workload(dims, points_per_axis, lookups, 0x5EED ^ dims as u64)?;
    let huge = if huge_pages {
        huge_page_copy(&vec_values)
    } else {
        None
    };
    let values: &[f32] = match &huge {
        Some((map, start)) => bytemuck::cast_slice(&map[*start..*start + 4 * vec_values.len()]),
        None => &vec_values,
    };
    let lines_per_lookup = distinct_lines_per_lookup(&grid, values, &points, 10_000);
    let per_line = CACHE_LINE_BYTES / size_of::<f32>();
    let lines = values.len() / per_line;
    // Warm-up pass: fault the pages in.
    black_box(values.iter().step_by(per_line).sum::<f32>());
    let mut ns_per_line = Vec::with_capacity(repeats);
    for repeat in 0..repeats.max(1) {
        let t = Stopwatch::start();
        black_box(random_line_loads(
            black_box(values),
            lines,
            per_line,
            loads,
            repeat as u64,
        ));
        let (cpu, _) = t.stop();
        ns_per_line.push(cpu * 1e9 / loads as f64);
    }
    let median_ns_per_line = median(&mut ns_per_line);
    Ok(MemoryFloorFigure {
        bytes: size_of_val(values),
        huge_pages: huge.is_some(),
        median_ns_per_line,
        lines_per_lookup,
        floor_ns: lines_per_lookup * median_ns_per_line,
        loads,
        repeats: repeats.max(1),
    })
}

/// Sum of `loads` values, one at the start of each of `loads` random cache lines: the loads are
/// independent (the addresses come from an LCG, not from the loaded values), so the core keeps
/// as many misses in flight as it can.
fn random_line_loads(
    values: &[f32],
    lines: usize,
    per_line: usize,
    loads: usize,
    seed: u64,
) -> f32 {
    let mut state = seed;
    let mut sum = 0.0f32;
    for _ in 0..loads {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let line = (((state >> 32) * lines as u64) >> 32) as usize;
        sum += values[line * per_line];
    }
    sum
}

/// Mean number of distinct cache lines (by address) holding the corners of the first
/// `max_lookups` lookups of `points`.
fn distinct_lines_per_lookup(
    grid: &RectilinearGrid,
    values: &[f32],
    points: &[f64],
    max_lookups: usize,
) -> f64 {
    let start = values.as_ptr() as usize;
    let mut interpolants = crate::grid::Interpolants::new();
    let mut lines = Vec::with_capacity(crate::grid::MAX_CORNERS);
    let mut total = 0usize;
    let mut count = 0usize;
    for point in points.chunks_exact(grid.dims()).take(max_lookups) {
        grid.interpolants(point, &mut interpolants);
        lines.clear();
        lines.extend(
            interpolants
                .indices()
                .iter()
                .map(|&i| (start + i * size_of::<f32>()) / CACHE_LINE_BYTES),
        );
        lines.sort_unstable();
        lines.dedup();
        total += lines.len();
        count += 1;
    }
    total as f64 / count.max(1) as f64
}

/// `values` copied into an anonymous mapping advised to use transparent huge pages, and the
/// 2 MiB-aligned byte offset where the copy starts.
#[cfg(target_os = "linux")]
fn huge_page_copy(values: &[f32]) -> Option<(memmap2::MmapMut, usize)> {
    const HUGE: usize = 2 << 20;
    let bytes = 4 * values.len();
    let mut map = memmap2::MmapMut::map_anon(bytes + HUGE).ok()?;
    map.advise(memmap2::Advice::HugePage).ok()?;
    let start = (map.as_ptr() as usize).next_multiple_of(HUGE) - map.as_ptr() as usize;
    let target: &mut [f32] = bytemuck::try_cast_slice_mut(&mut map[start..start + bytes]).ok()?;
    target.copy_from_slice(values);
    Some((map, start))
}

#[cfg(not(target_os = "linux"))]
fn huge_page_copy(_values: &[f32]) -> Option<(memmap2::MmapMut, usize)> {
    None
}

/// The synthetic 5-D MDP of the backup benchmark (see the module docs).
#[derive(Debug, Clone)]
pub struct BackupBenchMdp {
    grid: RectilinearGrid,
    actions: Vec<String>,
}

impl BackupBenchMdp {
    /// A grid of `n0 x n1 x n2 x 4 x 4` states.
    pub fn new(n0: usize, n1: usize, n2: usize) -> Result<Self, MdpError> {
        let line = |name: &str, n: usize, step: f64| {
            Axis::continuous(name, (0..n).map(|i| i as f64 * step).collect::<Vec<_>>())
        };
        let grid = RectilinearGrid::new(vec![
            line("a", n0, 100.0)?,
            line("b", n1, 0.1)?,
            line("c", n2, 0.1)?,
            line("v0", 4, 50.0)?,
            line("v1", 4, 50.0)?,
        ])?;
        Ok(Self {
            grid,
            actions: vec!["stay".into(), "up".into(), "down".into()],
        })
    }
}

impl StateSpace for BackupBenchMdp {
    fn state_grid(&self) -> &RectilinearGrid {
        &self.grid
    }
}

impl ActionSpace for BackupBenchMdp {
    fn action_names(&self) -> &[String] {
        &self.actions
    }
}

impl Transition for BackupBenchMdp {
    fn successors(&self, state: &[f64], action: usize, out: &mut Vec<SuccessorSample>) {
        let push = [0.0, 0.037, -0.041][action];
        for (i, (di, pi)) in [(0.0, 0.34), (0.023, 0.33), (-0.029, 0.33)]
            .into_iter()
            .enumerate()
        {
            for (dj, pj) in [(0.0, 0.34), (0.031, 0.33), (-0.017, 0.33)] {
                let mut point = [0.0; MAX_AXES];
                point[0] = state[0] - 37.0 - 13.0 * i as f64;
                point[1] = state[1] + push + di;
                point[2] = state[2] + dj - 0.5 * push;
                point[3] = state[3];
                point[4] = state[4];
                out.push(SuccessorSample {
                    weight: pi * pj,
                    point,
                });
            }
        }
    }
}

impl Reward for BackupBenchMdp {
    fn reward(&self, state: &[f64], action: usize, _tau_index: usize) -> f64 {
        let near = if state[0] < 500.0 { -1.0 } else { 0.0 };
        near - 1e-3 * action as f64
    }
}

#[derive(Default)]
struct SweepTimes {
    rates: Vec<f64>,
    ns_per_state: Vec<f64>,
    structure_seconds: f64,
    entries: u64,
    rows: usize,
}

impl SolveObserver for SweepTimes {
    fn structure_built(&mut self, info: &crate::solver::StructureInfo) {
        self.structure_seconds = info.elapsed.as_secs_f64();
        self.entries = info.entries;
        self.rows = info.rows;
    }
    fn warm_start_done(&mut self, p: &LayerProgress) {
        self.layer_done(p);
    }
    fn layer_done(&mut self, p: &LayerProgress) {
        let s = p.elapsed.as_secs_f64();
        self.rates.push(p.updates as f64 / s);
        self.ns_per_state.push(s * 1e9 / p.states as f64);
    }
}

/// Median single-thread successor-corner updates per second over `sweeps` backup sweeps of the
/// [`BackupBenchMdp`] with `n0 x n1 x n2 x 4 x 4` states.
pub fn backup_updates_per_s(
    n0: usize,
    n1: usize,
    n2: usize,
    sweeps: usize,
) -> Result<BackupFigure, MdpError> {
    let mdp = BackupBenchMdp::new(n0, n1, n2)?;
    let sweeps = sweeps.max(1);
    let mut options = SolveOptions::new(vec![0.0]);
    options.warm_start_iterations = sweeps - 1;
    let mut times = SweepTimes::default();
    single_thread_pool()?.install(|| solve(&mdp, &options, &mut times))?;
    Ok(BackupFigure {
        states: mdp.grid.len(),
        actions: mdp.actions.len(),
        successors: 9,
        entries_per_row: times.entries as f64 / times.rows as f64,
        median_updates_per_s: median(&mut times.rates),
        median_ns_per_state: median(&mut times.ns_per_state),
        structure_seconds: times.structure_seconds,
        sweeps,
    })
}

/// Run every benchmark. `quick` uses fewer lookups, a smaller backup grid and fewer repeats
/// (a few seconds instead of about half a minute).
pub fn run(quick: bool) -> Result<BenchReport, MdpError> {
    let (lookups, repeats) = if quick { (50_000, 3) } else { (400_000, 9) };
    let interp_3d = interp_ns(3, 15, lookups, repeats, InterpMode::Single)?;
    let interp_5d = interp_ns(5, 15, lookups, repeats, InterpMode::Single)?;
    let interp_6d = interp_ns(6, 15, lookups, repeats, InterpMode::Single)?;
    let interp_6d_batch = interp_ns(6, 15, lookups, repeats, InterpMode::Batch)?;
    let interp_6d_huge_pages = interp_ns(6, 15, lookups, repeats, InterpMode::SingleHugePages)?;
    let interp_6d_in_cache = interp_ns(6, 5, lookups, repeats, InterpMode::Single)?;
    let loads = 10 * lookups;
    let memory_floor_6d = memory_floor(6, 15, lookups, loads, repeats, false)?;
    let memory_floor_6d_huge_pages = memory_floor(6, 15, lookups, loads, repeats, true)?;
    let backup = if quick {
        backup_updates_per_s(12, 21, 21, 3)?
    } else {
        backup_updates_per_s(20, 31, 31, 7)?
    };
    Ok(BenchReport {
        interp_3d,
        interp_5d,
        interp_6d,
        interp_6d_batch,
        interp_6d_huge_pages,
        interp_6d_in_cache,
        memory_floor_6d,
        memory_floor_6d_huge_pages,
        backup,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Random points strictly inside a grid with 15 cut points on the first two axes and 2 on the
    /// other four: each 2 x 2 block of corners on the first two axes spans 17 consecutive f32
    /// (68 bytes, so exactly 2 cache lines wherever it starts), and the 16 blocks are at least
    /// 225 values (900 bytes) apart, so a lookup reads exactly 32 distinct lines.
    #[test]
    fn a_6d_lookup_reads_32_cache_lines() {
        let axes = (0..6)
            .map(|d| {
                let n = if d < 2 { 15 } else { 2 };
                Axis::continuous(format!("x{d}"), (0..n).map(f64::from).collect::<Vec<_>>())
            })
            .collect::<Result<Vec<_>, _>>()
            .unwrap();
        let grid = RectilinearGrid::new(axes).unwrap();
        let values = vec![0.0f32; grid.len()];
        let mut rng = SplitMix64(7);
        let points: Vec<f64> = (0..500 * 6)
            .map(|k| {
                let hi = if k % 6 < 2 { 14.0 } else { 1.0 };
                hi * (0.001 + 0.998 * rng.next_f64())
            })
            .collect();
        let lines = distinct_lines_per_lookup(&grid, &values, &points, usize::MAX);
        assert_eq!(lines, 32.0);
        // One point: a grid with a single cell on one axis and a point on a cut point reads one
        // corner there, so fewer lines.
        let on_cut = [1.0, 1.0, 0.5, 0.5, 0.5, 0.5];
        assert_eq!(
            distinct_lines_per_lookup(&grid, &values, &on_cut, usize::MAX),
            16.0
        );
    }

    #[test]
    fn memory_floor_is_lines_times_line_cost() {
        let figure = memory_floor(3, 15, 1000, 20_000, 3, false).unwrap();
        assert_eq!(figure.bytes, 15 * 15 * 15 * 4);
        assert!(!figure.huge_pages);
        assert!(figure.median_ns_per_line > 0.0);
        // 3-D: 2 x 2 blocks on the first two axes (2 lines each, as above) at two positions on
        // the third axis, 900 bytes apart.
        assert_eq!(figure.lines_per_lookup, 4.0);
        assert_eq!(
            figure.floor_ns,
            figure.lines_per_lookup * figure.median_ns_per_line
        );
        assert_eq!((figure.loads, figure.repeats), (20_000, 3));
    }
}
