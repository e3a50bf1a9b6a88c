"""
# Quick start: a case of your own

A case is the built-in configuration with your changes: a TOML file of only the keys
that differ (here `examples/my_case.toml`: an off-centre pose, another TMD and half the
impulse) and `--set` style items on top. `cdpr-tmd simulate examples/my_case.toml`
does the same from the command line.
"""

from pathlib import Path

from cdpr_tmd import load_case, simulate
from cdpr_tmd.output.plots import plot_response

toml = Path("examples/my_case.toml")
if not toml.exists():  # run from examples/gallery (as the docs build does)
    toml = Path("../my_case.toml")
case = load_case(toml, ["tmd.damping=0.3"])
result = simulate(case, trajectory=True)
print(f"pose ({case.x}, {case.y}) m, TMD {case.tmd.mass} kg, {case.tmd.stiffness} N/m")
print(
    f"settling time {result.settling_time:.3f} s, peak {1e3 * result.peak:.2f} mm ({result.status})"
)

traj = result.trajectory
fig = plot_response(traj.t, traj.z1, z2=traj.z2, band=result.band,
                    settling_time=result.settling_time, title="examples/my_case.toml")  # fmt: skip
