"""``cdpr-tmd linear`` and the linear study: the JSON schema, exit status 2 on bad
input, the files ``--out`` writes (verified results file, figures, reuse), the
frequency map, and the time-domain search on reduced grids (seconds)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cdpr_tmd import Case
from cdpr_tmd.catalog import open_results
from cdpr_tmd.cli.main import main
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.tunings import closed_form_tunings, optimal_tuning, refined_max_decay_tuning
from cdpr_tmd.numerics.engine import simulate, simulate_batch
from cdpr_tmd.studies.linear import (
    TUNINGS,
    frequency_map,
    mass_ratio_study,
    search_box,
    study_size,
    tuning_search,
)

#: A reduced study: 2 mass ratios, one 3 x 3 grid each, a 3 x 3 pose grid.
SMALL = [
    "linear.n_mass_ratios=2", "linear.mass_ratio_min=0.03", "linear.mass_ratio_max=0.09",
    "linear.search_points=3", "linear.search_rounds=2", "workspace.nx=3", "workspace.ny=3",
]  # fmt: skip


def _sets(items):
    return sum((["--set", s] for s in items), [])


@pytest.mark.slow
def test_linear_json_schema(capsys):
    assert main(["linear", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("pose", "linear_stiffness", "natural_frequency", "eigenvalues",
                "damping_ratios", "tunings"):  # fmt: skip
        assert key in d, key
    case = Case.paper()
    lp = linear_parameters(case)
    assert d["pose"] == [0.0, 0.0]
    assert d["linear_stiffness"] == pytest.approx(lp.k_e, rel=1e-14)
    w = d["natural_frequency"]
    assert w["rad_s"] == pytest.approx(math.sqrt(lp.k_e / lp.m_e), rel=1e-14)
    assert w["hz"] == pytest.approx(w["rad_s"] / (2 * math.pi), rel=1e-14)
    no, wi = d["eigenvalues"]["without_tmd"], d["eigenvalues"]["with_tmd"]
    assert len(no) == 2 and len(wi) == 4 and all(len(p) == 2 for p in no + wi)
    np.testing.assert_allclose([complex(*p) for p in wi], lp.eigenvalues(), rtol=1e-12)
    assert no[0][0] == pytest.approx(-case.air_damping / 2, rel=1e-12)  # -b/(2m)
    zr = d["damping_ratios"]
    assert len(zr["without_tmd"]) == 2 and len(zr["with_tmd"]) == 4
    for pairs, ratios in ((no, zr["without_tmd"]), (wi, zr["with_tmd"])):
        for (re, im), z in zip(pairs, ratios, strict=True):
            assert z == pytest.approx(-re / math.hypot(re, im), rel=1e-12)
    assert set(d["tunings"]) == {"den_hartog", "h2", "max_decay", "max_decay_refined"}
    expect = closed_form_tunings(lp.m_e, lp.k_e, case.tmd.mass)
    for name, t in expect.items():
        assert d["tunings"][name]["stiffness"] == pytest.approx(t.stiffness, rel=1e-14)
        assert d["tunings"][name]["damping"] == pytest.approx(t.damping, rel=1e-14)
    assert d["tunings_unavailable"] is None and d["warnings"] == []
    # The numerical optima are for this b_e = b_r > 0.
    opt = optimal_tuning(lp, "h2")
    assert d["numerical_optima"]["h2"]["stiffness"] == pytest.approx(opt.stiffness, rel=1e-9)
    assert "file" not in d  # no --out: no study, no file


@pytest.mark.slow
def test_linear_text_output_and_pose_override(capsys):
    assert main(["linear", "--set", "pose.x=0.2", "--set", "pose.y=-0.1"]) == 0
    out = capsys.readouterr().out
    assert "pose (0.2, -0.1) m" in out and "den_hartog" in out and "max_decay" in out
    k = Case.paper().at_pose(0.2, -0.1).cables().linear_stiffness()
    assert f"k_e = {k:.5g} N/m" in out


@pytest.mark.slow
def test_max_decay_is_refined_for_the_air_damping_beside_the_closed_form(capsys):
    """Issue 15, class 8: the closed form is exact for an undamped primary only; with
    b_e = b_r the refined tuning decays about 3 % faster (2.081 against 2.019 1/s at the
    centre), and both are printed and in the JSON."""
    assert main(["linear", "--json"]) == 0
    t = json.loads(capsys.readouterr().out)["tunings"]
    closed, ref = t["max_decay"], t["max_decay_refined"]
    assert ref["criterion"] == closed["criterion"] == "max_decay"
    assert ref["slowest_decay_rate"] > 1.025 * closed["slowest_decay_rate"]
    lp = linear_parameters(Case.paper())
    assert ref["slowest_decay_rate"] >= optimal_tuning(lp, "max_decay").value * (1 - 1e-7)
    assert main(["linear"]) == 0
    out = capsys.readouterr().out
    for row in (closed, ref):
        assert f"slowest decay rate {row['slowest_decay_rate']:.5g} 1/s" in out
    assert "max_decay_refined" in out


def test_zero_pretension_reports_what_exists_and_says_no_tuning(capsys):
    """Issue 15, class 3: robot.pretension = 0 (allowed) leaves k_e = 0: no natural
    frequency, no tuning; the eigenvalues still exist (a rigid-body mode at 0)."""
    rc = main(["linear", "--json", "--set", "robot.pretension=0"])
    out, err = capsys.readouterr()
    assert rc == 0 and "Traceback" not in err and "Warning" not in err
    d = json.loads(out)
    assert d["linear_stiffness"] == 0.0 and d["natural_frequency"]["rad_s"] == 0.0
    assert d["tunings"] == {} and d["numerical_optima"] == {}
    assert "robot.pretension" in d["tunings_unavailable"]
    assert d["eigenvalues"]["without_tmd"][0] == [0.0, 0.0]
    assert d["eigenvalues"]["with_tmd"][0] == [0.0, 0.0]
    assert d["damping_ratios"]["with_tmd"][0] is None
    assert d["damping_ratios"]["without_tmd"][1] == pytest.approx(1.0)  # -b_r / m_e, real
    assert main(["linear", "--set", "robot.pretension=0"]) == 0
    assert "no tuning" in capsys.readouterr().out


def test_zero_pretension_with_out_is_exit_2_naming_the_key(tmp_path, capsys):
    rc = main(["linear", "--out", str(tmp_path / "o"), "--set", "robot.pretension=0"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "robot.pretension" in err and not (tmp_path / "o").exists()


@pytest.mark.slow
def test_a_heavy_tmd_gets_one_mass_ratio_warning(capsys):
    """Issue 15, class 5: a 10 t TMD on a 1 kg platform is outside the tunings' range."""
    assert main(["linear", "--json", "--set", "tmd.mass=1e4"]) == 0
    out, err = capsys.readouterr()
    (w,) = json.loads(out)["warnings"]
    assert "tmd.mass" in w and "1e+04" in w
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cdpr-tmd: warning: tmd.mass")


