"""casx.simulate against `casx simulate`: the same records, bit for bit, and the same CSV."""

from __future__ import annotations

import numpy as np
import pytest

import casx
from conftest import run_cli


@pytest.fixture(scope="module")
def hovering_set(tmp_path_factory):
    d = tmp_path_factory.mktemp("sets")
    return casx.encounters.generate("hovering", 60, seed=9, out=d / "hovering.casxe")


def cli_records(tmp_path, set_path, tables_dir, own, intruder, seed):
    out = tmp_path / f"cli-{own}-{intruder}.csv".replace("+", "")
    run_cli("simulate", "--encounters", set_path, "--own", own, "--intruder", intruder, "--tables", tables_dir,
            "--seed", seed, "--out", out)
    return out


@pytest.mark.parametrize("own,intruder", [("S+H", "unequipped"), ("V", "V"), ("S+V+H", "H"), ("none", "unequipped")])
def test_records_match_casx_simulate(own, intruder, hovering_set, tables_dir, tmp_path):
    pytest.importorskip("pandas")
    from casx._util import read_csv

    cli_csv = cli_records(tmp_path, hovering_set.path, tables_dir, own, intruder, 4)
    expected = read_csv(cli_csv)
    ours = casx.simulate(hovering_set, own=own, intruder=intruder, tables=tables_dir, seed=4,
                         out=tmp_path / "ours.csv")
    assert list(ours.columns) == list(expected.columns)
    for name in expected.columns:
        a, b = ours[name].to_numpy(), expected[name].to_numpy()
        assert a.dtype == b.dtype, (name, a.dtype, b.dtype)
        if a.dtype == np.float64:
            assert np.array_equal(a, b, equal_nan=True), name
            same_bits = (a.view(np.int64) == b.view(np.int64)) | (np.isnan(a) & np.isnan(b))
            assert same_bits.all(), name
        else:
            assert np.array_equal(a, b), name
    assert (tmp_path / "ours.csv").read_bytes() == cli_csv.read_bytes()


def test_tables_as_objects_files_or_directory(hovering_set, tables_dir, table_paths):
    by_dir = casx.simulate(hovering_set, "S+H", tables=tables_dir, seed=2, as_frame=False)
    by_files = casx.simulate(hovering_set.path, "S+H", tables=[table_paths["speed-tiny"], table_paths["horizontal-tiny"]],
                             seed=2, as_frame=False)
    by_tables = casx.simulate(hovering_set, "S+H", tables=[casx.Table(p) for p in table_paths.values()], seed=2,
                              as_frame=False, threads=1)
    for name, column in by_dir.items():
        assert np.array_equal(column, by_files[name], equal_nan=True), name
        assert np.array_equal(column, by_tables[name], equal_nan=True), name
    assert by_dir["speed_alerted"].dtype == np.bool_ and by_dir["index"].dtype == np.int64
    assert by_dir["speed_alerted"].any()
    shard = casx.simulate(hovering_set, "S+H", tables=tables_dir, seed=2, shard="1/3", as_frame=False)
    assert np.array_equal(shard["index"], by_dir["index"][20:40])
    assert np.array_equal(shard["p_nmac"], by_dir["p_nmac"][20:40])


def test_progress_and_errors(hovering_set, tables_dir, table_paths, tmp_path):
    calls = []
    casx.simulate(hovering_set, "H", tables=tables_dir, progress=lambda d, t: calls.append((d, t)))
    assert calls[-1] == (60, 60)
    with pytest.raises(ValueError, match="invalid logic set `X`"):
        casx.simulate(hovering_set, "X", tables=tables_dir)
    with pytest.raises(ValueError, match="intruder"):
        casx.simulate(hovering_set, "H", intruder="both", tables=tables_dir)
    with pytest.raises(ValueError, match="need tables"):
        casx.simulate(hovering_set, "H")
    with pytest.raises(ValueError, match="no speed table"):
        casx.simulate(hovering_set, "S", tables=[table_paths["horizontal-tiny"]])
    with pytest.raises(ValueError, match="two horizontal tables"):
        casx.simulate(hovering_set, "H", tables=[table_paths["horizontal-tiny"]] * 2)
    with pytest.raises(ValueError, match="altimetry"):
        casx.simulate(hovering_set, "H", tables=tables_dir, altimetry="exact")
    with pytest.raises(ValueError, match="belief_samples"):
        casx.simulate(hovering_set, "H", tables=tables_dir, belief_samples=0)
    with pytest.raises(ValueError, match="shard"):
        casx.simulate(hovering_set, "H", tables=tables_dir, shard="3/3")
    with pytest.raises(FileNotFoundError):
        casx.simulate(tmp_path / "missing.casxe", "H", tables=tables_dir)
    with pytest.raises(FileNotFoundError):
        casx.simulate(hovering_set, "H", tables=tmp_path / "no-such-dir")

    def stop(done, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        casx.simulate(hovering_set, "H", tables=tables_dir, progress=stop)
