"""``cdpr-tmd rigidbody``: over the ``[workspace]`` pose grid, the rigid platform against
the 1-DOF model without and with the TMD, its lowest out-of-plane frequency, the TMD's
placement and the assumed inertia (``docs/rigid_body.md``); results file, figure and a
short Markdown report."""

from __future__ import annotations

import time
from pathlib import Path

from cdpr_tmd._util import utc_now
from cdpr_tmd.config import case_from_config, config_to_toml
from cdpr_tmd.config.grids import workspace_axes
from cdpr_tmd.config.keys import DEFAULT_MAX_SIMULATIONS, KEYS
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.fileio import confined
from cdpr_tmd.studies.rigid_body import (
    PER_POSE,
    rigid_body_key,
    rigid_body_summary,
    rigid_case,
    run_rigid_body_study,
)
from cdpr_tmd.workflows.common import reuse_or_run, study_summary


def rigid_body_inputs(cfg: dict) -> tuple:
    """The study's case and pose axes (m) from ``cfg``, checked before any work: the
    study's size (``PER_POSE`` simulations per pose) against
    ``limits.max_simulations`` and a TMD the rigid-body model cannot take."""
    xs, ys = workspace_axes(cfg)
    limit = KEYS["limits.max_simulations"].check(
        cfg.get("limits", {}).get("max_simulations", DEFAULT_MAX_SIMULATIONS)
    )
    n = PER_POSE * xs.size * ys.size
    if n > limit:
        raise ConfigError(
            "workspace.nx/workspace.ny",
            f"the rigid-body study has {xs.size} x {ys.size} poses x {PER_POSE} = {n} "
            f"simulations; at most limits.max_simulations = {limit} are allowed",
        )
    case = case_from_config(cfg)
    rigid_case(case)
    return case, xs, ys


def rigid_body_study(cfg: dict, out_dir: str | Path, *, quiet: bool = False) -> dict:
    """Run (or reuse) the rigid-body study of ``cfg`` into ``<out_dir>/rigidbody.nc``
    with its figure and ``rigidbody.md``.

    Returns
    -------
    dict
        ``file``, ``figures``, ``report``, ``n_simulations``, ``n_computed``,
        ``elapsed_s``, ``x``, ``y`` (grid extents, m), ``n_poses`` and ``stats``
        (:func:`~cdpr_tmd.studies.rigid_body.rigid_body_summary`).
    """
    case, xs, ys = rigid_body_inputs(cfg)
    out_dir = Path(out_dir)
    toml = config_to_toml(cfg)
    key = rigid_body_key(case, xs, ys, toml)
    path = confined(out_dir, "rigidbody.nc")
    t0 = time.perf_counter()
    ds, computed = reuse_or_run(
        path, key, "rigidbody", PER_POSE * xs.size * ys.size, quiet,
        lambda update: run_rigid_body_study(case, xs, ys, config_toml=toml, created=utc_now(),
                                            progress=update),
    )  # fmt: skip
    fields = {
        "x": [float(xs[0]), float(xs[-1])],
        "y": [float(ys[0]), float(ys[-1])],
        "n_poses": int(xs.size * ys.size),
        "stats": rigid_body_summary(ds),
    }
    return study_summary("rigidbody", ds, path, computed, t0, fields)


__all__ = ["rigid_body_inputs", "rigid_body_study"]
