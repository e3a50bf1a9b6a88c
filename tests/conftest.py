"""Shared test set-up.

* This folder on ``sys.path``, so that every test module can import the shared reduced
  grids (``tests/small_grids.py``: ``from small_grids import SMALL_SWEEP``).
* The ``slow`` rule, checked: a test not marked ``slow`` may run only the default
  case's kernel (the nonlinear model's ``run_c1``, the one table width of a centred
  pose).  Any other kernel (another model, a table of 4 or 8 cable entries as an
  off-centre pose gives, the fixed-step ``solve_fixed``) is a compilation of tens of
  seconds in a fresh checkout, so such a test fails here, naming the kernel, until it
  is marked ``@pytest.mark.slow``.  Kernels run in other processes (Dask workers,
  subprocesses) are not seen; those tests take seconds and are ``slow`` anyway.
* Each test starts with an empty memo of simulations (``studies/memo.py``), so that
  what it runs (and the kernels the rule above sees) does not depend on the tests
  before it in the same process; and ``reproduce``'s study times
  (``workflows/history.py``) go to a file of the session's (``CDPR_TMD_STUDY_TIMES``,
  which subprocesses inherit), not the user's cache.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

from cdpr_tmd.numerics import engine  # noqa: E402  (after the path set-up)

#: The kernel of ``Case()``: the one the fast tests (``pytest -m "not slow"``) share.
DEFAULT_KERNEL = "nonlinear.run_c1"

_RAN: set[str] = set()
_real_ensure_compiled = engine.ensure_compiled
_real_solve_fixed = engine.solve_fixed


def _kernel_name(dispatcher) -> str:
    """``<model>.<function>`` of a generated kernel (module ``...generated.<model>`` in
    the tree, ``cdpr_tmd_kernel_<model>_<hash>`` from the user cache)."""
    module = dispatcher.py_func.__module__
    model = module.rsplit(".", 1)[-1]
    if model.startswith("cdpr_tmd_kernel_"):
        model = model[len("cdpr_tmd_kernel_") :].rsplit("_", 1)[0]
    return f"{model}.{dispatcher.py_func.__name__}"


def _recording_ensure_compiled(dispatcher, args):
    _RAN.add(_kernel_name(dispatcher))
    return _real_ensure_compiled(dispatcher, args)


def _recording_solve_fixed(batch, *args, **kwargs):
    _RAN.add(f"{batch.kind}.solve_fixed")
    return _real_solve_fixed(batch, *args, **kwargs)


engine.ensure_compiled = _recording_ensure_compiled
engine.solve_fixed = _recording_solve_fixed


@pytest.fixture(autouse=True)
def _fresh_memo_and_history(tmp_path_factory, monkeypatch):
    from cdpr_tmd.studies.memo import MEMO

    MEMO.clear()
    where = tmp_path_factory.getbasetemp() / "study_times.json"
    monkeypatch.setenv("CDPR_TMD_STUDY_TIMES", str(where))
    yield


@pytest.fixture(autouse=True)
def _slow_if_it_runs_an_extra_kernel(request):
    """Fail a test not marked ``slow`` that runs a kernel other than the default's."""
    _RAN.clear()
    yield
    extra = sorted(_RAN - {DEFAULT_KERNEL})
    _RAN.clear()
    if extra and request.node.get_closest_marker("slow") is None:
        pytest.fail(
            f"runs kernels beyond the default case's ({DEFAULT_KERNEL}): "
            f"{', '.join(extra)}; mark the test @pytest.mark.slow (docs/architecture.md, Tests)",
            pytrace=False,
        )
