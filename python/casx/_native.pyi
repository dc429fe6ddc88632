"""Type stubs of casx._native, the Rust extension module behind the casx package. Use the
documented wrappers in casx (casx.Table, casx.solve, ...); these are their building blocks."""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike[str]]
_Progress = Optional[Callable[[int, int], Any]]

__version__: str

class Table:
    def __init__(self, path: _Path, verify: bool = False) -> None: ...
    @property
    def path(self) -> str: ...
    @property
    def closed(self) -> bool: ...
    def close(self) -> None: ...
    def info_json(self) -> str: ...
    @property
    def columns(self) -> List[str]: ...
    @property
    def actions(self) -> List[str]: ...
    @property
    def value_count(self) -> int: ...
    @property
    def shape(self) -> List[int]: ...
    def verify(self) -> None: ...
    def query(
        self,
        states: npt.NDArray[np.float64],
        online: bool = True,
        with_q: bool = False,
        threads: Optional[int] = None,
    ) -> Tuple[npt.NDArray[np.int64], Optional[npt.NDArray[np.float64]]]: ...
    def values(self, tau: float) -> npt.NDArray[np.float64]: ...

def logic_config_json(name_or_text: str, is_toml: bool = False) -> str: ...
def config_json_to_toml(json: str) -> str: ...
def logic_presets() -> List[Tuple[str, str, str]]: ...
def solve(
    config: str,
    out: _Path,
    is_toml: bool = False,
    threads: Optional[int] = None,
    max_memory_gib: Optional[float] = None,
    progress: _Progress = None,
) -> Tuple[int, int, int, float]: ...
def generate_set(
    model: str,
    n: int,
    seed: int,
    out: _Path,
    params: Sequence[Tuple[str, str]] = ...,
    first: int = 0,
    threads: Optional[int] = None,
    model_dir: Optional[_Path] = None,
    progress: _Progress = None,
) -> Tuple[str, str, str]: ...
def set_header_json(path: _Path) -> str: ...
def set_columns(path: _Path) -> Dict[str, np.ndarray]: ...
def track_columns(path: _Path) -> Dict[str, np.ndarray]: ...
def simulate(
    encounters: _Path,
    own: str,
    intruder: str = "unequipped",
    tables_dir: Optional[_Path] = None,
    table_files: Sequence[_Path] = ...,
    seed: int = 0,
    shard: Optional[str] = None,
    threads: Optional[int] = None,
    belief_samples: int = 5,
    altimetry: str = "analytic",
    coordination: bool = True,
    out: Optional[_Path] = None,
    progress: _Progress = None,
) -> Dict[str, np.ndarray]: ...
def study(
    out: _Path,
    quick: bool = True,
    n_llcem: Optional[int] = None,
    n_opsuit: Optional[int] = None,
    n_hovering: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    model_dir: Optional[_Path] = None,
    log: Optional[Callable[[str], Any]] = None,
    progress: _Progress = None,
    operating_point: str = "default",
    pilot_delay: str = "5,3",
    tiny: bool = False,
    spec: Optional[str] = None,
) -> Tuple[float, str]: ...

class AgentEnv:
    """The flight engine of ``casx.gym.EncounterEnv`` (an agent answers for the table's logic)."""

    def __init__(
        self,
        table: _Path,
        encounters: _Path,
        intruder: str = "unequipped",
        intruder_tables: Optional[_Path] = None,
        altimetry: str = "analytic",
        coordination: bool = True,
    ) -> None: ...
    @property
    def count(self) -> int: ...
    @property
    def low(self) -> List[float]: ...
    @property
    def high(self) -> List[float]: ...
    @property
    def no_threat_tau_s(self) -> float: ...
    @property
    def advisories(self) -> List[str]: ...
    @property
    def columns(self) -> List[str]: ...
    @property
    def dimension(self) -> str: ...
    def reset(self, index: int, seed: int) -> Dict[str, Any]: ...
    def step(self, advisory: int) -> Dict[str, Any]: ...
    def close(self) -> None: ...

def stress(
    encounters: _Path,
    indices: Sequence[int],
    own: str,
    intruder: str,
    tables_dir: _Path,
    budget: int,
    methods: Sequence[str],
    seed: int = 0,
    keep: int = 10,
    settings_json: Optional[str] = None,
    threads: Optional[int] = None,
    belief_samples: int = 5,
    altimetry: str = "analytic",
    progress: _Progress = None,
) -> Tuple[Dict[str, Any], Dict[str, Any]]: ...
