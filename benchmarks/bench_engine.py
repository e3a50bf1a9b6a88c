"""Benchmark: the compiled engine (``simulate_batch``) against a SciPy ``solve_ivp`` loop.

Usage::

    python benchmarks/bench_engine.py [--quick] [--repeat R] [--scipy-subset M]
                                      [--n-varied N] [--single-thread] [--fresh-cache] [--json]

Two batches (``benchmarks/README.md``):

* **stated sweep**: the paper's stated TMD grid at the centre, masses
  ``np.arange(0.05, 0.15 + 1e-9, 0.003)`` (34) x stiffnesses ``np.arange(1, 15 + 1e-9, 0.4)``
  (36) = 1224 simulations of ``Case.paper().with_tmd(mass=m, stiffness=k)``, default
  tolerances (``--quick``: the same ranges on a 9 x 9 grid);
* **varied**: N (default 600) seeded cases with poses over quadrant IV, random TMDs and
  10 % without a TMD.

For each: a warm-up, then the best of R runs of ``simulate_batch(cases)`` on all numba
threads (packing included; the packing alone is timed and reported too), and SciPy's
``solve_ivp`` RK45 at the same rtol/atol on the model's NumPy right-hand side
(``System.rhs_numpy``) on M cases spread over the batch, each to the engine's ``t_end``;
the SciPy time is scaled to the whole batch by simulated time.  Exit status 1 if a
settling time differs by more than 1e-2 s, or one side settles and the other not.
"""

from __future__ import annotations

import argparse
import atexit
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

AGREEMENT_LIMIT = 1e-2  # s, largest accepted |T_s(engine) - T_s(SciPy)|


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="small version: 9 x 9 sweep, 100 varied cases, 4 SciPy cases, 2 repeats")  # fmt: skip
    ap.add_argument("--repeat", type=int, default=None, help="timed runs, best kept (default 5)")
    ap.add_argument("--scipy-subset", type=int, default=None,
                    help="cases per batch run with SciPy (default 12)")  # fmt: skip
    ap.add_argument("--n-varied", type=int, default=None, help="varied batch size (default 600)")
    ap.add_argument("--seed", type=int, default=None, help="seed of the varied batch")
    ap.add_argument("--no-tmd-fraction", type=float, default=0.1)
    ap.add_argument("--single-thread", action="store_true",
                    help="also time the engine on one numba thread")  # fmt: skip
    ap.add_argument("--fresh-cache", action="store_true",
                    help="point NUMBA_CACHE_DIR at an empty folder: the warm-up is a real compile")  # fmt: skip
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    a = ap.parse_args(argv)
    a.repeat = a.repeat or (2 if a.quick else 5)
    a.scipy_subset = a.scipy_subset or (4 if a.quick else 12)
    a.n_varied = a.n_varied or (100 if a.quick else 600)
    if a.repeat < 1 or a.scipy_subset < 1 or a.n_varied < 10:
        ap.error("--repeat and --scipy-subset must be >= 1, --n-varied >= 10")
    if not 0.0 <= a.no_tmd_fraction <= 1.0:
        ap.error("--no-tmd-fraction must be in [0, 1]")
    return a


