"""Design work from Python: hvrs.evaluate (the batched primitive), hvrs.optimize (the CLI's
run, same bytes), and hvrs.pymoo.Problem driven by pymoo's NSGA2."""

import threading
import time

import numpy as np
import pandas as pd
import pytest

import hvrs
from conftest import run_cli

# A problem small enough for a test: 2 s runs, 12 candidates × 4 generations, a constraint.
PROBLEM = """
name = "py problem"
seed = 3
population = 12
generations = 3
[baseline]
preset = "paper-bench"
sim.t_end = 2.0
[[variable]]
param = "k_h"
min = 10000.0
max = 120000.0
scale = "log"
[[variable]]
param = "c_h"
min = 50.0
max = 2000.0
[[variable]]
param = "l_h"
values = [0.005, 0.01, "inf"]
[[objective]]
metric = "rms_body_acc"
[[objective]]
metric = "mean_recoverable_power"
sense = "max"
[[constraint]]
expr = "rms_suspension_deflection <= 0.02"
"""


def test_evaluate_gives_the_rows_of_the_same_points_as_a_zipped_sweep():
    pts = {"k_h": [20000.0, 45000.0, 30000.0], "c_h": [300.0, 800.0, 120.0], "l_h": ["inf", "0.006", "0.01"]}
    spec = "\n".join(
        ["combine = \"zip\"", "[baseline]", "preset = \"paper-bench\"", "[baseline.sim]", "t_end = 2.0"]
        + [f"[[axis]]\nparam = \"{k}\"\nvalues = [{', '.join(repr(v) if isinstance(v, float) else repr(str(v)) for v in vs)}]" for k, vs in pts.items()]
    ).replace("'", '"')
    grid = hvrs.sweep(spec)
    rows = hvrs.evaluate({"preset": "paper-bench", "t_end": 2.0}, pd.DataFrame(pts))
    assert list(rows["status"]) == ["ok"] * 3
    # Every column of the rows is the sweep's (which adds only its frequency summary).
    assert set(rows.columns) <= set(grid.columns)
    for c in rows.columns:
        if pd.api.types.is_numeric_dtype(grid[c]):
            np.testing.assert_array_equal(rows[c].to_numpy(dtype=float), grid[c].to_numpy(dtype=float), err_msg=c)
        else:
            assert rows[c].astype(str).tolist() == grid[c].astype(str).tolist(), c
    # Threads change nothing; a dict of numpy arrays is the same as a DataFrame.
    again = hvrs.evaluate({"preset": "paper-bench", "t_end": 2.0}, {k: np.asarray(v) for k, v in pts.items()}, threads=1)
    pd.testing.assert_frame_equal(rows, again)


def test_a_point_out_of_range_is_a_row_with_its_reason_and_bad_columns_are_refused():
    rows = hvrs.evaluate("paper-bench", {"k_h": [2e4, -5.0, 3e4], "t_end": [1.0, 1.0, 1.0]})
    assert rows["status"][0] == "ok" and rows["status"][2] == "ok"
    assert rows["status"][1].startswith("invalid") and "k_h" in rows["status"][1]
    assert np.isnan(rows["rms_body_acc"][1])
    with pytest.raises(hvrs.SpecError, match="k_hh"):
        hvrs.evaluate("paper-bench", {"k_hh": [1.0]})
    with pytest.raises(hvrs.SpecError, match="c_h has 1 values where the first has 2"):
        hvrs.evaluate("paper-bench", {"k_h": [2e4, 3e4], "c_h": [300.0]})
    with pytest.raises(hvrs.ArgumentError, match="analysis"):
        hvrs.evaluate("paper-bench", {"k_h": [2e4]}, analysis="fast")
    with pytest.raises(hvrs.ArgumentError, match="1-D"):
        hvrs.evaluate("paper-bench", {"k_h": [[2e4]]})
    with pytest.raises(hvrs.ArgumentError, match="threads"):
        hvrs.evaluate("paper-bench", {"k_h": [2e4]}, threads=0)


def test_stationary_evaluation_and_a_reference():
    rows = hvrs.evaluate("paper-bench", {"k_h": [2e4, 4e4]}, analysis="stationary", reference={"kind": "traditional"})
    one = hvrs.stationary_rms("paper-bench", k_h=2e4)
    assert rows["stat_rms_body_acc"][0] == one["rms_body_acc"]
    trad = hvrs.stationary_rms("paper-bench", kind="traditional")
    # The relative change is against the reference given, not the base.
    assert rows["stat_chg_rms_body_acc"][0] == pytest.approx(one["rms_body_acc"] / trad["rms_body_acc"] - 1.0, rel=1e-12)
    own = hvrs.evaluate("paper-bench", {"k_h": [2e4]}, analysis="stationary")
    base = hvrs.stationary_rms("paper-bench")
    assert own["stat_chg_rms_body_acc"][0] == pytest.approx(one["rms_body_acc"] / base["rms_body_acc"] - 1.0, rel=1e-12)


