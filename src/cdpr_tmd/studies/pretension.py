"""The pretension study: what raising the cable pretension (the alternative the paper's
introduction discusses) buys against a TMD.

At each cable pretension ``pt`` (the same on every cable) of a list, at the configured
pose: the settling time without a TMD; with the configured TMD (its k_a and b_a kept,
so detuned as the platform stiffens with ``pt``); and with the TMD of the configured
mass re-optimised for that pretension (k_a and b_a by the grid refinement of
:func:`cdpr_tmd.studies.linear.tuning_search`, in a box around the closed-form tunings
of the linearised platform at that pretension, with the configured TMD as a candidate:
the re-optimised TMD is never slower than the configured one).  What it costs: the static tension
each cable's actuator holds (``pt``; their sum) and the largest dynamic tension of the
response, ``pt + k (L(z_peak) - l0)`` for the most stretched cable at the peak
displacement (the damper's contribution is zero at the peak, where z1' = 0).

Every simulation goes through :func:`cdpr_tmd.numerics.engine.simulate_batch`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import xarray as xr

from cdpr_tmd.model.case import Case
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.tunings import closed_form_tunings
from cdpr_tmd.studies.linear import search_box, tuning_search
from cdpr_tmd.studies.runner import LOCAL, Backend, case_key, study_key
from cdpr_tmd.studies.store import Schema, provenance
from cdpr_tmd.studies.sweep import STATUS_ATTRS

#: What a pretension results file holds (checked on every open).
SCHEMA = Schema(
    {
        **dict.fromkeys(
            (
                "settling_time_no_tmd",
                "settling_time_tmd",
                "settling_time_optimum",
                "status_no_tmd",
                "status_tmd",
                "status_optimum",
                "optimum_stiffness",
                "optimum_damping",
                "optimum_at_edge",
                "natural_frequency",
                "static_tension_sum",
                "peak_tension_no_tmd",
                "peak_tension_optimum",
                "pretension",
            ),
            ("pretension",),
        ),  # fmt: skip
    },
    ("pose_x", "pose_y", "tmd_mass", "tmd_stiffness", "tmd_damping", "n_simulations"),
)  # fmt: skip


def pretension_key(case: Case, values: np.ndarray, search: tuple[int, int], config_toml: str):
    """The study key of a pretension study (hash of its inputs and the engine)."""
    return study_key("pretension", config_toml, case_key(case), values, np.asarray(search))


def peak_tension(case: Case, z_peak: float) -> float:
    """The largest cable tension (N) at out-of-plane displacement ``z_peak`` (m):
    ``max_i pt_i + k_i (sqrt(l0_i^2 + z^2) - l0_i)`` (spring part, eq. 7)."""
    cs = case.cables()
    l0 = cs.rest_lengths
    stretch = z_peak * z_peak / (np.sqrt(l0 * l0 + z_peak * z_peak) + l0)
    return float(np.max(cs.pretension + cs.stiffness * stretch))


def run_pretension_study(
    case: Case,
    values: Sequence[float],
    *,
    points: int = 7,
    rounds: int = 3,
    config_toml: str = "",
    created: str = "",
    progress: Callable[[int], None] | None = None,
    backend: Backend = LOCAL,
) -> xr.Dataset:
    """The pretension study at ``case``'s pose (study ``"pretension"``).

    Parameters
    ----------
    case : Case
        Pose, robot, laws, TMD (its mass is kept; its k_a, b_a are the "configured
        TMD"), excitation, settling, solver.
    values : sequence of float
        Cable pretensions, N (> 0), applied to every cable.
    points, rounds : int
        Grid points per axis and rounds of the TMD re-optimisation.

    Returns
    -------
    xarray.Dataset
        Over ``pretension`` (N): ``settling_time_no_tmd``, ``settling_time_tmd`` (the
        configured TMD), ``settling_time_optimum`` (s, NaN if not settled), their
        ``status_*``; ``optimum_stiffness`` (N/m), ``optimum_damping`` (N s/m),
        ``optimum_at_edge``; ``natural_frequency`` (rad/s, linearised);
        ``static_tension_sum`` (N, the actuators' static load); ``peak_tension_no_tmd``
        and ``peak_tension_optimum`` (N, the largest cable tension of the response).
    """
    pts = np.asarray(values, dtype=float)
    cases = [case.replace(pretension=float(p)) for p in pts]
    base = backend([c.without_tmd() for c in cases] + list(cases))
    n = pts.size
    m_a = case.tmd.mass
    boxes = []
    for c in cases:
        lp = linear_parameters(c)
        boxes.append(search_box(closed_form_tunings(lp.m_e, lp.k_e, m_a)))
    # The configured TMD competes (its settling time is known): the re-optimised TMD is
    # never slower than the configured one, even where the box misses it.
    ts_cfg = base.settling_time[n:]
    known = [[(case.tmd.stiffness, case.tmd.damping, float(t))] for t in ts_cfg]
    if progress is not None:
        progress(2 * n)
    # One search per pretension (each case differs in its cables, not only its TMD).
    opt = []
    for c, box, kn in zip(cases, boxes, known, strict=True):
        res, _ = tuning_search(c, [m_a], [box], points=points, rounds=rounds, known=[kn],
                               progress=progress, executor=backend.executor,
                               chunk_size=backend.chunk_size)  # fmt: skip
        opt.append(res[0])
    best = backend(
        [
            c.with_tmd(mass=m_a, stiffness=o.stiffness, damping=o.damping)
            if np.isfinite(o.settling_time)
            else c
            for c, o in zip(cases, opt, strict=True)
        ]
    )
    no, tmd = base.raw[:n], base.raw[n:]
    ts_no, ts_tmd = base.settling_time[:n], base.settling_time[n:]
    peaks_no, peaks_best = base.peak[:n], best.peak
    key = pretension_key(case, pts, (points, rounds), config_toml)
    st = lambda raw: raw[:, 0].astype(np.int32)  # noqa: E731  (column O_STATUS)
    return xr.Dataset(
        {
            "settling_time_no_tmd": ("pretension", ts_no, {"units": "s"}),
            "settling_time_tmd": ("pretension", ts_tmd,
                                  {"units": "s", "long_name": "with the configured TMD"}),
            "settling_time_optimum": ("pretension", best.settling_time,
                                      {"units": "s", "long_name": "with the re-optimised TMD"}),
            "status_no_tmd": ("pretension", st(no), STATUS_ATTRS),
            "status_tmd": ("pretension", st(tmd), STATUS_ATTRS),
            "status_optimum": ("pretension", st(best.raw), STATUS_ATTRS),
            "optimum_stiffness": ("pretension", [o.stiffness for o in opt], {"units": "N/m"}),
            "optimum_damping": ("pretension", [o.damping for o in opt], {"units": "N s/m"}),
            "optimum_at_edge": ("pretension", [o.at_edge for o in opt]),
            "natural_frequency": ("pretension",
                                  [linear_parameters(c).natural_frequency() for c in cases],
                                  {"units": "rad/s", "long_name": "sqrt(k_e / m_e)"}),
            "static_tension_sum": ("pretension", [float(np.sum(c.pretension)) for c in cases],
                                   {"units": "N", "long_name": "sum of the cables' static tensions"}),
            "peak_tension_no_tmd": ("pretension",
                                    [peak_tension(c, z) for c, z in zip(cases, peaks_no, strict=True)],
                                    {"units": "N", "long_name": "largest cable tension, no TMD"}),
            "peak_tension_optimum": ("pretension",
                                     [peak_tension(c, z) for c, z in zip(cases, peaks_best, strict=True)],
                                     {"units": "N", "long_name": "largest cable tension, re-optimised TMD"}),
        },
        coords={"pretension": ("pretension", pts, {"units": "N", "long_name": "cable pretension"})},
        attrs={
            **provenance("pretension", key, config_toml, created),
            "pose_x": case.x,
            "pose_y": case.y,
            "tmd_mass": m_a,
            "tmd_stiffness": case.tmd.stiffness,
            "tmd_damping": case.tmd.damping,
            "n_cables": case.robot.n_cables,
            "search_points": points,
            "search_rounds": rounds,
            "n_simulations": 3 * n + rounds * points * points * n,
        },
    )  # fmt: skip
