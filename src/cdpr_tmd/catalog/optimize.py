"""The ``optimize`` study, declared (``STUDY``, at the end) with its workflow
(``cdpr-tmd optimize``; it runs itself, ``Study.run``: its file only with ``--out``,
and its own search checkpoints): the TMD (mass, stiffness, damping) of least settling time by a
global search (``docs/optimize.md``), compared with the paper's TMD, the sweep's grid
optimum and the classic linear tunings; with an output folder, also the workspace-robust
design against the design optimal at the configured pose, their detuning table, the
results file ``optimize.nc``, its figures and the report ``optimize.md``; with
``pareto``, the front of the objective against the mass ratio.
"""

from __future__ import annotations

import dataclasses
import math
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
from cdpr_tmd.config import case_from_config
from cdpr_tmd.config.grids import (
    DETUNING_FACTORS,
    OPTIMIZE_PARAMETERS,
    check_optimize_size,
    max_simulations,
    optimize_bounds,
    optimize_poses,
    optimize_study_size,
    sweep_axes,
    workspace_axes,
)
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.fileio import confined, remove_stale_partials, writable_folder
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.tunings import closed_form_tunings
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.numerics.forced import drive_end, metric_window
from cdpr_tmd.output.text import fmt
from cdpr_tmd.reference import PAPER_OPT_MASS, PAPER_OPT_STIFFNESS
from cdpr_tmd.studies.common import note, progress_bar
from cdpr_tmd.studies.optimize import (
    AMPLITUDE_METRICS,
    SCHEMA,
    Evaluator,
    OptimizeResult,
    Problem,
    design_case,
    detuning,
    evaluate_designs,
    optimize_tmd,
    pareto_front,
    workspace_times,
)
from cdpr_tmd.studies.runner import LOCAL, Backend, case_key, clear_checkpoints, study_key
from cdpr_tmd.studies.searchlog import SearchLog
from cdpr_tmd.studies.store import check_existing, provenance, write_dataset
from cdpr_tmd.studies.sweep import run_sweep, sweep_optimum
from cdpr_tmd.studies.workspace import farthest_corner, map_statistics

#: The compared designs, in order (``comparison`` of the summary).
COMPARED = ("optimum", "paper_tmd", "sweep_optimum", "den_hartog", "h2", "max_decay")
#: The robust study's designs.
DESIGNS = ("pose_optimal", "workspace_robust")
#: Detuning levels of the report's table, percent (every mass and stiffness error
#: within +/- the level, of :data:`~cdpr_tmd.config.grids.DETUNING_FACTORS`).
DETUNING_LEVELS = (0.0, 5.0, 10.0)


def check_metric(case: Case, metric: str) -> None:
    """Refuse an ``optimize.metric`` the configured excitation does not define: a
    settling time of a load (or frame motion) acting until ``solver.t_max``, an rms over
    an empty window (ConfigError naming the key to change)."""
    end = drive_end(case)
    if metric in ("settling", "certified", "residual_settling") and not math.isfinite(end):
        raise ConfigError(
            "optimize.metric",
            f'"{metric}" needs a response that settles, but the load acts until '
            "solver.t_max (excitation.duration = 0 with a harmonic force, or base.duration "
            'with a harmonic frame motion): give it a duration, or use "rms" or "peak_frf"',
        )
    if metric == "rms":
        w0, w1 = metric_window(case)
        if not w1 > w0:
            raise ConfigError(
                "excitation.transient",
                f'optimize.metric = "rms" needs a window: excitation.transient = {w0:g} s is '
                f"not before the load's end, {w1:g} s",
            )


def problem_from_config(cfg: dict, objective: str | None = None) -> Problem:
    """The :class:`~cdpr_tmd.studies.optimize.Problem` of the ``[optimize]`` keys
    (``objective`` overrides ``optimize.objective``, and then the scenarios are the
    poses whatever ``optimize.uncertainty``); a box the model cannot take is refused
    (:func:`check_design_box`).  With ``optimize.uncertainty`` (and the configured
    objective), the scenarios are the ``[uncertainty]`` samples
    (:func:`uncertain_scenarios`)."""
    o = cfg["optimize"]
    case = case_from_config(cfg)
    uncertain = bool(o.get("uncertainty", False)) and objective is None
    objective = o["objective"] if objective is None else objective
    lo, hi = optimize_bounds(cfg)
    if objective == "pose" or uncertain:
        poses = ((case.x, case.y),)
    else:
        xs, ys = optimize_poses(cfg)
        poses = tuple((float(x), float(y)) for y in ys for x in xs)
    for x, y in poses:
        case.at_pose(x, y)  # refuses a grid that leaves the workspace, before any work
    check_metric(case, o["metric"])
    if objective == "chance" and o["metric"] in AMPLITUDE_METRICS:
        raise ConfigError(
            "optimize.objective",
            f'"chance" compares the metric with uncertainty.settling_spec (s), but '
            f'optimize.metric = "{o["metric"]}" is an amplitude (m); use a time metric '
            '("settling", "certified" or "residual_settling") or another objective',
        )
    n = int(o.get("tmd_count", 1))
    # One TMD: the mass-ratio cap is the box's mass bound; several: their total mass.
    cap = float(o["max_mass_ratio"]) * case.platform_mass if n > 1 else math.inf
    extra: dict = {"risk": float(o.get("risk", 1.0)), "quantile": float(o.get("quantile", 0.9)),
                   "confidence": float(o.get("confidence", 0.9)),
                   "spec": float(cfg.get("uncertainty", {}).get("settling_spec", math.inf))}  # fmt: skip
    if uncertain:
        if objective == "pose":
            raise ConfigError("optimize.objective", 'with optimize.uncertainty = true the '
                              'objective aggregates the samples: "pose" has none (use "mean", '
                              '"mean_plus_std", "quantile", "p90", "worst" or "chance")')  # fmt: skip
        if n > 1:
            raise ConfigError("optimize.tmd_count", "optimize.uncertainty takes designs of one "
                              f"TMD, got optimize.tmd_count = {n}")  # fmt: skip
        extra["scenarios"], extra["tmd_factors"] = uncertain_scenarios(cfg, case)
    from cdpr_tmd.catalog.frequency import frf_fields

    extra.update(frf_fields(cfg))
    return Problem(case, poses, objective, o["metric"], lo, hi, float(o["max_stroke"]),
                   n_tmds=n, max_total_mass=cap, **extra)  # fmt: skip


