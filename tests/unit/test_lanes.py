"""The kernels' shared rare paths (numerics/lanes.py): each function against the
per-state formula the generated code wrote out, and one compiled signature for every
model."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from cdpr_tmd import Case, Excitation
from cdpr_tmd.numerics import kernel_support as ks
from cdpr_tmd.numerics import lanes
from cdpr_tmd.numerics.dopri5 import C2, C3, C4, C5
from cdpr_tmd.numerics.dopri5 import P as DP
from cdpr_tmd.numerics.engine import pack, simulate
from cdpr_tmd.numerics.settling import reentry, step_max_abs
from cdpr_tmd.numerics.status import (
    BAND_ABSOLUTE,
    BAND_RELATIVE,
    FORCE_HALF_SINE,
    FORCE_HARMONIC,
    O_E_END,
    O_LAST_REENTRY,
    O_SETTLING,
    O_STATUS,
    O_T_CERTIFIED,
    O_T_END,
    Status,
)

ML = lanes.MAX_LANES
NS, RY, RF, RK, RD = 3, 4, 7, 10, 28  # a made-up layout of V: 3 states
W = 5  # the lane


def _lane_array(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(RD + NS + 2) * ML)


def _fma(a: float, b: float, c: float) -> float:
    """``a * b + c`` rounded once (exact rational arithmetic, then one rounding)."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


def _q_formula(V: np.ndarray, j: int) -> tuple[float, ...]:
    """q_r = sum_s P[s, r] k_s, term by term in stage order, each term added by a fused
    multiply-add (the generated trial step's chain, ``codegen._lin``)."""
    k = {1: V[(RF + j) * ML + W]}
    for s in range(2, 8):
        k[s] = V[(RK + (s - 2) * NS + j) * ML + W]
    q = [float(DP[0, 0]) * k[1]]
    for r in range(1, 4):
        acc = float(DP[0, r]) * k[1]
        for s in (3, 4, 5, 6, 7):
            acc = _fma(float(DP[s - 1, r]), float(k[s]), acc)
        q.append(acc)
    return tuple(q)


def _dense(y: float, q: tuple[float, ...], h: float, x: float) -> float:
    return y + h * x * (q[0] + x * (q[1] + x * (q[2] + x * q[3])))


def test_the_slot_names_are_the_slot_numbers():
    for prefix, names in (("S_", lanes.S_FIELDS), ("I_", lanes.I_FIELDS)):
        assert [getattr(lanes, prefix + n) for n in names] == list(range(len(names)))
    assert (lanes.N_SF, lanes.N_SI) == (len(lanes.S_FIELDS), len(lanes.I_FIELDS))


def test_dense_row_is_the_interpolant_bit_for_bit():
    V = _lane_array(1)
    for j in range(NS):
        q = lanes.dense_row(V, W, NS, RF, RK, j)
        assert q == _q_formula(V, j)
        # and it is K^T P (the dense output's definition), to rounding
        k = np.array([V[(RF + j) * ML + W]] + [V[(RK + s * NS + j) * ML + W] for s in range(6)])
        np.testing.assert_allclose(q, k @ DP, rtol=1e-12, atol=1e-12)


def test_sample_lane_writes_every_state_at_the_times_in_the_step():
    V = _lane_array(2)
    S = np.zeros((ML, lanes.N_SF))
    I = np.zeros((ML, lanes.N_SI), dtype=np.int64)
    I[W, lanes.I_ROW] = 1
    I[W, lanes.I_IEV] = 1  # the first sample time was taken by an earlier step
    TEV = np.array([0.0, 0.3, 0.45, 0.5, 0.9])
    YEV = np.full((2, TEV.size, NS), np.nan)
    t, h = 0.25, 0.3
    lanes.sample_lane(W, V, I, t, h, 0.5, TEV, YEV, NS, RY, RF, RK)
    assert I[W, lanes.I_IEV] == 4  # 0.3, 0.45 and 0.5 (<= t_new) taken, 0.9 not
    for j in range(NS):
        q = _q_formula(V, j)
        y = V[(RY + j) * ML + W]
        for iev in (1, 2, 3):
            assert YEV[1, iev, j] == _dense(y, q, h, (TEV[iev] - t) / h)
    assert np.isnan(YEV[1, [0, 4]]).all() and np.isnan(YEV[0]).all()
    assert not S.any()


