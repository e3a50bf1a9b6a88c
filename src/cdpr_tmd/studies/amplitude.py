"""Amplitude dependence: the platform's backbone curve and the optimum TMD against the
impulse size.

The cables harden with the displacement (Fig. 6): expanding one cable's force
``(k (L - l0) + pt) z / L`` with ``L = sqrt(l0^2 + z^2)`` gives
``pt z / l0 + (k / (2 l0^2) - pt / (2 l0^3)) z^3 + O(z^5)``, so the platform's free
oscillation gets faster with its amplitude.  :func:`backbone` measures that frequency
from the nonlinear model itself (no TMD, no damping: a conservative oscillator), from
the zero crossings of a sampled trajectory; :func:`harmonic_balance_frequency` is the
first-order (Duffing) estimate ``w(A)^2 = (k1 + 3/4 k3 A^2) / m_e``; the small-amplitude
limit of both is the linear ``sqrt(k_e / m_e)`` (eqs. 15-16).  :func:`optimum_against_impulse`
finds the TMD stiffness (and damping) of shortest settling time at each impulse by a
grid search, each impulse's grid in one batch.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np
import xarray as xr

from cdpr_tmd.model.case import Case
from cdpr_tmd.model.linear import den_hartog
from cdpr_tmd.model.params import Excitation, LinearLaw
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.reference import PAPER_OPT_STIFFNESS
from cdpr_tmd.studies.runner import LOCAL, Backend, case_key, study_key
from cdpr_tmd.studies.store import Schema, provenance

#: What an amplitude results file holds (checked on every open).
SCHEMA = Schema(
    {
        "backbone_amplitude": ("backbone",),
        "backbone_frequency": ("backbone",),
        "impulse": ("impulse",),
        "optimum_stiffness": ("impulse",),
        "settling_time": ("impulse", "tmd_damping", "tmd_stiffness"),
    },
    ("linear_frequency", "platform_mass", "tmd_mass", "den_hartog_stiffness"),
)

#: Samples per linear period of the backbone trajectories.
SAMPLES_PER_PERIOD = 400


def conservative(case: Case) -> Case:
    """``case`` without TMD and without any damping (air and cables): eq. (12) with
    b_r = 0 and b_c = 0."""
    return case.without_tmd().replace(
        air_damping=0.0, damping=LinearLaw.constant(0.0, "no damping", "cable.damping")
    )


def cubic_stiffness(case: Case) -> tuple[float, float]:
    """The linear and cubic coefficients of the restoring force at the pose,
    ``F(z) = k1 z + k3 z^3 + O(z^5)``: ``k1 = sum(pt / l0)`` (N/m) and
    ``k3 = sum(k / (2 l0^2) - pt / (2 l0^3))`` (N/m^3)."""
    c = case.cables()
    l0, k, pt = c.rest_lengths, c.stiffness, c.pretension
    return float(np.sum(pt / l0)), float(np.sum(k / (2 * l0**2) - pt / (2 * l0**3)))


def harmonic_balance_frequency(case: Case, amplitude: np.ndarray) -> np.ndarray:
    """First-order harmonic balance of ``m_e z'' + k1 z + k3 z^3 = 0``:
    ``sqrt((k1 + 3/4 k3 A^2) / m_e)`` (rad/s) at amplitude(s) ``A`` (m)."""
    k1, k3 = cubic_stiffness(case)
    a = np.asarray(amplitude, dtype=float)
    return np.sqrt((k1 + 0.75 * k3 * a**2) / case.platform_mass)


def free_frequency(t: np.ndarray, z: np.ndarray) -> float:
    """Angular frequency (rad/s) of a sampled free oscillation from its zero crossings:
    ``pi (n - 1) / (t_n - t_1)`` over the ``n`` sign changes after the first sample
    (linear interpolation between samples; at a crossing of an odd restoring force
    z'' = 0, so the interpolation error is of third order).  NaN with fewer than 3."""
    t = np.asarray(t, dtype=float)
    z = np.asarray(z, dtype=float)
    ok = np.isfinite(z)
    t, z = t[ok], z[ok]
    s = z[1:-1] * z[2:]
    i = np.nonzero(s < 0)[0] + 1
    if i.size < 3:
        return math.nan
    tc = t[i] - z[i] * (t[i + 1] - t[i]) / (z[i + 1] - z[i])
    return math.pi * (tc.size - 1) / (tc[-1] - tc[0])


def backbone(
    case: Case, impulses: Sequence[float], periods: int = 20,
    progress: Callable[[int], None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The backbone curve: free-oscillation frequency against amplitude.

    Parameters
    ----------
    case : Case
        Pose, cables, platform (made :func:`conservative`).
    impulses : sequence of float
        Impulses J (N s); each gives one amplitude.
    periods : int
        Linear periods simulated per impulse.

    Returns
    -------
    amplitude : ndarray
        Largest |z1| of each free oscillation, m.
    frequency : ndarray
        Its angular frequency (rad/s, :func:`free_frequency`).
    """
    base = conservative(case)
    w0 = base.natural_frequency()
    horizon = periods * 2 * math.pi / w0
    t = np.linspace(0.0, horizon, periods * SAMPLES_PER_PERIOD + 1)
    amp, freq = [], []
    for j in impulses:
        c = base.replace(
            excitation=Excitation("impulse", float(j)),
            solver=dataclasses.replace(base.solver, t_max=horizon),
        )
        traj = simulate(c, t_eval=t).trajectory
        amp.append(float(np.nanmax(np.abs(traj.z1))))
        freq.append(free_frequency(t, traj.z1))
        if progress is not None:
            progress(1)
    return np.asarray(amp), np.asarray(freq)


