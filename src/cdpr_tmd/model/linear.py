"""The linear 2-DOF structure + TMD model of eqs. (15)-(16), and Den Hartog's tuning
(the other classic tunings and the numerical optima: :mod:`cdpr_tmd.model.tunings`).

Structure: mass m_e, stiffness k_e, damping b_e; TMD: m_a, k_a, b_a.  For a
cable robot, the linearisation of eqs. (17)-(18) about z = 0 gives
``k_e = sum(pt_i / l0_i)`` and ``b_e = b_r`` (the cable damping term is quadratic
in z and vanishes), see :func:`linear_parameters`.

State ``[x1, v1, x2, v2]``; ``x' = A x + [0, f/m_e, 0, 0]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import Case


@dataclass(frozen=True)
class LinearTMDSystem:
    """Parameters of eqs. (15)-(16), SI units (kg, N/m, N s/m).

    ``m_a = 0`` means no TMD (then k_a and b_a are ignored).
    """

    m_e: float
    k_e: float
    b_e: float
    m_a: float = 0.0
    k_a: float = 0.0
    b_a: float = 0.0

    @property
    def has_tmd(self) -> bool:
        return self.m_a > 0.0

    def state_matrix(self) -> np.ndarray:
        """A (4, 4) such that ``d/dt [x1, v1, x2, v2] = A @ state`` (free response)."""
        me, ke, be, ma, ka, ba = self.m_e, self.k_e, self.b_e, self.m_a, self.k_a, self.b_a
        A = np.zeros((4, 4))
        A[0, 1] = 1.0
        if self.has_tmd:
            A[1] = [-(ke + ka) / me, -(be + ba) / me, ka / me, ba / me]
            A[2, 3] = 1.0
            A[3] = [ka / ma, ba / ma, -ka / ma, -ba / ma]
        else:
            A[1] = [-ke / me, -be / me, 0.0, 0.0]
        return A

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the free system (1/s), two (no TMD) or four, sorted by decay rate."""
        A = self.state_matrix()
        lam = np.linalg.eigvals(A if self.has_tmd else A[:2, :2])
        return lam[np.argsort(-lam.real)]

    def natural_frequency(self) -> float:
        """Undamped angular frequency of the structure alone, ``sqrt(k_e / m_e)``, rad/s."""
        return float(np.sqrt(self.k_e / self.m_e))

    def damping_ratios(self) -> np.ndarray:
        """Modal damping ratios ``zeta = -Re(lambda) / |lambda|`` (dimensionless), in the
        order of :meth:`eigenvalues` (one per eigenvalue: a complex pair gives the same
        ratio twice; a real eigenvalue, an over-damped mode, gives 1)."""
        lam = self.eigenvalues()
        return -lam.real / np.abs(lam)

    def with_tmd(self, m_a: float, k_a: float, b_a: float) -> LinearTMDSystem:
        """The same structure with a TMD of mass ``m_a`` (kg), stiffness ``k_a`` (N/m)
        and damping ``b_a`` (N s/m)."""
        return LinearTMDSystem(self.m_e, self.k_e, self.b_e, m_a, k_a, b_a)

    def without_tmd(self) -> LinearTMDSystem:
        """The structure alone (``m_a = 0``)."""
        return LinearTMDSystem(self.m_e, self.k_e, self.b_e)

    def slowest_decay_rate(self) -> float:
        """Smallest ``-Re(lambda)`` (1/s): the envelope ``exp(-rate t)`` of the late response."""
        return float(-np.max(self.eigenvalues().real))

    def impulse_response(self, t: np.ndarray, impulse: float) -> np.ndarray:
        """Exact free response to an impulse (N s) on the structure: shape (len(t), 4)."""
        A = self.state_matrix()
        x0 = np.array([0.0, impulse / self.m_e, 0.0, 0.0])
        return np.array([expm(A * ti) @ x0 for ti in np.asarray(t, dtype=float)])

    def receptance(self, omega: np.ndarray) -> np.ndarray:
        """|X1 / F| (m/N) of the structure under harmonic force at omega (rad/s)."""
        w = np.asarray(omega, dtype=float)
        me, ke, be = self.m_e, self.k_e, self.b_e
        zs = ke - me * w**2 + 1j * w * be
        if self.has_tmd:
            za = self.k_a + 1j * w * self.b_a
            zs = zs + za * (-self.m_a * w**2) / (za - self.m_a * w**2)
        return np.abs(1.0 / zs)


