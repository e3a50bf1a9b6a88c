"""Simulation engine: the adaptive driver with settling and early stop, the
compiled batch over all cores, and the Python API (:func:`simulate`,
:func:`simulate_batch`).

Layers: a :class:`~cdpr_tmd.case.Case` is *packed* into plain arrays
(:class:`PackedBatch`); :func:`run_packed` runs any slice of such a batch in one
compiled, parallel call (a chunk that a Dask worker can run as well); results come
back as arrays wrapped in :class:`BatchResult` / :class:`SimulationResult`.

Early stop (``docs/settling.md``): once the applied force has ended, the total
mechanical energy E never increases, and the cable potential U(z1) <= E grows
with |z1|; so when E < U(band) the platform can never leave the band again and
the integration stops.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from cdpr_tmd._util import nan_to_none
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.dynamics import (
    FORCE_HALF_SINE,
    FORCE_NONE,
    FORCE_RECTANGULAR,
    MODEL_LINEAR,
    MODEL_NONLINEAR,
    N_PARAMS,
    N_STATE,
    P_BA,
    P_BR,
    P_FAMP,
    P_FDUR,
    P_FKIND,
    P_KA,
    P_KLIN,
    P_MA,
    P_ME,
    P_MODEL,
    P_TMD,
    model_tuple,
    rhs,
    structure_potential,
    total_energy,
)
from cdpr_tmd.numerics.dopri5 import (
    ERROR_ORDER,
    MAX_FACTOR,
    MIN_FACTOR,
    SAFETY,
    dense_row,
    dense_value,
    dp5_step,
    error_norm,
    initial_step,
)
from cdpr_tmd.numerics.settling import reentry, step_max_abs

# Result status codes.
SETTLED = 0
NOT_SETTLED = 1
FAILED_NONFINITE = 2
FAILED_STEP_SIZE = 3
FAILED_MAX_STEPS = 4

STATUS_NAMES = {
    SETTLED: "settled",
    NOT_SETTLED: "not settled by t_max",
    FAILED_NONFINITE: "failed: non-finite state",
    FAILED_STEP_SIZE: "failed: step size underflow",
    FAILED_MAX_STEPS: "failed: solver.max_steps reached",
}

BAND_RELATIVE = 0
BAND_ABSOLUTE = 1

# Layout of one row of the output array.
O_STATUS = 0
O_SETTLING = 1  # settling time, s (NaN unless settled)
O_PEAK = 2  # largest |z1|, m
O_BAND = 3  # band half-width, m
O_T_END = 4  # time the integration stopped, s
O_STEPS = 5  # accepted steps
O_REJECTED = 6  # rejected steps
O_FEV = 7  # right-hand-side evaluations
O_E0 = 8  # initial (post-impulse) energy, J (for pulses: energy when the pulse ends)
O_E_END = 9  # energy at t_end, J
O_T_PEAK = 10  # time of the peak, s
O_LAST_REENTRY = 11  # last re-entry into the band seen, s (NaN if outside at the end)
N_OUT = 12


@njit(cache=True, error_model="numpy")
def _simulate(
    y0, p, l0, k, b, pt, t_max, rtol, atol, max_steps, band_mode, band_value,
    stop_early, t_eval, y_eval, out,
):  # fmt: skip
    """Integrate one case with settling tracking; fill ``out`` (length N_OUT).

    ``t_eval`` (increasing, may be empty) are times at which the dense output is
    written into ``y_eval`` (shape (len(t_eval), 4)); samples after the stop are NaN.
    """
    m = model_tuple(p, l0, k, b, pt)
    for i in range(y_eval.shape[0]):
        for j in range(4):
            y_eval[i, j] = np.nan
    y = (y0[0], y0[1], y0[2], y0[3])

    force_end = p[P_FDUR] if int(p[P_FKIND]) != FORCE_NONE else 0.0
    pulse_on = force_end > 0.0
    t = 0.0
    f = rhs(t, y, m, pulse_on)
    nfev = 1
    t_target = min(force_end, t_max) if pulse_on else t_max
    h = initial_step(t, y, f, t_target, m, pulse_on, rtol, atol)
    nfev += 1

    peak = abs(y[0])
    t_peak = 0.0
    band = band_value if band_mode == BAND_ABSOLUTE else band_value * peak
    u_band = structure_potential(band, m)
    outside = abs(y[0]) > band
    t_settle = 0.0
    e0 = total_energy(y, m)

    i_eval = 0
    while i_eval < t_eval.shape[0] and t_eval[i_eval] <= 0.0:
        for j in range(4):
            y_eval[i_eval, j] = y[j]
        i_eval += 1

    status = -1
    n_steps = 0
    n_rej = 0
    rejected_last = False
    while True:
        if n_steps + n_rej >= max_steps:
            status = 4  # FAILED_MAX_STEPS
            break
        t_target = min(force_end, t_max) if pulse_on else t_max
        hit = False
        if h >= t_target - t:
            h = t_target - t
            hit = True
        if h <= 10.0 * 2.220446049250313e-16 * max(1.0, abs(t)):
            status = 3  # FAILED_STEP_SIZE
            break
        y_new, err, K = dp5_step(t, y, f, h, m, pulse_on)
        nfev += 6
        en = error_norm(err, y, y_new, rtol, atol)
        if not np.isfinite(en):
            # A blow-up inside the step: retry much smaller; fails by step underflow.
            h *= MIN_FACTOR
            n_rej += 1
            rejected_last = True
            continue
        if en > 1.0:
            h *= max(MIN_FACTOR, SAFETY * en ** (-1.0 / (ERROR_ORDER + 1)))
            n_rej += 1
            rejected_last = True
            continue

        # Accepted step [t, t_new].
        n_steps += 1
        t_new = t_target if hit else t + h
        q0 = dense_row(K, 0)
        if i_eval < t_eval.shape[0] and t_eval[i_eval] <= t_new:
            q1 = dense_row(K, 1)
            q2 = dense_row(K, 2)
            q3 = dense_row(K, 3)
            while i_eval < t_eval.shape[0] and t_eval[i_eval] <= t_new:
                x = (t_eval[i_eval] - t) / h
                y_eval[i_eval, 0] = dense_value(y[0], q0, h, x)
                y_eval[i_eval, 1] = dense_value(y[1], q1, h, x)
                y_eval[i_eval, 2] = dense_value(y[2], q2, h, x)
                y_eval[i_eval, 3] = dense_value(y[3], q3, h, x)
                i_eval += 1

        mx, xm = step_max_abs(y[0], y_new[0], q0, h)
        if mx > peak:
            peak = mx
            t_peak = t + xm * h
            if band_mode != BAND_ABSOLUTE:
                band = band_value * peak
                u_band = structure_potential(band, m)
        if mx > band:
            if abs(y_new[0]) <= band:
                t_settle = t + reentry(y[0], q0, h, band, xm) * h
                outside = False
            else:
                outside = True

        y = y_new
        f = K[6]
        t = t_new
        if hit and pulse_on and t >= force_end:
            pulse_on = False
            f = rhs(t, y, m, pulse_on)
            nfev += 1
            e0 = total_energy(y, m)

        if en == 0.0:
            factor = MAX_FACTOR
        else:
            factor = min(MAX_FACTOR, SAFETY * en ** (-1.0 / (ERROR_ORDER + 1)))
        if rejected_last:
            factor = min(1.0, factor)
        rejected_last = False
        h *= factor

        if not pulse_on and not outside:
            if total_energy(y, m) < u_band:
                if stop_early or t >= t_max:
                    status = 0  # SETTLED
                    break
        if t >= t_max:
            status = 1  # NOT_SETTLED
            break

    for j in range(4):
        if not np.isfinite(y[j]):
            status = 2  # FAILED_NONFINITE
    out[O_STATUS] = status
    out[O_SETTLING] = t_settle if status == 0 else np.nan
    out[O_PEAK] = peak
    out[O_BAND] = band
    out[O_T_END] = t
    out[O_STEPS] = n_steps
    out[O_REJECTED] = n_rej
    out[O_FEV] = nfev
    out[O_E0] = e0
    out[O_E_END] = total_energy(y, m)
    out[O_T_PEAK] = t_peak
    out[O_LAST_REENTRY] = np.nan if outside else t_settle


@njit(cache=True, parallel=True)
def _simulate_batch(Y0, P, L0, K, B, PT, T_MAX, RTOL, ATOL, MAX_STEPS, BAND_MODE, BAND, OUT):
    t_eval = np.empty(0)
    n = Y0.shape[0]
    for i in prange(n):
        y_eval = np.empty((0, Y0.shape[1]))
        _simulate(
            Y0[i], P[i], L0[i], K[i], B[i], PT[i], T_MAX[i], RTOL[i], ATOL[i], MAX_STEPS[i],
            BAND_MODE[i], BAND[i], True, t_eval, y_eval, OUT[i],
        )  # fmt: skip


_MODEL_CODES = {"nonlinear": MODEL_NONLINEAR, "linear": MODEL_LINEAR}
_FORCE_CODES = {
    "impulse": FORCE_NONE,
    "half_sine": FORCE_HALF_SINE,
    "rectangular": FORCE_RECTANGULAR,
}


@dataclass(frozen=True)
class PackedBatch:
    """A batch of cases as plain arrays (leading dimension: simulation).

    All cases of a batch have the same number of cables.  Slicing with
    :meth:`take` gives a smaller batch, so a study can be cut into chunks that run
    anywhere (a thread, a process, a Dask worker) with :func:`run_packed`.
    """

    y0: np.ndarray  # (n, 4)
    params: np.ndarray  # (n, N_PARAMS)
    rest_lengths: np.ndarray  # (n, c) m
    stiffness: np.ndarray  # (n, c) N/m
    damping: np.ndarray  # (n, c) N s/m
    pretension: np.ndarray  # (n, c) N
    t_max: np.ndarray  # (n,) s
    rtol: np.ndarray  # (n,)
    atol: np.ndarray  # (n,)
    max_steps: np.ndarray  # (n,) int64
    band_mode: np.ndarray  # (n,) int64
    band: np.ndarray  # (n,)

    def __len__(self) -> int:
        return int(self.y0.shape[0])

    def take(self, index) -> PackedBatch:
        """The sub-batch ``index`` (a slice or an integer index array)."""
        return PackedBatch(
            *(np.ascontiguousarray(getattr(self, f)[index]) for f in _PACKED_FIELDS)
        )


_PACKED_FIELDS = tuple(PackedBatch.__dataclass_fields__)


def reference_velocity(case: Case) -> float:
    """The velocity scale (m/s) of a case's response: the platform velocity its
    excitation's impulse gives, ``J / m_e`` (for a pulse, the pulse's impulse:
    ``2 F T / pi`` for a half sine, ``F T`` for a rectangle, over ``m_e``).

    ``solver.atol`` is the absolute tolerance for a reference velocity of 1 m/s; the
    engine multiplies it by this scale, so that the accuracy of a settling time (a
    fraction of the response) does not depend on the size of the excitation.
    """
    ex = case.excitation
    if ex.kind == "impulse":
        j = ex.impulse
    elif ex.kind == "half_sine":
        j = 2.0 * ex.peak_force * ex.duration / math.pi
    else:
        j = ex.peak_force * ex.duration
    return j / case.platform_mass


def pack(cases: Sequence[Case]) -> PackedBatch:
    """Pack cases into arrays for the compiled kernels.

    Raises
    ------
    ValueError
        If the cases do not all have the same number of cables.
    """
    cases = list(cases)
    n = len(cases)
    if n == 0:
        raise ValueError("pack needs at least one case")
    nc = cases[0].robot.n_cables
    y0 = np.zeros((n, N_STATE))
    prm = np.zeros((n, N_PARAMS))
    l0 = np.empty((n, nc))
    kk = np.empty((n, nc))
    bb = np.empty((n, nc))
    pt = np.empty((n, nc))
    t_max = np.empty(n)
    rtol = np.empty(n)
    atol = np.empty(n)
    max_steps = np.empty(n, dtype=np.int64)
    band_mode = np.empty(n, dtype=np.int64)
    band = np.empty(n)
    for i, c in enumerate(cases):
        if c.robot.n_cables != nc:
            raise ValueError("all cases of a batch must have the same number of cables")
        cs = c.cables()
        l0[i], kk[i], bb[i], pt[i] = cs.rest_lengths, cs.stiffness, cs.damping, cs.pretension
        ex = c.excitation
        if ex.kind == "impulse":
            y0[i, 1] = ex.impulse / c.platform_mass
        prm[i, P_ME] = c.platform_mass
        prm[i, P_BR] = c.air_damping
        if c.tmd.enabled:
            prm[i, P_TMD] = 1.0
            prm[i, P_MA] = c.tmd.mass
            prm[i, P_KA] = c.tmd.stiffness
            prm[i, P_BA] = c.tmd.damping
        prm[i, P_MODEL] = _MODEL_CODES[c.model]
        prm[i, P_KLIN] = cs.linear_stiffness()
        prm[i, P_FKIND] = _FORCE_CODES[ex.kind]
        prm[i, P_FAMP] = ex.peak_force
        prm[i, P_FDUR] = ex.duration
        t_max[i] = c.solver.t_max
        rtol[i] = c.solver.rtol
        atol[i] = c.solver.atol * reference_velocity(c)
        max_steps[i] = c.solver.max_steps
        band_mode[i] = BAND_ABSOLUTE if c.settling.mode == "absolute" else BAND_RELATIVE
        band[i] = c.settling.band
    return PackedBatch(y0, prm, l0, kk, bb, pt, t_max, rtol, atol, max_steps, band_mode, band)


#: Simulations each thread advances in lock-step by default (:mod:`cdpr_tmd.engine_lanes`).
DEFAULT_LANES = 4


def run_packed(batch: PackedBatch, lanes: int = DEFAULT_LANES) -> np.ndarray:
    """Run a packed batch in one compiled call over all numba threads.

    Parameters
    ----------
    batch : PackedBatch
    lanes : int
        ``1``: one simulation at a time per thread (:func:`_simulate`).  ``> 1``: that
        many simulations per thread in SIMD lock-step
        (:func:`cdpr_tmd.engine_lanes.run_packed_lanes`), bit-identical results and
        about 1.5x faster; each width is compiled once (about 20 s) and cached.

    Returns
    -------
    ndarray, shape (n, N_OUT)
        One row per simulation, columns ``O_*``.
    """
    if lanes != 1:
        from cdpr_tmd.numerics.engine_lanes import run_packed_lanes

        return run_packed_lanes(batch, lanes)
    out = np.empty((len(batch), N_OUT))
    # Simulations differ in length by orders of magnitude: hand them to threads one
    # at a time (dynamic scheduling) instead of in equal static blocks.
    with numba.parallel_chunksize(1):
        _simulate_batch(
            batch.y0, batch.params, batch.rest_lengths, batch.stiffness, batch.damping,
            batch.pretension, batch.t_max, batch.rtol, batch.atol, batch.max_steps,
            batch.band_mode, batch.band, out,
        )  # fmt: skip
    return out


@dataclass(frozen=True)
class SimulationResult:
    """Outcome of one simulation.

    Attributes
    ----------
    status : int
        ``SETTLED`` (0), ``NOT_SETTLED`` (1) or a failure code (2-4).
    message : str
        Human-readable status.
    settling_time : float
        s; NaN unless ``settled``.
    peak : float
        Largest |z1|, m.
    band : float
        Settling band half-width, m.
    t_end : float
        Time the integration stopped, s.
    t_peak : float
        Time of the peak, s.
    n_steps, n_rejected, n_fev : int
        Accepted steps, rejected steps, right-hand-side evaluations.
    energy_initial, energy_final : float
        Mechanical energy after the impulse (or at the pulse end) and at t_end, J.
    last_reentry : float
        Last re-entry into the band before t_end, s (NaN if outside at t_end); a lower
        bound of the settling time when not settled.
    """

    status: int
    message: str
    settling_time: float
    peak: float
    band: float
    t_end: float
    t_peak: float
    n_steps: int
    n_rejected: int
    n_fev: int
    energy_initial: float
    energy_final: float
    last_reentry: float

    @property
    def settled(self) -> bool:
        return self.status == SETTLED

    @property
    def failed(self) -> bool:
        return self.status >= FAILED_NONFINITE

    @classmethod
    def from_row(cls, row: np.ndarray) -> SimulationResult:
        s = int(row[O_STATUS])
        return cls(
            status=s,
            message=STATUS_NAMES.get(s, f"unknown status {s}"),
            settling_time=float(row[O_SETTLING]),
            peak=float(row[O_PEAK]),
            band=float(row[O_BAND]),
            t_end=float(row[O_T_END]),
            t_peak=float(row[O_T_PEAK]),
            n_steps=int(row[O_STEPS]),
            n_rejected=int(row[O_REJECTED]),
            n_fev=int(row[O_FEV]),
            energy_initial=float(row[O_E0]),
            energy_final=float(row[O_E_END]),
            last_reentry=float(row[O_LAST_REENTRY]),
        )

    def to_dict(self) -> dict:
        """JSON-ready dict (NaN becomes None)."""

        d = nan_to_none({k: getattr(self, k) for k in self.__dataclass_fields__})
        d["settled"] = self.settled
        d["status"] = STATUS_NAMES.get(self.status, str(self.status))
        d["status_code"] = self.status
        return d


@dataclass(frozen=True)
class Trajectory:
    """A sampled response. Arrays of shape (n,): t (s), z1, z2 (m), v1, v2 (m/s)."""

    t: np.ndarray
    z1: np.ndarray
    v1: np.ndarray
    z2: np.ndarray
    v2: np.ndarray


@dataclass(frozen=True)
class BatchResult:
    """Outcomes of a batch, as arrays of shape (n,)."""

    raw: np.ndarray  # (n, N_OUT)

    @property
    def settling_time(self) -> np.ndarray:
        return self.raw[:, O_SETTLING].copy()

    @property
    def status(self) -> np.ndarray:
        return self.raw[:, O_STATUS].astype(np.int64)

    @property
    def settled(self) -> np.ndarray:
        return self.status == SETTLED

    @property
    def peak(self) -> np.ndarray:
        return self.raw[:, O_PEAK].copy()

    @property
    def t_end(self) -> np.ndarray:
        return self.raw[:, O_T_END].copy()

    @property
    def n_fev(self) -> np.ndarray:
        return self.raw[:, O_FEV].astype(np.int64)

    def __len__(self) -> int:
        return int(self.raw.shape[0])

    def __getitem__(self, i: int) -> SimulationResult:
        return SimulationResult.from_row(self.raw[i])


def simulate_batch(
    cases: Sequence[Case] | PackedBatch,
    *,
    chunk_size: int = 256,
    progress: Callable[[int], None] | None = None,
    lanes: int = DEFAULT_LANES,
) -> BatchResult:
    """Simulate many cases, compiled and in parallel over all cores.

    Parameters
    ----------
    cases : sequence of Case, or PackedBatch
    chunk_size : int
        Simulations per compiled call; ``progress`` is called after each chunk.
    progress : callable, optional
        ``progress(n_done_in_this_chunk)``, e.g. ``tqdm.update``.
    lanes : int
        See :func:`run_packed`.

    Returns
    -------
    BatchResult
    """
    batch = cases if isinstance(cases, PackedBatch) else pack(cases)
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    n = len(batch)
    out = np.empty((n, N_OUT))
    for lo in range(0, n, chunk_size):
        hi = min(n, lo + chunk_size)
        out[lo:hi] = run_packed(batch.take(slice(lo, hi)), lanes)
        if progress is not None:
            progress(hi - lo)
    return BatchResult(out)


def simulate(
    case: Case,
    *,
    trajectory: bool = False,
    t_eval: np.ndarray | None = None,
    n_samples: int = 4001,
    horizon: float | None = None,
) -> tuple[SimulationResult, Trajectory | None]:
    """Simulate one case.

    Parameters
    ----------
    case : Case
    trajectory : bool
        Also return the sampled response.
    t_eval : array_like, optional
        Sample times (s, increasing, >= 0).  Default: ``n_samples`` points on
        ``[0, horizon]``.
    horizon : float, optional
        End of the default sampling grid, s.  Default: 1.25 x the settling time
        (or ``t_end`` when not settled), at least 1 s.

    Returns
    -------
    (SimulationResult, Trajectory or None)
        The trajectory is computed in a second pass without early stop, on the same
        steps (so the settling time is identical).
    """
    batch = pack([case])
    out = np.empty(N_OUT)
    empty_t = np.empty(0)
    empty_y = np.empty((0, N_STATE))
    args = (
        batch.y0[0], batch.params[0], batch.rest_lengths[0], batch.stiffness[0],
        batch.damping[0], batch.pretension[0],
    )  # fmt: skip
    ctl = (batch.rtol[0], batch.atol[0], batch.max_steps[0], batch.band_mode[0], batch.band[0])
    _simulate(*args, batch.t_max[0], *ctl, True, empty_t, empty_y, out)
    result = SimulationResult.from_row(out)
    if not trajectory and t_eval is None:
        return result, None
    if t_eval is None:
        ref = result.settling_time if result.settled else result.t_end
        horizon = float(horizon) if horizon is not None else max(1.0, 1.25 * ref)
        t_eval = np.linspace(0.0, horizon, n_samples)
    t_eval = np.ascontiguousarray(t_eval, dtype=float)
    if t_eval.ndim != 1 or np.any(np.diff(t_eval) < 0) or (t_eval.size and t_eval[0] < 0):
        raise ValueError("t_eval must be a 1-D increasing array of times >= 0 s")
    y_eval = np.empty((t_eval.size, N_STATE))
    out2 = np.empty(N_OUT)
    t_stop = float(t_eval[-1]) if t_eval.size else result.t_end
    _simulate(*args, max(t_stop, 1e-12), *ctl, False, t_eval, y_eval, out2)
    traj = Trajectory(t_eval, y_eval[:, 0], y_eval[:, 1], y_eval[:, 2], y_eval[:, 3])
    return result, traj
