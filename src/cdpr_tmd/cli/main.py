"""Command line: ``cdpr-tmd COMMAND [CONFIG] [--set KEY=VALUE ...] ...``.

Thin: parse arguments, load the configuration, call the library, write outputs.

Exit status:

- 0: done (``simulate``: the simulation settled or ran to ``solver.t_max``);
- 1: a simulation failed (non-finite state, step size underflow or
  ``solver.max_steps`` reached);
- 2: bad input (configuration, option, output path or results file): any
  :class:`~cdpr_tmd.errors.CdprTmdError` or :class:`OSError` is printed as one line
  on stderr, without a traceback;
- 130: interrupted (Ctrl-C); finished work is kept;
- 2 also when started with standard output closed (``>&-``): the error is said on
  stderr (if open) and nothing is run;
- 141 (128 + SIGPIPE): standard output was closed before the output was written
  (e.g. ``cdpr-tmd simulate --json | head -c 1`` whose reader exits first); nothing is
  printed on stderr.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import sys
from collections.abc import Sequence

from cdpr_tmd import __version__
from cdpr_tmd.errors import CdprTmdError


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", nargs="?", default=None, help="TOML file (default: the paper's case)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a configuration key, e.g. --set tmd.mass=0.06 (repeatable)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def csv_columns(case, traj) -> tuple[list[str], list]:
    """The header and columns of ``simulate --csv``: the time (``t_s``) and every state
    the case's model declares, named ``<state>_<unit>`` (``z1_m``, ``v1_m_per_s``, the
    3-DOF model's ``x1_m``, a third TMD's ``z4_m``, the electromagnetic model's ``i_A``
    and energy accounts ``e_harvested_J``, ...), then, for every excitation but the
    impulse, the applied force ``f_N`` (:func:`cdpr_tmd.model.loads.force`), and with the
    frame moving (``[base]``) its displacement ``zb_m``.  The electromagnetic model's current is
    the coil current (:func:`~cdpr_tmd.model.electromagnetic.coil_current`: the state
    with an inductance, ``K (v1 - v2) / (R_c + R_l)`` without one)."""
    from cdpr_tmd.model.systems import get_system

    system = get_system(case.system_kind)
    header = ["t_s"] + [f"{n}_{u.replace('/', '_per_').replace(' ', '_')}"
                        for n, u in zip(system.states, system.state_units, strict=True)]  # fmt: skip
    cols = [traj.t] + [traj.y[:, j] for j in range(len(system.states))]
    for name, col in (system.sampled(case, traj.y) if system.sampled else {}).items():
        cols[1 + system.states.index(name)] = col
    if case.excitation.kind != "impulse":  # the applied force (an impulse has none)
        from cdpr_tmd.model.loads import force

        header.append("f_N")
        cols.append(force(case.excitation, traj.t))
    if case.base.active:  # the frame's displacement z_b (docs/loads.md)
        from cdpr_tmd.model.loads import force as displacement

        header.append("zb_m")
        cols.append(displacement(case.base, traj.t))
    return header, cols


#: What ``cdpr-tmd --version`` prints.
VERSION_TEXT = f"cdpr-tmd {__version__}"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cdpr-tmd",
        description="Tuned mass dampers for out-of-plane vibration of planar cable robots.",
    )
    parser.add_argument("--version", action="version", version=VERSION_TEXT)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="free response of one case and its settling time")
    _common(p)
    p.add_argument("--no-tmd", action="store_true", help="simulate without the TMD")
    p.add_argument("--plot", metavar="FILE", help="draw z1 (and z2) with the band (PNG/SVG/PDF)")
    p.add_argument("--csv", metavar="FILE",
                   help="write the sampled response t, z1, v1, z2, v2 (and the coil current i "
                   "of an electromagnetic TMD); '-' or /dev/stdout: to stdout, and the "
                   "summary to stderr")  # fmt: skip
    p.add_argument("--samples", type=int, default=4001, help="samples for --plot/--csv")

    from cdpr_tmd.cli import studies as study_cli  # the study commands register themselves

    study_cli.add_commands(sub, _common)
    from cdpr_tmd.cli import look

    look.add_commands(sub, _common)
    return parser


def _simulate(args: argparse.Namespace) -> int:
    from cdpr_tmd.config import load_case
    from cdpr_tmd.fileio import atomic_write_text, check_output_file, names_stdout
    from cdpr_tmd.numerics.engine import simulate

    case = load_case(args.config, args.overrides)
    if args.no_tmd:
        case = case.without_tmd()
    if args.samples < 2 or args.samples > 10_000_000:
        raise CdprTmdError(f"--samples: must be in [2, 10000000], got {args.samples}")
    if args.csv is not None:
        check_output_file(args.csv, "--csv")
    if args.plot is not None:
        from cdpr_tmd.output.plots import check_figure_path

        check_output_file(args.plot, "--plot")
        check_figure_path(args.plot, "--plot")
    # The CSV on stdout (--csv -): the summary goes to stderr, so stdout holds only the CSV.
    out = sys.stderr if names_stdout(args.csv) else sys.stdout
    want_traj = args.plot is not None or args.csv is not None
    result = simulate(case, trajectory=want_traj, n_samples=args.samples)
    traj = result.trajectory
    if traj is not None and args.csv is not None:
        buf = io.StringIO()
        w = csv.writer(buf)
        header, cols = csv_columns(case, traj)
        w.writerow(header)
        for row in zip(*cols, strict=True):
            w.writerow([f"{v:.12g}" for v in row])
        atomic_write_text(args.csv, buf.getvalue(), key="--csv")
    if traj is not None and args.plot is not None:
        from pathlib import Path

        from cdpr_tmd.output.plots import plot_response, save

        fig = plot_response(  # an unsettled (or failed) response says so in the legend
            traj.t,
            traj.z1,
            z2=traj.z2 if case.tmd.enabled else None,
            band=result.band,
            settling_time=result.settling_time if result.settled else None,
            title=(
                "Free response "
                if case.excitation.kind == "impulse" and not case.base.active
                else f"Response to the {case.excitation.kind.replace('_', '-')} load "
                if not case.base.active
                else f"Response to the frame's {case.base.kind} motion "
            )
            + ("with TMD" if case.tmd.enabled else "without TMD"),  # fmt: skip
            note=None if result.settled else result.message,
            name=Path(args.plot).name,
        )
        save(fig, [args.plot], key="--plot")
    summary = result.to_dict()
    summary["parameters"] = case.describe()
    summary.update(
        {k: summary["parameters"][k] for k in ("rest_lengths", "cable_stiffness", "cable_damping")}
    )
    from cdpr_tmd.model.validity import tmd_strokes, validity_warnings

    # Every TMD's stroke (samples after a failed run's last step are NaN: left out).
    stroke = tmd_strokes(case, traj.y) if traj is not None and case.tmds else None
    summary["warnings"] = validity_warnings(case, result.peak, stroke)
    if case.system.accounts is not None:  # e.g. the electromagnetic model's energy, J
        summary.update(case.system.accounts(result))
    metrics = None
    if case.excitation.kind != "impulse" or case.base.active:  # docs/loads.md
        from cdpr_tmd._util import nan_to_none
        from cdpr_tmd.numerics.forced import response_metrics

        metrics = response_metrics(case, result)
        if metrics["load_end"] == float("inf"):
            summary["message"] = "forced until solver.t_max: no settling time"
        summary.update(nan_to_none({k: v for k, v in metrics.items() if k != "notes"}))
        summary["load_end"] = None if metrics["load_end"] == float("inf") else metrics["load_end"]
        summary["metric_notes"] = metrics["notes"]
    if args.json:
        print(json.dumps(summary, allow_nan=False), file=out)
    else:
        ts = f"{result.settling_time:.4f} s" if result.settled else "not settled"
        if metrics is not None and metrics["load_end"] == float("inf"):
            ts = "not defined (the load acts until solver.t_max)"
        print(f"status        : {summary['message']}", file=out)
        print(f"settling time : {ts}", file=out)
        print(
            f"peak |z1|     : {result.peak * 1e3:.4f} mm (band {result.band * 1e3:.4f} mm)",
            file=out,
        )
        print(f"t_end         : {result.t_end:.4f} s, {result.n_steps} steps", file=out)
        tmd = case.tmd
        print(
            "TMD           : "
            + (f"m_a={tmd.mass} kg, k_a={tmd.stiffness} N/m, b_a={tmd.damping} N s/m"
               if tmd.enabled else "none"),
            file=out,
        )  # fmt: skip
        if tmd.electromagnetic:
            print(
                f"coil          : K={tmd.force_constant} N/A, R_c={tmd.coil_resistance} ohm, "
                f"R_l={tmd.load_resistance} ohm, L={tmd.inductance} H, "
                f"friction {tmd.friction} N (K^2/(R_c+R_l) = {tmd.coil_damping:.5g} N s/m)",
                file=out,
            )
        if "harvested_energy" in summary:
            print(
                f"energy        : harvested {summary['harvested_energy']:.6g} J, coil "
                f"{summary['coil_loss']:.6g} J, friction {summary['friction_loss']:.6g} J of "
                f"{result.energy_initial:.6g} J",
                file=out,
            )
        if metrics is not None:
            _print_metrics(metrics, out)
        for w in summary["warnings"]:
            print(f"cdpr-tmd: warning: {w}", file=sys.stderr)
    return 0 if not result.failed else 1


def _print_metrics(m: dict, out) -> None:
    """The forced-response metrics as ``simulate`` prints them (mm, mm/s^2... as SI)."""

    def num(v: float, unit: str) -> str:
        return "n/a" if v != v else f"{v:.6g} {unit}"

    w0, w1 = m["window"]
    print(f"rms z1        : {num(m['rms_z1'], 'm')} over [{w0:g}, {w1:g}] s", file=out)
    print(f"rms accel.    : {num(m['rms_acceleration'], 'm/s^2')}", file=out)
    if m["stroke"]:
        print("stroke        : " + ", ".join(num(v, "m") for v in m["stroke"]), file=out)
    print(f"steady ampl.  : {num(m['steady_amplitude'], 'm')}", file=out)
    print(f"residual set. : {num(m['residual_settling_time'], 's')}", file=out)


EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, what a shell reports for `yes | head -1`


def _run(args: argparse.Namespace) -> int:
    if args.command == "simulate":
        return _simulate(args)
    if args.command in ("explore", "animate"):
        from cdpr_tmd.cli import look

        return look.run_explore(args) if args.command == "explore" else look.run_animate(args)
    from cdpr_tmd.cli import studies as study_cli

    return study_cli.run(args)


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush of a closed
    pipe neither fails nor prints "Exception ignored ... BrokenPipeError"."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # no real file descriptor behind stdout
        pass


#: The youngest generation's threshold of the garbage collector in a command (CPython's
#: default is 700 container allocations between two collections of it).
GC_THRESHOLD_0 = 10_000


def settle_garbage_collector() -> None:
    """Once the command line is parsed (the package and its libraries imported):
    :func:`gc.freeze` the objects alive then, and collect the youngest generation every
    :data:`GC_THRESHOLD_0` allocations instead of 700.

    Decision: the imported modules (numpy, scipy, matplotlib, xarray, numba and ours)
    are a large heap that lives until the command ends; without the freeze, each full
    collection walked all of it again (a one-process warm ``reproduce``, measured with
    the test suite running beside it: 4.7 s in 18 full collections, 5.8 s in all, of a
    132 s run; frozen and with this threshold 0.9 s of a 58 s run; whole warm runs,
    alternated: 0.969x the time).  Almost none of it is garbage (a few dozen unreachable
    objects at that point, kept); a frozen object that becomes part of a garbage cycle
    later is kept too, and cycles of objects made later are collected as before.  A
    forked partner (:mod:`cdpr_tmd.workflows.partner`) inherits the frozen heap and
    shares its pages with the main process.  Results do not depend on when
    the collector runs.  A program that calls the library keeps its own collector
    settings: only the command line does this (:func:`main` called without ``argv``, as
    ``cdpr-tmd`` and ``python -m cdpr_tmd`` call it)."""
    import gc

    gc.freeze()
    _, g1, g2 = gc.get_threshold()
    gc.set_threshold(GC_THRESHOLD_0, g1, g2)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (see the module docstring).

    A reader that closes standard output early (``| head``) is not an error: the
    ``BrokenPipeError`` is swallowed, nothing is printed and the status is 141
    (128 + SIGPIPE), as for a program killed by SIGPIPE.
    """
    if list(sys.argv[1:] if argv is None else argv) == ["--version"]:
        # Answered before the parser is built: building it imports every study's
        # declaration (matplotlib included), about 1.5 s.
        print(VERSION_TEXT)
        return 0
    parser = build_parser()
    args = parser.parse_args(argv)
    if argv is None:  # this process is the command (not a caller passing its arguments)
        settle_garbage_collector()
    if sys.stdout is None:  # started with stdout closed (`cdpr-tmd simulate >&-`)
        if sys.stderr is not None:
            print(
                "cdpr-tmd: error: standard output is closed; run with it open (e.g. "
                ">/dev/null to discard the summary)",
                file=sys.stderr,
            )
        return 2
    try:
        rc = _run(args)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
        return rc
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except CdprTmdError as exc:
        print(f"cdpr-tmd: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an output path that is a folder, a file where a folder is due...
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"cdpr-tmd: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cdpr-tmd: interrupted; finished work is kept, rerun to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
