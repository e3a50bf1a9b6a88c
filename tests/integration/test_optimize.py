"""``cdpr-tmd optimize`` on reduced budgets (seconds each): it beats the sweep's grid
optimum when b_a is free, ``simulate --set`` of the printed values reproduces its
settling time exactly, the mass-ratio and stroke constraints hold, seeds reproduce runs,
the results file / figures / report, and bad input exits 2."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.linalg import expm

from cdpr_tmd import Case
from cdpr_tmd.catalog import open_results
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.config.grids import optimize_study_size
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.studies.optimize import (
    Problem,
    _monotone_front,
    aggregate,
    exact_stroke,
    linear_stroke,
    optimize_tmd,
)
from cdpr_tmd.workflows.optimize import run_optimize, summary_from_dataset

#: A reduced search around the useful region: 24 candidates x 9 batches, 2 polish grids.
SMALL = [
    "optimize.mass=[0.05, 0.06]", "optimize.stiffness=[10.0, 30.0]",
    "optimize.damping=[0.1, 1.0]", "optimize.popsize=8", "optimize.generations=8",
    "optimize.polish_points=3", "optimize.polish_rounds=2", "optimize.candidates=3",
]  # fmt: skip
#: Robust study and front on tiny grids.
TINY_GRIDS = [
    "workspace.nx=3", "workspace.ny=3", "optimize.nx=2", "optimize.ny=2",
    "optimize.pareto_population=8", "optimize.pareto_generations=2",
    "optimize.popsize=4", "optimize.generations=2", "optimize.polish_rounds=1",
    "sweep.mass_step=0.02", "sweep.stiffness_step=4.0",
]  # fmt: skip


def _sets(items):
    return sum((["--set", s] for s in items), [])


def _run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.slow
def test_optimize_beats_the_sweep_optimum_and_simulate_reproduces_it(capsys):
    d = _run_json(capsys, ["optimize", "--json", "--quiet", *_sets(SMALL)])
    for key in ("tmd", "objective", "metric", "settling_time", "stroke", "n_simulations",
                "comparison"):  # fmt: skip
        assert key in d, key
    assert d["objective"] == "pose" and d["metric"] == "settling"
    cmp = d["comparison"]
    assert set(cmp) == {"optimum", "paper_tmd", "sweep_optimum", "den_hartog", "h2", "max_decay"}
    for c in cmp.values():
        assert {"settling_time", "certified_time", "stroke", "mass", "stiffness"} <= set(c)
    # b_a free beats the paper's grid optimum (fixed b_a) at its pose, and the rest.
    assert d["settling_time"] < cmp["sweep_optimum"]["settling_time"]
    assert d["settling_time"] < cmp["paper_tmd"]["settling_time"]
    for name in ("den_hartog", "h2", "max_decay"):
        assert d["settling_time"] < cmp[name]["settling_time"], name
    assert cmp["paper_tmd"]["mass"] == 0.057 and cmp["paper_tmd"]["stiffness"] == 22.6
    assert cmp["sweep_optimum"]["damping"] == Case.paper().tmd.damping
    # The closed forms are at the optimum's mass.
    assert cmp["den_hartog"]["mass"] == d["tmd"]["mass"]
    # simulate --set with the values as printed (repr, through JSON) gives the same time.
    t = d["tmd"]
    sim = _run_json(capsys, ["simulate", "--json", "--set", f"tmd.mass={t['mass']!r}",
                             "--set", f"tmd.stiffness={t['stiffness']!r}",
                             "--set", f"tmd.damping={t['damping']!r}"])  # fmt: skip
    assert sim["settling_time"] == d["settling_time"]
    assert sim["certified_time"] == d["certified_time"]
    assert cmp["optimum"]["settling_time"] == d["settling_time"]
    # The text output prints the same values, with repr.
    assert main(["optimize", "--quiet", *_sets(SMALL)]) == 0
    out = capsys.readouterr().out
    assert f"--set tmd.mass={t['mass']!r}" in out and f"tmd.damping={t['damping']!r}" in out


@pytest.mark.slow
def test_constraints_are_respected():
    cfg = load_config(overrides=[*SMALL, "optimize.mass=[0.01, 0.06]",
                                 "optimize.max_mass_ratio=0.03", "optimize.max_stroke=0.08"])  # fmt: skip
    ds = run_optimize(cfg, sweep={"optimum_mass": None})
    s = summary_from_dataset(ds)
    assert s["tmd"]["mass"] <= 0.03 * Case.paper().platform_mass
    assert s["mass_ratio"] <= 0.03
    assert s["stroke_ok"] and s["stroke"] <= 0.08
    # The stroke reported is the exact one of the optimum, measured anew.
    case = Case.paper().with_tmd(s["tmd"]["mass"], s["tmd"]["stiffness"], s["tmd"]["damping"])
    assert exact_stroke(case) == s["stroke"]
    # The unconstrained optimum of the same search has a larger stroke than allowed here.
    free = summary_from_dataset(run_optimize(
        load_config(overrides=[*SMALL, "optimize.mass=[0.01, 0.06]",
                               "optimize.max_mass_ratio=0.03"]), sweep={"optimum_mass": None}))  # fmt: skip
    assert free["stroke"] > 0.08
    assert free["settling_time"] <= s["settling_time"]


@pytest.mark.slow
def test_seed_makes_runs_reproducible():
    case = Case.paper()
    p = Problem(case, ((0.0, 0.0),), "pose", "settling", np.array([0.05, 10.0, 0.1]),
                np.array([0.06, 30.0, 1.0]), 0.5)  # fmt: skip
    kw = {"popsize": 5, "generations": 3, "polish_points": 3, "polish_rounds": 1,
          "candidates": 2}  # fmt: skip
    a = optimize_tmd(p, seed=7, **kw)
    b = optimize_tmd(p, seed=7, **kw)
    c = optimize_tmd(p, seed=8, **kw)
    assert np.array_equal(a.tmd, b.tmd) and a.objective == b.objective
    assert np.array_equal(a.history, b.history)
    assert not np.array_equal(a.tmd, c.tmd)
    # Counted: (3 generations + initial) x 15 candidates + one 3^3 grid + 2 trajectories.
    assert a.n_evaluations == 4 * 15 + 27
    assert a.n_simulations == a.n_evaluations + 2


@pytest.mark.slow
def test_fixed_parameters_and_certified_metric():
    cfg = load_config(overrides=[*SMALL, "optimize.mass=0.055", "optimize.metric=certified"])
    ds = run_optimize(cfg, sweep={"optimum_mass": None})
    s = summary_from_dataset(ds)
    assert s["tmd"]["mass"] == 0.055 and s["metric"] == "certified"
    assert s["bounds"]["mass"] == [0.055, 0.055]
    # The certified time bounds the settling time from above; the objective is it.
    assert s["certified_time"] >= s["settling_time"]
    assert s["objective_value"] == s["certified_time"]


def test_linear_stroke_is_the_linear_impulse_response():
    case = Case.paper()
    lp = linear_parameters(case)
    tmd = np.array([[0.057, 16.0, 0.27], [0.03, 9.0, 0.05]])
    got = linear_stroke(case, tmd)
    t = np.linspace(0.0, 12 * 2 * math.pi / lp.natural_frequency(), 1601)
    for (m, k, b), g in zip(tmd, got, strict=True):
        # Independent of the eigen-decomposition: one matrix exponential per time step.
        step = expm(lp.with_tmd(m, k, b).state_matrix() * (t[1] - t[0]))
        x = np.array([0.0, case.excitation.impulse / lp.m_e, 0.0, 0.0])
        ref = 0.0
        for _ in t:
            ref = max(ref, abs(x[2] - x[0]))
            x = step @ x
        assert g == pytest.approx(ref, rel=3e-3)


def test_aggregate_and_front():
    v = np.array([[1.0, 2.0, 3.0, 10.0]])
    assert aggregate(v, "pose")[0] == 1.0
    assert aggregate(v, "mean")[0] == 4.0
    assert aggregate(v, "worst")[0] == 10.0
    assert aggregate(v, "p90")[0] == pytest.approx(np.percentile(v[0], 90))
    mass = np.array([0.01, 0.01 * (1 + 1e-9), 0.02, 0.03, 0.04])
    obj = np.array([9.0, 5.0, 6.0, 3.0, 1.0])
    assert _monotone_front(mass, obj).tolist() == [1, 3, 4]


@pytest.mark.slow
def test_out_writes_file_figures_report_and_reuses(tmp_path, capsys):
    out = tmp_path / "opt"
    argv = ["optimize", "--json", "--quiet", "--out", str(out), "--pareto",
            *_sets(SMALL), *_sets(TINY_GRIDS)]  # fmt: skip
    d = _run_json(capsys, argv)
    assert d["n_computed"] > 0
    ds = open_results(out / "optimize.nc", "optimize")
    assert ds.attrs["robust"] == 1 and ds.attrs["pareto"] == 1
    assert ds["workspace_settling_time"].shape == (2, 3, 3)
    assert ds["detuning_worst"].shape == (2, 5, 5)
    rob = d["robust"]["designs"]
    assert set(rob) == {"pose_optimal", "workspace_robust"}
    # Each design is best at its own objective (the robust one over its pose grid).
    assert rob["workspace_robust"]["own_objective"] <= max(
        ds["detuning_worst"].values[0, 2, 2], rob["pose_optimal"]["own_objective"]
    )
    assert rob["pose_optimal"]["detuning"][0]["pose_time_worst"] == d["settling_time"]
    assert d["pareto"] and all(p["mass_ratio"] <= 0.06 for p in d["pareto"])
    objs = [p["objective"] for p in d["pareto"]]
    assert objs == sorted(objs, reverse=True)  # heavier TMDs settle sooner on the front
    for stem in ("optimize_convergence", "optimize_comparison", "optimize_workspace",
                 "optimize_detuning", "optimize_pareto"):  # fmt: skip
        assert (out / f"{stem}.png").is_file(), stem
    md = (out / "optimize.md").read_text(encoding="utf-8")
    assert "Detuning" in md and "workspace-robust" in md and "Pareto front" in md
    assert repr(d["tmd"]["mass"]) in md
    assert (out / "optimize.html").is_file()
    again = _run_json(capsys, argv)
    assert again["n_computed"] == 0 and again["tmd"] == d["tmd"]
    # plot redraws the figures from the file.
    assert main(["plot", str(out / "optimize.nc"), "--json"]) == 0
    assert any("optimize_pareto" in p for p in json.loads(capsys.readouterr().out)["figures"])


@pytest.mark.parametrize(
    ("item", "key"),
    [
        ("optimize.mass=[0.2, 0.1]", "optimize.mass"),
        ("optimize.mass=[0.1, 0.2]", "optimize.mass"),  # above max_mass_ratio x m_e
        ("optimize.damping=[0, 1]", "optimize.damping"),
        ("optimize.stiffness=[1, 2, 3]", "optimize.stiffness"),
        ('optimize.objective="median"', "optimize.objective"),
        ('optimize.metric="fast"', "optimize.metric"),
        ("optimize.nx=1", "optimize.nx"),
        ("limits.max_simulations=3000", "optimize.popsize"),
    ],
)
def test_bad_input_exits_2(capsys, item, key):
    rc = main(["optimize", "--set", item])
    out, err = capsys.readouterr()
    assert rc == 2 and out == ""
    assert err.startswith("cdpr-tmd: error: ") and len(err.strip().splitlines()) == 1, err
    assert key in err


def test_pareto_needs_a_free_mass(capsys):
    rc = main(["optimize", "--pareto", "--set", "optimize.mass=0.05"])
    assert rc == 2 and "optimize.mass" in capsys.readouterr().err


def test_study_size_counts_every_part():
    cfg = load_config()
    parts = optimize_study_size(cfg)
    o = cfg["optimize"]
    one = o["popsize"] * 3 * (o["generations"] + 1) + o["polish_rounds"] * o["polish_points"] ** 3
    assert parts["search"] == one + o["candidates"]
    assert parts["total"] == sum(v for k, v in parts.items() if k != "total")
