"""The simulation engine's Python API: :func:`simulate`, :func:`simulate_batch`,
:func:`run_packed`, and the results.

Layers: a :class:`~cdpr_tmd.model.case.Case` is *packed* into plain arrays
(:func:`~cdpr_tmd.numerics.packing.pack`); :func:`run_packed` runs any slice of such a
batch with the model's generated kernel on every numba thread at once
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
import math
import threading
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numba
import numpy as np

from cdpr_tmd._util import nan_to_none
from cdpr_tmd.errors import ConfigError, ConfigTypeError
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.params import PARAMETERS
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.numerics.codegen import (
    LANE_WIDTHS,
    MAX_LANES,
    default_lanes,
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
    "Status", "STATUS_ATTRS", "STATUS_NAMES", "Trajectory", "pack", "reference_velocity", "run_packed",
    "simulate", "simulate_batch", "solve_fixed", "table_variant",
]  # fmt: skip

# Status codes by name (aliases of :class:`Status`).
SETTLED = Status.SETTLED
NOT_SETTLED = Status.NOT_SETTLED
FAILED_NONFINITE = Status.FAILED_NONFINITE
FAILED_STEP_SIZE = Status.FAILED_STEP_SIZE
FAILED_MAX_STEPS = Status.FAILED_MAX_STEPS

#: The attributes of a status variable in a results file or dataset (CF flags: the
#: codes and their meanings).  Kept here, not in :mod:`~cdpr_tmd.numerics.status`,
#: whose source is hashed into the generated kernels.
STATUS_ATTRS = {
    "flag_values": list(STATUS_NAMES),
    "flag_meanings": " ".join(s.replace(" ", "_").replace(":", "") for s in STATUS_NAMES.values()),
}

#: Simulations each thread advances together by default (fewer when the batch is
#: smaller than lanes x threads, so that every thread gets a share): chosen for the CPU
#: the kernels are compiled for (``codegen.default_lanes``: 8 with AVX2 and AVX-512).
DEFAULT_LANES = default_lanes()

_NO_T = np.empty(0)

#: Most samples a sampled response may have (``n_samples``, ``t_eval``; as the CLI's
#: ``--samples``).
MAX_SAMPLES = 10_000_000
#: Latest sample time, s: the largest ``solver.t_max`` (the sampling pass runs to it).
MAX_SAMPLE_TIME = float(PARAMETERS["solver.t_max"].hi)


def _type_name(v: object) -> str:
    return f"{type(v).__name__} {v!r}" if len(repr(v)) <= 60 else type(v).__name__


def _check_int(name: str, v: object, lo: int, hi: int | None = None) -> int:
    """``v`` as an int if it is an integer (not a bool) in [lo, hi] (hi None: no upper
    bound); else a ConfigError (ConfigTypeError for a non-integer) naming the argument
    ``name``."""
    allowed = f"an integer >= {lo}" if hi is None else f"an integer in [{lo}, {hi}]"
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise ConfigTypeError(name, f"must be {allowed}, got {_type_name(v)}")
    if v < lo or (hi is not None and v > hi):
        raise ConfigError(name, f"must be {allowed}, got {v}")
    return int(v)


def _check_case(v: object, name: str) -> Case:
    if not isinstance(v, Case):
        hint = (
            " (a configuration file or preset: load_case(path); the paper's case: Case.paper())"
            if isinstance(v, str)
            else ""
        )
        raise ConfigTypeError(name, f"must be a Case, got {_type_name(v)}{hint}")
    return v


def table_variant(kind: str, table: np.ndarray) -> int:
    """The kernel variant (table entries per row) that runs a batch's ``table``: the
    smallest of the model's declared sizes that holds it
    (:attr:`~cdpr_tmd.model.systems.spec.System.table_sizes`)."""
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


#: One compiled batch call at a time in this process: a call already runs a worker on
#: each of numba's threads (``numba.get_num_threads()``), so callers in other threads
#: (the explorer's request and map threads) only wait.  (It was first needed when the
#: kernels ran under numba's ``parallel=True``: its ``omp`` threading layer corrupted
#: the heap when launched from several Python threads at once.)
PARALLEL_CALL = threading.Lock()


def _run(batch: PackedBatch, lanes: int, stop_early: bool, t_eval: np.ndarray) -> tuple:
    lanes = _check_int("lanes", lanes, 1, MAX_LANES)
    n = len(batch)
    system = get_system(batch.kind)
    out = np.empty((n, N_OUT))
    y_eval = np.full((n, t_eval.size, system.n_states), np.nan)
    y_end = np.empty((n, system.n_states))
    if n == 0:
        return out, y_eval, y_end
    variant = table_variant(batch.kind, batch.table)
    # The frame moving in any simulation: the kernels' base-motion variant (the default
    # one is left as it was, so fixed-frame batches run exactly as before).
    kern = getattr(kernel_module(batch.kind), f"run_c{variant}{'b' if batch.moving_frame else ''}")
    threads = numba.get_num_threads()
    lanes = min(int(lanes), -(-n // threads))
    n_workers = max(1, min(threads, -(-n // lanes)))
    # (A sampled run has no early stop: its simulations all run to t_max, so keep
    # the order, and the samples are not copied back.)
    order = work_order(batch, lanes * n_workers) if stop_early else None
    if order is not None:
        batch = batch.take(order)
    counter = np.zeros(1, dtype=np.int64)  # the next simulation to take, shared
    args = (int(lanes), counter, stop_early,
            *[np.ascontiguousarray(a) for a in batch.arrays()], t_eval, y_eval, out, y_end)  # fmt: skip
    ensure_compiled(kern, args)  # one process of the machine at a time on first use
    with PARALLEL_CALL:
        _on_threads(kern, args, n_workers)
    if order is None:
        return out, y_eval, y_end
    back = np.empty_like(order)
    back[order] = np.arange(n)
    return out[back], y_eval[back], y_end[back]


def work_order(batch: PackedBatch, slots: int) -> np.ndarray | None:
    """The order in which the kernels take a batch's simulations: decreasing
    :attr:`System.work_estimate <cdpr_tmd.model.systems.spec.System.work_estimate>` (the
    longest first, so that the lanes and threads end together), or None for the order
    given: a model without an estimate, a batch no larger than the ``slots`` (lanes x
    workers) that start at once, or one already in that order.  Each result does not
    depend on the order (``docs/numerics.md``, "The order of a batch")."""
    estimate = get_system(batch.kind).work_estimate
    if estimate is None or len(batch) <= slots:
        return None
    order = np.argsort(-np.asarray(estimate(batch.params, batch.table), dtype=float),
                       kind="stable")  # fmt: skip
    return None if np.all(order[1:] > order[:-1]) else order


def _on_threads(kern, args: tuple, n_workers: int) -> None:
    """Call ``kern(*args)`` on ``n_workers`` threads at once (this one and
    ``n_workers - 1`` started here; the kernel releases the GIL), and wait for all: the
    generated ``run_c<n>`` takes its simulations from the shared counter in ``args``, so
    the threads share the batch (each result does not depend on which thread runs it).
    A thread's exception is raised here once every thread has ended."""
    errors: list[BaseException] = []

    def work() -> None:
        try:
            kern(*args)
        except BaseException as e:  # noqa: BLE001 - re-raised in the calling thread
            errors.append(e)

    others = [threading.Thread(target=work, daemon=True) for _ in range(n_workers - 1)]
    for t in others:
        t.start()
    work()
    for t in others:
        t.join()
    if errors:
        raise errors[0]


