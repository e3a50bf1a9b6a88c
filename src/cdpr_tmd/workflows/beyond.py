"""The studies beyond the paper that ``reproduce`` runs after the paper's (unless
``--paper-only``): the electromagnetic TMD, the 3-DOF platform and the pretension study,
each exactly as its own command runs it (``cdpr-tmd electromagnetic / platform3dof /
pretension``: results file reused when made from the same inputs, progress bar,
figures and its own Markdown file), into the report's output folder; the report's
section "Models beyond the paper" is made of the same blocks as their Markdown files.
"""

from __future__ import annotations

from pathlib import Path

from cdpr_tmd.errors import ConfigError
from cdpr_tmd.workflows.electromagnetic import electromagnetic_study, em_settings
from cdpr_tmd.workflows.platform3dof import platform3dof_inputs, platform3dof_study
from cdpr_tmd.workflows.pretension import pretension_inputs, pretension_study

#: Study name -> (checks its inputs, runs it), in the report's order.
STUDIES = {
    "electromagnetic": (em_settings, electromagnetic_study),
    "platform3dof": (platform3dof_inputs, platform3dof_study),
    "pretension": (pretension_inputs, pretension_study),
}


def check_beyond(cfg: dict) -> None:
    """Check the inputs of every study beyond the paper, so that ``reproduce`` refuses
    them before the paper's study runs: a ConfigError naming the key, and that
    ``--paper-only`` skips the study."""
    for name, (check, _) in STUDIES.items():
        try:
            check(cfg)
        except ConfigError as exc:
            raise ConfigError(exc.key, f"{exc.message} (in the {name} study that reproduce "
                              "runs after the paper's; --paper-only skips it)") from None  # fmt: skip


def beyond_studies(cfg: dict, out_dir: str | Path, *, quiet: bool = False) -> dict:
    """Run (or reuse) each study beyond the paper into ``out_dir``; returns study name
    -> its workflow's summary (each with ``n_computed`` 0 when its file was reused)."""
    return {name: run(cfg, out_dir, quiet=quiet) for name, (_, run) in STUDIES.items()}


__all__ = ["STUDIES", "beyond_studies", "check_beyond"]
