"""The paper's nonlinear model with a semi-active TMD: its damper's coefficient b(t) is
controlled within ``[b_min, b_max]`` by a groundhook law (``docs/semi_active.md``); the
energy it dissipates is a state.

State ``(z1, v1, z2, v2, e_device)``: platform and TMD displacements (m) and velocities
(m/s), and the energy the controlled damper has dissipated (J)::

    v = v1 - v2,  q = v1 v                         relative velocity, groundhook product
    groundhook_on_off:       b = b_min + (b_max - b_min) (1 + q / sqrt(q^2 + v_s^4)) / 2
    groundhook_continuous:   b = clip(g q / (v^2 + v_s^2), b_min, b_max)
    F_t = k_a (z1 - z2) + b v
    m_e z1'' = f(t) - F_rz(z1) - F_bz(z1, z1') - b_r z1' - F_t,   m_a z2'' = F_t
    e_device' = b v^2

The on-off law is the groundhook switch (b_max when v1 (v1 - v2) > 0, else b_min)
smoothed over ``|q| ~ v_s^2`` (``tmd.switch_velocity``): the kernel's trial step stays
branch-free and the integrator keeps its order; the continuous law asks for the
groundhook force ``g v1`` and gets what a passive damper in the range gives (the
ratio regularised by ``v_s^2``).  ``docs/semi_active.md`` measures both smoothings
against SciPy ``solve_ivp`` with events at the switching surfaces.

Passive: b >= b_min >= 0, so the device's power ``b v^2`` is never negative and, after
the applied force, the energy (kinetic, TMD spring, cables) only decreases; the band
bound (the cables' potential) holds as in the paper's model, so the energy early stop
stays certified.  With a mechanical TMD (``model.kind = "nonlinear_semi_active"``
chosen directly) the damper is the constant ``b_a``: the paper's TMD.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cdpr_tmd.model.systems import out_of_plane as nl
from cdpr_tmd.model.systems.spec import Packed, Param, System, indices, vector

PARAMS = (
    *nl.PARAMS,
    Param("semi", "-", 0.0, 1.0, "1: the damper is controlled; 0: the constant b_a"),
    Param("cont", "-", 0.0, 1.0, "1: groundhook_continuous; 0: groundhook_on_off"),
    Param("b_min", "N s/m", 0.0, 1e6, "smallest damping"),
    Param("b_max", "N s/m", 0.0, 1e6, "largest damping"),
    Param("gain", "N s/m", 0.0, 1e6, "groundhook gain g (continuous law)"),
    Param("v_s2", "m^2/s^2", 1e-18, 1e6, "smoothing velocity squared v_s^2"),
    Param("v_s4", "m^4/s^4", 1e-36, 1e12, "v_s^4 (derived)"),
)
SEMI, CONT, BMIN, BMAX, GAIN, VS2, VS4 = indices(
    PARAMS, "semi", "cont", "b_min", "b_max", "gain", "v_s2", "v_s4"
)
ME, BR, TMD, MA, KA, BA = nl.ME, nl.BR, nl.TMD, nl.MA, nl.KA, nl.BA
INV_ME, INV_MA = nl.INV_ME, nl.INV_MA
STATES = ("z1", "v1", "z2", "v2", "e_device")
UNITS = ("m", "m/s", "m", "m/s", "J")


@njit(cache=True, inline="always", error_model="numpy")
def damping(v1, v, p):
    """The controlled damper's coefficient b (N s/m) at platform velocity ``v1`` and
    relative velocity ``v`` (m/s): selects, no branch."""
    q = v1 * v
    on_off = p[BMIN] + (p[BMAX] - p[BMIN]) * (0.5 + 0.5 * q / math.sqrt(q * q + p[VS4]))
    cont = min(max(p[GAIN] * q / (v * v + p[VS2]), p[BMIN]), p[BMAX])
    b = cont if p[CONT] != 0.0 else on_off
    return b if p[SEMI] != 0.0 else p[BA]


@njit(cache=True, inline="always", error_model="numpy")
def rhs(t, y, p, fe, s):
    z1, v1, z2, v2 = y[0], y[1], y[2], y[3]
    v = v1 - v2
    b = damping(v1, v, p)
    ft = p[KA] * (z1 - z2) + b * v
    fa = s[0] + p[BR] * v1
    if p[TMD] != 0.0:
        a1 = (fe - fa - ft) * p[INV_ME]
        a2 = ft * p[INV_MA]
        v2d = v2
        pw = b * v * v
    else:
        a1 = (fe - fa) * p[INV_ME]
        a2 = 0.0
        v2d = 0.0
        pw = 0.0
    return (v1, a1, v2d, a2, pw)


@njit(cache=True, inline="always", error_model="numpy")
def energy(y, p, se):
    """Kinetic, TMD spring and cable energy (J); not the account."""
    return nl.tmd_energy(y, p) + se


@njit(cache=True, inline="always", error_model="numpy")
def band_energy(b, p, sb):
    # The cable potential at z1 = b grows with |z1|; every other term is >= 0.
    return sb


def control_values(case) -> dict[str, float]:
    """The semi-active parameters of a case by name (inert for another TMD kind)."""
    t = case.tmd
    semi = bool(t.enabled) and t.kind == "semi_active"
    vs = float(t.switch_velocity)
    return {
        "semi": 1.0 if semi else 0.0,
        "cont": 1.0 if t.control == "groundhook_continuous" else 0.0,
        "b_min": float(t.damping_min),
        "b_max": float(t.damping_max),
        "gain": float(t.gain),
        "v_s2": vs * vs,
        "v_s4": (vs * vs) ** 2,
    }


def pack(case) -> Packed:
    """The case's initial state, parameter vector and table row (merged cables)."""
    row, _, k_lin = nl.cable_row(case)
    params = vector(PARAMS, {**nl.param_values(case, k_lin), **control_values(case)})
    return Packed((*nl.initial_state(case), 0.0), params, row)


