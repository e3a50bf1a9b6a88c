"""Studies on a Dask cluster: connect to a scheduler (or start a loopback
``LocalCluster``), and an executor for :func:`~cdpr_tmd.studies.runner.run_cases`.

A study is cut into chunks by the runner as usual; each chunk is a
:class:`~cdpr_tmd.numerics.packing.PackedBatch` (plain NumPy arrays).  What is sent to
a worker is that batch, the engine fingerprint of this client
(:data:`~cdpr_tmd.studies.runner.ENGINE_FINGERPRINT`) and a *reference* to
:func:`run_on_worker` and :func:`~cdpr_tmd.numerics.engine.run_batch_rows` (pickled by
name): the workers need only the same version of the installed package, no code
travels.  A worker whose package differs (another fingerprint) refuses the chunk,
because its results would not be those of the study key.  The engine is
deterministic and its results do not depend on the lane or thread count, so the
gathered results equal a local run's bit for bit, and the checkpoints the runner
writes are the same (a study can be interrupted locally and resumed on a cluster, or
the reverse, with the same chunk size).

Faults: the scheduler reschedules the tasks of a worker that dies (up to Dask's
``distributed.scheduler.allowed-failures`` deaths per task), and each task is
submitted with ``retries`` (:data:`DEFAULT_RETRIES`) for an exception on a worker.  An
unreachable scheduler is an error after ``timeout`` seconds, and so is a scheduler
without any worker.

Security: Dask moves *pickled* tasks and results; whoever can reach a scheduler can
run any code on its workers and on the clients.  A scheduler must be reachable only by
trusted users (a private network, a firewall, or TLS with client certificates:
``tls://`` addresses with a :class:`distributed.security.Security`, or Dask's own
``distributed.comm.tls`` configuration).  The cluster this module starts itself
(:data:`LOCAL`) binds its scheduler, nannies and workers to 127.0.0.1 only, without a
dashboard.

Dask is imported lazily: the package works without it, and asking for a scheduler
without it installed is a one-line :class:`~cdpr_tmd.errors.CdprTmdError`.
"""

from __future__ import annotations

import asyncio
import ipaddress
import os
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Literal
from urllib.parse import urlsplit

from cdpr_tmd.errors import CdprTmdError, ConfigError
from cdpr_tmd.studies.runner import ENGINE_FINGERPRINT

#: The scheduler "address" that starts a :class:`distributed.LocalCluster` on 127.0.0.1.
LOCAL = "local"
#: Workers and threads per worker of the :data:`LOCAL` cluster.  One thread per worker:
#: each chunk already runs compiled over the worker's numba threads.
LOCAL_WORKERS = 2
LOCAL_THREADS = 1
#: Bounded wait for the scheduler (and for its first worker), s.
DEFAULT_TIMEOUT = 10.0
#: Largest ``timeout`` accepted, s.
MAX_TIMEOUT = 3600.0
#: Times a chunk whose task raised on a worker is tried again.
DEFAULT_RETRIES = 3
#: Address schemes accepted for a scheduler.
SCHEMES = ("tcp", "tls")
#: The address forms :func:`check_address` accepts, for messages.
ALLOWED_FORMS = "give 'local', tcp://HOST:PORT or tls://HOST:PORT"

INSTALL_HINT = "pip install -e '.[dask]'"

# A worker enters the compiled engine from one thread at a time: a chunk already runs on
# as many threads as the worker has numba threads (numerics.engine._on_threads), so a
# second chunk at the same time would only share the same cores.
_ENGINE_LOCK = threading.Lock()


class ClusterError(CdprTmdError):
    """The cluster cannot run the study: unreachable scheduler, no worker, a worker
    with another version of the package, a chunk lost on too many workers."""