def sweep_subset(masses, stiff, m: int):
    """About ``m`` flat indices spread over the mass x stiffness grid (mass-major)."""
    import numpy as np

    nm = max(1, min(len(masses), int(round(np.sqrt(m * len(masses) / len(stiff))))))
    nk = max(1, -(-m // nm))
    im = np.unique(np.linspace(0, len(masses) - 1, nm).round().astype(int))
    ik = np.unique(np.linspace(0, len(stiff) - 1, nk).round().astype(int))
    return np.array([i * len(stiff) + j for i in im for j in ik])[:m]


def varied_subset(res, cases, m: int, seed: int):
    """``m`` settled cases of the varied batch, random, at least one without TMD."""
    import numpy as np

    rng = np.random.default_rng(seed + 1)
    ok = res.settled
    no = np.nonzero(ok & np.array([not c.tmd.enabled for c in cases]))[0]
    yes = np.nonzero(ok & np.array([c.tmd.enabled for c in cases]))[0]
    k_no = min(no.size, max(1, m // 6)) if m > 1 else 0
    pick = list(rng.choice(no, k_no, replace=False)) + list(
        rng.choice(yes, min(yes.size, m - k_no), replace=False)
    )
    return np.sort(np.array(pick, dtype=int))


def time_engine(cases, repeat):
    from cdpr_tmd import simulate_batch
    from cdpr_tmd.numerics.engine import pack

    t_pack, t_all, res = [], [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        pack(cases)
        t_pack.append(time.perf_counter() - t0)
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = simulate_batch(cases)
        t_all.append(time.perf_counter() - t0)
        if res is not None and not _equal(r.raw, res.raw):
            raise SystemExit("error: two runs of the same batch gave different results")
        res = r
    return min(t_pack), min(t_all), t_all, res


def _equal(a, b) -> bool:
    import numpy as np

    return bool(np.array_equal(a, b, equal_nan=True))


def bench_batch(name, cases, sub, res_engine, args, say):
    """SciPy on ``sub`` and the comparison; returns a row dict."""
    import numpy as np
    from _common import run_scipy

    t_end = res_engine.t_end
    sub_cases = [cases[i] for i in sub]
    say(f"  {name}: SciPy RK45 on {len(sub)} cases "
        f"({sum(not c.tmd.enabled for c in sub_cases)} without TMD) ...")  # fmt: skip
    recs = run_scipy(sub_cases, t_end[sub])
    solve = sum(r["solve_s"] for r in recs)
    sim_sub = float(t_end[sub].sum())
    sim_all = float(t_end.sum())
    scipy_full = solve * sim_all / sim_sub
    ours = res_engine.settling_time[sub]
    theirs = np.array([r["settling_time"] for r in recs])
    mismatch = int(np.sum(np.isfinite(ours) != np.isfinite(theirs)))
    both = np.isfinite(ours) & np.isfinite(theirs)
    diff = np.abs(ours - theirs)
    max_diff = float(diff[both].max()) if both.any() else float("nan")
    peak_rel = float(np.max(np.abs(res_engine.peak[sub] - [r["peak"] for r in recs])
                            / res_engine.peak[sub]))  # fmt: skip
    return {
        "scipy_cases": int(len(sub)),
        "scipy_solve_s": solve,
        "scipy_post_s": sum(r["post_s"] for r in recs),
        "scipy_nfev": int(sum(r["nfev"] for r in recs)),
        "engine_nfev_subset": int(res_engine.n_fev[sub].sum()),
        "simulated_s_subset": sim_sub,
        "simulated_s_batch": sim_all,
        "scipy_batch_estimate_s": scipy_full,
        "scipy_sims_per_s": len(cases) / scipy_full,
        "max_abs_dTs_s": max_diff,
        "median_abs_dTs_s": float(np.median(diff[both])) if both.any() else float("nan"),
        "settled_mismatch": mismatch,
        "max_rel_dpeak": peak_rel,
    }


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.fresh_cache:  # before numba is imported
        d = tempfile.mkdtemp(prefix="bench_numba_cache_")
        os.environ["NUMBA_CACHE_DIR"] = d
        atexit.register(shutil.rmtree, d, ignore_errors=True)

    import numba
    from _common import (
        DEFAULT_SEED,
        cable_terms,
        machine_info,
        machine_line,
        sweep_cases,
        varied_cases,
    )

    from cdpr_tmd import simulate_batch
    from cdpr_tmd.numerics.engine import pack

    seed = DEFAULT_SEED if args.seed is None else args.seed

    def say(*a):
        if not args.json:
            print(*a, flush=True)

    t_wall = time.perf_counter()
    sweep, masses, stiff = sweep_cases(args.quick)
    varied, vinfo = varied_cases(args.n_varied, seed, args.no_tmd_fraction)
    say(f"engine benchmark{' (--quick)' if args.quick else ''}: stated sweep "
        f"{len(masses)} masses x {len(stiff)} stiffnesses = {len(sweep)} cases at the centre; "
        f"varied batch {len(varied)} cases ({vinfo['n_without_tmd']} without TMD, "
        f"{vinfo['poses_redrawn']} poses redrawn, seed {seed}); best of {args.repeat}")  # fmt: skip

    # Warm-up: compile, or load numba's on-disk cache, then a second (timed) call.
    warm = sweep[:3] + varied[:3] + [c for c in varied if not c.tmd.enabled][:1]
    t0 = time.perf_counter()
    simulate_batch(warm)
    t_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate_batch(warm)
    t_second = time.perf_counter() - t0
    info = machine_info()
    say(machine_line(info))
    say(f"warm-up ({len(warm)} cases): first call {t_first:.2f} s "
        f"({'compile' if args.fresh_cache else 'compile or numba cache load'}), "
        f"second {t_second * 1e3:.1f} ms")  # fmt: skip

    batches = {"stated sweep": sweep, "varied": varied}
    rows = {}
    results = {}
    for name, cases in batches.items():
        t_pack, best, all_t, res = time_engine(cases, args.repeat)
        row = {
            "n": len(cases),
            "cable_terms": cable_terms(pack(cases)),
            "pack_s": t_pack,
            "engine_s": best,
            "engine_all_s": all_t,
            "engine_sims_per_s": len(cases) / best,
            "kernel_sims_per_s": len(cases) / max(best - t_pack, 1e-12),
            "settled": int(res.settled.sum()),
            "engine_nfev": int(res.n_fev.sum()),
        }
        # CPU time per right-hand-side evaluation: the wall time on all threads times
        # their count (packing included), over the evaluations.
        row["ns_per_eval_core"] = best * numba.get_num_threads() / row["engine_nfev"] * 1e9
        if args.single_thread:
            n_thr = numba.get_num_threads()
            numba.set_num_threads(1)
            try:
                _, best1, _, res1 = time_engine(cases, args.repeat)
            finally:
                numba.set_num_threads(n_thr)
            if not _equal(res1.raw, res.raw):
                print(f"error: {name}: 1-thread and parallel results differ", file=sys.stderr)
                return 1
            row["engine_1thread_s"] = best1
            row["engine_1thread_sims_per_s"] = len(cases) / best1
            row["ns_per_eval_1thread"] = best1 / row["engine_nfev"] * 1e9
        rows[name] = row
        results[name] = res
        say(f"  {name}: engine best {best:.3f} s (pack {t_pack * 1e3:.1f} ms), "
            f"{row['settled']}/{len(cases)} settled, {row['engine_nfev']} RHS evaluations")  # fmt: skip

    subs = {
        "stated sweep": sweep_subset(masses, stiff, args.scipy_subset),
        "varied": varied_subset(results["varied"], varied, args.scipy_subset, seed),
    }
    ok = True
    for name, cases in batches.items():
        rows[name].update(bench_batch(name, cases, subs[name], results[name], args, say))
        r = rows[name]
        r["ratio"] = r["engine_sims_per_s"] / r["scipy_sims_per_s"]
        if args.single_thread:
            r["ratio_1thread"] = r["engine_1thread_sims_per_s"] / r["scipy_sims_per_s"]
        if r["settled_mismatch"] or not (r["max_abs_dTs_s"] <= AGREEMENT_LIMIT):
            ok = False

    wall = time.perf_counter() - t_wall
    if args.json:
        print(json.dumps({"quick": args.quick, "repeat": args.repeat, "seed": seed,
                          "machine": info, "warmup_first_s": t_first,
                          "warmup_second_s": t_second, "batches": rows,
                          "agreement_limit_s": AGREEMENT_LIMIT, "agreement_ok": ok,
                          "wall_s": wall}))  # fmt: skip
    else:
        thr = info["numba_threads"]
        print()
        print(f"Results ({thr} numba threads, {info['cpu_count']} CPUs; engine time = "
              f"simulate_batch including pack, best of {args.repeat}; SciPy scaled to the "
              f"batch by simulated time)")  # fmt: skip
        hdr = (f"{'batch':13s} {'n':>5s} {'cables':>6s} {'pack s':>7s} {'engine s':>9s} "
               f"{'sims/s':>8s} {'SciPy n':>7s} {'SciPy s':>8s} {'SciPy sims/s':>12s} "
               f"{'ratio':>7s} {'ns/eval':>7s} {'max|dTs| s':>10s} {'max dpeak':>9s}")  # fmt: skip
        print(hdr)
        print("-" * len(hdr))
        for name, r in rows.items():
            print(f"{name:13s} {r['n']:5d} {r['cable_terms'] or '-':>6} {r['pack_s']:7.3f} "
                  f"{r['engine_s']:9.3f} {r['engine_sims_per_s']:8.0f} {r['scipy_cases']:7d} "
                  f"{r['scipy_solve_s']:8.2f} {r['scipy_sims_per_s']:12.2f} "
                  f"{r['ratio']:6.0f}x {r['ns_per_eval_core']:7.1f} {r['max_abs_dTs_s']:10.2e} "
                  f"{r['max_rel_dpeak']:9.1e}")  # fmt: skip
        if args.single_thread:
            for name, r in rows.items():
                print(f"  {name}, 1 thread: {r['engine_1thread_s']:.3f} s, "
                      f"{r['engine_1thread_sims_per_s']:.0f} sims/s, ratio "
                      f"{r['ratio_1thread']:.0f}x, {r['ns_per_eval_1thread']:.1f} ns per RHS "
                      f"evaluation (parallel speed-up "
                      f"{r['engine_1thread_s'] / r['engine_s']:.2f}x)")  # fmt: skip
        print(
            "cables = cable terms per simulation in the kernel: at the centre the four "
            "cables have one rest length and are merged into one term, so the stated "
            "sweep is the cheapest case; the varied batch is the general one."
        )
        print(
            "ratio = engine sims/s / SciPy sims/s; max|dTs| = largest settling-time "
            "difference on the SciPy cases (round-off level if both take the same steps, "
            f"tolerance level, ~1e-3 s, if not; limit {AGREEMENT_LIMIT:g} s); max dpeak "
            "= largest relative peak difference; ns/eval = engine time x threads / RHS "
            "evaluations (ns per right-hand-side evaluation per core, packing included)."
        )
        print("SciPy settling post-processing (not timed): "
              + ", ".join(f"{n} {r['scipy_post_s']:.2f} s" for n, r in rows.items())
              + f"; benchmark wall time {wall:.1f} s")  # fmt: skip
    if not ok:
        print(f"FAIL: settling times disagree by more than {AGREEMENT_LIMIT:g} s, or one side "
              "settles and the other does not", file=sys.stderr)  # fmt: skip
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
