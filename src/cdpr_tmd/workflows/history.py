"""How long each study beyond the paper took in an earlier warm ``reproduce`` of the same
configuration on this machine: the order in which reproduce's two processes take the
studies (:func:`cdpr_tmd.workflows.beyond.run_orders`).  Nothing else reads it; results
never depend on it.

Decision (measured on the 2-core EPYC, warm): with the order made for a cold start (the
studies of most kernels first, for the compiler), the two processes ended 0.8-1.7 s
apart, because a study of 1.6-4.2 s came last; taking the studies longest first
(whichever process is free takes the longest one left) ends them closer together.  A
study's time is known only once it has run, so the first run of a configuration on a
machine uses the cold-start order, and a run records its times only when it compiled
(almost) nothing (:data:`WARM_COMPILE_S`), which a cold start's would mislead.

The file is ``study_times.json`` in the user cache folder (``XDG_CACHE_HOME`` or
``~/.cache``, then ``cdpr_tmd``): at most :data:`MAX_ENTRIES` entries, each keyed by
:func:`history_key` (the configuration's hash, the package and numba versions, numba's
cache folder and target CPU, and the generated kernels' files, the process count and
the memo switch), so that another install, a regenerated kernel or another numba cache
folder (an empty one: a cold start) finds no entry.  A file that cannot be read or
written is ignored.  Two runs writing at once: the last one's file stays (each write
is atomic).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path

from cdpr_tmd._util import user_cache_dir

#: Times recorded per file (the newest kept).
MAX_ENTRIES = 16
#: A run records its times only if numba compiled at most this long in it (s).
WARM_COMPILE_S = 1.0


def history_file() -> Path:
    """``study_times.json`` in the user cache folder, or the file
    ``CDPR_TMD_STUDY_TIMES`` names (the tests' own)."""
    if os.environ.get("CDPR_TMD_STUDY_TIMES"):
        return Path(os.environ["CDPR_TMD_STUDY_TIMES"])
    return user_cache_dir() / "study_times.json"


def history_key(config_hash: str) -> str:
    """The entry of a configuration (``config_hash``, :func:`~cdpr_tmd.workflows.paper.
    config_hash`) for this install and numba cache: SHA-256 of the hash, the versions
    of the package and of numba, ``NUMBA_CACHE_DIR``, the CPU the kernels target, the
    name, size and modification time of every generated kernel file, and
    ``CDPR_TMD_PROCESSES`` and ``CDPR_TMD_MEMO`` (which change the times)."""
    import numba

    import cdpr_tmd
    from cdpr_tmd.numerics.codegen import GENERATED_DIR, target_cpu

    files = []
    with contextlib.suppress(OSError):
        for p in sorted(GENERATED_DIR.glob("*.py")):
            st = p.stat()
            files.append((p.name, st.st_size, st.st_mtime_ns))
    parts = (config_hash, cdpr_tmd.__version__, numba.__version__,
             os.environ.get("NUMBA_CACHE_DIR", ""), target_cpu().name, files,
             os.environ.get("CDPR_TMD_PROCESSES", ""), os.environ.get("CDPR_TMD_MEMO", ""))  # fmt: skip
    return hashlib.sha256(json.dumps(parts).encode()).hexdigest()


def _read(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        return {}
    return data if isinstance(data, dict) else {}


def _valid(times) -> dict[str, float] | None:
    if not isinstance(times, dict):
        return None
    out = {}
    for name, t in times.items():
        if not isinstance(name, str) or not isinstance(t, (int, float)) or isinstance(t, bool):
            return None
        try:
            t = float(t)
        except OverflowError:  # an integer of hundreds of digits
            return None
        if not math.isfinite(t) or t < 0.0:
            return None
        out[name] = t
    return out


def _stamp(entry) -> int:
    """An entry's sequence number (0 for one not of the form)."""
    n = entry.get("n") if isinstance(entry, dict) else None
    return n if isinstance(n, int) and not isinstance(n, bool) else 0


def load_times(key: str) -> dict[str, float] | None:
    """Study name -> wall time (s) recorded under ``key``, or None (no entry, or a file
    that is missing, unreadable or not of this form: never an error)."""
    try:
        entry = _read(history_file()).get(key)
        return _valid(entry.get("times")) if isinstance(entry, dict) else None
    except Exception:  # noqa: BLE001 - the order is only a matter of time
        return None


def record_times(key: str, times: Mapping[str, float]) -> None:
    """Record ``times`` (study -> s) under ``key``, replacing what it had; the oldest
    entries beyond :data:`MAX_ENTRIES` go.  Written atomically; an error is ignored
    (the order is only a matter of time)."""
    from cdpr_tmd.fileio import atomic_write_text

    times = _valid(dict(times))
    if not times:
        return
    path = history_file()
    data = _read(path)
    data[key] = {"n": max(map(_stamp, data.values()), default=0) + 1, "times": times}
    keep = sorted(data, key=lambda k: _stamp(data[k]))[-MAX_ENTRIES:]
    data = {k: data[k] for k in keep}
    with contextlib.suppress(Exception):  # (OSError, OutputPathError: never an error)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, json.dumps(data, indent=1, sort_keys=True))
