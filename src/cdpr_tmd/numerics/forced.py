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
from cdpr_tmd.numerics.engine import (
    DEFAULT_LANES,
    SimulationResult,
    sample_batch,
    simulate,
    simulate_batch,
)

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
    if case.base.active:
        f = max(f, loads.highest_frequency(case.base))
    try:
        f = max(f, float(case.natural_frequency()) / (2.0 * math.pi))  # rad/s -> Hz
    except Exception:  # noqa: BLE001 - a model with no linearisation: the load's only
        pass
    if case.tmd.enabled and case.tmd.mass > 0.0:
        f = max(f, math.sqrt(case.tmd.stiffness / case.tmd.mass) / (2.0 * math.pi))
    return f


def drive_end(case: Case) -> float:
    """When the last of what drives the response ends (s): the load
    (:func:`cdpr_tmd.model.loads.load_end`) and the frame's motion (``[base]``); inf if
    one acts until ``solver.t_max``."""
    end = loads.load_end(case.excitation)
    if case.base.active:
        end = max(end, loads.load_end(case.base))
    return end


def _harmonic_drive(case: Case) -> float:
    """The frequency (Hz) of the harmonic load, else of the frame's harmonic motion; 0
    if neither is harmonic."""
    if case.excitation.kind == "harmonic":
        return case.excitation.frequency
    if case.base.kind == "harmonic":
        return case.base.frequency
    return 0.0


def metric_window(case: Case) -> tuple[float, float]:
    """The interval (s) of the root mean squares: from ``excitation.transient`` to the
    end of a load that stops (harmonic with a duration, sweep, random, record) or of the
    frame's motion (the later of the two), else to ``solver.t_max``."""
    ex = case.excitation
    end = drive_end(case)
    stop = case.solver.t_max
    if (ex.kind in LOAD_KINDS or case.base.active) and math.isfinite(end):
        stop = min(end, stop)
    return min(ex.transient, stop), stop


def _grid(a: float, b: float, f_hi: float, per_period: float) -> np.ndarray:
    """Times from ``a`` to ``b`` (s), ``per_period`` samples per period of ``f_hi`` (Hz),
    between :data:`MIN_SAMPLES` and :data:`MAX_SAMPLES`."""
    n = math.ceil((b - a) * f_hi * per_period)
    return np.linspace(a, b, int(min(MAX_SAMPLES, max(MIN_SAMPLES, n))))


#: Cases :func:`rms_z1_batch` samples per compiled call (bounds the sampled array).
RMS_CHUNK = 64


def rms_z1_batch(cases) -> np.ndarray:
    """The root mean square of z1 (m) of each case over its metric window
    (:func:`metric_window`; the cases must share it, as the designs of one optimisation
    do), shape (n,): the trapezoidal integral of z1^2 on one grid of at least
    :data:`SAMPLES_PER_PERIOD` samples per period of the cases' highest frequency,
    sampled by the engine (:func:`~cdpr_tmd.numerics.engine.sample_batch`, one compiled
    call per :data:`RMS_CHUNK` cases).  NaN where the response is not finite.  The
    ``rms`` metric of ``cdpr-tmd optimize`` (``docs/optimize.md``)."""
    cases = list(cases)
    if not cases:
        return np.zeros(0)
    windows = {metric_window(c) for c in cases}
    if len(windows) != 1:
        raise ValueError(f"rms_z1_batch: the cases have different metric windows {windows}")
    ((w0, w1),) = windows
    if not w1 > w0:
        return np.full(len(cases), np.nan)
    t = _grid(w0, w1, max(_watch_frequency(c) for c in cases), SAMPLES_PER_PERIOD)
    out = np.empty(len(cases))
    for i in range(0, len(cases), RMS_CHUNK):
        part = cases[i : i + RMS_CHUNK]
        iz = get_system(part[0].system_kind).states.index("z1")
        z1 = sample_batch(part, t)[:, :, iz]
        ms = np.trapezoid(z1 * z1, t, axis=1) / (t[-1] - t[0])
        out[i : i + len(part)] = np.where(np.all(np.isfinite(z1), axis=1), np.sqrt(ms), np.nan)
    return out


def grid_frequency(cases) -> float:
    """The highest frequency (Hz) any of ``cases`` must have resolved (the load's, the
    frame's, the platform's and the TMD's): the ``f_hi`` of :func:`sampled_metrics` for
    a set of cases run in chunks."""
    return max(_watch_frequency(c) for c in cases)


def _metric_grid(case: Case, f_hi: float) -> tuple[np.ndarray, tuple, tuple, list[str]]:
    """The sampling grid of :func:`response_metrics` for ``case`` at the highest
    frequency ``f_hi`` (Hz): the times (s, sorted, unique), the rms window (s), the
    steady window (from, to; s, NaN when there is none) and the notes on the steady
    amplitude."""
    ex = case.excitation
    end = drive_end(case)
    t_max = case.solver.t_max
    notes: list[str] = []
    nan = float("nan")
    w0, w1 = metric_window(case)
    parts = [_grid(w0, w1, f_hi, SAMPLES_PER_PERIOD), _grid(0.0, t_max, f_hi, SAMPLES_PER_PERIOD)]
    steady_from = steady_to = nan
    f_drive = _harmonic_drive(case)
    if f_drive > 0.0:
        steady_to = min(end, t_max)
        steady_from = steady_to - ex.measure_cycles / f_drive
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
        notes.append(
            f"steady_amplitude: only for a harmonic load or frame motion (kind {ex.kind!r})"
        )
    return np.unique(np.concatenate(parts)), (w0, w1), (steady_from, steady_to), notes


