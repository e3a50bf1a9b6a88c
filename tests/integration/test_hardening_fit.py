"""Hardening of ``calibrate --measured`` and ``optimize`` (issue 15): signals the model
cannot be fitted to are refused up front, naming the file (or ``solver.t_max``), within
seconds; a fit that is not identifiable says so, exits 1 and writes no preset; a fit
without a TMD is supported; a search box the model cannot take is refused naming its key;
interrupted searches resume bit for bit."""

from __future__ import annotations

import json
import math
import time
import warnings

import numpy as np
import pytest

from cdpr_tmd import Case
from cdpr_tmd.catalog import open_results
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_case
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.studies.measured import (
    MAX_CONDITION,
    fit_measured,
    identifiability_problems,
    read_measured_csv,
)
from cdpr_tmd.studies.optimize import Problem, _to_tmd
from small_grids import SMALL_CALIBRATE, SMALL_OPTIMIZE


def _write(path, t, z):
    path.write_text(
        "t_s,z1_m\n" + "".join(f"{a:.12g},{b:.12g}\n" for a, b in zip(t, z, strict=True))
    )
    return path


def _response(case: Case, t_end: float = 4.0, n: int = 801, noise: float = 5e-4, seed: int = 0):
    t = np.linspace(0.0, t_end, n)
    tr = simulate(case, t_eval=t).trajectory
    return t, tr.z1 + np.random.default_rng(seed).normal(0.0, noise, t.size)


def _calibrate(tmp_path, csv, *sets):
    argv = ["calibrate", "--measured", str(csv), "--out", str(tmp_path / "o"), "--json"]
    return main(argv + [a for s in sets for a in ("--set", s)])


# -- refused up front ----------------------------------------------------------------------
def test_samples_past_t_max_are_refused_within_seconds_naming_t_max(tmp_path, capsys):
    t, z = _response(Case.paper(), t_end=4.0, n=401)
    csv = _write(tmp_path / "long.csv", t, z)
    t0 = time.perf_counter()
    assert _calibrate(tmp_path, csv, "solver.t_max=1") == 2
    assert time.perf_counter() - t0 < 10.0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "solver.t_max" in err and "4 s" in err and str(csv) in err
    assert not (tmp_path / "o" / "calibrated.toml").exists()


