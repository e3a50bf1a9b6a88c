"""``[uncertainty.distributions]``: a distribution for numeric configuration keys of the
case (``docs/uncertainty.md``).

The table is keyed by configuration key, ``"section.name"`` (``"tmd.stiffness"``,
``"robot.platform_mass"``), or ``"tmd.N.name"`` for TMD ``N`` (1-based) of a ``[[tmd]]``
array (a relative ``"tmd.name"`` there is one tolerance on every TMD: each TMD's value
times the same factor); each value is one distribution table, its parameters in the key's
unit:

* ``{kind = "normal", mean, std}``;
* ``{kind = "truncated_normal", mean, std, low, high}`` (the normal of ``mean``, ``std``
  cut to ``[low, high]``);
* ``{kind = "uniform", low, high}``;
* ``{kind = "loguniform", low, high}`` (uniform in log, 0 < low: for ranges over decades);
* ``{kind = "lognormal", mean, std}`` (the mean and standard deviation of the value
  itself, > 0).

``relative = true`` makes every parameter a multiple of the key's configured value
(``{kind = "uniform", low = 0.95, high = 1.05, relative = true}``: +-5 %).

Decision on samples outside a key's declared range: they are refused, never clipped
(clipping would put a probability mass on the bound that the user did not ask for). A
bounded distribution (``uniform``, ``truncated_normal``) is checked once, its bounds
against the key's range; a sample of an unbounded one (``normal``, ``lognormal``) outside
the range is refused naming the key, the sample and its value, and the message suggests
``truncated_normal``.

Every failure is a :class:`~cdpr_tmd.errors.ConfigError` naming
``uncertainty.distributions."<key>"`` (or the parameter) and the allowed values.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import MAX_TMDS, Case
from cdpr_tmd.model.params import NUMBER, NUMBER_OR_LIST, PARAMETER_KEYS, Key

#: The distribution kinds and their parameters (beyond ``kind`` and ``relative``).
DISTRIBUTION_PARAMS: dict[str, tuple[str, ...]] = {
    "normal": ("mean", "std"),
    "truncated_normal": ("mean", "std", "low", "high"),
    "uniform": ("low", "high"),
    "loguniform": ("low", "high"),
    "lognormal": ("mean", "std"),
}

#: The case's scalar fields a key sets (the other sampled keys are fields of the case's
#: TMD, excitation, settling or solver, of the same name).
_CASE_FIELDS = {
    "robot.platform_mass": "platform_mass",
    "robot.air_damping": "air_damping",
    "robot.rotational_damping": "rotational_damping",
    "robot.pretension": "pretension",
    "pose.x": "x",
    "pose.y": "y",
    "tension.minimum": "tension_min",
}
#: Sections whose numeric keys are fields of one object of the case.
_OBJECT_SECTIONS = {"tmd": "tmd", "excitation": "excitation", "settling": "settling",
                    "solver": "solver"}  # fmt: skip

#: The keys a distribution may be given for: every number of the case (and
#: ``robot.pretension``, one value for every cable).
SAMPLED_KEYS: dict[str, Key] = {
    k.path: k
    for k in PARAMETER_KEYS
    if (k.kind == NUMBER and (k.path in _CASE_FIELDS or k.section in _OBJECT_SECTIONS))
    or k.path == "robot.pretension"
}
assert all(k.kind in (NUMBER, NUMBER_OR_LIST) for k in SAMPLED_KEYS.values())

_TMD_INDEXED = re.compile(r"tmd\.([0-9]{1,2})\.(\w+)")
_LABEL = "uncertainty.distributions"


def _label(name: str, param: str = "") -> str:
    return f'{_LABEL}."{name}"' + (f".{param}" if param else "")


@dataclass(frozen=True)
class Distribution:
    """One uncertain key and its distribution.

    Attributes
    ----------
    name : str
        The key as written (``"tmd.stiffness"``, ``"tmd.2.mass"``).
    key : Key
        Its declaration (unit, range).
    tmd : int
        The TMD index (0-based) of a ``tmd.*`` key, else -1.
    kind : str
        One of :data:`DISTRIBUTION_PARAMS`.
    params : mapping
        Its parameters, in the key's unit (already multiplied by the configured value
        when ``relative``).
    """

    name: str
    key: Key
    tmd: int
    kind: str
    params: Mapping[str, float]
    #: Given as multiples of the configured value (``relative = true``).
    relative: bool = False

    def frozen(self) -> Any:
        """The ``scipy.stats`` frozen distribution."""
        from scipy import stats  # here: importing it costs about 0.6 s, and few runs need it

        p = self.params
        if self.kind == "normal":
            return stats.norm(loc=p["mean"], scale=p["std"])
        if self.kind == "uniform":
            return stats.uniform(loc=p["low"], scale=p["high"] - p["low"])
        if self.kind == "loguniform":
            return stats.loguniform(p["low"], p["high"])
        if self.kind == "truncated_normal":
            a, b = ((p[n] - p["mean"]) / p["std"] for n in ("low", "high"))
            return stats.truncnorm(a, b, loc=p["mean"], scale=p["std"])
        s2 = math.log1p((p["std"] / p["mean"]) ** 2)  # lognormal of that mean and std
        return stats.lognorm(s=math.sqrt(s2), scale=p["mean"] * math.exp(-s2 / 2))

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The values at probabilities ``u`` (shape (n,), in (0, 1)), in the key's unit."""
        return np.asarray(self.frozen().ppf(u), dtype=float)

    def mean(self) -> float:
        """The distribution's mean, key's unit."""
        return float(self.frozen().mean())

    def std(self) -> float:
        """The distribution's standard deviation, key's unit."""
        return float(self.frozen().std())

    def describe(self) -> str:
        """E.g. ``"tmd.stiffness ~ uniform(low=17, high=19) N/m"``."""
        args = ", ".join(f"{k}={v:.6g}" for k, v in self.params.items())
        return f"{self.name} ~ {self.kind}({args}) {self.key.unit}".rstrip()


