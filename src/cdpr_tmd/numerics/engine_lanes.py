"""Batch engine that advances several simulations per thread in lock-step ("lanes").

:func:`run_packed_lanes` computes what :func:`cdpr_tmd.engine.run_packed` computes,
with another organisation of the work.  Each numba thread keeps ``lanes`` (W)
simulations in flight.  Every iteration makes one trial Dormand-Prince step in every
lane: the stages are computed in loops over the lanes, on a structure of arrays (one
contiguous row of W values per state component, stage and parameter), which LLVM
compiles to SIMD code (4 doubles per AVX2 instruction, so 4 square roots or
divisions at a time).  Then each lane on its own accepts or rejects its step,
updates its step size and its settling tracking (running peak, band, re-entry by
bisection on the dense output, energy stop; ``docs/settling.md``) and stops on the
criteria of :func:`cdpr_tmd.engine._simulate` (settled, ``t_max``, ``max_steps``,
non-finite state, step-size underflow; a pulse ends with a step that lands on its
end, or on t_max if it outlasts it).  A lane whose simulation has finished takes the next one from a queue shared by
all threads (an atomic counter), so the threads stay busy until the batch is done;
once the queue is empty, the last lane is moved into the freed one so that the lane
loops only run over live lanes.

Every lane has its own t, h, state, step-size control, pulse and settling state, and
the floating-point operations of a step are those of the scalar driver in the same
order (strict IEEE arithmetic, as the scalar driver is compiled: the fast-math flags
of :func:`cdpr_tmd.dynamics.cable_force` do not survive numba's ``inline="always"``),
so each simulation takes exactly the same steps and gives bit-identical numbers.
``tests/test_engine_lanes.py`` checks this against :func:`~cdpr_tmd.engine.run_packed`.

Notes on the compiled code (numba 0.6x, LLVM's loop vectoriser; numba turns the SLP
vectoriser off):

* the lane loops run to a run-time count (the number of live lanes), while the row
  stride W is a compile-time constant (``len`` of a tuple of W zeros); with a
  constant count LLVM unrolls the loops fully before it could vectorise them, and
  with a run-time stride it cannot prove that the rows do not overlap.  LLVM picks
  4 doubles per vector (it prefers 256-bit vectors even with AVX-512), so fewer than
  4 live lanes (W = 2, or the last simulations of a batch) run the scalar remainder;
* the state components are written out in each lane loop (no inner loop over them),
  and the parameters and cables live in vectors of their own: otherwise LLVM reports
  "unsafe indirect dependence" and leaves the loop scalar;
* the per-lane vectors are views without a reference count (:func:`_raw`): numba
  increments and decrements the reference count of an array, atomically, each time
  it binds it to a variable (a helper call, an inlined function), which took a third
  of the run time;
* ``error_model="numpy"``: no zero-division checks (branches) in the loops.

Only batches without sampled output (``t_eval``) are handled, as by
:func:`~cdpr_tmd.engine.run_packed`.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

from cdpr_tmd.model.cables import potential_energy
from cdpr_tmd.model.dynamics import (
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
)
from cdpr_tmd.numerics.dopri5 import (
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
from cdpr_tmd.numerics.engine import (
    _PACKED_FIELDS,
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
from cdpr_tmd.numerics.settling import reentry, step_max_abs

#: Lane widths :func:`run_packed_lanes` accepts (each is a separately compiled kernel).
LANE_WIDTHS = (1, 2, 4, 8, 16)

# Every per-lane vector is a sequence of rows of W values: row r, lane w at r * W + w.
# S: state and stages (written by the step).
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
R_H = 40  # trial step
R_EN = 41  # error norm of the trial step
R_FE = 42  # applied force at the stage time
N_S = 43
# PRM: parameters (read-only in the step).
Q_ME = 0  # platform mass
Q_BR = 1  # air damping
Q_MA = 2  # TMD mass (1.0 without a TMD, never used then)
Q_KA = 3
Q_BA = 4
Q_TMD = 5  # 1.0 with a TMD
Q_LIN = 6  # 1.0 for the linear model
Q_KLIN = 7
Q_RTOL = 8
Q_ATOL = 9
N_PRM = 10
# CAB: cable data, row q * n_cables + c for quantity q (rest length, stiffness,
# damping, pretension) and cable c.
# LF: the scalar driver's float locals.
F_T = 0  # time
F_FAMP = 1  # pulse amplitude, duration, end (0 for an impulse)
F_FDUR = 2
F_FEND = 3
F_TTARGET = 4  # end of the current stretch (pulse end or t_max)
F_HNEXT = 5  # next step size
F_PEAK = 6
F_TPEAK = 7
F_BAND = 8
F_UBAND = 9  # cable potential at the band edge
F_TSETTLE = 10  # last re-entry
F_E0 = 11
N_LF = 12
# LI: the scalar driver's integer and boolean locals.
I_SIM = 0  # simulation index, -1 if the lane is empty
I_FKIND = 1
I_STEPS = 2
I_REJ = 3
I_NFEV = 4
I_STATUS = 5
I_PULSE = 6  # 1 while the pulse acts
I_HIT = 7  # 1 if the trial step ends exactly on the stretch end
I_REJLAST = 8
I_OUTSIDE = 9
N_LI = 10

_EPS = 2.220446049250313e-16


# ----------------------------------------------------------------------------- plumbing
@intrinsic
def _data_ptr(typingctx, arr):
    """The data pointer of a contiguous array."""
    if not isinstance(arr, types.Array):
        return None
    sig = types.CPointer(arr.dtype)(arr)

    def codegen(context, builder, signature, args):
        return context.make_array(signature.args[0])(context, builder, args[0]).data

    return sig, codegen


@intrinsic
def _fetch_add(typingctx, arr, i, v):
    """Atomically ``old = arr[i]; arr[i] += v``; returns ``old`` (int64 array)."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.int64):
        return None
    sig = types.int64(arr, types.intp, types.int64)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        idx = context.cast(builder, args[1], signature.args[1], types.intp)
        val = context.cast(builder, args[2], signature.args[2], types.int64)
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [idx])
        return builder.atomic_rmw("add", ptr, val, "seq_cst")

    return sig, codegen


