"""The frequency study (``cdpr-tmd frequency``, ``docs/frequency.md``): the platform's
frequency response under a harmonic force ``F cos(omega t)`` out of the plane, without
and with the TMD.

* The linear FRF of the linearised model (:func:`~cdpr_tmd.model.linear.linear_parameters`,
  or :func:`~cdpr_tmd.model.linear.linear_tmds` for several TMDs): the receptance
  ``|Z1 / F|`` (m/N) and the base-motion transmissibility ``|Z1 / Z_b|`` (the frame's
  anchors moving by ``z_b`` out of the plane; :func:`linear_frf`).
* The nonlinear FRF at each force level, for any model through its ``rhs_numpy``
  (:mod:`cdpr_tmd.numerics.harmonic_balance`): harmonic balance with ``H`` harmonics,
  pseudo-arclength continuation over frequency, Hill stability and the folds.

The harmonic balance runs here, in NumPy (it is no engine simulation: ``--scheduler``
does not distribute it); ``n_simulations`` counts its periodic solutions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr

from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.linear import linear_parameters, linear_tmds
from cdpr_tmd.numerics.harmonic_balance import PeriodicProblem, continue_frequency
from cdpr_tmd.studies.runner import case_key, study_key
from cdpr_tmd.studies.store import Schema, provenance

_CURVE = ("tmd", "level", "point")
#: What a frequency results file holds (checked on every open).
SCHEMA = Schema(
    {
        "tmd": ("tmd",),
        "level": ("level",),
        "frequency_hz": _CURVE,
        "amplitude": _CURVE,
        "stable": _CURVE,
        "n_points": ("tmd", "level"),
        "complete": ("tmd", "level"),
        "fold_frequency_hz": ("tmd", "level", "fold"),
        "fold_amplitude": ("tmd", "level", "fold"),
        "linear_frequency_hz": ("linear_frequency",),
        "receptance_no_tmd": ("linear_frequency",),
        "receptance_tmd": ("linear_frequency",),
        "transmissibility_no_tmd": ("linear_frequency",),
        "transmissibility_tmd": ("linear_frequency",),
    },
    (
        "pose_x",
        "pose_y",
        "model_kind",
        "harmonics",
        "step",
        "max_points",
        "frequency_start",
        "frequency_end",
        "n_simulations",
        "linear_peak_receptance_no_tmd",
        "linear_peak_receptance_tmd",
        "linear_peak_frequency_no_tmd",
        "linear_peak_frequency_tmd",
    ),  # fmt: skip
)

#: Units of the variables (``units`` attribute of each).
UNITS = {
    "level": "N",
    "frequency_hz": "Hz",
    "amplitude": "m",
    "fold_frequency_hz": "Hz",
    "fold_amplitude": "m",
    "linear_frequency_hz": "Hz",
    "receptance_no_tmd": "m/N",
    "receptance_tmd": "m/N",
    "transmissibility_no_tmd": "1",
    "transmissibility_tmd": "1",
    "stable": "1",
    "n_points": "1",
    "complete": "1",
}


@dataclass(frozen=True)
class FrequencyGrid:
    """The study's grid: force levels (N, increasing), frequency range (Hz), harmonics
    ``H``, continuation ``step`` (dimensionless), point budget per curve and points of
    the linear FRF."""

    levels: tuple[float, ...]
    frequency_start: float
    frequency_end: float
    harmonics: int = 5
    step: float = 0.05
    max_points: int = 1000
    linear_points: int = 400


def frequency_key(case: Case, grid: FrequencyGrid, config_toml: str) -> str:
    """The study key of a frequency study (hash of its inputs and the engine)."""
    return study_key("frequency", config_toml, case_key(case), repr(grid))


def _receptance_of(case: Case) -> Callable[[np.ndarray], np.ndarray]:
    """``omega (rad/s) -> |Z1/F| (m/N)`` and the linearised stiffness k_e (N/m)."""
    if case.extra_tmds:  # several TMDs: the state-space form of linear_tmds
        sys = linear_tmds(case)
        A = sys.state_matrix()
        b = np.zeros(A.shape[0])
        b[1] = 1.0 / sys.m_e
        eye = np.eye(A.shape[0])

        def rec(w):
            return np.array([abs(np.linalg.solve(1j * wi * eye - A, b)[0]) for wi in w])

        return rec, sys.k_e
    sys = linear_parameters(case)
    return sys.receptance, sys.k_e


def linear_frf(case: Case, frequency_hz: np.ndarray) -> dict[str, np.ndarray]:
    """The linearised platform's FRF without and with the TMD(s).

    The receptance is :meth:`~cdpr_tmd.model.linear.LinearTMDSystem.receptance`.  Base
    motion: the anchors move by ``z_b`` out of the plane, so the cables act on ``z1 -
    z_b``; their linearised stiffness is ``k_e`` and their linearised damping is zero
    (eq. 10 is quadratic in z), and the air damping acts on the absolute velocity:
    ``m_e z1'' + b_e z1' + k_e (z1 - z_b) + f_TMD = 0``, so ``Z1 / Z_b = k_e Z1 / F``.

    Parameters
    ----------
    case : Case
    frequency_hz : ndarray, shape (p,)
        Hz.

    Returns
    -------
    dict
        ``receptance_no_tmd``, ``receptance_tmd`` (m/N), ``transmissibility_no_tmd``,
        ``transmissibility_tmd`` (dimensionless), each shape (p,).
    """
    w = 2 * np.pi * np.asarray(frequency_hz, dtype=float)
    out = {}
    for name, c in (("no_tmd", case.without_tmd()), ("tmd", case)):
        rec, k_e = _receptance_of(c)
        r = np.asarray(rec(w), dtype=float)
        out[f"receptance_{name}"] = r
        out[f"transmissibility_{name}"] = k_e * r
    return out


def linear_peak(case: Case, frequency_start: float, frequency_end: float) -> tuple[float, float]:
    """The largest linearised receptance (m/N) over ``[frequency_start, frequency_end]``
    (Hz) and its frequency (Hz): on 2001 frequencies, then refined (bounded scalar search
    between the best one's neighbours)."""
    from scipy.optimize import minimize_scalar

    rec, _ = _receptance_of(case)
    f = np.linspace(frequency_start, frequency_end, 2001)
    r = np.asarray(rec(2 * np.pi * f), dtype=float)
    k = int(np.argmax(r))
    lo, hi = f[max(k - 1, 0)], f[min(k + 1, f.size - 1)]
    got = minimize_scalar(lambda x: -float(np.asarray(rec(np.array([2 * np.pi * x])))[0]),
                          bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})  # fmt: skip
    if -got.fun > r[k]:
        return float(-got.fun), float(got.x)
    return float(r[k]), float(f[k])


