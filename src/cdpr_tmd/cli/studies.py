"""Study sub-commands of the CLI: one command per declared study
(:mod:`cdpr_tmd.catalog`: figures, linear, calibrate, optimize, sweep, workspace,
amplitude, electromagnetic, platform3dof, pretension, tmds, rigidbody, ...), and
``reproduce`` and ``plot``, which are not studies.

Each takes the same CONFIG and ``--set`` options as ``simulate``, ``--out DIR``
for the files it writes and ``--json`` for its summary on stdout.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cdpr_tmd._util import nan_to_none
from cdpr_tmd.catalog import Cluster, RunContext, studies
from cdpr_tmd.config import load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.output.text import fmt
from cdpr_tmd.studies.distributed import DEFAULT_TIMEOUT
from cdpr_tmd.studies.runner import DEFAULT_CHUNK_SIZE

#: Largest ``--chunk-size`` accepted (a chunk is packed in memory at once).
MAX_CHUNK_SIZE = 1_000_000


def _out(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument(
        "--out", default=default, metavar="DIR", help=f"output folder (default {default})"
    )


def _cluster(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group(
        "scaling out (docs/scaling.md; Dask moves pickled tasks: use only a scheduler that "
        "only trusted users can reach)"
    )
    g.add_argument(
        "--scheduler", metavar="ADDRESS", default=None,
        help="run the simulations on the Dask scheduler at tcp://HOST:PORT or "
        "tls://HOST:PORT, or 'local': start a LocalCluster on 127.0.0.1 (2 workers, "
        "1 thread each); needs pip install -e '.[dask]'",
    )  # fmt: skip
    g.add_argument(
        "--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE, metavar="N",
        help=f"simulations per chunk (checkpoint, compiled call, Dask task; default "
        f"{DEFAULT_CHUNK_SIZE})",
    )  # fmt: skip
    g.add_argument(
        "--scheduler-timeout", type=float, default=DEFAULT_TIMEOUT, metavar="SECONDS",
        help=f"wait at most this long for the scheduler and its first worker (default "
        f"{DEFAULT_TIMEOUT:g} s)",
    )  # fmt: skip
    for opt, what in (("--tls-ca-file", "the CA certificate"),
                      ("--tls-cert", "this client's certificate"),
                      ("--tls-key", "this client's private key")):  # fmt: skip
        g.add_argument(opt, metavar="PEM", default=None,
                       help=f"{what} (PEM) for a tls:// scheduler; the three go together "
                       "(default: Dask's distributed.comm.tls configuration)")  # fmt: skip


def cluster_options(args: argparse.Namespace) -> dict:
    """The keyword arguments of a study function from the scaling-out options
    (``chunk_size``, ``scheduler``, ``security``, ``scheduler_timeout``); bad values
    are a ConfigError naming the option."""
    from cdpr_tmd.studies.distributed import check_address, check_timeout, tls_security

    if not 1 <= args.chunk_size <= MAX_CHUNK_SIZE:
        raise ConfigError(
            "--chunk-size", f"must be in [1, {MAX_CHUNK_SIZE}], got {args.chunk_size}"
        )
    timeout = check_timeout(args.scheduler_timeout)
    security = tls_security(args.tls_ca_file, args.tls_cert, args.tls_key)
    scheduler = None if args.scheduler is None else check_address(args.scheduler)
    if security is not None and (scheduler is None or not scheduler.startswith("tls://")):
        raise ConfigError("--tls-ca-file", "TLS settings need --scheduler tls://HOST:PORT")
    return {
        "chunk_size": args.chunk_size,
        "scheduler": scheduler,
        "security": security,
        "scheduler_timeout": timeout,
    }


def add_commands(sub, common) -> None:
    """Register the study sub-commands on the CLI's sub-parser collection."""
    names = ", ".join(n for n, st in studies().items() if st.in_reproduce)
    what = f"the whole paper study, then the studies beyond it ({names}), and the report"
    p = sub.add_parser("reproduce", help=what, description=what[0].upper() + what[1:] + ".")
    common(p)
    _out(p, "results")
    _cluster(p)
    p.add_argument(
        "--paper-only", action="store_true",
        help=f"only the paper's study: skip the studies {names}, and do not check their keys "
        "(the report says how to run each)",
    )  # fmt: skip
    p.add_argument("--svg", action="store_true",
                   help="also write every figure as SVG (default: PNG only)")  # fmt: skip
    p.add_argument(
        "--check", action="store_true",
        help="self-check: compare the report's headline numbers with the stored references "
        "(built-in configuration only); exit 1 naming each number that moved "
        "(docs/self_check.md)",
    )  # fmt: skip

    for name, study in studies().items():  # the declared studies (cdpr_tmd.catalog)
        p = sub.add_parser(name, help=study.help)
        common(p)
        if study.out_optional:
            p.add_argument("--out", default=None, metavar="DIR",
                           help="also write the results file, its figures and report here "
                           "(without it: computed and printed, nothing written)")  # fmt: skip
        else:
            _out(p, f"results/{name}")
        _cluster(p)
        for opt in study.options:
            p.add_argument(*opt.flags, dest=opt.dest, **opt.kwargs)

    p = sub.add_parser("plot", help="redraw the figures of a results file without simulating")
    p.add_argument("file", help="a .nc results file written by a study")
    p.add_argument(
        "--out", default=None, metavar="DIR", help="folder for the figures (default: the file's)"
    )
    p.add_argument("--json", action="store_true", help="print the written paths as JSON")