def uncertain_scenarios(cfg: dict, case: Case) -> tuple[tuple[Case, ...], np.ndarray]:
    """The robust optimisation's scenarios (``docs/uncertainty.md``): the
    ``[uncertainty]`` samples (the study's, same seed) as
    :func:`~cdpr_tmd.studies.uncertainty.design_scenarios`: every candidate meets the
    same ones (common random numbers), the TMD's tolerances relative to its values."""
    from cdpr_tmd.catalog.uncertainty import draw
    from cdpr_tmd.studies.uncertainty import design_scenarios

    dists, values, _ = draw(cfg, case)
    return design_scenarios(case, dists, values, "optimize.uncertainty")


#: The search's budget keys (``[optimize]``), as :func:`optimize_tmd` takes them.
BUDGET_KEYS = ("popsize", "generations", "seed", "polish_points", "polish_rounds",
               "polish_span", "candidates")  # fmt: skip


@dataclass(frozen=True)
class OptimizeSettings:
    """The ``optimize`` study's inputs, resolved and checked once (:func:`optimize_settings`).

    Attributes
    ----------
    case : Case
        The configured case (the configured pose's; the TMD count of ``optimize.tmd_count``).
    problem : Problem
        The configured objective's problem (its scenarios: the poses, or the
        ``[uncertainty]`` samples with ``optimize.uncertainty``), or the one of the
        objective the settings were made for (``reproduce``: ``"pose"``).
    pose : Problem
        The same search at the configured pose alone (the robust study's first design;
        the nominal optimum of a design under uncertainty).
    grid_poses : tuple of (x, y)
        The ``optimize`` pose grid (m): the ``"worst"`` objective's poses
        (:meth:`problem_for`).
    budget : mapping
        :data:`BUDGET_KEYS` -> value (``optimize_tmd``'s keywords).
    sweep_masses, sweep_stiffnesses : ndarray
        The extended sweep's axes (kg, N/m): the grid optimum it is compared with.
    xs, ys : ndarray
        The ``[workspace]`` grid (m) of the robust study's maps.
    bounds : tuple of ndarray
        The search box ``(lo, hi)`` (kg, N/m, N s/m).
    max_mass_ratio : float
        ``optimize.max_mass_ratio``.
    pareto_population, pareto_generations : int
        NSGA-II's budget (``--pareto``).
    pareto : bool
        ``--pareto``.
    size_parts : mapping
        Simulations by part (:func:`~cdpr_tmd.config.grids.optimize_study_size`).
    max_simulations : int
        ``limits.max_simulations``.
    toml : str
        The configuration as TOML (provenance and study key).
    """

    case: Case
    problem: Problem
    pose: Problem
    grid_poses: tuple[tuple[float, float], ...]
    budget: Mapping[str, Any]
    sweep_masses: np.ndarray
    sweep_stiffnesses: np.ndarray
    xs: np.ndarray
    ys: np.ndarray
    bounds: tuple[np.ndarray, np.ndarray]
    max_mass_ratio: float
    pareto_population: int
    pareto_generations: int
    pareto: bool
    size_parts: Mapping[str, int]
    max_simulations: int
    toml: str

    def problem_for(self, objective: str | None) -> Problem:
        """The problem of ``objective`` (None: the one the settings were made for):
        ``"pose"``, or ``"worst"`` over :attr:`grid_poses` (each pose checked to be
        in the workspace, a ConfigError naming it otherwise)."""
        if objective is None or (objective == self.problem.objective
                                 and not self.problem.scenarios):  # fmt: skip
            return self.problem
        if objective == "pose":
            return self.pose
        if objective != "worst":
            raise ValueError(f"objective {objective!r}: the settings hold pose and worst")
        for x, y in self.grid_poses:
            self.case.at_pose(x, y)  # refuses a grid that leaves the workspace
        return dataclasses.replace(self.pose, poses=self.grid_poses, objective="worst")

    def check_size(self, *, robust: bool) -> int:
        """Its simulations for a run with or without the robust study, against the
        limit (a ConfigError naming the keys); returns the count."""
        return check_optimize_size(dict(self.size_parts), self.max_simulations, robust=robust,
                                   pareto=self.pareto)  # fmt: skip


