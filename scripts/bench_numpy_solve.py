#!/usr/bin/env python3
"""The in-memory solve of `casx` against a vectorised NumPy backward induction of the same MDP.

In one run: export the MDP's successor structure and rewards (`casx bench --export-mdp`), time
`casx solve --logic LOGIC --out T.casxq` (wall clock, the whole command: structure build, every
sweep, writing the table), time the NumPy backward induction on the exported arrays (the sweeps
only: loading the arrays and building the sparse matrix are not counted, which favours NumPy),
check that both give the same Q table, and print both medians and their ratio.

Wall time is the target's measure (casx on its threads, NumPy on one); CPU time (all threads
of casx, NumPy's process) is printed too, because on a shared machine a two-thread program's
wall time suffers more from the other load than a one-thread one's.

NumPy's backup is one sparse matrix-vector product per sweep with every action's rows stacked
(scipy.sparse CSR when scipy is installed, else `np.add.reduceat` over the gathered products),
then a max over actions. Values stay f64 and Q is stored f32, as in casx, so the tables are
expected to agree bitwise (the sums run in the same order); the check reports the largest
difference and fails above a float tolerance.

Usage: scripts/bench_numpy_solve.py [--casx target/release/casx] [--logic hcas-v6]
       [--repeats 3] [--threads 2] [--work DIR]
Needs numpy (scipy optional).
"""

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

try:
    import scipy.sparse as sparse
except ImportError:  # the reduceat path below is used instead
    sparse = None


def read_meta(path):
    meta = {}
    with open(path) as f:
        for line in f:
            key, _, value = line.partition(" = ")
            meta[key.strip()] = value.strip()
    return meta


def load(export_dir):
    meta = read_meta(os.path.join(export_dir, "mdp.txt"))
    n = int(meta["n_states"])
    a = int(meta["n_actions"])
    indptr, indices, data = [], [], []
    base = 0
    for action in range(a):
        p = np.load(os.path.join(export_dir, f"indptr-{action}.npy"))
        indptr.append(p[:-1] + base if action else p[:-1])
        indices.append(np.load(os.path.join(export_dir, f"indices-{action}.npy")))
        data.append(np.load(os.path.join(export_dir, f"data-{action}.npy")))
        base += int(p[-1])
    # Rows ordered (action, state): the product reshaped to (a, n) gives Q per action.
    indptr = np.concatenate(indptr + [np.array([base], dtype=np.int64)])
    indices = np.concatenate(indices).astype(np.int64)
    # f64 weights: casx multiplies f64(w) * U in f64.
    data = np.concatenate(data).astype(np.float64)
    rewards = np.load(os.path.join(export_dir, "rewards.npy"))
    return meta, n, a, indptr, indices, data, rewards


def make_matvec(n, a, indptr, indices, data, use_scipy):
    if use_scipy:
        matrix = sparse.csr_matrix((data, indices, indptr), shape=(a * n, n))
        matrix.has_sorted_indices = True
        return (lambda u: matrix @ u), "scipy.sparse csr_matrix @ u"
    starts = indptr[:-1]
    empty = starts == indptr[1:]
    # reduceat needs every start < len: pad one zero product for empty rows at the end.
    def matvec(u):
        products = np.append(data * u[indices], 0.0)
        sums = np.add.reduceat(products, starts)
        sums[empty] = 0.0
        return sums

    return matvec, "np.add.reduceat(data * u[indices], indptr[:-1])"


def numpy_solve(meta, n, a, matvec, rewards):
    """Backward induction as casx: warm start from U = 0, then the tau layers; Q as f32."""
    warm = int(meta["warm_start_iterations"])
    n_tau = int(meta["n_tau"])
    discount = float(meta["discount"])
    reward_layers = int(meta["reward_layers"])
    u = np.zeros(n)
    table = np.empty((n_tau, n, a), dtype=np.float32)
    for step in range(warm + n_tau):
        layer = max(step - warm, 0)
        r = rewards[min(layer, reward_layers - 1)]
        q = r + discount * matvec(u).reshape(a, n).T
        u = q.max(axis=1)
        if step >= warm:
            table[layer] = q
    return table


