"""The 3-DOF study (``cdpr-tmd platform3dof``) on reduced grids."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cdpr_tmd import Case
from cdpr_tmd.catalog import RunContext, open_results
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.studies.platform3dof import platform3dof_summary, run_platform3dof_study
from cdpr_tmd.workflows.driver import run_study

SMALL = ["platform3dof.nx=3", "platform3dof.ny=3", "platform3dof.n_samples=1501"]


@pytest.fixture(scope="module")
def mirrored():
    """A grid symmetric about x = 0 and y = 0 (x, y in {-0.3, 0, 0.3})."""
    xs = np.array([-0.3, 0.0, 0.3])
    return run_platform3dof_study(Case.paper(), xs, xs, window=2.0, n_samples=1001)


@pytest.mark.slow
def test_mirror_poses_give_the_same_settling_times_and_in_plane_motion(mirrored):
    ds = mirrored
    for tl in ("no_tmd", "tmd"):
        for var in ("settling_time_3dof", "settling_time_1dof", "settling_time_1dof_eq"):
            a = ds[f"{var}_{tl}"].values
            assert np.all(np.isfinite(a))
            assert np.allclose(a, a[:, ::-1], rtol=1e-6), (var, tl)  # x -> -x
            assert np.allclose(a, a[::-1, :], rtol=1e-6), (var, tl)  # y -> -y
        d = ds[f"difference_{tl}"].values
        assert np.allclose(d, d[::-1, ::-1], rtol=0, atol=1e-5)
        ix, iy = ds[f"inplane_x_{tl}"].values, ds[f"inplane_y_{tl}"].values
        assert np.allclose(ix, ix[::-1, ::-1], rtol=1e-4)
        # The square robot is also symmetric under x <-> y: |x1| at (x, y) is |y1| at (y, x).
        assert np.allclose(ix, iy.T, rtol=1e-4)


@pytest.mark.slow
def test_centre_agrees_with_the_1dof_model(mirrored):
    ds = mirrored.sel(x=0.0, y=0.0)
    for tl in ("no_tmd", "tmd"):
        t3, t1 = float(ds[f"settling_time_3dof_{tl}"]), float(ds[f"settling_time_1dof_{tl}"])
        # Default tolerances: the two solvers' step sequences differ (measured 3e-6 s).
        assert abs(t3 - t1) <= 1e-6 * t1 + 1e-5
        assert float(ds[f"settling_time_1dof_eq_{tl}"]) == t1  # same tensions: same model
        assert float(ds[f"inplane_x_{tl}"]) < 1e-14
        assert float(ds["tension_min"]) == float(ds["tension_max"]) == 50.0


@pytest.mark.slow
def test_off_centre_the_platform_moves_in_plane_and_settles_differently(mirrored):
    ds = mirrored.sel(x=0.3, y=-0.3)
    for tl in ("no_tmd", "tmd"):
        assert 1e-5 < float(ds[f"inplane_x_{tl}"]) < 0.1 * float(ds[f"peak_3dof_{tl}"])
        assert abs(float(ds[f"difference_{tl}"])) > 1e-3
        # The shares add up to the difference.
        total = float(ds[f"difference_tension_{tl}"]) + float(ds[f"difference_inplane_{tl}"])
        assert total == pytest.approx(float(ds[f"difference_{tl}"]), abs=1e-9)


@pytest.mark.slow
def test_study_writes_a_labelled_file_and_reuses_it(tmp_path):
    cfg = load_config(overrides=SMALL)
    s = run_study("platform3dof", cfg, RunContext(Path(tmp_path), quiet=True))
    assert s["n_computed"] == 8 * 9
    ds = open_results(s["file"], "platform3dof")
    assert ds["settling_time_3dof_tmd"].attrs["units"] == "s"
    assert ds["inplane_x_tmd"].attrs["units"] == "m"
    assert ds.attrs["study_key"] and ds.attrs["config_toml"]
    assert {p.rsplit("/", 1)[-1] for p in s["figures"]} >= {
        "platform3dof_difference.png",
        "platform3dof_inplane.png",
    }
    assert platform3dof_summary(ds) == s["stats"]
    again = run_study("platform3dof", cfg, RunContext(Path(tmp_path), quiet=True))
    assert again["n_computed"] == 0


@pytest.mark.slow
def test_cli_json_and_bad_keys(tmp_path, capsys):
    out = tmp_path / "p3"
    args = ["platform3dof", "--out", str(out), "--json", "--quiet"]
    assert main([*args, *sum((["--set", s] for s in SMALL), [])]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["stats"]["tmd"]["inplane_x"]["max_abs"] > 0
    for bad, key in (
        ("platform3dof.window=0", "platform3dof.window"),
        ("platform3dof.n_samples=1", "platform3dof.n_samples"),
        ("tension.minimum=-1", "tension.minimum"),
        ("platform3dof.bogus=1", "platform3dof.bogus"),
    ):
        assert main([*args, "--set", bad]) == 2
        assert key in capsys.readouterr().err
    # A grid reaching the frame's edge, where no tension distribution exists.
    edge = ["--set", "workspace.x_max=0.45", "--set", "platform3dof.nx=2",
            "--set", "platform3dof.ny=1", "--set", "workspace.y_min=0",
            "--set", "workspace.y_max=0"]  # fmt: skip
    assert main([*args, *edge]) == 2
    err = capsys.readouterr().err
    assert "tension.minimum" in err and "x=0.45 m" in err


def test_study_limit_names_the_grid_keys():
    cfg = load_config(overrides=["platform3dof.nx=200", "platform3dof.ny=200",
                                 "limits.max_simulations=100000"])  # fmt: skip
    with pytest.raises(ConfigError) as info:
        run_study("platform3dof", cfg, RunContext(Path("unused"), quiet=True))
    assert info.value.key == "platform3dof.nx/platform3dof.ny"
