"""No drift: the package version is the crates' version."""

from __future__ import annotations

import importlib.metadata
import re

import casx
from conftest import REPO, run_cli


def workspace_version() -> str:
    text = (REPO / "Cargo.toml").read_text()
    section = text[text.index("[workspace.package]") :]
    return re.search(r'^version\s*=\s*"([^"]+)"', section, re.M).group(1)


def test_package_version_is_the_crate_version():
    version = workspace_version()
    assert casx.__version__ == version
    assert importlib.metadata.version("casx") == version
    assert run_cli("--version").stdout.split() == ["casx", version]


def test_wheel_ships_stubs_and_marker():
    import pathlib

    package = pathlib.Path(casx.__file__).parent
    assert (package / "py.typed").is_file()
    assert (package / "_native.pyi").is_file()
    assert casx.Table.advisories.__doc__ and casx.simulate.__doc__ and casx.encounters.generate.__doc__
