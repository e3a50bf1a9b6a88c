"""Cable model: a massless spring and damper in parallel with pretension (Section II-B).

For a cable of rest length ``l0`` (its length in the static pose), stiffness ``k``,
damping ``b`` and pretension ``pt``, a platform displacement ``z`` out of plane
stretches it to ``L = sqrt(l0^2 + z^2)`` (eq. 5).  With ERRATA's corrections:

* spring force along z, eq. (7): ``(k (L - l0) + pt) * z / L``
  (``sin(atan(z / l0)) = z / L``);
* damper force along z, eq. (10): ``b * z^2 / (l0^2 + z^2) * dz/dt``
  (the axial damper force ``b dL/dt`` projected on z);
* potential energy: ``k (L - l0)^2 / 2 + pt (L - l0)``, whose z-derivative is the spring force.

``L - l0`` is evaluated as ``z^2 / (L + l0)`` to avoid cancellation at small z.
The functions are numba-compiled and accept scalars or NumPy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@njit(cache=True, fastmath=False)
def stretch(z, l0):
    """Cable elongation ``L - l0`` (m) at out-of-plane displacement ``z`` (m)."""
    L = np.sqrt(l0 * l0 + z * z)
    return z * z / (L + l0)


@njit(cache=True)
def spring_force_z(z, l0, k, pt):
    """Eq. (7): z-component (N) of one cable's spring force plus pretension."""
    L = np.sqrt(l0 * l0 + z * z)
    return (k * (z * z / (L + l0)) + pt) * z / L


@njit(cache=True)
def damper_force_z(z, zdot, l0, b):
    """Eq. (10): z-component (N) of one cable's damper force at velocity ``zdot`` (m/s)."""
    return b * z * z / (l0 * l0 + z * z) * zdot


@njit(cache=True)
def potential_energy(z, l0, k, pt):
    """Elastic energy (J) stored in one cable, relative to the static pose."""
    s = stretch(z, l0)
    return 0.5 * k * s * s + pt * s


@dataclass(frozen=True)
class CableSet:
    """The cables of a robot at one pose.

    Attributes
    ----------
    rest_lengths : ndarray, shape (n,)
        l0_i, m.
    stiffness : ndarray, shape (n,)
        k_i, N/m.
    damping : ndarray, shape (n,)
        b_i, N s/m.
    pretension : ndarray, shape (n,)
        pt_i, N.
    """

    rest_lengths: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    pretension: np.ndarray

    @property
    def n(self) -> int:
        return int(self.rest_lengths.shape[0])

    def linear_stiffness(self) -> float:
        """Small-amplitude stiffness dF_z/dz at z = 0 (N/m): ``sum(pt_i / l0_i)``."""
        return float(np.sum(self.pretension / self.rest_lengths))

    def spring_force(self, z: np.ndarray | float) -> np.ndarray:
        """Total spring force F_rz (N), eq. (13), at displacement(s) z (m)."""
        z = np.asarray(z, dtype=float)
        return sum(
            spring_force_z(z, self.rest_lengths[i], self.stiffness[i], self.pretension[i])
            for i in range(self.n)
        )

    def damper_force(self, z: np.ndarray | float, zdot: np.ndarray | float) -> np.ndarray:
        """Total damper force F_bz (N), eq. (14), at displacement z (m) and velocity zdot (m/s)."""
        z = np.asarray(z, dtype=float)
        zdot = np.asarray(zdot, dtype=float)
        return sum(
            damper_force_z(z, zdot, self.rest_lengths[i], self.damping[i]) for i in range(self.n)
        )

    def potential(self, z: np.ndarray | float) -> np.ndarray:
        """Total elastic energy (J) of the cables at displacement(s) z (m)."""
        z = np.asarray(z, dtype=float)
        return sum(
            potential_energy(z, self.rest_lengths[i], self.stiffness[i], self.pretension[i])
            for i in range(self.n)
        )
