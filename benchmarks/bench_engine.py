"""Benchmark: the compiled batch engine against a plain SciPy ``solve_ivp`` loop.

Usage::

    python benchmarks/bench_engine.py [--n N] [--scipy-subset M] [--json]

What it does (see ``benchmarks/README.md``):

1. Builds a seeded batch of N (>= 500) variants of the paper's case: poses in
   quadrant IV (0 <= x <= 0.4 m, -0.4 <= y <= 0 m), TMD mass 0.05..0.15 kg and
   stiffness 1..25 N/m, plus a fraction of cases without a TMD.
2. Warms numba up on a small batch (JIT compile, or loading the on-disk cache) and
   reports that time separately.
3. Times ``cdpr_tmd.engine.simulate_batch(cases)`` on all numba threads and on one.
4. Runs SciPy ``solve_ivp(method="RK45", dense_output=True)`` with a numpy
   right-hand side written here from the equations (not the package's) on a random
   subset of M cases, over each case's engine ``t_end``, with the same rtol/atol;
   takes the settling time from the dense output (peak |z1|, then the last re-entry
   into the band, both by root finding), checks it against the engine (exit 1 if the
   largest difference exceeds 1e-2 s), and scales the SciPy time to the full batch
   by the ratio of total simulated time.
"""

from __future__ import annotations

import argparse
import atexit
import json
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time

AGREEMENT_LIMIT = 1e-2  # s, largest accepted |T_s(engine) - T_s(SciPy)|

# Sampling ranges (the brief): quadrant IV poses and TMD values.
X_RANGE = (0.0, 0.4)  # m
Y_RANGE = (-0.4, 0.0)  # m
TMD_MASS_RANGE = (0.05, 0.15)  # kg
TMD_STIFFNESS_RANGE = (1.0, 25.0)  # N/m


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=600, help="batch size (>= 500, default 600)")
    ap.add_argument(
        "--scipy-subset", type=int, default=12, help="cases run with SciPy (default 12)"
    )
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    ap.add_argument("--seed", type=int, default=20240601, help="random seed")
    ap.add_argument(
        "--no-tmd-fraction",
        type=float,
        default=0.1,
        help="fraction of the batch without a TMD (default 0.1)",
    )
    ap.add_argument(
        "--repeat", type=int, default=3, help="timed engine runs per thread count (best kept)"
    )
    ap.add_argument(
        "--fresh-cache",
        action="store_true",
        help="compile numba into an empty temporary cache, so the warm-up time is a real "
        "JIT compile rather than a load of the on-disk cache",
    )
    a = ap.parse_args(argv)
    if a.n < 500:
        ap.error(f"--n must be >= 500, got {a.n}")
    if not 1 <= a.scipy_subset <= a.n:
        ap.error(f"--scipy-subset must be in [1, N], got {a.scipy_subset}")
    if not 0.0 <= a.no_tmd_fraction <= 1.0:
        ap.error("--no-tmd-fraction must be in [0, 1]")
    if a.repeat < 1:
        ap.error("--repeat must be >= 1")
    return a


# ----------------------------------------------------------------------------- cases
def build_cases(n, seed, no_tmd_fraction):
    """``n`` seeded variants of the paper's case.

    Poses are drawn uniformly in quadrant IV; a pose where the case is invalid is
    redrawn (the paper's two-point stiffness law turns negative for cables longer than
    about 1.19 m, which happens near the (0.4, -0.4) corner).  Returns
    ``(cases, info)`` with ``info`` describing the draw.
    """
    import numpy as np

    from cdpr_tmd.errors import ConfigError
    from cdpr_tmd.model.case import Case

    rng = np.random.default_rng(seed)
    base = Case()
    n_no = int(round(no_tmd_fraction * n))
    no_tmd = np.zeros(n, dtype=bool)
    no_tmd[rng.choice(n, size=n_no, replace=False)] = True
    cases = []
    rejected = 0
    for i in range(n):
        while True:
            x = float(rng.uniform(*X_RANGE))
            y = float(rng.uniform(*Y_RANGE))
            m = float(rng.uniform(*TMD_MASS_RANGE))
            k = float(rng.uniform(*TMD_STIFFNESS_RANGE))
            try:
                c = base.at_pose(x, y)
                c = c.without_tmd() if no_tmd[i] else c.with_tmd(mass=m, stiffness=k)
            except ConfigError:
                rejected += 1
                continue
            break
        cases.append(c)
    info = {"n": n, "n_without_tmd": n_no, "poses_redrawn": rejected, "seed": seed}
    return cases, info


