"""The TMD optimisation behind ``cdpr-tmd optimize`` (``docs/optimize.md``).

The settling time is a rugged, discontinuous function of the TMD parameters (it jumps by
half periods when a band re-entry appears or disappears), so the search is global and
derivative-free: SciPy's differential evolution (``vectorized=True``) over the logarithm
of each free parameter, every population evaluated as **one**
:func:`~cdpr_tmd.numerics.engine.simulate_batch` call (candidates x poses), then a polish
by batch grids around the best point, shrinking each round.  The mass-ratio cap is a box
bound on the mass.  The stroke constraint uses a cheap proxy during the search (the
linear model's exact impulse response, :func:`linear_stroke`) and is checked exactly at
the end on sampled trajectories of the best distinct points (:func:`exact_stroke`).

Several TMDs (``Problem.n_tmds``, ``docs/several_tmds.md``): a design is then the
(m_a, k_a, b_a) of each TMD in turn, ``3 n`` values, each TMD searched in the same
box, the total mass capped (``Problem.max_total_mass``, a penalty like the stroke's),
and the polish grids one TMD at a time.

Everything is seeded (``seed``): the same inputs give the same result, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import differential_evolution

from cdpr_tmd.config.grids import DETUNING_FACTORS, OPTIMIZE_PARAMETERS
from cdpr_tmd.config.keys import OPTIMIZE_METRICS, OPTIMIZE_OBJECTIVES
from cdpr_tmd.model.case import MAX_TMDS, Case
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.validity import tmd_strokes
from cdpr_tmd.numerics.engine import BatchResult, sample_batch, simulate_batch
from cdpr_tmd.studies.frequency import FrequencyGrid
from cdpr_tmd.studies.runner import LOCAL, Backend
from cdpr_tmd.studies.searchlog import SearchLog, no_log
from cdpr_tmd.studies.store import Schema

#: Largest sampling interval of the trajectories :func:`exact_stroke` samples, s (the
#: sampled maximum of a sinusoid of angular frequency w then lies within
#: ``(w dt)^2 / 8`` of the true one: 1e-5 relative at 4 Hz).
STROKE_SAMPLE_DT = 5e-4
#: Most samples :func:`exact_stroke` takes.
STROKE_MAX_SAMPLES = 400_001
#: Samples of the linear impulse response in :func:`linear_stroke`, over
#: ``LINEAR_STROKE_PERIODS`` periods of the platform alone.
LINEAR_STROKE_SAMPLES = 800
LINEAR_STROKE_PERIODS = 12.0
#: Samples per block of :func:`linear_stroke`'s product form: ``exp(lam t)`` at the
#: ``LINEAR_STROKE_SAMPLES`` times is the product of its values at the block starts and
#: within one block (within a few ulp of the direct exponential).
STROKE_BLOCK = 32


@dataclass(frozen=True)
class Problem:
    """What :func:`optimize_tmd` minimises.

    Attributes
    ----------
    case : Case
        The configured case: its pose is the ``"pose"`` objective's and the one the
        results are reported at; its TMD is replaced.
    poses : tuple of (x, y)
        The poses the objective aggregates over, m (the configured pose alone for
        ``"pose"``).
    objective : str
        One of :data:`~cdpr_tmd.config.keys.OPTIMIZE_OBJECTIVES`.
    metric : str
        ``"settling"`` (the settling time, s), ``"certified"`` (the certified time, s),
        ``"residual_settling"`` (the settling time after the configured load ends, s),
        ``"rms"`` (the root mean square of z1 under the configured load, m;
        :func:`~cdpr_tmd.numerics.forced.rms_z1_batch`) or ``"peak_frf"`` (the peak of
        the nonlinear FRF at ``frf_level`` over ``frf_grid``'s range, m;
        :func:`~cdpr_tmd.studies.frequency.peak_frf_batch`).
    lo, hi : ndarray, shape (3,)
        Search box of (m_a kg, k_a N/m, b_a N s/m), all > 0; ``lo == hi`` fixes one.
    max_stroke : float
        Largest allowed TMD stroke max |z2 - z1| at any of the poses, m (every TMD's).
    n_tmds : int
        TMDs per design (1 to :data:`~cdpr_tmd.model.case.MAX_TMDS`), each searched in
        the box ``[lo, hi]``.
    max_total_mass : float
        Largest total TMD mass of a design, kg (a penalty; ``inf``: none).
    scenarios : tuple of Case
        With uncertainty (``docs/uncertainty.md``): the objective's scenarios, one case
        per ``[uncertainty]`` sample (its TMD replaced by each design), the same for every
        candidate (common random numbers); ``poses`` is then the configured pose only,
        where the stroke is checked.  Empty: the scenarios are ``poses``.
    tmd_factors : ndarray, shape (n_scenarios, 3), optional
        Each scenario's multipliers of the design's (m_a, k_a, b_a): the TMD's
        tolerances (None: 1).
    risk, quantile, confidence, spec : float
        The ``mean_plus_std`` multiple, the ``quantile`` objective's quantile, and the
        ``chance`` objective's smallest P(T <= ``spec``) (``spec`` in s).
    frf_level : float
        ``"peak_frf"``: the harmonic force's amplitude F, N (> 0).
    frf_grid : FrequencyGrid, optional
        ``"peak_frf"``: the curve's frequency range (Hz), harmonics, step and point
        budget (:class:`~cdpr_tmd.studies.frequency.FrequencyGrid`; its ``levels`` are
        not used).
    """

    case: Case
    poses: tuple[tuple[float, float], ...]
    objective: str
    metric: str
    lo: np.ndarray
    hi: np.ndarray
    max_stroke: float
    n_tmds: int = 1
    max_total_mass: float = math.inf
    scenarios: tuple[Case, ...] = ()
    tmd_factors: np.ndarray | None = None
    risk: float = 1.0
    quantile: float = 0.9
    confidence: float = 0.9
    spec: float = math.inf
    frf_level: float = 0.0
    frf_grid: FrequencyGrid | None = None

    def __post_init__(self) -> None:
        if self.objective not in OPTIMIZE_OBJECTIVES:
            raise ValueError(f"objective must be one of {OPTIMIZE_OBJECTIVES}")
        if self.metric not in OPTIMIZE_METRICS:
            raise ValueError(f"metric must be one of {OPTIMIZE_METRICS}")
        if not self.poses:
            raise ValueError("the problem needs at least one pose")
        lo, hi = np.asarray(self.lo, float), np.asarray(self.hi, float)
        if lo.shape != (3,) or hi.shape != (3,) or np.any(lo <= 0) or np.any(hi < lo):
            raise ValueError("lo and hi must be 3 values with 0 < lo <= hi")
        if not 1 <= int(self.n_tmds) <= MAX_TMDS:
            raise ValueError(f"n_tmds must be 1 to {MAX_TMDS}, got {self.n_tmds!r}")
        if not self.max_total_mass > 0.0:
            raise ValueError("max_total_mass must be > 0 kg")
        if self.metric == "peak_frf" and not (self.frf_level > 0.0 and self.frf_grid is not None):
            raise ValueError('metric "peak_frf" needs frf_level > 0 N and a frf_grid')
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    @property
    def lower(self) -> np.ndarray:
        """The design's low ends, shape (3 n_tmds,): ``lo`` for each TMD."""
        return np.tile(self.lo, self.n_tmds)

    @property
    def upper(self) -> np.ndarray:
        """The design's high ends, shape (3 n_tmds,)."""
        return np.tile(self.hi, self.n_tmds)

    @property
    def free(self) -> np.ndarray:
        """Which design values are searched (bool, shape (3 n_tmds,)): (mass, stiffness,
        damping) of each TMD in turn."""
        return self.upper > self.lower

    @property
    def penalty(self) -> float:
        """The value of a response that does not settle (or, for ``"rms"``, is not
        finite): ``solver.t_max``, s (taken as m for ``"rms"``: far above any response
        the model's domain holds; for ``chance``, whose objective is a mass, also at
        least twice the box's largest total mass, kg)."""
        if self.objective == "chance":
            return max(float(self.case.solver.t_max), 2.0 * self.mass_cap)
        return float(self.case.solver.t_max)

    @property
    def unit(self) -> str:
        """The metric's unit: ``"m"`` for ``"rms"`` and ``"peak_frf"``, else ``"s"``."""
        return "m" if self.metric in AMPLITUDE_METRICS else "s"

    @property
    def mass_cap(self) -> float:
        """The largest total TMD mass of the box, kg (``hi`` of the mass per TMD, or
        ``max_total_mass``)."""
        return min(float(self.hi[0]) * self.n_tmds, self.max_total_mass)

    def scenario_cases(self) -> list[Case]:
        """The objective's scenarios: the cases at ``poses``, or ``scenarios``."""
        if self.scenarios:
            return list(self.scenarios)
        return [self.case.at_pose(float(x), float(y)) for x, y in self.poses]


def design_tmds(case: Case, design) -> tuple:
    """The TMDs of one design on ``case`` (:func:`design_case`), as the sequence
    :meth:`Case.with_tmds <cdpr_tmd.model.case.Case.with_tmds>` takes: ``design`` is
    ``(m_a kg, k_a N/m, b_a N s/m)`` per TMD, ``3 k`` values, a TMD whose mass is NaN
    left out.  One TMD replaces ``case.tmd``'s values (its other fields, and
    ``case``'s extra TMDs, kept); several replace every TMD (each a copy of
    ``case.tmd`` with the values changed)."""
    d = np.asarray(design, dtype=float).reshape(-1, 3)
    d = d[np.isfinite(d[:, 0])]
    if d.shape[0] == 1:
        m, k, b = map(float, d[0])
        one = dataclasses.replace(case.tmd, schedule="", mass=m, stiffness=k, damping=b,
                                  enabled=True)  # fmt: skip
        return (one, *case.extra_tmds)
    base = dataclasses.replace(case.tmd, enabled=True, schedule="")
    return tuple(
        dataclasses.replace(base, mass=float(m), stiffness=float(k), damping=float(b))
        for m, k, b in d
    )


def design_case(case: Case, design) -> Case:
    """``case`` with the TMDs of one design: ``(m_a kg, k_a N/m, b_a N s/m)`` per TMD,
    ``3 k`` values; a TMD whose mass is NaN is left out (a design with fewer TMDs in a
    wider table).  One TMD replaces ``case.tmd``'s values (its other fields kept);
    several replace every TMD (each a copy of ``case.tmd`` with the values changed)."""
    return case.with_tmds(design_tmds(case, design))


def design_cases(cases: Sequence[Case], designs: np.ndarray, factors=None) -> list[Case]:
    """Every design of ``designs`` (n, 3 k) on every case of ``cases``, design-major:
    ``[design_case(c, t) for t in designs for c in cases]`` (with ``factors``, shape
    (len(cases), 3 k): design ``t * factors[j]`` on case ``j``), equal to it, but the
    TMDs of a design built once for the cases that share their TMD fields (the poses of
    one case): an optimiser's population at many poses."""
    designs = np.atleast_2d(np.asarray(designs, dtype=float))
    out: list[Case] = []
    for t in designs:
        built: dict[tuple, tuple] = {}
        for j, c in enumerate(cases):
            if factors is not None:
                out.append(design_case(c, t * factors[j]))
                continue
            key = (id(c.tmd), id(c.extra_tmds))
            if key not in built:
                built[key] = design_tmds(c, t)
            out.append(c.with_tmds(built[key]))
    return out


def linear_stroke(case: Case, tmd: np.ndarray) -> np.ndarray:
    """The stroke proxy: max |z_j - z1| over the TMDs j of the linear model (eqs.
    15-16 at ``case``'s pose, one TMD per (m, k, b) triple) after the configured
    excitation's impulse, m, for many designs at once.

    Exact for the linear model (eigen-decomposition of its state matrix,
    :meth:`~cdpr_tmd.model.linear.LinearTMDs.state_matrix`), sampled
    at :data:`LINEAR_STROKE_SAMPLES` times over :data:`LINEAR_STROKE_PERIODS` periods of
    the platform alone (each ``exp(lam t)`` the product of two, :data:`STROKE_BLOCK`:
    within 6e-15 relative of the direct formula on a ``reproduce``'s 1076 calls, tested
    to 1e-12; the sum over modes is a NumPy matrix product, so another BLAS may round
    its last bits differently).  A pulse excitation is
    replaced by an impulse of its integral; any other load (and a moving frame) is simulated as configured
    (:func:`_linear_forced_stroke`).
    The nonlinear model's stroke differs from it by up to about 25 % (docs/optimize.md);
    :func:`exact_stroke` checks the final candidates.

    Parameters
    ----------
    case : Case
    tmd : ndarray, shape (n, 3 k)
        (m_a kg, k_a N/m, b_a N s/m) per TMD, k TMDs per design (a NaN mass: no TMD).

    Returns
    -------
    ndarray, shape (n,)
        m.
    """
    tmd = np.atleast_2d(np.asarray(tmd, dtype=float))
    lp = linear_parameters(case.with_tmds(case.tmds[:1]))
    e = case.excitation
    if e.kind not in PULSE_KINDS or case.base.active:
        return _linear_forced_stroke(case, lp, tmd)
    if e.kind == "impulse":
        j = e.impulse
    elif e.kind == "half_sine":
        j = 2.0 * e.peak_force * e.duration / math.pi
    else:
        j = e.peak_force * e.duration
    trip = tmd.reshape(tmd.shape[0], -1, 3)
    on, lam, vec = _modes(lp, trip)
    n, k = on.shape
    ns = 2 + 2 * k
    x0 = np.zeros((n, ns, 1), dtype=complex)
    x0[:, 1, 0] = j / lp.m_e
    c = np.linalg.solve(vec, x0)[..., 0]
    stop = LINEAR_STROKE_PERIODS * 2.0 * math.pi / lp.natural_frequency()
    m = LINEAR_STROKE_SAMPLES
    # z_q(t) = Re sum_r rel_qr exp(lam_r t), the TMD q's stroke, at t = (b B + i) dt:
    # exp(lam (b B + i) dt) = exp(lam b B dt) exp(lam i dt), so the sum is, per design,
    # one real product of (k nb, 2 ns) by (2 ns, B): exponentials of (nb + B) times
    # per mode instead of m, and no (n, ns, m) complex array.
    dt = stop / (m - 1)
    nb = -(-m // STROKE_BLOCK)
    p = np.exp(lam[:, :, None] * (np.arange(STROKE_BLOCK) * dt))  # (n, ns, B)
    q = np.exp(lam[:, :, None] * (np.arange(nb) * (STROKE_BLOCK * dt)))  # (n, ns, nb)
    rel = (vec[:, 2::2, :] - vec[:, :1, :]) * c[:, None, :]  # (n, k, ns)
    r = (rel[:, :, None, :] * q.transpose(0, 2, 1)[:, None, :, :]).reshape(n, k * nb, ns)
    lhs = np.concatenate([r.real, -r.imag], axis=2)  # (n, k nb, 2 ns)
    rhs = np.concatenate([p.real, p.imag], axis=1)  # (n, 2 ns, B)
    z = np.matmul(lhs, rhs).reshape(n, k, nb * STROKE_BLOCK)[:, :, :m]
    return np.where(on, np.abs(z).max(axis=2, initial=0.0), 0.0).max(axis=1, initial=0.0)


#: The metrics that are amplitudes (m), computed beside the engine's rows, not times.
AMPLITUDE_METRICS = ("rms", "peak_frf")
#: The excitations :func:`linear_stroke` takes as an impulse (a pulse: of its integral).
PULSE_KINDS = ("impulse", "half_sine", "rectangular")
#: Samples per period of the linear system's highest frequency (and of the load's) of
#: the forced stroke proxy (:func:`_linear_forced_stroke`), and most samples.
FORCED_STROKE_PER_PERIOD = 100
FORCED_STROKE_MAX_SAMPLES = 100_000


def _modes(lp, trip: np.ndarray):
    """Which TMD slots of the designs ``trip`` (n, k, 3: m_a, k_a, b_a; a NaN mass: no
    TMD) are present (n, k), and the eigenvalues (n, 2 + 2k) and eigenvectors of their
    linear state matrices (eqs. 15-16 at ``lp``)."""
    on = np.isfinite(trip[:, :, 0])  # (n, k): the TMDs present
    ma = np.where(on, trip[:, :, 0], 1.0)  # an absent TMD: an inert slot
    ka = np.where(on, trip[:, :, 1], 0.0)
    ba = np.where(on, trip[:, :, 2], 0.0)
    n, k = on.shape
    ns = 2 + 2 * k
    # LinearTMDs(lp.m_e, lp.k_e, lp.b_e, tmds).state_matrix() of every design at once,
    # the same operations in the same order (bit-identical).
    a = np.zeros((n, ns, ns))
    a[:, 0, 1] = 1.0
    k_sum, b_sum = (ka[:, 0], ba[:, 0]) if k else (0.0, 0.0)
    for q in range(1, k):
        k_sum, b_sum = k_sum + ka[:, q], b_sum + ba[:, q]
    a[:, 1, 0] = -(lp.k_e + k_sum) / lp.m_e
    a[:, 1, 1] = -(lp.b_e + b_sum) / lp.m_e
    for q in range(k):
        z, v = 2 + 2 * q, 3 + 2 * q
        a[:, 1, z], a[:, 1, v] = ka[:, q] / lp.m_e, ba[:, q] / lp.m_e
        a[:, z, v] = 1.0
        a[:, v, 0], a[:, v, 1] = ka[:, q] / ma[:, q], ba[:, q] / ma[:, q]
        a[:, v, z], a[:, v, v] = -ka[:, q] / ma[:, q], -ba[:, q] / ma[:, q]
    lam, vec = np.linalg.eig(a)
    return on, lam, vec


def _linear_forced_stroke(case: Case, lp, tmd: np.ndarray) -> np.ndarray:
    """The stroke proxy under the configured load and frame motion: max |z_j - z1| of
    the linear model (eqs. 15-16 at the pose) driven by ``f(t) + k_e z_b(t)`` (N: the
    force on the platform, and the linearised cables pulling towards the moving frame,
    whose linear damping is zero), m, shape (n,).

    Exact in modal coordinates for a force held constant over each sample (zero-order
    hold, :func:`scipy.signal.lfilter` per mode) on ``[0, min(t_max, end + 12 periods)]``
    (``end``: the load's and the frame's; :data:`FORCED_STROKE_PER_PERIOD` samples per
    period of the system's and the load's highest frequency, at most
    :data:`FORCED_STROKE_MAX_SAMPLES`)."""
    from scipy.signal import lfilter

    from cdpr_tmd.model import loads
    from cdpr_tmd.numerics.forced import drive_end

    trip = tmd.reshape(tmd.shape[0], -1, 3)
    on, lam, vec = _modes(lp, trip)
    n, k = on.shape
    out = np.zeros(n)
    if n == 0:
        return out
    period = 2.0 * math.pi / lp.natural_frequency()
    end = drive_end(case)
    t_max = float(case.solver.t_max)
    horizon = min(t_max, end + LINEAR_STROKE_PERIODS * period) if math.isfinite(end) else t_max
    f_hi = max(float(np.max(np.abs(lam.imag))) / (2.0 * math.pi), 1.0 / period,
               loads.highest_frequency(case.excitation),
               loads.highest_frequency(case.base) if case.base.active else 0.0)  # fmt: skip
    m = int(
        min(
            FORCED_STROKE_MAX_SAMPLES, max(2, math.ceil(horizon * f_hi * FORCED_STROKE_PER_PERIOD))
        )
    )
    t = np.linspace(0.0, horizon, m + 1)
    dt = t[1] - t[0]
    mid = t[:-1] + 0.5 * dt  # the force held over each interval: its midpoint value
    u = loads.force(case.excitation, mid)
    if case.base.active:
        u = u + lp.k_e * loads.force(case.base, mid)
    beta = np.linalg.solve(vec, np.eye(vec.shape[1])[:, 1:2] / lp.m_e)[..., 0]  # (n, ns)
    for i in range(n):
        q = np.empty((vec.shape[1], m + 1), dtype=complex)
        for r in range(vec.shape[1]):
            a = np.exp(lam[i, r] * dt)
            g = (a - 1.0) / lam[i, r] if lam[i, r] != 0 else dt
            q[r, 0] = 0.0
            q[r, 1:] = lfilter([g * beta[i, r]], [1.0, -a], u)
        for j in range(k):
            if on[i, j]:
                rel = ((vec[i, 2 + 2 * j, :] - vec[i, 0, :]) @ q).real
                out[i] = max(out[i], float(np.max(np.abs(rel))))
    return out


def exact_stroke(case: Case) -> float:
    """The TMD stroke max |z_j - z1| of ``case``'s response in its own model, m (the
    largest over its TMDs j).

    The maximum over a sampled trajectory (as :func:`~cdpr_tmd.numerics.engine.simulate`
    with ``t_eval`` samples it) on ``[0, max(1 s, 1.25 x settling time)]`` (``t_end``
    when not settled) at most :data:`STROKE_SAMPLE_DT` apart (at most
    :data:`STROKE_MAX_SAMPLES`): a lower bound of the true maximum, within about 1e-5
    relative of it.  NaN without a TMD or when no sample is finite.
    """
    return float(exact_strokes([case])[0])


def exact_strokes(cases: Sequence[Case]) -> np.ndarray:
    """:func:`exact_stroke` of each case, m, shape (len(cases),), equal to it: the
    settling runs of every case as one :func:`~cdpr_tmd.numerics.engine.simulate_batch`
    call (the results are the same for every lane count), then each case's trajectory
    sampled on its own horizon (:func:`~cdpr_tmd.numerics.engine.sample_batch`, the
    integration ending at the horizon, as :func:`~cdpr_tmd.numerics.engine.simulate`
    samples it)."""
    cases = list(cases)
    out = np.full(len(cases), math.nan)
    on = [i for i, c in enumerate(cases) if c.tmd.enabled]
    if not on:
        return out
    rows = simulate_batch([cases[i] for i in on])
    for i, r in zip(on, rows, strict=True):
        case = cases[i]
        ref = r.settling_time if r.settled else r.t_end
        horizon = max(1.0, 1.25 * ref)
        n = min(STROKE_MAX_SAMPLES, int(math.ceil(horizon / STROKE_SAMPLE_DT)) + 1)
        t = np.linspace(0.0, horizon, n)
        # simulate's sampling pass: no early stop, the integration ends at the last sample.
        long = case.replace(
            solver=dataclasses.replace(case.solver, t_max=max(float(t[-1]), 1e-12))
        )
        d = np.array(tmd_strokes(case, sample_batch([long], t)[0]))  # every TMD's
        d = d[np.isfinite(d)]
        out[i] = float(d.max()) if d.size else math.nan
    return out


def aggregate(values: np.ndarray, objective: str, *, risk: float = 1.0,
              quantile: float = 0.9) -> np.ndarray:  # fmt: skip
    """The objective over the scenarios (poses or uncertainty samples): ``values``
    (n, n_scenarios) in s, reduced along axis 1 by the single pose, the mean, the
    maximum (``"worst"``), the 90th percentile (linear interpolation, NumPy's default),
    the mean plus ``risk`` standard deviations (ddof 0) or the ``quantile`` quantile
    (linear interpolation).  (``chance`` is not an aggregate of the times:
    :class:`Evaluator`.)"""
    if objective == "pose":
        return values[:, 0]
    if objective == "mean":
        return values.mean(axis=1)
    if objective == "worst":
        return values.max(axis=1)
    if objective == "p90":
        return np.percentile(values, 90.0, axis=1)
    if objective == "mean_plus_std":
        return values.mean(axis=1) + risk * values.std(axis=1)
    if objective == "quantile":
        return np.quantile(values, quantile, axis=1)
    raise ValueError(f"unknown objective {objective!r}")


def chance_objective(problem: Problem, times: np.ndarray, total_mass: np.ndarray) -> np.ndarray:
    """The ``chance`` objective: a design's total TMD mass (kg) where P(T <= spec) over
    the scenarios (``times`` (n, n_scenarios), s) is at least ``confidence``, else
    ``mass_cap x (1 + confidence - P)``: worse than every feasible design and
    decreasing towards the constraint."""
    p = np.mean(times <= problem.spec, axis=1)
    short = problem.mass_cap * (1.0 + problem.confidence - p)
    return np.where(p >= problem.confidence, total_mass, short)


@dataclass
class Evaluation:
    """The outcome of evaluating TMDs over a problem's poses.

    Attributes
    ----------
    tmd : ndarray, shape (n, 3 k)
        (m_a kg, k_a N/m, b_a N s/m) of each of the k TMDs of a design.
    settling_time, certified_time : ndarray, shape (n, n_poses)
        s; NaN where not settled.
    objective : ndarray, shape (n,)
        The metric aggregated over the poses, s (m for ``"rms"``; a pose that did not
        settle counts as ``solver.t_max``).
    stroke_proxy : ndarray, shape (n,)
        :func:`linear_stroke`, the largest over the poses, m.
    metric : ndarray, shape (n, n_poses)
        The problem's metric at each pose (:func:`metric_values`; NaN where not
        defined), s or m.
    """

    tmd: np.ndarray
    settling_time: np.ndarray
    certified_time: np.ndarray
    objective: np.ndarray
    stroke_proxy: np.ndarray
    metric: np.ndarray | None = None

    @property
    def total_mass(self) -> np.ndarray:
        """Each design's total TMD mass, kg, shape (n,)."""
        return np.nansum(self.tmd.reshape(self.tmd.shape[0], -1, 3)[:, :, 0], axis=1)

    def penalised(
        self, max_stroke: float, penalty: float, max_total_mass: float = math.inf
    ) -> np.ndarray:
        """The objective, with a proxy stroke above ``max_stroke`` (m) replaced by
        ``penalty x (1 + excess / max_stroke)`` (s): worse than every feasible point and
        decreasing towards the constraint; likewise a total mass above
        ``max_total_mass`` (kg), its relative excess added."""
        excess = np.maximum(self.stroke_proxy - max_stroke, 0.0) / max_stroke
        if math.isfinite(max_total_mass):
            excess = excess + np.maximum(self.total_mass - max_total_mass, 0.0) / max_total_mass
        return np.where(excess > 0.0, penalty * (1.0 + excess), self.objective)


class Evaluator:
    """Evaluates populations of TMDs over a :class:`Problem`'s poses, one batch call per
    population, counting the simulations; with a :class:`~cdpr_tmd.studies.searchlog.
    SearchLog`, each batch is checkpointed (and a rerun takes the saved ones)."""

    def __init__(
        self,
        problem: Problem,
        progress: Callable[[int], None] | None = None,
        log: SearchLog | None = None,
        backend: Backend = LOCAL,
    ):
        self.problem = problem
        self.progress = progress
        self.log = log if log is not None else no_log()
        self.backend = backend
        self.cases = problem.scenario_cases()
        #: Where the stroke is checked (the proxy and the exact one): the poses.
        self.stroke_cases = [problem.case.at_pose(float(x), float(y)) for x, y in problem.poses]
        self.n_simulations = 0

    def _designs(self, tmd: np.ndarray) -> list[Case]:
        """Every candidate at every scenario (candidate-major), the TMD tolerances of a
        scenario applied to the candidate's values."""
        f = self.problem.tmd_factors
        if f is None:
            return design_cases(self.cases, tmd)
        if len(f) != len(self.cases):
            raise ValueError("tmd_factors needs one row per scenario")
        return design_cases(self.cases, tmd, [np.tile(fs, self.problem.n_tmds) for fs in f])

    def __call__(self, tmd: np.ndarray) -> Evaluation:
        """Evaluate ``tmd`` (n, 3 k) at every pose: ``n x n_poses`` simulations, one batch."""
        p = self.problem
        tmd = np.atleast_2d(np.asarray(tmd, dtype=float))
        n, n_p = tmd.shape[0], len(self.cases)
        designs = self._designs(tmd)
        if p.metric in AMPLITUDE_METRICS:  # each one's amplitude beside the engine's rows
            got = self.log(tmd, lambda: np.column_stack(
                [self.backend(designs).raw, _amplitudes(p, self.backend, designs)]))  # fmt: skip
            res, amp = BatchResult(got[:, :-1]), got[:, -1]
        else:
            res = BatchResult(self.log(tmd, lambda: self.backend(designs).raw))
        self.n_simulations += n * n_p
        if self.progress is not None:
            self.progress(n * n_p)
        ts = res.settling_time.reshape(n, n_p)
        tc = res.certified_time.reshape(n, n_p)
        if p.metric in AMPLITUDE_METRICS:
            metric = amp.reshape(n, n_p)
        else:
            metric = metric_values(p, ts, tc)
        times = np.where(np.isfinite(metric), metric, p.penalty)
        if p.objective == "chance":
            total = np.nansum(tmd.reshape(n, -1, 3)[:, :, 0], axis=1)
            obj = chance_objective(p, np.where(np.isfinite(metric), metric, np.inf), total)
        else:
            obj = aggregate(times, p.objective, risk=p.risk, quantile=p.quantile)
        proxy = np.max([linear_stroke(c, tmd) for c in self.stroke_cases], axis=0)
        return Evaluation(tmd, ts, tc, obj, proxy, metric)


def metric_values(problem: Problem, ts: np.ndarray, tc: np.ndarray) -> np.ndarray:
    """The problem's metric from the settling times ``ts`` and certified times ``tc``
    (s, any shape; NaN where not settled): ``ts``, ``tc``, or for ``"residual_settling"``
    the settling time after the load (and the frame's motion) ends, ``max(0, ts - end)``
    (``docs/loads.md``).  ``"rms"`` and ``"peak_frf"`` are computed, not derived
    (:func:`_amplitudes`)."""
    if problem.metric == "certified":
        return tc
    if problem.metric == "residual_settling":
        from cdpr_tmd.numerics.forced import drive_end

        return np.maximum(ts - drive_end(problem.case), 0.0)  # NaN stays NaN
    return ts


def _amplitudes(problem: Problem, backend: Backend, cases: list[Case]) -> np.ndarray:
    """The amplitude metric of each case (m, shape (len(cases),)): the rms of z1
    (:func:`~cdpr_tmd.numerics.forced.rms_z1_batch`) or the nonlinear FRF's peak at
    ``problem.frf_level`` (:func:`~cdpr_tmd.studies.frequency.peak_frf_batch`, NaN where
    the curve fails), on ``backend``'s executor in chunks of its chunk size when it has
    one (:meth:`~cdpr_tmd.studies.runner.Backend.map`: the whole population at once, so
    a cluster continues its curves in parallel)."""
    from functools import partial

    from cdpr_tmd.numerics.forced import rms_z1_batch
    from cdpr_tmd.studies.frequency import peak_frf_batch

    if problem.metric == "peak_frf":
        fn = partial(peak_frf_batch, level=problem.frf_level, grid=problem.frf_grid)
    else:
        fn = rms_z1_batch
    return backend.map(fn, cases)


def _to_tmd(problem: Problem, u: np.ndarray) -> np.ndarray:
    """Points ``u`` (n, n_free) in log space to designs (n, 3 n_tmds), fixed values
    inserted."""
    u = np.atleast_2d(u)
    out = np.tile(problem.lower, (u.shape[0], 1))
    free = problem.free
    # exp(ln(v)) may miss v by an ulp: clipped, a bound stays inside the box.
    out[:, free] = np.clip(np.exp(u), problem.lower[free], problem.upper[free])
    return out


@dataclass
class OptimizeResult:
    """What :func:`optimize_tmd` found.

    Attributes
    ----------
    tmd : ndarray, shape (3 n_tmds,)
        The optimum (m_a kg, k_a N/m, b_a N s/m), each TMD in turn.
    objective : float
        Its objective value, s.
    stroke : float
        Its exact stroke (:func:`exact_stroke`), the largest over the poses, m.
    stroke_ok : bool
        ``stroke <= max_stroke``; False only if none of the checked candidates met it
        (then the optimum is the candidate of least stroke excess).
    history : ndarray, shape (n_batches,)
        Best penalised objective so far after each batch (the initial population, each
        generation, each polish round), s.
    history_phase : ndarray of str, shape (n_batches,)
        ``"evolution"`` or ``"polish"`` per batch.
    candidates : ndarray, shape (k, 3)
        The distinct best points whose exact stroke was checked, best first.
    candidate_objective, candidate_stroke, candidate_proxy : ndarray, shape (k,)
        Their objective (s), exact stroke and proxy stroke (m).
    n_simulations : int
        Simulations run (trajectories included).
    n_evaluations : int
        TMDs evaluated by the search.
    """

    tmd: np.ndarray
    objective: float
    stroke: float
    stroke_ok: bool
    history: np.ndarray
    history_phase: np.ndarray
    candidates: np.ndarray
    candidate_objective: np.ndarray
    candidate_stroke: np.ndarray
    candidate_proxy: np.ndarray
    n_simulations: int
    n_evaluations: int
    extra: dict = field(default_factory=dict)


def optimize_tmd(
    problem: Problem,
    *,
    popsize: int = 15,
    generations: int = 30,
    seed: int = 1,
    polish_points: int = 5,
    polish_rounds: int = 3,
    polish_span: float = 0.1,
    candidates: int = 8,
    progress: Callable[[int], None] | None = None,
    log: SearchLog | None = None,
    backend: Backend = LOCAL,
    seeds: np.ndarray | None = None,
) -> OptimizeResult:
    """The TMD that minimises ``problem``'s objective: differential evolution, then a
    grid polish, then the exact stroke check.

    0. ``seeds`` (designs such as closed-form tunings) are evaluated first, as one
       batch: they compete with everything the search finds, and the polish may start
       from one of them, inside or outside the box (the polish grids then span the box
       widened to hold it), so the result is never worse than the best seed (stroke
       permitting: step 3 still prefers a candidate within ``max_stroke``).

    1. :func:`scipy.optimize.differential_evolution` (``best1bin``, Latin-hypercube
       start, ``vectorized=True``, deferred updating, ``tol = 0`` so it runs every
       generation, no gradient polish) over ``ln`` of each free parameter within
       ``[lo, hi]``; each population (``popsize x`` free parameters) is one batch of
       the compiled engine over all poses.  The function minimised is
       :meth:`Evaluation.penalised` (not settled: ``solver.t_max``; proxy stroke over
       the limit: more).
    2. ``polish_rounds`` grids of ``polish_points`` values per free parameter, evenly
       spaced in ``ln`` over ``best x/ (1 + polish_span)`` in the first round (clipped
       to the box), each later round spanning one step of the previous grid on each
       side of the best point so far; each grid is one batch.  With several TMDs,
       each round polishes one TMD's free values after the other.
    3. The ``candidates`` best distinct points of everything evaluated get their exact
       stroke (:func:`exact_stroke`, at every pose); the optimum is the best of them
       within ``max_stroke``.

    Parameters
    ----------
    problem : Problem
    popsize : int
        Candidates per generation per free parameter (SciPy's ``popsize``).
    generations : int
        Generations after the initial population (SciPy's ``maxiter``).
    seed : int
        Seeds the evolution (:func:`numpy.random.default_rng`).
    polish_points, polish_rounds : int
        See step 2 (``polish_rounds = 0``: no polish).
    polish_span : float
        Relative half-width of the first polish grid.
    candidates : int
        How many points get the exact stroke check.
    progress : callable, optional
        ``progress(n)`` after each batch of ``n`` simulations.
    log : SearchLog, optional
        Checkpoints every batch (the initial population, each generation, each polish
        grid): a rerun after an interruption resumes, bit-identical.
    backend : Backend
        Where each population's batch runs (:class:`~cdpr_tmd.studies.runner.Backend`:
        here, or in chunks on an executor; the same results).
    seeds : ndarray, shape (k, 3 n_tmds), optional
        Designs (m_a kg, k_a N/m, b_a N s/m per TMD) evaluated as candidates; their
        fixed values (``lo == hi``) must be the problem's.

    Returns
    -------
    OptimizeResult
    """
    ev = Evaluator(problem, progress, log, backend)
    free = problem.free
    n_free = int(free.sum())
    seen_tmd: list[np.ndarray] = []
    seen_obj: list[np.ndarray] = []
    seen_proxy: list[np.ndarray] = []
    history: list[float] = []
    phases: list[str] = []
    best = [math.inf]

    def run(tmd: np.ndarray, phase: str) -> np.ndarray:
        e = ev(tmd)
        f = e.penalised(problem.max_stroke, problem.penalty, problem.max_total_mass)
        seen_tmd.append(e.tmd)
        seen_obj.append(f)
        seen_proxy.append(e.stroke_proxy)
        best[0] = min(best[0], float(f.min()))
        history.append(best[0])
        phases.append(phase)
        return f

    if seeds is not None:
        seeds = np.atleast_2d(np.asarray(seeds, dtype=float))
        run(seeds, "evolution")
    if n_free == 0:
        run(problem.lower[None, :], "evolution")
    else:
        lo_u, hi_u = np.log(problem.lower[free]), np.log(problem.upper[free])
        differential_evolution(
            lambda u: run(_to_tmd(problem, u.T), "evolution"),
            list(zip(lo_u, hi_u, strict=True)),
            popsize=popsize,
            maxiter=generations,
            tol=0.0,
            atol=0.0,
            rng=np.random.default_rng(seed),
            polish=False,
            init="latinhypercube",
            updating="deferred",
            vectorized=True,
        )
        all_tmd, all_f = np.vstack(seen_tmd), np.concatenate(seen_obj)
        centre = np.log(all_tmd[int(np.argmin(all_f)), free])
        best_f = float(all_f.min())
        half = np.full(n_free, math.log1p(polish_span))
        # The polish may start from a seed outside the box: the box widens to hold it.
        lo_u, hi_u = np.minimum(lo_u, centre), np.maximum(hi_u, centre)
        # The free values of each TMD (one block for one TMD).
        owner = np.repeat(np.arange(problem.n_tmds), 3)[free]
        blocks = [np.flatnonzero(owner == q) for q in range(problem.n_tmds)]
        blocks = [b for b in blocks if b.size]
        for _ in range(polish_rounds):
            lo = np.maximum(centre - half, lo_u)
            hi = np.minimum(centre + half, hi_u)
            for blk in blocks:
                axes = [np.linspace(lo[i], hi[i], polish_points) for i in blk]
                sub = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
                grid = np.tile(centre, (sub.shape[0], 1))
                grid[:, blk] = sub
                f = run(_to_tmd(problem, grid), "polish")
                j = int(np.argmin(f))
                if f[j] < best_f:
                    best_f, centre = float(f[j]), grid[j]
            half = (hi - lo) / (polish_points - 1)
    all_tmd = np.vstack(seen_tmd)
    all_f = np.concatenate(seen_obj)
    all_p = np.concatenate(seen_proxy)
    order = np.argsort(all_f, kind="stable")
    picked: list[int] = []
    for i in order:
        if len(picked) >= candidates:
            break
        if not any(np.array_equal(all_tmd[i], all_tmd[j]) for j in picked):
            picked.append(int(i))
    cand = all_tmd[picked]
    strokes = ev.backend.map(exact_strokes, design_cases(ev.stroke_cases, cand))
    # Python's max, as per candidate before: a NaN pose counts as it did.
    strokes = np.array(
        [max(row) for row in strokes.reshape(len(cand), len(ev.stroke_cases)).tolist()]
    )
    n_traj = len(picked) * len(ev.stroke_cases)
    if progress is not None:
        progress(n_traj)
    ok = strokes <= problem.max_stroke
    k = int(np.argmax(ok)) if ok.any() else int(np.nanargmin(strokes - problem.max_stroke))
    return OptimizeResult(
        tmd=cand[k].copy(),
        objective=float(all_f[picked[k]]),
        stroke=float(strokes[k]),
        stroke_ok=bool(ok[k]),
        history=np.asarray(history),
        history_phase=np.asarray(phases, dtype=str),
        candidates=cand,
        candidate_objective=all_f[picked],
        candidate_stroke=strokes,
        candidate_proxy=all_p[picked],
        n_simulations=ev.n_simulations + n_traj,
        n_evaluations=int(all_tmd.shape[0]),
    )


def evaluate_designs(
    problem: Problem,
    tmds: np.ndarray,
    progress: Callable[[int], None] | None = None,
    log: SearchLog | None = None,
    backend: Backend = LOCAL,
) -> dict[str, np.ndarray]:
    """Each TMD of ``tmds`` (n, 3) evaluated the same way: settling and certified time at
    the configured pose, the objective over the problem's poses (with the same metric),
    and the exact stroke at the configured pose.

    Returns
    -------
    dict
        ``settling_time``, ``certified_time``, ``objective`` (s, shape (n,); NaN where
        not settled, the objective with ``solver.t_max`` for an unsettled pose),
        ``stroke`` (m), ``n_simulations``.
    """
    tmds = np.atleast_2d(np.asarray(tmds, dtype=float))
    at_pose = dataclasses.replace(problem, poses=((problem.case.x, problem.case.y),),
                                  objective="pose", scenarios=(), tmd_factors=None)  # fmt: skip
    ev_pose = Evaluator(at_pose, progress, log, backend)
    ev_obj = Evaluator(problem, progress, log, backend)
    e0 = ev_pose(tmds)
    e1 = ev_obj(tmds)
    strokes = backend.map(exact_strokes, [design_case(problem.case, t) for t in tmds])
    if progress is not None:
        progress(len(tmds))
    return {
        "settling_time": e0.settling_time[:, 0],
        "certified_time": e0.certified_time[:, 0],
        "objective": e1.objective,
        "stroke": strokes,
        "n_simulations": ev_pose.n_simulations + ev_obj.n_simulations + len(tmds),
    }


def workspace_times(
    case: Case,
    tmds: np.ndarray,
    xs: np.ndarray,
    ys: np.ndarray,
    progress: Callable[[int], None] | None = None,
    log: SearchLog | None = None,
    backend: Backend = LOCAL,
) -> tuple[np.ndarray, np.ndarray]:
    """Settling and certified times of each design (n, 3 k; :func:`design_case`) at
    every pose of the grid, one batch: two arrays of shape (n, ny, nx), s (NaN where
    not settled)."""
    tmds = np.atleast_2d(np.asarray(tmds, dtype=float))
    poses = [case.at_pose(float(x), float(y)) for y in ys for x in xs]
    log = log if log is not None else no_log()
    res = BatchResult(log(tmds, lambda: backend(
        design_cases(poses, tmds)).raw))  # fmt: skip
    if progress is not None:
        progress(len(tmds) * len(poses))
    shape = (tmds.shape[0], len(ys), len(xs))
    return res.settling_time.reshape(shape), res.certified_time.reshape(shape)


def detuning(
    problem: Problem,
    tmds: np.ndarray,
    factors: Sequence[float] = DETUNING_FACTORS,
    progress: Callable[[int], None] | None = None,
    log: SearchLog | None = None,
    backend: Backend = LOCAL,
) -> dict[str, np.ndarray]:
    """Each design of ``tmds`` (n, 3 k) with its masses and stiffnesses off by every
    pair of relative errors of ``factors`` (every TMD of a design off alike; the
    damping as designed), evaluated at the
    configured pose and over ``problem``'s poses, one batch.

    Returns
    -------
    dict
        ``pose_time`` (metric at the configured pose, s, NaN where not settled) and
        ``objective`` (the problem's objective, s), each shape (n, n_f, n_f) over
        (design, mass error, stiffness error); ``n_simulations``.
    """
    tmds = np.atleast_2d(np.asarray(tmds, dtype=float))
    f = np.asarray(factors, dtype=float)
    scale = np.array([[1 + a, 1 + b, 1.0] for a in f for b in f])  # (n_f^2, 3)
    pert = np.concatenate(
        [(t.reshape(-1, 3)[None] * scale[:, None]).reshape(len(scale), -1) for t in tmds]
    )
    poses = ((problem.case.x, problem.case.y), *problem.poses)
    if problem.scenarios:
        raise ValueError("detuning takes a problem over poses (no uncertainty scenarios)")
    both = dataclasses.replace(problem, poses=poses, objective="pose")
    ev = Evaluator(both, progress, log, backend)
    e = ev(pert)
    metric = e.metric
    shape = (tmds.shape[0], f.size, f.size)
    grid = np.where(np.isfinite(metric[:, 1:]), metric[:, 1:], problem.penalty)
    return {
        "pose_time": metric[:, 0].reshape(shape),
        "objective": aggregate(
            grid, problem.objective, risk=problem.risk, quantile=problem.quantile
        ).reshape(shape),
        "n_simulations": ev.n_simulations,
    }


def _one_tmd(problem: Problem, what: str) -> None:
    if problem.n_tmds != 1:
        raise ValueError(f"{what} takes designs of one TMD, the problem has {problem.n_tmds}")


def _monotone_front(mass: np.ndarray, objective: np.ndarray, rtol: float = 1e-6) -> np.ndarray:
    """Indices of the points (sorted by ``mass``) that form a strictly improving front:
    masses within ``rtol`` of each other count as one (the best objective kept), and a
    point is kept only if its objective is below that of every lighter kept point."""
    keep: list[int] = []
    for i in range(mass.size):
        if keep and mass[i] <= mass[keep[-1]] * (1.0 + rtol):
            if objective[i] < objective[keep[-1]]:
                keep[-1] = i
            else:
                continue
        elif keep and objective[i] >= objective[keep[-1]]:
            continue
        else:
            keep.append(i)
        while len(keep) > 1 and objective[keep[-1]] >= objective[keep[-2]]:
            keep.pop(-2)
    return np.asarray(keep, dtype=int)


def pareto_front(
    problem: Problem,
    *,
    population: int = 40,
    generations: int = 30,
    seed: int = 1,
    start: np.ndarray | None = None,
    progress: Callable[[int], None] | None = None,
    log: SearchLog | None = None,
    backend: Backend = LOCAL,
) -> dict[str, np.ndarray]:
    """The front of the objective against the mass ratio, by pymoo's NSGA-II.

    The initial population is a seeded Latin hypercube over the box, its first rows
    replaced by ``start`` (TMDs (k, 3), e.g. the single-objective optimum: NSGA-II on a
    small budget does not find the heavy end of a rugged front by itself).

    Two objectives, both minimised: the problem's objective (s; not settled counts as
    ``solver.t_max``) and the mass ratio ``m_a / m_e``; one inequality constraint, the
    proxy stroke (:func:`linear_stroke`) at most ``max_stroke``.  Variables: ``ln`` of
    each free parameter within the box.  Each population is one batch.  The front's
    points are evaluated once more and thinned to a strictly improving front (points
    of one mass within 1e-6 merged, the best kept), then get their exact stroke
    (:func:`exact_stroke` at every pose).

    Returns
    -------
    dict
        Over the front's points, sorted by mass ratio: ``tmd`` (k, 3), ``mass_ratio``,
        ``objective`` (s), ``stroke`` (exact, m), ``stroke_proxy`` (m); ``n_simulations``.
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.optimize import minimize

    _one_tmd(problem, "the Pareto front")
    free = problem.free
    if not free[0]:
        raise ValueError("the Pareto front against the mass ratio needs a free mass")
    ev = Evaluator(problem, progress, log, backend)
    m_e = problem.case.platform_mass

    class _TMDProblem(PymooProblem):
        def __init__(self) -> None:
            super().__init__(n_var=int(free.sum()), n_obj=2, n_ieq_constr=1,
                             xl=np.log(problem.lo[free]), xu=np.log(problem.hi[free]))  # fmt: skip

        def _evaluate(self, x, out, *args, **kwargs) -> None:
            e = ev(_to_tmd(problem, x))
            out["F"] = np.column_stack([e.objective, e.tmd[:, 0] / m_e])
            out["G"] = (e.stroke_proxy - problem.max_stroke)[:, None]

    from scipy.stats import qmc

    lo_u, hi_u = np.log(problem.lo[free]), np.log(problem.hi[free])
    x0 = qmc.scale(qmc.LatinHypercube(d=int(free.sum()), rng=np.random.default_rng(seed))
                   .random(population), lo_u, hi_u)  # fmt: skip
    if start is not None:
        st = np.log(np.atleast_2d(np.asarray(start, dtype=float))[:population, free])
        x0[: st.shape[0]] = np.clip(st, lo_u, hi_u)
    res = minimize(_TMDProblem(), NSGA2(pop_size=population, sampling=x0),
                   ("n_gen", generations + 1), seed=int(seed), verbose=False)  # fmt: skip
    if res.X is None:  # no feasible point
        x = np.empty((0, int(free.sum())))
    else:
        x = np.atleast_2d(res.X)
    tmd = _to_tmd(problem, x) if x.size else np.empty((0, 3))
    if tmd.size:
        tmd = tmd[np.argsort(tmd[:, 0], kind="stable")]
        e = ev(tmd)
        keep = _monotone_front(tmd[:, 0], e.objective)
        tmd, obj, proxy = tmd[keep], e.objective[keep], e.stroke_proxy[keep]
    else:
        obj = proxy = np.empty(0)
    strokes = np.array([max(exact_stroke(c.with_tmd(*map(float, t))) for c in ev.cases)
                        for t in tmd])  # fmt: skip
    if progress is not None and len(tmd):
        progress(len(tmd) * len(ev.cases))
    return {
        "tmd": tmd,
        "mass_ratio": tmd[:, 0] / m_e if tmd.size else np.empty(0),
        "objective": obj,
        "stroke": strokes,
        "stroke_proxy": proxy,
        "n_simulations": ev.n_simulations + len(tmd) * len(ev.cases),
    }


__all__ = [
    "OPTIMIZE_PARAMETERS",
    "Evaluation",
    "Evaluator",
    "OptimizeResult",
    "Problem",
    "aggregate",
    "design_case",
    "design_cases",
    "design_tmds",
    "detuning",
    "evaluate_designs",
    "exact_stroke",
    "exact_strokes",
    "linear_stroke",
    "optimize_tmd",
    "pareto_front",
    "workspace_times",
]


#: ``optimize.nc`` (the robust study's and the Pareto front's variables are optional:
#: run on demand).
SCHEMA = Schema(
    variables={
        "tmd": ("parameter",),
        "lower_bound": ("parameter",),
        "upper_bound": ("parameter",),
        "history": ("batch",),
        "candidate_tmd": ("candidate", "parameter"),
        "candidate_stroke": ("candidate",),
        "compared_tmd": ("compared", "parameter"),
        "compared_settling_time": ("compared",),
        "compared_certified_time": ("compared",),
        "compared_objective": ("compared",),
        "compared_stroke": ("compared",),
        "objective_pose_x": ("objective_pose",),
        "objective_pose_y": ("objective_pose",),
    },
    attrs=(
        "objective",
        "metric",
        "objective_value",
        "settling_time",
        "certified_time",
        "stroke",
        "stroke_ok",
        "pose_x",
        "pose_y",
        "platform_mass",
        "max_mass_ratio",
        "max_stroke",
        "seed",
        "n_evaluations",
        "n_simulations",
    ),
)