@njit(cache=True)
def _raw(a):
    """A view of the C-contiguous array ``a`` without a memory owner, i.e. without
    reference counting; ``a`` must stay alive while the view is in use."""
    return numba.carray(_data_ptr(a), a.shape)


# ----------------------------------------------------------------------------- the step
@njit(cache=True, inline="always", error_model="numpy")
def _lane_rhs(tag, ctag, nw, S, PRM, CAB, r_in, r_out):
    """f(t, y) in lanes ``0..nw-1``: rows ``r_in..r_in+3`` of S in, ``r_out..`` out.

    The applied force is read from row ``R_FE``.  Per lane, the operations of
    :func:`cdpr_tmd.dynamics.rhs` in the same order; the model and TMD branches are
    selects, so the loop has no branches.
    """
    W = len(tag)
    nc = len(ctag)
    for w in range(nw):
        z1 = S[r_in * W + w]
        v1 = S[(r_in + 1) * W + w]
        z2 = S[(r_in + 2) * W + w]
        v2 = S[(r_in + 3) * W + w]
        # dynamics.cable_force: the sum over cables, in cable order.
        zz = z1 * z1
        fc = 0.0
        for c in range(nc):
            l0 = CAB[c * W + w]
            L = np.sqrt(l0 * l0 + zz)
            inv_l = 1.0 / L
            s = zz / (L + l0)
            k = CAB[(nc + c) * W + w]
            b = CAB[(2 * nc + c) * W + w]
            pt = CAB[(3 * nc + c) * W + w]
            fc += (k * s + pt) * z1 * inv_l + b * zz * inv_l * inv_l * v1
        fl = PRM[Q_KLIN * W + w] * z1
        fs = fl if PRM[Q_LIN * W + w] != 0.0 else fc
        f = fs + PRM[Q_BR * W + w] * v1
        fe = S[R_FE * W + w]
        ft_on = PRM[Q_KA * W + w] * (z1 - z2) + PRM[Q_BA * W + w] * (v1 - v2)
        tmd = PRM[Q_TMD * W + w] != 0.0
        ft = ft_on if tmd else 0.0
        a1 = (fe - f - ft) / PRM[Q_ME * W + w]
        a2 = ft / PRM[Q_MA * W + w]
        S[r_out * W + w] = v1
        S[(r_out + 1) * W + w] = a1
        S[(r_out + 2) * W + w] = v2 if tmd else 0.0
        S[(r_out + 3) * W + w] = a2 if tmd else 0.0