def optimum_against_impulse(
    case: Case, impulses: Sequence[float], stiffness: np.ndarray, dampings: np.ndarray,
    progress: Callable[[int], None] | None = None, backend: Backend = LOCAL,
) -> dict:  # fmt: skip
    """Settling time over (b_a, k_a) at ``case``'s TMD mass, for each impulse.

    Parameters
    ----------
    case : Case
        The configured case (its TMD mass and damping are used; the impulse replaced).
    impulses : sequence of float
        J, N s.
    stiffness : ndarray
        k_a grid, N/m.
    dampings : ndarray
        b_a grid, N s/m; the configured ``tmd.damping`` is put first.
    backend : Backend
        Where each impulse's batch runs (:class:`~cdpr_tmd.studies.runner.Backend`).

    Returns
    -------
    dict
        ``damping`` (N s/m, the configured one first), ``settling_time`` (impulse,
        damping, stiffness; s, NaN if not settled), ``no_tmd_settling_time`` and
        ``no_tmd_peak`` (impulse; s, m), ``optimum_stiffness`` (impulse; at the
        configured b_a, N/m), ``joint_stiffness`` / ``joint_damping`` (impulse; the
        best over the whole grid), ``n_simulations``.
    """
    b = np.concatenate([[case.tmd.damping], np.asarray(dampings, dtype=float)])
    k = np.asarray(stiffness, dtype=float)
    n_j = len(impulses)
    ts = np.full((n_j, b.size, k.size), np.nan)
    t0 = np.full(n_j, np.nan)
    p0 = np.full(n_j, np.nan)
    n = 0
    for i, j in enumerate(impulses):
        c = case.replace(excitation=Excitation("impulse", float(j)))
        cases = [c.without_tmd()] + [c.with_tmd(stiffness=kk, damping=bb) for bb in b for kk in k]
        res = backend(cases)
        n += len(cases)
        if progress is not None:
            progress(len(cases))
        t0[i], p0[i] = res.settling_time[0], res.peak[0]
        ts[i] = res.settling_time[1:].reshape(b.size, k.size)
    inf = np.where(np.isfinite(ts), ts, np.inf)
    opt_k = np.where(np.isfinite(inf[:, 0].min(axis=1)), k[np.argmin(inf[:, 0], axis=1)], np.nan)
    flat = inf.reshape(n_j, -1)
    jb, jk = np.unravel_index(np.argmin(flat, axis=1), (b.size, k.size))
    ok = np.isfinite(flat.min(axis=1))
    return {
        "damping": b,
        "settling_time": ts,
        "no_tmd_settling_time": t0,
        "no_tmd_peak": p0,
        "optimum_stiffness": opt_k,
        "joint_stiffness": np.where(ok, k[jk], np.nan),
        "joint_damping": np.where(ok, b[jb], np.nan),
        "n_simulations": n,
    }


