"""The paper's out-of-plane model with several linear TMDs on the platform
(``[[tmd]]``; ``docs/several_tmds.md``).

State ``(z1, v1, z2, v2, ..., z_{n+1}, v_{n+1})``: the platform's displacement (m) and
velocity (m/s), then each TMD mass's displacement and velocity::

    m_e z1'' = f(t) - F_rz(z1) - F_bz(z1, z1') - b_r z1' - sum_j F_j
    m_j zj'' = F_j,   F_j = k_j (z1 - zj) + b_j (z1' - zj')

with the cables of :mod:`cdpr_tmd.model.systems.out_of_plane` (eqs. 7 and 10, the same
merged-cable table).  One declaration serves every TMD count: the right-hand side and
the energy loop over ``(len(y) - 2) // 2`` TMDs, a number numba knows when it compiles
(the state is a fixed-length tuple), so each count's kernel is fully unrolled.  The
models ``nonlinear_<n>tmd`` carry n slots; a slot without a TMD has m = 1, k = b = 0
(its force and energy are exactly zero and its state stays at rest), so a case with
fewer TMDs (or none) runs on a larger model unchanged.

The derivative tuple is built with numba's ``tuple_setitem`` intrinsic (a copy of the
tuple with one item replaced), the one way to write a same-length tuple in a loop.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.cpython.unsafe.tuple import tuple_setitem

from cdpr_tmd.model.systems import out_of_plane as nl
from cdpr_tmd.model.systems.spec import Packed, Param, System, indices, vector

#: The TMD counts with a model of their own, ``nonlinear_<n>tmd`` (its ``kind``).
TMD_COUNTS = (2, 3)
#: The platform's parameters, then :data:`SLOT` per TMD slot.
PLATFORM = (
    Param("m_e", "kg", 1e-9, 1e9, "platform mass"),
    Param("b_r", "N s/m", 0.0, 1e12, "air damping on the platform"),
    Param("inv_m_e", "1/kg", 1e-9, 1e9, "1 / m_e (derived)"),
)
ME, BR, INV_ME = indices(PLATFORM, "m_e", "b_r", "inv_m_e")


def _slot(j: int) -> tuple[Param, ...]:
    return (
        Param(f"m_a{j}", "kg", 1e-12, 1e9, f"TMD {j} mass (1 in an empty slot)"),
        Param(f"k_a{j}", "N/m", 0.0, 1e12, f"TMD {j} stiffness"),
        Param(f"b_a{j}", "N s/m", 0.0, 1e12, f"TMD {j} damping"),
        Param(f"inv_m_a{j}", "1/kg", 1e-9, 1e12, f"1 / m_a{j} (derived)"),
    )


#: Offsets inside one TMD slot (its parameters' order): mass, stiffness, damping, 1 / mass.
M, K, B, INV_M = indices(_slot(1), "m_a1", "k_a1", "b_a1", "inv_m_a1")
TMD_BASE = len(PLATFORM)
TMD_STRIDE = len(_slot(1))


@njit(cache=True, inline="always", error_model="numpy")
def rhs(t, y, p, fe, s):
    n = (len(y) - 2) // 2
    z1 = y[0]
    v1 = y[1]
    d = y
    ft = 0.0
    for j in range(n):
        q = TMD_BASE + TMD_STRIDE * j
        vj = y[3 + 2 * j]
        f = p[q + K] * (z1 - y[2 + 2 * j]) + p[q + B] * (v1 - vj)
        ft += f
        d = tuple_setitem(d, 2 + 2 * j, vj)
        d = tuple_setitem(d, 3 + 2 * j, f * p[q + INV_M])
    d = tuple_setitem(d, 0, v1)
    return tuple_setitem(d, 1, (fe - (s[0] + p[BR] * v1) - ft) * p[INV_ME])


@njit(cache=True, inline="always", error_model="numpy")
def energy(y, p, se):
    """Kinetic energy of the platform and the TMDs, the TMD springs' and the cables'."""
    n = (len(y) - 2) // 2
    e = 0.5 * p[ME] * y[1] * y[1]
    for j in range(n):
        q = TMD_BASE + TMD_STRIDE * j
        dz = y[0] - y[2 + 2 * j]
        vj = y[3 + 2 * j]
        e += 0.5 * p[q + M] * vj * vj + 0.5 * p[q + K] * dz * dz
    return e + se


def _params(n: int) -> tuple[Param, ...]:
    return PLATFORM + tuple(p for j in range(1, n + 1) for p in _slot(j))


def _slots(case, n: int) -> list[tuple[float, float, float, float]]:
    """``(m, k, b, 1 / m)`` of each of the n slots (Case has checked that its TMDs fit)."""
    full = [(float(t.mass), float(t.stiffness), float(t.damping)) for t in case.tmds]
    full += [(1.0, 0.0, 0.0)] * (n - len(full))
    return [(m, k, b, 1.0 / m) for m, k, b in full]


def _packer(n: int):
    params = _params(n)
    slot_names = [tuple(p.name for p in _slot(j)) for j in range(1, n + 1)]

    def pack(case) -> Packed:
        """The case's initial state, parameter vector and table row (merged cables)."""
        row, _, _ = nl.cable_row(case)
        ex = case.excitation
        v0 = ex.impulse / case.platform_mass if ex.kind == "impulse" else 0.0
        m_e = float(case.platform_mass)
        values = {"m_e": m_e, "b_r": float(case.air_damping), "inv_m_e": 1.0 / m_e}
        for names, slot in zip(slot_names, _slots(case, n), strict=True):
            values.update(zip(names, slot, strict=True))
        return Packed((0.0, v0) + (0.0,) * (2 * n), vector(params, values), row)

    return pack