def test_dense_state_writes_the_interpolated_state_to_the_scratch_rows():
    V = _lane_array(3)
    before = V.copy()
    h, x = 0.02, 0.37
    lanes.dense_state(V, W, h, x, NS, RY, RF, RK, RD)
    for j in range(NS):
        expect = _dense(before[(RY + j) * ML + W], _q_formula(before, j), h, x)
        assert V[(RD + j) * ML + W] == expect
    changed = np.flatnonzero(V != before)
    assert set(changed) <= {(RD + j) * ML + W for j in range(NS)}


def test_extremum_is_step_max_abs():
    for q in ((1.0, -2.5, 0.8, 0.1), (0.3, 0.2, 0.1, 0.0), (-1.0, 3.0, -1.5, 0.2)):
        assert lanes.extremum(0.1, -0.05, q, 0.01) == step_max_abs(0.1, -0.05, q, 0.01)


def _finish_inputs(state: tuple[float, ...], status: int, outside: int):
    V = _lane_array(4)
    for j, v in enumerate(state):
        V[(RY + j) * ML + W] = v
    V[0 * ML + W] = 7.5  # t_end
    S = np.zeros((ML, lanes.N_SF))
    I = np.zeros((ML, lanes.N_SI), dtype=np.int64)
    I[W, lanes.I_ROW] = 2
    I[W, lanes.I_STATUS] = status
    I[W, lanes.I_OUTSIDE] = outside
    q = (-0.5, 0.1, 0.0, 0.0)  # from RY to RYN over RH: sum(q) = -0.4
    for name, v in (("RT", 3.0), ("RH", 0.01), ("RY", 0.012), ("RYN", 0.008), ("RQ0", q[0]),
                    ("RQ1", q[1]), ("RQ2", q[2]), ("RQ3", q[3]), ("RBAND", 0.01),
                    ("TCERT", 3.2), ("PEAK", 0.2), ("E0", 1.5)):  # fmt: skip
        S[W, getattr(lanes, "S_" + name)] = v
    return V, S, I, q


def test_finish_lane_writes_the_row_and_the_last_reentry():
    V, S, I, q = _finish_inputs((0.001, -0.002, 0.0), Status.SETTLED.value, 0)
    OUT = np.full((3, 13), -1.0)
    YEND = np.zeros((3, NS))
    lanes.finish_lane(W, V, S, I, OUT, YEND, 0.25, NS, RY, 0)
    np.testing.assert_array_equal(YEND[2], [0.001, -0.002, 0.0])
    _, xm = step_max_abs(0.012, 0.008, q, 0.01)
    t_re = 3.0 + reentry(0.012, q, 0.01, 0.01, xm) * 0.01
    assert 3.0 < t_re < 3.01
    assert OUT[2, O_STATUS] == Status.SETTLED.value
    assert OUT[2, O_SETTLING] == t_re == OUT[2, O_LAST_REENTRY]
    assert (OUT[2, O_T_END], OUT[2, O_E_END], OUT[2, O_T_CERTIFIED]) == (7.5, 0.25, 3.2)
    assert (OUT[:2] == -1.0).all()


def test_finish_lane_fails_a_nonfinite_state_and_keeps_nan_when_outside():
    V, S, I, _ = _finish_inputs((0.001, math.inf, 0.0), Status.SETTLED.value, 1)
    OUT = np.zeros((3, 13))
    lanes.finish_lane(W, V, S, I, OUT, np.zeros((3, NS)), 0.25, NS, RY, 0)
    assert OUT[2, O_STATUS] == Status.FAILED_NONFINITE.value
    assert np.isnan(OUT[2, [O_SETTLING, O_LAST_REENTRY, O_T_CERTIFIED]]).all()


