"""Benchmark: 60 s harmonic responses in the compiled engine against a SciPy loop.

Usage::

    python benchmarks/bench_loads.py [--quick] [--repeat R] [--n N] [--scipy-subset M] [--json]

N (default 256; ``--quick`` 32) cases of the paper's robot at the centre with its TMD,
under ``excitation.kind = "harmonic"`` (0.5 N) at frequencies spread over 0.5-8 Hz (the
platform's natural frequency is 2.8 Hz), for 60 s (``solver.t_max = 60``, the force on
to the end, so no early stop), default tolerances.  Engine: the best of R (default 5)
runs of ``run_packed`` on all numba threads (packing timed apart); all runs must give
identical results.  SciPy: ``solve_ivp(method="RK45")`` with the case's rtol and the
engine's atol on the model's NumPy right-hand side with the NumPy force
(:func:`cdpr_tmd.model.loads.force`), ``max_step`` as the engine's, on M (default 8)
of the cases, timed and scaled to the N; the final z1 of both is compared.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="32 cases, 2 rounds, 4 SciPy cases")
    ap.add_argument("--repeat", type=int, default=None, help="timed rounds (default 5)")
    ap.add_argument("--n", type=int, default=None, help="cases (default 256)")
    ap.add_argument("--scipy-subset", type=int, default=None, help="SciPy cases (default 8)")
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    a = ap.parse_args(argv)
    a.repeat = a.repeat or (2 if a.quick else 5)
    a.n = a.n or (32 if a.quick else 256)
    a.scipy_subset = a.scipy_subset or (4 if a.quick else 8)
    if a.repeat < 1 or a.n < 1 or a.scipy_subset < 1:
        ap.error("--repeat, --n and --scipy-subset must be >= 1")
    return a


def main(argv=None) -> int:
    args = parse_args(argv)
    import numpy as np
    from _common import machine_info, machine_line
    from scipy.integrate import solve_ivp

    from cdpr_tmd import Case, Excitation, Solver
    from cdpr_tmd.model import loads
    from cdpr_tmd.model.systems import get_system
    from cdpr_tmd.numerics.engine import pack, run_packed
    from cdpr_tmd.numerics.packing import reference_velocity
    from cdpr_tmd.numerics.status import O_STEPS, O_T_END

    def say(*a):
        if not args.json:
            print(*a, flush=True)

    base = Case.paper().replace(solver=Solver(t_max=60.0))
    freqs = np.linspace(0.5, 8.0, args.n)
    cases = [
        base.replace(
            excitation=Excitation("harmonic", impulse=0.0, amplitude=0.5, frequency=float(f))
        )  # fmt: skip
        for f in freqs
    ]
    t = time.perf_counter()
    batch = pack(cases)
    t_pack = time.perf_counter() - t
    say(f"harmonic-load benchmark{' (--quick)' if args.quick else ''}: {args.n} cases, "
        f"0.5 N at {freqs[0]:g}-{freqs[-1]:g} Hz for 60 s, {args.repeat} rounds")  # fmt: skip
    t = time.perf_counter()
    run_packed(batch.take(np.arange(min(4, args.n))))
    info = machine_info()
    say(machine_line(info))
    say(f"compile / warm-up: {time.perf_counter() - t:.1f} s; pack: {t_pack:.3f} s")
    best, ref = np.inf, None
    for _ in range(args.repeat):
        t = time.perf_counter()
        out, y_end = run_packed(batch, final_state=True)
        best = min(best, time.perf_counter() - t)
        if ref is not None and not (np.array_equal(out, ref[0], equal_nan=True)
                                    and np.array_equal(y_end, ref[1])):  # fmt: skip
            raise SystemExit("engine runs differ")
        ref = (out, y_end)
    out, y_end = ref
    assert np.all(out[:, O_T_END] == 60.0)
    engine_rate = args.n / best
    # SciPy on a subset spread over the frequencies.
    idx = np.unique(np.linspace(0, args.n - 1, args.scipy_subset).round().astype(int))
    system = get_system(base.system_kind)
    sci_time, diffs = 0.0, []
    for i in idx:
        c = cases[int(i)]
        rhs = system.rhs_numpy(c)
        ex = c.excitation
        atol = c.solver.atol * reference_velocity(c)
        y0 = np.array(system.pack(c).y0)
        t = time.perf_counter()
        sol = solve_ivp(lambda s, y, rhs=rhs, ex=ex: rhs(s, y, float(loads.force(ex, s))),
                        (0.0, 60.0), y0, method="RK45", rtol=c.solver.rtol, atol=atol,
                        max_step=loads.max_step(ex))  # fmt: skip
        sci_time += time.perf_counter() - t
        scale = float(np.max(np.abs(sol.y[0])))
        diffs.append(abs(float(sol.y[0, -1]) - float(y_end[i, 0])) / scale)
    sci_rate = len(idx) / sci_time
    result = {
        "machine": info,
        "n": args.n,
        "engine_s": best,
        "engine_sim_per_s": engine_rate,
        "engine_steps_mean": float(np.mean(out[:, O_STEPS])),
        "scipy_cases": len(idx),
        "scipy_s_per_sim": sci_time / len(idx),
        "scipy_sim_per_s": sci_rate,
        "speedup": engine_rate / sci_rate,
        "final_z1_max_rel_diff": float(max(diffs)),
    }
    if args.json:
        print(json.dumps(result))
    else:
        say(f"engine : {best:.3f} s for {args.n} -> {engine_rate:.1f} simulations/s "
            f"({result['engine_steps_mean']:.0f} steps each)")  # fmt: skip
        say(f"SciPy  : {sci_time / len(idx):.3f} s per simulation ({len(idx)} timed) -> "
            f"{sci_rate:.2f} simulations/s")  # fmt: skip
        say(
            f"speed-up: {result['speedup']:.0f}x; final z1 differs by at most "
            f"{result['final_z1_max_rel_diff']:.1e} of the peak (RK45 at the same tolerances)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
