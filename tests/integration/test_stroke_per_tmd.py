"""``simulate`` with ``[[tmd]]`` warns about each TMD's stroke (issue 16, item 5), each
measured by the one definition (``model.validity.tmd_strokes``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_case
from cdpr_tmd.model.validity import STROKE_FRACTION_OF_FRAME, frame_span, tmd_strokes
from cdpr_tmd.numerics.engine import simulate

TWO = """
[excitation]
impulse = 60.0
[[tmd]]
mass = 0.03
stiffness = 2.0
damping = 0.001
[[tmd]]
mass = 0.02
stiffness = 1.5
damping = 0.001
"""


@pytest.mark.slow
def test_simulate_warns_about_every_tmds_stroke(tmp_path, capsys):
    cfg = tmp_path / "two.toml"
    cfg.write_text(TWO, encoding="utf-8")
    sets = ["--set", "solver.t_max=20"]
    assert main(["simulate", str(cfg), "--json", "--csv", str(tmp_path / "r.csv"), *sets]) == 0
    warnings = json.loads(capsys.readouterr().out)["warnings"]
    case = load_case(str(cfg), ["solver.t_max=20"])
    traj = simulate(case, t_eval=np.linspace(0.0, 20.0, 2001)).trajectory
    strokes = tmd_strokes(case, traj.y)
    limit = STROKE_FRACTION_OF_FRAME * frame_span(case)
    assert len(strokes) == 2 and min(strokes) > limit  # both beyond: both warned
    for j in (1, 2):
        assert sum(w.startswith(f"TMD {j} stroke") for w in warnings) == 1
