"""Studies on a real Dask cluster on loopback: the results equal a local run's bit for
bit, a worker killed midway loses nothing, an unreachable scheduler is a bounded
one-line error, ``--scheduler local`` end to end, and resume after a client-side
interruption (the distributed path writes the same checkpoints as a local run)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
from contextlib import contextmanager, suppress
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from cdpr_tmd.catalog import open_results  # noqa: E402
from cdpr_tmd.cli.main import main  # noqa: E402  (after the importorskip)
from cdpr_tmd.config import load_config  # noqa: E402
from cdpr_tmd.errors import CdprTmdError  # noqa: E402
from cdpr_tmd.studies import distributed as dist  # noqa: E402
from cdpr_tmd.workflows.paper import sweep_study, workspace_study  # noqa: E402
from small_grids import SMALL_CALIBRATE, SMALL_OPTIMIZE, SMALL_WS  # noqa: E402

pytestmark = pytest.mark.dask

#: The sweep of these tests: 8 masses x 8 stiffnesses (+ the case without TMD).
SWEEP_8X8 = [
    "sweep.mass_min=0.05", "sweep.mass_max=0.12", "sweep.mass_step=0.01",
    "sweep.stiffness_min=10", "sweep.stiffness_max=24", "sweep.stiffness_step=2",
]  # fmt: skip
N_SWEEP = 1 + 8 * 8
TINY_SWEEP = [
    "sweep.mass_min=0.05", "sweep.mass_max=0.07", "sweep.mass_step=0.01",
    "sweep.stiffness_min=12", "sweep.stiffness_max=16", "sweep.stiffness_step=2",
]  # fmt: skip
TINY_WS = SMALL_WS
TINY_LINEAR = [
    *TINY_WS, "linear.n_mass_ratios=2", "linear.mass_ratio_min=0.04",
    "linear.mass_ratio_max=0.06", "linear.search_points=3", "linear.search_rounds=2",
]  # fmt: skip


class Interrupt(Exception):
    """Stands for a Ctrl-C on the client."""


def _assert_same_results(a_path: Path, b_path: Path) -> None:
    """Every variable and coordinate of two results files equal, bit for bit."""
    a, b = open_results(a_path), open_results(b_path)
    assert sorted(a.variables) == sorted(b.variables)
    for name in a.variables:
        x, y = a[name].values, b[name].values
        same_nan = x.dtype.kind != "f" or np.array_equal(np.isnan(x), np.isnan(y))
        assert same_nan and np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name
    assert a.attrs["study_key"] == b.attrs["study_key"]
    assert a.attrs["config_toml"] == b.attrs["config_toml"]


@pytest.fixture(scope="module")
def cluster():
    """A scheduler and two worker processes on loopback, for the whole module."""
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
    ) as c:  # fmt: skip
        yield c


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """The 8 x 8 sweep run here, with the same chunk size as the cluster runs."""
    out = tmp_path_factory.mktemp("local")
    sweep_study(load_config(overrides=SWEEP_8X8), out, chunk_size=4, figures=False, quiet=True)
    return out / "sweep.nc"


@pytest.mark.slow
def test_sweep_on_the_cluster_equals_the_local_file(cluster, local_sweep, tmp_path):
    cfg = load_config(overrides=SWEEP_8X8)
    with distributed.Client(cluster, set_as_default=False) as client:
        with distributed.get_task_stream(client) as ts:
            s = sweep_study(cfg, tmp_path, chunk_size=4, figures=False, quiet=True,
                            scheduler=cluster.scheduler_address)  # fmt: skip
        tasks = [t for t in ts.data if t["key"].startswith("run_on_worker")]
    assert s["n_computed"] == N_SWEEP
    assert len(tasks) == -(-N_SWEEP // 4)  # every chunk ran on a worker, once
    _assert_same_results(tmp_path / "sweep.nc", local_sweep)


@contextmanager
def _refusing_port():
    """A loopback port that refuses connections and that no other process can take
    while the test runs (bound, never listening: a port found free and released could
    be taken by a parallel run's scheduler before the test connects)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        yield s.getsockname()[1]


@pytest.fixture
def killable_cluster():
    """Two worker processes under nannies on loopback, one of which the test kills."""
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
    ) as c:  # fmt: skip
        with distributed.Client(c, set_as_default=False) as client:
            client.wait_for_workers(2, timeout=60)
            yield c, client


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL")
def test_a_worker_killed_midway_loses_nothing(killable_cluster, local_sweep, tmp_path):
    """After the third chunk, one worker is armed to SIGKILL itself when it starts its
    next chunk: that chunk (and any other it held) runs again on the other worker or
    on its restarted self, and the file equals the local run's."""
    cluster, client = killable_cluster
    pids = client.run(os.getpid)  # worker address -> process id
    victim = sorted(pids)[0]
    seen: dict = {"done": 0, "after_kill": 0}

    def arm():  # runs in the victim's process (pickled by value: a local function)
        import os
        import signal

        from cdpr_tmd.studies import distributed as d

        class DieOnEntry:  # in place of the worker's engine lock: taken as a chunk starts
            def __enter__(self):
                os.kill(os.getpid(), signal.SIGKILL)

            def __exit__(self, *exc):
                return False

        d._ENGINE_LOCK = DieOnEntry()
        return os.getpid()

    def on_chunk(i: int) -> None:
        seen["done"] += 1
        if seen["done"] == 3:
            # The victim may start a chunk, and so die, before its answer to the arming
            # is back (seen once, with two suites at once): armed all the same, and the
            # assertions below check that it died and that nothing was lost.
            with suppress(distributed.comm.CommClosedError):
                client.run(arm, workers=[victim])
        elif seen["done"] > 3 and _gone(pids[victim]):
            seen["after_kill"] += 1

    ex = dist.DaskExecutor(client, address=cluster.scheduler_address)
    s = sweep_study(load_config(overrides=SWEEP_8X8), tmp_path, chunk_size=2, figures=False,
                    quiet=True, executor=ex, on_chunk_done=on_chunk)  # fmt: skip
    assert s["n_computed"] == N_SWEEP
    deadline = time.monotonic() + 60
    while not _gone(pids[victim]) and time.monotonic() < deadline:  # the nanny reaps it
        time.sleep(0.05)
    assert _gone(pids[victim]), "the armed worker never started a chunk"
    assert seen["after_kill"] >= 1  # chunks finished after the worker died
    assert pids[victim] not in client.run(os.getpid).values()
    # chunk_size differs from the local run's (2 vs 4): the results do not depend on it.
    _assert_same_results(tmp_path / "sweep.nc", local_sweep)


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


