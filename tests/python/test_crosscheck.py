"""Independent cross-checks with scipy on the same inputs (issue 4, item 5)."""

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.signal

import hvrs
from model import matrices, state_space


def free_stroke(hvrs_layout):
    """No HVRS stroke limit (the linear system scipy integrates); the traditional layout has no
    HVRS, and hvrs refuses an l_h it would not read."""
    return {"l_h": float("inf")} if hvrs_layout else {}


@pytest.mark.parametrize("hvrs_layout", [False, True])
def test_stationary_rms_against_scipy_lyapunov(hvrs_layout):
    preset = "paper-bench" if hvrs_layout else "paper-bench-traditional"
    free = free_stroke(hvrs_layout)
    A, B, info = state_space(hvrs_layout)
    n = info["n"]
    dt = 0.001
    # Held-noise discretisation (Van Loan) and the discrete Lyapunov equation.
    big = np.zeros((A.shape[0] + 1, A.shape[0] + 1))
    big[:-1, :-1] = A
    big[:-1, -1] = B
    E = scipy.linalg.expm(big * dt)
    Phi, gam = E[:-1, :-1], E[:-1, -1]
    var_w = 1.0 / dt
    P = scipy.linalg.solve_discrete_lyapunov(Phi, np.outer(gam, gam) * var_w)
    sd = np.zeros(A.shape[0])
    sd[0], sd[n - 1] = 1.0, -1.0
    acc_row, acc_w = A[n], B[n]
    got = hvrs.stationary_rms(preset, **free)
    assert got["rms_suspension_deflection"] == pytest.approx(math.sqrt(sd @ P @ sd), rel=1e-9)
    assert got["rms_body_acc"] == pytest.approx(math.sqrt(acc_row @ P @ acc_row + acc_w**2 * var_w), rel=1e-9)
    # The continuous Lyapunov equation is the dt → 0 limit for the deflection (no feedthrough).
    Pc = scipy.linalg.solve_continuous_lyapunov(A, -np.outer(B, B))
    assert got["rms_suspension_deflection"] == pytest.approx(math.sqrt(sd @ Pc @ sd), rel=0.01)


@pytest.mark.parametrize("hvrs_layout", [False, True])
def test_frequency_response_against_a_direct_complex_solve(hvrs_layout):
    preset = "paper-bench" if hvrs_layout else "paper-bench-traditional"
    M, C, K, fk, fc, p, c_s, m_r = matrices(hvrs_layout)
    f = np.geomspace(0.2, 60, 300)
    got = hvrs.freq_response(preset, f)
    g_j = (p["m_s"] + p["m_u"]) * 9.80665
    for k, fi in enumerate(f):
        w = 2 * math.pi * fi
        x = np.linalg.solve(-(w**2) * M + 1j * w * C + K, fk + 1j * w * fc)
        xs, xu = x[0], x[-1]
        lower = x[1]  # node (HVRS) or wheel (traditional): the damper's lower end
        assert got["body_acc"][k] == pytest.approx(abs(-(w**2) * xs / (1j * w)), rel=1e-9)
        assert got["suspension_deflection"][k] == pytest.approx(abs((xs - xu) / (1j * w)), rel=1e-9)
        assert got["rel_dynamic_load"][k] == pytest.approx(abs((p["k_u"] + 1j * w * p["c_u"]) * (1 - xu) / (1j * w)) / g_j, rel=1e-9)
        assert got["damper_velocity"][k] == pytest.approx(abs(lower - xs), rel=1e-9)
        assert got["inertial_force"][k] == pytest.approx(m_r * w * abs(lower - xs), rel=1e-9)


