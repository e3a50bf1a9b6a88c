"""Arithmetic for the compiled model functions and the generated kernels.

:func:`fma` is the one operation here: ``a * b + c`` rounded once.  A model's
``entry_force`` / ``rhs`` may use it where a product is added to a sum (the paper's
cable force does); the generated trial step forms every stage sum with it
(``docs/numerics.md``, "Fused multiply-adds").  This module's source is hashed into
every generated kernel (``numerics.codegen.KERNEL_DEPENDENCIES``), so editing it
recompiles them.
"""

from __future__ import annotations

from numba import types
from numba.extending import intrinsic


@intrinsic
def fma(typingctx, a, b, c):
    """``a * b + c`` with one rounding: the IEEE-754 fused multiply-add (``llvm.fma``),
    for float64 ``a``, ``b``, ``c`` in compiled code.

    IEEE-754 defines its result bit for bit, so it is the same in a vector lane and in
    scalar code, and on every CPU: results stay bit-identical across lane counts and
    machines.  It is one instruction on x86-64 CPUs with FMA3 (Intel from Haswell, AMD
    from Piledriver) and on ARMv8; elsewhere LLVM calls the C library's ``fma``, with the
    same bits, slower."""
    if not (a == types.float64 and b == types.float64 and c == types.float64):
        return None

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return types.float64(types.float64, types.float64, types.float64), codegen