def optimize_settings(r: Resolved, objective: str | None = None) -> OptimizeSettings:
    """:class:`OptimizeSettings` of a resolved configuration, for the configured
    objective (or ``objective``): the problems, grids, budget and sizes checked (a
    ConfigError names the key), before any work."""
    from cdpr_tmd.config.keys import KEYS

    cfg = dict(r.raw)
    o = cfg["optimize"]
    problem = problem_from_config(cfg, objective)
    masses, stiff = sweep_axes(cfg, extended=True)
    gx, gy = optimize_poses(cfg)
    xs, ys = workspace_axes(cfg)
    plain_pose = problem.objective == "pose" and not problem.scenarios
    return OptimizeSettings(
        case=problem.case, problem=problem,
        pose=problem if plain_pose else problem_from_config(cfg, "pose"),
        grid_poses=tuple((float(x), float(y)) for y in gy for x in gx),
        budget={n: o[n] for n in BUDGET_KEYS}, sweep_masses=masses, sweep_stiffnesses=stiff,
        xs=xs, ys=ys, bounds=optimize_bounds(cfg),
        max_mass_ratio=float(o["max_mass_ratio"]),
        pareto_population=KEYS["optimize.pareto_population"].check(o["pareto_population"]),
        pareto_generations=KEYS["optimize.pareto_generations"].check(o["pareto_generations"]),
        pareto=bool(r.options.get("pareto")), size_parts=optimize_study_size(cfg),
        max_simulations=max_simulations(cfg), toml=r.toml,
    )  # fmt: skip


def _settings_of(cfg: dict | OptimizeSettings, pareto: bool = False,
                 objective: str | None = None) -> OptimizeSettings:  # fmt: skip
    """``cfg`` as settings (a ``load_config`` tree is resolved and checked here, for
    ``objective``: None, the configured one)."""
    if isinstance(cfg, OptimizeSettings):
        return cfg if cfg.pareto == pareto else dataclasses.replace(cfg, pareto=pareto)
    return optimize_settings(resolve(cfg, {"pareto": pareto}), objective)


def peak_seeds(problem: Problem) -> np.ndarray | None:
    """The seeds of a ``"peak_frf"`` search of one TMD: Den Hartog's tuning (the linear
    H-infinity one, ``model/tunings.py``) at the box's largest mass, at the configured
    pose's linearisation, clipped into the box (shape (1, 3)); so the search is never
    worse than it (``optimize_tmd``'s seeds).  None for another metric or several
    TMDs."""
    if problem.metric != "peak_frf" or problem.n_tmds != 1:
        return None
    from cdpr_tmd.model.tunings import den_hartog_tuning

    lp = linear_parameters(problem.case.with_tmds(problem.case.tmds[:1]))
    m = float(problem.hi[0])
    t = den_hartog_tuning(lp.m_e, lp.k_e, m)
    return np.clip(np.array([[m, t.stiffness, t.damping]]), problem.lo, problem.hi)


def _search(st: OptimizeSettings, problem: Problem, update, log: SearchLog | None = None,
            backend: Backend = LOCAL, seeds: np.ndarray | None = None) -> OptimizeResult:  # fmt: skip
    return optimize_tmd(problem, **st.budget, progress=update, log=log, backend=backend,
                        seeds=seeds)  # fmt: skip


def uncertain_comparison(problem: Problem, designs: dict[str, np.ndarray], progress=None,
                         log: SearchLog | None = None, backend: Backend = LOCAL) -> dict:  # fmt: skip
    """The designs (name -> (3,)) on the problem's uncertainty scenarios (the same
    samples for each): per design its ``objective`` and the settling time's ``mean``,
    ``p90`` (s) and ``p_spec`` (P(T <= spec)), arrays in ``designs``' order, and
    ``n_simulations``."""
    from cdpr_tmd.studies.uncertainty import settling_statistics

    ev = Evaluator(problem, progress, log, backend)
    e = ev(np.array(list(designs.values())))
    t = np.where(np.isfinite(e.settling_time), e.settling_time, np.inf)
    stats = [settling_statistics(row, problem.spec) for row in t]
    return {
        "objective": e.objective,
        "mean": np.array([s["mean"] for s in stats]),
        "p90": np.array([s["quantiles"]["p90"] for s in stats]),
        "p_spec": np.array([s["p_spec"] for s in stats]),
        "n_simulations": ev.n_simulations,
    }


def _sweep_optimum(st: OptimizeSettings, case: Case, update, checkpoint_dir=None,
                   backend: Backend = LOCAL) -> tuple[dict, int]:  # fmt: skip
    masses, stiff = st.sweep_masses, st.sweep_stiffnesses
    ds, stats = run_sweep(case, masses, stiff, config_toml=st.toml, progress=update,
                          checkpoint_dir=checkpoint_dir, executor=backend.executor,
                          chunk_size=backend.chunk_size)  # fmt: skip
    clear_checkpoints(checkpoint_dir, str(ds.attrs["study_key"]))
    return sweep_optimum(ds), stats.n_total


