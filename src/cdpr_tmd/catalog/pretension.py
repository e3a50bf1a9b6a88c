"""The pretension study (``cdpr-tmd pretension``, ``docs/pretension.md``): settling time
against the cable pretension, without a TMD, with the configured TMD and with the TMD
re-optimised at each pretension, and the actuator forces it costs."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cdpr_tmd._util import finite_or_none as _num
from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import pretension_search, pretension_study_size, pretension_values
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import plot_pretension
from cdpr_tmd.output.report import pretension_blocks
from cdpr_tmd.output.text import fmt
from cdpr_tmd.studies.pretension import SCHEMA, pretension_key, run_pretension_study


@dataclass(frozen=True)
class PretensionSettings:
    """The pretension study's inputs: the case, the pretensions (N), the re-optimisation
    grid (``points`` per axis, ``rounds``), its size and the configuration text."""

    case: Case
    values: tuple[float, ...]
    points: int
    rounds: int
    size: int
    toml: str


def settings(r: Resolved) -> PretensionSettings:
    """From ``[pretension]``; a pretension the model cannot take is refused (ConfigError
    naming ``pretension.min`` / ``pretension.max``)."""
    values = pretension_values(r.raw)
    points, rounds = pretension_search(r.raw)
    for v in (values[0], values[-1]):
        r.case.replace(pretension=float(v))
    return PretensionSettings(r.case, tuple(float(v) for v in values), points, rounds,
                              pretension_study_size(r.raw), r.toml)  # fmt: skip


def key(s: PretensionSettings) -> str:
    return pretension_key(s.case, np.asarray(s.values), (s.points, s.rounds), s.toml)


def compute(s: PretensionSettings, backend, progress):
    return run_pretension_study(s.case, s.values, points=s.points, rounds=s.rounds,
                                config_toml=s.toml, created=utc_now(), progress=progress,
                                backend=backend)  # fmt: skip


def rows(ds) -> list[dict]:
    """The study's results per pretension, JSON-ready (NaN becomes None)."""
    out = []
    for j, pt in enumerate(ds["pretension"].values):
        v = lambda name, j=j: _num(ds[name].values[j])  # noqa: E731
        out.append(
            {
                "pretension": float(pt),
                "natural_frequency_hz": float(ds["natural_frequency"].values[j]) / (2 * math.pi),
                "settling_time_no_tmd": v("settling_time_no_tmd"),
                "settling_time_tmd": v("settling_time_tmd"),
                "settling_time_optimum": v("settling_time_optimum"),
                "optimum_stiffness": v("optimum_stiffness"),
                "optimum_damping": v("optimum_damping"),
                "optimum_at_edge": bool(ds["optimum_at_edge"].values[j]),
                "static_tension_sum": float(ds["static_tension_sum"].values[j]),
                "peak_tension_no_tmd": v("peak_tension_no_tmd"),
                "peak_tension_optimum": v("peak_tension_optimum"),
            }
        )
    return out


def summarise(s: PretensionSettings, ds) -> dict:
    """``pose`` (m), ``tmd_mass`` (kg) and ``rows`` (:func:`rows`)."""
    return {"pose": [s.case.x, s.case.y], "tmd_mass": s.case.tmd.mass, "rows": rows(ds)}


def best_rows(rows: list[dict]) -> dict:
    """The pretension of shortest settling time without and with the re-optimised TMD
    (``{"no_tmd": row or None, "optimum": row or None}``)."""
    out = {}
    for name, var in (("no_tmd", "settling_time_no_tmd"), ("optimum", "settling_time_optimum")):
        ok = [r for r in rows if r[var] is not None]
        out[name] = min(ok, key=lambda r: r[var]) if ok else None
    return out


def lines(s: dict) -> list[str]:
    out = []
    for r in s["rows"]:
        out.append(
            f"  {r['pretension']:8.4g} N: no TMD {fmt(r['settling_time_no_tmd'], ' s', 4)}, "
            f"configured TMD {fmt(r['settling_time_tmd'], ' s', 4)}, re-optimised "
            f"{fmt(r['settling_time_optimum'], ' s', 4)} (k_a {fmt(r['optimum_stiffness'], '', 4)}"
            f" N/m, b_a {fmt(r['optimum_damping'], '', 4)} N s/m); peak tension "
            f"{fmt(r['peak_tension_no_tmd'], ' N', 4)}"
        )
    return out


def applies(case: Case) -> tuple[str, str] | None:
    if len(case.tmds) > 1:
        return "tmd", "its TMD re-optimisation at each pretension takes one TMD"
    return None


STUDY = Study(
    name="pretension",
    title="cdpr-tmd: cable pretension study",
    help="settling time against the cable pretension, without a TMD, with the configured "
    "TMD and with the TMD re-optimised at each pretension",
    docs="docs/pretension.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="pretension.n/pretension.search_points",
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=plot_pretension,
    report=pretension_blocks,
    lines=lines,
    applies=applies,
    tiny=(
        "pretension.min=20",
        "pretension.max=200",
        "pretension.n=2",
        "pretension.search_points=2",
        "pretension.search_rounds=1",
    ),
)
