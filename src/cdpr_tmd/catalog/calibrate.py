"""The ``calibrate`` study, declared (``STUDY``, at the end) with its drivers: the fit
to the paper's numbers (``calibration.nc``), or with ``--measured`` to a measured free
response (``measured_fit.nc``) (``docs/calibration.md``).  It runs itself
(``Study.run``): two kinds of results file, and its own search checkpoints.

Each takes a resolved configuration and an output folder, writes a results file
(NetCDF with provenance and a content checksum, reused when made from the same inputs
and intact), its figures, and returns a JSON-ready summary.  ``calibrate`` also writes
``calibrated.toml`` (a whole case that ``reproduce`` takes) and ``calibration.md``.
"""

from __future__ import annotations

import copy
import itertools
import json
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from cdpr_tmd._util import finite_or_none as _num
from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import (
    Cluster,
    Option,
    Resolved,
    ResultsFile,
    RunContext,
    Study,
    resolve,
)
from cdpr_tmd.config import case_from_config, config_to_toml
from cdpr_tmd.config.grids import (
    calibrate_settings,
    check_calibrate_limits,
)
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.fileio import atomic_write_text, confined, writable_folder
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import plot_calibration, plot_measured, save_figures
from cdpr_tmd.output.report import calibration_markdown
from cdpr_tmd.output.text import fmt
from cdpr_tmd.studies.calibration import (
    PARAMETERS,
    TARGETS,
    Bounds,
    Budget,
    best_fit,
    calibration_key,
    near_fits,
    residuals,
    run_calibration,
    variants,
)
from cdpr_tmd.studies.common import reuse_or_run
from cdpr_tmd.studies.measured import (
    MEASURED_KEYS,
    UNITS,
    check_measured,
    fit_measured,
    read_measured_csv,
)
from cdpr_tmd.studies.searchlog import SearchLog
from cdpr_tmd.studies.store import provenance, write_dataset


@dataclass(frozen=True)
class CalibrateSettings:
    """The ``calibrate`` study's inputs, resolved and checked once
    (:func:`calibrate_settings_of`).

    Attributes
    ----------
    case : Case
        The configured case (the fit's base case; its pose, robot and laws).
    variants : tuple
        The discrete model choices fitted in turn (cable law x band mode).
    bounds : Bounds
        The search box of the fitted parameters (SI).
    budget : Budget
        The search's sample, population and generation counts.
    seed : int
        The search's seed.
    tolerance : float
        The relative error within which a target counts as met.
    size : int
        Simulations at most (checked against ``limits.max_simulations``).
    fit_tmd_mass, fit_impulse : bool
        ``--measured``: also fit m_a (kg) / the impulse J (N s).
    measured : str or None
        ``--measured FILE.csv`` (read when the fit runs), or None: the paper's numbers.
    toml : str
        The configuration as TOML (provenance and study key).
    config : mapping
        The configuration tree, read by no computation: the text of
        ``calibrated.toml`` is it with the fitted keys set.
    """

    case: Case
    variants: tuple
    bounds: Bounds
    budget: Budget
    seed: int
    tolerance: float
    size: int
    fit_tmd_mass: bool
    fit_impulse: bool
    measured: str | None
    toml: str
    config: Mapping[str, Any]


def calibrate_settings_of(r: Resolved) -> CalibrateSettings:
    """:class:`CalibrateSettings` of a resolved configuration; the fit's settings and
    (without ``--measured``) its size checked, a ConfigError naming the key."""
    cfg = dict(r.raw)
    measured = r.options.get("measured")
    s = calibrate_settings(cfg)
    size = check_calibrate_limits(cfg) if measured is None else 0
    bounds = Bounds(s["air_damping"], s["tmd_damping"], s["impulse"], s["band"],
                    s["absolute_band"])  # fmt: skip
    budget = Budget(s["global_samples"], s["population"], s["generations"],
                    s["refine_samples"], s["profile_points"], s["profile_samples"],
                    s["profile_generations"])  # fmt: skip
    c = cfg["calibrate"]
    return CalibrateSettings(
        r.case, variants(s["cable_laws"], s["band_modes"]), bounds, budget, s["seed"],
        s["tolerance"], size, bool(c["fit_tmd_mass"]),
        bool(c["fit_impulse"]),
        None if measured is None else str(measured), r.toml, copy.deepcopy(cfg),
    )  # fmt: skip


