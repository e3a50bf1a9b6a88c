"""Configuration (TOML + --set) and the ``simulate`` command line: bad input is exit
status 2 with a one-line message naming the key; good input gives JSON/plot/CSV.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import pytest

from cdpr_tmd import Case, ConfigError, load_case, load_config, simulate
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import config_to_toml, default_config

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]


def run_cli(capsys, *argv):
    rc = main(["simulate", *argv])
    out, err = capsys.readouterr()
    return rc, out, err


def sets(*items):
    return [a for item in items for a in ("--set", item)]


BAD_OVERRIDES = [
    # unknown section / key
    (["foo.bar=1"], "foo"),
    (["tmd.foo=1"], "tmd.foo"),
    (["pose.z=0.1"], "pose.z"),
    # wrong types
    (["robot.platform_mass=abc"], "robot.platform_mass"),
    (['robot.platform_mass="1.0"'], "robot.platform_mass"),
    (["tmd.enabled=1"], "tmd.enabled"),
    (["tmd.enabled=0.0"], "tmd.enabled"),
    (["tmd.mass=true"], "tmd.mass"),
    (["solver.max_steps=1e3"], "solver.max_steps"),
    (["robot.pretension=[1, 2]"], "robot.pretension"),
    (["robot.frame_anchors=[[0.5, 0.5]]"], "robot.platform_anchors"),
    (["cable.stiffness=nope"], "cable.stiffness"),
    (["cable.damping={foo=1}"], "cable.damping"),
    # non-finite
    (["tmd.mass=nan"], "tmd.mass"),
    (["tmd.stiffness=inf"], "tmd.stiffness"),
    (["robot.air_damping=nan"], "robot.air_damping"),
    (["pose.x=nan"], "pose.x"),
    # negative (or zero where > 0 is required)
    (["robot.platform_mass=-1"], "robot.platform_mass"),
    (["robot.platform_mass=0"], "robot.platform_mass"),
    (["tmd.mass=-1"], "tmd.mass"),
    (["tmd.mass=0"], "tmd.mass"),
    (["tmd.stiffness=-1"], "tmd.stiffness"),
    (["tmd.damping=-0.5"], "tmd.damping"),
    (["cable.stiffness=-5"], "cable.stiffness"),
    (["cable.damping=-1"], "cable.damping"),
    (["robot.air_damping=-0.1"], "robot.air_damping"),
    (["robot.pretension=-1"], "robot.pretension"),
    (["excitation.impulse=0"], "excitation.impulse"),
    # no restoring force
    (["robot.pretension=0", "cable.stiffness=0"], "robot.pretension"),
    # bands outside (0, 1)
    (["settling.band=0"], "settling.band"),
    (["settling.band=1"], "settling.band"),
    (["settling.band=1.5"], "settling.band"),
    (["settling.band=-0.1"], "settling.band"),
    # pose outside the frame / at a corner
    (["pose.x=0.5"], "pose.x"),
    (["pose.y=-0.6"], "pose.y"),
    (["pose.x=0.45", "pose.y=0.45"], "pose.x"),
    # other enumerations and solver ranges
    (['excitation.kind="hammer"'], "excitation.kind"),
    (['model.kind="quadratic"'], "model.kind"),
    (['settling.mode="percent"'], "settling.mode"),
    (["solver.rtol=0"], "solver.rtol"),
    (["solver.max_steps=5"], "solver.max_steps"),
    # malformed --set
    (["tmd.mass"], "tmd.mass"),
    (["tmd=1"], "tmd"),
]


@pytest.mark.parametrize(
    ("items", "key"), BAD_OVERRIDES, ids=[" ".join(i) for i, _ in BAD_OVERRIDES]
)
def test_bad_override_is_exit_2_naming_the_key(capsys, items, key):
    rc, out, err = run_cli(capsys, *sets(*items))
    assert rc == 2
    assert out == ""
    assert "Traceback" not in err
    assert err.startswith("cdpr-tmd: error: ")
    assert len(err.strip().splitlines()) == 1
    assert key in err
    # The library raises the same error with the key attached.
    with pytest.raises(ConfigError) as info:
        load_case(overrides=items)
    assert key in info.value.key or key in str(info.value)


def test_bad_config_files(tmp_path, capsys):
    missing = tmp_path / "missing.toml"
    rc, _, err = run_cli(capsys, str(missing))
    assert rc == 2 and "CONFIG" in err and "Traceback" not in err

    broken = tmp_path / "broken.toml"
    broken.write_text("[tmd\nmass = 1\n", encoding="utf-8")
    rc, _, err = run_cli(capsys, str(broken))
    assert rc == 2 and "not valid TOML" in err

    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[tmd]\nmas = 0.06\n", encoding="utf-8")
    rc, _, err = run_cli(capsys, str(unknown))
    assert rc == 2 and "tmd.mas" in err

    section = tmp_path / "section.toml"
    section.write_text("[damper]\nmass = 0.06\n", encoding="utf-8")
    rc, _, err = run_cli(capsys, str(section))
    assert rc == 2 and "damper" in err

    wrong = tmp_path / "wrong.toml"
    wrong.write_text('[tmd]\nstiffness = "stiff"\n', encoding="utf-8")
    rc, _, err = run_cli(capsys, str(wrong))
    assert rc == 2 and "tmd.stiffness" in err


@pytest.mark.slow
def test_subprocess_bad_value_exit_2_without_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "cdpr_tmd", "simulate", "--set", "tmd.mass=-1"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "tmd.mass" in proc.stderr
    assert proc.stdout == ""


@pytest.mark.slow
def test_toml_file_and_override_precedence(tmp_path, capsys):
    path = tmp_path / "case.toml"
    path.write_text(
        "[tmd]\nmass = 0.06\nstiffness = 20.0\n[pose]\nx = 0.1\ny = -0.2\n"
        "[robot]\nair_damping = 0.1\n",
        encoding="utf-8",
    )
    case = load_case(path)
    assert (case.tmd.mass, case.tmd.stiffness, case.x, case.y) == (0.06, 20.0, 0.1, -0.2)
    assert case.air_damping == 0.1
    assert case.tmd.damping == Case.paper().tmd.damping  # untouched keys keep defaults

    rc, out, _ = run_cli(capsys, str(path), "--json", *sets("tmd.mass=0.07"))
    assert rc == 0
    d = json.loads(out)
    assert d["parameters"]["tmd"]["mass"] == 0.07  # --set wins over the file
    assert d["parameters"]["tmd"]["stiffness"] == 20.0
    assert d["parameters"]["pose"] == {"x": 0.1, "y": -0.2}
    expect = simulate(case.with_tmd(mass=0.07))
    assert d["settling_time"] == pytest.approx(expect.settling_time, rel=1e-12)


def test_default_config_round_trips_through_toml():
    cfg = load_config()
    assert tomllib.loads(config_to_toml(cfg)) == cfg
    assert cfg == default_config()
    # The built-in configuration is the paper case.
    assert load_case() == Case.paper()


def test_simulate_json(capsys):
    rc, out, err = run_cli(capsys, "--json")
    assert rc == 0, err
    d = json.loads(out)
    for key in ("settling_time", "settled", "peak", "t_end", "status", "rest_lengths",
                "cable_stiffness", "cable_damping"):  # fmt: skip
        assert key in d, key
    assert d["settled"] is True and d["status"] == "SETTLED" and d["message"] == "settled"
    ref = simulate(Case.paper())
    assert d["settling_time"] == pytest.approx(ref.settling_time, rel=1e-12)
    assert d["peak"] == pytest.approx(ref.peak, rel=1e-12)
    assert d["t_end"] >= d["settling_time"]
    assert d["rest_lengths"] == pytest.approx([0.45 * math.sqrt(2)] * 4, rel=1e-14)
    assert d["cable_stiffness"] == pytest.approx([14568.5236] * 4, rel=1e-8)
    assert d["cable_damping"] == pytest.approx([0.6938072] * 4, rel=1e-6)


def test_simulate_json_not_settled_uses_null(capsys):
    items = ("robot.air_damping=0", "cable.damping=0", "tmd.enabled=false", "solver.t_max=5")
    rc, out, _ = run_cli(capsys, "--json", *sets(*items))
    assert rc == 0
    d = json.loads(out)
    assert d["settling_time"] is None and d["settled"] is False
    assert d["status_code"] == 1
    assert "NaN" not in out


def test_simulate_failure_is_exit_1(capsys):
    rc, out, _ = run_cli(capsys, "--json", *sets("solver.max_steps=10"))
    assert rc == 1
    assert json.loads(out)["status_code"] == 4


def test_simulate_text_and_no_tmd(capsys):
    rc, out, _ = run_cli(capsys, "--no-tmd")
    assert rc == 0
    assert "settling time" in out and "TMD           : none" in out
    ref = simulate(Case.paper().without_tmd())
    assert f"{ref.settling_time:.4f} s" in out


@pytest.mark.slow
@pytest.mark.parametrize(
    ("sets", "columns"),
    [(["model.kind=translational_3dof"],
      ["z1_m", "v1_m_per_s", "z2_m", "v2_m_per_s", "x1_m", "vx1_m_per_s", "y1_m", "vy1_m_per_s"]),
     (["tmd.2.mass=0.02", "tmd.2.stiffness=8", "tmd.2.damping=0.1"],
      ["z1_m", "v1_m_per_s", "z2_m", "v2_m_per_s", "z3_m", "v3_m_per_s"])],
    ids=["3dof", "two_tmds"],
)  # fmt: skip
def test_simulate_csv_writes_every_state_the_model_declares(tmp_path, capsys, sets, columns):
    """Issue 16: the header was a fixed four states (x, y of the 3-DOF model and the
    second TMD's z3, v3 were left out)."""
    from cdpr_tmd.config import load_case
    from cdpr_tmd.model.systems import get_system

    table = tmp_path / "r.csv"
    argv = ["--csv", str(table), "--samples", "11", *(a for x in sets for a in ("--set", x))]
    rc, _, _ = run_cli(capsys, *argv)
    assert rc == 0
    rows = list(csv.reader(table.read_text(encoding="utf-8").splitlines()))
    system = get_system(load_case(list(sets)).system_kind)
    assert rows[0][1:] == columns and len(columns) == len(system.states)
    assert rows[0][0] == "t_s" and len(rows) == 12 and all(len(r) == len(rows[0]) for r in rows)


@pytest.mark.slow
def test_simulate_plot_and_csv(tmp_path, capsys):
    png = tmp_path / "response.png"
    table = tmp_path / "response.csv"
    rc, _, err = run_cli(capsys, "--plot", str(png), "--csv", str(table), "--samples", "301")
    assert rc == 0, err
    assert png.stat().st_size > 1000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.reader(table.read_text(encoding="utf-8").splitlines()))
    assert rows[0] == ["t_s", "z1_m", "v1_m_per_s", "z2_m", "v2_m_per_s"]
    assert len(rows) == 302
    values = [[float(v) for v in r] for r in rows[1:]]
    assert values[0][:2] == [0.0, 0.0] and values[0][2] == pytest.approx(1.0)  # v0 = J / m_e
    assert all(math.isfinite(v) for r in values for v in r)
    ref = simulate(Case.paper())
    assert values[-1][0] == pytest.approx(1.25 * ref.settling_time, rel=1e-9)


def test_samples_must_be_at_least_two(tmp_path, capsys):
    rc, _, err = run_cli(capsys, "--samples", "1", "--csv", str(tmp_path / "x.csv"))
    assert rc == 2 and "--samples" in err


def test_output_path_problems_are_one_line_errors(tmp_path, capsys):
    from cdpr_tmd.cli.main import main as cli_main

    assert cli_main(["simulate", "--csv", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "folder" in err and "Traceback" not in err
    assert cli_main(["simulate", "--plot", str(tmp_path / "z.xyz")]) == 2
    assert "--plot" in capsys.readouterr().err
    afile = tmp_path / "afile"
    afile.write_text("")
    assert cli_main(["sweep", "--out", str(afile), "--quiet"]) == 2
    assert "--out" in capsys.readouterr().err
    assert cli_main(["simulate", "--set", "excitation.impulse=1e200"]) == 2
    assert "excitation.impulse" in capsys.readouterr().err