def compared_designs(case: Case, optimum: np.ndarray, sweep: dict) -> dict[str, np.ndarray]:
    """The designs the optimum is compared with, by :data:`COMPARED` name: (m_a kg, k_a
    N/m, b_a N s/m) each.  The paper's TMD (0.057 kg, 22.6 N/m) and the sweep optimum
    (``sweep``: :func:`~cdpr_tmd.studies.sweep.sweep_optimum`'s dict) take the
    configured damping; the closed forms are those for the optimum's mass at ``case``'s
    linearised pose.  A sweep without optimum is left out.

    An optimum of several TMDs (``3 k`` values) is compared with single TMDs: theirs
    are padded with NaN to ``3 k`` (:func:`~cdpr_tmd.studies.optimize.design_case`
    leaves such TMDs out), the closed forms for one TMD of the optimum's total mass."""
    b = case.tmd.damping
    optimum = np.asarray(optimum, dtype=float)
    pad = np.full(optimum.size - 3, np.nan)
    total = float(np.nansum(optimum.reshape(-1, 3)[:, 0]))

    def one(m, k, c):
        return np.concatenate([[m, k, c], pad])

    out = {"optimum": optimum, "paper_tmd": one(PAPER_OPT_MASS, PAPER_OPT_STIFFNESS, b)}
    if sweep.get("optimum_mass") is not None:
        out["sweep_optimum"] = one(sweep["optimum_mass"], sweep["optimum_stiffness"], b)
    lp = linear_parameters(case.with_tmds(case.tmds[:1]))
    for name, t in closed_form_tunings(lp.m_e, lp.k_e, total).items():
        out[name] = one(total, t.stiffness, t.damping)
    return out


def _tmd_dict(t: np.ndarray) -> dict:
    """A design's values by parameter name: floats for one TMD, lists (one value per
    TMD present) for several."""
    d = np.asarray(t, dtype=float).reshape(-1, 3)
    d = d[np.isfinite(d[:, 0])]
    if d.shape[0] == 1:
        return {name: float(v) for name, v in zip(OPTIMIZE_PARAMETERS, d[0], strict=True)}
    return {name: [float(v) for v in d[:, i]] for i, name in enumerate(OPTIMIZE_PARAMETERS)}


def _total_mass(t: np.ndarray) -> float:
    return float(np.nansum(np.asarray(t, dtype=float).reshape(-1, 3)[:, 0]))


def parameter_labels(n_tmds: int) -> list[str]:
    """The ``parameter`` coordinate of an optimize dataset: ``mass``, ``stiffness``,
    ``damping`` for one TMD; ``mass_1``, ``stiffness_1``, ... for several."""
    if n_tmds == 1:
        return list(OPTIMIZE_PARAMETERS)
    return [f"{p}_{j}" for j in range(1, n_tmds + 1) for p in OPTIMIZE_PARAMETERS]


