"""What a model (a *system*) declares, once: its states, its parameters, its compiled
right-hand side and energy, and how a :class:`~cdpr_tmd.model.case.Case` becomes its
numbers.

The numerics never know which model they run: the kernel generator
(:mod:`cdpr_tmd.numerics.codegen`) reads a :class:`System` and writes the
state-width-specific driver code; the packer (:mod:`cdpr_tmd.numerics.packing`)
calls :attr:`System.pack`.  Adding a model is one new module in this folder that
defines a module-level ``SYSTEM`` (see ``docs/architecture.md``), or a family of
models, ``SYSTEMS``, each held in the module attribute its :attr:`System.attr` names.

The compiled functions' signatures (numba ``njit``, usually ``inline="always"`` for the
helpers they call; the generated kernels call them through
:func:`cdpr_tmd.numerics.kernel_support.kernel_function`, which compiles each once and
lets LLVM inline it into the lane loop, so they must not branch on data in ways LLVM
cannot turn into selects, and should not call library functions such as ``np.sin``,
which keep the lanes from vectorising):

``entry_force(y, p, e) -> tuple``
    The contribution of one *table entry* (e.g. one cable) to the ``n_sums`` summed
    forces, at state tuple ``y`` (``len(states)`` floats, SI units) with parameter
    tuple ``p`` (``len(params)`` floats, order of :attr:`System.params`); ``e`` is the
    entry's tuple of :attr:`System.table_fields` values.  An entry with the values
    :attr:`System.table_pad` must contribute exactly zero (batches are padded with
    such entries).  ``None`` for a model without a table.
``rhs(t, y, p, fe, s) -> tuple``
    d/dt of ``y`` at time ``t`` (s), given the applied force ``fe`` (N, on the body
    the excitation acts on) and the tuple ``s`` of the entries' summed forces.
``entry_context(y, p) -> tuple`` (optional)
    What every table entry and the right-hand side need at a state and would
    otherwise each compute again (the rigid platform's rotation): computed once per
    evaluation and passed on as a last argument, ``entry_force(y, p, e, x)`` and
    ``rhs(t, y, p, fe, s, x)``.  It is computed at the state the entries see (with
    ``[base]`` the frame-relative one), so it must not depend on the
    :attr:`System.base_states`.  ``None`` (the default): neither takes it.
``entry_energy(y, p, e) -> float``
    The energy stored in one table entry (J); ``None`` without a table.
``energy(y, p, se) -> float``
    Total mechanical energy (J), given the sum ``se`` of the entries' energies.
``band_energy(b, p, sb) -> float``
    A lower bound of :func:`energy` over every state whose watched component has
    ``|y[watched]| >= b`` (m), given ``sb``, the entries' energies summed at the state
    whose watched component is ``b`` and every other component zero; with a passive
    model (energy never increases once the force has ended), ``energy <
    band_energy(band)`` proves the watched state never leaves the band again
    (``docs/settling.md``).

The table is what makes one simulation's model differ in size from another's (a pose
where four cables have four rest lengths against one where they share one); the
kernel sums over it in a fixed order, so the result does not depend on the lanes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Param:
    """One kernel parameter of a system.

    Attributes
    ----------
    name : str
        Identifier (used in generated code and error messages).
    unit : str
        SI unit.
    lo, hi : float
        Allowed closed range (checked by :meth:`System.check`).
    doc : str
        One line.
    """

    name: str
    unit: str
    lo: float
    hi: float
    doc: str


def indices(params: tuple[Param, ...], *names: str) -> tuple[int, ...]:
    """The positions of the parameters ``names`` in the layout ``params`` (the
    compiled functions' constant indices, taken from the declaration by name so that
    the order is written once, in ``params``); ``KeyError`` naming an unknown one."""
    where = {p.name: i for i, p in enumerate(params)}
    missing = [n for n in names if n not in where]
    if missing:
        raise KeyError(f"no parameter {missing} in {[p.name for p in params]}")
    return tuple(where[n] for n in names)


#: A parameter layout's names and whether they are distinct, by the layout's identity
#: (:func:`vector` is called once per packed simulation).
_LAYOUTS: dict[int, tuple] = {}


def vector(params: tuple[Param, ...], values: dict[str, float]) -> tuple[float, ...]:
    """The parameter vector in the order of ``params`` from ``values`` (name -> value,
    SI): every declared name once, no other (``KeyError`` naming them, and a name
    declared twice)."""
    got = _LAYOUTS.get(id(params))
    if got is None or got[0] is not params:  # (the layout is held: its id stays its own)
        names = tuple(p.name for p in params)
        got = (params, names, len(set(names)) == len(names))
        if len(_LAYOUTS) >= 1024:
            _LAYOUTS.clear()
        _LAYOUTS[id(params)] = got
    _, names, distinct = got
    if distinct and len(values) == len(names):
        try:  # as many values as distinct names, each found: every name once, no other
            return tuple([float(values[n]) for n in names])
        except KeyError:
            pass
    distinct = set(names)
    missing = [n for n in names if n not in values]
    extra = [n for n in values if n not in distinct]
    twice = sorted({n for n in names if names.count(n) > 1})
    raise KeyError(f"parameter vector: missing {missing}, undeclared {extra}, declared "
                   f"twice {twice}")  # fmt: skip


def point_strokes(case, system: System, y: np.ndarray) -> np.ndarray:
    """The default :attr:`System.tmd_strokes`: TMD j's displacement (state
    ``system.tmd_states[j]``) minus the watched state's (the platform point the TMD
    sits on, for a point platform), m, shape (n, len(case.tmds)) from the samples ``y``
    (n, n_states)."""
    y = np.asarray(y, dtype=float)
    z1 = y[:, system.watched]
    cols = [system.states.index(name) for name in system.tmd_states[: len(case.tmds)]]
    return np.stack([y[:, c] - z1 for c in cols], axis=1) if cols else np.zeros((len(y), 0))


@dataclass(frozen=True)
class Packed:
    """One case as a system's numbers: initial state, parameters, table row."""

    y0: tuple[float, ...]
    params: tuple[float, ...]
    table: np.ndarray  # (nt,) float