def sample_batch(cases: Sequence[Case], t_eval, lanes: int = DEFAULT_LANES) -> np.ndarray:
    """The sampled states of many cases of one model at the times ``t_eval`` (s), one
    compiled call, without the early stop (as :func:`simulate` samples a trajectory).

    Returns
    -------
    ndarray, shape (n, len(t_eval), n_states)
        SI units, the model's state order; NaN after a failed simulation's last step.
    """
    t = _check_t_eval(t_eval)
    return _run(pack(list(cases)), lanes, False, t)[1]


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
    groups = model_groups(cases)
    if len(groups) <= 1:
        return pack(cases)
    parts = tuple((idx, pack([cases[i] for i in idx])) for _, idx in groups)
    return SplitBatch(len(cases), parts)


def model_groups(cases: Sequence[Case]) -> list[tuple[str, np.ndarray]]:
    """The models the cases run on (``Case.system_kind``, in name order), each with
    its cases' positions (int array): the one place a mixed batch is split."""
    kinds = sorted({c.system_kind for c in cases})
    return [(k, np.array([i for i, c in enumerate(cases) if c.system_kind == k], dtype=np.intp))
            for k in kinds]  # fmt: skip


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
    """Outcome of one simulation (what :func:`simulate` returns).

    Attributes
    ----------
    status : str
        The :class:`~cdpr_tmd.numerics.status.Status` name: ``"SETTLED"``,
        ``"NOT_SETTLED"`` or a failure (``"FAILED_NONFINITE"``, ``"FAILED_STEP_SIZE"``,
        ``"FAILED_MAX_STEPS"``); ``to_dict()["status"]`` is the same string.
    status_code : Status
        The same status as the enum (an int: 0 settled, 1 not settled, 2-4 failed; the
        code a results file's ``status`` variable stores).
    message : str
        Human-readable status (e.g. ``"not settled by t_max"``).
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
    certified_time : float
        When the energy fell below the energy needed to reach the band edge, s: from
        then on the watched state provably stays in the band, so it is an upper bound
        of the settling time, and unlike the settling time (which jumps by half periods
        as parameters move) continuous in the parameters.  NaN unless settled, for a
        model that is not passive, and in a run without the early stop.
    final_state : tuple of float
        The state at ``t_end`` (SI units, the model's state order; ``()`` if unknown).
    trajectory : Trajectory or None
        The sampled response, when :func:`simulate` was asked for one
        (``trajectory=True`` or ``t_eval``); None otherwise.  Not part of
        :meth:`to_dict` or of equality.

    Notes
    -----
    Deprecated: unpacking the result as the pair ``(result, trajectory)`` that
    :func:`simulate` used to return (``result, traj = simulate(case)``, or
    ``simulate(case)[0]``) still works in this release but raises a
    :class:`DeprecationWarning`; use ``result`` and ``result.trajectory``.
    """

    status: str
    status_code: Status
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
    trajectory: Trajectory | None = field(default=None, compare=False, repr=False)

    @property
    def settled(self) -> bool:
        return self.status_code == SETTLED

    @property
    def failed(self) -> bool:
        return self.status_code >= FAILED_NONFINITE

    @classmethod
    def from_row(
        cls, row: np.ndarray, final_state=(), trajectory: Trajectory | None = None
    ) -> SimulationResult:
        """The result of one row of a result array (columns ``O_*``), with the state at
        ``t_end`` (shape (n_states,), NaN padding dropped) and an optional trajectory."""
        code = Status(int(row[O_STATUS]))
        values = {
            name: (int if name in _INT_VARIABLES else float)(row[col])
            for name, col, _, _ in _BATCH_VARIABLES
            if name != "status"
        }
        return cls(
            status=code.name,
            status_code=code,
            message=STATUS_NAMES[code],
            **values,
            final_state=tuple(float(v) for v in final_state if v == v),
            trajectory=trajectory,
        )

    def to_dict(self) -> dict:
        """JSON-ready dict of every attribute but the trajectory (NaN becomes None), and
        ``settled``: ``status`` is the status name (as :attr:`status`), ``status_code``
        its int code."""

        names = [f.name for f in dataclasses.fields(self) if f.name != "trajectory"]
        d = nan_to_none({k: getattr(self, k) for k in names})
        d["status_code"] = int(self.status_code)
        d["settled"] = self.settled
        return d

    def _legacy_pair(self) -> tuple[SimulationResult, Trajectory | None]:
        warnings.warn(
            "simulate() now returns one SimulationResult: use `result = simulate(...)` and "
            "`result.trajectory` instead of `result, traj = simulate(...)` (the pair "
            "will be removed in the next release)",
            DeprecationWarning,
            stacklevel=3,
        )
        return self, self.trajectory

    def __iter__(self):
        """Deprecated: ``result, traj = simulate(...)``, see the class notes."""
        return iter(self._legacy_pair())

    def __getitem__(self, i: int):
        """Deprecated: ``simulate(...)[0]`` / ``[1]``, see the class notes."""
        return self._legacy_pair()[i]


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