def check_address(address: str, *, key: str = "--scheduler") -> str:
    """``address`` if it is :data:`LOCAL` or a ``tcp://HOST:PORT`` / ``tls://HOST:PORT``
    scheduler address, else a :class:`~cdpr_tmd.errors.ConfigError` naming ``key`` and
    the allowed forms (an address with ``user:password@`` is refused without echoing
    the password)."""
    if not isinstance(address, str) or not address.strip():
        raise ConfigError(key, f"is empty: {ALLOWED_FORMS}")
    address = address.strip()
    if address == LOCAL:
        return address
    try:
        parts = urlsplit(address)
        port = parts.port
    except ValueError as exc:
        raise ConfigError(key, f"{address} is not a scheduler address ({exc})") from None
    if "@" in parts.netloc:  # user:password@host: not part of a Dask address
        raise ConfigError(
            key,
            f"{parts.scheme}://...@{parts.netloc.rpartition('@')[2]} holds a user name or "
            f"password, which a Dask address has none of: {ALLOWED_FORMS}",
        )
    if parts.scheme not in SCHEMES or not parts.hostname or port is None:
        raise ConfigError(key, f"{address} is not a scheduler address: {ALLOWED_FORMS}")
    if parts.path not in ("", "/") or parts.query or parts.fragment:
        raise ConfigError(key, f"{address}: a scheduler address has no path or query")
    return address


def check_timeout(timeout: float, *, key: str = "--scheduler-timeout") -> float:
    """``timeout`` (s) if in (0, :data:`MAX_TIMEOUT`], else a ConfigError naming ``key``."""
    try:
        t = float(timeout)
    except (TypeError, ValueError):
        raise ConfigError(key, f"must be a number of seconds, got {timeout!r}") from None
    if not 0.0 < t <= MAX_TIMEOUT:  # also refuses NaN
        raise ConfigError(key, f"must be in (0, {MAX_TIMEOUT:g}] s, got {timeout!r}")
    return t


def _require_distributed(key: str = "--scheduler"):
    try:
        import distributed
    except ImportError:
        raise CdprTmdError(
            f"{key}: running on a Dask cluster needs Dask, which is not installed: "
            f"{INSTALL_HINT} (or pip install 'dask[distributed]')"
        ) from None
    return distributed


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0]


def tls_security(ca_file: str | None, cert: str | None, key: str | None) -> Any:
    """A :class:`distributed.security.Security` requiring TLS, from the three files
    (the CLI's ``--tls-ca-file``, ``--tls-cert``, ``--tls-key``); None if none is given.

    Parameters
    ----------
    ca_file : str, optional
        PEM file of the certificate authority that signed the scheduler's certificate.
    cert, key : str, optional
        PEM files of this client's certificate and private key.

    Raises
    ------
    ConfigError
        If only some are given, or a file does not exist (the option named).
    """
    given = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    if all(v is None for v in given.values()):
        return None
    missing = [k for k, v in given.items() if v is None]
    if missing:
        raise ConfigError(missing[0], "--tls-ca-file, --tls-cert and --tls-key go together")
    for opt, path in given.items():
        if not Path(path).is_file():
            raise ConfigError(opt, f"no such file: {path}")
    _require_distributed("--tls-ca-file")
    from distributed.security import Security

    return Security(
        tls_ca_file=ca_file, tls_client_cert=cert, tls_client_key=key, require_encryption=True
    )


def _tls_configured() -> bool:
    """Whether Dask's own configuration gives this client TLS certificates."""
    sec = _security_or_config(None)
    return bool(sec.tls_ca_file or sec.tls_client_cert)


def run_on_worker(fn: Callable, fingerprint: str, *args) -> Any:
    """The task a worker runs: ``fn(*args)`` (``run_batch_rows(batch)`` for a chunk) with
    the worker's engine, one task at a time per worker process.

    Raises
    ------
    ClusterError
        If the worker's package (its engine fingerprint) is not the client's.
    """
    if fingerprint != ENGINE_FINGERPRINT:
        raise ClusterError(
            "a Dask worker has another version of cdpr-tmd (engine fingerprint "
            f"{ENGINE_FINGERPRINT[:12]}, the client's is {fingerprint[:12]}): install the "
            "same version on every worker"
        )
    with _ENGINE_LOCK:
        return fn(*args)


class DaskFuture:
    """A Dask future whose :meth:`result` turns cluster failures into one-line
    :class:`ClusterError` messages naming the scheduler."""

    def __init__(self, future, address: str) -> None:
        self._future = future
        self._address = address

    def done(self) -> bool:
        return self._future.done()

    def result(self) -> Any:
        distributed = _require_distributed()
        try:
            return self._future.result()
        except CdprTmdError:
            raise
        except distributed.KilledWorker as exc:
            raise ClusterError(
                f"the Dask cluster at {self._address} lost a chunk: every worker that ran "
                f"it died ({_first_line(exc)}); finished chunks are kept, rerun to resume"
            ) from None
        except ImportError as exc:
            raise ClusterError(
                f"a Dask worker of {self._address} cannot import cdpr-tmd "
                f"({_first_line(exc)}): install the package on every worker"
            ) from None
        except (distributed.CancelledError, OSError, TimeoutError) as exc:
            raise ClusterError(
                f"lost the Dask scheduler at {self._address} ({_first_line(exc)}); "
                "finished chunks are kept, rerun to resume"
            ) from None