def _from_samples(cases, t: np.ndarray, y: np.ndarray, window: tuple, steady_win: tuple) -> tuple:
    """The sampled metrics of the responses ``y`` (m, len(t), n_states) of ``cases`` (m
    cases of one model) at the times ``t`` (s, sorted): the rms of z1 (m) and of the
    acceleration (m/s^2) over ``window``, the strokes (m, a list per case, one per TMD),
    the steady amplitude (m) over ``steady_win`` (each array (m,), NaN where not
    defined), and per case why its rms are NaN (``""``, ``"empty"``: no window, ``"not
    finite"``).  The windows are slices of ``t`` (views: no copy of the samples)."""
    m = len(cases)
    rms, rms_acc, steady = (np.full(m, np.nan) for _ in range(3))
    states = get_system(cases[0].system_kind).states
    iz, iv = states.index("z1"), states.index("v1")
    w0, w1 = window
    notes = ["empty"] * m
    if w1 > w0:
        a, b = np.searchsorted(t, w0, "left"), np.searchsorted(t, w1, "right")
        tw, yw = t[a:b], y[:, a:b]
        ok = np.all(np.isfinite(yw), axis=(1, 2))
        notes = ["" if k else "not finite" for k in ok]
        if ok.any():
            zw, acc = yw[ok, :, iz], np.gradient(yw[ok, :, iv], tw, axis=1)
            span = tw[-1] - tw[0]
            rms[ok] = np.sqrt(np.trapezoid(zw * zw, tw, axis=1) / span)
            rms_acc[ok] = np.sqrt(np.trapezoid(acc * acc, tw, axis=1) / span)
    strokes = [tmd_strokes(c, yi) if c.tmd.enabled else [] for c, yi in zip(cases, y, strict=True)]
    steady_from, steady_to = steady_win
    if steady_from == steady_from:
        a, b = np.searchsorted(t, steady_from, "left"), np.searchsorted(t, steady_to, "right")
        zs = y[:, a:b, iz]
        ok = np.all(np.isfinite(zs), axis=1)
        if ok.any():
            steady[ok] = 0.5 * (np.max(zs[ok], axis=1) - np.min(zs[ok], axis=1))
    return rms, rms_acc, strokes, steady, notes


def _residual(end: float, settled: bool, settling_time: float) -> float:
    """The residual settling time (s): ``max(0, settling_time - end)``; NaN when the
    load never ends or the response did not settle."""
    if math.isfinite(end) and settled:
        return max(0.0, settling_time - end)
    return float("nan")


def load_metrics(case: Case) -> tuple[str, ...]:
    """The metrics of :data:`METRICS` defined for ``case``'s load, in that order; empty
    for the paper's impulse with a fixed frame (the settling time says it all).
    ``stroke`` only with a TMD, ``steady_amplitude`` only for a harmonic load or frame
    motion, ``residual_settling_time`` only for a load that ends, the root mean squares
    only for a window that is not empty (:func:`metric_window`)."""
    if case.excitation.kind == "impulse" and not case.base.active:
        return ()
    w0, w1 = metric_window(case)
    defined = {
        "rms_z1": w1 > w0,
        "peak": True,
        "stroke": bool(case.tmd.enabled),
        "rms_acceleration": w1 > w0,
        "steady_amplitude": _harmonic_drive(case) > 0.0,
        "residual_settling_time": math.isfinite(drive_end(case)),
    }
    return tuple(m for m in METRICS if defined[m])


#: The columns of :func:`sampled_metrics` before the strokes.
SAMPLED_COLUMNS = ("rms_z1", "rms_acceleration", "steady_amplitude")
#: Sampled floats (cases x times x states) per compiled call of :func:`sampled_metrics`
#: (bounds its memory to 64 MB).
SAMPLED_FLOATS = 8_000_000


def _grid_key(case: Case) -> tuple:
    """What :func:`_metric_grid` depends on besides the frequency (cases with the same
    key share a grid), and the model."""
    ex = case.excitation
    return (case.system_kind, metric_window(case), case.solver.t_max, drive_end(case),
            _harmonic_drive(case), ex.measure_cycles, ex.transient)  # fmt: skip


