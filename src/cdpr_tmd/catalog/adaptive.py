"""Pose-scheduled TMDs (``cdpr-tmd adaptive``, ``docs/adaptive.md``): the per-pose
optimum, a controller's rule and the electromagnetic TMD with its load resistance
scheduled, against the passive centre-tuned and workspace-robust designs, over the
study's pose grid (``adaptive.nx`` x ``adaptive.ny`` over the ``[workspace]`` extent); the schedules as CSV lookup tables for ``tmd.schedule``."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.figure import Figure

from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.catalog.tmds import search_settings
from cdpr_tmd.config.grids import robust_search_size, study_pose_axes
from cdpr_tmd.config.keys import KEYS
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import Case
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
from cdpr_tmd.studies.adaptive import (
    CONTROLLED,
    SCHEDULE_FILES,
    SCHEMA,
    adaptive_key,
    controlled_case,
    design_statistics,
    em_base,
    run_adaptive_study,
    schedule_table,
)

#: Labels of the comparison's rows.
COMPARISON_LABELS = {
    "centre_tuned": "passive, centre-tuned",
    "workspace_robust": "passive, workspace-robust",
    "scheduled_optimum": "scheduled (k_a, b_a per pose)",
    "scheduled_rule": "scheduled by the rule",
    "semi_active": "semi-active damper, centre-tuned spring",
    "active": "active (ideal actuator), centre-tuned TMD",
}
#: Labels of the designs (figure titles, the report's table).
LABELS = {
    "centre_tuned": "passive, tuned at the configured pose",
    "workspace_robust": "passive, workspace-robust",
    "scheduled_optimum": "scheduled: the optimum per pose",
    "scheduled_rule": "scheduled: the rule (closed form at the local frequency)",
    "scheduled_em": "scheduled: electromagnetic, R_l per pose",
}


@dataclass(frozen=True)
class AdaptiveSettings:
    """The study's inputs: the case, the workspace axes (m), the per-pose search
    (``search``: the keyword arguments of
    :func:`~cdpr_tmd.studies.adaptive.run_adaptive_study` but the robust search's), the
    robust search's (``robust``, as the ``tmds`` study's), the size (at most) and the
    configuration text."""

    case: Case
    xs: tuple[float, ...]
    ys: tuple[float, ...]
    search: Any
    robust: Any
    size: int
    toml: str


def settings(r: Resolved) -> AdaptiveSettings:
    """From ``[adaptive]``, ``[workspace]`` and ``[optimize]``, each value checked
    (ConfigError naming the key)."""
    a = r.raw["adaptive"]
    rule = a["rule"]
    opts = KEYS["adaptive.rule"].options()
    if rule not in opts:  # validate_tree checks it too; a hand-made cfg may not
        raise ConfigError("adaptive.rule", f"must be one of {opts}, got {rule!r}")
    lo = KEYS["adaptive.load_resistance_min"].check(a["load_resistance_min"])
    hi = KEYS["adaptive.load_resistance_max"].check(a["load_resistance_max"])
    if lo > hi:
        raise ConfigError("adaptive.load_resistance_min", f"must be <= "
                          f"adaptive.load_resistance_max ({hi:g} ohm), got {lo:g} ohm")  # fmt: skip
    g = KEYS["adaptive.global_points"].check(a["global_points"])
    if g == 1:
        raise ConfigError("adaptive.global_points", "must be 0 (no global grid) or in [2, 41], "
                          "got 1")  # fmt: skip
    search = {
        "rule": rule,
        "global_points": g,
        "starts": KEYS["adaptive.starts"].check(a["starts"]),
        "points": KEYS["adaptive.points"].check(a["points"]),
        "rounds": KEYS["adaptive.rounds"].check(a["rounds"]),
        "stiffness_span": KEYS["adaptive.stiffness_span"].check(a["stiffness_span"]),
        "damping_span": KEYS["adaptive.damping_span"].check(a["damping_span"]),
        "load_resistance": (float(lo), float(hi)),
    }
    xs, ys = study_pose_axes(r.raw, "adaptive")
    # A configured schedule is the study's to make: dropped (its values at the pose kept).
    case = r.case.replace(tmd=dataclasses.replace(r.case.tmd, schedule=""))
    robust = search_settings(r.raw, case)
    for x in (xs[0], xs[-1]):
        for y in (ys[0], ys[-1]):
            case.at_pose(float(x), float(y))  # the grid's poses are in the frame
    em_base(case, case.tmd.stiffness)  # the electromagnetic values are a valid TMD
    ng = xs.size * ys.size
    polish = search["starts"] * search["rounds"]
    n_mech = (ng + 1) * (1 + g**2 + polish * search["points"] ** 2)
    n_em = ng * (1 + g + polish * search["points"])
    controlled_case(case, np.array([case.tmd.mass, 1.0, 0.1]), "semi_active")  # valid values
    size = n_mech + robust_search_size(r.raw) + n_em + 6 * ng + 4
    return AdaptiveSettings(case, tuple(map(float, xs)), tuple(map(float, ys)), search,
                            robust, size, r.toml)  # fmt: skip


def _settings_dict(s: AdaptiveSettings) -> dict:
    return {**s.search, "robust": repr(sorted(s.robust.items()))}


def key(s: AdaptiveSettings) -> str:
    return adaptive_key(s.case, s.xs, s.ys, _settings_dict(s), s.toml)


def compute(s: AdaptiveSettings, backend, progress):
    return run_adaptive_study(s.case, np.asarray(s.xs), np.asarray(s.ys), robust=s.robust,
                              key=key(s), config_toml=s.toml, created=utc_now(),
                              progress=progress, backend=backend, **s.search)  # fmt: skip


def summarise(s: AdaptiveSettings, ds) -> dict:
    """``designs`` (:func:`~cdpr_tmd.studies.adaptive.design_statistics`: ``name``,
    ``worst``, ``mean``, ``pose_of_worst``, ...), ``mass`` (kg), ``pose`` (m), ``grid``
    (nx, ny), ``rule``, ``no_tmd`` (worst and mean, s); the driver adds the schedule
    files (``schedule_file``: the ``scheduled_optimum`` table, ``schedule_rule_file``,
    ``schedule_em_file``)."""
    t0 = ds["settling_time_no_tmd"].values
    fin = np.isfinite(t0)
    designs = design_statistics(ds)
    return {
        "designs": designs,
        "comparison": comparison(ds, designs),
        "mass": float(ds.attrs["mass"]),
        "pose": [float(ds.attrs["pose_x"]), float(ds.attrs["pose_y"])],
        "grid": [len(s.xs), len(s.ys)],
        "rule": str(ds.attrs["rule"]),
        "no_tmd": {
            "worst": float(t0.max()) if fin.all() else None,
            "mean": float(t0[fin].mean()) if fin.any() else None,
        },
    }


def comparison(ds, designs: list[dict]) -> list[dict]:
    """The table of issue 18 part 4: ``name``, ``at_pose`` and ``worst`` (s, None if a
    pose did not settle), ``pose_of_worst`` (m) and ``power_W`` (average power needed
    at the configured pose and at the worst pose: 0 for the passive and scheduled
    designs, the dissipated power for the semi-active one, ``int |F v| dt / t_s`` for the
    active one)."""
    from cdpr_tmd.studies.workspace import map_statistics

    rows = [{"name": d["name"], "at_pose": d["at_pose"], "worst": d["worst"],
             "pose_of_worst": d["pose_of_worst"], "power_W": [0.0, 0.0]}
            for d in designs if d["name"] != "scheduled_em"]  # fmt: skip
    xs, ys = ds["x"].values, ds["y"].values
    pose = (ds.attrs["pose_x"], ds.attrs["pose_y"])
    for q, name in enumerate(CONTROLLED):
        st = map_statistics(ds["controlled_settling_time"].values[q], xs, ys, pose, pose)
        p = ds["controlled_power"].values[q]
        rows.append({"name": name, "at_pose": st["at_pose"], "worst": st["worst"],
                     "pose_of_worst": st["worst_at"],
                     "power_W": [float(v) if np.isfinite(v) else None for v in p]})  # fmt: skip
    return rows


#: Summary key of each schedule file.
FILE_KEYS = {"scheduled_optimum": "schedule_file", "scheduled_rule": "schedule_rule_file",
             "scheduled_em": "schedule_em_file"}  # fmt: skip


def text_files(s: AdaptiveSettings, ds) -> dict[str, tuple[str, str]]:
    """The three schedules as CSV lookup tables (``tmd.schedule``)."""
    return {FILE_KEYS[d]: (name, schedule_table(ds, d)) for d, name in SCHEDULE_FILES.items()}


def lines(s: dict) -> list[str]:
    out = [f"  no TMD: worst {fmt(s['no_tmd']['worst'], ' s', 4)}, mean "
           f"{fmt(s['no_tmd']['mean'], ' s', 4)}"]  # fmt: skip
    for d in s["designs"]:
        where = (
            ""
            if d["worst"] is None
            else f" at ({d['pose_of_worst'][0]:g}, {d['pose_of_worst'][1]:g}) m"
        )
        out.append(f"  {d['name']}: worst {fmt(d['worst'], ' s', 4)}{where}, mean "
                   f"{fmt(d['mean'], ' s', 4)}")  # fmt: skip
    for c in s["comparison"][-2:]:  # the controlled TMDs
        power = ", ".join("-" if v is None else f"{v:.3g} W" for v in c["power_W"])
        out.append(f"  {c['name']}: at the pose {fmt(c['at_pose'], ' s', 4)}, worst "
                   f"{fmt(c['worst'], ' s', 4)}; average power {power} (pose, worst)")  # fmt: skip
    if "schedule_file" in s:
        out.append(f"  schedule (tmd.schedule): {s['schedule_file']}")
    return out


def applies(case: Case) -> tuple[str, str] | None:
    if case.extra_tmds:
        return "tmd", "a schedule is for one TMD, and the configuration has several ([[tmd]])"
    if case.model != "nonlinear":
        return (
            "model.kind",
            f'the adaptive study needs model.kind = "nonlinear", not "{case.model}"',
        )
    if not case.tmd.enabled:
        return "tmd.enabled", "the adaptive study schedules the configured TMD's mass; enable it"
    return None


# -- figures and report section ----------------------------------------
def figures(ds) -> dict[str, Figure]:
    """``adaptive``: each design's settling time over the grid on one logarithmic scale
    (cells that did not settle hatched, the worst pose marked); ``adaptive_schedule``:
    the scheduled_optimum's stiffness and damping and the scheduled_em's load
    resistance over the grid."""
    figs: dict[str, Figure] = {}
    designs = [str(v) for v in ds["design"].values]
    xs, ys = ds["x"].values, ds["y"].values
    with drawing("adaptive"):
        ws = finite_or_nan(ds["settling_time"].values)
        norm = color_norm(ws, log=True)
        fig, axes = plt.subplots(1, len(designs), figsize=(4.2 * len(designs) + 1.0, 4.3),
                                 layout="constrained")  # fmt: skip
        for d, ax in enumerate(np.atleast_1d(axes)):
            masks = {NOT_SETTLED_STYLE[0]: ~np.isfinite(ws[d])}
            handles = grid_map(fig, ax, xs, ys, ws[d], masks, cmap="viridis", log=True,
                               norm=norm, empty="not settled anywhere")  # fmt: skip
            if np.isfinite(ws[d]).any():
                iy, ix = np.unravel_index(np.nanargmax(ws[d]), ws[d].shape)
                ax.plot([xs[ix]], [ys[iy]], "rx", ms=9, label="worst pose")
                title = f"worst {np.nanmax(ws[d]):.3g} s, mean {np.nanmean(ws[d]):.3g} s"
            else:
                title = "not settled"
            handles += ax.get_legend_handles_labels()[0]
            if handles:
                ax.legend(handles=handles, fontsize=6, loc="lower left")
            ax.set_title(f"{LABELS.get(designs[d], designs[d])}\n{title}", fontsize=8)
            ax.set_aspect("equal")
            ax.set_xlabel("platform $x$ (m)")
            ax.set_ylabel("platform $y$ (m)")
        if norm is not None:
            colorbar(fig, ScalarMappable(norm=norm, cmap="viridis"), ax=axes,
                     label="settling time (s), one scale for every panel")  # fmt: skip
        fig.suptitle(f"TMD mass {ds.attrs['mass']:g} kg in every design", fontsize=10)
    figs["adaptive"] = fig
    with drawing("adaptive_schedule"):
        d = designs.index("scheduled_optimum")
        maps = [
            (ds["stiffness"].values[d], "scheduled_optimum: stiffness $k_a$ (N/m)"),
            (ds["damping"].values[d], "scheduled_optimum: damping $b_a$ (N s/m)"),
            (ds["load_resistance"].values, "scheduled_em: load resistance $R_l$ (ohm)"),
        ]
        fig, axes = plt.subplots(1, 3, figsize=(14.0, 4.3), layout="constrained")
        for ax, (v, label) in zip(axes, maps, strict=True):
            grid_map(fig, ax, xs, ys, v, {}, cmap="cividis", log=True, label=label)
            ax.set_title(label, fontsize=9)
            ax.set_aspect("equal")
            ax.set_xlabel("platform $x$ (m)")
            ax.set_ylabel("platform $y$ (m)")
    figs["adaptive_schedule"] = fig
    return figs


def report(summary: dict) -> list[tuple]:
    """The ``adaptive`` study's section (``docs/adaptive.md``)."""
    nx, ny = summary["grid"]
    px, py = summary["pose"]
    text = (
        f"TMD mass {summary['mass']:g} kg in every design; settling times over the "
        f"pose grid ({nx} x {ny} poses over the [workspace] extent); centre-tuned at the configured pose "
        f"({px:g}, {py:g}) m; the rule is the {summary['rule']} closed form at the local "
        f"natural frequency. {summary['n_simulations']} simulations."
    )
    head = ["design", "at the pose (s)", "worst (s), where", "mean (s)", "mean reduction (%)"]
    rows = [
        [
            "no TMD",
            "-",
            fmt_opt(summary["no_tmd"]["worst"]),
            fmt_opt(summary["no_tmd"]["mean"]),
            "-",
        ]
    ]
    for d in summary["designs"]:
        worst = ("not settled somewhere" if d["worst"] is None else
                 f"{fmt_num(d['worst'])} at ({d['pose_of_worst'][0]:g}, {d['pose_of_worst'][1]:g})")  # fmt: skip
        rows.append([LABELS.get(d["name"], d["name"]), fmt_opt(d["at_pose"]), worst,
                     fmt_opt(d["mean"]), fmt_num(d["mean_reduction_percent"], 3)])  # fmt: skip
    chead = [
        "TMD",
        "at the pose (s)",
        "worst (s), where",
        "average power at the pose, at the worst pose (W)",
    ]
    crows = []
    for c in summary["comparison"]:
        worst = ("not settled somewhere" if c["worst"] is None else
                 f"{fmt_num(c['worst'])} at ({c['pose_of_worst'][0]:g}, {c['pose_of_worst'][1]:g})")  # fmt: skip
        crows.append([COMPARISON_LABELS.get(c["name"], c["name"]), fmt_opt(c["at_pose"]), worst,
                      ", ".join("-" if v is None else f"{v:.3g}" for v in c["power_W"])])  # fmt: skip
    return [
        ("h2", "Pose-scheduled TMDs: retuned at every pose, against the passive designs"),
        ("p", text),
        ("table", head, rows),
        (
            "p",
            "Passive, scheduled, semi-active and active (the centre-tuned TMD with a "
            "semi-active damper, or with an ideal actuator -g v1 on the platform; "
            "docs/semi_active.md): settling time and the average power each needs (the "
            "semi-active damper's: what it dissipates; it needs only its valve's power).",
        ),
        ("table", chead, crows),
    ]