class DaskExecutor:
    """The executor :func:`~cdpr_tmd.studies.runner.run_cases` submits chunks to.

    Parameters
    ----------
    client : distributed.Client
        Connected client.
    retries : int
        Times a task that raised is tried again (:data:`DEFAULT_RETRIES`).
    max_pending : int, optional
        Chunks submitted and not yet collected (the runner reads it); default twice
        the cluster's threads when connected, at least 4.
    address : str
        The scheduler's address, for messages.
    """

    def __init__(
        self, client, *, retries: int = DEFAULT_RETRIES, max_pending: int | None = None,
        address: str = "",
    ) -> None:  # fmt: skip
        if retries < 0:
            raise ValueError(f"retries must be >= 0, got {retries}")
        self.client = client
        self.retries = int(retries)
        self.address = address
        if max_pending is None:
            max_pending = max(4, 2 * sum(client.nthreads().values()))
        self.max_pending = int(max_pending)

    def submit(self, fn: Callable, *args) -> DaskFuture:
        """Run ``fn(*args)`` on a worker (``fn`` must be importable there: a function of
        the installed package, e.g. ``run_batch_rows``)."""
        fut = self.client.submit(
            run_on_worker, fn, ENGINE_FINGERPRINT, *args, pure=False, retries=self.retries
        )
        return DaskFuture(fut, self.address)