def watched_state(case: Case) -> int:
    """The index of z1 among the model's states."""
    return case.system.states.index("z1")


def nonlinear_curve(case: Case, level: float, grid: FrequencyGrid, *, stability: bool = True):
    """The nonlinear FRF of ``case`` at force amplitude ``level`` (N), by harmonic
    balance (:func:`~cdpr_tmd.numerics.harmonic_balance.continue_frequency`) on the
    model's ``rhs_numpy`` (``stability``: Hill's method at each point).

    Raises
    ------
    ConfigError
        Key ``frequency.frequency_start`` when no periodic solution is found there.
    """
    sysm = case.system
    prob = PeriodicProblem(sysm.rhs_numpy(case), sysm.n_states, level, grid.harmonics)
    try:
        return continue_frequency(prob, grid.frequency_start, grid.frequency_end,
                                  step=grid.step, max_points=grid.max_points,
                                  state=watched_state(case), stability=stability)  # fmt: skip
    except RuntimeError as e:
        raise ConfigError(
            "frequency.frequency_start",
            f"{e} (force level {level:g} N): start lower or away from a resonance, or lower "
            "frequency.force_levels",
        ) from None


def curve_peak(frequency_hz: np.ndarray, amplitude: np.ndarray) -> tuple[float, float]:
    """The largest amplitude of a continued curve and its frequency, refined between its
    points: the vertex of the parabola in frequency through the largest point and its
    two neighbours, where the frequency is monotone over them and the parabola opens
    downwards with its vertex between them (a smooth peak); otherwise (an end of the
    curve, a fold between the neighbours) the largest point as it is.

    Parameters
    ----------
    frequency_hz, amplitude : ndarray, shape (p,)
        The curve's points in order along it (Hz, and the amplitude's unit).

    Returns
    -------
    (float, float)
        The peak (the amplitude's unit) and its frequency (Hz).
    """
    f, a = np.asarray(frequency_hz, dtype=float), np.asarray(amplitude, dtype=float)
    k = int(np.argmax(a))
    if not 0 < k < a.size - 1:
        return float(a[k]), float(f[k])
    s, a3 = f[k - 1 : k + 2] - f[k], a[k - 1 : k + 2]
    if not (s[0] < 0.0 < s[2] or s[0] > 0.0 > s[2]):
        return float(a[k]), float(f[k])
    ca = np.polyfit(s, a3, 2)
    v = -ca[1] / (2.0 * ca[0]) if ca[0] < 0.0 else math.nan
    if not min(s[0], s[2]) <= v <= max(s[0], s[2]):
        return float(a[k]), float(f[k])
    return max(float(np.polyval(ca, v)), float(a[k])), float(f[k] + v)


