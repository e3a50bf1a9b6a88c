"""What a model (a *system*) declares, once: its states, its parameters, its compiled
right-hand side and energy, and how a :class:`~cdpr_tmd.model.case.Case` becomes its
numbers.

The numerics never know which model they run: the kernel generator
(:mod:`cdpr_tmd.numerics.codegen`) reads a :class:`System` and writes the
state-width-specific driver code; the packer (:mod:`cdpr_tmd.numerics.packing`)
calls :attr:`System.pack`.  Adding a model is one new module in this folder that
defines a module-level ``SYSTEM`` (see ``docs/architecture.md``), or a family of
models, ``SYSTEMS``, each held in the module attribute its :attr:`System.attr` names.

The compiled functions' signatures (numba ``njit(inline="always")``; they are inlined
into the generated kernel's lane loop, so they must not branch on data in ways LLVM
cannot turn into selects, and must not call non-inlined functions):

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
    c_max = max(1, max(r.size // nf for r in rows))
    out = np.zeros((len(rows), nf * c_max))
    for q, v in enumerate(pad):
        out[:, q * c_max : (q + 1) * c_max] = v
    for j, r in enumerate(rows):
        c = r.size // nf
        for q in range(nf):
            out[j, q * c_max : q * c_max + c] = r[q * c : (q + 1) * c]
    return out


@dataclass(frozen=True)
class System:
    """A model declaration.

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
    pack : callable
        ``pack(case) -> Packed``.
    pad_table : callable
        ``pad_table(rows: list[ndarray]) -> ndarray (n, nt)``: the rows of a batch as
        one 2-D array (rows may differ in length, e.g. in the number of cables).
    rhs_numpy : callable
        ``rhs_numpy(case) -> f`` with ``f(t, y, fe=0.0) -> ndarray``: the same
        right-hand side written independently in NumPy from the case (no packing, no
        merging), for the contract tests against SciPy.
    energy_numpy : callable
        ``energy_numpy(case) -> E`` with ``E(y) -> float`` (J), likewise.
    module : str
        The module that defines it (its source is hashed into generated kernels).
    attr : str
        The module attribute that holds it (``"SYSTEM"``; a module declaring several
        systems lists them in ``SYSTEMS`` and names each, e.g. ``"SYSTEM_2TMD"``).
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
        if self.entry_force is not None and not self.table_fields:
            raise ValueError(f"{self.kind}: a model with entry_force declares table_fields")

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
