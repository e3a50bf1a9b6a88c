"""A second process that shares ``reproduce``'s studies beyond the paper.

numba compiles in one thread and most studies beyond the paper run mostly in Python,
so one process keeps one core of a machine busy.  On a machine of two cores or more,
``reproduce`` (unless ``--paper-only``, and not on a Dask cluster) starts one partner
process before its paper part.  The two processes share the list of studies beyond
the paper, each in its own order (:func:`cdpr_tmd.workflows.beyond.run_orders`: the
main process first the studies with the most kernels of their own, the partner the
same list from its end, those that only run the paper's model last; or, with the
study times of an earlier warm run, both the same list, longest first, a study that
follows another (``Study.follows``) in one entry with it, ``"tmds+adaptive"``):

* the partner takes studies in its order while the main process runs the paper's
  study, and goes on until none is left;
* the main process then takes the studies left, in its order, and last collects the
  summaries of the partner's studies (the report keeps the name order);
* each study is claimed once, by an exclusive file creation in a private folder
  (:meth:`Partner.claim`), so that a study never runs twice and never runs in both;
  the process that claims the first study of an entry claims the rest of it at once
  (:func:`claim_entry`);
* the partner runs a study exactly as the main process would: the same configuration
  (written as TOML and read back; :func:`start` checks that it resolves to the same
  text, or starts no partner), the same output folder, the same figure formats; its summary comes back as
  a pickle written atomically into the private folder;
* a kernel one process compiles goes into numba's on-disk cache, where the other
  finds it (the processes of a machine take turns compiling one kernel function:
  :func:`cdpr_tmd.numerics.codegen.ensure_compiled`).

Results do not depend on which process ran a study: every simulation's result is
bit-identical on any number of threads and lanes (``tests/contract/test_lane_widths.py``),
and the partner runs with one numba thread (:data:`PARTNER_THREADS`).

Failure is never silent: an exception in the partner is raised again in the main
process (its type and message); a partner that ends without the summary of a study it
claimed (killed, crashed) leaves that study to the main process, which runs it itself
(a checkpointed study resumes from the partner's checkpoints).

Decision: set ``CDPR_TMD_PROCESSES=1`` to run everything in one process (the partner
is also not started on a one-core machine).

Decision: on Linux the partner is a fork of the main process (:func:`can_fork`: while
the main process runs one Python thread and has not started numba's threading layer,
as before its first simulation), so it starts
with every module imported and takes its first study about 2 s sooner than a spawned
``python -m cdpr_tmd.workflows.partner`` (which imported the package again).  It runs the
same :func:`main`; elsewhere, or with threads running, the partner is spawned.
"""

from __future__ import annotations

import os
import pickle
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

#: ``CDPR_TMD_PROCESSES=1``: no partner process.
ENV = "CDPR_TMD_PROCESSES"
#: numba threads of the partner process (the main process keeps its own).
PARTNER_THREADS = 1
#: Seconds between two looks for a summary of the partner's.
POLL_S = 0.05


def wanted() -> bool:
    """Start a partner: ``CDPR_TMD_PROCESSES`` is not ``1`` (nor ``0``) and the machine
    has at least two cores."""
    return os.environ.get(ENV, "2").strip() not in ("0", "1") and (os.cpu_count() or 1) >= 2


class PartnerError(RuntimeError):
    """An exception of the partner process, raised again in the main process."""


