"""The platform as a rigid body on its cables (6 DOF), with up to three linear TMDs
acting anywhere on it (issue 21; ``docs/rigid_body.md``).

State ``(z1, v1, z2, v2, x1, vx1, y1, vy1, qx, qy, qz, wx, wy, wz, z3, v3, z4, v4)``:
the platform centre's out-of-plane displacement (m) and velocity (m/s), the first TMD
mass's displacement and velocity along z, the centre's in-plane displacement and
velocity, the vector part of the attitude quaternion ``q = (qw, qx, qy, qz)`` (-), the
angular velocity in the platform's frame ``omega = (wx, wy, wz)`` (rad/s), and the
second and third TMDs (empty slots stay at rest).  Everything is measured from the
static equilibrium at the pose ``p0 = (pose.x, pose.y)``, where ``q = (1, 0, 0, 0)``.

Attitude: a unit quaternion whose scalar part is ``qw = sqrt(1 - qx^2 - qy^2 - qz^2)``
(the branch ``qw >= 0``: rotations below 180 degrees, far beyond the 0.3 rad tilts of
the built-in robot).  Why: the rotation matrix and the kinematics
``q' = q (x) (0, omega) / 2`` are polynomials in ``q`` plus one square root, so the
inlined kernel functions vectorise (a rotation vector needs ``sin``/``cos``, library
calls that stop LLVM's vectoriser); the quaternion is unit by construction (no
renormalisation, no drift of ``|q|``), the state has exactly six positions and six
velocities, and the zero state is the equilibrium (the band bound's reference state),
with no singularity at the equilibrium (Euler angles have one at 90 degrees, far away
but a branch in every rotation).

Cable ``i`` runs from the attachment point ``P_i = p0 + q_c + R b_i`` (``q_c = (x1, y1,
z1)``, ``b_i`` the platform anchor in the platform frame) to the frame anchor ``A_i``;
``d_i = A_i - P_i = d0_i - u_i``, ``u_i = q_c + (R - I) b_i`` (``R - I`` is written from
the quaternion directly, so it does not cancel for small rotations)::

    L_i = |d_i|,   dL_i/dt = -d_i . (v_c + R (omega x b_i)) / L_i,
    t_i = T_i + k_i (L_i - l0_i) + b_i dL_i/dt,      force on the platform t_i d_i / L_i,
    m_e v_c'   = sum_i t_i d_i / L_i - b_r v_c + e_z (f(t) - sum_j F_j)
    I omega'   = sum_i b_i x (R^T t_i d_i / L_i) - omega x (I omega) - c_r omega
                 - sum_j r_j x (R^T e_z F_j)
    m_j z_j''  = F_j,   F_j = k_j (zP_j - z_j) + b_j (vP_j - v_j)

``T_i`` are the equilibrium tensions of :mod:`cdpr_tmd.model.tensions` (as the 3-DOF
model; the case checks that they also balance the moment about z), ``k_i``, ``b_i``
the cable laws at ``l0_i``, ``I = diag(I_x, I_y, I_z)`` (``robot.inertia``), ``b_r``
the air damping on the translation and ``c_r`` on the rotation.  TMD ``j`` sits at
``r_j = (tmd.position, 0)`` on the platform and acts along z, the platform's normal at
rest: ``zP_j = z1 + (R r_j)_z`` and ``vP_j`` its rate.  (Along the tilted normal the
force would differ by ``1 - cos(tilt)``, 4.5 % at 0.3 rad, and would need the TMD's
in-plane inertia; along z the model is exactly conservative.)  Gravity is neglected,
as in the paper.

Energy: ``m_e |v_c|^2 / 2 + omega . I omega / 2 + sum_j (m_j v_j^2 + k_j (zP_j -
z_j)^2) / 2 + sum_i (k_i s_i^2 / 2 + T_i s_i)``, ``s_i = L_i - l0_i``; the forces are
minus its gradient, the dampers only dissipate (passive).  Band bound: half the
condensed heave stiffness (the out-of-plane stiffness left after the other five
coordinates relax, :func:`~cdpr_tmd.model.rigid_platform.stiffness_matrix`) times
``0.99 b^2 / 2``; not proven (the 3-DOF model's proof does not carry over to the
rotation) but checked per pose against the numerical minimum of the potential
(:func:`~cdpr_tmd.model.rigid_platform.band_bound_holds`; where the check
fails, no bound is claimed and the kernel runs to ``t_max``; ``docs/rigid_body.md``).

Table row (field-major, one entry per cable): ``[bx, by, dx0, dy0, l0, k, b, T]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cdpr_tmd.model.rigid_platform import NO_BOUND, cable_row, check_rigid_case, pose_data
from cdpr_tmd.model.systems.spec import Packed, Param, System, indices, pad_field_major, vector

#: The ``model.kind`` of this model.
KIND = "rigid_body"
#: TMD slots: the most TMDs it carries, each at its ``tmd.position``.
MAX_TMDS = 3

_PLATFORM = (
    Param("m_e", "kg", 1e-9, 1e9, "platform mass"),
    Param("b_r", "N s/m", 0.0, 1e12, "air damping on the platform's translation"),
    Param("c_r", "N m s/rad", 0.0, 1e12, "air damping on the platform's rotation"),
    Param("i_x", "kg m^2", 1e-15, 1e9, "moment of inertia about the platform's x axis"),
    Param("i_y", "kg m^2", 1e-15, 1e9, "moment of inertia about the platform's y axis"),
    Param("i_z", "kg m^2", 1e-15, 1e9, "moment of inertia about the platform's z axis"),
    Param("inv_m_e", "1/kg", 1e-9, 1e9, "1 / m_e (derived)"),
    Param("inv_i_x", "1/(kg m^2)", 1e-9, 1e15, "1 / i_x (derived)"),
    Param("inv_i_y", "1/(kg m^2)", 1e-9, 1e15, "1 / i_y (derived)"),
    Param("inv_i_z", "1/(kg m^2)", 1e-9, 1e15, "1 / i_z (derived)"),
    Param("k_band", "N/m", 0.0, 1e15, "the band bound's factor: BAND_SAFETY k_heave / 2"),
    Param("band_offset", "J", 0.0, NO_BOUND, "0, or 1e300 without a band bound"),
)
ME, BR, CR, IX, IY, IZ, INV_ME, INV_IX, INV_IY, INV_IZ, KBAND, BOFF = indices(
    _PLATFORM,
    "m_e",
    "b_r",
    "c_r",
    "i_x",
    "i_y",
    "i_z",
    "inv_m_e",
    "inv_i_x",
    "inv_i_y",
    "inv_i_z",
    "k_band",
    "band_offset",
)


def _slot(j: int) -> tuple[Param, ...]:
    return (
        Param(f"m_a{j}", "kg", 1e-12, 1e9, f"TMD {j} mass (1 in an empty slot)"),
        Param(f"k_a{j}", "N/m", 0.0, 1e12, f"TMD {j} stiffness"),
        Param(f"b_a{j}", "N s/m", 0.0, 1e12, f"TMD {j} damping"),
        Param(f"inv_m_a{j}", "1/kg", 1e-9, 1e12, f"1 / m_a{j} (derived)"),
        Param(f"r_x{j}", "m", -1e3, 1e3, f"TMD {j} position x on the platform"),
        Param(f"r_y{j}", "m", -1e3, 1e3, f"TMD {j} position y on the platform"),
    )


#: Offsets inside one TMD slot (its parameters' order): mass, stiffness, damping,
#: 1 / mass, position x, y.
M, K, B, INV_M, RX, RY = indices(_slot(1), "m_a1", "k_a1", "b_a1", "inv_m_a1", "r_x1", "r_y1")
TMD_BASE = len(_PLATFORM)
TMD_STRIDE = len(_slot(1))
PARAMS = _PLATFORM + tuple(p for j in range(1, MAX_TMDS + 1) for p in _slot(j))
STATES = ("z1", "v1", "z2", "v2", "x1", "vx1", "y1", "vy1", "qx", "qy", "qz", "wx", "wy",
          "wz", "z3", "v3", "z4", "v4")  # fmt: skip
UNITS = ("m", "m/s", "m", "m/s", "m", "m/s", "m", "m/s", "", "", "", "rad/s", "rad/s",
         "rad/s", "m", "m/s", "m", "m/s")  # fmt: skip
Z1, V1, Z2, V2, X, VX, Y, VY, QX, QY, QZ, WX, WY, WZ, Z3, V3, Z4, V4 = range(len(STATES))
#: The (z, v) state indices of the TMD slots.
TMD_STATES = ((Z2, V2), (Z3, V3), (Z4, V4))

TABLE_FIELDS = ("bx", "by", "dx0", "dy0", "l0", "k", "b", "T")
#: A padding cable: attached at the centre, 1 m along x, no stiffness, damping or tension.
TABLE_PAD = (0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0)


@njit(cache=True, inline="always", error_model="numpy")
def rotation_minus_identity(qx, qy, qz):
    """``R - I`` (row-major, 9 floats) of the unit quaternion ``(qw, qx, qy, qz)`` with
    ``qw = sqrt(1 - qx^2 - qy^2 - qz^2)``."""
    qw = math.sqrt(1.0 - (qx * qx + qy * qy + qz * qz))
    return (
        -2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qz * qw), 2.0 * (qx * qz + qy * qw),
        2.0 * (qx * qy + qz * qw), -2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz - qx * qw),
        2.0 * (qx * qz - qy * qw), 2.0 * (qy * qz + qx * qw), -2.0 * (qx * qx + qy * qy),
    )  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy")
def entry_context(y, p):
    """What every cable and the TMD slots share at state ``y``: ``R - I``
    (:func:`rotation_minus_identity`, 9 floats), computed once per evaluation."""
    return rotation_minus_identity(y[QX], y[QY], y[QZ])


@njit(cache=True, inline="always", error_model="numpy")
def _cable_geometry(y, e):
    """``(R - I, dx, dy, dz, L, s)`` of one cable at state ``y``."""
    return _cable_geometry_m(y, e, rotation_minus_identity(y[QX], y[QY], y[QZ]))


@njit(cache=True, inline="always", error_model="numpy")
def _cable_geometry_m(y, e, m):
    """:func:`_cable_geometry` given ``m = R - I`` (:func:`entry_context`)."""
    bx, by, dx0, dy0, l0 = e[0], e[1], e[2], e[3], e[4]
    ux = y[X] + m[0] * bx + m[1] * by
    uy = y[Y] + m[3] * bx + m[4] * by
    uz = y[Z1] + m[6] * bx + m[7] * by
    dx = dx0 - ux
    dy = dy0 - uy
    dz = -uz
    L = math.sqrt(dx * dx + dy * dy + dz * dz)
    # L - l0 = (L^2 - l0^2) / (L + l0), L^2 - l0^2 = |u|^2 - 2 d0 . u: no cancellation.
    s = (ux * ux + uy * uy + uz * uz - 2.0 * (dx0 * ux + dy0 * uy)) / (L + l0)
    return m, dx, dy, dz, L, s


@njit(cache=True, inline="always", error_model="numpy")
def cable_force(y, p, e, x):
    """Force (N, frame axes) and moment about the centre (N m, platform axes) of one
    cable ``e = (bx, by, dx0, dy0, l0, k, b, T)`` on the platform; ``x`` is
    :func:`entry_context` at ``y``."""
    bx, by = e[0], e[1]
    k, b, T = e[5], e[6], e[7]
    m, dx, dy, dz, L, s = _cable_geometry_m(y, e, x)
    wx, wy, wz = y[WX], y[WY], y[WZ]
    # Velocity of the attachment point: v_c + R (omega x b), R = I + m.
    cx = -wz * by
    cy = wz * bx
    cz = wx * by - wy * bx
    pvx = y[VX] + cx + m[0] * cx + m[1] * cy + m[2] * cz
    pvy = y[VY] + cy + m[3] * cx + m[4] * cy + m[5] * cz
    pvz = y[V1] + cz + m[6] * cx + m[7] * cy + m[8] * cz
    inv_l = 1.0 / L
    ldot = -(dx * pvx + dy * pvy + dz * pvz) * inv_l
    f = (T + k * s + b * ldot) * inv_l
    fx = f * dx
    fy = f * dy
    fz = f * dz
    # R^T F in the platform frame, then b x (R^T F).
    gx = fx + m[0] * fx + m[3] * fy + m[6] * fz
    gy = fy + m[1] * fx + m[4] * fy + m[7] * fz
    gz = fz + m[2] * fx + m[5] * fy + m[8] * fz
    return (fx, fy, fz, by * gz, -bx * gz, bx * gy - by * gx)


@njit(cache=True, inline="always", error_model="numpy")
def cable_potential(y, p, e):
    """Elastic energy of one cable (J): ``k s^2 / 2 + T s``, ``s = L - l0``."""
    k, T = e[5], e[7]
    s = _cable_geometry(y, e)[5]
    return 0.5 * k * s * s + T * s


@njit(cache=True, inline="always", error_model="numpy")
def _tmd_point(y, p, q):
    """``(zP, vP, R31, R32, R33)``: height and vertical velocity of TMD slot ``q``'s
    point on the platform (parameter offset ``q``), and the third row of ``R``."""
    qx, qy, qz = y[QX], y[QY], y[QZ]
    qw = math.sqrt(1.0 - (qx * qx + qy * qy + qz * qz))
    r31 = 2.0 * (qx * qz - qy * qw)
    r32 = 2.0 * (qy * qz + qx * qw)
    r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
    return _tmd_point_r(y, p, q, r31, r32, r33)


@njit(cache=True, inline="always", error_model="numpy")
def _tmd_point_r(y, p, q, r31, r32, r33):
    """:func:`_tmd_point` given the third row of ``R``."""
    rx, ry = p[q + RX], p[q + RY]
    wx, wy, wz = y[WX], y[WY], y[WZ]
    zp = y[Z1] + r31 * rx + r32 * ry
    vp = y[V1] + r31 * (-wz * ry) + r32 * (wz * rx) + r33 * (wx * ry - wy * rx)
    return zp, vp, r31, r32, r33


@njit(cache=True, inline="always", error_model="numpy")
def _tmd_slot(y, p, q, iz, m):
    """TMD slot at parameter offset ``q``, states ``iz``, ``iz + 1``: its force ``F``
    (N, on the TMD mass) and the moment (N m, platform axes) of ``-F e_z`` on the
    platform; ``m = R - I`` (:func:`entry_context`): ``R33 = 1 + m[8]``, the same
    bits as ``1 - 2 (qx^2 + qy^2)``."""
    zp, vp, r31, r32, r33 = _tmd_point_r(y, p, q, m[6], m[7], 1.0 + m[8])
    f = p[q + K] * (zp - y[iz]) + p[q + B] * (vp - y[iz + 1])
    rx, ry = p[q + RX], p[q + RY]
    gx = -f * r31
    gy = -f * r32
    gz = -f * r33
    return f, ry * gz, -rx * gz, rx * gy - ry * gx


@njit(cache=True, inline="always", error_model="numpy")
def rhs(t, y, p, fe, s, x):
    q1 = TMD_BASE
    q2 = TMD_BASE + TMD_STRIDE
    q3 = TMD_BASE + 2 * TMD_STRIDE
    f1, ax1, ay1, az1 = _tmd_slot(y, p, q1, Z2, x)
    f2, ax2, ay2, az2 = _tmd_slot(y, p, q2, Z3, x)
    f3, ax3, ay3, az3 = _tmd_slot(y, p, q3, Z4, x)
    br, cr = p[BR], p[CR]
    ime = p[INV_ME]
    fz = s[2] - br * y[V1] + fe - (f1 + f2 + f3)
    wx, wy, wz = y[WX], y[WY], y[WZ]
    ix, iy, iz = p[IX], p[IY], p[IZ]
    mx = s[3] + ax1 + ax2 + ax3 - cr * wx - (iz - iy) * wy * wz
    my = s[4] + ay1 + ay2 + ay3 - cr * wy - (ix - iz) * wz * wx
    mz = s[5] + az1 + az2 + az3 - cr * wz - (iy - ix) * wx * wy
    qx, qy, qz = y[QX], y[QY], y[QZ]
    qw = math.sqrt(1.0 - (qx * qx + qy * qy + qz * qz))
    return (
        y[V1], fz * ime,
        y[V2], f1 * p[q1 + INV_M],
        y[VX], (s[0] - br * y[VX]) * ime,
        y[VY], (s[1] - br * y[VY]) * ime,
        0.5 * (qw * wx + qy * wz - qz * wy),
        0.5 * (qw * wy + qz * wx - qx * wz),
        0.5 * (qw * wz + qx * wy - qy * wx),
        mx * p[INV_IX], my * p[INV_IY], mz * p[INV_IZ],
        y[V3], f2 * p[q2 + INV_M],
        y[V4], f3 * p[q3 + INV_M],
    )  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy")
def _tmd_energy(y, p, q, iz):
    zp = _tmd_point(y, p, q)[0]
    d = zp - y[iz]
    v = y[iz + 1]
    return 0.5 * p[q + M] * v * v + 0.5 * p[q + K] * d * d


@njit(cache=True, inline="always", error_model="numpy")
def energy(y, p, se):
    e = 0.5 * p[ME] * (y[V1] * y[V1] + y[VX] * y[VX] + y[VY] * y[VY])
    e += 0.5 * (p[IX] * y[WX] * y[WX] + p[IY] * y[WY] * y[WY] + p[IZ] * y[WZ] * y[WZ])
    e += _tmd_energy(y, p, TMD_BASE, Z2)
    e += _tmd_energy(y, p, TMD_BASE + TMD_STRIDE, Z3)
    e += _tmd_energy(y, p, TMD_BASE + 2 * TMD_STRIDE, Z4)
    return e + se


@njit(cache=True, inline="always", error_model="numpy")
def band_energy(b, p, sb):
    # BAND_SAFETY times the condensed heave stiffness's energy (docs/rigid_body.md).
    return p[KBAND] * b * b - p[BOFF]


# -- the case's numbers ---------------------------------------------------------------


def tmd_slots(case) -> list[tuple[float, ...]]:
    """``(m, k, b, 1 / m, r_x, r_y)`` of each of the :data:`MAX_TMDS` slots (an empty
    slot: m = 1, k = b = 0 at the centre, exactly no force)."""
    full = [
        (float(t.mass), float(t.stiffness), float(t.damping), *map(float, t.position))
        for t in case.tmds
    ]
    full += [(1.0, 0.0, 0.0, 0.0, 0.0)] * (MAX_TMDS - len(full))
    return [(m, k, b, 1.0 / m, rx, ry) for m, k, b, rx, ry in full]


def pack(case) -> Packed:
    """The case's initial state (at rest at the equilibrium; an impulse J gives the
    centre the out-of-plane velocity J / m_e), parameters and table row."""
    row, k_band, off = cable_row(case)
    m_e = float(case.platform_mass)
    ix, iy, iz = (float(v) for v in case.platform_inertia)
    values = {"m_e": m_e, "b_r": case.air_damping, "c_r": case.rotational_damping,
              "i_x": ix, "i_y": iy, "i_z": iz, "inv_m_e": 1.0 / m_e, "inv_i_x": 1.0 / ix,
              "inv_i_y": 1.0 / iy, "inv_i_z": 1.0 / iz, "k_band": k_band, "band_offset": off}  # fmt: skip
    for j, slot in enumerate(tmd_slots(case), start=1):
        values.update(zip((p.name for p in _slot(j)), slot, strict=True))
    params = vector(PARAMS, values)
    ex = case.excitation
    v0 = ex.impulse / m_e if ex.kind == "impulse" else 0.0
    y0 = [0.0] * len(STATES)
    y0[V1] = v0
    return Packed(tuple(y0), params, row)


def tmd_strokes(case, y: np.ndarray) -> np.ndarray:
    """Each TMD's stroke ``z_j - zP_j`` (m, shape (n, len(case.tmds))): its mass's
    displacement relative to its point on the tilted platform, ``zP_j = z1 + (R r_j)_z``,
    from the samples ``y`` (n, 18)."""
    y = np.asarray(y, dtype=float)
    qx, qy, qz = y[:, QX], y[:, QY], y[:, QZ]
    qw = np.sqrt(1.0 - (qx * qx + qy * qy + qz * qz))
    r31 = 2.0 * (qx * qz - qy * qw)
    r32 = 2.0 * (qy * qz + qx * qw)
    cols = []
    for j, t in enumerate(case.tmds):
        rx, ry = t.position
        cols.append(y[:, TMD_STATES[j][0]] - (y[:, Z1] + r31 * rx + r32 * ry))
    return np.stack(cols, axis=1) if cols else np.zeros((len(y), 0))


def pad_table(rows: list[np.ndarray]) -> np.ndarray:
    """Rows of different cable counts as one array (n, 8 c_max), padded with
    :data:`TABLE_PAD` cables."""
    return pad_field_major(rows, TABLE_PAD)


# -- independent NumPy versions ---------------------------------------------------------


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.cross(a, b)`` of 3-vectors (shape (3,) or (n, 3)), the same products and
    differences in the same order (bit-identical), without its axis handling: the
    reference right-hand side takes about ten per evaluation, and SciPy's integrator
    many evaluations (``np.cross`` was half of a rigid-body comparison's time)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    parts = (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)
    return np.array(parts) if np.ndim(a0) == 0 and np.ndim(b0) == 0 else np.stack(parts, -1)


def _numpy_parts(case):
    from scipy.spatial.transform import Rotation

    bp, d0, l0, k, bl, T = pose_data(case)
    n = len(l0)
    A = np.column_stack([d0 + bp, np.zeros(n)])  # frame anchors relative to p0
    Bp = np.column_stack([bp, np.zeros(n)])
    inertia = np.asarray(case.platform_inertia, dtype=float)

    def rotation(y):
        v = np.array([y[QX], y[QY], y[QZ]])
        qw = np.sqrt(1.0 - v @ v)
        return Rotation.from_quat([*v, qw]).as_matrix(), qw, v  # SciPy: scalar last

    return A, Bp, l0, k, bl, T, inertia, rotation


def rhs_numpy(case):
    """An independent NumPy right-hand side from 3-D positions: attachment points
    ``q_c + R b_i`` (``R`` from SciPy's quaternion), their velocities ``v_c + omega_f x
    R b_i`` (``omega_f = R omega``), moments ``R b_i x F_i`` taken back to the platform
    frame, Euler's equations and ``q' = q (x) (0, omega) / 2``."""
    A, Bp, l0, k, bl, T, inertia, rotation = _numpy_parts(case)
    me, br, cr = case.platform_mass, case.air_damping, case.rotational_damping
    tmds = case.tmds

    def f(t, y, fe=0.0, zb=0.0, vb=0.0):
        y = np.asarray(y, dtype=float)
        R, qw, qv = rotation(y)
        qc = np.array([y[X], y[Y], y[Z1]])
        vc = np.array([y[VX], y[VY], y[V1]])
        w = np.array([y[WX], y[WY], y[WZ]])
        wf = R @ w
        rb = Bp @ R.T  # (n, 3) R b_i
        frame = np.array([0.0, 0.0, zb])  # the frame anchors move by zb in z
        d = A + frame - (qc + rb)
        L = np.linalg.norm(d, axis=1)
        u = d / L[:, None]
        vp = vc - np.array([0.0, 0.0, vb]) + _cross(wf, rb)
        tension = T + k * (L - l0) + bl * (-np.sum(u * vp, axis=1))
        F = tension[:, None] * u
        force = F.sum(axis=0) - br * vc
        force[2] += fe
        moment = _cross(rb, F).sum(axis=0)  # frame axes
        out = np.zeros_like(y)
        for j, tm in enumerate(tmds):
            iz, iv = TMD_STATES[j]
            r = R @ np.array([tm.position[0], tm.position[1], 0.0])
            zp = qc[2] + r[2]
            vpz = vc[2] + _cross(wf, r)[2]
            fj = tm.stiffness * (zp - y[iz]) + tm.damping * (vpz - y[iv])
            force[2] -= fj
            moment += _cross(r, np.array([0.0, 0.0, -fj]))
            out[iz], out[iv] = y[iv], fj / tm.mass
        mb = R.T @ moment - cr * w - _cross(w, inertia * w)
        dq = 0.5 * (qw * w + _cross(qv, w))
        a = force / me
        out[Z1], out[V1] = y[V1], a[2]
        out[X], out[VX], out[Y], out[VY] = y[VX], a[0], y[VY], a[1]
        out[QX], out[QY], out[QZ] = dq
        out[WX], out[WY], out[WZ] = mb / inertia
        return out

    return f


def energy_numpy(case):
    """Total energy in NumPy (J): kinetic (translation, rotation, TMDs), TMD springs,
    cables ``k (L - l0)^2 / 2 + T (L - l0)``."""
    A, Bp, l0, k, bl, T, inertia, rotation = _numpy_parts(case)
    me, tmds = case.platform_mass, case.tmds

    def e(y):
        R = rotation(y)[0]
        qc = np.array([y[X], y[Y], y[Z1]])
        s = np.linalg.norm(A - (qc + Bp @ R.T), axis=1) - l0
        w = np.array([y[WX], y[WY], y[WZ]])
        out = 0.5 * me * (y[V1] ** 2 + y[VX] ** 2 + y[VY] ** 2) + 0.5 * float(w @ (inertia * w))
        out += float(np.sum(0.5 * k * s**2 + T * s))
        for j, tm in enumerate(tmds):
            iz, iv = TMD_STATES[j]
            zp = qc[2] + (R @ np.array([tm.position[0], tm.position[1], 0.0]))[2]
            out += 0.5 * tm.mass * y[iv] ** 2 + 0.5 * tm.stiffness * (zp - y[iz]) ** 2
        return out

    return e


SYSTEM = System(
    kind=KIND,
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
    n_sums=6,
    entry_force=cable_force,
    entry_energy=cable_potential,
    entry_context=entry_context,
    pack=pack,
    pad_table=pad_table,
    rhs_numpy=rhs_numpy,
    energy_numpy=energy_numpy,
    module=__name__,
    max_tmds=MAX_TMDS,
    tmd_positions=True,
    tmd_states=tuple(STATES[iz] for iz, _ in TMD_STATES),
    case_fields=("tension_min", "inertia", "rotational_damping"),
    check_case=check_rigid_case,
    tmd_strokes=tmd_strokes,
    n_modes=3,
    base_states=("z1", "v1"),
)
