"""Reduced study grids the tests share (``--set`` items): the sweep of 1 + 3 x 4 = 13
simulations, the 3 x 3 workspace quadrant, a calibration and an optimisation (with its
robust study) of a few batches each. ``tests/conftest.py`` puts this folder on
``sys.path``, so a test imports them with ``from small_grids import SMALL_SWEEP``."""

SMALL_SWEEP = [
    "sweep.mass_min=0.05", "sweep.mass_max=0.11", "sweep.mass_step=0.03",
    "sweep.stiffness_min=10", "sweep.stiffness_max=22", "sweep.stiffness_step=4",
]  # fmt: skip
SMALL_WS = [
    "workspace.x_min=0", "workspace.x_max=0.3", "workspace.nx=3",
    "workspace.y_min=-0.3", "workspace.y_max=0", "workspace.ny=3",
]  # fmt: skip
SMALL_CALIBRATE = [
    "calibrate.cable_laws=paper_two_point", "calibrate.band_modes=relative",
    "calibrate.global_samples=24", "calibrate.population=6", "calibrate.generations=2",
    "calibrate.refine_samples=4", "calibrate.profile_points=2", "calibrate.profile_samples=6",
    "calibrate.profile_generations=1",
]  # fmt: skip
SMALL_OPTIMIZE = [
    "optimize.mass=[0.05, 0.06]", "optimize.stiffness=[10.0, 30.0]",
    "optimize.damping=[0.1, 1.0]", "optimize.popsize=4", "optimize.generations=3",
    "optimize.polish_points=3", "optimize.polish_rounds=1", "optimize.candidates=2",
    "workspace.nx=3", "workspace.ny=3", "optimize.nx=2", "optimize.ny=2",
    "sweep.mass_step=0.02", "sweep.stiffness_step=4.0",
]  # fmt: skip
