"""Shared helpers: pandas on demand, progress hooks, paths."""

from __future__ import annotations

import os
from typing import Any, Callable, Mapping, Optional, Union

import numpy as np

PathLike = Union[str, "os.PathLike[str]"]
ProgressHook = Callable[[int, int], Any]


def pandas() -> Any:
    """The pandas module, imported on first use (casx imports without it)."""
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "this casx function returns a pandas DataFrame: install pandas "
            "(pip install pandas), or pass as_frame=False for a dict of NumPy arrays"
        ) from e
    return pd


def read_csv(path: PathLike) -> Any:
    """A CSV written by casx as a DataFrame, every float parsed back to the exact double (the
    default from pandas 3 on, `float_precision="round_trip"` before)."""
    pd = pandas()
    if int(pd.__version__.split(".")[0]) >= 3:
        return pd.read_csv(path)
    return pd.read_csv(path, float_precision="round_trip")


def is_dataframe(x: Any) -> bool:
    """Whether `x` is a pandas DataFrame (without importing pandas when it is not loaded)."""
    import sys

    pd = sys.modules.get("pandas")
    return pd is not None and isinstance(x, pd.DataFrame)


def frame(columns: Mapping[str, np.ndarray], as_frame: bool) -> Any:
    """A DataFrame of `columns` (in order), or the dict itself when `as_frame` is false."""
    if not as_frame:
        return dict(columns)
    return pandas().DataFrame(dict(columns), copy=False)


def progress_hook(progress: Any) -> Optional[ProgressHook]:
    """A callable `hook(done, total)` for `progress`: None, a callable taking (done, total), or a
    tqdm-like bar (an object with `update`, `total` and `n`), which is advanced to `done` and
    reset when a new step starts over from 0."""
    if progress is None:
        return None
    if hasattr(progress, "update") and hasattr(progress, "n"):
        bar = progress

        def advance(done: int, total: int) -> None:
            if done < bar.n:
                if hasattr(bar, "reset"):
                    bar.reset(total=total)
                else:
                    bar.n = 0
            if bar.total != total:
                bar.total = total
                if hasattr(bar, "refresh"):
                    bar.refresh()
            if done > bar.n:
                bar.update(done - bar.n)

        return advance
    if callable(progress):
        return progress
    raise TypeError(
        f"progress must be a callable progress(done, total) or a tqdm-like bar, got {type(progress).__name__}"
    )


def fspath(path: PathLike, what: str) -> str:
    """`os.fspath(path)`, with an error naming the argument."""
    try:
        return os.fspath(path)
    except TypeError:
        raise TypeError(f"{what} must be a path (str or os.PathLike), got {type(path).__name__}") from None
