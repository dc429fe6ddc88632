"""casx from Python: solved Q tables, encounter sets, closed-loop simulation and the study of
the casx ACAS X family logics, wrapping the Rust library crates directly.

>>> import casx
>>> table = casx.Table("h.casxq")                      # doctest: +SKIP
>>> table.advisories(states)                           # doctest: +SKIP

- :class:`Table`: a solved table (memory-mapped): ``info``, ``columns``, ``actions``, ``q``,
  ``advisories``, ``values``, and ``data`` (a zero-copy read-only view of the values);
- :func:`logic_config`, :func:`logic_presets`, :func:`solve`;
- :mod:`casx.encounters`: ``generate``, ``read``;
- :func:`simulate`; :func:`stress` (the most likely failures, adaptive stress testing);
  :func:`study`, :func:`load_study`;
- :mod:`casx.gym` (needs ``casx[gym]``): ``EncounterEnv``, a Gymnasium environment in which
  the agent is the ownship's collision avoidance system (imported on first use).

Arrays are NumPy float64 in and out; the work runs without the GIL on rayon threads. Errors are
``ValueError`` for bad input and ``OSError`` for files, with the library's messages.
"""

from __future__ import annotations

from . import _native
from . import encounters
from ._logic import logic_config, logic_presets, solve
from ._simulate import simulate
from ._stress import stress
from ._study import StudyResults, load_study, study
from ._table import Table

__version__: str = _native.__version__
"""The package version: the Rust crates' version (the wheel is built from them)."""

__all__ = [
    "Table",
    "StudyResults",
    "encounters",
    "load_study",
    "logic_config",
    "logic_presets",
    "simulate",
    "stress",
    "solve",
    "study",
    "__version__",
]


def __getattr__(name: str) -> object:
    # casx.gym imports Gymnasium (an optional dependency): only when first used.
    if name == "gym":
        import importlib

        return importlib.import_module(".gym", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
