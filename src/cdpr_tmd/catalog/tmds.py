"""One TMD against two of the same total mass (``cdpr-tmd tmds``,
``docs/several_tmds.md``): Den Hartog-tuned and workspace-robust, over the
``[workspace]`` grid."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import (
    optimize_bounds,
    optimize_poses,
    several_tmds_study_size,
    workspace_axes,
)
from cdpr_tmd.config.keys import KEYS
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.validity import mass_ratio_warning
from cdpr_tmd.output.plots import plot_several_tmds
from cdpr_tmd.output.report import several_tmds_blocks
from cdpr_tmd.output.text import fmt
from cdpr_tmd.studies.optimize import design_case
from cdpr_tmd.studies.several_tmds import (
    SCHEMA,
    design_summary,
    run_several_tmds_study,
    several_tmds_key,
)

#: The ``[optimize]`` keys the robust searches take (``optimize_tmd`` keywords).
BUDGET_KEYS = ("popsize", "generations", "seed", "polish_points", "polish_rounds",
               "polish_span", "candidates")  # fmt: skip


@dataclass(frozen=True)
class TMDsSettings:
    """The study's inputs: the case, the total TMD mass M (kg), the workspace axes (m),
    the robust searches' settings (``search``: pose grid, stiffness and damping
    intervals, stroke limit, metric and budget: the keyword arguments of
    :func:`~cdpr_tmd.studies.several_tmds.run_several_tmds_study`), the size (at most)
    and the configuration text."""

    case: Case
    total_mass: float
    xs: tuple[float, ...]
    ys: tuple[float, ...]
    search: Any
    size: int
    toml: str


def search_settings(raw, case: Case) -> dict:
    """The robust searches' keyword arguments from the ``[optimize]`` keys (a pose grid
    that leaves the workspace is refused, naming the key)."""
    o = raw["optimize"]
    xs, ys = optimize_poses(raw)
    poses = tuple((float(x), float(y)) for y in ys for x in xs)
    for x, y in poses:
        case.at_pose(x, y)
    lo, hi = optimize_bounds(raw)
    return {
        "poses": poses,
        "stiffness": (float(lo[1]), float(hi[1])),
        "damping": (float(lo[2]), float(hi[2])),
        "max_stroke": float(o["max_stroke"]),
        "metric": str(o["metric"]),
        "budget": {k: o[k] for k in BUDGET_KEYS},
    }


def settings(r: Resolved) -> TMDsSettings:
    """From ``[tmds]``, ``[workspace]`` and ``[optimize]``; a configured TMD the
    designs cannot take is refused naming its key."""
    mass = KEYS["tmds.total_mass"].check(r.raw["tmds"]["total_mass"])
    xs, ys = workspace_axes(r.raw)
    search = search_settings(r.raw, r.case)
    design_case(r.case, [mass / 2, 1.0, 0.1, mass / 2, 1.0, 0.1])  # the model takes two TMDs
    return TMDsSettings(r.case, mass, tuple(map(float, xs)), tuple(map(float, ys)), search,
                        several_tmds_study_size(r.raw), r.toml)  # fmt: skip


def key(s: TMDsSettings) -> str:
    return several_tmds_key(s.case, s.total_mass, np.asarray(s.xs), np.asarray(s.ys), s.search,
                            s.toml)  # fmt: skip


def compute(s: TMDsSettings, backend, progress):
    return run_several_tmds_study(s.case, s.total_mass, np.asarray(s.xs), np.asarray(s.ys),
                                  key=key(s), config_toml=s.toml, created=utc_now(),
                                  progress=progress, backend=backend, **s.search)  # fmt: skip


def summarise(s: TMDsSettings, ds) -> dict:
    """``total_mass`` (kg), ``pose`` and ``corner`` (m), ``grid`` (nx, ny),
    ``n_objective_poses`` and :func:`~cdpr_tmd.studies.several_tmds.design_summary`'s
    ``designs`` and ``no_tmd``."""
    return {
        "total_mass": float(ds.attrs["total_mass"]),
        "pose": [float(ds.attrs["pose_x"]), float(ds.attrs["pose_y"])],
        "corner": [float(ds.attrs["corner_x"]), float(ds.attrs["corner_y"])],
        "grid": [len(s.xs), len(s.ys)],
        "n_objective_poses": len(s.search["poses"]),
        **design_summary(ds),
    }


def mass_warnings(case: Case, total_mass: float) -> list[str]:
    """One line if the total TMD mass (kg) is a mass ratio outside
    :data:`~cdpr_tmd.model.validity.TMD_MASS_RATIO_RANGE` for ``case``'s platform."""
    w = mass_ratio_warning("tmds.total_mass", total_mass, case.platform_mass)
    return [w] if w else []


def lines(s: dict) -> list[str]:
    out = [f"  no TMD: worst {fmt(s['no_tmd']['worst'], ' s', 4)}, mean "
           f"{fmt(s['no_tmd']['mean'], ' s', 4)}"]  # fmt: skip
    for name, d in s["designs"].items():
        out.append(f"  {name}: worst {fmt(d['worst'], ' s', 4)}, mean "
                   f"{fmt(d['mean'], ' s', 4)} over the workspace")  # fmt: skip
    return out


def applies(case: Case) -> tuple[str, str] | None:
    if case.tmd.electromagnetic:
        return "tmd.kind", "several TMDs must each be mechanical, and tmd.kind is electromagnetic"
    if case.model != "nonlinear":
        return "model.kind", f'several TMDs need model.kind = "nonlinear", not "{case.model}"'
    return None


STUDY = Study(
    name="tmds",
    title="cdpr-tmd: one TMD against two of the same total mass",
    help="one TMD against two of the same total mass (Den Hartog at two poses, and "
    "workspace-robust), over the workspace grid",
    docs="docs/several_tmds.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="optimize.popsize/optimize.generations",
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=plot_several_tmds,
    report=several_tmds_blocks,
    lines=lines,
    applies=applies,
    warnings=lambda s: mass_warnings(s.case, s.total_mass),
    tiny=(
        "workspace.nx=2",
        "workspace.ny=2",
        "optimize.nx=2",
        "optimize.ny=2",
        "optimize.popsize=4",
        "optimize.generations=1",
        "optimize.polish_rounds=1",
        "optimize.polish_points=2",
        "optimize.candidates=1",
    ),
)
