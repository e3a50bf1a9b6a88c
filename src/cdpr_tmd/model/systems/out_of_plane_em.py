"""The paper's nonlinear model with an electromagnetic TMD: a coil moving with the TMD
mass in a magnet's field fixed to the platform, loaded by a resistance, plus
Coulomb friction on the TMD's guide; the dissipated and harvested energies are
states, so that the energy balance can be checked and reported
(``docs/electromagnetic.md``).

State ``(z1, v1, z2, v2, i, e_harvested, e_coil, e_friction, e_other)``: platform and
TMD displacements (m) and velocities (m/s), the coil current (A), and four energy
accounts (J), each the time integral of a dissipated power::

    v = v1 - v2                                   relative velocity
    L i' = K v - (R_c + R_l) i                    (L > 0; with L = 0, i = K v / (R_c + R_l))
    F_f = F_c v / sqrt(v^2 + v_eps^2)             regularised Coulomb friction
    F_t = k_a (z1 - z2) + b_a v + K i + F_f       force of the platform on the TMD mass
    m_e z1'' = f(t) - F_rz(z1) - F_bz(z1, z1') - b_r z1' - F_t
    m_a z2'' = F_t
    e_harvested' = R_l i^2,   e_coil' = R_c i^2,   e_friction' = F_f v,
    e_other' = b_r v1^2 + F_bz v1 + b_a v^2       (air, cable dampers, parasitic b_a)

The cable forces are the paper's (eqs. 7 and 10, as in
:mod:`~cdpr_tmd.model.systems.out_of_plane`, same merged table).  The energy
(:func:`energy`) is the kinetic energy, the TMD spring's, the cables' and the coil's
magnetic energy ``L i^2 / 2``, without the accounts: every account grows, and after
the applied force ``E(0) = E(t) + e_harvested + e_coil + e_friction + e_other``, so
the model is passive.

With ``L = 0`` the current is algebraic: the state ``i`` stays 0 (its derivative is 0)
and the right-hand side uses ``K v / (R_c + R_l)``; :func:`coil_current` gives the
current of a sampled state in both cases.  With a mechanical TMD (``tmd.kind =
"mechanical"``, when this model is chosen by ``model.kind = "nonlinear_em"``, or by
``tmd.friction > 0``: the paper's model has no friction) the coil is off (``K = 0``):
the paper's TMD with its energy accounts and the friction in its guide
(``tmd.friction``; 0: the paper's TMD exactly).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cdpr_tmd.model.systems import out_of_plane as nl
from cdpr_tmd.model.systems.spec import Packed, Param, System, indices, vector

PARAMS = (
    *nl.PARAMS,
    Param("K", "N/A", 0.0, 1e4, "force constant (= back-EMF constant, V s/m); 0: no coil"),
    Param("R_c", "ohm", 0.0, 1e6, "coil resistance"),
    Param("R_l", "ohm", 0.0, 1e9, "load resistance"),
    Param("g", "1/ohm", 0.0, np.inf, "1 / (R_c + R_l) (derived)"),
    Param("alg", "-", 0.0, 1.0, "1: L = 0, the current is algebraic; 0: the current is a state"),
    Param("inv_L", "1/H", 0.0, np.inf, "1 / L (0 when L = 0)"),
    Param("L", "H", 0.0, 1e3, "coil inductance"),
    Param("F_c", "N", 0.0, 1e4, "Coulomb friction force on the TMD guide"),
    Param("v_eps2", "m^2/s^2", 1e-18, 1e6, "friction regularisation velocity squared"),
)
K, RC, RL, G, ALG, INV_L, IND, FC, VEPS2 = indices(
    PARAMS, "K", "R_c", "R_l", "g", "alg", "inv_L", "L", "F_c", "v_eps2"
)
ME, BR, TMD, MA, KA, BA = nl.ME, nl.BR, nl.TMD, nl.MA, nl.KA, nl.BA
INV_ME, INV_MA = nl.INV_ME, nl.INV_MA
STATES = ("z1", "v1", "z2", "v2", "i", "e_harvested", "e_coil", "e_friction", "e_other")
UNITS = ("m", "m/s", "m", "m/s", "A", "J", "J", "J", "J")
#: The energy accounts' state indices, in :data:`STATES` order.
ACCOUNTS = (5, 6, 7, 8)


@njit(cache=True, inline="always", error_model="numpy")
def cable_forces(y, p, e):
    """Eqs. (7) and (10) for one merged cable ``e = (l0, k, b, pt)``: the total force
    and its damper part (N, along +z)."""
    l0, k, b, pt = e
    z = y[0]
    z2 = z * z
    L = math.sqrt(l0 * l0 + z2)
    lp = L + l0
    r = 1.0 / (L * lp)
    inv_l = r * lp
    s = z2 * (r * L)  # L - l0 = z^2 / (L + l0), without cancellation
    damper = b * z2 * inv_l * inv_l * y[1]
    return ((k * s + pt) * z * inv_l + damper, damper)


@njit(cache=True, inline="always", error_model="numpy")
def rhs(t, y, p, fe, s):
    z1, v1, z2, v2, i = y[0], y[1], y[2], y[3], y[4]
    v = v1 - v2
    cur = p[K] * p[G] * v if p[ALG] != 0.0 else i
    di = (p[K] * v - (p[RC] + p[RL]) * cur) * p[INV_L]
    ff = p[FC] * v / math.sqrt(v * v + p[VEPS2])
    ft = p[KA] * (z1 - z2) + p[BA] * v + p[K] * cur + ff
    fa = s[0] + p[BR] * v1
    c2 = cur * cur
    other = (p[BR] * v1 + s[1]) * v1 + p[BA] * v * v
    if p[TMD] != 0.0:
        a1 = (fe - fa - ft) * p[INV_ME]
        a2 = ft * p[INV_MA]
        v2d = v2
    else:
        a1 = (fe - fa) * p[INV_ME]
        a2 = 0.0
        v2d = 0.0
    return (v1, a1, v2d, a2, di, p[RL] * c2, p[RC] * c2, ff * v, other)


@njit(cache=True, inline="always", error_model="numpy")
def energy(y, p, se):
    """Kinetic, TMD spring, magnetic ``L i^2 / 2`` and cable energy (J); not the
    accounts."""
    e = 0.5 * p[ME] * y[1] * y[1] + 0.5 * p[IND] * y[4] * y[4]
    if p[TMD] != 0.0:
        d = y[0] - y[2]
        e += 0.5 * p[MA] * y[3] * y[3] + 0.5 * p[KA] * d * d
    return e + se


@njit(cache=True, inline="always", error_model="numpy")
def band_energy(b, p, sb):
    # The cable potential at z1 = b grows with |z1|; every other term is >= 0.
    return sb


def pack_params(case, k_lin: float) -> tuple[float, ...]:
    """The parameter vector of a case, built from :data:`PARAMS` by name."""
    t = case.tmd
    em = t.electromagnetic
    r = float(t.coil_resistance) + float(t.load_resistance)
    ind = float(t.inductance) if em else 0.0
    return vector(PARAMS, {
        **nl.param_values(case, k_lin),
        "K": float(t.force_constant) if em else 0.0,
        "R_c": float(t.coil_resistance),
        "R_l": float(t.load_resistance),
        "g": 1.0 / r,
        "alg": 1.0 if ind == 0.0 else 0.0,
        "inv_L": 1.0 / ind if ind > 0.0 else 0.0,
        "L": ind,
        "F_c": float(t.friction) if t.enabled else 0.0,
        "v_eps2": float(t.friction_velocity) ** 2,
    })  # fmt: skip


def initial_state(case) -> tuple[float, ...]:
    """At rest, no current, empty accounts; an impulse J gives the platform J / m_e."""
    return (*nl.initial_state(case), 0.0, 0.0, 0.0, 0.0, 0.0)


def pack(case) -> Packed:
    """The case's initial state, parameter vector and table row (merged cables)."""
    row, _, k_lin = nl.cable_row(case)
    return Packed(initial_state(case), pack_params(case, k_lin), row)


