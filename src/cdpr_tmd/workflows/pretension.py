"""``cdpr-tmd pretension``: settling time against the cable pretension, without a TMD,
with the configured TMD and with the TMD re-optimised at each pretension, and the
actuator forces it costs (``docs/pretension.md``); results file, figure and a short
Markdown report of their own."""

from __future__ import annotations

import math
import time
from pathlib import Path

from cdpr_tmd._util import finite_or_none as _num
from cdpr_tmd._util import utc_now
from cdpr_tmd.config import case_from_config, config_to_toml
from cdpr_tmd.config.grids import pretension_search, pretension_study_size, pretension_values
from cdpr_tmd.fileio import confined
from cdpr_tmd.studies.pretension import pretension_key, run_pretension_study
from cdpr_tmd.workflows.common import reuse_or_run, study_summary


def pretension_rows(ds) -> list[dict]:
    """The study's results per pretension, JSON-ready (NaN becomes None)."""
    rows = []
    for j, pt in enumerate(ds["pretension"].values):
        rows.append(
            {
                "pretension": float(pt),
                "natural_frequency_hz": float(ds["natural_frequency"].values[j]) / (2 * math.pi),
                "settling_time_no_tmd": _num(ds["settling_time_no_tmd"].values[j]),
                "settling_time_tmd": _num(ds["settling_time_tmd"].values[j]),
                "settling_time_optimum": _num(ds["settling_time_optimum"].values[j]),
                "optimum_stiffness": _num(ds["optimum_stiffness"].values[j]),
                "optimum_damping": _num(ds["optimum_damping"].values[j]),
                "optimum_at_edge": bool(ds["optimum_at_edge"].values[j]),
                "static_tension_sum": float(ds["static_tension_sum"].values[j]),
                "peak_tension_no_tmd": _num(ds["peak_tension_no_tmd"].values[j]),
                "peak_tension_optimum": _num(ds["peak_tension_optimum"].values[j]),
            }
        )
    return rows


def pretension_inputs(cfg: dict) -> tuple:
    """The study's case, pretensions (N) and ``(search_points, search_rounds)`` from
    ``cfg``, checked before any work (a pretension the model cannot take is refused)."""
    case = case_from_config(cfg)
    values = pretension_values(cfg)
    search = pretension_search(cfg)
    for v in (values[0], values[-1]):
        case.replace(pretension=float(v))
    return case, values, search


def pretension_study(cfg: dict, out_dir: str | Path, *, quiet: bool = False) -> dict:
    """Run (or reuse) the pretension study of ``cfg`` into ``<out_dir>/pretension.nc``
    with its figure and ``pretension.md``.

    Returns
    -------
    dict
        ``file``, ``figures``, ``report``, ``n_simulations``, ``n_computed``,
        ``elapsed_s``, ``pose`` (m), ``tmd_mass`` (kg) and ``rows``
        (:func:`pretension_rows`).
    """
    case, values, (points, rounds) = pretension_inputs(cfg)
    out_dir = Path(out_dir)
    toml = config_to_toml(cfg)
    key = pretension_key(case, values, (points, rounds), toml)
    path = confined(out_dir, "pretension.nc")
    t0 = time.perf_counter()
    ds, computed = reuse_or_run(
        path, key, "pretension", pretension_study_size(cfg), quiet,
        lambda update: run_pretension_study(case, values, points=points, rounds=rounds,
                                            config_toml=toml, created=utc_now(),
                                            progress=update),
    )  # fmt: skip
    rows = pretension_rows(ds)
    fields = {"pose": [case.x, case.y], "tmd_mass": case.tmd.mass, "rows": rows}
    return study_summary("pretension", ds, path, computed, t0, fields)


def best_rows(rows: list[dict]) -> dict:
    """The pretension of shortest settling time without and with the re-optimised TMD
    (``{"no_tmd": row or None, "optimum": row or None}``)."""
    out = {}
    for name, var in (("no_tmd", "settling_time_no_tmd"), ("optimum", "settling_time_optimum")):
        ok = [r for r in rows if r[var] is not None]
        out[name] = min(ok, key=lambda r: r[var]) if ok else None
    return out


__all__ = ["best_rows", "pretension_inputs", "pretension_rows", "pretension_study"]
