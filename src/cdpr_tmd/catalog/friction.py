"""Friction in the TMD's guide (``cdpr-tmd friction``, ``docs/friction.md``): the
settling-time reduction against the Coulomb friction force and the impulse, at the
configured pose and a corner, for the mechanical and the electromagnetic TMD, and
where the TMD sticks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import workspace_axes
from cdpr_tmd.config.keys import KEYS
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import drawing, plt  # pyplot with the Agg backend set
from cdpr_tmd.output.report import fmt_num
from cdpr_tmd.output.text import fmt
from cdpr_tmd.studies.friction import (
    POSES,
    SCHEMA,
    STROKE_WINDOW,
    TMDS,
    corner_pose,
    friction_cases,
    friction_key,
    run_friction_study,
)

#: Labels of the TMDs and poses (figures, report).
LABELS = {"mechanical": "mechanical TMD", "electromagnetic": "electromagnetic TMD",
          "centre": "configured pose", "corner": "corner"}  # fmt: skip


@dataclass(frozen=True)
class FrictionSettings:
    """The study's inputs: the case, the friction forces F_c (N, ascending), the
    impulses J (N s, ascending), the corner pose (m), the sticking threshold (m), the
    friction's regularisation velocity (m/s) and the configuration text."""

    case: Case
    forces: tuple[float, ...]
    impulses: tuple[float, ...]
    corner: tuple[float, float]
    stick_stroke: float
    friction_velocity: float
    toml: str

    @property
    def size(self) -> int:
        """2 TMDs x 2 poses x impulses x forces, + 2 poses x impulses without a TMD."""
        return (4 * len(self.forces) + 2) * len(self.impulses)


def _values(raw, name: str) -> tuple[float, ...]:
    v = raw["friction"][name]
    vals = [v] if not isinstance(v, list) else list(v)
    return tuple(sorted({float(KEYS[f"friction.{name}"].check(x)) for x in vals}))


def settings(r: Resolved) -> FrictionSettings:
    """From ``[friction]`` and the ``[workspace]`` extent, every value checked
    (ConfigError naming the key)."""
    s = r.raw["friction"]
    xs, ys = workspace_axes(r.raw)
    corner = corner_pose(r.case, (xs[0], xs[-1]), (ys[0], ys[-1]))
    v_eps = float(KEYS["friction.friction_velocity"].check(s["friction_velocity"]))
    forces, impulses = _values(r.raw, "forces"), _values(r.raw, "impulses")
    # Every TMD, pose and impulse at the largest force makes a valid case.
    friction_cases(r.case, forces[-1:], impulses, [(r.case.x, r.case.y), corner], v_eps)
    return FrictionSettings(
        case=r.case,
        forces=forces,
        impulses=impulses,
        corner=corner,
        stick_stroke=float(KEYS["friction.stick_stroke"].check(s["stick_stroke"])),
        friction_velocity=v_eps,
        toml=r.toml,
    )


def key(s: FrictionSettings) -> str:
    poses = [(s.case.x, s.case.y), s.corner]
    return friction_key(s.case, s.forces, s.impulses, poses, s.stick_stroke,
                        s.friction_velocity, s.toml)  # fmt: skip


def compute(s: FrictionSettings, backend, progress):
    return run_friction_study(s.case, s.forces, s.impulses, s.corner,
                              stick_stroke=s.stick_stroke, friction_velocity=s.friction_velocity,
                              key=key(s), config_toml=s.toml, created=utc_now(),
                              progress=progress, backend=backend)  # fmt: skip


def _num(v) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def summarise(s: FrictionSettings, ds) -> dict:
    """JSON-ready: ``forces`` (N), ``impulses`` (N s), ``poses`` (name -> [x, y] m),
    ``stick_stroke`` (m), ``friction_velocity`` (m/s), ``no_tmd`` (pose -> settling
    time per impulse, s), ``curves`` (one per TMD, pose and impulse: ``settling_time``
    s, ``reduction_percent``, ``stroke`` m, ``sticks`` per force, ``stick_force`` the
    smallest force at which it sticks, N or None, ``not_settled``) and
    ``reduction_range`` ([smallest, largest] reduction over the grid, %)."""
    curves = []
    red_all = ds["reduction_percent"].values
    for a, tmd in enumerate(TMDS):
        for p, pose in enumerate(POSES):
            for j, imp in enumerate(s.impulses):
                ts = ds["settling_time"].values[a, p, j]
                sticks = ds["sticks"].values[a, p, j].astype(bool)
                curves.append({
                    "tmd": tmd,
                    "pose": pose,
                    "impulse": imp,
                    "settling_time": [_num(v) for v in ts],
                    "reduction_percent": [_num(v) for v in red_all[a, p, j]],
                    "stroke": [_num(v) for v in ds["stroke"].values[a, p, j]],
                    "sticks": sticks.tolist(),
                    "stick_force": (float(np.asarray(s.forces)[sticks][0]) if sticks.any()
                                    else None),
                    "not_settled": int((~np.isfinite(ts)).sum()),
                })  # fmt: skip
    fin = red_all[np.isfinite(red_all)]
    return {
        "forces": list(s.forces),
        "impulses": list(s.impulses),
        "poses": {
            n: [float(ds["pose_x"].values[p]), float(ds["pose_y"].values[p])]
            for p, n in enumerate(POSES)
        },  # fmt: skip
        "stick_stroke": s.stick_stroke,
        "friction_velocity": s.friction_velocity,
        "tmd": {
            "mass": float(ds.attrs["tmd_mass"]),
            "stiffness": float(ds.attrs["tmd_stiffness"]),
            "damping": float(ds.attrs["tmd_damping"]),
            "em_damping": float(ds.attrs["em_damping"]),
        },  # fmt: skip
        "no_tmd": {
            n: [_num(v) for v in ds["settling_time_no_tmd"].values[p]] for p, n in enumerate(POSES)
        },  # fmt: skip
        "curves": curves,
        "reduction_range": [float(fin.min()), float(fin.max())] if fin.size else None,
    }


