"""Encounter sets: generate them with the casx generators, read ``.casxe`` files, and get their
rows and tracks as pandas DataFrames (or dicts of NumPy arrays) with the columns of
``casx encounters export``."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import weakref
from typing import Any, Dict, Optional

import numpy as np

from . import _native
from ._util import PathLike, fspath, frame, progress_hook

__all__ = ["EncounterSet", "generate", "read"]


class EncounterSet:
    """An encounter-set file (``.casxe``) and its header.

    :attr:`encounters` and :attr:`tracks` read the file (the rows of ``casx encounters export
    --csv`` and ``--tracks``); pass the set itself to :func:`casx.simulate`."""

    def __init__(self, path: PathLike, *, _owned_dir: Optional[str] = None) -> None:
        self._path = fspath(path, "path")
        self._header: Dict[str, Any] = json.loads(_native.set_header_json(self._path))
        self.stats: Dict[str, int] = {}
        """Sampling counters of the generation (empty for a set read from a file)."""
        self.model_files: list = []
        """Where each model file came from (found, or downloaded from a URL)."""
        if _owned_dir is not None:
            # A set generated without `out` lives in a temporary directory removed with it.
            weakref.finalize(self, shutil.rmtree, _owned_dir, True)

    @property
    def path(self) -> str:
        """The set file."""
        return self._path

    @property
    def header(self) -> Dict[str, Any]:
        """The header: model, parameters, seed, first_index, count, variable_names, generator."""
        return json.loads(json.dumps(self._header))

    def __len__(self) -> int:
        return int(self._header["count"])

    def arrays(self) -> Dict[str, np.ndarray]:
        """One entry per encounter: ``id, weight, hmd_ft, vmd_ft, rel_heading_deg, tca_s`` and the
        model's variables (the columns of ``casx encounters export --csv``)."""
        return _native.set_columns(self._path)

    def track_arrays(self) -> Dict[str, np.ndarray]:
        """The 1 Hz states of both aircraft (aircraft 1 = ownship, 2 = intruder): the columns of
        ``casx encounters export --tracks``."""
        return _native.track_columns(self._path)

    @property
    def encounters(self) -> Any:
        """:meth:`arrays` as a pandas DataFrame."""
        return frame(self.arrays(), True)

    @property
    def tracks(self) -> Any:
        """:meth:`track_arrays` as a pandas DataFrame."""
        return frame(self.track_arrays(), True)

    def save(self, path: PathLike) -> "EncounterSet":
        """Copy the set file to ``path`` (atomically) and return the set there."""
        path = fspath(path, "path")
        directory = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=".tmp")
        os.close(fd)
        try:
            shutil.copyfile(self._path, tmp)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return EncounterSet(path)

    def __repr__(self) -> str:
        h = self._header
        return f"<casx.encounters.EncounterSet {h['model']}: {h['count']} encounters, seed {h['seed']}, {self._path!r}>"


def _param_text(name: str, value: Any) -> str:
    """A generator parameter as the CLI's ``--param`` text: a number, or a ``(lo, hi)`` range."""
    if isinstance(value, (tuple, list)):
        if len(value) != 2:
            raise ValueError(f"parameter {name!r}: a range is (lo, hi), got {value!r}")
        return f"{_param_text(name, value[0])}..{_param_text(name, value[1])}"
    if isinstance(value, bool):
        raise ValueError(f"parameter {name!r}: expected a number or a (lo, hi) range, got {value!r}")
    if isinstance(value, (int, float, np.integer, np.floating)):
        return repr(float(value))
    if isinstance(value, str):
        return value
    raise ValueError(f"parameter {name!r}: expected a number or a (lo, hi) range, got {value!r}")


def generate(
    model: str,
    n: int,
    seed: int = 0,
    *,
    out: Optional[PathLike] = None,
    first: int = 0,
    threads: Optional[int] = None,
    model_dir: Optional[PathLike] = None,
    progress: Any = None,
    **params: Any,
) -> EncounterSet:
    """Generate ``n`` encounters of a set (``casx encounters generate``).

    ``model``: ``llcem``, ``llcem-close``, ``opsuit``, ``hovering``, ``uncor``,
    ``uncor-rotorcraft``, ``headon``, ``overtake``, ``crossing`` or ``daa:FILE``. Encounter ``i``
    depends only on (``seed``, ``i``); ``first`` is the global index of the first one (a shard).
    ``**params``: generator parameters (``hmd_ft=(0, 500)``, ``own_speed_kt=120``) for the sets
    that take them. ``out``: the file to write (default: a temporary file removed with the
    returned set). ``model_dir``: where the MIT LL model files are (else ``$CASX_MODEL_DIR``,
    ``../shared``, the user cache, then a download). ``progress``: ``progress(done, total)`` or a
    tqdm bar; an exception it raises (or Ctrl-C) stops the generation."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    owned = None
    if out is None:
        owned = tempfile.mkdtemp(prefix="casx-set-")
        target = os.path.join(owned, f"{model.replace(':', '_').replace(os.sep, '_')}.casxe")
    else:
        target = fspath(out, "out")
    param_list = [(k, _param_text(k, v)) for k, v in params.items()]
    try:
        _, stats, sources = _native.generate_set(
            model,
            int(n),
            int(seed),
            target,
            param_list,
            int(first),
            threads,
            None if model_dir is None else fspath(model_dir, "model_dir"),
            progress_hook(progress),
        )
    except BaseException:
        if owned is not None:
            shutil.rmtree(owned, ignore_errors=True)
        raise
    result = EncounterSet(target, _owned_dir=owned)
    result.stats = json.loads(stats)
    result.model_files = json.loads(sources)
    return result


def read(path: PathLike) -> EncounterSet:
    """Open an encounter-set file (``.casxe``); ``OSError`` if it cannot be read, ``ValueError``
    if it is not a valid set."""
    return EncounterSet(path)
