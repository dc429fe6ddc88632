"""Fixtures: the `casx` binary the package is compared with, solved tiny tables, the shared
encounter-model files (skip with a reason when absent; fail when CASX_REQUIRE_SHARED=1)."""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess

import pytest

import casx

REPO = pathlib.Path(__file__).resolve().parents[2]


def run_cli(*args: str, cwd: "os.PathLike[str] | str | None" = None) -> subprocess.CompletedProcess:
    """Run the casx binary; fail the test with its stderr when it fails."""
    result = subprocess.run([str(casx_binary()), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    if result.returncode != 0:
        pytest.fail(f"casx {' '.join(map(str, args))} exited {result.returncode}:\n{result.stderr}")
    return result


_BINARY: "pathlib.Path | None" = None


def casx_binary() -> pathlib.Path:
    """$CASX_BIN, else the workspace's target/release/casx (built with cargo when missing)."""
    global _BINARY
    if _BINARY is not None:
        return _BINARY
    explicit = os.environ.get("CASX_BIN")
    if explicit:
        _BINARY = pathlib.Path(explicit)
        return _BINARY
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    binary = target / "release" / "casx"
    if not binary.exists():
        if shutil.which("cargo") is None:
            pytest.skip("the casx binary is not built and cargo is not on PATH (set CASX_BIN)")
        subprocess.run(["cargo", "build", "--release", "-p", "casx-cli"], cwd=REPO, check=True)
    _BINARY = binary
    return binary


def shared_model_dir() -> pathlib.Path:
    """The MIT LL encounter-model files under ../shared (the Rust tests' convention)."""
    shared = pathlib.Path(os.environ.get("CASX_SHARED_DIR", REPO.parent / "shared"))
    models = shared / "data" / "encounter-models" / "mitll-em-model-manned-bayes"
    if models.is_dir():
        return models
    if os.environ.get("CASX_REQUIRE_SHARED") == "1":
        pytest.fail(f"CASX_REQUIRE_SHARED=1 but the shared data directory {shared} is absent")
    pytest.skip(f"shared data directory {shared} is absent (set CASX_SHARED_DIR or CASX_REQUIRE_SHARED=1)")


@pytest.fixture(scope="session")
def model_dir() -> pathlib.Path:
    return shared_model_dir()


@pytest.fixture(scope="session")
def tables_dir(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    """The three tiny presets, solved by the package (one directory, one table per dimension)."""
    d = tmp_path_factory.mktemp("tables")
    for preset in ("speed-tiny", "horizontal-tiny", "vertical-tiny"):
        casx.solve(preset, d / f"{preset}.casxq").close()
    return d


@pytest.fixture(scope="session")
def table_paths(tables_dir: pathlib.Path) -> "dict[str, pathlib.Path]":
    return {p: tables_dir / f"{p}.casxq" for p in ("speed-tiny", "horizontal-tiny", "vertical-tiny")}