# ----------------------------------------------------------------------------- SciPy side
def make_rhs(case):
    """Plain-numpy right-hand side of eqs. (17)-(18) (eq. 12 without a TMD).

    State ``[z1, v1, z2, v2]``.  Per cable: spring force ``(k (L - l0) + pt) z / L``
    with ``L = sqrt(l0^2 + z^2)`` (``L - l0`` written as ``z^2 / (L + l0)``, the same
    number without the cancellation), damper ``b z^2 / (l0^2 + z^2) v``; air damping
    ``b_r v``; TMD force ``k_a (z1 - z2) + b_a (v1 - v2)``.
    """
    import numpy as np

    cs = case.cables()
    l0 = np.asarray(cs.rest_lengths, dtype=float)
    k = np.asarray(cs.stiffness, dtype=float)
    b = np.asarray(cs.damping, dtype=float)
    pt = np.asarray(cs.pretension, dtype=float)
    l0sq = l0 * l0
    me = float(case.platform_mass)
    br = float(case.air_damping)
    tmd = case.tmd
    has_tmd = bool(tmd.enabled)
    ma, ka, ba = float(tmd.mass), float(tmd.stiffness), float(tmd.damping)

    def rhs(t, y):
        z1, v1, z2, v2 = y
        zz = z1 * z1
        L = np.sqrt(l0sq + zz)
        f_spring = np.sum((k * (zz / (L + l0)) + pt) * z1 / L)
        f_damper = np.sum(b * zz / (l0sq + zz)) * v1
        f = f_spring + f_damper + br * v1
        if has_tmd:
            ft = ka * (z1 - z2) + ba * (v1 - v2)
            return np.array([v1, -(f + ft) / me, v2, ft / ma])
        return np.array([v1, -f / me, 0.0, 0.0])

    return rhs


def scipy_settling(sol, t_end, band_fraction):
    """Settling time from a SciPy dense solution.

    The extrema of z1 are the zeros of v1 (found by ``brentq`` on the dense output in
    every step where v1 changes sign); the peak is the largest |z1| at an extremum.
    Scanning the extrema backwards, the last one with |z1| > band starts the last
    excursion; the re-entry is the root of ``|z1| - band`` between it and the next
    zero crossing of z1 (or ``t_end``), where z1 is monotone.

    Returns ``(settling_time, peak)``; the settling time is NaN if the response
    ends outside the band.
    """
    import numpy as np
    from scipy.optimize import brentq

    dense = sol.sol
    ts = sol.t
    z = sol.y[0]
    v = sol.y[1]

    def z1(t):
        return float(dense(t)[0])

    def v1(t):
        return float(dense(t)[1])

    # Extremum times: zeros of v1 inside steps with a sign change.
    idx = np.nonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)[0]

    def zero_of_v1(i):
        lo, hi = ts[i], ts[i + 1]
        if v1(lo) * v1(hi) > 0.0:  # the interpolant's sign differs at a step end: widen
            lo, hi = ts[max(i - 1, 0)], ts[min(i + 2, ts.size - 1)]
        return brentq(v1, lo, hi, xtol=1e-14)

    t_ext = np.array([zero_of_v1(i) for i in idx])
    z_ext = np.array([z1(t) for t in t_ext])
    # Include the end points (|z1| at t = 0 is 0 for an impulse; at t_end it may be the max).
    peak = float(max(np.max(np.abs(z_ext), initial=0.0), abs(z[0]), abs(z[-1])))
    band = band_fraction * peak
    if abs(z[-1]) > band:
        return float("nan"), peak
    outside = np.nonzero(np.abs(z_ext) > band)[0]
    if outside.size == 0:
        return float(ts[0]), peak
    j = int(outside[-1])
    te = float(t_ext[j])
    s = 1.0 if z_ext[j] > 0 else -1.0
    # First step point after te where z1 has crossed zero; else t_end.
    after = np.nonzero((ts > te) & (s * z <= 0.0))[0]
    t_hi = float(ts[after[0]]) if after.size else float(t_end)
    t_settle = brentq(lambda t: s * z1(t) - band, te, t_hi, xtol=1e-14)
    return float(t_settle), peak


