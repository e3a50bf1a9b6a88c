"""The Python API is as careful as the CLI (issue 15, class 10): ``simulate`` returns one
result (the trajectory an attribute), bad arguments raise errors naming them, the batch
result converts to xarray / pandas with units, ``load_case`` takes a list of ``--set``
items, and datasets made from the API carry their configuration."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from cdpr_tmd import (
    TMD,
    BatchResult,
    Case,
    CdprTmdError,
    ConfigError,
    LinearLaw,
    SimulationResult,
    Solver,
    Trajectory,
    load_case,
    simulate,
    simulate_batch,
)
from cdpr_tmd.config import config_from_case, config_to_toml
from cdpr_tmd.errors import ConfigTypeError
from cdpr_tmd.model.params import TABLE_I_DAMPING, TABLE_I_STIFFNESS
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.numerics.status import Status

#: A short run: the paper's case stopped at 2 s (not settled), cheap.
SHORT = Case.paper().replace(solver=Solver(t_max=2.0))


# --- simulate returns one result -------------------------------------------------------


def test_simulate_returns_one_result_with_the_trajectory_as_an_attribute():
    plain = simulate(SHORT)
    assert isinstance(plain, SimulationResult)
    assert plain.trajectory is None
    full = simulate(SHORT, trajectory=True, n_samples=11)
    assert isinstance(full, SimulationResult)
    traj = full.trajectory
    assert isinstance(traj, Trajectory)
    assert traj.t.shape == (11,) and traj.y.shape == (11, 4)
    assert traj.z1[0] == 0.0 and np.all(np.isfinite(traj.z1))
    # The second pass samples the same response: the same result otherwise.
    assert full.to_dict() == plain.to_dict()
    settled = simulate(Case.paper(), trajectory=True, n_samples=5)
    assert settled == simulate(Case.paper())  # the trajectory is not part of ==
    t = np.array([0.0, 0.1, 0.5])
    given = simulate(SHORT, t_eval=t)
    np.testing.assert_array_equal(given.trajectory.t, t)
    assert given.trajectory.t is not t  # the caller's array is copied, not kept


def test_tuple_unpacking_still_works_with_a_deprecation_warning():
    with pytest.warns(DeprecationWarning, match=r"result\.trajectory"):
        res, traj = simulate(SHORT, t_eval=[0.0, 0.1])
    assert isinstance(res, SimulationResult) and traj is res.trajectory
    with pytest.warns(DeprecationWarning):
        first = simulate(SHORT)[0]
    assert isinstance(first, SimulationResult)


# --- status: one kind in the object and in its dict ------------------------------------


@pytest.mark.parametrize(
    ("case", "name"),
    [(Case.paper(), "SETTLED"), (SHORT, "NOT_SETTLED"),
     (Case.paper().replace(solver=Solver(max_steps=10)), "FAILED_MAX_STEPS")],
)  # fmt: skip
def test_status_and_to_dict_status_agree(case, name):
    r = simulate(case)
    d = r.to_dict()
    assert r.status == d["status"] == name
    assert type(r.status) is type(d["status"]) is str
    assert r.status_code is Status[name] and d["status_code"] == int(Status[name])
    assert r.settled == (name == "SETTLED") == d["settled"]
    assert json.loads(json.dumps(d, allow_nan=False))["status"] == name
    # The dict mirrors every attribute (NaN as None) but the trajectory.
    fields = {f.name for f in dataclasses.fields(r)} - {"trajectory"}
    assert set(d) == fields | {"settled"}
    for k in fields - {"status_code", "final_state"}:
        v = getattr(r, k)
        assert d[k] == (None if isinstance(v, float) and math.isnan(v) else v), k


def test_batch_items_report_status_as_the_single_result_does():
    batch = simulate_batch([Case.paper(), SHORT])
    assert [batch[i].status for i in range(2)] == ["SETTLED", "NOT_SETTLED"]
    assert [Status(c).name for c in batch.status] == ["SETTLED", "NOT_SETTLED"]


# --- bad arguments name themselves -----------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "key", "wrong_type"),
    [
        ({"n_samples": -5}, "n_samples", False),
        ({"n_samples": 1}, "n_samples", False),
        ({"n_samples": 10.5}, "n_samples", True),
        ({"n_samples": True}, "n_samples", True),
        ({"t_eval": [0.0, float("nan"), 1.0]}, "t_eval", False),
        ({"t_eval": [0.0, float("inf")]}, "t_eval", False),
        ({"t_eval": [0.0, 2.0, 1.0]}, "t_eval", False),
        ({"t_eval": [-1.0, 0.0, 1.0]}, "t_eval", False),
        ({"t_eval": [0.0, 2e7]}, "t_eval", False),
        ({"t_eval": [[0.0, 1.0]]}, "t_eval", False),
        ({"t_eval": ["a", "b"]}, "t_eval", True),
        ({"horizon": -1.0}, "horizon", False),
        ({"horizon": float("nan")}, "horizon", False),
        ({"horizon": 1e300}, "horizon", False),
        ({"horizon": "long"}, "horizon", True),
        ({"trajectory": "yes"}, "trajectory", True),
    ],
)
def test_simulate_refuses_bad_arguments_naming_them(kwargs, key, wrong_type):
    with pytest.raises(ConfigError) as info:
        simulate(SHORT, **kwargs)
    assert info.value.key == key
    assert str(info.value).startswith(f"{key}: must be")
    assert isinstance(info.value, CdprTmdError)
    assert isinstance(info.value, TypeError) == wrong_type


def test_unsorted_t_eval_says_where():
    with pytest.raises(ConfigError, match=r"t_eval\[2\] = 1 s comes after t_eval\[1\] = 2 s"):
        simulate(SHORT, t_eval=[0.0, 2.0, 1.0])


@pytest.mark.parametrize("case", ["paper", None, 3, {"tmd": {"mass": 0.06}}])
def test_simulate_refuses_what_is_not_a_case(case):
    with pytest.raises(ConfigTypeError, match=r"^case: must be a Case") as info:
        simulate(case)
    assert isinstance(info.value, TypeError) and info.value.key == "case"
    if case == "paper":
        assert "Case.paper()" in str(info.value) and "load_case" in str(info.value)


@pytest.mark.parametrize(
    ("cases", "kwargs", "key", "match"),
    [
        ([1, 2], {}, "cases", "item 0 is not a Case: int 1"),
        ([Case.paper(), "paper"], {}, "cases", "item 1 is not a Case: str 'paper'"),
        ("paper", {}, "cases", "sequence of Case"),
        (Case.paper(), {}, "cases", r"one Case \(use simulate"),
        (7, {}, "cases", "sequence of Case"),
        ([Case.paper()], {"chunk_size": 0}, "chunk_size", "an integer >= 1, got 0"),
        ([Case.paper()], {"lanes": 0}, "lanes", r"integer in \[1, 16\]"),
        ([], {"lanes": 99}, "lanes", r"integer in \[1, 16\]"),
        ([Case.paper()], {"progress": 5}, "progress", "callable"),
    ],
)
def test_simulate_batch_refuses_bad_arguments_naming_them(cases, kwargs, key, match):
    with pytest.raises(ConfigError, match=match) as info:
        simulate_batch(cases, **kwargs)
    assert info.value.key == key and str(info.value).startswith(f"{key}: ")


# --- BatchResult as a dataset / data frame ---------------------------------------------


def _batch() -> tuple[list[Case], BatchResult]:
    cases = [Case.paper(), SHORT, Case.paper().without_tmd()]
    return cases, simulate_batch(cases)


@pytest.mark.slow
def test_batch_to_xarray_has_the_results_names_and_units():
    cases, batch = _batch()
    ds = batch.to_xarray()
    assert ds.sizes == {"case": 3, "state": 4}
    units = {
        "settling_time": "s", "peak": "m", "band": "m", "t_end": "s", "t_peak": "s",
        "last_reentry": "s", "certified_time": "s", "energy_initial": "J",
        "energy_final": "J", "n_steps": "1", "n_rejected": "1", "n_fev": "1",
    }  # fmt: skip
    for name, unit in units.items():
        assert ds[name].attrs["units"] == unit, name
        assert ds[name].dims == ("case",)
    np.testing.assert_array_equal(ds["settling_time"].values, batch.settling_time)
    np.testing.assert_array_equal(ds["peak"].values, batch.peak)
    np.testing.assert_array_equal(ds["n_fev"].values, batch.n_fev)
    assert ds["status"].dtype == np.int32
    np.testing.assert_array_equal(ds["status"].values, batch.status)
    assert ds["status"].attrs["flag_values"] == [int(s) for s in Status]
    assert "settled" in ds["status"].attrs["flag_meanings"].split()
    system = get_system(cases[0].system_kind)
    assert list(ds["state"].values) == list(system.states)
    assert ds["final_state"].attrs["state_units"].split() == list(system.state_units)
    np.testing.assert_array_equal(ds["final_state"].values, batch.final_state)
    assert ds.attrs["units"].startswith("SI")
    assert batch.to_xarray(dim="design").sizes["design"] == 3
    with pytest.raises(ConfigError, match="^dim: "):
        batch.to_xarray(dim="state")


def test_batch_to_dataframe_when_pandas_is_present():
    pytest.importorskip("pandas")
    cases, batch = _batch()
    df = batch.to_dataframe()
    assert len(df) == 3 and df.index.name == "case"
    np.testing.assert_array_equal(df["settling_time"].to_numpy(), batch.settling_time)
    np.testing.assert_array_equal(df["status"].to_numpy(), batch.status)
    np.testing.assert_array_equal(df["final_z1"].to_numpy(), batch.final_state[:, 0])
    assert df.attrs["units"]["settling_time"] == "s" and df.attrs["units"]["final_v1"] == "m/s"
    assert set(df.attrs["units"]) == set(df.columns)


# --- load_case -------------------------------------------------------------------------


def test_load_case_takes_a_list_of_set_items():
    case = load_case(["tmd.mass=0.06", "pose.x=0.1"])
    assert case.tmd.mass == 0.06 and case.x == 0.1
    assert case == load_case(None, ["tmd.mass=0.06", "pose.x=0.1"])
    assert load_case(None, "tmd.mass=0.06").tmd.mass == 0.06  # one string: one item


@pytest.mark.parametrize(
    ("args", "key", "wrong_type"),
    [
        ((["tmd.mass=0.06"], ["tmd.stiffness=20"]), "path", False),
        ((42,), "path", True),
        (([0.06],), "overrides", True),
        ((None, [0.06]), "overrides", True),
        ((None, 5), "overrides", True),
    ],
)
def test_load_case_refuses_bad_arguments_naming_them(args, key, wrong_type):
    with pytest.raises(ConfigError) as info:
        load_case(*args)
    assert info.value.key == key and isinstance(info.value, TypeError) == wrong_type


def test_load_case_list_items_are_checked_as_set_items():
    with pytest.raises(ConfigError) as info:
        load_case(["tmd.mass=-1"])
    assert info.value.key == "tmd.mass"


# --- provenance of datasets made from the API ------------------------------------------


def _load_toml(text: str, tmp_path) -> Case:
    p = tmp_path / "provenance.toml"
    p.write_text(text)
    return load_case(p)


@pytest.mark.parametrize(
    "case",
    [
        Case.paper(),
        Case.paper().replace(
            stiffness=TABLE_I_STIFFNESS, damping=TABLE_I_DAMPING, pretension=(40, 50, 60, 55),
            x=0.1, y=-0.05, air_damping=0.1,
        ),
        Case.paper().replace(stiffness=LinearLaw(-2e4, 3.1e4), damping=LinearLaw(0.5, 0.3)),
        Case.paper().replace(
            tmd=dataclasses.replace(Case.paper().tmd, kind="electromagnetic", inductance=0.01)
        ),
        Case.paper().replace(
            tmd=TMD(0.03, 10.0, 0.1), extra_tmds=(TMD(0.027, 12.0, 0.2),)
        ),
        Case.paper().without_tmd().replace(model="linear", solver=Solver(t_max=50.0)),
        Case.paper().replace(  # the rigid body: inertia, rotational damping, TMD positions
            model="rigid_body", inertia=(0.001, 0.0012, 0.002), rotational_damping=0.001,
            tmd=TMD(0.03, 10.0, 0.1, position=(0.02, -0.01)),
            extra_tmds=(TMD(0.027, 12.0, 0.2, position=(-0.02, 0.0)),),
        ),
    ],
)  # fmt: skip
def test_config_from_case_loads_back_to_the_same_case(case, tmp_path):
    assert _load_toml(config_to_toml(config_from_case(case)), tmp_path) == case


@pytest.mark.slow
def test_sweep_and_workspace_from_the_api_carry_their_configuration(tmp_path):
    from cdpr_tmd.studies.sweep import run_sweep
    from cdpr_tmd.studies.workspace import run_workspace

    case = Case.paper().replace(air_damping=0.07, x=0.05)
    ds, _ = run_sweep(case, [0.05], [20.0])
    assert _load_toml(ds.attrs["config_toml"], tmp_path) == case
    ws, _ = run_workspace(case, [0.1], [-0.1])
    assert _load_toml(ws.attrs["config_toml"], tmp_path) == case
    # A configuration given is kept as it is.
    ds2, _ = run_sweep(case, [0.05], [20.0], config_toml="# mine\n")
    assert ds2.attrs["config_toml"] == "# mine\n"


@pytest.mark.parametrize(
    ("grids", "key"),
    [
        (([], [20.0]), "masses"),
        (([0.05], []), "stiffnesses"),
        (([0.05, float("nan")], [20.0]), "masses"),
        (([[0.05]], [20.0]), "masses"),
    ],
)
def test_sweep_refuses_an_empty_or_bad_grid_naming_it(grids, key):
    from cdpr_tmd.studies.sweep import run_sweep

    with pytest.raises(ConfigError, match="non-empty 1-D array of finite") as info:
        run_sweep(Case.paper(), *grids)
    assert info.value.key == key


@pytest.mark.parametrize(("grids", "key"), [(([], [0.0]), "xs"), (([0.0], []), "ys")])
def test_workspace_refuses_an_empty_grid_naming_it(grids, key):
    from cdpr_tmd.studies.workspace import run_workspace

    with pytest.raises(ConfigError, match="empty grid") as info:
        run_workspace(Case.paper(), *grids)
    assert info.value.key == key
