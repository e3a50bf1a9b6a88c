"""
# Calibration: the preset, and a fit to a measured response

The paper leaves four parameters out (the air damping b_r, the TMD damping b_a, the
impulse J and the settling band). `cdpr-tmd calibrate` fits them to the paper's numbers
(a few minutes: Sobol' points and differential evolution); its result ships as the
**calibrated preset**, which we check here against the paper. Then a fit of b_r, the
pretension, k_a, b_a and J to a measured z1(t), `cdpr-tmd calibrate --measured`: the
record is `examples/laser.csv`, which is **synthetic** (a simulation plus noise, made by
`examples/make_laser_csv.py`), so the fit should find the values it was made with.
"""

from importlib.resources import files
from pathlib import Path

import matplotlib.pyplot as plt

from cdpr_tmd import Case, load_case, simulate
from cdpr_tmd.reference import PAPER_NO_TMD, PAPER_OPT_SETTLING
from cdpr_tmd.studies.measured import fit_measured, read_measured_csv

preset = load_case(str(files("cdpr_tmd") / "data" / "calibrated.toml"))
t_no_tmd = simulate(preset.without_tmd()).settling_time
t_tmd = simulate(preset).settling_time  # the paper's TMD, 0.057 kg and 22.6 N/m
print(f"without TMD: paper {PAPER_NO_TMD} s, preset {t_no_tmd:.3f} s")
print(f"the paper's TMD: paper {PAPER_OPT_SETTLING} s, preset {t_tmd:.4f} s")
print(f"preset: b_r = {preset.air_damping:.5f} N s/m, b_a = {preset.tmd.damping:.4f} N s/m")

# %%
# The fit to a measured response. The path is the repository's `examples/laser.csv`
# (run the script from the repository's root, or give your own record: a CSV with a
# time column `t_s` and a displacement column `z1_m`).

csv = Path("examples/laser.csv")
if not csv.exists():  # run from examples/gallery (as the docs build does)
    csv = Path("../laser.csv")
t, z1 = read_measured_csv(csv)
fit = fit_measured(Case.paper(), t, z1, max_evaluations=120)
for name, value, lo, hi in zip(fit.names, fit.estimate, fit.ci_low, fit.ci_high, strict=True):
    print(f"{name:>14}: {value:.4g}  (95 % interval {lo:.4g} to {hi:.4g})")
print(f"rms residual {1e3 * fit.rms_residual:.3f} mm after {fit.n_evaluations} simulations")
print("identifiable" if fit.identifiable else f"not identifiable: {fit.problems}")

fig, ax = plt.subplots(figsize=(8, 3.5))
ax.plot(t, 1e3 * z1, ".", ms=2, color="0.5", label="record (synthetic)")
ax.plot(t, 1e3 * fit.z1_fitted, lw=1.2, label="fitted model")
ax.set(xlabel="t (s)", ylabel="$z_1$ (mm)", title="Fit to a measured free response")
ax.legend()
