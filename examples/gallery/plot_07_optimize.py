"""
# The optimiser: the TMD of least settling time

`cdpr-tmd optimize` searches (m_a, k_a, b_a) together by differential evolution, each
population one batch of the compiled engine, then polishes the best point on a grid and
checks its stroke. Here a short search at the centre (a few hundred simulations)
against Den Hartog's classic tuning of the same mass; `docs/optimize.md` has the full
one and the workspace-robust design.
"""

import matplotlib.pyplot as plt
import numpy as np

from cdpr_tmd import Case, simulate
from cdpr_tmd.model.linear import den_hartog, linear_parameters
from cdpr_tmd.studies.optimize import Problem, optimize_tmd

case = Case.paper()
problem = Problem(
    case=case,
    poses=((0.0, 0.0),),
    objective="pose",
    metric="settling",
    lo=np.array([0.03, 5.0, 0.05]),  # m_a kg, k_a N/m, b_a N s/m
    hi=np.array([0.06, 30.0, 1.0]),
    max_stroke=0.2,  # m
)
result = optimize_tmd(problem, popsize=6, generations=6, polish_rounds=1, candidates=2)
m, k, b = result.tmd
print(f"optimum: m_a = {m:.4f} kg, k_a = {k:.2f} N/m, b_a = {b:.3f} N s/m")
print(f"settling time {result.objective:.3f} s, stroke {1e3 * result.stroke:.1f} mm")
print(f"{result.n_simulations} simulations")

lin = linear_parameters(case.without_tmd())
dh = den_hartog(lin.m_e, lin.k_e, m)
t_dh = simulate(case.with_tmd(mass=m, stiffness=dh.stiffness, damping=dh.damping)).settling_time
print(
    f"Den Hartog at the same mass: k_a = {dh.stiffness:.2f} N/m, b_a = {dh.damping:.3f} N s/m: {t_dh:.3f} s"
)

# %%
# The search's progress: the best settling time after each batch.
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(result.history, marker="o")
ax.axhline(t_dh, color="0.5", ls="--", label="Den Hartog")
ax.set(xlabel="batch (initial population, generations, polish)", ylabel="best settling time (s)")
ax.legend()
