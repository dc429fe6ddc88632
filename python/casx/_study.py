"""casx.study and casx.load_study: the paper's study and its results."""

from __future__ import annotations

import glob
import json
import os
from typing import Any, Callable, Dict, Optional, Tuple

from . import _native
from ._util import PathLike, fspath, pandas, progress_hook, read_csv


class StudyResults:
    """A study directory's results (``casx study --out DIR``): the tables of numbers as pandas
    DataFrames, read from its files."""

    def __init__(self, directory: PathLike) -> None:
        self.dir = fspath(directory, "directory")
        if not os.path.isfile(os.path.join(self.dir, "results.csv")):
            raise FileNotFoundError(
                f"{self.dir}: no results.csv: not a finished casx study directory (run casx.study or `casx study`)"
            )
        pandas()  # fail early, with the install hint, when pandas is missing
        self.results = self._csv("results.csv")
        """``results.csv``: one row per (set, equipage, logics): risk ratio with CI, alert rate, ..."""
        self.alerting_profile = self._csv("alerting_profile.csv")
        self.heading_histograms = self._csv("heading_histograms.csv")
        self.pilot_response = self._csv("pilot_response.csv")
        self.summary: Dict[str, Any] = self._json("summary.json")
        """``summary.json``: the headline figures and the plan."""
        self.options: Dict[str, Any] = self._json("study.json")
        """``study.json``: the options the study was run with."""
        report = os.path.join(self.dir, "report.html")
        self.report: Optional[str] = report if os.path.isfile(report) else None

    def _csv(self, name: str) -> Any:
        path = os.path.join(self.dir, name)
        if not os.path.isfile(path):
            return None
        return read_csv(path)

    def _json(self, name: str) -> Dict[str, Any]:
        path = os.path.join(self.dir, name)
        if not os.path.isfile(path):
            return {}
        with open(path, encoding="utf-8") as f:
            return json.load(f)

    @property
    def runs(self) -> Dict[Tuple[str, str, str], str]:
        """The per-encounter CSV of every run, keyed by (set, equipage, logic tag) (``S+V+H`` is
        tagged ``svh``)."""
        out = {}
        for path in sorted(glob.glob(os.path.join(self.dir, "runs", "*.csv"))):
            stem = os.path.basename(path)[: -len(".csv")]
            parts = stem.split("-")
            if len(parts) >= 3:
                out[("-".join(parts[:-2]), parts[-2], parts[-1])] = path
        return out

    def run(self, set: str, equipage: str, logics: str) -> Any:
        """One run's per-encounter records (the columns of :func:`casx.simulate`); ``logics`` as
        in results.csv (``S+V+H``) or as tagged (``svh``); the unequipped baseline is
        ``("llcem", "eu", "none")``."""
        tag = "none" if logics == "none" else logics.replace("+", "").lower()
        path = self.runs.get((set, equipage, tag))
        if path is None:
            raise KeyError(f"no run {set} {equipage} {logics} in {self.dir}")
        return read_csv(path)

    def __repr__(self) -> str:
        return f"<casx.StudyResults {self.dir!r}: {len(self.results)} result rows>"


def load_study(directory: PathLike) -> StudyResults:
    """The results of a finished study directory as DataFrames (pandas required)."""
    return StudyResults(directory)


def study(
    out: PathLike,
    quick: Optional[bool] = None,
    *,
    n_llcem: Optional[int] = None,
    n_opsuit: Optional[int] = None,
    n_hovering: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    model_dir: Optional[PathLike] = None,
    log: Optional[Callable[[str], Any]] = None,
    progress: Any = None,
    operating_point: str = "default",
    pilot_delay: str = "5,3",
    tiny: bool = False,
    spec: Optional[PathLike] = None,
) -> StudyResults:
    """Run a study into ``out`` (``casx study``) and return its results (:func:`load_study`).
    Rerunning with the same options resumes it.

    The study is ``spec``: a built-in spec's name (``"paper"``, ``"paper-quick"``, ``"paper-tiny"``,
    ``"held"``, ``"held-quick"``, ``"held-tiny"``; ``casx study spec show NAME`` prints one) or a
    spec TOML file (``casx study --spec FILE``). Without ``spec`` it is the paper's study in its
    quick variant (``quick=True``, the default), the full one (``quick=False``) or the tiny one
    (``tiny=True``: the tiny presets and a few hundred encounters, a check of the machinery whose
    numbers mean nothing); ``quick`` and ``tiny`` do not go with ``spec``. ``seed`` is the master
    seed (default: the spec's, 1 in the built-in ones).

    ``log(text)`` hears each step, ``progress(done, total)`` (or a tqdm bar) the progress within
    a step. ``operating_point`` is ``casx study --operating-point``: ``"default"``, ``"paper"`` or
    comma-separated sweep files; ``pilot_delay`` is ``--pilot-delay`` (``"5,3"``, the classic
    pilot; ``"0,0"``, an automated response; or ``"markov"``). Needs the MIT LL encounter-model
    files (see ``model_dir`` in :func:`casx.encounters.generate`)."""
    out = fspath(out, "out")
    if spec is not None and (quick or tiny):
        raise ValueError(
            "spec names the whole study: it does not go with quick or tiny "
            "(the built-in specs paper-quick, paper-tiny, held, ... are their variants)"
        )
    if spec is None and quick is None:
        quick = True
    _native.study(
        out,
        bool(quick),
        n_llcem,
        n_opsuit,
        n_hovering,
        None if seed is None else int(seed),
        threads,
        None if model_dir is None else fspath(model_dir, "model_dir"),
        log,
        progress_hook(progress),
        str(operating_point),
        str(pilot_delay),
        bool(tiny),
        None if spec is None else fspath(spec, "spec"),
    )
    return load_study(out)
