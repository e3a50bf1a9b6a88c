"""Benchmark: the whole ``cdpr-tmd reproduce`` and the SciPy loop on the same study.

1. Runs ``cdpr-tmd reproduce`` once to warm numba's cache, then ``--repeat`` more
   times into fresh folders (nothing reused) and reports the best wall time of the
   command and the study's own elapsed time.
2. Rebuilds the study's simulations (the centre sweep on the extended grid, and the
   workspace without and with the optimum TMD), runs them with the engine to get each
   one's simulated span ``t_end``, and times SciPy's ``solve_ivp`` RK45 (same rtol,
   atol, a plain-numpy right-hand side from ``bench_engine.py``) on a stratified random
   subset. The SciPy time for the whole study is estimated by scaling with the total
   simulated time, separately for cases with and without a TMD.

Usage::

    python benchmarks/bench_reproduce.py [--repeat R] [--scipy-subset M] [--json]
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
from bench_engine import run_scipy  # noqa: E402

from cdpr_tmd.config import case_from_config, load_config  # noqa: E402
from cdpr_tmd.config.grids import sweep_axes, workspace_axes  # noqa: E402
from cdpr_tmd.numerics.engine import simulate_batch  # noqa: E402


def time_reproduce(repeat: int) -> tuple[float, float, dict]:
    cmd = [sys.executable, "-m", "cdpr_tmd.cli", "reproduce", "--quiet", "--json", "--out"]
    best_wall, best_study, summary = float("inf"), float("inf"), {}
    for i in range(repeat + 1):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            res = subprocess.run([*cmd, d], capture_output=True, text=True, check=True)
            wall = time.perf_counter() - t0
        s = json.loads(res.stdout)
        if i == 0:
            continue  # warm-up (numba cache)
        if wall < best_wall:
            best_wall, best_study, summary = wall, s["elapsed_s"], s
    return best_wall, best_study, summary


def study_cases(summary: dict):
    cfg = load_config()
    case = case_from_config(cfg)
    masses, stiff = sweep_axes(cfg, extended=True)
    cases = [case.without_tmd()] + [
        case.with_tmd(mass=m, stiffness=k) for m in masses for k in stiff
    ]
    opt = (summary["sweep"]["optimum_mass"], summary["sweep"]["optimum_stiffness"])
    xs, ys = workspace_axes(cfg)
    ws_tmd = case.with_tmd(*opt)
    for y in ys:
        for x in xs:
            cases.append(ws_tmd.without_tmd().at_pose(x, y))
            cases.append(ws_tmd.at_pose(x, y))
    return cases


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--scipy-subset", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    wall, study_s, summary = time_reproduce(args.repeat)
    cases = study_cases(summary)
    t0 = time.perf_counter()
    res = simulate_batch(cases)
    engine_s = time.perf_counter() - t0
    t_end = res.t_end
    has_tmd = np.array([c.tmd.enabled for c in cases])
    rng = np.random.default_rng(args.seed)
    half = max(1, args.scipy_subset // 2)
    pick = np.concatenate([
        rng.choice(np.nonzero(has_tmd)[0], half, replace=False),
        rng.choice(np.nonzero(~has_tmd)[0], max(1, args.scipy_subset - half), replace=False),
    ])  # fmt: skip
    recs = run_scipy([cases[i] for i in pick], t_end[pick])
    est = 0.0
    for flag in (True, False):
        sel = [r for r, i in zip(recs, pick, strict=True) if has_tmd[i] == flag]
        per_s = sum(r["solve_s"] for r in sel) / sum(r["t_end"] for r in sel)
        est += per_s * float(t_end[has_tmd == flag].sum())
    diff = max(
        abs(r["settling_time"] - res.settling_time[i]) for r, i in zip(recs, pick, strict=True)
    )
    out = {
        "n_simulations": len(cases),
        "reproduce_wall_s": wall,
        "reproduce_study_s": study_s,
        "engine_simulations_s": engine_s,
        "scipy_estimate_s": est,
        "ratio_scipy_vs_engine_simulations": est / engine_s,
        "ratio_scipy_vs_reproduce_wall": est / wall,
        "scipy_subset": int(pick.size),
        "max_settling_diff_s": diff,
    }
    if args.json:
        print(json.dumps(out))
    else:
        print(
            f"reproduce: best wall {wall:.2f} s (study {study_s:.2f} s) over {args.repeat} warm runs"
        )
        print(f"the study's {len(cases)} simulations: engine {engine_s:.2f} s; SciPy RK45 loop "
              f"estimated {est:.0f} s from {pick.size} cases -> {est / engine_s:.0f}x "
              f"({est / wall:.0f}x against the whole reproduce command)")  # fmt: skip
        print(f"agreement on the subset: max |dT_s| = {diff:.2e} s")
    return 0 if diff < 1e-2 else 1


if __name__ == "__main__":
    raise SystemExit(main())
