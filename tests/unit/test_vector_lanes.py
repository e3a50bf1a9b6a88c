"""The kernels' lane loop is vector code on AVX2 as well as on the host's instruction set:
the paper's model compiled for Haswell (``NUMBA_CPU_NAME`` / ``NUMBA_CPU_FEATURES``:
AVX2 without fast gathers, as on AMD Zen), whatever CPU runs the test.

The regression this guards against was found on an AMD EPYC (Zen 3) after it had passed
on an AVX-512 host: the step-size factor's constant ``2^(-r/10)`` was chosen by a chain
of comparisons, which LLVM, optimising ``step_factors`` on its own
(``kernel_support.kernel_function``), turned into a table look-up; inlined into the lane
loop that is a gather, which LLVM emits only for CPUs with fast gathers (Intel from
Skylake on), and without it the whole loop stayed scalar, one lane at a time: the engine
2.6-2.9x slower on AVX2 CPUs (``docs/numerics.md``, "Vectorised on every CPU").

And the worker inlines its vector loops (``codegen.VECTOR_LOOP_OPTIONS``): called, they
were weak symbols in its module, and the process that compiled the kernels ran the
loops' stand-alone copies, scalar code for seven of the nine models, 3x slower than a
process that loads the same kernels from numba's cache."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys

import pytest


def _host_runs_haswell_code() -> bool:
    """The probe runs the Haswell code it compiles: the host needs AVX2 and FMA."""
    if platform.machine() not in ("x86_64", "AMD64"):
        return False
    import llvmlite.binding as ll

    feats = ll.get_host_cpu_features()
    return bool(feats.get("avx2")) and bool(feats.get("fma"))


pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not _host_runs_haswell_code(), reason="needs an x86 CPU with AVX2"),
]

#: LLVM's features of a Haswell CPU: AVX2 and FMA, no AVX-512 (numba's
#: ``NUMBA_CPU_FEATURES`` replaces the host's list with it).
HASWELL = ("+64bit,+avx,+avx2,+bmi,+bmi2,+cmov,+cx16,+cx8,+f16c,+fma,+fsgsbase,+fxsr,"
           "+invpcid,+lzcnt,+mmx,+movbe,+pclmul,+popcnt,+rdrnd,+sahf,+sse,+sse2,+sse3,"
           "+sse4.1,+sse4.2,+ssse3,+xsave,+xsaveopt")  # fmt: skip

# What the engine runs: the worker run_c<n>, into which LLVM inlines the trial step.
# First a loop over step_factors alone (the function that had the table look-up).
_PROBE = """
import json, re
import numpy as np
from numba import njit
from cdpr_tmd import Case
from cdpr_tmd.numerics.codegen import kernel_module, target_cpu
from cdpr_tmd.numerics.engine import pack, run_packed
from cdpr_tmd.numerics.kernel_support import kernel_function, step_factors

def counts(dispatcher):
    asm = "\\n".join(dispatcher.inspect_asm().values())
    return {"packed": len(re.findall(r"\\bv(mul|add|fmadd\\w*)pd\\b[^\\n]*%ymm", asm)),
            "scalar": len(re.findall(r"\\bv(mul|add|fmadd\\w*)sd\\b", asm)),
            "gathers": len(re.findall(r"\\bvgather", asm)),
            # A vector loop left as a function of its own in the worker's module: a weak
            # symbol, which the process that compiled the kernels resolves to the loop's
            # stand-alone copy (numba compiled it first), not this one.
            "weak_loops": len(re.findall(r"\\.weak\\s+\\S*(_trial_step_c|_accept_c)", asm))}

sf = kernel_function(step_factors)

@njit
def factors(x, a, r):
    for i in range(x.size):
        a[i], r[i] = sf(x[i])

x = np.linspace(1e-12, 4.0, 64)
factors(x, np.empty(64), np.empty(64))
out = {"target": target_cpu().name, "step_factors": counts(factors)}
case = Case.paper()
for name, cases in (("c1", [case] * 3), ("c4", [case.at_pose(0.1, -0.05)] * 3)):
    run_packed(pack(cases), 8)
    out[name] = counts(getattr(kernel_module("nonlinear"), "run_" + name))
print(json.dumps(out))
"""


def test_the_lane_loop_is_vector_code_on_avx2(tmp_path):
    env = {**os.environ, "NUMBA_CPU_NAME": "haswell", "NUMBA_CPU_FEATURES": HASWELL,
           "NUMBA_CACHE_DIR": str(tmp_path)}  # fmt: skip
    run = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                         env=env, timeout=900)  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    got = json.loads(run.stdout.strip().splitlines()[-1])
    assert got.pop("target") == "haswell"
    for name, c in got.items():
        assert c["scalar"] > 0, name  # the probe read the code
        assert c["gathers"] == 0, name
        assert c["packed"] > 0, f"{name}: the lane loop is scalar on AVX2 code"
        assert c["weak_loops"] == 0, f"{name}: the worker calls its vector loops"
    # The trial step's arithmetic is vector code: at a pose (four cable terms) 482
    # multiplications per lane and step, in packed and scalar (the remainder) copies.
    assert got["c4"]["packed"] >= 400
