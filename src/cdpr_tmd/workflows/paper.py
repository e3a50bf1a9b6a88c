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

import hashlib
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog import Cluster, RunContext, get_study, schema_for, studies
from cdpr_tmd.config import case_from_config, config_to_toml, tmd_tables
from cdpr_tmd.config.grids import sweep_axes, workspace_axes
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.fileio import confined, remove_stale_partials, writable_folder
from cdpr_tmd.model.case import Case
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.output.plots import FORMATS, figures_for, save_figures
from cdpr_tmd.output.report import collect_warnings, domain_summary, response_warnings
from cdpr_tmd.reference import (  # noqa: F401  (re-exported for callers)
    PAPER_MASS_RATIO,
    PAPER_NO_TMD,
    PAPER_OPT_MASS,
    PAPER_OPT_SETTLING,
    PAPER_OPT_STIFFNESS,
    PAPER_REDUCTION,
)
from cdpr_tmd.studies.distributed import DEFAULT_TIMEOUT, study_executor
from cdpr_tmd.studies.responses import model_curves, run_responses
from cdpr_tmd.studies.runner import (
    DEFAULT_CHUNK_SIZE,
    RunStats,
    clean_checkpoint_leftovers,
    clear_checkpoints,
)
from cdpr_tmd.studies.store import ENGINE, FORMAT, check_existing, open_results, write_dataset
from cdpr_tmd.studies.sweep import run_sweep, sweep_key, sweep_optimum
from cdpr_tmd.studies.workspace import run_workspace, workspace_key, workspace_summary
from cdpr_tmd.workflows.beyond import beyond_blocks, beyond_studies, check_beyond
from cdpr_tmd.workflows.calibration import preset_residuals
from cdpr_tmd.workflows.common import note, progress_bar  # noqa: F401  (re-exported)
from cdpr_tmd.workflows.driver import run_study
from cdpr_tmd.workflows.linear import tunings_comparison
from cdpr_tmd.workflows.optimize import reproduce_section


def _checkpoints(out_dir: Path) -> Path:
    return confined(out_dir, ".checkpoints")


def _clean_leftovers(out_dir: Path) -> None:
    """Remove hidden ``.partial`` files and manifest-less checkpoint folders that a
    killed run left in ``out_dir``."""
    remove_stale_partials(out_dir)
    clean_checkpoint_leftovers(_checkpoints(out_dir))