def _starting_step(y, f0, f1, h0, rtol, atol, t_end):
    """Hairer-Norsett-Wanner II.4 as scipy.integrate (select_initial_step), term by term."""
    sc = [atol + abs(v) * rtol for v in y]
    d1 = math.sqrt(sum((f / s) ** 2 for f, s in zip(f0, sc, strict=True)) / len(y))
    d2 = sum(((a - b) / s) ** 2 for a, b, s in zip(f1, f0, sc, strict=True))
    d2 = math.sqrt(d2 / len(y)) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5)
    return min(100.0 * h0, h1, t_end)


@pytest.mark.parametrize("band_mode", [BAND_RELATIVE, BAND_ABSOLUTE])
def test_load_takes_the_simulation_and_its_starting_step(band_mode):
    case = Case.paper().replace(excitation=Excitation("rectangular", impulse=0.0,
                                                      peak_force=5.0, duration=0.2))  # fmt: skip
    b = pack([case, case])
    b.band_mode[1] = band_mode
    b.band[1] = 0.05 if band_mode == BAND_RELATIVE else 1e-3
    b.y0[1] = [0.02, -0.1, 0.01, 0.3][: b.y0.shape[1]]
    (Y0, P, TAB, FK, FA, FD, FP, FI, FT, FV, FN, HMAX, TMAX, RTOL, ATOL, MAXS, BMODE, BAND,
     ZC, ZF) = (np.ascontiguousarray(a) for a in b.arrays())  # fmt: skip
    ns = Y0.shape[1]
    ry, rf, ryn, rfe = 4, 4 + ns, 4 + 2 * ns, 4 + 3 * ns
    V = np.full((rfe + 6) * ML, np.nan)
    S = np.zeros((ML, lanes.N_SF))
    I = np.zeros((ML, lanes.N_SI), dtype=np.int64)
    fe, zb, vb = lanes.load_begin(W, 1, V, S, I, Y0, FK, FA, FD, FP, FI, FT, FV, FN, HMAX,
                                  TMAX, MAXS, BMODE, BAND, ZC, ZF, 0, ns, ry)  # fmt: skip
    assert (fe, zb, vb) == (5.0, 0.0, 0.0)  # the push at t = 0, a still frame
    np.testing.assert_array_equal(V[(ry + np.arange(ns)) * ML + W], Y0[1])
    assert (S[W, lanes.S_FEND], S[W, lanes.S_TMAX]) == (0.2, TMAX[1])
    assert I[W, lanes.I_ON] == 1 and I[W, lanes.I_ROW] == 1
    f0 = np.linspace(-1.0, 2.0, ns)  # any derivative: the model's is not the point here
    V[(rf + np.arange(ns)) * ML + W] = f0
    rtol, atol = RTOL[1], ATOL[1]
    h0, d1, fe1, _, _ = lanes.initial_h0(W, V, S, I, FT, FV, rtol, atol, ns, ry, rf)
    sc = atol + np.abs(Y0[1]) * rtol
    d0 = math.sqrt(sum((y / s) ** 2 for y, s in zip(Y0[1], sc, strict=True)) / ns)
    d1_ = math.sqrt(sum((f / s) ** 2 for f, s in zip(f0, sc, strict=True)) / ns)
    assert d1 == d1_ and h0 == min(0.01 * d0 / d1_, 0.2) and fe1 == 5.0
    f1 = f0 + 0.5
    V[(ryn + np.arange(ns)) * ML + W] = f1
    h = lanes.initial_h(W, V, S, I, h0, d1, rtol, atol, ns, ry, rf, ryn)
    assert h == pytest.approx(_starting_step(Y0[1], f0, f1, h0, rtol, atol, 0.2), rel=1e-14)
    TEV = np.array([0.0, 0.0, 0.1])
    YEV = np.full((2, 3, ns), np.nan)
    band, peak = lanes.load_end(W, True, V, S, I, TEV, YEV, h, rtol, atol, 0, ns, 0, ry, rfe,
                                0, 0)  # fmt: skip
    assert peak == abs(Y0[1, 0])
    assert band == (BAND[1] * peak if band_mode == BAND_RELATIVE else BAND[1])
    assert I[W, lanes.I_OUTSIDE] == (1 if peak > band else 0)
    np.testing.assert_array_equal(YEV[1, :2], [Y0[1], Y0[1]])  # the samples at t = 0
    assert np.isnan(YEV[1, 2]).all() and I[W, lanes.I_IEV] == 2
    assert list(V[np.arange(4) * ML + W]) == [0.0, h, rtol, atol]
    assert not V[(rfe + np.arange(6)) * ML + W].any()
    assert (I[W, lanes.I_NFEV], I[W, lanes.I_STATUS], I[W, lanes.I_LIVE]) == (2, -1, 1)


