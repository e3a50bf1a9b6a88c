"""``simulate``'s outputs and exit status: an unwritable --csv/--plot names its option
(status 2), a failed simulation exits 1, an unsettled one 0 (its plot says so), and a
reader that closes stdout early gets no error message.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cdpr_tmd.cli.main import EXIT_BROKEN_PIPE, main

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.mark.parametrize("option, name", [("--csv", "z.csv"), ("--plot", "z.png")])
def test_unwritable_output_names_its_option(tmp_path, capsys, option, name):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    target = blocker / name
    rc = main(["simulate", "--set", "solver.t_max=1", option, str(target)])
    out, err = capsys.readouterr()
    assert rc == 2
    line = err.strip()
    assert "\n" not in line and "Traceback" not in err
    assert line.startswith(f"cdpr-tmd: error: {option}: ")
    assert str(target) in line and "is a file, not a folder" in line
    assert not target.exists()
    assert not [p for p in tmp_path.rglob("*") if p.name.endswith(".partial")]


def test_failed_simulation_exits_1_and_still_reports(capsys):
    rc = main(["simulate", "--json", "--set", "solver.max_steps=10"])
    out, err = capsys.readouterr()
    assert rc == 1
    d = json.loads(out)
    assert d["status"] == "FAILED_MAX_STEPS"
    assert d["message"] == "failed: solver.max_steps reached"
    assert d["settling_time"] is None
    assert isinstance(d["warnings"], list)


def test_failed_simulation_with_trajectory_has_no_spurious_stroke_warning(tmp_path, capsys):
    # The samples after the last step of a failed run are NaN (not computed); they are
    # not a TMD stroke beyond the frame.
    csv_path = tmp_path / "z.csv"
    rc = main(["simulate", "--json", "--set", "solver.max_steps=10", "--csv", str(csv_path)])
    out, _ = capsys.readouterr()
    assert rc == 1
    assert csv_path.exists()
    assert not [w for w in json.loads(out)["warnings"] if "stroke" in w]


@pytest.mark.slow
def test_unsettled_simulation_exits_0_and_its_plot_is_marked(tmp_path, capsys, monkeypatch):
    import cdpr_tmd.output.plots as plots

    seen = {}
    real, real_save = plots.plot_response, plots.save

    def spy(*args, **kwargs):
        seen.update(kwargs)
        return real(*args, **kwargs)

    def save_spy(fig, paths, **kwargs):
        seen["key"] = kwargs.get("key")
        return real_save(fig, paths, **kwargs)

    monkeypatch.setattr(plots, "plot_response", spy)
    monkeypatch.setattr(plots, "save", save_spy)
    png = tmp_path / "z.png"
    rc = main(["simulate", "--set", "solver.t_max=1", "--plot", str(png)])
    out, _ = capsys.readouterr()
    assert rc == 0
    assert "not settled" in out
    assert png.stat().st_size > 0
    assert seen["note"] == "not settled by t_max"
    assert seen["key"] == "--plot"


def test_settled_simulation_plot_has_no_note(tmp_path, capsys, monkeypatch):
    import cdpr_tmd.output.plots as plots

    seen = {}
    real = plots.plot_response

    def spy(*args, **kwargs):
        seen.update(kwargs)
        return real(*args, **kwargs)

    monkeypatch.setattr(plots, "plot_response", spy)
    rc = main(["simulate", "--plot", str(tmp_path / "z.svg")])
    capsys.readouterr()
    assert rc == 0
    assert seen["note"] is None


@pytest.mark.slow
def test_broken_pipe_is_quiet():
    """stdout closed before simulate writes: no "Broken pipe" error, no traceback."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "cdpr_tmd", "simulate", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=_env(),
    )
    proc.stdout.close()  # the reader is gone before the child has printed anything
    _, err = proc.communicate(timeout=600)
    err = err.decode()
    assert proc.returncode == EXIT_BROKEN_PIPE == 141
    assert "Broken pipe" not in err and "BrokenPipeError" not in err
    assert "Traceback" not in err and "Exception ignored" not in err
    assert err == ""


@pytest.mark.slow
def test_broken_pipe_through_head():
    """The README's ``simulate --json | head -c 1``: head gets its byte, nothing on stderr."""
    sim = subprocess.Popen(
        [sys.executable, "-m", "cdpr_tmd", "simulate", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=_env(),
    )
    head = subprocess.run(["head", "-c", "1"], stdin=sim.stdout, capture_output=True)
    sim.stdout.close()
    _, err = sim.communicate(timeout=600)
    assert head.stdout == b"{"
    assert sim.returncode in (0, EXIT_BROKEN_PIPE)
    assert err.decode() == ""
