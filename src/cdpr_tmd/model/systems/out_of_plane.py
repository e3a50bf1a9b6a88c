"""The paper's model: out-of-plane (z) motion of the platform on geometrically
nonlinear cables, with an optional linear TMD (eqs. 7, 10, 12-18 with ERRATA's
corrections).

State ``(z1, v1, z2, v2)``: platform displacement (m) and velocity (m/s), TMD mass
displacement (m) and velocity (m/s)::

    m_e z1'' = f(t) - F_rz(z1) - F_bz(z1, z1') - b_r z1' - k_a (z1 - z2) - b_a (z1' - z2')
    m_a z2'' = k_a (z1 - z2) + b_a (z1' - z2')

with, per cable of rest length l0, stiffness k, damping b and pretension pt,
``L = sqrt(l0^2 + z^2)``, spring force ``(k (L - l0) + pt) z / L`` (eq. 7) and damper
force ``b z^2 / L^2 z'`` (eq. 10).  Without a TMD, z2 and v2 stay zero (eq. 12).

Cables with the same rest length contribute ``(k s + pt) z / L + b z^2 / L^2 z'`` with
the same ``L``: the terms are linear in (k, b, pt), so :func:`pack` merges such cables
into one (exact algebra; at the centre of a symmetric robot the four cables are one
term).  The table row of a simulation is ``[l0 (c), k (c), b (c), pt (c)]`` for its
``c`` merged cables, padded to the batch's widest row.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.systems.arith import fma
from cdpr_tmd.model.systems.spec import Packed, Param, System, indices, pad_field_major, vector

PARAMS = (
    Param("m_e", "kg", 1e-9, 1e9, "platform mass"),
    Param("b_r", "N s/m", 0.0, 1e12, "air damping on the platform"),
    Param("tmd", "-", 0.0, 1.0, "1 with a TMD, 0 without"),
    Param("m_a", "kg", 1e-12, 1e9, "TMD mass (1 without a TMD, unused)"),
    Param("k_a", "N/m", 0.0, 1e12, "TMD stiffness"),
    Param("b_a", "N s/m", 0.0, 1e12, "TMD damping"),
    Param("k_lin", "N/m", 0.0, 1e15, "linearised cable stiffness sum(pt / l0) at z = 0"),
    Param("inv_m_e", "1/kg", 1e-9, 1e9, "1 / m_e (derived: multiplications, not divisions)"),
    Param("inv_m_a", "1/kg", 1e-9, 1e12, "1 / m_a (derived; 1 without a TMD)"),
)
ME, BR, TMD, MA, KA, BA, KLIN, INV_ME, INV_MA = indices(
    PARAMS, "m_e", "b_r", "tmd", "m_a", "k_a", "b_a", "k_lin", "inv_m_e", "inv_m_a"
)
STATES = ("z1", "v1", "z2", "v2")
UNITS = ("m", "m/s", "m", "m/s")


TABLE_FIELDS = ("l0", "k", "b", "pt")
#: A padding cable: 1 m long, no stiffness, damping or pretension (zero force).
TABLE_PAD = (1.0, 0.0, 0.0, 0.0)


@njit(cache=True, inline="always", error_model="numpy")
def cable_force(y, p, e):
    """Eqs. (7) and (10) for one merged cable ``e = (l0, k, b, pt)`` (N, along +z)."""
    l0, k, b, pt = e
    z = y[0]
    z2 = z * z
    L = math.sqrt(fma(l0, l0, z2))
    lp = L + l0
    # One division for both 1/L and 1/(L + l0): r = 1 / (L (L + l0)).
    r = 1.0 / (L * lp)
    inv_l = r * lp
    s = z2 * (r * L)  # L - l0 = z^2 / (L + l0), without cancellation
    # fused multiply-adds (arith.fma): fewer instructions, one rounding each
    return (fma(fma(k, s, pt) * z, inv_l, b * z2 * inv_l * inv_l * y[1]),)


@njit(cache=True, inline="always", error_model="numpy")
def cable_potential(y, p, e):
    """Elastic energy of one merged cable at displacement ``y[0]`` (J):
    ``k s^2 / 2 + pt s`` with the stretch ``s = L - l0``."""
    l0, k, b, pt = e
    z2 = y[0] * y[0]
    s = z2 / (math.sqrt(l0 * l0 + z2) + l0)
    return 0.5 * k * s * s + pt * s


@njit(cache=True, inline="always", error_model="numpy")
def tmd_rhs(z1, v1, z2, v2, f, p, fe):
    """The state derivative given the platform's structure force ``f`` (N)."""
    if p[TMD] != 0.0:
        ft = fma(p[KA], z1 - z2, p[BA] * (v1 - v2))
        return (v1, (fe - f - ft) * p[INV_ME], v2, ft * p[INV_MA])
    return (v1, (fe - f) * p[INV_ME], 0.0, 0.0)


