"""Fitting the model to a measured free response (``calibrate --measured FILE.csv``).

The measured platform displacement ``z1(t_i)`` (e.g. from a laser displacement sensor,
t = 0 at the impulse) is fitted by least squares on the sampled trajectory,
``min sum (z1_model(t_i) - z1_i)^2``, over the air damping b_r, the pretension (one
value for every cable), the TMD's stiffness and damping, and optionally its mass and
the impulse.  Each residual evaluation is one :func:`~cdpr_tmd.numerics.engine.simulate`
with ``t_eval`` at the measured times; :func:`scipy.optimize.least_squares` (trust region
reflective, in ln of each parameter so that every one stays positive) takes the
Jacobian by finite differences.  At the optimum the covariance of the ln-parameters is
``s^2 (J^T J)^-1`` with ``s^2 = RSS / (n - p)``; the 95 % confidence interval of a
parameter ``p`` is ``exp(ln p +- 1.96 sigma_ln)`` and its standard error ``p sigma_ln``
(the delta method).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from cdpr_tmd.errors import CdprTmdError
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.params import TMD, Excitation
from cdpr_tmd.numerics.engine import simulate

#: Header names accepted for the two columns (case-insensitive).
TIME_COLUMNS = ("t", "t_s", "time", "time_s")
Z1_COLUMNS = ("z1", "z1_m", "z", "z_m")
#: Largest measured file read, bytes.
MAX_CSV_BYTES = 50 << 20
#: Fitted parameter -> configuration key.
MEASURED_KEYS = {
    "air_damping": "robot.air_damping",
    "pretension": "robot.pretension",
    "tmd_stiffness": "tmd.stiffness",
    "tmd_damping": "tmd.damping",
    "tmd_mass": "tmd.mass",
    "impulse": "excitation.impulse",
}
UNITS = {
    "air_damping": "N s/m",
    "pretension": "N",
    "tmd_stiffness": "N/m",
    "tmd_damping": "N s/m",
    "tmd_mass": "kg",
    "impulse": "N s",
}
#: z-score of a two-sided 95 % interval.
Z95 = 1.959963984540054


class MeasuredFileError(CdprTmdError):
    """A measured-response CSV cannot be used (the message names the file and why)."""


def read_measured_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a measured response: a CSV with a header naming a time column (s; one of
    :data:`TIME_COLUMNS`) and a displacement column (m; one of :data:`Z1_COLUMNS`).

    Returns
    -------
    t, z1 : ndarray
        Times (s, strictly increasing, >= 0) and displacements (m), finite.

    Raises
    ------
    MeasuredFileError
        Naming the file and the problem: missing, unreadable, no header or a missing
        column, a non-number, NaN or infinity, non-monotonic or negative time, fewer
        than 10 rows.
    """
    p = Path(path)
    if not p.is_file():
        raise MeasuredFileError(f"{path}: no such file")
    if p.stat().st_size > MAX_CSV_BYTES:
        raise MeasuredFileError(f"{path}: larger than {MAX_CSV_BYTES >> 20} MiB")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise MeasuredFileError(f"{path}: cannot be read as UTF-8 text ({exc})") from None
    rows = [r for r in csv.reader(text.splitlines()) if r and any(c.strip() for c in r)]
    if not rows:
        raise MeasuredFileError(f"{path}: empty file (expected a header with time and z1)")
    head = [c.strip().lower() for c in rows[0]]
    it = next((head.index(n) for n in TIME_COLUMNS if n in head), None)
    iz = next((head.index(n) for n in Z1_COLUMNS if n in head), None)
    missing = [n for n, i in (("time (t_s)", it), ("z1 (z1_m)", iz)) if i is None]
    if missing:
        raise MeasuredFileError(
            f"{path}: missing column(s) {', '.join(missing)} in the header {rows[0]!r} "
            f"(accepted: {', '.join(TIME_COLUMNS)} and {', '.join(Z1_COLUMNS)})"
        )
    t, z = [], []
    for n, r in enumerate(rows[1:], start=2):
        try:
            tv, zv = float(r[it]), float(r[iz])
        except (IndexError, ValueError):
            raise MeasuredFileError(f"{path}: line {n}: not two numbers: {r!r}") from None
        if not (math.isfinite(tv) and math.isfinite(zv)):
            raise MeasuredFileError(f"{path}: line {n}: NaN or infinite value {r!r}")
        t.append(tv)
        z.append(zv)
    ta, za = np.asarray(t), np.asarray(z)
    if ta.size < 10:
        raise MeasuredFileError(f"{path}: {ta.size} samples; at least 10 are needed")
    if ta[0] < 0:
        raise MeasuredFileError(f"{path}: negative time {ta[0]:g} s (t = 0 is the impulse)")
    bad = np.nonzero(np.diff(ta) <= 0)[0]
    if bad.size:
        n = int(bad[0]) + 3  # header is line 1
        raise MeasuredFileError(
            f"{path}: time is not strictly increasing at line {n} "
            f"({ta[bad[0]]:g} s then {ta[bad[0] + 1]:g} s)"
        )
    return ta, za


