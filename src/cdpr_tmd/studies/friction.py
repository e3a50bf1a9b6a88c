"""Friction in the TMD's guide (``cdpr-tmd friction``, ``docs/friction.md``): the
settling-time reduction against the Coulomb friction force F_c and the impulse J, at
the configured pose and at a corner of the workspace, for the mechanical and the
electromagnetic TMD, with where the TMD sticks.

The mechanical TMD is the configured one (``tmd.mass``, ``stiffness``, ``damping``;
``tmd.friction > 0`` runs the ``nonlinear_em`` model with the coil off, ``F_c = 0`` the
paper's ``nonlinear`` model); the electromagnetic one has the configured coil
(``force_constant``, ``coil_resistance``, ``load_resistance``, ``inductance``) and the
configured mass and stiffness, its mechanical damping that of
:func:`~cdpr_tmd.studies.adaptive.em_base` (``tmd.damping`` when the configured TMD is
electromagnetic, else 0). Every simulation (the grid and the platform without a TMD)
is one batch of the study's :class:`~cdpr_tmd.studies.runner.Backend`.

**Sticking.** Once the force on the TMD's mass, spring plus inertia, stays below F_c
the TMD moves with the platform and stops damping it. The impulse always makes it slip
first (the platform starts at J / m_e, the TMD at rest: a slip of about
``m_a (J / m_e)^2 / (2 F_c)``), and a TMD that slips for a few cycles and then locks
damps little, so the measure is its relative motion late in the first seconds: the half
range of ``z2 - z1`` over ``[STROKE_WINDOW / 2, STROKE_WINDOW]`` (``stroke``, m, sampled
every :data:`STROKE_DT`). The TMD *sticks* where it is below ``friction.stick_stroke``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np
import xarray as xr

from cdpr_tmd.model.case import Case
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.systems.out_of_plane_em import ACCOUNTS
from cdpr_tmd.studies.adaptive import em_base
from cdpr_tmd.studies.runner import LOCAL, Backend, case_key, study_key
from cdpr_tmd.studies.store import Schema, provenance
from cdpr_tmd.studies.sweep import STATUS_ATTRS

#: The TMDs of the study.
TMDS = ("mechanical", "electromagnetic")
#: The poses of the study: the configured one and the workspace corner farthest from it.
POSES = ("centre", "corner")
#: End of the window over which the TMD's relative motion is sampled, s (its largest
#: stroke comes within the first beat of the two modes, about 1.5 s at the paper's case).
STROKE_WINDOW = 5.0
#: Sampling step of the relative motion, s (about 350 samples per period of the paper's
#: platform: the sampled extremes are within 5e-5 relative of the true ones).
STROKE_DT = 1e-3

#: What a friction results file holds (checked on every open).
SCHEMA = Schema(
    {
        **dict.fromkeys(
            ("settling_time", "status", "reduction_percent", "stroke", "sticks",
             "peak_stroke", "friction_loss"),
            ("tmd", "pose", "impulse", "friction"),
        ),
        "settling_time_no_tmd": ("pose", "impulse"),
        "pose_x": ("pose",),
        "pose_y": ("pose",),
        "natural_frequency": ("pose",),
        "friction": ("friction",),
        "impulse": ("impulse",),
    },
    ("stick_stroke", "friction_velocity", "tmd_mass", "tmd_stiffness", "tmd_damping",
     "em_damping", "n_simulations"),
)  # fmt: skip


def corner_pose(case: Case, xs: Sequence[float], ys: Sequence[float]) -> tuple[float, float]:
    """The corner of the ``[workspace]`` extent (``xs``, ``ys``: its two x and two y
    ends, m) farthest from the configured pose (the first in x, then y order on a tie)."""
    corners = [(float(x), float(y)) for x in xs for y in ys]
    d = [math.hypot(x - case.x, y - case.y) for x, y in corners]
    return corners[int(np.argmax(d))]


def study_tmds(case: Case, friction_velocity: float) -> list[Case]:
    """The two TMD bases (:data:`TMDS`) of ``case``, no schedule, the friction
    regularisation ``friction_velocity`` (m/s)."""
    t = dataclasses.replace(case.tmd, enabled=True, schedule="",
                            friction_velocity=float(friction_velocity))  # fmt: skip
    mech = case.replace(tmd=dataclasses.replace(t, kind="mechanical"))
    return [mech, em_base(case.replace(tmd=t), t.stiffness)]


def friction_cases(
    case: Case,
    forces: Sequence[float],
    impulses: Sequence[float],
    poses: Sequence[tuple[float, float]],
    friction_velocity: float,
) -> list[Case]:
    """The grid's cases in (tmd, pose, impulse, friction) order (C order of the results'
    dimensions), then the platform without a TMD in (pose, impulse) order."""
    out = []
    for base in study_tmds(case, friction_velocity):
        for x, y in poses:
            at = base.at_pose(x, y)
            for j in impulses:
                e = dataclasses.replace(at.excitation, impulse=float(j))
                for f in forces:
                    out.append(at.replace(excitation=e,
                                          tmd=dataclasses.replace(at.tmd, friction=float(f))))  # fmt: skip
    for x, y in poses:
        at = case.at_pose(x, y).without_tmd()
        for j in impulses:
            out.append(at.replace(excitation=dataclasses.replace(at.excitation, impulse=float(j))))
    return out


def relative_motion(cases: Sequence[Case]) -> np.ndarray:
    """``z2 - z1`` of each case sampled every :data:`STROKE_DT` on ``[0,
    STROKE_WINDOW]``, m, shape (n, samples) (one compiled call per model,
    :func:`~cdpr_tmd.numerics.engine.sample_batch`, each run ending at
    ``STROKE_WINDOW``)."""
    from cdpr_tmd.numerics.engine import sample_batch

    t = np.linspace(0.0, STROKE_WINDOW, int(round(STROKE_WINDOW / STROKE_DT)) + 1)
    out = np.full((len(cases), t.size), np.nan)
    cases = [c.replace(solver=dataclasses.replace(c.solver, t_max=STROKE_WINDOW)) for c in cases]
    kinds = [c.system_kind for c in cases]
    for kind in dict.fromkeys(kinds):
        idx = [i for i, k in enumerate(kinds) if k == kind]
        y = sample_batch([cases[i] for i in idx], t)
        out[idx] = y[:, :, 2] - y[:, :, 0]
    return out


def strokes(rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(stroke, peak_stroke)``, m, shape (n,) each, of sampled relative motions
    ``rel`` (n, samples every :data:`STROKE_DT` from 0 to :data:`STROKE_WINDOW`): half
    the range over the window's second half, and the largest |z2 - z1| over all of it."""
    late = rel[:, rel.shape[1] // 2 :]
    return 0.5 * (late.max(axis=1) - late.min(axis=1)), np.abs(rel).max(axis=1)


def friction_key(case: Case, forces, impulses, poses, stick_stroke: float,
                 friction_velocity: float, toml: str) -> str:  # fmt: skip
    """The study key: its inputs and the engine's source."""
    return study_key("friction", toml, case_key(case), np.asarray(forces, dtype=float),
                     np.asarray(impulses, dtype=float), np.asarray(poses, dtype=float),
                     float(stick_stroke), float(friction_velocity), STROKE_WINDOW, STROKE_DT)  # fmt: skip


def run_friction_study(
    case: Case,
    forces: Sequence[float],
    impulses: Sequence[float],
    corner: tuple[float, float],
    *,
    stick_stroke: float,
    friction_velocity: float,
    key: str = "",
    config_toml: str = "",
    created: str = "",
    progress: Callable[[int], None] | None = None,
    backend: Backend = LOCAL,
) -> xr.Dataset:
    """The friction study (``"friction"``).

    Parameters
    ----------
    case : Case
        The configured case (its pose: ``centre``; its TMD's mass, stiffness, damping and
        coil).
    forces : sequence of float
        Coulomb friction forces F_c, N (>= 0; 0 is the frictionless model).
    impulses : sequence of float
        Impulses J, N s (> 0).
    corner : (float, float)
        The second pose, m.
    stick_stroke : float
        The TMD sticks where its relative motion's half range late in the window is below
        this, m.
    friction_velocity : float
        The friction's regularisation velocity v_eps, m/s.
    key, config_toml, created : str
        Provenance.
    progress : callable, optional
        ``progress(n)`` after simulations.
    backend : Backend
        Where the simulations run (the strokes are sampled here).

    Returns
    -------
    xarray.Dataset
        Over (``tmd``, ``pose``, ``impulse``, ``friction``): ``settling_time`` (s, NaN if
        not settled), ``status``, ``reduction_percent`` (against no TMD at the pose and
        impulse), ``stroke`` (m, module docstring), ``peak_stroke`` (m), ``sticks`` (1
        where ``stroke < stick_stroke``), ``friction_loss`` (J, the friction's work up
        to the end of the run); ``settling_time_no_tmd`` over (pose, impulse); the poses
        (``pose_x``, ``pose_y`` m) and their linearised ``natural_frequency`` (rad/s).
    """
    forces = np.asarray(forces, dtype=float)
    impulses = np.asarray(impulses, dtype=float)
    poses = [(case.x, case.y), (float(corner[0]), float(corner[1]))]
    cases = friction_cases(case, forces, impulses, poses, friction_velocity)
    res = backend(cases, progress=progress)
    shape = (len(TMDS), len(poses), impulses.size, forces.size)
    n = int(np.prod(shape))
    lps = [linear_parameters(case.at_pose(x, y).without_tmd()) for x, y in poses]
    omega = np.array([math.sqrt(lp.k_e / lp.m_e) for lp in lps])
    stroke, peak_stroke = strokes(relative_motion(cases[:n]))
    if progress is not None:
        progress(n)
    ts = np.asarray(res.settling_time[:n], dtype=float).reshape(shape)
    t0 = np.asarray(res.settling_time[n:], dtype=float).reshape(len(poses), impulses.size)
    loss = np.array([fs[ACCOUNTS[2]] if c.system_kind == "nonlinear_em" else 0.0
                     for c, fs in zip(cases[:n], res.final_state[:n], strict=True)])  # fmt: skip
    stroke = stroke.reshape(shape)
    dims = ("tmd", "pose", "impulse", "friction")
    data = {
        "settling_time": (dims, ts, {"units": "s", "long_name": "settling time (NaN: not settled)"}),
        "status": (dims, np.asarray(res.status[:n]).astype(np.int32).reshape(shape), STATUS_ATTRS),
        "reduction_percent": (dims, 100.0 * (1.0 - ts / t0[None, :, :, None]),
                              {"units": "%", "long_name": "settling time reduction against no TMD"}),
        "stroke": (dims, stroke, {"units": "m", "long_name": "half range of z2 - z1 from "
                                  f"{STROKE_WINDOW / 2:g} to {STROKE_WINDOW:g} s"}),
        "peak_stroke": (dims, peak_stroke.reshape(shape), {
            "units": "m", "long_name": f"largest |z2 - z1| up to {STROKE_WINDOW:g} s"}),
        "sticks": (dims, (stroke < stick_stroke).astype(np.int8),
                   {"long_name": "1: the TMD sticks (stroke < stick_stroke)"}),
        "friction_loss": (dims, loss.reshape(shape),
                          {"units": "J", "long_name": "energy dissipated by friction up to t_end"}),
        "settling_time_no_tmd": (("pose", "impulse"), t0, {"units": "s"}),
        "pose_x": ("pose", np.array([p[0] for p in poses]), {"units": "m"}),
        "pose_y": ("pose", np.array([p[1] for p in poses]), {"units": "m"}),
        "natural_frequency": ("pose", omega, {"units": "rad/s",
                                              "long_name": "linearised platform, no TMD"}),
    }  # fmt: skip
    em = study_tmds(case, friction_velocity)[1].tmd
    return xr.Dataset(
        data,
        coords={
            "tmd": list(TMDS),
            "pose": list(POSES),
            "impulse": ("impulse", impulses, {"units": "N s", "long_name": "impulse J"}),
            "friction": ("friction", forces, {"units": "N", "long_name": "Coulomb friction F_c"}),
        },
        attrs={
            **provenance("friction", key, config_toml, created),
            "stick_stroke": float(stick_stroke),
            "friction_velocity": float(friction_velocity),
            "tmd_mass": float(case.tmd.mass),
            "tmd_stiffness": float(case.tmd.stiffness),
            "tmd_damping": float(case.tmd.damping),
            "em_damping": float(em.damping + em.coil_damping),
            "n_simulations": len(cases),
        },
    )


__all__ = [
    "POSES",
    "SCHEMA",
    "STROKE_DT",
    "STROKE_WINDOW",
    "TMDS",
    "corner_pose",
    "friction_cases",
    "friction_key",
    "relative_motion",
    "run_friction_study",
    "strokes",
]
