"""studies.memo: a simulation run again in this process comes from memory, with the
results and final state of running it, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_tmd import Case, Excitation, simulate_batch
from cdpr_tmd.numerics.engine import pack
from cdpr_tmd.studies import memo as memo_mod
from cdpr_tmd.studies import runner
from cdpr_tmd.studies.memo import SimulationMemo, row_keys


def _same(a, b) -> bool:
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


def _centre(k: float, m: float = 0.057) -> Case:
    """The paper's case at the centre (the default kernel) with the TMD (m, k)."""
    return Case.paper().with_tmd(m, k)


@pytest.mark.slow
def test_a_batch_through_the_memo_equals_simulate_batch_bit_for_bit():
    base = Case.paper()
    cases = []
    for x, y in ((0.0, 0.0), (0.2, -0.1), (-0.3, 0.25)):
        c = base.at_pose(x, y)
        cases += [c, c.without_tmd(), c.with_tmd(0.05, 18.0)]
    em = base.replace(tmd=base.tmd.__class__(kind="electromagnetic"))
    two = base.with_tmds([base.tmd, base.tmd.__class__(mass=0.02, stiffness=30.0)])
    cases += [em, two, cases[1]]  # three models, and a repeat in the batch
    want = simulate_batch(cases)
    m = SimulationMemo()
    got = m.simulate(cases)
    assert _same(got.raw, want.raw) and _same(got.final_state, want.final_state)
    assert m.runs == len(cases) - 1 and m.hits == 1  # the repeat, run once
    again = m.simulate(cases[::-1])  # all held now, in another order
    assert m.runs == len(cases) - 1 and m.hits == 1 + len(cases)
    assert _same(again.raw, want.raw[::-1])
    assert _same(again.final_state, want.final_state[::-1])


def test_one_model_and_the_progress_count_every_simulation():
    cases = [_centre(k) for k in (20.0, 21.0, 22.0, 20.0)]
    m = SimulationMemo()
    seen: list[int] = []
    got = m.simulate(cases, progress=seen.append)
    assert sum(seen) == len(cases) and m.runs == 3
    want = simulate_batch(cases)
    assert _same(got.raw, want.raw) and _same(got.final_state, want.final_state)
    seen.clear()
    m.simulate(cases, progress=seen.append)
    assert sum(seen) == len(cases) and m.runs == 3


def test_any_changed_input_is_another_simulation():
    c = Case.paper()
    changed = [
        c.with_tmd(c.tmd.mass, np.nextafter(c.tmd.stiffness, 0.0)),  # one ulp
        c.replace(solver=c.solver.__class__(rtol=c.solver.rtol / 2)),
        c.replace(excitation=Excitation("impulse", impulse=1.5)),
        c.replace(platform_mass=np.nextafter(c.platform_mass, 2.0)),
    ]
    keys = [row_keys(pack([x]))[0] for x in [c, *changed]]
    assert len(set(keys)) == len(keys)
    assert row_keys(pack([c]))[0] == keys[0]  # and the same case, the same key


def test_the_force_tables_are_in_the_key():
    def rnd(seed: int) -> Case:
        ex = Excitation("random", impulse=0.0, rms=0.8, frequency_low=5.0,
                        frequency_high=20.0, duration=5.0, seed=seed)  # fmt: skip
        return Case.paper().replace(excitation=ex)

    a, b = pack([rnd(1)]), pack([rnd(2)])
    assert a.force_row.tolist() == b.force_row.tolist() == [0]  # the same row, other records
    assert row_keys(a) != row_keys(b)
    m = SimulationMemo()
    ra, rb = m.run(a)[0], m.run(b)[0]
    assert m.hits == 0 and not _same(ra, rb)
    assert _same(ra, simulate_batch([rnd(1)]).raw)


def test_a_full_memo_starts_again_empty():
    cases = [_centre(18.0 + i) for i in range(5)]
    m = SimulationMemo(max_entries=3)
    m.simulate(cases[:3])
    assert len(m) == 3
    got = m.simulate(cases[3:])
    assert len(m) == 2 and _same(got.raw, simulate_batch(cases[3:]).raw)


@pytest.mark.parametrize("value", ["0", "off", "False"])
def test_cdpr_tmd_memo_0_runs_every_batch_whole(monkeypatch, value):
    monkeypatch.setenv("CDPR_TMD_MEMO", value)
    assert not memo_mod.enabled()
    calls = []
    monkeypatch.setattr(memo_mod.MEMO, "simulate", lambda *a, **k: calls.append(1))
    cases = [Case.paper()]
    got = runner.run_batch(cases)
    assert not calls and _same(got.raw, simulate_batch(cases).raw)


def test_run_batch_and_run_cases_go_through_the_memo(monkeypatch):
    monkeypatch.delenv("CDPR_TMD_MEMO", raising=False)
    fresh = SimulationMemo()
    monkeypatch.setattr(runner, "MEMO", fresh)
    cases = [_centre(18.0 + i) for i in range(3)]
    want = simulate_batch(cases).raw
    assert _same(runner.run_batch(cases).raw, want) and fresh.runs == 3
    raw, stats = runner.run_cases(cases, key="k", chunk_size=2)
    assert _same(raw, want) and fresh.runs == 3 and fresh.hits == 3
    assert stats.n_computed == 3  # a study still counts what it asked for


def test_the_key_is_of_the_packed_row_so_a_wider_table_is_another_key():
    # A case packed beside one of more cable entries is padded to their width: another
    # row, another key (a miss, never a wrong hit).
    c = Case.paper()
    assert row_keys(pack([c]))[0] == row_keys(pack([c, c.with_tmd(0.05, 20.0)]))[0]
    wide = pack([c, c.at_pose(0.2, -0.1)])  # packing only: no kernel runs
    assert wide.table.shape[1] > pack([c]).table.shape[1]
    assert row_keys(wide)[0] != row_keys(pack([c]))[0]
