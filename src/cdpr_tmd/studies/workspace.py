"""The workspace evaluation of Fig. 9: settling time with and without a TMD over poses."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import xarray as xr

from cdpr_tmd._util import finite_or_none
from cdpr_tmd.config.grids import grid_values
from cdpr_tmd.model.case import Case
from cdpr_tmd.numerics.engine import O_PEAK, O_SETTLING, O_STATUS
from cdpr_tmd.studies.runner import (
    DEFAULT_CHUNK_SIZE,
    IndexedCases,
    RunStats,
    case_key,
    run_cases,
    study_key,
)
from cdpr_tmd.studies.store import Schema, provenance
from cdpr_tmd.studies.sweep import STATUS_ATTRS, case_toml

_MAPS = (
    "settling_time_no_tmd", "settling_time_tmd", "reduction_percent",
    "status_no_tmd", "status_tmd", "peak_no_tmd", "peak_tmd",
)  # fmt: skip
#: What ``workspace.nc`` holds.
SCHEMA = Schema(
    variables={**dict.fromkeys(_MAPS, ("y", "x")), "x": ("x",), "y": ("y",)},
    attrs=("n_simulations", "tmd_mass", "tmd_stiffness", "tmd_damping", "mirror_symmetric"),
)


def workspace_key(case: Case, xs: np.ndarray, ys: np.ndarray, config_toml: str) -> str:
    return study_key("workspace", config_toml, case_key(case), xs, ys)


def workspace_cases(case: Case, xs: np.ndarray, ys: np.ndarray) -> IndexedCases:
    """The workspace's cases, lazily: for pose index ``p = iy * nx + ix`` (x = ``xs[ix]``,
    y = ``ys[iy]``, m), index ``p`` is ``case`` without TMD there and index ``n + p``
    (n = nx ny) with ``case.tmd``.  Creating it builds no case.
    """
    xs = np.asarray(xs, dtype=float)
    ys = np.asarray(ys, dtype=float)
    n = xs.size * ys.size
    no_tmd = case.without_tmd()

    def case_at(idx: int) -> Case:
        with_tmd, p = divmod(idx, n)
        iy, ix = divmod(p, xs.size)
        return (case if with_tmd else no_tmd).at_pose(xs[ix], ys[iy])

    return IndexedCases(2 * n, case_at)


def run_workspace(
    case: Case,
    xs: np.ndarray,
    ys: np.ndarray,
    *,
    config_toml: str = "",
    checkpoint_dir=None,
    progress: Callable[[int], None] | None = None,
    executor=None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    on_chunk_done: Callable[[int], None] | None = None,
) -> tuple[xr.Dataset, RunStats]:
    """Settling time without and with ``case.tmd`` at every pose of the grid.

    Parameters
    ----------
    case : Case
        Everything but the pose; ``case.tmd`` is the TMD evaluated (enabled).
    xs : ndarray, shape (nx,)
        Platform x, m.
    ys : ndarray, shape (ny,)
        Platform y, m.
    config_toml : str
        The resolved configuration, stored as provenance (the ``config_toml``
        attribute) and part of the study key.  Default (empty): the case's own
        configuration (:func:`~cdpr_tmd.studies.sweep.case_toml`).

    Returns
    -------
    ds : xarray.Dataset
        ``settling_time_no_tmd``, ``settling_time_tmd`` (y, x) in s,
        ``reduction_percent`` (y, x) = 100 (1 - tmd / no_tmd), statuses and peaks.
    stats : RunStats

    Raises
    ------
    ConfigError
        ``xs`` or ``ys`` empty, not 1-D or not finite (naming it).
    """
    xs = grid_values("xs", xs, "platform x, m")
    ys = grid_values("ys", ys, "platform y, m")
    if not case.tmd.enabled:
        case = case.with_tmd()
    config_toml = config_toml or case_toml(case)
    key = workspace_key(case, xs, ys, config_toml)
    raw, stats = run_cases(
        workspace_cases(case, xs, ys),
        key=key,
        checkpoint_dir=checkpoint_dir,
        chunk_size=chunk_size,
        progress=progress,
        executor=executor,
        on_chunk_done=on_chunk_done,
    )
    n = xs.size * ys.size
    shape = (ys.size, xs.size)
    no, tm = raw[:n], raw[n:]
    t_no = no[:, O_SETTLING].reshape(shape)
    t_tm = tm[:, O_SETTLING].reshape(shape)
    red = 100.0 * (1.0 - t_tm / t_no)
    dims = ("y", "x")
    ds = xr.Dataset(
        {
            "settling_time_no_tmd": (
                dims,
                t_no,
                {"units": "s", "long_name": "settling time without TMD"},
            ),
            "settling_time_tmd": (
                dims,
                t_tm,
                {"units": "s", "long_name": "settling time with TMD"},
            ),
            "reduction_percent": (
                dims,
                red,
                {"units": "%", "long_name": "reduction of the settling time by the TMD"},
            ),
            "status_no_tmd": (dims, no[:, O_STATUS].astype(np.int32).reshape(shape), STATUS_ATTRS),
            "status_tmd": (dims, tm[:, O_STATUS].astype(np.int32).reshape(shape), STATUS_ATTRS),
            "peak_no_tmd": (dims, no[:, O_PEAK].reshape(shape), {"units": "m"}),
            "peak_tmd": (dims, tm[:, O_PEAK].reshape(shape), {"units": "m"}),
        },
        coords={
            "x": ("x", xs, {"units": "m", "long_name": "platform x"}),
            "y": ("y", ys, {"units": "m", "long_name": "platform y"}),
        },
        attrs={
            **provenance("workspace", key, config_toml, stats.created),
            "n_simulations": 2 * xs.size * ys.size,
            "tmd_mass": case.tmd.mass,
            "tmd_stiffness": case.tmd.stiffness,
            "tmd_damping": case.tmd.damping,
            "mirror_symmetric": int(case.robot.mirror_symmetric(case.pretension)),
        },
    )
    return ds, stats


def mirror_quadrant(ds: xr.Dataset) -> xr.Dataset:
    """The full workspace from a quadrant-IV map (x >= 0, y <= 0) by symmetry.

    Valid for a robot symmetric under x -> -x and y -> -y, as the paper's (attribute
    ``mirror_symmetric``): the value at (+-x, +-y) equals the value at (x, y).
    Requires ``x[0] == 0`` and ``y[-1] == 0``.
    """
    if not ds.attrs.get("mirror_symmetric", 0):
        raise ValueError("mirror_quadrant needs a robot symmetric under x -> -x and y -> -y")
    x = ds.x.values
    y = ds.y.values
    if not (
        np.isclose(x[0], 0.0) and np.isclose(y[-1], 0.0) and np.all(x >= 0) and np.all(y <= 0)
    ):
        raise ValueError("mirror_quadrant needs a quadrant-IV grid with x[0] = 0 and y[-1] = 0")
    left = ds.isel(x=slice(None, 0, -1)).assign_coords(x=-x[:0:-1])
    full_x = xr.concat([left, ds], dim="x")
    top = full_x.isel(y=slice(-2, None, -1)).assign_coords(y=-y[-2::-1])
    return xr.concat([full_x, top], dim="y")


def farthest_corner(xs: np.ndarray, ys: np.ndarray, x: float, y: float) -> tuple[float, float]:
    """The corner of the grid ``xs`` x ``ys`` (m) farthest from the pose ``(x, y)``, m."""
    corners = [(float(a), float(b)) for a in (xs[0], xs[-1]) for b in (ys[0], ys[-1])]
    return max(corners, key=lambda c: (c[0] - x) ** 2 + (c[1] - y) ** 2)


def map_statistics(ts: np.ndarray, xs: np.ndarray, ys: np.ndarray, pose, corner) -> dict:
    """Statistics of a settling-time map ``ts`` (s, shape (len(ys), len(xs)), NaN where
    not settled), JSON-ready: ``worst`` (None if any pose did not settle) and
    ``worst_at`` (m), ``mean`` (over the settled poses; None if none), the values at the
    grid poses nearest ``pose`` and ``corner`` (``at_pose``, ``at_corner``; None where
    not settled) and ``not_settled`` (count)."""
    bad = int(np.count_nonzero(~np.isfinite(ts)))
    iy, ix = np.unravel_index(np.nanargmax(ts), ts.shape) if bad < ts.size else (0, 0)

    def at(p):
        return finite_or_none(
            ts[int(np.argmin(np.abs(ys - p[1]))), int(np.argmin(np.abs(xs - p[0])))]
        )

    return {
        "worst": None if bad else finite_or_none(ts[iy, ix]),
        "worst_at": [float(xs[ix]), float(ys[iy])],
        "mean": finite_or_none(np.nanmean(ts)) if bad < ts.size else None,
        "at_pose": at(pose),
        "at_corner": at(corner),
        "not_settled": bad,
    }


def workspace_summary(ds: xr.Dataset) -> dict:
    """Reduction statistics over the map, and whether it is homogeneous but for the corner.

    The *corner region* is the outer quarter of the quadrant along both axes
    (|x| >= 3/4 of the largest |x| and |y| >= 3/4 of the largest |y|), where the
    shortest cable is shortest.
    """
    red = ds["reduction_percent"].values
    ax = np.abs(ds.x.values)
    ay = np.abs(ds.y.values)
    corner = (ay[:, None] >= 0.75 * ay.max()) & (ax[None, :] >= 0.75 * ax.max())
    if ax.max() == 0 or ay.max() == 0:
        corner = np.zeros_like(red, dtype=bool)
    rest = ~corner
    finite = np.isfinite(red)

    def stat(f, mask):
        v = red[mask & finite]
        return float(f(v)) if v.size else None

    i = np.unravel_index(np.nanargmin(red), red.shape) if finite.any() else None
    centre = None
    cx = np.nonzero(np.isclose(ds.x.values, 0.0))[0]
    cy = np.nonzero(np.isclose(ds.y.values, 0.0))[0]
    if cx.size and cy.size:
        v = red[cy[0], cx[0]]
        centre = None if math.isnan(v) else float(v)
    return {
        "n_points": int(red.size),
        "n_not_settled_no_tmd": int(np.count_nonzero(ds["status_no_tmd"].values != 0)),
        "n_not_settled_tmd": int(np.count_nonzero(ds["status_tmd"].values != 0)),
        "reduction_centre_percent": centre,
        "reduction_min_percent": stat(np.min, np.ones_like(finite)),
        "reduction_max_percent": stat(np.max, np.ones_like(finite)),
        "reduction_mean_percent": stat(np.mean, np.ones_like(finite)),
        "reduction_min_at": None
        if i is None
        else [float(ds.x.values[i[1]]), float(ds.y.values[i[0]])],
        "reduction_mean_corner_percent": stat(np.mean, corner),
        "reduction_mean_rest_percent": stat(np.mean, rest),
        "reduction_std_rest_percent": stat(np.std, rest),
    }