def pad_field_major(rows: list[np.ndarray], pad: tuple[float, ...]) -> np.ndarray:
    """Field-major table rows of different entry counts as one array (n, nf c_max),
    ``nf = len(pad)``, each row padded with entries of the field values ``pad``.

    Parameters
    ----------
    rows : list of ndarray, each (nf c,)
        ``[field 0 of each of the c entries, field 1 of each, ...]``.
    pad : tuple of float
        The inert entry's field values (:attr:`System.table_pad`).
    """
    nf = len(pad)
    sizes = np.fromiter((r.size for r in rows), dtype=np.int64, count=len(rows))
    c_max = max(1, int(sizes.max()) // nf)
    out = np.empty((len(rows), nf, c_max))
    out[:] = np.asarray(pad, dtype=float)[None, :, None]
    for size in np.unique(sizes):  # the rows of each entry count at once
        c = int(size) // nf
        if c:
            at = np.flatnonzero(sizes == size)
            out[at, :, :c] = np.stack([rows[j] for j in at]).reshape(at.size, nf, c)
    return out.reshape(len(rows), nf * c_max)


@dataclass(frozen=True)
class System:
    """A model declaration.

    The attributes from ``variant_of`` on say when it is selected, and which ``Case``
    fields it needs (read by :func:`cdpr_tmd.model.systems.select`, so that ``Case``
    knows no model by name).

    Attributes
    ----------
    kind : str
        The ``model.kind`` that selects it.
    doc : str
        One paragraph: equations and assumptions.
    states, state_units : tuple of str
        State names and units (e.g. ``("z1", "v1")``, ``("m", "m/s")``).
    params : tuple of Param
        The parameter vector's layout, in order.
    watched : int
        Index of the state whose settling time is measured.
    passive : bool
        True if the energy never increases once the applied force has ended, so that
        the energy early stop is certified; False: the kernel runs to ``t_max``.
    rhs, energy, band_energy : numba dispatchers
        See the module docstring.
    table_fields : tuple of str
        Names of the fields of one table entry (a table row is field-major:
        ``[field 0 of every entry, field 1 of every entry, ...]``).
    table_pad : tuple of float
        Field values of an inert padding entry (contributes exactly zero).
    n_sums : int
        Length of the tuple ``entry_force`` returns.
    entry_force, entry_energy : numba dispatchers or None
        See the module docstring.
    entry_context : numba dispatcher or None
        See the module docstring (needs ``entry_force``).
    table_sizes : tuple of int
        The table sizes (entries per row) its kernel is written for, increasing: one
        kernel variant each (``run_c<n>``), and a batch runs the smallest that holds its
        widest row, padded with inert entries (bit-identical to the unpadded sums: an
        inert entry adds exactly zero).  Each variant is a cold compile of its own (about
        10-20 s of CPU, ``docs/numerics.md``), so a model lists only the sizes worth one:
        the default ``(4, 8, 16)`` runs a merged one-entry table (a centred pose) on the
        four-entry kernel; the paper's model keeps ``1`` as the stated sweep's fast path.
        Ignored without a table (``entry_force`` None).
    pack : callable
        ``pack(case) -> Packed``.
    pad_table : callable
        ``pad_table(rows: list[ndarray]) -> ndarray (n, nt)``: the rows of a batch as
        one 2-D array (rows may differ in length, e.g. in the number of cables).
    rhs_numpy : callable
        ``rhs_numpy(case) -> f`` with ``f(t, y, fe=0.0, zb=0.0, vb=0.0) -> ndarray``
        (``zb``, ``vb``: the frame's displacement, m, and velocity, m/s): the same
        right-hand side written independently in NumPy from the case (no packing, no
        merging), for the contract tests against SciPy.
    energy_numpy : callable
        ``energy_numpy(case) -> E`` with ``E(y) -> float`` (J), likewise.
    module : str
        The module that defines it (its source is hashed into generated kernels).
    attr : str
        The module attribute that holds it (``"SYSTEM"``; a module declaring several
        systems lists them in ``SYSTEMS`` and names each, e.g. ``"SYSTEM_2TMD"``).

    variant_of : str or None
        The ``model.kind`` whose cases it also runs when that model cannot take them
        (e.g. ``"nonlinear"`` for the electromagnetic and the several-TMD variants of
        the paper's model); None: selected by its own ``kind`` only.
    tmd_kinds : tuple of str
        The ``tmd.kind`` values it takes.
    tmd_friction : bool
        True if it models Coulomb friction in the TMD's guide (``tmd.friction > 0``);
        a case with friction runs only on such a model.
    max_tmds : int
        Most TMDs it carries (``[[tmd]]``).
    tmd_positions : bool
        True if its TMDs may sit off the platform centre (``tmd.position``).
    tmd_states : tuple of str
        The displacement state of each TMD slot, in ``[[tmd]]`` order.
    case_fields : tuple of str
        The ``Case`` fields it reads beyond the common ones: ``"tension_min"`` (it runs
        at the in-plane equilibrium tensions, :meth:`~cdpr_tmd.model.case.Case.cables`),
        ``"inertia"``, ``"rotational_damping"`` (a rotating platform).
    check_case : callable or None
        ``check_case(case)``: its own conditions on a case (a ``ConfigError`` naming the
        key), run when the case is built.
    tmd_strokes : callable or None
        ``tmd_strokes(case, y) -> ndarray (n, n_tmds)``: each TMD's displacement
        relative to its point on the platform (m) from the samples ``y`` (n,
        n_states); None: :func:`point_strokes`.
    n_modes : int
        Its out-of-plane modes (``linear.mode`` takes 1 to n_modes).
    linearised : bool
        Its cable forces are the linearisation of the nonlinear model's: a response
        whose peak leaves the linear range is warned about
        (:func:`~cdpr_tmd.model.validity.validity_warnings`).
    sampled : callable or None
        ``sampled(case, y) -> {state: ndarray (n,)}``: the states whose sampled value
        is not the integrated state itself (the electromagnetic model's coil current
        without an inductance), for ``simulate --csv``; None: every state as integrated.
    accounts : callable or None
        ``accounts(result) -> dict``: further numbers of a simulation's summary, from
        its :class:`~cdpr_tmd.numerics.engine.SimulationResult` (the electromagnetic
        model's energy accounts, J); None: none.
    base_states : tuple of str
        ``(displacement, velocity)``: the states the frame's out-of-plane motion z_b(t)
        shifts (``[base]``, ``docs/loads.md``): the kernel hands the table entries (the
        cables: spring and damper) the state with ``displacement - z_b`` and ``velocity
        - dz_b/dt``, and ``rhs`` the absolute state (air damping on the absolute
        velocity, the TMDs on the platform), so a model whose frame-anchored forces are
        all in its table entries takes base motion with no code of its own.  ``()``:
        the model does not take base motion (a case with one is refused naming
        ``base.kind``).  Its ``rhs_numpy`` then takes ``f(t, y, fe, zb, vb)``.
    work_estimate : callable or None
        ``work_estimate(params, table) -> ndarray (n,)``: a relative estimate of each
        simulation's work (its step count) from a packed batch's ``params`` (n,
        n_params) and ``table`` (n, table width), NumPy.  The engine gives the lanes the
        simulations in decreasing estimate, so that the longest start first and the
        lanes and threads end together (``docs/numerics.md``, "The order of a batch");
        results do not depend on the order.  ``None``: the order given.
    """

    kind: str
    doc: str
    states: tuple[str, ...]
    state_units: tuple[str, ...]
    params: tuple[Param, ...]
    watched: int
    passive: bool
    rhs: Callable
    energy: Callable
    band_energy: Callable
    pack: Callable
    pad_table: Callable
    rhs_numpy: Callable
    energy_numpy: Callable
    module: str
    sources: tuple[str, ...] = field(default=())
    attr: str = "SYSTEM"
    table_fields: tuple[str, ...] = field(default=())
    table_pad: tuple[float, ...] = field(default=())
    n_sums: int = 1
    entry_force: Callable | None = None
    entry_energy: Callable | None = None
    entry_context: Callable | None = None
    table_sizes: tuple[int, ...] = (4, 8, 16)
    variant_of: str | None = None
    tmd_kinds: tuple[str, ...] = ("mechanical",)
    tmd_friction: bool = False
    max_tmds: int = 1
    tmd_positions: bool = False
    tmd_states: tuple[str, ...] = ("z2",)
    case_fields: tuple[str, ...] = ()
    check_case: Callable | None = None
    tmd_strokes: Callable | None = None
    n_modes: int = 1
    linearised: bool = False
    sampled: Callable | None = None
    accounts: Callable | None = None
    base_states: tuple[str, ...] = ()
    work_estimate: Callable | None = None

    def takes(self, tmd_kind: str, n_tmds: int, friction: bool = False) -> bool:
        """Whether it runs a case with ``n_tmds`` TMDs of kind ``tmd_kind`` (with
        ``friction``: Coulomb friction in the TMD's guide)."""
        return ((n_tmds == 0 or tmd_kind in self.tmd_kinds) and n_tmds <= self.max_tmds
                and (not friction or self.tmd_friction))  # fmt: skip

    def strokes(self, case, y: np.ndarray) -> np.ndarray:
        """Each TMD's stroke, signed (m, shape (n, len(case.tmds))), from the samples
        ``y`` (n, n_states): :attr:`tmd_strokes` or :func:`point_strokes`."""
        f = self.tmd_strokes or (lambda c, yy: point_strokes(c, self, yy))
        return f(case, y)

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_params(self) -> int:
        return len(self.params)

    def __post_init__(self) -> None:
        if len(self.table_pad) != len(self.table_fields):
            raise ValueError(f"{self.kind}: table_pad must give one value per table field")
        if (self.entry_force is None) != (self.entry_energy is None):
            raise ValueError(f"{self.kind}: entry_force and entry_energy go together")
        if self.entry_context is not None and self.entry_force is None:
            raise ValueError(f"{self.kind}: entry_context needs entry_force (a table)")
        if self.entry_force is not None and not self.table_fields:
            raise ValueError(f"{self.kind}: a model with entry_force declares table_fields")
        sizes = self.table_sizes
        if (
            not sizes
            or any(isinstance(n, bool) or not isinstance(n, int) or n < 1 for n in sizes)
            or any(a >= b for a, b in zip(sizes, sizes[1:], strict=False))
        ):
            raise ValueError(
                f"{self.kind}: table_sizes must be increasing integers >= 1, got {sizes!r}"
            )
        if self.base_states and (
            len(self.base_states) != 2
            or not set(self.base_states) <= set(self.states)
            or self.entry_force is None
        ):
            raise ValueError(
                f"{self.kind}: base_states names a displacement and a velocity state, and "
                "the frame's motion reaches only the table entries (entry_force)"
            )
        if len(self.tmd_states) < self.max_tmds or not set(self.tmd_states) <= set(self.states):
            raise ValueError(f"{self.kind}: tmd_states must name a state per TMD slot")

    def param_index(self, name: str) -> int:
        """Position of parameter ``name`` in the parameter vector."""
        for i, p in enumerate(self.params):
            if p.name == name:
                return i
        raise KeyError(f"{self.kind} has no parameter {name!r}")

    def check(self, params) -> None:
        """Raise ``ValueError`` naming the parameter if a value is out of its range."""
        for p, v in zip(self.params, params, strict=True):
            if not (p.lo <= v <= p.hi):
                raise ValueError(
                    f"{self.kind}: parameter {p.name} must be in [{p.lo:g}, {p.hi:g}] "
                    f"{p.unit}, got {v!r}"
                )
