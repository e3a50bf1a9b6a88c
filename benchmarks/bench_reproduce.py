"""Benchmark: the paper's study (``cdpr-tmd reproduce --paper-only``) and a SciPy loop
estimate for the same study.

Usage::

    python benchmarks/bench_reproduce.py [--quick] [--repeat R] [--scipy-subset M] [--json]

1. Runs ``python -m cdpr_tmd reproduce --paper-only --quiet --json --out DIR`` (the
   studies beyond the paper have benchmarks of their own to be) once to warm numba's
   cache, then R more times into fresh temporary folders (nothing reused), and reports
   the best wall time of the command and the study's own ``elapsed_s``.
2. Rebuilds the study's simulations (the centre sweep on the extended grid, and the
   workspace without and with the sweep's optimum TMD), runs them with
   ``simulate_batch`` to get each one's ``t_end``, and times SciPy's ``solve_ivp`` RK45
   (same rtol/atol, the model's NumPy right-hand side) on a random subset, half with and
   half without a TMD.  The SciPy time for the whole study is estimated by scaling with
   the simulated time, separately for cases with and without a TMD.

``--quick`` runs ``reproduce`` on coarse grids (``--set`` overrides: mass step 0.02 kg,
stiffness step 2 N/m, a 5 x 5 workspace), one timed run, 4 SciPy cases.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import run_scipy  # noqa: E402

from cdpr_tmd import simulate_batch  # noqa: E402
from cdpr_tmd.config import case_from_config, load_config  # noqa: E402
from cdpr_tmd.config.grids import sweep_axes, workspace_axes  # noqa: E402

QUICK_SETS = ["sweep.mass_step=0.02", "sweep.stiffness_step=2", "workspace.nx=5",
              "workspace.ny=5"]  # fmt: skip


def time_reproduce(repeat: int, sets: list[str]) -> tuple[float, float, dict, float]:
    cmd = [sys.executable, "-m", "cdpr_tmd", "reproduce", "--paper-only", "--quiet", "--json"]
    for s in sets:
        cmd += ["--set", s]
    best_wall, best_study, summary, first = float("inf"), float("inf"), {}, 0.0
    for i in range(repeat + 1):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            res = subprocess.run([*cmd, "--out", d], capture_output=True, text=True)
            wall = time.perf_counter() - t0
        if res.returncode != 0:
            raise SystemExit(f"reproduce failed ({res.returncode}):\n{res.stderr[-2000:]}")
        s = json.loads(res.stdout)
        if i == 0:
            first = wall  # warm-up (compile or numba cache load)
            continue
        if wall < best_wall:
            best_wall, best_study, summary = wall, s["elapsed_s"], s
    return best_wall, best_study, summary, first


def study_cases(summary: dict, sets: list[str]):
    cfg = load_config(None, sets)
    case = case_from_config(cfg)
    masses, stiff = sweep_axes(cfg, extended=True)
    cases = [case.without_tmd()] + [
        case.with_tmd(mass=float(m), stiffness=float(k)) for m in masses for k in stiff
    ]
    opt_m, opt_k = summary["sweep"]["optimum_mass"], summary["sweep"]["optimum_stiffness"]
    ws_tmd = case.with_tmd(mass=opt_m, stiffness=opt_k) if opt_m is not None else case
    xs, ys = workspace_axes(cfg)
    for y in ys:
        for x in xs:
            cases.append(ws_tmd.without_tmd().at_pose(float(x), float(y)))
            cases.append(ws_tmd.at_pose(float(x), float(y)))
    return cases


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="coarse grids, one timed run")
    ap.add_argument("--repeat", type=int, default=None, help="timed runs (default 2)")
    ap.add_argument("--scipy-subset", type=int, default=None, help="SciPy cases (default 10)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    repeat = args.repeat or (1 if args.quick else 2)
    m = args.scipy_subset or (4 if args.quick else 10)
    sets = QUICK_SETS if args.quick else []

    wall, study_s, summary, first = time_reproduce(repeat, sets)
    cases = study_cases(summary, sets)
    simulate_batch(cases[:2])
    t0 = time.perf_counter()
    res = simulate_batch(cases)
    engine_s = time.perf_counter() - t0
    t_end = res.t_end
    has_tmd = np.array([c.tmd.enabled for c in cases])
    rng = np.random.default_rng(args.seed)
    half = max(1, m // 2)
    pick = np.concatenate([
        rng.choice(np.nonzero(has_tmd)[0], half, replace=False),
        rng.choice(np.nonzero(~has_tmd)[0], max(1, m - half), replace=False),
    ])  # fmt: skip
    recs = run_scipy([cases[i] for i in pick], t_end[pick])
    est = 0.0
    for flag in (True, False):
        sel = [r for r, i in zip(recs, pick, strict=True) if has_tmd[i] == flag]
        per_s = sum(r["solve_s"] for r in sel) / sum(r["t_end"] for r in sel)
        est += per_s * float(t_end[has_tmd == flag].sum())
    d = np.array(
        [r["settling_time"] - res.settling_time[i] for r, i in zip(recs, pick, strict=True)]
    )
    both = np.isfinite(d)
    mismatch = int(np.sum(np.isfinite([r["settling_time"] for r in recs])
                          != np.isfinite(res.settling_time[pick])))  # fmt: skip
    diff = float(np.max(np.abs(d[both]))) if both.any() else float("nan")
    out = {
        "quick": args.quick,
        "n_simulations": len(cases),
        "reproduce_first_wall_s": first,
        "reproduce_wall_s": wall,
        "reproduce_study_s": study_s,
        "engine_simulations_s": engine_s,
        "scipy_estimate_s": est,
        "ratio_scipy_vs_engine_simulations": est / engine_s,
        "ratio_scipy_vs_reproduce_wall": est / wall,
        "scipy_subset": int(pick.size),
        "max_settling_diff_s": diff,
        "settled_mismatch": mismatch,
    }
    if args.json:
        print(json.dumps(out))
    else:
        print(f"reproduce{' (--quick: ' + ', '.join(sets) + ')' if sets else ''}: "
              f"best wall {wall:.2f} s (study {study_s:.2f} s) over {repeat} warm run(s); "
              f"warm-up run {first:.2f} s")  # fmt: skip
        print(f"the study's {len(cases)} simulations: engine {engine_s:.2f} s; SciPy RK45 loop "
              f"estimated {est:.0f} s from {pick.size} cases -> {est / engine_s:.0f}x "
              f"({est / wall:.0f}x against the whole reproduce command)")  # fmt: skip
        print(f"agreement on the subset: max |dT_s| = {diff:.2e} s, "
              f"{mismatch} settled/not-settled mismatches")  # fmt: skip
    return 0 if (diff < 1e-2 and mismatch == 0) else 1


if __name__ == "__main__":
    raise SystemExit(main())
