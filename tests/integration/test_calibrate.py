"""``cdpr-tmd calibrate``: the JSON replays with --set, calibrated.toml loads, bad input
exits 2; the shipped preset reproduces its claimed residuals; --measured recovers known
parameters from a noisy synthetic response (reduced budgets: seconds each)."""

from __future__ import annotations

import json
import re
from importlib import resources

import numpy as np
import pytest

from cdpr_tmd import Case
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_case, load_config
from cdpr_tmd.config.grids import calibrate_study_size
from cdpr_tmd.numerics.engine import simulate, simulate_batch
from cdpr_tmd.studies.calibration import (
    PAPER_VALUES,
    SIMS_PER_POINT,
    Budget,
    model_values,
    point_cases,
    residuals,
)
from small_grids import SMALL_CALIBRATE


def _sets(items):
    return [a for item in items for a in ("--set", item)]


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cal")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["calibrate", "--out", str(out), "--json", "--quiet", *_sets(SMALL_CALIBRATE)])
    assert rc == 0
    return out, json.loads(buf.getvalue())


@pytest.mark.slow
def test_json_replays_with_set_and_counts_its_simulations(small_run, capsys):
    out, s = small_run
    assert {t["name"] for t in s["targets"]} >= {"settling_time_no_tmd", "settling_time_tmd"}
    assert s["n_simulations"] <= calibrate_study_size(load_config(overrides=SMALL_CALIBRATE))
    assert s["n_simulations"] % SIMS_PER_POINT == 0
    items = [
        f"{k}={json.dumps(v) if isinstance(v, bool) else v}" for k, v in s["parameters"].items()
    ]
    model = {t["name"]: t["model"] for t in s["targets"]}
    for extra, name in ((["--no-tmd"], "settling_time_no_tmd"), ([], "settling_time_tmd")):
        assert main(["simulate", "--json", *extra, *_sets(items)]) == 0
        got = json.loads(capsys.readouterr().out)["settling_time"]
        assert got == pytest.approx(model[name], rel=1e-12)


@pytest.mark.slow
def test_calibrated_toml_is_a_whole_case_the_loader_takes(small_run):
    out, s = small_run
    case = load_case(out / "calibrated.toml")
    assert case.air_damping == s["parameters"]["robot.air_damping"]
    assert case.excitation.impulse == s["parameters"]["excitation.impulse"]
    assert case.tmd.stiffness == 22.6 and case.tmd.mass == 0.057
    for name in ("calibration.nc", "calibration.md", "calibration_profile.png",
                 "calibration_landscape.png"):  # fmt: skip
        assert (out / name).is_file()


@pytest.mark.slow
def test_a_second_run_reuses_the_verified_file(small_run, capsys):
    out, s = small_run
    assert (
        main(["calibrate", "--out", str(out), "--json", "--quiet", *_sets(SMALL_CALIBRATE)]) == 0
    )
    again = json.loads(capsys.readouterr().out)
    assert again["n_computed"] == 0 and again["parameters"] == s["parameters"]


def test_the_residuals_are_the_model_against_the_paper():
    values = np.array([[162.66, 5.699, 1.2, 96.5]])
    r = residuals(values)
    assert r[0, :3] == pytest.approx([0.0, 0.0, 0.0])
    assert residuals(np.array([[170.0, 5.0, 0.9, 97.0]]))[0, 2] == pytest.approx(0.1)
    assert len(PAPER_VALUES) == 4


def test_budget_count_agrees_with_the_configuration_count():
    cfg = load_config(overrides=SMALL_CALIBRATE)
    b = Budget(24, 6, 2, 4, 2, 6, 1)
    assert b.simulations(1) == calibrate_study_size(cfg)
    assert Budget().simulations(4) == calibrate_study_size(load_config())


