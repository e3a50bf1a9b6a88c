"""The platform moving in x, y and z (no rotation) on its cables, with an optional
linear TMD along z (issue 9 item 3; ``docs/platform_3dof.md``).

State ``(z1, v1, z2, v2, x1, vx1, y1, vy1)``: the platform's out-of-plane displacement
(m) and velocity (m/s), the TMD mass's displacement and velocity along z, and the
platform's in-plane displacement ``(x1, y1)`` and velocity ``(vx1, vy1)``, all from the
static equilibrium at the configured pose ``p0 = (pose.x, pose.y)`` (``q = (x1, y1,
z1)`` below; ``x``/``y`` without the index are the pose).  Cable ``i`` runs from the attachment point
``p0 + B_i + q`` to the frame anchor ``A_i``, along
``d_i = d0_i - q`` (``d0_i = A_i - p0 - B_i``, length ``l0_i``)::

    L_i = |d_i|,   dL_i/dt = -(d_i . q') / L_i,
    t_i = T_i + k_i (L_i - l0_i) + b_i dL_i/dt,      force on the platform t_i d_i / L_i,
    m_e q''  = sum_i t_i d_i / L_i - b_r q' + (0, 0, f(t) - k_a (z1 - z2) - b_a (v1 - v2))
    m_a z2'' = k_a (z1 - z2) + b_a (v1 - v2)

``T_i`` are the tensions of the in-plane static equilibrium at the pose
(:mod:`cdpr_tmd.model.tensions`: the closed-form distribution around
``robot.pretension``), so ``q = 0`` is a rest state; ``k_i``, ``b_i`` the cable laws
at ``l0_i``; ``b_r`` the air damping, on every direction.  With ``x1 = y1 = 0`` this is
the paper's eqs. (7), (10), (17)-(18): ``t_i d_i / L_i`` has the z-component
``-(T_i + k_i (L_i - l0_i)) z / L_i - b_i z^2 / L_i^2 z'``.

Energy: ``m_e |q'|^2 / 2 + m_a v2^2 / 2 + k_a (z1 - z2)^2 / 2 + sum_i (k_i s_i^2 / 2 +
T_i s_i)``, ``s_i = L_i - l0_i``; the cable forces are minus its gradient, the dampers
and the air only dissipate (passive).  Band bound (``docs/platform_3dof.md``): when
every cable has ``k_i >= T_i / l0_i``, the cable energy is at least
``k_lin |q|^2 / 2 - |A T|^2 / (2 k_lin)`` with ``k_lin = sum_i T_i / l0_i`` for every
``q`` (in-plane displacement included), so ``k_lin b^2 / 2`` (less the rounding margin)
bounds the energy of any state with ``|z1| >= b``; otherwise no bound is claimed and the
kernel runs to ``t_max``.

Table row (field-major, one entry per cable, no merging: the cables' directions
differ): ``[dx0 (c), dy0 (c), l0 (c), k (c), b (c), T (c)]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cdpr_tmd.model.systems.out_of_plane import param_values
from cdpr_tmd.model.systems.spec import Packed, Param, System, indices, pad_field_major, vector
from cdpr_tmd.model.tensions import equilibrium_tensions, pose_directions

#: ``band_offset`` of a case for which the band bound is not proven (no early stop).
NO_BOUND = 1e300

PARAMS = (
    Param("m_e", "kg", 1e-9, 1e9, "platform mass"),
    Param("b_r", "N s/m", 0.0, 1e12, "air damping on the platform (x, y and z)"),
    Param("tmd", "-", 0.0, 1.0, "1 with a TMD, 0 without"),
    Param("m_a", "kg", 1e-12, 1e9, "TMD mass (1 without a TMD, unused)"),
    Param("k_a", "N/m", 0.0, 1e12, "TMD stiffness"),
    Param("b_a", "N s/m", 0.0, 1e12, "TMD damping"),
    Param("k_half", "N/m", 0.0, 1e15, "k_lin / 2 = sum(T_i / l0_i) / 2, the band bound's factor"),
    Param("band_offset", "J", 0.0, NO_BOUND,
          "subtracted from the band bound: |A T|^2 / (2 k_lin), or 1e300 without a bound"),
    Param("inv_m_e", "1/kg", 1e-9, 1e9, "1 / m_e (derived)"),
    Param("inv_m_a", "1/kg", 1e-9, 1e12, "1 / m_a (derived; 1 without a TMD)"),
)  # fmt: skip
ME, BR, TMD, MA, KA, BA, KHALF, BOFF, INV_ME, INV_MA = indices(
    PARAMS,
    "m_e",
    "b_r",
    "tmd",
    "m_a",
    "k_a",
    "b_a",
    "k_half",
    "band_offset",
    "inv_m_e",
    "inv_m_a",
)
STATES = ("z1", "v1", "z2", "v2", "x1", "vx1", "y1", "vy1")
UNITS = ("m", "m/s", "m", "m/s", "m", "m/s", "m", "m/s")
Z1, V1, Z2, V2, X, VX, Y, VY = range(len(STATES))

TABLE_FIELDS = ("dx0", "dy0", "l0", "k", "b", "T")
#: A padding cable: 1 m along x, no stiffness, damping or tension (zero force, energy).
TABLE_PAD = (1.0, 0.0, 1.0, 0.0, 0.0, 0.0)


@njit(cache=True, inline="always", error_model="numpy")
def cable_force(y, p, e):
    """Force (N) of one cable ``e = (dx0, dy0, l0, k, b, T)`` on the platform:
    ``(F_x, F_y, F_z)``."""
    dx0, dy0, l0, k, b, T = e
    z = y[0]
    x = y[4]
    yy = y[6]
    dx = dx0 - x
    dy = dy0 - yy
    L = math.sqrt(dx * dx + dy * dy + z * z)
    inv_l = 1.0 / L
    # L - l0 = (L^2 - l0^2) / (L + l0), L^2 - l0^2 = x (x - 2 dx0) + y (y - 2 dy0) + z^2,
    # without cancellation at small displacements.
    s = (x * (x - 2.0 * dx0) + yy * (yy - 2.0 * dy0) + z * z) / (L + l0)
    ldot = (z * y[1] - dx * y[5] - dy * y[7]) * inv_l
    f = (T + k * s + b * ldot) * inv_l
    return (f * dx, f * dy, -f * z)


@njit(cache=True, inline="always", error_model="numpy")
def cable_potential(y, p, e):
    """Elastic energy of one cable (J): ``k s^2 / 2 + T s``, ``s = L - l0``."""
    dx0, dy0, l0, k, b, T = e
    z = y[0]
    x = y[4]
    yy = y[6]
    dx = dx0 - x
    dy = dy0 - yy
    L = math.sqrt(dx * dx + dy * dy + z * z)
    s = (x * (x - 2.0 * dx0) + yy * (yy - 2.0 * dy0) + z * z) / (L + l0)
    return 0.5 * k * s * s + T * s


@njit(cache=True, inline="always", error_model="numpy")
def rhs(t, y, p, fe, s):
    z1, v1, z2, v2, x, vx, yy, vy = y
    br = p[BR]
    fz = s[2] - br * v1 + fe
    ax = (s[0] - br * vx) * p[INV_ME]
    ay = (s[1] - br * vy) * p[INV_ME]
    if p[TMD] != 0.0:
        ft = p[KA] * (z1 - z2) + p[BA] * (v1 - v2)
        return (v1, (fz - ft) * p[INV_ME], v2, ft * p[INV_MA], vx, ax, vy, ay)
    return (v1, fz * p[INV_ME], 0.0, 0.0, vx, ax, vy, ay)


@njit(cache=True, inline="always", error_model="numpy")
def energy(y, p, se):
    e = 0.5 * p[ME] * (y[1] * y[1] + y[5] * y[5] + y[7] * y[7])
    if p[TMD] != 0.0:
        d = y[0] - y[2]
        e += 0.5 * p[MA] * y[3] * y[3] + 0.5 * p[KA] * d * d
    return e + se


@njit(cache=True, inline="always", error_model="numpy")
def band_energy(b, p, sb):
    # The cable energy is >= k_lin |q|^2 / 2 - |A T|^2 / (2 k_lin) over every q when
    # k_i >= T_i / l0_i (docs/platform_3dof.md); every other term is >= 0.
    return p[KHALF] * b * b - p[BOFF]


_ROW_CACHE: dict = {}


def band_bound_holds(l0: np.ndarray, k: np.ndarray, tensions: np.ndarray) -> bool:
    """Whether the band bound's premise ``k_i >= T_i / l0_i`` holds for every cable."""
    return bool(np.all(k * l0 >= tensions))


