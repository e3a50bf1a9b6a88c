"""Response metrics of a forced response (``docs/loads.md``): what ``simulate --json``
reports beside the settling time, and what a study can ask of any case.

The compiled engine runs the case twice at most: once as every simulation runs (its
settling time, status and exact peak |z1| on the dense output), and once without the
early stop to sample its dense output on a fixed grid, from which the root mean
squares, the stroke and the steady amplitude come.  Every metric is NaN where it is
not defined (and :data:`METRIC_NOTES` says why in ``metrics["notes"]``).
"""

from __future__ import annotations

import math

import numpy as np

from cdpr_tmd.model import loads
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.params import LOAD_KINDS
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.model.validity import tmd_strokes
from cdpr_tmd.numerics.engine import SimulationResult, simulate

#: Samples per period of the highest frequency of the load (and of the platform's
#: highest natural frequency) on the grid of the root mean squares.
SAMPLES_PER_PERIOD = 100
#: Samples per period over the last ``excitation.measure_cycles`` periods of a harmonic
#: load, from which ``steady_amplitude`` is measured (a sampled maximum of a sine is
#: within ``1 - cos(pi / 200)`` = 1.2e-4 of the true one).
STEADY_SAMPLES_PER_PERIOD = 200
#: Fewest and most samples of the root-mean-square grid.
MIN_SAMPLES, MAX_SAMPLES = 4001, 2_000_001

#: The metrics, their units and what they are.
METRICS = {
    "rms_z1": ("m", "root mean square of z1 after excitation.transient"),
    "peak": ("m", "largest |z1| over the whole response (on the dense output)"),
    "stroke": ("m", "largest |z_TMD - z1| of each TMD (a list, one per TMD)"),
    "rms_acceleration": ("m/s^2", "root mean square of dv1/dt after excitation.transient"),
    "steady_amplitude": (
        "m",
        "harmonic: (max z1 - min z1) / 2 over the last "
        "excitation.measure_cycles periods of the load",
    ),  # fmt: skip
    "residual_settling_time": (
        "s",
        "settling time measured from the end of the load "
        "(0 if inside the band for good when it ends)",
    ),  # fmt: skip
}


def _watch_frequency(case: Case) -> float:
    """The highest frequency (Hz) the sampling must resolve: the load's and the
    platform's linearised natural frequency (its TMD's too)."""
    f = loads.highest_frequency(case.excitation)
    try:
        f = max(f, float(case.natural_frequency()) / (2.0 * math.pi))  # rad/s -> Hz
    except Exception:  # noqa: BLE001 - a model with no linearisation: the load's only
        pass
    if case.tmd.enabled and case.tmd.mass > 0.0:
        f = max(f, math.sqrt(case.tmd.stiffness / case.tmd.mass) / (2.0 * math.pi))
    return f


def metric_window(case: Case) -> tuple[float, float]:
    """The interval (s) of the root mean squares: from ``excitation.transient`` to the
    end of a load that stops (harmonic with a duration, sweep, random, record), else to
    ``solver.t_max``."""
    ex = case.excitation
    end = loads.load_end(ex)
    stop = case.solver.t_max
    if ex.kind in LOAD_KINDS and math.isfinite(end):
        stop = min(end, stop)
    return min(ex.transient, stop), stop


