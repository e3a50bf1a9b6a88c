"""Study sub-commands of the CLI (sweep, workspace, figures, reproduce, plot)."""

from __future__ import annotations

import argparse


def add_commands(sub, common) -> None:
    """Register the study sub-commands on the CLI's sub-parser collection."""


def run(args: argparse.Namespace) -> int:
    raise NotImplementedError(args.command)
