"""
# The TMD sweep (Fig. 10)

The paper tunes the TMD by a sweep: the settling time at the centre for every TMD mass
m_a and stiffness k_a of a grid, the TMD damping b_a held fixed. Here on a coarse grid
(77 simulations, one batch of the compiled engine); `cdpr-tmd sweep --extended` runs the
full one.
"""

import numpy as np

from cdpr_tmd import Case
from cdpr_tmd.catalog import figures_of
from cdpr_tmd.studies.sweep import run_sweep, sweep_optimum

case = Case.paper()
masses = np.arange(0.03, 0.091, 0.01)  # kg
stiffnesses = np.arange(10.0, 25.1, 1.5)  # N/m
ds, stats = run_sweep(case, masses, stiffnesses)

best = sweep_optimum(ds)
print(f"{ds['settling_time'].size} TMDs, b_a = {case.tmd.damping} N s/m")
print(f"without TMD: {float(ds['settling_time_no_tmd']):.2f} s")
print(
    f"best of the grid: m_a = {best['optimum_mass']:.3f} kg, "
    f"k_a = {best['optimum_stiffness']:.1f} N/m: {best['optimum_settling_time']:.3f} s "
    f"({best['reduction_percent']:.2f} % shorter)"
)

# %%
# The figures of a results dataset are those its study declares (`cdpr-tmd plot
# sweep.nc` draws the same from the file).
figs = figures_of(ds)
print(sorted(figs))
