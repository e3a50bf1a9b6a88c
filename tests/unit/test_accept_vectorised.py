"""The vectorised acceptance (``numerics/codegen.py``, ``_accept``): a kernel whose steps
all take the scalar path (``generate(system, scalar=True)``, the acceptance as it was
before it was vectorised) gives the same bits as the shipped kernel, whose common steps
(rejections, and acceptances with no rare event) are committed by vector code, on a
batch that has every kind of step: rejections, samples inside steps, new peaks, band
re-entries, pulse ends, the early stop and its energy test, t_max, a step budget run
out, an absolute band above the peak."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest

from cdpr_tmd import Case, Excitation, Settling, Solver
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.numerics.codegen import generate, kernel_module
from cdpr_tmd.numerics.engine import pack
from cdpr_tmd.numerics.status import N_OUT, O_FEV, O_REJECTED, O_STEPS

pytestmark = pytest.mark.slow  # compiles a kernel variant of its own

T_EVAL = np.linspace(0.0, 3.0, 157)  # s: sample times that fall inside steps


def cases() -> list[Case]:
    base = Case.paper()
    return [
        base,
        base.without_tmd(),
        base.at_pose(0.1, -0.05),
        base.at_pose(-0.2, 0.15).with_tmd(mass=0.05, stiffness=6.0, damping=0.2),
        base.replace(excitation=Excitation("half_sine", peak_force=20.0, duration=0.05)),
        base.replace(excitation=Excitation("rectangular", peak_force=5.0, duration=0.2)).at_pose(
            0.3, -0.05
        ),
        base.replace(settling=Settling("absolute", 1e-3)).at_pose(-0.2, 0.15),
        base.replace(settling=Settling("absolute", 0.5)),  # a band above the peak
        base.replace(solver=Solver(max_steps=300)).at_pose(-0.1, -0.1),
        base.replace(solver=Solver(t_max=1.5)),
        base.replace(solver=Solver(rtol=1e-4, atol=1e-7)),  # more rejections
    ]


@pytest.fixture(scope="module")
def scalar_module(tmp_path_factory):
    """The nonlinear model's kernel module with every step on the scalar path."""
    path = tmp_path_factory.mktemp("scalar_kernel") / "nonlinear_scalar.py"
    path.write_text(generate(get_system("nonlinear"), scalar=True), encoding="utf-8")
    spec = importlib.util.spec_from_file_location("cdpr_tmd_test_nonlinear_scalar", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def run(mod, batch, stop: bool, t_eval: np.ndarray, lanes: int = 8):
    """``run_c4`` of ``mod`` on the batch, one thread (as the engine calls it)."""
    n, ns = len(batch), batch.y0.shape[1]
    out = np.empty((n, N_OUT))
    y_eval = np.full((n, t_eval.size, ns), np.nan)
    y_end = np.empty((n, ns))
    counter = np.zeros(1, dtype=np.int64)
    arrays = [np.ascontiguousarray(a) for a in batch.arrays()]
    mod.run_c4(lanes, counter, stop, *arrays, t_eval, y_eval, out, y_end)
    return out, y_eval, y_end


@pytest.mark.parametrize("stop, t_eval", [(True, np.empty(0)), (False, T_EVAL)])
def test_vectorised_acceptance_is_the_scalar_path_bit_for_bit(scalar_module, stop, t_eval):
    batch = pack(cases())
    assert batch.kind == "nonlinear"
    ref = run(scalar_module, batch, stop, t_eval)
    got = run(kernel_module("nonlinear"), batch, stop, t_eval)
    for name, a, b in zip(("output rows", "samples", "final states"), got, ref, strict=True):
        assert np.array_equal(a, b, equal_nan=True), f"{name} differ"
    out = got[0]
    assert out[:, O_REJECTED].sum() > 0  # the batch has rejections
    # Every step costs six evaluations, the start two (a pulse's end one more).
    assert np.all(out[:, O_FEV] >= 6 * (out[:, O_STEPS] + out[:, O_REJECTED]) + 2)