# -- independent NumPy versions ------------------------------------------------------


def damping_numpy(case, v1, v):
    """The law as written in the module docstring, in NumPy (N s/m)."""
    t = case.tmd
    if not (t.enabled and t.kind == "semi_active"):
        return np.full(np.shape(v1), float(t.damping))
    vs = t.switch_velocity
    q = np.asarray(v1) * np.asarray(v)
    if t.control == "groundhook_continuous":
        return np.clip(t.gain * q / (np.asarray(v) ** 2 + vs**2), t.damping_min, t.damping_max)
    return t.damping_min + (t.damping_max - t.damping_min) * 0.5 * (1.0 + q / np.hypot(q, vs**2))


def rhs_numpy(case):
    """An independent NumPy right-hand side (the paper's structure force,
    :func:`~cdpr_tmd.model.systems.out_of_plane.structure_force_numpy`, and the law)."""
    force = nl.structure_force_numpy(case)
    t = case.tmd
    me = case.platform_mass

    def f(tt, y, fe=0.0):
        z1, v1, z2, v2 = y[:4]
        fs = force(z1, v1)
        if not t.enabled:
            return np.array([v1, (fe - fs) / me, 0.0, 0.0, 0.0])
        v = v1 - v2
        b = float(damping_numpy(case, v1, v))
        ft = t.stiffness * (z1 - z2) + b * v
        return np.array([v1, (fe - fs - ft) / me, v2, ft / t.mass, b * v * v])

    return f


def energy_numpy(case):
    """Kinetic, TMD spring and cable energy in NumPy (J), without the account."""
    base = nl.energy_numpy(case)
    return lambda y: base(y[:4])


SYSTEM = System(
    kind="nonlinear_semi_active",
    doc=__doc__.split("\n\n")[0],
    states=STATES,
    state_units=UNITS,
    params=PARAMS,
    watched=0,
    passive=True,
    rhs=rhs,
    energy=energy,
    band_energy=band_energy,
    table_fields=nl.TABLE_FIELDS,
    table_pad=nl.TABLE_PAD,
    entry_force=nl.cable_force,
    entry_energy=nl.cable_potential,
    pack=pack,
    pad_table=nl.pad_table,
    rhs_numpy=rhs_numpy,
    energy_numpy=energy_numpy,
    module=__name__,
    sources=(nl.__name__,),
    variant_of="nonlinear",
    tmd_kinds=("mechanical", "semi_active"),
    check_case=nl.check_restoring,
)