def run_scipy(cases, t_ends):
    """Run solve_ivp RK45 on each case over [0, t_end]; returns per-case records."""
    from scipy.integrate import solve_ivp

    out = []
    for case, t_end in zip(cases, t_ends, strict=True):
        if case.excitation.kind != "impulse":
            raise SystemExit("the SciPy reference handles impulse excitation only")
        if case.settling.mode != "relative" or case.model != "nonlinear":
            raise SystemExit("the SciPy reference handles the relative band, nonlinear model")
        rhs = make_rhs(case)
        y0 = [0.0, case.excitation.impulse / case.platform_mass, 0.0, 0.0]
        t0 = time.perf_counter()
        sol = solve_ivp(
            rhs,
            (0.0, float(t_end)),
            y0,
            method="RK45",
            rtol=case.solver.rtol,
            atol=case.solver.atol,
            dense_output=True,
        )
        t_solve = time.perf_counter() - t0
        if sol.status != 0:
            raise SystemExit(f"solve_ivp failed: {sol.message}")
        t1 = time.perf_counter()
        ts, peak = scipy_settling(sol, t_end, case.settling.band)
        t_post = time.perf_counter() - t1
        out.append(
            {
                "t_end": float(t_end),
                "solve_s": t_solve,
                "settling_post_s": t_post,
                "settling_time": ts,
                "peak": peak,
                "nfev": int(sol.nfev),
                "steps": int(sol.t.size - 1),
                "tmd": bool(case.tmd.enabled),
            }
        )
    return out


