"""The lock-step ("lanes") batch engine against the scalar batch engine.

Truth: :func:`cdpr_tmd.engine.run_packed`.  Each lane takes the same steps with the
same arithmetic, so status, step counts and evaluations must be equal and every
number equal to rounding (in practice bit for bit).  One lane width (4) is compiled
here: each width is a separate kernel that takes about 20 s to compile the first time
(then it is loaded from numba's cache); ``benchmarks/bench_lanes.py`` runs 2, 4 and 8
on a 600-case batch and checks them against ``run_packed`` as well.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from cdpr_tmd import Case, Excitation, LinearLaw, Settling, Solver
from cdpr_tmd.numerics.engine import (
    FAILED_MAX_STEPS,
    NOT_SETTLED,
    O_FEV,
    O_REJECTED,
    O_SETTLING,
    O_STATUS,
    O_STEPS,
    SETTLED,
    pack,
    run_packed,
)
from cdpr_tmd.numerics.engine_lanes import run_packed_lanes

LANES = 4
INTEGER_COLUMNS = [O_STATUS, O_STEPS, O_REJECTED, O_FEV]


def varied_cases() -> list[Case]:
    """Poses over the workspace, TMD on and off, TMD masses and stiffnesses, the
    linear model, an absolute band, Table I laws, unequal pretensions, half-sine and
    rectangular pulses (one longer than t_max), an undamped case that never settles
    and a case that runs into max_steps."""
    rng = np.random.default_rng(7)
    base = Case.paper()
    cases = []
    for j in range(14):
        x, y = rng.uniform(-0.3, 0.3, size=2)
        if j % 4 == 0:
            c = base.without_tmd().replace(air_damping=rng.uniform(0.5, 1.5))
        else:
            c = base.with_tmd(
                mass=rng.uniform(0.03, 0.15),
                stiffness=rng.uniform(5.0, 30.0),
                damping=rng.uniform(0.1, 0.6),
            )
        cases.append(
            c.at_pose(x, y).replace(excitation=Excitation("impulse", rng.uniform(0.2, 2)))
        )
    cases.append(base.replace(model="linear").at_pose(0.1, -0.2))
    cases.append(base.without_tmd().replace(model="linear", air_damping=0.9))
    cases.append(base.replace(settling=Settling("absolute", 1e-3)).at_pose(-0.2, 0.15))
    table = dict(stiffness=LinearLaw.constant(12840.0), damping=LinearLaw.constant(0.7148))
    cases.append(base.replace(**table))
    cases.append(base.replace(pretension=(30.0, 45.0, 60.0, 80.0)).at_pose(0.15, 0.3))
    cases.append(base.replace(excitation=Excitation("half_sine", peak_force=20.0, duration=0.05)))
    cases.append(
        base.without_tmd()
        .replace(air_damping=0.7, excitation=Excitation("half_sine", peak_force=8.0, duration=0.3))
        .at_pose(0.2, -0.1)
    )
    cases.append(
        base.replace(excitation=Excitation("rectangular", peak_force=5.0, duration=0.2)).at_pose(
            0.3, -0.05
        )
    )
    # A pulse that outlasts t_max: the last step lands on t_max, pulse still on.
    cases.append(
        base.replace(
            excitation=Excitation("half_sine", peak_force=3.0, duration=2.0),
            solver=Solver(t_max=1.5),
        )
    )
    # No damping at all: the energy is conserved and the response never settles.
    cases.append(
        base.without_tmd().replace(
            air_damping=0.0, damping=LinearLaw.constant(0.0), solver=Solver(t_max=3.0)
        )
    )
    # Stopped by the step budget long before it settles.
    cases.append(base.replace(solver=Solver(max_steps=300)).at_pose(-0.1, -0.1))
    return cases


@pytest.fixture(scope="module")
def batch():
    return pack(varied_cases())


@pytest.fixture(scope="module")
def reference(batch):
    return run_packed(batch, lanes=1)  # the scalar driver


def assert_same(out, ref):
    assert out.shape == ref.shape
    np.testing.assert_array_equal(out[:, INTEGER_COLUMNS], ref[:, INTEGER_COLUMNS])
    settled = ref[:, O_STATUS] == SETTLED
    np.testing.assert_allclose(out[settled, O_SETTLING], ref[settled, O_SETTLING], rtol=1e-12)
    assert np.all(np.isnan(out[~settled, O_SETTLING]))
    np.testing.assert_allclose(out, ref, rtol=1e-12, atol=0.0, equal_nan=True)


def test_batch_covers_the_cases(reference):
    status = reference[:, O_STATUS]
    assert np.sum(status == SETTLED) >= 20
    assert np.sum(status == NOT_SETTLED) == 2
    assert np.sum(status == FAILED_MAX_STEPS) == 1


def test_lanes_match_run_packed(batch, reference):
    out = run_packed_lanes(batch, lanes=LANES)
    assert_same(out, reference)
    # Same operations in the same order: bit-identical in practice.
    assert np.array_equal(out, reference, equal_nan=True)


def test_lanes_match_on_one_thread_and_in_another_order(batch, reference):
    n_threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        out = run_packed_lanes(batch, lanes=LANES)
    finally:
        numba.set_num_threads(n_threads)
    assert_same(out, reference)
    # Lane assignment and neighbours must not matter: a reversed, shuffled batch.
    order = np.random.default_rng(3).permutation(len(batch))[::-1]
    out2 = run_packed_lanes(batch.take(order), lanes=LANES)
    assert_same(out2, reference[order])


@pytest.mark.parametrize("n", [1, 2, LANES + 1])
def test_fewer_simulations_than_lanes_and_threads(batch, reference, n):
    out = run_packed_lanes(batch.take(slice(0, n)), lanes=LANES)
    assert_same(out, reference[:n])


def test_rejects_unknown_width(batch):
    with pytest.raises(ValueError, match="lanes"):
        run_packed_lanes(batch, lanes=3)
