"""The kernels' lane arrays are views without an owner (kernel_support.raw); numba frees
an array after its last use, so the owners must be used last (keep_alive), or their
memory is handed out again while the lanes still use it (seen as a rare wrong result
on a Dask worker, whose other threads allocate)."""

import numpy as np
from numba import njit

from cdpr_tmd.model.systems import systems
from cdpr_tmd.numerics.codegen import kernel_module
from cdpr_tmd.numerics.kernel_support import keep_alive, raw


@njit
def _view_then_allocate(keep):
    a = np.zeros(1072)
    v = raw(a)
    b = np.zeros(1072)
    b[0] = 7.0
    r = v[0]
    if keep:
        keep_alive(a, a, a)
    return r


def test_keep_alive_holds_the_owner_of_a_raw_view():
    assert _view_then_allocate(True) == 0.0  # the view's memory is not b's


def test_every_generated_run_function_keeps_its_owners_alive():
    import inspect

    for kind in systems():
        src = inspect.getsource(kernel_module(kind))
        runs = src.count("\ndef run_c")
        assert runs > 0, kind
        assert src.count("    keep_alive(V_own, S_own, I_own)\n") == runs, kind
