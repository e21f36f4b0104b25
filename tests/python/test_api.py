"""The Python API: every public function, its errors, and equality with the CLI."""

import io
import json
import math
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pandas as pd
import pytest

import hvrs
from conftest import run_cli

SMALL = """
name = "py grid"
analysis = "both"
[baseline]
preset = "paper-bench"
[baseline.sim]
t_end = 2.0
[reference]
kind = "traditional"
[[axis]]
param = "k_h"
values = [20000.0, 45000.0]
[[axis]]
param = "l_h"
values = ["inf", 0.006]
[[axis]]
param = "m_r"
values = [58.78, 0.0]
"""


def test_presets_and_parameters():
    p = hvrs.presets()
    assert "paper-bench" in p and "paper-bench-traditional" in p
    assert "hvrs.k_h" in hvrs.parameters() and "kind" in hvrs.parameters()
    assert hvrs.instruction_set()


def test_config_forms_agree():
    a = hvrs.simulate("paper-bench", t_end=1, k_h=40000)
    b = hvrs.simulate({"preset": "paper-bench", "k_h": 40000}, t_end=1)
    c = hvrs.simulate(hvrs.Config("paper-bench").with_(k_h=40000), t_end=1)
    d = hvrs.simulate('preset = "paper-bench"\n[hvrs]\nk_h = 40000.0\n', t_end=1)
    assert a.metrics == b.metrics == c.metrics == d.metrics
    assert "HVRS" in hvrs.Config("paper-bench").describe()
    assert "k_h" in hvrs.Config("paper-bench").to_toml()


def test_numpy_scalars_are_the_numbers_they_hold():
    """A value of np.linspace or a DataFrame cell is a numpy scalar: it had been sent as
    'np.float64(40000.0)' and refused."""
    want = hvrs.simulate("paper-bench", t_end=1, k_h=40000.0, comfort=False).metrics
    for k_h, t_end, comfort in [
        (np.float64(4e4), np.float64(1.0), np.False_),
        (np.linspace(2e4, 4e4, 3)[-1], np.int64(1), np.bool_(False)),
        (np.array(4e4), np.float32(1.0), False),
        (np.int32(40000), 1, np.array(False)),
    ]:
        got = hvrs.simulate("paper-bench", t_end=t_end, k_h=k_h, comfort=comfort).metrics
        assert got == want, (type(k_h), type(t_end), type(comfort))
    # float32 is its own value, not its shortest decimal: 0.1f is 0.10000000149011612.
    assert ("c_h", "0.10000000149011612") in hvrs.Config().with_(c_h=np.float32(0.1)).overrides


def test_simulate_series_are_numpy_and_consistent():
    r = hvrs.simulate(t_end=2, decimate=4)
    s = r.series
    assert isinstance(s["t"], np.ndarray) and s["t"].dtype == np.float64
    assert len(s["t"]) == 500 and s["t"][1] == pytest.approx(0.004)
    np.testing.assert_allclose(s["s_d"], s["z_s"] - s["z_u"], rtol=0, atol=1e-15)
    full = hvrs.simulate(t_end=2)
    assert math.isclose(np.sqrt(np.mean(full.series["a_s"] ** 2)), full.metrics["rms_body_acc"], rel_tol=1e-12)
    df = full.to_pandas()
    assert df.index.name == "t" and "f_d_rel" in df
    quiet = hvrs.simulate(t_end=2, record=False)
    assert quiet.series == {} and quiet.metrics == full.metrics


def test_simulate_matches_cli_json(hvrs_bin):
    out = run_cli(hvrs_bin, "simulate", "--json", "--t-end", "3", "--set", "c_h=400")
    cli = json.loads(out.stdout)["metrics"]
    py = hvrs.simulate(t_end=3, c_h=400).metrics
    for k, v in cli.items():
        assert py[k] == v, k


