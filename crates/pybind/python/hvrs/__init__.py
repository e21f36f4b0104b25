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
    "evaluate",
    "optimize",
    "Optimization",
    "DEFAULT_PROBLEM",
    "instruction_set",
]

DEFAULT_SWEEP: str = _core.DEFAULT_SWEEP
#: The embedded default optimisation problem of ``hvrs optimize`` (TOML).
DEFAULT_PROBLEM: str = _core.DEFAULT_PROBLEM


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
    spec = _spec_text(spec)
    out = _core.sweep(spec, shard=shard, threads=threads)
    return _frame(out, as_pandas)


def _frame(out: Dict[str, Any], as_pandas: bool) -> Any:
    """A table from the engine ({"columns", "data", "reference"}) as a DataFrame or a dict."""
    data = {c: (np.asarray(v) if isinstance(v, list) else v) for c, v in out["data"].items()}
    if "index" in data:
        data["index"] = data["index"].astype(np.int64)
    if not as_pandas:
        return data
    import pandas as pd

    df = pd.DataFrame({c: data[c] for c in out["columns"]})
    df.attrs["reference"] = out["reference"]
    return df


def _spec_text(spec: Optional[str]) -> Optional[str]:
    """TOML text as given, or the text of a .toml file named by a path."""
    if spec is not None and not ("\n" in spec or "=" in spec):
        with open(spec, encoding="utf-8") as fh:
            return fh.read()
    return spec


def _column(name: str, values: Any) -> Any:
    a = np.asarray(values)
    if a.ndim != 1:
        raise ArgumentError(f"points['{name}']: expected a 1-D column of values, got shape {a.shape}")
    if a.dtype.kind in "iuf":
        return np.ascontiguousarray(a, dtype=np.float64)
    return [_text(v.item() if hasattr(v, "item") else v) for v in a]


def evaluate(
    base: ConfigLike = None,
    points: Any = None,
    *,
    analysis: str = "time",
    reference: ConfigLike = None,
    threads: Optional[int] = None,
    as_pandas: bool = True,
) -> Any:
    """Evaluates design points through the batched engine (SIMD lanes, all threads, GIL
    released) and returns one row per point, in order, exactly as a zipped sweep of them:
    the parameter columns, ``status`` and every metric (SI units).

    ``base`` is the configuration the points change (a preset, TOML, a dict or a Config);
    ``points`` a DataFrame or a dict of equal-length arrays, one per parameter, e.g.
    ``{"k_h": [2e4, 4e4], "c_h": [300, 600]}``. A point outside a parameter's range is a row
    whose status says why, not an exception. ``analysis`` is ``"time"``, ``"stationary"``
    (exact stationary RMS, microseconds each) or ``"both"``; ``reference`` the configuration
    the relative changes are against (default: ``base``).

    >>> rows = hvrs.evaluate("paper-bench", {"k_h": [2e4, 4e4], "t_end": [2.0, 2.0]})
    >>> list(rows["status"])
    ['ok', 'ok']
    """
    if points is None:
        raise ArgumentError("points: give a DataFrame or a dict of arrays, one per parameter")
    names = [str(c) for c in points.keys()]
    columns = [_column(n, points[c]) for n, c in zip(names, points.keys())]
    cfg = _config(base, {})
    ref = None if reference is None else _args(_config(reference, {}))
    out = _core.evaluate(names, columns, *_args(cfg), reference=ref, analysis_name=analysis, threads=threads)
    return _frame(out, as_pandas)


@dataclass
class Optimization:
    """What ``hvrs.optimize`` found: the front, every evaluation, the hypervolume per
    generation, the best value of each objective and the files written."""

    front: Any
    evaluations: Any
    history: Any
    reference_point: List[float]
    best: Dict[str, Tuple[float, int]]
    files: List[str]
    reused: int = 0


def _read_table(path: str) -> Any:
    import pandas as pd

    with open(path, encoding="utf-8") as fh:
        skip = 0
        for line in fh:
            if not line.startswith("#"):
                break
            skip += 1
    return pd.read_csv(path, skiprows=skip, keep_default_na=False, na_values=[""])


def optimize(
    spec: Optional[str] = None,
    *,
    out: Optional[str] = None,
    resume: bool = False,
    threads: Optional[int] = None,
    progress: Any = False,
) -> Optimization:
    """Runs ``hvrs optimize`` on a problem (TOML text or a path; None: the embedded default,
    :data:`DEFAULT_PROBLEM`) and returns the front, every evaluation and the hypervolume per
    generation as DataFrames, the same bytes as the CLI writes for the same seed on any
    thread count. With ``out`` the files stay (``out``, ``.evals.csv``, ``.history.csv``) and
    ``resume=True`` continues an interrupted run; without it they go to a temporary folder.
    ``progress`` is True (a tqdm bar when tqdm is installed, else a line per generation) or a
    callable ``f(generation, generations, evaluations, front_size, hypervolume)``.

    >>> result = hvrs.optimize()          # 600 evaluations of the default problem, ~1 s
    >>> result.front[["k_h", "c_h", "l_h", "rms_body_acc"]].head()
    """
    import os
    import tempfile

    text = _spec_text(spec)
    callback = _progress(progress, "hvrs optimize")
    with tempfile.TemporaryDirectory(prefix="hvrs-optimize-") as tmp:
        path = out if out is not None else os.path.join(tmp, "front.csv")
        try:
            r = _core.optimize(path, spec=text, resume=resume, threads=threads, progress=callback)
        finally:
            close = getattr(callback, "close", None)
            if close is not None:
                close()
        files = [str(f) for f in r["files"]]
        front, evals, history = (_read_table(f) for f in files)
    return Optimization(
        front=front,
        evaluations=evals,
        history=history,
        reference_point=list(r["reference_point"]),
        best={c: (v, i) for c, v, i in r["best"]},
        files=files if out is not None else [],
        reused=r["reused"],
    )


class _Bar:
    """Progress per generation: a tqdm bar (terminal or Jupyter) when tqdm is there."""

    def __init__(self, what: str) -> None:
        self.what = what
        self.bar: Any = None

    def __call__(self, generation: int, generations: int, evaluations: int, front: int, hv: Optional[float]) -> None:
        if self.bar is None:
            try:
                from tqdm.auto import tqdm

                self.bar = tqdm(total=generations, desc=self.what, unit="gen")
            except ImportError:
                self.bar = False
        text = f"{evaluations} evaluations, front {front}, hypervolume {hv:.6g}" if hv is not None else f"{evaluations} evaluations, front {front}"
        if self.bar:
            self.bar.set_postfix_str(text, refresh=False)
            self.bar.update(1)
        else:
            import sys

            print(f"{self.what}: generation {generation + 1}/{generations}: {text}", file=sys.stderr)

    def close(self) -> None:
        if self.bar:
            self.bar.close()


def _progress(progress: Any, what: str) -> Any:
    if progress is True:
        return _Bar(what)
    if progress is False or progress is None:
        return None
    if callable(progress):
        return progress
    raise ArgumentError(f"progress = {progress!r}: give True, False or a callable")
