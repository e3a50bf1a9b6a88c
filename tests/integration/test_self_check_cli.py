"""``cdpr-tmd reproduce --check --paper-only`` on the built-in configuration, for real:
every stored reference (``cdpr_tmd/data/reference_results.json``) within tolerance,
exit 0.  About a minute warm (the paper part of reproduce, figures included)."""

from __future__ import annotations

import json

import pytest

from cdpr_tmd.cli.main import main
from cdpr_tmd.workflows.selfcheck import load_references


@pytest.mark.slow
def test_reproduce_check_paper_only_passes(tmp_path, capsys):
    rc = main(["reproduce", "--check", "--paper-only", "--quiet", "--json",
               "--out", str(tmp_path)])  # fmt: skip
    j = json.loads(capsys.readouterr().out)
    assert rc == 0, j["moved"]
    assert j["ok"] and j["n_numbers"] == len(load_references())
    assert all(c["ok"] for c in j["comparisons"])
    assert (tmp_path / "report.md").is_file()