def lines(s: dict) -> list[str]:
    out = [f"  friction F_c {', '.join(f'{f:g}' for f in s['forces'])} N; sticks: stroke < "
           f"{s['stick_stroke']:g} m (*)"]  # fmt: skip
    for c in s["curves"]:
        cells = ", ".join(
            fmt(r, "", 3) + ("*" if st else "")
            for r, st in zip(c["reduction_percent"], c["sticks"], strict=True)
        )
        out.append(f"  {c['tmd']}, {c['pose']}, J {c['impulse']:g} N s: reduction (%) {cells}")
    if s["reduction_range"] is not None:
        lo, hi = s["reduction_range"]
        out.append(f"  reduction from {lo:.3g} % to {hi:.3g} %")
    return out


def applies(case: Case) -> tuple[str, str] | None:
    if case.extra_tmds:
        return (
            "tmd",
            "the friction study varies one TMD's friction, and there are several ([[tmd]])",
        )
    if case.model != "nonlinear":
        return (
            "model.kind",
            f'the friction study needs model.kind = "nonlinear", not "{case.model}"',
        )
    if case.tmd.kind not in TMDS:
        return "tmd.kind", (f'a "{case.tmd.kind}" TMD has no friction in its guide: the friction '
                            'study takes a "mechanical" or "electromagnetic" one')  # fmt: skip
    if not case.tmd.enabled:
        return "tmd.enabled", "the friction study takes the configured TMD's values; enable it"
    if case.excitation.kind != "impulse":
        return "excitation.kind", ('the friction study varies the impulse J: it needs '
                                   f'excitation.kind = "impulse", not "{case.excitation.kind}"')  # fmt: skip
    return None


# -- figures and report section ----------------------------------------
def _axes_grid(title: str):
    fig, axes = plt.subplots(len(POSES), len(TMDS), figsize=(11.0, 7.5), sharex=True,
                             sharey=True, layout="constrained", squeeze=False)  # fmt: skip
    fig.suptitle(title, fontsize=10)
    return fig, axes


