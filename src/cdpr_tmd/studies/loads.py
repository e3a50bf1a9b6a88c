"""The loads study (``cdpr-tmd loads``, ``docs/loads.md``): TMD designs judged on the
loads a robot sees in operation, beside the paper's impulse.

For the configured case at its pose (the paper's robot at the centre by default), four
designs (:data:`DESIGNS`): no TMD (the baseline), the paper's TMD (its mass and stiffness,
the configured damping), our settling-time optimum (``optimize_tmd`` on the configured
excitation, the paper's impulse by default) and Den Hartog's tuning at the optimum's mass
(the linear H-infinity closed form, ``model/tunings.py``).  Each is measured on:

* the **residual settling time** after a rectangular load (``loads.rectangular_force`` N
  for ``loads.rectangular_duration`` s): the settling time from the load's end, s;
* the **rms of z1** under a band-limited random force (``loads.random_*``), over the
  record, m (:func:`~cdpr_tmd.numerics.forced.rms_z1_batch`);
* the **peak of the nonlinear FRF** at each of ``loads.frf_levels`` (N), over the
  ``[frequency]`` range (:func:`~cdpr_tmd.studies.frequency.peak_frf_batch`), m;
* the **base-motion transmissibility** peak ``max |Z1 / Z_b|`` of the linearised model
  over the same range (:func:`~cdpr_tmd.studies.frequency.linear_frf`), and its curve.

Every engine simulation goes through the study's backend (``--scheduler``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np
import xarray as xr

from cdpr_tmd.model.case import Case
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.params import Excitation
from cdpr_tmd.numerics.forced import rms_z1_batch
from cdpr_tmd.studies.frequency import FrequencyGrid, linear_frf, linear_peak, peak_frf_batch
from cdpr_tmd.studies.optimize import design_case
from cdpr_tmd.studies.runner import LOCAL, Backend, case_key, study_key
from cdpr_tmd.studies.store import Schema, provenance

#: The designs compared, in order.
DESIGNS = ("no_tmd", "paper_tmd", "settling_optimum", "den_hartog")
#: The load metrics, in order (the summary's and the table's).
METRICS = ("residual_settling_time", "rms_z1", "peak_frf", "transmissibility_peak")

#: What a loads results file holds (checked on every open).
SCHEMA = Schema(
    {
        "design_tmd": ("design", "parameter"),
        "settling_time_rectangular": ("design",),
        "residual_settling_time": ("design",),
        "rms_z1": ("design",),
        "peak_frf": ("design", "level"),
        "peak_frf_hz": ("design", "level"),
        "transmissibility_peak": ("design",),
        "transmissibility_peak_hz": ("design",),
        "transmissibility": ("design", "frequency"),
    },
    (
        "pose_x",
        "pose_y",
        "rectangular_force",
        "rectangular_duration",
        "random_rms",
        "random_frequency_low",
        "random_frequency_high",
        "random_duration",
        "random_seed",
        "frequency_start",
        "frequency_end",
        "harmonics",
        "optimum_objective",
        "n_simulations",
    ),
)


@dataclass(frozen=True)
class LoadsGrid:
    """The study's loads (SI units).

    Attributes
    ----------
    rectangular_force, rectangular_duration : float
        The rectangular push: N, s.
    random_rms, random_frequency_low, random_frequency_high, random_duration : float
        The band-limited random force: rms N, band Hz, record length s.
    random_seed : int
        The random record's seed.
    frf : FrequencyGrid
        The FRF: its ``levels`` (N) are the force levels of the peaks; its range (Hz),
        harmonics, step and point budget also set the transmissibility's range.
    """

    rectangular_force: float = 10.0
    rectangular_duration: float = 0.5
    random_rms: float = 1.0
    random_frequency_low: float = 0.5
    random_frequency_high: float = 8.0
    random_duration: float = 10.0
    random_seed: int = 1
    frf: FrequencyGrid = FrequencyGrid((0.02, 0.1), 1.5, 4.5)

    def rectangular(self) -> Excitation:
        """The rectangular load as an excitation."""
        return Excitation("rectangular", impulse=0.0, peak_force=self.rectangular_force,
                          duration=self.rectangular_duration)  # fmt: skip

    def random(self) -> Excitation:
        """The random force as an excitation (its rms window: the whole record)."""
        return Excitation("random", impulse=0.0, rms=self.random_rms,
                          frequency_low=self.random_frequency_low,
                          frequency_high=self.random_frequency_high,
                          duration=self.random_duration, seed=self.random_seed)  # fmt: skip


def loads_key(case: Case, optimum: tuple[float, ...] | None, grid: LoadsGrid, toml: str) -> str:
    """The study key of a loads study (its inputs, the engine; ``optimum`` given, or
    None when the study searches it from the configuration ``toml``)."""
    return study_key("loads", toml, case_key(case), repr(grid), repr(optimum))


def designs_of(case: Case, optimum: np.ndarray) -> dict[str, np.ndarray]:
    """The compared designs by :data:`DESIGNS` name: ``(m_a kg, k_a N/m, b_a N s/m)``
    each (NaN for no TMD): the paper's TMD (its mass and stiffness, ``case``'s damping),
    ``optimum`` and Den Hartog's tuning at the optimum's mass (at ``case``'s linearised
    pose)."""
    from cdpr_tmd.model.tunings import den_hartog_tuning
    from cdpr_tmd.reference import PAPER_OPT_MASS, PAPER_OPT_STIFFNESS

    optimum = np.asarray(optimum, dtype=float)
    lp = linear_parameters(case)
    dh = den_hartog_tuning(lp.m_e, lp.k_e, float(optimum[0]))
    return {
        "no_tmd": np.full(3, np.nan),
        "paper_tmd": np.array([PAPER_OPT_MASS, PAPER_OPT_STIFFNESS, case.tmd.damping]),
        "settling_optimum": optimum,
        "den_hartog": np.array([optimum[0], dh.stiffness, dh.damping]),
    }


def _case(case: Case, design: np.ndarray) -> Case:
    return case.without_tmd() if not np.isfinite(design[0]) else design_case(case, design)


def run_loads_study(
    case: Case,
    grid: LoadsGrid,
    optimum: np.ndarray,
    *,
    optimum_objective: float = float("nan"),
    n_search: int = 0,
    key: str = "",
    config_toml: str = "",
    created: str = "",
    progress: Callable[[int], None] | None = None,
    backend: Backend = LOCAL,
) -> xr.Dataset:
    """The loads study's dataset (:data:`SCHEMA`) for the designs of :func:`designs_of`.

    Parameters
    ----------
    case : Case
        The configured case (one mechanical TMD; its pose is the study's).
    grid : LoadsGrid
    optimum : ndarray, shape (3,)
        The settling-time optimum (m_a kg, k_a N/m, b_a N s/m).
    optimum_objective : float
        Its settling time under the configured excitation, s (an attribute).
    n_search : int
        Simulations its search took (counted in ``n_simulations``).
    key : str
        The study key (:func:`loads_key`).
    progress : callable, optional
        ``progress(n)`` after each batch of ``n`` simulations (or curves).
    backend : Backend
        Where the simulations (and the FRF curves) run.
    """
    designs = designs_of(case, optimum)
    tmd = np.array([designs[n] for n in DESIGNS])
    rect = case.replace(excitation=grid.rectangular())
    rand = case.replace(excitation=grid.random())
    res = backend([_case(rect, t) for t in tmd])
    ts = res.settling_time
    residual = np.maximum(ts - grid.rectangular_duration, 0.0)  # NaN stays NaN
    rms = backend.map(rms_z1_batch, [_case(rand, t) for t in tmd])
    if progress is not None:
        progress(2 * len(tmd))
    levels = grid.frf.levels
    peak = np.full((len(tmd), len(levels)), np.nan)
    peak_hz = np.full_like(peak, np.nan)
    cases = [_case(case, t) for t in tmd]
    for j, level in enumerate(levels):
        fn = partial(peak_frf_batch, level=level, grid=grid.frf, with_frequency=True)
        got = backend.map(fn, cases).reshape(len(tmd), 2)
        peak[:, j], peak_hz[:, j] = got[:, 0], got[:, 1]
        if progress is not None:
            progress(len(tmd))
    f = np.linspace(grid.frf.frequency_start, grid.frf.frequency_end, grid.frf.linear_points)
    k_e = linear_parameters(case).k_e
    trans = np.empty((len(tmd), f.size))
    tpeak = np.empty(len(tmd))
    tpeak_hz = np.empty(len(tmd))
    for i, c in enumerate(cases):
        trans[i] = linear_frf(c, f)["transmissibility_tmd"]
        r, at = linear_peak(c, grid.frf.frequency_start, grid.frf.frequency_end)
        tpeak[i], tpeak_hz[i] = k_e * r, at
    ds = xr.Dataset(
        {
            "design_tmd": (("design", "parameter"), tmd,
                           {"units": "kg, N/m, N s/m", "long_name": "NaN: no TMD"}),
            "settling_time_rectangular": ("design", ts, {"units": "s", "long_name":
                                          "settling time under the rectangular load (NaN: not settled)"}),
            "residual_settling_time": ("design", residual, {"units": "s", "long_name":
                                       "settling time after the rectangular load ends"}),
            "rms_z1": ("design", rms, {"units": "m", "long_name": "rms of z1 under the random force"}),
            "peak_frf": (("design", "level"), peak, {"units": "m", "long_name":
                         "largest |z1| over a period on the nonlinear FRF (NaN: the curve failed)"}),
            "peak_frf_hz": (("design", "level"), peak_hz, {"units": "Hz"}),
            "transmissibility_peak": ("design", tpeak, {"units": "1", "long_name":
                                      "largest linearised |Z1 / Z_b| over the range"}),
            "transmissibility_peak_hz": ("design", tpeak_hz, {"units": "Hz"}),
            "transmissibility": (("design", "frequency"), trans, {"units": "1"}),
        },
        coords={
            "design": list(DESIGNS),
            "parameter": ["mass", "stiffness", "damping"],
            "level": ("level", np.asarray(levels, dtype=float), {"units": "N"}),
            "frequency": ("frequency", f, {"units": "Hz"}),
        },
    )  # fmt: skip
    ds.attrs.update(provenance("loads", key, config_toml, created))
    ds.attrs.update(
        pose_x=float(case.x),
        pose_y=float(case.y),
        **{k: v for k, v in dataclasses.asdict(grid).items() if k != "frf"},
        frequency_start=float(grid.frf.frequency_start),
        frequency_end=float(grid.frf.frequency_end),
        harmonics=int(grid.frf.harmonics),
        optimum_objective=float(optimum_objective),
        n_simulations=int(n_search + 2 * len(tmd) + len(levels) * len(tmd)),
    )
    return ds


__all__ = ["DESIGNS", "METRICS", "SCHEMA", "LoadsGrid", "designs_of", "loads_key",
           "run_loads_study"]  # fmt: skip
