"""logic_config, logic_presets and solve: configurations as dicts, progress hooks, errors."""

from __future__ import annotations

import numpy as np
import pytest

import casx
from conftest import run_cli


def test_presets_are_casx_logic_list():
    listed = run_cli("logic", "list").stdout.splitlines()
    presets = casx.logic_presets()
    assert [p[0] for p in presets] == [line.split()[0] for line in listed]
    assert ("horizontal-tiny", "horizontal") == presets[[p[0] for p in presets].index("horizontal-tiny")][:2]


def test_logic_config_round_trips_through_solve(tmp_path, table_paths):
    config = casx.logic_config("horizontal-tiny")
    assert config["kind"] == "horizontal" and config["name"] == "horizontal-tiny"
    assert config["solve"]["tau_layers"] == 21
    assert [a["name"] for a in config["actions"]] == ["COC", "WL", "WR", "SL", "SR"]
    # The dict solves to the same table as the preset: same hash, same values.
    table = casx.solve(config, tmp_path / "from-dict.casxq", threads=1)
    reference = casx.Table(table_paths["horizontal-tiny"])
    assert table.info["logic_hash"] == reference.info["logic_hash"]
    assert np.array_equal(table.data.view(np.int32), reference.data.view(np.int32))
    # A TOML file and TOML text give the same configuration.
    toml_text = run_cli("logic", "show", "horizontal-tiny").stdout
    (tmp_path / "h.toml").write_text(toml_text)
    assert casx.logic_config(tmp_path / "h.toml") == config
    assert casx.logic_config(str(tmp_path / "h.toml")) == config
    assert casx.logic_config(toml_text) == config


def test_edited_config_changes_the_table(tmp_path):
    config = casx.logic_config("vertical-tiny")
    config["name"] = "vertical-edited"
    config["solve"]["tau_layers"] = 11
    table = casx.solve(config, tmp_path / "v.casxq")
    assert table.info["name"] == "vertical-edited"
    assert table.shape[0] == 11


def test_bad_configs_name_the_key(tmp_path):
    with pytest.raises(ValueError, match="hcas-v7.*hcas-v6"):
        casx.logic_config("hcas-v7")
    config = casx.logic_config("vertical-tiny")
    config["solve"]["discount"] = 2.0
    with pytest.raises(ValueError, match="solve.discount"):
        casx.solve(config, tmp_path / "x.casxq")
    config = casx.logic_config("vertical-tiny")
    config["solve"]["surprise"] = 1
    with pytest.raises(ValueError, match="surprise"):
        casx.logic_config(config)
    config = casx.logic_config("vertical-tiny")
    config["description"] = None
    with pytest.raises(ValueError, match="not a table of strings"):
        casx.logic_config(config)
    with pytest.raises(FileNotFoundError):
        casx.logic_config(tmp_path / "missing.toml")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        casx.solve("vertical-tiny", tmp_path / "no" / "dir" / "t.casxq")
    with pytest.raises(ValueError, match="max_memory_gib"):
        casx.solve("vertical-tiny", tmp_path / "t.casxq", max_memory_gib=-1)
    with pytest.raises(ValueError, match="more than the limit"):
        casx.solve("vertical-tiny", tmp_path / "t.casxq", max_memory_gib=1e-6)


def test_progress_callback_and_tqdm_like_bar(tmp_path):
    calls = []
    casx.solve("vertical-tiny", tmp_path / "a.casxq", progress=lambda done, total: calls.append((done, total)))
    config = casx.logic_config("vertical-tiny")
    total = config["solve"]["tau_layers"] + config["solve"]["warm_start_iterations"]
    assert calls == [(k, total) for k in range(1, total + 1)]

    class Bar:  # the part of tqdm's interface the hook uses
        def __init__(self):
            self.n, self.total, self.updates = 0, None, 0

        def update(self, k):
            self.n += k
            self.updates += 1

        def refresh(self):
            pass

    bar = Bar()
    casx.solve("vertical-tiny", tmp_path / "b.casxq", progress=bar)
    assert bar.n == bar.total == total and bar.updates == total

    def fails(done, total):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        casx.solve("vertical-tiny", tmp_path / "c.casxq", progress=fails)
    with pytest.raises(TypeError, match="progress must be"):
        casx.solve("vertical-tiny", tmp_path / "d.casxq", progress=3)


def test_tqdm_itself_when_installed(tmp_path):
    tqdm = pytest.importorskip("tqdm")
    import io

    with tqdm.tqdm(file=io.StringIO()) as bar:  # enabled (a disabled bar counts nothing), silent
        casx.solve("vertical-tiny", tmp_path / "t.casxq", progress=bar)
        assert bar.n == bar.total