@njit(cache=True, inline="always", error_model="numpy")
def tmd_energy(y, p):
    """Kinetic energy of the platform and the TMD plus the TMD spring's energy (J)."""
    e = 0.5 * p[ME] * y[1] * y[1]
    if p[TMD] != 0.0:
        d = y[0] - y[2]
        e += 0.5 * p[MA] * y[3] * y[3] + 0.5 * p[KA] * d * d
    return e


@njit(cache=True, inline="always", error_model="numpy")
def rhs(t, y, p, fe, s):
    z1, v1, z2, v2 = y
    return tmd_rhs(z1, v1, z2, v2, fma(p[BR], v1, s[0]), p, fe)


@njit(cache=True, inline="always", error_model="numpy")
def energy(y, p, se):
    return tmd_energy(y, p) + se


@njit(cache=True, inline="always", error_model="numpy")
def band_energy(b, p, sb):
    # sb is the cable potential at z1 = b, which grows with |z1|; every other term
    # of the energy is >= 0.
    return sb


def merged_cables(cs) -> tuple[np.ndarray, ...]:
    """A :class:`~cdpr_tmd.model.cables.CableSet` with equal rest lengths merged:
    ``(l0, k, b, pt)`` arrays."""
    l0 = np.asarray(cs.rest_lengths, dtype=float)
    uniq, inv = np.unique(l0, return_inverse=True)
    k = np.zeros(uniq.size)
    b = np.zeros(uniq.size)
    pt = np.zeros(uniq.size)
    np.add.at(k, inv, cs.stiffness)
    np.add.at(b, inv, cs.damping)
    np.add.at(pt, inv, cs.pretension)
    return uniq, k, b, pt


def tmd_values(case) -> tuple[float, ...]:
    """The TMD's kernel parameters ``(tmd, m_a, k_a, b_a, 1 / m_a)`` of a case (flag 1 with
    a TMD; without one, m_a = 1 and k_a = b_a = 0, so its force is exactly zero)."""
    t = case.tmd
    if not t.enabled:
        return (0.0, 1.0, 0.0, 0.0, 1.0)
    return (1.0, float(t.mass), float(t.stiffness), float(t.damping), 1.0 / float(t.mass))


def param_values(case, k_lin: float) -> dict[str, float]:
    """The case's parameters by name (:data:`PARAMS`)."""
    on, m_a, k_a, b_a, inv_m_a = tmd_values(case)
    m_e = float(case.platform_mass)
    return {"m_e": m_e, "b_r": float(case.air_damping), "tmd": on, "m_a": m_a, "k_a": k_a,
            "b_a": b_a, "k_lin": float(k_lin), "inv_m_e": 1.0 / m_e, "inv_m_a": inv_m_a}  # fmt: skip


def pack_params(case, k_lin: float) -> tuple[float, ...]:
    """The parameter vector of a case, built from :data:`PARAMS` by name."""
    return vector(PARAMS, param_values(case, k_lin))


