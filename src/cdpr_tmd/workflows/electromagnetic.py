"""``cdpr-tmd electromagnetic``: the electromagnetic TMD study end to end (the R_l grid
without and with friction, its results file, figures and a short Markdown report;
``docs/electromagnetic.md``)."""

from __future__ import annotations

import time
from pathlib import Path

from cdpr_tmd._util import utc_now
from cdpr_tmd.config import case_from_config, config_to_toml
from cdpr_tmd.config.grids import em_load_resistances
from cdpr_tmd.config.keys import KEYS
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.fileio import confined
from cdpr_tmd.studies.electromagnetic import em_key, em_optimum, run_em_study
from cdpr_tmd.workflows.common import reuse_or_run, study_summary


def em_settings(cfg: dict) -> dict:
    """The ``[electromagnetic]`` keys of a resolved configuration, checked: ``friction``
    (N), ``parasitic_damping`` (N s/m), ``tuning`` and the ``load_resistances`` (ohm)."""
    s = cfg["electromagnetic"]
    tuning = s["tuning"]
    opts = KEYS["electromagnetic.tuning"].options()
    if tuning not in opts:  # validate_tree checks it too; a hand-made cfg may not
        raise ConfigError("electromagnetic.tuning", f"must be one of {opts}, got {tuning!r}")
    return {
        "friction": KEYS["electromagnetic.friction"].check(s["friction"]),
        "parasitic_damping": KEYS["electromagnetic.parasitic_damping"].check(
            s["parasitic_damping"]
        ),
        "tuning": tuning,
        "load_resistances": em_load_resistances(cfg),
    }


def electromagnetic_study(cfg: dict, out_dir: str | Path, *, quiet: bool = False) -> dict:
    """Run (or reuse) the electromagnetic study and draw its figures.

    Writes ``<out_dir>/electromagnetic.nc`` atomically (reused when made from the same
    inputs and intact), the figures ``em_settling_time`` and ``em_harvested_energy``
    and ``electromagnetic.md``.

    Returns
    -------
    dict
        :func:`~cdpr_tmd.studies.electromagnetic.em_optimum` of the results, with
        ``file``, ``figures``, ``report``, ``n_simulations``, ``n_computed``,
        ``elapsed_s``, ``load_resistance_range`` (first and last R_l, ohm),
        ``n_load_resistances`` and
        ``tmd`` (the study's TMD: ``mass`` kg, ``stiffness`` N/m,
        ``parasitic_damping`` N s/m, ``force_constant`` N/A, ``coil_resistance`` ohm,
        ``inductance`` H, ``friction_velocity`` m/s, ``tuning``).
    """
    case = case_from_config(cfg)
    s = em_settings(cfg)
    out_dir = Path(out_dir)
    toml = config_to_toml(cfg)
    rl = s["load_resistances"]
    key = em_key(case, rl, (0.0, s["friction"]), s["tuning"], toml)
    path = confined(out_dir, "electromagnetic.nc")
    t0 = time.perf_counter()
    ds, computed = reuse_or_run(
        path, key, "electromagnetic", 2 * rl.size + 3, quiet,
        lambda update: run_em_study(case, rl, s["friction"],
                                    parasitic_damping=s["parasitic_damping"], tuning=s["tuning"],
                                    config_toml=toml, created=utc_now(), progress=update),
    )  # fmt: skip
    a = ds.attrs
    fields = {
        **em_optimum(ds),
        "load_resistance_range": [float(rl[0]), float(rl[-1])],
        "n_load_resistances": int(rl.size),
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
    return study_summary("electromagnetic", ds, path, computed, t0, fields)