@njit(cache=True, error_model="numpy")
def _lane_forces(tag, nw, S, LF, LI, c):
    """Applied force at ``t + c h`` (row ``R_FE``) in every lane, as
    :func:`cdpr_tmd.dynamics.external_force`: zero in lanes whose pulse is over."""
    W = len(tag)
    for w in range(nw):
        fe = 0.0
        if LI[I_PULSE * W + w] != 0:
            h = S[R_H * W + w]
            t = LF[F_T * W + w]
            ts = t + c * h  # c = 1: t + h exactly, as in dp5_step
            kind = LI[I_FKIND * W + w]
            if kind == FORCE_HALF_SINE:
                fe = LF[F_FAMP * W + w] * np.sin(np.pi * ts / LF[F_FDUR * W + w])
            elif kind == FORCE_RECTANGULAR:
                fe = LF[F_FAMP * W + w]
        S[R_FE * W + w] = fe


# The stage arguments of integrate.dp5_step for state component j of lane w (the
# nested _axpy calls of the scalar stepper, in the same order).
@njit(cache=True, inline="always", error_model="numpy")
def _stage2(S, W, w, h, j):
    S[(R_YS + j) * W + w] = S[(R_Y + j) * W + w] + (h * A21) * S[(R_K1 + j) * W + w]


@njit(cache=True, inline="always", error_model="numpy")
def _stage3(S, W, w, h, j):
    u = S[(R_Y + j) * W + w] + (h * A31) * S[(R_K1 + j) * W + w]
    S[(R_YS + j) * W + w] = u + (h * A32) * S[(R_K2 + j) * W + w]


@njit(cache=True, inline="always", error_model="numpy")
def _stage4(S, W, w, h, j):
    u = S[(R_Y + j) * W + w] + (h * A41) * S[(R_K1 + j) * W + w]
    u = u + (h * A42) * S[(R_K2 + j) * W + w]
    S[(R_YS + j) * W + w] = u + (h * A43) * S[(R_K3 + j) * W + w]


@njit(cache=True, inline="always", error_model="numpy")
def _stage5(S, W, w, h, j):
    u = S[(R_Y + j) * W + w] + (h * A51) * S[(R_K1 + j) * W + w]
    u = u + (h * A52) * S[(R_K2 + j) * W + w]
    u = u + (h * A53) * S[(R_K3 + j) * W + w]
    S[(R_YS + j) * W + w] = u + (h * A54) * S[(R_K4 + j) * W + w]


@njit(cache=True, inline="always", error_model="numpy")
def _stage6(S, W, w, h, j):
    u = S[(R_Y + j) * W + w] + (h * A61) * S[(R_K1 + j) * W + w]
    u = u + (h * A62) * S[(R_K2 + j) * W + w]
    u = u + (h * A63) * S[(R_K3 + j) * W + w]
    u = u + (h * A64) * S[(R_K4 + j) * W + w]
    S[(R_YS + j) * W + w] = u + (h * A65) * S[(R_K5 + j) * W + w]


@njit(cache=True, inline="always", error_model="numpy")
def _stage_new(S, W, w, h, j):
    u = S[(R_Y + j) * W + w] + (h * B1) * S[(R_K1 + j) * W + w]
    u = u + (h * B3) * S[(R_K3 + j) * W + w]
    u = u + (h * B4) * S[(R_K4 + j) * W + w]
    u = u + (h * B5) * S[(R_K5 + j) * W + w]
    S[(R_YN + j) * W + w] = u + (h * B6) * S[(R_K6 + j) * W + w]


@njit(cache=True, inline="always", error_model="numpy")
def _scaled_err(S, W, w, h, j, rtol, atol):
    """Component j of the error estimate over its scale (integrate.error_norm)."""
    e = 0.0 + (h * E1) * S[(R_K1 + j) * W + w]
    e = e + (h * E3) * S[(R_K3 + j) * W + w]
    e = e + (h * E4) * S[(R_K4 + j) * W + w]
    e = e + (h * E5) * S[(R_K5 + j) * W + w]
    e = e + (h * E6) * S[(R_K6 + j) * W + w]
    e = e + (h * E7) * S[(R_K7 + j) * W + w]
    yo = abs(S[(R_Y + j) * W + w])
    yn = abs(S[(R_YN + j) * W + w])
    return e / (atol + rtol * max(yo, yn))


