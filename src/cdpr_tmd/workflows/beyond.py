"""The studies beyond the paper that ``reproduce`` runs after the paper's (unless
``--paper-only``): the electromagnetic TMD, the 3-DOF platform, the pretension study and
one TMD against two, each exactly as its own command runs it (``cdpr-tmd
electromagnetic / platform3dof / pretension / tmds``: results file reused when made from
the same inputs, progress bar, figures and its own Markdown file), into the report's
output folder; the report's section "Models beyond the paper" is made of the same blocks
as their Markdown files.

Decision: a study that does not apply to the configuration (:func:`not_applicable`:
e.g. the 3-DOF model with an electromagnetic TMD, or the pretension study's one-TMD
re-optimisation with several TMDs) is skipped, and the report says why; a bad value
in an applicable study's keys is refused before the paper's study runs.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from cdpr_tmd.config import case_from_config, load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import EM_SYSTEM_KINDS
from cdpr_tmd.workflows.common import note
from cdpr_tmd.workflows.electromagnetic import electromagnetic_study, em_settings
from cdpr_tmd.workflows.platform3dof import platform3dof_inputs, platform3dof_study
from cdpr_tmd.workflows.pretension import pretension_inputs, pretension_study
from cdpr_tmd.workflows.several_tmds import several_tmds_inputs, several_tmds_study

#: Study name -> (checks its inputs, runs it), in the report's order.
STUDIES = {
    "electromagnetic": (em_settings, electromagnetic_study),
    "platform3dof": (platform3dof_inputs, platform3dof_study),
    "pretension": (pretension_inputs, pretension_study),
    "tmds": (several_tmds_inputs, several_tmds_study),
}

#: Configuration section -> the study beyond the paper that alone reads it.
SECTIONS = {
    "electromagnetic": "electromagnetic",
    "platform3dof": "platform3dof",
    "pretension": "pretension",
    "several_tmds": "tmds",
}


def _hint(study: str) -> str:
    return f"in the {study} study that reproduce runs after the paper's; --paper-only skips it"


def reproduce_config(
    path: str | Path | None, overrides: Iterable[str] = (), *, paper_only: bool = False
) -> dict:
    """:func:`~cdpr_tmd.config.load_config` for ``reproduce``.

    A bad key of a study beyond the paper (a section of :data:`SECTIONS`) is a
    ConfigError naming the key and saying that ``--paper-only`` skips that study; with
    ``paper_only``, those sections are not checked: when one of them holds a bad value,
    they are not read at all (their built-in values stay, said on stderr), since the
    paper's study does not use them.
    """
    overrides = list(overrides)
    try:
        return load_config(path, overrides)
    except ConfigError as exc:
        study = SECTIONS.get(str(exc.key).split(".")[0].split("[")[0])
        if study is None:
            raise
        if not paper_only:
            raise ConfigError(exc.key, f"{exc.message} ({_hint(study)})") from None
    cfg = load_config(path, overrides, ignore=SECTIONS)
    note(
        "reproduce --paper-only: the keys of ["
        + "], [".join(SECTIONS)
        + "] are not read (the studies it skips; one holds a bad value)"
    )
    return cfg


def not_applicable(cfg: dict) -> dict[str, str]:
    """Study name -> why it does not apply to ``cfg``'s case, for the studies that do
    not (the others are absent)."""
    case = case_from_config(cfg)
    several = len(case.tmds) > 1
    em = case.tmd.electromagnetic
    out = {}
    if several:
        out["electromagnetic"] = ("it makes the configured TMD electromagnetic, and "
                                  "several TMDs must each be mechanical")  # fmt: skip
    elif case.model not in EM_SYSTEM_KINDS:
        out["electromagnetic"] = f'model.kind = "{case.model}" has no electromagnetic variant'
    if em or several:
        out["platform3dof"] = "the 3-DOF model takes one mechanical TMD"
    if several:
        out["pretension"] = "its TMD re-optimisation at each pretension takes one TMD"
    if em:
        out["tmds"] = "several TMDs must each be mechanical, and tmd.kind is electromagnetic"
    elif case.model != "nonlinear":
        out["tmds"] = f'several TMDs need model.kind = "nonlinear", not "{case.model}"'
    return out


def check_beyond(cfg: dict) -> None:
    """Check the inputs of every study beyond the paper that applies, so that
    ``reproduce`` refuses them before the paper's study runs: a ConfigError naming the
    key, and that ``--paper-only`` skips the study."""
    skip = not_applicable(cfg)
    for name, (check, _) in STUDIES.items():
        if name in skip:
            continue
        try:
            check(cfg)
        except ConfigError as exc:
            raise ConfigError(exc.key, f"{exc.message} ({_hint(name)})") from None


def beyond_studies(cfg: dict, out_dir: str | Path, *, quiet: bool = False) -> dict:
    """Run (or reuse) each study beyond the paper that applies into ``out_dir``; returns
    study name -> its workflow's summary (each with ``n_computed`` 0 when its file was
    reused), or ``{"skipped": why}`` for a study that does not apply."""
    skip = not_applicable(cfg)
    return {
        name: {"skipped": skip[name]} if name in skip else run(cfg, out_dir, quiet=quiet)
        for name, (_, run) in STUDIES.items()
    }


__all__ = [
    "SECTIONS",
    "STUDIES",
    "beyond_studies",
    "check_beyond",
    "not_applicable",
    "reproduce_config",
]
