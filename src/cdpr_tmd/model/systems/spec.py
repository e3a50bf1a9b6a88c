"""What a model (a *system*) declares, once: its states, its parameters, its compiled
right-hand side and energy, and how a :class:`~cdpr_tmd.model.case.Case` becomes its
numbers.

The numerics never know which model they run: the kernel generator
(:mod:`cdpr_tmd.numerics.codegen`) reads a :class:`System` and writes the
state-width-specific driver code; the packer (:mod:`cdpr_tmd.numerics.packing`)
calls :attr:`System.pack`.  Adding a model is one new module in this folder that
defines a module-level ``SYSTEM`` (see ``docs/architecture.md``).

The compiled functions' signatures (numba ``njit(inline="always")``):

``rhs(t, y, p, fe, tab, i) -> tuple``
    d/dt of the state tuple ``y`` (``len(states)`` floats, SI units) at time ``t``
    (s), with parameter tuple ``p`` (``len(params)`` floats, order of
    :attr:`System.params`), applied force ``fe`` (N, on the body the excitation acts
    on) and the batch's per-simulation table ``tab`` (2-D float array; row ``i`` is
    this simulation's, e.g. the cables).
``energy(y, p, tab, i) -> float``
    Total mechanical energy, J.
``band_energy(e, p, tab, i) -> float``
    A lower bound of :func:`energy` over every state whose watched component has
    ``|y[watched]| >= e`` (m); with a passive model (energy never increases once the
    force has ended), ``energy < band_energy(band)`` proves the watched state never
    leaves the band again (``docs/settling.md``).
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

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_params(self) -> int:
        return len(self.params)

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