def run_optimize(
    cfg: dict | OptimizeSettings,
    *,
    robust: bool = False,
    pareto: bool = False,
    sweep: dict | None = None,
    objective: str | None = None,
    progress=None,
    log: SearchLog | None = None,
    backend: Backend = LOCAL,
) -> xr.Dataset:
    """Run the optimisation the ``[optimize]`` keys describe, as one results dataset
    (study ``"optimize"``, not written).

    Parameters
    ----------
    cfg : OptimizeSettings or dict
        The settings (:func:`optimize_settings`), or a configuration (resolved here).
    robust : bool
        Also the robust study: the design optimal at the configured pose and the
        workspace-robust one (objective ``"worst"`` over the optimize pose grid), both
        over the ``[workspace]`` grid, and their detuning by
        :data:`~cdpr_tmd.config.grids.DETUNING_FACTORS` in mass and stiffness.
    pareto : bool
        Also the Pareto front (objective against mass ratio).
    sweep : dict, optional
        The extended sweep's :func:`~cdpr_tmd.studies.sweep.sweep_optimum` at the
        configured pose if already known (reproduce); otherwise the sweep is run.
    objective : str, optional
        Overrides ``optimize.objective``.
    progress : callable, optional
        ``progress(n)`` after each batch of ``n`` simulations.
    log : SearchLog, optional
        Checkpoints every batch of every search and evaluation (and the sweep's
        chunks, in the same folder): a rerun resumes and gives the same dataset
        (``created`` included: the log's).
    backend : Backend
        Where every batch of simulations runs (:class:`~cdpr_tmd.studies.runner.Backend`:
        here, or a Dask cluster); the results are the same.

    Returns
    -------
    xarray.Dataset
        See ``docs/optimize.md`` (the variables and attributes of ``optimize.nc``).
    """
    st = _settings_of(cfg, pareto, objective)
    problem = st.problem_for(objective)
    case = problem.case
    toml = st.toml
    created = utc_now() if log is None else log.created
    nominal = None
    if problem.scenarios:  # robust design: the nominal optimum first, a seed of the search
        p_nom = st.pose
        nominal = _search(st, p_nom, progress, log, backend, seeds=peak_seeds(p_nom))
        result = _search(st, problem, progress, log, backend, seeds=nominal.tmd[None, :])
        n_sim = nominal.n_simulations + result.n_simulations
    else:
        result = _search(st, problem, progress, log, backend, seeds=peak_seeds(problem))
        n_sim = result.n_simulations
    unit = problem.unit  # of the objective: s, or m for the rms
    from cdpr_tmd.output.report import excitation_text

    if sweep is None:
        sweep, n = _sweep_optimum(st, case, progress,
                                  None if log is None else log.checkpoint_dir, backend)  # fmt: skip
        n_sim += n
    designs = compared_designs(case, result.tmd, sweep)
    names = list(designs)
    ev = evaluate_designs(problem, np.array([designs[n] for n in names]), progress, log, backend)
    n_sim += ev["n_simulations"]
    at_pose = simulate(design_case(case, result.tmd))
    data = {
        "tmd": ("parameter", result.tmd, {"units": "kg, N/m, N s/m", "long_name": "optimum TMD"}),
        "lower_bound": ("parameter", problem.lower, {"long_name": "search box, low end"}),
        "upper_bound": ("parameter", problem.upper, {"long_name": "search box, high end (mass capped by max_mass_ratio)"}),
        "history": ("batch", result.history, {"units": unit, "long_name": "best penalised objective after each batch"}),
        "history_phase": ("batch", result.history_phase),
        "candidate_tmd": (("candidate", "parameter"), result.candidates),
        "candidate_objective": ("candidate", result.candidate_objective, {"units": unit}),
        "candidate_stroke": ("candidate", result.candidate_stroke, {"units": "m", "long_name": "exact stroke"}),
        "candidate_stroke_proxy": ("candidate", result.candidate_proxy, {"units": "m", "long_name": "linear-model stroke"}),
        "objective_pose_x": ("objective_pose", np.array([p[0] for p in problem.poses]), {"units": "m"}),
        "objective_pose_y": ("objective_pose", np.array([p[1] for p in problem.poses]), {"units": "m"}),
        "compared_tmd": (("compared", "parameter"), np.array([designs[n] for n in names])),
        "compared_settling_time": ("compared", ev["settling_time"], {"units": "s", "long_name": "settling time at the configured pose (NaN: not settled)"}),
        "compared_certified_time": ("compared", ev["certified_time"], {"units": "s"}),
        "compared_objective": ("compared", ev["objective"], {"units": unit}),
        "compared_stroke": ("compared", ev["stroke"], {"units": "m", "long_name": "exact stroke at the configured pose"}),
    }  # fmt: skip
    coords = {"parameter": parameter_labels(problem.n_tmds), "compared": names}
    attrs = {
        "objective": problem.objective,
        "metric": problem.metric,
        "excitation": excitation_text(
            dataclasses.asdict(case.excitation),
            dataclasses.asdict(case.base) if case.base.active else None,
        ),
        "objective_value": result.objective,
        "settling_time": at_pose.settling_time,
        "certified_time": at_pose.certified_time,
        "stroke": result.stroke,
        "stroke_ok": int(result.stroke_ok),
        "pose_x": case.x,
        "pose_y": case.y,
        "platform_mass": case.platform_mass,
        "max_mass_ratio": st.max_mass_ratio,
        "max_stroke": problem.max_stroke,
        "seed": int(st.budget["seed"]),
        "tmd_count": problem.n_tmds,
        "n_evaluations": result.n_evaluations,
        "robust": int(robust),
        "pareto": int(pareto),
    }
    if nominal is not None:
        unc = uncertain_comparison(problem, {"nominal": nominal.tmd, "robust": result.tmd},
                                   progress, log, backend)  # fmt: skip
        n_sim += unc["n_simulations"]
        data.update({
            "uncertain_tmd": (("uncertain_design", "parameter"), np.array([nominal.tmd, result.tmd])),
            **{f"uncertain_{k}": ("uncertain_design", unc[k], {"units": u}) for k, u in
               (("objective", "s"), ("mean", "s"), ("p90", "s"), ("p_spec", "1"))},
        })  # fmt: skip
        coords["uncertain_design"] = ["nominal", "robust"]
        attrs.update(uncertain_samples=len(problem.scenarios), settling_spec=problem.spec,
                     risk=problem.risk, quantile=problem.quantile,
                     confidence=problem.confidence)  # fmt: skip
    if robust:
        found = {} if problem.scenarios else {problem.objective: result}
        tmds = []
        for obj in ("pose", "worst"):  # the order of DESIGNS
            if obj not in found:
                p_obj = st.problem_for(obj)
                r = _search(st, p_obj, progress, log, backend, seeds=peak_seeds(p_obj))
                n_sim += r.n_simulations
                found[obj] = r
            tmds.append(found[obj].tmd)
        tmds = np.array(tmds)
        xs, ys = st.xs, st.ys
        ws_t, ws_c = workspace_times(case, tmds, xs, ys, progress, log, backend)
        n_sim += ws_t.size
        det = detuning(st.problem_for("worst"), tmds, DETUNING_FACTORS, progress, log, backend)
        n_sim += det["n_simulations"]
        dims3 = ("design", "y", "x")
        dimd = ("design", "mass_error", "stiffness_error")
        data.update({
            "design_tmd": (("design", "parameter"), tmds),
            "design_objective": ("design", np.array([found[o].objective for o in ("pose", "worst")]), {"units": unit, "long_name": "each design's own objective"}),
            "workspace_settling_time": (dims3, ws_t, {"units": "s", "long_name": "settling time over the workspace grid (NaN: not settled)"}),
            "workspace_certified_time": (dims3, ws_c, {"units": "s"}),
            "detuning_pose_time": (dimd, det["pose_time"], {"units": unit, "long_name": "metric at the configured pose, detuned TMD"}),
            "detuning_worst": (dimd, det["objective"], {"units": unit, "long_name": "worst metric over the optimize pose grid, detuned TMD"}),
        })  # fmt: skip
        coords.update({
            "design": list(DESIGNS),
            "x": ("x", xs, {"units": "m"}),
            "y": ("y", ys, {"units": "m"}),
            "mass_error": ("mass_error", np.asarray(DETUNING_FACTORS), {"units": "1", "long_name": "relative mass error"}),
            "stiffness_error": ("stiffness_error", np.asarray(DETUNING_FACTORS), {"units": "1"}),
        })  # fmt: skip
    if pareto:
        front = pareto_front(problem, population=st.pareto_population,
                             generations=st.pareto_generations, seed=st.budget["seed"],
                             start=result.tmd,
                             progress=progress, log=log, backend=backend)  # fmt: skip
        n_sim += front["n_simulations"]
        data.update({
            "front_tmd": (("front", "parameter"), front["tmd"]),
            "front_mass_ratio": ("front", front["mass_ratio"]),
            "front_objective": ("front", front["objective"], {"units": "s"}),
            "front_stroke": ("front", front["stroke"], {"units": "m", "long_name": "exact stroke"}),
            "front_stroke_proxy": ("front", front["stroke_proxy"], {"units": "m"}),
        })  # fmt: skip
    key = optimize_key(st, robust=robust, pareto=pareto, objective=problem.objective)
    attrs["n_simulations"] = int(n_sim)
    return xr.Dataset(
        data, coords=coords, attrs={**provenance("optimize", key, toml, created), **attrs}
    )


