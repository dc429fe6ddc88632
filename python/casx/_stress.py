"""casx.stress: adaptive stress testing, the most likely failures of logics on encounters."""

from __future__ import annotations

import json
from typing import Any, Iterable, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _native
from ._util import PathLike, fspath, frame, progress_hook
from .encounters import EncounterSet

IndexLike = Union[None, int, str, range, Sequence[int]]


def _indices(index: IndexLike, count: int) -> List[int]:
    """The encounters searched: all (None), one index, a range, ``"I..J"`` / ``"I,J..K"`` text
    (``casx stress --index``), or a sequence of indices; sorted, without repeats."""
    if index is None:
        return list(range(count))
    if isinstance(index, bool):
        raise ValueError(f"index must be an index, a range, 'I..J' text or a list, got {index!r}")
    if isinstance(index, (int, np.integer)):
        items: Iterable[int] = [int(index)]
    elif isinstance(index, range):
        items = index
    elif isinstance(index, str):
        items = []
        for part in index.split(","):
            lo, sep, hi = part.partition("..")
            try:
                start = int(lo)
                end = int(hi) if sep else start + 1
            except ValueError:
                raise ValueError(f"index {index!r}: expected I, I..J (I < J) or a comma list of them") from None
            if start >= end:
                raise ValueError(f"index {index!r}: expected I, I..J (I < J) or a comma list of them")
            items = [*items, *range(start, end)]
    else:
        items = [int(i) for i in index]
    out = sorted(set(int(i) for i in items))
    if any(i < 0 for i in out):
        raise ValueError(f"index {index!r}: indices are >= 0")
    if not out:
        raise ValueError(f"index {index!r}: no encounter to search")
    return out


def stress(
    encounters: Union[EncounterSet, PathLike],
    own: str,
    intruder: str = "unequipped",
    *,
    tables: PathLike,
    index: IndexLike = None,
    budget: int = 1000,
    method: Union[str, Sequence[str]] = ("mcts", "ce", "mc"),
    seed: int = 0,
    keep: int = 10,
    settings: Optional[Mapping[str, Any]] = None,
    threads: Optional[int] = None,
    belief_samples: int = 5,
    altimetry: str = "analytic",
    progress: Any = None,
    as_frame: bool = True,
) -> Any:
    """Search encounters for their most likely NMACs (``casx stress``: MCTS with progressive
    widening over per-second disturbance seeds, the cross-entropy method over the disturbance
    distributions, direct Monte Carlo; ``budget`` simulations per encounter and method) and
    return every failure found, one row each: the columns and values of ``casx stress``'s
    ``failures.csv`` (``encounter, id, method, rank, iteration, log_likelihood, nmac_s, hmd_ft,
    vmd_ft, replay_index, advisories``; ``replay_index`` NaN for a failure whose disturbances
    were not kept). ``.attrs["summary"]`` holds POMDPStressTesting's metrics per encounter and
    method (``simulations, failures, failure_rate, first_failure_index,
    best_log_likelihood``), as ``summary.json``.

    ``own`` / ``intruder``: logics as for :func:`casx.simulate`; ``tables``: the directory of
    solved tables. ``index``: the encounters searched (all by default; an index, a range,
    ``"I..J"`` text or a list). ``method``: ``"mcts"``, ``"ce"``, ``"mc"``, a comma list or a
    sequence. ``seed``: the master seed (the simulator's per-encounter draws as
    ``casx simulate --seed``, and the searches' streams): the same failures at any thread
    count. ``keep``: how many of each method's most likely failures per encounter keep their
    disturbances (at least 1). ``settings``: the searches' settings as ``casx stress
    --settings`` reads them (a dict of ``casx_stress::SearchSettings``: ``reward``, ``mcts``,
    ``ce``, ``model``, ``window_lead_s``; its budget, seed and kept sequences are the arguments').
    ``progress``: ``progress(done, total)`` per encounter, or a tqdm bar.
    ``as_frame=False`` returns ``(failures, summary)`` as dicts of arrays and lists."""
    path = encounters.path if isinstance(encounters, EncounterSet) else fspath(encounters, "encounters")
    if isinstance(budget, bool) or not isinstance(budget, (int, np.integer)):
        raise ValueError(f"budget must be an integer number of simulations, got {budget!r}")
    if budget < 1:
        raise ValueError(f"invalid search setting `budget` = {budget}: expected at least 1 simulation per encounter")
    methods = [m.strip() for m in method.split(",")] if isinstance(method, str) else [str(m) for m in method]
    count = len(encounters) if isinstance(encounters, EncounterSet) else len(EncounterSet(path))
    failures, summary = _native.stress(
        path,
        _indices(index, count),
        own,
        intruder,
        fspath(tables, "tables"),
        int(budget),
        methods,
        int(seed),
        int(keep),
        None if settings is None else json.dumps(dict(settings)),
        threads,
        int(belief_samples),
        altimetry,
        progress_hook(progress),
    )
    if not as_frame:
        return failures, summary
    result = frame(failures, True)
    result.attrs["summary"] = frame(summary, True)
    return result
