"""Study drivers behind the CLI: sweep, workspace, figures, and the whole paper study.

Each driver takes a resolved configuration (``cdpr_tmd.config.load_config``) and
an output folder, writes its results files (atomically, resumable through
checkpoints in ``<out>/.checkpoints``) and figures, and returns a JSON-ready
summary.  A finished results file made from the same inputs is reused as is, once its
content checksum is verified; a corrupted one, or one made from a different
configuration, is recomputed and replaced, saying so on stderr.  Hidden ``.partial``
files and checkpoint folders a killed run left behind are removed when a study starts.
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
from collections.abc import Callable, Collection
from pathlib import Path

from cdpr_tmd.catalog import Cluster, RunContext, figures_of, get_study, schema_for
from cdpr_tmd.catalog.calibrate import preset_residuals
from cdpr_tmd.catalog.figures import figures_settings, figures_study
from cdpr_tmd.catalog.linear import linear_settings, tunings_comparison
from cdpr_tmd.catalog.optimize import problem_from_config, reproduce_section
from cdpr_tmd.config import config_to_toml, tmd_tables
from cdpr_tmd.config.grids import check_optimize_limits
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.fileio import writable_folder
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.params import TABLE_I_DAMPING, TABLE_I_STIFFNESS
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.output.plots import FORMATS, figure_formats, save_figures
from cdpr_tmd.output.report import collect_warnings
from cdpr_tmd.reference import (  # noqa: F401  (re-exported for callers)
    PAPER_MASS_RATIO,
    PAPER_NO_TMD,
    PAPER_OPT_MASS,
    PAPER_OPT_SETTLING,
    PAPER_OPT_STIFFNESS,
    PAPER_REDUCTION,
)
from cdpr_tmd.studies.common import note, progress_bar  # noqa: F401  (re-exported)
from cdpr_tmd.studies.distributed import DEFAULT_TIMEOUT, study_executor
from cdpr_tmd.studies.runner import (
    DEFAULT_CHUNK_SIZE,
    Backend,
)
from cdpr_tmd.studies.store import ENGINE, FORMAT, open_results
from cdpr_tmd.workflows import history
from cdpr_tmd.workflows import partner as partners
from cdpr_tmd.workflows.beyond import beyond_blocks, beyond_studies, check_beyond, run_orders
from cdpr_tmd.workflows.driver import compile_timer, prepare, resolve, run_study


def _context(out_dir, quiet: bool, executor, chunk_size: int, scheduler, security,
             scheduler_timeout: float, **kw) -> RunContext:  # fmt: skip
    """The run context of the Python API's keyword arguments (``kw``: the context's
    other fields, e.g. ``on_chunk_done``, ``figures``)."""
    cluster = Cluster(scheduler=scheduler, security=security, timeout=scheduler_timeout,
                      chunk_size=chunk_size, executor=executor)  # fmt: skip
    return RunContext(out_dir=Path(out_dir), quiet=quiet, cluster=cluster, **kw)


def sweep_study(
    cfg: dict,
    out_dir: str | Path,
    *,
    extended: bool = False,
    quiet: bool = False,
    figures: bool = True,
    on_chunk_done: Callable[[int], None] | None = None,
    executor=None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    scheduler: str | None = None,
    security=None,
    scheduler_timeout: float = DEFAULT_TIMEOUT,
) -> dict:
    """Run (or reuse) the TMD sweep at the configured pose; write ``sweep.nc``,
    ``sweep.md`` and the figures: the declared study ``sweep``
    (:mod:`cdpr_tmd.catalog.sweep`) through :func:`~cdpr_tmd.workflows.driver.run_study`.

    Parameters
    ----------
    cfg : dict
        Resolved configuration (:func:`~cdpr_tmd.config.load_config`).
    out_dir : path
        Output folder (results file, figures, ``.checkpoints``).
    extended : bool
        Extend the stiffness axis to ``sweep.extended_stiffness_max``.
    quiet : bool
        No progress bar.
    figures : bool
        Draw the figures.
    on_chunk_done : callable, optional
        ``on_chunk_done(chunk_index)`` after each chunk is checkpointed.
    executor : optional
        Object with ``submit(fn, *args)`` the chunks go to (see
        :func:`~cdpr_tmd.studies.runner.run_cases`).
    chunk_size : int
        Simulations per chunk (checkpoint, compiled call, task).
    scheduler : str, optional
        Instead of ``executor``: a Dask scheduler address (``tcp://HOST:PORT``,
        ``tls://HOST:PORT``) or ``"local"`` (a 2-worker ``LocalCluster`` on 127.0.0.1),
        connected for this study (:func:`~cdpr_tmd.studies.distributed.dask_executor`).
    security : distributed.security.Security, optional
        TLS settings for a ``tls://`` scheduler.
    scheduler_timeout : float
        Bounded wait for the scheduler and its first worker, s.
    """
    ctx = _context(out_dir, quiet, executor, chunk_size, scheduler, security,
                   scheduler_timeout, on_chunk_done=on_chunk_done, figures=figures)  # fmt: skip
    return run_study("sweep", cfg, ctx, options={"extended": extended})


def workspace_study(
    cfg: dict,
    out_dir: str | Path,
    *,
    tmd: tuple[float, float] | None = None,
    quiet: bool = False,
    figures: bool = True,
    on_chunk_done: Callable[[int], None] | None = None,
    executor=None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    scheduler: str | None = None,
    security=None,
    scheduler_timeout: float = DEFAULT_TIMEOUT,
) -> dict:
    """Run (or reuse) the workspace maps; write ``workspace.nc``, ``workspace.md`` and
    Figs. 13-15 (the declared study ``workspace``, :mod:`cdpr_tmd.catalog.workspace`).

    ``tmd=(m_a, k_a)`` overrides the configured TMD mass (kg) and stiffness (N/m) (the
    results file keeps the configuration's text as its provenance, and the TMD mapped
    in its attributes); the other parameters are those of :func:`sweep_study`.
    """
    r = resolve(cfg)
    if tmd is not None:
        r = dataclasses.replace(r, case=r.case.with_tmd(*tmd))
    ctx = _context(out_dir, quiet, executor, chunk_size, scheduler, security,
                   scheduler_timeout, on_chunk_done=on_chunk_done, figures=figures)  # fmt: skip
    return run_study("workspace", r, ctx)


def linear_analysis(case: Case, optimum: tuple[float | None, float | None]) -> dict:
    """The linearised platform at ``case``'s pose and Den Hartog's tunings for the
    paper's TMD mass and for ``optimum = (m_a, k_a)`` (the sweep's; ``(None, None)`` if
    it has none), JSON-ready, for the report.

    Returns
    -------
    dict
        ``platform_mass`` (kg), ``linear_stiffness`` (k_e = sum(pt/l0), N/m),
        ``frequency_rad_s`` and ``frequency_hz`` (sqrt(k_e / m_e)); ``paper_tmd`` with
        the paper's ``mass`` and ``stiffness``, Den Hartog's ``den_hartog_stiffness``
        and ``den_hartog_damping`` for that mass and
        ``frequency_above_platform_percent`` (how far sqrt(k_a / m_a) lies above the
        platform's frequency); ``optimum_tmd`` (None without an optimum) with ``mass``,
        ``stiffness``, ``den_hartog_stiffness``, ``den_hartog_damping`` and
        ``stiffness_from_den_hartog_percent`` (100 (k_a / k_DH - 1)).
    """
    import math

    from cdpr_tmd.model.linear import den_hartog

    p = case.describe()
    me, ke = p["robot"]["platform_mass"], p["linear_stiffness"]
    w = math.sqrt(ke / me)
    dh_paper = den_hartog(me, ke, PAPER_OPT_MASS)
    out = {
        "platform_mass": me,
        "linear_stiffness": ke,
        "frequency_rad_s": w,
        "frequency_hz": w / (2 * math.pi),
        "paper_tmd": {
            "mass": PAPER_OPT_MASS,
            "stiffness": PAPER_OPT_STIFFNESS,
            "den_hartog_stiffness": dh_paper.stiffness,
            "den_hartog_damping": dh_paper.damping,
            "frequency_above_platform_percent": 100
            * (math.sqrt(PAPER_OPT_STIFFNESS / PAPER_OPT_MASS) / w - 1),
        },
        "optimum_tmd": None,
    }
    m, k = optimum
    if m is not None:
        dh = den_hartog(me, ke, m)
        out["optimum_tmd"] = {
            "mass": m,
            "stiffness": k,
            "den_hartog_stiffness": dh.stiffness,
            "den_hartog_damping": dh.damping,
            "stiffness_from_den_hartog_percent": 100 * (k / dh.stiffness - 1),
        }
    return out


def reproduce(
    cfg: dict,
    out_dir: str | Path,
    *,
    quiet: bool = False,
    paper_only: bool = False,
    svg: bool = False,
    executor=None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    scheduler: str | None = None,
    security=None,
    scheduler_timeout: float = DEFAULT_TIMEOUT,
) -> dict:
    """The whole paper study: centre sweep (stated and extended grid), time responses,
    workspace maps with the sweep's optimum, model figures, the classic linear tunings
    against the time-domain optimum at the configured TMD mass
    (:func:`~cdpr_tmd.workflows.linear.tunings_comparison`), the amplitude dependence
    (the declared study ``amplitude``: ``amplitude.nc``), the global
    optimum of (m_a, k_a, b_a) at the configured pose against the paper's TMD, the sweep
    optimum and the closed forms (:func:`~cdpr_tmd.workflows.optimize.reproduce_section`),
    and the report (which points to ``cdpr-tmd calibrate``, not run here: docs/calibration.md).
    Then, unless ``paper_only``, the studies beyond the paper
    (:func:`~cdpr_tmd.workflows.beyond.beyond_studies`: the electromagnetic TMD, the 3-DOF
    platform, the pretension study, one TMD against two, each with its results file,
    figures and Markdown file in ``out_dir``) for the report's section "Models beyond
    the paper" (``summary["beyond"]``, None when skipped); their inputs are checked
    first.  On a machine of two cores or more, a second process shares those studies
    (:mod:`cdpr_tmd.workflows.partner`: it starts on them while the paper's study runs
    here; not with ``executor`` / ``scheduler``, nor with ``CDPR_TMD_PROCESSES=1``);
    it is ended when this returns.  The order in which the two take the studies comes
    from their times in an earlier warm run of this configuration on this machine
    (:mod:`cdpr_tmd.workflows.history`; a run that compiled next to nothing records
    them), else from their kernels (:func:`~cdpr_tmd.workflows.beyond.run_orders`).
    A configuration of several
    TMDs (``[[tmd]]``) is refused (ConfigError naming ``tmd``): the paper's study has one.

    Every figure is written as PNG (the report shows those); ``svg``: also as SVG.

    The summary also has ``elapsed_s`` (s, wall) and ``compile_s`` (s of it numba spent
    compiling kernels not in its cache, :func:`compile_timer`; the partner process's
    compilation added), ``partner_studies`` (the studies the partner process ran),
    ``config_hash``
    (:func:`config_hash` of this configuration) and ``other_configuration``: the results
    files already in ``out_dir`` made from another configuration, with their Markdown
    files and figures (:func:`other_configuration_files`); the report lists them, takes
    nothing from them, and they are left in place.

    ``executor`` / ``scheduler`` (one connection for the whole study), ``security``,
    ``scheduler_timeout`` and ``chunk_size`` as in :func:`sweep_study`: the sweep, the
    workspace maps, the time responses, the linear tunings, the amplitude section, the
    optimisation section and the studies beyond the paper run there (the few single
    simulations of the report's table run here).
    """
    out_dir = Path(out_dir)
    n_tmds = len(tmd_tables(cfg))
    if n_tmds > 1:
        raise ConfigError(
            "tmd",
            f"reproduce is the paper's study of one TMD, the configuration has {n_tmds} "
            "([[tmd]]); several TMDs run in simulate, sweep (TMD 1 varied), workspace, "
            "optimize (optimize.tmd_count) and tmds (docs/several_tmds.md)",
        )
    check_paper(cfg)
    if not paper_only:
        check_beyond(cfg)
    writable_folder(out_dir)
    local = executor is None and scheduler is None
    formats = ("png", "svg") if svg else ("png",)
    resolved_toml = resolve(cfg).toml
    key = history.history_key(config_hash(resolved_toml))
    times = None if paper_only else history.load_times(key)
    partner = partners.start(
        list(run_orders(cfg, times)[1]), config_to_toml(cfg), resolved_toml, out_dir, formats
    ) if local and not paper_only and partners.wanted() else None  # fmt: skip
    try:
        with (
            figure_formats(formats),
            compile_timer() as compiling,
            study_executor(
                executor, scheduler, security=security, timeout=scheduler_timeout
            ) as ex,
        ):
            summary = _reproduce(cfg, out_dir, quiet=quiet, paper_only=paper_only,
                                 executor=ex, chunk_size=chunk_size, compiling=compiling,
                                 partner=partner, times=times)  # fmt: skip
    finally:
        partners.stop(partner)
    if local and summary["beyond"] is not None and summary["compile_s"] <= history.WARM_COMPILE_S:
        ran = {n: b["elapsed_s"] for n, b in summary["beyond"].items()
               if b.get("n_computed") and isinstance(b.get("elapsed_s"), float)}  # fmt: skip
        history.record_times(key, {**(times or {}), **ran})
    return summary


#: The declared studies of reproduce's paper part, with their options.
PAPER_STUDIES = {"sweep": {"extended": True}, "workspace": {}, "amplitude": {}}


def check_paper(cfg) -> None:
    """Check the inputs of reproduce's paper part before the first runs (a ConfigError
    naming the key): the declared studies of :data:`PAPER_STUDIES` (inputs and sizes),
    the linear tunings' mode (``linear.mode`` for this model) and the optimisation
    section (its size and its search box)."""
    r = resolve(cfg)
    for name, options in PAPER_STUDIES.items():
        prepare(get_study(name), r, options)
    linear_parameters(r.case, linear_settings(r, check_size=False).mode)
    check_optimize_limits(dict(r.raw), robust=False, pareto=False)
    problem_from_config(dict(r.raw), "pose")


def config_hash(config_toml: str) -> str:
    """A short hash (12 hex digits of SHA-256) of a resolved configuration's TOML text
    (``config_toml``, as results files carry it in their provenance)."""
    return hashlib.sha256(config_toml.encode("utf-8")).hexdigest()[:12]


def _results_attrs(path: Path) -> dict | None:
    """The file attributes of the cdpr-tmd results file ``path`` (read lazily, no
    data), or None if it is not one (or cannot be read)."""
    import xarray as xr

    try:
        with xr.open_dataset(path, engine=ENGINE) as ds:
            attrs = dict(ds.attrs)
    except Exception:  # noqa: BLE001 - h5py/xarray raise many kinds for a foreign file
        return None
    if attrs.get("cdpr_tmd_format") != FORMAT or not isinstance(attrs.get("config_toml"), str):
        return None
    return attrs


def _figure_files(path: Path, out_dir: Path) -> list[str]:
    """The figure files in ``out_dir`` that the results file ``path`` gives (the stems
    :func:`figures_of` draws, in each saved format); none if
    the file cannot be read or drawn."""
    import matplotlib.pyplot as plt

    try:
        figs = figures_of(open_results(path, schema_for=schema_for))
    except Exception:  # noqa: BLE001 - a file we cannot draw has no figures of ours
        return []
    for fig in figs.values():
        plt.close(fig)
    return [f"{stem}.{fmt}" for stem in figs for fmt in FORMATS
            if (out_dir / f"{stem}.{fmt}").is_file()]  # fmt: skip


def other_configuration_files(out_dir: str | Path, config_toml: str,
                              ours: Collection[str] = ()) -> list[dict]:  # fmt: skip
    """The results files in ``out_dir`` made from another configuration than
    ``config_toml`` (their provenance's ``config_toml`` differs), each with the files
    drawn or written from it: a study's Markdown file (``<stem>.md``) and its figures.
    ``ours``: names of files known to be of ``config_toml`` (those this run wrote or
    reused: a reused file's key holds the configuration), not opened.

    Returns
    -------
    list of dict
        ``file`` (name), ``study``, ``config_hash`` (:func:`config_hash` of its
        configuration) and ``companions`` (names of its Markdown file and figures in
        ``out_dir``), sorted by file name.  Nothing is moved or removed.
    """
    out_dir = Path(out_dir)
    found = []
    for path in sorted(out_dir.glob("*.nc")):
        if path.name in ours:
            continue
        attrs = _results_attrs(path)
        if attrs is None or attrs["config_toml"] == config_toml:
            continue
        md = [f"{path.stem}.md"] if (out_dir / f"{path.stem}.md").is_file() else []
        found.append({
            "file": path.name,
            "study": str(attrs.get("study")),
            "config_hash": config_hash(attrs["config_toml"]),
            "companions": md + _figure_files(path, out_dir),
        })  # fmt: skip
    return found


def _results_files(summary, out_dir: Path) -> set[str]:
    """The names of the results files in ``out_dir`` that ``summary`` (reproduce's, its
    sections' and studies' summaries nested) names under the key ``file``."""
    found: set[str] = set()
    folder = Path(out_dir).resolve()  # the summaries' paths are resolved, --out may not be
    stack = [summary]
    while stack:
        d = stack.pop()
        if isinstance(d, dict):
            f = d.get("file")
            if isinstance(f, str) and Path(f).resolve().parent == folder:
                found.add(Path(f).name)
            stack += d.values()
        elif isinstance(d, (list, tuple)):
            stack += d
    return found


def _reproduce(cfg: dict, out_dir: Path, *, quiet: bool, paper_only: bool, executor,
               chunk_size: int, compiling: Callable[[], float],
               partner: partners.Partner | None = None,
               times: dict[str, float] | None = None) -> dict:  # fmt: skip
    from cdpr_tmd.output.report import write_report

    t_start = time.perf_counter()
    r = resolve(cfg)  # the configuration, resolved once for every section
    case = r.case
    sweep = sweep_study(r, out_dir, extended=True, quiet=quiet, executor=executor,
                        chunk_size=chunk_size)  # fmt: skip
    opt = (sweep["optimum_mass"], sweep["optimum_stiffness"])
    if opt[0] is None:
        opt = (case.tmd.mass, case.tmd.stiffness)
    paper_tmd = case.with_tmd(PAPER_OPT_MASS, PAPER_OPT_STIFFNESS)
    res_paper_tmd = simulate(paper_tmd)
    ws = workspace_study(r, out_dir, tmd=opt, quiet=quiet, executor=executor,
                         chunk_size=chunk_size)  # fmt: skip
    figs = figures_study(figures_settings(r), out_dir, tmd=opt, extra={"paper_tmd": paper_tmd},
                         executor=executor)  # fmt: skip
    t1_case = case.replace(stiffness=TABLE_I_STIFFNESS, damping=TABLE_I_DAMPING).with_tmd(*opt)
    t1_no = simulate(t1_case.without_tmd())
    t1_tmd = simulate(t1_case)
    tunings = tunings_comparison(linear_settings(r, check_size=False), case, executor=executor,
                                 chunk_size=chunk_size)  # fmt: skip
    ctx = RunContext(Path(out_dir), quiet, Cluster(executor=executor, chunk_size=chunk_size))
    amplitude = run_study("amplitude", r, ctx)
    amplitude_blocks = get_study("amplitude").report(amplitude)
    preset = preset_residuals()
    optimum = reproduce_section(
        dict(r.raw), sweep, Backend(executor=executor, chunk_size=chunk_size)
    )
    ts_paper_tmd = res_paper_tmd.settling_time if res_paper_tmd.settled else None
    t0 = sweep["no_tmd_settling_time"]
    summary = {
        "out_dir": str(out_dir),
        "sweep": sweep,
        "paper_tmd_at_centre": {
            "mass": PAPER_OPT_MASS,
            "stiffness": PAPER_OPT_STIFFNESS,
            "settling_time": ts_paper_tmd,
            "reduction_percent": 100 * (1 - ts_paper_tmd / t0)
            if ts_paper_tmd is not None and t0
            else None,
        },
        "workspace": ws,
        "figures": figs,
        "parameters": case.describe(),
        "linear_analysis": linear_analysis(
            case, (sweep["optimum_mass"], sweep["optimum_stiffness"])
        ),
        "linear_tunings": tunings,
        "amplitude": amplitude,
        "amplitude_blocks": amplitude_blocks,
        "calibrated_preset": preset,
        "optimize": optimum,
        "table_I": {
            "no_tmd": t1_no.settling_time if t1_no.settled else None,
            "tmd": t1_tmd.settling_time if t1_tmd.settled else None,
        },
    }
    summary["figure_files"] = (
        sweep.get("figures", []) + ws.get("figures", []) + figs["figures"]
        + amplitude.get("figures", [])
    )  # fmt: skip
    summary["beyond"] = (
        None if paper_only else beyond_studies(r, ctx, partner=partner, times=times)
    )
    summary["beyond_blocks"] = beyond_blocks(summary["beyond"])
    summary["elapsed_s"] = time.perf_counter() - t_start
    summary["compile_s"] = compiling() + (partner.compile_s if partner is not None else 0.0)
    summary["partner_studies"] = list(partner.ran) if partner is not None else []
    toml = r.toml
    summary["config_hash"] = config_hash(toml)
    summary["other_configuration"] = others = other_configuration_files(
        out_dir, toml, ours=_results_files(summary, out_dir)
    )
    for o in others:
        note(f"{out_dir / o['file']} ({o['study']} study) and its "
             f"{len(o['companions'])} file(s) are of another configuration (config hash "
             f"{o['config_hash']}, this run's {summary['config_hash']}): not in this "
             "report, left in place")  # fmt: skip
    summary["warnings"] = collect_warnings(summary)
    md, html = write_report(summary, out_dir)
    del summary["beyond_blocks"], summary["amplitude_blocks"]  # (the report's blocks)
    summary["report"] = [str(md), str(html)]
    return summary


def plot_file(path: str | Path, out_dir: str | Path | None = None) -> list[str]:
    """Redraw the figures of a results file without simulating.

    Raises
    ------
    ResultsFileError
        If the file is missing, not a cdpr-tmd results file, lacks what its study needs,
        or its content does not match its checksum (corrupted or edited).
    """
    ds = open_results(path, schema_for=schema_for)
    out = Path(out_dir) if out_dir is not None else Path(path).resolve().parent
    return [str(p) for p in save_figures(figures_of(ds), out)]