@pytest.mark.parametrize("hvrs_layout", [False, True])
def test_twenty_second_run_against_solve_ivp(hvrs_layout):
    preset = "paper-bench" if hvrs_layout else "paper-bench-traditional"
    free = free_stroke(hvrs_layout)
    kw = dict(**free, road={"kind": "sine", "amplitude": 0.01, "frequency": 2.0}, t_end=20)
    run = hvrs.simulate(preset, **kw)
    t, z = hvrs.road_profile(preset, **free, road__kind="sine", road__amplitude=0.01, road__frequency=2.0, t_end=20)
    dt = t[1] - t[0]
    slope = np.diff(z) / dt  # the held road velocity of each step
    A, B, info = state_space(hvrs_layout, n00=0.0)
    n = info["n"]

    def rhs(tt, x):
        k = min(int(tt / dt), len(slope) - 1)
        return A @ x + B * slope[k] / info["b"]

    x0 = np.zeros(A.shape[0])
    x0[-1] = z[0]
    sol = scipy.integrate.solve_ivp(rhs, (0, 20), x0, t_eval=t, rtol=1e-10, atol=1e-12, max_step=dt)
    xs = sol.y
    acc = (A[n] @ xs[:, :-1]) + B[n] * slope / info["b"]
    sd = xs[0, :-1] - xs[n - 1, :-1]
    assert run.metrics["rms_suspension_deflection"] == pytest.approx(np.sqrt(np.mean(sd**2)), rel=1e-6)
    assert run.metrics["rms_body_acc"] == pytest.approx(np.sqrt(np.mean(acc**2)), rel=1e-6)


def test_road_spectrum_against_scipy_welch():
    t, z = hvrs.road_profile("paper-bench", road__kind="iso-harmonic", road__harmonics=2000, t_end=600)
    v = 60 / 3.6
    fs = 1 / (t[1] - t[0])
    f, pxx = scipy.signal.welch(z, fs=fs, nperseg=2**15)
    n = f / v
    g = pxx * v  # spatial PSD, m³
    g0 = 256e-6
    lo = 0.05
    while lo < 2.0:
        hi = lo * 2 ** (1 / 3)
        sel = (n >= lo) & (n < hi)
        got = np.sum(g[sel]) * (n[1] - n[0])
        want = g0 * 0.01 * (1 / lo - 1 / hi)
        assert got / want == pytest.approx(1.0, abs=0.10), (lo, hi)
        lo = hi


def wk_analogue():
    """W_k of ISO 2631-1:1997 Annex A as numerator and denominator polynomials in s, written
    from the standard (independent of the engine's realisation)."""
    w = lambda f: 2 * math.pi * f
    w1, w2, w3, w4, w5, w6 = w(0.4), w(100.0), w(12.5), w(12.5), w(2.37), w(3.35)
    q1 = q2 = 1 / math.sqrt(2)
    q4, q5, q6 = 0.63, 0.91, 0.91
    num = np.polymul([1, 0, 0], [w2**2])  # high pass s², low pass ω2²
    den = np.polymul([1, w1 / q1, w1**2], [1, w2 / q2, w2**2])
    num = np.polymul(num, [1 / w3, 1])  # acceleration–velocity transition
    den = np.polymul(den, [1 / w4**2, 1 / (q4 * w4), 1])
    num = np.polymul(num, np.array([1 / w5**2, 1 / (q5 * w5), 1]) * (w5**2 / w6**2))  # upward step
    den = np.polymul(den, [1 / w6**2, 1 / (q6 * w6), 1])
    return num, den


@pytest.mark.parametrize("hvrs_layout", [False, True])
def test_weighted_response_is_the_standards_w_k_times_the_response(hvrs_layout):
    preset = "paper-bench" if hvrs_layout else "paper-bench-traditional"
    f = np.geomspace(0.1, 400, 200)
    got = hvrs.freq_response(preset, f)
    _, h = scipy.signal.freqs(*wk_analogue(), worN=2 * math.pi * f)
    np.testing.assert_allclose(np.asarray(got["body_acc_wk"]), np.abs(h) * np.asarray(got["body_acc"]), rtol=1e-9)
    # The standard's own table (Table 3, factors × 1000: 0.5, 4, 8, 16 and 80 Hz).
    fs = np.array([0.5, 4.0, 8.0, 16.0, 80.0])
    _, ht = scipy.signal.freqs(*wk_analogue(), worN=2 * math.pi * fs)
    np.testing.assert_allclose(np.abs(ht), [0.418, 0.967, 1.036, 0.768, 0.132], rtol=0.015)


