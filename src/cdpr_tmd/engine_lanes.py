"""Batch engine that advances several simulations per thread in lock-step ("lanes").

:func:`run_packed_lanes` computes what :func:`cdpr_tmd.engine.run_packed` computes,
with another organisation of the work: each numba thread takes a block of simulations
and keeps ``lanes`` (W) of them in flight at once.  Every iteration makes one trial
Dormand-Prince step in every lane; the stages of all lanes are computed in loops over
the lanes (structure of arrays, one contiguous row of W values per state component
and stage), which LLVM turns into SIMD code and which, even where it does not, gives
the processor W independent dependency chains instead of one.  Then each lane, on its
own, accepts or rejects its step, updates its step size and its settling tracking,
and stops on the same criteria as :func:`cdpr_tmd.engine._simulate`; a lane whose
simulation has finished is refilled with the next simulation of the block.

Every lane has its own t, h, state, step-size control, pulse and settling state, and
the floating-point operations of a step are the same, in the same order, as those of
the scalar driver (strict IEEE arithmetic, no fast-math, as the scalar driver is
compiled), so each simulation takes exactly the same steps and gives the same numbers.
``tests/test_engine_lanes.py`` checks this against :func:`~cdpr_tmd.engine.run_packed`.

The lane width is a compile-time constant: it is passed as a tuple of W zeros, whose
length numba knows when it compiles, so each width has its own compiled (and cached)
kernel with loops of constant trip count.  Only batches without sampled output
(``t_eval``) are handled, as in :func:`~cdpr_tmd.engine.run_packed`.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from .dynamics import (
    FORCE_HALF_SINE,
    FORCE_NONE,
    FORCE_RECTANGULAR,
    MODEL_LINEAR,
    P_BA,
    P_BR,
    P_FAMP,
    P_FDUR,
    P_FKIND,
    P_KA,
    P_KLIN,
    P_MA,
    P_ME,
    P_MODEL,
    P_TMD,
    model_tuple,
    rhs,
    structure_potential,
    total_energy,
)
from .engine import (
    BAND_ABSOLUTE,
    N_OUT,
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
    O_T_END,
    O_T_PEAK,
    PackedBatch,
)
from .integrate import (
    A21,
    A31,
    A32,
    A41,
    A42,
    A43,
    A51,
    A52,
    A53,
    A54,
    A61,
    A62,
    A63,
    A64,
    A65,
    B1,
    B3,
    B4,
    B5,
    B6,
    C2,
    C3,
    C4,
    C5,
    E1,
    E3,
    E4,
    E5,
    E6,
    E7,
    ERROR_ORDER,
    MAX_FACTOR,
    MIN_FACTOR,
    SAFETY,
    dense_row,
    initial_step,
)
from .settling import reentry, step_max_abs

#: Lane widths :func:`run_packed_lanes` accepts.
LANE_WIDTHS = (1, 2, 4, 8, 16)

# Layout of the per-block scratch vector, in rows of W values (row r, lane w is at
# r * W + w).  One vector with constant row offsets lets LLVM see that the rows do
# not overlap, so the lane loops vectorise without run-time alias checks.
R_Y = 0  # state at t (4 rows: z1, v1, z2, v2)
R_K1 = 4  # f(t, y), the first stage (FSAL)
R_K2 = 8
R_K3 = 12
R_K4 = 16
R_K5 = 20
R_K6 = 24
R_K7 = 28  # f(t + h, y_new)
R_YS = 32  # argument of the stage being evaluated
R_YN = 36  # 5th-order solution y_new
R_ERR = 40  # embedded error estimate
R_H = 44  # trial step
R_EN = 45  # error norm of the trial step
R_ACC = 46  # cable force accumulator
R_FE = 47  # applied force at the stage time
R_ME = 48  # platform mass
R_BR = 49  # air damping
R_MA = 50  # TMD mass (1.0 without a TMD, never used then)
R_KA = 51
R_BA = 52
R_TMD = 53  # 1.0 with a TMD
R_LIN = 54  # 1.0 for the linear model
R_KLIN = 55
R_RTOL = 56
R_ATOL = 57
N_ROWS = 58
# After the N_ROWS rows: four blocks of n_cables rows (rest length, stiffness,
# damping, pretension), row (q * n_cables + c) for quantity q and cable c.

_EPS = 2.220446049250313e-16


@njit(cache=True, inline="always")
def _lane_rhs(W, S, cab, nc, r_in, r_out):
    """f(t, y) for every lane: rows ``r_in..r_in+3`` of ``S`` in, ``r_out..`` out.

    The applied force is taken from row ``R_FE``.  The operations per lane are those
    of :func:`cdpr_tmd.dynamics.rhs` in the same order; the model and TMD branches
    become selects, so the loops have no branches.
    """
    i_z = r_in * W
    i_v = (r_in + 1) * W
    i_a = R_ACC * W
    for w in range(W):
        S[i_a + w] = 0.0
    # Cable forces (dynamics.cable_force): f = sum over cables, in cable order.
    for c in range(nc):
        i_l0 = cab + c * W
        i_k = cab + (nc + c) * W
        i_b = cab + (2 * nc + c) * W
        i_pt = cab + (3 * nc + c) * W
        for w in range(W):
            z = S[i_z + w]
            v = S[i_v + w]
            l0 = S[i_l0 + w]
            z2 = z * z
            L = np.sqrt(l0 * l0 + z2)
            inv_l = 1.0 / L
            s = z2 / (L + l0)
            S[i_a + w] += (S[i_k + w] * s + S[i_pt + w]) * z * inv_l + S[
                i_b + w
            ] * z2 * inv_l * inv_l * v
    for w in range(W):
        z1 = S[r_in * W + w]
        v1 = S[(r_in + 1) * W + w]
        z2 = S[(r_in + 2) * W + w]
        v2 = S[(r_in + 3) * W + w]
        fc = S[i_a + w]
        fl = S[R_KLIN * W + w] * z1
        fs = fl if S[R_LIN * W + w] != 0.0 else fc
        f = fs + S[R_BR * W + w] * v1
        fe = S[R_FE * W + w]
        ft_on = S[R_KA * W + w] * (z1 - z2) + S[R_BA * W + w] * (v1 - v2)
        tmd = S[R_TMD * W + w] != 0.0
        ft = ft_on if tmd else 0.0
        a1 = (fe - f - ft) / S[R_ME * W + w]
        a2 = ft / S[R_MA * W + w]
        S[r_out * W + w] = v1
        S[(r_out + 1) * W + w] = a1
        S[(r_out + 2) * W + w] = v2 if tmd else 0.0
        S[(r_out + 3) * W + w] = a2 if tmd else 0.0


@njit(cache=True, inline="always")
def _lane_forces(W, S, T, FAMP, FDUR, FKIND, PULSE, c):
    """Applied force at ``t + c h`` in every lane (row ``R_FE``), as
    :func:`cdpr_tmd.dynamics.external_force`; zero in lanes whose pulse is over."""
    for w in range(W):
        fe = 0.0
        if PULSE[w]:
            h = S[R_H * W + w]
            ts = T[w] + h if c == 1.0 else T[w] + c * h
            if FKIND[w] == FORCE_HALF_SINE:
                fe = FAMP[w] * np.sin(np.pi * ts / FDUR[w])
            elif FKIND[w] == FORCE_RECTANGULAR:
                fe = FAMP[w]
        S[R_FE * W + w] = fe


@njit(cache=True, inline="always")
def _lane_step(W, S, cab, nc, pulse, T, FAMP, FDUR, FKIND, PULSE):
    """One trial Dormand-Prince step in every lane (:func:`cdpr_tmd.integrate.dp5_step`
    and :func:`~cdpr_tmd.integrate.error_norm`, lane-wise): fills the stages
    ``R_K2..R_K7``, ``R_YN`` and the error norm ``R_EN``."""
    # Stage 2
    if pulse:
        _lane_forces(W, S, T, FAMP, FDUR, FKIND, PULSE, C2)
    for j in range(4):
        for w in range(W):
            h = S[R_H * W + w]
            S[(R_YS + j) * W + w] = S[(R_Y + j) * W + w] + (h * A21) * S[(R_K1 + j) * W + w]
    _lane_rhs(W, S, cab, nc, R_YS, R_K2)
    # Stage 3
    if pulse:
        _lane_forces(W, S, T, FAMP, FDUR, FKIND, PULSE, C3)
    for j in range(4):
        for w in range(W):
            h = S[R_H * W + w]
            u = S[(R_Y + j) * W + w] + (h * A31) * S[(R_K1 + j) * W + w]
            S[(R_YS + j) * W + w] = u + (h * A32) * S[(R_K2 + j) * W + w]
    _lane_rhs(W, S, cab, nc, R_YS, R_K3)
    # Stage 4
    if pulse:
        _lane_forces(W, S, T, FAMP, FDUR, FKIND, PULSE, C4)
    for j in range(4):
        for w in range(W):
            h = S[R_H * W + w]
            u = S[(R_Y + j) * W + w] + (h * A41) * S[(R_K1 + j) * W + w]
            u = u + (h * A42) * S[(R_K2 + j) * W + w]
            S[(R_YS + j) * W + w] = u + (h * A43) * S[(R_K3 + j) * W + w]
    _lane_rhs(W, S, cab, nc, R_YS, R_K4)
    # Stage 5
    if pulse:
        _lane_forces(W, S, T, FAMP, FDUR, FKIND, PULSE, C5)
    for j in range(4):
        for w in range(W):
            h = S[R_H * W + w]
            u = S[(R_Y + j) * W + w] + (h * A51) * S[(R_K1 + j) * W + w]
            u = u + (h * A52) * S[(R_K2 + j) * W + w]
            u = u + (h * A53) * S[(R_K3 + j) * W + w]
            S[(R_YS + j) * W + w] = u + (h * A54) * S[(R_K4 + j) * W + w]
    _lane_rhs(W, S, cab, nc, R_YS, R_K5)
    # Stage 6, at t + h
    if pulse:
        _lane_forces(W, S, T, FAMP, FDUR, FKIND, PULSE, 1.0)
    for j in range(4):
        for w in range(W):
            h = S[R_H * W + w]
            u = S[(R_Y + j) * W + w] + (h * A61) * S[(R_K1 + j) * W + w]
            u = u + (h * A62) * S[(R_K2 + j) * W + w]
            u = u + (h * A63) * S[(R_K3 + j) * W + w]
            u = u + (h * A64) * S[(R_K4 + j) * W + w]
            S[(R_YS + j) * W + w] = u + (h * A65) * S[(R_K5 + j) * W + w]
    _lane_rhs(W, S, cab, nc, R_YS, R_K6)
    # y_new and the FSAL stage (same applied force, t + h)
    for j in range(4):
        for w in range(W):
            h = S[R_H * W + w]
            u = S[(R_Y + j) * W + w] + (h * B1) * S[(R_K1 + j) * W + w]
            u = u + (h * B3) * S[(R_K3 + j) * W + w]
            u = u + (h * B4) * S[(R_K4 + j) * W + w]
            u = u + (h * B5) * S[(R_K5 + j) * W + w]
            S[(R_YN + j) * W + w] = u + (h * B6) * S[(R_K6 + j) * W + w]
    _lane_rhs(W, S, cab, nc, R_YN, R_K7)
    # Error estimate and its norm
    for j in range(4):
        for w in range(W):
            h = S[R_H * W + w]
            e = 0.0 + (h * E1) * S[(R_K1 + j) * W + w]
            e = e + (h * E3) * S[(R_K3 + j) * W + w]
            e = e + (h * E4) * S[(R_K4 + j) * W + w]
            e = e + (h * E5) * S[(R_K5 + j) * W + w]
            e = e + (h * E6) * S[(R_K6 + j) * W + w]
            S[(R_ERR + j) * W + w] = e + (h * E7) * S[(R_K7 + j) * W + w]
    for w in range(W):
        rtol = S[R_RTOL * W + w]
        atol = S[R_ATOL * W + w]
        acc = 0.0
        for j in range(4):
            yo = abs(S[(R_Y + j) * W + w])
            yn = abs(S[(R_YN + j) * W + w])
            r = S[(R_ERR + j) * W + w] / (atol + rtol * max(yo, yn))
            acc += r * r
        S[R_EN * W + w] = np.sqrt(0.25 * acc)


@njit(cache=True, inline="always")
def _state(S, W, r, w):
    """Rows ``r..r+3`` of lane ``w`` as a 4-tuple."""
    return (S[r * W + w], S[(r + 1) * W + w], S[(r + 2) * W + w], S[(r + 3) * W + w])


@njit(cache=True, inline="always")
def _model(i, P, L0, K, B, PT):
    return model_tuple(P[i], L0[i], K[i], B[i], PT[i])


@njit(cache=True, error_model="numpy")
def _run_block(
    W, lo, hi, Y0, P, L0, K, B, PT, T_MAX, RTOL, ATOL, MAX_STEPS, BAND_MODE, BAND, OUT,
):  # fmt: skip
    """Simulations ``lo..hi-1`` of a packed batch on ``len(W)`` lanes; rows of OUT."""
    nc = L0.shape[1]
    cab = N_ROWS * W
    S = np.zeros((N_ROWS + 4 * nc) * W)
    # Benign values for lanes that never receive a simulation.
    for w in range(W):
        S[R_ME * W + w] = 1.0
        S[R_MA * W + w] = 1.0
        S[R_RTOL * W + w] = 1.0
        S[R_ATOL * W + w] = 1.0
        for c in range(nc):
            S[cab + c * W + w] = 1.0
    # Per-lane bookkeeping (the scalar driver's locals).
    idx = np.full(W, -1, dtype=np.int64)  # simulation in the lane, -1 if none
    T = np.zeros(W)
    PULSE = np.zeros(W, dtype=np.bool_)
    FKIND = np.zeros(W, dtype=np.int64)
    FAMP = np.zeros(W)
    FDUR = np.zeros(W)
    F_END = np.zeros(W)
    HIT = np.zeros(W, dtype=np.bool_)
    T_TARGET = np.zeros(W)
    H_NEXT = np.zeros(W)
    N_STEPS = np.zeros(W, dtype=np.int64)
    N_REJ = np.zeros(W, dtype=np.int64)
    NFEV = np.zeros(W, dtype=np.int64)
    REJ_LAST = np.zeros(W, dtype=np.bool_)
    PEAK = np.zeros(W)
    T_PEAK = np.zeros(W)
    BAND_W = np.zeros(W)
    U_BAND = np.zeros(W)
    OUTSIDE = np.zeros(W, dtype=np.bool_)
    T_SETTLE = np.zeros(W)
    E0 = np.zeros(W)
    STATUS = np.full(W, -1, dtype=np.int64)
    fe_dirty = False
    nxt = lo

    while True:
        # -- Before the step: refill empty lanes, step-count and step-size checks.
        n_live = 0
        pulse = False
        for w in range(W):
            while True:
                if idx[w] < 0:
                    if nxt >= hi:
                        break
                    i = nxt
                    nxt += 1
                    idx[w] = i
                    p = P[i]
                    m = _model(i, P, L0, K, B, PT)
                    y = (Y0[i, 0], Y0[i, 1], Y0[i, 2], Y0[i, 3])
                    force_end = p[P_FDUR] if int(p[P_FKIND]) != FORCE_NONE else 0.0
                    pulse_on = force_end > 0.0
                    f = rhs(0.0, y, m, pulse_on)
                    t_target = force_end if pulse_on else T_MAX[i]
                    h = initial_step(0.0, y, f, t_target, m, pulse_on, RTOL[i], ATOL[i])
                    NFEV[w] = 2
                    T[w] = 0.0
                    H_NEXT[w] = h
                    PULSE[w] = pulse_on
                    F_END[w] = force_end
                    FKIND[w] = int(p[P_FKIND])
                    FAMP[w] = p[P_FAMP]
                    FDUR[w] = p[P_FDUR]
                    for j in range(4):
                        S[(R_Y + j) * W + w] = y[j]
                        S[(R_K1 + j) * W + w] = f[j]
                    S[R_ME * W + w] = p[P_ME]
                    S[R_BR * W + w] = p[P_BR]
                    tmd = p[P_TMD] != 0.0
                    S[R_TMD * W + w] = 1.0 if tmd else 0.0
                    S[R_MA * W + w] = p[P_MA] if tmd else 1.0
                    S[R_KA * W + w] = p[P_KA] if tmd else 0.0
                    S[R_BA * W + w] = p[P_BA] if tmd else 0.0
                    S[R_LIN * W + w] = 1.0 if int(p[P_MODEL]) == MODEL_LINEAR else 0.0
                    S[R_KLIN * W + w] = p[P_KLIN]
                    S[R_RTOL * W + w] = RTOL[i]
                    S[R_ATOL * W + w] = ATOL[i]
                    for c in range(nc):
                        S[cab + c * W + w] = L0[i, c]
                        S[cab + (nc + c) * W + w] = K[i, c]
                        S[cab + (2 * nc + c) * W + w] = B[i, c]
                        S[cab + (3 * nc + c) * W + w] = PT[i, c]
                    peak = abs(y[0])
                    PEAK[w] = peak
                    T_PEAK[w] = 0.0
                    band = BAND[i] if BAND_MODE[i] == BAND_ABSOLUTE else BAND[i] * peak
                    BAND_W[w] = band
                    U_BAND[w] = structure_potential(band, m)
                    OUTSIDE[w] = abs(y[0]) > band
                    T_SETTLE[w] = 0.0
                    E0[w] = total_energy(y, m)
                    N_STEPS[w] = 0
                    N_REJ[w] = 0
                    REJ_LAST[w] = False
                    STATUS[w] = -1
                i = idx[w]
                if N_STEPS[w] + N_REJ[w] >= MAX_STEPS[i]:
                    STATUS[w] = 4  # FAILED_MAX_STEPS
                    _finish(w, W, S, i, P, L0, K, B, PT, T, N_STEPS, N_REJ, NFEV, PEAK,
                            T_PEAK, BAND_W, OUTSIDE, T_SETTLE, E0, STATUS, OUT)  # fmt: skip
                    idx[w] = -1
                    continue
                t = T[w]
                t_target = F_END[w] if PULSE[w] else T_MAX[i]
                h = H_NEXT[w]
                hit = False
                if h >= t_target - t:
                    h = t_target - t
                    hit = True
                if h <= 10.0 * _EPS * max(1.0, abs(t)):
                    STATUS[w] = 3  # FAILED_STEP_SIZE
                    _finish(w, W, S, i, P, L0, K, B, PT, T, N_STEPS, N_REJ, NFEV, PEAK,
                            T_PEAK, BAND_W, OUTSIDE, T_SETTLE, E0, STATUS, OUT)  # fmt: skip
                    idx[w] = -1
                    continue
                S[R_H * W + w] = h
                HIT[w] = hit
                T_TARGET[w] = t_target
                break
            if idx[w] >= 0:
                n_live += 1
                if PULSE[w]:
                    pulse = True
            else:
                S[R_H * W + w] = 0.0
                PULSE[w] = False
        if n_live == 0:
            break
        if fe_dirty and not pulse:
            for w in range(W):
                S[R_FE * W + w] = 0.0
        fe_dirty = pulse

        # -- The trial step in all lanes.
        _lane_step(W, S, cab, nc, pulse, T, FAMP, FDUR, FKIND, PULSE)

        # -- After the step, lane by lane: accept or reject, settling, stop.
        for w in range(W):
            i = idx[w]
            if i < 0:
                continue
            NFEV[w] += 6
            h = S[R_H * W + w]
            en = S[R_EN * W + w]
            if not np.isfinite(en):
                H_NEXT[w] = h * MIN_FACTOR
                N_REJ[w] += 1
                REJ_LAST[w] = True
                continue
            if en > 1.0:
                H_NEXT[w] = h * max(MIN_FACTOR, SAFETY * en ** (-1.0 / (ERROR_ORDER + 1)))
                N_REJ[w] += 1
                REJ_LAST[w] = True
                continue

            # Accepted step [t, t_new].
            N_STEPS[w] += 1
            t = T[w]
            hit = HIT[w]
            t_new = T_TARGET[w] if hit else t + h
            y_old0 = S[R_Y * W + w]
            y_new0 = S[R_YN * W + w]
            q0 = dense_row(
                (
                    (S[R_K1 * W + w],),
                    (S[R_K2 * W + w],),
                    (S[R_K3 * W + w],),
                    (S[R_K4 * W + w],),
                    (S[R_K5 * W + w],),
                    (S[R_K6 * W + w],),
                    (S[R_K7 * W + w],),
                ),
                0,
            )
            band = BAND_W[w]
            mx, xm = step_max_abs(y_old0, y_new0, q0, h)
            if mx > PEAK[w]:
                PEAK[w] = mx
                T_PEAK[w] = t + xm * h
                if BAND_MODE[i] != BAND_ABSOLUTE:
                    band = BAND[i] * mx
                    BAND_W[w] = band
                    U_BAND[w] = structure_potential(band, _model(i, P, L0, K, B, PT))
            if mx > band:
                if abs(y_new0) <= band:
                    T_SETTLE[w] = t + reentry(y_old0, q0, h, band, xm) * h
                    OUTSIDE[w] = False
                else:
                    OUTSIDE[w] = True

            for j in range(4):
                S[(R_Y + j) * W + w] = S[(R_YN + j) * W + w]
                S[(R_K1 + j) * W + w] = S[(R_K7 + j) * W + w]
            t = t_new
            T[w] = t
            if hit and PULSE[w]:
                PULSE[w] = False
                m = _model(i, P, L0, K, B, PT)
                y = _state(S, W, R_Y, w)
                f = rhs(t, y, m, False)
                for j in range(4):
                    S[(R_K1 + j) * W + w] = f[j]
                NFEV[w] += 1
                E0[w] = total_energy(y, m)

            if en == 0.0:
                factor = MAX_FACTOR
            else:
                factor = min(MAX_FACTOR, SAFETY * en ** (-1.0 / (ERROR_ORDER + 1)))
            if REJ_LAST[w]:
                factor = min(1.0, factor)
            REJ_LAST[w] = False
            H_NEXT[w] = h * factor

            status = -1
            if not PULSE[w] and not OUTSIDE[w]:
                # stop_early is always on in batches, so "or t >= t_max" is implied.
                if total_energy(_state(S, W, R_Y, w), _model(i, P, L0, K, B, PT)) < U_BAND[w]:
                    status = 0  # SETTLED
            if status < 0 and t >= T_MAX[i]:
                status = 1  # NOT_SETTLED
            if status >= 0:
                STATUS[w] = status
                _finish(w, W, S, i, P, L0, K, B, PT, T, N_STEPS, N_REJ, NFEV, PEAK,
                        T_PEAK, BAND_W, OUTSIDE, T_SETTLE, E0, STATUS, OUT)  # fmt: skip
                idx[w] = -1


@njit(cache=True, inline="always")
def _finish(w, W, S, i, P, L0, K, B, PT, T, N_STEPS, N_REJ, NFEV, PEAK, T_PEAK, BAND_W,
            OUTSIDE, T_SETTLE, E0, STATUS, OUT):  # fmt: skip
    """Write row ``i`` of OUT from lane ``w``, as the end of the scalar driver does."""
    y = _state(S, W, R_Y, w)
    status = STATUS[w]
    for j in range(4):
        if not np.isfinite(y[j]):
            status = 2  # FAILED_NONFINITE
    o = OUT[i]
    o[O_STATUS] = status
    o[O_SETTLING] = T_SETTLE[w] if status == 0 else np.nan
    o[O_PEAK] = PEAK[w]
    o[O_BAND] = BAND_W[w]
    o[O_T_END] = T[w]
    o[O_STEPS] = N_STEPS[w]
    o[O_REJECTED] = N_REJ[w]
    o[O_FEV] = NFEV[w]
    o[O_E0] = E0[w]
    o[O_E_END] = total_energy(y, _model(i, P, L0, K, B, PT))
    o[O_T_PEAK] = T_PEAK[w]
    o[O_LAST_REENTRY] = np.nan if OUTSIDE[w] else T_SETTLE[w]


@njit(cache=True, parallel=True)
def _lanes_batch(
    W, block, Y0, P, L0, K, B, PT, T_MAX, RTOL, ATOL, MAX_STEPS, BAND_MODE, BAND, OUT,
):  # fmt: skip
    n = Y0.shape[0]
    n_blocks = (n + block - 1) // block
    for ib in prange(n_blocks):
        lo = ib * block
        hi = min(n, lo + block)
        _run_block(W, lo, hi, Y0, P, L0, K, B, PT, T_MAX, RTOL, ATOL, MAX_STEPS,
                   BAND_MODE, BAND, OUT)  # fmt: skip


def run_packed_lanes(batch: PackedBatch, lanes: int = 4, block: int | None = None) -> np.ndarray:
    """Run a packed batch with ``lanes`` simulations in lock-step per thread.

    Same results as :func:`cdpr_tmd.engine.run_packed` (same steps, same numbers),
    computed with the stages of ``lanes`` simulations in vector loops.

    Parameters
    ----------
    batch : PackedBatch
        The simulations (:func:`cdpr_tmd.engine.pack`).
    lanes : int
        Simulations advanced together by one thread, one of :data:`LANE_WIDTHS`.
        Each width is a separately compiled kernel (compiled on first use, then
        cached on disk).
    block : int, optional
        Simulations per unit of work handed to a thread (dynamic scheduling, one
        block at a time); the lanes of a block are refilled from that block until
        it is exhausted.  Default ``8 * lanes``.

    Returns
    -------
    ndarray, shape (n, N_OUT)
        One row per simulation, columns ``O_*`` of :mod:`cdpr_tmd.engine`.

    Raises
    ------
    ValueError
        If ``lanes`` is not in :data:`LANE_WIDTHS` or ``block < 1``.
    """
    if lanes not in LANE_WIDTHS:
        raise ValueError(f"lanes must be one of {LANE_WIDTHS}, got {lanes!r}")
    if block is None:
        block = 8 * lanes
    if block < 1:
        raise ValueError(f"block must be >= 1, got {block}")
    out = np.empty((len(batch), N_OUT))
    W = (0,) * lanes
    with numba.parallel_chunksize(1):
        _lanes_batch(
            int(lanes), int(block), batch.y0, batch.params, batch.rest_lengths, batch.stiffness,
            batch.damping, batch.pretension, batch.t_max, batch.rtol, batch.atol,
            batch.max_steps, batch.band_mode, batch.band, out,
        )  # fmt: skip
    return out
