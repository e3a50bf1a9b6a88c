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
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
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


@dataclass(frozen=True)
class Warmup:
    """A started warm-up: its process and its folder (the configuration file and the
    studies' outputs), which :func:`stop` removes."""

    proc: subprocess.Popen
    folder: Path


def start(names: Sequence[str], config_toml: str) -> Warmup | None:
    """Start the warm-up process for the studies ``names`` (run in the reverse order)
    with the configuration ``config_toml`` (each study's ``tiny`` settings applied),
    in a new temporary folder; None when there is nothing to warm up.  Its output is
    discarded; :func:`stop` ends it and removes the folder."""
    if not names:
        return None
    folder = Path(tempfile.mkdtemp(prefix="cdpr_tmd_warmup_"))
    config = folder / "config.toml"
    config.write_text(config_toml, encoding="utf-8")
    cmd = [sys.executable, "-m", "cdpr_tmd.workflows.warmup", str(config), *reversed(names)]
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)  # fmt: skip
    return Warmup(proc, folder)


def stop(warm: Warmup | None) -> None:
    """End the warm-up process (if still running), wait for it and remove its folder."""
    if warm is None:
        return
    proc = warm.proc
    try:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    finally:
        shutil.rmtree(warm.folder, ignore_errors=True)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m cdpr_tmd.workflows.warmup CONFIG.toml STUDY ...``: run each study on
    its tiny grid into a folder of its own beside ``CONFIG.toml``."""
    from cdpr_tmd.catalog import RunContext, get_study
    from cdpr_tmd.config import load_config
    from cdpr_tmd.workflows.driver import run_study

    config, *names = sys.argv[1:] if argv is None else argv
    for name in names:
        study = get_study(name)
        cfg = load_config(config, list(study.tiny))
        out = Path(config).parent / name
        run_study(study, cfg, RunContext(out, quiet=True, figures=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