def _target(name: Any) -> tuple[Key, int]:
    """The declaration and TMD index (-1: not a TMD key) of a table key."""
    if not isinstance(name, str):
        raise ConfigError(_LABEL, f"keys must be strings, got {name!r}")
    m = _TMD_INDEXED.fullmatch(name)
    path, tmd = (f"tmd.{m.group(2)}", int(m.group(1)) - 1) if m else (name, -1)
    if m and not 0 <= tmd < MAX_TMDS:
        raise ConfigError(_label(name), f"the TMD index must be 1 to {MAX_TMDS}")
    if path not in SAMPLED_KEYS:
        known = ", ".join(sorted(SAMPLED_KEYS))
        raise ConfigError(
            _label(name),
            "is not a numeric configuration key of the case (a distribution needs one "
            f'number: "section.name", or "tmd.N.name" for TMD N of [[tmd]]); known: {known}',
        )
    if path.startswith("tmd.") and tmd < 0:
        tmd = 0
    return SAMPLED_KEYS[path], tmd


def _number(name: str, param: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(_label(name, param), f"must be a finite number, got {v!r}")
    return float(v)


def check_table(table: Any) -> None:
    """Check the shape of ``uncertainty.distributions`` (before the case is known):
    the keys, the kinds, every parameter a finite number, ``std`` > 0, ``low`` <
    ``high``, and the bounds of an absolute bounded distribution inside the key's range."""
    if not isinstance(table, dict):
        raise ConfigError(_LABEL, f'must be a table "section.key" = {{kind = ...}}, got {table!r}')
    for name, spec in table.items():
        parse_one(name, spec, configured=None)


def parse_one(name: Any, spec: Any, configured: float | None) -> Distribution:
    """One entry of the table as a :class:`Distribution` (``configured``: the key's
    configured value, needed when ``relative``; None: only check the shape)."""
    key, tmd = _target(name)
    if not isinstance(spec, dict) or "kind" not in spec:
        raise ConfigError(_label(name), "must be a table {kind = ..., parameters}")
    kind = spec["kind"]
    if kind not in DISTRIBUTION_PARAMS:
        raise ConfigError(
            _label(name, "kind"),
            f"unknown distribution {kind!r}; known: " + ", ".join(DISTRIBUTION_PARAMS),
        )
    need = DISTRIBUTION_PARAMS[kind]
    extra = set(spec) - {"kind", "relative", *need}
    missing = [p for p in need if p not in spec]
    if extra or missing:
        raise ConfigError(
            _label(name),
            f"a {kind} distribution takes {', '.join(need)} (and relative = true|false); "
            + (f"missing {missing}" if missing else f"unknown {sorted(extra)}"),
        )
    relative = spec.get("relative", False)
    if not isinstance(relative, bool):
        raise ConfigError(_label(name, "relative"), f"must be true or false, got {relative!r}")
    p = {n: _number(name, n, spec[n]) for n in need}
    if "std" in p and p["std"] <= 0:
        raise ConfigError(_label(name, "std"), f"must be > 0, got {p['std']:g}")
    if "low" in p and not p["low"] < p["high"]:
        raise ConfigError(
            _label(name), f"needs low < high, got low = {p['low']:g}, high = {p['high']:g}"
        )
    if kind == "lognormal" and p["mean"] <= 0:
        raise ConfigError(_label(name, "mean"), f"a lognormal needs mean > 0, got {p['mean']:g}")
    if kind == "loguniform" and p["low"] <= 0:
        raise ConfigError(_label(name, "low"), f"a loguniform needs low > 0, got {p['low']:g}")
    if relative:
        if configured is None:
            return Distribution(str(name), key, tmd, kind, p, True)  # scaled with the case
        if configured == 0:
            raise ConfigError(_label(name, "relative"), f"{key.path} is configured as 0: "
                              "relative parameters need a nonzero value")  # fmt: skip
        p = {n: (v * abs(configured) if n == "std" else v * configured) for n, v in p.items()}
        if configured < 0 and "low" in p:
            p["low"], p["high"] = p["high"], p["low"]
    if "low" in p:
        for n in ("low", "high"):
            if key.out_of_range(p[n]):
                raise ConfigError(
                    _label(name, n),
                    f"{p[n]:g} {key.unit} lies outside {key.path}'s range "
                    f"{key.range_text()}".rstrip(),
                )
    if kind in ("lognormal", "loguniform") and min(p.values()) <= 0:
        raise ConfigError(_label(name), f"a relative {kind} needs a positive configured value")
    return Distribution(str(name), key, tmd, kind, p, relative)


def configured_value(case: Case, d: Distribution) -> float:
    """The configured value of ``d``'s key in ``case`` (the nominal design)."""
    path = d.key.path
    if path in _CASE_FIELDS:
        v = getattr(case, _CASE_FIELDS[path])
        if isinstance(v, tuple):
            if len(set(v)) > 1:
                raise ConfigError(
                    _label(d.name), "the cables have different pretensions: a distribution "
                    "sets one value for every cable",
                )  # fmt: skip
            v = v[0]
        return float(v)
    if d.key.section == "tmd":
        return float(getattr(_tmd_of(case, d), d.key.name))
    return float(getattr(getattr(case, _OBJECT_SECTIONS[d.key.section]), d.key.name))


def _tmd_of(case: Case, d: Distribution):
    tmds = (case.tmd, *case.extra_tmds)
    if d.tmd >= len(tmds):
        raise ConfigError(
            _label(d.name), f"the configuration has {len(tmds)} TMD(s); the index must be 1 "
            f"to {len(tmds)}",
        )  # fmt: skip
    if len(tmds) > 1 and not _TMD_INDEXED.fullmatch(d.name) and not d.relative:
        raise ConfigError(
            _label(d.name), f"the configuration has {len(tmds)} TMDs ([[tmd]]): say which, "
            f'e.g. "tmd.1.{d.key.name}" (or make it relative = true: the same tolerance on '
            "every TMD)",
        )  # fmt: skip
    return tmds[d.tmd]


def _every_tmd(d: Distribution, n_tmds: int) -> bool:
    """A relative ``tmd.<name>`` of a case with several TMDs: one tolerance on all."""
    return n_tmds > 1 and d.key.section == "tmd" and not _TMD_INDEXED.fullmatch(d.name)


def distributions(table: Mapping[str, Any], case: Case) -> tuple[Distribution, ...]:
    """The table's distributions for ``case`` (relative parameters scaled by the
    configured values), in the table's order; ConfigError naming the entry."""
    if not table:
        raise ConfigError(_LABEL, "is empty: give at least one uncertain key "
                          '(e.g. "tmd.stiffness" = {kind = "uniform", low = 17, high = 19})')  # fmt: skip
    out = []
    for name, spec in table.items():
        d = parse_one(name, spec, configured=None)
        d = parse_one(name, spec, configured=configured_value(case, d))
        out.append(d)
    names = [(d.key.path, d.tmd) for d in out]
    if len(set(names)) < len(names):
        raise ConfigError(_LABEL, "names one key twice (tmd.stiffness and tmd.1.stiffness are "
                          "the same key)")  # fmt: skip
    return tuple(out)


def check_samples(dists: tuple[Distribution, ...], values: np.ndarray) -> None:
    """Refuse a sample outside its key's declared range (``values``: shape (n, d), the
    keys' units), naming the key, the sample (1-based) and its value."""
    for j, d in enumerate(dists):
        col = values[:, j]
        k = d.key
        bad = np.zeros(col.shape, dtype=bool)
        if k.lo is not None:
            bad |= (col <= k.lo) if k.lo_open else (col < k.lo)
        if k.hi is not None:
            bad |= (col >= k.hi) if k.hi_open else (col > k.hi)
        if bad.any():
            i = int(np.argmax(bad))
            raise ConfigError(
                _label(d.name),
                f"sample {i + 1} is {col[i]:g} {k.unit}, outside {k.path}'s range "
                f"{k.range_text()} ({int(bad.sum())} of {col.size} samples); samples are "
                "refused, not clipped: use a truncated_normal (or uniform) inside the range",
            )


def sampled_case(case: Case, dists: tuple[Distribution, ...], row: np.ndarray) -> Case:
    """``case`` with the keys of ``dists`` set to ``row`` (shape (d,), keys' units).

    One :meth:`Case.replace`, so every condition between keys is checked as for a
    configured case (a ConfigError names the key)."""
    fields: dict[str, Any] = {}
    tmds = list((case.tmd, *case.extra_tmds))
    objs: dict[str, dict[str, float]] = {}
    tmd_changes: dict[int, dict[str, float]] = {}
    for d, v in zip(dists, row.tolist(), strict=True):
        path = d.key.path
        if path in _CASE_FIELDS:
            fields[_CASE_FIELDS[path]] = v
        elif _every_tmd(d, len(tmds)):  # relative: every TMD's value times one factor
            f = v / getattr(tmds[0], d.key.name)
            for j, t in enumerate(tmds):
                tmd_changes.setdefault(j, {})[d.key.name] = getattr(t, d.key.name) * f
        elif d.key.section == "tmd":
            tmd_changes.setdefault(d.tmd, {})[d.key.name] = v
        else:
            objs.setdefault(_OBJECT_SECTIONS[d.key.section], {})[d.key.name] = v
    for j, ch in tmd_changes.items():
        tmds[j] = replace(tmds[j], **ch)
    if tmd_changes:
        fields["tmd"], fields["extra_tmds"] = tmds[0], tuple(tmds[1:])
    for attr, ch in objs.items():
        fields[attr] = replace(getattr(case, attr), **ch)
    return case.replace(**fields)
