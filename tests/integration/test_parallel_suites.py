"""Two suites' worth of the tests most sensitive to load and to what runs share on
one machine (the Dask cluster tests, a worker killed midway, a killed study, the
kernel cache), run as two pytest processes at once with one user cache folder: both
pass, and each one's cluster results equal its local run bit for bit (asserted
inside the tests)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("distributed")

pytestmark = [pytest.mark.slow, pytest.mark.dask]

ROOT = Path(__file__).resolve().parents[2]
RISKY = [
    "tests/unit/test_kernel_cache.py",
    "tests/unit/test_runner_order.py",
    "tests/integration/test_dask.py::test_sweep_on_the_cluster_equals_the_local_file",
    "tests/integration/test_dask.py::test_a_worker_killed_midway_loses_nothing",
    "tests/integration/test_dask.py::test_an_unreachable_scheduler_is_exit_2_within_the_bound",
    "tests/integration/test_dask.py::test_a_listener_that_never_answers_is_exit_2_within_the_bound",
    "tests/integration/test_dask.py::test_a_client_interrupt_resumes_from_checkpoints",
    "tests/integration/test_studies.py::test_killed_cli_study_resumes",
]


@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL")
def test_two_suites_of_the_risky_tests_at_once(tmp_path):
    cache = tmp_path / "cache"  # deliberately one cache folder for both
    procs = []
    for name in ("a", "b"):
        home = tmp_path / f"home_{name}"
        home.mkdir()
        env = {**os.environ, "HOME": str(home), "XDG_CACHE_HOME": str(cache),
               "PYTHONPATH": str(ROOT / "src")}  # fmt: skip
        log = open(tmp_path / f"{name}.log", "w", encoding="utf-8")  # noqa: SIM115
        procs.append((name, log, subprocess.Popen(
            [sys.executable, "-m", "pytest", "-p", "no:cacheprovider",  # -q from addopts
             "-n", "0",  # each suite in one process, as a single run of these tests is
             "--basetemp", str(tmp_path / f"basetemp_{name}"), *RISKY],
            cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
        )))  # fmt: skip
    codes = {}
    for name, log, proc in procs:
        try:
            codes[name] = proc.wait(timeout=3600)
        finally:
            if proc.poll() is None:
                proc.kill()
            log.close()
    logs = {name: (tmp_path / f"{name}.log").read_text(encoding="utf-8") for name in codes}
    for name, rc in codes.items():
        assert rc == 0, f"suite {name} failed:\n{logs[name][-4000:]}"
        passed = re.search(r"(\d+) passed", logs[name])
        assert passed and int(passed.group(1)) >= len(RISKY), logs[name][-2000:]
        assert "failed" not in logs[name] and " error" not in logs[name]