def _cable_row(case) -> tuple[np.ndarray, float, float]:
    """``(table row, k_half, band_offset)`` of a case, once per robot, pose, laws,
    pretension and minimum tension."""
    key = (case.robot, case.x, case.y, case.stiffness, case.damping, case.pretension,
           case.tension_min)  # fmt: skip
    hit = _ROW_CACHE.get(key)
    if hit is None:
        d0, l0 = pose_directions(case.robot, case.x, case.y)
        dist = equilibrium_tensions(case)
        T = dist.tensions
        k = np.asarray(case.stiffness(l0), dtype=float)
        b = np.asarray(case.damping(l0), dtype=float)
        row = np.concatenate([d0[:, 0], d0[:, 1], l0, k, b, T])
        row.setflags(write=False)
        k_lin = float(np.sum(T / l0))
        if band_bound_holds(l0, k, T) and k_lin > 0.0:
            r = float(np.linalg.norm(d0.T @ (T / l0)))
            off = r * r / (2.0 * k_lin)
        else:
            off = NO_BOUND
        hit = (row, 0.5 * k_lin, off)
        if len(_ROW_CACHE) >= 4096:
            _ROW_CACHE.clear()
        _ROW_CACHE[key] = hit
    return hit


def pack_params(case, k_half: float, band_offset: float) -> tuple[float, ...]:
    """The parameter vector of a case, built from :data:`PARAMS` by name (the platform's
    and the TMD's as the paper's model has them)."""
    values = param_values(case, 0.0)
    del values["k_lin"]
    return vector(PARAMS, {**values, "k_half": k_half, "band_offset": band_offset})