def crossing(x: np.ndarray, y: np.ndarray, level: float) -> float:
    """The first ``x`` where ``y`` (sampled at increasing ``x``) reaches ``level``, by
    linear interpolation (in ln x when x > 0); NaN if it never does."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    for i in range(x.size - 1):
        y0, y1 = y[i], y[i + 1]
        if not (np.isfinite(y0) and np.isfinite(y1)):
            continue
        if (y0 - level) * (y1 - level) <= 0 and y0 != y1:
            f = (level - y0) / (y1 - y0)
            if x[i] > 0 and x[i + 1] > 0:
                return float(math.exp(math.log(x[i]) + f * (math.log(x[i + 1]) - math.log(x[i]))))
            return float(x[i] + f * (x[i + 1] - x[i]))
    return math.nan


def amplitude_key(case: Case, axes: dict, config_toml: str) -> str:
    return study_key(
        "amplitude", config_toml, case_key(case), axes["impulses"], axes["backbone_impulses"],
        axes["stiffness"], axes["damping"], int(axes["periods"]),
    )  # fmt: skip


def run_amplitude_study(
    case: Case, axes: dict, *, config_toml: str = "", created: str = "",
    progress: Callable[[int], None] | None = None, backend: Backend = LOCAL,
) -> xr.Dataset:  # fmt: skip
    """The backbone curve and the optimum TMD against the impulse, as one results
    dataset (study ``"amplitude"``); ``axes`` from
    :func:`cdpr_tmd.config.grids.amplitude_axes`.

    Returns
    -------
    xarray.Dataset
        ``backbone_impulse`` (N s), ``backbone_amplitude`` (m), ``backbone_frequency``
        and ``harmonic_balance_frequency`` (rad/s) over ``backbone``; over ``impulse``:
        ``optimum_stiffness``, ``joint_stiffness`` (N/m), ``joint_damping`` (N s/m),
        ``no_tmd_settling_time`` (s), ``no_tmd_peak`` (m), ``peak_frequency`` (the
        backbone's at that peak, rad/s), ``den_hartog_at_peak`` (Den Hartog's k_a for the
        platform stiffened to m_e w(peak)^2, N/m); ``settling_time`` (impulse,
        tmd_damping, tmd_stiffness); attributes: ``linear_frequency`` (rad/s),
        ``den_hartog_stiffness`` / ``den_hartog_damping`` (linear), the cubic
        coefficients, the TMD mass, ``paper_stiffness_impulse`` (where the optimum
        k_a first reaches 22.6 N/m, N s, NaN if never) and
        ``paper_stiffness_amplitude`` (the backbone amplitude whose frequency Den
        Hartog would tune to 22.6 N/m, m, NaN if beyond the curve).
    """
    amp, freq = backbone(case, axes["backbone_impulses"], axes["periods"], progress)
    hb = harmonic_balance_frequency(case, amp)
    opt = optimum_against_impulse(case, axes["impulses"], axes["stiffness"], axes["damping"],
                                  progress, backend)  # fmt: skip
    me = case.platform_mass
    ma = case.tmd.mass
    k1, k3 = cubic_stiffness(case)
    w0 = case.natural_frequency()
    dh = den_hartog(me, k1, ma)
    w_at_peak = np.interp(opt["no_tmd_peak"], amp, freq, left=np.nan, right=np.nan)
    dh_peak = np.array(
        [den_hartog(me, me * w * w, ma).stiffness if np.isfinite(w) else np.nan for w in w_at_peak]
    )
    # The platform frequency for which Den Hartog's tuning is the paper's 22.6 N/m:
    # k_a = m_a (f w_e)^2 with f = 1 / (1 + mu).
    w_needed = math.sqrt(PAPER_OPT_STIFFNESS / ma) * (1 + ma / me)
    key = amplitude_key(case, axes, config_toml)
    return xr.Dataset(
        {
            "backbone_impulse": ("backbone", np.asarray(axes["backbone_impulses"]), {"units": "N s"}),
            "backbone_amplitude": ("backbone", amp, {"units": "m", "long_name": "peak |z1|"}),
            "backbone_frequency": ("backbone", freq, {"units": "rad/s",
                                   "long_name": "free-oscillation frequency (zero crossings)"}),
            "harmonic_balance_frequency": ("backbone", hb, {"units": "rad/s"}),
            "optimum_stiffness": ("impulse", opt["optimum_stiffness"], {"units": "N/m",
                                  "long_name": "best k_a at the configured b_a"}),
            "joint_stiffness": ("impulse", opt["joint_stiffness"], {"units": "N/m"}),
            "joint_damping": ("impulse", opt["joint_damping"], {"units": "N s/m"}),
            "no_tmd_settling_time": ("impulse", opt["no_tmd_settling_time"], {"units": "s"}),
            "no_tmd_peak": ("impulse", opt["no_tmd_peak"], {"units": "m"}),
            "peak_frequency": ("impulse", w_at_peak, {"units": "rad/s"}),
            "den_hartog_at_peak": ("impulse", dh_peak, {"units": "N/m"}),
            "settling_time": (("impulse", "tmd_damping", "tmd_stiffness"), opt["settling_time"],
                              {"units": "s", "long_name": "settling time (NaN: not settled)"}),
        },
        coords={
            "impulse": ("impulse", np.asarray(axes["impulses"], dtype=float), {"units": "N s"}),
            "tmd_damping": ("tmd_damping", opt["damping"], {"units": "N s/m",
                            "long_name": "b_a (the configured one first)"}),
            "tmd_stiffness": ("tmd_stiffness", np.asarray(axes["stiffness"]), {"units": "N/m"}),
        },
        attrs={
            **provenance("amplitude", key, config_toml, created),
            "pose_x": case.x,
            "pose_y": case.y,
            "platform_mass": me,
            "tmd_mass": ma,
            "configured_tmd_damping": case.tmd.damping,
            "linear_frequency": w0,
            "linear_stiffness": k1,
            "cubic_stiffness": k3,
            "den_hartog_stiffness": dh.stiffness,
            "den_hartog_damping": dh.damping,
            "paper_stiffness": PAPER_OPT_STIFFNESS,
            "paper_stiffness_frequency": w_needed,
            "paper_stiffness_amplitude": crossing(amp, freq, w_needed),
            "paper_stiffness_impulse": crossing(
                np.asarray(axes["impulses"], dtype=float), opt["optimum_stiffness"],
                PAPER_OPT_STIFFNESS,
            ),
            "n_simulations": opt["n_simulations"] + amp.size,
        },
    )  # fmt: skip
