"""The loads study (``cdpr-tmd loads``, docs/loads.md): each number is the quantity it
names, measured independently (the engine's settling time, the rms of the sampled
response, the harmonic balance's peak, the closed-form transmissibility), the designs
are the declared ones, the text is written from the numbers, and bad keys name
themselves."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdpr_tmd import Case
from cdpr_tmd.catalog.loads import designer_text, summary_from_dataset
from cdpr_tmd.cli.main import main
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.tunings import den_hartog_tuning
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.numerics.forced import rms_z1_batch
from cdpr_tmd.reference import PAPER_OPT_MASS, PAPER_OPT_STIFFNESS
from cdpr_tmd.studies.frequency import FrequencyGrid, peak_frf
from cdpr_tmd.studies.loads import DESIGNS, LoadsGrid, run_loads_study

GRID = LoadsGrid(random_duration=3.0, frf=FrequencyGrid((0.02,), 2.0, 3.5, harmonics=1,
                                                         step=0.2, linear_points=50))  # fmt: skip
OPTIMUM = np.array([0.06, 17.963, 0.3679])


@pytest.fixture(scope="module")
def ds():
    return run_loads_study(Case.paper(), GRID, OPTIMUM)


def test_designs_are_the_declared_ones(ds):
    case = Case.paper()
    lp = linear_parameters(case)
    t = dict(zip(ds["design"].values.tolist(), ds["design_tmd"].values, strict=True))
    assert list(t) == list(DESIGNS)
    assert np.all(np.isnan(t["no_tmd"]))
    assert np.array_equal(t["paper_tmd"], [PAPER_OPT_MASS, PAPER_OPT_STIFFNESS, case.tmd.damping])
    assert np.array_equal(t["settling_optimum"], OPTIMUM)
    dh = den_hartog_tuning(lp.m_e, lp.k_e, 0.06)
    assert np.array_equal(t["den_hartog"], [0.06, dh.stiffness, dh.damping])


def _cases(ds, excitation=None):
    case = Case.paper() if excitation is None else Case.paper().replace(excitation=excitation)
    return [case.without_tmd() if not np.isfinite(t[0]) else case.with_tmd(*t)
            for t in ds["design_tmd"].values]  # fmt: skip


def test_residual_settling_is_the_engines_after_the_push(ds):
    for c, ts, res in zip(_cases(ds, GRID.rectangular()), ds["settling_time_rectangular"].values,
                          ds["residual_settling_time"].values, strict=True):  # fmt: skip
        r = simulate(c)
        assert r.settled and r.settling_time == ts and res == ts - 0.5
    # the TMDs shorten it by an order of magnitude or more
    assert ds["residual_settling_time"].values[1:].max() < 0.1 * ds["residual_settling_time"][0]


def test_rms_is_the_sampled_responses(ds):
    cases = _cases(ds, GRID.random())
    assert np.array_equal(ds["rms_z1"].values, rms_z1_batch(cases))
    assert np.all(ds["rms_z1"].values > 0)


def test_frf_peaks_are_the_harmonic_balances(ds):
    for c, got, at in zip(_cases(ds), ds["peak_frf"].values[:, 0], ds["peak_frf_hz"].values[:, 0],
                          strict=True):  # fmt: skip
        assert (got, at) == peak_frf(c, 0.02, GRID.frf)


def test_transmissibility_peak_is_the_closed_form_without_tmd(ds):
    # |Z1 / Z_b| = k_e / |k_e - m_e w^2 + i w b_e|: its largest value k_e / (b_e w_d'),
    # w_d'^2 = k_e / m_e - b_e^2 / (2 m_e^2)  (the receptance's peak times k_e)
    lp = linear_parameters(Case.paper())
    k, m, c = lp.k_e, lp.m_e, lp.b_e
    peak = k / math.sqrt(c**2 * k / m - c**4 / (4 * m**2))
    assert ds["transmissibility_peak"].values[0] == pytest.approx(peak, rel=1e-9)
    w = 2 * np.pi * ds["frequency"].values
    want = k / np.abs(k - m * w**2 + 1j * w * c)
    assert np.allclose(ds["transmissibility"].values[0], want, rtol=1e-12)
    # every curve lies below its peak, which the TMDs lower
    assert np.all(ds["transmissibility"].values.max(axis=1)
                  <= ds["transmissibility_peak"].values * (1 + 1e-12))  # fmt: skip
    assert np.all(ds["transmissibility_peak"].values[1:] < ds["transmissibility_peak"].values[0])


def test_designer_text_is_written_from_the_numbers(ds):
    s = summary_from_dataset(ds)
    text = designer_text(s)
    for metric, what in (("rms_z1", "the rms under the random force"),
                         ("transmissibility_peak", "the base-motion transmissibility peak")):  # fmt: skip
        best = min((d[metric], n) for n, d in s["designs"].items() if n != "no_tmd")[1]
        names = {"paper_tmd": "paper's TMD", "settling_optimum": "settling-time optimum",
                 "den_hartog": "Den Hartog"}  # fmt: skip
        assert f"{what}: {names[best]} is best" in text
    # a swapped summary names the other design
    swapped = {**s, "designs": {**s["designs"]}}
    a, b = swapped["designs"]["den_hartog"], swapped["designs"]["paper_tmd"]
    swapped["designs"]["den_hartog"] = {**a, "rms_z1": 1e-9}
    assert "the rms under the random force: Den Hartog is best" in designer_text(swapped)
    assert b["rms_z1"] > 1e-9


@pytest.mark.parametrize(
    ("items", "key"),
    [
        (["loads.random_frequency_low=8", "loads.random_frequency_high=2"],
         "loads.random_frequency_high"),
        (["loads.random_duration=50", "solver.t_max=20"], "loads.random_duration"),
        (["loads.rectangular_duration=30", "solver.t_max=20"], "loads.rectangular_duration"),
        (["loads.frf_levels=[0.02, -1]"], "loads.frf_levels"),
        (["loads.rectangular_force=0"], "loads.rectangular_force"),
        (["loads.frf_step=0.9"], "loads.frf_step"),
        (["loads.random_frequency_high=9000", "loads.random_duration=0.5",
          "solver.max_steps=1000"],
         "loads.random_frequency_high"),
    ],
)  # fmt: skip
def test_bad_keys_exit_2_naming_them(capsys, tmp_path, items, key):
    argv = ["loads", "--out", str(tmp_path), "--quiet"]
    for it in items:
        argv += ["--set", it]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "loads.nc").exists()
