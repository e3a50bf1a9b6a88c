"""The frequency study (``cdpr-tmd frequency``, ``docs/frequency.md``): the platform's
linear and nonlinear frequency response under a harmonic force, without and with the
TMD, its stability and its folds (:mod:`cdpr_tmd.studies.frequency`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.keys import KEYS
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import drawing, plt  # pyplot, Agg backend
from cdpr_tmd.output.report import fmt_num
from cdpr_tmd.studies.frequency import (
    SCHEMA,
    FrequencyGrid,
    curve_arrays,
    frequency_key,
    linear_frf,
    run_frequency_study,
    segments,
)


@dataclass(frozen=True)
class FrequencySettings:
    """The study's inputs: the case, its grid (:class:`~cdpr_tmd.studies.frequency.FrequencyGrid`:
    force levels N, frequencies Hz, harmonics, step, budgets) and the configuration text."""

    case: Case
    grid: FrequencyGrid
    toml: str


def grid_from_config(raw) -> FrequencyGrid:
    """The ``[frequency]`` table, checked (ConfigError naming the key)."""
    s = raw["frequency"]
    lv = s["force_levels"]
    levels = [lv] if not isinstance(lv, list) else list(lv)
    levels = sorted({float(KEYS["frequency.force_levels"].check(v)) for v in levels})
    f0 = KEYS["frequency.frequency_start"].check(s["frequency_start"])
    f1 = KEYS["frequency.frequency_end"].check(s["frequency_end"])
    if f1 <= f0:
        raise ConfigError(
            "frequency.frequency_end", f"must be > frequency.frequency_start ({f0:g} Hz)"
        )
    return FrequencyGrid(
        levels=tuple(levels),
        frequency_start=float(f0),
        frequency_end=float(f1),
        harmonics=int(KEYS["frequency.harmonics"].check(s["harmonics"])),
        step=float(KEYS["frequency.step"].check(s["step"])),
        max_points=int(KEYS["frequency.max_points"].check(s["max_points"])),
        linear_points=int(KEYS["frequency.linear_points"].check(s["linear_points"])),
    )


def settings(r: Resolved) -> FrequencySettings:
    """From ``[frequency]``; the linearised model is built once here, so that a case it
    cannot take is refused before any work (ConfigError naming the key)."""
    grid = grid_from_config(r.raw)
    linear_frf(r.case, np.array([grid.frequency_start]))
    return FrequencySettings(r.case, grid, r.toml)


def key(s: FrequencySettings) -> str:
    return frequency_key(s.case, s.grid, s.toml)


def compute(s: FrequencySettings, backend, progress):
    # the harmonic balance runs here (no engine simulation goes through ``backend``)
    return run_frequency_study(s.case, s.grid, config_toml=s.toml, created=utc_now(),
                               progress=progress)  # fmt: skip


def _listed(a) -> list:
    return [None if not np.isfinite(x) else float(x) for x in np.asarray(a, dtype=float)]


def summarise(s: FrequencySettings, ds) -> dict:
    """``curves`` (one per TMD state and level: ``tmd``, ``level`` N, ``frequency_hz``,
    ``amplitude_m`` = the largest |z1| over a period, ``stable``), ``folds`` (``tmd``,
    ``level``, ``frequency_hz``, ``amplitude_m``), ``linear`` (``frequency_hz``,
    ``receptance_no_tmd``, ``receptance_tmd``, m/N), ``linear_peak`` (per ``no_tmd`` /
    ``tmd``: the largest receptance, m/N, and its frequency, Hz) and ``transmissibility`` (``no_tmd``,
    ``tmd``: |Z1/Z_b| on the linear frequencies); a curve the budget or the step control
    stopped is named in ``warnings``."""
    curves, folds, warnings = [], [], []
    levels = ds["level"].values
    for i, tmd in enumerate(ds["tmd"].values):
        for j, level in enumerate(levels):
            f, a, st = curve_arrays(ds, i, j)
            curves.append({"tmd": bool(tmd), "level": float(level), "frequency_hz": _listed(f),
                           "amplitude_m": _listed(a), "stable": [bool(x) for x in st]})  # fmt: skip
            for ff, fa in zip(ds["fold_frequency_hz"].values[i, j],
                              ds["fold_amplitude"].values[i, j], strict=True):  # fmt: skip
                if np.isfinite(ff):
                    folds.append({"tmd": bool(tmd), "level": float(level),
                                  "frequency_hz": float(ff), "amplitude_m": float(fa)})  # fmt: skip
            if not ds["complete"].values[i, j]:
                warnings.append(
                    f"the curve {'with' if tmd else 'without'} the TMD at {level:g} N stopped at "
                    f"{f[-1]:.6g} Hz, before frequency.frequency_end (frequency.max_points or "
                    "frequency.step)"
                )
    return {
        "curves": curves,
        "folds": folds,
        "linear": {
            "frequency_hz": _listed(ds["linear_frequency_hz"].values),
            "receptance_no_tmd": _listed(ds["receptance_no_tmd"].values),
            "receptance_tmd": _listed(ds["receptance_tmd"].values),
        },
        "linear_peak": {
            name: {
                "receptance": float(ds.attrs[f"linear_peak_receptance_{name}"]),
                "frequency_hz": float(ds.attrs[f"linear_peak_frequency_{name}"]),
            }
            for name in ("no_tmd", "tmd")
        },  # fmt: skip
        "transmissibility": {
            "no_tmd": _listed(ds["transmissibility_no_tmd"].values),
            "tmd": _listed(ds["transmissibility_tmd"].values),
        },
        "warnings": warnings,
    }


def _peak(c: dict) -> tuple[float, float]:
    a = np.asarray(c["amplitude_m"], dtype=float)
    k = int(np.nanargmax(a))
    return float(a[k]), float(c["frequency_hz"][k])


def lines(s: dict) -> list[str]:
    out = []
    for c in s["curves"]:
        a, f = _peak(c)
        n_un = sum(1 for x in c["stable"] if not x)
        fo = [
            d["frequency_hz"]
            for d in s["folds"]
            if d["tmd"] == c["tmd"] and d["level"] == c["level"]
        ]
        out.append(
            f"  {'with' if c['tmd'] else 'no  '} TMD, F = {c['level']:g} N: peak {a * 1e3:.4g} mm at "
            f"{f:.4g} Hz, {len(c['stable'])} points ({n_un} unstable)"
            + (f", folds at {', '.join(f'{x:.4g}' for x in fo)} Hz" if fo else "")
        )
    return out


# -- figures and report section ----------------------------------------
def figures(ds) -> dict[str, Figure]:
    """``frequency``: the largest |z1| over a period against the forcing frequency, one
    panel without and one with the TMD, one colour per force level (stable solid,
    unstable dashed), the linear FRF (``F |Z1/F|``) dotted; ``frequency_linear``: the
    linearised receptance and base-motion transmissibility, without and with the TMD."""
    levels = ds["level"].values
    lf = ds["linear_frequency_hz"].values
    with drawing("frequency"):
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
        for i, ax in enumerate(axes):
            name = "tmd" if ds["tmd"].values[i] else "no_tmd"
            for j, level in enumerate(levels):
                col = f"C{j % 10}"
                f, a, st = curve_arrays(ds, i, j)
                for lo, hi, ok in segments(st):
                    ax.plot(f[lo:hi], a[lo:hi] * 1e3, color=col, ls="-" if ok else "--", lw=1.4)
                ax.plot(lf, level * ds[f"receptance_{name}"].values * 1e3, color=col, ls=":",
                        lw=1, label=f"F = {level:g} N")  # fmt: skip
                for ff, fa in zip(ds["fold_frequency_hz"].values[i, j],
                                  ds["fold_amplitude"].values[i, j], strict=True):  # fmt: skip
                    if np.isfinite(ff):
                        ax.plot(ff, fa * 1e3, "o", color=col, ms=4)
            ax.set_yscale("log")
            ax.set_xlabel("forcing frequency (Hz)")
            ax.set_title(("with" if ds["tmd"].values[i] else "without") + " the TMD", fontsize=10)
            ax.grid(alpha=0.3, which="both")
        axes[0].set_ylabel("largest |z1| over a period (mm)")
        axes[0].plot([], [], "k-", label="nonlinear, stable")
        axes[0].plot([], [], "k--", label="nonlinear, unstable")
        axes[0].plot([], [], "k:", label="linearised")
        axes[0].plot([], [], "ko", ms=4, label="fold")
        axes[0].legend(fontsize=7)
        fig.tight_layout()
    with drawing("frequency_linear"):
        fig2, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
        for name, label, style in (("no_tmd", "no TMD", "k-"), ("tmd", "with the TMD", "C3-")):
            ax.plot(lf, ds[f"receptance_{name}"].values, style, label=label)
            ax2.plot(lf, ds[f"transmissibility_{name}"].values, style, label=label)
        ax.set_ylabel("receptance |Z1/F| (m/N)")
        ax2.set_ylabel("transmissibility |Z1/Z_b|")
        for a_ in (ax, ax2):
            a_.set_yscale("log")
            a_.set_xlabel("frequency (Hz)")
            a_.grid(alpha=0.3, which="both")
            a_.legend(fontsize=7)
        ax.set_title("Linearised platform, force on the platform", fontsize=10)
        ax2.set_title("Linearised platform, motion of the frame's anchors", fontsize=10)
        fig2.tight_layout()
    return {"frequency": fig, "frequency_linear": fig2}


def report(summary: dict) -> list[tuple]:
    """The frequency study's section (``cdpr-tmd frequency``; ``docs/frequency.md``)."""
    head = ["TMD", "F (N)", "peak max|z1| (mm)", "at (Hz)", "linearised peak F max|Z1/F| (mm at Hz)", "folds (Hz)",
            "points (unstable)"]  # fmt: skip
    rows = []
    for c in summary["curves"]:
        a, f = _peak(c)
        lp = summary["linear_peak"]["tmd" if c["tmd"] else "no_tmd"]
        fo = [d["frequency_hz"] for d in summary["folds"]
              if d["tmd"] == c["tmd"] and d["level"] == c["level"]]  # fmt: skip
        rows.append([
            "yes" if c["tmd"] else "no", fmt_num(c["level"]), fmt_num(a * 1e3), fmt_num(f),
            f"{fmt_num(c['level'] * lp['receptance'] * 1e3)} at {fmt_num(lp['frequency_hz'])}",
            ", ".join(fmt_num(x) for x in fo) or "-",
            f"{len(c['stable'])} ({sum(1 for x in c['stable'] if not x)})",
        ])  # fmt: skip
    return [
        ("h2", "Frequency response"),
        (
            "p",
            "The largest |z1| over a period of the platform's periodic response to a harmonic "
            "force F cos(2 pi f t) out of the plane, by harmonic balance with pseudo-arclength "
            "continuation over the frequency (stability by Hill's method), against the "
            "linearised model's F |Z1/F|. Where the curve folds, two stable responses coexist "
            "and a slow sweep jumps at the fold frequencies (up: the higher fold; down: the "
            "lower).",
        ),
        ("table", head, rows),
    ]