#: The per-simulation variables of :meth:`BatchResult.to_xarray` /
#: :meth:`~BatchResult.to_dataframe`: name (as in the results files), output column, unit
#: and description.
_BATCH_VARIABLES = (
    ("settling_time", O_SETTLING, "s", "settling time (NaN: not settled)"),
    ("status", O_STATUS, "", "status code (flag_values / flag_meanings)"),
    ("peak", O_PEAK, "m", "peak |z1| (the watched state)"),
    ("band", O_BAND, "m", "settling band half-width"),
    ("t_end", O_T_END, "s", "time the integration stopped"),
    ("t_peak", O_T_PEAK, "s", "time of the peak"),
    ("last_reentry", O_LAST_REENTRY, "s", "last re-entry into the band (NaN: outside at t_end)"),
    ("certified_time", O_T_CERTIFIED, "s", "certified settling time"),
    ("energy_initial", O_E0, "J", "energy after the impulse (pulses: at the pulse end)"),
    ("energy_final", O_E_END, "J", "energy at t_end"),
    ("n_steps", O_STEPS, "1", "accepted steps"),
    ("n_rejected", O_REJECTED, "1", "rejected steps"),
    ("n_fev", O_FEV, "1", "right-hand-side evaluations"),
)
_INT_VARIABLES = {
    "status": np.int32,
    "n_steps": np.int64,
    "n_rejected": np.int64,
    "n_fev": np.int64,
}


