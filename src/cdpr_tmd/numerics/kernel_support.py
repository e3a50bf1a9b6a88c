"""Model-independent pieces the generated kernels use: the atomic work counter, the
applied force, the frame's motion (``[base]``), and re-exports of the tableau and the settling helpers."""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir as llvm_ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from cdpr_tmd.model.systems.arith import fma  # noqa: F401 - the generated kernels import it here
from cdpr_tmd.numerics.dopri5 import MAX_FACTOR, MIN_FACTOR, SAFETY
from cdpr_tmd.numerics.status import (
    FORCE_HALF_SINE,
    FORCE_HARMONIC,
    FORCE_RECTANGULAR,
    FORCE_SWEEP_LINEAR,
    FORCE_SWEEP_LOG,
    FORCE_TABLE,
    Status,
)

EPS = 2.220446049250313e-16

_KERNEL_FUNCTIONS: dict = {}


def kernel_function(dispatcher):
    """The compiled function ``dispatcher`` (a model's right-hand side, energy or
    table-entry force, usually declared ``njit(inline="always")``; or one of the small
    numerics here the kernels call at many sites, ``prepare``, ``lane_mask``,
    ``masked``, ``step_factors``, and the settling helpers) as the generated kernels
    call it: a dispatcher of the same Python function, with the kernels' error model,
    that numba compiles once per process and signature and LLVM inlines into each caller
    (``forceinline``: LLVM's ``alwaysinline``), instead of numba inlining its IR at
    every call site.  One per Python function (models sharing a function, such as the
    cable force of the nonlinear family, share it).

    Decision (``docs/numerics.md``, "Compile time"): inlined at numba's IR level, a
    model's functions were typed and lowered again at each of their call sites (the
    trial step of a pose variant has 24 cable forces and 6 right-hand sides); compiled
    once and inlined by LLVM, the machine code does the same arithmetic (the lane loop
    still vectorised; results bit-identical) and a variant compiles in less
    time (the rigid body's trial step 20.7 to 7.3 CPU s, its pose variant 43 to 30).
    A function compiled on its own is optimised on its own first: a chain of
    comparisons in it may become a table look-up, a gather once inlined into the lane
    loop (:func:`_two_pow_tenth`; ``tests/unit/test_vector_lanes.py``).
    The dispatcher is not cached on disk: a cached kernel carries its callees' code, so
    a warm process never compiles it, and with no on-disk index of its own, two
    processes compiling it at once for different signatures cannot mix up each other's
    cache files (:func:`cdpr_tmd.numerics.codegen.ensure_compiled`)."""
    fn = dispatcher.py_func
    found = _KERNEL_FUNCTIONS.get(fn)
    if found is None:
        # The kernels' error model (a division by zero gives inf or NaN, no exception),
        # which the function's code also had when numba inlined it into a kernel.
        found = _KERNEL_FUNCTIONS.setdefault(fn, njit(forceinline=True, error_model="numpy")(fn))
    return found


@intrinsic
def fetch_add(typingctx, arr, i, v):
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


@njit(cache=True, error_model="numpy")
def applied_force(t, kind, amp, dur, on, p0, p1, p2, FT, FV, row, n, cur):
    """The applied force f(t) (N) and the table cursor; zero once the load has ended
    (``on`` False).

    ``p0, p1, p2`` are the kind's parameters (``FORCE_*`` in
    :mod:`cdpr_tmd.numerics.status`; ``docs/loads.md``).  A table (``FORCE_TABLE``) is
    row ``row`` of the times ``FT`` and forces ``FV``, ``n`` entries; ``cur`` is where
    the last look-up ended (the interval ``[FT[cur], FT[cur + 1]]``): the search walks
    from there, so that a step costs a few comparisons, and finds the same interval
    from any start (so the same force, whatever the lanes).  Returns ``(f, cur)``.
    """
    if not on:
        return 0.0, cur
    if kind == FORCE_HALF_SINE:
        return amp * np.sin(np.pi * t / dur), cur
    if kind == FORCE_RECTANGULAR:
        return amp, cur
    if kind == FORCE_HARMONIC:
        return amp * np.sin(p0 * t + p1), cur
    if kind == FORCE_SWEEP_LINEAR:
        return amp * np.sin(t * (p0 + p2 * t) + p1), cur
    if kind == FORCE_SWEEP_LOG:
        return amp * np.sin(p0 * np.expm1(p2 * t) + p1), cur
    if kind == FORCE_TABLE:
        if t < FT[row, 0]:
            return 0.0, cur
        c = table_interval(t, FT, row, n, cur)
        t0 = FT[row, c]
        v0 = FV[row, c]
        x = (t - t0) / (FT[row, c + 1] - t0)
        return v0 + (FV[row, c + 1] - v0) * min(x, 1.0), c
    return 0.0, cur