@pytest.mark.slow
def test_an_unreachable_scheduler_is_exit_2_within_the_bound(tmp_path, capsys):
    with _refusing_port() as port:
        address = f"tcp://127.0.0.1:{port}"  # nothing listens there
        t0 = time.monotonic()
        rc = main(["sweep", *sum((["--set", o] for o in TINY_SWEEP), []), "--out",
                   str(tmp_path), "--quiet", "--scheduler", address, "--scheduler-timeout",
                   "2"])  # fmt: skip
        elapsed = time.monotonic() - t0
    err = capsys.readouterr().err
    assert rc == 2
    # Waited the bound, then gave up (the upper bound is loose: a loaded machine).
    assert 1.5 < elapsed < 2 + 30
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert address in err and "--scheduler" in err
    assert not (tmp_path / "sweep.nc").exists()


@contextmanager
def _listener(reply: bytes | None):
    """A plain TCP listener on loopback, in a thread, that accepts every connection
    and then never writes (``reply`` None) or writes ``reply`` (garbage to Dask); its
    address ``tcp://127.0.0.1:PORT``."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(16)
    srv.settimeout(0.1)
    stop = threading.Event()
    held: list[socket.socket] = []

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = srv.accept()
            except OSError:
                continue
            held.append(conn)  # kept open: the peer sees no hang-up
            if reply is not None:
                with suppress(OSError):
                    conn.sendall(reply)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    finally:
        stop.set()
        thread.join(5)
        for c in held:
            c.close()
        srv.close()


@pytest.mark.slow
def test_a_listener_that_never_answers_is_exit_2_within_the_bound(tmp_path, capsys):
    """It accepts the connection and never writes: the Dask handshake that follows is
    bounded by --scheduler-timeout too (it hung for ever before)."""
    with _listener(None) as address:
        done: dict = {}

        def run() -> None:
            done["rc"] = main(["sweep", *sum((["--set", o] for o in TINY_SWEEP), []),
                               "--out", str(tmp_path), "--quiet", "--scheduler", address,
                               "--scheduler-timeout", "2"])  # fmt: skip

        t0 = time.monotonic()
        thread = threading.Thread(target=run, daemon=True)  # the old code never returns
        thread.start()
        thread.join(2 + 30)
        elapsed = time.monotonic() - t0
    assert not thread.is_alive(), "still connecting 30 s after --scheduler-timeout 2"
    err = capsys.readouterr().err
    assert done["rc"] == 2 and elapsed < 2 + 20
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert address in err and "--scheduler" in err and "2 s" in err
    assert not (tmp_path / "sweep.nc").exists()


#: A reply no Dask peer sends: an HTTP response, repeated.
GARBAGE = b"HTTP/1.1 200 OK\r\nContent-Length: 5\r\n\r\nhello" * 64


def _shutdown_seconds(env: dict) -> float:
    """Seconds from a line on stderr to the end of a process that imported the CLI and
    Dask's client and does nothing else: this machine's interpreter shutdown now."""
    code = ("import sys, cdpr_tmd.cli.main, distributed; "
            "sys.stderr.write('ready\\n'); sys.stderr.flush()")  # fmt: skip
    with subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True,
                          env=env) as proc:  # fmt: skip
        proc.stderr.readline()
        t0 = time.monotonic()
        proc.stderr.read()
        proc.wait(timeout=120)
    return time.monotonic() - t0


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["silent", "garbage", "tls", "userinfo"])
def test_a_failed_connection_leaves_nothing_behind(kind, tmp_path):
    """A failed connection (a listener that never answers or answers garbage, tls://
    without certificates, an address with user:password@) in a process of its own: one
    error line, no ``Client.__del__`` traceback when the process ends, and the process
    exits soon after the error (it lingered 6-10 s closing a half-made client)."""
    with _listener(GARBAGE if kind == "garbage" else None) as address:
        port = urlsplit(address).port
        address = {
            "tls": f"tls://127.0.0.1:{port}",
            "userinfo": f"tcp://bob:s3cret@127.0.0.1:{port}",
        }.get(kind, address)
        env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[2] / "src")}
        env.pop("DASK_DISTRIBUTED__COMM__TLS__CA_FILE", None)
        t0 = time.monotonic()
        with subprocess.Popen(
            [sys.executable, "-m", "cdpr_tmd", "sweep", "--out", str(tmp_path), "--quiet",
             "--scheduler", address, "--scheduler-timeout", "2"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env,
        ) as proc:  # fmt: skip
            killer = threading.Timer(90, proc.kill)  # the old code hung for ever
            killer.start()
            try:
                first = proc.stderr.readline()  # the error line
                t_error = time.monotonic()
                rest = proc.stderr.read()
                rc = proc.wait(timeout=120)
            finally:
                killer.cancel()
        t_exit = time.monotonic()
    err = first + rest
    assert rc == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "--scheduler" in err and "s3cret" not in err
    # From the error line to the end of the process: interpreter shutdown only, timed
    # against a process that imports the same and ends at once (about 2 s on a loaded
    # 2-core machine; the old code lingered 6-10 s more closing a half-made client).
    shutdown = _shutdown_seconds(env)
    assert t_exit - t_error < shutdown + 4, (
        f"lingered {t_exit - t_error:.1f} s after (a bare shutdown: {shutdown:.1f} s): {first}"
    )
    if kind in ("silent", "garbage"):
        assert t_error - t0 < 2 + 60  # start-up (imports) plus the bound


def test_a_scheduler_without_workers_is_exit_2_within_the_bound(tmp_path, capsys):
    with distributed.LocalCluster(
        n_workers=0, processes=True, host="127.0.0.1", dashboard_address=None,
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
    ) as empty:  # fmt: skip
        t0 = time.monotonic()
        rc = main(["sweep", "--out", str(tmp_path), "--quiet", "--scheduler",
                   empty.scheduler_address, "--scheduler-timeout", "1"])  # fmt: skip
        elapsed = time.monotonic() - t0
    err = capsys.readouterr().err
    assert rc == 2 and elapsed < 1 + 30
    assert "no worker" in err and empty.scheduler_address in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_progress_is_reported_as_chunks_complete(cluster):
    """The progress callback (the tqdm bar's ``update``) gets each chunk's size as it
    completes on the cluster, and the array equals the local one."""
    from cdpr_tmd.model.case import Case
    from cdpr_tmd.studies.runner import run_cases, study_key

    base = Case()
    cases = [base.with_tmd(mass=0.05 + 0.01 * i, stiffness=12.0 + j) for i in range(4)
             for j in range(5)]  # fmt: skip
    steps: list[int] = []
    with dist.dask_executor(cluster.scheduler_address) as ex:
        raw, stats = run_cases(cases, key=study_key("p"), chunk_size=3, executor=ex,
                               progress=steps.append)  # fmt: skip
    assert sorted(steps) == sorted([3] * 6 + [2]) and stats.n_computed == 20
    local, _ = run_cases(cases, key=study_key("p"), chunk_size=3)
    assert np.array_equal(raw, local, equal_nan=True)


@pytest.mark.slow
def test_scheduler_local_end_to_end_on_loopback(tmp_path, capsys, monkeypatch):
    """``--scheduler local`` through the CLI: a LocalCluster on 127.0.0.1 only, and the
    file of a local run."""
    started = []
    original = dist.local_cluster

    def recording(*args, **kwargs):
        c = original(*args, **kwargs)
        nannies = list(c.workers.values())  # processes=True: a nanny per worker process
        http = c.scheduler.http_server  # health and metrics, served even without dashboard
        started.append((c.scheduler_address, [n.worker_address for n in nannies],
                        [n.address for n in nannies] + [f"tcp://{http.address}:{http.port}"]))  # fmt: skip
        return c

    monkeypatch.setattr(dist, "local_cluster", recording)
    sets = sum((["--set", o] for o in TINY_SWEEP), [])
    rc = main(["sweep", *sets, "--out", str(tmp_path / "d"), "--quiet", "--json",
               "--scheduler", "local", "--chunk-size", "3"])  # fmt: skip
    assert rc == 0, capsys.readouterr().err
    assert len(started) == 1
    scheduler, workers, nannies = started[0]
    assert len(workers) == dist.LOCAL_WORKERS
    for address in (scheduler, *workers, *nannies):
        assert urlsplit(address).hostname == "127.0.0.1", address
    assert main(["sweep", *sets, "--out", str(tmp_path / "l"), "--quiet", "--json"]) == 0
    _assert_same_results(tmp_path / "d" / "sweep.nc", tmp_path / "l" / "sweep.nc")


@pytest.mark.slow
def test_a_client_interrupt_resumes_from_checkpoints(cluster, local_sweep, tmp_path):
    """Interrupted on the client after 3 chunks, resumed on the cluster: only the
    missing chunks run; interrupted locally, resumed on the cluster: the same
    checkpoints serve both."""
    cfg = load_config(overrides=SWEEP_8X8)
    address = cluster.scheduler_address
    for first, out in ((address, tmp_path / "dask"), (None, tmp_path / "local")):
        calls = []

        def stop_after_three(i, calls=calls):
            calls.append(i)
            if len(calls) == 3:
                raise Interrupt

        with pytest.raises(Interrupt):
            sweep_study(cfg, out, chunk_size=4, figures=False, quiet=True, scheduler=first,
                        on_chunk_done=stop_after_three)  # fmt: skip
        assert not (out / "sweep.nc").exists()
        assert len(list((out / ".checkpoints").glob("*/chunk_*.npy"))) >= 3
        s = sweep_study(cfg, out, chunk_size=4, figures=False, quiet=True, scheduler=address)
        assert s["n_reused"] >= 12 and s["n_reused"] + s["n_computed"] == N_SWEEP
        assert s["n_computed"] < N_SWEEP
        _assert_same_results(out / "sweep.nc", local_sweep)


@pytest.mark.slow
def test_workspace_linear_and_responses_on_the_cluster(cluster, tmp_path):
    """The other studies send their simulations too: the workspace file, the linear
    study and the free responses (``figures``) equal a local run's."""
    from cdpr_tmd.config import case_from_config
    from cdpr_tmd.config.grids import linear_mass_ratios, workspace_axes
    from cdpr_tmd.studies.linear import run_linear_study
    from cdpr_tmd.studies.responses import run_responses

    cfg = load_config(overrides=TINY_LINEAR)
    case = case_from_config(cfg)
    xs, ys = workspace_axes(cfg)
    responses = {"no_tmd": case.without_tmd(), "tmd": case}
    results = {}
    with dist.dask_executor(cluster.scheduler_address) as ex:
        for where, executor in (("d", ex), ("l", None)):
            workspace_study(cfg, tmp_path / where, chunk_size=5, figures=False, quiet=True,
                            executor=executor)  # fmt: skip
            lin = run_linear_study(case, xs, ys, linear_mass_ratios(cfg), points=3, rounds=2,
                                   executor=executor, chunk_size=7)  # fmt: skip
            resp = run_responses(responses, n_samples=501, executor=executor)
            results[where] = (lin, resp)
    _assert_same_results(tmp_path / "d" / "workspace.nc", tmp_path / "l" / "workspace.nc")
    for a, b in zip(results["d"], results["l"], strict=True):
        assert sorted(a.variables) == sorted(b.variables)
        for name in a.variables:
            assert np.array_equal(a[name].values, b[name].values,
                                  equal_nan=a[name].dtype.kind == "f"), name  # fmt: skip


def test_dask_missing_is_a_one_line_exit_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    rc = main(["sweep", "--set", TINY_SWEEP[0], "--out", str(tmp_path), "--quiet",
               "--scheduler", "local"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "--scheduler" in err and "pip install -e '.[dask]'" in err


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--scheduler", "localhost:8786"], "--scheduler"),  # no scheme
        (["--scheduler", "http://127.0.0.1:8786"], "--scheduler"),
        (["--scheduler", "tcp://127.0.0.1"], "--scheduler"),  # no port
        (["--scheduler", "tcp://bob:s3cret@127.0.0.1:8786"], "tcp://HOST:PORT"),
        (["--scheduler", "tcp://bob@127.0.0.1:8786"], "tls://HOST:PORT"),
        (["--scheduler", "tls://127.0.0.1:8786"], "--tls-ca-file"),  # no certificates
        (["--chunk-size", "0"], "--chunk-size"),
        (["--scheduler", "local", "--scheduler-timeout", "0"], "--scheduler-timeout"),
        (["--scheduler", "tcp://127.0.0.1:1", "--tls-ca-file", "x"], "--tls"),
        (["--scheduler", "tcp://127.0.0.1:1", "--tls-ca-file", __file__, "--tls-cert",
          __file__, "--tls-key", __file__], "--tls-ca-file"),  # tls files, tcp:// address
    ],
)  # fmt: skip
def test_bad_cluster_options_are_exit_2(args, named, tmp_path, capsys, monkeypatch):
    def no_connection(*a, **k):  # refused before any connection attempt (no clock:
        raise AssertionError("connected")  # a loaded machine is slow, not wrong)

    monkeypatch.setattr(dist, "probe_scheduler", no_connection, raising=False)
    monkeypatch.setattr(dist, "connect", no_connection)
    monkeypatch.setattr(dist, "local_cluster", no_connection)
    assert main(["sweep", "--out", str(tmp_path), "--quiet", *args]) == 2
    err = capsys.readouterr().err
    assert named in err and len(err.strip().splitlines()) == 1
    assert "s3cret" not in err  # a password is never echoed


@pytest.mark.slow
def test_linear_without_out_refuses_a_scheduler(capsys):
    assert main(["linear", "--scheduler", "local"]) == 2  # nothing to simulate
    err = capsys.readouterr().err
    assert "--scheduler" in err and "--out" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_executor_submits_with_retries_and_refuses_another_engine():
    class FakeClient:
        def __init__(self):
            self.calls = []

        def nthreads(self):
            return {"tcp://127.0.0.1:1": 1, "tcp://127.0.0.1:2": 3}

        def submit(self, fn, *args, **kwargs):
            self.calls.append((fn, args, kwargs))
            return None

    client = FakeClient()
    ex = dist.DaskExecutor(client, retries=5)
    assert ex.max_pending == 8  # twice the cluster's threads
    ex.submit(len, "abc")
    fn, args, kwargs = client.calls[0]
    assert fn is dist.run_on_worker and args[0] is len and args[2] == "abc"
    assert kwargs == {"pure": False, "retries": 5}
    assert dist.run_on_worker(len, dist.ENGINE_FINGERPRINT, "abc") == 3
    with pytest.raises(CdprTmdError, match="another version"):
        dist.run_on_worker(len, "0" * 64, "abc")


@pytest.mark.slow
def test_optimize_and_calibrate_on_the_cluster_equal_a_local_run(cluster, tmp_path):
    """``optimize`` (with its robust study) and ``calibrate`` send their batches to the
    scheduler: every simulation runs on a worker, and the results files equal a local
    run's bit for bit (``created`` comes from each run's checkpoint log, so the
    provenance is compared apart from it)."""
    sets = lambda items: sum((["--set", s] for s in items), [])  # noqa: E731
    for cmd, items, name in (("optimize", SMALL_OPTIMIZE, "optimize.nc"),
                             ("calibrate", SMALL_CALIBRATE, "calibration.nc")):  # fmt: skip
        for where, extra in (("l", []), ("d", ["--scheduler", cluster.scheduler_address])):
            with distributed.Client(cluster, set_as_default=False) as client:
                with distributed.get_task_stream(client) as ts:
                    rc = main([cmd, "--out", str(tmp_path / cmd / where), "--quiet",
                               *sets(items), *extra])  # fmt: skip
                n_tasks = len([t for t in ts.data if t["key"].startswith("run_on_worker")])
            assert rc == 0
            assert (n_tasks > 0) == (where == "d"), (cmd, where, n_tasks)
        _assert_same_results(tmp_path / cmd / "d" / name, tmp_path / cmd / "l" / name)


def test_calibrate_measured_refuses_a_scheduler(tmp_path, capsys):
    laser = Path(__file__).resolve().parents[2] / "examples" / "laser.csv"
    rc = main(["calibrate", "--measured", str(laser), "--out", str(tmp_path),
               "--scheduler", "local"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and "--scheduler" in err and "one" in err and "Traceback" not in err