@dataclass(frozen=True)
class BatchResult:
    """Outcomes of a batch, as arrays of shape (n,).

    ``raw`` holds the result rows (columns ``O_*``); ``final_state`` the state at
    ``t_end``, shape (n, n_states) (padded with NaN to the widest model of a batch of
    several models; None if not computed); ``states`` and ``state_units`` name its
    columns and their SI units (empty when unknown, e.g. for a batch of several models).
    ``batch[i]`` is simulation ``i``'s :class:`SimulationResult`; :attr:`status` is the
    array of status codes (``Status(code).name`` is the name ``batch[i].status`` gives).
    """

    raw: np.ndarray  # (n, N_OUT)
    final_state: np.ndarray | None = None
    states: tuple[str, ...] = ()
    state_units: tuple[str, ...] = ()

    @property
    def settling_time(self) -> np.ndarray:
        return self.raw[:, O_SETTLING].copy()

    @property
    def status(self) -> np.ndarray:
        """Status codes, int64 array of shape (n,) (:class:`~cdpr_tmd.numerics.status.Status`
        values)."""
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

    def _columns(self) -> list[tuple[str, np.ndarray, str, str]]:
        """(name, values of shape (n,), unit, description) of every per-simulation
        variable, the final state's components last (``final_<state>``)."""
        cols = []
        for name, col, unit, doc in _BATCH_VARIABLES:
            v = self.raw[:, col]
            cols.append((name, v.astype(_INT_VARIABLES.get(name, float)), unit, doc))
        return cols

    def _final_state_names(self) -> tuple[list[str], list[str]]:
        width = 0 if self.final_state is None else self.final_state.shape[1]
        if len(self.states) == width:
            return list(self.states), list(self.state_units)
        return [f"state_{j}" for j in range(width)], [""] * width

    def to_xarray(self, dim: str = "case"):
        """The results as an :class:`xarray.Dataset` along dimension ``dim`` (one entry
        per simulation, in the batch's order, coordinate 0 .. n - 1).

        Variables (named as in the results files, SI units in each variable's
        ``units`` attribute): ``settling_time`` (s, NaN where not settled), ``status``
        (int32 codes, with ``flag_values`` / ``flag_meanings``), ``peak`` (m),
        ``band`` (m), ``t_end``, ``t_peak``, ``last_reentry``, ``certified_time`` (s),
        ``energy_initial``, ``energy_final`` (J), ``n_steps``, ``n_rejected``,
        ``n_fev``; and, when computed, ``final_state`` (dim, ``state``), with the state
        names as the ``state`` coordinate and their units in ``state_units``.

        Parameters
        ----------
        dim : str
            Name of the simulation dimension.

        Returns
        -------
        xarray.Dataset
        """
        import xarray as xr

        if not isinstance(dim, str) or not dim or dim == "state":
            raise ConfigError("dim", f"must be a non-empty name other than 'state', got {dim!r}")
        data = {}
        for name, v, unit, doc in self._columns():
            attrs = dict(STATUS_ATTRS) if name == "status" else {"units": unit}
            data[name] = ((dim,), v, {**attrs, "long_name": doc})
        coords = {dim: (dim, np.arange(len(self)))}
        if self.final_state is not None:
            names, units = self._final_state_names()
            data["final_state"] = (
                (dim, "state"),
                np.asarray(self.final_state, dtype=float),
                {"long_name": "state at t_end (SI units, see state_units)",
                 "state_units": " ".join(u or "-" for u in units)},
            )  # fmt: skip
            coords["state"] = ("state", names)
        return xr.Dataset(data, coords=coords, attrs={"units": "SI (m, kg, s, N)"})

    def to_dataframe(self):
        """The results as a :class:`pandas.DataFrame`, one row per simulation (needs
        pandas, an optional dependency).

        Columns as the variables of :meth:`to_xarray`, the final state as one column per
        component (``final_z1``, ...; ``final_state_<j>`` when the names are unknown);
        ``df.attrs["units"]`` maps every column to its SI unit.

        Returns
        -------
        pandas.DataFrame
            Shape (n, 13 + n_states).

        Raises
        ------
        ImportError
            pandas is not installed (:meth:`to_xarray` needs only xarray).
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError(
                "BatchResult.to_dataframe needs pandas (pip install pandas); "
                "to_xarray() needs only xarray"
            ) from None
        cols = {name: v for name, v, _, _ in self._columns()}
        units = {name: unit for name, _, unit, _ in self._columns()}
        if self.final_state is not None:
            names, state_units = self._final_state_names()
            for j, (n, u) in enumerate(zip(names, state_units, strict=True)):
                cols[f"final_{n}"] = np.asarray(self.final_state[:, j], dtype=float)
                units[f"final_{n}"] = u
        df = pd.DataFrame(cols)
        df.index.name = "case"
        df.attrs["units"] = units
        return df


def check_cases(cases: object) -> list[Case]:
    """``cases`` as a list of Case, or a ConfigError naming ``cases``."""
    if isinstance(cases, Case):
        raise ConfigTypeError(
            "cases", "must be a sequence of Case, got one Case (use simulate(case), or [case])"
        )
    if isinstance(cases, (str, bytes, dict)) or not hasattr(cases, "__iter__"):
        raise ConfigTypeError(
            "cases", f"must be a sequence of Case or a PackedBatch, got {_type_name(cases)}"
        )
    cases = list(cases)
    for i, c in enumerate(cases):
        if not isinstance(c, Case):
            raise ConfigTypeError(
                "cases", f"must hold only Case objects; item {i} is not a Case: {_type_name(c)}"
            )
    return cases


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
        The cases (of any registered models: each model's cases run in one compiled
        call); an empty sequence gives an empty result.
    chunk_size : int
        Simulations per compiled call, >= 1; ``progress`` is called after each chunk.
    progress : callable, optional
        ``progress(n_done_in_this_chunk)``, e.g. ``tqdm.update``.
    lanes : int
        See :func:`run_packed`.

    Returns
    -------
    BatchResult
        One entry per case, in order (:meth:`BatchResult.to_xarray`,
        :meth:`~BatchResult.to_dataframe`).

    Raises
    ------
    ConfigError
        ``chunk_size`` or ``lanes`` out of range, or ``cases`` not a sequence of Case
        (a :class:`~cdpr_tmd.errors.ConfigTypeError`, also a TypeError), each naming
        the argument.
    """
    chunk_size = _check_int("chunk_size", chunk_size, 1)
    lanes = _check_int("lanes", lanes, 1, MAX_LANES)
    if progress is not None and not callable(progress):
        raise ConfigTypeError("progress", f"must be callable or None, got {_type_name(progress)}")

    def run(batch: PackedBatch, prog) -> tuple[np.ndarray, np.ndarray]:
        n = len(batch)
        out = np.empty((n, N_OUT))
        y_end = np.empty((n, get_system(batch.kind).n_states))
        for lo in range(0, n, chunk_size):
            hi = min(n, lo + chunk_size)
            part = batch if (lo == 0 and hi == n) else batch.take(slice(lo, hi))
            out[lo:hi], y_end[lo:hi] = run_packed(part, lanes, final_state=True)
            if prog is not None:
                prog(hi - lo)
        return out, y_end

    if isinstance(cases, PackedBatch):
        system = get_system(cases.kind)
        return BatchResult(*run(cases, progress), tuple(system.states), tuple(system.state_units))
    return simulate_cases(cases, run, progress)


