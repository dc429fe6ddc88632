"""casx.gym.EncounterEnv: Gymnasium's env checker, the table's greedy policy flying the closed
loop's run (``casx.simulate``'s record, bit for bit, and the table's own advisory at every
decision) for V, H and S against unequipped and equipped intruders, the cached default, the
example, and bad input refused by name."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

import casx

gymnasium = pytest.importorskip("gymnasium")
import casx.gym  # noqa: E402  (needs gymnasium)
from gymnasium.utils.env_checker import check_env  # noqa: E402

from conftest import REPO  # noqa: E402

OWN = {"vertical-tiny": "V", "horizontal-tiny": "H", "speed-tiny": "S"}


@pytest.fixture(scope="module")
def headon(tmp_path_factory):
    return casx.encounters.generate("headon", 12, 3, out=tmp_path_factory.mktemp("sets") / "headon.casxe")


def fly_greedy(env, table, index, sim_seed):
    """Fly one episode greedy on the table at each observation; (decisions, alerts, info)."""
    obs, info = env.reset(options={"index": index, "sim_seed": sim_seed})
    assert env.observation_space.contains(obs)
    decisions = alerts = 0
    terminated = False
    while not terminated:
        mask = info["action_mask"]
        if mask.all():
            greedy = int(table.advisories(obs))
        else:
            # An equipped intruder leads with a sense: the argmax among the allowed advisories
            # (COC when the state is no threat), ties to the lowest index.
            # The table's own answer differs from the plain argmax only for no threat.
            q = table.q(obs)
            no_threat = int(table.advisories(obs)) != int(np.argmax(q))
            greedy = 0 if no_threat else int(np.argmax(np.where(mask == 1, q, -np.inf)))
        # The table at the observation answers what the closed loop's logic answers there.
        assert greedy == info["logic_advisory"], (index, info["t_s"], obs, mask)
        obs, reward, terminated, truncated, info = env.step(greedy)
        assert not truncated and math.isfinite(reward) and env.observation_space.contains(obs)
        decisions += 1
        alerts += greedy != 0
    return decisions, alerts, info


def assert_record_is_row(record, row, what):
    assert set(record) <= set(row.index), what
    for key, value in record.items():
        expected = row[key]
        if value is None:
            assert isinstance(expected, float) and math.isnan(expected), (what, key, expected)
        else:
            assert value == expected, (what, key, value, expected)


@pytest.mark.parametrize("preset", ["vertical-tiny", "horizontal-tiny", "speed-tiny"])
@pytest.mark.parametrize("intruder", ["unequipped", "same"])
def test_the_tables_greedy_policy_flies_the_closed_loop_bit_for_bit(preset, intruder, table_paths, tables_dir, headon):
    own = OWN[preset]
    int_logics = "unequipped" if intruder == "unequipped" else own
    env = casx.gym.EncounterEnv(table_paths[preset], headon, intruder=int_logics, intruder_tables=tables_dir)
    table = casx.Table(env.table_path)
    assert env.columns == tuple(table.columns) and env.advisories == tuple(table.actions)
    rows = casx.simulate(headon, own, int_logics, tables=tables_dir, seed=11, belief_samples=1)
    total_decisions = total_alerts = 0
    for index in range(len(headon)):
        decisions, alerts, info = fly_greedy(env, table, index, 11)
        assert_record_is_row(info["record"], rows.iloc[index], (preset, intruder, index))
        assert info["nmac"] == rows.iloc[index]["nmac"]
        assert info["hmd_ft"] == rows.iloc[index]["hmd_ft"] and info["vmd_ft"] == rows.iloc[index]["vmd_ft"]
        total_decisions += decisions
        total_alerts += alerts
    assert total_decisions >= 100 and total_alerts >= 20, (total_decisions, total_alerts)
    env.close()


@pytest.mark.parametrize("preset", ["vertical-tiny", "horizontal-tiny", "speed-tiny"])
def test_it_passes_gymnasiums_env_checker(preset, table_paths, headon):
    env = casx.gym.EncounterEnv(table_paths[preset], headon)
    check_env(env, skip_render_check=True)
    # Reset seeds pick the encounter and the simulation seed: the same seed, the same episode.
    a, info_a = env.reset(seed=5)
    b, info_b = env.reset(seed=5)
    assert np.array_equal(a, b) and info_a.keys() == info_b.keys()
    assert all(np.array_equal(info_a[k], info_b[k]) for k in info_a)
    seen = {env.reset(seed=s)[1]["index"] for s in range(40)}
    assert len(seen) > 6


def test_other_answers_change_the_flight_and_cost(table_paths, headon):
    env = casx.gym.EncounterEnv(table_paths["vertical-tiny"], headon)
    table = casx.Table(env.table_path)
    greedy_reward = {}
    for name, policy in {"table": lambda o: int(table.advisories(o)), "climb": lambda o: env.advisories.index("CL1500")}.items():
        obs, info = env.reset(options={"index": 0, "sim_seed": 2})
        total, terminated = 0.0, False
        while not terminated:
            obs, reward, terminated, _, info = env.step(policy(obs))
            total += reward
        greedy_reward[name] = (total, info["record"])
    (table_total, table_record), (climb_total, climb_record) = greedy_reward["table"], greedy_reward["climb"]
    assert climb_record["first_alert_s"] is not None and climb_record["vertical_dev_ft"] > 500
    assert climb_record != table_record
    # The MDP's costs: alerting throughout the encounter costs more than the table's answers.
    assert climb_total < table_total


def test_the_default_solves_vertical_tiny_once_into_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("CASX_CACHE_DIR", str(tmp_path / "cache"))
    env = casx.gym.EncounterEnv()
    assert env.dimension == "vertical" and len(env) == 100
    assert env.encounter_set.header["model"] == "headon"
    tables = tmp_path / "cache" / "tables"
    files = sorted(os.listdir(tables))
    assert len(files) == 1 and files[0].startswith("vertical-tiny-") and files[0].endswith(".casxq"), files
    mtime = (tables / files[0]).stat().st_mtime_ns
    again = casx.gym.EncounterEnv(n=5)
    assert again.table_path == env.table_path and (tables / files[0]).stat().st_mtime_ns == mtime
    assert sorted(os.listdir(tables)) == files  # no temporary file left
    obs, info = again.reset(seed=0)
    assert again.observation_space.contains(obs)
    # The gymnasium registry makes it too.
    made = gymnasium.make("casx/Encounter-v0", table=env.table_path, encounters=again.encounter_set)
    made.reset(seed=1)
    made.close()


def test_bad_input_is_refused_by_name(table_paths, headon, tmp_path):
    env = casx.gym.EncounterEnv(table_paths["vertical-tiny"], headon)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action 9 is not an advisory index 0..8"):
        env.step(9)
    with pytest.raises(ValueError, match="unknown keys"):
        env.reset(options={"encounter": 1})
    with pytest.raises(ValueError, match="index 12 is out of range: the set has 12 encounters"):
        env.reset(options={"index": 12})
    with pytest.raises(FileNotFoundError, match="missing.casxq"):
        casx.gym.EncounterEnv(tmp_path / "missing.casxq", headon)
    with pytest.raises(ValueError, match="intruder_tables"):
        casx.gym.EncounterEnv(table_paths["vertical-tiny"], headon, intruder="V")
    with pytest.raises(ValueError, match="intruder"):
        casx.gym.EncounterEnv(table_paths["vertical-tiny"], headon, intruder="X")
    # An episode ends: stepping on is refused until a reset.
    env.reset(seed=3)
    terminated = False
    while not terminated:
        _, _, terminated, _, _ = env.step(0)
    with pytest.raises(RuntimeError, match="ended"):
        env.step(0)
    env.close()
    with pytest.raises(ValueError, match="closed"):
        env.reset(seed=0)


def test_the_example_flies_the_table_and_a_random_policy(table_paths, tmp_path):
    result = subprocess.run(
        [sys.executable, str(REPO / "python" / "examples" / "gym_policies.py"), "--table",
         str(table_paths["vertical-tiny"]), "--n", "20", "--episodes", "20"],
        capture_output=True, text=True, cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    rows = {line.split()[0]: line.split()[1:] for line in result.stdout.splitlines()[2:]}
    assert set(rows) == {"table", "random", "coc"}, result.stdout
    episodes, nmacs, alerted, mean_reward = zip(*(rows[p] for p in ("table", "random", "coc")))
    assert episodes == ("20", "20", "20")
    table_nmacs, random_nmacs, coc_nmacs = map(int, nmacs)
    # Head-on encounters collide without avoidance; the table avoids them.
    assert table_nmacs < coc_nmacs and table_nmacs < random_nmacs
    assert int(alerted[2]) == 0
    assert float(mean_reward[0]) > float(mean_reward[1])


def test_an_encounter_without_a_decision_ends_at_the_first_step():
    # 40,000 ft apart at closest approach: the vertical logic is never asked.
    far = casx.encounters.generate("headon", 2, 0, hmd_ft=(40000, 50000))
    env = casx.gym.EncounterEnv(encounters=far)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and obs[env.columns.index("tau_s")] == env.no_threat_tau_s
    assert info["logic_advisory"] is None and not info["record"]["alerted"]
    obs, reward, terminated, truncated, info = env.step(0)
    assert terminated and not truncated and reward == 0.0 and info["hmd_ft"] > 30000
    with pytest.raises(RuntimeError, match="ended"):
        env.step(0)


def test_the_reward_is_the_mdps_at_the_decision(table_paths, headon):
    # Known answer: COC after COC in a state that is no threat is read in the last layer
    # (tau 20 s), where the vertical reward is the collision and COC-near terms plus the bonus.
    env = casx.gym.EncounterEnv(table_paths["vertical-tiny"], headon)
    c = casx.logic_config("vertical-tiny")["reward"]
    tau = casx.Table(env.table_path).info["tau"][-1]
    checked = 0
    for index in range(len(headon)):
        obs, info = env.reset(options={"index": index, "sim_seed": 4})
        h, v_own, v_int, tau_s, prev = obs
        if tau_s != env.no_threat_tau_s or prev != 0:
            continue
        expected = (
            -c["collision_cost"] * math.exp(-abs(h) / c["collision_sep_scale_ft"]) * math.exp(-tau / c["collision_tau_scale_s"])
            - c["coc_near_cost"] * math.exp(-abs(h + v_int * tau - v_own * tau) / c["coc_near_sep_scale_ft"]) * math.exp(-tau / c["coc_near_tau_scale_s"])
            + c["coc_bonus"]
        )
        _, reward, _, _, _ = env.step(0)
        assert reward == pytest.approx(expected, rel=1e-12, abs=1e-15), (index, obs)
        checked += 1
    assert checked >= 3, checked