@njit(cache=True, error_model="numpy")
def _lane_step(tag, ctag, nw, S, PRM, CAB, LF, LI, pulse):
    """One trial Dormand-Prince step in lanes ``0..nw-1``
    (:func:`cdpr_tmd.integrate.dp5_step` and :func:`~cdpr_tmd.integrate.error_norm`
    lane-wise): fills the stages ``R_K2..R_K7``, ``R_YN`` and the error norm ``R_EN``.
    ``pulse`` is True if a pulse acts in some lane (the applied force is then
    recomputed for each stage)."""
    W = len(tag)
    if pulse:
        _lane_forces(tag, nw, S, LF, LI, C2)
    for w in range(nw):
        h = S[R_H * W + w]
        _stage2(S, W, w, h, 0)
        _stage2(S, W, w, h, 1)
        _stage2(S, W, w, h, 2)
        _stage2(S, W, w, h, 3)
    _lane_rhs(tag, ctag, nw, S, PRM, CAB, R_YS, R_K2)
    if pulse:
        _lane_forces(tag, nw, S, LF, LI, C3)
    for w in range(nw):
        h = S[R_H * W + w]
        _stage3(S, W, w, h, 0)
        _stage3(S, W, w, h, 1)
        _stage3(S, W, w, h, 2)
        _stage3(S, W, w, h, 3)
    _lane_rhs(tag, ctag, nw, S, PRM, CAB, R_YS, R_K3)
    if pulse:
        _lane_forces(tag, nw, S, LF, LI, C4)
    for w in range(nw):
        h = S[R_H * W + w]
        _stage4(S, W, w, h, 0)
        _stage4(S, W, w, h, 1)
        _stage4(S, W, w, h, 2)
        _stage4(S, W, w, h, 3)
    _lane_rhs(tag, ctag, nw, S, PRM, CAB, R_YS, R_K4)
    if pulse:
        _lane_forces(tag, nw, S, LF, LI, C5)
    for w in range(nw):
        h = S[R_H * W + w]
        _stage5(S, W, w, h, 0)
        _stage5(S, W, w, h, 1)
        _stage5(S, W, w, h, 2)
        _stage5(S, W, w, h, 3)
    _lane_rhs(tag, ctag, nw, S, PRM, CAB, R_YS, R_K5)
    if pulse:  # stage 6 and the FSAL stage are at t + h
        _lane_forces(tag, nw, S, LF, LI, 1.0)
    for w in range(nw):
        h = S[R_H * W + w]
        _stage6(S, W, w, h, 0)
        _stage6(S, W, w, h, 1)
        _stage6(S, W, w, h, 2)
        _stage6(S, W, w, h, 3)
    _lane_rhs(tag, ctag, nw, S, PRM, CAB, R_YS, R_K6)
    for w in range(nw):
        h = S[R_H * W + w]
        _stage_new(S, W, w, h, 0)
        _stage_new(S, W, w, h, 1)
        _stage_new(S, W, w, h, 2)
        _stage_new(S, W, w, h, 3)
    _lane_rhs(tag, ctag, nw, S, PRM, CAB, R_YN, R_K7)
    for w in range(nw):
        h = S[R_H * W + w]
        rtol = PRM[Q_RTOL * W + w]
        atol = PRM[Q_ATOL * W + w]
        r0 = _scaled_err(S, W, w, h, 0, rtol, atol)
        r1 = _scaled_err(S, W, w, h, 1, rtol, atol)
        r2 = _scaled_err(S, W, w, h, 2, rtol, atol)
        r3 = _scaled_err(S, W, w, h, 3, rtol, atol)
        acc = 0.0
        acc += r0 * r0
        acc += r1 * r1
        acc += r2 * r2
        acc += r3 * r3
        S[R_EN * W + w] = np.sqrt(0.25 * acc)


# ----------------------------------------------------------------------------- per lane
@njit(cache=True, inline="always", error_model="numpy")
def _state(S, W, r, w):
    """Rows ``r..r+3`` of lane ``w`` as a 4-tuple."""
    return (S[r * W + w], S[(r + 1) * W + w], S[(r + 2) * W + w], S[(r + 3) * W + w])


@njit(cache=True, error_model="numpy")
def _lane_potential(PRM, CAB, W, nc, w, z):
    """:func:`cdpr_tmd.dynamics.structure_potential` of lane ``w`` at ``z`` (from the
    lane rows: a model tuple would take array views, with their reference counts)."""
    if PRM[Q_LIN * W + w] != 0.0:
        return 0.5 * PRM[Q_KLIN * W + w] * z * z
    e = 0.0
    for c in range(nc):
        e += potential_energy(z, CAB[c * W + w], CAB[(nc + c) * W + w], CAB[(3 * nc + c) * W + w])
    return e


