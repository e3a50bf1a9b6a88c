"""Calibration of the parameters the paper leaves out, to the numbers it reports.

The unknowns (``docs/calibration.md``) are the air damping b_r, the TMD damping b_a, the
impulse J and the settling band (a fraction of the peak, or metres), and two discrete
choices: the cable laws (Section III's two-point laws or Table I's constants) and the
band mode (relative or absolute).  The targets are what Section IV reports at the
centre: the settling time without TMD (162.66 s), with the TMD (0.057 kg, 22.6 N/m:
5.699 s), and that TMD being the best of its neighbourhood on the sweep's grid steps
(3 g, 0.4 N/m).

A parameter vector ``x = (ln b_r, ln b_a, ln J, ln band)`` costs
:data:`SIMS_PER_POINT` simulations: the platform alone, the paper's TMD, and its 8
neighbours.  The objective is ``r_0^2 + r_1^2 + r_2^2`` with

* ``r_0 = (T_0 - 162.66) / 162.66`` (no TMD),
* ``r_1 = (T_1 - 5.699) / 5.699`` (the paper's TMD),
* ``r_2 = max(0, 1 - min(T_neighbours) / T_1)`` (one-sided: how much faster the best
  neighbour settles; 0 when the paper's TMD is the best of its neighbourhood).

The settling time is piecewise continuous: it jumps by about half a period (0.18 s)
when the last band exit moves to the previous extremum, so the objective has many
discontinuities and no useful gradient.  The search is therefore global and
derivative-free: a scrambled Sobol sample over the (log) box, evaluated as one batch,
seeds :func:`scipy.optimize.differential_evolution` (``vectorized=True``: each
generation is one batch), and shrinking Sobol boxes around the best point refine it.
The profile over J repeats a (3-D) Sobol sample and refinements at fixed J, all J values
in one batch per round.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr
from scipy.optimize import differential_evolution

from cdpr_tmd.model.case import Case
from cdpr_tmd.model.params import (
    DAMPING_PRESETS,
    STIFFNESS_PRESETS,
    Excitation,
    Settling,
)
from cdpr_tmd.numerics.engine import BatchResult
from cdpr_tmd.reference import (
    PAPER_NO_TMD,
    PAPER_OPT_MASS,
    PAPER_OPT_SETTLING,
    PAPER_OPT_STIFFNESS,
    PAPER_REDUCTION,
)
from cdpr_tmd.studies.runner import LOCAL, Backend, case_key, study_key
from cdpr_tmd.studies.searchlog import SearchLog, no_log
from cdpr_tmd.studies.store import Schema, provenance

#: The continuous unknowns, in the order of a parameter vector.
PARAMETERS = ("air_damping", "tmd_damping", "impulse", "band")
#: The configuration key each unknown sets (``--set KEY=VALUE`` replays a fit).
PARAMETER_KEYS = {
    "air_damping": "robot.air_damping",
    "tmd_damping": "tmd.damping",
    "impulse": "excitation.impulse",
    "band": "settling.band",
}
#: Units of the unknowns (the band's depends on the mode).
PARAMETER_UNITS = {"air_damping": "N s/m", "tmd_damping": "N s/m", "impulse": "N s"}
#: The reported numbers, in the order of the residual vector; the last one (the
#: reduction) follows from the first two and is reported but not fitted.
TARGETS = ("settling_time_no_tmd", "settling_time_tmd", "best_neighbour_ratio", "reduction")
#: Paper values of :data:`TARGETS` (s, s, -, %).  The neighbour ratio min(T_neighbour) /
#: T_1 must be >= 1 (the paper's TMD is the best of its neighbourhood): one-sided.
PAPER_VALUES = (PAPER_NO_TMD, PAPER_OPT_SETTLING, 1.0, PAPER_REDUCTION)
#: The grid steps of the paper's sweep (Section III): 3 g and 0.4 N/m.
MASS_STEP = 0.003
STIFFNESS_STEP = 0.4
#: Simulations per parameter vector: no TMD, the paper's TMD, its 8 grid neighbours.
SIMS_PER_POINT = 10
#: Objective of a point whose no-TMD or TMD response did not settle (or failed).
UNSETTLED_OBJECTIVE = 1e3
#: Half-widths (in ln of each parameter) of the successive refinement boxes.
REFINE_SPANS = (0.1, 0.03, 0.01, 0.003, 0.001)
#: The discrete choices: cable laws (preset names) and band modes.
CABLE_LAWS = ("paper_two_point", "table_I")
BAND_MODES = ("relative", "absolute")


@dataclass(frozen=True)
class Bounds:
    """The search box, SI: each pair is (lowest, highest), all > 0.

    Attributes
    ----------
    air_damping, tmd_damping : tuple of float
        N s/m.
    impulse : tuple of float
        N s.
    band : tuple of float
        Fraction of the peak (relative mode).
    absolute_band : tuple of float
        m (absolute mode).
    """

    air_damping: tuple[float, float] = (0.005, 0.5)
    tmd_damping: tuple[float, float] = (0.02, 2.0)
    impulse: tuple[float, float] = (0.1, 10.0)
    band: tuple[float, float] = (0.005, 0.3)
    absolute_band: tuple[float, float] = (1e-4, 0.02)

    def log_box(self, mode: str) -> np.ndarray:
        """The box in ln-space for ``mode`` (``"relative"`` / ``"absolute"``), shape (4, 2)."""
        band = self.band if mode == "relative" else self.absolute_band
        rows = (self.air_damping, self.tmd_damping, self.impulse, band)
        return np.log(np.array(rows, dtype=float))


@dataclass(frozen=True)
class Budget:
    """How many parameter vectors each stage evaluates (x :data:`SIMS_PER_POINT`
    simulations each).

    Attributes
    ----------
    global_samples : int
        Sobol points over the whole box, per variant.
    population : int
        Differential-evolution population (the best Sobol points start it).
    generations : int
        Differential-evolution generations (at most; each evaluates ``population``).
    refine_samples : int
        Sobol points per refinement box (:data:`REFINE_SPANS`: one box per span).
    profile_points : int
        Impulse values of the profile over J (0: no profile).
    profile_samples : int
        Sobol points over (b_r, b_a, band) per impulse value; the best ``population``
        of them start a differential evolution of ``profile_generations`` (all impulse
        values together), then ``refine_samples`` per refinement box.
    profile_generations : int
        Generations of the profile's differential evolutions.
    """

    global_samples: int = 1024
    population: int = 32
    generations: int = 30
    refine_samples: int = 32
    profile_points: int = 16
    profile_samples: int = 128
    profile_generations: int = 15

    def simulations(self, n_variants: int) -> int:
        """Most simulations a calibration with this budget runs."""
        per_variant = (
            self.global_samples
            + self.population * (self.generations + 1)
            + len(REFINE_SPANS) * self.refine_samples
        )
        profile = self.profile_points * (
            self.profile_samples
            + min(self.population, self.profile_samples) * self.profile_generations
            + len(REFINE_SPANS) * self.refine_samples
        )
        return SIMS_PER_POINT * (n_variants * per_variant + profile)


@dataclass(frozen=True)
class Variant:
    """One combination of the discrete choices."""

    cable_law: str
    band_mode: str

    @property
    def name(self) -> str:
        return f"{self.cable_law}/{self.band_mode}"

    def apply(self, case: Case) -> Case:
        """``case`` with this variant's cable laws and band mode (band value kept if valid)."""
        band = case.settling.band if case.settling.mode == self.band_mode else 0.02
        if self.band_mode == "absolute" and case.settling.mode != "absolute":
            band = 1e-3
        return case.replace(
            stiffness=STIFFNESS_PRESETS[self.cable_law],
            damping=DAMPING_PRESETS[self.cable_law],
            settling=Settling(self.band_mode, band),
        )


