"""The package as a Python user meets it: the abi3 wheel in a clean virtual environment
without Rust, the version, the public surface and its documentation, the stubs (stubtest)
and a user script under ``mypy --strict``, exceptions for out-of-range integers, xarray
and progress bars."""

import os
import pathlib
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

import hvrs

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _cargo_version() -> str:
    text = (ROOT / "Cargo.toml").read_text()
    m = re.search(r'^\[workspace\.package\][^\[]*?^version\s*=\s*"([^"]+)"', text, re.M | re.S)
    assert m, "no workspace version in Cargo.toml"
    return m.group(1)


def test_the_version_is_the_crates():
    assert hvrs.__version__ == _cargo_version()


def test_the_wheel_installs_and_runs_in_a_clean_venv_without_rust(tmp_path):
    wheel = os.environ.get("HVRS_WHEEL")
    if not wheel:
        pytest.fail("HVRS_WHEEL is not set: run the suite through scripts/test-python.sh")
    assert "-abi3-" in pathlib.Path(wheel).name, wheel
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    # A PATH with no Rust toolchain on it.
    path = os.pathsep.join(
        d for d in os.environ.get("PATH", "").split(os.pathsep) if d and not shutil.which("cargo", path=d) and not shutil.which("rustc", path=d)
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CARGO", "RUSTUP", "VIRTUAL_ENV"))}
    env["PATH"] = path
    assert shutil.which("cargo", path=path) is None
    py = str(venv / "bin" / "python")
    r = subprocess.run([py, "-m", "pip", "install", "-q", "--disable-pip-version-check", wheel], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    code = "import hvrs; r = hvrs.simulate('paper-bench', t_end=1.0); print(hvrs.__version__, r.metrics['rms_body_acc'] > 0, hvrs.__file__)"
    r = subprocess.run([py, "-c", code], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    version, positive, where = r.stdout.split()
    assert version == _cargo_version() and positive == "True" and str(venv) in where


def test_dir_shows_only_the_public_surface_and_everything_public_is_documented():
    public = [n for n in dir(hvrs) if not n.startswith("_")]
    assert sorted(public) == sorted(set(hvrs.__all__ + ["distributed", "pymoo"]) - {"__version__"})
    for leak in ("np", "math", "Any", "Dict", "Optional", "dataclass", "annotations"):
        assert leak not in dir(hvrs), leak
    for name in hvrs.__all__:
        obj = getattr(hvrs, name)
        if callable(obj) and not isinstance(obj, type):
            doc = obj.__doc__ or ""
            assert ">>>" in doc, f"hvrs.{name} has no example in its docstring"
    for name in ("simulate", "freq_response", "stationary_rms", "road_profile", "evaluate", "sweep"):
        doc = getattr(hvrs, name).__doc__
        assert re.search(r"\bm/s²|\bHz\b|\bm\b|\bs\)", doc), f"hvrs.{name} says no unit"


def test_the_stubs_match_the_compiled_module():
    r = subprocess.run([sys.executable, "-m", "mypy.stubtest", "hvrs._core"], capture_output=True, text=True, cwd="/")
    assert r.returncode == 0, r.stdout + r.stderr


def test_a_user_script_is_clean_under_mypy_strict():
    script = ROOT / "docs" / "examples" / "design_study.py"
    r = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--no-incremental", str(script)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.parametrize(
    "call",
    [
        lambda: hvrs.simulate("paper-bench", t_end=1.0, decimate=10**40),
        lambda: hvrs.simulate("paper-bench", t_end=1.0, decimate=-1),
        lambda: hvrs.sweep(None, threads=10**40),
        lambda: hvrs.sweep(None, threads=-3),
        lambda: hvrs.sweep(None, shard=(10**30, 2)),
        lambda: hvrs.evaluate("paper-bench", {"k_h": [2e4]}, threads=2**70),
        lambda: hvrs.simulate("paper-bench", t_end=1.0, seed=10**40),
        lambda: hvrs.simulate("paper-bench", t_end=1.0, decimate="2"),
    ],
)
def test_out_of_range_integers_are_hvrs_errors_naming_the_argument(call):
    with pytest.raises(hvrs.HvrsError) as e:
        call()
    assert not isinstance(e.value, OverflowError)
    msg = str(e.value)
    assert re.search(r"decimate|threads|shard|seed", msg), msg
    assert "range" in msg or "expected" in msg, msg


GRID = """
[baseline]
preset = "paper-bench"
[baseline.sim]
t_end = 1.0
[[axis]]
param = "k_h"
values = [20000.0, 40000.0, 80000.0]
[[axis]]
param = "c_h"
values = [300.0, 900.0]
[[axis]]
param = "l_h"
values = ["inf", 0.01]
"""


def test_a_grid_sweep_is_an_n_dimensional_dataset_with_units():
    xr = pytest.importorskip("xarray")
    df = hvrs.sweep(GRID)
    ds = hvrs.sweep(GRID, as_xarray=True)
    assert isinstance(ds, xr.Dataset)
    assert dict(ds.sizes) == {"k_h": 3, "c_h": 2, "l_h": 2}
    assert list(ds["rms_body_acc"].dims) == ["k_h", "c_h", "l_h"]
    assert ds["rms_body_acc"].attrs["units"] == "m/s²"
    assert ds["k_h"].attrs["units"] == "N/m"
    # Every cell is the row of the same parameters.
    for _, row in df.iterrows():
        cell = ds.sel(k_h=row["k_h"], c_h=row["c_h"], l_h=row["l_h"])
        assert float(cell["rms_body_acc"]) == row["rms_body_acc"]
        assert int(cell["index"]) == row["index"]
    assert ds.equals(df.pipe(hvrs.to_xarray))
    # A shard, a zip sweep and evaluated points: one config dimension.
    part = hvrs.sweep(GRID, shard=(0, 2)).pipe(hvrs.to_xarray)
    assert list(part["rms_body_acc"].dims) == ["config"] and part.sizes["config"] == 6
    pts = hvrs.evaluate({"preset": "paper-bench", "t_end": 1.0}, {"k_h": [2e4, 3e4], "c_h": [300.0, 600.0]})
    ds2 = hvrs.to_xarray(pts)
    assert list(ds2["k_h"].dims) == ["config"]
    np.testing.assert_array_equal(ds2["rms_body_acc"].to_numpy(), pts["rms_body_acc"].to_numpy())


def test_progress_is_reported_from_the_engine_and_drawn_by_tqdm(capsys):
    calls = []
    df = hvrs.sweep(GRID, progress=lambda done, total: calls.append((done, total)))
    assert calls and calls[-1] == (12, 12) and all(t == 12 for _, t in calls)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)
    pytest.importorskip("tqdm")
    again = hvrs.sweep(GRID, progress=True)
    assert again.equals(df)
    err = capsys.readouterr().err
    assert "hvrs sweep" in err and "12/12" in err, err
    hvrs.optimize(hvrs.DEFAULT_PROBLEM.replace("generations = 9", "generations = 1"), progress=True)
    err = capsys.readouterr().err
    assert "hvrs optimize" in err and "2/2" in err and "hypervolume" in err, err
    with pytest.raises(hvrs.ArgumentError, match="progress"):
        hvrs.sweep(GRID, progress=3)
