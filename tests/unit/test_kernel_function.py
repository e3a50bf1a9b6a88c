"""The generated kernels call a model's compiled functions (and the small numerics they
call at many sites) through ``kernel_support.kernel_function``: one dispatcher per
Python function, compiled once per process and signature, not cached on disk, and
inlined by LLVM.  The trial step it gives is the one numba's IR inlining gave, bit for
bit and still vectorised, and a process whose kernels are in numba's cache compiles
nothing."""

from __future__ import annotations

import importlib.util
import json
import platform
import re
import subprocess
import sys

import numpy as np
import pytest
from numba.core.caching import NullCache

from cdpr_tmd.model.systems import get_system, systems
from cdpr_tmd.numerics.codegen import MODEL_FUNCTIONS, generate, kernel_module
from cdpr_tmd.numerics.kernel_support import kernel_function


def test_one_llvm_inlined_uncached_dispatcher_per_python_function():
    nl, two = get_system("nonlinear"), get_system("nonlinear_2tmd")
    assert nl.entry_force.py_func is two.entry_force.py_func  # the family's cable force
    d = kernel_function(nl.entry_force)
    assert kernel_function(two.entry_force) is d
    assert d.py_func is nl.entry_force.py_func
    assert d.targetoptions["forceinline"] is True
    assert d.targetoptions["error_model"] == "numpy"  # the kernels' (no exception)
    assert d.targetoptions.get("inline", "never") == "never"
    assert isinstance(d._cache, NullCache)
    assert kernel_function(nl.rhs) is not d


@pytest.mark.parametrize("kind", sorted(systems()))
def test_every_kernel_module_calls_the_models_functions_through_it(kind):
    s = get_system(kind)
    mod = kernel_module(kind)  # imports the module; compiles nothing
    bound = 0
    for name in MODEL_FUNCTIONS:
        declared = getattr(s, name)
        if declared is None:
            assert not hasattr(mod, f"_{name}")
            continue
        assert getattr(mod, f"_{name}") is kernel_function(declared), name
        bound += 1
    assert bound >= 3


def _module(tmp_path, name: str, src: str):
    path = tmp_path / f"{name}.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def _trial_inputs(mod, rng) -> np.ndarray:
    """A lane array of plausible magnitudes for the 4-entry trial step: times, steps,
    tolerances, states, parameters and cables all positive and finite."""
    v = rng.uniform(0.5, 1.5, mod.V_ROWS_c4 * 16)
    v[16:32] = rng.uniform(1e-4, 1e-2, 16)  # h, s
    v[32:48] = 1e-6  # rtol
    v[48:64] = 1e-9  # atol
    return v


@pytest.mark.slow
def test_llvm_inlining_gives_the_ir_inlined_trial_step_bit_for_bit(tmp_path):
    src = generate(get_system("nonlinear")).replace("cache=True", "cache=False")
    ir_inlined = re.sub(r"kernel_function\((SYSTEM\.\w+)\)", r"\1", src)
    ir_inlined = re.sub(r"^(\w+) = kernel_function\(\1\)\n", "", ir_inlined, flags=re.M)
    assert "= kernel_function(" not in ir_inlined
    new = _module(tmp_path, "kf_llvm_inlined", src)
    old = _module(tmp_path, "kf_ir_inlined", ir_inlined)
    assert new._rhs is not old._rhs and old._rhs is get_system("nonlinear").rhs
    rng = np.random.default_rng(7)
    for _ in range(5):
        v0 = _trial_inputs(new, rng)
        a, b = v0.copy(), v0.copy()
        new._trial_step_c4(a, 8)
        old._trial_step_c4(b, 8)
        assert np.isfinite(a).all()
        assert np.array_equal(a, b)
    if platform.machine() in ("x86_64", "AMD64"):
        asm = "\n".join(new._trial_step_c4.inspect_asm().values())
        assert re.search(r"\bv?sqrtpd\b", asm), "the lane loop is not vectorised"
        calls = [ln for ln in asm.splitlines() if ln.strip().startswith("call")]
        assert not [c for c in calls if "cable_force" in c or "rhs" in c], calls


_PROBE = """
import json
from numba.core import event
compiled = []
class Count(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Count())
from cdpr_tmd import Case, simulate_batch
case = Case.paper().replace(model="linear").at_pose(0.1, -0.05)
r = simulate_batch([case] * 2)
print(json.dumps({"compiled": compiled, "settling": float(r.raw[0, 1])}))
"""


@pytest.mark.slow  # compiles the linear model's kernel if no earlier test has
def test_a_process_whose_kernel_is_cached_compiles_nothing():
    """The kernel in numba's cache (compiled here, or by an earlier test or process)
    carries the code of the model's functions, which are not cached themselves: a new
    process loads it and compiles nothing, not even the model's functions."""
    from cdpr_tmd import Case, simulate_batch

    case = Case.paper().replace(model="linear").at_pose(0.1, -0.05)
    here = float(simulate_batch([case] * 2).raw[0, 1])
    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                         timeout=600, check=True)  # fmt: skip
    run = json.loads(out.stdout.strip().splitlines()[-1])
    assert run["compiled"] == []
    assert run["settling"] == here