def _emit(args, summary: dict, lines: list[str]) -> None:
    if args.json:
        print(json.dumps(nan_to_none(summary), allow_nan=False))
    else:
        print("\n".join(lines))


def check_out(out: str, key: str = "--out") -> Path:
    """Refuse an output folder that is empty, is a file, or lies under a file (then it
    cannot be created); the message names ``key`` and the path as typed.  Creates
    nothing (a study creates the folder once its input is known to be good)."""
    if not str(out).strip():
        raise ConfigError(key, "must be a folder path")
    p = Path(out)
    for anc in (p, *p.parents):
        if anc.exists() or anc.is_symlink():
            if anc.is_dir():
                break
            if anc == p:
                raise ConfigError(key, f"{out} is a file, not a folder")
            raise ConfigError(
                key, f"cannot create the folder {out}: {anc} is a file, not a folder"
            )
    return p


def _done(name: str, s: dict) -> str:
    """The first line of a study that wrote a results file and its Markdown report (or
    why reproduce skipped it)."""
    if "skipped" in s:
        return f"{name}: skipped ({s['skipped']})"
    return (f"{name}: {s['n_simulations']} simulations ({s['n_computed']} computed) in "
            f"{s['elapsed_s']:.2f} s -> {s['file']}, {s['report']}")  # fmt: skip


def cluster_of(args: argparse.Namespace) -> Cluster:
    """Where a command's simulations run, from its cluster options (checked: a
    ConfigError names the option)."""
    c = cluster_options(args)
    return Cluster(scheduler=c["scheduler"], security=c["security"],
                   timeout=c["scheduler_timeout"], chunk_size=c["chunk_size"])  # fmt: skip


def run_context(args: argparse.Namespace) -> RunContext:
    """The run context of a study command: ``--out`` (None when the study's is optional
    and not given), ``--quiet`` and the cluster options (checked: a ConfigError names
    the option)."""
    out = None if args.out is None else check_out(args.out)
    return RunContext(out_dir=out, quiet=args.quiet, cluster=cluster_of(args))


def _interrupted(why: str) -> int:
    """Say truthfully that an interrupted command keeps nothing; exit status 130."""
    print(f"cdpr-tmd: interrupted; {why}: a rerun starts afresh", file=sys.stderr)
    return 130


