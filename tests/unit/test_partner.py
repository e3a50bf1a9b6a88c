"""reproduce's partner process (cdpr_tmd.workflows.partner): each study beyond the paper
is claimed once, the partner's summaries come back as its own run would give them, its
errors are raised again, and a partner that dies leaves its studies to the main process."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from cdpr_tmd.catalog import get_study
from cdpr_tmd.config import load_config
from cdpr_tmd.config.loader import config_to_toml
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.workflows import beyond, partner
from cdpr_tmd.workflows.driver import resolve


class _Done:
    """A stand-in for a finished partner process."""

    def __init__(self, code=0):
        self.code = code

    def poll(self):
        return self.code

    def terminate(self):  # pragma: no cover - never running
        raise AssertionError("a finished process is not terminated")


def test_wanted_follows_the_environment_and_the_cores(monkeypatch):
    monkeypatch.delenv(partner.ENV, raising=False)
    monkeypatch.setattr(partner.os, "cpu_count", lambda: 2)
    assert partner.wanted()
    monkeypatch.setenv(partner.ENV, "1")
    assert not partner.wanted()
    monkeypatch.setenv(partner.ENV, "2")
    monkeypatch.setattr(partner.os, "cpu_count", lambda: 1)
    assert not partner.wanted()


def test_a_study_is_claimed_once(tmp_path):
    p = partner.Partner(_Done(), tmp_path)
    assert p.claim("tmds")
    assert not p.claim("tmds")  # the other process has it
    assert partner._claim(tmp_path, "adaptive") and not p.claim("adaptive")


def test_collect_returns_the_summary_or_raises_the_partners_error(tmp_path):
    p = partner.Partner(_Done(), tmp_path)
    partner._write_result(tmp_path, "a", ("ok", {"n": 3}, 1.5))
    assert p.collect("a", lambda: pytest.fail("must not run here")) == {"n": 3}
    assert p.compile_s == 1.5 and p.ran == ["a"]
    partner._write_result(tmp_path, "b", ("error", ConfigError("b.key", "too big"), 0.0))
    with pytest.raises(ConfigError, match="b.key"):
        p.collect("b", lambda: {})
    partner._write_result(tmp_path, "c", ("error", "OSError: disk full", 0.0))
    with pytest.raises(partner.PartnerError, match="disk full"):
        p.collect("c", lambda: {})


def test_a_dead_partner_leaves_its_study_to_the_main_process(tmp_path):
    p = partner.Partner(_Done(code=-9), tmp_path)  # killed before it wrote a summary
    assert p.collect("tmds", lambda: {"ran": "here"}) == {"ran": "here"}
    assert p.ran == []


def test_an_unpicklable_error_goes_back_as_text():
    class Local(Exception):  # a local class does not pickle
        pass

    assert partner._picklable(Local("x")) == "Local: x"
    err = ConfigError("k", "m")
    assert isinstance(partner._picklable(err), ConfigError)


def test_the_partner_runs_what_the_main_process_would(tmp_path):
    """Two studies beyond the paper shared with a partner give the summaries and files
    one process gives (the partner's here run in this process, from its command line)."""
    names = ["pretension", "uncertainty"]
    sets = [s for n in names for s in get_study(n).tiny]
    cfg = load_config(None, sets)
    r = resolve(cfg)
    alone = {n: beyond.run_study(get_study(n), r, tmp_path / "alone") for n in names}
    folder = tmp_path / "shared"
    folder.mkdir()
    (folder / "config.toml").write_text(config_to_toml(cfg), encoding="utf-8")
    partner._claim(folder, "pretension")  # the main process took the first one
    out = tmp_path / "out"
    assert partner.main([str(folder), str(out), "png", *names]) == 0
    with open(folder / "done-uncertainty.pickle", "rb") as f:
        status, summary, _ = pickle.load(f)
    assert status == "ok" and not (folder / "done-pretension.pickle").exists()
    want = alone["uncertainty"]
    for k in ("n_simulations", "mean", "p90", "p_spec"):
        if k in want:
            assert summary[k] == want[k], k
    a = (tmp_path / "alone" / "uncertainty.nc").read_bytes()
    assert Path(summary["file"]).parent == out and Path(summary["file"]).is_file()
    from cdpr_tmd.catalog import open_results

    with (
        open_results(tmp_path / "alone" / "uncertainty.nc") as x,
        open_results(summary["file"]) as y,
    ):
        assert x.attrs["study_key"] == y.attrs["study_key"]
        for v in x.data_vars:
            assert x[v].equals(y[v]), v
    assert a  # (the file exists and is not empty)


def test_start_refuses_a_configuration_that_does_not_read_back(tmp_path, monkeypatch):
    cfg = load_config(None)
    calls = []
    monkeypatch.setattr(partner.subprocess, "Popen", lambda *a, **k: calls.append(a))
    assert (
        partner.start(["a", "b"], config_to_toml(cfg), "not the same", tmp_path, ("png",)) is None
    )
    assert not calls
    assert partner.start(["a"], config_to_toml(cfg), resolve(cfg).toml, tmp_path, ("png",)) is None


def test_start_and_stop_a_real_process(tmp_path, monkeypatch):
    """A spawned partner (where this process cannot fork: not Linux, or threads
    running)."""
    monkeypatch.setattr(partner, "can_fork", lambda: False)
    cfg = load_config(None)
    p = partner.start(["no_such_a", "no_such_b"], config_to_toml(cfg), resolve(cfg).toml,
                      tmp_path, ("png",))  # fmt: skip
    assert isinstance(p.proc, subprocess.Popen)
    assert p is not None and p.proc.args[:3] == [
        sys.executable,
        "-m",
        "cdpr_tmd.workflows.partner",
    ]
    try:
        p.proc.wait(timeout=120)
    except subprocess.TimeoutExpired:  # pragma: no cover
        pass
    folder = p.folder
    p.stop()
    assert not folder.exists()


def test_the_run_orders_share_the_studies_and_put_own_kernels_first():
    """Both processes' orders hold every applicable study once; the main process starts
    with the studies that declare the most kernels of their own, the partner with the
    others' end and the paper-model-only studies last (workflows.beyond.run_orders)."""
    cfg = load_config(None)
    main_order, partner_order = beyond.run_orders(cfg)
    names = beyond.beyond_names(cfg)
    assert sorted(main_order) == sorted(partner_order) == sorted(names)
    kernels = [len(get_study(n).kernels) for n in main_order]
    assert kernels == sorted(kernels, reverse=True) and kernels[0] > 0
    own = [n for n in partner_order if get_study(n).kernels]
    assert partner_order[: len(own)] == tuple(own)
    assert own == [n for n in reversed(main_order) if get_study(n).kernels]
    assert all(not get_study(n).kernels for n in partner_order[len(own) :])


FORK_SCRIPT = """
import pickle, sys, threading
from pathlib import Path
from cdpr_tmd.config import load_config
from cdpr_tmd.config.loader import config_to_toml
from cdpr_tmd.workflows import partner
from cdpr_tmd.workflows.driver import resolve

assert threading.active_count() == 1 and partner.can_fork()
cfg = load_config(None)
p = partner.start(["no_such_a", "no_such_b"], config_to_toml(cfg), resolve(cfg).toml,
                  Path(sys.argv[1]), ("png",))
assert isinstance(p.proc, partner.ForkedProcess), p.proc
assert p.proc.wait(timeout=120) == 1  # the study does not exist: an error, exit 1
status, value, _ = pickle.loads((p.folder / "done-no_such_a.pickle").read_bytes())
assert status == "error" and "no_such_a" in str(value), (status, value)
assert not (p.folder / "claim-no_such_b").exists()  # it stopped at the first failure
folder = p.folder
p.stop()
assert not folder.exists()
from cdpr_tmd import Case
from cdpr_tmd.numerics.engine import simulate

simulate(Case.paper())  # starts numba's threading layer: no fork after it
assert not partner.can_fork()
print("forked ok")
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the partner forks on Linux")
def test_a_forked_partner_runs_main_and_reports_back(tmp_path):
    """Started from a process of one thread (a fresh interpreter here: pytest's workers
    run threads), the partner is a fork that runs :func:`partner.main` and ends with its
    status; its summary (here the error of a study that does not exist) comes back."""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[2] / "src"))
    r = subprocess.run([sys.executable, "-c", FORK_SCRIPT, str(tmp_path)],
                       capture_output=True, text=True, timeout=300, env=env)  # fmt: skip
    assert r.returncode == 0 and "forked ok" in r.stdout, r.stderr[-2000:]


def test_a_forked_process_is_polled_waited_and_ended(tmp_path):
    """:class:`partner.ForkedProcess` on a real child (any process id works the same)."""
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        proc = partner.ForkedProcess(child.pid, ["sleep"])
        assert proc.poll() is None
        with pytest.raises(subprocess.TimeoutExpired):
            proc.wait(timeout=0.05)
        proc.terminate()
        assert proc.wait(timeout=30) == -15
        proc.kill()  # already ended: nothing happens
        assert proc.poll() == -15
    finally:
        if child.poll() is None:
            child.kill()


def test_a_forked_process_reaped_elsewhere_polls_as_ended():
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()  # reaped here: waitpid on it fails with ECHILD, as with SIGCHLD ignored
    proc = partner.ForkedProcess(child.pid, ["pass"])
    assert proc.poll() == 0 and proc.wait(timeout=1) == 0


def test_a_fork_that_fails_falls_back_to_spawning(tmp_path, monkeypatch):
    def no_memory(argv, cmd):
        raise OSError(12, "Cannot allocate memory")

    monkeypatch.setattr(partner, "can_fork", lambda: True)
    monkeypatch.setattr(partner, "_fork", no_memory)
    cfg = load_config(None)
    p = partner.start(["no_such_a", "no_such_b"], config_to_toml(cfg), resolve(cfg).toml,
                      tmp_path, ("png",))  # fmt: skip
    try:
        assert isinstance(p.proc, subprocess.Popen)
    finally:
        p.stop()


def test_an_entry_of_two_studies_is_claimed_whole_before_either_runs(tmp_path, monkeypatch):
    """``a+b`` (a study and the one that follows it, run_orders): the partner claims
    both before running the first, skips what the main process claimed, and runs the
    rest in order."""
    folder = tmp_path / "partner"
    folder.mkdir()
    (folder / "config.toml").write_text(config_to_toml(load_config(None)), encoding="utf-8")
    ran = []

    def run_one(f, name, r, ctx):
        ran.append((name, sorted(p.name for p in f.glob("claim-*"))))
        return 0

    monkeypatch.setattr(partner, "_run_one", run_one)
    assert partner._claim(folder, "loads")  # the main process took loads
    argv = [str(folder), str(tmp_path / "out"), "png", "tmds+adaptive", "loads",
            "pretension+loads", "loads+uncertainty"]  # fmt: skip
    assert partner.main(argv) == 0
    both = ["claim-adaptive", "claim-loads", "claim-tmds"]
    assert ran == [("tmds", both), ("adaptive", both),
                   ("pretension", sorted([*both, "claim-pretension"]))]  # fmt: skip
    # The first study of an entry decides: loads is the main process's, so uncertainty
    # (after it) is left to that process too.
    assert not (folder / "claim-uncertainty").exists()


def test_a_claim_in_a_folder_that_is_gone_is_refused(tmp_path):
    assert partner._claim(tmp_path / "gone", "tmds") is False