def _is_loopback(address: str) -> bool:
    host = urlsplit(address).hostname or ""
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def local_numba_threads(n_workers: int) -> int:
    """Numba threads of each worker of a :func:`local_cluster`: the machine's cores
    shared among the workers (at least 1), so that they do not oversubscribe them."""
    return max(1, (os.cpu_count() or 1) // max(1, n_workers))


def local_cluster(
    n_workers: int = LOCAL_WORKERS,
    threads_per_worker: int = LOCAL_THREADS,
    *,
    numba_threads: int | None | Literal["auto"] = "auto",
):
    """A :class:`distributed.LocalCluster` of worker processes bound to 127.0.0.1
    (scheduler, its HTTP endpoints, nannies and workers; no dashboard).

    Parameters
    ----------
    n_workers : int
        Worker processes (:data:`LOCAL_WORKERS`).
    threads_per_worker : int
        Dask threads per worker (:data:`LOCAL_THREADS`); each chunk uses the worker's
        numba threads.
    numba_threads : int, None or "auto"
        ``NUMBA_NUM_THREADS`` of each worker: ``"auto"`` is
        :func:`local_numba_threads` (1 with 2 workers on 2 cores: less overhead per
        chunk than every worker using every core, ``docs/scaling.md``), None leaves
        numba's default (all cores in every worker).
    """
    distributed = _require_distributed()
    if numba_threads == "auto":
        numba_threads = local_numba_threads(n_workers)
    env = {} if numba_threads is None else {"NUMBA_NUM_THREADS": str(int(numba_threads))}
    cluster = distributed.LocalCluster(
        n_workers=n_workers,
        threads_per_worker=threads_per_worker,
        processes=True,
        host="127.0.0.1",
        protocol="tcp",
        dashboard_address=None,
        # The scheduler serves HTTP (health, metrics) even without a dashboard, by
        # default on port 8787: a free port on loopback instead.
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
        env=env,
    )
    if not _is_loopback(cluster.scheduler_address):  # pragma: no cover - Dask's promise
        cluster.close()
        raise ClusterError(f"the local cluster bound to {cluster.scheduler_address}")
    return cluster


#: Interval between two asks of the scheduler for its workers, s.
_POLL = 0.2
#: Least time given to the client's own connection after the probe, s.
_MIN_CLIENT_TIMEOUT = 1.0


def _security_or_config(security) -> Any:
    """``security``, or Dask's configured :class:`~distributed.security.Security`."""
    if security is not None:
        return security
    from distributed.security import Security

    return Security()


async def _probe_async(address: str, deadline: float, security) -> dict:
    """Connect to ``address``, ask the scheduler who it is until it has a worker or
    ``deadline`` (``time.monotonic()``) passes; the last identity reply."""
    from distributed.comm import connect as comm_connect

    def left() -> float:
        return max(deadline - time.monotonic(), 0.01)

    args = security.get_connection_args("client")
    # distributed's own connect bounds the TCP connection but not the handshake that
    # follows (a listener that accepts and never writes hangs it): bound both.
    comm = await asyncio.wait_for(comm_connect(address, timeout=left(), **args), left())
    try:
        while True:
            await asyncio.wait_for(comm.write({"op": "identity"}), left())
            reply = await asyncio.wait_for(comm.read(), left())
            if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
                raise _NotAScheduler(f"it answered as {type(reply).__name__} {reply!r:.60}")
            if reply.get("n_workers") or time.monotonic() + _POLL >= deadline:
                return reply
            await asyncio.sleep(_POLL)
    finally:
        comm.abort()


class _NotAScheduler(Exception):
    """The peer speaks Dask's protocol but is not a scheduler."""


def _run_in_own_loop(coro_fn: Callable[[], Any], bound: float) -> Any:
    """``asyncio.run(coro_fn())`` in a helper thread (so that it works also when the
    caller runs an event loop), waited for at most ``bound`` seconds; the result, or
    the exception raised (a :class:`TimeoutError` if still running after ``bound``)."""
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["value"] = asyncio.run(coro_fn())
        except BaseException as exc:  # noqa: BLE001 - handed to the caller
            box["error"] = exc

    thread = threading.Thread(target=target, name="cdpr-tmd-dask-probe", daemon=True)
    thread.start()
    thread.join(bound)
    if thread.is_alive():  # pragma: no cover - the coroutine bounds itself
        raise TimeoutError(f"no answer within {bound:g} s")
    if "error" in box:
        raise box["error"]
    return box["value"]


def probe_scheduler(address: str, *, timeout: float = DEFAULT_TIMEOUT, security=None) -> dict:
    """Ask the scheduler at ``address`` who it is, waiting at most ``timeout`` seconds
    in all (TCP connection, Dask handshake and the wait for its first worker), on an
    event loop of its own that is closed before returning: nothing of a failed attempt
    is left open.

    Returns
    -------
    dict
        The scheduler's ``identity`` (``n_workers``, ``total_threads``, ...).

    Raises
    ------
    ClusterError
        One line naming ``--scheduler`` and the address: nothing listens there, it
        accepts the connection but does not answer (within ``timeout``), it answers
        something that is not a Dask scheduler, or it has no worker after ``timeout``.
    """
    distributed = _require_distributed()
    security = _security_or_config(security)
    deadline = time.monotonic() + timeout
    where = f"--scheduler: the Dask scheduler at {address}"
    try:
        reply = _run_in_own_loop(
            lambda: _probe_async(address, deadline, security), timeout + _MIN_CLIENT_TIMEOUT
        )
    except (TimeoutError, asyncio.TimeoutError, distributed.comm.CommClosedError):
        # A listener that accepts the connection and never answers (or hangs up).
        raise ClusterError(f"{where} gave no answer within {timeout:g} s") from None
    except OSError as exc:  # refused, no route, unknown host: retried until timeout
        raise ClusterError(
            f"{where} is not reachable within {timeout:g} s ({_first_line(exc)})"
        ) from None
    except Exception as exc:  # garbage on the wire, a TLS mismatch, another Dask server
        raise ClusterError(
            f"{where} did not answer as a Dask scheduler ({type(exc).__name__}: "
            f"{_first_line(exc)[:120]})"
        ) from None
    if not reply.get("n_workers"):
        raise ClusterError(f"{where} has no worker after {timeout:g} s")
    return reply


def _close_quietly(client) -> None:
    """Close ``client`` (of a failed connection) at once, without raising."""
    try:
        client.close(timeout=_MIN_CLIENT_TIMEOUT)
    except Exception:  # noqa: BLE001 - best effort on a failure path
        pass


def connect(address: str, *, timeout: float = DEFAULT_TIMEOUT, security=None):
    """A :class:`distributed.Client` of the scheduler at ``address`` with at least one
    worker, within about ``timeout`` seconds in all (:func:`probe_scheduler` first,
    then the client, given what is left of ``timeout`` but at least 1 s).

    A failed attempt closes what it opened (client, connections, event loop) before
    raising: no error from a half-made client when it is collected later, and the
    process does not linger.

    Raises
    ------
    ClusterError
        One line naming ``--scheduler`` and the address (see :func:`probe_scheduler`).
    """
    distributed = _require_distributed()
    deadline = time.monotonic() + timeout
    probe_scheduler(address, timeout=timeout, security=security)
    left = max(deadline - time.monotonic(), _MIN_CLIENT_TIMEOUT)
    made: list = []

    class _Client(distributed.Client):  # keeps hold of a client whose start fails
        def start(self, **kwargs):
            made.append(self)
            return super().start(**kwargs)

    try:
        client = _Client(address, timeout=left, security=security, set_as_default=False)
    except Exception as exc:  # the scheduler went away between the probe and now...
        for c in made:
            _close_quietly(c)
        raise ClusterError(
            f"--scheduler: cannot connect to the Dask scheduler at {address} within "
            f"{timeout:g} s ({_first_line(exc)})"
        ) from None
    try:
        client.wait_for_workers(1, timeout=max(deadline - time.monotonic(), _MIN_CLIENT_TIMEOUT))
    except Exception as exc:
        _close_quietly(client)
        raise ClusterError(
            f"--scheduler: the Dask scheduler at {address} has no worker after {timeout:g} s "
            f"({_first_line(exc)})"
        ) from None
    return client


@contextmanager
def dask_executor(
    address: str,
    *,
    security=None,
    timeout: float = DEFAULT_TIMEOUT,
    retries: int = DEFAULT_RETRIES,
    n_workers: int = LOCAL_WORKERS,
    threads_per_worker: int = LOCAL_THREADS,
) -> Iterator[DaskExecutor]:
    """A :class:`DaskExecutor` on the scheduler at ``address`` for the ``with`` block.

    Parameters
    ----------
    address : str
        ``tcp://HOST:PORT`` or ``tls://HOST:PORT`` of a running scheduler, or
        :data:`LOCAL` to start a :func:`local_cluster` (``n_workers`` processes of
        ``threads_per_worker`` threads on 127.0.0.1), closed at the end of the block.
    security : distributed.security.Security, optional
        TLS settings (``tls://`` only); default Dask's configuration.
    timeout : float
        Bounded wait for the scheduler and for its first worker, s.
    retries : int
        See :class:`DaskExecutor`.

    Raises
    ------
    ConfigError
        A malformed address or timeout, or TLS settings without a ``tls://`` address.
    ClusterError, CdprTmdError
        Dask is not installed; the scheduler is not reachable (see :func:`connect`).
    """
    address = check_address(address)
    timeout = check_timeout(timeout)
    if security is not None and not address.startswith("tls://"):
        raise ConfigError("--scheduler", f"TLS settings need a tls:// address, not {address}")
    _require_distributed()
    if address.startswith("tls://") and security is None and not _tls_configured():
        raise ConfigError(
            "--scheduler",
            f"{address} is a TLS address but no certificates are given: pass --tls-ca-file, "
            "--tls-cert and --tls-key (or set Dask's distributed.comm.tls configuration)",
        )
    cluster = None
    if address == LOCAL:
        cluster = local_cluster(n_workers, threads_per_worker)
        target = cluster.scheduler_address
    else:
        target = address
    try:
        client = connect(target, timeout=timeout, security=security)
        try:
            yield DaskExecutor(client, retries=retries, address=target)
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


@contextmanager
def study_executor(
    executor=None,
    scheduler: str | None = None,
    *,
    security=None,
    timeout: float = DEFAULT_TIMEOUT,
) -> Iterator[Any]:
    """``executor`` as is, or (with ``scheduler``) a :func:`dask_executor` for the
    block; None runs here.  Giving both is a ValueError."""
    if scheduler is None:
        if security is not None:
            raise ConfigError("--tls-ca-file", "TLS settings need --scheduler tls://HOST:PORT")
        yield executor
        return
    if executor is not None:
        raise ValueError("give executor or scheduler, not both")
    with dask_executor(scheduler, security=security, timeout=timeout) as ex:
        yield ex
