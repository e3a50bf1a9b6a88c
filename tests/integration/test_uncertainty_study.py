"""``cdpr-tmd uncertainty``: the settings' refusals, ``--json`` as issue 19 gives it,
and the results identical for a seed on any lane count and on a Dask cluster."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cdpr_tmd.catalog import open_results
from cdpr_tmd.catalog.uncertainty import draw, settings
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import case_from_config, load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.numerics.engine import simulate_batch
from cdpr_tmd.studies.uncertainty import run_uncertainty_study
from cdpr_tmd.workflows.driver import resolve
from lane_backends import Lanes

U = "uncertainty.distributions"
#: A small study: 64 Monte Carlo samples, Saltelli's N = 8 (8 x 6 simulations) and our
#: optimum by a tiny search.
SMALL = [
    "uncertainty.samples=64",
    "uncertainty.sensitivity_samples=8",
    "optimize.popsize=4",
    "optimize.generations=1",
    "optimize.polish_rounds=0",
    "optimize.candidates=1",
]


def test_the_study_settings_refuse_bad_combinations():
    cases = [
        (["uncertainty.sensitivity_samples=6"], "uncertainty.sensitivity_samples", "power of two"),
        ([f'{U}={{}}'], U, "is empty"),
        ([f'{U}={{"tmd.mass" = {{kind = "normal", mean = 0.06, std = 0.05}}}}',
          "uncertainty.sampler=random"], f'{U}."tmd.mass"', "truncated_normal"),
        ([f'{U}={{"tmd.damping" = {{kind = "uniform", low = 0.9, high = 1.1, relative = true}}}}',
          "tmd.damping=0"], f'{U}."tmd.damping".relative', "nonzero"),
    ]  # fmt: skip
    for sets, named, says in cases:
        cfg = load_config(overrides=sets, warn=None)
        with pytest.raises(ConfigError) as e:
            draw(cfg, case_from_config(cfg))
        assert e.value.key == named and says in e.value.message, (sets, e.value)


@pytest.mark.slow  # the figures and SALib: seconds
def test_json_has_the_issues_shape(tmp_path, capsys):
    sets = [a for s in SMALL for a in ("--set", s)]
    assert main(["uncertainty", "--out", str(tmp_path), "--quiet", "--json", *sets]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["n"] == 64 and set(s["quantiles"]) == {"p50", "p90", "p99"}
    assert {"mean", "std", "p_spec"} <= set(s)
    assert {"mean", "std", "p50", "p90", "p99", "p_spec"} <= set(s["ci"])
    assert s["ci"]["p90"][0] <= s["quantiles"]["p90"] <= s["ci"]["p90"][1]
    assert 0 <= s["ci"]["p_spec"][0] <= s["p_spec"] <= s["ci"]["p_spec"][1] <= 1
    assert set(s["sensitivity"]) == set(s["keys"]) and len(s["keys"]) == 4
    assert s["n_simulations"] == 1 + 64 + 8 * 6 + (4 * 3 * 2 + 1) + 65
    ds = open_results(tmp_path / "uncertainty.nc")
    t = ds["settling_time"].values
    assert s["mean"] == pytest.approx(float(np.mean(t)))
    # The samples are the configured distributions': the relative TMD stiffness +-5 %.
    case = case_from_config(load_config(warn=None))
    k = ds["values"].sel(key="tmd.stiffness").values
    assert (k >= 0.95 * case.tmd.stiffness).all() and (k <= 1.05 * case.tmd.stiffness).all()
    # Both designs: P(T <= 2 x nominal) from the file's times.
    for name, var, nom in (
        ("configured", "settling_time", "nominal_settling_time"),
        ("optimum", "optimum_settling_time", "optimum_nominal_settling_time"),
    ):
        d = s["designs"][name]
        t = ds[var].values
        assert d["p_twice_nominal"] == np.mean(t <= 2 * ds.attrs[nom])
        assert d["nominal"] == pytest.approx(ds.attrs[nom])
    # Our optimum is the design `cdpr-tmd optimize` (objective pose) finds, bit for bit.
    from cdpr_tmd.catalog.optimize import _search, _settings_of

    st = _settings_of(load_config(overrides=SMALL, warn=None), objective="pose")
    assert np.array_equal(_search(st, st.pose, None).tmd, ds["optimum_tmd"].values)
    # Our optimum under the samples: its TMD times each sample's tolerance factor.
    opt = ds["optimum_tmd"].values
    cases = [
        case.replace(platform_mass=float(row[3])).with_tmd(
            *(opt * row[:3] / np.array([case.tmd.mass, case.tmd.stiffness, case.tmd.damping]))
        )
        for row in ds["values"].values[:4]
    ]
    t4 = simulate_batch(cases).settling_time
    assert np.allclose(t4, ds["optimum_settling_time"].values[:4], rtol=1e-9)


@pytest.mark.slow  # the figures: seconds
def test_an_absolute_tmd_distribution_leaves_the_optimum_out_saying_why(tmp_path, capsys):
    table = '{"tmd.stiffness" = {kind = "uniform", low = 17.0, high = 19.0}}'
    sets = [a for s in [*SMALL, f"{U}={table}", "uncertainty.sensitivity_samples=0",
                        "uncertainty.samples=8"] for a in ("--set", s)]  # fmt: skip
    assert main(["uncertainty", "--out", str(tmp_path), "--quiet", "--json", *sets]) == 0
    cap = capsys.readouterr()
    s = json.loads(cap.out)
    assert "optimum" not in s["designs"] and "relative = true" in cap.err
    assert any("tmd.stiffness" in w for w in s["warnings"])


@pytest.mark.slow  # three runs of a tiny search and 200 simulations
def test_results_are_identical_on_every_lane_count():
    """Every lane count gives the same file contents, our optimum's search included."""
    st = settings(resolve(load_config(overrides=SMALL, warn=None)))
    assert st.optimum is not None
    runs = []
    for lanes in (1, 3, 16):
        ds = run_uncertainty_study(st.case, st.dists, st.values, spec=10.0, sampler="sobol",
                                   seed=1, sensitivity=st.sensitivity, optimum=st.optimum,
                                   backend=Lanes(lanes=lanes))  # fmt: skip
        runs.append(ds)
    for ds in runs[1:]:
        for name in runs[0].data_vars:
            assert np.array_equal(ds[name].values, runs[0][name].values, equal_nan=True), name


