"""Benchmark: the lock-step ("lanes") batch engine against the scalar batch engine.

Usage::

    python benchmarks/bench_lanes.py [--n N] [--lanes 2 4 8] [--repeat R] [--json]

What it does:

1. Builds the batch of ``bench_engine.py`` (N >= 600 seeded variants of the paper's
   case: quadrant-IV poses, TMD mass 0.05..0.15 kg, stiffness 1..25 N/m, 10 % without
   a TMD) and packs it once (packing is not timed).
2. Warms every kernel up (JIT compile or numba cache load) on a 5-case batch.
3. Times ``engine.run_packed(batch, lanes=1)`` (the scalar driver) and ``engine_lanes.run_packed_lanes(batch, W)`` for
   each W, R times each, on all numba threads and on one thread.  The kernels take
   turns within each round, so that load from other processes on the machine is
   spread over all of them; the best time of each is kept, and the worst is printed
   too.
4. Checks that every lanes result equals the ``run_packed`` result (exit 1 if not:
   status and step counts exactly, everything else to 1e-12 relative; bit-identity is
   reported).

Reported per kernel: wall time (best and worst), simulations per second, nanoseconds
per trial step per thread (wall time x threads / (accepted + rejected steps)), and the
speed ratio to ``run_packed`` measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_engine import build_cases  # noqa: E402


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=600, help="batch size (>= 600, default 600)")
    ap.add_argument("--lanes", type=int, nargs="+", default=[2, 4, 8], help="lane widths")
    ap.add_argument("--repeat", type=int, default=3, help="timed rounds (best kept)")
    ap.add_argument("--seed", type=int, default=20240601, help="random seed")
    ap.add_argument("--no-tmd-fraction", type=float, default=0.1)
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    a = ap.parse_args(argv)
    if a.n < 600:
        ap.error(f"--n must be >= 600, got {a.n}")
    if a.repeat < 1:
        ap.error("--repeat must be >= 1")
    return a


def cpu_flags() -> list[str]:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                have = set(line.split(":", 1)[1].split())
                return [f for f in ("sse4_2", "avx", "avx2", "fma", "avx512f") if f in have]
    except OSError:
        pass
    return []


def main(argv=None) -> int:
    args = parse_args(argv)
    import numba
    import numpy as np
    from cdpr_tmd.numerics.engine_lanes import LANE_WIDTHS, run_packed_lanes

    from cdpr_tmd.numerics.engine import O_REJECTED, O_STATUS, O_STEPS, pack, run_packed

    for w in args.lanes:
        if w not in LANE_WIDTHS:
            raise SystemExit(f"--lanes: {w} is not one of {LANE_WIDTHS}")

    def say(*a):
        if not args.json:
            print(*a, flush=True)

    n_threads = numba.get_num_threads()
    say(f"lanes benchmark: N={args.n}, seed={args.seed}, numba {numba.__version__}, "
        f"{n_threads} threads ({os.cpu_count()} CPUs), CPU flags {' '.join(cpu_flags())}")  # fmt: skip
    cases, info = build_cases(args.n, args.seed, args.no_tmd_fraction)
    batch = pack(cases)

    # The scalar driver, one simulation at a time per thread (run_packed's lanes=1).
    kernels = {"run_packed": lambda b: run_packed(b, lanes=1)}
    for w in args.lanes:
        kernels[f"lanes W={w}"] = lambda b, w=w: run_packed_lanes(b, lanes=w)

    warm = batch.take(np.arange(5))
    t0 = time.perf_counter()
    for fn in kernels.values():
        fn(warm)
    say(f"  warm-up (compile or cache load of {len(kernels)} kernels): "
        f"{time.perf_counter() - t0:.1f} s")  # fmt: skip

    ref = run_packed(batch, lanes=1)
    steps = float(np.sum(ref[:, O_STEPS] + ref[:, O_REJECTED]))
    say(f"  batch: {info['n_without_tmd']} without TMD; {int(steps)} trial steps "
        f"({int(ref[:, O_REJECTED].sum())} rejected)")  # fmt: skip

    ok = True
    identical = {}
    for name, fn in kernels.items():
        if name == "run_packed":
            continue
        out = fn(batch)
        exact_int = np.array_equal(out[:, [O_STATUS, O_STEPS, O_REJECTED]],
                                   ref[:, [O_STATUS, O_STEPS, O_REJECTED]])  # fmt: skip
        close = np.allclose(out, ref, rtol=1e-12, atol=0.0, equal_nan=True)
        identical[name] = bool(np.array_equal(out, ref, equal_nan=True))
        if not (exact_int and close):
            ok = False
            print(f"error: {name} differs from run_packed", file=sys.stderr)

    results = {}
    for threads in (n_threads, 1):
        numba.set_num_threads(threads)
        times = {name: [] for name in kernels}
        try:
            for _ in range(args.repeat):
                for name, fn in kernels.items():
                    t0 = time.perf_counter()
                    fn(batch)
                    times[name].append(time.perf_counter() - t0)
        finally:
            numba.set_num_threads(n_threads)
        base = min(times["run_packed"])
        say(f"  {threads} thread{'s' if threads > 1 else ''}:")
        for name, ts in times.items():
            best = min(ts)
            row = {
                "best_s": best,
                "worst_s": max(ts),
                "all_s": ts,
                "sims_per_s": args.n / best,
                "ns_per_step": best * threads / steps * 1e9,
                "speedup_vs_run_packed": base / best,
            }
            results[f"{name}, {threads} threads"] = row
            say(f"    {name:12s} best {best:.3f} s (worst {max(ts):.3f} s)  "
                f"{row['sims_per_s']:7.0f} sims/s  {row['ns_per_step']:5.0f} ns/step  "
                f"x{row['speedup_vs_run_packed']:.2f} vs run_packed")  # fmt: skip
    say("  results equal to run_packed: "
        + ", ".join(f"{k}: {'bit-identical' if v else 'within 1e-12'}" for k, v in identical.items())
        if ok else "  RESULTS DIFFER")  # fmt: skip
    if args.json:
        print(json.dumps({
            "n": args.n, "seed": args.seed, "numba_threads": n_threads,
            "cpu_count": os.cpu_count(), "cpu_flags": cpu_flags(),
            "numba_version": numba.__version__, "python": platform.python_version(),
            "trial_steps": steps, "results_ok": ok, "bit_identical": identical,
            "timings": results,
        }))  # fmt: skip
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
