"""The kernel generator: from a model declaration (:class:`~cdpr_tmd.model.systems.spec.System`)
to the source of its compiled Dormand-Prince driver, one module per model.

Everything that depends on the model's equations or on the size of its table (the
cables) is written out here (the stage arithmetic, the error norm, the watched
component's interpolant, the model's calls on the rare paths); the rare paths' model-
independent parts are :mod:`cdpr_tmd.numerics.lanes`, compiled once for every model
(they take the number of states and the rows of the lane array as int64 arguments).
So:

* the **trial step** of all the lanes a thread advances together (simulations in
  flight, 1 to :data:`MAX_LANES`) is one loop over the lanes, with no branch and no
  call, reading and writing only the worker's lane array ``V`` at constant row
  offsets (row ``r`` of lane ``w`` is ``V[r * MAX_LANES + w]``): LLVM's loop vectoriser
  turns it into SIMD code in which several simulations share each instruction
  (numba's SLP vectoriser is off, its loop vectoriser is on; no private flag is used),
  on AVX2 as on AVX-512: it reads no table (a look-up there is a gather, which LLVM
  emits only for CPUs with fast gathers; without one it leaves the whole loop scalar);
* the table sum is unrolled for a fixed number of entries, one kernel variant per size
  the model declares (:attr:`~cdpr_tmd.model.systems.spec.System.table_sizes`; a batch
  runs the smallest that holds its widest row, padded with inert entries), so that the
  lane loop has no inner loop;
* the **acceptance** of those trial steps is vectorised too (``_accept``): a second such
  loop gives each lane's step its kind and a third commits the common ones (a rejection,
  or an acceptance with no rare event: the same operations as the scalar path, on lane
  rows of ``V`` that mirror the per-lane scalars of ``S`` and ``I``, by bit masks); the
  steps with a rare event (a sample time inside the step, an extremum to locate, a new
  peak, a band re-entry, the end of the load or of t_max, a failure, the early stop)
  take the scalar path, one lane at a time, the rare parts (sampling, a new peak, the
  pulse end, the extremum root) out of line;
* vector and scalar code run exactly the same floating-point operations in the same
  order (strict IEEE arithmetic, no fast-math), so results are bit-identical for any
  lane count.

The generated module is kept in the tree (``numerics/generated/<kind>.py``) so that
numba's on-disk cache works and a new process does not recompile; its header holds
the SHA-256 of the model's source, and ``tests/unit/test_codegen.py`` checks that
regenerating gives the same file.  A model with no up-to-date module in the tree
(a new one, before ``python -m cdpr_tmd.numerics`` is run) gets its module
generated into the user cache folder at first use.

Run ``python -m cdpr_tmd.numerics`` to regenerate every built-in kernel.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import importlib.util
import os
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: numba's own atomic writes only
    fcntl = None

from cdpr_tmd.model.systems import System, get_system, systems
from cdpr_tmd.numerics.dopri5 import P as DP_P
from cdpr_tmd.numerics.lanes import FIRST_SCALAR, I_FIELDS, LANE_ROWS, MAX_LANES, S_FIELDS

#: Lane counts the tests check bit for bit (any count 1..MAX_LANES runs).
LANE_WIDTHS = (1, 2, 4, 8, 16)

GENERATED_DIR = Path(__file__).resolve().parent / "generated"


@dataclass(frozen=True)
class TargetCPU:
    """The CPU the kernels are compiled for (what numba targets: the host's, unless
    numba's ``NUMBA_CPU_NAME`` / ``NUMBA_CPU_FEATURES`` say otherwise).

    Attributes
    ----------
    name : str
        LLVM's name of the CPU (e.g. ``"haswell"``, ``"icelake-server"``, ``"znver3"``).
    isa : str
        Its widest vector instruction set: ``"AVX-512"``, ``"AVX2"``, ``"AVX"``,
        ``"SSE2"``, or ``"NEON"`` / ``"none"`` elsewhere.
    doubles : int
        float64 values per vector register in the vectorised lane loops: 4 with AVX,
        AVX2 and AVX-512 (LLVM keeps to 256-bit vectors on the AVX-512 CPUs measured,
        Ice Lake), 2 with SSE2 or NEON, 1 without.
    """

    name: str
    isa: str
    doubles: int


def target_cpu() -> TargetCPU:
    """The CPU the kernels are compiled for (:class:`TargetCPU`), from numba's
    configuration and llvmlite's host CPU name and features."""
    import llvmlite.binding as ll
    from numba.core import config

    name = config.CPU_NAME or ll.get_host_cpu_name()
    feats = config.CPU_FEATURES
    if feats is None:
        feats = ll.get_host_cpu_features().flatten()
    on = {f[1:] for f in feats.split(",") if f.startswith("+")}
    for isa, flag, doubles in (("AVX-512", "avx512f", 4), ("AVX2", "avx2", 4), ("AVX", "avx", 4),
                               ("SSE2", "sse2", 2), ("NEON", "neon", 2)):  # fmt: skip
        if flag in on:
            return TargetCPU(name, isa, doubles)
    return TargetCPU(name, "none", 1)


def default_lanes(target: TargetCPU | None = None) -> int:
    """Simulations a thread advances together by default on ``target`` (the CPU the
    kernels are compiled for): two vectors' worth, so that the trial step's loop runs
    at least two vector iterations (8 with AVX2 and AVX-512: measured as fast as 16
    and faster than 4, ``docs/numerics.md``).  Results are bit-identical for
    every lane count; only the speed depends on it."""
    t = target or target_cpu()
    return max(2, min(MAX_LANES, 2 * t.doubles))


#: The model's compiled functions (:class:`System` fields) a kernel module binds, each as
#: ``_<name>`` through ``kernel_support.kernel_function``; those a model leaves None are
#: not bound.
MODEL_FUNCTIONS = ("rhs", "energy", "band_energy", "entry_force", "entry_energy",
                   "entry_context")  # fmt: skip
#: numba's options of the two vectorised loops over the lanes, ``_trial_step`` and
#: ``_accept``: LLVM inlines them into their callers (``forceinline``).  Decision
#: (``docs/numerics.md``, "Vectorised on every CPU"): numba compiles a called function
#: on its own first, and in the process that compiles the kernels the worker's call went
#: to that stand-alone copy, which LLVM had left scalar for seven of the nine models,
#: while the worker's own copy (what a process loading the kernels from numba's cache
#: runs) was vector code: the compiling process ran 3x slower.  Inlined, the worker
#: runs its own copy in every process.
VECTOR_LOOP_OPTIONS = 'cache=True, error_model="numpy", forceinline=True'
#: The step kinds the vectorised acceptance writes into each lane's row ``RARE``.
STEP_COMMON, STEP_SCALAR, STEP_ENERGY = 0.0, 1.0, 2.0

# Dormand-Prince 5(4): stage c_i, a_ij (nonzero), b_i, error e_i (as in
# cdpr_tmd.numerics.dopri5, referenced by name in the generated code).
_STAGES = (
    ("C2", (("A21", 1),)),
    ("C3", (("A31", 1), ("A32", 2))),
    ("C4", (("A41", 1), ("A42", 2), ("A43", 3))),
    ("C5", (("A51", 1), ("A52", 2), ("A53", 3), ("A54", 4))),
    ("1.0", (("A61", 1), ("A62", 2), ("A63", 3), ("A64", 4), ("A65", 5))),
)
_B = (("B1", 1), ("B3", 3), ("B4", 4), ("B5", 5), ("B6", 6))
_E = (("E1", 1), ("E3", 3), ("E4", 4), ("E5", 5), ("E6", 6), ("E7", 7))
# Interpolant: q_r = sum_s P[s, r] k_s (rows of P; the second stage's row is zero).
_P_STAGES = (1, 3, 4, 5, 6, 7)


#: Modules whose compiled code the generated kernels inline.  numba's cache keys a
#: function on its own file only, so their source is hashed into each generated file:
#: editing one of them changes the generated files (after regeneration, which the
#: tests enforce) and so invalidates the cached kernels.
KERNEL_DEPENDENCIES = (
    "cdpr_tmd.model.systems.arith",
    "cdpr_tmd.numerics.dopri5",
    "cdpr_tmd.numerics.kernel_support",
    "cdpr_tmd.numerics.lanes",
    "cdpr_tmd.numerics.settling",
    "cdpr_tmd.numerics.status",
)


def source_hash(system: System) -> str:
    """SHA-256 of the model's kind, states and parameters, of the source of its
    modules, of the numerics the kernels inline (:data:`KERNEL_DEPENDENCIES`) and of
    this generator (a module declaring several models gives each its own hash)."""
    h = hashlib.sha256()
    h.update(repr((system.kind, system.attr, system.states, system.params,
                   table_variants(system))).encode())  # fmt: skip
    for name in (system.module, *system.sources, *KERNEL_DEPENDENCIES):
        mod = importlib.import_module(name)
        h.update(name.encode())
        h.update(Path(mod.__file__).read_bytes())
    h.update(Path(__file__).read_bytes())
    return h.hexdigest()


def _tup(items) -> str:
    items = list(items)
    return "(" + ", ".join(items) + ("," if len(items) == 1 else "") + ")"


def _rel(system: System, y: str, zb: str, vb: str) -> str:
    """The state tuple ``y`` as the table entries see it under the frame's motion: its
    :attr:`~cdpr_tmd.model.systems.spec.System.base_states` less ``zb`` and ``vb``."""
    iz, iv = (system.states.index(n) for n in system.base_states)
    shift = {iz: f" - {zb}", iv: f" - {vb}"}
    return _tup(f"{y}[{j}]{shift.get(j, '')}" for j in range(system.n_states))


def _i64(*values: int) -> str:
    """Integer arguments of a :mod:`cdpr_tmd.numerics.lanes` function, typed int64 (a bare
    constant is a literal type: numba would compile one specialisation per value)."""
    return ", ".join(f"np.int64({v})" for v in values)


class _Writer:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def __call__(self, text: str = "", indent: int = 0) -> None:
        for line in text.split("\n") if text else [""]:
            self.lines.append(("    " * indent + line) if line else "")

    def text(self) -> str:
        return "\n".join(self.lines).rstrip() + "\n"


def _lin(terms) -> str:
    """``c1 * x1 + c2 * x2 + ...`` for ``terms = ((c1, x1), (c2, x2), ...)`` (expressions),
    as a chain of fused multiply-adds: ``fma(c2, x2, c1 * x1)``, ... (one rounding per
    term, and the latest stage's term is the last one added)."""
    (c0, x0), *rest = terms
    acc = f"{c0} * {x0}"
    for c, x in rest:
        acc = f"fma({c}, {x}, {acc})"
    return acc


def _dense_row(j: int, ks: dict[int, str]) -> str:
    """Interpolant coefficients of component j from stage expressions ks[s](j)."""
    rows = []
    for r in range(4):
        terms = [
            (repr(float(DP_P[s - 1, r])), ks[s](j)) for s in _P_STAGES if not (r == 0 and s != 1)
        ]
        rows.append(_lin(terms))
    return _tup(rows)


class _Layout:
    """Rows of the per-worker lane array ``V`` (row ``r`` of lane ``w`` is
    ``V[r * MAX_LANES + w]``): what the vectorised stage loop reads and writes."""

    def __init__(self, system: System, n_entries: int, base: bool = False) -> None:
        ns, npar, nf = system.n_states, system.n_params, len(system.table_fields)
        self.ns, self.npar, self.nf, self.nc = ns, npar, nf, n_entries
        r = 0
        self.T, self.H, self.RTOL, self.ATOL = 0, 1, 2, 3
        r = 4
        self.Y = r
        r += ns
        self.F = r
        r += ns
        self.P = r
        r += npar
        self.TAB = r  # field q of entry c at TAB + q * nc + c
        r += nf * n_entries
        self.FE = r  # applied force at the 6 stage times of the trial step
        r += 6
        self.YN = r
        r += ns
        self.K = r  # stage s (2..7), component j at K + (s - 2) * ns + j
        r += 6 * ns
        self.EN = r
        r += 1
        self.Q = r  # the watched component's interpolant coefficients (4)
        r += 4
        self.EXT = r  # 1.0 if the watched component may have an interior extremum
        r += 1
        self.BOUND = r  # an upper bound of |watched| over the step
        r += 1
        self.FAC = r  # step-size factor if the step is accepted
        r += 1
        if base:  # the frame's displacement and velocity at the 6 stage times
            self.ZB = r
            r += 6
            self.VB = r
            r += 6
        self.D = r  # scratch: a dense state (the rare paths, numerics.lanes)
        r += ns
        # The acceptance's lane rows (numerics.lanes.LANE_ROWS, :func:`_write_accept`):
        # copies of the per-lane scalars of S and I its vectorised loops read, and what
        # they hand on (the step's kind, the proposed t, h and outside flag).
        self.LF = {}
        for name in LANE_ROWS:
            self.LF[name] = r
            r += 1
        self.RARE, self.TP, self.HP, self.OUTP = r, r + 1, r + 2, r + 3
        r += 4
        self.RFAC = r  # step-size factor if the step is rejected (the trial step's)
        r += 1
        self.MGO, self.MACC = r, r + 1  # masks (lane_mask): commit the step; it is accepted
        r += 2
        self.rows = r

    def at(self, row: int, lane: str = "w") -> str:
        return f"V[{row * MAX_LANES} + {lane}]"

    def y(self, lane: str = "w") -> str:
        return _tup(self.at(self.Y + j, lane) for j in range(self.ns))

    def p(self, lane: str = "w") -> str:
        return _tup(self.at(self.P + q, lane) for q in range(self.npar))

    def k(self, s: int, j: int, lane: str = "w") -> str:
        if s == 1:
            return self.at(self.F + j, lane)
        return self.at(self.K + (s - 2) * self.ns + j, lane)

    def entry(self, c: int, lane: str = "w") -> str:
        return _tup(self.at(self.TAB + q * self.nc + c, lane) for q in range(self.nf))


def _sums(system: System, lay: _Layout, y: str, p: str, entries: list[str], w: _Writer,
          ind: int, name: str) -> str:  # fmt: skip
    """Write the table sums of the entry forces at state ``y``; returns the tuple, and
    with the model's :attr:`~cdpr_tmd.model.systems.spec.System.entry_context` the
    context after it (the right-hand side's last arguments)."""
    n = system.n_sums
    ctx = ""
    if system.entry_context is not None:
        w(f"{name}_x = _entry_context({y}, {p})", ind)
        ctx = f", {name}_x"
    if system.entry_force is None or lay.nc == 0:
        return _tup("0.0" for _ in range(n)) + ctx
    for c, e in enumerate(entries):
        w(f"{name}_{c} = _entry_force({y}, {p}, {e}{ctx})", ind)
    return _tup(" + ".join(f"{name}_{c}[{m}]" for c in range(lay.nc)) for m in range(n)) + ctx


def _energy_sum(system: System, lay: _Layout, y: str, p: str, entries: list[str]) -> str:
    if system.entry_energy is None or lay.nc == 0:
        return "0.0"
    return " + ".join(f"_entry_energy({y}, {p}, {e})" for e in entries)


def _write_lane_inputs(system: System, lay: _Layout, w: _Writer) -> None:
    """Lines copying simulation ``i``'s parameters and table row into lane ``w`` of
    ``V`` (the row padded with inert entries up to the variant's size)."""
    w(f"    for q in range({system.n_params}):")  # one statement to compile, not one each
    w(f"        V[({lay.P} + q) * {MAX_LANES} + w] = P[i, q]")
    if lay.nc and lay.nf:
        w(f"    n_tab = TAB.shape[1] // {lay.nf}")
        w(f"    for c in range({lay.nc}):")
        for q in range(lay.nf):
            pad = float(system.table_pad[q])
            w(
                f"        V[({lay.TAB + q * lay.nc} + c) * {MAX_LANES} + w] = "
                f"TAB[i, {q} * n_tab + c] if c < n_tab else {pad!r}"
            )


def _write_take(lay: _Layout, w: _Writer, sfx: str, ind: int) -> None:
    """Lines of the worker where lane ``w`` takes the next simulation from the shared
    counter (or goes idle); written in place, not a function of its own: each function
    is a compilation whose LLVM step re-optimises every function it calls."""
    w("r = fetch_add(CNT, 0, 1)", ind)
    w("live = r < Y0.shape[0]", ind)
    w(f"_load{sfx}(w, r if live else 0, live, V, S, I, {_BATCH})", ind)
    _write_lanes_in(lay, w, ind, 0)  # a new simulation: every row


def _write_lanes_in(lay: _Layout, w: _Writer, ind: int, first: int) -> None:
    """The line copying lane ``w``'s S and I cells into its lane rows, from number
    ``first`` of ``numerics.lanes.LANE_ROWS`` on (``numerics.lanes.lane_rows_in``)."""
    w(f"lane_rows_in(w, V, S, I, TEV, np.int64({lay.LF[LANE_ROWS[0]]}), np.int64({first}))", ind)


def _write_lanes_out(lay: _Layout, w: _Writer, ind: int) -> None:
    """The line copying the lane rows the vectorised acceptance changes into lane
    ``w``'s I cells (before its scalar path, which reads and writes those:
    ``numerics.lanes.lane_rows_out``)."""
    w(f"lane_rows_out(w, V, I, np.int64({lay.LF[LANE_ROWS[0]]}))", ind)


def _write_accept(
    system: System, lay: _Layout, w: _Writer, sfx: str, scalar: bool = False
) -> None:
    """The vectorised acceptance, ``_accept``: a loop over the lanes with no branch and
    no call, on ``V`` only (as the trial step), that gives each lane's step its kind
    and computes what a common step commits; for a passive model the early stop's
    energy test, in scalar code, on the lanes that need it; then a second such loop
    that commits the common steps.

    A step is common when nothing rare happens in it: a rejection, or an acceptance
    with no sample time in it, no interior extremum to locate, no new peak, no band
    re-entry, no end of the stretch (``hit``: the load's end or t_max), no failure
    and no early stop (``STEP_ENERGY``: the energy test is pending; a step whose
    energy is below the band energy becomes ``STEP_SCALAR``).  A common step's
    arithmetic is the scalar path's (the worker's loop in ``run_c<n>``): the same
    operations on the same values, so the results are bit-identical; a
    ``STEP_SCALAR`` step is left as it was, for the scalar path.  With ``scalar`` every
    live lane's step is ``STEP_SCALAR`` (a kernel for tests: the scalar path alone)."""
    wj = system.watched
    L = {name: lay.at(row) for name, row in lay.LF.items()}
    w("")
    w("")
    w(f"@njit({VECTOR_LOOP_OPTIONS})")
    w(f"def _accept{sfx}(V, S, nw, STOP):")
    w('    """Lanes 0..nw-1: the kind of their trial step (row RARE: STEP_COMMON,')
    w("    STEP_SCALAR, STEP_ENERGY, then STEP_COMMON or STEP_SCALAR), the common steps")
    w('    committed."""')
    w("    for w in range(nw):")
    # Every load first, unconditional: a load under a condition would be a masked one.
    for name, row in (("en", lay.EN), ("t", lay.T), ("h", lay.H), ("y_w", lay.Y + wj),
                      ("yn_w", lay.YN + wj), ("ext", lay.EXT), ("bound", lay.BOUND),
                      ("factor", lay.FAC), ("fac_rej", lay.RFAC)):  # fmt: skip
        w(f"        {name} = {lay.at(row)}")
    for name in ("LIVE", "ON", "HIT", "NST", "NREJ", "MAXS", "REJLAST", "OUTSIDE", "FEND",
                 "TMAX", "HMAX", "BAND", "PEAK", "TNEXT"):  # fmt: skip
        w(f"        {name.lower()} = {L[name]}")
    # Conditions combined with & and | (no short circuit: no branch to predicate).
    w("        acc = en <= 1.0")
    w("        t_new = t + h")
    w("        a0 = abs(y_w)")
    w("        a1 = abs(yn_w)")
    w("        mx = max(a0, a1)")
    w("        locate = (ext != 0.0) & (((a0 <= band) & (a1 <= band)) | (bound > peak))")
    w("        out_new = 1.0 if mx > band else outside")
    w("        rare = ((tnext <= t_new) | locate | (mx > peak) | ((mx > band) & (a1 <= band))")
    w("                | (t_new >= tmax))")
    w("        factor = min(1.0, factor) if rejlast != 0.0 else factor")
    w("        h_p, hit_p, status = prepare(")
    w("            t_new if acc else t, h * factor if acc else h * fac_rej,")
    w("            nst + 1.0 if acc else nst, nrej if acc else nrej + 1.0, maxs, on != 0.0, fend,")
    w("            tmax, hmax)")
    w("        rare = (hit != 0.0) | hit_p | (status != Status.RUNNING.value) | (acc & rare)")
    if system.passive:
        w("        energy = acc & STOP & (on == 0.0) & (out_new == 0.0)")
        w("        kind = STEP_SCALAR if rare else (STEP_ENERGY if energy else STEP_COMMON)")
    else:
        w("        kind = STEP_SCALAR if rare else STEP_COMMON")
    if scalar:
        w("        kind = STEP_SCALAR")
    w("        kind = kind if live != 0.0 else STEP_COMMON")
    w(f"        {lay.at(lay.RARE)} = kind")
    w(f"        {lay.at(lay.TP)} = t_new")
    w(f"        {lay.at(lay.HP)} = h_p")
    w(f"        {lay.at(lay.OUTP)} = out_new")
    w("        go = (live != 0.0) & (kind == STEP_COMMON)")
    w(f"        {lay.at(lay.MGO)} = lane_mask(go)")
    w(f"        {lay.at(lay.MACC)} = lane_mask(go & acc)")
    if system.passive:
        # The early stop's energy test, in scalar code on the lanes that need it (an
        # energy step is an accepted one).
        yn = _tup(lay.at(lay.YN + j) for j in range(system.n_states))
        w("    for w in range(nw):")
        w(f"        if {lay.at(lay.RARE)} == STEP_ENERGY:")
        w(f"            if _lane_energy{sfx}(V, w, {yn}) < S[w, S_UBAND]:")
        w(f"                {lay.at(lay.RARE)} = STEP_SCALAR")
        w("            else:")
        w(f"                {lay.at(lay.RARE)} = STEP_COMMON")
        w(f"                {lay.at(lay.MGO)} = lane_mask(True)")
        w(f"                {lay.at(lay.MACC)} = lane_mask(True)")
    # The common steps committed: rejected, the new h; accepted, also the new t, state,
    # derivative and outside flag; the counters advanced (a count plus 0.0 is itself).
    w("    for w in range(nw):")
    w(f"        go = {lay.at(lay.MGO)}")
    w(f"        acc = {lay.at(lay.MACC)}")
    ns = system.n_states
    moves = [(lay.T, lay.TP, "acc"), (lay.H, lay.HP, "go"), (lay.LF["OUTSIDE"], lay.OUTP, "acc")]
    moves += [(lay.Y + j, lay.YN + j, "acc") for j in range(ns)]
    moves += [(lay.F + j, lay.K + 5 * ns + j, "acc") for j in range(ns)]
    for k, (dst, src, _) in enumerate(moves):
        w(f"        a{k} = {lay.at(dst)}")
        w(f"        b{k} = {lay.at(src)}")
    for name in ("NST", "NREJ", "NFEV", "REJLAST"):
        w(f"        {name.lower()} = {L[name]}")
    for k, (dst, _, mask) in enumerate(moves):
        w(f"        {lay.at(dst)} = masked({mask}, b{k}, a{k})")
    w(f"        {L['NST']} = nst + masked(acc, 1.0, 0.0)")
    w(f"        {L['NREJ']} = nrej + masked(go, masked(acc, 0.0, 1.0), 0.0)")
    w(f"        {L['NFEV']} = nfev + masked(go, 6.0, 0.0)")
    w(f"        {L['REJLAST']} = masked(go, masked(acc, 0.0, 1.0), rejlast)")
    w("")


def _variant(
    system: System, w: _Writer, nc: int, base: bool = False, scalar: bool = False
) -> None:
    """Every function of the kernel for tables of ``nc`` entries (suffix ``_c{nc}``;
    with ``base``, ``_c{nc}b``: the frame moves, ``[base]``, so the table entries see
    the state relative to it and the stretch the loads act over ends at the later of
    the force's and the frame's ends)."""
    ns, wj = system.n_states, system.watched
    lay = _Layout(system, nc, base)
    zrows = (lay.ZB, lay.VB) if base else (0, 0)  # the frame's motion rows (base only)
    sfx = f"_c{nc}" + ("b" if base else "")
    bargs = ", zb, vb" if base else ""
    ents = [lay.entry(c) for c in range(nc)]
    y_w, p_w = lay.y(), lay.p()
    w("")
    w(f"# ---- tables of {nc} entr{'y' if nc == 1 else 'ies'} " + "-" * 60)
    w(f"V_ROWS{sfx} = {lay.rows}")
    w("")
    w("")
    # Lane right-hand side and energies (scalar; load, pulse end, initial step).
    w('@njit(cache=True, error_model="numpy")')
    w(f"def _lane_rhs{sfx}(V, w, t, y, fe{bargs}):")
    w('    """The right-hand side for lane ``w``\'s parameters and table at state ``y``."""')
    w(f"    p = {p_w}")
    if base:
        w(f"    yr = {_rel(system, 'y', 'zb', 'vb')}")
    s = _sums(system, lay, "yr" if base else "y", "p", ents, w, 1, "e")
    w(f"    return _rhs(t, y, p, fe, {s})")
    w("")
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w(f"def _lane_energy{sfx}(V, w, y):")
    w(f"    p = {p_w}")
    w(f"    return _energy(y, p, {_energy_sum(system, lay, 'y', 'p', ents)})")
    w("")
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w(f"def _lane_band_energy{sfx}(V, w, b):")
    yb = _tup("b" if j == wj else "0.0" for j in range(ns))
    w(f"    p = {p_w}")
    w(f"    yb = {yb}")
    w(f"    return _band_energy(b, p, {_energy_sum(system, lay, 'yb', 'p', ents)})")
    w("")
    # Load (with the starting step): the model-independent parts in numerics.lanes.
    base_i = 1 if base else 0
    ly = _i64(ns, lay.Y)
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w(f"def _load{sfx}(w, i, sample, V, S, I, {_BATCH}):")
    w('    """Lane ``w`` takes simulation ``i`` at t = 0 (its first trial step prepared)."""')
    _write_lane_inputs(system, lay, w)
    w(
        "    fe, zb, vb = load_begin(w, i, V, S, I, Y0, FK, FA, FD, FP, FI, FT, FV, FN, HMAX, "
        f"TMAX, MAXS, BMODE, BAND, ZC, ZF, {_i64(base_i)}, {ly})"
    )
    w(f"    y = {y_w}")
    w("    t = 0.0")
    w(f"    f = _lane_rhs{sfx}(V, w, t, y, fe{bargs})")
    for j in range(ns):
        w(f"    {lay.at(lay.F + j)} = f[{j}]")
    w("    rtol = RTOL[i]")
    w("    atol = ATOL[i]")
    w(
        "    h0, d1, fe1, zb1, vb1 = initial_h0(w, V, S, I, FT, FV, rtol, atol, "
        f"{_i64(ns, lay.Y, lay.F)})"
    )
    y1 = _tup(f"y[{j}] + h0 * f[{j}]" for j in range(ns))
    w(f"    f1 = _lane_rhs{sfx}(V, w, t + h0, {y1}, fe1{', zb1, vb1' if base else ''})")
    for j in range(ns):
        w(f"    {lay.at(lay.YN + j)} = f1[{j}]  # (scratch until the first trial step)")
    w(f"    h = initial_h(w, V, S, I, h0, d1, rtol, atol, {_i64(ns, lay.Y, lay.F, lay.YN)})")
    w(
        "    band, peak = load_end(w, sample, V, S, I, TEV, YEV, h, rtol, atol, "
        f"{_i64(base_i, ns, wj, lay.Y, lay.FE, *zrows)})"
    )
    w(f"    S[w, S_UBAND] = _lane_band_energy{sfx}(V, w, band)")
    w("    if I[w, I_BMODE] == BAND_ABSOLUTE and peak < band:")
    w("        # an absolute band above the initial peak: the early stop also waits until")
    w("        # the energy is below the peak's band energy (S_UPEAK; else inf)")
    w(f"        S[w, S_UPEAK] = _lane_band_energy{sfx}(V, w, peak)")
    w(f"    S[w, S_E0] = _lane_energy{sfx}(V, w, y)")
    w("")
    # The vectorised trial step.
    w("")
    w(f"@njit({VECTOR_LOOP_OPTIONS})")
    w(f"def _trial_step{sfx}(V, nw):")
    w('    """The Dormand-Prince trial step of lanes 0..nw-1: stages, new state, squared')
    w("    error norm.  One loop over the lanes with no branch and no call, reading and")
    w("    writing only ``V`` at constant row offsets, so LLVM vectorises it: several lanes")
    w('    share each SIMD instruction."""')
    w("    for w in range(nw):")
    w(f"        t = {lay.at(lay.T)}")
    w(f"        h = {lay.at(lay.H)}")
    w(f"        rtol = {lay.at(lay.RTOL)}")
    w(f"        atol = {lay.at(lay.ATOL)}")
    w(f"        y = {y_w}")
    w(f"        f = {_tup(lay.at(lay.F + j) for j in range(ns))}")
    w(f"        p = {p_w}")
    for c in range(nc):
        w(f"        tab_{c} = {lay.entry(c)}")
    tabs = [f"tab_{c}" for c in range(nc)]
    ks = {1: lambda j: f"f[{j}]"}
    for s_, (cc, terms) in enumerate(_STAGES, start=2):
        comps = []
        for j in range(ns):
            comps.append(f"fma(h, {_lin((a, ks[src](j)) for a, src in terms)}, y[{j}])")
        ts = f"t + {cc} * h" if cc != "1.0" else "t + h"
        w(f"        u = {_tup(comps)}", 0)
        if base:
            zb_s, vb_s = lay.at(lay.ZB + s_ - 2), lay.at(lay.VB + s_ - 2)
            w(f"        ur = {_rel(system, 'u', zb_s, vb_s)}")
        sm = _sums(system, lay, "ur" if base else "u", "p", tabs, w, 2, f"g{s_}")
        w(f"        k{s_} = _rhs({ts}, u, p, {lay.at(lay.FE + s_ - 2)}, {sm})")
        ks[s_] = lambda j, s_=s_: f"k{s_}[{j}]"
    comps = []
    for j in range(ns):
        comps.append(f"fma(h, {_lin((b, ks[src](j)) for b, src in _B)}, y[{j}])")
    w(f"        yn = {_tup(comps)}")
    if base:
        zb_s, vb_s = lay.at(lay.ZB + 5), lay.at(lay.VB + 5)
        w(f"        ynr = {_rel(system, 'yn', zb_s, vb_s)}")
    sm = _sums(system, lay, "ynr" if base else "yn", "p", tabs, w, 2, "g7")
    w(f"        k7 = _rhs(t + h, yn, p, {lay.at(lay.FE + 5)}, {sm})")
    ks[7] = lambda j: f"k7[{j}]"
    err = []
    for j in range(ns):
        acc = _lin((e, ks[src](j)) for e, src in _E)
        err.append(f"(((h * {acc}) / fma(rtol, max(abs(y[{j}]), abs(yn[{j}])), atol)) ** 2)")
    # The squared RMS norm: accepting en2 <= 1 and scaling by en2^(-1/10) needs no root.
    w(f"        {lay.at(lay.EN)} = ({' + '.join(err)}) / {float(ns)!r}")
    for j in range(ns):
        w(f"        {lay.at(lay.YN + j)} = yn[{j}]")
    for s_ in range(2, 8):
        for j in range(ns):
            w(f"        {lay.k(s_, j)} = k{s_}[{j}]")
    # What the acceptance of every step needs, computed here where it is vectorised.
    w(f"        q = {_dense_row(wj, ks)}")
    for r_ in range(4):
        w(f"        {lay.at(lay.Q + r_)} = q[{r_}]")
    w(f"        {lay.at(lay.EXT)} = 1.0 if interior_extremum(q) else 0.0")
    w(f"        {lay.at(lay.BOUND)} = max_abs_bound(y[{wj}], q, h)")
    w(f"        fac_acc, fac_rej = step_factors({lay.at(lay.EN)})")
    w(f"        {lay.at(lay.FAC)} = fac_acc")
    w(f"        {lay.at(lay.RFAC)} = fac_rej")
    w("")
    # The rare parts of a step's acceptance, out of line (each is called on a small
    # fraction of the steps; the common path stays in the worker's loop).
    yn_w = _tup(lay.at(lay.YN + j) for j in range(ns))
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w(f"def _new_peak{sfx}(w, V, S, I, mx, t_peak):")
    w('    """Lane ``w``\'s running peak grew to ``mx`` (m) at ``t_peak`` (s): a relative')
    w('    band grows with it, and so does the energy that certifies it."""')
    w("    S[w, S_PEAK] = mx")
    w("    S[w, S_TPEAK] = t_peak")
    w("    if I[w, I_BMODE] != BAND_ABSOLUTE:")
    w("        band = S[w, S_BVAL] * mx")
    w("        S[w, S_BAND] = band")
    w(f"        S[w, S_UBAND] = _lane_band_energy{sfx}(V, w, band)")
    w("    elif mx < S[w, S_BVAL]:  # an absolute band above the peak: see S_UPEAK")
    w(f"        S[w, S_UPEAK] = _lane_band_energy{sfx}(V, w, mx)")
    w("    else:")
    w("        S[w, S_UPEAK] = np.inf")
    w("")
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w(f"def _pulse_end{sfx}(w, V, S, I, t{', FT, FV' if base else ''}):")
    w('    """Lane ``w``\'s applied force has ended at ``t``: f(t, y) without it, and the')
    w('    energy from which the early stop\'s bound starts."""')
    if base:
        w(f"    y = {y_w}")
        w("    if t < S[w, S_FLAST]:")
        w("        # The force or the frame's motion has ended, the other acts on: the")
        w("        # derivative at t with what still acts; the stretch now ends at the last.")
        w("        S[w, S_FEND] = S[w, S_FLAST]")
        w(
            "        fe = applied_force(t, I[w, I_FK], S[w, S_FA], S[w, S_FD], t < S[w, S_FF], "
            "S[w, S_FP0], S[w, S_FP1], S[w, S_FP2], FT, FV, I[w, I_FROW], I[w, I_FN], "
            "I[w, I_FCUR])[0]"
        )
        w(
            "        zb, vb, _ = base_motion(t, I[w, I_ZK], S[w, S_ZA], t < S[w, S_FB], "
            "S[w, S_ZP0], S[w, S_ZP1], FT, FV, I[w, I_ZROW], I[w, I_ZN], I[w, I_ZCUR])"
        )
        w(f"        f = _lane_rhs{sfx}(V, w, t, y, fe, zb, vb)")
        for j in range(ns):
            w(f"        {lay.at(lay.F + j)} = f[{j}]")
        w("        I[w, I_NFEV] += 1")
        w("        return")
    w("    I[w, I_ON] = 0")
    for s_ in range(6):
        w(f"    {lay.at(lay.FE + s_)} = 0.0")
        if base:
            w(f"    {lay.at(lay.ZB + s_)} = 0.0")
            w(f"    {lay.at(lay.VB + s_)} = 0.0")
    if not base:
        w(f"    y = {y_w}")
    w(f"    f = _lane_rhs{sfx}(V, w, t, y, 0.0{', 0.0, 0.0' if base else ''})")
    for j in range(ns):
        w(f"    {lay.at(lay.F + j)} = f[{j}]")
    w("    I[w, I_NFEV] += 1")
    w(f"    S[w, S_E0] = _lane_energy{sfx}(V, w, y)")
    w("")
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w(f"def _certify{sfx}(w, V, S, t, h):")
    w('    """Lane ``w``\'s energy fell below the band energy during its step [t, t + h]:')
    w("    the time where it crosses it, on the dense output (bisection), is the certified")
    w('    settling time (from then on |watched| cannot leave the band)."""')
    w("    u = S[w, S_UBAND]")
    w("    lo = 0.0")
    w("    hi = 1.0")
    w(f"    if _lane_energy{sfx}(V, w, {y_w}) < u:")
    w("        hi = 0.0")
    w("    for _ in range(60):")
    w("        if hi - lo < 1e-15:")
    w("            break")
    w("        x = 0.5 * (lo + hi)")
    w(f"        dense_state(V, w, h, x, {_i64(ns, lay.Y, lay.F, lay.K, lay.D)})")
    yd = _tup(lay.at(lay.D + j) for j in range(ns))
    w(f"        if _lane_energy{sfx}(V, w, {yd}) < u:")
    w("            hi = x")
    w("        else:")
    w("            lo = x")
    w("    S[w, S_TCERT] = t + hi * h")
    w("")
    _write_accept(system, lay, w, sfx, scalar)
    # Worker: trial step of every lane, then each lane's acceptance.
    w("")
    w('@njit(cache=True, nogil=True, error_model="numpy")')
    w(f"def run{sfx}(NW, CNT, STOP, {_BATCH}, OUT, YEND):")
    w('    """Run a packed batch\'s simulations on this thread: ``NW`` in flight (1..16), the')
    w("    next one taken from the shared counter ``CNT`` (int64, shape (1,), from 0) when")
    w("    one ends, until none is left; without the GIL, so several threads may run it at")
    w('    once on the same batch and counter (one worker each)."""')
    # Views without a memory owner (kernel_support.raw): no reference counting each
    # time a called function binds them.
    w(f"    V_own = np.zeros(V_ROWS{sfx} * {MAX_LANES})")
    w(f"    S_own = np.zeros(({MAX_LANES}, N_SF))")
    w(f"    I_own = np.zeros(({MAX_LANES}, N_SI), dtype=np.int64)")
    w("    V = raw(V_own)")
    w("    S = raw(S_own)")
    w("    I = raw(I_own)")
    w("    TEV = raw(TEV)")
    w("    YEV = raw(YEV)")
    w("    n_ev = TEV.shape[0]")
    w("    for w in range(NW):")
    _write_take(lay, w, sfx, 2)
    w("    while True:")
    w("        n_live = 0")
    w("        for w in range(NW):")
    w("            while I[w, I_LIVE] != 0 and I[w, I_STATUS] >= 0:")
    w(
        f"                finish_lane(w, V, S, I, OUT, YEND, _lane_energy{sfx}(V, w, {y_w}), "
        f"{_i64(ns, lay.Y, lay.T)})"
    )
    _write_take(lay, w, sfx, 4)
    w("            n_live += I[w, I_LIVE]")
    w("            if I[w, I_ON] != 0:")
    w(
        f"                stage_forces(w, V, S, I, FT, FV, {_i64(1 if base else 0, lay.FE, *zrows)})"
    )
    w("        if n_live == 0:")
    w("            break")
    w(f"        _trial_step{sfx}(V, NW)")
    w(f"        _accept{sfx}(V, S, NW, STOP)")
    # The steps with a rare event, one lane at a time in scalar code: what every
    # step did before the acceptance was vectorised (a dead lane is STEP_COMMON).
    w("        for w in range(NW):")
    w(f"            if {lay.at(lay.RARE)} != STEP_SCALAR:")
    w("                continue")
    ind = 3
    _write_lanes_out(lay, w, ind)
    T, H = lay.at(lay.T), lay.at(lay.H)
    w(f"en = {lay.at(lay.EN)}", ind)
    w(f"h = {H}", ind)
    w(f"t = {T}", ind)
    w("on = I[w, I_ON] != 0", ind)
    w("I[w, I_NFEV] += 6", ind)
    w("if not (en <= 1.0):", ind)
    w(
        f"    h *= {lay.at(lay.RFAC)}  # reject_factor(en): MIN_FACTOR after a blow-up (or NaN)",
        ind,
    )
    w("    I[w, I_NREJ] += 1", ind)
    w("    I[w, I_REJLAST] = 1", ind)
    w(
        "    h, hit, status = prepare(t, h, I[w, I_NST], I[w, I_NREJ], I[w, I_MAXS], on, "
        "S[w, S_FEND], S[w, S_TMAX], S[w, S_HMAX])",
        ind,
    )
    w(f"    {H} = h", ind)
    w("    I[w, I_HIT] = 1 if hit else 0", ind)
    w("    I[w, I_STATUS] = status", ind)
    w("else:", ind)
    ind += 1
    w("I[w, I_NST] += 1", ind)
    w("hit = I[w, I_HIT] != 0", ind)
    w("fend = S[w, S_FEND]", ind)
    w("tmax = S[w, S_TMAX]", ind)
    w("t_new = (min(fend, tmax) if on else tmax) if hit else t + h", ind)
    w("if n_ev != 0 and I[w, I_IEV] < n_ev and TEV[I[w, I_IEV]] <= t_new:", ind)
    w(f"    sample_lane(w, V, I, t, h, t_new, TEV, YEV, {_i64(ns, lay.Y, lay.F, lay.K)})", ind)
    # Settling tracking on the dense output (docs/settling.md).  The largest
    # |watched| over the step needs a root search only if the step has an interior
    # extremum that could matter: raise the peak, or leave the band while both ends
    # are inside it.  Otherwise the ends decide the same branches below.
    w(f"y_w = {lay.at(lay.Y + wj)}", ind)
    w(f"yn_w = {lay.at(lay.YN + wj)}", ind)
    w(f"q = {_tup(lay.at(lay.Q + r_) for r_ in range(4))}", ind)
    w("a0 = abs(y_w)", ind)
    w("a1 = abs(yn_w)", ind)
    w("band = S[w, S_BAND]", ind)
    w("peak = S[w, S_PEAK]", ind)
    w("mx = max(a0, a1)", ind)
    w("xm = 1.0 if a1 > a0 else 0.0", ind)
    w(f"if {lay.at(lay.EXT)} != 0.0 and (", ind)
    w(f"    (a0 <= band and a1 <= band) or {lay.at(lay.BOUND)} > peak", ind)
    w("):", ind)
    w("    mx, xm = _extremum(y_w, yn_w, q, h)", ind)
    w("if mx > peak:", ind)
    w(f"    _new_peak{sfx}(w, V, S, I, mx, t + xm * h)", ind)
    w("    band = S[w, S_BAND]", ind)
    w("if mx > band:", ind)
    w("    if a1 <= band:", ind)
    w("        # A re-entry: only the last one is the settling time, so its root is found", ind)
    w("        # when the simulation ends (_finish), from this step's data.", ind)
    for name, val in (("RT", "t"), ("RH", "h"), ("RY", "y_w"), ("RYN", "yn_w"), ("RQ0", "q[0]"),
                      ("RQ1", "q[1]"), ("RQ2", "q[2]"), ("RQ3", "q[3]"), ("RBAND", "band")):  # fmt: skip
        w(f"        S[w, S_{name}] = {val}", ind)
    w("        I[w, I_OUTSIDE] = 0", ind)
    w("    else:", ind)
    w("        I[w, I_OUTSIDE] = 1", ind)
    w("t_old = t", ind)
    w("t = t_new", ind)
    w(f"{T} = t", ind)
    w("pulse_ended = hit and on and t >= fend", ind)
    w("if pulse_ended:", ind)
    w("    on = t < S[w, S_FLAST]" if base else "    on = False", ind)
    w(f"factor = {lay.at(lay.FAC)}", ind)
    w("if I[w, I_REJLAST] != 0:", ind)
    w("    factor = min(1.0, factor)", ind)
    w("I[w, I_REJLAST] = 0", ind)
    w("h_step = h", ind)
    w("h *= factor", ind)
    w("status = -1", ind)
    if system.passive:
        # Below the band energy the response never leaves the band: certified (at the
        # first step end below it; without the early stop: unknown).  The early stop
        # also waits until the energy is below S_UPEAK (the peak's band energy while an
        # absolute band lies above the peak, else inf): until then the peak may grow.
        w("if not on and I[w, I_OUTSIDE] == 0 and (STOP or t >= tmax):", ind)
        w(f"    e_new = _lane_energy{sfx}(V, w, {yn_w})", ind)
        w("    if e_new < S[w, S_UBAND]:", ind)
        w("        if not STOP:", ind)
        w("            status = Status.SETTLED.value", ind)
        w("        else:", ind)
        w("            if S[w, S_TCERT] != S[w, S_TCERT]:", ind)
        w(f"                _certify{sfx}(w, V, S, t_old, h_step)", ind)
        w("            if e_new < S[w, S_UPEAK] or t >= tmax:", ind)
        w("                status = Status.SETTLED.value", ind)
    else:
        w("# Not passive: no certified early stop; settled if inside at t_max.", ind)
        w("if not on and I[w, I_OUTSIDE] == 0 and t >= tmax:", ind)
        w("    status = Status.SETTLED.value", ind)
    for j in range(ns):
        w(f"{lay.at(lay.Y + j)} = {lay.at(lay.YN + j)}", ind)
        w(f"{lay.at(lay.F + j)} = {lay.k(7, j)}", ind)
    w("if pulse_ended:", ind)
    w(f"    _pulse_end{sfx}(w, V, S, I, t{', FT, FV' if base else ''})", ind)
    w("if status < 0 and t >= tmax:", ind)
    w("    status = Status.NOT_SETTLED.value", ind)
    w("if status < 0:", ind)
    w(
        "    h, hit, status = prepare(t, h, I[w, I_NST], I[w, I_NREJ], I[w, I_MAXS], on, "
        # (after a first end, the stretch runs on to the last: _pulse_end moved S_FEND)
        + ("S[w, S_FEND]" if base else "fend")
        + ", tmax, S[w, S_HMAX])",
        ind,
    )
    w("    I[w, I_HIT] = 1 if hit else 0", ind)
    w(f"{H} = h", ind)
    w("I[w, I_STATUS] = status", ind)
    ind -= 1
    _write_lanes_in(lay, w, ind, FIRST_SCALAR)  # what the scalar path changes
    # numba frees an array after its last use: V, S, I are views without an owner
    # (raw), so the owners must be used last, or their memory is handed out again
    # (to this thread or another) while the lanes still use it.
    w("    keep_alive(V_own, S_own, I_own)")
    w("")
    if base:
        return
    # Fixed steps (convergence-order tests): the same trial step, always accepted.
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w(f"def solve_fixed{sfx}(y0, t0, t1, n_steps, P, TAB, i):")
    w('    """Integrate simulation ``i`` (no applied force) with ``n_steps`` equal')
    w("    Dormand-Prince steps, no error control (for convergence-order tests).")
    w(f'    Returns the state at t1, shape ({ns},)."""')
    w(f"    V = np.zeros(V_ROWS{sfx} * {MAX_LANES})")
    w("    w = 0")
    _write_lane_inputs(system, lay, w)
    w(f"    y = {_tup(f'y0[{j}]' for j in range(ns))}")
    w(f"    f = _lane_rhs{sfx}(V, w, t0, y, 0.0)")
    w(f"    {lay.at(lay.H)} = (t1 - t0) / n_steps")
    w(f"    {lay.at(lay.RTOL)} = 1.0")
    w(f"    {lay.at(lay.ATOL)} = 1.0")
    w(f"    {lay.at(lay.T)} = t0")
    for j in range(ns):
        w(f"    {lay.at(lay.Y + j)} = y[{j}]")
        w(f"    {lay.at(lay.F + j)} = f[{j}]")
    w("    for _ in range(n_steps):")
    w(f"        _trial_step{sfx}(V, 1)")
    for j in range(ns):
        w(f"        {lay.at(lay.Y + j)} = {lay.at(lay.YN + j)}")
        w(f"        {lay.at(lay.F + j)} = {lay.k(7, j)}")
    w(f"        {lay.at(lay.T)} = {lay.at(lay.T)} + {lay.at(lay.H)}")
    w(f"    return np.array({y_w})")
    w("")


_BATCH = (
    "Y0, P, TAB, FK, FA, FD, FP, FI, FT, FV, FN, HMAX, TMAX, RTOL, ATOL, MAXS, BMODE, "
    "BAND, ZC, ZF, TEV, YEV"
)
#: The applied force's arguments beside its kind, amplitude, duration and state
#: (:func:`~cdpr_tmd.numerics.kernel_support.applied_force`).
_FARGS = "fp0, fp1, fp2, FT, FV, frow, fn"
#: The frame motion's arguments beside its kind, amplitude and state
#: (:func:`~cdpr_tmd.numerics.kernel_support.base_motion`; its table shares the force's).
_ZARGS = "zp0, zp1, FT, FV, zrow, zn"


def table_variants(system: System) -> tuple[int, ...]:
    """The table sizes (entries per row) the kernel of ``system`` is written for: its
    declared :attr:`~cdpr_tmd.model.systems.spec.System.table_sizes`, or ``(0,)`` for a
    model without a table."""
    return tuple(system.table_sizes) if system.entry_force is not None else (0,)


def generate(system: System, scalar: bool = False) -> str:
    """The source of the kernel module of ``system`` (with ``scalar``, one whose steps
    all take the scalar path: for tests, which compare it with the vectorised
    acceptance bit for bit)."""
    ns = system.n_states
    wj = system.watched
    variants = table_variants(system)
    w = _Writer()
    w(f'"""Generated by cdpr_tmd.numerics.codegen for model.kind = "{system.kind}"; do not edit.')
    w("")
    w(
        f"Model module: {system.module}; states {', '.join(system.states)} (watched: "
        f"{system.states[wj]}); passive: {system.passive}; table fields "
        f"{', '.join(system.table_fields) or '(none)'}."
    )
    w('"""')
    w("")
    w(f'SOURCE_SHA256 = "{source_hash(system)}"')
    w(f"LANE_WIDTHS = {LANE_WIDTHS!r}")
    w(f"MAX_LANES = {MAX_LANES}")
    w(f"N_STATES = {ns}")
    w(f"TABLE_VARIANTS = {variants!r}")
    w("")
    w("import math")
    w("")
    w("import numpy as np")
    w("from numba import njit")
    w("")
    w(
        f"from {system.module} import {system.attr}"
        + (" as SYSTEM" if system.attr != "SYSTEM" else "")
    )
    w("from cdpr_tmd.numerics.dopri5 import (")
    w("    A21, A31, A32, A41, A42, A43, A51, A52, A53, A54, A61, A62, A63, A64, A65,")
    w("    B1, B3, B4, B5, B6, C2, C3, C4, C5, E1, E3, E4, E5, E6, E7,")
    w(")")
    w("from cdpr_tmd.numerics.kernel_support import (")
    w("    applied_force, base_motion, fetch_add, fma, kernel_function, keep_alive, lane_mask,")
    w("    masked, prepare, raw, step_factors,")
    w(")")
    w("from cdpr_tmd.numerics.lanes import (")
    w("    dense_state, finish_lane, initial_h, initial_h0, lane_rows_in, lane_rows_out,")
    w("    load_begin, load_end, sample_lane, stage_forces,")
    w(")")
    w("from cdpr_tmd.numerics.lanes import extremum as _extremum")
    w("from cdpr_tmd.numerics.settling import interior_extremum, max_abs_bound")
    w("from cdpr_tmd.numerics.status import (  # noqa: F401 - the output row's named columns")
    w("    BAND_ABSOLUTE, Status,")
    w(")")
    w("")
    # The model's functions and the small numerics the kernels call at many sites,
    # compiled once and inlined by LLVM (kernel_function).
    for name in ("prepare", "lane_mask", "masked", "step_factors", "interior_extremum",
                 "max_abs_bound"):  # fmt: skip
        w(f"{name} = kernel_function({name})")
    for name in MODEL_FUNCTIONS:
        if getattr(system, name) is not None:
            w(f"_{name} = kernel_function(SYSTEM.{name})")
    fl, il = S_FIELDS, I_FIELDS
    w("")
    w("# Per-lane scalars the acceptance logic keeps: floats S[w] and integers I[w].")
    for q, name in enumerate(fl):
        w(f"S_{name} = {q}")
    w(f"N_SF = {len(fl)}")
    for q, name in enumerate(il):
        w(f"I_{name} = {q}")
    w(f"N_SI = {len(il)}")
    w("# A trial step's kind (lane row RARE), from the vectorised acceptance.")
    for name, val in (("STEP_COMMON", STEP_COMMON), ("STEP_SCALAR", STEP_SCALAR),
                      ("STEP_ENERGY", STEP_ENERGY)):  # fmt: skip
        w(f"{name} = {val!r}")
    # Generic scalar functions of one table row (any number of entries).
    nf = len(system.table_fields)
    w("")
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w("def rhs_row(t, y, p, fe, row):")
    w('    """The model\'s right-hand side with the table row ``row`` (any number of')
    w('    entries; for tests and tools, not the kernels)."""')
    if system.entry_force is not None:
        ctx = ", x" if system.entry_context is not None else ""
        if ctx:
            w("    x = _entry_context(y, p)")
        w(f"    n = row.shape[0] // {nf}")
        w(f"    s = {_tup('0.0' for _ in range(system.n_sums))}")
        w("    for c in range(n):")
        w(f"        e = _entry_force(y, p, {_tup(f'row[{q} * n + c]' for q in range(nf))}{ctx})")
        w(f"        s = {_tup(f's[{m}] + e[{m}]' for m in range(system.n_sums))}")
        w(f"    return _rhs(t, y, p, fe, s{ctx})")
    else:
        w(f"    return _rhs(t, y, p, fe, {_tup('0.0' for _ in range(system.n_sums))})")
    w("")
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w("def energy_row(y, p, row):")
    w('    """The model\'s energy with the table row ``row`` (J)."""')
    if system.entry_energy is not None:
        w(f"    n = row.shape[0] // {nf}")
        w("    s = 0.0")
        w("    for c in range(n):")
        w(f"        s += _entry_energy(y, p, {_tup(f'row[{q} * n + c]' for q in range(nf))})")
        w("    return _energy(y, p, s)")
    else:
        w("    return _energy(y, p, 0.0)")
    w("")
    w("")
    w("")
    for nc in variants:
        _variant(system, w, nc, scalar=scalar)
    if system.base_states and system.entry_force is not None:
        for nc in variants:
            _variant(system, w, nc, base=True, scalar=scalar)
    return w.text()


def module_name(system: System) -> str:
    return system.kind.replace("-", "_")


def write_generated(system: System, folder: Path = GENERATED_DIR) -> Path:
    """Write the kernel module of ``system`` into ``folder`` (atomically)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{module_name(system)}.py"
    text = generate(system)
    if path.exists() and path.read_text(encoding="utf-8") == text:
        return path
    _write_atomic(path, text)
    return path


def _user_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cdpr_tmd" / "kernels"


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file of a unique name in the same
    folder, renamed over it: a reader (another process or thread) sees the old file or
    the whole new one, never a part, and two writers never share a temporary file."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


_LOADED: dict[str, object] = {}
_LOAD_LOCK = threading.Lock()


def cached_module_path(system: System, want: str | None = None) -> Path:
    """The kernel module of ``system`` in the user cache folder (``XDG_CACHE_HOME`` or
    ``~/.cache``, then ``cdpr_tmd/kernels``), written there if it is missing or is not
    exactly what :func:`generate` writes (a file cut short, or edited): the file is
    named by the model's source hash, so a stale one is never imported."""
    want = want or source_hash(system)
    folder = _user_cache_dir()
    path = folder / f"{module_name(system)}_{want[:16]}.py"
    text = generate(system)
    try:
        current = path.read_text(encoding="utf-8") if path.is_file() else None
    except (OSError, UnicodeDecodeError):
        current = None
    if current != text:
        folder.mkdir(parents=True, exist_ok=True)
        _write_atomic(path, text)
    return path


def kernel_module(kind: str):
    """The imported kernel module of ``model.kind``: the one in the tree if its
    source hash is current, else one generated into the user cache folder
    (:func:`cached_module_path`).  Safe to call from several threads and processes
    at once."""
    mod = _LOADED.get(kind)
    if mod is not None:
        return mod
    with _LOAD_LOCK:  # one import per process, whichever thread asks first
        if kind in _LOADED:
            return _LOADED[kind]
        system = get_system(kind)
        want = source_hash(system)
        name = module_name(system)
        try:
            mod = importlib.import_module(f"cdpr_tmd.numerics.generated.{name}")
        except ImportError:
            mod = None
        if mod is None or getattr(mod, "SOURCE_SHA256", None) != want:
            path = cached_module_path(system, want)
            spec = importlib.util.spec_from_file_location(
                f"cdpr_tmd_kernel_{name}_{want[:16]}", path
            )
            mod = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = mod
            spec.loader.exec_module(mod)
        _LOADED[kind] = mod
        return mod


def _lock_file(dispatcher) -> Path | None:
    """Where the processes of this machine take turns compiling ``dispatcher`` (one
    kernel function, e.g. ``run_c4`` of a model's module): beside numba's cache of it
    (``__pycache__`` next to the source), else in the user cache folder; None if
    neither can be written.

    Decision: one lock per kernel function, not per module, so that two processes
    compile two variants of one model at once (``reproduce``'s partner the 4-entry
    kernel while the main process compiles the 1-entry one: the main process waited 13
    s for it with a lock per module).  What a lock guards is numba's cache index of a
    function compiled for two signatures at once; each variant's own functions carry
    its suffix (``_c4``), and the functions variants share (``numerics.lanes``,
    ``numerics.kernel_support``) have one signature each, so two processes compiling
    them at once write the same index entry; the model's equations are not cached on
    their own (:func:`~cdpr_tmd.numerics.kernel_support.kernel_function`)."""
    source = Path(dispatcher.py_func.__code__.co_filename)
    tag = hashlib.sha256(str(source.resolve()).encode()).hexdigest()[:16]
    name = dispatcher.py_func.__name__
    for folder in (source.parent / "__pycache__", _user_cache_dir().parent / "locks"):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            path = folder / f"{source.stem}.{name}.{tag}.cdpr_tmd.lock"
            path.touch(exist_ok=True)
            return path
        except OSError:
            continue
    return None


@contextlib.contextmanager
def _machine_lock(path: Path | None):
    """An exclusive lock on ``path`` among the processes of this machine (``flock``;
    nothing where it does not exist, or with no path)."""
    if path is None or fcntl is None:
        yield
        return
    with open(path, "a+b") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def ensure_compiled(dispatcher, args: tuple) -> None:
    """Compile ``dispatcher`` (a generated kernel) for ``args``, or load it from numba's
    on-disk cache, one process of this machine at a time per kernel function
    (:func:`_lock_file`).

    numba writes each cache file atomically, but its index and data files are two
    files: two processes compiling the same function at once (two Dask workers, two
    test runs on first use) can leave an index that names the other's data, which a
    third process then loads.  Taking turns (a ``flock`` beside the cache) closes that
    window; once compiled in this process, nothing is locked.
    """
    import numba

    sig = tuple(numba.typeof(a) for a in args)
    if sig in dispatcher.overloads:
        return
    with _machine_lock(_lock_file(dispatcher)):
        dispatcher.compile(sig)


def main() -> int:
    """Regenerate every built-in kernel module in the tree."""
    for system in systems().values():
        print(write_generated(system))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