def variants(cable_laws: Sequence[str], band_modes: Sequence[str]) -> list[Variant]:
    """Every combination of the given cable-law presets and band modes."""
    return [Variant(c, m) for c in cable_laws for m in band_modes]


def point_cases(base: Case, x: np.ndarray) -> list[Case]:
    """The :data:`SIMS_PER_POINT` cases of each parameter vector.

    Parameters
    ----------
    base : Case
        Pose, cable laws, band mode, solver (a :class:`Variant` applied).
    x : ndarray, shape (n, 4)
        ``(ln b_r, ln b_a, ln J, ln band)`` per row.

    Returns
    -------
    list of Case
        Per row: no TMD, the paper's TMD (0.057 kg, 22.6 N/m), then its 8 neighbours
        at +-3 g and +-0.4 N/m, row after row.
    """
    cases = []
    mode = base.settling.mode
    for row in np.atleast_2d(x):
        br, ba, j, band = (float(v) for v in np.exp(row))
        c = base.replace(
            air_damping=br,
            excitation=Excitation("impulse", j),
            settling=Settling(mode, band),
        )
        cases.append(c.without_tmd())
        cases.append(c.with_tmd(PAPER_OPT_MASS, PAPER_OPT_STIFFNESS, ba))
        for dm in (-1, 0, 1):
            for dk in (-1, 0, 1):
                if dm or dk:
                    cases.append(
                        c.with_tmd(
                            round(PAPER_OPT_MASS + dm * MASS_STEP, 12),
                            round(PAPER_OPT_STIFFNESS + dk * STIFFNESS_STEP, 12),
                            ba,
                        )
                    )
    return cases


