"""Results outside the model's domain are flagged (docs/model_domain.md).

``cdpr_tmd.model.validity`` is a pure function of numbers; the simulate command's
JSON always has a ``warnings`` list; study summaries count the simulations whose peak
leaves the domain; the reproduction report has a "Model domain" section.
"""

from __future__ import annotations

import ast
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from cdpr_tmd.catalog import sweep as sweep_study
from cdpr_tmd.catalog import workspace as workspace_study
from cdpr_tmd.cli.main import main
from cdpr_tmd.model import validity
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.validity import (
    LINEAR_FORCE_DEVIATION,
    PEAK_FRACTION_OF_REST_LENGTH,
    STROKE_FRACTION_OF_FRAME,
    count_outside,
    frame_span,
    linear_force_deviation,
    peak_limit,
    peak_limits_over_poses,
    shortest_rest_length,
    validity_warnings,
)
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.output.report import collect_warnings, response_warnings
from small_grids import SMALL_SWEEP, SMALL_WS

EXTREME = ["robot.platform_mass=1e-6", "excitation.impulse=1000"]


def _sets(items):
    return sum((["--set", s] for s in items), [])


def _extreme_case() -> Case:
    base = Case.paper()
    return dataclasses.replace(
        base,
        platform_mass=1e-6,
        excitation=dataclasses.replace(base.excitation, impulse=1000.0),
    )


# --- the pure check ---------------------------------------------------------------------


def test_module_is_pure_numbers_no_numerics_no_matplotlib():
    tree = ast.parse(Path(validity.__file__).read_text(encoding="utf-8"))
    mods = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module]
    mods += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in mods if "numerics" in m or "matplotlib" in m or "xarray" in m]


def test_paper_geometry_numbers():
    case = Case.paper()
    assert shortest_rest_length(case) == pytest.approx(math.hypot(0.45, 0.45))
    assert frame_span(case) == pytest.approx(1.0)
    assert peak_limit(case) == pytest.approx(PEAK_FRACTION_OF_REST_LENGTH * math.hypot(0.45, 0.45))
    corner = case.at_pose(0.375, -0.375)
    assert shortest_rest_length(corner) == pytest.approx(math.hypot(0.075, 0.075))
    lim = peak_limits_over_poses(case, [0.0, 0.375], [-0.375, 0.0])
    assert lim.shape == (2, 2)
    assert lim[1, 0] == pytest.approx(peak_limit(case))
    assert lim[0, 1] == pytest.approx(peak_limit(corner))


def test_threshold_boundary_and_non_finite_peak():
    case = Case.paper()
    lim = peak_limit(case)
    assert validity_warnings(case, 0.99 * lim) == []
    w = validity_warnings(case, 1.01 * lim)
    assert len(w) == 1 and "shortest cable rest length" in w[0] and "frame span" not in w[0]
    assert "frame span" in validity_warnings(case, 2.0)[0]  # beyond the 1 m frame too
    for bad in (math.inf, math.nan):
        assert validity_warnings(case, bad)


def test_tmd_stroke_checked_only_with_a_tmd():
    case = Case.paper()
    s_lim = STROKE_FRACTION_OF_FRAME * frame_span(case)
    assert validity_warnings(case, 0.01, stroke=0.99 * s_lim) == []
    w = validity_warnings(case, 0.01, stroke=1.01 * s_lim)
    assert len(w) == 1 and "TMD stroke" in w[0]
    assert validity_warnings(case.without_tmd(), 0.01, stroke=10.0) == []
    assert validity_warnings(case, 0.01, stroke=math.nan)


@pytest.mark.slow
def test_linear_model_flagged_where_its_force_departs():
    lin = Case.paper().replace(model="linear")
    assert linear_force_deviation(lin, 0.0) == 0.0
    assert linear_force_deviation(lin, 1e-4) < 1e-3
    assert validity_warnings(lin, 1e-3) == []
    # the built-in impulse (peak about 5 cm) is far outside the linearisation
    res = simulate(lin)
    assert linear_force_deviation(lin, res.peak) > LINEAR_FORCE_DEVIATION
    assert any("linear model" in w for w in validity_warnings(lin, res.peak))
    # the nonlinear model is not checked against its linearisation
    assert validity_warnings(Case.paper(), res.peak) == []


def test_count_outside_nan_is_no_result_inf_is_outside():
    peaks = np.array([[0.1, 0.5], [np.nan, np.inf]])
    assert count_outside(peaks, 0.3) == 2
    assert count_outside(peaks, np.array([[0.05, 1.0], [1.0, 1.0]])) == 2
    assert count_outside(np.float64(0.2), 0.3) == 0


# --- the simulate command -----------------------------------------------------------------


