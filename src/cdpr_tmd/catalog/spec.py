"""What a study declares, once: :class:`Study` (as :class:`~cdpr_tmd.model.systems.spec.System`
is for a model), and what it is given to run: :class:`Resolved` (the configuration,
resolved once) and :class:`RunContext` (where it writes, where its simulations run).

A study module in :mod:`cdpr_tmd.catalog` defines ``STUDY = Study(...)``; the registry
(:mod:`cdpr_tmd.catalog`) finds it, and the CLI command, ``reproduce``'s section, the
results file's schema, ``cdpr-tmd plot``, the report section and the simulation limit
all come from it (the generic driver is :func:`cdpr_tmd.workflows.driver.run_study`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, TypeVar

from cdpr_tmd.config import case_from_config, config_to_toml
from cdpr_tmd.model.case import Case
from cdpr_tmd.studies.distributed import DEFAULT_TIMEOUT, study_executor
from cdpr_tmd.studies.runner import DEFAULT_CHUNK_SIZE, Backend
from cdpr_tmd.studies.store import Schema

S = TypeVar("S")

#: ``progress(n)``: n more simulations done.
Progress = Callable[[int], None]


@dataclass(frozen=True)
class Resolved:
    """A configuration resolved once, for every study of a run.

    Attributes
    ----------
    raw : mapping
        The validated configuration tree (``load_config``), read only by a study's
        ``settings``.
    case : Case
        The configured case (:func:`~cdpr_tmd.config.case_from_config`).
    toml : str
        The configuration as TOML (:func:`~cdpr_tmd.config.config_to_toml`), stored in
        every results file's provenance.
    options : mapping
        The values of the study's command-line :class:`Option` s, by ``dest``.
    """

    raw: Mapping[str, Any]
    case: Case
    toml: str
    options: Mapping[str, Any] = field(default_factory=dict)


def resolve(
    cfg: Mapping[str, Any] | Resolved, options: Mapping[str, Any] | None = None
) -> Resolved:
    """The configuration ``cfg`` (``load_config``'s tree) resolved once: its case and
    TOML text, and the command's ``options`` (a :class:`Resolved` is returned as is,
    with ``options`` if given)."""
    if isinstance(cfg, Resolved):
        return cfg if options is None else dataclasses.replace(cfg, options=dict(options))
    return Resolved(raw=cfg, case=case_from_config(dict(cfg)), toml=config_to_toml(dict(cfg)),
                    options=dict(options or {}))  # fmt: skip


@dataclass(frozen=True)
class Cluster:
    """Where the simulations of a run go: here (no ``scheduler``, no ``executor``) or
    to a Dask scheduler (``docs/scaling.md``).

    Attributes
    ----------
    scheduler : str, optional
        ``tcp://HOST:PORT``, ``tls://HOST:PORT`` or ``"local"`` (a LocalCluster).
    security : optional
        TLS settings for a ``tls://`` scheduler (:func:`~cdpr_tmd.studies.distributed.tls_security`).
    timeout : float
        Bounded wait for the scheduler and its first worker, s.
    chunk_size : int
        Simulations per chunk (checkpoint, compiled call, task).
    executor : optional
        An executor already made (Python API: anything with ``submit``), instead of
        ``scheduler``.
    """

    scheduler: str | None = None
    security: Any = None
    timeout: float = DEFAULT_TIMEOUT
    chunk_size: int = DEFAULT_CHUNK_SIZE
    executor: Any = None

    @contextmanager
    def backend(self, **kw: Any) -> Iterator[Backend]:
        """An :class:`~cdpr_tmd.studies.runner.Backend` for the block: connected to
        the scheduler (once) if there is one; ``kw``: its other fields
        (``checkpoint_dir``, ``on_chunk_done``, ``note``, ``resumed``)."""
        with study_executor(
            self.executor, self.scheduler, security=self.security, timeout=self.timeout
        ) as ex:
            yield Backend(executor=ex, chunk_size=self.chunk_size, **kw)


@dataclass(frozen=True)
class RunContext:
    """What every study is run with, instead of loose keyword arguments.

    Attributes
    ----------
    out_dir : Path or None
        The folder of the results file, figures and Markdown file (None: a study whose
        ``--out`` is optional writes nothing).
    quiet : bool
        No progress bar (it is also off when stderr is not a terminal).
    cluster : Cluster
        Where the simulations run.
    reuse : bool
        Reuse a results file made from the same inputs (False: compute anew).
    on_chunk_done : callable, optional
        ``on_chunk_done(chunk_index)`` after each chunk a checkpointing study writes.
    figures : bool
        Draw the study's figures (False: results file and Markdown only).
    """

    out_dir: Path | None
    quiet: bool = False
    cluster: Cluster = field(default_factory=Cluster)
    reuse: bool = True
    #: ``on_chunk_done(chunk_index)`` after each checkpointed chunk (tests).
    on_chunk_done: Callable[[int], None] | None = None
    #: Draw and save the study's figures.
    figures: bool = True


def _always(case: Case) -> None:
    return None


def _never(summary: dict) -> None:
    return None


@dataclass(frozen=True)
class ResultsFile:
    """A results file a study writes besides ``<name>.nc`` (or instead of it): the
    value of its ``study`` attribute (``<study>.nc``), its schema and its figures, so
    that :func:`~cdpr_tmd.catalog.open_results` and ``cdpr-tmd plot`` know it."""

    study: str
    schema: Schema
    figures: Callable[[Any], dict]


@dataclass(frozen=True)
class Option:
    """An option of a study's command beyond CONFIG, ``--set``, ``--out``, ``--json``
    and the cluster options: its ``flags``, ``dest`` and further ``argparse`` keywords;
    its value reaches ``settings`` as ``Resolved.options[dest]``."""

    flags: tuple[str, ...]
    dest: str
    kwargs: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Study(Generic[S]):
    """One study, declared once.

    Attributes
    ----------
    name : str
        The study's one name: its CLI command, results file ``<name>.nc``, Markdown file
        ``<name>.md``, the results file's ``study`` attribute and its report section.
    title : str
        The title of ``<name>.md``.
    help : str
        The CLI command's one-line help.
    docs : str
        Its documentation page (``docs/....md``).
    settings : callable
        ``settings(resolved) -> S``: the study's frozen, typed settings from the
        configuration, every value checked (a ConfigError names the key), before any
        work.
    size : callable
        ``size(settings) -> int``: simulations the study runs (at most), checked against
        ``limits.max_simulations``.
    size_keys : str
        The keys that set its size, named when the limit refuses it.
    size_detail : callable
        ``size_detail(settings) -> str``: how the size is counted (e.g. "34 masses x
        61 stiffnesses + 1 without the TMD"), said when the limit refuses it.
    run : callable, optional
        ``run(settings, ctx) -> summary``: a study whose shape the one-file driver does
        not fit (several results files, a file only with ``--out``, its own search
        checkpoints) runs itself, from its typed ``settings`` (which made every check of
        its inputs, grids and size, before any work: ``reproduce`` and the driver build
        them first); ``size`` / ``key`` / ``compute`` / ``schema`` may then be left out
        (its files are ``files``).
    files : tuple of ResultsFile
        The results files it writes other than ``<name>.nc`` (with ``run``: all of
        them).
    out_optional : bool
        Its command's ``--out`` has no default: without it the command computes and
        prints but writes nothing (``ctx.out_dir`` is None).
    failure : callable
        ``failure(summary) -> str or None``: a finished run that did not reach its
        goal (not a bad input): the CLI prints it on stderr and exits with status 1.
    interrupted : callable, optional
        ``interrupted(resolved, ctx) -> str or None``: on Ctrl-C, what the command says
        when nothing is kept (exit 130); None: the run checkpoints, a rerun resumes.
    key : callable
        ``key(settings) -> str``: the study key (a hash of every input of its results;
        a results file with the same key is reused).
    compute : callable
        ``compute(settings, backend, progress) -> xarray.Dataset``: the results file's
        content (with provenance); every simulation through ``backend``
        (:class:`~cdpr_tmd.studies.runner.Backend`).
    summarise : callable
        ``summarise(settings, ds) -> dict``: the JSON-ready numbers of the results.
    schema : Schema
        What its results file holds (checked on every open).
    figures : callable
        ``figures(ds) -> {stem: matplotlib Figure}`` (unsaved).
    report : callable
        ``report(summary) -> blocks``: its report section (``("h2", title)``, ``("p",
        text)``, ``("table", head, rows)``, ...), in ``<name>.md`` and in
        ``reproduce``'s report.
    lines : callable
        ``lines(summary) -> list of str``: what its command prints (without ``--json``).
    applies : callable
        ``applies(case) -> (key, reason) or None``: why the study does not apply to a
        configured case (``reproduce`` skips it, saying why; its command refuses it
        naming the key).
    in_reproduce : bool
        ``reproduce`` runs it after the paper's study (unless ``--paper-only``).
    kernels : tuple of str
        The model kinds (``model.kind`` values, e.g. ``"rigid_body"``) whose kernels it
        runs besides the paper's model (``nonlinear``), with the built-in configuration:
        what a cold run compiles for it.  ``reproduce`` orders its two processes' studies
        by it (:func:`~cdpr_tmd.workflows.beyond.run_orders`); the contract test checks it
        against the kernels a tiny run asks the engine for.
    follows : str
        The study whose simulations this one repeats with the built-in configuration
        (``""``: none): run in the same process right after it, the repeats come from
        memory (:mod:`cdpr_tmd.studies.memo`), so ``reproduce``'s two processes take
        the two together when they know their times
        (:func:`~cdpr_tmd.workflows.beyond.run_orders`).  Only the time depends on it.
    options : tuple of Option
        Extra command-line options.
    warnings : callable
        ``warnings(settings) -> list of str``: inputs that are allowed but outside where
        the study's methods are meant to work (printed on stderr, and in the summary's
        ``warnings``).
    tiny : tuple of str
        ``--set`` overrides that make its smallest meaningful run (seconds): what the
        contract test over every study (``tests/contract/test_study_contract.py``) runs.
    text_files : callable
        ``text_files(settings, ds) -> {summary key: (file name, text)}``: further text files
        of its results (e.g. ``adaptive``'s CSV schedules), written atomically beside
        the results file; the summary gets each path under its key.
    """

    name: str
    title: str
    help: str
    docs: str
    report: Callable[[dict], list[tuple]]
    lines: Callable[[dict], list[str]]
    settings: Callable[[Resolved], S] | None = None
    size: Callable[[S], int] | None = None
    size_keys: str = ""
    key: Callable[[S], str] | None = None
    compute: Callable[[S, Backend, Progress], Any] | None = None
    summarise: Callable[[S, Any], dict] | None = None
    schema: Schema | None = None
    figures: Callable[[Any], dict] | None = None
    applies: Callable[[Case], tuple[str, str] | None] = _always
    in_reproduce: bool = True
    kernels: tuple[str, ...] = ()
    follows: str = ""
    options: tuple[Option, ...] = ()
    warnings: Callable[[S], list[str]] = lambda s: []
    tiny: tuple[str, ...] = ()
    size_detail: Callable[[S], str] = lambda s: ""
    run: Callable[[S, RunContext], dict] | None = None
    files: tuple[ResultsFile, ...] = ()
    out_optional: bool = False
    failure: Callable[[dict], str | None] = _never
    interrupted: Callable[[Resolved, RunContext], str | None] | None = None
    text_files: Callable[[S, Any], dict[str, tuple[str, str]]] = lambda s, ds: {}

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"a study name must be an identifier, got {self.name!r}")
        if self.follows == self.name:
            raise ValueError(f"study {self.name!r} cannot follow itself")
        if self.settings is None:
            raise ValueError(f"study {self.name!r} declares no settings")
        one_file = ("size", "key", "compute", "summarise", "schema", "figures")
        if self.run is None:
            left = [f for f in one_file if getattr(self, f) is None]
            if left:
                raise ValueError(
                    f"study {self.name!r} has no run and lacks {', '.join(left)} (the "
                    "one-file driver needs them)"
                )
        elif not self.files:
            raise ValueError(f"study {self.name!r} runs itself: declare its files")

    def results_files(self) -> tuple[ResultsFile, ...]:
        """Every results file it writes: ``<name>.nc`` (one-file studies) and
        ``files``."""
        own = () if self.schema is None else (ResultsFile(self.name, self.schema, self.figures),)
        return own + self.files

    @property
    def file_name(self) -> str:
        """Its results file's name, ``<name>.nc``."""
        return f"{self.name}.nc"

    def results_path(self, out_dir: str | Path) -> Path:
        """``<out_dir>/<name>.nc``."""
        return Path(out_dir) / self.file_name


__all__ = [
    "Cluster",
    "Option",
    "Progress",
    "Resolved",
    "ResultsFile",
    "resolve",
    "RunContext",
    "Schema",
    "Study",
]
