"""The studies beyond the paper that ``reproduce`` runs after the paper's (unless
``--paper-only``): every declared study with ``in_reproduce`` (:mod:`cdpr_tmd.catalog`),
each exactly as its own command runs it (:func:`~cdpr_tmd.workflows.driver.run_study`:
results file reused when made from the same inputs, progress bar, figures and its own
Markdown file), into the report's output folder; the report's section "Models beyond
the paper" is made of the same sections as their Markdown files.

Decision: a study that does not apply to the configuration (its ``applies``: e.g. the
3-DOF model with an electromagnetic TMD, or the pretension study's one-TMD
re-optimisation with several TMDs) is skipped, and the report says why; a bad value
in an applicable study's keys is refused before the paper's study runs.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

from cdpr_tmd.catalog import studies
from cdpr_tmd.catalog.spec import RunContext, Study
from cdpr_tmd.config import load_config
from cdpr_tmd.config.keys import SCHEMA
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.studies.common import note
from cdpr_tmd.workflows.driver import not_applicable, prepare, resolve, run_study, section
from cdpr_tmd.workflows.partner import Partner, claim_entry, units


def beyond(cfg=None) -> dict[str, Study]:
    """The studies ``reproduce`` runs after the paper's, in name order."""
    return {n: s for n, s in studies().items() if s.in_reproduce}


def sections() -> tuple[str, ...]:
    """The configuration sections that only the studies beyond the paper read: each
    such study's ``[<name>]`` table."""
    return tuple(n for n in beyond() if n in SCHEMA)


def _hint(study: str) -> str:
    return f"in the {study} study that reproduce runs after the paper's; --paper-only skips it"


def reproduce_config(
    path: str | Path | None, overrides: Iterable[str] = (), *, paper_only: bool = False
) -> dict:
    """:func:`~cdpr_tmd.config.load_config` for ``reproduce``.

    A bad key of a study beyond the paper (a section of :func:`sections`) is a
    ConfigError naming the key and saying that ``--paper-only`` skips that study; with
    ``paper_only``, those sections are not checked: when one of them holds a bad value,
    they are not read at all (their built-in values stay, said on stderr), since the
    paper's study does not use them.
    """
    overrides = list(overrides)
    own = sections()
    try:
        return load_config(path, overrides)
    except ConfigError as exc:
        study = str(exc.key).split(".")[0].split("[")[0]
        if study not in own:
            raise
        if not paper_only:
            raise ConfigError(exc.key, f"{exc.message} ({_hint(study)})") from None
    cfg = load_config(path, overrides, ignore=own)
    note(
        "reproduce --paper-only: the keys of ["
        + "], [".join(own)
        + "] are not read (the studies it skips; one holds a bad value)"
    )
    return cfg


def check_beyond(cfg) -> None:
    """Check the inputs of every study beyond the paper that applies, so that
    ``reproduce`` refuses them before the paper's study runs: a ConfigError naming the
    key, and that ``--paper-only`` skips the study."""
    r = resolve(cfg)
    skip = not_applicable(r)
    for name, study in beyond().items():
        if name in skip:
            continue
        try:
            prepare(study, r)
        except ConfigError as exc:
            raise ConfigError(exc.key, f"{exc.message} ({_hint(name)})") from None


def beyond_studies(cfg, out_dir: str | Path | RunContext, *, quiet: bool = False,
                   partner: Partner | None = None,
                   times: Mapping[str, float] | None = None) -> dict:  # fmt: skip
    """Run (or reuse) each study beyond the paper that applies into ``out_dir`` (or the
    context's folder and cluster); returns study name -> its summary (``n_computed`` 0
    when its file was reused), or ``{"skipped": why}`` for a study that does not apply.

    This process runs them in :func:`run_orders`' first order (of ``times``, as
    there). With ``partner``
    (:mod:`cdpr_tmd.workflows.partner`, which takes them in the second order), the
    studies it claimed come from it: this process runs every study the partner has not
    claimed, then collects the partner's summaries; the result is in the name order
    either way (the report's)."""
    ctx = out_dir if isinstance(out_dir, RunContext) else RunContext(Path(out_dir), quiet)
    r = resolve(cfg)
    skip = not_applicable(r)
    studies_ = beyond()
    out: dict = {}
    theirs = []
    for name in studies_:
        if name in skip:
            out[name] = {"skipped": skip[name]}
    for token in _orders(tuple(n for n in studies_ if n not in skip), times)[0]:
        mine = units(token) if partner is None else claim_entry(partner.claim, token)
        for name in mine:
            out[name] = run_study(studies_[name], r, ctx)
        theirs += [n for n in units(token) if n not in mine]

    def waiting(name: str) -> None:
        if not ctx.quiet:
            note(f"reproduce: waiting for the {name} study (run by a second process)")

    for name in theirs:
        out[name] = partner.collect(name, lambda n=name: run_study(studies_[n], r, ctx), waiting)
    return {name: out[name] for name in studies_}


