#!/usr/bin/env python3
"""Risk ratio and alert rate of simulate CSVs (weighted, as casx metrics): RUN.csv NONE.csv.

risk ratio = sum(w p_nmac) / sum(w p_nmac of the unequipped run, same encounters);
alert rate = sum(w alerted) / sum(w). Also the paired difference of two runs with --paired B.csv.
"""
import csv
import sys


def load(path):
    with open(path) as f:
        return {r["index"]: r for r in csv.DictReader(f)}


def main():
    run, none = load(sys.argv[1]), load(sys.argv[2])
    num = sum(float(r["weight"]) * float(r["p_nmac"]) for r in run.values())
    den = sum(float(none[i]["weight"]) * float(none[i]["p_nmac"]) for i in run)
    w = sum(float(r["weight"]) for r in run.values())
    alerted = sum(float(r["weight"]) for r in run.values() if r["alerted"] == "true")
    print(f"risk_ratio={num / den if den else float('nan'):.4f} alert_rate={alerted / w:.4f} "
          f"n={len(run)}")
    if len(sys.argv) > 4 and sys.argv[3] == "--paired":
        other = load(sys.argv[4])
        diffs = sorted(((float(run[i]["p_nmac"]) - float(other[i]["p_nmac"])) * float(run[i]["weight"]) / den, i)
                       for i in run)
        print("paired difference", sum(d for d, _ in diffs))
        print("largest contributions", [(i, round(d, 4)) for d, i in diffs[-5:]])


if __name__ == "__main__":
    main()
