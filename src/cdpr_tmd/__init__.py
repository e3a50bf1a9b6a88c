"""cdpr-tmd: tuned mass dampers for the out-of-plane vibration of planar cable robots.

Quick use::

    from cdpr_tmd import Case, simulate, simulate_batch
    case = Case.paper()                      # the paper's case (documented choices)
    result, traj = simulate(case, trajectory=True)
    result.settling_time, traj.t, traj.z1
    batch = simulate_batch([case.at_pose(x, -x) for x in (0.0, 0.1, 0.2)])
    batch.settling_time
"""

from __future__ import annotations

__version__ = "0.1.0"

from .case import Case  # noqa: E402
from .config import load_case, load_config  # noqa: E402
from .engine import BatchResult, SimulationResult, Trajectory, simulate, simulate_batch  # noqa: E402
from .errors import CdprTmdError, ConfigError, PoseError, ResultsFileError  # noqa: E402
from .geometry import PlanarCDPR  # noqa: E402
from .params import TMD, Excitation, LinearLaw, Settling, Solver  # noqa: E402

__all__ = [
    "BatchResult",
    "Case",
    "CdprTmdError",
    "ConfigError",
    "Excitation",
    "LinearLaw",
    "PlanarCDPR",
    "PoseError",
    "ResultsFileError",
    "Settling",
    "SimulationResult",
    "Solver",
    "TMD",
    "Trajectory",
    "load_case",
    "load_config",
    "simulate",
    "simulate_batch",
]
