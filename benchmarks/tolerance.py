"""Convergence of settling times in the solver tolerances (docs/numerics.md).

Runs a fixed set of cases (centre and corner poses, with and without TMDs of several
tunings, impulses from 1e-5 to 10 N s) at decreasing tolerances and prints, for each, the largest settling-time
difference from the tightest run, the right-hand-side evaluations and the wall time.

Usage::

    python benchmarks/tolerance.py [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from cdpr_tmd import Case, Excitation, Solver, simulate_batch

TOLERANCES = [
    (1e-11, 1e-14),
    (1e-9, 1e-12),
    (1e-8, 1e-11),
    (1e-7, 1e-10),
    (1e-6, 1e-9),
    (1e-5, 1e-8),
]


def cases() -> list[Case]:
    base = Case.paper()
    out = [base.with_tmd(mass=m, stiffness=k) for m in (0.05, 0.08, 0.12) for k in (5, 15, 22.6)]
    out += [base.without_tmd(), base.without_tmd().at_pose(0.3, -0.3)]
    out += [base.at_pose(0.375, -0.375), base.without_tmd().at_pose(0.375, -0.375)]
    # Small and large impulses: atol scales with the excitation (engine.reference_velocity).
    for j in (1e-5, 10.0):
        c = base.replace(excitation=Excitation("impulse", j))
        out += [c, c.without_tmd()]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    cs = cases()
    simulate_batch(cs[:1])  # compile / load the cache
    rows = []
    ref = None
    for rtol, atol in TOLERANCES:
        batch = [c.replace(solver=Solver(rtol=rtol, atol=atol)) for c in cs]
        t0 = time.perf_counter()
        r = simulate_batch(batch)
        dt = time.perf_counter() - t0
        ts = r.settling_time
        if ref is None:
            ref = ts
        # A case that settles at one tolerance and not at the other is counted, not a NaN.
        both = np.isfinite(ts) & np.isfinite(ref)
        rows.append({"rtol": rtol, "atol": atol,
                     "max_abs_diff_s": float(np.max(np.abs(ts - ref)[both], initial=0.0)),
                     "settled": int(r.settled.sum()),
                     "settled_mismatch": int(np.sum(np.isfinite(ts) != np.isfinite(ref))),
                     "rhs_evaluations": int(r.n_fev.sum()), "wall_s": dt})  # fmt: skip
    ok = all(row["settled_mismatch"] == 0 for row in rows)
    if args.json:
        ref_list = [None if not np.isfinite(v) else float(v) for v in ref]
        print(json.dumps({"n_cases": len(cs), "rows": rows, "reference_settling_times": ref_list}))
        return 0 if ok else 1
    print(f"{len(cs)} cases; reference = rtol {TOLERANCES[0][0]:g}, atol {TOLERANCES[0][1]:g} "
          f"(solver.atol, scaled by the excitation's reference velocity in the engine)")  # fmt: skip
    print(f"{'rtol':>8} {'atol':>8} {'settled':>7} {'max |dT_s| (s)':>16} {'RHS evals':>12} "
          f"{'wall (s)':>9}")  # fmt: skip
    for row in rows:
        print(f"{row['rtol']:8.0e} {row['atol']:8.0e} {row['settled']:7d} "
              f"{row['max_abs_diff_s']:16.3e} {row['rhs_evaluations']:12d} {row['wall_s']:9.3f}")  # fmt: skip
    if not ok:
        print("note: some cases settle at one tolerance and not at the other (not in max |dT_s|)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