@njit(cache=True, error_model="numpy")
def _lane_energy(S, PRM, CAB, W, nc, w):
    """:func:`cdpr_tmd.dynamics.total_energy` of the state of lane ``w``."""
    y0 = S[R_Y * W + w]
    y1 = S[(R_Y + 1) * W + w]
    e = 0.5 * PRM[Q_ME * W + w] * y1 * y1 + _lane_potential(PRM, CAB, W, nc, w, y0)
    if PRM[Q_TMD * W + w] != 0.0:
        y2 = S[(R_Y + 2) * W + w]
        y3 = S[(R_Y + 3) * W + w]
        d = y0 - y2
        e += 0.5 * PRM[Q_MA * W + w] * y3 * y3 + 0.5 * PRM[Q_KA * W + w] * d * d
    return e


@njit(cache=True, error_model="numpy")
def _load(w, i, W, nc, S, PRM, CAB, LF, LI, Y0, P, L0, K, B, PT, T_MAX, RTOL, ATOL,
          BAND_MODE, BAND):  # fmt: skip
    """Start simulation ``i`` in lane ``w``: the set-up of the scalar driver."""
    p = P[i]
    m = model_tuple(p, L0[i], K[i], B[i], PT[i])
    y = (Y0[i, 0], Y0[i, 1], Y0[i, 2], Y0[i, 3])
    kind = int(p[P_FKIND])
    force_end = p[P_FDUR] if kind != FORCE_NONE else 0.0
    pulse_on = force_end > 0.0
    f = rhs(0.0, y, m, pulse_on)
    t_target = min(force_end, T_MAX[i]) if pulse_on else T_MAX[i]
    h = initial_step(0.0, y, f, t_target, m, pulse_on, RTOL[i], ATOL[i])
    for j in range(4):
        S[(R_Y + j) * W + w] = y[j]
        S[(R_K1 + j) * W + w] = f[j]
    tmd = p[P_TMD] != 0.0
    PRM[Q_ME * W + w] = p[P_ME]
    PRM[Q_BR * W + w] = p[P_BR]
    PRM[Q_TMD * W + w] = 1.0 if tmd else 0.0
    PRM[Q_MA * W + w] = p[P_MA] if tmd else 1.0
    PRM[Q_KA * W + w] = p[P_KA] if tmd else 0.0
    PRM[Q_BA * W + w] = p[P_BA] if tmd else 0.0
    PRM[Q_LIN * W + w] = 1.0 if int(p[P_MODEL]) == MODEL_LINEAR else 0.0
    PRM[Q_KLIN * W + w] = p[P_KLIN]
    PRM[Q_RTOL * W + w] = RTOL[i]
    PRM[Q_ATOL * W + w] = ATOL[i]
    for c in range(nc):
        CAB[c * W + w] = L0[i, c]
        CAB[(nc + c) * W + w] = K[i, c]
        CAB[(2 * nc + c) * W + w] = B[i, c]
        CAB[(3 * nc + c) * W + w] = PT[i, c]
    peak = abs(y[0])
    band = BAND[i] if BAND_MODE[i] == BAND_ABSOLUTE else BAND[i] * peak
    LF[F_T * W + w] = 0.0
    LF[F_FAMP * W + w] = p[P_FAMP]
    LF[F_FDUR * W + w] = p[P_FDUR]
    LF[F_FEND * W + w] = force_end
    LF[F_TTARGET * W + w] = t_target
    LF[F_HNEXT * W + w] = h
    LF[F_PEAK * W + w] = peak
    LF[F_TPEAK * W + w] = 0.0
    LF[F_BAND * W + w] = band
    LF[F_UBAND * W + w] = structure_potential(band, m)
    LF[F_TSETTLE * W + w] = 0.0
    LF[F_E0 * W + w] = _lane_energy(S, PRM, CAB, W, nc, w)
    LI[I_SIM * W + w] = i
    LI[I_FKIND * W + w] = kind
    LI[I_STEPS * W + w] = 0
    LI[I_REJ * W + w] = 0
    LI[I_NFEV * W + w] = 2
    LI[I_STATUS * W + w] = -1
    LI[I_PULSE * W + w] = 1 if pulse_on else 0
    LI[I_HIT * W + w] = 0
    LI[I_REJLAST * W + w] = 0
    LI[I_OUTSIDE * W + w] = 1 if abs(y[0]) > band else 0


