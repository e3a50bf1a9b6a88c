"""``cdpr-tmd tmds``: one TMD against two of the same total mass, Den Hartog-tuned and
workspace-robust, over the ``[workspace]`` grid (``docs/several_tmds.md``); results
file, figure and ``tmds.md`` (the section the reproduce report carries too)."""

from __future__ import annotations

import time
from pathlib import Path

from cdpr_tmd._util import utc_now
from cdpr_tmd.config import case_from_config, config_to_toml
from cdpr_tmd.config.grids import (
    check_several_tmds_limit,
    optimize_bounds,
    optimize_poses,
    workspace_axes,
)
from cdpr_tmd.config.keys import KEYS
from cdpr_tmd.fileio import confined
from cdpr_tmd.model.validity import mass_ratio_warning
from cdpr_tmd.studies.optimize import design_case
from cdpr_tmd.studies.several_tmds import (
    design_summary,
    run_several_tmds_study,
    several_tmds_key,
)
from cdpr_tmd.workflows.common import note, reuse_or_run, study_summary

#: The ``[optimize]`` keys the robust searches take (``optimize_tmd`` keywords).
BUDGET_KEYS = ("popsize", "generations", "seed", "polish_points", "polish_rounds",
               "polish_span", "candidates")  # fmt: skip


def several_tmds_settings(cfg: dict, case=None) -> dict:
    """The study's keyword arguments (:func:`run_several_tmds_study`) from the
    ``[optimize]`` keys: pose grid, stiffness and damping intervals, stroke limit,
    metric and search budget (``case``: ``cfg``'s, if already built)."""
    o = cfg["optimize"]
    case = case_from_config(cfg) if case is None else case
    xs, ys = optimize_poses(cfg)
    poses = tuple((float(x), float(y)) for y in ys for x in xs)
    for x, y in poses:
        case.at_pose(x, y)  # refuses a pose grid that leaves the workspace
    lo, hi = optimize_bounds(cfg)
    return {
        "poses": poses,
        "stiffness": (float(lo[1]), float(hi[1])),
        "damping": (float(lo[2]), float(hi[2])),
        "max_stroke": float(o["max_stroke"]),
        "metric": str(o["metric"]),
        "budget": {k: o[k] for k in BUDGET_KEYS},
    }


def several_tmds_inputs(cfg: dict) -> tuple:
    """The study's inputs, checked before any work: ``(simulations, case, total mass
    kg, xs, ys, settings)``; a ConfigError names the key (the simulation limit, the
    mass, the grids, the ``[optimize]`` intervals) or the TMD the designs cannot take."""
    total = check_several_tmds_limit(cfg)
    case = case_from_config(cfg)
    mass = KEYS["several_tmds.total_mass"].check(cfg["several_tmds"]["total_mass"])
    xs, ys = workspace_axes(cfg)
    settings = several_tmds_settings(cfg, case)
    design_case(case, [mass / 2, 1.0, 0.1, mass / 2, 1.0, 0.1])  # the model takes two TMDs
    return total, case, mass, xs, ys, settings


def mass_warnings(case, total_mass: float) -> list[str]:
    """One line if the total TMD mass (kg) is a mass ratio outside
    :data:`~cdpr_tmd.model.validity.TMD_MASS_RATIO_RANGE` for ``case``'s platform."""
    w = mass_ratio_warning("several_tmds.total_mass", total_mass, case.platform_mass)
    return [w] if w else []


def several_tmds_study(cfg: dict, out_dir: str | Path, *, quiet: bool = False) -> dict:
    """Run (or reuse) the study of ``cfg`` into ``<out_dir>/tmds.nc`` with its figure
    and ``tmds.md``.

    Returns
    -------
    dict
        ``file``, ``figures``, ``report``, ``n_simulations``, ``n_computed``,
        ``elapsed_s``, ``total_mass`` (kg), ``pose`` and ``corner`` (m), ``grid``
        (nx, ny) and :func:`~cdpr_tmd.studies.several_tmds.design_summary`'s
        ``designs`` and ``no_tmd``; ``warnings`` (a list of lines: a total mass outside
        the tunings' mass-ratio range, also printed on stderr).
    """
    total, case, mass, xs, ys, settings = several_tmds_inputs(cfg)
    warnings = mass_warnings(case, mass)
    for w in warnings:
        note(f"warning: {w}")
    out_dir = Path(out_dir)
    toml = config_to_toml(cfg)
    key = several_tmds_key(case, mass, xs, ys, settings, toml)
    path = confined(out_dir, "tmds.nc")
    t0 = time.perf_counter()
    ds, computed = reuse_or_run(
        path, key, "several_tmds", total, quiet,
        lambda update: run_several_tmds_study(case, mass, xs, ys, key=key, config_toml=toml,
                                              created=utc_now(), progress=update, **settings),
    )  # fmt: skip
    fields = {
        "total_mass": float(ds.attrs["total_mass"]),
        "pose": [float(ds.attrs["pose_x"]), float(ds.attrs["pose_y"])],
        "corner": [float(ds.attrs["corner_x"]), float(ds.attrs["corner_y"])],
        "grid": [int(xs.size), int(ys.size)],
        "n_objective_poses": len(settings["poses"]),
        "warnings": warnings,
        **design_summary(ds),
    }
    return study_summary("tmds", ds, path, computed, t0, fields)


__all__ = ["several_tmds_inputs", "several_tmds_settings", "several_tmds_study"]
