"""casx.study (the study's library code, not the binary) and casx.load_study."""

from __future__ import annotations

import numpy as np
import pytest

import casx
from conftest import run_cli


@pytest.fixture(scope="module")
def small_study(model_dir, tmp_path_factory):
    pytest.importorskip("pandas")
    out = tmp_path_factory.mktemp("study")
    steps, progress = [], []
    results = casx.study(out, quick=True, n_llcem=200, n_opsuit=200, n_hovering=200, seed=1,
                         model_dir=model_dir, log=steps.append, progress=lambda d, t: progress.append((d, t)))
    return out, results, steps, progress


def test_study_runs_and_returns_dataframes(small_study):
    out, results, steps, progress = small_study
    df = results.results
    assert len(df) == 3 * 2 * 8  # sets x equipages x logic sets
    for column in ("set", "equipage", "logics", "encounters", "risk_ratio", "ci_low", "ci_high", "alert_rate"):
        assert column in df.columns
    assert set(df["set"]) == {"llcem", "opsuit", "hovering"}
    assert (df["encounters"] == 200).all()
    none = df[df["logics"] == "none"]
    assert np.allclose(none["alert_rate"], 0.0)
    assert steps[0].startswith("solving table") and "writing the report" in steps
    assert progress and all(0 <= d <= t for d, t in progress)
    assert results.report and results.report.endswith("report.html")
    assert results.options["quick"] is True and results.options["seed"] == 1
    assert len(results.alerting_profile) > 0 and len(results.pilot_response) > 0
    assert len(results.runs) == 3 * 15


def test_load_study_reads_the_same_results_and_runs(small_study):
    out, results, _, _ = small_study
    loaded = casx.load_study(out)
    assert loaded.results.equals(results.results)
    # A run's records are those casx.simulate gives for the same set, tables and seed.
    run = loaded.run("hovering", "eu", "S+H")
    ours = casx.simulate(out / "sets" / "hovering.casxe", "S+H", tables=out / "tables", seed=1,
                         belief_samples=loaded.options["belief_samples"])
    assert list(run.columns) == list(ours.columns)
    for name in run.columns:
        assert np.array_equal(run[name].to_numpy(), ours[name].to_numpy(), equal_nan=True), name
    with pytest.raises(KeyError, match="no run"):
        loaded.run("hovering", "eu", "X")


def test_rerun_resumes(small_study, model_dir):
    out, results, _, _ = small_study
    steps = []
    again = casx.study(out, quick=True, n_llcem=200, n_opsuit=200, n_hovering=200, seed=1, model_dir=model_dir,
                       log=steps.append)
    assert any(s.startswith("reusing") for s in steps)
    assert again.results["p_nmac"].equals(results.results["p_nmac"])


def test_study_errors(small_study, tmp_path, model_dir):
    out, _, _, _ = small_study
    with pytest.raises(FileNotFoundError, match="no results.csv"):
        casx.load_study(tmp_path)
    with pytest.raises(ValueError):
        casx.study(out, quick=True, n_llcem=300, n_opsuit=200, n_hovering=200, seed=1, model_dir=model_dir)
    # A bad pilot is refused before any work, naming the option and what was expected.
    with pytest.raises(ValueError, match="pilot_delay: pilot delay `5`: expected `FIRST,SUBSEQUENT`"):
        casx.study(tmp_path / "bad-pilot", quick=True, seed=1, model_dir=model_dir, pilot_delay="5")
    assert not (tmp_path / "bad-pilot").exists()
    # Another pilot is another study: the directory of this one is not resumed with it.
    with pytest.raises(ValueError):
        casx.study(out, quick=True, n_llcem=200, n_opsuit=200, n_hovering=200, seed=1, model_dir=model_dir,
                   pilot_delay="0,0")


def test_tiny_study_is_the_binarys(model_dir, tmp_path):
    """``tiny=True`` is ``casx study --tiny``: the same results, byte for byte."""
    pytest.importorskip("pandas")
    ours = tmp_path / "python"
    casx.study(ours, tiny=True, seed=3, model_dir=model_dir)
    theirs = tmp_path / "binary"
    run_cli("study", "--tiny", "--seed", "3", "--model-dir", model_dir, "--out", theirs)
    assert (ours / "results.csv").read_bytes() == (theirs / "results.csv").read_bytes()
    assert casx.load_study(ours).options["tiny"] is True


def test_a_spec_file_and_a_builtin_name_are_the_binarys_spec(model_dir, tmp_path):
    """``spec=`` is ``casx study --spec``: the printed ``paper-tiny`` spec (a file, with the seed
    edited in it) and the binary's ``--spec`` with the same file give the same results, byte for
    byte; a built-in name is the flag it names (``"paper-tiny"`` is ``tiny=True``)."""
    pytest.importorskip("pandas")
    text = run_cli("study", "spec", "show", "paper-tiny").stdout
    assert "seed = 1" in text
    spec = tmp_path / "mine.toml"
    spec.write_text(text.replace("seed = 1", "seed = 4", 1))
    ours = tmp_path / "python"
    casx.study(ours, spec=spec, model_dir=model_dir)
    theirs = tmp_path / "binary"
    run_cli("study", "--spec", spec, "--model-dir", model_dir, "--out", theirs)
    assert (ours / "results.csv").read_bytes() == (theirs / "results.csv").read_bytes()
    by_name = tmp_path / "by-name"
    casx.study(by_name, spec="paper-tiny", seed=4, model_dir=model_dir)
    assert (by_name / "results.csv").read_bytes() == (ours / "results.csv").read_bytes()
    with pytest.raises(ValueError, match="does not go with quick or tiny"):
        casx.study(tmp_path / "both", spec="paper-tiny", tiny=True, model_dir=model_dir)
    with pytest.raises(ValueError, match="nope.toml.*no such file"):
        casx.study(tmp_path / "missing", spec=tmp_path / "nope.toml", model_dir=model_dir)