def simulate_cases(
    cases: object,
    run: Callable[[PackedBatch, Callable[[int], None] | None], tuple[np.ndarray, np.ndarray]],
    progress: Callable[[int], None] | None = None,
) -> BatchResult:
    """``cases`` (checked, :func:`check_cases`) packed one model at a time, each model's
    batch run by ``run(batch, progress)`` (its results (n, N_OUT) and final states (n,
    n_states)), and put back in order: how :func:`simulate_batch` assembles a batch,
    whatever runs it (:mod:`cdpr_tmd.studies.memo` too).  One model: ``progress`` goes
    to ``run`` and the result names its states; several: ``progress(k)`` after each
    model's k cases, the final states padded with NaN to the widest model."""
    cases = check_cases(cases)
    if not cases:
        return BatchResult(np.empty((0, N_OUT)), np.empty((0, 0)))
    groups = model_groups(cases)
    if len(groups) == 1:
        system = get_system(groups[0][0])
        return BatchResult(*run(pack(cases), progress), tuple(system.states),
                           tuple(system.state_units))  # fmt: skip
    # One kernel per model: run each model's cases, put results back in order.
    out = np.empty((len(cases), N_OUT))
    width = max(get_system(k).n_states for k, _ in groups)
    y_end = np.full((len(cases), width), np.nan)
    for _, idx in groups:
        o, y = run(pack([cases[i] for i in idx]), None)
        out[idx] = o
        y_end[idx, : y.shape[1]] = y
        if progress is not None:
            progress(len(idx))
    return BatchResult(out, y_end)


