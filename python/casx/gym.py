"""A Gymnasium environment in which the agent is the ownship's collision avoidance system.

>>> import casx.gym
>>> env = casx.gym.EncounterEnv()                        # doctest: +SKIP
>>> obs, info = env.reset(seed=1)                        # doctest: +SKIP
>>> obs, reward, terminated, truncated, info = env.step(0)  # doctest: +SKIP

The agent answers for the ownship's logic of one solved table (V, H or S) on encounters of a casx
set, flown by the closed loop of ``casx simulate`` (surveillance noise, tracker, pilot model,
the intruder unequipped or flying its own logics):

- the **observation** is the state the table is queried at (the tracker's mean, one belief
  sample) in the columns of :attr:`casx.Table.columns` (``casx policy``'s): for V ``h_ft,
  v_own_fps, v_int_fps, tau_s, prev_adv``; for H and S ``r_ft, theta_rad, psi_rad, v_own_fps,
  v_int_fps, tau_s, prev_adv``. A state that is no threat has ``tau_s`` one table step beyond the
  last layer (``no_threat_tau_s``), which ``Table.advisories`` answers with COC;
- the **action** is an advisory (``Discrete`` over the table's actions, :attr:`advisories`): the
  logic's answer at the decision (the system's clear-of-conflict hysteresis and the pilot's
  response apply as in the closed loop);
- the **reward** is the logic's MDP reward (the costs its table was solved with) of the state and
  the action, in the tau layer nearest the state's tau (the last for no threat);
- a **step** is one decision: the agent is asked exactly where the closed loop asks its logic
  (after track initiation, outside an advisory's hold, when the logic may find a threat), and
  the seconds in between are flown without asking. ``terminated`` at the encounter's end.

``info`` carries ``t_s`` (the decision's time), ``nmac``, ``miss_distance`` (below 1 only inside
the NMAC cylinder), ``min_hsep_ft``, ``min_vsep_ft``, ``log_likelihood`` (the flight's, under
the disturbance models), ``logic_advisory`` (what the table itself answers at the new
observation), ``action_mask`` (int8, 1 for the advisories coordination allows there: all of
them unless an equipped intruder leads with a sense; the closed loop's logic answers among
them, an agent may answer outside them), ``index`` and ``sim_seed``; at the end ``hmd_ft``, ``vmd_ft`` and ``record`` (the
encounter's row of ``casx simulate``). An agent answering ``logic_advisory`` flies
``casx.simulate(..., belief_samples=1, seed=sim_seed)``'s run of the encounter bit for bit.
"""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
import tempfile
from typing import Any, Dict, Optional, Tuple, Union

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _native
from . import encounters as _encounters
from ._logic import logic_config, solve
from ._table import Table
from ._util import PathLike, fspath

__all__ = ["EncounterEnv", "cache_dir", "cached_table"]

DEFAULT_TABLE = "vertical-tiny"
"""The preset the environment flies without a ``table``: solved on first use and cached."""

DEFAULT_ENCOUNTERS = "headon"
"""The set generated without ``encounters`` (a geometry set: no model files needed)."""


def cache_dir() -> pathlib.Path:
    """Where solved presets are cached: ``$CASX_CACHE_DIR``, else ``$XDG_CACHE_HOME/casx``, else
    ``~/.cache/casx``."""
    explicit = os.environ.get("CASX_CACHE_DIR")
    if explicit:
        return pathlib.Path(explicit)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = pathlib.Path(xdg) if xdg else pathlib.Path.home() / ".cache"
    return base / "casx"


def cached_table(preset: str, directory: Optional[PathLike] = None) -> str:
    """The table of a logic preset, solved on first use into the cache (:func:`cache_dir`, or
    ``directory``) and reused after. The file name carries a digest of the preset's full
    configuration and the package version, so a changed preset or solver is solved again. The
    table is solved to a temporary name and renamed: a concurrent or interrupted first use never
    leaves a partial table under the final name."""
    config = logic_config(preset)
    digest = hashlib.sha256(
        json.dumps([config, _native.__version__], sort_keys=True).encode()
    ).hexdigest()[:16]
    root = pathlib.Path(fspath(directory, "directory")) if directory is not None else cache_dir()
    tables = root / "tables"
    path = tables / f"{preset}-{digest}.casxq"
    if path.exists():
        return str(path)
    tables.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=tables, prefix=f".{preset}-", suffix=".casxq")
    os.close(fd)
    try:
        solve(config, tmp).close()
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return str(path)


def _table_path(table: Union[None, str, PathLike, Table]) -> str:
    if table is None:
        return cached_table(DEFAULT_TABLE)
    if isinstance(table, Table):
        return table.path
    path = fspath(table, "table")
    if os.path.exists(path) or os.sep in path or path.endswith(".casxq"):
        return path
    # Not a file: a preset name.
    return cached_table(path)


