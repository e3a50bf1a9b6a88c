"""The warm-up process of a first ``reproduce`` (cdpr_tmd.workflows.warmup)."""

from __future__ import annotations

import subprocess
import sys

from cdpr_tmd.catalog import get_study
from cdpr_tmd.config import config_to_toml, load_config
from cdpr_tmd.workflows import beyond, warmup


def test_wanted_only_when_the_default_kernel_is_not_cached(monkeypatch):
    monkeypatch.delenv(warmup.ENV, raising=False)
    monkeypatch.setattr(warmup, "kernel_cached", lambda: False)
    assert warmup.wanted()
    monkeypatch.setenv(warmup.ENV, "0")
    assert not warmup.wanted()
    monkeypatch.delenv(warmup.ENV)
    monkeypatch.setattr(warmup, "kernel_cached", lambda: True)
    assert not warmup.wanted()


def test_kernel_cached_unknown_kernel_counts_as_cached():
    # a kernel that cannot be looked up: do not warm up
    assert warmup.kernel_cached("nonlinear", "no_such_kernel")


def test_start_nothing_to_warm_up():
    assert warmup.start([], "") is None
    warmup.stop(None)


def test_stop_ends_a_running_process(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    warmup.stop(warmup.Warmup(proc, tmp_path / "w"))
    assert proc.returncode is not None and proc.returncode != 0


def test_main_runs_each_study_on_its_tiny_grid_without_figures(monkeypatch, tmp_path):
    import cdpr_tmd.workflows.driver as driver

    calls = []

    def fake_run_study(study, cfg, ctx):
        calls.append((study.name, cfg, ctx.figures, ctx.quiet, ctx.out_dir))

    monkeypatch.setattr(driver, "run_study", fake_run_study)
    path = tmp_path / "config.toml"
    path.write_text(config_to_toml(load_config(None)), encoding="utf-8")
    assert warmup.main([str(path), "electromagnetic", "pretension"]) == 0
    assert [c[0] for c in calls] == ["electromagnetic", "pretension"]
    em = calls[0][1]
    tiny = dict(s.split("=") for s in get_study("electromagnetic").tiny)
    assert (
        str(em["electromagnetic"]["n_load_resistances"])
        == tiny["electromagnetic.n_load_resistances"]
    )
    assert all(not c[2] and c[3] for c in calls)
    # each study into a folder of its own beside the configuration
    assert [c[4] for c in calls] == [tmp_path / "electromagnetic", tmp_path / "pretension"]


def test_start_runs_the_studies_in_reverse_order_and_stop_cleans_up(monkeypatch):
    seen = {}

    class FakePopen:
        def __init__(self, cmd, **kw):
            seen["cmd"], seen["kw"] = cmd, kw

        def poll(self):
            return 0

    monkeypatch.setattr(warmup.subprocess, "Popen", FakePopen)
    warm = warmup.start(["a", "b", "c"], "x = 1\n")
    assert isinstance(warm.proc, FakePopen)
    cmd = seen["cmd"]
    assert cmd[:3] == [sys.executable, "-m", "cdpr_tmd.workflows.warmup"]
    assert cmd[4:] == ["c", "b", "a"]
    from pathlib import Path

    cfg = Path(cmd[3])
    assert cfg.parent == warm.folder
    assert cfg.read_text(encoding="utf-8") == "x = 1\n"
    assert seen["kw"]["start_new_session"] and seen["kw"]["stdout"] == subprocess.DEVNULL
    (warm.folder / "a").mkdir()  # what the studies wrote
    warmup.stop(warm)
    assert not warm.folder.exists()


def test_beyond_names_are_the_applicable_studies_in_order():
    cfg = load_config(None)
    names = beyond.beyond_names(cfg)
    assert names and set(names) <= set(beyond.beyond())
    assert list(names) == [n for n in beyond.beyond() if n in names]
