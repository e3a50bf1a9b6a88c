"""The 3-DOF study (``cdpr-tmd platform3dof``, ``docs/platform_3dof.md``): over its own
pose grid (``platform3dof.nx`` x ``platform3dof.ny`` over the ``[workspace]`` extent),
the 3-DOF platform's in-plane motion after an out-of-plane impulse and its settling
time against the 1-DOF model, without and with the TMD."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import platform3dof_sampling, platform3dof_study_size, study_pose_axes
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import (  # pyplot, Agg backend
    drawing,
    finite_or_nan,
    grid_map,
    plt,
    status_masks,
)
from cdpr_tmd.output.report import fmt_num
from cdpr_tmd.output.text import fmt
from cdpr_tmd.studies.platform3dof import (
    SCHEMA,
    platform3dof_key,
    platform3dof_summary,
    run_platform3dof_study,
    three_dof_case,
)


@dataclass(frozen=True)
class Platform3DOFSettings:
    """The study's inputs: the case, the pose axes (m), the in-plane sampling window (s)
    and its samples, the study's size and the configuration text."""

    case: Case
    xs: tuple[float, ...]
    ys: tuple[float, ...]
    window: float
    n_samples: int
    size: int
    toml: str


def settings(r: Resolved) -> Platform3DOFSettings:
    """From ``[platform3dof]`` (its pose grid over the ``[workspace]`` extent, its
    sampling); a TMD the 3-DOF model cannot take is refused (ConfigError naming
    ``tmd.kind``)."""
    three_dof_case(r.case)
    xs, ys = study_pose_axes(r.raw, "platform3dof")
    window, n_samples = platform3dof_sampling(r.raw)
    return Platform3DOFSettings(r.case, tuple(map(float, xs)), tuple(map(float, ys)), window,
                                n_samples, platform3dof_study_size(r.raw), r.toml)  # fmt: skip


def key(s: Platform3DOFSettings) -> str:
    return platform3dof_key(s.case, np.asarray(s.xs), np.asarray(s.ys),
                            (s.window, s.n_samples), s.toml)  # fmt: skip


def compute(s: Platform3DOFSettings, backend, progress):
    return run_platform3dof_study(s.case, np.asarray(s.xs), np.asarray(s.ys), window=s.window,
                                  n_samples=s.n_samples, config_toml=s.toml, created=utc_now(),
                                  progress=progress, backend=backend)  # fmt: skip


def summarise(s: Platform3DOFSettings, ds) -> dict:
    """``x``, ``y`` (grid extents, m), ``n_poses``, ``window`` (s) and ``stats``
    (:func:`~cdpr_tmd.studies.platform3dof.platform3dof_summary`)."""
    return {
        "x": [s.xs[0], s.xs[-1]],
        "y": [s.ys[0], s.ys[-1]],
        "n_poses": len(s.xs) * len(s.ys),
        "window": s.window,
        "stats": platform3dof_summary(ds),
    }


def lines(s: dict) -> list[str]:
    out = []
    for tl, name in (("no_tmd", "no TMD"), ("tmd", "with TMD")):
        st = s["stats"][tl]
        parts = []
        for var, label, unit in (("inplane_x", "max |x1|", " m"), ("inplane_y", "max |y1|", " m"),
                                 ("difference", "max |T_3dof - T_1dof|", " s")):  # fmt: skip
            r = st[var]
            at = "" if r["at"] is None else f" at ({r['at'][0]:g}, {r['at'][1]:g})"
            parts.append(f"{label} {fmt(r['max_abs'], unit, 4)}{at}")
        out.append(f"  {name}: " + ", ".join(parts))
    return out


def applies(case: Case) -> tuple[str, str] | None:
    if case.tmd.electromagnetic or len(case.tmds) > 1:
        return "tmd", "the 3-DOF model takes one mechanical TMD"
    return None


