"""Frozen parameter objects: cable laws, TMD, excitation, settling criterion, solver,
and the declaration of every physical configuration key.

All quantities are SI: metres, kilograms, seconds, newtons.  Each object checks
its own values on construction and raises :class:`~cdpr_tmd.errors.ConfigError`
naming the configuration key of the offending value and its allowed range.

Every physical parameter is declared once, as a :class:`Key` in
:data:`PARAMETER_KEYS` (type, unit, allowed range, one-line doc).  The objects here
and in :mod:`cdpr_tmd.model.case` / :mod:`cdpr_tmd.model.geometry` check their values
against those declarations, and :mod:`cdpr_tmd.config.keys` builds the TOML schema,
the key tables of the docs and the comments of ``paper.toml`` from the same entries
(plus the study-grid keys, which only the configuration knows).  The table lives in
``model`` because ``model`` may not import ``config``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from cdpr_tmd._util import shown
from cdpr_tmd.errors import ConfigError

# -- key declarations ---------------------------------------------------------------
NUMBER = "number"
INTEGER = "integer"
BOOL = "bool"
STRING = "string"
POINTS = "points"
NUMBER_OR_LIST = "number or list"
LAW = "law"
#: A search interval ``[lo, hi]``, or one number that fixes the value (``[optimize]``).
BOUNDS = "bounds"
#: A table keyed by configuration key, each value a distribution table
#: (``uncertainty.distributions``; checked by :mod:`cdpr_tmd.config.uncertainty`).
DISTRIBUTIONS = "distributions"
#: The value kinds a :class:`Key` may have (the values of ``cdpr_tmd.config.SCHEMA``).
KINDS = (NUMBER, INTEGER, BOOL, STRING, POINTS, NUMBER_OR_LIST, LAW, BOUNDS, DISTRIBUTIONS)

#: Largest |slope| (per metre) and |intercept| a cable law may have; with lengths up to a
#: few km (anchors within 1 km) every value stays finite, so the per-cable range check
#: (``cable.stiffness`` / ``cable.damping``) is what decides.
LAW_COEFFICIENT_MAX = 1e15
#: Largest length (m) of a point of a two-point cable law.
LAW_LENGTH_MAX = 1e4


def fmt_number(x: float) -> str:
    """A short text for a range bound: ``0``, ``0.1``, ``2000``, ``1e4``, ``1e-6``."""
    x = float(x)
    if x == int(x) and abs(x) < 1e4:
        return str(int(x))
    if 1e-3 <= abs(x) < 1e4:
        return f"{x:g}"
    mant, exp = f"{x:.12e}".split("e")
    mant = mant.rstrip("0").rstrip(".")
    return f"{mant}e{int(exp)}"


def interval_text(
    lo: float | None,
    hi: float | None,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
    *,
    integer: bool = False,
) -> str:
    """An interval as text, e.g. ``"(0, 1e4] kg"``; None bounds are infinite."""
    fmt = (lambda v: str(int(v))) if integer else fmt_number
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    lo_s = "-inf" if lo is None else fmt(lo)
    hi_s = "inf" if hi is None else fmt(hi)
    return f"{left}{lo_s}, {hi_s}{right}" + (f" {unit}" if unit else "")


def outside(
    v: float, lo: float | None, hi: float | None, lo_open: bool = False, hi_open: bool = False
) -> bool:
    """True if ``v`` lies outside the interval (None bounds are infinite)."""
    return (lo is not None and (v <= lo if lo_open else v < lo)) or (
        hi is not None and (v >= hi if hi_open else v > hi)
    )


@dataclass(frozen=True)
class Key:
    """The declaration of one configuration key: ``section.name``.

    Parameters
    ----------
    section, name : str
        The TOML table and key, e.g. ``"tmd"`` and ``"mass"``.
    kind : str
        One of :data:`KINDS`.  For :data:`POINTS`, :data:`NUMBER_OR_LIST`,
        :data:`LAW` and :data:`BOUNDS`, ``lo``/``hi`` bound each coordinate, each
        element, the law's value at every cable, and each end of the interval
        respectively.
    unit : str
        SI unit of the value (``""`` for dimensionless values, flags and names).
    lo, hi : float or None
        Allowed range (None: unbounded on that side).
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    doc : str
        What the key is, one short line (symbols as in the paper, e.g. ``m_a``).
    choices : tuple of str, or a callable returning one
        For :data:`STRING` keys, the accepted names (a callable for a list that grows,
        such as ``model.kind``: every registered model); see :meth:`options`.
    zero_ok : str
        When set, 0 is also accepted under this condition (e.g. ``"when tmd.enabled =
        false"``); the objects check the condition, the configuration tree accepts 0.
    """

    section: str
    name: str
    kind: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    doc: str = ""
    choices: tuple[str, ...] | Callable[[], tuple[str, ...]] = ()
    zero_ok: str = ""
    list_doc: str = ""

    def options(self) -> tuple[str, ...]:
        """The accepted names of a :data:`STRING` key, as of now."""
        return tuple(self.choices()) if callable(self.choices) else tuple(self.choices)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"{self.path}: unknown kind {self.kind!r}")

    @property
    def path(self) -> str:
        """The dotted key, e.g. ``"tmd.mass"``."""
        return f"{self.section}.{self.name}"

    def range_text(self) -> str:
        """The allowed interval with its unit, e.g. ``"[1e-6, 1e4] kg"`` ("" if unbounded)."""
        if self.lo is None and self.hi is None:
            return ""
        return interval_text(
            self.lo, self.hi, self.lo_open, self.hi_open, self.unit, integer=self.kind == INTEGER
        )

    def allowed(self) -> str:
        """What the key accepts, in words (used in messages, docs and ``paper.toml``)."""
        rng = self.range_text()
        zero = f" (or 0 {self.zero_ok})" if self.zero_ok else ""
        if self.kind == NUMBER:
            return f"in {rng}{zero}"
        if self.kind == INTEGER:
            return f"integer in {rng}"
        if self.kind == BOOL:
            return "true or false"
        if self.kind == STRING and not self.options():
            return "a string"
        if self.kind == STRING:
            return "one of " + ", ".join(f'"{c}"' for c in self.options())
        if self.kind == NUMBER_OR_LIST:
            per = self.list_doc or "one number for every cable or a list with one per cable"
            return f"in {rng}; {per}"
        if self.kind == POINTS:
            return f"a list of [x, y] points, each coordinate in {rng}"
        if self.kind == BOUNDS:
            return f"[lo, hi] with lo <= hi, each in {rng}; or one number in it (fixed)"
        if self.kind == DISTRIBUTIONS:
            return (
                'a table "section.key" = {kind = "normal" | "truncated_normal" | "uniform" | '
                '"loguniform" | "lognormal", ...} (docs/uncertainty.md)'
            )
        # LAW
        return (
            f"value in {rng} at every cable; a number, a preset name or a table "
            "{points = [[l1, v1], [l2, v2]]} or {slope = ..., intercept = ...}"
        )

    def comment(self) -> str:
        """The comment ``paper.toml`` carries on this key's line: ``doc: allowed``."""
        return f"{self.doc}: {self.allowed()}"

    def out_of_range(self, v: float) -> bool:
        """True if the finite number ``v`` lies outside the declared interval."""
        return outside(v, self.lo, self.hi, self.lo_open, self.hi_open)

    def check(self, value, *, allow_zero: bool = False, what: str = ""):
        """Return ``value`` (``float``, or ``int`` for integer keys) if it is allowed.

        Parameters
        ----------
        value : number
            The value to check.
        allow_zero : bool
            Accept 0 as well (the key's ``zero_ok`` condition holds).
        what : str
            Optional context for the message, e.g. ``" for cable 2 (length 0.9 m)"``.

        Raises
        ------
        ConfigError
            Naming :attr:`path` and the allowed range.
        """
        if self.kind == INTEGER:
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ConfigError(
                    self.path, f"must be an integer, got {type(value).__name__} {shown(value)}"
                )
            v = int(value)
            if self.out_of_range(v):
                raise ConfigError(
                    self.path, f"must be an integer in {self.range_text()}, got {shown(v)}"
                )
            return v
        if type(value) is float and math.isfinite(value):
            v = value  # the common case, without check_finite's conversions
        else:
            v = check_finite(self.path, value)
        if allow_zero and v == 0.0:
            return v
        if self.out_of_range(v):
            zero = f" (or 0 {self.zero_ok})" if self.zero_ok else ""
            raise ConfigError(self.path, f"must be in {self.range_text()}{zero}{what}, got {v!r}")
        return v


def _k(section: str, name: str, kind: str, unit: str = "", lo=None, hi=None, **kw) -> Key:
    return Key(section, name, kind, unit, lo, hi, **kw)


def model_kinds() -> tuple[str, ...]:
    """Every registered model (:mod:`cdpr_tmd.model.systems`): adding a model file adds
    its ``model.kind`` here."""
    from cdpr_tmd.model.systems import systems

    return tuple(systems())


MODEL_KINDS = ("nonlinear", "linear")  # the built-in ones; model_kinds() is the live list
TMD_KINDS = ("mechanical", "electromagnetic", "semi_active", "active")
#: The semi-active TMD's control laws (``tmd.control``, docs/semi_active.md).
SEMI_ACTIVE_CONTROLS = ("groundhook_on_off", "groundhook_continuous")
EXCITATION_KINDS = (
    "impulse", "half_sine", "rectangular", "harmonic", "sweep", "random", "record", "none",
)  # fmt: skip
#: The excitation kinds that act for a while and then stop (``excitation.duration``; a
#: record: its last time); ``harmonic`` stops too when ``duration > 0``.
LOAD_KINDS = ("harmonic", "sweep", "random", "record")
#: The kinds of ``[base]``, the motion of the frame out of the plane (``docs/loads.md``).
BASE_KINDS = ("none", "harmonic", "random", "record")
#: The string keys whose value is a file path (not one of a list of names).
FILE_KEYS = ("excitation.file", "base.file", "tmd.schedule")
#: How a sweep's frequency moves from ``frequency_start`` to ``frequency_end``.
CHIRP_KINDS = ("linear", "logarithmic")
SETTLING_MODES = ("relative", "absolute")

#: Every physical parameter of a case, in ``paper.toml`` order (ranges reasoned in
#: ``docs/parameters.md``).
PARAMETER_KEYS: tuple[Key, ...] = (
    _k("robot", "platform_mass", NUMBER, "kg", 1e-6, 1e4, doc="platform mass m_e"),
    _k("robot", "pretension", NUMBER_OR_LIST, "N", 0.0, 1e6, doc="cable pretension pt"),
    _k("robot", "air_damping", NUMBER, "N s/m", 0.0, 1e6, doc="air damping b_r (eq. 11)"),
    _k("robot", "rotational_damping", NUMBER, "N m s/rad", 0.0, 1e6,
       doc="rigid_body: air damping of the platform's rotation c_r (torque -c_r omega)"),
    _k("robot", "inertia", NUMBER_OR_LIST, "kg m^2", 0.0, 1e6,
       doc="rigid_body: platform principal moments of inertia about its centre",
       list_doc="0 for the thin uniform plate spanned by robot.platform_anchors "
       "(docs/rigid_body.md), or [I_x, I_y, I_z], each > 0, each at most the sum of the "
       "other two"),
    _k("robot", "frame_anchors", POINTS, "m", -1e3, 1e3,
       doc="cable exit points A_i on the frame, frame centre at the origin"),
    _k("robot", "platform_anchors", POINTS, "m", -1e3, 1e3,
       doc="cable attachment points B_i, relative to the platform centre"),
    _k("pose", "x", NUMBER, "m", -1e3, 1e3, doc="platform centre x"),
    _k("pose", "y", NUMBER, "m", -1e3, 1e3, doc="platform centre y"),
    _k("cable", "stiffness", LAW, "N/m", 0.0, 1e9, doc="cable stiffness k(l0) (eq. 1)"),
    _k("cable", "damping", LAW, "N s/m", 0.0, 1e6, doc="cable damping b(l0) (eq. 2, corrected)"),
    _k("tmd", "enabled", BOOL, doc="TMD present (false: eq. 12, one degree of freedom)"),
    _k("tmd", "mass", NUMBER, "kg", 1e-6, 1e4, doc="TMD mass m_a",
       zero_ok="when tmd.enabled = false"),
    _k("tmd", "stiffness", NUMBER, "N/m", 0.0, 1e8, doc="TMD stiffness k_a"),
    _k("tmd", "damping", NUMBER, "N s/m", 0.0, 1e6,
       doc="TMD damping b_a (the parasitic mechanical damping of an electromagnetic TMD)"),
    _k("tmd", "position", NUMBER_OR_LIST, "m", -1e3, 1e3,
       doc="rigid_body: where the TMD acts on the platform, relative to its centre",
       list_doc="[x, y] inside the platform (the hull of robot.platform_anchors); other "
       "models take only the centre [0, 0]"),
    _k("tmd", "kind", STRING, doc="TMD damper: mechanical (viscous b_a), electromagnetic (a "
       "coil in a magnet's field, docs/electromagnetic.md), semi_active (a controlled damper) "
       "or active (an actuator; docs/semi_active.md)", choices=TMD_KINDS),
    _k("tmd", "force_constant", NUMBER, "N/A", 0.0, 1e4,
       doc="electromagnetic TMD: force constant K (= back-EMF constant, V s/m)"),
    _k("tmd", "coil_resistance", NUMBER, "ohm", 0.0, 1e6,
       doc="electromagnetic TMD: coil resistance R_c (R_c + R_l > 0)"),
    _k("tmd", "load_resistance", NUMBER, "ohm", 0.0, 1e9,
       doc="electromagnetic TMD: load (harvesting) resistance R_l (R_c + R_l > 0)"),
    _k("tmd", "inductance", NUMBER, "H", 0.0, 1e3,
       doc="electromagnetic TMD: coil inductance L (0: the current is algebraic)"),
    _k("tmd", "friction", NUMBER, "N", 0.0, 1e4,
       doc="Coulomb friction force F_c on the TMD guide (mechanical or electromagnetic TMD; "
       "> 0 runs the nonlinear_em model)"),
    _k("tmd", "friction_velocity", NUMBER, "m/s", 1e-9, 1e3,
       doc="electromagnetic TMD: friction regularisation velocity v_eps, F_c v / sqrt(v^2 + "
       "v_eps^2)"),
    _k("tmd", "damping_min", NUMBER, "N s/m", 0.0, 1e6,
       doc="semi-active TMD: smallest damping b_min of its controlled damper (<= damping_max)"),
    _k("tmd", "damping_max", NUMBER, "N s/m", 0.0, 1e6,
       doc="semi-active TMD: largest damping b_max of its controlled damper"),
    _k("tmd", "control", STRING, doc="semi-active TMD: groundhook_on_off (b_max when v1 (v1 - "
       "v2) > 0, else b_min) or groundhook_continuous (the force gain v1, clipped to the "
       "damper's range; docs/semi_active.md)", choices=SEMI_ACTIVE_CONTROLS),
    _k("tmd", "gain", NUMBER, "N s/m", 0.0, 1e6,
       doc="semi-active groundhook_continuous and active TMD: gain g of the force g v1"),
    _k("tmd", "force_limit", NUMBER, "N", 0.0, 1e6,
       doc="active TMD: largest actuator force |F| (the force is -g v1 on the platform, "
       "clipped)"),
    _k("tmd", "switch_velocity", NUMBER, "m/s", 1e-9, 1e3,
       doc="semi-active TMD: smoothing velocity v_s of the switching law (docs/semi_active.md)"),
    _k("tmd", "schedule", STRING,
       doc='pose-scheduled TMD: CSV lookup table of x_m, y_m and stiffness_N_per_m, '
       'damping_N_s_per_m or load_resistance_ohm, interpolated bilinearly at the pose '
       '(docs/adaptive.md; "": none)'),
    _k("excitation", "kind", STRING, doc="excitation", choices=EXCITATION_KINDS),
    _k("excitation", "impulse", NUMBER, "N s", 1e-9, 1e4,
       doc="impulse J at t = 0 (initial velocity J / m_e)", zero_ok="for the pulse kinds"),
    _k("excitation", "peak_force", NUMBER, "N", 1e-9, 1e6, doc="pulse peak force",
       zero_ok='for kind "impulse"'),
    _k("excitation", "duration", NUMBER, "s", 1e-6, 1e4,
       doc="pulse, sweep or random load duration; harmonic: how long it acts (0: until "
       "solver.t_max)", zero_ok='for kinds "impulse", "harmonic", "record", "none"'),
    _k("excitation", "amplitude", NUMBER, "N", 1e-9, 1e6,
       doc="harmonic / sweep: force amplitude F", zero_ok="for the other kinds"),
    _k("excitation", "frequency", NUMBER, "Hz", 1e-6, 1e4, doc="harmonic: frequency f",
       zero_ok="for the other kinds"),
    _k("excitation", "phase", NUMBER, "rad", -1e3, 1e3,
       doc="harmonic / sweep: phase phi of F sin(phase(t) + phi)"),
    _k("excitation", "frequency_start", NUMBER, "Hz", 1e-6, 1e4,
       doc="sweep: frequency at t = 0", zero_ok="for the other kinds"),
    _k("excitation", "frequency_end", NUMBER, "Hz", 1e-6, 1e4,
       doc="sweep: frequency at t = duration", zero_ok="for the other kinds"),
    _k("excitation", "chirp", STRING, doc="sweep: the frequency moves linearly or "
       "logarithmically (exponentially) in time", choices=CHIRP_KINDS),
    _k("excitation", "rms", NUMBER, "N", 1e-9, 1e6,
       doc="random: root mean square of the band-limited Gaussian force",
       zero_ok="for the other kinds"),
    _k("excitation", "frequency_low", NUMBER, "Hz", 1e-6, 1e4,
       doc="random: lower edge of the flat force spectrum", zero_ok="for the other kinds"),
    _k("excitation", "frequency_high", NUMBER, "Hz", 1e-6, 1e4,
       doc="random: upper edge of the flat force spectrum", zero_ok="for the other kinds"),
    _k("excitation", "seed", INTEGER, "", 0, 2**63 - 1,
       doc="random: seed of the record (numpy's default Generator)"),
    _k("excitation", "file", STRING,
       doc='record: CSV file of time (s) and force (N) rows ("" for the other kinds)'),
    _k("excitation", "transient", NUMBER, "s", 0.0, 1e7,
       doc="forced responses: the response metrics start after this time"),
    _k("excitation", "measure_cycles", INTEGER, "", 1, 1_000_000,
       doc="harmonic: the steady amplitude is measured over the last measure_cycles periods"),
    _k("base", "kind", STRING, doc="motion z_b(t) of the frame (the cable anchors) out of the "
       "plane (docs/loads.md)", choices=BASE_KINDS),
    _k("base", "amplitude", NUMBER, "m", 1e-12, 10.0,
       doc="harmonic: amplitude Z of z_b = Z sin(2 pi f t)", zero_ok="for the other kinds"),
    _k("base", "frequency", NUMBER, "Hz", 1e-6, 1e4, doc="harmonic: frequency f",
       zero_ok="for the other kinds"),
    _k("base", "rms", NUMBER, "m", 1e-12, 10.0,
       doc="random: root mean square of the band-limited Gaussian z_b",
       zero_ok="for the other kinds"),
    _k("base", "frequency_low", NUMBER, "Hz", 1e-6, 1e4,
       doc="random: lower edge of the flat spectrum of z_b", zero_ok="for the other kinds"),
    _k("base", "frequency_high", NUMBER, "Hz", 1e-6, 1e4,
       doc="random: upper edge of the flat spectrum of z_b", zero_ok="for the other kinds"),
    _k("base", "duration", NUMBER, "s", 1e-6, 1e4,
       doc="random: duration; harmonic: how long the frame moves (0: until solver.t_max)",
       zero_ok='for kinds "none", "harmonic", "record"'),
    _k("base", "seed", INTEGER, "", 0, 2**63 - 1,
       doc="random: seed of the record (numpy's default Generator)"),
    _k("base", "file", STRING,
       doc='record: CSV file of time (s) and z_b (m) rows ("" for the other kinds)'),
    _k("settling", "mode", STRING, doc="settling band: relative (a fraction of the peak |z1|) "
       "or absolute (m)", choices=SETTLING_MODES),
    _k("settling", "band", NUMBER, "", 0.0, 1e3, lo_open=True,
       doc="settling band: a fraction of the peak |z1|, < 1, in relative mode; m in absolute "
       "mode"),
    _k("solver", "t_max", NUMBER, "s", 0.0, 1e7, lo_open=True, doc="longest simulated time"),
    _k("solver", "rtol", NUMBER, "", 1e-14, 0.1, doc="relative error tolerance"),
    _k("solver", "atol", NUMBER, "", 0.0, 1.0, lo_open=True,
       doc="absolute error tolerance, m and m/s at a reference velocity J / m_e of 1 m/s "
       "(scaled with it)"),
    _k("solver", "max_steps", INTEGER, "", 10, 1_000_000_000,
       doc="accepted + rejected steps per simulation before it fails"),
    _k("model", "kind", STRING, doc="equations: nonlinear (eqs. 17-18), linear (eqs. 15-16) or "
       "translational_3dof (x, y, z platform, docs/platform_3dof.md), rigid_body (6-DOF "
       "platform, docs/rigid_body.md); nonlinear_em is nonlinear "
       "with the electromagnetic TMD's states and energy accounts (chosen by tmd.kind = "
       "electromagnetic), nonlinear_<n>tmd with n TMD slots (chosen by [[tmd]])",
       choices=model_kinds),
    _k("tension", "minimum", NUMBER, "N", 0.0, 1e6,
       doc="translational_3dof: smallest cable tension of the in-plane static equilibrium "
       "(closed-form distribution around robot.pretension)"),
)  # fmt: skip

#: :data:`PARAMETER_KEYS` by dotted key.
PARAMETERS: dict[str, Key] = {k.path: k for k in PARAMETER_KEYS}


def check_finite(key: str, value: float) -> float:
    """Return ``float(value)`` or raise if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(key, f"must be a number, got {type(value).__name__} {shown(value)}")
    try:
        v = float(value)
    except OverflowError:
        raise ConfigError(key, f"must be a finite number, got an integer of {len(str(value))} "
                          "digits") from None  # fmt: skip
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
    if outside(v, lo, hi, lo_open, hi_open):
        rng = interval_text(lo, hi, lo_open, hi_open, unit)
        raise ConfigError(key, f"must be in {rng}, got {v!r}")
    return v


@dataclass(frozen=True)
class LinearLaw:
    """A cable property linear in the cable rest length: ``value = slope * l0 + intercept``.

    This is eq. (1) (stiffness, ``c1 l0 + c2``) and the corrected eq. (2)
    (damping, ``c3 l0 + c4``; the paper prints ``c4 l0 + c4``, see ERRATA).

    Parameters
    ----------
    slope : float
        Change of the property per metre of rest length (N/m per m, or N s/m per m),
        finite, ``|slope| <= LAW_COEFFICIENT_MAX``.
    intercept : float
        Value extrapolated to zero length (N/m, or N s/m), finite, likewise bounded.
    name : str
        Label used in reports (e.g. ``"two-point (0.05 m, 30000) - (1 m, 5000)"``).
    key : str
        Configuration key named in errors (``"cable.stiffness"`` or ``"cable.damping"``);
        not part of the law's identity (ignored by ``==``).  The values at the cables
        are range-checked by :class:`~cdpr_tmd.model.case.Case`, which knows the pose.
    """

    slope: float
    intercept: float
    name: str = ""
    key: str = field(default="cable law", compare=False, repr=False)

    def __post_init__(self) -> None:
        for part in ("slope", "intercept"):
            v = check_range(
                f"{self.key}.{part}",
                getattr(self, part),
                -LAW_COEFFICIENT_MAX,
                LAW_COEFFICIENT_MAX,
            )
            object.__setattr__(self, part, v)

    @classmethod
    def constant(cls, value: float, name: str = "", key: str = "cable law") -> LinearLaw:
        """A length-independent law."""
        v = check_finite(key, value)
        return cls(0.0, v, name or f"constant {v:g}", key=key)

    @classmethod
    def from_points(
        cls, p1: tuple[float, float], p2: tuple[float, float], key: str = "cable law"
    ) -> LinearLaw:
        """The line through two points ``(length m, value)``, as the paper defines c1..c4.

        Lengths must lie in [0, ``LAW_LENGTH_MAX``] m and differ; values are finite with
        ``|value| <= LAW_COEFFICIENT_MAX``.
        """
        (l1, v1), (l2, v2) = p1, p2
        l1, l2 = (check_range(f"{key}.points", v, 0.0, LAW_LENGTH_MAX, unit="m") for v in (l1, l2))
        v1, v2 = (
            check_range(f"{key}.points", v, -LAW_COEFFICIENT_MAX, LAW_COEFFICIENT_MAX)
            for v in (v1, v2)
        )
        if l1 == l2:
            raise ConfigError(key, f"the two points need different lengths, got {l1} and {l2}")
        slope = (v2 - v1) / (l2 - l1)
        if (
            not abs(slope) <= LAW_COEFFICIENT_MAX
            or not abs(v1 - slope * l1) <= LAW_COEFFICIENT_MAX
        ):
            raise ConfigError(
                key,
                f"the line through ({l1:g} m, {v1:g}) and ({l2:g} m, {v2:g}) has slope "
                f"{slope:g} per m; slope and intercept must be within "
                f"+-{fmt_number(LAW_COEFFICIENT_MAX)} (are the lengths too close?)",
            )
        return cls(
            slope,
            v1 - slope * l1,
            f"two-point ({l1:g} m, {v1:g}) - ({l2:g} m, {v2:g})",
            key=key,
        )

    def __call__(self, length: np.ndarray | float) -> np.ndarray:
        """Evaluate the law at rest length(s) ``length`` (m); returns an array."""
        return self.slope * np.asarray(length, dtype=float) + self.intercept

    def describe(self) -> str:
        return self.name or f"{self.slope:g} * l0 + {self.intercept:g}"


#: Paper, Section III: stiffness through (0.05 m, 30000 N/m) and (1 m, 5000 N/m).
PAPER_STIFFNESS_LAW = LinearLaw.from_points((0.05, 30000.0), (1.0, 5000.0), "cable.stiffness")
#: Paper, Section III: damping through (0.05 m, 0.2 N s/m) and (1 m, 1 N s/m).
PAPER_DAMPING_LAW = LinearLaw.from_points((0.05, 0.2), (1.0, 1.0), "cable.damping")
#: Paper, Table I constants (disagree with the two-point laws, see ERRATA).
TABLE_I_STIFFNESS = LinearLaw.constant(12840.0, "Table I constant 12840 N/m", "cable.stiffness")
TABLE_I_DAMPING = LinearLaw.constant(0.7148, "Table I constant 0.7148 N s/m", "cable.damping")

#: Named presets accepted by ``cable.stiffness`` / ``cable.damping`` as a string.
STIFFNESS_PRESETS = {"paper_two_point": PAPER_STIFFNESS_LAW, "table_I": TABLE_I_STIFFNESS}
DAMPING_PRESETS = {"paper_two_point": PAPER_DAMPING_LAW, "table_I": TABLE_I_DAMPING}


def check_choice(key: str, value: str) -> str:
    """Return ``value`` if it is one of the declared choices of the string key ``key``."""
    k = PARAMETERS[key]
    if not isinstance(value, str) or value not in k.options():
        raise ConfigError(key, f"must be {k.allowed()}, got {value!r}")
    return value


@dataclass(frozen=True)
class TMD:
    """A tuned mass damper on the platform (eqs. 17-18): mechanical (a linear spring and
    a viscous damper) or electromagnetic (``docs/electromagnetic.md``).

    Parameters
    ----------
    mass : float
        m_a, kg, in [1e-6, 1e4] (0 is allowed when disabled).
    stiffness : float
        k_a, N/m, in [0, 1e8].
    damping : float
        b_a, N s/m, in [0, 1e6]: the damper of a mechanical TMD; the parasitic
        mechanical damping of an electromagnetic one.
    enabled : bool
        When False the model has a single degree of freedom (eq. 12).
    kind : {"mechanical", "electromagnetic", "semi_active", "active"}
        ``"electromagnetic"``: a coil moving in a magnet's field damps the relative
        motion through the current it drives in the resistances ``R_c + R_l``;
        ``"semi_active"``: a controlled damper in ``[damping_min, damping_max]``
        instead of ``b_a``; ``"active"``: an actuator between platform and TMD mass
        besides the spring and ``b_a`` (``docs/semi_active.md``).
    force_constant : float
        K, N/A (equal to the back-EMF constant in V s/m), in [0, 1e4].
    coil_resistance, load_resistance : float
        R_c and R_l, ohm, in [0, 1e6] and [0, 1e9], with ``R_c + R_l > 0``.
    inductance : float
        L, H, in [0, 1e3]; 0: the current is algebraic, ``i = K (v1 - v2) / (R_c + R_l)``.
    friction : float
        F_c, N, in [0, 1e4]: Coulomb friction on the TMD's guide (a mechanical or an
        electromagnetic TMD; > 0 runs the ``nonlinear_em`` model).
    friction_velocity : float
        v_eps, m/s, in [1e-9, 1e3]: the friction force is the regularised
        ``F_c v / sqrt(v^2 + v_eps^2)`` of the relative velocity ``v``.
    position : (float, float)
        Where the TMD acts on the platform, m, relative to the platform centre in the
        platform's frame (``tmd.position``, default the centre).  Only the
        ``rigid_body`` model takes another point (:class:`~cdpr_tmd.model.case.Case`
        checks that it lies on the platform).
    damping_min, damping_max : float
        b_min <= b_max, N s/m, in [0, 1e6]: the range of a semi-active TMD's damper.
    control : {"groundhook_on_off", "groundhook_continuous"}
        A semi-active TMD's law (``docs/semi_active.md``).
    gain : float
        g, N s/m, in [0, 1e6]: the groundhook force ``g v1`` (semi-active continuous) or
        the active force ``-g v1`` on the platform.
    force_limit : float
        An active TMD's largest force, N, in [0, 1e6].
    switch_velocity : float
        v_s, m/s, in [1e-9, 1e3]: the semi-active laws' smoothing.
    schedule : str
        ``tmd.schedule``: a CSV lookup table (:mod:`cdpr_tmd.model.schedule`,
        ``docs/adaptive.md``) whose values (stiffness, damping, load resistance)
        :class:`~cdpr_tmd.model.case.Case` sets at its pose; ``""``: none.  Not in
        the ``repr`` (a study key adds the table's digest).

    Notes
    -----
    The electromagnetic values are checked whatever the kind (they have defaults) but
    used only when ``kind = "electromagnetic"``; a mechanical TMD is exactly the paper's.
    """

    mass: float = 0.057
    stiffness: float = 22.6
    damping: float = 0.25
    enabled: bool = True
    kind: str = "mechanical"
    force_constant: float = 2.0
    coil_resistance: float = 4.0
    load_resistance: float = 10.0
    inductance: float = 0.0
    friction: float = 0.0
    friction_velocity: float = 1e-5
    position: tuple[float, float] = (0.0, 0.0)
    schedule: str = field(default="", repr=False)
    damping_min: float = 0.1
    damping_max: float = 0.5
    control: str = "groundhook_on_off"
    gain: float = 0.3
    force_limit: float = 1.0
    switch_velocity: float = 1e-4

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, (bool, np.bool_)):
            raise ConfigError("tmd.enabled", f"must be true or false, got {self.enabled!r}")
        if not isinstance(self.schedule, str):
            raise ConfigError("tmd.schedule", f"must be a file name, got {self.schedule!r}")
        pos = self.position
        if np.ndim(pos) != 1 or len(pos) != 2:
            raise ConfigError("tmd.position", f"must be a list [x, y] (m), got {pos!r}")
        pos = tuple(PARAMETERS["tmd.position"].check(v) for v in pos)
        object.__setattr__(self, "position", pos)
        PARAMETERS["tmd.mass"].check(self.mass, allow_zero=not self.enabled)
        PARAMETERS["tmd.stiffness"].check(self.stiffness)
        PARAMETERS["tmd.damping"].check(self.damping)
        check_choice("tmd.kind", self.kind)
        for name in (*EM_FIELDS, *CONTROL_FIELDS):
            if name != "control":
                PARAMETERS[f"tmd.{name}"].check(getattr(self, name))
        check_choice("tmd.control", self.control)
        if self.damping_min > self.damping_max:
            raise ConfigError(
                "tmd.damping_min",
                f"must be <= tmd.damping_max ({self.damping_max!r} N s/m), got "
                f"{self.damping_min!r} N s/m",
            )
        if self.coil_resistance + self.load_resistance <= 0.0:
            raise ConfigError(
                "tmd.load_resistance",
                "tmd.coil_resistance + tmd.load_resistance must be > 0 ohm (the coil's "
                f"circuit), got {self.coil_resistance!r} + {self.load_resistance!r}",
            )

    @property
    def electromagnetic(self) -> bool:
        """True for an enabled electromagnetic TMD."""
        return bool(self.enabled) and self.kind == "electromagnetic"

    @property
    def coil_damping(self) -> float:
        """The coil's viscous damping with an algebraic current, ``K^2 / (R_c + R_l)``,
        N s/m (0 for a mechanical TMD)."""
        if self.kind != "electromagnetic":
            return 0.0
        return self.force_constant**2 / (self.coil_resistance + self.load_resistance)

    @property
    def equivalent_damping(self) -> float:
        """The viscous damping of the equivalent mechanical TMD, N s/m: ``b_a`` for a
        mechanical one, ``b_a + K^2 / (R_c + R_l)`` for an electromagnetic one (exact
        when ``inductance = 0`` and ``friction = 0``)."""
        return self.damping + self.coil_damping


#: The semi-active and active TMDs' fields (key ``tmd.<name>``).
CONTROL_FIELDS = ("damping_min", "damping_max", "control", "gain", "force_limit",
                  "switch_velocity")  # fmt: skip

#: The electromagnetic TMD's fields (key ``tmd.<name>``).
EM_FIELDS = (
    "force_constant",
    "coil_resistance",
    "load_resistance",
    "inductance",
    "friction",
    "friction_velocity",
)


@dataclass(frozen=True)
class Excitation:
    """What sets the platform in motion (``docs/loads.md``).

    ``kind="impulse"``: an ideal impulse ``impulse`` (N s) at t = 0, i.e. initial
    platform velocity ``impulse / platform_mass``.  ``kind="half_sine"``: a force
    ``peak_force * sin(pi t / duration)`` for ``0 <= t <= duration``.
    ``kind="rectangular"``: a constant force ``peak_force`` for ``0 <= t <= duration``.
    ``kind="harmonic"``: ``amplitude * sin(2 pi frequency t + phase)`` (N) for
    ``0 <= t <= duration``, or until ``solver.t_max`` when ``duration = 0``.
    ``kind="sweep"``: ``amplitude * sin(phase(t) + phase)``, the frequency moving from
    ``frequency_start`` to ``frequency_end`` (Hz) over ``duration`` (s), linearly or
    logarithmically in time (``chirp``).  ``kind="random"``: a band-limited Gaussian
    force of root mean square ``rms`` (N), flat spectrum between ``frequency_low`` and
    ``frequency_high`` (Hz), over ``duration`` (s), from ``seed``
    (:func:`cdpr_tmd.model.loads.random_record`).  ``kind="record"``: the force of the
    CSV ``file`` (time s, force N), interpolated linearly.  ``kind="none"``: no force.
    Every kind but the impulse starts from rest.  Every value is checked against its
    declared range (:data:`PARAMETERS`); the values the kind does not use may also be
    0.  What depends on the solver (a load past ``solver.t_max``, a frequency too high
    for the step budget) and the record file are checked by
    :func:`cdpr_tmd.model.loads.check_load` (``Case`` calls it).

    ``transient`` (s) and ``measure_cycles`` only say how a forced response is measured
    (:mod:`cdpr_tmd.model.loads`), not what acts.
    """

    kind: str = "impulse"
    impulse: float = 1.0
    peak_force: float = 0.0
    duration: float = 0.0
    amplitude: float = 0.0
    frequency: float = 0.0
    phase: float = 0.0
    frequency_start: float = 0.0
    frequency_end: float = 0.0
    chirp: str = "linear"
    rms: float = 0.0
    frequency_low: float = 0.0
    frequency_high: float = 0.0
    seed: int = 0
    file: str = ""
    transient: float = 0.0
    measure_cycles: int = 10

    #: The configuration section its keys are in (:class:`Base` shares the loads' code).
    section: ClassVar[str] = "excitation"

    def __post_init__(self) -> None:
        check_choice("excitation.kind", self.kind)
        check_choice("excitation.chirp", self.chirp)
        kind = self.kind
        P = PARAMETERS
        P["excitation.impulse"].check(self.impulse, allow_zero=kind != "impulse")
        pulse = kind in ("half_sine", "rectangular")
        P["excitation.peak_force"].check(self.peak_force, allow_zero=not pulse)
        needs_duration = pulse or kind in ("sweep", "random")
        P["excitation.duration"].check(self.duration, allow_zero=not needs_duration)
        P["excitation.amplitude"].check(
            self.amplitude, allow_zero=kind not in ("harmonic", "sweep")
        )
        P["excitation.frequency"].check(self.frequency, allow_zero=kind != "harmonic")
        P["excitation.phase"].check(self.phase)
        for name in ("frequency_start", "frequency_end"):
            P[f"excitation.{name}"].check(getattr(self, name), allow_zero=kind != "sweep")
        P["excitation.transient"].check(self.transient)
        object.__setattr__(
            self, "measure_cycles", P["excitation.measure_cycles"].check(self.measure_cycles)
        )
        _check_tables(self, "force (N)")

    @property
    def force_end(self) -> float:
        """Time (s) after which no external force acts (inf: a harmonic force with
        ``duration = 0`` acts until ``solver.t_max``; NaN for a record, whose end is its
        file's last time: :func:`cdpr_tmd.model.loads.load_end`)."""
        return _end(self.kind, self.duration)


def _end(kind: str, duration: float) -> float:
    """When a load of ``kind`` ends (s): 0 for the impulse and ``none``, inf for a
    harmonic of ``duration`` 0, NaN for a record (its file's last time), else
    ``duration``."""
    if kind in ("impulse", "none"):
        return 0.0
    if kind == "harmonic" and duration == 0.0:
        return math.inf
    if kind == "record":
        return math.nan
    return float(duration)


def _check_tables(load, quantity: str) -> None:
    """The keys an :class:`Excitation` and a :class:`Base` share, checked under their
    ``section``: the random record's band and seed, the record's file (a CSV of time
    (s), ``quantity`` rows)."""
    sec, kind, P = load.section, load.kind, PARAMETERS
    for name in ("rms", "frequency_low", "frequency_high"):
        P[f"{sec}.{name}"].check(getattr(load, name), allow_zero=kind != "random")
    object.__setattr__(load, "seed", P[f"{sec}.seed"].check(load.seed))
    if not isinstance(load.file, str):
        raise ConfigError(f"{sec}.file", f"must be a string, got {load.file!r}")
    if kind == "random" and load.frequency_low >= load.frequency_high:
        raise ConfigError(
            f"{sec}.frequency_low",
            f"must be below {sec}.frequency_high ({load.frequency_high!r} Hz), got "
            f"{load.frequency_low!r} Hz",
        )
    if kind == "record" and not load.file:
        raise ConfigError(
            f"{sec}.file", f'kind "record" needs a CSV file of time (s), {quantity} rows'
        )


@dataclass(frozen=True)
class Base:
    """The motion z_b(t) (m) of the frame out of the plane: the cable anchors move with
    it, so the cables pull on ``z1 - z_b`` (and their dampers on ``v1 - dz_b/dt``); the
    air damping stays on the platform's absolute velocity (``docs/loads.md``).

    ``kind="none"``: a fixed frame.  ``kind="harmonic"``: ``z_b = amplitude sin(2 pi
    frequency t)`` (m) for ``0 <= t <= duration``, or until ``solver.t_max`` when
    ``duration = 0``.  ``kind="random"``: a band-limited Gaussian z_b of root mean square
    ``rms`` (m), flat spectrum between ``frequency_low`` and ``frequency_high`` (Hz),
    over ``duration`` (s), from ``seed`` (the force's record,
    :func:`cdpr_tmd.model.loads.random_record`).  ``kind="record"``: z_b of the CSV
    ``file`` (time s, z_b m), interpolated linearly.  After its end z_b = 0.  The
    attribute names are the excitation's, so the loads' code
    (:mod:`cdpr_tmd.model.loads`) serves both; :attr:`section` names the keys.
    """

    kind: str = "none"
    amplitude: float = 0.0
    frequency: float = 0.0
    rms: float = 0.0
    frequency_low: float = 0.0
    frequency_high: float = 0.0
    duration: float = 0.0
    seed: int = 0
    file: str = ""

    #: The configuration section its keys are in.
    section: ClassVar[str] = "base"
    #: The harmonic's phase (rad): z_b starts at 0.
    phase: ClassVar[float] = 0.0
    chirp: ClassVar[str] = "linear"

    def __post_init__(self) -> None:
        check_choice("base.kind", self.kind)
        kind = self.kind
        P = PARAMETERS
        P["base.amplitude"].check(self.amplitude, allow_zero=kind != "harmonic")
        P["base.frequency"].check(self.frequency, allow_zero=kind != "harmonic")
        P["base.duration"].check(self.duration, allow_zero=kind != "random")
        _check_tables(self, "z_b (m)")

    @property
    def active(self) -> bool:
        """Whether the frame moves at all."""
        return self.kind != "none"

    @property
    def force_end(self) -> float:
        """Time (s) after which the frame is still (inf: a harmonic motion with
        ``duration = 0``; NaN for a record: :func:`cdpr_tmd.model.loads.load_end`)."""
        return _end(self.kind, self.duration)


@dataclass(frozen=True)
class Settling:
    """Settling criterion.

    ``mode="relative"``: the band is ``band`` times the peak |z1| (``band`` in (0, 1)).
    ``mode="absolute"``: the band is ``band`` metres, in (0, 1e3].  The settling time is
    the earliest time after which |z1| stays within the band for ever (see
    ``docs/settling.md``).
    """

    mode: str = "relative"
    band: float = 0.02

    def __post_init__(self) -> None:
        check_choice("settling.mode", self.mode)
        key = PARAMETERS["settling.band"]
        if self.mode == "relative":
            v = check_finite(key.path, self.band)
            if not 0.0 < v < 1.0:
                raise ConfigError(
                    key.path,
                    f"must be in (0, 1) in relative mode (a fraction of the peak |z1|), got {v!r}",
                )
        else:
            v = check_finite(key.path, self.band)
            if key.out_of_range(v):
                raise ConfigError(
                    key.path, f"must be in {key.range_text()} m in absolute mode, got {v!r}"
                )


@dataclass(frozen=True)
class Solver:
    """Adaptive Dormand-Prince 5(4) settings.

    Parameters
    ----------
    t_max : float
        Longest simulated time, s, in (0, 1e7].  A response not settled by then is
        reported as such.
    rtol, atol : float
        Relative and absolute local error tolerances, rtol in [1e-14, 0.1], atol in
        (0, 1].  ``atol`` is in the state's units (m and m/s) for a response whose
        reference velocity (the excitation's impulse over the platform mass) is 1 m/s;
        the engine scales it with that velocity
        (:func:`cdpr_tmd.numerics.engine.reference_velocity`).
    max_steps : int
        Cap on accepted + rejected steps per simulation, in [10, 1e9]; reaching it is a
        failure.
    """

    t_max: float = 1000.0
    rtol: float = 1e-7
    atol: float = 1e-10
    max_steps: int = 20_000_000

    def __post_init__(self) -> None:
        for name in ("t_max", "rtol", "atol", "max_steps"):
            PARAMETERS[f"solver.{name}"].check(getattr(self, name))
