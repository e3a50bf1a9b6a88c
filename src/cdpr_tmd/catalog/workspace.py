"""The paper's workspace maps (``cdpr-tmd workspace``, Figs. 9 and 13-15,
``docs/workspace.md``): the settling time without and with the configured TMD over a
grid of platform poses, and the reduction."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import workspace_axes
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.validity import count_outside, outside_domain_warning, peak_limits_over_poses
from cdpr_tmd.output.plots import (
    close_figures,
    drawing,
    finite_or_nan,
    grid_map,
    plt,
    status_masks,
)
from cdpr_tmd.output.report import fmt_num
from cdpr_tmd.output.text import fmt
from cdpr_tmd.studies.workspace import (
    SCHEMA,
    mirror_quadrant,
    run_workspace,
    workspace_key,
    workspace_summary,
)


@dataclass(frozen=True)
class WorkspaceSettings:
    """The workspace study's inputs: the case (its TMD is the one mapped), the pose
    grid x and y (m) and the configuration text."""

    case: Case
    xs: np.ndarray
    ys: np.ndarray
    toml: str


def settings(r: Resolved) -> WorkspaceSettings:
    """From ``[workspace]``; a grid whose corners leave the workspace is refused
    before any work (PoseError / ConfigError naming the key)."""
    xs, ys = workspace_axes(dict(r.raw))
    for x in (xs[0], xs[-1]):
        for y in (ys[0], ys[-1]):
            r.case.at_pose(x, y)
    # the maps are without and with the TMD: with tmd.enabled = false, the configured
    # one switched on (as run_workspace runs it, so that its study key is this one's)
    case = r.case if r.case.tmd.enabled else r.case.with_tmd()
    return WorkspaceSettings(case, xs, ys, r.toml)


def size(s: WorkspaceSettings) -> int:
    return 2 * s.xs.size * s.ys.size


def key(s: WorkspaceSettings) -> str:
    return workspace_key(s.case, s.xs, s.ys, s.toml)


def compute(s: WorkspaceSettings, backend, progress):
    return backend.checkpointed_run("workspace", run_workspace, s.case, s.xs, s.ys,
                                    config_toml=s.toml, progress=progress)  # fmt: skip


def domain(ds, case: Case) -> dict:
    """How many of the maps' simulations leave the model's domain (peak above the
    fraction of the shortest rest length at their pose): ``n_outside_domain`` and
    ``warnings`` (a list)."""
    limits = peak_limits_over_poses(case, ds.x.values, ds.y.values)
    n = sum(count_outside(ds[v].values, limits) for v in ("peak_no_tmd", "peak_tmd"))
    total = 2 * int(ds["peak_tmd"].size)
    return {"n_outside_domain": n,
            "warnings": outside_domain_warning(n, total, "workspace simulations")}  # fmt: skip


def summarise(s: WorkspaceSettings, ds) -> dict:
    """``tmd`` (mass kg, stiffness N/m, damping N s/m), ``extent`` (m), the
    reduction statistics (:func:`~cdpr_tmd.studies.workspace.workspace_summary`) and
    the domain count (:func:`domain`)."""
    t = s.case.tmd
    return {
        "tmd": {"mass": t.mass, "stiffness": t.stiffness, "damping": t.damping},
        "extent": {
            "x": [float(s.xs[0]), float(s.xs[-1])],
            "y": [float(s.ys[0]), float(s.ys[-1])],
        },  # fmt: skip
        **workspace_summary(ds),
        **domain(ds, s.case),
    }


def lines(s: dict) -> list[str]:
    return [
        f"reduction: centre {fmt(s['reduction_centre_percent'], ' %')}, "
        f"min {fmt(s['reduction_min_percent'], ' %')} at {s['reduction_min_at']}, "
        f"mean {fmt(s['reduction_mean_percent'], ' %')}",
        f"corner mean {fmt(s['reduction_mean_corner_percent'], ' %')}, "
        f"elsewhere {fmt(s['reduction_mean_rest_percent'], ' %')}",
    ]


# -- figures and report section ----------------------------------------
def maps(ds, full: bool = False) -> dict[str, Figure]:
    """Figs. 13-15: settling time without and with the TMD, and the reduction (%)
    (file stem -> figure, unsaved; the stems end in ``_full`` when ``full``: the
    quadrant mirrored to the whole workspace).

    Poses that did not settle (or failed) are hatched; the reduction is marked where
    either simulation did not settle.
    """
    if full:
        ds = mirror_quadrant(ds)
    suffix = "_full" if full else ""
    where = "whole workspace (mirrored)" if full else "quadrant IV"
    has = ds.variables
    st_no = (ds["status_no_tmd"].values,) if "status_no_tmd" in has else ()
    st_tm = (ds["status_tmd"].values,) if "status_tmd" in has else ()
    specs = [
        ("settling_time_no_tmd", st_no, "fig13_workspace_no_tmd",
         "Fig. 13: settling time without TMD (s)", "magma", "no pose settled without the TMD"),
        ("settling_time_tmd", st_tm, "fig14_workspace_tmd",
         "Fig. 14: settling time with TMD (s)", "magma", "no pose settled with the TMD"),
        ("reduction_percent", st_no + st_tm, "fig15_workspace_reduction",
         "Fig. 15: reduction of settling time (%)", "viridis",
         "no pose settled both without and with the TMD: no reduction to show"),
    ]  # fmt: skip
    figs: dict[str, Figure] = {}
    for var, statuses, stem, title, cmap, empty in specs:
        with drawing(stem + suffix):
            values = finite_or_nan(ds[var].values)
            masks = status_masks(values, *statuses)
            fig, ax = plt.subplots(figsize=(5.5, 4.5))
            handles = grid_map(fig, ax, ds["x"].values, ds["y"].values, values, masks, cmap=cmap,
                                empty=empty + " (raise solver.t_max)")  # fmt: skip
            ax.set_aspect("equal")
            ax.set_xlabel("platform $x$ (m)")
            ax.set_ylabel("platform $y$ (m)")
            ax.set_title(f"{title}\n{where}", fontsize=10)
            if handles:
                fig.legend(handles=handles, fontsize=7, loc="lower left")
            fig.tight_layout()
        figs[stem + suffix] = fig
    return figs


def figures(ds) -> dict[str, Figure]:
    """The quadrant's maps (:func:`maps`) and, for quadrant IV of a mirror-symmetric
    robot, the whole workspace mirrored."""
    out = maps(ds)
    x, y = ds["x"].values, ds["y"].values
    quadrant = np.isclose(x[0], 0.0) and np.isclose(y[-1], 0.0) and x.size > 1 and y.size > 1
    if quadrant and ds.attrs.get("mirror_symmetric", 0):
        try:
            out.update(maps(ds, full=True))
        except BaseException:
            close_figures(out)
            raise
    return out


def report(summary: dict) -> list[tuple]:
    """The maps' section: the reduction at the centre, its least and mean, in the
    corner region and elsewhere."""
    t = summary["tmd"]
    ex = summary["extent"]
    rows = [
        ["centre", fmt_num(summary["reduction_centre_percent"])],
        [f"least (at {summary['reduction_min_at']})", fmt_num(summary["reduction_min_percent"])],
        ["mean", fmt_num(summary["reduction_mean_percent"])],
        ["mean, corner region", fmt_num(summary["reduction_mean_corner_percent"])],
        ["mean, elsewhere", fmt_num(summary["reduction_mean_rest_percent"])],
    ]
    return [
        ("h2", "Workspace maps"),
        (
            "p",
            f"TMD m_a = {t['mass']:g} kg, k_a = {t['stiffness']:g} N/m, b_a = "
            f"{t['damping']:g} N s/m over x in [{ex['x'][0]:g}, {ex['x'][1]:g}] m, y in "
            f"[{ex['y'][0]:g}, {ex['y'][1]:g}] m ({summary['n_points']} poses, "
            f"{summary['n_simulations']} simulations); poses that did not settle: "
            f"{summary['n_not_settled_no_tmd']} without, {summary['n_not_settled_tmd']} with "
            "the TMD. The corner region is the outer quarter along both axes.",
        ),
        ("table", ["reduction of the settling time", "%"], rows),
    ]


STUDY = Study(
    name="workspace",
    title="cdpr-tmd: workspace maps",
    help="settling-time maps without/with the TMD (Figs. 13-15)",
    docs="docs/workspace.md",
    settings=settings,
    size=size,
    size_keys="workspace.nx/workspace.ny",
    size_detail=lambda s: f"{s.xs.size} x {s.ys.size} poses x 2, without and with the TMD",
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=figures,
    report=report,
    lines=lines,
    in_reproduce=False,  # the paper's study: reproduce runs it with the sweep's optimum
    tiny=(
        "workspace.x_min=0",
        "workspace.x_max=0.3",
        "workspace.nx=2",
        "workspace.y_min=-0.3",
        "workspace.y_max=0",
        "workspace.ny=2",
    ),  # fmt: skip
)
