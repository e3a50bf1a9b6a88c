"""The paper's TMD sweep (``cdpr-tmd sweep``, Figs. 8 and 10, ``docs/sweep.md``): the
settling time over a grid of TMD masses and stiffnesses at the configured pose, and
without the TMD; the grid point of least settling time."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from cdpr_tmd.catalog.spec import Option, Resolved, Study
from cdpr_tmd.config.grids import sweep_axes
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.validity import count_outside, outside_domain_warning, peak_limit
from cdpr_tmd.output.plots import (
    FAILED_STYLE,
    NO_VALUE_STYLE,
    NOT_SETTLED_STYLE,
    cell_edges,
    color_norm,
    drawing,
    finite_or_nan,
    grid_map,
    plt,
    status_masks,
    t_end_note,
)
from cdpr_tmd.output.report import fmt_num
from cdpr_tmd.output.text import fmt
from cdpr_tmd.reference import PAPER_OPT_MASS, PAPER_OPT_STIFFNESS
from cdpr_tmd.studies.sweep import SCHEMA, run_sweep, sweep_key, sweep_optimum


@dataclass(frozen=True)
class SweepSettings:
    """The sweep's inputs: the case (its pose, and the TMD damping b_a used at every
    grid point, N s/m), the TMD masses (kg) and stiffnesses (N/m), whether the
    stiffness axis is the extended one (then ``stated_stiffness_max``, N/m, is the
    stated grid's end), and the configuration text."""

    case: Case
    masses: np.ndarray
    stiffnesses: np.ndarray
    extended: bool
    stated_stiffness_max: float
    toml: str


def settings(r: Resolved) -> SweepSettings:
    """From ``[sweep]`` (the axes are checked: a ConfigError names the key); the
    ``--extended`` option runs the stiffness axis to ``sweep.extended_stiffness_max``."""
    extended = bool(r.options.get("extended", False))
    masses, stiff = sweep_axes(dict(r.raw), extended=extended)
    return SweepSettings(r.case, masses, stiff, extended,
                         float(r.raw["sweep"]["stiffness_max"]), r.toml)  # fmt: skip


def size(s: SweepSettings) -> int:
    return 1 + s.masses.size * s.stiffnesses.size


def key(s: SweepSettings) -> str:
    return sweep_key(s.case, s.masses, s.stiffnesses, s.toml)


def compute(s: SweepSettings, backend, progress):
    return backend.checkpointed_run("sweep", run_sweep, s.case, s.masses, s.stiffnesses,
                                    config_toml=s.toml, progress=progress)  # fmt: skip


def domain(ds, case: Case) -> dict:
    """How many of the sweep's simulations leave the model's domain (their peak above
    :data:`~cdpr_tmd.model.validity.PEAK_FRACTION_OF_REST_LENGTH` times the shortest
    rest length at the pose): ``n_outside_domain`` and ``warnings`` (a list)."""
    limit = peak_limit(case)
    n = sum(count_outside(p, limit) for p in (ds["peak"].values, ds["peak_no_tmd"].values))
    total = int(ds["peak"].size) + 1
    return {"n_outside_domain": n,
            "warnings": outside_domain_warning(n, total, "sweep simulations")}  # fmt: skip


def summarise(s: SweepSettings, ds) -> dict:
    """``pose`` (m), ``tmd_damping`` (N s/m), the optimum
    (:func:`~cdpr_tmd.studies.sweep.sweep_optimum`: ``no_tmd_settling_time``,
    ``optimum_mass``, ``optimum_stiffness``, ``optimum_settling_time``,
    ``reduction_percent``, ``mass_ratio``, ...), the domain count (:func:`domain`)
    and, on the extended grid, ``stated_grid``: the optimum on the stated one."""
    out = {
        "pose": [s.case.x, s.case.y],
        "tmd_damping": s.case.tmd.damping,
        **sweep_optimum(ds),
        **domain(ds, s.case),
    }
    if s.extended:
        out["stated_grid"] = sweep_optimum(ds, stiffness_max=s.stated_stiffness_max)
    return out


def lines(s: dict) -> list[str]:
    return [
        f"no TMD        : {fmt(s['no_tmd_settling_time'], ' s')}",
        f"optimum       : m_a = {fmt(s['optimum_mass'], ' kg')}, "
        f"k_a = {fmt(s['optimum_stiffness'], ' N/m')}",
        f"settling time : {fmt(s['optimum_settling_time'], ' s')}",
        f"reduction     : {fmt(s['reduction_percent'], ' %')}, mass ratio {fmt(s['mass_ratio'])}",
    ]


# -- figures and report section ----------------------------------------
def figures(ds, stem: str = "fig10_sweep") -> dict[str, Figure]:
    """Fig. 10 (settling-time surface over m_a, k_a) and a heat map with the optimum
    (``<stem>_surface`` and ``<stem>_heatmap`` -> figure, unsaved).

    Points that did not settle (or failed) are marked on both: crosses on the floor of
    the surface plot, hatched cells on the heat map.
    """
    figs: dict[str, Figure] = {}
    with drawing(f"{stem}_surface"):
        m = np.asarray(ds["tmd_mass"].values, dtype=float)
        k = np.asarray(ds["tmd_stiffness"].values, dtype=float)
        ts = finite_or_nan(ds["settling_time"].values)
        statuses = (ds["status"].values,) if "status" in ds.variables else ()
        masks = status_masks(ts, *statuses)
        opt = sweep_optimum(ds)
        n_bad = sum(int(v.sum()) for v in masks.values())
        empty = "no grid point settled" + t_end_note(ds)

        fig = plt.figure(figsize=(7, 5))
        ax = fig.add_subplot(projection="3d")
        K, M = np.meshgrid(k, m)
        norm = color_norm(ts)
        floor = 0.0 if norm is None else float(norm.vmin)
        if norm is not None:
            if ts.shape[0] > 1 and ts.shape[1] > 1 and np.isfinite(ts).sum() > 1:
                ax.plot_surface(K, M, ts, cmap="viridis", norm=norm, linewidth=0,
                                rasterized=True)  # fmt: skip
                if not np.isfinite(ts).all():  # points without a full cell around them
                    f = np.isfinite(ts)
                    ax.scatter(K[f], M[f], ts[f], c=ts[f], cmap="viridis", norm=norm, s=8,
                               depthshade=False)  # fmt: skip
            else:  # a line or a single point of a grid: the points themselves
                f = np.isfinite(ts)
                ax.scatter(K[f], M[f], ts[f], c=ts[f], cmap="viridis", norm=norm, depthshade=False)
        else:
            ax.text2D(0.5, 0.92, empty, transform=ax.transAxes, ha="center", va="center", fontsize=8,
                      bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "0.5"})  # fmt: skip
            ax.set_zlim(0.0, 1.0)
        for label, face, _ in (NOT_SETTLED_STYLE, FAILED_STYLE, NO_VALUE_STYLE):
            mask = masks[label]
            if mask.any():
                color = "0.45" if face in ("0.80", "white") else face
                ax.scatter(K[mask], M[mask], np.full(mask.sum(), floor), marker="x", color=color,
                           depthshade=False, label=f"{label} ({mask.sum()})")  # fmt: skip
        ax.set_xlabel("$k_a$ (N/m)")
        ax.set_ylabel("$m_a$ (kg)")
        ax.set_zlabel("settling time (s)")
        ax.set_title("Fig. 10: settling time over the TMD sweep")
        if n_bad:
            ax.legend(fontsize=7, loc="upper right")
        fig.tight_layout()
    figs[f"{stem}_surface"] = fig

    with drawing(f"{stem}_heatmap"):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        handles = grid_map(fig, ax, k, m, ts, masks, cmap="viridis", log=True,
                            label="settling time (s)", empty=empty)  # fmt: skip
        if opt["optimum_mass"] is not None:
            ax.plot(opt["optimum_stiffness"], opt["optimum_mass"], "r*", ms=12,
                    label=f"optimum {opt['optimum_mass']:.3f} kg, "
                    f"{opt['optimum_stiffness']:.1f} N/m: "
                    f"{opt['optimum_settling_time']:.3f} s")  # fmt: skip
        # white on the colour map, black where it falls on no coloured cell
        ke, me = cell_edges(k), cell_edges(m)
        pk, pm = PAPER_OPT_STIFFNESS, PAPER_OPT_MASS
        on_map = norm is not None and ke.min() <= pk <= ke.max() and me.min() <= pm <= me.max()
        ax.plot(pk, pm, "x", ms=9, mew=2, color="w" if on_map else "k",
                label=f"paper's optimum {pm:g} kg, {pk:g} N/m")  # fmt: skip
        ax.set_xlabel("$k_a$ (N/m)")
        ax.set_ylabel("$m_a$ (kg)")
        ax.set_title(f"Settling time, $b_a$ = {ds.attrs['tmd_damping']:g} N s/m")
        handles_lines, _ = ax.get_legend_handles_labels()
        ax.legend(handles=handles_lines + handles, fontsize=7, loc="upper right")
        fig.tight_layout()
    figs[f"{stem}_heatmap"] = fig
    return figs


