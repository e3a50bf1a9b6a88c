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
    in float64, in compiled code (integer, boolean and float32 arguments are converted
    to float64 first).

    IEEE-754 defines its result bit for bit, so it is the same in a vector lane and in
    scalar code, and on every CPU: results stay bit-identical across lane counts and
    machines.  It is one instruction on x86-64 CPUs with FMA3 (Intel from Haswell, AMD
    from Piledriver) and on ARMv8; elsewhere LLVM calls the C library's ``fma``, with the
    same bits, slower."""
    real = (types.Float, types.Integer, types.Boolean)
    if not all(isinstance(v, real) for v in (a, b, c)):
        return None
    sig = types.float64(a, b, c)

    def codegen(context, builder, signature, args):
        x, y, z = (context.cast(builder, v, t, types.float64)
                   for v, t in zip(args, signature.args, strict=True))  # fmt: skip
        return builder.fma(x, y, z)

    return sig, codegen
