"""casx.stress: the failures and the metrics of ``casx stress`` (failures.csv and summary.json),
bit for bit, the same at 1 and 2 threads, and bad input refused by name before any work."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import casx
from casx._util import read_csv

from conftest import run_cli


@pytest.fixture(scope="module")
def close_calls(tmp_path_factory):
    # Head-on with 12 s to closest approach: the tiny vertical logic mostly resolves them, and a
    # search finds the disturbances that defeat it.
    out = tmp_path_factory.mktemp("stress") / "close.casxe"
    return casx.encounters.generate("headon", 3, 2, out=out, tca_s=12, hmd_ft=(0, 400), vmd_ft=(0, 100))


def test_the_failures_are_casx_stress_s_bit_for_bit(close_calls, tables_dir, tmp_path):
    failures = casx.stress(close_calls, "V", tables=tables_dir, index="0..3", budget=60, seed=3, keep=4)
    out = tmp_path / "out"
    run_cli("stress", "--encounters", close_calls.path, "--index", "0..3", "--own", "V", "--tables", tables_dir,
            "--budget", "60", "--seed", "3", "--keep", "4", "--out", out)
    cli = read_csv(out / "failures.csv")
    assert list(failures.columns) == list(cli.columns)
    assert len(failures) >= 10, len(failures)
    assert set(failures["method"]) == {"mcts", "ce", "mc"}
    pd.testing.assert_frame_equal(failures, cli, check_dtype=False, check_exact=True)
    assert failures["log_likelihood"].dtype == np.float64 and failures["encounter"].dtype == np.int64
    summary = failures.attrs["summary"]
    expected = pd.DataFrame(json.loads((out / "summary.json").read_text())["results"])
    expected = expected.astype({"first_failure_index": float, "best_log_likelihood": float})
    pd.testing.assert_frame_equal(summary[list(expected.columns)], expected, check_dtype=False, check_exact=True)
    assert (summary["simulations"] == 60).all() and (summary["failures"] > 0).any()


def test_a_search_finds_the_same_failures_at_any_thread_count(close_calls, tables_dir):
    one = casx.stress(close_calls, "V", tables=tables_dir, index=[0, 2], budget=40, method="mcts,mc", seed=7, threads=1)
    two = casx.stress(close_calls, "V", tables=tables_dir, index=range(0, 3, 2), budget=40, method=["mcts", "mc"], seed=7, threads=2)
    pd.testing.assert_frame_equal(one, two, check_exact=True)
    pd.testing.assert_frame_equal(one.attrs["summary"], two.attrs["summary"], check_exact=True)
    assert set(one["encounter"]) <= {0, 2} and len(one.attrs["summary"]) == 4


def test_bad_input_is_refused_by_name(close_calls, tables_dir):
    with pytest.raises(ValueError, match="budget"):
        casx.stress(close_calls, "V", tables=tables_dir, budget=0)
    with pytest.raises(ValueError, match="index 3 is not in .*close.casxe \\(it has 3 encounters"):
        casx.stress(close_calls, "V", tables=tables_dir, index="2..4", budget=10)
    with pytest.raises(ValueError, match="method"):
        casx.stress(close_calls, "V", tables=tables_dir, method="annealing", budget=10)
    with pytest.raises(ValueError, match="index"):
        casx.stress(close_calls, "V", tables=tables_dir, index="3..1", budget=10)
    with pytest.raises(ValueError, match="own"):
        casx.stress(close_calls, "none", tables=tables_dir, budget=10)
    with pytest.raises(ValueError, match="keep"):
        casx.stress(close_calls, "V", tables=tables_dir, budget=10, keep=0)
    with pytest.raises(ValueError, match="settings"):
        casx.stress(close_calls, "V", tables=tables_dir, budget=10, settings={"mcts": 3})


def test_settings_are_casx_stress_settings(close_calls, tables_dir, tmp_path):
    # A whole-encounter window and blocks of one second (RLESCAS's seed per second).
    settings = {
        "budget": 1, "seed": 0, "keep_sequences": 1,
        "model": {"accel_sd_fps2": 0.5, "vertical_rate_sd_fps": 5.0, "turn_rate_sd_radps": 0.008726646259971648},
        "reward": {"nmac_bonus": 100.0, "miss_penalty": 100.0},
        "window_lead_s": None,
        "mcts": {"exploration": 1.0, "widening_k": 1.0, "widening_alpha": 0.5, "block_s": 1, "hold": False, "max_depth": 1000},
        "ce": {"population": 20, "elite_fraction": 0.1, "smoothing": 0.7, "min_sd": 0.05, "block_s": 1, "hold": False},
    }
    failures = casx.stress(close_calls, "V", tables=tables_dir, index=1, budget=40, seed=5, settings=settings)
    path = tmp_path / "settings.json"
    path.write_text(json.dumps(settings))
    out = tmp_path / "out"
    run_cli("stress", "--encounters", close_calls.path, "--index", "1", "--own", "V", "--tables", tables_dir,
            "--budget", "40", "--seed", "5", "--settings", path, "--out", out)
    pd.testing.assert_frame_equal(failures, read_csv(out / "failures.csv"), check_dtype=False, check_exact=True)
    default = casx.stress(close_calls, "V", tables=tables_dir, index=1, budget=40, seed=5)
    assert not failures.attrs["summary"].equals(default.attrs["summary"])
