"""``cdpr-tmd tmds`` (one TMD against two of the same total mass over the workspace)
and ``optimize`` with several TMDs, on reduced grids and budgets."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cdpr_tmd import Case
from cdpr_tmd.catalog import RunContext, open_results
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.config.grids import several_tmds_study_size
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.linear import den_hartog, linear_parameters
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.studies.optimize import Problem, design_case, linear_stroke, optimize_tmd
from cdpr_tmd.studies.several_tmds import den_hartog_at, design_summary
from cdpr_tmd.workflows.driver import run_study

SMALL = ["workspace.nx=3", "workspace.ny=3", "optimize.nx=2", "optimize.ny=2",
         "optimize.popsize=4", "optimize.generations=2", "optimize.polish_rounds=1",
         "optimize.polish_points=3", "optimize.candidates=2"]  # fmt: skip


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("tmds")
    cfg = load_config(overrides=SMALL)
    return cfg, out, run_study("tmds", cfg, RunContext(Path(out), quiet=True))


@pytest.mark.slow
def test_study_file_designs_and_reuse(study):
    cfg, out, s = study
    assert 0 < s["n_computed"] <= several_tmds_study_size(cfg)
    ds = open_results(s["file"], "tmds")
    assert ds["settling_time"].attrs["units"] == "s"
    assert design_summary(ds)["designs"] == s["designs"]
    d = s["designs"]
    assert [len(d[n]["tmds"]) for n in d] == [1, 2, 1, 2]
    for n in d:  # every design has the same total mass
        assert sum(t["mass"] for t in d[n]["tmds"]) == pytest.approx(0.057, rel=1e-12)
    # The Den Hartog designs are Den Hartog's tunings at the pose and at the corner.
    case = Case.paper().without_tmd()
    for t, (x, y), m in zip(d["two_den_hartog"]["tmds"], (s["pose"], s["corner"]),
                            (0.0285, 0.0285), strict=True):  # fmt: skip
        lp = linear_parameters(case.at_pose(x, y))
        assert t["stiffness"] == pytest.approx(den_hartog(lp.m_e, lp.k_e, m).stiffness)
    # The maps are the engine's settling times of each design (spot check a corner).
    i = 3
    tm = ds["design_tmd"].values[i]
    x, y = float(ds["x"].values[-1]), float(ds["y"].values[0])
    r = simulate(design_case(Case.paper().at_pose(x, y), tm))
    assert ds["settling_time"].values[i, 0, -1] == r.settling_time
    # Every TMD design settles far sooner than no TMD.
    assert np.all(ds["reduction_percent"].values > 50.0)
    assert any(p.endswith("several_tmds.png") for p in s["figures"])
    assert "two TMDs" in Path(s["report"]).read_text()
    again = run_study("tmds", cfg, RunContext(Path(out), quiet=True))
    assert again["n_computed"] == 0 and again["designs"] == s["designs"]


@pytest.mark.slow
def test_robust_two_tmds_not_worse_than_its_own_search_start():
    """The two-TMD search's worst case over its pose grid is what it reports."""
    case = Case.paper()
    poses = ((0.0, 0.0), (0.375, -0.375))
    lo = np.array([0.0285, 2.0, 0.02])
    hi = np.array([0.0285, 40.0, 1.0])
    p = Problem(case, poses, "worst", "settling", lo, hi, 0.5, n_tmds=2)
    r = optimize_tmd(p, popsize=4, generations=2, polish_points=3, polish_rounds=1, candidates=2)
    assert r.tmd.shape == (6,)
    worst = max(simulate(design_case(case.at_pose(*q), r.tmd)).settling_time for q in poses)
    assert worst == pytest.approx(r.objective, rel=1e-12)


@pytest.mark.slow
def test_robust_search_is_never_worse_than_a_seed_outside_its_box():
    """Issue 15, class 5: the robust box does not scale with the TMD's mass, so it can
    miss Den Hartog's design entirely; given as a seed, that design competes (and the
    polish may start from it), so the search returns nothing worse."""
    case = Case.paper()
    poses = ((0.0, 0.0), (0.2, -0.2))
    dh = den_hartog_at(case, 0.057)
    lo = np.array([0.057, 1.0, 0.01])
    hi = np.array([0.057, 2.0, 0.02])  # far below Den Hartog's 16 N/m, 0.27 N s/m
    p = Problem(case, poses, "worst", "settling", lo, hi, 0.5)
    worst_dh = max(simulate(design_case(case.at_pose(*q), dh)).settling_time for q in poses)
    r = optimize_tmd(p, popsize=4, generations=1, polish_points=3, polish_rounds=1,
                     candidates=2, seeds=dh[None, :])  # fmt: skip
    assert r.objective <= worst_dh * (1 + 1e-12)
    worst = max(simulate(design_case(case.at_pose(*q), r.tmd)).settling_time for q in poses)
    assert worst == pytest.approx(r.objective, rel=1e-12)


