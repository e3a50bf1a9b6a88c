"""Robust optimisation (``optimize.uncertainty``, ``docs/uncertainty.md``): the new
objectives against NumPy, common random numbers, the robust optimum beating the nominal
one on its own objective, and the refusals."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.numerics.engine import simulate_batch
from cdpr_tmd.studies.optimize import Evaluator, aggregate, chance_objective, design_case
from cdpr_tmd.workflows.optimize import problem_from_config, run_optimize

#: A small robust search: 32 samples of the built-in uncertainty (+-5 % TMD, +-20 %
#: payload), a short evolution and one polish round.
ROBUST = ["optimize.uncertainty=true", "optimize.objective=mean_plus_std", "optimize.risk=1.0",
          "uncertainty.samples=32", "optimize.popsize=4", "optimize.generations=3",
          "optimize.polish_rounds=1", "optimize.polish_points=3", "optimize.candidates=2"]  # fmt: skip


def test_objectives_are_the_numpy_aggregates():
    rng = np.random.default_rng(3)
    v = rng.uniform(1, 10, (5, 40))
    assert np.allclose(aggregate(v, "mean_plus_std", risk=2.0), v.mean(1) + 2 * v.std(1))
    assert np.allclose(aggregate(v, "quantile", quantile=0.75), np.quantile(v, 0.75, axis=1))
    p = problem_from_config(load_config(overrides=["optimize.objective=chance",
                                                   "uncertainty.settling_spec=5"], warn=None))  # fmt: skip
    mass = np.array([0.05, 0.06, 0.07, 0.08, 0.09])
    f = chance_objective(p, v, mass)
    ok = np.mean(v <= 5.0, axis=1) >= p.confidence
    assert np.array_equal(f[ok], mass[ok]) and np.all(f[~ok] > p.mass_cap)


@pytest.mark.slow  # 96 simulations and their cases: seconds on a busy machine
def test_every_candidate_meets_the_same_samples():
    p = problem_from_config(load_config(overrides=ROBUST, warn=None))
    assert len(p.scenarios) == 32 and p.tmd_factors.shape == (32, 3)
    assert np.all(np.abs(p.tmd_factors - 1) <= 0.05 + 1e-12)
    ev = Evaluator(p)
    a, b = np.array([0.05, 15.0, 0.3]), np.array([0.06, 18.0, 0.2])
    ca, cb = ev._designs(a[None]), ev._designs(b[None])
    for x, y, f in zip(ca, cb, p.tmd_factors, strict=True):
        assert x.platform_mass == y.platform_mass  # the scenario does not depend on the design
        assert x.tmd.stiffness == pytest.approx(a[1] * f[1], rel=1e-15)
        assert y.tmd.mass == pytest.approx(b[0] * f[0], rel=1e-15)
    # The same design twice in a population: the same values (no noise between them).
    e = ev(np.array([a, b, a]))
    assert e.objective[0] == e.objective[2]


@pytest.mark.slow  # a few thousand simulations
def test_the_robust_optimum_beats_the_nominal_one_on_its_own_objective():
    cfg = load_config(overrides=ROBUST, warn=None)
    ds = run_optimize(cfg)
    obj = dict(zip(ds["uncertain_design"].values, ds["uncertain_objective"].values, strict=True))
    assert obj["robust"] <= obj["nominal"]
    # The nominal optimum's robust objective, recomputed apart on the same samples.
    p = problem_from_config(cfg)
    t_nom = ds["uncertain_tmd"].values[0]
    cases = [design_case(c, t_nom * f) for c, f in zip(p.scenarios, p.tmd_factors, strict=True)]
    t = simulate_batch(cases).settling_time
    assert np.isfinite(t).all()
    assert obj["nominal"] == pytest.approx(t.mean() + t.std(), rel=1e-12)
    assert ds["uncertain_p_spec"].values[1] >= 0 and ds.attrs["uncertain_samples"] == 32


@pytest.mark.parametrize(
    ("sets", "named"),
    [
        (["optimize.objective=pose"], "optimize.objective"),
        (["optimize.tmd_count=2"], "optimize.tmd_count"),
        (['uncertainty.distributions={"tmd.stiffness" = {kind = "uniform", low = 20, '
          'high = 24}}'], 'uncertainty.distributions."tmd.stiffness"'),
        # "chance" compares the metric with a time (uncertainty.settling_spec, s).
        (["optimize.objective=chance", "optimize.metric=peak_frf"], "optimize.objective"),
    ],
)  # fmt: skip
def test_bad_robust_problems_are_refused_naming_the_key(sets, named, capsys):
    cfg = load_config(overrides=[*ROBUST, *sets], warn=None)
    with pytest.raises(ConfigError) as e:
        problem_from_config(cfg)
    assert e.value.key == named
    args = [a for s in [*ROBUST, *sets] for a in ("--set", s)]
    assert main(["optimize", "--quiet", *args]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if "warning" not in ln]
    assert len(err) == 1 and named in err[0] and "Traceback" not in err[0]
