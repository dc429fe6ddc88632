"""Throughput of casx.Table.advisories on random states, against the same lookups in Rust (the
criterion bench `policy` of casx-logics, run here on the same table and the same states) and
against scipy's RegularGridInterpolator on the table exported by `casx table export --npy`.

    python python/bench/bench_table.py                 # solves horizontal-quick (~15 s) once
    python python/bench/bench_table.py --table T.casxq --n 1000000

Prints one JSON object (medians; ns per state and the ratios of the targets). One-thread figures
(casx with threads=1, the Rust bench's 1_thread variants, scipy) are on-CPU time, so that other
work on a shared machine does not count; all-thread figures are wall time.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import casx

REPO = pathlib.Path(__file__).resolve().parents[2]


def random_states(table: casx.Table, n: int, seed: int) -> np.ndarray:
    """Uniform over the table's grid box, as the Rust bench's default states."""
    rng = np.random.default_rng(seed)
    axes = list(table.axes.values())
    cols = [rng.uniform(a[0], a[-1], n) for a in axes[: len(table.columns) - 2]]
    cols.append(rng.uniform(0.0, table.tau[-1], n))
    cols.append(np.floor(rng.uniform(0.0, len(table.actions), n)))
    return np.ascontiguousarray(np.column_stack(cols))


def timed(f, repeats: int, cpu: bool = False) -> float:
    """Median seconds of `f`: process CPU time (every thread's, so the copy and the worker's
    lookups both count) when `cpu`, as the Rust bench's one-thread figures, else wall time."""
    clock = time.process_time if cpu else time.perf_counter
    times = []
    for _ in range(repeats):
        t0 = clock()
        f()
        times.append(clock() - t0)
    return statistics.median(times)


def rust_bench(table: str, states_npy: str, n: int) -> dict:
    env = dict(os.environ, CASX_BENCH_TABLE=table, CASX_BENCH_STATES=states_npy)
    subprocess.run(["cargo", "bench", "-q", "-p", "casx-logics", "--bench", "policy"], cwd=REPO, env=env, check=True,
                   stdout=subprocess.DEVNULL)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    out = {}
    for name in ("1_thread", "all_threads", "batch_1_thread", "batch_all_threads"):
        est = json.loads((target / "criterion" / "policy" / name / "new" / "estimates.json").read_text())
        out[name] = est["median"]["point_estimate"] / n
    return out


def scipy_bench(table: casx.Table, states: np.ndarray, casx_bin: str, workdir: str) -> dict:
    from scipy.interpolate import RegularGridInterpolator

    npy = os.path.join(workdir, "table.npy")
    subprocess.run([casx_bin, "table", "export", table.path, "--npy", npy], check=True, capture_output=True)
    values = np.load(npy)  # (n_tau, n_{k-1}, ..., n_0, n_actions)
    axes = list(table.axes.values())
    points = [table.tau] + [np.asarray(a, dtype=np.float64) for a in reversed(axes)]
    interp = RegularGridInterpolator(points, values, method="linear", bounds_error=False, fill_value=None)
    # Query coordinates in the array's axis order: tau, then the state axes last to first.
    k = len(axes)
    tau_col = len(table.columns) - 2
    state_cols = list(range(k - 1)) + [len(table.columns) - 1]  # continuous axes, then prev_adv
    xi = np.column_stack([states[:, tau_col]] + [states[:, c] for c in reversed(state_cols)])
    # scipy runs on one thread: its process CPU time, like the one-thread figures.
    t0 = time.process_time()
    q = interp(xi)
    adv = np.argmax(q, axis=1)
    seconds = time.process_time() - t0
    return {"seconds": seconds, "q": q, "advisories": adv}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--table")
    parser.add_argument("--preset", default="horizontal-quick")
    parser.add_argument("--n", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--casx-bin", default=str(REPO / "target" / "release" / "casx"))
    parser.add_argument("--skip-rust", action="store_true")
    parser.add_argument("--skip-scipy", action="store_true")
    args = parser.parse_args()
    workdir = tempfile.mkdtemp(prefix="casx-bench-")
    if args.table:
        path = args.table
    else:
        path = os.path.join(tempfile.gettempdir(), f"casx-{args.preset}-{casx.__version__}.casxq")
        if not os.path.exists(path):
            casx.solve(args.preset, path).close()
    table = casx.Table(path)
    states = random_states(table, args.n, args.seed)
    states_npy = os.path.join(workdir, "states.npy")
    np.save(states_npy, states)
    n = len(states)
    table.advisories(states[:1000])  # warm the page cache of the table
    result: dict = {"table": path, "table_bytes": os.path.getsize(path), "states": n, "cores": os.cpu_count()}
    cases = {
        "advisories_1_thread": lambda: table.advisories(states, threads=1),
        "advisories_all_threads": lambda: table.advisories(states),
        "advisories_raw_1_thread": lambda: table.advisories(states, online=False, threads=1),
        "advisories_raw_all_threads": lambda: table.advisories(states, online=False),
        "query_with_q_all_threads": lambda: table.query(states),
    }

    def measure_python() -> dict:
        return {name: timed(f, args.repeats, cpu="1_thread" in name) / n * 1e9 for name, f in cases.items()}

    # The machine may be shared: Python is measured before and after the Rust bench, and the
    # ratios use the Python figure measured closest in load (the better of the two).
    before = measure_python()
    rust = None if args.skip_rust else rust_bench(path, states_npy, n)
    after = measure_python()
    py = {name: min(before[name], after[name]) for name in cases}
    result["python_ns_per_state"] = py
    result["python_ns_per_state_before_and_after_rust"] = {name: [before[name], after[name]] for name in cases}
    if rust is not None:
        result["rust_ns_per_state"] = rust
        result["python_rate_over_rust_rate"] = {
            "batch_1_thread": rust["batch_1_thread"] / py["advisories_1_thread"],
            "batch_all_threads": rust["batch_all_threads"] / py["advisories_all_threads"],
            "input_order_1_thread": rust["1_thread"] / py["advisories_1_thread"],
            "input_order_all_threads": rust["all_threads"] / py["advisories_all_threads"],
        }
    if not args.skip_scipy:
        sp = scipy_bench(table, states, args.casx_bin, workdir)
        raw_adv, raw_q = table.query(states, online=False)
        result["scipy_ns_per_state"] = sp["seconds"] / n * 1e9
        result["speedup_over_scipy"] = {
            "raw_all_threads": result["scipy_ns_per_state"] / py["advisories_raw_all_threads"],
            "raw_1_thread": result["scipy_ns_per_state"] / py["advisories_raw_1_thread"],
            "online_all_threads": result["scipy_ns_per_state"] / py["advisories_all_threads"],
        }
        result["scipy_agreement"] = {
            "max_abs_q_difference": float(np.max(np.abs(sp["q"] - raw_q))),
            "same_advisory_fraction": float(np.mean(sp["advisories"] == raw_adv)),
        }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    sys.exit(main())
