"""casx.simulate: fly an encounter set with logics in the loop."""

from __future__ import annotations

import os
from typing import Any, List, Optional, Sequence, Tuple, Union

from . import _native
from ._table import Table
from ._util import PathLike, fspath, frame, progress_hook
from .encounters import EncounterSet

TablesLike = Union[None, PathLike, Table, Sequence[Union[PathLike, Table]]]


def _tables(tables: TablesLike) -> Tuple[Optional[str], List[str]]:
    """(directory, files) from a directory, a table file, a Table, or a list of them."""
    if tables is None:
        return None, []
    if isinstance(tables, Table):
        return None, [tables.path]
    if isinstance(tables, (str, os.PathLike)):
        path = fspath(tables, "tables")
        return (path, []) if os.path.isdir(path) else (None, [path])
    files = []
    for t in tables:
        files.append(t.path if isinstance(t, Table) else fspath(t, "tables[...]"))
    return None, files


def simulate(
    encounters: Union[EncounterSet, PathLike],
    own: str,
    intruder: str = "unequipped",
    *,
    tables: TablesLike = None,
    seed: int = 0,
    shard: Optional[str] = None,
    threads: Optional[int] = None,
    belief_samples: int = 5,
    altimetry: str = "analytic",
    coordination: bool = True,
    out: Optional[PathLike] = None,
    progress: Any = None,
    as_frame: bool = True,
) -> Any:
    """Fly an encounter set with logics in the loop (``casx simulate``) and return one row per
    encounter: the columns and values of ``casx simulate``'s CSV (booleans as bool, counts as
    int64, absent times as NaN).

    ``own``: the ownship's logics, ``none`` or letters S, H, V joined by ``+`` (``"S+H"``);
    ``intruder``: ``unequipped`` or its logics. ``tables``: a directory (each dimension's table
    picked by its header, as ``--tables``), a table file, a :class:`casx.Table`, or a list of
    them. ``shard``: ``"I/N"``. ``out``: also write the CSV there (byte for byte the CLI's).
    ``progress``: ``progress(done, total)`` or a tqdm bar; an exception it raises (or Ctrl-C)
    stops the run. ``as_frame=False`` returns a dict of NumPy arrays instead of a DataFrame."""
    path = encounters.path if isinstance(encounters, EncounterSet) else fspath(encounters, "encounters")
    directory, files = _tables(tables)
    columns = _native.simulate(
        path,
        own,
        intruder,
        directory,
        files,
        int(seed),
        shard,
        threads,
        int(belief_samples),
        altimetry,
        bool(coordination),
        None if out is None else fspath(out, "out"),
        progress_hook(progress),
    )
    return frame(columns, as_frame)