def test_the_gil_is_released_during_an_evaluation():
    n = 1500
    pts = {"k_h": np.linspace(15e3, 60e3, n), "l_h": np.full(n, 0.01)}
    counter = {"n": 0}
    done = threading.Event()

    def work():
        hvrs.evaluate("paper-bench", pts, threads=1)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    start = time.time()
    while not done.is_set() and time.time() - start < 60:
        counter["n"] += 1
    t.join()
    assert counter["n"] > 1000, "the main thread must run while Rust computes"


def test_optimize_writes_the_cli_bytes_on_any_thread_count(hvrs_bin, tmp_path):
    spec = tmp_path / "p.toml"
    spec.write_text(PROBLEM)
    r = run_cli(hvrs_bin, "optimize", str(spec), "--out", str(tmp_path / "cli.csv"), "--quiet")
    assert r.returncode == 0, r.stderr
    calls = []
    res = hvrs.optimize(str(spec), out=str(tmp_path / "py.csv"), threads=1, progress=lambda *a: calls.append(a))
    for ext in ("csv", "evals.csv", "history.csv"):
        assert (tmp_path / f"cli.{ext}").read_bytes() == (tmp_path / f"py.{ext}").read_bytes(), ext
    assert [c[0] for c in calls] == [0, 1, 2, 3] and [c[2] for c in calls] == [12, 24, 36, 48]
    assert all(c[1] == 4 for c in calls)
    assert len(res.evaluations) == 48 and list(res.history["evaluations"]) == [12, 24, 36, 48]
    assert (res.front["rms_suspension_deflection"] <= 0.02).all()
    assert set(res.front["l_h"].astype(str)) <= {"0.005", "0.01", "inf"}
    assert res.best["rms_body_acc"][0] == res.evaluations["rms_body_acc"][res.evaluations["status"] == "ok"].min()
    # In memory (a temporary folder) and on two threads: the same front.
    mem = hvrs.optimize(PROBLEM, threads=2)
    pd.testing.assert_frame_equal(mem.front, res.front)
    assert mem.files == []
    # An existing run is never overwritten; resuming a complete one replays it.
    with pytest.raises(hvrs.HvrsError, match="--resume|resume"):
        hvrs.optimize(PROBLEM, out=str(tmp_path / "py.csv"))
    again = hvrs.optimize(PROBLEM, out=str(tmp_path / "py.csv"), resume=True)
    assert again.reused == 48 and again.dropped is None
    pd.testing.assert_frame_equal(again.front, res.front)
    # A damaged evaluation (NaN, which hvrs never writes) is computed again, never replayed.
    evals = tmp_path / "py.evals.csv"
    lines = evals.read_text().splitlines(keepends=True)
    k = next(i for i in range(12, len(lines)) if ",ok," in lines[i])
    head, tail = lines[k].split(",ok,", 1)
    lines[k] = head + ",ok,NaN," + tail.split(",", 1)[1]
    evals.write_text("".join(lines))
    mended = hvrs.optimize(PROBLEM, out=str(tmp_path / "py.csv"), resume=True)
    assert mended.reused == k - 2 and mended.dropped[0] == 48 - (k - 2), mended.dropped
    assert "'NaN'" in mended.dropped[1]
    assert evals.read_bytes() == (tmp_path / "cli.evals.csv").read_bytes()
    pd.testing.assert_frame_equal(mended.front, res.front)


def test_optimize_rejects_a_bad_problem_naming_the_field():
    with pytest.raises(hvrs.SpecError, match="population"):
        hvrs.optimize(PROBLEM.replace("population = 12", "population = 1"))
    with pytest.raises(hvrs.ArgumentError, match="progress"):
        hvrs.optimize(PROBLEM, progress="yes")


def test_pymoo_nsga2_drives_an_hvrs_problem():
    pytest.importorskip("pymoo")
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.optimize import minimize

    import hvrs.pymoo

    problem = hvrs.pymoo.Problem(PROBLEM)
    assert (problem.n_var, problem.n_obj, problem.n_ieq_constr) == (3, 2, 1)
    res = minimize(problem, NSGA2(pop_size=12), ("n_gen", 3), seed=1, verbose=False)
    assert len(problem.batches) == 3
    x = np.atleast_2d(res.X)
    designs = problem.decode(x)
    assert list(designs.columns) == ["k_h", "c_h", "l_h"]
    assert ((designs["k_h"] >= 1e4) & (designs["k_h"] <= 1.2e5)).all()
    # The objectives pymoo saw are the metrics of the same designs evaluated directly.
    rows = hvrs.evaluate({"preset": "paper-bench", "t_end": 2.0}, designs)
    np.testing.assert_array_equal(np.atleast_2d(res.F)[:, 0], rows["rms_body_acc"].to_numpy())
    np.testing.assert_array_equal(np.atleast_2d(res.F)[:, 1], -rows["mean_recoverable_power"].to_numpy())
    assert (np.atleast_2d(res.G)[:, 0] <= 0).all()
    np.testing.assert_allclose(np.atleast_2d(res.G)[:, 0], rows["rms_suspension_deflection"].to_numpy() - 0.02, rtol=0, atol=0)
    with pytest.raises(hvrs.ArgumentError, match="columns"):
        problem.decode(np.zeros((2, 4)))
