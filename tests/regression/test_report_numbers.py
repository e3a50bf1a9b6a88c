"""Every headline number of the built-in study (docs/guide.md, "What `reproduce` finds, in full") is
unchanged: within its stated tolerance of the stored references
(``cdpr_tmd/data/reference_results.json``, what ``cdpr-tmd reproduce --check`` compares
with: one copy of each number, :mod:`cdpr_tmd.workflows.selfcheck`) and, on this
machine, to the digits the README prints.

Computed as ``cdpr_tmd.workflows.paper.reproduce`` computes them, without the files
and figures: the built-in configuration, the centre sweep on the grid extended to
``sweep.extended_stiffness_max`` (the stated-grid optimum is its sub-grid
``k_a <= sweep.stiffness_max``), the paper's TMD simulated at the centre, and the
workspace map with the extended sweep's optimum TMD, and the classic linear tunings
against the time-domain optimum at the configured TMD mass, each in the place of
reproduce's summary that the references name.  These are *our* numbers; the paper's
own are in ``cdpr_tmd.reference`` and are not what is checked here.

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
from cdpr_tmd.workflows.selfcheck import check_summary, load_references, lookup

REFERENCES = {r.name: r for r in load_references()}
#: The groups of references, each checked by one test below.
GROUPS = ("sweep.no_tmd", "sweep.stated_grid.", "sweep.", "paper_tmd_at_centre.",
          "workspace.", "linear_tunings.")  # fmt: skip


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
    t0 = extended["no_tmd_settling_time"]
    ts = paper_tmd.settling_time if paper_tmd.settled else None
    return {
        "cfg": cfg,
        "summary": {  # in the places of reproduce's summary
            "sweep": {**extended, "stated_grid": stated},
            "paper_tmd_at_centre": {
                "settling_time": ts,
                "reduction_percent": None if ts is None else 100.0 * (1.0 - ts / t0),
            },
            "workspace": workspace_summary(ws),
        },
        "grid": (masses.size, stiff.size, xs.size, ys.size),
    }


def check(summary: dict, prefix: str, exclude: str | None = None) -> None:
    """The references whose names start with ``prefix`` (not ``exclude``): within
    tolerance, and to the README's digits (their ``format``)."""
    names = [n for n in REFERENCES
             if n.startswith(prefix) and not (exclude and n.startswith(exclude))]  # fmt: skip
    assert names, prefix
    bad = [c.line() for c in check_summary(summary, names=names) if not c.ok]
    assert not bad, "\n".join(bad)
    for n in names:
        r = REFERENCES[n]
        if r.format:
            assert format(lookup(summary, n), r.format) == format(r.value, r.format), n


def test_every_reference_is_checked_here():
    assert all(n.startswith(GROUPS) for n in REFERENCES)


@pytest.mark.slow
def test_the_study_is_the_built_in_one(study):
    cfg = study["cfg"]
    assert cfg["sweep"]["stiffness_max"] == 15.0
    assert cfg["sweep"]["extended_stiffness_max"] == 25.0
    assert study["grid"][2:] == (25, 25)  # workspace quadrant IV, 25 x 25
    sw = study["summary"]["sweep"]
    assert sw["grid_stiffnesses"][1] == 25.0
    assert sw["stated_grid"]["grid_stiffnesses"][1] == 15.0


@pytest.mark.slow
def test_settling_time_without_tmd_at_the_centre(study):
    # README: 164.17 s (b_r calibrated to it)
    check(study["summary"], "sweep.no_tmd")


@pytest.mark.slow
def test_optimum_on_the_stated_grid(study):
    # README: 0.050 kg, 15.0 N/m (grid edge): 2.861 s
    check(study["summary"], "sweep.stated_grid.")


@pytest.mark.slow
def test_optimum_on_the_extended_grid(study):
    # README: 0.059 kg, 17.8 N/m: 2.670 s; reduction 98.37 %; mass ratio 0.059
    check(study["summary"], "sweep.", exclude="sweep.stated_grid.")


@pytest.mark.slow
def test_the_papers_tmd_in_our_model(study):
    # README: 9.530 s, 94.19 %
    check(study["summary"], "paper_tmd_at_centre.")


@pytest.mark.slow
def test_workspace_reductions(study):
    # README: 97.96 % mean (std 0.44) away from the corner, 95.54 % in it,
    # minimum 93.10 % at the corner (0.375, -0.375)
    s = study["summary"]
    check(s, "workspace.")
    # The centre of the map is the sweep's optimum at the centre.
    assert s["workspace"]["reduction_centre_percent"] == pytest.approx(
        s["sweep"]["reduction_percent"], rel=1e-12
    )


@pytest.mark.slow
def test_classic_tunings_against_the_time_domain_optimum():
    # README: at m_a = 0.057 kg, Den Hartog 16.03 N/m, 0.272 N s/m: 3.021 s; H2 3.456 s;
    # maximum decay 0.444 N s/m: 2.865 s (refined for b_r: 0.446 N s/m, 2.869 s);
    # time-domain optimum 17.25 N/m, 0.347 N s/m: 1.636 s
    # The maximum-decay tuning refined for b_e = b_r (issue 15, class 8): it decays 3 %
    # faster (2.081 against 2.019 1/s) and settles 3 ms later in the nonlinear model; it
    # is one more simulation (247 before) and not a closed form (best_closed_form).
    from cdpr_tmd.workflows.linear import tunings_comparison

    check({"linear_tunings": tunings_comparison(load_config())}, "linear_tunings.")
