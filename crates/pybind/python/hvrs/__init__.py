"""hvrs: energy-regenerative quarter-car suspensions with a high-frequency vibration reduction
structure (HVRS), simulated and swept by a Rust engine.

Configurations use the CLI's names: a preset (``"paper-bench"``), TOML text, a ``.toml`` file
(a path or PathLike, read as the CLI reads it), a dict of parameters (``{"k_h": 40000,
"road.class": "D"}``) or a :class:`Config`; keyword arguments are
further overrides. Bad input raises :class:`HvrsError` (a ``ValueError``; subclasses say
what was wrong) with the CLI's one-line message naming the field, the value and the range; a
bug in the engine raises :class:`InternalError`.

>>> import hvrs
>>> hvrs.simulate("paper-bench", t_end=2.0).metrics["rms_body_acc"]     # m/s²
>>> hvrs.sweep().nsmallest(5, "rms_body_acc")                           # the default sweep
>>> hvrs.optimize().front                                               # its best designs
"""

from __future__ import annotations

import math
import os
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
    "to_xarray",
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
    # A numpy scalar (a value of np.linspace, a DataFrame cell) or 0-d array as the Python
    # number it holds: repr(np.float64(2e4)) is 'np.float64(20000.0)', which had been sent
    # as the value and refused, and str(np.True_) is 'True'.
    if isinstance(v, np.generic) or (isinstance(v, np.ndarray) and v.ndim == 0):
        v = v.item()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(float(v))
    return str(v)


@dataclass(frozen=True)
class Config:
    """A configuration: a preset and/or TOML text, then parameter overrides (applied in order)."""

    preset: Optional[str] = None
    toml: Optional[str] = None
    overrides: Tuple[Tuple[str, str], ...] = field(default_factory=tuple)

    def with_(self, **params: Any) -> "Config":
        """A copy with more overrides, e.g. ``cfg.with_(k_h=40000)``."""
        extra = tuple((_key(k), _text(v)) for k, v in params.items())
        return Config(self.preset, self.toml, self.overrides + extra)

    def describe(self) -> str:
        """One line: layout, damping, inertance, stroke, method, step."""
        return _core.describe(self.preset, self.toml, list(self.overrides))[0]

    def to_toml(self) -> str:
        """The complete configuration as TOML (a file `hvrs simulate` accepts)."""
        return _core.describe(self.preset, self.toml, list(self.overrides))[1]


def _key(name: str) -> str:
    """A keyword parameter's name as the engine reads it (``road__class`` is ``road.class``)."""
    return name.replace("__", ".")


ConfigLike = Union[None, str, "os.PathLike[str]", Mapping[str, Any], Config]


def _config(config: ConfigLike, params: Mapping[str, Any]) -> Config:
    if config is None:
        base = Config()
    elif isinstance(config, Config):
        base = config
    elif isinstance(config, os.PathLike) or _names_toml_file(config):
        # A missing file is said as such (it had been taken for a preset's name).
        base = Config(toml=_core.read_spec(os.fspath(config)))
    elif isinstance(config, str):
        looks_toml = "=" in config or "[" in config or "\n" in config
        base = Config(toml=config) if looks_toml else Config(preset=config)
    elif isinstance(config, Mapping):
        d = dict(config)
        preset = d.pop("preset", None)
        base = Config(preset=preset).with_(**{k.replace(".", "__"): v for k, v in d.items()})
    else:
        raise ValueError(f"config: expected a preset name, TOML text, a .toml file, a dict or hvrs.Config, got {type(config).__name__}")
    return base.with_(**params) if params else base


def _args(cfg: Config) -> Tuple[Optional[str], Optional[str], List[Tuple[str, str]]]:
    return cfg.preset, cfg.toml, list(cfg.overrides)


def presets() -> Dict[str, str]:
    """Built-in parameter sets and what they are, by name.

    >>> sorted(hvrs.presets())[:2]
    ['paper-bench', 'paper-bench-skyhook']
    """
    return dict(_core.presets())