def _check_t_eval(t_eval: object) -> np.ndarray:
    """``t_eval`` as a contiguous float array, or a ConfigError naming ``t_eval``."""
    allowed = (
        f"a 1-D array of at most {MAX_SAMPLES} sample times in [0, {MAX_SAMPLE_TIME:g}] s, "
        "in increasing order"
    )
    try:
        t = np.array(t_eval, dtype=float)
    except (TypeError, ValueError):
        raise ConfigTypeError("t_eval", f"must be {allowed}, got {_type_name(t_eval)}") from None
    if t.ndim != 1:
        raise ConfigError("t_eval", f"must be {allowed}, got an array of shape {t.shape}")
    if t.size > MAX_SAMPLES:
        raise ConfigError("t_eval", f"must be {allowed}, got {t.size} times")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ConfigError("t_eval", f"must be {allowed}; t_eval[{bad[0]}] is {t[bad[0]]}")
    out = np.flatnonzero((t < 0) | (t > MAX_SAMPLE_TIME))
    if out.size:
        i = int(out[0])
        raise ConfigError("t_eval", f"must be {allowed}; t_eval[{i}] is {t[i]:g} s")
    down = np.flatnonzero(np.diff(t) < 0)
    if down.size:
        i = int(down[0])
        raise ConfigError(
            "t_eval",
            f"must be {allowed}; t_eval[{i + 1}] = {t[i + 1]:g} s comes after "
            f"t_eval[{i}] = {t[i]:g} s (sort it, e.g. np.sort(t_eval))",
        )
    return np.ascontiguousarray(t)


