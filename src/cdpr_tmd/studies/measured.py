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

Before any simulation, :func:`check_measured` refuses a signal the model cannot be
fitted to (samples past ``solver.t_max``, a zero or constant signal, a peak beyond the
model's domain).  After the fit, :func:`identifiability_problems` says whether the data
determine the parameters (a full-rank, well-conditioned Jacobian, finite intervals
inside the allowed ranges, no estimate at a search bound); a fit that is not
identifiable is reported as such and its preset is not written.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from cdpr_tmd.errors import CdprTmdError, ConfigError
from cdpr_tmd.fileio import read_csv_rows
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.params import PARAMETERS, Excitation
from cdpr_tmd.model.validity import peak_limit
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.studies.store import Schema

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
#: The fit searches each parameter within this factor of its starting value (and within
#: its key's range): ``[start / LOG_SPAN, start x LOG_SPAN]``.
LOG_SPAN = 1e6
#: Largest condition number of the Jacobian (in ln of the parameters) of an
#: identifiable fit: beyond it ``J^T J`` (condition number squared) is singular to
#: within rounding of the finite-difference Jacobian.
MAX_CONDITION = 1e7
#: Largest standard error of ``ln p`` of an identifiable parameter (1: the standard
#: error equals the estimate, the 95 % interval spans a factor of 50).
MAX_SIGMA_LN = 1.0


class MeasuredFileError(CdprTmdError):
    """A measured-response CSV cannot be used (the message names the file and why)."""


def read_measured_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a measured response: a CSV with a header naming a time column (s; one of
    :data:`TIME_COLUMNS`) and a displacement column (m; one of :data:`Z1_COLUMNS`).
    Lines starting with ``#`` (before or after the header) are comments and skipped;
    an error names the line as the file numbers it (comments and blank lines counted).

    Returns
    -------
    t, z1 : ndarray
        Times (s, strictly increasing, >= 0) and displacements (m), finite.

    Raises
    ------
    MeasuredFileError
        Naming the file and the problem: missing, not a regular file (a directory, a
        FIFO, a device, a dangling symlink: said which), larger than
        :data:`MAX_CSV_BYTES`, unreadable, no header or a missing
        column, a non-number, NaN or infinity, non-monotonic or negative time, fewer
        than 10 rows.
    """
    # a regular file only: a FIFO, a device or a directory is refused, never read
    rows = read_csv_rows(path, MAX_CSV_BYTES,
                         lambda problem: MeasuredFileError(f"--measured: {str(path)!r}{problem}"))  # fmt: skip
    if not rows:
        raise MeasuredFileError(f"{path}: empty file (expected a header with time and z1)")
    header = rows[0][1]
    head = [c.strip().lower() for c in header]
    it = next((head.index(n) for n in TIME_COLUMNS if n in head), None)
    iz = next((head.index(n) for n in Z1_COLUMNS if n in head), None)
    missing = [n for n, i in (("time (t_s)", it), ("z1 (z1_m)", iz)) if i is None]
    if missing:
        raise MeasuredFileError(
            f"{path}: missing column(s) {', '.join(missing)} in the header {header!r} "
            f"(accepted: {', '.join(TIME_COLUMNS)} and {', '.join(Z1_COLUMNS)})"
        )
    t, z, numbers = [], [], []
    for n, r in rows[1:]:
        try:
            tv, zv = float(r[it]), float(r[iz])
        except (IndexError, ValueError):
            raise MeasuredFileError(f"{path}: line {n}: not two numbers: {r!r}") from None
        if not (math.isfinite(tv) and math.isfinite(zv)):
            raise MeasuredFileError(f"{path}: line {n}: NaN or infinite value {r!r}")
        t.append(tv)
        z.append(zv)
        numbers.append(n)
    ta, za = np.asarray(t), np.asarray(z)
    if ta.size < 10:
        raise MeasuredFileError(f"{path}: {ta.size} samples; at least 10 are needed")
    if ta[0] < 0:
        raise MeasuredFileError(
            f"{path}: line {numbers[0]}: negative time {ta[0]:g} s (t = 0 is the impulse)"
        )
    bad = np.nonzero(np.diff(ta) <= 0)[0]
    if bad.size:
        raise MeasuredFileError(
            f"{path}: time is not strictly increasing at line {numbers[int(bad[0]) + 1]} "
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
    condition_number : float
        Of the Jacobian of the residuals in ln of the parameters at the optimum
        (``inf``: singular).
    problems : tuple of str
        Why the fit is not identifiable (:func:`identifiability_problems`); empty when
        it is.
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
    condition_number: float = math.nan
    problems: tuple[str, ...] = ()

    @property
    def identifiable(self) -> bool:
        """True when the data determine every fitted parameter (no :attr:`problems`)."""
        return not self.problems


def check_measured(case: Case, t: np.ndarray, z1: np.ndarray, source: str = "") -> None:
    """Refuse, before any simulation, a measured response the model cannot be fitted to.

    Parameters
    ----------
    case : Case
        The configured case (its ``solver.t_max``, s, and pose).
    t, z1 : ndarray, shape (n,)
        Times (s) and displacements (m), as :func:`read_measured_csv` returns them.
    source : str
        The file, named in the messages.

    Raises
    ------
    ConfigError
        Naming ``solver.t_max`` if the samples reach past it (the model is simulated
        up to ``t_max`` only).
    MeasuredFileError
        Naming the file: z1 zero or constant at every sample (no free response), or a
        peak |z1| beyond the model's domain
        (:func:`~cdpr_tmd.model.validity.peak_limit`, ``docs/model_domain.md``).
    """
    where = f"{source}: " if source else ""
    t_max = float(case.solver.t_max)
    if float(t[-1]) > t_max:
        raise ConfigError(
            "solver.t_max",
            f"{where}the samples reach {float(t[-1]):g} s, past solver.t_max = {t_max:g} s "
            f"(the longest simulated time): set solver.t_max >= {float(t[-1]):g} or trim the file",
        )
    if not np.any(z1):
        raise MeasuredFileError(f"{where}z1 is 0 at every sample: there is no motion to fit")
    if np.all(z1 == z1[0]):
        raise MeasuredFileError(
            f"{where}z1 is {float(z1[0]):g} m at every sample: a constant signal is not "
            "a free response (it has no motion to fit)"
        )
    peak, lim = float(np.max(np.abs(z1))), peak_limit(case)
    if peak > lim:
        raise MeasuredFileError(
            f"{where}peak |z1| = {peak:g} m is beyond the model's domain (at most "
            f"{lim:g} m at this pose: half the shortest cable rest length, "
            "docs/model_domain.md); is the column in metres?"
        )


def identifiability_problems(
    names: Sequence[str],
    x: np.ndarray,
    sigma_ln: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    condition_number: float,
) -> tuple[str, ...]:
    """Why a least-squares fit in ln of its parameters does not determine them.

    Parameters
    ----------
    names : sequence of str
        The fitted parameters (keys of :data:`MEASURED_KEYS`).
    x, sigma_ln : ndarray, shape (p,)
        The estimates and their standard errors, in ln of the SI values.
    lower, upper : ndarray, shape (p,)
        The search bounds, in ln of the SI values.
    condition_number : float
        Of the Jacobian at the optimum.

    Returns
    -------
    tuple of str
        One sentence per problem: a singular or ill-conditioned Jacobian (above
        :data:`MAX_CONDITION`), a parameter at a search bound, one whose standard
        error in ln is not finite or above :data:`MAX_SIGMA_LN`, or whose 95 %
        interval leaves the range its configuration key allows.  Empty: identifiable.
    """
    out = []
    if not condition_number <= MAX_CONDITION:
        what = "singular" if not math.isfinite(condition_number) else (
            f"ill-conditioned (condition number {condition_number:.3g} > {MAX_CONDITION:g})"
        )  # fmt: skip
        out.append(f"the Jacobian is {what}: the data do not tell the parameters apart")
    for i, n in enumerate(names):
        key = MEASURED_KEYS[n]
        if min(x[i] - lower[i], upper[i] - x[i]) <= 1e-6:
            out.append(f"{key} ended at a search bound ({math.exp(x[i]):.4g} {UNITS[n]})")
            continue
        if not math.isfinite(sigma_ln[i]) or sigma_ln[i] > MAX_SIGMA_LN:
            out.append(f"{key} is not determined (standard error {_rel(sigma_ln[i])} of its "
                       f"value)")  # fmt: skip
            continue
        k = PARAMETERS[key]
        lo, hi = x[i] - Z95 * sigma_ln[i], x[i] + Z95 * sigma_ln[i]
        if (k.lo is not None and lo < _ln(k.lo)) or (k.hi is not None and hi > _ln(k.hi)):
            out.append(f"{key}: its 95 % interval leaves the allowed range {k.range_text()}")
    return tuple(out)


def _ln(v: float) -> float:
    return math.log(v) if v > 0 else -math.inf


def _rel(sigma_ln: float) -> str:
    """The relative standard error ``sigma_ln`` (delta method) in words."""
    if not math.isfinite(sigma_ln):
        return "infinite"
    return f"{100 * sigma_ln:.3g} %" if sigma_ln <= 1e4 else "above 1e6 %"


def _with(case: Case, names: tuple[str, ...], values: np.ndarray) -> Case:
    v = dict(zip(names, (float(x) for x in values), strict=True))
    t = case.tmd
    tmd = t if not t.enabled else dataclasses.replace(
        t,
        mass=v.get("tmd_mass", t.mass),
        stiffness=v.get("tmd_stiffness", t.stiffness),
        damping=v.get("tmd_damping", t.damping),
    )  # fmt: skip
    return case.replace(
        air_damping=v.get("air_damping", case.air_damping),
        pretension=v.get("pretension", case.pretension),
        tmd=tmd,
        excitation=Excitation("impulse", v.get("impulse", case.excitation.impulse)),
    )


def _search_bounds(names: Sequence[str], start: dict) -> tuple[np.ndarray, np.ndarray]:
    """ln of the search box: within :data:`LOG_SPAN` of each start value and inside the
    range its configuration key allows."""
    lo, hi = [], []
    for n in names:
        k = PARAMETERS[MEASURED_KEYS[n]]
        a = start[n] / LOG_SPAN if k.lo is None else max(k.lo, start[n] / LOG_SPAN)
        b = start[n] * LOG_SPAN if k.hi is None else min(k.hi, start[n] * LOG_SPAN)
        lo.append(math.log(a))
        hi.append(math.log(b))
    return np.array(lo), np.array(hi)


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
        fixed (geometry, cable laws, platform mass, solver).  Without a TMD
        (``tmd.enabled = false``) the platform alone is fitted: b_r, the pretension
        (and J).  A pulse excitation is replaced by an impulse.
    t, z1 : ndarray, shape (n,)
        Measured times (s, increasing, at most ``solver.t_max``) and displacements (m),
        checked by :func:`check_measured`.
    fit_tmd_mass, fit_impulse : bool
        Also fit m_a (with a TMD) and J.
    max_evaluations : int
        Most simulations of the search, about (residual evaluations and the
        finite-difference Jacobian's, ``1 + p`` per iteration for ``p`` parameters);
        a search that stops at this budget is not identifiable.

    Returns
    -------
    MeasuredFit
        With :attr:`MeasuredFit.problems` saying whether the fit is identifiable.

    Raises
    ------
    ConfigError, MeasuredFileError
        From :func:`check_measured`.
    """
    t = np.asarray(t, dtype=float)
    z1 = np.asarray(z1, dtype=float)
    check_measured(case, t, z1)
    base = case
    if base.excitation.kind != "impulse":
        base = base.replace(excitation=Excitation("impulse", 1.0))
    names = ["air_damping", "pretension"]
    if base.tmd.enabled:
        names += ["tmd_stiffness", "tmd_damping"] + (["tmd_mass"] if fit_tmd_mass else [])
    if fit_impulse:
        names.append("impulse")
    names_t = tuple(names)
    start = {
        "air_damping": max(base.air_damping, 1e-4),
        "pretension": max(float(np.mean(base.pretension)), 1e-3),
        "tmd_stiffness": max(base.tmd.stiffness, 1e-3),
        "tmd_damping": max(base.tmd.damping, 1e-4),
        "tmd_mass": base.tmd.mass,
        "impulse": base.excitation.impulse,
    }
    lower, upper = _search_bounds(names_t, start)
    x0 = np.clip(np.log([start[n] for n in names_t]), lower, upper)
    # Only the samples are needed: simulate up to the last one, not to solver.t_max.
    short = base.replace(solver=dataclasses.replace(base.solver, t_max=float(t[-1])))
    n_eval = 0

    def model(x: np.ndarray) -> np.ndarray:
        nonlocal n_eval
        n_eval += 1
        c = _with(short, names_t, np.exp(np.clip(x, lower, upper)))
        traj = simulate(c, t_eval=t).trajectory
        z = traj.z1
        return np.where(np.isfinite(z), z, 1e3)

    scale = float(np.max(np.abs(z1)))

    def resid(x: np.ndarray) -> np.ndarray:
        return (model(x) - z1) / scale

    p = len(names_t)
    sol = least_squares(resid, x0, bounds=(lower, upper), method="trf", x_scale=1.0,
                        diff_step=1e-6, max_nfev=max(2, max_evaluations // (p + 1)), xtol=1e-10, ftol=1e-12,
                        gtol=1e-12)  # fmt: skip
    jac = sol.jac * scale
    r = sol.fun * scale
    n = t.size
    s2 = float(r @ r) / max(n - p, 1)
    sv = np.linalg.svd(jac, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    try:
        cov = s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov = np.full((p, p), np.nan)
    d = np.diag(cov)
    sig = np.where(d >= 0, np.sqrt(np.abs(d)), np.nan)
    est = np.exp(sol.x)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        corr = cov / np.outer(sig, sig)
        ci_low, ci_high = np.exp(sol.x - Z95 * sig), np.exp(sol.x + Z95 * sig)
        se = est * sig
    fitted = _with(base, names_t, est)
    traj = simulate(_with(short, names_t, est), t_eval=t).trajectory
    n_eval += 1
    return MeasuredFit(
        names=names_t,
        estimate=est,
        standard_error=se,
        ci_low=ci_low,
        ci_high=ci_high,
        case=fitted,
        z1_fitted=traj.z1,
        rms_residual=float(math.sqrt(float(r @ r) / n)),
        n_evaluations=n_eval,
        correlation=corr,
        condition_number=cond,
        problems=(
            (f"the search did not converge within {n_eval} simulations",)
            if sol.status == 0
            else ()
        )
        + identifiability_problems(names_t, sol.x, sig, lower, upper, cond),
    )


#: ``measured_fit.nc``: the measured and fitted responses and the estimates.
SCHEMA = Schema(
    variables={
        "time": ("time",),
        "z1_measured": ("time",),
        "z1_fitted": ("time",),
        "estimate": ("parameter",),
        "standard_error": ("parameter",),
    },
    attrs=("rms_residual", "n_evaluations"),
)