def _settings_of(cfg: dict | CalibrateSettings, measured=None) -> CalibrateSettings:
    """``cfg`` as settings (a ``load_config`` tree is resolved and checked here)."""
    if isinstance(cfg, CalibrateSettings):
        return cfg
    return calibrate_settings_of(resolve(cfg, {"measured": measured}))


def _config_with(cfg: Mapping[str, Any], parameters: dict) -> dict:
    out = copy.deepcopy(dict(cfg))
    for key, v in parameters.items():
        section, name = key.split(".")
        out[section][name] = v
    return out


def joint_attainability(values: np.ndarray) -> list[dict]:
    """How well each subset of the fitted targets can be met together, measured on the
    evaluated points: for each subset, the smallest (over the points) largest |relative
    error| among its targets."""
    r = np.abs(residuals(values)[:, :3])
    out = []
    for n in (1, 2, 3):
        for sub in itertools.combinations(range(3), n):
            worst = r[:, list(sub)].max(axis=1)
            worst = worst[np.isfinite(worst)]
            out.append({
                "targets": [TARGETS[i] for i in sub],
                "best_worst_relative_error": _num(worst.min()) if worst.size else None,
            })  # fmt: skip
    return out


def calibration_summary(ds: xr.Dataset) -> dict:
    """The JSON-ready summary of a calibration dataset (see :func:`calibrate_study`)."""
    best = best_fit(ds)
    tol = float(ds.attrs["tolerance"])
    i_best = int(np.argmin(ds["objective"].values))
    per_variant = []
    for i, name in enumerate(ds["variant"].values):
        per_variant.append({
            "variant": str(name),
            "parameters": dict(zip(PARAMETERS, map(float, ds["fitted"].values[i]), strict=True)),
            "objective": float(ds["objective"].values[i]),
            "model": dict(zip(TARGETS, map(_num, ds["model"].values[i]), strict=True)),
            "relative_error": dict(zip(TARGETS, map(_num, ds["relative_error"].values[i]),
                                       strict=True)),
            "meets_every_target": bool(np.all(np.abs(ds["relative_error"].values[i][:3]) <= tol)),
            "n_near": int(ds["n_near"].values[i]),
            "near_range": {p: [_num(ds["near_min"].values[i][k]), _num(ds["near_max"].values[i][k])]
                           for k, p in enumerate(PARAMETERS)},
        })  # fmt: skip
    sv = ds["sample_model"].values
    mine = ds["sample_variant"].values == i_best
    profile = []
    pv = ds["profile_model"].values
    near_p = near_fits(pv, tol) if pv.size else np.zeros(0, dtype=bool)
    for k, j in enumerate(ds["profile_impulse"].values):
        profile.append({
            "impulse": float(j),
            "parameters": dict(zip(PARAMETERS, map(float, ds["profile_x"].values[k]), strict=True)),
            "objective": float(ds["profile_objective"].values[k]),
            "relative_error": dict(zip(TARGETS, map(_num, residuals(pv[k : k + 1])[0]),
                                       strict=True)),
            "near_fit": bool(near_p[k]),
        })  # fmt: skip
    meets = per_variant[i_best]["meets_every_target"]
    return {
        **best,
        "meets_every_target": meets,
        "tolerance": tol,
        "variants": per_variant,
        "profile": profile,
        "joint_attainability": joint_attainability(sv[mine]),
        "n_simulations": int(ds.attrs["n_simulations"]),
        "method": str(ds.attrs["method"]),
        "seed": int(ds.attrs["seed"]),
    }


def calibrated_toml(cfg: Mapping[str, Any], summary: dict) -> str:
    """The whole calibrated case as TOML (the configuration with the fitted keys set),
    with a header stating where it comes from and its residuals."""
    head = [
        "# Calibrated by `cdpr-tmd calibrate` (docs/calibration.md): the unreported parameters",
        "# fitted to the paper's reported numbers; residuals of this case (model / paper - 1):",
    ]
    for t in summary["targets"]:
        head.append(f"#   {t['name']}: paper {t['paper']:g}, model {t['model']:.6g}, "
                    f"relative error {t['relative_error']:+.3e}")  # fmt: skip
    head.append(f"# variant {summary['variant']}, {summary['n_simulations']} simulations, "
                f"seed {summary['seed']}.")  # fmt: skip
    return "\n".join(head) + "\n\n" + config_to_toml(_config_with(cfg, summary["parameters"]))


