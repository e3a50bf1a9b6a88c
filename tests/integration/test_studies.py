"""Studies: sweep and workspace against one-by-one simulation, symmetry, resume,
atomic writes, path confinement, results-file checks, report and figures."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from cdpr_tmd.catalog import open_results
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.errors import ConfigError, ResultsFileError
from cdpr_tmd.fileio import atomic_write, confined
from cdpr_tmd.model.case import Case
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.studies.sweep import run_sweep, sweep_optimum
from cdpr_tmd.studies.workspace import mirror_quadrant, run_workspace
from cdpr_tmd.workflows.paper import sweep_study, workspace_study
from small_grids import SMALL_SWEEP, SMALL_WS


def test_small_sweep_matches_one_by_one_simulation():
    case = Case()
    masses = np.array([0.05, 0.08])
    stiff = np.array([12.0, 18.0, 24.0])
    ds, stats = run_sweep(case, masses, stiff)
    assert stats.n_computed == 1 + masses.size * stiff.size
    for i, m in enumerate(masses):
        for j, k in enumerate(stiff):
            r = simulate(case.with_tmd(mass=m, stiffness=k))
            assert ds.settling_time.values[i, j] == r.settling_time
    r0 = simulate(case.without_tmd())
    assert float(ds.settling_time_no_tmd) == r0.settling_time
    opt = sweep_optimum(ds)
    assert opt["optimum_settling_time"] == np.nanmin(ds.settling_time.values)
    i, j = np.unravel_index(np.nanargmin(ds.settling_time.values), ds.settling_time.shape)
    assert (opt["optimum_mass"], opt["optimum_stiffness"]) == (masses[i], stiff[j])
    assert opt["reduction_percent"] == pytest.approx(
        100 * (1 - opt["optimum_settling_time"] / r0.settling_time)
    )
    # Restricting the grid never gives a better optimum than the full grid.
    sub = sweep_optimum(ds, stiffness_max=18.0)
    assert sub["optimum_settling_time"] >= opt["optimum_settling_time"]
    assert sub["grid_stiffnesses"][1] == 18.0


@pytest.mark.slow
def test_extended_sweep_entirely_beyond_the_stated_grid(tmp_path, capsys):
    """--extended with every stiffness above sweep.stiffness_max: the stated sub-grid
    is empty, so it has no optimum (not a traceback)."""
    rc = main([
        "sweep", "--extended", "--json", "--quiet", "--out", str(tmp_path),
        "--set", "sweep.mass_max=0.056", "--set", "sweep.stiffness_min=24",
        "--set", "sweep.stiffness_max=15", "--set", "sweep.extended_stiffness_max=24.8",
    ])  # fmt: skip
    out, err = capsys.readouterr()
    assert rc == 0, err
    s = json.loads(out)
    assert s["grid_stiffnesses"] == [24.0, 24.8, 3]
    assert s["optimum_stiffness"] is not None
    st = s["stated_grid"]
    assert st["grid_stiffnesses"] == [None, None, 0]
    assert st["optimum_mass"] is None and st["optimum_settling_time"] is None


@pytest.mark.slow
def test_small_workspace_matches_simulation_and_is_symmetric():
    case = Case().with_tmd(mass=0.06, stiffness=17.8)
    xs = np.array([-0.25, 0.0, 0.25])
    ys = np.array([-0.2, 0.0, 0.2])
    ds, _ = run_workspace(case, xs, ys)
    t_no = ds.settling_time_no_tmd.values
    t_tm = ds.settling_time_tmd.values
    for iy, y in enumerate(ys):
        for ix, x in enumerate(xs):
            r = simulate(case.at_pose(x, y))
            assert t_tm[iy, ix] == r.settling_time
    for t in (t_no, t_tm):
        np.testing.assert_allclose(t, t[:, ::-1], rtol=1e-9)  # x -> -x
        np.testing.assert_allclose(t, t[::-1, :], rtol=1e-9)  # y -> -y
    red = ds.reduction_percent.values
    np.testing.assert_allclose(red, 100 * (1 - t_tm / t_no))
    # The reduction at the centre is larger than at the far corner (Fig. 15).
    assert red[1, 1] > red[0, 2]


@pytest.mark.slow
def test_mirror_quadrant_equals_direct_full_grid():
    case = Case().with_tmd(mass=0.06, stiffness=17.8)
    q, _ = run_workspace(case, np.array([0.0, 0.2]), np.array([-0.2, 0.0]))
    full, _ = run_workspace(case, np.array([-0.2, 0.0, 0.2]), np.array([-0.2, 0.0, 0.2]))
    m = mirror_quadrant(q)
    np.testing.assert_array_equal(m.x.values, full.x.values)
    np.testing.assert_array_equal(m.y.values, full.y.values)
    np.testing.assert_allclose(
        m.settling_time_tmd.values, full.settling_time_tmd.values, rtol=1e-9
    )


class Interrupt(Exception):
    pass


def _strip(ds: xr.Dataset) -> xr.Dataset:
    """Without the start time and the checksum that covers it."""
    ds = ds.copy()
    ds.attrs.pop("created")
    ds.attrs.pop("content_sha256")
    return ds


@pytest.mark.slow
def test_resume_after_interrupt_gives_identical_file_and_counts(tmp_path):
    cfg = load_config(overrides=SMALL_SWEEP)  # 1 + 3 x 4 = 13 simulations
    calls = []

    def stop_after_two(i):
        calls.append(i)
        if len(calls) == 2:
            raise Interrupt

    with pytest.raises(Interrupt):
        sweep_study(cfg, tmp_path / "a", chunk_size=4, on_chunk_done=stop_after_two, figures=False)
    assert not (tmp_path / "a" / "sweep.nc").exists()  # no partial results file
    s = sweep_study(cfg, tmp_path / "a", chunk_size=4, figures=False)
    assert s["n_reused"] == 8 and s["n_computed"] == 13 - 8
    ref = sweep_study(cfg, tmp_path / "b", chunk_size=4, figures=False)
    assert ref["n_computed"] == 13
    a = open_results(tmp_path / "a" / "sweep.nc")
    b = open_results(tmp_path / "b" / "sweep.nc")
    xr.testing.assert_identical(_strip(a), _strip(b))
    # Checkpoints are cleared once the file is written; a rerun reuses the file.
    assert not any((tmp_path / "a" / ".checkpoints").iterdir())
    again = sweep_study(cfg, tmp_path / "a", chunk_size=4, figures=False)
    assert again["n_computed"] == 0
    # A different configuration never reuses stale results.
    cfg2 = load_config(overrides=[*SMALL_SWEEP, "tmd.damping=0.3"])
    other = sweep_study(cfg2, tmp_path / "a", chunk_size=4, figures=False)
    assert other["n_computed"] == 13
    assert open_results(tmp_path / "a" / "sweep.nc").attrs["tmd_damping"] == 0.3


@pytest.mark.slow
def test_killed_cli_study_resumes(tmp_path):
    """A real SIGKILL midway through `cdpr-tmd workspace`, then a rerun."""
    out = tmp_path / "ws"
    args = [sys.executable, "-m", "cdpr_tmd", "workspace", "--out", str(out), "--quiet",
            "--json", "--set", "workspace.nx=16", "--set", "workspace.ny=16"]  # fmt: skip
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = out / ".checkpoints"

    def a_chunk_is_written() -> bool:
        try:
            return ckpt.exists() and any(ckpt.glob("*/chunk_*.npy"))
        except FileNotFoundError:  # a folder renamed into place while it was listed
            return False

    try:
        # A loaded machine may take minutes to compile before the first chunk: wait for
        # it (killing it before any chunk was written would leave nothing to resume).
        deadline = time.monotonic() + 900
        written = False
        while time.monotonic() < deadline and proc.poll() is None:
            written = a_chunk_is_written()
            if written:
                break
            time.sleep(0.01)
        killed = proc.poll() is None and written
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    if not killed:
        pytest.skip("the study finished (or wrote no chunk in 900 s) before it was killed")
    assert not (out / "workspace.nc").exists()
    done = proc.returncode
    assert done == -signal.SIGKILL
    res = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)
    assert summary["n_simulations"] == 512
    assert 0 < summary["n_computed"] <= 512 - 128


def test_atomic_write_keeps_old_file_on_failure(tmp_path):
    target = tmp_path / "f.txt"
    target.write_text("old")

    def bad(p: Path):
        p.write_text("partial")
        raise RuntimeError("crash while writing")

    with pytest.raises(RuntimeError):
        atomic_write(target, bad)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]


def test_output_paths_are_confined(tmp_path):
    with pytest.raises(ConfigError, match="outside the output folder"):
        confined(tmp_path, "../escape.nc")
    with pytest.raises(ConfigError):
        confined(tmp_path, "/etc/passwd")
    out = tmp_path / "out"
    out.mkdir()
    outside = tmp_path / "elsewhere.nc"
    (out / "sweep.nc").symlink_to(outside)
    rc = main(
        ["sweep", "--out", str(out), "--quiet", *sum((["--set", s] for s in SMALL_SWEEP), [])]
    )
    assert rc == 2
    assert not outside.exists()


def test_corrupted_and_foreign_files_give_clear_errors(tmp_path, capsys):
    bad = tmp_path / "bad.nc"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + os.urandom(200))
    with pytest.raises(ResultsFileError, match="not a readable"):
        open_results(bad)
    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(foreign, engine="h5netcdf")
    with pytest.raises(ResultsFileError, match="not a cdpr-tmd results file"):
        open_results(foreign)
    assert main(["plot", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "not a readable" in err and "Traceback" not in err
    assert main(["plot", str(tmp_path / "missing.nc")]) == 2


@pytest.mark.slow
def test_results_file_is_self_describing(tmp_path):
    cfg = load_config(overrides=SMALL_WS)
    workspace_study(cfg, tmp_path, figures=False)
    ds = open_results(tmp_path / "workspace.nc", study="workspace")
    assert ds.settling_time_tmd.dims == ("y", "x")
    assert ds.settling_time_tmd.attrs["units"] == "s"
    assert ds.x.attrs["units"] == "m"
    for key in ("config_toml", "package_version", "git_revision", "created", "study_key"):
        assert ds.attrs[key]
    assert "[tmd]" in ds.attrs["config_toml"]
    with pytest.raises(ResultsFileError, match="expected sweep"):
        open_results(tmp_path / "workspace.nc", study="sweep")


@pytest.mark.slow
def test_reproduce_on_reduced_grid_writes_report_and_figures(tmp_path, capsys):
    sets = sum(
        (["--set", s] for s in [*SMALL_SWEEP, *SMALL_WS, "sweep.extended_stiffness_max=26"]), []
    )
    rc = main(["reproduce", "--out", str(tmp_path), "--json", "--quiet", "--paper-only", *sets])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    md = (tmp_path / "report.md").read_text()
    html = (tmp_path / "report.html").read_text()
    # --paper-only: the studies beyond the paper are skipped, and the report says how to
    # run each (tests/integration/test_reproduce_beyond.py runs them).
    assert summary["beyond"] is None
    beyond = md[md.index("## Models beyond the paper") :]
    assert beyond.count("\n") <= 3 and "Skipped (`reproduce --paper-only`)" in beyond
    for study in ("electromagnetic", "platform3dof", "pretension"):
        assert f"`cdpr-tmd {study} --out DIR`" in beyond
        assert not (tmp_path / f"{study}.nc").exists()
        assert not (tmp_path / f"{study}.md").exists()
    for paper_number in ("162.66", "5.699", "96.51", "0.057", "22.6"):
        assert paper_number in md
    ours = summary["sweep"]["no_tmd_settling_time"]
    assert f"{ours:.5g}" in md
    assert f"{summary['sweep']['optimum_settling_time']:.5g}" in md
    assert "data:image/png;base64," in html
    assert "homogeneous except the corners" in md
    assert "Den Hartog" in md and "Why the optima differ" in md
    # The classic linear tunings against the time-domain optimum at the configured mass.
    lt = summary["linear_tunings"]
    assert "## Classic linear tunings vs the time-domain optimum" in md
    assert set(lt["tunings"]) == {"den_hartog", "h2", "max_decay", "max_decay_refined"}
    rows = lt["time_domain"]["tunings"]
    for name in ("den_hartog", "h2", "max_decay", "max_decay_refined"):
        assert f"{rows[name]['stiffness']:.5g}" in md
    opt = rows["time_domain_optimum"]["settling_time"]
    assert opt <= min(rows[n]["settling_time"] for n in ("den_hartog", "h2", "max_decay"))
    assert f"{opt:.4g}" in md
    assert lt["n_simulations"] <= 300  # reproduce stays cheap
    # The shipped calibrated preset, re-simulated: its residuals are in the report.
    preset = summary["calibrated_preset"]
    tol = load_config(preset["file"])["calibrate"]["tolerance"]
    for t in preset["targets"][:3]:
        assert abs(t["relative_error"]) <= tol, t
        assert f"{t['relative_error']:+.2e}" in md
    # ... and its column in the headline table, with its caveats and measured amplitude.
    head = md[md.index("## Paper vs. this run") :].split("\n\n")[1]
    assert "| Calibrated preset | Ours (documented defaults) |" in head.splitlines()[0]
    first = next(r for r in head.splitlines() if r.startswith("| Settling time without TMD"))
    assert f"{preset['targets'][0]['model']:.5g}" in first
    assert 0.1 < preset["peak_no_tmd"] / preset["cable_length"] < 1.0
    assert f"peak {preset['peak_no_tmd']:.2g} m without the TMD" in md
    assert "its fit is not unique" in md
    # The extended grid holds 22.6 N/m; the stated one stops at its own maximum.
    assert summary["sweep"]["grid_stiffnesses"][1] == 26.0
    assert summary["sweep"]["stated_grid"]["grid_stiffnesses"][1] == 22.0
    names = {p.name for p in tmp_path.iterdir()}
    for stem in ("fig06_spring_force", "fig07_damper_force", "fig10_sweep_surface",
                 "fig10_sweep_heatmap", "fig11_response_no_tmd", "fig12_response_tmd",
                 "fig13_workspace_no_tmd", "fig14_workspace_tmd", "fig15_workspace_reduction"):  # fmt: skip
        # PNG only by default (`reproduce --svg` also writes SVG)
        assert f"{stem}.png" in names and f"{stem}.svg" not in names
        png = (tmp_path / f"{stem}.png").read_bytes()
        assert png.startswith(b"\x89PNG") and len(png) > 5000
    # `plot FILE` redraws from the file alone.
    (tmp_path / "fig10_sweep_heatmap.png").unlink()
    assert main(["plot", str(tmp_path / "sweep.nc")]) == 0
    assert (tmp_path / "fig10_sweep_heatmap.png").stat().st_size > 5000


def test_study_bad_input_exit_2(capsys):
    assert main(["sweep", "--set", "sweep.mass_step=0", "--quiet"]) == 2
    assert "sweep.mass_step" in capsys.readouterr().err
    assert main(["workspace", "--set", "workspace.x_max=0.6", "--quiet"]) == 2
    assert "pose" in capsys.readouterr().err
    assert main(["sweep", "--set", "sweep.mass_min=0", "--quiet"]) == 2
    assert "sweep.mass_min" in capsys.readouterr().err


def test_executor_chunks_give_the_same_results():
    """Chunks submitted to an executor (the hook a Dask client plugs into) give the
    same array as the local run."""
    from concurrent.futures import ThreadPoolExecutor

    from cdpr_tmd.studies.runner import run_cases, study_key

    base = Case()
    cases = [base.with_tmd(mass=m, stiffness=k) for m in (0.05, 0.07) for k in (12, 16, 20)]
    cases.append(base.without_tmd())
    local, _ = run_cases(cases, key=study_key("t"), chunk_size=3)
    # One worker thread: numba's parallel kernels must not be entered from two Python
    # threads at once under every threading layer; Dask workers are processes.
    with ThreadPoolExecutor(max_workers=1) as ex:
        remote, stats = run_cases(cases, key=study_key("t"), chunk_size=3, executor=ex)
    np.testing.assert_array_equal(local, remote)
    assert stats.n_computed == len(cases)


@pytest.mark.slow
def test_sweep_workspace_figures_commands_json(tmp_path, capsys):
    sets = sum((["--set", s] for s in [*SMALL_SWEEP, *SMALL_WS]), [])
    assert main(["sweep", "--out", str(tmp_path / "s"), "--json", "--quiet", *sets]) == 0
    s = json.loads(capsys.readouterr().out)
    for key in ("optimum_mass", "optimum_stiffness", "optimum_settling_time",
                "no_tmd_settling_time", "reduction_percent", "mass_ratio"):  # fmt: skip
        assert s[key] is not None
    assert s["mass_ratio"] == pytest.approx(s["optimum_mass"] / 1.0)
    assert (tmp_path / "s" / "fig10_sweep_surface.png").stat().st_size > 5000
    assert main(["workspace", "--out", str(tmp_path / "w"), "--json", "--quiet", *sets]) == 0
    w = json.loads(capsys.readouterr().out)
    assert w["n_simulations"] == 18 and w["tmd"]["stiffness"] == 22.6
    assert w["reduction_min_at"][0] in (0.0, 0.15, 0.3)
    assert w["reduction_min_percent"] <= w["reduction_mean_percent"] <= w["reduction_max_percent"]
    assert main(["figures", "--out", str(tmp_path / "f"), "--json"]) == 0
    f = json.loads(capsys.readouterr().out)
    assert f["responses"]["no_tmd"]["tmd_mass"] is None
    assert f["responses"]["tmd"]["settling_time"] < f["responses"]["no_tmd"]["settling_time"]
    for stem in ("fig06_spring_force", "fig07_damper_force", "fig11_response_no_tmd",
                 "fig12_response_tmd"):  # fmt: skip
        assert (tmp_path / "f" / f"{stem}.png").stat().st_size > 5000


@pytest.mark.slow
def test_progress_bar_quiet_off_a_terminal(tmp_path, capsys):
    """Without --quiet, a study prints no progress bar when stderr is not a terminal."""
    sets = sum((["--set", s] for s in SMALL_SWEEP), [])
    assert main(["sweep", "--out", str(tmp_path), *sets]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    assert "optimum" in captured.out


def test_progress_bar_counts_on_a_terminal(monkeypatch):
    """On a terminal the bar is shown and counts simulations."""
    import io

    from cdpr_tmd.studies import common as paper  # progress_bar lives in common

    class Tty(io.StringIO):
        def isatty(self):
            return True

    fake = Tty()
    monkeypatch.setattr(paper.sys, "stderr", fake)
    with paper.progress_bar(10, "sweep", quiet=False) as update:
        update(4)
        update(6)
    assert "10/10" in fake.getvalue() and "sweep" in fake.getvalue()
    quiet = Tty()
    monkeypatch.setattr(paper.sys, "stderr", quiet)
    with paper.progress_bar(10, "sweep", quiet=True) as update:
        update(10)
    assert quiet.getvalue() == ""


@pytest.mark.slow
def test_asymmetric_robot_is_not_mirrored(tmp_path):
    case = Case(pretension=(50.0, 60.0, 50.0, 50.0)).with_tmd(mass=0.06, stiffness=17.8)
    ds, _ = run_workspace(case, np.array([0.0, 0.2]), np.array([-0.2, 0.0]))
    assert ds.attrs["mirror_symmetric"] == 0
    with pytest.raises(ValueError, match="symmetric"):
        mirror_quadrant(ds)
    from cdpr_tmd.catalog import figures_of
    from cdpr_tmd.output.plots import save_figures

    names = {p.name for p in save_figures(figures_of(ds), tmp_path, ("png",))}
    assert "fig15_workspace_reduction.png" in names
    assert not any("_full" in n for n in names)


def test_study_keys_separate_grids_that_concatenate_alike():
    from cdpr_tmd.studies.runner import study_key

    a = study_key("w", "", np.array([-0.1, 0.0]), np.array([0.05]))
    b = study_key("w", "", np.array([-0.1]), np.array([0.0, 0.05]))
    assert a != b
    assert study_key("w", 1) != study_key("w", "1")


def test_written_files_are_not_private(tmp_path):
    from cdpr_tmd.fileio import atomic_write_text

    p = atomic_write_text(tmp_path / "r.md", "x")
    mask = os.umask(0)
    os.umask(mask)
    assert (p.stat().st_mode & 0o777) == (0o666 & ~mask)


def test_bad_grids_are_refused_when_the_configuration_loads(capsys):
    assert main(["simulate", "--set", "workspace.nx=0"]) == 2
    assert "workspace.nx" in capsys.readouterr().err
    assert main(["reproduce", "--set", "sweep.stiffness_step=-1", "--quiet"]) == 2
    assert "sweep.stiffness_step" in capsys.readouterr().err
