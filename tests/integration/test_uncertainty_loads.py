"""The uncertainty study under a load (issue 19 item 2, ``docs/uncertainty.md``): the
response metrics of every sample by the engine's batches
(:func:`~cdpr_tmd.numerics.forced.response_metrics_batch`) against
:func:`~cdpr_tmd.numerics.forced.response_metrics` case by case, the steady amplitude's
mean against the linear model's closed-form receptance, the same numbers on 1 and 4
lanes, and the impulse path without any of it."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cdpr_tmd import Case, Excitation, Solver
from cdpr_tmd.catalog import open_results
from cdpr_tmd.catalog.uncertainty import settings, summary_of
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.numerics.forced import (
    METRICS,
    grid_frequency,
    load_metrics,
    response_metrics,
    response_metrics_batch,
    sampled_metrics,
)
from cdpr_tmd.studies.runner import case_key, study_key
from cdpr_tmd.studies.uncertainty import (
    metric_names,
    metric_statistics,
    run_uncertainty_study,
    uncertainty_key,
)
from cdpr_tmd.workflows.driver import resolve
from lane_backends import Lanes

#: The paper's case under a 10 N push of 0.5 s, 40 s simulated.
PUSH = Case.paper().replace(
    excitation=Excitation("rectangular", impulse=0.0, peak_force=10.0, duration=0.5),
    solver=Solver(t_max=40.0),
)
#: The same as configuration overrides, a small uncertainty study of it (+-10 % TMD
#: stiffness, the built-in payload and TMD tolerances).
PUSH_SETS = [
    "excitation.kind=rectangular", "excitation.impulse=0", "excitation.peak_force=10",
    "excitation.duration=0.5", "solver.t_max=40", "uncertainty.samples=16",
    "uncertainty.sensitivity_samples=0", "uncertainty.compare_optimum=false",
]  # fmt: skip


def _same(a, b) -> bool:
    return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float), equal_nan=True)


def test_batch_metrics_are_response_metrics_bit_for_bit_on_a_shared_grid():
    """Cases that differ in what does not move the grid (the TMD damping, the push's
    force): every metric the per-case function's, bit for bit."""
    cases = [PUSH.replace(excitation=Excitation("rectangular", impulse=0.0, peak_force=f,
                                                duration=0.5)).with_tmd(damping=b)
             for f, b in ((10.0, 0.2), (4.0, 0.25), (12.0, 0.4))]  # fmt: skip
    assert len({grid_frequency([c]) for c in cases}) == 1
    got = response_metrics_batch(cases)
    assert set(got) == set(METRICS)
    for i, c in enumerate(cases):
        ref = response_metrics(c)
        for m in METRICS:
            assert _same(got[m][i], ref[m]), (i, m)


def test_batch_metrics_on_a_finer_grid_are_within_the_sampling_tolerance():
    """+-10 % TMD stiffness: the batch samples every case at the stiffest TMD's
    frequency; the case of that frequency gets its numbers bit for bit, the others are
    within the sampling error of the per-case grid (100 samples a period: a sampled
    maximum within 1 - cos(pi / 100) = 5e-4, the central differences' 7e-4); the peak
    and the residual settling time come from the engine's run, exact."""
    cases = [PUSH.with_tmd(stiffness=22.6 * f) for f in (0.9, 1.0, 1.1)]
    got = response_metrics_batch(cases)
    tol = {"rms_z1": 1e-5, "stroke": 1e-3, "rms_acceleration": 1e-3}
    for i, c in enumerate(cases):
        ref = response_metrics(c)
        for m in ("peak", "residual_settling_time", "steady_amplitude"):
            assert _same(got[m][i], ref[m]), (i, m)
        for m, rel in tol.items():
            assert np.asarray(got[m][i]) == pytest.approx(np.asarray(ref[m]), rel=rel), (i, m)
    assert all(_same(got[m][2], response_metrics(cases[2])[m]) for m in METRICS)


def test_the_metrics_defined_for_each_load():
    assert load_metrics(Case.paper()) == () and metric_names(Case.paper()) == ()
    assert load_metrics(PUSH) == ("rms_z1", "peak", "stroke", "rms_acceleration",
                                  "residual_settling_time")  # fmt: skip
    harmonic = PUSH.replace(excitation=Excitation("harmonic", impulse=0.0, amplitude=0.1,
                                                  frequency=2.0))  # fmt: skip
    # Until solver.t_max: no residual settling time; a steady amplitude.
    assert load_metrics(harmonic) == ("rms_z1", "peak", "stroke", "rms_acceleration",
                                      "steady_amplitude")  # fmt: skip
    assert "stroke" not in load_metrics(PUSH.without_tmd())
    two = PUSH.with_tmds([PUSH.tmd, PUSH.tmd])
    assert metric_names(two)[1:4] == ("peak", "stroke_1", "stroke_2")
    assert sampled_metrics([]).shape == (0, 3)


