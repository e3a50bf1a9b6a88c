"""Benchmark: the several-TMD models against the paper's one-TMD model.

Usage::

    python benchmarks/bench_tmds.py [--quick] [--repeat R] [--json]

The stated sweep of ``bench_engine.py`` (34 x 36 TMDs at the centre) run three ways:
each TMD as one TMD (``nonlinear``), split into two identical TMDs of half its mass,
stiffness and damping (``nonlinear_2tmd``) and into three (``nonlinear_3tmd``); the
same physics, so the same settling times to solver precision (the largest difference
is printed).  Packed once (packing not timed), R rounds in which the models take turns,
best time kept; speed ratios against the one-TMD model measured in the same run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="9 x 9 sweep, 2 rounds")
    ap.add_argument("--repeat", type=int, default=None, help="timed rounds (default 5)")
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    a = ap.parse_args(argv)
    a.repeat = a.repeat or (2 if a.quick else 5)
    if a.repeat < 1:
        ap.error("--repeat must be >= 1")
    return a


def main(argv=None) -> int:
    args = parse_args(argv)
    import numpy as np
    from _common import machine_info, machine_line, sweep_cases

    from cdpr_tmd.numerics.engine import pack, run_packed
    from cdpr_tmd.numerics.status import O_SETTLING

    def say(*a):
        if not args.json:
            print(*a, flush=True)

    sweep, masses, stiff = sweep_cases(args.quick)

    def split(case, n):
        t = case.tmd
        part = dataclasses.replace(t, mass=t.mass / n, stiffness=t.stiffness / n,
                                   damping=t.damping / n)  # fmt: skip
        return case.with_tmds([part] * n)

    batches = {n: pack([split(c, n) if n > 1 else c for c in sweep]) for n in (1, 2, 3)}
    say(f"several-TMD benchmark{' (--quick)' if args.quick else ''}: stated sweep "
        f"{len(masses)} x {len(stiff)} = {len(sweep)} TMDs at the centre, each as 1, 2 and 3 "
        f"identical TMDs; {args.repeat} rounds")  # fmt: skip
    t0 = time.perf_counter()
    for b in batches.values():
        run_packed(b.take(np.arange(min(5, len(b)))))
    info = machine_info()
    say(machine_line(info))
    say(f"compile / warm-up: {time.perf_counter() - t0:.1f} s")
    best = dict.fromkeys(batches, np.inf)
    out = {}
    for _ in range(args.repeat):
        for n, b in batches.items():
            t = time.perf_counter()
            out[n] = run_packed(b)
            best[n] = min(best[n], time.perf_counter() - t)
    ref = out[1][:, O_SETTLING]
    result = {"machine": info, "n": len(sweep), "models": {}}
    for n in batches:
        diff = float(np.nanmax(np.abs(out[n][:, O_SETTLING] - ref)))
        rate = len(sweep) / best[n]
        result["models"][n] = {"seconds": best[n], "per_second": rate,
                               "ratio": best[1] / best[n], "max_settling_diff_s": diff}  # fmt: skip
        say(f"  {n} TMD(s): {rate:8.0f} simulations/s, {best[1] / best[n]:.2f}x the one-TMD "
            f"model's speed; settling times within {diff:.2g} s of it")  # fmt: skip
    if args.json:
        print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