@njit(cache=True, error_model="numpy")
def _finish(w, W, nc, S, PRM, CAB, LF, LI, OUT):
    """Write the result row of the simulation in lane ``w`` (the end of the scalar
    driver) and mark the lane empty."""
    i = LI[I_SIM * W + w]
    status = LI[I_STATUS * W + w]
    for j in range(4):
        if not np.isfinite(S[(R_Y + j) * W + w]):
            status = 2  # FAILED_NONFINITE
    t_settle = LF[F_TSETTLE * W + w]
    OUT[i, O_STATUS] = status
    OUT[i, O_SETTLING] = t_settle if status == 0 else np.nan
    OUT[i, O_PEAK] = LF[F_PEAK * W + w]
    OUT[i, O_BAND] = LF[F_BAND * W + w]
    OUT[i, O_T_END] = LF[F_T * W + w]
    OUT[i, O_STEPS] = LI[I_STEPS * W + w]
    OUT[i, O_REJECTED] = LI[I_REJ * W + w]
    OUT[i, O_FEV] = LI[I_NFEV * W + w]
    OUT[i, O_E0] = LF[F_E0 * W + w]
    OUT[i, O_E_END] = _lane_energy(S, PRM, CAB, W, nc, w)
    OUT[i, O_T_PEAK] = LF[F_TPEAK * W + w]
    OUT[i, O_LAST_REENTRY] = np.nan if LI[I_OUTSIDE * W + w] != 0 else t_settle
    LI[I_SIM * W + w] = -1


@njit(cache=True, error_model="numpy")
def _move(src, dst, W, nc, S, PRM, CAB, LF, LI):
    """Move the simulation in lane ``src`` to lane ``dst`` (state, parameters, locals)."""
    for j in range(4):
        S[(R_Y + j) * W + dst] = S[(R_Y + j) * W + src]
        S[(R_K1 + j) * W + dst] = S[(R_K1 + j) * W + src]
    for r in range(N_PRM):
        PRM[r * W + dst] = PRM[r * W + src]
    for r in range(4 * nc):
        CAB[r * W + dst] = CAB[r * W + src]
    for r in range(N_LF):
        LF[r * W + dst] = LF[r * W + src]
    for r in range(N_LI):
        LI[r * W + dst] = LI[r * W + src]


@njit(cache=True, inline="always", error_model="numpy")
def _accept(w, W, nc, S, PRM, CAB, LF, LI, P, L0, K, B, PT, T_MAX, BAND_MODE, BAND):
    """Lane ``w`` after its trial step: reject it, or accept it and update the settling
    tracking (the scalar driver's loop body after the step).  Returns the status when
    the simulation stops here (0 settled, 1 not settled by t_max), else -1."""
    i = LI[I_SIM * W + w]
    LI[I_NFEV * W + w] += 6
    h = S[R_H * W + w]
    en = S[R_EN * W + w]
    if not np.isfinite(en):
        # A blow-up inside the step: retry much smaller; fails by step underflow.
        LF[F_HNEXT * W + w] = h * MIN_FACTOR
        LI[I_REJ * W + w] += 1
        LI[I_REJLAST * W + w] = 1
        return -1
    if en > 1.0:
        LF[F_HNEXT * W + w] = h * max(MIN_FACTOR, SAFETY * en ** (-1.0 / (ERROR_ORDER + 1)))
        LI[I_REJ * W + w] += 1
        LI[I_REJLAST * W + w] = 1
        return -1

    # Accepted step [t, t_new].
    LI[I_STEPS * W + w] += 1
    t = LF[F_T * W + w]
    hit = LI[I_HIT * W + w] != 0
    t_new = LF[F_TTARGET * W + w] if hit else t + h
    y_old0 = S[R_Y * W + w]
    y_new0 = S[R_YN * W + w]
    stages0 = (
        (S[R_K1 * W + w],), (S[R_K2 * W + w],), (S[R_K3 * W + w],), (S[R_K4 * W + w],),
        (S[R_K5 * W + w],), (S[R_K6 * W + w],), (S[R_K7 * W + w],),
    )  # fmt: skip
    q0 = dense_row(stages0, 0)
    band = LF[F_BAND * W + w]
    mx, xm = step_max_abs(y_old0, y_new0, q0, h)
    if mx > LF[F_PEAK * W + w]:
        LF[F_PEAK * W + w] = mx
        LF[F_TPEAK * W + w] = t + xm * h
        if BAND_MODE[i] != BAND_ABSOLUTE:
            band = BAND[i] * mx
            LF[F_BAND * W + w] = band
            LF[F_UBAND * W + w] = _lane_potential(PRM, CAB, W, nc, w, band)
    if mx > band:
        if abs(y_new0) <= band:
            LF[F_TSETTLE * W + w] = t + reentry(y_old0, q0, h, band, xm) * h
            LI[I_OUTSIDE * W + w] = 0
        else:
            LI[I_OUTSIDE * W + w] = 1

    for j in range(4):
        S[(R_Y + j) * W + w] = S[(R_YN + j) * W + w]
        S[(R_K1 + j) * W + w] = S[(R_K7 + j) * W + w]
    t = t_new
    LF[F_T * W + w] = t
    if hit and LI[I_PULSE * W + w] != 0 and t >= LF[F_FEND * W + w]:
        LI[I_PULSE * W + w] = 0
        f = rhs(t, _state(S, W, R_Y, w), model_tuple(P[i], L0[i], K[i], B[i], PT[i]), False)
        for j in range(4):
            S[(R_K1 + j) * W + w] = f[j]
        LI[I_NFEV * W + w] += 1
        LF[F_E0 * W + w] = _lane_energy(S, PRM, CAB, W, nc, w)

    if en == 0.0:
        factor = MAX_FACTOR
    else:
        factor = min(MAX_FACTOR, SAFETY * en ** (-1.0 / (ERROR_ORDER + 1)))
    if LI[I_REJLAST * W + w] != 0:
        factor = min(1.0, factor)
    LI[I_REJLAST * W + w] = 0
    LF[F_HNEXT * W + w] = h * factor

    # Batches always stop early, so the scalar driver's "or t >= t_max" is implied.
    if LI[I_PULSE * W + w] == 0 and LI[I_OUTSIDE * W + w] == 0:
        if _lane_energy(S, PRM, CAB, W, nc, w) < LF[F_UBAND * W + w]:
            return 0  # SETTLED
    if t >= T_MAX[i]:
        return 1  # NOT_SETTLED
    return -1