# ----------------------------------------------------------------------------- engine side
def time_engine(simulate_batch, cases, repeat):
    """Best and all wall times of ``simulate_batch(cases)``; returns (best, times, result)."""
    times = []
    res = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = simulate_batch(cases)
        times.append(time.perf_counter() - t0)
    return min(times), times, res


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.fresh_cache:
        # Must happen before numba is imported anywhere.
        cache_dir = tempfile.mkdtemp(prefix="bench_numba_cache_")
        os.environ["NUMBA_CACHE_DIR"] = cache_dir
        atexit.register(shutil.rmtree, cache_dir, ignore_errors=True)

    t_import = time.perf_counter()
    import numba
    import numpy as np

    from cdpr_tmd.numerics.engine import SETTLED, pack, simulate_batch

    t_import = time.perf_counter() - t_import

    def say(*a):
        if not args.json:
            print(*a, flush=True)

    t_wall0 = time.perf_counter()
    n_threads = numba.get_num_threads()
    say(f"cdpr_tmd engine benchmark: N={args.n}, SciPy subset M={args.scipy_subset}, "
        f"seed={args.seed}, numba {numba.__version__}, {n_threads} threads "
        f"({os.cpu_count()} CPUs)")  # fmt: skip

    # -- cases
    t0 = time.perf_counter()
    cases, info = build_cases(args.n, args.seed, args.no_tmd_fraction)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    pack(cases)
    t_pack = time.perf_counter() - t0

    # -- warm-up: a small batch (with and without a TMD) compiles or loads the kernels.
    warm = cases[:4] + [c for c in cases if not c.tmd.enabled][:1]
    t0 = time.perf_counter()
    simulate_batch(warm)
    t_warm_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate_batch(warm)
    t_warm_second = time.perf_counter() - t0
    try:
        layer = numba.threading_layer()
    except ValueError:
        layer = "unknown"
    say(f"  cases built in {t_build:.3f} s ({info['n_without_tmd']} without TMD, "
        f"{info['poses_redrawn']} invalid poses redrawn); packing {t_pack:.3f} s")  # fmt: skip
    say(f"  warm-up ({len(warm)} cases): first call {t_warm_first:.3f} s "
        f"({'JIT compile' if args.fresh_cache else 'JIT compile or numba cache load'}), "
        f"second call {t_warm_second:.4f} s; threading layer {layer}")  # fmt: skip

    # -- engine, all threads and one thread
    best_par, times_par, res = time_engine(simulate_batch, cases, args.repeat)
    numba.set_num_threads(1)
    try:
        best_one, times_one, res_one = time_engine(simulate_batch, cases, args.repeat)
    finally:
        numba.set_num_threads(n_threads)
    if not np.array_equal(res.raw, res_one.raw, equal_nan=True):
        print("error: 1-thread and parallel results differ", file=sys.stderr)
        return 1

    settled = res.settled
    t_end = res.t_end
    total_sim_time = float(np.sum(t_end))
    n_fev_total = int(np.sum(res.n_fev))
    sims_par = args.n / best_par
    sims_one = args.n / best_one
    say(f"  engine: {int(settled.sum())}/{args.n} settled, simulated time "
        f"{total_sim_time:.1f} s in total, {n_fev_total} RHS evaluations")  # fmt: skip
    say(f"  engine, {n_threads} threads: best {best_par:.3f} s of {args.repeat} "
        f"-> {sims_par:.1f} simulations/s")  # fmt: skip
    say(
        f"  engine, 1 thread:  best {best_one:.3f} s of {args.repeat} "
        f"-> {sims_one:.1f} simulations/s  (parallel speed-up {best_one / best_par:.2f}x)"
    )

    # -- SciPy on a random subset of settled cases
    rng = np.random.default_rng(args.seed + 1)
    pool = np.nonzero(res.status == SETTLED)[0]
    m = min(args.scipy_subset, pool.size)
    sub = np.sort(rng.choice(pool, size=m, replace=False))
    sub_cases = [cases[i] for i in sub]
    say(f"  SciPy solve_ivp RK45 on {m} cases "
        f"({sum(not c.tmd.enabled for c in sub_cases)} without TMD) ...")  # fmt: skip
    # One tiny solve first, so imports and first-call costs are not timed.
    run_scipy(sub_cases[:1], [min(0.1, float(t_end[sub[0]]))])
    recs = run_scipy(sub_cases, t_end[sub])
    scipy_solve = sum(r["solve_s"] for r in recs)
    scipy_post = sum(r["settling_post_s"] for r in recs)
    sub_sim_time = float(np.sum(t_end[sub]))
    scipy_s_per_sim_s = scipy_solve / sub_sim_time
    scale = total_sim_time / sub_sim_time
    scipy_full_est = scipy_solve * scale
    ratio_par = scipy_full_est / best_par
    ratio_one = scipy_full_est / best_one

    ours = res.settling_time[sub]
    theirs = np.array([r["settling_time"] for r in recs])
    both = np.isfinite(ours) & np.isfinite(theirs)
    mismatch_nan = int(np.sum(np.isfinite(ours) != np.isfinite(theirs)))
    diff = np.abs(ours - theirs)
    max_diff = float(np.max(diff[both])) if both.any() else float("nan")
    peak_rel = np.abs(res.peak[sub] - np.array([r["peak"] for r in recs])) / res.peak[sub]
    max_peak_rel = float(np.max(peak_rel))
    ok = mismatch_nan == 0 and both.any() and max_diff <= AGREEMENT_LIMIT

    say(f"  SciPy: {scipy_solve:.2f} s for {sub_sim_time:.1f} simulated s "
        f"({sum(r['nfev'] for r in recs)} RHS evaluations; engine "
        f"{int(np.sum(res.n_fev[sub]))}) "
        f"-> {scipy_s_per_sim_s * 1e3:.2f} ms per simulated second; "
        f"settling post-processing {scipy_post:.2f} s (not counted)")  # fmt: skip
    say(
        f"  SciPy loop scaled to the full batch (x{scale:.1f} by simulated time): "
        f"{scipy_full_est:.1f} s"
    )
    say("")
    say("Results")
    say(f"  simulations per second, {n_threads} threads: {sims_par:.1f}")
    say(f"  simulations per second, 1 thread:  {sims_one:.1f}")
    say(f"  SciPy RK45 seconds per simulated second: {scipy_s_per_sim_s:.3e}")
    say(f"  speed ratio engine vs SciPy loop (full batch, scaled): {ratio_par:.0f}x "
        f"({n_threads} threads), {ratio_one:.0f}x (1 thread)")  # fmt: skip
    say(f"  agreement: max |T_s(engine) - T_s(SciPy)| = {max_diff:.3e} s over "
        f"{int(both.sum())} cases (limit {AGREEMENT_LIMIT:g} s); "
        f"max relative peak difference {max_peak_rel:.2e}")  # fmt: skip
    wall = time.perf_counter() - t_wall0
    say(f"  benchmark wall time {wall:.1f} s")

    if args.json:
        report = {
            "n": args.n,
            "scipy_subset": m,
            "seed": args.seed,
            "n_without_tmd": info["n_without_tmd"],
            "poses_redrawn": info["poses_redrawn"],
            "n_settled": int(settled.sum()),
            "numba_threads": n_threads,
            "cpu_count": os.cpu_count(),
            "threading_layer": layer,
            "numba_version": numba.__version__,
            "python": platform.python_version(),
            "import_s": t_import,
            "build_cases_s": t_build,
            "pack_s": t_pack,
            "warmup_first_call_s": t_warm_first,
            "warmup_second_call_s": t_warm_second,
            "fresh_cache": bool(args.fresh_cache),
            "engine_parallel_s": best_par,
            "engine_parallel_all_s": times_par,
            "engine_1thread_s": best_one,
            "engine_1thread_all_s": times_one,
            "engine_median_parallel_s": statistics.median(times_par),
            "sims_per_s_parallel": sims_par,
            "sims_per_s_1thread": sims_one,
            "parallel_speedup": best_one / best_par,
            "total_simulated_time_s": total_sim_time,
            "subset_simulated_time_s": sub_sim_time,
            "engine_rhs_evaluations": n_fev_total,
            "engine_subset_rhs_evaluations": int(np.sum(res.n_fev[sub])),
            "scipy_subset_rhs_evaluations": int(sum(r["nfev"] for r in recs)),
            "scipy_subset_solve_s": scipy_solve,
            "scipy_subset_settling_post_s": scipy_post,
            "scipy_s_per_simulated_s": scipy_s_per_sim_s,
            "scipy_full_batch_estimate_s": scipy_full_est,
            "speed_ratio_parallel": ratio_par,
            "speed_ratio_1thread": ratio_one,
            "agreement_max_abs_diff_s": max_diff,
            "agreement_limit_s": AGREEMENT_LIMIT,
            "agreement_settled_mismatch": mismatch_nan,
            "peak_max_rel_diff": max_peak_rel,
            "agreement_ok": bool(ok),
            "wall_s": wall,
        }
        print(json.dumps(report))
    if not ok:
        print(
            f"FAIL: settling times disagree (max diff {max_diff:.3e} s > {AGREEMENT_LIMIT:g} s, "
            f"or {mismatch_nan} settled/not-settled mismatches)",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
