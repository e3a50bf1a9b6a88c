"""One TMD against two of the same total mass (``cdpr-tmd tmds``,
``docs/several_tmds.md``): Den Hartog-tuned and workspace-robust, over the
``[workspace]`` grid."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.figure import Figure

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
from cdpr_tmd.output.plots import (  # pyplot with the Agg backend set
    NOT_SETTLED_STYLE,
    color_norm,
    colorbar,
    drawing,
    finite_or_nan,
    grid_map,
    plt,
)
from cdpr_tmd.output.report import fmt_num, fmt_opt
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
    out = {
        "poses": poses,
        "stiffness": (float(lo[1]), float(hi[1])),
        "damping": (float(lo[2]), float(hi[2])),
        "max_stroke": float(o["max_stroke"]),
        "metric": str(o["metric"]),
        "budget": {k: o[k] for k in BUDGET_KEYS},
    }
    from cdpr_tmd.catalog.frequency import frf_fields

    frf = frf_fields(raw)  # only for "peak_frf": the other metrics' keys stay as they were
    if frf:
        out["frf"] = frf
    return out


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


# -- figures and report section ----------------------------------------
#: Short labels of the ``tmds`` study's designs (figure titles).
SEVERAL_TMDS_LABELS = {
    "one_den_hartog": "one TMD, Den Hartog",
    "two_den_hartog": "two TMDs, Den Hartog at pose and corner",
    "one_robust": "one TMD, workspace-robust",
    "two_robust": "two TMDs, workspace-robust",
}


#: Design -> the poses (attribute name prefixes) its Den Hartog tuning was made at.
TUNING_POSES = {"one_den_hartog": ("pose",), "two_den_hartog": ("pose", "corner")}


def figures(ds) -> dict[str, Figure]:
    """The ``tmds`` study (``several_tmds`` -> figure, unsaved): each design's settling
    time over the workspace grid on one logarithmic colour scale shared by every panel
    (one colour bar), the cells that did not settle hatched, the Den Hartog tuning poses
    marked on the Den Hartog designs; a panel has a legend only when it has something
    to explain (hatched cells or tuning poses)."""
    figs: dict[str, Figure] = {}
    designs = [str(v) for v in ds["design"].values]
    with drawing("several_tmds"):
        ws = finite_or_nan(ds["settling_time"].values)
        norm = color_norm(ws, log=True)
        fig, axes = plt.subplots(1, len(designs), figsize=(4.6 * len(designs) + 1.0, 4.3),
                                 layout="constrained")  # fmt: skip
        axes = np.atleast_1d(axes)
        for d, ax in enumerate(axes):
            masks = {NOT_SETTLED_STYLE[0]: ~np.isfinite(ws[d])}
            handles = grid_map(fig, ax, ds["x"].values, ds["y"].values, ws[d], masks,
                                cmap="viridis", log=True, norm=norm,
                                empty="not settled anywhere")  # fmt: skip
            poses = TUNING_POSES.get(designs[d], ())
            if poses:
                ax.plot([ds.attrs[f"{p}_x"] for p in poses], [ds.attrs[f"{p}_y"] for p in poses],
                        "r+", ms=10, label="Den Hartog tuning pose" + "s" * (len(poses) > 1))  # fmt: skip
            handles += ax.get_legend_handles_labels()[0]
            if handles:
                ax.legend(handles=handles, fontsize=6, loc="lower left")
            fin = np.isfinite(ws[d]).any()
            worst, mean = (np.nanmax(ws[d]), np.nanmean(ws[d])) if fin else (np.nan, np.nan)
            ax.set_title(f"{SEVERAL_TMDS_LABELS.get(designs[d], designs[d])}\n"
                         f"worst {worst:.3g} s, mean {mean:.3g} s", fontsize=9)  # fmt: skip
            ax.set_aspect("equal")
            ax.set_xlabel("platform $x$ (m)")
            ax.set_ylabel("platform $y$ (m)")
        if norm is not None:
            colorbar(fig, ScalarMappable(norm=norm, cmap="viridis"), ax=axes,
                     label="settling time (s), one scale for every panel")  # fmt: skip
        fig.suptitle(f"Total TMD mass {ds.attrs['total_mass']:g} kg in every design",
                     fontsize=10)  # fmt: skip
    figs["several_tmds"] = fig
    return figs


#: Labels of the ``tmds`` study's designs.
SEVERAL_TMDS_NAMES = {
    "one_den_hartog": "one TMD (M), Den Hartog at the pose",
    "two_den_hartog": "two TMDs (M/2 each), Den Hartog at the pose and at the corner",
    "one_robust": "one TMD (M), workspace-robust",
    "two_robust": "two TMDs (M/2 each), workspace-robust",
}


def report(summary: dict) -> list[tuple]:
    """The ``tmds`` study's section (``cdpr-tmd tmds``; ``docs/several_tmds.md``) from
    the tmds study's summary (:mod:`cdpr_tmd.catalog.tmds`)."""
    nx, ny = summary["grid"]
    px, py = summary["pose"]
    cx, cy = summary["corner"]
    text = (
        f"Total TMD mass M = {summary['total_mass']:g} kg in every design; settling times "
        f"over the [workspace] grid ({nx} x {ny} poses); the Den Hartog tunings are at the "
        f"configured pose ({px:g}, {py:g}) m and at the corner ({cx:g}, {cy:g}) m; the "
        f"robust designs minimise the worst settling time over the "
        f"{summary['n_objective_poses']} poses of the [optimize] grid, masses fixed. "
        f"{summary['n_simulations']} simulations."
    )
    head = ["design", "TMDs: m_a (kg), k_a (N/m), b_a (N s/m)", "at the pose (s)",
            "at the corner (s)", "worst (s), where", "mean (s)", "mean reduction (%)"]  # fmt: skip

    def row(name, tmds, d):
        worst = ("not settled somewhere" if d["worst"] is None else
                 f"{fmt_num(d['worst'])} at ({d['worst_at'][0]:g}, {d['worst_at'][1]:g})")  # fmt: skip
        return [name, tmds, fmt_opt(d["at_pose"]), fmt_opt(d["at_corner"]), worst, fmt_opt(d["mean"]),
                fmt_num(d.get("mean_reduction_percent"), 3)]  # fmt: skip

    rows = [row("no TMD", "-", summary["no_tmd"])]
    for n, d in summary["designs"].items():
        tm = "; ".join(f"{fmt_num(t['mass'])}, {fmt_num(t['stiffness'])}, {fmt_num(t['damping'], 3)}"
                       for t in d["tmds"])  # fmt: skip
        rows.append(row(SEVERAL_TMDS_NAMES.get(n, n), tm, d))
    return [
        ("h2", "Several TMDs: one TMD against two of the same total mass, over the workspace"),
        ("p", text),
        ("table", head, rows),
    ]


STUDY = Study(
    name="tmds",
    kernels=("nonlinear_2tmd",),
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
    figures=figures,
    report=report,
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