@njit(cache=True, inline="always", error_model="numpy")
def _prepare(w, W, S, LF, LI, T_MAX, MAX_STEPS):
    """The checks before the trial step of lane ``w`` and its size (clipped to the end
    of the pulse or to t_max).  Returns -1, or the failure status (3 step-size
    underflow, 4 max_steps reached)."""
    i = LI[I_SIM * W + w]
    if LI[I_STEPS * W + w] + LI[I_REJ * W + w] >= MAX_STEPS[i]:
        return 4  # FAILED_MAX_STEPS
    t = LF[F_T * W + w]
    t_target = min(LF[F_FEND * W + w], T_MAX[i]) if LI[I_PULSE * W + w] != 0 else T_MAX[i]
    h = LF[F_HNEXT * W + w]
    hit = False
    if h >= t_target - t:
        h = t_target - t
        hit = True
    if h <= 10.0 * _EPS * max(1.0, abs(t)):
        return 3  # FAILED_STEP_SIZE
    S[R_H * W + w] = h
    LI[I_HIT * W + w] = 1 if hit else 0
    LF[F_TTARGET * W + w] = t_target
    return -1


# ----------------------------------------------------------------------------- driver
@njit(cache=True, error_model="numpy")
def _run_worker(
    tag, ctag, queue, S_mem, PRM_mem, CAB_mem, LF_mem, LI_mem,
    Y0_mem, P_mem, L0_mem, K_mem, B_mem, PT_mem, T_MAX_mem, RTOL_mem, ATOL_mem,
    MAX_STEPS_mem, BAND_MODE_mem, BAND_mem, OUT_mem,
):  # fmt: skip
    """Run simulations taken from ``queue[0]`` (shared counter) on ``len(tag)`` lanes
    until the batch is exhausted; write their rows of OUT."""
    W = len(tag)
    nc = len(ctag)
    n = Y0_mem.shape[0]
    S = _raw(S_mem)
    PRM = _raw(PRM_mem)
    CAB = _raw(CAB_mem)
    LF = _raw(LF_mem)
    LI = _raw(LI_mem)
    Y0 = _raw(Y0_mem)
    P = _raw(P_mem)
    L0 = _raw(L0_mem)
    K = _raw(K_mem)
    B = _raw(B_mem)
    PT = _raw(PT_mem)
    T_MAX = _raw(T_MAX_mem)
    RTOL = _raw(RTOL_mem)
    ATOL = _raw(ATOL_mem)
    MAX_STEPS = _raw(MAX_STEPS_mem)
    BAND_MODE = _raw(BAND_MODE_mem)
    BAND = _raw(BAND_mem)
    OUT = _raw(OUT_mem)
    S[:] = 0.0
    LF[:] = 0.0
    LI[:] = 0
    # Benign values in lanes that are computed but unused.
    PRM[:] = 1.0
    CAB[:] = 1.0
    for w in range(W):
        PRM[Q_TMD * W + w] = 0.0
        PRM[Q_LIN * W + w] = 0.0
        LI[I_SIM * W + w] = -1
    nw = W  # lanes 0..nw-1 are in use
    fe_dirty = False
    while True:
        # -- Before the step: refill empty lanes (or compact), checks, step sizes.
        pulse = False
        w = 0
        while w < nw:
            if LI[I_SIM * W + w] < 0:
                i = _fetch_add(queue, 0, 1)
                if i >= n:  # queue exhausted: move the last lane here
                    nw -= 1
                    if w < nw:
                        _move(nw, w, W, nc, S, PRM, CAB, LF, LI)
                    continue
                _load(w, i, W, nc, S, PRM, CAB, LF, LI, Y0, P, L0, K, B, PT, T_MAX, RTOL,
                      ATOL, BAND_MODE, BAND)  # fmt: skip
            status = _prepare(w, W, S, LF, LI, T_MAX, MAX_STEPS)
            if status >= 0:
                LI[I_STATUS * W + w] = status
                _finish(w, W, nc, S, PRM, CAB, LF, LI, OUT)
                continue  # refill this lane
            if LI[I_PULSE * W + w] != 0:
                pulse = True
            w += 1
        if nw == 0:
            break
        if fe_dirty and not pulse:
            for w in range(nw):
                S[R_FE * W + w] = 0.0
        fe_dirty = pulse

        # -- The trial step in all lanes at once.
        _lane_step(tag, ctag, nw, S, PRM, CAB, LF, LI, pulse)

        # -- After the step, lane by lane.
        for w in range(nw):
            status = _accept(w, W, nc, S, PRM, CAB, LF, LI, P, L0, K, B, PT, T_MAX,
                             BAND_MODE, BAND)  # fmt: skip
            if status >= 0:
                LI[I_STATUS * W + w] = status
                _finish(w, W, nc, S, PRM, CAB, LF, LI, OUT)