def sampled_metrics(cases, f_hi: float | None = None, lanes: int = DEFAULT_LANES) -> np.ndarray:
    """The metrics of :func:`response_metrics` that come from the sampled response, for
    many cases, sampled by the engine in batches (one compiled call per chunk of at
    most :data:`SAMPLED_FLOATS` sampled floats; cases with the same windows share a grid).

    Parameters
    ----------
    cases : sequence of Case
        Each with the same number of TMDs k.
    f_hi : float, optional
        The highest frequency (Hz) the grid resolves, for every case (at least
        :data:`SAMPLES_PER_PERIOD` samples per period of it); default the largest of the
        cases' (:func:`response_metrics` takes each case's own: a case with that
        frequency gets its numbers bit for bit, the others a finer grid). Give it when
        the cases are chunks of a larger set, so that the grid does not depend on the
        chunking.
    lanes : int
        The engine's lanes (the results do not depend on it).

    Returns
    -------
    ndarray, shape (n, 3 + k)
        Columns :data:`SAMPLED_COLUMNS` (rms of z1, m; rms of the acceleration, m/s^2;
        steady amplitude, m) and each TMD's stroke (m); NaN where not defined.
    """
    cases = list(cases)
    if not cases:
        return np.zeros((0, len(SAMPLED_COLUMNS)))
    k = len(cases[0].tmds) if cases[0].tmd.enabled else 0
    if f_hi is None:
        f_hi = grid_frequency(cases)
    out = np.full((len(cases), len(SAMPLED_COLUMNS) + k), np.nan)
    groups: dict[tuple, list[int]] = {}
    for i, c in enumerate(cases):
        groups.setdefault(_grid_key(c), []).append(i)
    for idx in groups.values():
        t, window, steady_win, _ = _metric_grid(cases[idx[0]], float(f_hi))
        n_states = get_system(cases[idx[0]].system_kind).n_states
        size = max(1, min(RMS_CHUNK, SAMPLED_FLOATS // (t.size * n_states)))
        for j in range(0, len(idx), size):
            part = [cases[i] for i in idx[j : j + size]]
            rms, rms_acc, strokes, steady, _ = _from_samples(
                part, t, sample_batch(part, t, lanes), window, steady_win
            )
            if any(len(st) != k for st in strokes):
                raise ValueError(f"sampled_metrics: the cases do not all have {k} TMDs")
            rows = idx[j : j + size]
            out[rows, 0], out[rows, 1], out[rows, 2] = rms, rms_acc, steady
            out[rows, 3:] = np.array(strokes).reshape(len(part), k)
    return out


def response_metrics_batch(cases, result=None, *, f_hi: float | None = None,
                           sampled: np.ndarray | None = None) -> dict[str, np.ndarray]:  # fmt: skip
    """:func:`response_metrics` of many cases as arrays: the engine's batches, not one
    simulation per case.

    Parameters
    ----------
    cases : sequence of Case
        n cases, each with the same number of TMDs k.
    result : BatchResult, optional
        ``simulate_batch(cases)`` if already run (peaks, settling times, status).
    f_hi : float, optional
        The grid's frequency (Hz), as :func:`sampled_metrics`.
    sampled : ndarray, shape (n, 3 + k), optional
        ``sampled_metrics(cases, f_hi)`` if already computed (e.g. on a cluster).

    Returns
    -------
    dict
        ``rms_z1`` (m), ``peak`` (m), ``rms_acceleration`` (m/s^2), ``steady_amplitude``
        (m), ``residual_settling_time`` (s), each shape (n,), and ``stroke`` (m, shape
        (n, k)); NaN where not defined.  A case whose highest frequency is ``f_hi``
        gets :func:`response_metrics`' numbers bit for bit.
    """
    cases = list(cases)
    result = simulate_batch(cases) if result is None else result
    sampled = sampled_metrics(cases, f_hi) if sampled is None else np.asarray(sampled)
    settled, ts = result.settled, result.settling_time
    out = {name: sampled[:, j] for j, name in enumerate(SAMPLED_COLUMNS)}
    out["peak"] = result.peak
    out["stroke"] = sampled[:, len(SAMPLED_COLUMNS) :]
    out["residual_settling_time"] = np.array(
        [
            _residual(drive_end(c), bool(s), float(t))
            for c, s, t in zip(cases, settled, ts, strict=True)
        ]
    )
    return {m: out[m] for m in METRICS}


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
    result = simulate(case) if result is None else result
    end = drive_end(case)
    t, window, steady_win, notes = _metric_grid(case, _watch_frequency(case))
    y = simulate(case, t_eval=t).trajectory.y
    rms, rms_acc, strokes, steady, note = (
        v[0] for v in _from_samples([case], t, y[None], window, steady_win)
    )
    rms, rms_acc, steady = float(rms), float(rms_acc), float(steady)
    if note == "empty":
        notes.append("rms_z1, rms_acceleration: excitation.transient is past the window's end")
    elif note == "not finite":
        notes.append(f"rms_z1, rms_acceleration: the response is not finite ({result.message})")
    residual = _residual(end, bool(result.settled), float(result.settling_time))
    if not math.isfinite(end):
        notes.append(
            "settling_time and residual_settling_time: not defined, the harmonic load (or "
            "frame motion) acts until solver.t_max (set excitation.duration > 0, or "
            "base.duration, for one that stops)"
        )
    elif not result.settled:
        notes.append(f"residual_settling_time: not settled ({result.message})")
    w0, w1 = window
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
