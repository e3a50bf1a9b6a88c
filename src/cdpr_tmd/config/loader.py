"""Configuration: one TOML file holds a whole case (and the study grids).

The built-in default is ``data/paper.toml`` (the paper's case with our documented
choices).  A user file is merged over it, then ``--set KEY=VALUE`` overrides.
Every key is checked: unknown keys, wrong types, NaN and out-of-range values raise
:class:`~cdpr_tmd.errors.ConfigError` naming the key.

Keys (SI units):

=========================  ==========================================================
``robot.platform_mass``    m_e, kg, > 0
``robot.pretension``       pt per cable, N, >= 0 (number, or list with one per cable)
``robot.air_damping``      b_r, N s/m, >= 0
``robot.frame_anchors``    [[x, y], ...], m, frame centre at the origin
``robot.platform_anchors`` [[x, y], ...], m, relative to the platform centre
``pose.x``, ``pose.y``     platform centre, m
``cable.stiffness``        k(l0), N/m: number, preset, {points=[[l,v],[l,v]]} or {slope, intercept}
``cable.damping``          b(l0), N s/m: likewise
``tmd.enabled``            true / false
``tmd.mass``               m_a, kg, > 0 when enabled
``tmd.stiffness``          k_a, N/m, >= 0
``tmd.damping``            b_a, N s/m, >= 0
``excitation.kind``        "impulse", "half_sine", "rectangular"
``excitation.impulse``     J, N s, > 0
``excitation.peak_force``  N, > 0 for pulses
``excitation.duration``    s, > 0 for pulses
``settling.mode``          "relative" (fraction of peak) or "absolute" (m)
``settling.band``          fraction in (0, 1), or metres > 0
``solver.t_max``           s, > 0
``solver.rtol``            [1e-14, 0.1]
``solver.atol``            (0, 1], m and m/s per m/s of reference velocity J / m_e
``solver.max_steps``       integer >= 10
``model.kind``             "nonlinear" or "linear"
``sweep.*``                TMD grid: mass_min/max/step (kg), stiffness_min/max/step (N/m);
                           extended_stiffness_max (N/m): reproduce's second grid
``workspace.*``            pose grid: x_min/x_max/y_min/y_max (m), nx, ny
=========================  ==========================================================
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterable
from importlib import resources
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]

from cdpr_tmd.config.grids import sweep_axes, workspace_axes
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.geometry import PlanarCDPR
from cdpr_tmd.model.params import (
    DAMPING_PRESETS,
    STIFFNESS_PRESETS,
    TMD,
    Excitation,
    LinearLaw,
    Settling,
    Solver,
    check_finite,
)

NUMBER = "number"
INTEGER = "integer"
BOOL = "bool"
STRING = "string"
POINTS = "points"
NUMBER_OR_LIST = "number or list"
LAW = "law"

#: Every accepted key and its type.
SCHEMA: dict[str, dict[str, str]] = {
    "robot": {
        "platform_mass": NUMBER,
        "pretension": NUMBER_OR_LIST,
        "air_damping": NUMBER,
        "frame_anchors": POINTS,
        "platform_anchors": POINTS,
    },
    "pose": {"x": NUMBER, "y": NUMBER},
    "cable": {"stiffness": LAW, "damping": LAW},
    "tmd": {"enabled": BOOL, "mass": NUMBER, "stiffness": NUMBER, "damping": NUMBER},
    "excitation": {"kind": STRING, "impulse": NUMBER, "peak_force": NUMBER, "duration": NUMBER},
    "settling": {"mode": STRING, "band": NUMBER},
    "solver": {"t_max": NUMBER, "rtol": NUMBER, "atol": NUMBER, "max_steps": INTEGER},
    "model": {"kind": STRING},
    "sweep": {
        "mass_min": NUMBER,
        "mass_max": NUMBER,
        "mass_step": NUMBER,
        "stiffness_min": NUMBER,
        "stiffness_max": NUMBER,
        "stiffness_step": NUMBER,
        "extended_stiffness_max": NUMBER,
    },
    "workspace": {
        "x_min": NUMBER,
        "x_max": NUMBER,
        "y_min": NUMBER,
        "y_max": NUMBER,
        "nx": INTEGER,
        "ny": INTEGER,
    },
}


def default_config() -> dict[str, dict[str, Any]]:
    """The built-in configuration (the paper's case), as a nested dict."""
    text = resources.files("cdpr_tmd").joinpath("data/paper.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_type(key: str, kind: str, v: Any) -> None:
    def fail(what: str) -> None:
        raise ConfigError(key, f"must be {what}, got {type(v).__name__} {v!r}")

    if kind == NUMBER:
        if not _is_number(v):
            fail("a number")
        check_finite(key, v)
    elif kind == INTEGER:
        if not isinstance(v, int) or isinstance(v, bool):
            fail("an integer")
    elif kind == BOOL:
        if not isinstance(v, bool):
            fail("true or false")
    elif kind == STRING:
        if not isinstance(v, str):
            fail("a string")
    elif kind == NUMBER_OR_LIST:
        if _is_number(v):
            check_finite(key, v)
        elif isinstance(v, list) and v and all(_is_number(x) for x in v):
            for x in v:
                check_finite(key, x)
        else:
            fail("a number or a non-empty list of numbers")
    elif kind == POINTS:
        if not (
            isinstance(v, list)
            and v
            and all(isinstance(p, list) and len(p) == 2 and all(map(_is_number, p)) for p in v)
        ):
            fail("a list of [x, y] pairs of numbers")
    elif kind == LAW:
        if _is_number(v):
            check_finite(key, v)
        elif isinstance(v, str):
            presets = STIFFNESS_PRESETS if key.endswith("stiffness") else DAMPING_PRESETS
            if v not in presets:
                raise ConfigError(key, f"unknown preset {v!r}; presets: {sorted(presets)}")
        elif isinstance(v, dict):
            keys = set(v)
            if keys == {"points"}:
                pts = v["points"]
                ok = (
                    isinstance(pts, list)
                    and len(pts) == 2
                    and all(isinstance(p, list) and len(p) == 2 for p in pts)
                    and all(_is_number(x) for p in pts for x in p)
                )
                if not ok:
                    raise ConfigError(key, "points must be [[l1, v1], [l2, v2]] (m, value)")
                for p in pts:
                    for x in p:
                        check_finite(key, x)
            elif keys == {"slope", "intercept"}:
                for name in ("slope", "intercept"):
                    if not _is_number(v[name]):
                        raise ConfigError(f"{key}.{name}", f"must be a number, got {v[name]!r}")
                    check_finite(f"{key}.{name}", v[name])
            else:
                raise ConfigError(
                    key,
                    "a table must be {points = [[l1, v1], [l2, v2]]} or "
                    f"{{slope = ..., intercept = ...}}, got keys {sorted(keys)}",
                )
        else:
            fail("a number, a preset name or a table")


def validate_tree(cfg: dict) -> None:
    """Check section and key names and value types (ranges are checked by the objects)."""
    if not isinstance(cfg, dict):
        raise ConfigError("<root>", "configuration must be a table")
    for section, body in cfg.items():
        if section not in SCHEMA:
            raise ConfigError(section, f"unknown section; known sections: {sorted(SCHEMA)}")
        if not isinstance(body, dict):
            raise ConfigError(section, "must be a table of keys")
        for key, v in body.items():
            full = f"{section}.{key}"
            if key not in SCHEMA[section]:
                raise ConfigError(
                    full, f"unknown key; known keys in [{section}]: {sorted(SCHEMA[section])}"
                )
            _check_type(full, SCHEMA[section][key], v)


def merge(base: dict, over: dict) -> dict:
    """Section-wise merge of ``over`` into a copy of ``base``."""
    out = copy.deepcopy(base)
    for section, body in over.items():
        if isinstance(body, dict) and isinstance(out.get(section), dict):
            out[section].update(copy.deepcopy(body))
        else:
            out[section] = copy.deepcopy(body)
    return out


def parse_override(item: str) -> tuple[str, str, Any]:
    """Parse ``"section.key=value"``; the value is read as TOML, else as a bare string."""
    if "=" not in item:
        raise ConfigError(item, "--set needs KEY=VALUE, e.g. --set tmd.mass=0.06")
    key, raw = item.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if len(parts) != 2 or not all(parts):
        raise ConfigError(key, "keys are section.name, e.g. tmd.mass")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return parts[0], parts[1], value


def load_config(
    path: str | Path | None = None, overrides: Iterable[str] = ()
) -> dict[str, dict[str, Any]]:
    """Built-in defaults, merged with the TOML file ``path`` and ``--set`` overrides.

    Returns the resolved nested dict after checking every key and type.
    """
    cfg = default_config()
    if path is not None:
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError("CONFIG", f"cannot read {p}: {exc.strerror or exc}") from None
        try:
            user = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError("CONFIG", f"{p} is not valid TOML: {exc}") from None
        validate_tree(user)
        cfg = merge(cfg, user)
    for item in overrides:
        section, key, value = parse_override(item)
        validate_tree({section: {key: value}})
        cfg = merge(cfg, {section: {key: value}})
    validate_tree(cfg)
    # The study grids are part of the configuration: refuse bad ones before any work.
    sweep_axes(cfg, extended=True)
    workspace_axes(cfg)
    return cfg


def _law(key: str, v: Any, presets: dict[str, LinearLaw]) -> LinearLaw:
    if isinstance(v, str):
        return presets[v]
    if isinstance(v, dict):
        if "points" in v:
            (p1, p2) = v["points"]
            return LinearLaw.from_points(tuple(p1), tuple(p2), key=key)
        return LinearLaw(float(v["slope"]), float(v["intercept"]))
    return LinearLaw.constant(float(v))


def case_from_config(cfg: dict) -> Case:
    """Build the :class:`~cdpr_tmd.case.Case` a resolved configuration describes."""
    r, c, t, e = cfg["robot"], cfg["cable"], cfg["tmd"], cfg["excitation"]
    s, so = cfg["settling"], cfg["solver"]
    pt = r["pretension"]
    return Case(
        robot=PlanarCDPR(
            tuple(map(tuple, r["frame_anchors"])), tuple(map(tuple, r["platform_anchors"]))
        ),
        platform_mass=r["platform_mass"],
        pretension=tuple(pt) if isinstance(pt, list) else pt,
        air_damping=r["air_damping"],
        x=cfg["pose"]["x"],
        y=cfg["pose"]["y"],
        stiffness=_law("cable.stiffness", c["stiffness"], STIFFNESS_PRESETS),
        damping=_law("cable.damping", c["damping"], DAMPING_PRESETS),
        tmd=TMD(t["mass"], t["stiffness"], t["damping"], t["enabled"]),
        excitation=Excitation(e["kind"], e["impulse"], e["peak_force"], e["duration"]),
        settling=Settling(s["mode"], s["band"]),
        solver=Solver(so["t_max"], so["rtol"], so["atol"], so["max_steps"]),
        model=cfg["model"]["kind"],
    )


def load_case(path: str | Path | None = None, overrides: Iterable[str] = ()) -> Case:
    """``case_from_config(load_config(path, overrides))``."""
    return case_from_config(load_config(path, overrides))


def config_to_toml(cfg: dict) -> str:
    """Serialise a resolved configuration back to TOML text (for provenance)."""
    lines: list[str] = []
    for section, body in cfg.items():
        lines.append(f"[{section}]")
        for key, v in body.items():
            lines.append(f"{key} = {_toml_value(v)}")
        lines.append("")
    return "\n".join(lines)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")