def optimize_key(cfg: dict | OptimizeSettings, *, robust: bool, pareto: bool,
                 objective: str | None = None) -> str:  # fmt: skip
    """The study key of an optimize run: the configuration, the case and the parts run."""
    st = _settings_of(cfg, pareto, objective)
    obj = st.problem.objective if objective is None else objective
    return study_key("optimize", st.toml, case_key(st.case), robust, pareto, obj)


def summary_from_dataset(ds: xr.Dataset) -> dict:
    """The JSON-ready summary of an ``optimize`` dataset (``docs/optimize.md``): ``tmd``,
    ``objective``, ``metric``, ``settling_time`` (s, at the configured pose),
    ``stroke`` (m), ``n_simulations``, ``comparison`` (each design's ``mass``,
    ``stiffness``, ``damping``, ``mass_ratio``, ``settling_time``, ``certified_time``,
    ``objective``, ``stroke``), and more; ``robust`` and ``pareto`` when run."""
    a = ds.attrs
    m_e = float(a["platform_mass"])
    tmd = ds["tmd"].values
    out = {
        "tmd": _tmd_dict(tmd),
        "objective": str(a["objective"]),
        "metric": str(a["metric"]),
        "excitation": str(a.get("excitation", "")),
        "objective_value": _num(a["objective_value"]),
        "settling_time": _num(a["settling_time"]),
        "certified_time": _num(a["certified_time"]),
        "stroke": _num(a["stroke"]),
        "stroke_ok": bool(a["stroke_ok"]),
        "mass_ratio": _total_mass(tmd) / m_e,
        "tmd_count": int(a.get("tmd_count", 1)),
        "max_mass_ratio": float(a["max_mass_ratio"]),
        "max_stroke": float(a["max_stroke"]),
        "pose": [float(a["pose_x"]), float(a["pose_y"])],
        "n_objective_poses": int(ds["objective_pose_x"].size),
        "seed": int(a["seed"]),
        "bounds": {
            n: [float(lo), float(hi)]
            for n, lo, hi in zip(
                OPTIMIZE_PARAMETERS,
                ds["lower_bound"].values[:3],
                ds["upper_bound"].values[:3],
                strict=True,
            )
        },  # fmt: skip
        "n_evaluations": int(a["n_evaluations"]),
        "n_simulations": int(a["n_simulations"]),
        "comparison": {},
    }
    for i, name in enumerate(ds["compared"].values.tolist()):
        t = ds["compared_tmd"].values[i]
        out["comparison"][str(name)] = {
            **_tmd_dict(t),
            "mass_ratio": _total_mass(t) / m_e,
            "settling_time": _num(ds["compared_settling_time"].values[i]),
            "certified_time": _num(ds["compared_certified_time"].values[i]),
            "objective": _num(ds["compared_objective"].values[i]),
            "stroke": _num(ds["compared_stroke"].values[i]),
        }
    if "design_tmd" in ds:
        out["robust"] = robust_summary(ds)
    if "uncertain_tmd" in ds:  # optimize.uncertainty: nominal vs robust optimum
        out["uncertainty"] = {
            "samples": int(a["uncertain_samples"]),
            "settling_spec": float(a["settling_spec"]),
            "designs": {
                str(name): {**_tmd_dict(ds["uncertain_tmd"].values[i]),
                            **{k: _num(ds[f"uncertain_{k}"].values[i])
                               for k in ("objective", "mean", "p90", "p_spec")}}
                for i, name in enumerate(ds["uncertain_design"].values)
            },
        }  # fmt: skip
    if "front_tmd" in ds:
        out["pareto"] = [
            {**_tmd_dict(ds["front_tmd"].values[i]),
             "mass_ratio": float(ds["front_mass_ratio"].values[i]),
             "objective": _num(ds["front_objective"].values[i]),
             "stroke": _num(ds["front_stroke"].values[i])}
            for i in range(ds.sizes["front"])
        ]  # fmt: skip
    return out