def model_values(settling: np.ndarray) -> np.ndarray:
    """The model's value of each :data:`TARGETS` from the settling times of
    :func:`point_cases`, shape (n, SIMS_PER_POINT) -> (n, 4) (NaN where undefined)."""
    t = np.asarray(settling, dtype=float).reshape(-1, SIMS_PER_POINT)
    t0, t1 = t[:, 0], t[:, 1]
    nb = np.where(np.isfinite(t[:, 2:]), t[:, 2:], np.inf).min(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(np.isfinite(nb), nb / t1, np.inf)
        red = 100.0 * (1.0 - t1 / t0)
    return np.column_stack([t0, t1, ratio, red])


def residuals(values: np.ndarray) -> np.ndarray:
    """Relative errors of :func:`model_values` against :data:`PAPER_VALUES`, (n, 4):
    ``model / paper - 1`` for the times and the reduction, ``max(0, 1 - ratio)`` for the
    neighbour ratio (only a faster neighbour is an error)."""
    v = np.atleast_2d(values)
    paper = np.asarray(PAPER_VALUES)
    r = v / paper - 1.0
    r[:, 2] = np.maximum(0.0, 1.0 - v[:, 2])
    return r


def objective(values: np.ndarray) -> np.ndarray:
    """``r_0^2 + r_1^2 + r_2^2`` per row of :func:`model_values` (the reduction follows
    from r_0, r_1 and is not counted); :data:`UNSETTLED_OBJECTIVE` where T_0 or T_1 is
    not finite."""
    r = residuals(values)
    f = (r[:, :3] ** 2).sum(axis=1)
    return np.where(np.isfinite(f), f, UNSETTLED_OBJECTIVE)


class Evaluator:
    """Evaluates parameter vectors of one variant in batches and remembers them all.

    Parameters
    ----------
    base : Case
        The case with the variant applied.
    progress : callable, optional
        ``progress(n)`` after each batch of ``n`` simulations.
    log : SearchLog, optional
        Checkpoints each batch (a rerun takes the saved ones: it resumes).
    backend : Backend
        Where each batch runs (:class:`~cdpr_tmd.studies.runner.Backend`: here, or a
        Dask cluster); the values are the same.
    """

    def __init__(
        self,
        base: Case,
        progress: Callable[[int], None] | None = None,
        log: SearchLog | None = None,
        backend: Backend = LOCAL,
    ) -> None:
        self.base = base
        self.backend = backend
        self.progress = progress
        self.log = log if log is not None else no_log()
        self.x: list[np.ndarray] = []
        self.values: list[np.ndarray] = []
        self.n_simulations = 0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Objective of each row of ``x`` (shape (n, 4)); one batch."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        if x.shape[0] == 0:
            return np.empty(0)
        raw = self.log(x, lambda: self.backend(point_cases(self.base, x)).raw)
        n = x.shape[0] * SIMS_PER_POINT
        self.n_simulations += n
        if self.progress is not None:
            self.progress(n)
        v = model_values(BatchResult(raw).settling_time)
        self.x.append(x.copy())
        self.values.append(v)
        return objective(v)

    def all(self) -> tuple[np.ndarray, np.ndarray]:
        """Every evaluated vector (n, 4) and its model values (n, 4)."""
        if not self.x:
            return np.empty((0, 4)), np.empty((0, 4))
        return np.concatenate(self.x), np.concatenate(self.values)


def sobol(n: int, box: np.ndarray, seed: int) -> np.ndarray:
    """``n`` scrambled Sobol points in ``box`` (shape (d, 2)), shape (n, d)."""
    if n <= 0:
        return np.empty((0, box.shape[0]))
    from scipy.stats import qmc  # here: importing scipy.stats costs about 0.45 s a process

    with warnings.catch_warnings():  # n need not be a power of 2 (balance is not needed)
        warnings.simplefilter("ignore", UserWarning)
        u = qmc.Sobol(d=box.shape[0], scramble=True, seed=seed).random(n)
    return box[:, 0] + u * (box[:, 1] - box[:, 0])


def _refine_box(centre: np.ndarray, span: float, box: np.ndarray) -> np.ndarray:
    lo = np.maximum(centre - span, box[:, 0])
    hi = np.minimum(centre + span, box[:, 1])
    return np.column_stack([lo, hi])


def fit_variant(
    base: Case, box: np.ndarray, budget: Budget, seed: int,
    progress: Callable[[int], None] | None = None, log: SearchLog | None = None,
    backend: Backend = LOCAL,
) -> tuple[np.ndarray, Evaluator]:  # fmt: skip
    """Global search (Sobol, then differential evolution), then refinement, for one
    variant.  Returns the best vector (ln-space, shape (4,)) and the evaluator (every
    point evaluated); ``log`` checkpoints every batch."""
    ev = Evaluator(base, progress, log, backend)
    xs = sobol(budget.global_samples, box, seed)
    f = ev(xs)
    best_x, best_f = (xs[int(np.argmin(f))], float(f.min())) if f.size else (box.mean(1), np.inf)
    if budget.generations > 0 and budget.population >= 5:
        pop = xs[np.argsort(f)[: budget.population]] if f.size >= budget.population else None
        if pop is None:
            pop = sobol(budget.population, box, seed + 1)
        de = differential_evolution(
            lambda x: ev(x.T),
            bounds=[tuple(b) for b in box],
            init=pop,
            maxiter=budget.generations,
            vectorized=True,
            updating="deferred",
            polish=False,
            seed=seed,
            tol=0.0,
            atol=0.0,
            mutation=(0.5, 1.0),
            recombination=0.7,
        )
        if de.fun < best_f:
            best_x, best_f = np.asarray(de.x), float(de.fun)
    for i, span in enumerate(REFINE_SPANS):
        if budget.refine_samples <= 0:
            break
        xs = sobol(budget.refine_samples, _refine_box(best_x, span, box), seed + 10 + i)
        f = ev(xs)
        j = int(np.argmin(f))
        if f[j] < best_f:
            best_x, best_f = xs[j], float(f[j])
    return best_x, ev


def profile_over_impulse(
    base: Case, box: np.ndarray, impulses: np.ndarray, budget: Budget, seed: int,
    progress: Callable[[int], None] | None = None, log: SearchLog | None = None,
    backend: Backend = LOCAL,
) -> tuple[np.ndarray, np.ndarray, int]:  # fmt: skip
    """The best fit at each fixed impulse (the other three unknowns free).

    One differential evolution (rand/1/bin, F = 0.7, CR = 0.7) per impulse value, all
    of them advanced together: every generation of every impulse is one batch.  Each
    starts from the best ``population`` of ``profile_samples`` Sobol points over
    (ln b_r, ln b_a, ln band) and ends with the refinement boxes of
    :data:`REFINE_SPANS`.

    Returns
    -------
    x : ndarray, shape (n_J, 4)
        Best vector (ln-space) per impulse.
    values : ndarray, shape (n_J, 4)
        Its model values (:func:`model_values`).
    n_simulations : int
    """
    ev = Evaluator(base, progress, log, backend)
    rng = np.random.default_rng(seed + 300)
    n_j = impulses.size
    free = [0, 1, 3]
    sub = box[free]
    lnj = np.log(impulses)

    def full(u: np.ndarray) -> np.ndarray:  # (n_j, n, 3) -> (n_j * n, 4)
        x = np.empty((*u.shape[:2], 4))
        x[..., free] = u
        x[..., 2] = lnj[:, None]
        return x.reshape(-1, 4)

    def evaluate(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f = ev(full(u)).reshape(u.shape[:2])
        return f, ev.values[-1].reshape(*u.shape[:2], 4)

    u0 = np.broadcast_to(sobol(budget.profile_samples, sub, seed + 100), (n_j, max(
        budget.profile_samples, 0), 3)).copy()  # fmt: skip
    f0, v0 = evaluate(u0)
    order = np.argsort(f0, axis=1)
    n_pop = min(budget.population, budget.profile_samples)
    take = order[:, :n_pop]
    pop = np.take_along_axis(u0, take[..., None], axis=1)
    fpop = np.take_along_axis(f0, take, axis=1)
    vpop = np.take_along_axis(v0, take[..., None], axis=1)
    if n_pop >= 4:
        for _ in range(budget.profile_generations):
            idx = np.array([[rng.choice(n_pop, 3, replace=False) for _ in range(n_pop)]
                            for _ in range(n_j)])  # fmt: skip
            a, b, c = (np.take_along_axis(pop, idx[..., k : k + 1], axis=1) for k in range(3))
            mutant = np.clip(a + 0.7 * (b - c), sub[:, 0], sub[:, 1])
            cross = rng.random(pop.shape) < 0.7
            forced = rng.integers(0, 3, pop.shape[:2])
            cross[np.arange(n_j)[:, None], np.arange(n_pop)[None, :], forced] = True
            trial = np.where(cross, mutant, pop)
            ft, vt = evaluate(trial)
            better = ft < fpop
            pop = np.where(better[..., None], trial, pop)
            fpop = np.where(better, ft, fpop)
            vpop = np.where(better[..., None], vt, vpop)
    j = np.argmin(fpop, axis=1)
    best_u = pop[np.arange(n_j), j]
    best_f = fpop[np.arange(n_j), j]
    best_v = vpop[np.arange(n_j), j]
    for r, span in enumerate(REFINE_SPANS):
        if budget.refine_samples <= 0:
            break
        d = sobol(budget.refine_samples, np.array([[-span, span]] * 3), seed + 200 + r)
        u = np.clip(best_u[:, None, :] + d[None], sub[:, 0], sub[:, 1])
        f, v = evaluate(u)
        k = np.argmin(f, axis=1)
        fk = f[np.arange(n_j), k]
        better = fk < best_f
        best_u = np.where(better[:, None], u[np.arange(n_j), k], best_u)
        best_v = np.where(better[:, None], v[np.arange(n_j), k], best_v)
        best_f = np.where(better, fk, best_f)
    x = np.empty((n_j, 4))
    x[:, free] = best_u
    x[:, 2] = lnj
    return x, best_v, ev.n_simulations


def near_fits(values: np.ndarray, tolerance: float) -> np.ndarray:
    """Which rows of :func:`model_values` fit nearly as well: both settling times
    within ``tolerance`` (relative) of the paper's and no neighbour faster by more
    than ``tolerance``."""
    r = residuals(values)
    return np.all(np.abs(r[:, :3]) <= tolerance, axis=1)


def calibration_key(
    base: Case, vs: Sequence[Variant], bounds: Bounds, budget: Budget, seed: int,
    tolerance: float, config_toml: str,
) -> str:  # fmt: skip
    return study_key(
        "calibration", config_toml, case_key(base), repr(list(vs)), repr(bounds), repr(budget),
        seed, tolerance,
    )  # fmt: skip


def run_calibration(
    base: Case,
    vs: Sequence[Variant],
    *,
    bounds: Bounds = Bounds(),
    budget: Budget = Budget(),
    seed: int = 1,
    tolerance: float = 0.01,
    config_toml: str = "",
    created: str = "",
    progress: Callable[[int], None] | None = None,
    log: SearchLog | None = None,
    backend: Backend = LOCAL,
) -> xr.Dataset:
    """Fit every variant, profile the best one over J, and collect the results.

    Parameters
    ----------
    base : Case
        Pose, solver and platform (the unknowns and the cable laws are replaced).
    vs : sequence of Variant
        The discrete choices to try (each fitted separately).
    bounds, budget, seed
        The search box, its budget and the random seed (the result is deterministic
        for a given seed).
    tolerance : float
        Relative tolerance of the near-fit set (:func:`near_fits`), e.g. 0.01.
    log : SearchLog, optional
        Checkpoints every batch: a rerun after an interruption resumes where it
        stopped, bit-identical.
    backend : Backend
        Where every batch runs (here, or a Dask cluster); the results are the same.

    Returns
    -------
    xarray.Dataset
        Study ``"calibration"``: per ``variant`` the fitted ``parameter`` values
        (``fitted``, SI), ``objective``, ``model`` and ``relative_error`` per
        ``target``; every evaluated point (``sample_*``); the profile over J
        (``profile_*``); the near-fit set's ranges (``near_min``/``near_max``, NaN if
        empty) and size; attributes: the best variant and provenance.
    """
    vs = list(vs)
    fitted = np.full((len(vs), 4), np.nan)
    vals = np.full((len(vs), 4), np.nan)
    obj = np.full(len(vs), np.inf)
    samples_x, samples_v, samples_variant = [], [], []
    near_lo = np.full((len(vs), 4), np.nan)
    near_hi = np.full((len(vs), 4), np.nan)
    n_near = np.zeros(len(vs), dtype=np.int64)
    n_sim = 0
    for i, v in enumerate(vs):
        b = v.apply(base)
        box = bounds.log_box(v.band_mode)
        x, ev = fit_variant(b, box, budget, seed, progress, log, backend)
        n_sim += ev.n_simulations
        ax, av = ev.all()
        f = objective(av)
        j = int(np.argmin(f))
        fitted[i], vals[i], obj[i] = np.exp(ax[j]), av[j], f[j]
        samples_x.append(np.exp(ax))
        samples_v.append(av)
        samples_variant.append(np.full(ax.shape[0], i, dtype=np.int32))
        near = near_fits(av, tolerance)
        n_near[i] = int(near.sum())
        if near.any():
            near_lo[i] = np.exp(ax[near]).min(axis=0)
            near_hi[i] = np.exp(ax[near]).max(axis=0)
    best = int(np.argmin(obj))
    bv = vs[best]
    bbase = bv.apply(base)
    box = bounds.log_box(bv.band_mode)
    lo_j, hi_j = math.exp(box[2, 0]), math.exp(box[2, 1])
    impulses = (
        np.geomspace(lo_j, hi_j, budget.profile_points) if budget.profile_points > 0
        else np.empty(0)
    )  # fmt: skip
    if impulses.size:
        px, pv, n_p = profile_over_impulse(bbase, box, impulses, budget, seed, progress, log,
                                           backend)  # fmt: skip
        n_sim += n_p
    else:
        px, pv = np.empty((0, 4)), np.empty((0, 4))
    px = np.exp(px)
    sx = np.concatenate(samples_x)
    sv = np.concatenate(samples_v)
    key = calibration_key(base, vs, bounds, budget, seed, tolerance, config_toml)
    units = dict(PARAMETER_UNITS)
    units["band"] = "m (absolute mode) or fraction of the peak (relative mode)"
    return xr.Dataset(
        {
            "fitted": (("variant", "parameter"), fitted,
                       {"long_name": "best parameters of each variant (SI)"}),
            "objective": ("variant", obj, {"long_name": "r_0^2 + r_1^2 + r_2^2"}),
            "model": (("variant", "target"), vals,
                      {"long_name": "model values of the targets (s, s, -, %)"}),
            "relative_error": (("variant", "target"), residuals(vals)),
            "paper": ("target", np.asarray(PAPER_VALUES),
                      {"long_name": "reported values (s, s, -, %)"}),
            "near_min": (("variant", "parameter"), near_lo),
            "near_max": (("variant", "parameter"), near_hi),
            "n_near": ("variant", n_near,
                       {"long_name": f"evaluated points within {tolerance:g} on every target"}),
            "sample_x": (("sample", "parameter"), sx),
            "sample_model": (("sample", "target"), sv),
            "sample_objective": ("sample", objective(sv)),
            "sample_variant": ("sample", np.concatenate(samples_variant)),
            "profile_x": (("profile", "parameter"), px),
            "profile_model": (("profile", "target"), pv),
            "profile_objective": ("profile", objective(pv) if pv.size else np.empty(0)),
        },
        coords={
            "variant": ("variant", np.array([v.name for v in vs], dtype=str)),
            "parameter": ("parameter", np.array(PARAMETERS, dtype=str),
                          {"units": "; ".join(f"{k}: {u}" for k, u in units.items())}),
            "target": ("target", np.array(TARGETS, dtype=str)),
            "profile_impulse": ("profile", impulses, {"units": "N s"}),
        },
        attrs={
            **provenance("calibration", key, config_toml, created),
            "best_variant": bv.name,
            "cable_law": bv.cable_law,
            "band_mode": bv.band_mode,
            "pose_x": base.x,
            "pose_y": base.y,
            "tmd_mass": PAPER_OPT_MASS,
            "tmd_stiffness": PAPER_OPT_STIFFNESS,
            "seed": seed,
            "tolerance": tolerance,
            "method": "Sobol sample + differential evolution (vectorised) + Sobol refinement",
            "budget": repr(budget),
            "n_simulations": n_sim,
        },
    )  # fmt: skip


def best_fit(ds: xr.Dataset) -> dict:
    """The best variant of a calibration dataset as ``{"parameters": {KEY: value},
    "targets": [...], "objective": ...}`` (KEY: configuration keys, see
    :data:`PARAMETER_KEYS`; the cable-law and band-mode keys included)."""
    i = int(np.argmin(ds["objective"].values))
    x = ds["fitted"].values[i]
    law, mode = str(ds["variant"].values[i]).split("/")
    params: dict = {PARAMETER_KEYS[p]: float(x[k]) for k, p in enumerate(PARAMETERS)}
    params.update(
        {
            "cable.stiffness": law,
            "cable.damping": law,
            "settling.mode": mode,
            "tmd.mass": float(ds.attrs["tmd_mass"]),
            "tmd.stiffness": float(ds.attrs["tmd_stiffness"]),
            "tmd.enabled": True,
            "excitation.kind": "impulse",
        }
    )
    model = ds["model"].values[i]
    err = ds["relative_error"].values[i]
    targets = [
        {
            "name": str(n),
            "paper": float(ds["paper"].values[k]),
            "model": float(model[k]),
            "relative_error": float(err[k]),
            "fitted": k < 3,
        }
        for k, n in enumerate(ds["target"].values)
    ]
    return {
        "variant": str(ds["variant"].values[i]),
        "parameters": params,
        "targets": targets,
        "objective": float(ds["objective"].values[i]),
    }


#: ``calibration.nc``: the fitted variants, the Sobol' samples and the J profile.
SCHEMA = Schema(
    variables={
        "fitted": ("variant", "parameter"),
        "objective": ("variant",),
        "model": ("variant", "target"),
        "relative_error": ("variant", "target"),
        "paper": ("target",),
        "sample_x": ("sample", "parameter"),
        "sample_objective": ("sample",),
        "profile_x": ("profile", "parameter"),
        "profile_objective": ("profile",),
        "profile_impulse": ("profile",),
    },
    attrs=("best_variant", "cable_law", "band_mode", "n_simulations", "tolerance", "seed"),
)
