"""Benchmark: the cold start (numba compiles every kernel) against a warm start.

Usage::

    python benchmarks/cold_start.py [--quick | --full] [--breakdown] [--warm-runs R] [--json]

Runs ``python -m cdpr_tmd reproduce --paper-only --out TMP --quiet`` (the paper's
study; ``--full``: the whole ``reproduce``, the studies beyond the paper too; ``--quick``:
``python -m cdpr_tmd simulate --json``, the nonlinear kernel only) in a subprocess with
``NUMBA_CACHE_DIR`` pointing at a new, empty temporary folder, so numba finds no cache
and compiles everything; then runs the same command R times (default 1) with the same,
now filled, cache folder.  Prints the wall times.

Checks that this is what happened: the first run must write numba cache files
(``*.nbi`` / ``*.nbc``) into the temporary folder, must not touch the numba cache files
in the source tree's ``__pycache__`` folders (with ``NUMBA_CACHE_DIR`` set, numba uses
only that folder), and the warm runs must not write new cache files.  A Python source
file of the package changed during the benchmark (someone editing the tree) makes the
warm run recompile; that is reported.  Exit status 1 if a check fails.

``--breakdown`` runs ``benchmarks/reproduce_profile.py`` instead of the CLI (the same
study, in one process) and prints, for the cold run and the last warm one, where the
time went: the import, each section of the paper's study and each study beyond it, numba's
compilation per compiled function (and the kernels loaded from the cache), and the
figures' saving per format.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cdpr_tmd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reproduce_profile import print_report  # noqa: E402

HERE = Path(__file__).resolve().parent
PKG = Path(cdpr_tmd.__file__).resolve().parent


def numba_files(folder: Path) -> dict[str, float]:
    """Numba cache files under ``folder``: path -> mtime."""
    out = {}
    for pat in ("*.nbi", "*.nbc"):
        for p in folder.rglob(pat):
            try:
                out[str(p)] = p.stat().st_mtime_ns
            except OSError:
                pass
    return out


def source_stamp() -> dict[str, int]:
    return {str(p): p.stat().st_mtime_ns for p in PKG.rglob("*.py")}


def run(cmd: list[str], env: dict) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    res = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({res.returncode}):\n{res.stderr[-2000:]}")
    return wall, res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="time `simulate` (one kernel) instead of the whole `reproduce`")  # fmt: skip
    ap.add_argument("--full", action="store_true",
                    help="the whole `reproduce` (also the studies beyond the paper)")  # fmt: skip
    ap.add_argument("--breakdown", action="store_true",
                    help="print where the time goes (benchmarks/reproduce_profile.py)")  # fmt: skip
    ap.add_argument("--warm-runs", type=int, default=1, help="warm runs (default 1)")
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    args = ap.parse_args(argv)

    cache = Path(tempfile.mkdtemp(prefix="cold_start_numba_"))
    out = Path(tempfile.mkdtemp(prefix="cold_start_out_"))
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    if args.quick:
        cmd = [sys.executable, "-m", "cdpr_tmd", "simulate", "--json"]
        what = "simulate --json"
    else:
        what = "reproduce --quiet" + ("" if args.full else " --paper-only")
    only = [] if args.full else ["--paper-only"]
    try:
        src_cache0 = numba_files(PKG)
        src0 = source_stamp()

        def command(i):
            if args.quick:
                return cmd
            d = out / f"run{i}"
            if args.breakdown:
                return [sys.executable, str(HERE / "reproduce_profile.py"), "--out", str(d),
                        "--json", *only]  # fmt: skip
            return [sys.executable, "-m", "cdpr_tmd", "reproduce", *only, "--out", str(d),
                    "--quiet"]  # fmt: skip

        cold, cold_res = run(command(0), env)
        after_cold = numba_files(cache)
        src_cache1 = numba_files(PKG)
        warm = []
        warm_written = []
        for i in range(args.warm_runs):
            before = numba_files(cache)
            w, warm_res = run(command(i + 1), env)
            warm.append(w)
            now = numba_files(cache)
            warm_written.append(sum(1 for p, m in now.items() if before.get(p) != m))
        new_in_warm = sum(warm_written)
        src_changed = source_stamp() != src0
        touched_src = sorted(p for p, m in src_cache1.items() if src_cache0.get(p) != m)
    finally:
        shutil.rmtree(cache, ignore_errors=True)
        shutil.rmtree(out, ignore_errors=True)

    checks = {
        "cold run wrote cache files into NUMBA_CACHE_DIR": len(after_cold) > 0,
        "cold run left the source tree's numba cache alone": not touched_src,
        "warm runs wrote no new cache files": new_in_warm == 0 or src_changed,
    }
    ok = all(checks.values())
    report = {
        "command": what,
        "cold_s": cold,
        "warm_s": warm,
        "cold_minus_best_warm_s": cold - min(warm) if warm else None,
        "cache_files_written_cold": len(after_cold),
        "cache_files_written_warm": warm_written,
        "source_numba_files_touched": touched_src,
        "package_source_changed_during_run": src_changed,
        "checks": checks,
    }
    if args.breakdown and not args.quick:
        report["breakdown_cold"] = json.loads(cold_res.stdout)
        if warm:
            report["breakdown_warm"] = json.loads(warm_res.stdout)
    if args.json:
        print(json.dumps(report))
        return 0 if ok else 1
    print(f"cold start of `python -m cdpr_tmd {what}` (NUMBA_CACHE_DIR = a new empty folder)")
    print(f"  cold (compile everything): {cold:7.2f} s, {len(after_cold)} cache files written")
    for i, (w, n) in enumerate(zip(warm, warm_written, strict=True)):
        print(f"  warm run {i + 1} (same cache):   {w:7.2f} s, {n} cache files written")
    if warm:
        print(f"  compile cost: {cold - min(warm):.2f} s")
    for name, good in checks.items():
        print(f"  check: {name}: {'yes' if good else 'NO'}")
    for p in touched_src[:3]:
        print(f"    touched in the source tree: {os.path.relpath(p, PKG)}")
    if src_changed:
        print(
            "  note: a package source file changed during the run (the warm run may have "
            "recompiled); the numbers are not a clean measurement"
        )
    if new_in_warm and not src_changed:
        print(f"  note: the warm runs wrote {new_in_warm} cache files")
    for which in ("cold", "warm"):
        if f"breakdown_{which}" in report:
            print(f"\nbreakdown of the {which} run:")
            print_report(report[f"breakdown_{which}"])
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