@njit(cache=True, inline="always", error_model="numpy")
def table_interval(t, FT, row, n, cur):
    """The interval ``c`` of row ``row`` of the table times ``FT`` (``n`` entries) that
    holds ``t``: ``FT[row, c] <= t < FT[row, c + 1]`` (clamped to ``0..n-2``), walking
    from ``cur``, the last look-up's (a step moves a few entries; the interval found
    does not depend on the start)."""
    c = min(max(cur, 0), n - 2)
    while c < n - 2 and FT[row, c + 1] <= t:
        c += 1
    while c > 0 and FT[row, c] > t:
        c -= 1
    return c


@njit(cache=True, error_model="numpy")
def base_motion(t, kind, amp, on, p0, p1, FT, FV, row, n, cur):
    """The frame's displacement z_b(t) (m), its velocity dz_b/dt (m/s) and the table
    cursor; zero while the frame is still (``on`` False).

    ``kind`` is ``FORCE_NONE``, ``FORCE_HARMONIC`` (``amp sin(p0 t + p1)``, velocity
    ``amp p0 cos(p0 t + p1)``) or ``FORCE_TABLE`` (row ``row`` of ``FT`` / ``FV``, as
    :func:`applied_force`: linear interpolation, the velocity the interval's slope).
    Returns ``(z_b, v_b, cur)``.
    """
    if not on:
        return 0.0, 0.0, cur
    if kind == FORCE_HARMONIC:
        a = p0 * t + p1
        return amp * np.sin(a), amp * p0 * np.cos(a), cur
    if kind == FORCE_TABLE:
        if t < FT[row, 0]:
            return 0.0, 0.0, cur
        c = table_interval(t, FT, row, n, cur)
        t0 = FT[row, c]
        v0 = FV[row, c]
        dt = FT[row, c + 1] - t0
        dv = FV[row, c + 1] - v0
        x = (t - t0) / dt
        return v0 + dv * min(x, 1.0), dv / dt, c
    return 0.0, 0.0, cur


@njit(cache=True, inline="always", error_model="numpy")
def prepare(t, h, n_steps, n_rej, max_steps, on, fend, t_max, hmax):
    """Clip the next trial step to the largest step ``hmax`` the load allows while it
    acts (``on``; inf for the impulse and pulses; after a load's end the step is the
    error control's alone) and to the end of the stretch (load end or t_max), and
    check the step budget and size.  Returns ``(h, hit, status)``; ``status`` is -1
    (running) or a failure code.  A NaN step size fails at once."""
    if n_steps + n_rej >= max_steps:
        return h, False, Status.FAILED_MAX_STEPS.value
    if on and h > hmax:  # (a NaN step stays NaN)
        h = hmax
    t_target = min(fend, t_max) if on else t_max
    hit = False
    if h >= t_target - t:
        h = t_target - t
        hit = True
    if not (h > 10.0 * EPS * max(1.0, abs(t))):
        return h, hit, Status.FAILED_STEP_SIZE.value
    return h, hit, Status.RUNNING.value


@intrinsic
def _data_ptr(typingctx, arr):
    """The data pointer of a contiguous array."""
    if not isinstance(arr, types.Array):
        return None
    sig = types.CPointer(arr.dtype)(arr)

    def codegen(context, builder, signature, args):
        return context.make_array(signature.args[0])(context, builder, args[0]).data

    return sig, codegen


@njit(cache=True)
def keep_alive(a, b, c):
    """Nothing: a last use of ``a``, ``b``, ``c``, so that numba, which frees an array
    after its last use, keeps them allocated until here (the owners of :func:`raw`
    views)."""
    return None


@njit(cache=True, inline="always")
def raw(a):
    """A view of the C-contiguous array ``a`` without a memory owner, so without
    reference counting (numba increments and decrements an array's count, atomically,
    each time an inlined function binds it); ``a`` must outlive the view."""
    return numba.carray(_data_ptr(a), a.shape)


@intrinsic
def _f64_bits(typingctx, x):
    """The IEEE-754 bits of a float64 as an int64 (a register move, no call)."""
    if x != types.float64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], llvm_ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _bits_f64(typingctx, b):
    """The float64 whose IEEE-754 bits are the int64 ``b``."""
    if b != types.int64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], llvm_ir.DoubleType())

    return types.float64(types.int64), codegen


@njit(cache=True, inline="always")
def lane_mask(flag):
    """A lane row's mask for :func:`masked`: the float64 whose bits are all ones if
    ``flag``, else 0.0."""
    return _bits_f64(-np.int64(flag))


@njit(cache=True, inline="always")
def masked(mask, new, old):
    """``new`` where ``mask`` (a :func:`lane_mask` read back from a lane row) is set,
    else ``old``, bit for bit, by integer ``and`` / ``or``: in a loop over the lanes
    this stays vector code.  (A ``select`` of two values loaded from the lane rows is
    folded by LLVM into a load from a selected address, which on AVX2 leaves the loop
    scalar; a mask loaded from memory is not known to be one, so no ``select`` is
    formed.)"""
    m = _f64_bits(mask)
    return _bits_f64((_f64_bits(new) & m) | (_f64_bits(old) & ~m))