def _optimum_row(name: str, o: dict) -> list[str]:
    return [name, fmt_num(o["optimum_mass"]), fmt_num(o["optimum_stiffness"]),
            fmt_num(o["optimum_settling_time"]), fmt_num(o["reduction_percent"]),
            fmt_num(o["mass_ratio"])]  # fmt: skip


def report(summary: dict) -> list[tuple]:
    """The sweep's section: the optimum of the grid (and of the stated grid inside an
    extended one) against no TMD."""
    x, y = summary["pose"]
    rows = [_optimum_row("grid optimum", summary)]
    if "stated_grid" in summary:
        rows.append(_optimum_row("stated grid's optimum", summary["stated_grid"]))
    return [
        ("h2", "TMD sweep"),
        (
            "p",
            f"At ({x:g}, {y:g}) m, TMD damping b_a = {summary['tmd_damping']:g} N s/m at every "
            f"grid point; {summary['n_simulations']} simulations. Without the TMD the "
            f"platform settles in {fmt_num(summary['no_tmd_settling_time'])} s.",
        ),
        (
            "table",
            ["", "m_a (kg)", "k_a (N/m)", "settling time (s)", "reduction (%)", "mass ratio"],
            rows,
        ),  # fmt: skip
    ]


STUDY = Study(
    name="sweep",
    title="cdpr-tmd: TMD sweep",
    help="settling time over a TMD mass x stiffness grid (Fig. 8/10)",
    docs="docs/sweep.md",
    settings=settings,
    size=size,
    size_keys="sweep.mass_step/sweep.stiffness_step",
    size_detail=lambda s: (
        f"{s.masses.size} masses x {s.stiffnesses.size} stiffnesses + 1 without the TMD"
        + (", the stiffness axis extended to sweep.extended_stiffness_max" if s.extended else "")
    ),
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=figures,
    report=report,
    lines=lines,
    in_reproduce=False,  # the paper's study: reproduce runs it first, on the extended grid
    options=(
        Option(
            ("--extended",),
            "extended",
            {
                "action": "store_true",
                "help": "extend the stiffness axis to sweep.extended_stiffness_max",
            },
        ),
    ),  # fmt: skip
    tiny=(
        "sweep.mass_min=0.05",
        "sweep.mass_max=0.08",
        "sweep.mass_step=0.03",
        "sweep.stiffness_min=14",
        "sweep.stiffness_max=22",
        "sweep.stiffness_step=8",
    ),  # fmt: skip
)