@pytest.mark.parametrize(
    "item, key",
    [
        ("linear.search_points=1", "linear.search_points"),
        ("linear.mass_ratio_max=2", "linear.mass_ratio_max"),
        ("linear.nonsense=1", "linear.nonsense"),
        ("tmd.mass=-1", "tmd.mass"),
    ],
)
def test_bad_set_is_exit_2(capsys, item, key):
    rc = main(["linear", "--json", "--set", item])
    out, err = capsys.readouterr()
    assert rc == 2
    assert out == "" and "Traceback" not in err
    assert err.startswith("cdpr-tmd: error: ") and len(err.strip().splitlines()) == 1
    assert key in err


def test_no_tmd_mass_is_exit_2(capsys):
    rc = main(["linear", "--set", "tmd.enabled=false", "--set", "tmd.mass=0"])
    err = capsys.readouterr().err
    assert rc == 2 and "tmd.mass" in err and len(err.strip().splitlines()) == 1


def test_out_that_is_a_file_is_exit_2(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["linear", "--out", str(f)]) == 2
    assert "--out" in capsys.readouterr().err


@pytest.mark.slow
def test_linear_out_writes_the_results_file_and_figures(tmp_path, capsys):
    out = tmp_path / "lin"
    argv = ["linear", "--json", "--quiet", "--out", str(out), *_sets(SMALL)]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["file"] == str(out / "linear.nc")
    assert d["n_simulations"] == d["n_computed"] == study_size(2, 3, 2) == 1 + 2 * (4 + 18)
    ds = open_results(out / "linear.nc", "linear")  # verified: checksum, schema
    assert ds.attrs["search_points"] == 3 and ds.attrs["search_rounds"] == 2
    assert ds["natural_frequency"].shape == (3, 3)
    assert list(ds["tuning"].values) == list(TUNINGS)
    np.testing.assert_allclose(ds["mass_ratio"].values, [0.03, 0.09])
    for stem in ("linear_frequency_map", "linear_mass_ratio"):
        for ext in ("png", "svg"):
            assert (out / f"{stem}.{ext}").stat().st_size > 5000
    rows = d["mass_ratio_study"]
    assert [r["mass_ratio"] for r in rows] == [0.03, 0.09]
    assert set(rows[0]["tunings"]) == set(TUNINGS)
    assert d["settling_time_no_tmd"] > 100.0
    for r in rows:  # every TMD settles far faster than the platform alone
        assert all(t["settling_time"] < 20.0 for t in r["tunings"].values())
    # The same inputs again: the file is reused (verified), nothing is computed.
    assert main(argv) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["n_computed"] == 0 and again["mass_ratio_study"] == rows
    # `plot` redraws the figures from the file alone.
    assert main(["plot", str(out / "linear.nc"), "--json", "--out", str(tmp_path / "re")]) == 0
    assert any(p.endswith("linear_mass_ratio.png") for p in json.loads(capsys.readouterr().out)
               ["figures"])  # fmt: skip