def calibrate_study(cfg: dict | CalibrateSettings, out_dir: str | Path, *, quiet: bool = False, on_batch=None,
                    cluster: Cluster | None = None) -> dict:  # fmt: skip
    """``cdpr-tmd calibrate``: fit the unreported parameters to the paper's numbers.

    Writes ``<out_dir>/calibration.nc`` (reused when made from the same inputs and
    intact), ``calibrated.toml``, ``calibration.md`` and the figures
    (``calibration_profile``, ``calibration_landscape``).  Every batch is
    checkpointed in ``<out_dir>/.checkpoints``
    (:class:`~cdpr_tmd.studies.searchlog.SearchLog`, keyed by the inputs): an
    interrupted run resumes and gives the same file as an uninterrupted one.
    ``on_batch(i)`` is called after each batch (tests interrupt a run with it).
    ``cluster``: where the simulations run (:class:`~cdpr_tmd.catalog.Cluster`; default
    here); the results are the same.

    Returns
    -------
    dict
        ``parameters`` {configuration key: value} (``--set KEY=VALUE`` for each replays
        the fit), ``targets`` [{``name``, ``paper``, ``model``, ``relative_error``,
        ``fitted``}], ``variant``, ``objective``, ``meets_every_target``,
        ``tolerance``, ``variants`` (each variant's best fit, near-fit count and
        ranges), ``profile`` (the best fit at each fixed J), ``joint_attainability``,
        ``n_simulations`` (run now, or when the reused file was made), ``n_computed``,
        ``method``, ``seed``, ``elapsed_s``, ``file``, ``calibrated_toml``,
        ``report``, ``figures``.
    """
    st = _settings_of(cfg)
    out_dir = Path(out_dir)
    base, vs, bounds, budget, seed, tol = (st.case, st.variants, st.bounds, st.budget, st.seed,
                                           st.tolerance)  # fmt: skip
    toml = st.toml
    key = calibration_key(base, vs, bounds, budget, seed, tol, toml)
    t0 = time.perf_counter()
    logs = []

    def run(update):
        logs.append(SearchLog(confined(out_dir, ".checkpoints"), key, on_batch))
        with (cluster or Cluster()).backend() as backend:
            return run_calibration(base, vs, bounds=bounds, budget=budget, seed=seed,
                                   tolerance=tol, config_toml=toml, created=logs[0].created,
                                   progress=update, log=logs[0], backend=backend)  # fmt: skip

    ds, computed = reuse_or_run(confined(out_dir, "calibration.nc"), key, "calibration",
                                st.size, quiet, run,
                                schema_for=_schemas)  # fmt: skip
    for log in logs:
        log.clear()
    summary = calibration_summary(ds)
    summary["n_computed"] = computed
    summary["elapsed_s"] = time.perf_counter() - t0
    summary["file"] = str(confined(out_dir, "calibration.nc"))
    p = atomic_write_text(
        confined(out_dir, "calibrated.toml"), calibrated_toml(st.config, summary)
    )
    summary["calibrated_toml"] = str(p)
    summary["figures"] = [str(f) for f in save_figures(plot_calibration(ds), out_dir)]
    md = atomic_write_text(confined(out_dir, "calibration.md"), calibration_markdown(summary))
    summary["report"] = str(md)
    return summary


# -- measured response -----------------------------------------------------------------
def measured_dataset(
    fit, t: np.ndarray, z1: np.ndarray, source: str, config_toml: str
) -> xr.Dataset:
    """The fit of a measured response as a results dataset (study ``"measured_fit"``);
    its attributes say whether the fit is identifiable (``identifiable``, 0 or 1, and
    ``problems``, one per line)."""
    names = np.array(fit.names, dtype=str)
    return xr.Dataset(
        {
            "z1_measured": ("time", z1, {"units": "m"}),
            "z1_fitted": ("time", fit.z1_fitted, {"units": "m"}),
            "estimate": ("parameter", fit.estimate),
            "standard_error": ("parameter", fit.standard_error),
            "ci_low": ("parameter", fit.ci_low, {"long_name": "95 % interval, low"}),
            "ci_high": ("parameter", fit.ci_high, {"long_name": "95 % interval, high"}),
            "correlation": (("parameter", "parameter2"), fit.correlation),
        },
        coords={
            "time": ("time", t, {"units": "s"}),
            "parameter": ("parameter", names,
                          {"units": "; ".join(f"{n}: {UNITS[n]}" for n in fit.names)}),
            "parameter2": ("parameter2", names),
        },
        attrs={
            **provenance("measured_fit", "", config_toml, utc_now()),
            "source": source,
            "rms_residual": fit.rms_residual,
            "n_evaluations": fit.n_evaluations,
            "condition_number": fit.condition_number,
            "identifiable": int(fit.identifiable),
            "problems": "\n".join(fit.problems),
        },
    )  # fmt: skip


