"""Failure is never silent and never slow: a simulation whose numbers turn NaN ends
at once with a failure status, it does not spin through rejected steps (issue 6,
item 4: a NaN step size ends a simulation as failed)."""

from __future__ import annotations

import numpy as np

from cdpr_tmd import Case
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.numerics.engine import FAILED_NONFINITE, FAILED_STEP_SIZE, pack, run_packed
from cdpr_tmd.numerics.status import O_REJECTED, O_STATUS, O_STEPS


def _poisoned(name: str, value: float):
    """A packed batch of the paper's case with one kernel parameter replaced (the
    configuration and the parameter objects refuse such values, so they can only
    reach the kernel through a hand-made batch)."""
    # Both at the centre, where the cables merge into one table entry: the default
    # case's kernel (an off-centre pose would compile another table width).
    batch = pack([Case.paper(), Case.paper().with_tmd(mass=0.08, stiffness=15.0)])
    system = get_system(batch.kind)
    batch.params[0, system.param_index(name)] = value
    return batch


def test_nan_parameter_fails_in_a_few_steps():
    out = run_packed(_poisoned("k_a", np.nan), lanes=4)
    assert out[0, O_STATUS] in (FAILED_STEP_SIZE, FAILED_NONFINITE)
    assert out[0, O_STEPS] + out[0, O_REJECTED] < 50
    # The other simulation of the batch is unaffected.
    assert out[1, O_STATUS] == 0


def test_nan_initial_step_fails_at_once():
    batch = pack([Case.paper()])
    batch.y0[0, 1] = np.nan  # NaN initial velocity: NaN initial step size
    out = run_packed(batch, lanes=1)
    assert out[0, O_STATUS] in (FAILED_STEP_SIZE, FAILED_NONFINITE)
    assert out[0, O_STEPS] + out[0, O_REJECTED] <= 1


def test_infinite_parameter_fails_and_says_so():
    out = run_packed(_poisoned("inv_m_e", np.inf), lanes=2)
    assert out[0, O_STATUS] >= FAILED_NONFINITE
    assert out[0, O_STEPS] + out[0, O_REJECTED] < 100