def read_table(path, n_tau, n, a):
    """The payload of a .casxq file: it ends the file, n_tau x n_states x n_actions f32."""
    count = n_tau * n * a
    with open(path, "rb") as f:
        f.seek(-4 * count, os.SEEK_END)
        q = np.frombuffer(f.read(), dtype="<f4")
    return q.reshape(n_tau, n, a)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--casx", default="target/release/casx")
    parser.add_argument("--logic", default="hcas-v6")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--work", help="directory for the export and the table (default: temporary)")
    args = parser.parse_args()

    work = args.work or tempfile.mkdtemp(prefix="casx-numpy-")
    export_dir = os.path.join(work, "export")
    table_path = os.path.join(work, "casx.casxq")
    subprocess.run(
        [args.casx, "bench", "--export-mdp", export_dir, "--logic", args.logic],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    meta, n, a, indptr, indices, data, rewards = load(export_dir)
    variants = [False] + ([True] if sparse is not None else [])
    matvecs = [make_matvec(n, a, indptr, indices, data, v) for v in variants]
    n_tau = int(meta["n_tau"])

    # Interleaved repeats, so that a change in the machine's load hits every variant alike.
    casx_s, numpy_s, tables = [], [[] for _ in matvecs], [None] * len(matvecs)
    casx_cpu, numpy_cpu = [], [[] for _ in matvecs]

    def children_cpu():
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime

    for _ in range(args.repeats):
        c = children_cpu()
        t = time.perf_counter()
        subprocess.run(
            [args.casx, "solve", "--logic", args.logic, "--out", table_path,
             "--threads", str(args.threads)],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        casx_s.append(time.perf_counter() - t)
        casx_cpu.append(children_cpu() - c)
        for i, (matvec, _) in enumerate(matvecs):
            c = time.process_time()
            t = time.perf_counter()
            tables[i] = numpy_solve(meta, n, a, matvec, rewards)
            numpy_s[i].append(time.perf_counter() - t)
            numpy_cpu[i].append(time.process_time() - c)

    reference = read_table(table_path, n_tau, n, a)
    scale = float(np.max(np.abs(reference)))
    casx_med = statistics.median(casx_s)
    print(f"logic {args.logic}: {n} states x {a} actions, {n_tau} layers "
          f"+ {meta['warm_start_iterations']} warm-up, {len(data)} successor entries")
    casx_cpu_med = statistics.median(casx_cpu)
    print(f"casx solve --threads {args.threads} (wall, whole command): "
          + ", ".join(f"{s:.2f}" for s in casx_s) + f" s; median {casx_med:.2f} s "
          f"(CPU, all threads: median {casx_cpu_med:.2f} s)")
    failed = False
    for (_, how), times, cpu, table in zip(matvecs, numpy_s, numpy_cpu, tables):
        bitwise = np.array_equal(reference.view(np.uint32), table.view(np.uint32))
        diff = float(np.max(np.abs(reference.astype(np.float64) - table.astype(np.float64))))
        med = statistics.median(times)
        print(f"numpy {np.__version__}, {how} (sweeps only, one thread): "
              + ", ".join(f"{s:.2f}" for s in times) + f" s; median {med:.2f} s")
        cpu_med = statistics.median(cpu)
        print(f"  ratio numpy / casx: {med / casx_med:.2f}x wall, "
              f"{cpu_med / casx_cpu_med:.2f}x CPU time (numpy CPU median {cpu_med:.2f} s); tables "
              f"{'bitwise equal' if bitwise else 'not bitwise equal'}, "
              f"max |difference| {diff:.3g} (largest |Q| {scale:.3g})")
        failed |= diff > 1e-5 * max(scale, 1.0)
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if failed:
        print("FAIL: a NumPy table differs from casx's beyond float tolerance")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