@njit(cache=True, parallel=True)
def _lanes_batch(
    tag, ctag, n_workers, Y0, P, L0, K, B, PT, T_MAX, RTOL, ATOL, MAX_STEPS, BAND_MODE, BAND,
    OUT,
):  # fmt: skip
    W = len(tag)
    nc = len(ctag)
    queue = np.zeros(1, dtype=np.int64)
    for _ in prange(n_workers):
        S = np.empty(N_S * W)
        PRM = np.empty(N_PRM * W)
        CAB = np.empty(4 * nc * W)
        LF = np.empty(N_LF * W)
        LI = np.empty(N_LI * W, dtype=np.int64)
        _run_worker(tag, ctag, queue, S, PRM, CAB, LF, LI, Y0, P, L0, K, B, PT, T_MAX, RTOL,
                    ATOL, MAX_STEPS, BAND_MODE, BAND, OUT)  # fmt: skip


def run_packed_lanes(batch: PackedBatch, lanes: int = 4) -> np.ndarray:
    """Run a packed batch with ``lanes`` simulations in lock-step on each thread.

    Same results as :func:`cdpr_tmd.engine.run_packed`, bit for bit (same steps, same
    arithmetic), with the stages of ``lanes`` simulations computed in SIMD loops.

    Parameters
    ----------
    batch : PackedBatch
        The simulations (:func:`cdpr_tmd.engine.pack`).
    lanes : int
        Simulations advanced together by one thread, one of :data:`LANE_WIDTHS`.  Each
        width (and each number of cables) is a kernel of its own, compiled on first use
        (about 20 s) and then cached on disk.  4 suits AVX2 (4 doubles per register).

    Returns
    -------
    ndarray, shape (n, N_OUT)
        One row per simulation, columns ``O_*`` of :mod:`cdpr_tmd.engine`.

    Raises
    ------
    ValueError
        If ``lanes`` is not in :data:`LANE_WIDTHS`.

    Notes
    -----
    The simulations are handed out one at a time from a counter shared by the threads
    (one worker per numba thread, ``numba.parallel_chunksize(1)``), so a long
    simulation does not hold up a block of short ones.
    """
    if lanes not in LANE_WIDTHS:
        raise ValueError(f"lanes must be one of {LANE_WIDTHS}, got {lanes!r}")
    n = len(batch)
    out = np.empty((n, N_OUT))
    if n == 0:
        return out
    n_workers = max(1, min(numba.get_num_threads(), -(-n // lanes)))
    # The kernel reads the arrays through raw C-order views.
    arrays = [np.ascontiguousarray(getattr(batch, f)) for f in _PACKED_FIELDS]
    with numba.parallel_chunksize(1):
        _lanes_batch((0,) * lanes, (0,) * arrays[2].shape[1], n_workers, *arrays, out)
    return out
