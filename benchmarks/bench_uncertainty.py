"""Benchmark: a Monte Carlo of the centre case (``docs/uncertainty.md``).

Usage::

    python benchmarks/bench_uncertainty.py [--samples N] [--repeat R] [--json]
    python benchmarks/bench_uncertainty.py --load [--samples N] [--t-max T] [--json]

The built-in case (the paper's TMD at the centre) under the built-in
``[uncertainty.distributions]`` (+-5 % on the TMD's mass, stiffness and damping, +-20 %
on the platform mass), N (default 10,000) scrambled Sobol' samples: the sampling and
inverse CDFs, the N cases (each a checked :class:`~cdpr_tmd.Case`), their one batch of
the engine, and the statistics (with intervals and convergence), timed apart and
together, R rounds (best kept) after a warm-up; also the CPU time of each part
(``time.process_time``, every thread), which a busy machine inflates less.  The goal of issue 19: under 3 s.

``--load``: the same Monte Carlo (N default 1000) under a 10 N rectangular push of 0.5 s
(``excitation.kind = "rectangular"``), where the study also computes every sample's
response metrics (``docs/uncertainty.md``, "Under a load"): the settling batch, then the
sampled batch (:func:`~cdpr_tmd.studies.uncertainty.sample_metrics`: one more run of
each sample without the early stop, sampled to ``solver.t_max``, ``--t-max`` T s;
default the configured 1000 s) and the metrics' statistics, timed apart.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=None, help="10,000 (1000 with --load)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    ap.add_argument("--load", action="store_true", help="under a rectangular push, with the "
                    "response metrics")  # fmt: skip
    ap.add_argument("--t-max", type=float, default=None, help="--load: solver.t_max, s")
    args = ap.parse_args(argv)
    if args.load:
        return load_benchmark(args)
    args.samples = 10_000 if args.samples is None else args.samples
    from _common import machine_info, machine_line

    from cdpr_tmd.catalog.uncertainty import draw
    from cdpr_tmd.config import case_from_config, load_config
    from cdpr_tmd.config.uncertainty import sampled_case
    from cdpr_tmd.numerics.engine import simulate_batch
    from cdpr_tmd.studies.uncertainty import convergence, settling_statistics

    cfg = load_config(overrides=[f"uncertainty.samples={args.samples}"], warn=None)
    case = case_from_config(cfg)
    spec = cfg["uncertainty"]["settling_spec"]
    t0 = time.perf_counter()
    dists, values, _ = draw(cfg, case)
    simulate_batch([sampled_case(case, dists, r) for r in values[:32]])  # warm-up
    warm = time.perf_counter() - t0
    best: dict[str, float] = {}
    cpu: dict[str, float] = {}
    for _ in range(args.repeat):
        times, cpus = {}, {}

        def clock(name, t, c, times=times, cpus=cpus):
            times[name] = time.perf_counter() - t
            cpus[name] = time.process_time() - c  # every thread's CPU time
            return time.perf_counter(), time.process_time()

        t, c = time.perf_counter(), time.process_time()
        dists, values, _ = draw(cfg, case)
        t, c = clock("sampling", t, c)
        cases = [sampled_case(case, dists, r) for r in values]
        t, c = clock("cases", t, c)
        res = simulate_batch(cases)
        t, c = clock("engine", t, c)
        s = settling_statistics(res.settling_time, spec)
        convergence(res.settling_time, spec)
        clock("statistics", t, c)
        times["total"], cpus["total"] = sum(times.values()), sum(cpus.values())
        best = {k: min(v, best.get(k, v)) for k, v in times.items()}
        cpu = {k: min(v, cpu.get(k, v)) for k, v in cpus.items()}
    out = {"samples": args.samples, "warm_up_s": warm, "best_s": best, "best_cpu_s": cpu,
           "simulations_per_s": args.samples / best["engine"], "mean": s["mean"],
           "p90": s["quantiles"]["p90"], "p_spec": s["p_spec"], "machine": machine_info()}  # fmt: skip
    if args.json:
        print(json.dumps(out))
    else:
        print(machine_line(out["machine"]))
        print(f"{args.samples} samples, best of {args.repeat} (warm-up {warm:.2f} s): " + ", ".join(
            f"{k} {v:.3f} s" for k, v in best.items()))  # fmt: skip
        print("CPU time (all threads; on a loaded machine the wall time is larger): " + ", ".join(
            f"{k} {v:.3f} s" for k, v in cpu.items()))  # fmt: skip
        print(
            f"engine {out['simulations_per_s']:.0f} simulations/s; mean {s['mean']:.4g} s, "
            f"p90 {s['quantiles']['p90']:.4g} s, P(T <= {spec:g} s) = {s['p_spec']:.4f}"
        )
    return 0 if best["total"] < 3.0 else 1


#: The load of ``--load``: a 10 N push of 0.5 s.
PUSH = ["excitation.kind=rectangular", "excitation.peak_force=10", "excitation.duration=0.5"]


def load_benchmark(args) -> int:
    """``--load``: one round (the cost is the engine's and NumPy's, not Python's)."""
    from _common import machine_info, machine_line

    from cdpr_tmd.catalog.uncertainty import draw
    from cdpr_tmd.config import case_from_config, load_config
    from cdpr_tmd.config.uncertainty import sampled_case
    from cdpr_tmd.numerics.engine import simulate_batch
    from cdpr_tmd.studies.uncertainty import metric_names, metric_statistics, sample_metrics

    n = 1000 if args.samples is None else args.samples
    sets = [*PUSH, f"uncertainty.samples={n}"]
    if args.t_max is not None:
        sets.append(f"solver.t_max={args.t_max:g}")
    cfg = load_config(overrides=sets, warn=None)
    case = case_from_config(cfg)
    names = metric_names(case)
    dists, values, _ = draw(cfg, case)
    warm = [sampled_case(case, dists, r) for r in values[:4]]  # warm-up (and compile)
    sample_metrics(warm, simulate_batch(warm), names)
    times: dict[str, float] = {}
    cpus: dict[str, float] = {}
    t, c = time.perf_counter(), time.process_time()

    def clock(name, t, c):
        times[name], cpus[name] = time.perf_counter() - t, time.process_time() - c
        return time.perf_counter(), time.process_time()

    dists, values, _ = draw(cfg, case)
    t, c = clock("sampling", t, c)
    cases = [sampled_case(case, dists, r) for r in values]
    t, c = clock("cases", t, c)
    res = simulate_batch(cases)
    t, c = clock("engine", t, c)
    m = sample_metrics(cases, res, names)
    t, c = clock("metrics", t, c)
    st = {k: metric_statistics(v) for k, v in m.items()}
    clock("statistics", t, c)
    times["total"], cpus["total"] = sum(times.values()), sum(cpus.values())
    out = {"samples": n, "load": PUSH, "t_max_s": case.solver.t_max, "best_s": times,
           "best_cpu_s": cpus, "metrics": {k: {"mean": v["mean"], "p90": v["quantiles"]["p90"]}
                                           for k, v in st.items()},
           "machine": machine_info()}  # fmt: skip
    if args.json:
        print(json.dumps(out))
    else:
        print(machine_line(out["machine"]))
        print(f"{n} samples under a 10 N push of 0.5 s, solver.t_max {case.solver.t_max:g} s: "
              + ", ".join(f"{k} {v:.3f} s" for k, v in times.items()))  # fmt: skip
        print("CPU time (all threads): " + ", ".join(f"{k} {v:.3f} s" for k, v in cpus.items()))
        for k, v in st.items():
            print(f"  {k}: mean {v['mean']:.4g}, p90 {v['quantiles']['p90']:.4g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
