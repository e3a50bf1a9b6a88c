"""Benchmark: the rigid-body model's kernel (``model.kind = "rigid_body"``) against the
3-DOF model's on the same cases, and against SciPy on its NumPy right-hand side.

Usage::

    python benchmarks/bench_rigid_body.py [--quick] [--n N] [--horizon T] [--repeat R]
                                          [--scipy-subset M] [--json]

N (default 64; ``--quick`` 16) poses drawn in quadrant IV (the varied batch's poses),
the paper's TMD at the centre, each simulated for a fixed ``T`` seconds (default 10 s:
``solver.t_max = T``, so both models integrate the same time whatever their early
stop; the rigid body's tilt keeps its energy, ``docs/rigid_body.md``).  Reported per
model: simulations/s, accepted steps/s and simulated seconds per wall second (best of
R runs of ``simulate_batch`` on all numba threads, packing included, after a warm-up),
and SciPy's ``solve_ivp`` RK45 at the same rtol/atol on ``System.rhs_numpy`` for M
cases, scaled to the batch by simulated time.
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
    ap.add_argument("--quick", action="store_true", help="16 poses, 1 SciPy case, 2 repeats")
    ap.add_argument("--n", type=int, default=None, help="poses (default 64)")
    ap.add_argument("--horizon", type=float, default=10.0, help="simulated time per case, s")
    ap.add_argument("--repeat", type=int, default=None, help="timed runs, best kept (default 3)")
    ap.add_argument("--scipy-subset", type=int, default=None, help="SciPy cases (default 2)")
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    a = ap.parse_args(argv)
    a.n = a.n or (16 if a.quick else 64)
    a.repeat = a.repeat or (2 if a.quick else 3)
    a.scipy_subset = a.scipy_subset or (1 if a.quick else 2)
    return a


def cases_for(kind: str, n: int, horizon: float):
    import dataclasses

    from _common import varied_cases

    base, _ = varied_cases(n, no_tmd_fraction=0.0)
    out = []
    for c in base:
        c = c.replace(model=kind).with_tmd(mass=0.057, stiffness=22.6, damping=0.25)
        out.append(c.replace(solver=dataclasses.replace(c.solver, t_max=horizon)))
    return out


def time_engine(cases, repeat: int) -> dict:
    import numpy as np

    from cdpr_tmd.numerics.engine import simulate_batch
    from cdpr_tmd.numerics.status import O_STEPS, O_T_END

    t0 = time.perf_counter()
    simulate_batch(cases[:4])  # warm-up: compile or load the kernel
    warm = time.perf_counter() - t0
    best, raw = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = simulate_batch(cases)
        best = min(best, time.perf_counter() - t0)
        raw = res.raw
    steps = float(np.sum(raw[:, O_STEPS]))
    simulated = float(np.sum(raw[:, O_T_END]))
    return {
        "warm_up_s": warm,
        "wall_s": best,
        "simulations_per_s": len(cases) / best,
        "steps_per_s": steps / best,
        "mean_steps": steps / len(cases),
        "simulated_s_per_wall_s": simulated / best,
    }


def time_scipy(cases, m: int) -> dict:
    import numpy as np
    from scipy.integrate import solve_ivp

    from cdpr_tmd.model.systems import get_system
    from cdpr_tmd.numerics.packing import pack, reference_velocity

    pick = np.linspace(0, len(cases) - 1, m).astype(int)
    wall = simulated = 0.0
    for i in pick:
        c = cases[int(i)]
        s = get_system(c.system_kind)
        f = s.rhs_numpy(c)
        y0 = pack([c]).y0[0]
        t0 = time.perf_counter()
        sol = solve_ivp(f, (0.0, c.solver.t_max), y0, method="RK45",
                        rtol=c.solver.rtol, atol=c.solver.atol * reference_velocity(c))  # fmt: skip
        wall += time.perf_counter() - t0
        simulated += float(sol.t[-1])
    return {"cases": int(m), "simulated_s_per_wall_s": simulated / wall}


def main(argv=None) -> int:
    a = parse_args(argv)
    from _common import machine_info, machine_line

    out = {"n": a.n, "horizon_s": a.horizon, "models": {}}
    for kind in ("rigid_body", "translational_3dof"):
        cases = cases_for(kind, a.n, a.horizon)
        row = time_engine(cases, a.repeat)
        row["scipy"] = time_scipy(cases, a.scipy_subset)
        row["speedup_vs_scipy"] = (
            row["simulated_s_per_wall_s"] / row["scipy"]["simulated_s_per_wall_s"]
        )
        out["models"][kind] = row
    rb, t3 = out["models"]["rigid_body"], out["models"]["translational_3dof"]
    out["rigid_over_3dof_time_per_step"] = t3["steps_per_s"] / rb["steps_per_s"]
    out["machine"] = machine_info()
    if a.json:
        print(json.dumps(out, indent=1))
        return 0
    print(machine_line(out["machine"]))
    print(f"{a.n} poses in quadrant IV, the paper's TMD, {a.horizon:g} s each")
    for kind, r in out["models"].items():
        print(f"{kind:20s} {r['simulations_per_s']:8.1f} sim/s  {r['steps_per_s']:10.0f} steps/s  "
              f"{r['mean_steps']:8.0f} steps/sim  {r['simulated_s_per_wall_s']:8.0f} sim-s/s  "
              f"SciPy {r['scipy']['simulated_s_per_wall_s']:6.1f} sim-s/s "
              f"({r['speedup_vs_scipy']:.0f}x)  warm-up {r['warm_up_s']:.1f} s")  # fmt: skip
    print(f"time per step, rigid body / 3-DOF: {out['rigid_over_3dof_time_per_step']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