def test_metric_statistics_count_the_undefined_samples_out():
    rng = np.random.default_rng(3)
    x = rng.normal(2.0, 0.5, 200)
    with_nan = x.copy()
    with_nan[[3, 50, 170]] = np.nan
    s, ref = metric_statistics(with_nan), metric_statistics(np.delete(x, [3, 50, 170]))
    assert (s["n"], s["n_undefined"]) == (197, 3)
    assert s["mean"] == ref["mean"] == pytest.approx(np.nanmean(with_nan), rel=1e-14)
    assert s["std"] == pytest.approx(np.nanstd(with_nan, ddof=1), rel=1e-14)
    assert s["ci"]["p90"][0] <= s["quantiles"]["p90"] <= s["ci"]["p90"][1]
    assert "p_spec" not in s["ci"]
    one = metric_statistics(np.array([np.nan, 1.5]))
    assert one["n"] == 1 and one["mean"] == 1.5 and math.isnan(one["std"])
    assert math.isnan(metric_statistics(np.full(4, np.nan))["mean"])


def test_the_same_seed_gives_the_same_metrics_on_1_and_4_lanes():
    st = settings(resolve(load_config(overrides=PUSH_SETS, warn=None)))
    runs = [run_uncertainty_study(st.case, st.dists, st.values, spec=10.0, sampler="sobol",
                                  seed=1, backend=Lanes(lanes=lanes)) for lanes in (1, 4)]  # fmt: skip
    a, b = runs
    assert a.attrs["metrics"] == "rms_z1 peak stroke rms_acceleration residual_settling_time"
    assert a.attrs["n_simulations"] == 1 + 2 * 16
    for name in a.data_vars:
        assert np.array_equal(a[name].values, b[name].values,
                              equal_nan=a[name].dtype.kind == "f"), name  # fmt: skip
    # Each sample's metrics are response_metrics_batch's of its case.
    cases = [st.case.with_tmd(*row[:3]).replace(platform_mass=float(row[3]))
             for row in st.values[:3]]  # fmt: skip
    ref = response_metrics_batch(
        cases,
        f_hi=grid_frequency(
            [st.case.with_tmd(*row[:3]).replace(platform_mass=float(row[3])) for row in st.values]
        ),
    )
    for m in ("rms_z1", "peak", "residual_settling_time"):
        assert _same(a[f"metric_{m}"].values[:3], ref[m]), m
    assert _same(a["metric_stroke"].values[:3], ref["stroke"][:, 0])
    # The statistics stored are those of the samples.
    s = summary_of(a)["metrics"]["rms_z1"]
    assert s["mean"] == pytest.approx(float(np.mean(a["metric_rms_z1"].values)), rel=1e-14)
    assert s["unit"] == "m" and s["n"] == 16 and s["n_undefined"] == 0


def test_the_impulse_study_has_no_metrics_and_its_old_key():
    st = settings(resolve(load_config(overrides=["uncertainty.samples=8",
                                                 "uncertainty.compare_optimum=false"],
                                      warn=None)))  # fmt: skip
    ds = run_uncertainty_study(st.case, st.dists, st.values, spec=10.0, sampler="sobol", seed=1)
    assert "metrics" not in ds.attrs and not any(v.startswith("metric") for v in ds.variables)
    assert ds.attrs["n_simulations"] == 1 + 8 and "metrics" not in summary_of(ds)
    # The study key as it was before the metrics (so the files are reused).
    old = study_key("uncertainty", "", case_key(st.case), st.values, st.sensitivity, 10.0)
    assert uncertainty_key(st.case, st.values, st.sensitivity, 10.0, "") == old


