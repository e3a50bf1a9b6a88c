"""One TMD against two of the same total mass, over the workspace (``cdpr-tmd tmds``;
``docs/several_tmds.md``).

Four designs, each of total TMD mass ``M``:

``one_den_hartog``
    One TMD of mass M, Den Hartog's tuning at the configured pose (linearised).
``two_den_hartog``
    Two TMDs of mass M / 2, one Den Hartog-tuned at the configured pose, the other at
    the workspace corner farthest from it (each tuned as if it were alone): two TMDs
    tuned to different parts of the workspace.
``one_robust``
    One TMD of mass M whose stiffness and damping minimise the worst settling time
    over the ``[optimize]`` pose grid (:func:`~cdpr_tmd.studies.optimize.optimize_tmd`),
    with ``one_den_hartog`` as a candidate (so never worse than it over that grid, even
    when the ``[optimize]`` box, which does not scale with M, misses it).
``two_robust``
    Two TMDs of mass M / 2 each, their four stiffnesses and dampings found the same way
    with the same budget per free value (``two_den_hartog`` a candidate).

Each design, and no TMD, is then simulated at every pose of the ``[workspace]`` grid.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import xarray as xr

from cdpr_tmd._util import finite_or_none
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.linear import den_hartog, linear_parameters
from cdpr_tmd.studies.optimize import Problem, optimize_tmd, workspace_times
from cdpr_tmd.studies.runner import LOCAL, Backend, case_key, study_key
from cdpr_tmd.studies.store import Schema, provenance
from cdpr_tmd.studies.workspace import farthest_corner, map_statistics

#: What a tmds results file holds (checked on every open).
SCHEMA = Schema(
    {
        "design_tmd": ("design", "parameter"),
        "design_objective": ("design",),
        "settling_time": ("design", "y", "x"),
        "certified_time": ("design", "y", "x"),
        "settling_time_no_tmd": ("y", "x"),
        "reduction_percent": ("design", "y", "x"),
    },
    ("total_mass", "pose_x", "pose_y", "corner_x", "corner_y", "metric", "n_simulations"),
)  # fmt: skip

DESIGNS = ("one_den_hartog", "two_den_hartog", "one_robust", "two_robust")
#: The values of a design: (m_a kg, k_a N/m, b_a N s/m) of TMD 1, then of TMD 2 (NaN
#: for a design of one TMD).
PARAMETERS = tuple(f"{p}_{j}" for j in (1, 2) for p in ("mass", "stiffness", "damping"))


def den_hartog_at(case: Case, mass: float) -> np.ndarray:
    """Den Hartog's (m_a, k_a, b_a) for a TMD of ``mass`` (kg) at ``case``'s pose."""
    lp = linear_parameters(case.without_tmd())
    t = den_hartog(lp.m_e, lp.k_e, mass)
    return np.array([mass, t.stiffness, t.damping])


def several_tmds_key(case: Case, total_mass: float, xs, ys, settings: dict, toml: str) -> str:
    """The study key: the configuration, the case, the mass, the grid and the search
    settings (the keyword arguments of :func:`run_several_tmds_study`)."""
    return study_key("tmds", toml, case_key(case), float(total_mass), np.asarray(xs),
                     np.asarray(ys), repr(sorted(settings.items())))  # fmt: skip


def run_several_tmds_study(
    case: Case,
    total_mass: float,
    xs: np.ndarray,
    ys: np.ndarray,
    *,
    poses: tuple[tuple[float, float], ...],
    stiffness: tuple[float, float],
    damping: tuple[float, float],
    max_stroke: float,
    metric: str = "settling",
    budget: dict | None = None,
    frf: dict | None = None,
    key: str = "",
    config_toml: str = "",
    created: str = "",
    progress: Callable[[int], None] | None = None,
    backend: Backend = LOCAL,
) -> xr.Dataset:
    """The study (``"tmds"``): the four designs of the module docstring and
    their settling times over the workspace grid ``xs`` x ``ys`` (m).

    Parameters
    ----------
    case : Case
        The configured case (its pose: the first Den Hartog tuning's).
    total_mass : float
        M, kg.
    xs, ys : ndarray
        The workspace grid, m.
    poses : tuple of (x, y)
        The robust designs' pose grid, m.
    stiffness, damping : (lo, hi)
        The robust searches' intervals for each TMD, N/m and N s/m.
    max_stroke : float
        Largest TMD stroke, m.
    metric : str
        ``"settling"`` or ``"certified"`` (the robust searches').
    budget : dict, optional
        Keyword arguments of :func:`~cdpr_tmd.studies.optimize.optimize_tmd`
        (``popsize``, ``generations``, ``seed``, ``polish_points``, ...).
    frf : dict, optional
        ``metric = "peak_frf"``: the problem's ``frf_level`` (N) and ``frf_grid``.
    key : str
        The study key (:func:`several_tmds_key`) written into the dataset.
    progress : callable, optional
        ``progress(n)`` after each batch of ``n`` simulations.
    backend : Backend
        Where the simulations run (:class:`~cdpr_tmd.studies.runner.Backend`).
    """
    budget = dict(budget or {})
    corner = farthest_corner(xs, ys, case.x, case.y)
    half = 0.5 * total_mass
    nan3 = np.full(3, np.nan)
    designs = {
        "one_den_hartog": np.concatenate([den_hartog_at(case, total_mass), nan3]),
        "two_den_hartog": np.concatenate(
            [den_hartog_at(case, half), den_hartog_at(case.at_pose(*corner), half)]
        ),
    }
    n_sim = 0
    objective = {}
    for name, n, m, dh in (("one_robust", 1, total_mass, designs["one_den_hartog"][:3]),
                           ("two_robust", 2, half, designs["two_den_hartog"])):  # fmt: skip
        lo = np.array([m, stiffness[0], damping[0]])
        hi = np.array([m, stiffness[1], damping[1]])
        problem = Problem(
            case, poses, "worst", metric, lo, hi, max_stroke, n_tmds=n, **(frf or {})
        )
        # The Den Hartog design of as many TMDs competes: never worse than it.
        r = optimize_tmd(problem, progress=progress, seeds=dh[None, :], backend=backend,
                         **budget)  # fmt: skip
        n_sim += r.n_simulations
        designs[name] = r.tmd if n == 2 else np.concatenate([r.tmd, nan3])
        objective[name] = r.objective
    table = np.array([designs[d] for d in DESIGNS])
    ws_t, ws_c = workspace_times(case, table, xs, ys, progress, backend=backend)
    none = backend([case.without_tmd().at_pose(float(x), float(y)) for y in ys for x in xs])
    if progress is not None:
        progress(xs.size * ys.size)
    n_sim += ws_t.size + xs.size * ys.size
    t0 = none.settling_time.reshape(ys.size, xs.size)
    reduction = 100.0 * (1.0 - ws_t / t0[None])
    dims = ("design", "y", "x")
    data = {
        "design_tmd": (("design", "parameter"), table, {"units": "kg, N/m, N s/m"}),
        "design_objective": ("design", np.array([objective.get(d, np.nan) for d in DESIGNS]),
                             {"units": "s", "long_name": "worst settling time over the pose grid (robust designs' search)"}),
        "settling_time": (dims, ws_t, {"units": "s", "long_name": "settling time (NaN: not settled)"}),
        "certified_time": (dims, ws_c, {"units": "s"}),
        "settling_time_no_tmd": (("y", "x"), t0, {"units": "s"}),
        "reduction_percent": (dims, reduction, {"units": "%", "long_name": "settling time reduction against no TMD"}),
        "objective_pose_x": ("objective_pose", np.array([p[0] for p in poses]), {"units": "m"}),
        "objective_pose_y": ("objective_pose", np.array([p[1] for p in poses]), {"units": "m"}),
    }  # fmt: skip
    coords = {
        "design": list(DESIGNS),
        "parameter": list(PARAMETERS),
        "x": ("x", np.asarray(xs, dtype=float), {"units": "m"}),
        "y": ("y", np.asarray(ys, dtype=float), {"units": "m"}),
    }
    attrs = {
        **provenance("tmds", key, config_toml, created),
        "total_mass": float(total_mass),
        "pose_x": case.x,
        "pose_y": case.y,
        "corner_x": corner[0],
        "corner_y": corner[1],
        "metric": metric,
        "n_simulations": int(n_sim),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def design_summary(ds: xr.Dataset) -> dict:
    """Per design: its TMDs, and over the workspace grid its worst (and where), mean,
    configured-pose and corner settling time
    (:func:`~cdpr_tmd.studies.workspace.map_statistics`) and the mean reduction;
    JSON-ready (NaN: None).  With ``no_tmd`` the same for no TMD."""
    xs, ys = ds["x"].values, ds["y"].values
    pose = (ds.attrs["pose_x"], ds.attrs["pose_y"])
    corner = (ds.attrs["corner_x"], ds.attrs["corner_y"])
    designs = {}
    for d, name in enumerate(ds["design"].values.tolist()):
        t = ds["design_tmd"].values[d].reshape(-1, 3)
        t = t[np.isfinite(t[:, 0])]
        red = ds["reduction_percent"].values[d]
        designs[str(name)] = {
            "tmds": [
                {"mass": float(m), "stiffness": float(k), "damping": float(b)} for m, k, b in t
            ],  # fmt: skip
            "search_objective": finite_or_none(ds["design_objective"].values[d]),
            **map_statistics(ds["settling_time"].values[d], xs, ys, pose, corner),
            "mean_reduction_percent": (
                finite_or_none(np.nanmean(red)) if np.isfinite(red).any() else None
            ),
        }
    no_tmd = map_statistics(ds["settling_time_no_tmd"].values, xs, ys, pose, corner)
    return {"designs": designs, "no_tmd": no_tmd}


__all__ = [
    "DESIGNS",
    "PARAMETERS",
    "den_hartog_at",
    "design_summary",
    "run_several_tmds_study",
    "several_tmds_key",
]