@pytest.mark.parametrize("base", [0, 1])
def test_stage_forces_are_the_load_at_the_six_stage_times(base):
    V = np.full(40 * ML, np.nan)
    S = np.zeros((ML, lanes.N_SF))
    I = np.zeros((ML, lanes.N_SI), dtype=np.int64)
    t, h = 0.05, 0.01
    V[0 * ML + W], V[1 * ML + W] = t, h
    I[W, lanes.I_FK] = FORCE_HALF_SINE
    S[W, lanes.S_FA], S[W, lanes.S_FD], S[W, lanes.S_FF] = 5.0, 0.2, 0.2
    I[W, lanes.I_ZK] = FORCE_HARMONIC
    S[W, lanes.S_ZA], S[W, lanes.S_ZP0], S[W, lanes.S_ZP1], S[W, lanes.S_FB] = 2e-3, 20.7, 0.1, 1.0
    FT = np.zeros((1, 2))
    FV = np.zeros((1, 2))
    rfe, rzb, rvb = 4, 10, 16
    lanes.stage_forces(W, V, S, I, FT, FV, base, rfe, rzb, rvb)
    times = [t + c * h for c in (C2, C3, C4, C5)] + [t + h, t + h]
    for s, ts in enumerate(times):
        fe = ks.applied_force(ts, FORCE_HALF_SINE, 5.0, 0.2, True, 0.0, 0.0, 0.0, FT, FV, 0, 2, 0)
        assert V[(rfe + s) * ML + W] == fe[0] == 5.0 * np.sin(np.pi * ts / 0.2)
        zb, vb, _ = ks.base_motion(ts, FORCE_HARMONIC, 2e-3, True, 20.7, 0.1, FT, FV, 0, 2, 0)
        if base:
            assert (V[(rzb + s) * ML + W], V[(rvb + s) * ML + W]) == (zb, vb)
            assert zb == 2e-3 * np.sin(20.7 * ts + 0.1)
    if not base:  # a still frame's rows are not touched
        assert np.isnan(V[rzb * ML :]).all()


def _cells(S, I, TEV, w) -> list[float]:
    """The lane rows' values as the generated code wrote them, field by field."""
    iev = I[w, lanes.I_IEV]
    return [I[w, lanes.I_LIVE], I[w, lanes.I_MAXS], S[w, lanes.S_TMAX], S[w, lanes.S_HMAX],
            I[w, lanes.I_ON], I[w, lanes.I_HIT], S[w, lanes.S_FEND], S[w, lanes.S_BAND],
            S[w, lanes.S_PEAK], TEV[iev] if iev < TEV.shape[0] else np.inf,
            I[w, lanes.I_OUTSIDE], I[w, lanes.I_REJLAST], I[w, lanes.I_NST],
            I[w, lanes.I_NREJ], I[w, lanes.I_NFEV]]  # fmt: skip