# -- independent NumPy versions ------------------------------------------------------


def _em_values(case) -> dict:
    t = case.tmd
    em = t.electromagnetic
    return {
        "K": t.force_constant if em else 0.0,
        "R_c": t.coil_resistance,
        "R_l": t.load_resistance,
        "L": t.inductance if em else 0.0,
        "F_c": t.friction if t.enabled else 0.0,
        "v_eps": t.friction_velocity,
    }


def coil_current(case, y: np.ndarray) -> np.ndarray:
    """The coil current (A) of sampled states ``y`` (shape (..., 9)): the state ``i``
    with an inductance, ``K (v1 - v2) / (R_c + R_l)`` without one; 0 for a case
    without an electromagnetic TMD."""
    y = np.asarray(y, dtype=float)
    c = _em_values(case)
    if not case.tmd.electromagnetic:
        return np.zeros(y.shape[:-1])
    if c["L"] > 0.0:
        return y[..., 4].copy()
    return c["K"] * (y[..., 1] - y[..., 3]) / (c["R_c"] + c["R_l"])


def rhs_numpy(case):
    """An independent NumPy right-hand side: eq. (7) with ``sin(atan(z / l0))`` and
    eq. (10), one term per cable, and the circuit and friction as written in the
    module docstring (the current from the circuit's equation directly)."""
    cs = case.cables()
    l0, kc, bc, pt = cs.rest_lengths, cs.stiffness, cs.damping, cs.pretension
    c = _em_values(case)
    t = case.tmd
    me, br = case.platform_mass, case.air_damping
    R = c["R_c"] + c["R_l"]

    def f(tt, y, fe=0.0, zb=0.0, vb=0.0):
        z1, v1, z2, v2, i = y[:5]
        zr, vr = z1 - zb, v1 - vb  # the cables act relative to the moving frame
        L = np.sqrt(l0**2 + zr**2)
        spring = np.sum((kc * (L - l0) + pt) * np.sin(np.arctan(zr / l0)))
        damper = np.sum(bc * (zr**2 / (l0**2 + zr**2)) * vr)
        if not t.enabled:
            return np.array(
                [v1, (fe - spring - damper - br * v1) / me, 0, 0, 0, 0, 0, 0,
                 br * v1**2 + damper * v1]
            )  # fmt: skip
        v = v1 - v2
        if c["L"] > 0.0:
            cur, di = i, (c["K"] * v - R * i) / c["L"]
        else:
            cur, di = c["K"] * v / R, 0.0
        ff = c["F_c"] * v / np.hypot(v, c["v_eps"])
        ft = t.stiffness * (z1 - z2) + t.damping * v + c["K"] * cur + ff
        return np.array(
            [
                v1,
                (fe - spring - damper - br * v1 - ft) / me,
                v2,
                ft / t.mass,
                di,
                c["R_l"] * cur**2,
                c["R_c"] * cur**2,
                ff * v,
                br * v1**2 + damper * v1 + t.damping * v**2,
            ]
        )

    return f


