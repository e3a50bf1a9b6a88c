"""
# Free responses without and with the TMD (Figs. 11 and 12)

The platform's free vibration after the impulse, without a TMD and with the paper's
TMD (0.057 kg, 22.6 N/m), at the centre of the workspace. The settling time is found on
the integrator's dense output: the last time z1 leaves the settling band.
"""

from cdpr_tmd import Case
from cdpr_tmd.output.plots import plot_responses
from cdpr_tmd.studies.responses import run_responses

case = Case.paper()  # the built-in case: the paper's TMD, the documented defaults
responses = run_responses({"no_tmd": case.without_tmd(), "tmd": case}, n_samples=3001)

t0 = float(responses["settling_time_no_tmd"])
t1 = float(responses["settling_time_tmd"])
print(f"settling time without TMD: {t0:.2f} s")
print(f"settling time with the paper's TMD: {t1:.3f} s ({100 * (1 - t1 / t0):.2f} % shorter)")

# %%
# The figures are matplotlib figures (one per response), as `cdpr-tmd figures` saves
# them.
figs = plot_responses(responses)
