"""The electromagnetic TMD study (``cdpr-tmd electromagnetic``,
``docs/electromagnetic.md``): settling time and harvested energy against the load
resistance R_l, without and with friction, and their optima."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import em_load_resistances
from cdpr_tmd.config.keys import KEYS
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import Case
from cdpr_tmd.numerics.status import Status
from cdpr_tmd.output.plots import drawing, finite_or_nan, plt  # pyplot, Agg backend
from cdpr_tmd.output.report import fmt_exp, fmt_num
from cdpr_tmd.output.text import fmt
from cdpr_tmd.studies.electromagnetic import SCHEMA, em_key, em_optimum, run_em_study


@dataclass(frozen=True)
class EMSettings:
    """The study's inputs: the case, Coulomb friction F_c of the curves with friction
    (N), the TMD's parasitic mechanical damping (N s/m), its stiffness rule
    (``tuning``), the load resistances R_l (ohm) and the configuration text."""

    case: Case
    friction: float
    parasitic_damping: float
    tuning: str
    load_resistances: tuple[float, ...]
    toml: str

    @property
    def size(self) -> int:
        """2 x R_l values (without and with friction) + 2 (at the Den Hartog R_l) + 1
        (no TMD)."""
        return 2 * len(self.load_resistances) + 3


def settings(r: Resolved) -> EMSettings:
    """From ``[electromagnetic]``, every value checked (ConfigError naming the key)."""
    s = r.raw["electromagnetic"]
    tuning = s["tuning"]
    opts = KEYS["electromagnetic.tuning"].options()
    if tuning not in opts:  # validate_tree checks it too; a hand-made cfg may not
        raise ConfigError("electromagnetic.tuning", f"must be one of {opts}, got {tuning!r}")
    return EMSettings(
        case=r.case,
        friction=KEYS["electromagnetic.friction"].check(s["friction"]),
        parasitic_damping=KEYS["electromagnetic.parasitic_damping"].check(s["parasitic_damping"]),
        tuning=tuning,
        load_resistances=tuple(float(v) for v in em_load_resistances(r.raw)),
        toml=r.toml,
    )


def key(s: EMSettings) -> str:
    return em_key(s.case, np.asarray(s.load_resistances), (0.0, s.friction), s.tuning, s.toml)


def compute(s: EMSettings, backend, progress):
    return run_em_study(s.case, s.load_resistances, s.friction,
                        parasitic_damping=s.parasitic_damping, tuning=s.tuning,
                        config_toml=s.toml, created=utc_now(), progress=progress,
                        backend=backend)  # fmt: skip


def summarise(s: EMSettings, ds) -> dict:
    """:func:`~cdpr_tmd.studies.electromagnetic.em_optimum` of the results, with
    ``load_resistance_range`` (first and last R_l, ohm), ``n_load_resistances`` and
    ``tmd`` (``mass`` kg, ``stiffness`` N/m, ``parasitic_damping`` N s/m,
    ``force_constant`` N/A, ``coil_resistance`` ohm, ``inductance`` H,
    ``friction_velocity`` m/s, ``tuning``)."""
    a = ds.attrs
    rl = s.load_resistances
    return {
        **em_optimum(ds),
        "load_resistance_range": [rl[0], rl[-1]],
        "n_load_resistances": len(rl),
        "tmd": {
            "mass": float(a["tmd_mass"]),
            "stiffness": float(a["tmd_stiffness"]),
            "parasitic_damping": float(a["tmd_parasitic_damping"]),
            "force_constant": float(a["force_constant"]),
            "coil_resistance": float(a["coil_resistance"]),
            "inductance": float(a["inductance"]),
            "friction_velocity": float(a["friction_velocity"]),
            "tuning": str(a["tuning"]),
        },
    }


def lines(s: dict) -> list[str]:
    t = s["tmd"]
    out = [
        f"TMD m_a {t['mass']:g} kg, k_a {t['stiffness']:.5g} N/m ({t['tuning']}), parasitic "
        f"b_a {t['parasitic_damping']:g} N s/m, K {t['force_constant']:g} N/A, R_c "
        f"{t['coil_resistance']:g} ohm, L {t['inductance']:g} H; no TMD "
        f"{fmt(s['settling_time_no_tmd'], ' s')}",
        f"Den Hartog b_a {s['den_hartog_damping']:.5g} N s/m: R_l "
        f"{fmt(s['den_hartog_load_resistance'], ' ohm')}",
    ]
    for c in s["curves"]:
        out.append(
            f"  friction {c['friction']:g} N: settling optimum R_l "
            f"{fmt(c['optimum_load_resistance'], ' ohm')} "
            f"({fmt(c['optimum_settling_time'], ' s', 4)}, harvest "
            f"{fmt(c.get('harvested_energy'), ' J', 4)}); largest harvest "
            f"{fmt(c['best_harvested_energy'], ' J', 4)} at R_l "
            f"{fmt(c['best_harvest_load_resistance'], ' ohm')}; at the Den Hartog R_l "
            f"{fmt(c['settling_time_den_hartog'], ' s', 4)}"
        )
    return out


def applies(case: Case) -> tuple[str, str] | None:
    from cdpr_tmd.model.systems import candidates

    if len(case.tmds) > 1:
        return "tmd", ("it makes the configured TMD electromagnetic, and several TMDs must "
                       "each be mechanical")  # fmt: skip
    if not any(s.takes("electromagnetic", 1) for s in candidates(case.model)):
        return "model.kind", f'model.kind = "{case.model}" has no electromagnetic variant'
    return None


# -- figures and report section ----------------------------------------
def figures(ds) -> dict[str, Figure]:
    """The electromagnetic study's figures from its dataset (unsaved):
    ``em_settling_time`` and ``em_harvested_energy`` against the load resistance R_l
    (log axis), one curve without and one with friction, with Den Hartog's R_l marked.

    Points that did not settle are left out of the settling-time curve and counted in
    its legend; the optimum of each curve (shortest settling time, largest harvest) is
    circled.
    """
    figs: dict[str, Figure] = {}
    rl = np.asarray(ds["load_resistance"].values, dtype=float)
    fr = np.asarray(ds["friction"].values, dtype=float)
    r_dh = float(ds.attrs.get("den_hartog_load_resistance", np.nan))
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    for stem, var, ylab, unit, best, title in (
        ("em_settling_time", "settling_time", "settling time (s)", "s", np.nanargmin,
         "Settling time of the electromagnetic TMD"),
        ("em_harvested_energy", "harvested_energy", "harvested energy per impulse (J)", "J",
         np.nanargmax, "Energy harvested in the load resistance"),
    ):  # fmt: skip
        with drawing(stem):
            fig, ax = plt.subplots(figsize=(6.5, 4.5))
            for j, f in enumerate(fr):
                v = finite_or_nan(ds[var].values[j])
                if var == "settling_time":
                    v = np.where(ds["status"].values[j] == Status.SETTLED.value, v, np.nan)
                n_bad = int((~np.isfinite(v)).sum())
                label = "no friction" if f == 0.0 else f"friction $F_c$ = {f:g} N"
                label += f" ({n_bad} not settled)" if n_bad and var == "settling_time" else ""
                c = colours[j % len(colours)]
                ax.plot(rl, v, ".-", color=c, lw=1.0, label=label)
                if np.isfinite(v).any():
                    i = int(best(v))
                    ax.plot(rl[i], v[i], "o", ms=11, mfc="none", color=c,
                            label=f"optimum: $R_l$ = {rl[i]:.3g} $\\Omega$, {v[i]:.3g} {unit}")  # fmt: skip
            if np.isfinite(r_dh):
                ax.axvline(r_dh, color="0.4", ls="--", lw=1.0,
                           label=f"Den Hartog damping: $R_l$ = {r_dh:.3g} $\\Omega$")  # fmt: skip
            if var == "settling_time":
                t0 = float(ds["settling_time_no_tmd"].values)
                if np.isfinite(t0):
                    ax.set_title(f"{title} (no TMD: {t0:.1f} s)", fontsize=10)
                else:
                    ax.set_title(f"{title} (no TMD: not settled)", fontsize=10)
                if np.isfinite(finite_or_nan(ds[var].values)).any():
                    ax.set_yscale("log")
            else:
                ax.set_title(title, fontsize=10)
            ax.set_xscale("log")
            ax.set_xlabel(r"load resistance $R_l$ ($\Omega$)")
            ax.set_ylabel(ylab)
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7)
            fig.tight_layout()
        figs[stem] = fig
    return figs


def report(summary: dict) -> list[tuple]:
    """The electromagnetic TMD study's section (``cdpr-tmd electromagnetic``;
    ``docs/electromagnetic.md``) from
    the electromagnetic study's summary (:mod:`cdpr_tmd.catalog.electromagnetic`)."""
    t = summary["tmd"]
    lo, hi = summary["load_resistance_range"]
    curves = summary["curves"]
    text = (
        f"The configured TMD made electromagnetic: m_a {t['mass']:g} kg, k_a "
        f"{fmt_num(t['stiffness'])} N/m (tuning {t['tuning']}), parasitic damping "
        f"{t['parasitic_damping']:g} N s/m, coil K {t['force_constant']:g} N/A, R_c "
        f"{t['coil_resistance']:g} ohm, L {t['inductance']:g} H; the load resistance R_l "
        f"over {summary['n_load_resistances']} log-spaced values from {lo:g} to {hi:g} ohm, "
        f"without and with Coulomb friction. No TMD: {fmt_num(summary['settling_time_no_tmd'])} "
        f"s. Den Hartog's damping {fmt_num(summary['den_hartog_damping'])} N s/m is R_l = "
        f"{fmt_num(summary['den_hartog_load_resistance'])} ohm. Harvested: the energy "
        f"dissipated in R_l over the response. {summary['n_simulations']} simulations."
    )
    edge = {True: " (edge)", False: ""}
    rows = [
        ("settling-optimal R_l (ohm)",
         lambda c: fmt_num(c["optimum_load_resistance"]) + edge[bool(c.get("optimum_at_edge"))]),
        ("its settling time (s)", lambda c: fmt_num(c["optimum_settling_time"])),
        ("its reduction against no TMD (%)", lambda c: fmt_num(c.get("reduction_percent"))),
        ("coil damping K^2 / (R_c + R_l) there (N s/m)",
         lambda c: fmt_num(c.get("optimum_coil_damping"))),
        ("harvested there (J)", lambda c: fmt_num(c.get("harvested_energy"))),
        ("harvested there / initial energy", lambda c: fmt_num(c.get("harvested_fraction"))),
        ("harvest-optimal R_l (ohm)", lambda c: fmt_num(c["best_harvest_load_resistance"])),
        ("its harvest (J)", lambda c: fmt_num(c["best_harvested_energy"])),
        ("its settling time (s)", lambda c: fmt_num(c["settling_time_at_best_harvest"])),
        ("settling time at Den Hartog's R_l (s)", lambda c: fmt_num(c["settling_time_den_hartog"])),
        ("harvest at Den Hartog's R_l (J)", lambda c: fmt_num(c["harvested_energy_den_hartog"])),
        ("R_l values not settled", lambda c: str(c["n_not_settled"])),
        ("largest energy-balance residual / initial energy",
         lambda c: fmt_exp(c["max_balance_residual"])),
    ]  # fmt: skip
    head = ["quantity", *(f"friction {c['friction']:g} N" for c in curves)]
    return [
        ("h2", "Electromagnetic TMD: settling time and harvested energy against the load"),
        ("p", text),
        ("table", head, [[name, *(cell(c) for c in curves)] for name, cell in rows]),
    ]


STUDY = Study(
    name="electromagnetic",
    kernels=("nonlinear_em",),
    title="cdpr-tmd: the electromagnetic TMD study",
    help="electromagnetic TMD: settling time and harvested energy against the load "
    "resistance, without and with friction",
    docs="docs/electromagnetic.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="electromagnetic.n_load_resistances",
    size_detail=lambda s: (
        f"2 x {len(s.load_resistances)} load resistances (without and with friction) + 3"
    ),
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=figures,
    report=report,
    lines=lines,
    applies=applies,
    tiny=("electromagnetic.n_load_resistances=3",),
)