def energy_numpy(case):
    """Kinetic, TMD spring, magnetic and cable energy in NumPy (J), without the
    accounts."""
    base = nl.energy_numpy(case)
    ind = _em_values(case)["L"]
    return lambda y: base(y[:4]) + 0.5 * ind * y[4] ** 2


#: The energy accounts (J) by name, in the model's state order.
ACCOUNT_KEYS = ("harvested_energy", "coil_loss", "friction_loss", "other_loss")


def energy_accounts(energy_initial: float, energy_final: float, final_state) -> dict:
    """The energy accounts of a simulation of this model, from its result, J.

    Parameters
    ----------
    energy_initial, energy_final : float
        The energy after the impulse (or at the pulse end) and at ``t_end``, J
        (:class:`~cdpr_tmd.numerics.engine.SimulationResult`).
    final_state : sequence of float
        The state at ``t_end`` (:data:`~cdpr_tmd.model.systems.out_of_plane_em.STATES` order).

    Returns
    -------
    dict
        ``harvested_energy`` (in R_l), ``coil_loss`` (in R_c), ``friction_loss``,
        ``other_loss`` (air, cable dampers, parasitic b_a), all J from t = 0 to
        ``t_end``, and ``balance_residual``: ``energy_initial - energy_final - (their
        sum)``, J (0 up to the solver's accuracy for an impulse; for a pulse the
        accounts also hold what was dissipated while the force acted).
    """
    y = [float(v) for v in final_state]
    if len(y) != len(STATES):
        raise ValueError(f"expected a state of {len(STATES)} values {STATES}, got {len(y)}")
    acc = {name: y[j] for name, j in zip(ACCOUNT_KEYS, ACCOUNTS, strict=True)}
    acc["balance_residual"] = float(energy_initial) - float(energy_final) - sum(acc.values())
    return acc


def _sampled(case, y: np.ndarray) -> dict:
    """The coil current (A) as ``simulate --csv`` samples it (:func:`coil_current`)."""
    return {"i": coil_current(case, y)}


def _accounts(result) -> dict:
    """The energy accounts of a simulation (:func:`energy_accounts`), J."""
    return energy_accounts(result.energy_initial, result.energy_final, result.final_state)


SYSTEM = System(
    kind="nonlinear_em",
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
    n_sums=2,
    entry_force=cable_forces,
    entry_energy=nl.cable_potential,
    pack=pack,
    pad_table=nl.pad_table,
    rhs_numpy=rhs_numpy,
    energy_numpy=energy_numpy,
    module=__name__,
    sources=(nl.__name__,),
    variant_of="nonlinear",
    tmd_kinds=("mechanical", "electromagnetic"),
    tmd_friction=True,
    check_case=nl.check_restoring,
    sampled=_sampled,
    accounts=_accounts,
    base_states=("z1", "v1"),
)