def beyond_names(cfg) -> tuple[str, ...]:
    """The studies beyond the paper that :func:`beyond_studies` runs for ``cfg`` (those
    that apply), in name order (the report's)."""
    skip = not_applicable(resolve(cfg))
    return tuple(n for n in beyond() if n not in skip)


def run_orders(
    cfg, times: Mapping[str, float] | None = None
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The orders in which ``reproduce``'s main process and its partner process
    (:mod:`cdpr_tmd.workflows.partner`) take the studies of :func:`beyond_names`.

    Decision (what a cold start measured: each model's kernel costs 15-55 s of CPU to
    compile, and a process that needs a kernel the other one is compiling waits for it,
    :func:`~cdpr_tmd.numerics.codegen.ensure_compiled`): the main process, which has
    compiled the paper's model, takes first the studies that declare the most kernels of
    their own (``Study.kernels``), ties in name order; the partner takes the same list
    from its end, but every study that declares none (it runs the paper's model only,
    whose kernels the main process is compiling at the start) after those that declare
    some.

    With ``times`` (study -> s, what each took in an earlier warm run of this
    configuration on this machine, :mod:`cdpr_tmd.workflows.history`) that name every
    one of them, both take them longest first (ties in name order): whichever process
    is free takes the longest study left, so that the last to start is a short one and
    the two end close together; a study that follows another (``Study.follows``:
    it repeats its simulations, which then come from memory) is one entry with it,
    ``"tmds+adaptive"``, of their summed time, which the process that claims the first
    claims whole (:func:`~cdpr_tmd.workflows.partner.units`).  Results do not depend on the order; only the time
    does."""
    return _orders(beyond_names(cfg), times)


def _orders(
    names: tuple[str, ...], times: Mapping[str, float] | None = None
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """:func:`run_orders` of the studies ``names`` (those that apply, in name order)."""
    studies_ = beyond()
    if times is not None and all(n in times for n in names):
        groups = [[n, *(f for f in names if studies_[f].follows == n)]
                  for n in names if studies_[n].follows not in names]  # fmt: skip
        groups.sort(key=lambda g: -sum(times[n] for n in g))
        if sorted(n for g in groups for n in g) == sorted(names):  # (no chain of follows)
            longest = tuple("+".join(g) for g in groups)
            return longest, longest
    main = tuple(sorted(names, key=lambda n: -len(studies_[n].kernels)))
    own = [n for n in reversed(main) if studies_[n].kernels]
    return main, tuple(own + [n for n in reversed(main) if not studies_[n].kernels])


def beyond_blocks(results: dict | None) -> list[tuple]:
    """The report's section "Models beyond the paper": one subsection per study of
    ``results`` (study -> its summary), or, for ``None`` (``reproduce --paper-only``),
    one line saying they were skipped."""
    out: list[tuple] = [("h2", "Models beyond the paper")]
    if results is None:
        runs = ", ".join(f"`cdpr-tmd {n} --out DIR` ({s.docs})" for n, s in beyond().items())
        return out + [("p", f"Skipped (`reproduce --paper-only`); each runs alone: {runs}.")]
    out += [
        ("p", "Studies the paper does not make, each also a command of its own that writes "
              "the same section to its own Markdown file beside its results file. A results "
              "file already in the output folder from the same inputs is reused."),
        ("table", ["Study", "Results file", "Simulations", "Computed by this run", "Time (s)"],
         [[s, Path(r["file"]).name, str(r["n_simulations"]), str(r["n_computed"]),
           f"{r['elapsed_s']:.1f}"] for s, r in results.items() if "skipped" not in r]),
    ]  # fmt: skip
    demote = {"h1": "h2", "h2": "h3"}
    reg = studies()
    for name, summary in results.items():
        if "skipped" in summary:
            out.append(("p", f"`cdpr-tmd {name}`: skipped, it does not apply to this "
                             f"configuration: {summary['skipped']}."))  # fmt: skip
            continue
        for blk in section(reg[name], summary):
            out.append((demote.get(blk[0], blk[0]), *blk[1:]))
    return out


__all__ = [
    "beyond",
    "beyond_blocks",
    "beyond_studies",
    "check_beyond",
    "not_applicable",
    "reproduce_config",
    "sections",
]