def rhs_numpy(case):
    """An independent NumPy right-hand side: the structure force of
    :func:`~cdpr_tmd.model.systems.out_of_plane.structure_force_numpy` and one TMD
    force per TMD, for as many slots as the state has."""
    force = nl.structure_force_numpy(case)
    tmds = case.tmds

    def f(t, y, fe=0.0, zb=0.0, vb=0.0):
        y = np.asarray(y, dtype=float)
        out = np.zeros_like(y)
        total = 0.0
        for j, tm in enumerate(tmds):
            z, v = y[2 + 2 * j], y[3 + 2 * j]
            fj = tm.stiffness * (y[0] - z) + tm.damping * (y[1] - v)
            out[2 + 2 * j] = v
            out[3 + 2 * j] = fj / tm.mass
            total += fj
        out[0] = y[1]
        out[1] = (fe - force(y[0], y[1], zb, vb) - total) / case.platform_mass
        return out

    return f


def energy_numpy(case):
    """Total energy in NumPy (J): kinetic energies, TMD springs, cables."""
    cables = nl.cable_energy_numpy(case)
    tmds = case.tmds

    def e(y):
        out = 0.5 * case.platform_mass * y[1] ** 2 + cables(y[0])
        for j, tm in enumerate(tmds):
            out += 0.5 * tm.mass * y[3 + 2 * j] ** 2
            out += 0.5 * tm.stiffness * (y[0] - y[2 + 2 * j]) ** 2
        return out

    return e


def _system(n: int) -> System:
    states, units = ["z1", "v1"], ["m", "m/s"]
    for j in range(2, n + 2):
        states += [f"z{j}", f"v{j}"]
        units += ["m", "m/s"]
    return System(
        kind=f"nonlinear_{n}tmd",
        doc=f"The paper's cable model with {n} TMD slots; " + __doc__.split("\n\n")[0],
        states=tuple(states),
        state_units=tuple(units),
        params=_params(n),
        watched=0,
        passive=True,
        rhs=rhs,
        energy=energy,
        band_energy=nl.band_energy,
        table_fields=nl.TABLE_FIELDS,
        table_pad=nl.TABLE_PAD,
        entry_force=nl.cable_force,
        entry_energy=nl.cable_potential,
        pack=_packer(n),
        pad_table=nl.pad_table,
        rhs_numpy=rhs_numpy,
        energy_numpy=energy_numpy,
        module=__name__,
        sources=(nl.__name__,),
        attr=f"SYSTEM_{n}TMD",
        variant_of="nonlinear",
        max_tmds=n,
        tmd_states=tuple(states[2::2]),
        check_case=nl.check_restoring,
        base_states=("z1", "v1"),
    )


#: One registered model per TMD count (``nonlinear_2tmd``, ``nonlinear_3tmd``).
SYSTEMS = tuple(_system(n) for n in TMD_COUNTS)
globals().update({s.attr: s for s in SYSTEMS})
