"""The engine takes a batch's simulations longest first (``engine.work_order``, from the
model's ``System.work_estimate``), and each result is the one the given order gives, bit
for bit; the packer's table padding (``spec.pad_field_major``) against its definition."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_tmd import Case, Solver
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.model.systems.out_of_plane import PARAMS, work_estimate
from cdpr_tmd.model.systems.spec import pad_field_major
from cdpr_tmd.numerics import engine
from cdpr_tmd.numerics.engine import pack, run_packed, work_order


def _centre_cases() -> list[Case]:
    """Centre cases (the one-cable kernel), TMDs of several stiffnesses and some
    without one, in an order that is not the estimate's."""
    base = Case.paper().replace(solver=Solver(t_max=3.0))
    cases = []
    for j, k in enumerate(np.linspace(4.0, 12.0, 9)):
        cases.append(base.with_tmd(mass=0.1, stiffness=float(k)))
        if j % 3 == 1:
            cases.append(base.without_tmd())
    return cases


def test_the_longest_first_and_no_reorder_when_it_cannot_help():
    cases = _centre_cases()
    batch = pack(cases)
    order = work_order(batch, slots=4)
    assert order is not None and sorted(order) == list(range(len(cases)))
    no_tmd = [i for i, c in enumerate(cases) if not c.tmd.enabled]
    assert sorted(order[: len(no_tmd)]) == no_tmd  # the slowest to settle: first
    assert work_order(batch, slots=len(cases)) is None  # every one starts at once
    assert work_order(batch.take(order), slots=4) is None  # already in that order


def test_each_result_is_the_given_orders_bit_for_bit(monkeypatch):
    batch = pack(_centre_cases())
    assert work_order(batch, slots=2) is not None
    ordered, y_ordered = run_packed(batch, lanes=2, final_state=True)
    monkeypatch.setattr(engine, "work_order", lambda b, slots: None)
    given, y_given = run_packed(batch, lanes=2, final_state=True)
    assert np.array_equal(ordered, given, equal_nan=True)
    assert np.array_equal(y_ordered, y_given, equal_nan=True)


def test_the_estimate_of_the_paper_model():
    names = [p.name for p in PARAMS]

    def row(**kw):
        v = {"m_e": 1.0, "b_r": 0.01, "tmd": 1.0, "m_a": 0.1, "k_a": 5.0, "b_a": 0.2,
             "k_lin": 400.0}  # fmt: skip
        v.update(kw)
        v["inv_m_e"], v["inv_m_a"] = 1.0 / v["m_e"], 1.0 / v["m_a"]
        return [v[n] for n in names]

    p = np.array([row(), row(tmd=0.0, m_a=1.0, k_a=0.0, b_a=0.0), row(b_a=2.0),
                  row(tmd=0.0, m_a=1.0, k_a=0.0, b_a=0.0, b_r=0.0)])  # fmt: skip
    est = work_estimate(p, np.zeros((4, 4)))
    # omega_e = 20 rad/s; decays (0.21 + 2) / 4, 0.005, (2.01 + 20) / 4, 0 (undamped: inf)
    assert est == pytest.approx([20.0 / (2.21 / 4.0), 20.0 / 0.005, 20.0 / (22.01 / 4.0),
                                 np.inf], rel=1e-12)  # fmt: skip
    assert get_system("nonlinear").work_estimate is work_estimate
    assert get_system("linear").work_estimate is work_estimate


@pytest.mark.parametrize("pad", [(1.0, 0.0, 0.0, 0.0), (0.5, 2.0)])
def test_padding_is_field_major_with_the_pad_entry(pad):
    nf = len(pad)
    rng = np.random.default_rng(3)
    counts = [3, 1, 3, 0, 2, 1]
    rows = [rng.normal(size=nf * c) for c in counts]
    got = pad_field_major(rows, pad)
    c_max = max(counts)
    assert got.shape == (len(rows), nf * c_max)
    for j, (r, c) in enumerate(zip(rows, counts, strict=True)):
        for q in range(nf):
            field = got[j, q * c_max : (q + 1) * c_max]
            assert np.array_equal(field[:c], r[q * c : (q + 1) * c])
            assert np.all(field[c:] == pad[q])
