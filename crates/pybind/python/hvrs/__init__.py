"""hvrs: energy-regenerative quarter-car suspensions with a high-frequency vibration reduction
structure (HVRS), simulated and swept by a Rust engine.

Configurations use the CLI's names: a preset (``"paper-bench"``), TOML text, a dict of
parameters (``{"k_h": 40000, "road.class": "D"}``) or a :class:`Config`; keyword arguments are
further overrides. Bad input raises ``ValueError`` with the CLI's one-line message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Tuple, Union

import numpy as np

from . import _core
from ._core import (
    ArgumentError,
    ConfigError,
    FileError,
    HvrsError,
    InternalError,
    RunError,
    SpecError,
)

__version__: str = _core.__version__

__all__ = [
    "__version__",
    "HvrsError",
    "ArgumentError",
    "ConfigError",
    "SpecError",
    "RunError",
    "FileError",
    "InternalError",
    "Config",
    "Run",
    "presets",
    "parameters",
    "simulate",
    "stationary_rms",
    "freq_response",
    "road_profile",
    "sweep",
    "sweep_info",
    "DEFAULT_SWEEP",
    "instruction_set",
]

DEFAULT_SWEEP: str = _core.DEFAULT_SWEEP


def _text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    return str(v)


@dataclass(frozen=True)
class Config:
    """A configuration: a preset and/or TOML text, then parameter overrides (applied in order)."""

    preset: Optional[str] = None
    toml: Optional[str] = None
    overrides: Tuple[Tuple[str, str], ...] = field(default_factory=tuple)

    def with_(self, **params: Any) -> "Config":
        """A copy with more overrides, e.g. ``cfg.with_(k_h=40000)``."""
        extra = tuple((k.replace("__", "."), _text(v)) for k, v in params.items())
        return Config(self.preset, self.toml, self.overrides + extra)

    def describe(self) -> str:
        """One line: layout, damping, inertance, stroke, method, step."""
        return _core.describe(self.preset, self.toml, list(self.overrides))[0]

    def to_toml(self) -> str:
        """The complete configuration as TOML (a file `hvrs simulate` accepts)."""
        return _core.describe(self.preset, self.toml, list(self.overrides))[1]


ConfigLike = Union[None, str, Mapping[str, Any], Config]


def _config(config: ConfigLike, params: Mapping[str, Any]) -> Config:
    if config is None:
        base = Config()
    elif isinstance(config, Config):
        base = config
    elif isinstance(config, str):
        looks_toml = "=" in config or "[" in config or "\n" in config
        base = Config(toml=config) if looks_toml else Config(preset=config)
    elif isinstance(config, Mapping):
        d = dict(config)
        preset = d.pop("preset", None)
        base = Config(preset=preset).with_(**{k.replace(".", "__"): v for k, v in d.items()})
    else:
        raise ValueError(f"config: expected a preset name, TOML text, a dict or hvrs.Config, got {type(config).__name__}")
    return base.with_(**params) if params else base


def _args(cfg: Config) -> Tuple[Optional[str], Optional[str], List[Tuple[str, str]]]:
    return cfg.preset, cfg.toml, list(cfg.overrides)


def presets() -> Dict[str, str]:
    """Built-in parameter sets and what they are."""
    return dict(_core.presets())


def parameters() -> List[str]:
    """Every parameter name accepted as an override or sweep axis (``section.name``)."""
    return [f"{s}.{n}" if s else n for s, n in _core.parameters()]


def instruction_set() -> str:
    """The SIMD instruction set the engine picked on this CPU."""
    return _core.instruction_set()


@dataclass
class Run:
    """One simulation: metrics (SI units), the optional energy audit and the time series."""

    metrics: Dict[str, float]
    audit: Optional[Dict[str, float]]
    series: Dict[str, np.ndarray]
    #: Seconds spent in Rust (set-up, road, run, recording), GIL released.
    rust_seconds: float = 0.0

    def to_pandas(self) -> Any:
        """The time series as a DataFrame indexed by time (s)."""
        import pandas as pd

        return pd.DataFrame(self.series).set_index("t")


def simulate(
    config: ConfigLike = None,
    *,
    road: Union[None, Mapping[str, Any], np.ndarray] = None,
    t_end: Optional[float] = None,
    dt: Optional[float] = None,
    seed: Optional[int] = None,
    method: Optional[str] = None,
    decimate: int = 1,
    record: bool = True,
    energy_audit: bool = False,
    **params: Any,
) -> Run:
    """Runs one configuration; ``road`` is a dict of road parameters or an array of heights
    z_r(t_n) (m) on the run's grid, n = 0..steps."""
    extra: Dict[str, Any] = dict(params)
    for k, v in (("t_end", t_end), ("dt", dt), ("seed", seed), ("method", method)):
        if v is not None:
            extra[k] = v
    if energy_audit:
        extra["energy_audit"] = True
    heights = None
    if isinstance(road, Mapping):
        extra.update({f"road__{k}": v for k, v in road.items()})
    elif road is not None:
        heights = np.ascontiguousarray(road, dtype=np.float64)
        if heights.ndim != 1:
            raise ValueError(f"road: expected a 1-D array of heights, got shape {heights.shape}")
    cfg = _config(config, extra)
    out = _core.simulate(*_args(cfg), road=heights, record=record, decimate=decimate)
    return Run(metrics=out["metrics"], audit=out["audit"], series=out["series"], rust_seconds=out["rust_seconds"])


