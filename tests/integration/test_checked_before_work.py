"""Inputs that a run takes are refused before its first simulation, naming the key, and
a study's results file is reused whatever the TMD's ``enabled`` flag (found by the
review of the declared sweep and workspace studies)."""

from __future__ import annotations

import pytest

from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.workflows.paper import workspace_study
from small_grids import SMALL_WS


def _sets(items):
    return sum((["--set", s] for s in items), [])


@pytest.mark.parametrize(
    ("items", "key"),
    [
        (["linear.mode=2"], "linear.mode"),  # a point model has one mode
        (["optimize.mass=[1e-300, 0.05]"], "optimize.mass"),  # not a TMD the model takes
    ],
)
def test_reproduce_refuses_before_its_first_study(items, key, tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["reproduce", "--paper-only", "--quiet", "--out", str(out), *_sets(items)]) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()  # nothing written: refused before any work


def test_linear_out_refuses_a_pose_grid_over_the_limit(tmp_path, capsys):
    items = ["workspace.nx=2000", "workspace.ny=2000"]  # 4e6 linearisations
    assert main(["linear", "--out", str(tmp_path / "l"), *_sets(items)]) == 2
    err = capsys.readouterr().err
    assert "workspace.nx/workspace.ny" in err and "4000000 poses" in err
    assert not (tmp_path / "l").exists()


@pytest.mark.slow  # off-centre poses: the 4-entry kernel
def test_the_workspace_file_is_reused_with_a_disabled_tmd(tmp_path):
    cfg = load_config(overrides=[*SMALL_WS, "tmd.enabled=false"])
    first = workspace_study(cfg, tmp_path, quiet=True, figures=False)
    again = workspace_study(cfg, tmp_path, quiet=True, figures=False)
    assert first["n_computed"] == first["n_simulations"] == 18
    assert again["n_computed"] == 0  # the same study key: reused
    assert not any((tmp_path / ".checkpoints").glob("*"))  # its checkpoints removed
    assert first["tmd"]["mass"] == cfg["tmd"]["mass"]  # the configured TMD, switched on
