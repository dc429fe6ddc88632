"""casx.Table: a solved Q table, memory-mapped, queried many states at a time."""

from __future__ import annotations

import json
import mmap
import os
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from . import _native
from ._util import PathLike, fspath, is_dataframe


def _identity(st: os.stat_result) -> Tuple[int, int, int, int]:
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)


class Table:
    """A solved Q table file (``casx solve``), opened by memory map.

    Opening reads and checks the header only (the values stay on disk until queried, so a
    multi-gigabyte table opens in milliseconds); ``verify=True`` also checks the payload
    checksum, which reads the whole file (``Table.verify()`` does it later).

    Queries take ``states``: a float64 array whose last axis holds the values of
    :attr:`columns` (the columns of ``casx policy``'s CSV, in order) with ``prev_adv`` as the
    previous advisory's index in :attr:`actions`; or a pandas DataFrame with those column names
    (``prev_adv`` as an index or an action name). Every row is checked first: a NaN, an angle
    outside [-pi, pi], a negative range, speed or tau, or an unknown ``prev_adv`` raises
    ``ValueError`` naming the row and the column, and nothing is computed.

    ``online=True`` (the default) looks each row up as ``casx policy`` does, with the table's
    ``[online]`` settings (similar-speed blend, alert threshold on a first alert; a row beyond
    the last tau layer or the last range cut is no threat: COC); ``online=False`` is the table
    alone, as ``casx policy --raw``. The work runs without the GIL on rayon threads (all cores,
    or ``threads`` of them).
    """

    def __init__(self, path: PathLike, *, verify: bool = False) -> None:
        path = fspath(path, "path")
        before = os.stat(path)
        self._native = _native.Table(path, verify)
        after = os.stat(path)
        if _identity(before) != _identity(after):
            self._native.close()
            raise OSError(f"{path}: the file changed while it was being opened; open it again")
        self._identity = _identity(after)
        self._path = path
        self._info: Optional[Dict[str, Any]] = json.loads(self._native.info_json())
        self._columns: List[str] = list(self._native.columns)
        self._actions: List[str] = list(self._native.actions)
        self._shape: Tuple[int, ...] = tuple(self._native.shape)
        self._data: Optional[np.ndarray] = None

    # -- header -------------------------------------------------------------------------
    @property
    def path(self) -> str:
        """The table file."""
        return self._path

    @property
    def info(self) -> Dict[str, Any]:
        """The header as a dict (the keys of ``casx table info --json`` without the value
        statistics, plus ``kind``, ``name``, ``columns``, ``config``, ``online``)."""
        self._check_open()
        assert self._info is not None
        return json.loads(json.dumps(self._info))

    @property
    def columns(self) -> List[str]:
        """The query columns, in order (``casx policy``'s input columns)."""
        return list(self._columns)

    @property
    def actions(self) -> List[str]:
        """The action (advisory) names, in index order; index 0 is COC."""
        return list(self._actions)

    @property
    def axes(self) -> Dict[str, np.ndarray]:
        """The state axes in table order (the first varies fastest): the cut points of a
        continuous axis, ``arange(count)`` for a discrete one."""
        self._check_open()
        assert self._info is not None
        return {
            a["name"]: np.array(a["cuts"], dtype=np.float64) if a["kind"] == "continuous" else np.arange(a["points"])
            for a in self._info["axes"]
        }

    @property
    def tau(self) -> np.ndarray:
        """The tau value of each layer (s)."""
        self._check_open()
        assert self._info is not None
        return np.array(self._info["tau"], dtype=np.float64)

    @property
    def shape(self) -> Tuple[int, ...]:
        """The shape of :attr:`data`: ``(n_tau, n_{k-1}, ..., n_0, n_actions)`` with ``n_0`` the
        first (fastest) state axis: the shape of ``casx table export --npy``."""
        return self._shape

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return bool(self._native.closed)

    # -- values -------------------------------------------------------------------------
    @property
    def data(self) -> np.ndarray:
        """The table's float32 values as a read-only NumPy view of the file, without a copy:
        shape :attr:`shape`, the layout of ``casx table export --npy``. The view keeps its own
        memory map, so it stays valid after :meth:`close`."""
        self._check_open()
        if self._data is None:
            with open(self._path, "rb") as f:
                st = os.fstat(f.fileno())
                if _identity(st) != self._identity:
                    raise OSError(f"{self._path}: the file was replaced since the table was opened; open it again")
                mapped = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
            count = int(self._native.value_count)
            # The payload ends the file (the format guarantees it; the header was checked).
            offset = st.st_size - 4 * count
            view = np.frombuffer(mapped, dtype="<f4", count=count, offset=offset).reshape(self._shape)
            self._data = view
        return self._data

    def values(self, tau: float) -> np.ndarray:
        """The Q values of every state at ``tau`` (s), float64 of shape ``shape[1:]``: a layer's
        values when ``tau`` is a layer's, else interpolated between the two nearest layers as
        a query interpolates tau. ``ValueError`` outside the layers."""
        self._check_open()
        tau = float(tau)
        return self._native.values(tau)

    def verify(self) -> None:
        """Check the payload checksum (reads the whole file); ``ValueError`` on a mismatch."""
        self._check_open()
        self._native.verify()

    # -- queries ------------------------------------------------------------------------
    def _states(self, states: Any) -> Tuple[np.ndarray, Tuple[int, ...]]:
        """The rows of ``states`` as a C-contiguous (n, columns) float64 array, and the leading
        shape of the input."""
        self._check_open()
        ncols = len(self._columns)
        if is_dataframe(states):
            missing = [c for c in self._columns if c not in states.columns]
            if missing:
                raise ValueError(
                    f"states: the DataFrame has no column {', '.join(repr(m) for m in missing)}; "
                    f"this table needs the columns {', '.join(self._columns)}"
                )
            parts = []
            for name in self._columns:
                col = states[name].to_numpy()
                if name == "prev_adv" and col.dtype.kind in "OUS":
                    index = {a: i for i, a in enumerate(self._actions)}
                    try:
                        col = np.array([index[str(v)] for v in col], dtype=np.float64)
                    except KeyError as e:
                        raise ValueError(
                            f"states column 'prev_adv': {e.args[0]!r} is not an action of this table "
                            f"({', '.join(self._actions)})"
                        ) from None
                elif col.dtype.kind not in "fiub":
                    raise ValueError(f"states column {name!r}: expected numbers, got dtype {col.dtype}")
                parts.append(col.astype(np.float64, copy=False))
            return np.column_stack(parts) if parts else np.empty((0, ncols)), (len(states),)
        if isinstance(states, np.ndarray):
            if states.dtype != np.float64:
                raise ValueError(
                    f"states must be a float64 array, got dtype {states.dtype} "
                    "(convert it with states.astype(numpy.float64))"
                )
            array = states
        else:
            try:
                array = np.asarray(states, dtype=np.float64)
            except (TypeError, ValueError) as e:
                raise ValueError(f"states: not an array of numbers ({e})") from None
        if array.ndim == 0 or array.shape[-1] != ncols:
            got = "a scalar" if array.ndim == 0 else f"shape {array.shape}"
            raise ValueError(
                f"states must have {ncols} columns ({', '.join(self._columns)}) in its last axis, got {got}"
            )
        lead = array.shape[:-1]
        return np.ascontiguousarray(array.reshape(-1, ncols)), lead

    def query(self, states: Any, online: bool = True, threads: Optional[int] = None) -> Tuple[np.ndarray, np.ndarray]:
        """Advisories (int64 action indices) and Q values (float64, one column per action) of
        ``states`` in one pass: ``(advisories(states), q(states))``."""
        rows, lead = self._states(states)
        adv, q = self._native.query(rows, online, True, threads)
        return adv.reshape(lead), q.reshape(lead + (len(self._actions),))

    def advisories(self, states: Any, online: bool = True, threads: Optional[int] = None) -> np.ndarray:
        """The advisory of each state: int64 action indices (see :attr:`actions`), shape
        ``states.shape[:-1]``; the same as ``casx policy``'s ``advisory`` column."""
        rows, lead = self._states(states)
        adv, _ = self._native.query(rows, online, False, threads)
        return adv.reshape(lead)

    def q(self, states: Any, online: bool = True, threads: Optional[int] = None) -> np.ndarray:
        """The Q values of each state: float64 of shape ``states.shape[:-1] + (len(actions),)``,
        bit for bit ``casx policy``'s ``q_<ACTION>`` columns."""
        return self.query(states, online, threads)[1]

    # -- lifetime -----------------------------------------------------------------------
    def close(self) -> None:
        """Release the table; later queries raise ``ValueError``. Views from :attr:`data` stay
        valid (they hold their own map)."""
        self._native.close()
        self._data = None

    def _check_open(self) -> None:
        if self._native.closed:
            raise ValueError(f"table {self._path} is closed (open it again with casx.Table)")

    def __enter__(self) -> "Table":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        if self.closed:
            return f"<casx.Table {self._path!r} (closed)>"
        assert self._info is not None
        return (
            f"<casx.Table {self._info['name']} ({self._info['kind']}): {len(self._actions)} actions, "
            f"{self._shape[0]} tau layers, {self._info['states_per_layer']} states per layer, {self._path!r}>"
        )
