"""
# The cable model's forces (Figs. 6 and 7)

One cable's spring force (eq. 7) for several cable stiffnesses, and its damper force
(eq. 10) for several velocities, along the out-of-plane displacement z: the soft,
nearly undamped zone near z = 0 is why the free vibration lasts so long. No simulation.
"""

from cdpr_tmd import Case
from cdpr_tmd.output.plots import plot_model_curves
from cdpr_tmd.studies.responses import model_curves

curves = model_curves(Case.paper())
print(
    f"rest length {curves.attrs['rest_length']:.3f} m, pretension {curves.attrs['pretension']:.1f} N"
)
figs = plot_model_curves(curves)
