"""examples/python/policy_slice.py runs and writes a PNG."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import REPO


def test_policy_slice_example_writes_a_png(table_paths, tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "slice.png"
    result = subprocess.run(
        [sys.executable, str(REPO / "examples" / "python" / "policy_slice.py"), "--table",
         str(table_paths["horizontal-tiny"]), "--psi-deg", "180", "90", "--points", "60", "--out", str(out)],
        capture_output=True, text=True, cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    wrong = subprocess.run(
        [sys.executable, str(REPO / "examples" / "python" / "policy_slice.py"), "--table",
         str(table_paths["vertical-tiny"]), "--out", str(tmp_path / "x.png")],
        capture_output=True, text=True, cwd=tmp_path,
    )
    assert wrong.returncode == 2 and "needs a horizontal one" in wrong.stderr