def peak_frf(case: Case, level: float, grid: FrequencyGrid) -> tuple[float, float]:
    """The peak of the nonlinear FRF at force amplitude ``level`` (N): the largest |z1|
    over a period (m) on the continued curve over the grid's range, refined between the
    curve's points (:func:`curve_peak`), and its frequency (Hz) (at a fold the upper
    branch's top: H-infinity at an amplitude).  ``[optimize] metric = "peak_frf"``
    (:func:`peak_frf_batch`).

    Raises
    ------
    ConfigError
        Key ``frequency.frequency_start`` when no periodic solution is found there.
    """
    cur = nonlinear_curve(case, level, grid, stability=False)
    return curve_peak(cur.frequency_hz, cur.amplitude)


def peak_frf_batch(cases: Sequence[Case], level: float, grid: FrequencyGrid, *,
                   with_frequency: bool = False) -> np.ndarray:  # fmt: skip
    """:func:`peak_frf` of each case (m, shape (len(cases),); with ``with_frequency``,
    shape (len(cases), 2): the peak and its frequency, Hz): NaN where no periodic
    solution is found at the start frequency or the curve stops before
    ``grid.frequency_end`` (its peak then unknown).  Each curve is continued in turn
    (the continuation's steps are each curve's own); deterministic."""
    out = np.full((len(cases), 2), np.nan)
    for i, c in enumerate(cases):
        try:
            cur = nonlinear_curve(c, level, grid, stability=False)
        except ConfigError:
            continue
        if cur.complete:
            out[i] = curve_peak(cur.frequency_hz, cur.amplitude)
    return out if with_frequency else out[:, 0].copy()


