"""Packing: cases as plain arrays for the compiled kernels (and for Dask workers).

A :class:`PackedBatch` holds one model's simulations, leading dimension the
simulation: the model's initial states, parameter vectors and table rows (what
:attr:`System.pack <cdpr_tmd.model.systems.spec.System.pack>` gives), and the
model-independent controls (excitation, tolerances, settling band, budget).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from cdpr_tmd.model import loads
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.params import LOAD_KINDS, Base, Excitation
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.numerics.status import (
    BAND_ABSOLUTE,
    BAND_RELATIVE,
    FORCE_HALF_SINE,
    FORCE_HARMONIC,
    FORCE_NONE,
    FORCE_RECTANGULAR,
    FORCE_SWEEP_LINEAR,
    FORCE_SWEEP_LOG,
    FORCE_TABLE,
    N_FORCE_PAR,
)

FORCE_CODES = {
    "impulse": FORCE_NONE,
    "none": FORCE_NONE,
    "half_sine": FORCE_HALF_SINE,
    "rectangular": FORCE_RECTANGULAR,
    "harmonic": FORCE_HARMONIC,
    "random": FORCE_TABLE,
    "record": FORCE_TABLE,
}


def force_code(ex: Excitation) -> tuple[int, tuple[float, float, float]]:
    """The kernel's force kind (``FORCE_*``) and its parameters ``(p0, p1, p2)`` for an
    excitation (:func:`cdpr_tmd.numerics.kernel_support.applied_force`): harmonic
    ``(2 pi f, phase, 0)``; linear sweep ``(2 pi f0, phase, pi (f1 - f0) / T)``;
    logarithmic sweep ``(2 pi f0 / b, phase, b)``, ``b = ln(f1 / f0) / T``."""
    if ex.kind == "sweep":
        f0, f1, dur = ex.frequency_start, ex.frequency_end, ex.duration
        if ex.chirp == "logarithmic" and f1 != f0:
            b = math.log(f1 / f0) / dur
            return FORCE_SWEEP_LOG, (2.0 * math.pi * f0 / b, ex.phase, b)
        return FORCE_SWEEP_LINEAR, (2.0 * math.pi * f0, ex.phase, math.pi * (f1 - f0) / dur)
    if ex.kind == "harmonic":
        return FORCE_HARMONIC, (2.0 * math.pi * ex.frequency, ex.phase, 0.0)
    return FORCE_CODES[ex.kind], (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PackedBatch:
    """A batch of simulations of one model as arrays (leading dimension: simulation).

    Slicing with :meth:`take` gives a smaller batch, so a study can be cut into chunks
    that run anywhere (a thread, a process, a Dask worker) with
    :func:`cdpr_tmd.numerics.engine.run_packed`.
    """

    kind: str  # model.kind
    y0: np.ndarray  # (n, n_states) SI
    params: np.ndarray  # (n, n_params), the model's parameter layout
    table: np.ndarray  # (n, n_table), e.g. the cables
    force_kind: np.ndarray  # (n,) int64, FORCE_*
    force_amp: np.ndarray  # (n,) N
    force_dur: np.ndarray  # (n,) s: when the load ends (inf: never)
    force_par: np.ndarray  # (n, N_FORCE_PAR), the kind's parameters (force_code)
    force_row: np.ndarray  # (n,) int64, row of force_t / force_v (tables only)
    force_t: np.ndarray  # (r, m) s, the distinct force tables' times (shared, not sliced)
    force_v: np.ndarray  # (r, m) N, their forces
    force_n: np.ndarray  # (r,) int64, entries of each table
    h_max: np.ndarray  # (n,) s, the largest step the load allows (inf: any)
    t_max: np.ndarray  # (n,) s
    rtol: np.ndarray  # (n,)
    atol: np.ndarray  # (n,) state units (already scaled by the reference velocity)
    max_steps: np.ndarray  # (n,) int64
    band_mode: np.ndarray  # (n,) int64
    band: np.ndarray  # (n,) fraction or m
    # The frame's motion ([base]; two arrays, so that the kernels' argument lists stay
    # short enough for numba):
    base_code: np.ndarray  # (n, 2) int64: FORCE_NONE / _HARMONIC / _TABLE, force_t row
    base_par: np.ndarray  # (n, 4): amplitude m, end s (inf: never), 2 pi f rad/s, phase 0

    def __len__(self) -> int:
        return int(self.y0.shape[0])

    @property
    def moving_frame(self) -> bool:
        """Whether the frame moves in any simulation (``[base]``): the batch then runs
        the kernels' base-motion variant (``run_c<n>b``)."""
        return bool(np.any(self.base_code[:, 0] != FORCE_NONE))

    def take(self, index) -> PackedBatch:
        """The sub-batch ``index`` (a slice or an integer index array)."""
        return PackedBatch(
            self.kind,
            *(
                getattr(self, f)
                if f in SHARED_FIELDS
                else np.ascontiguousarray(getattr(self, f)[index])
                for f in ARRAY_FIELDS
            ),
        )

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The arrays in kernel argument order."""
        return tuple(getattr(self, f) for f in ARRAY_FIELDS)


ARRAY_FIELDS = tuple(f.name for f in fields(PackedBatch) if f.name != "kind")
#: The fields every simulation of a batch shares (indexed by ``force_row``): a slice
#: of the batch keeps them whole.
SHARED_FIELDS = ("force_t", "force_v", "force_n")


def reference_velocity(case: Case) -> float:
    """The velocity scale (m/s) of a case's response: the platform velocity its
    excitation's impulse gives, ``J / m_e`` (for a pulse, the pulse's impulse:
    ``2 F T / pi`` for a half sine, ``F T`` for a rectangle, over ``m_e``).

    With the frame moving (``[base]``), the larger of that and the frame's velocity
    scale (:func:`cdpr_tmd.model.loads.velocity_scale`; the frame's alone for the
    excitation ``none``).

    ``solver.atol`` is the absolute tolerance for a reference velocity of 1 m/s; the
    engine multiplies it by this scale, so that the accuracy of a settling time (a
    fraction of the response) does not depend on the size of the excitation.
    """
    ex = case.excitation
    if ex.kind == "impulse":
        j = ex.impulse
    elif ex.kind == "half_sine":
        j = 2.0 * ex.peak_force * ex.duration / math.pi
    elif ex.kind == "rectangular":
        j = ex.peak_force * ex.duration
    elif ex.kind == "none":
        j = 0.0 if case.base.active else case.platform_mass  # nothing moves: 1 m/s
    else:
        j = loads.force_scale(ex)
    v = j / case.platform_mass
    if case.base.active:  # the frame's velocity scale (docs/loads.md)
        v = max(v, loads.velocity_scale(case.base))
        if not v > 0.0:  # a record of a frame that does not move: 1 m/s
            v = 1.0
    return v


def _force_tables(excitations: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The distinct force tables (and z_b tables of the frame's motion; rows padded
    with their last entry), at least one row."""
    recs = [loads.load_record(ex) for ex in excitations]
    m = max([2, *(t.size for t, _ in recs)])
    ft = np.zeros((max(1, len(recs)), m))
    fv = np.zeros_like(ft)
    fn = np.full(ft.shape[0], 2, dtype=np.int64)
    ft[:, 1] = 1.0
    for r, (t, v) in enumerate(recs):
        ft[r, : t.size], fv[r, : t.size], fn[r] = t, v, t.size
        ft[r, t.size :], fv[r, t.size :] = t[-1], v[-1]
    return ft, fv, fn


