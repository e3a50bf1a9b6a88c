"""Compile the kernels of ``reproduce``'s studies beyond the paper ahead, in another process.

On a machine whose numba cache is empty, ``reproduce`` spends most of its time
compiling kernels, one at a time (numba compiles in one thread).  While it runs the
paper's study (the ``nonlinear`` model's kernels), a second process can compile the
other models' kernels into the same on-disk cache: :func:`start` runs each study beyond
the paper on its tiny grid (``Study.tiny``), quietly, without figures, into a temporary
folder that is removed, in the reverse of ``reproduce``'s order, so that the two
processes meet in the middle.  ``reproduce`` then loads those kernels from the cache;
the processes of a machine take turns compiling one kernel module
(:func:`cdpr_tmd.numerics.codegen.ensure_compiled`), so neither compiles what the
other is compiling.  Nothing of the warm-up reaches the results: a kernel loaded from
the cache is the one compiled from the same source.

:func:`wanted` says whether to warm up at all: only when the default case's kernel is
not in numba's cache (a fresh machine), and not when ``CDPR_TMD_WARMUP=0``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

#: Set to ``0`` to never start the warm-up process.
ENV = "CDPR_TMD_WARMUP"


def kernel_cached(kind: str = "nonlinear", name: str = "run_c1") -> bool:
    """Whether numba's on-disk cache has an index for kernel ``name`` of model ``kind``
    (True when that cannot be told: then nothing is warmed up)."""
    try:
        from cdpr_tmd.numerics.codegen import kernel_module

        index = getattr(kernel_module(kind), name)._cache._cache_file._index_path
    except Exception:  # noqa: BLE001 - numba internals: unknown means "do not warm up"
        return True
    return Path(index).is_file()


def wanted() -> bool:
    """Warm up: ``CDPR_TMD_WARMUP`` is not ``0`` and the default case's kernel is not in
    numba's cache."""
    return os.environ.get(ENV, "1") != "0" and not kernel_cached()


def start(names: Sequence[str], config_toml: str) -> subprocess.Popen | None:
    """Start the warm-up process for the studies ``names`` (run in the reverse order)
    with the configuration ``config_toml`` (each study's ``tiny`` settings applied);
    None when there is nothing to warm up.  Its output is discarded; :func:`stop` ends
    it."""
    if not names:
        return None
    fd, path = tempfile.mkstemp(prefix="cdpr_tmd_warmup_", suffix=".toml")
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(config_toml)
    cmd = [sys.executable, "-m", "cdpr_tmd.workflows.warmup", path, *reversed(names)]
    return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)  # fmt: skip


def stop(proc: subprocess.Popen | None) -> None:
    """End the warm-up process (if still running) and wait for it."""
    if proc is None:
        return
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m cdpr_tmd.workflows.warmup CONFIG.toml STUDY ...``: run each study on
    its tiny grid into a temporary folder (removed, as is ``CONFIG.toml``)."""
    from cdpr_tmd.catalog import RunContext, get_study
    from cdpr_tmd.config import load_config
    from cdpr_tmd.workflows.driver import run_study

    config, *names = sys.argv[1:] if argv is None else argv
    try:
        for name in names:
            study = get_study(name)
            cfg = load_config(config, list(study.tiny))
            with tempfile.TemporaryDirectory(prefix="cdpr_tmd_warmup_") as d:
                run_study(study, cfg, RunContext(Path(d), quiet=True, figures=False))
    finally:
        Path(config).unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
