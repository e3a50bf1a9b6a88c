"""Benchmark: where the time of one ``reproduce`` goes, measured inside the process.

Usage::

    python benchmarks/reproduce_profile.py --out DIR [--paper-only] [--svg] [--json]

Runs :func:`cdpr_tmd.workflows.paper.reproduce` on the built-in case into ``DIR`` (give
a fresh folder: results files already there are reused) and prints

- the start-up: the seconds to import the package and its CLI (``cdpr_tmd.cli.main``);
- the wall and CPU seconds (all threads of this process) of the whole run and of
  each section of the paper's study (the sweep, the workspace maps, the figures study,
  the linear tunings, the amplitude study, the optimiser's section, the few single
  simulations) and each study beyond the paper (a section's figures included);
- numba's compilation: the seconds per compiled function and signature (numba's
  ``numba:compile`` events; a function's own time, its callees' compilations not
  counted; ``inclusive_s`` counts them), and the kernels loaded from the on-disk cache;
- the figures: seconds in ``Figure.savefig`` per format (PNG, SVG, ...), and the number
  of files.

Run it with ``NUMBA_CACHE_DIR`` set to an empty folder for a cold start
(``benchmarks/cold_start.py --breakdown`` does).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path

T_IMPORT0 = time.perf_counter()
import cdpr_tmd.cli.main  # noqa: E402, F401  (the CLI's start-up, as `python -m cdpr_tmd`)

T_IMPORT = time.perf_counter() - T_IMPORT0


class CompileLog:
    """numba's ``numba:compile`` events: per (function, signature) its own seconds
    (callees' compilations subtracted) and its inclusive seconds."""

    def __init__(self):
        from numba.core import event

        self._event = event
        self.stack: list[list] = []
        self.own: dict[str, float] = defaultdict(float)
        self.inclusive: dict[str, float] = defaultdict(float)
        self.signatures: dict[str, int] = defaultdict(int)

    def on_start(self, ev):
        d = ev.data["dispatcher"]
        name = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
        self.stack.append([name, time.perf_counter(), 0.0])

    def on_end(self, ev):
        name, t0, children = self.stack.pop()
        dt = time.perf_counter() - t0
        self.own[name] += dt - children
        self.inclusive[name] += dt
        self.signatures[name] += 1
        if self.stack:
            self.stack[-1][2] += dt

    @contextmanager
    def installed(self):
        ev = self._event
        listener = type("L", (ev.Listener,), {"on_start": lambda s, e: self.on_start(e),
                                              "on_end": lambda s, e: self.on_end(e)})()  # fmt: skip
        with ev.install_listener("numba:compile", listener):
            yield self


@contextmanager
def timed_savefig(per_format: dict, counts: dict):
    from matplotlib.figure import Figure

    orig = Figure.savefig

    def savefig(self, fname, *a, **kw):
        fmt = kw.get("format") or Path(str(fname)).suffix.lstrip(".") or "png"
        t0 = time.perf_counter()
        try:
            return orig(self, fname, *a, **kw)
        finally:
            per_format[fmt] += time.perf_counter() - t0
            counts[fmt] += 1

    Figure.savefig = savefig
    try:
        yield
    finally:
        Figure.savefig = orig


def wrap(module, name: str, sections: dict, label=None):
    """Time every call of ``module.name`` into ``sections`` (by ``label`` or, for
    ``run_study``, by the study's name)."""
    orig = getattr(module, name)

    def timed(*a, **kw):
        key = label or (a[0] if isinstance(a[0], str) else a[0].name)
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return orig(*a, **kw)
        finally:
            wall, cpu = sections.get(key, (0.0, 0.0))
            sections[key] = (wall + time.perf_counter() - t0, cpu + time.process_time() - c0)

    setattr(module, name, timed)


def cache_loads() -> int:
    """Signatures numba loaded from its on-disk cache in this process (kernels)."""
    import gc

    from numba.core.registry import CPUDispatcher

    return sum(sum(d._cache_hits.values()) for d in gc.get_objects()
               if isinstance(d, CPUDispatcher))  # fmt: skip


def profile(out: Path, paper_only: bool, svg: bool = False) -> dict:
    from cdpr_tmd.config import load_config
    from cdpr_tmd.workflows import beyond, paper

    sections: dict[str, tuple[float, float]] = {}
    for name in ("sweep_study", "workspace_study", "figures_study", "tunings_comparison",
                 "preset_residuals", "reproduce_section", "simulate"):  # fmt: skip
        wrap(paper, name, sections, label=name)
    wrap(paper, "run_study", sections)  # the amplitude study
    wrap(beyond, "run_study", sections)  # each study beyond the paper
    per_format: dict[str, float] = defaultdict(float)
    counts: dict[str, int] = defaultdict(int)
    log = CompileLog()
    t0, c0 = time.perf_counter(), time.process_time()
    with log.installed(), timed_savefig(per_format, counts):
        summary = paper.reproduce(
            load_config(None), out, quiet=True, paper_only=paper_only, svg=svg
        )
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {
        "import_s": T_IMPORT,
        "reproduce_s": wall,
        "reproduce_cpu_s": cpu,
        "sections_s": sections,
        "compile_s": sum(log.own.values()),
        "compile_own_s": dict(sorted(log.own.items(), key=lambda kv: -kv[1])),
        "compile_inclusive_s": dict(log.inclusive),
        "compile_signatures": dict(log.signatures),
        "cache_loads": cache_loads(),
        "savefig_s": dict(per_format),
        "savefig_files": dict(counts),
        "summary_compile_s": summary["compile_s"],
        "partner_studies": {
            n: summary["beyond"][n].get("elapsed_s", float("nan"))
            for n in summary.get("partner_studies", [])
        },
    }


def print_report(r: dict, top: int = 25) -> None:
    print(f"import cdpr_tmd.cli.main: {r['import_s']:.2f} s")
    print(f"reproduce: {r['reproduce_s']:.1f} s wall, {r['reproduce_cpu_s']:.1f} s CPU")
    print("sections (s wall, s CPU of this process; figures and compilation included):")
    for k, (wall, cpu) in r["sections_s"].items():
        print(f"  {k:24s} {wall:7.2f} {cpu:7.2f}")
    print(f"numba compilation: {r['compile_s']:.1f} s in {len(r['compile_own_s'])} functions "
          f"(kernels loaded from the cache: {r['cache_loads']})")  # fmt: skip
    for k, v in list(r["compile_own_s"].items())[:top]:
        print(f"  {v:7.2f}  {k}")
    theirs = r.get("partner_studies") or {}
    print("studies run by the partner process (cdpr_tmd.workflows.partner; s wall, "
          "their compilation included; not in the numba figures above):"
          + ("" if theirs else " none"))  # fmt: skip
    for k, v in theirs.items():
        print(f"  {k:24s} {v:7.2f}")
    print("figures saved (Figure.savefig):")
    for fmt, v in r["savefig_s"].items():
        print(f"  {fmt:4s} {r['savefig_files'][fmt]:3d} files {v:7.2f} s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, type=Path, help="output folder (a fresh one)")
    ap.add_argument("--paper-only", action="store_true", help="skip the studies beyond the paper")
    ap.add_argument("--svg", action="store_true", help="also write the figures as SVG")
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    args = ap.parse_args(argv)
    r = profile(args.out, args.paper_only, args.svg)
    if args.json:
        print(json.dumps(r))
    else:
        print_report(r)
    return 0


if __name__ == "__main__":
    sys.exit(main())