def test_heavy_total_mass_warns_once_naming_the_key():
    from cdpr_tmd.catalog.tmds import mass_warnings

    (w,) = mass_warnings(Case.paper(), 1e4)
    assert "tmds.total_mass" in w and "1e+04" in w
    assert mass_warnings(Case.paper(), 0.057) == []


def test_linear_stroke_of_split_tmds_equals_one_tmds():
    case = Case.paper()
    one = np.array([[0.057, 22.6, 0.25]])
    two = np.array([[0.0285, 11.3, 0.125, 0.0285, 11.3, 0.125]])
    padded = np.array([[0.057, 22.6, 0.25, np.nan, np.nan, np.nan]])
    a = linear_stroke(case, one)
    assert linear_stroke(case, two) == pytest.approx(a, rel=1e-9)
    assert linear_stroke(case, padded) == pytest.approx(a, rel=1e-12)


@pytest.mark.slow
def test_optimize_with_two_tmds_cli(tmp_path, capsys):
    args = ["optimize", "--json", "--quiet", "--set", "optimize.tmd_count=2",
            *sum((["--set", s] for s in SMALL[4:]), [])]  # fmt: skip
    assert main(args) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["tmd_count"] == 2 and len(s["tmd"]["mass"]) == 2
    assert sum(s["tmd"]["mass"]) <= 0.06 * 1.0 + 1e-12 or s["objective_value"] >= 1000.0
    # The printed design, given back to simulate, gives the reported settling time.
    sets = [f"tmd.{j}.{k}={s['tmd'][k][j - 1]!r}" for j in (1, 2)
            for k in ("mass", "stiffness", "damping")]  # fmt: skip
    assert main(["simulate", "--json", *sum((["--set", x] for x in sets), [])]) == 0
    sim = json.loads(capsys.readouterr().out)
    assert sim["settling_time"] == s["settling_time"]
    assert main([*args, "--pareto"]) == 2
    assert "optimize.tmd_count" in capsys.readouterr().err


def test_bad_keys_exit_2(tmp_path, capsys):
    for bad, key in (("tmds.total_mass=0", "tmds.total_mass"),
                     ("optimize.tmd_count=4", "optimize.tmd_count"),
                     # a box the model cannot take, refused for tmds as for optimize
                     ("optimize.mass=[1e-300, 0.05]", "optimize.mass")):  # fmt: skip
        assert main(["tmds", "--out", str(tmp_path / "x"), "--quiet", "--set", bad]) == 2
        assert key in capsys.readouterr().err


def test_study_limit():
    cfg = load_config(overrides=["limits.max_simulations=20000"])
    with pytest.raises(ConfigError, match="the tmds study"):
        run_study("tmds", cfg, RunContext(Path("unused"), quiet=True))


@pytest.mark.slow
def test_study_where_nothing_settles(tmp_path):
    cfg = load_config(overrides=[*SMALL, "solver.t_max=0.5"])
    s = run_study("tmds", cfg, RunContext(Path(tmp_path), quiet=True))
    for d in (*s["designs"].values(), s["no_tmd"]):
        assert d["worst"] is None and d["mean"] is None and d["not_settled"] == 9
    assert s["designs"]["one_robust"]["mean_reduction_percent"] is None
    assert "not settled somewhere" in Path(s["report"]).read_text()


def test_map_statistics_and_farthest_corner():
    from cdpr_tmd.studies.workspace import farthest_corner, map_statistics

    xs, ys = np.array([0.0, 0.1, 0.2]), np.array([-0.2, 0.0])
    assert farthest_corner(xs, ys, 0.0, 0.0) == (0.2, -0.2)
    ts = np.array([[1.0, 5.0, 2.0], [3.0, 4.0, 9.0]])
    st = map_statistics(ts, xs, ys, (0.0, 0.0), (0.2, -0.2))
    assert st == {"worst": 9.0, "worst_at": [0.2, 0.0], "mean": pytest.approx(4.0),
                  "at_pose": 3.0, "at_corner": 2.0, "not_settled": 0}  # fmt: skip
    ts[0, 1] = np.nan
    st = map_statistics(ts, xs, ys, (0.1, -0.2), (0.2, -0.2))
    assert st["worst"] is None and st["worst_at"] == [0.2, 0.0] and st["not_settled"] == 1
    assert st["at_pose"] is None and st["mean"] == pytest.approx(19.0 / 5)
