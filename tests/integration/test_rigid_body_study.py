"""The rigid-body study (``cdpr-tmd rigidbody``, ``docs/rigid_body.md``) on a reduced
grid: its results file, figure and report, their reuse, and what its numbers must
satisfy whatever they are."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from cdpr_tmd.catalog import RunContext
from cdpr_tmd.config import load_config
from cdpr_tmd.workflows.driver import run_study

GRID = ["rigidbody.nx=2", "rigidbody.ny=2", "workspace.x_min=0", "workspace.x_max=0.3",
        "workspace.y_min=-0.3", "workspace.y_max=0", "rigidbody.t_max=40"]  # fmt: skip


@pytest.mark.slow
def test_study_files_numbers_and_reuse(tmp_path):
    cfg = load_config(None, GRID)
    s = run_study("rigidbody", cfg, RunContext(tmp_path, quiet=True))
    assert s["n_simulations"] == 8 * 4 and s["n_computed"] == 32
    assert (tmp_path / "rigidbody.nc").is_file() and (tmp_path / "rigidbody.md").is_file()
    assert any(f.endswith("rigidbody_maps.png") for f in s["figures"])
    assert "rigid body" in (tmp_path / "rigidbody.md").read_text()
    with xr.open_dataset(tmp_path / "rigidbody.nc") as ds:
        x, y = list(ds["x"].values), list(ds["y"].values)
        c = (y.index(0.0), x.index(0.0))
        o = (y.index(-0.3), x.index(0.3))
        f = {k: ds[f"frequency_rigid_{k}"].values for k in ("third", "x1", "x3")}
        # At the centre heave does not couple to tilt: every inertia, the 1-DOF frequency.
        for k in f:
            assert f[k][c] == pytest.approx(ds["frequency_1dof"].values[c], rel=1e-6)
        # A larger mass matrix lowers every eigenvalue (Rayleigh).
        assert f["x3"][o] < f["x1"][o] < f["third"][o]
        assert f["x1"][o] < ds["frequency_3dof"].values[o]
        # At the centre two half TMDs at opposite edges act as the one at the centre,
        # and the rigid body as the 1-DOF model.
        tc = ds["settling_time_rigid_centre"].values[c]
        assert np.isfinite(tc)
        assert ds["settling_time_rigid_two"].values[c] == pytest.approx(tc, abs=1e-5)
        assert ds["settling_time_1dof_tmd"].values[c] == pytest.approx(tc, abs=1e-5)
        # Off the centre, an edge TMD is not the centre one.
        assert ds["settling_time_rigid_offset"].values[o] != pytest.approx(
            ds["settling_time_rigid_centre"].values[o], abs=1e-3
        )
        # Every time is a certified settling or a last re-entry before rigidbody.t_max
        # (status 1), never later than it; the counts say how many are which.
        for run, st in s["stats"]["settling_time"].items():
            t, status = ds[f"settling_time_{run}"].values, ds[f"status_{run}"].values
            assert np.all(t[np.isfinite(t)] <= 40.0)
            assert st["not_certified"] == np.count_nonzero(np.isfinite(t) & (status == 1))
            assert st["not_settled"] == np.count_nonzero(~np.isfinite(t))
        # The 1-DOF model holds exactly at the centre, so at least that pose is within.
        h = s["stats"]["holds"]["tmd"]
        assert h["n_within"] >= 1 and h["farthest_within"] >= 0.0
        rel = abs(
            ds["settling_time_rigid_centre"].values / ds["settling_time_1dof_tmd"].values - 1
        )
        assert h["largest"] == pytest.approx(np.nanmax(rel))
        assert h["n_within"] == np.count_nonzero(rel <= 0.05)
    assert s["t_max"] == 40.0 and s["grid"] == [2, 2]
    md = (tmp_path / "rigidbody.md").read_text()
    assert "Where the paper's 1-DOF model holds" in md and "not certified" in md
    again = run_study("rigidbody", cfg, RunContext(tmp_path, quiet=True))
    assert again["n_computed"] == 0
    assert again["stats"] == s["stats"]


def test_its_pose_grid_and_t_max_are_its_own():
    """The study's poses are rigidbody.nx x rigidbody.ny over the workspace extent (the
    workspace study's nx, ny untouched), its simulations run to rigidbody.t_max, and
    the grid is checked naming its key."""
    from cdpr_tmd.catalog import get_study
    from cdpr_tmd.errors import ConfigError
    from cdpr_tmd.workflows.driver import prepare

    cfg = load_config(None, ["rigidbody.nx=3", "rigidbody.ny=4", "rigidbody.t_max=123"])
    _, s = prepare(get_study("rigidbody"), cfg)
    w = cfg["workspace"]
    assert s.xs == tuple(np.round(np.linspace(w["x_min"], w["x_max"], 3), 12))
    assert s.ys == tuple(np.round(np.linspace(w["y_min"], w["y_max"], 4), 12))
    assert s.case.solver.t_max == 123.0 and s.size == 8 * 12
    assert cfg["workspace"]["nx"] == 25  # the workspace study's grid is not this one
    with pytest.raises(ConfigError, match="rigidbody.nx"):
        prepare(get_study("rigidbody"), load_config(None, ["rigidbody.nx=1"]))


def test_it_is_one_of_reproduces_studies_and_skips_an_electromagnetic_tmd():
    from cdpr_tmd.workflows.beyond import beyond
    from cdpr_tmd.workflows.driver import not_applicable

    assert "rigidbody" in beyond()
    cfg = load_config(None, ["tmd.kind=electromagnetic"])
    assert "mechanical" in not_applicable(cfg)["rigidbody"]


@pytest.mark.slow
def test_study_size_limit_exits_2():
    out = subprocess.run(
        [sys.executable, "-m", "cdpr_tmd", "rigidbody", "--set", "limits.max_simulations=10",
         "--out", "/nonexistent/never"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 2
    assert "limits.max_simulations" in out.stderr and "Traceback" not in out.stderr


@pytest.mark.slow
def test_a_tmd_off_the_platform_exits_2(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "cdpr_tmd", "rigidbody", "--json", "--set",
         "model.kind=rigid_body", "--set", "tmd.position=[0.2, 0]", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 2 and out.stdout == ""
    assert "tmd.position" in out.stderr and "outside the platform" in out.stderr
