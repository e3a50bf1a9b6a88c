"""TMD design on the frequency response: ``optimize.metric = "peak_frf"``, the peak of
the nonlinear FRF at ``optimize.frf_level`` (H-infinity at an amplitude,
``docs/frequency.md``): the evaluator's numbers are the harmonic balance's, the peak is
refined between the curve's points, the small-force optimum is Den Hartog's tuning, and
bad input names its key."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdpr_tmd import Case
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.tunings import den_hartog_tuning, optimal_tuning, peak_receptance
from cdpr_tmd.studies.frequency import FrequencyGrid, curve_peak, nonlinear_curve, peak_frf
from cdpr_tmd.studies.optimize import Evaluator, Problem, optimize_tmd
from cdpr_tmd.workflows.optimize import problem_from_config

#: A cheap FRF: one harmonic is the linear limit's whole response; 2-3.5 Hz holds both
#: peaks of a tuned TMD on the paper's robot (2.8 Hz alone).
GRID = FrequencyGrid((1e-4,), 2.0, 3.5, harmonics=1, step=0.1)
DESIGNS = np.array([[0.057, 22.6, 0.25], [0.057, 16.0, 0.27], [0.05, 15.0, 0.4]])


def problem(level: float, grid: FrequencyGrid = GRID, **kw) -> Problem:
    case = Case.paper()
    lo, hi = kw.pop("box", (np.array([0.057, 10.0, 0.05]), np.array([0.057, 30.0, 1.0])))
    return Problem(case, ((case.x, case.y),), "pose", "peak_frf", lo, hi, max_stroke=1.0,
                   frf_level=level, frf_grid=grid, **kw)  # fmt: skip


def test_evaluator_gives_each_design_its_frf_peak():
    p = problem(0.02, FrequencyGrid((0.02,), 2.0, 3.5, harmonics=1, step=0.2))
    e = Evaluator(p)(DESIGNS)
    assert p.unit == "m"
    for t, obj in zip(DESIGNS, e.objective, strict=True):
        want, _ = peak_frf(Case.paper().with_tmd(*t), 0.02, p.frf_grid)
        assert obj == want  # the same harmonic balance, bit for bit
    assert len(set(e.objective.tolist())) == 3 and np.all(e.objective > 0)
    # the engine's settling times come beside it (reported, not minimised)
    assert np.all(np.isfinite(e.settling_time))


def test_small_force_peak_is_the_linear_h_infinity_norm():
    # At 1e-4 N the cables are linear: the peak per newton is the linearised receptance's
    # largest value (model/tunings.py's exact one) for each design.
    e = Evaluator(problem(1e-4))(DESIGNS)
    lp = linear_parameters(Case.paper())
    for t, obj in zip(DESIGNS, e.objective, strict=True):
        lin, _ = peak_receptance(lp.with_tmd(*t))
        assert obj / 1e-4 == pytest.approx(lin, rel=2e-4)


def test_curve_peak_refines_between_points():
    # A resonance 1 / sqrt((1 - r^2)^2 + (2 z r)^2) sampled coarsely: the parabola's
    # vertex is nearer the true peak than the largest sample.
    z = 0.05
    r = np.linspace(0.8, 1.2, 23)
    a = 1.0 / np.sqrt((1 - r**2) ** 2 + (2 * z * r) ** 2)
    true = 1.0 / (2 * z * math.sqrt(1 - z**2))
    peak, at = curve_peak(r, a)
    assert abs(peak - true) < 0.2 * abs(a.max() - true)
    assert at == pytest.approx(math.sqrt(1 - 2 * z**2), abs=2e-3)
    # a fold between the neighbours (the curve turns back in frequency): left as sampled
    s = np.linspace(-1.0, 1.0, 16)
    f, amp = 1.0 - 0.1 * s**2, 2.0 - 0.5 * (s - 0.02) ** 2  # turns at s = 0
    assert curve_peak(f, amp) == (amp.max(), f[np.argmax(amp)])
    # so is an end
    assert curve_peak(np.array([1.0, 2.0]), np.array([3.0, 1.0])) == (3.0, 1.0)


def test_frf_without_stability_has_the_same_amplitudes():
    case = Case.paper()
    g = FrequencyGrid((0.05,), 2.0, 3.5, harmonics=3, step=0.2)
    a = nonlinear_curve(case, 0.05, g)
    b = nonlinear_curve(case, 0.05, g, stability=False)
    assert np.array_equal(a.amplitude, b.amplitude)
    assert np.array_equal(a.frequency_hz, b.frequency_hz)
    assert a.stable.any() and not b.stable.any() and b.floquet.size == 0


def test_problem_needs_a_level_and_a_grid():
    case = Case.paper()
    box = (np.array([0.057, 10.0, 0.05]), np.array([0.057, 30.0, 1.0]))
    with pytest.raises(ValueError, match="frf_level"):
        Problem(case, ((0.0, 0.0),), "pose", "peak_frf", *box, max_stroke=1.0)
    with pytest.raises(ValueError, match="frf_level"):
        Problem(case, ((0.0, 0.0),), "pose", "peak_frf", *box, max_stroke=1.0,
                frf_level=0.0, frf_grid=GRID)  # fmt: skip


def test_config_gives_the_level_and_the_frequency_grid():
    cfg = load_config(None, ["optimize.metric=peak_frf", "optimize.frf_level=0.07",
                             "frequency.frequency_start=2.1", "frequency.harmonics=3"],
                      warn=None)  # fmt: skip
    p = problem_from_config(cfg)
    assert p.frf_level == 0.07 and p.unit == "m"
    assert p.frf_grid.frequency_start == 2.1 and p.frf_grid.harmonics == 3
    # another metric's problem has none (its study keys unchanged)
    q = problem_from_config(load_config(None, [], warn=None))
    assert q.frf_level == 0.0 and q.frf_grid is None
    cfg["frequency"]["frequency_end"] = 2.0
    with pytest.raises(ConfigError) as err:
        problem_from_config(cfg)
    assert err.value.key == "frequency.frequency_end"


@pytest.mark.parametrize("value", ["0", "-0.1", "2e6"])
def test_cli_refuses_a_bad_level_naming_the_key(capsys, value):
    rc = main(["optimize", "--set", "optimize.metric=peak_frf", "--set",
               f"optimize.frf_level={value}"])  # fmt: skip
    out, err = capsys.readouterr()
    assert rc == 2 and "optimize.frf_level" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and "(0, 1e6] N" in err


@pytest.mark.slow  # about 280 harmonic-balance curves (40 s)
def test_small_force_optimum_is_den_hartog():
    # Minimising the FRF peak at 1e-4 N (no seed: the search finds it) lands on the
    # linear H-infinity tuning: within 1 % of Den Hartog's stiffness and 10 % of his
    # damping (his formulas neglect the platform's own damping, b_e = 0.048 N s/m: the
    # exact optimum differs from them by 0.1 % and 0.4 %), its peak between the exact
    # H-infinity optimum's (less 2e-4 for the harmonic balance's one harmonic and the
    # sampled curve) and Den Hartog's.  Measured: k_a 16.017 N/m (Den Hartog 16.033),
    # b_a 0.2779 N s/m (0.2719), peak 0.018897 m/N (exact 0.018875, Den Hartog 0.018920).
    p = problem(1e-4)
    r = optimize_tmd(p, popsize=6, generations=10, seed=3, polish_rounds=6, candidates=1)
    lp = linear_parameters(Case.paper())
    dh = den_hartog_tuning(lp.m_e, lp.k_e, 0.057)
    exact = optimal_tuning(lp.with_tmd(0.057, dh.stiffness, dh.damping), "h_infinity")
    assert r.tmd[1] == pytest.approx(dh.stiffness, rel=0.01)
    assert r.tmd[2] == pytest.approx(dh.damping, rel=0.10)
    dh_peak = peak_receptance(lp.with_tmd(0.057, dh.stiffness, dh.damping))[0]
    assert exact.value * (1 - 2e-4) <= r.objective / 1e-4 <= dh_peak


@pytest.mark.slow  # about 60 harmonic-balance curves
def test_peak_frf_search_is_deterministic_for_a_seed():
    p = problem(0.05, FrequencyGrid((0.05,), 2.0, 3.5, harmonics=3, step=0.2))
    runs = [optimize_tmd(p, popsize=4, generations=2, seed=7, polish_rounds=1,
                         polish_points=3, candidates=1) for _ in range(2)]  # fmt: skip
    assert np.array_equal(runs[0].tmd, runs[1].tmd)
    assert np.array_equal(runs[0].history, runs[1].history)
