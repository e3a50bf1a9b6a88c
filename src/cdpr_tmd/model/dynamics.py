"""Out-of-plane equations of motion (eqs. 12-18), compiled with numba.

State vector ``y = [z1, v1, z2, v2]``: platform displacement (m) and velocity (m/s),
TMD mass displacement (m) and velocity (m/s).  Without a TMD, ``z2`` and ``v2``
stay zero and the model is eq. (12).

Two models share the state and the parameter layout:

``MODEL_NONLINEAR`` (eqs. 7, 10, 13, 14, 17, 18)
    ``m_e z1'' = f(t) - F_rz(z1) - F_bz(z1, z1') - b_r z1' - k_a (z1 - z2) - b_a (z1' - z2')``
    ``m_a z2'' = k_a (z1 - z2) + b_a (z1' - z2')``
``MODEL_LINEAR`` (eqs. 15-16)
    the same with ``F_rz + F_bz`` replaced by its linearisation at z1 = 0,
    ``k_e z1`` with ``k_e = sum(pt_i / l0_i)`` (the linearised cable damping is zero).

Parameters travel as a float vector ``p`` (layout ``P_*`` below) and four per-cable
arrays, so that batches are plain arrays that numba kernels (and Dask workers) take.
Inside a kernel they are unpacked once into a *model tuple* (:func:`model_tuple`)
and the state is a 4-tuple of floats, so that a whole Dormand-Prince step stays in
registers (about 5x faster than arrays).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cdpr_tmd.model.cables import potential_energy

MODEL_NONLINEAR = 0
MODEL_LINEAR = 1

FORCE_NONE = 0  # impulse: initial velocity only
FORCE_HALF_SINE = 1
FORCE_RECTANGULAR = 2

# Layout of the parameter vector p.
P_ME = 0  # platform mass m_e, kg
P_BR = 1  # air damping b_r, N s/m
P_MA = 2  # TMD mass m_a, kg
P_KA = 3  # TMD stiffness k_a, N/m
P_BA = 4  # TMD damping b_a, N s/m
P_TMD = 5  # 1.0 if the TMD is present
P_MODEL = 6  # MODEL_NONLINEAR or MODEL_LINEAR
P_KLIN = 7  # linearised structure stiffness k_e = sum(pt / l0), N/m
P_FKIND = 8  # FORCE_*
P_FAMP = 9  # pulse peak force, N
P_FDUR = 10  # pulse duration, s
N_PARAMS = 11

N_STATE = 4


@njit(cache=True, inline="always")
def model_tuple(p, l0, k, b, pt):
    """Unpack a parameter vector and the cable arrays into the tuple :func:`rhs` takes."""
    return (
        p[P_ME], p[P_BR], p[P_MA], p[P_KA], p[P_BA], p[P_TMD] != 0.0,
        int(p[P_MODEL]), p[P_KLIN], int(p[P_FKIND]), p[P_FAMP], p[P_FDUR],
        l0, k, b, pt,
    )  # fmt: skip


# Indices into the model tuple.
M_ME, M_BR, M_MA, M_KA, M_BA, M_TMD, M_MODEL, M_KLIN, M_FKIND, M_FAMP, M_FDUR = range(11)
M_L0, M_K, M_B, M_PT = 11, 12, 13, 14


@njit(cache=True, inline="always")
def external_force(t, m, pulse_on):
    """Applied force f(t) on the platform (N); zero once ``pulse_on`` is False."""
    if not pulse_on:
        return 0.0
    kind = m[M_FKIND]
    if kind == FORCE_HALF_SINE:
        return m[M_FAMP] * np.sin(np.pi * t / m[M_FDUR])
    if kind == FORCE_RECTANGULAR:
        return m[M_FAMP]
    return 0.0


@njit(cache=True, inline="always")
def cable_force(z, v, l0, k, b, pt):
    """Sum over cables of eqs. (7) and (10), fused so that each cable costs one square
    root and two divisions (same values as :func:`~cdpr_tmd.cables.spring_force_z`
    plus :func:`~cdpr_tmd.cables.damper_force_z`, to rounding).  Strict IEEE arithmetic:
    ``engine_lanes`` repeats these operations and matches them bit for bit."""
    z2 = z * z
    f = 0.0
    for i in range(l0.shape[0]):
        L = np.sqrt(l0[i] * l0[i] + z2)
        inv_l = 1.0 / L
        s = z2 / (L + l0[i])
        f += (k[i] * s + pt[i]) * z * inv_l + b[i] * z2 * inv_l * inv_l * v
    return f


@njit(cache=True, inline="always")
def structure_force(z, v, m):
    """Restoring plus dissipative force of the cables on the platform, F_rz + F_bz (N)."""
    if m[M_MODEL] == MODEL_LINEAR:
        return m[M_KLIN] * z
    return cable_force(z, v, m[M_L0], m[M_K], m[M_B], m[M_PT])


@njit(cache=True, inline="always")
def rhs(t, y, m, pulse_on):
    """d/dt of the state ``y = (z1, v1, z2, v2)`` at time ``t`` (s), as a 4-tuple."""
    z1, v1, z2, v2 = y
    f = structure_force(z1, v1, m) + m[M_BR] * v1
    fe = external_force(t, m, pulse_on)
    if m[M_TMD]:
        ft = m[M_KA] * (z1 - z2) + m[M_BA] * (v1 - v2)
        return (v1, (fe - f - ft) / m[M_ME], v2, ft / m[M_MA])
    return (v1, (fe - f) / m[M_ME], 0.0, 0.0)


@njit(cache=True, inline="always")
def structure_potential(z, m):
    """Elastic energy (J) of the cables at platform displacement z (m)."""
    if m[M_MODEL] == MODEL_LINEAR:
        return 0.5 * m[M_KLIN] * z * z
    l0, k, pt = m[M_L0], m[M_K], m[M_PT]
    e = 0.0
    for i in range(l0.shape[0]):
        e += potential_energy(z, l0[i], k[i], pt[i])
    return e


@njit(cache=True, inline="always")
def total_energy(y, m):
    """Total mechanical energy (J): kinetic energies, cable and TMD spring energies."""
    e = 0.5 * m[M_ME] * y[1] * y[1] + structure_potential(y[0], m)
    if m[M_TMD]:
        d = y[0] - y[2]
        e += 0.5 * m[M_MA] * y[3] * y[3] + 0.5 * m[M_KA] * d * d
    return e