def simulate(
    case: Case,
    *,
    trajectory: bool = False,
    t_eval: np.ndarray | None = None,
    n_samples: int = 4001,
    horizon: float | None = None,
) -> SimulationResult:
    """Simulate one case.

    Parameters
    ----------
    case : Case
        The case (:meth:`Case.paper() <cdpr_tmd.model.case.Case.paper>`, or
        :func:`~cdpr_tmd.config.load_case` for a configuration file).
    trajectory : bool
        Also sample the response (``result.trajectory``).
    t_eval : array_like, optional
        Sample times, shape (n,), s: in [0, :data:`MAX_SAMPLE_TIME`] (1e7 s, the
        largest ``solver.t_max``), in increasing order, at most :data:`MAX_SAMPLES`;
        giving them implies ``trajectory``.  Default:
        ``n_samples`` points on ``[0, horizon]``.
    n_samples : int
        Samples of the default grid, in [2, :data:`MAX_SAMPLES`].
    horizon : float, optional
        End of the default sampling grid, s, in (0, :data:`MAX_SAMPLE_TIME`].  Default: 1.25 x the
        settling time (or ``t_end`` when not settled), at least 1 s.

    Returns
    -------
    SimulationResult
        Its :attr:`~SimulationResult.trajectory` is the sampled response
        (:class:`Trajectory`, times shape (n,) s, states shape (n, n_states)) when
        asked for, else None.  The trajectory is computed in a second pass without the
        early stop, on the same steps (so the settling time is identical).

    Raises
    ------
    ConfigError
        A bad argument, naming it and what is allowed: ``case`` not a Case, ``t_eval``
        not finite / negative / unsorted / not 1-D, ``n_samples`` or ``horizon`` out of
        range (a :class:`~cdpr_tmd.errors.ConfigTypeError`, also a TypeError, for a
        wrong type).

    Notes
    -----
    Until the previous release this returned the pair ``(result, trajectory)``;
    unpacking the result that way still works, with a :class:`DeprecationWarning`.
    """
    case = _check_case(case, "case")
    if not isinstance(trajectory, (bool, np.bool_)):
        raise ConfigTypeError("trajectory", f"must be True or False, got {_type_name(trajectory)}")
    n_samples = _check_int("n_samples", n_samples, 2, MAX_SAMPLES)
    if horizon is not None:
        ok = isinstance(horizon, (int, float, np.integer, np.floating)) and not isinstance(
            horizon, bool
        )
        allowed = f"a time in (0, {MAX_SAMPLE_TIME:g}] s"
        if not ok:
            raise ConfigTypeError("horizon", f"must be {allowed}, got {_type_name(horizon)}")
        if not (math.isfinite(horizon) and 0 < horizon <= MAX_SAMPLE_TIME):
            raise ConfigError("horizon", f"must be {allowed}, got {horizon}")
    if t_eval is not None:
        t_eval = _check_t_eval(t_eval)
    batch = pack([case])
    out, _, y_end = _run(batch, 1, True, _NO_T)
    if not trajectory and t_eval is None:
        return SimulationResult.from_row(out[0], y_end[0])
    if t_eval is None:
        ref = float(out[0, O_SETTLING]) if out[0, O_STATUS] == SETTLED else float(out[0, O_T_END])
        horizon = float(horizon) if horizon is not None else max(1.0, 1.25 * ref)
        t_eval = np.linspace(0.0, horizon, n_samples)
    t_stop = float(t_eval[-1]) if t_eval.size else float(out[0, O_T_END])
    long = dataclasses.replace(batch, t_max=np.array([max(t_stop, 1e-12)]))
    _, y_eval, _ = _run(long, 1, False, t_eval)
    traj = Trajectory(t_eval, y_eval[0], get_system(batch.kind).states)
    return SimulationResult.from_row(out[0], y_end[0], traj)
