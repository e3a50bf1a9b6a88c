"""Dormand-Prince 5(4) stepper with dense output, compiled with numba.

The method of MATLAB's ``ode45`` and SciPy's ``RK45``: the tableau, the error
estimator and Shampine's free quartic interpolant are those of
``scipy.integrate.RK45`` (Dormand & Prince 1980; Shampine 1986).  The stepper,
the step-size control and the dense output are separate functions; the drivers
that combine them with events live in :mod:`cdpr_tmd.engine`.

Step-size control (as SciPy's): the error is the RMS over components of
``err_i / (atol + rtol * max(|y_i|, |y_new_i|))``; a step is accepted when it is
<= 1; the next step is ``h * clip(0.9 * err^(-1/5), 0.2, 10)`` (no growth right
after a rejection).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .dynamics import N_STATE, rhs

C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1 / 5, 0.0, 0.0, 0.0, 0.0],
        [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
        [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    ]
)
B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
P = np.array(
    [
        [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [
            0.0,
            127303824393 / 49829197408,
            -318862633887 / 49829197408,
            701980252875 / 199316789632,
        ],
        [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)

ORDER = 5
ERROR_ORDER = 4
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0


@njit(cache=True)
def dp5_step(t, y, f0, h, p, l0, k, b, pt, pulse_on, K, ytmp, y_new, err):
    """One Dormand-Prince step of size ``h`` from ``(t, y)`` with ``f0 = f(t, y)``.

    Fills ``K`` (shape (7, n): the stages, ``K[6] = f(t + h, y_new)``), ``y_new``
    (5th-order solution) and ``err`` (embedded error estimate, state units).
    """
    n = N_STATE  # a compile-time constant: loops unroll
    for j in range(n):
        K[0, j] = f0[j]
    for s in range(1, 6):
        for j in range(n):
            acc = 0.0
            for m in range(s):
                acc += A[s, m] * K[m, j]
            ytmp[j] = y[j] + h * acc
        rhs(t + C[s] * h, ytmp, p, l0, k, b, pt, pulse_on, K[s])
    for j in range(n):
        acc = 0.0
        for m in range(6):
            acc += B[m] * K[m, j]
        y_new[j] = y[j] + h * acc
    rhs(t + h, y_new, p, l0, k, b, pt, pulse_on, K[6])
    for j in range(n):
        acc = 0.0
        for m in range(7):
            acc += E[m] * K[m, j]
        err[j] = h * acc


@njit(cache=True, inline="always")
def error_norm(err, y, y_new, rtol, atol):
    """RMS of the error scaled by ``atol + rtol * max(|y|, |y_new|)``."""
    n = N_STATE
    acc = 0.0
    for j in range(n):
        sc = atol + rtol * max(abs(y[j]), abs(y_new[j]))
        r = err[j] / sc
        acc += r * r
    return np.sqrt(acc / n)


@njit(cache=True)
def dense_coefficients(K, Q):
    """Interpolant coefficients ``Q = K.T @ P`` (shape (n, 4)) of the last step."""
    n = N_STATE
    for j in range(n):
        for q in range(4):
            acc = 0.0
            for m in range(7):
                acc += K[m, j] * P[m, q]
            Q[j, q] = acc


@njit(cache=True, inline="always")
def dense_value(y_old, Q, h, x, j):
    """Component ``j`` of the interpolant at ``t_old + x h`` (``0 <= x <= 1``)."""
    return y_old[j] + h * x * (Q[j, 0] + x * (Q[j, 1] + x * (Q[j, 2] + x * Q[j, 3])))


@njit(cache=True, inline="always")
def dense_slope(Q, x, j):
    """Time derivative of component ``j`` of the interpolant at ``t_old + x h``."""
    return Q[j, 0] + x * (2.0 * Q[j, 1] + x * (3.0 * Q[j, 2] + x * 4.0 * Q[j, 3]))


@njit(cache=True)
def initial_step(t, y, f0, t_end, p, l0, k, b, pt, pulse_on, rtol, atol, ytmp, f1):
    """Starting step size, Hairer-Norsett-Wanner II.4 (as ``scipy.integrate``)."""
    n = y.shape[0]
    d0 = 0.0
    d1 = 0.0
    for j in range(n):
        sc = atol + abs(y[j]) * rtol
        d0 += (y[j] / sc) ** 2
        d1 += (f0[j] / sc) ** 2
    d0 = np.sqrt(d0 / n)
    d1 = np.sqrt(d1 / n)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, t_end - t)
    for j in range(n):
        ytmp[j] = y[j] + h0 * f0[j]
    rhs(t + h0, ytmp, p, l0, k, b, pt, pulse_on, f1)
    d2 = 0.0
    for j in range(n):
        sc = atol + abs(y[j]) * rtol
        d2 += ((f1[j] - f0[j]) / sc) ** 2
    d2 = np.sqrt(d2 / n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / ORDER)
    return min(100.0 * h0, h1, t_end - t)


@njit(cache=True)
def solve_fixed(y0, t0, t1, n_steps, p, l0, k, b, pt):
    """Integrate with ``n_steps`` equal Dormand-Prince steps (no error control).

    Used to measure the convergence order.  Returns the state at ``t1``, shape (n,).
    """
    n = y0.shape[0]
    y = y0.copy()
    f = np.empty(n)
    K = np.empty((7, n))
    ytmp = np.empty(n)
    y_new = np.empty(n)
    err = np.empty(n)
    h = (t1 - t0) / n_steps
    t = t0
    rhs(t, y, p, l0, k, b, pt, False, f)
    for _ in range(n_steps):
        dp5_step(t, y, f, h, p, l0, k, b, pt, False, K, ytmp, y_new, err)
        t += h
        for j in range(n):
            y[j] = y_new[j]
            f[j] = K[6, j]
    return y
