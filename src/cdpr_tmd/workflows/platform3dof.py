"""``cdpr-tmd platform3dof``: over the ``[workspace]`` pose grid, the 3-DOF platform's
in-plane motion after an out-of-plane impulse and its settling time against the 1-DOF
model, without and with the TMD (``docs/platform_3dof.md``); results file, figures and
a short Markdown report."""

from __future__ import annotations

import time
from pathlib import Path

from cdpr_tmd._util import utc_now
from cdpr_tmd.config import case_from_config, config_to_toml
from cdpr_tmd.config.grids import (
    check_platform3dof_limit,
    platform3dof_sampling,
    platform3dof_study_size,
    workspace_axes,
)
from cdpr_tmd.fileio import confined
from cdpr_tmd.studies.platform3dof import (
    platform3dof_key,
    platform3dof_summary,
    run_platform3dof_study,
    three_dof_case,
)
from cdpr_tmd.workflows.common import reuse_or_run, study_summary


def platform3dof_inputs(cfg: dict) -> tuple:
    """The study's case, pose axes (m) and ``(window, n_samples)`` from ``cfg``, checked
    before any work (the study's size against ``limits.max_simulations``, a TMD the
    3-DOF model cannot take)."""
    check_platform3dof_limit(cfg)
    case = case_from_config(cfg)
    three_dof_case(case)
    xs, ys = workspace_axes(cfg)
    return case, xs, ys, platform3dof_sampling(cfg)


def platform3dof_study(cfg: dict, out_dir: str | Path, *, quiet: bool = False) -> dict:
    """Run (or reuse) the 3-DOF study of ``cfg`` into ``<out_dir>/platform3dof.nc``
    with its figures and ``platform3dof.md``.

    Returns
    -------
    dict
        ``file``, ``figures``, ``report``, ``n_simulations``, ``n_computed``,
        ``elapsed_s``, ``x``, ``y`` (grid extents, m), ``n_poses``, ``window`` (s) and
        ``stats`` (:func:`~cdpr_tmd.studies.platform3dof.platform3dof_summary`).
    """
    case, xs, ys, (window, n_samples) = platform3dof_inputs(cfg)
    out_dir = Path(out_dir)
    toml = config_to_toml(cfg)
    key = platform3dof_key(case, xs, ys, (window, n_samples), toml)
    path = confined(out_dir, "platform3dof.nc")
    t0 = time.perf_counter()
    ds, computed = reuse_or_run(
        path, key, "platform3dof", platform3dof_study_size(cfg), quiet,
        lambda update: run_platform3dof_study(case, xs, ys, window=window, n_samples=n_samples,
                                              config_toml=toml, created=utc_now(),
                                              progress=update),
    )  # fmt: skip
    fields = {
        "x": [float(xs[0]), float(xs[-1])],
        "y": [float(ys[0]), float(ys[-1])],
        "n_poses": int(xs.size * ys.size),
        "window": window,
        "stats": platform3dof_summary(ds),
    }
    return study_summary("platform3dof", ds, path, computed, t0, fields)


__all__ = ["platform3dof_inputs", "platform3dof_study"]
