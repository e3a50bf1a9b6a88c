"""Adding a model is one new file in ``cdpr_tmd/model/systems/`` and no edit anywhere
else: a copy of the linear model under a new ``model.kind``, written into a temporary
folder that the registry also searches, is discovered, accepted by ``Case``, gets its
kernel generated into the user cache folder (``XDG_CACHE_HOME``, not the tree), and
gives exactly the linear model's results.

Compiles one kernel (one lane width) in a fresh cache: about 20-30 s.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import cdpr_tmd.model.systems as systems_pkg
from cdpr_tmd import Case
from cdpr_tmd.model.systems import get_system, systems
from cdpr_tmd.numerics import codegen
from cdpr_tmd.numerics.engine import pack, simulate

KIND = "linear_copy_test"
MODULE = "linear_copy_test_model"


@pytest.fixture
def new_model(tmp_path, monkeypatch):
    """The registry with one more model file, in a temporary folder; restored after."""
    src = (
        Path(systems_pkg.__file__).with_name("out_of_plane_linear.py").read_text(encoding="utf-8")
    )
    assert src.count('kind="linear",') == 1
    folder = tmp_path / "systems"
    folder.mkdir()
    (folder / f"{MODULE}.py").write_text(
        src.replace('kind="linear",', f'kind="{KIND}",'), encoding="utf-8"
    )
    cache = tmp_path / "cache"
    monkeypatch.setenv("XDG_CACHE_HOME", str(cache))
    monkeypatch.setattr(systems_pkg, "__path__", [*systems_pkg.__path__, str(folder)])
    monkeypatch.setattr(systems_pkg, "_REGISTRY", {})
    before = set(sys.modules)
    try:
        yield cache
    finally:
        codegen._LOADED.pop(KIND, None)
        for name in set(sys.modules) - before:
            if MODULE in name or KIND in name:
                del sys.modules[name]


@pytest.mark.slow
def test_a_new_model_file_is_a_new_model(new_model):
    cache = new_model
    reg = systems()
    assert {"nonlinear", "linear", KIND} <= set(reg)
    s = get_system(KIND)
    assert s.module == f"cdpr_tmd.model.systems.{MODULE}"

    lin = Case.paper().replace(model="linear")
    case = Case.paper().replace(model=KIND)  # Case accepts every registered model.kind
    assert case.model == KIND

    a, b = pack([case]), pack([lin])
    assert a.kind == KIND
    for f in ("y0", "params", "table"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f

    t = np.linspace(0.0, 5.0, 501)
    res_new = simulate(case, t_eval=t)
    traj_new = res_new.trajectory
    res_lin = simulate(lin, t_eval=t)
    traj_lin = res_lin.trajectory
    assert res_new.settled
    assert (res_new.status, res_new.message) == (res_lin.status, res_lin.message)
    skip = ("status", "message", "final_state", "trajectory")  # str, str, tuple, object
    fields = [f for f in res_lin.__dataclass_fields__ if f not in skip]
    assert np.array_equal(
        [getattr(res_new, f) for f in fields],
        [getattr(res_lin, f) for f in fields],
        equal_nan=True,
    ), (res_new, res_lin)
    assert res_new.final_state == res_lin.final_state
    assert traj_new.names == traj_lin.names
    assert np.array_equal(traj_new.y, traj_lin.y, equal_nan=True)

    # Its kernel was generated into the user cache, not into the tree.
    mod = codegen.kernel_module(KIND)
    assert Path(mod.__file__).resolve().is_relative_to(cache.resolve())
    assert mod.SOURCE_SHA256 == codegen.source_hash(s)
    assert not (codegen.GENERATED_DIR / f"{codegen.module_name(s)}.py").exists()
    assert codegen.kernel_module("linear").__name__ == "cdpr_tmd.numerics.generated.linear"


def test_the_registry_is_restored_after_the_new_model():
    """Runs after the test above (file order): the temporary model is gone."""
    assert KIND not in systems()
    assert KIND not in codegen._LOADED
    with pytest.raises(KeyError, match=KIND):
        get_system(KIND)
