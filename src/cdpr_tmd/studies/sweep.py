"""The TMD sweep of Fig. 8: settling time over a grid of TMD mass and stiffness."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import xarray as xr

from cdpr_tmd.config.grids import grid_values
from cdpr_tmd.config.loader import config_from_case, config_to_toml
from cdpr_tmd.model.case import Case
from cdpr_tmd.numerics.engine import O_PEAK, O_SETTLING, O_STATUS, O_T_END, STATUS_ATTRS
from cdpr_tmd.studies.runner import (
    DEFAULT_CHUNK_SIZE,
    IndexedCases,
    RunStats,
    case_key,
    run_cases,
    study_key,
)
from cdpr_tmd.studies.store import Schema, provenance

__all__ = [
    "SCHEMA",
    "STATUS_ATTRS",
    "case_toml",
    "run_sweep",
    "sweep_cases",
    "sweep_key",
    "sweep_optimum",
]


#: What ``sweep.nc`` holds.
SCHEMA = Schema(
    variables={
        "settling_time": ("tmd_mass", "tmd_stiffness"),
        "status": ("tmd_mass", "tmd_stiffness"),
        "peak": ("tmd_mass", "tmd_stiffness"),
        "t_end": ("tmd_mass", "tmd_stiffness"),
        "settling_time_no_tmd": (),
        "status_no_tmd": (),
        "peak_no_tmd": (),
        "tmd_mass": ("tmd_mass",),
        "tmd_stiffness": ("tmd_stiffness",),
    },
    attrs=("n_simulations", "pose_x", "pose_y", "tmd_damping", "platform_mass"),
)


def case_toml(case: Case) -> str:
    """The configuration (TOML) of ``case``: what a results file made from the Python
    API, without a configuration file, records as its ``config_toml``."""
    return config_to_toml(config_from_case(case))


def sweep_key(case: Case, masses: np.ndarray, stiffnesses: np.ndarray, config_toml: str) -> str:
    return study_key("sweep", config_toml, case_key(case), masses, stiffnesses)


def sweep_cases(case: Case, masses: np.ndarray, stiffnesses: np.ndarray) -> IndexedCases:
    """The sweep's cases, lazily: index 0 is ``case`` without TMD, index
    ``1 + i * n_k + j`` is ``case`` with the TMD (``masses[i]`` kg, ``stiffnesses[j]``
    N/m).  Creating it builds no case; :func:`run_cases` builds them a chunk at a time.
    """
    masses = np.asarray(masses, dtype=float)
    stiffnesses = np.asarray(stiffnesses, dtype=float)
    n_k = stiffnesses.size

    def case_at(idx: int) -> Case:
        if idx == 0:
            return case.without_tmd()
        i, j = divmod(idx - 1, n_k)
        return case.with_tmd(mass=masses[i], stiffness=stiffnesses[j])

    return IndexedCases(1 + masses.size * n_k, case_at)


def run_sweep(
    case: Case,
    masses: np.ndarray,
    stiffnesses: np.ndarray,
    *,
    config_toml: str = "",
    checkpoint_dir=None,
    progress: Callable[[int], None] | None = None,
    executor=None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    on_chunk_done: Callable[[int], None] | None = None,
) -> tuple[xr.Dataset, RunStats]:
    """Settling time over the (m_a, k_a) grid at the case's pose, and without TMD.

    Parameters
    ----------
    case : Case
        Pose, cables, excitation, settling and solver settings; its TMD damping
        ``case.tmd.damping`` (b_a, N s/m) is used at every grid point.
    masses : ndarray, shape (n_m,)
        TMD masses m_a, kg.
    stiffnesses : ndarray, shape (n_k,)
        TMD stiffnesses k_a, N/m.
    config_toml : str
        The resolved configuration, stored as provenance (the ``config_toml``
        attribute) and part of the study key.  Default (empty): the case's own
        configuration, ``config_to_toml(config_from_case(case))``
        (:func:`~cdpr_tmd.config.loader.config_from_case`).

    Returns
    -------
    ds : xarray.Dataset
        ``settling_time`` (tmd_mass, tmd_stiffness) in s (NaN where not settled),
        ``status``, ``peak`` (m), ``t_end`` (s), and the scalars
        ``settling_time_no_tmd``, ``status_no_tmd``, ``peak_no_tmd``.
    stats : RunStats

    Raises
    ------
    ConfigError
        ``masses`` or ``stiffnesses`` empty, not 1-D or not finite (naming it).
    """
    masses = grid_values("masses", masses, "TMD masses, kg")
    stiffnesses = grid_values("stiffnesses", stiffnesses, "TMD stiffnesses, N/m")
    config_toml = config_toml or case_toml(case)
    key = sweep_key(case, masses, stiffnesses, config_toml)
    raw, stats = run_cases(
        sweep_cases(case, masses, stiffnesses),
        key=key,
        checkpoint_dir=checkpoint_dir,
        chunk_size=chunk_size,
        progress=progress,
        executor=executor,
        on_chunk_done=on_chunk_done,
    )
    shape = (masses.size, stiffnesses.size)
    grid = raw[1:]
    dims = ("tmd_mass", "tmd_stiffness")
    ds = xr.Dataset(
        {
            "settling_time": (
                dims,
                grid[:, O_SETTLING].reshape(shape),
                {"units": "s", "long_name": "settling time with TMD (NaN: not settled)"},
            ),
            "status": (dims, grid[:, O_STATUS].astype(np.int32).reshape(shape), STATUS_ATTRS),
            "peak": (
                dims,
                grid[:, O_PEAK].reshape(shape),
                {"units": "m", "long_name": "peak |z1|"},
            ),
            "t_end": (dims, grid[:, O_T_END].reshape(shape), {"units": "s"}),
            "settling_time_no_tmd": (
                (),
                raw[0, O_SETTLING],
                {"units": "s", "long_name": "settling time without TMD"},
            ),
            "status_no_tmd": ((), np.int32(raw[0, O_STATUS]), STATUS_ATTRS),
            "peak_no_tmd": ((), raw[0, O_PEAK], {"units": "m"}),
        },
        coords={
            "tmd_mass": ("tmd_mass", masses, {"units": "kg", "long_name": "TMD mass m_a"}),
            "tmd_stiffness": (
                "tmd_stiffness",
                stiffnesses,
                {"units": "N/m", "long_name": "TMD stiffness k_a"},
            ),
        },
        attrs={
            **provenance("sweep", key, config_toml, stats.created),
            "n_simulations": 1 + masses.size * stiffnesses.size,
            "pose_x": case.x,
            "pose_y": case.y,
            "tmd_damping": case.tmd.damping,
            "platform_mass": case.platform_mass,
        },
    )
    return ds, stats


def _axis_facts(values: np.ndarray) -> list:
    """``[min, max, size]`` of a grid axis (``[None, None, 0]`` when it is empty)."""
    if values.size == 0:
        return [None, None, 0]
    return [float(values.min()), float(values.max()), int(values.size)]


def sweep_optimum(
    ds: xr.Dataset, *, stiffness_max: float | None = None, mass_max: float | None = None
) -> dict:
    """The grid point of least settling time (optionally on a sub-grid).

    Returns a dict with ``optimum_mass`` (kg), ``optimum_stiffness`` (N/m),
    ``optimum_settling_time`` (s), ``no_tmd_settling_time`` (s),
    ``reduction_percent``, ``mass_ratio`` and grid facts.  Points that did not
    settle are never the optimum.  A sub-grid with no point (e.g. an extended sweep
    whose stiffnesses all exceed ``stiffness_max``) has no optimum: its values are
    ``None`` and its sizes 0.
    """
    sub = ds
    if stiffness_max is not None:
        sub = sub.sel(tmd_stiffness=sub.tmd_stiffness <= stiffness_max + 1e-9)
    if mass_max is not None:
        sub = sub.sel(tmd_mass=sub.tmd_mass <= mass_max + 1e-9)
    ts = sub["settling_time"].values
    t0 = float(ds["settling_time_no_tmd"].values)
    out = {
        "no_tmd_settling_time": None if math.isnan(t0) else t0,
        "grid_masses": _axis_facts(sub.tmd_mass.values),
        "grid_stiffnesses": _axis_facts(sub.tmd_stiffness.values),
        "n_not_settled": int(np.count_nonzero(np.isnan(ts))),
    }
    if ts.size == 0 or np.all(np.isnan(ts)):
        out.update(optimum_mass=None, optimum_stiffness=None, optimum_settling_time=None,
                   reduction_percent=None, mass_ratio=None)  # fmt: skip
        return out
    i, j = np.unravel_index(np.nanargmin(ts), ts.shape)
    m = float(sub.tmd_mass.values[i])
    k = float(sub.tmd_stiffness.values[j])
    t = float(ts[i, j])
    out.update(
        optimum_mass=m,
        optimum_stiffness=k,
        optimum_settling_time=t,
        reduction_percent=None if math.isnan(t0) else 100.0 * (1.0 - t / t0),
        mass_ratio=m / float(ds.attrs["platform_mass"]),
        on_grid_edge=bool(i in (0, ts.shape[0] - 1) or j in (0, ts.shape[1] - 1)),
    )
    return out