@pytest.mark.slow
@pytest.mark.dask
def test_results_on_a_cluster_equal_a_local_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    sets = [a for s in SMALL for a in ("--set", s)]
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
    ) as cluster:  # fmt: skip
        with distributed.Client(cluster, set_as_default=False) as client:
            with distributed.get_task_stream(client) as ts:
                rc = main(["uncertainty", "--out", str(tmp_path / "d"), "--quiet", *sets,
                           "--scheduler", cluster.scheduler_address, "--chunk-size", "16"])  # fmt: skip
            n_tasks = len([t for t in ts.data if t["key"].startswith("run_on_worker")])
    assert rc == 0 and n_tasks >= 113 // 16
    assert main(["uncertainty", "--out", str(tmp_path / "l"), "--quiet", *sets]) == 0
    a, b = (open_results(tmp_path / w / "uncertainty.nc") for w in ("d", "l"))
    assert a.attrs["study_key"] == b.attrs["study_key"]
    for name in a.variables:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=a[name].dtype.kind == "f")


class _Interrupt(Exception):
    pass


@pytest.mark.slow
def test_an_interrupted_monte_carlo_resumes_from_its_checkpoints(tmp_path):
    """The samples run in checkpointed chunks: a run stopped after its first chunk,
    then run again, computes only the rest and writes the file a run in one go writes."""
    from cdpr_tmd.catalog import RunContext, get_study
    from cdpr_tmd.catalog.spec import Cluster
    from cdpr_tmd.workflows.driver import run_study

    r = resolve(load_config(None, ["uncertainty.samples=24", "uncertainty.sensitivity_samples=0",
                                   "uncertainty.compare_optimum=false"]))  # fmt: skip
    study = get_study("uncertainty")
    chunks = []

    def stop(i):
        chunks.append(i)
        raise _Interrupt

    out = tmp_path / "a"
    ctx = RunContext(out, quiet=True, cluster=Cluster(chunk_size=8), on_chunk_done=stop)
    with pytest.raises(_Interrupt):
        run_study(study, r, ctx)
    assert chunks == [0] and not (out / "uncertainty.nc").exists()
    assert list((out / ".checkpoints").glob("*/chunk_00000.*.npy"))
    again = run_study(study, r, RunContext(out, quiet=True, cluster=Cluster(chunk_size=8)))
    fresh = run_study(study, r, RunContext(tmp_path / "b", quiet=True))
    assert again["n_computed"] == fresh["n_computed"] - 8
    assert not any((out / ".checkpoints").iterdir())  # cleared once the file is written
    with (
        open_results(out / "uncertainty.nc") as x,
        open_results(tmp_path / "b" / "uncertainty.nc") as y,
    ):
        assert x.attrs["study_key"] == y.attrs["study_key"]
        for v in x.data_vars:
            assert x[v].equals(y[v]), v
