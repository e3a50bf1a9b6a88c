"""A simulation case: one robot at one pose, its cables, a TMD, an excitation,
the settling criterion and the solver settings.

A :class:`Case` is immutable; derive variants with :meth:`Case.replace`,
:meth:`Case.at_pose` and :meth:`Case.with_tmd`.  ``Case.paper()`` is the paper's
case with the documented choices for what the paper leaves out (see
``docs/parameters.md``); :func:`cdpr_tmd.config.load_case` builds one from TOML.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.cables import CableSet
from cdpr_tmd.model.geometry import PlanarCDPR
from cdpr_tmd.model.loads import check_load
from cdpr_tmd.model.params import (
    CONTROL_FIELDS,
    EM_FIELDS,
    MODEL_KINDS,
    PAPER_DAMPING_LAW,
    PAPER_STIFFNESS_LAW,
    PARAMETERS,
    TMD,
    Base,
    Excitation,
    LinearLaw,
    Settling,
    Solver,
    check_choice,
    check_finite,
)
from cdpr_tmd.model.schedule import scheduled_tmd

#: Air damping b_r (N s/m) of the built-in case; see docs/parameters.md for how it was chosen.
DEFAULT_AIR_DAMPING = 0.048
#: Impulse (N s) of the built-in case; see docs/parameters.md.
DEFAULT_IMPULSE = 1.0
#: TMD damping b_a (N s/m) of the built-in case; see docs/parameters.md.
DEFAULT_TMD_DAMPING = 0.25
#: Smallest cable tension (N) of the 3-DOF model's static equilibrium; docs/platform_3dof.md.
DEFAULT_TENSION_MIN = 5.0

#: Most TMDs one case may carry (``[[tmd]]``); which model carries how many is each
#: model's own declaration (``System.max_tmds``, ``docs/several_tmds.md``).
MAX_TMDS = 3

#: The configuration key (or section) each non-scalar field of a Case comes from.
_FIELD_KEYS = {
    "robot": "robot.frame_anchors",
    "stiffness": "cable.stiffness",
    "damping": "cable.damping",
    "tmd": "tmd",
    "excitation": "excitation",
    "base": "base",
    "settling": "settling",
    "solver": "solver",
}

#: Units (SI) of the derived quantities :meth:`Case.describe` reports.
_DERIVED_UNITS = {
    "rest_lengths": "m",
    "cable_stiffness": PARAMETERS["cable.stiffness"].unit,
    "cable_damping": PARAMETERS["cable.damping"].unit,
    "linear_stiffness": "N/m",
    "natural_frequency": "rad/s",
    "mass_ratio": "",
}


@dataclass(frozen=True)
class Case:
    """Everything one simulation needs.

    Every value is checked on construction against its declared range
    (:data:`~cdpr_tmd.model.params.PARAMETERS`, listed in ``docs/parameters.md``); a bad
    one raises :class:`~cdpr_tmd.errors.ConfigError` naming its configuration key.

    Parameters
    ----------
    robot : PlanarCDPR
        Frame and platform anchor points.
    platform_mass : float
        m_e, kg, in [1e-6, 1e4].
    pretension : float or tuple of float
        pt per cable, N, in [0, 1e6] (a scalar applies to every cable).
    air_damping : float
        b_r, N s/m, in [0, 1e6] (eq. 11).
    x, y : float
        Platform pose, m, frame centre at the origin (the platform must stay in the frame).
    stiffness, damping : LinearLaw
        k(l0) in N/m and b(l0) in N s/m (eqs. 1-2); their values at the pose's rest
        lengths must lie in [0, 1e9] N/m and [0, 1e6] N s/m.
    tmd : TMD
    excitation : Excitation
    settling : Settling
    solver : Solver
    model : str
        A registered ``model.kind``: ``"nonlinear"`` (eqs. 17-18), ``"linear"`` (their
        linearisation 15-16 about z = 0) or ``"translational_3dof"`` (the platform moving
        in x, y and z, ``docs/platform_3dof.md``) (any registered model,
        :mod:`cdpr_tmd.model.systems`).  The model that runs is :attr:`system_kind`: an
        electromagnetic TMD runs ``"nonlinear_em"``.
    tension_min : float
        Smallest cable tension (N, in [0, 1e6]) of the in-plane static equilibrium the
        ``translational_3dof`` model solves at the pose
        (:func:`cdpr_tmd.model.tensions.equilibrium_tensions`); unused by the others.
    extra_tmds : tuple of TMD
        The second, third, ... TMDs on the platform (``[[tmd]]`` in the configuration;
        ``docs/several_tmds.md``): each enabled and mechanical, ``tmd`` enabled, at most
        :data:`MAX_TMDS` in all, with ``model = "nonlinear"`` (or a
        ``"nonlinear_<n>tmd"`` of enough capacity) or ``"rigid_body"``.  :attr:`tmds`
        lists them all.
    inertia : float or (float, float, float)
        ``robot.inertia``: the platform's principal moments of inertia about its centre
        ``(I_x, I_y, I_z)``, kg m^2, each > 0 and each at most the sum of the other two
        (a real body); 0 (default) for the thin uniform plate spanned by the platform
        anchors (:attr:`platform_inertia`).  Used by ``"rigid_body"`` only.
    rotational_damping : float
        ``robot.rotational_damping`` c_r, N m s/rad, in [0, 1e6]: the air's torque
        ``-c_r omega`` on the rotating platform (``"rigid_body"`` only).
    base : Base
        The frame's motion out of the plane (``[base]``, ``docs/loads.md``; default: a
        fixed frame): the cables act on the platform relative to it.
    """

    robot: PlanarCDPR = field(default_factory=PlanarCDPR.paper)
    platform_mass: float = 1.0
    pretension: float | tuple[float, ...] = 50.0
    air_damping: float = DEFAULT_AIR_DAMPING
    x: float = 0.0
    y: float = 0.0
    stiffness: LinearLaw = PAPER_STIFFNESS_LAW
    damping: LinearLaw = PAPER_DAMPING_LAW
    tmd: TMD = field(default_factory=lambda: TMD(0.057, 22.6, DEFAULT_TMD_DAMPING, True))
    excitation: Excitation = field(default_factory=lambda: Excitation("impulse", DEFAULT_IMPULSE))
    settling: Settling = field(default_factory=Settling)
    solver: Solver = field(default_factory=Solver)
    model: str = MODEL_KINDS[0]  # the paper's model, model.kind's default
    tension_min: float = DEFAULT_TENSION_MIN
    extra_tmds: tuple[TMD, ...] = ()
    inertia: float | tuple[float, float, float] = 0.0
    rotational_damping: float = 0.0
    base: Base = field(default_factory=Base)

    def __post_init__(self) -> None:
        P = PARAMETERS
        P["robot.platform_mass"].check(self.platform_mass)
        P["robot.air_damping"].check(self.air_damping)
        P["robot.rotational_damping"].check(self.rotational_damping)
        object.__setattr__(self, "tension_min", P["tension.minimum"].check(self.tension_min))
        check_choice("model.kind", self.model)
        for name, cls in (
            ("robot", PlanarCDPR),
            ("stiffness", LinearLaw),
            ("damping", LinearLaw),
            ("tmd", TMD),
            ("excitation", Excitation),
            ("base", Base),
            ("settling", Settling),
            ("solver", Solver),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(
                    _FIELD_KEYS[name], f"must be a {cls.__name__}, got {getattr(self, name)!r}"
                )
        # A pose-scheduled TMD takes its values at this pose (docs/adaptive.md).
        object.__setattr__(self, "tmd", scheduled_tmd(self.tmd, self.x, self.y))
        n = self.robot.n_cables
        pt = self.pretension
        if np.ndim(pt) == 0:
            pts = (P["robot.pretension"].check(pt),) * n
        else:
            if len(pt) != n:
                raise ConfigError(
                    "robot.pretension", f"needs one value per cable ({n}), got {len(pt)}"
                )
            pts = tuple(P["robot.pretension"].check(v) for v in pt)
        object.__setattr__(self, "pretension", pts)
        self._check_tmds()
        cables = self.cables()  # checks the pose
        for key, values in (
            ("cable.stiffness", cables.stiffness),
            ("cable.damping", cables.damping),
        ):
            decl = P[key]
            for i, v in enumerate(values.tolist()):
                if decl.out_of_range(v):
                    raise ConfigError(
                        key,
                        f"law gives {v:g} {decl.unit} for cable {i + 1} (length "
                        f"{cables.rest_lengths[i]:.4g} m); the value must be in "
                        f"{decl.range_text()} at every cable",
                    )
        system = self.system  # the model that runs it (tmd.kind / model.kind named)
        self._check_rigid_body(system)
        check_load(self.excitation, self.solver)  # the load against the solver (loads.py)
        self._check_base(system)
        if self.base.active:
            check_load(self.base, self.solver)
        if system.check_case is not None:
            system.check_case(self)

    def _check_base(self, system) -> None:
        """A moving frame (``[base]``) needs a model that takes it."""
        if self.base.active and not system.base_states:
            raise ConfigError(
                "base.kind",
                f"model {system.kind!r} does not take the frame's motion (its "
                'declaration names no base_states); use base.kind = "none"',
            )

    def __getstate__(self) -> dict:
        """Pickled without the per-case caches (:meth:`cables`, :attr:`system`): a case
        sent to a worker recomputes them there."""
        return {k: v for k, v in self.__dict__.items() if k not in ("_cables", "_system")}

    def _check_tmds(self) -> None:
        """The conditions on :attr:`extra_tmds` (each named by its ``[[tmd]]`` entry)."""
        extra = self.extra_tmds
        if not isinstance(extra, tuple):
            object.__setattr__(self, "extra_tmds", extra := tuple(extra))
        if not extra:
            return
        for j, t in enumerate(extra, start=2):
            if not isinstance(t, TMD):
                raise ConfigError(f"tmd[{j}]", f"must be a TMD, got {t!r}")
            if not t.enabled:
                raise ConfigError(f"tmd[{j}].enabled", "a second or later TMD must be enabled")
            if t.kind != "mechanical":
                raise ConfigError(
                    f"tmd[{j}].kind",
                    'several TMDs must each be "mechanical" (the models with several TMDs '
                    "have no coil current or energy accounts; docs/several_tmds.md)",
                )
        n = 1 + len(extra)
        for j, t in enumerate(self.tmds, start=1):
            if t.schedule:
                raise ConfigError(
                    f"tmd[{j}].schedule",
                    f"a schedule is for one TMD; the configuration has {n} TMDs ([[tmd]])",
                )
        if n > MAX_TMDS:
            raise ConfigError("tmd", f"at most {MAX_TMDS} TMDs ([[tmd]] entries), got {n}")
        if not self.tmd.enabled:
            raise ConfigError("tmd[1].enabled", "with several TMDs the first must be enabled")
        if self.tmd.kind != "mechanical":
            raise ConfigError("tmd[1].kind", 'several TMDs must each be "mechanical"')

    def _check_rigid_body(self, system) -> None:
        """``robot.inertia`` (a real body) and each TMD's ``tmd.position`` (on the
        platform for a model whose TMDs may sit off the centre, ``System.tmd_positions``;
        the centre for the point models)."""
        I = self.inertia
        if np.ndim(I) == 0:
            if check_finite("robot.inertia", I) != 0.0:
                raise ConfigError(
                    "robot.inertia",
                    f"must be 0 (the thin uniform plate) or a list [I_x, I_y, I_z] (kg m^2), "
                    f"got {I!r}",
                )
            object.__setattr__(self, "inertia", 0.0)
        else:
            if len(I) != 3:
                raise ConfigError(
                    "robot.inertia", f"must be a list [I_x, I_y, I_z] (kg m^2), got {I!r}"
                )
            vals = tuple(PARAMETERS["robot.inertia"].check(v) for v in I)
            if min(vals) <= 0.0:
                raise ConfigError(
                    "robot.inertia",
                    f"every moment of inertia must be > 0 kg m^2, got {list(vals)}",
                )
            for j, name in enumerate(("I_x", "I_y", "I_z")):
                others = sum(vals) - vals[j]
                if vals[j] > others * (1.0 + 1e-12):
                    raise ConfigError(
                        "robot.inertia",
                        f"{name} = {vals[j]:g} kg m^2 exceeds the sum of the other two "
                        f"({others:g} kg m^2): no body has these principal moments (each "
                        "must be at most the sum of the other two)",
                    )
            object.__setattr__(self, "inertia", vals)
        many = len(self.tmds) > 1
        for j, t in enumerate(self.tmds, start=1):
            if t.position == (0.0, 0.0):
                continue
            key = f"tmd[{j}].position" if many else "tmd.position"
            if not system.tmd_positions:
                from cdpr_tmd.model.systems import systems

                off = " or ".join(
                    f'"{k}"' for k, m in sorted(systems().items()) if m.tmd_positions
                )
                raise ConfigError(
                    key,
                    f'must be the centre [0, 0] with model.kind = "{self.model}" (a point '
                    f"platform); a TMD off the centre needs model.kind = {off}, "
                    f"got {list(t.position)}",
                )
            if not self.robot.on_platform(t.position):
                ax, ay = self.robot.platform_size()
                raise ConfigError(
                    key,
                    f"{list(t.position)} m lies outside the platform (the hull of "
                    f"robot.platform_anchors, {ax:g} m x {ay:g} m)",
                )
        if "inertia" in system.case_fields and np.any(self.platform_inertia <= 0.0):
            raise ConfigError(
                "robot.inertia",
                "the platform anchors span no area, so the thin-plate default has a zero "
                "moment of inertia: give robot.inertia = [I_x, I_y, I_z]",
            )

    # -- derived quantities -------------------------------------------------------
    @property
    def platform_inertia(self) -> np.ndarray:
        """``(I_x, I_y, I_z)``, kg m^2: :attr:`inertia`, or for 0 the thin uniform plate
        of mass m_e filling the bounding box ``a_x x a_y`` of the platform anchors,
        ``(m a_y^2 / 12, m a_x^2 / 12, m (a_x^2 + a_y^2) / 12)`` (an assumption: the
        paper gives no inertia; docs/rigid_body.md)."""
        if np.ndim(self.inertia) == 1:
            return np.array(self.inertia, dtype=float)
        ax, ay = self.robot.platform_size()
        m = self.platform_mass
        return np.array([m * ay * ay / 12.0, m * ax * ax / 12.0, m * (ax * ax + ay * ay) / 12.0])

    @property
    def tmds(self) -> tuple[TMD, ...]:
        """Every enabled TMD on the platform, in ``[[tmd]]`` order (empty without one)."""
        if not self.tmd.enabled:
            return ()
        return (self.tmd, *self.extra_tmds)

    @property
    def system(self):
        """The registered model (:class:`~cdpr_tmd.model.systems.spec.System`) that
        simulates this case: the one :func:`cdpr_tmd.model.systems.select` picks from
        ``model``, the TMD kind and the TMD count (e.g. an electromagnetic TMD runs the
        model's electromagnetic variant, several TMDs a model that carries them), each
        model declaring when it is selected."""
        got = self.__dict__.get("_system")
        if got is None:  # computed once per case (its fields are frozen)
            from cdpr_tmd.model.systems import select

            friction = bool(self.tmd.enabled) and self.tmd.friction > 0.0
            got = select(self.model, self.tmd.kind, len(self.tmds), friction)
            object.__setattr__(self, "_system", got)
        return got

    @property
    def system_kind(self) -> str:
        """``Case.system.kind``: the ``model.kind`` of the registered model that
        simulates this case."""
        return self.system.kind

    def rest_lengths(self) -> np.ndarray:
        """Cable rest lengths l0 at the pose (m), shape (n_cables,)."""
        return self.robot.rest_lengths(self.x, self.y)

    def cables(self) -> CableSet:
        """The cables at this pose: lengths, stiffnesses, dampings and the tensions the
        model runs with: the pretensions, or for the models that solve the in-plane
        equilibrium (``translational_3dof``, ``rigid_body``) its tensions
        (:func:`~cdpr_tmd.model.tensions.equilibrium_tensions`)."""
        got = self.__dict__.get("_cables")
        if got is not None:  # computed once per case (its fields are frozen)
            return got
        l0 = self.rest_lengths()
        pretension = np.asarray(self.pretension, dtype=float)
        if "tension_min" in self.system.case_fields:
            from cdpr_tmd.model.tensions import equilibrium_tensions

            pretension = equilibrium_tensions(self).tensions
        got = CableSet(
            rest_lengths=l0,
            stiffness=np.asarray(self.stiffness(l0), dtype=float),
            damping=np.asarray(self.damping(l0), dtype=float),
            pretension=pretension,
        )
        for a in (got.rest_lengths, got.stiffness, got.damping, got.pretension):
            a.flags.writeable = False  # shared by every caller of this case
        object.__setattr__(self, "_cables", got)
        return got

    def natural_frequency(self) -> float:
        """Small-amplitude angular frequency of the platform alone, rad/s:
        ``sqrt(sum(T_i / l0_i) / m_e)`` with the tensions of :meth:`cables`; for the
        ``rigid_body`` model its lowest out-of-plane mode
        (:func:`~cdpr_tmd.model.rigid_platform.out_of_plane_modes`)."""
        if self.system.n_modes > 1:
            from cdpr_tmd.model.rigid_platform import out_of_plane_modes

            return out_of_plane_modes(self)[0]["frequency_rad_s"]
        return float(np.sqrt(self.cables().linear_stiffness() / self.platform_mass))

    @property
    def mass_ratio(self) -> float:
        """Total TMD mass over m_e, ``sum(m_a) / m_e`` (0 without a TMD)."""
        return sum(t.mass for t in self.tmds) / self.platform_mass

    # -- variants -----------------------------------------------------------------
    def replace(self, **changes) -> Case:
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def at_pose(self, x: float, y: float) -> Case:
        """The same case with the platform at ``(x, y)`` (m)."""
        return self.replace(x=x, y=y)

    def with_tmd(
        self,
        mass: float | None = None,
        stiffness: float | None = None,
        damping: float | None = None,
        enabled: bool = True,
    ) -> Case:
        """The same case with TMD values changed (None keeps the current value; the
        other fields, e.g. an electromagnetic TMD's, are kept).  A value given replaces
        a pose schedule (``tmd.schedule`` is dropped: the TMD is then the given one at
        every pose)."""
        t = self.tmd
        given = mass is not None or stiffness is not None or damping is not None
        return self._with_tmd_fields(
            dataclasses.replace(
                t,
                schedule="" if given else t.schedule,
                mass=t.mass if mass is None else mass,
                stiffness=t.stiffness if stiffness is None else stiffness,
                damping=t.damping if damping is None else damping,
                enabled=enabled,
            ),
            self.extra_tmds,
        )

    def without_tmd(self) -> Case:
        """The same case with no TMD (eq. 12; the extra TMDs go too)."""
        return self._with_tmd_fields(dataclasses.replace(self.tmd, enabled=False), ())

    def with_tmds(self, tmds) -> Case:
        """The same case with the TMDs ``tmds`` (a sequence of
        :class:`~cdpr_tmd.model.params.TMD`, first one as :attr:`tmd`; empty: no TMD)."""
        tmds = tuple(tmds)
        if not tmds:
            return self.without_tmd()
        return self._with_tmd_fields(tmds[0], tmds[1:])

    def _with_tmd_fields(self, tmd: TMD, extra: tuple) -> Case:
        """``replace(tmd=tmd, extra_tmds=extra)``, with every check of
        :meth:`__post_init__` that the TMDs enter, but without redoing what they do not
        change (the pose, the cables and their laws, the load): an optimiser builds a
        case per candidate.  Falls back to :meth:`replace` (every check) when the cables
        of the model that runs the case (:attr:`system`, before or after) depend on
        more than the pose (the in-plane equilibrium tensions); the result is
        equal to :meth:`replace`'s either way (``tests/unit/test_case_cache.py``)."""
        if not isinstance(tmd, TMD) or not isinstance(extra, tuple):
            return self.replace(tmd=tmd, extra_tmds=extra)
        new = object.__new__(Case)
        new.__dict__.update(self.__dict__)  # the fields and the cached cables
        new.__dict__.pop("_system", None)
        object.__setattr__(new, "tmd", scheduled_tmd(tmd, self.x, self.y))
        object.__setattr__(new, "extra_tmds", extra)
        new._check_tmds()
        system = new.system
        if "tension_min" in system.case_fields or "tension_min" in self.system.case_fields:
            return self.replace(tmd=tmd, extra_tmds=extra)  # its cables follow its model
        new._check_rigid_body(system)
        new._check_base(system)
        if system.check_case is not None:
            system.check_case(new)
        return new

    @classmethod
    def paper(cls) -> Case:
        """The paper's case (Section III, Table I geometry) with our documented choices."""
        return cls()

    @staticmethod
    def _tmd_dict(t: TMD) -> dict:
        d = dataclasses.asdict(t)
        d["position"] = list(t.position)
        if t.position == (0.0, 0.0):
            d.pop("position")
        if not t.schedule:
            d.pop("schedule")
        if t.kind != "electromagnetic":
            for name in EM_FIELDS:
                d.pop(name)
        if t.kind not in ("semi_active", "active"):
            for name in CONTROL_FIELDS:
                d.pop(name)
        if t.kind == "mechanical":  # the paper's TMD: its four values only
            d.pop("kind")
        return d

    def describe(self) -> dict:
        """The resolved parameters as a JSON-ready dict (SI units).

        Sections follow the configuration (``robot``, ``pose``, ``tmd``, ...); the cable
        laws are reported as ``cable.stiffness_law`` / ``cable.damping_law`` (slope,
        intercept, name) and the values at the cables alongside; ``tmd`` holds the
        electromagnetic fields (``kind``, ``force_constant``, ...) only for an
        electromagnetic TMD; with several TMDs (:attr:`extra_tmds`), ``tmd`` is the
        first and ``tmds`` lists every one.  ``units`` maps every
        reported configuration key (``"tmd.mass"``) and derived quantity
        (``"natural_frequency"``) to its unit, taken from the key declarations
        (:data:`~cdpr_tmd.model.params.PARAMETERS`); ``""`` is dimensionless.
        """
        c = self.cables()
        units = {k.path: k.unit for k in PARAMETERS.values()}
        units["settling.band"] = "m" if self.settling.mode == "absolute" else ""
        units.update(_DERIVED_UNITS)
        return {
            "robot": {
                "platform_mass": self.platform_mass,
                "air_damping": self.air_damping,
                "frame_anchors": [list(p) for p in self.robot.frame_anchors],
                "platform_anchors": [list(p) for p in self.robot.platform_anchors],
                "pretension": list(self.pretension),
                **(
                    {
                        "inertia": self.platform_inertia.tolist(),
                        "rotational_damping": self.rotational_damping,
                    }
                    if "inertia" in self.system.case_fields
                    else {}
                ),
            },
            "pose": {"x": self.x, "y": self.y},
            "cable": {
                "stiffness_law": {
                    "slope": self.stiffness.slope,
                    "intercept": self.stiffness.intercept,
                    "name": self.stiffness.describe(),
                },
                "damping_law": {
                    "slope": self.damping.slope,
                    "intercept": self.damping.intercept,
                    "name": self.damping.describe(),
                },
            },
            "rest_lengths": c.rest_lengths.tolist(),
            "cable_stiffness": c.stiffness.tolist(),
            "cable_damping": c.damping.tolist(),
            "linear_stiffness": c.linear_stiffness(),
            "natural_frequency": self.natural_frequency(),
            "tmd": self._tmd_dict(self.tmd),
            **({"tmds": [self._tmd_dict(t) for t in self.tmds]} if self.extra_tmds else {}),
            "mass_ratio": self.mass_ratio,
            "excitation": dataclasses.asdict(self.excitation),
            **({"base": dataclasses.asdict(self.base)} if self.base.active else {}),
            "settling": dataclasses.asdict(self.settling),
            "solver": dataclasses.asdict(self.solver),
            "model": self.model,
            "units": units,
        }