def applies(case: Case) -> tuple[str, str] | None:
    if not case.tmd.enabled:
        return "tmd.enabled", "the frequency study compares the platform without and with its TMD"
    return None


STUDY = Study(
    name="frequency",
    title="cdpr-tmd: frequency response (harmonic balance)",
    help="linear and nonlinear frequency response of the platform without and with the TMD "
    "(harmonic balance, continuation, stability, folds)",
    docs="docs/frequency.md",
    settings=settings,
    size=lambda s: 2 * len(s.grid.levels) * s.grid.max_points,
    size_keys="frequency.force_levels/frequency.max_points",
    size_detail=lambda s: (
        f"2 (without / with the TMD) x {len(s.grid.levels)} force levels x {s.grid.max_points} "
        "points at most (periodic solutions, not engine simulations)"
    ),
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=figures,
    report=report,
    lines=lines,
    applies=applies,
    in_reproduce=False,
    tiny=(
        "frequency.force_levels=[0.02]",
        "frequency.frequency_start=2.0",
        "frequency.frequency_end=3.5",
        "frequency.harmonics=3",
        "frequency.step=0.2",
        "frequency.linear_points=50",
    ),
)


def frf_fields(cfg: dict) -> dict:
    """The :class:`~cdpr_tmd.studies.optimize.Problem` fields of ``optimize.metric =
    "peak_frf"``: ``frf_level`` (``optimize.frf_level``, N) and ``frf_grid`` (the
    ``[frequency]`` range, harmonics, step and point budget, checked: ConfigError naming
    the key); empty for every other metric (whose problems, and study keys, it leaves
    as they were)."""
    if cfg["optimize"]["metric"] != "peak_frf":
        return {}
    level = float(KEYS["optimize.frf_level"].check(cfg["optimize"]["frf_level"]))
    return {"frf_level": level, "frf_grid": grid_from_config(cfg)}
