"""The 3-DOF study (issue 9 item 3): over a pose grid, what the platform's in-plane
freedom changes in the response to an out-of-plane impulse (``docs/platform_3dof.md``).

At every pose, without and with the TMD:

* the settling time of z1 with the 3-DOF platform (``model.kind =
  "translational_3dof"``: x, y, z on the cables, tensions of the in-plane static
  equilibrium), with the paper's 1-DOF model (equal pretension ``pt`` in every cable),
  and with the 1-DOF model given the 3-DOF model's equilibrium tensions as its
  pretensions.  The difference 3-DOF - 1-DOF splits into the tension distribution's
  share (1-DOF at the equilibrium tensions - 1-DOF) and the in-plane motion's share
  (3-DOF - 1-DOF at the equilibrium tensions);
* the largest in-plane displacement |x1|, |y1| of the 3-DOF response, sampled on the
  dense output over the first ``window`` seconds (where it peaks: it follows z1^2).

The settling times come from three :func:`~cdpr_tmd.numerics.engine.simulate_batch`
calls over the grid, the in-plane motion from sampled
:func:`~cdpr_tmd.numerics.engine.sample_batch` calls (:func:`inplane_peaks_batch`; the
same samples as one sampled :func:`~cdpr_tmd.numerics.engine.simulate` per pose and
TMD setting, :func:`inplane_peaks`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
import xarray as xr

from cdpr_tmd.model.case import Case
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.model.tensions import equilibrium_tensions
from cdpr_tmd.numerics.engine import O_PEAK, O_STATUS, sample_batch, simulate
from cdpr_tmd.studies.runner import LOCAL, Backend, case_key, study_key
from cdpr_tmd.studies.store import Schema, provenance
from cdpr_tmd.studies.sweep import STATUS_ATTRS

#: What a platform3dof results file holds (checked on every open).
SCHEMA = Schema(
    {
        **dict.fromkeys(
            [
                f"{v}_{tl}"
                for tl in ("no_tmd", "tmd")
                for v in (
                    "settling_time_3dof",
                    "settling_time_1dof",
                    "settling_time_1dof_eq",
                    "status_3dof",
                    "status_1dof",
                    "status_1dof_eq",
                    "difference",
                    "difference_tension",
                    "difference_inplane",
                    "inplane_x",
                    "inplane_y",
                    "inplane_ratio",
                    "peak_3dof",
                )
            ]
            + ["tension_min", "tension_max"],
            ("y", "x"),
        ),
        "x": ("x",),
        "y": ("y",),
    },
    (
        "tmd_mass",
        "tmd_stiffness",
        "tmd_damping",
        "tension_minimum",
        "window",
        "n_samples",
        "mirror_symmetric",
        "n_simulations",
    ),
)  # fmt: skip

KIND = "translational_3dof"
#: The three models of the study: variable suffix -> long name.
MODELS = {
    "3dof": "3-DOF platform (x, y, z), equilibrium tensions",
    "1dof": "1-DOF model (eqs. 17-18), equal pretension",
    "1dof_eq": "1-DOF model at the 3-DOF equilibrium tensions",
}


def platform3dof_key(
    case: Case, xs: np.ndarray, ys: np.ndarray, sampling: tuple[float, int], config_toml: str
) -> str:
    """The study key of a 3-DOF study (hash of its inputs and the engine)."""
    return study_key("platform3dof", config_toml, case_key(case), xs, ys, np.asarray(sampling))


def inplane_peaks(case: Case, window: float, n_samples: int) -> tuple[float, float, float]:
    """``(max |x1|, max |y1|, max |z1|)`` (m) of ``case``'s 3-DOF response sampled at
    ``n_samples`` times over ``[0, window]`` (s)."""
    short = case.replace(solver=dataclasses.replace(case.solver, t_max=float(window)))
    traj = simulate(short, t_eval=np.linspace(0.0, float(window), int(n_samples))).trajectory
    return (
        float(np.max(np.abs(traj.x1))),
        float(np.max(np.abs(traj.y1))),
        float(np.max(np.abs(traj.z1))),
    )


#: Cases per sampled batch of :func:`inplane_peaks_batch` (bounds the samples' memory).
SAMPLE_CHUNK = 128


def inplane_peaks_batch(cases: Sequence[Case], window: float, n_samples: int) -> np.ndarray:
    """:func:`inplane_peaks` of each of ``cases`` (one model), shape (n, 3) (m): the same
    samples (each simulation alone in the kernel, results identical for every lane count
    and batch), from :func:`~cdpr_tmd.numerics.engine.sample_batch` calls of at most
    :data:`SAMPLE_CHUNK` cases instead of one :func:`~cdpr_tmd.numerics.engine.simulate`
    per case."""
    t_eval = np.linspace(0.0, float(window), int(n_samples))
    short = [c.replace(solver=dataclasses.replace(c.solver, t_max=float(window))) for c in cases]
    out = np.empty((len(short), 3))
    states = get_system(short[0].system_kind).states if short else ()
    cols = [states.index(n) for n in ("x1", "y1", "z1")] if short else []
    for i in range(0, len(short), SAMPLE_CHUNK):
        y = sample_batch(short[i : i + SAMPLE_CHUNK], t_eval)
        out[i : i + SAMPLE_CHUNK] = np.max(np.abs(y[:, :, cols]), axis=1)
    return out


def three_dof_case(case: Case) -> Case:
    """``case`` with its TMD enabled, on the 3-DOF model (a ConfigError if that model
    cannot take it, e.g. an electromagnetic TMD)."""
    with_tmd = case if case.tmd.enabled else case.with_tmd()
    return with_tmd.replace(model=KIND)


def run_platform3dof_study(
    case: Case,
    xs: np.ndarray,
    ys: np.ndarray,
    *,
    window: float = 3.0,
    n_samples: int = 3001,
    config_toml: str = "",
    created: str = "",
    progress: Callable[[int], None] | None = None,
    backend: Backend = LOCAL,
) -> xr.Dataset:
    """The 3-DOF study over the pose grid ``xs`` x ``ys`` (study ``"platform3dof"``).

    Parameters
    ----------
    case : Case
        Robot, laws, TMD (enabled or not: both settings are run), excitation, settling,
        solver, ``tension_min``; its pose and ``model`` are replaced.
    xs, ys : ndarray
        Platform x and y, m.
    window : float
        Sampling window of the in-plane motion, s.
    n_samples : int
        Samples over the window.
    backend : Backend
        Where the settling-time batches run (:class:`~cdpr_tmd.studies.runner.Backend`;
        the sampled in-plane responses, one per pose, run here).

    Returns
    -------
    xarray.Dataset
        Over (y, x): ``settling_time_<model>_<tmd>`` (s, NaN if not settled) and
        ``status_<model>_<tmd>`` for the models of :data:`MODELS` and ``tmd`` in
        (``no_tmd``, ``tmd``); ``difference_<tmd>`` = 3-DOF - 1-DOF (s),
        ``difference_tension_<tmd>`` = 1-DOF at the equilibrium tensions - 1-DOF and
        ``difference_inplane_<tmd>`` = 3-DOF - 1-DOF at the equilibrium tensions;
        ``inplane_x_<tmd>``, ``inplane_y_<tmd>`` (m, largest |x1|, |y1| over the
        window), ``inplane_ratio_<tmd>`` (largest in-plane over largest |z1|);
        ``peak_3dof_<tmd>`` (m); ``tension_min``, ``tension_max`` (N, the equilibrium
        tensions' extremes).
    """
    xs = np.asarray(xs, dtype=float)
    ys = np.asarray(ys, dtype=float)
    three = three_dof_case(case)
    poses = [(float(x), float(y)) for y in ys for x in xs]  # p = iy * nx + ix
    n = len(poses)
    shape = (ys.size, xs.size)
    c3 = [three.at_pose(x, y) for x, y in poses]  # refuses an infeasible pose (names it)
    tensions = [equilibrium_tensions(c).tensions for c in c3]
    c1 = [c.replace(model="nonlinear") for c in c3]
    ceq = [
        c.replace(pretension=tuple(float(v) for v in t)) for c, t in zip(c1, tensions, strict=True)
    ]
    settings = (("no_tmd", lambda c: c.without_tmd()), ("tmd", lambda c: c))
    data: dict = {}
    dims = ("y", "x")
    # The 3-DOF cases of each setting, built once (the settling runs and the samples).
    c3_of = {tl: [f(c) for c in c3] for tl, f in settings}
    for label, cases in (("3dof", c3), ("1dof", c1), ("1dof_eq", ceq)):
        batch = backend(
            [c for tl, _ in settings for c in c3_of[tl]]
            if label == "3dof"
            else [f(c) for _, f in settings for c in cases]
        )
        if progress is not None:
            progress(2 * n)
        for j, (tl, _) in enumerate(settings):
            part = slice(j * n, (j + 1) * n)
            ts = batch.settling_time[part].reshape(shape)
            data[f"settling_time_{label}_{tl}"] = (
                dims, ts, {"units": "s", "long_name": f"settling time of z1, {MODELS[label]}"
                           f" ({tl.replace('_', ' ')})"},
            )  # fmt: skip
            data[f"status_{label}_{tl}"] = (
                dims, batch.raw[part, O_STATUS].astype(np.int32).reshape(shape), STATUS_ATTRS,
            )  # fmt: skip
            if label == "3dof":
                data[f"peak_3dof_{tl}"] = (
                    dims, batch.raw[part, O_PEAK].reshape(shape), {"units": "m"},
                )  # fmt: skip
    for tl, _ in settings:
        t3 = data[f"settling_time_3dof_{tl}"][1]
        t1 = data[f"settling_time_1dof_{tl}"][1]
        te = data[f"settling_time_1dof_eq_{tl}"][1]
        for name, val, what in (
            ("difference", t3 - t1, "3-DOF - 1-DOF"),
            ("difference_tension", te - t1, "1-DOF at the equilibrium tensions - 1-DOF"),
            ("difference_inplane", t3 - te, "3-DOF - 1-DOF at the equilibrium tensions"),
        ):
            data[f"{name}_{tl}"] = (dims, val, {"units": "s", "long_name": f"settling time {what}"
                                                f" ({tl.replace('_', ' ')})"})  # fmt: skip
        peaks = inplane_peaks_batch(c3_of[tl], window, n_samples)
        if progress is not None:
            progress(n)
        for k, axis in enumerate(("x", "y")):
            data[f"inplane_{axis}_{tl}"] = (
                dims, peaks[:, k].reshape(shape),
                {"units": "m", "long_name": f"largest |{axis}1| over the window ({tl})"},
            )  # fmt: skip
        ratio = np.maximum(peaks[:, 0], peaks[:, 1]) / peaks[:, 2]
        data[f"inplane_ratio_{tl}"] = (
            dims, ratio.reshape(shape),
            {"units": "", "long_name": f"largest in-plane / largest |z1| ({tl})"},
        )  # fmt: skip
    tens = np.array(tensions)
    data["tension_min"] = (dims, tens.min(axis=1).reshape(shape), {"units": "N"})
    data["tension_max"] = (dims, tens.max(axis=1).reshape(shape), {"units": "N"})
    key = platform3dof_key(case, xs, ys, (window, n_samples), config_toml)
    return xr.Dataset(
        data,
        coords={
            "x": ("x", xs, {"units": "m", "long_name": "platform x"}),
            "y": ("y", ys, {"units": "m", "long_name": "platform y"}),
        },
        attrs={
            **provenance("platform3dof", key, config_toml, created),
            "tmd_mass": three.tmd.mass,
            "tmd_stiffness": three.tmd.stiffness,
            "tmd_damping": three.tmd.damping,
            "tension_minimum": case.tension_min,
            "window": float(window),
            "n_samples": int(n_samples),
            "mirror_symmetric": int(case.robot.mirror_symmetric(case.pretension)),
            "n_simulations": 8 * n,
        },
    )


def platform3dof_summary(ds: xr.Dataset) -> dict:
    """The study's numbers (JSON-ready, NaN as None): per TMD setting, the largest
    in-plane displacement and where, the in-plane / out-of-plane ratio, and the
    settling-time differences (largest |difference| and where, mean), and the centre's
    agreement when the grid holds (0, 0)."""

    def num(v) -> float | None:
        v = float(v)
        return v if np.isfinite(v) else None

    x, y = ds["x"].values, ds["y"].values
    out: dict = {}
    for tl in ("no_tmd", "tmd"):
        row: dict = {}
        for var in ("inplane_x", "inplane_y", "inplane_ratio", "difference",
                    "difference_tension", "difference_inplane"):  # fmt: skip
            a = np.asarray(ds[f"{var}_{tl}"].values, dtype=float)
            ok = np.isfinite(a)
            if not ok.any():
                row[var] = {"max_abs": None, "at": None, "mean": None}
                continue
            iy, ix = np.unravel_index(np.nanargmax(np.abs(np.where(ok, a, np.nan))), a.shape)
            row[var] = {
                "max_abs": num(abs(a[iy, ix])),
                "value": num(a[iy, ix]),
                "at": [float(x[ix]), float(y[iy])],
                "mean": num(np.nanmean(a)),
            }
        for m in MODELS:
            a = np.asarray(ds[f"settling_time_{m}_{tl}"].values, dtype=float)
            row[f"settling_time_{m}_mean"] = num(np.nanmean(a)) if np.isfinite(a).any() else None
        cx, cy = np.flatnonzero(np.isclose(x, 0.0)), np.flatnonzero(np.isclose(y, 0.0))
        if cx.size and cy.size:
            row["centre"] = {
                m: num(ds[f"settling_time_{m}_{tl}"].values[cy[0], cx[0]]) for m in MODELS
            }
        out[tl] = row
    return out


__all__ = ["MODELS", "inplane_peaks", "platform3dof_key", "platform3dof_summary",
           "run_platform3dof_study"]  # fmt: skip
