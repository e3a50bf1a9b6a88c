"""The one driver of every declared study (:mod:`cdpr_tmd.catalog`): resolve the
configuration once, check the study applies and its size, reuse its results file or
compute it (on the context's cluster), summarise, draw its figures and write its
Markdown file.  It never knows which study it runs."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from cdpr_tmd.catalog import get_study, schema_for, studies
from cdpr_tmd.catalog.spec import Resolved, RunContext, Study, resolve
from cdpr_tmd.config.grids import check_memory, max_simulations
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.fileio import atomic_write_text, confined
from cdpr_tmd.output.plots import save_figures
from cdpr_tmd.output.report import figure_blocks, markdown
from cdpr_tmd.studies.common import note, reuse_or_run


def check_size(study: Study, n: int, raw: Mapping[str, Any], detail: str = "") -> None:
    """Refuse a study of more than ``limits.max_simulations`` simulations, or whose
    results would not fit in this machine's memory, naming the keys that set its size
    (and ``detail``: how its size is counted)."""
    limit = max_simulations(dict(raw))
    how = f" ({detail})" if detail else ""
    if n > limit:
        raise ConfigError(
            study.size_keys,
            f"the {study.name} study has up to {n} simulations{how}; at most "
            f"limits.max_simulations = {limit} are allowed (raise it with --set "
            "limits.max_simulations=N or in [limits])",
        )
    check_memory(study.size_keys, f"the {study.name} study{how}", n)


def prepare(study: Study, cfg, options: Mapping[str, Any] | None = None) -> tuple[Resolved, Any]:
    """Everything checked before any work: the study applies to the configured case
    (else a ConfigError naming the key), its settings and its size."""
    r = resolve(cfg, options)
    why = study.applies(r.case)
    if why is not None:
        raise ConfigError(why[0], f"the {study.name} study does not apply: {why[1]}")
    s = study.settings(r)  # every check of its inputs
    if study.run is not None:  # it runs itself (and checked its own size)
        return r, s
    check_size(study, study.size(s), r.raw, study.size_detail(s))
    return r, s


def docs_pointer(study: Study) -> tuple:
    """The paragraph that sends a reader to the study's page and command."""
    return (
        "p",
        f"Method and the measured results on the built-in configuration: {study.docs}. "
        f"Alone: `cdpr-tmd {study.name} --out DIR` (writes {study.file_name}, its figures "
        f"and {study.name}.md).",
    )


def section(study: Study, summary: dict) -> list[tuple]:
    """The study's report section: its own blocks, the docs pointer and its figures."""
    return [
        *study.report(summary),
        docs_pointer(study),
        *figure_blocks(summary.get("figures")),
    ]


def study_markdown(study: Study | str, summary: dict) -> str:
    """``<name>.md``: the study's title and the section the reproduce report carries."""
    study = get_study(study) if isinstance(study, str) else study
    return markdown([("h1", study.title), *section(study, summary)])


def run_study(
    study: Study | str, cfg, ctx: RunContext | str | Path, *,
    options: Mapping[str, Any] | None = None,
) -> dict:  # fmt: skip
    """Run (or reuse) ``study`` on configuration ``cfg`` into ``ctx.out_dir``.

    Parameters
    ----------
    study : Study or str
        A declared study or its name.
    cfg : dict or Resolved
        ``load_config``'s tree, or a configuration already resolved.
    ctx : RunContext, or a folder
        Output folder, progress, cluster (a folder alone: here, with a progress bar;
        None: no folder, for a study whose ``--out`` is optional).
    options : mapping, optional
        The values of the study's command-line options (``Study.options``), by dest.

    Returns
    -------
    dict
        A study that runs itself (``Study.run``): its summary.  Otherwise ``file``, ``n_simulations``, ``n_computed`` (0 when the file was reused; a
        resumed run leaves out what it took from its checkpoints), ``n_reused``
        (``n_simulations - n_computed``), ``elapsed_s``, the study's own summary (``Study.summarise``), ``warnings``
        (``Study.warnings``, also printed on stderr), ``figures`` and ``report`` (the
        ``<name>.md`` path); the paths of its further files (``Study.text_files``) under
        their keys.
    """
    study = get_study(study) if isinstance(study, str) else study
    if not isinstance(ctx, RunContext):
        ctx = RunContext(out_dir=None if ctx is None else Path(ctx))
    t0 = time.perf_counter()
    r, s = prepare(study, cfg, options)
    if study.run is not None:
        return study.run(s, ctx)
    if ctx.out_dir is None:
        raise ConfigError("--out", f"the {study.name} study writes its results into a folder")
    warnings = list(study.warnings(s))
    for w in warnings:
        note(f"warning: {w}")
    path = confined(Path(ctx.out_dir), study.file_name)
    key = study.key(s)

    checkpoints = confined(Path(ctx.out_dir), ".checkpoints")

    resumed: list[int] = []

    def compute(progress):
        with ctx.cluster.backend(  # connect only when computing
            checkpoint_dir=checkpoints, on_chunk_done=ctx.on_chunk_done, note=note,
            resumed=resumed,
        ) as backend:  # fmt: skip
            return study.compute(s, backend, progress)

    ds, computed = reuse_or_run(path, key, study.name, study.size(s), ctx.quiet, compute,
                                schema_for=schema_for, reuse=ctx.reuse,
                                checkpoint_dir=checkpoints)  # fmt: skip
    n = int(ds.attrs["n_simulations"])
    computed -= sum(resumed)  # taken from the checkpoints of a killed run
    own = study.summarise(s, ds)
    for name, (file_name, text) in study.text_files(s, ds).items():  # e.g. a CSV schedule
        own[name] = str(atomic_write_text(confined(path.parent, file_name), text))
    summary = {
        "file": str(path),
        "n_simulations": n,
        "n_computed": computed,
        "n_reused": n - computed,
        "elapsed_s": time.perf_counter() - t0,
        **own,
        "warnings": warnings + list(own.get("warnings", [])),
    }
    figs = study.figures(ds) if ctx.figures else {}
    summary["figures"] = [str(p) for p in save_figures(figs, path.parent)]
    md = confined(path.parent, f"{study.name}.md")
    atomic_write_text(md, study_markdown(study, summary))
    summary["report"] = str(md)
    return summary


def not_applicable(cfg, *, in_reproduce: bool = True) -> dict[str, str]:
    """Study name -> why it does not apply to ``cfg``'s case, for the (reproduce's)
    studies that do not; the others are absent."""
    case = resolve(cfg).case
    out = {}
    for name, study in studies().items():
        if in_reproduce and not study.in_reproduce:
            continue
        why = study.applies(case)
        if why is not None:
            out[name] = why[1]
    return out


__all__ = [
    "check_size",
    "docs_pointer",
    "not_applicable",
    "prepare",
    "resolve",
    "run_study",
    "section",
    "study_markdown",
]


@contextmanager
def compile_timer() -> Iterator[Callable[[], float]]:
    """Measure the time numba spends compiling in this process (kernels not found in
    its on-disk cache) while the context is open: yields a function returning the
    seconds of compilation so far (nested compilations counted once)."""
    from numba.core import event

    listener = event.TimingListener()
    with event.install_listener("numba:compile", listener):
        yield lambda: listener.duration if listener.done else 0.0