def _declared(study, args: argparse.Namespace) -> int:
    """A declared study's command: load the configuration, run, print; 1 when the run
    did not reach its goal (``Study.failure``), 130 on Ctrl-C."""
    from cdpr_tmd.workflows.driver import resolve, run_study

    cfg = load_config(args.config, args.overrides)
    ctx = run_context(args)
    options = {o.dest: getattr(args, o.dest) for o in study.options}
    r = resolve(cfg, options)
    try:
        s = run_study(study, r, ctx)
    except KeyboardInterrupt:
        why = None if study.interrupted is None else study.interrupted(r, ctx)
        if why is None:
            raise  # its finished work is checkpointed: a rerun resumes
        return _interrupted(why)
    head = [] if study.run is not None else [_done(study.name, s)]
    _emit(args, s, [*head, *study.lines(s)])
    failed = study.failure(s)
    if failed is not None:
        print(f"cdpr-tmd: {failed}", file=sys.stderr)
        return 1
    return 0


def _self_check(args: argparse.Namespace, s: dict, lines: list[str]) -> int:
    """``reproduce --check``: the comparison of ``s`` with the references (one line
    per number after reproduce's lines, or with ``--json`` the comparison and the
    report's paths); 1 naming each number that moved, else 0."""
    from cdpr_tmd.workflows.selfcheck import check_lines, check_result, check_summary

    comparisons = check_summary(s)
    result = {**check_result(comparisons), "report": s["report"], "elapsed_s": s["elapsed_s"]}
    _emit(args, result, lines + check_lines(comparisons))
    if result["moved"]:
        print(f"cdpr-tmd: self-check: {len(result['moved'])} number(s) moved: "
              + ", ".join(result["moved"]), file=sys.stderr)  # fmt: skip
        return 1
    return 0


def run(args: argparse.Namespace) -> int:
    from cdpr_tmd.workflows.paper import plot_file, reproduce

    declared = studies()
    if args.command in declared:
        return _declared(declared[args.command], args)
    if args.command == "plot":
        if args.out is not None:
            check_out(args.out)
        paths = plot_file(args.file, args.out)
        _emit(args, {"figures": paths}, paths)
        return 0
    if args.command != "reproduce":  # pragma: no cover - argparse guarantees it
        raise ConfigError("command", f"unknown command {args.command}")
    from cdpr_tmd.output.report import COMPILE_NOTED_S
    from cdpr_tmd.reference import (
        PAPER_NO_TMD,
        PAPER_OPT_MASS,
        PAPER_OPT_SETTLING,
        PAPER_OPT_STIFFNESS,
    )
    from cdpr_tmd.workflows.beyond import reproduce_config

    cfg = reproduce_config(args.config, args.overrides, paper_only=args.paper_only)
    if args.check:
        from cdpr_tmd.workflows.selfcheck import require_builtin

        require_builtin(cfg, "CONFIG" if args.config is not None else "--set")
    check_out(args.out)
    cluster = cluster_options(args)
    s = reproduce(cfg, args.out, quiet=args.quiet, paper_only=args.paper_only, svg=args.svg,
                  **cluster)  # fmt: skip
    sw = s["sweep"]
    lines = [
        f"reproduce: done in {s['elapsed_s']:.1f} s"
        + (f" ({s['compile_s']:.1f} s of it compiling numba kernels)"
           if s["compile_s"] >= COMPILE_NOTED_S else "")
        + f" -> {s['report'][0]}, {s['report'][1]}",
        f"no TMD {fmt(sw['no_tmd_settling_time'], ' s')} (paper {PAPER_NO_TMD:g} s); "
        f"optimum m_a {fmt(sw['optimum_mass'], ' kg')}, k_a "
        f"{fmt(sw['optimum_stiffness'], ' N/m')}: {fmt(sw['optimum_settling_time'], ' s')} "
        f"(paper {PAPER_OPT_MASS:g} kg, {PAPER_OPT_STIFFNESS:g} N/m: "
        f"{PAPER_OPT_SETTLING:g} s)",
        *(_done(name, b) for name, b in (s["beyond"] or {}).items()),
    ]  # fmt: skip
    if args.check:
        return _self_check(args, s, lines)
    _emit(args, s, lines)
    return 0