def _excitation_row(ex: Excitation, tables: dict) -> tuple:
    """``(force kind, its 3 parameters, amplitude, duration or end, table row, largest
    step)`` of an excitation; a tabulated load takes (or shares) a row of ``tables``."""
    fk, fp = force_code(ex)
    if ex.kind in ("half_sine", "rectangular"):
        fa, fd = ex.peak_force, ex.duration
    else:  # the impulse and none: no force (fd = 0); the loads: until their end
        fa = ex.amplitude
        fd = loads.load_end(ex) if ex.kind in LOAD_KINDS else 0.0
    frow = tables.setdefault(ex, len(tables)) if ex.kind in loads.TABLE_KINDS else 0
    return fk, fp, fa, fd, frow, loads.max_step(ex)


def _base_row(b: Base, tables: dict) -> tuple:
    """``(motion kind, table row, (amplitude, end, p0, p1), largest step)`` of the
    frame's motion, or None when the frame does not move."""
    if not b.active:
        return None
    code, (p0, p1, _) = force_code(b)
    row = tables.setdefault(b, len(tables)) if b.kind in loads.TABLE_KINDS else 0
    return code, row, (b.amplitude, loads.load_end(b), p0, p1), loads.max_step(b)


def _once(seen: dict, obj, make):
    """``make(obj)``, computed once per object of a batch: ``seen`` keys it by identity,
    and an entry holds its object and is used only for that one (``is``), so an id a
    freed object left to a new one cannot give the new one the old one's value."""
    got = seen.get(id(obj))
    if got is None or got[0] is not obj:
        got = seen[id(obj)] = (obj, make(obj))
    return got[1]