def test_energy_audit_and_array_road():
    r = hvrs.simulate(t_end=2, energy_audit=True)
    assert abs(r.audit["residual"]) < 1e-8 * r.audit["road_work"]
    assert r.audit["balanced"] is True and r.audit["relative_residual"] < 1e-8
    # An audit that rounding breaks (a 1e15 N·s/m node damper) says so.
    broken = hvrs.simulate(t_end=2, energy_audit=True, l_h=float("inf"), c_h=1e15)
    assert broken.audit["balanced"] is False and broken.audit["relative_residual"] > 1e-3
    t, z = hvrs.road_profile("paper-bench", t_end=2)
    # Given heights are the road the run sees, whatever road the configuration names (they had
    # gone in as the filtered road's noise: its z_r peaked at 3 % of theirs).
    given = hvrs.simulate(t_end=2, l_h=float("inf"), road=z)
    n = min(len(z), len(given.series["z_r"]))
    np.testing.assert_allclose(given.series["z_r"][:n], z[:n], rtol=0, atol=1e-12)
    # The same heights as the filtered run's own: the same deflections (they differ between
    # the steps only), and half the heights half of every linear response.
    own = hvrs.simulate(t_end=2, l_h=float("inf"))
    key = "rms_suspension_deflection"
    assert given.metrics[key] == pytest.approx(own.metrics[key], rel=0.02)
    half = hvrs.simulate(t_end=2, l_h=float("inf"), road=0.5 * z)
    assert half.metrics[key] == pytest.approx(0.5 * given.metrics[key], rel=1e-9)


def test_bad_input_raises_value_error_with_the_cli_message():
    cases = [
        (dict(m_s=-1), "vehicle.m_s = -1"),
        (dict(d_u=0), "absorber.d_u = 0"),
        (dict(l_h=0), "hvrs.l_h = 0"),
        (dict(dt=0), "sim.dt = 0"),
        (dict(nonsense=1), "unknown parameter 'nonsense'"),
        (dict(method="rk4", m_r=0), "RK4 stability limit"),
    ]
    for kw, msg in cases:
        with pytest.raises(ValueError, match=msg.replace("(", r"\(").replace(".", r"\.")):
            hvrs.simulate(t_end=1, **kw)
    with pytest.raises(ValueError, match="road: 3 heights given"):
        hvrs.simulate(t_end=1, road=np.zeros(3))
    with pytest.raises(ValueError, match="preset = 'nope'"):
        hvrs.simulate("nope")
    with pytest.raises(ValueError, match="unknown parameter"):
        hvrs.sweep('[baseline]\npreset = "paper-bench"\n[[axis]]\nparam = "zz"\nvalues = [1.0]\n')
    with pytest.raises(ValueError, match="out of range"):
        hvrs.sweep(SMALL, shard=(3, 2))
    with pytest.raises(ValueError, match="every frequency"):
        hvrs.freq_response(freqs=[0.0, 1.0])


