"""Every headline number of the built-in study (README, "What `reproduce` finds") is
unchanged, to the digits the README prints.

Computed as ``cdpr_tmd.workflows.paper.reproduce`` computes them, without the files
and figures: the built-in configuration, the centre sweep on the grid extended to
``sweep.extended_stiffness_max`` (the stated-grid optimum is its sub-grid
``k_a <= sweep.stiffness_max``), the paper's TMD simulated at the centre, and the
workspace map with the extended sweep's optimum TMD, and the classic linear tunings
against the time-domain optimum at the configured TMD mass.  These are *our* numbers; the
paper's own are in ``cdpr_tmd.reference`` and are not what is checked here.

About 3550 simulations: a few seconds once the kernel is compiled.
"""

from __future__ import annotations

import pytest

from cdpr_tmd.config import case_from_config, load_config
from cdpr_tmd.config.grids import sweep_axes, workspace_axes
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.reference import PAPER_OPT_MASS, PAPER_OPT_STIFFNESS
from cdpr_tmd.studies.sweep import run_sweep, sweep_optimum
from cdpr_tmd.studies.workspace import run_workspace, workspace_summary


@pytest.fixture(scope="module")
def study() -> dict:
    cfg = load_config()
    case = case_from_config(cfg)
    masses, stiff = sweep_axes(cfg, extended=True)
    ds, _ = run_sweep(case, masses, stiff)
    extended = sweep_optimum(ds)
    stated = sweep_optimum(ds, stiffness_max=cfg["sweep"]["stiffness_max"])
    paper_tmd = simulate(case.with_tmd(PAPER_OPT_MASS, PAPER_OPT_STIFFNESS))
    xs, ys = workspace_axes(cfg)
    ws, _ = run_workspace(
        case.with_tmd(extended["optimum_mass"], extended["optimum_stiffness"]), xs, ys
    )
    return {
        "cfg": cfg,
        "extended": extended,
        "stated": stated,
        "paper_tmd": paper_tmd,
        "workspace": workspace_summary(ws),
        "grid": (masses.size, stiff.size, xs.size, ys.size),
    }


def fmt(x: float, spec: str) -> str:
    assert x is not None
    return format(x, spec)


@pytest.mark.slow
def test_the_study_is_the_built_in_one(study):
    cfg = study["cfg"]
    assert cfg["sweep"]["stiffness_max"] == 15.0
    assert cfg["sweep"]["extended_stiffness_max"] == 25.0
    assert study["grid"][2:] == (25, 25)  # workspace quadrant IV, 25 x 25
    assert study["extended"]["n_not_settled"] == 0
    assert study["workspace"]["n_not_settled_tmd"] == 0
    assert study["workspace"]["n_not_settled_no_tmd"] == 0


@pytest.mark.slow
def test_settling_time_without_tmd_at_the_centre(study):
    # README: 164.17 s (b_r calibrated to it)
    assert fmt(study["extended"]["no_tmd_settling_time"], ".2f") == "164.17"


@pytest.mark.slow
def test_optimum_on_the_stated_grid(study):
    # README: 0.050 kg, 15.0 N/m (grid edge): 2.861 s
    st = study["stated"]
    assert st["grid_stiffnesses"][1] == 15.0
    assert fmt(st["optimum_mass"], ".3f") == "0.050"
    assert fmt(st["optimum_stiffness"], ".1f") == "15.0"
    assert fmt(st["optimum_settling_time"], ".3f") == "2.861"
    assert st["on_grid_edge"] is True


@pytest.mark.slow
def test_optimum_on_the_extended_grid(study):
    # README: 0.059 kg, 17.8 N/m: 2.670 s; reduction 98.37 %; mass ratio 0.059
    ex = study["extended"]
    assert ex["grid_stiffnesses"][1] == 25.0
    assert fmt(ex["optimum_mass"], ".3f") == "0.059"
    assert fmt(ex["optimum_stiffness"], ".1f") == "17.8"
    assert fmt(ex["optimum_settling_time"], ".3f") == "2.670"
    assert fmt(ex["reduction_percent"], ".2f") == "98.37"
    assert fmt(ex["mass_ratio"], ".3f") == "0.059"
    assert ex["on_grid_edge"] is False


@pytest.mark.slow
def test_the_papers_tmd_in_our_model(study):
    # README: 9.530 s, 94.19 %
    r = study["paper_tmd"]
    assert r.settled
    t0 = study["extended"]["no_tmd_settling_time"]
    assert fmt(r.settling_time, ".3f") == "9.530"
    assert fmt(100.0 * (1.0 - r.settling_time / t0), ".2f") == "94.19"


@pytest.mark.slow
def test_workspace_reductions(study):
    # README: 97.96 % mean (std 0.44) away from the corner, 95.54 % in it,
    # minimum 93.10 % at the corner (0.375, -0.375)
    w = study["workspace"]
    assert fmt(w["reduction_mean_rest_percent"], ".2f") == "97.96"
    assert fmt(w["reduction_std_rest_percent"], ".2f") == "0.44"
    assert fmt(w["reduction_mean_corner_percent"], ".2f") == "95.54"
    assert fmt(w["reduction_min_percent"], ".2f") == "93.10"
    assert w["reduction_min_at"] == pytest.approx([0.375, -0.375], abs=1e-12)
    # The centre of the map is the sweep's optimum at the centre.
    assert w["reduction_centre_percent"] == pytest.approx(
        study["extended"]["reduction_percent"], rel=1e-12
    )


@pytest.mark.slow
def test_classic_tunings_against_the_time_domain_optimum():
    # README: at m_a = 0.057 kg, Den Hartog 16.03 N/m, 0.272 N s/m: 3.021 s; H2 3.456 s;
    # maximum decay 0.444 N s/m: 2.865 s (refined for b_r: 0.446 N s/m, 2.869 s);
    # time-domain optimum 17.25 N/m, 0.347 N s/m: 1.636 s
    from cdpr_tmd.workflows.linear import tunings_comparison

    lt = tunings_comparison(load_config())
    rows = lt["time_domain"]["tunings"]
    assert fmt(rows["den_hartog"]["stiffness"], ".2f") == "16.03"
    assert fmt(rows["den_hartog"]["damping"], ".3f") == "0.272"
    assert fmt(rows["max_decay"]["damping"], ".3f") == "0.444"
    assert fmt(rows["den_hartog"]["settling_time"], ".3f") == "3.021"
    assert fmt(rows["h2"]["settling_time"], ".3f") == "3.456"
    assert fmt(rows["max_decay"]["settling_time"], ".3f") == "2.865"
    opt = rows["time_domain_optimum"]
    assert (fmt(opt["stiffness"], ".2f"), fmt(opt["damping"], ".3f")) == ("17.25", "0.347")
    assert fmt(opt["settling_time"], ".3f") == "1.636"
    # The maximum-decay tuning refined for b_e = b_r (issue 15, class 8): it decays 3 %
    # faster (2.081 against 2.019 1/s) and settles 3 ms later in the nonlinear model; it
    # is one more simulation (247 before) and not a closed form (best_closed_form).
    ref = rows["max_decay_refined"]
    assert (fmt(ref["stiffness"], ".2f"), fmt(ref["damping"], ".3f")) == ("16.02", "0.446")
    assert fmt(ref["slowest_decay_rate"], ".3f") == "2.081"
    assert fmt(rows["max_decay"]["slowest_decay_rate"], ".3f") == "2.019"
    assert fmt(ref["settling_time"], ".3f") == "2.869"
    assert lt["n_simulations"] == 248 and lt["best_closed_form"] == "max_decay"