def pack(cases: Sequence[Case]) -> PackedBatch:
    """Pack cases (all of one :attr:`Case.system_kind <cdpr_tmd.model.case.Case.system_kind>`,
    the model that ``model.kind`` and ``tmd.kind`` select) into arrays for the compiled kernels.

    The model part of a case is packed once per distinct (robot, pose, cable laws,
    model) and reused, so a TMD sweep at one pose costs one inverse kinematics; an
    excitation, a frame motion, a solver and a settling object shared by several cases
    are read once.

    Raises
    ------
    ValueError
        If there are no cases or they are of different models.
    """
    cases = list(cases)
    n = len(cases)
    if n == 0:
        raise ValueError("pack needs at least one case")
    kind = cases[0].system_kind
    system = get_system(kind)
    y0, prm, rows, exs, bases, ctl = [], [], [], [], [], []
    tables: dict[Excitation | Base, int] = {}
    seen_ex: dict = {}
    seen_base: dict = {}
    seen_solver: dict = {}
    seen_settling: dict = {}
    for c in cases:
        if c.system_kind != kind:
            raise ValueError(
                "all cases of a batch must run one model (model.kind and tmd.kind: "
                f"Case.system_kind), got {kind!r} and {c.system_kind!r}"
            )
        pk = system.pack(c)
        y0.append(pk.y0)
        prm.append(pk.params)
        rows.append(pk.table)
        exs.append(_once(seen_ex, c.excitation, lambda ex: _excitation_row(ex, tables)))
        bases.append(_once(seen_base, c.base, lambda b: _base_row(b, tables)))
        sv = _once(seen_solver, c.solver, lambda v: (v.t_max, v.rtol, v.atol, v.max_steps))
        st = _once(
            seen_settling,
            c.settling,
            lambda v: (BAND_ABSOLUTE if v.mode == "absolute" else BAND_RELATIVE, v.band),
        )
        ctl.append((*sv, *st, reference_velocity(c)))
    fk = np.array([e[0] for e in exs], dtype=np.int64)
    fp = np.array([e[1] for e in exs], dtype=float).reshape(n, N_FORCE_PAR)
    fa = np.array([e[2] for e in exs], dtype=float)
    fd = np.array([e[3] for e in exs], dtype=float)
    frow = np.array([e[4] for e in exs], dtype=np.int64)
    hmax = np.array([e[5] for e in exs], dtype=float)
    zcode = np.zeros((n, 2), dtype=np.int64)
    zpar = np.zeros((n, 4))
    for i, z in enumerate(bases):
        if z is not None:  # the frame's motion: its table beside the forces' (shared rows)
            zcode[i] = z[0], z[1]
            zpar[i] = z[2]
            hmax[i] = min(hmax[i], z[3])
    cols = np.array(ctl, dtype=float).reshape(n, 7)
    t_max, rtol = cols[:, 0].copy(), cols[:, 1].copy()
    atol = cols[:, 2] * cols[:, 6]
    max_steps = np.array([s[3] for s in ctl], dtype=np.int64)
    band_mode = np.array([s[4] for s in ctl], dtype=np.int64)
    band = cols[:, 5].copy()
    table = system.pad_table(rows)
    ft, fv, fn = _force_tables(tables)
    return PackedBatch(
        kind, np.array(y0, dtype=float).reshape(n, system.n_states),
        np.array(prm, dtype=float).reshape(n, system.n_params), table, fk, fa, fd, fp,
        frow, ft, fv, fn, hmax, t_max, rtol, atol, max_steps, band_mode, band, zcode, zpar,
    )  # fmt: skip