@dataclass(frozen=True)
class MeasuredFit:
    """The least-squares fit of a measured free response.

    Attributes
    ----------
    names : tuple of str
        Fitted parameters (keys of :data:`MEASURED_KEYS`).
    estimate, standard_error, ci_low, ci_high : ndarray
        Per parameter, SI (:data:`UNITS`); the interval is 95 %.
    case : Case
        The fitted case.
    z1_fitted : ndarray
        The fitted model at the measured times, m.
    rms_residual : float
        sqrt(RSS / n), m.
    n_evaluations : int
        Simulations run (residual and Jacobian evaluations).
    correlation : ndarray
        Correlation matrix of the estimates (ln-parameters).
    """

    names: tuple[str, ...]
    estimate: np.ndarray
    standard_error: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    case: Case
    z1_fitted: np.ndarray
    rms_residual: float
    n_evaluations: int
    correlation: np.ndarray


def _with(case: Case, names: tuple[str, ...], values: np.ndarray) -> Case:
    v = dict(zip(names, (float(x) for x in values), strict=True))
    t = case.tmd
    return case.replace(
        air_damping=v.get("air_damping", case.air_damping),
        pretension=v.get("pretension", case.pretension),
        tmd=TMD(
            v.get("tmd_mass", t.mass),
            v.get("tmd_stiffness", t.stiffness),
            v.get("tmd_damping", t.damping),
            True,
        ),  # fmt: skip
        excitation=Excitation("impulse", v.get("impulse", case.excitation.impulse)),
    )


def fit_measured(
    case: Case,
    t: np.ndarray,
    z1: np.ndarray,
    *,
    fit_tmd_mass: bool = False,
    fit_impulse: bool = True,
    max_evaluations: int = 400,
) -> MeasuredFit:
    """Fit b_r, the pretension, k_a, b_a (and m_a, J) to a measured ``z1(t)``.

    Parameters
    ----------
    case : Case
        The starting point (its values of the fitted parameters) and everything kept
        fixed (geometry, cable laws, platform mass, solver); must have a TMD and an
        impulse excitation.
    t, z1 : ndarray
        Measured times (s, increasing) and displacements (m).
    fit_tmd_mass, fit_impulse : bool
        Also fit m_a and J.
    max_evaluations : int
        Most residual evaluations of the optimiser.

    Returns
    -------
    MeasuredFit
    """
    names = ["air_damping", "pretension", "tmd_stiffness", "tmd_damping"]
    if fit_tmd_mass:
        names.append("tmd_mass")
    if fit_impulse:
        names.append("impulse")
    names_t = tuple(names)
    base = case.with_tmd(enabled=True)
    if base.excitation.kind != "impulse":
        base = base.replace(excitation=Excitation("impulse", 1.0))
    pt0 = float(np.mean(base.pretension))
    start = {
        "air_damping": max(base.air_damping, 1e-4),
        "pretension": pt0,
        "tmd_stiffness": max(base.tmd.stiffness, 1e-3),
        "tmd_damping": max(base.tmd.damping, 1e-4),
        "tmd_mass": base.tmd.mass,
        "impulse": base.excitation.impulse,
    }
    x0 = np.log([start[n] for n in names_t])
    t = np.asarray(t, dtype=float)
    z1 = np.asarray(z1, dtype=float)
    n_eval = 0

    def model(x: np.ndarray) -> np.ndarray:
        nonlocal n_eval
        n_eval += 1
        c = _with(base, names_t, np.exp(x))
        traj = simulate(c, t_eval=t).trajectory
        z = traj.z1
        return np.where(np.isfinite(z), z, 1e3)

    scale = max(float(np.max(np.abs(z1))), 1e-12)

    def resid(x: np.ndarray) -> np.ndarray:
        return (model(x) - z1) / scale

    sol = least_squares(resid, x0, method="trf", x_scale=1.0, diff_step=1e-6,
                        max_nfev=max_evaluations, xtol=1e-10, ftol=1e-12, gtol=1e-12)  # fmt: skip
    jac = sol.jac * scale
    r = sol.fun * scale
    n, p = t.size, len(names_t)
    s2 = float(r @ r) / max(n - p, 1)
    try:
        cov = s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov = np.full((p, p), np.nan)
    sig = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    est = np.exp(sol.x)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sig, sig)
    fitted = _with(base, names_t, est)
    traj = simulate(fitted, t_eval=t).trajectory
    n_eval += 1
    return MeasuredFit(
        names=names_t,
        estimate=est,
        standard_error=est * sig,
        ci_low=np.exp(sol.x - Z95 * sig),
        ci_high=np.exp(sol.x + Z95 * sig),
        case=fitted,
        z1_fitted=traj.z1,
        rms_residual=float(math.sqrt(float(r @ r) / n)),
        n_evaluations=n_eval,
        correlation=corr,
    )