STUDY = Study(
    name="adaptive",
    kernels=("nonlinear_em", "nonlinear_semi_active", "nonlinear_active"),
    # Its per-pose optimum repeats 9 214 of the 14 960 simulations it gives the engine
    # from the optimisation of one TMD in tmds at the same 5 x 5 poses (reproduce,
    # built-in configuration, one process).
    follows="tmds",
    title="cdpr-tmd: pose-scheduled TMDs",
    help="pose-scheduled TMDs (the optimum per pose, a rule, the electromagnetic TMD's "
    "load resistance) against the passive centre-tuned and workspace-robust designs, "
    "over the workspace grid; writes the schedules for tmd.schedule",
    docs="docs/adaptive.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="adaptive.nx/adaptive.ny/adaptive.global_points/adaptive.starts/adaptive.points/"
    "adaptive.rounds",
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=figures,
    report=report,
    lines=lines,
    applies=applies,
    text_files=text_files,
    tiny=(
        "adaptive.nx=2",
        "adaptive.ny=2",
        "adaptive.global_points=0",
        "adaptive.points=2",
        "adaptive.rounds=1",
        "optimize.nx=2",
        "optimize.ny=2",
        "optimize.popsize=4",
        "optimize.generations=1",
        "optimize.polish_rounds=0",
        "optimize.candidates=1",
    ),
)
