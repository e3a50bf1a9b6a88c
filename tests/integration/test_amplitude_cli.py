"""``cdpr-tmd amplitude`` on a reduced grid: files, JSON, and the optimum's trend."""

from __future__ import annotations

import json

import pytest

from cdpr_tmd.catalog import open_results
from cdpr_tmd.cli.main import main

SMALL = ["amplitude.n_impulses=3", "amplitude.backbone_points=4", "amplitude.backbone_periods=4",
         "amplitude.stiffness_min=14", "amplitude.stiffness_max=22", "amplitude.stiffness_step=1",
         "amplitude.n_dampings=2"]  # fmt: skip


@pytest.mark.slow
def test_amplitude_writes_its_file_figure_and_summary(tmp_path, capsys):
    args = [a for s in SMALL for a in ("--set", s)]
    assert main(["amplitude", "--out", str(tmp_path), "--json", "--quiet", *args]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["n_simulations"] == 4 + 3 * (1 + 9 * 3)
    ds = open_results(tmp_path / "amplitude.nc", "amplitude")
    assert ds["settling_time"].shape == (3, 3, 9)
    assert (tmp_path / "amplitude.png").is_file()
    f = [b["frequency"] for b in s["backbone"]]
    assert f == sorted(f)
    assert "Den Hartog" in s["paragraph"]


def test_bad_amplitude_input_exits_2(capsys):
    assert main(["amplitude", "--set", "amplitude.stiffness_min=40"]) == 2
    assert "amplitude.stiffness_max" in capsys.readouterr().err
