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

The state is a 4-tuple of floats (see :mod:`cdpr_tmd.dynamics`); all arithmetic of a
step stays in registers.  A model with another number of states needs its own
``_axpy``-style helpers (the only place the width appears).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cdpr_tmd.model.dynamics import model_tuple, rhs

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

# Scalar copies of the tableau (tuple and array indexing with constants folds away).
A21 = A[1, 0]
A31, A32 = A[2, 0], A[2, 1]
A41, A42, A43 = A[3, 0], A[3, 1], A[3, 2]
A51, A52, A53, A54 = A[4, 0], A[4, 1], A[4, 2], A[4, 3]
A61, A62, A63, A64, A65 = A[5, 0], A[5, 1], A[5, 2], A[5, 3], A[5, 4]
B1, B3, B4, B5, B6 = B[0], B[2], B[3], B[4], B[5]
E1, E3, E4, E5, E6, E7 = E[0], E[2], E[3], E[4], E[5], E[6]
C2, C3, C4, C5 = C[1], C[2], C[3], C[4]


@njit(cache=True, inline="always")
def _axpy(y, h, c, k):
    """y + h c k for 4-tuples."""
    hc = h * c
    return (y[0] + hc * k[0], y[1] + hc * k[1], y[2] + hc * k[2], y[3] + hc * k[3])


@njit(cache=True, inline="always")
def dp5_step(t, y, f0, h, m, pulse_on):
    """One Dormand-Prince step of size ``h`` from ``(t, y)`` with ``f0 = f(t, y)``.

    Returns ``(y_new, err, K)``: the 5th-order solution, the embedded error
    estimate (state units) and the seven stages ``K`` (``K[6] = f(t + h, y_new)``,
    the FSAL stage), all 4-tuples.
    """
    k1 = f0
    k2 = rhs(t + C2 * h, _axpy(y, h, A21, k1), m, pulse_on)
    y3 = _axpy(_axpy(y, h, A31, k1), h, A32, k2)
    k3 = rhs(t + C3 * h, y3, m, pulse_on)
    y4 = _axpy(_axpy(_axpy(y, h, A41, k1), h, A42, k2), h, A43, k3)
    k4 = rhs(t + C4 * h, y4, m, pulse_on)
    y5 = _axpy(_axpy(_axpy(_axpy(y, h, A51, k1), h, A52, k2), h, A53, k3), h, A54, k4)
    k5 = rhs(t + C5 * h, y5, m, pulse_on)
    y6 = _axpy(_axpy(_axpy(_axpy(_axpy(y, h, A61, k1), h, A62, k2), h, A63, k3), h, A64, k4),
               h, A65, k5)  # fmt: skip
    k6 = rhs(t + h, y6, m, pulse_on)
    y_new = _axpy(_axpy(_axpy(_axpy(_axpy(y, h, B1, k1), h, B3, k3), h, B4, k4), h, B5, k5),
                  h, B6, k6)  # fmt: skip
    k7 = rhs(t + h, y_new, m, pulse_on)
    z = (0.0, 0.0, 0.0, 0.0)
    err = _axpy(_axpy(_axpy(_axpy(_axpy(_axpy(z, h, E1, k1), h, E3, k3), h, E4, k4), h, E5, k5),
                      h, E6, k6), h, E7, k7)  # fmt: skip
    return y_new, err, (k1, k2, k3, k4, k5, k6, k7)


@njit(cache=True, inline="always")
def error_norm(err, y, y_new, rtol, atol):
    """RMS of the error scaled by ``atol + rtol * max(|y|, |y_new|)``."""
    acc = 0.0
    for j in range(4):
        r = err[j] / (atol + rtol * max(abs(y[j]), abs(y_new[j])))
        acc += r * r
    return np.sqrt(0.25 * acc)


@njit(cache=True, inline="always")
def dense_row(K, j):
    """Interpolant coefficients of component ``j``: ``(K.T @ P)[j]``, a 4-tuple."""
    # P's second row is zero: the second stage does not enter the interpolant.
    k1, k3, k4, k5, k6, k7 = K[0][j], K[2][j], K[3][j], K[4][j], K[5][j], K[6][j]
    return (
        k1 * P[0, 0],
        k1 * P[0, 1] + k3 * P[2, 1] + k4 * P[3, 1] + k5 * P[4, 1] + k6 * P[5, 1] + k7 * P[6, 1],
        k1 * P[0, 2] + k3 * P[2, 2] + k4 * P[3, 2] + k5 * P[4, 2] + k6 * P[5, 2] + k7 * P[6, 2],
        k1 * P[0, 3] + k3 * P[2, 3] + k4 * P[3, 3] + k5 * P[4, 3] + k6 * P[5, 3] + k7 * P[6, 3],
    )


@njit(cache=True, inline="always")
def dense_value(y_old_j, q, h, x):
    """Interpolated value at ``t_old + x h`` (``0 <= x <= 1``) of a component whose
    step started at ``y_old_j`` and whose coefficients are ``q = dense_row(K, j)``."""
    return y_old_j + h * x * (q[0] + x * (q[1] + x * (q[2] + x * q[3])))


@njit(cache=True, inline="always")
def dense_slope(q, x):
    """Time derivative of the interpolant with coefficients ``q`` at ``t_old + x h``."""
    return q[0] + x * (2.0 * q[1] + x * (3.0 * q[2] + x * 4.0 * q[3]))


@njit(cache=True, inline="always")
def initial_step(t, y, f0, t_end, m, pulse_on, rtol, atol):
    """Starting step size, Hairer-Norsett-Wanner II.4 (as ``scipy.integrate``)."""
    d0 = 0.0
    d1 = 0.0
    for j in range(4):
        sc = atol + abs(y[j]) * rtol
        d0 += (y[j] / sc) ** 2
        d1 += (f0[j] / sc) ** 2
    d0 = np.sqrt(d0 / 4)
    d1 = np.sqrt(d1 / 4)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, t_end - t)
    f1 = rhs(t + h0, _axpy(y, h0, 1.0, f0), m, pulse_on)
    d2 = 0.0
    for j in range(4):
        sc = atol + abs(y[j]) * rtol
        d2 += ((f1[j] - f0[j]) / sc) ** 2
    d2 = np.sqrt(d2 / 4) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / ORDER)
    return min(100.0 * h0, h1, t_end - t)


@njit(cache=True)
def solve_fixed(y0, t0, t1, n_steps, p, l0, k, b, pt):
    """Integrate with ``n_steps`` equal Dormand-Prince steps (no error control).

    Used to measure the convergence order.  ``y0`` shape (4,); parameters as packed
    by :func:`cdpr_tmd.engine.pack`.  Returns the state at ``t1``, shape (4,).
    """
    m = model_tuple(p, l0, k, b, pt)
    y = (y0[0], y0[1], y0[2], y0[3])
    h = (t1 - t0) / n_steps
    t = t0
    f = rhs(t, y, m, False)
    for _ in range(n_steps):
        y, err, K = dp5_step(t, y, f, h, m, False)
        f = K[6]
        t += h
    return np.array([y[0], y[1], y[2], y[3]])
