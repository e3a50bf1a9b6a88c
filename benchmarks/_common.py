"""Shared pieces of the benchmarks: the two batches, a SciPy reference, machine info.

Not a benchmark itself; ``bench_engine.py``, ``bench_widths.py`` and
``bench_reproduce.py`` import it (the folder is put on ``sys.path`` by each script).
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import numpy as np

# The paper's stated sweep (Section IV): 34 masses x 36 stiffnesses at the centre.
SWEEP_MASSES = (0.05, 0.15, 0.003)  # kg: start, stop (inclusive), step
SWEEP_STIFFNESSES = (1.0, 15.0, 0.4)  # N/m
# --quick: the same ranges on a coarser grid (9 x 9 = 81 cases).
QUICK_MASSES = (0.05, 0.15, 0.0125)
QUICK_STIFFNESSES = (1.0, 15.0, 1.75)

# The varied batch: quadrant-IV poses, TMD values, a fraction without a TMD.
X_RANGE = (0.0, 0.4)  # m
Y_RANGE = (-0.4, 0.0)  # m
TMD_MASS_RANGE = (0.05, 0.15)  # kg
TMD_STIFFNESS_RANGE = (1.0, 25.0)  # N/m
DEFAULT_SEED = 20240601


def axis(start: float, stop: float, step: float) -> np.ndarray:
    """``np.arange(start, stop + 1e-9, step)``: the stop value included."""
    return np.arange(start, stop + 1e-9, step)


def sweep_cases(quick: bool = False):
    """The stated sweep at the centre (``Case.paper()``, default tolerances).

    Returns ``(cases, masses, stiffnesses)``; ``cases`` is mass-major.
    """
    from cdpr_tmd import Case

    masses = axis(*(QUICK_MASSES if quick else SWEEP_MASSES))
    stiff = axis(*(QUICK_STIFFNESSES if quick else SWEEP_STIFFNESSES))
    base = Case.paper()
    cases = [base.with_tmd(mass=float(m), stiffness=float(k)) for m in masses for k in stiff]
    return cases, masses, stiff


def varied_cases(n: int, seed: int = DEFAULT_SEED, no_tmd_fraction: float = 0.1):
    """``n`` seeded variants of ``Case.paper()``: a pose drawn uniformly in quadrant IV,
    TMD mass and stiffness drawn uniformly, a fraction ``no_tmd_fraction`` without TMD.

    A draw that ``Case`` refuses is drawn again (near the (0.4, -0.4) corner the paper's
    two-point stiffness law turns negative for cable 2).  Returns ``(cases, info)``.
    """
    from cdpr_tmd import Case, ConfigError

    rng = np.random.default_rng(seed)
    base = Case.paper()
    n_no = int(round(no_tmd_fraction * n))
    no_tmd = np.zeros(n, dtype=bool)
    no_tmd[rng.choice(n, size=n_no, replace=False)] = True
    cases = []
    redrawn = 0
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
                redrawn += 1
                continue
            break
        cases.append(c)
    return cases, {"n": n, "n_without_tmd": n_no, "poses_redrawn": redrawn, "seed": seed}


def cable_terms(batch) -> int | None:
    """Cable terms per simulation in a packed nonlinear batch (table row = 4 x terms)."""
    if batch.kind != "nonlinear":
        return None
    return int(batch.table.shape[1] // 4)


# ----------------------------------------------------------------------------- SciPy
def scipy_settling(sol, t_end: float, case, watched: int, dt: float):
    """Settling time of a SciPy dense solution.

    The dense output is sampled every ``dt`` seconds on ``[0, t_end]``; the peak sample is
    refined by a bounded search on the interpolant, the band is ``band x peak`` (relative
    mode) or the absolute band; :func:`cdpr_tmd.numerics.settling.settling_info` finds the
    last re-entry on the samples, and ``brentq`` refines it on the interpolant between the
    two samples around it.  Returns ``(settling_time, peak, settled)``.
    """
    from scipy.optimize import brentq, minimize_scalar

    from cdpr_tmd.numerics.settling import settling_info

    t = np.append(np.arange(0.0, t_end, dt), t_end)
    z = sol.sol(t)[watched]

    def zt(s):
        return float(sol.sol(s)[watched])

    a = np.abs(z)
    i = int(np.argmax(a))
    lo, hi = t[max(i - 1, 0)], t[min(i + 1, t.size - 1)]
    r = minimize_scalar(lambda s: -abs(zt(s)), bounds=(lo, hi), method="bounded",
                        options={"xatol": 1e-12})  # fmt: skip
    peak = max(float(a[i]), -float(r.fun))
    e = case.settling.band * peak if case.settling.mode == "relative" else case.settling.band
    info = settling_info(t, z, band=e, mode="absolute")
    if not info.settled:
        return float("nan"), peak, False
    outside = np.nonzero(a > e)[0]
    if outside.size == 0:
        return 0.0, peak, True
    j = int(outside[-1])
    ts = brentq(lambda s: abs(zt(s)) - e, t[j], t[j + 1], xtol=1e-13)
    return float(ts), peak, True


def run_scipy(cases, t_ends, *, dt: float = 1e-3):
    """SciPy ``solve_ivp`` RK45 on each case over ``[0, t_end]`` with the engine's rtol and
    (scaled) atol, on the model's NumPy right-hand side (``System.rhs_numpy``).

    Only ``solve_ivp`` is timed (``solve_s``); the settling post-processing is timed
    separately (``post_s``).  Impulse excitation only (the initial state is the packed
    ``y0``).  Returns one dict per case.
    """
    from scipy.integrate import solve_ivp

    from cdpr_tmd.model.systems import get_system
    from cdpr_tmd.numerics.packing import reference_velocity

    out = []
    for case, t_end in zip(cases, t_ends, strict=True):
        if case.excitation.kind != "impulse":
            raise SystemExit("the SciPy reference handles impulse excitation only")
        system = get_system(case.model)
        f = system.rhs_numpy(case)
        y0 = np.array(system.pack(case).y0, dtype=float)
        atol = case.solver.atol * reference_velocity(case)
        t0 = time.perf_counter()
        sol = solve_ivp(lambda t, y, f=f: f(t, y), (0.0, float(t_end)), y0, method="RK45",
                        rtol=case.solver.rtol, atol=atol, dense_output=True)  # fmt: skip
        solve_s = time.perf_counter() - t0
        if sol.status != 0:
            raise SystemExit(f"solve_ivp failed: {sol.message}")
        t1 = time.perf_counter()
        ts, peak, settled = scipy_settling(sol, float(t_end), case, system.watched, dt)
        out.append({
            "t_end": float(t_end), "solve_s": solve_s, "post_s": time.perf_counter() - t1,
            "settling_time": ts, "peak": peak, "settled": settled, "nfev": int(sol.nfev),
            "steps": int(sol.t.size - 1), "tmd": bool(case.tmd.enabled),
        })  # fmt: skip
    return out


# ----------------------------------------------------------------------------- machine
def cpu_flags() -> list[str]:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                have = set(line.split(":", 1)[1].split())
                return [f for f in ("avx", "avx2", "fma", "avx512f") if f in have]
    except OSError:
        pass
    return []


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; else :func:`platform.processor`)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def machine_info() -> dict:
    import numba

    from cdpr_tmd.numerics.codegen import target_cpu
    from cdpr_tmd.numerics.engine import DEFAULT_LANES

    target = target_cpu()
    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel kernel has run yet
        layer = "not initialised"
    return {
        "numba_threads": numba.get_num_threads(),
        "cpu_count": os.cpu_count(),
        "threading_layer": layer,
        "numba": numba.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "cpu_flags": cpu_flags(),
        "cpu_model": cpu_model(),
        "numba_cpu": target.name,
        "instruction_set": target.isa,
        "vector_doubles": target.doubles,
        "lanes": DEFAULT_LANES,
    }


def machine_line(info: dict) -> str:
    return (f"machine: {info['numba_threads']} numba threads on {info['cpu_count']} CPUs "
            f"(threading layer {info['threading_layer']}), numba {info['numba']}, "
            f"numpy {info['numpy']}, Python {info['python']}, "
            f"CPU flags {' '.join(info['cpu_flags']) or '-'}\n"
            f"CPU {info['cpu_model']}; numba compiles for {info['numba_cpu']} "
            f"({info['instruction_set']}, {info['vector_doubles']} doubles per vector); "
            f"{info['lanes']} lanes per thread")  # fmt: skip
