"""What a first command pays before it does anything: ``import cdpr_tmd`` does not pull in
``scipy.stats`` (the uncertainty keys' distributions import it when they are used), and
``cdpr-tmd --version`` answers before the parser imports every study's declaration."""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys

import numpy as np
import pytest

from cdpr_tmd import __version__
from cdpr_tmd.cli.main import VERSION_TEXT, build_parser, main


def _modules_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys\nprint(' '.join(sys.modules))"],
                         capture_output=True, text=True, check=True).stdout  # fmt: skip
    return set(out.split())


def test_importing_the_package_leaves_scipy_stats_out():
    assert "scipy.stats" not in _modules_after("import cdpr_tmd")


def test_version_needs_neither_matplotlib_nor_the_studies():
    mods = _modules_after("from cdpr_tmd.cli.main import main\nmain(['--version'])")
    assert "matplotlib" not in mods and "cdpr_tmd.catalog" not in mods


def test_version_prints_what_the_parser_would(capsys):
    assert main(["--version"]) == 0
    fast = capsys.readouterr().out
    assert fast == f"cdpr-tmd {__version__}\n" == VERSION_TEXT + "\n"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["--version"])
    assert exc.value.code == 0 and buf.getvalue() == fast


def test_a_distribution_still_freezes_its_scipy_law():
    from scipy import stats

    from cdpr_tmd import Case
    from cdpr_tmd.config.uncertainty import distributions

    table = {"tmd.stiffness": {"kind": "uniform", "low": 17.0, "high": 19.0}}
    (d,) = distributions(table, Case.paper())
    u = np.array([0.1, 0.5, 0.9])
    np.testing.assert_array_equal(d.ppf(u), stats.uniform(loc=17.0, scale=2.0).ppf(u))
