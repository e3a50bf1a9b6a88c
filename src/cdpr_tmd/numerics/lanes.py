"""The kernels' rare paths that do not depend on a model's equations: compiled once per
process (and once in numba's on-disk cache) for every model and every table size.

A generated kernel (:mod:`cdpr_tmd.numerics.codegen`) keeps each simulation in flight
in one lane of its lane array ``V`` (row ``r`` of lane ``w`` at
``V[r * MAX_LANES + w]``), with per-lane scalars in ``S[w]`` (float64) and ``I[w]``
(int64) at the slots ``S_*`` / ``I_*`` below.  What a lane does on the rare paths
(taking a simulation, sampling its trajectory, certifying its settling, finishing)
depends on the model only through its number of states ``ns`` and the rows of the
blocks of ``V``, and, for the energy and the right-hand side, through the model's own
functions.  The functions here take the former as int64 arguments (``ns``; ``ry``,
``rf``, ``rk``, ...: the first rows of the state, its derivative, the stages 2..7,
...), so that one compiled signature serves every model; the model's calls stay in
small generated functions, which pass their results in (an energy) or read what these
functions leave in ``V`` (a dense state, in scratch rows).

Every function performs the floating-point operations of the code it replaced, in the
same order and with the same constants (strict IEEE arithmetic, no fast-math), so
results are bit-identical (``benchmarks/kernel_identity.py``).  The generated code
passes the integers as ``np.int64(...)``: a bare constant would be typed as a literal,
and numba would compile one specialisation per value.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cdpr_tmd.numerics.dopri5 import C2, C3, C4, C5, ORDER, dense_value
from cdpr_tmd.numerics.dopri5 import P as _DP
from cdpr_tmd.numerics.kernel_support import applied_force, base_motion, fma, prepare
from cdpr_tmd.numerics.settling import reentry, step_max_abs
from cdpr_tmd.numerics.status import (
    BAND_ABSOLUTE,
    FORCE_NONE,
    O_BAND,
    O_E0,
    O_E_END,
    O_FEV,
    O_LAST_REENTRY,
    O_PEAK,
    O_REJECTED,
    O_SETTLING,
    O_STATUS,
    O_STEPS,
    O_T_CERTIFIED,
    O_T_END,
    O_T_PEAK,
    Status,
)

#: Most simulations one thread advances together (the lane array's row stride).
MAX_LANES = 16

#: The per-lane float slots ``S[w, S_<name>]``, in order (the generated modules name
#: them the same).
S_FIELDS = ("FEND", "FA", "FD", "TMAX", "BVAL", "PEAK", "TPEAK", "BAND", "UBAND", "UPEAK",
            "E0", "RT", "RH", "RY", "RYN", "RQ0", "RQ1", "RQ2", "RQ3", "RBAND", "TCERT",
            "FP0", "FP1", "FP2", "HMAX", "FF", "FB", "FLAST", "ZA", "ZP0", "ZP1")  # fmt: skip
#: The per-lane integer slots ``I[w, I_<name>]``, in order.
I_FIELDS = ("ROW", "FK", "MAXS", "BMODE", "NST", "NREJ", "NFEV", "REJLAST", "IEV", "STATUS",
            "ON", "HIT", "OUTSIDE", "LIVE", "FROW", "FN", "FCUR", "ZK", "ZROW", "ZN",
            "ZCUR")  # fmt: skip
(S_FEND, S_FA, S_FD, S_TMAX, S_BVAL, S_PEAK, S_TPEAK, S_BAND, S_UBAND, S_UPEAK, S_E0, S_RT,
 S_RH, S_RY, S_RYN, S_RQ0, S_RQ1, S_RQ2, S_RQ3, S_RBAND, S_TCERT, S_FP0, S_FP1, S_FP2,
 S_HMAX, S_FF, S_FB, S_FLAST, S_ZA, S_ZP0, S_ZP1) = range(len(S_FIELDS))  # fmt: skip
(I_ROW, I_FK, I_MAXS, I_BMODE, I_NST, I_NREJ, I_NFEV, I_REJLAST, I_IEV, I_STATUS, I_ON,
 I_HIT, I_OUTSIDE, I_LIVE, I_FROW, I_FN, I_FCUR, I_ZK, I_ZROW, I_ZN,
 I_ZCUR) = range(len(I_FIELDS))  # fmt: skip
N_SF = len(S_FIELDS)
N_SI = len(I_FIELDS)

# The interpolant's coefficients q_r = sum_s P[s, r] k_s (dopri5.P; stage 2's row is
# zero, and q_0 is k_1 alone): the constants the generated code wrote as literals.
_P10, _P11, _P12, _P13 = (float(v) for v in _DP[0])
_P31, _P32, _P33 = (float(v) for v in _DP[2, 1:])
_P41, _P42, _P43 = (float(v) for v in _DP[3, 1:])
_P51, _P52, _P53 = (float(v) for v in _DP[4, 1:])
_P61, _P62, _P63 = (float(v) for v in _DP[5, 1:])
_P71, _P72, _P73 = (float(v) for v in _DP[6, 1:])


#: The per-lane cells of ``S`` and ``I`` the vectorised acceptance reads, as lane rows of
#: ``V`` in this order from row ``row`` of :func:`lane_rows_in` (the generated layout's
#: ``LF`` rows): the cells only a new simulation changes (``_load``), then those the
#: scalar path of a step with a rare event also changes (from :data:`FIRST_SCALAR`:
#: copied into ``V`` again after it; ``TNEXT``, the next sample time, inf when none is
#: left: the scalar path samples up to the step's end), then those the vectorised
#: acceptance also changes (from :data:`FIRST_LANES`: the row is then the current value,
#: copied back by :func:`lane_rows_out` before the scalar path runs).
LANE_ROWS = ("LIVE", "MAXS", "TMAX", "HMAX", "ON", "HIT", "FEND", "BAND", "PEAK", "TNEXT",
             "OUTSIDE", "REJLAST", "NST", "NREJ", "NFEV")  # fmt: skip
FIRST_SCALAR = 4
FIRST_LANES = 10


@njit(cache=True, error_model="numpy")
def lane_rows_in(w, V, S, I, TEV, row, first):
    """Copy lane ``w``'s cells of ``S`` and ``I`` into its lane rows ``row ..`` of ``V``
    (:data:`LANE_ROWS`, from number ``first``: 0 after a new simulation,
    :data:`FIRST_SCALAR` after the scalar path).  ``TNEXT`` is the next sample time
    (``TEV``, s), inf when none is left.  One function for every model and variant,
    instead of its 15 stores written out at each of the worker's three places (each
    generated statement costs numba milliseconds to compile)."""
    L = MAX_LANES
    if first == 0:
        V[row * L + w] = I[w, I_LIVE]
        V[(row + 1) * L + w] = I[w, I_MAXS]
        V[(row + 2) * L + w] = S[w, S_TMAX]
        V[(row + 3) * L + w] = S[w, S_HMAX]
    V[(row + 4) * L + w] = I[w, I_ON]
    V[(row + 5) * L + w] = I[w, I_HIT]
    V[(row + 6) * L + w] = S[w, S_FEND]
    V[(row + 7) * L + w] = S[w, S_BAND]
    V[(row + 8) * L + w] = S[w, S_PEAK]
    V[(row + 9) * L + w] = TEV[I[w, I_IEV]] if I[w, I_IEV] < TEV.shape[0] else np.inf
    V[(row + 10) * L + w] = I[w, I_OUTSIDE]
    V[(row + 11) * L + w] = I[w, I_REJLAST]
    V[(row + 12) * L + w] = I[w, I_NST]
    V[(row + 13) * L + w] = I[w, I_NREJ]
    V[(row + 14) * L + w] = I[w, I_NFEV]


@njit(cache=True, error_model="numpy")
def lane_rows_out(w, V, I, row):
    """Copy lane ``w``'s lane rows that the vectorised acceptance changes (from
    :data:`FIRST_LANES` of :data:`LANE_ROWS` on, rows from ``row``) back into its cells
    of ``I``, before its scalar path (which reads and writes those)."""
    L = MAX_LANES
    I[w, I_OUTSIDE] = int(V[(row + 10) * L + w])
    I[w, I_REJLAST] = int(V[(row + 11) * L + w])
    I[w, I_NST] = int(V[(row + 12) * L + w])
    I[w, I_NREJ] = int(V[(row + 13) * L + w])
    I[w, I_NFEV] = int(V[(row + 14) * L + w])


@njit(cache=True, error_model="numpy")
def extremum(y_old, y_new, q, h):
    """:func:`~cdpr_tmd.numerics.settling.step_max_abs` out of line (every model's and
    every variant's): the largest |y| over a step and where, ``(value, x in [0, 1])``."""
    return step_max_abs(y_old, y_new, q, h)


@njit(cache=True, inline="always", error_model="numpy")
def dense_row(V, w, ns, rf, rk, j):
    """The interpolant coefficients ``(q0, q1, q2, q3)`` of state component ``j`` of
    lane ``w`` from its stages: stage 1 (the derivative at the step's start) in row
    ``rf + j``, stage ``s`` = 2..7 in row ``rk + (s - 2) * ns + j`` of ``V``."""
    k1 = V[(rf + j) * MAX_LANES + w]
    k3 = V[(rk + ns + j) * MAX_LANES + w]
    k4 = V[(rk + 2 * ns + j) * MAX_LANES + w]
    k5 = V[(rk + 3 * ns + j) * MAX_LANES + w]
    k6 = V[(rk + 4 * ns + j) * MAX_LANES + w]
    k7 = V[(rk + 5 * ns + j) * MAX_LANES + w]
    # The trial step's own chains of fused multiply-adds (codegen._lin): the same bits
    # as the coefficients it stored for the peak, the extremum and the re-entry.
    return (
        _P10 * k1,
        fma(_P71, k7, fma(_P61, k6, fma(_P51, k5, fma(_P41, k4, fma(_P31, k3, _P11 * k1))))),
        fma(_P72, k7, fma(_P62, k6, fma(_P52, k5, fma(_P42, k4, fma(_P32, k3, _P12 * k1))))),
        fma(_P73, k7, fma(_P63, k6, fma(_P53, k5, fma(_P43, k4, fma(_P33, k3, _P13 * k1))))),
    )


@njit(cache=True, error_model="numpy")
def sample_lane(w, V, I, t, h, t_new, TEV, YEV, ns, ry, rf, rk):
    """Lane ``w``'s sampled trajectory at the sample times ``TEV`` (s) in
    ``(t, t_new]`` on its step ``[t, t + h]``, written to ``YEV[i, :, :ns]`` (``i`` its
    simulation); ``ns`` states from row ``ry``, the stages from rows ``rf`` and ``rk``
    (:func:`dense_row`).  Moves the lane's sample cursor ``I[w, I_IEV]``."""
    i = I[w, I_ROW]
    iev0 = I[w, I_IEV]
    iev = iev0
    for j in range(ns):
        y = V[(ry + j) * MAX_LANES + w]
        q = dense_row(V, w, ns, rf, rk, j)
        iev = iev0
        while iev < TEV.shape[0] and TEV[iev] <= t_new:
            x = (TEV[iev] - t) / h
            YEV[i, iev, j] = dense_value(y, q, h, x)
            iev += 1
    I[w, I_IEV] = iev


@njit(cache=True, error_model="numpy")
def dense_state(V, w, h, x, ns, ry, rf, rk, rd):
    """Write lane ``w``'s interpolated state at ``t + x h`` (``0 <= x <= 1``, its step
    ``[t, t + h]``) to rows ``rd .. rd + ns - 1`` of ``V`` (scratch rows)."""
    for j in range(ns):
        q = dense_row(V, w, ns, rf, rk, j)
        V[(rd + j) * MAX_LANES + w] = dense_value(V[(ry + j) * MAX_LANES + w], q, h, x)


@njit(cache=True, error_model="numpy")
def finish_lane(w, V, S, I, OUT, YEND, e_end, ns, ry, rt):
    """Write lane ``w``'s result row ``OUT[i]`` and its state at t_end ``YEND[i, :ns]``
    (``i`` its simulation; the state in rows ``ry ..``, the time in row ``rt``);
    ``e_end`` is the model's energy of that state (J).  The last re-entry's root is
    found here, from the step that held it."""
    i = I[w, I_ROW]
    status = I[w, I_STATUS]
    for j in range(ns):
        YEND[i, j] = V[(ry + j) * MAX_LANES + w]
    for j in range(ns):
        if not math.isfinite(V[(ry + j) * MAX_LANES + w]):
            status = Status.FAILED_NONFINITE.value
    outside = I[w, I_OUTSIDE] != 0
    tsettle = 0.0
    h = S[w, S_RH]
    if h > 0.0:
        q = (S[w, S_RQ0], S[w, S_RQ1], S[w, S_RQ2], S[w, S_RQ3])
        mx, xm = step_max_abs(S[w, S_RY], S[w, S_RYN], q, h)
        tsettle = S[w, S_RT] + reentry(S[w, S_RY], q, h, S[w, S_RBAND], xm) * h
    OUT[i, O_STATUS] = status
    OUT[i, O_SETTLING] = tsettle if status == Status.SETTLED.value else np.nan
    OUT[i, O_PEAK] = S[w, S_PEAK]
    OUT[i, O_BAND] = S[w, S_BAND]
    OUT[i, O_T_END] = V[rt * MAX_LANES + w]
    OUT[i, O_STEPS] = I[w, I_NST]
    OUT[i, O_REJECTED] = I[w, I_NREJ]
    OUT[i, O_FEV] = I[w, I_NFEV]
    OUT[i, O_E0] = S[w, S_E0]
    OUT[i, O_E_END] = e_end
    OUT[i, O_T_PEAK] = S[w, S_TPEAK]
    OUT[i, O_LAST_REENTRY] = np.nan if outside else tsettle
    OUT[i, O_T_CERTIFIED] = S[w, S_TCERT] if status == Status.SETTLED.value else np.nan


@njit(cache=True, error_model="numpy")
def load_begin(w, i, V, S, I, Y0, FK, FA, FD, FP, FI, FT, FV, FN, HMAX, TMAX, MAXS, BMODE,
               BAND, ZC, ZF, base, ns, ry):  # fmt: skip
    """Lane ``w`` takes simulation ``i`` at t = 0, first part: its initial state into
    rows ``ry ..`` of ``V`` (``ns`` states), its load's and band's settings into
    ``S[w]`` / ``I[w]``; with ``base`` (1: the frame moves, ``[base]``), the frame's
    motion too.  Returns the applied force (N) and the frame's displacement (m) and
    velocity (m/s) at t = 0, for the model's right-hand side."""
    for j in range(ns):
        V[(ry + j) * MAX_LANES + w] = Y0[i, j]
    fk = FK[i]
    fd = FD[i]
    frow = FI[i]
    fn = FN[frow]
    fend = fd if fk != FORCE_NONE else 0.0
    ff = fend
    fb = 0.0
    zk = 0
    if base:
        zk = ZC[i, 0]
        zrow = ZC[i, 1]
        fb = ZF[i, 1] if zk != FORCE_NONE else 0.0
        flast = max(ff, fb)
        fend = min(ff, fb) if ff > 0.0 and fb > 0.0 else flast
        on = flast > 0.0
        S[w, S_FLAST] = flast
        S[w, S_ZA] = ZF[i, 0]
        S[w, S_ZP0] = ZF[i, 2]
        S[w, S_ZP1] = ZF[i, 3]
        I[w, I_ZK] = zk
        I[w, I_ZROW] = zrow
        I[w, I_ZN] = FN[zrow]
    else:
        on = fend > 0.0
    # S_FF, S_FB: what the initial step's forces need (read by the base variants only).
    S[w, S_FF] = ff
    S[w, S_FB] = fb
    S[w, S_FEND] = fend
    S[w, S_FA] = FA[i]
    S[w, S_FD] = fd
    S[w, S_TMAX] = TMAX[i]
    S[w, S_FP0] = FP[i, 0]
    S[w, S_FP1] = FP[i, 1]
    S[w, S_FP2] = FP[i, 2]
    S[w, S_HMAX] = HMAX[i]
    S[w, S_BVAL] = BAND[i]
    I[w, I_ROW] = i
    I[w, I_FK] = fk
    I[w, I_MAXS] = MAXS[i]
    I[w, I_BMODE] = BMODE[i]
    I[w, I_FROW] = frow
    I[w, I_FN] = fn
    I[w, I_ON] = 1 if on else 0
    fe, cur = _force(w, S, I, 0.0, ff > 0.0, FT, FV)
    I[w, I_FCUR] = cur
    zb, vb, zcur = _frame(w, S, I, 0.0, fb > 0.0, FT, FV)
    if base:
        I[w, I_ZCUR] = zcur
    return fe, zb, vb


@njit(cache=True, inline="always", error_model="numpy")
def _force(w, S, I, t, on, FT, FV):
    """The applied force at ``t`` of lane ``w``'s load (look-up from the table's start)."""
    return applied_force(t, I[w, I_FK], S[w, S_FA], S[w, S_FD], on, S[w, S_FP0], S[w, S_FP1],
                         S[w, S_FP2], FT, FV, I[w, I_FROW], I[w, I_FN], 0)  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy")
def _frame(w, S, I, t, on, FT, FV):
    """The frame's motion at ``t`` of lane ``w`` (``(0, 0, 0)`` unless ``on``)."""
    return base_motion(t, I[w, I_ZK], S[w, S_ZA], on, S[w, S_ZP0], S[w, S_ZP1], FT, FV,
                       I[w, I_ZROW], I[w, I_ZN], 0)  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy")
def _stretch_end(w, S, I):
    """The end of lane ``w``'s first stretch (s): the load's first end, or t_max."""
    tmax = S[w, S_TMAX]
    return min(S[w, S_FEND], tmax) if I[w, I_ON] != 0 else tmax


@njit(cache=True, error_model="numpy")
def initial_h0(w, V, S, I, FT, FV, rtol, atol, ns, ry, rf):
    """The starting step's first guess h0 (s), Hairer-Norsett-Wanner II.4 (as
    scipy.integrate), for lane ``w`` at t = 0 (its state in rows ``ry ..``, its
    derivative in rows ``rf ..``, ``ns`` states), after :func:`load_begin`.  Returns
    ``(h0, d1, fe1, zb1, vb1)``: ``d1`` the derivative's norm, and the applied force
    (N), the frame's displacement (m) and velocity (m/s) at h0, for the model's
    right-hand side at the explicit Euler step."""
    t = 0.0
    d0 = 0.0
    d1 = 0.0
    for j in range(ns):
        y = V[(ry + j) * MAX_LANES + w]
        sc = atol + abs(y) * rtol
        d0 += (y / sc) ** 2
        d1 += (V[(rf + j) * MAX_LANES + w] / sc) ** 2
    d0 = math.sqrt(d0 / ns)
    d1 = math.sqrt(d1 / ns)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, _stretch_end(w, S, I) - t)
    fe1 = _force(w, S, I, t + h0, S[w, S_FF] > 0.0, FT, FV)[0]
    zb1, vb1, _ = _frame(w, S, I, t + h0, S[w, S_FB] > 0.0, FT, FV)
    return h0, d1, fe1, zb1, vb1