def test_default_case_has_an_empty_warnings_list(capsys):
    assert main(["simulate", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["warnings"] == []
    assert main(["simulate", "--json", "--no-tmd"]) == 0
    assert json.loads(capsys.readouterr().out)["warnings"] == []
    res = simulate(Case.paper(), trajectory=True)
    traj = res.trajectory
    stroke = float(np.max(np.abs(traj.z2 - traj.z1)))
    assert validity_warnings(Case.paper(), res.peak, stroke) == []


def test_tiny_platform_huge_impulse_is_flagged_in_the_json(capsys, tmp_path):
    """1e-6 kg with 1000 N s 'settles' with a peak of hundreds of metres on a 1 m frame."""
    rc = main(["simulate", "--json", *_sets(EXTREME)])
    captured = capsys.readouterr()
    if rc == 2:  # the configuration refuses these values: use the API instead
        pytest.skip(f"configuration refuses the extreme case: {captured.err.strip()}")
    out = json.loads(captured.out)
    assert out["peak"] > 1.0
    assert isinstance(out["warnings"], list) and out["warnings"]
    assert "shortest cable rest length" in out["warnings"][0]
    # with the trajectory known, the TMD stroke is checked too
    assert main(["simulate", "--json", "--csv", str(tmp_path / "z.csv"), *_sets(EXTREME)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert any("TMD stroke" in w for w in out["warnings"])


def test_tiny_platform_huge_impulse_through_the_api():
    case = _extreme_case()
    res = simulate(case)
    assert res.peak > 10 * peak_limit(case)
    w = validity_warnings(case, res.peak)
    assert w and "frame span" in w[0]


def test_text_output_prints_warnings_on_stderr(capsys):
    main(["simulate", *_sets(EXTREME)])
    cap = capsys.readouterr()
    assert "warning:" in cap.err and "rest length" in cap.err
    assert "warning" not in cap.out
    assert main(["simulate"]) == 0
    assert "warning" not in capsys.readouterr().err


# --- studies and the report -------------------------------------------------------------


def test_domain_summary_of_synthetic_datasets():
    case = Case.paper()
    lim = peak_limit(case)
    sweep = xr.Dataset(
        {
            "peak": (("tmd_mass", "tmd_stiffness"), np.array([[0.1 * lim, 2 * lim], [np.nan, 3.0]])),
            "peak_no_tmd": ((), 2 * lim),
        },
        coords={"tmd_mass": [0.05, 0.06], "tmd_stiffness": [10.0, 12.0]},
        attrs={"study": "sweep"},
    )  # fmt: skip
    d = sweep_study.domain(sweep, case)
    assert d["n_outside_domain"] == 3
    assert d["warnings"] and d["warnings"][0].startswith("3 of 5 sweep simulations")
    xs, ys = np.array([0.0, 0.375]), np.array([-0.375, 0.0])
    lims = peak_limits_over_poses(case, xs, ys)
    ws = xr.Dataset(
        {
            "peak_no_tmd": (("y", "x"), 0.9 * lims),
            "peak_tmd": (("y", "x"), np.where([[True, False], [False, False]], 1.1, 0.9) * lims),
        },
        coords={"x": xs, "y": ys},
        attrs={"study": "workspace"},
    )
    d = workspace_study.domain(ws, case)
    assert d["n_outside_domain"] == 1 and "1 of 8 workspace" in d["warnings"][0]
    assert workspace_study.domain(ws.assign(peak_tmd=0.9 * ws.peak_no_tmd), case)["warnings"] == []


def test_response_warnings_and_collect():
    case = Case.paper()
    n = 5
    ds = xr.Dataset(
        {
            "z1_tmd": (("time_tmd",), np.zeros(n)),
            "z2_tmd": (("time_tmd",), np.array([0.0, 0.2, -0.7, 0.1, 0.0])),
            "peak_tmd": ((), 0.01),
            "z1_no_tmd": (("time_no_tmd",), np.zeros(n)),
            "z2_no_tmd": (("time_no_tmd",), np.zeros(n)),
            "peak_no_tmd": ((), 1.0),
        }
    )
    w = response_warnings(ds, {"tmd": case, "no_tmd": case.without_tmd()})
    assert len(w["tmd"]) == 1 and "TMD stroke" in w["tmd"][0]
    assert len(w["no_tmd"]) == 1 and "rest length" in w["no_tmd"][0]
    summary = {"figures": {"warnings": w}, "sweep": {"warnings": ["s"]}, "workspace": {}}
    lines = collect_warnings(summary)
    assert lines[0].startswith("response with the TMD at the centre: TMD stroke")
    assert lines[-1] == "s" and len(lines) == 3


@pytest.mark.slow
def test_default_studies_count_nothing_outside(tmp_path, capsys):
    sets = _sets([*SMALL_SWEEP, *SMALL_WS])
    assert main(["sweep", "--out", str(tmp_path / "s"), "--json", "--quiet", *sets]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["n_outside_domain"] == 0 and s["warnings"] == []
    assert main(["figures", "--out", str(tmp_path / "f"), "--json"]) == 0
    f = json.loads(capsys.readouterr().out)
    assert f["warnings"] == {"no_tmd": [], "tmd": []}


@pytest.mark.slow
def test_reproduce_report_flags_a_response_outside_the_domain(tmp_path, capsys):
    """An impulse of 20 N s drives the centre peak past half the shortest cable."""
    sets = _sets([*SMALL_SWEEP, *SMALL_WS, "excitation.impulse=20", "solver.t_max=20"])
    assert (
        main(["reproduce", "--out", str(tmp_path), "--json", "--quiet", "--paper-only", *sets])
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["sweep"]["n_outside_domain"] == summary["sweep"]["n_simulations"]
    assert summary["workspace"]["n_outside_domain"] > 0
    assert any(w.startswith("response without TMD at the centre") for w in summary["warnings"])
    md = (tmp_path / "report.md").read_text()
    section = md.split("## Model domain", 1)[1].split("\n## ", 1)[0]
    assert "Warning: response without TMD at the centre: peak |z1|" in section
    assert "sweep simulations have a peak" in section
    assert "Model domain" in (tmp_path / "report.html").read_text()