def check_restoring(case) -> None:
    """The paper's cable model needs a restoring force: a ConfigError naming
    ``robot.pretension`` if every cable has zero pretension and zero stiffness."""
    cs = case.cables()
    if np.all(cs.pretension == 0.0) and np.all(cs.stiffness == 0.0):
        raise ConfigError(
            "robot.pretension",
            "zero pretension with zero cable stiffness gives no restoring force; "
            "set robot.pretension > 0 or cable.stiffness > 0",
        )


def initial_state(case) -> tuple[float, ...]:
    """At rest, except an impulse J gives the platform the velocity J / m_e."""
    ex = case.excitation
    v0 = ex.impulse / case.platform_mass if ex.kind == "impulse" else 0.0
    return (0.0, v0, 0.0, 0.0)


_ROW_CACHE: dict = {}


def cable_row(case) -> tuple[np.ndarray, int, float]:
    """``(table row, merged cable count, k_lin)`` of a case, computed once per
    distinct robot, pose, cable laws and pretension (a TMD sweep has one)."""
    key = (case.robot, case.x, case.y, case.stiffness, case.damping, case.pretension)
    hit = _ROW_CACHE.get(key)
    if hit is None:
        cs = case.cables()
        l0, k, b, pt = merged_cables(cs)
        row = np.concatenate([l0, k, b, pt])
        row.setflags(write=False)
        hit = (row, int(l0.size), float(cs.linear_stiffness()))
        if len(_ROW_CACHE) >= 4096:
            _ROW_CACHE.clear()
        _ROW_CACHE[key] = hit
    return hit


def pack(case) -> Packed:
    """The case's initial state, parameter vector and table row (merged cables)."""
    row, nc, k_lin = cable_row(case)
    return Packed(initial_state(case), pack_params(case, k_lin), row)


def pad_table(rows: list[np.ndarray]) -> np.ndarray:
    """Rows ``[l0, k, b, pt]`` of different cable counts as one array (n, 4 c_max);
    padding cables are :data:`TABLE_PAD` (zero force and energy)."""
    return pad_field_major(rows, TABLE_PAD)


def _tmd_numpy(case, y, f_struct, fe):
    z1, v1, z2, v2 = y
    me = case.platform_mass
    if case.tmd.enabled:
        ft = case.tmd.stiffness * (z1 - z2) + case.tmd.damping * (v1 - v2)
        return np.array([v1, (fe - f_struct - ft) / me, v2, ft / case.tmd.mass])
    zero = np.zeros_like(v1)  # 0.0, or zeros of the samples' shape (broadcasting)
    return np.array([v1, (fe - f_struct) / me, zero, zero])


def structure_force_numpy(case):
    """The platform's structure force ``F(z, v, zb=0, vb=0)`` (N) in NumPy (the cables
    on the displacement ``z - zb`` and velocity ``v - vb`` relative to the frame), written
    as the paper writes it: eq. (7) with ``sin(atan(z / l0))``, eq. (10) and the air
    damping ``b_r v``, one term per cable (no merging).  ``z`` and ``v`` (and ``zb``,
    ``vb``) may be arrays of one shape (the force at each element: the sum over the
    cables is on a trailing axis)."""
    cs = case.cables()
    l0, kc, bc, pt = cs.rest_lengths, cs.stiffness, cs.damping, cs.pretension

    def f(z, v, zb=0.0, vb=0.0):
        # The cables pull on the platform relative to the frame (z_b, v_b: its motion);
        # the air damps the absolute velocity.
        zr = (np.asarray(z) - np.asarray(zb))[..., None]
        vr = (np.asarray(v) - np.asarray(vb))[..., None]
        L = np.sqrt(l0**2 + zr**2)
        spring = (kc * (L - l0) + pt) * np.sin(np.arctan(zr / l0))
        damper = bc * (zr**2 / (l0**2 + zr**2)) * vr
        return spring.sum(axis=-1) + damper.sum(axis=-1) + case.air_damping * v

    return f


