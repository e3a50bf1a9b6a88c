"""
# The workspace maps (Figs. 13 to 15)

The settling time without and with the TMD at every pose of a grid over quadrant IV of
the workspace (x >= 0, y <= 0), and the reduction the TMD gives. Here 5 x 5 poses
(`cdpr-tmd workspace` runs 25 x 25); the robot is symmetric, so the quadrant is mirrored
to the whole workspace.
"""

import numpy as np

from cdpr_tmd import Case
from cdpr_tmd.catalog import figures_of
from cdpr_tmd.studies.workspace import run_workspace, workspace_summary

case = Case.paper()  # the paper's TMD, evaluated at every pose
xs = np.linspace(0.0, 0.375, 5)  # m
ys = np.linspace(-0.375, 0.0, 5)  # m
ds, stats = run_workspace(case, xs, ys)

summary = workspace_summary(ds)
for key in ("reduction_centre_percent", "reduction_mean_percent", "reduction_min_percent"):
    print(f"{key}: {summary[key]:.2f}")
print("least reduction at", summary["reduction_min_at"])

# %%
figs = figures_of(ds)
print(sorted(figs))