@pytest.mark.parametrize("iev", [1, 3])  # a sample time left, none left
def test_lane_rows_copy_the_cells_in_their_order_and_back(iev):
    rng = np.random.default_rng(5)
    S = rng.normal(size=(ML, lanes.N_SF))
    I = rng.integers(0, 1000, size=(ML, lanes.N_SI)).astype(np.int64)
    I[W, lanes.I_IEV] = iev
    TEV = np.array([0.1, 0.2, 0.3])
    row = 6
    n = len(lanes.LANE_ROWS)
    V = _lane_array(1)
    before = V.copy()
    lanes.lane_rows_in(W, V, S, I, TEV, np.int64(row), np.int64(0))
    got = [V[(row + k) * ML + W] for k in range(n)]
    assert got == [float(c) for c in _cells(S, I, TEV, W)]
    changed = np.flatnonzero(V != before)
    assert set(changed) <= {(row + k) * ML + W for k in range(n)}
    # After the scalar path: the cells a new simulation sets are left as they were.
    V2 = before.copy()
    lanes.lane_rows_in(W, V2, S, I, TEV, np.int64(row), np.int64(lanes.FIRST_SCALAR))
    for k in range(n):
        want = before[(row + k) * ML + W] if k < lanes.FIRST_SCALAR else got[k]
        assert V2[(row + k) * ML + W] == want
    # Back: the acceptance's counters and flags into I, as integers.
    for k in range(lanes.FIRST_LANES, n):
        V[(row + k) * ML + W] = 7.0 + k
    I2 = I.copy()
    lanes.lane_rows_out(W, V, I2, np.int64(row))
    slots = (lanes.I_OUTSIDE, lanes.I_REJLAST, lanes.I_NST, lanes.I_NREJ, lanes.I_NFEV)
    assert [I2[W, q] for q in slots] == [7 + k for k in range(lanes.FIRST_LANES, n)]
    others = np.ones_like(I, dtype=bool)
    others[W, list(slots)] = False
    assert np.array_equal(I2[others], I[others])


def _shared_signatures() -> dict[str, tuple]:
    out = {}
    for name in ("extremum", "sample_lane", "dense_state", "finish_lane", "load_begin",
                 "initial_h0", "initial_h", "load_end", "stage_forces", "lane_rows_in",
                 "lane_rows_out"):  # fmt: skip
        d = getattr(lanes, name)
        out[name] = (tuple(d.signatures), sum(d.stats.cache_hits.values()),
                     sum(d.stats.cache_misses.values()))  # fmt: skip
    return out


@pytest.mark.slow  # compiles the linear model's kernel
def test_a_second_model_compiles_no_shared_function_again():
    c = Case.paper()
    simulate(c, t_eval=np.linspace(0.0, 0.5, 11))  # the nonlinear model: every rare path
    first = _shared_signatures()
    simulate(c.replace(model="linear"), t_eval=np.linspace(0.0, 0.5, 11))
    assert _shared_signatures() == first  # no new signature, compiled or loaded
    kernel_sigs = {name: s for name, (s, _, _) in first.items()}
    assert all(len(s) >= 1 for s in kernel_sigs.values())


@pytest.mark.slow  # compiles the paper model's trial step on its own
def test_the_trial_steps_interpolant_is_dense_row_bit_for_bit():
    """The interpolant the trial step stores for the watched state (the peak, the
    extremum, the re-entry) and the one ``dense_row`` forms from the stored stages (the
    samples, the certified time's bisection) are the same chains of fused
    multiply-adds: the same bits."""
    from cdpr_tmd.model.systems import get_system
    from cdpr_tmd.numerics.codegen import _Layout
    from cdpr_tmd.numerics.generated import nonlinear as g

    system = get_system("nonlinear")
    lay = _Layout(system, 1)
    batch = pack([Case.paper()])
    V = np.zeros(g.V_ROWS_c1 * ML)
    rng = np.random.default_rng(5)
    for w in range(4):
        V[lay.H * ML + w] = 10.0 ** rng.uniform(-4, -2)
        V[lay.RTOL * ML + w], V[lay.ATOL * ML + w] = 1e-6, 1e-9
        for j in range(system.n_states):
            V[(lay.Y + j) * ML + w] = rng.normal(scale=1e-3)
            V[(lay.F + j) * ML + w] = rng.normal(scale=1e-2)
        for q in range(system.n_params):
            V[(lay.P + q) * ML + w] = batch.params[0, q]
        for q in range(batch.table.shape[1]):
            V[(lay.TAB + q) * ML + w] = batch.table[0, q]
    g._trial_step_c1(V, 4)
    for w in range(4):
        stored = tuple(float(V[(lay.Q + r) * ML + w]) for r in range(4))
        assert stored == lanes.dense_row(V, w, system.n_states, lay.F, lay.K, system.watched)