def parameters() -> List[str]:
    """Every parameter name accepted as an override or sweep axis (``section.name``); units
    and ranges are in ``hvrs parameters`` (CLI).

    >>> "k_h" in hvrs.parameters() and "road.class" in hvrs.parameters()
    True
    """
    return [f"{s}.{n}" if s else n for s, n in _core.parameters()]


def instruction_set() -> str:
    """The SIMD instruction set the engine picked on this CPU (results are the same bits on
    every one).

    >>> hvrs.instruction_set() in ("avx512", "avx2", "generic")
    True
    """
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
    decimate: Optional[int] = None,
    record: bool = True,
    energy_audit: bool = False,
    **params: Any,
) -> Run:
    """Runs one configuration and returns its metrics (SI units: m/s² for accelerations, m for
    deflections, W for power) and time series (numpy arrays, ``t`` in s).

    ``road`` is a dict of road parameters (``{"class": "D"}``) or an array of heights z_r(t_n)
    in m on the run's grid, n = 0..steps; ``t_end`` and ``dt`` are in s; ``decimate`` keeps
    every n-th sample of the series (default every one; not with ``record=False``); ``energy_audit`` adds the energy balance (J).

    >>> run = hvrs.simulate("paper-bench", t_end=2.0, k_h=40000)
    >>> round(run.metrics["rms_body_acc"], 2)      # σ z̈_s, m/s²
    >>> run.to_pandas()[["z_s", "a_s"]].head()
    """
    extra: Dict[str, Any] = dict(params)
    for k, v in (("t_end", t_end), ("dt", dt), ("seed", seed), ("method", method)):
        if v is not None:
            extra[k] = v
    if _flag("energy_audit", energy_audit):
        extra["energy_audit"] = True
    heights = None
    if isinstance(road, Mapping):
        extra.update({f"road__{k}": v for k, v in road.items()})
    elif road is not None:
        if np.iscomplexobj(road):
            # Casting would drop the imaginary parts with a warning and run what is left.
            raise ArgumentError("road: heights must be real numbers in m, got complex values")
        try:
            heights = np.ascontiguousarray(road, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ArgumentError(f"road: expected a dict of road parameters or a 1-D array of heights in m ({e})") from None
        if heights.ndim != 1:
            raise ArgumentError(f"road: expected a 1-D array of heights, got shape {heights.shape}")
    cfg = _config(config, extra)
    out = _core.simulate(*_args(cfg), road=heights, record=_flag("record", record), decimate=decimate)
    return Run(metrics=out["metrics"], audit=out["audit"], series=out["series"], rust_seconds=out["rust_seconds"])


def stationary_rms(config: ConfigLike = None, **params: Any) -> Dict[str, float]:
    """Exact stationary RMS (SI units) of the linear (free, passive) system under the filtered
    road, with the noise held per step as in the simulation (so feedthrough terms are finite):
    what an infinitely long run at that dt gives, in microseconds.

    >>> hvrs.stationary_rms("paper-bench")["rms_body_acc"]          # m/s²
    """
    direct = [_key(k) for k in params]
    return _core.stationary(*_args(_config(config, params)), direct=direct)


def freq_response(
    config: ConfigLike = None,
    freqs: Optional[Iterable[float]] = None,
    *,
    stroke_limited: bool = False,
    l_s: Optional[float] = None,
    **params: Any,
) -> Dict[str, np.ndarray]:
    """|H| of each channel per unit road velocity (body_acc in (m/s²)/(m/s), deflections in
    m/(m/s), forces in N/(m/s)) at ``freqs`` in Hz (default 0.1–100 Hz, log-spaced), with the
    ISO 2631-1 weighted ``body_acc_wk``. With ``stroke_limited=True`` the HVRS channels are
    those of the stroke-limited equivalent at stroke ``l_s`` in m (default 0.1).

    >>> h = hvrs.freq_response("paper-bench", [1.0, 10.0])
    >>> sorted(h)[:3]
    """
    try:
        f = np.geomspace(0.1, 100.0, 400) if freqs is None else np.asarray(list(freqs), dtype=float)
    except (TypeError, ValueError) as e:
        raise ArgumentError(f"freqs: expected an iterable of frequencies in Hz ({e})") from None
    if f.ndim != 1:
        raise ArgumentError(f"freqs: expected a 1-D list of frequencies in Hz, got shape {f.shape}")
    stroke = _flag("stroke_limited", stroke_limited)
    if l_s is None:
        l_s = 0.1
    elif not stroke:
        # A stroke for a response that has none would change nothing without a word.
        raise ArgumentError(f"l_s = {l_s!r} is the stroke of the stroke-limited response, and stroke_limited is False: pass stroke_limited=True, or leave it out")
    if isinstance(l_s, (bool, np.bool_)) or not isinstance(l_s, (int, float, np.integer, np.floating)):
        raise ArgumentError(f"l_s: expected a stroke in m, got {type(l_s).__name__} {l_s!r}")
    direct = [_key(k) for k in params]
    return _core.freq_response(
        list(map(float, f)), *_args(_config(config, params)), stroke_limited=stroke, l_s=float(l_s), direct=direct
    )


def road_profile(config: ConfigLike = None, **params: Any) -> Tuple[np.ndarray, np.ndarray]:
    """(t, z_r): the road heights in m the configuration's run sees, on its time grid (s).

    >>> t, z = hvrs.road_profile("paper-bench", t_end=1.0)
    >>> len(t) == len(z)
    True
    """
    return _core.road_heights(*_args(_config(config, params)))


def sweep_info(spec: Optional[str] = None) -> Dict[str, Any]:
    """Size, spec hash and columns of a sweep spec (TOML text or a path to a .toml file, as
    :func:`sweep` takes it; None: the embedded default).

    >>> hvrs.sweep_info()["configs"]
    1728
    """
    n, h, cols = _core.sweep_info(_spec_text(spec))
    return {"configs": n, "hash": h, "columns": cols}


def sweep(
    spec: Optional[str] = None,
    *,
    shard: Optional[Tuple[int, int]] = None,
    threads: Optional[int] = None,
    as_pandas: bool = True,
    as_xarray: bool = False,
    progress: Any = False,
) -> Any:
    """Runs a sweep spec (TOML text or a path to a .toml file; None: the embedded default) and
    returns the same rows, bit for bit, as ``hvrs sweep`` writes: a DataFrame of SI values
    (m/s² for accelerations, m for deflections, W for power; every column's unit in
    ``df.attrs["units"]``), a dict of numpy arrays with ``as_pandas=False``, or an
    xarray Dataset with ``as_xarray=True`` (see :func:`to_xarray`). ``threads`` defaults to
    RAYON_NUM_THREADS or all cores; ``progress=True`` shows a tqdm bar (terminal or Jupyter),
    or give a callable ``f(done, total)``. Ctrl-C raises KeyboardInterrupt within about a
    second.

    >>> df = hvrs.sweep()                          # 1728 configurations, about a second
    >>> df.nsmallest(3, "rms_body_acc")[["k_h", "c_h", "l_h", "rms_body_acc"]]
    >>> ds = hvrs.sweep(as_xarray=True)            # dims k_h × c_h × l_h
    """
    spec = _spec_text(spec)
    as_pandas, as_xarray = _flag("as_pandas", as_pandas), _flag("as_xarray", as_xarray)
    callback = _progress(progress, "hvrs sweep", "config")
    try:
        out = _core.sweep(spec, shard=shard, threads=threads, progress=callback)
    finally:
        _close(callback)
    if as_xarray:
        return to_xarray(_frame(out, True))
    return _frame(out, as_pandas)


def _frame(out: Dict[str, Any], as_pandas: bool) -> Any:
    """A table from the engine ({"columns", "data", "reference", "units", "axes", "grid"})
    as a DataFrame or a dict of arrays."""
    data = {c: (np.asarray(v) if isinstance(v, list) else v) for c, v in out["data"].items()}
    if "index" in data:
        data["index"] = data["index"].astype(np.int64)
    if not as_pandas:
        return data
    import pandas as pd

    df = pd.DataFrame({c: data[c] for c in out["columns"]})
    df.attrs["reference"] = out["reference"]
    df.attrs["units"] = dict(out.get("units", {}))
    df.attrs["axes"] = [(n, list(v)) for n, v in out.get("axes", [])]
    df.attrs["grid"] = bool(out.get("grid", False))
    return df


def to_xarray(df: Any) -> Any:
    """A sweep's DataFrame as an xarray Dataset: a grid sweep has one dimension per axis in the
    spec's order (``k_h × c_h × l_h``) with the axis values as coordinates; a zipped, sampled or
    sharded sweep (or :func:`evaluate`'s rows) has one ``config`` dimension with the axes as
    coordinates along it. Every metric is a variable with its unit in ``attrs["units"]``.
    Needs xarray (``pip install xarray``); also ``df.pipe(hvrs.to_xarray)``.

    >>> ds = hvrs.sweep().pipe(hvrs.to_xarray)
    >>> ds["rms_body_acc"].sel(l_h=0.01).idxmin("k_h")
    """
    try:
        import xarray as xr
    except ImportError as e:
        raise ImportError("hvrs.to_xarray needs xarray: pip install xarray") from e
    units: Dict[str, str] = df.attrs.get("units", {})
    axes: List[Tuple[str, List[str]]] = df.attrs.get("axes", [])
    names = [n for n, _ in axes]

    def coord(name: str, values: List[str]) -> Any:
        col = df[name]
        if col.dtype.kind in "iuf":
            return np.asarray([float(v) for v in values])
        return np.asarray(values, dtype=object)

    def attrs(c: str) -> Dict[str, str]:
        return {"units": units[c]} if units.get(c) else {}

    variables = [c for c in df.columns if c not in names and c != "index"]
    shape = tuple(len(v) for _, v in axes)
    whole = axes and int(np.prod(shape)) == len(df) and np.array_equal(df["index"].to_numpy(), np.arange(len(df)))
    if df.attrs.get("grid") and whole:
        coords = {n: (n, coord(n, v), attrs(n)) for n, v in axes}
        data = {c: (names, df[c].to_numpy().reshape(shape), attrs(c)) for c in variables}
        data["index"] = (names, df["index"].to_numpy().reshape(shape), {})
    else:
        coords = {n: ("config", df[n].to_numpy(), attrs(n)) for n in names}
        coords["config"] = ("config", df["index"].to_numpy(), {})
        data = {c: ("config", df[c].to_numpy(), attrs(c)) for c in variables}
    ds = xr.Dataset(data_vars=data, coords=coords)
    ds.attrs["reference"] = str(df.attrs.get("reference", {}))
    return ds


def _flag(name: str, v: Any) -> bool:
    """A yes/no argument: True or False (a numpy bool too), or an ArgumentError naming it. Any
    other object would count as its truth value: ``energy_audit="no"`` would switch it on."""
    if isinstance(v, np.ndarray) and v.ndim == 0 and v.dtype == np.bool_:
        v = v.item()
    if not isinstance(v, (bool, np.bool_)):
        raise ArgumentError(f"{name}: expected True or False, got {type(v).__name__} {v!r}")
    return bool(v)


def _whole(name: str, v: Any, lo: int, hi: int) -> int:
    """A whole-number argument in lo..=hi (a Python or numpy integer, not a bool), or an
    ArgumentError naming it."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
        raise ArgumentError(f"{name}: expected a whole number in {lo}..={hi}, got {type(v).__name__}")
    if not lo <= int(v) <= hi:
        raise ArgumentError(f"{name} = {v} is out of range: must be in {lo}..={hi}")
    return int(v)


def _names_file(v: Any) -> bool:
    """True for a one-line string that names an existing file: a path, even one with '=' in it
    (``runs/k=3/spec.toml`` had been read as TOML text)."""
    return isinstance(v, str) and "\n" not in v and os.path.isfile(v)


def _names_toml_file(v: Any) -> bool:
    """True for a one-line string naming a .toml file, whether or not it exists (no preset's
    name ends so, and TOML text on one line ends with a value)."""
    return isinstance(v, str) and "\n" not in v and v.strip().lower().endswith(".toml")


def _spec_text(spec: Any) -> Optional[str]:
    """TOML text as given, or the text of a .toml file named by a path (read as the CLI reads
    it: at most 4 MB, an ArgumentError naming the file otherwise)."""
    if spec is None:
        return None
    if isinstance(spec, os.PathLike):
        return _core.read_spec(os.fspath(spec))
    if not isinstance(spec, str):
        raise ArgumentError(f"spec: expected TOML text or a path to a .toml file, got {type(spec).__name__}")
    if ("\n" in spec or "=" in spec) and not _names_file(spec):
        return spec
    return _core.read_spec(spec)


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
    the parameter columns, ``status`` and every metric in SI units (m/s² for accelerations,
    m for deflections, W for power; ``df.attrs["units"]`` has each column's).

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
    as_pandas = _flag("as_pandas", as_pandas)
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
    #: Damaged rows of the resumed evaluations file, dropped and computed again, with the
    #: reason for the first: ``(count, reason)``, or None.
    dropped: Optional[Tuple[int, str]] = None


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
    resume = _flag("resume", resume)
    if resume and out is None:
        # Without out the files go to a fresh temporary folder: there would be nothing to resume.
        raise ArgumentError("resume=True continues the files of out, and no out is given: pass out='front.csv', or leave resume out")
    user = _progress(progress, "hvrs optimize", "generation")
    callback = user
    if isinstance(user, _Bar):

        def callback(generation: int, generations: int, evaluations: int, front: int, hv: Optional[float]) -> None:
            text = f"{evaluations} evaluations, front {front}" + (f", hypervolume {hv:.6g}" if hv is not None else "")
            user(generation + 1, generations, text)

    with tempfile.TemporaryDirectory(prefix="hvrs-optimize-") as tmp:
        path = out if out is not None else os.path.join(tmp, "front.csv")
        try:
            r = _core.optimize(path, spec=text, resume=resume, threads=threads, progress=callback)
        finally:
            _close(user)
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
        dropped=r["dropped"],
    )


class _Bar:
    """Progress: a tqdm bar (terminal or Jupyter) when tqdm is installed, else a line on
    stderr at most every 5 s. Called as ``bar(done, total, text)``."""

    def __init__(self, what: str, unit: str) -> None:
        self.what, self.unit = what, unit
        self.bar: Any = None
        self.shown = 0.0

    def __call__(self, done: int, total: int, text: str = "") -> None:
        import time

        if self.bar is None:
            try:
                from tqdm.auto import tqdm

                self.bar = tqdm(total=total, desc=self.what, unit=self.unit)
            except ImportError:
                self.bar = False
        if self.bar:
            if text:
                self.bar.set_postfix_str(text, refresh=False)
            self.bar.update(done - self.bar.n)
        elif done == total or time.monotonic() - self.shown >= 5.0:
            import sys

            self.shown = time.monotonic()
            print(f"{self.what}: {done}/{total} {self.unit}s {text}".rstrip(), file=sys.stderr)

    def close(self) -> None:
        if self.bar:
            self.bar.close()


def _progress(progress: Any, what: str, unit: str) -> Any:
    """The callback for ``progress``: True (a bar), False/None (nothing) or a callable."""
    if progress is True:
        return _Bar(what, unit)
    if progress is False or progress is None:
        return None
    if callable(progress):
        return progress
    raise ArgumentError(f"progress = {progress!r}: give True, False or a callable")


def _close(callback: Any) -> None:
    close = getattr(callback, "close", None)
    if close is not None:
        close()


def __dir__() -> List[str]:
    """Only the public surface (``__all__``) and the submodules."""
    return sorted(__all__ + ["distributed", "pymoo"])
