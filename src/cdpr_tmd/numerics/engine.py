"""The simulation engine's Python API: :func:`simulate`, :func:`simulate_batch`,
:func:`run_packed`, and the results.

Layers: a :class:`~cdpr_tmd.model.case.Case` is *packed* into plain arrays
(:func:`~cdpr_tmd.numerics.packing.pack`); :func:`run_packed` runs any slice of such a
batch in one compiled, parallel call of the model's generated kernel
(:mod:`cdpr_tmd.numerics.codegen`; a chunk that a Dask worker can run as well);
results come back as arrays wrapped in :class:`BatchResult` / :class:`SimulationResult`.
One simulation, with or without a sampled trajectory, is the same kernel at one lane.

Early stop (``docs/settling.md``): for a passive model, once the applied force has
ended the total mechanical energy E never increases, and the energy needed to reach
the band edge grows with the displacement; so when E < U(band) the platform can never
leave the band again and the integration stops.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numba
import numpy as np

from cdpr_tmd._util import nan_to_none
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.numerics.codegen import (
    LANE_WIDTHS,
    MAX_LANES,
    ensure_compiled,
    kernel_module,
    table_variants,
)
from cdpr_tmd.numerics.packing import PackedBatch, pack, reference_velocity
from cdpr_tmd.numerics.status import (
    N_OUT,
    O_BAND,
    O_E0,
    O_E_END,
    O_FEV,
    O_LAST_REENTRY,
    O_PEAK,
    O_REJECTED,
    O_SETTLING,
    O_STATUS,
    O_STEPS,
    O_T_CERTIFIED,
    O_T_END,
    O_T_PEAK,
    STATUS_NAMES,
    Status,
)

__all__ = [
    "SplitBatch",
    "pack_by_model",
    "run_batch_rows",
    "BatchResult", "DEFAULT_LANES", "LANE_WIDTHS", "MAX_LANES", "N_OUT", "PackedBatch", "SimulationResult",
    "Status", "STATUS_NAMES", "Trajectory", "pack", "reference_velocity", "run_packed",
    "simulate", "simulate_batch", "solve_fixed", "table_variant",
]  # fmt: skip

# Status codes by name (aliases of :class:`Status`).
SETTLED = Status.SETTLED
NOT_SETTLED = Status.NOT_SETTLED
FAILED_NONFINITE = Status.FAILED_NONFINITE
FAILED_STEP_SIZE = Status.FAILED_STEP_SIZE
FAILED_MAX_STEPS = Status.FAILED_MAX_STEPS

#: Simulations each thread advances together by default (fewer when the batch is
#: smaller than lanes x threads, so that every thread gets a share).
DEFAULT_LANES = 8

_NO_T = np.empty(0)


def table_variant(kind: str, table: np.ndarray) -> int:
    """The kernel variant (table entries per row) that runs a batch's ``table``: the
    smallest of :data:`~cdpr_tmd.numerics.codegen.TABLE_VARIANTS` that holds it."""
    system = get_system(kind)
    variants = table_variants(system)
    if variants == (0,):
        return 0
    n_entries = table.shape[1] // len(system.table_fields)
    for v in variants:
        if v >= n_entries:
            return v
    raise ValueError(
        f"{kind}: a table row of {n_entries} entries (e.g. cables with distinct rest "
        f"lengths) is more than the kernels are written for ({variants[-1]})"
    )


def _run(batch: PackedBatch, lanes: int, stop_early: bool, t_eval: np.ndarray) -> tuple:
    if not (isinstance(lanes, (int, np.integer)) and 1 <= lanes <= MAX_LANES):
        raise ValueError(f"lanes must be an integer in [1, {MAX_LANES}], got {lanes!r}")
    n = len(batch)
    system = get_system(batch.kind)
    out = np.empty((n, N_OUT))
    y_eval = np.full((n, t_eval.size, system.n_states), np.nan)
    y_end = np.empty((n, system.n_states))
    if n == 0:
        return out, y_eval, y_end
    variant = table_variant(batch.kind, batch.table)
    kern = getattr(kernel_module(batch.kind), f"run_c{variant}")
    threads = numba.get_num_threads()
    lanes = min(int(lanes), -(-n // threads))
    n_workers = max(1, min(threads, -(-n // lanes)))
    args = (n_workers, int(lanes), stop_early,
            *[np.ascontiguousarray(a) for a in batch.arrays()], t_eval, y_eval, out, y_end)  # fmt: skip
    ensure_compiled(kern, args)  # one process of the machine at a time on first use
    with numba.parallel_chunksize(1):
        kern(*args)
    return out, y_eval, y_end


def solve_fixed(batch: PackedBatch, t1: float, n_steps: int, i: int = 0) -> np.ndarray:
    """Integrate simulation ``i`` of ``batch`` from its initial state over
    ``[0, t1]`` (s) with ``n_steps`` equal Dormand-Prince steps, no error control and
    no applied force (for convergence-order tests).  Returns the state at ``t1``,
    shape (n_states,), SI units."""
    variant = table_variant(batch.kind, batch.table)
    fn = getattr(kernel_module(batch.kind), f"solve_fixed_c{variant}")
    return fn(
        np.ascontiguousarray(batch.y0[i]), 0.0, float(t1), int(n_steps),
        np.ascontiguousarray(batch.params), np.ascontiguousarray(batch.table), int(i),
    )  # fmt: skip


def run_packed(batch: PackedBatch, lanes: int = DEFAULT_LANES, *, final_state: bool = False):
    """Run a packed batch in one compiled call over all numba threads.

    Parameters
    ----------
    batch : PackedBatch
    lanes : int
        Simulations each thread advances together, 1 to :data:`MAX_LANES`; the
        results are identical for every count (only the speed differs).
    final_state : bool
        Also return each simulation's state at ``t_end``.

    Returns
    -------
    ndarray, shape (n, N_OUT)
        One row per simulation, columns ``O_*`` (:mod:`cdpr_tmd.numerics.status`).
    ndarray, shape (n, n_states)
        Only with ``final_state``: the state at ``t_end`` (SI units, the model's
        state order).
    """
    out, _, y_end = _run(batch, lanes, True, _NO_T)
    return (out, y_end) if final_state else out


@dataclass(frozen=True)
class SplitBatch:
    """Cases of several models (``Case.system_kind``) packed one model at a time:
    ``parts`` holds, per model, the cases' positions in the batch (int array) and their
    :class:`PackedBatch`; ``n`` cases in all."""

    n: int
    parts: tuple[tuple[np.ndarray, PackedBatch], ...]


def pack_by_model(cases: Sequence[Case]) -> PackedBatch | SplitBatch:
    """:func:`pack` for cases of one model; a :class:`SplitBatch` when they run on
    several (e.g. a study's no-TMD case beside its several-TMD or electromagnetic
    cases)."""
    cases = list(cases)
    kinds = sorted({c.system_kind for c in cases})
    if len(kinds) <= 1:
        return pack(cases)
    parts = []
    for kind in kinds:
        idx = np.array([i for i, c in enumerate(cases) if c.system_kind == kind], dtype=np.intp)
        parts.append((idx, pack([cases[i] for i in idx])))
    return SplitBatch(len(cases), tuple(parts))


def run_batch_rows(batch: PackedBatch | SplitBatch, lanes: int = DEFAULT_LANES) -> np.ndarray:
    """:func:`run_packed` for either kind of batch: one row per case, in the batch's
    order, shape (n, N_OUT) (one compiled call per model)."""
    if isinstance(batch, PackedBatch):
        return run_packed(batch, lanes)
    out = np.empty((batch.n, N_OUT))
    for idx, part in batch.parts:
        out[idx] = run_packed(part, lanes)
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
    final_state : tuple of float
        The state at ``t_end`` (SI units, the model's state order; ``()`` if unknown).
    certified_time : float
        When the energy fell below the energy needed to reach the band edge, s: from
        then on the watched state provably stays in the band, so it is an upper bound
        of the settling time, and unlike the settling time (which jumps by half periods
        as parameters move) continuous in the parameters.  NaN unless settled, for a
        model that is not passive, and in a run without the early stop.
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
    certified_time: float
    final_state: tuple[float, ...] = ()

    @property
    def settled(self) -> bool:
        return self.status == SETTLED

    @property
    def failed(self) -> bool:
        return self.status >= FAILED_NONFINITE

    @classmethod
    def from_row(cls, row: np.ndarray, final_state=()) -> SimulationResult:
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
            certified_time=float(row[O_T_CERTIFIED]),
            final_state=tuple(float(v) for v in final_state if v == v),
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
    """A sampled response: times ``t`` (s, shape (n,)) and states ``y`` (shape
    (n, n_states), SI units, NaN after the integration stopped).

    Each state is also an attribute by its model's name, e.g. ``traj.z1`` (m),
    ``traj.v1`` (m/s), ``traj.z2``, ``traj.v2`` for the out-of-plane models.
    """

    t: np.ndarray
    y: np.ndarray
    names: tuple[str, ...]

    def __getattr__(self, name: str) -> np.ndarray:
        names = self.__dict__.get("names", ())
        if name in names:
            return self.__dict__["y"][:, names.index(name)]
        raise AttributeError(name)


@dataclass(frozen=True)
class BatchResult:
    """Outcomes of a batch, as arrays of shape (n,).

    ``raw`` holds the result rows (columns ``O_*``); ``final_state`` the state at
    ``t_end``, shape (n, n_states) (padded with NaN to the widest model of a batch of
    several models; None if not computed)."""

    raw: np.ndarray  # (n, N_OUT)
    final_state: np.ndarray | None = None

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
    def certified_time(self) -> np.ndarray:
        """Certified settling times, s (see :class:`SimulationResult`)."""
        return self.raw[:, O_T_CERTIFIED].copy()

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
        fs = () if self.final_state is None else self.final_state[i]
        return SimulationResult.from_row(self.raw[i], fs)


def simulate_batch(
    cases: Sequence[Case] | PackedBatch,
    *,
    chunk_size: int = 4096,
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
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    if not isinstance(cases, PackedBatch):
        cases = list(cases)
        kinds = sorted({c.system_kind for c in cases})
        if len(kinds) > 1:
            # One kernel per model: run each model's cases, put results back in order.
            out = np.empty((len(cases), N_OUT))
            width = max(get_system(k).n_states for k in kinds)
            y_end = np.full((len(cases), width), np.nan)
            for kind in kinds:
                idx = [i for i, c in enumerate(cases) if c.system_kind == kind]
                sub = simulate_batch([cases[i] for i in idx], chunk_size=chunk_size, lanes=lanes)
                out[idx] = sub.raw
                y_end[idx, : sub.final_state.shape[1]] = sub.final_state
                if progress is not None:
                    progress(len(idx))
            return BatchResult(out, y_end)
        if not cases:
            return BatchResult(np.empty((0, N_OUT)), np.empty((0, 0)))
    batch = cases if isinstance(cases, PackedBatch) else pack(cases)
    n = len(batch)
    out = np.empty((n, N_OUT))
    y_end = np.empty((n, get_system(batch.kind).n_states))
    for lo in range(0, n, chunk_size):
        hi = min(n, lo + chunk_size)
        part = batch if (lo == 0 and hi == n) else batch.take(slice(lo, hi))
        out[lo:hi], y_end[lo:hi] = run_packed(part, lanes, final_state=True)
        if progress is not None:
            progress(hi - lo)
    return BatchResult(out, y_end)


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
    out, _, y_end = _run(batch, 1, True, _NO_T)
    result = SimulationResult.from_row(out[0], y_end[0])
    if not trajectory and t_eval is None:
        return result, None
    if t_eval is None:
        ref = result.settling_time if result.settled else result.t_end
        horizon = float(horizon) if horizon is not None else max(1.0, 1.25 * ref)
        t_eval = np.linspace(0.0, horizon, n_samples)
    t_eval = np.ascontiguousarray(t_eval, dtype=float)
    if t_eval.ndim != 1 or np.any(np.diff(t_eval) < 0) or (t_eval.size and t_eval[0] < 0):
        raise ValueError("t_eval must be a 1-D increasing array of times >= 0 s")
    t_stop = float(t_eval[-1]) if t_eval.size else result.t_end
    long = dataclasses.replace(batch, t_max=np.array([max(t_stop, 1e-12)]))
    _, y_eval, _ = _run(long, 1, False, t_eval)
    ys = y_eval[0]
    traj = Trajectory(t_eval, ys, get_system(batch.kind).states)
    return result, traj