@pytest.mark.parametrize(
    "signal, words",
    [
        (lambda t: np.zeros_like(t), "0 at every sample"),
        (lambda t: np.full_like(t, 0.01), "constant"),
        (lambda t: 1e6 * (-1.0) ** np.arange(t.size), "model's domain"),
    ],
    ids=["zero", "constant", "1e6 m"],
)
def test_a_signal_the_model_cannot_fit_is_refused_naming_the_file(tmp_path, capsys, signal, words):
    t = np.linspace(0.0, 4.0, 101)
    csv = _write(tmp_path / "garbage.csv", t, signal(t))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no raw numpy RuntimeWarning
        assert _calibrate(tmp_path, csv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(csv) in err and words in err, err
    assert "excitation.impulse" not in err  # a key the user never set
    assert not (tmp_path / "o" / "calibrated.toml").exists()


# -- identifiability -------------------------------------------------------------------------
def test_identifiability_problems_name_each_cause():
    names = ("air_damping", "pretension", "impulse")
    lo, hi = np.log([1e-6, 1e-3, 1e-9]), np.log([1.0, 1e3, 10.0])
    x = np.log([0.05, 50.0, 1.0])
    ok = identifiability_problems(names, x, np.array([0.1, 0.01, 0.02]), lo, hi, 100.0)
    assert ok == ()
    bad = identifiability_problems(names, x, np.array([0.1, 3.0, np.nan]), lo, hi, math.inf)
    text = " | ".join(bad)
    assert "singular" in text and "robot.pretension is not determined" in text
    assert "excitation.impulse is not determined" in text
    at_bound = identifiability_problems(names, np.r_[lo[0], x[1:]], np.full(3, 0.01), lo, hi, 1.0)
    assert any("robot.air_damping ended at a search bound" in p for p in at_bound)
    ill = identifiability_problems(names, x, np.full(3, 0.01), lo, hi, 10 * MAX_CONDITION)
    assert "ill-conditioned" in ill[0]
    # an interval past the key's range (pretension >= 0 holds in ln; impulse >= 1e-9 N s)
    wide = identifiability_problems(("impulse",), np.log([2e-9]), np.array([0.9]),
                                    np.log([1e-12]), np.log([10.0]), 1.0)  # fmt: skip
    assert "excitation.impulse: its 95 % interval leaves the allowed range" in wide[0]


@pytest.mark.slow
def test_a_fit_that_is_not_identifiable_exits_1_and_writes_no_preset(tmp_path, capsys):
    # 15 samples over 70 ms: the TMD and the air damping have no time to act.
    t, z = _response(Case.paper().with_tmd(0.057, 19.0, 0.3), t_end=0.07, n=15, noise=1e-5)
    csv = _write(tmp_path / "short.csv", t, z)
    assert _calibrate(tmp_path, csv) == 1
    cap = capsys.readouterr()
    s = json.loads(cap.out)
    assert s["identifiable"] is False and s["problems"]
    assert "not identifiable" in cap.err and "no calibrated.toml" in cap.err
    assert len(cap.err.strip().splitlines()) == 1
    assert not (tmp_path / "o" / "calibrated.toml").exists()
    ds = open_results(tmp_path / "o" / "measured_fit.nc")
    assert ds.attrs["identifiable"] == 0 and ds.attrs["problems"]


@pytest.mark.slow
def test_a_fit_without_tmd_recovers_the_platform_parameters(tmp_path, capsys):
    truth = Case.paper().replace(air_damping=0.06, pretension=45.0).without_tmd()
    t, z = _response(truth, t_end=3.0, n=301)
    csv = _write(tmp_path / "platform.csv", t, z)
    assert _calibrate(tmp_path, csv, "tmd.enabled=false", "tmd.mass=0") == 0
    s = json.loads(capsys.readouterr().out)
    assert s["identifiable"] is True
    got = {e["name"]: e for e in s["estimates"]}
    assert set(got) == {"air_damping", "pretension", "impulse"}
    for name, true in (("air_damping", 0.06), ("pretension", 45.0), ("impulse", 1.0)):
        lo, hi = got[name]["ci95"]
        assert lo <= true <= hi, got[name]
    case = load_case(s["calibrated_toml"])
    assert not case.tmd.enabled
    assert case.pretension[0] == pytest.approx(45.0, rel=0.01)


def test_the_fit_never_simulates_past_the_last_sample(tmp_path, monkeypatch):
    import cdpr_tmd.studies.measured as measured

    seen = []
    real = measured.simulate

    def spy(case, **kw):
        seen.append(case.solver.t_max)
        return real(case, **kw)

    monkeypatch.setattr(measured, "simulate", spy)
    t, z = _response(Case.paper(), t_end=0.5, n=51)
    t2, z2 = read_measured_csv(_write(tmp_path / "a.csv", t, z))
    fit_measured(Case.paper(), t2, z2, max_evaluations=12)
    assert seen and max(seen) == pytest.approx(0.5)


# -- optimize box ------------------------------------------------------------------------------
@pytest.mark.parametrize("value, key", [("optimize.mass=[1e-300, 0.05]", "optimize.mass"),
                                        ("optimize.stiffness=[1e-320, 30]", "optimize.stiffness")])  # fmt: skip
def test_a_search_box_the_model_cannot_take_is_refused(capsys, value, key):
    assert main(["optimize", "--set", value]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"cdpr-tmd: error: {key}:")
    assert "Traceback" not in err and ("[1e-6, 1e4] kg" in err or "(0, 1e8] N/m" in err)


def test_designs_at_a_bound_stay_inside_the_box():
    lo = np.array([1e-5, 3e-6, 0.1])  # exp(ln(1e-5)) = 9.999999999999997e-06 < 1e-5
    hi = np.array([0.06, 30.0, 1.0])
    pb = Problem(Case.paper(), ((0.0, 0.0),), "pose", "settling", lo, hi, 0.1)
    got = _to_tmd(pb, np.log(np.vstack([lo, hi])))
    assert np.all((got >= lo) & (got <= hi)) and got[0, 0] == 1e-5


# -- interrupted searches resume -------------------------------------------------------------


def _stop_after(k: int):
    def hook(i: int) -> None:
        if i == k:
            raise KeyboardInterrupt

    return hook


def _counting(monkeypatch, module) -> list:
    calls = []
    real = module.run_batch

    def counted(cases, **kw):
        calls.append(len(cases))
        return real(cases, **kw)

    monkeypatch.setattr(module, "run_batch", counted)
    return calls


def _assert_same_file(a, b):
    da, db = open_results(a), open_results(b)
    assert set(da.variables) == set(db.variables)
    for v in da.variables:
        np.testing.assert_array_equal(da[v].values, db[v].values, err_msg=v)
    skip = {"created", "content_sha256"}
    assert {k: v for k, v in da.attrs.items() if k not in skip} == {
        k: v for k, v in db.attrs.items() if k not in skip
    }


@pytest.mark.slow
@pytest.mark.parametrize("study", ["calibrate", "optimize"])
def test_an_interrupted_search_resumes_bit_identical(tmp_path, monkeypatch, study):
    from cdpr_tmd.config import load_config
    from cdpr_tmd.studies import runner
    from cdpr_tmd.workflows.calibration import calibrate_study
    from cdpr_tmd.workflows.optimize import optimize_study

    # Both searches' batches go through their backend (studies.runner.Backend), which
    # runs them with the runner's run_batch.
    module = runner
    if study == "calibrate":
        cfg, name = load_config(overrides=SMALL_CALIBRATE), "calibration.nc"

        def run(out, hook=None):
            return calibrate_study(cfg, out, quiet=True, on_batch=hook)
    else:
        cfg, name = load_config(overrides=SMALL_OPTIMIZE), "optimize.nc"

        def run(out, hook=None):
            return optimize_study(cfg, out, quiet=True, on_batch=hook)

    calls = _counting(monkeypatch, module)
    run(tmp_path / "a")
    n_full = len(calls)
    k = 3  # interrupted after its 4th batch (inside the differential evolution)
    assert n_full > k + 2
    calls.clear()
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path / "b", _stop_after(k))
    assert len(calls) == k + 1
    saved = list((tmp_path / "b" / ".checkpoints").glob("*/batch_*.npy"))
    assert len(saved) == k + 1
    calls.clear()
    run(tmp_path / "b")
    assert len(calls) == n_full - (k + 1)  # the saved batches are not simulated again
    _assert_same_file(tmp_path / "a" / name, tmp_path / "b" / name)
    assert not list((tmp_path / "b" / ".checkpoints").glob("*/batch_*.npy"))  # cleared