# x^(-1/10) for x = m 2^e: m^(-1/10) by a polynomial in (m - 1.5) on [1, 2) (least
# squares, max relative error ~1e-9), 2^(-e/10) = 2^q 2^(-r/10) from a table.
_M = np.linspace(1.0, 2.0, 4001)
_POLY = tuple(
    float(c) for c in np.polynomial.polynomial.polyfit(_M - 1.5, _M**-0.1, 9)
)  # fmt: skip
_P0, _P1, _P2, _P3, _P4, _P5, _P6, _P7, _P8, _P9 = _POLY
_TWO_POW = tuple(2.0 ** (-r / 10.0) for r in range(10))


# The same constants as int64 bit patterns, for the branch-free choice below (written
# out, not a loop over a tuple: a tuple indexed by the loop's counter is a table again).
_B0, _B1, _B2, _B3, _B4, _B5, _B6, _B7, _B8, _B9 = (
    int(np.float64(t).view(np.int64)) for t in _TWO_POW
)  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy")
def _two_pow_tenth(r):
    """``2 ** (-r / 10)`` for the integer ``0 <= r < 10`` (what :func:`inv_tenth_root`
    passes for every float64: its exponent is -1023..1024), bit for bit the constant.

    Chosen by integer masks (``bits & -(r == k)``, or-ed), with no branch and no table:
    a table look-up in the vectorised trial step is a gather, which LLVM emits only for
    CPUs with fast gathers (Intel from Skylake on), and without it leaves the whole lane
    loop scalar (AVX2 Haswell, AMD Zen).  Comparisons written as ``a if c else b`` are
    branches in numba's IR; compiled as a function of its own (``kernel_function``),
    LLVM turned that chain into a switch and then into a table look-up, and the trial
    step was scalar code on Zen 3 (``docs/numerics.md``)."""
    b = (
        (_B0 & -np.int64(r == 0))
        | (_B1 & -np.int64(r == 1))
        | (_B2 & -np.int64(r == 2))
        | (_B3 & -np.int64(r == 3))
        | (_B4 & -np.int64(r == 4))
        | (_B5 & -np.int64(r == 5))
        | (_B6 & -np.int64(r == 6))
        | (_B7 & -np.int64(r == 7))
        | (_B8 & -np.int64(r == 8))
        | (_B9 & -np.int64(r == 9))
    )
    return _bits_f64(b)


@njit(cache=True, inline="always", error_model="numpy")
def inv_tenth_root(x):
    """``x ** -0.1`` for finite ``x >= 1e-300``, without a library call (a call in the
    stepper's straight-line code makes every live register spill); relative error
    below 1e-8 (``tests/unit/test_kernel_support.py``)."""
    b = _f64_bits(x)
    e = ((b >> 52) & 0x7FF) - 1023
    m = _bits_f64((b & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)  # [1, 2)
    u = m - 1.5
    pm = _P0 + u * (
        _P1
        + u
        * (_P2 + u * (_P3 + u * (_P4 + u * (_P5 + u * (_P6 + u * (_P7 + u * (_P8 + u * _P9)))))))
    )
    r = e % 10  # floor modulo: e = 10 q + r, 0 <= r < 10
    q = (e - r) // 10
    return pm * _two_pow_tenth(r) * _bits_f64((1023 - q) << 52)


@njit(cache=True, inline="always", error_model="numpy")
def _accept_from(en2, s):
    """:func:`accept_factor` given ``s = SAFETY * inv_tenth_root(en2)``."""
    if en2 <= 3.0e-11:  # 0.9 * en2^-0.1 >= 10 there
        return MAX_FACTOR
    return min(MAX_FACTOR, s)


@njit(cache=True, inline="always", error_model="numpy")
def _reject_from(en2, s):
    """:func:`reject_factor` given ``s = SAFETY * inv_tenth_root(en2)``."""
    if en2 > 1.0 and en2 < 1.0e7:  # 0.9 * en2^-0.1 < 0.2 from 3.4e6 on
        return max(MIN_FACTOR, s)
    return MIN_FACTOR


@njit(cache=True, inline="always", error_model="numpy")
def accept_factor(en2):
    """Step-size factor after an accepted step with squared error norm ``en2`` (the
    error norm squared, so that no square root is needed; SciPy's factor is
    ``SAFETY * err^(-1/5)``):
    ``min(MAX_FACTOR, SAFETY * en2 ** -0.1)`` (``MAX_FACTOR`` for ``en2 == 0``)."""
    return _accept_from(en2, SAFETY * inv_tenth_root(en2))


@njit(cache=True, inline="always", error_model="numpy")
def reject_factor(en2):
    """Step-size factor after a rejected step: ``max(MIN_FACTOR, SAFETY * en2 ** -0.1)``
    for finite ``en2 > 1``, ``MIN_FACTOR`` otherwise (a blow-up or NaN)."""
    return _reject_from(en2, SAFETY * inv_tenth_root(en2))


@njit(cache=True, inline="always", error_model="numpy")
def step_factors(en2):
    """``(accept_factor(en2), reject_factor(en2))`` with one root between them (the
    vectorised trial step computes both for every lane: the same values, bit for bit)."""
    s = SAFETY * inv_tenth_root(en2)
    return _accept_from(en2, s), _reject_from(en2, s)
