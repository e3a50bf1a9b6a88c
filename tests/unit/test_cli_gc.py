"""The command line settles the garbage collector once its modules are imported
(``cdpr_tmd.cli.main.settle_garbage_collector``); a caller of ``main(argv)`` keeps its own."""

from __future__ import annotations

import gc
import os
import subprocess
import sys
from pathlib import Path

from cdpr_tmd.cli.main import main

SCRIPT = """
import gc, sys
from cdpr_tmd.cli.main import GC_THRESHOLD_0, main
before = gc.get_freeze_count()
sys.argv = ["cdpr-tmd", "simulate", "--json"]
rc = main()
assert rc == 0, rc
assert before == 0 and gc.get_freeze_count() > 1000, (before, gc.get_freeze_count())
assert gc.get_threshold()[0] == GC_THRESHOLD_0, gc.get_threshold()
print("settled")
"""


def test_the_command_freezes_its_imported_heap_and_raises_the_threshold():
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[2] / "src"))
    r = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                       timeout=600, env=env)  # fmt: skip
    assert r.returncode == 0 and "settled" in r.stdout, r.stderr[-2000:]


def test_main_with_arguments_leaves_the_callers_collector_alone(capsys):
    frozen, threshold = gc.get_freeze_count(), gc.get_threshold()
    assert main(["simulate", "--json"]) == 0
    capsys.readouterr()
    assert gc.get_freeze_count() == frozen and gc.get_threshold() == threshold
