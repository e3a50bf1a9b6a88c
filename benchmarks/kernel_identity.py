"""Bit-identity of the compiled kernels across a change of the generator: store the raw
outputs of a panel of cases for every registered model, and compare a later run with
them (``np.array_equal``, NaNs equal).

Usage::

    python benchmarks/kernel_identity.py --write FILE.npz [--kinds K1,K2]
    python benchmarks/kernel_identity.py --check FILE.npz [--kinds K1,K2]

The panel, per model kind (``model.kind``): the centre and a general pose, with and
without the TMD, the impulse and a rectangular push, and the frame's harmonic motion
where the model takes it (``System.base_states``; ``--no-base``: not); each batch run
at 1 and 8 lanes (the output rows and the states at ``t_end``, ``run_packed(...,
final_state=True)``), to ``solver.t_max = 4`` s (still outside the band: the steps
and the peak) and to the default ``t_max`` (settled: the early stop, the certified and
the settling times), and the sampled trajectory of the centre and the pose case
(``simulate(case, t_eval)``).  Exit status 1 naming every array that differs (or is missing); 0 when
all are identical.  Run it before a change of ``numerics/codegen.py`` (``--write``)
and after (``--check``): on a cold numba cache it compiles every variant of every
model (minutes).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from cdpr_tmd import Case, Excitation, Solver
from cdpr_tmd.model.params import Base
from cdpr_tmd.model.systems import systems
from cdpr_tmd.numerics.engine import pack, run_packed, simulate

POSE = (0.1, -0.05)  # m: four distinct cable rest lengths (the c4 table)
POSE2 = (0.2, -0.15)  # m
PUSH = Excitation("rectangular", impulse=0.0, peak_force=5.0, duration=0.2)
BASE = Base("harmonic", amplitude=2e-3, frequency=3.3, duration=0.5)
T_EVAL = np.linspace(0.0, 2.0, 201)  # s


def panel(kind: str, base: bool = True, t_max: float | None = 4.0) -> dict[str, list[Case]]:
    """The batches of model ``kind``: name -> cases (one model and one frame each), to
    ``t_max`` (s; None: the case's default, long enough to settle)."""
    c = Case.paper().replace(model=kind)
    if t_max is not None:
        c = c.replace(solver=Solver(t_max=t_max))
    fixed = [
        c,
        c.without_tmd(),
        c.at_pose(*POSE),
        c.at_pose(*POSE2).without_tmd(),
        c.replace(excitation=PUSH),
        c.at_pose(*POSE).replace(excitation=PUSH),
    ]
    batches = {
        "centre": [fixed[0], fixed[1], fixed[4]],
        "mixed": fixed,
    }
    if base and systems()[kind].base_states:
        batches["base_centre"] = [c.replace(base=BASE), c.without_tmd().replace(base=BASE)]
        batches["base_mixed"] = [b.replace(base=BASE) for b in fixed[:4]]
    return batches


def outputs(kinds: list[str], base: bool = True) -> dict[str, np.ndarray]:
    """Every raw output of the panel, by name ``kind/batch/what``."""
    res: dict[str, np.ndarray] = {}
    for kind in kinds:
        t0 = time.perf_counter()
        batches = {**panel(kind, base), **{f"settled_{n}": c for n, c in
                                           panel(kind, base, None).items()}}  # fmt: skip
        for name, cases in batches.items():
            batch = pack(cases)
            assert batch.kind == kind, (kind, batch.kind)
            for lanes in (1, 8):
                out, yend = run_packed(batch, lanes, final_state=True)
                res[f"{kind}/{name}/raw_l{lanes}"] = out
                res[f"{kind}/{name}/yend_l{lanes}"] = yend
        c = Case.paper().replace(model=kind, solver=Solver(t_max=4.0))
        for name, case in (("centre", c), ("pose", c.at_pose(*POSE))):
            res[f"{kind}/traj_{name}"] = simulate(case, t_eval=T_EVAL).trajectory.y
        print(f"{kind}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return res


def compare(ref: dict[str, np.ndarray], new: dict[str, np.ndarray]) -> list[str]:
    """The names of the arrays of ``ref`` that ``new`` lacks or changes (NaN = NaN)."""
    bad = []
    for k, v in ref.items():
        if k not in new:
            bad.append(f"{k}: missing")
        elif v.shape != new[k].shape or not np.array_equal(v, new[k], equal_nan=True):
            bad.append(f"{k}: differs")
    return bad


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", metavar="FILE")
    g.add_argument("--check", metavar="FILE")
    ap.add_argument("--kinds", default="", help="comma-separated model kinds (default: all)")
    ap.add_argument("--no-base", action="store_true", help="no batch with the frame's motion")
    a = ap.parse_args(argv)
    kinds = [k for k in a.kinds.split(",") if k] or sorted(systems())
    new = outputs(kinds, base=not a.no_base)
    if a.write:
        np.savez_compressed(a.write, **{k.replace("/", "|"): v for k, v in new.items()})
        print(f"wrote {len(new)} arrays to {a.write}")
        return 0
    with np.load(a.check) as f:
        ref = {k.replace("|", "/"): f[k] for k in f.files}
    ref = {k: v for k, v in ref.items() if k.split("/")[0] in kinds}
    bad = compare(ref, new)
    for b in bad:
        print(b)
    print(f"{len(ref) - len(bad)} of {len(ref)} arrays bit-identical")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
