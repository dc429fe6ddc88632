#!/usr/bin/env python3
"""Advisory behaviour per alerted encounter, from `casx simulate --trace` files.

Usage: advisory_behaviour.py TRACE.csv [DIM ...]   (DIM: speed, horizontal, vertical; default all
present). For each dimension, over the traced encounters where the ownship's logic alerted: the
advisory changes after the first alert (median, mean; the first alert is not a change, its clear
is), the share that alerts again after a COC, the share whose advisory changes less than 5 s and
at most 5 s after the first alert (before / when the classic pilot starts), the share with a
reversal or a strengthening, and the mean alert duration (seconds with an advisory in force).
"""
import csv
import statistics
import sys
from collections import defaultdict

SENSE = {
    "SD": "dec", "SA": "acc", "MA": None,
    "WL": "left", "SL": "left", "WR": "right", "SR": "right",
    "DNC": "down", "DES1500": "down", "SDES1500": "down", "SDES2500": "down",
    "DND": "up", "CL1500": "up", "SCL1500": "up", "SCL2500": "up",
}
OPPOSITE = {("dec", "acc"), ("acc", "dec"), ("left", "right"), ("right", "left"),
            ("up", "down"), ("down", "up")}
STRENGTH = {"DNC": 1, "DND": 2, "DES1500": 3, "CL1500": 4, "SDES1500": 5, "SCL1500": 6,
            "SDES2500": 7, "SCL2500": 8, "WL": 1, "WR": 1, "SL": 2, "SR": 2, "MA": 1, "SD": 2,
            "SA": 2}


def behaviour(seq):
    """seq: [(t, advisory name)] of one encounter and dimension; None when it never alerted."""
    alerts = [(t, a) for t, a in seq if a not in ("", "COC")]
    if not alerts:
        return None
    t0 = alerts[0][0]
    changes, realert, early_lt, early_le, rev, strong = 0, False, False, False, False, False
    cleared = False
    prev = None
    for t, a in seq:
        if t < t0:
            continue
        if prev is not None and a != prev:
            changes += 1
            if t - t0 < 5:
                early_lt = True
            if t - t0 <= 5:
                early_le = True
            if prev == "COC" and a != "COC":
                if cleared:
                    realert = True
            if a == "COC":
                cleared = True
            if prev != "COC" and a != "COC":
                sp, sa = SENSE.get(prev), SENSE.get(a)
                if (sp, sa) in OPPOSITE:
                    rev = True
                elif sp == sa and STRENGTH.get(a, 0) > STRENGTH.get(prev, 0):
                    strong = True
        prev = a
    duration = sum(1 for _, a in seq if a not in ("", "COC"))
    return changes, realert, early_lt, early_le, rev, strong, duration


def main():
    path = sys.argv[1]
    dims = sys.argv[2:] or ["speed", "horizontal", "vertical"]
    seqs = defaultdict(list)
    with open(path) as f:
        for row in csv.DictReader(f):
            for d in dims:
                seqs[(d, row["index"])].append((float(row["t_s"]), row[f"own_{d}_adv"]))
    print("dim,encounters,alerted,changes_median,changes_mean,realert_after_coc,"
          "changed_lt5s,changed_le5s,reversed,strengthened,alert_duration_mean_s")
    for d in dims:
        res = [b for (dd, _), s in seqs.items() if dd == d for b in [behaviour(s)] if b]
        n = sum(1 for (dd, _) in seqs if dd == d)
        if not res:
            print(f"{d},{n},0")
            continue
        k = len(res)
        share = lambda i: sum(r[i] for r in res) / k
        ch = [r[0] for r in res]
        print(f"{d},{n},{k},{statistics.median(ch)},{sum(ch) / k:.2f},{share(1):.3f},"
              f"{share(2):.3f},{share(3):.3f},{share(4):.3f},{share(5):.3f},"
              f"{sum(r[6] for r in res) / k:.1f}")


if __name__ == "__main__":
    main()
