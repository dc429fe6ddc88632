"""Logic configurations and the solver."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

from . import _native
from ._table import Table
from ._util import PathLike, fspath, progress_hook

ConfigLike = Union[str, "os.PathLike[str]", Mapping[str, Any]]


def logic_presets() -> List[Tuple[str, str, str]]:
    """The built-in logic configurations as (name, kind, summary), as ``casx logic list``."""
    return [tuple(p) for p in _native.logic_presets()]  # type: ignore[misc]


def _config_source(config: ConfigLike) -> Tuple[str, bool]:
    """(text, is_toml) for the native functions: a preset name or ``.toml`` path as is, TOML
    text (it has a newline), or a dict (``logic_config``'s, edited) converted to TOML."""
    if isinstance(config, Mapping):
        return _native.config_json_to_toml(json.dumps(dict(config))), True
    if isinstance(config, str) and "\n" in config:
        return config, True
    return fspath(config, "config"), False


def logic_config(name: ConfigLike) -> Dict[str, Any]:
    """A logic configuration as a dict: a preset name (``casx logic list``), a ``.toml`` file,
    TOML text, or a dict (checked and completed). Every key of the schema is there; edit it and
    pass it to :func:`solve`. ``ValueError`` names the key that is wrong."""
    text, is_toml = _config_source(name)
    return json.loads(_native.logic_config_json(text, is_toml))


def solve(
    config: ConfigLike,
    out: PathLike,
    *,
    threads: Optional[int] = None,
    max_memory_gib: Optional[float] = None,
    progress: Any = None,
) -> Table:
    """Solve a logic's MDP into the table file ``out`` and open it (``casx solve``).

    ``config``: a preset name, a ``.toml`` path, TOML text, or a dict from :func:`logic_config`.
    ``progress``: ``progress(done, total)`` after each warm-start iteration and layer, or a tqdm
    bar (``progress=tqdm()``); an exception it raises is raised when the solve returns (a solve
    cannot be stopped midway). ``max_memory_gib``: refuse a solve whose memory estimate is
    larger (default 16 GiB). The work runs without the GIL on ``threads`` rayon threads (all
    cores by default)."""
    text, is_toml = _config_source(config)
    out = fspath(out, "out")
    _native.solve(text, out, is_toml, threads, max_memory_gib, progress_hook(progress))
    return Table(out)
