"""casx.encounters against `casx encounters generate` / `export`: the same files and the same
columns, bit for bit."""

from __future__ import annotations

import csv
import pathlib

import numpy as np
import pytest

import casx
from conftest import run_cli


INTEGER_COLUMNS = {"id", "aircraft", "t_s"}


def read_csv_columns(path: pathlib.Path):
    """A CLI CSV as columns: the export's integer columns as int64, the rest as float64 (an empty
    cell is NaN). Rust writes 1.0 as `1`, so the text alone does not say which is which."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = list(reader)
    out = {}
    for j, name in enumerate(header):
        cells = [r[j] for r in rows]
        if name in INTEGER_COLUMNS:
            out[name] = np.array([int(c) for c in cells], dtype=np.int64)
        else:
            out[name] = np.array([float(c) if c else np.nan for c in cells], dtype=np.float64)
    return out


def assert_same_columns(ours, theirs):
    assert list(ours) == list(theirs)
    for name in theirs:
        a, b = ours[name], theirs[name]
        assert a.dtype == b.dtype, name
        assert a.shape == b.shape, name
        if a.dtype == np.float64:
            assert np.array_equal(a.view(np.int64), b.view(np.int64)) or np.array_equal(a, b, equal_nan=True), name
        else:
            assert np.array_equal(a, b), name


def cli_set(tmp_path, model, n, seed, params=(), extra=()):
    out = tmp_path / f"cli-{model.replace(':', '_')}.casxe"
    args = ["encounters", "generate", "--model", model, "--n", n, "--seed", seed, "--out", out, *extra]
    for p in params:
        args += ["--param", p]
    run_cli(*args)
    run_cli("encounters", "export", out, "--csv", tmp_path / "e.csv", "--tracks", tmp_path / "t.csv")
    return out, read_csv_columns(tmp_path / "e.csv"), read_csv_columns(tmp_path / "t.csv")


@pytest.mark.parametrize(
    "model,params,kwargs",
    [
        ("headon", ["hmd_ft=0..500", "vmd_ft=-100..100"], {"hmd_ft": (0, 500), "vmd_ft": (-100, 100)}),
        ("crossing", ["crossing_deg=30..150", "own_speed_kt=120"], {"crossing_deg": (30.0, 150.0), "own_speed_kt": 120}),
        ("hovering", [], {}),
    ],
)
def test_generate_matches_the_cli(model, params, kwargs, tmp_path):
    cli_path, cli_rows, cli_tracks = cli_set(tmp_path, model, 40, 11, params)
    ours = casx.encounters.generate(model, 40, 11, out=tmp_path / "py.casxe", **kwargs)
    assert ours.path == str(tmp_path / "py.casxe")
    assert pathlib.Path(ours.path).read_bytes() == cli_path.read_bytes()
    assert len(ours) == 40 and ours.header["model"] == model and ours.header["seed"] == 11
    assert_same_columns(ours.arrays(), cli_rows)
    assert_same_columns(ours.track_arrays(), cli_tracks)
    again = casx.encounters.read(cli_path)
    assert_same_columns(again.arrays(), cli_rows)


def test_dataframes_and_temporary_sets(tmp_path):
    pd = pytest.importorskip("pandas")
    s = casx.encounters.generate("overtake", 5, seed=2, hmd_ft=100)
    path = pathlib.Path(s.path)
    assert path.exists()
    df = s.encounters
    assert isinstance(df, pd.DataFrame) and len(df) == 5
    assert list(df.columns[:6]) == ["id", "weight", "hmd_ft", "vmd_ft", "rel_heading_deg", "tca_s"]
    np.testing.assert_allclose(df["hmd_ft"], 100.0, atol=1e-6)
    tracks = s.tracks
    assert list(tracks.columns) == ["id", "aircraft", "t_s", "x_ft", "y_ft", "h_ft", "ground_speed_fps",
                                    "heading_deg", "vertical_rate_fps"]
    assert set(tracks["aircraft"]) == {1, 2}
    saved = s.save(tmp_path / "kept.casxe")
    assert saved.header == s.header
    del s, df
    import gc

    gc.collect()
    assert not path.exists(), "a set generated without out= is removed with its object"
    assert pathlib.Path(saved.path).exists()


def test_progress_and_stop(tmp_path):
    calls = []
    casx.encounters.generate("hovering", 5000, progress=lambda d, t: calls.append((d, t)), out=tmp_path / "a.casxe")
    assert calls[-1] == (5000, 5000) and calls[0][0] < 5000

    def stop(done, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        casx.encounters.generate("hovering", 9000, progress=stop, out=tmp_path / "b.casxe")
    assert not (tmp_path / "b.casxe").exists(), "a stopped generation leaves no file"


def test_generate_errors(tmp_path):
    with pytest.raises(ValueError, match="`model` = nope: expected one of llcem"):
        casx.encounters.generate("nope", 3)
    with pytest.raises(ValueError, match="expected one of the parameters of `hovering`: tca_s"):
        casx.encounters.generate("hovering", 3, hmd_ft=3)
    with pytest.raises(ValueError, match="`tca_s`.*to 600"):
        casx.encounters.generate("hovering", 3, tca_s=0)
    with pytest.raises(ValueError, match="wingspan"):
        casx.encounters.generate("headon", 3, wingspan=3)
    with pytest.raises(ValueError, match="hmd_ft"):
        casx.encounters.generate("headon", 3, hmd_ft="lots")
    with pytest.raises(ValueError, match="a range is"):
        casx.encounters.generate("headon", 3, hmd_ft=(1, 2, 3))
    with pytest.raises(ValueError, match="n must be a positive integer"):
        casx.encounters.generate("headon", 0)
    with pytest.raises(FileNotFoundError):
        casx.encounters.read(tmp_path / "missing.casxe")
    (tmp_path / "junk.casxe").write_bytes(b"garbage!" * 10)
    with pytest.raises(ValueError):
        casx.encounters.read(tmp_path / "junk.casxe")
    with pytest.raises(FileNotFoundError):
        casx.encounters.generate("daa:" + str(tmp_path / "missing.daa"), 3)
    with pytest.raises(FileNotFoundError):
        casx.encounters.generate("llcem", 3, model_dir=tmp_path / "no-models")


@pytest.mark.parametrize("model", ["llcem-close", "opsuit", "uncor"])
def test_model_sets_match_the_cli(model, model_dir, tmp_path):
    cli_path, cli_rows, cli_tracks = cli_set(tmp_path, model, 30, 5, extra=["--model-dir", model_dir])
    ours = casx.encounters.generate(model, 30, 5, model_dir=model_dir, out=tmp_path / "py.casxe")
    assert pathlib.Path(ours.path).read_bytes() == cli_path.read_bytes()
    assert_same_columns(ours.arrays(), cli_rows)
    assert_same_columns(ours.track_arrays(), cli_tracks)
    assert ours.model_files and all(f["downloaded_from"] is None for f in ours.model_files)
    assert set(ours.stats) == {"all_zero_columns", "speed_clamps", "rejections"}