def test_the_shipped_preset_reproduces_its_claimed_residuals():
    text = resources.files("cdpr_tmd").joinpath("data/calibrated.toml").read_text("utf-8")
    claimed = dict(re.findall(r"#\s+(\w+): paper [^,]+, model ([0-9.eE+-]+),", text))
    assert set(claimed) >= {"settling_time_no_tmd", "settling_time_tmd"}
    path = resources.files("cdpr_tmd").joinpath("data/calibrated.toml")
    case = load_case(str(path))
    cfg = load_config(str(path))
    x = np.log([[case.air_damping, case.tmd.damping, case.excitation.impulse, case.settling.band]])
    v = model_values(simulate_batch(point_cases(case, x)).settling_time)[0]
    assert v[0] == pytest.approx(float(claimed["settling_time_no_tmd"]), rel=1e-5)
    assert v[1] == pytest.approx(float(claimed["settling_time_tmd"]), rel=1e-5)
    tol = cfg["calibrate"]["tolerance"]
    assert np.all(np.abs(residuals(v[None])[0, :3]) <= tol)


def test_bad_calibrate_input_exits_2(tmp_path, capsys):
    assert main(["calibrate", "--out", str(tmp_path), "--set", "calibrate.impulse_min=20"]) == 2
    assert "calibrate.impulse_max" in capsys.readouterr().err
    assert main(["calibrate", "--set", "calibrate.cable_laws=nope"]) == 2
    assert "calibrate.cable_laws" in capsys.readouterr().err
    big = ["calibrate.global_samples=100000", "limits.max_simulations=1000"]
    assert main(["calibrate", *_sets(big)]) == 2
    assert "max_simulations" in capsys.readouterr().err


# -- measured response --------------------------------------------------------------------
TRUTH = {"air_damping": 0.06, "pretension": 45.0, "tmd_stiffness": 19.0, "tmd_damping": 0.3,
         "impulse": 1.0}  # fmt: skip


def _synthetic(tmp_path, noise=5e-4, seed=0):
    truth = Case.paper().replace(air_damping=0.06, pretension=45.0).with_tmd(0.057, 19.0, 0.3)
    t = np.linspace(0.0, 4.0, 801)
    tr = simulate(truth, t_eval=t).trajectory
    z = tr.z1 + np.random.default_rng(seed).normal(0.0, noise, t.size)
    p = tmp_path / "laser.csv"
    p.write_text("t_s,z1_m\n" + "".join(f"{a:.12g},{b:.12g}\n" for a, b in zip(t, z, strict=True)))
    return p


@pytest.mark.slow
def test_measured_fit_recovers_known_parameters_with_covering_intervals(tmp_path, capsys):
    p = _synthetic(tmp_path)
    assert main(["calibrate", "--measured", str(p), "--out", str(tmp_path / "o"), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    for e in s["estimates"]:
        true = TRUTH[e["name"]]
        lo, hi = e["ci95"]
        assert lo <= true <= hi, e
        assert abs(e["value"] - true) <= 4 * e["standard_error"], e
    assert s["rms_residual"] == pytest.approx(5e-4, rel=0.1)
    assert load_case(s["calibrated_toml"]).tmd.stiffness == pytest.approx(19.0, rel=0.01)


@pytest.mark.parametrize(
    "text, problem",
    [
        ("time,x\n0,0\n", "missing column"),
        (
            "t_s,z1_m\n" + "".join(f"{i * 0.1},{0.0}\n" for i in range(12)) + "0.5,0\n",
            "not strictly increasing",
        ),
        ("t_s,z1_m\n" + "".join(f"{i * 0.1},{0.0}\n" for i in range(12)) + "1.3,nan\n", "NaN"),
        ("t_s,z1_m\n0,abc\n", "not two numbers"),
        ("", "empty"),
    ],
)
def test_bad_measured_csv_exits_2_naming_the_file_and_problem(tmp_path, capsys, text, problem):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    assert main(["calibrate", "--measured", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert str(p) in err and problem in err and len(err.strip().splitlines()) == 1
