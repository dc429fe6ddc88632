"""Opening a large table: wall time and resident memory added by casx.Table(path).

    cargo run --release -p casx-logics --example synthetic_table -- horizontal 3e9 /tmp/big.casxq
    python python/bench/bench_open.py /tmp/big.casxq

Each measurement runs in a fresh interpreter (casx and numpy imported first), so the RSS added is
the open's alone. Prints one JSON object: medians over the runs, and the largest RSS added.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys

PROBE = r"""
import json, sys, time
import numpy as np
import casx

def rss_kib():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])

verify = sys.argv[2] == "1"
before = rss_kib()
t0 = time.perf_counter()
table = casx.Table(sys.argv[1], verify=verify)
open_s = time.perf_counter() - t0
after_open = rss_kib()
view = table.data
after_view = rss_kib()
states = np.array([[3000.0, 0.3, -2.5, 200.0, 200.0, 0.0, 0.0]] * 1000)
t0 = time.perf_counter()
table.advisories(states)
query_s = time.perf_counter() - t0
after_query = rss_kib()
print(json.dumps({"open_s": open_s, "rss_open_kib": after_open - before, "rss_view_kib": after_view - before,
                  "first_query_s": query_s, "rss_query_kib": after_query - before,
                  "file_bytes": __import__("os").path.getsize(sys.argv[1])}))
"""


def main() -> None:
    path = sys.argv[1]
    runs = int(sys.argv[2]) if len(sys.argv) > 2 else 7
    out = {"file": path, "file_bytes": os.path.getsize(path), "runs": runs}
    for verify in (False, True):
        samples = []
        for _ in range(runs if not verify else 3):
            r = subprocess.run([sys.executable, "-c", PROBE, path, "1" if verify else "0"], capture_output=True,
                               text=True, check=True)
            samples.append(json.loads(r.stdout))
        key = "verify_at_open" if verify else "default"
        out[key] = {
            "open_ms_median": 1e3 * statistics.median(s["open_s"] for s in samples),
            "open_ms_max": 1e3 * max(s["open_s"] for s in samples),
            "rss_added_by_open_mib_max": max(s["rss_open_kib"] for s in samples) / 1024,
            "rss_added_with_view_mib_max": max(s["rss_view_kib"] for s in samples) / 1024,
            "first_query_1000_states_ms_median": 1e3 * statistics.median(s["first_query_s"] for s in samples),
            "rss_added_after_query_mib_max": max(s["rss_query_kib"] for s in samples) / 1024,
        }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