def response_metrics(case: Case, result: SimulationResult | None = None) -> dict:
    """The forced-response metrics of ``case`` (:data:`METRICS`; SI units).

    One run of the engine without the early stop samples the dense output on the union
    of three grids: the metric window's (:func:`metric_window`, at least
    :data:`SAMPLES_PER_PERIOD` samples per period of the load's and the platform's
    highest frequency), the whole run's (the stroke) and the last
    ``excitation.measure_cycles`` periods of a harmonic load
    (:data:`STEADY_SAMPLES_PER_PERIOD`).  The accelerations are the sampled velocity's
    central differences (``numpy.gradient``: second order).

    Parameters
    ----------
    case : Case
    result : SimulationResult, optional
        ``simulate(case)`` if already run (its peak, settling time and status).

    Returns
    -------
    dict
        ``rms_z1``, ``peak``, ``stroke`` (list, one per TMD), ``rms_acceleration``,
        ``steady_amplitude``, ``residual_settling_time`` (floats, NaN where not
        defined), ``window`` ([start, stop] s of the rms), ``load_end`` (s; inf for a
        load that acts until ``solver.t_max``) and ``notes`` (why a metric is NaN, and
        what the settling time means then).
    """
    ex = case.excitation
    result = simulate(case) if result is None else result
    end = loads.load_end(ex)
    t_max = case.solver.t_max
    notes: list[str] = []
    nan = float("nan")
    w0, w1 = metric_window(case)
    f_hi = _watch_frequency(case)

    def grid(a: float, b: float, per_period: float) -> np.ndarray:
        n = math.ceil((b - a) * f_hi * per_period)
        return np.linspace(a, b, int(min(MAX_SAMPLES, max(MIN_SAMPLES, n))))

    parts = [grid(w0, w1, SAMPLES_PER_PERIOD), grid(0.0, t_max, SAMPLES_PER_PERIOD)]
    steady_from = steady_to = nan
    if ex.kind == "harmonic":
        steady_to = min(end, t_max)
        steady_from = steady_to - ex.measure_cycles / ex.frequency
        if steady_from < ex.transient:
            notes.append(
                f"steady_amplitude: the last {ex.measure_cycles} periods of the load start "
                f"at {steady_from:g} s, before excitation.transient = {ex.transient:g} s "
                "(lengthen the load or solver.t_max, or shorten the transient)"
            )
            steady_from = nan
        else:
            n = ex.measure_cycles * STEADY_SAMPLES_PER_PERIOD + 1
            parts.append(np.linspace(steady_from, steady_to, min(n, MAX_SAMPLES)))
    else:
        notes.append(f"steady_amplitude: only for a harmonic load (kind {ex.kind!r})")
    t = np.unique(np.concatenate(parts))
    y = simulate(case, t_eval=t).trajectory.y
    states = get_system(case.system_kind).states
    iz, iv = states.index("z1"), states.index("v1")
    z1 = y[:, iz]
    rms = rms_acc = nan
    win = (t >= w0) & (t <= w1)
    if w1 <= w0:
        notes.append("rms_z1, rms_acceleration: excitation.transient is past the window's end")
    elif np.all(np.isfinite(y[win])):
        tw, zw = t[win], z1[win]
        acc = np.gradient(y[win, iv], tw)
        rms = math.sqrt(float(np.trapezoid(zw * zw, tw)) / (tw[-1] - tw[0]))
        rms_acc = math.sqrt(float(np.trapezoid(acc * acc, tw)) / (tw[-1] - tw[0]))
    else:
        notes.append(f"rms_z1, rms_acceleration: the response is not finite ({result.message})")
    strokes = tmd_strokes(case, y) if case.tmd.enabled else []  # the one definition
    steady = nan
    if steady_from == steady_from:
        zs = z1[(t >= steady_from) & (t <= steady_to)]
        if np.all(np.isfinite(zs)):
            steady = 0.5 * float(np.max(zs) - np.min(zs))
    residual = nan
    if not math.isfinite(end):
        notes.append(
            "settling_time and residual_settling_time: not defined, the harmonic load acts "
            "until solver.t_max (set excitation.duration > 0 for a load that stops)"
        )
    elif result.settled:
        residual = max(0.0, result.settling_time - end)
    else:
        notes.append(f"residual_settling_time: not settled ({result.message})")
    return {
        "rms_z1": rms,
        "peak": float(result.peak),
        "stroke": strokes,
        "rms_acceleration": rms_acc,
        "steady_amplitude": steady,
        "residual_settling_time": residual,
        "window": [w0, w1],
        "load_end": end,
        "notes": notes,
    }
