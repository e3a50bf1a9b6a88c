"""A model's per-evaluation context (``System.entry_context``): declared with a table
only, computed once per stage in the generated trial step, and for the rigid body the
rotation ``R - I`` every cable and TMD slot shares, the same bits as each computed it."""

from __future__ import annotations

import ast
import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdpr_tmd.model.systems import get_system
from cdpr_tmd.model.systems import rigid_body as rb
from cdpr_tmd.numerics.codegen import GENERATED_DIR, module_name


def test_a_context_without_a_table_is_refused_naming_it():
    with pytest.raises(ValueError, match="entry_context"):
        dataclasses.replace(get_system("linear"), entry_force=None, entry_energy=None,
                            entry_context=rb.entry_context)  # fmt: skip


def test_the_rigid_bodys_trial_step_computes_the_context_once_per_stage():
    system = get_system("rigid_body")
    tree = ast.parse((GENERATED_DIR / f"{module_name(system)}.py").read_text(encoding="utf-8"))
    for fn in (n for n in tree.body if isinstance(n, ast.FunctionDef)):
        if fn.name.startswith("_trial_step_c"):
            nc = int(fn.name.removeprefix("_trial_step_c").rstrip("b"))
            calls = [c.func.id for c in ast.walk(fn) if isinstance(c, ast.Call)
                     and isinstance(c.func, ast.Name)]  # fmt: skip
            assert calls.count("_entry_context") == 6  # stages 2..7
            assert calls.count("_entry_force") == 6 * nc
            assert calls.count("_rhs") == 6


def _states(n: int) -> np.ndarray:
    rng = np.random.default_rng(7)
    y = rng.normal(size=(n, rb.SYSTEM.n_states)) * 0.05
    y[:, [rb.QX, rb.QY, rb.QZ]] = rng.uniform(-0.4, 0.4, size=(n, 3))
    return y


@pytest.mark.slow  # compiles the model's functions for a call from Python
def test_the_rigid_bodys_context_is_the_rotation_minus_the_identity():
    p = tuple(float(v) for v in np.linspace(0.1, 2.0, rb.SYSTEM.n_params))
    for y in _states(20):
        m = np.array(rb.entry_context(tuple(y), p)).reshape(3, 3)
        q = y[[rb.QX, rb.QY, rb.QZ]]
        quat = np.append(q, np.sqrt(1.0 - q @ q))  # (x, y, z, w)
        R = Rotation.from_quat(quat).as_matrix()
        np.testing.assert_allclose(m, R - np.eye(3), atol=1e-15)


@pytest.mark.slow  # compiles the model's functions for a call from Python
def test_the_tmd_point_from_the_context_is_bit_identical_to_its_own_rotation():
    p = tuple(float(v) for v in np.linspace(0.1, 2.0, rb.SYSTEM.n_params))
    for y in _states(200):
        yt = tuple(y)
        m = rb.entry_context(yt, p)
        for q in (rb.TMD_BASE, rb.TMD_BASE + rb.TMD_STRIDE):
            own = rb._tmd_point(yt, p, q)
            assert rb._tmd_point_r(yt, p, q, m[6], m[7], 1.0 + m[8]) == own