@pytest.mark.slow  # the linear model's kernel
def test_linear_steady_amplitude_mean_is_the_closed_form_receptance_mean(tmp_path, capsys):
    """The linear model under a harmonic force of 0.3 N near its resonance, +-10 % TMD
    stiffness (uniform): each sample's steady amplitude is the 2-DOF receptance's |Z1|
    within 3e-4 (the sampled maximum's error), so is the mean over the samples; the rms
    of z1 is the per-sample response_metrics loop's (on its own grid) within 1e-5."""
    k_dist = '{"tmd.stiffness" = {kind = "uniform", low = 0.9, high = 1.1, relative = true}}'
    sets = ["model.kind=linear", "robot.air_damping=3.0", "solver.t_max=40",
            "excitation.kind=harmonic", "excitation.impulse=0", "excitation.amplitude=0.3",
            "excitation.frequency=2.7", "excitation.transient=20", "uncertainty.samples=16",
            "uncertainty.sensitivity_samples=0", "uncertainty.compare_optimum=false",
            f"uncertainty.distributions={k_dist}"]  # fmt: skip
    args = [a for s in sets for a in ("--set", s)]
    assert main(["uncertainty", "--out", str(tmp_path), "--quiet", "--json", *args]) == 0
    s = json.loads(capsys.readouterr().out)
    ds = open_results(tmp_path / "uncertainty.nc")
    case = settings(resolve(load_config(overrides=sets, warn=None))).case
    lp = linear_parameters(case)
    w = 2 * math.pi * 2.7
    m_a, b_a = case.tmd.mass, case.tmd.damping
    closed = []
    for k_a in ds["values"].sel(key="tmd.stiffness").values:
        za = k_a + 1j * w * b_a
        mat = np.array([[lp.k_e - lp.m_e * w**2 + 1j * w * lp.b_e + za, -za],
                        [-za, za - m_a * w**2]])  # fmt: skip
        closed.append(abs(np.linalg.solve(mat, np.array([0.3, 0.0]))[0]))
    closed = np.array(closed)
    got = ds["metric_steady_amplitude"].values
    assert np.allclose(got, closed, rtol=3e-4, atol=0)
    m = s["metrics"]["steady_amplitude"]
    assert set(m) == {"n", "n_undefined", "unit", "mean", "std", "quantiles", "ci"}
    assert set(m["quantiles"]) == {"p50", "p90", "p99"}
    assert set(m["ci"]) == {"mean", "std", "p50", "p90", "p99"}
    assert m["mean"] == pytest.approx(float(closed.mean()), rel=3e-4)
    md = (tmp_path / "uncertainty.md").read_text(encoding="utf-8")
    assert "| steady_amplitude | m | 16 of 16 |" in md and "uncertainty_metrics.png" in md
    assert m["n"] == 16 and m["unit"] == "m"
    assert m["ci"]["mean"][0] <= m["mean"] <= m["ci"]["mean"][1]
    # Forced until solver.t_max: no residual settling time, and no settling time either.
    assert "residual_settling_time" not in s["metrics"] and s["n_unsettled"] == 16
    # The rms against response_metrics of each sample, one simulation at a time.
    loop = [response_metrics(case.with_tmd(stiffness=float(k)))["rms_z1"]
            for k in ds["values"].sel(key="tmd.stiffness").values]  # fmt: skip
    assert np.allclose(ds["metric_rms_z1"].values, loop, rtol=1e-5, atol=0)


@pytest.mark.slow
@pytest.mark.dask
def test_metrics_on_a_cluster_equal_a_local_run(tmp_path, capsys):
    """The sampled batch in chunks of 4 on two Dask workers: the same file as here
    (the grid's frequency is the whole set's, not a chunk's)."""
    distributed = pytest.importorskip("distributed")
    sets = [a for s in PUSH_SETS for a in ("--set", s)]
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
    ) as cluster:  # fmt: skip
        rc = main(["uncertainty", "--out", str(tmp_path / "d"), "--quiet", *sets,
                   "--scheduler", cluster.scheduler_address, "--chunk-size", "4"])  # fmt: skip
    assert rc == 0
    assert main(["uncertainty", "--out", str(tmp_path / "l"), "--quiet", *sets]) == 0
    a, b = (open_results(tmp_path / w / "uncertainty.nc") for w in ("d", "l"))
    assert "metric_stroke" in a and a.attrs["study_key"] == b.attrs["study_key"]
    for name in a.variables:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=a[name].dtype.kind == "f")
    # The figures again from the file alone, the metrics' among them.
    assert main(["plot", str(tmp_path / "l" / "uncertainty.nc"), "--out", str(tmp_path / "p"),
                 "--json"]) == 0  # fmt: skip
    figs = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["figures"]
    assert any("uncertainty_metrics" in f for f in figs)