def robust_summary(ds: xr.Dataset) -> dict:
    """The robust study of an ``optimize`` dataset: per design its TMD, its own
    objective, and over the ``[workspace]`` grid the worst settling time and where, the
    mean, the value at the configured pose and at the grid's corner farthest from it
    (s, NaN-free: a pose that did not settle makes the worst None and is counted); and
    the detuning table (worst over every mass and stiffness error within each of
    :data:`DETUNING_LEVELS`)."""
    xs, ys = ds["x"].values, ds["y"].values
    px, py = float(ds.attrs["pose_x"]), float(ds.attrs["pose_y"])
    cx, cy = farthest_corner(xs, ys, px, py)
    err = ds["mass_error"].values
    designs = {}
    for d, name in enumerate(ds["design"].values.tolist()):
        st = map_statistics(ds["workspace_settling_time"].values[d], xs, ys, (px, py), (cx, cy))
        rows = []
        pt, wt = ds["detuning_pose_time"].values[d], ds["detuning_worst"].values[d]
        i0 = int(np.argmin(np.abs(err)))
        for level in DETUNING_LEVELS:
            sel = np.abs(err) <= level / 100.0 + 1e-12
            sub_p, sub_w = pt[np.ix_(sel, sel)], wt[np.ix_(sel, sel)]
            rows.append({
                "error_percent": level,
                "pose_time_worst": _num(np.max(sub_p)) if np.all(np.isfinite(sub_p)) else None,
                "grid_worst": _num(np.max(sub_w)),
                "pose_time_increase_percent": _num(100 * (np.max(sub_p) / pt[i0, i0] - 1)),
                "grid_worst_increase_percent": _num(100 * (np.max(sub_w) / wt[i0, i0] - 1)),
            })  # fmt: skip
        designs[str(name)] = {
            "tmd": _tmd_dict(ds["design_tmd"].values[d]),
            "own_objective": _num(ds["design_objective"].values[d]),
            "workspace_worst": st["worst"],
            "workspace_worst_at": st["worst_at"],
            "workspace_mean": st["mean"],
            "workspace_not_settled": st["not_settled"],
            "at_pose": st["at_pose"],
            "at_corner": st["at_corner"],
            "detuning": rows,
        }
    return {"corner": [float(cx), float(cy)], "designs": designs,
            "workspace_grid": [int(xs.size), int(ys.size)]}  # fmt: skip


def optimize_study(
    cfg: dict | OptimizeSettings,
    out_dir: str | Path | None = None,
    *,
    pareto: bool = False,
    quiet: bool = False,
    on_batch=None,
    cluster: Cluster | None = None,
) -> dict:
    """``cdpr-tmd optimize``: the optimum and its comparison; with ``out_dir``, also the
    robust study, ``<out_dir>/optimize.nc`` (reused when made from the same inputs and
    intact), the figures and ``optimize.md`` / ``optimize.html``; with ``pareto``, the
    front (and its figure with ``out_dir``).

    With ``out_dir``, every batch is checkpointed in ``<out_dir>/.checkpoints``
    (:class:`~cdpr_tmd.studies.searchlog.SearchLog`, keyed by the inputs): an
    interrupted run resumes where it stopped and gives the same file as an
    uninterrupted one.  Without it nothing is kept.  ``on_batch(i)`` is called after
    each checkpointed batch (tests interrupt a run with it).  ``cluster``: where the
    simulations run (:class:`~cdpr_tmd.catalog.Cluster`; default here).

    Returns
    -------
    dict
        :func:`summary_from_dataset`, with ``elapsed_s`` and, with ``out_dir``,
        ``file``, ``figures``, ``report`` and ``n_computed`` (0 when the file was
        reused).
    """
    from cdpr_tmd.output.plots import plot_optimize, save_figures
    from cdpr_tmd.output.report import write_optimize_report

    t0 = time.perf_counter()
    robust = out_dir is not None
    st = _settings_of(cfg, pareto)  # refuse a bad problem before any work
    problem = st.problem
    if pareto and problem.n_tmds > 1:
        raise ConfigError(
            "optimize.tmd_count",
            f"--pareto takes designs of one TMD, got optimize.tmd_count = {problem.n_tmds} "
            "(docs/several_tmds.md)",
        )
    if pareto and not (st.bounds[1][0] > st.bounds[0][0]):
        raise ConfigError(
            "optimize.mass", "--pareto needs a mass interval [lo, hi], not one value"
        )
    total = st.check_size(robust=robust)
    ds = None
    path = None
    if out_dir is not None:
        out_dir = Path(out_dir)
        path = confined(out_dir, "optimize.nc")
        if out_dir.is_dir():
            remove_stale_partials(out_dir)
        ds, why = check_existing(
            path, optimize_key(st, robust=True, pareto=pareto), "optimize", schema_for=_schemas
        )
        if why is not None:
            note(why)
        if ds is None:
            writable_folder(out_dir)
    computed = 0
    if ds is None:
        ckpt = None if out_dir is None else confined(out_dir, ".checkpoints")
        log = SearchLog(ckpt, optimize_key(st, robust=True, pareto=pareto), on_batch)
        with (
            progress_bar(total, "optimize", quiet) as update,
            (cluster or Cluster()).backend() as backend,
        ):
            ds = run_optimize(st, robust=robust, pareto=pareto, progress=update, log=log,
                              backend=backend)  # fmt: skip
        computed = int(ds.attrs["n_simulations"])
        if path is not None:
            write_dataset(ds, path)
        log.clear()
    summary = summary_from_dataset(ds)
    summary["n_computed"] = computed
    if out_dir is not None:
        summary["file"] = str(path)
        summary["figures"] = [str(p) for p in save_figures(plot_optimize(ds), out_dir)]
    summary["elapsed_s"] = time.perf_counter() - t0
    if out_dir is not None:
        md, html = write_optimize_report(summary, out_dir)
        summary["report"] = [str(md), str(html)]
    return summary


def reproduce_section(cfg: dict | OptimizeSettings, sweep: dict, backend: Backend = LOCAL) -> dict:
    """The optimisation section of the reproduce report: the ``"pose"`` objective at the
    configured pose with the ``[optimize]`` budget, compared with the paper's TMD, the
    given sweep optimum (``sweep_optimum``'s dict of the extended sweep, not rerun) and
    the closed forms (:func:`summary_from_dataset`); its simulations run on
    ``backend`` (reproduce's cluster)."""
    st = _settings_of(cfg, objective="pose")
    st.check_size(robust=False)
    ds = run_optimize(st, sweep=sweep, objective="pose", backend=backend)
    return summary_from_dataset(ds)


