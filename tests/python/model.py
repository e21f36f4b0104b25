"""An independent Python statement of SPEC §2 (Eq. 10 with the inertance split, Eq. 4), used to
cross-check the engine: M, C, K, the road filter and the outputs, written from the SPEC."""

import math

import numpy as np

BENCH = dict(m_s=312.5, m_u=43.5, k_s=20000.0, k_u=180000.0, c_u=54.8, m_h=0.261, k_h=30000.0, c_h=268.0)


def c_s_eq26(r_d=60.0, k_e=0.057, k_t=0.454, i_r=16.0, r_g=0.0285, r_m=1.1):
    return 30 * k_e * k_t * i_r**2 / (math.pi * r_g**2 * (r_d + r_m))


def m_r_eq3(i_r=16.0, j_m=0.000136, j_r=0.00005, j_g=0.00013, r_g=0.0285):
    return (i_r**2 * j_m + i_r**2 * j_r + j_g) / r_g**2


def matrices(hvrs=True, p=None, c_s=None, m_r=None):
    p = dict(BENCH, **(p or {}))
    c_s = c_s_eq26() if c_s is None else c_s
    m_r = m_r_eq3() if m_r is None else m_r
    if hvrs:
        # q = (z_s, z_h, z_u)
        M = np.array([[p["m_s"] + m_r, -m_r, 0], [-m_r, p["m_h"] + m_r, 0], [0, 0, p["m_u"]]])
        C = np.array([[c_s, -c_s, 0], [-c_s, c_s + p["c_h"], -p["c_h"]], [0, -p["c_h"], p["c_h"] + p["c_u"]]])
        K = np.array([[p["k_s"], 0, -p["k_s"]], [0, p["k_h"], -p["k_h"]], [-p["k_s"], -p["k_h"], p["k_s"] + p["k_h"] + p["k_u"]]])
        fk = np.array([0, 0, p["k_u"]])
        fc = np.array([0, 0, p["c_u"]])
    else:
        M = np.array([[p["m_s"] + m_r, -m_r], [-m_r, p["m_u"] + m_r]])
        C = np.array([[c_s, -c_s], [-c_s, c_s + p["c_u"]]])
        K = np.array([[p["k_s"], -p["k_s"]], [-p["k_s"], p["k_s"] + p["k_u"]]])
        fk = np.array([0, p["k_u"]])
        fc = np.array([0, p["c_u"]])
    return M, C, K, fk, fc, p, c_s, m_r


def state_space(hvrs=True, speed=60 / 3.6, g0=256e-6, n00=0.011, **kw):
    """ẋ = A x + B w with x = (q, q̇, z_r), ż_r = −a z_r + b w (SPEC §4)."""
    M, C, K, fk, fc, p, c_s, m_r = matrices(hvrs, **kw)
    n = M.shape[0]
    a = 2 * math.pi * n00 * speed
    b = 2 * math.pi * 0.1 * math.sqrt(g0 * speed)
    Mi = np.linalg.inv(M)
    A = np.zeros((2 * n + 1, 2 * n + 1))
    B = np.zeros(2 * n + 1)
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n] = -Mi @ K
    A[n : 2 * n, n : 2 * n] = -Mi @ C
    A[n : 2 * n, 2 * n] = Mi @ (fk - fc * a)
    B[n : 2 * n] = Mi @ fc * b
    A[2 * n, 2 * n] = -a
    B[2 * n] = b
    return A, B, dict(p=p, c_s=c_s, m_r=m_r, n=n, a=a, b=b)
