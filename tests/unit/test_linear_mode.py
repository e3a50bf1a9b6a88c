"""``linear.mode`` (issue 21): the out-of-plane mode the linear analysis tunes the TMD
for, and the plain-text modes table (``output.text.modes_lines``)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from cdpr_tmd import TMD, Case
from cdpr_tmd.cli.main import main
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.rigid_platform import out_of_plane_modes
from cdpr_tmd.output.text import modes_lines
from cdpr_tmd.workflows.linear import linear_summary


def _rigid(x=0.3, y=-0.3, position=(0.04, 0.02)) -> Case:
    t = TMD(0.057, 22.6, 0.25, True, position=position)
    return Case.paper().replace(model="rigid_body", tmd=t).at_pose(x, y)


@pytest.mark.parametrize("mode", [1, 2, 3])
def test_each_mode_gives_its_frequency_and_modal_mass(mode):
    """Mode j's structure has mode j's frequency and the mass v^T M v / h^2 that the
    TMD's point (r_x, r_y) sees, h = heave + roll r_y - pitch r_x."""
    case = _rigid()
    md = out_of_plane_modes(case)[mode - 1]
    lp = linear_parameters(case, mode)
    assert lp.natural_frequency() == pytest.approx(md["frequency_rad_s"], rel=1e-12)
    ix, iy, _ = case.platform_inertia
    rx, ry = case.tmd.position
    h = md["heave"] + md["roll"] * ry - md["pitch"] * rx
    mass = case.platform_mass * md["heave"] ** 2 + ix * md["roll"] ** 2 + iy * md["pitch"] ** 2
    assert lp.m_e == pytest.approx(mass / h**2, rel=1e-12)
    assert lp.k_e == pytest.approx(md["frequency_rad_s"] ** 2 * lp.m_e, rel=1e-12)


def test_the_default_is_the_lowest_mode():
    case = _rigid()
    assert linear_parameters(case) == linear_parameters(case, 1)
    f = [m["frequency_rad_s"] for m in out_of_plane_modes(case)]
    assert linear_parameters(case).natural_frequency() == pytest.approx(min(f), rel=1e-12)


@pytest.mark.slow
def test_a_higher_mode_tunes_a_stiffer_tmd():
    """Den Hartog for the same TMD mass scales with the tuned mode's frequency."""
    case = _rigid()
    s1, s2 = linear_summary(case, 1), linear_summary(case, 2)
    assert s1["mode"] == 1 and s2["mode"] == 2
    assert s2["natural_frequency"]["rad_s"] > 2 * s1["natural_frequency"]["rad_s"]
    assert s2["tunings"]["den_hartog"]["stiffness"] > s1["tunings"]["den_hartog"]["stiffness"]


@pytest.mark.parametrize("mode", [0, 2, 4, 1.5, True])
def test_a_point_model_has_one_mode(mode):
    with pytest.raises(ConfigError, match=r"linear\.mode.*\[1, 1\]"):
        linear_parameters(Case.paper(), mode)


def test_a_rigid_body_has_three():
    with pytest.raises(ConfigError, match=r"linear\.mode.*\[1, 3\]"):
        linear_parameters(_rigid(), 4)


@pytest.mark.slow
@pytest.mark.parametrize(("sets", "want"), [(["linear.mode=4"], "[1, 3]"),
                                             (["linear.mode=2"], "[1, 1]")])  # fmt: skip
def test_cli_exits_2_naming_the_key(sets, want, capsys):
    args = ["linear"] + [a for s in sets for a in ("--set", s)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "linear.mode" in err and want in err and "Traceback" not in err


@pytest.mark.slow
def test_cli_json_tunes_for_the_chosen_mode(capsys):
    sets = ["model.kind=rigid_body", "pose.x=0.3", "pose.y=-0.3", "tmd.position=[0.04, 0.02]",
            "linear.mode=3"]  # fmt: skip
    assert main(["linear", "--json", *[a for s in sets for a in ("--set", s)]]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["mode"] == 3
    f = [m["frequency_rad_s"] for m in d["out_of_plane_modes"]]
    assert d["natural_frequency"]["rad_s"] == pytest.approx(f[2], rel=1e-12)


def test_modes_lines_print_every_mode_and_mark_the_tuned_one():
    modes = out_of_plane_modes(_rigid())
    lines = modes_lines(modes, 2)
    rows = [ln for ln in lines if re.match(r"\s*\*?\s*\d+\s", ln)]
    assert len(rows) == 3
    for j, (row, m) in enumerate(zip(rows, modes, strict=True), start=1):
        vals = [float(v) for v in row.replace("*", " ").split()]
        assert vals[0] == j
        np.testing.assert_allclose(vals[1:], [m["frequency_rad_s"], m["heave"], m["roll"],
                                              m["pitch"]], rtol=1e-3)  # fmt: skip
        assert row.lstrip().startswith("*") == (j == 2)
    assert modes_lines([]) == []


def test_linear_prints_the_modes_table_with_the_tuned_mode_marked(capsys):
    # (mode 2 has a node line through the centre, where the TMD sits: refused)
    sets = ["--set", "model.kind=rigid_body", "--set", "pose.x=0.3", "--set", "pose.y=-0.3"]
    assert main(["linear", *sets, "--set", "linear.mode=3"]) == 0
    out = capsys.readouterr().out
    assert "out-of-plane modes of the platform alone" in out
    rows = [ln for ln in out.splitlines() if ln.strip()[:1] in ("*", "1", "2", "3")]
    assert [r.split()[0] for r in rows[:3]] == ["1", "2", "*"]  # mode 3 marked
    assert "linear.mode = 3" in out
    assert main(["linear"]) == 0  # a point model: no modes table
    assert "out-of-plane modes" not in capsys.readouterr().out
