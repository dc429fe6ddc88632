"""Cost of casx.gym.EncounterEnv against casx.simulate on the same flights: every episode of a
set flown with the table's own answers (``info["logic_advisory"]``), then casx.simulate of the
set with one belief sample on one thread; process CPU time, medians of ``--repeats`` runs.

    python python/bench/bench_gym.py --table vertical-tiny --n 200 --repeats 5
"""

from __future__ import annotations

import argparse
import statistics
import time

import casx
import casx.gym


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--table", default="vertical-tiny")
    parser.add_argument("--encounters", default="headon")
    parser.add_argument("--n", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    env = casx.gym.EncounterEnv(args.table, args.encounters, n=args.n)
    own = env.dimension[0].upper()
    gym_s, sim_s, steps = [], [], 0
    for _ in range(args.repeats):
        t0 = time.process_time()
        steps = 0
        for i in range(len(env)):
            obs, info = env.reset(options={"index": i, "sim_seed": 1})
            terminated = False
            while not terminated:
                obs, _, terminated, _, info = env.step(info["logic_advisory"])
                steps += 1
        gym_s.append(time.process_time() - t0)
        t0 = time.process_time()
        casx.simulate(env.encounter_set, own, tables=env.table_path, seed=1, belief_samples=1, threads=1, as_frame=False)
        sim_s.append(time.process_time() - t0)
    g, s = statistics.median(gym_s), statistics.median(sim_s)
    print(f"{len(env)} encounters, {steps} decisions; CPU s, median of {args.repeats}")
    print(f"gym   {g:.4f} s  ({1e6 * g / steps:.1f} us per step, {1e3 * g / len(env):.3f} ms per episode)")
    print(f"simulate {s:.4f} s  ({1e3 * s / len(env):.3f} ms per encounter)")
    print(f"ratio {g / s:.2f}")


if __name__ == "__main__":
    main()
