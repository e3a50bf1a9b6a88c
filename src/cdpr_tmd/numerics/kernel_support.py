"""Model-independent pieces the generated kernels use: the atomic work counter, the
applied force, and re-exports of the tableau and the settling helpers."""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from cdpr_tmd.numerics.status import FORCE_HALF_SINE, FORCE_RECTANGULAR, Status

EPS = 2.220446049250313e-16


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


@njit(cache=True, inline="always", error_model="numpy")
def applied_force(t, kind, amp, dur, on):
    """The applied force f(t) (N); zero once the pulse has ended (``on`` False)."""
    if not on:
        return 0.0
    if kind == FORCE_HALF_SINE:
        return amp * np.sin(np.pi * t / dur)
    if kind == FORCE_RECTANGULAR:
        return amp
    return 0.0


@njit(cache=True, inline="always", error_model="numpy")
def prepare(t, h, n_steps, n_rej, max_steps, on, fend, t_max):
    """Clip the next trial step to the end of the stretch (pulse end or t_max) and
    check the step budget and size.  Returns ``(h, hit, status)``; ``status`` is -1
    (running) or a failure code.  A NaN step size fails at once."""
    if n_steps + n_rej >= max_steps:
        return h, False, Status.FAILED_MAX_STEPS.value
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


@njit(cache=True, inline="always")
def raw(a):
    """A view of the C-contiguous array ``a`` without a memory owner, so without
    reference counting (numba increments and decrements an array's count, atomically,
    each time an inlined function binds it); ``a`` must outlive the view."""
    return numba.carray(_data_ptr(a), a.shape)