def test_a_search_log_of_another_key_or_other_points_computes_afresh(tmp_path):
    from cdpr_tmd.studies.searchlog import SearchLog

    x = np.array([[1.0, 2.0]])
    log = SearchLog(tmp_path, "key-a")
    assert np.all(log(x, lambda: np.array([[5.0]])) == 5.0)
    again = SearchLog(tmp_path, "key-a")
    assert np.all(again(x, lambda: np.array([[6.0]])) == 5.0) and again.n_reused == 1
    other = SearchLog(tmp_path, "key-b")
    assert np.all(other(x, lambda: np.array([[7.0]])) == 7.0) and other.n_reused == 0
    moved = SearchLog(tmp_path, "key-a")
    assert np.all(moved(x + 1.0, lambda: np.array([[8.0]])) == 8.0)
    assert again.created == log.created
    for f in (tmp_path / "key-a").glob("batch_*.npy"):  # a corrupted file is recomputed
        f.write_bytes(b"garbage")
    fresh = SearchLog(tmp_path, "key-a")
    assert np.all(fresh(x, lambda: np.array([[9.0]])) == 9.0) and fresh.n_reused == 0


@pytest.mark.parametrize(
    "argv, target",
    [(["optimize"], "cdpr_tmd.catalog.optimize.optimize_study"),
     (["calibrate", "--measured", "x.csv"], "cdpr_tmd.catalog.calibrate.measured_fit_study")],
)  # fmt: skip
def test_an_interrupt_that_keeps_nothing_says_a_rerun_starts_afresh(
    tmp_path, monkeypatch, capsys, argv, target
):
    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(target, interrupted)
    assert main([*argv, *(["--out", str(tmp_path)] if argv[0] == "calibrate" else [])]) == 130
    err = capsys.readouterr().err
    assert "rerun starts afresh" in err and "resume" not in err
