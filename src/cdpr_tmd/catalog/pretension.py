"""The pretension study (``cdpr-tmd pretension``, ``docs/pretension.md``): settling time
against the cable pretension, without a TMD, with the configured TMD and with the TMD
re-optimised at each pretension, and the actuator forces it costs."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from cdpr_tmd._util import finite_or_none as _num
from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import pretension_search, pretension_study_size, pretension_values
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import drawing, finite_or_nan, plt  # pyplot, Agg backend
from cdpr_tmd.output.report import fmt_num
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


# -- figures and report section ----------------------------------------
def figures(ds) -> dict[str, Figure]:
    """The pretension study (``pretension`` -> figure, unsaved): settling time against
    the cable pretension without a TMD, with the configured TMD and with the TMD
    re-optimised at each pretension (left); what it costs, the actuators' static load
    and the largest cable tension of the response (right)."""
    figs: dict[str, Figure] = {}
    with drawing("pretension"):
        pt = np.asarray(ds["pretension"].values, dtype=float)
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
        for var, label, style in (
            ("settling_time_no_tmd", "no TMD", "k-o"),
            ("settling_time_tmd", "configured TMD (k_a, b_a fixed)", "C0-s"),
            ("settling_time_optimum", "TMD re-optimised at each pretension", "C3-^"),
        ):
            ts = finite_or_nan(ds[var].values)
            n_bad = int((~np.isfinite(ts)).sum())
            ax.plot(pt, ts, style, ms=4, lw=1,
                    label=label + (f" ({n_bad} not settled)" if n_bad else ""))  # fmt: skip
        if np.isfinite(finite_or_nan(ds["settling_time_no_tmd"].values)).any():
            ax.set_yscale("log")
        ax.set_xlabel("cable pretension (N)")
        ax.set_ylabel("settling time (s)")
        ax.set_title(
            f"Settling time at ({ds.attrs['pose_x']:g}, {ds.attrs['pose_y']:g}) m, "
            f"TMD mass {ds.attrs['tmd_mass']:g} kg",
            fontsize=10,
        )
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
        ax2.plot(pt, ds["static_tension_sum"].values, "k-", label="sum of static tensions")
        ax2.plot(pt, ds["peak_tension_no_tmd"].values, "k--o", ms=3,
                 label="largest cable tension, no TMD")  # fmt: skip
        ax2.plot(pt, ds["peak_tension_optimum"].values, "C3--^", ms=3,
                 label="largest cable tension, re-optimised TMD")  # fmt: skip
        ax2.set_xlabel("cable pretension (N)")
        ax2.set_ylabel("force (N)")
        ax2.set_title("What it costs the actuators", fontsize=10)
        ax2.grid(alpha=0.3)
        ax2.legend(fontsize=7)
        fig.tight_layout()
    figs["pretension"] = fig
    return figs


def report(summary: dict) -> list[tuple]:
    """The pretension study's section (``cdpr-tmd pretension``; ``docs/pretension.md``)
    from the pretension study's summary (:mod:`cdpr_tmd.catalog.pretension`)."""
    rows = summary["rows"]
    x, y = summary["pose"]
    head = ["pretension (N)", "f (Hz)", "T_s no TMD (s)", "T_s configured TMD (s)",
            "T_s re-optimised TMD (s)", "k_a (N/m)", "b_a (N s/m)", "static sum (N)",
            "peak tension, no TMD (N)", "peak tension, TMD (N)"]  # fmt: skip
    table = [
        [
            fmt_num(r["pretension"]), fmt_num(r["natural_frequency_hz"]),
            fmt_num(r["settling_time_no_tmd"]), fmt_num(r["settling_time_tmd"]),
            fmt_num(r["settling_time_optimum"]) + (" (edge)" if r["optimum_at_edge"] else ""),
            fmt_num(r["optimum_stiffness"]), fmt_num(r["optimum_damping"]),
            fmt_num(r["static_tension_sum"]), fmt_num(r["peak_tension_no_tmd"]),
            fmt_num(r["peak_tension_optimum"]),
        ]
        for r in rows
    ]  # fmt: skip
    b: list[tuple] = [
        ("h2", "Cable pretension against a TMD"),
        (
            "p",
            f"At ({x:g}, {y:g}) m, every cable at the same pretension; TMD mass "
            f"{summary['tmd_mass']:g} kg. 'Configured TMD' keeps the configured k_a and b_a "
            "(detuned as the platform stiffens); 're-optimised' searches k_a and b_a again at "
            "each pretension (grid refinement around the closed-form tunings; '(edge)': the "
            "best point lies on the coarse box's edge). Peak tension: the largest cable "
            "tension of the free response, at its peak displacement. "
            f"{summary['n_simulations']} simulations.",
        ),  # fmt: skip
        ("table", head, table),
    ]
    ok_no = [r for r in rows if r["settling_time_no_tmd"] is not None]
    ok_opt = [r for r in rows if r["settling_time_optimum"] is not None]
    if ok_no and ok_opt:
        lo, hi = rows[0], rows[-1]
        best_opt = min(ok_opt, key=lambda r: r["settling_time_optimum"])
        text = (
            f"From {fmt_num(lo['pretension'])} to {fmt_num(hi['pretension'])} N the settling time "
            f"without a TMD goes from {fmt_num(lo['settling_time_no_tmd'])} to "
            f"{fmt_num(hi['settling_time_no_tmd'])} s; with the re-optimised TMD from "
            f"{fmt_num(lo['settling_time_optimum'])} to {fmt_num(hi['settling_time_optimum'])} s "
            f"(shortest {fmt_num(best_opt['settling_time_optimum'])} s at "
            f"{fmt_num(best_opt['pretension'])} N)."
        )
        b.append(("p", text))
    return b


STUDY = Study(
    name="pretension",
    title="cdpr-tmd: cable pretension study",
    help="settling time against the cable pretension, without a TMD, with the configured "
    "TMD and with the TMD re-optimised at each pretension",
    docs="docs/pretension.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="pretension.n/pretension.search_points",
    size_detail=lambda s: (
        f"{len(s.values)} pretensions x (3 + search_rounds x search_points^2 = "
        f"{3 + s.rounds * s.points**2})"
    ),
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=figures,
    report=report,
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