# -- figures and report section ----------------------------------------
def figures(ds) -> dict[str, Figure]:
    """The 3-DOF study (``platform3dof_difference`` and ``platform3dof_inplane`` ->
    figure, unsaved): over the pose grid, the settling-time difference 3-DOF - 1-DOF
    without and with the TMD (and its two shares: the equilibrium tensions and the
    in-plane motion), and the largest in-plane displacement of the response.  Poses
    where either model did not settle are hatched."""
    x, y = ds["x"].values, ds["y"].values
    figs: dict[str, Figure] = {}
    rows = (
        ("difference", "3-DOF - 1-DOF"),
        ("difference_tension", "tension share:\n1-DOF at equilibrium tensions - 1-DOF"),
        ("difference_inplane", "in-plane share:\n3-DOF - 1-DOF at equilibrium tensions"),
    )
    with drawing("platform3dof_difference"):
        fig, axes = plt.subplots(2, 3, figsize=(14, 8.5), squeeze=False)
        for i, (tl, tname) in enumerate((("no_tmd", "no TMD"), ("tmd", "with TMD"))):
            st3 = ds[f"status_3dof_{tl}"].values
            st1 = ds[f"status_1dof_{tl}"].values
            ste = ds[f"status_1dof_eq_{tl}"].values
            statuses = {
                "difference": (st3, st1),
                "difference_tension": (ste, st1),
                "difference_inplane": (st3, ste),
            }
            for j, (var, title) in enumerate(rows):
                ax = axes[i, j]
                values = finite_or_nan(ds[f"{var}_{tl}"].values)
                masks = status_masks(values, *statuses[var])
                lim = np.nanmax(np.abs(values)) if np.isfinite(values).any() else 0.0
                handles = grid_map(
                    fig,
                    ax,
                    x,
                    y,
                    values,
                    masks,
                    cmap="RdBu_r",
                    label="settling time difference (s)",
                    empty="no pose settled in both models",
                )
                if lim > 0:  # a diverging map centred on 0
                    for coll in ax.collections:
                        if type(coll).__name__ == "QuadMesh":
                            coll.set_clim(-lim, lim)
                ax.set_aspect("equal")
                ax.set_xlabel("platform $x$ (m)")
                ax.set_ylabel("platform $y$ (m)")
                ax.set_title(f"{title}\n({tname})", fontsize=9)
                if handles:
                    ax.legend(handles=handles, fontsize=6, loc="lower left")
        fig.suptitle("Settling time of z1: 3-DOF platform against the 1-DOF model", fontsize=11)
        fig.tight_layout()
    figs["platform3dof_difference"] = fig
    with drawing("platform3dof_inplane"):
        fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), squeeze=False)
        for j, (tl, tname) in enumerate((("no_tmd", "no TMD"), ("tmd", "with TMD"))):
            ax = axes[0, j]
            values = finite_or_nan(
                np.maximum(ds[f"inplane_x_{tl}"].values, ds[f"inplane_y_{tl}"].values)
            )
            handles = grid_map(
                fig,
                ax,
                x,
                y,
                values,
                {},
                cmap="viridis",
                label="largest in-plane displacement (m)",
            )
            ax.set_aspect("equal")
            ax.set_xlabel("platform $x$ (m)")
            ax.set_ylabel("platform $y$ (m)")
            ax.set_title(
                f"max(|x1|, |y1|) over the first {ds.attrs['window']:g} s\n({tname})", fontsize=9
            )
        fig.tight_layout()
    figs["platform3dof_inplane"] = fig
    return figs  # fmt: skip


def report(summary: dict) -> list[tuple]:
    """The 3-DOF study's section (``cdpr-tmd platform3dof``; ``docs/platform_3dof.md``):
    its numbers (from the platform3dof study's (:mod:`cdpr_tmd.catalog.platform3dof`)
    summary) and figures."""
    st = summary["stats"]
    blocks: list[tuple] = [
        ("h2", "The 3-DOF translational platform against the 1-DOF model"),
        (
            "p",
            f"Pose grid x in [{summary['x'][0]:g}, {summary['x'][1]:g}] m, y in "
            f"[{summary['y'][0]:g}, {summary['y'][1]:g}] m ({summary['n_poses']} poses); "
            f"{summary['n_simulations']} simulations. Differences are 3-DOF - 1-DOF settling "
            "times of z1 (s); the tension share is the 1-DOF model at the 3-DOF equilibrium "
            "tensions - the 1-DOF model at equal pretension, the in-plane share the rest. "
            f"In-plane motion: largest |x1|, |y1| over the first {summary['window']:g} s.",
        ),
    ]
    head = ["quantity", "no TMD", "with TMD"]
    rows = []
    for var, name, unit in (
        ("inplane_x", "largest |x1|", "m"),
        ("inplane_y", "largest |y1|", "m"),
        ("inplane_ratio", "largest in-plane / largest |z1|", ""),
        ("difference", "settling-time difference 3-DOF - 1-DOF", "s"),
        ("difference_tension", "tension share", "s"),
        ("difference_inplane", "in-plane share", "s"),
    ):
        cells = []
        for tl in ("no_tmd", "tmd"):
            r = st[tl][var]
            if r["max_abs"] is None:
                cells.append("n/a")
                continue
            cells.append(
                f"{fmt_num(r['value'])} {unit} at ({r['at'][0]:g}, {r['at'][1]:g}) m; "
                f"mean {fmt_num(r['mean'])} {unit}"
            )
        rows.append([name, *cells])
    blocks.append(("table", head, rows))
    if "centre" in st["tmd"]:
        c0, c1 = st["no_tmd"]["centre"], st["tmd"]["centre"]
        blocks.append(
            (
                "p",
                "At the centre: 3-DOF "
                f"{fmt_num(c0['3dof'])} s / 1-DOF {fmt_num(c0['1dof'])} s without the TMD, "
                f"{fmt_num(c1['3dof'])} s / {fmt_num(c1['1dof'])} s with it.",
            )
        )
    return blocks


STUDY = Study(
    name="platform3dof",
    kernels=("translational_3dof",),
    title="cdpr-tmd: the 3-DOF translational platform against the 1-DOF model",
    help="over its pose grid (platform3dof.nx x ny), the 3-DOF platform (x, y, z) against the 1-DOF model: "
    "in-plane motion and settling-time differences, without and with the TMD",
    docs="docs/platform_3dof.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="platform3dof.nx/platform3dof.ny",
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=figures,
    report=report,
    lines=lines,
    applies=applies,
    tiny=("platform3dof.nx=2", "platform3dof.ny=2", "platform3dof.n_samples=501"),
)