def linear_parameters(case: Case, mode: int = 1) -> LinearTMDSystem:
    """Linearise a case about z = 0: ``k_e = sum(T_i/l0_i)`` (the tensions the model
    runs with, :meth:`~cdpr_tmd.model.case.Case.cables`: the pretensions, or the
    in-plane equilibrium's for ``translational_3dof``), ``b_e = b_r``; for
    ``rigid_body``, the out-of-plane mode ``mode`` (``linear.mode``: 1 = the lowest,
    up to 3) as the TMD's point sees it
    (:func:`~cdpr_tmd.model.rigid_platform.modal_structure`: modal mass, stiffness and
    damping).

    An electromagnetic TMD is its equivalent viscous damper ``b_a + K^2 / (R_c + R_l)``
    (:attr:`~cdpr_tmd.model.params.TMD.equivalent_damping`), exact only without
    inductance and friction.

    Raises
    ------
    ConfigError
        Key ``tmd.inductance`` or ``tmd.friction`` if an electromagnetic TMD has one
        (the linear system has no current state and no friction); key ``tmd`` for a
        case with several TMDs (:func:`linear_tmds` takes them); key ``linear.mode``
        for a mode the model does not have.
    """
    n_modes = case.system.n_modes  # the model's out-of-plane modes (System.n_modes)
    if (
        isinstance(mode, bool)
        or not isinstance(mode, (int, np.integer))
        or not (1 <= mode <= n_modes)
    ):
        raise ConfigError(
            "linear.mode",
            f'must be an integer in [1, {n_modes}] with model.kind = "{case.model}" (its '
            f"out-of-plane modes, 1 = the lowest), got {mode!r}",
        )
    if case.extra_tmds:
        raise ConfigError(
            "tmd",
            f"this linear analysis takes one TMD, the case has {len(case.tmds)} ([[tmd]]); "
            "cdpr_tmd.model.linear.linear_tmds gives the eigenvalues with every TMD",
        )
    cables = case.cables()
    t = case.tmd
    if t.electromagnetic:
        for name in ("inductance", "friction"):
            if getattr(t, name) != 0.0:
                raise ConfigError(
                    f"tmd.{name}",
                    "must be 0 for the linear analysis of an electromagnetic TMD (taken as "
                    "its equivalent viscous damper b_a + K^2 / (R_c + R_l))",
                )
    m_e, k_e, b_e = case.platform_mass, cables.linear_stiffness(), case.air_damping
    if n_modes > 1:  # a rotating platform: the mode as the TMD's point sees it
        from cdpr_tmd.model.rigid_platform import modal_structure

        m_e, k_e, b_e = modal_structure(case, int(mode) - 1)
    return LinearTMDSystem(
        m_e=m_e,
        k_e=k_e,
        b_e=b_e,
        m_a=t.mass if t.enabled else 0.0,
        k_a=t.stiffness if t.enabled else 0.0,
        b_a=t.equivalent_damping if t.enabled else 0.0,
    )