class EncounterEnv(gymnasium.Env):
    """The ownship's collision avoidance system as a Gymnasium environment (see the module docs).

    ``table``: the agent's table: a :class:`casx.Table`, a table file, or a logic preset name
    (solved on first use and cached, :func:`cached_table`); default ``vertical-tiny``.
    ``encounters``: an :class:`casx.encounters.EncounterSet`, a ``.casxe`` file, or a set name of
    :func:`casx.encounters.generate` (``n`` encounters from ``set_seed``, ``**params`` its
    generator parameters); default ``n = 100`` ``headon`` encounters. ``intruder``:
    ``unequipped`` or the intruder's logics (``"V"``), flown from the tables directory
    ``intruder_tables``. ``altimetry`` and ``coordination`` as :func:`casx.simulate`.
    """

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        table: Union[None, str, PathLike, Table] = None,
        encounters: Union[None, str, PathLike, _encounters.EncounterSet] = None,
        *,
        n: int = 100,
        set_seed: int = 0,
        intruder: str = "unequipped",
        intruder_tables: Optional[PathLike] = None,
        altimetry: str = "analytic",
        coordination: bool = True,
        model_dir: Optional[PathLike] = None,
        **params: Any,
    ) -> None:
        super().__init__()
        self.table_path: str = _table_path(table)
        """The agent's table file (open it with :class:`casx.Table` for its Q values)."""
        if encounters is None:
            encounters = DEFAULT_ENCOUNTERS
        if isinstance(encounters, _encounters.EncounterSet):
            self.encounter_set = encounters
        else:
            path = fspath(encounters, "encounters")
            if os.path.exists(path) or os.sep in path or path.endswith(".casxe"):
                self.encounter_set = _encounters.read(path)
            else:
                self.encounter_set = _encounters.generate(
                    path, n, set_seed, model_dir=model_dir, **params
                )
        """The encounter set flown (the generated set is kept alive with the environment)."""
        self._native = _native.AgentEnv(
            self.table_path,
            self.encounter_set.path,
            intruder,
            None if intruder_tables is None else fspath(intruder_tables, "intruder_tables"),
            altimetry,
            bool(coordination),
        )
        low = np.asarray(self._native.low, dtype=np.float64)
        high = np.asarray(self._native.high, dtype=np.float64)
        self.observation_space = spaces.Box(low=low, high=high, dtype=np.float64)
        self.action_space = spaces.Discrete(len(self._native.advisories))
        self.advisories: Tuple[str, ...] = tuple(self._native.advisories)
        """The advisories, in action index order (``advisories[0]`` is COC)."""
        self.columns: Tuple[str, ...] = tuple(self._native.columns)
        """The observation's columns (those of :attr:`casx.Table.columns`)."""
        self.no_threat_tau_s: float = float(self._native.no_threat_tau_s)
        """The ``tau_s`` of an observation that is no threat."""
        self.dimension: str = self._native.dimension
        self._obs = self._no_threat()
        self._episode: Dict[str, Any] = {}
        self._ended = True
        self._never_asked = False
        self._last_reply: Dict[str, Any] = {}

    def __len__(self) -> int:
        return int(self._native.count)

    def _no_threat(self) -> np.ndarray:
        obs = np.clip(np.zeros(len(self.columns)), self.observation_space.low, self.observation_space.high)
        obs[self.columns.index("tau_s")] = self.no_threat_tau_s
        obs[self.columns.index("prev_adv")] = 0.0
        return obs

    def _info(self, reply: Dict[str, Any]) -> Dict[str, Any]:
        info: Dict[str, Any] = dict(self._episode)
        for key in ("t_s", "nmac", "miss_distance", "min_hsep_ft", "min_vsep_ft", "log_likelihood", "logic_advisory"):
            if key in reply:
                info[key] = reply[key]
        if reply.get("action_mask") is not None:
            info["action_mask"] = np.asarray(reply["action_mask"], dtype=np.int8)
        if "record" in reply:
            record = json.loads(reply["record"])
            info["record"] = record
            info["hmd_ft"] = record["hmd_ft"]
            info["vmd_ft"] = record["vmd_ft"]
            info["nmac"] = record["nmac"]
        return info

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        """Pick an encounter and a simulation seed from ``seed`` (or ``options["index"]`` and
        ``options["sim_seed"]``) and fly it to the agent's first decision."""
        super().reset(seed=seed)
        options = dict(options or {})
        index = options.pop("index", None)
        sim_seed = options.pop("sim_seed", None)
        if options:
            raise ValueError(f"options: unknown keys {sorted(options)}; expected index, sim_seed")
        if index is None:
            index = int(self.np_random.integers(len(self)))
        if sim_seed is None:
            sim_seed = int(self.np_random.integers(2**63))
        reply = self._native.reset(int(index), int(sim_seed))
        self._episode = {"index": int(index), "sim_seed": int(sim_seed)}
        self._last_reply = reply
        self._ended = self._never_asked = reply["observation"] is None
        self._obs = self._no_threat() if self._ended else np.asarray(reply["observation"], dtype=np.float64)
        return self._obs.copy(), self._info(reply)

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        """Answer the pending decision with advisory ``action`` and fly to the next decision or
        the encounter's end."""
        if not self._episode:
            raise RuntimeError("call reset() before step()")
        a = int(action)
        if not self.action_space.contains(a):
            raise ValueError(f"action {action!r} is not an advisory index 0..{self.action_space.n - 1}")
        if self._ended:
            if self._never_asked:
                # An encounter in which the logic is never asked: it ends at the first step.
                self._never_asked = False
                return self._obs.copy(), 0.0, True, False, self._info(self._last_reply)
            raise RuntimeError("the episode has ended: call reset()")
        reply = self._native.step(a)
        self._last_reply = reply
        terminated = reply["observation"] is None
        self._ended = terminated
        if not terminated:
            self._obs = np.asarray(reply["observation"], dtype=np.float64)
        return self._obs.copy(), float(reply["reward"]), terminated, False, self._info(reply)

    def close(self) -> None:
        self._native.close()
        super().close()


gymnasium.register(id="casx/Encounter-v0", entry_point="casx.gym:EncounterEnv")