def test_frequency_map_matches_each_pose():
    case = Case.paper()
    xs, ys = np.array([0.0, 0.1, 0.3]), np.array([-0.2, 0.0])
    k, w = frequency_map(case, xs, ys)
    assert k.shape == w.shape == (2, 3)
    for iy, y in enumerate(ys):
        for ix, x in enumerate(xs):
            c = case.at_pose(x, y)
            assert k[iy, ix] == pytest.approx(c.cables().linear_stiffness(), rel=1e-14)
            assert w[iy, ix] == pytest.approx(c.natural_frequency(), rel=1e-14)
    assert w[1, 0] == w.min()  # the centre is the softest pose


def test_tuning_search_finds_the_best_grid_point_and_refines():
    """One round: the best of the grid, checked against an independent batch over the
    same points; a second round never makes it worse; the optimum's settling time is
    what simulate() gives for it."""
    case = Case.paper()
    lp = linear_parameters(case)
    m = 0.06
    box = search_box(closed_form_tunings(lp.m_e, lp.k_e, m))
    (one,), n1 = tuning_search(case, [m], [box], points=4, rounds=1)
    assert n1 == 16
    ks = np.exp(np.linspace(math.log(box[0][0]), math.log(box[0][1]), 4))
    bs = np.exp(np.linspace(math.log(box[1][0]), math.log(box[1][1]), 4))
    t = simulate_batch([case.with_tmd(mass=m, stiffness=k, damping=b) for k in ks for b in bs])
    i = int(np.nanargmin(t.settling_time))
    assert one.settling_time == t.settling_time[i]
    assert (one.stiffness, one.damping) == pytest.approx((ks[i // 4], bs[i % 4]), rel=1e-12)
    (two,), n2 = tuning_search(case, [m], [box], points=4, rounds=2)
    assert n2 == 32 and two.settling_time <= one.settling_time
    r = simulate(case.with_tmd(mass=m, stiffness=two.stiffness, damping=two.damping))
    assert r.settling_time == pytest.approx(two.settling_time, rel=1e-12)


def test_mass_ratio_study_closed_forms_are_simulated_as_given():
    case = Case.paper()
    s = mass_ratio_study(case, [0.05], points=3, rounds=1)
    lp = linear_parameters(case)
    cf = closed_form_tunings(lp.m_e, lp.k_e, 0.05)
    cf = {**cf, "max_decay_refined": refined_max_decay_tuning(lp.with_tmd(0.05, 0.0, 0.0))}
    for j, (name, t) in enumerate(cf.items()):
        assert TUNINGS[j] == name
        assert s["stiffness"][0, j] == t.stiffness and s["damping"][0, j] == t.damping
        r = simulate(case.with_tmd(mass=0.05, stiffness=t.stiffness, damping=t.damping))
        assert s["settling_time"][0, j] == pytest.approx(r.settling_time, rel=1e-12)
    assert s["n_simulations"] == study_size(1, 3, 1)


def test_time_domain_optimum_is_never_slower_than_a_closed_form():
    """The closed forms compete with the search grid, so even a one-point-per-axis-pair
    coarse search (2 x 2, far from the optimum) returns at most the best closed form."""
    s = mass_ratio_study(Case.paper(), [0.02, 0.1], points=2, rounds=1)
    n_cf = len(TUNINGS) - 1
    for i in range(2):
        assert s["settling_time"][i, n_cf] <= np.nanmin(s["settling_time"][i, :n_cf])