def _claim(folder: Path, name: str) -> bool:
    try:
        fd = os.open(folder / f"claim-{name}", os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except (FileExistsError, FileNotFoundError):  # claimed, or the folder is gone
        return False
    os.close(fd)
    return True


def units(token: str) -> list[str]:
    """The studies of one entry of the orders (``"a+b"``: a, then b, claimed together
    by one process, :func:`claim_entry`)."""
    return token.split("+")


def claim_entry(claim: Callable[[str], bool], token: str) -> list[str]:
    """The studies of one entry of the orders (``"a"`` or ``"a+b"``,
    :func:`~cdpr_tmd.workflows.beyond.run_orders`) that this process claims with
    ``claim``: the first decides; if it is this process's, so are the others not
    claimed yet (claimed at once, before any runs), else none is."""
    first, *rest = units(token)
    if not claim(first):
        return []
    return [first, *(n for n in rest if claim(n))]


def _result_path(folder: Path, name: str) -> Path:
    return folder / f"done-{name}.pickle"


def _write_result(folder: Path, name: str, payload: tuple) -> None:
    tmp = folder / f".done-{name}.tmp"
    with open(tmp, "wb") as f:
        pickle.dump(payload, f, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(tmp, _result_path(folder, name))


@dataclass
class Partner:
    """A started partner process and its private folder (claims, summaries and the
    configuration file), which :meth:`stop` removes."""

    proc: subprocess.Popen | ForkedProcess
    folder: Path
    #: Seconds the partner spent compiling kernels, summed over the studies it ran.
    compile_s: float = 0.0
    #: The studies whose summaries came from the partner.
    ran: list[str] = field(default_factory=list)

    def claim(self, name: str) -> bool:
        """Claim study ``name`` for the main process: False if the partner has it."""
        return _claim(self.folder, name)

    def collect(self, name: str, run_here: Callable[[], dict],
                waiting: Callable[[str], None] | None = None) -> dict:  # fmt: skip
        """The summary of study ``name``, which the partner claimed: waits for it; runs
        ``run_here()`` instead when the partner ended without it; raises
        :class:`PartnerError` (or the partner's own error class) when it failed."""
        path = _result_path(self.folder, name)
        told = False
        while not path.exists():
            if self.proc.poll() is not None and not path.exists():
                return run_here()
            if waiting is not None and not told:
                waiting(name)
                told = True
            time.sleep(POLL_S)
        with open(path, "rb") as f:
            status, value, compile_s = pickle.load(f)
        self.compile_s += compile_s
        if status == "ok":
            self.ran.append(name)
            return value
        if isinstance(value, BaseException):
            raise value
        raise PartnerError(f"the {name} study failed in the partner process: {value}")

    def stop(self) -> None:
        """End the partner process (if still running), wait for it and remove the
        folder."""
        proc = self.proc
        try:
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        finally:
            shutil.rmtree(self.folder, ignore_errors=True)


def start(names: Sequence[str], config_toml: str, resolved_toml: str, out_dir: Path,
          formats: Sequence[str]) -> Partner | None:  # fmt: skip
    """Start a partner for the studies ``names`` (it takes them in that order) of the
    configuration ``config_toml``, writing into ``out_dir`` with figures in ``formats``;
    None when there is nothing to share, or when ``config_toml`` read back does not
    resolve to ``resolved_toml`` (the main process's resolved configuration, from which
    the results files' keys come): then the main process runs every study."""
    from cdpr_tmd.config import load_config
    from cdpr_tmd.workflows.driver import resolve

    if len(names) < 2:
        return None
    folder = Path(tempfile.mkdtemp(prefix="cdpr_tmd_partner_"))
    config = folder / "config.toml"
    config.write_text(config_toml, encoding="utf-8")
    if resolve(load_config(config)).toml != resolved_toml:
        shutil.rmtree(folder, ignore_errors=True)
        return None
    argv = [str(folder), str(out_dir), ",".join(formats), *names]
    cmd = [sys.executable, "-m", "cdpr_tmd.workflows.partner", *argv]
    if can_fork():
        try:
            return Partner(_fork(argv, cmd), folder)
        except OSError:  # e.g. no memory for a copy of this process: spawn one instead
            pass
    env = dict(os.environ, NUMBA_NUM_THREADS=str(PARTNER_THREADS))
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True, env=env)  # fmt: skip
    return Partner(proc, folder)


def can_fork() -> bool:
    """Start the partner by forking this process: on Linux, while this process runs one
    Python thread and numba's threading layer has not been started (its OpenMP pool is
    not safe across a fork; the command line forks before its first simulation).  The
    BLAS libraries' own threads, which numpy and scipy start on import, handle a fork
    themselves (as for :mod:`multiprocessing`'s default start method on Linux).  When
    numba's flag cannot be read, no fork."""
    import threading

    if not (sys.platform.startswith("linux") and hasattr(os, "fork")):
        return False
    if threading.active_count() != 1:
        return False
    parallel = sys.modules.get("numba.np.ufunc.parallel")
    return parallel is None or getattr(parallel, "_is_initialized", True) is False


class ForkedProcess:
    """The partner as a forked child of this process, with the part of
    :class:`subprocess.Popen`'s interface :class:`Partner` uses (``poll``, ``wait``,
    ``terminate``, ``kill``, ``returncode``; ``args``: the command the child stands
    for, which a spawned partner would run)."""

    def __init__(self, pid: int, args: list[str]):
        self.pid = pid
        self.args = args
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:  # reaped elsewhere (SIGCHLD ignored): as Popen, 0
                self.returncode = 0
                return 0
            if pid == self.pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if deadline is not None and time.monotonic() > deadline:
                raise subprocess.TimeoutExpired(self.args, timeout)
            time.sleep(0.01)
        return self.returncode

    def _signal(self, sig: int) -> None:
        if self.poll() is None:
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:  # ended between the poll and the signal
                pass

    def terminate(self) -> None:
        self._signal(signal.SIGTERM)

    def kill(self) -> None:
        self._signal(signal.SIGKILL)


def _fork(argv: list[str], cmd: list[str]) -> ForkedProcess:
    """Fork a partner running :func:`main` on ``argv``: it has this process's modules
    and loaded kernels already (a spawned one imports them again, about 2 s), runs in a
    session of its own with its standard streams on ``/dev/null`` and
    :data:`PARTNER_THREADS` numba threads (its main thread runs the kernels), with the
    default handlers of SIGTERM, SIGINT and SIGCHLD, and ends with :func:`os._exit`
    (never returning into the caller's code, nor running its exit handlers).  Files the
    caller has open stay open in the child, unused."""
    for stream in (sys.stdout, sys.stderr):  # nothing buffered is written twice
        try:
            if stream is not None:
                stream.flush()
        except (OSError, ValueError):  # a closed stream: nothing to write
            pass
    pid = os.fork()
    if pid:
        return ForkedProcess(pid, cmd)
    code = 1
    try:
        # The signal dispositions a spawned interpreter starts with, not the caller's
        # handlers (a SIGTERM handler would keep Partner.stop from ending the child).
        signal.set_wakeup_fd(-1)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        os.setsid()
        null = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):
            os.dup2(null, fd)
        if null > 2:  # (it is one of them when the caller had that one closed)
            os.close(null)
        import numba

        numba.set_num_threads(min(PARTNER_THREADS, numba.config.NUMBA_NUM_THREADS))
        code = main(argv)
    except BaseException:  # noqa: BLE001 - the child never returns into the caller
        code = 1
    finally:
        os._exit(code)