@dataclass(frozen=True)
class LinearTMDs:
    """The linearised platform (m_e kg, k_e N/m, b_e N s/m) with any number of TMDs
    ``tmds``, each ``(m_a kg, k_a N/m, b_a N s/m)`` (``docs/several_tmds.md``).

    State ``[x1, v1, x2, v2, x3, v3, ...]``: the platform, then each TMD.
    """

    m_e: float
    k_e: float
    b_e: float
    tmds: tuple[tuple[float, float, float], ...] = ()

    def state_matrix(self) -> np.ndarray:
        """A (2 + 2 n, 2 + 2 n): ``d/dt state = A @ state`` (free response)."""
        n = len(self.tmds)
        A = np.zeros((2 + 2 * n, 2 + 2 * n))
        A[0, 1] = 1.0
        A[1, 0] = -(self.k_e + sum(k for _, k, _ in self.tmds)) / self.m_e
        A[1, 1] = -(self.b_e + sum(b for _, _, b in self.tmds)) / self.m_e
        for j, (m, k, b) in enumerate(self.tmds):
            z, v = 2 + 2 * j, 3 + 2 * j
            A[1, z], A[1, v] = k / self.m_e, b / self.m_e
            A[z, v] = 1.0
            A[v] = 0.0
            A[v, 0], A[v, 1], A[v, z], A[v, v] = k / m, b / m, -k / m, -b / m
        return A

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the free system (1/s), 2 + 2 n, sorted by decay rate."""
        lam = np.linalg.eigvals(self.state_matrix())
        return lam[np.argsort(-lam.real)]

    def damping_ratios(self) -> np.ndarray:
        """Modal damping ratios ``-Re(lambda) / |lambda|``, in the order of
        :meth:`eigenvalues`."""
        lam = self.eigenvalues()
        return -lam.real / np.abs(lam)

    def slowest_decay_rate(self) -> float:
        """Smallest ``-Re(lambda)`` (1/s)."""
        return float(-np.max(self.eigenvalues().real))

    def impulse_response(self, t: np.ndarray, impulse: float) -> np.ndarray:
        """Exact free response to an impulse (N s) on the platform: (len(t), 2 + 2 n)."""
        A = self.state_matrix()
        x0 = np.zeros(A.shape[0])
        x0[1] = impulse / self.m_e
        return np.array([expm(A * ti) @ x0 for ti in np.asarray(t, dtype=float)])


def linear_tmds(case: Case) -> LinearTMDs:
    """Linearise a case about z = 0 (``k_e = sum(pt/l0)``, ``b_e = b_r``) with every
    mechanical TMD of :attr:`~cdpr_tmd.model.case.Case.tmds` (none: the platform alone).

    Raises
    ------
    ConfigError
        Key ``tmd.kind`` for an electromagnetic TMD (:func:`linear_parameters` takes
        one, as its equivalent viscous damper).
    """
    if case.tmd.electromagnetic:
        raise ConfigError("tmd.kind", "linear_tmds takes mechanical TMDs; see linear_parameters")
    return LinearTMDs(
        m_e=case.platform_mass,
        k_e=case.cables().linear_stiffness(),
        b_e=case.air_damping,
        tmds=tuple((t.mass, t.stiffness, t.damping) for t in case.tmds),
    )


@dataclass(frozen=True)
class DenHartogTuning:
    """Den Hartog's classical optimum for an undamped primary (harmonic force)."""

    mass_ratio: float
    frequency_ratio: float  # omega_a / omega_e = 1 / (1 + mu)
    damping_ratio: float  # b_a / (2 m_a w_e) = sqrt(3 mu / (8 (1 + mu)^3))
    stiffness: float  # k_a, N/m
    damping: float  # b_a, N s/m


def den_hartog(m_e: float, k_e: float, m_a: float) -> DenHartogTuning:
    """Den Hartog's TMD tuning for structure (m_e kg, k_e N/m) and TMD mass m_a (kg).

    The same tuning as :func:`cdpr_tmd.model.tunings.den_hartog_tuning` (which gives
    its source and the other classic tunings), with ``damping_ratio`` relative to the
    structure's frequency as Den Hartog writes it.
    """
    if m_e <= 0 or k_e <= 0 or m_a <= 0:
        raise ValueError("den_hartog needs m_e > 0 kg, k_e > 0 N/m and m_a > 0 kg")
    mu = m_a / m_e
    f = 1.0 / (1.0 + mu)
    zeta = float(np.sqrt(3.0 * mu / (8.0 * (1.0 + mu) ** 3)))
    w_e = np.sqrt(k_e / m_e)
    w_a = f * w_e
    # Den Hartog's damping ratio is relative to c_c = 2 m_a w_e (the structure's frequency).
    return DenHartogTuning(mu, f, zeta, float(m_a * w_a**2), float(2.0 * zeta * m_a * w_e))