def figures(ds) -> dict[str, Figure]:
    """``friction``: the reduction (%) against F_c (log axis; F_c = 0 as a dotted line)
    per impulse, one panel per TMD and pose, the points where the TMD sticks crossed and
    annotated; ``friction_stroke``: the TMD's late stroke against F_c, the sticking
    region (below ``stick_stroke``) hatched."""
    figs: dict[str, Figure] = {}
    f = np.asarray(ds["friction"].values, dtype=float)
    imp = np.asarray(ds["impulse"].values, dtype=float)
    pos = f > 0.0
    thr = float(ds.attrs["stick_stroke"])
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    with drawing("friction"):
        fig, axes = _axes_grid("Settling-time reduction against no TMD, with Coulomb friction "
                               "in the TMD's guide")  # fmt: skip
        for p, pose in enumerate(POSES):
            for a, tmd in enumerate(TMDS):
                ax = axes[p, a]
                for j, J in enumerate(imp):
                    c = colours[j % len(colours)]
                    red = ds["reduction_percent"].values[a, p, j]
                    st = ds["sticks"].values[a, p, j].astype(bool)
                    ax.plot(f[pos], red[pos], "o-", color=c, ms=4, label=f"J = {J:g} N s")
                    if (~pos).any():
                        ax.axhline(red[~pos][0], color=c, ls=":", lw=1.0)
                    m = st & pos
                    if m.any():
                        ax.plot(f[m], red[m], "x", color="k", ms=10, mew=2,
                                label="TMD sticks" if j == 0 else None)  # fmt: skip
                        ax.annotate("sticks", (f[m][0], red[m][0]), textcoords="offset points",
                                    xytext=(-10, 12), fontsize=7)  # fmt: skip
                ax.axhline(0.0, color="0.5", lw=0.8)
                ax.set_xscale("log")
                ax.grid(alpha=0.3, which="both")
                ax.set_title(f"{LABELS[tmd]}, {LABELS[pose]} ({ds['pose_x'].values[p]:g}, "
                             f"{ds['pose_y'].values[p]:g}) m", fontsize=9)  # fmt: skip
                if p == len(POSES) - 1:
                    ax.set_xlabel("friction force $F_c$ (N)")
                if a == 0:
                    ax.set_ylabel("reduction (%); dotted: $F_c$ = 0")
        handles, labels = axes[0, 0].get_legend_handles_labels()
        if handles:
            axes[0, 0].legend(fontsize=7, title=f"x: stroke < {thr:g} m", title_fontsize=7)
    figs["friction"] = fig
    with drawing("friction_stroke"):
        fig, axes = _axes_grid(f"The TMD's stroke from {STROKE_WINDOW / 2:g} to "
                               f"{STROKE_WINDOW:g} s (half range of $z_2 - z_1$)")  # fmt: skip
        for p, pose in enumerate(POSES):
            for a, tmd in enumerate(TMDS):
                ax = axes[p, a]
                for j, J in enumerate(imp):
                    s = ds["stroke"].values[a, p, j]
                    ax.plot(f[pos], s[pos], "o-", color=colours[j % len(colours)], ms=4,
                            label=f"J = {J:g} N s")  # fmt: skip
                ax.axhspan(1e-12, thr, facecolor="none", edgecolor="0.6", hatch="//",
                           label="sticks")  # fmt: skip
                ax.axhline(thr, color="0.3", lw=1.0)
                ax.set_xscale("log")
                ax.set_yscale("log")
                ax.grid(alpha=0.3, which="both")
                ax.set_title(f"{LABELS[tmd]}, {LABELS[pose]}", fontsize=9)
                if p == len(POSES) - 1:
                    ax.set_xlabel("friction force $F_c$ (N)")
                if a == 0:
                    ax.set_ylabel("stroke (m)")
        lo = np.nanmin(np.where(ds["stroke"].values > 0, ds["stroke"].values, np.nan))
        if np.isfinite(lo):
            axes[0, 0].set_ylim(bottom=min(lo, thr) / 3.0)
        axes[0, 0].legend(fontsize=7)
    figs["friction_stroke"] = fig
    return figs


def report(summary: dict) -> list[tuple]:
    """The friction study's section (``docs/friction.md``)."""
    t = summary["tmd"]
    forces = summary["forces"]
    cx, cy = summary["poses"]["corner"]
    rng = summary["reduction_range"]
    text = (
        f"The configured TMD (m_a {t['mass']:g} kg, k_a {fmt_num(t['stiffness'])} N/m) with "
        f"Coulomb friction F_c in its guide: mechanical (b_a {fmt_num(t['damping'])} N s/m) "
        f"and electromagnetic (the configured coil, b = {fmt_num(t['em_damping'])} N s/m "
        f"without friction), at the configured pose and the corner ({cx:g}, {cy:g}) m, "
        f"impulses {', '.join(f'{j:g}' for j in summary['impulses'])} N s; friction "
        f"regularised with v_eps = {summary['friction_velocity']:g} m/s. The reduction of "
        f"the settling time against no TMD goes from "
        f"{'-' if rng is None else fmt_num(rng[1])} % to "
        f"{'-' if rng is None else fmt_num(rng[0])} %; * : the TMD sticks (stroke from "
        f"{STROKE_WINDOW / 2:g} to {STROKE_WINDOW:g} s below {summary['stick_stroke']:g} m). "
        f"{summary['n_simulations']} simulations."
    )
    head = ["TMD", "pose", "J (N s)", *(f"F_c {f:g} N" for f in forces)]
    rows = [
        [c["tmd"], c["pose"], f"{c['impulse']:g}",
         *("-" if r is None else fmt_num(r, 3) + ("*" if st else "")
           for r, st in zip(c["reduction_percent"], c["sticks"], strict=True))]
        for c in summary["curves"]
    ]  # fmt: skip
    return [
        (
            "h2",
            "Friction in the TMD's guide: the reduction against the friction force and the impulse",
        ),
        ("p", text),
        ("table", head, rows),
    ]


STUDY = Study(
    name="friction",
    kernels=("nonlinear_em",),
    title="cdpr-tmd: friction in the TMD's guide",
    help="the settling-time reduction against the Coulomb friction in the TMD's guide and "
    "the impulse, at the configured pose and a corner, mechanical and electromagnetic TMD; "
    "where the TMD sticks",
    docs="docs/friction.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="friction.forces/friction.impulses",
    size_detail=lambda s: (
        f"(2 TMDs x 2 poses x {len(s.forces)} forces + 2 poses without a TMD) x "
        f"{len(s.impulses)} impulses"
    ),
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=figures,
    report=report,
    lines=lines,
    applies=applies,
    tiny=(
        "friction.forces=[0.0, 0.3]",
        "friction.impulses=[0.1]",
        "friction.friction_velocity=0.001",
    ),
)