def check_equilibrium(case) -> None:
    """The model needs the in-plane equilibrium at the pose (a ConfigError naming
    ``tension.minimum`` and the pose where no distribution exists)."""
    equilibrium_tensions(case)


def initial_state(case) -> tuple[float, ...]:
    """At rest at the equilibrium, except an impulse J gives the platform the
    out-of-plane velocity J / m_e."""
    ex = case.excitation
    v0 = ex.impulse / case.platform_mass if ex.kind == "impulse" else 0.0
    return (0.0, v0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def pack(case) -> Packed:
    """The case's initial state, parameter vector and table row (one entry per cable)."""
    row, k_half, off = _cable_row(case)
    return Packed(initial_state(case), pack_params(case, k_half, off), row)


def pad_table(rows: list[np.ndarray]) -> np.ndarray:
    """Rows of different cable counts as one array (n, 6 c_max), padded with
    :data:`TABLE_PAD` cables."""
    return pad_field_major(rows, TABLE_PAD)


def _geometry_numpy(case):
    """Anchors and attachment points in 3-D (m), the equilibrium tensions (N), the
    cable laws at the rest lengths."""
    A = np.column_stack([np.array(case.robot.frame_anchors), np.zeros(case.robot.n_cables)])
    B = np.column_stack([np.array(case.robot.platform_anchors), np.zeros(case.robot.n_cables)])
    p0 = np.array([case.x, case.y, 0.0])
    l0 = np.linalg.norm(A - (p0 + B), axis=1)
    T = equilibrium_tensions(case).tensions
    return A, B, p0, l0, case.stiffness(l0), case.damping(l0), T


def rhs_numpy(case):
    """An independent NumPy right-hand side from the 3-D positions: cable vector
    ``A_i - (p0 + q + B_i)``, tension ``T + k (L - l0) + b dL/dt`` along it."""
    A, B, p0, l0, k, b, T = _geometry_numpy(case)
    me, br, tmd = case.platform_mass, case.air_damping, case.tmd

    def f(t, y, fe=0.0, zb=0.0, vb=0.0):
        z1, v1, z2, v2, x, vx, yy, vy = y
        q = np.array([x, yy, z1 - zb])  # relative to the frame, which moves by zb in z
        v = np.array([vx, vy, v1])
        d = A - (p0 + q + B)
        L = np.linalg.norm(d, axis=1)
        u = d / L[:, None]
        tension = T + k * (L - l0) + b * (-(u @ (v - np.array([0.0, 0.0, vb]))))
        force = (tension[:, None] * u).sum(axis=0) - br * v
        force[2] += fe
        ft = 0.0
        a2 = 0.0
        if tmd.enabled:
            ft = tmd.stiffness * (z1 - z2) + tmd.damping * (v1 - v2)
            a2 = ft / tmd.mass
            force[2] -= ft
        a = force / me
        return np.array([v1, a[2], v2 if tmd.enabled else 0.0, a2, vx, a[0], vy, a[1]])

    return f


def energy_numpy(case):
    """Total energy in NumPy: kinetic, TMD spring, ``k (L - l0)^2 / 2 + T (L - l0)``."""
    A, B, p0, l0, k, b, T = _geometry_numpy(case)
    me, tmd = case.platform_mass, case.tmd

    def e(y):
        z1, v1, z2, v2, x, vx, yy, vy = y
        L = np.linalg.norm(A - (p0 + np.array([x, yy, z1]) + B), axis=1)
        s = L - l0
        out = 0.5 * me * (v1**2 + vx**2 + vy**2) + float(np.sum(0.5 * k * s**2 + T * s))
        if tmd.enabled:
            out += 0.5 * tmd.mass * v2**2 + 0.5 * tmd.stiffness * (z1 - z2) ** 2
        return out

    return e


SYSTEM = System(
    kind="translational_3dof",
    doc=__doc__.split("\n\n")[0],
    states=STATES,
    state_units=UNITS,
    params=PARAMS,
    watched=Z1,
    passive=True,
    rhs=rhs,
    energy=energy,
    band_energy=band_energy,
    table_fields=TABLE_FIELDS,
    table_pad=TABLE_PAD,
    n_sums=3,
    entry_force=cable_force,
    entry_energy=cable_potential,
    pack=pack,
    pad_table=pad_table,
    rhs_numpy=rhs_numpy,
    energy_numpy=energy_numpy,
    module=__name__,
    case_fields=("tension_min",),
    check_case=check_equilibrium,
    base_states=("z1", "v1"),
)