def cable_energy_numpy(case):
    """The cables' elastic energy ``sum(k (L - l0)^2 / 2 + pt (L - l0))`` (J) at ``z``."""
    cs = case.cables()
    l0, kc, pt = cs.rest_lengths, cs.stiffness, cs.pretension

    def e(z):
        d = np.sqrt(l0**2 + z**2) - l0
        return float(np.sum(0.5 * kc * d**2 + pt * d))

    return e


def rhs_numpy(case):
    """An independent NumPy right-hand side (:func:`structure_force_numpy`)."""
    force = structure_force_numpy(case)

    def f(t, y, fe=0.0, zb=0.0, vb=0.0):
        return _tmd_numpy(case, y, force(y[0], y[1], zb, vb), fe)

    return f


def _tmd_energy_numpy(case, y):
    e = 0.5 * case.platform_mass * y[1] ** 2
    if case.tmd.enabled:
        e += 0.5 * case.tmd.mass * y[3] ** 2 + 0.5 * case.tmd.stiffness * (y[0] - y[2]) ** 2
    return e


def energy_numpy(case):
    """Total energy in NumPy: kinetic, TMD spring, ``k (L - l0)^2 / 2 + pt (L - l0)``."""
    cables = cable_energy_numpy(case)

    def e(y):
        return _tmd_energy_numpy(case, y) + cables(y[0])

    return e


def work_estimate(params: np.ndarray, table: np.ndarray) -> np.ndarray:
    """A relative estimate of each simulation's step count (:attr:`System.work_estimate`:
    the engine runs the largest first): the linearisation's natural frequency
    ``sqrt(k_lin / m_e)`` (rad/s; the steps per second of time) over its mean modal decay
    rate (1/s; the time to settle), a quarter of minus the trace of the 2-DOF state
    matrix (:meth:`cdpr_tmd.model.linear.LinearTMDSystem.state_matrix`),
    ``((b_r + b_a) / m_e + b_a / m_a) / 4``, and without a TMD the platform pair's
    ``b_r / (2 m_e)`` (the cables' damping vanishes at z = 0).  Undamped: inf.

    On ``benchmarks/bench_engine.py``'s 600 general poses (three seeds), the order it
    gives keeps 16 lanes 99.0-99.3 % busy, against 90.8-93.9 % in the given order and
    99.9 % in the order of the measured step counts (a schedule of the counts).

    Parameters
    ----------
    params : ndarray, shape (n, len(PARAMS))
        Packed parameter vectors (:data:`PARAMS` order, SI).
    table : ndarray, shape (n, 4 c)
        The cable rows (unused).

    Returns
    -------
    ndarray, shape (n,)
        Dimensionless, larger for more steps.
    """
    p = np.asarray(params, dtype=float)
    on = p[:, TMD] != 0.0
    decay = np.where(
        on,
        ((p[:, BR] + p[:, BA]) * p[:, INV_ME] + p[:, BA] * p[:, INV_MA]) / 4.0,
        p[:, BR] * p[:, INV_ME] / 2.0,
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        est = np.sqrt(p[:, KLIN] * p[:, INV_ME]) / decay
    return np.where(np.isnan(est), np.inf, est)


SYSTEM = System(
    kind="nonlinear",
    doc=__doc__.split("\n\n")[0],
    states=STATES,
    state_units=UNITS,
    params=PARAMS,
    watched=0,
    passive=True,
    rhs=rhs,
    energy=energy,
    band_energy=band_energy,
    table_fields=TABLE_FIELDS,
    table_pad=TABLE_PAD,
    entry_force=cable_force,
    work_estimate=work_estimate,
    entry_energy=cable_potential,
    # The centred pose's one merged cable term (the paper's stated sweep) has a variant
    # of its own: the fast path of the sweeps (benchmarks/bench_engine.py).
    table_sizes=(1, 4, 8, 16),
    pack=pack,
    pad_table=pad_table,
    rhs_numpy=rhs_numpy,
    energy_numpy=energy_numpy,
    module=__name__,
    check_case=check_restoring,
    base_states=("z1", "v1"),
)