def measured_fit_study(
    cfg: dict | CalibrateSettings,
    csv_path: str | Path,
    out_dir: str | Path | None = None,
    *,
    quiet: bool = False,
) -> dict:
    """``cdpr-tmd calibrate --measured FILE.csv``: least-squares fit of b_r, the
    pretension, k_a, b_a (and m_a, J with ``calibrate.fit_tmd_mass`` /
    ``calibrate.fit_impulse``) to a measured free response; without a TMD
    (``tmd.enabled = false``), of b_r, the pretension (and J).

    A signal the model cannot be fitted to is refused before any simulation
    (:func:`~cdpr_tmd.studies.measured.check_measured`).  A fit that is not
    identifiable (:func:`~cdpr_tmd.studies.measured.identifiability_problems`) still
    writes ``measured_fit.nc`` and its figure (the diagnosis), but no
    ``calibrated.toml``.

    Returns
    -------
    dict
        ``parameters`` {configuration key: estimate}, ``estimates`` [{``name``,
        ``key``, ``unit``, ``value``, ``standard_error``, ``ci95``}] (None where not
        finite), ``rms_residual`` (m), ``condition_number``, ``identifiable``,
        ``problems`` (why not), ``n_simulations``, ``samples``; with ``out_dir`` also
        ``file`` (``measured_fit.nc``), ``figures`` and, if identifiable,
        ``calibrated_toml``.
    """
    st = _settings_of(cfg, csv_path)
    t, z1 = read_measured_csv(csv_path)
    case = st.case
    check_measured(case, t, z1, str(csv_path))
    if out_dir is not None:
        writable_folder(Path(out_dir))
    fit = fit_measured(case, t, z1, fit_tmd_mass=st.fit_tmd_mass, fit_impulse=st.fit_impulse)
    params = {MEASURED_KEYS[n]: float(v) for n, v in zip(fit.names, fit.estimate, strict=True)}
    params["tmd.enabled"] = bool(case.tmd.enabled)
    params["excitation.kind"] = "impulse"
    summary: dict = {
        "source": str(csv_path),
        "samples": int(t.size),
        "parameters": params,
        "estimates": [
            {"name": n, "key": MEASURED_KEYS[n], "unit": UNITS[n], "value": float(v),
             "standard_error": _num(s), "ci95": [_num(lo), _num(hi)]}
            for n, v, s, lo, hi in zip(fit.names, fit.estimate, fit.standard_error, fit.ci_low,
                                       fit.ci_high, strict=True)
        ],
        "rms_residual": fit.rms_residual,
        "condition_number": _num(fit.condition_number),
        "identifiable": fit.identifiable,
        "problems": list(fit.problems),
        "n_simulations": fit.n_evaluations,
    }  # fmt: skip
    if out_dir is not None:
        out = Path(out_dir)
        ds = measured_dataset(fit, t, z1, str(csv_path), st.toml)
        summary["file"] = str(write_dataset(ds, confined(out, "measured_fit.nc")))
        if fit.identifiable:
            head = (f"# Fitted by `cdpr-tmd calibrate --measured {csv_path}` "
                    f"(rms residual {fit.rms_residual:.3e} m).\n\n")  # fmt: skip
            p = atomic_write_text(confined(out, "calibrated.toml"),
                                  head + config_to_toml(_config_with(st.config, params)))  # fmt: skip
            summary["calibrated_toml"] = str(p)
        summary["figures"] = [str(f) for f in save_figures(plot_measured(ds), out)]
    return summary


