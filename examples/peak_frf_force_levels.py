"""How the TMD minimising the nonlinear FRF's peak (``optimize.metric = "peak_frf"``)
moves with the force level: the table of ``docs/frequency.md`` ("How the optimum moves
with the force").

For the paper's robot at the centre, the TMD mass fixed at 0.057 kg, (k_a, b_a) searched
in [5, 50] N/m x [0.02, 2] N s/m by ``optimize_tmd`` (popsize 6, 8 generations, 3 polish
rounds, seed 1, seeded with Den Hartog's tuning), the FRF over 1.5-4.5 Hz with 3
harmonics and step 0.1; prints one JSON line per level: the optimum, its peak (m) and
frequency (Hz), Den Hartog's peak and frequency, the evaluations and the time.

Usage: ``python3 examples/peak_frf_force_levels.py [F ...]`` (N; default 1e-4 0.05 0.5 1
2 4, about 30 s of CPU each).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from cdpr_tmd import Case
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.tunings import den_hartog_tuning
from cdpr_tmd.studies.frequency import FrequencyGrid, peak_frf
from cdpr_tmd.studies.optimize import Problem, optimize_tmd


def main(levels: list[float]) -> None:
    case = Case.paper()
    lp = linear_parameters(case)
    dh = den_hartog_tuning(lp.m_e, lp.k_e, 0.057)
    lo, hi = np.array([0.057, 5.0, 0.02]), np.array([0.057, 50.0, 2.0])
    seed = np.array([[0.057, dh.stiffness, dh.damping]])
    for level in levels:
        grid = FrequencyGrid((level,), 1.5, 4.5, harmonics=3, step=0.1)
        p = Problem(case, ((case.x, case.y),), "pose", "peak_frf", lo, hi, max_stroke=0.5,
                    frf_level=level, frf_grid=grid)  # fmt: skip
        t0, c0 = time.perf_counter(), time.process_time()
        r = optimize_tmd(p, popsize=6, generations=8, seed=1, polish_rounds=3, candidates=1,
                         seeds=seed)  # fmt: skip
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        pk, at = peak_frf(case.with_tmd(*r.tmd), level, grid)
        dh_pk, dh_at = peak_frf(case.with_tmd(*seed[0]), level, grid)
        print(json.dumps({"level": level, "k_a": r.tmd[1], "b_a": r.tmd[2], "peak": pk,
                          "peak_hz": at, "dh_peak": dh_pk, "dh_peak_hz": dh_at,
                          "n_eval": r.n_evaluations, "wall_s": wall, "cpu_s": cpu}),
              flush=True)  # fmt: skip


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or [1e-4, 0.05, 0.5, 1.0, 2.0, 4.0])
