"""The forced-response metrics (numerics/forced.py, docs/loads.md) against closed forms
of the linear model, and as ``simulate --json`` / ``--csv`` report them."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest

from cdpr_tmd import Case, Excitation, Solver
from cdpr_tmd.cli.main import main
from cdpr_tmd.model import loads
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.numerics.forced import response_metrics

LINEAR = Case.paper().replace(model="linear", air_damping=3.0, solver=Solver(t_max=40.0))


def harmonic_case(case: Case, ratio: float, amp: float, **kw) -> tuple[Case, float]:
    lp = linear_parameters(case)
    w = ratio * math.sqrt(lp.k_e / lp.m_e)
    ex = Excitation("harmonic", impulse=0.0, amplitude=amp, frequency=w / (2 * math.pi), **kw)
    return case.replace(excitation=ex), w


@pytest.mark.slow  # the linear model's kernel
def test_harmonic_metrics_are_the_closed_form_steady_state():
    case, w = harmonic_case(LINEAR.without_tmd(), 0.8, 0.5, transient=20.0)
    lp = linear_parameters(case)
    amp = 0.5 / math.hypot(lp.k_e - lp.m_e * w**2, lp.b_e * w)
    r = simulate(case)
    m = response_metrics(case, r)
    # A load that never stops: no early stop, no settling time, and a note saying why.
    assert r.t_end == case.solver.t_max and math.isnan(r.settling_time)
    assert math.isnan(m["residual_settling_time"]) and m["load_end"] == math.inf
    assert any("acts until solver.t_max" in n for n in m["notes"])
    assert m["window"] == [20.0, 40.0]
    assert m["steady_amplitude"] == pytest.approx(amp, rel=3e-4)
    # rms over a window of ~45 periods (not a whole number: a relative error ~ 1 / (2 w T)).
    assert m["rms_z1"] == pytest.approx(amp / math.sqrt(2), rel=2e-3)
    assert m["rms_acceleration"] == pytest.approx(w**2 * amp / math.sqrt(2), rel=3e-3)
    assert m["peak"] >= amp and m["stroke"] == []


@pytest.mark.slow  # the linear model's kernel
def test_tmd_stroke_is_at_least_the_steady_relative_amplitude():
    case, w = harmonic_case(LINEAR.with_tmd(0.057, 22.6, 0.25), 1.0, 0.3, transient=20.0)
    lp = linear_parameters(case)
    za = 22.6 + 1j * w * 0.25
    mat = np.array([[lp.k_e - lp.m_e * w**2 + 1j * w * lp.b_e + za, -za],
                    [-za, za - 0.057 * w**2]])  # fmt: skip
    z1, z2 = np.linalg.solve(mat, np.array([0.3, 0.0]))
    m = response_metrics(case)
    assert len(m["stroke"]) == 1
    assert m["stroke"][0] >= abs(z2 - z1) * (1 - 1e-3)
    t = np.linspace(0.0, case.solver.t_max, 20001)
    y = simulate(case, t_eval=t).trajectory.y
    assert m["stroke"][0] == pytest.approx(np.max(np.abs(y[:, 2] - y[:, 0])), rel=1e-3)
    assert m["steady_amplitude"] == pytest.approx(abs(z1), rel=3e-4)


@pytest.mark.slow  # the linear model's kernel
def test_residual_settling_is_measured_from_the_end_of_the_load():
    case = LINEAR.replace(
        excitation=Excitation("rectangular", impulse=0.0, peak_force=3.0, duration=0.7),
        solver=Solver(t_max=200.0),
    )
    r = simulate(case)
    m = response_metrics(case, r)
    assert r.settled and r.settling_time > 0.7
    assert m["residual_settling_time"] == pytest.approx(r.settling_time - 0.7, abs=1e-12)
    ex = Excitation("harmonic", impulse=0.0, amplitude=1.0, frequency=2.0, duration=3.0)
    case = case.replace(excitation=ex)
    r = simulate(case)
    m = response_metrics(case, r)
    assert r.settled and m["load_end"] == 3.0
    assert m["residual_settling_time"] == pytest.approx(max(0.0, r.settling_time - 3.0))
    assert m["window"] == [0.0, 3.0]


def test_simulate_json_and_csv_report_the_load(tmp_path, capsys):
    path = tmp_path / "r.csv"
    args = ["simulate", "--json", "--set", "excitation.kind=harmonic", "--set",
            "excitation.amplitude=0.4", "--set", "excitation.frequency=2.5", "--set",
            "solver.t_max=8", "--csv", str(path), "--samples", "201"]  # fmt: skip
    assert main(args) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["settling_time"] is None and "no settling time" in d["message"]
    for k in ("rms_z1", "peak", "stroke", "rms_acceleration", "steady_amplitude"):
        assert d[k] is not None, k
    assert d["residual_settling_time"] is None and d["load_end"] is None
    with path.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t_s", "z1_m", "v1_m_per_s", "z2_m", "v2_m_per_s", "f_N"]
    t = np.array([float(r[0]) for r in rows[1:]])
    f = np.array([float(r[-1]) for r in rows[1:]])
    ex = Excitation("harmonic", impulse=0.0, amplitude=0.4, frequency=2.5)
    assert np.allclose(f, loads.force(ex, t), rtol=1e-10, atol=1e-11)


def test_simulate_impulse_json_is_unchanged(capsys):
    assert main(["simulate", "--json", "--set", "solver.t_max=20"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert "rms_z1" not in d and "metric_notes" not in d


@pytest.mark.parametrize(
    ("sets", "key"),
    [
        (["excitation.kind=harmonic", "excitation.amplitude=1", "excitation.frequency=0"],
         "excitation.frequency"),
        (["excitation.kind=random", "excitation.rms=1", "excitation.frequency_low=9",
          "excitation.frequency_high=3", "excitation.duration=2"], "excitation.frequency_low"),
        (["excitation.kind=shake"], "excitation.kind"),
        (["excitation.kind=sweep", "excitation.amplitude=1", "excitation.frequency_start=1",
          "excitation.frequency_end=4", "excitation.duration=5000"], "excitation.duration"),
    ],
)  # fmt: skip
def test_bad_load_exits_2_naming_the_key(capsys, sets, key):
    args = ["simulate"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0], err


def test_the_loads_step_bound_lifts_when_the_load_ends():
    """While a 200 Hz force acts, no step exceeds 1/(8 f) = 0.625 ms; after its end (0.2
    s) the free response's steps are the error control's alone, so the whole run takes
    far fewer steps than the bound would impose to solver.t_max (8 f t_max), and it
    still settles (counted on the default case: the paper's robot at the centre)."""
    base = Case.paper()
    f, end = 200.0, 0.2
    ex = Excitation("harmonic", impulse=0.0, amplitude=2.0, frequency=f, duration=end)
    case = base.replace(excitation=ex, solver=dataclasses.replace(base.solver, t_max=40.0))
    r = simulate(case)
    assert r.t_end > 1.0  # it ran on well past the load
    during = 8.0 * f * end  # the least steps while the force acts
    # with the bound kept to the end it would be at least during + 8 f (t_end - end)
    assert during <= r.n_steps + r.n_rejected < during + 8.0 * f * (r.t_end - end) / 4.0
