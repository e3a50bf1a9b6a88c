"""The 3-DOF study (``cdpr-tmd platform3dof``, ``docs/platform_3dof.md``): over the
``[workspace]`` pose grid, the 3-DOF platform's in-plane motion after an out-of-plane
impulse and its settling time against the 1-DOF model, without and with the TMD."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import platform3dof_sampling, platform3dof_study_size, workspace_axes
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import plot_platform3dof
from cdpr_tmd.output.report import platform3dof_blocks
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
    """From ``[workspace]`` and ``[platform3dof]``; a TMD the 3-DOF model cannot take is
    refused (ConfigError naming ``tmd.kind``)."""
    three_dof_case(r.case)
    xs, ys = workspace_axes(r.raw)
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


STUDY = Study(
    name="platform3dof",
    title="cdpr-tmd: the 3-DOF translational platform against the 1-DOF model",
    help="over the workspace grid, the 3-DOF platform (x, y, z) against the 1-DOF model: "
    "in-plane motion and settling-time differences, without and with the TMD",
    docs="docs/platform_3dof.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="workspace.nx/workspace.ny",
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=plot_platform3dof,
    report=platform3dof_blocks,
    lines=lines,
    applies=applies,
    tiny=("workspace.nx=2", "workspace.ny=2", "platform3dof.n_samples=501"),
)
