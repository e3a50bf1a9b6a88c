"""Classic TMD tunings of the linear model (eqs. 15-16), and numerical optima of the
same linear criteria for any primary damping.

Notation (SI): structure ``m_e`` (kg), ``k_e`` (N/m), ``b_e`` (N s/m), natural
frequency ``w_e = sqrt(k_e / m_e)`` (rad/s); TMD ``m_a``, ``k_a``, ``b_a``, its own
frequency ``w_a = sqrt(k_a / m_a)``.  Every tuning is reported as the mass ratio
``mu = m_a / m_e``, the frequency ratio ``f = w_a / w_e`` and the TMD's damping ratio
``zeta_a = b_a / (2 m_a w_a) = b_a / (2 sqrt(k_a m_a))``, and as ``k_a = m_a (f w_e)^2``
and ``b_a = 2 zeta_a m_a f w_e``.

The three closed forms are exact for an undamped primary (``b_e = 0``) only; for
``b_e > 0`` use :func:`optimal_tuning`, which minimises the same criteria numerically:

``"h_infinity"``
    the peak over frequency of the receptance ``|X1 / F|`` (m/N) under a harmonic
    force on the structure (:func:`peak_receptance`);
``"h2"``
    ``integral of x1(t)^2 dt`` (m^2 s) after a unit impulse (1 N s) on the structure,
    equal to the variance of x1 under a white-noise force up to a constant
    (:func:`impulse_h2`, from the Lyapunov equation);
``"max_decay"``
    the slowest modal decay rate ``min(-Re(lambda))`` (1/s), maximised: the envelope
    of the late free response (:meth:`LinearTMDSystem.slowest_decay_rate`).

``docs/linear.md`` gives the formulas, their sources and what the tests verify.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
from numpy.polynomial import polynomial as P
from scipy.linalg import solve_continuous_lyapunov
from scipy.optimize import brentq, minimize

from cdpr_tmd.model.linear import LinearTMDSystem

#: The linear criteria, by name; each closed form optimises one of them.
CRITERIA = ("h_infinity", "h2", "max_decay")


@dataclass(frozen=True)
class Tuning:
    """A TMD tuning for a given structure and TMD mass.

    Attributes
    ----------
    name : str
        ``"den_hartog"``, ``"h2"``, ``"max_decay"`` (closed forms) or
        ``"numerical_<criterion>"`` (:func:`optimal_tuning`).
    criterion : str
        The criterion it optimises, one of :data:`CRITERIA`.
    mass_ratio : float
        ``mu = m_a / m_e``, dimensionless.
    frequency_ratio : float
        ``f = w_a / w_e``, dimensionless.
    damping_ratio : float
        ``zeta_a = b_a / (2 m_a w_a)``, dimensionless (relative to the TMD's own
        frequency; Den Hartog's ratio relative to ``w_e`` is ``f zeta_a``).
    stiffness : float
        ``k_a``, N/m.
    damping : float
        ``b_a``, N s/m.
    value : float or None
        The criterion's value at this tuning on the structure it was computed for
        (m/N, m^2 s or 1/s), for numerical optima; None for the closed forms.
    """

    name: str
    criterion: str
    mass_ratio: float
    frequency_ratio: float
    damping_ratio: float
    stiffness: float
    damping: float
    value: float | None = None

    def applied_to(self, system: LinearTMDSystem) -> LinearTMDSystem:
        """``system``'s structure with this tuning's TMD (mass ``mu m_e``)."""
        return system.with_tmd(self.mass_ratio * system.m_e, self.stiffness, self.damping)

    def to_dict(self) -> dict:
        """JSON-ready fields (SI units)."""
        return asdict(self)


def _check(m_e: float, k_e: float, m_a: float, what: str) -> None:
    if not (m_e > 0 and k_e > 0 and m_a > 0):
        raise ValueError(f"{what} needs m_e > 0 kg, k_e > 0 N/m and m_a > 0 kg")


def tuning_from_ratios(
    m_e: float,
    k_e: float,
    m_a: float,
    frequency_ratio: float,
    damping_ratio: float,
    *,
    name: str,
    criterion: str,
    value: float | None = None,
) -> Tuning:
    """The :class:`Tuning` with ``f = w_a / w_e`` and ``zeta_a = b_a / (2 m_a w_a)``.

    Parameters
    ----------
    m_e : float
        Structure mass, kg.
    k_e : float
        Structure stiffness, N/m.
    m_a : float
        TMD mass, kg.
    frequency_ratio, damping_ratio : float
        ``f`` and ``zeta_a``, dimensionless.
    name, criterion : str
        See :class:`Tuning`.
    value : float, optional
        The criterion's value, see :class:`Tuning`.
    """
    _check(m_e, k_e, m_a, name)
    w_a = frequency_ratio * math.sqrt(k_e / m_e)
    return Tuning(
        name=name,
        criterion=criterion,
        mass_ratio=m_a / m_e,
        frequency_ratio=float(frequency_ratio),
        damping_ratio=float(damping_ratio),
        stiffness=float(m_a * w_a**2),
        damping=float(2.0 * damping_ratio * m_a * w_a),
        value=value,
    )


def den_hartog_tuning(m_e: float, k_e: float, m_a: float) -> Tuning:
    """Den Hartog's H-infinity tuning (fixed points of equal height).

    ``f = 1 / (1 + mu)``, ``zeta_a = sqrt(3 mu / (8 (1 + mu)))`` (equivalently Den
    Hartog's ratio relative to ``w_e``: ``sqrt(3 mu / (8 (1 + mu)^3))``).

    Source: J. P. Den Hartog, *Mechanical Vibrations*, 4th ed., McGraw-Hill, 1956,
    Sect. 3.3 (after Ormondroyd & Den Hartog, Trans. ASME 50, 1928; the damping from
    Brock, J. Appl. Mech. 13, 1946).  For an undamped primary under a harmonic force it
    approximates the exact H-infinity optimum (Nishihara & Asami, J. Vib. Acoust. 124,
    2002): the peak it gives is within 0.1 % of the optimal peak for mu <= 0.15
    (checked by ``tests/unit/test_tunings.py``).

    Parameters
    ----------
    m_e : float
        Structure mass, kg.
    k_e : float
        Structure stiffness, N/m.
    m_a : float
        TMD mass, kg.

    Returns
    -------
    Tuning
        ``k_a`` in N/m, ``b_a`` in N s/m.
    """
    _check(m_e, k_e, m_a, "den_hartog_tuning")
    mu = m_a / m_e
    f = 1.0 / (1.0 + mu)
    zeta = math.sqrt(3.0 * mu / (8.0 * (1.0 + mu)))
    return tuning_from_ratios(m_e, k_e, m_a, f, zeta, name="den_hartog", criterion="h_infinity")


def h2_tuning(m_e: float, k_e: float, m_a: float) -> Tuning:
    """The H2 tuning for an impulse (or white-noise force) on an undamped primary.

    Minimises ``integral of x1^2 dt`` after an impulse on the structure:
    ``f = sqrt(1 + mu / 2) / (1 + mu)``,
    ``zeta_a = sqrt(mu (1 + 3 mu / 4) / (4 (1 + mu) (1 + mu / 2)))``.

    Sources: G. B. Warburton, "Optimum absorber parameters for various combinations of
    response and excitation parameters", Earthquake Eng. Struct. Dyn. 10, 1982,
    381-401 (force on the primary, displacement variance); T. Asami, O. Nishihara and
    A. M. Baz, "Analytical solutions to H-infinity and H2 optimization of dynamic
    vibration absorbers attached to damped linear systems", J. Vib. Acoust. 124, 2002,
    284-295 (the undamped-primary limit of their H2 solution).  Exact for ``b_e = 0``:
    ``tests/unit/test_tunings.py`` finds the numerical optimum within 1e-6.

    Parameters
    ----------
    m_e : float
        Structure mass, kg.
    k_e : float
        Structure stiffness, N/m.
    m_a : float
        TMD mass, kg.

    Returns
    -------
    Tuning
        ``k_a`` in N/m, ``b_a`` in N s/m.
    """
    _check(m_e, k_e, m_a, "h2_tuning")
    mu = m_a / m_e
    f = math.sqrt(1.0 + mu / 2.0) / (1.0 + mu)
    zeta = math.sqrt(mu * (1.0 + 0.75 * mu) / (4.0 * (1.0 + mu) * (1.0 + mu / 2.0)))
    return tuning_from_ratios(m_e, k_e, m_a, f, zeta, name="h2", criterion="h2")


def max_decay_tuning(m_e: float, k_e: float, m_a: float) -> Tuning:
    """The tuning that maximises the slowest modal decay rate of an undamped primary.

    ``f = 1 / (1 + mu)``, ``zeta_a = sqrt(mu / (1 + mu))``: the two complex pairs of
    eigenvalues coalesce into one double pair, with decay rate
    ``(w_e / 2) sqrt(mu / (1 + mu))`` (1/s), modal damping ratio ``sqrt(mu) / 2`` and
    ``|lambda| = w_e / sqrt(1 + mu)``.

    Derivation (``docs/linear.md``): with ``w_e = 1``, the characteristic polynomial of
    eqs. (15)-(16) with ``b_e = 0`` is ``s^4 + 2 zeta_a f (1 + mu) s^3 + (1 + (1 + mu)
    f^2) s^2 + 2 zeta_a f s + f^2``; equating it to ``(s^2 + 2 a s + r^2)^2`` gives the
    values above exactly.  That the coalescence is the maximum of ``min(-Re lambda)``
    is checked numerically (``tests/unit/test_tunings.py``: within 1e-6).

    Sources: S. Krenk, "Frequency analysis of the tuned mass damper", J. Appl. Mech.
    72, 2005, 936-942 (equal modal damping, frequency tuning ``1 / (1 + mu)``, the
    bifurcation at ``zeta_a = sqrt(mu / (1 + mu))``); J. C. Miranda, "Analytical
    parameters for equal mode damping ratio inducing TMDs", Bull. Earthquake Eng., 2020
    (the eigenvalue multiplicity at the critical damping).

    Parameters
    ----------
    m_e : float
        Structure mass, kg.
    k_e : float
        Structure stiffness, N/m.
    m_a : float
        TMD mass, kg.

    Returns
    -------
    Tuning
        ``k_a`` in N/m, ``b_a`` in N s/m.
    """
    _check(m_e, k_e, m_a, "max_decay_tuning")
    mu = m_a / m_e
    f = 1.0 / (1.0 + mu)
    zeta = math.sqrt(mu / (1.0 + mu))
    return tuning_from_ratios(m_e, k_e, m_a, f, zeta, name="max_decay", criterion="max_decay")


def nishihara_asami_tuning(m_e: float, k_e: float, m_a: float) -> Tuning:
    """The exact H-infinity optimum for an undamped primary under a harmonic force.

    ``f = 2 / (1 + mu) sqrt(2 (16 + 23 mu + 9 mu^2 + 2 (2 + mu) sqrt(4 + 3 mu)) /
    (3 (64 + 80 mu + 27 mu^2)))``, ``zeta_a = sqrt((8 + 9 mu - 4 sqrt(4 + 3 mu)) /
    (1 + mu)) / 4``.

    Source: O. Nishihara and T. Asami, "Closed-form solutions to the exact
    optimizations of dynamic vibration absorbers (minimizations of the maximum amplitude
    magnification factors)", J. Vib. Acoust. 124, 2002, 576-582.  Den Hartog's
    :func:`den_hartog_tuning` approximates it; ``tests/unit/test_tunings.py`` finds the
    numerical H-infinity optimum within 1e-6 of it.  Not one of :data:`CLOSED_FORMS`
    (the studies compare the classic three).

    Parameters
    ----------
    m_e : float
        Structure mass, kg.
    k_e : float
        Structure stiffness, N/m.
    m_a : float
        TMD mass, kg.

    Returns
    -------
    Tuning
        ``name = "nishihara_asami"``; ``k_a`` in N/m, ``b_a`` in N s/m.
    """
    _check(m_e, k_e, m_a, "nishihara_asami_tuning")
    mu = m_a / m_e
    r = math.sqrt(4.0 + 3.0 * mu)
    f = (2.0 / (1.0 + mu)) * math.sqrt(
        2.0
        * (16.0 + 23.0 * mu + 9.0 * mu**2 + 2.0 * (2.0 + mu) * r)
        / (3.0 * (64.0 + 80.0 * mu + 27.0 * mu**2))
    )
    zeta = 0.25 * math.sqrt((8.0 + 9.0 * mu - 4.0 * r) / (1.0 + mu))
    return tuning_from_ratios(m_e, k_e, m_a, f, zeta, name="nishihara_asami",
                              criterion="h_infinity")  # fmt: skip


def refined_max_decay_tuning(system: LinearTMDSystem) -> Tuning:
    """The maximum-decay tuning refined for ``system``'s damped primary (``b_e >= 0``).

    :func:`max_decay_tuning` is exact for ``b_e = 0`` only.  With ``w_e = 1``,
    ``zeta_e = b_e / (2 m_e w_e)``, the characteristic polynomial of eqs. (15)-(16) is
    ``s^4 + 2 (zeta_a f (1 + mu) + zeta_e) s^3 + (1 + (1 + mu) f^2 + 4 zeta_e zeta_a f)
    s^2 + 2 f (zeta_a + zeta_e f) s + f^2``; equating it to a double pair ``(s^2 + 2 a s +
    r^2)^2`` gives ``r^2 = f``, ``a = (zeta_a + zeta_e f) / 2``,
    ``zeta_a = zeta_e (1 - f) / (1 - (1 + mu) f)`` and one equation in ``f`` alone
    (``2 f + 4 a^2 = 1 + (1 + mu) f^2 + 4 zeta_e zeta_a f``), solved numerically (Brent)
    on ``0 < f < 1 / (1 + mu)``.  Its limit for ``zeta_e -> 0`` is the closed form
    (which this returns for ``b_e = 0``).  The coalescence is then checked against a
    Nelder-Mead search of ``min(-Re lambda)`` started there (:func:`optimal_tuning`),
    and the better of the two is returned; without a coalescence (an over-damped
    primary) the search alone.  ``tests/unit/test_tunings.py`` compares it with a brute
    force grid of the slowest decay rate (``docs/linear.md``).

    Parameters
    ----------
    system : LinearTMDSystem
        The structure (``m_e`` kg, ``k_e`` N/m, ``b_e`` N s/m) and the TMD mass ``m_a``
        (kg); its ``k_a`` and ``b_a`` are ignored.

    Returns
    -------
    Tuning
        ``name = "max_decay_refined"``, ``criterion = "max_decay"``, ``value`` the
        slowest decay rate at the tuning (1/s); ``k_a`` in N/m, ``b_a`` in N s/m.
    """
    me, ke, be, ma = system.m_e, system.k_e, system.b_e, system.m_a
    _check(me, ke, ma, "refined_max_decay_tuning")
    closed = max_decay_tuning(me, ke, ma)
    name = "max_decay_refined"

    def tuned(f: float, z: float) -> Tuning:
        t = tuning_from_ratios(me, ke, ma, f, z, name=name, criterion="max_decay")
        return Tuning(**{**asdict(t), "value": t.applied_to(system).slowest_decay_rate()})

    if be == 0.0:
        return tuned(closed.frequency_ratio, closed.damping_ratio)
    mu = ma / me
    ze = be / (2.0 * math.sqrt(ke * me))

    def zeta(f: float) -> float:
        return ze * (1.0 - f) / (1.0 - (1.0 + mu) * f)

    def g(f: float) -> float:
        z = zeta(f)
        return 2.0 * f + (z + ze * f) ** 2 - 1.0 - (1.0 + mu) * f * f - 4.0 * ze * z * f

    f_hi = closed.frequency_ratio * (1.0 - 1e-12)
    grid = np.linspace(1e-6, f_hi, 401)
    vals = [g(float(f)) for f in grid]
    best: Tuning | None = None
    for lo, hi, vlo, vhi in zip(grid[:-1], grid[1:], vals[:-1], vals[1:], strict=True):
        if vlo == 0.0 or (vlo < 0.0) != (vhi < 0.0):
            f = brentq(g, float(lo), float(hi), xtol=1e-15, rtol=4 * np.finfo(float).eps)
            a = 0.5 * (zeta(f) + ze * f)
            if a * a < f:  # a complex double pair: its decay rate is a (w_e = 1)
                cand = tuned(f, zeta(f))
                if best is None or cand.value > best.value:
                    best = cand
    search = optimal_tuning(system, "max_decay", start=best or closed)
    # A double eigenvalue is computed to about sqrt(eps): the search "gains" that much
    # by rounding alone, so the coalescence stands unless it is beaten by more.
    if best is not None and search.value <= best.value * (1.0 + 1e-6):
        return best
    return Tuning(**{**asdict(search), "name": name})


#: The closed forms by name: ``(m_e, k_e, m_a) -> Tuning``.
CLOSED_FORMS: dict[str, Callable[[float, float, float], Tuning]] = {
    "den_hartog": den_hartog_tuning,
    "h2": h2_tuning,
    "max_decay": max_decay_tuning,
}
#: The closed form of each criterion.
CLOSED_FORM_OF = {"h_infinity": "den_hartog", "h2": "h2", "max_decay": "max_decay"}


def closed_form_tunings(m_e: float, k_e: float, m_a: float) -> dict[str, Tuning]:
    """Every closed form of :data:`CLOSED_FORMS` for structure (m_e kg, k_e N/m) and
    TMD mass m_a (kg), by name."""
    return {name: fn(m_e, k_e, m_a) for name, fn in CLOSED_FORMS.items()}


# --- the criteria ----------------------------------------------------------------------


def _receptance_polynomials(system: LinearTMDSystem) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (in increasing powers of ``w = omega^2``) of ``|N|^2`` and ``|D|^2``
    where ``X1 / F = N(s) / D(s)`` at ``s = i omega``."""
    me, ke, be = system.m_e, system.k_e, system.b_e
    primary = np.array([ke, be, me])  # increasing powers of s
    if system.has_tmd:
        z = np.array([system.k_a, system.b_a])  # b_a s + k_a
        num = P.polyadd(z, [0.0, 0.0, system.m_a])  # m_a s^2 + b_a s + k_a
        den = P.polyadd(P.polymul(primary, num), P.polymul(z, [0.0, 0.0, system.m_a]))
    else:
        num = np.array([1.0])
        den = primary

    def abs2(c: np.ndarray) -> np.ndarray:
        # s^k at s = i omega: even k -> (-w)^(k/2) real; odd k -> i omega (-w)^((k-1)/2).
        re = np.zeros(len(c) // 2 + 1)
        im = np.zeros(len(c) // 2 + 1)
        for k, ck in enumerate(c):
            (re if k % 2 == 0 else im)[k // 2] += ck * (-1.0) ** (k // 2)
        # |D|^2 = re(w)^2 + w im(w)^2
        return P.polyadd(P.polymul(re, re), P.polymul([0.0, 1.0], P.polymul(im, im)))

    return abs2(num), abs2(den)


def peak_receptance(system: LinearTMDSystem) -> tuple[float, float]:
    """The H-infinity norm: the largest ``|X1 / F|`` over frequency, and where.

    Exact: ``|X1/F|^2`` is a rational function of ``w = omega^2``, and its maximum is at
    ``w = 0`` or at a real positive root of the derivative's numerator.

    Parameters
    ----------
    system : LinearTMDSystem
        With or without TMD; any damping.

    Returns
    -------
    peak : float
        m/N (``inf`` when the system is not asymptotically stable).
    omega : float
        The frequency of the peak, rad/s.
    """
    if not np.all(system.eigenvalues().real < 0.0):
        return math.inf, math.nan
    n2, d2 = _receptance_polynomials(system)
    crit = P.polysub(P.polymul(P.polyder(n2), d2), P.polymul(n2, P.polyder(d2)))
    crit = np.trim_zeros(crit, "b")
    cands = [0.0]
    if crit.size > 1:
        r = P.polyroots(crit)
        scale = max(1.0, float(np.max(np.abs(r))))
        cands += [float(x.real) for x in r if abs(x.imag) <= 1e-7 * scale and x.real > 0.0]
    w = np.asarray(cands)
    h2 = P.polyval(w, n2) / P.polyval(w, d2)
    i = int(np.argmax(h2))
    return float(math.sqrt(h2[i])), float(math.sqrt(w[i]))


def impulse_h2(system: LinearTMDSystem) -> float:
    """``integral_0^inf x1(t)^2 dt`` after a unit impulse (1 N s) on the structure, m^2 s.

    From the controllability Gramian ``W`` (``A W + W A^T = -B B^T``, ``B`` the initial
    state ``[0, 1/m_e, 0, 0]``): the integral is ``W[0, 0]``.  For white-noise force of
    two-sided spectral density ``S0`` (N^2 s) the variance of x1 is ``2 pi S0`` times it.
    ``inf`` when the system is not asymptotically stable.
    """
    a = system.state_matrix()
    if not system.has_tmd:
        a = a[:2, :2]
    if not np.all(np.linalg.eigvals(a).real < 0.0):
        return math.inf
    b = np.zeros(a.shape[0])
    b[1] = 1.0 / system.m_e
    w = solve_continuous_lyapunov(a, -np.outer(b, b))
    return float(w[0, 0])


def criterion_value(system: LinearTMDSystem, criterion: str) -> float:
    """The value of a criterion of :data:`CRITERIA` for ``system``: the peak receptance
    (m/N), the impulse H2 integral (m^2 s) or the slowest decay rate (1/s)."""
    if criterion == "h_infinity":
        return peak_receptance(system)[0]
    if criterion == "h2":
        return impulse_h2(system)
    if criterion == "max_decay":
        return system.slowest_decay_rate()
    raise ValueError(f"unknown criterion {criterion!r}; one of {CRITERIA}")


def optimal_tuning(
    system: LinearTMDSystem,
    criterion: str,
    *,
    start: Tuning | None = None,
    xatol: float = 1e-10,
    max_restarts: int = 4,
) -> Tuning:
    """The numerical optimum of a linear criterion over ``(k_a, b_a)`` for
    ``system``'s structure (any ``b_e``) and TMD mass ``m_a``.

    Minimises the peak receptance (``"h_infinity"``) or the impulse H2 integral
    (``"h2"``), or maximises the slowest decay rate (``"max_decay"``), over
    ``(ln f, ln zeta_a)`` by Nelder-Mead (SciPy), restarted from its own result until
    it no longer moves (the H-infinity and maximum-decay optima are corners of
    non-smooth functions: equal peaks, coalescing eigenvalues).

    Parameters
    ----------
    system : LinearTMDSystem
        The structure (``m_e`` kg, ``k_e`` N/m, ``b_e`` N s/m) and the TMD mass ``m_a``
        (kg, > 0); its ``k_a`` and ``b_a`` are ignored.
    criterion : str
        One of :data:`CRITERIA`.
    start : Tuning, optional
        Where to start; default the criterion's closed form.
    xatol : float
        Tolerance on ``ln f`` and ``ln zeta_a``.
    max_restarts : int
        Most Nelder-Mead restarts after the first run.

    Returns
    -------
    Tuning
        ``name = "numerical_<criterion>"``, with ``value`` the criterion at the optimum
        (m/N, m^2 s or 1/s).
    """
    if criterion not in CRITERIA:
        raise ValueError(f"unknown criterion {criterion!r}; one of {CRITERIA}")
    me, ke, ma = system.m_e, system.k_e, system.m_a
    _check(me, ke, ma, "optimal_tuning")
    if start is None:
        start = CLOSED_FORMS[CLOSED_FORM_OF[criterion]](me, ke, ma)
    sign = -1.0 if criterion == "max_decay" else 1.0
    w_e = math.sqrt(ke / me)

    def at(x: np.ndarray) -> LinearTMDSystem:
        f, z = math.exp(x[0]), math.exp(x[1])
        w_a = f * w_e
        return system.with_tmd(ma, ma * w_a**2, 2.0 * z * ma * w_a)

    x = np.array([math.log(start.frequency_ratio), math.log(start.damping_ratio)])
    scale = abs(criterion_value(at(x), criterion)) or 1.0

    def objective(x: np.ndarray) -> float:
        v = criterion_value(at(x), criterion)
        return sign * v / scale if math.isfinite(v) else math.inf

    fx = objective(x)
    for _ in range(1 + max_restarts):
        res = minimize(objective, x, method="Nelder-Mead",
                       options={"xatol": xatol, "fatol": math.inf, "maxiter": 20000,
                                "initial_simplex": x + np.array([[0, 0], [0.02, 0], [0, 0.05]])})  # fmt: skip
        moved = np.max(np.abs(res.x - x)) > 10 * xatol
        if res.fun <= fx:
            x, fx = res.x, float(res.fun)
        if not moved:
            break
    f, z = math.exp(x[0]), math.exp(x[1])
    return tuning_from_ratios(me, ke, ma, f, z, name=f"numerical_{criterion}",
                              criterion=criterion, value=sign * fx * scale)  # fmt: skip
