"""One kernel at every lane width: each simulation's results are bit-identical
whether a thread advances 1, 2, 4, 8 or 16 simulations together, on one thread or two,
in any order, and with fewer simulations than lanes (``numpy.array_equal`` on every
output column, NaNs included)."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from cdpr_tmd import Case, Excitation, LinearLaw, Settling, Solver
from cdpr_tmd.numerics.engine import (
    FAILED_MAX_STEPS,
    LANE_WIDTHS,
    MAX_LANES,
    NOT_SETTLED,
    SETTLED,
    pack,
    run_packed,
)
from cdpr_tmd.numerics.status import O_STATUS

LANES = 4


def varied_cases() -> list[Case]:
    """Poses over the workspace, TMD on and off, TMD masses and stiffnesses, the
    an absolute band, Table I laws, unequal pretensions, half-sine and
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
    return run_packed(batch, lanes=1)


def assert_same(out, ref):
    assert out.shape == ref.shape
    assert np.array_equal(out, ref, equal_nan=True)


@pytest.mark.slow
def test_batch_covers_the_cases(reference):
    status = reference[:, O_STATUS]
    assert np.sum(status == SETTLED) >= 20
    assert np.sum(status == NOT_SETTLED) == 2
    assert np.sum(status == FAILED_MAX_STEPS) == 1


@pytest.mark.slow
@pytest.mark.parametrize("lanes", [w for w in LANE_WIDTHS if w != 1])
def test_every_width_is_bit_identical(batch, reference, lanes):
    assert_same(run_packed(batch, lanes=lanes), reference)


@pytest.mark.slow
def test_one_thread_and_another_order(batch, reference):
    n_threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        out = run_packed(batch, lanes=LANES)
    finally:
        numba.set_num_threads(n_threads)
    assert_same(out, reference)
    # Lane assignment and neighbours must not matter: a reversed, shuffled batch.
    order = np.random.default_rng(3).permutation(len(batch))[::-1]
    assert_same(run_packed(batch.take(order), lanes=LANES), reference[order])


@pytest.mark.slow
@pytest.mark.parametrize("n", [1, 2, LANES + 1])
def test_fewer_simulations_than_lanes_and_threads(batch, reference, n):
    assert_same(run_packed(batch.take(slice(0, n)), lanes=LANES), reference[:n])


@pytest.mark.parametrize("lanes", [0, MAX_LANES + 1, 2.0])
def test_rejects_a_lane_count_out_of_range(batch, lanes):
    with pytest.raises(ValueError, match="lanes"):
        run_packed(batch, lanes=lanes)


def test_batches_are_one_model():
    with pytest.raises(ValueError, match="model.kind"):
        pack([Case.paper(), Case.paper().replace(model="linear")])


@pytest.mark.slow
def test_simulate_batch_groups_models(batch):
    """A list of cases of several models runs each model's kernel; the results come
    back in the caller's order."""
    from cdpr_tmd import simulate_batch

    cases = [Case.paper(), Case.paper().replace(model="linear"), Case.paper().at_pose(0.1, 0.2)]
    mixed = simulate_batch(cases)
    one_by_one = [simulate_batch([c]).raw[0] for c in cases]
    assert np.array_equal(mixed.raw, np.array(one_by_one), equal_nan=True)
