"""The loads study (``cdpr-tmd loads``, ``docs/loads.md``): no TMD, the paper's TMD, our
settling-time optimum and Den Hartog's tuning on the loads a robot sees beside the
paper's impulse (:mod:`cdpr_tmd.studies.loads`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from cdpr_tmd._util import finite_or_none as _num
from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.keys import KEYS
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import drawing, plt  # pyplot, Agg backend
from cdpr_tmd.output.report import fmt_num
from cdpr_tmd.output.text import fmt
from cdpr_tmd.studies.loads import DESIGNS, SCHEMA, LoadsGrid, loads_key, run_loads_study
from cdpr_tmd.studies.optimize import Problem, optimize_tmd

#: How the table and the text name each design.
DESIGN_NAMES = {
    "no_tmd": "no TMD",
    "paper_tmd": "paper's TMD",
    "settling_optimum": "settling-time optimum",
    "den_hartog": "Den Hartog",
}
#: The ``[optimize]`` budget keys of the settling-time search.
BUDGET = ("popsize", "generations", "seed", "polish_points", "polish_rounds", "polish_span",
          "candidates")  # fmt: skip
#: Which ``loads.*`` key an ``excitation.*`` error of each built load names.
_RECT_KEYS = {"excitation.peak_force": "loads.rectangular_force",
              "excitation.duration": "loads.rectangular_duration"}  # fmt: skip
_RANDOM_KEYS = {"excitation.rms": "loads.random_rms",
                "excitation.frequency_low": "loads.random_frequency_low",
                "excitation.frequency_high": "loads.random_frequency_high",
                "excitation.duration": "loads.random_duration",
                "excitation.seed": "loads.random_seed"}  # fmt: skip


@dataclass(frozen=True)
class LoadsSettings:
    """The study's inputs: the case, its loads (:class:`~cdpr_tmd.studies.loads.LoadsGrid`),
    the settling-time search's problem and budget (``[optimize]``), its size and the
    configuration text."""

    case: Case
    grid: LoadsGrid
    problem: Problem
    budget: tuple[tuple[str, object], ...]
    size: int
    toml: str


def _check_load(case: Case, excitation, names: dict[str, str]) -> None:
    """The load on ``case`` checked against its solver (a ConfigError naming the
    ``loads.*`` key)."""
    from cdpr_tmd.model.loads import check_load

    try:
        check_load(excitation, case.replace(excitation=excitation).solver)
    except ConfigError as e:
        raise ConfigError(names.get(e.key, e.key), e.message) from None


def grid_from_config(raw, case: Case) -> LoadsGrid:
    """The ``[loads]`` table and the ``[frequency]`` range, checked (ConfigError naming
    the key)."""
    from cdpr_tmd.catalog.frequency import grid_from_config as frequency_grid

    s = raw["loads"]

    def k(name):
        return KEYS[f"loads.{name}"].check(s[name])

    lv = s["frf_levels"]
    levels = sorted({float(KEYS["loads.frf_levels"].check(v))
                     for v in (lv if isinstance(lv, list) else [lv])})  # fmt: skip
    if not levels:
        raise ConfigError("loads.frf_levels", "needs at least one force level (N)")
    low, high = float(k("random_frequency_low")), float(k("random_frequency_high"))
    if high <= low:
        raise ConfigError("loads.random_frequency_high",
                          f"must be > loads.random_frequency_low ({low:g} Hz)")  # fmt: skip
    f = frequency_grid(raw)
    grid = LoadsGrid(
        rectangular_force=float(k("rectangular_force")),
        rectangular_duration=float(k("rectangular_duration")),
        random_rms=float(k("random_rms")),
        random_frequency_low=low,
        random_frequency_high=high,
        random_duration=float(k("random_duration")),
        random_seed=int(k("random_seed")),
        frf=type(f)(
            tuple(levels),
            f.frequency_start,
            f.frequency_end,
            f.harmonics,
            float(k("frf_step")),
            f.max_points,
            f.linear_points,
        ),  # fmt: skip
    )
    for name, t in (("rectangular_duration", grid.rectangular_duration),
                    ("random_duration", grid.random_duration)):  # fmt: skip
        if t > case.solver.t_max:
            raise ConfigError(f"loads.{name}",
                              f"{t:g} s is past solver.t_max = {case.solver.t_max:g} s")  # fmt: skip
    _check_load(case, grid.rectangular(), _RECT_KEYS)
    _check_load(case, grid.random(), _RANDOM_KEYS)
    return grid


def settings(r: Resolved) -> LoadsSettings:
    """From ``[loads]``, ``[frequency]`` and ``[optimize]`` (the settling-time search: its
    box, budget and stroke limit, the configured pose, metric ``settling``)."""
    from cdpr_tmd.catalog.optimize import problem_from_config
    from cdpr_tmd.config.grids import search_size

    grid = grid_from_config(r.raw, r.case)
    cfg = dict(r.raw)
    cfg["optimize"] = {**r.raw["optimize"], "metric": "settling"}
    problem = problem_from_config(cfg, "pose")
    o = r.raw["optimize"]
    n = len(DESIGNS)
    size = search_size(cfg, 1) + int(o["candidates"]) + 2 * n + len(grid.frf.levels) * n
    return LoadsSettings(r.case, grid, problem, tuple((b, o[b]) for b in BUDGET), size, r.toml)


def key(s: LoadsSettings) -> str:
    return loads_key(s.case, None, s.grid, s.toml)


def compute(s: LoadsSettings, backend, progress):
    r = optimize_tmd(s.problem, progress=progress, backend=backend, **dict(s.budget))
    return run_loads_study(s.case, s.grid, r.tmd, optimum_objective=r.objective,
                           n_search=r.n_simulations, key=key(s), config_toml=s.toml,
                           created=utc_now(), progress=progress, backend=backend)  # fmt: skip


def summarise(s: LoadsSettings, ds) -> dict:
    """``designs`` (per :data:`~cdpr_tmd.studies.loads.DESIGNS` name: ``tmd`` (mass kg,
    stiffness N/m, damping N s/m; None for no TMD), ``residual_settling_time`` (s),
    ``rms_z1`` (m), ``peak_frf`` (m, one per level) and ``peak_frf_hz``,
    ``transmissibility_peak`` (-) and its ``_hz``), ``levels`` (N), the loads
    (``rectangular``, ``random``), ``pose`` (m), ``optimum_objective`` (s)."""
    return summary_from_dataset(ds)


def summary_from_dataset(ds) -> dict:
    """The JSON-ready numbers of a loads dataset (:func:`summarise`)."""
    a = ds.attrs
    designs = {}
    for i, name in enumerate(ds["design"].values.tolist()):
        t = ds["design_tmd"].values[i]
        designs[str(name)] = {
            "tmd": None if not np.isfinite(t[0]) else
            {"mass": float(t[0]), "stiffness": float(t[1]), "damping": float(t[2])},
            "settling_time_rectangular": _num(ds["settling_time_rectangular"].values[i]),
            "residual_settling_time": _num(ds["residual_settling_time"].values[i]),
            "rms_z1": _num(ds["rms_z1"].values[i]),
            "peak_frf": [_num(v) for v in ds["peak_frf"].values[i]],
            "peak_frf_hz": [_num(v) for v in ds["peak_frf_hz"].values[i]],
            "transmissibility_peak": _num(ds["transmissibility_peak"].values[i]),
            "transmissibility_peak_hz": _num(ds["transmissibility_peak_hz"].values[i]),
        }  # fmt: skip
    return {
        "pose": [float(a["pose_x"]), float(a["pose_y"])],
        "levels": [float(v) for v in ds["level"].values],
        "frequency_range": [float(a["frequency_start"]), float(a["frequency_end"])],
        "rectangular": {"force": float(a["rectangular_force"]),
                        "duration": float(a["rectangular_duration"])},
        "random": {"rms": float(a["random_rms"]), "frequency_low": float(a["random_frequency_low"]),
                   "frequency_high": float(a["random_frequency_high"]),
                   "duration": float(a["random_duration"]), "seed": int(a["random_seed"])},
        "optimum_objective": _num(a["optimum_objective"]),
        "designs": designs,
    }  # fmt: skip


def applies(case: Case) -> tuple[str, str] | None:
    if len(case.tmds) != 1 or case.tmd.kind != "mechanical":
        return "tmd", "it compares designs of one mechanical TMD"
    return None


# -- what it prints, draws and reports ---------------------------------------------------
def _mm(v) -> str:
    return fmt(None if v is None else 1e3 * v, " mm", 4)


def lines(s: dict) -> list[str]:
    out = []
    for name, d in s["designs"].items():
        peaks = ", ".join(f"{_mm(p)} at {lv:g} N" for p, lv in zip(d["peak_frf"], s["levels"],
                                                                  strict=True))  # fmt: skip
        out.append(
            f"  {DESIGN_NAMES.get(name, name):22s} residual settling "
            f"{fmt(d['residual_settling_time'], ' s', 4)}, rms {_mm(d['rms_z1'])}, FRF peak "
            f"{peaks}, transmissibility peak {fmt(d['transmissibility_peak'], '', 4)}"
        )
    return out


def figures(ds) -> dict[str, Figure]:
    """``loads``: each design's four metrics relative to no TMD (bars, log scale);
    ``loads_transmissibility``: the linearised base-motion transmissibility of each
    design over the range."""
    names = [DESIGN_NAMES.get(n, n) for n in ds["design"].values.tolist()]
    cols = [("residual settling\n(rectangular load)", ds["residual_settling_time"].values),
            ("rms of z1\n(random force)", ds["rms_z1"].values)]  # fmt: skip
    for j, lv in enumerate(ds["level"].values):
        cols.append((f"FRF peak\nat {lv:g} N", ds["peak_frf"].values[:, j]))
    cols.append(("transmissibility\npeak", ds["transmissibility_peak"].values))
    figs: dict[str, Figure] = {}
    with drawing("loads"):
        fig, ax = plt.subplots(figsize=(10, 4))
        width = 0.8 / len(names)
        x = np.arange(len(cols))
        for i, name in enumerate(names):
            rel = [float(v[i] / v[0]) if v[0] > 0 and np.isfinite(v[i]) else np.nan
                   for _, v in cols]  # fmt: skip
            ax.bar(x + (i - (len(names) - 1) / 2) * width, rel, width, label=name)
        ax.set_xticks(x, [c for c, _ in cols], fontsize=8)
        ax.set_yscale("log")
        ax.axhline(1.0, color="k", lw=0.6)
        ax.set_ylabel("relative to no TMD")
        ax.set_title(f"Loads at ({ds.attrs['pose_x']:g}, {ds.attrs['pose_y']:g}) m: "
                     "smaller is better", fontsize=10)  # fmt: skip
        ax.grid(alpha=0.3, axis="y", which="both")
        ax.legend(fontsize=8)
        fig.tight_layout()
    figs["loads"] = fig
    with drawing("loads_transmissibility"):
        fig, ax = plt.subplots(figsize=(7, 4))
        f = ds["frequency"].values
        for i, name in enumerate(names):
            ax.semilogy(f, ds["transmissibility"].values[i], label=name)
        ax.set_xlabel("frequency of the frame's motion (Hz)")
        ax.set_ylabel("|Z1 / Z_b| (linearised)")
        ax.set_title("Base-motion transmissibility", fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        fig.tight_layout()
    figs["loads_transmissibility"] = fig
    return figs


def _best(s: dict, metric: str, j: int | None = None) -> tuple[str, float] | None:
    """The design (with a TMD) of least ``metric`` and its value."""
    vals = []
    for name, d in s["designs"].items():
        v = d[metric] if j is None else d[metric][j]
        if name != "no_tmd" and v is not None:
            vals.append((v, name))
    if not vals:
        return None
    v, name = min(vals)
    return name, v


def designer_text(s: dict) -> str:
    """What the numbers tell a designer, from the numbers: which design wins each load,
    by how much against the others and against no TMD."""
    d = s["designs"]
    parts = []

    def ratio(name, metric, j=None):
        a = d[name][metric] if j is None else d[name][metric][j]
        b = d["no_tmd"][metric] if j is None else d["no_tmd"][metric][j]
        return None if a is None or b is None or b == 0 else a / b

    for metric, what, j in (("residual_settling_time", "the residual settling after the push", None),
                            ("rms_z1", "the rms under the random force", None),
                            *[("peak_frf", f"the FRF peak at {lv:g} N", k)
                              for k, lv in enumerate(s["levels"])],
                            ("transmissibility_peak", "the base-motion transmissibility peak",
                             None)):  # fmt: skip
        best = _best(s, metric, j)
        if best is None:
            continue
        name, v = best
        others = []
        for other in ("settling_optimum", "den_hartog", "paper_tmd"):
            if other == name:
                continue
            w = d[other][metric] if j is None else d[other][metric][j]
            if w is not None and v > 0:
                others.append(f"{DESIGN_NAMES[other]} {100 * (w / v - 1):+.0f} %")
        r = ratio(name, metric, j)
        parts.append(
            f"{what}: {DESIGN_NAMES[name]} is best"
            + (f" ({100 * r:.0f} % of no TMD's)" if r is not None else "")
            + (f", then {', '.join(others)}" if others else "")
        )
    return "Per load, " + "; ".join(parts) + "."


def report(summary: dict) -> list[tuple]:
    """The loads study's section (``docs/loads.md``)."""
    s = summary
    lv = s["levels"]
    head = ["Design", "m_a (kg)", "k_a (N/m)", "b_a (N s/m)",
            f"residual settling after {s['rectangular']['force']:g} N for "
            f"{s['rectangular']['duration']:g} s (s)", "rms of z1, random force (mm)",
            *[f"FRF peak at {v:g} N (mm)" for v in lv], "transmissibility peak"]  # fmt: skip
    rows = []
    for name, d in s["designs"].items():
        t = d["tmd"] or {}
        tmd = (
            [fmt_num(t["mass"]), fmt_num(t["stiffness"], 5), fmt_num(t["damping"], 4)]
            if t
            else ["-", "-", "-"]
        )
        rows.append([DESIGN_NAMES.get(name, name), *tmd,
                     fmt_num(d["residual_settling_time"], 4),
                     fmt_num(None if d["rms_z1"] is None else 1e3 * d["rms_z1"], 4),
                     *[fmt_num(None if p is None else 1e3 * p, 4) for p in d["peak_frf"]],
                     fmt_num(d["transmissibility_peak"], 4)])  # fmt: skip
    r = s["random"]
    f0, f1 = s["frequency_range"]
    x, y = s["pose"]
    return [
        ("h2", "Loads beyond the impulse"),
        (
            "p",
            f"At ({x:g}, {y:g}) m: no TMD, the paper's TMD (its mass and stiffness, the "
            "configured damping), our settling-time optimum (the [optimize] search at this "
            f"pose, settling time {fmt_num(s['optimum_objective'], 4)} s under the configured "
            "excitation) and Den Hartog's tuning at the optimum's mass. Residual settling: "
            f"the settling time after a {s['rectangular']['force']:g} N rectangular load of "
            f"{s['rectangular']['duration']:g} s ends. rms: of z1 under a random force of rms "
            f"{r['rms']:g} N, flat over {r['frequency_low']:g}-{r['frequency_high']:g} Hz, "
            f"{r['duration']:g} s (seed {r['seed']}). FRF peak: the largest |z1| over a period "
            f"on the nonlinear FRF (harmonic balance, {f0:g}-{f1:g} Hz; at the range's end, a "
            "lower bound). Transmissibility: the linearised max |Z1 / Z_b| over the same "
            "range (docs/loads.md, docs/frequency.md).",
        ),
        ("table", head, rows),
        ("p", designer_text(s)),
    ]


STUDY = Study(
    name="loads",
    title="cdpr-tmd: TMD designs on the loads beyond the impulse",
    help="no TMD, the paper's TMD, our settling-time optimum and Den Hartog's tuning on a "
    "rectangular push, a random force, the nonlinear FRF's peak and base motion",
    docs="docs/loads.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="optimize.popsize/optimize.generations",
    size_detail=lambda s: (
        "the settling-time search (optimize.popsize x free parameters x (generations + 1) "
        "+ polish + candidates) + 2 loads x 4 designs + 4 designs x loads.frf_levels FRF "
        "curves"
    ),
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=figures,
    report=report,
    lines=lines,
    applies=applies,
    in_reproduce=True,
    tiny=(
        "optimize.popsize=4",
        "optimize.generations=1",
        "optimize.polish_rounds=0",
        "optimize.candidates=1",
        "loads.random_duration=2",
        "loads.frf_levels=0.02",
        "frequency.harmonics=1",
        "frequency.step=0.2",
        "frequency.frequency_start=2.0",
        "frequency.frequency_end=3.5",
    ),
)
