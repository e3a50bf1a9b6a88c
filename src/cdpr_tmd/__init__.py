"""cdpr-tmd: tuned mass dampers for the out-of-plane vibration of planar cable robots.

Quick use::

    from cdpr_tmd import Case, simulate, simulate_batch
    case = Case.paper()                      # the paper's case (documented choices)
    result = simulate(case, trajectory=True)
    traj = result.trajectory
    result.settling_time, traj.t, traj.z1
    batch = simulate_batch([case.at_pose(x, -x) for x in (0.0, 0.1, 0.2)])
    batch.settling_time
"""

from __future__ import annotations

__version__ = "0.1.0"

from cdpr_tmd.config import load_case, load_config  # noqa: E402
from cdpr_tmd.errors import (  # noqa: E402
    CdprTmdError,
    ConfigError,
    ConfigTypeError,
    PoseError,
    ResultsFileError,
)
from cdpr_tmd.model.case import Case  # noqa: E402
from cdpr_tmd.model.geometry import PlanarCDPR  # noqa: E402
from cdpr_tmd.model.params import TMD, Excitation, LinearLaw, Settling, Solver  # noqa: E402
from cdpr_tmd.numerics.engine import (  # noqa: E402
    BatchResult,
    SimulationResult,
    Trajectory,
    simulate,
    simulate_batch,
)

__all__ = [
    "BatchResult",
    "Case",
    "CdprTmdError",
    "ConfigError",
    "ConfigTypeError",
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
