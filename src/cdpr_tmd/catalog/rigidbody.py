"""The platform as a rigid body (``cdpr-tmd rigidbody``, ``docs/rigid_body.md``): over
its own pose grid (``rigidbody.nx`` x ``rigidbody.ny`` over the ``[workspace]`` extent),
the rigid platform against the 1-DOF model without and with the TMD, its lowest
out-of-plane frequency, the TMD's placement and the assumed inertia.  One of
``reproduce``'s studies beyond the paper: the built-in 5 x 5 grid with
``rigidbody.t_max`` keeps its cost small (the 25 x 25 workspace grid took about 20
minutes on a 2-core machine)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import study_pose_axes
from cdpr_tmd.config.keys import KEYS
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import drawing, finite_or_nan, grid_map, plt, status_masks
from cdpr_tmd.output.report import fmt_num
from cdpr_tmd.output.text import fmt
from cdpr_tmd.studies.rigid_body import (
    PER_POSE,
    SCHEMA,
    rigid_body_key,
    rigid_body_summary,
    rigid_case,
    run_rigid_body_study,
)


@dataclass(frozen=True)
class RigidBodySettings:
    """The study's inputs: the case (its solver's ``t_max`` already
    ``rigidbody.t_max``), the pose axes (m) and the configuration text."""

    case: Case
    xs: tuple[float, ...]
    ys: tuple[float, ...]
    toml: str

    @property
    def size(self) -> int:
        """``PER_POSE`` simulations per pose."""
        return PER_POSE * len(self.xs) * len(self.ys)


def pose_axes(cfg: dict) -> tuple[np.ndarray, np.ndarray]:
    """The study's pose grid: ``rigidbody.nx`` x ``rigidbody.ny`` poses over the
    ``[workspace]`` extent (:func:`~cdpr_tmd.config.grids.study_pose_axes`)."""
    return study_pose_axes(cfg, "rigidbody")


def settings(r: Resolved) -> RigidBodySettings:
    """From ``[rigidbody]`` and the ``[workspace]`` extent; a TMD the rigid-body model
    cannot take is refused (naming its key)."""
    rigid_case(r.case)
    xs, ys = pose_axes(r.raw)
    t_max = KEYS["rigidbody.t_max"].check(r.raw["rigidbody"]["t_max"])
    case = r.case.replace(solver=dataclasses.replace(r.case.solver, t_max=t_max))
    return RigidBodySettings(case, tuple(map(float, xs)), tuple(map(float, ys)), r.toml)


def applies(case: Case) -> tuple[str, str] | None:
    """Why the rigid-body model cannot run the configured case (the key and the reason:
    an electromagnetic TMD, or a robot whose equilibrium tensions leave a moment on the
    platform), or None."""
    if case.tmd.electromagnetic:
        return "tmd.kind", "the rigid-body model takes mechanical TMDs only"
    try:
        rigid_case(case)
    except ConfigError as exc:
        return str(exc.key), exc.message
    return None


def key(s: RigidBodySettings) -> str:
    return rigid_body_key(s.case, np.asarray(s.xs), np.asarray(s.ys), s.toml)


def compute(s: RigidBodySettings, backend, progress):
    return run_rigid_body_study(s.case, np.asarray(s.xs), np.asarray(s.ys), config_toml=s.toml,
                                created=utc_now(), progress=progress, backend=backend)  # fmt: skip


def summarise(s: RigidBodySettings, ds) -> dict:
    """``x``, ``y`` (grid extents, m), ``n_poses`` and ``stats``
    (:func:`~cdpr_tmd.studies.rigid_body.rigid_body_summary`)."""
    return {
        "x": [s.xs[0], s.xs[-1]],
        "y": [s.ys[0], s.ys[-1]],
        "grid": [len(s.xs), len(s.ys)],
        "n_poses": len(s.xs) * len(s.ys),
        "t_max": s.case.solver.t_max,
        "stats": rigid_body_summary(ds),
    }


def lines(s: dict) -> list[str]:
    out = [f"  {name}: worst {fmt(r['worst'], ' s', 4)}, mean {fmt(r['mean'], ' s', 4)}, "
           f"{r['not_settled']} not settled, {r['not_certified']} not certified of {s['n_poses']}"
           for name, r in s["stats"]["settling_time"].items()]  # fmt: skip
    out.append(f"  best placement: {s['stats']['best_placement']}")
    return out


def _pct(v: float | None) -> str:
    return "n/a" if v is None else f"{100.0 * v:.3g} %"


def _dist(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.3g} m"


def holds_text(st: dict) -> str:
    """Where the paper's 1-DOF model holds and where it does not, in the study's numbers
    (``stats``: :func:`~cdpr_tmd.studies.rigid_body.rigid_body_summary`)."""
    no, tm = st["holds"]["no_tmd"], st["holds"]["tmd"]
    fr = st["frequency_ratio_rigid_over_3dof"]
    tol = _pct(tm["within"])
    inside = (
        f"at every grid pose within {_dist(tm['nearest_outside'])} of the frame centre (exclusive)"
        if tm["nearest_outside"] is not None
        else "at every grid pose"
    )
    where = tm["largest_at"]
    every = no["n_within"] == no["n_poses"]
    verdict = ("holds without a TMD" if every else
               f"holds without a TMD at {no['n_within']} of {no['n_poses']} poses") + (
        ", and with the TMD at every pose" if tm["n_within"] == tm["n_poses"]
        else ", and with the TMD only near the centre: not for workspace-level TMD design")  # fmt: skip
    return (
        f"Where the paper's 1-DOF model holds (settling time within {tol} of the rigid "
        f"body's): without a TMD at {no['n_within']} of {no['n_poses']} poses (largest "
        f"difference {_pct(no['largest'])}); with the TMD at the centre at {tm['n_within']} "
        f"of {tm['n_poses']} poses, {inside}. Where it does not: farther out, the heave "
        f"tilts the platform and the TMD no longer sees the 1-DOF structure; the largest "
        f"difference with the TMD is {_pct(tm['largest'])} at ({where[0]:g}, {where[1]:g}) m, "
        f"and the lowest out-of-plane frequency is {fr['min']:.3g} to {fr['max']:.3g} times "
        f"the 3-DOF model's. So on this grid the 1-DOF model {verdict}."
    )


# -- figures and report section ----------------------------------------
def figures(ds) -> dict[str, Figure]:
    """The rigid-body study (``rigidbody_maps`` -> figure, unsaved): over the pose grid,
    the lowest out-of-plane frequency of the rigid platform and its ratio to the 3-DOF
    model's, and the settling time of z1 without the TMD and with each placement
    (:func:`~cdpr_tmd.studies.rigid_body.settling_or_last_reentry`).  Poses without a
    value are hatched."""
    x, y = ds["x"].values, ds["y"].values
    panels = (
        ("frequency_rigid_x1", "lowest out-of-plane mode,\nrigid body (rad/s)", "viridis"),
        ("ratio", "rigid body / 3-DOF frequency", "viridis"),
        ("settling_time_rigid_no_tmd", "settling time, no TMD (s)", "magma"),
        ("settling_time_rigid_centre", "settling time,\nTMD at the centre (s)", "magma"),
        ("settling_time_rigid_offset", "settling time,\nTMD at the +x edge (s)", "magma"),
        ("settling_time_rigid_two", "settling time,\ntwo TMDs at the x edges (s)", "magma"),
    )  # fmt: skip
    with drawing("rigidbody_maps"):
        fig, axes = plt.subplots(2, 3, figsize=(14, 8.5), squeeze=False)
        for ax, (var, title, cmap) in zip(axes.flat, panels, strict=True):
            if var == "ratio":
                values = ds["frequency_rigid_x1"].values / ds["frequency_3dof"].values
            else:
                values = ds[var].values
            values = finite_or_nan(values)
            masks = status_masks(values)  # an uncertified time (status 1) is drawn too
            handles = grid_map(fig, ax, x, y, values, masks, cmap=cmap, label=title.replace("\n", " "),
                                empty="no pose settled")  # fmt: skip
            ax.set_aspect("equal")
            ax.set_xlabel("platform $x$ (m)")
            ax.set_ylabel("platform $y$ (m)")
            ax.set_title(title, fontsize=9)
            if handles:
                ax.legend(handles=handles, fontsize=6, loc="lower left")
        fig.suptitle("The platform as a rigid body (the paper's TMD)", fontsize=11)
        fig.tight_layout()
    return {"rigidbody_maps": fig}


def report(summary: dict) -> list[tuple]:
    """The rigid-body study's section (``cdpr-tmd rigidbody``; ``docs/rigid_body.md``):
    its numbers from the study's summary."""
    st = summary["stats"]
    ts, fr = st["settling_time"], st["frequency"]
    blocks: list[tuple] = [
        ("h2", "The platform as a rigid body against the 1-DOF model"),
        (
            "p",
            f"Pose grid x in [{summary['x'][0]:g}, {summary['x'][1]:g}] m, y in "
            f"[{summary['y'][0]:g}, {summary['y'][1]:g}] m ({summary['grid'][0]} x "
            f"{summary['grid'][1]} = {summary['n_poses']} poses, rigidbody.nx x "
            f"rigidbody.ny); {summary['n_simulations']} simulations of "
            f"{summary['t_max']:g} s (rigidbody.t_max). Settling times of z1 (s): worst "
            "over the grid (n/a if a pose did not settle), mean over the settled poses, at "
            "the centre and at the farthest corner. Where the rigid body's nearly undamped "
            "tilt (robot.rotational_damping = 0 by default) keeps the energy above the band "
            "energy up to rigidbody.t_max, the time is the last re-entry into the band "
            "before t_max: z1 stayed in the band from then to t_max, but the time is not "
            "certified (status 1 in the results file; counted as not certified).",
        ),
    ]
    rows = []
    for name, r in ts.items():
        rows.append([name, fmt_num(r["worst"]), fmt_num(r["mean"]), fmt_num(r["at_pose"]),
                     fmt_num(r["at_corner"]), str(r["not_settled"]), str(r["not_certified"])])  # fmt: skip
    blocks.append(("table", ["model / TMD", "worst", "mean", "centre", "corner", "not settled",
                             "not certified"], rows))  # fmt: skip
    blocks.append(
        ("table", ["lowest out-of-plane frequency (rad/s)", "min", "max", "mean"],
         [[n, fmt_num(r["min"]), fmt_num(r["max"]), fmt_num(r["mean"])] for n, r in fr.items()])
    )  # fmt: skip
    ratio = st.get("ratio_rigid_over_1dof_tmd")
    text = f"Best placement (smallest worst settling time): {st['best_placement'] or 'n/a'}."
    if ratio:
        text += (f" Settling time with the TMD at the centre, rigid body / 1-DOF model: "
                 f"{fmt_num(ratio['min'])} to {fmt_num(ratio['max'])} over the grid.")  # fmt: skip
    blocks.append(("p", text))
    blocks.append(("p", holds_text(st)))
    return blocks


STUDY = Study(
    name="rigidbody",
    kernels=("rigid_body",),
    title="cdpr-tmd: the platform as a rigid body",
    help="over its pose grid ([rigidbody]), the platform as a rigid body against the 1-DOF model: "
    "lowest out-of-plane frequency, settling times without and with the TMD, its "
    "placement and the assumed inertia",
    docs="docs/rigid_body.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="rigidbody.nx/rigidbody.ny",
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=figures,
    report=report,
    lines=lines,
    applies=applies,
    tiny=("rigidbody.nx=2", "rigidbody.ny=2", "rigidbody.t_max=40"),
)
