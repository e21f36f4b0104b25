from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

DEFAULT_SWEEP: str
__version__: str
__all__ = [
    "ArgumentError",
    "ConfigError",
    "DEFAULT_PROBLEM",
    "DEFAULT_SWEEP",
    "FileError",
    "HvrsError",
    "InternalError",
    "RunError",
    "SpecError",
    "__version__",
    "describe",
    "evaluate",
    "freq_response",
    "instruction_set",
    "optimize",
    "parameters",
    "presets",
    "problem_decode",
    "problem_evaluate",
    "problem_info",
    "read_spec",
    "road_heights",
    "simulate",
    "stationary",
    "sweep",
    "sweep_info",
]

class HvrsError(ValueError): ...
class ArgumentError(HvrsError): ...
class ConfigError(HvrsError): ...
class SpecError(HvrsError): ...
class RunError(HvrsError): ...
class FileError(HvrsError): ...
class InternalError(RuntimeError): ...

def presets() -> List[Tuple[str, str]]: ...
def parameters() -> List[Tuple[str, str]]: ...
def describe(preset: Optional[str] = None, toml: Optional[str] = None, overrides: List[Tuple[str, str]] = ...) -> Tuple[str, str]: ...
def simulate(
    preset: Optional[str] = None,
    toml: Optional[str] = None,
    overrides: List[Tuple[str, str]] = ...,
    road: Optional[npt.NDArray[np.float64]] = None,
    record: bool = True,
    decimate: Optional[int] = None,
) -> Dict[str, Any]: ...
def stationary(
    preset: Optional[str] = None,
    toml: Optional[str] = None,
    overrides: List[Tuple[str, str]] = ...,
    direct: List[str] = ...,
) -> Dict[str, float]: ...
def freq_response(
    freqs: List[float],
    preset: Optional[str] = None,
    toml: Optional[str] = None,
    overrides: List[Tuple[str, str]] = ...,
    stroke_limited: bool = False,
    l_s: float = 0.1,
    direct: List[str] = ...,
) -> Dict[str, npt.NDArray[np.float64]]: ...
def road_heights(
    preset: Optional[str] = None, toml: Optional[str] = None, overrides: List[Tuple[str, str]] = ...
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def sweep_info(spec: Optional[str] = None) -> Tuple[int, str, List[str]]: ...
def sweep(
    spec: Optional[str] = None,
    shard: Optional[Tuple[int, int]] = None,
    threads: Optional[int] = None,
    window: Optional[int] = None,
    progress: Optional[Any] = None,
) -> Dict[str, Any]: ...
def instruction_set() -> str: ...
def read_spec(path: str) -> str: ...
DEFAULT_PROBLEM: str
def evaluate(
    names: List[str],
    columns: List[Any],
    preset: Optional[str] = None,
    toml: Optional[str] = None,
    overrides: List[Tuple[str, str]] = ...,
    reference: Optional[Tuple[Optional[str], Optional[str], List[Tuple[str, str]]]] = None,
    analysis_name: str = "time",
    threads: Optional[int] = None,
) -> Dict[str, Any]: ...
def problem_info(spec: Optional[str] = None) -> Dict[str, Any]: ...
def problem_evaluate(x: npt.NDArray[np.float64], spec: Optional[str] = None, threads: Optional[int] = None) -> Dict[str, Any]: ...
def problem_decode(x: npt.NDArray[np.float64], spec: Optional[str] = None) -> Dict[str, Any]: ...
def optimize(
    out: str,
    spec: Optional[str] = None,
    resume: bool = False,
    threads: Optional[int] = None,
    progress: Optional[Any] = None,
) -> Dict[str, Any]: ...