def test_sweep_equals_cli_output_bit_for_bit(hvrs_bin, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SMALL)
    out = tmp_path / "s.csv"
    r = run_cli(hvrs_bin, "sweep", str(spec), "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    cli = pd.read_csv(out, comment="#", float_precision="round_trip", keep_default_na=False, na_values=[""])
    py = hvrs.sweep(SMALL)
    assert list(cli.columns) == list(py.columns)
    for c in cli.columns:
        if not pd.api.types.is_numeric_dtype(py[c]):
            assert cli[c].astype(str).tolist() == py[c].astype(str).tolist(), c
        else:
            np.testing.assert_array_equal(cli[c].to_numpy(dtype=float), py[c].to_numpy(dtype=float), err_msg=c)
    assert (py["status"] == "ok").all(), "m_r = 0 is stiff but the exact method runs it"
    d = hvrs.sweep(SMALL, as_pandas=False)
    assert isinstance(d["rms_body_acc"], np.ndarray)
    assert hvrs.sweep_info(SMALL)["configs"] == 8
    # The spec file itself, as a path string or a pathlib.Path, read as the CLI reads it.
    assert hvrs.sweep_info(str(spec)) == hvrs.sweep_info(spec) == hvrs.sweep_info(SMALL)
    pd.testing.assert_frame_equal(hvrs.sweep(spec), py)


def test_parquet_output_reads_in_pandas_as_the_python_sweep(hvrs_bin, tmp_path):
    """`hvrs sweep --out x.parquet` is a typed table pyarrow reads: same values, bit for bit."""
    import pyarrow.parquet as pq

    spec = tmp_path / "s.toml"
    spec.write_text(SMALL)
    out = tmp_path / "s.parquet"
    r = run_cli(hvrs_bin, "sweep", str(spec), "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    meta = pq.read_metadata(out)
    assert meta.num_rows == 8
    assert meta.metadata[b"hvrs.sweep"].startswith(b"# hvrs-sweep v1 spec=")
    table = pd.read_parquet(out)
    py = hvrs.sweep(SMALL)
    assert list(table.columns) == list(py.columns)
    assert table["index"].dtype == np.int64
    assert table["status"].tolist() == py["status"].tolist()
    words = {"status", "comfort", "stat_comfort"}
    assert set(py.columns) & words == words
    for c in py.columns:
        if c in words:
            assert table[c].tolist() == py[c].tolist(), c
        else:
            np.testing.assert_array_equal(table[c].to_numpy(dtype=float), py[c].to_numpy(dtype=float), err_msg=c)


def test_threads_and_shards_give_identical_rows():
    a = hvrs.sweep(SMALL, threads=1)
    b = hvrs.sweep(SMALL, threads=2)
    pd.testing.assert_frame_equal(a, b)
    parts = pd.concat([hvrs.sweep(SMALL, shard=(i, 3)) for i in range(3)], ignore_index=True)
    pd.testing.assert_frame_equal(a, parts)


def test_gil_is_released_during_a_sweep():
    counter = {"n": 0}
    done = threading.Event()

    def work():
        hvrs.sweep(None, threads=1)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    start = time.time()
    while not done.is_set() and time.time() - start < 30:
        counter["n"] += 1
    t.join()
    assert counter["n"] > 1000, "the main thread must run while Rust computes"


def test_ctrl_c_stops_a_long_sweep_within_a_second():
    code = (
        "import hvrs, sys\n"
        "spec = hvrs.DEFAULT_SWEEP.replace('count = 12', 'count = 40')\n"
        "print('start', flush=True)\n"
        "try:\n"
        "    hvrs.sweep(spec)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True); sys.exit(42)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "start"
    time.sleep(1.0)
    sent = time.time()
    p.send_signal(signal.SIGINT)
    rc = p.wait(timeout=10)
    assert rc == 42 and time.time() - sent < 2.0, (rc, time.time() - sent)


def test_freq_response_and_stationary_shapes():
    f = np.geomspace(0.5, 50, 100)
    r = hvrs.freq_response("paper-bench", f)
    assert set(r) >= {"freq", "body_acc", "rel_dynamic_load", "suspension_deflection", "damper_velocity", "inertial_force", "hvrs_velocity", "hvrs_deflection", "p_h"}
    lim = hvrs.freq_response("paper-bench", f, stroke_limited=True)
    assert np.all((lim["p_h"] > 0) & (lim["p_h"] <= 1)) and np.any(lim["p_h"] < 1)
    s = hvrs.stationary_rms("paper-bench", l_h=float("inf"))
    assert s["rms_body_acc"] == pytest.approx(1.8912, rel=0.005)


def test_mcap_read_back_with_the_mcap_package(hvrs_bin, tmp_path):
    from mcap.reader import make_reader

    out = tmp_path / "run.mcap"
    r = run_cli(hvrs_bin, "simulate", "--t-end", "1", "--decimate", "10", "--out", str(out))
    assert r.returncode == 0, r.stderr
    with open(out, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert len(summary.channels) == 7
        assert {c.topic for c in summary.channels.values()} == {"/body", "/wheel", "/damper", "/hvrs", "/road", "/electrical", "/control"}
        assert all(s.encoding == "jsonschema" for s in summary.schemas.values())
        assert summary.statistics.message_count == 7 * 100
        for schema, channel, message in reader.iter_messages(topics=["/body"]):
            body = json.loads(message.data)
            assert set(json.loads(schema.data)["properties"]) == set(body)
            assert message.log_time == round(body["t"] * 1e9)


def test_a_spec_file_reads_the_road_beside_it(tmp_path, monkeypatch):
    """A spec file's relative road.file is read from the spec's folder, as the CLI reads it,
    not from the working directory (which holds another road.csv here)."""
    specs = tmp_path / "specs"
    specs.mkdir()
    x = np.arange(0, 100.0, 0.05)
    pd.DataFrame({"x": x, "z": 0.005 * np.sin(2.1 * x)}).to_csv(specs / "road.csv", index=False)
    pd.DataFrame({"x": x, "z": 0.0 * x}).to_csv(tmp_path / "road.csv", index=False)
    spec = '[baseline]\npreset = "paper-bench"\n[baseline.road]\nkind = "csv"\nfile = "{}"\n[baseline.sim]\nt_end = 2.0\n[[axis]]\nparam = "k_h"\nvalues = [2e4, 3e4]\n'
    (specs / "sweep.toml").write_text(spec.format("road.csv"))
    monkeypatch.chdir(tmp_path)
    got = hvrs.sweep("specs/sweep.toml")
    want = hvrs.sweep(spec.format((specs / "road.csv").as_posix()))
    np.testing.assert_array_equal(got["rms_body_acc"].to_numpy(), want["rms_body_acc"].to_numpy())
    assert (got["rms_body_acc"] > 0.05).all()


def test_flags_and_counts_take_only_what_they_mean():
    # Python counts True as 1 and "no" as true: such arguments are refused by name, where
    # they had run one thread or switched the audit on.
    for call in (
        lambda: hvrs.simulate(t_end=0.5, energy_audit="no"),
        lambda: hvrs.simulate(t_end=0.5, record=0),
        lambda: hvrs.sweep(None, threads=True),
        lambda: hvrs.sweep(None, as_xarray=1),
        lambda: hvrs.freq_response(stroke_limited="no"),
        lambda: hvrs.optimize(resume="yes"),
    ):
        with pytest.raises(hvrs.ArgumentError, match="expected"):
            call()
    # numpy's bools and integers are what they hold.
    run = hvrs.simulate(t_end=0.5, energy_audit=np.bool_(True), record=np.bool_(False))
    assert run.audit is not None and len(run.series) == 0
    spec = '[baseline]\npreset = "paper-bench"\n[baseline.sim]\nt_end = 0.5\n[[axis]]\nparam = "k_h"\nvalues = [20000, 40000]\n'
    a = hvrs.sweep(spec, threads=np.int64(1))
    b = hvrs.sweep(spec, threads=2)
    pd.testing.assert_frame_equal(a, b)


def test_a_path_with_an_equals_sign_is_a_path_and_a_config_file_is_read(tmp_path, monkeypatch):
    # 'runs/k=3/spec.toml' had been read as TOML text ("invalid float"), and a configuration
    # file could not be given to simulate at all.
    folder = tmp_path / "k=3"
    folder.mkdir()
    spec = '[baseline]\npreset = "paper-bench"\n[baseline.sim]\nt_end = 0.5\n[[axis]]\nparam = "k_h"\nvalues = [20000, 30000]\n'
    (folder / "spec.toml").write_text(spec)
    monkeypatch.chdir(tmp_path)
    pd.testing.assert_frame_equal(hvrs.sweep("k=3/spec.toml"), hvrs.sweep(spec))
    assert hvrs.sweep_info("k=3/spec.toml")["configs"] == 2
    (folder / "car.toml").write_text('preset = "paper-bench"\n[hvrs]\nk_h = 40000\n[sim]\nt_end = 0.5\n')
    want = hvrs.simulate("paper-bench", k_h=40000, t_end=0.5).metrics
    assert hvrs.simulate("k=3/car.toml").metrics == want
    assert hvrs.simulate(folder / "car.toml").metrics == want


def test_a_value_the_run_does_not_read_is_refused_and_a_written_out_configuration_loads():
    # Given over a preset, a value of a part the configuration has not is refused by name.
    for kw, want in [
        (dict(road__height=0.1), "road.height = 0.1 is not used: the iso-filtered road does not read it"),
        (dict(c_sky=1000.0), "control.c_sky = 1000 is not used: the passive law"),
        (dict(end_stop="compliant", l_h=float("inf")), "hvrs.end_stop = compliant is not used"),
    ]:
        with pytest.raises(ValueError, match=re.escape(want)):
            hvrs.simulate(t_end=1, **kw)
    # Heights given as the road are the road: a road parameter beside them is not read.
    t, z = hvrs.road_profile("paper-bench", t_end=1)
    with pytest.raises(ValueError, match=re.escape("road.class = E is not used: the heights given as road are the road")):
        hvrs.simulate(t_end=1, road=z, road__class="E")
    # A whole configuration written out holds what its settings do not read (c_sky, k_stop,
    # a harmonic road's band…): it loads as it is, and runs as the preset does.
    whole = hvrs.Config("paper-bench").to_toml()
    assert "c_sky" in whole and "k_stop" in whole
    a = hvrs.simulate(whole, t_end=1).metrics["rms_body_acc"]
    assert a == hvrs.simulate("paper-bench", t_end=1).metrics["rms_body_acc"]