def stationary_rms(config: ConfigLike = None, **params: Any) -> Dict[str, float]:
    """Exact stationary RMS of the linear (free, passive) system under the filtered road, with
    the noise held per step as in the simulation (so feedthrough terms are finite)."""
    return _core.stationary(*_args(_config(config, params)))


def freq_response(
    config: ConfigLike = None,
    freqs: Optional[Iterable[float]] = None,
    *,
    stroke_limited: bool = False,
    l_s: float = 0.1,
    **params: Any,
) -> Dict[str, np.ndarray]:
    """|H| relative to road velocity for each channel at ``freqs`` (Hz; default 0.1–100 Hz log)."""
    f = np.geomspace(0.1, 100.0, 400) if freqs is None else np.asarray(list(freqs), dtype=float)
    return _core.freq_response(list(map(float, f)), *_args(_config(config, params)), stroke_limited=stroke_limited, l_s=l_s)


def road_profile(config: ConfigLike = None, **params: Any) -> Tuple[np.ndarray, np.ndarray]:
    """(t, z_r): the road heights the configuration's run sees, on its time grid."""
    return _core.road_heights(*_args(_config(config, params)))


def sweep_info(spec: Optional[str] = None) -> Dict[str, Any]:
    """Size, spec hash and columns of a sweep spec (TOML text; None: the embedded default)."""
    n, h, cols = _core.sweep_info(spec)
    return {"configs": n, "hash": h, "columns": cols}


def sweep(
    spec: Optional[str] = None,
    *,
    shard: Optional[Tuple[int, int]] = None,
    threads: Optional[int] = None,
    as_pandas: bool = True,
) -> Any:
    """Runs a sweep spec (TOML text or a path to a .toml file; None: the embedded default) and
    returns the same rows, bit for bit, as ``hvrs sweep`` writes: a DataFrame, or a dict of
    numpy arrays with ``as_pandas=False``. ``threads`` defaults to RAYON_NUM_THREADS or all cores.
    Ctrl-C raises KeyboardInterrupt within about a second."""
    if spec is not None and not ("\n" in spec or "=" in spec):
        with open(spec, encoding="utf-8") as fh:
            spec = fh.read()
    out = _core.sweep(spec, shard=shard, threads=threads)
    data = {c: (np.asarray(v) if isinstance(v, list) else v) for c, v in out["data"].items()}
    if "index" in data:
        data["index"] = data["index"].astype(np.int64)
    if not as_pandas:
        return data
    import pandas as pd

    df = pd.DataFrame({c: data[c] for c in out["columns"]})
    df.attrs["reference"] = out["reference"]
    return df
