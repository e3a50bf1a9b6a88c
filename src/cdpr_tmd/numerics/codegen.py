"""The kernel generator: from a model declaration (:class:`~cdpr_tmd.model.systems.spec.System`)
to the source of its compiled Dormand-Prince driver, one module per model.

Everything that depends on the width of the state (stage arithmetic, error norm,
dense output, load and finish, sampled trajectories) and on the number of lanes is
written out here as straight-line code, so that:

* a state is a tuple of floats and a whole step stays in registers;
* each of the ``W`` lanes (simulations one thread advances together) has its own
  local variables, and the stages of all lanes are interleaved stage by stage, so the
  processor overlaps the ``W`` independent dependency chains (square roots and
  divisions of one simulation wait for each other; those of another do not);
* each lane runs exactly the same floating-point operations in the same order
  whatever ``W`` is (strict IEEE arithmetic, no fast-math), so results are
  bit-identical across widths.

The generated module is kept in the tree (``numerics/generated/<kind>.py``) so that
numba's on-disk cache works and a new process does not recompile; its header holds
the SHA-256 of the model's source, and ``tests/unit/test_codegen.py`` checks that
regenerating gives the same file.  A model with no up-to-date module in the tree
(a new one, before ``python -m cdpr_tmd.numerics`` is run) gets its module
generated into the user cache folder at first use.

Run ``python -m cdpr_tmd.numerics`` to regenerate every built-in kernel.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
from pathlib import Path

from cdpr_tmd.model.systems import System, get_system, systems
from cdpr_tmd.numerics.dopri5 import P as DP_P

#: Lane widths each generated module provides.
LANE_WIDTHS = (1, 2, 4, 8)
#: Lanes whose stages are interleaved in one compiled group; 8 lanes are two groups
#: of 4 (a group of 8 compiles for minutes and is no faster).
GROUPS = (1, 2, 4)

GENERATED_DIR = Path(__file__).resolve().parent / "generated"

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
    "cdpr_tmd.numerics.dopri5",
    "cdpr_tmd.numerics.kernel_support",
    "cdpr_tmd.numerics.settling",
    "cdpr_tmd.numerics.status",
)


def source_hash(system: System) -> str:
    """SHA-256 of the source of the model's modules, of the numerics the kernels
    inline (:data:`KERNEL_DEPENDENCIES`) and of this generator."""
    h = hashlib.sha256()
    for name in (system.module, *system.sources, *KERNEL_DEPENDENCIES):
        mod = importlib.import_module(name)
        h.update(name.encode())
        h.update(Path(mod.__file__).read_bytes())
    h.update(Path(__file__).read_bytes())
    return h.hexdigest()


def _tup(items) -> str:
    items = list(items)
    return "(" + ", ".join(items) + ("," if len(items) == 1 else "") + ")"


class _Writer:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def __call__(self, text: str = "", indent: int = 0) -> None:
        for line in text.split("\n") if text else [""]:
            self.lines.append(("    " * indent + line) if line else "")

    def text(self) -> str:
        return "\n".join(self.lines).rstrip() + "\n"


def _stage_code(ns: int, sfx: str) -> list[list[str]]:
    """Lines computing the stages k2..k7, y_new and the error norm of one lane;
    one list per stage, so that lanes can be interleaved stage by stage."""
    out: list[list[str]] = []
    y, h, t = f"y{sfx}", f"h{sfx}", f"t{sfx}"
    k = {1: f"f{sfx}"}
    for s, (c, terms) in enumerate(_STAGES, start=2):
        comps = []
        for j in range(ns):
            acc = " + ".join(f"{a} * {k[src]}[{j}]" for a, src in terms)
            comps.append(f"{y}[{j}] + {h} * ({acc})")
        ts = f"{t} + {c} * {h}" if c != "1.0" else f"{t} + {h}"
        fe = f"applied_force({ts}, fk{sfx}, fa{sfx}, fd{sfx}, on{sfx})"
        name = f"k{s}{sfx}"
        out.append([f"{name} = _rhs({ts}, {_tup(comps)}, p{sfx}, {fe}, TAB, i{sfx})"])
        k[s] = name
    comps = []
    for j in range(ns):
        acc = " + ".join(f"{b} * {k[src]}[{j}]" for b, src in _B)
        comps.append(f"{y}[{j}] + {h} * ({acc})")
    fe = f"applied_force({t} + {h}, fk{sfx}, fa{sfx}, fd{sfx}, on{sfx})"
    last = [
        f"yn{sfx} = {_tup(comps)}",
        f"k7{sfx} = _rhs({t} + {h}, yn{sfx}, p{sfx}, {fe}, TAB, i{sfx})",
    ]
    k[7] = f"k7{sfx}"
    out.append(last)
    err = []
    for j in range(ns):
        acc = " + ".join(f"{e} * {k[src]}[{j}]" for e, src in _E)
        err.append(
            f"((({h} * ({acc})) / (atol{sfx} + rtol{sfx} * max(abs({y}[{j}]), "
            f"abs(yn{sfx}[{j}])))) ** 2)"
        )
    # The squared RMS norm: accepting en2 <= 1 and scaling by en2^(-1/10) needs no root.
    out.append([f"en{sfx} = ({' + '.join(err)}) / {float(ns)!r}"])
    return out


def _dense_row(j: int, ks: list[str]) -> str:
    """Interpolant coefficients of component j from stage names ks[1..7]."""
    rows = []
    for r in range(4):
        terms = [
            f"{float(DP_P[s - 1, r])!r} * {ks[s]}[{j}]"
            for s in _P_STAGES
            if not (r == 0 and s != 1)
        ]
        rows.append(" + ".join(terms))
    return _tup(rows)


def generate(system: System) -> str:
    """The source of the kernel module of ``system``."""
    ns = system.n_states
    npar = system.n_params
    wj = system.watched
    w = _Writer()
    w(f'"""Generated by cdpr_tmd.numerics.codegen for model.kind = "{system.kind}"; do not edit.')
    w("")
    w(
        f"Model module: {system.module}; states {', '.join(system.states)} (watched: "
        f"{system.states[wj]}); passive: {system.passive}."
    )
    w('"""')
    w("")
    w(f'SOURCE_SHA256 = "{source_hash(system)}"')
    w(f"LANE_WIDTHS = {LANE_WIDTHS!r}")
    w(f"N_STATES = {ns}")
    w("")
    w("import numpy as np")
    w("from numba import njit, prange")
    w("")
    w(f"from {system.module} import SYSTEM")
    w("from cdpr_tmd.numerics.dopri5 import (")
    w("    A21, A31, A32, A41, A42, A43, A51, A52, A53, A54, A61, A62, A63, A64, A65,")
    w("    B1, B3, B4, B5, B6, C2, C3, C4, C5, E1, E3, E4, E5, E6, E7, ERROR_ORDER,")
    w("    MAX_FACTOR, MIN_FACTOR, ORDER, SAFETY, dense_value,")
    w(")")
    w("from cdpr_tmd.numerics.kernel_support import (")
    w("    accept_factor, applied_force, fetch_add, prepare, raw, reject_factor,")
    w(")")
    w("from cdpr_tmd.numerics.settling import reentry, step_max_abs")
    w("from cdpr_tmd.numerics.status import BAND_ABSOLUTE, FORCE_NONE, Status")
    w("")
    w("_rhs = SYSTEM.rhs")
    w("_energy = SYSTEM.energy")
    w("_band_energy = SYSTEM.band_energy")
    w("")
    # ------------------------------------------------------------- initial step
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w("def _initial_step(t, y, f0, t_end, p, fk, fa, fd, on, TAB, i, rtol, atol):")
    w('    """Starting step size, Hairer-Norsett-Wanner II.4 (as scipy.integrate)."""')
    w("    d0 = 0.0")
    w("    d1 = 0.0")
    for j in range(ns):
        w(f"    sc = atol + abs(y[{j}]) * rtol")
        w(f"    d0 += (y[{j}] / sc) ** 2")
        w(f"    d1 += (f0[{j}] / sc) ** 2")
    w(f"    d0 = np.sqrt(d0 / {ns})")
    w(f"    d1 = np.sqrt(d1 / {ns})")
    w("    if d0 < 1e-5 or d1 < 1e-5:")
    w("        h0 = 1e-6")
    w("    else:")
    w("        h0 = 0.01 * d0 / d1")
    w("    h0 = min(h0, t_end - t)")
    y1 = _tup(f"y[{j}] + h0 * f0[{j}]" for j in range(ns))
    w(f"    f1 = _rhs(t + h0, {y1}, p, applied_force(t + h0, fk, fa, fd, on), TAB, i)")
    w("    d2 = 0.0")
    for j in range(ns):
        w(f"    sc = atol + abs(y[{j}]) * rtol")
        w(f"    d2 += ((f1[{j}] - f0[{j}]) / sc) ** 2")
    w(f"    d2 = np.sqrt(d2 / {ns}) / h0")
    w("    if d1 <= 1e-15 and d2 <= 1e-15:")
    w("        h1 = max(1e-6, h0 * 1e-3)")
    w("    else:")
    w("        h1 = (0.01 / max(d1, d2)) ** (1.0 / ORDER)")
    w("    return min(100.0 * h0, h1, t_end - t)")
    w("")
    # ------------------------------------------------------------- lane layout
    # Per-lane state lives in two small per-worker arrays (L1-resident): floats S and
    # integers I, one row per lane; the stage code reads its inputs into locals.
    fl = ["T", "H", "FEND", "FA", "FD", "TMAX", "RTOL", "ATOL", "BVAL", "PEAK", "TPEAK",
          "BAND", "UBAND", "TSETTLE", "E0"]  # fmt: skip
    il = ["ROW", "FK", "MAXS", "BMODE", "NST", "NREJ", "NFEV", "REJLAST", "IEV", "STATUS",
          "ON", "HIT", "OUTSIDE", "LIVE"]  # fmt: skip
    n_sf = len(fl) + 2 * ns + npar
    w("")
    w("# Layout of the per-lane float row S[w] and integer row I[w].")
    for q, name in enumerate(fl):
        w(f"S_{name} = {q}")
    w(f"S_Y = {len(fl)}  # state, {ns} values")
    w(f"S_F = {len(fl) + ns}  # f(t, y), {ns} values")
    w(f"S_P = {len(fl) + 2 * ns}  # parameters, {npar} values")
    w(f"N_SF = {n_sf}")
    for q, name in enumerate(il):
        w(f"I_{name} = {q}")
    w(f"N_SI = {len(il)}")
    w("")
    y_read = lambda rw, base: _tup(f"S[{rw}, {base} + {j}]" for j in range(ns))  # noqa: E731
    p_read = lambda rw: _tup(f"S[{rw}, S_P + {q}]" for q in range(npar))  # noqa: E731
    # --------------------------------------------------------------------- load
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w(
        "def _load(w, i, sample, S, I, Y0, P, TAB, FK, FA, FD, TMAX, RTOL, ATOL, MAXS, BMODE, BAND, TEV, YEV):"
    )
    w('    """Lane ``w`` takes simulation ``i`` at t = 0 (its first trial step prepared)."""')
    w(f"    y = {_tup(f'Y0[i, {j}]' for j in range(ns))}")
    w(f"    p = {_tup(f'P[i, {q}]' for q in range(npar))}")
    w("    fk = FK[i]")
    w("    fa = FA[i]")
    w("    fd = FD[i]")
    w("    tmax = TMAX[i]")
    w("    rtol = RTOL[i]")
    w("    atol = ATOL[i]")
    w("    bval = BAND[i]")
    w("    fend = fd if fk != FORCE_NONE else 0.0")
    w("    on = fend > 0.0")
    w("    t = 0.0")
    w("    f = _rhs(t, y, p, applied_force(t, fk, fa, fd, on), TAB, i)")
    w("    t_target = min(fend, tmax) if on else tmax")
    w("    h = _initial_step(t, y, f, t_target, p, fk, fa, fd, on, TAB, i, rtol, atol)")
    w(f"    peak = abs(y[{wj}])")
    w("    band = bval if BMODE[i] == BAND_ABSOLUTE else bval * peak")
    w("    iev = 0")
    w("    if sample:")
    w("        while iev < TEV.shape[0] and TEV[iev] <= 0.0:")
    for j in range(ns):
        w(f"            YEV[i, iev, {j}] = y[{j}]")
    w("            iev += 1")
    w("    h, hit, status = prepare(t, h, 0, 0, MAXS[i], on, fend, tmax)")
    for name, val in (("T", "t"), ("H", "h"), ("FEND", "fend"), ("FA", "fa"), ("FD", "fd"),
                      ("TMAX", "tmax"), ("RTOL", "rtol"), ("ATOL", "atol"), ("BVAL", "bval"),
                      ("PEAK", "peak"), ("TPEAK", "0.0"), ("BAND", "band"),
                      ("UBAND", "_band_energy(band, p, TAB, i)"), ("TSETTLE", "0.0"),
                      ("E0", "_energy(y, p, TAB, i)")):  # fmt: skip
        w(f"    S[w, S_{name}] = {val}")
    for j in range(ns):
        w(f"    S[w, S_Y + {j}] = y[{j}]")
        w(f"    S[w, S_F + {j}] = f[{j}]")
    for q in range(npar):
        w(f"    S[w, S_P + {q}] = p[{q}]")
    for name, val in (("ROW", "i"), ("FK", "fk"), ("MAXS", "MAXS[i]"), ("BMODE", "BMODE[i]"),
                      ("NST", "0"), ("NREJ", "0"), ("NFEV", "2"), ("REJLAST", "0"),
                      ("IEV", "iev"), ("STATUS", "status"), ("ON", "1 if on else 0"),
                      ("HIT", "1 if hit else 0"), ("OUTSIDE", f"1 if abs(y[{wj}]) > band else 0"),
                      ("LIVE", "1 if sample else 0")):  # fmt: skip
        w(f"    I[w, I_{name}] = {val}")
    w("")
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w(
        "def _take(w, CNT, S, I, Y0, P, TAB, FK, FA, FD, TMAX, RTOL, ATOL, MAXS, BMODE, BAND, TEV, YEV):"
    )
    w('    """Lane ``w`` takes the next simulation from the shared counter (or goes idle)."""')
    w("    r = fetch_add(CNT, 0, 1)")
    w("    live = r < Y0.shape[0]")
    w(
        "    _load(w, r if live else 0, live, S, I, Y0, P, TAB, FK, FA, FD, TMAX, RTOL, ATOL, MAXS, BMODE, BAND, TEV, YEV)"
    )
    w("")
    # ------------------------------------------------------------------ advance
    ks = [""] + ["f"] + [f"k{s}" for s in range(2, 8)]
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w("def _advance(w, S, I, yn, f, k2, k3, k4, k5, k6, k7, en, stop_early, TAB, TEV, YEV):")
    w('    """Lane ``w``: accept or reject its trial step; settling tracking; stop tests;')
    w('    the next trial step."""')
    w("    t = S[w, S_T]")
    w("    h = S[w, S_H]")
    w("    nst = I[w, I_NST]")
    w("    nrej = I[w, I_NREJ]")
    w("    on = I[w, I_ON] != 0")
    w("    fend = S[w, S_FEND]")
    w("    tmax = S[w, S_TMAX]")
    w("    status = -1")
    w("    I[w, I_NFEV] += 6")
    w("    if not (en <= 1.0):")
    w("        h *= reject_factor(en)  # MIN_FACTOR after a blow-up inside the step (or NaN)")
    w("        nrej += 1")
    w("        I[w, I_REJLAST] = 1")
    w("    else:")
    w("        nst += 1")
    w(f"        y = {y_read('w', 'S_Y')}")
    w("        i = I[w, I_ROW]")
    w("        t_target = min(fend, tmax) if on else tmax")
    w("        t_new = t_target if I[w, I_HIT] != 0 else t + h")
    w(f"        q = {_dense_row(wj, ks)}")
    w("        iev = I[w, I_IEV]")
    w("        if I[w, I_LIVE] != 0 and iev < TEV.shape[0] and TEV[iev] <= t_new:")
    for j in range(ns):
        w(f"            q{j} = {_dense_row(j, ks)}")
    w("            while iev < TEV.shape[0] and TEV[iev] <= t_new:")
    w("                x = (TEV[iev] - t) / h")
    for j in range(ns):
        w(f"                YEV[i, iev, {j}] = dense_value(y[{j}], q{j}, h, x)")
    w("                iev += 1")
    w("            I[w, I_IEV] = iev")
    w(f"        mx, xm = step_max_abs(y[{wj}], yn[{wj}], q, h)")
    w("        band = S[w, S_BAND]")
    w("        if mx > S[w, S_PEAK]:")
    w("            S[w, S_PEAK] = mx")
    w("            S[w, S_TPEAK] = t + xm * h")
    w("            if I[w, I_BMODE] != BAND_ABSOLUTE:")
    w("                band = S[w, S_BVAL] * mx")
    w("                S[w, S_BAND] = band")
    w(f"                S[w, S_UBAND] = _band_energy(band, {p_read('w')}, TAB, i)")
    w("        if mx > band:")
    w(f"            if abs(yn[{wj}]) <= band:")
    w(f"                S[w, S_TSETTLE] = t + reentry(y[{wj}], q, h, band, xm) * h")
    w("                I[w, I_OUTSIDE] = 0")
    w("            else:")
    w("                I[w, I_OUTSIDE] = 1")
    w("        fn = k7")
    w("        t = t_new")
    w("        if I[w, I_HIT] != 0 and on and t >= fend:")
    w("            on = False")
    w("            I[w, I_ON] = 0")
    w(f"            p = {p_read('w')}")
    w("            fn = _rhs(t, yn, p, 0.0, TAB, i)")
    w("            I[w, I_NFEV] += 1")
    w("            S[w, S_E0] = _energy(yn, p, TAB, i)")
    for j in range(ns):
        w(f"        S[w, S_Y + {j}] = yn[{j}]")
        w(f"        S[w, S_F + {j}] = fn[{j}]")
    w("        factor = accept_factor(en)")
    w("        if I[w, I_REJLAST] != 0:")
    w("            factor = min(1.0, factor)")
    w("        I[w, I_REJLAST] = 0")
    w("        h *= factor")
    if system.passive:
        w("        if not on and I[w, I_OUTSIDE] == 0 and (stop_early or t >= tmax):")
        w(f"            if _energy(yn, {p_read('w')}, TAB, i) < S[w, S_UBAND]:")
        w("                status = Status.SETTLED.value")
    else:
        w("        # Not passive: no certified early stop; settled if inside at t_max.")
        w("        if not on and I[w, I_OUTSIDE] == 0 and t >= tmax:")
        w("            status = Status.SETTLED.value")
    w("        if status < 0 and t >= tmax:")
    w("            status = Status.NOT_SETTLED.value")
    w("    if status < 0:")
    w("        h, hit, status = prepare(t, h, nst, nrej, I[w, I_MAXS], on, fend, tmax)")
    w("        I[w, I_HIT] = 1 if hit else 0")
    w("    S[w, S_T] = t")
    w("    S[w, S_H] = h")
    w("    I[w, I_NST] = nst")
    w("    I[w, I_NREJ] = nrej")
    w("    I[w, I_STATUS] = status")
    w("")
    # ------------------------------------------------------------------- finish
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w("def _finish(w, S, I, TAB, OUT):")
    w('    """Write lane ``w``\'s simulation result row."""')
    w("    i = I[w, I_ROW]")
    w("    status = I[w, I_STATUS]")
    w(f"    y = {y_read('w', 'S_Y')}")
    for j in range(ns):
        w(f"    if not np.isfinite(y[{j}]):")
        w("        status = Status.FAILED_NONFINITE.value")
    w("    outside = I[w, I_OUTSIDE] != 0")
    w("    tsettle = S[w, S_TSETTLE]")
    w("    OUT[i, 0] = status")
    w("    OUT[i, 1] = tsettle if status == Status.SETTLED.value else np.nan")
    w("    OUT[i, 2] = S[w, S_PEAK]")
    w("    OUT[i, 3] = S[w, S_BAND]")
    w("    OUT[i, 4] = S[w, S_T]")
    w("    OUT[i, 5] = I[w, I_NST]")
    w("    OUT[i, 6] = I[w, I_NREJ]")
    w("    OUT[i, 7] = I[w, I_NFEV]")
    w("    OUT[i, 8] = S[w, S_E0]")
    w(f"    OUT[i, 9] = _energy(y, {p_read('w')}, TAB, i)")
    w("    OUT[i, 10] = S[w, S_TPEAK]")
    w("    OUT[i, 11] = np.nan if outside else tsettle")
    w("")
    # ------------------------------------------------------------------ workers
    args = "CNT, STOP, Y0, P, TAB, FK, FA, FD, TMAX, RTOL, ATOL, MAXS, BMODE, BAND, TEV, YEV, OUT"
    take_args = "CNT, S, I, Y0, P, TAB, FK, FA, FD, TMAX, RTOL, ATOL, MAXS, BMODE, BAND, TEV, YEV"
    for G in GROUPS:
        lanes = range(G)
        w("")
        w('@njit(cache=True, error_model="numpy")')
        w(f"def _group_{G}(off, STOP, n_ev, S, I, TAB, TEV, YEV):")
        w(f'    """One trial step of lanes off..off+{G - 1} (stages interleaved), then each')
        w('    lane accepts or rejects it."""')
        for l in lanes:
            w(f"    r_{l} = off + {l}")
        # The body below is written at the worker loop's depth (two levels, as the
        # stage code is) and moved out one level once written.
        body = len(w.lines)
        for l in lanes:
            w(f"        i_{l} = I[r_{l}, I_ROW]")
            w(f"        t_{l} = S[r_{l}, S_T]")
            w(f"        h_{l} = S[r_{l}, S_H]")
            w(f"        y_{l} = {y_read(f'r_{l}', 'S_Y')}")
            w(f"        f_{l} = {y_read(f'r_{l}', 'S_F')}")
            w(f"        p_{l} = {p_read(f'r_{l}')}")
            w(f"        fk_{l} = I[r_{l}, I_FK]")
            w(f"        fa_{l} = S[r_{l}, S_FA]")
            w(f"        fd_{l} = S[r_{l}, S_FD]")
            w(f"        on_{l} = I[r_{l}, I_ON] != 0")
            w(f"        rtol_{l} = S[r_{l}, S_RTOL]")
            w(f"        atol_{l} = S[r_{l}, S_ATOL]")
        per_lane = [_stage_code(ns, f"_{l}") for l in lanes]
        for st in range(len(per_lane[0])):
            for l in lanes:
                for line in per_lane[l][st]:
                    w(line, 2)
        ksl = lambda l: [""] + [f"f_{l}"] + [f"k{s}_{l}" for s in range(2, 8)]  # noqa: E731
        for l in lanes:
            # The common steps are written out here: a rejection, and an accepted step
            # strictly inside the stretch, pulse over, no sampling, no new peak, no
            # extremum inside, and either outside the band before and after or inside
            # it throughout.  Any other step goes to _advance, which does exactly the
            # same for these (so a result does not depend on the path it took).
            ind = "            "
            w(f"        if I[r_{l}, I_LIVE] != 0:")
            w(f"{ind}if not (en_{l} <= 1.0):")
            w(f"{ind}    I[r_{l}, I_NFEV] += 6")
            w(f"{ind}    h_{l} *= reject_factor(en_{l})")
            w(f"{ind}    I[r_{l}, I_NREJ] += 1")
            w(f"{ind}    I[r_{l}, I_REJLAST] = 1")
            w(
                f"{ind}    h_{l}, hit_{l}, status_{l} = prepare(t_{l}, h_{l}, I[r_{l}, I_NST], I[r_{l}, I_NREJ], I[r_{l}, I_MAXS], on_{l}, S[r_{l}, S_FEND], S[r_{l}, S_TMAX])"
            )
            w(f"{ind}    S[r_{l}, S_H] = h_{l}")
            w(f"{ind}    I[r_{l}, I_HIT] = 1 if hit_{l} else 0")
            w(f"{ind}    I[r_{l}, I_STATUS] = status_{l}")
            w(f"{ind}    continue_{l} = False")
            w(f"{ind}else:")
            w(f"{ind}    q_{l} = {_dense_row(wj, ksl(l))}")
            w(f"{ind}    s0_{l} = q_{l}[0]")
            w(f"{ind}    s1_{l} = q_{l}[0] + 2.0 * q_{l}[1] + 3.0 * q_{l}[2] + 4.0 * q_{l}[3]")
            w(f"{ind}    a0_{l} = abs(y_{l}[{wj}])")
            w(f"{ind}    a1_{l} = abs(yn_{l}[{wj}])")
            w(f"{ind}    band_{l} = S[r_{l}, S_BAND]")
            w(f"{ind}    out_{l} = I[r_{l}, I_OUTSIDE]")
            w(
                f"{ind}    continue_{l} = (I[r_{l}, I_HIT] == 0 and not on_{l} and n_ev == 0"
                f" and not ((s0_{l} > 0.0 and s1_{l} < 0.0) or (s0_{l} < 0.0 and s1_{l} > 0.0))"
                f" and a0_{l} <= S[r_{l}, S_PEAK] and a1_{l} <= S[r_{l}, S_PEAK]"
                f" and ((out_{l} != 0 and a1_{l} > band_{l}) or (out_{l} == 0 and a0_{l} <= band_{l} and a1_{l} <= band_{l})))"
            )
            w(f"{ind}    if not continue_{l}:")
            w(
                f"{ind}        _advance(r_{l}, S, I, yn_{l}, f_{l}, k2_{l}, k3_{l}, k4_{l}, k5_{l}, k6_{l}, k7_{l}, en_{l}, STOP, TAB, TEV, YEV)"
            )
            w(f"{ind}if continue_{l}:")
            w(f"{ind}    t_{l} = t_{l} + h_{l}")
            w(f"{ind}    S[r_{l}, S_T] = t_{l}")
            for j in range(ns):
                w(f"{ind}    S[r_{l}, S_Y + {j}] = yn_{l}[{j}]")
                w(f"{ind}    S[r_{l}, S_F + {j}] = k7_{l}[{j}]")
            w(f"{ind}    factor_{l} = accept_factor(en_{l})")
            w(f"{ind}    if I[r_{l}, I_REJLAST] != 0:")
            w(f"{ind}        factor_{l} = min(1.0, factor_{l})")
            w(f"{ind}    I[r_{l}, I_REJLAST] = 0")
            w(f"{ind}    I[r_{l}, I_NST] += 1")
            w(f"{ind}    I[r_{l}, I_NFEV] += 6")
            w(f"{ind}    status_{l} = -1")
            if system.passive:
                w(f"{ind}    if out_{l} == 0 and (STOP or t_{l} >= S[r_{l}, S_TMAX]):")
                w(f"{ind}        if _energy(yn_{l}, p_{l}, TAB, i_{l}) < S[r_{l}, S_UBAND]:")
                w(f"{ind}            status_{l} = Status.SETTLED.value")
            else:
                w(f"{ind}    if out_{l} == 0 and t_{l} >= S[r_{l}, S_TMAX]:")
                w(f"{ind}        status_{l} = Status.SETTLED.value")
            w(f"{ind}    if status_{l} < 0 and t_{l} >= S[r_{l}, S_TMAX]:")
            w(f"{ind}        status_{l} = Status.NOT_SETTLED.value")
            w(f"{ind}    if status_{l} < 0:")
            w(
                f"{ind}        h_{l}, hit_{l}, status_{l} = prepare(t_{l}, h_{l} * factor_{l}, I[r_{l}, I_NST], I[r_{l}, I_NREJ], I[r_{l}, I_MAXS], False, S[r_{l}, S_FEND], S[r_{l}, S_TMAX])"
            )
            w(f"{ind}        S[r_{l}, S_H] = h_{l}")
            w(f"{ind}        I[r_{l}, I_HIT] = 1 if hit_{l} else 0")
            w(f"{ind}    I[r_{l}, I_STATUS] = status_{l}")
        w.lines[body:] = [line[4:] if line.startswith("    ") else line for line in w.lines[body:]]

    for W in LANE_WIDTHS:
        G = min(W, max(GROUPS))
        w("")
        w('@njit(cache=True, error_model="numpy")')
        w(f"def _worker_{W}({args}):")
        w(f'    """One thread: {W} simulation(s) in flight, the next taken from CNT."""')
        w(f"    S_own = np.empty(({W}, N_SF))")
        w(f"    I_own = np.zeros(({W}, N_SI), dtype=np.int64)")
        w("    S = raw(S_own)")
        w("    I = raw(I_own)")
        w("    TAB = raw(TAB)")
        w("    TEV = raw(TEV)")
        w("    YEV = raw(YEV)")
        w("    n_ev = TEV.shape[0]")
        w(f"    for w in range({W}):")
        w(f"        _take(w, {take_args})")
        w("    while True:")
        w("        n_live = 0")
        w(f"        for w in range({W}):")
        w("            while I[w, I_LIVE] != 0 and I[w, I_STATUS] >= 0:")
        w("                _finish(w, S, I, TAB, OUT)")
        w(f"                _take(w, {take_args})")
        w("            n_live += I[w, I_LIVE]")
        w("        if n_live == 0:")
        w("            break")
        w(f"        for g in range({W // G}):")
        w(f"            _group_{G}(g * {G}, STOP, n_ev, S, I, TAB, TEV, YEV)")
        w("")
        w("")
        w("@njit(cache=True, parallel=True)")
        w(
            f"def run_{W}(n_workers, STOP, Y0, P, TAB, FK, FA, FD, TMAX, RTOL, ATOL, MAXS, BMODE, BAND, TEV, YEV, OUT):"
        )
        w(f'    """Run a packed batch, {W} lane(s) per worker, ``n_workers`` workers."""')
        w("    CNT = np.zeros(1, dtype=np.int64)")
        w("    for _ in prange(n_workers):")
        w(
            f"        _worker_{W}(CNT, STOP, Y0, P, TAB, FK, FA, FD, TMAX, RTOL, ATOL, MAXS, BMODE, BAND, TEV, YEV, OUT)"
        )
        w("")
    # -------------------------------------------------------------- fixed steps
    w("")
    w('@njit(cache=True, error_model="numpy")')
    w("def solve_fixed(y0, t0, t1, n_steps, P, TAB, i):")
    w('    """Integrate simulation ``i`` (no applied force) with ``n_steps`` equal')
    w("    Dormand-Prince steps, no error control (for convergence-order tests).")
    w(f'    Returns the state at t1, shape ({ns},)."""')
    w(f"    y_0 = {_tup(f'y0[{j}]' for j in range(ns))}")
    w(f"    p_0 = {_tup(f'P[i, {q}]' for q in range(npar))}")
    w("    i_0 = i")
    w("    fk_0, fa_0, fd_0, on_0 = FORCE_NONE, 0.0, 0.0, False")
    w("    atol_0 = 1.0")
    w("    rtol_0 = 1.0")
    w("    h_0 = (t1 - t0) / n_steps")
    w("    t_0 = t0")
    w("    f_0 = _rhs(t_0, y_0, p_0, 0.0, TAB, i_0)")
    w("    for _ in range(n_steps):")
    for s in _stage_code(ns, "_0"):
        for line in s:
            w(line, 2)
    w("        y_0 = yn_0")
    w("        f_0 = k7_0")
    w("        t_0 += h_0")
    w(f"    return np.array({_tup(f'y_0[{j}]' for j in range(ns))})")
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
    tmp = path.with_suffix(".py.partial")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


def _user_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cdpr_tmd" / "kernels"


_LOADED: dict[str, object] = {}


def kernel_module(kind: str):
    """The imported kernel module of ``model.kind``: the one in the tree if its
    source hash is current, else one generated into the user cache folder."""
    if kind in _LOADED:
        return _LOADED[kind]
    system = get_system(kind)
    want = source_hash(system)
    name = module_name(system)
    mod = None
    try:
        mod = importlib.import_module(f"cdpr_tmd.numerics.generated.{name}")
    except ImportError:
        mod = None
    if mod is None or getattr(mod, "SOURCE_SHA256", None) != want:
        folder = _user_cache_dir()
        path = folder / f"{name}_{want[:16]}.py"
        if not path.exists():
            folder.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.partial")
            tmp.write_text(generate(system), encoding="utf-8")
            os.replace(tmp, path)
        spec = importlib.util.spec_from_file_location(f"cdpr_tmd_kernel_{name}_{want[:16]}", path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = mod
        spec.loader.exec_module(mod)
    _LOADED[kind] = mod
    return mod


def main() -> int:
    """Regenerate every built-in kernel module in the tree."""
    for system in systems().values():
        print(write_generated(system))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