def stop(partner: Partner | None) -> None:
    """:meth:`Partner.stop` of ``partner`` (nothing for None)."""
    if partner is not None:
        partner.stop()


def _picklable(exc: BaseException) -> object:
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:  # noqa: BLE001 - any failure to round-trip: send the text
        return f"{type(exc).__name__}: {exc}"
    return exc


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m cdpr_tmd.workflows.partner FOLDER OUT_DIR FORMATS STUDY ...``: take
    the studies in the order given, run each claimed one into ``OUT_DIR`` and
    write its summary into ``FOLDER``; an entry ``a+b`` is claimed together (each of
    its studies not claimed yet), then run in that order."""
    from cdpr_tmd.catalog import RunContext
    from cdpr_tmd.config import load_config
    from cdpr_tmd.output.plots import figure_formats
    from cdpr_tmd.workflows.driver import resolve

    folder, out_dir, formats, *names = sys.argv[1:] if argv is None else argv
    folder = Path(folder)
    r = resolve(load_config(folder / "config.toml"))
    ctx = RunContext(Path(out_dir), quiet=True)
    parent = os.getppid()
    with figure_formats(tuple(formats.split(","))):
        for token in names:  # a study, or "a+b": studies claimed together (run_orders)
            if os.getppid() != parent or not folder.is_dir():
                return 0  # the main process is gone (killed): nobody collects
            for name in claim_entry(lambda n: _claim(folder, n), token):
                if os.getppid() != parent or not folder.is_dir():
                    return 0
                status = _run_one(folder, name, r, ctx)
                if status:
                    return status
    return 0


def _run_one(folder: Path, name: str, r, ctx) -> int:
    """Run the claimed study ``name`` and write its summary (or error) into
    ``folder``: 0, or 1 when it failed."""
    from cdpr_tmd.catalog import get_study
    from cdpr_tmd.workflows.driver import compile_timer, run_study

    with compile_timer() as compiling:
        try:
            payload = ("ok", run_study(get_study(name), r, ctx), 0.0)
        except BaseException as exc:  # noqa: BLE001 - every failure goes back
            payload = ("error", _picklable(exc), 0.0)
        payload = (payload[0], payload[1], compiling())
    _write_result(folder, name, payload)
    return 0 if payload[0] == "ok" else 1


if __name__ == "__main__":
    raise SystemExit(main())