def preset_residuals(executor=None) -> dict:
    """Re-simulate the shipped calibrated preset (``data/calibrated.toml``): its 10
    cases (:func:`~cdpr_tmd.studies.calibration.point_cases`) and the residual on each of
    the paper's numbers, measured now (for the reproduce report).

    Returns
    -------
    dict
        ``file`` (the preset's path), ``peak_no_tmd`` (the free response's peak
        without the TMD, m), ``cable_length`` (the shortest cable's rest length at the
        pose, m), ``parameters`` (its b_r, b_a in N s/m, J in N s, band, band mode,
        cable law) and ``targets``: ``[{"name", "paper", "model",
        "relative_error"}]`` (JSON-ready; None where undefined).
    """
    from importlib import resources

    from cdpr_tmd.config import load_config
    from cdpr_tmd.numerics.engine import simulate_batch
    from cdpr_tmd.studies.calibration import (
        PAPER_VALUES,
        TARGETS,
        model_values,
        point_cases,
        residuals,
    )

    path = str(resources.files("cdpr_tmd").joinpath("data/calibrated.toml"))
    cfg = load_config(path)
    case = case_from_config(cfg)
    x = np.log([[case.air_damping, case.tmd.damping, case.excitation.impulse,
                 case.settling.band]])  # fmt: skip
    res = simulate_batch(point_cases(case, x))  # no TMD first, then the paper's TMD, ...
    v = model_values(res.settling_time)[0]
    r = residuals(v[None])[0]
    return {
        "file": path,
        "peak_no_tmd": _num(res.peak[0]),
        "cable_length": float(np.min(case.cables().rest_lengths)),
        "parameters": {
            "air_damping": case.air_damping,
            "tmd_damping": case.tmd.damping,
            "impulse": case.excitation.impulse,
            "band": case.settling.band,
            "band_mode": case.settling.mode,
            "cable_law": str(cfg["cable"]["stiffness"])
            if isinstance(cfg["cable"]["stiffness"], str)
            else "two-point",
        },
        "targets": [
            {"name": n, "paper": float(pv), "model": _num(m), "relative_error": _num(e)}
            for n, pv, m, e in zip(TARGETS, PAPER_VALUES, v, r, strict=True)
        ],
    }


# -- the declaration -------------------------------------------------------------------
def _schemas(name: str):
    """The schemas of the files this module reads back."""
    from cdpr_tmd.studies.calibration import SCHEMA

    return SCHEMA if name == "calibration" else None


def _run(st: CalibrateSettings, ctx: RunContext) -> dict:
    measured = st.measured
    if measured is None:
        return calibrate_study(st, ctx.out_dir, quiet=ctx.quiet, cluster=ctx.cluster)
    if ctx.cluster.scheduler is not None:
        raise ConfigError(
            "--scheduler",
            "calibrate --measured runs here: its least-squares fit simulates one "
            "response at a time (nothing to spread over a cluster); drop --scheduler",
        )
    s = measured_fit_study(st, measured, ctx.out_dir, quiet=ctx.quiet)
    if not s["identifiable"]:
        old = Path(ctx.out_dir) / "calibrated.toml"
        kept = f"; the {old} there is from an earlier run" if old.exists() else ""
        s["failure"] = (f"the fit is not identifiable ({'; '.join(s['problems'])}); no "
                        f"calibrated.toml written{kept}")  # fmt: skip
    return s


def _lines(s: dict) -> list[str]:
    """What ``cdpr-tmd calibrate`` prints."""
    if "estimates" in s:  # --measured
        lines = [f"fit of {s['source']}: {s['samples']} samples, {s['n_simulations']} "
                 f"simulations, rms residual {s['rms_residual']:.4g} m"]  # fmt: skip
        for e in s["estimates"]:
            lines.append(
                f"  {e['key']:20s} {e['value']:.6g} {e['unit']} +- "
                f"{fmt(e['standard_error'], '', 2)} (95 %: {fmt(e['ci95'][0], '', 6)} .. "
                f"{fmt(e['ci95'][1], '', 6)})"
            )
        if s["identifiable"]:
            lines.append(f"-> {s['file']}, {s['calibrated_toml']}")
        else:
            lines.append(f"-> {s['file']} (no calibrated.toml: the fit is not identifiable)")
        return lines
    lines = [f"calibrate: {s['n_simulations']} simulations ({s['n_computed']} computed) in "
             f"{s['elapsed_s']:.1f} s; best variant {s['variant']}"]  # fmt: skip
    for k, v in s["parameters"].items():
        lines.append(f"  --set {k}={json.dumps(v) if isinstance(v, bool) else v}")
    for t in s["targets"]:
        lines.append(f"  {t['name']:22s} paper {t['paper']:<8g} model {t['model']:.6g} "
                     f"(relative error {t['relative_error']:+.2e})")  # fmt: skip
    lines.append(
        ("every target met" if s["meets_every_target"] else "NOT every target met")
        + f" within {100 * s['tolerance']:g} % -> {s['report']}, {s['calibrated_toml']}"
    )
    return lines