def run_frequency_study(
    case: Case,
    grid: FrequencyGrid,
    *,
    config_toml: str = "",
    created: str = "",
    progress: Callable[[int], None] | None = None,
) -> xr.Dataset:
    """The frequency study's dataset (:data:`SCHEMA`): every curve NaN-padded to the
    longest one's ``point`` count, the folds to the most folds' (at least 1)."""
    cases = (case.without_tmd(), case)
    curves = []
    for c in cases:
        row = []
        for level in grid.levels:
            cur = nonlinear_curve(c, level, grid)
            row.append(cur)
            if progress is not None:
                progress(len(cur.frequency_hz))
        curves.append(row)
    P = max(len(cur.frequency_hz) for row in curves for cur in row)
    Fo = max(1, max(len(cur.folds) for row in curves for cur in row))
    shape = (len(cases), len(grid.levels))
    f = np.full((*shape, P), np.nan)
    a = np.full((*shape, P), np.nan)
    st = np.zeros((*shape, P), dtype=np.int8)
    ff = np.full((*shape, Fo), np.nan)
    fa = np.full((*shape, Fo), np.nan)
    n = np.zeros(shape, dtype=np.int64)
    complete = np.zeros(shape, dtype=np.int8)
    for i, row in enumerate(curves):
        for j, cur in enumerate(row):
            p = len(cur.frequency_hz)
            f[i, j, :p], a[i, j, :p], st[i, j, :p] = cur.frequency_hz, cur.amplitude, cur.stable
            n[i, j], complete[i, j] = p, cur.complete
            for q, fold in enumerate(cur.folds):
                ff[i, j, q], fa[i, j, q] = fold["frequency_hz"], fold["amplitude"]
    lf = np.linspace(grid.frequency_start, grid.frequency_end, grid.linear_points)
    lin = linear_frf(case, lf)
    ds = xr.Dataset(
        {
            "frequency_hz": (_CURVE, f),
            "amplitude": (_CURVE, a, {"long_name": "largest |z1| over a period"}),
            "stable": (
                _CURVE,
                st,
                {"long_name": "1: stable (Hill's method), 0: unstable or padding"},
            ),
            "n_points": (("tmd", "level"), n),
            "complete": (("tmd", "level"), complete),
            "fold_frequency_hz": (("tmd", "level", "fold"), ff),
            "fold_amplitude": (("tmd", "level", "fold"), fa),
            "linear_frequency_hz": (("linear_frequency",), lf),
            **{k: (("linear_frequency",), v) for k, v in lin.items()},
        },
        coords={
            "tmd": np.array([0, 1], dtype=np.int8),
            "level": np.asarray(grid.levels, dtype=float),
        },  # fmt: skip
    )
    for k, u in UNITS.items():
        ds[k].attrs["units"] = u
    ds.attrs.update(provenance("frequency", frequency_key(case, grid, config_toml), config_toml,
                               created))  # fmt: skip
    ds.attrs.update(
        pose_x=float(case.x),
        pose_y=float(case.y),
        model_kind=case.system_kind,
        harmonics=int(grid.harmonics),
        step=float(grid.step),
        max_points=int(grid.max_points),
        frequency_start=float(grid.frequency_start),
        frequency_end=float(grid.frequency_end),
        n_simulations=int(n.sum()),
    )
    for name, c in (("no_tmd", case.without_tmd()), ("tmd", case)):
        peak, at = linear_peak(c, grid.frequency_start, grid.frequency_end)
        ds.attrs[f"linear_peak_receptance_{name}"] = peak  # m/N
        ds.attrs[f"linear_peak_frequency_{name}"] = at  # Hz
    return ds


def curve_arrays(ds: xr.Dataset, i: int, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(frequency Hz, amplitude m, stable bool)`` of curve (tmd index ``i``, level index
    ``j``), without the padding."""
    p = int(ds["n_points"].values[i, j])
    return (ds["frequency_hz"].values[i, j, :p], ds["amplitude"].values[i, j, :p],
            ds["stable"].values[i, j, :p].astype(bool))  # fmt: skip


def segments(stable: np.ndarray) -> Sequence[tuple[int, int, bool]]:
    """Runs of equal stability ``(start, stop, stable)`` (stop inclusive of the next
    run's first point, so that the drawn curve is continuous)."""
    out, s = [], 0
    for k in range(1, len(stable) + 1):
        if k == len(stable) or stable[k] != stable[s]:
            out.append((s, min(k + 1, len(stable)), bool(stable[s])))
            s = k
    return out
