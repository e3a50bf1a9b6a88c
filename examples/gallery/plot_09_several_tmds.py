"""
# Several TMDs: one against two of the same total mass

One TMD tuned (Den Hartog) at the centre loses effect towards the corner, where the
cables are stiffer; two TMDs of half the mass each, one tuned at the centre and one at
the corner, share the work. Settling times along the diagonal from the centre to the
corner (`cdpr-tmd tmds` runs the workspace-robust designs over the whole grid;
`docs/several_tmds.md`).
"""

import matplotlib.pyplot as plt
import numpy as np

from cdpr_tmd import TMD, Case, simulate_batch
from cdpr_tmd.studies.several_tmds import den_hartog_at

case = Case.paper()
total = 0.057  # kg
corner = case.at_pose(0.375, -0.375)
m1, k1, b1 = den_hartog_at(case, total)
one = case.with_tmd(mass=m1, stiffness=k1, damping=b1)
two = case.with_tmds(
    [TMD(*den_hartog_at(case, total / 2)), TMD(*den_hartog_at(corner, total / 2))]
)
print("one TMD:", one.system_kind, f"k_a = {k1:.2f} N/m")
print("two TMDs:", two.system_kind, ", ".join(f"k_a = {t.stiffness:.2f} N/m" for t in two.tmds))

s = np.linspace(0.0, 0.375, 6)  # m, along the diagonal x = -y
times = {
    label: simulate_batch([c.at_pose(x, -x) for x in s]).settling_time
    for label, c in (("no TMD", case.without_tmd()), ("one TMD", one), ("two TMDs", two))
}
for label, t in times.items():
    print(f"{label:>9}: worst {np.nanmax(t):6.2f} s, mean {np.nanmean(t):6.2f} s")

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
for label, t in times.items():
    ax.plot(s, t, marker="o", label=label)
ax.set(xlabel="x = -y (m)", ylabel="settling time (s)", yscale="log")
ax.legend()