def _report(s: dict) -> list[tuple]:
    """The fitted parameters and the targets (or the measured fit's estimates)."""
    if "estimates" in s:
        return [
            ("h2", "Fit to a measured response"),
            (
                "p",
                f"{s['source']}: {s['samples']} samples, rms residual {s['rms_residual']:.4g} m.",
            ),  # fmt: skip
            (
                "table",
                ["Key", "Value", "Unit", "Standard error"],
                [
                    [e["key"], f"{e['value']:.6g}", e["unit"], fmt(e["standard_error"], "", 2)]
                    for e in s["estimates"]
                ],
            ),  # fmt: skip
        ]
    return [
        ("h2", "Calibration to the paper's numbers"),
        (
            "p",
            f"Best variant {s['variant']}; "
            + ("every target met" if s["meets_every_target"] else "NOT every target met")
            + f" within {100 * s['tolerance']:g} %.",
        ),  # fmt: skip
        ("table", ["Key", "Value"], [[k, str(v)] for k, v in s["parameters"].items()]),
        (
            "table",
            ["Target", "Paper", "Model", "Relative error"],
            [
                [t["name"], f"{t['paper']:g}", f"{t['model']:.6g}", f"{t['relative_error']:+.2e}"]
                for t in s["targets"]
            ],
        ),  # fmt: skip
    ]


def _interrupted(r: Resolved, ctx: RunContext) -> str | None:
    if r.options.get("measured") is not None:
        return "calibrate --measured checkpoints nothing (a fit of seconds)"
    return None  # every batch is checkpointed: a rerun resumes


def _figures_calibration(ds):
    from cdpr_tmd.output.plots import plot_calibration

    return plot_calibration(ds)


def _figures_measured(ds):
    from cdpr_tmd.output.plots import plot_measured

    return plot_measured(ds)


def _study() -> Study:
    from cdpr_tmd.studies.calibration import SCHEMA as CALIBRATION
    from cdpr_tmd.studies.measured import SCHEMA as MEASURED

    return Study(
        name="calibrate",
        title="cdpr-tmd calibrate: the unreported parameters fitted",
        help="fit the unreported parameters (b_r, b_a, impulse, band) to the paper's "
        "numbers, or with --measured to a measured free response",
        docs="docs/calibration.md",
        report=_report,
        lines=_lines,
        settings=calibrate_settings_of,
        run=_run,
        files=(
            ResultsFile("calibration", CALIBRATION, _figures_calibration),
            ResultsFile("measured_fit", MEASURED, _figures_measured),
        ),  # fmt: skip
        in_reproduce=False,
        options=(
            Option(
                ("--measured",),
                "measured",
                {
                    "default": None,
                    "metavar": "FILE.csv",
                    "help": "fit b_r, the pretension and the TMD to a measured response (columns "
                    "t_s, z1_m); runs here (a least-squares fit of one simulation at a time)",
                },
            ),
        ),  # fmt: skip
        failure=lambda s: s.get("failure"),
        interrupted=_interrupted,
        # One cable law and band mode, a few points per phase, a two-point profile: every
        # file, figure and report line of the study, in seconds (the defaults take minutes).
        tiny=(
            "calibrate.cable_laws=paper_two_point",
            "calibrate.band_modes=relative",
            "calibrate.global_samples=8",
            "calibrate.population=4",
            "calibrate.generations=1",
            "calibrate.refine_samples=2",
            "calibrate.profile_points=2",
            "calibrate.profile_samples=4",
            "calibrate.profile_generations=1",
        ),  # fmt: skip
    )


STUDY = _study()
