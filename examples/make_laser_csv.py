"""Write ``examples/laser.csv``: a SYNTHETIC "measured" free response for
``cdpr-tmd calibrate --measured`` (it is not a measurement).

It is the simulated out-of-plane displacement z1(t) (m) of the paper's robot at the
centre after the built-in impulse, with parameters chosen to differ from the built-in
ones (the values the fit should recover, written in the file's header comment), sampled
every 0.01 s over 4 s, plus Gaussian noise of standard deviation 0.5 mm (fixed seed), as
a stand-in for a laser displacement sensor's record.

Usage: ``python3 examples/make_laser_csv.py [OUT.csv]`` (default: ``laser.csv`` beside
this script).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from cdpr_tmd import Case, simulate

#: The parameters of the synthetic response (SI: N s/m, N, kg, N/m, N s/m).
TRUTH = {"air_damping": 0.06, "pretension": 45.0, "tmd_mass": 0.057, "tmd_stiffness": 19.0,
         "tmd_damping": 0.3}  # fmt: skip
#: Sample times (s), noise standard deviation (m) and the noise generator's seed.
T_END, N_SAMPLES, NOISE, SEED = 4.0, 401, 5e-4, 0


def laser_csv_text() -> str:
    """The CSV text: a header comment saying that the data are synthetic and how they
    were made, the header ``t_s,z1_m``, then one row per sample (s, m)."""
    case = Case.paper().replace(air_damping=TRUTH["air_damping"], pretension=TRUTH["pretension"])
    case = case.with_tmd(TRUTH["tmd_mass"], TRUTH["tmd_stiffness"], TRUTH["tmd_damping"])
    t = np.linspace(0.0, T_END, N_SAMPLES)
    traj = simulate(case, t_eval=t).trajectory
    z1 = traj.z1 + np.random.default_rng(SEED).normal(0.0, NOISE, t.size)
    head = [
        "# SYNTHETIC DATA, NOT A MEASUREMENT: made by examples/make_laser_csv.py from a",
        "# cdpr-tmd simulation of the paper's robot at the centre (built-in impulse) with",
        f"# air damping b_r = {TRUTH['air_damping']:g} N s/m, pretension {TRUTH['pretension']:g} N,"
        f" TMD m_a = {TRUTH['tmd_mass']:g} kg,",
        f"# k_a = {TRUTH['tmd_stiffness']:g} N/m, b_a = {TRUTH['tmd_damping']:g} N s/m, plus "
        f"Gaussian noise of {NOISE * 1e3:g} mm (seed {SEED}).",
        "# Columns: time t_s (s), out-of-plane platform displacement z1_m (m).",
        "t_s,z1_m",
    ]
    rows = [f"{a:.6g},{b:.9g}" for a, b in zip(t, z1, strict=True)]
    return "\n".join(head + rows) + "\n"


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else Path(__file__).with_name("laser.csv")
    out.write_text(laser_csv_text(), encoding="utf-8")
    print(f"wrote {out} (synthetic)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