def _run_or_reuse(out_dir: Path, name: str, key: str, total: int, quiet: bool, run):
    """The finished ``<name>.nc`` if made from the same inputs and intact, else
    ``run(...)`` with a progress bar and checkpoints, written atomically; returns
    ``(ds, stats, path)`` (a reused file counts all ``total`` simulations as reused).
    Why an existing file is not reused (corrupted, of a different configuration), and
    checkpoint chunks found corrupted, are said on stderr."""
    path = confined(out_dir, f"{name}.nc")
    _clean_leftovers(out_dir)
    ds, why = check_existing(path, key, study=name)
    if ds is not None:
        return ds, RunStats(total, 0, total, ds.attrs["created"]), path
    if why is not None:
        note(why)
    writable_folder(out_dir)
    ckpt = _checkpoints(out_dir)
    with progress_bar(total, name, quiet) as update:
        ds, stats = run(checkpoint_dir=ckpt, progress=update)
    if stats.n_rejected_chunks:
        note(
            f"{stats.n_rejected_chunks} checkpoint chunk(s) of {name} in {ckpt} failed "
            "verification (corrupted) and were recomputed"
        )
    write_dataset(ds, path)
    clear_checkpoints(ckpt, key)
    return ds, stats, path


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
    """Run (or reuse) the TMD sweep at the configured pose; write ``sweep.nc`` and figures.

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
    out_dir = Path(out_dir)
    case = case_from_config(cfg)
    masses, stiff = sweep_axes(cfg, extended=extended)
    toml = config_to_toml(cfg)
    key = sweep_key(case, masses, stiff, toml)
    t0 = time.perf_counter()
    with study_executor(executor, scheduler, security=security, timeout=scheduler_timeout) as ex:
        ds, stats, path = _run_or_reuse(
            out_dir, "sweep", key, 1 + masses.size * stiff.size, quiet,
            lambda **kw: run_sweep(case, masses, stiff, config_toml=toml,
                                   on_chunk_done=on_chunk_done, executor=ex,
                                   chunk_size=chunk_size, **kw),
        )  # fmt: skip
    elapsed = time.perf_counter() - t0
    summary = {
        "file": str(path),
        "pose": [case.x, case.y],
        "tmd_damping": case.tmd.damping,
        "n_simulations": stats.n_total,
        "n_computed": stats.n_computed,
        "n_reused": stats.n_reused,
        "elapsed_s": elapsed,
        **sweep_optimum(ds),
        **domain_summary(ds, case),
    }
    if extended:
        summary["stated_grid"] = sweep_optimum(ds, stiffness_max=cfg["sweep"]["stiffness_max"])
    if figures:
        summary["figures"] = [str(p) for p in save_figures(figures_for(ds), out_dir)]
    return summary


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
    """Run (or reuse) the workspace maps; write ``workspace.nc`` and Figs. 13-15.

    ``tmd=(m_a, k_a)`` overrides the configured TMD mass (kg) and stiffness (N/m); the
    other parameters are those of :func:`sweep_study`.
    """
    out_dir = Path(out_dir)
    case = case_from_config(cfg)
    case = case.with_tmd(*(tmd if tmd is not None else (None, None)))
    xs, ys = workspace_axes(cfg)
    for x in (xs[0], xs[-1]):
        for y in (ys[0], ys[-1]):
            case.at_pose(x, y)  # refuses a grid that leaves the workspace, before any work
    toml = config_to_toml(cfg)
    key = workspace_key(case, xs, ys, toml)
    t0 = time.perf_counter()
    with study_executor(executor, scheduler, security=security, timeout=scheduler_timeout) as ex:
        ds, stats, path = _run_or_reuse(
            out_dir, "workspace", key, 2 * xs.size * ys.size, quiet,
            lambda **kw: run_workspace(case, xs, ys, config_toml=toml,
                                       on_chunk_done=on_chunk_done, executor=ex,
                                       chunk_size=chunk_size, **kw),
        )  # fmt: skip
    summary = {
        "file": str(path),
        "tmd": {
            "mass": case.tmd.mass,
            "stiffness": case.tmd.stiffness,
            "damping": case.tmd.damping,
        },
        "extent": {"x": [float(xs[0]), float(xs[-1])], "y": [float(ys[0]), float(ys[-1])]},
        "n_simulations": stats.n_total,
        "n_computed": stats.n_computed,
        "n_reused": stats.n_reused,
        "elapsed_s": time.perf_counter() - t0,
        **workspace_summary(ds),
        **domain_summary(ds, case),
    }
    if figures:
        summary["figures"] = [str(p) for p in save_figures(figures_for(ds), out_dir)]
    return summary


def figures_study(
    cfg: dict,
    out_dir: str | Path,
    *,
    tmd: tuple[float, float] | None = None,
    extra: dict | None = None,
    executor=None,
    scheduler: str | None = None,
    security=None,
    scheduler_timeout: float = DEFAULT_TIMEOUT,
) -> dict:
    """Model curves (Figs. 6-7) and free responses (Figs. 11-12); files and figures.

    With ``executor`` or ``scheduler`` (as in :func:`sweep_study`), each free response
    is one task on the cluster (the model curves need no simulation).
    """
    out_dir = Path(out_dir)
    case = case_from_config(cfg)
    if tmd is not None:
        case = case.with_tmd(*tmd)
    toml = config_to_toml(cfg)
    writable_folder(out_dir)
    remove_stale_partials(out_dir)
    curves = model_curves(case, config_toml=toml, created=utc_now())
    cases: dict[str, Case] = {"no_tmd": case.without_tmd(), "tmd": case.with_tmd()}
    cases.update(extra or {})
    with study_executor(executor, scheduler, security=security, timeout=scheduler_timeout) as ex:
        resp = run_responses(cases, config_toml=toml, created=utc_now(), executor=ex)
    p1 = write_dataset(curves, confined(out_dir, "model_curves.nc"))
    p2 = write_dataset(resp, confined(out_dir, "responses.nc"))
    figs = save_figures(figures_for(curves), out_dir) + save_figures(figures_for(resp), out_dir)
    return {
        "files": [str(p1), str(p2)],
        "responses": {
            label: {
                "settling_time": _num(resp[f"settling_time_{label}"]),
                "peak": _num(resp[f"peak_{label}"]),
                "tmd_mass": resp.attrs[f"{label}_tmd_mass"]
                if resp.attrs[f"{label}_tmd_enabled"]
                else None,
                "tmd_stiffness": resp.attrs[f"{label}_tmd_stiffness"]
                if resp.attrs[f"{label}_tmd_enabled"]
                else None,
            }
            for label in cases
        },
        "warnings": response_warnings(resp, cases),
        "figures": [str(p) for p in figs],
    }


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


def _num(v) -> float | None:
    f = float(v)
    return None if f != f else f


def reproduce(
    cfg: dict,
    out_dir: str | Path,
    *,
    quiet: bool = False,
    paper_only: bool = False,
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
    first.  A configuration of several TMDs (``[[tmd]]``) is refused (ConfigError
    naming ``tmd``): the paper's study has one.

    The summary also has ``elapsed_s`` (s, wall) and ``compile_s`` (s of it numba spent
    compiling kernels not in its cache, :func:`compile_timer`), ``config_hash``
    (:func:`config_hash` of this configuration) and ``other_configuration``: the results
    files already in ``out_dir`` made from another configuration, with their Markdown
    files and figures (:func:`other_configuration_files`); the report lists them, takes
    nothing from them, and they are left in place.

    ``executor`` / ``scheduler`` (one connection for the whole study), ``security``,
    ``scheduler_timeout`` and ``chunk_size`` as in :func:`sweep_study`: the sweep, the
    workspace maps, the time responses, the linear tunings, the amplitude section and
    the studies beyond the paper run there; the optimisation section (a few thousand
    simulations) runs here.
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
    if not paper_only:
        check_beyond(cfg)
    writable_folder(out_dir)
    with (
        compile_timer() as compiling,
        study_executor(executor, scheduler, security=security, timeout=scheduler_timeout) as ex,
    ):
        return _reproduce(cfg, out_dir, quiet=quiet, paper_only=paper_only, executor=ex,
                          chunk_size=chunk_size, compiling=compiling)  # fmt: skip


@contextmanager
def compile_timer() -> Iterator[Callable[[], float]]:
    """Measure the time numba spends compiling in this process (kernels not found in
    its on-disk cache) while the context is open: yields a function returning the
    seconds of compilation so far (nested compilations counted once)."""
    from numba.core import event

    listener = event.TimingListener()
    with event.install_listener("numba:compile", listener):
        yield lambda: listener.duration if listener.done else 0.0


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


def other_configuration_files(out_dir: str | Path, config_toml: str) -> list[dict]:
    """The results files in ``out_dir`` made from another configuration than
    ``config_toml`` (their provenance's ``config_toml`` differs), each with the files
    drawn or written from it: a study's Markdown file (``<stem>.md``) and its figures.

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


def _reproduce(cfg: dict, out_dir: Path, *, quiet: bool, paper_only: bool, executor,
               chunk_size: int, compiling: Callable[[], float]) -> dict:  # fmt: skip
    from cdpr_tmd.output.report import write_report

    t_start = time.perf_counter()
    sweep = sweep_study(cfg, out_dir, extended=True, quiet=quiet, executor=executor,
                        chunk_size=chunk_size)  # fmt: skip
    opt = (sweep["optimum_mass"], sweep["optimum_stiffness"])
    if opt[0] is None:
        opt = (cfg["tmd"]["mass"], cfg["tmd"]["stiffness"])
    case = case_from_config(cfg)
    paper_tmd = case.with_tmd(PAPER_OPT_MASS, PAPER_OPT_STIFFNESS)
    res_paper_tmd = simulate(paper_tmd)
    ws = workspace_study(cfg, out_dir, tmd=opt, quiet=quiet, executor=executor,
                         chunk_size=chunk_size)  # fmt: skip
    figs = figures_study(cfg, out_dir, tmd=opt, extra={"paper_tmd": paper_tmd}, executor=executor)
    t1_cfg = {**cfg, "cable": {"stiffness": "table_I", "damping": "table_I"}}
    t1_case = case_from_config(t1_cfg).with_tmd(*opt)
    t1_no = simulate(t1_case.without_tmd())
    t1_tmd = simulate(t1_case)
    tunings = tunings_comparison(cfg, case, executor=executor, chunk_size=chunk_size)
    ctx = RunContext(Path(out_dir), quiet, Cluster(executor=executor, chunk_size=chunk_size))
    amplitude = run_study("amplitude", cfg, ctx)
    amplitude_blocks = get_study("amplitude").report(amplitude)
    preset = preset_residuals()
    optimum = reproduce_section(cfg, sweep)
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
    summary["beyond"] = None if paper_only else beyond_studies(cfg, ctx)
    summary["beyond_blocks"] = beyond_blocks(summary["beyond"])
    summary["elapsed_s"] = time.perf_counter() - t_start
    summary["compile_s"] = compiling()
    toml = config_to_toml(cfg)
    summary["config_hash"] = config_hash(toml)
    summary["other_configuration"] = others = other_configuration_files(out_dir, toml)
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


def figures_of(ds) -> dict:
    """Every figure of a results dataset: its declared study's (``Study.figures``), or
    :func:`~cdpr_tmd.output.plots.figures_for` for the studies not yet declared."""
    name = str(ds.attrs.get("study"))
    declared = studies()
    return declared[name].figures(ds) if name in declared else figures_for(ds)
