"""Frozen parameter objects: cable laws, TMD, excitation, settling criterion, solver.

All quantities are SI: metres, kilograms, seconds, newtons.  Each object checks
its own values on construction and raises :class:`~cdpr_tmd.errors.ConfigError`
naming the configuration key of the offending value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cdpr_tmd.errors import ConfigError


def check_finite(key: str, value: float) -> float:
    """Return ``float(value)`` or raise if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(key, f"must be a number, got {type(value).__name__} {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(key, f"must be a finite number, got {v!r}")
    return v


def check_range(
    key: str,
    value: float,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    """Check that ``value`` is finite and lies in the given (half-)open interval.

    Returns the value as ``float``; the error message states the allowed range.
    """
    v = check_finite(key, value)
    bad = (lo is not None and (v <= lo if lo_open else v < lo)) or (
        hi is not None and (v >= hi if hi_open else v > hi)
    )
    if bad:
        left = "(" if lo_open else "["
        right = ")" if hi_open or hi is None else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        u = f" {unit}" if unit else ""
        raise ConfigError(key, f"must be in {left}{lo_s}, {hi_s}{right}{u}, got {v!r}")
    return v


@dataclass(frozen=True)
class LinearLaw:
    """A cable property linear in the cable rest length: ``value = slope * l0 + intercept``.

    This is eq. (1) (stiffness, ``c1 l0 + c2``) and the corrected eq. (2)
    (damping, ``c3 l0 + c4``; the paper prints ``c4 l0 + c4``, see ERRATA).

    Parameters
    ----------
    slope : float
        Change of the property per metre of rest length (N/m per m, or N s/m per m).
    intercept : float
        Value extrapolated to zero length (N/m, or N s/m).
    name : str
        Label used in reports (e.g. ``"two-point (0.05 m, 30000) - (1 m, 5000)"``).
    """

    slope: float
    intercept: float
    name: str = ""

    @classmethod
    def constant(cls, value: float, name: str = "") -> LinearLaw:
        """A length-independent law."""
        return cls(0.0, float(value), name or f"constant {value:g}")

    @classmethod
    def from_points(
        cls, p1: tuple[float, float], p2: tuple[float, float], key: str = "law"
    ) -> LinearLaw:
        """The line through two points ``(length m, value)``, as the paper defines c1..c4."""
        (l1, v1), (l2, v2) = p1, p2
        if l1 == l2:
            raise ConfigError(key, f"the two points need different lengths, got {l1} and {l2}")
        slope = (v2 - v1) / (l2 - l1)
        return cls(slope, v1 - slope * l1, f"two-point ({l1:g} m, {v1:g}) - ({l2:g} m, {v2:g})")

    def __call__(self, length: np.ndarray | float) -> np.ndarray:
        """Evaluate the law at rest length(s) ``length`` (m); returns an array."""
        return self.slope * np.asarray(length, dtype=float) + self.intercept

    def describe(self) -> str:
        return self.name or f"{self.slope:g} * l0 + {self.intercept:g}"


#: Paper, Section III: stiffness through (0.05 m, 30000 N/m) and (1 m, 5000 N/m).
PAPER_STIFFNESS_LAW = LinearLaw.from_points((0.05, 30000.0), (1.0, 5000.0))
#: Paper, Section III: damping through (0.05 m, 0.2 N s/m) and (1 m, 1 N s/m).
PAPER_DAMPING_LAW = LinearLaw.from_points((0.05, 0.2), (1.0, 1.0))
#: Paper, Table I constants (disagree with the two-point laws, see ERRATA).
TABLE_I_STIFFNESS = LinearLaw.constant(12840.0, "Table I constant 12840 N/m")
TABLE_I_DAMPING = LinearLaw.constant(0.7148, "Table I constant 0.7148 N s/m")

#: Named presets accepted by ``cable.stiffness`` / ``cable.damping`` as a string.
STIFFNESS_PRESETS = {"paper_two_point": PAPER_STIFFNESS_LAW, "table_I": TABLE_I_STIFFNESS}
DAMPING_PRESETS = {"paper_two_point": PAPER_DAMPING_LAW, "table_I": TABLE_I_DAMPING}


@dataclass(frozen=True)
class TMD:
    """A linear tuned mass damper on the platform (eqs. 17-18).

    Parameters
    ----------
    mass : float
        m_a, kg, > 0 when enabled.
    stiffness : float
        k_a, N/m, >= 0.
    damping : float
        b_a, N s/m, >= 0.
    enabled : bool
        When False the model has a single degree of freedom (eq. 12).
    """

    mass: float = 0.057
    stiffness: float = 22.6
    damping: float = 0.25
    enabled: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ConfigError("tmd.enabled", f"must be true or false, got {self.enabled!r}")
        if self.enabled:
            check_range("tmd.mass", self.mass, 0.0, lo_open=True, unit="kg")
        else:
            check_range("tmd.mass", self.mass, 0.0, unit="kg")
        check_range("tmd.stiffness", self.stiffness, 0.0, unit="N/m")
        check_range("tmd.damping", self.damping, 0.0, unit="N s/m")


EXCITATION_KINDS = ("impulse", "half_sine", "rectangular")


@dataclass(frozen=True)
class Excitation:
    """What sets the platform in motion.

    ``kind="impulse"``: an ideal impulse ``impulse`` (N s) at t = 0, i.e. initial
    platform velocity ``impulse / platform_mass``.  ``kind="half_sine"``: a force
    ``peak_force * sin(pi t / duration)`` for ``0 <= t <= duration``.
    ``kind="rectangular"``: a constant force ``peak_force`` for ``0 <= t <= duration``.
    The pulse kinds start from rest.
    """

    kind: str = "impulse"
    impulse: float = 1.0
    peak_force: float = 0.0
    duration: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in EXCITATION_KINDS:
            raise ConfigError(
                "excitation.kind", f"must be one of {EXCITATION_KINDS}, got {self.kind!r}"
            )
        if self.kind == "impulse":
            check_range("excitation.impulse", self.impulse, 0.0, 1e3, lo_open=True, unit="N s")
        else:
            check_range("excitation.peak_force", self.peak_force, 0.0, 1e6, lo_open=True, unit="N")
            check_range("excitation.duration", self.duration, 0.0, 1e4, lo_open=True, unit="s")

    @property
    def force_end(self) -> float:
        """Time (s) after which no external force acts."""
        return 0.0 if self.kind == "impulse" else float(self.duration)


SETTLING_MODES = ("relative", "absolute")


@dataclass(frozen=True)
class Settling:
    """Settling criterion.

    ``mode="relative"``: the band is ``band`` times the peak |z1| (``band`` in (0, 1)).
    ``mode="absolute"``: the band is ``band`` metres.  The settling time is the
    earliest time after which |z1| stays within the band for ever (see
    ``docs/settling.md``).
    """

    mode: str = "relative"
    band: float = 0.02

    def __post_init__(self) -> None:
        if self.mode not in SETTLING_MODES:
            raise ConfigError(
                "settling.mode", f"must be one of {SETTLING_MODES}, got {self.mode!r}"
            )
        if self.mode == "relative":
            check_range("settling.band", self.band, 0.0, 1.0, lo_open=True, hi_open=True)
        else:
            check_range("settling.band", self.band, 0.0, lo_open=True, unit="m")


@dataclass(frozen=True)
class Solver:
    """Adaptive Dormand-Prince 5(4) settings.

    Parameters
    ----------
    t_max : float
        Longest simulated time, s.  A response not settled by then is reported as such.
    rtol, atol : float
        Relative and absolute local error tolerances.  ``atol`` is in the state's units
        (m and m/s) for a response whose reference velocity (the excitation's impulse
        over the platform mass) is 1 m/s; the engine scales it with that velocity
        (:func:`cdpr_tmd.engine.reference_velocity`).
    max_steps : int
        Cap on accepted + rejected steps per simulation; reaching it is a failure.
    """

    t_max: float = 1000.0
    rtol: float = 1e-7
    atol: float = 1e-10
    max_steps: int = 20_000_000

    def __post_init__(self) -> None:
        check_range("solver.t_max", self.t_max, 0.0, 1e7, lo_open=True, unit="s")
        check_range("solver.rtol", self.rtol, 1e-14, 0.1)
        check_range("solver.atol", self.atol, 0.0, 1.0, lo_open=True)
        if isinstance(self.max_steps, bool) or not isinstance(self.max_steps, (int, np.integer)):
            raise ConfigError("solver.max_steps", f"must be an integer, got {self.max_steps!r}")
        if self.max_steps < 10:
            raise ConfigError("solver.max_steps", f"must be >= 10, got {self.max_steps}")


MODEL_KINDS = ("nonlinear", "linear")
