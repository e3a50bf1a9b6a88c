"""Reduced study grids the tests share (``--set`` items): the sweep of 1 + 3 x 4 = 13
simulations and the 3 x 3 workspace quadrant. ``tests/conftest.py`` puts this folder on
``sys.path``, so a test imports them with ``from small_grids import SMALL_SWEEP``."""

SMALL_SWEEP = [
    "sweep.mass_min=0.05", "sweep.mass_max=0.11", "sweep.mass_step=0.03",
    "sweep.stiffness_min=10", "sweep.stiffness_max=22", "sweep.stiffness_step=4",
]  # fmt: skip
SMALL_WS = [
    "workspace.x_min=0", "workspace.x_max=0.3", "workspace.nx=3",
    "workspace.y_min=-0.3", "workspace.y_max=0", "workspace.ny=3",
]  # fmt: skip
