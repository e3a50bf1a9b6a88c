"""Every model's trial step is vector code where it declares it can be
(``System.vector_lanes``), on AVX2 code as well as on the host's: compiled for Haswell
(``NUMBA_CPU_NAME`` / ``NUMBA_CPU_FEATURES``, AVX2 without fast gathers, as AMD Zen),
whatever CPU runs the test.

Two regressions this guards against, both found on an AMD EPYC (Zen 3) after they had
passed on an AVX-512 host: the step-size factor's constant chosen by a chain of
comparisons, which LLVM turned into a table look-up (a gather, which it emits only for
CPUs with fast gathers, so the whole loop stayed scalar); and the model's functions
inlined by LLVM rather than numba, with which LLVM left the loop scalar for four of the
models.  Either way the lane loop ran one lane at a time: 2.6-2.9x slower."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys

import pytest

from cdpr_tmd.model.systems import get_system, systems

X86 = platform.machine() in ("x86_64", "AMD64")

#: LLVM's features of a Haswell CPU: AVX2 and FMA, no AVX-512 (numba's
#: ``NUMBA_CPU_FEATURES`` replaces the host's list with it).
HASWELL = ("+64bit,+avx,+avx2,+bmi,+bmi2,+cmov,+cx16,+cx8,+f16c,+fma,+fsgsbase,+fxsr,"
           "+invpcid,+lzcnt,+mmx,+movbe,+pclmul,+popcnt,+rdrnd,+sahf,+sse,+sse2,+sse3,"
           "+sse4.1,+sse4.2,+ssse3,+xsave,+xsaveopt")  # fmt: skip

_PROBE = """
import json, re, sys
from numba import types
from cdpr_tmd.numerics.codegen import kernel_module, target_cpu
out = {"target": target_cpu().name}
for arg in sys.argv[1:]:
    kind, fn = arg.split(":")
    f = getattr(kernel_module(kind), fn)
    f.compile((types.float64[::1], types.int64))
    asm = "\\n".join(f.inspect_asm().values())
    out[kind] = {"packed": len(re.findall(r"\\bvmulpd\\b[^\\n]*%ymm", asm)),
                 "scalar": len(re.findall(r"\\bvmulsd\\b", asm))}
print(json.dumps(out))
"""


def _trial_step(kind: str) -> str:
    s = get_system(kind)
    n = 4 if 4 in s.table_sizes else s.table_sizes[0]
    return f"{kind}:_trial_step_c{n if s.entry_force is not None else 1}"


@pytest.mark.slow
@pytest.mark.skipif(not X86, reason="x86 code")
def test_every_models_trial_step_is_vector_code_on_avx2_where_it_says(tmp_path):
    kinds = sorted(systems())
    env = {**os.environ, "NUMBA_CPU_NAME": "haswell", "NUMBA_CPU_FEATURES": HASWELL,
           "NUMBA_CACHE_DIR": str(tmp_path)}  # fmt: skip
    run = subprocess.run([sys.executable, "-c", _PROBE, *map(_trial_step, kinds)],
                         capture_output=True, text=True, env=env, timeout=600)  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    got = json.loads(run.stdout.strip().splitlines()[-1])
    assert got.pop("target") == "haswell"
    for kind in kinds:
        packed, scalar = got[kind]["packed"], got[kind]["scalar"]
        assert scalar > 0, kind  # the probe read the trial step's code
        if get_system(kind).vector_lanes:
            assert packed > 0, f"{kind}: the lane loop is scalar on AVX2 code"
        else:
            assert packed == 0, (f"{kind}: the trial step is vector code: declare "
                                 "vector_lanes=True (the default)")  # fmt: skip


def test_the_declaration_is_what_the_trial_step_binds():
    from cdpr_tmd.numerics.codegen import TRIAL_FUNCTIONS, kernel_module
    from cdpr_tmd.numerics.kernel_support import kernel_function

    for kind in sorted(systems()):
        s, mod = get_system(kind), kernel_module(kind)
        for name in TRIAL_FUNCTIONS:
            declared = getattr(s, name)
            if declared is None:
                assert not hasattr(mod, f"_{name}_v"), (kind, name)
                continue
            want = declared if s.vector_lanes else kernel_function(declared)
            assert getattr(mod, f"_{name}_v") is want, (kind, name)
