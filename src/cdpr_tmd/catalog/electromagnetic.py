"""The electromagnetic TMD study (``cdpr-tmd electromagnetic``,
``docs/electromagnetic.md``): settling time and harvested energy against the load
resistance R_l, without and with friction, and their optima."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import em_load_resistances
from cdpr_tmd.config.keys import KEYS
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import plot_electromagnetic
from cdpr_tmd.output.report import electromagnetic_blocks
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
    from cdpr_tmd.model.case import EM_SYSTEM_KINDS

    if len(case.tmds) > 1:
        return "tmd", ("it makes the configured TMD electromagnetic, and several TMDs must "
                       "each be mechanical")  # fmt: skip
    if case.model not in EM_SYSTEM_KINDS:
        return "model.kind", f'model.kind = "{case.model}" has no electromagnetic variant'
    return None


STUDY = Study(
    name="electromagnetic",
    title="cdpr-tmd: the electromagnetic TMD study",
    help="electromagnetic TMD: settling time and harvested energy against the load "
    "resistance, without and with friction",
    docs="docs/electromagnetic.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="electromagnetic.n_load_resistances",
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=plot_electromagnetic,
    report=electromagnetic_blocks,
    lines=lines,
    applies=applies,
    tiny=("electromagnetic.n_load_resistances=3",),
)
