"""Fly two policies through casx.gym.EncounterEnv and compare them: the solved table's (greedy
on the table at each observation, ``Table.advisories``), a uniformly random one and one that never
alerts, on the same episodes (the same encounters and simulation seeds). Prints each policy's
NMAC count and mean episode reward.

    python python/examples/gym_policies.py                      # vertical-tiny on 100 headon encounters
    python python/examples/gym_policies.py --table horizontal-tiny --episodes 50
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import casx
import casx.gym


def fly(env: casx.gym.EncounterEnv, policy, episodes: int, seed: int) -> dict:
    """Fly ``episodes`` episodes (reset seeds ``seed, seed + 1, ...``) with ``policy(obs)``."""
    nmacs, rewards, alerted = 0, [], 0
    for k in range(episodes):
        obs, info = env.reset(seed=seed + k)
        total, terminated, truncated = 0.0, False, False
        while not (terminated or truncated):
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            total += reward
        nmacs += bool(info["nmac"])
        alerted += bool(info["record"]["alerted"])
        rewards.append(total)
    return {"episodes": episodes, "nmacs": nmacs, "alerted": alerted, "mean_reward": float(np.mean(rewards))}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", default=None, help="table file or logic preset (default: vertical-tiny, cached)")
    parser.add_argument("--encounters", default=None, help="set file or generated set name (default: headon)")
    parser.add_argument("--n", type=int, default=100, help="encounters of a generated set")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    env = casx.gym.EncounterEnv(args.table, args.encounters, n=args.n)
    table = casx.Table(env.table_path)
    env.action_space.seed(args.seed)
    policies = {
        "table": lambda obs: int(table.advisories(obs)),
        "random": lambda obs: int(env.action_space.sample()),
        # Never alerting: the unequipped ownship's flight (for scale).
        "coc": lambda obs: 0,
    }
    print(f"{env.dimension} table {env.table_path}, {len(env)} encounters")
    print(f"{'policy':<8} {'episodes':>8} {'nmacs':>6} {'alerted':>8} {'mean_reward':>12}")
    for name, policy in policies.items():
        r = fly(env, policy, args.episodes, args.seed)
        print(f"{name:<8} {r['episodes']:>8} {r['nmacs']:>6} {r['alerted']:>8} {r['mean_reward']:>12.3f}")
    env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