@njit(cache=True, error_model="numpy")
def initial_h(w, V, S, I, h0, d1, rtol, atol, ns, ry, rf, rf1):
    """The starting step (s) from :func:`initial_h0`'s ``h0`` and ``d1`` and the
    derivative at the explicit Euler step, in rows ``rf1 ..`` of ``V``."""
    t = 0.0
    d2 = 0.0
    for j in range(ns):
        sc = atol + abs(V[(ry + j) * MAX_LANES + w]) * rtol
        d2 += ((V[(rf1 + j) * MAX_LANES + w] - V[(rf + j) * MAX_LANES + w]) / sc) ** 2
    d2 = math.sqrt(d2 / ns) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / ORDER)
    return min(100.0 * h0, h1, _stretch_end(w, S, I) - t)


@njit(cache=True, error_model="numpy")
def load_end(w, sample, V, S, I, TEV, YEV, h, rtol, atol, base, ns, wj, ry, rfe, rzb, rvb):
    """Lane ``w`` takes its simulation, last part (after :func:`load_begin` and the
    starting step ``h``, s): the peak and the band, the samples at t = 0, the first
    step prepared (rows 0-3 of ``V``: t, h, rtol, atol), the stage forces (rows
    ``rfe ..``) and, with ``base``, the frame's motion (``rzb ..``, ``rvb ..``)
    cleared, and the counters reset.  ``wj`` is the watched state."""
    i = I[w, I_ROW]
    t = 0.0
    peak = abs(V[(ry + wj) * MAX_LANES + w])
    bval = S[w, S_BVAL]
    band = bval if I[w, I_BMODE] == BAND_ABSOLUTE else bval * peak
    iev = 0
    if sample:
        while iev < TEV.shape[0] and TEV[iev] <= 0.0:
            for j in range(ns):
                YEV[i, iev, j] = V[(ry + j) * MAX_LANES + w]
            iev += 1
    on = I[w, I_ON] != 0
    h, hit, status = prepare(t, h, 0, 0, I[w, I_MAXS], on, S[w, S_FEND], S[w, S_TMAX],
                             S[w, S_HMAX])  # fmt: skip
    V[0 * MAX_LANES + w] = t
    V[1 * MAX_LANES + w] = h
    V[2 * MAX_LANES + w] = rtol
    V[3 * MAX_LANES + w] = atol
    for s in range(6):
        V[(rfe + s) * MAX_LANES + w] = 0.0
        if base:  # (the lane's previous simulation may have left its frame motion)
            V[(rzb + s) * MAX_LANES + w] = 0.0
            V[(rvb + s) * MAX_LANES + w] = 0.0
    S[w, S_PEAK] = peak
    S[w, S_TPEAK] = 0.0
    S[w, S_BAND] = band
    S[w, S_RH] = 0.0
    S[w, S_TCERT] = np.nan
    S[w, S_UPEAK] = np.inf
    I[w, I_NST] = 0
    I[w, I_NREJ] = 0
    I[w, I_NFEV] = 2
    I[w, I_REJLAST] = 0
    I[w, I_IEV] = iev
    I[w, I_STATUS] = status
    I[w, I_HIT] = 1 if hit else 0
    I[w, I_OUTSIDE] = 1 if peak > band else 0
    I[w, I_LIVE] = 1 if sample else 0
    return band, peak


