"""casx.Table against `casx policy` (bit for bit), the zero-copy view against
`casx table export --npy`, and the error messages."""

from __future__ import annotations

import csv
import math
import zlib
import pathlib

import numpy as np
import pytest

import casx
from conftest import run_cli

PRESETS = ("speed-tiny", "horizontal-tiny", "vertical-tiny")


def random_states(table: casx.Table, n: int, seed: int) -> np.ndarray:
    """Rows over (and beyond) the grid: tau past the last layer, ranges past the last cut, speeds
    past the maxima (overflow scaling), every previous advisory, and a few exact grid nodes."""
    rng = np.random.default_rng(seed)
    # The continuous columns are the state axes, in order (the axes' own names may differ).
    axes = dict(zip(table.columns[:-2], list(table.axes.values())))
    tau_max = float(table.tau[-1])
    cols = []
    for name in table.columns:
        if name == "prev_adv":
            cols.append(rng.integers(0, len(table.actions), n).astype(np.float64))
        elif name == "tau_s":
            cols.append(rng.uniform(0.0, 1.2 * tau_max, n))
        elif name in ("theta_rad", "psi_rad"):
            cols.append(rng.uniform(-math.pi, math.pi, n))
        else:
            cuts = axes[name]
            lo, hi = float(cuts[0]), float(cuts[-1])
            span = max(hi - lo, 100.0)
            low = 0.0 if name in ("r_ft", "v_own_fps", "v_int_fps") else lo - 0.1 * span
            cols.append(rng.uniform(low, hi + 0.2 * span, n))
    states = np.column_stack(cols)
    # Exact cut points on some rows (interpolation's single-corner path).
    for j, name in enumerate(table.columns):
        if name in axes:
            states[: n // 10, j] = rng.choice(axes[name], n // 10)
    return states


def write_policy_csv(path: pathlib.Path, table: casx.Table, states: np.ndarray) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(table.columns)
        for row in states:
            # repr(float) is the shortest text that parses back to the same double.
            w.writerow([repr(float(x)) for x in row[:-1]] + [table.actions[int(row[-1])]])


def read_policy_output(path: pathlib.Path, table: casx.Table):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    index = {a: i for i, a in enumerate(table.actions)}
    adv = np.array([index[r["advisory"]] for r in rows], dtype=np.int64)
    q = np.array([[float(r[f"q_{a}"]) for a in table.actions] for r in rows], dtype=np.float64)
    return adv, q


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("online", [True, False])
def test_advisories_and_q_match_casx_policy_bit_for_bit(preset, online, table_paths, tmp_path):
    table = casx.Table(table_paths[preset])
    # More rows than the batch size that runs in table order (4096).
    states = random_states(table, 6000, seed=zlib.crc32(preset.encode()))
    write_policy_csv(tmp_path / "in.csv", table, states)
    args = ["policy", "--table", table.path, "--states", tmp_path / "in.csv", "--out", tmp_path / "out.csv"]
    run_cli(*(args if online else args + ["--raw"]))
    cli_adv, cli_q = read_policy_output(tmp_path / "out.csv", table)
    adv, q = table.query(states, online=online)
    assert adv.dtype == np.int64 and q.dtype == np.float64
    assert q.shape == (len(states), len(table.actions))
    np.testing.assert_array_equal(adv, cli_adv)
    # Bit for bit, not approximately.
    assert np.array_equal(q.view(np.int64), cli_q.view(np.int64))
    np.testing.assert_array_equal(table.advisories(states, online=online), adv)
    np.testing.assert_array_equal(table.q(states, online=online, threads=1).view(np.int64), q.view(np.int64))
    if online:
        assert (adv != 0).any(), "the sample should hold some alerts"


def test_dataframe_input_with_names_or_indices(table_paths):
    pd = pytest.importorskip("pandas")
    table = casx.Table(table_paths["horizontal-tiny"])
    states = random_states(table, 500, seed=7)
    df = pd.DataFrame(states, columns=table.columns)
    df["extra"] = 1.0  # extra columns are ignored, order does not matter
    df = df[df.columns[::-1]]
    expected = table.advisories(states)
    np.testing.assert_array_equal(table.advisories(df), expected)
    named = df.copy()
    named["prev_adv"] = [table.actions[int(i)] for i in df["prev_adv"]]
    np.testing.assert_array_equal(table.advisories(named), expected)
    with pytest.raises(ValueError, match="no column 'r_ft'"):
        table.advisories(df.drop(columns=["r_ft"]))
    named.loc[3, "prev_adv"] = "XX"
    with pytest.raises(ValueError, match="'XX' is not an action"):
        table.advisories(named)


def test_leading_shape_and_single_state(table_paths):
    table = casx.Table(table_paths["vertical-tiny"])
    states = random_states(table, 24, seed=3)
    flat = table.query(states)
    adv, q = table.query(states.reshape(2, 3, 4, -1))
    assert adv.shape == (2, 3, 4) and q.shape == (2, 3, 4, len(table.actions))
    np.testing.assert_array_equal(adv.ravel(), flat[0])
    one = table.advisories(states[5])
    assert one.shape == () and int(one) == flat[0][5]
    empty_adv, empty_q = table.query(np.empty((0, len(table.columns))))
    assert empty_adv.shape == (0,) and empty_q.shape == (0, len(table.actions))
    # A list of lists is converted.
    np.testing.assert_array_equal(table.advisories(states[:3].tolist()), flat[0][:3])


def test_columns_are_casx_policy_columns(table_paths, tmp_path):
    for preset in PRESETS:
        table = casx.Table(table_paths[preset])
        (tmp_path / "empty.csv").write_text("x\n1\n")
        import subprocess
        from conftest import casx_binary

        r = subprocess.run(
            [str(casx_binary()), "policy", "--table", table.path, "--states", str(tmp_path / "empty.csv"),
             "--out", str(tmp_path / "o.csv")], capture_output=True, text=True)
        assert r.returncode == 2
        assert f"needs the columns {','.join(table.columns)}" in r.stderr, r.stderr


def test_info_actions_axes(table_paths, tmp_path):
    table = casx.Table(table_paths["horizontal-tiny"])
    info = table.info
    assert info["kind"] == "horizontal" and info["name"] == "horizontal-tiny"
    assert info["actions"] == table.actions == ["COC", "WL", "WR", "SL", "SR"]
    assert info["columns"] == table.columns
    assert info["memory_mapped"] is True and info["payload_checked_at_open"] is False
    assert info["config"]["grid"]["r_ft"]["values"][:3] == [0.0, 250.0, 500.0]
    cli = __import__("json").loads(run_cli("table", "info", table.path, "--json").stdout)
    for key in ("axes", "states_per_layer", "actions", "tau", "logic_hash", "format_version"):
        assert info[key] == cli[key], key
    assert list(table.axes) == [a["name"] for a in cli["axes"]]
    assert table.shape == tuple(
        [len(cli["tau"])] + [a["points"] for a in reversed(cli["axes"])] + [len(cli["actions"])]
    )
    assert "horizontal-tiny" in repr(table)


def test_zero_copy_view_matches_npy_export(table_paths, tmp_path):
    for preset in PRESETS:
        table = casx.Table(table_paths[preset])
        run_cli("table", "export", table.path, "--npy", tmp_path / "t.npy")
        exported = np.load(tmp_path / "t.npy")
        view = table.data
        assert view.dtype == np.float32 and view.shape == exported.shape == table.shape
        assert np.array_equal(view.view(np.int32), exported.view(np.int32))
        assert not view.flags.writeable and not view.flags.owndata
        with pytest.raises(ValueError):
            view.flags.writeable = True
        with pytest.raises(ValueError):
            view[0] = 1.0
        table.close()
        assert float(view.ravel()[-1]) == float(exported.ravel()[-1])  # the view outlives close()


def test_values_at_layers_and_between(table_paths):
    table = casx.Table(table_paths["horizontal-tiny"])
    data = table.data
    for k, tau in enumerate(table.tau):
        assert np.array_equal(table.values(tau), data[k].astype(np.float64))
    mid = 0.25 * table.tau[2] + 0.75 * table.tau[3]
    v = table.values(mid)
    np.testing.assert_allclose(v, 0.25 * data[2] + 0.75 * data[3], rtol=1e-6, atol=1e-7)
    # A node's value is what a query at that node and tau gives (the same sum).
    axes = table.axes
    names = list(axes)
    idx = {"r_ft": 5, "theta_rad": 3, "psi_rad": 11, "v_own_fps": 0, "v_int_fps": 0, "prev": 2}
    state = [axes[n][idx[n]] for n in names[:5]] + [mid, idx["prev"]]
    q = table.q(np.array([state]), online=False)[0]
    node = v[idx["prev"], 0, 0, idx["psi_rad"], idx["theta_rad"], idx["r_ft"]]
    assert np.array_equal(q, node)
    with pytest.raises(ValueError, match="outside the table's layers"):
        table.values(table.tau[-1] + 1)
    with pytest.raises(ValueError, match="outside the table's layers"):
        table.values(float("nan"))


def test_bad_states_are_refused_with_clear_messages(table_paths):
    table = casx.Table(table_paths["horizontal-tiny"])
    good = np.array([[3000.0, 0.3, -2.5, 200.0, 200.0, 0.0, 0.0]])
    cases = [
        (0, float("nan"), "row 0: column `r_ft`: NaN is not finite"),
        (1, float("inf"), "column `theta_rad`: inf is not finite"),
        (1, 4.0, "theta_rad must be within [-pi, pi]"),
        (0, -1.0, "r_ft must be >= 0"),
        (3, -5.0, "speeds must be >= 0"),
        (5, -1.0, "tau_s must be >= 0"),
        (6, 7.0, "column `prev_adv`: 7 is not an action index of this table (0..4: 0 COC"),
        (6, 1.5, "column `prev_adv`: 1.5 is not an action index"),
    ]
    for column, value, message in cases:
        states = np.repeat(good, 4, axis=0)
        states[2, column] = value
        with pytest.raises(ValueError) as e:
            table.advisories(states)
        text = str(e.value)
        assert message.replace("row 0", "row 2") in text, text
        assert "1 invalid state row(s) of 4" in text
    many = np.repeat(good, 50, axis=0)
    many[:, 0] = np.nan
    with pytest.raises(ValueError, match=r"(?s)50 invalid state row\(s\) of 50.*and 45 more"):
        table.q(many)
    with pytest.raises(ValueError, match="must be a float64 array, got dtype int64"):
        table.advisories(good.astype(np.int64))
    with pytest.raises(ValueError, match="must be a float64 array, got dtype float32"):
        table.advisories(good.astype(np.float32))
    with pytest.raises(ValueError, match=r"must have 7 columns .* got shape \(1, 6\)"):
        table.advisories(good[:, :6])
    with pytest.raises(ValueError, match="got a scalar"):
        table.advisories(1.0)
    with pytest.raises(ValueError, match="not an array of numbers"):
        table.advisories([["a"] * 7])
    with pytest.raises(ValueError, match="threads must be at least 1"):
        table.advisories(good, threads=0)


def test_closed_table(table_paths):
    with casx.Table(table_paths["speed-tiny"]) as table:
        assert not table.closed
    assert table.closed
    assert "closed" in repr(table)
    for call in (lambda: table.advisories(np.zeros((1, 7))), lambda: table.values(0.0), lambda: table.info,
                 lambda: table.data, table.verify):
        with pytest.raises(ValueError, match="is closed"):
            call()
    table.close()  # twice is fine


def test_file_errors(table_paths, tmp_path):
    with pytest.raises(FileNotFoundError):
        casx.Table(tmp_path / "missing.casxq")
    (tmp_path / "junk.casxq").write_bytes(b"not a table at all, just bytes" * 4)
    with pytest.raises(ValueError, match="not a casx Q table"):
        casx.Table(tmp_path / "junk.casxq")
    # A flipped payload byte: the deferred check finds it, verify=True at open too.
    data = bytearray(table_paths["vertical-tiny"].read_bytes())
    data[-9] ^= 0x40
    (tmp_path / "flipped.casxq").write_bytes(bytes(data))
    table = casx.Table(tmp_path / "flipped.casxq")
    with pytest.raises(ValueError, match="payload checksum"):
        table.verify()
    with pytest.raises(ValueError, match="payload checksum"):
        casx.Table(tmp_path / "flipped.casxq", verify=True)
    casx.Table(table_paths["vertical-tiny"], verify=True).verify()
    with pytest.raises(TypeError, match="path must be a path"):
        casx.Table(3)


def test_replaced_file_is_detected_by_the_view(table_paths, tmp_path):
    import shutil

    path = tmp_path / "t.casxq"
    shutil.copyfile(table_paths["vertical-tiny"], path)
    table = casx.Table(path)
    shutil.copyfile(table_paths["horizontal-tiny"], tmp_path / "other")
    (tmp_path / "other").replace(path)
    with pytest.raises(OSError, match="replaced since the table was opened"):
        table.data
