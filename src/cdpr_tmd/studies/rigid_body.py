"""The rigid-body study (issue 21): over a pose grid, the rigid platform
(``model.kind = "rigid_body"``) against the paper's 1-DOF model, without and with the
TMD; the lowest out-of-plane frequency; where on the platform the TMD should sit; and
how the answers move with the assumed inertia (``docs/rigid_body.md``).

At every pose:

* the lowest out-of-plane frequency of the rigid platform (the linearised modes at the
  equilibrium tensions, :func:`~cdpr_tmd.model.rigid_platform.out_of_plane_modes`),
  of the 3-DOF model (``sqrt(sum T_i / l0_i / m_e)``) and of the 1-DOF model (equal
  pretension), each with the inertia scaled by :data:`INERTIA_SCALES`;
* the settling time of z1 with the rigid platform and with the 1-DOF model, without the
  TMD and with it, for each placement of :data:`PLACEMENTS` (the configured TMD at the
  centre; the same TMD at the middle of the platform's +x edge; two TMDs of half its
  mass, stiffness and damping at the middle of the +x and -x edges: the same frequency
  and damping ratio), and the centre placement with the inertia scaled.

The settling times come from two :func:`~cdpr_tmd.numerics.engine.simulate_batch`
calls (the rigid ones and the 1-DOF ones).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import xarray as xr

from cdpr_tmd.model.case import Case
from cdpr_tmd.model.params import TMD
from cdpr_tmd.model.rigid_platform import out_of_plane_modes
from cdpr_tmd.model.systems.rigid_body import KIND as RIGID_BODY_KIND
from cdpr_tmd.numerics.engine import NOT_SETTLED, SETTLED
from cdpr_tmd.numerics.status import O_LAST_REENTRY, O_SETTLING, O_STATUS
from cdpr_tmd.studies.runner import LOCAL, Backend, case_key, study_key
from cdpr_tmd.studies.store import Schema, provenance
from cdpr_tmd.studies.sweep import STATUS_ATTRS
from cdpr_tmd.studies.workspace import farthest_corner, map_statistics

#: What a rigidbody results file holds (checked on every open).
SCHEMA = Schema(
    {
        **dict.fromkeys(
            [f"frequency_{m}" for m in ("rigid_third", "rigid_x1", "rigid_x3", "3dof", "1dof")]
            + [
                f"{v}_{run}"
                for v in ("settling_time", "status")
                for run in (
                    "rigid_no_tmd",
                    "rigid_centre",
                    "rigid_offset",
                    "rigid_two",
                    "rigid_centre_third",
                    "rigid_centre_x3",
                    "1dof_no_tmd",
                    "1dof_tmd",
                )  # fmt: skip
            ],
            ("y", "x"),
        ),
        "x": ("x",),
        "y": ("y",),
    },
    (
        "tmd_mass",
        "tmd_stiffness",
        "tmd_damping",
        "inertia_x",
        "inertia_y",
        "inertia_z",
        "rotational_damping",
        "n_simulations",
    ),  # fmt: skip
)

#: TMD placements: name -> long name.
PLACEMENTS = {
    "centre": "the TMD at the platform centre",
    "offset": "the TMD at the middle of the platform's +x edge",
    "two": "two TMDs of half the mass at the middle of the +x and -x edges",
}
#: Factors on the platform's inertia (``robot.inertia``, or the thin plate).
INERTIA_SCALES = (1.0 / 3.0, 1.0, 3.0)
#: Variable suffixes of the inertia scales.
SCALE_LABELS = ("third", "x1", "x3")
#: Simulations per pose: rigid (no TMD, three placements, two other inertias), 1-DOF x 2.
PER_POSE = 8
#: Relative difference of the settling time (rigid body against the 1-DOF model, the
#: same TMD) within which the study says the paper's 1-DOF model holds at a pose.
HOLDS_WITHIN = 0.05


def placement_tmds(case: Case, name: str) -> list[TMD]:
    """The TMDs of placement ``name`` built from ``case.tmd`` (enabled)."""
    t = case.tmd if case.tmd.enabled else dataclasses.replace(case.tmd, enabled=True)
    ax, _ = case.robot.platform_size()
    if name == "centre":
        return [dataclasses.replace(t, position=(0.0, 0.0))]
    if name == "offset":
        return [dataclasses.replace(t, position=(ax / 2.0, 0.0))]
    half = dataclasses.replace(
        t, mass=t.mass / 2, stiffness=t.stiffness / 2, damping=t.damping / 2
    )
    return [dataclasses.replace(half, position=(s * ax / 2.0, 0.0)) for s in (1.0, -1.0)]


def settling_or_last_reentry(raw: np.ndarray) -> np.ndarray:
    """Per result row (columns ``O_*``): the settling time (s) if the energy certified
    it; else, for a simulation that reached ``t_max`` inside the band, its last
    re-entry into the band (z1 stayed in it from then to ``t_max``: the rigid body's
    nearly undamped tilt keeps the energy above the band energy, so no certificate
    comes; ``docs/rigid_body.md``); NaN otherwise."""
    status = raw[:, O_STATUS]
    return np.where(
        status == SETTLED,
        raw[:, O_SETTLING],
        np.where(status == NOT_SETTLED, raw[:, O_LAST_REENTRY], np.nan),
    )


def rigid_body_key(case: Case, xs: np.ndarray, ys: np.ndarray, config_toml: str) -> str:
    """The study key of a rigid-body study (hash of its inputs and the engine)."""
    return study_key("rigidbody", config_toml, case_key(case), xs, ys)


def rigid_case(case: Case) -> Case:
    """``case`` as the rigid-body model with one mechanical TMD (a ConfigError if that
    model cannot take it)."""
    base = case.with_tmds(case.tmds[:1] or [dataclasses.replace(case.tmd, enabled=True)])
    return base.replace(model=RIGID_BODY_KIND)


def run_rigid_body_study(
    case: Case,
    xs: np.ndarray,
    ys: np.ndarray,
    *,
    config_toml: str = "",
    created: str = "",
    progress: Callable[[int], None] | None = None,
    backend: Backend = LOCAL,
) -> xr.Dataset:
    """The rigid-body study over the pose grid ``xs`` x ``ys`` (m; study
    ``"rigidbody"``).

    Returns
    -------
    xarray.Dataset
        Over (y, x): ``frequency_rigid_<scale>`` (rad/s, the lowest out-of-plane mode,
        scale in :data:`SCALE_LABELS`), ``frequency_3dof``, ``frequency_1dof``;
        ``settling_time_rigid_no_tmd``, ``settling_time_rigid_<placement>`` (s,
        :func:`settling_or_last_reentry`: status 1 marks a time that is not certified),
        ``settling_time_rigid_centre_<scale>`` for the other two scales,
        ``settling_time_1dof_no_tmd``, ``settling_time_1dof_tmd``, and a ``status_``
        variable for each settling time.
    """
    xs = np.asarray(xs, dtype=float)
    ys = np.asarray(ys, dtype=float)
    rigid = rigid_case(case)
    inertia = rigid.platform_inertia
    poses = [(float(x), float(y)) for y in ys for x in xs]
    shape = (ys.size, xs.size)
    dims = ("y", "x")
    data: dict = {}
    at = [rigid.at_pose(x, y) for x, y in poses]  # refuses an infeasible pose (names it)
    scaled = {
        lab: [c.replace(inertia=tuple(float(v) for v in s * inertia)) for c in at]
        for s, lab in zip(INERTIA_SCALES, SCALE_LABELS, strict=True)
    }
    for lab, cases in scaled.items():
        f = [out_of_plane_modes(c)[0]["frequency_rad_s"] for c in cases]
        data[f"frequency_rigid_{lab}"] = (
            dims, np.reshape(f, shape),
            {"units": "rad/s", "long_name": f"lowest out-of-plane mode, rigid body, inertia {lab}"},
        )  # fmt: skip
    f3 = [c.replace(model="translational_3dof").natural_frequency() for c in at]
    f1 = [c.replace(model="nonlinear").with_tmds(c.tmds).natural_frequency() for c in at]
    data["frequency_3dof"] = (dims, np.reshape(f3, shape),
                              {"units": "rad/s", "long_name": "3-DOF model's frequency"})  # fmt: skip
    data["frequency_1dof"] = (dims, np.reshape(f1, shape),
                              {"units": "rad/s", "long_name": "1-DOF model's frequency"})  # fmt: skip
    runs: list[tuple[str, str, list[Case]]] = [
        ("rigid_no_tmd", "rigid body, no TMD", [c.without_tmd() for c in at])
    ]
    for name, what in PLACEMENTS.items():
        runs.append((f"rigid_{name}", f"rigid body, {what}",
                     [c.with_tmds(placement_tmds(c, name)) for c in at]))  # fmt: skip
    for lab in ("third", "x3"):
        runs.append((f"rigid_centre_{lab}", f"rigid body, TMD at the centre, inertia {lab}",
                     scaled[lab]))  # fmt: skip
    one = [c.replace(model="nonlinear") for c in at]
    runs += [("1dof_no_tmd", "1-DOF model, no TMD", [c.without_tmd() for c in one]),
             ("1dof_tmd", "1-DOF model, TMD", one)]  # fmt: skip
    n = len(poses)
    for group in (runs[:-2], runs[-2:]):
        batch = backend([c for _, _, cs in group for c in cs])
        for j, (label, what, _) in enumerate(group):
            part = slice(j * n, (j + 1) * n)
            data[f"settling_time_{label}"] = (
                dims, settling_or_last_reentry(batch.raw[part]).reshape(shape),
                {"units": "s", "long_name": f"settling time of z1, {what}"},
            )  # fmt: skip
            data[f"status_{label}"] = (
                dims, batch.raw[part, O_STATUS].astype(np.int32).reshape(shape), STATUS_ATTRS,
            )  # fmt: skip
        if progress is not None:
            progress(len(group) * n)
    key = rigid_body_key(case, xs, ys, config_toml)
    return xr.Dataset(
        data,
        coords={
            "x": ("x", xs, {"units": "m", "long_name": "platform x"}),
            "y": ("y", ys, {"units": "m", "long_name": "platform y"}),
        },
        attrs={
            **provenance("rigidbody", key, config_toml, created),
            "tmd_mass": rigid.tmd.mass,
            "tmd_stiffness": rigid.tmd.stiffness,
            "tmd_damping": rigid.tmd.damping,
            "inertia_x": float(inertia[0]),
            "inertia_y": float(inertia[1]),
            "inertia_z": float(inertia[2]),
            "rotational_damping": rigid.rotational_damping,
            "n_simulations": PER_POSE * n,
        },
    )


def holds(ds: xr.Dataset, rigid: str, one_dof: str, within: float = HOLDS_WITHIN) -> dict:
    """Where the 1-DOF model's settling time (variable ``settling_time_<one_dof>``) is
    within ``within`` (relative) of the rigid body's (``settling_time_<rigid>``), over
    the pose grid, JSON-ready: ``within`` (the tolerance), ``n_within`` and ``n_poses``
    (poses where both have a time), ``largest`` (the largest relative difference, and
    ``largest_at`` [x, y] m), ``farthest_within`` (the largest distance from the frame
    centre, m, of a pose within it) and ``nearest_outside`` (the smallest distance of a
    pose beyond it, m; None if none is): inside ``nearest_outside`` it holds at every
    grid pose."""
    x, y = ds["x"].values, ds["y"].values
    rel = np.abs(ds[f"settling_time_{rigid}"].values / ds[f"settling_time_{one_dof}"].values - 1)
    r = np.hypot(x[None, :], y[:, None])
    fin = np.isfinite(rel)
    ok = fin & (rel <= within)
    out_r = r[fin & ~ok]
    iy, ix = np.unravel_index(np.nanargmax(np.where(fin, rel, np.nan)), rel.shape) if fin.any() else (0, 0)  # fmt: skip
    return {
        "within": within,
        "n_within": int(np.count_nonzero(ok)),
        "n_poses": int(np.count_nonzero(fin)),
        "largest": float(rel[iy, ix]) if fin.any() else None,
        "largest_at": [float(x[ix]), float(y[iy])],
        "farthest_within": float(r[ok].max()) if ok.any() else None,
        "nearest_outside": float(out_r.min()) if out_r.size else None,
    }


def rigid_body_summary(ds: xr.Dataset) -> dict:
    """The study's numbers (JSON-ready, NaN as None): per settling-time variable the
    worst, mean, where and unsettled count (:func:`~cdpr_tmd.studies.workspace.map_statistics`;
    the values at the grid pose nearest the centre and at the corner farthest from it)
    and ``not_certified`` (the poses whose time is a last re-entry before ``t_max``,
    status 1: :func:`settling_or_last_reentry`); the frequency maps' range; the best
    placement (smallest worst settling time); the rigid body / 1-DOF ratios of the
    settling times with the TMD at the centre and of the lowest frequencies (rigid body
    over the 3-DOF model); and ``holds`` (:func:`holds`, without the TMD and with it at
    the centre)."""
    x, y = ds["x"].values, ds["y"].values
    out: dict = {"settling_time": {}, "frequency": {}}
    for name in ds.data_vars:
        if name.startswith("settling_time_"):
            run = name[len("settling_time_") :]
            st = map_statistics(ds[name].values, x, y, (0.0, 0.0), farthest_corner(x, y, 0.0, 0.0))
            t, status = ds[name].values, ds[f"status_{run}"].values
            st["not_certified"] = int(np.count_nonzero(np.isfinite(t) & (status == NOT_SETTLED)))
            out["settling_time"][run] = st
        elif name.startswith("frequency_"):
            a = np.asarray(ds[name].values, dtype=float)
            out["frequency"][name[len("frequency_"):]] = {
                "min": float(np.nanmin(a)), "max": float(np.nanmax(a)), "mean": float(np.nanmean(a)),
            }  # fmt: skip
    worst = {p: out["settling_time"][f"rigid_{p}"]["worst"] for p in PLACEMENTS}
    ok = {p: w for p, w in worst.items() if w is not None}
    out["best_placement"] = min(ok, key=ok.get) if ok else None
    r = ds["settling_time_rigid_centre"].values / ds["settling_time_1dof_tmd"].values
    fin = np.isfinite(r)
    out["ratio_rigid_over_1dof_tmd"] = (
        {"min": float(np.min(r[fin])), "max": float(np.max(r[fin]))} if fin.any() else None
    )
    f = ds["frequency_rigid_x1"].values / ds["frequency_3dof"].values
    out["frequency_ratio_rigid_over_3dof"] = {
        "min": float(np.nanmin(f)),
        "max": float(np.nanmax(f)),
    }
    out["holds"] = {"no_tmd": holds(ds, "rigid_no_tmd", "1dof_no_tmd"),
                    "tmd": holds(ds, "rigid_centre", "1dof_tmd")}  # fmt: skip
    return out


__all__ = ["HOLDS_WITHIN", "INERTIA_SCALES", "PER_POSE", "holds", "PLACEMENTS", "placement_tmds", "rigid_body_key",
           "rigid_body_summary", "rigid_case", "run_rigid_body_study"]  # fmt: skip