# -- the declaration -------------------------------------------------------------------
def _schemas(name: str):
    """The schema of ``optimize.nc`` (the only file this module reads back)."""
    return SCHEMA if name == "optimize" else None


def _run(st: OptimizeSettings, ctx: RunContext) -> dict:
    return optimize_study(st, ctx.out_dir, pareto=st.pareto, quiet=ctx.quiet,
                          cluster=ctx.cluster)  # fmt: skip


def _values(v) -> str:
    """One value, or one per TMD joined by ``+``, to 4 significant digits."""
    return " + ".join(f"{x:.4g}" for x in v) if isinstance(v, list) else f"{v:.4g}"


def design_set(t: dict) -> str:
    """The ``--set`` options that give a design (repr: the values round-trip, so
    ``simulate`` with them reproduces the result); ``tmd.N.key`` for several TMDs."""
    names = ("mass", "stiffness", "damping")
    if not isinstance(t["mass"], list):
        return " ".join(f"--set tmd.{n}={t[n]!r}" for n in names)
    return " ".join(
        f"--set tmd.{j}.{n}={t[n][j - 1]!r}" for j in range(1, len(t["mass"]) + 1) for n in names
    )


def _lines(s: dict) -> list[str]:
    """What ``cdpr-tmd optimize`` prints."""
    from cdpr_tmd.output.report import METRIC_WORDS

    unit = " m" if s["metric"] in ("rms", "peak_frf") else " s"
    lines = [
        f"optimize: objective {s['objective']} "
        f"({METRIC_WORDS.get(s['metric'], s['metric'] + ' time')}), {s['n_simulations']} "
        f"simulations in {s['elapsed_s']:.2f} s",
        f"optimum       : {design_set(s['tmd'])}",
        f"settling time : {fmt(s['settling_time'], ' s')} at the configured pose "
        f"(objective {fmt(s['objective_value'], unit)}); stroke {fmt(s['stroke'], ' m')}"
        + ("" if s["stroke_ok"] else " (above optimize.max_stroke)"),
    ]
    for name, c in s["comparison"].items():
        lines.append(f"  {name:13s} m_a {_values(c['mass'])} kg, k_a {_values(c['stiffness'])} "
                     f"N/m, b_a {_values(c['damping'])} N s/m: "
                     f"{fmt(c['settling_time'], ' s', 4)}"
                     + ("" if s["metric"] == "settling" else
                        f", objective {fmt(c['objective'], unit, 5)}"))  # fmt: skip
    if "uncertainty" in s:
        u = s["uncertainty"]
        for name, d in u["designs"].items():
            lines.append(f"  {name:8s} optimum under uncertainty ({u['samples']} samples): m_a "
                         f"{_values(d['mass'])} kg, k_a {_values(d['stiffness'])} N/m, b_a "
                         f"{_values(d['damping'])} N s/m: objective {fmt(d['objective'])}, "
                         f"mean {fmt(d['mean'], ' s', 4)}, p90 {fmt(d['p90'], ' s', 4)}, "
                         f"P(T <= {u['settling_spec']:g} s) {fmt(d['p_spec'], '', 4)}")  # fmt: skip
    if "robust" in s:
        for name, d in s["robust"]["designs"].items():
            lines.append(
                f"  {name}: worst over the workspace {fmt(d['workspace_worst'], ' s', 4)}"
            )
    if "file" in s:
        lines.append(f"-> {s['file']}, {s['report'][0]}")
    return lines


def _report(s: dict) -> list[tuple]:
    """``optimize.md``'s blocks without its title."""
    from cdpr_tmd.output.report import optimize_blocks

    return optimize_blocks(s)[1:]


def _interrupted(r: Resolved, ctx: RunContext) -> str | None:
    if ctx.out_dir is None:
        return "optimize without --out checkpoints nothing"
    return None  # every finished batch is checkpointed in --out: a rerun resumes


def _figures(ds):
    from cdpr_tmd.output.plots import plot_optimize

    return plot_optimize(ds)


STUDY = Study(
    name="optimize",
    title="cdpr-tmd optimize: the TMD of least settling time",
    help="the TMD (mass, stiffness, damping) of least settling time by a global search; "
    "with --out also the workspace-robust design, the detuning table and optimize.md",
    docs="docs/optimize.md",
    report=_report,
    lines=_lines,
    settings=optimize_settings,
    run=_run,
    files=(ResultsFile("optimize", SCHEMA, _figures),),
    out_optional=True,
    in_reproduce=False,
    options=(
        Option(
            ("--pareto",),
            "pareto",
            {
                "action": "store_true",
                "help": "also the Pareto front of the objective against the mass ratio (NSGA-II)",
            },
        ),
    ),  # fmt: skip
    interrupted=_interrupted,
    # A small population and budget on a 2 x 2 pose grid: every file, figure and report
    # line of the study, in seconds.
    tiny=(
        "optimize.popsize=4",
        "optimize.generations=1",
        "optimize.polish_rounds=1",
        "optimize.polish_points=2",
        "optimize.candidates=1",
        "optimize.nx=2",
        "optimize.ny=2",
    ),  # fmt: skip
)
