"""The generated-kernel cache under ``~/.cache/cdpr_tmd`` is safe against a file cut
short and against several threads (or processes) generating at once; the kernels'
first compilation takes turns among the processes of the machine."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest

from cdpr_tmd.model.systems import get_system
from cdpr_tmd.numerics import codegen

KIND = "linear"  # the smallest module to generate and import (no kernel is compiled)
FAKE_HASH = "ab" * 32  # not the tree's: the kernel goes to the user cache folder


@pytest.fixture
def user_cache(tmp_path, monkeypatch):
    """A fresh user cache folder, a source hash that the tree's module does not have,
    and an empty table of loaded modules (restored after the test)."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    real = codegen.source_hash
    monkeypatch.setattr(codegen, "source_hash", lambda s: FAKE_HASH if s.kind == KIND else real(s))
    monkeypatch.setattr(codegen, "_LOADED", {})
    name = f"cdpr_tmd_kernel_{KIND}_{FAKE_HASH[:16]}"
    yield tmp_path / "cdpr_tmd" / "kernels" / f"{KIND}_{FAKE_HASH[:16]}.py"
    sys.modules.pop(name, None)


def test_a_cached_module_cut_short_is_written_again(user_cache):
    """A half-written module (a crash mid-write, a full disk) is never imported: it is
    not what the generator writes, so it is written again (it was imported as is, a
    SyntaxError for ever after)."""
    text = codegen.generate(get_system(KIND))
    user_cache.parent.mkdir(parents=True)
    user_cache.write_text(text[: len(text) // 2], encoding="utf-8")
    mod = codegen.kernel_module(KIND)
    assert mod.SOURCE_SHA256 == FAKE_HASH and hasattr(mod, "run_c1")
    assert user_cache.read_text(encoding="utf-8") == text
    assert not list(user_cache.parent.glob("*.partial"))


def _slow_generate(monkeypatch) -> None:
    """``codegen.generate`` 0.2 s slower: widens the window in which threads overlap."""
    real = codegen.generate
    monkeypatch.setattr(codegen, "generate", lambda s: (time.sleep(0.2), real(s))[1])


def _at_once(fn, n: int) -> tuple[list, list]:
    """``fn()`` from ``n`` threads released together: their results and exceptions."""
    barrier = threading.Barrier(n)
    results, errors = [], []

    def run():
        barrier.wait()
        try:
            results.append(fn())
        except Exception as exc:  # noqa: BLE001 - collected for the assertion
            errors.append(exc)

    threads = [threading.Thread(target=run) for _ in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    return results, errors


def test_threads_generating_at_once_share_one_module(user_cache, monkeypatch):
    """Eight threads asking for the same uncached kernel at once: one module, written
    once and whole, no leftover (they shared one temporary name, so one thread's
    rename took the file from under another's)."""
    _slow_generate(monkeypatch)
    mods, errors = _at_once(lambda: codegen.kernel_module(KIND), 8)
    assert not errors, errors
    assert len(mods) == 8 and all(m is mods[0] for m in mods)
    assert not list(user_cache.parent.glob("*.partial"))


def test_write_generated_from_two_threads(tmp_path, monkeypatch):
    """``python -m cdpr_tmd.numerics`` run twice at once: each write has a temporary
    file of its own (they shared ``<kind>.py.partial``)."""
    system = get_system(KIND)
    text = codegen.generate(system)
    _slow_generate(monkeypatch)
    _, errors = _at_once(lambda: codegen.write_generated(system, tmp_path), 4)
    assert not errors, errors
    assert (tmp_path / f"{KIND}.py").read_text(encoding="utf-8") == text
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{KIND}.py"]


@pytest.mark.skipif(sys.platform == "win32", reason="flock")
def test_the_compile_lock_excludes_other_processes(tmp_path):
    """While one process holds a kernel module's compile lock, another cannot take it."""
    lock = tmp_path / "k.lock"
    probe = (
        "import fcntl, sys\n"
        "fh = open(sys.argv[1], 'a+b')\n"
        "try:\n"
        "    fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)\n"
        "except BlockingIOError:\n"
        "    sys.exit(3)\n"
    )
    with codegen._machine_lock(lock):
        held = subprocess.run([sys.executable, "-c", probe, str(lock)], timeout=60)
    free = subprocess.run([sys.executable, "-c", probe, str(lock)], timeout=60)
    assert (held.returncode, free.returncode) == (3, 0)


def test_the_compile_lock_sits_beside_the_kernels_cache():
    mod = codegen.kernel_module(KIND)
    path = codegen._lock_file(mod.run_c1)
    assert path is not None and path.exists()
    assert path.parent.name == "__pycache__" or "cdpr_tmd" in path.parts


def test_each_kernel_function_has_its_own_compile_lock():
    """Two variants of one model compile at once in two processes (one lock per kernel
    function); the same function always takes the same lock."""
    mod = codegen.kernel_module("nonlinear")  # imported, nothing compiled
    one, four = codegen._lock_file(mod.run_c1), codegen._lock_file(mod.run_c4)
    assert one != four and one.parent == four.parent
    assert codegen._lock_file(mod.run_c1) == one


GENERATE_IN_CACHE = """
import sys, time
from cdpr_tmd.numerics import codegen
real = codegen.source_hash
codegen.source_hash = lambda s: {fake!r} if s.kind == {kind!r} else real(s)
time.sleep(max(0.0, float(sys.argv[1]) - time.time()))  # start together
mod = codegen.kernel_module({kind!r})
assert mod.SOURCE_SHA256 == {fake!r} and hasattr(mod, "run_c1")
"""


@pytest.mark.slow
def test_processes_generating_into_one_cache_at_once(tmp_path):
    """Four processes generating the same uncached kernel into one user cache folder
    at the same instant: each imports a whole module, nothing is left half-written."""
    import os
    from pathlib import Path

    src = Path(codegen.__file__).resolve().parents[2]
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path), "PYTHONPATH": str(src)}
    code = GENERATE_IN_CACHE.format(fake=FAKE_HASH, kind=KIND)
    start = time.time() + 15  # after every interpreter has imported the package
    procs = [
        subprocess.Popen([sys.executable, "-c", code, str(start)], env=env,
                         stderr=subprocess.PIPE, text=True)
        for _ in range(4)
    ]  # fmt: skip
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, errs
    folder = tmp_path / "cdpr_tmd" / "kernels"
    assert [p.name for p in folder.glob("*.py")] == [f"{KIND}_{FAKE_HASH[:16]}.py"]
    assert not list(folder.glob("*.partial"))