@njit(cache=True, error_model="numpy")
def stage_forces(w, V, S, I, FT, FV, base, rfe, rzb, rvb):
    """The applied force (N) at the trial step's six stage times of lane ``w`` (its load
    on), into rows ``rfe .. rfe + 5`` of ``V``; with ``base`` (1: the frame moves), the
    frame's displacement (m) and velocity (m/s) into rows ``rzb ..`` and ``rvb ..``.  A
    step never crosses a load's end (it hits it): what acts at its start acts over the
    whole step.  The last two stages are both at t + h."""
    t = V[0 * MAX_LANES + w]
    h = V[1 * MAX_LANES + w]
    fk = I[w, I_FK]
    fa = S[w, S_FA]
    fd = S[w, S_FD]
    fp0 = S[w, S_FP0]
    fp1 = S[w, S_FP1]
    fp2 = S[w, S_FP2]
    frow = I[w, I_FROW]
    fn = I[w, I_FN]
    cur = I[w, I_FCUR]
    fon = True
    bon = False
    if base:
        fon = t < S[w, S_FF]
        bon = t < S[w, S_FB]
    zk = I[w, I_ZK]
    za = S[w, S_ZA]
    zp0 = S[w, S_ZP0]
    zp1 = S[w, S_ZP1]
    zrow = I[w, I_ZROW]
    zn = I[w, I_ZN]
    zcur = I[w, I_ZCUR]
    fe = 0.0
    zb = 0.0
    vb = 0.0
    s = 0
    for ts in (t + C2 * h, t + C3 * h, t + C4 * h, t + C5 * h, t + h):
        fe, cur = applied_force(ts, fk, fa, fd, fon, fp0, fp1, fp2, FT, FV, frow, fn, cur)
        V[(rfe + s) * MAX_LANES + w] = fe
        if base:
            zb, vb, zcur = base_motion(ts, zk, za, bon, zp0, zp1, FT, FV, zrow, zn, zcur)
            V[(rzb + s) * MAX_LANES + w] = zb
            V[(rvb + s) * MAX_LANES + w] = vb
        s += 1
    V[(rfe + 5) * MAX_LANES + w] = fe
    if base:
        V[(rzb + 5) * MAX_LANES + w] = zb
        V[(rvb + 5) * MAX_LANES + w] = vb
        I[w, I_ZCUR] = zcur
    I[w, I_FCUR] = cur