@pytest.mark.parametrize("hvrs_layout", [False, True])
def test_stationary_a_w_against_a_frequency_integration(hvrs_layout):
    # σ² of a_w under the white road noise w of unit intensity: 2 ∫ |W_k H_acc|² df, with H_acc
    # from the independent state space; the engine's held-noise value at dt = 1e-4 s is within
    # its first-order distance of the continuous one (a_w has no feedthrough).
    preset = "paper-bench" if hvrs_layout else "paper-bench-traditional"
    free = free_stroke(hvrs_layout)
    A, B, info = state_space(hvrs_layout)
    n = info["n"]
    acc_row, acc_w = A[n], B[n]
    num, den = wk_analogue()
    eye = np.eye(A.shape[0])

    def integrand(logf):
        f = math.exp(logf)
        s = 2j * math.pi * f
        h_acc = acc_row @ np.linalg.solve(s * eye - A, B) + acc_w
        wk = np.polyval(num, s) / np.polyval(den, s)
        return 2 * abs(wk * h_acc) ** 2 * f

    var, err = scipy.integrate.quad(integrand, math.log(1e-4), math.log(1e4), limit=400)
    assert err < 1e-8 * var
    got = hvrs.stationary_rms(preset, **free, dt=1e-4)["rms_body_acc_wk"]
    assert got == pytest.approx(math.sqrt(var), rel=2e-3)
    # And the weighting matters: a_w is not σ z̈_s.
    assert got < 0.99 * hvrs.stationary_rms(preset, **free, dt=1e-4)["rms_body_acc"]


@pytest.mark.parametrize("hvrs_layout", [False, True])
def test_bump_response_against_solve_ivp(hvrs_layout):
    """A cosine bump (SPEC §8): the road against its formula, then the response against an
    independent integration of the same road with scipy; peaks and the settling time from the
    integrated signal."""
    preset = "paper-bench" if hvrs_layout else "paper-bench-traditional"
    free = free_stroke(hvrs_layout)
    road = dict(road__kind="bump", road__height=0.04, road__length=0.5, road__start=5.0)
    kw = dict(**free, t_end=4, **road)
    run = hvrs.simulate(preset, **kw)
    t, z = hvrs.road_profile(preset, **kw)
    v = 60 / 3.6
    xi = v * t - 5.0
    want = np.where((xi >= 0) & (xi <= 0.5), 0.02 * (1 - np.cos(2 * math.pi * xi / 0.5)), 0.0)
    np.testing.assert_allclose(z, want, rtol=0, atol=1e-15)
    dt = t[1] - t[0]
    slope = np.diff(z) / dt
    A, B, info = state_space(hvrs_layout, n00=0.0)
    n = info["n"]

    def rhs(tt, x):
        k = min(int(tt / dt), len(slope) - 1)
        return A @ x + B * slope[k] / info["b"]

    sol = scipy.integrate.solve_ivp(rhs, (0, t[-1]), np.zeros(A.shape[0]), t_eval=t, rtol=1e-11, atol=1e-13, max_step=dt)
    xs = sol.y
    acc = (A[n] @ xs[:, :-1]) + B[n] * slope / info["b"]
    sd = xs[0, :-1] - xs[n - 1, :-1]
    m = run.metrics
    assert m["peak_body_acc"] == pytest.approx(np.max(np.abs(acc)), rel=1e-6)
    assert m["peak_suspension_deflection"] == pytest.approx(np.max(np.abs(sd)), rel=1e-6)
    assert m["rms_body_acc"] == pytest.approx(np.sqrt(np.mean(acc**2)), rel=1e-6)
    above = np.nonzero(np.abs(acc) > 0.05 * np.max(np.abs(acc)))[0]
    settle = (above[-1] + 1) * dt - 5.0 / v
    assert m["settling_time"] == pytest.approx(settle, abs=1.5 * dt)
    assert m["settling_time"] > 0.2
