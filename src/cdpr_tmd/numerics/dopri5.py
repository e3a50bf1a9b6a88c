"""Dormand-Prince 5(4): the tableau, the step-size control constants and the dense
output, shared by every generated kernel.

The method of MATLAB's ``ode45`` and SciPy's ``RK45``: the tableau, the error
estimator and Shampine's free quartic interpolant are those of
``scipy.integrate.RK45`` (Dormand & Prince 1980; Shampine 1986).  The stepper itself
is written out per model and lane width by :mod:`cdpr_tmd.numerics.codegen`.

Step-size control (as SciPy's): the error is the RMS over components of
``err_i / (atol + rtol * max(|y_i|, |y_new_i|))``; a step is accepted when it is
<= 1; the next step is ``h * clip(0.9 * err^(-1/5), 0.2, 10)`` (no growth right
after a rejection).  Dense output on ``[t, t + h]`` at ``x in [0, 1]``:
``y + h x (q0 + x (q1 + x (q2 + x q3)))`` with ``q = K^T P``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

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
def dense_value(y_old_j, q, h, x):
    """Interpolated value at ``t_old + x h`` (``0 <= x <= 1``) of a component whose
    step started at ``y_old_j`` and whose coefficients are ``q = dense_row(K, j)``."""
    return y_old_j + h * x * (q[0] + x * (q[1] + x * (q[2] + x * q[3])))


@njit(cache=True, inline="always")
def dense_slope(q, x):
    """Time derivative of the interpolant with coefficients ``q`` at ``t_old + x h``."""
    return q[0] + x * (2.0 * q[1] + x * (3.0 * q[2] + x * 4.0 * q[3]))
