"""
# The electromagnetic TMD

A TMD whose damper is a coil in a magnetic field: the relative motion drives a current
through a load resistance R_l, which damps the TMD and harvests energy. One response
with its energy accounts, then the settling time and the harvested energy over R_l,
without and with friction in the TMD's guide (`cdpr-tmd electromagnetic` runs 41
resistances; `docs/electromagnetic.md`).
"""

import dataclasses

import numpy as np

from cdpr_tmd import Case, simulate
from cdpr_tmd.catalog import figures_of
from cdpr_tmd.model.electromagnetic import energy_accounts
from cdpr_tmd.studies.electromagnetic import em_optimum, run_em_study

case = Case.paper()
em = case.replace(
    tmd=dataclasses.replace(case.tmd, kind="electromagnetic", damping=0.005, load_resistance=10.0)
)
print("model:", em.system_kind)
r = simulate(em)
print(f"settling time {r.settling_time:.3f} s with R_l = {em.tmd.load_resistance} ohm")
for name, value in energy_accounts(r.energy_initial, r.energy_final, r.final_state).items():
    print(f"{name:>18}: {value * 1e3:9.4f} mJ")

# %%
# Over the load resistance (Den Hartog's stiffness and equivalent R_l are marked).
ds = run_em_study(case, np.geomspace(0.3, 300.0, 9), friction=0.02, parasitic_damping=0.005)
for curve in em_optimum(ds)["curves"]:
    print(
        f"friction {curve['friction']} N: shortest {curve['optimum_settling_time']:.3f} s "
        f"at R_l = {curve['optimum_load_resistance']:.3g} ohm"
    )
figs = figures_of(ds)
