"""What every study driver shares: the progress bar, notes to the user on stderr,
reusing a finished results file or running the study into it, and the summary, figures
and Markdown file of a study beyond the paper."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from cdpr_tmd.fileio import atomic_write_text, confined, remove_stale_partials, writable_folder
from cdpr_tmd.output.plots import figures_for, save_figures
from cdpr_tmd.output.report import study_markdown
from cdpr_tmd.studies.store import check_existing, write_dataset


@contextmanager
def progress_bar(total: int, desc: str, quiet: bool):
    """A tqdm bar on stderr; silent when quiet or when stderr is not a terminal."""
    from tqdm import tqdm

    disable = quiet or not sys.stderr.isatty()
    bar = tqdm(total=total, desc=desc, unit="sim", disable=disable, file=sys.stderr, smoothing=0.1)
    try:
        yield bar.update
    finally:
        bar.close()


def note(message: str) -> None:
    """Tell the user something on stderr (not silenced by ``quiet``: it is about their
    files, not progress)."""
    print(f"cdpr-tmd: {message}", file=sys.stderr)


def reuse_or_run(path: Path, key: str, study: str, total: int, quiet: bool,
                 run: Callable) -> tuple:  # fmt: skip
    """The results file ``path`` of ``study`` if it was made from the same inputs
    (``key``) and is intact, else ``run(progress)`` under a progress bar of ``total``
    simulations, written atomically to ``path``.  Why an existing file is not reused is
    said on stderr.  Returns ``(dataset, simulations computed now)``."""
    out_dir = path.parent
    if out_dir.is_dir():
        remove_stale_partials(out_dir)
    ds, why = check_existing(path, key, study=study)
    if ds is not None:
        return ds, 0
    if why is not None:
        note(why)
    writable_folder(out_dir)
    with progress_bar(total, study, quiet) as update:
        ds = run(update)
    write_dataset(ds, path)
    return ds, int(ds.attrs["n_simulations"])


def study_summary(study: str, ds, path: Path, computed: int, t0: float, fields: dict) -> dict:
    """The summary of a study beyond the paper (``electromagnetic``, ``platform3dof``,
    ``pretension``, ``tmds``) once :func:`reuse_or_run` gave its dataset ``ds`` from
    ``path``: ``file``, ``n_simulations``, ``n_computed``, ``elapsed_s`` (since
    ``t0``, ``time.perf_counter``), then ``fields``; its figures are drawn beside the
    file (``figures``) and its section written to ``<study>.md`` (``report``, by
    :func:`~cdpr_tmd.output.report.study_markdown`)."""
    summary = {
        "file": str(path),
        "n_simulations": int(ds.attrs["n_simulations"]),
        "n_computed": computed,
        "elapsed_s": time.perf_counter() - t0,
        **fields,
    }
    summary["figures"] = [str(p) for p in save_figures(figures_for(ds), path.parent)]
    md = confined(path.parent, f"{study}.md")
    atomic_write_text(md, study_markdown(study, summary))
    summary["report"] = str(md)
    return summary
